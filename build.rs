//! Builds, with feature `embree`, the Embree shim (cc + bindgen) and, with
//! feature `oiio`, the OpenImageIO bridge (cxx) and plugin. Every probe fails with one line naming the
//! Debian package to install, never a bare link error later.

use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    println!("cargo:warning={msg}");
    std::process::exit(1);
}

/// Embree 3 has no pkg-config file on Debian: environment overrides first,
/// then the standard paths.
fn find_embree() -> (PathBuf, Option<PathBuf>) {
    println!("cargo:rerun-if-env-changed=EMBREE_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=EMBREE_LIB_DIR");
    let include = env::var_os("EMBREE_INCLUDE_DIR")
        .map(PathBuf::from)
        .or_else(|| {
            ["/usr/include", "/usr/local/include"]
                .iter()
                .map(PathBuf::from)
                .find(|p| p.join("embree3/rtcore.h").exists())
        })
        .unwrap_or_else(|| {
            fail("Embree 3 headers not found (embree3/rtcore.h): apt-get install libembree-dev, or set EMBREE_INCLUDE_DIR")
        });
    if !include.join("embree3/rtcore.h").exists() {
        fail(&format!(
            "EMBREE_INCLUDE_DIR={} has no embree3/rtcore.h: apt-get install libembree-dev",
            include.display()
        ));
    }
    let lib = env::var_os("EMBREE_LIB_DIR").map(PathBuf::from);
    let found = match &lib {
        Some(dir) => dir.join("libembree3.so").exists(),
        None => ["/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib", "/usr/local/lib"]
            .iter()
            .any(|d| Path::new(d).join("libembree3.so").exists()),
    };
    if !found {
        fail("libembree3.so not found: apt-get install libembree-dev, or set EMBREE_LIB_DIR");
    }
    (include, lib)
}

/// bindgen needs libclang; without it it panics deep inside clang-sys.
fn check_libclang() {
    println!("cargo:rerun-if-env-changed=LIBCLANG_PATH");
    if env::var_os("LIBCLANG_PATH").is_some() {
        return;
    }
    let found = std::fs::read_dir("/usr/lib")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("llvm-"))
        .any(|e| {
            std::fs::read_dir(e.path().join("lib"))
                .into_iter()
                .flatten()
                .flatten()
                .any(|f| f.file_name().to_string_lossy().starts_with("libclang"))
        })
        || Path::new("/usr/lib/x86_64-linux-gnu/libclang.so").exists();
    if !found {
        fail("libclang not found (bindgen needs it): apt-get install libclang-dev, or set LIBCLANG_PATH");
    }
}

fn build_embree_shim(out: &Path) {
    let (include, lib) = find_embree();
    check_libclang();
    println!("cargo:rerun-if-changed=ffi/embree_shim.h");
    println!("cargo:rerun-if-changed=ffi/embree_shim.cpp");
    cc::Build::new()
        .cpp(true)
        .file("ffi/embree_shim.cpp")
        .include(&include)
        .include("ffi")
        .flag_if_supported("-std=c++17")
        .warnings(true)
        .extra_warnings(true)
        .compile("retrace_embree_shim");
    if let Some(dir) = lib {
        println!("cargo:rustc-link-search=native={}", dir.display());
    }
    println!("cargo:rustc-link-lib=dylib=embree3");
    let bindings = bindgen::Builder::default()
        .header("ffi/embree_shim.h")
        .allowlist_function("rt_.*")
        .allowlist_type("rt_.*")
        .allowlist_var("RT_.*")
        .derive_default(true)
        .generate()
        .unwrap_or_else(|e| fail(&format!("bindgen failed on ffi/embree_shim.h: {e}")));
    bindings.write_to_file(out.join("embree_shim.rs")).unwrap_or_else(|e| fail(&format!("cannot write bindings: {e}")));
}

/// The bridge (cxx) goes into the library; OpenImageIO into a plugin of its
/// own, `libretrace_oiio.so`, which the bridge loads at the first image.
/// Nothing here links OpenImageIO, so a command without images starts
/// without its 260 libraries.
fn build_oiio(out: &Path) {
    println!("cargo:rerun-if-changed=ffi/oiio_bridge.h");
    println!("cargo:rerun-if-changed=ffi/oiio_bridge.cc");
    println!("cargo:rerun-if-changed=ffi/oiio_plugin.cc");
    println!("cargo:rerun-if-changed=ffi/oiio_plugin.h");
    println!("cargo:rerun-if-changed=src/io/oiio.rs");
    if Command::new("pkg-config").arg("--version").output().is_err() {
        fail("pkg-config not found: apt-get install pkg-config");
    }
    let lib = pkg_config::Config::new().cargo_metadata(false).probe("OpenImageIO").unwrap_or_else(|e| {
        fail(&format!(
            "OpenImageIO not found by pkg-config ({}): apt-get install libopenimageio-dev (or build with --no-default-features)",
            e.to_string().lines().next().unwrap_or_default()
        ))
    });
    let mut build = cxx_build::bridge("src/io/oiio.rs");
    build.file("ffi/oiio_bridge.cc").flag_if_supported("-std=c++17");
    build.compile("retrace_oiio");
    println!("cargo:rustc-link-lib=dylib=dl");
    // The plugin, with the C++ compiler cc would use.
    let so = out.join("libretrace_oiio.so");
    let compiler = cc::Build::new().cpp(true).pic(true).get_compiler();
    let mut cmd = compiler.to_command();
    cmd.args(["-shared", "-fPIC", "-std=c++17", "-O2", "-o"]).arg(&so).arg("ffi/oiio_plugin.cc");
    for p in &lib.include_paths {
        cmd.arg("-I").arg(p);
    }
    for p in &lib.link_paths {
        cmd.arg("-L").arg(p);
    }
    for l in &lib.libs {
        cmd.arg(format!("-l{l}"));
    }
    match cmd.status() {
        Ok(s) if s.success() => {}
        Ok(s) => fail(&format!("building the OpenImageIO plugin failed ({s}): {cmd:?}")),
        Err(e) => fail(&format!("cannot run the C++ compiler for the OpenImageIO plugin: {e}")),
    }
    println!("cargo:rustc-env=RETRACE_OIIO_PLUGIN_BUILT={}", so.display());
}

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // The C link line of libretrace.a: what this build links, in order.
    let mut libs = Vec::new();
    if env::var_os("CARGO_FEATURE_EMBREE").is_some() {
        build_embree_shim(&out);
        libs.push("-lembree3".to_string());
    }
    if env::var_os("CARGO_FEATURE_OIIO").is_some() {
        // The bridge loads the plugin with dlopen: -ldl, which Rust's
        // standard library needs anyway (below).
        build_oiio(&out);
    }
    // The shim and the bridge are C++.
    if !libs.is_empty() {
        libs.push("-lstdc++".into());
    }
    // What Rust's standard library needs (`rustc --print native-static-libs`).
    libs.extend(["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl", "-lc"].map(String::from));
    println!("cargo:rustc-env=RETRACE_LINK_LIBS={}", libs.join(" "));
}
