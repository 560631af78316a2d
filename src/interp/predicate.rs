//! The error predicate (paper §2.2, §3.3; DESIGN.md): a cell gets an
//! interpolant only if
//! 1. all 16 corner rays hit the object (no silhouette);
//! 2. their position-independent ray trees are equal (one interned id);
//!    or, beyond the paper, they differ only in which lights reach the
//!    first hits (a shadow edge crosses the cell), tracing the pixel would
//!    cast more shadow rays than those lights', and no edits are tracked:
//!    then those lights are left out of the interpolant (corners and test
//!    rays evaluated without them, tests 3 and 4 on the rest) and each of
//!    its pixels adds them through its own shadow rays (`Tracer::direct`),
//!    so its error is the rest's, within ε of a radiance no larger than
//!    the pixel's. A cell with many eye rays (`frame::PARTIAL_SPLIT`) is
//!    made partial only if its pixels cast at most a quarter of the
//!    scene's shadow rays; else it splits, and most children need none.
//!    On the same terms a light whose arc test 3 cannot prove (an object
//!    in its shaft, a shadow no one convex occluder casts) is left out
//!    rather than failing the cell;
//! 3. for every arc of that tree — to a light, or a reflected or refracted
//!    segment — the shaft bounding the 16 corresponding segments meets no
//!    object other than the arc's own ends (Haines–Wallace shafts against
//!    the scene's box index), so interior rays share the tree; a light
//!    blocked at every corner must be blocked by one convex occluder whose
//!    shadow volume holds the cell's whole hit region (any of those that
//!    stopped a corner's shadow ray);
//! 4. interpolated radiance matches traced radiance within ε at interior
//!    test rays (a sampled non-linearity test: the floor the TOG paper's
//!    interval bound improves on; it can miss error peaks between tests).
//!    Two of its holes, found on the museum walk, are closed: a glossy
//!    cell, or one wide for a light (`bound::falloff_wide`), gets test
//!    rays at its most slanted lines too (`SLANT_TESTS`),
//!    and textures met beyond the root count with their whole swing over
//!    the region the cell's rays hit (`texture_swing`). A third: a glossy
//!    flat cell that holds the peak of a highlight (a line through a
//!    light's mirror image, `bound::holds_mirror_line`), which can lie
//!    between the test rays, fails; with too few eye rays to split it may
//!    leave that light to its pixels instead, as under 2
//!    (`build::highlight_left_out`). Then random scenes found cells too
//!    coarse for their test rays to see a peak near them: a highlight's
//!    flank (`bound::lobe_unresolved`), a near light's diffuse peak
//!    (`bound::falloff_unresolved`), either one seen along a mirror or
//!    refraction arc (`bound::arcs_unresolved`); such a cell fails before
//!    its test rays are cast. Where `super::bound` applies it proves the
//!    cell without test rays.

use super::deps::{Deps, Tunnel, feasible};
use super::linetree::quadrilinear;
use super::{Reason, Sample};
use crate::accel::BoxIndex;
use crate::geometry::Shaft;
use crate::math::Aabb;
use crate::scene::Scene;
use crate::trace::Along;
use crate::trace::ray_tree::{BACKGROUND, Interner, OPAQUE, PiNode, RayTree};
use glam::Vec3;

/// Local coordinates of the test rays, in quarters of the cell: the centre,
/// the centres of the 16 children (position and direction both vary, and a
/// split finds every child's centre already traced), and the midpoints of
/// the cell's faces in each position–direction plane, (a, c) and (b, d),
/// where interpolating a function of the hit position errs most.
pub const TESTS: [[u32; 4]; 25] = {
    let mut t = [[2u32; 4]; 25];
    let mut c = 0;
    while c < 16 {
        let mut i = 0;
        while i < 4 {
            t[c + 1][i] = if c >> i & 1 == 1 { 3 } else { 1 };
            i += 1;
        }
        c += 1;
    }
    let faces = [[2, 0], [0, 2], [2, 4], [4, 2]];
    let mut f = 0;
    while f < 4 {
        t[17 + f][0] = faces[f][0];
        t[17 + f][2] = faces[f][1];
        t[21 + f][1] = faces[f][0];
        t[21 + f][3] = faces[f][1];
        f += 1;
    }
    t
};

