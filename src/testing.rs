//! One seeded generator for tests, benchmarks and scene generators (a
//! permuted congruential generator, PCG-XSH-RR): the same seed gives the
//! same numbers on every machine; and the random scenes tests draw.

use crate::geometry::{Cuboid, Frustum, Mesh, Primitive, Shape, Sphere, Triangle};
use crate::scene::{Object, Scene};
use glam::Vec3;
use std::path::Path;

#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        let mut r = Rng(seed.wrapping_add(0x9E37_79B9_7F4A_7C15));
        r.u32();
        r
    }

    pub fn u32(&mut self) -> u32 {
        let x = self.0;
        self.0 = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let xorshifted = (((x >> 18) ^ x) >> 27) as u32;
        xorshifted.rotate_right((x >> 59) as u32)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.u32() as u64 * n as u64) >> 32) as usize
    }

    /// Each component uniform in [-s, s).
    pub fn vec3(&mut self, s: f32) -> Vec3 {
        Vec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
}

/// How many times over the randomised tests run: RETRACE_STRESS=N, 1 by
/// default.
pub fn stress() -> u64 {
    std::env::var("RETRACE_STRESS").ok().and_then(|v| v.parse().ok()).unwrap_or(1)
}

// Random scenes for the tests of edits and of the block pass.

const MATERIALS: &str = "\
[textures.tiles]\nkind = \"checker\"\nscale = 4\na = 0.8\nb = 0.3\n\
[materials.floor]\ntexture = \"tiles\"\ndiffuse = 0.8\n\
[materials.matte]\ndiffuse = [0.6, 0.5, 0.3]\n\
[materials.gloss]\ndiffuse = [0.3, 0.4, 0.6]\nspecular = 0.25\nroughness = 0.15\n\
[materials.mirror]\ndiffuse = 0.1\nreflect = 0.7\n\
[materials.glass]\ndiffuse = 0.05\ntransmit = [0.7, 0.8, 0.7]\nior = 1.4\n";

/// A primitive of a random kind at a random place over the floor.
pub fn random_prim(r: &mut Rng) -> Primitive {
    let c = Vec3::new(r.range(-2.5, 2.5), r.range(0.3, 2.0), r.range(-2.0, 2.5));
    let s = r.range(0.3, 0.8);
    match r.below(5) {
        0 => Primitive::new(Shape::Sphere(Sphere { center: c, radius: s }), None),
        // An octahedron: Embree's own triangles, not a user primitive.
        4 => {
            let v = |x: f32, y: f32, z: f32| c + Vec3::new(x, y, z) * s;
            let (top, bottom) = (v(0.0, 1.0, 0.0), v(0.0, -1.0, 0.0));
            let ring = [v(1.0, 0.0, 0.0), v(0.0, 0.0, 1.0), v(-1.0, 0.0, 0.0), v(0.0, 0.0, -1.0)];
            let triangles = (0..4)
                .flat_map(|i| {
                    let (a, b) = (ring[i], ring[(i + 1) % 4]);
                    [[top, b, a], [bottom, a, b]]
                })
                .map(|p| Triangle { p, n: None, uv: None })
                .collect();
            Primitive::new(Shape::Mesh(Mesh { triangles }), None)
        }
        1 => {
            let shape = Shape::Cuboid(Cuboid { min: -Vec3::splat(s), max: Vec3::splat(s) });
            let m = crate::math::Xform::new(glam::Affine3A::from_rotation_translation(
                glam::Quat::from_rotation_y(r.range(0.0, 1.5)),
                c,
            ));
            Primitive::new(shape, m)
        }
        2 => {
            let f = Frustum::new(c - Vec3::Y * s, s * 0.6, c + Vec3::Y * s, s * 0.6, true).expect("a cylinder");
            Primitive::new(Shape::Frustum(f), None)
        }
        _ => {
            let f = Frustum::new(c - Vec3::Y * s, s, c + Vec3::Y * s, s * 0.2, true).expect("a cone");
            Primitive::new(Shape::Frustum(f), None)
        }
    }
}

pub fn material(scene: &Scene, r: &mut Rng) -> usize {
    let names = ["matte", "matte", "gloss", "gloss", "mirror", "glass"];
    let n = names[r.below(names.len())];
    scene.materials.iter().position(|m| m.name == n).expect("defined")
}

/// A small random scene: a textured floor, a few objects of every kind
/// and material (mirrors and glass among them), one or two lights.
pub fn random_scene(r: &mut Rng) -> Scene {
    let mut text = String::from(
        "[camera]\neye = [0, 3, -8]\nlook_at = [0, 0.8, 0]\nfov = 45\n[settings]\nambient = 0.06\nmax_depth = 4\n",
    );
    for i in 0..1 + r.below(2) {
        text += &format!(
            "[[lights]]\nname = \"l{i}\"\nposition = [{}, {}, {}]\nintensity = {}\n",
            r.range(-4.0, 4.0),
            r.range(4.0, 7.0),
            r.range(-5.0, 2.0),
            r.range(0.6, 1.2)
        );
    }
    text += MATERIALS;
    text +=
        "[[objects]]\nname = \"floor\"\nmaterial = \"floor\"\ntype = \"box\"\nmin = [-5, -0.2, -5]\nmax = [5, 0, 5]\n";
    let mut s = Scene::from_toml(&text, Path::new("random.toml")).expect("a valid scene");
    for i in 0..3 + r.below(4) {
        let m = material(&s, r);
        s.add_object(Object { name: format!("o{i}"), prim: random_prim(r), material: m }).expect("unique");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_uniform_and_repeatable() {
        let mut a = Rng::new(3);
        let mut b = Rng::new(3);
        let xs: Vec<f32> = (0..10_000).map(|_| a.f32()).collect();
        assert!(xs.iter().zip((0..10_000).map(|_| b.f32())).all(|(x, y)| *x == y));
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        let mut counts = [0; 7];
        for _ in 0..7000 {
            counts[a.below(7)] += 1;
        }
        assert!(counts.iter().all(|&c| (850..1150).contains(&c)), "{counts:?}");
    }
}
