//! The `retrace` command line: render scenes, compare images.
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use retrace::accel::{self, Backend};
use retrace::compare::error_stats;
use retrace::interp::{Interpolator, Params};
use retrace::io::{self, WriteOptions};
use retrace::render::{self, RenderOptions};
use retrace::scene::Scene;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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

/// What to render and how: shared by `render` and `bench`.
#[derive(clap::Args)]
struct View {
    /// A TOML or NFF scene (default: the built-in three-sphere scene).
    scene: Option<PathBuf>,
    #[arg(long, default_value_t = Backend::Embree)]
    backend: Backend,
    /// Image width (default: the scene's camera).
    #[arg(long)]
    width: Option<u32>,
    #[arg(long)]
    height: Option<u32>,
    /// Worker threads (default: all cores). The image does not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

impl View {
    /// The scene and the image size, validated.
    fn load(&self) -> Res<(Scene, u32, u32)> {
        let scene = match &self.scene {
            Some(p) => Scene::load(p)?,
            None => Scene::default_scene(),
        };
        let (w, h) = (self.width.unwrap_or(scene.camera.width), self.height.unwrap_or(scene.camera.height));
        if w == 0 || h == 0 || w > 16384 || h > 16384 {
            return Err(format!("image size {w}×{h} out of range (1..=16384)").into());
        }
        Ok((scene, w, h))
    }
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (TOML or NFF; the built-in three-sphere scene if none).
    Render {
        #[command(flatten)]
        view: View,
        /// Output image; the extension picks the format (.exr .hdr .tif: linear float; .png .jpg: sRGB 8-bit).
        #[arg(short, long, default_value = "out/render.png")]
        output: PathBuf,
        /// Write statistics as JSON.
        #[arg(long)]
        stats: Option<PathBuf>,
        /// Exposure for 8-bit output (default: the scene's).
        #[arg(long)]
        exposure: Option<f32>,
        /// EXR with 16-bit half floats.
        #[arg(long)]
        half: bool,
        /// Interpolate radiance where the error predicate allows (radiance interpolants).
        #[arg(long)]
        interpolate: bool,
        /// Error bound ε of the interpolants (relative, per channel).
        #[arg(long, default_value_t = retrace::interp::Params::DEFAULT_EPSILON)]
        epsilon: f32,
        /// Write the error-coded image (blue interpolated, green silhouette, yellow ray tree or
        /// shaft, magenta non-linear, light grey cheaper to trace, grey never).
        #[arg(long)]
        error_image: Option<PathBuf>,
        /// Cap the interpolants' memory, in MB.
        #[arg(long)]
        memory_limit: Option<f64>,
        #[command(flatten)]
        cells: Cells,
    },
    /// Compare two images: per-pixel error statistics; non-zero exit over a bound.
    Compare {
        a: PathBuf,
        b: PathBuf,
        /// Pixels whose largest channel difference exceeds this are counted.
        #[arg(long, default_value_t = 1e-3)]
        epsilon: f32,
        /// Fail (exit 1) if the largest error exceeds this.
        #[arg(long)]
        max_error: Option<f32>,
        /// Fail (exit 1) if more than this fraction of pixels is over epsilon.
        #[arg(long)]
        max_fraction: Option<f64>,
    },
    /// Time against error: the base frame and interpolated frames per ε, in one run;
    /// writes bench.csv and bench.svg.
    Bench {
        #[command(flatten)]
        view: View,
        /// Comma-separated error bounds.
        #[arg(long, value_delimiter = ',', default_values_t = vec![0.01f32, 0.02, 0.05, 0.1, 0.2])]
        epsilons: Vec<f32>,
        #[arg(long, default_value = "out/bench")]
        out_dir: PathBuf,
        #[command(flatten)]
        cells: Cells,
    },
    /// Print the compiler flags that link a C program against libretrace.a.
    LinkFlags,
}

/// How far linetrees subdivide and which cells are worth building.
#[derive(clap::Args, Clone, Copy, Debug)]
struct Cells {
    /// Build a cell only if at least this many eye rays land in it [default: 12].
    #[arg(long)]
    min_pixels: Option<usize>,
    /// Depth limit of linetree cells, 2 to 10 [default: 9].
    #[arg(long)]
    max_depth: Option<u8>,
}

impl Cells {
    fn given(self) -> bool {
        self.min_pixels.is_some() || self.max_depth.is_some()
    }

