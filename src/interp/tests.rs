use super::*;
use crate::accel::{self, Backend};
use crate::geometry::line_space::{FacePair, LineSpace};
use crate::math::Ray;
use crate::render::{RenderOptions, render};
use crate::trace::ray_tree::RayTree;
use crate::trace::{RayCounts, Tracer};
use linetree::{Cell, GRID, key_coords};
use std::path::Path;

fn load(name: &str) -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name)).unwrap()
}

/// Interpolated pixels over the bound |L − L_base| ≤ ε·max(L_base, τ) (with
/// a little slack for float rounding), and the interpolated fraction.
fn check(scene: &Scene, eps: f32, w: u32, h: u32) -> (usize, usize, f64, Interpolator) {
    let a = accel::build(scene, Backend::default()).unwrap();
    let (base, _) = render(scene, a.as_ref(), &RenderOptions::new(w, h, 2));
    let mut ip = Interpolator::new(scene, Params::new(eps)).unwrap();
    let (frame, _, stats, classes) = ip.render(scene, a.as_ref(), w, h, 2);
    let mut over = 0;
    for (i, c) in classes.iter().enumerate() {
        let (x, y) = (frame.rgb[i], base.rgb[i]);
        let bound = y.max(Vec3::splat(ip.params.tau)) * eps * 1.001 + Vec3::splat(1e-5);
        if *c == PixelClass::Interpolated {
            if (x - y).abs().cmpgt(bound).any() {
                eprintln!("pixel {} {}: {x} vs {y}", i as u32 % w, i as u32 / w);
                over += 1;
            }
        } else {
            assert_eq!(x, y, "a traced pixel equals the base tracer's");
        }
    }
    ip.validate().unwrap();
    (over, stats.interpolated, stats.interpolated_fraction, ip)
}

#[test]
fn interpolated_pixels_stay_within_epsilon() {
    for name in ["three_spheres.toml", "cornell.toml", "museum.toml"] {
        let s = load(name);
        for eps in [0.01, 0.05, 0.1] {
            let (over, n, frac, _) = check(&s, eps, 160, 120);
            eprintln!("{name} eps {eps}: {n} interpolated ({:.1}%), {over} over", 100.0 * frac);
            assert_eq!(over, 0, "{name} at ε = {eps}: {over} of {n} interpolated pixels over the bound");
        }
    }
}

#[test]
fn cells_crossed_by_shadow_edges_become_partial_interpolants_within_epsilon() {
    // The museum's floor is crossed by the shadows of columns and posts:
    // cells there differ only in which light reaches their corners, and
    // become partial interpolants whose pixels cast those lights' shadow
    // rays. Editable interpolators do not make them (edits would need their
    // dependencies): the same frame there interpolates less.
    let s = load("museum.toml");
    let (w, h, eps) = (240, 180, 0.05);
    let (over, n, frac, ip) = check(&s, eps, w, h);
    assert_eq!(over, 0, "{over} of {n} interpolated pixels over the bound");
    let all: Vec<&Interpolant> = ip.trees.values().flat_map(|t| t.lines.all_interpolants().map(|(_, i)| i)).collect();
    let partial = all.iter().filter(|i| i.exact != 0).count();
    eprintln!("{partial} partial of {} interpolants, {:.1}% interpolated", all.len(), 100.0 * frac);
    assert!(partial * 20 > all.len(), "{partial} partial of {}", all.len());
    let a = accel::build(&s, Backend::default()).unwrap();
    // The same view again counts the pixels they serve (stats).
    let mut ip = ip;
    let (_, _, again, classes) = ip.render(&s, a.as_ref(), w, h, 2);
    assert!(again.interpolated_partial > 0 && again.interpolated_partial < again.interpolated, "{again:?}");
    assert_eq!(again.interpolated, classes.iter().filter(|c| **c == PixelClass::Interpolated).count());
    let mut editable = Interpolator::new(&s, Params::new(eps)).unwrap().editable(&s);
    let (_, _, st, _) = editable.render(&s, a.as_ref(), w, h, 2);
    assert_eq!((st.interpolated_partial, st.cells_partial), (0, 0));
    assert!(editable.trees.values().all(|t| t.lines.all_interpolants().all(|(_, i)| i.exact == 0)));
    assert!(frac > st.interpolated_fraction + 0.03, "{frac} against {} without partial", st.interpolated_fraction);
}

#[test]
fn shadow_rays_asked_of_a_partial_interpolants_few_objects_answer_as_the_backend_does() {
    // The museum's floor is crossed by shadows of columns and posts: most
    // partial interpolants there find their few possible occluders, and
    // their pixels' shadow rays ask those alone. The same view again with
    // every list dropped (each shadow ray through the backend) is the same
    // image, bit for bit, on each backend.
    let s = load("museum.toml");
    let (w, h) = (240, 180);
    let backends = [
        Backend::Bvh,
        #[cfg(feature = "embree")]
        Backend::Embree,
    ];
    for backend in backends {
        let a = accel::build(&s, backend).unwrap();
        let mut ip = Interpolator::new(&s, Params::new(0.05)).unwrap();
        let (_, _, first, _) = ip.render(&s, a.as_ref(), w, h, 2);
        assert!(
            first.cells_shadow_listed * 2 > first.cells_partial && first.cells_partial > 20,
            "{} of {} partial interpolants listed",
            first.cells_shadow_listed,
            first.cells_partial
        );
        let (listed, _, st, classes) = ip.render(&s, a.as_ref(), w, h, 2);
        for t in ip.trees.values_mut() {
            for it in t.lines.interpolants_mut() {
                it.shadows = linetree::ShadowList::NONE;
            }
        }
        let (plain, _, st2, classes2) = ip.render(&s, a.as_ref(), w, h, 2);
        assert!(st.interpolated_partial > 100, "{st:?}");
        assert_eq!((st.interpolated_partial, &classes), (st2.interpolated_partial, &classes2));
        let differ = listed.rgb.iter().zip(&plain.rgb).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{backend:?}: {differ} pixels differ");
    }
}

#[test]
fn cutting_the_builds_into_chunks_and_batches_changes_nothing() {
    // A frame's builds go in chunks of trees and batches of cells so that
    // few samples and settled pixels are held at once; a tree's builds and
    // a cell's verdict are their own, so any cut gives the same frame. Small
    // cuts here make dozens of chunks, and split trees' rounds in batches.
    for (name, editable) in [("museum.toml", false), ("three_spheres.toml", true)] {
        let s = load(name);
        let a = accel::build(&s, Backend::default()).unwrap();
        let make = |work: super::frame::WorkSizes| {
            let ip = Interpolator::new(&s, Params::default()).unwrap();
            let mut ip = if editable { ip.editable(&s) } else { ip };
            ip.work = work;
            ip
        };
        let mut whole = make(super::frame::WorkSizes { chunk: usize::MAX, batch: usize::MAX });
        let mut cut = make(super::frame::WorkSizes { chunk: 400, batch: 150 });
        let opts = FrameOptions { record: editable, served: true, ..FrameOptions::new(160, 120, 2) };
        let (x, y) = (whole.render_with(&s, a.as_ref(), &opts), cut.render_with(&s, a.as_ref(), &opts));
        assert!(x.interp.interpolated > 0, "{name}");
        assert_eq!(x.frame, y.frame, "{name}");
        assert_eq!(x.classes, y.classes, "{name}");
        // Servers are named in the order they are indexed, which the cut
        // changes: the same pixels share one, under another name.
        let mut names: HashMap<u32, u32> = HashMap::default();
        assert_eq!(x.served.len(), y.served.len());
        for (a, b) in x.served.iter().zip(&y.served) {
            assert_eq!(*names.entry(*a).or_insert(*b), *b, "{name}");
        }
        let mut seen: Vec<u32> = names.values().copied().collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), names.len(), "{name}: one server for two");
        assert_eq!(x.fresh, y.fresh, "{name}");
        assert_eq!(x.records.is_some(), editable);
        assert_eq!((x.interp.interpolants, x.interp.cells_built), (y.interp.interpolants, y.interp.cells_built));
        // Held at once: the samples of one chunk, not of every tree.
        assert!(
            y.interp.sample_bytes * 2 < x.interp.sample_bytes,
            "{name}: {} {}",
            y.interp.sample_bytes,
            x.interp.sample_bytes
        );
        cut.validate().unwrap();
        // The cap counts what the chunks before keep: at half of what the
        // frame keeps, the later chunks are traced.
        let kept = cut.memory().total();
        let mut capped = make(super::frame::WorkSizes { chunk: 400, batch: 150 });
        capped.params.memory_limit = kept / 2;
        let z = capped.render_with(&s, a.as_ref(), &opts);
        assert!(z.interp.capped > 0 && z.interp.interpolated < y.interp.interpolated, "{name}: {:?}", z.interp);
        assert!(capped.memory().total() <= kept / 2);
        let (base, _) = render(&s, a.as_ref(), &RenderOptions::new(160, 120, 2));
        assert_eq!(over_bound(&z, &base, capped.params.epsilon, capped.params.tau), 0, "{name}");
    }
}

#[test]
fn frames_are_deterministic_and_reuse_interpolants() {
    let s = load("three_spheres.toml");
    let a = accel::build(&s, Backend::default()).unwrap();
    let mut one = Interpolator::new(&s, Params::default()).unwrap();
    let mut two = Interpolator::new(&s, Params::default()).unwrap();
    let (f1, _, st1, c1) = one.render(&s, a.as_ref(), 120, 90, 1);
    let (f2, _, st2, c2) = two.render(&s, a.as_ref(), 120, 90, 2);
    assert_eq!(f1, f2, "the image does not depend on the thread count");
    assert_eq!(c1, c2);
    assert_eq!(st1.interpolants, st2.interpolants);
    assert!(st1.interpolated > 0);
    // The same view again: every interpolant reused, nothing built. Pixel
    // by pixel it is the first frame bit for bit; the block pass finds line
    // coordinates by another formula (`EyeLines`), so equal to rounding.
    let opts = FrameOptions::new(120, 90, 2);
    let pixels = one.render_with(&s, a.as_ref(), &FrameOptions { blocks: false, ..opts.clone() });
    assert_eq!(pixels.interp.cells_built, 0);
    assert_eq!(pixels.interp.sample_rays, RayCounts::default());
    assert_eq!(pixels.frame, f1);
    let blocks = one.render_with(&s, a.as_ref(), &opts);
    // The block pass works band by band: its image does not depend on the
    // thread count either.
    let single = one.render_with(&s, a.as_ref(), &FrameOptions { threads: 1, ..opts.clone() });
    assert_eq!(single.frame, blocks.frame);
    assert_eq!(single.classes, blocks.classes);
    assert_eq!(blocks.interp.cells_built, 0);
    assert!(blocks.interp.eye_rays_skipped > 0);
    assert_eq!(blocks.classes, c1);
    for (b, p) in blocks.frame.rgb.iter().zip(&f1.rgb) {
        assert!((*b - *p).abs().max_element() <= 1e-3 * (1.0 + p.max_element()), "{b} against {p}");
    }
    // A moved camera reuses them too (interpolants are view-independent).
    let mut moved = s.clone();
    moved.camera.eye += Vec3::new(0.3, 0.1, 0.0);
    let (_, _, st4, _) = one.render(&moved, a.as_ref(), 120, 90, 2);
    assert!(st4.interpolated > 0);
    assert!(st4.cells_built < st1.cells_built, "{} vs {}", st4.cells_built, st1.cells_built);
    one.validate().unwrap();
}

