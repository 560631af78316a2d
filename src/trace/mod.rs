//! The base Whitted ray tracer (Whitted 1980): point lights with hard
//! shadows (coloured through transparent occluders), Ward shading, mirror
//! reflection, refraction with total internal reflection, a depth limit and
//! a weight cut-off. It is the reference every interpolant is measured
//! against, and it records the ray trees the error predicate needs.
//!
//! Recording is a const generic: the plain render path compiles without it
//! and pays nothing.

pub mod log;
pub mod ray_tree;
pub mod shading;

use crate::accel::{Accel, Hit};
use crate::math::{Ray, max_abs};
use crate::scene::{Material, Scene};
use glam::Vec3;
use log::{Log, LogNode, NO_BLOCKER, NodeKind, light_bit};
use ray_tree::{BACKGROUND, Interner, OPAQUE, PiId, PiNode, RayTree};
use shading::{reflect, refract, ward};
use std::f32::consts::PI;

/// Rays cast, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayCounts {
    pub primary: u64,
    pub shadow: u64,
    pub reflected: u64,
    pub refracted: u64,
}

impl std::ops::AddAssign for RayCounts {
    fn add_assign(&mut self, o: RayCounts) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflected += o.reflected;
        self.refracted += o.refracted;
    }
}

/// Offset of a spawned ray's origin along the normal: proportional to the
/// magnitude of the coordinates, whose rounding error it must clear, so a
/// scene scaled by any factor renders the same up to scale. It depends on
/// the hit point (and the scene's size, `scale`) alone, never on where the
/// ray came from: then the radiance of a line is one function whichever
/// origin traces it, which interpolants need (an eye ray and a linetree
/// sample through one point must agree at a shadow edge). The floor, a
/// hundredth of the scene's size, clears the rounding of rays from afar
/// that hit points near 0.
#[inline]
pub fn spawn_offset(p: Vec3, scale: f32) -> f32 {
    1e-4 * max_abs(p).max(0.01 * scale).max(f32::MIN_POSITIVE)
}

/// How to trace: the scene and an acceleration structure over it.
pub struct Tracer<'a> {
    pub scene: &'a Scene,
    pub accel: &'a dyn Accel,
    /// Whether any material transmits: if none, shadow rays are any-hit.
    transparent: bool,
    /// The scene's size (`Scene::scale`), for offsets.
    pub scale: f32,
}

/// What shadow rays cast again at a first hit found (`Tracer::recast`):
/// fixed in size, since thousands are made at once.
#[derive(Clone, Copy, Debug)]
pub struct Recast {
    /// Radiance the clear ones add, their lights, and the part of each of
    /// the first `PARTS` lights.
    pub add: Vec3,
    pub clear: u32,
    pub parts: [Vec3; Recast::PARTS],
    /// What the diffuse basis (tex · D) gains.
    pub basis: Vec3,
    /// What blocked those still blocked (`LogNode::blockers`' form).
    pub blockers: [u32; 2],
}

impl Recast {
    /// Lights whose parts are kept: as many as frames keep per pixel.
    pub const PARTS: usize = crate::render::records::MAX_KEPT_LIGHTS;
    pub const NONE: Recast = Recast {
        add: Vec3::ZERO,
        clear: 0,
        parts: [Vec3::ZERO; Recast::PARTS],
        basis: Vec3::ZERO,
        blockers: [NO_BLOCKER; 2],
    };
}

/// Shadow-ray loop limit through transparent occluders.
const MAX_SHADOW_CROSSINGS: usize = 32;

impl<'a> Tracer<'a> {
    pub fn new(scene: &'a Scene, accel: &'a dyn Accel) -> Self {
        Tracer { scene, accel, transparent: scene.has_transparency(), scale: scene.scale() }
    }

