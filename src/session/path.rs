//! Camera paths rendered frame by frame (`retrace render --camera-path`).
//! With interpolation the interpolants carry over from frame to frame
//! (they do not depend on the view), so a later frame reuses the cells the
//! earlier ones built.
//!
//! What a frame shows then depends on the frames before it, so a range of
//! frames (`--frames A..B`, one chunk of a render farm's job array) first
//! renders, without writing them, the frames from the start of its reuse
//! span: its frames equal those of a run of the whole path bit for bit.
//! With `span` > 0 the interpolants start afresh every `span` frames, and
//! chunks aligned to it replay nothing.

use super::script::{Accuracy, ScriptError, over_bound, write_text};
use super::{Rendered, Session};
use crate::compare::error_stats;
use crate::io::{self, WriteOptions};
use crate::scene::CameraPath;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// How to render a path.
#[derive(Clone, Debug)]
pub struct PathOptions {
    pub out_dir: PathBuf,
    /// Extension of the frames (exr, png, ...).
    pub format: String,
    /// The frames to write (of the path's numbering).
    pub frames: Range<usize>,
    /// Interpolants start afresh at every multiple of this frame number
    /// (0: never).
    pub span: usize,
    /// Render each frame with the base tracer too, for time and error.
    pub baseline: bool,
    pub progress: bool,
}

/// One frame written.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FrameReport {
    pub frame: usize,
    pub seconds: f64,
    pub interpolated_fraction: f64,
    /// Pixels interpolated by interpolants earlier frames built.
    pub reused_fraction: f64,
    pub interpolants: usize,
    pub interpolants_built: usize,
    /// Bytes of interpolants and linetrees after the frame (they grow along
    /// the path up to `--memory-limit`).
    pub memory_bytes: usize,
    pub base_seconds: Option<f64>,
    pub accuracy: Option<Accuracy>,
    pub file: String,
}

/// A run of a path.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PathReport {
    pub scene: String,
    pub path: String,
    pub width: u32,
    pub height: u32,
    pub interpolate: bool,
    pub epsilon: Option<f32>,
    pub span: usize,
    /// Frames rendered before the range and not written, and their time.
    pub replayed: usize,
    pub replay_seconds: f64,
    pub frames: Vec<FrameReport>,
    /// Over the frames written.
    pub seconds: f64,
    pub base_seconds: Option<f64>,
    pub over_bound: Option<usize>,
}

/// The first frame a range must render: the start of its reuse span.
pub fn first_rendered(frames: &Range<usize>, span: usize, interpolate: bool) -> usize {
    match (interpolate, span) {
        (false, _) => frames.start,
        (true, 0) => 0,
        (true, k) => frames.start - frames.start % k,
    }
}

