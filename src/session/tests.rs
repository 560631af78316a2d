use super::*;
use crate::interp::PixelClass;
use crate::scene::{EditScript, LightChange, MaterialChange, Motion, Object, Selector};
use crate::testing::{Rng, material, random_prim, random_scene};

/// A random edit of any kind, of an object or light the scene has.
fn random_edit(r: &mut Rng, s: &Scene, k: usize) -> Edit {
    let names: Vec<String> = s.objects().map(|(_, o)| o.name.clone()).collect();
    let pick = |r: &mut Rng| vec![Selector(names[r.below(names.len())].clone())];
    let light = s.lights[r.below(s.lights.len())].name.clone();
    // A step's edits are drawn against the scene before it: three
    // deletions of a scene of three objects leave none, and then only an
    // insertion names nothing (a stress run drew that).
    match if names.is_empty() { 1 } else { r.below(9) } {
        0 if names.len() > 2 => Edit::Delete(pick(r)),
        0 | 1 => Edit::Insert(vec![Object { name: format!("new{k}"), prim: random_prim(r), material: material(s, r) }]),
        2 | 3 => Edit::Move {
            objects: pick(r),
            motion: Motion {
                translate: Vec3::new(r.range(-0.8, 0.8), r.range(-0.2, 0.4), r.range(-0.8, 0.8)),
                rotate: Vec3::new(0.0, r.range(-30.0, 30.0), 0.0),
                scale: Vec3::splat(r.range(0.85, 1.15)),
                pivot: None,
            },
        },
        4 | 5 => {
            let c = Vec3::new(r.range(0.0, 0.7), r.range(0.0, 0.7), r.range(0.0, 0.7));
            let u = r.f32();
            let change = if u < 0.5 {
                MaterialChange { diffuse: Some(c), ..Default::default() }
            } else if u < 0.7 {
                // Opaque to transparent or back: shadows it cast or let
                // through change (and all of it stays within the energy rule).
                let t = if r.f32() < 0.6 { 0.55 } else { 0.0 };
                MaterialChange {
                    diffuse: Some(c * 0.3),
                    specular: Some(Vec3::splat(0.05)),
                    reflect: Some(Vec3::splat(0.05)),
                    transmit: Some(Vec3::splat(t)),
                    ior: Some(r.range(1.0, 1.5)),
                    ..Default::default()
                }
            } else {
                MaterialChange {
                    diffuse: Some(c * 0.5),
                    specular: Some(Vec3::splat(r.range(0.0, 0.3))),
                    roughness: Some(r.range(0.05, 0.4)),
                    reflect: Some(Vec3::splat(if r.f32() < 0.5 { 0.0 } else { 0.15 })),
                    ..Default::default()
                }
            };
            Edit::Material { objects: pick(r), change }
        }
        6 => Edit::Light {
            name: light,
            change: if r.f32() < 0.7 {
                LightChange { intensity: Some(r.range(0.3, 1.5)), ..Default::default() }
            } else {
                LightChange {
                    position: Some(Vec3::new(r.range(-4.0, 4.0), r.range(4.0, 7.0), r.range(-5.0, 2.0))),
                    ..Default::default()
                }
            },
        },
        _ => Edit::Camera(ViewChange {
            pan: Some(r.range(-3.0, 3.0)),
            tilt: Some(r.range(-2.0, 2.0)),
            step: Some(r.range(-0.3, 0.3)),
            ..Default::default()
        }),
    }
}

/// Holds a session's frame to a fresh base render of its edited scene:
/// interpolated pixels within ε·max(L, τ), pixels updated in place equal
/// up to float rounding, every other pixel equal bit for bit.
fn check(s: &mut Session, r: &Rendered, what: &str) {
    let mut fresh = Session::new(s.scene().clone());
    let (w, h) = s.resolution();
    fresh.set_resolution(w, h).unwrap();
    let base = fresh.render().unwrap().frame;
    let (eps, tau) = (s.params().epsilon, s.params().tau);
    let classes = r.classes.clone();
    for (i, (x, y)) in r.frame.rgb.iter().zip(&base.rgb).enumerate() {
        let interpolated = classes.as_ref().is_some_and(|c| c[i] == PixelClass::Interpolated);
        let patched = s.fixed_view().is_some_and(|v| v.patched(i));
        let ok = if interpolated {
            (*x - *y).abs().cmple(y.max(Vec3::splat(tau)) * eps * 1.001 + Vec3::splat(1e-5)).all()
        } else if patched {
            (*x - *y).abs().cmple(y.abs() * 1e-4 + Vec3::splat(1e-6)).all()
        } else {
            x == y
        };
        assert!(
            ok,
            "{what}: pixel {} {}: {x} against {y} (interpolated {interpolated}, patched {patched})",
            i as u32 % w,
            i as u32 / w
        );
    }
}

