//! An interpolated frame, step by step:
//! 1. the image pass: each pixel's eye ray, its first hit and its leaf;
//!    interpolated at once where an interpolant holds its line, traced at
//!    once where none can (no linetree for the object, a failed cell, a
//!    cell too sparse for this view), waiting for a build otherwise;
//! 2. grouping: the waiting pixels by leaf;
//! 3. build rounds: leaves too shallow are split, those too sparse marked,
//!    the rest built together; their pixels interpolated, or passed down
//!    to the children of a cell that failed. The trees go in chunks, each
//!    built to the end before the next, and a round's cells in batches,
//!    each written out before the next: a frame holds one chunk's samples
//!    and one batch's verdicts at a time, never all of them;
//! 4. tracing the pixels that waited and got no interpolant;
//! 5. the end: samples freed, the memory cap held, statistics.

use super::blocks::BLOCK;
use super::build::{Build, Outcome, build_cells};
use super::deps::Owner;
use super::linetree::{self, Cell, GRID, Interpolant, ShadowList, State};
use super::{InterpStats, Interpolator, PixelClass, Reason, Tree, TreeKey, predicate};
use crate::accel::{Accel, BoxIndex, Hit};
use crate::geometry::Shaft;
use crate::geometry::line_space::{EyeLines, FacePair, Tiles};
use crate::math::{Aabb, Ray};
use crate::render::{Frame, FrameRecords, FrameStats, batch_runs, pixel_runs, run_in_pool};
use crate::scene::{Camera, EyeRays, Region, Scene};
use crate::trace::{MAX_SPLIT_LIGHTS, RayCounts, Tracer};
use glam::Vec3;
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::collections::BTreeMap;
use std::time::Instant;

/// What to render.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameOptions {
    pub width: u32,
    pub height: u32,
    /// Worker threads; 0 = all cores.
    pub threads: usize,
    /// Only these pixels (indices y · width + x, ascending), for a frame
    /// that redoes part of the last one; None: every pixel.
    pub pixels: Option<Vec<u32>>,
    /// Build interpolants where eye rays wait for them (false: such pixels
    /// are traced, as when a few pixels are redone after an edit).
    pub builds: bool,
    /// Report, per pixel, which interpolant served it.
    pub served: bool,
    /// Keep per-pixel records of what each pixel rests on (`records`).
    /// Always kept with `pixels`: a partial frame's values are there, and
    /// its frame and classes are empty.
    pub record: bool,
    /// Interpolate blocks of pixels from their corners' eye rays where that
    /// is proven safe (`try_block`); false: every pixel casts its own.
    pub blocks: bool,
    /// Only this rectangle of the width × height frame, as an image of its
    /// own size (`pixels` then index the rectangle).
    pub region: Option<Region>,
    /// Trace the pixels no interpolant serves; false: they are left black
    /// (classes and statistics as ever; with `record`, their records are
    /// missing), so that the frame's time is the interpolants' own work and
    /// the eye rays (`retrace bench` measures what an interpolated pixel
    /// costs this way).
    pub trace: bool,
}

impl FrameOptions {
    pub fn new(width: u32, height: u32, threads: usize) -> Self {
        FrameOptions {
            width,
            height,
            threads,
            pixels: None,
            builds: true,
            served: false,
            record: false,
            blocks: true,
            region: None,
            trace: true,
        }
    }
}

/// A rendered frame: pixels (those not asked for are black), statistics,
/// the class of every pixel, and with `served`, the dependency handle of
/// the interpolant behind every interpolated pixel ([`NOT_SERVED`]
/// elsewhere).
pub struct FrameOutput {
    pub frame: Frame,
    pub stats: FrameStats,
    pub interp: InterpStats,
    pub classes: Vec<PixelClass>,
    pub served: Vec<u32>,
    /// With `record`: the rendered pixels' records, in pieces.
    pub records: Option<Vec<FrameRecords>>,
    /// Pixels interpolated by interpolants built in this frame.
    pub fresh: Vec<u32>,
}

pub use crate::render::records::NOT_SERVED;

/// A cell with this many times the cost rule's eye rays or more splits
/// instead of becoming a partial interpolant (when it leaves out more than
/// a quarter of the lights). The children along a shadow edge fail and are
/// traced, two shadow rays a pixel in the museum, so splitting saves fewer
/// than it seems: against 4, 16 interpolated 62.6% of the museum's first
/// frame instead of 60.2% with 46 614 cells built instead of 50 233, and
/// the same view again cast 1% more shadow rays in the same time.
const PARTIAL_SPLIT: usize = 16;

/// Eye rays per batch of a build round (`build_rounds`): enough cells to
/// keep the threads busy, few enough that their pixels and verdicts are a
/// small part of the frame's memory.
const BATCH_JOBS: usize = 1 << 16;

/// Eye rays per chunk of trees built together (`build_rounds`): the
/// samples of a chunk's trees are held until its last round.
const CHUNK_JOBS: usize = 1 << 16;

/// How a frame's builds are cut up: chunks of trees and batches of a
/// round, in eye rays. Other sizes than the defaults serve the test that
/// the cut changes nothing.
#[derive(Clone, Copy, Debug)]
pub(super) struct WorkSizes {
    pub chunk: usize,
    pub batch: usize,
}

impl Default for WorkSizes {
    fn default() -> Self {
        WorkSizes { chunk: CHUNK_JOBS, batch: BATCH_JOBS }
    }
}

/// An eye ray waiting for a cell: its pixel and its first hit on the
/// linetree's object. Its grid point is found again from the pixel where
/// it is needed (`Grid`), and the object is the tree's: 12 bytes, not 32,
/// as the waiting eye rays were held twice over (the image pass's runs,
/// then the groups) and made most of the frame's peak.
#[derive(Clone, Copy, Debug)]
struct Job {
    px: u32,
    t: f32,
    part: u32,
}

impl Job {
    fn new(px: u32, hit: Hit) -> Self {
        Job { px, t: hit.t, part: hit.part }
    }

    fn hit(self, key: TreeKey) -> Hit {
        Hit { t: self.t, object: key.0, part: self.part }
    }
}

/// The grid points of one linetree's waiting eye rays, found from their
/// pixels as `Locator::locate` found them (the same ray, the same
/// `EyeLines`, so the same bits).
struct Grid<'a> {
    eye: &'a EyeRays,
    w: u32,
    lines: EyeLines,
}

impl<'a> Grid<'a> {
    fn new(spaces: &[Option<Tiles>], eye: &'a EyeRays, w: u32, key: TreeKey) -> Self {
        Grid { eye, w, lines: Self::lines(spaces, key, eye.eye()) }
    }

    /// The eye lines of a linetree, as `Locator` makes them.
    fn lines(spaces: &[Option<Tiles>], key: TreeKey, eye: Vec3) -> EyeLines {
        let (space, fp) = super::build::tile_space(spaces, key);
        space.eye_lines(fp, eye)
    }

    /// The grid point of an eye ray, as `Locator::locate` finds it.
    fn point(lines: &EyeLines, ray: &Ray) -> [f32; 4] {
        lines.coords(ray.d).map(|x| x * GRID as f32)
    }

