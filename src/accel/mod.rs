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
fn traversal_bounds(b: crate::math::Aabb) -> crate::math::Aabb {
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

/// Objects by bounding box, for queries by region (shaft culling): a BVH
/// over object bounds (obvhs), whatever backend casts the rays. Built from
/// the scene's live objects; rebuilt after an edit of the geometry.
pub struct BoxIndex {
    bvh: Option<obvhs::bvh2::Bvh2>,
    /// Bounds by slot (empty for free slots).
    bounds: Vec<crate::math::Aabb>,
    /// Slot of each indexed object.
    slots: Vec<u32>,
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
        let mut slots = Vec::new();
        for (s, o) in scene.objects() {
            bounds[s as usize] = o.prim.bounds();
            slots.push(s);
        }
        let prims: Vec<Bounded> = slots
            .iter()
            .map(|&s| {
                let b = bounds[s as usize];
                Bounded(obvhs::aabb::Aabb::new(b.min.into(), b.max.into()))
            })
            .collect();
        let bvh = (!prims.is_empty()).then(|| {
            obvhs::bvh2::builder::build_bvh2(
                &prims,
                obvhs::BvhBuildParams::fast_build(),
                &mut std::time::Duration::default(),
            )
        });
        BoxIndex { bvh, bounds, slots }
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
                let id = self.slots[bvh.primitive_indices[i as usize] as usize];
                if self.bounds[id as usize].overlaps(b) && !f(id) {
                    return false;
                }
            }
            true
        });
    }
}
