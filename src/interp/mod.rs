//! Radiance interpolants (paper §2; Bala, Dorsey, Teller, TOG 1999): per
//! object and face pair a linetree over line space, built lazily from the
//! eye rays of each frame; a pixel whose eye ray lands in an accepted cell
//! is interpolated from 16 samples instead of traced.
//!
//! A frame runs in rounds so that it is parallel and yet deterministic:
//! the eye rays wait by the empty leaf of their linetree they reached; the
//! leaves are built together (their missing vertex samples traced in parallel,
//! then the error predicate per cell in parallel); repeat until each ray
//! has an interpolant, a failed cell, or a cell too small to pay. A cell's
//! verdict depends on the cell alone, never on the thread count or order.

pub mod bound;
pub mod line_space;
pub mod linetree;
pub mod predicate;
pub mod shaft;

use crate::accel::{Accel, BoxIndex, Hit};
use crate::math::Ray;
use crate::render::{Frame, FrameStats, run_in_pool};
use crate::scene::Scene;
use crate::trace::ray_tree::{Interner, PiId, RayTree};
use crate::trace::{Along, RayCounts, Tracer};
use glam::Vec3;
use line_space::{FacePair, LineSpace, Tiles};
use linetree::{Cell, GRID, Interpolant, Key, Linetree, State, key_coords};
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::collections::BTreeMap;
use std::time::Instant;

/// Eye rays of one linetree: (pixel, grid point).
type Jobs = Vec<(u32, [f32; 4])>;
/// A linetree key: (object, tile · 6 + face pair index).
type TreeKey = (u32, u32);
/// A cell's test-4 verdict, the test rays it evaluated afresh, their rays.
type Tested = (Result<predicate::Accepted, Reason>, Vec<(Key, PiId, Option<Along>)>, RayCounts);

/// Pixels waiting on one empty leaf of one linetree.
struct Group {
    key: TreeKey,
    leaf: u32,
    jobs: Jobs,
    /// Why the parent cell failed, if it did: pixels that a sparse child
    /// leaves to tracing are shown (and counted) under that reason.
    failed: Option<Reason>,
}

/// What the image pass yields per row: pixels waiting for a build, the
/// first hits, rays cast, pixels interpolated from proven cells.
type Row = (Vec<Waiting>, Vec<Option<Hit>>, RayCounts, usize);

/// A pixel whose leaf needs a build: linetree, leaf, pixel, grid point.
struct Waiting {
    key: TreeKey,
    leaf: u32,
    px: u32,
    q: [f32; 4],
}

/// A built cell's outcome, with its pixels interpolated or partitioned.
enum Verdict {
    Accepted(TreeKey, u32, Box<Interpolant>, Vec<(u32, PixelClass, Vec3)>),
    Split(TreeKey, u32, Reason, Box<[Jobs; 16]>),
    Failed(TreeKey, u32, Reason, Jobs),
}

/// Splits jobs among the 16 children of a cell, keeping pixel order.
fn partition(cell: &Cell, jobs: Jobs) -> [Jobs; 16] {
    let which: Vec<u8> = jobs.iter().map(|j| cell.child_of(j.1) as u8).collect();
    let mut count = [0usize; 16];
    for &c in &which {
        count[c as usize] += 1;
    }
    let mut out: [Jobs; 16] = std::array::from_fn(|c| Vec::with_capacity(count[c]));
    for (j, c) in jobs.into_iter().zip(which) {
        out[c as usize].push(j);
    }
    out
}

/// The line space and face pair of a linetree.
fn tile_space(spaces: &[Option<Tiles>], object: u32, f: u32) -> (&LineSpace, FacePair) {
    let tiles = spaces[object as usize].as_ref().expect("interpolatable");
    (tiles.space(f / 6), FacePair::ALL[(f % 6) as usize])
}

/// Whether a pixel reaching a leaf in this state waits for a build.
fn waits(state: &State, view: u32) -> bool {
    match state {
        State::Empty => true,
        State::Sparse(v, _) => *v != view,
        _ => false,
    }
}

