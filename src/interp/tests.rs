use super::*;
use crate::accel::{self, Backend};
use crate::render::{RenderOptions, render};
use std::path::Path;

fn load(name: &str) -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name)).unwrap()
}

/// Interpolated pixels over the bound |L − L_base| ≤ ε·max(L_base, τ) (with
/// a little slack for float rounding), and the interpolated fraction.
fn check(scene: &Scene, eps: f32, w: u32, h: u32) -> (usize, usize, f64, Interpolator) {
    let a = accel::build(scene, Backend::Embree).unwrap();
    let (base, _) = render(scene, a.as_ref(), &RenderOptions { width: w, height: h, threads: 2, progress: false });
    let mut ip = Interpolator::new(scene, Params::new(eps));
    let (frame, _, stats, classes) = ip.render(scene, a.as_ref(), w, h, 2);
    let mut over = 0;
    for (i, c) in classes.iter().enumerate() {
        let (x, y) = (frame.rgb[i], base.rgb[i]);
        let bound = y.max(Vec3::splat(ip.params.tau)) * eps * 1.001 + Vec3::splat(1e-5);
        if *c == PixelClass::Interpolated {
            if (x - y).abs().cmpgt(bound).any() {
                eprintln!("pixel {} {}: {x} vs {y}", i as u32 % w, i as u32 / w);
                over += 1;
            }
        } else {
            assert_eq!(x, y, "a traced pixel equals the base tracer's");
        }
    }
    ip.validate().unwrap();
    (over, stats.interpolated, stats.interpolated_fraction, ip)
}

#[test]
fn interpolated_pixels_stay_within_epsilon() {
    for name in ["three_spheres.toml", "cornell.toml", "museum.toml"] {
        let s = load(name);
        for eps in [0.01, 0.05, 0.1] {
            let (over, n, frac, _) = check(&s, eps, 160, 120);
            eprintln!("{name} eps {eps}: {n} interpolated ({:.1}%), {over} over", 100.0 * frac);
            assert_eq!(over, 0, "{name} at ε = {eps}: {over} of {n} interpolated pixels over the bound");
        }
    }
}

#[test]
fn frames_are_deterministic_and_reuse_interpolants() {
    let s = load("three_spheres.toml");
    let a = accel::build(&s, Backend::Embree).unwrap();
    let mut one = Interpolator::new(&s, Params::default());
    let mut two = Interpolator::new(&s, Params::default());
    let (f1, _, st1, c1) = one.render(&s, a.as_ref(), 120, 90, 1);
    let (f2, _, st2, c2) = two.render(&s, a.as_ref(), 120, 90, 2);
    assert_eq!(f1, f2, "the image does not depend on the thread count");
    assert_eq!(c1, c2);
    assert_eq!(st1.interpolants, st2.interpolants);
    assert!(st1.interpolated > 0);
    // The same view again: every interpolant reused, nothing built.
    let (f3, _, st3, _) = one.render(&s, a.as_ref(), 120, 90, 2);
    assert_eq!(st3.cells_built, 0);
    assert_eq!(st3.sample_rays, RayCounts::default());
    assert_eq!(f3, f1);
    // A moved camera reuses them too (interpolants are view-independent).
    let mut moved = s.clone();
    moved.camera.eye += Vec3::new(0.3, 0.1, 0.0);
    let (_, _, st4, _) = one.render(&moved, a.as_ref(), 120, 90, 2);
    assert!(st4.interpolated > 0);
    assert!(st4.cells_built < st1.cells_built, "{} vs {}", st4.cells_built, st1.cells_built);
    one.validate().unwrap();
}

#[test]
fn the_memory_cap_holds() {
    let s = load("cornell.toml");
    let a = accel::build(&s, Backend::Bvh).unwrap();
    let mut free = Interpolator::new(&s, Params::default());
    let (_, _, st, _) = free.render(&s, a.as_ref(), 160, 160, 2);
    let (i, n, _) = free.memory();
    assert!(st.interpolants > 0);
    let cap = (i + n) / 3;
    let params = Params { memory_limit: cap, ..Params::default() };
    let mut capped = Interpolator::new(&s, params);
    for _ in 0..2 {
        capped.render(&s, a.as_ref(), 160, 160, 2);
        let (i, n, c) = capped.memory();
        assert!(i + n + c <= cap, "{} bytes over a cap of {cap}", i + n + c);
        // Linetrees went (those holding only failure marks first).
        assert!(capped.trees.len() < free.trees.len());
    }
    assert_eq!(capped.memory().2, 0, "samples are freed after a frame");
}

