//! Line space (paper §2.1): a ray through a box B belongs to the face pair
//! whose principal direction (±x, ±y, ±z) it is most aligned with, and is
//! named by its intercepts (a, b) with the front face and (c, d) with the
//! back face, each normalised to [0, 1] over the face expanded by the box
//! depth h on every side. Every ray through B lands in [0, 1]^4.

use crate::math::{Aabb, Ray};
use glam::Vec3;

/// One of the six face pairs: principal axis and direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FacePair {
    /// 0, 1, 2 for x, y, z.
    pub axis: u8,
    /// Principal direction is +axis (false) or −axis (true).
    pub negative: bool,
}

impl FacePair {
    pub const ALL: [FacePair; 6] = [
        FacePair { axis: 0, negative: false },
        FacePair { axis: 0, negative: true },
        FacePair { axis: 1, negative: false },
        FacePair { axis: 1, negative: true },
        FacePair { axis: 2, negative: false },
        FacePair { axis: 2, negative: true },
    ];

    /// 0..6, the index into `ALL`.
    pub fn index(self) -> usize {
        self.axis as usize * 2 + self.negative as usize
    }

    /// The face pair of a direction: largest |component|; ties go to the
    /// lower axis, so a 45° ray has one well-defined pair.
    pub fn of(d: Vec3) -> Option<FacePair> {
        let a = d.abs();
        let axis = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let c = d[axis];
        (c != 0.0 && c.is_finite()).then_some(FacePair { axis: axis as u8, negative: c < 0.0 })
    }
}

/// The line space of one box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineSpace {
    pub bounds: Aabb,
}

/// (a, b, c, d).
pub type Coords = [f32; 4];

impl LineSpace {
    pub fn new(bounds: Aabb) -> Self {
        LineSpace { bounds }
    }

    /// Front plane coordinate, back plane coordinate and the two other axes.
    #[inline]
    fn frame(&self, fp: FacePair) -> (usize, f32, f32, usize, usize) {
        let k = fp.axis as usize;
        let (lo, hi) = (self.bounds.min[k], self.bounds.max[k]);
        let (front, back) = if fp.negative { (hi, lo) } else { (lo, hi) };
        (k, front, back, (k + 1) % 3, (k + 2) % 3)
    }

    /// Origin and size of the expanded face on axes u and v.
    #[inline]
    fn face(&self, k: usize, u: usize, v: usize) -> (f32, f32, f32, f32) {
        let h = self.bounds.max[k] - self.bounds.min[k];
        let (u0, v0) = (self.bounds.min[u] - h, self.bounds.min[v] - h);
        let (su, sv) =
            (self.bounds.max[u] - self.bounds.min[u] + 2.0 * h, self.bounds.max[v] - self.bounds.min[v] + 2.0 * h);
        (u0, v0, su.max(f32::MIN_POSITIVE), sv.max(f32::MIN_POSITIVE))
    }

    /// Face pair and coordinates of the line of a ray. Lines that miss the
    /// box may land outside [0, 1]^4.
    pub fn coords(&self, ray: &Ray) -> Option<(FacePair, Coords)> {
        let fp = FacePair::of(ray.d)?;
        let (k, front, back, u, v) = self.frame(fp);
        let (u0, v0, su, sv) = self.face(k, u, v);
        // Intercepts with the two planes; |d_k| is the largest component, so
        // the slopes d_u/d_k, d_v/d_k are at most 1 and never blow up.
        let tf = (front - ray.o[k]) / ray.d[k];
        let tb = (back - ray.o[k]) / ray.d[k];
        let (pu_f, pv_f) = (ray.o[u] + tf * ray.d[u], ray.o[v] + tf * ray.d[v]);
        let (pu_b, pv_b) = (ray.o[u] + tb * ray.d[u], ray.o[v] + tb * ray.d[v]);
        Some((fp, [(pu_f - u0) / su, (pv_f - v0) / sv, (pu_b - u0) / su, (pv_b - v0) / sv]))
    }

    /// The two points of a line on the front and back planes.
    pub fn endpoints(&self, fp: FacePair, q: Coords) -> (Vec3, Vec3) {
        let (k, front, back, u, v) = self.frame(fp);
        let (u0, v0, su, sv) = self.face(k, u, v);
        let mut f = Vec3::ZERO;
        let mut b = Vec3::ZERO;
        f[k] = front;
        b[k] = back;
        f[u] = u0 + q[0] * su;
        f[v] = v0 + q[1] * sv;
        b[u] = u0 + q[2] * su;
        b[v] = v0 + q[3] * sv;
        (f, b)
    }

