//! retrace's TOML scene format. Parsed with the `toml` crate's span-keeping
//! tables so that every error — syntax, type, range, unknown key, dangling
//! reference — names the file, line and column of the offending value.
//! The format is documented in `scenes/README.md`.

use super::{Camera, Light, Material, Object, Scene, SceneError, Settings, Texture, line_col};
use crate::geometry::{Csg, CsgOp, Cuboid, Disk, Frustum, Mesh, Polygon, Primitive, Shape, Sphere, Triangle};
use crate::math::Xform;
use glam::{Affine3A, EulerRot, Quat, Vec2, Vec3};
use std::cell::RefCell;
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

type R<T> = Result<T, SceneError>;

pub(super) struct Ctx<'a> {
    pub text: &'a str,
    pub file: &'a Path,
}

impl Ctx<'_> {
    pub(super) fn err(&self, span: Range<usize>, message: impl Into<String>) -> SceneError {
        let (line, column) = line_col(self.text, span.start);
        SceneError { file: self.file.to_path_buf(), line, column, message: message.into() }
    }
}

/// A table being read: remembers which keys were used so that leftovers
/// (typos) are reported.
pub(super) struct Table<'a, 'i> {
    pub ctx: &'a Ctx<'a>,
    pub table: &'a DeTable<'i>,
    pub span: Range<usize>,
    pub what: String,
    used: RefCell<Vec<&'a str>>,
}

pub(super) fn kind(v: &DeValue) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a datetime",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

impl<'a, 'i> Table<'a, 'i> {
    pub(super) fn new(ctx: &'a Ctx<'a>, table: &'a DeTable<'i>, span: Range<usize>, what: String) -> Self {
        Table { ctx, table, span, what, used: RefCell::new(Vec::new()) }
    }

    pub(super) fn get(&self, key: &'a str) -> Option<&'a Spanned<DeValue<'i>>> {
        self.used.borrow_mut().push(key);
        self.table.get(key)
    }

    pub(super) fn err(&self, span: Range<usize>, msg: impl Into<String>) -> SceneError {
        self.ctx.err(span, msg)
    }

    pub(super) fn missing(&self, key: &str) -> SceneError {
        self.err(self.span.clone(), format!("{}: missing `{key}`", self.what))
    }

    pub(super) fn number(&self, key: &str, v: &Spanned<DeValue>) -> R<f32> {
        let x = match v.get_ref() {
            DeValue::Integer(i) => {
                i64::from_str_radix(i.as_str().replace('_', "").as_str(), i.radix()).ok().map(|x| x as f64)
            }
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            other => {
                return Err(
                    self.err(v.span(), format!("{}: `{key}` must be a number, found {}", self.what, kind(other)))
                );
            }
        };
        match x {
            Some(x) if x.is_finite() && x.abs() <= f32::MAX as f64 => Ok(x as f32),
            _ => Err(self.err(v.span(), format!("{}: `{key}` must be a finite number", self.what))),
        }
    }

    /// A number that must satisfy `ok`, described by `rule` in the error.
    pub(super) fn f32_checked(
        &self,
        key: &'a str,
        default: Option<f32>,
        rule: &str,
        ok: impl Fn(f32) -> bool,
    ) -> R<f32> {
        match self.get(key) {
            Some(v) => {
                let x = self.number(key, v)?;
                if ok(x) {
                    Ok(x)
                } else {
                    Err(self.err(v.span(), format!("{}: `{key}` must be {rule}, got {x}", self.what)))
                }
            }
            None => default.ok_or_else(|| self.missing(key)),
        }
    }

    pub(super) fn positive(&self, key: &'a str, default: Option<f32>) -> R<f32> {
        self.f32_checked(key, default, "positive", |x| x > 0.0)
    }