/// The linetree and grid point of an eye ray's line, if its object takes
/// interpolants and the eye is outside the line-space box.
fn locate(spaces: &[Option<Tiles>], ray: &Ray, hit: Hit) -> Option<(TreeKey, [f32; 4])> {
    let tiles = spaces[hit.object as usize].as_ref()?;
    let tile = tiles.tile_of(ray.at(hit.t));
    let space = tiles.space(tile);
    if space.contains(ray.o) {
        return None;
    }
    let (fp, q) = space.coords(ray)?;
    let g = q.map(|x| x * GRID as f32);
    g.iter().all(|x| (0.0..=GRID as f32).contains(x)).then_some(((hit.object, tile * 6 + fp.index() as u32), g))
}

/// A pixel's own diffuse reflectance (a texture stays sharp).
fn rho_d(scene: &Scene, ray: &Ray, h: Hit) -> Vec3 {
    let o = &scene.objects[h.object as usize];
    let m = &scene.materials[o.material];
    if m.texture.is_some() { scene.diffuse(m, o.prim.surface(ray, h.t, h.part).uv) } else { m.diffuse }
}

/// Where the time of an interpolated frame went, in seconds (wall clock).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct PhaseSeconds {
    /// The pass over the image: eye rays, their first hits, interpolation
    /// from existing interpolants and tracing where none can serve.
    pub image_pass: f64,
    /// Linetree descents, grouping and interpolation.
    pub lookup: f64,
    /// Tracing vertex samples and test rays.
    pub samples: f64,
    /// The error predicate.
    pub predicate: f64,
    /// Tracing the pixels not interpolated.
    pub trace: f64,
}

/// Why a cell got no interpolant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum Reason {
    /// Some corner ray misses the object.
    Silhouette,
    /// Corner (or test) rays see different things.
    RayTree,
    /// Something lies in a shaft around a ray-tree arc.
    Shaft,
    /// Radiance is not linear enough for ε even at the depth limit.
    Nonlinear,
}

/// What happened at a pixel (the error-coded image, paper Plate B).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum PixelClass {
    Interpolated,
    /// Its cell failed the predicate at the depth limit, or a coarser cell
    /// failed and the finer one holding the pixel was too sparse to build.
    Failed(Reason),
    /// Its cell would cover too few pixels to repay its samples, and no
    /// coarser cell failed: traced.
    Cheaper,
    /// Not interpolatable: background, non-convex or transparent object, or
    /// the eye inside the object's line-space box.
    Never,
}

impl PixelClass {
    /// Colours of DESIGN.md: dark blue interpolated; green silhouette;
    /// yellow ray-tree or shaft discontinuity; magenta subdivision ran out;
    /// light grey cheaper to trace; grey never interpolated.
    pub fn color(self) -> Vec3 {
        match self {
            PixelClass::Interpolated => Vec3::new(0.02, 0.04, 0.35),
            PixelClass::Failed(Reason::Silhouette) => Vec3::new(0.1, 0.7, 0.1),
            PixelClass::Failed(Reason::RayTree | Reason::Shaft) => Vec3::new(0.85, 0.8, 0.05),
            PixelClass::Failed(Reason::Nonlinear) => Vec3::new(0.8, 0.05, 0.8),
            PixelClass::Cheaper => Vec3::splat(0.75),
            PixelClass::Never => Vec3::splat(0.35),
        }
    }
}

/// Parameters of the interpolants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Relative error bound per channel: |L_interp − L| ≤ ε·max(L, τ).
    pub epsilon: f32,
    /// Absolute floor τ of the bound, for dark pixels.
    pub tau: f32,
    /// Cells shallower than this are split without a try (the root cell of
    /// an object spans all of its line space and never passes).
    pub min_depth: u8,
    /// Depth limit; at most linetree::GRID_BITS − 2 (test rays sit on a grid
    /// two levels finer).
    pub max_depth: u8,
    /// A cell is built only if at least this many of the frame's eye rays
    /// land in it (a cell costs up to 16 corner samples and, if it has no
    /// discontinuity, 25 test rays, shared with its
    /// neighbours and children).
    pub min_pixels: usize,
    /// Memory cap of interpolants and linetrees in bytes (0: none), held
    /// after every frame by dropping the least recently used linetrees.
    pub memory_limit: usize,
}

impl Params {
    pub const DEFAULT_EPSILON: f32 = 0.05;
    /// Test rays sit on a grid two levels below the deepest cell.
    pub const MAX_DEPTH: u8 = linetree::GRID_BITS - 2;