    /// Radiance along a primary ray.
    pub fn radiance(&self, ray: &Ray, counts: &mut RayCounts) -> Vec3 {
        counts.primary += 1;
        let hit = self.accel.intersect(ray);
        self.shade::<false>(ray, hit, 0, Vec3::ONE, counts, None, None, None).0
    }

    /// Radiance of a primary ray whose first hit is already known (packets).
    pub fn radiance_hit(&self, ray: &Ray, hit: Option<Hit>, counts: &mut RayCounts) -> Vec3 {
        counts.primary += 1;
        self.shade::<false>(ray, hit, 0, Vec3::ONE, counts, None, None, None).0
    }

    /// Radiance of a primary ray with its first hit, logging what it
    /// depends on (`log`).
    pub fn radiance_logged(&self, ray: &Ray, hit: Option<Hit>, counts: &mut RayCounts, log: &mut Log) -> Vec3 {
        counts.primary += 1;
        self.shade::<false>(ray, hit, 0, Vec3::ONE, counts, None, Some(log), None).0
    }

    /// The hit at `t` on `object` that a primary ray had, found again: by
    /// the object's own test, which both backends run for every shape but
    /// a mesh (Embree intersects its triangles), else by the backend. None
    /// unless it is the same hit.
    pub fn hit_again(&self, ray: &Ray, object: u32, t: f32) -> Option<Hit> {
        let prim = &self.scene.object(object).prim;
        if !matches!(prim.shape, crate::geometry::Shape::Mesh(_))
            && let Some((th, part)) = prim.intersect(ray)
            && th == t
        {
            return Some(Hit { t, object, part });
        }
        self.accel.intersect(ray).filter(|h| h.object == object && h.t == t)
    }

    /// Shades the first hit of a primary ray (`hit`, as the tracer found
    /// it) again for a pixel whose value came from elsewhere and still
    /// holds but for shadow rays an edit freed: `choose` sees each shadow
    /// ray the tracer would cast, as it would cast it, and says whether to
    /// cast it again (`Some(true)`: something that blocked it is gone),
    /// leave it (`Some(false)`) or give up (`None`: the pixel is redone);
    /// `cast` casts one (`Accel::occluder`'s answer: what blocks it now).
    /// Returns the node a logged trace would write with its shadow rays not
    /// cast (each light it faces counted blocked, blocker unknown: the
    /// record an edit must test), whether the hit casts a reflected or
    /// refracted ray, and what the rays cast again let through. Opaque
    /// scenes only (`transparent()` false): a shadow ray is any-hit.
    pub fn reshade(
        &self,
        ray: &Ray,
        hit: Hit,
        mut choose: impl FnMut(usize, &Ray) -> Option<bool>,
        mut cast: impl FnMut(usize, &Ray) -> Option<Option<u32>>,
    ) -> Option<(LogNode, bool, Recast)> {
        debug_assert!(!self.transparent, "a shadow ray cast again is any-hit");
        let m = self.scene.material_of(hit.object);
        let fr = self.hit_frame(ray, hit);
        let mut node = LogNode::new(NodeKind::Hit, hit.object, ray.o, ray.d, hit.t);
        node.shadow = fr.above;
        let mut out = Recast::NONE;
        let mut d_sum = Vec3::ZERO;
        for (li, light) in self.scene.lights.iter().enumerate() {
            let Some((l, dist)) = fr.facing(m, light.position) else { continue };
            node.lights |= light_bit(li);
            node.block(li, None);
            let shadow = Ray::segment(fr.above, l, dist);
            if !choose(li, &shadow)? {
                continue;
            }
            match cast(li, &shadow) {
                Some(by) => log::note_blocker(&mut out.blockers, by),
                None => {
                    let (mut c, mut dl) = (Vec3::ZERO, Vec3::ZERO);
                    let (part, d) = fr.add_light(m, light, l, dist, Vec3::ONE, &mut c, &mut dl);
                    out.add += part;
                    d_sum += d;
                    out.clear |= light_bit(li);
                    if let Some(p) = out.parts.get_mut(li) {
                        *p = part;
                    }
                }
            }
        }
        if out.clear != 0 {
            out.basis = fr.tex * d_sum;
        }
        let (refr, refl) = fr.secondary(m, 0, Vec3::ONE, &self.scene.settings);
        Some((node, refr.is_some() || refl.is_some(), out))
    }

