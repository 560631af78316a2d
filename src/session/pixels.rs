//! The fixed viewpoint (DESIGN.md, beyond the paper): while the camera
//! stands still, the last frame's per-pixel records (`render::records`)
//! say which pixels an edit can reach, and only those are rendered again.
//!
//! A pixel is redone when
//! - the interpolant that served it was invalidated;
//! - its eye segment meets a region the edit changed (an object's old or
//!   new bounds): what it sees first may change;
//! - (traced) a segment of its ray tree meets such a region: a shadow ray
//!   to a light, a reflected or refracted segment, a ray to the background;
//! - (traced) its tree meets an object whose material changed, beyond its
//!   first hit or as a transparent occluder; or its first hit's material
//!   changed in more than its diffuse colour;
//! - a light it sees changed colour or intensity and its part of the pixel
//!   is not known, or any light moved.
//!
//! A change of the first hit's diffuse colour alone is a multiply-add,
//! L += Δdiffuse · basis, and so is a change of a light's brightness on a
//! pixel whose part of it is known, L += (new / old − 1) · part: a traced
//! pixel, or one served by an interpolant that relighting carried over to
//! the new emission (`crate::interp::relight`). Interpolated pixels need no
//! check of their shadows and reflections: their interpolant's validity
//! covers them, and the interpolants an edit affects are invalidated.
//!
//! An opaque object gone from a place (deleted, moved away, made
//! transparent) can have changed a ray only by being hit, which the ray's
//! node records, or by blocking a shadow ray: for such a place only the
//! shadow rays logged as blocked are tested, and those whose blocker the
//! log names (`LogNode::blockers`) by that name alone: a ray stays blocked
//! while what blocked it stays.
//!
//! Not every pixel an edit reaches is rendered again (`FixedView::reach`):
//! - after a removal alone (no transmitting material in the scene), a
//!   pixel whose only changed rays are shadow rays of its first hit that a
//!   removed object blocked casts those again from its hit, found again as
//!   the tracer found it, and gains each light let through: the same sum
//!   a re-trace would make, up to rounding (`Tracer::reshade`);
//! - a pixel an invalidated interpolant served keeps its value if its own
//!   rays as the tracer would cast them (its first hit, which casts no
//!   secondary ray, and that hit's shadow rays) miss the edit, or only
//!   meet what a removal took away (then re-shaded as above): the value
//!   was within ε·max(L, τ) of a radiance that did not change, or that
//!   gained exactly what was added, so it stays within the bound. It then
//!   keeps the node the tracer would log, every shadow ray counted blocked
//!   by an unknown blocker, so that later edits test them all.
//!
//! A shadow ray cast again is tested against the few objects that can
//! block it (`Occluders`, `Near`: the cone from its light through the
//! removed objects' box, then the tile's shaft), with the intersectors the
//! backends themselves call, so it gets the backend's answer without a
//! traversal.
//!
//! Segments are tested against boxes padded by a relative 1e-4 (the spawn
//! offset of the tracer is 1e-4 of the coordinates), first by 16 × 16 tile
//! (shafts from the tile's hit points to each light it sees, and its box of
//! points), then pixel by pixel.

use crate::accel::{Accel, BoxIndex};
use crate::geometry::Primitive;
use crate::geometry::Shaft;
use crate::interp::{Invalidation, PixelClass};
use crate::math::{Aabb, Ray};
use crate::render::{FrameRecords, Pixels, records::NOT_SERVED};
use crate::scene::{Camera, Change, EyeRays, Scene};
use crate::trace::log::{LogNode, MANY_BLOCKERS, NO_BLOCKER, NodeKind, light_bit};
use crate::trace::ray_tree::BACKGROUND;
use crate::trace::{Recast, Tracer};
use glam::Vec3;
use rayon::prelude::*;
use rustc_hash::FxHashSet as HashSet;
use std::ops::Range;

/// Side of a culling tile, in pixels.
const TILE: u32 = 16;

/// Nodes below which the view never compacts (small in tests, so that
/// their sessions compact often).
const COMPACT_MIN: usize = if cfg!(test) { 64 } else { 1 << 16 };

/// What the segments of a tile's traced pixels can meet.
#[derive(Clone, Debug, Default)]
struct TileSummary {
    /// Box of every node's points.
    points: Option<Aabb>,
    /// Lights a shadow ray went to from some node of the tile.
    lights: u32,
    /// Of those, the lights some shadow ray to was blocked.
    blocked: u32,
    /// What blocked them (sorted, unique), and whether some blocker is
    /// not known (those rays are then culled by the shafts).
    blockers: Vec<u32>,
    unknown_blockers: bool,
    /// Shafts from `points` to each light in `lights`, in light order.
    shafts: Vec<Shaft>,
    /// Some ray of the tile's trees leaves the scene.
    escapes: bool,
    /// Interpolants that served its pixels, and objects its pixels' trees
    /// meet (first hits, later hits, filters): sorted, unique.
    handles: Vec<u32>,
    objects: Vec<u32>,
}

impl TileSummary {
    /// Takes in what another summary holds (shafts from the union of
    /// their points), in place: most tiles summarised again gain a few
    /// pixels, and fresh lists for each cost more than the merge.
    fn absorb(&mut self, o: TileSummary, scene: &Scene) {
        let merge = |a: &mut Vec<u32>, b: Vec<u32>| {
            let n = a.len();
            a.extend(b);
            if a.len() > n {
                a.sort_unstable();
                a.dedup();
            }
        };
        let points = match (self.points, o.points) {
            (Some(a), Some(b)) => Some(a.union(b)),
            (a, b) => a.or(b),
        };
        let lights = self.lights | o.lights;
        // Made anew even for the same box and lights: a light may have
        // moved since (a moved light redoes every pixel, and a tile cut by
        // the image's edge, with fewer than half a tile of pixels, is
        // absorbed into: its shafts still went to the light's old place,
        // and a deletion after the move missed the shadow rays that the
        // deleted object blocked; found by a stress run of the random
        // sessions).
        self.shafts = points.map_or_else(Vec::new, |pts| light_shafts(pts, lights, scene));
        (self.points, self.lights) = (points, lights);
        self.blocked |= o.blocked;
        merge(&mut self.blockers, o.blockers);
        self.unknown_blockers |= o.unknown_blockers;
        self.escapes |= o.escapes;
        merge(&mut self.handles, o.handles);
        merge(&mut self.objects, o.objects);
    }

    /// Notes blockers a node now names (`LogNode::blockers`' form).
    fn add_blockers(&mut self, b: [u32; 2]) {
        match b {
            [_, MANY_BLOCKERS] => self.unknown_blockers = true,
            _ => {
                for o in b.into_iter().filter(|&o| o != NO_BLOCKER) {
                    if let Err(i) = self.blockers.binary_search(&o) {
                        self.blockers.insert(i, o);
                    }
                }
            }
        }
    }

    /// Whether a box may meet a ray of the tile's trees beyond their eye
    /// segments; for the place of an object gone (`gone`: its slot), a
    /// node on it or a shadow ray it blocked.
    fn near(&self, bounds: &Aabb, gone: Option<u32>) -> bool {
        let Some(points) = self.points else { return false };
        if let Some(slot) = gone {
            let mut shafts = self.shafts.iter();
            return self.objects.binary_search(&slot).is_ok()
                || self.blockers.binary_search(&slot).is_ok()
                || self.unknown_blockers
                    && (0..32).filter(|&i| self.lights & (1 << i) != 0).any(|i| {
                        let s = shafts.next();
                        self.blocked & (1 << i) != 0 && s.is_some_and(|s| s.overlaps(bounds))
                    });
        }
        self.escapes || points.overlaps(bounds) || self.shafts.iter().any(|s| s.overlaps(bounds))
    }
}

