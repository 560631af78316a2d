//! The block pass: pixels interpolated without their own eye rays, where
//! that is proven safe (beyond the paper, which casts every eye ray).
//!
//! The image is cut into BLOCK × BLOCK blocks over a lattice of eye rays at
//! their corners (the lattice runs one step past the image's right and
//! bottom edges: a corner needs no pixel of its own). In a block whose four
//! corner rays all first hit object o and are located in one linetree of o
//! (tile T, face pair F), each pixel proven to see o first along a line of
//! an accepted cell is interpolated without an eye ray of its own. The
//! pixel pass takes the rest (every pixel of a block whose corners
//! disagree, and the pixels a block could not prove) with the rays already
//! cast. Blocks are not cut smaller: a cut block's new corners are rays
//! scattered over the band, about 200 ns each against 103 ns in rows of
//! 16, and on the museum blocks below 8 × 8 served 60 000 of the 576 000
//! interpolated pixels; not cutting took the same view's frame without
//! its traced pixels from 0.144 to 0.127 s (three interleaved bench runs,
//! medians), its eye rays skipped from 76% to 67% of those pixels.
//!
//! Why it is safe. A pixel of the block has its centre in the convex hull
//! of the corners' image points, and eye directions are affine in the image
//! point, so its ray from the eye E lies in the cone the corner rays span.
//! 1. The rays from E that hit a convex o form a convex cone: the pixel's
//!    ray hits o. A box's linetrees go by face (`TreeKey`): there the
//!    corners' rays enter o through one face f, a convex polygon, from
//!    outside its plane, so the pixel's ray crosses that plane within the
//!    hull of the corners' hits, inside f, and enters o through f too.
//! 2. Belonging to F is a set of linear conditions on the direction (its
//!    principal axis and sign), so the pixel's ray belongs to F. Its line
//!    coordinates in T's box are found directly (`EyeLines`, one division)
//!    from the pixel pass's own direction, so bit for bit as it finds them;
//!    if they lie in the box's range, a descent finds the leaf holding
//!    them, and if that leaf is an accepted cell C, the pixel's line is one
//!    of C's lines.
//! 3. That line's first hit on o lies in C's hit region H (a box holding
//!    the first hits on o of all of C's lines), so the segment from E to it
//!    lies in the shaft from E to H, and in the cone: an object whose box
//!    misses either cannot hide o. The shaft's objects are found once per
//!    view and interpolant (at most `EYE_OBJECTS` kept); each is then tested against
//!    the block's cone.
//! 4. The ray's first hit on o is its line's hit on the tree's surface
//!    (`Primitive::hit_on`; on a face tree, the plane of f, which a ray
//!    entering through f meets at its first hit, by (1)): `locate`
//!    made sure of it for the corners (E outside T's box, or the corner's
//!    line entering o where its ray does), so E lies outside o or o is
//!    flat; for a convex o every ray from E that hits it then enters it
//!    where its line does. With o cut into several tiles, o may reach
//!    outside T's box, so each pixel's hit on o must lie in T, as the
//!    pixel pass asks: proven once for all C's pixels where H lies inside
//!    T's slabs by a rounding margin (`Tiles::holds_box`), checked per
//!    pixel otherwise (one analytic intersection, no traversal).
//!
//! 5. Corners on one object o and in one face pair F, but in several of
//!    its tiles or (on a box) faces: (1) to (3) hold for o and F as they
//!    stand. Each pixel intersects o alone; if it sees o first, as (3)
//!    proves, that is its ray's first hit, and its tile and face name the
//!    pixel's linetree as `locate` would. (4) then holds for that tree as
//!    for a corner's: the hit lies in the tile and enters through the face
//!    by construction, and for a tree no corner is in the eye must be
//!    outside its tile's box (as `finish` asks of a pixel). Such blocks,
//!    cut by a tile's edge or a box's crease, were 97 000 of the museum's
//!    pixels, every one left to the pixel pass.
//!
//! So the pixel sees o first, along a line of C, and C's interpolant gives
//! its radiance within ε. A pixel that fails any step (coordinates out of
//! range, a leaf not accepted, an occluder in the cone, a hit outside T) is
//! left to the pixel pass. Tested against the pixel pass on random scenes
//! and views (`blocks_interpolated_from_their_corners_match_pixels_done_one_by_one`).

