use super::*;
use crate::math::{Ray, Xform};
use glam::{Affine3A, Quat, Vec3};

fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
    Ray::new(Vec3::from(o), Vec3::from(d))
}

fn prim(shape: Shape) -> Primitive {
    Primitive::new(shape, None)
}

fn sphere(c: [f32; 3], r: f32) -> Primitive {
    prim(Shape::Sphere(Sphere { center: Vec3::from(c), radius: r }))
}

fn cube(min: [f32; 3], max: [f32; 3]) -> Primitive {
    prim(Shape::Cuboid(Cuboid { min: Vec3::from(min), max: Vec3::from(max) }))
}

fn close(a: f32, b: f32, rel: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-30)
}

#[test]
fn sphere_hits_misses_grazes_and_inside_out() {
    let s = sphere([0.0, 0.0, 5.0], 1.0);
    let (t, _) = s.intersect(&ray([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])).unwrap();
    assert!(close(t, 4.0, 1e-6));
    assert!(s.intersect(&ray([0.0, 1.01, 0.0], [0.0, 0.0, 1.0])).is_none());
    // Grazing: tangent at x = 1 counts as a (double) hit at t = 5.
    let (t, _) = s.intersect(&ray([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])).unwrap();
    assert!(close(t, 5.0, 1e-4));
    // From inside: the far side, with the normal pointing out.
    let r = ray([0.0, 0.0, 5.0], [1.0, 0.0, 0.0]);
    let (t, part) = s.intersect(&r).unwrap();
    assert!(close(t, 1.0, 1e-6));
    let surf = s.surface(&r, t, part);
    assert!((surf.n - Vec3::X).length() < 1e-6);
    // Behind the ray: nothing.
    assert!(s.intersect(&ray([0.0, 0.0, 10.0], [0.0, 0.0, 1.0])).is_none());
}

#[test]
fn sphere_keeps_relative_precision_at_huge_and_tiny_scales() {
    for scale in [1e-4f32, 1e-2, 1.0, 1e2, 1e4] {
        let s = sphere([0.0, 0.0, 1000.0 * scale], 0.5 * scale);
        let (t, _) = s.intersect(&ray([0.2 * scale, 0.0, 0.0], [0.0, 0.0, 1.0])).unwrap();
        let expect = 1000.0 * scale - (0.25f32 - 0.04).sqrt() * scale;
        assert!(close(t, expect, 1e-5), "scale {scale}: {t} vs {expect}");
    }
}

#[test]
fn box_faces_normals_and_parallel_rays() {
    let b = cube([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]);
    let r = ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]);
    let (t, part) = b.intersect(&r).unwrap();
    assert!(close(t, 4.0, 1e-6));
    assert!((b.surface(&r, t, part).n - Vec3::NEG_Z).length() < 1e-6);
    // Parallel to a slab, outside it: miss; inside it: hit.
    assert!(b.intersect(&ray([0.0, 1.5, -5.0], [0.0, 0.0, 1.0])).is_none());
    assert!(b.intersect(&ray([0.0, 0.999, -5.0], [0.0, 0.0, 1.0])).is_some());
    // Inside out: the exit face.
    let r = ray([0.0, 0.0, 0.0], [0.0, -1.0, 0.0]);
    let (t, part) = b.intersect(&r).unwrap();
    assert!(close(t, 1.0, 1e-6));
    assert!((b.surface(&r, t, part).n - Vec3::NEG_Y).length() < 1e-6);
    // Through an edge diagonally.
    let (t, _) = b.intersect(&ray([-3.0, -3.0, 0.0], [1.0, 1.0, 0.0])).unwrap();
    assert!(close(t, 2.0, 1e-6));
}