/// An editable session of a scene at a size, interpolating or not, its
/// cells built from `min_pixels` eye rays.
/// Deletes an object, renders, checks the frame against a fresh render;
/// returns how many pixels the deletion re-shaded.
fn delete_checked(s: &mut Session, name: &str, what: &str) -> usize {
    let rep = s.apply(&Edit::Delete(vec![Selector(name.into())])).unwrap();
    let out = s.render().unwrap();
    check(s, &out, what);
    rep.marked.reshaded
}

fn editable(scene: Scene, (w, h): (u32, u32), interpolate: bool, min_pixels: usize) -> Session {
    let mut s = Session::new(scene);
    s.set_resolution(w, h).unwrap();
    s.set_interpolate(interpolate);
    s.set_params(Params { min_pixels, ..Params::default() }).unwrap();
    s.set_editable(true).unwrap();
    s
}

/// Interpolants relighting carried over to a light's new emission, over
/// every session `random_session` ran (tests run in parallel: atomic).
static RELIT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Pixels of invalidated interpolants kept, and pixels re-shaded, over
/// every interpolating session `random_session` ran.
static KEPT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
static RESHADED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

fn tally(rep: &EditReport, interpolate: bool) {
    use std::sync::atomic::Ordering::Relaxed;
    RELIT.fetch_add(rep.invalidation.relit, Relaxed);
    if interpolate {
        KEPT.fetch_add(rep.marked.kept, Relaxed);
        RESHADED.fetch_add(rep.marked.reshaded, Relaxed);
    }
}

fn random_session(seed: u64, interpolate: bool, editable: bool, steps: usize) -> (usize, usize, usize) {
    let mut r = Rng::new(seed);
    let scene = random_scene(&mut r);
    let mut s = Session::new(scene);
    s.set_resolution(48, 36).unwrap();
    s.set_interpolate(interpolate);
    s.set_params(Params { min_pixels: 2, ..Params::default() }).unwrap();
    s.set_editable(editable).unwrap();
    let first = s.render().unwrap();
    check(&mut s, &first, &format!("seed {seed}, first frame"));
    let (mut applied, mut still, mut interpolated) = (0, 0, 0);
    for k in 0..steps {
        // Now and then several edits before a frame, and one that is refused.
        let mut edits = vec![random_edit(&mut r, s.scene(), k)];
        while r.f32() < 0.25 {
            edits.push(random_edit(&mut r, s.scene(), 1000 * (k + 1) + edits.len()));
        }
        if r.f32() < 0.1 {
            edits.push(Edit::Delete(vec![Selector("no such object".into())]));
        }
        if edits.len() > 1 && r.f32() < 0.5 {
            // Several edits as one step: one merged change, all or none.
            let script = EditScript {
                file: "random.toml".into(),
                steps: vec![crate::scene::Step { name: "batch".into(), edits: edits.clone(), line: 1 }],
            };
            let before = s.scene().clone();
            match s.apply_script(&script) {
                Ok(rep) => {
                    applied += edits.len();
                    tally(&rep, interpolate);
                }
                Err(_) => assert_eq!(s.scene(), &before, "seed {seed}: a failed step changed the scene"),
            }
        } else {
            for edit in &edits {
                let before = s.scene().clone();
                match s.apply(edit) {
                    Ok(rep) => {
                        applied += 1;
                        tally(&rep, interpolate);
                    }
                    Err(_) => {
                        // A refused edit leaves the session as it was.
                        assert_eq!(s.scene(), &before, "seed {seed}: a failed edit changed the scene");
                    }
                }
            }
        }
        let edit = &edits[0];
        let out = s.render().unwrap();
        still += out.redone.is_some() as usize;
        interpolated +=
            out.classes.as_ref().map_or(0, |c| c.iter().filter(|c| **c == PixelClass::Interpolated).count());
        check(&mut s, &out, &format!("seed {seed}, step {k} ({edit:?})"));
        if let Some(ip) = s.interpolator() {
            ip.validate().unwrap_or_else(|e| panic!("seed {seed}, step {k}: {e}"));
        }
    }
    (applied, still, interpolated)
}

