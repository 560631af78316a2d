//! Radiance interpolants (paper §2; Bala, Dorsey, Teller, TOG 1999): per
//! object and face pair a linetree over line space, built lazily from the
//! eye rays of each frame; a pixel whose eye ray lands in an accepted cell
//! is interpolated from 16 samples instead of traced.
//!
//! A frame runs in rounds so that it is parallel and yet deterministic:
//! every pending eye ray descends its linetree; the empty leaves reached
//! are built together (their missing vertex samples traced in parallel,
//! then the error predicate per cell in parallel); repeat until each ray
//! has an interpolant, a failed cell, or a cell too small to pay. A cell's
//! verdict depends on the cell alone, never on the thread count or order.

pub mod line_space;
pub mod linetree;
pub mod predicate;
pub mod shaft;

use crate::accel::{Accel, BoxIndex, Hit};
use crate::math::Ray;
use crate::render::{Frame, FrameStats, run_in_pool};
use crate::scene::Scene;
use crate::trace::ray_tree::{Interner, RayTree};
use crate::trace::{RayCounts, Tracer};
use glam::Vec3;
use line_space::{FacePair, LineSpace};
use linetree::{Cell, GRID, Interpolant, Key, Linetree, State, key_coords};
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::collections::BTreeMap;
use std::time::Instant;

/// Eye rays of one linetree: (pixel, grid point).
type Jobs = Vec<(u32, [f32; 4])>;
/// A linetree key: (object, face pair index).
type TreeKey = (u32, u8);
/// What descending one linetree yields: resolved pixels, rays still
/// waiting, leaves to build.
type Descent = (Vec<(u32, PixelClass, Vec3)>, Jobs, Vec<u32>);

/// A pixel looked up in its linetree: leaf, pixel, grid point, and the
/// result unless the leaf is empty.
type Lookup = (u32, u32, [f32; 4], Option<(PixelClass, Vec3)>);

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
    Failed(Reason),
    /// Its cell would cover too few pixels to repay 16 samples: traced.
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

/// One linetree with its vertex sample cache.
#[derive(Default)]
struct Tree {
    lines: Linetree,
    samples: HashMap<Key, Sample>,
}

/// Statistics of an interpolated frame.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct InterpStats {
    pub epsilon: f32,
    pub pixels: usize,
    pub interpolated: usize,
    pub interpolated_fraction: f64,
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
}

/// The interpolant store of a scene: every object's linetrees.
pub struct Interpolator {
    pub params: Params,
    spaces: Vec<Option<LineSpace>>,
    trees: HashMap<TreeKey, Tree>,
    interner: Interner,
    index: BoxIndex,
    frame: u64,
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
                    LineSpace::new(b.padded(0.05, 1e-6 * (1.0 + crate::math::max_abs(b.center()))))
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
            s += t.samples.len() * (std::mem::size_of::<(Key, Sample)>() + 8)
                + t.samples
                    .values()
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

        // Eye rays and first hits, in rows of 16-ray packets.
        let rays: Vec<Ray> = (0..n)
            .into_par_iter()
            .map(|i| camera.ray((i as u32 % w) as f32 + 0.5, (i as u32 / w) as f32 + 0.5))
            .collect();
        let mut hits: Vec<Option<Hit>> = vec![None; n];
        rays.par_chunks(16).zip(hits.par_chunks_mut(16)).for_each(|(r, h)| accel.intersect_many(r, h, true));

        // Where each pixel's line falls: (linetree, pixel, grid point).
        let mut class = vec![PixelClass::Never; n];
        let mut rgb = vec![Vec3::ZERO; n];
        let spaces = &self.spaces;
        let located: Vec<(TreeKey, u32, [f32; 4])> = (0..n)
            .into_par_iter()
            .filter_map(|i| {
                let (r, hit) = (&rays[i], hits[i]?);
                let space = spaces[hit.object as usize].as_ref()?;
                if space.contains(r.o) {
                    return None;
                }
                let (fp, q) = space.coords(r)?;
                let g = q.map(|x| x * GRID as f32);
                g.iter().all(|x| (0.0..=GRID as f32).contains(x)).then_some((
                    (hit.object, fp.index() as u8),
                    i as u32,
                    g,
                ))
            })
            .collect();
        // Bucket by linetree, keeping pixel order within each.
        let mut buckets: HashMap<TreeKey, Jobs> = HashMap::default();
        for (key, px, q) in located {
            buckets.entry(key).or_default().push((px, q));
        }
        let mut pending: Vec<(TreeKey, Jobs)> = buckets.into_iter().collect();
        pending.sort_unstable_by_key(|p| p.0);
        let params = self.params;
        let ctx = predicate::Context {
            scene,
            index: &self.index,
            interner: &self.interner,
            world: scene.bounds().padded(0.01, 1e-6),
            epsilon: params.epsilon,
            tau: params.tau,
        };
        let mut stats = InterpStats { epsilon: params.epsilon, pixels: n, ..Default::default() };
        let mut sample_counts = RayCounts::default();
        let mut done: Vec<(u32, PixelClass, Vec3)> = Vec::new();

