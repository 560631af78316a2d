//! Time against error (`retrace bench`): the base frame and, per ε, an
//! interpolated first frame and a second frame of the same view (every
//! interpolant reused), side by side in one run; speed-ups as ratios to the
//! base frame, errors measured against it.

use crate::accel::Accel;
use crate::compare::error_stats;
use crate::interp::{Interpolator, Params};
use crate::render::{RenderOptions, render};
use crate::scene::Scene;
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
    pub max_error: f32,
    pub mean_error: f32,
    pub p999_error: f32,
    /// Pixels whose error exceeds ε·max(L, τ), the guarantee's own bound.
    pub fraction_over_bound: f64,
    pub interpolated_fraction: f64,
    pub interpolants: usize,
    pub memory_bytes: usize,
}

pub fn run(
    scene: &Scene,
    accel: &dyn Accel,
    epsilons: &[f32],
    w: u32,
    h: u32,
    threads: usize,
    params: Params,
) -> Vec<Row> {
    let opts = RenderOptions { width: w, height: h, threads, progress: false };
    // Warm up once, then time the base frame.
    let _ = render(scene, accel, &opts);
    let (base, bs) = render(scene, accel, &opts);
    epsilons
        .iter()
        .map(|&eps| {
            let params = Params { epsilon: eps, ..params };
            let mut ip = Interpolator::new(scene, params);
            let (frame, fs, st, _) = ip.render(scene, accel, w, h, threads);
            let (_, rs, _, _) = ip.render(scene, accel, w, h, threads);
            let e = error_stats(&base.rgb, &frame.rgb, eps);
            let tau = ip.params.tau;
            let over = base
                .rgb
                .iter()
                .zip(&frame.rgb)
                .filter(|(b, f)| (**f - **b).abs().cmpgt(b.max(glam::Vec3::splat(tau)) * eps).any())
                .count();
            let (mi, mn, ms) = ip.memory();
            Row {
                epsilon: eps,
                base_seconds: bs.seconds,
                first_seconds: fs.seconds,
                reuse_seconds: rs.seconds,
                speedup_first: bs.seconds / fs.seconds,
                speedup_reuse: bs.seconds / rs.seconds,
                max_error: e.max,
                mean_error: e.mean,
                p999_error: e.p999,
                fraction_over_bound: over as f64 / base.rgb.len() as f64,
                interpolated_fraction: st.interpolated_fraction,
                interpolants: st.interpolants,
                memory_bytes: mi + mn + ms,
            }
        })
        .collect()
}

pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "epsilon,base_s,first_s,reuse_s,speedup_first,speedup_reuse,max_error,mean_error,p999_error,fraction_over_bound,interpolated_fraction,interpolants,memory_bytes\n",
    );
    for r in rows {
        writeln!(
            s,
            "{},{:.4},{:.4},{:.4},{:.3},{:.3},{:.5},{:.6},{:.5},{:.6},{:.4},{},{}",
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
            r.memory_bytes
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
    let xmax = rows.iter().map(|r| r.p999_error as f64).fold(1e-4, f64::max) * 1.2;
    let ymax = rows.iter().map(|r| r.speedup_reuse.max(r.speedup_first)).fold(1.0, f64::max) * 1.2;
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
    for (label, color, f) in [
        ("first frame", RED, (|r: &Row| r.speedup_first) as fn(&Row) -> f64),
        ("same view again", BLUE, |r: &Row| r.speedup_reuse),
    ] {
        let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.p999_error as f64, f(r))).collect();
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
