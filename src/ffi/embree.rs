//! Safe Embree: a device, a scene under construction, and a committed scene
//! (the only one that can be queried — a typestate, as in embree-rs). Device
//! errors arrive through Embree's error callback and come back as `Err`.

use super::sys;
use crate::math::{Aabb, Ray};
use glam::Vec3;
use std::ffi::{CStr, CString, c_void};
use std::ptr::NonNull;
use std::sync::Arc;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EmbreeError(pub String);

impl std::fmt::Display for EmbreeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Embree: {}", self.0)
    }
}
impl std::error::Error for EmbreeError {}

/// Analytic primitives Embree calls back into (user geometry).
pub trait UserGeometry: Send + Sync + 'static {
    fn count(&self) -> u32;
    fn bounds(&self, prim: u32) -> Aabb;
    /// Closest hit in (ray.tmin, ray.tmax): (t, part).
    fn intersect(&self, prim: u32, ray: &Ray) -> Option<(f32, u32)>;
    fn occluded(&self, prim: u32, ray: &Ray) -> bool;
}

struct DeviceHandle(NonNull<sys::rt_device>);
// Safety: Embree devices are thread-safe; the shim guards its error state.
unsafe impl Send for DeviceHandle {}
unsafe impl Sync for DeviceHandle {}

impl Drop for DeviceHandle {
    fn drop(&mut self) {
        // Safety: the handle came from rt_device_new and is freed once.
        unsafe { sys::rt_device_free(self.0.as_ptr()) }
    }
}

#[derive(Clone)]
pub struct Device(Arc<DeviceHandle>);

impl Device {
    pub fn new() -> Result<Device, EmbreeError> {
        let config = CString::new("").expect("no NUL");
        let mut buf = [0 as std::ffi::c_char; 512];
        // Safety: config is NUL-terminated; buf is writable for its length.
        let dev = unsafe { sys::rt_device_new(config.as_ptr(), buf.as_mut_ptr(), buf.len()) };
        match NonNull::new(dev) {
            Some(p) => Ok(Device(Arc::new(DeviceHandle(p)))),
            // Safety: the shim NUL-terminates the message.
            None => Err(EmbreeError(unsafe { CStr::from_ptr(buf.as_ptr()) }.to_string_lossy().into_owned())),
        }
    }

    /// The process's device, made at the first call (Embree asks for one
    /// per application: each new device starts its own task threads, and
    /// an edit session rebuilt its scene on a new one at every edit). A
    /// failure is not kept: the next call tries again.
    pub fn shared() -> Result<Device, EmbreeError> {
        use std::sync::Mutex;
        static SHARED: Mutex<Option<Device>> = Mutex::new(None);
        let mut d = SHARED.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(dev) = d.as_ref() {
            return Ok(dev.clone());
        }
        let dev = Device::new()?;
        *d = Some(dev.clone());
        Ok(dev)
    }

    /// Embree's version, e.g. 31305 for 3.13.5.
    pub fn version(&self) -> u32 {
        // Safety: a live device handle.
        unsafe { sys::rt_device_version(self.0.0.as_ptr()) as u32 }
    }

    /// The pending error, if any (cleared by reading it).
    fn take_error(&self) -> Option<EmbreeError> {
        let mut buf = [0 as std::ffi::c_char; 1024];
        // Safety: a live device; buf is writable for its length.
        let code = unsafe { sys::rt_device_take_error(self.0.0.as_ptr(), buf.as_mut_ptr(), buf.len()) };
        // Safety: the shim NUL-terminates what it writes.
        (code != 0).then(|| {
            EmbreeError(format!("{} (error {code})", unsafe { CStr::from_ptr(buf.as_ptr()) }.to_string_lossy()))
        })
    }
}

struct SceneHandle {
    ptr: NonNull<sys::rt_scene>,
    _device: Device,
    // Keeps the callback targets alive as long as Embree may call them.
    _user: Vec<Arc<dyn std::any::Any + Send + Sync>>,
}
// Safety: a committed Embree scene may be queried from any thread.
unsafe impl Send for SceneHandle {}
unsafe impl Sync for SceneHandle {}

impl Drop for SceneHandle {
    fn drop(&mut self) {
        // Safety: created by rt_scene_new and freed once, before _user drops.
        unsafe { sys::rt_scene_free(self.ptr.as_ptr()) }
    }
}

/// A scene being built.
pub struct SceneBuilder {
    handle: SceneHandle,
}

/// A committed scene: the only kind that answers queries.
pub struct CommittedScene {
    handle: SceneHandle,
}

