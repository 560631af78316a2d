//! The analytic primitives in their local frames: exact intersection,
//! surface (normal, texture coordinates) and bounds. Closed solids also give
//! the interval of the line inside them, which CSG combines.

use super::{Interval, Surface};
use crate::math::{Aabb, Ray, basis};
use glam::{Vec2, Vec3};
use std::f32::consts::{PI, TAU};

/// Orders the two roots of a·t² + b·t + c = 0 without cancellation.
#[inline]
fn quadratic(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let t = -c / b;
        return Some((t, t));
    }
    // f64 here: the discriminant is where f32 loses grazing hits.
    let (a, b, c) = (a as f64, b as f64, c as f64);
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    let (t0, t1) = (t0 as f32, t1 as f32);
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

#[inline]
fn first_in(ray: &Ray, iv: &Interval) -> Option<(f32, u32)> {
    if iv.t0 > ray.tmin && iv.t0 < ray.tmax {
        Some((iv.t0, iv.part0))
    } else if iv.t1 > ray.tmin && iv.t1 < ray.tmax {
        Some((iv.t1, iv.part1))
    } else {
        None
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

impl Sphere {
    pub fn interval(&self, ray: &Ray) -> Option<Interval> {
        // Ray Tracing Gems ch. 7: the discriminant from the perpendicular
        // offset keeps precision for far, small spheres.
        let f = ray.o - self.center;
        let a = ray.d.dot(ray.d);
        let b = -f.dot(ray.d);
        let l = f + (b / a) * ray.d;
        let disc = a * (self.radius * self.radius - l.dot(l));
        if disc < 0.0 {
            return None;
        }
        let c = f.dot(f) - self.radius * self.radius;
        let q = b + disc.sqrt().copysign(b);
        let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        Some(Interval { t0, part0: 0, t1, part1: 0 })
    }
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        first_in(ray, &self.interval(ray)?)
    }
    pub fn surface(&self, p: Vec3) -> Surface {
        let n = ((p - self.center) / self.radius).normalize_or_zero();
        let u = 0.5 + n.z.atan2(n.x) / TAU;
        let v = n.y.clamp(-1.0, 1.0).acos() / PI;
        Surface::flat(p, n, Vec2::new(u, v))
    }
    pub fn bounds(&self) -> Aabb {
        Aabb::new(self.center - self.radius, self.center + self.radius)
    }
}

/// An axis-aligned box in its local frame (rotate it with a transform).
#[derive(Clone, Debug, PartialEq)]
pub struct Cuboid {
    pub min: Vec3,
    pub max: Vec3,
}

impl Cuboid {
    pub fn interval(&self, ray: &Ray) -> Option<Interval> {
        let (mut t0, mut t1) = (f32::NEG_INFINITY, f32::INFINITY);
        let (mut p0, mut p1) = (0u32, 0u32);
        for axis in 0..3 {
            let (o, d) = (ray.o[axis], ray.d[axis]);
            if d == 0.0 {
                // Parallel to the slab: inside it or never.
                if o < self.min[axis] || o > self.max[axis] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d;
            let (mut near, mut far) = ((self.min[axis] - o) * inv, (self.max[axis] - o) * inv);
            let (mut fn_, mut ff) = (axis as u32 * 2, axis as u32 * 2 + 1);
            if near > far {
                std::mem::swap(&mut near, &mut far);
                std::mem::swap(&mut fn_, &mut ff);
            }
            if near > t0 {
                t0 = near;
                p0 = fn_;
            }
            if far < t1 {
                t1 = far;
                p1 = ff;
            }
            if t0 > t1 {
                return None;
            }
        }
        Some(Interval { t0, part0: p0, t1, part1: p1 })
    }
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        first_in(ray, &self.interval(ray)?)
    }
    /// Where the line of a ray running into face `part`'s side meets that
    /// face's plane, inside the face or not, before the ray's origin or
    /// after it (`Primitive::hit_on`): the slab formula of `interval`, so a
    /// ray that enters the box there gets its first hit, bit for bit.
    pub fn face_hit(&self, ray: &Ray, part: u32) -> Option<f32> {
        let axis = (part / 2) as usize % 3;
        let (o, d) = (ray.o[axis], ray.d[axis]);
        // Entering the min face runs up the axis, the max face down it.
        let entering = if part.is_multiple_of(2) { d > 0.0 } else { d < 0.0 };
        if !entering {
            return None;
        }
        let plane = if part.is_multiple_of(2) { self.min[axis] } else { self.max[axis] };
        let t = (plane - o) * (1.0 / d);
        t.is_finite().then_some(t)
    }
    /// `part` is the face: 2·axis + (0 for min, 1 for max).
    pub fn surface(&self, p: Vec3, part: u32) -> Surface {
        let axis = (part / 2) as usize % 3;
        let mut n = Vec3::ZERO;
        n[axis] = if part.is_multiple_of(2) { -1.0 } else { 1.0 };
        let e = (self.max - self.min).max(Vec3::splat(f32::MIN_POSITIVE));
        let q = (p - self.min) / e;
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        Surface::flat(p, n, Vec2::new(q[a], q[b]))
    }
    pub fn bounds(&self) -> Aabb {
        Aabb::new(self.min, self.max)
    }
}

/// A cone frustum (cylinder when the radii agree, cone when one is zero)
/// from `base` (radius r0) to `top` (radius r1), with or without caps.
#[derive(Clone, Debug, PartialEq)]
pub struct Frustum {
    pub base: Vec3,
    pub r0: f32,
    pub r1: f32,
    pub capped: bool,
    // Local frame: w along the axis, h its length.
    u: Vec3,
    v: Vec3,
    w: Vec3,
    h: f32,
}

/// Parts of a frustum.
const SIDE: u32 = 0;
const BASE_CAP: u32 = 1;
const TOP_CAP: u32 = 2;

impl Frustum {
    /// None when base == top.
    pub fn new(base: Vec3, r0: f32, top: Vec3, r1: f32, capped: bool) -> Option<Self> {
        let axis = top - base;
        let h = axis.length();
        if h.is_nan() || h <= 0.0 || !h.is_finite() {
            return None;
        }
        let w = axis / h;
        let (u, v) = basis(w);
        Some(Frustum { base, r0, r1, capped, u, v, w, h })
    }
    pub fn top(&self) -> Vec3 {
        self.base + self.w * self.h
    }
    /// The unit axis, from base to top.
    pub fn axis(&self) -> Vec3 {
        self.w
    }
    #[inline]
    fn local(&self, ray: &Ray) -> (Vec3, Vec3) {
        let f = ray.o - self.base;
        (
            Vec3::new(f.dot(self.u), f.dot(self.v), f.dot(self.w)),
            Vec3::new(ray.d.dot(self.u), ray.d.dot(self.v), ray.d.dot(self.w)),
        )
    }
    /// All surface crossings of the infinite line, at most four.
    fn crossings(&self, ray: &Ray, out: &mut [(f32, u32); 4]) -> usize {
        // Solved from the point of the line nearest the frustum's middle:
        // from the ray's own origin, far away, the quadratic's coefficients
        // lose the digits that place a small frustum's surface (seen from
        // 40 ft, a hit on a 0.16 ft neck landed 0.6 mm inside it and
        // shadowed itself). Ray Tracing Gems ch. 7 does this for spheres.
        let mid = self.base + self.w * (0.5 * self.h);
        let ts = -(ray.o - mid).dot(ray.d) / ray.d.dot(ray.d);
        let ts = if ts.is_finite() { ts } else { 0.0 };
        let near = Ray { o: ray.o + ray.d * ts, ..*ray };
        let n = self.crossings_from(&near, out);
        for x in &mut out[..n] {
            x.0 += ts;
        }
        n
    }

    fn crossings_from(&self, ray: &Ray, out: &mut [(f32, u32); 4]) -> usize {
        let (o, d) = self.local(ray);
        let k = (self.r1 - self.r0) / self.h;
        let mut n = 0;
        let ro = self.r0 + k * o.z;
        let a = d.x * d.x + d.y * d.y - k * k * d.z * d.z;
        let b = 2.0 * (o.x * d.x + o.y * d.y - k * d.z * ro);
        let c = o.x * o.x + o.y * o.y - ro * ro;
        if let Some((t0, t1)) = quadratic(a, b, c) {
            for t in [t0, t1] {
                let z = o.z + t * d.z;
                // The double cone's other nappe has r(z) < 0.
                if (0.0..=self.h).contains(&z) && self.r0 + k * z >= 0.0 && n < 4 {
                    out[n] = (t, SIDE);
                    n += 1;
                }
            }
            if t0 == t1 && n == 2 {
                n = 1;
            }
        }
        if self.capped && d.z != 0.0 {
            for (z, r, part) in [(0.0, self.r0, BASE_CAP), (self.h, self.r1, TOP_CAP)] {
                let t = (z - o.z) / d.z;
                let (x, y) = (o.x + t * d.x, o.y + t * d.y);
                if r > 0.0 && x * x + y * y <= r * r && n < 4 {
                    out[n] = (t, part);
                    n += 1;
                }
            }
        }
        n
    }
    pub fn interval(&self, ray: &Ray) -> Option<Interval> {
        let mut xs = [(0.0, 0); 4];
        let n = self.crossings(ray, &mut xs);
        if n == 0 {
            return None;
        }
        let (mut lo, mut hi) = (xs[0], xs[0]);
        for &x in &xs[1..n] {
            if x.0 < lo.0 {
                lo = x;
            }
            if x.0 > hi.0 {
                hi = x;
            }
        }
        Some(Interval { t0: lo.0, part0: lo.1, t1: hi.0, part1: hi.1 })
    }
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        let mut xs = [(0.0, 0); 4];
        let n = self.crossings(ray, &mut xs);
        xs[..n].iter().filter(|x| x.0 > ray.tmin && x.0 < ray.tmax).min_by(|a, b| a.0.total_cmp(&b.0)).copied()
    }
    pub fn surface(&self, p: Vec3, part: u32) -> Surface {
        let f = p - self.base;
        let (x, y, z) = (f.dot(self.u), f.dot(self.v), f.dot(self.w));
        let angle = 0.5 + y.atan2(x) / TAU;
        match part {
            BASE_CAP => Surface::flat(p, -self.w, Vec2::new(angle, (x * x + y * y).sqrt() / self.r0)),
            TOP_CAP => Surface::flat(p, self.w, Vec2::new(angle, (x * x + y * y).sqrt() / self.r1)),
            _ => {
                // Outward normal of r = r0 + k z: radial minus k along the axis.
                let k = (self.r1 - self.r0) / self.h;
                let radial = (self.u * x + self.v * y).normalize_or_zero();
                let n = (radial - self.w * k).normalize_or_zero();
                Surface::flat(p, n, Vec2::new(angle, z / self.h))
            }
        }
    }
    pub fn bounds(&self) -> Aabb {
        // Each end disk bounds to centre ± r·sqrt(1 − w_i²) per axis.
        let e = (Vec3::ONE - self.w * self.w).max(Vec3::ZERO).sqrt();
        let top = self.top();
        Aabb::new(self.base - e * self.r0, self.base + e * self.r0)
            .union(Aabb::new(top - e * self.r1, top + e * self.r1))
    }
}

