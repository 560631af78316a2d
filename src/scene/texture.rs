//! Textures on diffuse colour: procedural checker and stripes, and images
//! (read through `io`, bilinear, repeating).

use glam::{Vec2, Vec3};
use std::path::PathBuf;
use std::sync::Arc;

/// The most texels `Texture::range_over` reads.
pub const MAX_TEXELS: i64 = 1 << 16;

#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// Squares of `a` and `b`, `scale` squares per unit of (u, v).
    Checker { a: Vec3, b: Vec3, scale: Vec2 },
    /// Stripes across u, `scale` pairs per unit.
    Stripes { a: Vec3, b: Vec3, scale: f32 },
    /// Linear RGB texels, rows top to bottom; `scale` repeats per unit.
    /// `path` is as the scene file gave it (relative to the file), kept so
    /// that an edited scene can be written back; the texels are shared, so
    /// copies of a scene are cheap. `range` is the texels' least and
    /// largest value per channel (asked per cell by the error bound).
    Image { path: PathBuf, width: u32, height: u32, texels: Arc<[Vec3]>, scale: Vec2, range: (Vec3, Vec3) },
}

impl Texture {
    /// An image texture.
    pub fn image(path: PathBuf, width: u32, height: u32, texels: Arc<[Vec3]>, scale: Vec2) -> Self {
        let range = texels.iter().fold((Vec3::INFINITY, Vec3::ZERO), |(lo, hi), t| (lo.min(*t), hi.max(*t)));
        Texture::Image { path, width, height, texels, scale, range }
    }

    /// The largest value `eval` can return, per channel (bilinear
    /// filtering stays within the texels).
    pub fn max(&self) -> Vec3 {
        match self {
            Texture::Checker { a, b, .. } | Texture::Stripes { a, b, .. } => a.max(*b),
            Texture::Image { range, .. } => range.1,
        }
    }

    /// The smallest value `eval` can return, per channel.
    pub fn min(&self) -> Vec3 {
        match self {
            Texture::Checker { a, b, .. } | Texture::Stripes { a, b, .. } => a.min(*b),
            Texture::Image { range, .. } => range.0,
        }
    }

    /// The least and largest value `eval` can return over the texture
    /// coordinates in [lo, hi], per channel: exact for the procedural
    /// textures, the texels bilinear filtering reads for images (their
    /// whole range past `MAX_TEXELS`).
    pub fn range_over(&self, lo: Vec2, hi: Vec2) -> (Vec3, Vec3) {
        let whole = (self.min(), self.max());
        // The coordinates come from f32 arithmetic: a point on a square's
        // edge may be on either side of it.
        let slack = |x: f32| 1e-5 * (1.0 + x.abs());
        let (lo, hi) = (lo - Vec2::new(slack(lo.x), slack(lo.y)), hi + Vec2::new(slack(hi.x), slack(hi.y)));
        if !(lo.is_finite() && hi.is_finite()) {
            return whole;
        }
        let one = |v: Vec3| (v, v);
        match self {
            Texture::Checker { a, b, scale } => {
                let (l, h) = ((lo * *scale).floor(), (hi * *scale).floor());
                if l == h { one(if (l.x + l.y).rem_euclid(2.0) < 1.0 { *a } else { *b }) } else { whole }
            }
            Texture::Stripes { a, b, scale } => {
                let (l, h) = ((lo.x * scale).floor(), (hi.x * scale).floor());
                if l == h { one(if l.rem_euclid(2.0) < 1.0 { *a } else { *b }) } else { whole }
            }
            Texture::Image { width, height, texels, scale, .. } => {
                let (w, h) = (*width as i64, *height as i64);
                let (sl, sh) = (lo * *scale, hi * *scale);
                // Unwrapped texel coordinates: `eval` wraps them by whole
                // periods, which picks the same texels.
                let (x0, x1) = ((sl.x * w as f32 - 0.5).floor() as i64, (sh.x * w as f32 - 0.5).floor() as i64 + 1);
                let (y0, y1) = (
                    ((1.0 - sh.y) * h as f32 - 0.5).floor() as i64,
                    ((1.0 - sl.y) * h as f32 - 0.5).floor() as i64 + 1,
                );
                let count = (x1 - x0 + 1).saturating_mul(y1 - y0 + 1);
                if sh.x - sl.x >= 1.0 || sh.y - sl.y >= 1.0 || !(0..=MAX_TEXELS).contains(&count) {
                    return whole;
                }
                let mut r = (Vec3::INFINITY, Vec3::NEG_INFINITY);
                for j in y0..=y1 {
                    for i in x0..=x1 {
                        let t = texels[(j.rem_euclid(h) * w + i.rem_euclid(w)) as usize];
                        r = (r.0.min(t), r.1.max(t));
                    }
                }
                r
            }
        }
    }

    pub fn eval(&self, uv: Vec2) -> Vec3 {
        match self {
            Texture::Checker { a, b, scale } => {
                let q = (uv * *scale).floor();
                if (q.x + q.y).rem_euclid(2.0) < 1.0 { *a } else { *b }
            }
            Texture::Stripes { a, b, scale } => {
                if (uv.x * scale).floor().rem_euclid(2.0) < 1.0 {
                    *a
                } else {
                    *b
                }
            }
            Texture::Image { width, height, texels, scale, .. } => {
                let (w, h) = (*width as usize, *height as usize);
                let s = uv * *scale;
                // v = 0 at the bottom of the picture.
                let x = s.x.rem_euclid(1.0) * w as f32 - 0.5;
                let y = (1.0 - s.y.rem_euclid(1.0)) * h as f32 - 0.5;
                let (x0, y0) = (x.floor(), y.floor());
                let (fx, fy) = (x - x0, y - y0);
                let at = |i: f32, j: f32| {
                    let i = (i as i64).rem_euclid(w as i64) as usize;
                    let j = (j as i64).rem_euclid(h as i64) as usize;
                    texels[j * w + i]
                };
                let top = at(x0, y0).lerp(at(x0 + 1.0, y0), fx);
                let bottom = at(x0, y0 + 1.0).lerp(at(x0 + 1.0, y0 + 1.0), fx);
                top.lerp(bottom, fy)
            }
        }
    }
}