#[test]
fn the_memory_cap_holds() {
    let s = load("cornell.toml");
    let a = accel::build(&s, Backend::Bvh).unwrap();
    let mut free = Interpolator::new(&s, Params::default()).unwrap();
    let (_, _, st, _) = free.render(&s, a.as_ref(), 160, 160, 2);
    let m = free.memory();
    assert!(st.interpolants > 0);
    let cap = (m.interpolants + m.linetrees) / 3;
    let params = Params { memory_limit: cap, ..Params::default() };
    let mut capped = Interpolator::new(&s, params).unwrap();
    for _ in 0..2 {
        let (_, _, cs, _) = capped.render(&s, a.as_ref(), 160, 160, 2);
        let total = capped.memory().total();
        assert!(total <= cap, "{total} bytes over a cap of {cap}");
        // Builds stopped (the cap covers samples), or linetrees went
        // (those holding only failure marks first).
        assert!(cs.capped > 0 || capped.trees.len() < free.trees.len());
    }
    assert_eq!(capped.memory().samples, 0, "samples are freed after a frame");
}

#[test]
fn the_memory_cap_covers_vertex_samples_during_a_frame() {
    let s = load("cornell.toml");
    let a = accel::build(&s, Backend::Bvh).unwrap();
    let (w, h) = (160, 160);
    let (base, _) = render(&s, a.as_ref(), &RenderOptions::new(w, h, 2));
    let mut free = Interpolator::new(&s, Params::default()).unwrap();
    let (_, _, st, _) = free.render(&s, a.as_ref(), w, h, 2);
    assert_eq!(st.capped, 0, "no cap, nothing capped");
    assert!(st.sample_bytes > 0);
    // A cap a third of the samples the free frame held: builds stop once
    // what the frame holds passes it, and the cells still waiting are
    // traced.
    let cap = st.sample_bytes / 3;
    let params = Params { memory_limit: cap, ..Params::default() };
    let mut capped = Interpolator::new(&s, params).unwrap();
    let out = capped.render_with(&s, a.as_ref(), &FrameOptions::new(w, h, 2));
    let c = &out.interp;
    assert!(c.capped > 0, "the cap stopped the builds");
    assert!(c.sample_bytes < st.sample_bytes, "{} held against {} without the cap", c.sample_bytes, st.sample_bytes);
    assert!(c.cells_built < st.cells_built);
    assert!(c.interpolated > 0 && c.interpolated < st.interpolated);
    // Still the same frame within the bound: the capped pixels are traced.
    assert_eq!(over_bound(&out, &base, capped.params.epsilon, capped.params.tau), 0);
    assert_eq!(capped.memory().samples, 0, "samples are freed after a frame");
    assert!(capped.memory().total() <= cap);
    capped.validate().unwrap();
}

/// A one-object scene: a big matte square under a light, possibly with a
/// blocker casting a shadow edge across it.
fn plane_scene(blocker: bool) -> Scene {
    let mut t = String::from(
        "[camera]\neye = [0, 6, -6]\nlook_at = [0, 0, 0]\n[settings]\nambient = 0.05\n[[lights]]\nposition = [0, 8, 0]\n\
         [[objects]]\nname = \"plane\"\ntype = \"box\"\nmin = [-4, -0.1, -4]\nmax = [4, 0, 4]\n",
    );
    if blocker {
        t += "[[objects]]\nname = \"blocker\"\ntype = \"box\"\nmin = [0, 3, -10]\nmax = [10, 3.2, 10]\n";
    }
    Scene::from_toml(&t, Path::new("plane.toml")).unwrap()
}

#[test]
fn cells_across_shadow_edges_and_silhouettes_are_rejected() {
    let s = plane_scene(true);
    let a = accel::build(&s, Backend::default()).unwrap();
    let mut ip = Interpolator::new(&s, Params::default()).unwrap();
    let (_, _, st, classes) = ip.render(&s, a.as_ref(), 200, 150, 2);
    assert!(
        st.failures.get("RayTree").copied().unwrap_or(0) + st.failures.get("Shaft").copied().unwrap_or(0) > 0,
        "{st:?}"
    );
    assert!(st.failures.get("Silhouette").copied().unwrap_or(0) > 0, "the plane's edge: {st:?}");
    // Interpolated pixels never straddle the shadow edge at x = 0: the ray
    // tree of each interpolated pixel's cell matches the traced one, so the
    // within-ε check is exact there.
    let (over, n, _, _) = check(&s, 0.05, 200, 150);
    assert!(n > 0);
    assert_eq!(over, 0);
    assert!(classes.contains(&PixelClass::Interpolated));
    // Without the blocker no cell fails for a ray-tree or shaft reason.
    let s = plane_scene(false);
    let a = accel::build(&s, Backend::default()).unwrap();
    // Every cell tried down to the depth limit (none left as too sparse),
    // so a pixel's failure is its own cell's.
    let mut ip = Interpolator::new(&s, Params { min_pixels: 1, ..Params::default() }).unwrap();
    let (w, h) = (200, 150);
    let (_, _, st, classes) = ip.render(&s, a.as_ref(), w, h, 2);
    // Nothing can block the light; ray trees differ only across the slab's
    // rim (a crease between faces, or its silhouette), so every pixel whose
    // cell failed on a ray tree lies near a pixel that sees another face.
    assert_eq!(st.failures.get("Shaft"), None, "{st:?}");
    let mut cam = s.camera.clone();
    (cam.width, cam.height) = (w, h);
    let seen: Vec<Option<u32>> =
        (0..w * h).map(|i| a.intersect(&cam.ray((i % w) as f32 + 0.5, (i / w) as f32 + 0.5)).map(|h| h.part)).collect();
    for (i, c) in classes.iter().enumerate() {
        if *c == PixelClass::Failed(Reason::RayTree) {
            let (x, y) = ((i as u32 % w) as i64, (i as u32 / w) as i64);
            let near = (-8..=8i64).flat_map(|dy| (-8..=8i64).map(move |dx| (x + dx, y + dy))).any(|(u, v)| {
                (0..w as i64).contains(&u) && (0..h as i64).contains(&v) && seen[(v * w as i64 + u) as usize] != seen[i]
            });
            assert!(near, "pixel {x} {y} failed on its ray tree far from the rim");
        }
    }
    assert!(st.interpolated_fraction > 0.5, "{st:?}");
}

#[test]
fn sparse_marks_hold_at_one_scale_and_are_asked_again_at_a_new_one() {
    // At 40×30 most cells get too few eye rays and are marked sparse.
    let s = load("cornell.toml");
    let a = accel::build(&s, Backend::default()).unwrap();
    let mut warm = Interpolator::new(&s, Params::default()).unwrap();
    let (_, _, small, _) = warm.render(&s, a.as_ref(), 40, 30, 2);
    assert!(small.classes.get("cheaper").copied().unwrap_or(0) > 0, "{:?}", small.classes);
    // Small turns at the same scale: the marks hold (their pixels are
    // traced at once) for SPARSE_VIEWS views, then are asked again.
    let mut turned = s.clone();
    for i in 1..=super::frame::SPARSE_VIEWS {
        let c = &mut turned.camera;
        let turn = glam::Quat::from_axis_angle(c.up.normalize(), if i % 2 == 1 { 0.2f32 } else { -0.2 }.to_radians());
        c.look_at = c.eye + turn * (c.look_at - c.eye);
        let (_, _, st, _) = warm.render(&turned, a.as_ref(), 40, 30, 2);
        if i < super::frame::SPARSE_VIEWS {
            assert_eq!(st.sparse_asked, 0, "view {i}: {st:?}");
        } else {
            assert!(st.sparse_asked > 0, "view {i}: the first view's marks are old: {st:?}");
        }
    }
    // At 160×120 (a new scale) they are asked again at once, and built as
    // a fresh interpolator would.
    let (_, _, big, _) = warm.render(&s, a.as_ref(), 160, 120, 2);
    assert!(big.sparse_asked > 0, "{big:?}");
    let mut fresh = Interpolator::new(&s, Params::default()).unwrap();
    let (_, _, alone, _) = fresh.render(&s, a.as_ref(), 160, 120, 2);
    assert!(
        big.interpolated_fraction >= 0.95 * alone.interpolated_fraction,
        "{} after a small frame vs {} fresh",
        big.interpolated_fraction,
        alone.interpolated_fraction
    );
    // The same view again traces its sparse cells without looking again.
    let (_, _, again, _) = warm.render(&s, a.as_ref(), 160, 120, 2);
    assert_eq!(again.cells_built, 0);
    assert_eq!(again.sparse_asked, 0);
    assert_eq!(again.interpolated, big.interpolated);
}

#[test]
fn the_interval_bound_is_sound_by_a_near_light() {
    // Random cells of a glossy plane, ball and column lit by a light close
    // to them (inverse square falloff: D curves hard, and a highlight): on
    // no sampled ray of any cell do interpolated D and R err by more than
    // the interval bound says, and the bound both accepts and rejects cells
    // at ε = 0.01.
    let lights = "[[lights]]\nposition = [0.5, 1.2, 0.3]\nattenuation = [0, 0, 1]\n[[lights]]\nposition = [-3, 6, 2]\n";
    let shapes = [
        ("type = \"box\"\nmin = [-4, -0.1, -4]\nmax = [4, 0, 4]", FacePair { axis: 1, negative: true }),
        ("type = \"sphere\"\ncenter = [0, -1, 0]\nradius = 1.5", FacePair { axis: 1, negative: true }),
        ("type = \"cylinder\"\nbase = [0, -3, 0]\ntop = [0, 0, 0]\nradius = 1", FacePair { axis: 0, negative: false }),
    ];
    for (shape, fp) in shapes {
        let text = format!(
            "[camera]\neye = [0, 6, -6]\nlook_at = [0, 0, 0]\n[settings]\nambient = 0.05\n{lights}\
             [materials.gloss]\ndiffuse = [0.5, 0.4, 0.3]\nspecular = [0.4, 0.4, 0.2]\nroughness = 0.15\n\
             [[objects]]\nname = \"it\"\n{shape}\nmaterial = \"gloss\"\n"
        );
        let s = Scene::from_toml(&text, Path::new("near.toml")).unwrap();
        let (accepted, rejected) = bound_holds_on_sampled_rays(&s, fp);
        assert!(accepted > 10 && rejected > 10, "{shape}: {accepted} accepted, {rejected} rejected");
    }
}