#[test]
fn cylinder_side_caps_and_open_tube() {
    let f = Frustum::new(Vec3::ZERO, 1.0, Vec3::new(0.0, 2.0, 0.0), 1.0, true).unwrap();
    let c = prim(Shape::Frustum(f));
    // Side hit.
    let r = ray([-5.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
    let (t, part) = c.intersect(&r).unwrap();
    assert!(close(t, 4.0, 1e-6));
    assert!((c.surface(&r, t, part).n - Vec3::NEG_X).length() < 1e-5);
    // Cap hit from above.
    let r = ray([0.3, 5.0, 0.2], [0.0, -1.0, 0.0]);
    let (t, part) = c.intersect(&r).unwrap();
    assert!(close(t, 3.0, 1e-6));
    assert!((c.surface(&r, t, part).n - Vec3::Y).length() < 1e-6);
    // Open tube: the same ray passes through to the inside wall? No: it
    // goes down the axis and leaves through the open bottom.
    let tube = prim(Shape::Frustum(Frustum::new(Vec3::ZERO, 1.0, Vec3::new(0.0, 2.0, 0.0), 1.0, false).unwrap()));
    assert!(tube.intersect(&ray([0.3, 5.0, 0.2], [0.0, -1.0, 0.0])).is_none());
    assert!(!tube.is_convex() && !tube.is_solid());
    // Inside the tube, a sideways ray hits the wall from inside.
    let (t, _) = tube.intersect(&ray([0.0, 1.0, 0.0], [1.0, 0.0, 0.0])).unwrap();
    assert!(close(t, 1.0, 1e-6));
    // Just past the end: miss.
    assert!(c.intersect(&ray([-5.0, 2.001, 0.0], [1.0, 0.0, 0.0])).is_none());
}

#[test]
fn a_small_cylinder_seen_from_afar_is_hit_on_its_surface() {
    // The museum's bust neck from the camera, 40 ft away: hit points lie on
    // the side (they lay up to 0.6 mm inside, 4e-3 of the radius), and a
    // shadow ray leaving a lit hit does not meet the cylinder again.
    let (base, r) = (Vec3::new(6.0, 4.2, 2.2), 0.16);
    let c = prim(Shape::Frustum(Frustum::new(base, r, base + Vec3::new(0.0, 0.25, 0.0), r, true).unwrap()));
    let eye = Vec3::new(43.385864, 6.492605, 13.011252);
    let light = Vec3::new(31.0, 12.8, 20.0);
    let (mut hits, mut worst) = (0, 0.0f32);
    for i in 0..40 {
        for j in 0..40 {
            let aim = base + Vec3::new(-0.2 + 0.01 * i as f32, 0.01 + 0.006 * j as f32, -0.2 + 0.0037 * (i + j) as f32);
            let ray = Ray::new(eye, (aim - eye).normalize());
            let Some((t, part)) = c.intersect(&ray) else { continue };
            let s = c.surface(&ray, t, part);
            if part != 0 {
                continue;
            }
            hits += 1;
            let radial = ((s.p.x - base.x).powi(2) + (s.p.z - base.z).powi(2)).sqrt();
            worst = worst.max((radial - r).abs());
            let above = s.p + s.n * (1e-4 * s.p.abs().max_element());
            let l = light - above;
            if s.n.dot(l) > 0.0 {
                assert_eq!(c.intersect(&Ray::segment(above, l, 1.0)), None, "a lit point at {} shadows itself", s.p);
            }
        }
    }
    assert!(hits > 200, "{hits}");
    assert!(worst < 1e-5, "hits up to {worst} off the surface");
}

#[test]
fn cone_hits_the_right_nappe_and_has_a_slanted_normal() {
    // Radius 1 at y = 0 down to a point at y = 1.
    let f = Frustum::new(Vec3::ZERO, 1.0, Vec3::Y, 0.0, true).unwrap();
    let c = prim(Shape::Frustum(f));
    let r = ray([-5.0, 0.5, 0.0], [1.0, 0.0, 0.0]);
    let (t, part) = c.intersect(&r).unwrap();
    assert!(close(t, 4.5, 1e-5));
    let n = c.surface(&r, t, part).n;
    assert!((n - Vec3::new(-1.0, 1.0, 0.0).normalize()).length() < 1e-5, "{n}");
    // Above the apex the mirrored nappe must not count.
    assert!(c.intersect(&ray([-5.0, 1.5, 0.0], [1.0, 0.0, 0.0])).is_none());
}

#[test]
fn disk_and_polygons_convex_and_concave() {
    let d = prim(Shape::Disk(Disk::new(Vec3::ZERO, Vec3::Y, 1.0).unwrap()));
    assert!(d.intersect(&ray([0.5, 1.0, 0.5], [0.0, -1.0, 0.0])).is_some());
    assert!(d.intersect(&ray([0.8, 1.0, 0.8], [0.0, -1.0, 0.0])).is_none());
    // Both sides hit.
    assert!(d.intersect(&ray([0.5, -1.0, 0.0], [0.0, 1.0, 0.0])).is_some());
    // Parallel to the plane: no hit, no NaN.
    assert!(d.intersect(&ray([-2.0, 0.0, 0.0], [1.0, 0.0, 0.0])).is_none());

    // An L-shaped (concave) polygon in the xy plane.
    let l = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(2.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(1.0, 2.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    ];
    let p = Polygon::new(l).unwrap();
    assert!(!p.convex);
    assert!((p.normal - Vec3::Z).length() < 1e-6, "counter-clockwise seen from +z");
    let p = prim(Shape::Polygon(p));
    assert!(!p.is_convex());
    assert!(p.intersect(&ray([0.5, 1.5, 1.0], [0.0, 0.0, -1.0])).is_some());
    assert!(p.intersect(&ray([1.5, 1.5, 1.0], [0.0, 0.0, -1.0])).is_none(), "the notch");
    assert!(p.intersect(&ray([1.5, 0.5, 1.0], [0.0, 0.0, -1.0])).is_some());
    let sq = Polygon::new(vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]).unwrap();
    assert!(sq.convex);
    assert!(Polygon::new(vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0]).is_none(), "zero area");
}

#[test]
fn triangle_with_vertex_normals_shades_smoothly() {
    let t = Triangle {
        p: [Vec3::ZERO, Vec3::X, Vec3::Y],
        n: Some([Vec3::Z, Vec3::new(1.0, 0.0, 1.0).normalize(), Vec3::new(0.0, 1.0, 1.0).normalize()]),
        uv: None,
    };
    let m = prim(Shape::Mesh(Mesh { triangles: vec![t] }));
    let r = ray([0.25, 0.25, 1.0], [0.0, 0.0, -1.0]);
    let (tt, part) = m.intersect(&r).unwrap();
    let s = m.surface(&r, tt, part);
    assert!((s.n - Vec3::Z).length() < 1e-6);
    assert!(s.shading_n.x > 0.0 && s.shading_n.y > 0.0, "interpolated normal tilts: {}", s.shading_n);
    assert!(!m.is_convex());
}

#[test]
fn transforms_move_rotate_and_scale_exactly() {
    // A unit sphere scaled by 2 (radius 2) and moved to z = 10.
    let x = Xform::new(Affine3A::from_scale_rotation_translation(
        Vec3::splat(2.0),
        Quat::IDENTITY,
        Vec3::new(0.0, 0.0, 10.0),
    ))
    .unwrap();
    let s = Primitive::new(Shape::Sphere(Sphere { center: Vec3::ZERO, radius: 1.0 }), Some(x));
    let r = ray([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    let (t, part) = s.intersect(&r).unwrap();
    assert!(close(t, 8.0, 1e-6));
    assert!((s.surface(&r, t, part).n - Vec3::NEG_Z).length() < 1e-6);
    assert!(s.bounds().contains(Vec3::new(1.9, 1.9, 10.0)));
    // A box rotated 45° about y: its corner points at -z.
    let x = Xform::new(Affine3A::from_rotation_y(std::f32::consts::FRAC_PI_4)).unwrap();
    let b = Primitive::new(Shape::Cuboid(Cuboid { min: -Vec3::ONE, max: Vec3::ONE }), Some(x));
    let (t, _) = b.intersect(&ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0])).unwrap();
    assert!(close(t, 5.0 - 2f32.sqrt(), 1e-5));
    // Non-uniform scale: an ellipsoid's normal is not the radial direction.
    let x = Xform::new(Affine3A::from_scale(Vec3::new(2.0, 1.0, 1.0))).unwrap();
    let e = Primitive::new(Shape::Sphere(Sphere { center: Vec3::ZERO, radius: 1.0 }), Some(x));
    let r = ray([1.0, 5.0, 0.0], [0.0, -1.0, 0.0]);
    let (t, part) = e.intersect(&r).unwrap();
    let n = e.surface(&r, t, part).n;
    // Gradient of x²/4 + y² at (1, √0.75): (1/2, 2√0.75).
    let expect = Vec3::new(0.5, 2.0 * 0.75f32.sqrt(), 0.0).normalize();
    assert!((n - expect).length() < 1e-5, "{n} vs {expect}");
    assert!(Xform::new(Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0))).is_none());
}