/// Shafts from a box of points to each light of `lights`, in light order.
fn light_shafts(pts: Aabb, lights: u32, scene: &Scene) -> Vec<Shaft> {
    let mut out = Vec::new();
    for (i, l) in scene.lights.iter().enumerate() {
        if lights & light_bit(i) != 0 {
            out.push(Shaft::new(pts, Aabb::new(l.position, l.position)));
        }
    }
    out
}

/// The records of the frame on screen, kept up to date with every edit
/// while the view stands still.
pub struct FixedView {
    /// The camera (with the frame's size) the records are for.
    pub camera: Camera,
    /// Shared with the frames handed out until an edit writes it.
    pub rgb: Pixels,
    pub classes: Vec<PixelClass>,
    px: Vec<Pixel>,
    /// The logged nodes, in the lists the workers wrote them in (moved in,
    /// not copied: copying a frame's took a tenth of a second), and how
    /// many they hold.
    chunks: Vec<Vec<LogNode>>,
    stored: usize,
    /// Nodes kept at the last compaction: once as many again were
    /// appended, it is time for the next (amortised, and with no need to
    /// read a pixel's old span when it is replaced).
    live: usize,
    lights: usize,
    /// Each light's part of every pixel, a plane a light (a light edit
    /// reads its own plane alone), and each pixel's `KNOWN`, `PATCHED`
    /// and `BASIS_KNOWN` flags, apart from `px` for the same reason.
    contrib: Vec<Vec<Vec3>>,
    flags: Vec<u8>,
    tiles: Vec<TileSummary>,
    tiles_x: u32,
    /// Pixels to render again (dense and apart: every pass asks it of
    /// every pixel it looks at), their count, and the order they were
    /// marked in (a few percent of the frame, usually: not found by a scan
    /// of every pixel).
    dirty: Vec<bool>,
    dirty_count: usize,
    marked: Vec<u32>,
}

/// What the view keeps of a pixel beside its value, class and lights'
/// parts, in one place: each pass over the pixels an edit reaches reads
/// several of these, and one cache line is cheaper than a dozen arrays.
#[derive(Clone, Copy, Debug)]
struct Pixel {
    /// Slot of the first hit (BACKGROUND for none) and its distance.
    first: u32,
    t: f32,
    basis: Vec3,
    served: u32,
    /// Its nodes: `chunks[chunk][start..start + len]`.
    chunk: u32,
    start: u32,
    len: u32,
    /// The lights its nodes' blocked shadow rays went to.
    blocked: u32,
}

/// `FixedView::flags`: each light's part is known (`contrib`);
const KNOWN: u8 = 1;
/// updated in place since it was last rendered (equal to a fresh render up
/// to float rounding, not bit for bit);
const PATCHED: u8 = 2;
/// `basis` still holds (a light's part scaled in place changed D, so a
/// later change of the diffuse colour redoes the pixel).
const BASIS_KNOWN: u8 = 4;
/// interpolated, and kept when its interpolant was invalidated (its own
/// rays miss the edit): no interpolant answers for it, its node
/// (`Tracer::reshade`) does.
const ORPHAN: u8 = 8;

impl Pixel {
    const EMPTY: Pixel = Pixel {
        first: BACKGROUND,
        t: f32::INFINITY,
        basis: Vec3::ZERO,
        served: NOT_SERVED,
        chunk: 0,
        start: 0,
        len: 0,
        blocked: 0,
    };
}

#[inline]
fn has(flags: u8, f: u8) -> bool {
    flags & f != 0
}

#[inline]
fn set(flags: &mut u8, f: u8, on: bool) {
    *flags = if on { *flags | f } else { *flags & !f };
}

/// What marking took and found.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Marked {
    pub redo: usize,
    /// Pixels updated in place (multiply-adds and re-shades).
    pub updated: usize,
    /// Pixels of invalidated interpolants kept, their own rays clear of
    /// the edit (or re-shaded), and pixels re-shaded: shadow rays cast
    /// again where something that blocked them went.
    pub kept: usize,
    pub reshaded: usize,
    pub seconds: f64,
}

fn pad(b: &Aabb) -> Aabb {
    let m = 1e-4 * crate::math::max_abs(b.min).max(crate::math::max_abs(b.max)).max(1e-3);
    Aabb::new(b.min - Vec3::splat(m), b.max + Vec3::splat(m))
}

/// What a traced pixel needs after an edit (`tree_verdict`).
enum Verdict {
    Keep,
    Redo,
    /// Its first hit's shadow rays to these lights cast again.
    Recast(u32),
}

/// The slab test of a ray against a box, with the ray's inverse direction.
#[inline]
fn slab(b: &Aabb, r: &Ray, inv: Vec3) -> bool {
    let t0 = (b.min - r.o) * inv;
    let t1 = (b.max - r.o) * inv;
    let (lo, hi) = (t0.min(t1), t0.max(t1));
    lo.max_element().max(r.tmin) <= hi.min_element().min(r.tmax)
}

/// What the pass over pixels past their eye segments needs
/// (`FixedView::reach`).
struct Reach<'a> {
    shapes: &'a [Shape<'a>],
    /// The shapes' union, and their slots (a lookup, not a scan of tens of
    /// shapes per node).
    all: Aabb,
    edited: Vec<bool>,
    /// Handles of the interpolants invalidated.
    dead: Vec<bool>,
    /// The tracer, to keep pixels of invalidated interpolants, and to
    /// re-shade after a removal.
    keep: Option<&'a Tracer<'a>>,
    reshade: Option<&'a Tracer<'a>>,
    /// What can block a shadow ray cast again.
    occluders: Occluders,
    eye: &'a EyeRays,
    scene: &'a Scene,
}

/// What a traced pixel's tree needs after an edit: kept, redone, or (after
/// a removal) its first hit's shadow rays to some lights cast again.
/// Reasons, over its nodes: a node on an edited object (`edited`: their
/// slots), a shadow ray an edited object blocked, or one of its rays, as
/// the tracer cast it, hitting a shape (each ray first against the shapes'
/// union `all`, then each shape's box, then its primitive). With `recast`
/// (every shape gone), the first node's blocked shadow rays are cast
/// again, not the pixel redone.
fn tree_verdict(
    nodes: &[LogNode],
    shapes: &[&Shape],
    edited: &[bool],
    all: &Aabb,
    scene: &Scene,
    recast: bool,
) -> Verdict {
    // Shapes gone test blocked shadow rays alone.
    let every = shapes.iter().any(|v| !v.gone);
    // Each ray is tested as it comes: a list of them to test after the
    // cheap checks cost more to fill than it saved.
    let meets = |r: &Ray, gone_too: bool| {
        let inv = r.d.recip();
        slab(all, r, inv)
            && shapes.iter().any(|v| (gone_too || !v.gone) && slab(&v.bounds, r, inv) && v.prim.intersect(r).is_some())
    };
    let on = |o: u32| edited.get(o as usize).copied().unwrap_or(false);
    let mut again = 0;
    for (i, n) in nodes.iter().enumerate() {
        let first = i == 0 && recast;
        match n.kind {
            NodeKind::Hit => {
                if i > 0 && (on(n.object) || (every && meets(&n.ray(), false))) {
                    return Verdict::Redo;
                }
                // A blocked ray whose blocker is known changes only if that
                // blocker was edited; the others, by geometry.
                let known = n.known_blockers();
                if known.is_some_and(|b| b.iter().any(|&o| on(o))) {
                    if !first {
                        return Verdict::Redo;
                    }
                    again |= n.blocked;
                }
                let unknown = if known.is_some() { 0 } else { n.blocked };
                let cast = if every { n.lights } else { unknown };
                for (l, light) in scene.lights.iter().enumerate() {
                    let bit = light_bit(l);
                    if cast & bit != 0 && again & bit == 0 && meets(&n.shadow_ray(light.position), unknown & bit != 0) {
                        if !first {
                            return Verdict::Redo;
                        }
                        again |= bit;
                    }
                }
            }
            NodeKind::Background => {
                if every && meets(&n.ray(), false) {
                    return Verdict::Redo;
                }
            }
            NodeKind::Filter => {
                if on(n.object) {
                    return Verdict::Redo;
                }
            }
        }
    }
    if again != 0 { Verdict::Recast(again) } else { Verdict::Keep }
}