#[test]
fn incremental_frames_equal_fresh_renders_after_random_edits() {
    // Hundreds of random edits of every kind, mixed with camera moves, over
    // random scenes; every frame against a fresh render of the edited scene.
    let (mut applied, mut still, mut interpolated) = (0, 0, 0);
    // RETRACE_STRESS=N runs N times as many sessions.
    let k = crate::testing::stress();
    for seed in 0..16 * k {
        let (a, s, i) = random_session(seed, true, true, 30);
        (applied, still, interpolated) = (applied + a, still + s, interpolated + i);
    }
    assert!(applied >= 450, "{applied} edits applied");
    assert!(still >= 200, "the fixed-view path ran {still} times");
    assert!(interpolated > 10_000, "interpolants served {interpolated} pixels");
    let relit = RELIT.load(std::sync::atomic::Ordering::Relaxed);
    assert!(relit > 0, "no interpolant was carried over to a light's new emission");
    // Both ways a pixel is updated in place instead of redone after an
    // edit of geometry ran, and every frame above held.
    assert!(KEPT.load(std::sync::atomic::Ordering::Relaxed) > 0, "no pixel of an invalidated interpolant kept");
    assert!(RESHADED.load(std::sync::atomic::Ordering::Relaxed) > 0, "no pixel re-shaded");
}

#[test]
fn random_sessions_a_stress_run_found_wrong_hold() {
    // Seeds of `random_session` past the 16 the test above runs, found by
    // RETRACE_STRESS runs (400 seeds). Seven deleted the scene's only
    // transparent object, and the re-shade (its rule: opaque objects gone
    // from an opaque scene) added back whole the light it had dimmed:
    // pixels 30–70% too bright. Two deleted an object and changed a light
    // in one step, and the relight asked the deleted object's material.
    for seed in [45, 55, 163, 169, 246, 252, 333, 356, 369] {
        random_session(seed, true, true, 30);
    }
    // RETRACE_STRESS=300: after a light moved, a tile cut by the image's
    // edge kept its shafts to the light's old place (its pixels redone
    // were added to its summary, which kept the shafts of the same box),
    // and a deletion missed the shadow rays the deleted object blocked
    // there: pixels left dark (a traced session and an interpolated one).
    random_session(401, false, true, 25);
    random_session(606, true, true, 30);
    // RETRACE_STRESS=600: a step that moved an object and then deleted it
    // listed the place it was moved to as left, a place no frame had; an
    // interpolated pixel kept earlier (its record takes every shadow ray
    // that meets a place left to have been blocked there) was re-shaded
    // with a light it already had, 1.47 against 1.00.
    random_session(4809, true, true, 30);
    // And a step that made a glass object opaque and then deleted it: its
    // shadows counted as blocked, and their lights came back whole.
    random_session(7869, true, true, 30);
}

/// A floor under two lights, matte, for boxes to be added to.
const TWO_LIGHTS: &str = "[camera]
eye = [0, 5, -7]
look_at = [0, 0, 0]
fov = 40
[settings]
ambient = 0.05
[[lights]]
name = \"one\"
position = [0, 6, 0]
[[lights]]
name = \"two\"
position = [3, 6, 0]
[materials.matte]
diffuse = 0.7
";

/// A matte box in scene text.
fn matte_box(name: &str, lo: Vec3, hi: Vec3) -> String {
    format!(
        "[[objects]]\nname = \"{name}\"\ntype = \"box\"\nmin = [{}, {}, {}]\nmax = [{}, {}, {}]\nmaterial = \"matte\"\n",
        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
    )
}

