//! Building cells: the missing vertex samples of many cells traced at once,
//! then the error predicate on each (tests 1–3 on the corners; test 4 by
//! the interval bound or by test rays along the proven tree), all in
//! parallel. A sample depends on its linetree and grid point alone, and a
//! verdict on its cell alone, so the order of work never shows.

use super::deps::Deps;
use super::linetree::{Cell, Key, key_coords};
use super::predicate::{self, Accepted};
use super::relight::{self, Check, Relight};
use super::{PhaseSeconds, Reason, Sample, Tree, TreeKey, bound};
use crate::geometry::line_space::{FacePair, LineSpace, Tiles};
use crate::trace::ray_tree::{PiId, RayTree};
use crate::trace::{Along, LightSplit, MAX_SPLIT_LIGHTS, RayCounts, Tracer};
use glam::Vec3;
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::time::Instant;

/// A leaf to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Build {
    pub key: TreeKey,
    pub leaf: u32,
    /// Too few eye rays to split (`frame::PARTIAL_SPLIT`): may then be
    /// accepted as a partial interpolant whatever lights it leaves out
    /// (`predicate::discontinuities`).
    pub partial: bool,
}

/// A cell's verdict: accepted (with its dependencies, when edits are
/// tracked) or why not.
pub(super) type Outcome = Result<(Accepted, Option<Deps>), Reason>;

/// A test ray evaluated along a tree, with each light's part when split.
type TestRay = (Key, PiId, Option<Along>, Option<[Vec3; MAX_SPLIT_LIGHTS]>);

/// A cell's test-4 verdict, the test rays it evaluated afresh, their rays.
struct Tested {
    outcome: Outcome,
    fresh: Vec<TestRay>,
    counts: RayCounts,
}

/// The line space and face pair of a linetree.
pub(super) fn tile_space(spaces: &[Option<Tiles>], key: TreeKey) -> (&LineSpace, FacePair) {
    let tiles = spaces[key.0 as usize].as_ref().expect("interpolatable");
    (tiles.space(super::key_tile(key)), super::key_pair(key))
}

/// Builds the cells: samples, then the predicate. `record`: keep what each
/// acceptance rests on.
pub(super) fn build_cells(
    trees: &mut HashMap<TreeKey, Tree>,
    spaces: &[Option<Tiles>],
    ctx: &predicate::Context,
    tracer: &Tracer,
    builds: &[Build],
    record: bool,
    seconds: &mut PhaseSeconds,
) -> (Vec<Outcome>, RayCounts) {
    let t0 = Instant::now();
    let cells: Vec<Cell> = builds.iter().map(|b| trees[&b.key].lines.cell(b.leaf)).collect();
    let mut counts = RayCounts::default();
    // Corners first; discontinuous cells stop there.
    counts += trace_missing(trees, spaces, ctx, tracer, builds, &cells);
    // Per cell: its hit region and the lights it leaves to its pixels.
    type First = Result<((crate::math::Aabb, u32), Option<Deps>), Reason>;
    let first: Vec<First> = {
        let trees = &*trees;
        builds
            .par_iter()
            .zip(&cells)
            .map(|(b, cell)| {
                let tree = &trees[&b.key];
                let corners: [&Sample; 16] = std::array::from_fn(|c| tree.samples.get(cell.corner(c)));
                let mut deps = record.then(Deps::default);
                predicate::discontinuities(ctx, b.key.0, &corners, b.partial, deps.as_mut()).map(|hits| (hits, deps))
            })
            .collect()
    };
    let t1 = Instant::now();
    // Test rays of the cells that passed: along the corners' ray tree, which
    // tests 1–3 proved holds inside (no shadow rays, no scene queries).
    let evaluated: Vec<Tested> = {
        let trees = &*trees;
        builds
            .par_iter()
            .zip(&cells)
            .zip(first)
            .map(|((b, cell), first)| {
                let mut fresh = Vec::new();
                let mut c = RayCounts::default();
                let ((hits, exact), deps) = match first {
                    Err(r) => return Tested { outcome: Err(r), fresh, counts: c },
                    Ok(x) => x,
                };
                let j = Judged { ctx, tracer, spaces, tree: &trees[&b.key], b, cell, hits };
                let outcome = match test_four(&j, exact, deps, &mut fresh, &mut c) {
                    Err(Reason::Nonlinear) if b.partial && ctx.partial && !record => {
                        highlight_left_out(&j, exact, &mut c)
                    }
                    o => o,
                };
                Tested { outcome, fresh, counts: c }
            })
            .collect()
    };
    let mut outcomes = Vec::with_capacity(evaluated.len());
    for (b, t) in builds.iter().zip(evaluated) {
        counts += t.counts;
        let tree = trees.get_mut(&b.key).expect("tree");
        for (k, pi, v, p) in t.fresh {
            tree.tests.insert((k, pi), v);
            if let Some(p) = p {
                tree.test_parts.insert((k, pi), p);
            }
        }
        // The ρd range the check held for goes with the dependencies.
        outcomes.push(t.outcome.map(|(a, d)| {
            let d = d.map(|mut d| {
                (d.rho_lo, d.rho_hi) = (a.rho_lo, a.rho_hi);
                d
            });
            (a, d)
        }));
    }
    seconds.samples += (t1 - t0).as_secs_f64();
    seconds.predicate += t1.elapsed().as_secs_f64();
    (outcomes, counts)
}