    pub(super) fn vec3_value(&self, key: &str, v: &Spanned<DeValue>) -> R<Vec3> {
        match v.get_ref() {
            DeValue::Array(a) if a.len() == 3 => {
                let c: Vec<f32> = a.iter().map(|x| self.number(key, x)).collect::<R<_>>()?;
                Ok(Vec3::new(c[0], c[1], c[2]))
            }
            other => Err(self
                .err(v.span(), format!("{}: `{key}` must be an array of 3 numbers, found {}", self.what, kind(other)))),
        }
    }

    pub(super) fn vec3(&self, key: &'a str) -> R<Option<Vec3>> {
        self.get(key).map(|v| self.vec3_value(key, v)).transpose()
    }

    pub(super) fn req_vec3(&self, key: &'a str) -> R<Vec3> {
        self.vec3(key)?.ok_or_else(|| self.missing(key))
    }

    /// A direction: a vec3 that is not (nearly) zero.
    pub(super) fn direction(&self, key: &'a str, default: Option<Vec3>) -> R<Vec3> {
        match self.get(key) {
            Some(v) => {
                let d = self.vec3_value(key, v)?;
                if d.length() > 1e-12 {
                    Ok(d)
                } else {
                    Err(self.err(v.span(), format!("{}: `{key}` must not be a zero-length vector", self.what)))
                }
            }
            None => default.ok_or_else(|| self.missing(key)),
        }
    }

    /// A colour: three non-negative numbers, or one for grey.
    pub(super) fn color(&self, key: &'a str, default: Vec3) -> R<Vec3> {
        let Some(v) = self.get(key) else { return Ok(default) };
        let c = match v.get_ref() {
            DeValue::Array(_) => self.vec3_value(key, v)?,
            _ => Vec3::splat(self.number(key, v)?),
        };
        if c.min_element() < 0.0 {
            return Err(self.err(v.span(), format!("{}: `{key}` must not be negative", self.what)));
        }
        Ok(c)
    }

    pub(super) fn string(&self, key: &'a str) -> R<Option<(&'a str, Range<usize>)>> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => match v.get_ref() {
                DeValue::String(s) => Ok(Some((s.as_ref(), v.span()))),
                other => {
                    Err(self.err(v.span(), format!("{}: `{key}` must be a string, found {}", self.what, kind(other))))
                }
            },
        }
    }

    pub(super) fn bool_or(&self, key: &'a str, default: bool) -> R<bool> {
        match self.get(key) {
            None => Ok(default),
            Some(v) => {
                match v.get_ref() {
                    DeValue::Boolean(b) => Ok(*b),
                    other => Err(self
                        .err(v.span(), format!("{}: `{key}` must be true or false, found {}", self.what, kind(other)))),
                }
            }
        }
    }

    pub(super) fn u32_in(&self, key: &'a str, default: u32, lo: u32, hi: u32) -> R<u32> {
        match self.get(key) {
            None => Ok(default),
            Some(v) => match v.get_ref() {
                DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                    Ok(x) if (lo as i64..=hi as i64).contains(&x) => Ok(x as u32),
                    _ => Err(self.err(v.span(), format!("{}: `{key}` must be an integer in {lo}..={hi}", self.what))),
                },
                other => {
                    Err(self.err(v.span(), format!("{}: `{key}` must be an integer, found {}", self.what, kind(other))))
                }
            },
        }
    }

    pub(super) fn subtable(&self, key: &'a str) -> R<Option<Table<'a, 'i>>> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => match v.get_ref() {
                DeValue::Table(t) => Ok(Some(Table::new(self.ctx, t, v.span(), format!("{}.{key}", self.what)))),
                other => {
                    Err(self.err(v.span(), format!("{}: `{key}` must be a table, found {}", self.what, kind(other))))
                }
            },
        }
    }

    /// Entries of a table of tables (`[materials.NAME]`).
    pub(super) fn named_tables(&self, key: &'a str) -> R<Vec<(&'a str, Table<'a, 'i>)>> {
        let Some(t) = self.subtable(key)? else { return Ok(Vec::new()) };
        t.table
            .iter()
            .map(|(k, v)| match v.get_ref() {
                DeValue::Table(inner) => {
                    Ok((k.get_ref().as_ref(), Table::new(self.ctx, inner, v.span(), format!("{key}.{}", k.get_ref()))))
                }
                other => {
                    Err(self.err(v.span(), format!("{key}.{}: must be a table, found {}", k.get_ref(), kind(other))))
                }
            })
            .collect()
    }

    /// An array of tables (`[[objects]]` or `children = [{...}]`).
    pub(super) fn tables(&self, key: &'a str) -> R<Vec<Table<'a, 'i>>> {
        let Some(v) = self.get(key) else { return Ok(Vec::new()) };
        let DeValue::Array(a) = v.get_ref() else {
            return Err(self.err(
                v.span(),
                format!("{}: `{key}` must be an array of tables, found {}", self.what, kind(v.get_ref())),
            ));
        };
        a.iter()
            .enumerate()
            .map(|(i, e)| match e.get_ref() {
                DeValue::Table(t) => Ok(Table::new(self.ctx, t, e.span(), format!("{key}[{i}]"))),
                other => Err(self.err(e.span(), format!("{key}[{i}] must be a table, found {}", kind(other)))),
            })
            .collect()
    }

    /// Reports the first key that nothing read.
    pub(super) fn finish(&self) -> R<()> {
        let used = self.used.borrow();
        for (k, v) in self.table.iter() {
            if !used.contains(&k.get_ref().as_ref()) {
                let mut known: Vec<&str> = used.clone();
                known.sort();
                known.dedup();
                return Err(self.err(
                    k.span().start..v.span().end,
                    format!("{}: unknown key `{}` (expected one of: {})", self.what, k.get_ref(), known.join(", ")),
                ));
            }
        }
        Ok(())
    }
}

