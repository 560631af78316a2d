//! The Neutral File Format of Haines' Standard Procedural Databases.
//!
//! Read as a stream of tokens, not lines: generators put `c` data on several
//! lines, write numbers in exponent form, and emit `b` before `v`.
//! Conventions (from the SPD documentation):
//! - `v` ... `angle` is the full field of view in degrees (square images).
//! - `l x y z [r g b]`: lights have no set intensity; each gets
//!   sqrt(n)/(2n) for n lights, as the SPD readme suggests.
//! - `f r g b Kd Ks Shine T ior`: Ks weights both the mirror ray and a
//!   highlight of Phong exponent Shine, mapped to Ward roughness
//!   α = 1/sqrt(2·Shine) (the two lobes agree near the peak); ior matters
//!   only where T > 0 (opaque materials often carry 0).
//! - `c`: an open cone or cylinder, no caps. `p`: a polygon, possibly
//!   concave. `pp`: a polygon with vertex normals (smooth shading); runs of
//!   `pp` with one material become one mesh.

use super::{Camera, Light, Material, Object, Scene, SceneError, Settings};
use crate::geometry::{Frustum, Mesh, Polygon, Primitive, Shape, Sphere, Triangle};
use glam::Vec3;
use std::path::Path;

type R<T> = Result<T, SceneError>;

struct Tokens<'a> {
    file: &'a Path,
    toks: Vec<(&'a str, usize, usize)>,
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str, file: &'a Path) -> Self {
        let mut toks = Vec::new();
        for (ln, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("");
            let mut col = 0;
            for part in line.split(|c: char| c.is_whitespace()) {
                if !part.is_empty() {
                    toks.push((part, ln + 1, col + 1));
                }
                col += part.len() + 1;
            }
        }
        Tokens { file, toks, pos: 0 }
    }
    fn err_at(&self, i: usize, msg: impl Into<String>) -> SceneError {
        let (line, column) = self.toks.get(i).or(self.toks.last()).map_or((0, 0), |t| (t.1, t.2));
        SceneError { file: self.file.to_path_buf(), line, column, message: msg.into() }
    }
    fn next(&mut self, what: &str) -> R<&'a str> {
        match self.toks.get(self.pos) {
            Some(t) => {
                self.pos += 1;
                Ok(t.0)
            }
            None => Err(self.err_at(self.pos, format!("unexpected end of file: expected {what}"))),
        }
    }
    fn peek(&self) -> Option<&'a str> {
        self.toks.get(self.pos).map(|t| t.0)
    }
    fn num(&mut self, what: &str) -> R<f32> {
        let i = self.pos;
        let s = self.next(what)?;
        match s.parse::<f32>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(self.err_at(i, format!("expected {what} (a finite number), found `{s}`"))),
        }
    }
    fn vec3(&mut self, what: &str) -> R<Vec3> {
        Ok(Vec3::new(self.num(what)?, self.num(what)?, self.num(what)?))
    }
    fn count(&mut self, what: &str) -> R<usize> {
        let i = self.pos;
        let s = self.next(what)?;
        s.parse::<usize>().map_err(|_| self.err_at(i, format!("expected {what} (a count), found `{s}`")))
    }
    fn keyword(&mut self, kw: &str) -> R<()> {
        let i = self.pos;
        let s = self.next(kw)?;
        if s == kw { Ok(()) } else { Err(self.err_at(i, format!("expected `{kw}`, found `{s}`"))) }
    }
    fn peek_is_number(&self) -> bool {
        self.peek().is_some_and(|s| s.parse::<f32>().is_ok())
    }
}