/// A flat disk; its two sides both hit, the normal faces `normal`.
#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    pub center: Vec3,
    pub normal: Vec3,
    pub radius: f32,
    u: Vec3,
    v: Vec3,
}

impl Disk {
    pub fn new(center: Vec3, normal: Vec3, radius: f32) -> Option<Self> {
        let n = normal.try_normalize()?;
        let (u, v) = basis(n);
        Some(Disk { center, normal: n, radius, u, v })
    }
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        let dn = ray.d.dot(self.normal);
        if dn == 0.0 {
            return None;
        }
        let t = (self.center - ray.o).dot(self.normal) / dn;
        if !(t > ray.tmin && t < ray.tmax) {
            return None;
        }
        let q = ray.at(t) - self.center;
        (q.length_squared() <= self.radius * self.radius).then_some((t, 0))
    }
    pub fn surface(&self, p: Vec3) -> Surface {
        let q = p - self.center;
        let (x, y) = (q.dot(self.u), q.dot(self.v));
        Surface::flat(p, self.normal, Vec2::new(0.5 + y.atan2(x) / TAU, (x * x + y * y).sqrt() / self.radius))
    }
    pub fn bounds(&self) -> Aabb {
        let e = (Vec3::ONE - self.normal * self.normal).max(Vec3::ZERO).sqrt() * self.radius;
        Aabb::new(self.center - e, self.center + e)
    }
}

