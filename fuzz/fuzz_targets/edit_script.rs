#![no_main]
//! The edit-script reader: any text is a script or a located error; a
//! script's steps apply in an interpolating session (or fail cleanly), and
//! every frame is finite.

use libfuzzer_sys::fuzz_target;
use retrace::scene::{EditScript, Scene};
use retrace::session::Session;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut scene = Scene::default_scene();
    let Ok(script) = EditScript::parse(text, std::path::Path::new("fuzz_edits.toml"), &mut scene) else { return };
    let mut s = Session::new(Scene::default_scene());
    s.set_resolution(16, 12).expect("a valid size");
    s.set_threads(1).expect("a valid thread count");
    s.set_interpolate(true);
    s.set_editable(true).expect("editable");
    s.render().expect("the default scene renders");
    for step in 0..script.steps.len() {
        if s.apply_step(&script, step).is_err() {
            return;
        }
        let r = s.render().expect("an edited scene renders");
        assert!(r.frame.rgb.iter().all(|p| p.is_finite()), "non-finite pixels after step {step}");
    }
});
