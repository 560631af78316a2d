//! Shaft culling (Haines & Wallace 1994): the convex hull of two boxes as
//! their union box cut by the planes through matching edges. A box that is
//! outside the union box or outside any plane cannot meet the hull; the test
//! is conservative (it may report an overlap that is not there, never the
//! reverse), which is what an error predicate may rely on.

use crate::math::Aabb;
use glam::Vec3;

#[derive(Clone, Debug, PartialEq)]
pub struct Shaft {
    pub bounds: Aabb,
    /// Planes n·x ≤ w bounding the hull (the first `count`; at most one per
    /// pair of box sides on two axes: 12).
    planes: [(Vec3, f32); 12],
    count: usize,
}

impl Shaft {
    /// The shaft between boxes `a` and `b` (either may be a point).
    pub fn new(a: Aabb, b: Aabb) -> Self {
        let bounds = a.union(b);
        let mut planes = [(Vec3::ZERO, 0.0); 12];
        let mut count = 0;
        // For sides (axis i, side si) and (axis j, sj) where a different box
        // is the extreme one, the hull has a face through the matching edges.
        for i in 0..3 {
            for j in (i + 1)..3 {
                for si in [false, true] {
                    for sj in [false, true] {
                        let side = |bx: &Aabb, axis: usize, max: bool| if max { bx.max[axis] } else { bx.min[axis] };
                        let ext = |x: f32, y: f32, max: bool| if max { x > y } else { x < y };
                        let (ai, bi) = (side(&a, i, si), side(&b, i, si));
                        let (aj, bj) = (side(&a, j, sj), side(&b, j, sj));
                        let a_out_i = ext(ai, bi, si);
                        let b_out_i = ext(bi, ai, si);
                        let a_out_j = ext(aj, bj, sj);
                        let b_out_j = ext(bj, aj, sj);
                        if !((a_out_i && b_out_j) || (b_out_i && a_out_j)) {
                            continue;
                        }
                        // Edge points in the (i, j) plane; the plane contains axis k.
                        let (di, dj) = (bi - ai, bj - aj);
                        let mut n = Vec3::ZERO;
                        n[i] = dj;
                        n[j] = -di;
                        // Outward: toward the sides' directions.
                        let out = Vec3::new(0.0, 0.0, 0.0);
                        let mut o = out;
                        o[i] = if si { 1.0 } else { -1.0 };
                        o[j] = if sj { 1.0 } else { -1.0 };
                        if n.dot(o) < 0.0 {
                            n = -n;
                        }
                        let len = n.length();
                        if len == 0.0 || !len.is_finite() {
                            continue;
                        }
                        n /= len;
                        let mut p = Vec3::ZERO;
                        p[i] = ai;
                        p[j] = aj;
                        planes[count] = (n, n.dot(p));
                        count += 1;
                    }
                }
            }
        }
        Shaft { bounds, planes, count }
    }

    /// Conservatively: may `b` meet the hull?
    pub fn overlaps(&self, b: &Aabb) -> bool {
        if !self.bounds.overlaps(b) {
            return false;
        }
        self.planes[..self.count].iter().all(|(n, w)| {
            // The box corner deepest along −n decides.
            let c = Vec3::new(
                if n.x >= 0.0 { b.min.x } else { b.max.x },
                if n.y >= 0.0 { b.min.y } else { b.max.y },
                if n.z >= 0.0 { b.min.z } else { b.max.z },
            );
            n.dot(c) <= *w + 1e-6 * (1.0 + w.abs())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testing::Rng;

    fn rng(s: &mut Rng) -> f32 {
        s.f32()
    }

    fn rbox(s: &mut Rng, scale: f32) -> Aabb {
        let c = Vec3::new(rng(s), rng(s), rng(s)) * 10.0;
        let e = Vec3::new(rng(s), rng(s), rng(s)) * scale;
        Aabb::new(c - e, c + e)
    }

    fn lerp_in(s: &mut Rng, b: &Aabb) -> Vec3 {
        b.min + (b.max - b.min) * Vec3::new(rng(s), rng(s), rng(s))
    }

    #[test]
    fn never_misses_an_occluder_randomised_against_brute_force() {
        let mut s = Rng::new(12111);
        let (mut culled, mut hits) = (0, 0);
        for _ in 0..3000 {
            let a = rbox(&mut s, 1.0);
            let scale = if rng(&mut s) < 0.3 { 0.0 } else { 1.5 };
            let b = rbox(&mut s, scale);
            let shaft = Shaft::new(a, b);
            let c = rbox(&mut s, 2.5);
            // Points of the hull: a + λ(b − a) for points a ∈ A, b ∈ B.
            let mut inside = false;
            for _ in 0..400 {
                let (p, q) = (lerp_in(&mut s, &a), lerp_in(&mut s, &b));
                let x = p + (q - p) * rng(&mut s);
                if c.contains(x) {
                    inside = true;
                    break;
                }
            }
            if inside {
                hits += 1;
                assert!(shaft.overlaps(&c), "missed a box the hull meets: {a:?} {b:?} {c:?}");
            } else if !shaft.overlaps(&c) {
                culled += 1;
            }
        }
        assert!(hits > 100, "the test must see overlaps ({hits})");
        assert!(culled > 300, "the shaft must cull something beyond the union box test ({culled})");
    }

    #[test]
    fn planes_cut_the_corners_of_the_union_box() {
        // Two unit boxes on a diagonal: the far corners of the union are off.
        let a = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let b = Aabb::new(Vec3::splat(4.0), Vec3::splat(5.0));
        let shaft = Shaft::new(a, b);
        let corner = Aabb::new(Vec3::new(4.0, 0.0, 0.0), Vec3::new(5.0, 1.0, 1.0));
        assert!(shaft.bounds.overlaps(&corner));
        assert!(!shaft.overlaps(&corner));
        let middle = Aabb::new(Vec3::splat(2.4), Vec3::splat(2.6));
        assert!(shaft.overlaps(&middle));
        // A point light as one end.
        let lit = Shaft::new(a, Aabb::new(Vec3::new(0.5, 10.0, 0.5), Vec3::new(0.5, 10.0, 0.5)));
        assert!(lit.overlaps(&Aabb::new(Vec3::new(0.4, 5.0, 0.4), Vec3::new(0.6, 5.1, 0.6))));
        assert!(!lit.overlaps(&Aabb::new(Vec3::new(2.0, 5.0, 0.4), Vec3::new(3.0, 5.1, 0.6))));
    }
}
