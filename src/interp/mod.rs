//! Radiance interpolants (paper §2; Bala, Dorsey, Teller, TOG 1999): per
//! object and face pair a linetree over line space, built lazily from the
//! eye rays of each frame; a pixel whose eye ray lands in an accepted cell
//! is interpolated from 16 samples instead of traced.
//!
//! Where each idea lives:
//! - `linetree`: the 4D trees and the interpolants in their leaves;
//! - `predicate` (with `bound`): the error predicate, which accepts a cell
//!   and says what the acceptance rests on (`deps`);
//! - `build`: vertex samples and the predicate over many cells at once;
//! - `frame`: a frame as named steps (image pass, grouping, build rounds,
//!   tracing the rest, statistics);
//! - this file: the store of one scene's interpolants, with the edits it
//!   takes (invalidation through the ray segment trees, `crate::rst`), its
//!   memory and its `validate`.
//!
//! A frame runs in rounds so that it is parallel and yet deterministic:
//! the eye rays wait by the empty leaf of their linetree they reached; the
//! leaves are built together (their missing vertex samples traced in parallel,
//! then the error predicate per cell in parallel); repeat until each ray
//! has an interpolant, a failed cell, or a cell too small to pay. A cell's
//! verdict depends on the cell alone, never on the thread count or order.

mod blocks;
pub mod bound;
mod build;
pub mod deps;
mod frame;
pub mod linetree;
mod params;
pub mod predicate;
pub mod relight;

pub use frame::{FrameOptions, FrameOutput};
pub use params::{ParamError, Params};

use crate::accel::BoxIndex;
use crate::geometry::Shaft;
use crate::geometry::line_space::{FacePair, Tiles};
use crate::math::Aabb;
use crate::rst::{RstParams, Rsts};
use crate::scene::{Change, Scene};
use crate::trace::Along;
use crate::trace::ray_tree::{Interner, PiId, RayTree};
use deps::{DepStore, Deps, Owner, Tunnel};
use glam::Vec3;
use linetree::{Interpolant, Key, Linetree};
use rayon::prelude::*;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::collections::BTreeMap;
use std::time::Instant;

/// A linetree key: (object slot, (tile · 7 + face slot) · 6 + face pair
/// index). Face slot 0: the whole object; 1 + f: face f of a box
/// (`Primitive::has_faces`), whose samples are hits on its plane
/// (`Primitive::hit_on`).
pub type TreeKey = (u32, u32);

/// Face slots a tile has: the whole object, or one of a box's six faces.
const FACE_SLOTS: u32 = 7;

pub(crate) fn tree_key(object: u32, tile: u32, face: Option<u32>, fp: FacePair) -> TreeKey {
    let slot = face.map_or(0, |f| f + 1);
    (object, (tile * FACE_SLOTS + slot) * 6 + fp.index() as u32)
}

pub(crate) fn key_tile(key: TreeKey) -> u32 {
    key.1 / (6 * FACE_SLOTS)
}

/// The face a linetree holds, if it holds one face of a box.
pub(crate) fn key_face(key: TreeKey) -> Option<u32> {
    ((key.1 / 6) % FACE_SLOTS).checked_sub(1)
}

pub(crate) fn key_pair(key: TreeKey) -> FacePair {
    FacePair::ALL[(key.1 % 6) as usize]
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
    /// coarser cell failed, or the memory cap stopped the frame's builds
    /// (`InterpStats::capped`): traced.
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

    /// The colour of a pixel redone after an edit (paper Plate B: red).
    pub const REBUILT: Vec3 = Vec3::new(0.8, 0.05, 0.05);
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
    /// Recording dependencies and indexing them in the ray segment trees.
    pub index: f64,
}

/// A traced vertex ray: radiance and ray tree (None: it missed the object).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub radiance: Vec3,
    pub tree: Option<RayTree>,
    /// Each light's part, when interpolants keep them (relighting).
    pub split: Option<Box<crate::trace::LightSplit>>,
}