    /// Whether any material transmits.
    pub fn transparent(&self) -> bool {
        self.transparent
    }

    /// Radiance and ray tree of a ray.
    pub fn radiance_tree(&self, ray: &Ray, interner: &Interner, counts: &mut RayCounts) -> (Vec3, RayTree) {
        counts.primary += 1;
        let hit = self.accel.intersect(ray);
        let (c, t) = self.shade::<true>(ray, hit, 0, Vec3::ONE, counts, Some(interner), None, None);
        (c, t.expect("recording returns a tree"))
    }

    /// Radiance of a ray against one object alone (what an interpolant of
    /// that object samples): the first hit is on `object` (on the plane of
    /// its face `face`, if given: `Primitive::hit_on`), everything after it
    /// sees the whole scene.
    /// With `split`, each light's part goes there too (relighting).
    pub fn radiance_on(
        &self,
        ray: &Ray,
        object: u32,
        face: Option<u32>,
        interner: &Interner,
        counts: &mut RayCounts,
        split: Option<&mut LightSplit>,
    ) -> (Vec3, RayTree) {
        counts.primary += 1;
        let hit = self.scene.object(object).prim.hit_on(ray, face).map(|(t, part)| Hit { t, object, part });
        let (c, t) = self.shade::<true>(ray, hit, 0, Vec3::ONE, counts, Some(interner), None, split);
        (c, t.expect("recording returns a tree"))
    }

    #[allow(clippy::too_many_arguments)]
    fn trace<const REC: bool>(
        &self,
        ray: &Ray,
        depth: u32,
        weight: Vec3,
        counts: &mut RayCounts,
        it: Option<&Interner>,
        log: Option<&mut Log>,
        split: Option<&mut LightSplit>,
    ) -> (Vec3, Option<RayTree>) {
        let hit = self.accel.intersect(ray);
        self.shade::<REC>(ray, hit, depth, weight, counts, it, log, split)
    }