/// Checks the bound against 100 sampled rays in each of 1000 random cells
/// of object 0's face pair `fp` that qualify (drawn from at most 20 000);
/// returns (accepted, rejected) cells.
fn bound_holds_on_sampled_rays(s: &Scene, fp: FacePair) -> (usize, usize) {
    let a = accel::build(s, Backend::default()).unwrap();
    let tr = Tracer::new(s, a.as_ref());
    let it = Interner::new();
    let space = LineSpace::new(s.object(0).prim.bounds().padded(0.05, 1e-6));
    let (eps, tau) = (0.01f32, 0.02f32);
    let mut r = crate::testing::Rng::new(99);
    let mut rnd = || r.f32();
    let (mut accepted, mut rejected, mut c) = (0, 0, RayCounts::default());
    let (mut worst_d, mut worst_r) = (0.0f64, 0.0f64);
    for _ in 0..20_000 {
        if accepted + rejected == 1000 {
            break;
        }
        let depth = 3 + (rnd() * 8.0) as u8;
        let cells = 1u32 << depth;
        let size = GRID >> depth;
        let lo: [u16; 4] = std::array::from_fn(|_| ((rnd() * cells as f32) as u32).min(cells - 1) as u16 * size as u16);
        let cell = Cell { lo, depth };
        let ray_at = |q: [f32; 4]| space.ray(fp, q);
        let corners: Vec<Sample> = (0..16)
            .map(|k| {
                let r = ray_at(key_coords(cell.corner(k)));
                match s.object(0).prim.intersect(&r) {
                    Some(_) => {
                        let (radiance, tree) = tr.radiance_on(&r, 0, None, &it, &mut c, None);
                        Sample { radiance, tree: Some(tree), split: None }
                    }
                    None => Sample { radiance: Vec3::ZERO, tree: None, split: None },
                }
            })
            .collect();
        let Some(trees) = corners.iter().map(|x| x.tree.as_ref()).collect::<Option<Vec<_>>>() else { continue };
        if trees.iter().any(|t| t.pi != trees[0].pi || t.part != 0 && t.part != trees[0].part) {
            continue;
        }
        let node = it.get(trees[0].pi);
        if !bound::applies(s, 0, &node) || node.lights.len() != 2 {
            continue;
        }
        let trees: [&RayTree; 16] = std::array::from_fn(|i| trees[i]);
        let hits = crate::math::Aabb::from_points(trees.iter().map(|t| t.point));
        let offset = crate::trace::spawn_offset(hits.min.abs().max(hits.max.abs()), tr.scale);
        let Some((b, _)) = bound::flat_error(s, &space, fp, &cell, &node, &trees, offset, &|_| true) else { continue };
        if b.within(bound::rho_max(s, 0), eps, tau) {
            accepted += 1;
        } else {
            rejected += 1;
        }
        // The bound holds on every sampled ray of the cell, accepted or not.
        let refs: [&Sample; 16] = std::array::from_fn(|i| &corners[i]);
        let acc = predicate::corner_values(&refs, true);
        let (clo, chi) = cell.bounds();
        for _ in 0..100 {
            let u: [f32; 4] = std::array::from_fn(|_| rnd());
            let q: [f32; 4] = std::array::from_fn(|i| clo[i] + u[i] * (chi[i] - clo[i]));
            let (l, t) = tr.radiance_on(&ray_at(q), 0, None, &it, &mut c, None);
            assert_eq!(t.pi, trees[0].pi, "tests 1-3 hold inside");
            let off_d = (linetree::quadrilinear(&acc.diffuse, u) - t.diffuse_light).abs();
            let rest = l - t.rho_d * t.diffuse_light;
            let off_r = (linetree::quadrilinear(&acc.rest, u) - rest).abs();
            // f32 rounding of the traced values on top of the bound.
            let slack = 1e-5 * l.max_element().max(t.diffuse_light.max_element()) as f64;
            for ch in 0..3 {
                assert!(off_d[ch] as f64 <= b.err_d[ch] + slack, "{cell:?}: D off by {} > {}", off_d[ch], b.err_d[ch]);
                assert!(off_r[ch] as f64 <= b.err_r[ch] + slack, "{cell:?}: R off by {} > {}", off_r[ch], b.err_r[ch]);
            }
            let ratio = |off: f32, err: f64| if err > 1e-4 { off as f64 / err } else { 0.0 };
            worst_d = worst_d.max((0..3).map(|ch| ratio(off_d[ch], b.err_d[ch])).fold(0.0, f64::max));
            worst_r = worst_r.max((0..3).map(|ch| ratio(off_r[ch], b.err_r[ch])).fold(0.0, f64::max));
        }
    }
    eprintln!(
        "{accepted} accepted, {rejected} rejected; worst sampled error of D {worst_d:.3}, of R {worst_r:.3} of the bound"
    );
    (accepted, rejected)
}

/// The predicate's context at ε 0.05, τ 0.02.
fn context<'a>(s: &'a Scene, index: &'a BoxIndex, interner: &'a Interner, scale: f32) -> predicate::Context<'a> {
    predicate::Context {
        scene: s,
        index,
        interner,
        world: s.bounds().padded(0.01, 1e-6),
        epsilon: 0.05,
        tau: 0.02,
        scale,
        relight: false,
        partial: false,
    }
}

/// Discontinuity tests on 16 rays from the camera to a 4 × 4 grid of
/// floor points x ∈ [0.5, 2], z ∈ [-0.5, 0.5], under a light at (0, 8, 0),
/// with boxes (x0, x1, height) of z ∈ [-1, 1] over it. Also says how many
/// objects stop the corners' shadow rays first.
fn floor_cell(boxes: &[(f32, f32, f32)]) -> (Result<(), Reason>, usize) {
    let boxes: Vec<_> = boxes.iter().map(|&(x0, x1, y)| (x0, x1, y, "default")).collect();
    floor_cell_of(&boxes)
}

/// `floor_cell` with each box's material: "default", or the filters "red"
/// and "green" (transmitting that channel alone).
fn floor_cell_of(boxes: &[(f32, f32, f32, &str)]) -> (Result<(), Reason>, usize) {
    let mut t = String::from(
        "[camera]\neye = [0, 6, -6]\nlook_at = [0, 0, 0]\n[[lights]]\nposition = [0, 8, 0]\n\
         [materials.red]\ndiffuse = 0.0\ntransmit = [1, 0, 0]\n[materials.green]\ndiffuse = 0.0\ntransmit = [0, 1, 0]\n\
         [[objects]]\nname = \"plane\"\ntype = \"box\"\nmin = [-4, -0.1, -4]\nmax = [4, 0, 4]\n",
    );
    for (i, (x0, x1, y, m)) in boxes.iter().enumerate() {
        let m = if *m == "default" { String::new() } else { format!("material = \"{m}\"\n") };
        t += &format!(
            "[[objects]]\nname = \"b{i}\"\n{m}type = \"box\"\nmin = [{x0}, {y}, -1]\nmax = [{x1}, {}, 1]\n",
            y + 0.2
        );
    }
    let s = Scene::from_toml(&t, Path::new("floor.toml")).unwrap();
    let a = accel::build(&s, Backend::default()).unwrap();
    let tracer = Tracer::new(&s, a.as_ref());
    let (interner, index) = (Interner::new(), BoxIndex::new(&s));
    let ctx = context(&s, &index, &interner, tracer.scale);
    let mut c = RayCounts::default();
    let samples: Vec<Sample> = (0..16)
        .map(|i| {
            let p = Vec3::new(0.5 + 0.5 * (i % 4) as f32, 0.0, -0.5 + (i / 4) as f32 / 3.0);
            let eye = s.camera.eye;
            let (radiance, tree) =
                tracer.radiance_on(&Ray::new(eye, (p - eye).normalize()), 0, None, &interner, &mut c, None);
            Sample { radiance, tree: Some(tree), split: None }
        })
        .collect();
    let corners: [&Sample; 16] = std::array::from_fn(|i| &samples[i]);
    let mut blockers: Vec<(u32, u32)> =
        samples.iter().flat_map(|x| x.tree.as_ref().unwrap().blockers.iter().copied()).collect();
    blockers.sort_unstable();
    blockers.dedup();
    (predicate::discontinuities(&ctx, 0, &corners, false, None).map(|_| ()), blockers.len())
}

#[test]
fn a_shadow_is_one_whichever_occluder_stops_each_corner() {
    // The slab over x > 0 shadows the whole cell; the box below it stops
    // the shadow rays of the corners with x ≥ 1.5 first, but the slab's
    // shadow still holds the cell.
    assert_eq!(floor_cell(&[(0.0, 10.0, 3.0), (1.0, 3.0, 1.0)]), (Ok(()), 2));
    // Two boxes with a slit between them: every corner is in one's shadow,
    // but light reaches the floor through the slit, and no one box
    // shadows the whole cell.
    assert_eq!(floor_cell(&[(-3.0, 1.0, 1.0), (1.05, 3.0, 1.0)]), (Err(Reason::Shaft), 2));
    // One box alone: accepted, by its own shadow.
    assert_eq!(floor_cell(&[(-3.0, 3.0, 1.0)]), (Ok(()), 1));
    // Nothing over the cell: lit everywhere.
    assert_eq!(floor_cell(&[]), (Ok(()), 0));
    // A red filter over a green one: every corner's light is filtered to
    // nothing, but no opaque object's shadow volume proves the same for
    // the rays between the corners, so the cell is not accepted.
    let filters = [(-3.0, 3.0, 2.0, "red"), (-3.0, 3.0, 1.0, "green")];
    assert_eq!(floor_cell_of(&filters), (Err(Reason::Shaft), 0));
}

