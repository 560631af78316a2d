//! Scene edits (paper §5): delete, insert, move, change a material, change
//! a light, move the camera; and edit scripts, the TOML files `retrace
//! session` replays step by step.
//!
//! [`Scene::apply`] checks an edit whole before it changes anything, so a
//! failed edit leaves the scene as it was, and returns a [`Change`]: what
//! the layers below (acceleration structure, interpolants, the pixels of
//! the last frame) must update, and the world regions it touched.
//!
//! Objects are named by [`Selector`]s: an exact name, or a pattern where
//! `*` matches any run of characters and `?` one character.

use super::toml::{Ctx, Names, Table, euler_transform, kind, read_materials, read_object, root};
use super::{Camera, MAX_COORD, Object, Scene, SceneError, line_col, utf8};
use crate::geometry::Primitive;
use crate::math::Aabb;
use glam::{Affine3A, Vec3};
use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};
use toml::de::DeValue;

/// Objects by name or pattern (`*`, `?`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selector(pub String);

impl Selector {
    pub fn matches(&self, name: &str) -> bool {
        fn go(p: &[char], s: &[char]) -> bool {
            match p.split_first() {
                None => s.is_empty(),
                Some(('*', rest)) => (0..=s.len()).any(|i| go(rest, &s[i..])),
                Some(('?', rest)) => !s.is_empty() && go(rest, &s[1..]),
                Some((c, rest)) => s.first() == Some(c) && go(rest, &s[1..]),
            }
        }
        let p: Vec<char> = self.0.chars().collect();
        let s: Vec<char> = name.chars().collect();
        go(&p, &s)
    }

    fn is_pattern(&self) -> bool {
        self.0.contains(['*', '?'])
    }
}

/// A rigid or scaling motion about a pivot: scale, then rotate about x, y
/// and z in turn (degrees), both about the pivot, then translate.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub translate: Vec3,
    pub rotate: Vec3,
    pub scale: Vec3,
    /// Default: the centre of the moved objects' bounds.
    pub pivot: Option<Vec3>,
}

impl Motion {
    pub fn translation(t: Vec3) -> Self {
        Motion { translate: t, rotate: Vec3::ZERO, scale: Vec3::ONE, pivot: None }
    }

    pub fn matrix(&self, pivot: Vec3) -> Affine3A {
        Affine3A::from_translation(pivot + self.translate)
            * euler_transform(Vec3::ZERO, self.rotate, self.scale)
            * Affine3A::from_translation(-pivot)
    }
}

/// New values for some attributes of a material; None keeps the old.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaterialChange {
    pub diffuse: Option<Vec3>,
    pub specular: Option<Vec3>,
    pub roughness: Option<f32>,
    pub reflect: Option<Vec3>,
    pub transmit: Option<Vec3>,
    pub ior: Option<f32>,
    /// Some(None) removes the texture.
    pub texture: Option<Option<String>>,
}

impl MaterialChange {
    /// Only the diffuse colour or the texture change: the light reaching
    /// the surface stays as it was (what ρd multiplies).
    pub fn diffuse_only(&self) -> bool {
        self.specular.is_none()
            && self.roughness.is_none()
            && self.reflect.is_none()
            && self.transmit.is_none()
            && self.ior.is_none()
    }
}

/// New values for a light; None keeps the old.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LightChange {
    pub intensity: Option<f32>,
    pub color: Option<Vec3>,
    pub position: Option<Vec3>,
}

/// A camera move: absolute values, or relative steps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewChange {
    pub eye: Option<Vec3>,
    pub look_at: Option<Vec3>,
    pub up: Option<Vec3>,
    pub fov: Option<f32>,
    /// Turn left (positive) about `up`, degrees.
    pub pan: Option<f32>,
    /// Turn up (positive) about the camera's right axis, degrees.
    pub tilt: Option<f32>,
    /// Move eye and target forward along the view, in scene units.
    pub step: Option<f32>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    Delete(Vec<Selector>),
    /// New objects, parsed (their materials are in the scene already).
    Insert(Vec<Object>),
    Move {
        objects: Vec<Selector>,
        motion: Motion,
    },
    Material {
        objects: Vec<Selector>,
        change: MaterialChange,
    },
    Light {
        name: String,
        change: LightChange,
    },
    Camera(ViewChange),
}

