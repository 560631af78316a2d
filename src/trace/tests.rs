use super::*;
use crate::accel::{self, Backend};
use crate::geometry::Shape;
use crate::render::{RenderOptions, render};
use crate::scene::Scene;
use glam::Vec3;
use std::path::Path;

fn scene(body: &str) -> Scene {
    let text =
        format!("[camera]\neye = [0, 5, -10]\nlook_at = [0, 0, 0]\n[settings]\nambient = 0\nmax_depth = 8\n{body}");
    Scene::from_toml(&text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

const LIGHT: &str = "[[lights]]\nposition = [0, 20, 0]\n";

#[test]
fn a_mirror_sees_the_scene_mirrored() {
    let s = scene(
        "[[lights]]\nposition = [0, 0.5, -8]\n[materials.mirror]\ndiffuse = 0\nreflect = 1\n[materials.red]\ndiffuse = [0.8, 0.1, 0.1]\n\
         [[objects]]\nname = \"mirror\"\ntype = \"box\"\nmin = [-50, -1, -50]\nmax = [50, 0, 50]\nmaterial = \"mirror\"\n\
         [[objects]]\nname = \"ball\"\ntype = \"sphere\"\ncenter = [0, 2, 0]\nradius = 1\nmaterial = \"red\"\n",
    );
    let a = accel::build(&s, Backend::Bvh).unwrap();
    let tr = Tracer::new(&s, a.as_ref());
    let it = Interner::new();
    let mut c = RayCounts::default();
    // Aim at the mirror image of the ball's centre, (0, -2, 0).
    let o = Vec3::new(0.0, 5.0, -10.0);
    let d = (Vec3::new(0.0, -2.0, 0.0) - o).normalize();
    let (via_mirror, tree) = tr.radiance_tree(&Ray::new(o, d), &it, &mut c);
    let ball = s.object_id("ball").unwrap().slot;
    assert_eq!(it.get(tree.pi).object, s.object_id("mirror").unwrap().slot);
    let child = tree.reflected.as_ref().expect("a reflection");
    assert_eq!(it.get(child.pi).object, ball, "the reflected ray sees the ball");
    // The reflected ray is the incoming one with y flipped, from the mirror.
    let p = tree.point;
    let direct = tr.radiance(&Ray::new(p + Vec3::Y * 1e-3, Vec3::new(d.x, -d.y, d.z)), &mut c);
    assert!((via_mirror - direct).abs().max_element() < 1e-3, "{via_mirror} vs {direct}");
    assert!(via_mirror.x > 0.1, "lit red ball in the mirror: {via_mirror}");
}

#[test]
fn refraction_through_a_slab_shifts_as_snell_says() {
    let s = scene(
        "[materials.glass]\ndiffuse = 0\ntransmit = 1\nior = 1.5\n\
         [[objects]]\nname = \"slab\"\ntype = \"box\"\nmin = [-50, -2, -50]\nmax = [50, 0, 50]\nmaterial = \"glass\"\n",
    );
    let a = accel::build(&s, Backend::default()).unwrap();
    let tr = Tracer::new(&s, a.as_ref());
    let it = Interner::new();
    let mut c = RayCounts::default();
    let theta = 40f32.to_radians();
    let d = Vec3::new(theta.sin(), -theta.cos(), 0.0);
    let (_, tree) = tr.radiance_tree(&Ray::new(Vec3::new(0.0, 1.0, 0.0) - d * 3.0, d), &it, &mut c);
    let entry = tree.point;
    let inside = tree.refracted.as_ref().expect("refracted into the slab");
    let exit = inside.point;
    let sin_t = theta.sin() / 1.5;
    let tan_t = sin_t / (1.0 - sin_t * sin_t).sqrt();
    assert!((exit.y + 2.0).abs() < 1e-3, "leaves through the bottom: {exit}");
    assert!(((exit.x - entry.x) - 2.0 * tan_t).abs() < 1e-3, "shift {} vs {}", exit.x - entry.x, 2.0 * tan_t);
    // Out of the slab the ray is parallel to the incoming one again.
    let out = inside.refracted.as_ref().expect("refracted out");
    let dir = (out.point - out.origin).normalize();
    assert!((dir - d).length() < 1e-4, "{dir} vs {d}");
    assert!(c.refracted >= 2);
}

#[test]
fn total_internal_reflection_sends_no_refracted_ray() {
    let s = scene(
        "[materials.glass]\ndiffuse = 0\ntransmit = 1\nior = 1.5\n\
         [[objects]]\nname = \"block\"\ntype = \"box\"\nmin = [-5, -5, -5]\nmax = [5, 0, 5]\nmaterial = \"glass\"\n",
    );
    let a = accel::build(&s, Backend::Bvh).unwrap();
    let tr = Tracer::new(&s, a.as_ref());
    let it = Interner::new();
    let mut c = RayCounts::default();
    // From inside the glass, 60° from the top face's normal: past the
    // critical angle asin(1/1.5) = 41.8°.
    let th = 60f32.to_radians();
    let (_, tree) =
        tr.radiance_tree(&Ray::new(Vec3::new(0.0, -1.0, 0.0), Vec3::new(th.sin(), th.cos(), 0.0)), &it, &mut c);
    assert!((tree.point.y).abs() < 1e-4, "hits the top face from inside");
    assert!(tree.refracted.is_none(), "no refraction past the critical angle");
    assert!(tree.reflected.is_some(), "the transmitted part reflects");
    // At 30° it refracts out.
    let th = 30f32.to_radians();
    let (_, tree) =
        tr.radiance_tree(&Ray::new(Vec3::new(0.0, -1.0, 0.0), Vec3::new(th.sin(), th.cos(), 0.0)), &it, &mut c);
    assert!(tree.refracted.is_some());
}

#[test]
fn shadows_through_transparent_occluders_are_coloured() {
    let body = |slab: bool| {
        let mut b = format!(
            "{LIGHT}[materials.white]\ndiffuse = 0.5\n[materials.filter]\ndiffuse = 0\ntransmit = [0.5, 0.25, 0.1]\nior = 1.3\n\
             [[objects]]\nname = \"floor\"\ntype = \"box\"\nmin = [-50, -1, -50]\nmax = [50, 0, 50]\nmaterial = \"white\"\n"
        );
        if slab {
            b += "[[objects]]\nname = \"filter\"\ntype = \"box\"\nmin = [-3, 4, -3]\nmax = [3, 5, 3]\nmaterial = \"filter\"\n";
        }
        b
    };
    let (lit, filtered) = (scene(&body(false)), scene(&body(true)));
    let ray = Ray::new(Vec3::new(0.5, 1.0, 0.5), Vec3::NEG_Y);
    let mut c = RayCounts::default();
    let r = |s: &Scene, c: &mut RayCounts| {
        let a = accel::build(s, Backend::default()).unwrap();
        Tracer::new(s, a.as_ref()).radiance(&ray, c)
    };
    let (l, f) = (r(&lit, &mut c), r(&filtered, &mut c));
    assert!(l.x > 0.0);
    let ratio = f / l;
    assert!((ratio - Vec3::new(0.5, 0.25, 0.1)).abs().max_element() < 1e-4, "{ratio}");
}

#[test]
fn a_shadow_through_two_filters_closer_than_the_spawn_offset_meets_both() {
    // The second filter starts 2e-5 above the first's top, within the
    // offset a shadow ray steps past a surface by (1e-4 of the
    // coordinates): stepping past the first's exit skipped the second's
    // entry, and a product per surface entered left its filter out.
    let body = |gap: f32| {
        format!(
            "{LIGHT}[materials.white]\ndiffuse = 0.5\n[materials.a]\ndiffuse = 0\ntransmit = 0.5\nior = 1.3\n\
             [materials.b]\ndiffuse = 0\ntransmit = 0.25\nior = 1.3\n\
             [[objects]]\nname = \"floor\"\ntype = \"box\"\nmin = [-50, -1, -50]\nmax = [50, 0, 50]\nmaterial = \"white\"\n\
             [[objects]]\nname = \"a\"\ntype = \"box\"\nmin = [-3, 4, -3]\nmax = [3, 5, 3]\nmaterial = \"a\"\n\
             [[objects]]\nname = \"b\"\ntype = \"box\"\nmin = [-3, {}, -3]\nmax = [3, 6, 3]\nmaterial = \"b\"\n",
            5.0 + gap
        )
    };
    let lit = scene(&format!(
        "{LIGHT}[materials.white]\ndiffuse = 0.5\n[[objects]]\nname = \"floor\"\ntype = \"box\"\nmin = [-50, -1, -50]\nmax = [50, 0, 50]\nmaterial = \"white\"\n"
    ));
    let ray = Ray::new(Vec3::new(0.5, 1.0, 0.5), Vec3::NEG_Y);
    let r = |s: &Scene| {
        let a = accel::build(s, Backend::default()).unwrap();
        Tracer::new(s, a.as_ref()).radiance(&ray, &mut RayCounts::default())
    };
    let l = r(&lit);
    for gap in [2e-5, 0.5] {
        let ratio = r(&scene(&body(gap))) / l;
        assert!((ratio - Vec3::splat(0.125)).abs().max_element() < 1e-4, "gap {gap}: {ratio}");
    }
}

#[test]
fn a_shadow_leaving_a_filter_into_an_opaque_solid_within_the_spawn_offset_is_blocked() {
    // An opaque block holding the light starts 2e-5 above a filter's top:
    // stepping past the filter's exit skipped the block's entry, and from
    // inside it nothing more was met on the way to the light, which came
    // through dimmed only by the filter (a random glass ball touching a
    // post that held its light: one floor pixel 0.287 where the
    // interpolants, whose corners met the post, gave 0.184).
    let body = |gap: f32| {
        format!(
            "{LIGHT}[materials.white]\ndiffuse = 0.5\n[materials.a]\ndiffuse = 0\ntransmit = 0.5\nior = 1.3\n\
             [materials.wall]\ndiffuse = 0.5\n\
             [[objects]]\nname = \"floor\"\ntype = \"box\"\nmin = [-50, -1, -50]\nmax = [50, 0, 50]\nmaterial = \"white\"\n\
             [[objects]]\nname = \"a\"\ntype = \"box\"\nmin = [-3, 4, -3]\nmax = [3, 5, 3]\nmaterial = \"a\"\n\
             [[objects]]\nname = \"block\"\ntype = \"box\"\nmin = [-1, {}, -1]\nmax = [1, 30, 1]\nmaterial = \"wall\"\n",
            5.0 + gap
        )
    };
    let ray = Ray::new(Vec3::new(0.5, 1.0, 0.5), Vec3::NEG_Y);
    let backends = [Backend::Bvh].into_iter().chain(cfg!(feature = "embree").then_some(Backend::Embree));
    for backend in backends {
        for gap in [2e-5, 0.5] {
            let s = scene(&body(gap));
            let a = accel::build(&s, backend).unwrap();
            let v = Tracer::new(&s, a.as_ref()).radiance(&ray, &mut RayCounts::default());
            assert_eq!(v, Vec3::ZERO, "{backend:?}, gap {gap}");
        }
    }
}

#[test]
fn ray_trees_share_ids_when_they_see_the_same_things() {
    let s = Scene::default_scene();
    let a = accel::build(&s, Backend::default()).unwrap();
    let tr = Tracer::new(&s, a.as_ref());
    let it = Interner::new();
    let mut c = RayCounts::default();
    let eye = s.camera.eye;
    let mut at = |p: Vec3| tr.radiance_tree(&Ray::new(eye, (p - eye).normalize()), &it, &mut c).1;
    // Two lit floor points in front of the spheres.
    let (f1, f2) = (at(Vec3::new(0.3, 0.0, -3.0)), at(Vec3::new(0.6, 0.0, -3.2)));
    assert_eq!(f1.pi, f2.pi, "same object, same light");
    assert_ne!(f1.point, f2.point);
    // A visible floor point in the shadow of the red ball (light at
    // (-4, 7, -5)): search behind the ball as seen from the light.
    let red = Vec3::new(-2.1, 0.75, -0.4);
    let light = s.lights[0].position;
    let floor = s.object_id("floor").unwrap().slot;
    let shadowed = (0..40)
        .map(|i| {
            let aim = red + Vec3::new(0.0, 0.7, 0.0) - Vec3::Y * (i as f32 * 0.035);
            let t = -light.y / (aim - light).y;
            at(light + (aim - light) * t)
        })
        .find(|tree| it.get(tree.pi).object == floor && !it.get(tree.pi).occluders.is_empty())
        .expect("some floor point in the red ball's shadow is visible");
    assert_ne!(shadowed.pi, f1.pi, "an occluder changes the tree");
    // The node says the light is stopped; the ray says by what.
    assert_eq!(it.get(shadowed.pi).occluders, vec![(0, OPAQUE)]);
    assert_eq!(shadowed.blockers, vec![(0, s.object_id("red_ball").unwrap().slot)]);
    // Two points of the mirror ball reflecting different things.
    let m = Vec3::new(0.0, 1.0, 0.6);
    let up = at(m + Vec3::new(0.0, 0.9, -0.4));
    let down = at(m + Vec3::new(0.0, -0.6, -0.75));
    assert_eq!(it.get(up.pi).object, it.get(down.pi).object);
    assert_ne!(up.pi, down.pi, "the reflected child differs");
    let n = it.len();
    #[allow(clippy::let_underscore_untyped)]
    let _ = at(Vec3::new(0.35, 0.0, -3.05));
    assert_eq!(it.len(), n, "a ray like an earlier one adds no node");
}

/// Scales every length of a scene by k and moves it by `at`, keeping its
/// image (to rounding).
fn scaled(s: &Scene, k: f32) -> Scene {
    moved(s, k, Vec3::ZERO)
}

fn moved(s: &Scene, k: f32, at: Vec3) -> Scene {
    let mut s = s.clone();
    s.camera.eye = s.camera.eye * k + at;
    s.camera.look_at = s.camera.look_at * k + at;
    for l in &mut s.lights {
        l.position = l.position * k + at;
        l.attenuation = [l.attenuation[0], l.attenuation[1] / k, l.attenuation[2] / (k * k)];
    }
    for (_, o) in s.objects_mut() {
        let shape = match &o.prim.shape {
            Shape::Sphere(sp) => {
                Shape::Sphere(crate::geometry::Sphere { center: sp.center * k + at, radius: sp.radius * k })
            }
            Shape::Cuboid(c) => Shape::Cuboid(crate::geometry::Cuboid { min: c.min * k + at, max: c.max * k + at }),
            _ => panic!("scale test scenes hold spheres and boxes"),
        };
        o.prim = crate::geometry::Primitive::new(shape, None);
    }
    s
}

/// The default scene's image at scale k on a backend, against scale 1.
fn scale_holds(backend: Backend, scales: &[f32]) {
    let base = Scene::default_scene();
    let opts = RenderOptions::new(80, 60, 2);
    let a = accel::build(&base, backend).unwrap();
    let (reference, _) = render(&base, a.as_ref(), &opts);
    for &k in scales {
        let s = scaled(&base, k);
        let a = accel::build(&s, backend).unwrap();
        let (img, _) = render(&s, a.as_ref(), &opts);
        let st = crate::compare::error_stats(&reference.rgb, &img.rgb, 1e-3);
        // Silhouette and shadow-edge pixels may flip; nothing else moves.
        assert!(st.over <= 8, "scale {k}: {} pixels over 1e-3 (max {})", st.over, st.max);
        assert!(st.mean < 1e-3, "scale {k}: mean {}", st.mean);
    }
}

#[test]
fn images_do_not_depend_on_the_scene_scale() {
    // 1e-4 failed on the BVH backend (43 of 4800 pixels off, max 0.44)
    // until its tree held small scenes scaled up: obvhs culls nodes nearer
    // than an absolute 1e-4 along the ray.
    #[cfg(feature = "embree")]
    scale_holds(Backend::Embree, &[1e-4, 1e-3, 1e4, 1e5]);
    scale_holds(Backend::Bvh, &[1e-4, 1e-3, 1e4, 1e5]);
}

#[test]
fn far_from_the_origin_both_backends_agree_and_interpolation_keeps_its_bound() {
    // 1e6 from the origin f32 keeps 1/16 of a unit: the scene is scaled up
    // to stay resolvable (1e6 away, 1e3 across), and must render finite,
    // alike on both backends, with interpolated pixels within ε of the
    // base frame of the same scene.
    let s = moved(&Scene::default_scene(), 100.0, Vec3::new(1e6, -1e6, 1e6));
    let opts = RenderOptions::new(240, 180, 2);
    let e = accel::build(&s, Backend::default()).unwrap();
    let b = accel::build(&s, Backend::Bvh).unwrap();
    let (fe, _) = render(&s, e.as_ref(), &opts);
    let (fb, _) = render(&s, b.as_ref(), &opts);
    assert!(fe.rgb.iter().chain(&fb.rgb).all(|p| p.is_finite()));
    let st = crate::compare::error_stats(&fe.rgb, &fb.rgb, 1e-3);
    assert!(st.over <= 10, "{} pixels differ between backends (max {})", st.over, st.max);
    let eps = 0.05;
    let mut ip = crate::interp::Interpolator::new(&s, crate::interp::Params::new(eps)).unwrap();
    let (fi, _, stats, classes) = ip.render(&s, e.as_ref(), 240, 180, 2);
    assert!(stats.interpolated > 1000, "{} interpolated", stats.interpolated);
    let over = (0..fi.rgb.len())
        .filter(|&i| {
            let (x, y) = (fi.rgb[i], fe.rgb[i]);
            classes[i] == crate::interp::PixelClass::Interpolated
                && (x - y).abs().cmpgt(y.max(Vec3::splat(ip.params.tau)) * eps * 1.001 + Vec3::splat(1e-5)).any()
        })
        .count();
    assert_eq!(over, 0, "{over} of {} interpolated pixels over the bound", stats.interpolated);
}

#[test]
fn no_nan_reaches_a_pixel() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in ["glass.toml", "cornell.toml", "three_spheres.toml"] {
        let s = Scene::load(&dir.join(name)).unwrap();
        let a = accel::build(&s, Backend::Bvh).unwrap();
        let (img, _) = render(&s, a.as_ref(), &RenderOptions::new(64, 48, 1));
        assert!(img.rgb.iter().all(|p| p.is_finite() && p.min_element() >= 0.0), "{name}");
    }
    // Degenerate rays: axis-aligned, grazing, from inside objects.
    let s = Scene::load(&dir.join("glass.toml")).unwrap();
    let a = accel::build(&s, Backend::default()).unwrap();
    let tr = Tracer::new(&s, a.as_ref());
    let mut c = RayCounts::default();
    for (o, d) in [
        (Vec3::new(-1.6, 1.1, 0.0), Vec3::X),
        (Vec3::new(0.0, 0.0, -5.0), Vec3::Z),
        (Vec3::new(0.0, 1.0, 0.0), Vec3::NEG_Y),
        (Vec3::new(1.0, 2.2, -0.8), Vec3::new(1.0, 0.0, 1e-7).normalize()),
    ] {
        assert!(tr.radiance(&Ray::new(o, d), &mut c).is_finite());
    }
}

#[test]
fn matte_surfaces_cast_no_reflection_rays() {
    let s = scene(&format!(
        "{LIGHT}[materials.matte]\ndiffuse = 0.5\n[[objects]]\ntype = \"sphere\"\nradius = 2\nmaterial = \"matte\"\n"
    ));
    let a = accel::build(&s, Backend::Bvh).unwrap();
    let (_, st) = render(&s, a.as_ref(), &RenderOptions::new(40, 30, 1));
    assert_eq!((st.rays.reflected, st.rays.refracted), (0, 0));
    assert!(st.rays.shadow > 0);
}

#[test]
fn the_image_does_not_depend_on_the_thread_count() {
    let s = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glass.toml")).unwrap();
    let a = accel::build(&s, Backend::default()).unwrap();
    let o = |threads| RenderOptions::new(70, 50, threads);
    let (one, s1) = render(&s, a.as_ref(), &o(1));
    let (two, s2) = render(&s, a.as_ref(), &o(2));
    let (three, _) = render(&s, a.as_ref(), &o(3));
    assert_eq!(one, two);
    assert_eq!(one, three);
    assert_eq!(s1.rays, s2.rays);
}

/// Calls `f` with the i-th of n eye rays spread over each scene's view
/// that hit something, the scene, its tracer and an interner.
fn each_eye_hit(names: &[&str], n: u32, mut f: impl FnMut(&str, u32, &Scene, &Tracer, &Interner, &Ray, Hit)) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in names {
        let s = Scene::load(&root.join(name)).unwrap();
        let a = accel::build(&s, Backend::default()).unwrap();
        let tr = Tracer::new(&s, a.as_ref());
        let it = Interner::new();
        let cam = s.camera.clone();
        for i in 0..n {
            let (x, y) = ((i * 37 % 101) as f32 / 101.0, (i * 53 % 97) as f32 / 97.0);
            let ray = cam.ray(x * cam.width as f32, y * cam.height as f32);
            if let Some(h) = a.intersect(&ray) {
                f(name, i, &s, &tr, &it, &ray, h);
            }
        }
    }
}