unsafe extern "C" fn bounds_cb<T: UserGeometry>(user: *const c_void, prim: u32, lo: *mut f32, hi: *mut f32) {
    // Safety: `user` is the Arc<T> registered with this geometry, alive for
    // the scene's lifetime; lo and hi point to three floats each (shim).
    let g = unsafe { &*(user as *const T) };
    let b = g.bounds(prim);
    unsafe {
        std::ptr::copy_nonoverlapping(b.min.to_array().as_ptr(), lo, 3);
        std::ptr::copy_nonoverlapping(b.max.to_array().as_ptr(), hi, 3);
    }
}

#[inline]
unsafe fn read_ray(org: *const f32, dir: *const f32, tnear: f32, tfar: f32) -> Ray {
    // Safety: the shim passes arrays of three floats.
    let (o, d) = unsafe { (std::slice::from_raw_parts(org, 3), std::slice::from_raw_parts(dir, 3)) };
    Ray { o: Vec3::from_slice(o), d: Vec3::from_slice(d), tmin: tnear, tmax: tfar }
}

unsafe extern "C" fn intersect_cb<T: UserGeometry>(
    user: *const c_void,
    prim: u32,
    org: *const f32,
    dir: *const f32,
    tnear: f32,
    tfar: f32,
    part: *mut u32,
) -> f32 {
    // Safety: as in bounds_cb; `part` points to one writable u32.
    let g = unsafe { &*(user as *const T) };
    let ray = unsafe { read_ray(org, dir, tnear, tfar) };
    match g.intersect(prim, &ray) {
        Some((t, p)) => {
            unsafe { *part = p };
            t
        }
        None => f32::INFINITY,
    }
}

unsafe extern "C" fn occluded_cb<T: UserGeometry>(
    user: *const c_void,
    prim: u32,
    org: *const f32,
    dir: *const f32,
    tnear: f32,
    tfar: f32,
) -> i32 {
    // Safety: as in bounds_cb.
    let g = unsafe { &*(user as *const T) };
    let ray = unsafe { read_ray(org, dir, tnear, tfar) };
    g.occluded(prim, &ray) as i32
}

impl SceneBuilder {
    pub fn new(device: &Device) -> Result<SceneBuilder, EmbreeError> {
        // Safety: a live device.
        let ptr = unsafe { sys::rt_scene_new(device.0.0.as_ptr()) };
        let ptr =
            NonNull::new(ptr).ok_or_else(|| device.take_error().unwrap_or(EmbreeError("rtcNewScene failed".into())))?;
        Ok(SceneBuilder { handle: SceneHandle { ptr, _device: device.clone(), _user: Vec::new() } })
    }

    fn check(&self, id: u32) -> Result<u32, EmbreeError> {
        if id == sys::RT_INVALID_ID {
            Err(self.handle._device.take_error().unwrap_or(EmbreeError("cannot create geometry".into())))
        } else {
            Ok(id)
        }
    }

    /// Adds `geometry.count()` analytic primitives; returns the geometry id.
    pub fn add_user<T: UserGeometry>(&mut self, geometry: Arc<T>) -> Result<u32, EmbreeError> {
        let user = Arc::as_ptr(&geometry) as *const c_void;
        // Safety: the callbacks match the shim's signatures; `user` stays
        // valid because the scene keeps the Arc until it is freed.
        let id = unsafe {
            sys::rt_scene_add_user(
                self.handle.ptr.as_ptr(),
                geometry.count(),
                user,
                Some(bounds_cb::<T>),
                Some(intersect_cb::<T>),
                Some(occluded_cb::<T>),
            )
        };
        self.handle._user.push(geometry);
        self.check(id)
    }

    /// Adds a triangle mesh (copied); returns the geometry id.
    pub fn add_triangles(&mut self, vertices: &[[f32; 3]], indices: &[[u32; 3]]) -> Result<u32, EmbreeError> {
        if let Some(bad) = indices.iter().flatten().find(|&&i| i as usize >= vertices.len()) {
            return Err(EmbreeError(format!("triangle index {bad} out of range ({} vertices)", vertices.len())));
        }
        // Safety: the slices are valid for the lengths given; the shim copies.
        let id = unsafe {
            sys::rt_scene_add_triangles(
                self.handle.ptr.as_ptr(),
                vertices.as_ptr() as *const f32,
                vertices.len(),
                indices.as_ptr() as *const u32,
                indices.len(),
            )
        };
        self.check(id)
    }

