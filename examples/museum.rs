//! Writes `scenes/museum.toml` and its painting textures: a gallery after
//! the paper's Plate B. Deterministic; run `cargo run --example museum`.
//!
//! A room of 45 × 30 ft, 14 ft high, in feet: textured floor and walls, a
//! framed mirror, framed paintings, fluted columns, benches, a stacked
//! sculpture on a plinth, rope barriers, cornice dentils and a baseboard.
//!
//! `cargo run --example museum -- --lights N --out FILE` writes the same
//! room lit by N ceiling lights of the same total power (1, 2, 4, 8, ...:
//! the benchmark of interpolants against the number of lights) to FILE,
//! its textures named by absolute path; with 2, the lights are
//! `scenes/museum.toml`'s own.

use std::fmt::Write;
use std::path::Path;

const W: f32 = 45.0;
const D: f32 = 30.0;
const H: f32 = 14.0;

struct Out {
    s: String,
    n: usize,
}

impl Out {
    fn obj(&mut self, name: &str, material: &str, body: &str) {
        self.n += 1;
        writeln!(self.s, "\n[[objects]]\nname = \"{name}\"\nmaterial = \"{material}\"\n{body}").unwrap();
    }
    fn cuboid(&mut self, name: &str, m: &str, min: [f32; 3], max: [f32; 3]) {
        self.obj(name, m, &format!("type = \"box\"\nmin = {}\nmax = {}", v(min), v(max)));
    }
    fn rotated_box(&mut self, name: &str, m: &str, c: [f32; 3], size: [f32; 3], rot: [f32; 3]) {
        self.obj(
            name,
            m,
            &format!("type = \"box\"\nsize = {}\ntransform = {{ rotate = {}, translate = {} }}", v(size), v(rot), v(c)),
        );
    }
    fn cyl(&mut self, name: &str, m: &str, base: [f32; 3], top: [f32; 3], r: f32) {
        self.obj(name, m, &format!("type = \"cylinder\"\nbase = {}\ntop = {}\nradius = {r}", v(base), v(top)));
    }
    fn cone(&mut self, name: &str, m: &str, base: [f32; 3], top: [f32; 3], r0: f32, r1: f32) {
        self.obj(
            name,
            m,
            &format!("type = \"cone\"\nbase = {}\ntop = {}\nbase_radius = {r0}\ntop_radius = {r1}", v(base), v(top)),
        );
    }
    fn sphere(&mut self, name: &str, m: &str, c: [f32; 3], r: f32) {
        self.obj(name, m, &format!("type = \"sphere\"\ncenter = {}\nradius = {r}", v(c)));
    }
}

fn v(p: [f32; 3]) -> String {
    format!("[{:.4}, {:.4}, {:.4}]", p[0], p[1], p[2])
}

/// A small deterministic generator for the paintings.
struct Lcg(u32);
impl Lcg {
    fn f(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(1664525).wrapping_add(1013904223);
        (self.0 >> 8) as f32 / (1u32 << 24) as f32
    }
}

/// An abstract "painting": soft colour fields with a few discs and bands.
fn painting(seed: u32, w: u32, h: u32) -> image::RgbImage {
    let mut r = Lcg(seed);
    let base = [r.f(), r.f(), r.f()];
    let discs: Vec<([f32; 2], f32, [f32; 3])> =
        (0..5).map(|_| ([r.f(), r.f()], 0.08 + 0.2 * r.f(), [r.f(), r.f(), r.f()])).collect();
    let band = r.f();
    image::RgbImage::from_fn(w, h, |x, y| {
        let (u, t) = (x as f32 / w as f32, y as f32 / h as f32);
        let mut c = [base[0] * (0.6 + 0.4 * t), base[1] * (0.7 + 0.3 * u), base[2] * (1.0 - 0.3 * t)];
        if (t - band).abs() < 0.06 {
            c = [0.9 - c[0] * 0.5, 0.85 - c[1] * 0.5, 0.8 - c[2] * 0.5];
        }
        for (p, rad, col) in &discs {
            let d = ((u - p[0]).powi(2) + (t - p[1]).powi(2) * (h as f32 / w as f32).powi(2)).sqrt();
            if d < *rad {
                let k = 1.0 - (d / rad).powi(4);
                for i in 0..3 {
                    c[i] = c[i] * (1.0 - k) + col[i] * k;
                }
            }
        }
        image::Rgb(c.map(|x| (x.clamp(0.0, 1.0) * 255.0) as u8))
    })
}