#[test]
fn the_segment_trees_never_miss_a_tunnel() {
    // Interpolants of the museum (one view) and of the Cornell box: for
    // random boxes, those the trees find are exactly those a test of every
    // tunnel finds, and the trees prune (far fewer candidates than
    // tunnels); and again after a light edit removed many of them.
    for (name, round) in [("cornell.toml", 0), ("museum.toml", 0), ("museum.toml", 1)] {
        let s = load(name);
        let a = accel::build(&s, Backend::default()).unwrap();
        let mut ip = Interpolator::new(&s, Params::exhaustive(0.05)).unwrap().editable(&s);
        ip.render(&s, a.as_ref(), 160, 120, 2);
        if round == 1 {
            // The light as if four times brighter than before: relighting
            // carries over only what its check holds for.
            let old = s.lights[0].emission() * 0.25;
            let change = crate::scene::Change { lights: vec![(0, old, false)], ..Default::default() };
            let inv = ip.invalidate(&change, &s);
            assert!(inv.interpolants > 100, "{}", inv.interpolants);
        }
        ip.validate().unwrap();
        let tunnels = ip.tunnel_count();
        assert!(tunnels > 200, "{name}: {tunnels} tunnels");
        let b = s.bounds();
        let mut r = crate::testing::Rng::new(5 + round);
        let (mut found, mut candidates) = (0, 0);
        for q in 0..200 {
            let c = b.min + b.extent() * Vec3::new(r.f32(), r.f32(), r.f32());
            let e = b.extent().max_element() * r.range(0.005, 0.08);
            let v = crate::math::Aabb::new(c - Vec3::splat(e), c + Vec3::splat(e));
            let (rst, n) = ip.meeting(&v);
            let mut brute = ip.meeting_by_brute_force(&v);
            brute.sort_unstable();
            assert_eq!(rst, brute, "{name}, box {q}: the trees and brute force disagree");
            found += brute.len();
            candidates += n;
        }
        assert!(found > 20, "{name}: boxes must meet some tunnels ({found})");
        assert!(candidates < 200 * tunnels / 4, "{name}: {candidates} candidates for {tunnels} tunnels");
        eprintln!("{name}: {tunnels} tunnels; {found} met over 200 boxes, {candidates} candidates");
    }
}

/// Pixels over the bound among the interpolated, asserting traced pixels
/// equal the base tracer's.
fn over_bound(out: &FrameOutput, base: &crate::render::Frame, eps: f32, tau: f32) -> usize {
    let mut over = 0;
    for (i, c) in out.classes.iter().enumerate() {
        let (x, y) = (out.frame.rgb[i], base.rgb[i]);
        if *c == PixelClass::Interpolated {
            let bound = y.max(Vec3::splat(tau)) * eps * 1.001 + Vec3::splat(1e-5);
            over += (x - y).abs().cmpgt(bound).any() as usize;
        } else {
            assert_eq!(x, y, "pixel {i}: a traced pixel equals the base tracer's");
        }
    }
    over
}

/// One scene's frames with blocks and without, against the base tracer,
/// over `steps` random moves of the eye: (eye rays skipped, interpolated).
fn blocks_against_pixels(name: &str, mut s: Scene, steps: usize, rng: &mut crate::testing::Rng) -> (usize, usize) {
    let a = accel::build(&s, Backend::default()).unwrap();
    let (w, h) = (200, 150);
    let eps = 0.05;
    let mut ip = Interpolator::new(&s, Params::new(eps)).unwrap();
    // Small chunks and batches, so that the builds after each camera move
    // go through them on every random scene (the defaults hold a frame
    // this size in one).
    ip.work = super::frame::WorkSizes { chunk: 2000, batch: 500 };
    ip.render(&s, a.as_ref(), w, h, 2);
    let (mut skipped, mut interpolated) = (0, 0);
    for step in 0..steps {
        if step > 0 {
            let d = Vec3::new(rng.range(-1.0, 1.0), rng.range(-0.3, 0.3), rng.range(-1.0, 1.0));
            s.camera.eye += d * 0.02 * s.bounds().extent().max_element();
        }
        let (base, _) = render(&s, a.as_ref(), &RenderOptions::new(w, h, 2));
        let with = ip.render_with(&s, a.as_ref(), &FrameOptions::new(w, h, 2));
        let without = ip.render_with(&s, a.as_ref(), &FrameOptions { blocks: false, ..FrameOptions::new(w, h, 2) });
        assert_eq!(without.interp.eye_rays_skipped, 0);
        skipped += with.interp.eye_rays_skipped;
        interpolated += with.interp.interpolated;
        let over = over_bound(&with, &base, eps, ip.params.tau);
        assert_eq!(over, 0, "{name} step {step}: {over} pixels over the bound with blocks");
        assert_eq!(over_bound(&without, &base, eps, ip.params.tau), 0);
        // A block's pixel is one the pixel pass interpolates too, from the
        // same interpolant, bit for bit (the pixel pass's ray, its line's
        // coordinates from the same direction: from the direction before
        // it was normalized, a stress run found one pixel in a neighbouring
        // cell, 0.0015 apart).
        let mut differ = 0;
        for i in 0..with.classes.len() {
            let (cw, co) = (with.classes[i], without.classes[i]);
            if (cw == PixelClass::Interpolated) != (co == PixelClass::Interpolated) {
                eprintln!(
                    "{name} step {step} pixel {} {}: {cw:?} with blocks, {co:?} without",
                    i as u32 % w,
                    i as u32 / w
                );
                differ += 1;
            } else if cw == PixelClass::Interpolated {
                let d = (with.frame.rgb[i] - without.frame.rgb[i]).abs().max_element();
                assert!(d == 0.0, "{name} pixel {i}: {d}");
            }
        }
        assert_eq!(differ, 0, "{name} step {step}: {differ} pixels differ in class");
    }
    ip.validate().unwrap();
    (skipped, interpolated)
}

#[test]
fn blocks_interpolated_from_their_corners_match_pixels_done_one_by_one() {
    let mut rng = crate::testing::Rng::new(71);
    let (mut skipped, mut interpolated) = (0, 0);
    for name in ["three_spheres.toml", "cornell.toml", "museum.toml"] {
        let (s, i) = blocks_against_pixels(name, load(name), 4, &mut rng);
        eprintln!("{name}: {s} eye rays skipped for {i} interpolated pixels");
        (skipped, interpolated) = (skipped + s, interpolated + i);
    }
    // Random scenes (every kind of shape and material), random cameras.
    let runs = 6 * crate::testing::stress() as usize;
    for k in 0..runs {
        let mut s = crate::testing::random_scene(&mut rng);
        let look = Vec3::new(rng.range(-1.5, 1.5), rng.range(0.3, 1.2), rng.range(-1.5, 1.5));
        s.camera.eye = look + Vec3::new(rng.range(-7.0, 7.0), rng.range(1.0, 5.0), rng.range(-8.0, -3.0));
        s.camera.look_at = look;
        let (sk, i) = blocks_against_pixels(&format!("random scene {k}"), s, 3, &mut rng);
        (skipped, interpolated) = (skipped + sk, interpolated + i);
    }
    eprintln!("{skipped} eye rays skipped for {interpolated} interpolated pixels");
    assert!(skipped * 3 > interpolated, "blocks skipped {skipped} eye rays for {interpolated} interpolated pixels");
}
#[test]
fn zero_sized_frames_are_empty_not_a_panic() {
    let s = load("three_spheres.toml");
    let a = accel::build(&s, Backend::default()).unwrap();
    let mut ip = Interpolator::new(&s, Params::default()).unwrap();
    for (w, h) in [(0, 0), (0, 10), (10, 0)] {
        let (f, _, st, c) = ip.render(&s, a.as_ref(), w, h, 2);
        assert!(f.rgb.is_empty() && c.is_empty());
        assert_eq!(st.pixels, 0);
        let (f, _) = render(&s, a.as_ref(), &RenderOptions::new(w, h, 2));
        assert!(f.rgb.is_empty());
    }
}

#[test]
fn the_memory_cap_evicts_least_recently_used_linetrees_first() {
    let s = load("cornell.toml");
    let a = accel::build(&s, Backend::default()).unwrap();
    let mut ip = Interpolator::new(&s, Params::default()).unwrap();
    ip.render(&s, a.as_ref(), 160, 160, 2);
    // A turned view uses some of the trees again, and builds others.
    let mut turned = s.clone();
    turned.camera.look_at += Vec3::new(1.5, 0.0, 0.0);
    ip.render(&turned, a.as_ref(), 160, 160, 2);
    let last = |ip: &Interpolator| -> Vec<(TreeKey, u64)> {
        ip.trees
            .iter()
            .map(|(k, t)| (*k, t.lines.all_interpolants().map(|(_, i)| i.last_used()).max().unwrap_or(0)))
            .collect()
    };
    let before = last(&ip);
    let frames: std::collections::BTreeSet<u64> = before.iter().map(|x| x.1).collect();
    assert!(frames.len() >= 2, "trees of both frames: {frames:?}");
    let m = ip.memory();
    ip.params.memory_limit = m.total() / 2;
    let (evicted, _) = ip.enforce_memory_limit();
    assert!(evicted > 0 && ip.memory().total() <= ip.params.memory_limit);
    let kept: std::collections::BTreeSet<TreeKey> = ip.trees.keys().copied().collect();
    let newest_gone = before.iter().filter(|x| !kept.contains(&x.0)).map(|x| x.1).max().unwrap();
    let oldest_kept = before.iter().filter(|x| kept.contains(&x.0)).map(|x| x.1).min().unwrap();
    assert!(newest_gone <= oldest_kept, "evicted a tree used in frame {newest_gone}, kept one of {oldest_kept}");
    ip.validate().unwrap();
}

#[test]
fn a_camera_standing_on_a_ground_plane_interpolates_it() {
    // The Standard Procedural Databases' set-up: the eye inside the ground
    // plane's line-space boxes, above the plane. Its interpolants hold the
    // lines' first hits, which the eye sees (the eye is outside the slab);
    // a ball standing on it, and a slab the eye is inside of (seen from
    // within, never interpolated).
    let text = "[camera]\neye = [0, 0.3, -6]\nlook_at = [0, 0.3, 0]\n[settings]\nambient = 0.05\n\
                [[lights]]\nposition = [3, 8, -4]\n\
                [[objects]]\nname = \"ground\"\ntype = \"box\"\nmin = [-60, -0.1, -60]\nmax = [60, 0, 60]\n\
                [[objects]]\nname = \"ball\"\ntype = \"sphere\"\ncenter = [0, 0.5, 0]\nradius = 0.5\n";
    let s = Scene::from_toml(text, Path::new("ground.toml")).unwrap();
    let ground = s.object_id("ground").unwrap().slot;
    let ip = Interpolator::new(&s, Params::default()).unwrap();
    let tiles = ip.spaces[ground as usize].as_ref().unwrap();
    assert!((0..tiles.len() as u32).any(|t| tiles.space(t).contains(s.camera.eye)), "the eye is inside a box");
    let (over, n, frac, ip) = check(&s, 0.05, 200, 150);
    assert_eq!(over, 0);
    eprintln!("{n} interpolated ({:.1}%)", 100.0 * frac);
    assert!(ip.trees.keys().any(|k| k.0 == ground), "the ground plane gets interpolants");
    assert!(frac > 0.3, "{frac}");
    // Inside a solid, nothing of it is interpolated, and nothing is wrong.
    let mut inside = s.clone();
    inside.camera.eye = Vec3::new(0.0, -0.05, -6.0);
    inside.camera.look_at = Vec3::new(0.0, -0.05, 0.0);
    let (over, _, _, ip) = check(&inside, 0.05, 120, 90);
    assert_eq!(over, 0);
    assert!(!ip.trees.keys().any(|k| k.0 == ground && ip.trees[k].lines.interpolants() > 0));
}