/// More test rays for a glossy cell the interval bound could not prove,
/// and for a cell wide for a light (`bound::falloff_wide`).
/// The most slanted lines of a cell, at the corners of its (a, c) or
/// (b, d) plane, cross a highlight at the far ends of its directions; the
/// 25 tests above all lie well inside that plane, so a highlight there
/// passes them (found on a marble column of the museum walk). These cover
/// those lines: each corner of one plane with the 2 × 2 grid of child
/// centres of the other.
pub const SLANT_TESTS: [[u32; 4]; 32] = {
    let mut t = [[0u32; 4]; 32];
    let corners = [[0, 0], [0, 4], [4, 0], [4, 4]];
    let mut i = 0;
    while i < 32 {
        let (plane, c, g) = (i / 16, i / 4 % 4, i % 4);
        let (x, y) = (1 + 2 * (g % 2) as u32, 1 + 2 * (g / 2) as u32);
        // plane 0: (a, c) at the corner, (b, d) on the grid.
        t[i] = if plane == 0 { [corners[c][0], x, corners[c][1], y] } else { [x, corners[c][0], y, corners[c][1]] };
        i += 1;
    }
    t
};

/// Fraction of ε the test rays must meet.
pub const TEST_MARGIN: f32 = 0.5;

/// An accepted cell: per corner the diffusely reflected light D and the
/// rest; `proven` if the interval bound (not test rays) accepted it; the
/// diffuse reflectance [rho_lo, rho_hi] for which its check holds.
pub struct Accepted {
    pub diffuse: [Vec3; 16],
    pub rest: [Vec3; 16],
    pub proven: bool,
    /// A box holding the hit points of every ray of the cell.
    pub hits: Aabb,
    pub rho_lo: Vec3,
    pub rho_hi: Vec3,
    /// Each light's part and check, when kept (`super::relight`).
    pub relight: Option<Box<super::relight::Relight>>,
    /// Lights left to the pixels (`Interpolant::exact`).
    pub exact: u32,
}

/// The values an interpolant keeps at its corners.
pub fn corner_values(corners: &[&Sample; 16], proven: bool) -> Accepted {
    let along = std::array::from_fn(|i| {
        let t = corners[i].tree.as_ref().expect("corners hit");
        Along { radiance: corners[i].radiance, rho_d: t.rho_d, diffuse_light: t.diffuse_light }
    });
    values(&along, proven, 0)
}

/// The same from the corners' radiance without the lights `exact` leaves
/// to the pixels (`Tracer::radiance_along` skipping them).
pub fn partial_values(along: &[Along; 16], exact: u32) -> Accepted {
    values(along, false, exact)
}

/// D and R at the corners: radiance = ρd·D + R.
fn values(along: &[Along; 16], proven: bool, exact: u32) -> Accepted {
    Accepted {
        diffuse: std::array::from_fn(|i| along[i].diffuse_light),
        rest: std::array::from_fn(|i| along[i].radiance - along[i].rho_d * along[i].diffuse_light),
        proven,
        hits: Aabb::EMPTY,
        rho_lo: Vec3::INFINITY,
        rho_hi: Vec3::NEG_INFINITY,
        relight: None,
        exact,
    }
}

/// The largest diffuse reflectance a validity range looks at.
pub const RHO_CAP: f64 = 4.0;

pub struct Context<'a> {
    pub scene: &'a Scene,
    pub index: &'a BoxIndex,
    pub interner: &'a Interner,
    /// The scene's bounds: rays to the background are clipped to them.
    pub world: Aabb,
    pub epsilon: f32,
    pub tau: f32,
    /// The tracer's offset scale (`Tracer::scale`).
    pub scale: f32,
    /// Keep each light's part with accepted cells (`super::relight`).
    pub relight: bool,
    /// Accept cells whose corners differ only in which lights reach their
    /// first hits, leaving those lights to each pixel (`discontinuities`);
    /// off while edits are tracked (their pixels' shadow rays would need
    /// dependencies of their own).
    pub partial: bool,
}