/// The shadow rays of `mask` cast again from a traced pixel's first node,
/// its hit found again as the tracer found it (None if it is not the same:
/// the pixel is redone).
fn recast_first(node: &LogNode, ray: &Ray, tracer: &Tracer, mask: u32, near: &Near) -> Option<Recast> {
    if node.kind != NodeKind::Hit || ray.o != node.origin || ray.d != node.dir {
        return None;
    }
    let hit = tracer.hit_again(ray, node.object, node.t)?;
    tracer.reshade(ray, hit, |l, _| Some(mask & light_bit(l) != 0), |l, r| near.occluder(l, r, tracer)).map(|r| r.2)
}

/// The node of an interpolated pixel whose rays, as the tracer would cast
/// them, miss every shape: its first hit is the one it had, not on a
/// shape, casts no secondary ray, and no shadow ray of it meets one; with
/// `removal` (every shape gone), shadow rays that meet one are cast again
/// (`Recast`, empty if none). None if the pixel must be redone.
fn untouched(
    p: &Pixel,
    ray: &Ray,
    tracer: &Tracer,
    shapes: &[Shape],
    all: &Aabb,
    near: &Near,
    removal: bool,
) -> Option<(LogNode, Recast)> {
    if p.first == BACKGROUND || shapes.iter().any(|v| v.slot == p.first) {
        return None;
    }
    let hit = tracer.hit_again(ray, p.first, p.t)?;
    // Whether it was blocked is not known: every shape is tested.
    let (node, secondary, r) = tracer.reshade(
        ray,
        hit,
        |l, r| {
            let inv = r.d.recip();
            let meets = slab(all, r, inv)
                && near.shapes_to(l).iter().any(|&i| {
                    let v = &shapes[i as usize];
                    slab(&v.bounds, r, inv) && v.prim.intersect(r).is_some()
                });
            debug_assert_eq!(
                meets,
                slab(all, r, inv) && shapes.iter().any(|v| slab(&v.bounds, r, inv) && v.prim.intersect(r).is_some()),
                "the tile's shaft holds every shape a shadow ray meets"
            );
            (removal || !meets).then_some(meets)
        },
        |l, r| near.occluder(l, r, tracer),
    )?;
    (!secondary).then_some((node, r))
}

/// Objects a light's pool may hold (`Occluders`), and a tile's list
/// (`Near`), before the backend casts the rays instead: a box test each
/// costs about a fortieth of a traversal.
const POOL_OCCLUDERS: usize = 1024;
const FEW_OCCLUDERS: usize = 16;

/// What can block a shadow ray cast again after a removal, by light. Such
/// a ray meets the place of something removed (the box `all`), so it lies
/// in the cone from its light through that box, up to the far side of the
/// scene: the pool is the objects whose boxes meet that cone, each tile
/// takes from it those in its own shaft (`Near`). A ray is tested against
/// those with their own intersectors, the test both backends run on every
/// object a traversal reaches, so it is blocked exactly when the backend
/// would say so. `None` for a light (the backend casts): no box index, the
/// light inside `all`, a mesh in the pool, or more than `POOL_OCCLUDERS`.
struct Occluders {
    all: Aabb,
    pools: Vec<Option<Vec<(u32, Aabb)>>>,
}

impl Occluders {
    fn new(all: Aabb, scene: &Scene, index: Option<&BoxIndex>) -> Self {
        let world = scene.bounds();
        let pools = scene
            .lights
            .iter()
            .map(|light| {
                let (index, l) = (index?, light.position);
                let gap = (all.min - l).max(l - all.max).max(Vec3::ZERO).length();
                let reach = world.union(Aabb::new(l, l));
                let far = (reach.min - l).abs().max((reach.max - l).abs()).length();
                // A point of the cone within the scene lies at most
                // far / gap times as far from the light as the box.
                let stretch = far / gap * 1.001;
                if all.is_empty() || !(gap > 0.0 && stretch.is_finite()) {
                    return None;
                }
                let end = Aabb::new(l + (all.min - l) * stretch, l + (all.max - l) * stretch);
                let cone = Shaft::new(pad(&Aabb::new(l, l)), end);
                let mut found = Vec::new();
                let mut few = true;
                index.query(&pad(&cone.bounds), |o| {
                    let b = pad(&index.bounds(o));
                    if cone.overlaps(&b) {
                        few = found.len() < POOL_OCCLUDERS
                            && !matches!(scene.object(o).prim.shape, crate::geometry::Shape::Mesh(_));
                        found.push((o, b));
                    }
                    few
                });
                few.then_some(found)
            })
            .collect();
        Occluders { all, pools }
    }
}

/// A tile's part of the pools (`Occluders`): for each light, those in the
/// shaft from the box of the tile's first hits to the light (`None`: the
/// backend casts); and the edit's shapes in that shaft, the only ones a
/// shadow ray from one of those hits can meet. Its lists are refilled tile
/// after tile.
struct Near {
    /// Filled for the tile at hand.
    filled: bool,
    all: Aabb,
    objects: Vec<(u32, Aabb)>,
    ranges: Vec<Option<(u32, u32)>>,
    /// Indices into `Reach::shapes`, by light (`shape_ranges`).
    shapes: Vec<u32>,
    shape_ranges: Vec<(u32, u32)>,
}

impl Default for Near {
    fn default() -> Self {
        Near {
            filled: false,
            all: Aabb::EMPTY,
            objects: Vec::new(),
            ranges: Vec::new(),
            shapes: Vec::new(),
            shape_ranges: Vec::new(),
        }
    }
}

impl Near {
    /// For the next tile.
    fn clear(&mut self) {
        self.filled = false;
    }

    /// The lists of the tile at hand, filled on first use (`points`: its
    /// first hits' box).
    fn of_tile(&mut self, r: &Reach, tracer: &Tracer, points: impl FnOnce() -> Aabb) -> &Near {
        if !self.filled {
            self.fill(&r.occluders, r.shapes, points(), r.scene, tracer.scale);
            self.filled = true;
        }
        self
    }

    fn fill(&mut self, pools: &Occluders, shapes: &[Shape], points: Aabb, scene: &Scene, scale: f32) {
        self.objects.clear();
        self.ranges.clear();
        self.shapes.clear();
        self.shape_ranges.clear();
        self.all = pools.all;
        let bounded = !points.is_empty() && points.min.is_finite() && points.max.is_finite();
        let m = crate::math::max_abs(points.min).max(crate::math::max_abs(points.max));
        // Rays leave from just above the hits.
        let off = Vec3::splat(4.0 * crate::trace::spawn_offset(Vec3::splat(m), scale));
        let points = Aabb::new(points.min - off, points.max + off);
        for (li, light) in scene.lights.iter().enumerate() {
            let shaft = bounded.then(|| Shaft::new(points, pad(&Aabb::new(light.position, light.position))));
            let start = self.shapes.len() as u32;
            let within = |v: &Shape| shaft.as_ref().is_none_or(|s| s.overlaps(&v.bounds));
            self.shapes.extend((0..shapes.len() as u32).filter(|&i| within(&shapes[i as usize])));
            self.shape_ranges.push((start, self.shapes.len() as u32));
            let pool = pools.pools.get(li).and_then(Option::as_ref);
            let range = pool.zip(shaft.as_ref()).and_then(|(pool, shaft)| {
                let start = self.objects.len();
                self.objects.extend(pool.iter().filter(|(_, b)| shaft.overlaps(b)));
                let n = self.objects.len() - start;
                if n > FEW_OCCLUDERS {
                    self.objects.truncate(start);
                    return None;
                }
                Some((start as u32, self.objects.len() as u32))
            });
            self.ranges.push(range);
        }
    }

