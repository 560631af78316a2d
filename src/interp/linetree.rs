//! Linetrees (paper §2.2): 4D trees over [0, 1]^4 whose cells split all four
//! axes at once (16 children). Leaves hold an interpolant — the radiance of
//! the cell's 16 vertex rays, interpolated quadrilinearly — or a failure
//! verdict, or nothing yet (built lazily). Cell corners sit on a fixed
//! integer grid, so neighbouring cells share vertex samples by key.

use super::Reason;
use crate::math::Aabb;
use glam::{Vec3, Vec4};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

/// Grid resolution per axis: cells of depth d have side GRID >> d.
pub const GRID_BITS: u8 = 12;
pub const GRID: u32 = 1 << GRID_BITS;

/// Vertex or cell corner on the grid.
pub type Key = [u16; 4];

/// The 4D cell of a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Cell {
    pub lo: Key,
    pub depth: u8,
}

impl Cell {
    pub const ROOT: Cell = Cell { lo: [0; 4], depth: 0 };

    pub fn size(&self) -> u32 {
        GRID >> self.depth
    }

    /// The grid point at offsets (0..=4 quarters of the side) from lo.
    pub fn point(&self, quarters: [u32; 4]) -> Key {
        let s = self.size();
        std::array::from_fn(|i| (self.lo[i] as u32 + s * quarters[i] / 4) as u16)
    }

    /// Corner `c` (bit i set: the high end on axis i).
    pub fn corner(&self, c: usize) -> Key {
        self.point(std::array::from_fn(|i| if c >> i & 1 == 1 { 4 } else { 0 }))
    }

    pub fn child(&self, c: usize) -> Cell {
        let h = self.size() / 2;
        Cell {
            lo: std::array::from_fn(|i| (self.lo[i] as u32 + if c >> i & 1 == 1 { h } else { 0 }) as u16),
            depth: self.depth + 1,
        }
    }

    /// Which child holds q (grid units, fractional).
    pub fn child_of(&self, q: [f32; 4]) -> usize {
        let mid = |i: usize| self.lo[i] as f32 + (self.size() / 2) as f32;
        (0..4).map(|i| ((q[i] >= mid(i)) as usize) << i).sum()
    }

    /// Whether grid point q lies in the cell, as `Linetree::find` assigns
    /// points (a point on a shared face goes to the upper cell; the top
    /// face of the root is left to `find`).
    pub fn holds(&self, q: [f32; 4]) -> bool {
        let s = self.size() as f32;
        (0..4).all(|i| {
            let lo = self.lo[i] as f32;
            q[i] >= lo && q[i] < lo + s
        })
    }

    /// `holds` for the grid cell g of a point (`grid_cell`): the same
    /// answer in integers (q ≥ m and q < m hold as floor(q) does, m whole).
    #[inline]
    fn holds_grid(&self, g: [u32; 4]) -> bool {
        let s = self.size();
        (0..4).all(|i| g[i].wrapping_sub(self.lo[i] as u32) < s)
    }

    /// `child_of` for the grid cell of a point inside the cell.
    #[inline]
    fn child_of_grid(&self, g: [u32; 4]) -> usize {
        let h = self.size() / 2;
        (0..4).map(|i| ((g[i] - self.lo[i] as u32 >= h) as usize) << i).sum()
    }

    /// Local coordinates of q in the cell, each in [0, 1].
    pub fn local(&self, q: [f32; 4]) -> [f32; 4] {
        let s = self.size() as f32;
        std::array::from_fn(|i| ((q[i] - self.lo[i] as f32) / s).clamp(0.0, 1.0))
    }

    /// Bounds in line-space coordinates ([0, 1]^4).
    pub fn bounds(&self) -> ([f32; 4], [f32; 4]) {
        let g = GRID as f32;
        let s = self.size() as f32;
        (std::array::from_fn(|i| self.lo[i] as f32 / g), std::array::from_fn(|i| (self.lo[i] as f32 + s) / g))
    }
}

/// Line-space coordinates of a grid key.
pub fn key_coords(k: Key) -> [f32; 4] {
    std::array::from_fn(|i| k[i] as f32 / GRID as f32)
}

