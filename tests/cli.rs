//! The `retrace` command line, end to end.

use std::path::Path;
use std::process::{Command, Output};

fn retrace(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_retrace")).args(args).output().expect("runs")
}

fn scene(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).display().to_string()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[cfg(feature = "embree")]
fn stat(out: &str, key: &str) -> f64 {
    out.lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in {out}"))
}

fn path(dir: &tempfile::TempDir, name: &str) -> String {
    dir.path().join(name).display().to_string()
}

#[test]
fn default_scene_renders_with_stats() {
    let dir = tempfile::tempdir().unwrap();
    let (img, stats) = (path(&dir, "d.png"), path(&dir, "d.json"));
    let o = retrace(&["render", "-o", &img, "--width", "64", "--height", "48", "--stats", &stats]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("wrote"));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(json["width"], 64);
    assert_eq!(json["height"], 48);
    assert_eq!(json["rays"]["primary"], 64 * 48);
    assert!(json["rays"]["shadow"].as_u64().unwrap() > 0);
    assert!(json["rays"]["reflected"].as_u64().unwrap() > 0, "the mirror ball reflects");
    assert_eq!(json["backend"], if cfg!(feature = "embree") { "embree" } else { "bvh" });
    assert!(json["seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(json["primitives"], 4);
}

/// Renders a scene with both backends and compares them.
#[cfg(feature = "embree")]
fn backends_agree(name: &str, w: &str, h: &str) -> (f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (path(&dir, "e.exr"), path(&dir, "b.exr"));
    for (out, backend) in [(&a, "embree"), (&b, "bvh")] {
        let o = retrace(&["render", &scene(name), "-o", out, "--backend", backend, "--width", w, "--height", h]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = retrace(&["compare", &a, &b, "--epsilon", "1e-3"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    (stat(&out, "max"), stat(&out, "over"))
}

#[cfg(feature = "embree")]
#[test]
fn embree_and_bvh_render_three_spheres_alike() {
    let (max, over) = backends_agree("three_spheres.toml", "160", "120");
    assert_eq!(over, 0.0, "pixels over 1e-3 (max {max})");
}

#[cfg(feature = "embree")]
#[test]
fn embree_and_bvh_render_the_museum_alike() {
    let (max, over) = backends_agree("museum.toml", "120", "90");
    // Coincident faces (boxes on plinths) tie: both backends take the
    // earlier object.
    assert_eq!(over, 0.0, "{over} pixels over 1e-3 (max {max})");
}

#[test]
fn compare_fails_over_a_bound() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (path(&dir, "a.exr"), path(&dir, "b.exr"));
    assert!(retrace(&["render", "-o", &a, "--width", "32", "--height", "24"]).status.success());
    assert!(retrace(&["render", &scene("glass.toml"), "-o", &b, "--width", "32", "--height", "24"]).status.success());
    let o = retrace(&["compare", &a, &a, "--max-error", "0"]);
    assert!(o.status.success(), "an image equals itself: {}", text(&o));
    let o = retrace(&["compare", &a, &b, "--max-error", "0.01"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("exceeds"));
    let o = retrace(&["compare", &a, &b, "--max-fraction", "0.0"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn bad_input_gives_a_located_error_and_keeps_old_output() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[camera]\neye = [0, 0, -5]\nlook_at = [0, 0, 0]\n\n[[objects]]\ntype = \"sphere\"\nradius = -2\n",
    )
    .unwrap();
    let out = path(&dir, "keep.png");
    std::fs::write(&out, b"earlier image").unwrap();
    let o = retrace(&["render", &bad.display().to_string(), "-o", &out]);
    assert_eq!(o.status.code(), Some(2));
    let msg = text(&o);
    assert!(msg.contains(&format!("{}:7:", bad.display())), "{msg}");
    assert!(msg.contains("positive"), "{msg}");
    assert!(!msg.contains("panicked"), "{msg}");
    assert_eq!(std::fs::read(&out).unwrap(), b"earlier image");
    // Unknown backend, bad size, unknown format, missing files.
    assert!(!retrace(&["render", "--backend", "optix", "-o", &out]).status.success());
    let o = retrace(&["render", "--width", "0", "-o", &out]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = retrace(&["render", "-o", &path(&dir, "x.gif"), "--width", "8", "--height", "8"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("unknown image format"));
    let o = retrace(&["compare", &path(&dir, "none.exr"), &out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("none.exr"));
}

#[test]
fn nff_scenes_render() {
    // The SPD scenes (examples/spd.rs), each with the primitives its
    // recipe makes (and a ground polygon where it has one).
    let dir = tempfile::tempdir().unwrap();
    let scenes = [
        ("balls.nff", 92),
        ("gears.nff", 4 * (2 + 96) + 1),
        ("tetra.nff", 1024),
        ("rings.nff", 289),
        ("teapot.nff", 2177),
    ];
    for (name, prims) in scenes {
        let stats = path(&dir, "s.json");
        let o = retrace(&[
            "render",
            &scene(name),
            "-o",
            &path(&dir, "b.png"),
            "--width",
            "48",
            "--height",
            "48",
            "--stats",
            &stats,
        ]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(json["primitives"], prims, "{name}");
        assert!(json["rays"]["shadow"].as_u64().unwrap() > 0, "{name}: lit");
    }
}

#[cfg(feature = "embree")]
#[test]
fn embree_and_bvh_render_the_spd_scenes_alike() {
    for name in ["balls.nff", "gears.nff", "tetra.nff", "rings.nff"] {
        // The gears' faces overlap where teeth mesh, coplanar: a tie the
        // backends must break alike.
        let (max, over) = backends_agree(name, "96", "96");
        assert_eq!(over, 0.0, "{name}: {over} pixels over 1e-3 (max {max})");
    }
    // Meshes are Embree's own triangles in one backend and ours in the
    // other: a ray through an edge may fall on either side (1 pixel of
    // 160 000 at 400×400).
    let (max, over) = backends_agree("teapot.nff", "96", "96");
    assert!(over <= 2.0, "teapot: {over} pixels over 1e-3 (max {max})");
}

#[test]
fn the_binary_links_what_its_features_ask() {
    // ldd comes with Debian's libc: its absence is a failure, not a pass.
    let o = Command::new("ldd").arg(env!("CARGO_BIN_EXE_retrace")).output().expect("ldd runs");
    assert!(o.status.success(), "{}", text(&o));
    let libs = String::from_utf8_lossy(&o.stdout);
    assert_eq!(libs.contains("libembree3"), cfg!(feature = "embree"), "{libs}");
    // OpenImageIO is never linked: its plugin is, and is loaded at the
    // first image.
    assert!(!libs.contains("libOpenImageIO"), "{libs}");
    if let Some(plugin) = retrace::io::oiio_plugin() {
        let o = Command::new("ldd").arg(&plugin).output().expect("ldd runs");
        assert!(o.status.success(), "{}: {}", plugin.display(), text(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("libOpenImageIO"), "{}", text(&o));
    }
}

#[test]
fn commands_without_images_do_not_load_openimageio() {
    // The dynamic linker lists every library it loads (LD_DEBUG=libs).
    let o = Command::new(env!("CARGO_BIN_EXE_retrace")).arg("--help").env("LD_DEBUG", "libs").output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let loaded = String::from_utf8_lossy(&o.stderr);
    assert!(loaded.contains("calling init"), "LD_DEBUG says what it loads: {loaded}");
    assert!(!loaded.contains("libOpenImageIO"), "{loaded}");
    // An image does load it (with feature `oiio`), and is written.
    let dir = tempfile::tempdir().unwrap();
    let img = path(&dir, "x.exr");
    let o = Command::new(env!("CARGO_BIN_EXE_retrace"))
        .args(["render", "-o", &img, "--width", "16", "--height", "12"])
        .env("LD_DEBUG", "libs")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(String::from_utf8_lossy(&o.stderr).contains("libOpenImageIO"), cfg!(feature = "oiio"));
    assert!(std::path::Path::new(&img).exists());
}

#[test]
fn a_missing_openimageio_plugin_is_a_clear_error() {
    if !cfg!(feature = "oiio") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let img = path(&dir, "x.exr");
    let o = Command::new(env!("CARGO_BIN_EXE_retrace"))
        .args(["render", "-o", &img, "--width", "16", "--height", "12"])
        .env("RETRACE_OIIO_PLUGIN", "/nonexistent/libretrace_oiio.so")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("cannot load the OpenImageIO plugin /nonexistent/libretrace_oiio.so"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!std::path::Path::new(&img).exists());
}

#[test]
fn interpolated_render_writes_the_error_image_and_stats() {
    let dir = tempfile::tempdir().unwrap();
    let (img, err, stats) = (path(&dir, "i.exr"), path(&dir, "e.png"), path(&dir, "s.json"));
    let o = retrace(&[
        "render",
        "-o",
        &img,
        "--width",
        "96",
        "--height",
        "72",
        "--interpolate",
        "--epsilon",
        "0.05",
        "--error-image",
        &err,
        "--stats",
        &stats,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    for key in ["interpolated_fraction", "interpolants", "memory_bytes", "epsilon", "failed_cells", "pixels_by_class"] {
        assert!(json.get(key).is_some(), "{key} missing from {json}");
    }
    assert!(json["memory_bytes"]["interpolants"].as_u64().is_some());
    assert!(json["interpolated_fraction"].as_f64().unwrap() > 0.0);
    let e = retrace::io::read_image(Path::new(&err)).unwrap();
    assert_eq!((e.width, e.height), (96, 72));
    // Every pixel of the error image has its class's colour as DESIGN.md
    // gives them (dark blue interpolated, green silhouette, yellow ray-tree
    // or shaft discontinuity, magenta out of subdivision, light grey
    // cheaper to trace, grey never): counted by colour, the classes are
    // those the statistics report.
    type Hue = fn(f32, f32, f32) -> bool;
    let legend: [(&[&str], Hue); 6] = [
        (&["interpolated"], |r, g, b| b > 2.0 * r.max(g)),
        (&["failed_silhouette"], |r, g, b| g > 2.0 * r.max(b)),
        (&["failed_raytree", "failed_shaft"], |r, g, b| r.min(g) > 4.0 * b),
        (&["failed_nonlinear"], |r, g, b| r.min(b) > 4.0 * g),
        (&["cheaper"], |r, g, b| (r - g).abs().max((g - b).abs()) < 0.02 && r > 0.5),
        (&["never"], |r, g, b| (r - g).abs().max((g - b).abs()) < 0.02 && r < 0.5),
    ];
    let mut by_colour = vec![0u64; legend.len()];
    for (i, px) in e.linear_rgb().iter().enumerate() {
        let k = legend
            .iter()
            .position(|(_, hue)| hue(px.x, px.y, px.z))
            .unwrap_or_else(|| panic!("pixel {i} is {px}, no class's colour"));
        by_colour[k] += 1;
    }
    let classes = &json["pixels_by_class"];
    for ((names, _), n) in legend.iter().zip(&by_colour) {
        let want: u64 = names.iter().map(|k| classes.get(*k).and_then(|v| v.as_u64()).unwrap_or(0)).sum();
        assert_eq!(*n, want, "{names:?}: {n} pixels of its colour, {want} in the statistics ({classes})");
    }
    assert!(by_colour[0] > 0 && by_colour.iter().filter(|n| **n > 0).count() >= 3, "{by_colour:?}");
    // Interpolation needs a sane ε and is needed by its options.
    assert_eq!(retrace(&["render", "-o", &img, "--interpolate", "--epsilon", "2"]).status.code(), Some(2));
    assert_eq!(retrace(&["render", "-o", &img, "--error-image", &err]).status.code(), Some(2));
    assert_eq!(retrace(&["render", "-o", &img, "--min-pixels", "4"]).status.code(), Some(2));
    for (flag, value) in [("--max-depth", "11"), ("--max-depth", "1"), ("--min-pixels", "0")] {
        let o = retrace(&["render", "-o", &img, "--interpolate", flag, value]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}");
        assert!(text(&o).contains(flag), "the error names {flag}: {}", text(&o));
    }
}

#[test]
fn bench_writes_csv_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    let o = retrace(&[
        "bench",
        &scene("cornell.toml"),
        "--epsilons",
        "0.05,0.1",
        "--width",
        "64",
        "--height",
        "64",
        "--out-dir",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(out.join("bench.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(csv.starts_with("epsilon,"));
    // The bound holds on the first frame and after the camera moves.
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for row in csv.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        for col in ["fraction_over_bound", "step_fraction_over_bound", "pan_fraction_over_bound"] {
            let i = head.iter().position(|h| *h == col).unwrap_or_else(|| panic!("no {col} in {csv}"));
            assert_eq!(cells[i].parse::<f64>().unwrap(), 0.0, "{col} in {row}");
        }
        // The cost by phase counts eye rays of interpolated pixels only.
        let col = |c: &str| cells[head.iter().position(|h| *h == c).unwrap_or_else(|| panic!("no {c}"))];
        let cast: f64 = col("reuse_eye_rays_cast").parse().unwrap();
        let interpolated = col("interpolated_fraction").parse::<f64>().unwrap() * 64.0 * 64.0;
        assert!(cast <= interpolated + 0.5, "{cast} eye rays cast for {interpolated} interpolated pixels");
        assert!(col("interpolated_ns").parse::<f64>().unwrap().is_finite(), "{row}");
        // The frame that traces nothing casts the eye rays of interpolated
        // pixels and of traced ones alike.
        let bare_rays: f64 = col("reuse_bare_eye_rays").parse().unwrap();
        assert!(bare_rays >= cast && bare_rays <= 64.0 * 64.0, "{row}");
        assert!(col("interpolated_ns_bare").parse::<f64>().unwrap().is_finite(), "{row}");
        assert!(col("reuse_bare_s").parse::<f64>().unwrap() > 0.0, "{row}");
        assert!(col("reuse_no_blocks_s").parse::<f64>().unwrap() > 0.0, "{row}");
    }
    let svg = std::fs::read_to_string(out.join("bench.svg")).unwrap();
    assert!(svg.contains("<svg"));
    assert_eq!(retrace(&["bench", "--epsilons", "0,0.1"]).status.code(), Some(2));
}

#[test]
fn a_closed_stdout_is_no_panic() {
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let img = path(&dir, "p.exr");
    assert!(retrace(&["render", "-o", &img, "--width", "16", "--height", "12"]).status.success());
    // The reader is gone before the child starts. A pipe made by `spawn` and
    // closed after it can stay open in a child that another test thread forks
    // meanwhile, and the writes then succeed (seen once in CI).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let child = Command::new(env!("CARGO_BIN_EXE_retrace"))
        .args(["compare", &img, &img])
        .stdout(writer)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{}", String::from_utf8_lossy(&o.stderr));
    // 141, as a shell reports a process ended by SIGPIPE; not a panic's 101.
    assert_eq!(o.status.code(), Some(141), "{}", String::from_utf8_lossy(&o.stderr));
}

const EDITS: &str = "[materials.green]\ndiffuse = [0.1, 0.6, 0.15]\n\
[[steps]]\nname = \"redder\"\nmaterial = { objects = [\"blue_ball\"], diffuse = [0.6, 0.2, 0.2] }\n\
[[steps]]\nname = \"a cube\"\ninsert = [{ name = \"cube\", material = \"green\", type = \"box\", center = [1.8, 0.4, -1.5], size = [0.8, 0.8, 0.8] }]\n\
[[steps]]\nname = \"moved\"\nmove = { objects = [\"cube\"], translate = [-0.5, 0, 0.3], rotate = [0, 30, 0] }\n\
[[steps]]\nname = \"dimmer\"\nlight = { name = \"key\", intensity = 0.6 }\n\
[[steps]]\nname = \"no mirror\"\ndelete = \"mirror_ball\"\n\
[[steps]]\nname = \"pan\"\ncamera = { pan = 2.5 }\n";

#[test]
fn session_runs_an_edit_script_step_by_step() {
    let dir = tempfile::tempdir().unwrap();
    let edits = dir.path().join("edits.toml");
    std::fs::write(&edits, EDITS).unwrap();
    let out = dir.path().join("out");
    let o = retrace(&[
        "session",
        &scene("three_spheres.toml"),
        "--edits",
        &edits.display().to_string(),
        "--out-dir",
        &out.display().to_string(),
        "--save-scenes",
        "--width",
        "96",
        "--height",
        "72",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let steps = report.as_array().unwrap();
    assert_eq!(steps.len(), 7, "step 0 and six edits");
    for (i, s) in steps.iter().enumerate() {
        assert_eq!(s["accuracy"]["over_bound"], 0, "step {i}: {s}");
        for f in [format!("step-{i:02}.exr"), format!("step-{i:02}-errors.png"), format!("step-{i:02}.toml")] {
            assert!(out.join(&f).exists(), "{f}");
        }
    }
    // While the view stood still, only part of the frame was redone.
    assert!(steps[4]["pixels_redone"].as_u64().unwrap() < 96 * 72, "{}", steps[4]);
    assert_eq!(steps[6]["pixels_redone"], 96 * 72, "the pan renders it all");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Table 1") && md.contains("no mirror"), "{md}");
    // A saved step renders afresh to the session's frame, within ε.
    let fresh = dir.path().join("fresh.exr");
    let r = retrace(&[
        "render",
        &out.join("step-05.toml").display().to_string(),
        "-o",
        &fresh.display().to_string(),
        "--width",
        "96",
        "--height",
        "72",
    ]);
    assert!(r.status.success(), "{}", text(&r));
    let c = retrace(&[
        "compare",
        &out.join("step-05.exr").display().to_string(),
        &fresh.display().to_string(),
        "--epsilon",
        "0.05",
        "--max-error",
        "0.06",
    ]);
    assert!(c.status.success(), "{}", text(&c));
}

#[test]
fn a_bad_edit_script_stops_before_any_step() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (body, needle) in [
        (
            "[[steps]]\ndelete = \"red_ball\"\n[[steps]]\nname = \"oops\"\nmove = { objects = [\"ghost\"], translate = [1, 0, 0] }\n",
            ":3:1: step 2 (oops): no object named `ghost`",
        ),
        ("[[steps]]\nmove = { objects = [\"red_ball\"], translate = [1, 0] }\n", ":2:"),
        ("[[steps]]\nlight = { name = \"key\", intensity = nan }\n", ":2:"),
        ("[[steps]]\ninsert = [{ name = \"x\", type = \"torus\" }]\n", "unknown object type"),
    ] {
        let edits = dir.path().join("bad.toml");
        std::fs::write(&edits, body).unwrap();
        let o = retrace(&[
            "session",
            "--edits",
            &edits.display().to_string(),
            "--out-dir",
            &out.display().to_string(),
            "--width",
            "32",
            "--height",
            "24",
        ]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        assert!(text(&o).contains("bad.toml") && text(&o).contains(needle), "{body}: {}", text(&o));
        assert!(!out.join("step-00.exr").exists(), "nothing rendered before the script was checked");
    }
}

/// A camera path renders its frames and report; bad paths and flags are
/// refused before any frame, naming the file and line.
#[test]
fn camera_paths_render_and_bad_ones_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = path(&dir, "walk.toml");
    let keys = "[[keys]]\ntime = 0\neye = [0, 1, 6]\nlook_at = [0, 0.5, 0]\n[[keys]]\ntime = 0.5\neye = [1, 1, 5]\nlook_at = [0, 0.5, 0]\n";
    std::fs::write(&good, format!("fps = 4\n{keys}")).unwrap();
    let out = path(&dir, "frames");
    let o = retrace(&[
        "render",
        "--camera-path",
        &good,
        "--out-dir",
        &out,
        "--width",
        "32",
        "--height",
        "24",
        "--format",
        "png",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for f in 0..3 {
        assert!(dir.path().join(format!("frames/frame-{f:04}.png")).is_file(), "frame {f}");
    }
    assert!(!dir.path().join("frames/frame-0003.png").exists());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("frames/report.json")).unwrap()).unwrap();
    assert_eq!(report["frames"].as_array().unwrap().len(), 3);
    let bad = path(&dir, "bad.toml");
    for (body, want) in [
        (format!("fps = 4\n{keys}[[keys]]\ntime = 0.25\neye = [1, 1, 5]\nlook_at = [0, 0, 0]\n"), format!("{bad}:10:")),
        ("[[keys]]\ntime = 0\neye = [0, 1, 6]\nlook_at = [0, 1, 6]\n[[keys]]\ntime = 1\neye = [1, 1, 1]\nlook_at = [0, 0, 0]\n".into(), format!("{bad}:1:")),
        ("[[frames]]\neye = [0, 1, 6]\nlook_at = [0, 0, 0]\nzoom = 2\n".into(), format!("{bad}:4:")),
        ("fps = 4\n[[frames]]\neye = [0, 1, 6]\nlook_at = [0, 0, 0]\n".into(), "`fps` goes with `keys`".into()),
    ] {
        std::fs::write(&bad, &body).unwrap();
        let o = retrace(&["render", "--camera-path", &bad, "--out-dir", &path(&dir, "none")]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(&want), "{want} not in {}", text(&o));
        assert!(!dir.path().join("none").exists(), "nothing is written for a bad path");
    }
    for args in [
        vec!["render", "--camera-path", &good, "--frames", "2..1"],
        vec!["render", "--camera-path", &good, "--frames", "0..9"],
        vec!["render", "--camera-path", &good, "-o", "x.png"],
        vec!["render", "--frames", "0..1"],
        vec!["render", "--camera-path", &good, "--reuse-span", "2"],
    ] {
        let o = retrace(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
    }
}

#[test]
fn tiles_rendered_with_region_merge_into_the_frame() {
    let dir = tempfile::tempdir().unwrap();
    let museum = scene("museum.toml");
    let size = ["--width", "150", "--height", "100"];
    let full = path(&dir, "full.exr");
    let o = retrace(&[&["render", &museum, "-o", &full][..], &size].concat());
    assert!(o.status.success(), "{}", text(&o));
    // Three tiles, one of them interpolated: the base tracer's tiles are the
    // frame's pixels bit for bit, the interpolated one within the bound.
    let mut tiles = Vec::new();
    for (i, (region, interpolate)) in
        [("0,0,150,37", false), ("0,37,61,100", true), ("61,37,150,100", false)].iter().enumerate()
    {
        let t = path(&dir, &format!("tile-{i}.exr"));
        let mut args = vec!["render", &museum, "-o", &t, "--region", region];
        args.extend(size);
        if *interpolate {
            args.push("--interpolate");
        }
        let o = retrace(&args);
        assert!(o.status.success(), "{}", text(&o));
        tiles.push(t);
    }
    let merged = path(&dir, "merged.exr");
    let o = retrace(&["merge", &tiles[2], &tiles[0], &tiles[1], "-o", &merged]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("150×100, from 3 tiles"), "{}", text(&o));
    let o = retrace(&["compare", &full, &merged, "--epsilon", "0.06", "--max-fraction", "0"]);
    assert!(o.status.success(), "{}", text(&o));
    let exact = |a: &str| retrace(&["compare", &full, a, "--max-error", "0"]).status.success();
    let base_only = path(&dir, "base.exr");
    let t1 = path(&dir, "tile-1b.exr");
    let o = retrace(&[&["render", &museum, "-o", &t1, "--region", "0,37,61,100"][..], &size].concat());
    assert!(o.status.success(), "{}", text(&o));
    let o = retrace(&["merge", &tiles[0], &t1, &tiles[2], "-o", &base_only]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(exact(&base_only), "base tiles put together are the frame, bit for bit");
    // Refused, with the reason: a gap, an overlap, a region off the frame,
    // a tile that cannot keep its place, a region with a camera path.
    let o = retrace(&["merge", &tiles[0], &tiles[2], "-o", &merged]);
    assert!(!o.status.success() && text(&o).contains("uncovered"), "{}", text(&o));
    let o = retrace(&["merge", &tiles[0], &tiles[1], &tiles[2], &t1, "-o", &merged]);
    assert!(!o.status.success() && text(&o).contains("overlaps"), "{}", text(&o));
    let t = path(&dir, "t.exr");
    let o = retrace(&[&["render", &museum, "-o", &t, "--region", "0,0,151,10"][..], &size].concat());
    assert!(!o.status.success() && text(&o).contains("--region must be"), "{}", text(&o));
    let png = path(&dir, "t.png");
    let o = retrace(&[&["render", &museum, "-o", &png, "--region", "0,0,10,10"][..], &size].concat());
    assert!(!o.status.success() && text(&o).contains("EXR"), "{}", text(&o));
    assert!(!Path::new(&png).exists());
    let walk = scene("museum_walk.toml");
    let o = retrace(&["render", &museum, "--camera-path", &walk, "--region", "0,0,10,10"]);
    assert!(!o.status.success() && text(&o).contains("--region"), "{}", text(&o));
    // A dry run of a path prints its frame count and renders nothing.
    let out = path(&dir, "walk");
    let o = retrace(&["render", &museum, "--camera-path", &walk, "--dry-run", "--out-dir", &out]);
    assert!(o.status.success(), "{}", text(&o));
    let n: usize = String::from_utf8_lossy(&o.stdout).trim().parse().expect("a count");
    assert!(n >= 60, "the walk has {n} frames");
    assert!(!Path::new(&out).exists());
}
