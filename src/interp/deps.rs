//! What an interpolant depends on (paper §3.3), as the error predicate
//! proved it: the only record that passes from the predicate to the ray
//! segment trees and to edits.
//!
//! Every arc of the cell's ray tree (to a light, or a reflected or
//! refracted segment) has 16 corresponding segments, and every ray of the
//! cell has its segment of that arc in the region they bound: the tunnel
//! section. A tunnel is kept as two boxes whose convex hull holds every such
//! segment, the boxes the predicate's shaft was built from (the hit region,
//! padded for curvature and the spawn offset, and the light or the region
//! the next hits lie in). A light blocked over the whole cell by one convex
//! opaque occluder depends on that occluder alone: it is listed, not
//! tunnelled (the paper's occluder lists).

use crate::math::Aabb;
use glam::Vec3;
use rustc_hash::FxHashMap as HashMap;

/// Two boxes whose convex hull holds an arc's segments for every ray of a
/// cell (`to` is a point for a light).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tunnel {
    pub from: Aabb,
    pub to: Aabb,
}

/// The dependencies of one interpolant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Deps {
    pub tunnels: Vec<Tunnel>,
    /// Opaque objects that shadow a light over the whole cell.
    pub occluders: Vec<u32>,
    /// Objects the position-independent tree meets beyond its root: hits of
    /// reflected and refracted rays, transparent occluders of shadow rays.
    pub objects: Vec<u32>,
    /// Lights the tree sees somewhere (lit, or through transparent
    /// occluders), and lights it has stopped by an opaque occluder.
    pub lit: Vec<u32>,
    pub shadowed: Vec<u32>,
    /// Diffuse reflectance of the root object for which the error bound
    /// holds, per channel (an edit of the colour within it keeps the
    /// interpolant: ρd is looked up per pixel).
    pub rho_lo: Vec3,
    pub rho_hi: Vec3,
}

impl Deps {
    /// Sorts and deduplicates the lists.
    pub fn finish(&mut self) {
        for v in [&mut self.occluders, &mut self.objects, &mut self.lit, &mut self.shadowed] {
            v.sort_unstable();
            v.dedup();
        }
    }

    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.tunnels.capacity() * std::mem::size_of::<Tunnel>()
            + 4 * (self.occluders.capacity() + self.objects.capacity() + self.lit.capacity() + self.shadowed.capacity())
    }

    /// Whether the interpolant holds for every ρd in [lo, hi].
    pub fn holds_for(&self, lo: Vec3, hi: Vec3) -> bool {
        lo.cmpge(self.rho_lo).all() && hi.cmple(self.rho_hi).all()
    }
}

/// Which interpolant an entry of the store belongs to: linetree key (object
/// slot, tile · 6 + face pair) and the node of its leaf.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Owner {
    pub key: (u32, u32),
    pub node: u32,
}

/// The dependency records of every interpolant, by handle; handles are
/// reused after removal (the ray segment trees forget a handle before it is
/// freed). Also, by object, the interpolants that name it: as an opaque
/// occluder proving a shadow (the paper's occluder lists), or in their ray
/// tree beyond its root (a reflection, a transparent occluder).
#[derive(Default)]
pub struct DepStore {
    entries: Vec<Option<(Owner, Deps)>>,
    /// Bytes the live records hold beyond their entries.
    held: usize,
    free: Vec<u32>,
    /// Removed, but not yet reusable (their keys may still sit in the ray
    /// segment trees until they are purged).
    retired: Vec<u32>,
    live: usize,
    /// By object slot: handles that name it (may hold handles freed since;
    /// checked on use).
    by_object: HashMap<u32, Vec<u32>>,
    /// By handle: the lights its record sees, as light bits (the last bit
    /// for light 31 and every one after); 0 for a free handle. An edit of
    /// a light scans this, not the records.
    lit: Vec<u32>,
}

/// The bit of light `l` in `DepStore::lit_bits`.
fn lit_bit(l: u32) -> u32 {
    1 << l.min(31)
}

