//! Scenes: camera, lights, materials, textures and named objects, read from
//! TOML (`toml.rs`, retrace's own format) or NFF (`nff.rs`, the Standard
//! Procedural Databases). Every value is validated at load: a scene that
//! loads can be rendered without a panic or a NaN.

mod nff;
mod texture;
mod toml;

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
        }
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
}

impl EyeRays {
    /// The ray through image point (x, y), in pixels from the top left.
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let sx = (2.0 * x / self.width - 1.0) * self.half * self.aspect;
        let sy = (1.0 - 2.0 * y / self.height) * self.half;
        Ray::new(self.eye, (self.w + self.u * sx + self.v * sy).normalize())
    }
}

/// A point light. `color` already includes the intensity; irradiance at
/// distance r is color / (c + l·r + q·r²) with attenuation (c, l, q).
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub name: String,
    pub position: Vec3,
    pub color: Vec3,
    pub attenuation: [f32; 3],
}

impl Light {
    pub fn falloff(&self, r: f32) -> f32 {
        let [c, l, q] = self.attenuation;
        1.0 / (c + l * r + q * r * r)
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
}

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    pub prim: Primitive,
    pub material: usize,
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
    pub objects: Vec<Object>,
    names: HashMap<String, usize>,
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
            objects: Vec::new(),
            names: HashMap::new(),
        }
    }

    /// Loads a scene by extension: `.nff` is NFF, anything else TOML.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: path.to_path_buf(),
            line: 0,
            column: 0,
            message: format!("cannot read scene: {e}"),
        })?;
        let is_nff = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("nff"));
        if is_nff { nff::parse(&text, path) } else { toml::parse(&text, path) }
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

    /// Adds an object; fails if the name is taken.
    pub fn add_object(&mut self, obj: Object) -> Result<usize, String> {
        if self.names.contains_key(&obj.name) {
            return Err(format!("an object named {:?} already exists", obj.name));
        }
        let id = self.objects.len();
        self.names.insert(obj.name.clone(), id);
        self.objects.push(obj);
        Ok(id)
    }

    pub fn object_id(&self, name: &str) -> Option<usize> {
        self.names.get(name).copied()
    }

    pub fn bounds(&self) -> Aabb {
        self.objects.iter().fold(Aabb::EMPTY, |b, o| b.union(o.prim.bounds()))
    }

    /// Primitives as an acceleration structure counts them (mesh triangles).
    pub fn primitive_count(&self) -> usize {
        self.objects.iter().map(|o| o.prim.leaf_count()).sum()
    }

    pub fn has_transparency(&self) -> bool {
        self.objects.iter().any(|o| self.materials[o.material].is_transparent())
    }

    /// Diffuse reflectance at texture coordinate uv.
    pub fn diffuse(&self, m: &Material, uv: Vec2) -> Vec3 {
        match m.texture {
            Some(t) => m.diffuse * self.textures[t].eval(uv),
            None => m.diffuse,
        }
    }
}

#[cfg(test)]
mod tests;
