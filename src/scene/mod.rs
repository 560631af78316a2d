//! Scenes: camera, lights, materials, textures and named objects, read from
//! TOML (`toml.rs`, retrace's own format) or NFF (`nff.rs`, the Standard
//! Procedural Databases), written back as TOML (`write.rs`) and changed by
//! edits (`edit.rs`). Every value is validated at load and at every edit: a
//! scene that loads can be rendered without a panic or a NaN.
//!
//! Objects live in slots. An [`ObjectId`] is a slot and the generation of
//! what occupies it: a slot freed by a delete is reused with the next
//! generation, so the id of a deleted object never names another. A ray hit
//! names the slot alone (only live objects are hit).

mod edit;
mod nff;
mod path;
mod texture;
mod toml;
mod write;

pub use edit::{
    Change, Edit, EditError, EditScript, LightChange, MaterialChange, Motion, Restyled, Selector, Step, ViewChange,
};
pub use path::{CameraPath, MAX_PATH_FRAMES, parse_range};
pub use texture::Texture;

use crate::geometry::Primitive;
use crate::math::{Aabb, Ray};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// A load error: where (file, line, column, 1-based) and what was wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    pub file: PathBuf,
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file.display(), self.message)
        } else {
            write!(f, "{}:{}:{}: {}", self.file.display(), self.line, self.column, self.message)
        }
    }
}

impl std::error::Error for SceneError {}

/// 1-based line and column of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |i| offset - i - 1) + 1;
    (line, col)
}

/// The largest image side, for scene files, the CLI and the C API alike.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Checks an image size against [`MAX_IMAGE_SIDE`].
pub fn check_image_size(width: u32, height: u32) -> Result<(), String> {
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(format!("image size {width}×{height} out of range (1..={MAX_IMAGE_SIDE} each way)"));
    }
    Ok(())
}

/// A pinhole camera. `fov` is the full vertical field of view in degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    pub fov: f32,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    /// The eye ray through pixel coordinates (x, y), y down, pixel centres at
    /// half-integers. The direction is unit length.
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        self.rays().ray(x, y)
    }

    /// The camera's frame, computed once for many eye rays.
    pub fn rays(&self) -> EyeRays {
        let w = (self.look_at - self.eye).normalize();
        let u = w.cross(self.up).normalize();
        EyeRays {
            eye: self.eye,
            w,
            u,
            v: u.cross(w),
            half: (self.fov.to_radians() * 0.5).tan(),
            aspect: self.width as f32 / self.height as f32,
            width: self.width as f32,
            height: self.height as f32,
            x0: 0.0,
            y0: 0.0,
        }
    }

    /// Why the camera cannot be used, if it cannot: every path that sets a
    /// camera (scene files, edits, the C API) checks it here.
    pub fn check(&self) -> Result<(), String> {
        if !(self.eye.is_finite() && self.look_at.is_finite() && self.up.is_finite() && self.fov.is_finite()) {
            return Err("camera values must be finite".into());
        }
        if self.eye.abs().max_element() > MAX_COORD || self.look_at.abs().max_element() > MAX_COORD {
            return Err(format!("camera: `eye` and `look_at` must lie within {MAX_COORD:e} of the origin"));
        }
        if self.up.abs().max_element() > MAX_COORD {
            return Err(format!("camera: `up` must be within {MAX_COORD:e} in each component"));
        }
        let view = self.look_at - self.eye;
        if view.length().is_nan() || view.length() <= 1e-12 || !view.normalize().is_finite() {
            return Err("camera: `eye` and `look_at` must differ".into());
        }
        if self.up.length().is_nan()
            || self.up.length() <= 1e-12
            || view.normalize().cross(self.up.normalize()).length() < 1e-6
        {
            return Err("camera: `up` must be non-zero and not parallel to the view direction".into());
        }
        if !(self.fov > 0.0 && self.fov < 180.0) {
            return Err("camera: `fov` must be in (0, 180) degrees".into());
        }
        check_image_size(self.width, self.height)
    }
}

/// Eye rays of one camera (`Camera::rays`).
#[derive(Clone, Copy, Debug)]
pub struct EyeRays {
    eye: Vec3,
    w: Vec3,
    u: Vec3,
    v: Vec3,
    half: f32,
    aspect: f32,
    width: f32,
    height: f32,
    /// Where this image's top left lies in the camera's (a tile's origin).
    x0: f32,
    y0: f32,
}