#[test]
fn radiance_along_a_known_tree_equals_the_traced_radiance() {
    // Test rays of the error predicate are evaluated along the corners' tree;
    // on the ray whose own tree it is, that must be the traced radiance.
    let mut checked = 0;
    let mut c = RayCounts::default();
    each_eye_hit(&["museum.toml", "glass.toml", "cornell.toml"], 400, |name, _, _, tr, it, ray, h| {
        let (traced, tree) = tr.radiance_on(ray, h.object, None, it, &mut c, None);
        let along = tr.radiance_along(ray, None, tree.pi, it, 0, Vec3::ONE, &mut c, None, 0).expect("its own tree");
        let tol = 1e-4 * traced.max_element().max(1.0);
        assert!((along.radiance - traced).abs().max_element() <= tol, "{name}: {} vs {traced}", along.radiance);
        assert_eq!(along.rho_d, tree.rho_d);
        assert!((along.diffuse_light - tree.diffuse_light).abs().max_element() <= tol);
        checked += 1;
        // A ray that misses the tree's object leaves the tree.
        let away = Ray::new(tree.point + ray.d.normalize() * 1e3, ray.d);
        assert!(tr.radiance_along(&away, None, tree.pi, it, 0, Vec3::ONE, &mut c, None, 0).is_none());
    });
    assert!(checked > 600, "{checked}");
}

