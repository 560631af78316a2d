use super::*;
use std::path::Path;

fn toml_err(text: &str) -> SceneError {
    Scene::from_toml(text, Path::new("t.toml")).expect_err("must fail")
}

const CAMERA: &str = "[camera]\neye = [0, 1, -5]\nlook_at = [0, 0, 0]\n";

#[test]
fn default_scene_loads() {
    let s = Scene::default_scene();
    assert_eq!(s.object_count(), 4);
    assert!(s.object_id("mirror_ball").is_some());
    assert_eq!(s.lights.len(), 1);
}

#[test]
fn line_col_counts_from_one() {
    assert_eq!(line_col("ab\ncd\n", 0), (1, 1));
    assert_eq!(line_col("ab\ncd\n", 4), (2, 2));
}

#[test]
fn syntax_errors_name_file_line_and_column() {
    let e = toml_err(&format!("{CAMERA}[[objects]]\ntype = \"sphere\"\nradius = = 2\n"));
    assert_eq!(e.file, Path::new("t.toml"));
    assert_eq!(e.line, 6, "{e}");
    assert!(e.to_string().starts_with("t.toml:6:"), "{e}");
    assert!(e.message.contains("TOML syntax"), "{e}");
}

#[test]
fn invalid_values_are_rejected_with_their_line() {
    let cases = [
        ("[[objects]]\ntype = \"sphere\"\nradius = -1\n", 6, "positive"),
        ("[[objects]]\ntype = \"sphere\"\nradius = nan\n", 6, "finite"),
        ("[[objects]]\ntype = \"sphere\"\nradius = \"big\"\n", 6, "number"),
        ("[[objects]]\ntype = \"disk\"\nradius = 1\nnormal = [0, 0, 0]\n", 7, "zero-length"),
        ("[[objects]]\ntype = \"sphere\"\nradius = 1\nmaterial = \"nope\"\n", 7, "unknown material"),
        ("[[objects]]\ntype = \"sphere\"\nradius = 1\nradios = 2\n", 7, "unknown key `radios`"),
        ("[[objects]]\ntype = \"teapot\"\n", 5, "unknown object type"),
        ("[[objects]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 0, 1]\n", 4, "min"),
        ("[[objects]]\ntype = \"sphere\"\nradius = 1\ntransform = { scale = 0 }\n", 7, "zero"),
        ("[[lights]]\nposition = [0, 1]\n", 5, "3 numbers"),
        ("[materials.m]\ndiffuse = [0.9, 0.9, 0.9]\nreflect = 0.5\n", 4, "exceeds 1"),
        ("[[objects]]\ntype = \"union\"\nchildren = [{ type = \"disk\", radius = 1 }]\n", 6, "closed solids"),
    ];
    for (body, line, needle) in cases {
        let e = toml_err(&format!("{CAMERA}{body}"));
        assert_eq!(e.line, line, "{body}: {e}");
        assert!(e.message.contains(needle), "{body}: expected {needle:?} in {e}");
    }
}

#[test]
fn camera_is_validated() {
    let e = toml_err("[camera]\neye = [0, 0, 0]\nlook_at = [0, 0, 0]\n");
    assert!(e.message.contains("differ"), "{e}");
    let e = toml_err("[camera]\neye = [0, 0, 0]\nlook_at = [0, 1, 0]\n");
    assert!(e.message.contains("parallel"), "{e}");
    let e = toml_err("[camera]\neye = [0, 0, -1]\nlook_at = [0, 0, 0]\nfov = 180\n");
    assert_eq!(e.line, 4);
    let e = toml_err("[[objects]]\ntype = \"sphere\"\nradius = 1\n");
    assert!(e.message.contains("missing `camera`"), "{e}");
}

#[test]
fn duplicate_names_are_rejected() {
    let body = "[[objects]]\nname = \"a\"\ntype = \"sphere\"\nradius = 1\n[[objects]]\nname = \"a\"\ntype = \"sphere\"\nradius = 2\n";
    let e = toml_err(&format!("{CAMERA}{body}"));
    assert!(e.message.contains("already exists"), "{e}");
    assert_eq!(e.line, 8);
}

#[test]
fn all_shapes_and_csg_parse() {
    let body = r#"
[[objects]]
type = "cylinder"
base = [0, 0, 0]
top = [0, 1, 0]
radius = 0.5
capped = false
[[objects]]
type = "cone"
base = [0, 0, 0]
top = [0, 1, 0]
base_radius = 0.5
[[objects]]
type = "polygon"
vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
[[objects]]
name = "lens"
type = "intersection"
transform = { translate = [1, 2, 3], rotate = [0, 90, 0], scale = [1, 2, 1] }
children = [
  { type = "sphere", center = [-0.5, 0, 0], radius = 1 },
  { type = "box", center = [0, 0, 0], size = [1, 1, 1], transform = { rotate = [45, 0, 0] } },
]
"#;
    let s = Scene::from_toml(&format!("{CAMERA}{body}"), Path::new("t.toml")).unwrap();
    assert_eq!(s.object_count(), 4);
    let kinds: Vec<_> = s.objects().map(|(_, o)| o.prim.kind()).collect();
    assert_eq!(kinds, ["cylinder", "cone", "polygon", "intersection"]);
    assert_eq!(s.object(0).name, "cylinder0");
    assert!(!s.object(0).prim.is_convex());
    assert!(s.object(3).prim.is_convex());
}