use super::frame::{Locator, Run};
use super::linetree::{self, GRID, State};
use super::{Interpolator, PixelClass, Tree, TreeKey};
use crate::accel::{Accel, Hit};
use crate::geometry::line_space::EyeLines;
use crate::math::{Aabb, Ray};
use crate::scene::{EyeRays, Scene};
use glam::Vec3;

/// Side of a block, in pixels: 16 skipped only 52% of the eye rays, for the
/// same time.
pub(super) const BLOCK: u32 = 8;

/// The eye rays cast for one band of BLOCK rows: the band's lattice (its
/// top and bottom rows of corners), then the pixels the blocks left.
struct Lattice<'a> {
    eye: &'a EyeRays,
    accel: &'a dyn Accel,
    y0: u32,
    cols: usize,
    /// None: not cast; Some(hit) once cast.
    hits: Vec<Option<Option<Hit>>>,
    /// A cast point's linetree (object, tile and face pair) once a block
    /// asked: a corner serves two blocks.
    keys: Vec<Option<Option<TreeKey>>>,
    locator: Locator,
}

impl Lattice<'_> {
    fn index(&self, x: u32, y: u32) -> usize {
        (y - self.y0) as usize * self.cols + x as usize
    }

    fn at(&self, x: u32, y: u32) -> Option<Option<Hit>> {
        self.hits[self.index(x, y)]
    }

    /// Casts the points not cast yet, in packets of 16 built on the stack
    /// (a band's buffers of rays were large enough for the allocator to map
    /// and unmap pages for each).
    fn cast(&mut self, points: &[(u32, u32)]) {
        let mut batch = [(0u32, 0u32); 16];
        let mut n = 0;
        for &(x, y) in points {
            if self.at(x, y).is_some() {
                continue;
            }
            batch[n] = (x, y);
            n += 1;
            if n == batch.len() {
                self.cast_packet(&batch);
                n = 0;
            }
        }
        self.cast_packet(&batch[..n]);
    }

    fn cast_packet(&mut self, points: &[(u32, u32)]) {
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::X); 16];
        for (r, &(x, y)) in rays.iter_mut().zip(points) {
            *r = self.eye.ray(x as f32 + 0.5, y as f32 + 0.5);
        }
        self.cast_rays(points, &rays[..points.len()]);
    }

    /// Casts the rays of these points (at most 16), their own rays given.
    fn cast_rays(&mut self, points: &[(u32, u32)], rays: &[Ray]) {
        let mut hits = [None; 16];
        let k = points.len();
        if k > 0 {
            self.accel.intersect_many(rays, &mut hits[..k], true);
        }
        for (&(x, y), h) in points.iter().zip(hits) {
            let i = self.index(x, y);
            self.hits[i] = Some(h);
        }
    }

    /// The linetree a cast point's ray is located in, if any (`locate`).
    fn key(&mut self, ip: &Interpolator, scene: &Scene, (x, y): (u32, u32)) -> Option<TreeKey> {
        let i = self.index(x, y);
        if let Some(k) = self.keys[i] {
            return k;
        }
        let hit = self.hits[i].expect("cast");
        let key = hit
            .and_then(|hit| self.locator.locate(scene, &ip.spaces, &self.eye.ray(x as f32 + 0.5, y as f32 + 0.5), hit))
            .map(|k| k.0);
        self.keys[i] = Some(key);
        key
    }
}

/// The cone of rays from an eye through a block's four corner directions
/// (top left, top right, bottom left, bottom right): four planes through
/// the eye.
struct Cone {
    eye: Vec3,
    planes: [Vec3; 4],
}