    /// The edit's shapes (indices into `Reach::shapes`) a shadow ray to
    /// `light` from one of the tile's first hits can meet.
    fn shapes_to(&self, light: usize) -> &[u32] {
        let (a, b) = self.shape_ranges[light];
        &self.shapes[a as usize..b as usize]
    }

    /// What blocks a shadow ray to `light` now (`Accel::occluder`'s
    /// answer). The pools hold a ray's occluders only if it meets the
    /// place of something removed: a ray cast again for a blocker gone may
    /// be another light's of the same node, which need not.
    fn occluder(&self, light: usize, r: &Ray, tracer: &Tracer) -> Option<Option<u32>> {
        let inv = r.d.recip();
        let Some(Some((a, b))) = self.ranges.get(light).filter(|_| slab(&self.all, r, inv)) else {
            return tracer.accel.occluder(r);
        };
        let by = self.objects[*a as usize..*b as usize]
            .iter()
            .find(|(o, b)| slab(b, r, inv) && tracer.scene.object(*o).prim.intersect(r).is_some())
            .map(|&(o, _)| Some(o));
        debug_assert_eq!(by.is_some(), tracer.accel.occluded(r), "the candidates hold every occluder");
        by
    }
}

/// A box of the first hits of a tile's pixels (`pxs`: its band's, `w`
/// wide; columns `xs`, rows `ys` of the image, the band's first row
/// `ys.start`): its corner rays from the nearest hit to past the farthest.
/// An eye ray's direction D is affine in the pixel, so the hit at t is
/// o + (t |D'| / |D|) D' for D' a blend of the corners' unit directions;
/// that factor is at most the longest corner D over the distance of their
/// plane from the eye.
fn first_hits_box(pxs: &[Pixel], w: usize, xs: Range<usize>, ys: Range<usize>, eye: &EyeRays) -> Aabb {
    let (mut t0, mut t1) = (f32::INFINITY, 0.0f32);
    for y in 0..ys.len() {
        for p in &pxs[y * w + xs.start..y * w + xs.end] {
            if p.first != BACKGROUND {
                (t0, t1) = (t0.min(p.t), t1.max(p.t));
            }
        }
    }
    let mut b = Aabb::EMPTY;
    if t0 <= t1 {
        let (x0, x1, y0, y1) = (xs.start, xs.end - 1, ys.start, ys.end - 1);
        let corners =
            [(x0, y0), (x1, y0), (x0, y1), (x1, y1)].map(|(x, y)| eye.direction(x as f32 + 0.5, y as f32 + 0.5));
        let n = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
        let near = if n.length() > 0.0 { n.normalize().dot(corners[0]).abs() } else { 0.0 };
        let longest = corners.iter().fold(0.0f32, |m, d| m.max(d.length()));
        let stretch = if near > 0.0 { longest / near * 1.0001 } else { f32::INFINITY };
        for d in corners {
            for t in [t0, t1 * stretch] {
                let q = eye.eye() + d.normalize() * t;
                b = b.union(Aabb::new(q, q));
            }
        }
    }
    b
}

/// What one band of tiles found (`FixedView::reach`).
#[derive(Default)]
struct BandOut {
    marks: Vec<u32>,
    /// Nodes of the interpolated pixels kept, and those pixels.
    nodes: Vec<LogNode>,
    adopted: Vec<u32>,
    /// Traced pixels re-shaded: lights now clear, blockers found.
    fixes: Vec<(u32, u32, [u32; 2])>,
    kept: usize,
    reshaded: usize,
}

/// An object's old or new place: its padded box, for culling, and its
/// primitive, for the exact test.
struct Shape<'a> {
    slot: u32,
    bounds: Aabb,
    prim: &'a Primitive,
    /// An opaque object gone from here (deleted, moved away, or now
    /// transparent): a ray it was on either hit it (its node names it) or
    /// was a shadow ray it blocked, so only blocked shadow rays are tested.
    gone: bool,
}

/// The shapes' slots, as a lookup by slot.
fn slots_of(shapes: &[Shape]) -> Vec<bool> {
    let mut on = vec![false; shapes.iter().map(|v| v.slot as usize + 1).max().unwrap_or(0)];
    shapes.iter().for_each(|v| on[v.slot as usize] = true);
    on
}

impl Shape<'_> {
    /// Whether a ray, as the tracer cast it, hits the object.
    fn meets(&self, r: &Ray) -> bool {
        self.bounds.clip(r).is_some() && self.prim.intersect(r).is_some()
    }
}

impl FixedView {
    /// The records of a whole frame (`pieces` cover every pixel).
    pub fn new(
        camera: Camera,
        rgb: Pixels,
        classes: Vec<PixelClass>,
        pieces: Vec<FrameRecords>,
        scene: &Scene,
    ) -> Self {
        let n = rgb.len();
        let tiles_x = camera.width.div_ceil(TILE);
        let tiles_y = camera.height.div_ceil(TILE);
        let lights = pieces.first().map_or(0, |p| p.lights);
        let mut v = FixedView {
            camera,
            rgb,
            classes,
            px: vec![Pixel::EMPTY; n],
            chunks: Vec::new(),
            stored: 0,
            live: 0,
            lights,
            contrib: vec![vec![Vec3::ZERO; n]; lights],
            flags: vec![BASIS_KNOWN; n],
            tiles: vec![TileSummary::default(); (tiles_x * tiles_y) as usize],
            tiles_x,
            dirty: vec![false; n],
            dirty_count: 0,
            marked: Vec::new(),
        };
        debug_assert_eq!(pieces.iter().map(FrameRecords::len).sum::<usize>(), n);
        v.take(pieces, false);
        v.live = v.stored;
        let sums: Vec<TileSummary> = (0..v.tiles.len()).into_par_iter().map(|t| v.summary(t, scene)).collect();
        v.tiles = sums;
        v
    }

    pub fn bytes(&self) -> usize {
        let n = self.rgb.len();
        n * (12 + std::mem::size_of::<PixelClass>() + std::mem::size_of::<Pixel>())
            + self.contrib.len() * n * 12
            + n
            + self.marked.capacity() * 4
            + self.chunks.iter().map(|c| c.capacity() * std::mem::size_of::<LogNode>()).sum::<usize>()
            + self.tiles.iter().map(|t| 64 + t.shafts.capacity() * std::mem::size_of::<Shaft>()).sum::<usize>()
    }

    /// Pixels waiting to be rendered again, ascending.
    pub fn dirty(&self) -> Vec<u32> {
        // Each pixel is listed once, when it is marked; taking a pixel
        // back in clears its flag, not the list.
        let mut v: Vec<u32> = self.marked.iter().copied().filter(|&p| self.dirty[p as usize]).collect();
        v.par_sort_unstable();
        // Marked, taken in and marked again before the list emptied.
        v.dedup();
        v
    }

    pub fn dirty_count(&self) -> usize {
        self.dirty_count
    }

    pub fn served_of(&self, px: usize) -> u32 {
        self.px[px].served
    }

    /// Whether a pixel was updated in place since it was last rendered.
    pub fn patched(&self, px: usize) -> bool {
        has(self.flags[px], PATCHED)
    }

    fn mark(&mut self, px: usize) {
        if !self.dirty[px] {
            self.dirty[px] = true;
            self.dirty_count += 1;
            self.marked.push(px as u32);
        }
    }