    fn of(&self, px: u32) -> [f32; 4] {
        self.at(&pixel_ray(self.eye, self.w, px))
    }

    fn at(&self, ray: &Ray) -> [f32; 4] {
        Self::point(&self.lines, ray)
    }
}

/// Pixels waiting on one empty leaf of one linetree.
struct Group {
    key: TreeKey,
    leaf: u32,
    jobs: Vec<Job>,
    /// Why the parent cell failed, if it did: pixels that a sparse child
    /// leaves to tracing are shown (and counted) under that reason.
    failed: Option<Reason>,
}

/// A pixel settled: interpolated (with its value, basis and server) or to
/// trace.
#[derive(Clone, Debug)]
struct Settled {
    /// The pixel and its first hit (what a job was, less its line).
    px: u32,
    hit: Hit,
    class: PixelClass,
    value: Vec3,
    basis: Vec3,
    served: u32,
    /// Each light's part, when its interpolant keeps them (boxed: every
    /// pixel a build settles is held until the frame's end, and inline
    /// parts were 52 of their 120 bytes).
    parts: Option<Box<[Vec3; MAX_SPLIT_LIGHTS]>>,
}

/// Where the build rounds put the pixels they settle: into the frame (a
/// partial frame has no image arrays and keeps its values in its records),
/// the builds' records, and the list to trace.
struct Sink<'a> {
    rgb: &'a mut [Vec3],
    class: &'a mut [PixelClass],
    /// Empty unless the frame reports servers.
    served: &'a mut [u32],
    built: Option<&'a mut FrameRecords>,
    to_trace: &'a mut Vec<(u32, Hit, PixelClass)>,
    fresh: &'a mut Vec<u32>,
    /// Eye rays of the interpolated pixels.
    primary: u64,
}

impl Sink<'_> {
    fn take(&mut self, settled: Vec<Settled>) {
        let whole = !self.rgb.is_empty();
        for s in settled {
            let px = s.px as usize;
            if whole {
                self.class[px] = s.class;
                self.rgb[px] = s.value;
            }
            if s.class == PixelClass::Interpolated {
                self.primary += 1;
                self.fresh.push(s.px);
                if let Some(v) = self.served.get_mut(px) {
                    *v = s.served;
                }
                if let Some(r) = self.built.as_deref_mut() {
                    r.interpolated(s.px, s.hit, s.value, s.basis, s.served, s.parts.as_ref().map(|p| &p[..]));
                }
            } else {
                self.to_trace.push((s.px, s.hit, s.class));
            }
        }
    }
}

/// A band's rows of the frame, written as its pixels settle (`Run::settle`):
/// pixel px at px − first.
pub(super) struct Rows<'a> {
    pub first: u32,
    pub rgb: &'a mut [Vec3],
    pub class: &'a mut [PixelClass],
    /// Empty unless the frame reports servers.
    pub served: &'a mut [u32],
}

/// What the image pass yields for one run of pixels of a row, or a band.
pub(super) struct Run<'a> {
    /// (pixel, value, class, server) of the pixels settled in the pass,
    /// where they are not written at once into `rows` (a band's list,
    /// then a serial scatter into the frame, and its pixel pass making
    /// its eye rays twice, were 5% of the museum's same-view frame without
    /// its traced pixels: 0.140 → 0.1325 s).
    settled: Vec<(u32, Vec3, PixelClass, u32)>,
    rows: Option<Rows<'a>>,
    /// Eye rays waiting for builds, and their (tree, leaf, count) in
    /// stretches as they came: neighbours mostly wait on one leaf, and a
    /// tree and leaf per pixel made the list 44 bytes a pixel, not 32.
    waiting: Vec<Job>,
    stretches: Vec<(TreeKey, u32, u32)>,
    pub counts: RayCounts,
    pub proven: usize,
    /// Pixels served by partial interpolants.
    pub partial: usize,
    pub records: Option<FrameRecords>,
    /// Eye rays the blocks did not cast.
    pub skipped: usize,
    /// Pixels that wait on a cell marked sparse in an earlier view.
    pub sparse_asked: usize,
    /// Whether pixels are traced (`FrameOptions::trace`).
    traces: bool,
}

impl<'a> Run<'a> {
    pub fn new(record: bool, lights: usize, traces: bool, rows: Option<Rows<'a>>) -> Self {
        Run {
            traces,
            settled: Vec::new(),
            rows,
            waiting: Vec::new(),
            stretches: Vec::new(),
            counts: RayCounts::default(),
            proven: 0,
            partial: 0,
            records: record.then(|| FrameRecords::new(lights)),
            skipped: 0,
            sparse_asked: 0,
        }
    }

    /// The run without the rows it wrote.
    fn unbound(self) -> Run<'static> {
        Run { rows: None, ..self }
    }

    /// A pixel settled in the image pass: its value, class and server.
    pub fn settle(&mut self, px: u32, v: Vec3, c: PixelClass, served: u32) {
        match self.rows.as_mut() {
            Some(r) => {
                let i = (px - r.first) as usize;
                r.rgb[i] = v;
                r.class[i] = c;
                if let Some(s) = r.served.get_mut(i) {
                    *s = served;
                }
            }
            None => self.settled.push((px, v, c, served)),
        }
    }

    /// A pixel traced, logged if records are kept.
    fn trace(&mut self, tracer: &Tracer, px: u32, c: PixelClass, ray: &Ray, hit: Option<Hit>) -> Vec3 {
        if !self.traces {
            return Vec3::ZERO;
        }
        match self.records.as_mut() {
            Some(r) => r.trace(tracer, px, c, ray, hit, &mut self.counts),
            None => tracer.radiance_hit(ray, hit, &mut self.counts),
        }
    }
}

/// The image pass's step for one pixel with its eye ray cast, for pixels in
/// order: neighbours mostly share a linetree and most of the path down it,
/// so the last ones are kept.
pub(super) struct PixelStep<'a> {
    ip: &'a Interpolator,
    scene: &'a Scene,
    tracer: &'a Tracer<'a>,
    last: Option<(TreeKey, Option<&'a Tree>)>,
    path: linetree::Path,
    locator: Locator,
    /// Whether the frame builds: if not, a pixel that would wait for a
    /// build is traced at once, as the build rounds would trace it.
    builds: bool,
}

impl<'a> PixelStep<'a> {
    pub fn new(ip: &'a Interpolator, scene: &'a Scene, tracer: &'a Tracer<'a>, eye: Vec3, builds: bool) -> Self {
        PixelStep { ip, scene, tracer, last: None, path: linetree::Path::new(), locator: Locator::new(eye), builds }
    }

    /// A pixel whose cell has no interpolant: waiting for a build, or
    /// traced now when none comes (of the class the build rounds give).
    fn unbuilt(&self, run: &mut Run, key: TreeKey, leaf: u32, job: Job, failed: Option<Reason>, ray: &Ray) {
        if self.builds {
            run.waiting.push(job);
            match run.stretches.last_mut() {
                Some((k, l, n)) if (*k, *l) == (key, leaf) => *n += 1,
                _ => run.stretches.push((key, leaf, 1)),
            }
        } else {
            let c = failed.map_or(PixelClass::Cheaper, PixelClass::Failed);
            let v = run.trace(self.tracer, job.px, c, ray, Some(job.hit(key)));
            run.settle(job.px, v, c, NOT_SERVED);
        }
    }