#[test]
fn lights_left_out_of_a_tree_and_added_back_give_the_traced_radiance() {
    // A partial interpolant keeps the radiance without some lights and each
    // pixel adds them through its own shadow rays: the two must sum to what
    // tracing gives, for every subset of the lights.
    let mut checked = 0;
    let mut c = RayCounts::default();
    let names = ["museum.toml", "glass.toml", "cornell.toml", "three_spheres.toml"];
    each_eye_hit(&names, 300, |name, i, s, tr, it, ray, h| {
        let all = (1u32 << s.lights.len().min(31)) - 1;
        let (traced, tree) = tr.radiance_on(ray, h.object, None, it, &mut c, None);
        let skip = i.wrapping_mul(2654435761) & all;
        let rest = tr.radiance_along(ray, None, tree.pi, it, 0, Vec3::ONE, &mut c, None, skip).expect("its own tree");
        let (added, d) = tr.direct(ray, h, skip, &mut c);
        let tol = 1e-4 * traced.max_element().max(1.0);
        let sum = rest.radiance + added;
        assert!((sum - traced).abs().max_element() <= tol, "{name} skip {skip:b}: {sum} vs {traced}");
        assert!((rest.diffuse_light + d - tree.diffuse_light).abs().max_element() <= tol, "{name}");
        if skip == all {
            // All lights out: ambient and what the reflections bring.
            assert!(rest.diffuse_light == s.settings.ambient, "{name}");
        }
        checked += 1;
    });
    assert!(checked > 600, "{checked}");
}