#[test]
fn nff_is_a_token_stream() {
    // `b` before `v`, exponent numbers, a cone split over lines, a concave
    // polygon, patches with normals, a light with a colour.
    let text = "# comment\nb 0.1 0.2 0.3\nv\nfrom 0 0 -10\nat 0 0 0\nup 0 1 0\nangle 45\nhither 1\nresolution 64 48\n\
                l 1e1 10 -10\nl -10 10 -10 1 0.5 0.5\nf 1 0 0 0.8 0.2 20 0 0\ns 0 0 0 1.5e0\n\
                c 0 0 0 1\n  0 2 0 0.5\n\
                p 6 0 0 0 2 0 0 2 1 0 1 1 0 1 2 0 0 2 0\n\
                f 0 1 0 0.5 0.5 3 0.5 1.5\n\
                pp 3 0 0 0 0 0 1 1 0 0 0 0 1 0 1 0 0 0 1\npp 3 0 0 1 0 0 1 1 0 1 0 0 1 0 1 1 0 0 1\n";
    let s = Scene::from_nff(text, Path::new("t.nff")).unwrap();
    assert_eq!((s.camera.width, s.camera.height, s.camera.fov), (64, 48, 45.0));
    assert_eq!(s.settings.background, glam::Vec3::new(0.1, 0.2, 0.3));
    assert_eq!(s.lights.len(), 2);
    let each = 2f32.sqrt() / 4.0;
    assert!((s.lights[0].emission().x - each).abs() < 1e-6);
    assert!((s.lights[1].emission().y - 0.5 * each).abs() < 1e-6);
    let kinds: Vec<_> = s.objects().map(|(_, o)| o.prim.kind()).collect();
    assert_eq!(kinds, ["sphere", "cone", "polygon", "mesh"], "two pp of one material form one mesh");
    assert!(!s.object(1).prim.is_solid(), "c is open");
    assert!(!s.object(2).prim.is_convex(), "the L polygon is concave");
    let glass = &s.materials[1];
    assert_eq!(glass.ior, 1.5);
    assert_eq!(glass.transmit, glam::Vec3::splat(0.5));
    // Opaque with ior 0: no refraction index from it.
    assert_eq!(s.materials[0].ior, 1.0);
    assert_eq!(s.materials[0].reflect, glam::Vec3::splat(0.2));
}

#[test]
fn nff_errors_have_lines() {
    let head = "v\nfrom 0 0 -10\nat 0 0 0\nup 0 1 0\nangle 45\nhither 1\nresolution 64 48\nf 1 0 0 1 0 0 0 0\n";
    let e = Scene::from_nff(&format!("{head}s 0 0 0 -1\n"), Path::new("x.nff")).unwrap_err();
    assert_eq!(e.line, 9, "{e}");
    assert!(e.message.contains("radius"), "{e}");
    let e = Scene::from_nff(&format!("{head}s 0 0 zero 1\n"), Path::new("x.nff")).unwrap_err();
    assert_eq!((e.line, e.column), (9, 7), "{e}");
    let e = Scene::from_nff(&format!("{head}q 1 2 3\n"), Path::new("x.nff")).unwrap_err();
    assert!(e.message.contains("unknown NFF entity `q`"), "{e}");
    let e = Scene::from_nff(&format!("{head}p 4 0 0 0 1 0 0\n"), Path::new("x.nff")).unwrap_err();
    assert!(e.message.contains("end of file"), "{e}");
    let e = Scene::from_nff("s 0 0 0 1\n", Path::new("x.nff")).unwrap_err();
    assert!(e.message.contains("before any `f`"), "{e}");
}

#[test]
fn shipped_scenes_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if matches!(p.extension().and_then(|e| e.to_str()), Some("toml" | "nff")) {
            let s = Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(s.object_count() != 0, "{}", p.display());
            n += 1;
        }
    }
    assert!(n >= 2);
}

#[test]
fn unreadable_file_is_an_error_not_a_panic() {
    let e = Scene::load(Path::new("/nonexistent/scene.toml")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/scene.toml"), "{e}");
}

#[test]
fn obj_meshes_load_with_their_transform() {
    let dir = tempfile::tempdir().unwrap();
    // A unit square of two triangles in the xy plane, with normals.
    std::fs::write(
        dir.path().join("quad.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n",
    )
    .unwrap();
    let text = format!(
        "{CAMERA}[[objects]]\nname = \"quad\"\ntype = \"mesh\"\nfile = \"quad.obj\"\ntransform = {{ scale = 2, translate = [0, 0, 3] }}\n"
    );
    let s = Scene::from_toml(&text, &dir.path().join("scene.toml")).unwrap();
    let prim = &s.object(0).prim;
    assert_eq!(prim.leaf_count(), 2);
    assert!(!prim.is_convex());
    let b = prim.bounds();
    assert_eq!((b.min, b.max), (glam::Vec3::new(0.0, 0.0, 3.0), glam::Vec3::new(2.0, 2.0, 3.0)));
    let r = crate::math::Ray::new(glam::Vec3::new(1.5, 0.5, 0.0), glam::Vec3::Z);
    let (t, part) = prim.intersect(&r).unwrap();
    assert!((t - 3.0).abs() < 1e-6);
    assert!((prim.surface(&r, t, part).shading_n - glam::Vec3::Z).length() < 1e-6);
    // A missing or broken OBJ is a located error.
    let bad = format!("{CAMERA}[[objects]]\ntype = \"mesh\"\nfile = \"nope.obj\"\n");
    let e = Scene::from_toml(&bad, &dir.path().join("scene.toml")).unwrap_err();
    assert_eq!(e.line, 6, "{e}");
    assert!(e.message.contains("nope.obj"), "{e}");
}