    /// Interpolated at once, traced at once, or left waiting for a build.
    pub fn pixel(&mut self, run: &mut Run, px: u32, ray: &Ray, hit: Option<Hit>) {
        let ip = self.ip;
        let located = hit.and_then(|h| self.locator.locate(self.scene, &ip.spaces, ray, h).map(|(k, q)| (k, q, h)));
        let Some((key, q, hit)) = located else {
            let v = run.trace(self.tracer, px, PixelClass::Never, ray, hit);
            run.settle(px, v, PixelClass::Never, NOT_SERVED);
            return;
        };
        // A waiting job keeps no grid point: `Grid` must find this one.
        #[cfg(test)]
        assert_eq!(Grid::point(&Grid::lines(&ip.spaces, key, ray.o), ray).map(f32::to_bits), q.map(f32::to_bits));
        let tree = match self.last {
            Some((k, t)) if k == key => t,
            _ => {
                self.path.clear();
                ip.trees.get(&key)
            }
        };
        self.last = Some((key, tree));
        let Some(t) = tree else {
            // No tree yet: its root.
            self.unbuilt(run, key, 0, Job::new(px, hit), None, ray);
            return;
        };
        let leaf = t.lines.find_from(&mut self.path, q);
        let state = t.lines.state(leaf);
        if waits(&state, ip.view, ip.scale_since) {
            let failed = match state {
                State::Sparse(_, r) => {
                    run.sparse_asked += 1;
                    r
                }
                _ => None,
            };
            self.unbuilt(run, key, leaf, Job::new(px, hit), failed, ray);
            return;
        }
        match state {
            State::Leaf(k) => {
                let it = t.lines.interpolant(k);
                it.touch(ip.frame);
                run.counts.primary += 1;
                run.proven += it.proven as usize;
                run.partial += (it.exact != 0) as usize;
                let cell = self.path.last().expect("found").1;
                let (v, basis, rho) = interpolate(it, cell.local(q), self.tracer, ray, hit, &mut run.counts);
                let served = it.deps.unwrap_or(NOT_SERVED);
                run.settle(px, v, PixelClass::Interpolated, served);
                if let Some(r) = run.records.as_mut() {
                    let parts = it.relight.as_ref().map(|rl| rl.parts(cell.local(q), rho));
                    r.interpolated(px, hit, v, basis, served, parts.as_ref().map(|p| &p[..]));
                }
            }
            other => {
                let c = match other {
                    State::Failed(r) | State::Sparse(_, Some(r)) => PixelClass::Failed(r),
                    _ => PixelClass::Cheaper,
                };
                let v = run.trace(self.tracer, px, c, ray, Some(hit));
                run.settle(px, v, c, NOT_SERVED);
            }
        }
    }
}

/// A built cell's outcome, with its pixels interpolated or partitioned.
enum Verdict {
    Accepted {
        key: TreeKey,
        leaf: u32,
        it: Box<Interpolant>,
        deps: Option<Box<super::deps::Deps>>,
        px: Vec<Settled>,
        /// The shadow rays its pixels cast (partial interpolants).
        counts: RayCounts,
    },
    Split {
        key: TreeKey,
        leaf: u32,
        reason: Reason,
        parts: Box<Parts>,
    },
    Failed {
        key: TreeKey,
        leaf: u32,
        reason: Reason,
        jobs: Vec<Job>,
    },
}

/// A cell's jobs among its 16 children, in pixel order: a list for each
/// child given at least `min` of them, and the jobs of the others (too
/// sparse to build: traced) in one list with their child. Most children of
/// a failed cell are that sparse, and a list each was most of the cost of
/// splitting (an allocation per child, then a copy to trace them).
struct Parts {
    lists: [Vec<Job>; 16],
    sparse: Vec<(u8, Job)>,
}

fn partition(cell: &Cell, jobs: Vec<Job>, min: usize, grid: &Grid) -> Parts {
    let which: Vec<u8> = jobs.iter().map(|j| cell.child_of(grid.of(j.px)) as u8).collect();
    let mut count = [0usize; 16];
    for &c in &which {
        count[c as usize] += 1;
    }
    let kept = |c: usize| count[c] >= min;
    let mut lists: [Vec<Job>; 16] =
        std::array::from_fn(|c| if kept(c) { Vec::with_capacity(count[c]) } else { Vec::new() });
    let mut sparse = Vec::with_capacity((0..16).filter(|&c| !kept(c)).map(|c| count[c]).sum());
    for (j, c) in jobs.into_iter().zip(which) {
        if kept(c as usize) {
            lists[c as usize].push(j);
        } else {
            sparse.push((c, j));
        }
    }
    Parts { lists, sparse }
}

/// Views a sparse mark holds for at one scale.
pub const SPARSE_VIEWS: u32 = 8;

/// Whether a pixel reaching a leaf in this state waits for a build.
///
/// A sparse cell got fewer than `min_pixels` eye rays in the view that
/// marked it. A view of the same scale (resolution, field of view, region)
/// from a camera moved a little puts about as many there, and asking again
/// cost more than all it gained: after the museum's 0.2 ft step, 0.5 M
/// pixels waited on such cells, were grouped and counted again, and 6.5%
/// of them got an interpolant. So a mark holds at one scale for
/// `SPARSE_VIEWS` views (a camera walking closer brings cells their pixels
/// within that many frames), and a new scale asks again at once.
fn waits(state: &State, view: u32, scale_since: u32) -> bool {
    match state {
        State::Empty => true,
        State::Sparse(v, _) => {
            let age = view.wrapping_sub(*v);
            age > view.wrapping_sub(scale_since) || age >= SPARSE_VIEWS
        }
        _ => false,
    }
}

/// `locate` for rays from one eye: the line coordinates of the last
/// linetree's eye rays (`EyeLines`: one division a ray instead of six) are
/// kept, as neighbouring pixels mostly share a linetree.
pub(super) struct Locator {
    eye: Vec3,
    last: Option<(u32, u32, FacePair, EyeLines)>,
}

impl Locator {
    pub fn new(eye: Vec3) -> Self {
        Locator { eye, last: None }
    }

    /// As `locate`, for a ray from the eye (any other ray goes to `locate`).
    pub fn locate(
        &mut self,
        scene: &Scene,
        spaces: &[Option<Tiles>],
        ray: &Ray,
        hit: Hit,
    ) -> Option<(TreeKey, [f32; 4])> {
        if ray.o != self.eye {
            return locate(scene, spaces, ray, hit);
        }
        let tiles = spaces.get(hit.object as usize)?.as_ref()?;
        let p = ray.at(hit.t);
        let tile = tiles.tile_of(p);
        let fp = FacePair::of(ray.d)?;
        let lines = match &self.last {
            Some((o, t, f, l)) if (*o, *t, *f) == (hit.object, tile, fp) => l,
            _ => {
                let l = tiles.space(tile).eye_lines(fp, self.eye);
                &self.last.insert((hit.object, tile, fp, l)).3
            }
        };
        let q = lines.coords(ray.d);
        finish(scene, tiles, tile, fp, q, ray, hit)
    }
}

