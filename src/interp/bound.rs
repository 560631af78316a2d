//! Test 4 as a bound rather than a sample, where it is done so far: on a
//! flat part of a matte surface, whose radiance is ρd·D with
//! D = ambient + Σ_lights colour · falloff(r) · cos θ over the lights the
//! cell's ray tree sees (tests 1–3 proved the tree holds on every ray).
//! Quadrilinear interpolation over a cell with local coordinates
//! u ∈ [0, 1]^4 errs by at most ⅛ Σ_k sup |∂²D/∂u_k²| (each 1D linear
//! interpolation errs by ⅛ h² sup |f''| and the tensor-product steps do not
//! amplify errors); the second derivatives are bounded over the whole cell
//! by interval arithmetic on second-order jets along each axis. With
//! ρd ≤ 1 per channel, err_D ≤ ε·max(D_lo, τ) gives
//! |L_interp − L| ≤ ε·max(L, τ) for every ray of the cell.
//!
//! Intervals are in f64 and widened after every operation far beyond f64
//! rounding; f32 rounding of the tracer itself and the spawn offset's
//! variation over a cell (a relative 1e-4 of the coordinates) are below
//! what the bound keeps in reserve ([`RESERVE`]).

use super::line_space::{FacePair, LineSpace};
use super::linetree::Cell;
use crate::scene::Scene;
use crate::trace::ray_tree::{PiNode, RayTree};
use glam::Vec3;
use std::ops::{Add, Mul, Neg, Sub};

/// Fraction of ε the bound may use; the rest absorbs f32 rounding and the
/// spawn offset.
pub const RESERVE: f64 = 0.9;

/// A closed interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iv {
    pub lo: f64,
    pub hi: f64,
}

/// Relative widening after each operation.
const WIDEN: f64 = 1e-12;

impl Iv {
    pub fn new(lo: f64, hi: f64) -> Self {
        Iv { lo, hi }.widen()
    }

    pub fn point(x: f64) -> Self {
        Iv { lo: x, hi: x }
    }

    fn widen(self) -> Self {
        let m = self.lo.abs().max(self.hi.abs()) * WIDEN + f64::MIN_POSITIVE;
        Iv { lo: self.lo - m, hi: self.hi + m }
    }

    /// The largest magnitude in the interval.
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    pub fn positive(self) -> bool {
        self.lo > 0.0
    }

    fn scale(self, k: f64) -> Iv {
        self.mul(Iv::point(k))
    }

    /// 1/x for an interval that excludes 0 (None otherwise).
    fn recip(self) -> Option<Iv> {
        (self.lo > 0.0 || self.hi < 0.0).then(|| Iv { lo: 1.0 / self.hi, hi: 1.0 / self.lo }.widen())
    }

    fn sqrt(self) -> Option<Iv> {
        (self.lo > 0.0).then(|| Iv { lo: self.lo.sqrt(), hi: self.hi.sqrt() }.widen())
    }
}

impl Add for Iv {
    type Output = Iv;
    fn add(self, o: Iv) -> Iv {
        Iv { lo: self.lo + o.lo, hi: self.hi + o.hi }.widen()
    }
}

impl Neg for Iv {
    type Output = Iv;
    fn neg(self) -> Iv {
        Iv { lo: -self.hi, hi: -self.lo }
    }
}

impl Sub for Iv {
    type Output = Iv;
    fn sub(self, o: Iv) -> Iv {
        self + -o
    }
}

impl Mul for Iv {
    type Output = Iv;
    fn mul(self, o: Iv) -> Iv {
        let p = [self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi];
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Iv { lo, hi }.widen()
    }
}

/// A value with its first and second derivative along one direction, each
/// an interval over the cell.
#[derive(Clone, Copy, Debug)]
pub struct Jet {
    pub v: Iv,
    pub d: Iv,
    pub dd: Iv,
}

impl Jet {
    pub fn constant(x: f64) -> Self {
        Jet { v: Iv::point(x), d: Iv::point(0.0), dd: Iv::point(0.0) }
    }

    pub fn scale(self, k: f64) -> Jet {
        Jet { v: self.v.scale(k), d: self.d.scale(k), dd: self.dd.scale(k) }
    }