/// Accepts the cell (its 16 corner radiances) or says why not.
/// Tests 1–3, which need the corner samples only: run them first so that a
/// discontinuous cell costs no test rays. With `deps`, records what the
/// proof rests on (tunnels, occluders, objects and lights of the tree).
/// Returns the box holding every hit of the cell's rays (`start_region`).
pub fn discontinuities(
    ctx: &Context,
    object: u32,
    corners: &[&Sample; 16],
    partial: bool,
    mut deps: Option<&mut Deps>,
) -> Result<(Aabb, u32), Reason> {
    // 1. Silhouette.
    let trees: Vec<&RayTree> =
        corners.iter().map(|s| s.tree.as_ref()).collect::<Option<_>>().ok_or(Reason::Silhouette)?;
    // 2. Equal position-independent trees; or trees that differ only in
    // which lights reach the first hit (a shadow edge crosses the cell):
    // those lights are left out of the interpolant, and its pixels cast
    // their shadow rays (`Tracer::direct`).
    let pi = trees[0].pi;
    let lenient = ctx.partial && deps.is_none();
    let mut exact = 0;
    if trees.iter().any(|t| t.pi != pi) {
        exact = match lenient {
            true => varying_lights(ctx, &trees).ok_or(Reason::RayTree)?,
            false => return Err(Reason::RayTree),
        };
        if !worth_leaving(ctx, &ctx.interner.get(pi), exact, partial) {
            return Err(Reason::RayTree);
        }
    }
    // 3. Shafts around every arc but those of the lights left out; a
    // light whose arc the shafts cannot prove is left out too, on the
    // same terms.
    let Some(start) = start_region(ctx, object, &trees) else { return Err(Reason::Shaft) };
    let nodes: [&RayTree; 16] = std::array::from_fn(|i| trees[i]);
    let mut unproven = 0;
    if !arcs_clear(ctx, &nodes, start, object, exact, lenient.then_some(&mut unproven), deps.as_deref_mut()) {
        return Err(Reason::Shaft);
    }
    if unproven != 0 {
        exact |= unproven;
        if !worth_leaving(ctx, &ctx.interner.get(pi), exact, partial) {
            return Err(Reason::Shaft);
        }
    }
    if let Some(d) = deps {
        d.finish();
    }
    Ok((start, exact))
}

/// The lights (a mask of the first 32) that reach the first hits of some
/// corners and not others, or meet other occluders there, when the trees
/// agree on all else: the same object and part, the same reflected and
/// refracted trees. None if they differ in more, or in a light past 32.
fn varying_lights(ctx: &Context, trees: &[&RayTree]) -> Option<u32> {
    let first = ctx.interner.get(trees[0].pi);
    let mut mask = 0u32;
    for t in &trees[1..] {
        if t.pi == trees[0].pi {
            continue;
        }
        let n = ctx.interner.get(t.pi);
        if (n.object, n.part, n.reflected, n.refracted) != (first.object, first.part, first.reflected, first.refracted)
        {
            return None;
        }
        for l in 0..ctx.scene.lights.len() as u32 {
            let lit = |x: &PiNode| x.lights.binary_search(&l).is_ok();
            let met = |x: &PiNode| x.occluders.iter().filter(|o| o.0 == l).copied().collect::<Vec<_>>();
            if lit(&n) != lit(&first) || met(&n) != met(&first) {
                if l >= 32 {
                    return None;
                }
                mask |= 1 << l;
            }
        }
    }
    Some(mask)
}

/// Whether a cell whose tree is `first` may leave the lights `exact` to
/// its pixels: they then cast those lights' shadow rays, so tracing them
/// must cast more (or spawn secondary rays); and a cell with eye rays
/// enough to split (`partial` false) splits unless it leaves out at most a
/// quarter of the lights.
pub(super) fn worth_leaving(ctx: &Context, first: &PiNode, exact: u32, partial: bool) -> bool {
    let kept = |l: &u32| *l >= 32 || exact & (1 << l) == 0;
    let saved = first.lights.iter().chain(first.occluders.iter().map(|o| &o.0)).any(kept);
    (saved || first.reflected.is_some() || first.refracted.is_some())
        && (partial || exact.count_ones() as usize * 4 <= ctx.scene.lights.len())
}

