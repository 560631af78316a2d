//! Test 4 as a bound rather than a sample, where it is done so far: on a
//! flat part, a sphere or a cylinder's side of a surface that casts no
//! mirror or refracted ray, radiance
//! is ρd·D + R with D = ambient + Σ colour · falloff(r) · cos θi and R
//! Ward's specular lobe, over the lights the cell's ray tree sees (tests
//! 1–3 proved the tree holds on every ray). Quadrilinear interpolation
//! over a cell with local coordinates u ∈ [0, 1]^4 errs by at most
//! ⅛ Σ_k sup |∂²f/∂u_k²| (each 1D linear interpolation errs by
//! ⅛ h² sup |f''| and the tensor-product steps do not amplify errors); the
//! second derivatives of D and R are bounded over the whole cell by
//! interval arithmetic on second-order jets along each axis. Each light's
//! term is also bounded by its whole range over the cell (the interpolant
//! is a convex combination of corner values), whichever is smaller: far
//! from a highlight the lobe is small everywhere and its curvature bound
//! loose. ρd (a
//! texture) is exact per pixel, so the check covers every ρd the material
//! can give ([`CellBound::within`]).
//!
//! Intervals are in f64 and widened after every operation far beyond f64
//! rounding; f32 rounding of the tracer itself and the spawn offset's
//! variation over a cell (a relative 1e-4 of the coordinates) are below
//! what the bound keeps in reserve ([`RESERVE`]).

