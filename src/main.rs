//! The `retrace` command line: render scenes, run edit sessions, compare
//! images, benchmark. Everything renders through `retrace::session::Session`.
#![deny(unsafe_code)]

use clap::{Parser, Subcommand};

use retrace::accel::Backend;
use retrace::compare::error_stats;
use retrace::interp::Params;
use retrace::io::{self, WriteOptions};
use retrace::scene::Region;
use retrace::scene::{CameraPath, EditScript, Scene};
use retrace::session::Session;
use retrace::session::path::{self, PathOptions};
use retrace::session::script::{self, ScriptOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

// mimalloc, not glibc's malloc: an edit step frees and allocates many
// small lists (records, tile lists, interpolants) in a heap the first frame
// left large and fragmented, where glibc's free lists were a tenth of a
// step's samples. Museum steps 1-5, medians of interleaved runs: README.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc's options (indices of `mi_option_e`, the same in its v2 and v3
/// headers): arenas committed on demand, freed memory handed back after
/// `purge_ms`. A session's or a path's frames reuse what the last one
/// freed, so they keep it 100 ms, not 10; a single frame has no next one
/// and hands it back after 10 (25 MB less at the museum's interpolated
/// peak). Its defaults held 40 MB more at that peak (README, "Memory").
/// Transparent huge pages are off for its arenas (Cargo.toml).
#[allow(unsafe_code)]
fn tune_allocator(purge_ms: std::ffi::c_long) {
    const ARENA_EAGER_COMMIT: libmimalloc_sys::mi_option_t = 4;
    const PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;
    // SAFETY: plain setters of the allocator's global options.
    unsafe {
        libmimalloc_sys::mi_option_set(ARENA_EAGER_COMMIT, 0);
        libmimalloc_sys::mi_option_set(PURGE_DELAY, purge_ms);
    }
}

/// println! that ends the process quietly when stdout is gone (a closed
/// pipe, as in `retrace compare a b | head -1`) instead of panicking.
macro_rules! say {
    ($($t:tt)*) => {
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(141);
        }
    };
}

#[derive(Parser)]
#[command(name = "retrace", version, about = "Incremental Whitted ray tracing for scene editing")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// What to render and how: shared by `render`, `session` and `bench`.
#[derive(clap::Args)]
struct View {
    /// A TOML or NFF scene (default: the built-in three-sphere scene).
    scene: Option<PathBuf>,
    #[arg(long, default_value_t = Backend::default())]
    backend: Backend,
    /// Image width (default: the scene's camera).
    #[arg(long, allow_negative_numbers = true)]
    width: Option<u32>,
    #[arg(long, allow_negative_numbers = true)]
    height: Option<u32>,
    /// Worker threads (default: all cores; at most 256). The image does not depend on it.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    threads: usize,
}

impl View {
    fn load(&self) -> Res<Scene> {
        Ok(match &self.scene {
            Some(p) => Scene::load(p)?,
            None => Scene::default_scene(),
        })
    }

    /// A session of the view's scene, size, backend and threads, checked.
    fn session(&self, scene: Scene) -> Res<Session> {
        let (w, h) = (self.width.unwrap_or(scene.camera.width), self.height.unwrap_or(scene.camera.height));
        let mut s = Session::new(scene);
        s.set_resolution(w, h)?;
        s.set_threads(self.threads)?;
        s.set_backend(self.backend);
        Ok(s)
    }

    fn scene_path(&self) -> PathBuf {
        self.scene.clone().unwrap_or_else(|| PathBuf::from("<default>/three_spheres.toml"))
    }
}

/// The interpolants' options, shared by `render`, `session` and `bench`.
#[derive(clap::Args, Clone, Copy, Debug)]
struct Cells {
    /// Error bound ε of the interpolants (relative, per channel), in (0, 1).
    #[arg(long, allow_negative_numbers = true)]
    epsilon: Option<f32>,
    /// Build a cell only if at least this many eye rays land in it [default: 12].
    #[arg(long, allow_negative_numbers = true)]
    min_pixels: Option<usize>,
    /// Depth limit of linetree cells, 2 to 10 [default: 9].
    #[arg(long, allow_negative_numbers = true)]
    max_depth: Option<i64>,
    /// Cap the interpolants' memory, in MB: interpolants, linetrees and, during a frame, vertex samples (builds stop when a round passes it).
    #[arg(long, allow_negative_numbers = true)]
    memory_limit: Option<f64>,
}