    pub const fn new(epsilon: f32) -> Self {
        Params { epsilon, tau: 0.02, min_depth: 2, max_depth: 9, min_pixels: 12, memory_limit: 0 }
    }
}

impl Default for Params {
    fn default() -> Self {
        Params::new(Params::DEFAULT_EPSILON)
    }
}

/// A traced vertex ray: radiance and ray tree (None: it missed the object).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub radiance: Vec3,
    pub tree: Option<RayTree>,
}

/// The vertex samples of one linetree, by grid point: kept in a list so
/// that the map moves small entries (a sample with its ray tree is large).
#[derive(Default)]
struct Samples {
    index: HashMap<Key, u32>,
    list: Vec<Sample>,
}

impl Samples {
    fn get(&self, k: Key) -> &Sample {
        &self.list[self.index[&k] as usize]
    }

    /// Adds the sample of a grid point not sampled yet.
    fn insert(&mut self, k: Key, s: Sample) {
        let old = self.index.insert(k, self.list.len() as u32);
        debug_assert!(old.is_none(), "grid point {k:?} sampled twice");
        self.list.push(s);
    }
}

/// One linetree with its vertex sample cache.
#[derive(Default)]
struct Tree {
    lines: Linetree,
    samples: Samples,
    /// Test rays evaluated along a ray tree, by grid point and tree: shared
    /// between a cell and its children, which test at its quarter points.
    tests: HashMap<(Key, PiId), Option<Along>>,
}

/// Statistics of an interpolated frame.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct InterpStats {
    pub epsilon: f32,
    pub pixels: usize,
    pub interpolated: usize,
    pub interpolated_fraction: f64,
    /// Interpolated pixels whose cell the interval bound accepted (the
    /// rest passed the sampled test).
    pub interpolated_proven: usize,
    /// Cells accepted this frame by the interval bound.
    pub cells_proven: usize,
    /// Pixels by class.
    pub classes: BTreeMap<String, usize>,
    /// Cells that failed the predicate this frame, by reason (split or
    /// marked failed).
    pub failures: BTreeMap<String, usize>,
    pub cells_built: usize,
    pub interpolants: usize,
    pub interpolant_bytes: usize,
    pub linetree_bytes: usize,
    /// Peak bytes of vertex samples (with their ray trees) during the frame;
    /// freed at its end.
    pub sample_bytes: usize,
    pub evicted: usize,
    /// Rays traced to build interpolants (vertex samples and test rays).
    pub sample_rays: RayCounts,
    pub seconds: PhaseSeconds,
}

/// The interpolant store of a scene: every object's linetrees.
pub struct Interpolator {
    pub params: Params,
    spaces: Vec<Option<Tiles>>,
    trees: HashMap<TreeKey, Tree>,
    interner: Interner,
    index: BoxIndex,
    frame: u64,
    /// The camera of the last frame, and a counter of views (camera and
    /// resolution) that names the one sparse marks are valid for.
    last_camera: Option<crate::scene::Camera>,
    view: u32,
}

fn ray_tree_bytes(t: &RayTree) -> usize {
    std::mem::size_of::<RayTree>()
        + t.reflected.as_deref().map_or(0, ray_tree_bytes)
        + t.refracted.as_deref().map_or(0, ray_tree_bytes)
}

impl Interpolator {
    pub fn new(scene: &Scene, params: Params) -> Self {
        let spaces = scene
            .objects
            .iter()
            .map(|o| {
                let m = &scene.materials[o.material];
                // Interpolants need convex, opaque surfaces.
                (o.prim.is_convex() && !m.is_transparent()).then(|| {
                    let b = o.prim.bounds();
                    let abs = 1e-6 * (1.0 + crate::math::max_abs(b.center()));
                    Tiles::new(b, |t| t.padded(0.05, abs))
                })
            })
            .collect();
        Interpolator {
            params,
            spaces,
            trees: HashMap::default(),
            interner: Interner::new(),
            index: BoxIndex::new(scene),
            frame: 0,
            last_camera: None,
            view: 0,
        }
    }

    pub fn interpolant_count(&self) -> usize {
        self.trees.values().map(|t| t.lines.interpolants()).sum()
    }

