//! Scenes after Eric Haines' Standard Procedural Databases (SPD), written
//! as NFF by our own code from the databases' published descriptions:
//!
//! - `balls`: the sphereflake, a sphere with nine spheres of a third its
//!   radius around it, recursively (size n: (9^(n+1) − 1) / 8 spheres),
//!   reflective, on a ground polygon;
//! - `gears`: an n × n grid of meshing gears, each a prism whose two faces
//!   are concave polygons of 4 vertices a tooth and whose sides are quads,
//!   reflective, on a ground polygon;
//! - `tetra`: the tetrahedral pyramid, a tetrahedron cut into four of half
//!   its size, recursively (size n: 4^n tetrahedra of 4 triangles), matte,
//!   in the void;
//! - `rings`: an n × n grid of rings, each 16 spheres joined by 16
//!   cylinders, standing and lying in turn, reflective, on a ground polygon.
//!
//! The SPD's teapot is Newell's Bézier data, not a recipe, and is not
//! generated here.
//!
//! `cargo run --example spd` writes each at its default size to
//! `scenes/KIND.nff`; `cargo run --example spd -- KIND SIZE FILE` writes one
//! (the benchmarks: `scripts/bench.sh`, `benches/rays.rs`).

use glam::Vec3;
use std::f32::consts::TAU;
use std::fmt::Write;
use std::path::PathBuf;

/// An NFF file being written.
struct Nff(String);

impl Nff {
    fn new(background: Vec3) -> Self {
        let mut s = Nff(String::new());
        writeln!(s.0, "b {} {} {}", background.x, background.y, background.z).unwrap();
        s
    }
    fn view(&mut self, from: Vec3, at: Vec3, up: Vec3, angle: f32, res: u32) {
        let v = |v: Vec3| format!("{:e} {:e} {:e}", v.x, v.y, v.z);
        writeln!(
            self.0,
            "v\nfrom {}\nat {}\nup {}\nangle {angle}\nhither 0.01\nresolution {res} {res}",
            v(from),
            v(at),
            v(up)
        )
        .unwrap();
    }
    fn light(&mut self, p: Vec3) {
        writeln!(self.0, "l {:e} {:e} {:e}", p.x, p.y, p.z).unwrap();
    }
    /// Colour, Kd, Ks, Shine, T, index of refraction.
    fn fill(&mut self, c: Vec3, kd: f32, ks: f32, shine: f32) {
        writeln!(self.0, "f {} {} {} {kd} {ks} {shine} 0 0", c.x, c.y, c.z).unwrap();
    }
    fn sphere(&mut self, c: Vec3, r: f32) {
        writeln!(self.0, "s {:e} {:e} {:e} {:e}", c.x, c.y, c.z, r).unwrap();
    }
    fn cylinder(&mut self, a: Vec3, b: Vec3, r: f32) {
        writeln!(self.0, "c\n{:e} {:e} {:e} {r:e}\n{:e} {:e} {:e} {r:e}", a.x, a.y, a.z, b.x, b.y, b.z).unwrap();
    }
    fn polygon(&mut self, vs: &[Vec3]) {
        writeln!(self.0, "p {}", vs.len()).unwrap();
        for v in vs {
            writeln!(self.0, "{:e} {:e} {:e}", v.x, v.y, v.z).unwrap();
        }
    }
    fn ground(&mut self, half: f32, z: f32) {
        self.fill(Vec3::new(1.0, 0.75, 0.33), 0.8, 0.0, 0.0);
        let q = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
        self.polygon(&q.map(|(x, y)| Vec3::new(x * half, y * half, z)));
    }
}

/// Two unit vectors across `w`.
fn across(w: Vec3) -> (Vec3, Vec3) {
    let a = if w.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let u = w.cross(a).normalize();
    (u, w.cross(u))
}