/// Test 4, on a cell that passed tests 1–3: interpolation within ε (with
/// margin) at the test rays, evaluated along the corners' ray tree (None:
/// the test ray left it).
pub fn linearity(
    ctx: &Context,
    corners: &[&Sample; 16],
    partial: Option<(&[Along; 16], u32)>,
    points: &[[u32; 4]],
    tests: &[Option<Along>],
    rho_range: bool,
) -> Result<Accepted, Reason> {
    let mut accepted = match partial {
        Some((along, exact)) => partial_values(along, exact),
        None => corner_values(corners, false),
    };
    let trees: [&RayTree; 16] = std::array::from_fn(|i| corners[i].tree.as_ref().expect("corners hit"));
    let swing = texture_swing(ctx, &trees, Vec3::ONE).ok_or(Reason::Nonlinear)?;
    let (diffuse, rest) = (&accepted.diffuse, &accepted.rest);
    // (D, R) interpolated and traced at each test ray.
    let mut parts = Vec::with_capacity(tests.len());
    for (s, q) in tests.iter().zip(points) {
        let Some(t) = s else { return Err(Reason::RayTree) };
        let at = q.map(|x| x as f32 / 4.0);
        let (di, ri) = (quadrilinear(diffuse, at), quadrilinear(rest, at));
        let interp = t.rho_d * di + ri;
        // Between the tests a texture seen beyond the root can swing.
        let err = (interp - t.radiance).abs() + swing;
        // A fraction of ε at the tests leaves room for the error between them.
        let bound = t.radiance.max(Vec3::splat(ctx.tau)) * (ctx.epsilon * TEST_MARGIN);
        if err.cmpgt(bound).any() {
            return Err(Reason::Nonlinear);
        }
        parts.push((di, ri, t.diffuse_light, t.radiance - t.rho_d * t.diffuse_light, t.rho_d));
    }
    // The ρd for which every test would pass as well: an edit of the
    // object's colour within it keeps the interpolant. Only edits ask
    // (`rho_range`): it is a search per channel and test.
    if !rho_range {
        return Ok(accepted);
    }
    let (m, tau) = ((ctx.epsilon * TEST_MARGIN) as f64, ctx.tau as f64);
    for ch in 0..3 {
        let seen = parts.iter().map(|p| p.4[ch] as f64);
        let (now_lo, now_hi) = (seen.clone().fold(f64::INFINITY, f64::min), seen.fold(0.0, f64::max));
        let (mut lo, mut hi) = (0.0f64, RHO_CAP);
        for &(di, ri, d, r, _) in &parts {
            let (a, b, d, r) = ((di[ch] - d[ch]) as f64, (ri[ch] - r[ch]) as f64, d[ch] as f64, r[ch] as f64);
            let sw = swing[ch] as f64;
            let f = |x: f64| (x * a + b).abs() + sw - m * (x * d + r).max(tau);
            match feasible(f, &[-b / a, (tau - r) / d], now_lo, now_hi, RHO_CAP) {
                Some((l, h)) => (lo, hi) = (lo.max(l), hi.min(h)),
                None => (lo, hi) = (f64::INFINITY, f64::NEG_INFINITY),
            }
        }
        (accepted.rho_lo[ch], accepted.rho_hi[ch]) = (lo as f32, hi as f32);
    }
    Ok(accepted)
}

/// How far textures met beyond the root can move the radiance of the
/// cell's rays, per channel: at each textured node, its weight along the
/// tree times the swing of ρd over the region the cell's rays hit there
/// times the diffusely reflected light (the largest at the corners: D is
/// smooth, the tests see its variation). The root's texture needs none:
/// interpolation keeps ρd out and looks it up per pixel. Interpolating
/// corners that saw one texel or square cannot know what lies between
/// them; found on the museum walk, where a bronze reflected the mirror
/// reflecting the striped walls. None if a region cannot be bounded.
pub fn texture_swing(ctx: &Context, nodes: &[&RayTree; 16], weight: Vec3) -> Option<Vec3> {
    let pi = ctx.interner.get(nodes[0].pi);
    if pi.object == BACKGROUND {
        return Some(Vec3::ZERO);
    }
    let m = ctx.scene.material_of(pi.object);
    let mut swing = Vec3::ZERO;
    for child in [0, 1] {
        let Some(kids) = children(nodes, child) else { continue };
        let kpi = ctx.interner.get(kids[0].pi);
        if kpi.object == BACKGROUND {
            continue;
        }
        // The tracer's weights (`Tracer::secondary`); a reflection gains
        // the transmitted part under total internal reflection.
        let k =
            if child == 0 { m.reflect + if m.is_transparent() { m.transmit } else { Vec3::ZERO } } else { m.transmit };
        let w = weight * k;
        let next = ctx.scene.material_of(kpi.object);
        if let Some(t) = next.texture {
            let region = start_region(ctx, kpi.object, &kids)?;
            let tex = &ctx.scene.textures[t];
            let (lo, hi) = match ctx.scene.object(kpi.object).prim.uv_range(kids[0].part, &region) {
                Some((a, b)) => tex.range_over(a, b),
                None => (tex.min(), tex.max()),
            };
            let d = kids.iter().fold(Vec3::ZERO, |a, k| a.max(k.diffuse_light));
            swing += w * next.diffuse * (hi - lo) * d;
        }
        swing += texture_swing(ctx, &kids, w)?;
    }
    Some(swing)
}