    fn tile_of(&self, px: usize) -> usize {
        let w = self.camera.width as usize;
        (px / w / TILE as usize) * self.tiles_x as usize + (px % w) / TILE as usize
    }

    fn tile_pixels(&self, t: usize) -> impl Iterator<Item = usize> + '_ {
        let (w, h) = (self.camera.width as usize, self.camera.height as usize);
        let (tx, ty) = (t % self.tiles_x as usize, t / self.tiles_x as usize);
        let (x0, y0) = (tx * TILE as usize, ty * TILE as usize);
        (y0..(y0 + TILE as usize).min(h)).flat_map(move |y| (x0..(x0 + TILE as usize).min(w)).map(move |x| y * w + x))
    }

    /// The logged nodes of a pixel (debugging and tests).
    pub fn pixel_nodes(&self, px: usize) -> &[LogNode] {
        let p = &self.px[px];
        if p.len == 0 {
            return &[];
        }
        &self.chunks[p.chunk as usize][p.start as usize..(p.start + p.len) as usize]
    }

    /// A tile's summary, from its pixels' nodes.
    fn summary(&self, t: usize, scene: &Scene) -> TileSummary {
        self.summary_of(self.tile_pixels(t), Some(scene))
    }

    /// The summary of some pixels' nodes; its shafts only with `scene`
    /// (a summary to be merged gets them from the union).
    fn summary_of(&self, pixels: impl Iterator<Item = usize>, scene: Option<&Scene>) -> TileSummary {
        // Room for the few each list ends with: growing them from nothing
        // was most of the time of summarising again after an edit.
        let mut sum = TileSummary {
            handles: Vec::with_capacity(8),
            objects: Vec::with_capacity(16),
            blockers: Vec::with_capacity(8),
            ..TileSummary::default()
        };
        let mut pts = Aabb::EMPTY;
        // Neighbours mostly name the same few: one of the last four is not
        // pushed again, and the sort below sees tens of entries, not hundreds.
        let push = |v: &mut Vec<u32>, x: u32| {
            if !v.iter().rev().take(4).any(|&y| y == x) {
                v.push(x);
            }
        };
        for px in pixels {
            let p = &self.px[px];
            if p.served != NOT_SERVED {
                push(&mut sum.handles, p.served);
            }
            if p.first != BACKGROUND {
                push(&mut sum.objects, p.first);
            }
            for (i, node) in self.pixel_nodes(px).iter().enumerate() {
                if node.object != BACKGROUND {
                    push(&mut sum.objects, node.object);
                }
                match node.kind {
                    NodeKind::Hit => {
                        // The eye segment (the first node's) is culled by
                        // the screen rectangle instead.
                        if i > 0 {
                            pts = pts.grow(node.origin);
                        }
                        pts = pts.grow(node.hit()).grow(node.shadow);
                        sum.lights |= node.lights;
                        sum.blocked |= node.blocked;
                        match node.known_blockers() {
                            Some(b) => b.iter().for_each(|&o| push(&mut sum.blockers, o)),
                            None => sum.unknown_blockers = true,
                        }
                    }
                    NodeKind::Background => {
                        pts = pts.grow(node.origin);
                        sum.escapes = true;
                    }
                    NodeKind::Filter => {}
                }
            }
        }
        for v in [&mut sum.handles, &mut sum.objects, &mut sum.blockers] {
            v.sort_unstable();
            v.dedup();
        }
        if !pts.is_empty() {
            let pts = pad(&pts);
            sum.points = Some(pts);
            if let Some(scene) = scene {
                sum.shafts = light_shafts(pts, sum.lights, scene);
            }
        }
        sum
    }

    /// The pixels whose eye segment may meet `v`: a rectangle of the image
    /// holding v's projection (all of it if v reaches behind the eye).
    fn screen_rect(&self, v: &Aabb) -> (u32, u32, u32, u32) {
        let c = &self.camera;
        let (w, h) = (c.width, c.height);
        let fwd = (c.look_at - c.eye).normalize();
        let right = fwd.cross(c.up).normalize();
        let up = right.cross(fwd);
        let half = (c.fov.to_radians() * 0.5).tan();
        let aspect = w as f32 / h as f32;
        let (mut x0, mut x1, mut y0, mut y1) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
        for p in v.corners() {
            let d = p - c.eye;
            let z = d.dot(fwd);
            if z <= 1e-6 * d.length().max(1e-6) {
                return (0, w, 0, h);
            }
            let sx = d.dot(right) / (z * half * aspect);
            let sy = d.dot(up) / (z * half);
            let (px, py) = ((sx + 1.0) * 0.5 * w as f32, (1.0 - sy) * 0.5 * h as f32);
            (x0, x1, y0, y1) = (x0.min(px), x1.max(px), y0.min(py), y1.max(py));
        }
        let clamp = |x: f32, hi: u32| (x.max(0.0).min(hi as f32)) as u32;
        // One pixel of slack for the pixel centres and rounding.
        (clamp(x0 - 1.0, w), clamp(x1 + 2.0, w), clamp(y0 - 1.0, h), clamp(y1 + 2.0, h))
    }

    /// The pixels past their eye segments an edit reaches, by bands of
    /// tile rows in parallel, each band owning its pixels: traced pixels by
    /// their trees (`tree_verdict`), pixels of invalidated interpolants by
    /// their own rays (`untouched`). Marks what must be redone, and
    /// updates in place what a recast or a kept value settles: a re-shaded
    /// pixel gains what its shadow rays cast again let through, exactly
    /// (an interpolated one stays within the bound of a radiance that
    /// gained as much); a kept interpolated pixel takes its node. Returns
    /// how many were kept and how many re-shaded.
    fn reach(&mut self, r: &Reach) -> (usize, usize) {
        let (w, h) = (self.camera.width as usize, self.camera.height as usize);
        let band = TILE as usize * w;
        let tiles_x = self.tiles_x as usize;
        let base = self.chunks.len() as u32;
        let (chunks, tiles, dirty) = (&self.chunks, &self.tiles, &self.dirty);
        let is_dead = |hd: u32| r.dead.get(hd as usize).copied().unwrap_or(false);
        let mut planes: Vec<_> = self.contrib.iter_mut().map(|p| p.chunks_mut(band)).collect();
        let jobs: Vec<_> = self
            .px
            .chunks_mut(band)
            .zip(self.rgb.chunks_mut(band))
            .zip(self.flags.chunks_mut(band))
            .map(|((px, rgb), flags)| {
                let parts: Vec<&mut [Vec3]> = planes.iter_mut().filter_map(|p| p.next()).collect();
                (px, rgb, flags, parts)
            })
            .collect();
        let outs: Vec<BandOut> = jobs
            .into_par_iter()
            .enumerate()
            .map(|(b, (pxs, rgb, flags, mut parts))| {
                let mut out = BandOut::default();
                let mut near = Near::default();
                let (y0, y1) = (b * TILE as usize, ((b + 1) * TILE as usize).min(h));
                for tx in 0..tiles_x {
                    let tile = &tiles[b * tiles_x + tx];
                    // The union's test passes whenever one of a shape's would.
                    let close: Vec<&Shape> = if !r.shapes.is_empty() && tile.near(&r.all, None) {
                        r.shapes.iter().filter(|v| tile.near(&v.bounds, v.gone.then_some(v.slot))).collect()
                    } else {
                        Vec::new()
                    };
                    let dead_here = !r.dead.is_empty() && tile.handles.iter().any(|&hd| is_dead(hd));
                    if close.is_empty() && !dead_here {
                        continue;
                    }
                    // A pixel of one node with no shadow ray blocked has
                    // nothing a place left can have changed.
                    let every = close.iter().any(|v| !v.gone);
                    let (x0, x1) = (tx * TILE as usize, ((tx + 1) * TILE as usize).min(w));
                    // Room for the whole band at its first tile: growing
                    // the lists (copies, by tile or by push) was a
                    // twentieth of the pass; untouched room costs no page.
                    let room = (y1 - y0) * w;
                    if out.marks.capacity() == 0 {
                        out.marks.reserve(room);
                    }
                    if dead_here && out.nodes.capacity() == 0 {
                        out.nodes.reserve(room);
                        out.adopted.reserve(room);
                    }
                    near.clear();
                    for y in y0..y1 {
                        for x in x0..x1 {
                            let (px, i) = (y * w + x, (y - y0) * w + x);
                            if dirty[px] {
                                continue;
                            }
                            let p = pxs[i];
                            let ray = || r.eye.ray(x as f32 + 0.5, y as f32 + 0.5);
                            let shaded = if p.served != NOT_SERVED {
                                if !dead_here || !is_dead(p.served) {
                                    continue;
                                }
                                let found = r.keep.and_then(|tr| {
                                    let near = near.of_tile(r, tr, || first_hits_box(pxs, w, x0..x1, y0..y1, r.eye));
                                    untouched(&p, &ray(), tr, r.shapes, &r.all, near, r.reshade.is_some())
                                });
                                match found {
                                    None => None,
                                    Some((node, rc)) => {
                                        let start = out.nodes.len() as u32;
                                        let chunk = base + b as u32;
                                        pxs[i] = Pixel {
                                            served: NOT_SERVED,
                                            chunk,
                                            start,
                                            len: 1,
                                            blocked: node.blocked,
                                            ..p
                                        };
                                        set(&mut flags[i], ORPHAN, true);
                                        out.nodes.push(node);
                                        out.adopted.push(px as u32);
                                        out.kept += 1;
                                        Some(rc)
                                    }
                                }
                            } else {
                                if close.is_empty() || !(every || p.len > 1 || p.blocked != 0) {
                                    continue;
                                }
                                let nodes = match p.len {
                                    0 => &[][..],
                                    n => &chunks[p.chunk as usize][p.start as usize..(p.start + n) as usize],
                                };
                                match tree_verdict(nodes, &close, &r.edited, &r.all, r.scene, r.reshade.is_some()) {
                                    Verdict::Keep => continue,
                                    Verdict::Redo => None,
                                    Verdict::Recast(mask) => {
                                        let rc = r.reshade.and_then(|tr| {
                                            let near =
                                                near.of_tile(r, tr, || first_hits_box(pxs, w, x0..x1, y0..y1, r.eye));
                                            recast_first(&nodes[0], &ray(), tr, mask, near)
                                        });
                                        if let Some(rc) = &rc {
                                            out.fixes.push((px as u32, rc.clear, rc.blockers));
                                        }
                                        rc
                                    }
                                }
                            };
                            match shaded {
                                None => out.marks.push(px as u32),
                                Some(rc) if rc.clear != 0 => {
                                    rgb[i] += rc.add;
                                    pxs[i].basis += rc.basis;
                                    for (plane, part) in parts.iter_mut().zip(rc.parts) {
                                        plane[i] += part;
                                    }
                                    set(&mut flags[i], PATCHED, true);
                                    out.reshaded += 1;
                                }
                                Some(_) => {}
                            }
                        }
                    }
                }
                // The nodes stay with the view.
                out.nodes.shrink_to_fit();
                out
            })
            .collect();
        let (mut kept, mut reshaded, mut adopted) = (0, 0, Vec::new());
        for out in outs {
            (kept, reshaded) = (kept + out.kept, reshaded + out.reshaded);
            self.stored += out.nodes.len();
            self.chunks.push(out.nodes);
            adopted.extend(out.adopted);
            for px in out.marks {
                self.mark(px as usize);
            }
            // A re-shaded pixel's first node: the lights now clear are no
            // longer blocked (a later recast would add them twice), and what
            // blocks the others now is noted, in its tile's summary too (a
            // summary only prunes: lights cleared may stay in it).
            for (px, clear, blockers) in out.fixes {
                let p = self.px[px as usize];
                let first = &mut self.chunks[p.chunk as usize][p.start as usize];
                first.blocked &= !clear;
                if blockers != [NO_BLOCKER; 2] {
                    first.add_blockers(blockers);
                    let t = self.tile_of(px as usize);
                    self.tiles[t].add_blockers(blockers);
                }
                self.px[px as usize].blocked = self.pixel_nodes(px as usize).iter().fold(0, |b, n| b | n.blocked);
            }
        }
        self.summarise(&adopted, r.scene);
        (kept, reshaded)
    }

    /// Marks pixels to render again.
    pub fn mark_pixels(&mut self, pixels: &[u32]) {
        for &p in pixels {
            self.mark(p as usize);
        }
    }

    /// Marks the pixels the given interpolants served (evicted by the
    /// memory cap: what they depended on is no longer tracked).
    pub fn mark_served(&mut self, handles: &[u32]) {
        if handles.is_empty() {
            return;
        }
        let set: HashSet<u32> = handles.iter().copied().collect();
        for px in 0..self.px.len() {
            if self.px[px].served != NOT_SERVED && set.contains(&self.px[px].served) {
                self.mark(px);
            }
        }
    }

    /// Marks what an edit reaches, and updates in place what a multiply-add
    /// can (`scene`: the scene after the edit).
    pub fn note(
        &mut self,
        change: &Change,
        inv: &Invalidation,
        scene: &Scene,
        accel: Option<&dyn Accel>,
        index: Option<&BoxIndex>,
    ) -> Marked {
        let start = std::time::Instant::now();
        let mut out = Marked::default();
        let w = self.camera.width;
        let n = self.rgb.len();
        let eye = self.camera.rays();
        if change.lights.iter().any(|l| l.2) || change.rescaled {
            // A moved light can reach anything; a new scale moves every
            // spawn offset.
            for px in 0..n {
                self.mark(px);
            }
            out.redo = self.dirty_count;
            out.seconds = start.elapsed().as_secs_f64();
            return out;
        }
        // Objects that left or came: their old and new places.
        let mut shapes: Vec<Shape> = Vec::new();
        for (s, prim) in change.removed.iter().chain(&change.moved) {
            shapes.push(Shape { slot: *s, bounds: pad(&prim.bounds()), prim, gone: true });
        }
        for &s in change.added.iter().chain(change.moved.iter().map(|x| &x.0)) {
            let prim = &scene.object(s).prim;
            shapes.push(Shape { slot: s, bounds: pad(&prim.bounds()), prim, gone: false });
        }
        shapes.retain(|x| !x.bounds.is_empty());
        // An object turned transparent lets light through where it blocked
        // it: its place, for the trees alone (its own pixels and the nodes
        // on it are the materials' part below).
        let mut cleared: Vec<Shape> = Vec::new();
        for r in &change.restyled {
            if !r.old.is_transparent() && scene.material_of(r.slot).is_transparent() {
                let prim = &scene.object(r.slot).prim;
                cleared.push(Shape { slot: r.slot, bounds: pad(&prim.bounds()), prim, gone: true });
            }
        }
        cleared.retain(|x| !x.bounds.is_empty());
        // Pixels of invalidated interpolants (tiles that hold them first).
        if inv.all {
            for px in 0..n {
                if self.px[px].served != NOT_SERVED {
                    self.mark(px);
                }
            }
        }
        // Re-shading instead of re-tracing (`reshade`): an edit that only
        // took opaque objects away (`transmitting_gone`: a transparent one
        // gone leaves an opaque scene whose rays it dimmed; found by a
        // stress run of the random sessions, 9 seeds in 400 adding such a
        // light back whole), from an opaque scene, changes a pixel
        // whose first hit stays by freeing shadow rays there alone, and
        // each cast again adds its light's part.
        let tracer = accel.map(|a| Tracer::new(scene, a)).filter(|t| !t.transparent());
        let removal = change.added.is_empty()
            && !change.transmitting_gone
            && change.moved.is_empty()
            && change.restyled.is_empty()
            && change.lights.is_empty()
            && scene.lights.len() < 32;
        let reshade = tracer.as_ref().filter(|_| removal);
        // Eye segments: pixels inside the screen rectangle of a shape whose
        // eye segment crosses it, or that saw it first.
        let rects: Vec<(u32, u32, u32, u32)> = shapes.iter().map(|v| self.screen_rect(&v.bounds)).collect();
        if let Some(&first) = rects.first() {
            let (x0, x1, y0, y1) =
                rects.iter().fold(first, |a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)));
            // A pixel that saw a shape's object first (a lookup by slot),
            // or whose eye segment meets a place an object came to.
            let seen = slots_of(&shapes);
            // Rows in parallel, marked in pixel order.
            let (me, shapes, rects, eye, seen) = (&*self, &shapes, &rects, &eye, &seen);
            let hit: Vec<usize> = (y0..y1)
                .into_par_iter()
                .flat_map_iter(|y| {
                    // The places come to whose rectangles span the row. A
                    // place left was there when the ray was cast: the ray
                    // met it only by hitting it first.
                    let row: Vec<usize> = (0..shapes.len())
                        .filter(|&i| !shapes[i].gone && (rects[i].2..rects[i].3).contains(&y))
                        .collect();
                    (x0..x1).filter_map(move |x| {
                        let px = (y * w + x) as usize;
                        if me.dirty[px] {
                            return None;
                        }
                        let p = &me.px[px];
                        if seen.get(p.first as usize).copied().unwrap_or(false) {
                            return Some(px);
                        }
                        // The eye ray as it was cast, up to its hit, made
                        // when a rectangle holds the pixel.
                        let mut seg = None;
                        let hit = row.iter().any(|&i| {
                            let (v, r) = (&shapes[i], &rects[i]);
                            (r.0..r.1).contains(&x)
                                && v.meets(seg.get_or_insert_with(|| Ray {
                                    tmax: p.t,
                                    ..eye.ray(x as f32 + 0.5, y as f32 + 0.5)
                                }))
                        });
                        hit.then_some(px)
                    })
                })
                .collect();
            for px in hit {
                self.mark(px);
            }
        }
        // The trees of traced pixels and the pixels of invalidated
        // interpolants.
        shapes.extend(cleared);
        let all = shapes.iter().fold(Aabb::EMPTY, |a, b| a.union(b.bounds));
        // The slots of every shape: a node on one is redone whichever
        // tile it is in (a lookup, not a scan of tens of shapes per node).
        let edited = slots_of(&shapes);
        let dead = match inv.handles.iter().max() {
            Some(&max) => {
                let mut dead = vec![false; max as usize + 1];
                inv.handles.iter().for_each(|&h| dead[h as usize] = true);
                dead
            }
            None => Vec::new(),
        };
        if !shapes.is_empty() || !dead.is_empty() {
            // A pixel of an invalidated interpolant whose own rays miss the
            // edit keeps its value: it was within the bound of a radiance
            // that did not change. That takes its first hit and shadow rays
            // being all of its tree: no secondary ray, no transmitting
            // material (no filters), an edit of geometry alone.
            let keep = tracer.as_ref().filter(|_| change.restyled.is_empty() && change.lights.is_empty());
            // Rays are cast again after a removal alone.
            let occluders = Occluders::new(all, scene, index.filter(|_| reshade.is_some()));
            let reach = Reach { shapes: &shapes, all, edited, dead, keep, reshade, occluders, eye: &eye, scene };
            (out.kept, out.reshaded) = self.reach(&reach);
            out.updated += out.reshaded;
        }
        // Materials.
        for r in &change.restyled {
            let s = r.slot;
            let new = scene.material_of(s);
            // Only the diffuse colour: a multiply-add on the pixels that
            // see the object first and meet it nowhere else.
            let delta = (r.diffuse_only && r.old.texture == new.texture).then(|| new.diffuse - r.old.diffuse);
            let tiles: Vec<usize> =
                (0..self.tiles.len()).filter(|&t| self.tiles[t].objects.binary_search(&s).is_ok()).collect();
            let pxs: Vec<usize> = tiles.into_iter().flat_map(|t| self.tile_pixels(t)).collect();
            // Written after the pass, through one borrow (`Pixels`).
            let mut adds = Vec::new();
            for px in pxs {
                if self.dirty[px] {
                    continue;
                }
                let deeper = self.pixel_nodes(px).iter().skip(1).any(|nd| nd.object == s);
                if deeper {
                    self.mark(px);
                } else if self.px[px].first == s {
                    match delta.filter(|_| has(self.flags[px], BASIS_KNOWN)) {
                        Some(d) => {
                            adds.push((px, d * self.px[px].basis));
                            // The lights' parts held the old colour: a
                            // later light edit redoes the pixel.
                            set(&mut self.flags[px], KNOWN, false);
                            set(&mut self.flags[px], PATCHED, true);
                            out.updated += 1;
                        }
                        None => self.mark(px),
                    }
                }
            }
            let rgb = &mut *self.rgb;
            for (px, add) in adds {
                rgb[px] += add;
            }
        }
        // Lights: a pixel whose parts are known (traced, or served by an
        // interpolant relighting carried over) scales its part. An
        // interpolant that saw the light and was not carried over was
        // invalidated (its pixels are dirty already); an interpolated pixel
        // patched since its parts were taken (a diffuse edit) is redone.
        for &(l, old, _) in &change.lights {
            let (l, lights) = (l as usize, self.lights);
            let ratio = crate::interp::relight::factor(old, scene.lights[l].emission());
            let scale = lights > 0 && ratio.is_finite();
            // Rows of pixels in parallel; each pixel's arrays are its own.
            const ROWS: usize = 8192;
            let (chunks, classes, dirty, pxs) = (&self.chunks, &self.classes, &self.dirty, &self.px);
            let plane_rows: Vec<&mut [Vec3]> = match self.contrib.get_mut(l) {
                Some(plane) if scale => plane.chunks_mut(ROWS).collect(),
                _ => (0..n.div_ceil(ROWS)).map(|_| &mut [][..]).collect(),
            };
            let found: Vec<(usize, Vec<usize>)> = self
                .rgb
                .par_chunks_mut(ROWS)
                .zip(self.flags.par_chunks_mut(ROWS))
                .zip(plane_rows)
                .enumerate()
                .map(|(c, ((rgb, flags), plane))| {
                    let (mut updated, mut marks) = (0, Vec::new());
                    for i in 0..rgb.len() {
                        let (px, f) = (c * ROWS + i, &mut flags[i]);
                        if dirty[px] {
                            continue;
                        }
                        if scale && has(*f, KNOWN) {
                            let part = plane[i];
                            if part != Vec3::ZERO {
                                rgb[i] += (ratio - Vec3::ONE) * part;
                                plane[i] = part * ratio;
                                set(f, PATCHED, true);
                                set(f, BASIS_KNOWN, false);
                                updated += 1;
                            }
                            continue;
                        }
                        let p = &pxs[px];
                        let reached = if classes[px] == PixelClass::Interpolated && !has(*f, ORPHAN) {
                            has(*f, PATCHED)
                        } else {
                            chunks[p.chunk as usize][p.start as usize..(p.start + p.len) as usize]
                                .iter()
                                .any(|nd| nd.kind == NodeKind::Hit && nd.lights & light_bit(l) != 0)
                        };
                        if reached {
                            marks.push(px);
                        }
                    }
                    (updated, marks)
                })
                .collect();
            for (updated, marks) in found {
                out.updated += updated;
                for px in marks {
                    self.mark(px);
                }
            }
        }
        out.redo = self.dirty_count;
        out.seconds = start.elapsed().as_secs_f64();
        out
    }

    /// Takes in pieces of records (with `values`, their values and
    /// classes too), in parallel: the pixels sorted, and each worker given
    /// a run of them with its own slices of the view. Returns the pixels,
    /// ascending.
    fn take(&mut self, pieces: Vec<FrameRecords>, values: bool) -> Vec<u32> {
        let l = self.lights;
        debug_assert!(pieces.iter().all(|p| p.lights == l || p.is_empty()));
        let total: usize = pieces.iter().map(FrameRecords::len).sum();
        let at: Vec<(u32, u32, u32)> = if total == self.px.len() {
            // Every pixel: placed by index.
            let mut at = vec![(0, 0, 0); total];
            for (k, p) in pieces.iter().enumerate() {
                for (i, &px) in p.pixels.iter().enumerate() {
                    at[px as usize] = (px, k as u32, i as u32);
                }
            }
            at
        } else {
            let mut at: Vec<(u32, u32, u32)> = pieces
                .iter()
                .enumerate()
                .flat_map(|(k, p)| p.pixels.iter().enumerate().map(move |(i, &px)| (px, k as u32, i as u32)))
                .collect();
            // Mostly ascending runs already: cheap to sort.
            at.par_sort_unstable_by_key(|a| a.0);
            at
        };
        let base = self.chunks.len() as u32;
        let size = at.len().div_ceil(4 * rayon::current_num_threads()).max(1);
        let (mut px, mut rgb, mut classes) = (&mut self.px[..], &mut self.rgb[..], &mut self.classes[..]);
        let (mut flags, mut dirty) = (&mut self.flags[..], &mut self.dirty[..]);
        let mut planes: Vec<&mut [Vec3]> = self.contrib.iter_mut().map(|p| &mut p[..]).collect();
        let mut jobs = Vec::new();
        let mut lo = 0;
        for part in at.chunks(size) {
            let hi = part[part.len() - 1].0 as usize + 1;
            let cut = hi - lo;
            let (a, b) = std::mem::take(&mut px).split_at_mut(cut);
            px = b;
            let (c, d) = std::mem::take(&mut rgb).split_at_mut(cut);
            rgb = d;
            let (e, f) = std::mem::take(&mut classes).split_at_mut(cut);
            classes = f;
            let (g, h) = std::mem::take(&mut flags).split_at_mut(cut);
            flags = h;
            let mut parts = Vec::with_capacity(l);
            for plane in planes.iter_mut() {
                let (a, b) = std::mem::take(plane).split_at_mut(cut);
                *plane = b;
                parts.push(a);
            }
            let (i, j) = std::mem::take(&mut dirty).split_at_mut(cut);
            dirty = j;
            jobs.push((part, lo, a, c, e, g, i, parts));
            lo = hi;
        }
        let recs = &pieces;
        let cleared: usize = jobs
            .into_par_iter()
            .map(|(part, lo, px, rgb, classes, flags, dirty, mut planes)| {
                let mut cleared = 0;
                for &(p, k, i) in part {
                    let (rec, i, d) = (&recs[k as usize], i as usize, p as usize - lo);
                    if values {
                        rgb[d] = rec.values[i];
                        classes[d] = rec.classes[i];
                    }
                    if dirty[d] {
                        dirty[d] = false;
                        cleared += 1;
                    }
                    let (start, len) = rec.spans[i];
                    px[d] = Pixel {
                        first: rec.first[i],
                        t: rec.t[i],
                        basis: rec.basis[i],
                        served: rec.served[i],
                        chunk: base + k,
                        start,
                        len,
                        blocked: rec.blocked[i],
                    };
                    flags[d] = BASIS_KNOWN | if rec.known[i] { KNOWN } else { 0 };
                    for (k, plane) in planes.iter_mut().enumerate() {
                        plane[d] = rec.contrib[i * l + k];
                    }
                }
                cleared
            })
            .sum();
        self.dirty_count -= cleared;
        if self.dirty_count == 0 {
            self.marked.clear();
        }
        let mut rest = Vec::with_capacity(pieces.len());
        for mut p in pieces {
            let mut nodes = std::mem::take(&mut p.nodes);
            // Workers reserve ahead; what they did not fill is given back.
            if nodes.capacity() > nodes.len() + nodes.len() / 4 + 64 {
                nodes.shrink_to_fit();
            }
            self.stored += nodes.len();
            self.chunks.push(nodes);
            rest.push(p);
        }
        // The rest of the records freed on a thread of their own (tens of
        // thousands of lists: milliseconds), or here if none starts.
        let _ = std::thread::Builder::new().name("retrace-free".into()).spawn(move || drop(rest));
        at.into_iter().map(|a| a.0).collect()
    }

    /// Takes in the records of the pixels rendered again (with their
    /// values and classes), in pieces.
    pub fn merge(&mut self, pieces: Vec<FrameRecords>, scene: &Scene) {
        let pixels = self.take(pieces, true);
        if self.stored > 2 * self.live.max(COMPACT_MIN) {
            self.compact();
        }
        self.summarise(&pixels, scene);
    }

    /// Summarises again the tiles of pixels whose records changed.
    fn summarise(&mut self, pixels: &[u32], scene: &Scene) {
        let mut count = vec![0u32; self.tiles.len()];
        for &px in pixels {
            count[self.tile_of(px as usize)] += 1;
        }
        // A tile mostly redone is summarised again; one with a few pixels
        // redone adds theirs to what it had: a summary only prunes (every
        // pixel it lets through is tested on its own), so one that holds
        // more than its pixels need stays right. The pixels of the others
        // are grouped by tile with a counting sort.
        let mut start = vec![0u32; count.len() + 1];
        for t in 0..count.len() {
            let partial = count[t] > 0 && (count[t] as usize) * 2 < (TILE * TILE) as usize;
            start[t + 1] = start[t] + if partial { count[t] } else { 0 };
        }
        let mut grouped = vec![0u32; start[count.len()] as usize];
        let mut fill = start.clone();
        for &px in pixels {
            let t = self.tile_of(px as usize);
            if start[t + 1] > start[t] {
                grouped[fill[t] as usize] = px;
                fill[t] += 1;
            }
        }
        // The summaries to update are taken out, updated in parallel (a
        // tile's pixels are read, not its summary), and put back.
        let mut sums: Vec<(usize, TileSummary)> =
            (0..count.len()).filter(|&t| count[t] > 0).map(|t| (t, std::mem::take(&mut self.tiles[t]))).collect();
        let me: &FixedView = self;
        sums.par_iter_mut().for_each(|(t, sum)| {
            let own = &grouped[start[*t] as usize..start[*t + 1] as usize];
            if own.is_empty() {
                *sum = me.summary(*t, scene);
            } else {
                sum.absorb(me.summary_of(own.iter().map(|&p| p as usize), None), scene);
            }
        });
        for (t, s) in sums {
            self.tiles[t] = s;
        }
    }

    /// Drops nodes no pixel points at.
    fn compact(&mut self) {
        let mut nodes = Vec::with_capacity(self.px.iter().map(|p| p.len as usize).sum());
        for p in self.px.iter_mut() {
            let (s, c) = (p.start as usize, p.chunk as usize);
            (p.start, p.chunk) = (nodes.len() as u32, 0);
            if p.len > 0 {
                nodes.extend_from_slice(&self.chunks[c][s..s + p.len as usize]);
            }
        }
        (self.stored, self.live) = (nodes.len(), nodes.len());
        self.chunks = vec![nodes];
    }
}