    /// (1/f)' = −f'/f², (1/f)'' = 2f'²/f³ − f''/f².
    pub fn recip(self) -> Option<Jet> {
        let r = self.v.recip()?;
        let r2 = r * r;
        Some(Jet { v: r, d: -(self.d * r2), dd: (self.d * self.d * r2 * r).scale(2.0) - self.dd * r2 })
    }

    /// (√f)' = f'/(2√f), (√f)'' = f''/(2√f) − f'²/(4 f√f).
    pub fn sqrt(self) -> Option<Jet> {
        let s = self.v.sqrt()?;
        let is = s.recip()?;
        Some(Jet {
            v: s,
            d: (self.d * is).scale(0.5),
            dd: (self.dd * is).scale(0.5) - (self.d * self.d * is * self.v.recip()?).scale(0.25),
        })
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet { v: self.v + o.v, d: self.d + o.d, dd: self.dd + o.dd }
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet { v: self.v - o.v, d: self.d - o.d, dd: self.dd - o.dd }
    }
}

/// (fg)'' = f''g + 2f'g' + fg''.
impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + (self.d * o.d).scale(2.0) + self.v * o.dd,
        }
    }
}

/// A point or vector of jets.
#[derive(Clone, Copy, Debug)]
struct Jet3([Jet; 3]);

