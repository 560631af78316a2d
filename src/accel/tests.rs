use super::*;
use crate::geometry::{Cuboid, Disk, Frustum, Mesh, Polygon, Primitive, Shape, Sphere, Triangle};
use crate::math::Ray;
use glam::Vec3;
#[cfg(feature = "embree")]
use proptest::prelude::*;

use crate::testing::Rng;

/// A few hundred mixed primitives, overlapping, with a mesh among them.
fn random_scene(seed: u64, n: usize) -> Vec<Primitive> {
    let mut r = Rng::new(seed);
    let mut prims = Vec::new();
    for i in 0..n {
        let c = r.vec3(10.0);
        let s = 0.2 + r.f32();
        let shape = match i % 6 {
            0 => Shape::Sphere(Sphere { center: c, radius: s }),
            1 => Shape::Cuboid(Cuboid { min: c - s, max: c + r.vec3(1.0).abs() + s }),
            2 => Shape::Frustum(Frustum::new(c, s, c + r.vec3(2.0), s * r.f32(), i % 4 == 0).unwrap()),
            3 => Shape::Disk(Disk::new(c, r.vec3(1.0) + Vec3::X * 0.1, s).unwrap()),
            4 => Shape::Polygon(
                Polygon::new(vec![c, c + Vec3::X * s, c + Vec3::new(s, s, 0.3), c + Vec3::Y * s]).unwrap(),
            ),
            _ => Shape::Mesh(Mesh {
                triangles: (0..8)
                    .map(|_| {
                        let a = c + r.vec3(s);
                        Triangle { p: [a, a + r.vec3(s), a + r.vec3(s)], n: None, uv: None }
                    })
                    .collect(),
            }),
        };
        prims.push(Primitive::new(shape, None));
    }
    prims
}

fn check_backend(backend: Backend, seed: u64) {
    let prims = random_scene(seed, 300);
    let geometry = Geometry::dense(prims.clone());
    let accel: Box<dyn Accel> = match backend {
        #[cfg(feature = "embree")]
        Backend::Embree => Box::new(EmbreeAccel::new(geometry.clone()).unwrap()),
        #[cfg(not(feature = "embree"))]
        Backend::Embree => unreachable!("not built"),
        Backend::Bvh => Box::new(BvhAccel::new(geometry.clone())),
    };
    let mut r = Rng::new(seed ^ 0xABCD);
    let mut rays = Vec::new();
    for _ in 0..3000 {
        let o = r.vec3(15.0);
        let d = (r.vec3(10.0) - o).normalize();
        rays.push(Ray::new(o, d));
    }
    let mut hits = 0;
    let mut occluders = std::collections::BTreeSet::new();
    for ray in &rays {
        let want = brute_force(&geometry, ray);
        let got = accel.intersect(ray);
        match (want, got) {
            (None, None) => {}
            (Some(w), Some(g)) => {
                hits += 1;
                assert!((w.t - g.t).abs() <= 1e-4 * w.t.max(1e-3), "{backend}: t {} vs {}", g.t, w.t);
                // Ties at equal t may pick either object; otherwise the same.
                if (w.t - g.t).abs() > 0.0 || w.object == g.object {
                    assert_eq!(w.object, g.object, "{backend}: object at t {}", w.t);
                }
            }
            _ => panic!("{backend}: brute force {want:?}, accel {got:?} for {ray:?}"),
        }
        let mut seg = *ray;
        seg.tmax = want.map_or(20.0, |h| h.t * 1.5);
        assert_eq!(accel.occluded(&seg), want.is_some(), "{backend}: occluded");
        // The occluder named lies on the segment.
        let by = accel.occluder(&seg);
        assert_eq!(by.is_some(), want.is_some(), "{backend}: occluder");
        if let Some(by) = by {
            let o = by.unwrap_or_else(|| panic!("{backend}: an occluder not named for {seg:?}"));
            let hit = geometry.prims[o as usize].intersect(&seg);
            assert!(hit.is_some_and(|h| h.0 <= seg.tmax), "{backend}: occluder {o} is not on {seg:?}");
            occluders.insert(o);
        }
    }
    assert!(hits > 300, "the test must exercise hits ({hits})");
    // Every kind named as an occluder (meshes are Embree's own triangles).
    for kind in 0..6 {
        assert!(occluders.iter().any(|o| o % 6 == kind), "{backend}: no occluder of kind {kind}");
    }
    // Batched queries agree with single ones.
    let mut batch = vec![None; rays.len()];
    accel.intersect_many(&rays, &mut batch, false);
    for (ray, b) in rays.iter().zip(&batch) {
        assert_eq!(*b, accel.intersect(ray));
    }
    let segs: Vec<Ray> = rays.iter().map(|r| Ray::segment(r.o, r.d, 8.0)).collect();
    let mut occ = vec![false; segs.len()];
    accel.occluded_many(&segs, &mut occ, true);
    for (s, o) in segs.iter().zip(&occ) {
        assert_eq!(*o, accel.occluded(s));
    }
}