/// Inside-ness of a point for the CSG truth tables.
fn inside(p: &Primitive, x: Vec3) -> bool {
    let mut ivs = Vec::new();
    p.intervals(&Ray::new(x - Vec3::X * 100.0, Vec3::X), &mut ivs);
    ivs.iter().any(|iv| iv.t0 <= 100.0 && 100.0 <= iv.t1)
}

#[test]
fn csg_truth_tables() {
    let a = sphere([-0.5, 0.0, 0.0], 1.0);
    let b = sphere([0.5, 0.0, 0.0], 1.0);
    let u = prim(Shape::Csg(Csg::new(CsgOp::Union, vec![a.clone(), b.clone()])));
    let i = prim(Shape::Csg(Csg::new(CsgOp::Intersection, vec![a.clone(), b.clone()])));
    // Points in: A only, B only, both, neither.
    let cases = [
        (Vec3::new(-1.2, 0.0, 0.0), true, false),
        (Vec3::new(1.2, 0.0, 0.0), false, true),
        (Vec3::new(0.0, 0.0, 0.0), true, true),
        (Vec3::new(0.0, 1.5, 0.0), false, false),
    ];
    for (x, in_a, in_b) in cases {
        assert_eq!(inside(&a, x), in_a);
        assert_eq!(inside(&b, x), in_b);
        assert_eq!(inside(&u, x), in_a || in_b, "union at {x}");
        assert_eq!(inside(&i, x), in_a && in_b, "intersection at {x}");
    }
    assert!(i.is_convex() && !u.is_convex());
    // The lens: a ray along x enters B's surface at -0.5 and leaves A's at 0.5.
    let r = ray([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]);
    let (t, part) = i.intersect(&r).unwrap();
    assert!(close(t, 4.5, 1e-6));
    let n = i.surface(&r, t, part).n;
    assert!((n - Vec3::NEG_X).length() < 1e-5, "entered through B's left pole: {n}");
    let (t, _) = u.intersect(&r).unwrap();
    assert!(close(t, 3.5, 1e-6));
    // Disjoint intersection: nothing.
    let far = sphere([5.0, 0.0, 0.0], 1.0);
    let none = prim(Shape::Csg(Csg::new(CsgOp::Intersection, vec![a.clone(), far])));
    assert!(none.intersect(&r).is_none());
}