    /// Shades a ray with its first hit; with `log` (never with REC), appends
    /// the nodes of its tree and adds each light's part, weighted by the
    /// path, to the pixel's contributions; with `split`, adds the parts
    /// there.
    #[allow(clippy::too_many_arguments)]
    fn shade<const REC: bool>(
        &self,
        ray: &Ray,
        hit: Option<Hit>,
        depth: u32,
        weight: Vec3,
        counts: &mut RayCounts,
        it: Option<&Interner>,
        mut log: Option<&mut Log>,
        mut split: Option<&mut LightSplit>,
    ) -> (Vec3, Option<RayTree>) {
        debug_assert!(!(REC && log.is_some()), "a logged ray records no tree");
        let scene = self.scene;
        if let Some(lg) = log.as_mut() {
            let (kind, t, object) = match hit {
                Some(h) => (NodeKind::Hit, h.t, h.object),
                None => (NodeKind::Background, f32::INFINITY, BACKGROUND),
            };
            lg.nodes.push(LogNode::new(kind, object, ray.o, ray.d, t));
        }
        let Some(hit) = hit else {
            let tree = REC.then(|| {
                let pi = it.expect("interner").intern(PiNode {
                    object: BACKGROUND,
                    part: 0,
                    lights: vec![],
                    occluders: vec![],
                    reflected: None,
                    refracted: None,
                });
                RayTree {
                    pi,
                    origin: ray.o,
                    point: ray.o + ray.d,
                    normal: Vec3::ZERO,
                    uv: glam::Vec2::ZERO,
                    part: 0,
                    rho_d: Vec3::ZERO,
                    diffuse_light: Vec3::ZERO,
                    blockers: vec![],
                    reflected: None,
                    refracted: None,
                }
            });
            return (scene.settings.background, tree);
        };
        let obj = &scene.object(hit.object);
        let m = &scene.materials[obj.material];
        let fr = self.hit_frame(ray, hit);
        let (n, above, s, rho_d) = (fr.n, fr.above, fr.s, fr.rho_d);

        let mut color = scene.settings.ambient * rho_d;
        // D: what ρd multiplies (ambient and the diffuse lobe's E·cos/π).
        let mut diffuse_light = scene.settings.ambient;
        let mut lights = Vec::new();
        let mut occluders = Vec::new();
        let node = log.as_ref().map(|lg| lg.nodes.len() - 1);
        if let (Some(lg), Some(i)) = (log.as_mut(), node) {
            lg.nodes[i].shadow = above;
        }
        for (li, light) in scene.lights.iter().enumerate() {
            let Some((l, dist)) = fr.facing(m, light.position) else { continue };
            counts.shadow += 1;
            let shadow = Ray::segment(above, l, dist);
            let t = match log.as_mut() {
                // Logged: the light, the transparent objects its shadow ray
                // crossed, and what blocked it.
                Some(lg) => {
                    let at = node.expect("logged");
                    lg.nodes[at].lights |= light_bit(li);
                    if self.transparent {
                        lg.crossed.clear();
                        let t = self.transmittance::<true>(&shadow, li as u32, lg.crossed);
                        for &(_, o) in lg.crossed.iter() {
                            if scene.material_of(o).is_transparent() {
                                lg.nodes.push(LogNode::new(NodeKind::Filter, o, above, Vec3::ZERO, 0.0));
                            }
                        }
                        if t.max_element() <= 0.0 {
                            // The opaque object it ended on (none if filters
                            // alone took all its light: their nodes name them).
                            let by = lg.crossed.last().map(|c| c.1).filter(|&o| !scene.material_of(o).is_transparent());
                            lg.nodes[at].block(li, by);
                        }
                        t
                    } else {
                        match self.accel.occluder(&shadow) {
                            Some(by) => {
                                lg.nodes[at].block(li, by);
                                Vec3::ZERO
                            }
                            None => Vec3::ONE,
                        }
                    }
                }
                None => self.transmittance::<REC>(&shadow, li as u32, &mut occluders),
            };
            if t.max_element() <= 0.0 {
                continue;
            }
            if REC {
                lights.push(li as u32);
            }
            let (part, d) = fr.add_light(m, light, l, dist, t, &mut color, &mut diffuse_light);
            if let Some(sp) = split.as_deref_mut() {
                sp.add(li, depth, weight * part, d);
            }
            if let Some(lg) = log.as_mut()
                && let Some(c) = lg.contrib.get_mut(li)
            {
                *c += weight * part;
            }
        }
        if let Some(lg) = log.as_mut()
            && depth == 0
        {
            lg.basis = fr.tex * diffuse_light;
        }

        let (refr, refl) = fr.secondary(m, depth, weight, &scene.settings);
        let refracted = refr.map(|(r, w, k)| {
            counts.refracted += 1;
            let (c, tree) = self.trace::<REC>(&r, depth + 1, w, counts, it, log.as_deref_mut(), split.as_deref_mut());
            color += k * c;
            tree
        });
        let reflected = refl.map(|(r, w, k)| {
            counts.reflected += 1;
            let (c, tree) = self.trace::<REC>(&r, depth + 1, w, counts, it, log, split);
            color += k * c;
            tree
        });
        let (refracted, reflected) = (refracted.flatten(), reflected.flatten());
        debug_assert!(color.is_finite(), "non-finite radiance at {:?} on {}", s.p, obj.name);
        let tree = REC.then(|| {
            // A shadow ray's last occluder stops it if opaque: the node says
            // only that, the ray which object it was.
            let mut blockers = Vec::new();
            for o in occluders.iter_mut() {
                if !scene.materials[scene.object(o.1).material].is_transparent() {
                    blockers.push(*o);
                    o.1 = OPAQUE;
                }
            }
            blockers.sort_unstable();
            occluders.sort_unstable();
            occluders.dedup();
            let pi = it.expect("interner").intern(PiNode {
                object: hit.object,
                part: hit.part,
                lights,
                occluders,
                reflected: reflected.as_ref().map(|t: &RayTree| t.pi),
                refracted: refracted.as_ref().map(|t: &RayTree| t.pi),
            });
            RayTree {
                pi,
                origin: ray.o,
                point: s.p,
                normal: n,
                uv: s.uv,
                part: hit.part,
                rho_d,
                diffuse_light,
                blockers,
                reflected: reflected.map(Box::new),
                refracted: refracted.map(Box::new),
            }
        });
        (color, tree)
    }