/// An accepted interpolant: the radiance of the 16 corner rays, split into
/// the light the diffuse reflectance multiplies and the rest, so that
/// radiance = ρd(pixel)·D + R with D and R interpolated.
#[derive(Debug)]
pub struct Interpolant {
    /// D and R at the 16 corners, by channel (D's three, then R's), four
    /// corners to a lane group: evaluation is then 4-wide (`eval_parts`).
    corners: [Vec4; 24],
    /// Frame counter of the last use (LRU eviction): atomic, so that the
    /// parallel image pass stamps it through a shared reference.
    last_used: AtomicU64,
    /// Accepted by the interval bound rather than by test rays.
    pub proven: bool,
    /// Its entry in the dependency store, when edits are tracked.
    pub deps: Option<u32>,
    /// A box holding the hit points of every ray of the cell (the region
    /// an eye must see clear to be spared its eye rays).
    pub hits: Aabb,
    /// What stands between the eye and `hits`, for the sight (view and
    /// scene) last asked: its count shifted up two bits, with the number
    /// of objects found (`EYE_OBJECTS` + 1: too many) below; the objects in
    /// `eye_objects`.
    eye: AtomicU32,
    eye_objects: [AtomicU32; EYE_OBJECTS],
    /// Each light's part at the corners and how to check it at another
    /// emission, when kept (`super::relight`).
    pub relight: Option<Box<super::relight::Relight>>,
    /// Lights left out of D and R (a mask): a shadow edge of theirs crosses
    /// the cell, so each pixel adds them through its own shadow rays
    /// (`Tracer::direct`).
    pub exact: u32,
    /// Every object the shadow rays of `exact` could meet, where few are.
    pub shadows: ShadowList,
}

/// Objects between an eye and a hit region kept per interpolant: 2 left
/// 110 000 of the museum's interpolated pixels to the pixel pass, their
/// eye shafts meeting more.
pub const EYE_OBJECTS: usize = 6;
/// Low bits of the eye stamp that hold the count (up to EYE_OBJECTS + 1).
const EYE_BITS: u32 = 3;

/// What `Interpolant::eye_objects` finds: the objects and their count.
pub type EyeObjects = ([u32; EYE_OBJECTS], u32);

/// The objects (at most `ShadowList::MAX`) whose boxes meet the shafts
/// from an interpolant's hit region to the lights it leaves to its pixels,
/// when all are analytic and nothing in the scene transmits: those pixels'
/// shadow rays then ask these intersectors alone (`Tracer::direct_among`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowList {
    /// How many; `UNKNOWN` when not found (too many, or not asked).
    n: u8,
    objects: [u32; ShadowList::MAX],
}

impl ShadowList {
    pub const MAX: usize = 4;
    const UNKNOWN: u8 = u8::MAX;
    pub const NONE: ShadowList = ShadowList { n: Self::UNKNOWN, objects: [0; Self::MAX] };

    /// From the objects found; unknown past `MAX`.
    pub fn of(found: &[u32]) -> ShadowList {
        let mut l = ShadowList::NONE;
        if found.len() <= Self::MAX {
            l.objects[..found.len()].copy_from_slice(found);
            l.n = found.len() as u8;
        }
        l
    }

    pub fn get(&self) -> Option<&[u32]> {
        (self.n != Self::UNKNOWN).then(|| &self.objects[..self.n as usize])
    }
}

impl Clone for Interpolant {
    fn clone(&self) -> Self {
        Interpolant {
            proven: self.proven,
            deps: self.deps,
            hits: self.hits,
            relight: self.relight.clone(),
            exact: self.exact,
            shadows: self.shadows,
            corners: self.corners,
            ..Interpolant::new(&[Vec3::ZERO; 16], &[Vec3::ZERO; 16], self.last_used())
        }
    }
}

impl PartialEq for Interpolant {
    fn eq(&self, o: &Self) -> bool {
        self.corners == o.corners && self.exact == o.exact
    }
}