/// `TWO_LIGHTS` with a floor and `boxes`.
fn boxes_scene(boxes: &[(String, Vec3, Vec3)]) -> Scene {
    let mut text = TWO_LIGHTS.to_string() + &matte_box("floor", Vec3::new(-5.0, -0.2, -5.0), Vec3::new(5.0, 0.0, 5.0));
    for (name, lo, hi) in boxes {
        text += &matte_box(name, *lo, *hi);
    }
    Scene::from_toml(&text, std::path::Path::new("boxes.toml")).unwrap()
}

#[test]
fn shadow_rays_cast_again_note_what_blocks_them_now() {
    // Deleting `a` frees rays `b` still blocks (their node must name `b`
    // now) and clears others (their node must not call them blocked, or a
    // later recast at that node adds the light twice); deleting `c`, then
    // `b`, relies on both.
    for interpolate in [false, true] {
        // `a` and `b` shadow the same patch from light one (either may be
        // the blocker its shadow rays name), `c` part of it from light two.
        let scene = boxes_scene(&[
            ("a".into(), Vec3::new(-0.6, 1.0, -0.6), Vec3::new(0.6, 1.2, 0.6)),
            ("b".into(), Vec3::new(-0.5, 2.0, -0.5), Vec3::new(0.7, 2.2, 0.5)),
            ("c".into(), Vec3::new(1.2, 2.8, -0.3), Vec3::new(1.8, 3.0, 0.3)),
        ]);
        let mut s = editable(scene, (120, 90), interpolate, 4);
        s.render().unwrap();
        let mut reshaded = 0;
        for name in ["a", "c", "b"] {
            reshaded += delete_checked(&mut s, name, &format!("{name} deleted (interpolating: {interpolate})"));
        }
        assert!(reshaded > 300, "{reshaded} pixels re-shaded");
    }
}

#[test]
fn deleting_boxes_of_overlapping_shadows_one_by_one() {
    // Opaque boxes crowded over a floor under two lights, deleted one by
    // one in a random order: a shadow ray blocked by several is named by
    // one of them, so recasts find the others, and later deletions rely on
    // what they noted.
    let mut r = Rng::new(77);
    let mut reshaded = 0;
    for seed in 0..6 {
        let n = 6 + r.below(5);
        let boxes: Vec<(String, Vec3, Vec3)> = (0..n)
            .map(|i| {
                let c = Vec3::new(r.range(-1.0, 1.5), r.range(0.8, 3.5), r.range(-1.0, 1.0));
                let h = Vec3::new(r.range(0.2, 0.7), 0.1, r.range(0.2, 0.7));
                (format!("box{i}"), c - h, c + h)
            })
            .collect();
        let scene = boxes_scene(&boxes);
        let interpolate = seed % 2 == 1;
        let mut s = editable(scene, (96, 72), interpolate, 2);
        s.render().unwrap();
        let mut order: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            order.swap(i, r.below(i + 1));
        }
        for i in order {
            reshaded += delete_checked(&mut s, &format!("box{i}"), &format!("seed {seed}: box{i} deleted"));
        }
    }
    assert!(reshaded > 1000, "{reshaded} pixels re-shaded");
}

#[test]
fn a_deletion_casts_again_the_shadow_rays_it_frees() {
    // Deleting a ball over the floor: the floor pixels in its shadow gain
    // the light back by their shadow rays cast again, not re-traced, and
    // those of interpolants it invalidated keep their values; then a ball
    // comes back where it was (the kept pixels' nodes must see it), and
    // others go (the blockers the recast rays found must be right). With
    // interpolants and without.
    for interpolate in [true, false] {
        let mut s = editable(Scene::default_scene(), (160, 120), interpolate, 4);
        s.render().unwrap();
        let what = |w: &str| format!("{w} (interpolating: {interpolate})");
        let red = s.scene().objects().find(|(_, o)| o.name == "red_ball").map(|(_, o)| o.clone()).unwrap();
        let rep = s.apply(&Edit::Delete(vec![Selector("red_ball".into())])).unwrap();
        assert!(rep.marked.reshaded > 100, "{}: {:?}", what("re-shaded"), rep.marked);
        assert_eq!(rep.marked.kept > 0, interpolate, "{}: {:?}", what("kept"), rep.marked);
        let out = s.render().unwrap();
        check(&mut s, &out, &what("red ball deleted"));
        let back = Object { name: "red_again".into(), ..red };
        let rep = s.apply(&Edit::Insert(vec![back])).unwrap();
        assert_eq!(rep.marked.reshaded, 0, "an insertion casts nothing again");
        let out = s.render().unwrap();
        check(&mut s, &out, &what("a ball back"));
        for name in ["blue_ball", "red_again"] {
            delete_checked(&mut s, name, &what(&format!("{name} deleted")));
            if let Some(ip) = s.interpolator() {
                ip.validate().unwrap();
            }
        }
    }
}