/// What an edit changed, for the layers below the scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Change {
    /// Slots of objects removed (their interpolants go with them) and
    /// their primitives.
    pub removed: Vec<(u32, Primitive)>,
    /// Slots of objects added.
    pub added: Vec<u32>,
    /// Slots of objects moved, with their old primitives.
    pub moved: Vec<(u32, Primitive)>,
    /// Objects whose material changed.
    pub restyled: Vec<Restyled>,
    /// Lights changed: index, old emission, whether it moved.
    pub lights: Vec<(u32, Vec3, bool)>,
    pub camera: bool,
    /// The scene's scale changed (`Scene::scale`): spawn offsets moved
    /// everywhere, so everything is redone.
    pub rescaled: bool,
    /// An object removed or moved let light through (its material
    /// transmits): the shadow rays it crossed were dimmed, not blocked, so
    /// what they carried cannot be added back whole.
    pub transmitting_gone: bool,
}

impl Change {
    /// Whether the geometry changed (the acceleration structure follows).
    pub fn geometry(&self) -> bool {
        !(self.removed.is_empty() && self.added.is_empty() && self.moved.is_empty())
    }

    /// World regions whose contents changed: old and new bounds of every
    /// object removed, added or moved (new bounds from the edited scene).
    pub fn regions(&self, scene: &Scene) -> Vec<Aabb> {
        let mut r = self.old_regions();
        r.extend(self.new_regions(scene));
        r
    }

    /// The bounds objects left: of those removed and moved.
    pub fn old_regions(&self) -> Vec<Aabb> {
        self.removed.iter().chain(&self.moved).map(|x| x.1.bounds()).collect()
    }

    /// The bounds objects came to: of those added and moved.
    pub fn new_regions(&self, scene: &Scene) -> Vec<Aabb> {
        self.added.iter().chain(self.moved.iter().map(|x| &x.0)).map(|&s| scene.object(s).prim.bounds()).collect()
    }

    /// Fits a change merged over several edits to the scene after them
    /// (`merge` has already reduced an object added or moved and then
    /// removed to its removal): restyles of removed objects go, and an
    /// object restyled or a light changed twice appears once, with what it
    /// was before the first edit.
    pub fn settle(&mut self, scene: &Scene) {
        let mut restyled: Vec<Restyled> = Vec::new();
        for r in std::mem::take(&mut self.restyled) {
            match restyled.iter_mut().find(|x| x.slot == r.slot) {
                Some(x) => x.diffuse_only &= r.diffuse_only,
                None => restyled.push(r),
            }
        }
        self.restyled = restyled;
        let mut lights: Vec<(u32, Vec3, bool)> = Vec::new();
        for l in std::mem::take(&mut self.lights) {
            match lights.iter_mut().find(|x| x.0 == l.0) {
                Some(x) => x.2 |= l.2,
                None => lights.push(l),
            }
        }
        self.lights = lights;
        let live = |s: &u32| scene.id(*s).is_some();
        // A slot removed (even if taken again since) has nothing to restyle.
        let removed: Vec<u32> = self.removed.iter().map(|x| x.0).collect();
        self.restyled.retain(|r| live(&r.slot) && !removed.contains(&r.slot));
        self.added.sort_unstable();
        self.added.dedup();
    }

    /// Takes in the change of the next edit. The places listed as left
    /// stay those a rendered frame had: an object added or moved by the
    /// earlier edits and now removed left only the place it had before
    /// them (none, if added). A place no frame had cannot have blocked a
    /// shadow ray a record holds, and an interpolated pixel's record takes
    /// every one of its shadow rays that meets a place left to have been
    /// blocked there: a move and a deletion of one object in one step
    /// re-shaded such pixels with a light they already had (found by a
    /// stress run of the random sessions, 1.47 against 1.00).
    pub fn merge(&mut self, o: Change) {
        for (slot, prim) in o.removed {
            // Transparent in the last frame, though restyled since: the
            // shadow rays it crossed were dimmed, not blocked (a restyle to
            // opaque and a deletion in one step added those lights back
            // whole: RETRACE_STRESS=600, seed 7869).
            self.transmitting_gone |= self.restyled.iter().any(|r| r.slot == slot && r.old.is_transparent());
            let came = self.added.contains(&slot);
            let first = self.moved.iter().find(|m| m.0 == slot).map(|m| m.1.clone());
            self.moved.retain(|m| m.0 != slot);
            self.added.retain(|&a| a != slot);
            match (came, first) {
                (true, _) => {}
                (false, Some(before)) => self.removed.push((slot, before)),
                (false, None) => self.removed.push((slot, prim)),
            }
        }
        self.added.extend(o.added);
        self.moved.extend(o.moved);
        self.restyled.extend(o.restyled);
        self.lights.extend(o.lights);
        self.camera |= o.camera;
        self.rescaled |= o.rescaled;
        self.transmitting_gone |= o.transmitting_gone;
    }
}

