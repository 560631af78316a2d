//! Per-pixel records of a frame, for frames whose camera stands still
//! (DESIGN.md, "Fixed viewpoint"): what each pixel's value rests on, so
//! that after an edit only the pixels it can reach are redone, and a change
//! of a first hit's diffuse colour or of a light's brightness is a
//! multiply-add per pixel.
//!
//! Per pixel: the first hit (object and distance: the eye segment), the
//! light its texture multiplies (`basis`, tex · D), the interpolant that
//! served it if one did, the part of each light in its value, and for a
//! traced pixel the nodes of its ray tree (`crate::trace::log`).

use crate::accel::Hit;
use crate::interp::PixelClass;
use crate::math::Ray;
use crate::trace::log::{Log, LogNode};
use crate::trace::ray_tree::BACKGROUND;
use crate::trace::{RayCounts, Tracer};
use glam::Vec3;

/// `FrameRecords::served` of a pixel no interpolant served.
pub const NOT_SERVED: u32 = u32::MAX;

/// Records of some pixels of a frame, in the order of `pixels`. A frame's
/// records come as the pieces its workers wrote (no pixel in two), taken
/// in by the fixed view pixel by pixel: joining them first copied it all
/// once more.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameRecords {
    pub pixels: Vec<u32>,
    /// Each pixel's value and class.
    pub values: Vec<Vec3>,
    pub classes: Vec<PixelClass>,
    /// Slot of the first hit (BACKGROUND for none) and its distance along
    /// the eye ray (infinite for none).
    pub first: Vec<u32>,
    pub t: Vec<f32>,
    pub basis: Vec<Vec3>,
    pub served: Vec<u32>,
    /// Node range of each pixel in `nodes` (empty for an interpolated one).
    pub spans: Vec<(u32, u32)>,
    pub nodes: Vec<LogNode>,
    /// The lights its nodes' blocked shadow rays went to (taken while the
    /// nodes are in cache: the fixed view asks it of every pixel).
    pub blocked: Vec<u32>,
    /// Lights whose parts are kept (0: none), and the parts, `lights` a
    /// pixel. An interpolated pixel's are known if its interpolant keeps
    /// them (`crate::interp::relight`).
    pub lights: usize,
    pub contrib: Vec<Vec3>,
    pub known: Vec<bool>,
    /// The tracer's scratch list (`Log::crossed`), empty between pixels.
    crossed: Vec<(u32, u32)>,
}

/// Lights whose parts a frame keeps per pixel (beyond, light edits redo
/// the pixels the light reaches).
pub const MAX_KEPT_LIGHTS: usize = 8;

impl FrameRecords {
    pub fn new(lights: usize) -> Self {
        FrameRecords { lights: if lights <= MAX_KEPT_LIGHTS { lights } else { 0 }, ..Default::default() }
    }

    /// Room for `n` more pixels with about `nodes` logged nodes each (a
    /// row's records grow from nothing, and regrowing ten lists cost more
    /// than filling them).
    pub fn reserve(&mut self, n: usize, nodes: usize) {
        self.pixels.reserve(n);
        self.values.reserve(n);
        self.classes.reserve(n);
        self.first.reserve(n);
        self.t.reserve(n);
        self.basis.reserve(n);
        self.served.reserve(n);
        self.spans.reserve(n);
        self.blocked.reserve(n);
        self.nodes.reserve(n * nodes);
        self.contrib.reserve(n * self.lights);
        self.known.reserve(n);
    }

    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    fn push_first(&mut self, px: u32, hit: Option<Hit>) {
        self.pixels.push(px);
        self.first.push(hit.map_or(BACKGROUND, |h| h.object));
        self.t.push(hit.map_or(f32::INFINITY, |h| h.t));
    }

    /// Traces a pixel of a class, logging it; returns its radiance.
    pub fn trace(
        &mut self,
        tracer: &Tracer,
        px: u32,
        class: PixelClass,
        ray: &Ray,
        hit: Option<Hit>,
        counts: &mut RayCounts,
    ) -> Vec3 {
        self.push_first(px, hit);
        let start = self.nodes.len() as u32;
        let mut parts = [Vec3::ZERO; MAX_KEPT_LIGHTS];
        let mut log = Log {
            nodes: &mut self.nodes,
            contrib: &mut parts[..self.lights],
            basis: Vec3::ZERO,
            crossed: &mut self.crossed,
        };
        let v = tracer.radiance_logged(ray, hit, counts, &mut log);
        let basis = log.basis;
        self.basis.push(basis);
        self.served.push(NOT_SERVED);
        self.spans.push((start, self.nodes.len() as u32 - start));
        self.blocked.push(self.nodes[start as usize..].iter().fold(0, |b, n| b | n.blocked));
        self.contrib.extend_from_slice(&parts[..self.lights]);
        self.known.push(true);
        self.values.push(v);
        self.classes.push(class);
        v
    }

    /// Records an interpolated pixel, with each light's part if its
    /// interpolant keeps them (by light index, lights it does not see 0).
    pub fn interpolated(&mut self, px: u32, hit: Hit, value: Vec3, basis: Vec3, served: u32, parts: Option<&[Vec3]>) {
        self.push_first(px, Some(hit));
        self.values.push(value);
        self.classes.push(PixelClass::Interpolated);
        self.basis.push(basis);
        self.served.push(served);
        self.spans.push((self.nodes.len() as u32, 0));
        self.blocked.push(0);
        let parts = parts.filter(|p| p.len() >= self.lights);
        match parts {
            Some(p) => self.contrib.extend_from_slice(&p[..self.lights]),
            None => self.contrib.extend(std::iter::repeat_n(Vec3::ZERO, self.lights)),
        }
        self.known.push(parts.is_some() && self.lights > 0);
    }
}