#[test]
fn the_radiance_of_a_line_does_not_depend_on_the_ray_origin() {
    // Interpolants sample a line from the face of a box, the eye traces it
    // from the camera: both must see one radiance at a shadow edge too, so
    // spawn offsets depend on the hit point alone. Lines 50 µm apart cross
    // the edge a blocker casts at x = 0; each is traced from 3 and from 300
    // units away (an offset growing with the origin's distance would move
    // the edge by far more than the span).
    let s = scene(
        "[[lights]]\nposition = [-6, 10, 0]\n\
         [[objects]]\nname = \"floor\"\ntype = \"box\"\nmin = [-5, -1, -5]\nmax = [5, 0, 5]\n\
         [[objects]]\nname = \"blocker\"\ntype = \"box\"\nmin = [0, 4, -5]\nmax = [5, 4.2, 5]\n",
    );
    let a = accel::build(&s, Backend::default()).unwrap();
    let tr = Tracer::new(&s, a.as_ref());
    let mut c = RayCounts::default();
    let d = Vec3::new(-0.3, -1.0, 0.4).normalize();
    let (mut flips, mut lit) = (0, 0);
    for i in 0..200 {
        let target = Vec3::new(4.0 + (i as f32 - 100.0) * 5e-5, 0.0, 0.0);
        let near = tr.radiance(&Ray::new(target - d * 3.0, d), &mut c);
        let far = tr.radiance(&Ray::new(target - d * 300.0, d), &mut c);
        flips += ((near - far).abs().max_element() > 1e-3) as u32;
        lit += (near.max_element() > 0.1) as u32;
    }
    assert!((50..150).contains(&lit), "the span crosses the edge: {lit} of 200 lit");
    assert!(flips <= 1, "{flips} lines see the edge elsewhere from afar");
}