/// The vertex samples of one linetree, by grid point: kept in a list so
/// that the map moves small entries (a sample with its ray tree is large).
#[derive(Default)]
struct Samples {
    index: HashMap<Key, u32>,
    list: Vec<Sample>,
    /// Heap bytes of the samples' ray trees and light splits, counted as
    /// they come: a frame asks after every build round, and walking every
    /// tree at each ask grows with rounds times samples.
    heap: usize,
}

impl Samples {
    fn get(&self, k: Key) -> &Sample {
        &self.list[self.index[&k] as usize]
    }

    /// Adds the sample of a grid point not sampled yet.
    fn insert(&mut self, k: Key, s: Sample) {
        let old = self.index.insert(k, self.list.len() as u32);
        debug_assert!(old.is_none(), "grid point {k:?} sampled twice");
        self.heap += s.tree.as_ref().map_or(0, |r| ray_tree_bytes(r) - std::mem::size_of::<RayTree>())
            + if s.split.is_some() { std::mem::size_of::<crate::trace::LightSplit>() } else { 0 };
        self.list.push(s);
    }

    fn bytes(&self) -> usize {
        self.list.capacity() * std::mem::size_of::<Sample>()
            + self.index.capacity() * (std::mem::size_of::<(Key, u32)>() + 1)
            + self.heap
    }
}

fn ray_tree_bytes(t: &RayTree) -> usize {
    std::mem::size_of::<RayTree>()
        + t.blockers.capacity() * 8
        + t.reflected.as_deref().map_or(0, ray_tree_bytes)
        + t.refracted.as_deref().map_or(0, ray_tree_bytes)
}

/// One linetree with its vertex sample cache.
#[derive(Default)]
struct Tree {
    lines: Linetree,
    samples: Samples,
    /// Test rays evaluated along a ray tree, by grid point and tree: shared
    /// between a cell and its children, which test at its quarter points.
    tests: HashMap<(Key, PiId), Option<Along>>,
    /// Each light's part at those test rays, when kept (relighting).
    test_parts: HashMap<(Key, PiId), [Vec3; crate::trace::MAX_SPLIT_LIGHTS]>,
}

impl Tree {
    /// Bytes of what serves this frame's builds alone: vertex samples and
    /// test rays.
    fn sample_bytes(&self) -> usize {
        self.samples.bytes()
            + self.tests.capacity() * (std::mem::size_of::<((Key, PiId), Option<Along>)>() + 1)
            + self.test_parts.capacity()
                * (std::mem::size_of::<((Key, PiId), [Vec3; crate::trace::MAX_SPLIT_LIGHTS])>() + 1)
    }

    /// Frees them once the tree's builds of the frame are done, and gives
    /// back the room its lists grew into.
    fn end_builds(&mut self) {
        self.samples = Default::default();
        self.tests = HashMap::default();
        self.test_parts = HashMap::default();
        self.lines.trim();
    }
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
    /// Interpolated pixels served by partial interpolants (their pixels
    /// cast the shadow rays of the lights left out).
    pub interpolated_partial: usize,
    /// Partial interpolants built this frame.
    pub cells_partial: usize,
    /// Of those, the ones whose pixels' shadow rays ask a few objects'
    /// intersectors instead of the backend (`linetree::ShadowList`).
    pub cells_shadow_listed: usize,
    /// Eye rays not cast: pixels of blocks interpolated from their
    /// corners' rays alone (`Interpolants::try_block`).
    pub eye_rays_skipped: usize,
    /// Pixels that waited on a cell marked too sparse in an earlier view
    /// (asked again: a new scale, or the mark's views ran out).
    pub sparse_asked: usize,
    /// Pixels by class.
    pub classes: BTreeMap<String, usize>,
    /// Cells that failed the predicate this frame, by reason (split or
    /// marked failed).
    pub failures: BTreeMap<String, usize>,
    pub cells_built: usize,
    /// Pixels traced because the memory cap stopped this frame's builds
    /// (their cells were waiting for a build when the samples held took
    /// the memory past the cap).
    pub capped: usize,
    /// Interpolants accepted this frame.
    pub interpolants_built: usize,
    pub interpolants: usize,
    pub interpolant_bytes: usize,
    pub linetree_bytes: usize,
    /// Dependency records and ray segment trees (edits only).
    pub deps_bytes: usize,
    pub rst_bytes: usize,
    /// Peak bytes of vertex samples (with their ray trees) and test rays
    /// held during the frame: a tree's are freed when its builds of the
    /// frame are done.
    pub sample_bytes: usize,
    pub evicted: usize,
    /// Handles of the interpolants evicted (their dependencies are gone:
    /// pixels they served must be redone before an edit could reach them).
    #[serde(skip)]
    pub evicted_handles: Vec<u32>,
    /// Rays traced to build interpolants (vertex samples and test rays).
    pub sample_rays: crate::trace::RayCounts,
    pub seconds: PhaseSeconds,
}

