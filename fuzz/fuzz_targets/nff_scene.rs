#![no_main]
//! The NFF reader: any text is a scene or a located error, and a scene
//! renders to finite pixels.

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(scene) = retrace::scene::Scene::from_nff(text, std::path::Path::new("fuzz.nff")) {
        common::renders_finite(&scene);
    }
});