impl Interpolant {
    pub fn new(diffuse: &[Vec3; 16], rest: &[Vec3; 16], frame: u64) -> Self {
        let mut corners = [Vec4::ZERO; 24];
        for (c, (d, r)) in diffuse.iter().zip(rest).enumerate() {
            for (ch, x) in d.to_array().into_iter().chain(r.to_array()).enumerate() {
                corners[4 * ch + c / 4][c % 4] = x;
            }
        }
        Interpolant {
            corners,
            last_used: AtomicU64::new(frame),
            proven: false,
            deps: None,
            hits: Aabb::EMPTY,
            eye: AtomicU32::new(0),
            eye_objects: [const { AtomicU32::new(0) }; EYE_OBJECTS],
            relight: None,
            exact: 0,
            shadows: ShadowList::NONE,
        }
    }

    /// The objects (at most `EYE_OBJECTS`; None: more) whose boxes meet the
    /// shaft from the eye to the hit region in `sight`, as `find` lists
    /// them; found once per sight (counts from 1 and wraps past 2^29).
    pub fn eye_objects(&self, sight: u32, find: impl FnOnce() -> Option<EyeObjects>) -> Option<EyeObjects> {
        const TOO_MANY: u32 = EYE_OBJECTS as u32 + 1;
        let want = (sight & (u32::MAX >> EYE_BITS)).max(1) << EYE_BITS;
        let stamp = self.eye.load(Ordering::Acquire);
        let low = (1 << EYE_BITS) - 1;
        if stamp & !low == want {
            let n = stamp & low;
            let objects = self.eye_objects.each_ref().map(|o| o.load(Ordering::Relaxed));
            return (n < TOO_MANY).then_some((objects, n));
        }
        let found = find();
        let n = match found {
            Some((objects, n)) => {
                for (slot, o) in self.eye_objects.iter().zip(objects) {
                    slot.store(o, Ordering::Relaxed);
                }
                n.min(EYE_OBJECTS as u32)
            }
            None => TOO_MANY,
        };
        // The objects before the stamp that vouches for them.
        self.eye.store(want | n, Ordering::Release);
        found
    }

    pub fn last_used(&self) -> u64 {
        self.last_used.load(Ordering::Relaxed)
    }

    /// Marks the interpolant used in `frame` (a load first: most pixels find
    /// it already stamped, and a store would bounce the cache line).
    pub fn touch(&self, frame: u64) {
        if self.last_used.load(Ordering::Relaxed) != frame {
            self.last_used.store(frame, Ordering::Relaxed);
        }
    }

    /// Radiance at local coordinates t ∈ [0, 1]^4 for the pixel's own ρd.
    pub fn eval(&self, t: [f32; 4], rho_d: Vec3) -> Vec3 {
        let (d, r) = self.eval_parts(t);
        rho_d * d + r
    }

    /// D and R at local coordinates t: the 16 weights as four lanes of
    /// four (`weights`' order, corner 4j + i in lane i of group j), each
    /// channel a sum of four 4-wide products.
    #[inline]
    pub fn eval_parts(&self, t: [f32; 4]) -> (Vec3, Vec3) {
        let [t0, t1, t2, t3] = t;
        let (s0, s1, s2, s3) = (1.0 - t0, 1.0 - t1, 1.0 - t2, 1.0 - t3);
        let low = Vec4::new(s0, t0, s0, t0) * Vec4::new(s1, s1, t1, t1);
        let high = [s2 * s3, t2 * s3, s2 * t3, t2 * t3];
        let w = high.map(|h| low * h);
        let channel = |ch: usize| {
            let v = &self.corners[4 * ch..4 * ch + 4];
            w[0] * v[0] + w[1] * v[1] + w[2] * v[2] + w[3] * v[3]
        };
        // Four channels' lanes summed at once, by a transpose.
        let m = glam::Mat4::from_cols(channel(0), channel(1), channel(2), channel(3)).transpose();
        let first = m.x_axis + m.y_axis + m.z_axis + m.w_axis;
        let (r1, r2) = (channel(4).element_sum(), channel(5).element_sum());
        (first.truncate(), Vec3::new(first.w, r1, r2))
    }

    /// Corner c's D and R.
    pub fn corner(&self, c: usize) -> (Vec3, Vec3) {
        let x: [f32; 6] = std::array::from_fn(|ch| self.corners[4 * ch + c / 4][c % 4]);
        (Vec3::new(x[0], x[1], x[2]), Vec3::new(x[3], x[4], x[5]))
    }