    /// The ray of a line, from its front point toward its back point
    /// (t = 1 at the back plane).
    pub fn ray(&self, fp: FacePair, q: Coords) -> Ray {
        let (f, b) = self.endpoints(fp, q);
        Ray::new(f, b - f)
    }

    /// Whether a point lies inside the box (then the line of an eye ray from
    /// it may meet the object behind the eye: such rays are traced).
    pub fn contains(&self, p: Vec3) -> bool {
        self.bounds.contains(p)
    }

    /// The coordinates of lines from one eye point, as a function of the
    /// direction alone (`EyeLines`).
    pub fn eye_lines(&self, fp: FacePair, eye: Vec3) -> EyeLines {
        let (k, front, back, u, v) = self.frame(fp);
        let (u0, v0, su, sv) = self.face(k, u, v);
        EyeLines {
            k,
            u,
            v,
            a0: (eye[u] - u0) / su,
            b0: (eye[v] - v0) / sv,
            af: (front - eye[k]) / su,
            bf: (front - eye[k]) / sv,
            ab: (back - eye[k]) / su,
            bb: (back - eye[k]) / sv,
        }
    }

    /// The planes of a face pair in world terms.
    pub fn planes(&self, fp: FacePair) -> Planes {
        let (k, front, back, u, v) = self.frame(fp);
        let (u0, v0, su, sv) = self.face(k, u, v);
        Planes { k, front, back, u, v, u0, v0, su, sv }
    }
}

/// Line coordinates of rays from a fixed eye e, for directions of one face
/// pair: with r = 1/d_k, (a, b, c, d) = (a0 + d_u·r·af, b0 + d_v·r·bf,
/// a0 + d_u·r·ab, b0 + d_v·r·bb) — a projective function of the direction,
/// so of the pixel (the direction is affine in it): one division a pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeLines {
    k: usize,
    u: usize,
    v: usize,
    a0: f32,
    b0: f32,
    af: f32,
    bf: f32,
    ab: f32,
    bb: f32,
}

impl EyeLines {
    #[inline]
    pub fn coords(&self, d: Vec3) -> Coords {
        let r = 1.0 / d[self.k];
        let (p, q) = (d[self.u] * r, d[self.v] * r);
        [self.a0 + p * self.af, self.b0 + q * self.bf, self.a0 + p * self.ab, self.b0 + q * self.bb]
    }
}

/// A face pair's planes in world terms: the principal axis k with the front
/// and back plane coordinates (t = 0 and t = 1 between them), the two other
/// axes u and v, and the expanded face's origin and size on each (a and b
/// run over [0, 1] across it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Planes {
    pub k: usize,
    pub front: f32,
    pub back: f32,
    pub u: usize,
    pub v: usize,
    pub u0: f32,
    pub v0: f32,
    pub su: f32,
    pub sv: f32,
}

impl Planes {
    /// t of a point (its principal coordinate, normalised).
    #[inline]
    pub fn t(&self, p: Vec3) -> f32 {
        (p[self.k] - self.front) / (self.back - self.front)
    }

    /// (a, b) of a point (its other coordinates, normalised).
    #[inline]
    pub fn ab(&self, p: Vec3) -> (f32, f32) {
        ((p[self.u] - self.u0) / self.su, (p[self.v] - self.v0) / self.sv)
    }

    /// The world point at (t, a, b).
    pub fn point(&self, t: f32, a: f32, b: f32) -> Vec3 {
        let mut p = Vec3::ZERO;
        p[self.k] = self.front + t * (self.back - self.front);
        p[self.u] = self.u0 + a * self.su;
        p[self.v] = self.v0 + b * self.sv;
        p
    }
}

/// An object's line space cut into tiles. A long, thin object (a floor, a
/// wall) gets a grid of boxes of bounded aspect, each with its own face
/// pairs: in the line space of one box that is far longer than it is deep,
/// a cell's lines spread far apart on the surface at any depth, and cells
/// across a shadow edge fail over wide bands. A ray belongs to the tile
/// holding its hit point; the lines of a cell are lines of the whole object
/// all the same (its samples hit wherever they hit).
#[derive(Clone, Debug, PartialEq)]
pub struct Tiles {
    bounds: Aabb,
    n: [u32; 3],
    spaces: Vec<LineSpace>,
}

