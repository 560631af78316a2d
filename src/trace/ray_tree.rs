//! Ray trees (Sequin & Smyrl 1989; Brière & Poulin 1996): what contributed to
//! a ray's radiance. The position-independent part — object hit, lights
//! seen, occluders, child trees — is interned, so equal parts share one id
//! and comparing two trees is an integer compare. The position-dependent
//! part (hit point, normal, texture coordinates) is kept per ray.

use glam::{Vec2, Vec3};
use rustc_hash::FxHashMap as HashMap;
use std::sync::{Arc, RwLock};

/// Interned position-independent ray tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PiId(pub u32);

/// Object id of a ray that left the scene.
pub const BACKGROUND: u32 = u32::MAX;

/// Occluder id, in a position-independent node, of the opaque object that
/// stops a shadow ray: which object it is varies from ray to ray across one
/// shadow (the parts of a column), so the ray keeps it (`RayTree::blockers`).
pub const OPAQUE: u32 = u32::MAX;

/// Position-independent node: equal for rays that see "the same things".
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct PiNode {
    /// Object hit, or BACKGROUND.
    pub object: u32,
    /// The part of it (box face, CSG leaf): a crease between parts is a
    /// discontinuity of the normal.
    pub part: u32,
    /// Lights that reach the hit point (fully or through transparent
    /// occluders), sorted.
    pub lights: Vec<u32>,
    /// (light, occluder) for every occluder met by a shadow ray, sorted;
    /// the opaque one that stops it as OPAQUE.
    pub occluders: Vec<(u32, u32)>,
    pub reflected: Option<PiId>,
    pub refracted: Option<PiId>,
}

/// Position-dependent ray tree; `pi` names its position-independent part.
#[derive(Clone, Debug, PartialEq)]
pub struct RayTree {
    pub pi: PiId,
    /// Ray origin and hit point (the arc's segment); hit = origin + far
    /// direction for a ray to the background.
    pub origin: Vec3,
    pub point: Vec3,
    pub normal: Vec3,
    pub uv: Vec2,
    pub part: u32,
    /// Diffuse reflectance ρd at the hit and the light it reflects
    /// diffusely, D: radiance = ρd·D + the rest. Interpolants keep D and
    /// the rest apart, so textures are looked up per pixel, not blurred.
    pub rho_d: Vec3,
    pub diffuse_light: Vec3,
    /// (light, the nearest opaque object stopping its shadow ray), sorted.
    pub blockers: Vec<(u32, u32)>,
    pub reflected: Option<Box<RayTree>>,
    pub refracted: Option<Box<RayTree>>,
}

/// Shared store of position-independent nodes. Nodes never change once
/// interned, so readers share them; the common case, a node already
/// there, takes read locks only.
#[derive(Default)]
pub struct Interner {
    ids: RwLock<HashMap<PiNode, PiId>>,
    nodes: RwLock<Vec<Arc<PiNode>>>,
}

impl Interner {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn intern(&self, node: PiNode) -> PiId {
        if let Some(&id) = self.ids.read().expect("interner lock").get(&node) {
            return id;
        }
        let mut ids = self.ids.write().expect("interner lock");
        // Another thread may have added it between the two locks.
        if let Some(&id) = ids.get(&node) {
            return id;
        }
        let mut nodes = self.nodes.write().expect("interner lock");
        let id = PiId(nodes.len() as u32);
        nodes.push(Arc::new(node.clone()));
        ids.insert(node, id);
        id
    }

    pub fn get(&self, id: PiId) -> Arc<PiNode> {
        Arc::clone(&self.nodes.read().expect("interner lock")[id.0 as usize])
    }

    pub fn len(&self) -> usize {
        self.nodes.read().expect("interner lock").len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
