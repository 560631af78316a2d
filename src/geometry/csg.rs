//! CSG union and intersection of closed solids by interval arithmetic along
//! the ray (Roth 1982). A hit's part packs the leaf index (depth-first
//! order) above three bits of the leaf's own part.

use super::{Interval, Primitive, Surface};
use crate::math::{Aabb, Ray};

const PART_BITS: u32 = 3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsgOp {
    Union,
    Intersection,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Csg {
    pub op: CsgOp,
    pub children: Vec<Primitive>,
    /// First leaf index of each child.
    offsets: Vec<u32>,
    leaves: u32,
}

impl Csg {
    /// Children must be closed solids (checked by the scene loader).
    pub fn new(op: CsgOp, children: Vec<Primitive>) -> Self {
        let mut offsets = Vec::with_capacity(children.len());
        let mut leaves = 0;
        for c in &children {
            offsets.push(leaves);
            leaves += c.leaves();
        }
        Csg { op, children, offsets, leaves }
    }

    pub fn leaves(&self) -> u32 {
        self.leaves
    }

    pub fn is_convex(&self) -> bool {
        match self.op {
            // An intersection of convex sets is convex.
            CsgOp::Intersection => self.children.iter().all(|c| c.is_convex()),
            CsgOp::Union => self.children.len() == 1 && self.children[0].is_convex(),
        }
    }

    pub fn bounds(&self) -> Aabb {
        let mut it = self.children.iter().map(|c| c.bounds());
        let first = it.next().unwrap_or(Aabb::EMPTY);
        match self.op {
            CsgOp::Union => it.fold(first, Aabb::union),
            CsgOp::Intersection => it.fold(first, Aabb::intersection),
        }
    }

    pub fn intervals(&self, ray: &Ray, out: &mut Vec<Interval>) {
        let mut acc: Vec<Interval> = Vec::new();
        let mut tmp = Vec::new();
        for (i, child) in self.children.iter().enumerate() {
            tmp.clear();
            child.intervals(ray, &mut tmp);
            let base = self.offsets[i] << PART_BITS;
            // A nested CSG already packs leaf indices; shift by this child's offset.
            for iv in &mut tmp {
                iv.part0 += base;
                iv.part1 += base;
            }
            if i == 0 {
                std::mem::swap(&mut acc, &mut tmp);
                continue;
            }
            acc = match self.op {
                CsgOp::Union => union(&acc, &tmp),
                CsgOp::Intersection => intersection(&acc, &tmp),
            };
            if acc.is_empty() && self.op == CsgOp::Intersection {
                return;
            }
        }
        out.extend(acc);
    }

    pub fn intersect(&self, ray: &Ray) -> Option<(f32, u32)> {
        let mut ivs = Vec::new();
        self.intervals(ray, &mut ivs);
        for iv in &ivs {
            if iv.t0 > ray.tmin && iv.t0 < ray.tmax {
                return Some((iv.t0, iv.part0));
            }
            if iv.t1 > ray.tmin && iv.t1 < ray.tmax {
                return Some((iv.t1, iv.part1));
            }
        }
        None
    }

    pub fn min_curvature_radius(&self, part: u32) -> Option<f32> {
        let leaf = part >> PART_BITS;
        let i = self.offsets.partition_point(|&o| o <= leaf).saturating_sub(1);
        self.children[i].min_curvature_radius(part - (self.offsets[i] << PART_BITS))
    }

    pub fn surface(&self, ray: &Ray, t: f32, part: u32) -> Surface {
        let leaf = part >> PART_BITS;
        let i = self.offsets.partition_point(|&o| o <= leaf).saturating_sub(1);
        let child_part = part - (self.offsets[i] << PART_BITS);
        self.children[i].surface(ray, t, child_part)
    }
}

/// Union of two sorted, disjoint interval lists.
fn union(a: &[Interval], b: &[Interval]) -> Vec<Interval> {
    let mut all: Vec<Interval> = a.iter().chain(b).copied().collect();
    all.sort_by(|x, y| x.t0.total_cmp(&y.t0));
    let mut out: Vec<Interval> = Vec::with_capacity(all.len());
    for iv in all {
        match out.last_mut() {
            Some(last) if iv.t0 <= last.t1 => {
                if iv.t1 > last.t1 {
                    last.t1 = iv.t1;
                    last.part1 = iv.part1;
                }
            }
            _ => out.push(iv),
        }
    }
    out
}

/// Intersection of two sorted, disjoint interval lists.
fn intersection(a: &[Interval], b: &[Interval]) -> Vec<Interval> {
    let mut out = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let (x, y) = (a[i], b[j]);
        let (t0, part0) = if x.t0 >= y.t0 { (x.t0, x.part0) } else { (y.t0, y.part0) };
        let (t1, part1) = if x.t1 <= y.t1 { (x.t1, x.part1) } else { (y.t1, y.part1) };
        if t0 <= t1 {
            out.push(Interval { t0, part0, t1, part1 });
        }
        if x.t1 < y.t1 { i += 1 } else { j += 1 }
    }
    out
}
