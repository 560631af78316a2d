//! Edit scripts run step by step (`retrace session`): step 0 renders the
//! scene, each later step applies its edits and renders again, reusing
//! what the edits left. Each step writes its frame and error-coded image
//! (and, if asked, the edited scene) as soon as it is done, and the
//! reports are rewritten after every step, so a failure loses nothing
//! already done. Timings sit beside those of the base tracer rendering the
//! same edited scene afresh in the same run, laid out like the paper's
//! Tables 1 and 2.

use super::{EditReport, Rendered, Session};
use crate::compare::error_stats;
use crate::interp::PixelClass;
use crate::io::{self, WriteOptions};
use crate::scene::EditScript;
use glam::Vec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How to run a script.
#[derive(Clone, Debug)]
pub struct ScriptOptions {
    pub out_dir: PathBuf,
    /// Write each step's edited scene as TOML beside its frame.
    pub save_scenes: bool,
    /// Render each step with the base tracer too, for time and error.
    pub baseline: bool,
    /// Extension of the frames (exr, png, ...).
    pub format: String,
    pub progress: bool,
}

/// Error of a frame against the base tracer's of the same scene and view.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Accuracy {
    pub max: f32,
    pub p999: f32,
    /// Pixels over ε·max(L, τ), the guarantee's bound.
    pub over_bound: usize,
}

/// One step of a run.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StepReport {
    pub step: usize,
    pub name: String,
    /// What the step did, in words.
    pub edits: String,
    /// Finding and removing the interpolants the edit affects.
    pub identify_seconds: f64,
    /// Updating the acceleration structure.
    pub accel_seconds: f64,
    /// Rendering the step's frame (with the view standing still: marking
    /// the pixels the edit reaches and updating in place what a
    /// multiply-add can, then rendering the rest).
    pub render_seconds: f64,
    /// Of which marking and updating in place (`EditReport::update_seconds`).
    pub mark_seconds: f64,
    /// The base tracer's frame of the same scene (None: --no-baseline).
    pub base_seconds: Option<f64>,
    /// base / (identify + accel + render).
    pub speedup: Option<f64>,
    pub interpolants_invalidated: usize,
    /// Candidates the ray segment trees returned, and those of them spared.
    pub candidates: usize,
    pub spared: usize,
    pub interpolants_built: usize,
    pub interpolants: usize,
    /// Pixels rendered this step (all of them unless the view stood still).
    pub pixels_redone: usize,
    /// With the view standing still: pixels updated in place instead
    /// (multiply-adds, and shadow rays cast again after a removal), of
    /// those the re-shaded, and pixels of invalidated interpolants kept.
    pub pixels_updated: usize,
    pub pixels_reshaded: usize,
    pub pixels_kept: usize,
    pub pixels: usize,
    pub interpolated_fraction: f64,
    /// Bytes of interpolants, linetrees, dependency records and trees after
    /// the step, and the change since the last.
    pub memory_bytes: usize,
    pub memory_added: i64,
    pub accuracy: Option<Accuracy>,
    /// Files written.
    pub frame: String,
    pub errors: String,
    pub scene: Option<String>,
}

/// A run that stopped: the steps done, and why.
#[derive(Debug)]
pub struct ScriptError {
    pub done: Vec<StepReport>,
    pub error: Box<dyn std::error::Error>,
}

impl std::fmt::Display for ScriptError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.error)
    }
}

impl std::error::Error for ScriptError {}