/// Bytes held, by part.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Memory {
    pub interpolants: usize,
    pub linetrees: usize,
    /// Vertex samples: only during a frame.
    pub samples: usize,
    pub deps: usize,
    pub rsts: usize,
}

impl Memory {
    /// What the memory cap covers.
    pub fn total(&self) -> usize {
        self.interpolants + self.linetrees + self.samples + self.deps + self.rsts
    }
}

/// What an edit took away.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Invalidation {
    /// Interpolants invalidated.
    pub interpolants: usize,
    /// Candidates the ray segment trees returned (before each was tested
    /// against its own tunnel and the position-independent tree).
    pub candidates: usize,
    /// Candidates that were not invalidated (flagged needlessly by the
    /// trees' nodes; their own tunnel or ray tree cleared them).
    pub spared: usize,
    /// Handles of the interpolants invalidated (the pixels they served are
    /// redone).
    #[serde(skip)]
    pub handles: Vec<u32>,
    /// The trees were rebuilt over a larger world box.
    pub rebuilt_trees: bool,
    /// Every interpolant went (`handles` is then empty).
    pub all: bool,
    /// Interpolants that saw a light whose colour or intensity changed and
    /// were carried over to its new emission (`relight`).
    pub relit: usize,
    /// Finding and removing, less `carry_seconds`.
    pub seconds: f64,
    /// Carrying the survivors' corners over to new emissions: an update of
    /// what holds, counted with the next frame's work, not with finding.
    pub carry_seconds: f64,
}

/// What edits need: the dependency record of every interpolant, the ray
/// segment trees over their tunnels, and interpolants with too many tunnels
/// to index (invalidated by any change of geometry).
struct EditIndex {
    deps: DepStore,
    rsts: Rsts,
    unindexed: HashSet<u32>,
}

/// Tunnels per interpolant a key can name (8 bits of it).
const MAX_TUNNELS: usize = 255;

fn rst_key(handle: u32, tunnel: usize) -> u32 {
    debug_assert!(handle < 1 << 24, "more than 16M interpolants");
    handle << 8 | tunnel as u32
}

impl EditIndex {
    fn new(scene: &Scene) -> Self {
        EditIndex {
            deps: DepStore::default(),
            rsts: Rsts::new(rst_box(scene), RstParams::from_env()),
            unindexed: HashSet::default(),
        }
    }

    fn tunnel(deps: &DepStore, key: u32) -> Tunnel {
        deps.get(key >> 8).expect("indexed handles are live").1.tunnels[(key & 255) as usize]
    }