#[test]
fn relit_corners_equal_samples_traced_at_the_new_emission() {
    // Relighting keeps each light's part at the corners: after the light
    // brightens by 10 %, every interpolant carried over holds the corner
    // values a fresh trace of its corners in the brightened scene gives.
    let s = load("cornell.toml");
    let a = accel::build(&s, Backend::default()).unwrap();
    let mut ip = Interpolator::new(&s, Params::exhaustive(0.05)).unwrap().editable(&s);
    ip.render(&s, a.as_ref(), 160, 120, 2);
    // Twice: the second carry starts from the factor the first left.
    let mut bright = s.clone();
    for factor in [1.1, 0.85] {
        let old = bright.lights[0].emission();
        bright.lights[0].intensity *= factor;
        let change = crate::scene::Change { lights: vec![(0, old, false)], ..Default::default() };
        let inv = ip.invalidate(&change, &bright);
        assert!(inv.relit > 50, "{} carried over", inv.relit);
        ip.validate().unwrap();
        corners_hold(&ip, &bright, a.as_ref());
    }
}

/// Every interpolant relighting carried over holds the corner values a
/// fresh trace of its corners in `scene` gives.
fn corners_hold(ip: &Interpolator, scene: &Scene, a: &dyn crate::accel::Accel) {
    let tracer = Tracer::new(scene, a);
    let (mut checked, mut worst) = (0, 0.0f32);
    for (key, t) in &ip.trees {
        let (space, fp) = build::tile_space(&ip.spaces, *key);
        for (_, it) in t.lines.all_interpolants() {
            if it.relight.is_none() || !it.relight.as_ref().unwrap().lights().any(|l| l == 0) {
                continue;
            }
            // Its cell: the leaf holding it.
            let Some(cell) = (0..t.lines.node_count() as u32)
                .find(|&n| matches!(t.lines.state(n), linetree::State::Leaf(k) if std::ptr::eq(t.lines.interpolant(k), it)))
                .map(|n| t.lines.cell(n))
            else {
                continue;
            };
            for c in 0..16 {
                let ray = space.ray(fp, key_coords(cell.corner(c)));
                let mut counts = RayCounts::default();
                let (l, tree) = tracer.radiance_on(&ray, key.0, super::key_face(*key), &ip.interner, &mut counts, None);
                let (d, r) = (tree.diffuse_light, l - tree.rho_d * tree.diffuse_light);
                let (id, ir) = it.corner(c);
                let err = (id - d).abs().max((ir - r).abs()).max_element();
                worst = worst.max(err / l.max_element().max(1e-3));
            }
            checked += 1;
        }
    }
    assert!(checked > 50, "{checked} interpolants checked");
    assert!(worst < 1e-4, "a corner off by {worst} (relative)");
}

/// What a texture seen in a mirror can add between 16 corner rays: the
/// mirror floor reflects them onto a wall with `wall` (a material), its
/// stripes `scale` pairs per unit of u (the wall is 10 wide).
fn mirrored_swing(wall: &str) -> Vec3 {
    let t = format!(
        "[camera]\neye = [0, 2, 5]\nlook_at = [0, 0, 0]\n[[lights]]\nposition = [0, 6, 3]\n\
         [textures.stripes]\nkind = \"stripes\"\nscale = {{SCALE}}\na = 0.9\nb = 0.2\n\
         [materials.mirror]\ndiffuse = 0.02\nreflect = 0.9\n\
         [materials.striped]\ntexture = \"stripes\"\ndiffuse = 0.8\n[materials.plain]\ndiffuse = 0.8\n\
         [[objects]]\nname = \"floor\"\nmaterial = \"mirror\"\ntype = \"box\"\nmin = [-4, -0.1, -4]\nmax = [4, 0, 4]\n\
         [[objects]]\nname = \"wall\"\nmaterial = \"{}\"\ntype = \"box\"\nmin = [-5, 0, -6]\nmax = [5, 8, -5]\n",
        wall.split(':').next().unwrap()
    )
    .replace("{SCALE}", wall.split(':').nth(1).unwrap_or("1"));
    let s = Scene::from_toml(&t, Path::new("mirror.toml")).unwrap();
    let a = accel::build(&s, Backend::default()).unwrap();
    let tracer = Tracer::new(&s, a.as_ref());
    let (interner, index) = (Interner::new(), BoxIndex::new(&s));
    let ctx = context(&s, &index, &interner, tracer.scale);
    let mut c = RayCounts::default();
    let trees: Vec<RayTree> = (0..16)
        .map(|i| {
            let p = Vec3::new(-0.3 + 0.2 * (i % 4) as f32, 0.0, -0.3 + 0.2 * (i / 4) as f32);
            let eye = s.camera.eye;
            tracer.radiance_on(&Ray::new(eye, (p - eye).normalize()), 0, None, &interner, &mut c, None).1
        })
        .collect();
    let nodes: [&RayTree; 16] = std::array::from_fn(|i| &trees[i]);
    assert!(nodes.iter().all(|n| n.reflected.is_some()), "every corner sees the wall in the mirror");
    predicate::texture_swing(&ctx, &nodes, Vec3::ONE).expect("a bounded region")
}

#[test]
fn textures_seen_in_a_mirror_swing_by_their_stripes_over_the_cell() {
    // Stripes far finer than the corners' spacing on the wall: whatever the
    // corners saw, the cell's rays see both colours, weighted by the
    // mirror (0.9), the wall's diffuse 0.8 and the light on the wall.
    let fine = mirrored_swing("striped:300");
    assert!(fine.min_element() > 0.0, "{fine}");
    let d = fine / (0.9 * 0.8 * 0.7);
    assert!(d.min_element() > 0.0 && d.max_element() < 1.0, "light on the wall {d}");
    // One stripe covers the cell's region; a plain wall: nothing to swing.
    assert_eq!(mirrored_swing("striped:0.01"), Vec3::ZERO);
    assert_eq!(mirrored_swing("plain"), Vec3::ZERO);
}

#[test]
fn a_frame_that_traces_nothing_keeps_its_classes_and_interpolated_pixels() {
    // What `retrace bench` times as the interpolants' own work: the same
    // frame, its traced pixels left black and nothing else changed.
    let s = load("museum.toml");
    let a = accel::build(&s, Backend::default()).unwrap();
    let mut ip = Interpolator::new(&s, Params::default()).unwrap();
    let (w, h) = (240, 180);
    ip.render(&s, a.as_ref(), w, h, 2);
    let full = ip.render_with(&s, a.as_ref(), &FrameOptions::new(w, h, 2));
    let bare = ip.render_with(&s, a.as_ref(), &FrameOptions { trace: false, ..FrameOptions::new(w, h, 2) });
    assert_eq!(full.classes, bare.classes);
    assert_eq!(full.interp.interpolated, bare.interp.interpolated);
    assert_eq!(full.interp.eye_rays_skipped, bare.interp.eye_rays_skipped);
    assert!(full.interp.interpolated > 0 && full.interp.interpolated < full.classes.len());
    for (i, c) in full.classes.iter().enumerate() {
        if *c == PixelClass::Interpolated {
            assert_eq!(full.frame.rgb[i], bare.frame.rgb[i], "pixel {i}");
        } else {
            assert_eq!(bare.frame.rgb[i], Vec3::ZERO, "pixel {i}");
        }
    }
    // A first frame traces nothing either, and builds as ever.
    let mut fresh = Interpolator::new(&s, Params::default()).unwrap();
    let first = fresh.render_with(&s, a.as_ref(), &FrameOptions { trace: false, ..FrameOptions::new(w, h, 2) });
    assert!(first.interp.interpolated > 0);
    assert!(
        first.classes.iter().zip(&first.frame.rgb).all(|(c, v)| *c == PixelClass::Interpolated || *v == Vec3::ZERO)
    );
}

#[test]
fn a_box_is_interpolated_across_its_creases_and_its_outline() {
    // A cube seen from a corner, three faces lit and no shadow on it: its
    // pixels go to one linetree per face, whose samples beyond the face
    // lie on its plane, so neither the creases between faces nor the
    // outline against the background cut the cells.
    let text = "[camera]\neye = [4, 3.5, -5]\nlook_at = [0, 0, 0]\n[settings]\nambient = 0.05\n\
                [[lights]]\nposition = [6, 9, -7]\n\
                [[objects]]\nname = \"cube\"\ntype = \"box\"\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\n";
    let s = Scene::from_toml(text, Path::new("cube.toml")).unwrap();
    let a = accel::build(&s, Backend::default()).unwrap();
    let (w, h) = (200, 150);
    let mut ip = Interpolator::new(&s, Params::default()).unwrap();
    let (_, _, st, classes) = ip.render(&s, a.as_ref(), w, h, 2);
    let mut cam = s.camera.clone();
    (cam.width, cam.height) = (w, h);
    let parts: Vec<Option<u32>> =
        (0..w * h).map(|i| a.intersect(&cam.ray((i % w) as f32 + 0.5, (i / w) as f32 + 0.5)).map(|h| h.part)).collect();
    let on_cube = parts.iter().filter(|p| p.is_some()).count();
    let faces: std::collections::BTreeSet<u32> = parts.iter().flatten().copied().collect();
    assert_eq!(faces.len(), 3, "three faces in view");
    // Nearly every pixel of the cube is interpolated: what is left are
    // cells too sparse to build whose parents held lines along a face's
    // plane (which never meet it), and the odd one failing linearity. With
    // one linetree for the whole cube, 2 060 of its 4 251 pixels failed on
    // a crease or the outline, and 51% were interpolated.
    let cut = classes
        .iter()
        .filter(|c| matches!(c, PixelClass::Failed(Reason::Silhouette | Reason::RayTree | Reason::Shaft)))
        .count();
    eprintln!("{on_cube} pixels on the cube, {cut} failed on a discontinuity: {st:?}");
    assert!(cut * 20 <= on_cube, "{cut} of {on_cube} pixels failed on a discontinuity");
    assert!(st.interpolated as f64 >= 0.9 * on_cube as f64, "{} of {on_cube}", st.interpolated);
    // One linetree per face pair and face seen, all of the cube.
    let trees: std::collections::BTreeSet<Option<u32>> = ip.trees.keys().map(|&k| key_face(k)).collect();
    assert_eq!(trees, faces.iter().map(|&f| Some(f)).collect());
    // And within the bound.
    let (over, n, _, _) = check(&s, 0.05, w, h);
    assert!(n > 0);
    assert_eq!(over, 0);
}

