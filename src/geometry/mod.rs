//! Geometry: the primitives of a scene, placed by affine transforms, and CSG
//! union and intersection of closed convex solids.
//!
//! Every primitive answers four questions: where does a ray first hit it
//! (`intersect`, with a `part` naming the face or CSG leaf), what does the
//! surface look like there (`surface`: normal, texture coordinates), what
//! are its bounds, and is it convex (radiance interpolants need convexity).
//!
//! Two tools over lines and regions live here too, as both the interpolants
//! and the ray segment trees use them: line space (`line_space`: a line
//! through a box as four intercepts on a face pair, paper §2.1) and shafts
//! (`Shaft`: the convex hull of two boxes, Haines & Wallace).

mod csg;
pub mod line_space;
mod shaft;
mod shapes;

pub use csg::{Csg, CsgOp};
pub use shaft::Shaft;
pub use shapes::{Cuboid, Disk, Frustum, Polygon, Sphere, Triangle};

use crate::math::{Aabb, Ray, Xform};
use glam::{Vec2, Vec3};

/// The stretch of a line inside a closed solid, with the parts it enters
/// and leaves through. t is along the ray, over the whole line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub t0: f32,
    pub part0: u32,
    pub t1: f32,
    pub part1: u32,
}

/// The local surface at a hit. `n` is the geometric normal, outward for
/// solids; `shading_n` differs only for meshes with vertex normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    pub p: Vec3,
    pub n: Vec3,
    pub shading_n: Vec3,
    pub uv: Vec2,
}

impl Surface {
    pub fn flat(p: Vec3, n: Vec3, uv: Vec2) -> Self {
        Surface { p, n, shading_n: n, uv }
    }
}

/// A triangle mesh in world coordinates (transforms are baked in at load).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub triangles: Vec<Triangle>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere(Sphere),
    Cuboid(Cuboid),
    Frustum(Frustum),
    Disk(Disk),
    Polygon(Polygon),
    Csg(Csg),
    Mesh(Mesh),
}

/// A shape with its placement. Bounds are cached in the parent frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    pub xform: Option<Xform>,
    bounds: Aabb,
}

impl Primitive {
    pub fn new(shape: Shape, xform: Option<Xform>) -> Self {
        let local = shape.local_bounds();
        let bounds = match &xform {
            Some(x) => x.bounds(&local),
            None => local,
        };
        Primitive { shape, xform, bounds }
    }

    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The primitive placed by `m` after its own placement (meshes have
    /// their vertices moved, as loading bakes transforms in). None when the
    /// result is singular or not finite.
    pub fn transformed(&self, m: glam::Affine3A) -> Option<Primitive> {
        if let Shape::Mesh(mesh) = &self.shape {
            let x = Xform::new(m)?;
            let triangles = mesh
                .triangles
                .iter()
                .map(|t| Triangle { p: t.p.map(|p| x.point(p)), n: t.n.map(|n| n.map(|n| x.normal(n))), uv: t.uv })
                .collect::<Vec<_>>();
            if triangles.iter().any(|t| !t.p.iter().all(|p| p.is_finite())) {
                return None;
            }
            return Some(Primitive::new(Shape::Mesh(Mesh { triangles }), None));
        }
        let to_world = match &self.xform {
            Some(x) => m * x.to_world,
            None => m,
        };
        let x = Xform::new(to_world)?;
        let p = Primitive::new(self.shape.clone(), Some(x));
        (p.bounds.min.is_finite() && p.bounds.max.is_finite()).then_some(p)
    }

    /// Number of separately bounded pieces an acceleration structure sees:
    /// the triangles of a mesh, else one.
    pub fn leaf_count(&self) -> usize {
        match &self.shape {
            Shape::Mesh(m) => m.triangles.len(),
            _ => 1,
        }
    }

    pub fn leaf_bounds(&self, leaf: usize) -> Aabb {
        match &self.shape {
            Shape::Mesh(m) => m.triangles[leaf].bounds(),
            _ => self.bounds,
        }
    }

    /// Closest hit of one leaf in (ray.tmin, ray.tmax): (t, part).
    #[inline]
    pub fn intersect_leaf(&self, ray: &Ray, leaf: usize) -> Option<(f32, u32)> {
        match &self.shape {
            Shape::Mesh(m) => m.triangles[leaf].hit(ray).map(|(t, _, _)| (t, leaf as u32)),
            _ => self.intersect(ray),
        }
    }

    /// Closest hit in (ray.tmin, ray.tmax): (t, part).
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        let local;
        let ray = match &self.xform {
            Some(x) => {
                local = x.ray_to_local(ray);
                &local
            }
            None => ray,
        };
        match &self.shape {
            Shape::Sphere(s) => s.intersect(ray),
            Shape::Cuboid(c) => c.intersect(ray),
            Shape::Frustum(f) => f.intersect(ray),
            Shape::Disk(d) => d.intersect(ray),
            Shape::Polygon(p) => p.intersect(ray),
            Shape::Csg(c) => c.intersect(ray),
            Shape::Mesh(m) => {
                let mut best: Option<(f32, u32)> = None;
                let mut r = *ray;
                for (i, tri) in m.triangles.iter().enumerate() {
                    if let Some((t, _, _)) = tri.hit(&r) {
                        r.tmax = t;
                        best = Some((t, i as u32));
                    }
                }
                best
            }
        }
    }