/// A planar polygon, convex or not (even–odd rule), counter-clockwise seen
/// from the side its normal faces. Both sides hit.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    pub vertices: Vec<Vec3>,
    pub normal: Vec3,
    pub convex: bool,
    // 2D projection for the inside test: the two axes other than `drop`.
    drop: usize,
    // Texture frame on the plane.
    origin: Vec3,
    tu: Vec3,
    tv: Vec3,
}

impl Polygon {
    /// None for fewer than three vertices or a degenerate (zero-area) polygon.
    pub fn new(vertices: Vec<Vec3>) -> Option<Self> {
        if vertices.len() < 3 {
            return None;
        }
        // Newell's normal: robust for concave and slightly non-planar input.
        let mut n = Vec3::ZERO;
        for (i, a) in vertices.iter().enumerate() {
            let b = vertices[(i + 1) % vertices.len()];
            n += Vec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
        }
        let normal = n.try_normalize()?;
        let drop = normal.abs().max_position();
        let convex = is_convex(&vertices, normal);
        let (tu, tv) = basis(normal);
        let origin = vertices[0];
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for v in &vertices {
            let q = Vec2::new((*v - origin).dot(tu), (*v - origin).dot(tv));
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let size = (hi - lo).max(Vec2::splat(f32::MIN_POSITIVE));
        let origin = origin + tu * lo.x + tv * lo.y;
        Some(Polygon { vertices, normal, convex, drop, origin, tu: tu / size.x, tv: tv / size.y })
    }
    fn inside(&self, p: Vec3) -> bool {
        let (a, b) = ((self.drop + 1) % 3, (self.drop + 2) % 3);
        let (px, py) = (p[a], p[b]);
        let mut inside = false;
        let n = self.vertices.len();
        for i in 0..n {
            let (v0, v1) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let (x0, y0, x1, y1) = (v0[a], v0[b], v1[a], v1[b]);
            if (y0 > py) != (y1 > py) && px < x0 + (py - y0) * (x1 - x0) / (y1 - y0) {
                inside = !inside;
            }
        }
        inside
    }
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        let dn = ray.d.dot(self.normal);
        if dn == 0.0 {
            return None;
        }
        let t = (self.vertices[0] - ray.o).dot(self.normal) / dn;
        if !(t > ray.tmin && t < ray.tmax) {
            return None;
        }
        self.inside(ray.at(t)).then_some((t, 0))
    }
    pub fn surface(&self, p: Vec3) -> Surface {
        let q = p - self.origin;
        Surface::flat(p, self.normal, Vec2::new(q.dot(self.tu), q.dot(self.tv)))
    }
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.vertices.iter().copied())
    }
}