/// An object whose material changed: its material before, and whether
/// only the diffuse colour or texture (what ρd is) changed.
#[derive(Clone, Debug, PartialEq)]
pub struct Restyled {
    pub slot: u32,
    pub diffuse_only: bool,
    pub old: Material,
}

/// Why an edit cannot be applied (the scene is unchanged).
#[derive(Clone, Debug, PartialEq)]
pub struct EditError(pub String);

impl fmt::Display for EditError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for EditError {}

fn err<T>(m: impl Into<String>) -> Result<T, EditError> {
    Err(EditError(m.into()))
}

impl Scene {
    /// The slots the selectors name, in slot order; an exact name that is
    /// missing, or a pattern that matches nothing, is an error.
    pub fn select(&self, sel: &[Selector]) -> Result<Vec<u32>, EditError> {
        let mut out = BTreeSet::new();
        for s in sel {
            let before = out.len();
            if s.is_pattern() {
                out.extend(self.objects().filter(|(_, o)| s.matches(&o.name)).map(|(i, _)| i));
                if out.len() == before && !self.objects().any(|(_, o)| s.matches(&o.name)) {
                    return err(format!("no object matches `{}`", s.0));
                }
            } else {
                match self.object_id(&s.0) {
                    Some(id) => {
                        out.insert(id.slot);
                    }
                    None => return err(format!("no object named `{}`", s.0)),
                }
            }
        }
        if out.is_empty() {
            return err("the edit names no object");
        }
        Ok(out.into_iter().collect())
    }

    /// Applies an edit, whole or not at all.
    pub fn apply(&mut self, edit: &Edit) -> Result<Change, EditError> {
        let scale = self.scale();
        let mut change = self.apply_edit(edit)?;
        change.rescaled = self.scale() != scale;
        Ok(change)
    }