    /// The shading frame of a hit, shared by the traced path and
    /// `radiance_along`, so that both compute one formula.
    fn hit_frame(&self, ray: &Ray, hit: Hit) -> HitFrame {
        let scene = self.scene;
        let obj = &scene.object(hit.object);
        let m = &scene.materials[obj.material];
        let s = obj.prim.surface(ray, hit.t, hit.part);
        let d = ray.d.normalize();
        // Face the normals toward the incoming ray: flat shapes are two-sided,
        // and a ray inside a transparent solid sees its inner side.
        let entering = d.dot(s.n) < 0.0;
        let ng = if entering { s.n } else { -s.n };
        let mut n = if entering { s.shading_n } else { -s.shading_n };
        if n.dot(ng) <= 0.0 {
            n = ng;
        }
        let off = spawn_offset(s.p, self.scale);
        let tex = match m.texture {
            Some(t) => scene.textures[t].eval(s.uv),
            None => Vec3::ONE,
        };
        // As `Scene::diffuse` has it.
        let rho_d = if m.texture.is_some() { m.diffuse * tex } else { m.diffuse };
        HitFrame { d, n, ng, off, entering, above: s.p + ng * off, tex, rho_d, s }
    }

    /// Radiance of a ray whose position-independent ray tree is known to be
    /// `pi`, as the error predicate proves it for every ray of a cell that
    /// passed its discontinuity tests: each arc is intersected with the
    /// tree's own object alone, lights the tree sees (shafts proved them
    /// clear) or has blocked (a convex shadow volume proved it) cast no
    /// shadow ray. None if the ray leaves the tree: it misses the object or
    /// hits another part, a light it saw turns away, or a light the corners
    /// saw facing away reaches it (that one is traced to find out). With
    /// `split`, each light's part goes there too.
    #[allow(clippy::too_many_arguments)]
    pub fn radiance_along(
        &self,
        ray: &Ray,
        face: Option<u32>,
        pi: PiId,
        interner: &Interner,
        depth: u32,
        weight: Vec3,
        counts: &mut RayCounts,
        mut split: Option<&mut LightSplit>,
        skip: u32,
    ) -> Option<Along> {
        let scene = self.scene;
        let node = interner.get(pi);
        if node.object == BACKGROUND {
            let radiance = scene.settings.background;
            return Some(Along { radiance, rho_d: Vec3::ZERO, diffuse_light: Vec3::ZERO });
        }
        let obj = &scene.object(node.object);
        let (t, part) = obj.prim.hit_on(ray, face)?;
        if part != node.part {
            return None;
        }
        let m = &scene.materials[obj.material];
        let fr = self.hit_frame(ray, Hit { t, object: node.object, part });
        let mut color = scene.settings.ambient * fr.rho_d;
        let mut diffuse_light = scene.settings.ambient;
        let mut scratch = Vec::new();
        for (li, light) in scene.lights.iter().enumerate() {
            if li < 32 && skip & (1 << li) != 0 {
                continue;
            }
            let seen = node.lights.binary_search(&(li as u32)).is_ok();
            let Some((l, dist)) = fr.facing(m, light.position) else {
                if seen {
                    return None;
                }
                continue;
            };
            let met = node.occluders.iter().any(|o| o.0 == li as u32);
            let t = match (seen, met) {
                (true, false) => Vec3::ONE,
                (false, true) => continue,
                // Coloured by transparent occluders, or unknown: trace it.
                _ => {
                    counts.shadow += 1;
                    let t = self.transmittance::<false>(&Ray::segment(fr.above, l, dist), li as u32, &mut scratch);
                    if seen != (t.max_element() > 0.0) {
                        return None;
                    }
                    t
                }
            };
            if t.max_element() > 0.0 {
                let (part, d) = fr.add_light(m, light, l, dist, t, &mut color, &mut diffuse_light);
                if let Some(sp) = split.as_deref_mut() {
                    sp.add(li, depth, weight * part, d);
                }
            }
        }
        // The same secondary rays the traced path casts, along the tree's
        // children (a child the tree lacks, or has extra, leaves it).
        let (refr, refl) = fr.secondary(m, depth, weight, &scene.settings);
        let (refracted, reflected) = (refr.is_some(), refl.is_some());
        for (ray, child) in [(refr, node.refracted), (refl, node.reflected)] {
            if let Some((r, w, k)) = ray {
                color += k * self
                    .radiance_along(&r, None, child?, interner, depth + 1, w, counts, split.as_deref_mut(), 0)?
                    .radiance;
            }
        }
        (reflected == node.reflected.is_some() && refracted == node.refracted.is_some()).then_some(Along {
            radiance: color,
            rho_d: fr.rho_d,
            diffuse_light,
        })
    }

