//! Ray segment trees (paper §4–5): six global 5D trees, one per face pair
//! of the scene's box, that find in a few milliseconds the tunnels an edit
//! can touch.
//!
//! A node spans (a0, b0, c0, d0, t0)–(a1, b1, c1, d1, t1): t runs along the
//! face pair's principal axis (front face t = 0, back face t = 1), and the
//! node holds the segments whose lines cross its front rectangle
//! [a0, a1] × [b0, b1] on the plane t0 and its back rectangle [c0, c1] ×
//! [d0, d1] on the plane t1 (a, b, c, d are positions on those planes in the
//! face pair's normalised coordinates). A split halves all five axes: 32
//! children. The middle plane tm = (t0 + t1)/2 cuts every segment in two;
//! the middle face, where the node's lines cross it, is [(a0 + c0)/2,
//! (a1 + c1)/2] × [(b0 + d0)/2, (b1 + d1)/2]. The 16 first-half children
//! join a quadrant of the front rectangle to a quadrant of the middle face,
//! the 16 second-half ones a quadrant of the middle face to a quadrant of
//! the back rectangle; a line lies in one child of each half.
//!
//! A tunnel (two boxes whose hull holds an arc's segments) enters the tree
//! of every face pair its directions may belong to. Its lines' intercepts
//! with a plane t lie in the hull of those of the 64 lines joining the
//! boxes' corners (each line through p ∈ A and q ∈ B is a central
//! projection of A from q, and of B from p; projections keep hulls while
//! the principal component keeps its sign), so at each node the entry
//! overlaps the children whose boxes meet those ranges and its t range.
//!
//! Departure from the paper, for memory: an entry carries a replication
//! budget. It descends into the k children it overlaps only while its
//! budget, split k ways, leaves each at least 1; otherwise it stays at the
//! node. So no tunnel has more than `budget` copies per tree (a long arc
//! that spans every t slab would otherwise have one per leaf slab), and a
//! query tests the entries of every node it visits, not just leaves.
//!
//! Query with a world box v: at each node the shaft between its front and
//! back rectangles (exact for two parallel rectangles: a point at plane t
//! lies in the rectangle interpolated between them) must meet v; every
//! entry of a visited node is a candidate, which the caller tests against
//! its own tunnel. Correctness: a point x of v on a tunnel's segment lies
//! on a line with one path of nodes from the root (the child holding the
//! line's intercepts and x's t), every node of which has x in its shaft;
//! the entry, overlapping each node of that path, is stored on it.

use crate::geometry::line_space::{FacePair, LineSpace, Planes};
use crate::interp::deps::Tunnel;
use crate::math::Aabb;
use glam::Vec3;

/// Shape of the trees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RstParams {
    /// A leaf splits when it holds more entries than this.
    pub leaf_capacity: usize,
    /// Nodes at this depth never split.
    pub max_depth: u8,
    /// Copies of one tunnel allowed per tree (see the module note).
    pub budget: u8,
}

impl RstParams {
    /// Museum-tested: a few milliseconds a query, a few entries per tunnel.
    pub const DEFAULT: RstParams = RstParams { leaf_capacity: 48, max_depth: 6, budget: 8 };

    /// DEFAULT, or `RETRACE_RST=capacity,depth,budget` (for measuring).
    pub fn from_env() -> RstParams {
        let Ok(v) = std::env::var("RETRACE_RST") else { return Self::DEFAULT };
        let n: Vec<usize> = v.split(',').filter_map(|x| x.trim().parse().ok()).collect();
        match n[..] {
            [c, d, b] => RstParams { leaf_capacity: c, max_depth: d as u8, budget: b.min(255) as u8 },
            _ => Self::DEFAULT,
        }
    }
}

const NONE: u32 = u32::MAX;

/// An entry: the caller's key (an interpolant's handle and a tunnel of it)
/// and the budget it arrived with.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    key: u32,
    budget: u8,
}