    fn apply_edit(&mut self, edit: &Edit) -> Result<Change, EditError> {
        let mut change = Change::default();
        match edit {
            Edit::Delete(sel) => {
                for s in self.select(sel)? {
                    let o = self.remove_object(s).expect("selected objects are live");
                    change.transmitting_gone |= self.materials[o.material].is_transparent();
                    change.removed.push((s, o.prim));
                }
            }
            Edit::Insert(objects) => {
                let mut seen = BTreeSet::new();
                for o in objects {
                    if self.object_id(&o.name).is_some() || !seen.insert(o.name.as_str()) {
                        return err(format!("an object named `{}` already exists", o.name));
                    }
                    if o.material >= self.materials.len() {
                        return err(format!("object `{}` has no material", o.name));
                    }
                    if !super::within_limits(&o.prim.bounds()) {
                        return err(format!("object `{}` lies beyond {MAX_COORD:e} of the origin", o.name));
                    }
                }
                for o in objects {
                    change.added.push(self.add_object(o.clone()).map_err(EditError)?.slot);
                }
            }
            Edit::Move { objects, motion } => {
                let slots = self.select(objects)?;
                if !(motion.translate.is_finite() && motion.rotate.is_finite() && motion.scale.is_finite()) {
                    return err("move: values must be finite");
                }
                if motion.scale.abs().min_element() < 1e-6 || motion.scale.abs().max_element() > 1e6 {
                    return err("move: `scale` must be between 1e-6 and 1e6 in size on every axis");
                }
                let pivot = motion.pivot.unwrap_or_else(|| {
                    slots.iter().fold(Aabb::EMPTY, |b, &s| b.union(self.object(s).prim.bounds())).center()
                });
                let m = motion.matrix(pivot);
                let mut moved = Vec::with_capacity(slots.len());
                for &s in &slots {
                    let o = self.object(s);
                    match o.prim.transformed(m) {
                        Some(p) if super::within_limits(&p.bounds()) => moved.push(p),
                        _ => return err(format!("move: object `{}` would be singular or out of range", o.name)),
                    }
                }
                for (s, p) in slots.into_iter().zip(moved) {
                    change.transmitting_gone |= self.material_of(s).is_transparent();
                    let o = self.object_mut(s);
                    change.moved.push((s, std::mem::replace(&mut o.prim, p)));
                }
            }
            Edit::Material { objects, change: mc } => {
                let slots = self.select(objects)?;
                let texture = match &mc.texture {
                    None => None,
                    Some(None) => Some(None),
                    Some(Some(n)) => match self.texture_names.iter().position(|t| t == n) {
                        Some(i) => Some(Some(i)),
                        None => return err(format!("material: no texture named `{n}`")),
                    },
                };
                // Check every new material before changing any.
                let mut updated = Vec::new();
                for &s in &slots {
                    let mut m = self.material_of(s).clone();
                    if let Some(v) = mc.diffuse {
                        m.diffuse = v;
                    }
                    if let Some(v) = mc.specular {
                        m.specular = v;
                    }
                    if let Some(v) = mc.roughness {
                        m.roughness = v;
                    }
                    if let Some(v) = mc.reflect {
                        m.reflect = v;
                    }
                    if let Some(v) = mc.transmit {
                        m.transmit = v;
                    }
                    if let Some(v) = mc.ior {
                        m.ior = v;
                    }
                    if let Some(t) = texture {
                        m.texture = t;
                    }
                    let colours = [m.diffuse, m.specular, m.reflect, m.transmit];
                    if colours.iter().any(|c| !c.is_finite() || c.min_element() < 0.0) {
                        return err("material: colours must be finite and non-negative");
                    }
                    m.check().map_err(|e| EditError(format!("material of `{}`: {e}", self.object(s).name)))?;
                    updated.push(m);
                }
                // A material shared with objects outside the edit is copied
                // first, so that the edit touches the named objects alone.
                for (&s, m) in slots.iter().zip(updated) {
                    let old = self.object(s).material;
                    let before = self.materials[old].clone();
                    let shared = self.objects().any(|(i, o)| o.material == old && !slots.contains(&i));
                    let index = if shared {
                        let mut m = m;
                        m.name =
                            self.fresh_material_name(&format!("{}~{}", self.materials[old].name, self.object(s).name));
                        self.materials.push(m);
                        self.materials.len() - 1
                    } else {
                        self.materials[old] = Material { name: self.materials[old].name.clone(), ..m };
                        old
                    };
                    self.object_mut(s).material = index;
                    change.restyled.push(Restyled { slot: s, diffuse_only: mc.diffuse_only(), old: before });
                }
            }
            Edit::Light { name, change: lc } => {
                let Some(i) = self.lights.iter().position(|l| &l.name == name) else {
                    return err(format!("no light named `{name}`"));
                };
                let mut changed = self.lights[i].clone();
                changed.intensity = lc.intensity.unwrap_or(changed.intensity);
                changed.color = lc.color.unwrap_or(changed.color);
                changed.position = lc.position.unwrap_or(changed.position);
                changed.check().map_err(EditError)?;
                let l = &mut self.lights[i];
                let old = l.emission();
                l.intensity = lc.intensity.unwrap_or(l.intensity);
                l.color = lc.color.unwrap_or(l.color);
                let moved = lc.position.is_some_and(|p| p != l.position);
                l.position = lc.position.unwrap_or(l.position);
                change.lights.push((i as u32, old, moved));
            }
            Edit::Camera(v) => {
                let c = self.camera.moved(v)?;
                c.check().map_err(EditError)?;
                self.camera = c;
                change.camera = true;
            }
        }
        Ok(change)
    }

    fn fresh_material_name(&self, base: &str) -> String {
        let taken = |n: &str| self.materials.iter().any(|m| m.name == n);
        if !taken(base) {
            return base.to_string();
        }
        (2..).map(|k| format!("{base}{k}")).find(|n| !taken(n)).expect("some suffix is free")
    }
}

use super::Material;

