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
//!   cylinders, standing and lying in turn, reflective, on a ground polygon;
//! - `teapot`: the SPD's teapot is Newell's Bézier data, which we neither
//!   have nor copy; this one has the same parts (body and lid as surfaces
//!   of revolution of our own profile, spout and handle as swept tubes),
//!   tessellated as the SPD's is into patches with vertex normals (`pp`),
//!   8n × 2n quads a part.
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

/// A point of the Catmull–Rom spline through `pts` at parameter u in
/// [0, pts.len() − 1], and its tangent.
fn spline(pts: &[Vec3], u: f32) -> (Vec3, Vec3) {
    let n = pts.len() - 1;
    let i = (u.floor() as usize).min(n - 1);
    let t = u - i as f32;
    let p = |k: isize| pts[(i as isize + k).clamp(0, n as isize) as usize];
    let (p0, p1, p2, p3) = (p(-1), p(0), p(1), p(2));
    let (m1, m2) = ((p2 - p0) * 0.5, (p3 - p1) * 0.5);
    let (t2, t3) = (t * t, t * t * t);
    let pos =
        p1 * (2.0 * t3 - 3.0 * t2 + 1.0) + m1 * (t3 - 2.0 * t2 + t) + p2 * (-2.0 * t3 + 3.0 * t2) + m2 * (t3 - t2);
    let tan = p1 * (6.0 * t2 - 6.0 * t)
        + m1 * (3.0 * t2 - 4.0 * t + 1.0)
        + p2 * (-6.0 * t2 + 6.0 * t)
        + m2 * (3.0 * t2 - 2.0 * t);
    (pos, tan)
}

/// A grid of points and normals, `rows` × `cols`, as `pp` quads.
fn patches(s: &mut Nff, grid: &[Vec<(Vec3, Vec3)>]) {
    for r in 0..grid.len() - 1 {
        for c in 0..grid[r].len() - 1 {
            let q = [grid[r][c], grid[r][c + 1], grid[r + 1][c + 1], grid[r + 1][c]];
            // Quads that collapse to a line at the axis are dropped.
            if (q[1].0 - q[0].0).cross(q[3].0 - q[0].0).length() < 1e-9
                && (q[2].0 - q[1].0).cross(q[3].0 - q[2].0).length() < 1e-9
            {
                continue;
            }
            writeln!(s.0, "pp 4").unwrap();
            for (p, n) in q {
                writeln!(s.0, "{:e} {:e} {:e} {:e} {:e} {:e}", p.x, p.y, p.z, n.x, n.y, n.z).unwrap();
            }
        }
    }
}

/// The surface of revolution about z of a profile (x = radius, z), with
/// `around` steps of angle and `along` steps per profile span.
fn revolve(s: &mut Nff, profile: &[Vec3], around: u32, along: u32) {
    let steps = along * (profile.len() as u32 - 1);
    let grid: Vec<Vec<(Vec3, Vec3)>> = (0..=steps)
        .map(|k| {
            let (p, t) = spline(profile, k as f32 / along as f32);
            // The profile's normal, outward: its tangent turned by −90°.
            let n2 = Vec3::new(t.z, 0.0, -t.x).normalize_or_zero();
            (0..=around)
                .map(|j| {
                    let a = j as f32 * TAU / around as f32;
                    let (c, sn) = (a.cos(), a.sin());
                    (Vec3::new(p.x * c, p.x * sn, p.z), Vec3::new(n2.x * c, n2.x * sn, n2.z))
                })
                .collect()
        })
        .collect();
    patches(s, &grid);
}

/// A tube of radius r0 to r1 along the spline through `centre`.
fn tube(s: &mut Nff, centre: &[Vec3], r0: f32, r1: f32, around: u32, along: u32) {
    let steps = along * (centre.len() as u32 - 1);
    let (_, t0) = spline(centre, 0.0);
    let mut normal = across(t0.normalize()).0;
    let grid: Vec<Vec<(Vec3, Vec3)>> = (0..=steps)
        .map(|k| {
            let u = k as f32 / along as f32;
            let (p, t) = spline(centre, u);
            let t = t.normalize();
            // Parallel transport: the ring's frame turns with the tangent.
            normal = (normal - t * normal.dot(t)).normalize();
            let binormal = t.cross(normal);
            let r = r0 + (r1 - r0) * u / (centre.len() - 1) as f32;
            (0..=around)
                .map(|j| {
                    let a = j as f32 * TAU / around as f32;
                    let d = normal * a.cos() + binormal * a.sin();
                    (p + d * r, d)
                })
                .collect()
        })
        .collect();
    patches(s, &grid);
}

/// Not Newell's Bézier data (the SPD's teapot is that data set): a teapot
/// of our own profile with the same parts, tessellated into `pp` patches
/// with vertex normals, finer with the size as the SPD's is.
fn teapot(size: u32) -> Nff {
    let mut s = Nff::new(Vec3::new(0.078, 0.361, 0.753));
    s.view(Vec3::new(4.6, -6.2, 4.4), Vec3::new(0.0, 0.0, 1.1), Vec3::Z, 40.0, 512);
    for l in [Vec3::new(-6.0, -6.0, 9.0), Vec3::new(6.0, -2.0, 5.0)] {
        s.light(l);
    }
    s.ground(12.0, 0.0);
    s.fill(Vec3::new(1.0, 0.9, 0.7), 0.6, 0.4, 30.0);
    let (around, along) = (8 * size, 2 * size);
    let v = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    let body = [v(0.0, 0.0), v(1.0, 0.02), v(1.45, 0.45), v(1.55, 1.0), v(1.35, 1.6), v(1.2, 1.9), v(1.25, 1.96)];
    let lid = [v(1.2, 1.96), v(0.95, 2.1), v(0.45, 2.25), v(0.15, 2.35), v(0.28, 2.55), v(0.18, 2.72), v(0.0, 2.76)];
    revolve(&mut s, &body, around, along);
    revolve(&mut s, &lid, around, along);
    let spout =
        [Vec3::new(1.2, 0.0, 0.55), Vec3::new(2.05, 0.0, 0.75), Vec3::new(2.3, 0.0, 1.6), Vec3::new(2.85, 0.0, 2.05)];
    tube(&mut s, &spout, 0.36, 0.13, around.max(8), along);
    let handle = [
        Vec3::new(-1.3, 0.0, 1.65),
        Vec3::new(-2.15, 0.0, 1.7),
        Vec3::new(-2.25, 0.0, 1.1),
        Vec3::new(-1.9, 0.0, 0.7),
        Vec3::new(-1.45, 0.0, 0.6),
    ];
    tube(&mut s, &handle, 0.12, 0.12, (around / 2).max(6), along);
    s
}

const KINDS: [(&str, u32, u32); 5] =
    [("balls", 2, 6), ("gears", 2, 40), ("tetra", 4, 9), ("rings", 3, 60), ("teapot", 2, 64)];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = || -> ! {
        eprintln!(
            "usage: spd [KIND SIZE FILE]   KIND: balls (size 1-6), gears (1-40), tetra (1-9), rings (1-60), teapot (1-64)"
        );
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
            "rings" => rings(size),
            _ => teapot(size),
        };
        if let Err(e) = std::fs::write(&path, &nff.0) {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        println!("wrote {} ({kind}, size {size})", path.display());
    }
}