/// The linetree and grid point of an eye ray's line, if its object takes
/// interpolants and the eye is outside the line-space box.
pub(super) fn locate(scene: &Scene, spaces: &[Option<Tiles>], ray: &Ray, hit: Hit) -> Option<(TreeKey, [f32; 4])> {
    let tiles = spaces.get(hit.object as usize)?.as_ref()?;
    let tile = tiles.tile_of(ray.at(hit.t));
    let (fp, q) = tiles.space(tile).coords(ray)?;
    finish(scene, tiles, tile, fp, q, ray, hit)
}

/// `locate` given the tile and the line's coordinates.
fn finish(
    scene: &Scene,
    tiles: &Tiles,
    tile: u32,
    fp: FacePair,
    q: [f32; 4],
    ray: &Ray,
    hit: Hit,
) -> Option<(TreeKey, [f32; 4])> {
    let p = ray.at(hit.t);
    let space = tiles.space(tile);
    let prim = &scene.object(hit.object).prim;
    // A box's pixels go by the face they see (`TreeKey`).
    let face = prim.has_faces().then_some(hit.part);
    let g = q.map(|x| x * GRID as f32);
    if !g.iter().all(|x| (0.0..=GRID as f32).contains(x)) {
        return None;
    }
    // An interpolant holds the radiance at its lines' first hits on o (or
    // on its face's plane), whatever stands before o. An eye inside the
    // tile's box (a camera on a ground plane) sees that hit only if it is
    // outside o: check that the line, entering at the front face, first
    // meets o where the eye does.
    if space.contains(ray.o) {
        let line = space.ray(fp, q);
        let (t, _) = prim.hit_on(&line, face)?;
        // To rounding: the two hits come from rays that start apart.
        let tolerance = 1e-5 * ((p - ray.o).length() + crate::math::max_abs(p));
        if (line.at(t) - p).length() > tolerance {
            return None;
        }
    }
    Some((super::tree_key(hit.object, tile, face, fp), g))
}

/// A pixel's own diffuse reflectance and texture factor (a texture stays
/// sharp): ρd = diffuse · tex.
fn diffuse_terms(scene: &Scene, ray: &Ray, h: Hit) -> (Vec3, Vec3) {
    let o = scene.object(h.object);
    let m = &scene.materials[o.material];
    match m.texture {
        Some(t) => {
            let tex = scene.textures[t].eval(o.prim.surface(ray, h.t, h.part).uv);
            (m.diffuse * tex, tex)
        }
        None => (m.diffuse, Vec3::ONE),
    }
}

/// An interpolated pixel: its radiance ρd·D + R, its basis tex·D, its ρd.
fn interpolate(
    it: &Interpolant,
    local: [f32; 4],
    tracer: &Tracer,
    ray: &Ray,
    hit: Hit,
    counts: &mut RayCounts,
) -> (Vec3, Vec3, Vec3) {
    let ((d, r), (rho, tex)) = with_exact(it, tracer, ray, hit, it.eval_parts(local), counts);
    (rho * d + r, tex * d, rho)
}

/// D and R with the lights a partial interpolant left out added back, each
/// through the pixel's own shadow ray; and the pixel's ρd and texture factor
/// (`diffuse_terms`; where lights are added back, their shading finds them).
pub(super) fn with_exact(
    it: &Interpolant,
    tracer: &Tracer,
    ray: &Ray,
    hit: Hit,
    (d, r): (Vec3, Vec3),
    counts: &mut RayCounts,
) -> ((Vec3, Vec3), (Vec3, Vec3)) {
    if it.exact == 0 {
        return ((d, r), diffuse_terms(tracer.scene, ray, hit));
    }
    let ((c, dd), (rho, tex)) = tracer.direct_among(ray, hit, it.exact, it.shadows.get(), counts);
    ((d + dd, r + c - rho * dd), (rho, tex))
}

/// The objects a pixel's shadow ray to a light of `exact` could meet: those
/// whose boxes (padded as the backends pad them) meet the shaft from the
/// hit region, grown by the tracer's offset (the rays start above their
/// hits), to the light. Unknown where something transmits (shadow rays
/// then cross what they meet), or a mesh is met (its triangles are the
/// backend's own), or more than `ShadowList::MAX` are.
fn shadow_list(tracer: &Tracer, index: &BoxIndex, hits: &Aabb, exact: u32) -> ShadowList {
    let scene = tracer.scene;
    if exact == 0 || tracer.transmits() || hits.is_empty() {
        return ShadowList::NONE;
    }
    let far = crate::math::max_abs(hits.min).max(crate::math::max_abs(hits.max));
    let from = hits.padded(0.0, 2.0 * crate::trace::spawn_offset(Vec3::splat(far), tracer.scale));
    let mut found: Vec<u32> = Vec::new();
    for (_, light) in scene.lights.iter().enumerate().take(32).filter(|(l, _)| exact & (1 << l) != 0) {
        let shaft = Shaft::new(from, Aabb::new(light.position, light.position));
        let mut more = false;
        index.query(&crate::accel::traversal_bounds(shaft.bounds), |o| {
            if !found.contains(&o) && shaft.overlaps(&crate::accel::traversal_bounds(index.bounds(o))) {
                more = found.len() == ShadowList::MAX || scene.object(o).prim.is_mesh();
                found.push(o);
            }
            !more
        });
        if more {
            return ShadowList::NONE;
        }
    }
    ShadowList::of(&found)
}

fn pixel_ray(eye: &EyeRays, w: u32, px: u32) -> Ray {
    eye.ray((px % w) as f32 + 0.5, (px / w) as f32 + 0.5)
}

impl Interpolator {
    /// Renders a frame, interpolating where it may. Returns the frame, its
    /// statistics and the class of every pixel.
    pub fn render(
        &mut self,
        scene: &Scene,
        accel: &dyn Accel,
        width: u32,
        height: u32,
        threads: usize,
    ) -> (Frame, FrameStats, InterpStats, Vec<PixelClass>) {
        let out = self.render_with(scene, accel, &FrameOptions::new(width, height, threads));
        (out.frame, out.stats, out.interp, out.classes)
    }

    /// Renders as `opts` asks.
    pub fn render_with(&mut self, scene: &Scene, accel: &dyn Accel, opts: &FrameOptions) -> FrameOutput {
        run_in_pool(opts.threads, || self.render_frame(scene, accel, opts))
    }