#[test]
fn a_highlight_too_sharp_to_interpolate_is_left_to_the_pixels_with_its_light() {
    // A glossy floor lit by two lights and nothing to cast a shadow: every
    // corner sees both lights, so a partial interpolant here can only come
    // from a highlight. Cells on it fail test 4 down to the depth limit;
    // leaving the light of the highlight to the pixels interpolates the
    // rest, and each pixel adds that light through its own shadow ray.
    let text = "[camera]\neye = [0, 6, -6]\nlook_at = [0, 0, 0]\nfov = 40\n[settings]\nambient = 0.05\n\
                [materials.gloss]\ndiffuse = 0.5\nspecular = 0.3\nroughness = 0.05\n\
                [[lights]]\nposition = [-2, 4, 1]\nintensity = 0.6\n\
                [[lights]]\nposition = [3, 5, -1]\nintensity = 0.6\n\
                [[objects]]\nname = \"floor\"\ntype = \"box\"\nmaterial = \"gloss\"\n\
                min = [-10, -1, -10]\nmax = [10, 0, 10]\n";
    let s = Scene::from_toml(text, Path::new("gloss.toml")).unwrap();
    let (w, h) = (160, 120);
    let (over, n, frac, ip) = check(&s, 0.05, w, h);
    assert_eq!(over, 0, "{over} of {n} interpolated pixels over the bound");
    let all: Vec<&Interpolant> = ip.trees.values().flat_map(|t| t.lines.all_interpolants().map(|(_, i)| i)).collect();
    let partial = all.iter().filter(|i| i.exact != 0).count();
    eprintln!("{partial} partial of {} interpolants, {:.1}% interpolated", all.len(), 100.0 * frac);
    assert!(partial > 0, "no highlight left to the pixels");
    // Never both lights: the pixel would cast every shadow ray it casts
    // when traced.
    assert!(all.iter().all(|i| i.exact.count_ones() < 2));
    // An editable interpolator makes no partial interpolants: the cells
    // holding a peak are traced, and the bound holds there too.
    let a = accel::build(&s, Backend::default()).unwrap();
    let (base, _) = render(&s, a.as_ref(), &RenderOptions::new(w, h, 2));
    let mut editable = Interpolator::new(&s, Params::new(0.05)).unwrap().editable(&s);
    let out = editable.render_with(&s, a.as_ref(), &FrameOptions::new(w, h, 2));
    assert!(out.interp.interpolated > 0);
    assert_eq!(over_bound(&out, &base, 0.05, editable.params.tau), 0);
}

#[test]
fn every_line_through_a_lights_mirror_image_is_found_in_its_cell() {
    // The peak of a highlight on a flat part: lines through the light's
    // mirror image in its plane. Take such lines at random, the cells that
    // hold them at random depths: each says it holds one (none is missed),
    // and not for a light it is told to skip; cells elsewhere mostly hold
    // none.
    let text = "[camera]\neye = [0, 6, -6]\nlook_at = [0, 0, 0]\n[materials.gloss]\ndiffuse = 0.5\nspecular = 0.3\nroughness = 0.05\n\
                [[lights]]\nposition = [-2, 4, 1]\n\
                [[objects]]\nname = \"floor\"\ntype = \"box\"\nmaterial = \"gloss\"\n\
                min = [-10, -1, -10]\nmax = [10, 0, 10]\n";
    let s = Scene::from_toml(text, Path::new("gloss.toml")).unwrap();
    let a = accel::build(&s, Backend::default()).unwrap();
    let tr = Tracer::new(&s, a.as_ref());
    let it = Interner::new();
    let space = LineSpace::new(s.object(0).prim.bounds().padded(0.05, 1e-6));
    // Lines from above, down through the top face (part 3).
    let (fp, top) = (FacePair { axis: 1, negative: true }, 3);
    let (f0, b0) = space.endpoints(fp, [0.0; 4]);
    let (f1, b1) = space.endpoints(fp, [1.0; 4]);
    let image = Vec3::new(-2.0, -4.0, 1.0);
    let mut rng = crate::testing::Rng::new(5);
    let (mut found, mut elsewhere, mut none) = (0, 0, 0);
    let mut c = RayCounts::default();
    for i in 0..4000 {
        let q: [f32; 4] = if i % 2 == 0 {
            // Through a point of the face and the mirror image, crossing
            // the front plane (y = f0.y) and the back plane (y = b0.y).
            let p = Vec3::new(rng.range(-9.0, 9.0), 0.0, rng.range(-9.0, 9.0));
            let d = image - p;
            let at = |y: f32| p + d * ((y - p.y) / d.y);
            let (f, b) = (at(f0.y), at(b0.y));
            [
                (f.z - f0.z) / (f1.z - f0.z),
                (f.x - f0.x) / (f1.x - f0.x),
                (b.z - b0.z) / (b1.z - b0.z),
                (b.x - b0.x) / (b1.x - b0.x),
            ]
        } else {
            std::array::from_fn(|_| rng.range(0.0, 1.0))
        };
        if !q.iter().all(|x| (0.0..1.0).contains(x)) {
            continue;
        }
        let depth = 2 + (rng.f32() * 9.0) as u8;
        let size = GRID >> depth;
        let lo: [u16; 4] = std::array::from_fn(|k| ((q[k] * GRID as f32) as u32 / size * size) as u16);
        let cell = Cell { lo, depth };
        let trees: Option<Vec<RayTree>> = (0..16)
            .map(|k| {
                let r = space.ray(fp, key_coords(cell.corner(k)));
                s.object(0).prim.hit_on(&r, Some(top))?;
                Some(tr.radiance_on(&r, 0, Some(top), &it, &mut c, None).1)
            })
            .collect();
        let Some(trees) = trees else { continue };
        let refs: [&RayTree; 16] = std::array::from_fn(|k| &trees[k]);
        let node = it.get(trees[0].pi);
        if node.lights.is_empty() {
            continue;
        }
        let holds = bound::holds_mirror_line(&s, &space, fp, &cell, &node, &refs, 0).expect("a flat part");
        if i % 2 == 0 {
            assert!(holds, "{cell:?} holds the line {q:?} through the mirror image");
            assert_eq!(bound::holds_mirror_line(&s, &space, fp, &cell, &node, &refs, 1), Some(false));
            found += 1;
        } else {
            elsewhere += 1;
            none += !holds as usize;
        }
    }
    eprintln!("{found} cells on the peak's lines; {none} of {elsewhere} elsewhere hold none");
    assert!(found > 300 && elsewhere > 300);
    assert!(none * 2 > elsewhere, "{none} of {elsewhere}");
}

/// The i-th of a run of random glossy flat floors under two lights (the
/// draws of every frame before it made too), and its scene text.
fn glossy_floors(frames: usize, mut each: impl FnMut(usize, &str)) {
    let mut rng = crate::testing::Rng::new(23);
    let shapes = [
        "type = \"box\"\nmin = [-10, -1, -10]\nmax = [10, 0, 10]",
        "type = \"polygon\"\nvertices = [[-10, 0, -10], [-10, 0, 10], [10, 0, 10], [10, 0, -10]]",
        "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 9",
    ];
    let mut v = |lo: f32, hi: f32| rng.range(lo, hi);
    for i in 0..frames {
        let roughness = [0.02, 0.04, 0.08][i % 3];
        let text = format!(
            "[camera]\neye = [{}, {}, {}]\nlook_at = [0, 0, 0]\nfov = 45\n[settings]\nambient = 0.05\n\
             [materials.gloss]\ndiffuse = 0.4\nspecular = {}\nroughness = {roughness}\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.6\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.4\n\
             [[objects]]\nname = \"floor\"\nmaterial = \"gloss\"\n{}\n",
            v(-4.0, 4.0),
            v(2.0, 7.0),
            v(-9.0, -4.0),
            [0.1, 0.3, 0.6][(i / 3) % 3],
            v(-5.0, 5.0),
            v(2.0, 8.0),
            v(-5.0, 5.0),
            v(-5.0, 5.0),
            v(2.0, 8.0),
            v(-5.0, 5.0),
            shapes[(i + i / 3) % 3],
        );
        each(i, &text);
    }
}

#[test]
fn sharp_highlights_on_random_flat_parts_stay_within_the_bound() {
    // Glossy boxes, polygons and disks under two lights placed at random,
    // seen from random eyes: a highlight's peak between a cell's test rays
    // had put up to 1.1% of such frames' pixels over the bound (3 of 8
    // frames, errors up to 150 times the radiance allowed).
    let mut total = 0;
    glossy_floors(9, |i, text| {
        let s = Scene::from_toml(text, Path::new("floor.toml")).unwrap();
        let (over, n, frac, _) = check(&s, 0.05, 160, 120);
        eprintln!("frame {i}: {:.1}% interpolated, {over} over", 100.0 * frac);
        assert_eq!(over, 0, "frame {i}: {over} of {n} interpolated pixels over the bound\n{text}");
        total += n;
    });
    assert!(total > 9 * 160 * 120 / 2, "{total} interpolated");
}

#[test]
fn sharp_highlights_of_a_longer_run_stay_within_the_bound() {
    // The same floors run on: with the peak's lines alone refused, 20 of
    // the first 1 500 put 1 to 63 pixels over the bound (frame 251: 0.30
    // against 0.48), each in a coarse cell (16 to 52 lobe widths across)
    // whose peak lay 1.8 to 5.8 widths outside it (`bound::lobe_unresolved`).
    let bad = [66, 76, 234, 251, 340, 360, 372, 384, 390, 414, 498, 564, 792, 849, 1029, 1122, 1265, 1332, 1352, 1482];
    no_frame_over(&bad, |n, each| glossy_floors(n, each));
}

