//! Embree against the pure-Rust BVH, side by side in one run: the build,
//! and rays per second: primary rays (coherent, batched as the renderer
//! casts them, and one at a time), shadow rays (any-hit) and mirror
//! bounces off the primary hits (closest-hit, incoherent), on the museum
//! and the SPD scenes (balls, gears, tetra, rings, teapot). Set-up happens outside
//! the timed loops.
//!
//! `cargo bench --bench rays`; criterion prints throughput in elements/s
//! (one element = one ray); `python3 scripts/rays_report.py` turns its
//! estimates into README's table.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use retrace::accel::{self, Accel, Backend};
use retrace::math::Ray;
use retrace::render::first_hits;
use retrace::scene::Scene;
use retrace::trace::spawn_offset;
use std::hint::black_box;
use std::path::Path;

const W: u32 = 320;
const H: u32 = 240;

struct Workload {
    primary: Vec<Ray>,
    shadow: Vec<Ray>,
    secondary: Vec<Ray>,
}

/// Eye rays of a W×H view, shadow rays from their hits to every light, and
/// their mirror reflections.
fn workload(scene: &Scene, accel: &dyn Accel) -> Workload {
    let mut cam = scene.camera.clone();
    cam.width = W;
    cam.height = H;
    let primary: Vec<Ray> = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| cam.ray(x as f32 + 0.5, y as f32 + 0.5))
        .collect();
    let (mut shadow, mut secondary) = (Vec::new(), Vec::new());
    let b = scene.bounds();
    let scale = b.min.abs().max(b.max.abs()).max_element();
    for (r, h) in primary.iter().zip(first_hits(accel, &primary)) {
        let Some(h) = h else { continue };
        let p = r.at(h.t);
        let n = scene.object(h.object).prim.surface(r, h.t, h.part).n;
        let n = if n.dot(r.d) < 0.0 { n } else { -n };
        let m = (r.d - 2.0 * r.d.dot(n) * n).normalize();
        secondary.push(Ray::new(p + m * spawn_offset(p, scale), m));
        for l in &scene.lights {
            let d = l.position - p;
            let dist = d.length();
            let dir = d / dist;
            let o = p + dir * spawn_offset(p, scale);
            shadow.push(Ray::segment(o, dir, dist));
        }
    }
    Workload { primary, shadow, secondary }
}

fn bench_scene(c: &mut Criterion, name: &str, file: &str) {
    let scene = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(file)).expect("scene loads");
    let embree = accel::build(&scene, Backend::Embree).expect("embree");
    let bvh = accel::build(&scene, Backend::Bvh).expect("bvh");
    let work = workload(&scene, embree.as_ref());
    let mut g = c.benchmark_group(name);
    g.sample_size(10);
    for backend in [Backend::Embree, Backend::Bvh] {
        g.throughput(Throughput::Elements(scene.primitive_count() as u64));
        g.bench_function(format!("build/{backend}"), |b| b.iter(|| black_box(accel::build(&scene, backend).unwrap())));
    }
    for (label, a) in [("embree", &embree), ("bvh", &bvh)] {
        g.throughput(Throughput::Elements(work.primary.len() as u64));
        g.bench_function(format!("primary_batched/{label}"), |b| {
            let mut hits = vec![None; 16];
            b.iter(|| {
                for chunk in work.primary.chunks(16) {
                    a.intersect_many(chunk, &mut hits[..chunk.len()], true);
                    black_box(&hits);
                }
            })
        });
        g.bench_function(format!("primary_single/{label}"), |b| {
            b.iter(|| {
                for r in &work.primary {
                    black_box(a.intersect(r));
                }
            })
        });
        g.throughput(Throughput::Elements(work.shadow.len() as u64));
        g.bench_function(format!("shadow/{label}"), |b| {
            b.iter(|| {
                for r in &work.shadow {
                    black_box(a.occluded(r));
                }
            })
        });
        g.throughput(Throughput::Elements(work.secondary.len() as u64));
        g.bench_function(format!("secondary/{label}"), |b| {
            b.iter(|| {
                for r in &work.secondary {
                    black_box(a.intersect(r));
                }
            })
        });
    }
    g.finish();
}

fn rays(c: &mut Criterion) {
    bench_scene(c, "museum", "museum.toml");
    for spd in ["balls", "gears", "tetra", "rings", "teapot"] {
        bench_scene(c, spd, &format!("{spd}.nff"));
    }
}

criterion_group!(benches, rays);
criterion_main!(benches);
