//! Ward's isotropic reflectance model (Ward 1992, "Measuring and Modeling
//! Anisotropic Reflection"), the local shading of the base tracer.

use glam::Vec3;
use std::f32::consts::PI;

/// The isotropic Ward BRDF for unit vectors `n` (normal), `l` (to light),
/// `v` (to viewer), with diffuse ρd, specular ρs and roughness α:
/// f = ρd/π + ρs · exp(−tan²δ/α²) / (4πα² √(cosθi cosθo)), δ the angle of
/// the half vector from the normal. Zero below either horizon.
pub fn ward(n: Vec3, l: Vec3, v: Vec3, rho_d: Vec3, rho_s: Vec3, alpha: f32) -> Vec3 {
    let cos_i = n.dot(l);
    let cos_o = n.dot(v);
    if cos_i <= 0.0 || cos_o <= 0.0 {
        return Vec3::ZERO;
    }
    let mut f = rho_d / PI;
    if rho_s.max_element() > 0.0 {
        let h = (l + v).normalize_or_zero();
        let cos_d = n.dot(h);
        if cos_d > 0.0 {
            let cos2 = cos_d * cos_d;
            let tan2 = (1.0 - cos2) / cos2;
            let a2 = alpha * alpha;
            f += rho_s * ((-tan2 / a2).exp() / (4.0 * PI * a2 * (cos_i * cos_o).sqrt()));
        }
    }
    f
}

/// Mirror direction of `d` about `n`.
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - n * (2.0 * d.dot(n))
}

/// Refracted direction of unit `d` through a surface with unit normal `n`
/// facing the incoming side, relative index `eta` = n_from / n_to; None on
/// total internal reflection.
#[inline]
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = -d.dot(n);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t > 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((d * eta + n * (eta * cos_i - cos_t)).normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ward_diffuse_only_is_lambertian() {
        let n = Vec3::Z;
        let f = ward(
            n,
            Vec3::new(0.3, 0.0, 1.0).normalize(),
            Vec3::new(-0.5, 0.2, 1.0).normalize(),
            Vec3::splat(0.5),
            Vec3::ZERO,
            0.2,
        );
        assert!((f - Vec3::splat(0.5 / PI)).abs().max_element() < 1e-7);
    }

    #[test]
    fn ward_matches_hand_computed_value() {
        // l = v = n: δ = 0, f = ρd/π + ρs/(4πα²).
        let n = Vec3::Z;
        let f = ward(n, n, n, Vec3::ZERO, Vec3::splat(0.1), 0.25);
        let expect = 0.1 / (4.0 * PI * 0.0625);
        assert!((f.x - expect).abs() < 1e-6, "{} vs {expect}", f.x);
        // l at 60° from n in the xz plane, v = n: h at 30°, tan²30° = 1/3.
        let l = Vec3::new((60f32).to_radians().sin(), 0.0, (60f32).to_radians().cos());
        let f = ward(n, l, n, Vec3::ZERO, Vec3::splat(0.1), 0.25);
        let expect = 0.1 * (-(1.0 / 3.0) / 0.0625f32).exp() / (4.0 * PI * 0.0625 * (0.5f32).sqrt());
        assert!((f.x - expect).abs() < 1e-6, "{} vs {expect}", f.x);
    }

    #[test]
    fn ward_is_reciprocal() {
        let n = Vec3::new(0.1, 0.2, 1.0).normalize();
        let mut r = crate::testing::Rng::new(12111);
        let mut rnd = || r.range(-1.0, 1.0);
        for _ in 0..1000 {
            let l = (Vec3::new(rnd(), rnd(), rnd().abs() + 0.1)).normalize();
            let v = (Vec3::new(rnd(), rnd(), rnd().abs() + 0.1)).normalize();
            let a = ward(n, l, v, Vec3::splat(0.3), Vec3::splat(0.2), 0.15);
            let b = ward(n, v, l, Vec3::splat(0.3), Vec3::splat(0.2), 0.15);
            assert!((a - b).abs().max_element() <= 1e-5 * a.max_element().max(1.0));
        }
    }

    #[test]
    fn ward_is_zero_below_horizon() {
        assert_eq!(ward(Vec3::Z, -Vec3::Z, Vec3::Z, Vec3::ONE, Vec3::ONE, 0.1), Vec3::ZERO);
    }

    #[test]
    fn refraction_obeys_snell_and_reflects_totally() {
        let n = Vec3::Y;
        let d = Vec3::new(30f32.to_radians().sin(), -30f32.to_radians().cos(), 0.0);
        let t = refract(d, n, 1.0 / 1.5).unwrap();
        let sin_t = t.x;
        assert!((sin_t - 0.5 / 1.5).abs() < 1e-6);
        // From glass at 60° (beyond the 41.8° critical angle): total reflection.
        let d = Vec3::new(60f32.to_radians().sin(), -60f32.to_radians().cos(), 0.0);
        assert!(refract(d, n, 1.5).is_none());
    }
}