/// A cell that passed tests 1–3, as test 4 sees it.
struct Judged<'a> {
    ctx: &'a predicate::Context<'a>,
    tracer: &'a Tracer<'a>,
    spaces: &'a [Option<Tiles>],
    tree: &'a Tree,
    b: &'a Build,
    cell: &'a Cell,
    /// The box holding every hit of the cell's rays (`start_region`).
    hits: crate::math::Aabb,
}

/// Test 4 on a cell that passed tests 1–3 leaving the lights `exact` to
/// its pixels: the interval bound where it applies and proves, else test
/// rays along the corners' tree. Test rays of a whole cell (`exact` 0)
/// go to `fresh` for the tree's cache.
fn test_four(j: &Judged, exact: u32, deps: Option<Deps>, fresh: &mut Vec<TestRay>, c: &mut RayCounts) -> Outcome {
    let Judged { ctx, tracer, spaces, tree, b, cell, hits } = *j;
    let o = b.key.0;
    let corners: [&Sample; 16] = std::array::from_fn(|c| tree.samples.get(cell.corner(c)));
    let pi = corners[0].tree.as_ref().expect("tests 1-3 passed").pi;
    let (space, fp) = tile_space(spaces, b.key);
    let face = super::key_face(b.key);
    // A partial cell (lights left to its pixels): the corners'
    // radiance without those lights, along their own trees; test
    // rays then decide, along the first corner's tree, uncached
    // (the cache holds whole radiance).
    let partial: Option<[Along; 16]> = match exact {
        0 => None,
        _ => {
            let along: Option<Vec<Along>> = (0..16)
                .map(|i| {
                    let ray = space.ray(fp, key_coords(cell.corner(i)));
                    let own = corners[i].tree.as_ref().expect("hit").pi;
                    tracer.radiance_along(&ray, face, own, ctx.interner, 0, Vec3::ONE, c, None, exact)
                })
                .collect();
            match along {
                Some(a) => Some(std::array::from_fn(|i| a[i])),
                None => return Err(Reason::RayTree),
            }
        }
    };
    // Where the interval bound proves the cell, no test ray is cast;
    // what it cannot prove (its intervals overestimate, by far near
    // a light or a highlight), test rays decide.
    let node = ctx.interner.get(pi);
    if partial.is_none() && bound::applies(ctx.scene, o, &node) {
        let trees: [&RayTree; 16] = std::array::from_fn(|i| corners[i].tree.as_ref().expect("hit"));
        let hits = crate::math::Aabb::from_points(trees.iter().map(|t| t.point));
        let offset = crate::trace::spawn_offset(hits.min.abs().max(hits.max.abs()), ctx.scale);
        let rho_max = bound::rho_max(ctx.scene, o);
        let within = |b: &bound::CellBound| b.within(rho_max, ctx.epsilon, ctx.tau);
        if let Some((bd, terms)) = bound::flat_error(ctx.scene, space, fp, cell, &node, &trees, offset, &within) {
            let mut a = predicate::corner_values(&corners, true);
            if deps.is_some() {
                (a.rho_lo, a.rho_hi) = bd.rho_range(rho_max, ctx.epsilon, ctx.tau);
            }
            a.hits = hits;
            if ctx.relight && deps.is_some() {
                a.relight = Relight::from_corners(&node.lights, &corners).map(|mut rl| {
                    let mut b = [bound::CellBound::default(); MAX_SPLIT_LIGHTS];
                    b[..terms.len()].copy_from_slice(&terms);
                    rl.check = Check::Bound(b);
                    Box::new(rl)
                });
            }
            return Ok((a, deps));
        }
    }
    // A highlight's peak or steep flank, or a near light's diffuse peak,
    // here or along a mirror or refraction arc, may lie between the test
    // rays: then the cell fails without casting them.
    let glossy = ctx.scene.material_of(o).specular.max_element() > 0.0;
    // The 25 tests come first; a glossy cell that passes them gets the
    // slanted ones too, and must pass all, as does one wide for a light.
    let slanted = {
        let trees: [&RayTree; 16] = std::array::from_fn(|i| corners[i].tree.as_ref().expect("hit"));
        let dimmest = (0..16)
            .map(|i| partial.as_ref().map_or(corners[i].radiance, |a| a[i].radiance).min_element())
            .fold(f32::INFINITY, f32::min);
        let allowance = (ctx.epsilon * dimmest.max(ctx.tau)) as f64;
        if bound::falloff_unresolved(ctx.scene, &node, &trees, exact, ctx.epsilon, allowance)
            || (glossy && bound::lobe_unresolved(ctx.scene, space, fp, cell, &node, &trees, exact, allowance))
            || bound::arcs_unresolved(ctx.scene, ctx.interner, &node, &trees, ctx.epsilon, allowance)
        {
            return Err(Reason::Nonlinear);
        }
        glossy || bound::falloff_wide(ctx.scene, &node, &trees, exact, ctx.epsilon)
    };
    let mut points: Vec<[u32; 4]> = predicate::TESTS.to_vec();
    let mut parts: Vec<[Vec3; MAX_SPLIT_LIGHTS]> = Vec::new();
    let mut tests: Vec<Option<Along>> = Vec::new();
    let mut outcome = Err(Reason::Nonlinear);
    for round in 0..2 {
        if round == 1 {
            if !slanted || outcome.is_err() {
                break;
            }
            points.extend_from_slice(&predicate::SLANT_TESTS);
        }
        for &at in &points[tests.len()..] {
            let k = cell.point(at);
            let mut part = [Vec3::ZERO; MAX_SPLIT_LIGHTS];
            let cached = if partial.is_some() { None } else { tree.tests.get(&(k, pi)) };
            let v = match cached {
                Some(v) if !ctx.relight || v.is_none() || tree.test_parts.contains_key(&(k, pi)) => {
                    if let Some(p) = tree.test_parts.get(&(k, pi)) {
                        part = *p;
                    }
                    *v
                }
                _ => {
                    let ray = space.ray(fp, key_coords(k));
                    c.primary += 1;
                    let mut split = ctx.relight.then(LightSplit::default);
                    let v = tracer.radiance_along(&ray, face, pi, ctx.interner, 0, Vec3::ONE, c, split.as_mut(), exact);
                    let p = split.map(|s| s.part);
                    part = p.unwrap_or_default();
                    if partial.is_none() {
                        fresh.push((k, pi, v, p));
                    }
                    v
                }
            };
            parts.push(part);
            tests.push(v);
        }
        // The ρd range goes with the dependencies, from the last round.
        let rho_range = deps.is_some() && (round == 1 || !glossy);
        outcome = predicate::linearity(ctx, &corners, partial.as_ref().map(|a| (a, exact)), &points, &tests, rho_range);
    }
    outcome.map(|mut a| {
        if let (true, Some(d)) = (ctx.relight, deps.as_ref()) {
            a.relight = test_relight(ctx, d, &corners, &a, &points, &tests, &parts);
        }
        (predicate::Accepted { hits, ..a }, deps)
    })
}

