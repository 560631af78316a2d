use super::*;
use crate::scene::{Edit, EditScript, Motion, Object, Selector};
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
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        if let Some(scene) = name.strip_suffix("_edits.toml") {
            // An edit script: every step applies to its scene.
            let mut s = Scene::load(&dir.join(format!("{scene}.toml"))).unwrap();
            let script = EditScript::load(&p, &mut s).unwrap_or_else(|e| panic!("{e}"));
            for i in 0..script.steps.len() {
                script.apply(i, &mut s).unwrap_or_else(|e| panic!("{e}"));
            }
        } else if let Some(scene) = name.strip_suffix("_walk.toml") {
            // A camera path: every camera of it is one of its scene's.
            let s = Scene::load(&dir.join(format!("{scene}.toml"))).unwrap();
            let path = super::CameraPath::load(&p, &s).unwrap_or_else(|e| panic!("{e}"));
            assert!(path.len() >= 60, "{}", p.display());
        } else if matches!(p.extension().and_then(|e| e.to_str()), Some("toml" | "nff")) {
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

fn museum() -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/museum.toml")).unwrap()
}

/// Equal up to where the scene came from and how texture paths are spelt.
fn same_scene(a: &Scene, b: &Scene) {
    assert_eq!(a.camera, b.camera);
    assert_eq!(a.settings, b.settings);
    assert_eq!(a.lights, b.lights);
    // Materials and textures by name (a written scene lists them sorted).
    let named = |s: &Scene| {
        let mut v: Vec<(String, Material, Option<String>)> = s
            .materials
            .iter()
            .filter(|m| m.name != "<default>")
            .map(|m| {
                (m.name.clone(), Material { texture: None, ..m.clone() }, m.texture.map(|t| s.texture_names[t].clone()))
            })
            .collect();
        v.sort_by(|x, y| x.0.cmp(&y.0));
        v
    };
    assert_eq!(named(a), named(b));
    for (i, n) in a.texture_names.iter().enumerate() {
        let j = b.texture_names.iter().position(|m| m == n).expect("every texture written");
        match (&a.textures[i], &b.textures[j]) {
            (Texture::Image { texels: p, .. }, Texture::Image { texels: q, .. }) => assert_eq!(p, q),
            (x, y) => assert_eq!(x, y),
        }
    }
    let objs = |s: &Scene| {
        s.objects()
            .map(|(_, o)| (o.name.clone(), o.prim.clone(), s.materials[o.material].name.clone()))
            .collect::<Vec<_>>()
    };
    assert_eq!(objs(a), objs(b));
}

#[test]
fn scenes_written_back_read_back_equal() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = museum();
    let script = EditScript::parse(
        "[materials.green]\ndiffuse = [0.1, 0.5, 0.1]\n\
         [[steps]]\ndelete = [\"sculpt1?\"]\n\
         [[steps]]\ninsert = [{ name = \"cube\", material = \"green\", type = \"box\", size = [1, 2, 1], transform = { rotate = [10, 20, 30], translate = [30, 1, 9], scale = [1, 2, 0.5] } }]\n\
         [[steps]]\nmove = { objects = [\"cube\", \"bench0_seat\"], translate = [0.5, 0, 1], rotate = [0, 33, 0], scale = 1.1 }\n\
         [[steps]]\nmaterial = { objects = [\"col0_shaft\"], diffuse = [0.2, 0.3, 0.4], specular = 0.1 }\n\
         [[steps]]\nlight = { name = \"north\", intensity = 0.3, color = [1, 0.9, 0.8], position = [10, 12, 9] }\n\
         [[steps]]\ncamera = { pan = 2.5, step = 0.2 }\n",
        &dir.path().join("e.toml"),
        &mut s,
    )
    .unwrap();
    for i in 0..script.steps.len() {
        script.apply(i, &mut s).unwrap();
        let text = s.to_toml(dir.path());
        let path = dir.path().join(format!("step{i}.toml"));
        std::fs::write(&path, &text).unwrap();
        same_scene(&s, &Scene::load(&path).unwrap());
    }
    // The material edit copied the shared marble for the one column.
    let col = s.object_id("col0_shaft").unwrap().slot;
    assert_ne!(s.materials[s.object(col).material].name, "marble");
    assert_eq!(s.materials[s.object(s.object_id("col1_shaft").unwrap().slot).material].name, "marble");
}