/// Numbers a degenerate primitive is made of: zero, the tiniest, small,
/// negative, ordinary.
fn odd() -> impl proptest::strategy::Strategy<Value = f32> {
    proptest::sample::select(vec![0.0f32, 1e-30, 1e-12, 1e-7, -1.0, 0.5, 1.0])
}

fn v3(a: f32, b: f32, c: f32) -> String {
    format!("[{a:?}, {b:?}, {c:?}]")
}

/// A TOML object of any kind, with degenerate sizes among ordinary ones.
fn degenerate_object() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    prop_oneof![
        odd().prop_map(|r| format!("type = \"sphere\"\ncenter = [0, 0.5, 0]\nradius = {r:?}")),
        (odd(), odd(), odd())
            .prop_map(|(x, y, z)| format!("type = \"box\"\ncenter = [0, 0.5, 0]\nsize = {}", v3(x, y, z))),
        (odd(), odd(), any::<bool>()).prop_map(|(h, r, capped)| format!(
            "type = \"cylinder\"\nbase = [0, 0.1, 0]\ntop = {}\nradius = {r:?}\ncapped = {capped}",
            v3(0.0, 0.1 + h, 0.0)
        )),
        (odd(), odd(), odd()).prop_map(|(h, r0, r1)| format!(
            "type = \"cone\"\nbase = [0, 0.1, 0]\ntop = {}\nbase_radius = {r0:?}\ntop_radius = {r1:?}",
            v3(0.0, 0.1 + h, 0.0)
        )),
        (odd(), odd(), odd()).prop_map(|(nx, ny, r)| format!(
            "type = \"disk\"\ncenter = [0, 0.5, 0]\nnormal = {}\nradius = {r:?}",
            v3(nx, ny, 0.0)
        )),
        // Collinear, repeated or tiny vertices, and ordinary triangles.
        (odd(), odd(), odd(), 3usize..6).prop_map(|(a, b, c, n)| {
            let pts =
                [v3(0.0, 0.5, 0.0), v3(a, 0.5 + b, 0.0), v3(2.0 * a, 0.5 + 2.0 * b, c), v3(a, 0.5, c), v3(0.0, 0.5, a)];
            format!("type = \"polygon\"\nvertices = [{}]", pts[..n].join(", "))
        }),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]
    /// A degenerate primitive is refused with its file and line, or it
    /// renders: finite pixels, the same on both backends.
    #[test]
    fn degenerate_primitives_are_refused_or_render_alike(obj in degenerate_object()) {
        let text = format!(
            "[camera]\neye = [0, 1.2, 4]\nlook_at = [0, 0.5, 0]\nwidth = 40\nheight = 30\n\
             [[lights]]\nposition = [3, 5, 3]\n[materials.m]\ndiffuse = [0.6, 0.6, 0.6]\n\
             [[objects]]\nname = \"floor\"\nmaterial = \"m\"\ntype = \"box\"\nmin = [-3, -0.1, -3]\nmax = [3, 0, 3]\n\
             [[objects]]\nname = \"odd\"\nmaterial = \"m\"\n{obj}\n"
        );
        match Scene::from_toml(&text, Path::new("odd.toml")) {
            Err(e) => {
                let msg = e.to_string();
                let line = msg.strip_prefix("odd.toml:").and_then(|r| r.split(':').next()).and_then(|l| l.parse::<usize>().ok());
                proptest::prop_assert!(line.is_some_and(|l| l >= 14), "no line in {msg:?} for\n{obj}");
            }
            Ok(s) => {
                let opts = RenderOptions::new(40, 30, 1);
                let mut frames = Vec::new();
                let backends = [
                    Backend::Bvh,
                    #[cfg(feature = "embree")]
                    Backend::Embree,
                ];
                for b in backends {
                    let a = accel::build(&s, b).unwrap();
                    let (f, _) = render(&s, a.as_ref(), &opts);
                    proptest::prop_assert!(f.rgb.iter().all(|p| p.is_finite()), "{b:?}: non-finite pixel for\n{obj}");
                    frames.push(f);
                }
                if let [a, b] = &frames[..] {
                    let st = crate::compare::error_stats(&a.rgb, &b.rgb, 1e-3);
                    proptest::prop_assert!(st.over <= 2, "backends differ on {} pixels for\n{obj}", st.over);
                }
            }
        }
    }
}