    /// (interpolants, linetree nodes, cached samples) in bytes.
    pub fn memory(&self) -> (usize, usize, usize) {
        let (mut i, mut n, mut s) = (0, 0, 0);
        for t in self.trees.values() {
            let (nodes, interps) = t.lines.bytes();
            n += nodes;
            i += interps;
            s += t.samples.list.capacity() * std::mem::size_of::<Sample>()
                + t.samples.index.capacity() * (std::mem::size_of::<(Key, u32)>() + 1)
                + t.samples
                    .list
                    .iter()
                    .filter_map(|x| x.tree.as_ref())
                    .map(|r| ray_tree_bytes(r) - std::mem::size_of::<RayTree>())
                    .sum::<usize>();
        }
        (i, n, s)
    }

    pub fn validate(&self) -> Result<(), String> {
        for (k, t) in &self.trees {
            t.lines.validate().map_err(|e| format!("linetree {k:?}: {e}"))?;
        }
        Ok(())
    }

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
        run_in_pool(threads, || self.render_frame(scene, accel, width, height))
    }

    fn render_frame(
        &mut self,
        scene: &Scene,
        accel: &dyn Accel,
        w: u32,
        h: u32,
    ) -> (Frame, FrameStats, InterpStats, Vec<PixelClass>) {
        let start = Instant::now();
        self.frame += 1;
        let frame_no = self.frame;
        let mut camera = scene.camera.clone();
        camera.width = w;
        camera.height = h;
        let n = (w * h) as usize;
        let tracer = Tracer::new(scene, accel);
        let eye_rays = camera.rays();
        // Cells too sparse to build are marked for one view: a new camera
        // (or resolution) clears the marks.
        if self.last_camera.as_ref() != Some(&camera) {
            // Wraps after 2^32 views; a mark that old is long overwritten.
            self.view = self.view.wrapping_add(1);
            self.last_camera = Some(camera.clone());
        }
        let view = self.view;
        let params = self.params;
        let ctx = predicate::Context {
            scene,
            index: &self.index,
            interner: &self.interner,
            world: scene.bounds().padded(0.01, 1e-6),
            epsilon: params.epsilon,
            tau: params.tau,
            scale: tracer.scale,
        };
        let mut stats = InterpStats { epsilon: params.epsilon, pixels: n, ..Default::default() };
        let mut sample_counts = RayCounts::default();
        let mut rgb = vec![Vec3::ZERO; n];
        let mut class = vec![PixelClass::Never; n];
        let mut fs = FrameStats::default();

        // One pass over the image, a row at a time in 16-ray packets: each
        // eye ray is interpolated if an interpolant holds its line, traced if
        // its object has none or its cell failed or is too sparse in this
        // view, and otherwise waits for a build.
        let waiting: Vec<Row> = {
            let (spaces, trees) = (&self.spaces, &self.trees);
            let tracer = &tracer;
            rgb.par_chunks_mut(w as usize)
                .zip(class.par_chunks_mut(w as usize))
                .enumerate()
                .map(|(y, (rgb_row, class_row))| {
                    let rays: Vec<Ray> = (0..w).map(|x| eye_rays.ray(x as f32 + 0.5, y as f32 + 0.5)).collect();
                    let mut hits: Vec<Option<Hit>> = vec![None; w as usize];
                    for (r, h) in rays.chunks(16).zip(hits.chunks_mut(16)) {
                        accel.intersect_many(r, h, true);
                    }
                    let mut wait = Vec::new();
                    let mut c = RayCounts::default();
                    let mut proven = 0usize;
                    // Neighbouring pixels mostly share a linetree and most of
                    // the path down it: keep the last ones.
                    let mut last: Option<(TreeKey, Option<&Tree>)> = None;
                    let mut path = linetree::Path::new();
                    for (x, (ray, &hit)) in rays.iter().zip(&hits).enumerate() {
                        let px = (y * w as usize + x) as u32;
                        let located = hit.and_then(|h| locate(spaces, ray, h));
                        let found = located.map(|(key, q)| {
                            let tree = match last {
                                Some((k, t)) if k == key => t,
                                _ => {
                                    path.clear();
                                    trees.get(&key)
                                }
                            };
                            last = Some((key, tree));
                            let leaf = tree.map(|t| {
                                let i = t.lines.find_from(&mut path, q);
                                (i, t.lines.state(i), path.last().expect("found").1, &t.lines)
                            });
                            (key, q, leaf)
                        });
                        match found {
                            None => {
                                rgb_row[x] = tracer.radiance_hit(ray, hit, &mut c);
                            }
                            Some((_, q, Some((_, state, cell, lines)))) if !waits(&state, view) => match state {
                                State::Leaf(k) => {
                                    let it = lines.interpolant(k);
                                    it.touch(frame_no);
                                    c.primary += 1;
                                    proven += it.proven as usize;
                                    let h = hit.expect("located rays hit");
                                    rgb_row[x] = it.eval(cell.local(q), rho_d(scene, ray, h));
                                    class_row[x] = PixelClass::Interpolated;
                                }
                                other => {
                                    class_row[x] = match other {
                                        State::Failed(r) | State::Sparse(_, Some(r)) => PixelClass::Failed(r),
                                        _ => PixelClass::Cheaper,
                                    };
                                    rgb_row[x] = tracer.radiance_hit(ray, hit, &mut c);
                                }
                            },
                            Some((key, q, leaf)) => {
                                // No tree yet: its root.
                                wait.push(Waiting { key, leaf: leaf.map_or(0, |l| l.0), px, q });
                            }
                        }
                    }
                    (wait, hits, c, proven)
                })
                .collect()
        };
        let mut hits_of: Vec<Option<Hit>> = Vec::with_capacity(n);
        let mut all: Vec<Waiting> = Vec::new();
        for (row, hits, c, proven) in waiting {
            fs.rays += c;
            stats.interpolated_proven += proven;
            hits_of.extend(hits);
            all.extend(row);
        }
        // By linetree and leaf, pixels in order within each.
        all.par_sort_unstable_by_key(|j| (j.key, j.leaf, j.px));
        let mut done: Vec<(u32, PixelClass, Vec3)> = Vec::new();
        let eye = |px: u32| eye_rays.ray((px % w) as f32 + 0.5, (px / w) as f32 + 0.5);
        let hit_of = |px: u32| hits_of[px as usize].expect("waiting pixels have hits");
        let pixel_rho_d = |px: u32| rho_d(scene, &eye(px), hit_of(px));
        stats.seconds.image_pass = start.elapsed().as_secs_f64();

        // The waiting pixels wait by leaf.
        let lookup_start = Instant::now();
        let mut groups: Vec<Group> = all
            .chunk_by(|a, b| (a.key, a.leaf) == (b.key, b.leaf))
            .map(|run| {
                let (key, leaf) = (run[0].key, run[0].leaf);
                let failed = match self.trees.get(&key).map(|t| t.lines.state(leaf)) {
                    Some(State::Sparse(_, r)) => r,
                    _ => None,
                };
                Group { key, leaf, jobs: run.iter().map(|j| (j.px, j.q)).collect(), failed }
            })
            .collect();
        drop(all);
        stats.seconds.lookup += lookup_start.elapsed().as_secs_f64();

        // Rounds: settle each waiting group (split cells above the minimum
        // depth, give up on those too small to pay), build the rest together,
        // then interpolate their pixels or pass them down to the children.
        while !groups.is_empty() {
            let settle_start = Instant::now();
            let mut stack = groups;
            let mut waiting: Vec<Group> = Vec::new();
            while let Some(g) = stack.pop() {
                let tree = self.trees.entry(g.key).or_default();
                let cell = tree.lines.cell(g.leaf);
                if cell.depth < params.min_depth {
                    let first = tree.lines.split(g.leaf);
                    for (c, jobs) in partition(&cell, g.jobs).into_iter().enumerate() {
                        if !jobs.is_empty() {
                            stack.push(Group { key: g.key, leaf: first + c as u32, jobs, failed: None });
                        }
                    }
                } else if g.jobs.len() < params.min_pixels {
                    tree.lines.mark(g.leaf, State::Sparse(view, g.failed));
                    let class = g.failed.map_or(PixelClass::Cheaper, PixelClass::Failed);
                    done.extend(g.jobs.iter().map(|j| (j.0, class, Vec3::ZERO)));
                } else {
                    waiting.push(g);
                }
            }
            stats.seconds.lookup += settle_start.elapsed().as_secs_f64();
            if waiting.is_empty() {
                break;
            }
            let builds: Vec<(u32, u32, u32)> = waiting.iter().map(|g| (g.key.0, g.key.1, g.leaf)).collect();
            let (outcomes, counts) =
                build_cells(&mut self.trees, &self.spaces, &ctx, &tracer, &builds, &mut stats.seconds);
            sample_counts += counts;
            stats.cells_built += builds.len();

            // Interpolate or partition in parallel, then record sequentially.
            let apply_start = Instant::now();
            let trees = &self.trees;
            let verdicts: Vec<Verdict> = waiting
                .into_par_iter()
                .zip(outcomes)
                .map(|(g, outcome)| {
                    let cell = trees[&g.key].lines.cell(g.leaf);
                    match outcome {
                        Ok(a) => {
                            let mut it = Interpolant::new(a.diffuse, a.rest, frame_no);
                            it.proven = a.proven;
                            let px: Vec<(u32, PixelClass, Vec3)> = g
                                .jobs
                                .iter()
                                .map(|&(p, q)| (p, PixelClass::Interpolated, it.eval(cell.local(q), pixel_rho_d(p))))
                                .collect();
                            Verdict::Accepted(g.key, g.leaf, Box::new(it), px)
                        }
                        Err(reason) if cell.depth < params.max_depth => {
                            Verdict::Split(g.key, g.leaf, reason, Box::new(partition(&cell, g.jobs)))
                        }
                        Err(reason) => Verdict::Failed(g.key, g.leaf, reason, g.jobs),
                    }
                })
                .collect();
            groups = Vec::new();
            for v in verdicts {
                match v {
                    Verdict::Accepted(key, leaf, it, px) => {
                        stats.interpolated_proven += if it.proven { px.len() } else { 0 };
                        stats.cells_proven += it.proven as usize;
                        self.trees.get_mut(&key).expect("tree").lines.set_leaf(leaf, *it);
                        done.extend(px);
                    }
                    Verdict::Split(key, leaf, reason, parts) => {
                        *stats.failures.entry(format!("{reason:?}")).or_default() += 1;
                        let first = self.trees.get_mut(&key).expect("tree").lines.split(leaf);
                        for (c, jobs) in parts.into_iter().enumerate() {
                            if !jobs.is_empty() {
                                groups.push(Group { key, leaf: first + c as u32, jobs, failed: Some(reason) });
                            }
                        }
                    }
                    Verdict::Failed(key, leaf, reason, jobs) => {
                        *stats.failures.entry(format!("{reason:?}")).or_default() += 1;
                        self.trees.get_mut(&key).expect("tree").lines.mark(leaf, State::Failed(reason));
                        done.extend(jobs.iter().map(|j| (j.0, PixelClass::Failed(reason), Vec3::ZERO)));
                    }
                }
            }
            stats.seconds.lookup += apply_start.elapsed().as_secs_f64();
        }

        // The pixels that waited: interpolated by the new cells, or traced
        // (in chunks, each with its own ray counts).
        let trace_start = Instant::now();
        let mut to_trace: Vec<u32> = Vec::new();
        for &(px, c, v) in &done {
            class[px as usize] = c;
            rgb[px as usize] = v;
            if c == PixelClass::Interpolated {
                fs.rays.primary += 1;
            } else {
                to_trace.push(px);
            }
        }
        drop(done);
        let traced: Vec<(Vec<Vec3>, RayCounts)> = to_trace
            .par_chunks(256)
            .map(|chunk| {
                let mut counts = RayCounts::default();
                let v = chunk.iter().map(|&px| tracer.radiance_hit(&eye(px), Some(hit_of(px)), &mut counts)).collect();
                (v, counts)
            })
            .collect();
        for (chunk, (v, counts)) in to_trace.chunks(256).zip(traced) {
            for (&px, v) in chunk.iter().zip(v) {
                rgb[px as usize] = v;
            }
            fs.rays += counts;
        }
        fs.rays += sample_counts;
        stats.sample_rays = sample_counts;
        stats.seconds.trace = trace_start.elapsed().as_secs_f64();

        // Samples serve the builds of this frame only (their peak is reported).
        stats.sample_bytes = self.memory().2;
        for t in self.trees.values_mut() {
            t.samples = Samples::default();
            t.tests = HashMap::default();
        }
        stats.evicted = self.enforce_memory_limit();
        stats.interpolated = class.iter().filter(|c| **c == PixelClass::Interpolated).count();
        stats.interpolated_fraction = stats.interpolated as f64 / n.max(1) as f64;
        let mut by_class: BTreeMap<PixelClass, usize> = BTreeMap::new();
        for c in &class {
            *by_class.entry(*c).or_default() += 1;
        }
        for (c, k) in by_class {
            let name = match c {
                PixelClass::Failed(r) => format!("failed_{r:?}"),
                other => format!("{other:?}"),
            };
            stats.classes.insert(name.to_lowercase(), k);
        }
        stats.interpolants = self.interpolant_count();
        (stats.interpolant_bytes, stats.linetree_bytes, _) = self.memory();
        fs.seconds = start.elapsed().as_secs_f64();
        (Frame { width: w, height: h, rgb }, fs, stats, class)
    }

    /// Holds the memory cap: drops whole linetrees, least recently used
    /// first, until the rest fits. Returns how many interpolants went.
    fn enforce_memory_limit(&mut self) -> usize {
        let limit = self.params.memory_limit;
        if limit == 0 {
            return 0;
        }
        let total = |s: &Self| {
            let (i, n, c) = s.memory();
            i + n + c
        };
        let mut order: Vec<(u64, TreeKey)> = self
            .trees
            .iter()
            .map(|(k, t)| {
                let last = t.lines.all_interpolants().iter().map(Interpolant::last_used).max();
                (last.unwrap_or(0), *k)
            })
            .collect();
        order.sort_unstable();
        let mut evicted = 0;
        for (_, k) in order {
            if total(self) <= limit {
                break;
            }
            if let Some(t) = self.trees.remove(&k) {
                evicted += t.lines.interpolants();
            }
        }
        evicted
    }
}