#[test]
fn nested_csg_reports_the_right_leaf() {
    // (box ∩ sphere) ∪ cylinder: a rounded cube with a peg.
    let rounded = prim(Shape::Csg(Csg::new(
        CsgOp::Intersection,
        vec![cube([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]), sphere([0.0, 0.0, 0.0], 1.3)],
    )));
    let peg =
        prim(Shape::Frustum(Frustum::new(Vec3::new(0.0, 0.5, 0.0), 0.2, Vec3::new(0.0, 2.0, 0.0), 0.2, true).unwrap()));
    let u = prim(Shape::Csg(Csg::new(CsgOp::Union, vec![rounded, peg])));
    assert_eq!(u.leaves(), 3);
    // Down onto the peg's cap.
    let r = ray([0.0, 5.0, 0.0], [0.0, -1.0, 0.0]);
    let (t, part) = u.intersect(&r).unwrap();
    assert!(close(t, 3.0, 1e-6));
    assert!((u.surface(&r, t, part).n - Vec3::Y).length() < 1e-6);
    // Onto a rounded corner: the sphere's normal.
    let dir = Vec3::new(-1.0, -1.0, -1.0).normalize();
    let r = Ray::new(-dir * 5.0, dir);
    let (t, part) = u.intersect(&r).unwrap();
    assert!(close(t, 5.0 - 1.3, 1e-5));
    let n = u.surface(&r, t, part).n;
    assert!((n + dir).length() < 1e-4, "{n}");
    // Onto a flat face: the box's normal.
    let r = ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]);
    let (t, part) = u.intersect(&r).unwrap();
    assert!(close(t, 4.0, 1e-6));
    assert!((u.surface(&r, t, part).n - Vec3::NEG_Z).length() < 1e-6);
}

#[test]
fn bounds_contain_every_hit() {
    let shapes = vec![
        sphere([1.0, 2.0, 3.0], 0.5),
        cube([0.0, 0.0, 0.0], [1.0, 2.0, 3.0]),
        prim(Shape::Frustum(Frustum::new(Vec3::ZERO, 0.5, Vec3::new(1.0, 1.0, 0.0), 0.2, true).unwrap())),
        prim(Shape::Disk(Disk::new(Vec3::ONE, Vec3::new(1.0, 2.0, 3.0), 0.7).unwrap())),
    ];
    let mut r = crate::testing::Rng::new(12111);
    let mut rnd = || r.range(-1.0, 1.0);
    for s in &shapes {
        let b = s.bounds().padded(1e-5, 1e-5);
        for _ in 0..2000 {
            let o = Vec3::new(rnd(), rnd(), rnd()) * 4.0;
            let target = s.bounds().center() + Vec3::new(rnd(), rnd(), rnd());
            let r = Ray::new(o, (target - o).normalize());
            if let Some((t, part)) = s.intersect(&r) {
                let p = r.at(t);
                assert!(b.contains(p), "{} hit {p} outside {:?}", s.kind(), b);
                let n = s.surface(&r, t, part).n;
                assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-4);
            }
        }
    }
}