impl EyeRays {
    /// The rays of the tile whose top left pixel is (x0, y0) of this image:
    /// pixel (x, y) of the tile gets the ray of pixel (x0 + x, y0 + y).
    pub fn shifted(mut self, x0: u32, y0: u32) -> EyeRays {
        self.x0 += x0 as f32;
        self.y0 += y0 as f32;
        self
    }

    /// The ray through image point (x, y), in pixels from the top left.
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        Ray::new(self.eye, self.direction(x, y).normalize())
    }

    /// The unnormalised direction through image point (x, y): affine in
    /// (x, y), which makes line coordinates of eye rays projective in the
    /// pixel (the block interpolation relies on it).
    #[inline]
    pub fn direction(&self, x: f32, y: f32) -> Vec3 {
        let (x, y) = (x + self.x0, y + self.y0);
        let sx = (2.0 * x / self.width - 1.0) * self.half * self.aspect;
        let sy = (1.0 - 2.0 * y / self.height) * self.half;
        self.w + self.u * sx + self.v * sy
    }

    pub fn eye(&self) -> Vec3 {
        self.eye
    }
}

/// A rectangle of a frame, pixels x0..x1 by y0..y1: a tile rendered on its
/// own (`--region`), with the eye rays the whole frame gives its pixels, so
/// that tiles put side by side are the whole frame, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Region {
    /// Reads `x0,y0,x1,y1` and checks it against a width × height frame.
    pub fn parse(text: &str, width: u32, height: u32) -> Result<Region, String> {
        let bad = || {
            format!(
                "--region must be x0,y0,x1,y1 with 0 <= x0 < x1 <= {width} and 0 <= y0 < y1 <= {height} (the frame), got `{text}`"
            )
        };
        let v: Vec<u32> =
            text.split(',').map(|t| t.trim().parse::<u32>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let [x0, y0, x1, y1] = v[..] else { return Err(bad()) };
        let r = Region { x0, y0, x1, y1 };
        r.check(width, height).map_err(|_| bad())?;
        Ok(r)
    }

    /// Whether the rectangle is non-empty and inside a width × height frame.
    pub fn check(&self, width: u32, height: u32) -> Result<(), String> {
        if self.x0 < self.x1 && self.y0 < self.y1 && self.x1 <= width && self.y1 <= height {
            Ok(())
        } else {
            Err(format!(
                "region {},{},{},{} is empty or outside the {width}×{height} frame",
                self.x0, self.y0, self.x1, self.y1
            ))
        }
    }

    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    /// The image rendered for `region` of a width × height frame: its size
    /// and eye rays.
    pub fn frame_rays(camera: &Camera, width: u32, height: u32, region: Option<Region>) -> (u32, u32, EyeRays) {
        let camera = Camera { width, height, ..camera.clone() };
        match region {
            Some(r) => (r.width(), r.height(), camera.rays().shifted(r.x0, r.y0)),
            None => (width, height, camera.rays()),
        }
    }
}

/// A point light: irradiance at distance r is color · intensity /
/// (c + l·r + q·r²) with attenuation (c, l, q). Colour and intensity are
/// kept apart so that an edit of one keeps the other.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub name: String,
    pub position: Vec3,
    pub color: Vec3,
    pub intensity: f32,
    pub attenuation: [f32; 3],
}

impl Light {
    /// Why the light cannot be used, if it cannot (every path that sets a
    /// light checks it here).
    pub fn check(&self) -> Result<(), String> {
        if !(self.position.is_finite() && self.position.abs().max_element() <= MAX_COORD) {
            return Err(format!("light `position` must be finite and within {MAX_COORD:e} of the origin"));
        }
        if !(self.intensity.is_finite() && (0.0..=MAX_INTENSITY).contains(&self.intensity)) {
            return Err(format!("light `intensity` must be in [0, {MAX_INTENSITY:e}], got {}", self.intensity));
        }
        if !(self.color.is_finite() && self.color.min_element() >= 0.0 && self.color.max_element() <= MAX_INTENSITY) {
            return Err(format!("light `color` must be in [0, {MAX_INTENSITY:e}]"));
        }
        let a = Vec3::from_array(self.attenuation);
        if !(a.is_finite() && a.min_element() >= 0.0 && a.max_element() > 0.0 && a.max_element() <= MAX_INTENSITY) {
            return Err(format!(
                "light `attenuation` = [constant, linear, quadratic] must be in [0, {MAX_INTENSITY:e}] and not all zero"
            ));
        }
        Ok(())
    }

