//! Time against error (`retrace bench`): the base frame and, per ε, an
//! interpolated first frame, a second frame of the same view (every
//! interpolant reused) and a frame after a small camera step (interpolants
//! reused where the new eye rays fall in them), side by side in one run;
//! speed-ups as ratios to the base frame of the same view, each time the
//! least of a few runs, errors measured against it.

use crate::accel::Backend;
use crate::compare::error_stats;
use crate::interp::Params;
use crate::render::Frame;
use crate::scene::Scene;
use crate::session::{Session, SessionError};
use std::fmt::Write;
use std::path::Path;

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Row {
    pub epsilon: f32,
    pub base_seconds: f64,
    pub first_seconds: f64,
    pub reuse_seconds: f64,
    /// base / first frame.
    pub speedup_first: f64,
    /// base / second frame of the same view.
    pub speedup_reuse: f64,
    /// The frame after the camera step, its base frame, and their ratio.
    pub step_seconds: f64,
    pub step_base_seconds: f64,
    pub speedup_step: f64,
    /// Pixels of the step frame over the bound, against its base frame.
    pub step_fraction_over_bound: f64,
    pub step_interpolated_fraction: f64,
    pub step_p999_error: f32,
    pub max_error: f32,
    pub mean_error: f32,
    pub p999_error: f32,
    /// Pixels whose error exceeds ε·max(L, τ), the guarantee's own bound.
    pub fraction_over_bound: f64,
    pub interpolated_fraction: f64,
    pub interpolants: usize,
    pub memory_bytes: usize,
}

/// The camera step: eye and target move forward by this fraction of the
/// scene's diagonal (a walk through the scene at a few frames a second).
pub const STEP: f32 = 0.002;

/// The scene seen after one camera step forward.
pub fn stepped(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    let c = &mut s.camera;
    let d = (c.look_at - c.eye).normalize_or_zero() * (STEP * scene.bounds().extent().length());
    c.eye += d;
    c.look_at += d;
    s
}

/// Pixels whose error exceeds ε·max(L, τ), the guarantee's own bound, as a
/// fraction of all.
fn over_bound(base: &[glam::Vec3], frame: &[glam::Vec3], eps: f32, tau: f32) -> f64 {
    let over = base
        .iter()
        .zip(frame)
        .filter(|(b, f)| (**f - **b).abs().cmpgt(b.max(glam::Vec3::splat(tau)) * eps).any())
        .count();
    over as f64 / base.len().max(1) as f64
}

/// Every timing is the least of this many runs (a shared machine's other
/// work only ever adds time); interpolated runs start from no interpolants.
pub const RUNS: usize = 3;

/// What a benchmark renders: a scene at a size with a backend.
#[derive(Clone, Debug)]
pub struct Setup {
    pub scene: Scene,
    pub backend: Backend,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
}

impl Setup {
    /// A session of this set-up (interpolating with `params` if given).
    pub fn session(&self, scene: &Scene, params: Option<Params>) -> Result<Session, SessionError> {
        let mut s = Session::new(scene.clone());
        s.set_backend(self.backend);
        s.set_resolution(self.width, self.height)?;
        s.set_threads(self.threads)?;
        if let Some(p) = params {
            s.set_params(p)?;
            s.set_interpolate(true);
        }
        s.accel()?;
        Ok(s)
    }
}

/// The least time of `RUNS` base renders of a scene, and the frame.
fn base_frame(setup: &Setup, scene: &Scene) -> Result<(Frame, f64), SessionError> {
    let mut s = setup.session(scene, None)?;
    let first = s.render()?;
    let mut t = first.stats.seconds;
    for _ in 1..RUNS {
        t = t.min(s.render()?.stats.seconds);
    }
    Ok((first.frame, t))
}

