//! Image error: per pixel the largest channel difference, summarised as
//! max, mean, 99.9th percentile, PSNR and the fraction of pixels over ε.
//! A pixel that is not finite in either image is never right: its error
//! is infinite.

use glam::Vec3;

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ErrorStats {
    pub pixels: usize,
    pub max: f32,
    pub mean: f32,
    pub p999: f32,
    /// Against a peak of 1.
    pub psnr: f64,
    pub epsilon: f32,
    pub over: usize,
    pub fraction_over: f64,
    /// Pixels not finite in either image.
    pub non_finite: usize,
}

/// Per-pixel errors of b against a.
pub fn pixel_errors(a: &[Vec3], b: &[Vec3]) -> Vec<f32> {
    a.iter()
        .zip(b)
        .map(|(x, y)| if x.is_finite() && y.is_finite() { (*x - *y).abs().max_element() } else { f32::INFINITY })
        .collect()
}

pub fn error_stats(a: &[Vec3], b: &[Vec3], epsilon: f32) -> ErrorStats {
    assert_eq!(a.len(), b.len(), "images of equal size");
    let errs = pixel_errors(a, b);
    let n = errs.len().max(1);
    let max = errs.iter().copied().fold(0.0, f32::max);
    let mean = (errs.iter().map(|&e| e as f64).sum::<f64>() / n as f64) as f32;
    let mut sorted = errs.clone();
    sorted.sort_by(f32::total_cmp);
    let p999 = sorted.get(((sorted.len() as f64 * 0.999).ceil() as usize).saturating_sub(1)).copied().unwrap_or(0.0);
    let mse: f64 = a
        .iter()
        .zip(b)
        .map(
            |(x, y)| {
                if x.is_finite() && y.is_finite() { (*x - *y).length_squared() as f64 / 3.0 } else { f64::INFINITY }
            },
        )
        .sum::<f64>()
        / n as f64;
    let non_finite = errs.iter().filter(|e| e.is_infinite()).count();
    let psnr = if mse == 0.0 { f64::INFINITY } else { -10.0 * mse.log10() };
    let over = errs.iter().filter(|&&e| e > epsilon).count();
    ErrorStats {
        pixels: errs.len(),
        max,
        mean,
        p999,
        psnr,
        epsilon,
        over,
        fraction_over: over as f64 / n as f64,
        non_finite,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_have_zero_error() {
        let a = vec![Vec3::new(0.1, 0.2, 0.3); 100];
        let s = error_stats(&a, &a, 1e-3);
        assert_eq!((s.max, s.mean, s.over), (0.0, 0.0, 0));
        assert!(s.psnr.is_infinite());
    }

    #[test]
    fn statistics_of_a_known_difference() {
        let a = vec![Vec3::ZERO; 1000];
        let mut b = a.clone();
        b[7] = Vec3::new(0.0, 0.5, 0.1);
        b[8] = Vec3::splat(0.01);
        let s = error_stats(&a, &b, 0.05);
        assert_eq!(s.max, 0.5);
        assert_eq!(s.over, 1);
        assert!((s.mean - 0.51 / 1000.0).abs() < 1e-6);
        assert_eq!(s.p999, 0.01);
    }

    #[test]
    fn a_pixel_not_finite_is_never_right() {
        let mut a = vec![Vec3::splat(0.5); 10];
        a[3] = Vec3::new(f32::NAN, 0.0, 0.0);
        a[4].y = f32::INFINITY;
        let s = error_stats(&a, &a, 1.0);
        assert_eq!((s.non_finite, s.over), (2, 2));
        assert!(s.max.is_infinite() && s.psnr == f64::NEG_INFINITY, "{s:?}");
    }
}