    /// Builds the BVH. Embree reports a failed commit only through the error
    /// callback, so the error state is read here.
    pub fn commit(self) -> Result<CommittedScene, EmbreeError> {
        // Safety: a live scene handle, not yet queried from any thread.
        let code = unsafe { sys::rt_scene_commit(self.handle.ptr.as_ptr()) };
        let err = self.handle._device.take_error();
        match (code, err) {
            (0, None) => Ok(CommittedScene { handle: self.handle }),
            (_, Some(e)) => Err(e),
            (c, None) => Err(EmbreeError(format!("rtcCommitScene failed (error {c})"))),
        }
    }
}

/// Rays per call of the stream functions.
const PACKET: usize = 16;

/// A hit as Embree reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawHit {
    pub t: f32,
    pub geom: u32,
    pub prim: u32,
    pub part: u32,
}

/// Up to PACKET rays in the shim's layout, on the stack.
fn packet(rays: &[Ray]) -> [sys::rt_ray; PACKET] {
    let mut rs = [sys::rt_ray::default(); PACKET];
    for (d, r) in rs.iter_mut().zip(rays) {
        *d = to_sys(r);
    }
    rs
}

#[inline]
fn to_sys(r: &Ray) -> sys::rt_ray {
    sys::rt_ray { org: r.o.to_array(), tnear: r.tmin, dir: r.d.to_array(), tfar: r.tmax }
}

impl CommittedScene {
    pub fn intersect(&self, ray: &Ray) -> Option<RawHit> {
        let r = to_sys(ray);
        let mut h = sys::rt_hit::default();
        // Safety: a committed scene; r and h are valid for the call.
        unsafe { sys::rt_intersect1(self.handle.ptr.as_ptr(), &r, &mut h) };
        (h.geom != sys::RT_INVALID_ID).then_some(RawHit { t: h.t, geom: h.geom, prim: h.prim, part: h.part })
    }

    pub fn occluded(&self, ray: &Ray) -> bool {
        let r = to_sys(ray);
        // Safety: a committed scene; r is valid for the call.
        unsafe { sys::rt_occluded1(self.handle.ptr.as_ptr(), &r) != 0 }
    }

    /// Whether the ray is blocked, and by what if the shim could tell
    /// (some occluder, not necessarily the nearest; `t` is not set).
    pub fn occluder(&self, ray: &Ray) -> Option<Option<RawHit>> {
        let r = to_sys(ray);
        let mut h = sys::rt_hit::default();
        // Safety: a committed scene; r and h are valid for the call.
        let blocked = unsafe { sys::rt_occluder1(self.handle.ptr.as_ptr(), &r, &mut h) } != 0;
        blocked.then(|| {
            (h.geom != sys::RT_INVALID_ID).then_some(RawHit { t: h.t, geom: h.geom, prim: h.prim, part: h.part })
        })
    }

    /// Traces rays in 16-wide packets.
    pub fn intersect_stream(&self, rays: &[Ray], hits: &mut [Option<RawHit>], coherent: bool) {
        assert_eq!(rays.len(), hits.len(), "one hit slot per ray");
        // Packets of at most PACKET on the stack: callers cast 16 at a
        // time, and a heap buffer per packet was 1% of a frame.
        for (rays, hits) in rays.chunks(PACKET).zip(hits.chunks_mut(PACKET)) {
            let rs = packet(rays);
            let mut hs = [sys::rt_hit::default(); PACKET];
            // Safety: both buffers hold at least rays.len() elements.
            unsafe {
                sys::rt_intersect_stream(
                    self.handle.ptr.as_ptr(),
                    rs.as_ptr(),
                    hs.as_mut_ptr(),
                    rays.len(),
                    coherent as i32,
                )
            };
            for (out, h) in hits.iter_mut().zip(&hs) {
                *out = (h.geom != sys::RT_INVALID_ID).then_some(RawHit {
                    t: h.t,
                    geom: h.geom,
                    prim: h.prim,
                    part: h.part,
                });
            }
        }
    }

    pub fn occluded_stream(&self, rays: &[Ray], out: &mut [bool], coherent: bool) {
        assert_eq!(rays.len(), out.len(), "one result slot per ray");
        for (rays, out) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
            let rs = packet(rays);
            let mut o = [0u8; PACKET];
            // Safety: both buffers hold at least rays.len() elements.
            unsafe {
                sys::rt_occluded_stream(
                    self.handle.ptr.as_ptr(),
                    rs.as_ptr(),
                    o.as_mut_ptr(),
                    rays.len(),
                    coherent as i32,
                )
            };
            for (d, s) in out.iter_mut().zip(o) {
                *d = s != 0;
            }
        }
    }
}