    pub fn falloff(&self, r: f32) -> f32 {
        let [c, l, q] = self.attenuation;
        1.0 / (c + l * r + q * r * r)
    }

    /// Colour times intensity: what the shading multiplies.
    #[inline]
    pub fn emission(&self) -> Vec3 {
        self.color * self.intensity
    }
}

/// Ward isotropic BRDF (ρd, ρs, α) plus perfect mirror and refraction.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Diffuse reflectance ρd; multiplied by the texture where there is one.
    pub diffuse: Vec3,
    /// Ward specular reflectance ρs.
    pub specular: Vec3,
    /// Ward roughness α (RMS slope), > 0.
    pub roughness: f32,
    /// Mirror reflectance.
    pub reflect: Vec3,
    /// Transmittance through the surface (refraction, coloured shadows).
    pub transmit: Vec3,
    /// Index of refraction inside the object (used only where transmit > 0).
    pub ior: f32,
    pub texture: Option<usize>,
}

impl Material {
    pub fn matte(name: &str, diffuse: Vec3) -> Self {
        Material {
            name: name.to_string(),
            diffuse,
            specular: Vec3::ZERO,
            roughness: 0.2,
            reflect: Vec3::ZERO,
            transmit: Vec3::ZERO,
            ior: 1.0,
            texture: None,
        }
    }
    pub fn is_transparent(&self) -> bool {
        self.transmit.max_element() > 0.0
    }
    pub fn is_reflective(&self) -> bool {
        self.reflect.max_element() > 0.0
    }

    /// The energy rule of the scene format: a surface without a texture
    /// may not return more light than it receives.
    pub fn check(&self) -> Result<(), String> {
        let total = self.diffuse + self.specular + self.reflect + self.transmit;
        if self.texture.is_none() && total.max_element() > 1.0 + 1e-6 {
            return Err(format!("diffuse + specular + reflect + transmit exceeds 1 ({total})"));
        }
        self.check_ranges()
    }

    /// Each term within its range, without the energy rule (NFF files
    /// break it: their Ks weights both the highlight and the mirror).
    pub fn check_ranges(&self) -> Result<(), String> {
        let parts = [self.diffuse, self.specular, self.reflect, self.transmit];
        if parts.iter().any(|c| !c.is_finite() || c.min_element() < 0.0 || c.max_element() > MAX_INTENSITY) {
            return Err(format!("diffuse, specular, reflect and transmit must be in [0, {MAX_INTENSITY:e}]"));
        }
        if !(self.roughness >= MIN_ROUGHNESS && self.roughness <= 1.0) {
            return Err(format!("roughness must be in [{MIN_ROUGHNESS}, 1], got {}", self.roughness));
        }
        if !(self.ior >= 1.0 && self.ior <= MAX_IOR) {
            return Err(format!("ior must be in [1, {MAX_IOR}], got {}", self.ior));
        }
        Ok(())
    }
}

// The magnitudes a scene may hold, decided once: every reader (TOML, NFF,
// OBJ), every edit and the C API check them here, so that no ray with an
// absurd origin or direction reaches a backend and no shading overflows.

/// The largest index of refraction a material may have.
pub const MAX_IOR: f32 = 10.0;

/// The smallest Ward roughness: below it α² underflows and the lobe's
/// peak is not a number.
pub const MIN_ROUGHNESS: f32 = 1e-3;

/// Every coordinate (object extents, lights, the camera) lies within this
/// distance of the origin.
pub const MAX_COORD: f32 = 1e12;

/// The largest light intensity, colour component or attenuation
/// coefficient.
pub const MAX_INTENSITY: f32 = 1e6;

/// Whether a box lies within MAX_COORD of the origin, with finite corners.
pub fn within_limits(b: &crate::math::Aabb) -> bool {
    b.min.is_finite()
        && b.max.is_finite()
        && b.min.abs().max_element() <= MAX_COORD
        && b.max.abs().max_element() <= MAX_COORD
}

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    pub prim: Primitive,
    pub material: usize,
}

/// A stable object id (see the module note).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObjectId {
    pub slot: u32,
    pub generation: u32,
}