    /// Adds to corner c's D and R.
    pub fn add_to_corner(&mut self, c: usize, d: Vec3, r: Vec3) {
        for (ch, x) in d.to_array().into_iter().chain(r.to_array()).enumerate() {
            self.corners[4 * ch + c / 4][c % 4] += x;
        }
    }
}

/// The 16 quadrilinear weights Π_i (t_i or 1 − t_i), built as a tensor
/// product (corner c has bit i set for the high end on axis i).
#[inline]
pub fn weights(t: [f32; 4]) -> [f32; 16] {
    let mut w = [0.0f32; 16];
    w[0] = 1.0;
    for (i, &ti) in t.iter().enumerate() {
        let n = 1 << i;
        for c in 0..n {
            w[c + n] = w[c] * ti;
            w[c] *= 1.0 - ti;
        }
    }
    w
}

/// Σ_c Π_i (t_i or 1 − t_i) · v_c over the 16 corners.
pub fn quadrilinear(v: &[Vec3; 16], t: [f32; 4]) -> Vec3 {
    let w = weights(t);
    v.iter().zip(w).fold(Vec3::ZERO, |acc, (vc, wc)| acc + *vc * wc)
}

/// What a node is. Eight bytes: a descent reads nothing else of the
/// nodes it passes, and sixteen siblings fill two cache lines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum State {
    /// Not built yet.
    Empty,
    /// Index of its interpolant (`Linetree::interpolant`).
    Leaf(u32),
    /// The predicate failed at the depth limit: rays here are traced.
    Failed(Reason),
    /// Too few eye rays of the view named land here to pay for a build:
    /// they are traced while the mark holds (`frame::waits`: some views of
    /// the same scale). The reason is the parent's failure, if the cell
    /// came from one.
    Sparse(u32, Option<Reason>),
    /// Index of the first of 16 consecutive children.
    Split(u32),
}

const _: () = assert!(std::mem::size_of::<State>() == 8);

/// Node index meaning "none" (the root has no parent).
const NONE: u32 = u32::MAX;

/// One linetree: a face pair of one object. Node i has state `states[i]`;
/// nodes after the root come in blocks of 16 siblings, and a block freed by
/// compaction is reused by the next split. A node's cell is not stored: it
/// is its parent's child of the node's place in its block (descents carry
/// it down; `cell` walks up), which took 10 of every node's 18 bytes, and
/// three nodes in four are empty children. Interpolants live in one list
/// whose free entries are reused too.
#[derive(Clone, Debug, PartialEq)]
pub struct Linetree {
    states: Vec<State>,
    /// Parent node of each block of 16 (NONE: the block is free).
    parents: Vec<u32>,
    free_blocks: Vec<u32>,
    interps: Vec<Option<Interpolant>>,
    free_interps: Vec<u32>,
    /// Interpolants held (the list's live entries).
    live: usize,
    /// Bytes their relighting records hold on the heap.
    relight_bytes: usize,
}

impl Default for Linetree {
    fn default() -> Self {
        Self::new()
    }
}

/// The nodes of a descent, root first, with their cells.
pub type Path = Vec<(u32, Cell)>;

/// The block holding node i (i ≥ 1), and its first node.
fn block_of(i: u32) -> (u32, u32) {
    let b = (i - 1) / 16;
    (b, 1 + 16 * b)
}

impl Linetree {
    pub fn new() -> Self {
        Linetree {
            states: vec![State::Empty],
            parents: Vec::new(),
            free_blocks: Vec::new(),
            interps: Vec::new(),
            free_interps: Vec::new(),
            live: 0,
            relight_bytes: 0,
        }
    }

    pub fn state(&self, node: u32) -> State {
        self.states[node as usize]
    }

    /// The cell of a node in use, from the places of its ancestors in
    /// their blocks.
    pub fn cell(&self, node: u32) -> Cell {
        // Depth is at most log2(GRID) < 32.
        let (mut places, mut n) = ([0u8; 32], 0);
        let mut i = node;
        while i != 0 {
            let (b, first) = block_of(i);
            places[n] = (i - first) as u8;
            n += 1;
            i = self.parents[b as usize];
            debug_assert!(i != NONE, "node {node} is in a free block");
        }
        places[..n].iter().rev().fold(Cell::ROOT, |c, &p| c.child(p as usize))
    }

