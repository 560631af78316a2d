//! Ray intersection over a scene's objects: Embree (through `ffi`) or a
//! pure-Rust BVH (obvhs), selected at run time behind one trait. Both call
//! the same exact primitive intersectors, so they agree hit for hit.
//! Closest-hit (`intersect`) and any-hit (`occluded`) side by side: shadow
//! rays never pay for the closest hit.

mod bvh;
#[cfg(feature = "embree")]
mod embree;

pub use bvh::BvhAccel;
#[cfg(feature = "embree")]
pub use embree::EmbreeAccel;

use crate::geometry::Primitive;
use crate::math::Ray;
use crate::scene::Scene;
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

/// The closest hit: which object, where along the ray, which part of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub object: u32,
    pub part: u32,
}

pub trait Accel: Send + Sync {
    fn intersect(&self, ray: &Ray) -> Option<Hit>;
    fn occluded(&self, ray: &Ray) -> bool;
    /// `occluded`, and what blocks the ray: `Some(Some(object))`, any one
    /// of them, as cheap as `occluded` (an edit that leaves it in place
    /// leaves the ray blocked); `Some(None)` if the backend could not say.
    fn occluder(&self, ray: &Ray) -> Option<Option<u32>> {
        self.intersect(ray).map(|h| Some(h.object))
    }
    /// Many rays at once; `coherent` hints that neighbours are alike.
    fn intersect_many(&self, rays: &[Ray], hits: &mut [Option<Hit>], _coherent: bool) {
        for (r, h) in rays.iter().zip(hits) {
            *h = self.intersect(r);
        }
    }
    fn occluded_many(&self, rays: &[Ray], out: &mut [bool], _coherent: bool) {
        for (r, o) in rays.iter().zip(out) {
            *o = self.occluded(r);
        }
    }
    fn backend(&self) -> Backend;
}

/// Both backends are named in every build; Embree, the default where it
/// is built in (feature `embree`), is an error to ask for where it is not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Backend {
    Embree,
    Bvh,
}

impl Default for Backend {
    fn default() -> Self {
        if cfg!(feature = "embree") { Backend::Embree } else { Backend::Bvh }
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Embree => "embree",
            Backend::Bvh => "bvh",
        })
    }
}

impl FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "embree" => Ok(Backend::Embree),
            "bvh" => Ok(Backend::Bvh),
            _ => Err(format!("unknown backend `{s}` (embree, bvh)")),
        }
    }
}

/// The primitives an acceleration structure indexes, shared with it: the
/// live objects of a scene, densely, with the slot each hit reports.
pub struct Geometry {
    pub prims: Vec<Primitive>,
    pub slots: Vec<u32>,
}

impl Geometry {
    /// Primitives in slots 0, 1, 2, ... (tests and benchmarks).
    pub fn dense(prims: Vec<Primitive>) -> Arc<Geometry> {
        let slots = (0..prims.len() as u32).collect();
        Arc::new(Geometry { prims, slots })
    }

    pub fn from_scene(scene: &Scene) -> Arc<Geometry> {
        let (slots, prims) = scene.objects().map(|(s, o)| (s, o.prim.clone())).unzip();
        Arc::new(Geometry { prims, slots })
    }
}

#[derive(Debug)]
pub struct AccelError(pub String);

impl fmt::Display for AccelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for AccelError {}

pub fn build(scene: &Scene, backend: Backend) -> Result<Box<dyn Accel>, AccelError> {
    let geometry = Geometry::from_scene(scene);
    Ok(match backend {
        #[cfg(feature = "embree")]
        Backend::Embree => Box::new(EmbreeAccel::new(geometry).map_err(|e| AccelError(e.to_string()))?),
        #[cfg(not(feature = "embree"))]
        Backend::Embree => {
            return Err(AccelError(
                "this retrace is built without Embree (cargo feature `embree`): use --backend bvh".into(),
            ));
        }
        Backend::Bvh => Box::new(BvhAccel::new(geometry)),
    })
}

/// The bounds a backend traverses by: a primitive's, padded, since a slab
/// test (safe inverses for zero direction components, quantised nodes) can
/// cull a ray grazing an exact bound; the exact intersector decides (test
/// `grazing_rays_agree_on_every_primitive`).
pub(crate) fn traversal_bounds(b: crate::math::Aabb) -> crate::math::Aabb {
    b.padded(1e-5, 1e-5 * (1.0 + crate::math::max_abs(b.center())))
}

/// Closest hit by testing every primitive: the reference the tests hold
/// both backends to.
pub fn brute_force(geometry: &Geometry, ray: &Ray) -> Option<Hit> {
    let mut r = *ray;
    let mut best = None;
    for (p, &slot) in geometry.prims.iter().zip(&geometry.slots) {
        if let Some((t, part)) = p.intersect(&r) {
            r.tmax = t;
            best = Some(Hit { t, object: slot, part });
        }
    }
    best
}

