//! Writes `scenes/balls.nff`: Haines' SPD "balls" (sphereflake) at size
//! factor 2, 91 spheres on a ground polygon, in the SPD's own NFF layout.
//! Run `cargo run --example balls`; `cargo run --example balls -- N FILE`
//! writes size factor N (1 to 6: 10 to 597 871 spheres) to FILE instead
//! (the scaling benchmark, `scripts/bench.sh`).

use glam::Vec3;
use std::fmt::Write;

fn frame(w: Vec3) -> (Vec3, Vec3) {
    let a = if w.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let u = w.cross(a).normalize();
    (u, w.cross(u))
}

fn flake(out: &mut String, c: Vec3, r: f32, axis: Vec3, depth: u32) {
    writeln!(out, "s {:e} {:e} {:e} {:e}", c.x, c.y, c.z, r).unwrap();
    if depth == 0 {
        return;
    }
    let (u, v) = frame(axis);
    let cr = r / 3.0;
    let mut dirs = Vec::new();
    for i in 0..6 {
        let a = i as f32 * std::f32::consts::TAU / 6.0;
        dirs.push(u * a.cos() + v * a.sin());
    }
    for i in 0..3 {
        let a = (i as f32 * 120.0 + 30.0).to_radians();
        let e = 60f32.to_radians();
        dirs.push((u * a.cos() + v * a.sin()) * e.cos() + axis * e.sin());
    }
    for d in dirs {
        flake(out, c + d * (r + cr), cr, d, depth - 1);
    }
}

fn main() {
    let mut s = String::new();
    // As the SPD writes it: background before the view.
    s.push_str("b 0.078 0.361 0.753\n");
    s.push_str("v\nfrom 2.1 1.3 1.7\nat 0 0 0\nup 0 0 1\nangle 45\nhither 0.01\nresolution 512 512\n");
    s.push_str("l 4 3 2\nl 1 -4 4\nl -3 1 5\n");
    s.push_str("f 1 0.75 0.33 0.8 0 0 0 0\n");
    s.push_str("p 4\n12 12 -0.5\n-12 12 -0.5\n-12 -12 -0.5\n12 -12 -0.5\n");
    s.push_str("f 1 0.9 0.7 0.5 0.5 3 0 0\n");
    let args: Vec<String> = std::env::args().skip(1).collect();
    let size: u32 = match args.first().map(|a| a.parse()) {
        None => 2,
        Some(Ok(n)) if (1..=6).contains(&n) => n,
        Some(_) => {
            eprintln!("usage: balls [SIZE 1-6] [FILE]");
            std::process::exit(2);
        }
    };
    flake(&mut s, Vec3::ZERO, 0.5, Vec3::Z, size);
    let path = match args.get(1) {
        Some(f) => std::path::PathBuf::from(f),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/balls.nff"),
    };
    if let Err(e) = std::fs::write(&path, s) {
        eprintln!("cannot write {}: {e}", path.display());
        std::process::exit(1);
    }
    println!("wrote {}", path.display());
}
