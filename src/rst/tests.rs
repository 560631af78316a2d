use super::*;
use crate::math::Ray;
use crate::testing::Rng;

fn world() -> Aabb {
    Aabb::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(20.0, 8.0, 12.0))
}

/// A random tunnel inside the world: a small box to a point (a light arc)
/// or to another box (a reflected arc).
fn tunnel(r: &mut Rng) -> Tunnel {
    let w = world();
    let at = |r: &mut Rng| w.min + w.extent() * Vec3::new(r.f32(), r.f32(), r.f32());
    let boxed = |r: &mut Rng, size: f32| {
        let c = at(r);
        let e = Vec3::new(r.f32(), r.f32(), r.f32()) * size;
        Aabb::new((c - e).max(w.min), (c + e).min(w.max))
    };
    let from = boxed(r, 0.4);
    let to = if r.f32() < 0.5 {
        let p = at(r);
        Aabb::new(p, p)
    } else {
        boxed(r, 0.6)
    };
    Tunnel { from, to }
}

/// Whether a segment from p to q meets box v.
fn segment_meets(p: Vec3, q: Vec3, v: &Aabb) -> bool {
    v.clip(&Ray::segment(p, q - p, 1.0)).is_some()
}

/// Random segments of a tunnel (points of its two boxes joined), some of
/// which meet v: the ground truth a query must never miss.
fn sampled_meet(r: &mut Rng, t: &Tunnel, v: &Aabb) -> bool {
    (0..200).any(|_| {
        let p = t.from.min + t.from.extent() * Vec3::new(r.f32(), r.f32(), r.f32());
        let q = t.to.min + t.to.extent() * Vec3::new(r.f32(), r.f32(), r.f32());
        segment_meets(p, q, v)
    })
}

fn build(n: usize, seed: u64, params: RstParams) -> (Rsts, Vec<(u32, Tunnel)>) {
    let mut r = Rng::new(seed);
    let held: Vec<(u32, Tunnel)> = (0..n as u32).map(|k| (k, tunnel(&mut r))).collect();
    let mut rsts = Rsts::new(world(), params);
    let table = held.clone();
    let of = move |k: u32| table[k as usize].1;
    for (k, t) in &held {
        rsts.insert(*k, t, &of);
    }
    (rsts, held)
}

#[test]
fn queries_never_miss_a_tunnel_they_should_find() {
    for (seed, params) in [
        (1, RstParams::DEFAULT),
        (2, RstParams { leaf_capacity: 4, max_depth: 4, budget: 4 }),
        (3, RstParams { leaf_capacity: 2, max_depth: 6, budget: 32 }),
    ] {
        let (rsts, held) = build(600, seed, params);
        rsts.validate(&held).unwrap();
        let mut r = Rng::new(seed + 100);
        let (mut found, mut truth, mut candidates) = (0, 0, 0);
        let queries = 150 * crate::testing::stress() as usize;
        for _ in 0..queries {
            let c = world().min + world().extent() * Vec3::new(r.f32(), r.f32(), r.f32());
            let v = Aabb::new(c - Vec3::splat(0.3 + r.f32()), c + Vec3::splat(0.3 + r.f32()));
            let mut got = vec![false; held.len()];
            rsts.query(&v, |k| got[k as usize] = true);
            candidates += got.iter().filter(|g| **g).count();
            for (k, t) in &held {
                if sampled_meet(&mut r, t, &v) {
                    truth += 1;
                    assert!(got[*k as usize], "seed {seed}: tunnel {k} {t:?} meets {v:?} but was not found");
                    found += 1;
                }
            }
        }
        assert!(truth > 300, "the test must see tunnels meeting boxes ({truth})");
        // Pruning: far fewer candidates than tunnels times queries.
        assert!(candidates < held.len() * queries / 2, "{candidates} candidates for {found} true");
    }
}

#[test]
fn removal_leaves_the_trees_as_if_never_inserted() {
    let (mut rsts, held) = build(400, 7, RstParams { leaf_capacity: 6, max_depth: 5, budget: 8 });
    let all = rsts.len();
    assert!(all >= held.len());
    let (gone, kept): (Vec<_>, Vec<_>) = held.iter().copied().partition(|(k, _)| k % 3 == 0);
    for (k, t) in &gone {
        rsts.remove(*k, t);
    }
    let kept: Vec<(u32, Tunnel)> = kept.into_iter().collect();
    rsts.validate(&kept).unwrap();
    let mut seen = std::collections::HashSet::new();
    rsts.query(&world(), |k| {
        seen.insert(k);
    });
    assert!(gone.iter().all(|(k, _)| !seen.contains(k)), "a removed key is still found");
    assert!(kept.iter().all(|(k, _)| seen.contains(k)), "the world box finds every key kept");
    // A broken tree is caught.
    let mut wrong = kept.clone();
    wrong.push(gone[0]);
    assert!(rsts.validate(&wrong).is_err());
}

#[test]
fn the_budget_bounds_the_copies_of_a_tunnel() {
    for budget in [1u8, 4, 8] {
        let (rsts, held) = build(500, 11, RstParams { leaf_capacity: 2, max_depth: 6, budget });
        // At most `budget` copies per tree, and a tunnel enters few trees.
        assert!(rsts.len() <= held.len() * budget as usize * 6, "{} entries", rsts.len());
        rsts.validate(&held).unwrap();
    }
}

#[test]
fn node_shafts_are_exact_for_parallel_rectangles() {
    // Points of the hull are found; points well outside are not.
    let space = LineSpace::new(world());
    let mut r = Rng::new(5);
    for fp in FacePair::ALL {
        let planes = space.planes(fp);
        for _ in 0..300 {
            let mut nb = NodeBox::ROOT;
            for _ in 0..3 {
                nb = nb.child((r.f32() * 32.0) as usize % 32);
            }
            let (s, u, w) = (r.f32(), r.f32(), r.f32());
            let t = nb.t0 + (nb.t1 - nb.t0) * s;
            let lerp = |i: usize| nb.front[i] + (nb.back[i] - nb.front[i]) * s;
            let a = lerp(0) + (lerp(1) - lerp(0)) * u;
            let b = lerp(2) + (lerp(3) - lerp(2)) * w;
            let p = planes.point(t, a, b);
            assert!(node_shaft_meets(&planes, &nb, &Aabb::new(p, p)), "{fp:?}: {p} in the hull");
            let far = planes.point(t, a + 2.0, b);
            assert!(!node_shaft_meets(&planes, &nb, &Aabb::new(far, far)));
        }
    }
}