#[test]
fn a_frame_handed_out_stays_as_it_was_through_later_edits() {
    // A standing view hands out its own buffer (`render::Pixels`): a frame
    // still held when an edit comes keeps its pixels, and the next frame
    // has the edit's. A frame released first lets the view write in place.
    let mut s = editable(Scene::default_scene(), (80, 60), false, 4);
    let first = s.render().unwrap().frame;
    let kept = first.rgb.to_vec();
    s.apply(&Edit::Delete(vec![Selector("red_ball".into())])).unwrap();
    let second = s.render().unwrap();
    assert_eq!(first.rgb.as_slice(), kept.as_slice(), "the held frame changed");
    assert_ne!(second.frame.rgb.as_slice(), kept.as_slice(), "the deletion changed nothing");
    check(&mut s, &second, "red ball deleted");
    let before = second.frame.rgb.to_vec();
    drop(second);
    let light = s.scene().lights[0].name.clone();
    s.apply(&Edit::Light { name: light, change: LightChange { intensity: Some(0.4), ..Default::default() } }).unwrap();
    let third = s.render().unwrap();
    assert_ne!(third.frame.rgb.as_slice(), before.as_slice(), "the light changed nothing");
    check(&mut s, &third, "a light dimmed");
}

#[test]
fn a_brighter_light_keeps_interpolants_and_patches_their_pixels() {
    // The fixed view after a light's intensity (and then colour) changes:
    // interpolants whose check holds at the new emission stay, the pixels
    // they served are patched in place (not redone), and the frame equals
    // a fresh render within ε.
    let mut s = editable(Scene::default_scene(), (160, 120), true, 4);
    let first = s.render().unwrap();
    let served = first.classes.as_ref().unwrap().iter().filter(|c| **c == PixelClass::Interpolated).count();
    assert!(served > 2000, "{served} pixels interpolated");
    let name = s.scene().lights[0].name.clone();
    let old = s.scene().lights[0].intensity;
    for (k, change) in [
        LightChange { intensity: Some(old * 1.08), ..Default::default() },
        LightChange { color: Some(Vec3::new(1.0, 0.93, 0.85)), ..Default::default() },
    ]
    .into_iter()
    .enumerate()
    {
        let rep = s.apply(&Edit::Light { name: name.clone(), change }).unwrap();
        assert!(rep.invalidation.relit > 0, "step {k}: nothing carried over");
        let out = s.render().unwrap();
        let redone = out.redone.as_ref().expect("the view stood still").len();
        let patched = (0..out.frame.rgb.len())
            .filter(|&i| {
                out.classes.as_ref().unwrap()[i] == PixelClass::Interpolated && s.fixed_view().unwrap().patched(i)
            })
            .count();
        assert!(patched > served / 2, "step {k}: {patched} interpolated pixels patched of {served}");
        assert!(redone < served / 2, "step {k}: {redone} pixels redone");
        check(&mut s, &out, &format!("light step {k}"));
        s.interpolator().unwrap().validate().unwrap();
    }
}

#[test]
fn sessions_without_edit_tracking_drop_what_edits_touch() {
    // Not editable: no records, no trees; an edit of geometry, material or
    // light drops every interpolant, and frames still match.
    for seed in 200..200 + 4 * crate::testing::stress() {
        let (applied, still, _) = random_session(seed, true, false, 15);
        assert!(applied >= 10);
        assert_eq!(still, 0, "no fixed view without edit tracking");
    }
}

