//! What a traced pixel's value depends on, logged as it is traced
//! (`Tracer::radiance_logged`): the nodes of its ray tree with the segment
//! that led to each, the lights each cast a shadow ray to, the transparent
//! objects those rays crossed, the contribution of every light to the pixel,
//! and the light its first hit's texture multiplies. A frame whose camera
//! stands still redoes a traced pixel only if an edit meets one of these
//! (DESIGN.md, "Fixed viewpoint").

use crate::math::Ray;
use glam::Vec3;

/// What a node is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    /// A hit of the ray that led to it; its shadow rays left `shadow`.
    Hit,
    /// A ray that left the scene.
    Background,
    /// A transparent object a shadow ray of the node before crossed.
    Filter,
}

/// A node of a logged ray tree. The rays are kept as the tracer cast them,
/// so that a test of whether an object lies on them agrees with the
/// tracer's own hits, grazing ones included.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogNode {
    pub kind: NodeKind,
    pub object: u32,
    /// Lights a shadow ray went to from this node (bit i: light i; the last
    /// bit stands for light 31 and every light after it), and those of them
    /// an opaque object blocked: only a blocked ray can change when an
    /// object goes away.
    pub lights: u32,
    pub blocked: u32,
    /// The ray that led to the node: origin, direction, distance of the
    /// hit (infinite for the background).
    pub origin: Vec3,
    pub dir: Vec3,
    pub t: f32,
    /// Where the node's shadow rays left from.
    pub shadow: Vec3,
    /// The opaque objects that blocked its blocked shadow rays, one for
    /// each, when they are at most two (the rest `NO_BLOCKER`); else, or if
    /// one was not known, `blockers[1]` is `MANY_BLOCKERS`. A blocked ray
    /// stays blocked while its blocker stays, so an edit that leaves these
    /// in place needs no geometric test of them.
    pub blockers: [u32; 2],
}

pub const NO_BLOCKER: u32 = u32::MAX;
pub const MANY_BLOCKERS: u32 = u32::MAX - 1;

impl LogNode {
    /// A node with no shadow ray cast yet.
    pub fn new(kind: NodeKind, object: u32, origin: Vec3, dir: Vec3, t: f32) -> Self {
        LogNode { kind, object, lights: 0, blocked: 0, origin, dir, t, shadow: origin, blockers: [NO_BLOCKER; 2] }
    }

    /// Notes a shadow ray to light `i` blocked by `by` (`None`: not known).
    pub fn block(&mut self, i: usize, by: Option<u32>) {
        self.blocked |= light_bit(i);
        note_blocker(&mut self.blockers, by);
    }

    /// Adds the blockers of another list (`LogNode::blockers`' form).
    pub fn add_blockers(&mut self, other: [u32; 2]) {
        match other {
            [_, MANY_BLOCKERS] => self.blockers[1] = MANY_BLOCKERS,
            _ => other.iter().filter(|&&o| o != NO_BLOCKER).for_each(|&o| note_blocker(&mut self.blockers, Some(o))),
        }
    }

    /// The objects that blocked its blocked shadow rays, if all are known.
    pub fn known_blockers(&self) -> Option<&[u32]> {
        let b = &self.blockers;
        match (b[0], b[1]) {
            (_, MANY_BLOCKERS) => None,
            (NO_BLOCKER, _) => Some(&[]),
            (_, NO_BLOCKER) => Some(&b[..1]),
            _ => Some(&b[..]),
        }
    }

    /// The ray that led here, up to its hit.
    pub fn ray(&self) -> Ray {
        Ray { o: self.origin, d: self.dir, tmin: 0.0, tmax: self.t }
    }

    pub fn hit(&self) -> Vec3 {
        self.origin + self.dir * self.t
    }

    /// The shadow ray to a light at `position`, as the tracer casts it.
    pub fn shadow_ray(&self, position: Vec3) -> Ray {
        let to = position - self.shadow;
        let dist = to.length();
        Ray::segment(self.shadow, to / dist, dist)
    }
}

/// Notes a blocker in a list of at most two (`LogNode::blockers`; `None`:
/// not known).
pub fn note_blocker(b: &mut [u32; 2], by: Option<u32>) {
    match by {
        Some(o) if b.contains(&o) => {}
        Some(o) if b[0] == NO_BLOCKER => b[0] = o,
        Some(o) if b[1] == NO_BLOCKER => b[1] = o,
        _ => b[1] = MANY_BLOCKERS,
    }
}

/// The bit of light `i` in `LogNode::lights`.
#[inline]
pub fn light_bit(i: usize) -> u32 {
    1 << i.min(31)
}

/// A log being written: nodes appended to a shared list, the per-light
/// contributions of the pixel (empty: not kept), and the first hit's
/// diffuse basis.
pub struct Log<'a> {
    pub nodes: &'a mut Vec<LogNode>,
    pub contrib: &'a mut [Vec3],
    /// tex(uv) · D at the first hit: radiance grows by Δdiffuse · basis when
    /// only the first object's diffuse colour changes.
    pub basis: Vec3,
    /// Room for the objects a shadow ray crossed, reused from ray to ray
    /// (a list made per shadow ray was a tenth of a logged frame's time).
    pub crossed: &'a mut Vec<(u32, u32)>,
}
