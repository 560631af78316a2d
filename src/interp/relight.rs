//! Relighting (beyond the paper; DESIGN.md, "Edits"): Whitted radiance is
//! linear in each light's emission, so an interpolant can keep, per light
//! its tree sees, that light's part at its 16 corners (D_l, what the first
//! hit's ρd multiplies, and the rest R_l), and what its error check needs to
//! be asked again at another emission. An edit of a light's colour or
//! intensity by a factor k (per channel) then keeps every interpolant whose
//! check still holds at k, adds (k − 1)·part to its corners, and the pixels
//! it served get the same multiply-add (their parts are kept per pixel,
//! [`Relight::parts`]); the rest are invalidated as before.
//!
//! The check, by how the cell was accepted:
//! - the interval bound ([`CellBound`]) is a sum over lights of terms linear
//!   in each one's emission (error bounds and lower bounds alike), so each
//!   light's term is kept and the bound summed again at the new emission:
//!   exactly the check a fresh build would make of these corners;
//! - test rays: at each test ray both the interpolation error and the
//!   allowed error are affine in k (the allowed one with a kink where the
//!   radiance crosses τ), so the factors for which every test still passes
//!   form an interval, found once at build time like the ρd range. Those of
//!   the other lights, and the ρd range, were found at the old emission:
//!   after one light changes they are dropped, and the next change of those
//!   invalidates (as does a later ρd edit: `forget_ranges`).

use super::Sample;
use super::bound::CellBound;
use super::deps::feasible;
use super::linetree::{Interpolant, quadrilinear, weights};
use super::predicate::TEST_MARGIN;
use crate::trace::{Along, MAX_SPLIT_LIGHTS};
use glam::Vec3;

/// The largest factor on a light's emission a test-ray range looks at.
pub const FACTOR_CAP: f64 = 64.0;

/// A value at each of a cell's 16 corners.
pub type Corners = [Vec3; 16];

/// Each light's part at an interpolant's corners, and its check: one
/// allocation beside the interpolant (an edit of a light visits thousands
/// of these, and is bound by memory latency).
#[derive(Clone, Debug, PartialEq)]
pub struct Relight {
    /// How many lights the tree sees, and their scene indices, ascending.
    n: u8,
    lights: [u8; MAX_SPLIT_LIGHTS],
    pub check: Check,
    /// Per light j: D_j (at 2j) and R_j (at 2j + 1) at the 16 corners.
    parts: Box<[Corners]>,
}

/// How an interpolant's acceptance is asked again at another emission,
/// per light (in `Relight` order).
// Inline (the record is boxed already): one allocation to visit, not two.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Check {
    /// Each light's term of the interval bound.
    Bound([CellBound; MAX_SPLIT_LIGHTS]),
    /// Each light's interval of factors (per channel) at which every test
    /// ray passes, the others unchanged; None: not known.
    Tests([Option<(Vec3, Vec3)>; MAX_SPLIT_LIGHTS]),
}

/// What a change of emission did to an interpolant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rescaled {
    /// It holds: its corners now carry the new emission, and its ρd range
    /// is this one.
    Kept { rho: (Vec3, Vec3) },
    /// It does not hold (or cannot tell): invalidate it.
    Dead,
}

/// What a check at a new emission needs of the scene.
pub struct Judge {
    pub ambient: Vec3,
    /// The largest ρd of the object's material (`bound::rho_max`).
    pub rho_max: Vec3,
    pub epsilon: f32,
    pub tau: f32,
}

/// The factor per channel from an old emission to a new one (NaN where
/// the old is 0 and the new not: the part there is unknown; 1 where both
/// are 0).
pub fn factor(old: Vec3, new: Vec3) -> Vec3 {
    let unknown = Vec3::select(new.cmpeq(Vec3::ZERO), Vec3::ONE, Vec3::NAN);
    Vec3::select(old.cmpgt(Vec3::ZERO), new / old.max(Vec3::splat(f32::MIN_POSITIVE)), unknown)
}

