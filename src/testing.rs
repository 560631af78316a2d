//! One seeded generator for tests, benchmarks and scene generators (a
//! permuted congruential generator, PCG-XSH-RR): the same seed gives the
//! same numbers on every machine.

use glam::Vec3;

#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        let mut r = Rng(seed.wrapping_add(0x9E37_79B9_7F4A_7C15));
        r.u32();
        r
    }

    pub fn u32(&mut self) -> u32 {
        let x = self.0;
        self.0 = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let xorshifted = (((x >> 18) ^ x) >> 27) as u32;
        xorshifted.rotate_right((x >> 59) as u32)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.u32() as u64 * n as u64) >> 32) as usize
    }

    /// Each component uniform in [-s, s).
    pub fn vec3(&mut self, s: f32) -> Vec3 {
        Vec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_uniform_and_repeatable() {
        let mut a = Rng::new(3);
        let mut b = Rng::new(3);
        let xs: Vec<f32> = (0..10_000).map(|_| a.f32()).collect();
        assert!(xs.iter().zip((0..10_000).map(|_| b.f32())).all(|(x, y)| *x == y));
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        let mut counts = [0; 7];
        for _ in 0..7000 {
            counts[a.below(7)] += 1;
        }
        assert!(counts.iter().all(|&c| (850..1150).contains(&c)), "{counts:?}");
    }
}
