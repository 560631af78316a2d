//! Frames: eye rays per pixel, traced in tiles across all cores. Each pixel
//! depends only on its own ray, so the image is the same for any thread
//! count or tile order. With records (`render_logged`), each pixel's value
//! comes with what it rests on (`records`).

pub mod records;

pub use records::FrameRecords;

use crate::accel::{Accel, Hit};
use crate::interp::PixelClass;
use crate::math::Ray;
use crate::scene::{Region, Scene};
use crate::trace::{RayCounts, Tracer};
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// Side of a square tile, in pixels. 16 keeps a 16-wide packet per row.
pub const TILE: u32 = 16;

/// A linear RGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Pixels,
}

/// A frame's pixels, one buffer for every clone until one is written
/// (then that one copies): a session's standing view and each frame it
/// hands out share it, so a step no longer copies 13 MB out (1–3 ms of a
/// step of a few tens). Reads go through `Deref`; a write through
/// `DerefMut` copies first if the buffer is shared, so write through one
/// `&mut` taken once, not element by element.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pixels(std::sync::Arc<Vec<Vec3>>);

impl std::ops::Deref for Pixels {
    type Target = Vec<Vec3>;
    fn deref(&self) -> &Vec<Vec3> {
        &self.0
    }
}

impl std::ops::DerefMut for Pixels {
    fn deref_mut(&mut self) -> &mut Vec<Vec3> {
        std::sync::Arc::make_mut(&mut self.0)
    }
}

impl<'a> IntoIterator for &'a Pixels {
    type Item = &'a Vec3;
    type IntoIter = std::slice::Iter<'a, Vec3>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl From<Vec<Vec3>> for Pixels {
    fn from(v: Vec<Vec3>) -> Self {
        Pixels(std::sync::Arc::new(v))
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameStats {
    pub seconds: f64,
    pub rays: RayCounts,
}

#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// The whole frame's size (the camera's image).
    pub width: u32,
    pub height: u32,
    /// Worker threads; 0 = all cores.
    pub threads: usize,
    pub progress: bool,
    /// Only this rectangle of the frame, as an image of its own size.
    pub region: Option<Region>,
}

impl RenderOptions {
    pub fn new(width: u32, height: u32, threads: usize) -> Self {
        RenderOptions { width, height, threads, progress: false, region: None }
    }
}

/// Renders the scene's camera view with the base tracer.
pub fn render(scene: &Scene, accel: &dyn Accel, opts: &RenderOptions) -> (Frame, FrameStats) {
    let (w, h, eye_rays) = Region::frame_rays(&scene.camera, opts.width, opts.height, opts.region);
    let tracer = Tracer::new(scene, accel);
    let tiles: Vec<(u32, u32)> =
        (0..h.div_ceil(TILE)).flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx, ty))).collect();
    let bar = progress_bar(opts.progress, tiles.len() as u64, "{pos}/{len} tiles ({eta} left)");
    let start = Instant::now();
    let work = || {
        tiles
            .par_iter()
            .map(|&(tx, ty)| {
                let (x0, y0) = (tx * TILE, ty * TILE);
                let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
                let mut counts = RayCounts::default();
                let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
                let mut rays = Vec::with_capacity(TILE as usize);
                let mut hits = vec![None; TILE as usize];
                for y in y0..y1 {
                    rays.clear();
                    rays.extend((x0..x1).map(|x| eye_rays.ray(x as f32 + 0.5, y as f32 + 0.5)));
                    let hits = &mut hits[..rays.len()];
                    accel.intersect_many(&rays, hits, true);
                    for (r, hit) in rays.iter().zip(hits.iter()) {
                        out.push(tracer.radiance_hit(r, *hit, &mut counts));
                    }
                }
                bar.inc(1);
                ((x0, y0, x1, y1), out, counts)
            })
            .collect::<Vec<_>>()
    };
    let results = run_in_pool(opts.threads, work);
    bar.finish_and_clear();
    let mut rgb = vec![Vec3::ZERO; (w * h) as usize];
    let mut stats = FrameStats::default();
    for ((x0, y0, x1, _), px, counts) in results {
        stats.rays += counts;
        for (i, c) in px.into_iter().enumerate() {
            let (dx, dy) = (i as u32 % (x1 - x0), i as u32 / (x1 - x0));
            rgb[((y0 + dy) * w + x0 + dx) as usize] = c;
        }
    }
    let frame = Frame { width: w, height: h, rgb: rgb.into() };
    stats.seconds = start.elapsed().as_secs_f64();
    (frame, stats)
}