fn describe(step: &crate::scene::Step) -> String {
    use crate::scene::Edit;
    let names = |v: &[crate::scene::Selector]| v.iter().map(|s| s.0.as_str()).collect::<Vec<_>>().join(", ");
    step.edits
        .iter()
        .map(|e| match e {
            Edit::Delete(s) => format!("delete {}", names(s)),
            Edit::Insert(o) => format!("insert {}", o.iter().map(|o| o.name.as_str()).collect::<Vec<_>>().join(", ")),
            Edit::Move { objects, .. } => format!("move {}", names(objects)),
            Edit::Material { objects, .. } => format!("material of {}", names(objects)),
            Edit::Light { name, change } => {
                let what = if change.position.is_some() { "move light" } else { "light" };
                format!("{what} {name}")
            }
            Edit::Camera(v) => {
                let mut w = Vec::new();
                if let Some(a) = v.pan {
                    w.push(format!("pan {a}°"));
                }
                if let Some(a) = v.tilt {
                    w.push(format!("tilt {a}°"));
                }
                if let Some(s) = v.step {
                    w.push(format!("step {s}"));
                }
                if v.eye.is_some() || v.look_at.is_some() || v.up.is_some() || v.fov.is_some() {
                    w.push("set camera".into());
                }
                format!("camera: {}", w.join(", "))
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Pixels over ε·max(L, τ) of the base frame.
pub(super) fn over_bound(base: &[Vec3], frame: &[Vec3], eps: f32, tau: f32) -> usize {
    base.iter().zip(frame).filter(|(b, f)| (**f - **b).abs().cmpgt(b.max(Vec3::splat(tau)) * eps).any()).count()
}

/// The error-coded image of a frame: the classes' colours, red where this
/// step rebuilt interpolants or redid pixels.
fn error_image(classes: &[PixelClass], rebuilt: &[u32]) -> Vec<Vec3> {
    let mut img: Vec<Vec3> = classes.iter().map(|c| c.color()).collect();
    for &p in rebuilt {
        img[p as usize] = PixelClass::REBUILT;
    }
    img
}

pub(super) fn write_text(path: &Path, text: &str) -> Result<(), Box<dyn std::error::Error>> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(())
}

/// The paper's tables from a run.
pub fn markdown(scene: &Path, script: &Path, session: &Session, steps: &[StepReport]) -> String {
    let (w, h) = session.resolution();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# retrace session\n\nScene `{}`, edits `{}`, {w}×{h}, {} backend, ε = {}, {} threads.\n",
        scene.display(),
        script.display(),
        session.backend(),
        session.epsilon(),
        if session.threads() == 0 { rayon::current_num_threads() } else { session.threads() }
    );
    let _ = writeln!(s, "## Edits (paper Table 1)\n");
    let _ = writeln!(
        s,
        "| step | edit | base tracer (s) | identify and invalidate (ms) | accel (ms) | re-render (s) | speed-up | invalidated | rebuilt | pixels redone | updated in place | interpolated | memory added (MB) | max error | pixels over the bound |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in steps {
        let opt = |x: Option<f64>, f: &dyn Fn(f64) -> String| x.map_or("—".to_string(), f);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {:.2} | {:.3} | {} | {} | {} | {} | {} | {:.1}% | {:.2} | {} | {} |",
            r.step,
            if r.step == 0 { "first frame".to_string() } else { format!("{}: {}", r.name, r.edits) },
            opt(r.base_seconds, &|b| format!("{b:.3}")),
            1e3 * r.identify_seconds,
            1e3 * r.accel_seconds,
            r.render_seconds,
            opt(r.speedup, &|x| format!("{x:.2}×")),
            r.interpolants_invalidated,
            r.interpolants_built,
            r.pixels_redone,
            r.pixels_updated,
            100.0 * r.interpolated_fraction,
            r.memory_added as f64 / 1e6,
            r.accuracy.as_ref().map_or("—".into(), |a| format!("{:.4}", a.max)),
            r.accuracy.as_ref().map_or("—".into(), |a| a.over_bound.to_string()),
        );
    }
    if let Some(first) = steps.first() {
        let _ = writeln!(s, "\n## First frame (paper Table 2)\n");
        let _ = writeln!(s, "| renderer | time (s) | memory (MB) |\n|---|---|---|");
        if let Some(b) = first.base_seconds {
            let _ = writeln!(s, "| base tracer | {b:.3} | — |");
        }
        let m = session.memory();
        let _ = writeln!(
            s,
            "| interpolants with ray segment trees | {:.3} | {:.1} (of which trees {:.1}) |",
            first.render_seconds,
            first.memory_bytes as f64 / 1e6,
            m.rsts as f64 / 1e6
        );
    }
    s
}

/// Runs a script on a session: step 0, then every step.
pub fn run(
    session: &mut Session,
    scene_path: &Path,
    script: &EditScript,
    opts: &ScriptOptions,
) -> Result<Vec<StepReport>, ScriptError> {
    let mut done: Vec<StepReport> = Vec::new();
    let fail = |done: &Vec<StepReport>, e: Box<dyn std::error::Error>| ScriptError { done: done.clone(), error: e };
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| fail(&done, format!("cannot create {}: {e}", opts.out_dir.display()).into()))?;
    let bar = crate::render::progress_bar(opts.progress, script.steps.len() as u64 + 1, "step {pos}/{len} {msg}");
    let mut last_memory = 0usize;
    for step in 0..=script.steps.len() {
        let mut report = StepReport { step, ..Default::default() };
        let mut edit = EditReport::default();
        if step > 0 {
            let s = &script.steps[step - 1];
            bar.set_message(s.name.clone());
            report.name = s.name.clone();
            report.edits = describe(s);
            edit = session.apply_step(script, step - 1).map_err(|e| fail(&done, Box::new(e)))?;
        }
        let r: Rendered = session.render().map_err(|e| fail(&done, Box::new(e)))?;
        report.mark_seconds = edit.update_seconds();
        report.render_seconds = r.stats.seconds + edit.update_seconds();
        report.identify_seconds = edit.identify_seconds;
        report.accel_seconds = edit.accel_seconds;
        report.interpolants_invalidated = edit.invalidation.interpolants;
        report.candidates = edit.invalidation.candidates;
        report.spared = edit.invalidation.spared;
        let (w, h) = session.resolution();
        report.pixels = (w * h) as usize;
        report.pixels_redone = r.redone.as_ref().map_or(report.pixels, Vec::len);
        report.pixels_updated = edit.marked.updated;
        report.pixels_reshaded = edit.marked.reshaded;
        report.pixels_kept = edit.marked.kept;
        if let Some(st) = &r.interp {
            report.interpolants_built = st.interpolants_built;
            report.interpolants = st.interpolants;
        }
        if let Some(c) = &r.classes {
            let n = c.iter().filter(|c| **c == PixelClass::Interpolated).count();
            report.interpolated_fraction = n as f64 / c.len().max(1) as f64;
        }
        let m = session.memory().total() + session.view_bytes();
        report.memory_bytes = m;
        report.memory_added = m as i64 - last_memory as i64;
        last_memory = m;
        // Files of the step.
        let frame_path = opts.out_dir.join(format!("step-{step:02}.{}", opts.format));
        let wopts = WriteOptions { exposure: session.scene().settings.exposure, ..Default::default() };
        io::write_rgb(&frame_path, w, h, &r.frame.rgb, wopts).map_err(|e| fail(&done, Box::new(e)))?;
        report.frame = frame_path.display().to_string();
        let errors_path = opts.out_dir.join(format!("step-{step:02}-errors.png"));
        let classes = r.classes.clone().unwrap_or_else(|| vec![PixelClass::Never; report.pixels]);
        // Red: pixels redone while the view stood still, or interpolated
        // by interpolants this frame built.
        let rebuilt: Vec<u32> =
            r.redone.clone().unwrap_or_else(|| if step == 0 { Vec::new() } else { r.fresh.clone() });
        io::write_rgb(&errors_path, w, h, &error_image(&classes, &rebuilt), WriteOptions::default())
            .map_err(|e| fail(&done, Box::new(e)))?;
        report.errors = errors_path.display().to_string();
        if opts.save_scenes {
            let p = opts.out_dir.join(format!("step-{step:02}.toml"));
            write_text(&p, &session.scene().to_toml(&opts.out_dir)).map_err(|e| fail(&done, e))?;
            report.scene = Some(p.display().to_string());
        }
        if opts.baseline {
            let mut base = Session::new(session.scene().clone());
            base.set_backend(session.backend());
            base.set_resolution(w, h).map_err(|e| fail(&done, Box::new(e)))?;
            base.set_threads(session.threads()).map_err(|e| fail(&done, Box::new(e)))?;
            let b = base.render().map_err(|e| fail(&done, Box::new(e)))?;
            report.base_seconds = Some(b.stats.seconds);
            let total = report.render_seconds + report.identify_seconds + report.accel_seconds;
            report.speedup = Some(b.stats.seconds / total.max(1e-9));
            let e = error_stats(&b.frame.rgb, &r.frame.rgb, session.epsilon());
            let tau = session.params().tau;
            report.accuracy = Some(Accuracy {
                max: e.max,
                p999: e.p999,
                over_bound: over_bound(&b.frame.rgb, &r.frame.rgb, session.epsilon(), tau),
            });
        }
        done.push(report);
        bar.inc(1);
        let json = serde_json::to_string_pretty(&done).map_err(|e| fail(&done, Box::new(e)))?;
        write_text(&opts.out_dir.join("report.json"), &(json + "\n")).map_err(|e| fail(&done, e))?;
        write_text(&opts.out_dir.join("report.md"), &markdown(scene_path, &script.file, session, &done))
            .map_err(|e| fail(&done, e))?;
    }
    bar.finish_and_clear();
    Ok(done)
}