/// Traces the missing vertex samples of the cells, then runs the predicate
/// on each (tests 1–3 on the corners; test 4 by the interval bound or by
/// test rays along the proven tree): all in parallel.
fn build_cells(
    trees: &mut HashMap<TreeKey, Tree>,
    spaces: &[Option<Tiles>],
    ctx: &predicate::Context,
    tracer: &Tracer,
    builds: &[(u32, u32, u32)],
    seconds: &mut PhaseSeconds,
) -> (Vec<Result<predicate::Accepted, Reason>>, RayCounts) {
    let t0 = Instant::now();
    let cells: Vec<Cell> = builds.iter().map(|&(o, f, l)| trees[&(o, f)].lines.cell(l)).collect();
    let mut counts = RayCounts::default();
    // Corners first; discontinuous cells stop there.
    counts += trace_missing(trees, spaces, ctx, tracer, builds, &cells);
    let first: Vec<Result<(), Reason>> = {
        let trees = &*trees;
        builds
            .par_iter()
            .zip(&cells)
            .map(|(&(o, f, _), cell)| {
                let tree = &trees[&(o, f)];
                let corners: [&Sample; 16] = std::array::from_fn(|c| tree.samples.get(cell.corner(c)));
                predicate::discontinuities(ctx, o, &corners)
            })
            .collect()
    };
    let t1 = Instant::now();
    // Test rays of the cells that passed: along the corners' ray tree, which
    // tests 1–3 proved holds inside (no shadow rays, no scene queries).
    let evaluated: Vec<Tested> = {
        let trees = &*trees;
        builds
            .par_iter()
            .zip(&cells)
            .zip(first)
            .map(|((&(o, f, _), cell), first)| {
                let mut fresh = Vec::new();
                let mut c = RayCounts::default();
                if let Err(r) = first {
                    return (Err(r), fresh, c);
                }
                let tree = &trees[&(o, f)];
                let corners: [&Sample; 16] = std::array::from_fn(|c| tree.samples.get(cell.corner(c)));
                let pi = corners[0].tree.as_ref().expect("tests 1-3 passed").pi;
                let (space, fp) = tile_space(spaces, o, f);
                // Where the interval bound proves the cell, no test ray is cast;
                // what it cannot prove (its intervals overestimate, by far near
                // a light or a highlight), test rays decide.
                let node = ctx.interner.get(pi);
                if bound::applies(ctx.scene, o, &node) {
                    let trees: [&RayTree; 16] = std::array::from_fn(|i| corners[i].tree.as_ref().expect("hit"));
                    let hits = crate::math::Aabb::from_points(trees.iter().map(|t| t.point));
                    let offset = crate::trace::spawn_offset(hits.min.abs().max(hits.max.abs()), ctx.scale);
                    let ok = bound::flat_error(ctx.scene, space, fp, cell, &node, &trees, offset)
                        .is_some_and(|b| b.within(bound::rho_max(ctx.scene, o), ctx.epsilon, ctx.tau));
                    if ok {
                        return (Ok(predicate::corner_values(&corners, true)), fresh, c);
                    }
                }
                let tests: [Option<Along>; predicate::TESTS.len()] = std::array::from_fn(|t| {
                    let k = cell.point(predicate::TESTS[t]);
                    if let Some(v) = tree.tests.get(&(k, pi)) {
                        return *v;
                    }
                    let ray = space.ray(fp, key_coords(k));
                    c.primary += 1;
                    let v = tracer.radiance_along(&ray, pi, ctx.interner, 0, Vec3::ONE, &mut c);
                    fresh.push((k, pi, v));
                    v
                });
                (predicate::linearity(ctx, &corners, &tests), fresh, c)
            })
            .collect()
    };
    let mut outcomes = Vec::with_capacity(evaluated.len());
    for ((o, f, _), (outcome, fresh, c)) in builds.iter().zip(evaluated) {
        counts += c;
        let tree = trees.get_mut(&(*o, *f)).expect("tree");
        tree.tests.extend(fresh.into_iter().map(|(k, pi, v)| ((k, pi), v)));
        outcomes.push(outcome);
    }
    seconds.samples += (t1 - t0).as_secs_f64();
    seconds.predicate += t1.elapsed().as_secs_f64();
    (outcomes, counts)
}