    fn render_frame(&mut self, scene: &Scene, accel: &dyn Accel, opts: &FrameOptions) -> FrameOutput {
        let start = Instant::now();
        self.frame += 1;
        let (w, h, eye) = Region::frame_rays(&scene.camera, opts.width, opts.height, opts.region);
        let camera = Camera { width: opts.width, height: opts.height, ..scene.camera.clone() };
        let n = (w as usize) * (h as usize);
        // A partial frame keeps its values in its records alone.
        let compact = opts.pixels.is_some();
        let record = opts.record || compact;
        let full = if compact { 0 } else { n };
        let tracer = Tracer::new(scene, accel);
        // Cells too sparse to build are marked with their view; the marks
        // hold while the scale does (`waits`).
        let view = (camera, opts.region);
        if self.last_camera.as_ref() != Some(&view) {
            // Wraps after 2^32 views; a mark that old is long overwritten.
            self.view = self.view.wrapping_add(1);
            self.sight = self.sight.wrapping_add(1);
            let scale = |(c, r): &(Camera, Option<Region>)| (c.width, c.height, c.fov.to_bits(), *r);
            if self.last_camera.as_ref().map(scale) != Some(scale(&view)) {
                self.scale_since = self.view;
            }
            self.last_camera = Some(view);
        }
        let mut stats = InterpStats { epsilon: self.params.epsilon, ..Default::default() };
        let mut fs = FrameStats::default();
        let mut rgb = vec![Vec3::ZERO; full];
        let mut class = vec![PixelClass::Never; full];
        let mut served = if opts.served { vec![NOT_SERVED; full] } else { Vec::new() };

        // 1. The image pass.
        let runs =
            self.image_pass(scene, accel, &tracer, &eye, (w, h), opts, record, (&mut rgb, &mut class, &mut served));
        // Done with the rows the bands wrote.
        let runs: Vec<Run<'static>> = runs.into_iter().map(Run::unbound).collect();
        let mut waiting = Vec::with_capacity(runs.len());
        let mut pieces = Vec::with_capacity(runs.len() + 1);
        for run in runs {
            fs.rays += run.counts;
            stats.interpolated_proven += run.proven;
            stats.interpolated_partial += run.partial;
            stats.eye_rays_skipped += run.skipped;
            stats.sparse_asked += run.sparse_asked;
            pieces.extend(run.records);
            for (px, v, c, s) in run.settled.into_iter().filter(|_| !compact) {
                rgb[px as usize] = v;
                class[px as usize] = c;
                if opts.served {
                    served[px as usize] = s;
                }
            }
            waiting.push((run.waiting, run.stretches));
        }
        stats.seconds.image_pass = start.elapsed().as_secs_f64();

        // 2. The waiting pixels by linetree and leaf, in pixel order within
        // each: the stretches sorted, then each leaf's copied out of the runs
        // (one list of them all, then its groups, held every eye ray twice
        // over, 44 bytes and 32).
        let lookup_start = Instant::now();
        let mut index: Vec<(TreeKey, u32, u32, u32, u32)> = Vec::new();
        for (r, (_, stretches)) in waiting.iter().enumerate() {
            let mut start = 0;
            for &(key, leaf, n) in stretches {
                index.push((key, leaf, r as u32, start, n));
                start += n;
            }
        }
        index.par_sort_unstable_by_key(|&(key, leaf, r, start, _)| (key, leaf, r, start));
        let groups: Vec<Group> = index
            .chunk_by(|a, b| (a.0, a.1) == (b.0, b.1))
            .map(|stretches| {
                let (key, leaf) = (stretches[0].0, stretches[0].1);
                let failed = match self.trees.get(&key).map(|t| t.lines.state(leaf)) {
                    Some(State::Sparse(_, r)) => r,
                    _ => None,
                };
                let mut jobs = Vec::with_capacity(stretches.iter().map(|s| s.4 as usize).sum());
                for &(_, _, r, start, n) in stretches {
                    jobs.extend_from_slice(&waiting[r as usize].0[start as usize..(start + n) as usize]);
                }
                // Runs are rows or bands in order; a band visits its pixels
                // block by block.
                if !jobs.is_sorted_by_key(|j: &Job| j.px) {
                    jobs.sort_unstable_by_key(|j| j.px);
                }
                Group { key, leaf, jobs, failed }
            })
            .collect();
        drop(waiting);
        stats.seconds.lookup += lookup_start.elapsed().as_secs_f64();

        // 3. Build rounds, each round's settled pixels written out as it
        // ends (held to the frame's end, they were its largest allocation).
        let mut to_trace: Vec<(u32, Hit, PixelClass)> = Vec::new();
        let mut fresh = Vec::new();
        // The interpolated pixels of the builds, recorded in one piece.
        let mut built = record.then(|| FrameRecords::new(scene.lights.len()));
        let mut sink = Sink {
            rgb: &mut rgb,
            class: &mut class,
            served: &mut served,
            built: built.as_mut(),
            to_trace: &mut to_trace,
            fresh: &mut fresh,
            primary: 0,
        };
        let (sample_counts, pixel_counts) =
            self.build_rounds(scene, &tracer, &eye, w, groups, opts.builds, &mut stats, &mut sink);
        fs.rays.primary += sink.primary;

        // 4. Trace the pixels that waited and got no interpolant.
        let trace_start = Instant::now();
        let lights = scene.lights.len();
        if !opts.trace {
            to_trace.clear();
        }
        let traced: Vec<(Vec<Vec3>, RayCounts, Option<FrameRecords>)> = to_trace
            .par_chunks(256)
            .map(|chunk| {
                let mut counts = RayCounts::default();
                let mut rec = record.then(|| {
                    let mut r = FrameRecords::new(lights);
                    r.reserve(chunk.len(), 2);
                    r
                });
                let v = chunk
                    .iter()
                    .map(|&(px, hit, c)| {
                        let ray = pixel_ray(&eye, w, px);
                        match rec.as_mut() {
                            Some(r) => r.trace(&tracer, px, c, &ray, Some(hit), &mut counts),
                            None => tracer.radiance_hit(&ray, Some(hit), &mut counts),
                        }
                    })
                    .collect();
                (v, counts, rec)
            })
            .collect();
        for (chunk, (v, counts, rec)) in to_trace.chunks(256).zip(traced) {
            for (&(px, _, _), v) in chunk.iter().zip(v).filter(|_| !compact) {
                rgb[px as usize] = v;
            }
            fs.rays += counts;
            pieces.extend(rec);
        }
        pieces.extend(built);
        let records = record.then_some(pieces);
        fs.rays += sample_counts;
        fs.rays += pixel_counts;
        stats.sample_rays = sample_counts;
        stats.seconds.trace = trace_start.elapsed().as_secs_f64();

        // 5. Samples serve the builds of this frame only (their peak is
        // reported); the trees give back room they grew into; the cap;
        // statistics.
        if opts.builds {
            let mut held = 0;
            for t in self.trees.values_mut() {
                held += t.sample_bytes();
                t.end_builds();
            }
            stats.sample_bytes = stats.sample_bytes.max(held);
        }
        (stats.evicted, stats.evicted_handles) = self.enforce_memory_limit();
        let mut by_class: BTreeMap<PixelClass, usize> = BTreeMap::new();
        let classes: Vec<&[PixelClass]> = match (&records, compact) {
            (Some(r), true) => r.iter().map(|p| &p.classes[..]).collect(),
            _ => vec![&class],
        };
        // By runs of one class: a map entry per pixel cost milliseconds.
        for run in classes.iter().flat_map(|c| c.chunk_by(|a, b| a == b)) {
            *by_class.entry(run[0]).or_default() += run.len();
            stats.pixels += run.len();
        }
        stats.interpolated = by_class.get(&PixelClass::Interpolated).copied().unwrap_or(0);
        stats.interpolated_fraction = stats.interpolated as f64 / stats.pixels.max(1) as f64;
        for (c, k) in by_class {
            let name = match c {
                PixelClass::Failed(r) => format!("failed_{r:?}"),
                other => format!("{other:?}"),
            };
            stats.classes.insert(name.to_lowercase(), k);
        }
        stats.interpolants = self.interpolant_count();
        let m = self.memory();
        (stats.interpolant_bytes, stats.linetree_bytes, stats.deps_bytes, stats.rst_bytes) =
            (m.interpolants, m.linetrees, m.deps, m.rsts);
        fs.seconds = start.elapsed().as_secs_f64();
        fresh.sort_unstable();
        FrameOutput {
            frame: Frame { width: w, height: h, rgb: rgb.into() },
            stats: fs,
            interp: stats,
            classes: class,
            served,
            records,
            fresh,
        }
    }