impl Relight {
    /// The parts of `lights` (each below `MAX_SPLIT_LIGHTS`) from the
    /// corner samples (traced with a split), with an empty check; None if
    /// a sample lacks one.
    pub fn from_corners(lights: &[u32], corners: &[&Sample; 16]) -> Option<Relight> {
        if lights.len() > MAX_SPLIT_LIGHTS || lights.iter().any(|&l| l as usize >= MAX_SPLIT_LIGHTS) {
            return None;
        }
        let mut parts = vec![[Vec3::ZERO; 16]; 2 * lights.len()].into_boxed_slice();
        for (i, s) in corners.iter().enumerate() {
            let sp = s.split.as_deref()?;
            let rho = s.tree.as_ref()?.rho_d;
            for (j, &l) in lights.iter().enumerate() {
                let l = l as usize;
                parts[2 * j][i] = sp.d[l];
                parts[2 * j + 1][i] = sp.part[l] - rho * sp.d[l];
            }
        }
        let mut ids = [0u8; MAX_SPLIT_LIGHTS];
        for (x, &l) in ids.iter_mut().zip(lights) {
            *x = l as u8;
        }
        Some(Relight { n: lights.len() as u8, lights: ids, check: Check::Tests([None; MAX_SPLIT_LIGHTS]), parts })
    }

    /// Scene indices of the lights, ascending.
    pub fn lights(&self) -> impl Iterator<Item = u32> + '_ {
        self.lights[..self.n as usize].iter().map(|&l| l as u32)
    }

    /// D_j and R_j at the corners.
    pub fn d(&self, j: usize) -> &Corners {
        &self.parts[2 * j]
    }

    pub fn r(&self, j: usize) -> &Corners {
        &self.parts[2 * j + 1]
    }

    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>() + self.parts.len() * std::mem::size_of::<Corners>()
    }

    /// Each light's part of a pixel at local coordinates t with its ρd, by
    /// scene light index (zero for lights the tree does not see).
    pub fn parts(&self, t: [f32; 4], rho: Vec3) -> [Vec3; MAX_SPLIT_LIGHTS] {
        let w = weights(t);
        let mut out = [Vec3::ZERO; MAX_SPLIT_LIGHTS];
        for (j, l) in self.lights().enumerate() {
            let (mut d, mut r) = (Vec3::ZERO, Vec3::ZERO);
            for ((dc, rc), wc) in self.d(j).iter().zip(self.r(j)).zip(w) {
                d += *dc * wc;
                r += *rc * wc;
            }
            out[l as usize] = rho * d + r;
        }
        out
    }

    /// After an edit of the ρd the test ranges were found for: they no
    /// longer hold.
    pub fn forget_ranges(&mut self) {
        if let Check::Tests(t) = &mut self.check {
            t.iter_mut().for_each(|x| *x = None);
        }
    }
}

/// The factors k on light `j`'s emission (of `lights`), per channel, at
/// which every test ray still passes: the interpolation error at a test,
/// e + (k − 1)·δ, against ε·margin·max(L + (k − 1)·P, τ), with P the
/// light's traced part there and δ its interpolated part's error. None if
/// some channel has no such interval about 1.
pub fn test_range(
    relight_d: &[Vec3; 16],
    relight_r: &[Vec3; 16],
    diffuse: &[Vec3; 16],
    rest: &[Vec3; 16],
    tests: &[(Along, [f32; 4], Vec3)],
    epsilon: f32,
    tau: f32,
) -> Option<(Vec3, Vec3)> {
    let (m, tau) = ((epsilon * TEST_MARGIN) as f64, tau as f64);
    let (mut lo, mut hi) = (Vec3::ZERO, Vec3::splat(FACTOR_CAP as f32));
    for ch in 0..3 {
        let (mut l_ch, mut h_ch) = (0.0f64, FACTOR_CAP);
        for (t, at, part) in tests {
            let interp = t.rho_d * quadrilinear(diffuse, *at) + quadrilinear(rest, *at);
            let mine = t.rho_d * quadrilinear(relight_d, *at) + quadrilinear(relight_r, *at);
            let (e, dl, lv, p) = (
                (interp[ch] - t.radiance[ch]) as f64,
                (mine[ch] - part[ch]) as f64,
                t.radiance[ch] as f64,
                part[ch] as f64,
            );
            let f = |k: f64| (e + (k - 1.0) * dl).abs() - m * (lv + (k - 1.0) * p).max(tau);
            let (a, b) = feasible(f, &[1.0 - e / dl, 1.0 + (tau - lv) / p], 1.0, 1.0, FACTOR_CAP)?;
            (l_ch, h_ch) = (l_ch.max(a), h_ch.min(b));
        }
        (lo[ch], hi[ch]) = (l_ch as f32, h_ch as f32);
    }
    Some((lo, hi))
}