#[derive(Clone, Debug, Default)]
struct Node {
    entries: Vec<Entry>,
    /// Index into `Tree::kids` of this node's 32 children, or NONE (a leaf).
    kids: u32,
    depth: u8,
}

/// The 5D box of a node: front rectangle [a0, a1] × [b0, b1] at t0, back
/// rectangle at t1.
#[derive(Clone, Copy, Debug, PartialEq)]
struct NodeBox {
    t0: f32,
    t1: f32,
    front: [f32; 4],
    back: [f32; 4],
}

impl NodeBox {
    const ROOT: NodeBox = NodeBox { t0: 0.0, t1: 1.0, front: [0.0, 1.0, 0.0, 1.0], back: [0.0, 1.0, 0.0, 1.0] };

    fn quadrant(r: [f32; 4], q: usize) -> [f32; 4] {
        let (am, bm) = ((r[0] + r[1]) * 0.5, (r[2] + r[3]) * 0.5);
        let (a0, a1) = if q & 1 == 0 { (r[0], am) } else { (am, r[1]) };
        let (b0, b1) = if q & 2 == 0 { (r[2], bm) } else { (bm, r[3]) };
        [a0, a1, b0, b1]
    }

    /// Child c: bit 4 the half (second when set), bits 0–1 the quadrant of
    /// its front rectangle, bits 2–3 that of its back rectangle.
    fn child(&self, c: usize) -> NodeBox {
        let tm = (self.t0 + self.t1) * 0.5;
        let mid: [f32; 4] = std::array::from_fn(|i| (self.front[i] + self.back[i]) * 0.5);
        let (qf, qb) = (c & 3, (c >> 2) & 3);
        if c & 16 == 0 {
            NodeBox { t0: self.t0, t1: tm, front: Self::quadrant(self.front, qf), back: Self::quadrant(mid, qb) }
        } else {
            NodeBox { t0: tm, t1: self.t1, front: Self::quadrant(mid, qf), back: Self::quadrant(self.back, qb) }
        }
    }
}

/// A tunnel's lines in one face pair: per corner pair, a(t) = αa + sa·t and
/// b(t) = αb + sb·t, with the tunnel's t range. `full`: the lines cannot be
/// bounded this way (the boxes overlap along the axis); every intercept is
/// possible.
struct Lines {
    ab: Vec<[f32; 4]>,
    full: bool,
    t: (f32, f32),
}

/// Slack on intercept ranges, for the rounding of their computation.
const SLACK: f32 = 1e-5;