/// Names a scene's objects can refer to: its materials and textures.
#[derive(Clone, Debug, Default)]
pub(super) struct Names {
    pub materials: HashMap<String, usize>,
    pub textures: HashMap<String, usize>,
}

impl Names {
    pub(super) fn of(scene: &Scene) -> Self {
        Names {
            materials: scene.materials.iter().enumerate().map(|(i, m)| (m.name.clone(), i)).collect(),
            textures: scene.texture_names.iter().enumerate().map(|(i, n)| (n.clone(), i)).collect(),
        }
    }
}

/// Parses TOML text into its span-keeping root table.
pub(super) fn root<'i>(ctx: &Ctx, text: &'i str) -> R<Spanned<DeTable<'i>>> {
    DeTable::parse(text).map_err(|e| {
        let msg = e.message().trim().to_string();
        match e.span() {
            Some(s) => ctx.err(s, format!("TOML syntax: {msg}")),
            None => {
                SceneError { file: ctx.file.to_path_buf(), line: 0, column: 0, message: format!("TOML syntax: {msg}") }
            }
        }
    })
}

pub(super) fn parse(text: &str, file: &Path) -> R<Scene> {
    let ctx = Ctx { text, file };
    let root = root(&ctx, text)?;
    let top = Table::new(&ctx, root.get_ref(), root.span(), "scene".into());
    let dir = file.parent().unwrap_or(Path::new("."));

    let camera = match top.subtable("camera")? {
        Some(t) => read_camera(&t)?,
        None => return Err(top.missing("camera")),
    };
    let settings = match top.subtable("settings")? {
        Some(t) => read_settings(&t)?,
        None => Settings::default(),
    };
    let mut scene = Scene::new(file.to_path_buf(), camera, settings);
    let mut names = Names::default();
    for (name, t) in top.named_tables("textures")? {
        names.textures.insert(name.to_string(), scene.textures.len());
        scene.texture_names.push(name.to_string());
        scene.textures.push(read_texture(&t, dir)?);
    }
    read_materials(&top, &mut scene, &mut names)?;
    for (i, t) in top.tables("lights")?.iter().enumerate() {
        scene.lights.push(read_light(i, t)?);
    }
    for (i, t) in top.tables("objects")?.iter().enumerate() {
        let obj = read_object(t, i, dir, &mut scene, &names)?;
        let span = t.span.clone();
        scene.add_object(obj).map_err(|e| t.err(span, format!("objects[{i}]: {e}")))?;
    }
    top.finish()?;
    Ok(scene)
}

