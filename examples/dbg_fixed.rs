use retrace::scene::{EditScript, Scene};
use retrace::session::Session;
use std::path::Path;
use std::time::Instant;
fn main() {
    let mut scene = Scene::load(Path::new("scenes/museum.toml")).unwrap();
    let script = EditScript::load(Path::new("scenes/museum_edits.toml"), &mut scene).unwrap();
    let mut best = vec![(f64::MAX, f64::MAX, f64::MAX); 5];
    for _ in 0..3 {
        let mut s = Session::new(scene.clone());
        s.set_interpolate(true);
        s.set_editable(true).unwrap();
        s.render().unwrap();
        for step in 0..5 {
            let t = Instant::now();
            let e = s.apply_step(&script, step).unwrap();
            let t1 = t.elapsed().as_secs_f64();
            s.render().unwrap();
            let t2 = t.elapsed().as_secs_f64();
            let b = &mut best[step];
            *b = (b.0.min(t1), b.1.min(e.marked.seconds), b.2.min(t2 - t1));
        }
    }
    for (i, b) in best.iter().enumerate() {
        println!("step {i}: apply {:.4} (mark {:.4}) render {:.4} total {:.4}", b.0, b.1, b.2, b.0 + b.2);
    }
}