#[test]
fn edit_script_errors_name_the_file_line_and_step() {
    let parse = |body: &str| {
        let mut s = Scene::default_scene();
        EditScript::parse(body, Path::new("e.toml"), &mut s).map(|x| (x, s))
    };
    // Errors of form and value, located as scene files are.
    for (body, line, needle) in [
        ("[[steps]]\nmove = { objects = [\"red_ball\"], translate = [1, 2] }\n", 2, "3 numbers"),
        ("[[steps]]\nlight = { name = \"key\", intensity = nan }\n", 2, "finite"),
        ("[[steps]]\ninsert = [{ type = \"teapot\" }]\n", 2, "unknown object type"),
        ("[[steps]]\ndelte = \"red_ball\"\n", 2, "unknown key `delte`"),
        ("[[steps]]\nname = \"nothing\"\n", 1, "needs one of"),
        ("[[steps]]\ndelete = []\n", 2, "is empty"),
        ("[[steps]]\ninsert = [{ type = \"sphere\", radius = 1, material = \"nope\" }]\n", 2, "unknown material"),
        ("[[steps]]\nmove = { translate = [1, 0, 0] }\n", 2, "missing `objects`"),
    ] {
        let e = parse(body).unwrap_err();
        assert_eq!(e.line, line, "{body}: {e}");
        assert!(e.to_string().starts_with("e.toml:"), "{e}");
        assert!(e.message.contains(needle), "{body}: expected {needle:?} in {e}");
    }
    // Errors found when a step is applied: file, the step's line, the step;
    // the scene is as before the step, every edit of it undone.
    let (script, mut s) = parse(
        "[[steps]]\nname = \"fine\"\ndelete = \"red_ball\"\n\
         [[steps]]\nname = \"half\"\nmaterial = { objects = [\"blue_ball\"], diffuse = 0.2 }\nmove = { objects = [\"ghost\"], translate = [1, 0, 0] }\n\
         [[steps]]\nname = \"bad light\"\nlight = { name = \"sun\", intensity = 2 }\n\
         [[steps]]\nname = \"too bright\"\nmaterial = { objects = [\"blue_ball\"], diffuse = 0.9, reflect = 0.5 }\n\
         [[steps]]\nname = \"far\"\nmove = { objects = [\"blue_ball\"], translate = [1e13, 0, 0] }\n\
         [[steps]]\nname = \"flat\"\nmove = { objects = [\"blue_ball\"], scale = 0 }\n\
         [[steps]]\nname = \"camera\"\ncamera = { look_at = [0, 2.2, -7.5] }\n",
    )
    .unwrap();
    script.apply(0, &mut s).unwrap();
    for (i, line, needle) in [
        (1, 4, "no object named `ghost`"),
        (2, 8, "no light named `sun`"),
        (3, 11, "exceeds 1"),
        (4, 14, "out of range"),
        (5, 17, "scale"),
        (6, 20, "differ"),
    ] {
        let before = s.clone();
        let e = script.apply(i, &mut s).unwrap_err();
        assert_eq!(e.line, line, "step {i}: {e}");
        assert!(e.message.contains(&format!("step {}", i + 1)), "{e}");
        assert!(e.message.contains(needle), "step {i}: expected {needle:?} in {e}");
        assert_eq!(s, before, "a failed step leaves the scene as it was");
    }
    // Patterns: `?` one character, `*` any run; one that matches nothing
    // is an error.
    let mut m = museum();
    let n = m.object_count();
    m.apply(&Edit::Delete(vec![Selector("sculpt?".into()), Selector("sculpt4*".into())])).unwrap();
    assert_eq!(m.object_count(), n - 18);
    assert!(m.apply(&Edit::Delete(vec![Selector("statue*".into())])).unwrap_err().0.contains("statue*"));
}

