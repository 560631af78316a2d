//! Rays, boxes and affine transforms: the vocabulary every other module uses.

use glam::{Affine3A, Mat3, Vec3, Vec3A};

/// A ray `o + t·d` for t in (tmin, tmax). `d` need not be unit length; every
/// intersection routine returns t in units of `d`, so a transformed ray keeps
/// its t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

impl Ray {
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Ray { o, d, tmin: 0.0, tmax: f32::INFINITY }
    }
    pub fn segment(o: Vec3, d: Vec3, tmax: f32) -> Self {
        Ray { o, d, tmin: 0.0, tmax }
    }
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// Axis-aligned bounding box. `Aabb::EMPTY` has min > max on every axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    pub fn new(min: Vec3, max: Vec3) -> Self {
        Aabb { min, max }
    }
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Aabb::EMPTY, |b, p| b.grow(p))
    }
    pub fn grow(self, p: Vec3) -> Self {
        Aabb { min: self.min.min(p), max: self.max.max(p) }
    }
    pub fn union(self, o: Aabb) -> Self {
        Aabb { min: self.min.min(o.min), max: self.max.max(o.max) }
    }
    pub fn intersection(self, o: Aabb) -> Self {
        Aabb { min: self.min.max(o.min), max: self.max.min(o.max) }
    }
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }
    pub fn overlaps(&self, o: &Aabb) -> bool {
        self.min.cmple(o.max).all() && o.min.cmple(self.max).all()
    }
    pub fn contains(&self, p: Vec3) -> bool {
        self.min.cmple(p).all() && p.cmple(self.max).all()
    }
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        std::array::from_fn(|i| {
            Vec3::new(
                if i & 1 == 0 { a.x } else { b.x },
                if i & 2 == 0 { a.y } else { b.y },
                if i & 4 == 0 { a.z } else { b.z },
            )
        })
    }
    /// Grows the box by `rel` of its largest extent (and at least `abs`).
    pub fn padded(&self, rel: f32, abs: f32) -> Aabb {
        let pad = Vec3::splat((self.extent().max_element() * rel).max(abs));
        Aabb { min: self.min - pad, max: self.max + pad }
    }
    /// Slab test: the parametric interval of the ray inside the box.
    pub fn clip(&self, ray: &Ray) -> Option<(f32, f32)> {
        let inv = ray.d.recip();
        let t0 = (self.min - ray.o) * inv;
        let t1 = (self.max - ray.o) * inv;
        // NaN (0·inf on a slab face) is dropped by min/max ordering below.
        let lo = t0.min(t1);
        let hi = t0.max(t1);
        let tn = lo.max_element().max(ray.tmin);
        let tf = hi.min_element().min(ray.tmax);
        (tn <= tf).then_some((tn, tf))
    }
}

/// An affine placement of a primitive: local → world and back, with the
/// normal matrix cached (normals transform by the inverse transpose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Xform {
    pub to_world: Affine3A,
    pub to_local: Affine3A,
    pub normal: Mat3,
}

impl Xform {
    /// None when the matrix is singular (a zero scale).
    pub fn new(to_world: Affine3A) -> Option<Self> {
        let det = to_world.matrix3.determinant();
        if !det.is_finite() || det.abs() < 1e-30 {
            return None;
        }
        let to_local = to_world.inverse();
        let normal = Mat3::from(to_local.matrix3).transpose();
        Some(Xform { to_world, to_local, normal })
    }
    #[inline]
    pub fn ray_to_local(&self, ray: &Ray) -> Ray {
        Ray {
            o: self.to_local.transform_point3a(Vec3A::from(ray.o)).into(),
            d: self.to_local.transform_vector3a(Vec3A::from(ray.d)).into(),
            tmin: ray.tmin,
            tmax: ray.tmax,
        }
    }
    #[inline]
    pub fn point(&self, p: Vec3) -> Vec3 {
        self.to_world.transform_point3(p)
    }
    #[inline]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        (self.normal * n).normalize_or_zero()
    }
    pub fn bounds(&self, local: &Aabb) -> Aabb {
        Aabb::from_points(local.corners().map(|c| self.point(c)))
    }
}

/// Largest absolute coordinate, the scale of a point's rounding error.
#[inline]
pub fn max_abs(p: Vec3) -> f32 {
    p.abs().max_element()
}

/// An orthonormal basis (u, v) completing unit vector `w` (Duff et al. 2017).
pub fn basis(w: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(w.z);
    let a = -1.0 / (sign + w.z);
    let b = w.x * w.y * a;
    (Vec3::new(1.0 + sign * w.x * w.x * a, sign * b, -sign * w.x), Vec3::new(b, sign + w.y * w.y * a, -w.y))
}