    /// The intervals of the line inside a closed solid, sorted and disjoint;
    /// empty for surfaces (disks, polygons, open tubes, meshes).
    pub fn intervals(&self, ray: &Ray, out: &mut Vec<Interval>) {
        let local;
        let ray = match &self.xform {
            Some(x) => {
                local = x.ray_to_local(ray);
                &local
            }
            None => ray,
        };
        let one = match &self.shape {
            Shape::Sphere(s) => s.interval(ray),
            Shape::Cuboid(c) => c.interval(ray),
            Shape::Frustum(f) if f.capped => f.interval(ray),
            Shape::Csg(c) => return c.intervals(ray, out),
            _ => None,
        };
        out.extend(one);
    }

    /// The surface where `ray` (in this primitive's parent frame) meets it at
    /// t through `part`.
    pub fn surface(&self, ray: &Ray, t: f32, part: u32) -> Surface {
        match &self.xform {
            Some(x) => {
                let local = x.ray_to_local(ray);
                let s = self.local_surface(&local, t, part);
                let n = x.normal(s.n);
                let shading_n = if s.shading_n == s.n { n } else { x.normal(s.shading_n) };
                Surface { p: ray.at(t), n, shading_n, uv: s.uv }
            }
            None => self.local_surface(ray, t, part),
        }
    }

    fn local_surface(&self, ray: &Ray, t: f32, part: u32) -> Surface {
        let p = ray.at(t);
        match &self.shape {
            Shape::Sphere(s) => s.surface(p),
            Shape::Cuboid(c) => c.surface(p, part),
            Shape::Frustum(f) => f.surface(p, part),
            Shape::Disk(d) => d.surface(p),
            Shape::Polygon(q) => q.surface(p),
            Shape::Csg(c) => c.surface(ray, t, part),
            Shape::Mesh(m) => m.triangles[part as usize].surface(p),
        }
    }

    /// Whether each part is a flat face whose plane `hit_on` can take: a
    /// box. Its linetrees then go by face, so a cell is not cut by the
    /// crease between two faces nor by the outline of one.
    pub fn has_faces(&self) -> bool {
        matches!(self.shape, Shape::Cuboid(_))
    }

    /// A line's hit on the surface a linetree holds: the ray's first hit
    /// (`face` None), or where the line meets the plane of face `face`
    /// coming from the outside, within the face or beyond it, before the
    /// ray's origin or after it (`has_faces`). For a ray that enters the
    /// solid through that face both are the same point; beyond the face
    /// the plane carries the face's shading on, so a cell across a crease
    /// or an outline interpolates one smooth function. None if the ray
    /// misses, or runs along or out of the plane.
    pub fn hit_on(&self, ray: &Ray, face: Option<u32>) -> Option<(f32, u32)> {
        let Some(f) = face else { return self.intersect(ray) };
        let Shape::Cuboid(c) = &self.shape else { return None };
        let t = match &self.xform {
            Some(x) => c.face_hit(&x.ray_to_local(ray), f),
            None => c.face_hit(ray, f),
        };
        t.map(|t| (t, f))
    }

    /// A closed solid: has an inside, can be a CSG operand.
    pub fn is_solid(&self) -> bool {
        match &self.shape {
            Shape::Sphere(_) | Shape::Cuboid(_) | Shape::Csg(_) => true,
            Shape::Frustum(f) => f.capped,
            _ => false,
        }
    }