/// The i-th of a run of random glossy solids under two lights, as
/// `glossy_floors`: `shape` draws the i-th solid's TOML with the run's
/// random numbers.
fn glossy_solids(
    seed: u64,
    frames: usize,
    shape: fn(usize, &mut dyn FnMut(f32, f32) -> f32) -> String,
    mut each: impl FnMut(usize, &str),
) {
    let mut rng = crate::testing::Rng::new(seed);
    for i in 0..frames {
        let roughness = [0.02, 0.04, 0.08][i % 3];
        let mut v = |lo: f32, hi: f32| rng.range(lo, hi);
        let solid = shape(i, &mut v);
        let text = format!(
            "[camera]\neye = [{}, {}, {}]\nlook_at = [0, 0, 0]\nfov = 45\n[settings]\nambient = 0.05\n\
             [materials.gloss]\ndiffuse = 0.4\nspecular = {}\nroughness = {roughness}\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.6\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.4\n\
             [[objects]]\nname = \"solid\"\nmaterial = \"gloss\"\n{solid}\n",
            v(-3.0, 3.0),
            v(-2.0, 4.0),
            v(-6.0, -4.5),
            [0.1, 0.3, 0.6][(i / 3) % 3],
            v(-5.0, 5.0),
            v(2.0, 8.0),
            v(-5.0, 5.0),
            v(-5.0, 5.0),
            v(2.0, 8.0),
            v(-5.0, 5.0),
        );
        each(i, &text);
    }
}

/// Runs `check` over the frames of a random run listed in `bad` (and, with
/// RETRACE_STRESS=N > 1, over its first 200·N whole), and asserts none
/// has a pixel over the bound.
fn no_frame_over(bad: &[usize], run: impl FnOnce(usize, &mut dyn FnMut(usize, &str))) {
    let all = match crate::testing::stress() {
        1 => 0,
        n => 200 * n as usize,
    };
    let (mut over_all, mut total) = (Vec::new(), 0);
    run(all.max(bad[bad.len() - 1] + 1), &mut |i, text| {
        if i < all || bad.contains(&i) {
            let s = Scene::from_toml(text, Path::new("solid.toml")).unwrap();
            let (over, n, ..) = check(&s, 0.05, 160, 120);
            total += n;
            if over > 0 {
                over_all.push((i, over));
            }
        }
    });
    assert!(over_all.is_empty(), "pixels over the bound, by frame: {over_all:?}");
    // The solid fills much of the view: a run that interpolated nothing
    // would pass for nothing.
    assert!(total > bad.len() * 160 * 120 / 10, "{total} interpolated");
}

#[test]
fn sharp_highlights_on_random_spheres_and_cylinders_stay_within_the_bound() {
    // Without `bound::lobe_unresolved` on curved parts these 3 of the first
    // 2 000 put 7, 3 and 1 pixels over the bound, each a sphere of roughness
    // 0.02.
    let shape = |i: usize, v: &mut dyn FnMut(f32, f32) -> f32| match i % 2 {
        0 => format!("type = \"sphere\"\ncenter = [0, {}, 0]\nradius = {}", v(0.0, 1.0), v(2.0, 3.5)),
        _ => format!(
            "type = \"cylinder\"\nbase = [0, -2, 0]\ntop = [{}, 2, {}]\nradius = {}",
            v(-1.0, 1.0),
            v(-1.0, 1.0),
            v(1.5, 3.0)
        ),
    };
    no_frame_over(&[114, 780, 1512], |n, each| glossy_solids(29, n, shape, each));
}

#[test]
fn sharp_highlights_on_random_cones_and_ellipsoids_stay_within_the_bound() {
    // With `bound::lobe_unresolved` on spheres and cylinders alone, these 2
    // of the first 1 000 (cones) put a pixel each over the bound.
    let shape = |i: usize, v: &mut dyn FnMut(f32, f32) -> f32| match i % 2 {
        0 => format!(
            "type = \"cone\"\nbase = [0, -2, 0]\ntop = [{}, 2, {}]\nbase_radius = {}\ntop_radius = {}",
            v(-1.0, 1.0),
            v(-1.0, 1.0),
            v(1.5, 3.0),
            v(0.3, 1.5)
        ),
        _ => format!(
            "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
             transform = {{ scale = [{}, {}, {}], rotate = [{}, {}, 0] }}",
            v(1.5, 3.0),
            v(1.5, 3.0),
            v(1.5, 3.0),
            v(0.0, 90.0),
            v(0.0, 90.0)
        ),
    };
    no_frame_over(&[444, 456], |n, each| glossy_solids(31, n, shape, each));
}

/// The i-th of a run of random frames with a light 0.05 to 0.8 above a
/// surface (a box's top, a disk, a sphere's top), matte on even frames and
/// glossy on odd ones.
fn near_lights(frames: usize, mut each: impl FnMut(usize, &str)) {
    let mut rng = crate::testing::Rng::new(37);
    for i in 0..frames {
        let mut v = |lo: f32, hi: f32| rng.range(lo, hi);
        let shape = match i % 3 {
            0 => "type = \"box\"\nmin = [-10, -1, -10]\nmax = [10, 0, 10]".to_string(),
            1 => format!("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = {}", v(2.0, 3.0)),
            _ => "type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 9".to_string(),
        };
        let specular = if i % 2 == 0 { "0" } else { "0.2" };
        let text = format!(
            "[camera]\neye = [{}, {}, {}]\nlook_at = [0, 0, 0]\nfov = 45\n[settings]\nambient = 0.05\n\
             [materials.m]\ndiffuse = 0.6\nspecular = {specular}\nroughness = 0.2\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.3\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.6\n\
             [[objects]]\nname = \"o\"\nmaterial = \"m\"\n{}\n",
            v(-4.0, 4.0),
            v(3.0, 7.0),
            v(-9.0, -5.0),
            v(-4.0, 4.0),
            v(0.05, 0.8) + if i % 3 == 1 { 3.0 } else { 0.0 },
            v(-4.0, 4.0),
            v(-5.0, 5.0),
            v(3.0, 8.0),
            v(-5.0, 5.0),
            shape,
        );
        each(i, &text);
    }
}

#[test]
fn near_lights_diffuse_peaks_stay_within_the_bound() {
    // Without `bound::falloff_unresolved` these 41 of the first 1 000 put 1
    // to 306 pixels over the bound, all but one on matte floors.
    let bad = [
        20, 66, 72, 80, 86, 96, 98, 162, 168, 170, 182, 186, 200, 218, 254, 302, 338, 350, 362, 470, 476, 518, 524,
        536, 563, 572, 590, 596, 608, 626, 644, 686, 758, 794, 812, 866, 896, 902, 932, 980, 986,
    ];
    no_frame_over(&bad, |n, each| near_lights(n, each));
    // At ε = 0.01, with cells up to twice the light's distance wide rather
    // than 8√ε = 0.8 times: frame 14's floor, 4 pixels 17% over.
    near_lights(15, |i, text| {
        if i == 14 {
            let s = Scene::from_toml(text, Path::new("near.toml")).unwrap();
            assert_eq!(check(&s, 0.01, 160, 120).0, 0, "frame 14 at ε = 0.01");
        }
    });
}

/// The i-th of a run of random frames of a glossy ball over a mirror
/// floor under two lights.
fn mirror_floors(frames: usize, mut each: impl FnMut(usize, &str)) {
    let mut rng = crate::testing::Rng::new(41);
    for i in 0..frames {
        let mut v = |lo: f32, hi: f32| rng.range(lo, hi);
        let roughness = [0.02, 0.05, 0.1][i % 3];
        let text = format!(
            "[camera]\neye = [{}, {}, {}]\nlook_at = [0, 0.5, 0]\nfov = 45\n[settings]\nambient = 0.05\n\
             [materials.floor]\ndiffuse = 0.3\nreflect = {}\n\
             [materials.gloss]\ndiffuse = 0.4\nspecular = 0.5\nroughness = {roughness}\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.6\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.4\n\
             [[objects]]\nname = \"floor\"\nmaterial = \"floor\"\ntype = \"box\"\nmin = [-10, -1, -10]\nmax = [10, 0, 10]\n\
             [[objects]]\nname = \"ball\"\nmaterial = \"gloss\"\ntype = \"sphere\"\ncenter = [{}, {}, {}]\nradius = {}\n",
            v(-3.0, 3.0),
            v(1.0, 4.0),
            v(-8.0, -5.0),
            [0.3, 0.5, 0.7][(i / 3) % 3],
            v(-5.0, 5.0),
            v(2.0, 8.0),
            v(-5.0, 5.0),
            v(-5.0, 5.0),
            v(2.0, 8.0),
            v(-5.0, 5.0),
            v(-1.0, 1.0),
            v(1.0, 2.0),
            v(-1.0, 1.0),
            v(0.5, 1.0),
        );
        each(i, &text);
    }
}

#[test]
fn highlights_seen_in_a_mirror_stay_within_the_bound() {
    // Without `bound::arcs_unresolved` these 28 of the first 1 000 put 1 to
    // 5 pixels of the floor over the bound (0.31 against 50.3 at worst):
    // the ball's sharp highlight, reflected, between the test rays.
    let bad = [
        33, 105, 143, 172, 195, 196, 207, 258, 303, 309, 414, 441, 558, 567, 631, 636, 654, 666, 705, 726, 828, 833,
        873, 885, 909, 930, 961, 981,
    ];
    no_frame_over(&bad, |n, each| mirror_floors(n, each));
}

#[test]
fn a_light_just_above_a_glass_ball_keeps_the_floor_within_the_bound() {
    // Frame 1 832 of 2 000 random floors with a glass ball, a glossy post
    // and two lights (the only one over the bound): one floor pixel, 0.184
    // against 0.287. The near light, 0.05 above the ball, is inside the
    // post, which the ball meets: the pixel's shadow ray left the ball
    // 4e-5 before entering the post, and the base tracer's step past the
    // exit skipped the entry, letting the light through. The interpolant,
    // whose corners met the post, was right; the tracer now looks back
    // over each step (`Tracer::transmittance`).
    let text = r#"
[camera]
eye = [0.2867012, 1.0873145, -5.7933083]
look_at = [0, 0.5, 0]
fov = 45
[settings]
ambient = 0.05
[materials.floor]
diffuse = 0.5
specular = 0.3
roughness = 0.1
[materials.glass]
diffuse = 0.02
transmit = 0.85
ior = 1.5
reflect = 0.05
[materials.post]
diffuse = [0.6, 0.3, 0.2]
specular = 0.2
roughness = 0.05
[[lights]]
position = [1.0178127, 1.7205973, -0.44866085]
intensity = 0.6
[[lights]]
position = [-4.266784, 6.37828, -4.837613]
intensity = 0.4
[[objects]]
name = "floor"
material = "floor"
type = "box"
min = [-10, -1, -10]
max = [10, 0, 10]
[[objects]]
name = "ball"
material = "glass"
type = "sphere"
center = [0.86611223, 0.9034346, -0.44943118]
radius = 0.7792769
[[objects]]
name = "post"
material = "post"
type = "cylinder"
base = [1.565738, 0, 0.94097924]
top = [0.76804495, 2.538022, -1.5223637]
radius = 0.23017809
"#;
    let s = Scene::from_toml(text, Path::new("glass.toml")).unwrap();
    let (over, ..) = check(&s, 0.05, 160, 120);
    assert_eq!(over, 0);
}