impl Tiles {
    /// A tile is at most this many times longer than the object is thin...
    pub const ASPECT: f32 = 16.0;
    /// ...unless that would make more than this many tiles along an axis.
    pub const MAX_PER_AXIS: u32 = 16;

    /// Tiles of an object's bounds; `pad` turns a tile into its line-space box.
    pub fn new(bounds: Aabb, pad: impl Fn(Aabb) -> Aabb) -> Self {
        let e = bounds.extent();
        let side = (e.min_element() * Self::ASPECT).max(e.max_element() / Self::MAX_PER_AXIS as f32);
        // Flat shapes (polygons, disks) stay whole: cut into tiles, the
        // Cornell box's walls lost more to sparse cells than they gained.
        let flat = e.min_element() <= 0.0;
        let n: [u32; 3] = std::array::from_fn(|i| {
            if side > 0.0 && !flat { ((e[i] / side).ceil() as u32).clamp(1, Self::MAX_PER_AXIS) } else { 1 }
        });
        let step = e / Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32);
        let mut spaces = Vec::with_capacity((n[0] * n[1] * n[2]) as usize);
        for z in 0..n[2] {
            for y in 0..n[1] {
                for x in 0..n[0] {
                    let lo = bounds.min + step * Vec3::new(x as f32, y as f32, z as f32);
                    let hi = if x + 1 == n[0] && y + 1 == n[1] && z + 1 == n[2] { bounds.max } else { lo + step };
                    // The last tile on each axis ends exactly at the bounds.
                    let hi = Vec3::new(
                        if x + 1 == n[0] { bounds.max.x } else { hi.x },
                        if y + 1 == n[1] { bounds.max.y } else { hi.y },
                        if z + 1 == n[2] { bounds.max.z } else { hi.z },
                    );
                    spaces.push(LineSpace::new(pad(Aabb::new(lo, hi))));
                }
            }
        }
        Tiles { bounds, n, spaces }
    }

    pub fn len(&self) -> usize {
        self.spaces.len()
    }

    pub fn is_empty(&self) -> bool {
        self.spaces.is_empty()
    }

    /// The tile holding a point of the object (clamped to the grid).
    pub fn tile_of(&self, p: Vec3) -> u32 {
        let e = self.bounds.extent();
        let idx: [u32; 3] = std::array::from_fn(|i| {
            let t = if e[i] > 0.0 { (p[i] - self.bounds.min[i]) / e[i] } else { 0.0 };
            // Truncation is floor for t ≥ 0 (and NaN gives 0, as before):
            // `floor` is a library call on the baseline x86-64 target, and
            // this runs for every located pixel.
            (((t * self.n[i] as f32).max(0.0)) as u32).min(self.n[i] - 1)
        });
        idx[0] + self.n[0] * (idx[1] + self.n[1] * idx[2])
    }

    /// Whether every point of b is given `tile` by `tile_of`, with a margin
    /// for the rounding of its division: b lies inside the tile's slab on
    /// each axis (the first and last tiles' slabs run on to infinity, as
    /// `tile_of` clamps).
    pub fn holds_box(&self, tile: u32, b: &Aabb) -> bool {
        let e = self.bounds.extent();
        let idx = [tile % self.n[0], tile / self.n[0] % self.n[1], tile / (self.n[0] * self.n[1])];
        (0..3).all(|i| {
            let n = self.n[i];
            if n == 1 {
                return true;
            }
            let side = e[i] / n as f32;
            let margin = 1e-4 * side + 1e-6 * (self.bounds.min[i].abs() + self.bounds.max[i].abs());
            let lo = self.bounds.min[i] + side * idx[i] as f32;
            (idx[i] == 0 || b.min[i] >= lo + margin) && (idx[i] + 1 == n || b.max[i] <= lo + side - margin)
        })
    }

    pub fn space(&self, tile: u32) -> &LineSpace {
        &self.spaces[tile as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testing::Rng;

    fn rng(seed: &mut Rng) -> f32 {
        seed.f32()
    }

    #[test]
    fn a_box_held_by_a_tile_has_every_point_in_it() {
        let floor = Aabb::new(Vec3::new(-3.0, -0.5, 2.0), Vec3::new(42.0, 0.0, 32.0));
        let t = Tiles::new(floor, |b| b);
        assert!(t.len() > 1);
        let mut s = Rng::new(23);
        let (mut held, mut not) = (0, 0);
        for _ in 0..20000 {
            // Boxes of every size about random points, some reaching past
            // the object's bounds.
            let c = floor.min - Vec3::splat(2.0)
                + (floor.extent() + Vec3::splat(4.0)) * Vec3::new(rng(&mut s), rng(&mut s), rng(&mut s));
            let half = Vec3::new(rng(&mut s), rng(&mut s), rng(&mut s)) * 6.0 * rng(&mut s).powi(3);
            let b = Aabb::new(c - half, c + half);
            let tile = t.tile_of(c);
            if !t.holds_box(tile, &b) {
                not += 1;
                continue;
            }
            held += 1;
            for k in 0..64 {
                let f = Vec3::new((k & 3) as f32 / 3.0, (k >> 2 & 3) as f32 / 3.0, (k >> 4) as f32 / 3.0);
                let p = b.min + (b.max - b.min) * f;
                assert_eq!(t.tile_of(p), tile, "{p} of {b:?} held by tile {tile}");
            }
        }
        // Both answers come up: the test asks something.
        assert!(held > 1000 && not > 1000, "{held} held, {not} not");
    }

    #[test]
    fn tiles_cover_the_object_and_hold_their_points() {
        let floor = Aabb::new(Vec3::new(0.0, -0.5, 0.0), Vec3::new(45.0, 0.0, 30.0));
        let t = Tiles::new(floor, |b| b);
        // Tiles of side max(16 · 0.5, 45 / 16) = 8.
        assert_eq!(t.len(), 6 * 4);
        let mut s = Rng::new(11);
        for _ in 0..2000 {
            let p = floor.min + floor.extent() * Vec3::new(rng(&mut s), rng(&mut s), rng(&mut s));
            let b = t.space(t.tile_of(p)).bounds;
            assert!(b.padded(0.0, 1e-4).contains(p), "{p} not in {b:?}");
        }
        // A ball is one tile, and so is a flat disk; a long thin bar is cut.
        assert_eq!(Tiles::new(Aabb::new(Vec3::ZERO, Vec3::ONE), |b| b).len(), 1);
        let disk = Tiles::new(Aabb::new(Vec3::ZERO, Vec3::new(4.0, 0.0, 4.0)), |b| b);
        assert_eq!(disk.len(), 1);
        assert!(disk.space(disk.tile_of(Vec3::new(4.0, 0.0, 4.0))).bounds.contains(Vec3::new(4.0, 0.0, 4.0)));
        let bar = Tiles::new(Aabb::new(Vec3::ZERO, Vec3::new(100.0, 0.1, 0.1)), |b| b);
        assert_eq!(bar.len(), 16);
    }

    #[test]
    fn eye_lines_agree_with_the_coordinates_of_rays() {
        let ls = LineSpace::new(Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(3.0, 0.5, 4.0)));
        let mut s = Rng::new(5);
        for _ in 0..5000 {
            let eye = Vec3::new(rng(&mut s) * 20.0 - 10.0, rng(&mut s) * 20.0 - 10.0, rng(&mut s) * 20.0 - 10.0);
            let d = Vec3::new(rng(&mut s) - 0.5, rng(&mut s) - 0.5, rng(&mut s) - 0.5) * (0.5 + 3.0 * rng(&mut s));
            let Some((fp, q)) = ls.coords(&Ray::new(eye, d)) else { continue };
            let p = ls.eye_lines(fp, eye).coords(d);
            for i in 0..4 {
                assert!((p[i] - q[i]).abs() <= 1e-4 * (1.0 + q[i].abs()), "{p:?} vs {q:?}");
            }
        }
    }

    #[test]
    fn rays_on_face_pair_boundaries_get_one_pair_and_exact_lines() {
        // 45° and corner directions (ties between components), and ones a
        // rounding away from them: one face pair each, finite coordinates,
        // and the line of the coordinates is the ray's line.
        let ls = LineSpace::new(Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(3.0, 0.5, 4.0)));
        let mut s = Rng::new(9);
        let mut dirs = Vec::new();
        for (x, y, z) in [(1.0, 1.0, 0.0), (1.0, 0.0, 1.0), (0.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, 0.5)] {
            for signs in 0..8 {
                let sg = |b: u32| if signs >> b & 1 == 1 { -1.0 } else { 1.0 };
                let d = Vec3::new(x * sg(0), y * sg(1), z * sg(2));
                for nudge in [0.0, 1e-7, -1e-7] {
                    dirs.push(d + Vec3::splat(nudge));
                }
            }
        }
        for d in dirs {
            let fp = FacePair::of(d).expect("a pair");
            assert!(d[fp.axis as usize].abs() >= d.abs().max_element() * (1.0 - 1e-6));
            for _ in 0..50 {
                let o = Vec3::new(rng(&mut s) * 20.0 - 10.0, rng(&mut s) * 20.0 - 10.0, rng(&mut s) * 20.0 - 10.0);
                let (fq, q) = ls.coords(&Ray::new(o, d)).expect("a line");
                assert_eq!(fq, fp);
                assert!(q.iter().all(|x| x.is_finite()), "{q:?}");
                let line = ls.ray(fp, q);
                let u = d.normalize();
                // Parallel to the ray, through its origin.
                assert!(line.d.normalize().cross(u).length() < 1e-4, "{d} vs {}", line.d);
                let off = o - line.o;
                assert!((off - u * off.dot(u)).length() < 1e-4 * (1.0 + off.length()), "{d}: {off}");
            }
        }
    }

    #[test]
    fn coordinates_round_trip() {
        let ls = LineSpace::new(Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(3.0, 0.5, 4.0)));
        let mut s = Rng::new(3);
        for _ in 0..10_000 {
            let fp = FacePair::ALL[(rng(&mut s) * 6.0) as usize % 6];
            let q = [rng(&mut s), rng(&mut s), rng(&mut s), rng(&mut s)];
            let r = ls.ray(fp, q);
            // The line's own direction may belong to another pair when the
            // slope exceeds 1; round trips hold within the pair.
            if FacePair::of(r.d) != Some(fp) {
                continue;
            }
            let (fp2, q2) = ls.coords(&r).unwrap();
            assert_eq!(fp, fp2);
            for i in 0..4 {
                assert!((q[i] - q2[i]).abs() < 1e-5, "{q:?} vs {q2:?}");
            }
        }
    }

    #[test]
    fn every_ray_through_the_box_lands_in_the_unit_cube_of_one_pair() {
        let b = Aabb::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 1.0, 0.25));
        let ls = LineSpace::new(b);
        let mut s = Rng::new(11);
        let mut n = 0;
        for _ in 0..20_000 {
            let p = b.min + (b.max - b.min) * Vec3::new(rng(&mut s), rng(&mut s), rng(&mut s));
            let d = Vec3::new(rng(&mut s) - 0.5, rng(&mut s) - 0.5, rng(&mut s) - 0.5);
            if d.length() < 1e-3 {
                continue;
            }
            let r = Ray::new(p - d * 10.0, d);
            let (fp, q) = ls.coords(&r).unwrap();
            assert_eq!(Some(fp), FacePair::of(d));
            assert!(q.iter().all(|x| (-1e-5..=1.0 + 1e-5).contains(x)), "{q:?}");
            n += 1;
        }
        assert!(n > 19_000);
    }

    #[test]
    fn boundaries_and_axis_rays_are_exact_and_finite() {
        let ls = LineSpace::new(Aabb::new(Vec3::ZERO, Vec3::ONE));
        // Exactly 45° between x and z: the lower axis (x) wins, coords finite.
        let (fp, q) = ls.coords(&Ray::new(Vec3::new(-1.0, 0.5, -1.0), Vec3::new(1.0, 0.0, 1.0))).unwrap();
        assert_eq!(fp, FacePair { axis: 0, negative: false });
        assert!(q.iter().all(|x| x.is_finite()));
        // Along an axis: zero slopes, front and back points straight across.
        let (fp, q) = ls.coords(&Ray::new(Vec3::new(0.25, 0.75, 5.0), Vec3::NEG_Z)).unwrap();
        assert_eq!(fp, FacePair { axis: 2, negative: true });
        assert!((q[0] - q[2]).abs() < 1e-7 && (q[1] - q[3]).abs() < 1e-7);
        assert!((q[0] - (0.25 + 1.0) / 3.0).abs() < 1e-6);
        // Nearly parallel to a face: still bounded.
        let (_, q) = ls.coords(&Ray::new(Vec3::new(-3.0, 0.5, 0.5), Vec3::new(1.0, 1e-7, -1e-7))).unwrap();
        assert!(q.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)));
        assert!(FacePair::of(Vec3::ZERO).is_none());
    }
}