impl Cells {
    fn given(self) -> bool {
        self.epsilon.is_some() || self.min_pixels.is_some() || self.max_depth.is_some() || self.memory_limit.is_some()
    }

    /// The parameters, checked in one place (`Params::validate`), with the
    /// flag named in the message.
    fn params(self) -> Res<Params> {
        let mut p = Params::new(self.epsilon.unwrap_or(Params::DEFAULT_EPSILON));
        if let Some(d) = self.max_depth {
            p.max_depth = u8::try_from(d)
                .ok()
                .filter(|d| (p.min_depth..=Params::MAX_DEPTH).contains(d))
                .ok_or_else(|| format!("--max-depth must be in {}..={}, got {d}", p.min_depth, Params::MAX_DEPTH))?;
        }
        if let Some(n) = self.min_pixels {
            p.min_pixels = n;
        }
        if let Some(m) = self.memory_limit {
            if !(m > 0.0 && m.is_finite() && m < 1e9) {
                return Err(format!("--memory-limit must be a positive number of MB below 1e9, got {m}").into());
            }
            p.memory_limit = (m * 1e6) as usize;
        }
        // The message names the parameter; the flag has a dash for its underscore.
        p.validate().map_err(|e| format!("--{}", e.0.replacen('_', "-", 1)))?;
        Ok(p)
    }
}