        while !pending.is_empty() {
            // Descend every linetree in parallel: resolve what can be, gather
            // the empty leaves reached (one build per leaf).
            let mut groups: Vec<(TreeKey, Tree, Jobs)> =
                pending.into_iter().map(|(k, jobs)| (k, self.trees.remove(&k).unwrap_or_default(), jobs)).collect();
            let (rays, hits) = (&rays, &hits);
            let results: Vec<Descent> = groups
                .par_iter_mut()
                .map(|(_, tree, jobs)| {
                    // Look up in parallel chunks (a big linetree, the floor's,
                    // holds a large share of the pixels), then stamp the leaves.
                    let lines = &tree.lines;
                    let looked: Vec<Lookup> = jobs
                        .par_chunks(4096)
                        .flat_map_iter(|chunk| {
                            chunk.iter().map(|&(px, q)| {
                                let leaf = lines.find(q);
                                let node = &lines.nodes[leaf as usize];
                                let out = match &node.state {
                                    State::Leaf(it) => {
                                        // The pixel's own diffuse reflectance (texture).
                                        let h = hits[px as usize].expect("located pixels have hits");
                                        let o = &scene.objects[h.object as usize];
                                        let m = &scene.materials[o.material];
                                        let rho_d = if m.texture.is_some() {
                                            scene.diffuse(m, o.prim.surface(&rays[px as usize], h.t, h.part).uv)
                                        } else {
                                            m.diffuse
                                        };
                                        Some((PixelClass::Interpolated, it.eval(node.cell.local(q), rho_d)))
                                    }
                                    State::Failed(r) => Some((PixelClass::Failed(*r), Vec3::ZERO)),
                                    State::Split(_) => unreachable!("find returns leaves"),
                                    State::Empty => None,
                                };
                                (leaf, px, q, out)
                            })
                        })
                        .collect();
                    let mut resolved = Vec::with_capacity(looked.len());
                    let mut waiting: Vec<(u32, u32, [f32; 4])> = Vec::new();
                    for (leaf, px, q, out) in looked {
                        match out {
                            Some((class, v)) => {
                                if let State::Leaf(it) = &mut tree.lines.nodes[leaf as usize].state {
                                    it.last_used = frame_no;
                                }
                                resolved.push((px, class, v));
                            }
                            None => waiting.push((leaf, px, q)),
                        }
                    }
                    waiting.sort_unstable_by_key(|w| (w.0, w.1));
                    let (mut next, mut builds) = (Vec::new(), Vec::new());
                    for run in waiting.chunk_by(|a, b| a.0 == b.0) {
                        let leaf = run[0].0;
                        let cell = tree.lines.nodes[leaf as usize].cell;
                        if cell.depth < params.min_depth {
                            tree.lines.split(leaf);
                            next.extend(run.iter().map(|w| (w.1, w.2)));
                        } else if run.len() < params.min_pixels {
                            resolved.extend(run.iter().map(|w| (w.1, PixelClass::Cheaper, Vec3::ZERO)));
                        } else {
                            builds.push(leaf);
                            next.extend(run.iter().map(|w| (w.1, w.2)));
                        }
                    }
                    (resolved, next, builds)
                })
                .collect();
            let mut builds: Vec<(u32, u8, u32)> = Vec::new();
            pending = Vec::new();
            for ((key, tree, _), (resolved, next, b)) in groups.into_iter().zip(results) {
                self.trees.insert(key, tree);
                done.extend(resolved);
                builds.extend(b.into_iter().map(|leaf| (key.0, key.1, leaf)));
                if !next.is_empty() {
                    pending.push((key, next));
                }
            }
            if !builds.is_empty() {
                let (outcomes, counts) = build_cells(&mut self.trees, &self.spaces, &ctx, &tracer, &builds);
                sample_counts += counts;
                stats.cells_built += builds.len();
                for ((obj, fp, leaf), outcome) in builds.iter().zip(outcomes) {
                    let tree = self.trees.get_mut(&(*obj, *fp)).expect("tree exists");
                    let depth = tree.lines.nodes[*leaf as usize].cell.depth;
                    match outcome {
                        Ok((diffuse, rest)) => {
                            let it = Interpolant { diffuse, rest, last_used: frame_no };
                            tree.lines.nodes[*leaf as usize].state = State::Leaf(Box::new(it))
                        }
                        Err(reason) => {
                            *stats.failures.entry(format!("{reason:?}")).or_default() += 1;
                            if depth < params.max_depth {
                                tree.lines.split(*leaf);
                            } else {
                                tree.lines.nodes[*leaf as usize].state = State::Failed(reason);
                            }
                        }
                    }
                }
            }
        }

        // Interpolated pixels are done; trace the rest in parallel.
        for &(px, c, v) in &done {
            class[px as usize] = c;
            if c == PixelClass::Interpolated {
                rgb[px as usize] = v;
            }
        }
        let traced: Vec<(usize, Vec3, RayCounts)> = (0..n)
            .into_par_iter()
            .filter(|&i| class[i] != PixelClass::Interpolated)
            .map(|i| {
                let mut c = RayCounts::default();
                let v = tracer.radiance_hit(&rays[i], hits[i], &mut c);
                (i, v, c)
            })
            .collect();
        let mut fs = FrameStats::default();
        fs.rays.primary = (n - traced.len()) as u64;
        for (i, v, c) in traced {
            rgb[i] = v;
            fs.rays += c;
        }
        fs.rays += sample_counts;
        stats.sample_rays = sample_counts;