    fn params(self, epsilon: f32) -> Res<Params> {
        let mut p = Params::new(epsilon);
        let (lo, hi) = (p.min_depth, Params::MAX_DEPTH);
        if let Some(d) = self.max_depth {
            if !(lo..=hi).contains(&d) {
                return Err(format!("--max-depth must be in {lo}..={hi}, got {d}").into());
            }
            p.max_depth = d;
        }
        if let Some(n) = self.min_pixels {
            if n == 0 {
                return Err("--min-pixels must be at least 1".into());
            }
            p.min_pixels = n;
        }
        Ok(p)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render {
            view,
            output,
            stats,
            exposure,
            half,
            interpolate,
            epsilon,
            error_image,
            memory_limit,
            cells,
        } => {
            let interp = Interp { enabled: interpolate, epsilon, error_image, memory_limit, cells };
            cmd_render(&view, &output, stats.as_deref(), exposure, half, interp)
        }
        Command::Compare { a, b, epsilon, max_error, max_fraction } => {
            cmd_compare(&a, &b, epsilon, max_error, max_fraction)
        }
        Command::Bench { view, epsilons, out_dir, cells } => cmd_bench(&view, &epsilons, &out_dir, cells),
        Command::LinkFlags => cmd_link_flags(),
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

fn ensure_parent(path: &Path) -> Res<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    Ok(())
}

struct Interp {
    enabled: bool,
    epsilon: f32,
    error_image: Option<PathBuf>,
    memory_limit: Option<f64>,
    cells: Cells,
}

fn cmd_render(
    view: &View,
    output: &Path,
    stats_path: Option<&Path>,
    exposure: Option<f32>,
    half: bool,
    interp: Interp,
) -> Res<ExitCode> {
    let (scene, w, h) = view.load()?;
    let (backend, threads) = (view.backend, view.threads);
    if exposure.is_some_and(|e| !(e > 0.0 && e.is_finite())) {
        return Err("--exposure must be a positive number".into());
    }
    if !(interp.epsilon > 0.0 && interp.epsilon < 1.0) {
        return Err(format!("--epsilon must be in (0, 1), got {}", interp.epsilon).into());
    }
    if interp.memory_limit.is_some_and(|m| !(m > 0.0 && m.is_finite())) {
        return Err("--memory-limit must be a positive number of MB".into());
    }
    if !interp.enabled && (interp.error_image.is_some() || interp.memory_limit.is_some() || interp.cells.given()) {
        return Err("--error-image, --memory-limit, --min-pixels and --max-depth need --interpolate".into());
    }
    // Bad cell options fail before the render, not after.
    interp.cells.params(interp.epsilon)?;
    // Check the output before spending time on the render.
    ensure_parent(output)?;
    let build_start = std::time::Instant::now();
    let accel = accel::build(&scene, backend)?;
    let build_seconds = build_start.elapsed().as_secs_f64();
    let mut interp_stats = None;
    let (frame, stats) = if interp.enabled {
        let mut params = interp.cells.params(interp.epsilon)?;
        params.memory_limit = interp.memory_limit.map_or(0, |m| (m * 1e6) as usize);
        let mut ip = Interpolator::new(&scene, params);
        let (frame, stats, istats, classes) = ip.render(&scene, accel.as_ref(), w, h, threads);
        if let Some(p) = &interp.error_image {
            ensure_parent(p)?;
            let coded: Vec<_> = classes.iter().map(|c| c.color()).collect();
            io::write_rgb(p, w, h, &coded, WriteOptions::default())?;
            say!("wrote {}", p.display());
        }
        say!(
            "interpolated {:.1}% of pixels with {} interpolants (epsilon {})",
            100.0 * istats.interpolated_fraction,
            istats.interpolants,
            interp.epsilon
        );
        interp_stats = Some(istats);
        (frame, stats)
    } else {
        render::render(&scene, accel.as_ref(), &RenderOptions { width: w, height: h, threads, progress: true })
    };
    let wopts = WriteOptions { exposure: exposure.unwrap_or(scene.settings.exposure), half };
    io::write_rgb(output, w, h, &frame.rgb, wopts)?;
    say!(
        "wrote {} ({w}×{h}, {} primitives, {backend}, {:.3} s render + {:.3} s build)",
        output.display(),
        scene.primitive_count(),
        stats.seconds,
        build_seconds
    );
    if let Some(p) = stats_path {
        ensure_parent(p)?;
        let mut json = serde_json::json!({
            "scene": scene.source.display().to_string(),
            "width": w,
            "height": h,
            "seconds": stats.seconds,
            "build_seconds": build_seconds,
            "primitives": scene.primitive_count(),
            "objects": scene.objects.len(),
            "rays": stats.rays,
            "backend": backend.to_string(),
            "threads": if threads == 0 { rayon::current_num_threads() } else { threads },
            "image_library": io::library(),
        });
        if let Some(s) = &interp_stats {
            let extra = serde_json::json!({
                "epsilon": s.epsilon,
                "interpolated_fraction": s.interpolated_fraction,
                "interpolated_proven": s.interpolated_proven,
                "cells_proven": s.cells_proven,
                "interpolants": s.interpolants,
                "memory_bytes": {"interpolants": s.interpolant_bytes, "linetrees": s.linetree_bytes, "samples": s.sample_bytes},
                "pixels_by_class": s.classes,
                "failed_cells": s.failures,
                "cells_built": s.cells_built,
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

fn cmd_compare(a: &Path, b: &Path, epsilon: f32, max_error: Option<f32>, max_fraction: Option<f64>) -> Res<ExitCode> {
    if epsilon.is_nan() || epsilon < 0.0 {
        return Err("--epsilon must be a non-negative number".into());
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
    let mut ok = true;
    if let Some(m) = max_error.filter(|&m| s.max > m) {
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
fn cmd_link_flags() -> Res<ExitCode> {
    let exe = std::env::current_exe()?;
    let dir = exe.parent().ok_or("cannot locate the retrace binary")?;
    let include = Path::new(env!("CARGO_MANIFEST_DIR")).join("ffi");
    say!("-I{} {} {}", include.display(), dir.join("libretrace.a").display(), retrace::capi::LINK_LIBS);
    Ok(ExitCode::SUCCESS)
}

fn cmd_bench(view: &View, epsilons: &[f32], out_dir: &Path, cells: Cells) -> Res<ExitCode> {
    if let Some(e) = epsilons.iter().find(|e| !(**e > 0.0 && **e < 1.0)) {
        return Err(format!("--epsilons: {e} is not in (0, 1)").into());
    }
    let params = cells.params(Params::DEFAULT_EPSILON)?;
    let (scene, w, h) = view.load()?;
    let (backend, threads) = (view.backend, view.threads);
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let accel = accel::build(&scene, backend)?;
    let rows = retrace::bench::run(&scene, accel.as_ref(), epsilons, w, h, threads, params);
    let csv = retrace::bench::csv(&rows);
    say!("{}", csv.trim_end());
    let csv_path = out_dir.join("bench.csv");
    std::fs::write(&csv_path, &csv).map_err(|e| format!("cannot write {}: {e}", csv_path.display()))?;
    let svg = out_dir.join("bench.svg");
    let title = format!("{} {w}×{h}, {backend}", scene.source.display());
    retrace::bench::plot(&rows, &svg, &title).map_err(|e| format!("cannot plot {}: {e}", svg.display()))?;
    say!("wrote {} and {}", csv_path.display(), svg.display());
    Ok(ExitCode::SUCCESS)
}