impl Add for Jet3 {
    type Output = Jet3;
    fn add(self, o: Jet3) -> Jet3 {
        Jet3(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl Sub for Jet3 {
    type Output = Jet3;
    fn sub(self, o: Jet3) -> Jet3 {
        Jet3(std::array::from_fn(|i| self.0[i] - o.0[i]))
    }
}

impl Jet3 {
    fn times(self, k: Jet) -> Jet3 {
        Jet3(std::array::from_fn(|i| self.0[i] * k))
    }
    fn dot(self, n: Vec3) -> Jet {
        (0..3).fold(Jet::constant(0.0), |acc, i| acc + self.0[i].scale(n[i] as f64))
    }
    fn length_squared(self) -> Jet {
        (0..3).fold(Jet::constant(0.0), |acc, i| acc + self.0[i] * self.0[i])
    }
    fn constant(p: Vec3) -> Jet3 {
        Jet3(std::array::from_fn(|i| Jet::constant(p[i] as f64)))
    }
}

/// Whether the bound applies to a cell with this ray tree: a flat part (not
/// a mesh, whose shading normals are interpolated), a matte opaque
/// material, no transparent occluder colouring a light.
pub fn applies(scene: &Scene, object: u32, pi: &PiNode) -> bool {
    let o = &scene.objects[object as usize];
    let m = &scene.materials[o.material];
    let matte = m.specular.max_element() <= 0.0 && !m.is_reflective() && !m.is_transparent();
    let flat =
        o.prim.min_curvature_radius(pi.part).is_none() && !matches!(o.prim.shape, crate::geometry::Shape::Mesh(_));
    let clear = pi.occluders.iter().all(|(l, _)| !pi.lights.contains(l));
    matte && flat && clear && pi.reflected.is_none() && pi.refracted.is_none()
}

/// Proves (true) or cannot prove (false) that interpolating D over the cell
/// errs by at most ε·max(D, τ) per channel. `corners` are the cell's corner
/// trees; `offset` is the spawn offset at the cell (see the module note).
#[allow(clippy::too_many_arguments)]
pub fn flat_matte_within(
    scene: &Scene,
    space: &LineSpace,
    fp: FacePair,
    cell: &Cell,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    offset: f32,
    epsilon: f32,
    tau: f32,
) -> bool {
    flat_matte_error(scene, space, fp, cell, pi, corners, offset)
        .is_some_and(|(err, d_lo)| (0..3).all(|ch| err[ch] <= RESERVE * epsilon as f64 * d_lo[ch].max(tau as f64)))
}

/// Per channel, a bound on the interpolation error of D over the cell and a
/// lower bound on D there; None where the intervals cannot tell (a
/// denominator that may vanish, a light that may turn away).
pub fn flat_matte_error(
    scene: &Scene,
    space: &LineSpace,
    fp: FacePair,
    cell: &Cell,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    offset: f32,
) -> Option<([f64; 3], [f64; 3])> {
    // The part's plane n·x = k, from the corner hits (all on it).
    let n = corners[0].normal;
    let k = corners.iter().map(|t| n.dot(t.point) as f64).sum::<f64>() / 16.0;
    let (lo, hi) = cell.bounds();
    let ambient = scene.settings.ambient;
    let mut err = [0.0f64; 3];
    let mut d_lo = [ambient.x as f64, ambient.y as f64, ambient.z as f64];
    for axis in 0..4 {
        // Line coordinates over the cell, as jets along `axis`.
        let q: [Jet; 4] = std::array::from_fn(|i| Jet {
            v: Iv::new(lo[i] as f64, hi[i] as f64),
            d: Iv::point(if i == axis { (hi[i] - lo[i]) as f64 } else { 0.0 }),
            dd: Iv::point(0.0),
        });
        // The endpoints are affine in (a, b, c, d): read the map off the
        // line space at the unit points.
        let (f0, b0) = space.endpoints(fp, [0.0; 4]);
        let unit = |i: usize| {
            let mut u = [0.0f32; 4];
            u[i] = 1.0;
            let (f, b) = space.endpoints(fp, u);
            (f - f0, b - b0)
        };
        let mut front = Jet3::constant(f0);
        let mut back = Jet3::constant(b0);
        for (i, qi) in q.iter().enumerate() {
            let (df, db) = unit(i);
            front = front + Jet3(std::array::from_fn(|j| qi.scale(df[j] as f64)));
            back = back + Jet3(std::array::from_fn(|j| qi.scale(db[j] as f64)));
        }
        let w = back - front;
        // t = (k − n·o)/(n·w), the hit o + t·w; shadow and shading rays
        // leave from it lifted along n by the spawn offset.
        let inv = w.dot(n).recip()?;
        let t = (Jet::constant(k) - front.dot(n)) * inv;
        let x = front + w.times(t) + Jet3::constant(n * offset);
        let mut dd = [0.0f64; 3];
        for &l in &pi.lights {
            let light = &scene.lights[l as usize];
            let to = Jet3::constant(light.position) - x;
            let r = to.length_squared().sqrt()?;
            let [c0, c1, c2] = light.attenuation.map(|c| c as f64);
            let denom = Jet::constant(c0) + r.scale(c1) + (r * r).scale(c2);
            let cos_r = to.dot(n);
            if !cos_r.v.positive() {
                return None;
            }
            let g = cos_r * (r * denom).recip()?;
            for ch in 0..3 {
                let c = light.color[ch] as f64;
                dd[ch] += c * g.dd.mag();
                if axis == 0 {
                    d_lo[ch] += c * g.v.lo.max(0.0);
                }
            }
        }
        for ch in 0..3 {
            err[ch] += dd[ch] / 8.0;
        }
    }
    Some((err, d_lo))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jets_bound_the_derivatives_of_sampled_functions() {
        // f(s) = sqrt(1 + s²) / (2 + s) over s ∈ [0.2, 0.9]: its value,
        // first and second derivatives at sampled s lie in the jet's bounds.
        let s = Jet { v: Iv::new(0.2, 0.9), d: Iv::point(1.0), dd: Iv::point(0.0) };
        let f =
            |s: Jet| s.mul(s).add(Jet::constant(1.0)).sqrt().unwrap().mul(s.add(Jet::constant(2.0)).recip().unwrap());
        let j = f(s);
        let g = |x: f64| (1.0 + x * x).sqrt() / (2.0 + x);
        for i in 0..=100 {
            let x = 0.2 + 0.7 * i as f64 / 100.0;
            let h = 1e-4;
            let d = (g(x + h) - g(x - h)) / (2.0 * h);
            let dd = (g(x + h) - 2.0 * g(x) + g(x - h)) / (h * h);
            assert!(j.v.lo <= g(x) && g(x) <= j.v.hi);
            assert!(j.d.lo - 1e-6 <= d && d <= j.d.hi + 1e-6, "{d} not in {:?}", j.d);
            assert!(j.dd.lo - 1e-4 <= dd && dd <= j.dd.hi + 1e-4, "{dd} not in {:?}", j.dd);
        }
        // Division by an interval holding 0 is refused.
        assert!(Jet { v: Iv::new(-1.0, 1.0), d: Iv::point(1.0), dd: Iv::point(0.0) }.recip().is_none());
    }
}