#[cfg(test)]
mod tests;

/// Boxes grouped where they are equal bit for bit: (the distinct boxes,
/// and each one's members as a range of `members`). obvhs's PLOC builder
/// merges mutual nearest neighbours and breaks ties toward one side, so n
/// equal boxes merged one pair per pass (100 000 coincident spheres never
/// finished building); a BVH is built over the distinct boxes and a leaf
/// holds its group.
pub(crate) fn equal_box_groups(boxes: &[crate::math::Aabb]) -> (Vec<crate::math::Aabb>, Vec<u32>, Vec<u32>) {
    let key = |b: &crate::math::Aabb| {
        let (a, c) = (b.min.to_array(), b.max.to_array());
        [a[0], a[1], a[2], c[0], c[1], c[2]].map(f32::to_bits)
    };
    let mut index: rustc_hash::FxHashMap<[u32; 6], u32> = Default::default();
    let mut group = Vec::with_capacity(boxes.len());
    let mut distinct = Vec::new();
    for b in boxes {
        let g = *index.entry(key(b)).or_insert_with(|| {
            distinct.push(*b);
            distinct.len() as u32 - 1
        });
        group.push(g);
    }
    // Members by group, in input order within each.
    let mut starts = vec![0u32; distinct.len() + 1];
    for &g in &group {
        starts[g as usize + 1] += 1;
    }
    for i in 0..distinct.len() {
        starts[i + 1] += starts[i];
    }
    let mut next = starts.clone();
    let mut members = vec![0u32; boxes.len()];
    for (i, &g) in group.iter().enumerate() {
        members[next[g as usize] as usize] = i as u32;
        next[g as usize] += 1;
    }
    (distinct, starts, members)
}

/// Objects by bounding box, for queries by region (shaft culling): a BVH
/// over object bounds (obvhs), whatever backend casts the rays. Built from
/// the scene's live objects; rebuilt after an edit of the geometry.
pub struct BoxIndex {
    /// Over the distinct boxes (`equal_box_groups`).
    bvh: Option<obvhs::bvh2::Bvh2>,
    /// Bounds by slot (empty for free slots).
    bounds: Vec<crate::math::Aabb>,
    /// Slot of each indexed object, by group: group g's are
    /// `slots[starts[g]..starts[g + 1]]`.
    slots: Vec<u32>,
    starts: Vec<u32>,
}

struct Bounded(obvhs::aabb::Aabb);
impl obvhs::Boundable for Bounded {
    fn aabb(&self) -> obvhs::aabb::Aabb {
        self.0
    }
}

impl BoxIndex {
    pub fn new(scene: &Scene) -> Self {
        let mut bounds = vec![crate::math::Aabb::EMPTY; scene.slot_count()];
        let mut live = Vec::new();
        for (s, o) in scene.objects() {
            bounds[s as usize] = o.prim.bounds();
            live.push(s);
        }
        let boxes: Vec<crate::math::Aabb> = live.iter().map(|&s| bounds[s as usize]).collect();
        let (distinct, starts, members) = equal_box_groups(&boxes);
        let slots = members.iter().map(|&i| live[i as usize]).collect();
        let prims: Vec<Bounded> =
            distinct.iter().map(|b| Bounded(obvhs::aabb::Aabb::new(b.min.into(), b.max.into()))).collect();
        let bvh = (!prims.is_empty()).then(|| {
            obvhs::bvh2::builder::build_bvh2(
                &prims,
                obvhs::BvhBuildParams::fast_build(),
                &mut std::time::Duration::default(),
            )
        });
        BoxIndex { bvh, bounds, slots, starts }
    }

    pub fn bounds(&self, object: u32) -> crate::math::Aabb {
        self.bounds[object as usize]
    }

    /// Calls `f` with every object whose bounds overlap `b` until it
    /// returns false.
    pub fn query(&self, b: &crate::math::Aabb, mut f: impl FnMut(u32) -> bool) {
        let Some(bvh) = &self.bvh else { return };
        let q = obvhs::aabb::Aabb::new(b.min.into(), b.max.into());
        bvh.aabb_traverse(q, |bvh, node| {
            let n = &bvh.nodes[node as usize];
            for i in n.first_index..n.first_index + n.prim_count {
                let g = bvh.primitive_indices[i as usize] as usize;
                let group = &self.slots[self.starts[g] as usize..self.starts[g + 1] as usize];
                // One box for the whole group.
                if !self.bounds[group[0] as usize].overlaps(b) {
                    continue;
                }
                for &id in group {
                    if !f(id) {
                        return false;
                    }
                }
            }
            true
        });
    }
}