#[test]
fn traced_sessions_redo_only_what_edits_reach() {
    // The fixed view without interpolants: records of traced pixels alone.
    let mut still = 0;
    let k = crate::testing::stress();
    for seed in 100..100 + 4 * k {
        still += random_session(seed, false, true, 25).1;
    }
    assert!(still >= 40, "{still}");
}

/// Three keyframes on the default scene, sampled at 4 frames a second.
const WALK: &str = "fps = 4
[[keys]]
time = 0
eye = [0, 1, 6]
look_at = [0, 0.5, 0]
[[keys]]
time = 1
eye = [2, 1.5, 5]
look_at = [0, 0.5, 0]
[[keys]]
time = 1.5
eye = [3, 1, 3]
look_at = [0, 0.3, 0]
fov = 50
";

/// Renders frames of the walk with interpolants, against the base tracer.
fn walk(frames: std::ops::Range<usize>, span: usize, dir: &std::path::Path) -> path::PathReport {
    let scene = Scene::default_scene();
    let p = crate::scene::CameraPath::parse(WALK, std::path::Path::new("walk.toml"), &scene).unwrap();
    let mut s = Session::new(scene);
    s.set_resolution(96, 72).unwrap();
    s.set_threads(2).unwrap();
    s.set_interpolate(true);
    let opts = path::PathOptions {
        out_dir: dir.to_path_buf(),
        format: "exr".into(),
        frames,
        span,
        baseline: true,
        progress: false,
    };
    path::run(&mut s, std::path::Path::new("<default>"), &p, &opts).unwrap()
}

#[test]
fn a_camera_path_passes_through_its_keys() {
    let scene = Scene::default_scene();
    let p = crate::scene::CameraPath::parse(WALK, std::path::Path::new("walk.toml"), &scene).unwrap();
    assert_eq!(p.len(), 7, "1.5 s at 4 frames a second, both ends");
    for (f, eye, fov) in [
        (0, Vec3::new(0.0, 1.0, 6.0), scene.camera.fov),
        (4, Vec3::new(2.0, 1.5, 5.0), scene.camera.fov),
        (6, Vec3::new(3.0, 1.0, 3.0), 50.0),
    ] {
        assert!((p.frames[f].eye - eye).length() < 1e-5, "frame {f}: {:?}", p.frames[f].eye);
        assert!((p.frames[f].fov - fov).abs() < 1e-4);
    }
    // Between keys the eye moves on, never back (the spline does not overshoot here).
    let xs: Vec<f32> = p.frames.iter().map(|c| c.eye.x).collect();
    assert!(xs.windows(2).all(|w| w[1] > w[0]), "{xs:?}");
}

/// A range of a path (one render-farm chunk) equals the same frames of the
/// whole path, pixel for pixel: it replays the frames of its reuse span
/// before it. Interpolants carry over along the path, and start afresh at
/// each span; the bound holds on every frame.
#[test]
fn a_range_of_a_camera_path_equals_the_whole_path() {
    let dirs: Vec<tempfile::TempDir> = (0..4).map(|_| tempfile::tempdir().unwrap()).collect();
    let whole = walk(0..7, 0, dirs[0].path());
    let part = walk(4..7, 0, dirs[1].path());
    let spans = walk(0..7, 3, dirs[2].path());
    let chunk = walk(3..7, 3, dirs[3].path());
    assert_eq!((part.replayed, chunk.replayed), (4, 0));
    for r in [&whole, &part, &spans, &chunk] {
        assert_eq!(r.over_bound, Some(0));
    }
    let image = |d: &tempfile::TempDir, f: usize| {
        crate::io::read_image(&d.path().join(format!("frame-{f:04}.exr"))).unwrap().rgb()
    };
    for f in 4..7 {
        assert_eq!(image(&dirs[0], f), image(&dirs[1], f), "frame {f} of a range differs from the whole path's");
    }
    for f in 3..7 {
        assert_eq!(image(&dirs[2], f), image(&dirs[3], f), "frame {f} of a chunk differs from the spans'");
    }
    // Later frames use cells earlier ones built, but not across a span.
    assert!(whole.frames[1..].iter().any(|f| f.reused_fraction > 0.0), "{:?}", whole.frames);
    assert_eq!(spans.frames[3].reused_fraction, 0.0);
    assert!(whole.frames[3].reused_fraction > 0.0);
}