/// A one-object scene: a big matte square under a light, possibly with a
/// blocker casting a shadow edge across it.
fn plane_scene(blocker: bool) -> Scene {
    let mut t = String::from(
        "[camera]\neye = [0, 6, -6]\nlook_at = [0, 0, 0]\n[settings]\nambient = 0.05\n[[lights]]\nposition = [0, 8, 0]\n\
         [[objects]]\nname = \"plane\"\ntype = \"box\"\nmin = [-4, -0.1, -4]\nmax = [4, 0, 4]\n",
    );
    if blocker {
        t += "[[objects]]\nname = \"blocker\"\ntype = \"box\"\nmin = [0, 3, -10]\nmax = [10, 3.2, 10]\n";
    }
    Scene::from_toml(&t, Path::new("plane.toml")).unwrap()
}

#[test]
fn cells_across_shadow_edges_and_silhouettes_are_rejected() {
    let s = plane_scene(true);
    let a = accel::build(&s, Backend::Embree).unwrap();
    let mut ip = Interpolator::new(&s, Params::default());
    let (_, _, st, classes) = ip.render(&s, a.as_ref(), 200, 150, 2);
    assert!(
        st.failures.get("RayTree").copied().unwrap_or(0) + st.failures.get("Shaft").copied().unwrap_or(0) > 0,
        "{st:?}"
    );
    assert!(st.failures.get("Silhouette").copied().unwrap_or(0) > 0, "the plane's edge: {st:?}");
    // Interpolated pixels never straddle the shadow edge at x = 0: the ray
    // tree of each interpolated pixel's cell matches the traced one, so the
    // within-ε check is exact there.
    let (over, n, _, _) = check(&s, 0.05, 200, 150);
    assert!(n > 0);
    assert_eq!(over, 0);
    assert!(classes.contains(&PixelClass::Interpolated));
    // Without the blocker no cell fails for a ray-tree or shaft reason.
    let s = plane_scene(false);
    let a = accel::build(&s, Backend::Embree).unwrap();
    // Every cell tried down to the depth limit (none left as too sparse),
    // so a pixel's failure is its own cell's.
    let mut ip = Interpolator::new(&s, Params { min_pixels: 1, ..Params::default() });
    let (w, h) = (200, 150);
    let (_, _, st, classes) = ip.render(&s, a.as_ref(), w, h, 2);
    // Nothing can block the light; ray trees differ only across the slab's
    // rim (a crease between faces, or its silhouette), so every pixel whose
    // cell failed on a ray tree lies near a pixel that sees another face.
    assert_eq!(st.failures.get("Shaft"), None, "{st:?}");
    let mut cam = s.camera.clone();
    (cam.width, cam.height) = (w, h);
    let seen: Vec<Option<u32>> =
        (0..w * h).map(|i| a.intersect(&cam.ray((i % w) as f32 + 0.5, (i / w) as f32 + 0.5)).map(|h| h.part)).collect();
    for (i, c) in classes.iter().enumerate() {
        if *c == PixelClass::Failed(Reason::RayTree) {
            let (x, y) = ((i as u32 % w) as i64, (i as u32 / w) as i64);
            let near = (-8..=8i64).flat_map(|dy| (-8..=8i64).map(move |dx| (x + dx, y + dy))).any(|(u, v)| {
                (0..w as i64).contains(&u) && (0..h as i64).contains(&v) && seen[(v * w as i64 + u) as usize] != seen[i]
            });
            assert!(near, "pixel {x} {y} failed on its ray tree far from the rim");
        }
    }
    assert!(st.interpolated_fraction > 0.5, "{st:?}");
}

#[test]
fn sparse_marks_last_one_view() {
    // At 40×30 most cells get too few eye rays and are marked sparse; at
    // 160×120 (a new view) they must be built as a fresh interpolator would.
    let s = load("cornell.toml");
    let a = accel::build(&s, Backend::Embree).unwrap();
    let mut warm = Interpolator::new(&s, Params::default());
    let (_, _, small, _) = warm.render(&s, a.as_ref(), 40, 30, 2);
    assert!(small.classes.get("cheaper").copied().unwrap_or(0) > 0, "{:?}", small.classes);
    let (_, _, big, _) = warm.render(&s, a.as_ref(), 160, 120, 2);
    let mut fresh = Interpolator::new(&s, Params::default());
    let (_, _, alone, _) = fresh.render(&s, a.as_ref(), 160, 120, 2);
    assert!(
        big.interpolated_fraction >= 0.95 * alone.interpolated_fraction,
        "{} after a small frame vs {} fresh",
        big.interpolated_fraction,
        alone.interpolated_fraction
    );
    // The same view again traces its sparse cells without looking again.
    let (_, _, again, _) = warm.render(&s, a.as_ref(), 160, 120, 2);
    assert_eq!(again.cells_built, 0);
    assert_eq!(again.interpolated, big.interpolated);
}