/// Reads `[materials.NAME]` tables into the scene (a name already there is
/// an error: edits may add materials, not redefine them).
pub(super) fn read_materials(top: &Table, scene: &mut Scene, names: &mut Names) -> R<()> {
    for (name, t) in top.named_tables("materials")? {
        if names.materials.contains_key(name) {
            return Err(t.err(t.span.clone(), format!("a material named `{name}` already exists")));
        }
        names.materials.insert(name.to_string(), scene.materials.len());
        scene.materials.push(read_material(name, &t, &names.textures)?);
    }
    Ok(())
}

/// One `[[objects]]` table: its primitive, material and name (the default
/// name is the type and the index, as the scene file numbers objects).
pub(super) fn read_object(t: &Table, i: usize, dir: &Path, scene: &mut Scene, names: &Names) -> R<Object> {
    let material = match t.string("material")? {
        Some((m, span)) => *names.materials.get(m).ok_or_else(|| {
            t.err(span, format!("{}: unknown material `{m}` (define it under [materials.{m}])", t.what))
        })?,
        None => default_material(scene),
    };
    let prim = read_primitive(t, dir)?;
    let name = match t.string("name")? {
        Some(("", span)) => return Err(t.err(span, format!("{}: `name` must not be empty", t.what))),
        Some((n, _)) => n.to_string(),
        None => format!("{}{i}", prim.kind()),
    };
    t.finish()?;
    Ok(Object { name, prim, material })
}

/// The grey matte of objects that name no material, added once.
fn default_material(scene: &mut Scene) -> usize {
    if let Some(i) = scene.materials.iter().position(|m| m.name == DEFAULT_MATERIAL) {
        return i;
    }
    scene.materials.push(Material::matte(DEFAULT_MATERIAL, Vec3::splat(0.7)));
    scene.materials.len() - 1
}

/// The name of the material of objects that give none.
pub(super) const DEFAULT_MATERIAL: &str = "<default>";

fn read_camera(t: &Table) -> R<Camera> {
    let eye = t.req_vec3("eye")?;
    let look_at = t.req_vec3("look_at")?;
    let up = t.direction("up", Some(Vec3::Y))?;
    let fov = t.f32_checked("fov", Some(45.0), "in (0, 180) degrees", |x| x > 0.0 && x < 180.0)?;
    let width = t.u32_in("width", 640, 1, super::MAX_IMAGE_SIDE)?;
    let height = t.u32_in("height", 480, 1, super::MAX_IMAGE_SIDE)?;
    t.finish()?;
    let camera = Camera { eye, look_at, up, fov, width, height };
    camera.check().map_err(|m| t.err(t.span.clone(), m))?;
    Ok(camera)
}

fn read_settings(t: &Table) -> R<Settings> {
    let d = Settings::default();
    let s = Settings {
        ambient: t.color("ambient", d.ambient)?,
        background: t.color("background", d.background)?,
        max_depth: t.u32_in("max_depth", d.max_depth, 0, 64)?,
        min_weight: t.f32_checked("min_weight", Some(d.min_weight), "in [0, 1)", |x| (0.0..1.0).contains(&x))?,
        exposure: t.positive("exposure", Some(d.exposure))?,
    };
    t.finish()?;
    Ok(s)
}

fn read_light(i: usize, t: &Table) -> R<Light> {
    let position = t.req_vec3("position")?;
    let intensity = t.f32_checked("intensity", Some(1.0), "non-negative", |x| x >= 0.0)?;
    let color = t.color("color", Vec3::ONE)?;
    let attenuation = match t.get("attenuation") {
        None => [1.0, 0.0, 0.0],
        Some(v) => {
            let a = t.vec3_value("attenuation", v)?;
            if a.min_element() < 0.0 || a.max_element() <= 0.0 {
                return Err(t.err(
                    v.span(),
                    "lights: `attenuation` = [constant, linear, quadratic] must be non-negative and not all zero",
                ));
            }
            a.to_array()
        }
    };
    let name = t.string("name")?.map_or(format!("light{i}"), |(n, _)| n.to_string());
    t.finish()?;
    let light = Light { name, position, color, intensity, attenuation };
    light.check().map_err(|m| t.err(t.span.clone(), format!("lights[{i}]: {m}")))?;
    Ok(light)
}