impl Lines {
    /// None if no segment of the tunnel can belong to the face pair.
    fn new(tn: &Tunnel, fp: FacePair, planes: &Planes) -> Option<Lines> {
        let (a, b) = (tn.from, tn.to);
        // Directions q − p lie in the box B − A.
        let (dlo, dhi) = (b.min - a.max, b.max - a.min);
        let k = planes.k;
        let along = if fp.negative { -dlo[k] } else { dhi[k] };
        let least = |i: usize| if dlo[i] <= 0.0 && dhi[i] >= 0.0 { 0.0 } else { dlo[i].abs().min(dhi[i].abs()) };
        if along <= 0.0 || along < least(planes.u) || along < least(planes.v) {
            return None;
        }
        let ts = [planes.t(a.min), planes.t(a.max), planes.t(b.min), planes.t(b.max)];
        let t = (
            ts.iter().copied().fold(f32::INFINITY, f32::min).max(0.0),
            ts.iter().copied().fold(f32::NEG_INFINITY, f32::max).min(1.0),
        );
        if t.0 > t.1 {
            return None;
        }
        let pa = a.corners();
        let pb: Vec<Vec3> = if b.min == b.max { vec![b.min] } else { b.corners().to_vec() };
        let mut ab = Vec::with_capacity(pa.len() * pb.len());
        let mut full = false;
        'pairs: for p in pa {
            for &q in &pb {
                let (tp, tq) = (planes.t(p), planes.t(q));
                // Along the face pair's direction, t grows from p to q.
                let dt = tq - tp;
                if dt.is_nan() || dt <= 1e-6 {
                    full = true;
                    break 'pairs;
                }
                let ((ap, bp), (aq, bq)) = (planes.ab(p), planes.ab(q));
                let (sa, sb) = ((aq - ap) / dt, (bq - bp) / dt);
                ab.push([ap - sa * tp, sa, bp - sb * tp, sb]);
            }
        }
        Some(Lines { ab, full, t })
    }

    /// The intercept ranges [a0, a1, b0, b1] at plane t.
    fn at(&self, t: f32) -> [f32; 4] {
        if self.full {
            return [0.0, 1.0, 0.0, 1.0];
        }
        let mut r = [f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY];
        for l in &self.ab {
            let (a, b) = (l[0] + l[1] * t, l[2] + l[3] * t);
            r = [r[0].min(a), r[1].max(a), r[2].min(b), r[3].max(b)];
        }
        [r[0] - SLACK, r[1] + SLACK, r[2] - SLACK, r[3] + SLACK]
    }

    /// The children of a node the lines overlap: the ranges at the node's
    /// front, middle and back planes, each against the four quadrants of
    /// the rectangle there.
    fn children(&self, nb: &NodeBox) -> Vec<usize> {
        let tm = (nb.t0 + nb.t1) * 0.5;
        let mid: [f32; 4] = std::array::from_fn(|i| (nb.front[i] + nb.back[i]) * 0.5);
        // Which quadrants of rectangle `rect` the range `r` meets, as bits.
        let quads = |r: [f32; 4], rect: [f32; 4]| -> u32 {
            (0..4).filter(|&q| meets(r, NodeBox::quadrant(rect, q))).fold(0, |m, q| m | 1 << q)
        };
        let (first, second) = (self.t.0 <= tm && nb.t0 <= self.t.1, self.t.0 <= nb.t1 && tm <= self.t.1);
        let rm = quads(self.at(tm), mid);
        let mut out = Vec::new();
        if first {
            let r0 = quads(self.at(nb.t0), nb.front);
            for c in 0..16 {
                if r0 >> (c & 3) & 1 == 1 && rm >> (c >> 2) & 1 == 1 {
                    out.push(c);
                }
            }
        }
        if second {
            let r1 = quads(self.at(nb.t1), nb.back);
            for c in 0..16 {
                if rm >> (c & 3) & 1 == 1 && r1 >> (c >> 2) & 1 == 1 {
                    out.push(16 + c);
                }
            }
        }
        out
    }
}

/// Whether two ranges [a0, a1] × [b0, b1] meet.
#[inline]
fn meets(r: [f32; 4], s: [f32; 4]) -> bool {
    r[0] <= s[1] && s[0] <= r[1] && r[2] <= s[3] && s[2] <= r[3]
}

#[derive(Default)]
struct Tree {
    nodes: Vec<Node>,
    kids: Vec<[u32; 32]>,
}

impl Tree {
    fn new() -> Self {
        Tree { nodes: vec![Node { entries: Vec::new(), kids: NONE, depth: 0 }], kids: Vec::new() }
    }

    /// The child node c of node n, made if missing.
    fn kid(&mut self, n: usize, c: usize) -> usize {
        let k = self.nodes[n].kids as usize;
        if self.kids[k][c] == NONE {
            let depth = self.nodes[n].depth + 1;
            self.nodes.push(Node { entries: Vec::new(), kids: NONE, depth });
            self.kids[k][c] = (self.nodes.len() - 1) as u32;
        }
        self.kids[k][c] as usize
    }
}

/// Where an entry goes at a node: stays (a leaf, or its budget spent), or
/// into these children with this budget each.
enum Placement {
    Here,
    Down(Vec<usize>, u8),
}