use super::linetree::Cell;
use crate::geometry::line_space::{FacePair, LineSpace};
use crate::scene::Scene;
use crate::trace::ray_tree::{BACKGROUND, Interner, PiNode, RayTree};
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
        self * Iv::point(k)
    }

    /// x², which unlike x·x knows it is never negative.
    fn square(self) -> Iv {
        let (a, b) = (self.lo * self.lo, self.hi * self.hi);
        let lo = if self.lo <= 0.0 && self.hi >= 0.0 { 0.0 } else { a.min(b) };
        let w = Iv { lo, hi: a.max(b) }.widen();
        Iv { lo: w.lo.max(0.0), hi: w.hi }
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

    /// (f²)' = 2ff', (f²)'' = 2(f'² + ff'').
    pub fn square(self) -> Jet {
        Jet { v: self.v.square(), d: (self.v * self.d).scale(2.0), dd: (self.d.square() + self.v * self.dd).scale(2.0) }
    }

    /// The same jet knowing its value is at least `x` (as tan² ≥ 0): an
    /// interval's width can reach below what the quantity can be, and an
    /// exponential after it would blow that up.
    pub fn at_least(self, x: f64) -> Jet {
        Jet { v: Iv { lo: self.v.lo.max(x), hi: self.v.hi.max(x) }, ..self }
    }

    /// (e^f)' = f'·e^f, (e^f)'' = (f'' + f'²)·e^f.
    pub fn exp(self) -> Jet {
        let e = Iv::new(self.v.lo.exp(), self.v.hi.exp());
        Jet { v: e, d: self.d * e, dd: (self.dd + self.d * self.d) * e }
    }

    /// (1/f)' = −f'/f², (1/f)'' = 2f'²/f³ − f''/f².
    pub fn recip(self) -> Option<Jet> {
        let r = self.v.recip()?;
        let r2 = r.square();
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

/// A point or vector affine in the line coordinates: at0 + Σ q_i·per_i.
struct Affine {
    at0: Vec3,
    per: [Vec3; 4],
}

impl Affine {
    /// c0 + Σ c_i·q_i in one pass (it runs for every coordinate of every
    /// axis of every cell the bound tries): each part's ends summed, widened
    /// by the terms' size, which covers the rounding of the sums.
    fn jet(c0: f64, c: [f64; 4], q: &[Jet; 4]) -> Jet {
        let part = |at0: f64, of: fn(&Jet) -> Iv| {
            let (mut lo, mut hi, mut size) = (at0, at0, at0.abs());
            for i in 0..4 {
                let x = of(&q[i]);
                let (a, b) = (x.lo * c[i], x.hi * c[i]);
                lo += a.min(b);
                hi += a.max(b);
                size += a.abs().max(b.abs());
            }
            let m = size * WIDEN + f64::MIN_POSITIVE;
            Iv { lo: lo - m, hi: hi + m }
        };
        Jet { v: part(c0, |j| j.v), d: part(0.0, |j| j.d), dd: part(0.0, |j| j.dd) }
    }

    fn jet3(&self, q: &[Jet; 4]) -> Jet3 {
        Jet3(std::array::from_fn(|j| Affine::jet(self.at0[j] as f64, self.per.map(|p| p[j] as f64), q)))
    }

    /// n·x, itself affine.
    fn dot(&self, n: Vec3, q: &[Jet; 4]) -> Jet {
        let d = |p: Vec3| p.as_dvec3().dot(n.as_dvec3());
        Affine::jet(d(self.at0), self.per.map(d), q)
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
    fn dot_j(self, o: Jet3) -> Jet {
        (0..3).fold(Jet::constant(0.0), |acc, i| acc + self.0[i] * o.0[i])
    }
    fn cross(self, o: Jet3) -> Jet3 {
        let (a, b) = (self.0, o.0);
        Jet3([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
    }
    fn length_squared(self) -> Jet {
        (0..3).fold(Jet::constant(0.0), |acc, i| acc + self.0[i].square())
    }
    fn constant(p: Vec3) -> Jet3 {
        Jet3(std::array::from_fn(|i| Jet::constant(p[i] as f64)))
    }
}

/// Whether the bound applies to a cell with this ray tree: a flat part (not
/// a mesh, whose shading normals are interpolated) of an opaque surface
/// that reflects no mirror ray, no transparent occluder colouring a light.
pub fn applies(scene: &Scene, object: u32, pi: &PiNode) -> bool {
    let o = &scene.object(object);
    let m = &scene.materials[o.material];
    let local = !m.is_reflective() && !m.is_transparent();
    let clear = pi.occluders.iter().all(|(l, _)| !pi.lights.contains(l));
    local && clear && pi.reflected.is_none() && pi.refracted.is_none() && curved(scene, object, pi.part).is_some()
}

/// The surface of a part, as the bound knows it.
#[derive(Clone, Copy, Debug)]
enum Part {
    /// A flat part: its plane is taken from the corner hits.
    Flat,
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// The side of a cylinder: a point of its axis, the unit axis.
    Cylinder {
        base: Vec3,
        axis: Vec3,
        radius: f32,
    },
}

/// The part's surface, if the bound handles it: flat parts (not meshes,
/// whose shading normals are interpolated), untransformed spheres and
/// cylinder sides.
fn curved(scene: &Scene, object: u32, part: u32) -> Option<Part> {
    use crate::geometry::Shape;
    let prim = &scene.object(object).prim;
    match &prim.shape {
        Shape::Mesh(_) => None,
        _ if prim.min_curvature_radius(part).is_none() => Some(Part::Flat),
        Shape::Sphere(s) if prim.xform.is_none() => Some(Part::Sphere { center: s.center, radius: s.radius }),
        Shape::Frustum(f) if prim.xform.is_none() && part == 0 && f.r0 == f.r1 => {
            Some(Part::Cylinder { base: f.base, axis: f.axis(), radius: f.r0 })
        }
        _ => None,
    }
}

/// What the bound finds over a cell, per channel: the interpolation error
/// of D and of the rest R (the specular lobe), and lower bounds of both.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CellBound {
    pub err_d: [f64; 3],
    pub d_lo: [f64; 3],
    pub err_r: [f64; 3],
    pub r_lo: [f64; 3],
}

impl CellBound {
    /// Whether |ρd·ΔD + ΔR| ≤ ε·max(ρd·D + R, τ) for every ρd in
    /// [0, ρd_max]. Both sides are piecewise linear in ρd (the right with a
    /// kink where ρd·D_lo + R_lo = τ), so the ends and the kink suffice.
    pub fn within(&self, rho_max: Vec3, epsilon: f32, tau: f32) -> bool {
        let (eps, tau) = (RESERVE * epsilon as f64, tau as f64);
        (0..3).all(|ch| {
            let (ed, dl, er, rl, rm) =
                (self.err_d[ch], self.d_lo[ch], self.err_r[ch], self.r_lo[ch], rho_max[ch] as f64);
            let ok = |rho: f64| rho * ed + er <= eps * (rho * dl + rl).max(tau);
            let kink = if dl > 0.0 { (tau - rl) / dl } else { -1.0 };
            ok(0.0) && ok(rm) && (!(0.0..rm).contains(&kink) || ok(kink))
        })
    }

    /// The diffuse reflectance [lo, hi] ⊇ [0, ρd_max] for which the bound
    /// still holds, per channel (call after `within` said yes).
    pub fn rho_range(&self, rho_max: Vec3, epsilon: f32, tau: f32) -> (Vec3, Vec3) {
        let (eps, tau) = (RESERVE * epsilon as f64, tau as f64);
        let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ZERO);
        for ch in 0..3 {
            let (ed, dl, er, rl) = (self.err_d[ch], self.d_lo[ch], self.err_r[ch], self.r_lo[ch]);
            let g = |rho: f64| rho * ed + er - eps * (rho * dl + rl).max(tau);
            let kink = if dl > 0.0 { (tau - rl) / dl } else { -1.0 };
            let cap = super::predicate::RHO_CAP;
            match super::deps::feasible(g, &[kink], 0.0, (rho_max[ch] as f64).min(cap), cap) {
                Some((l, h)) => (lo[ch], hi[ch]) = (l as f32, h as f32),
                None => (lo[ch], hi[ch]) = (f32::INFINITY, f32::NEG_INFINITY),
            }
        }
        (lo, hi)
    }
}

/// The largest diffuse reflectance a material's texture can give.
pub fn rho_max(scene: &Scene, object: u32) -> Vec3 {
    let m = &scene.materials[scene.object(object).material];
    match m.texture {
        Some(t) => m.diffuse * scene.textures[t].max(),
        None => m.diffuse,
    }
}

/// Bounds the interpolation error over the cell, or None where the
/// intervals cannot tell (a denominator that may vanish, a light or the
/// viewer that may cross the horizon, a half vector that may turn away).
/// `corners` are the cell's corner trees; `offset` is the spawn offset at
/// the cell (see the module note). Also each light's term, in the order of
/// the tree's lights: the bound is their sum with the ambient's lower bound
/// (relighting scales them, `super::relight`). None too where `accept`
/// refuses the bound: it is asked after each axis as well, since the
/// error only grows with the axes still to come, so a hopeless cell stops
/// early.
#[allow(clippy::too_many_arguments)]
pub fn flat_error(
    scene: &Scene,
    space: &LineSpace,
    fp: FacePair,
    cell: &Cell,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    offset: f32,
    accept: &dyn Fn(&CellBound) -> bool,
) -> Option<(CellBound, Vec<CellBound>)> {
    let part = curved(scene, pi.object, pi.part)?;
    let (n0, k) = plane_of(corners);
    let surface = Surface { part, n0, k };
    let (lo, hi) = cell.bounds();
    let q: [Iv; 4] = std::array::from_fn(|i| Iv::new(lo[i] as f64, hi[i] as f64));
    let width: [f64; 4] = std::array::from_fn(|i| (hi[i] - lo[i]) as f64);
    let sups = box_sups(scene, space, fp, &surface, pi, q, width, offset, &|s| accept(&total(scene, s).0))?;
    let (out, terms) = total(scene, &sups);
    accept(&out).then_some((out, terms))
}

/// Whether some line of the cell meets a flat part where the mirror
/// direction runs to a light (the peak of its highlight), for the lights
/// the tree sees but `skip` (those a partial interpolant leaves to its
/// pixels); None if the part is not flat. Such a line runs through the
/// light's mirror image in the part's plane, and a line of a face pair
/// crosses the plane through that image parallel to the faces at a point
/// affine in (a, c) along one axis and in (b, d) along the other
/// (`LineSpace::endpoints`), so the answer is two interval checks, exact.
pub fn holds_mirror_line(
    scene: &Scene,
    space: &LineSpace,
    fp: FacePair,
    cell: &Cell,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    skip: u32,
) -> Option<bool> {
    Some(mirror_sights(scene, space, fp, cell, pi, corners, skip)?.iter().any(|m| m.miss == 0.0))
}

/// Whether test 4's sampled rays may miss a highlight in the cell: its
/// peak lies on one of a flat part's lines (`holds_mirror_line`), or the
/// cell is coarse against the lobe and the lobe may still matter in it.
/// - Coarse: its lines' mirror directions spread over more than
///   `RESOLVED` lobe widths α, so test rays a quarter of the cell apart
///   are more than 2α apart, where the lobe, e^(−ψ²/4α²) near its peak in
///   the angle ψ between mirror direction and light, is √2·α wide.
/// - Matters: the lobe's largest value over the cell, at the ψ by which its
///   lines come nearest the light (the half vector then turns from the
///   normal by about ψ/2 at least, and the lobe falls as e^(−tan²(ψ/2)/α²)),
///   may exceed a quarter of the error allowed (`allowance`, ε·max(L, τ)
///   at the dimmest corner). The geometric factor √(cos θi/cos θo)/falloff
///   is taken as twice its largest at the corners.
///
/// On a flat part ψ and the spread are found from the lines' crossings of
/// the plane through the light's mirror image (`mirror_sights`); on any
/// other (spheres, cylinders, cones, transformed or meshed parts), from the
/// corners alone (`corner_sights`).
/// What it closed: the peak between the test rays put a glossy floor 112
/// pixels over the bound; near the cell but outside it, the flank's rise
/// between them put 20 of 1 500 random floors 1 to 63 pixels over, all in
/// cells 16 to 52 widths across whose peak lay 1.8 to 5.8 widths away, and
/// 3 of 2 000 random glossy spheres 1 to 7 pixels over, and 2 of 1 000
/// cones a pixel each (before the corners' check reached beyond spheres
/// and cylinders). Such a cell is split until its test rays resolve the
/// lobe, or the lobe no longer matters there.
#[allow(clippy::too_many_arguments)]
pub fn lobe_unresolved(
    scene: &Scene,
    space: &LineSpace,
    fp: FacePair,
    cell: &Cell,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    skip: u32,
    allowance: f64,
) -> bool {
    let sights = match mirror_sights(scene, space, fp, cell, pi, corners, skip) {
        Some(flat) => flat,
        None => corner_sights(scene, pi, corners, skip),
    };
    lobe_matters(scene, pi, corners, &sights, allowance)
}

/// `lobe_unresolved` and `falloff_unresolved` along the cell's mirror and
/// refraction arcs, where the corners' trees have them: their test rays
/// are as far apart there, and a sharp highlight seen in a mirror floor
/// put 28 of 1 000 random frames 1 to 5 pixels over the bound (0.31
/// against 50.3 at worst). Each arc's allowance grows by the inverse of
/// the reflectance or transmittance that scales what it sees; the sights
/// come from the corners (`corner_sights`), on flat parts too.
pub fn arcs_unresolved(
    scene: &Scene,
    interner: &Interner,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    epsilon: f32,
    allowance: f64,
) -> bool {
    let m = &scene.materials[scene.object(pi.object).material];
    [(true, m.reflect), (false, m.transmit)].into_iter().any(|(mirror, scale)| {
        let k = scale.max_element() as f64;
        let subs = corners.iter().map(|&t| if mirror { t.reflected.as_deref() } else { t.refracted.as_deref() });
        let Some(subs) = subs.collect::<Option<Vec<&RayTree>>>() else { return false };
        let node = interner.get(subs[0].pi);
        if k <= 0.0 || node.object == BACKGROUND || subs.iter().any(|t| t.pi != subs[0].pi) {
            return false;
        }
        let subs: [&RayTree; 16] = std::array::from_fn(|i| subs[i]);
        let allowance = allowance / k;
        let glossy = scene.material_of(node.object).specular.max_element() > 0.0;
        falloff_unresolved(scene, &node, &subs, 0, epsilon, allowance)
            || (glossy && lobe_matters(scene, &node, &subs, &corner_sights(scene, &node, &subs, 0), allowance))
            || arcs_unresolved(scene, interner, &node, &subs, epsilon, allowance)
    })
}

/// Whether a peak lies on the cell's lines (flat parts, exact), or the
/// cell is coarse against a lobe that may matter (`lobe_unresolved`).
fn lobe_matters(scene: &Scene, pi: &PiNode, corners: &[&RayTree; 16], sights: &[MirrorSight], allowance: f64) -> bool {
    let m = &scene.materials[scene.object(pi.object).material];
    let alpha = m.roughness as f64;
    if sights.iter().any(|s| s.miss == 0.0) {
        return true;
    }
    sights.iter().any(|s| {
        if s.span <= RESOLVED * alpha {
            return false;
        }
        let light = &scene.lights[s.light as usize];
        let weight = (light.emission() * m.specular).max_element() as f64 / (4.0 * alpha * alpha);
        let geometry = corners.iter().map(|t| lobe_geometry(light, t)).fold(0.0, f64::max);
        let tan = (0.5 * s.miss).min(1.5).tan();
        2.0 * weight * geometry * (-(tan * tan) / (alpha * alpha)).exp() > 0.25 * allowance
    })
}

/// Whether test 4's sampled rays may miss a light's diffuse peak in the
/// cell: where a light stands near the surface, its diffuse term ρd ·
/// colour · cos θi · falloff(r) bends over distances about its distance ρ
/// to the hits (|D''| up to 3D/ρ² on each of the surface's two axes, for
/// a light that falls off as 1/r²), so between test rays a quarter of a
/// span s apart the interpolation may err by about (s/4)²/8 · 6D/ρ² more
/// than the tests saw; s ≤ 8√(ε/6)·ρ keeps that under ε·D/2. A cell wider
/// is refused while that light's largest term over it (cos θi ≤ 1, r ≥ ρ)
/// may exceed a quarter of the error allowed. A light 0.05 to 0.8 above
/// random matte floors put 41 of 1 000 frames 1 to 306 pixels over the
/// bound at ε = 0.05, every one in a sampled cell up to a quarter of the
/// grid wide; a fixed s ≤ 2ρ closed those but left one of 1 000 over at
/// ε = 0.01, and s ≤ 8√ε·ρ (|D''| taken as D/ρ²) left 15 of 2 000 random
/// scenes over at ε = 0.01 (`random_views`).
pub fn falloff_unresolved(
    scene: &Scene,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    skip: u32,
    epsilon: f32,
    allowance: f64,
) -> bool {
    let rho = rho_max(scene, pi.object).max_element();
    falloff_spans(scene, pi, corners, skip, 8.0 * (epsilon / 6.0).sqrt(), |light, near| {
        (light.emission().max_element() * rho * light.falloff(near)) as f64 > 0.25 * allowance
    })
}

/// Whether a cell is wide for a light's diffuse term though not refused
/// by `falloff_unresolved`: over half the width it allows. Its most
/// slanted lines then need test rays of their own, matte or not (a
/// coarse matte floor cell lit from 8 away, 0.30 of that across, erred
/// by 1.22 ε at ε = 0.01 on lines near the corners of its (a, c) plane,
/// which the 25 tests do not reach).
pub fn falloff_wide(scene: &Scene, pi: &PiNode, corners: &[&RayTree; 16], skip: u32, epsilon: f32) -> bool {
    falloff_spans(scene, pi, corners, skip, 4.0 * (epsilon / 6.0).sqrt(), |_, _| true)
}

/// Whether the corners' hits span more than `resolved` times the distance
/// of a kept light that `matters` at that distance.
fn falloff_spans(
    scene: &Scene,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    skip: u32,
    resolved: f32,
    matters: impl Fn(&crate::scene::Light, f32) -> bool,
) -> bool {
    let hits = crate::math::Aabb::from_points(corners.iter().map(|t| t.point));
    let span = hits.extent().length();
    pi.lights.iter().filter(|&&l| kept(skip, l)).any(|&l| {
        let light = &scene.lights[l as usize];
        let near = (light.position - light.position.clamp(hits.min, hits.max)).length();
        span > resolved * near && matters(light, near)
    })
}

/// Whether light l is the cell's to check, not one of those `skip` (a mask
/// of the first 32) leaves to its pixels.
fn kept(skip: u32, l: u32) -> bool {
    l >= 32 || skip & (1 << l) == 0
}

/// √(cos θi/cos θo)/falloff at a corner's hit: the lobe's geometric factor.
fn lobe_geometry(light: &crate::scene::Light, t: &RayTree) -> f64 {
    let to = light.position - t.point;
    let r = to.length();
    let view = (t.origin - t.point).normalize_or_zero();
    let (cos_i, cos_o) = ((to / r).dot(t.normal).abs(), view.dot(t.normal).abs().max(1e-3));
    let [c0, c1, c2] = light.attenuation;
    ((cos_i / cos_o).sqrt() / (c0 + c1 * r + c2 * r * r)) as f64
}

/// Lobe widths across a cell beyond which its test rays do not resolve a
/// highlight (`lobe_unresolved`). 4 cost the museum 1.8 points of its
/// interpolated pixels, 8 cost 1.0, and both closed every case found.
const RESOLVED: f64 = 8.0;

/// How one light's mirror image lies to a cell's lines, as angles seen
/// from their hits: how far outside their crossings of the plane through
/// the image (0 inside), and how wide those crossings spread.
struct MirrorSight {
    light: u32,
    miss: f64,
    span: f64,
}

/// The mirror sights of a curved part's cell, from its corners alone: the
/// spread of their mirror directions, and how near the light the nearest
/// comes, less half that spread (a line between the corners mirrors
/// about within it). Not exact as on a flat part.
fn corner_sights(scene: &Scene, pi: &PiNode, corners: &[&RayTree; 16], skip: u32) -> Vec<MirrorSight> {
    let mirrors: [Vec3; 16] = std::array::from_fn(|c| {
        let (t, n) = (corners[c], corners[c].normal);
        let d = (t.point - t.origin).normalize_or_zero();
        d - 2.0 * d.dot(n) * n
    });
    // Angles by their cosines: one arccosine each.
    let angle = |cos: f32| (cos.clamp(-1.0, 1.0) as f64).acos();
    let mut widest = 1.0f32;
    for i in 0..16 {
        for j in i + 1..16 {
            widest = widest.min(mirrors[i].dot(mirrors[j]));
        }
    }
    let span = angle(widest);
    let lights = pi.lights.iter().filter(|&&l| kept(skip, l));
    lights
        .map(|&l| {
            let p = scene.lights[l as usize].position;
            let nearest =
                (0..16).map(|c| mirrors[c].dot((p - corners[c].point).normalize_or_zero())).fold(-1.0, f32::max);
            // Never 0: unlike a flat part's, a curved part's peak is not
            // found exactly.
            MirrorSight { light: l, miss: (angle(nearest) - 0.5 * span).max(f64::MIN_POSITIVE), span }
        })
        .collect()
}

/// The mirror sights of the lights the tree sees but `skip`, None if the
/// part is not flat. Along each of the two axes across the face pair's
/// the crossing is affine in two line coordinates, so its range over the
/// cell is that of its four corners. Angles are taken at the corner hit
/// farthest from the image for `miss` (a line that misses the image by a
/// distance x there turns from it by at least about x/d) and at the
/// nearest for `span`.
fn mirror_sights(
    scene: &Scene,
    space: &LineSpace,
    fp: FacePair,
    cell: &Cell,
    pi: &PiNode,
    corners: &[&RayTree; 16],
    skip: u32,
) -> Option<Vec<MirrorSight>> {
    if !matches!(curved(scene, pi.object, pi.part)?, Part::Flat) {
        return None;
    }
    let (n0, k) = plane_of(corners);
    let n0 = n0.as_dvec3();
    let (lo, hi) = cell.bounds();
    let (f0, b0) = space.endpoints(fp, [0.0; 4]);
    let (f1, b1) = space.endpoints(fp, [1.0; 4]);
    let (f0, b0, f1, b1) = (f0.as_dvec3(), b0.as_dvec3(), f1.as_dvec3(), b1.as_dvec3());
    let axis = fp.axis as usize;
    let others = [(axis + 1) % 3, (axis + 2) % 3];
    let lights = pi.lights.iter().filter(|&&l| kept(skip, l));
    Some(
        lights
            .map(|&l| {
                let p = scene.lights[l as usize].position.as_dvec3();
                let image = p - n0 * (2.0 * (n0.dot(p) - k));
                let s = (image[axis] - f0[axis]) / (b0[axis] - f0[axis]);
                let (mut miss, mut span) = (0.0f64, 0.0f64);
                for (o, (i, j)) in others.into_iter().zip([(0, 2), (1, 3)]) {
                    // Along o the crossing is f0 + ((1 − s)·x + s·y)·(unit
                    // step), x the front coordinate (a or b) and y the back
                    // one (c or d).
                    let (step_f, step_b) = (f1[o] - f0[o], b1[o] - b0[o]);
                    let at = |x: f64, y: f64| f0[o] + (1.0 - s) * x * step_f + s * (b0[o] - f0[o] + y * step_b);
                    let ends = [(lo[i], lo[j]), (lo[i], hi[j]), (hi[i], lo[j]), (hi[i], hi[j])]
                        .map(|(x, y)| at(x as f64, y as f64));
                    let (min, max) =
                        ends.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| (a.min(e), b.max(e)));
                    // A relative margin for rounding: on the edge counts as
                    // inside.
                    let m = 1e-9 * (min.abs() + max.abs());
                    miss = miss.max((min - m - image[o]).max(image[o] - max - m).max(0.0));
                    span = span.max(max - min);
                }
                let d = corners.iter().map(|c| (c.point.as_dvec3() - image).length());
                let (near, far) = d.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
                MirrorSight { light: l, miss: (miss / far).atan(), span: (span / near.max(f64::MIN_POSITIVE)).atan() }
            })
            .collect(),
    )
}

/// A flat part's plane n·x = k, from the corner hits (all on it; n faces
/// the rays, as the trees record it).
fn plane_of(corners: &[&RayTree; 16]) -> (Vec3, f64) {
    let n0 = corners[0].normal;
    (n0, corners.iter().map(|t| n0.dot(t.point) as f64).sum::<f64>() / 16.0)
}

/// The cell's bound from each light's sups: their sum with the ambient's
/// lower bound, and each light's term.
fn total(scene: &Scene, sups: &[Sups]) -> (CellBound, Vec<CellBound>) {
    let ambient = scene.settings.ambient;
    let mut out = CellBound {
        err_d: [0.0; 3],
        d_lo: [ambient.x as f64, ambient.y as f64, ambient.z as f64],
        err_r: [0.0; 3],
        r_lo: [0.0; 3],
    };
    let terms: Vec<CellBound> = sups.iter().map(Sups::bound).collect();
    for t in &terms {
        for ch in 0..3 {
            out.err_d[ch] += t.err_d[ch];
            out.d_lo[ch] += t.d_lo[ch];
            out.err_r[ch] += t.err_r[ch];
            out.r_lo[ch] += t.r_lo[ch];
        }
    }
    (out, terms)
}

/// The surface the bound intersects: the part, and a flat part's plane.
struct Surface {
    part: Part,
    n0: Vec3,
    k: f64,
}

/// One light's sups over the cell, per axis and channel: |D''| and |R''|
/// (in the cell's local coordinates), and lower bounds of D and R.
#[derive(Clone, Copy, Default)]
struct Sups {
    dd_d: [[f64; 3]; 4],
    dd_r: [[f64; 3]; 4],
    d_lo: [f64; 3],
    r_lo: [f64; 3],
    d_hi: [f64; 3],
    r_hi: [f64; 3],
}

impl Sups {
    fn bound(&self) -> CellBound {
        let mut b = CellBound { d_lo: self.d_lo, r_lo: self.r_lo, ..CellBound::default() };
        for axis in 0..4 {
            add_axis(&mut b, &self.dd_d[axis], &self.dd_r[axis]);
        }
        // Interpolation weights are convex, so the interpolant lies within
        // the corners' values and errs by at most the term's whole range.
        for ch in 0..3 {
            b.err_d[ch] = b.err_d[ch].min(self.d_hi[ch] - self.d_lo[ch]);
            b.err_r[ch] = b.err_r[ch].min(self.r_hi[ch] - self.r_lo[ch]);
        }
        b
    }
}

/// Each light's sups over the box `q` of line coordinates (the cell),
/// whose derivatives are taken along the cell's axes (`width` each).
#[allow(clippy::too_many_arguments)]
fn box_sups(
    scene: &Scene,
    space: &LineSpace,
    fp: FacePair,
    surface: &Surface,
    pi: &PiNode,
    q: [Iv; 4],
    width: [f64; 4],
    offset: f32,
    keep_going: &dyn Fn(&[Sups]) -> bool,
) -> Option<Vec<Sups>> {
    let m = &scene.materials[scene.object(pi.object).material];
    let glossy = m.specular.max_element() > 0.0;
    let a2 = (m.roughness as f64).powi(2);
    let mut sups = vec![Sups::default(); pi.lights.len()];
    // The endpoints are affine in (a, b, c, d): read the map off the line
    // space at the unit points. Whatever is affine in them is evaluated
    // from its own coefficients, each line coordinate once, so its
    // intervals are exact (a difference of two jets would not be).
    let (f0, b0) = space.endpoints(fp, [0.0; 4]);
    let units: [(Vec3, Vec3); 4] = std::array::from_fn(|i| {
        let mut u = [0.0f32; 4];
        u[i] = 1.0;
        let (f, b) = space.endpoints(fp, u);
        (f - f0, b - b0)
    });
    let front_map = Affine { at0: f0, per: units.map(|u| u.0) };
    let dir_map = Affine { at0: b0 - f0, per: units.map(|u| u.1 - u.0) };
    for axis in 0..4 {
        // Line coordinates over the box, as jets along `axis`.
        let q: [Jet; 4] = std::array::from_fn(|i| Jet {
            v: q[i],
            d: Iv::point(if i == axis { width[i] } else { 0.0 }),
            dd: Iv::point(0.0),
        });
        let front = front_map.jet3(&q);
        let w = dir_map.jet3(&q);
        // The hit o + t·w and the normal there (facing the ray, as the
        // corners' trees record it); shadow and shading rays leave from
        // the hit lifted along n by the spawn offset.
        let (hit, n) = match surface.part {
            Part::Flat => {
                // t = (k − n·o)/(n·w).
                let n0 = surface.n0;
                let t = (Jet::constant(surface.k) - front_map.dot(n0, &q)) * dir_map.dot(n0, &q).recip()?;
                (front + w.times(t), Jet3::constant(n0))
            }
            Part::Sphere { center, radius } => {
                let p = front - Jet3::constant(center);
                let t = first_root(w.length_squared(), p.dot_j(w), p.cross(w).length_squared(), radius)?;
                let x = front + w.times(t);
                (x, (x - Jet3::constant(center)).times(Jet::constant(1.0 / radius as f64)))
            }
            Part::Cylinder { base, axis, radius } => {
                // In a frame (u, v) across the axis: the ray's offset from
                // the axis and its direction there.
                let (u, v) = axis.any_orthonormal_pair();
                let from = Affine { at0: f0 - base, per: front_map.per };
                let (px, py) = (from.dot(u, &q), from.dot(v, &q));
                let (wx, wy) = (dir_map.dot(u, &q), dir_map.dot(v, &q));
                let a = wx.square() + wy.square();
                let b = px * wx + py * wy;
                let t = first_root(a, b, (px * wy - py * wx).square(), radius)?;
                let x = front + w.times(t);
                let inv = 1.0 / radius as f64;
                let (hx, hy) = ((px + wx * t).scale(inv), (py + wy * t).scale(inv));
                let n = Jet3(std::array::from_fn(|j| hx.scale(u[j] as f64) + hy.scale(v[j] as f64)));
                (x, n)
            }
        };
        let x = hit + n.times(Jet::constant(offset as f64));
        // Toward the viewer (for the lobe): v = −w/|w|, cos θo = n·v.
        let view = if glossy {
            let v = w.times(w.length_squared().sqrt()?.recip()?.scale(-1.0));
            Some((v, v.dot_j(n)))
        } else {
            None
        };
        for (&l, s) in pi.lights.iter().zip(sups.iter_mut()) {
            let light = &scene.lights[l as usize];
            let to = Jet3::constant(light.position) - x;
            let r = to.length_squared().sqrt()?;
            let [c0, c1, c2] = light.attenuation.map(|c| c as f64);
            let denom = Jet::constant(c0) + r.scale(c1) + r.square().scale(c2);
            let cos_r = to.dot_j(n);
            if !cos_r.v.positive() {
                return None;
            }
            // D gains colour · falloff · cos θi, = colour · (n·to)/(r·denom):
            // one quotient keeps the intervals tighter than a product of
            // three.
            let g = cos_r * (r * denom).recip()?;
            let colour = light.emission().to_array().map(f64::from);
            accumulate(&mut s.dd_d[axis], (&mut s.d_lo, &mut s.d_hi), colour, g, axis == 0);
            let Some((v, cos_o)) = view else { continue };
            // Ward's lobe: ρs · colour · falloff · √(cos θi / cos θo) ·
            // exp(−tan²δ/α²) / (4α²), δ the half vector's angle.
            if !cos_o.v.positive() {
                return None;
            }
            let inv_r = r.recip()?;
            let l_dir = to.times(inv_r);
            let h = l_dir + v;
            let cos_d = h.dot_j(n) * h.length_squared().sqrt()?.recip()?;
            if !cos_d.v.positive() {
                return None;
            }
            let cos2 = cos_d.square();
            let tan2 = ((Jet::constant(1.0) - cos2) * cos2.recip()?).at_least(0.0);
            let lobe = tan2.scale(-1.0 / a2).exp() * (cos_r * inv_r * cos_o.recip()?).sqrt()? * denom.recip()?;
            let weight = (light.emission() * m.specular).to_array().map(|c| c as f64 / (4.0 * a2));
            accumulate(&mut s.dd_r[axis], (&mut s.r_lo, &mut s.r_hi), weight, lobe, axis == 0);
        }
        if axis < 3 && !keep_going(&sups) {
            return None;
        }
    }
    Some(sups)
}

/// One axis's second-derivative bounds into a light's error terms.
fn add_axis(term: &mut CellBound, dd_d: &[f64; 3], dd_r: &[f64; 3]) {
    for ch in 0..3 {
        term.err_d[ch] += dd_d[ch] / 8.0;
        term.err_r[ch] += dd_r[ch] / 8.0;
    }
}

/// The nearer root t of |p + t·w|² = R² with A = |w|², B = p·w and
/// X = |p × w|² (the ray enters from outside: t = (−B − √(B² − A(|p|² −
/// R²)))/A), None if the discriminant or A may vanish over the cell. The
/// discriminant is taken as A·R² − X (Lagrange's identity): B² and A·|p|²
/// are large and nearly equal, and their intervals, taken apart, would
/// overlap zero over any but the smallest cell.
fn first_root(a: Jet, b: Jet, x: Jet, radius: f32) -> Option<Jet> {
    let disc = (a.scale((radius as f64).powi(2)) - x).sqrt()?;
    Some((Jet::constant(0.0) - b - disc) * a.recip()?)
}

/// Adds a term weight·f per channel (f ≥ 0): |f''| to the
/// second-derivative bound, and (once, on the first axis) f's bounds to
/// the value's.
fn accumulate(dd: &mut [f64; 3], (lo, hi): (&mut [f64; 3], &mut [f64; 3]), weight: [f64; 3], f: Jet, first: bool) {
    for ch in 0..3 {
        dd[ch] += weight[ch] * f.dd.mag();
        if first {
            lo[ch] += weight[ch] * f.v.lo.max(0.0);
            hi[ch] += weight[ch] * f.v.hi.max(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squares_are_never_negative() {
        let x = Iv::new(-0.5, 0.3);
        assert!(x.square().lo >= 0.0 && x.square().hi >= 0.25);
        assert!((x * x).lo < 0.0, "a product does not know");
        let j = Jet { v: x, d: Iv::point(1.0), dd: Iv::point(0.0) }.square();
        assert!(j.dd.lo <= 2.0 && 2.0 <= j.dd.hi);
    }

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