fn read_texture(t: &Table, dir: &Path) -> R<Texture> {
    let (kind, span) = t.string("kind")?.ok_or_else(|| t.missing("kind"))?;
    let tex = match kind {
        "checker" => {
            let scale = match t.get("scale") {
                Some(v) => match v.get_ref() {
                    DeValue::Array(a) if a.len() == 2 => {
                        let (u, w) = (t.number("scale", &a[0])?, t.number("scale", &a[1])?);
                        if u <= 0.0 || w <= 0.0 {
                            return Err(t.err(v.span(), format!("{}: `scale` must be positive", t.what)));
                        }
                        Vec2::new(u, w)
                    }
                    DeValue::Array(_) => {
                        return Err(t.err(v.span(), format!("{}: `scale` must be a number or [u, v]", t.what)));
                    }
                    _ => Vec2::splat(t.positive("scale", None)?),
                },
                None => Vec2::splat(8.0),
            };
            Texture::Checker { a: t.color("a", Vec3::splat(0.9))?, b: t.color("b", Vec3::splat(0.1))?, scale }
        }
        "stripes" => Texture::Stripes {
            a: t.color("a", Vec3::splat(0.9))?,
            b: t.color("b", Vec3::splat(0.1))?,
            scale: t.positive("scale", Some(8.0))?,
        },
        "image" => {
            let (p, pspan) = t.string("path")?.ok_or_else(|| t.missing("path"))?;
            let path = dir.join(p);
            let img = crate::io::read_image(&path).map_err(|e| t.err(pspan, format!("{}: {e}", t.what)))?;
            let scale = t.positive("scale", Some(1.0))?;
            Texture::image(path, img.width, img.height, img.linear_rgb().into(), Vec2::splat(scale))
        }
        other => {
            return Err(t.err(span, format!("{}: unknown texture kind `{other}` (checker, stripes, image)", t.what)));
        }
    };
    t.finish()?;
    Ok(tex)
}

pub(super) fn read_material(name: &str, t: &Table, textures: &HashMap<String, usize>) -> R<Material> {
    let texture = match t.string("texture")? {
        Some((tn, span)) => Some(*textures.get(tn).ok_or_else(|| {
            t.err(span, format!("{}: unknown texture `{tn}` (define it under [textures.{tn}])", t.what))
        })?),
        None => None,
    };
    let diffuse = t.color("diffuse", if texture.is_some() { Vec3::ONE } else { Vec3::splat(0.7) })?;
    let m = Material {
        name: name.to_string(),
        diffuse,
        specular: t.color("specular", Vec3::ZERO)?,
        roughness: t.f32_checked("roughness", Some(0.2), "in (0, 1]", |x| x > 0.0 && x <= 1.0)?,
        reflect: t.color("reflect", Vec3::ZERO)?,
        transmit: t.color("transmit", Vec3::ZERO)?,
        ior: t.f32_checked("ior", Some(1.0), &format!("in [1, {}]", super::MAX_IOR), |x| {
            (1.0..=super::MAX_IOR).contains(&x)
        })?,
        texture,
    };
    m.check().map_err(|e| t.err(t.span.clone(), format!("{}: {e}", t.what)))?;
    t.finish()?;
    Ok(m)
}