/// A cell that fails test 4 for a highlight, with too few eye rays to
/// split (or at the depth limit): accepted if leaving one more light to
/// its pixels (`Tracer::direct`, its shadow ray and its whole shading at
/// the pixel's own hit) makes the rest interpolate within ε, on the terms
/// of a partial interpolant (`predicate::discontinuities`). The lights
/// that reach the first hit are tried one by one.
fn highlight_left_out(j: &Judged, exact: u32, c: &mut RayCounts) -> Outcome {
    let Judged { ctx, tree, b, cell, .. } = *j;
    let corner = tree.samples.get(cell.corner(0)).tree.as_ref().expect("tests 1-3 passed");
    let node = ctx.interner.get(corner.pi);
    if ctx.scene.material_of(b.key.0).specular.max_element() <= 0.0 {
        return Err(Reason::Nonlinear);
    }
    for &l in node.lights.iter().filter(|&&l| l < 32 && exact & (1 << l) == 0) {
        let more = exact | 1 << l;
        if !predicate::worth_leaving(ctx, &node, more, b.partial) {
            continue;
        }
        let mut fresh = Vec::new();
        if let Ok(a) = test_four(j, more, None, &mut fresh, c) {
            return Ok(a);
        }
    }
    Err(Reason::Nonlinear)
}