    fn add(&mut self, owner: Owner, deps: Deps) -> u32 {
        let n = deps.tunnels.len();
        let h = self.deps.insert(owner, deps);
        if n > MAX_TUNNELS {
            self.unindexed.insert(h);
            return h;
        }
        let EditIndex { deps, rsts, .. } = self;
        let of = |k: u32| Self::tunnel(deps, k);
        for i in 0..n {
            let t = Self::tunnel(deps, rst_key(h, i));
            rsts.insert(rst_key(h, i), &t, &of);
        }
        h
    }

    fn remove(&mut self, h: u32) -> Option<Owner> {
        let (owner, deps) = self.deps.remove(h)?;
        if !self.unindexed.remove(&h) {
            for i in 0..deps.tunnels.len() {
                self.rsts.forget(rst_key(h, i));
            }
        }
        Some(owner)
    }

    /// Sweeps forgotten keys out of the trees once they are many (a quarter
    /// of the interpolants), and frees their handles for reuse.
    fn tidy(&mut self) {
        if self.rsts.forgotten() * 4 > self.deps.len() * 3 {
            self.rsts.purge();
            self.deps.release();
            self.deps.compact();
        }
    }

    /// Handles whose tunnels meet `v` (candidates from the trees, then each
    /// tested against its own tunnel's shaft); counts the candidates.
    fn meeting(&self, v: &Aabb, out: &mut HashSet<u32>, candidates: &mut usize, spared: &mut usize) {
        let mut seen: HashSet<u32> = HashSet::default();
        self.rsts.query(v, |k| {
            seen.insert(k);
        });
        *candidates += seen.len();
        for k in seen {
            let t = Self::tunnel(&self.deps, k);
            if t.from.union(t.to).overlaps(v) && Shaft::new(t.from, t.to).overlaps(v) {
                out.insert(k >> 8);
            } else {
                *spared += 1;
            }
        }
        out.extend(self.unindexed.iter().copied());
    }
}

/// The ray segment trees' world box: the scene's bounds with room to grow.
fn rst_box(scene: &Scene) -> Aabb {
    let b = scene.bounds();
    if b.is_empty() { Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0)) } else { b.padded(0.1, 1e-3) }
}

/// The interpolant store of a scene: every object's linetrees.
pub struct Interpolator {
    pub params: Params,
    /// Line space tiles by object slot (None: takes no interpolants).
    spaces: Vec<Option<Tiles>>,
    trees: HashMap<TreeKey, Tree>,
    interner: Interner,
    index: BoxIndex,
    frame: u64,
    /// The camera of the last frame, and a counter of views (camera and
    /// resolution) that names the one a sparse mark was made in.
    last_camera: Option<(crate::scene::Camera, Option<crate::scene::Region>)>,
    view: u32,
    /// The first view of the present scale (resolution, field of view and
    /// region): sparse marks made since hold for `SPARSE_VIEWS` views.
    scale_since: u32,
    /// Counts views and changes of geometry: names the scene an
    /// interpolant's eye-clear verdict (`Interpolant::eye_clear`) holds for.
    sight: u32,
    /// Present when edits may come (`editable`): no dependency is kept
    /// and no tree indexed otherwise.
    edits: Option<EditIndex>,
    /// How builds are cut up (memory, not results).
    work: frame::WorkSizes,
}

/// The line space tiles of an object, if it takes interpolants: convex and
/// opaque surfaces only (the guarantee needs convexity).
fn space_of(scene: &Scene, slot: u32) -> Option<Tiles> {
    let o = scene.object(slot);
    (o.prim.is_convex() && !scene.materials[o.material].is_transparent()).then(|| {
        let b = o.prim.bounds();
        let abs = 1e-6 * (1.0 + crate::math::max_abs(b.center()));
        Tiles::new(b, |t| t.padded(0.05, abs))
    })
}

