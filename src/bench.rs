//! Time against error (`retrace bench`): the base frame and, per ε, an
//! interpolated first frame, a second frame of the same view (every
//! interpolant reused) and frames after a camera step and a camera pan
//! (interpolants reused where the new eye rays fall in them), side by side in one run;
//! speed-ups as ratios to the base frame of the same view, each time the
//! least of a few runs, errors measured against it.

use crate::accel::Backend;
use crate::compare::error_stats;
use crate::interp::{FrameOptions, Params};
use crate::render::Frame;
use crate::scene::Scene;
use crate::session::{Session, SessionError};
use std::fmt::Write;
use std::path::Path;

/// A frame after a camera move, against the base frame of the new view.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Moved {
    pub seconds: f64,
    pub base_seconds: f64,
    /// base / moved frame.
    pub speedup: f64,
    pub fraction_over_bound: f64,
    pub interpolated_fraction: f64,
    pub p999_error: f32,
}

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
    /// Eye rays the block pass skipped in the second frame, per
    /// interpolated pixel.
    pub reuse_eye_rays_skipped: f64,
    /// The same view again without the block pass (`FrameOptions::blocks`
    /// off: every pixel casts its eye ray), to show what skipping them
    /// saves.
    pub reuse_no_blocks_seconds: f64,
    /// After the camera step, and after the pan.
    pub step: Moved,
    pub pan: Moved,
    pub max_error: f32,
    pub mean_error: f32,
    pub p999_error: f32,
    /// Pixels whose error exceeds ε·max(L, τ), the guarantee's own bound.
    pub fraction_over_bound: f64,
    pub interpolated_fraction: f64,
    pub interpolants: usize,
    pub memory_bytes: usize,
    /// What the second frame's interpolated pixels cost.
    pub reuse_costs: PixelCosts,
}

/// The cost of interpolated pixels, by phase, in the second frame of a
/// view (every interpolant there already): its time less what the base
/// tracer takes for the pixels it traced, less the eye rays it cast for
/// interpolated pixels, per interpolated pixel. CPU time is wall time times
/// the cores, as both frames keep every core busy; the traced pixels' share
/// is the base frame's time scaled by how long the base tracer takes for
/// those pixels alone against all of them (both logged, in one run).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PixelCosts {
    pub cores: usize,
    /// Base-tracer seconds of the pixels the frame traced.
    pub traced_share_seconds: f64,
    /// CPU nanoseconds of one eye ray (packets of 16, as the frame casts).
    pub eye_ray_ns: f64,
    /// Eye rays cast for interpolated pixels (those not in proven blocks).
    pub eye_rays_cast: usize,
    /// CPU nanoseconds per interpolated pixel beyond its eye ray.
    pub interpolated_ns: f64,
    /// The same frame again with its traced pixels left black
    /// (`FrameOptions::trace` off): the interpolants' own work and the eye
    /// rays, measured directly instead of by difference.
    pub bare_seconds: f64,
    /// Eye rays that frame cast for pixels (interpolated and traced alike).
    pub bare_eye_rays: usize,
    /// CPU nanoseconds per interpolated pixel of that frame less its eye
    /// rays: every other cost of the interpolants (lookups, blocks,
    /// interpolation, and the lookups of pixels that end up traced) charged
    /// to the pixels they serve.
    pub interpolated_ns_bare: f64,
}

/// What `PixelCosts` needs of the base tracer, found once a run.
struct BaseCosts {
    eye_ray_ns: f64,
    cores: usize,
}