impl Cone {
    fn new(eye: Vec3, [tl, tr, bl, br]: [Vec3; 4]) -> Self {
        let inside = tl + tr + bl + br;
        let planes = [(tl, tr), (tr, br), (br, bl), (bl, tl)].map(|(a, b)| {
            let n = a.cross(b);
            if n.dot(inside) < 0.0 { -n } else { n }
        });
        Cone { eye, planes }
    }

    /// False only if the box lies wholly outside one of the planes (by a
    /// margin for rounding), so misses every ray of the cone.
    fn meets(&self, b: &Aabb) -> bool {
        let (c, half) = (b.center() - self.eye, b.extent() * 0.5);
        let margin = 1e-5 * (c.length() + half.length());
        self.planes.iter().all(|n| n.dot(c) + n.abs().dot(half) >= -margin * n.length())
    }
}

impl Interpolator {
    /// One band of the image (rows j·BLOCK up to BLOCK of them): blocks
    /// first, then the pixel pass over the pixels they left.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn band<'a>(
        &self,
        scene: &Scene,
        accel: &dyn Accel,
        tracer: &crate::trace::Tracer,
        eye: &EyeRays,
        (w, h): (u32, u32),
        j: u32,
        record: bool,
        builds: bool,
        traces: bool,
        rows: super::frame::Rows<'a>,
    ) -> Run<'a> {
        let y0 = j * BLOCK;
        let bx = w.div_ceil(BLOCK);
        let cols = (bx * BLOCK + 1) as usize;
        let n = cols * (BLOCK as usize + 1);
        let mut lattice = Lattice {
            eye,
            accel,
            y0,
            cols,
            hits: vec![None; n],
            keys: vec![None; n],
            locator: Locator::new(eye.eye()),
        };
        let mut run = Run::new(record, scene.lights.len(), traces, Some(rows));
        let top: Vec<(u32, u32)> =
            [y0, y0 + BLOCK].into_iter().flat_map(|y| (0..=bx).map(move |i| (i * BLOCK, y))).collect();
        lattice.cast(&top);
        let rows = BLOCK.min(h - y0);
        let mut done = vec![false; (rows * w) as usize];
        let mut path = (None, linetree::Path::new());
        for x in (0..bx).map(|i| i * BLOCK).filter(|&x| x < w) {
            self.try_block(scene, tracer, &mut lattice, (w, h), (x, y0, BLOCK), &mut run, &mut path, &mut done);
        }
        // The pixel pass over what is left, in pixel order.
        let left: Vec<(u32, u32)> = (0..rows)
            .flat_map(|dy| (0..w).map(move |x| (x, y0 + dy)))
            .filter(|&(x, y)| !done[((y - y0) * w + x) as usize])
            .collect();
        // Cast in packets of 16 as they come (as `Lattice::cast` would),
        // each packet's pixels then settled with the rays at hand.
        let mut pixels = super::frame::PixelStep::new(self, scene, tracer, eye.eye(), builds);
        let mut batch = [(0u32, 0u32); 16];
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::X); 16];
        let (mut n, mut from) = (0, 0);
        for (i, &(x, y)) in left.iter().enumerate() {
            if lattice.at(x, y).is_none() {
                (batch[n], rays[n]) = ((x, y), eye.ray(x as f32 + 0.5, y as f32 + 0.5));
                n += 1;
            }
            if n < batch.len() && i + 1 < left.len() {
                continue;
            }
            lattice.cast_rays(&batch[..n], &rays[..n]);
            let mut k = 0;
            for &(x, y) in &left[from..=i] {
                let ray = match k < n && batch[k] == (x, y) {
                    true => {
                        k += 1;
                        rays[k - 1]
                    }
                    false => eye.ray(x as f32 + 0.5, y as f32 + 0.5),
                };
                let hit = lattice.at(x, y).expect("cast");
                pixels.pixel(&mut run, y * w + x, &ray, hit);
            }
            (n, from) = (0, i + 1);
        }
        let in_image = (0..=BLOCK).flat_map(|dy| (0..w).map(move |x| (x, y0 + dy))).filter(|&(_, y)| y < y0 + rows);
        let cast = in_image.filter(|&(x, y)| lattice.at(x, y).is_some()).count();
        run.skipped = (rows * w) as usize - cast;
        // Rays of the pixels left count where those pixels settle; the
        // blocks' corners here.
        let total = lattice.hits.iter().filter(|h| h.is_some()).count();
        run.counts.primary += (total - left.len()) as u64;
        run
    }

    /// The block with top left (x0, y0) and side s: those of its pixels in
    /// the image that are proven to see an accepted cell's object first
    /// (see the module doc) interpolated from the corners' rays alone, and
    /// marked done; the rest left to the pixel pass.
    #[allow(clippy::too_many_arguments)]
    fn try_block(
        &self,
        scene: &Scene,
        tracer: &crate::trace::Tracer,
        lattice: &mut Lattice,
        (w, h): (u32, u32),
        (x0, y0, s): (u32, u32, u32),
        run: &mut Run,
        path: &mut (Option<TreeKey>, linetree::Path),
        done: &mut [bool],
    ) {
        let eye = lattice.eye;
        // Top left, top right, bottom left, bottom right.
        let corners = [(x0, y0), (x0 + s, y0), (x0, y0 + s), (x0 + s, y0 + s)];
        let keys = corners.map(|c| lattice.key(self, scene, c));
        // Corners on several objects or face pairs: the pixel pass takes the
        // block. On one object and face pair but in several of its tiles or
        // faces (mixed), each pixel's own hit names its linetree (5).
        let Some(k0) = keys[0] else { return };
        let one = |k: &Option<TreeKey>| k.is_some_and(|k| k.0 == k0.0 && super::key_pair(k) == super::key_pair(k0));
        if !keys.iter().all(one) {
            return;
        }
        let mixed = keys.iter().any(|k| *k != Some(k0));
        let (o, fp) = (k0.0, super::key_pair(k0));
        let e = eye.eye();
        let cone = Cone::new(e, corners.map(|(x, y)| eye.direction(x as f32 + 0.5, y as f32 + 0.5)));
        let obj = scene.object(o);
        let m = &scene.materials[obj.material];
        let tiles = self.spaces[o as usize].as_ref().expect("located");
        let tiled = tiles.len() > 1;
        let textured = m.texture.is_some() || run.records.is_some();
        // The linetrees the block's pixels use: each with its eye lines, and
        // (mixed) whether the eye may use it: a corner's, or one whose box
        // the eye is outside of (`finish` asks no more of a pixel's).
        let mut uses: Vec<(TreeKey, Option<&Tree>, EyeLines, bool)> = Vec::new();
        // Per interpolant met so far (tree, index): whether the eye sees it
        // clear (3), and whether its pixels' hits need finding. A texture,
        // the records and the lights a partial interpolant leaves to its
        // pixels need the hit itself (one analytic intersection, no
        // traversal); the tiles need it only where the interpolant's hit
        // region is not proven to lie in its tile.
        let mut seen: Vec<(TreeKey, u32, bool, bool)> = Vec::new();
        let (x1, y1) = ((x0 + s).min(w), (y0 + s).min(h));
        for y in y0..y1 {
            for x in x0..x1 {
                // The pixel pass's ray, bit for bit (`EyeRays::ray`): its
                // line's coordinates then are too, so both find one cell.
                let dir = eye.direction(x as f32 + 0.5, y as f32 + 0.5).normalize();
                // Its hit on o: in a mixed block, found first.
                let ray = || Ray::new(e, dir);
                let own = match mixed {
                    false => None,
                    true => {
                        let ray = ray();
                        let Some((t, part)) = obj.prim.intersect(&ray) else { continue };
                        let face = obj.prim.has_faces().then_some(part);
                        let hit = Hit { t, object: o, part };
                        Some((hit, super::tree_key(o, tiles.tile_of(ray.at(t)), face, fp)))
                    }
                };
                let key = own.map_or(k0, |x| x.1);
                let u = match uses.iter().position(|u| u.0 == key) {
                    Some(u) => u,
                    None => {
                        let (space, _) = super::build::tile_space(&self.spaces, key);
                        let usable = keys.contains(&Some(key)) || !space.contains(e);
                        uses.push((key, self.trees.get(&key), space.eye_lines(fp, e), usable));
                        uses.len() - 1
                    }
                };
                let (_, Some(tree), lines, true) = &uses[u] else { continue };
                if path.0 != Some(key) {
                    path.0 = Some(key);
                    path.1.clear();
                }
                let q = lines.coords(dir).map(|c| c * GRID as f32);
                if !q.iter().all(|c| (0.0..=GRID as f32).contains(c)) {
                    continue;
                }
                let leaf = tree.lines.find_from(&mut path.1, q);
                let State::Leaf(k) = tree.lines.state(leaf) else { continue };
                let it = tree.lines.interpolant(k);
                let (clear, exact) = match seen.iter().find(|v| (v.0, v.1) == (key, k)) {
                    Some(v) => (v.2, v.3),
                    None => {
                        let c = self.sees_clear(it, o, &cone);
                        let holds = !tiled || own.is_some() || tiles.holds_box(super::key_tile(key), &it.hits);
                        let exact = textured || it.exact != 0 || !holds;
                        seen.push((key, k, c, exact));
                        (c, exact)
                    }
                };
                if !clear {
                    continue;
                }
                let cell = path.1.last().expect("found").1;
                let (d, r) = it.eval_parts(cell.local(q));
                let px = y * w + x;
                let served = it.deps.unwrap_or(super::frame::NOT_SERVED);
                let v = if exact {
                    let ray = ray();
                    let hit = match own {
                        Some((hit, _)) => hit,
                        None => {
                            let Some((t, part)) = obj.prim.intersect(&ray) else { continue };
                            let (tile, face) = (super::key_tile(key), super::key_face(key));
                            if (tiled && tiles.tile_of(ray.at(t)) != tile) || face.is_some_and(|f| f != part) {
                                continue;
                            }
                            Hit { t, object: o, part }
                        }
                    };
                    let ((d, r), (rho, tex)) = super::frame::with_exact(it, tracer, &ray, hit, (d, r), &mut run.counts);
                    let v = rho * d + r;
                    if let Some(rec) = run.records.as_mut() {
                        let parts = it.relight.as_ref().map(|rl| rl.parts(cell.local(q), rho));
                        rec.interpolated(px, hit, v, tex * d, served, parts.as_ref().map(|p| &p[..]));
                    }
                    v
                } else {
                    m.diffuse * d + r
                };
                it.touch(self.frame);
                run.proven += it.proven as usize;
                run.partial += (it.exact != 0) as usize;
                run.settle(px, v, PixelClass::Interpolated, served);
                done[(px - lattice.y0 * w) as usize] = true;
            }
        }
    }

    /// Whether nothing but o can stand between the eye and the part of an
    /// interpolant's hit region inside the cone (3): the objects whose boxes
    /// meet the shaft from the eye to the region, found once per sight (at
    /// most `EYE_OBJECTS` kept), each tested against the cone.
    fn sees_clear(&self, it: &linetree::Interpolant, o: u32, cone: &Cone) -> bool {
        let near = it.eye_objects(self.sight, || {
            let shaft = crate::geometry::Shaft::new(Aabb::new(cone.eye, cone.eye), it.hits);
            let (mut objects, mut n) = ([0; linetree::EYE_OBJECTS], 0usize);
            self.index.query(&shaft.bounds, |b| {
                if b != o && shaft.overlaps(&self.index.bounds(b)) {
                    if n < objects.len() {
                        objects[n] = b;
                    }
                    n += 1;
                }
                n <= objects.len()
            });
            (n <= objects.len()).then_some((objects, n as u32))
        });
        near.is_some_and(|(near, n)| !near[..n as usize].iter().any(|&b| cone.meets(&self.index.bounds(b))))
    }
}