impl Interpolator {
    /// An empty store for a scene; the parameters are checked first.
    pub fn new(scene: &Scene, params: Params) -> Result<Self, ParamError> {
        params.validate()?;
        let mut spaces = vec![None; scene.slot_count()];
        for (s, _) in scene.objects() {
            spaces[s as usize] = space_of(scene, s);
        }
        Ok(Interpolator {
            params,
            spaces,
            trees: HashMap::default(),
            interner: Interner::new(),
            index: BoxIndex::new(scene),
            frame: 0,
            last_camera: None,
            view: 0,
            scale_since: 0,
            sight: 0,
            edits: None,
            work: frame::WorkSizes::default(),
        })
    }

    /// Keeps what edits need from now on: every interpolant's dependencies,
    /// indexed in ray segment trees. Interpolants built before are dropped
    /// (they recorded none).
    pub fn editable(mut self, scene: &Scene) -> Self {
        self.trees.clear();
        self.edits = Some(EditIndex::new(scene));
        self
    }

    pub fn is_editable(&self) -> bool {
        self.edits.is_some()
    }

    /// The dependency record of an interpolant, by handle.
    pub fn deps_of(&self, h: u32) -> Option<&Deps> {
        self.edits.as_ref()?.deps.get(h).map(|x| &x.1)
    }

    /// Tunnels recorded over all interpolants.
    pub fn tunnel_count(&self) -> usize {
        self.edits.as_ref().map_or(0, |e| e.deps.iter().map(|(_, _, d)| d.tunnels.len()).sum())
    }

    /// Handles whose tunnels meet box v, found through the ray segment
    /// trees, and the trees' candidates (before each was tested against its
    /// own tunnel).
    pub fn meeting(&self, v: &Aabb) -> (Vec<u32>, usize) {
        let Some(e) = &self.edits else { return (Vec::new(), 0) };
        let (mut out, mut c, mut s) = (HashSet::default(), 0, 0);
        e.meeting(v, &mut out, &mut c, &mut s);
        let mut out: Vec<u32> = out.into_iter().collect();
        out.sort_unstable();
        (out, c)
    }

    /// The same by testing every tunnel of every interpolant.
    pub fn meeting_by_brute_force(&self, v: &Aabb) -> Vec<u32> {
        let Some(e) = &self.edits else { return Vec::new() };
        e.deps
            .iter()
            .filter(|(_, _, d)| {
                d.tunnels.iter().any(|t| t.from.union(t.to).overlaps(v) && Shaft::new(t.from, t.to).overlaps(v))
            })
            .map(|(h, _, _)| h)
            .collect()
    }

    /// The boxes of the scene's objects, as of the last edit.
    pub fn boxes(&self) -> &BoxIndex {
        &self.index
    }

    pub fn interpolant_count(&self) -> usize {
        self.trees.values().map(|t| t.lines.interpolants()).sum()
    }

    pub fn memory(&self) -> Memory {
        let mut m = Memory::default();
        for t in self.trees.values() {
            let (nodes, interps) = t.lines.bytes();
            m.linetrees += nodes;
            m.interpolants += interps;
            m.samples += t.sample_bytes();
        }
        if let Some(e) = &self.edits {
            m.deps = e.deps.bytes();
            m.rsts = e.rsts.bytes();
        }
        m
    }

    /// The structures' invariants: every linetree's, and with edits the
    /// dependency store's (one record per interpolant, naming its leaf)
    /// and the ray segment trees' (every tunnel where it belongs).
    pub fn validate(&self) -> Result<(), String> {
        for (k, t) in &self.trees {
            t.lines.validate().map_err(|e| format!("linetree {k:?}: {e}"))?;
        }
        let Some(e) = &self.edits else { return Ok(()) };
        let mut held = Vec::new();
        let mut records = 0;
        for (k, t) in &self.trees {
            for (i, it) in t.lines.all_interpolants() {
                let h = it.deps.ok_or(format!("linetree {k:?}: interpolant {i} has no dependency record"))?;
                let (owner, _) = e.deps.get(h).ok_or(format!("interpolant {i} of {k:?}: record {h} is free"))?;
                if owner.key != *k || t.lines.state(owner.node) != linetree::State::Leaf(i) {
                    return Err(format!("record {h} names {owner:?}, not leaf {i} of {k:?}"));
                }
                records += 1;
            }
        }
        if records != e.deps.len() {
            return Err(format!("{} dependency records for {records} interpolants", e.deps.len()));
        }
        for (h, _, d) in e.deps.iter() {
            if !e.unindexed.contains(&h) {
                held.extend(d.tunnels.iter().enumerate().map(|(i, t)| (rst_key(h, i), *t)));
            }
        }
        e.rsts.validate(&held)
    }