impl Camera {
    /// The camera after a view change.
    pub fn moved(&self, v: &ViewChange) -> Result<Camera, EditError> {
        let mut c = self.clone();
        c.eye = v.eye.unwrap_or(c.eye);
        c.look_at = v.look_at.unwrap_or(c.look_at);
        c.up = v.up.unwrap_or(c.up);
        c.fov = v.fov.unwrap_or(c.fov);
        let turn = |c: &mut Camera, axis: Vec3, deg: f32| {
            let q = glam::Quat::from_axis_angle(axis.normalize(), deg.to_radians());
            c.look_at = c.eye + q * (c.look_at - c.eye);
        };
        if let Some(a) = v.pan {
            if !a.is_finite() {
                return err("camera: `pan` must be finite");
            }
            let up = c.up;
            turn(&mut c, up, a);
        }
        if let Some(a) = v.tilt {
            if !a.is_finite() {
                return err("camera: `tilt` must be finite");
            }
            let right = (c.look_at - c.eye).cross(c.up);
            turn(&mut c, right, a);
        }
        if let Some(s) = v.step {
            if !s.is_finite() {
                return err("camera: `step` must be finite");
            }
            let d = (c.look_at - c.eye).normalize_or_zero() * s;
            c.eye += d;
            c.look_at += d;
        }
        Ok(c)
    }
}

/// One step of an edit script: its edits, in the order delete, insert,
/// move, material, light, camera; where it stands in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub name: String,
    pub edits: Vec<Edit>,
    pub line: usize,
}

/// An edit script (`retrace session --edits`).
#[derive(Clone, Debug, PartialEq)]
pub struct EditScript {
    pub file: PathBuf,
    pub steps: Vec<Step>,
}

impl EditScript {
    /// Reads an edit script against the scene it will edit (materials it
    /// defines are added to `scene` now: they are new names, so no render
    /// sees a difference).
    pub fn load(path: &Path, scene: &mut Scene) -> Result<EditScript, SceneError> {
        let bytes = super::read_file(path, "edit script")?;
        Self::parse(utf8(&bytes, path)?, path, scene)
    }

    pub fn parse(text: &str, path: &Path, scene: &mut Scene) -> Result<EditScript, SceneError> {
        let ctx = Ctx { text, file: path };
        let root = root(&ctx, text)?;
        let top = Table::new(&ctx, root.get_ref(), root.span(), "edits".into());
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut names = Names::of(scene);
        read_materials(&top, scene, &mut names)?;
        let mut steps = Vec::new();
        for (i, t) in top.tables("steps")?.iter().enumerate() {
            let line = line_col(text, t.span.start).0;
            let what = format!("steps[{i}]");
            let t = Table::new(t.ctx, t.table, t.span.clone(), what.clone());
            let name = t.string("name")?.map_or(format!("step {}", i + 1), |(n, _)| n.to_string());
            let mut edits = Vec::new();
            if let Some(v) = t.get("delete") {
                edits.push(Edit::Delete(selectors(&t, "delete", v)?));
            }
            if t.get("insert").is_some() {
                let mut objects = Vec::new();
                for (k, o) in t.tables("insert")?.iter().enumerate() {
                    let o = Table::new(o.ctx, o.table, o.span.clone(), format!("{what}.insert[{k}]"));
                    objects.push(read_object(&o, k, dir, scene, &names)?);
                }
                edits.push(Edit::Insert(objects));
            }
            if let Some(m) = t.subtable("move")? {
                let objects = object_list(&m)?;
                let scale = match m.get("scale") {
                    None => Vec3::ONE,
                    Some(v) => match v.get_ref() {
                        DeValue::Array(_) => m.vec3_value("scale", v)?,
                        _ => Vec3::splat(m.number("scale", v)?),
                    },
                };
                let motion = Motion {
                    translate: m.vec3("translate")?.unwrap_or(Vec3::ZERO),
                    rotate: m.vec3("rotate")?.unwrap_or(Vec3::ZERO),
                    scale,
                    pivot: m.vec3("pivot")?,
                };
                m.finish()?;
                edits.push(Edit::Move { objects, motion });
            }
            if let Some(m) = t.subtable("material")? {
                let objects = object_list(&m)?;
                let colour = |k: &'static str| -> Result<Option<Vec3>, SceneError> {
                    Ok(if m.table.contains_key(k) { Some(m.color(k, Vec3::ZERO)?) } else { None })
                };
                let change = MaterialChange {
                    diffuse: colour("diffuse")?,
                    specular: colour("specular")?,
                    roughness: m.get("roughness").map(|v| m.number("roughness", v)).transpose()?,
                    reflect: colour("reflect")?,
                    transmit: colour("transmit")?,
                    ior: m.get("ior").map(|v| m.number("ior", v)).transpose()?,
                    texture: m.string("texture")?.map(|(s, _)| (!s.is_empty()).then(|| s.to_string())),
                };
                m.finish()?;
                edits.push(Edit::Material { objects, change });
            }
            if let Some(l) = t.subtable("light")? {
                let (name, _) = l.string("name")?.ok_or_else(|| l.missing("name"))?;
                let change = LightChange {
                    intensity: l.get("intensity").map(|v| l.number("intensity", v)).transpose()?,
                    color: if l.table.contains_key("color") { Some(l.color("color", Vec3::ONE)?) } else { None },
                    position: l.vec3("position")?,
                };
                l.finish()?;
                edits.push(Edit::Light { name: name.to_string(), change });
            }
            if let Some(c) = t.subtable("camera")? {
                let num = |k: &'static str| c.get(k).map(|v| c.number(k, v)).transpose();
                let change = ViewChange {
                    eye: c.vec3("eye")?,
                    look_at: c.vec3("look_at")?,
                    up: c.vec3("up")?,
                    fov: num("fov")?,
                    pan: num("pan")?,
                    tilt: num("tilt")?,
                    step: num("step")?,
                };
                c.finish()?;
                edits.push(Edit::Camera(change));
            }
            t.finish()?;
            if edits.is_empty() {
                return Err(t.err(
                    t.span.clone(),
                    format!("{what}: a step needs one of delete, insert, move, material, light, camera"),
                ));
            }
            steps.push(Step { name, edits, line });
        }
        top.finish()?;
        Ok(EditScript { file: path.to_path_buf(), steps })
    }

    /// Applies a step to a scene: its edits in order, all or none (a
    /// failed edit leaves the scene as before the step). The error names
    /// the file, the step's line and the step.
    pub fn apply(&self, step: usize, scene: &mut Scene) -> Result<Change, SceneError> {
        let s = &self.steps[step];
        let mut trial = scene.clone();
        let mut change = Change::default();
        for e in &s.edits {
            let c = trial.apply(e).map_err(|e| SceneError {
                file: self.file.clone(),
                line: s.line,
                column: 1,
                message: format!("step {} ({}): {e}", step + 1, s.name),
            })?;
            change.merge(c);
        }
        *scene = trial;
        Ok(change)
    }
}