#[test]
fn uv_ranges_hold_the_uvs_of_every_surface_point_in_the_region() {
    use crate::testing::Rng;
    let mut r = Rng::new(41);
    let b = cube([-1.0, 0.5, 2.0], [3.0, 1.5, 2.5]);
    let poly = prim(Shape::Polygon(
        Polygon::new(vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 0.3, 0.1), Vec3::new(1.5, 2.0, 0.4)]).unwrap(),
    ));
    for _ in 0..400 {
        for (p, part) in [(&b, r.below(6) as u32), (&poly, 0)] {
            // A region around a point of the part, and points of the part in it.
            let bounds = p.bounds();
            let c = bounds.min + (bounds.max - bounds.min) * Vec3::new(r.f32(), r.f32(), r.f32());
            let region = Aabb::new(c - r.vec3(0.6).abs(), c + r.vec3(0.6).abs());
            let (lo, hi) = p.uv_range(part, &region).expect("affine uv");
            for _ in 0..20 {
                let q = region.min + (region.max - region.min) * Vec3::new(r.f32(), r.f32(), r.f32());
                let uv = match &p.shape {
                    // The point projected onto the face's plane.
                    Shape::Cuboid(cb) => {
                        let axis = (part / 2) as usize;
                        let mut on = q;
                        on[axis] = if part % 2 == 0 { cb.min[axis] } else { cb.max[axis] };
                        if !region.contains(on) {
                            continue;
                        }
                        cb.surface(on, part).uv
                    }
                    Shape::Polygon(g) => {
                        let on = q - g.normal * (q - g.vertices[0]).dot(g.normal);
                        if !region.contains(on) {
                            continue;
                        }
                        g.surface(on).uv
                    }
                    _ => unreachable!(),
                };
                let slack = 1e-5 * (1.0 + uv.abs().max_element());
                assert!(uv.cmpge(lo - slack).all() && uv.cmple(hi + slack).all(), "{uv} outside {lo}..{hi}");
            }
        }
    }
    // Angles are not affine in the point: no range.
    assert!(sphere([0.0; 3], 1.0).uv_range(0, &Aabb::new(Vec3::ZERO, Vec3::ONE)).is_none());
}

#[test]
fn a_box_face_plane_gives_the_first_hit_of_rays_entering_there_and_carries_on_beyond() {
    let mut rng = crate::testing::Rng::new(17);
    let x = Xform::new(Affine3A::from_scale_rotation_translation(
        Vec3::new(1.5, 0.5, 2.0),
        Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 0.2),
        Vec3::new(1.0, -2.0, 0.5),
    ))
    .unwrap();
    let boxes = [
        cube([-1.0, -0.5, -2.0], [2.0, 0.25, 1.0]),
        Primitive::new(Shape::Cuboid(Cuboid { min: -Vec3::ONE, max: Vec3::ONE }), Some(x)),
    ];
    let (mut entered, mut beyond) = (0, 0);
    for b in &boxes {
        assert!(b.has_faces());
        for _ in 0..4000 {
            let o = Vec3::new(rng.range(-8.0, 8.0), rng.range(-8.0, 8.0), rng.range(-8.0, 8.0));
            let aim = Vec3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
            let r = Ray::new(o, (aim - o) * rng.range(0.2, 3.0));
            // A ray entering through face f: its hit on f's plane is its
            // first hit, bit for bit.
            if let Some((t, f)) = b.intersect(&r)
                && r.d.dot(b.surface(&r, t, f).n) < 0.0
            {
                assert_eq!(b.hit_on(&r, Some(f)), Some((t, f)));
                entered += 1;
            }
            for f in 0..6 {
                let Some((t, part)) = b.hit_on(&r, Some(f)) else { continue };
                assert_eq!(part, f);
                // On the face's plane (its normal there is the face's own),
                // and met from outside.
                let s = b.surface(&r, t, f);
                assert!(r.d.dot(s.n) < 0.0);
                let on = b.surface(&r, t, f).p;
                let back = b.hit_on(&Ray::new(on - r.d, r.d), Some(f)).expect("the same line").0;
                assert!((back - 1.0).abs() < 1e-3 * (1.0 + t.abs()), "{back}");
                beyond += b.intersect(&r).is_none_or(|h| h.1 != f) as usize;
            }
        }
    }
    assert!(entered > 500 && beyond > 500, "{entered} entered, {beyond} beyond");
    // Not a box: no face planes.
    let s = sphere([0.0, 0.0, 0.0], 1.0);
    assert!(!s.has_faces());
    assert_eq!(s.hit_on(&ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]), Some(4)), None);
    assert_eq!(
        s.hit_on(&ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]), None),
        s.intersect(&ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]))
    );
}