/// The rectangles of a w × h frame cut at the given x and y.
fn grid(xs: &[u32], ys: &[u32]) -> Vec<Region> {
    let cuts = |v: &[u32]| v.windows(2).map(|p| (p[0], p[1])).collect::<Vec<_>>();
    let mut out = Vec::new();
    for (y0, y1) in cuts(ys) {
        for (x0, x1) in cuts(xs) {
            out.push(Region { x0, y0, x1, y1 });
        }
    }
    out
}

#[test]
fn regions_put_together_are_the_whole_frame() {
    // Uneven cuts, off the 16-pixel tiles and blocks, so that no tile
    // boundary of the frame lines up with one of a region.
    let mut r = Rng::new(41);
    for (k, interpolate) in [(0, false), (1, true), (2, true)] {
        let (w, h, xs, ys) = if k < 2 {
            (97, 61, [0, 13, 50, 97], [0, 7, 40, 61])
        } else {
            (241, 181, [0, 13, 130, 241], [0, 7, 100, 181])
        };
        let scene = if k == 2 {
            let museum = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/museum.toml");
            Scene::load(&museum).unwrap()
        } else {
            random_scene(&mut r)
        };
        let mut whole = Session::new(scene.clone());
        whole.set_resolution(w, h).unwrap();
        let base = whole.render().unwrap().frame;
        let mut put = vec![Vec3::splat(-1.0); (w * h) as usize];
        let mut interpolated = 0;
        for region in grid(&xs, &ys) {
            let mut s = Session::new(scene.clone());
            s.set_resolution(w, h).unwrap();
            s.set_interpolate(interpolate);
            s.set_region(Some(region)).unwrap();
            let out = s.render().unwrap();
            assert_eq!((out.frame.width, out.frame.height), (region.width(), region.height()));
            let (eps, tau) = (s.params().epsilon, s.params().tau);
            for (i, v) in out.frame.rgb.iter().enumerate() {
                let (x, y) = (region.x0 + i as u32 % region.width(), region.y0 + i as u32 / region.width());
                let px = (y * w + x) as usize;
                let b = base.rgb[px];
                let class = out.classes.as_ref().map_or(PixelClass::Never, |c| c[i]);
                if class == PixelClass::Interpolated {
                    interpolated += 1;
                    let bound = b.max(Vec3::splat(tau)) * eps * 1.001 + Vec3::splat(1e-5);
                    assert!((*v - b).abs().cmple(bound).all(), "pixel ({x}, {y}) of {region:?}: {v} against {b}");
                } else {
                    assert_eq!(*v, b, "traced pixel ({x}, {y}) of {region:?} is the whole frame's");
                }
                put[px] = *v;
            }
        }
        assert!(put.iter().all(|v| v.x >= 0.0), "the regions cover the frame");
        if k == 2 {
            assert!(interpolated > 500, "the museum's regions interpolate ({interpolated} pixels)");
        }
    }
}

#[test]
fn a_region_must_lie_in_the_frame_and_stays_out_of_edit_sessions() {
    let mut s = Session::new(Scene::default_scene());
    s.set_resolution(40, 30).unwrap();
    for bad in [Region { x0: 0, y0: 0, x1: 41, y1: 30 }, Region { x0: 5, y0: 0, x1: 5, y1: 30 }] {
        assert!(s.set_region(Some(bad)).is_err(), "{bad:?}");
    }
    s.set_region(Some(Region { x0: 0, y0: 0, x1: 40, y1: 10 })).unwrap();
    assert!(s.set_editable(true).is_err());
    // A smaller frame after the region was set: the render says so.
    s.set_resolution(20, 20).unwrap();
    assert!(s.render().is_err());
    s.set_region(None).unwrap();
    s.set_editable(true).unwrap();
    assert!(s.set_region(Some(Region { x0: 0, y0: 0, x1: 10, y1: 10 })).is_err());
}
