//! Writes a scene back as retrace TOML (`retrace session --save-scenes`):
//! what `toml.rs` reads back to an equal scene, so that any edited step can
//! be rendered afresh and checked. Numbers are written in their shortest
//! f32 form, which reads back to the same f32; transforms are written as matrices and
//! meshes inline, so that no edit is lost to a decomposition.

use super::{Scene, Texture};
use crate::geometry::{CsgOp, Primitive, Shape};
use glam::{Vec2, Vec3};
use std::path::Path;
use toml::{Table, Value};

/// An f32 as its shortest decimal (which reads back to the same f32).
fn num(x: f32) -> Value {
    Value::Float(format!("{x}").parse::<f64>().unwrap_or(x as f64))
}

fn v3(v: Vec3) -> Value {
    Value::Array(v.to_array().iter().map(|&x| num(x)).collect())
}

fn v2(v: Vec2) -> Value {
    Value::Array(v.to_array().iter().map(|&x| num(x)).collect())
}

fn table(entries: impl IntoIterator<Item = (&'static str, Value)>) -> Table {
    entries.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

/// A path as seen from `dir`: relative when it lies below, else absolute.
fn path_from(dir: &Path, p: &Path) -> String {
    let abs = std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let base = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    abs.strip_prefix(&base).map(|r| r.to_path_buf()).unwrap_or(abs).display().to_string()
}

fn texture(t: &Texture, dir: &Path) -> Table {
    match t {
        Texture::Checker { a, b, scale } => {
            table([("kind", Value::String("checker".into())), ("scale", v2(*scale)), ("a", v3(*a)), ("b", v3(*b))])
        }
        Texture::Stripes { a, b, scale } => {
            table([("kind", Value::String("stripes".into())), ("scale", num(*scale)), ("a", v3(*a)), ("b", v3(*b))])
        }
        Texture::Image { path, scale, .. } => table([
            ("kind", Value::String("image".into())),
            ("path", Value::String(path_from(dir, path))),
            ("scale", num(scale.x)),
        ]),
    }
}

/// The fields of a primitive's table (type, shape keys, transform).
fn primitive(p: &Primitive) -> Table {
    let mut t = match &p.shape {
        Shape::Sphere(s) => table([("type", "sphere".into()), ("center", v3(s.center)), ("radius", num(s.radius))]),
        Shape::Cuboid(c) => table([("type", "box".into()), ("min", v3(c.min)), ("max", v3(c.max))]),
        Shape::Frustum(f) => table([
            ("type", "cone".into()),
            ("base", v3(f.base)),
            ("top", v3(f.top())),
            ("base_radius", num(f.r0)),
            ("top_radius", num(f.r1)),
            ("capped", Value::Boolean(f.capped)),
        ]),
        Shape::Disk(d) => table([
            ("type", "disk".into()),
            ("center", v3(d.center)),
            ("normal", v3(d.normal)),
            ("radius", num(d.radius)),
        ]),
        Shape::Polygon(q) => {
            table([("type", "polygon".into()), ("vertices", Value::Array(q.vertices.iter().map(|&v| v3(v)).collect()))])
        }
        Shape::Csg(c) => table([
            ("type", if c.op == CsgOp::Union { "union" } else { "intersection" }.into()),
            ("children", Value::Array(c.children.iter().map(|k| Value::Table(primitive(k))).collect())),
        ]),
        Shape::Mesh(m) => {
            let flat = |f: &dyn Fn(&crate::geometry::Triangle) -> Vec<f32>| -> Value {
                Value::Array(m.triangles.iter().flat_map(f).map(num).collect())
            };
            let mut t = table([("type", "mesh".into())]);
            t.insert("positions".into(), flat(&|tr| tr.p.iter().flat_map(|p| p.to_array()).collect()));
            if m.triangles.iter().all(|tr| tr.n.is_some()) {
                t.insert(
                    "normals".into(),
                    flat(&|tr| tr.n.expect("checked").iter().flat_map(|n| n.to_array()).collect()),
                );
            }
            if m.triangles.iter().all(|tr| tr.uv.is_some()) {
                t.insert("uvs".into(), flat(&|tr| tr.uv.expect("checked").iter().flat_map(|u| u.to_array()).collect()));
            }
            t
        }
    };
    if let Some(x) = &p.xform {
        let m = x.to_world.matrix3;
        let o = x.to_world.translation;
        let rows: Vec<f32> = (0..3).flat_map(|r| [m.x_axis[r], m.y_axis[r], m.z_axis[r], o[r]]).collect();
        t.insert(
            "transform".into(),
            Value::Table(table([("matrix", Value::Array(rows.into_iter().map(num).collect()))])),
        );
    }
    t
}

pub(super) fn scene(s: &Scene, dir: &Path) -> String {
    let mut root = Table::new();
    let c = &s.camera;
    root.insert(
        "camera".into(),
        Value::Table(table([
            ("eye", v3(c.eye)),
            ("look_at", v3(c.look_at)),
            ("up", v3(c.up)),
            ("fov", num(c.fov)),
            ("width", Value::Integer(c.width as i64)),
            ("height", Value::Integer(c.height as i64)),
        ])),
    );
    let st = &s.settings;
    root.insert(
        "settings".into(),
        Value::Table(table([
            ("ambient", v3(st.ambient)),
            ("background", v3(st.background)),
            ("max_depth", Value::Integer(st.max_depth as i64)),
            ("min_weight", num(st.min_weight)),
            ("exposure", num(st.exposure)),
        ])),
    );
    let textures: Table =
        s.texture_names.iter().zip(&s.textures).map(|(n, t)| (n.clone(), Value::Table(texture(t, dir)))).collect();
    if !textures.is_empty() {
        root.insert("textures".into(), Value::Table(textures));
    }
    let materials: Table = s
        .materials
        .iter()
        .filter(|m| m.name != super::toml::DEFAULT_MATERIAL)
        .map(|m| {
            let mut t = table([
                ("diffuse", v3(m.diffuse)),
                ("specular", v3(m.specular)),
                ("roughness", num(m.roughness)),
                ("reflect", v3(m.reflect)),
                ("transmit", v3(m.transmit)),
                ("ior", num(m.ior)),
            ]);
            if let Some(i) = m.texture {
                t.insert("texture".into(), Value::String(s.texture_names[i].clone()));
            }
            (m.name.clone(), Value::Table(t))
        })
        .collect();
    if !materials.is_empty() {
        root.insert("materials".into(), Value::Table(materials));
    }
    let lights: Vec<Value> = s
        .lights
        .iter()
        .map(|l| {
            Value::Table(table([
                ("name", Value::String(l.name.clone())),
                ("position", v3(l.position)),
                ("color", v3(l.color)),
                ("intensity", num(l.intensity)),
                ("attenuation", v3(Vec3::from_array(l.attenuation))),
            ]))
        })
        .collect();
    if !lights.is_empty() {
        root.insert("lights".into(), Value::Array(lights));
    }
    let objects: Vec<Value> = s
        .objects()
        .map(|(_, o)| {
            let mut t = table([("name", Value::String(o.name.clone()))]);
            let m = &s.materials[o.material];
            if m.name != super::toml::DEFAULT_MATERIAL {
                t.insert("material".into(), Value::String(m.name.clone()));
            }
            t.extend(primitive(&o.prim));
            Value::Table(t)
        })
        .collect();
    if !objects.is_empty() {
        root.insert("objects".into(), Value::Array(objects));
    }
    format!("# Written by retrace from {}.\n{}", s.source.display(), root)
}
