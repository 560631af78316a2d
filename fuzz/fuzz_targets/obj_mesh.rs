#![no_main]
//! The OBJ path: any bytes as a mesh file give a mesh or a located error,
//! and a mesh renders to finite pixels.

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("retrace-fuzz-obj-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a temporary directory");
        d
    });
    std::fs::write(dir.join("m.obj"), data).expect("writes the mesh");
    let text = "[camera]\neye = [0, 1, -4]\nlook_at = [0, 0, 0]\n[[lights]]\nposition = [2, 4, -3]\n\
                [[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n";
    if let Ok(scene) = retrace::scene::Scene::from_toml(text, &dir.join("scene.toml")) {
        common::renders_finite(&scene);
    }
});