/// Asks an interpolant's check again with light `l`'s emission times k (per
/// channel); `Kept` updates the check to the new emission, and the corners
/// are then carried over by `carry`. Split in two so that finding what a
/// light's change invalidates (reads of the checks) is timed apart from
/// updating what survives (the corners: most of the memory touched).
pub fn rescale(it: &mut Interpolant, l: u32, k: Vec3, judge: &Judge) -> Rescaled {
    match it.relight.as_deref_mut() {
        Some(rl) => rescale_record(rl, l, k, judge),
        None => Rescaled::Dead,
    }
}

/// Carries a kept interpolant's corners over to light `l`'s emission times
/// k (after `rescale` said `Kept`).
pub fn carry(it: &mut Interpolant, l: u32, k: Vec3) {
    let Some(mut rl) = it.relight.take() else { return };
    let j = rl.lights().position(|x| x == l);
    if let Some(j) = j {
        let [d, r] = &mut rl.parts[2 * j..2 * j + 2] else { unreachable!("two arrays a light") };
        for c in 0..16 {
            it.add_to_corner(c, (k - Vec3::ONE) * d[c], (k - Vec3::ONE) * r[c]);
            d[c] *= k;
            r[c] *= k;
        }
    }
    it.relight = Some(rl);
}

/// The check of `rescale`, updating the record's check on success.
fn rescale_record(rl: &mut Relight, l: u32, k: Vec3, judge: &Judge) -> Rescaled {
    if !k.is_finite() || k.min_element() < 0.0 {
        return Rescaled::Dead;
    }
    let Some(j) = rl.lights().position(|x| x == l) else { return Rescaled::Dead };
    let n = rl.n as usize;
    let rho = match &mut rl.check {
        Check::Bound(terms) => {
            let mut total = CellBound {
                err_d: [0.0; 3],
                d_lo: judge.ambient.to_array().map(f64::from),
                err_r: [0.0; 3],
                r_lo: [0.0; 3],
            };
            for (i, b) in terms[..n].iter().enumerate() {
                let s = if i == j { k } else { Vec3::ONE };
                for ch in 0..3 {
                    let s = s[ch] as f64;
                    total.err_d[ch] += s * b.err_d[ch];
                    total.d_lo[ch] += s * b.d_lo[ch];
                    total.err_r[ch] += s * b.err_r[ch];
                    total.r_lo[ch] += s * b.r_lo[ch];
                }
            }
            if !total.within(judge.rho_max, judge.epsilon, judge.tau) {
                return Rescaled::Dead;
            }
            let b = &mut terms[j];
            for ch in 0..3 {
                let s = k[ch] as f64;
                (b.err_d[ch], b.d_lo[ch], b.err_r[ch], b.r_lo[ch]) =
                    (b.err_d[ch] * s, b.d_lo[ch] * s, b.err_r[ch] * s, b.r_lo[ch] * s);
            }
            total.rho_range(judge.rho_max, judge.epsilon, judge.tau)
        }
        Check::Tests(ranges) => {
            let Some((lo, hi)) = ranges[j] else { return Rescaled::Dead };
            if k.cmplt(lo).any() || k.cmpgt(hi).any() {
                return Rescaled::Dead;
            }
            for (i, x) in ranges[..n].iter_mut().enumerate() {
                *x = if i == j && k.min_element() > 0.0 { Some((lo / k, hi / k)) } else { None };
            }
            // The ρd range was found at the old emission too.
            (Vec3::INFINITY, Vec3::NEG_INFINITY)
        }
    };
    Rescaled::Kept { rho }
}
