#![no_main]
//! The TOML scene reader: any text is a scene or a located error, and a
//! scene renders to finite pixels.

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    // Relative paths (textures, meshes) resolve inside a directory that
    // does not exist: file reads fail cleanly.
    if let Ok(scene) = retrace::scene::Scene::from_toml(text, std::path::Path::new("/nonexistent/fuzz.toml")) {
        common::renders_finite(&scene);
    }
});