    /// What the lights in `lights` (a mask) add at an eye ray's first hit,
    /// each through its own shadow ray: the radiance and the light it
    /// reflects diffusely (the terms a partial interpolant leaves out).
    /// Whether any material transmits (shadow rays then cross what they
    /// meet, and are not any-hit).
    pub fn transmits(&self) -> bool {
        self.transparent
    }

    pub fn direct(&self, ray: &Ray, hit: Hit, lights: u32, counts: &mut RayCounts) -> (Vec3, Vec3) {
        self.direct_among(ray, hit, lights, None, counts).0
    }

    /// `direct`, where every object a shadow ray of these lights could meet
    /// is known to be among `objects` (analytic and opaque, `ShadowList`):
    /// each ray asks their own intersectors, as the backend would, instead of
    /// a traversal. The same answers: the backends call the same ones. Also
    /// gives the hit's ρd and texture factor (`Scene::diffuse`'s), found on
    /// the way.
    pub fn direct_among(
        &self,
        ray: &Ray,
        hit: Hit,
        lights: u32,
        objects: Option<&[u32]>,
        counts: &mut RayCounts,
    ) -> ((Vec3, Vec3), (Vec3, Vec3)) {
        let scene = self.scene;
        let m = scene.material_of(hit.object);
        let fr = self.hit_frame(ray, hit);
        let (mut color, mut diffuse_light) = (Vec3::ZERO, Vec3::ZERO);
        let mut scratch = Vec::new();
        for (li, light) in scene.lights.iter().enumerate().take(32).filter(|(li, _)| lights & (1 << li) != 0) {
            let Some((l, dist)) = fr.facing(m, light.position) else { continue };
            counts.shadow += 1;
            let shadow = Ray::segment(fr.above, l, dist);
            let t = match objects {
                Some(list) if !self.transparent => {
                    let blocked = list.iter().any(|&o| scene.object(o).prim.intersect(&shadow).is_some());
                    if blocked { Vec3::ZERO } else { Vec3::ONE }
                }
                _ => self.transmittance::<false>(&shadow, li as u32, &mut scratch),
            };
            if t.max_element() > 0.0 {
                fr.add_light(m, light, l, dist, t, &mut color, &mut diffuse_light);
            }
        }
        ((color, diffuse_light), (fr.rho_d, fr.tex))
    }