/// `transform = { translate, rotate, scale }` (scale, then rotate x→y→z,
/// then translate) or `transform = { matrix = [12 numbers] }` (the rows of
/// a 3×4 affine matrix, as an edited scene is written back).
pub(super) fn read_transform(t: &Table) -> R<Option<Xform>> {
    let Some(x) = t.subtable("transform")? else { return Ok(None) };
    let m = if let Some(v) = x.get("matrix") {
        let DeValue::Array(a) = v.get_ref() else {
            return Err(x.err(v.span(), format!("{}: `matrix` must be an array of 12 numbers", x.what)));
        };
        if a.len() != 12 {
            return Err(x.err(v.span(), format!("{}: `matrix` must be an array of 12 numbers", x.what)));
        }
        let e: Vec<f32> = a.iter().map(|n| x.number("matrix", n)).collect::<R<_>>()?;
        Affine3A::from_mat3_translation(
            glam::Mat3::from_cols(
                Vec3::new(e[0], e[4], e[8]),
                Vec3::new(e[1], e[5], e[9]),
                Vec3::new(e[2], e[6], e[10]),
            ),
            Vec3::new(e[3], e[7], e[11]),
        )
    } else {
        let translate = x.vec3("translate")?.unwrap_or(Vec3::ZERO);
        let rotate = x.vec3("rotate")?.unwrap_or(Vec3::ZERO);
        let scale = match x.get("scale") {
            None => Vec3::ONE,
            Some(v) => {
                let s = match v.get_ref() {
                    DeValue::Array(_) => x.vec3_value("scale", v)?,
                    _ => Vec3::splat(x.number("scale", v)?),
                };
                if s.abs().min_element() < 1e-12 {
                    return Err(x.err(v.span(), format!("{}: `scale` must not be zero", x.what)));
                }
                s
            }
        };
        euler_transform(translate, rotate, scale)
    };
    x.finish()?;
    let det = m.matrix3.determinant();
    Xform::new(m).map(Some).ok_or_else(|| {
        let why = if det.is_finite() { "singular" } else { "too large: its determinant overflows" };
        x.err(x.span.clone(), format!("transform is {why} (determinant {det:e})"))
    })
}

/// Scale, then rotate about x, y and z in turn (degrees), then translate.
pub(super) fn euler_transform(translate: Vec3, rotate: Vec3, scale: Vec3) -> Affine3A {
    let r = Quat::from_euler(EulerRot::ZYX, rotate.z.to_radians(), rotate.y.to_radians(), rotate.x.to_radians());
    Affine3A::from_scale_rotation_translation(scale, r, translate)
}