    /// The interpolant of a `Leaf` state.
    #[inline]
    pub fn interpolant(&self, index: u32) -> &Interpolant {
        self.interps[index as usize].as_ref().expect("a leaf's interpolant")
    }

    /// A leaf's interpolant, to change in place (a relit one: its
    /// relighting record keeps its size).
    pub fn leaf_mut(&mut self, node: u32) -> Option<&mut Interpolant> {
        let State::Leaf(k) = self.states[node as usize] else { return None };
        self.interps[k as usize].as_mut()
    }

    /// Every interpolant held, to change in place (keeping the size of
    /// their relighting records).
    pub fn interpolants_mut(&mut self) -> impl Iterator<Item = &mut Interpolant> + '_ {
        self.interps.iter_mut().flatten()
    }

    /// Every interpolant held, with its index.
    pub fn all_interpolants(&self) -> impl Iterator<Item = (u32, &Interpolant)> + '_ {
        self.interps.iter().enumerate().filter_map(|(i, x)| x.as_ref().map(|x| (i as u32, x)))
    }

    /// The leaf (Empty, Leaf or Failed node) holding grid point q.
    pub fn find(&self, q: [f32; 4]) -> u32 {
        let (mut i, mut cell) = (0u32, Cell::ROOT);
        while let State::Split(first) = self.states[i as usize] {
            let c = cell.child_of(q);
            (i, cell) = (first + c as u32, cell.child(c));
        }
        i
    }

    /// Like `find`, but starting from the deepest node of `path` (the last
    /// descent) that holds q, and leaving q's own path there. Neighbouring
    /// pixels share most of their path, so a lookup costs a node or two
    /// instead of a cache miss per level; the path carries the cells, so
    /// the descent reads node states alone.
    pub fn find_from(&self, path: &mut Path, q: [f32; 4]) -> u32 {
        // In integers: the grid cell of q, a point on the top faces in the
        // top cells (the root holds every point `find` takes).
        let g = q.map(|x| (x as u32).min(GRID - 1));
        while path.len() > 1 && !path.last().expect("non-empty").1.holds_grid(g) {
            path.pop();
        }
        if path.is_empty() {
            path.push((0, Cell::ROOT));
        }
        let (mut i, mut cell) = *path.last().expect("non-empty");
        while let State::Split(first) = self.states[i as usize] {
            let c = cell.child_of_grid(g);
            (i, cell) = (first + c as u32, cell.child(c));
            path.push((i, cell));
        }
        i
    }

    /// Splits a leaf; returns the index of its first child.
    pub fn split(&mut self, node: u32) -> u32 {
        debug_assert!(!matches!(self.states[node as usize], State::Leaf(_) | State::Split(_)));
        let first = match self.free_blocks.pop() {
            Some(b) => {
                let first = 1 + 16 * b;
                self.states[first as usize..(first + 16) as usize].fill(State::Empty);
                self.parents[b as usize] = node;
                first
            }
            None => {
                let first = self.states.len() as u32;
                self.states.extend([State::Empty; 16]);
                self.parents.push(node);
                first
            }
        };
        self.states[node as usize] = State::Split(first);
        first
    }

    /// Gives a leaf that has none its interpolant; returns its index.
    pub fn set_leaf(&mut self, node: u32, it: Interpolant) -> u32 {
        self.relight_bytes += it.relight.as_ref().map_or(0, |r| r.bytes());
        let k = match self.free_interps.pop() {
            Some(k) => {
                self.interps[k as usize] = Some(it);
                k
            }
            None => {
                self.interps.push(Some(it));
                (self.interps.len() - 1) as u32
            }
        };
        self.mark(node, State::Leaf(k));
        self.live += 1;
        k
    }

    /// Marks a node that is not built (Empty, Sparse) failed or sparse.
    pub fn mark(&mut self, node: u32, state: State) {
        let s = &mut self.states[node as usize];
        debug_assert!(!matches!(*s, State::Leaf(_) | State::Split(_)), "node {node} is {s:?}");
        *s = state;
    }

    /// Takes a leaf's interpolant away (an edit invalidated it) and gives
    /// back space: a parent whose 16 children hold nothing any more (empty
    /// or sparse) becomes an empty leaf again, and so on up (paper §5.2).
    /// Returns the interpolant.
    pub fn remove(&mut self, node: u32) -> Interpolant {
        let State::Leaf(k) = self.states[node as usize] else { panic!("node {node} is not a leaf") };
        let it = self.interps[k as usize].take().expect("a leaf's interpolant");
        self.relight_bytes -= it.relight.as_ref().map_or(0, |r| r.bytes());
        self.free_interps.push(k);
        self.live -= 1;
        self.states[node as usize] = State::Empty;
        let mut n = node;
        while n != 0 {
            let (b, first) = block_of(n);
            let idle = (first..first + 16).all(|i| matches!(self.states[i as usize], State::Empty | State::Sparse(..)));
            if !idle {
                break;
            }
            let parent = self.parents[b as usize];
            self.parents[b as usize] = NONE;
            self.free_blocks.push(b);
            self.states[parent as usize] = State::Empty;
            n = parent;
        }
        it
    }

    /// The node a leaf's interpolant sits in: found by descending to the
    /// cell's centre (cells do not move).
    pub fn node_of(&self, cell: Cell) -> u32 {
        let mid = cell.size() as f32 * 0.5;
        self.find(std::array::from_fn(|i| cell.lo[i] as f32 + mid))
    }

    /// Gives back the room the lists grew into when it is over a quarter
    /// of what they hold (a frame's splits doubled them; at the museum's
    /// first frame a third of the nodes' and interpolants' room was
    /// empty). The next split grows them again.
    pub fn trim(&mut self) {
        fn fit<T>(v: &mut Vec<T>) {
            if v.capacity() > v.len() + v.len() / 4 {
                v.shrink_to_fit();
            }
        }
        fit(&mut self.states);
        fit(&mut self.parents);
        fit(&mut self.free_blocks);
        fit(&mut self.interps);
        fit(&mut self.free_interps);
    }

    /// Nodes, free ones included.
    pub fn node_count(&self) -> usize {
        self.states.len()
    }

    /// Interpolants held.
    pub fn interpolants(&self) -> usize {
        self.live
    }

    /// Bytes held: nodes plus interpolants.
    pub fn bytes(&self) -> (usize, usize) {
        let nodes = self.states.capacity() * std::mem::size_of::<State>()
            + self.parents.capacity() * 4
            + self.free_blocks.capacity() * 4;
        let interps = self.interps.capacity() * std::mem::size_of::<Option<Interpolant>>()
            + self.free_interps.capacity() * 4
            + self.relight_bytes;
        (nodes, interps)
    }

    /// Structural invariants: every node is in one block of 16 (so the
    /// children of a split node tile it exactly, one level down); every
    /// block in use has exactly one parent,
    /// the node that points at it; every interpolant held belongs to
    /// exactly one leaf; free entries are free.
    pub fn validate(&self) -> Result<(), String> {
        if self.states.len() != 1 + 16 * self.parents.len() {
            return Err(format!("{} states, {} blocks", self.states.len(), self.parents.len()));
        }
        let mut owners = vec![0u32; self.interps.len()];
        let mut reached = vec![false; self.parents.len()];
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            match self.states[i as usize] {
                State::Split(first) => {
                    let (b, f) = block_of(first);
                    if f != first || b as usize >= self.parents.len() {
                        return Err(format!("node {i}: child block at {first} is not a block"));
                    }
                    if std::mem::replace(&mut reached[b as usize], true) {
                        return Err(format!("block {b} has two parents"));
                    }
                    if self.parents[b as usize] != i {
                        return Err(format!("block {b} names parent {}, not {i}", self.parents[b as usize]));
                    }
                    stack.extend(first..first + 16);
                }
                State::Leaf(k) => {
                    let o = owners.get_mut(k as usize).ok_or(format!("node {i}: interpolant {k} out of range"))?;
                    *o += 1;
                    if self.interps[k as usize].is_none() {
                        return Err(format!("node {i}: interpolant {k} is free"));
                    }
                }
                _ => {}
            }
        }
        for (b, r) in reached.iter().enumerate() {
            let free = self.parents[b] == NONE;
            if *r == free {
                return Err(format!("block {b}: reached {r}, marked free {free}"));
            }
        }
        if let Some(k) = (0..self.interps.len()).find(|&k| (owners[k] == 1) != self.interps[k].is_some()) {
            return Err(format!("interpolant {k} has {} leaves", owners[k]));
        }
        if self.live != owners.iter().filter(|&&o| o == 1).count() {
            return Err(format!("{} interpolants counted, {} held", self.live, owners.iter().sum::<u32>()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_interpolant_evaluates_as_the_quadrilinear_sum_of_its_corners() {
        // The 4-wide evaluation against the plain sum over `weights`, on
        // random corners and points (corners and their sums kept exactly).
        let mut rng = crate::testing::Rng::new(5);
        for _ in 0..200 {
            let mut v = || Vec3::new(rng.range(-2.0, 2.0), rng.range(0.0, 3.0), rng.range(-1.0, 1.0));
            let (d, r): (Vec<Vec3>, Vec<Vec3>) = (0..16).map(|_| (v(), v())).unzip();
            let (d, r): ([Vec3; 16], [Vec3; 16]) = (d.try_into().unwrap(), r.try_into().unwrap());
            let mut it = Interpolant::new(&d, &r, 0);
            assert!((0..16).all(|c| it.corner(c) == (d[c], r[c])));
            let extra = v();
            it.add_to_corner(7, extra, -extra);
            let (mut d, mut r) = (d, r);
            (d[7], r[7]) = (d[7] + extra, r[7] - extra);
            assert!((0..16).all(|c| it.corner(c) == (d[c], r[c])));
            let t = [rng.range(0.0, 1.0), rng.range(0.0, 1.0), rng.range(0.0, 1.0), rng.range(0.0, 1.0)];
            let (ed, er) = it.eval_parts(t);
            let (qd, qr) = (quadrilinear(&d, t), quadrilinear(&r, t));
            assert!((ed - qd).abs().max_element() < 1e-5 && (er - qr).abs().max_element() < 1e-5, "{t:?}");
        }
    }

    #[test]
    fn quadrilinear_interpolation_is_exact_on_multilinear_functions() {
        // f = Σ of products of distinct coordinates, with per-channel weights.
        let f = |x: [f32; 4]| {
            Vec3::new(
                1.0 + 2.0 * x[0] - x[1] + 0.5 * x[2] * x[3],
                x[0] * x[1] * x[2] * x[3],
                3.0 * x[0] * x[2] - x[1] * x[3] + 0.25 * x[0] * x[1] * x[3],
            )
        };
        let v: [Vec3; 16] = std::array::from_fn(|c| f(std::array::from_fn(|i| (c >> i & 1) as f32)));
        let mut r = crate::testing::Rng::new(7);
        for _ in 0..1000 {
            let t: [f32; 4] = std::array::from_fn(|_| r.f32());
            assert!((quadrilinear(&v, t) - f(t)).abs().max_element() < 1e-5);
        }
    }

    #[test]
    fn cells_tile_and_lookup_descends() {
        let mut t = Linetree::new();
        t.split(0);
        t.split(5);
        t.validate().unwrap();
        let q = [GRID as f32 * 0.6, GRID as f32 * 0.1, GRID as f32 * 0.2, GRID as f32 * 0.9];
        let leaf = t.find(q);
        let c = t.cell(leaf);
        let (lo, hi) = c.bounds();
        for i in 0..4 {
            let x = q[i] / GRID as f32;
            assert!(lo[i] <= x && x <= hi[i]);
        }
        assert_eq!(Cell::ROOT.corner(15), [GRID as u16; 4]);
        assert_eq!(Cell::ROOT.child(3).lo, [GRID as u16 / 2, GRID as u16 / 2, 0, 0]);
        // holds() agrees with find() on every leaf, faces and corners
        // included, and so does a descent from the previous point's path.
        t.split(5 + 16);
        t.split(t.states.len() as u32 - 3);
        let mut path = Vec::new();
        for i in 0..4000u32 {
            let q: [f32; 4] =
                std::array::from_fn(|a| ((i as u64 * (7 + 2 * a as u64) * 2654435761) % (GRID as u64 + 1)) as f32);
            let q = match i % 3 {
                0 => q.map(|x| (x / 256.0).round() * 256.0),
                // Between grid points (find_from floors them).
                1 => q.map(|x| (x + 0.37 * (i % 7) as f32 / 7.0 - 0.13).clamp(0.0, GRID as f32)),
                _ => q,
            };
            let leaf = t.find(q);
            assert_eq!(t.find_from(&mut path, q), leaf, "{q:?}");
            for j in 0..t.states.len() as u32 {
                if !matches!(t.state(j), State::Split(_)) && t.cell(j).holds(q) {
                    assert_eq!(j, leaf, "{q:?}");
                }
            }
        }
        // A cell is its parent's child, one level down.
        for j in 1..t.states.len() as u32 {
            let (b, first) = block_of(j);
            let parent = t.parents[b as usize];
            assert_eq!(t.cell(j), t.cell(parent).child((j - first) as usize));
        }
        // A broken tree is caught.
        let p = t.parents[1];
        t.parents[1] = 0;
        assert!(t.validate().is_err());
        t.parents[1] = p;
        t.validate().unwrap();
    }

    /// An interpolant of a constant radiance, for the structure's tests.
    fn it() -> Interpolant {
        Interpolant::new(&[Vec3::ONE; 16], &[Vec3::ZERO; 16], 0)
    }

    #[test]
    fn trimmed_trees_keep_their_nodes_and_grow_again() {
        let mut t = Linetree::new();
        let first = t.split(0);
        for c in 0..16 {
            t.split(first + c);
        }
        t.set_leaf(first + 16 + 3, it());
        let (nodes, leaf) = (t.states.len(), t.find([GRID as f32 * 0.05; 4]));
        let cells: Vec<Cell> = (0..nodes as u32).map(|n| t.cell(n)).collect();
        t.trim();
        assert!(t.states.capacity() <= nodes + nodes / 4, "room given back");
        assert_eq!(t.states.len(), nodes);
        assert_eq!(t.find([GRID as f32 * 0.05; 4]), leaf);
        assert!((0..nodes as u32).all(|n| t.cell(n) == cells[n as usize]));
        t.validate().unwrap();
        // Splits after a trim grow the lists again.
        let more = t.split(first + 16 + 5);
        t.set_leaf(more, it());
        assert_eq!(t.interpolants(), 2);
        assert_eq!(t.cell(more), cells[(first + 16 + 5) as usize].child(0));
        t.validate().unwrap();
    }

    #[test]
    fn removal_compacts_idle_siblings_and_reuses_space() {
        let mut t = Linetree::new();
        let first = t.split(0);
        let second = t.split(first + 3);
        let a = t.set_leaf(second + 5, it());
        t.set_leaf(first + 7, it());
        t.mark(second + 6, State::Sparse(1, None));
        t.validate().unwrap();
        assert_eq!(t.interpolants(), 2);
        // Removing the only interpolant of the second block gives it back:
        // its parent is an empty leaf again; the root stays split.
        t.remove(second + 5);
        t.validate().unwrap();
        assert_eq!(t.state(first + 3), State::Empty);
        assert!(matches!(t.state(0), State::Split(_)));
        assert_eq!(t.interpolants(), 1);
        // The next split and interpolant reuse the freed block and entry.
        let again = t.split(first + 9);
        assert_eq!(again, second);
        assert_eq!(t.set_leaf(again, it()), a);
        t.validate().unwrap();
        // A failed sibling keeps its block.
        t.mark(again + 1, State::Failed(Reason::Shaft));
        t.remove(again);
        t.validate().unwrap();
        assert!(matches!(t.state(first + 9), State::Split(_)));
        // Removing the last interpolant of the root's block empties the tree
        // down to what the failure holds.
        t.remove(t.node_of(t.cell(first + 7)));
        t.validate().unwrap();
        assert!(matches!(t.state(0), State::Split(_)), "the failed cell keeps its ancestors");
        assert_eq!(t.interpolants(), 0);
    }
}