#[cfg(feature = "embree")]
#[test]
fn embree_matches_brute_force() {
    check_backend(Backend::Embree, 1);
    check_backend(Backend::Embree, 2);
}

#[test]
fn bvh_matches_brute_force() {
    check_backend(Backend::Bvh, 1);
    check_backend(Backend::Bvh, 2);
}

#[cfg(feature = "embree")]
#[test]
fn empty_scene_misses_on_both_backends() {
    let g = Geometry::dense(vec![]);
    let r = Ray::new(Vec3::ZERO, Vec3::Z);
    let e = EmbreeAccel::new(g.clone()).unwrap();
    let b = BvhAccel::new(g);
    assert!(e.intersect(&r).is_none() && b.intersect(&r).is_none());
    assert!(!e.occluded(&r) && !b.occluded(&r));
}

#[cfg(feature = "embree")]
proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn backends_agree_on_any_ray(ox in -20f32..20.0, oy in -20f32..20.0, oz in -20f32..20.0,
                                 dx in -1f32..1.0, dy in -1f32..1.0, dz in -1f32..1.0) {
        let d = Vec3::new(dx, dy, dz);
        prop_assume!(d.length() > 1e-3);
        thread_local! {
            static ACCELS: (Arc<Geometry>, EmbreeAccel, BvhAccel) = {
                let prims = random_scene(7, 200);
                let g = Geometry::dense(prims.clone());
                (g.clone(), EmbreeAccel::new(g.clone()).unwrap(), BvhAccel::new(g))
            };
        }
        let ray = Ray::new(Vec3::new(ox, oy, oz), d.normalize());
        ACCELS.with(|(prims, e, b)| {
            let want = brute_force(prims, &ray).map(|h| (h.t, h.object));
            let ge = e.intersect(&ray).map(|h| (h.t, h.object));
            let gb = b.intersect(&ray).map(|h| (h.t, h.object));
            assert_eq!(want.is_some(), ge.is_some());
            assert_eq!(want.is_some(), gb.is_some());
            if let (Some(w), Some(x), Some(y)) = (want, ge, gb) {
                assert!((w.0 - x.0).abs() <= 1e-4 * w.0 && (w.0 - y.0).abs() <= 1e-4 * w.0);
            }
        });
    }
}

#[test]
fn box_index_queries_match_brute_force() {
    // Random scenes with deleted objects (free slots), random query boxes
    // of every size: the objects reported are exactly those whose bounds
    // overlap, and a query stops when told to.
    for seed in 0..3 * crate::testing::stress() {
        let mut r = Rng::new(seed);
        let mut s = crate::testing::random_scene(&mut r);
        for i in 0..40 {
            let prim = crate::testing::random_prim(&mut r);
            s.add_object(crate::scene::Object { name: format!("x{i}"), prim, material: 0 }).unwrap();
        }
        let slots: Vec<u32> = s.objects().map(|(slot, _)| slot).collect();
        for &slot in slots.iter().step_by(5) {
            s.remove_object(slot);
        }
        let index = BoxIndex::new(&s);
        for _ in 0..200 {
            let c = r.vec3(6.0);
            let e = r.vec3(3.0).abs() * r.f32();
            let q = crate::math::Aabb::new(c - e, c + e);
            let mut got = Vec::new();
            index.query(&q, |o| {
                got.push(o);
                true
            });
            got.sort_unstable();
            let want: Vec<u32> =
                s.objects().filter(|(_, o)| o.prim.bounds().overlaps(&q)).map(|(slot, _)| slot).collect();
            assert_eq!(got, want, "query {q:?}");
            let mut first = 0;
            index.query(&q, |_| {
                first += 1;
                false
            });
            assert_eq!(first, want.len().min(1));
        }
    }
}