fn read_primitive(t: &Table, dir: &Path) -> R<Primitive> {
    let (ty, span) = t.string("type")?.ok_or_else(|| t.missing("type"))?;
    let what = &t.what;
    let xform = read_transform(t)?;
    let bad = |m: &str| t.err(t.span.clone(), format!("{what}: {m}"));
    let shape = match ty {
        "sphere" => Shape::Sphere(Sphere {
            center: t.vec3("center")?.unwrap_or(Vec3::ZERO),
            radius: t.positive("radius", None)?,
        }),
        "box" => {
            let (min, max) = match (t.vec3("min")?, t.vec3("max")?) {
                (Some(a), Some(b)) => (a, b),
                (None, None) => {
                    let c = t.vec3("center")?.unwrap_or(Vec3::ZERO);
                    let s = t.req_vec3("size")?;
                    (c - s * 0.5, c + s * 0.5)
                }
                _ => return Err(bad("a box needs both `min` and `max`, or `center` and `size`")),
            };
            if min.cmpge(max).any() {
                return Err(bad("box `min` must be below `max` on every axis (size must be positive)"));
            }
            Shape::Cuboid(Cuboid { min, max })
        }
        "cylinder" | "cone" => {
            let base = t.req_vec3("base")?;
            let top = t.req_vec3("top")?;
            let (r0, r1) = if ty == "cylinder" {
                let r = t.positive("radius", None)?;
                (r, r)
            } else {
                let nonneg = |x: f32| x >= 0.0;
                (
                    t.f32_checked("base_radius", None, "non-negative", nonneg)?,
                    t.f32_checked("top_radius", Some(0.0), "non-negative", nonneg)?,
                )
            };
            if r0 == 0.0 && r1 == 0.0 {
                return Err(bad("a cone needs a positive radius at one end at least"));
            }
            let capped = t.bool_or("capped", true)?;
            Shape::Frustum(Frustum::new(base, r0, top, r1, capped).ok_or_else(|| bad("`base` and `top` must differ"))?)
        }
        "disk" => {
            let center = t.vec3("center")?.unwrap_or(Vec3::ZERO);
            let normal = t.direction("normal", Some(Vec3::Y))?;
            let radius = t.positive("radius", None)?;
            Shape::Disk(Disk::new(center, normal, radius).ok_or_else(|| bad("bad disk normal"))?)
        }
        "polygon" => {
            let Some(v) = t.get("vertices") else { return Err(t.missing("vertices")) };
            let DeValue::Array(a) = v.get_ref() else {
                return Err(t.err(v.span(), format!("{what}: `vertices` must be an array of [x, y, z]")));
            };
            let vs: Vec<Vec3> = a.iter().map(|p| t.vec3_value("vertices", p)).collect::<R<_>>()?;
            if vs.iter().any(|p| p.abs().max_element() > super::MAX_COORD) {
                return Err(t.err(
                    v.span(),
                    format!("{what}: polygon vertices must lie within {:e} of the origin", super::MAX_COORD),
                ));
            }
            let poly = Polygon::new(vs).ok_or_else(|| {
                t.err(v.span(), format!("{what}: a polygon needs at least 3 vertices enclosing some area"))
            })?;
            let extent = poly.bounds().extent().max_element();
            if poly.vertices.iter().any(|p| (*p - poly.vertices[0]).dot(poly.normal).abs() > 1e-4 * extent) {
                return Err(t.err(v.span(), format!("{what}: polygon vertices are not coplanar")));
            }
            Shape::Polygon(poly)
        }
        "union" | "intersection" => {
            let kids = t.tables("children")?;
            if kids.is_empty() {
                return Err(bad("a CSG object needs at least one entry in `children`"));
            }
            let mut children = Vec::new();
            for k in &kids {
                let k = Table::new(k.ctx, k.table, k.span.clone(), format!("{what}.{}", k.what));
                let c = read_primitive(&k, dir)?;
                if !c.is_solid() {
                    return Err(k.err(k.span.clone(), format!("{}: CSG operands must be closed solids (sphere, box, capped cylinder or cone, CSG), not a {}", k.what, c.kind())));
                }
                k.finish()?;
                children.push(c);
            }
            let op = if ty == "union" { CsgOp::Union } else { CsgOp::Intersection };
            Shape::Csg(Csg::new(op, children))
        }
        "mesh" => {
            let mesh = match t.string("file")? {
                Some((p, pspan)) => {
                    load_obj(&dir.join(p), xform.as_ref()).map_err(|e| t.err(pspan, format!("{what}: {e}")))?
                }
                None => inline_mesh(t, xform.as_ref())?,
            };
            return Ok(Primitive::new(Shape::Mesh(mesh), None));
        }
        other => {
            return Err(t.err(
                span,
                format!("{what}: unknown object type `{other}` (sphere, box, cylinder, cone, disk, polygon, union, intersection, mesh)"),
            ));
        }
    };
    Ok(Primitive::new(shape, xform))
}