pub fn run(setup: &Setup, epsilons: &[f32], params: Params) -> Result<Vec<Row>, SessionError> {
    let scene = &setup.scene;
    // Warm up once, then time the base frames of both views.
    base_frame(setup, scene)?;
    let (base, bs) = base_frame(setup, scene)?;
    let step = stepped(scene);
    let (step_base, ss) = base_frame(setup, &step)?;
    epsilons
        .iter()
        .map(|&eps| {
            let params = Params { epsilon: eps, ..params };
            // Each run: a first frame, the same view again, the step. Frames
            // do not depend on the run (tested), so the last run's are kept.
            let (mut fs, mut rs, mut sf) = (f64::MAX, f64::MAX, f64::MAX);
            let mut last = None;
            for _ in 0..RUNS {
                let mut s = setup.session(scene, Some(params))?;
                let first = s.render()?;
                let again = s.render()?;
                let memory = s.memory();
                s.set_camera(step.camera.eye, step.camera.look_at, step.camera.up, step.camera.fov)?;
                let stepped = s.render()?;
                (fs, rs, sf) =
                    (fs.min(first.stats.seconds), rs.min(again.stats.seconds), sf.min(stepped.stats.seconds));
                last = Some((first, memory, stepped, params.tau));
            }
            let (first, memory, stepped, tau) = last.expect("RUNS > 0");
            let (frame, st) = (first.frame, first.interp.expect("interpolated"));
            let (step_frame, sst) = (stepped.frame, stepped.interp.expect("interpolated"));
            let e = error_stats(&base.rgb, &frame.rgb, eps);
            Ok(Row {
                epsilon: eps,
                base_seconds: bs,
                first_seconds: fs,
                reuse_seconds: rs,
                speedup_first: bs / fs,
                speedup_reuse: bs / rs,
                step_seconds: sf,
                step_base_seconds: ss,
                speedup_step: ss / sf,
                step_fraction_over_bound: over_bound(&step_base.rgb, &step_frame.rgb, eps, tau),
                step_interpolated_fraction: sst.interpolated_fraction,
                step_p999_error: error_stats(&step_base.rgb, &step_frame.rgb, eps).p999,
                max_error: e.max,
                mean_error: e.mean,
                p999_error: e.p999,
                fraction_over_bound: over_bound(&base.rgb, &frame.rgb, eps, tau),
                interpolated_fraction: st.interpolated_fraction,
                interpolants: st.interpolants,
                memory_bytes: memory.total(),
            })
        })
        .collect()
}

pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "epsilon,base_s,first_s,reuse_s,speedup_first,speedup_reuse,max_error,mean_error,p999_error,fraction_over_bound,interpolated_fraction,interpolants,memory_bytes,step_base_s,step_s,speedup_step,step_fraction_over_bound,step_interpolated_fraction,step_p999_error\n",
    );
    for r in rows {
        writeln!(
            s,
            "{},{:.4},{:.4},{:.4},{:.3},{:.3},{:.5},{:.6},{:.5},{:.6},{:.4},{},{},{:.4},{:.4},{:.3},{:.6},{:.4},{:.5}",
            r.epsilon,
            r.base_seconds,
            r.first_seconds,
            r.reuse_seconds,
            r.speedup_first,
            r.speedup_reuse,
            r.max_error,
            r.mean_error,
            r.p999_error,
            r.fraction_over_bound,
            r.interpolated_fraction,
            r.interpolants,
            r.memory_bytes,
            r.step_base_seconds,
            r.step_seconds,
            r.speedup_step,
            r.step_fraction_over_bound,
            r.step_interpolated_fraction,
            r.step_p999_error
        )
        .expect("writing to a String");
    }
    s
}

/// Speed-up (first frame and reuse) against the 99.9th-percentile error.
pub fn plot(rows: &[Row], path: &Path, title: &str) -> Result<(), String> {
    use plotters::prelude::*;
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let xmax = rows.iter().map(|r| r.p999_error.max(r.step_p999_error) as f64).fold(1e-4, f64::max) * 1.2;
    let ymax = rows.iter().map(|r| r.speedup_reuse.max(r.speedup_first).max(r.speedup_step)).fold(1.0, f64::max) * 1.2;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..xmax, 0.0..ymax)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("99.9th-percentile error against the base frame")
        .y_desc("speed-up over the base frame")
        .draw()
        .map_err(|e| e.to_string())?;
    // Each series at its own frame's error (the same view shares the first
    // frame's image).
    type Point = fn(&Row) -> (f64, f64);
    for (label, color, f) in [
        ("first frame", RED, (|r: &Row| (r.p999_error as f64, r.speedup_first)) as Point),
        ("same view again", BLUE, |r: &Row| (r.p999_error as f64, r.speedup_reuse)),
        ("after a camera step", GREEN, |r: &Row| (r.step_p999_error as f64, r.speedup_step)),
    ] {
        let pts: Vec<(f64, f64)> = rows.iter().map(f).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        chart.draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled()))).map_err(|e| e.to_string())?;
    }
    chart.draw_series(LineSeries::new(vec![(0.0, 1.0), (xmax, 1.0)], BLACK.mix(0.4))).map_err(|e| e.to_string())?;
    chart.configure_series_labels().border_style(BLACK).draw().map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}