fn flake(out: &mut Nff, c: Vec3, r: f32, axis: Vec3, depth: u32) {
    out.sphere(c, r);
    if depth == 0 {
        return;
    }
    let (u, v) = across(axis);
    let cr = r / 3.0;
    // Six around the equator, three above at 60° of latitude.
    let mut dirs = Vec::new();
    for i in 0..6 {
        let a = i as f32 * TAU / 6.0;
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

fn balls(size: u32) -> Nff {
    let mut s = Nff::new(Vec3::new(0.078, 0.361, 0.753));
    s.view(Vec3::new(2.1, 1.3, 1.7), Vec3::ZERO, Vec3::Z, 45.0, 512);
    for l in [Vec3::new(4.0, 3.0, 2.0), Vec3::new(1.0, -4.0, 4.0), Vec3::new(-3.0, 1.0, 5.0)] {
        s.light(l);
    }
    s.ground(12.0, -0.5);
    s.fill(Vec3::new(1.0, 0.9, 0.7), 0.5, 0.5, 3.0);
    flake(&mut s, Vec3::ZERO, 0.5, Vec3::Z, size);
    s
}

/// A gear's outline: 4 vertices a tooth (root, rise, tip, fall) around
/// `c`, turned by `phase`.
fn gear_outline(c: Vec3, radius: f32, depth: f32, teeth: u32, phase: f32, z: f32) -> Vec<Vec3> {
    let step = TAU / teeth as f32;
    let at = |r: f32, a: f32| c + Vec3::new(r * a.cos(), r * a.sin(), z);
    (0..teeth)
        .flat_map(|i| {
            let a = phase + i as f32 * step;
            [
                at(radius - depth, a),
                at(radius + depth, a + 0.15 * step),
                at(radius + depth, a + 0.45 * step),
                at(radius - depth, a + 0.6 * step),
            ]
        })
        .collect()
}

fn gears(size: u32) -> Nff {
    let (teeth, radius, depth, thick) = (24, 1.0, 0.08, 0.25);
    let span = 2.0 * radius * size as f32;
    let mut s = Nff::new(Vec3::new(0.2, 0.2, 0.25));
    let mid = Vec3::new(span / 2.0 - radius, span / 2.0 - radius, 0.0);
    s.view(mid + Vec3::new(-0.55, -1.05, 0.9) * span, mid, Vec3::Z, 45.0, 512);
    for l in [Vec3::new(-1.0, -2.0, 3.0), Vec3::new(2.0, -1.0, 2.5)] {
        s.light(mid + l * span);
    }
    s.ground(span * 3.0, 0.0);
    let colors = [Vec3::new(0.9, 0.6, 0.3), Vec3::new(0.6, 0.7, 0.9)];
    for i in 0..size {
        for j in 0..size {
            let c = Vec3::new(2.0 * radius * i as f32, 2.0 * radius * j as f32, 0.0);
            // Neighbours turned by half a tooth, so that tips meet gaps.
            let phase = if (i + j) % 2 == 0 { 0.0 } else { 0.5 * TAU / teeth as f32 };
            s.fill(colors[((i + j) % 2) as usize], 0.6, 0.4, 20.0);
            let bottom = gear_outline(c, radius, depth, teeth, phase, 0.0);
            let top = gear_outline(c, radius, depth, teeth, phase, thick);
            s.polygon(&top);
            s.polygon(&bottom);
            for k in 0..bottom.len() {
                let n = (k + 1) % bottom.len();
                s.polygon(&[bottom[k], bottom[n], top[n], top[k]]);
            }
        }
    }
    s
}

fn tetra_rec(s: &mut Nff, v: [Vec3; 4], depth: u32) {
    if depth == 0 {
        for f in [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]] {
            s.polygon(&f.map(|i| v[i]));
        }
        return;
    }
    for corner in v {
        tetra_rec(s, v.map(|p| (p + corner) * 0.5), depth - 1);
    }
}

fn tetra(size: u32) -> Nff {
    let mut s = Nff::new(Vec3::new(0.078, 0.361, 0.753));
    let h = 2f32.sqrt();
    let v = [
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(-0.5, 0.75f32.sqrt(), 0.0),
        Vec3::new(-0.5, -(0.75f32.sqrt()), 0.0),
        Vec3::new(0.0, 0.0, h),
    ];
    s.view(Vec3::new(1.6, -2.9, 1.7), Vec3::new(0.0, 0.0, 0.55), Vec3::Z, 45.0, 512);
    for l in [Vec3::new(3.0, -3.0, 4.0), Vec3::new(-2.0, -4.0, 1.0)] {
        s.light(l);
    }
    s.fill(Vec3::new(1.0, 0.2, 0.2), 0.9, 0.0, 0.0);
    tetra_rec(&mut s, v, size);
    s
}

fn rings(size: u32) -> Nff {
    let (beads, radius, bead, rod) = (16, 0.5, 0.09, 0.045);
    let pitch = 1.1;
    let span = pitch * size as f32;
    let mid = Vec3::new(span / 2.0 - pitch / 2.0, span / 2.0 - pitch / 2.0, 0.0);
    let mut s = Nff::new(Vec3::new(0.1, 0.15, 0.3));
    s.view(mid + Vec3::new(-0.6, -1.1, 0.8) * span.max(2.0), mid + Vec3::Z * 0.4, Vec3::Z, 45.0, 512);
    for l in [Vec3::new(-1.0, -1.5, 2.5), Vec3::new(1.5, -0.5, 2.0)] {
        s.light(mid + l * span.max(2.0));
    }
    s.ground(span * 3.0 + 3.0, 0.0);
    let colors = [Vec3::new(0.9, 0.3, 0.3), Vec3::new(0.3, 0.9, 0.4), Vec3::new(0.3, 0.5, 0.95)];
    for i in 0..size {
        for j in 0..size {
            let c = Vec3::new(pitch * i as f32, pitch * j as f32, radius + bead);
            // Lying flat, or standing along x or y, in turn.
            let (u, v) = match (i + 2 * j) % 3 {
                0 => (Vec3::X, Vec3::Y),
                1 => (Vec3::X, Vec3::Z),
                _ => (Vec3::Y, Vec3::Z),
            };
            let c = if (i + 2 * j) % 3 == 0 { Vec3::new(c.x, c.y, bead) } else { c };
            s.fill(colors[((i + j) % 3) as usize], 0.5, 0.5, 30.0);
            let at = |k: u32| {
                let a = k as f32 * TAU / beads as f32;
                c + (u * a.cos() + v * a.sin()) * radius
            };
            for k in 0..beads {
                s.sphere(at(k), bead);
                s.cylinder(at(k), at(k + 1), rod);
            }
        }
    }
    s
}

const KINDS: [(&str, u32, u32); 4] = [("balls", 2, 6), ("gears", 2, 40), ("tetra", 4, 9), ("rings", 3, 60)];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = || -> ! {
        eprintln!("usage: spd [KIND SIZE FILE]   KIND: balls (size 1-6), gears (1-40), tetra (1-9), rings (1-60)");
        std::process::exit(2);
    };
    let jobs: Vec<(&str, u32, PathBuf)> = match &args[..] {
        [] => KINDS
            .iter()
            .map(|&(k, n, _)| (k, n, PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{k}.nff"))))
            .collect(),
        [kind, size, file] => {
            let Some(&(k, _, max)) = KINDS.iter().find(|(k, _, _)| k == kind) else { usage() };
            match size.parse() {
                Ok(n) if (1..=max).contains(&n) => vec![(k, n, PathBuf::from(file))],
                _ => usage(),
            }
        }
        _ => usage(),
    };
    for (kind, size, path) in jobs {
        let nff = match kind {
            "balls" => balls(size),
            "gears" => gears(size),
            "tetra" => tetra(size),
            _ => rings(size),
        };
        if let Err(e) = std::fs::write(&path, &nff.0) {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        println!("wrote {} ({kind}, size {size})", path.display());
    }
}
