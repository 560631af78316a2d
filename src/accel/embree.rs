//! The Embree backend: analytic primitives as one user geometry whose
//! callbacks run our exact intersectors (hits are exact, not tessellated);
//! meshes as native triangle geometry.

use super::{Accel, Backend, Geometry, Hit};
use crate::ffi::embree::{CommittedScene, Device, EmbreeError, RawHit, SceneBuilder, UserGeometry};
use crate::geometry::Shape;
use crate::math::{Aabb, Ray};
use std::sync::Arc;

/// The non-mesh objects, as Embree's user primitives (`objects` index
/// `geometry.prims`).
struct Analytic {
    geometry: Arc<Geometry>,
    objects: Vec<u32>,
}

impl UserGeometry for Analytic {
    fn count(&self) -> u32 {
        self.objects.len() as u32
    }
    fn bounds(&self, prim: u32) -> Aabb {
        super::traversal_bounds(self.geometry.prims[self.objects[prim as usize] as usize].bounds())
    }
    fn intersect(&self, prim: u32, ray: &Ray) -> Option<(f32, u32)> {
        self.geometry.prims[self.objects[prim as usize] as usize].intersect(ray)
    }
    fn occluded(&self, prim: u32, ray: &Ray) -> bool {
        self.intersect(prim, ray).is_some()
    }
}

pub struct EmbreeAccel {
    scene: CommittedScene,
    /// Object slot of each Embree geometry id; for the user geometry,
    /// primitive ids index `analytic` instead.
    geom_object: Vec<Option<u32>>,
    analytic_geom: Option<u32>,
    analytic: Arc<Analytic>,
    device: Device,
}

impl EmbreeAccel {
    pub fn new(geometry: Arc<Geometry>) -> Result<Self, EmbreeError> {
        let device = Device::shared()?;
        let mut builder = SceneBuilder::new(&device)?;
        let mut geom_object = Vec::new();
        let mut objects = Vec::new();
        for (i, p) in geometry.prims.iter().enumerate() {
            let slot = geometry.slots[i];
            if let Shape::Mesh(m) = &p.shape {
                let vertices: Vec<[f32; 3]> = m.triangles.iter().flat_map(|t| t.p.map(|v| v.to_array())).collect();
                let indices: Vec<[u32; 3]> =
                    (0..m.triangles.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
                let id = builder.add_triangles(&vertices, &indices)? as usize;
                geom_object.resize(geom_object.len().max(id + 1), None);
                geom_object[id] = Some(slot);
            } else {
                objects.push(i as u32);
            }
        }
        let analytic = Arc::new(Analytic { geometry, objects });
        let analytic_geom = if analytic.objects.is_empty() { None } else { Some(builder.add_user(analytic.clone())?) };
        let scene = builder.commit()?;
        Ok(EmbreeAccel { scene, geom_object, analytic_geom, analytic, device })
    }

    pub fn embree_version(&self) -> u32 {
        self.device.version()
    }

    #[inline]
    fn to_hit(&self, h: RawHit) -> Hit {
        let object = if Some(h.geom) == self.analytic_geom {
            self.analytic.geometry.slots[self.analytic.objects[h.prim as usize] as usize]
        } else {
            self.geom_object[h.geom as usize].expect("Embree reports only geometry we attached")
        };
        Hit { t: h.t, object, part: h.part }
    }
}

impl Accel for EmbreeAccel {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.scene.intersect(ray).map(|h| self.to_hit(h))
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.scene.occluded(ray)
    }
    fn occluder(&self, ray: &Ray) -> Option<Option<u32>> {
        self.scene.occluder(ray).map(|h| h.map(|h| self.to_hit(h).object))
    }
    fn intersect_many(&self, rays: &[Ray], hits: &mut [Option<Hit>], coherent: bool) {
        for (rays, hits) in rays.chunks(16).zip(hits.chunks_mut(16)) {
            let mut raw = [None; 16];
            self.scene.intersect_stream(rays, &mut raw[..rays.len()], coherent);
            for (h, r) in hits.iter_mut().zip(raw) {
                *h = r.map(|r| self.to_hit(r));
            }
        }
    }
    fn occluded_many(&self, rays: &[Ray], out: &mut [bool], coherent: bool) {
        self.scene.occluded_stream(rays, out, coherent);
    }
    fn backend(&self) -> Backend {
        Backend::Embree
    }
}