    /// Light transmitted along a shadow segment: 1 if clear, 0 if an opaque
    /// object blocks it, otherwise the product of the transmittances of
    /// the transparent solids it meets, once each, and of the open surfaces
    /// (a mesh, a tube), once per crossing. Records occluders when asked.
    ///
    /// Once per solid met, not per surface entered: where a solid's exit
    /// and another's entry lie within the spawn offset of each other, the
    /// step past the first skips the second's entry (two glass solids that
    /// interpenetrate: a stress run of random scenes found such a pixel
    /// 1/T too bright, against interpolants that were right), and a ray
    /// that meets a solid's surface has crossed it. So the transmittance is
    /// the occluders' own (`PiNode::occluders`), which the error predicate
    /// takes it to be.
    fn transmittance<const REC: bool>(&self, shadow: &Ray, light: u32, occluders: &mut Vec<(u32, u32)>) -> Vec3 {
        if !self.transparent {
            // Any-hit is enough when nothing transmits; a recorded ray that
            // is blocked then finds its nearest occluder below.
            let blocked = self.accel.occluded(shadow);
            if !REC || !blocked {
                return if blocked { Vec3::ZERO } else { Vec3::ONE };
            }
        }
        let mut t = Vec3::ONE;
        let mut ray = *shadow;
        let (mut solids, mut n) = ([0u32; MAX_SHADOW_CROSSINGS], 0);
        // A surface met: false if it blocks the light.
        let mut cross = |object: u32, t: &mut Vec3| {
            if REC {
                occluders.push((light, object));
            }
            let m: &Material = &self.scene.materials[self.scene.object(object).material];
            if !m.is_transparent() {
                return false;
            }
            if !self.scene.object(object).prim.is_solid() {
                *t *= m.transmit;
            } else if !solids[..n].contains(&object) && n < solids.len() {
                (solids[n], n) = (object, n + 1);
                *t *= m.transmit;
            }
            true
        };
        for _ in 0..MAX_SHADOW_CROSSINGS {
            let Some(h) = self.accel.intersect(&ray) else { return t };
            if !cross(h.object, &mut t) {
                return Vec3::ZERO;
            }
            let p = ray.at(h.t);
            let step = spawn_offset(p, self.scale);
            let remaining = ray.tmax - h.t - step;
            let next = p + ray.d * step;
            // The step skips what lies within it: where another solid's
            // surface does (a glass ball's exit into an opaque post that
            // holds the light, 4e-5 on: a stress run found the light let
            // through), looking back from past it finds that surface.
            let gap = step.min(ray.tmax - h.t);
            if gap > 0.0 {
                let back = Ray::segment(p + ray.d * gap, -ray.d, gap);
                if let Some(b) = self.accel.intersect(&back).filter(|b| b.object != h.object)
                    && !cross(b.object, &mut t)
                {
                    return Vec3::ZERO;
                }
            }
            if remaining <= 0.0 {
                return t;
            }
            ray = Ray::segment(next, ray.d, remaining);
        }
        t
    }
}

/// Lights whose parts an interpolant keeps for relighting (beyond, an
/// edit of a light's brightness rebuilds what sees it).
pub const MAX_SPLIT_LIGHTS: usize = 4;

/// Each light's part of a ray's radiance (Whitted radiance is linear in
/// every light's emission): `part[l]` the whole of it, weighted along the
/// tree, and `d[l]` its part of the first hit's D (what ρd multiplies).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightSplit {
    pub part: [Vec3; MAX_SPLIT_LIGHTS],
    pub d: [Vec3; MAX_SPLIT_LIGHTS],
}