fn place(tree: &Tree, n: usize, nb: &NodeBox, lines: &Lines, budget: u8) -> Placement {
    if tree.nodes[n].kids == NONE {
        return Placement::Here;
    }
    let kids = lines.children(nb);
    if kids.is_empty() || kids.len() > budget as usize {
        return Placement::Here;
    }
    let each = (budget as usize / kids.len()) as u8;
    Placement::Down(kids, each)
}

/// The six ray segment trees of a scene.
pub struct Rsts {
    space: LineSpace,
    params: RstParams,
    trees: Vec<Tree>,
    /// Entries stored, stale ones included.
    entries: usize,
    /// Keys forgotten but still stored (skipped by queries, dropped by
    /// `purge` and by splits): forgetting costs nothing, and a purge sweeps
    /// once for many.
    dead: rustc_hash::FxHashSet<u32>,
}

impl Rsts {
    /// Empty trees over a world box (the scene's bounds, padded).
    pub fn new(bounds: Aabb, params: RstParams) -> Self {
        Rsts {
            space: LineSpace::new(bounds),
            params,
            trees: (0..6).map(|_| Tree::new()).collect(),
            entries: 0,
            dead: Default::default(),
        }
    }

    /// Forgets a key at once: queries skip it; its entries go at the next
    /// purge. The key must not be inserted again before that.
    pub fn forget(&mut self, key: u32) {
        self.dead.insert(key);
    }

    /// Keys forgotten and not yet purged.
    pub fn forgotten(&self) -> usize {
        self.dead.len()
    }

    /// Drops the entries of forgotten keys.
    pub fn purge(&mut self) {
        if self.dead.is_empty() {
            return;
        }
        let dead = std::mem::take(&mut self.dead);
        let mut n = 0;
        for t in &mut self.trees {
            for node in &mut t.nodes {
                node.entries.retain(|e| !dead.contains(&e.key));
                n += node.entries.len();
            }
        }
        self.entries = n;
    }

    /// The world box the trees cover: an edit that reaches past it must
    /// rebuild them over a larger one.
    pub fn bounds(&self) -> Aabb {
        self.space.bounds
    }

    /// Entries held (copies of tunnels).
    pub fn len(&self) -> usize {
        self.entries
    }

    pub fn is_empty(&self) -> bool {
        self.entries == 0
    }

    /// Bytes held: nodes, child blocks and entries (entries counted as
    /// stored, so that this costs nothing to ask).
    pub fn bytes(&self) -> usize {
        let nodes: usize =
            self.trees.iter().map(|t| t.nodes.capacity() * std::mem::size_of::<Node>() + t.kids.capacity() * 128).sum();
        nodes + self.entries * std::mem::size_of::<Entry>() + self.dead.capacity() * 5
    }