#[test]
fn ids_of_deleted_objects_are_never_reused() {
    let mut s = Scene::default_scene();
    let old = s.object_id("red_ball").unwrap();
    s.apply(&Edit::Delete(vec![Selector("red_ball".into())])).unwrap();
    assert!(s.get(old).is_none());
    let prim = crate::geometry::Primitive::new(
        crate::geometry::Shape::Sphere(crate::geometry::Sphere { center: glam::Vec3::Y, radius: 0.5 }),
        None,
    );
    let new = s.add_object(Object { name: "green_ball".into(), prim, material: 0 }).unwrap();
    assert_eq!(new.slot, old.slot, "the free slot is reused");
    assert_ne!(new, old, "with the next generation");
    assert!(s.get(old).is_none());
    assert_eq!(s.get(new).unwrap().name, "green_ball");
}

/// Hostile input found by mutating scenes (issue 12's list): each a located
/// error, not a panic, an abort inside a backend or a frame of NaN.
#[test]
fn hostile_magnitudes_and_partial_meshes_are_located_errors() {
    let light = "[[lights]]\nposition = [3, 5, -4]\n";
    let sphere = "[[objects]]\ntype = \"sphere\"\nradius = 1\n";
    let cases: &[(String, &str)] = &[
        (
            format!("{CAMERA}{light}[[objects]]\ntype = \"sphere\"\ncenter = [3.4e38, 0, 0]\nradius = 1\n"),
            "beyond 1e12",
        ),
        ("[camera]\neye = [0, 0, -3.4e38]\nlook_at = [0, 0, 0]\n".to_string(), "within 1e12"),
        ("[camera]\neye = [0, 2, 1e30]\nlook_at = [0, 0, 0]\n".to_string(), "within 1e12"),
        (format!("{CAMERA}[[lights]]\nposition = [3, 5, -4]\nintensity = 3e38\n{sphere}"), "`intensity`"),
        (format!("{CAMERA}[[lights]]\nposition = [3, 5, -4]\ncolor = [1e30, 1, 1]\n{sphere}"), "`color`"),
        (format!("{CAMERA}[[lights]]\nposition = [3e38, 5, -4]\n{sphere}"), "`position`"),
        (
            format!(
                "{CAMERA}{light}[materials.m]\ndiffuse = 0.4\nspecular = 0.5\nroughness = 1e-25\n{sphere}material = \"m\"\n"
            ),
            "roughness",
        ),
        (format!("{CAMERA}{light}{sphere}transform = {{ scale = 1e13 }}\n"), "determinant overflows"),
        (
            format!(
                "{CAMERA}{light}[[objects]]\ntype = \"polygon\"\nvertices = [[0, 0, 0], [3e38, 0, 0], [0, 3e38, 0]]\n"
            ),
            "polygon vertices must lie within",
        ),
    ];
    for (text, want) in cases {
        let e = toml_err(text);
        assert!(e.message.contains(want), "{text}: {e}");
        assert!(e.line > 0, "{e}");
    }
    let dir = tempfile::tempdir().unwrap();
    // Normals, or texture coordinates, on some faces only.
    for (obj, want) in [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n", "normals on some faces"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 2 4 3\n", "texture coordinates on some faces"),
    ] {
        std::fs::write(dir.path().join("m.obj"), obj).unwrap();
        let text = format!("{CAMERA}[[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n");
        let e = Scene::from_toml(&text, &dir.path().join("scene.toml")).unwrap_err();
        assert!(e.message.contains(want), "{e}");
        assert_eq!(e.line, 6, "{e}");
    }
    // NFF: the same limits, its ranges, and counts that would reserve
    // gigabytes.
    let head = "v\nfrom 0 0 -5\nat 0 0 0\nup 0 1 0\nangle 40\nhither 1\nresolution 40 30\n";
    let f = "f 0.5 0.5 0.5 0.5 0 0 0 1\n";
    for (body, want, line) in [
        (format!("l 3 5 -4\n{f}s 3.4e38 0 0 1\n"), "beyond 1e12", 10),
        (format!("l 3 5 -4\n{f}pp 4294967297\n"), "end of file", 10),
        ("l 3 5 -4\nf 0.5 0.5 0.5 0.5 0 0 0.9 1e10\ns 0 0 0 1\n".to_string(), "ior", 9),
        ("l 3 5 -4\nf 0.5 0.5 0.5 1e30 0 0 0 1\ns 0 0 0 1\n".to_string(), "Kd must be in [0, 1]", 9),
        ("l 3 5 -4\nf 0.5 0.5 0.5 0.5 0 0 1e30 1\ns 0 0 0 1\n".to_string(), "T must be in [0, 1]", 9),
        (format!("l 3 5 -4 1e30 1 1\n{f}s 0 0 0 1\n"), "`color`", 8),
        (format!("l 3 5 -4\n{f}p 2\n0 0 0\n1 0 0\n"), "at least 3 vertices", 10),
    ] {
        let e = Scene::from_nff(&format!("{head}{body}"), Path::new("x.nff")).unwrap_err();
        assert!(e.message.contains(want), "{body}: {e}");
        assert_eq!(e.line, line, "{body}: {e}");
    }
}

