//! The pure-Rust backend: obvhs's compressed wide BVH (CWBVH, Ylitie et al.
//! 2017) built by PLOC over the primitives' bounds, traversed with our exact
//! intersectors in the closure. obvhs was chosen over writing our own: it
//! is maintained, fast (SIMD traversal of 8-wide nodes) and generic over
//! primitives, and over the `bvh` crate: about 2.5× faster on our rays.

use super::{Accel, Backend, Geometry, Hit};
use crate::math::Ray;
use glam::Vec3A;
use obvhs::aabb::Aabb as OAabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::ray::{Ray as ORay, RayHit};
use obvhs::{Boundable, BvhBuildParams};
use std::sync::Arc;
use std::time::Duration;

/// One bounded piece: an object, or one triangle of a mesh object.
#[derive(Clone, Copy)]
struct Leaf {
    /// Index into `Geometry::prims`.
    object: u32,
    leaf: u32,
    bounds: OAabb,
}

impl Boundable for Leaf {
    fn aabb(&self) -> OAabb {
        self.bounds
    }
}

pub struct BvhAccel {
    geometry: Arc<Geometry>,
    leaves: Vec<Leaf>,
    bvh: Option<CwBvh>,
}

impl BvhAccel {
    pub fn new(geometry: Arc<Geometry>) -> Self {
        let mut leaves = Vec::new();
        for (i, p) in geometry.prims.iter().enumerate() {
            for l in 0..p.leaf_count() {
                let b = super::traversal_bounds(p.leaf_bounds(l));
                leaves.push(Leaf { object: i as u32, leaf: l as u32, bounds: OAabb::new(b.min.into(), b.max.into()) });
            }
        }
        let bvh = (!leaves.is_empty())
            .then(|| build_cwbvh(&leaves, BvhBuildParams::medium_build(), &mut Duration::default()));
        // Store leaves in BVH order so traversal indexes them directly.
        if let Some(b) = &bvh {
            leaves = b.primitive_indices.iter().map(|&i| leaves[i as usize]).collect();
        }
        BvhAccel { geometry, leaves, bvh }
    }

    #[inline]
    fn to_oray(ray: &Ray) -> ORay {
        ORay::new(Vec3A::from(ray.o), Vec3A::from(ray.d), ray.tmin, ray.tmax)
    }

    #[inline]
    fn leaf_hit(&self, id: usize, r: &ORay) -> Option<(f32, u32)> {
        let leaf = &self.leaves[id];
        let ray = Ray { o: r.origin.into(), d: r.direction.into(), tmin: r.tmin, tmax: r.tmax };
        self.geometry.prims[leaf.object as usize].intersect_leaf(&ray, leaf.leaf as usize)
    }
}

impl Accel for BvhAccel {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let mut hit = RayHit::none();
        let mut part = 0;
        let found = bvh.ray_traverse(Self::to_oray(ray), &mut hit, |r, id| match self.leaf_hit(id, r) {
            Some((t, p)) if t < r.tmax => {
                part = p;
                t
            }
            _ => f32::INFINITY,
        });
        found.then(|| Hit {
            t: hit.t,
            object: self.geometry.slots[self.leaves[hit.primitive_id as usize].object as usize],
            part,
        })
    }

    fn occluded(&self, ray: &Ray) -> bool {
        let Some(bvh) = self.bvh.as_ref() else { return false };
        !bvh.ray_traverse_miss(Self::to_oray(ray), |r, id| self.leaf_hit(id, r).map_or(f32::INFINITY, |h| h.0))
    }

    fn backend(&self) -> Backend {
        Backend::Bvh
    }
}