/// Traces the corner samples of the cells that their linetree has not
/// cached yet: linetrees in parallel, and the samples of each in parallel.
fn trace_missing(
    trees: &mut HashMap<TreeKey, Tree>,
    spaces: &[Option<Tiles>],
    ctx: &predicate::Context,
    tracer: &Tracer,
    builds: &[Build],
    cells: &[Cell],
) -> RayCounts {
    let mut wanted: HashMap<TreeKey, Vec<usize>> = HashMap::default();
    for (i, b) in builds.iter().enumerate() {
        wanted.entry(b.key).or_default().push(i);
    }
    let mut work: Vec<(TreeKey, &mut Tree, Vec<usize>)> =
        trees.iter_mut().filter_map(|(k, t)| wanted.remove(k).map(|w| (*k, t, w))).collect();
    work.sort_unstable_by_key(|w| w.0);
    let interner = ctx.interner;
    work.par_iter_mut()
        .map(|(key, tree, which)| {
            let mut missing: Vec<Key> = which
                .iter()
                .flat_map(|&i| (0..16).map(move |c| cells[i].corner(c)))
                .filter(|k| !tree.samples.index.contains_key(k))
                .collect();
            missing.sort_unstable();
            missing.dedup();
            let (space, fp) = tile_space(spaces, *key);
            let (o, face) = (key.0, super::key_face(*key));
            let prim = &tracer.scene.object(o).prim;
            let traced: Vec<(Sample, RayCounts)> = missing
                .par_iter()
                .map(|&k| {
                    let ray = space.ray(fp, key_coords(k));
                    let mut c = RayCounts::default();
                    let s = if prim.hit_on(&ray, face).is_some() {
                        let mut split = ctx.relight.then(LightSplit::default);
                        let (radiance, tree) = tracer.radiance_on(&ray, o, face, interner, &mut c, split.as_mut());
                        Sample { radiance, tree: Some(tree), split: split.map(Box::new) }
                    } else {
                        Sample { radiance: Vec3::ZERO, tree: None, split: None }
                    };
                    (s, c)
                })
                .collect();
            let mut counts = RayCounts::default();
            tree.samples.index.reserve(traced.len());
            for (k, (s, c)) in missing.into_iter().zip(traced) {
                counts += c;
                tree.samples.insert(k, s);
            }
            counts
        })
        .reduce(RayCounts::default, |mut a, b| {
            a += b;
            a
        })
}

/// A cell accepted by test rays: each light's part at its corners and the
/// factors on its emission at which every test still passes.
fn test_relight(
    ctx: &predicate::Context,
    deps: &Deps,
    corners: &[&Sample; 16],
    a: &Accepted,
    points: &[[u32; 4]],
    tests: &[Option<Along>],
    parts: &[[Vec3; MAX_SPLIT_LIGHTS]],
) -> Option<Box<Relight>> {
    let mut rl = Relight::from_corners(&deps.lit, corners)?;
    let mut ranges = [None; MAX_SPLIT_LIGHTS];
    for (j, l) in rl.lights().enumerate() {
        let at: Option<Vec<(Along, [f32; 4], Vec3)>> = tests
            .iter()
            .zip(points)
            .zip(parts)
            .map(|((t, q), p)| t.map(|t| (t, q.map(|x| x as f32 / 4.0), p[l as usize])))
            .collect();
        ranges[j] = relight::test_range(rl.d(j), rl.r(j), &a.diffuse, &a.rest, &at?, ctx.epsilon, ctx.tau);
    }
    rl.check = Check::Tests(ranges);
    Some(Box::new(rl))
}