/// The 16 nodes' reflected (child 0) or refracted (1) children, if all
/// have one (equal trees: then all do).
fn children<'a>(nodes: &[&'a RayTree; 16], child: usize) -> Option<[&'a RayTree; 16]> {
    let kids: Option<Vec<&RayTree>> =
        nodes.iter().map(|n| if child == 0 { n.reflected.as_deref() } else { n.refracted.as_deref() }).collect();
    let kids = kids?;
    Some(std::array::from_fn(|i| kids[i]))
}

/// A box holding every hit point of the cell's rays, and every point its
/// rays spawn shadow and reflected rays from (the hit lifted along the
/// normal by the spawn offset). All corners hit one part (equal trees). On
/// a flat part each coordinate of the hit moves monotonically with each
/// line coordinate (a central projection of a line onto a plane), so the
/// corner hits bound the rest (a box's face trees hit the face's plane,
/// within the face or beyond: the corners meet it from one side, and the
/// direction's component along its normal, affine in the line, keeps that
/// sign over the cell, so no line of it runs along the plane); a curved part can bulge between them by at
/// most the sagitta of its smallest radius of curvature over the span.
/// The hits of the cell's reflected and refracted rays on the next object
/// are bounded the same way.
pub fn start_region(ctx: &Context, object: u32, trees: &[&RayTree]) -> Option<Aabb> {
    let hits = Aabb::from_points(trees.iter().map(|t| t.point));
    let prim = &ctx.scene.object(object).prim;
    let bulge = match prim.min_curvature_radius(trees[0].part) {
        None => 0.0,
        Some(r) => {
            let half = hits.extent().length() * 0.5;
            if half.is_nan() || half >= r {
                return None;
            }
            let sagitta = r - (r * r - half * half).sqrt();
            sagitta * 1.01 + 1e-6 * half
        }
    };
    // The offset grows with |p|: take it at the box's largest coordinate,
    // and a little over for the rounding of the hits themselves.
    let lift = crate::trace::spawn_offset(hits.min.abs().max(hits.max.abs()), ctx.scale) * 1.01;
    Some(hits.padded(0.0, bulge + lift))
}

fn point_box(p: Vec3) -> Aabb {
    Aabb::new(p, p)
}

/// Whether convex object b's shadow volume from a point light (the points
/// whose segment to the light meets b) holds the whole box: it is convex,
/// so its eight corners are enough.
fn shadow_holds(ctx: &Context, b: u32, region: &Aabb, light: Vec3) -> bool {
    let occ = ctx.scene.object(b);
    occ.prim.is_convex()
        && region.corners().iter().all(|&c| occ.prim.intersect(&crate::math::Ray::segment(c, light - c, 1.0)).is_some())
}

/// Is the shaft clear of every object but `allowed`?
fn clear(ctx: &Context, shaft: &Shaft, allowed: &[u32]) -> bool {
    let mut ok = true;
    ctx.index.query(&shaft.bounds, |o| {
        if !allowed.contains(&o) && shaft.overlaps(&ctx.index.bounds(o)) {
            ok = false;
        }
        ok
    });
    ok
}