/// Renders some pixels (all if None) with the base tracer, logging what
/// each rests on (in pieces). With `pixels`, the frame is empty: the
/// values are in the records.
pub fn render_logged(
    scene: &Scene,
    accel: &dyn Accel,
    opts: &RenderOptions,
    pixels: Option<&[u32]>,
) -> (Frame, FrameStats, Vec<FrameRecords>) {
    let (w, h, eye) = Region::frame_rays(&scene.camera, opts.width, opts.height, opts.region);
    let tracer = Tracer::new(scene, accel);
    let start = Instant::now();
    let runs = pixel_runs(w, h, pixels);
    let work = || {
        batch_runs(&runs)
            .par_iter()
            .map(|batch| {
                let mut rec = FrameRecords::new(scene.lights.len());
                rec.reserve(batch.iter().map(|(_, xs)| xs.len()).sum(), 2);
                let mut counts = RayCounts::default();
                let mut values = Vec::with_capacity(rec.pixels.capacity());
                for (y, xs) in *batch {
                    let rays: Vec<Ray> = xs.iter().map(|&x| eye.ray(x as f32 + 0.5, *y as f32 + 0.5)).collect();
                    let mut hits = vec![None; rays.len()];
                    for (r, hs) in rays.chunks(TILE as usize).zip(hits.chunks_mut(TILE as usize)) {
                        accel.intersect_many(r, hs, true);
                    }
                    for ((&x, r), &hit) in xs.iter().zip(&rays).zip(&hits) {
                        values.push(rec.trace(&tracer, y * w + x, PixelClass::Never, r, hit, &mut counts));
                    }
                }
                (values, rec, counts)
            })
            .collect::<Vec<_>>()
    };
    let results = run_in_pool(opts.threads, work);
    let n = if pixels.is_some() { 0 } else { (w as usize) * (h as usize) };
    let mut rgb = vec![Vec3::ZERO; n];
    let mut stats = FrameStats::default();
    let mut pieces = Vec::with_capacity(results.len());
    for (values, rec, counts) in results {
        stats.rays += counts;
        if n > 0 {
            for (&px, v) in rec.pixels.iter().zip(values) {
                rgb[px as usize] = v;
            }
        }
        pieces.push(rec);
    }
    let frame = Frame { width: w, height: h, rgb: rgb.into() };
    stats.seconds = start.elapsed().as_secs_f64();
    (frame, stats, pieces)
}

/// Pixels as runs along rows: (y, the x of each), in pixel order; every
/// pixel if None (`pixels` ascending).
pub fn pixel_runs(w: u32, h: u32, pixels: Option<&[u32]>) -> Vec<(u32, Vec<u32>)> {
    match pixels {
        None => (0..h).map(|y| (y, (0..w).collect())).collect(),
        Some(px) => px.chunk_by(|a, b| a / w == b / w).map(|r| (r[0] / w, r.iter().map(|p| p % w).collect())).collect(),
    }
}

/// Runs of pixels grouped into tasks of at least `BATCH` pixels each (a
/// whole row is one): a task pays for its lists of records, and a sparse
/// set of pixels redone after an edit, a few per row, spent more on those
/// than on tracing.
pub fn batch_runs(runs: &[(u32, Vec<u32>)]) -> Vec<&[(u32, Vec<u32>)]> {
    const BATCH: usize = 512;
    let mut out = Vec::new();
    let (mut start, mut n) = (0, 0);
    for (i, (_, xs)) in runs.iter().enumerate() {
        n += xs.len();
        if n >= BATCH {
            out.push(&runs[start..=i]);
            (start, n) = (i + 1, 0);
        }
    }
    if start < runs.len() {
        out.push(&runs[start..]);
    }
    out
}

/// Runs `f` on a pool of `threads` workers (0 = rayon's default). Pools
/// are kept by size: an edit session renders many small frames, and
/// starting a pool for each cost milliseconds.
pub fn run_in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    use std::sync::{Arc, Mutex, OnceLock};
    type Pools = Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>>;
    static POOLS: OnceLock<Pools> = OnceLock::new();
    if threads == 0 {
        return f();
    }
    let pool = {
        let mut pools = POOLS.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
        match pools.iter().find(|p| p.0 == threads) {
            Some(p) => Some(p.1.clone()),
            None => rayon::ThreadPoolBuilder::new().num_threads(threads).build().ok().map(|p| {
                let p = Arc::new(p);
                pools.push((threads, p.clone()));
                p
            }),
        }
    };
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// A progress bar of `len` units (hidden unless `show`) whose line reads
/// `what` after the bar (indicatif's template keys: {pos}, {len}, {msg}...).
pub(crate) fn progress_bar(show: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template(&format!("{{spinner}} {{elapsed_precise}} [{{bar:40}}] {what}"))
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// First hits of a batch, as the renderer computes them.
pub fn first_hits(accel: &dyn Accel, rays: &[Ray]) -> Vec<Option<Hit>> {
    let mut hits = vec![None; rays.len()];
    accel.intersect_many(rays, &mut hits, true);
    hits
}