impl DepStore {
    pub fn insert(&mut self, owner: Owner, deps: Deps) -> u32 {
        let mut named = deps.occluders.clone();
        named.extend(&deps.objects);
        self.held += deps.bytes() - std::mem::size_of::<Deps>() + 4 * named.len();
        let h = match self.free.pop() {
            Some(h) => {
                self.entries[h as usize] = Some((owner, deps));
                h
            }
            None => {
                self.entries.push(Some((owner, deps)));
                (self.entries.len() - 1) as u32
            }
        };
        for o in named {
            self.by_object.entry(o).or_default().push(h);
        }
        if self.lit.len() <= h as usize {
            self.lit.resize(h as usize + 1, 0);
        }
        self.lit[h as usize] =
            self.entries[h as usize].as_ref().map_or(0, |e| e.1.lit.iter().fold(0, |b, &l| b | lit_bit(l)));
        self.live += 1;
        h
    }

    pub fn get(&self, h: u32) -> Option<&(Owner, Deps)> {
        self.entries.get(h as usize)?.as_ref()
    }

    /// A record to change in place (its lists keep their size).
    pub fn get_mut(&mut self, h: u32) -> Option<&mut Deps> {
        Some(&mut self.entries.get_mut(h as usize)?.as_mut()?.1)
    }

    /// Removes a record; its handle is reused only after `release`.
    pub fn remove(&mut self, h: u32) -> Option<(Owner, Deps)> {
        let e = self.entries.get_mut(h as usize)?.take()?;
        self.lit[h as usize] = 0;
        self.held -= e.1.bytes() - std::mem::size_of::<Deps>() + 4 * (e.1.occluders.len() + e.1.objects.len());
        self.retired.push(h);
        self.live -= 1;
        Some(e)
    }

    /// Handles removed since the last release become reusable.
    pub fn release(&mut self) {
        self.free.append(&mut self.retired);
    }

    /// Live handles that name `slot`, each with whether it names it only
    /// as an occluder.
    pub fn naming(&self, slot: u32) -> Vec<(u32, bool)> {
        let Some(hs) = self.by_object.get(&slot) else { return Vec::new() };
        let mut out: Vec<(u32, bool)> = hs
            .iter()
            .filter_map(|&h| {
                let d = &self.get(h)?.1;
                let (o, t) = (d.occluders.contains(&slot), d.objects.contains(&slot));
                (o || t).then_some((h, !t))
            })
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Drops stale handles from the lists by object (after many removals).
    pub fn compact(&mut self) {
        let entries = &self.entries;
        let names = |h: u32, slot: u32| {
            entries
                .get(h as usize)
                .and_then(|e| e.as_ref())
                .is_some_and(|(_, d)| d.occluders.contains(&slot) || d.objects.contains(&slot))
        };
        self.by_object.retain(|&slot, hs| {
            hs.retain(|&h| names(h, slot));
            hs.sort_unstable();
            hs.dedup();
            !hs.is_empty()
        });
    }

    /// Live handles whose record sees light `l`, ascending, with their
    /// owners.
    pub fn seeing(&self, l: u32) -> impl Iterator<Item = (u32, &Owner)> + '_ {
        let bit = lit_bit(l);
        self.lit.iter().enumerate().filter(move |(_, b)| **b & bit != 0).filter_map(move |(h, _)| {
            let (o, d) = self.entries[h].as_ref()?;
            (l < 31 || d.lit.contains(&l)).then_some((h as u32, o))
        })
    }

    pub fn iter(&self) -> impl Iterator<Item = (u32, &Owner, &Deps)> + '_ {
        self.entries.iter().enumerate().filter_map(|(h, e)| e.as_ref().map(|(o, d)| (h as u32, o, d)))
    }

    pub fn len(&self) -> usize {
        self.live
    }

    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// Bytes held (kept up to date as records come and go, so that this
    /// costs nothing to ask; the lists by object counted by what went in).
    pub fn bytes(&self) -> usize {
        self.entries.capacity() * std::mem::size_of::<Option<(Owner, Deps)>>()
            + self.held
            + (self.free.capacity() + self.retired.capacity() + self.lit.capacity()) * 4
            + self.by_object.len() * 48
    }
}