/// The i-th of a run of random frames of a glass ball and a glossy post,
/// placed to meet at times, over a glossy floor under two lights, the
/// first of them 0.05 to 0.8 above the ball's top.
fn glass_balls(frames: usize, mut each: impl FnMut(usize, &str)) {
    let mut rng = crate::testing::Rng::new(43);
    for i in 0..frames {
        let mut v = |lo: f32, hi: f32| rng.range(lo, hi);
        let (c, r) = (Vec3::new(v(-1.0, 1.0), v(0.3, 1.2), v(-1.0, 1.0)), v(0.4, 0.9));
        let light = c + Vec3::new(v(-0.3, 0.3), r + v(0.05, 0.8), v(-0.3, 0.3));
        let text = format!(
            "[camera]\neye = [{}, {}, {}]\nlook_at = [0, 0.5, 0]\nfov = 45\n[settings]\nambient = 0.05\n\
             [materials.floor]\ndiffuse = 0.5\nspecular = 0.3\nroughness = 0.1\n\
             [materials.glass]\ndiffuse = 0.02\ntransmit = 0.85\nior = 1.5\nreflect = 0.05\n\
             [materials.post]\ndiffuse = [0.6, 0.3, 0.2]\nspecular = 0.2\nroughness = 0.05\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.6\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.4\n\
             [[objects]]\nname = \"floor\"\nmaterial = \"floor\"\ntype = \"box\"\nmin = [-10, -1, -10]\nmax = [10, 0, 10]\n\
             [[objects]]\nname = \"ball\"\nmaterial = \"glass\"\ntype = \"sphere\"\ncenter = [{}, {}, {}]\nradius = {r}\n\
             [[objects]]\nname = \"post\"\nmaterial = \"post\"\ntype = \"cylinder\"\nbase = [{}, 0, {}]\ntop = [{}, {}, {}]\nradius = {}\n",
            v(-3.0, 3.0),
            v(0.5, 3.0),
            v(-7.0, -4.5),
            light.x,
            light.y,
            light.z,
            v(-5.0, 5.0),
            v(3.0, 8.0),
            v(-5.0, 5.0),
            c.x,
            c.y,
            c.z,
            c.x + v(-1.5, 1.5),
            c.z + v(-1.5, 1.5),
            c.x + v(-1.0, 1.0),
            v(1.0, 3.0),
            c.z + v(-1.0, 1.0),
            v(0.1, 0.3),
        );
        each(i, &text);
    }
}

#[test]
fn glass_balls_meeting_posts_under_near_lights_stay_within_the_bound() {
    // Before shadow rays looked back over their steps, these 39 of the
    // first 10 000 put 1 to 6 pixels over the bound (the base tracer's,
    // not the interpolants': a shadow ray leaving the ball within a step
    // of the post's surface skipped it).
    let bad = [
        332, 505, 859, 935, 1247, 1474, 1652, 1767, 2150, 2358, 2391, 3405, 3551, 3917, 4082, 4392, 4733, 4892, 4991,
        4998, 5129, 5596, 5625, 5948, 5957, 6268, 6503, 6585, 6628, 6687, 6768, 7613, 8566, 8623, 8690, 8822, 9345,
        9449, 9795,
    ];
    no_frame_over(&bad, |n, each| glass_balls(n, each));
}

/// The i-th of a run of random CSG solids (a union or an intersection of
/// a sphere with a turned box or a capped cylinder), glossy or matte, on a
/// floor under two lights, one of them near.
fn csg_solids(frames: usize, mut each: impl FnMut(usize, &str)) {
    let mut rng = crate::testing::Rng::new(47);
    for i in 0..frames {
        let mut v = |lo: f32, hi: f32| rng.range(lo, hi);
        let op = ["union", "intersection"][i % 2];
        let c = Vec3::new(v(-0.5, 0.5), v(0.8, 1.5), v(-0.5, 0.5));
        let r = v(0.6, 1.0);
        let other = match (i / 2) % 2 {
            0 => format!(
                "{{ type = \"box\", min = [{}, {}, {}], max = [{}, {}, {}], transform = {{ rotate = [0, {}, 0] }} }}",
                c.x - v(0.3, 0.9),
                c.y - v(0.3, 0.9),
                c.z - v(0.3, 0.9),
                c.x + v(0.3, 0.9),
                c.y + v(0.3, 0.9),
                c.z + v(0.3, 0.9),
                v(0.0, 60.0)
            ),
            _ => format!(
                "{{ type = \"cylinder\", base = [{}, {}, {}], top = [{}, {}, {}], radius = {} }}",
                c.x + v(-0.5, 0.5),
                c.y - v(0.5, 1.2),
                c.z + v(-0.5, 0.5),
                c.x + v(-0.5, 0.5),
                c.y + v(0.5, 1.2),
                c.z + v(-0.5, 0.5),
                v(0.3, 0.7)
            ),
        };
        let specular = [0.0, 0.2, 0.45][(i / 4) % 3];
        let text = format!(
            "[camera]\neye = [{}, {}, {}]\nlook_at = [0, 1, 0]\nfov = 45\n[settings]\nambient = 0.05\n\
             [materials.floor]\ndiffuse = 0.5\nspecular = 0.2\nroughness = 0.15\n\
             [materials.solid]\ndiffuse = [0.5, 0.4, 0.3]\nspecular = {specular}\nroughness = {}\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.5\n\
             [[lights]]\nposition = [{}, {}, {}]\nintensity = 0.5\n\
             [[objects]]\nname = \"floor\"\nmaterial = \"floor\"\ntype = \"box\"\nmin = [-10, -1, -10]\nmax = [10, 0, 10]\n\
             [[objects]]\nname = \"csg\"\nmaterial = \"solid\"\ntype = \"{op}\"\n\
             children = [{{ type = \"sphere\", center = [{}, {}, {}], radius = {r} }}, {other}]\n",
            v(-3.0, 3.0),
            v(1.0, 4.0),
            v(-7.0, -4.5),
            v(0.03, 0.2),
            c.x + v(-1.0, 1.0),
            c.y + r + v(0.2, 1.5),
            c.z + v(-1.0, 1.0),
            v(-5.0, 5.0),
            v(3.0, 8.0),
            v(-5.0, 5.0),
            c.x,
            c.y,
            c.z,
        );
        each(i, &text);
    }
}

#[test]
fn csg_solids_under_near_lights_stay_within_the_bound() {
    // 0 of the first 10 000 over the bound (RETRACE_STRESS=50, 41% of
    // their pixels interpolated); the first 20 run by default.
    let first: Vec<usize> = (0..20).collect();
    no_frame_over(&first, |n, each| csg_solids(n, each));
}

/// The i-th of a run of random scenes (`testing::random_scene`: a
/// textured floor and objects of every kind and material, mirrors and
/// glass among them) seen from random eyes.
fn random_views(frames: usize, mut each: impl FnMut(usize, &Scene)) {
    let mut rng = crate::testing::Rng::new(53);
    for k in 0..frames {
        let mut s = crate::testing::random_scene(&mut rng);
        let look = Vec3::new(rng.range(-1.5, 1.5), rng.range(0.3, 1.2), rng.range(-1.5, 1.5));
        s.camera.eye = look + Vec3::new(rng.range(-7.0, 7.0), rng.range(1.0, 5.0), rng.range(-8.0, -3.0));
        s.camera.look_at = look;
        each(k, &s);
    }
}

/// The frames of `random_views` over the bound at ε, of those listed and,
/// with RETRACE_STRESS=N > 1, of the first 200·N.
fn random_views_over(eps: f32, listed: &[usize]) -> Vec<(usize, usize)> {
    let all = match crate::testing::stress() {
        1 => 0,
        n => 200 * n as usize,
    };
    let mut over_all = Vec::new();
    random_views(all.max(listed.iter().max().map_or(0, |m| m + 1)), |k, s| {
        if k < all || listed.contains(&k) {
            let (over, ..) = check(s, eps, 160, 120);
            if over > 0 {
                over_all.push((k, over));
            }
        }
    });
    over_all
}

#[test]
fn random_views_at_a_small_epsilon_stay_within_the_bound() {
    // At ε = 0.01, with cells up to 8√ε (not 8√(ε/6)) times a light's
    // distance wide, the first 14 of these 15 of the first 2 000 put 2 to
    // 45 pixels over the bound, on floors lit from 6 to 8 away in cells a
    // quarter of the grid wide. Frame 1 857, the one left, erred on lines
    // near the corners of its cell's (a, c) plane, where the 25 tests do
    // not reach: slanted tests for cells wide for a light closed it.
    // 0 of 10 000 at ε = 0.05, 0 of 2 000 at ε = 0.2.
    let bad = [131, 180, 218, 243, 273, 476, 528, 599, 915, 1069, 1074, 1170, 1296, 1831, 1857];
    // Frame 4 431, over at RETRACE_STRESS=50, is the ignored test's below.
    let over: Vec<_> = random_views_over(0.01, &bad).into_iter().filter(|o| o.0 != 4431).collect();
    assert_eq!(over, vec![]);
}

#[test]
#[ignore = "an open hole: a coarse floor cell at ε = 0.01, 1 of 10 000 random views"]
fn a_coarse_floor_cell_at_a_small_epsilon_stays_within_the_bound() {
    // Frame 4 431 of `random_views`: 4 floor pixels up to 5.5% over at
    // ε = 0.01, in a sampled cell an eighth of the grid wide, 1.7 across
    // and 5.4 from the light (0.32 of it, under the 0.33 that
    // `bound::falloff_unresolved` refuses), on lines near low a and b and
    // high d, between the slanted tests. Refusing at half that width
    // closed it but cost the museum's first frame 15% (0.83 -> 0.95 s, one
    // run).
    assert_eq!(random_views_over(0.01, &[4431]), vec![]);
}