    /// Step 1 (on the w × h image rendered): on a whole frame with interpolants to reuse, bands of
    /// blocks (`blocks`); otherwise a parallel pass over runs of pixels
    /// (whole rows, or the pixels asked for), their eye rays cast in 16-ray
    /// packets.
    #[allow(clippy::too_many_arguments)]
    fn image_pass<'a>(
        &'a self,
        scene: &Scene,
        accel: &dyn Accel,
        tracer: &Tracer,
        eye: &EyeRays,
        (w, h): (u32, u32),
        opts: &FrameOptions,
        record: bool,
        (rgb, class, served): (&'a mut [Vec3], &'a mut [PixelClass], &'a mut [u32]),
    ) -> Vec<Run<'a>> {
        let lights = scene.lights.len();
        if opts.blocks && opts.pixels.is_none() && self.interpolant_count() > 0 {
            // Bands write their rows of the frame as they go.
            let band = (BLOCK * w) as usize;
            let served: Vec<&mut [u32]> = match served.is_empty() {
                true => (0..h.div_ceil(BLOCK)).map(|_| &mut [][..]).collect(),
                false => served.chunks_mut(band).collect(),
            };
            return rgb
                .par_chunks_mut(band)
                .zip(class.par_chunks_mut(band))
                .zip(served)
                .enumerate()
                .map(|(j, ((rgb, class), served))| {
                    let j = j as u32;
                    let rows = Rows { first: j * BLOCK * w, rgb, class, served };
                    self.band(scene, accel, tracer, eye, (w, h), j, record, opts.builds, opts.trace, rows)
                })
                .collect();
        }
        let runs = pixel_runs(w, h, opts.pixels.as_deref());
        batch_runs(&runs)
            .par_iter()
            .map(|batch| {
                let mut run = Run::new(record, lights, opts.trace, None);
                let n = batch.iter().map(|(_, xs)| xs.len()).sum();
                if let Some(r) = run.records.as_mut() {
                    r.reserve(n, 2);
                }
                run.waiting.reserve(n);
                let mut step = PixelStep::new(self, scene, tracer, eye.eye(), opts.builds);
                for (y, xs) in *batch {
                    let rays: Vec<Ray> = xs.iter().map(|&x| eye.ray(x as f32 + 0.5, *y as f32 + 0.5)).collect();
                    let mut hits: Vec<Option<Hit>> = vec![None; rays.len()];
                    for (r, h) in rays.chunks(16).zip(hits.chunks_mut(16)) {
                        accel.intersect_many(r, h, true);
                    }
                    for ((&x, ray), &hit) in xs.iter().zip(&rays).zip(&hits) {
                        step.pixel(&mut run, y * w + x, ray, hit);
                    }
                }
                run
            })
            .collect()
    }

    /// Step 3: settle each waiting group (split cells above the minimum
    /// depth, give up on those too small to pay), build the rest together,
    /// then interpolate their pixels or pass them down to the children.
    #[allow(clippy::too_many_arguments)]
    fn build_rounds(
        &mut self,
        scene: &Scene,
        tracer: &Tracer,
        eye: &EyeRays,
        w: u32,
        groups: Vec<Group>,
        builds: bool,
        stats: &mut InterpStats,
        done: &mut Sink,
    ) -> (RayCounts, RayCounts) {
        let params = self.params;
        let batch_jobs = self.work.batch;
        let view = self.view;
        // The sample rays, and the shadow rays of pixels that partial
        // interpolants served.
        let mut counts = (RayCounts::default(), RayCounts::default());
        if !builds {
            // Nothing is built: these pixels are traced.
            for g in groups {
                let class = g.failed.map_or(PixelClass::Cheaper, PixelClass::Failed);
                done.take(g.jobs.iter().map(|&j| to_trace(j, g.key, class)).collect());
            }
            return counts;
        }
        // Trees built this frame whose samples are still held.
        let mut open: Vec<TreeKey> = Vec::new();
        let mut capped = false;
        // The trees in chunks, each built to the end before the next: only
        // one chunk's samples are held at once. A tree's builds are its
        // own, so the chunks change nothing but the order of work.
        let limit = self.params.memory_limit;
        for mut groups in tree_chunks(groups, self.work.chunk) {
            // What the chunks before keep counts against the cap too.
            capped |= limit > 0 && self.memory().total() > limit;
            if capped {
                for g in groups {
                    stats.capped += g.jobs.len();
                    done.take(g.jobs.iter().map(|&j| to_trace(j, g.key, PixelClass::Cheaper)).collect());
                }
                continue;
            }
            while !groups.is_empty() {
                // Each round by tree, the trees in parallel: a tree's leaves
                // split and change under it alone, and its groups come out in
                // the order they went in (the frame is the same on any number
                // of threads).
                let settle_start = Instant::now();
                let runs = by_tree(groups);
                let grids: Vec<Grid> = runs.iter().map(|(k, _)| Grid::new(&self.spaces, eye, w, *k)).collect();
                let settled: Vec<(Vec<Settled>, Vec<Group>)> = self
                    .trees_of(&runs)
                    .into_par_iter()
                    .zip(runs)
                    .zip(grids)
                    .map(|((tree, (_, gs)), grid)| settle(tree, gs, &params, view, &grid))
                    .collect();
                let mut waiting: Vec<Group> = Vec::new();
                for (d, wt) in settled {
                    done.take(d);
                    waiting.extend(wt);
                }
                stats.seconds.lookup += settle_start.elapsed().as_secs_f64();
                if waiting.is_empty() {
                    break;
                }
                // The round's cells in batches of about `BATCH_JOBS` eye rays,
                // each built, judged and written out before the next: the
                // round's settled pixels and verdicts, held at once, were the
                // frame's largest allocation. A cell's verdict is its own and
                // the batches keep the round's order, so the frame is the same.
                groups = Vec::new();
                let mut keys: Vec<TreeKey> = Vec::new();
                let mut rest = waiting.into_iter().peekable();
                while rest.peek().is_some() {
                    let mut jobs = 0;
                    let batch: Vec<Group> = std::iter::from_fn(|| {
                        (jobs < batch_jobs).then(|| rest.next()).flatten().inspect(|g| jobs += g.jobs.len())
                    })
                    .collect();
                    let (next, touched) = self.build_batch(scene, tracer, eye, w, batch, stats, done, &mut counts);
                    groups.extend(next);
                    keys.extend(touched);
                }
                let tail_start = Instant::now();
                // A tree with no group left is done building for the frame: its
                // samples serve no other tree, and go now, not at the frame's
                // end (the museum's held 119 MB at the end, 47 MB of them in
                // trees still building). Groups come in tree order.
                let mut going: Vec<TreeKey> = groups.iter().map(|g| g.key).collect();
                going.dedup();
                open.extend(keys);
                open.sort_unstable();
                open.dedup();
                let mut held = 0;
                open.retain(|k| {
                    let t = self.trees.get_mut(k).expect("built this frame");
                    held += t.sample_bytes();
                    let more = going.binary_search(k).is_ok();
                    if !more {
                        t.end_builds();
                    }
                    more
                });
                stats.sample_bytes = stats.sample_bytes.max(held);
                // The memory cap covers samples too: once what the frame holds
                // passes it, the cells still waiting are not built and their
                // pixels are traced. It is asked after each round, so a frame
                // can pass the cap by one round's samples.
                if limit > 0 && !groups.is_empty() && self.memory().total() > limit {
                    for k in open.drain(..) {
                        self.trees.get_mut(&k).expect("built this frame").end_builds();
                    }
                    for g in std::mem::take(&mut groups) {
                        stats.capped += g.jobs.len();
                        done.take(g.jobs.iter().map(|&j| to_trace(j, g.key, PixelClass::Cheaper)).collect());
                    }
                    capped = true;
                }
                stats.seconds.lookup += tail_start.elapsed().as_secs_f64();
            }
        }
        counts
    }

    /// One batch of a build round: its cells built and judged, their
    /// verdicts applied and their settled pixels written out. Returns the
    /// groups passed down to children, and the trees it built in. `totals`
    /// gathers the sample rays and the partial pixels' shadow rays.
    #[allow(clippy::too_many_arguments)]
    fn build_batch(
        &mut self,
        scene: &Scene,
        tracer: &Tracer,
        eye: &EyeRays,
        w: u32,
        batch: Vec<Group>,
        stats: &mut InterpStats,
        done: &mut Sink,
        totals: &mut (RayCounts, RayCounts),
    ) -> (Vec<Group>, Vec<TreeKey>) {
        let params = self.params;
        let (view, frame_no, record) = (self.view, self.frame, self.edits.is_some());
        // A cell with many eye rays is split rather than made partial,
        // unless it leaves out few of the lights: a partial interpolant
        // costs each pixel those lights' shadow rays, and most of its
        // children would need none (`PARTIAL_SPLIT`).
        let builds: Vec<Build> = batch
            .iter()
            .map(|g| {
                let depth = self.trees[&g.key].lines.cell(g.leaf).depth;
                let partial = g.jobs.len() < PARTIAL_SPLIT * params.min_pixels || depth >= params.max_depth;
                Build { key: g.key, leaf: g.leaf, partial }
            })
            .collect();
        // Rays to the background are clipped to the world box; with
        // edits tracked, to the ray segment trees' box, which an edit
        // never reaches past without every interpolant going (a box
        // that shrank with a deletion would leave tunnels short).
        let world = match &self.edits {
            Some(e) => e.rsts.bounds(),
            None => scene.bounds().padded(0.01, 1e-6),
        };
        let ctx = predicate::Context {
            scene,
            index: &self.index,
            interner: &self.interner,
            world,
            epsilon: params.epsilon,
            tau: params.tau,
            scale: tracer.scale,
            relight: record && scene.lights.len() <= crate::trace::MAX_SPLIT_LIGHTS,
            partial: !record,
        };
        let (outcomes, counts) =
            build_cells(&mut self.trees, &self.spaces, &ctx, tracer, &builds, record, &mut stats.seconds);
        totals.0 += counts;
        stats.cells_built += builds.len();
        // Interpolate or partition in parallel; dependencies indexed in
        // order (the ray segment trees are one); then each tree takes
        // its verdicts, the trees in parallel.
        let apply_start = Instant::now();
        let mut verdicts = judge(
            &self.trees,
            &self.spaces,
            &self.index,
            tracer,
            eye,
            w,
            batch,
            outcomes,
            params.max_depth,
            params.min_pixels,
            frame_no,
        );
        for v in verdicts.iter_mut() {
            match v {
                Verdict::Accepted { key, leaf, it, deps, px, counts } => {
                    totals.1 += *counts;
                    stats.interpolated_proven += if it.proven { px.len() } else { 0 };
                    stats.cells_proven += it.proven as usize;
                    stats.interpolated_partial += if it.exact != 0 { px.len() } else { 0 };
                    stats.cells_partial += (it.exact != 0) as usize;
                    stats.cells_shadow_listed += it.shadows.get().is_some() as usize;
                    stats.interpolants_built += 1;
                    if let (Some(e), Some(d)) = (&mut self.edits, deps.take()) {
                        let index_start = Instant::now();
                        it.deps = Some(e.add(Owner { key: *key, node: *leaf }, *d));
                        stats.seconds.index += index_start.elapsed().as_secs_f64();
                    }
                }
                Verdict::Split { reason, .. } | Verdict::Failed { reason, .. } => {
                    *stats.failures.entry(format!("{reason:?}")).or_default() += 1;
                }
            }
        }
        let runs = by_tree(verdicts);
        let keys: Vec<TreeKey> = runs.iter().map(|r| r.0).collect();
        let applied: Vec<(Vec<Settled>, Vec<Group>)> =
            self.trees_of(&runs).into_par_iter().zip(runs).map(|(tree, (_, vs))| apply(tree, vs, view)).collect();
        let mut groups = Vec::new();
        for (d, g) in applied {
            done.take(d);
            groups.extend(g);
        }
        stats.seconds.lookup += apply_start.elapsed().as_secs_f64();
        (groups, keys)
    }
}