#[derive(Clone, Debug, PartialEq)]
struct Slot {
    generation: u32,
    object: Option<Object>,
}

/// Global settings of a render.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub ambient: Vec3,
    pub background: Vec3,
    /// Longest chain of reflections and refractions.
    pub max_depth: u32,
    /// Secondary rays of a smaller weight (on every channel) are not traced.
    pub min_weight: f32,
    /// Exposure multiplier applied before the sRGB transfer of 8-bit output.
    pub exposure: f32,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            ambient: Vec3::splat(0.05),
            background: Vec3::ZERO,
            max_depth: 6,
            min_weight: 1.0 / 512.0,
            exposure: 1.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Where it came from, for messages ("<default>" for the built-in one).
    pub source: PathBuf,
    pub camera: Camera,
    pub settings: Settings,
    pub lights: Vec<Light>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    /// Texture names, as the scene file gave them (for writing it back).
    pub texture_names: Vec<String>,
    slots: Vec<Slot>,
    free: Vec<u32>,
    names: HashMap<String, u32>,
}

/// The built-in default scene: the paper's Plate A, three spheres.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/three_spheres.toml");

impl Scene {
    pub fn new(source: PathBuf, camera: Camera, settings: Settings) -> Self {
        Scene {
            source,
            camera,
            settings,
            lights: Vec::new(),
            materials: Vec::new(),
            textures: Vec::new(),
            texture_names: Vec::new(),
            slots: Vec::new(),
            free: Vec::new(),
            names: HashMap::new(),
        }
    }