    /// Every line meets the surface in one interval at most (or, for flat
    /// shapes, one point): what radiance interpolants require.
    /// A box holding the texture coordinates of the part's points within
    /// `region`, where they are affine in the point (box faces, polygons;
    /// untransformed): the region's corners bound them then. None for the
    /// rest (angles on curved parts, disks, meshes, CSG).
    pub fn uv_range(&self, part: u32, region: &Aabb) -> Option<(Vec2, Vec2)> {
        if self.xform.is_some() {
            return None;
        }
        let uv = |p: Vec3| match &self.shape {
            Shape::Cuboid(b) => Some(b.surface(p, part).uv),
            Shape::Polygon(g) => Some(g.surface(p).uv),
            _ => None,
        };
        let mut r = (Vec2::INFINITY, Vec2::NEG_INFINITY);
        for c in region.corners() {
            let u = uv(c)?;
            r = (r.0.min(u), r.1.max(u));
        }
        Some(r)
    }

    pub fn is_mesh(&self) -> bool {
        matches!(self.shape, Shape::Mesh(_))
    }

    pub fn is_convex(&self) -> bool {
        match &self.shape {
            Shape::Sphere(_) | Shape::Cuboid(_) | Shape::Disk(_) => true,
            Shape::Frustum(f) => f.capped,
            Shape::Polygon(p) => p.convex,
            Shape::Csg(c) => c.is_convex(),
            Shape::Mesh(_) => false,
        }
    }

    /// A lower bound on the radius of curvature of the surface part `part`
    /// (None: the part is flat). Bounds how far a curved patch bulges
    /// between the points where it was sampled.
    pub fn min_curvature_radius(&self, part: u32) -> Option<f32> {
        let r = match &self.shape {
            Shape::Sphere(s) => Some(s.radius),
            Shape::Frustum(f) if part == 0 => Some(f.r0.min(f.r1)),
            Shape::Csg(c) => return c.min_curvature_radius(part).map(|r| r * self.min_scale_ratio()),
            _ => None,
        };
        r.map(|r| r * self.min_scale_ratio())
    }

    /// σ_min²/σ_max of the transform (1 without one): how much it can
    /// shrink a radius of curvature. Bounded with Frobenius norms.
    fn min_scale_ratio(&self) -> f32 {
        match &self.xform {
            None => 1.0,
            Some(x) => {
                let m = x.to_world.matrix3;
                let inv = x.to_local.matrix3;
                let fro = |a: glam::Mat3A| {
                    (a.x_axis.length_squared() + a.y_axis.length_squared() + a.z_axis.length_squared()).sqrt()
                };
                let smin = 1.0 / fro(inv);
                let smax = fro(m);
                smin * smin / smax
            }
        }
    }

    /// Number of CSG leaves below (1 for any other shape).
    pub fn leaves(&self) -> u32 {
        match &self.shape {
            Shape::Csg(c) => c.leaves(),
            _ => 1,
        }
    }

    /// Short name of the shape kind, for messages and statistics.
    pub fn kind(&self) -> &'static str {
        match &self.shape {
            Shape::Sphere(_) => "sphere",
            Shape::Cuboid(_) => "box",
            Shape::Frustum(f) if f.r0 == f.r1 => "cylinder",
            Shape::Frustum(_) => "cone",
            Shape::Disk(_) => "disk",
            Shape::Polygon(_) => "polygon",
            Shape::Csg(c) => match c.op {
                CsgOp::Union => "union",
                CsgOp::Intersection => "intersection",
            },
            Shape::Mesh(_) => "mesh",
        }
    }
}

impl Shape {
    fn local_bounds(&self) -> Aabb {
        match self {
            Shape::Sphere(s) => s.bounds(),
            Shape::Cuboid(c) => c.bounds(),
            Shape::Frustum(f) => f.bounds(),
            Shape::Disk(d) => d.bounds(),
            Shape::Polygon(p) => p.bounds(),
            Shape::Csg(c) => c.bounds(),
            Shape::Mesh(m) => m.triangles.iter().fold(Aabb::EMPTY, |b, t| b.union(t.bounds())),
        }
    }
}

#[cfg(test)]
mod tests;