impl BaseCosts {
    fn measure(setup: &Setup) -> Result<BaseCosts, SessionError> {
        use rayon::prelude::*;
        let mut s = setup.session(&setup.scene, None)?;
        let accel = s.accel()?;
        let cores = crate::render::run_in_pool(setup.threads, rayon::current_num_threads);
        let (w, h, eye) = crate::scene::Region::frame_rays(&setup.scene.camera, setup.width, setup.height, None);
        let mut cast = f64::MAX;
        for _ in 0..RUNS {
            let t = std::time::Instant::now();
            crate::render::run_in_pool(setup.threads, || {
                (0..h).into_par_iter().for_each(|y| {
                    let rays: Vec<crate::math::Ray> = (0..w).map(|x| eye.ray(x as f32 + 0.5, y as f32 + 0.5)).collect();
                    let mut hits = vec![None; rays.len()];
                    for (r, hh) in rays.chunks(16).zip(hits.chunks_mut(16)) {
                        accel.intersect_many(r, hh, true);
                    }
                })
            });
            cast = cast.min(t.elapsed().as_secs_f64());
        }
        let n = (w as f64 * h as f64).max(1.0);
        Ok(BaseCosts { eye_ray_ns: cast * cores as f64 * 1e9 / n, cores })
    }

    /// The costs of a frame of `seconds` with these classes and stats.
    #[allow(clippy::too_many_arguments)]
    fn of(
        &self,
        setup: &Setup,
        base_seconds: f64,
        seconds: f64,
        bare_seconds: f64,
        classes: &[crate::interp::PixelClass],
        st: &crate::interp::InterpStats,
    ) -> Result<PixelCosts, SessionError> {
        let traced: Vec<u32> = (0..classes.len() as u32)
            .filter(|&i| classes[i as usize] != crate::interp::PixelClass::Interpolated)
            .collect();
        let mut s = setup.session(&setup.scene, None)?;
        let accel = s.accel()?;
        let opts = crate::render::RenderOptions::new(setup.width, setup.height, setup.threads);
        // Whole and part in turn: the machine's mood moves both alike.
        let (mut whole, mut part) = (f64::MAX, f64::MAX);
        for _ in 0..RUNS {
            let t = std::time::Instant::now();
            crate::render::render_logged(&setup.scene, accel, &opts, None);
            whole = whole.min(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            crate::render::render_logged(&setup.scene, accel, &opts, Some(&traced));
            part = part.min(t.elapsed().as_secs_f64());
        }
        let share = base_seconds * part / whole;
        let cast = st.interpolated.saturating_sub(st.eye_rays_skipped);
        let cpu_ns = (seconds - share) * self.cores as f64 * 1e9 - self.eye_ray_ns * cast as f64;
        let bare_eye_rays = st.pixels.saturating_sub(st.eye_rays_skipped);
        let bare_ns = bare_seconds * self.cores as f64 * 1e9 - self.eye_ray_ns * bare_eye_rays as f64;
        Ok(PixelCosts {
            cores: self.cores,
            traced_share_seconds: share,
            eye_ray_ns: self.eye_ray_ns,
            eye_rays_cast: cast,
            interpolated_ns: cpu_ns / st.interpolated.max(1) as f64,
            bare_seconds,
            bare_eye_rays,
            interpolated_ns_bare: bare_ns / st.interpolated.max(1) as f64,
        })
    }
}

/// The camera step: eye and target move forward by this fraction of the
/// scene's diagonal, 0.2 ft in the museum (the paper's step).
pub const STEP: f32 = 0.0036;

/// The camera pan, in degrees (the paper's).
pub const PAN: f32 = 2.5;

/// The scene seen after one camera step forward.
pub fn stepped(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    let c = &mut s.camera;
    let d = (c.look_at - c.eye).normalize_or_zero() * (STEP * scene.bounds().extent().length());
    c.eye += d;
    c.look_at += d;
    s
}

/// The scene seen after the camera turns by PAN degrees about its up axis.
pub fn panned(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    let c = &mut s.camera;
    let turn = glam::Quat::from_axis_angle(c.up.normalize_or_zero(), PAN.to_radians());
    c.look_at = c.eye + turn * (c.look_at - c.eye);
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

/// The base frame of a view: the reference each row's errors are taken
/// against (its time is taken beside each row's frames, `run`).
fn base_frame(setup: &Setup, scene: &Scene) -> Result<Frame, SessionError> {
    Ok(setup.session(scene, None)?.render()?.frame)
}

pub fn run(setup: &Setup, epsilons: &[f32], params: Params) -> Result<Vec<Row>, SessionError> {
    let scene = &setup.scene;
    // Warm up once, then the base frames of every view.
    base_frame(setup, scene)?;
    let base = base_frame(setup, scene)?;
    let moves = [stepped(scene), panned(scene)];
    let bases = moves.iter().map(|m| base_frame(setup, m)).collect::<Result<Vec<_>, _>>()?;
    let base_costs = BaseCosts::measure(setup)?;
    epsilons
        .iter()
        .map(|&eps| {
            let params = Params { epsilon: eps, ..params };
            // Each run: a first frame, the same view again, the step; then
            // in a fresh session a first frame and the pan, so that neither
            // move gains from the other's interpolants. Frames do not depend
            // on the run (tested), so the last run's are kept.
            let (mut fs, mut rs, mut bare, mut no_blocks) = (f64::MAX, f64::MAX, f64::MAX, f64::MAX);
            let mut ms = [f64::MAX; 2];
            let mut last = None;
            // The base frames of the three views are timed run by run beside
            // the row's own: timed once before every row, a machine that
            // drifted over the sweep moved the late rows' ratios by up to 40%.
            let mut base_sessions =
                std::iter::once(scene).chain(&moves).map(|v| setup.session(v, None)).collect::<Result<Vec<_>, _>>()?;
            let mut bt = [f64::MAX; 3];
            for _ in 0..RUNS {
                for (b, t) in base_sessions.iter_mut().zip(&mut bt) {
                    *t = t.min(b.render()?.stats.seconds);
                }
                let mut s = setup.session(scene, Some(params))?;
                let first = s.render()?;
                let again = s.render()?;
                // The same view once more, tracing nothing: it builds
                // nothing either (every cell it meets was settled above).
                let opts = FrameOptions { trace: false, ..FrameOptions::new(setup.width, setup.height, setup.threads) };
                bare = bare.min(s.render_with(&opts)?.stats.seconds);
                let opts =
                    FrameOptions { blocks: false, ..FrameOptions::new(setup.width, setup.height, setup.threads) };
                no_blocks = no_blocks.min(s.render_with(&opts)?.stats.seconds);
                let memory = s.memory();
                let mut moved = Vec::new();
                for (i, m) in moves.iter().enumerate() {
                    if i > 0 {
                        s = setup.session(scene, Some(params))?;
                        s.render()?;
                    }
                    let c = &m.camera;
                    s.set_camera(c.eye, c.look_at, c.up, c.fov)?;
                    let f = s.render()?;
                    ms[i] = ms[i].min(f.stats.seconds);
                    moved.push(f);
                }
                (fs, rs) = (fs.min(first.stats.seconds), rs.min(again.stats.seconds));
                last = Some((first, again, memory, moved));
            }
            let (first, again, memory, moved) = last.expect("RUNS > 0");
            let (frame, st) = (first.frame, first.interp.expect("interpolated"));
            let again_classes = again.classes.expect("interpolated");
            let again = again.interp.expect("interpolated");
            let bs = bt[0];
            let reuse_costs = base_costs.of(setup, bs, rs, bare, &again_classes, &again)?;
            let e = error_stats(&base.rgb, &frame.rgb, eps);
            let mut m = moved.into_iter().zip(bases.iter().zip(&bt[1..])).zip(ms).map(|((f, (b, bs)), t)| Moved {
                seconds: t,
                base_seconds: *bs,
                speedup: bs / t,
                fraction_over_bound: over_bound(&b.rgb, &f.frame.rgb, eps, params.tau),
                interpolated_fraction: f.interp.as_ref().expect("interpolated").interpolated_fraction,
                p999_error: error_stats(&b.rgb, &f.frame.rgb, eps).p999,
            });
            let (step, pan) = (m.next().expect("a step"), m.next().expect("a pan"));
            Ok(Row {
                epsilon: eps,
                base_seconds: bs,
                first_seconds: fs,
                reuse_seconds: rs,
                speedup_first: bs / fs,
                speedup_reuse: bs / rs,
                reuse_eye_rays_skipped: again.eye_rays_skipped as f64 / again.interpolated.max(1) as f64,
                reuse_no_blocks_seconds: no_blocks,
                step,
                pan,
                max_error: e.max,
                mean_error: e.mean,
                p999_error: e.p999,
                fraction_over_bound: over_bound(&base.rgb, &frame.rgb, eps, params.tau),
                interpolated_fraction: st.interpolated_fraction,
                interpolants: st.interpolants,
                memory_bytes: memory.total(),
                reuse_costs,
            })
        })
        .collect()
}

pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "epsilon,base_s,first_s,reuse_s,speedup_first,speedup_reuse,reuse_eye_rays_skipped,max_error,mean_error,p999_error,fraction_over_bound,interpolated_fraction,interpolants,memory_bytes,reuse_traced_share_s,eye_ray_ns,reuse_eye_rays_cast,interpolated_ns",
    );
    for m in ["step", "pan"] {
        write!(s, ",{m}_base_s,{m}_s,speedup_{m},{m}_fraction_over_bound,{m}_interpolated_fraction,{m}_p999_error")
            .expect("writing to a String");
    }
    s.push_str(",reuse_bare_s,reuse_bare_eye_rays,interpolated_ns_bare,reuse_no_blocks_s\n");
    for r in rows {
        write!(
            s,
            "{},{:.4},{:.4},{:.4},{:.3},{:.3},{:.4},{:.5},{:.6},{:.5},{:.6},{:.4},{},{},{:.4},{:.1},{},{:.1}",
            r.epsilon,
            r.base_seconds,
            r.first_seconds,
            r.reuse_seconds,
            r.speedup_first,
            r.speedup_reuse,
            r.reuse_eye_rays_skipped,
            r.max_error,
            r.mean_error,
            r.p999_error,
            r.fraction_over_bound,
            r.interpolated_fraction,
            r.interpolants,
            r.memory_bytes,
            r.reuse_costs.traced_share_seconds,
            r.reuse_costs.eye_ray_ns,
            r.reuse_costs.eye_rays_cast,
            r.reuse_costs.interpolated_ns,
        )
        .expect("writing to a String");
        for m in [&r.step, &r.pan] {
            write!(
                s,
                ",{:.4},{:.4},{:.3},{:.6},{:.4},{:.5}",
                m.base_seconds, m.seconds, m.speedup, m.fraction_over_bound, m.interpolated_fraction, m.p999_error
            )
            .expect("writing to a String");
        }
        let c = &r.reuse_costs;
        writeln!(
            s,
            ",{:.4},{},{:.1},{:.4}",
            c.bare_seconds, c.bare_eye_rays, c.interpolated_ns_bare, r.reuse_no_blocks_seconds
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
    let xmax =
        rows.iter().map(|r| r.p999_error.max(r.step.p999_error).max(r.pan.p999_error) as f64).fold(1e-4, f64::max)
            * 1.2;
    let ymax = rows
        .iter()
        .map(|r| r.speedup_reuse.max(r.speedup_first).max(r.step.speedup).max(r.pan.speedup))
        .fold(1.0, f64::max)
        * 1.2;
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
        ("after a camera step", GREEN, |r: &Row| (r.step.p999_error as f64, r.step.speedup)),
        ("after a camera pan", MAGENTA, |r: &Row| (r.pan.p999_error as f64, r.pan.speedup)),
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
