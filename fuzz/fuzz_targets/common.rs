// What every scene target asserts of a scene that loads: it renders, on
// both backends, to finite pixels (no panic, no abort inside Embree, no
// NaN or infinity), with interpolation too.

use retrace::accel::Backend;
use retrace::scene::Scene;
use retrace::session::Session;

pub fn renders_finite(scene: &Scene) {
    for (backend, interpolate) in [(Backend::Embree, false), (Backend::Bvh, true)] {
        let mut s = Session::new(scene.clone());
        s.set_backend(backend);
        s.set_resolution(12, 9).expect("a valid size");
        s.set_threads(1).expect("a valid thread count");
        s.set_interpolate(interpolate);
        let r = s.render().expect("a scene that loads renders");
        assert!(r.frame.rgb.iter().all(|p| p.is_finite()), "non-finite pixels on {backend}");
    }
}