#[test]
fn texture_ranges_hold_every_value_in_their_rectangle() {
    use crate::testing::Rng;
    use glam::Vec2;
    let mut r = Rng::new(7);
    let texels: Vec<Vec3> = (0..35).map(|_| Vec3::new(r.f32(), r.f32(), r.f32())).collect();
    let textures = [
        Texture::Checker { a: Vec3::new(0.9, 0.2, 0.1), b: Vec3::new(0.1, 0.5, 0.7), scale: Vec2::new(7.0, 3.0) },
        Texture::Stripes { a: Vec3::splat(0.8), b: Vec3::splat(0.3), scale: 11.0 },
        Texture::image("t.png".into(), 7, 5, texels.into(), Vec2::new(2.0, 3.0)),
    ];
    for t in &textures {
        let mut single = 0;
        for _ in 0..2000 {
            // Rectangles from a texel's width to several periods wide.
            let lo = Vec2::new(r.range(-2.0, 2.0), r.range(-2.0, 2.0));
            let size = 10f32.powf(r.range(-3.0, 0.3));
            let hi = lo + Vec2::new(size * r.f32(), size * r.f32());
            let (a, b) = t.range_over(lo, hi);
            assert!(a.cmple(b).all());
            assert!(a.cmpge(t.min()).all() && b.cmple(t.max()).all(), "within the texture's own range");
            for _ in 0..50 {
                let uv = lo + (hi - lo) * Vec2::new(r.f32(), r.f32());
                let v = t.eval(uv);
                assert!(v.cmpge(a).all() && v.cmple(b).all(), "{v} at {uv} outside {a}..{b} over {lo}..{hi}");
            }
            single += (a == b) as usize;
        }
        // Small rectangles inside one square or stripe see one value.
        if !matches!(t, Texture::Image { .. }) {
            assert!(single > 100, "{single} single-valued ranges");
        }
    }
}

#[test]
fn a_step_lists_as_left_only_the_places_a_frame_had() {
    // Moved and then deleted: left only from where it stood before the
    // step; added, moved and deleted: nothing left, nothing added.
    let mut scene = Scene::default_scene();
    let (name, slot) = scene.objects().map(|(s, o)| (o.name.clone(), s)).next().expect("an object");
    let before = scene.object(slot).prim.clone();
    let mut change = crate::scene::Change::default();
    let away = Motion::translation(glam::Vec3::new(0.5, 0.0, 0.0));
    for e in
        [Edit::Move { objects: vec![Selector(name.clone())], motion: away.clone() }, Edit::Delete(vec![Selector(name)])]
    {
        change.merge(scene.apply(&e).unwrap());
    }
    let copy = Object { name: "copy".into(), ..scene.objects().next().expect("another").1.clone() };
    change.merge(scene.apply(&Edit::Insert(vec![copy])).unwrap());
    let added = change.added[0];
    for e in [
        Edit::Move { objects: vec![Selector("copy".into())], motion: away },
        Edit::Delete(vec![Selector("copy".into())]),
    ] {
        change.merge(scene.apply(&e).unwrap());
    }
    change.settle(&scene);
    assert_eq!(change.removed.len(), 1, "{:?}", change.removed);
    assert_eq!(change.removed[0], (slot, before));
    assert!(change.moved.is_empty() && change.added.is_empty(), "{added}: {change:?}");
}