/// Renders the frames of `opts.frames` of a path on a session (its scene
/// and settings), writing each frame and, after each, the reports.
pub fn run(
    session: &mut Session,
    scene_path: &Path,
    path: &CameraPath,
    opts: &PathOptions,
) -> Result<PathReport, ScriptError> {
    let fail = |r: &PathReport, e: Box<dyn std::error::Error>| ScriptError {
        done: Vec::new(),
        error: format!("{e} (after {} frames)", r.frames.len()).into(),
    };
    let interpolate = session.interpolating();
    let (w, h) = session.resolution();
    let mut report = PathReport {
        scene: scene_path.display().to_string(),
        path: path.file.display().to_string(),
        width: w,
        height: h,
        interpolate,
        epsilon: interpolate.then(|| session.epsilon()),
        span: opts.span,
        ..Default::default()
    };
    if opts.frames.is_empty() || opts.frames.end > path.len() {
        return Err(fail(
            &report,
            format!("frames {:?} are not within the path's {} frames", opts.frames, path.len()).into(),
        ));
    }
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| fail(&report, format!("cannot create {}: {e}", opts.out_dir.display()).into()))?;
    let mut base = None;
    if opts.baseline {
        let mut b = Session::new(session.scene().clone());
        b.set_backend(session.backend());
        b.set_resolution(w, h).map_err(|e| fail(&report, Box::new(e)))?;
        b.set_threads(session.threads()).map_err(|e| fail(&report, Box::new(e)))?;
        base = Some(b);
    }
    let start = first_rendered(&opts.frames, opts.span, interpolate);
    let bar = crate::render::progress_bar(opts.progress, (opts.frames.end - start) as u64, "frame {pos}/{len}");
    let wopts = WriteOptions { exposure: session.scene().settings.exposure, ..Default::default() };
    for f in start..opts.frames.end {
        if interpolate && opts.span > 0 && f % opts.span == 0 && f > start {
            // A new reuse span: its frames owe nothing to the last.
            session.set_interpolate(false);
            session.set_interpolate(true);
        }
        let c = &path.frames[f];
        session.set_camera(c.eye, c.look_at, c.up, c.fov).map_err(|e| fail(&report, Box::new(e)))?;
        let r: Rendered = session.render().map_err(|e| fail(&report, Box::new(e)))?;
        bar.inc(1);
        if f < opts.frames.start {
            report.replayed += 1;
            report.replay_seconds += r.stats.seconds;
            continue;
        }
        let file = opts.out_dir.join(format!("frame-{f:04}.{}", opts.format));
        io::write_rgb(&file, w, h, &r.frame.rgb, wopts).map_err(|e| fail(&report, Box::new(e)))?;
        let mut fr =
            FrameReport { frame: f, seconds: r.stats.seconds, file: file.display().to_string(), ..Default::default() };
        if let Some(s) = &r.interp {
            let n = s.pixels.max(1) as f64;
            fr.interpolated_fraction = s.interpolated_fraction;
            fr.reused_fraction = s.interpolated.saturating_sub(r.fresh.len()) as f64 / n;
            fr.interpolants = s.interpolants;
            fr.interpolants_built = s.interpolants_built;
            fr.memory_bytes = session.memory().total();
        }
        if let Some(b) = base.as_mut() {
            b.set_camera(c.eye, c.look_at, c.up, c.fov).map_err(|e| fail(&report, Box::new(e)))?;
            let br = b.render().map_err(|e| fail(&report, Box::new(e)))?;
            fr.base_seconds = Some(br.stats.seconds);
            let eps = session.epsilon();
            let e = error_stats(&br.frame.rgb, &r.frame.rgb, eps);
            let over = over_bound(&br.frame.rgb, &r.frame.rgb, eps, session.params().tau);
            fr.accuracy = Some(Accuracy { max: e.max, p999: e.p999, over_bound: over });
        }
        report.seconds += fr.seconds;
        if let (Some(b), Some(a)) = (fr.base_seconds, &fr.accuracy) {
            *report.base_seconds.get_or_insert(0.0) += b;
            *report.over_bound.get_or_insert(0) += a.over_bound;
        }
        report.frames.push(fr);
        let json = serde_json::to_string_pretty(&report).map_err(|e| fail(&report, Box::new(e)))?;
        write_text(&opts.out_dir.join("report.json"), &(json + "\n")).map_err(|e| fail(&report, e))?;
        write_text(&opts.out_dir.join("report.md"), &markdown(&report)).map_err(|e| fail(&report, e))?;
    }
    bar.finish_and_clear();
    Ok(report)
}

/// The report as a table.
pub fn markdown(r: &PathReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# retrace camera path\n\nScene `{}`, path `{}`, {}×{}, {}.\n",
        r.scene,
        r.path,
        r.width,
        r.height,
        match r.epsilon {
            Some(e) if r.span > 0 => format!("interpolated (ε = {e}), interpolants afresh every {} frames", r.span),
            Some(e) => format!("interpolated (ε = {e}), interpolants reused along the whole path"),
            None => "traced".into(),
        }
    );
    if r.replayed > 0 {
        let _ = writeln!(
            s,
            "{} frames before the range rendered first ({:.3} s), not written.\n",
            r.replayed, r.replay_seconds
        );
    }
    let _ = writeln!(
        s,
        "| frame | seconds | base tracer (s) | interpolated | of them reused | interpolants built | memory (MB) | max error | pixels over the bound |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for f in &r.frames {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {} | {:.1}% | {:.1}% | {} | {:.1} | {} | {} |",
            f.frame,
            f.seconds,
            f.base_seconds.map_or("—".into(), |b| format!("{b:.3}")),
            100.0 * f.interpolated_fraction,
            100.0 * f.reused_fraction,
            f.interpolants_built,
            f.memory_bytes as f64 / 1e6,
            f.accuracy.as_ref().map_or("—".into(), |a| format!("{:.4}", a.max)),
            f.accuracy.as_ref().map_or("—".into(), |a| a.over_bound.to_string()),
        );
    }
    let _ = writeln!(
        s,
        "\nTotal: {:.3} s for {} frames{}.",
        r.seconds,
        r.frames.len(),
        match (r.base_seconds, r.over_bound) {
            (Some(b), Some(o)) => format!(
                "; the base tracer {b:.3} s for the same frames (speed-up {:.2}×); {o} pixels over the bound",
                b / r.seconds.max(1e-9)
            ),
            _ => String::new(),
        }
    );
    s
}