#[cfg(feature = "embree")]
#[test]
fn grazing_rays_agree_on_every_primitive() {
    // Rays tangent to each primitive, along its faces and edges, and a
    // rounding to either side: both backends report what brute force does,
    // with finite distances, and the any-hit query agrees.
    let prims = vec![
        Primitive::new(Shape::Sphere(Sphere { center: Vec3::ZERO, radius: 1.0 }), None),
        Primitive::new(Shape::Cuboid(Cuboid { min: Vec3::new(3.0, -1.0, -1.0), max: Vec3::new(5.0, 1.0, 1.0) }), None),
        Primitive::new(
            Shape::Frustum(Frustum::new(Vec3::new(8.0, -1.0, 0.0), 1.0, Vec3::new(8.0, 1.0, 0.0), 0.5, true).unwrap()),
            None,
        ),
        Primitive::new(Shape::Disk(Disk::new(Vec3::new(12.0, 0.0, 0.0), Vec3::Y, 1.0).unwrap()), None),
        Primitive::new(
            Shape::Polygon(
                Polygon::new(vec![Vec3::new(15.0, 0.0, -1.0), Vec3::new(17.0, 0.0, -1.0), Vec3::new(16.0, 0.0, 1.0)])
                    .unwrap(),
            ),
            None,
        ),
    ];
    let geometry = Geometry::dense(prims);
    let e = EmbreeAccel::new(geometry.clone()).unwrap();
    let b = BvhAccel::new(geometry.clone());
    let mut n = 0;
    // Tangent heights per primitive: sphere top, box top face and edge,
    // frustum top cap and side, disk and polygon planes.
    for (x, y, z) in [
        (0.0, 1.0, 0.0),
        (4.0, 1.0, 0.0),
        (4.0, 1.0, 1.0),
        (8.0, 1.0, 0.0),
        (8.0, 0.0, 1.0),
        (12.0, 0.0, 0.0),
        (16.0, 0.0, 0.0),
    ] {
        for k in -4..=4 {
            let h = k as f32 * 1e-7;
            for d in [Vec3::Z, Vec3::new(1.0, 0.0, 1.0).normalize(), Vec3::new(0.0, 1e-6, 1.0).normalize()] {
                let target = Vec3::new(x, y + h, z);
                let ray = Ray::new(target - d * 10.0, d);
                let want = brute_force(&geometry, &ray);
                for (name, a) in [("embree", &e as &dyn Accel), ("bvh", &b as &dyn Accel)] {
                    let got = a.intersect(&ray);
                    assert_eq!(got.is_some(), want.is_some(), "{name}: {ray:?}");
                    if let (Some(g), Some(w)) = (got, want) {
                        assert!(g.t.is_finite() && (g.t - w.t).abs() <= 1e-4 * w.t, "{name}: {} vs {}", g.t, w.t);
                    }
                    let mut seg = ray;
                    seg.tmax = 20.0;
                    assert_eq!(a.occluded(&seg), want.is_some(), "{name}: occluded {ray:?}");
                }
                n += want.is_some() as usize;
            }
        }
    }
    assert!(n > 20, "some grazing rays hit ({n})");
}

#[test]
fn coincident_objects_are_indexed_and_hit_like_brute_force() {
    // 20 000 equal spheres among distinct ones. obvhs's builder paired one
    // couple of equal boxes per pass, so such a scene never finished
    // building (100 000 took minutes); equal boxes now share a leaf. The
    // nearest hit, the any-hit query and box queries agree with brute force.
    let mut r = Rng::new(11);
    let same = Sphere { center: Vec3::new(0.0, 0.0, 0.0), radius: 1.0 };
    let mut prims: Vec<Primitive> = (0..20_000).map(|_| Primitive::new(Shape::Sphere(same.clone()), None)).collect();
    for _ in 0..50 {
        let c = r.vec3(6.0);
        prims.push(Primitive::new(Shape::Sphere(Sphere { center: c, radius: 0.3 }), None));
    }
    let geometry = Geometry::dense(prims);
    let b = BvhAccel::new(geometry.clone());
    for _ in 0..300 {
        let o = r.vec3(8.0);
        let d = (r.vec3(1.0) - o * 0.1).normalize();
        let ray = Ray::new(o, d);
        let want = brute_force(&geometry, &ray);
        let got = b.intersect(&ray);
        assert_eq!(want.map(|h| h.t), got.map(|h| h.t), "{ray:?}");
        if let (Some(w), Some(g)) = (want, got) {
            // Among equal spheres any may be reported, but one of them.
            assert!(w.object == g.object || (w.object < 20_000 && g.object < 20_000));
        }
        assert_eq!(b.occluded(&Ray::segment(o, d, 30.0)), brute_force(&geometry, &Ray::segment(o, d, 30.0)).is_some());
    }
    let mut s = crate::scene::Scene::default_scene();
    for slot in s.objects().map(|(slot, _)| slot).collect::<Vec<_>>() {
        s.remove_object(slot);
    }
    for i in 0..20_000 {
        s.add_object(crate::scene::Object {
            name: format!("s{i}"),
            prim: Primitive::new(Shape::Sphere(same.clone()), None),
            material: 0,
        })
        .unwrap();
    }
    s.add_object(crate::scene::Object {
        name: "far".into(),
        prim: Primitive::new(Shape::Sphere(Sphere { center: Vec3::splat(5.0), radius: 0.5 }), None),
        material: 0,
    })
    .unwrap();
    let index = BoxIndex::new(&s);
    let count = |q: crate::math::Aabb| {
        let mut n = 0;
        index.query(&q, |_| {
            n += 1;
            true
        });
        n
    };
    assert_eq!(count(crate::math::Aabb::new(Vec3::splat(-0.1), Vec3::splat(0.1))), 20_000);
    assert_eq!(count(crate::math::Aabb::new(Vec3::splat(4.0), Vec3::splat(6.0))), 1);
    assert_eq!(count(crate::math::Aabb::new(Vec3::splat(-2.0), Vec3::splat(6.0))), 20_001);
}