/// A mesh given in the file: `positions` (9 numbers a triangle), and
/// optionally `normals` (9 a triangle) and `uvs` (6 a triangle). Edited
/// scenes write their meshes so.
fn inline_mesh(t: &Table, xform: Option<&Xform>) -> R<Mesh> {
    let floats = |key: &'static str| -> R<Option<(Vec<f32>, Range<usize>)>> {
        let Some(v) = t.get(key) else { return Ok(None) };
        let DeValue::Array(a) = v.get_ref() else {
            return Err(t.err(v.span(), format!("{}: `{key}` must be an array of numbers", t.what)));
        };
        Ok(Some((a.iter().map(|n| t.number(key, n)).collect::<R<_>>()?, v.span())))
    };
    let (p, pspan) = floats("positions")?.ok_or_else(|| t.missing("file` or `positions"))?;
    if p.is_empty() || p.len() % 9 != 0 {
        return Err(t.err(pspan, format!("{}: `positions` must hold 9 numbers a triangle", t.what)));
    }
    let n = p.len() / 9;
    let normals = floats("normals")?;
    let uvs = floats("uvs")?;
    for (arr, per, key) in [(&normals, 9, "normals"), (&uvs, 6, "uvs")] {
        if let Some((a, span)) = arr
            && a.len() != per * n
        {
            return Err(
                t.err(span.clone(), format!("{}: `{key}` must hold {per} numbers for each of {n} triangles", t.what))
            );
        }
    }
    let v3 = |a: &[f32], i: usize| Vec3::new(a[i], a[i + 1], a[i + 2]);
    let triangles = (0..n)
        .map(|k| {
            let pt = |j: usize| {
                let q = v3(&p, 9 * k + 3 * j);
                xform.map_or(q, |x| x.point(q))
            };
            Triangle {
                p: [pt(0), pt(1), pt(2)],
                n: normals.as_ref().map(|(a, _)| {
                    std::array::from_fn(|j| {
                        let q = v3(a, 9 * k + 3 * j);
                        xform.map_or(q, |x| x.normal(q))
                    })
                }),
                uv: uvs
                    .as_ref()
                    .map(|(a, _)| std::array::from_fn(|j| Vec2::new(a[6 * k + 2 * j], a[6 * k + 2 * j + 1]))),
            }
        })
        .collect();
    Ok(Mesh { triangles })
}

/// Reads an OBJ mesh (tobj), baking the transform into the vertices.
pub(crate) fn load_obj(path: &Path, xform: Option<&Xform>) -> Result<Mesh, String> {
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) = tobj::load_obj(path, &opts).map_err(|e| format!("cannot load OBJ {}: {e}", path.display()))?;
    let mut triangles = Vec::new();
    for m in &models {
        let mesh = &m.mesh;
        let pos = |i: u32| {
            let i = i as usize * 3;
            let p = Vec3::new(mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]);
            xform.map_or(p, |x| x.point(p))
        };
        let nrm = |i: u32| {
            let i = i as usize * 3;
            let n = Vec3::new(mesh.normals[i], mesh.normals[i + 1], mesh.normals[i + 2]);
            xform.map_or(n, |x| x.normal(n))
        };
        // With one index per vertex, normals and texture coordinates come
        // one per position or not at all: some faces with them and some
        // without cannot be told apart.
        let per_vertex = |len: usize, k: usize| len == 0 || len == mesh.positions.len() / 3 * k;
        if !per_vertex(mesh.normals.len(), 3) {
            return Err(format!(
                "{}: vertex normals on some faces only (give them on every face or none)",
                path.display()
            ));
        }
        if !per_vertex(mesh.texcoords.len(), 2) {
            return Err(format!(
                "{}: texture coordinates on some faces only (give them on every face or none)",
                path.display()
            ));
        }
        for f in mesh.indices.chunks_exact(3) {
            let p = [pos(f[0]), pos(f[1]), pos(f[2])];
            if p.iter().any(|v| !v.is_finite()) {
                return Err(format!("{}: non-finite vertex", path.display()));
            }
            let n = (!mesh.normals.is_empty()).then(|| [nrm(f[0]), nrm(f[1]), nrm(f[2])]);
            let uv = (!mesh.texcoords.is_empty()).then(|| {
                let t = |i: u32| Vec2::new(mesh.texcoords[i as usize * 2], mesh.texcoords[i as usize * 2 + 1]);
                [t(f[0]), t(f[1]), t(f[2])]
            });
            triangles.push(Triangle { p, n, uv });
        }
    }
    if triangles.is_empty() {
        return Err(format!("{}: no triangles", path.display()));
    }
    Ok(Mesh { triangles })
}
