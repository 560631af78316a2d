//! The pure-Rust backend: obvhs's compressed wide BVH (CWBVH, Ylitie et al.
//! 2017) built by PLOC over the primitives' bounds, traversed with our exact
//! intersectors in the closure. obvhs was chosen over writing our own: it
//! is maintained, fast (SIMD traversal of 8-wide nodes) and generic over
//! primitives, and over the `bvh` crate: about 2.5× faster on our rays.

use super::{Accel, Backend, Geometry, Hit};
use crate::math::Ray;
use glam::{Vec3, Vec3A};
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
}

/// The BVH's primitive: pieces with one box (`super::equal_box_groups`).
struct Group(OAabb);

impl Boundable for Group {
    fn aabb(&self) -> OAabb {
        self.0
    }
}

pub struct BvhAccel {
    geometry: Arc<Geometry>,
    /// Pieces by group, the groups in BVH order: group g's are
    /// `leaves[starts[g]..starts[g + 1]]`.
    leaves: Vec<Leaf>,
    starts: Vec<u32>,
    bvh: Option<CwBvh>,
    /// The BVH holds the scene times `scale`, a power of two (so that the
    /// change of units is exact both ways): obvhs culls nodes nearer than
    /// an absolute 1e-4 along the ray, which a scene 1e-3 across cannot
    /// afford, so small scenes are blown up to about 2^20 across.
    scale: f32,
    inv: f32,
}

/// Extent, in BVH units, below which a scene is scaled up.
const BVH_EXTENT: f32 = (1 << 20) as f32;

impl BvhAccel {
    pub fn new(geometry: Arc<Geometry>) -> Self {
        let mut pieces = Vec::new();
        let mut all = crate::math::Aabb::EMPTY;
        for (i, p) in geometry.prims.iter().enumerate() {
            for l in 0..p.leaf_count() {
                let b = super::traversal_bounds(p.leaf_bounds(l));
                all = all.union(b);
                pieces.push((i as u32, l as u32, b));
            }
        }
        let extent = if all.is_empty() { 1.0 } else { (all.max - all.min).max_element() };
        let k = if extent > 0.0 && extent < BVH_EXTENT { (BVH_EXTENT / extent).log2().floor() as i32 } else { 0 };
        let scale = 2f32.powi(k.clamp(0, 100));
        let boxes: Vec<crate::math::Aabb> = pieces.iter().map(|p| p.2).collect();
        let (distinct, starts, members) = super::equal_box_groups(&boxes);
        let groups: Vec<Group> =
            distinct.iter().map(|b| Group(OAabb::new((b.min * scale).into(), (b.max * scale).into()))).collect();
        let bvh = (!groups.is_empty())
            .then(|| build_cwbvh(&groups, BvhBuildParams::medium_build(), &mut Duration::default()));
        // Groups in BVH order, so that traversal indexes them directly.
        let order: Vec<u32> = match &bvh {
            Some(b) => b.primitive_indices.clone(),
            None => Vec::new(),
        };
        let (mut leaves, mut new_starts) = (Vec::with_capacity(pieces.len()), vec![0u32]);
        for &g in &order {
            for &m in &members[starts[g as usize] as usize..starts[g as usize + 1] as usize] {
                let (object, leaf, _) = pieces[m as usize];
                leaves.push(Leaf { object, leaf });
            }
            new_starts.push(leaves.len() as u32);
        }
        BvhAccel { geometry, leaves, starts: new_starts, bvh, scale, inv: 1.0 / scale }
    }

    #[inline]
    fn to_oray(&self, ray: &Ray) -> ORay {
        let s = self.scale;
        ORay::new(Vec3A::from(ray.o * s), Vec3A::from(ray.d), ray.tmin * s, ray.tmax * s)
    }

    /// The nearest hit of a group's pieces, in BVH units, with the piece
    /// (index into `leaves`) and part; tested on the ray in scene units
    /// (the same ray bit for bit: the scale is a power of two). Hits at
    /// the ray's end are found too, for the tie rule (`first`). With
    /// `any`, the first hit found.
    #[inline]
    fn group_hit(&self, id: usize, r: &ORay, any: bool) -> Option<(f32, usize, u32)> {
        let i = self.inv;
        let tmax = if any { r.tmax * i } else { (r.tmax * i).next_up() };
        let mut ray = Ray { o: Vec3::from(r.origin) * i, d: r.direction.into(), tmin: r.tmin * i, tmax };
        let mut best: Option<(f32, usize, u32)> = None;
        for k in self.starts[id] as usize..self.starts[id + 1] as usize {
            let leaf = &self.leaves[k];
            if let Some((t, part)) = self.geometry.prims[leaf.object as usize].intersect_leaf(&ray, leaf.leaf as usize)
                && t < ray.tmax
            {
                if any {
                    return Some((t * self.scale, k, part));
                }
                if best.is_none_or(|(bt, bk, _)| self.first(t * self.scale, k, bt, bk)) {
                    best = Some((t * self.scale, k, part));
                    ray.tmax = t.next_up();
                }
            }
        }
        best
    }

    /// Whether a hit (t, piece k) wins over the one found (bt, bk): nearer,
    /// or as near and of an earlier object, as the Embree backend decides
    /// (`ffi/embree_shim.cpp`), so that both see the same one of
    /// coincident faces whatever their traversal order.
    #[inline]
    fn first(&self, t: f32, k: usize, bt: f32, bk: usize) -> bool {
        t < bt || (t == bt && self.leaves[k].object < self.leaves[bk].object)
    }
}

impl Accel for BvhAccel {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let mut hit = RayHit::none();
        let (mut part, mut piece, mut best) = (0, 0, f32::INFINITY);
        let found = bvh.ray_traverse(self.to_oray(ray), &mut hit, |r, id| match self.group_hit(id, r, false) {
            Some((t, k, p)) if self.first(t, k, best, piece) => {
                (piece, part, best) = (k, p, t);
                t
            }
            _ => f32::INFINITY,
        });
        found.then(|| Hit {
            t: hit.t * self.inv,
            object: self.geometry.slots[self.leaves[piece].object as usize],
            part,
        })
    }

    fn occluded(&self, ray: &Ray) -> bool {
        let Some(bvh) = self.bvh.as_ref() else { return false };
        !bvh.ray_traverse_miss(self.to_oray(ray), |r, id| self.group_hit(id, r, true).map_or(f32::INFINITY, |h| h.0))
    }

    fn occluder(&self, ray: &Ray) -> Option<Option<u32>> {
        let bvh = self.bvh.as_ref()?;
        let mut piece = None;
        let blocked = !bvh.ray_traverse_miss(self.to_oray(ray), |r, id| match self.group_hit(id, r, true) {
            Some((t, k, _)) => {
                piece = Some(k);
                t
            }
            None => f32::INFINITY,
        });
        blocked.then(|| piece.map(|k| self.geometry.slots[self.leaves[k].object as usize]))
    }

    fn backend(&self) -> Backend {
        Backend::Bvh
    }
}