/// The ceiling lights: `n` of them, of total intensity 0.84, spread on a
/// grid over the room (two: the gallery's own pair).
fn lights(n: usize) -> String {
    let at: Vec<(f32, f32)> = match n {
        2 => vec![(14.0, 10.0), (31.0, 20.0)],
        _ => {
            // Columns along the room's length, rows across it.
            let cols = (1..=n).rev().find(|&c| n.is_multiple_of(c) && c * c <= 2 * n).unwrap_or(1);
            let rows = n / cols;
            (0..n)
                .map(|i| {
                    let (c, r) = (i % cols, i / cols);
                    (W * (c as f32 + 0.5) / cols as f32, D * (r as f32 + 0.5) / rows as f32)
                })
                .collect()
        }
    };
    let names = ["north", "south"];
    let mut out = String::new();
    for (i, (x, z)) in at.iter().enumerate() {
        let name = if n == 2 { names[i].to_string() } else { format!("light{i}") };
        let intensity = 0.84 / n as f32;
        writeln!(out, "[[lights]]\nname = \"{name}\"\nposition = [{x:.1}, 12.8, {z:.1}]\nintensity = {intensity}\n")
            .unwrap();
    }
    out.pop();
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    // Bounded (the benchmark goes to 8): a typo should not write a room
    // of a million lights.
    let n = match flag("--lights").map(|v| v.parse::<usize>()) {
        None => 2,
        Some(Ok(n)) if (1..=64).contains(&n) => n,
        _ => {
            eprintln!("museum: --lights takes a count from 1 to 64");
            std::process::exit(2);
        }
    };
    let out = flag("--out").map(std::path::PathBuf::from);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    std::fs::create_dir_all(dir.join("textures")).unwrap();
    let mut o = Out { s: String::new(), n: 0 };
    let paintings = 8;
    for i in 0..paintings {
        painting(1000 + i, 96, 72).save(dir.join(format!("textures/painting{i}.png"))).unwrap();
    }

    let what = if n == 2 { "Two ceiling lights".to_string() } else { format!("{n} ceiling lights") };
    let lights = lights(n);
    // The default scene names its textures beside it; another file, by
    // absolute path.
    let textures = match &out {
        None => "textures".to_string(),
        Some(_) => dir.join("textures").display().to_string(),
    };
    o.s.push_str(&format!(
        r#"# The museum: a gallery after the paper's Plate B, written by
# `cargo run --example museum` (do not edit by hand). Feet; the room is
# {W} × {D} ft and {H} ft high.

[camera]
eye = [43.5, 6.5, 13.0]
look_at = [8.0, 4.2, 16.5]
up = [0.0, 1.0, 0.0]
fov = 52
width = 1200
height = 900

[settings]
ambient = 0.07
background = 0.0
max_depth = 5

# {what}, as a gallery is lit from above.
{lights}
[textures.parquet]
kind = "checker"
scale = [30.0, 20.0]
a = [0.62, 0.42, 0.25]
b = [0.5, 0.32, 0.18]

[textures.wallpaper]
kind = "stripes"
scale = 40.0
a = [0.78, 0.72, 0.62]
b = [0.72, 0.64, 0.54]

[textures.wallpaper_short]
kind = "stripes"
scale = 27.0
a = [0.78, 0.72, 0.62]
b = [0.72, 0.64, 0.54]

[materials.floor]
texture = "parquet"
diffuse = 0.9
specular = 0.04
roughness = 0.25

[materials.wall]
texture = "wallpaper"
diffuse = 0.95

[materials.wall_short]
texture = "wallpaper_short"
diffuse = 0.95

[materials.ceiling]
diffuse = 0.8

[materials.plaster]
diffuse = [0.86, 0.84, 0.8]

[materials.marble]
diffuse = [0.8, 0.79, 0.76]
specular = 0.08
roughness = 0.08

[materials.dark_marble]
diffuse = [0.2, 0.22, 0.25]
specular = 0.1
roughness = 0.06

[materials.gold]
diffuse = [0.35, 0.25, 0.08]
specular = [0.3, 0.24, 0.1]
roughness = 0.15
reflect = [0.2, 0.16, 0.06]

[materials.wood]
diffuse = [0.36, 0.2, 0.1]
specular = 0.05
roughness = 0.2

[materials.bronze]
diffuse = [0.3, 0.17, 0.08]
specular = [0.25, 0.18, 0.1]
roughness = 0.1
reflect = [0.15, 0.1, 0.05]

[materials.mirror]
diffuse = 0.02
reflect = 0.9

[materials.velvet]
diffuse = [0.5, 0.05, 0.08]

[materials.steel]
diffuse = 0.25
specular = 0.3
roughness = 0.1
reflect = 0.25
"#
    ));
    for i in 0..paintings {
        writeln!(
            o.s,
            "\n[textures.painting{i}]\nkind = \"image\"\npath = \"{textures}/painting{i}.png\"\n\n[materials.painting{i}]\ntexture = \"painting{i}\"\ndiffuse = 0.9"
        )
        .unwrap();
    }

    // Shell: floor, ceiling, four walls (boxes, so they are convex solids).
    o.cuboid("floor", "floor", [0.0, -0.5, 0.0], [W, 0.0, D]);
    o.cuboid("ceiling", "ceiling", [0.0, H, 0.0], [W, H + 0.5, D]);
    o.cuboid("wall_north", "wall", [0.0, 0.0, D], [W, H, D + 0.5]);
    o.cuboid("wall_south", "wall", [0.0, 0.0, -0.5], [W, H, 0.0]);
    o.cuboid("wall_west", "wall_short", [-0.5, 0.0, 0.0], [0.0, H, D]);
    o.cuboid("wall_east", "wall_short", [W, 0.0, 0.0], [W + 0.5, H, D]);

    // Baseboards and a cornice band on every wall.
    o.cuboid("base_n", "wood", [0.0, 0.0, D - 0.12], [W, 0.5, D]);
    o.cuboid("base_s", "wood", [0.0, 0.0, 0.0], [W, 0.5, 0.12]);
    o.cuboid("base_w", "wood", [0.0, 0.0, 0.12], [0.12, 0.5, D - 0.12]);
    o.cuboid("base_e", "wood", [W - 0.12, 0.0, 0.12], [W, 0.5, D - 0.12]);
    o.cuboid("cornice_n", "plaster", [0.0, H - 0.6, D - 0.35], [W, H, D]);
    o.cuboid("cornice_s", "plaster", [0.0, H - 0.6, 0.0], [W, H, 0.35]);
    o.cuboid("cornice_w", "plaster", [0.0, H - 0.6, 0.35], [0.35, H, D - 0.35]);
    o.cuboid("cornice_e", "plaster", [W - 0.35, H - 0.6, 0.35], [W, H, D - 0.35]);
    // Dentils under the cornice, every 0.45 ft.
    let mut k = 0;
    let mut x = 0.6;
    while x < W - 0.5 {
        o.cuboid(&format!("dentil{k}"), "plaster", [x, H - 0.85, D - 0.5], [x + 0.25, H - 0.6, D - 0.35]);
        o.cuboid(&format!("dentil{}", k + 1), "plaster", [x, H - 0.85, 0.35], [x + 0.25, H - 0.6, 0.5]);
        k += 2;
        x += 0.45;
    }
    let mut z = 0.8;
    while z < D - 0.7 {
        o.cuboid(&format!("dentil{k}"), "plaster", [0.35, H - 0.85, z], [0.5, H - 0.6, z + 0.25]);
        o.cuboid(&format!("dentil{}", k + 1), "plaster", [W - 0.5, H - 0.85, z], [W - 0.35, H - 0.6, z + 0.25]);
        k += 2;
        z += 0.45;
    }
    // Ceiling coffers: a grid of beams.
    for i in 1..9 {
        let x = i as f32 * W / 9.0;
        o.cuboid(&format!("beam_x{i}"), "plaster", [x - 0.2, H - 0.7, 0.35], [x + 0.2, H, D - 0.35]);
    }
    for i in 1..6 {
        let z = i as f32 * D / 6.0;
        o.cuboid(&format!("beam_z{i}"), "plaster", [0.35, H - 0.7, z - 0.2], [W - 0.35, H, z + 0.2]);
    }
    // A rosette in every coffer: a disk, a boss, a drop and six petals.
    for i in 0..9 {
        for j in 0..6 {
            let (x, z) = ((i as f32 + 0.5) * W / 9.0, (j as f32 + 0.5) * D / 6.0);
            let n = format!("rosette{i}_{j}");
            o.obj(
                &format!("{n}_disk"),
                "gold",
                &format!("type = \"disk\"\ncenter = {}\nnormal = [0, -1, 0]\nradius = 0.8", v([x, H - 0.01, z])),
            );
            o.sphere(&format!("{n}_boss"), "gold", [x, H - 0.1, z], 0.25);
            o.cyl(&format!("{n}_drop"), "gold", [x, H - 0.35, z], [x, H - 0.1, z], 0.08);
            // Six petals around the boss.
            for p in 0..6 {
                let a = p as f32 / 6.0 * std::f32::consts::TAU;
                o.sphere(&format!("{n}_petal{p}"), "gold", [x + 0.5 * a.cos(), H - 0.08, z + 0.5 * a.sin()], 0.12);
            }
        }
    }

    // Paintings with gilt frames: six on the north wall, two on the west.
    let mut slots: Vec<([f32; 3], bool, f32, f32)> = Vec::new(); // centre, on_north, width, height
    for i in 0..6 {
        slots.push(([4.8 + i as f32 * 7.1, 6.2, D], true, 4.0 + (i % 2) as f32, 3.2 + (i % 3) as f32 * 0.4));
    }
    for z in [4.6, 25.4] {
        slots.push(([0.0, 6.0, z], false, 4.0, 3.2));
    }
    for (i, (c, north, w, h)) in slots.iter().enumerate() {
        let (w, h, f) = (*w, *h, 0.3);
        let m = format!("painting{i}");
        if *north {
            let z = c[2];
            o.cuboid(
                &format!("canvas{i}"),
                &m,
                [c[0] - w / 2.0, c[1] - h / 2.0, z - 0.12],
                [c[0] + w / 2.0, c[1] + h / 2.0, z],
            );
            let (x0, x1, y0, y1) = (c[0] - w / 2.0, c[0] + w / 2.0, c[1] - h / 2.0, c[1] + h / 2.0);
            o.cuboid(&format!("frame{i}_top"), "gold", [x0 - f, y1, z - 0.25], [x1 + f, y1 + f, z]);
            o.cuboid(&format!("frame{i}_bottom"), "gold", [x0 - f, y0 - f, z - 0.25], [x1 + f, y0, z]);
            o.cuboid(&format!("frame{i}_left"), "gold", [x0 - f, y0, z - 0.25], [x0, y1, z]);
            o.cuboid(&format!("frame{i}_right"), "gold", [x1, y0, z - 0.25], [x1 + f, y1, z]);
        } else {
            let x = 0.0;
            let (z0, z1, y0, y1) = (c[2] - w / 2.0, c[2] + w / 2.0, c[1] - h / 2.0, c[1] + h / 2.0);
            o.cuboid(&format!("canvas{i}"), &m, [x, y0, z0], [x + 0.12, y1, z1]);
            o.cuboid(&format!("frame{i}_top"), "gold", [x, y1, z0 - f], [x + 0.25, y1 + f, z1 + f]);
            o.cuboid(&format!("frame{i}_bottom"), "gold", [x, y0 - f, z0 - f], [x + 0.25, y0, z1 + f]);
            o.cuboid(&format!("frame{i}_left"), "gold", [x, y0, z0 - f], [x + 0.25, y1, z0]);
            o.cuboid(&format!("frame{i}_right"), "gold", [x, y0, z1], [x + 0.25, y1, z1 + f]);
        }
    }

    // The mirror on the west wall between its paintings, framed.
    let (mz0, mz1, my0, my1) = (10.0, 20.0, 1.5, 10.0);
    o.cuboid("mirror", "mirror", [0.0, my0, mz0], [0.15, my1, mz1]);
    o.cuboid("mirror_frame_top", "gold", [0.0, my1, mz0 - 0.4], [0.3, my1 + 0.4, mz1 + 0.4]);
    o.cuboid("mirror_frame_bottom", "gold", [0.0, my0 - 0.4, mz0 - 0.4], [0.3, my0, mz1 + 0.4]);
    o.cuboid("mirror_frame_left", "gold", [0.0, my0, mz0 - 0.4], [0.3, my1, mz0]);
    o.cuboid("mirror_frame_right", "gold", [0.0, my0, mz1], [0.3, my1, mz1 + 0.4]);

    // Columns: plinth, base torus (two short cylinders), a smooth shaft with
    // astragal rings, capital (a cone and an abacus).
    let cols: Vec<[f32; 2]> =
        (0..6).flat_map(|i| [[6.0 + i as f32 * 6.6, 5.0], [6.0 + i as f32 * 6.6, D - 5.0]]).collect();
    for (ci, c) in cols.iter().enumerate() {
        let (x, z) = (c[0], c[1]);
        o.cuboid(&format!("col{ci}_plinth"), "marble", [x - 0.9, 0.0, z - 0.9], [x + 0.9, 0.5, z + 0.9]);
        o.cyl(&format!("col{ci}_torus0"), "marble", [x, 0.5, z], [x, 0.8, z], 0.8);
        o.cyl(&format!("col{ci}_torus1"), "marble", [x, 0.8, z], [x, 1.0, z], 0.7);
        o.cyl(&format!("col{ci}_shaft"), "marble", [x, 1.0, z], [x, H - 1.6, z], 0.6);
        for (ri, y) in [1.4, 4.0, 8.0, H - 2.0].iter().enumerate() {
            o.cyl(&format!("col{ci}_ring{ri}"), "marble", [x, *y, z], [x, y + 0.15, z], 0.66);
        }
        o.cone(&format!("col{ci}_echinus"), "marble", [x, H - 1.6, z], [x, H - 1.2, z], 0.6, 0.85);
        o.cuboid(&format!("col{ci}_abacus"), "marble", [x - 0.95, H - 1.2, z - 0.95], [x + 0.95, H - 0.7, z + 0.95]);
    }

    // Benches: a wooden seat on two marble supports, with cushion.
    for b in 0..4 {
        let x = 9.0 + b as f32 * 9.0;
        let z = D / 2.0 + if b % 2 == 0 { 4.2 } else { -4.2 };
        o.cuboid(&format!("bench{b}_seat"), "wood", [x - 2.5, 1.3, z - 0.7], [x + 2.5, 1.5, z + 0.7]);
        o.cuboid(&format!("bench{b}_cushion"), "velvet", [x - 2.3, 1.5, z - 0.55], [x + 2.3, 1.65, z + 0.55]);
        for (s, dx) in [(0, -2.0), (1, 2.0)] {
            o.cuboid(
                &format!("bench{b}_support{s}"),
                "dark_marble",
                [x + dx - 0.25, 0.0, z - 0.6],
                [x + dx + 0.25, 1.3, z + 0.6],
            );
        }
    }

    // The sculpture: a plinth and a twisting tower of stacked convex pieces.
    let (sx, sz) = (W / 2.0, D / 2.0);
    o.cuboid("plinth", "dark_marble", [sx - 1.6, 0.0, sz - 1.6], [sx + 1.6, 1.2, sz + 1.6]);
    o.cyl("plinth_top", "marble", [sx, 1.2, sz], [sx, 1.4, sz], 1.5);
    let mut y = 1.4;
    for i in 0..48 {
        let t = i as f32 / 48.0;
        let r = 0.9 - 0.55 * t;
        let a = t * 3.0 * std::f32::consts::TAU;
        let (cx, cz) = (sx + 0.35 * a.cos() * (1.0 - t), sz + 0.35 * a.sin() * (1.0 - t));
        match i % 3 {
            0 => {
                o.rotated_box(
                    &format!("sculpt{i}"),
                    "bronze",
                    [cx, y + 0.12, cz],
                    [r * 1.4, 0.24, r * 1.4],
                    [0.0, i as f32 * 11.0, 0.0],
                );
                y += 0.24;
            }
            1 => {
                o.sphere(&format!("sculpt{i}"), "bronze", [cx, y + r * 0.3, cz], r * 0.3);
                y += r * 0.5;
            }
            _ => {
                o.cone(&format!("sculpt{i}"), "bronze", [cx, y, cz], [cx, y + 0.2, cz], r * 0.7, r * 0.4);
                y += 0.2;
            }
        }
    }
    o.sphere("sculpt_crown", "gold", [sx, y + 0.35, sz], 0.35);

    // Two smaller stacked pieces on low plinths either side: alternating
    // spheres and rotated slabs, a cairn of 40 stones each.
    for (si, ox, oz) in [(0, -11.0f32, 7.5f32), (1, 11.0, -7.5)] {
        let (cx, cz) = (sx + ox, sz + oz);
        o.cyl(&format!("cairn{si}_plinth"), "dark_marble", [cx, 0.0, cz], [cx, 0.9, cz], 1.1);
        let mut y = 0.9;
        for i in 0..40 {
            let t = i as f32 / 40.0;
            let r = 0.75 - 0.5 * t;
            let a = i as f32 * 2.4;
            let (px, pz) = (cx + 0.12 * a.cos(), cz + 0.12 * a.sin());
            if i % 2 == 0 {
                o.rotated_box(
                    &format!("cairn{si}_{i}"),
                    "marble",
                    [px, y + 0.07, pz],
                    [r * 1.5, 0.14, r],
                    [0.0, i as f32 * 23.0, 0.0],
                );
                y += 0.14;
            } else {
                o.sphere(&format!("cairn{si}_{i}"), "dark_marble", [px, y + r * 0.25, pz], r * 0.25);
                y += r * 0.4;
            }
        }
    }

    // Rope barrier: posts with finials around the sculpture.
    for p in 0..16 {
        let a = p as f32 / 16.0 * std::f32::consts::TAU;
        let (px, pz) = (sx + 3.4 * a.cos(), sz + 3.4 * a.sin());
        o.cyl(&format!("post{p}"), "steel", [px, 0.0, pz], [px, 2.6, pz], 0.07);
        o.cyl(&format!("post{p}_foot"), "steel", [px, 0.0, pz], [px, 0.08, pz], 0.3);
        o.sphere(&format!("post{p}_finial"), "steel", [px, 2.7, pz], 0.12);
    }

    // Pedestals with busts (sphere on cone on a column) along the south wall.
    for p in 0..5 {
        let x = 6.0 + p as f32 * 8.5;
        let z = 2.2;
        o.cuboid(&format!("pedestal{p}"), "marble", [x - 0.6, 0.0, z - 0.6], [x + 0.6, 3.2, z + 0.6]);
        o.cuboid(&format!("pedestal{p}_cap"), "marble", [x - 0.75, 3.2, z - 0.75], [x + 0.75, 3.4, z + 0.75]);
        o.cone(&format!("bust{p}_chest"), "bronze", [x, 3.4, z], [x, 4.2, z], 0.55, 0.25);
        o.cyl(&format!("bust{p}_neck"), "bronze", [x, 4.2, z], [x, 4.45, z], 0.16);
        o.sphere(&format!("bust{p}_head"), "bronze", [x, 4.75, z], 0.33);
    }

    let text = o.s;
    let path = out.unwrap_or_else(|| dir.join("museum.toml"));
    if let Err(e) = std::fs::write(&path, text) {
        eprintln!("museum: cannot write {}: {e}", path.display());
        std::process::exit(1);
    }
    println!("wrote {}: {} objects, {n} lights", path.display(), o.n);
}