    /// Indexes a tunnel under `key`. `tunnel_of` gives the tunnel of any key
    /// already held (a split moves entries down).
    pub fn insert(&mut self, key: u32, tunnel: &Tunnel, tunnel_of: &dyn Fn(u32) -> Tunnel) {
        for (i, fp) in FacePair::ALL.into_iter().enumerate() {
            let planes = self.space.planes(fp);
            let Some(lines) = Lines::new(tunnel, fp, &planes) else { continue };
            let mut tree = std::mem::take(&mut self.trees[i]);
            self.add(&mut tree, 0, NodeBox::ROOT, &lines, Entry { key, budget: self.params.budget }, fp, tunnel_of);
            self.trees[i] = tree;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        tree: &mut Tree,
        n: usize,
        nb: NodeBox,
        lines: &Lines,
        e: Entry,
        fp: FacePair,
        tunnel_of: &dyn Fn(u32) -> Tunnel,
    ) {
        match place(tree, n, &nb, lines, e.budget) {
            Placement::Here => {
                tree.nodes[n].entries.push(e);
                self.entries += 1;
                let node = &tree.nodes[n];
                if node.kids == NONE
                    && node.entries.len() > self.params.leaf_capacity
                    && node.depth < self.params.max_depth
                {
                    self.split(tree, n, nb, fp, tunnel_of);
                }
            }
            Placement::Down(kids, each) => {
                for c in kids {
                    let k = tree.kid(n, c);
                    self.add(tree, k, nb.child(c), lines, Entry { key: e.key, budget: each }, fp, tunnel_of);
                }
            }
        }
    }

    /// Turns a leaf into an inner node and moves down what may go down.
    fn split(&mut self, tree: &mut Tree, n: usize, nb: NodeBox, fp: FacePair, tunnel_of: &dyn Fn(u32) -> Tunnel) {
        tree.kids.push([NONE; 32]);
        tree.nodes[n].kids = (tree.kids.len() - 1) as u32;
        let entries = std::mem::take(&mut tree.nodes[n].entries);
        self.entries -= entries.len();
        let planes = self.space.planes(fp);
        let live: Vec<Entry> = entries.into_iter().filter(|e| !self.dead.contains(&e.key)).collect();
        for e in live {
            let lines = Lines::new(&tunnel_of(e.key), fp, &planes).expect("an entry held belongs to its tree");
            self.add(tree, n, nb, &lines, e, fp, tunnel_of);
        }
    }

    /// Forgets a tunnel indexed under `key` (the same tunnel it was
    /// inserted with).
    pub fn remove(&mut self, key: u32, tunnel: &Tunnel) {
        for (i, fp) in FacePair::ALL.into_iter().enumerate() {
            let planes = self.space.planes(fp);
            let Some(lines) = Lines::new(tunnel, fp, &planes) else { continue };
            let removed = Self::take(&mut self.trees[i], 0, NodeBox::ROOT, &lines, key, self.params.budget);
            self.entries -= removed;
        }
    }

    fn take(tree: &mut Tree, n: usize, nb: NodeBox, lines: &Lines, key: u32, budget: u8) -> usize {
        match place(tree, n, &nb, lines, budget) {
            Placement::Here => {
                let es = &mut tree.nodes[n].entries;
                let before = es.len();
                es.retain(|e| e.key != key);
                before - es.len()
            }
            Placement::Down(kids, each) => {
                let k = tree.nodes[n].kids as usize;
                kids.into_iter()
                    .map(|c| {
                        let child = tree.kids[k][c];
                        if child == NONE { 0 } else { Self::take(tree, child as usize, nb.child(c), lines, key, each) }
                    })
                    .sum()
            }
        }
    }

    /// Calls `f` with the key of every entry stored on a node whose shaft
    /// meets `v` (a key may come more than once). The caller tests the
    /// candidates against their own tunnels.
    pub fn query(&self, v: &Aabb, mut f: impl FnMut(u32)) {
        for (i, fp) in FacePair::ALL.into_iter().enumerate() {
            let planes = self.space.planes(fp);
            let tree = &self.trees[i];
            let mut stack = vec![(0usize, NodeBox::ROOT)];
            while let Some((n, nb)) = stack.pop() {
                if !node_shaft_meets(&planes, &nb, v) {
                    continue;
                }
                let node = &tree.nodes[n];
                for e in &node.entries {
                    if !self.dead.contains(&e.key) {
                        f(e.key);
                    }
                }
                if node.kids != NONE {
                    for (c, &k) in tree.kids[node.kids as usize].iter().enumerate() {
                        if k != NONE {
                            stack.push((k as usize, nb.child(c)));
                        }
                    }
                }
            }
        }
    }

    /// Every entry of a live key is where the placement rule puts it, once,
    /// and nowhere else; `held` lists every live key with its tunnel.
    pub fn validate(&self, held: &[(u32, Tunnel)]) -> Result<(), String> {
        if let Some((k, _)) = held.iter().find(|(k, _)| self.dead.contains(k)) {
            return Err(format!("key {k} is held but forgotten"));
        }
        let mut count = 0;
        for (i, fp) in FacePair::ALL.into_iter().enumerate() {
            let planes = self.space.planes(fp);
            let tree = &self.trees[i];
            let mut want: Vec<Vec<u32>> = vec![Vec::new(); tree.nodes.len()];
            for (key, tn) in held {
                let Some(lines) = Lines::new(tn, fp, &planes) else { continue };
                let mut stack = vec![(0usize, NodeBox::ROOT, self.params.budget)];
                while let Some((n, nb, b)) = stack.pop() {
                    match place(tree, n, &nb, &lines, b) {
                        Placement::Here => want[n].push(*key),
                        Placement::Down(kids, each) => {
                            for c in kids {
                                let k = tree.kids[tree.nodes[n].kids as usize][c];
                                if k == NONE {
                                    return Err(format!("tree {i}: node {n} lacks child {c} for key {key}"));
                                }
                                stack.push((k as usize, nb.child(c), each));
                            }
                        }
                    }
                }
            }
            for (n, node) in tree.nodes.iter().enumerate() {
                count += node.entries.len();
                let mut got: Vec<u32> = node.entries.iter().map(|e| e.key).filter(|k| !self.dead.contains(k)).collect();
                got.sort_unstable();
                want[n].sort_unstable();
                if got != want[n] {
                    return Err(format!("tree {i}, node {n}: holds {got:?}, should hold {:?}", want[n]));
                }
                if node.kids == NONE
                    && node.entries.len() > self.params.leaf_capacity
                    && node.depth < self.params.max_depth
                {
                    return Err(format!("tree {i}: leaf {n} over capacity"));
                }
            }
        }
        if count != self.entries {
            return Err(format!("{count} entries held, {} counted", self.entries));
        }
        Ok(())
    }
}

/// Whether box v meets the hull of a node's front and back rectangles. A
/// point at plane t (s of the way from t0 to t1) is in the hull iff its
/// (a, b) lie in the rectangle interpolated between the two; for the box,
/// four linear conditions in s on the t range the box spans.
fn node_shaft_meets(planes: &Planes, nb: &NodeBox, v: &Aabb) -> bool {
    // v in face-pair coordinates (t along the axis; a, b across).
    let (t_lo, t_hi) = {
        let (x, y) = (planes.t(v.min), planes.t(v.max));
        (x.min(y), x.max(y))
    };
    let (lo, hi) = (planes.ab(v.min), planes.ab(v.max));
    let (va0, va1, vb0, vb1) = (lo.0.min(hi.0), lo.0.max(hi.0), lo.1.min(hi.1), lo.1.max(hi.1));
    let dt = nb.t1 - nb.t0;
    let mut s0 = ((t_lo - nb.t0) / dt).max(0.0);
    let mut s1 = ((t_hi - nb.t0) / dt).min(1.0);
    if s0 > s1 {
        return false;
    }
    // lo(s) = f0 + (b0 − f0)·s ≤ v1 and hi(s) = f1 + (b1 − f1)·s ≥ v0, per axis.
    let mut clip = |c: f32, d: f32, le: bool| {
        // c + d·s ≤ 0 (le) or ≥ 0 (!le), restricted to [s0, s1].
        let (c, d) = if le { (c, d) } else { (-c, -d) };
        if d.abs() < 1e-12 {
            if c > 1e-6 {
                s1 = -1.0;
            }
            return;
        }
        let root = -c / d;
        if d > 0.0 {
            s1 = s1.min(root + 1e-6);
        } else {
            s0 = s0.max(root - 1e-6);
        }
    };
    clip(nb.front[0] - va1, nb.back[0] - nb.front[0], true);
    clip(nb.front[1] - va0, nb.back[1] - nb.front[1], false);
    clip(nb.front[2] - vb1, nb.back[2] - nb.front[2], true);
    clip(nb.front[3] - vb0, nb.back[3] - nb.front[3], false);
    s0 <= s1
}

#[cfg(test)]
mod tests;