        // Samples serve the builds of this frame only (their peak is reported).
        stats.sample_bytes = self.memory().2;
        for t in self.trees.values_mut() {
            t.samples = HashMap::default();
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
                let last = t
                    .lines
                    .nodes
                    .iter()
                    .filter_map(|n| if let State::Leaf(it) = &n.state { Some(it.last_used) } else { None })
                    .max();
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

/// Traces the missing vertex and test samples of the cells, then runs
/// the predicate on each: both in parallel.
fn build_cells(
    trees: &mut HashMap<TreeKey, Tree>,
    spaces: &[Option<LineSpace>],
    ctx: &predicate::Context,
    tracer: &Tracer,
    builds: &[(u32, u8, u32)],
) -> (Vec<Result<predicate::Accepted, Reason>>, RayCounts) {
    let cells: Vec<Cell> = builds.iter().map(|&(o, f, l)| trees[&(o, f)].lines.nodes[l as usize].cell).collect();
    let mut counts = RayCounts::default();
    // Corners first; discontinuous cells stop there.
    let corner_keys = |cell: &Cell| (0..16).map(|c| cell.corner(c)).collect::<Vec<_>>();
    let all: Vec<usize> = (0..builds.len()).collect();
    counts += trace_missing(trees, spaces, ctx, tracer, builds, &cells, &all, corner_keys);
    let first: Vec<Result<(), Reason>> = {
        let trees = &*trees;
        builds
            .par_iter()
            .zip(&cells)
            .map(|(&(o, f, _), cell)| {
                let tree = &trees[&(o, f)];
                let corners: [&Sample; 16] = std::array::from_fn(|c| &tree.samples[&cell.corner(c)]);
                predicate::discontinuities(ctx, o, &corners)
            })
            .collect()
    };
    let smooth: Vec<usize> = (0..builds.len()).filter(|&i| first[i].is_ok()).collect();
    let test_keys = |cell: &Cell| predicate::TESTS.iter().map(|q| cell.point(*q)).collect::<Vec<_>>();
    counts += trace_missing(trees, spaces, ctx, tracer, builds, &cells, &smooth, test_keys);
    let trees = &*trees;
    let outcomes = builds
        .par_iter()
        .zip(&cells)
        .zip(first)
        .map(|((&(o, f, _), cell), first)| {
            first?;
            let tree = &trees[&(o, f)];
            let corners: [&Sample; 16] = std::array::from_fn(|c| &tree.samples[&cell.corner(c)]);
            let tests: [&Sample; predicate::TESTS.len()] =
                std::array::from_fn(|t| &tree.samples[&cell.point(predicate::TESTS[t])]);
            predicate::linearity(ctx, &corners, &tests)
        })
        .collect();
    (outcomes, counts)
}

/// Traces, in parallel and in a fixed order, the samples at `keys(cell)`
/// of the cells `which` that no linetree has cached yet.
#[allow(clippy::too_many_arguments)]
fn trace_missing(
    trees: &mut HashMap<TreeKey, Tree>,
    spaces: &[Option<LineSpace>],
    ctx: &predicate::Context,
    tracer: &Tracer,
    builds: &[(u32, u8, u32)],
    cells: &[Cell],
    which: &[usize],
    keys: impl Fn(&Cell) -> Vec<Key>,
) -> RayCounts {
    let mut missing: Vec<(u32, u8, Key)> = Vec::new();
    for &i in which {
        let (o, f, _) = builds[i];
        let tree = &trees[&(o, f)];
        missing.extend(keys(&cells[i]).into_iter().filter(|k| !tree.samples.contains_key(k)).map(|k| (o, f, k)));
    }
    missing.sort_unstable();
    missing.dedup();
    let interner = ctx.interner;
    let traced: Vec<(Sample, RayCounts)> = missing
        .par_iter()
        .map(|&(o, f, k)| {
            let space = spaces[o as usize].as_ref().expect("interpolatable");
            let ray = space.ray(FacePair::ALL[f as usize], key_coords(k));
            let mut c = RayCounts::default();
            let prim = &tracer.scene.objects[o as usize].prim;
            let s = if prim.intersect(&ray).is_some() {
                let (radiance, tree) = tracer.radiance_on(&ray, o, interner, &mut c);
                Sample { radiance, tree: Some(tree) }
            } else {
                Sample { radiance: Vec3::ZERO, tree: None }
            };
            (s, c)
        })
        .collect();
    let mut counts = RayCounts::default();
    for ((o, f, k), (s, c)) in missing.into_iter().zip(traced) {
        counts += c;
        trees.get_mut(&(o, f)).expect("tree").samples.insert(k, s);
    }
    counts
}

#[cfg(test)]
mod tests;