/// Of coincident faces (a box standing on a plinth, as in the museum, or
/// copies of one object) the same object is hit whatever rays share a
/// packet with a ray: the one that comes first. Embree's traversal order
/// differs between single rays and packets, and the interpolating
/// renderer, casting its eye rays in other packets than the base tracer,
/// saw another object than it on such pixels.
#[test]
fn coincident_faces_are_hit_alike_by_single_rays_and_any_packet() {
    let mut r = Rng::new(5);
    // Three copies of each of 60 boxes, spheres and squares, in shuffled
    // order; the squares also overlap coplanar neighbours of another size
    // (as the SPD gears' faces do where teeth mesh).
    let mut shapes = Vec::new();
    for _ in 0..60 {
        let c = r.vec3(6.0);
        let u = r.f32();
        let shape = if u < 0.33 {
            Shape::Cuboid(Cuboid { min: c - Vec3::splat(0.4), max: c + Vec3::new(0.4, 0.7, 0.3) })
        } else if u < 0.66 {
            Shape::Sphere(Sphere { center: c, radius: 0.45 })
        } else {
            let square = |c: Vec3, s: f32| {
                let q = [(-s, -s), (s, -s), (s, s), (-s, s)].map(|(x, y)| c + Vec3::new(x, y, 0.0));
                Shape::Polygon(Polygon::new(q.to_vec()).unwrap())
            };
            shapes.push(square(c + Vec3::new(0.3, 0.2, 0.0), 0.6));
            square(c, 0.5)
        };
        shapes.extend([shape.clone(), shape.clone(), shape]);
    }
    for i in (1..shapes.len()).rev() {
        shapes.swap(i, r.below(i + 1));
    }
    let prims: Vec<Primitive> = shapes.into_iter().map(|s| Primitive::new(s, None)).collect();
    let backends: Vec<Box<dyn Accel>> = vec![
        #[cfg(feature = "embree")]
        Box::new(EmbreeAccel::new(Geometry::dense(prims.clone())).unwrap()),
        Box::new(BvhAccel::new(Geometry::dense(prims))),
    ];
    let rays: Vec<Ray> = (0..8192)
        .map(|_| {
            let o = r.vec3(12.0);
            Ray::new(o, (r.vec3(4.0) - o).normalize())
        })
        .collect();
    let mut first: Option<Vec<Option<Hit>>> = None;
    for accel in &backends {
        let single: Vec<Option<Hit>> = rays.iter().map(|ray| accel.intersect(ray)).collect();
        // And the backends agree on which: the earlier object.
        let key = |h: &[Option<Hit>]| h.iter().map(|h| h.map(|h| (h.t, h.object))).collect::<Vec<_>>();
        match &first {
            Some(f) => assert_eq!(key(f), key(&single), "the backends break ties alike"),
            None => first = Some(single.clone()),
        }
        assert!(single.iter().filter(|h| h.is_some()).count() > 1000);
        for size in [16, 9, 5] {
            let mut shuffled: Vec<usize> = (0..rays.len()).collect();
            for i in (1..shuffled.len()).rev() {
                shuffled.swap(i, r.below(i + 1));
            }
            let group: Vec<Ray> = shuffled.iter().map(|&i| rays[i]).collect();
            let mut hits = vec![None; rays.len()];
            for (rs, hs) in group.chunks(size).zip(hits.chunks_mut(size)) {
                accel.intersect_many(rs, hs, false);
            }
            for (k, &i) in shuffled.iter().enumerate() {
                assert_eq!(hits[k].map(|h| (h.t, h.object)), single[i].map(|h| (h.t, h.object)), "{:?}", rays[i]);
            }
        }
    }
}