impl EditScript {
    /// An insert from scene text: `[[objects]]` tables, and `[materials.X]`
    /// they may use (added to `scene`).
    pub fn parse_insert(text: &str, origin: &Path, scene: &mut Scene) -> Result<Edit, SceneError> {
        let ctx = Ctx { text, file: origin };
        let root = root(&ctx, text)?;
        let top = Table::new(&ctx, root.get_ref(), root.span(), "insert".into());
        let dir = origin.parent().unwrap_or(Path::new("."));
        let mut names = Names::of(scene);
        read_materials(&top, scene, &mut names)?;
        let mut objects = Vec::new();
        for (k, o) in top.tables("objects")?.iter().enumerate() {
            objects.push(read_object(o, k, dir, scene, &names)?);
        }
        top.finish()?;
        if objects.is_empty() {
            return Err(top.missing("objects"));
        }
        Ok(Edit::Insert(objects))
    }
}

/// `objects = [...]` of a move or material edit.
fn object_list(t: &Table) -> Result<Vec<Selector>, SceneError> {
    match t.get("objects") {
        Some(v) => selectors(t, "objects", v),
        None => Err(t.missing("objects")),
    }
}

/// A name or a list of names and patterns.
fn selectors(t: &Table, key: &str, v: &toml::Spanned<DeValue>) -> Result<Vec<Selector>, SceneError> {
    let one = |v: &toml::Spanned<DeValue>| match v.get_ref() {
        DeValue::String(s) if !s.is_empty() => Ok(Selector(s.to_string())),
        other => {
            Err(t.err(v.span(), format!("{}: `{key}` must name objects (strings), found {}", t.what, kind(other))))
        }
    };
    match v.get_ref() {
        DeValue::Array(a) if !a.is_empty() => a.iter().map(one).collect(),
        DeValue::Array(_) => Err(t.err(v.span(), format!("{}: `{key}` is empty", t.what))),
        _ => Ok(vec![one(v)?]),
    }
}
