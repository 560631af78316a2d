//! Builds the Embree shim (cc + bindgen) and, with feature `oiio`, the
//! OpenImageIO bridge (cxx). Every probe fails with one line naming the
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

fn build_oiio() {
    println!("cargo:rerun-if-changed=ffi/oiio_bridge.h");
    println!("cargo:rerun-if-changed=ffi/oiio_bridge.cc");
    println!("cargo:rerun-if-changed=src/io/oiio.rs");
    let probe = Command::new("pkg-config").args(["--cflags", "--libs", "OpenImageIO"]).output();
    let flags = match probe {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).into_owned(),
        Ok(_) => fail(
            "OpenImageIO not found by pkg-config: apt-get install libopenimageio-dev (or build with --no-default-features)",
        ),
        Err(_) => fail("pkg-config not found: apt-get install pkg-config"),
    };
    let mut build = cxx_build::bridge("src/io/oiio.rs");
    build.file("ffi/oiio_bridge.cc").flag_if_supported("-std=c++17");
    for f in flags.split_whitespace() {
        if let Some(dir) = f.strip_prefix("-I") {
            build.include(dir);
        } else if let Some(dir) = f.strip_prefix("-L") {
            println!("cargo:rustc-link-search=native={dir}");
        }
    }
    build.compile("retrace_oiio");
    println!("cargo:rustc-link-lib=dylib=OpenImageIO");
    println!("cargo:rustc-link-lib=dylib=OpenImageIO_Util");
}

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    build_embree_shim(&out);
    if env::var_os("CARGO_FEATURE_OIIO").is_some() {
        build_oiio();
    }
}