fn is_convex(vs: &[Vec3], normal: Vec3) -> bool {
    let n = vs.len();
    (0..n).all(|i| {
        let (a, b, c) = (vs[i], vs[(i + 1) % n], vs[(i + 2) % n]);
        (b - a).cross(c - b).dot(normal) >= -1e-6 * (b - a).length() * (c - b).length()
    })
}

/// A triangle of a mesh, with optional vertex normals (smooth shading) and
/// texture coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Triangle {
    pub p: [Vec3; 3],
    pub n: Option<[Vec3; 3]>,
    pub uv: Option<[Vec2; 3]>,
}

impl Triangle {
    /// Möller–Trumbore; returns t and the barycentrics (b1, b2).
    #[inline]
    pub fn hit(&self, ray: &Ray) -> Option<(f32, f32, f32)> {
        let e1 = self.p[1] - self.p[0];
        let e2 = self.p[2] - self.p[0];
        let pv = ray.d.cross(e2);
        let det = e1.dot(pv);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let tv = ray.o - self.p[0];
        let b1 = tv.dot(pv) * inv;
        if !(0.0..=1.0).contains(&b1) {
            return None;
        }
        let qv = tv.cross(e1);
        let b2 = ray.d.dot(qv) * inv;
        if b2 < 0.0 || b1 + b2 > 1.0 {
            return None;
        }
        let t = e2.dot(qv) * inv;
        (t > ray.tmin && t < ray.tmax).then_some((t, b1, b2))
    }
    pub fn surface(&self, p: Vec3) -> Surface {
        let ng = (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0]).normalize_or_zero();
        let (b1, b2) = self.barycentric(p);
        let b0 = 1.0 - b1 - b2;
        let uv = self.uv.map_or(Vec2::new(b1, b2), |t| t[0] * b0 + t[1] * b1 + t[2] * b2);
        let shading = self.n.map_or(ng, |n| {
            let s = (n[0] * b0 + n[1] * b1 + n[2] * b2).normalize_or_zero();
            if s == Vec3::ZERO { ng } else { s }
        });
        // The geometric normal faces the same side as the vertex normals.
        let ng = if ng.dot(shading) < 0.0 { -ng } else { ng };
        Surface { p, n: ng, shading_n: shading, uv }
    }
    fn barycentric(&self, p: Vec3) -> (f32, f32) {
        let (e1, e2, q) = (self.p[1] - self.p[0], self.p[2] - self.p[0], p - self.p[0]);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (q1, q2) = (q.dot(e1), q.dot(e2));
        let den = d11 * d22 - d12 * d12;
        if den == 0.0 {
            return (0.0, 0.0);
        }
        ((d22 * q1 - d12 * q2) / den, (d11 * q2 - d12 * q1) / den)
    }
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.p)
    }
}