    /// Frees an interpolant (its dependency record and tree entries too).
    fn kill(&mut self, h: u32) {
        let Some(e) = &mut self.edits else { return };
        let Some(owner) = e.remove(h) else { return };
        if let Some(t) = self.trees.get_mut(&owner.key) {
            t.lines.remove(owner.node);
        }
    }

    /// Drops every linetree of an object (and the records of their
    /// interpolants).
    /// Drops every linetree of an object (and the records of their
    /// interpolants); returns the handles of those.
    fn drop_object(&mut self, slot: u32) -> Vec<u32> {
        let keys: Vec<TreeKey> = self.trees.keys().filter(|k| k.0 == slot).copied().collect();
        let mut gone = Vec::new();
        for k in keys {
            let t = self.trees.remove(&k).expect("listed");
            gone.extend(self.forget_tree(&t));
        }
        gone
    }

    /// Removes the dependency records of a linetree's interpolants; returns
    /// their handles.
    fn forget_tree(&mut self, t: &Tree) -> Vec<u32> {
        let mut gone = Vec::new();
        if let Some(e) = &mut self.edits {
            for (_, it) in t.lines.all_interpolants() {
                if let Some(h) = it.deps {
                    e.remove(h);
                    gone.push(h);
                }
            }
        }
        gone
    }