/// Groups (in tree order) cut into chunks of whole trees of about `jobs`
/// eye rays each.
fn tree_chunks(groups: Vec<Group>, jobs: usize) -> Vec<Vec<Group>> {
    let mut chunks: Vec<Vec<Group>> = Vec::new();
    let mut n = 0;
    for g in groups {
        let same_tree = chunks.last().and_then(|c| c.last()).is_some_and(|l| l.key == g.key);
        if chunks.is_empty() || (n >= jobs && !same_tree) {
            chunks.push(Vec::new());
            n = 0;
        }
        n += g.jobs.len();
        chunks.last_mut().expect("pushed").push(g);
    }
    chunks
}

/// A pixel settled to be traced.
fn to_trace(job: Job, key: TreeKey, class: PixelClass) -> Settled {
    Settled {
        px: job.px,
        hit: job.hit(key),
        class,
        value: Vec3::ZERO,
        basis: Vec3::ZERO,
        served: NOT_SERVED,
        parts: None,
    }
}

/// What belongs to one linetree.
trait OfTree {
    fn key(&self) -> TreeKey;
}

impl OfTree for Group {
    fn key(&self) -> TreeKey {
        self.key
    }
}

impl OfTree for Verdict {
    fn key(&self) -> TreeKey {
        match self {
            Verdict::Accepted { key, .. } | Verdict::Split { key, .. } | Verdict::Failed { key, .. } => *key,
        }
    }
}