    /// Loads a scene by extension: `.nff` is NFF, anything else TOML.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let bytes = read_file(path, "scene")?;
        let text = utf8(&bytes, path)?;
        let is_nff = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("nff"));
        if is_nff { nff::parse(text, path) } else { toml::parse(text, path) }
    }

    /// Parses TOML scene text; relative paths (textures, meshes) resolve
    /// against `origin`'s folder.
    pub fn from_toml(text: &str, origin: &Path) -> Result<Scene, SceneError> {
        toml::parse(text, origin)
    }

    pub fn from_nff(text: &str, origin: &Path) -> Result<Scene, SceneError> {
        nff::parse(text, origin)
    }

    pub fn default_scene() -> Scene {
        toml::parse(DEFAULT_SCENE, Path::new("<default>/three_spheres.toml"))
            .expect("the built-in scene is valid (tested)")
    }

    /// The scene as TOML that [`Scene::from_toml`] reads back to an equal
    /// scene (objects in slot order; texture and mesh paths relative to
    /// `dir`, the folder the text will be written to).
    pub fn to_toml(&self, dir: &Path) -> String {
        write::scene(self, dir)
    }

    /// Adds an object in a free slot; fails if the name is taken.
    /// Fails too if it reaches beyond MAX_COORD of the origin.
    pub fn add_object(&mut self, obj: Object) -> Result<ObjectId, String> {
        if self.names.contains_key(&obj.name) {
            return Err(format!("an object named {:?} already exists", obj.name));
        }
        if !within_limits(&obj.prim.bounds()) {
            return Err(format!("object {:?} reaches beyond {MAX_COORD:e} of the origin", obj.name));
        }
        let slot = match self.free.pop() {
            Some(s) => {
                let e = &mut self.slots[s as usize];
                e.generation += 1;
                e.object = Some(obj);
                s
            }
            None => {
                self.slots.push(Slot { generation: 0, object: Some(obj) });
                (self.slots.len() - 1) as u32
            }
        };
        let name = self.slots[slot as usize].object.as_ref().expect("just set").name.clone();
        self.names.insert(name, slot);
        Ok(self.id(slot).expect("live"))
    }

    /// Removes the object in a slot, freeing the slot for a later object
    /// of the next generation.
    pub fn remove_object(&mut self, slot: u32) -> Option<Object> {
        let o = self.slots.get_mut(slot as usize)?.object.take()?;
        self.names.remove(&o.name);
        self.free.push(slot);
        Some(o)
    }

    /// The live object in a slot. Slots come from hits and from iterating
    /// the scene, which name live objects only.
    #[inline]
    pub fn object(&self, slot: u32) -> &Object {
        self.slots[slot as usize].object.as_ref().expect("a live object slot")
    }

    /// Live objects, mutable: for building scenes (edits go through
    /// [`Scene::apply`], which reports what changed).
    pub fn objects_mut(&mut self) -> impl Iterator<Item = (u32, &mut Object)> + '_ {
        self.slots.iter_mut().enumerate().filter_map(|(i, s)| s.object.as_mut().map(|o| (i as u32, o)))
    }

    pub(crate) fn object_mut(&mut self, slot: u32) -> &mut Object {
        self.slots[slot as usize].object.as_mut().expect("a live object slot")
    }

    /// The object an id names, if it is still there.
    pub fn get(&self, id: ObjectId) -> Option<&Object> {
        let s = self.slots.get(id.slot as usize)?;
        if s.generation == id.generation { s.object.as_ref() } else { None }
    }

    pub fn id(&self, slot: u32) -> Option<ObjectId> {
        let s = self.slots.get(slot as usize)?;
        s.object.as_ref().map(|_| ObjectId { slot, generation: s.generation })
    }

    /// Live objects with their slots, in slot order.
    pub fn objects(&self) -> impl Iterator<Item = (u32, &Object)> + '_ {
        self.slots.iter().enumerate().filter_map(|(i, s)| s.object.as_ref().map(|o| (i as u32, o)))
    }

    /// Number of slots (live or free): per-slot tables have this length.
    pub fn slot_count(&self) -> usize {
        self.slots.len()
    }

    /// Number of live objects.
    pub fn object_count(&self) -> usize {
        self.names.len()
    }

    pub fn object_id(&self, name: &str) -> Option<ObjectId> {
        self.names.get(name).and_then(|&s| self.id(s))
    }

    pub fn bounds(&self) -> Aabb {
        self.objects().fold(Aabb::EMPTY, |b, (_, o)| b.union(o.prim.bounds()))
    }

    /// The scene's size for the tracer's spawn offsets: the largest
    /// coordinate of its bounds, rounded up to a power of two, so that most
    /// edits leave it (and every traced pixel) as it was; 0 for an empty
    /// scene.
    pub fn scale(&self) -> f32 {
        let b = self.bounds();
        let s = crate::math::max_abs(b.min).max(crate::math::max_abs(b.max));
        if s.is_finite() && s > 0.0 { 2f32.powi(s.log2().ceil() as i32) } else { 0.0 }
    }

    /// Primitives as an acceleration structure counts them (mesh triangles).
    pub fn primitive_count(&self) -> usize {
        self.objects().map(|(_, o)| o.prim.leaf_count()).sum()
    }

    pub fn has_transparency(&self) -> bool {
        self.objects().any(|(_, o)| self.materials[o.material].is_transparent())
    }

    /// The material of the object in a slot.
    #[inline]
    pub fn material_of(&self, slot: u32) -> &Material {
        &self.materials[self.object(slot).material]
    }

    /// Diffuse reflectance at texture coordinate uv.
    pub fn diffuse(&self, m: &Material, uv: Vec2) -> Vec3 {
        match m.texture {
            Some(t) => m.diffuse * self.textures[t].eval(uv),
            None => m.diffuse,
        }
    }

    /// The range of diffuse reflectance a material can give, per channel.
    pub fn diffuse_range(&self, m: &Material) -> (Vec3, Vec3) {
        match m.texture {
            Some(t) => (m.diffuse * self.textures[t].min(), m.diffuse * self.textures[t].max()),
            None => (m.diffuse, m.diffuse),
        }
    }
}

/// The bytes of a file the scene reader takes (`what`: scene, edit
/// script, ...), or an error naming it.
pub(crate) fn read_file(path: &Path, what: &str) -> Result<Vec<u8>, SceneError> {
    std::fs::read(path).map_err(|e| SceneError {
        file: path.to_path_buf(),
        line: 0,
        column: 0,
        message: format!("cannot read {what}: {e}"),
    })
}

/// The text of a scene or edit file, or an error naming the line and
/// column of the first byte that is not UTF-8.
pub(crate) fn utf8<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a str, SceneError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let good = &bytes[..e.valid_up_to()];
        let text = std::str::from_utf8(good).expect("valid up to here");
        let (line, column) = line_col(text, text.len());
        SceneError {
            file: path.to_path_buf(),
            line,
            column,
            message: format!("not UTF-8 text (byte 0x{:02x})", bytes[e.valid_up_to()]),
        }
    })
}

#[cfg(test)]
mod tests;