    /// Applies an edit of the scene (`scene` is the scene after it): finds
    /// the interpolants it can affect and removes them (paper §5; DESIGN.md,
    /// "Edits"). Without edit tracking, everything the edit touches goes:
    /// with a geometry, material or light change, every interpolant.
    ///
    /// With tracking: the predicate accepted a cell only with every shaft of
    /// its tree clear of every object's box but those the tree names (the
    /// cell's own object, the ends of its arcs, transparent occluders, the
    /// opaque occluder proving a shadow). So an object that leaves its place
    /// affects only the interpolants that name it, found by the lists by
    /// object; an object that arrives somewhere affects those whose tunnels
    /// meet its box, found by the ray segment trees.
    pub fn invalidate(&mut self, change: &Change, scene: &Scene) -> Invalidation {
        let start = Instant::now();
        let mut out = Invalidation::default();
        if change.geometry() {
            // What the eye sees past may have changed.
            self.sight = self.sight.wrapping_add(1);
        }
        if change.geometry() || !change.restyled.is_empty() {
            self.index = BoxIndex::new(scene);
            self.spaces.resize(scene.slot_count(), None);
        }
        let arrived = change.new_regions(scene);
        let rst_bounds = self.edits.as_ref().map(|e| e.rsts.bounds());
        // Trees over a box the edit reaches past are rebuilt over a larger
        // one, and every interpolant goes (their tunnels to the background
        // were clipped to the old box); so with a moved light, which can
        // newly face, reach or shadow anything; so without tracking.
        let grows = rst_bounds.is_some_and(|b| arrived.iter().any(|r| !r.is_empty() && b.union(*r) != b));
        let moved_light = change.lights.iter().any(|l| l.2) || change.rescaled;
        let touches = change.geometry() || !change.restyled.is_empty() || !change.lights.is_empty();
        if (self.edits.is_none() && touches) || grows || moved_light {
            out.interpolants = self.interpolant_count();
            out.all = true;
            // Freed on a thread of their own (or here, if none starts):
            // nothing waits for the memory.
            let tracked = self.edits.is_some();
            let old = (std::mem::take(&mut self.trees), self.edits.take());
            let _ = std::thread::Builder::new().name("retrace-free".into()).spawn(move || drop(old));
            if tracked {
                self.edits = Some(EditIndex::new(scene));
            }
            out.rebuilt_trees = grows;
            // Line spaces depend on objects alone.
            if change.geometry() || !change.restyled.is_empty() {
                for (s, _) in scene.objects() {
                    self.spaces[s as usize] = space_of(scene, s);
                }
            }
            out.seconds = start.elapsed().as_secs_f64();
            return out;
        }
        let Some(e) = self.edits.as_ref() else {
            out.seconds = start.elapsed().as_secs_f64();
            return out;
        };
        let mut dead: HashSet<u32> = HashSet::default();
        // Geometry: the interpolants that name an object that left, and
        // those whose tunnels meet where one arrived.
        let left: Vec<u32> = change.removed.iter().chain(&change.moved).map(|x| x.0).collect();
        for &s in &left {
            dead.extend(e.deps.naming(s).into_iter().map(|x| x.0));
        }
        for v in &arrived {
            e.meeting(v, &mut dead, &mut out.candidates, &mut out.spared);
        }
        // Materials: the object's own interpolants unless only ρd changed
        // within the range their check held for; those that meet the object
        // beyond their first hit (a reflection, a filter); with a change of
        // transparency, the shadows it proved too.
        let mut respaced = Vec::new();
        for r in &change.restyled {
            let (s, diffuse_only) = (r.slot, r.diffuse_only);
            let m = scene.material_of(s);
            let (lo, hi) = scene.diffuse_range(m);
            let opacity = self.spaces[s as usize].is_some() != space_of(scene, s).is_some();
            if opacity {
                respaced.push(s);
            }
            for (h, only_occluder) in e.deps.naming(s) {
                if !(only_occluder && diffuse_only && !opacity) {
                    dead.insert(h);
                }
            }
            for (k, t) in self.trees.iter_mut() {
                if k.0 != s {
                    continue;
                }
                for it in t.lines.interpolants_mut() {
                    let Some(h) = it.deps else { continue };
                    let d = &e.deps.get(h).expect("live").1;
                    if !diffuse_only || !d.holds_for(lo, hi) || d.objects.contains(&s) {
                        dead.insert(h);
                    } else if let Some(r) = it.relight.as_deref_mut() {
                        // Its test ranges were found for the old ρd.
                        r.forget_ranges();
                    }
                }
            }
        }
        // A light's colour or intensity: what sees it, unless its check
        // still holds at the new emission (then its corners follow it).
        let mut rho_ranges = Vec::new();
        for &(l, old, _) in &change.lights {
            let k = relight::factor(old, scene.lights[l as usize].emission());
            // The handles that see the light, and their linetrees; each
            // linetree's interpolants then in memory order (the work is
            // bound by memory latency).
            let seen: Vec<(u32, TreeKey)> =
                e.deps.seeing(l).filter(|(h, _)| !dead.contains(h)).map(|(h, o)| (h, o.key)).collect();
            let mut sees = vec![false; seen.iter().map(|&(h, _)| h as usize + 1).max().unwrap_or(0)];
            let mut keys: HashSet<TreeKey> = HashSet::default();
            for &(h, key) in &seen {
                sees[h as usize] = true;
                keys.insert(key);
            }
            // The interpolants to visit, gathered across trees first: one
            // tree can hold most of them, and threads split them evenly.
            let mut judges = Vec::new();
            let mut its: Vec<(u32, usize, &mut Interpolant)> = Vec::with_capacity(seen.len());
            // Not the trees of objects that left: they go whole below (and a
            // slot may be free now; found by a stress run of random sessions).
            let stays = |key: &TreeKey| keys.contains(key) && !left.contains(&key.0);
            for (key, t) in self.trees.iter_mut().filter(|(key, _)| stays(key)) {
                judges.push(relight::Judge {
                    ambient: scene.settings.ambient,
                    rho_max: bound::rho_max(scene, key.0),
                    epsilon: self.params.epsilon,
                    tau: self.params.tau,
                });
                let j = judges.len() - 1;
                its.extend(t.lines.interpolants_mut().filter_map(|it| {
                    let h = it.deps.filter(|&h| sees.get(h as usize).copied().unwrap_or(false))?;
                    Some((h, j, it))
                }));
            }
            let verdicts: Vec<relight::Rescaled> =
                its.par_iter_mut().with_min_len(64).map(|(_, j, it)| relight::rescale(it, l, k, &judges[*j])).collect();
            // What survives follows the light: an update, not a finding.
            let carry = Instant::now();
            its.par_chunks_mut(256).zip(verdicts.par_chunks(256)).for_each(|(chunk, vs)| {
                for ((_, _, it), v) in chunk.iter_mut().zip(vs) {
                    if matches!(v, relight::Rescaled::Kept { .. }) {
                        relight::carry(it, l, k);
                    }
                }
            });
            out.carry_seconds += carry.elapsed().as_secs_f64();
            for ((h, _, _), v) in its.iter().zip(verdicts) {
                match v {
                    relight::Rescaled::Kept { rho } => {
                        rho_ranges.push((*h, rho));
                        out.relit += 1;
                    }
                    relight::Rescaled::Dead => {
                        dead.insert(*h);
                    }
                }
            }
        }
        if let Some(e) = &mut self.edits {
            for (h, (lo, hi)) in rho_ranges {
                if let Some(d) = e.deps.get_mut(h) {
                    (d.rho_lo, d.rho_hi) = (lo, hi);
                }
            }
        }
        out.handles = dead.into_iter().collect();
        out.handles.sort_unstable();
        for &h in &out.handles {
            self.kill(h);
        }
        out.interpolants = out.handles.len();
        for s in left.iter().chain(&respaced) {
            let gone = self.drop_object(*s);
            out.interpolants += gone.len();
            out.handles.extend(gone);
        }
        out.handles.sort_unstable();
        // Removed first: a slot freed and taken again by an insert of the
        // same change holds the new object.
        for (s, _) in &change.removed {
            self.spaces[*s as usize] = None;
        }
        for &s in change.added.iter().chain(change.moved.iter().map(|x| &x.0)).chain(&respaced) {
            self.spaces[s as usize] = space_of(scene, s);
        }
        if let Some(e) = &mut self.edits {
            e.tidy();
        }
        out.seconds = start.elapsed().as_secs_f64() - out.carry_seconds;
        out
    }

    /// Holds the memory cap: drops whole linetrees, least recently used
    /// first, until the rest fits. Returns how many interpolants went, and
    /// the handles of those that had dependency records.
    fn enforce_memory_limit(&mut self) -> (usize, Vec<u32>) {
        let limit = self.params.memory_limit;
        if limit == 0 {
            return (0, Vec::new());
        }
        let mut order: Vec<(u64, TreeKey)> = self
            .trees
            .iter()
            .map(|(k, t)| (t.lines.all_interpolants().map(|(_, i)| i.last_used()).max().unwrap_or(0), *k))
            .collect();
        order.sort_unstable();
        let (mut evicted, mut handles) = (0, Vec::new());
        for (_, k) in order {
            if self.memory().total() <= limit {
                break;
            }
            let t = self.trees.remove(&k).expect("listed");
            evicted += t.lines.interpolants();
            handles.extend(self.forget_tree(&t));
        }
        if let Some(e) = &mut self.edits {
            e.tidy();
        }
        (evicted, handles)
    }
}

#[cfg(test)]
mod tests;
