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
                if std::env::var_os("RETRACE_DEBUG").is_some() {
                    let hit = a.intersect(&scene.camera.clone().ray(0.0, 0.0));
                    let _ = hit;
                    eprintln!("pixel {} {}: {x} vs {y}", i as u32 % w, i as u32 / w);
                }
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