pub(super) fn parse(text: &str, file: &Path) -> R<Scene> {
    let mut t = Tokens::new(text, file);
    let mut camera = None;
    let mut settings = Settings { ambient: Vec3::ZERO, ..Settings::default() };
    let mut lights: Vec<(Vec3, Option<Vec3>, usize)> = Vec::new();
    let mut materials: Vec<Material> = Vec::new();
    let mut objects: Vec<(Primitive, usize, usize)> = Vec::new(); // prim, material, token
    let mut patch: Vec<Triangle> = Vec::new();
    let mut patch_start = 0;

    let flush = |patch: &mut Vec<Triangle>, objects: &mut Vec<(Primitive, usize, usize)>, mat: usize, at: usize| {
        if !patch.is_empty() {
            let mesh = Mesh { triangles: std::mem::take(patch) };
            objects.push((Primitive::new(Shape::Mesh(mesh), None), mat, at));
        }
    };

    while let Some(word) = t.peek() {
        let at = t.pos;
        t.pos += 1;
        if word != "pp" {
            flush(&mut patch, &mut objects, materials.len().saturating_sub(1), patch_start);
        }
        let need_material = |t: &Tokens, materials: &Vec<Material>| {
            if materials.is_empty() {
                Err(t.err_at(at, format!("`{word}` before any `f` material")))
            } else {
                Ok(materials.len() - 1)
            }
        };
        match word {
            "v" => {
                t.keyword("from")?;
                let eye = t.vec3("from x y z")?;
                t.keyword("at")?;
                let look_at = t.vec3("at x y z")?;
                t.keyword("up")?;
                let up = t.vec3("up x y z")?;
                t.keyword("angle")?;
                let ai = t.pos;
                let fov = t.num("angle")?;
                if !(fov > 0.0 && fov < 180.0) {
                    return Err(t.err_at(ai, format!("angle must be in (0, 180) degrees, got {fov}")));
                }
                t.keyword("hither")?;
                t.num("hither")?;
                t.keyword("resolution")?;
                let ri = t.pos;
                let (w, h) = (t.count("x resolution")?, t.count("y resolution")?);
                let side = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
                let cam = Camera { eye, look_at, up, fov, width: side(w), height: side(h) };
                super::check_image_size(cam.width, cam.height).map_err(|e| t.err_at(ri, e))?;
                cam.check().map_err(|e| t.err_at(at, format!("view: {e}")))?;
                camera = Some(cam);
            }
            "b" => settings.background = t.vec3("background r g b")?.max(Vec3::ZERO),
            "l" => {
                let li = t.pos;
                let p = t.vec3("light x y z")?;
                let c = if t.peek_is_number() { Some(t.vec3("light r g b")?.max(Vec3::ZERO)) } else { None };
                lights.push((p, c, li));
            }
            "f" => {
                let unit = |t: &mut Tokens, what: &str| {
                    let i = t.pos;
                    let x = t.num(what)?;
                    if (0.0..=1.0).contains(&x) {
                        Ok(x)
                    } else {
                        Err(t.err_at(i, format!("{what} must be in [0, 1], got {x}")))
                    }
                };
                let color = Vec3::new(unit(&mut t, "f red")?, unit(&mut t, "f green")?, unit(&mut t, "f blue")?);
                let kd = unit(&mut t, "Kd")?;
                let ks = unit(&mut t, "Ks")?;
                let shine = t.num("Shine")?.max(0.0);
                let tr = unit(&mut t, "T")?;
                let ior = t.num("index of refraction")?;
                let m = Material {
                    name: format!("f{}", materials.len()),
                    diffuse: color * kd,
                    specular: Vec3::splat(ks),
                    roughness: (1.0 / (2.0 * shine.max(0.5)).sqrt()).clamp(0.01, 1.0),
                    reflect: Vec3::splat(ks),
                    transmit: Vec3::splat(tr),
                    ior: if tr > 0.0 && ior >= 1.0 { ior } else { 1.0 },
                    texture: None,
                };
                m.check_ranges().map_err(|e| t.err_at(at, format!("material: {e}")))?;
                materials.push(m);
            }
            "s" => {
                let m = need_material(&t, &materials)?;
                let center = t.vec3("sphere centre")?;
                let ri = t.pos;
                let radius = t.num("sphere radius")?;
                if radius <= 0.0 {
                    return Err(t.err_at(ri, format!("sphere radius must be positive, got {radius}")));
                }
                objects.push((Primitive::new(Shape::Sphere(Sphere { center, radius }), None), m, at));
            }
            "c" => {
                let m = need_material(&t, &materials)?;
                let base = t.vec3("cone base")?;
                let r0i = t.pos;
                let r0 = t.num("cone base radius")?;
                let apex = t.vec3("cone apex")?;
                let r1 = t.num("cone apex radius")?;
                if r0 < 0.0 || r1 < 0.0 || (r0 == 0.0 && r1 == 0.0) {
                    return Err(
                        t.err_at(r0i, format!("cone radii must be non-negative and not both zero, got {r0} and {r1}"))
                    );
                }
                let f = Frustum::new(base, r0, apex, r1, false)
                    .ok_or_else(|| t.err_at(at, "cone base and apex coincide"))?;
                objects.push((Primitive::new(Shape::Frustum(f), None), m, at));
            }
            "p" => {
                let m = need_material(&t, &materials)?;
                let n = t.count("vertex count")?;
                if n < 3 {
                    return Err(t.err_at(at, format!("a polygon needs at least 3 vertices, got {n}")));
                }
                let vs = (0..n).map(|_| t.vec3("polygon vertex")).collect::<R<Vec<_>>>()?;
                // Degenerate polygons occur in generated files: skip, don't fail.
                if let Some(p) = Polygon::new(vs) {
                    objects.push((Primitive::new(Shape::Polygon(p), None), m, at));
                }
            }
            "pp" => {
                let m = need_material(&t, &materials)?;
                let _ = m;
                if patch.is_empty() {
                    patch_start = at;
                }
                let n = t.count("vertex count")?;
                // The count is the file's word: reserve no more than the
                // tokens left could fill (6 a vertex).
                let mut vs = Vec::with_capacity(n.min((t.toks.len() - t.pos) / 6));
                for _ in 0..n {
                    let p = t.vec3("patch vertex")?;
                    let nn = t.vec3("patch normal")?;
                    vs.push((p, nn.normalize_or_zero()));
                }
                if n < 3 {
                    return Err(t.err_at(at, format!("a patch needs at least 3 vertices, got {n}")));
                }
                for i in 1..n - 1 {
                    let tri = Triangle {
                        p: [vs[0].0, vs[i].0, vs[i + 1].0],
                        n: Some([vs[0].1, vs[i].1, vs[i + 1].1]),
                        uv: None,
                    };
                    patch.push(tri);
                }
            }
            other => {
                return Err(
                    t.err_at(at, format!("unknown NFF entity `{other}` (expected v, b, l, f, c, s, p, pp or #)"))
                );
            }
        }
    }
    flush(&mut patch, &mut objects, materials.len().saturating_sub(1), patch_start);

    let camera = camera.ok_or_else(|| SceneError {
        file: file.to_path_buf(),
        line: 0,
        column: 0,
        message: "no `v` viewpoint in the file".into(),
    })?;
    let mut scene = Scene::new(file.to_path_buf(), camera, settings);
    let n = lights.len().max(1) as f32;
    let intensity = n.sqrt() / (2.0 * n);
    for (i, (p, c, at)) in lights.into_iter().enumerate() {
        let light = Light {
            name: format!("l{i}"),
            position: p,
            color: c.unwrap_or(Vec3::ONE),
            intensity,
            attenuation: [1.0, 0.0, 0.0],
        };
        light.check().map_err(|e| t.err_at(at, e))?;
        scene.lights.push(light);
    }
    scene.materials = materials;
    for (i, (prim, material, at)) in objects.into_iter().enumerate() {
        let name = format!("{}{i}", prim.kind());
        // Generated names are unique: only the limits can refuse it.
        scene.add_object(Object { name, prim, material }).map_err(|e| t.err_at(at, e))?;
    }
    Ok(scene)
}