/// Checks the arcs leaving 16 corresponding ray-tree nodes (equal
/// position-independent parts), whose hit points lie in `start`; records
/// each arc's tunnel and what else the proof rests on in `deps`.
/// Lights in `skip` (a mask) are left out at these nodes; with `unproven`,
/// a light of theirs (one of the first 32) whose arc cannot be proven goes
/// there instead of failing the cell.
fn arcs_clear(
    ctx: &Context,
    nodes: &[&RayTree; 16],
    start: Aabb,
    object: u32,
    skip: u32,
    mut unproven: Option<&mut u32>,
    mut deps: Option<&mut Deps>,
) -> bool {
    let pi = ctx.interner.get(nodes[0].pi);
    if pi.object == BACKGROUND {
        return true;
    }
    let kept = |l: u32| l >= 32 || skip & (1 << l) == 0;
    // Fails the cell, or leaves the light to the pixels.
    let mut give_up = |l: u32| match unproven.as_deref_mut() {
        Some(m) if l < 32 => {
            *m |= 1 << l;
            true
        }
        _ => false,
    };
    for &l in pi.lights.iter().filter(|&&l| kept(l)) {
        // A visible light: only the object itself and transparent occluders
        // met on the way may overlap the shaft.
        let mut allowed: Vec<u32> = pi.occluders.iter().filter(|o| o.0 == l).map(|o| o.1).collect();
        allowed.push(object);
        let at = ctx.scene.lights[l as usize].position;
        let shaft = Shaft::new(start, point_box(at));
        // A transparent occluder the corners' shadow rays crossed dims the
        // light only where its shadow volume reaches: it must hold the
        // whole hit region, as a blocker's must below (else an interior
        // ray could pass beside it; closed by this argument, not seen).
        let mut dimmed = allowed.iter().filter(|&&o| o != object && o != OPAQUE);
        if !clear(ctx, &shaft, &allowed) || !dimmed.all(|&o| shadow_holds(ctx, o, &start, at)) {
            if give_up(l) {
                continue;
            }
            return false;
        }
        let light = point_box(at);
        if let Some(d) = deps.as_deref_mut() {
            d.tunnels.push(Tunnel { from: start, to: light });
            d.lit.push(l);
            d.objects.extend(allowed.iter().filter(|&&o| o != object && o != OPAQUE));
        }
    }
    // A light blocked at every corner: by one opaque convex occluder b, one
    // of those the corners met first, whose shadow volume (points whose
    // segment to the light meets b) is convex, so if all eight corners of
    // the start region are in it, every hit is.
    for &(l, b) in pi.occluders.iter().filter(|o| kept(o.0)) {
        if b != OPAQUE {
            // Only transparent occluders met: a light they dim to nothing
            // has no convex occluder to prove its shadow with.
            if !pi.lights.contains(&l) && !pi.occluders.contains(&(l, OPAQUE)) && !give_up(l) {
                return false;
            }
            continue;
        }
        let mut candidates: Vec<u32> =
            nodes.iter().flat_map(|n| n.blockers.iter().filter(|o| o.0 == l).map(|o| o.1)).collect();
        candidates.sort_unstable();
        candidates.dedup();
        let light = ctx.scene.lights[l as usize].position;
        let Some(&b) = candidates.iter().find(|&&b| shadow_holds(ctx, b, &start, light)) else {
            if give_up(l) {
                continue;
            }
            return false;
        };
        if let Some(d) = deps.as_deref_mut() {
            d.occluders.push(b);
            d.shadowed.push(l);
        }
    }
    for child in [0, 1] {
        let Some(kids) = children(nodes, child) else { continue };
        let kpi = ctx.interner.get(kids[0].pi);
        let ends = if kpi.object == BACKGROUND {
            // Clip the escaping rays to the scene's bounds.
            Aabb::from_points(kids.iter().map(|k| {
                let d = (k.point - k.origin).normalize_or_zero();
                let r = crate::math::Ray::new(k.origin, d);
                let t = ctx.world.clip(&r).map_or(0.0, |(_, t1)| t1);
                k.origin + d * t
            }))
        } else {
            match start_region(ctx, kpi.object, &kids) {
                Some(b) => b,
                None => return false,
            }
        };
        let mut allowed = vec![object];
        if kpi.object != BACKGROUND {
            allowed.push(kpi.object);
        }
        if !clear(ctx, &Shaft::new(start, ends), &allowed) {
            return false;
        }
        if let Some(d) = deps.as_deref_mut() {
            d.tunnels.push(Tunnel { from: start, to: ends });
            if kpi.object != BACKGROUND {
                d.objects.push(kpi.object);
            }
        }
        if kpi.object != BACKGROUND && !arcs_clear(ctx, &kids, ends, kpi.object, 0, None, deps.as_deref_mut()) {
            return false;
        }
    }
    true
}