/// Items by tree, the trees in key order, each tree's items in the order
/// they came.
fn by_tree<T: OfTree>(mut items: Vec<T>) -> Vec<(TreeKey, Vec<T>)> {
    items.sort_by_key(|x| x.key());
    let mut runs: Vec<(TreeKey, Vec<T>)> = Vec::new();
    for x in items {
        match runs.last_mut() {
            Some((k, v)) if *k == x.key() => v.push(x),
            _ => runs.push((x.key(), vec![x])),
        }
    }
    runs
}

impl Interpolator {
    /// The trees of `runs`, in their order (created if new).
    fn trees_of<T>(&mut self, runs: &[(TreeKey, Vec<T>)]) -> Vec<&mut Tree> {
        for (k, _) in runs {
            self.trees.entry(*k).or_default();
        }
        let mut refs: Vec<(&TreeKey, &mut Tree)> =
            self.trees.iter_mut().filter(|(k, _)| runs.binary_search_by_key(*k, |r| r.0).is_ok()).collect();
        refs.sort_unstable_by_key(|(k, _)| **k);
        refs.into_iter().map(|(_, t)| t).collect()
    }
}

/// A tree's groups before a round of builds: cells above the minimum depth
/// split, leaves with too few pixels to build marked sparse and their
/// pixels left to tracing; the rest wait for a build.
fn settle(
    tree: &mut Tree,
    groups: Vec<Group>,
    params: &super::Params,
    view: u32,
    grid: &Grid,
) -> (Vec<Settled>, Vec<Group>) {
    let (mut done, mut waiting) = (Vec::new(), Vec::new());
    let mut stack = groups;
    while let Some(g) = stack.pop() {
        let cell = tree.lines.cell(g.leaf);
        if cell.depth < params.min_depth {
            let first = tree.lines.split(g.leaf);
            // Below the minimum depth every child splits again, however few
            // its pixels.
            for (c, jobs) in partition(&cell, g.jobs, 0, grid).lists.into_iter().enumerate() {
                if !jobs.is_empty() {
                    stack.push(Group { key: g.key, leaf: first + c as u32, jobs, failed: None });
                }
            }
        } else if g.jobs.len() < params.min_pixels {
            tree.lines.mark(g.leaf, State::Sparse(view, g.failed));
            let class = g.failed.map_or(PixelClass::Cheaper, PixelClass::Failed);
            done.extend(g.jobs.iter().map(|&j| to_trace(j, g.key, class)));
        } else {
            waiting.push(g);
        }
    }
    (done, waiting)
}

/// A tree's verdicts of a round: interpolants set in their leaves, cells
/// split (their pixels grouped for the next round, or traced where a child
/// is too sparse to build: marked so in this view, as `settle` would),
/// failures marked.
fn apply(tree: &mut Tree, verdicts: Vec<Verdict>, view: u32) -> (Vec<Settled>, Vec<Group>) {
    let (mut done, mut groups) = (Vec::new(), Vec::new());
    for v in verdicts {
        match v {
            Verdict::Accepted { leaf, it, px, .. } => {
                let h = it.deps.unwrap_or(NOT_SERVED);
                tree.lines.set_leaf(leaf, *it);
                done.extend(px.into_iter().map(|s| Settled { served: h, ..s }));
            }
            Verdict::Split { key, leaf, reason, parts } => {
                let first = tree.lines.split(leaf);
                let Parts { lists, sparse } = *parts;
                for (c, jobs) in lists.into_iter().enumerate() {
                    if !jobs.is_empty() {
                        groups.push(Group { key, leaf: first + c as u32, jobs, failed: Some(reason) });
                    }
                }
                let mut marked = [false; 16];
                for (c, j) in sparse {
                    if !std::mem::replace(&mut marked[c as usize], true) {
                        tree.lines.mark(first + c as u32, State::Sparse(view, Some(reason)));
                    }
                    done.push(to_trace(j, key, PixelClass::Failed(reason)));
                }
            }
            Verdict::Failed { key, leaf, reason, jobs } => {
                tree.lines.mark(leaf, State::Failed(reason));
                done.extend(jobs.into_iter().map(|j| to_trace(j, key, PixelClass::Failed(reason))));
            }
        }
    }
    (done, groups)
}

/// The verdicts of a round of builds, their pixels interpolated or
/// partitioned (in parallel).
#[allow(clippy::too_many_arguments)]
fn judge(
    trees: &HashMap<TreeKey, Tree>,
    spaces: &[Option<Tiles>],
    index: &BoxIndex,
    tracer: &Tracer,
    eye: &EyeRays,
    w: u32,
    waiting: Vec<Group>,
    outcomes: Vec<Outcome>,
    max_depth: u8,
    min_pixels: usize,
    frame_no: u64,
) -> Vec<Verdict> {
    waiting
        .into_par_iter()
        .zip(outcomes)
        .map(|(g, outcome)| {
            let cell = trees[&g.key].lines.cell(g.leaf);
            let grid = Grid::new(spaces, eye, w, g.key);
            match outcome {
                Ok((a, deps)) => {
                    let mut it = Interpolant::new(&a.diffuse, &a.rest, frame_no);
                    it.proven = a.proven;
                    it.hits = a.hits;
                    it.relight = a.relight;
                    it.exact = a.exact;
                    it.shadows = shadow_list(tracer, index, &it.hits, it.exact);
                    let mut counts = RayCounts::default();
                    let px = g
                        .jobs
                        .iter()
                        .map(|&j| {
                            let ray = pixel_ray(eye, w, j.px);
                            let local = cell.local(grid.at(&ray));
                            let hit = j.hit(g.key);
                            let (value, basis, rho) = interpolate(&it, local, tracer, &ray, hit, &mut counts);
                            let parts = it.relight.as_ref().map(|rl| Box::new(rl.parts(local, rho)));
                            Settled {
                                px: j.px,
                                hit,
                                class: PixelClass::Interpolated,
                                value,
                                basis,
                                served: NOT_SERVED,
                                parts,
                            }
                        })
                        .collect();
                    Verdict::Accepted {
                        key: g.key,
                        leaf: g.leaf,
                        it: Box::new(it),
                        deps: deps.map(Box::new),
                        px,
                        counts,
                    }
                }
                Err(reason) if cell.depth < max_depth => Verdict::Split {
                    key: g.key,
                    leaf: g.leaf,
                    reason,
                    parts: Box::new(partition(&cell, g.jobs, min_pixels, &grid)),
                },
                Err(reason) => Verdict::Failed { key: g.key, leaf: g.leaf, reason, jobs: g.jobs },
            }
        })
        .collect()
}
