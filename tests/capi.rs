//! The C API from C: the checked-in header is current, and a C program built
//! with the system compiler against libretrace.a and the documented link
//! line renders, checks pixels against the CLI, and walks every error path.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn header_is_current() {
    let config = cbindgen::Config::from_file(root().join("cbindgen.toml")).expect("cbindgen.toml");
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(root().join("src/capi.rs"))
        .generate()
        .expect("cbindgen generates")
        .write(&mut out);
    let fresh = String::from_utf8(out).unwrap();
    let path = root().join("ffi/retrace.h");
    if std::env::var_os("RETRACE_BLESS").is_some() {
        std::fs::write(&path, &fresh).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(checked_in == fresh, "ffi/retrace.h is out of date: run RETRACE_BLESS=1 cargo test --test capi header");
}

/// `cargo test` builds the library as an rlib only: build the static
/// library the C programs link (once per test binary).
fn ensure_staticlib() {
    static BUILT: std::sync::OnceLock<()> = std::sync::OnceLock::new();
    BUILT.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        // With the features of this test build, so that the link line the
        // binary prints matches the archive.
        let features: Vec<&str> = [("embree", cfg!(feature = "embree")), ("oiio", cfg!(feature = "oiio"))]
            .iter()
            .filter(|f| f.1)
            .map(|f| f.0)
            .collect();
        let o = Command::new(cargo)
            .args(["build", "--lib", "--quiet", "--no-default-features", "--features", &features.join(",")])
            .current_dir(root())
            .output()
            .expect("cargo runs");
        assert!(o.status.success(), "cargo build --lib failed:\n{}", String::from_utf8_lossy(&o.stderr));
    });
}

fn link_flags() -> Vec<String> {
    ensure_staticlib();
    let o = Command::new(env!("CARGO_BIN_EXE_retrace")).arg("link-flags").output().unwrap();
    assert!(o.status.success());
    String::from_utf8(o.stdout).unwrap().split_whitespace().map(String::from).collect()
}

#[test]
fn link_line_names_the_library_and_its_dependencies() {
    let flags = link_flags();
    assert!(flags.iter().any(|f| f.ends_with("libretrace.a")), "{flags:?}");
    let lib = flags.iter().position(|f| f.ends_with("libretrace.a")).unwrap();
    let first = flags.iter().position(|f| f.starts_with("-l")).expect("-l flags");
    assert!(lib < first, "-l flags come after the archive");
    // Each library this build links, and no other: OpenImageIO is a plugin
    // the library loads (with dlopen) at the first image.
    for (l, built) in [
        ("-lembree3", cfg!(feature = "embree")),
        ("-lOpenImageIO", false),
        ("-lstdc++", cfg!(any(feature = "embree", feature = "oiio"))),
    ] {
        assert_eq!(flags.iter().any(|f| f == l), built, "{l} in {flags:?}");
    }
    assert!(Path::new(&flags[lib]).exists(), "{} exists", flags[lib]);
}

#[test]
fn c_program_renders_and_checks_every_error_path() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("smoke");
    let mut cc = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()));
    cc.args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-g", "-o"])
        .arg(&exe)
        .arg(root().join("tests/c/smoke.c"));
    if !cfg!(feature = "embree") {
        cc.arg("-DRETRACE_NO_EMBREE");
    }
    cc.args(link_flags());
    let o = cc.output().expect("a C compiler (cc)");
    assert!(o.status.success(), "compiling tests/c/smoke.c failed:\n{}", String::from_utf8_lossy(&o.stderr));

    // The reference image, rendered by the CLI.
    let reference = dir.path().join("ref.exr");
    let r = Command::new(env!("CARGO_BIN_EXE_retrace"))
        .args(["render", "--width", "40", "--height", "30", "-o"])
        .arg(&reference)
        .output()
        .unwrap();
    assert!(r.status.success());
    // Raw floats for the C side, which has no EXR reader.
    let img = retrace::io::read_image(&reference).unwrap();
    let raw: Vec<u8> = img.rgb().iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes).collect();
    let reference = dir.path().join("ref.raw");
    std::fs::write(&reference, raw).unwrap();

    let scene = root().join("scenes/three_spheres.toml");
    let out = dir.path().join("c.png");
    let valgrind = Command::new("valgrind").arg("--version").output().is_ok_and(|o| o.status.success());
    let mut run = if valgrind {
        let mut c = Command::new("valgrind");
        // Memory errors fail the run; leaks are Embree's and TBB's thread pools.
        c.args(["--quiet", "--error-exitcode=99", "--leak-check=no"]).arg(&exe);
        c
    } else {
        Command::new(&exe)
    };
    let o = run.arg(&scene).arg(&reference).arg(&out).output().unwrap();
    let log = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "C test failed (status {:?}):\n{log}", o.status.code());
    assert!(log.contains("all C API checks passed"), "{log}");
    assert!(out.exists(), "render_to_file wrote the image");
}

#[test]
fn readme_c_example_builds_and_runs() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme.find("```c\n").expect("a C example in README") + 5;
    let end = start + readme[start..].find("```").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("app.c");
    std::fs::write(&src, &readme[start..end]).unwrap();
    let exe = dir.path().join("app");
    let o = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-o"])
        .arg(&exe)
        .arg(&src)
        .args(link_flags())
        .output()
        .unwrap();
    assert!(o.status.success(), "README example does not compile:\n{}", String::from_utf8_lossy(&o.stderr));
    std::os::unix::fs::symlink(root().join("scenes"), dir.path().join("scenes")).unwrap();
    let o = Command::new(&exe).current_dir(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = retrace::io::read_image(&dir.path().join("out.png")).unwrap();
    assert_eq!((img.width, img.height), (320, 240));
}

#[test]
fn the_pkg_config_file_gives_the_link_line() {
    ensure_staticlib();
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_retrace")).args(["link-flags", "--pc"]).output().unwrap();
    assert!(o.status.success());
    std::fs::write(dir.path().join("retrace.pc"), &o.stdout).unwrap();
    let o = Command::new("pkg-config")
        .args(["--cflags", "--libs", "retrace"])
        .env("PKG_CONFIG_PATH", dir.path())
        .output()
        .expect("pkg-config runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let flags: Vec<String> = String::from_utf8(o.stdout).unwrap().split_whitespace().map(String::from).collect();
    assert_eq!(flags, link_flags());
}