/// One frame's outputs: `render` without `--camera-path`.
#[derive(clap::Args)]
struct Still {
    /// Output image; the extension picks the format (.exr .hdr .tif: linear float; .png .jpg:
    /// sRGB 8-bit) [default: out/render.png].
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write statistics as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Exposure for 8-bit output (default: the scene's).
    #[arg(long, allow_negative_numbers = true)]
    exposure: Option<f32>,
    /// EXR with 16-bit half floats.
    #[arg(long)]
    half: bool,
    /// Write the error-coded image (blue interpolated, green silhouette, yellow ray tree or
    /// shaft, magenta non-linear, light grey cheaper to trace, grey never).
    #[arg(long)]
    error_image: Option<PathBuf>,
    /// Render only pixels x0..x1 by y0..y1 of the frame, as an EXR tile that keeps its place
    /// (`retrace merge` or oiiotool put tiles together).
    #[arg(long)]
    region: Option<String>,
}

impl Still {
    fn given(&self) -> bool {
        self.output.is_some()
            || self.stats.is_some()
            || self.error_image.is_some()
            || self.half
            || self.exposure.is_some()
            || self.region.is_some()
    }
}

/// An animation: `render --camera-path`.
#[derive(clap::Args)]
struct PathArgs {
    /// Render the frames of a camera path (TOML: keyframes or frames) into --out-dir.
    #[arg(long)]
    camera_path: Option<PathBuf>,
    /// Folder of the path's frames (frame-NNNN.EXT) and report [default: out/path].
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Only frames A to B-1 of the path (numbered from 0), equal to those of the whole path.
    #[arg(long)]
    frames: Option<String>,
    /// With --interpolate: start the interpolants afresh every N frames (0: never); ranges that
    /// begin on a multiple of N render no frame before them.
    #[arg(long, default_value_t = 0)]
    reuse_span: usize,
    /// Also render each frame with the base tracer, for time and error.
    #[arg(long)]
    baseline: bool,
    /// Extension of the path's frames.
    #[arg(long, default_value = "exr")]
    format: String,
    /// Read and check the scene and path, print the frame count, render nothing.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (TOML or NFF; the built-in three-sphere scene if none).
    Render {
        #[command(flatten)]
        view: View,
        #[command(flatten)]
        still: Still,
        /// Interpolate radiance where the error predicate allows (radiance interpolants).
        #[arg(long)]
        interpolate: bool,
        #[command(flatten)]
        cells: Cells,
        #[command(flatten)]
        path: PathArgs,
    },
    /// Put tiles rendered with --region (EXR, each knowing its place) together into one frame.
    Merge {
        /// The tiles: together they must cover the frame, each pixel once.
        #[arg(required = true)]
        tiles: Vec<PathBuf>,
        /// The frame; the extension picks the format.
        #[arg(short, long)]
        output: PathBuf,
        /// Exposure for 8-bit output.
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        exposure: f32,
        /// EXR with 16-bit half floats.
        #[arg(long)]
        half: bool,
    },
    /// Run an edit session: render the scene, then apply each step of an edit script and
    /// render again, reusing what the edits left; frames, error-coded images and reports go to
    /// the output folder.
    Session {
        #[command(flatten)]
        view: View,
        /// The edit script (TOML: [[steps]] with delete, insert, move, material, light, camera).
        #[arg(long)]
        edits: PathBuf,
        #[arg(long, default_value = "out/session")]
        out_dir: PathBuf,
        /// Write each step's edited scene (step-NN.toml), which `retrace render` takes.
        #[arg(long)]
        save_scenes: bool,
        /// Skip the base tracer's frame of each step (no speed-up or error figures).
        #[arg(long)]
        no_baseline: bool,
        /// Trace every frame: no radiance interpolants.
        #[arg(long)]
        no_interpolate: bool,
        /// Extension of the frames.
        #[arg(long, default_value = "exr")]
        format: String,
        #[command(flatten)]
        cells: Cells,
    },
    /// Compare two images: per-pixel error statistics; non-zero exit over a bound.
    Compare {
        a: PathBuf,
        b: PathBuf,
        /// Pixels whose largest channel difference exceeds this are counted.
        #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
        epsilon: f32,
        /// Fail (exit 1) if the largest error exceeds this.
        #[arg(long, allow_negative_numbers = true)]
        max_error: Option<f32>,
        /// Fail (exit 1) if more than this fraction of pixels is over epsilon.
        #[arg(long, allow_negative_numbers = true)]
        max_fraction: Option<f64>,
    },
    /// Time against error: the base frame and interpolated frames per ε, in one run;
    /// writes bench.csv and bench.svg.
    Bench {
        #[command(flatten)]
        view: View,
        /// Comma-separated error bounds.
        #[arg(long, value_delimiter = ',', default_values_t = vec![0.01f32, 0.02, 0.05, 0.1, 0.2], allow_negative_numbers = true)]
        epsilons: Vec<f32>,
        #[arg(long, default_value = "out/bench")]
        out_dir: PathBuf,
        #[command(flatten)]
        cells: Cells,
    },
    /// Print the compiler flags that link a C program against libretrace.a.
    LinkFlags {
        /// Print a pkg-config file (retrace.pc) instead.
        #[arg(long)]
        pc: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let single = matches!(&cli.command, Command::Render { path, .. } if path.camera_path.is_none());
    tune_allocator(if single { 10 } else { 100 });
    let result = match cli.command {
        Command::Render { view, still, interpolate, cells, path } => match path.camera_path.clone() {
            Some(_) if still.given() => Err("--camera-path writes frames to --out-dir: -o, --stats, --error-image, --half, --exposure and --region do not go with it".into()),
            Some(p) => cmd_path(&view, &p, &path, interpolate, cells),
            None if path.out_dir.is_some() || path.frames.is_some() || path.baseline || path.reuse_span > 0 || path.dry_run => {
                Err("--out-dir, --frames, --reuse-span, --baseline and --dry-run need --camera-path".into())
            }
            None => cmd_render(&view, &still, interpolate, cells),
        },
        Command::Merge { tiles, output, exposure, half } => cmd_merge(&tiles, &output, exposure, half),
        Command::Session { view, edits, out_dir, save_scenes, no_baseline, no_interpolate, format, cells } => {
            let opts = ScriptOptions { out_dir, save_scenes, baseline: !no_baseline, format, progress: true };
            cmd_session(&view, &edits, opts, !no_interpolate, cells)
        }
        Command::Compare { a, b, epsilon, max_error, max_fraction } => {
            cmd_compare(&a, &b, epsilon, max_error, max_fraction)
        }
        Command::Bench { view, epsilons, out_dir, cells } => cmd_bench(&view, &epsilons, &out_dir, cells),
        Command::LinkFlags { pc } => cmd_link_flags(pc),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("retrace: {e}");
            ExitCode::from(2)
        }
    }
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Creates the folder an output goes to, and refuses a folder as output.
fn ensure_parent(path: &Path) -> Res<()> {
    if path.is_dir() {
        return Err(format!("{} is a directory, not an image file", path.display()).into());
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    Ok(())
}

fn cmd_render(view: &View, still: &Still, interpolate: bool, cells: Cells) -> Res<ExitCode> {
    let default = PathBuf::from("out/render.png");
    let output = still.output.as_deref().unwrap_or(&default);
    let (stats_path, exposure, half, error_image) =
        (still.stats.as_deref(), still.exposure, still.half, still.error_image.as_deref());
    if still.region.is_some() && !output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        return Err(format!(
            "--region writes an EXR tile (it keeps the tile's place in the frame): {} is not .exr",
            output.display()
        )
        .into());
    }
    if exposure.is_some_and(|e| !(e > 0.0 && e.is_finite())) {
        return Err("--exposure must be a positive number".into());
    }
    if !interpolate && (error_image.is_some() || cells.given()) {
        return Err("--error-image, --epsilon, --memory-limit, --min-pixels and --max-depth need --interpolate".into());
    }
    // Bad options fail before the render, and so does an output that
    // cannot be written.
    let params = cells.params()?;
    ensure_parent(output)?;
    if let Some(p) = error_image {
        ensure_parent(p)?;
    }
    let scene = view.load()?;
    let mut session = view.session(scene)?;
    session.set_params(params)?;
    session.set_interpolate(interpolate);
    if let Some(text) = &still.region {
        let (w, h) = session.resolution();
        session.set_region(Some(Region::parse(text, w, h)?))?;
    }
    let build_start = std::time::Instant::now();
    session.accel()?;
    let build_seconds = build_start.elapsed().as_secs_f64();
    let r = session.render()?;
    let (w, h) = (r.frame.width, r.frame.height);
    if let (Some(p), Some(classes)) = (error_image, &r.classes) {
        let coded: Vec<_> = classes.iter().map(|c| c.color()).collect();
        io::write_rgb(p, w, h, &coded, WriteOptions::default())?;
        say!("wrote {}", p.display());
    }
    if let Some(s) = &r.interp {
        say!(
            "interpolated {:.1}% of pixels with {} interpolants (epsilon {})",
            100.0 * s.interpolated_fraction,
            s.interpolants,
            s.epsilon
        );
    }
    let scene = session.scene();
    let wopts = WriteOptions { exposure: exposure.unwrap_or(scene.settings.exposure), half, window: session.window() };
    io::write_rgb(output, w, h, &r.frame.rgb, wopts)?;
    say!(
        "wrote {} ({w}×{h}, {} primitives, {}, {:.3} s render + {:.3} s build)",
        output.display(),
        scene.primitive_count(),
        session.backend(),
        r.stats.seconds,
        build_seconds
    );
    if let Some(p) = stats_path {
        ensure_parent(p)?;
        let threads = session.threads();
        let mut json = serde_json::json!({
            "scene": scene.source.display().to_string(),
            "width": w,
            "height": h,
            "region": session.region().map(|r| [r.x0, r.y0, r.x1, r.y1]),
            "seconds": r.stats.seconds,
            "build_seconds": build_seconds,
            "primitives": scene.primitive_count(),
            "objects": scene.object_count(),
            "rays": r.stats.rays,
            "backend": session.backend().to_string(),
            "threads": if threads == 0 { rayon::current_num_threads() } else { threads },
            "image_library": io::library(),
        });
        if let Some(s) = &r.interp {
            let extra = serde_json::json!({
                "epsilon": s.epsilon,
                "interpolated_fraction": s.interpolated_fraction,
                "interpolated_proven": s.interpolated_proven,
                "cells_proven": s.cells_proven,
                "interpolated_partial": s.interpolated_partial,
                "cells_partial": s.cells_partial,
                "cells_shadow_listed": s.cells_shadow_listed,
                "interpolants": s.interpolants,
                "memory_bytes": {"interpolants": s.interpolant_bytes, "linetrees": s.linetree_bytes, "samples": s.sample_bytes},
                "pixels_by_class": s.classes,
                "failed_cells": s.failures,
                "cells_built": s.cells_built,
                "capped": s.capped,
                "evicted": s.evicted,
                "sample_rays": s.sample_rays,
                "seconds_by_phase": s.seconds,
            });
            if let (Some(o), Some(e)) = (json.as_object_mut(), extra.as_object()) {
                o.extend(e.clone());
            }
        }
        std::fs::write(p, serde_json::to_string_pretty(&json)? + "\n")
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        say!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_path(view: &View, file: &Path, args: &PathArgs, interpolate: bool, cells: Cells) -> Res<ExitCode> {
    if !interpolate && (cells.given() || args.reuse_span > 0) {
        return Err("--epsilon, --memory-limit, --min-pixels, --max-depth and --reuse-span need --interpolate".into());
    }
    let params = cells.params()?;
    let scene = view.load()?;
    // The whole path is read and checked before any frame is rendered.
    let path = CameraPath::load(file, &scene)?;
    let frames = match &args.frames {
        Some(r) => retrace::scene::parse_range(r, path.len())?,
        None => 0..path.len(),
    };
    if args.dry_run {
        // The count alone on stdout, for scripts (scripts/slurm/submit.sh).
        say!("{}", path.len());
        return Ok(ExitCode::SUCCESS);
    }
    let mut session = view.session(scene)?;
    session.set_params(params)?;
    session.set_interpolate(interpolate);
    let out_dir = args.out_dir.clone().unwrap_or_else(|| PathBuf::from("out/path"));
    let opts = PathOptions {
        out_dir: out_dir.clone(),
        format: args.format.clone(),
        frames,
        span: args.reuse_span,
        baseline: args.baseline,
        progress: true,
    };
    let r = path::run(&mut session, &view.scene_path(), &path, &opts).map_err(|e| e.to_string())?;
    say!(
        "{} frames in {:.3} s{}",
        r.frames.len(),
        r.seconds,
        match (r.base_seconds, r.over_bound) {
            (Some(b), Some(o)) => format!(" (base tracer {b:.3} s, {o} pixels over the bound)"),
            _ => String::new(),
        }
    );
    say!("wrote {} and {}", out_dir.join("report.md").display(), out_dir.join("report.json").display());
    Ok(ExitCode::SUCCESS)
}

fn cmd_merge(tiles: &[PathBuf], output: &Path, exposure: f32, half: bool) -> Res<ExitCode> {
    if !(exposure > 0.0 && exposure.is_finite()) {
        return Err("--exposure must be a positive number".into());
    }
    ensure_parent(output)?;
    let (w, h, rgb) = io::merge_tiles(tiles)?;
    io::write_rgb(output, w, h, &rgb, WriteOptions { exposure, half, window: None })?;
    say!("wrote {} ({w}×{h}, from {} tiles)", output.display(), tiles.len());
    Ok(ExitCode::SUCCESS)
}

fn cmd_session(view: &View, edits: &Path, opts: ScriptOptions, interpolate: bool, cells: Cells) -> Res<ExitCode> {
    if !interpolate && cells.given() {
        return Err("--epsilon, --memory-limit, --min-pixels and --max-depth do not go with --no-interpolate".into());
    }
    let params = cells.params()?;
    let mut scene = view.load()?;
    // The whole script is read and tried on a copy of the scene before any
    // frame is rendered: a bad step stops the run before it starts.
    let script = EditScript::load(edits, &mut scene)?;
    let mut trial = scene.clone();
    for i in 0..script.steps.len() {
        script.apply(i, &mut trial)?;
    }
    let mut session = view.session(scene)?;
    session.set_params(params)?;
    session.set_interpolate(interpolate);
    session.set_editable(true)?;
    let out_dir = opts.out_dir.clone();
    match script::run(&mut session, &view.scene_path(), &script, &opts) {
        Ok(steps) => {
            for s in &steps {
                say!(
                    "step {:2}: {:.3} s{}{}",
                    s.step,
                    s.render_seconds + s.identify_seconds + s.accel_seconds,
                    s.base_seconds.map_or(String::new(), |b| format!(" (base {b:.3} s)")),
                    if s.step == 0 { String::new() } else { format!(" — {}", s.edits) }
                );
            }
            say!("wrote {} and {}", out_dir.join("report.md").display(), out_dir.join("report.json").display());
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            Err(format!("{} (after {} steps; their files are in {})", e.error, e.done.len(), out_dir.display()).into())
        }
    }
}

fn cmd_compare(a: &Path, b: &Path, epsilon: f32, max_error: Option<f32>, max_fraction: Option<f64>) -> Res<ExitCode> {
    if !(epsilon >= 0.0 && epsilon.is_finite()) {
        return Err("--epsilon must be a non-negative number".into());
    }
    if max_error.is_some_and(|m| !(m >= 0.0 && m.is_finite())) {
        return Err("--max-error must be a non-negative number".into());
    }
    if max_fraction.is_some_and(|m| !(0.0..=1.0).contains(&m)) {
        return Err("--max-fraction must be in [0, 1]".into());
    }
    let (ia, ib) = (io::read_image(a)?, io::read_image(b)?);
    if (ia.width, ia.height) != (ib.width, ib.height) {
        return Err(format!(
            "sizes differ: {} is {}×{}, {} is {}×{}",
            a.display(),
            ia.width,
            ia.height,
            b.display(),
            ib.width,
            ib.height
        )
        .into());
    }
    let s = error_stats(&ia.rgb(), &ib.rgb(), epsilon);
    say!("pixels      {}", s.pixels);
    say!("max         {:.6}", s.max);
    say!("mean        {:.6}", s.mean);
    say!("p99.9       {:.6}", s.p999);
    say!("psnr        {:.2} dB", s.psnr);
    say!("over        {} ({:.4}% of pixels > {epsilon})", s.over, 100.0 * s.fraction_over);
    say!("non-finite  {}", s.non_finite);
    let mut ok = true;
    // A NaN maximum (NaN pixels) fails any bound.
    if let Some(m) = max_error.filter(|&m| s.max.is_nan() || s.max > m) {
        eprintln!("retrace: max error {:.6} exceeds {m}", s.max);
        ok = false;
    }
    if let Some(f) = max_fraction.filter(|&f| s.fraction_over > f) {
        eprintln!("retrace: {:.4}% of pixels over {epsilon} exceeds {:.4}%", 100.0 * s.fraction_over, 100.0 * f);
        ok = false;
    }
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// The static library sits beside this binary (target/debug or target/release).
fn cmd_link_flags(pc: bool) -> Res<ExitCode> {
    let exe = std::env::current_exe()?;
    let dir = exe.parent().ok_or("cannot locate the retrace binary")?;
    let include = Path::new(env!("CARGO_MANIFEST_DIR")).join("ffi");
    if pc {
        say!("libdir={}\nincludedir={}\n", dir.display(), include.display());
        say!("Name: retrace\nDescription: {}\nVersion: {}", env!("CARGO_PKG_DESCRIPTION"), env!("CARGO_PKG_VERSION"));
        say!("Cflags: -I${{includedir}}\nLibs: ${{libdir}}/libretrace.a {}", retrace::capi::LINK_LIBS);
        return Ok(ExitCode::SUCCESS);
    }
    say!("-I{} {} {}", include.display(), dir.join("libretrace.a").display(), retrace::capi::LINK_LIBS);
    Ok(ExitCode::SUCCESS)
}

fn cmd_bench(view: &View, epsilons: &[f32], out_dir: &Path, cells: Cells) -> Res<ExitCode> {
    if cells.epsilon.is_some() {
        return Err("bench takes its error bounds from --epsilons".into());
    }
    if let Some(e) = epsilons.iter().find(|e| !(**e > 0.0 && **e < 1.0)) {
        return Err(format!("--epsilons: {e} is not in (0, 1)").into());
    }
    let params = cells.params()?;
    let scene = view.load()?;
    let probe = view.session(scene.clone())?;
    let (w, h) = probe.resolution();
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let setup = retrace::bench::Setup { scene, backend: view.backend, width: w, height: h, threads: view.threads };
    let rows = retrace::bench::run(&setup, epsilons, params)?;
    let csv = retrace::bench::csv(&rows);
    say!("{}", csv.trim_end());
    let csv_path = out_dir.join("bench.csv");
    std::fs::write(&csv_path, &csv).map_err(|e| format!("cannot write {}: {e}", csv_path.display()))?;
    let svg = out_dir.join("bench.svg");
    let title = format!("{} {w}×{h}, {}", setup.scene.source.display(), view.backend);
    retrace::bench::plot(&rows, &svg, &title).map_err(|e| format!("cannot plot {}: {e}", svg.display()))?;
    say!("wrote {} and {}", csv_path.display(), svg.display());
    Ok(ExitCode::SUCCESS)
}