/// The interval [lo, hi] ∋ now of ρ ≥ 0 on which a piecewise-linear
/// f(ρ) ≤ 0 holds, f given with its kinks (f must hold at `now`); `cap`
/// bounds the search. None if f fails at `now`.
pub fn feasible(f: impl Fn(f64) -> f64, kinks: &[f64], now_lo: f64, now_hi: f64, cap: f64) -> Option<(f64, f64)> {
    if f(now_lo) > 0.0 || f(now_hi) > 0.0 {
        return None;
    }
    // On the stack for the few kinks callers have (it runs per cell and
    // per edited interpolant).
    let (mut buf, mut heap) = ([0.0f64; 8], Vec::new());
    let inside = kinks.iter().copied().filter(|k| k.is_finite() && *k > 0.0 && *k < cap);
    let ends = [0.0, cap, now_lo, now_hi];
    let pts: &mut [f64] = if kinks.len() <= 4 {
        let mut n = 0;
        for x in inside.chain(ends) {
            buf[n] = x;
            n += 1;
        }
        &mut buf[..n]
    } else {
        heap.extend(inside.chain(ends));
        &mut heap
    };
    pts.sort_unstable_by(f64::total_cmp);
    let mut n = 0;
    for i in 0..pts.len() {
        if n == 0 || pts[i] != pts[n - 1] {
            pts[n] = pts[i];
            n += 1;
        }
    }
    let pts = &pts[..n];
    // f is linear between consecutive points: the first zero crossing
    // below `now_lo` and above `now_hi` end the interval.
    let root = |a: f64, b: f64| {
        let (fa, fb) = (f(a), f(b));
        if fa == fb { a } else { a + (b - a) * (0.0 - fa) / (fb - fa) }
    };
    let mut lo = 0.0;
    for w in pts.windows(2).rev().filter(|w| w[1] <= now_lo) {
        if f(w[0]) > 0.0 {
            lo = root(w[1], w[0]).clamp(w[0], w[1]);
            break;
        }
    }
    let mut hi = cap;
    for w in pts.windows(2).filter(|w| w[0] >= now_hi) {
        if f(w[1]) > 0.0 {
            hi = root(w[0], w[1]).clamp(w[0], w[1]);
            break;
        }
    }
    // Within a piece f is linear, so [lo, hi] holds if its points do; a
    // little inside the roots for their rounding.
    let shrink = 1e-9 * (1.0 + hi);
    Some((
        (lo + if lo > 0.0 { shrink } else { 0.0 }).min(now_lo),
        (hi - if hi < cap { shrink } else { 0.0 }).max(now_hi),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feasible_intervals_match_a_scan() {
        // |ρ a + b| ≤ c · max(ρ d + r, τ) for assorted coefficients.
        let mut r = crate::testing::Rng::new(99);
        let mut rnd = || r.f32() as f64;
        let mut checked = 0;
        for _ in 0..2000 {
            let (a, b, c, d, r, tau) = ((rnd() - 0.5) * 0.1, (rnd() - 0.5) * 0.01, 0.05, rnd(), rnd() * 0.2, 0.02);
            let f = |x: f64| (x * a + b).abs() - c * (x * d + r).max(tau);
            let now = rnd();
            let kinks = [-b / a, (tau - r) / d];
            let Some((lo, hi)) = feasible(f, &kinks, now, now, 4.0) else {
                assert!(f(now) > 0.0);
                continue;
            };
            checked += 1;
            assert!(lo <= now && now <= hi);
            for i in 0..=400 {
                let x = lo + (hi - lo) * i as f64 / 400.0;
                assert!(f(x) <= 1e-12, "f({x}) = {} in [{lo}, {hi}]", f(x));
            }
            // Maximal: just outside fails (unless at the search's ends).
            if lo > 1e-6 {
                assert!(f(lo - 1e-6) > 0.0);
            }
            if hi < 4.0 - 1e-6 {
                assert!(f(hi + 1e-6) > 0.0);
            }
        }
        assert!(checked > 500);
    }
}