impl LightSplit {
    fn add(&mut self, light: usize, depth: u32, part: Vec3, d: Vec3) {
        if light < MAX_SPLIT_LIGHTS {
            self.part[light] += part;
            if depth == 0 {
                self.d[light] += d;
            }
        }
    }
}

/// Radiance along a known ray tree, with the first hit's ρd and D.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Along {
    pub radiance: Vec3,
    pub rho_d: Vec3,
    pub diffuse_light: Vec3,
}

/// Where a ray hit and how it is lit: the frame both shading paths share.
struct HitFrame {
    s: crate::geometry::Surface,
    /// Unit ray direction.
    d: Vec3,
    /// Shading and geometric normals, facing the ray.
    n: Vec3,
    ng: Vec3,
    /// Spawn offset and the point above the surface rays leave from.
    off: f32,
    above: Vec3,
    entering: bool,
    /// The texture's value at the hit (1 without one), and ρd.
    tex: Vec3,
    rho_d: Vec3,
}

/// A secondary ray to cast: the ray, its weight in the pixel, and the
/// factor its radiance enters this hit's with.
type Secondary = Option<(Ray, Vec3, Vec3)>;

impl HitFrame {
    /// The refracted and the reflected ray of this hit, if any: none past
    /// the depth limit or below the weight cut-off, no reflection off a
    /// surface that does not reflect, and under total internal reflection
    /// the transmitted part reflects.
    fn secondary(
        &self,
        m: &Material,
        depth: u32,
        weight: Vec3,
        settings: &crate::scene::Settings,
    ) -> (Secondary, Secondary) {
        if depth >= settings.max_depth {
            return (None, None);
        }
        let mut kr = m.reflect;
        let mut refracted = None;
        if m.is_transparent() {
            let eta = if self.entering { 1.0 / m.ior } else { m.ior };
            match refract(self.d, self.n, eta) {
                None => kr += m.transmit,
                Some(t_dir) => {
                    let w = weight * m.transmit;
                    if w.max_element() > settings.min_weight {
                        refracted = Some((Ray::new(self.s.p - self.ng * self.off, t_dir), w, m.transmit));
                    }
                }
            }
        }
        let w = weight * kr;
        let reflected = (kr.max_element() > 0.0 && w.max_element() > settings.min_weight)
            .then(|| (Ray::new(self.above, reflect(self.d, self.n)), w, kr));
        (refracted, reflected)
    }

    /// Direction and distance to a light that can light this hit at all:
    /// in front of the surface, seen from the front, by a material that
    /// reflects some light (not a black texel: D must not depend on it).
    fn facing(&self, m: &Material, position: Vec3) -> Option<(Vec3, f32)> {
        let to_light = position - self.above;
        let dist = to_light.length();
        if dist <= 0.0 {
            return None;
        }
        let l = to_light / dist;
        let v = -self.d;
        if self.n.dot(l) <= 0.0 || self.ng.dot(l) <= 0.0 || self.n.dot(v) <= 0.0 {
            return None;
        }
        if m.diffuse.max_element() <= 0.0 && m.specular.max_element() <= 0.0 {
            return None;
        }
        Some((l, dist))
    }

    /// Adds a light's contribution, transmitted by t, to the radiance and
    /// to D; returns what it added to each.
    #[allow(clippy::too_many_arguments)]
    fn add_light(
        &self,
        m: &Material,
        light: &crate::scene::Light,
        l: Vec3,
        dist: f32,
        t: Vec3,
        color: &mut Vec3,
        diffuse_light: &mut Vec3,
    ) -> (Vec3, Vec3) {
        let f = ward(self.n, l, -self.d, self.rho_d, m.specular, m.roughness);
        let e = light.emission() * (PI * light.falloff(dist)) * t;
        let part = f * e * self.n.dot(l);
        let d = e * (self.n.dot(l) / PI);
        *color += part;
        *diffuse_light += d;
        (part, d)
    }
}

#[cfg(test)]
mod tests;