#[test]
fn a_camera_inside_an_object_renders_alike_and_interpolates_within_the_bound() {
    // The eye inside a sphere, a box and a cylinder: every ray leaves
    // through the solid's inside (seen from within, lit by nothing, or by a
    // light inside too). Finite, the same on both backends, and
    // interpolated pixels within ε of the base frame (the ball's: a
    // solid holding the eye takes no interpolants, issue 11).
    let mut interpolated = 0;
    for (solid, light) in [
        ("type = \"sphere\"\ncenter = [0, 1, 0]\nradius = 3", "[0, 2, 1]"),
        ("type = \"box\"\ncenter = [0, 1, 0]\nsize = [6, 4, 6]", "[1, 2, -1]"),
        ("type = \"cylinder\"\nbase = [0, -1, 0]\ntop = [0, 3, 0]\nradius = 3", "[20, 2, 0]"),
    ] {
        let text = format!(
            "[camera]\neye = [0, 1, 1]\nlook_at = [0, 0.5, -1]\n[[lights]]\nposition = {light}\n\
             [materials.m]\ndiffuse = [0.6, 0.5, 0.4]\n[materials.red]\ndiffuse = [0.8, 0.1, 0.1]\n\
             [[objects]]\nname = \"room\"\nmaterial = \"m\"\n{solid}\n\
             [[objects]]\nname = \"ball\"\nmaterial = \"red\"\ntype = \"sphere\"\ncenter = [0, 0.5, -1]\nradius = 0.4\n"
        );
        let s = Scene::from_toml(&text, Path::new("inside.toml")).unwrap_or_else(|e| panic!("{e}"));
        let opts = RenderOptions::new(120, 90, 2);
        let b = accel::build(&s, Backend::Bvh).unwrap();
        let (fb, _) = render(&s, b.as_ref(), &opts);
        assert!(fb.rgb.iter().all(|p| p.is_finite()), "{solid}");
        assert!(fb.rgb.iter().any(|p| p.max_element() > 0.01), "{solid}: something is lit");
        #[cfg(feature = "embree")]
        {
            let e = accel::build(&s, Backend::Embree).unwrap();
            let (fe, _) = render(&s, e.as_ref(), &opts);
            let st = crate::compare::error_stats(&fe.rgb, &fb.rgb, 1e-3);
            assert!(st.over <= 2, "{solid}: backends differ on {} pixels", st.over);
        }
        let mut session = crate::session::Session::new(s.clone());
        session.set_resolution(120, 90).unwrap();
        session.set_backend(Backend::Bvh);
        session.set_interpolate(true);
        let r = session.render().unwrap();
        let eps = session.params().epsilon;
        let tau = session.params().tau;
        let classes = r.classes.expect("interpolating");
        for (i, (x, y)) in r.frame.rgb.iter().zip(&fb.rgb).enumerate() {
            let bound = y.max(Vec3::splat(tau)) * eps * 1.001 + Vec3::splat(1e-5);
            if classes[i] == crate::interp::PixelClass::Interpolated {
                interpolated += 1;
                assert!((*x - *y).abs().cmple(bound).all(), "{solid}: pixel {i}: {x} vs {y}");
            } else {
                assert_eq!(x, y, "{solid}: traced pixel {i}");
            }
        }
    }
    assert!(interpolated > 0, "some pixels are interpolated");
}