/// Traces the corner samples of the cells that their linetree has not
/// cached yet: linetrees in parallel, and the samples of each in parallel.
/// A sample depends on its linetree and grid point alone, so the order of
/// work never shows in the result.
fn trace_missing(
    trees: &mut HashMap<TreeKey, Tree>,
    spaces: &[Option<Tiles>],
    ctx: &predicate::Context,
    tracer: &Tracer,
    builds: &[(u32, u32, u32)],
    cells: &[Cell],
) -> RayCounts {
    let mut wanted: HashMap<TreeKey, Vec<usize>> = HashMap::default();
    for (i, &(o, f, _)) in builds.iter().enumerate() {
        wanted.entry((o, f)).or_default().push(i);
    }
    let mut work: Vec<(TreeKey, &mut Tree, Vec<usize>)> =
        trees.iter_mut().filter_map(|(k, t)| wanted.remove(k).map(|w| (*k, t, w))).collect();
    work.sort_unstable_by_key(|w| w.0);
    let interner = ctx.interner;
    work.par_iter_mut()
        .map(|((o, f), tree, which)| {
            let mut missing: Vec<Key> = which
                .iter()
                .flat_map(|&i| (0..16).map(move |c| cells[i].corner(c)))
                .filter(|k| !tree.samples.index.contains_key(k))
                .collect();
            missing.sort_unstable();
            missing.dedup();
            let (space, fp) = tile_space(spaces, *o, *f);
            let prim = &tracer.scene.objects[*o as usize].prim;
            let traced: Vec<(Sample, RayCounts)> = missing
                .par_iter()
                .map(|&k| {
                    let ray = space.ray(fp, key_coords(k));
                    let mut c = RayCounts::default();
                    let s = if prim.intersect(&ray).is_some() {
                        let (radiance, tree) = tracer.radiance_on(&ray, *o, interner, &mut c);
                        Sample { radiance, tree: Some(tree) }
                    } else {
                        Sample { radiance: Vec3::ZERO, tree: None }
                    };
                    (s, c)
                })
                .collect();
            let mut counts = RayCounts::default();
            tree.samples.index.reserve(traced.len());
            for (k, (s, c)) in missing.into_iter().zip(traced) {
                counts += c;
                tree.samples.insert(k, s);
            }
            counts
        })
        .reduce(RayCounts::default, |mut a, b| {
            a += b;
            a
        })
}

#[cfg(test)]
mod tests;
