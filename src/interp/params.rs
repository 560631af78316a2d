//! The parameters of the interpolants, checked in one place
//! ([`Params::validate`]) for the CLI, the session and the C API alike.

use super::linetree;

/// Parameters of the interpolants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Relative error bound per channel: |L_interp − L| ≤ ε·max(L, τ).
    /// In (0, 1): a smaller ε subdivides more, a larger one interpolates
    /// more coarsely; 0.05 is hard to tell from the traced image.
    pub epsilon: f32,
    /// Absolute floor τ of the bound, for dark pixels (radiance units).
    pub tau: f32,
    /// Cells shallower than this are split without a try (the root cell of
    /// an object spans all of its line space and never passes).
    pub min_depth: u8,
    /// Depth limit; at most [`Params::MAX_DEPTH`] (test rays sit on a grid
    /// two levels finer).
    pub max_depth: u8,
    /// A cell is built only if at least this many of the frame's eye rays
    /// land in it (a cell costs up to 16 corner samples and, if it has no
    /// discontinuity, 25 test rays, shared with its neighbours and
    /// children). Lower: more coverage, a dearer first frame.
    pub min_pixels: usize,
    /// Memory cap of interpolants, linetrees and their dependency records
    /// in bytes (0: none), held after every frame by dropping the least
    /// recently used linetrees; during a frame the vertex samples count
    /// too, and builds stop after the round that passes it.
    pub memory_limit: usize,
}

/// A parameter out of range.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError(pub String);

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ParamError {}

impl Params {
    pub const DEFAULT_EPSILON: f32 = 0.05;
    /// Test rays sit on a grid two levels below the deepest cell.
    pub const MAX_DEPTH: u8 = linetree::GRID_BITS - 2;

    pub const fn new(epsilon: f32) -> Self {
        Params { epsilon, tau: 0.02, min_depth: 2, max_depth: 9, min_pixels: 12, memory_limit: 0 }
    }

    /// Every cell that a frame's eye rays reach is tried down to the depth
    /// limit: the most coverage, at the dearest first frame (tests).
    pub const fn exhaustive(epsilon: f32) -> Self {
        Params { min_pixels: 1, ..Params::new(epsilon) }
    }

    /// Why these parameters cannot be used, naming the parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        let bad = |m: String| Err(ParamError(m));
        if !(self.epsilon > 0.0 && self.epsilon < 1.0) {
            return bad(format!("epsilon must be in (0, 1), got {}", self.epsilon));
        }
        if !(self.tau > 0.0 && self.tau.is_finite()) {
            return bad(format!("tau must be a positive number, got {}", self.tau));
        }
        if !(1..=Self::MAX_DEPTH).contains(&self.min_depth) {
            return bad(format!("min_depth must be in 1..={}, got {}", Self::MAX_DEPTH, self.min_depth));
        }
        if !(self.min_depth..=Self::MAX_DEPTH).contains(&self.max_depth) {
            return bad(format!(
                "max depth must be in {}..={}, got {}",
                self.min_depth,
                Self::MAX_DEPTH,
                self.max_depth
            ));
        }
        if self.min_pixels == 0 {
            return bad("min_pixels must be at least 1".into());
        }
        Ok(())
    }
}

impl Default for Params {
    fn default() -> Self {
        Params::new(Params::DEFAULT_EPSILON)
    }
}
