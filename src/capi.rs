//! The C API (`ffi/retrace.h`, generated from this file by cbindgen).
//!
//! - Handles are opaque tokens, not pointers: each names a registry entry
//!   and is never reused, so a null, forged or freed handle is an error
//!   (`RETRACE_INVALID_HANDLE`), never a dangling dereference.
//! - Every function returns a `retrace_status`; `retrace_last_error` copies
//!   the calling thread's last error message.
//! - No panic crosses the boundary: each body runs under `catch_unwind`.
//! - Thread safety: calls on one session are serialised by a lock; distinct
//!   sessions render in parallel.
#![allow(unsafe_code)]
#![allow(non_camel_case_types)]

use crate::accel::Backend;
use crate::scene::{Edit, EditScript, LightChange, MaterialChange, Motion, ObjectId, Scene, Selector, ViewChange};
use crate::session::{EditReport, Session, SessionError};
use glam::Vec3;
use std::cell::RefCell;
use std::collections::HashMap;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, LazyLock, Mutex};

/// Result of every call.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum retrace_status {
    RETRACE_OK = 0,
    /// A required pointer argument was NULL.
    RETRACE_NULL_POINTER = 1,
    /// The session handle is NULL, unknown or already freed.
    RETRACE_INVALID_HANDLE = 2,
    /// A value is out of range or not valid UTF-8.
    RETRACE_INVALID_ARGUMENT = 3,
    /// The scene did not load (the message names file, line and column).
    RETRACE_SCENE_ERROR = 4,
    /// An image could not be written.
    RETRACE_IO_ERROR = 5,
    /// The ray-tracing backend failed (Embree's message).
    RETRACE_BACKEND_ERROR = 6,
    /// The caller's buffer is smaller than width × height × channels.
    RETRACE_BUFFER_TOO_SMALL = 7,
    /// No object has the given name.
    RETRACE_UNKNOWN_OBJECT = 8,
    /// Statistics were asked for before any frame was rendered.
    RETRACE_NO_FRAME = 9,
    /// An internal error (a bug): the session is still usable.
    RETRACE_INTERNAL_ERROR = 10,
}

use retrace_status::*;

/// Opaque session handle.
pub struct retrace_session {
    _private: [u8; 0],
}

/// Ray-tracing backends for `retrace_session_set_backend`.
pub const RETRACE_BACKEND_EMBREE: u32 = 0;
pub const RETRACE_BACKEND_BVH: u32 = 1;

/// Statistics of the last frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct retrace_stats {
    pub width: u32,
    pub height: u32,
    /// Wall-clock seconds of the render.
    pub seconds: f64,
    pub primary_rays: u64,
    pub shadow_rays: u64,
    pub reflected_rays: u64,
    pub refracted_rays: u64,
    /// Primitives as the acceleration structure counts them.
    pub primitives: u64,
    /// Fraction of pixels interpolated (0 without interpolation).
    pub interpolated_fraction: f64,
    /// Interpolants held after the frame.
    pub interpolants: u64,
    /// Bytes of interpolants and linetrees held after the frame.
    pub interpolant_bytes: u64,
}

type Shared = Arc<Mutex<Session>>;

static SESSIONS: LazyLock<Mutex<HashMap<u64, Shared>>> = LazyLock::new(|| Mutex::new(HashMap::new()));
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

type Failure = (retrace_status, String);

fn set_error(msg: &str) {
    LAST_ERROR.with(|e| *e.borrow_mut() = msg.to_string());
}

/// Runs a call body inside the panic boundary and records its error.
fn guard(f: impl FnOnce() -> Result<(), Failure>) -> retrace_status {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => {
            set_error("");
            RETRACE_OK
        }
        Ok(Err((code, msg))) => {
            set_error(&msg);
            code
        }
        Err(p) => {
            let what = p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned());
            set_error(&format!("internal error: {}", what.unwrap_or_else(|| "panic".into())));
            RETRACE_INTERNAL_ERROR
        }
    }
}

fn lookup(handle: *const retrace_session) -> Result<Shared, Failure> {
    let id = handle as usize as u64;
    let map = SESSIONS.lock().unwrap_or_else(|p| p.into_inner());
    map.get(&id).cloned().ok_or_else(|| {
        let why =
            if handle.is_null() { "session handle is NULL" } else { "session handle is unknown or already freed" };
        (RETRACE_INVALID_HANDLE, why.to_string())
    })
}

fn with_session<T>(
    handle: *const retrace_session,
    f: impl FnOnce(&mut Session) -> Result<T, Failure>,
) -> Result<T, Failure> {
    let s = lookup(handle)?;
    // A panic inside an earlier call poisons the lock; the session's state
    // is still consistent (every mutation completes before a render).
    let mut guard = s.lock().unwrap_or_else(|p| p.into_inner());
    f(&mut guard)
}

fn session_failure(e: SessionError) -> Failure {
    let code = match &e {
        SessionError::Invalid(_) => RETRACE_INVALID_ARGUMENT,
        SessionError::Edit(_) => RETRACE_INVALID_ARGUMENT,
        SessionError::Script(_) => RETRACE_SCENE_ERROR,
        SessionError::Accel(_) => RETRACE_BACKEND_ERROR,
        SessionError::Io(_) => RETRACE_IO_ERROR,
    };
    (code, e.to_string())
}

/// Reads a NUL-terminated UTF-8 string argument.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string.
unsafe fn c_str<'a>(p: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if p.is_null() {
        return Err((RETRACE_NULL_POINTER, format!("{what} is NULL")));
    }
    // Safety: non-null and NUL-terminated per the contract above.
    unsafe { CStr::from_ptr(p) }.to_str().map_err(|_| (RETRACE_INVALID_ARGUMENT, format!("{what} is not valid UTF-8")))
}

/// Reads three floats.
///
/// # Safety
/// `p` is NULL or points to three floats.
unsafe fn vec3(p: *const f32, what: &str) -> Result<Vec3, Failure> {
    if p.is_null() {
        return Err((RETRACE_NULL_POINTER, format!("{what} is NULL")));
    }
    // Safety: non-null and three floats long per the contract above.
    Ok(Vec3::from_slice(unsafe { std::slice::from_raw_parts(p, 3) }))
}

fn register(session: Session, out: *mut *mut retrace_session) -> Result<(), Failure> {
    let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
    SESSIONS.lock().unwrap_or_else(|p| p.into_inner()).insert(id, Arc::new(Mutex::new(session)));
    // Safety: `out` was checked non-null by the caller.
    unsafe { *out = id as usize as *mut retrace_session };
    Ok(())
}

/// The library version, e.g. "0.1.0" (a static string; do not free).
#[unsafe(no_mangle)]
pub extern "C" fn retrace_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const c_char
}

/// Copies the calling thread's last error message (empty after a success)
/// into `buf` (NUL-terminated, truncated to `len` bytes). Returns the
/// message length in bytes without the NUL, so a call with `len` = 0 (and
/// `buf` NULL) asks how much room it needs.
///
/// # Safety
/// `buf` is NULL or writable for `len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_last_error(buf: *mut c_char, len: usize) -> usize {
    LAST_ERROR.with(|e| {
        let msg = e.borrow();
        if !buf.is_null() && len > 0 {
            let n = msg.len().min(len - 1);
            // Safety: buf is writable for len > n bytes.
            unsafe {
                std::ptr::copy_nonoverlapping(msg.as_ptr() as *const c_char, buf, n);
                *buf.add(n) = 0;
            }
        }
        msg.len()
    })
}

/// Creates a session from a scene file (`.toml` or `.nff`). On success
/// `*out` receives a handle to free with `retrace_session_free`.
///
/// # Safety
/// `path` is a NUL-terminated string; `out` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_new_from_file(
    path: *const c_char,
    out: *mut *mut retrace_session,
) -> retrace_status {
    guard(|| {
        if out.is_null() {
            return Err((RETRACE_NULL_POINTER, "out is NULL".into()));
        }
        // Safety: per this function's contract.
        let p = unsafe { c_str(path, "path") }?;
        let scene = Scene::load(Path::new(p)).map_err(|e| (RETRACE_SCENE_ERROR, e.to_string()))?;
        register(Session::new(scene), out)
    })
}

/// Creates a session from TOML scene text in memory. Relative texture and
/// mesh paths resolve against `base_dir` (NULL: the current directory).
///
/// # Safety
/// `text` and `base_dir` (if not NULL) are NUL-terminated; `out` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_new_from_toml(
    text: *const c_char,
    base_dir: *const c_char,
    out: *mut *mut retrace_session,
) -> retrace_status {
    guard(|| {
        if out.is_null() {
            return Err((RETRACE_NULL_POINTER, "out is NULL".into()));
        }
        // Safety: per this function's contract.
        let t = unsafe { c_str(text, "text") }?;
        let dir = if base_dir.is_null() {
            PathBuf::from(".")
        } else {
            PathBuf::from(unsafe { c_str(base_dir, "base_dir") }?)
        };
        let scene =
            Scene::from_toml(t, &dir.join("<memory>.toml")).map_err(|e| (RETRACE_SCENE_ERROR, e.to_string()))?;
        register(Session::new(scene), out)
    })
}

/// Frees a session. Freeing NULL is an error, as is freeing twice.
#[unsafe(no_mangle)]
pub extern "C" fn retrace_session_free(session: *mut retrace_session) -> retrace_status {
    guard(|| {
        let id = session as usize as u64;
        let removed = SESSIONS.lock().unwrap_or_else(|p| p.into_inner()).remove(&id);
        removed.map(|_| ()).ok_or_else(|| (RETRACE_INVALID_HANDLE, "session handle is unknown or already freed".into()))
    })
}

/// Sets the image size (1..=16384 each way).
#[unsafe(no_mangle)]
pub extern "C" fn retrace_session_set_resolution(
    session: *mut retrace_session,
    width: u32,
    height: u32,
) -> retrace_status {
    guard(|| with_session(session, |s| s.set_resolution(width, height).map_err(session_failure)))
}

/// Sets the interpolation error bound ε, in (0, 1) (default 0.05). A new ε
/// discards the interpolants built so far.
#[unsafe(no_mangle)]
pub extern "C" fn retrace_session_set_epsilon(session: *mut retrace_session, epsilon: f32) -> retrace_status {
    guard(|| with_session(session, |s| s.set_epsilon(epsilon).map_err(session_failure)))
}

/// Selects the backend: RETRACE_BACKEND_EMBREE or RETRACE_BACKEND_BVH.
#[unsafe(no_mangle)]
pub extern "C" fn retrace_session_set_backend(session: *mut retrace_session, backend: u32) -> retrace_status {
    guard(|| {
        let b = match backend {
            RETRACE_BACKEND_EMBREE => Backend::Embree,
            RETRACE_BACKEND_BVH => Backend::Bvh,
            other => return Err((RETRACE_INVALID_ARGUMENT, format!("unknown backend {other} (0 = Embree, 1 = BVH)"))),
        };
        with_session(session, |s| {
            s.set_backend(b);
            Ok(())
        })
    })
}

/// Turns radiance interpolation on (nonzero) or off (0). Interpolants are
/// kept across frames and camera moves; off by default.
#[unsafe(no_mangle)]
pub extern "C" fn retrace_session_set_interpolate(session: *mut retrace_session, enabled: i32) -> retrace_status {
    guard(|| {
        with_session(session, |s| {
            s.set_interpolate(enabled != 0);
            Ok(())
        })
    })
}

/// Caps the memory of interpolants and linetrees, in bytes (0: no cap); held
/// after every frame, and during one over its vertex samples too (builds
/// stop after the round that passes it).
#[unsafe(no_mangle)]
pub extern "C" fn retrace_session_set_memory_limit(session: *mut retrace_session, bytes: u64) -> retrace_status {
    guard(|| {
        with_session(session, |s| {
            s.set_memory_limit(bytes);
            Ok(())
        })
    })
}

/// Moves the camera: `eye`, `look_at` and `up` point to three floats each;
/// `fov` is the full vertical field of view in degrees.
///
/// # Safety
/// The three pointers are NULL or point to three floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_set_camera(
    session: *mut retrace_session,
    eye: *const f32,
    look_at: *const f32,
    up: *const f32,
    fov: f32,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let (e, l, u) = unsafe { (vec3(eye, "eye")?, vec3(look_at, "look_at")?, vec3(up, "up")?) };
        with_session(session, |s| s.set_camera(e, l, u, fov).map_err(session_failure))
    })
}

/// Renders a frame into `pixels`: linear RGB (channels = 3) or RGBA with
/// alpha 1 (channels = 4), rows top to bottom, `len` floats available
/// (at least width × height × channels).
///
/// # Safety
/// `pixels` is NULL or writable for `len` floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_render(
    session: *mut retrace_session,
    pixels: *mut f32,
    len: usize,
    channels: u32,
) -> retrace_status {
    guard(|| {
        if pixels.is_null() {
            return Err((RETRACE_NULL_POINTER, "pixels is NULL".into()));
        }
        if channels != 3 && channels != 4 {
            return Err((RETRACE_INVALID_ARGUMENT, format!("channels must be 3 or 4, got {channels}")));
        }
        with_session(session, |s| {
            let (w, h) = s.resolution();
            let need = w as usize * h as usize * channels as usize;
            if len < need {
                return Err((
                    RETRACE_BUFFER_TOO_SMALL,
                    format!("buffer holds {len} floats, a {w}×{h}×{channels} frame needs {need}"),
                ));
            }
            let frame = s.render().map_err(session_failure)?;
            // Safety: pixels is writable for len ≥ need floats.
            let out = unsafe { std::slice::from_raw_parts_mut(pixels, need) };
            for (px, c) in out.chunks_exact_mut(channels as usize).zip(frame.frame.rgb.iter()) {
                px[..3].copy_from_slice(&c.to_array());
                if channels == 4 {
                    px[3] = 1.0;
                }
            }
            Ok(())
        })
    })
}

/// Renders a frame and writes it to `path` (format by extension).
///
/// # Safety
/// `path` is NULL or NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_render_to_file(
    session: *mut retrace_session,
    path: *const c_char,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let p = unsafe { c_str(path, "path") }?;
        with_session(session, |s| s.render_to_file(Path::new(p)).map_err(session_failure))
    })
}

/// Copies the statistics of the last frame into `*out`.
///
/// # Safety
/// `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_stats(
    session: *mut retrace_session,
    out: *mut retrace_stats,
) -> retrace_status {
    guard(|| {
        if out.is_null() {
            return Err((RETRACE_NULL_POINTER, "out is NULL".into()));
        }
        let st = with_session(session, |s| {
            let last = s.last_stats().ok_or((RETRACE_NO_FRAME, "no frame rendered yet".to_string()))?;
            Ok(retrace_stats {
                width: s.resolution().0,
                height: s.resolution().1,
                seconds: last.seconds,
                primary_rays: last.rays.primary,
                shadow_rays: last.rays.shadow,
                reflected_rays: last.rays.reflected,
                refracted_rays: last.rays.refracted,
                primitives: s.scene().primitive_count() as u64,
                interpolated_fraction: s.last_interp_stats().map_or(0.0, |i| i.interpolated_fraction),
                interpolants: s.last_interp_stats().map_or(0, |i| i.interpolants as u64),
                interpolant_bytes: s.last_interp_stats().map_or(0, |i| (i.interpolant_bytes + i.linetree_bytes) as u64),
            })
        })?;
        // Safety: out is non-null and writable per the contract.
        unsafe { *out = st };
        Ok(())
    })
}

/// Finds an object by name: `*id` receives its index.
///
/// # Safety
/// `name` is NULL or NUL-terminated; `id` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_find_object(
    session: *mut retrace_session,
    name: *const c_char,
    id: *mut u32,
) -> retrace_status {
    guard(|| {
        if id.is_null() {
            return Err((RETRACE_NULL_POINTER, "id is NULL".into()));
        }
        // Safety: per this function's contract.
        let n = unsafe { c_str(name, "name") }?;
        let found = with_session(session, |s| {
            s.scene().object_id(n).ok_or_else(|| (RETRACE_UNKNOWN_OBJECT, format!("no object named {n:?}")))
        })?;
        // Safety: id is non-null and writable per the contract.
        unsafe { *id = found.slot };
        Ok(())
    })
}

/// Number of objects in the session's scene.
///
/// # Safety
/// `count` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_object_count(
    session: *mut retrace_session,
    count: *mut u32,
) -> retrace_status {
    guard(|| {
        if count.is_null() {
            return Err((RETRACE_NULL_POINTER, "count is NULL".into()));
        }
        let n = with_session(session, |s| Ok(s.scene().object_count() as u32))?;
        // Safety: count is non-null and writable per the contract.
        unsafe { *count = n };
        Ok(())
    })
}

/// Object id of `retrace_session_object_id`: the object's generation in
/// the high 32 bits, its slot in the low; never reused after a delete.
pub type retrace_object_id = u64;

fn pack_id(id: ObjectId) -> retrace_object_id {
    (id.generation as u64) << 32 | id.slot as u64
}

fn unpack_id(id: retrace_object_id) -> ObjectId {
    ObjectId { slot: id as u32, generation: (id >> 32) as u32 }
}

/// Attributes for `retrace_session_set_material`: `set` says which fields
/// apply (`RETRACE_MATERIAL_*` bits); the rest keep their values.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct retrace_material {
    pub set: u32,
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    pub roughness: f32,
    pub reflect: [f32; 3],
    pub transmit: [f32; 3],
    pub ior: f32,
}

pub const RETRACE_MATERIAL_DIFFUSE: u32 = 1;
pub const RETRACE_MATERIAL_SPECULAR: u32 = 2;
pub const RETRACE_MATERIAL_ROUGHNESS: u32 = 4;
pub const RETRACE_MATERIAL_REFLECT: u32 = 8;
pub const RETRACE_MATERIAL_TRANSMIT: u32 = 16;
pub const RETRACE_MATERIAL_IOR: u32 = 32;

/// A light's new values for `retrace_session_set_light`: `set` says which
/// apply (`RETRACE_LIGHT_*` bits).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct retrace_light {
    pub set: u32,
    pub color: [f32; 3],
    pub intensity: f32,
    pub position: [f32; 3],
}

pub const RETRACE_LIGHT_COLOR: u32 = 1;
pub const RETRACE_LIGHT_INTENSITY: u32 = 2;
pub const RETRACE_LIGHT_POSITION: u32 = 4;

/// What an edit did (any edit call fills it if given one).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct retrace_edit_stats {
    /// Finding and removing the interpolants it affects.
    pub identify_seconds: f64,
    /// Rebuilding the acceleration structure (geometry edits).
    pub accel_seconds: f64,
    pub interpolants_invalidated: u64,
    /// Pixels the next frame renders again (while the camera stands still
    /// in an editable session), and pixels updated in place.
    pub pixels_to_redo: u64,
    pub pixels_updated: u64,
    /// Marking those pixels and updating in place what a multiply-add can
    /// (pixels, interpolants carried over to a light's new emission): part
    /// of the next frame's cost.
    pub update_seconds: f64,
}

/// Runs an edit on a session and fills `stats` (if not NULL). A failed
/// edit leaves the session as it was.
fn edit_call(
    session: *mut retrace_session,
    stats: *mut retrace_edit_stats,
    f: impl FnOnce(&mut Session) -> Result<EditReport, Failure>,
) -> Result<(), Failure> {
    let r = with_session(session, f)?;
    if !stats.is_null() {
        let st = retrace_edit_stats {
            identify_seconds: r.identify_seconds,
            accel_seconds: r.accel_seconds,
            interpolants_invalidated: r.invalidation.interpolants as u64,
            pixels_to_redo: r.marked.redo as u64,
            pixels_updated: r.marked.updated as u64,
            update_seconds: r.update_seconds(),
        };
        // Safety: stats is non-null and writable per the callers' contract.
        unsafe { *stats = st };
    }
    Ok(())
}

fn edit_failure(e: SessionError) -> Failure {
    match &e {
        SessionError::Edit(m) if m.0.starts_with("no object") || m.0.starts_with("no light") => {
            (RETRACE_UNKNOWN_OBJECT, e.to_string())
        }
        _ => session_failure(e),
    }
}

/// The name of the object an id names, or an unknown-object failure.
fn name_of(s: &Session, id: retrace_object_id) -> Result<String, Failure> {
    s.scene()
        .get(unpack_id(id))
        .map(|o| o.name.clone())
        .ok_or_else(|| (RETRACE_UNKNOWN_OBJECT, format!("no object has id {id:#x} (deleted, or never made)")))
}

/// Reads an optional array of three floats (NULL: None).
///
/// # Safety
/// `p` is NULL or points to three floats.
unsafe fn opt_vec3(p: *const f32) -> Option<Vec3> {
    // Safety: per this function's contract.
    (!p.is_null()).then(|| Vec3::from_slice(unsafe { std::slice::from_raw_parts(p, 3) }))
}

/// Expects edits from now on (nonzero) or not (0): interpolants keep their
/// dependencies in ray segment trees, and while the camera stands still
/// the next frame renders only the pixels edits reach. Turning it on or
/// off drops the interpolants built so far. Off by default.
#[unsafe(no_mangle)]
pub extern "C" fn retrace_session_set_editable(session: *mut retrace_session, enabled: i32) -> retrace_status {
    guard(|| with_session(session, |s| s.set_editable(enabled != 0).map_err(session_failure)))
}

/// The stable id of the object named `name` (see `retrace_object_id`).
///
/// # Safety
/// `name` is NULL or NUL-terminated; `id` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_object_id(
    session: *mut retrace_session,
    name: *const c_char,
    id: *mut retrace_object_id,
) -> retrace_status {
    guard(|| {
        if id.is_null() {
            return Err((RETRACE_NULL_POINTER, "id is NULL".into()));
        }
        // Safety: per this function's contract.
        let n = unsafe { c_str(name, "name") }?;
        let found = with_session(session, |s| {
            s.scene().object_id(n).ok_or_else(|| (RETRACE_UNKNOWN_OBJECT, format!("no object named {n:?}")))
        })?;
        // Safety: id is non-null and writable per the contract.
        unsafe { *id = pack_id(found) };
        Ok(())
    })
}

/// Deletes the objects `name` names (an exact name, or a pattern with `*`
/// and `?`).
///
/// # Safety
/// `name` is NULL or NUL-terminated; `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_delete(
    session: *mut retrace_session,
    name: *const c_char,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let n = unsafe { c_str(name, "name") }?.to_string();
        edit_call(session, stats, |s| s.apply(&Edit::Delete(vec![Selector(n)])).map_err(edit_failure))
    })
}

/// Deletes the object with this id.
///
/// # Safety
/// `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_delete_id(
    session: *mut retrace_session,
    id: retrace_object_id,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        edit_call(session, stats, |s| {
            let n = name_of(s, id)?;
            s.apply(&Edit::Delete(vec![Selector(n)])).map_err(edit_failure)
        })
    })
}

/// Inserts the objects of scene text: `[[objects]]` tables as in a scene
/// file, and `[materials.NAME]` tables they may use.
///
/// # Safety
/// `text` is NULL or NUL-terminated; `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_insert(
    session: *mut retrace_session,
    text: *const c_char,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let t = unsafe { c_str(text, "text") }?.to_string();
        edit_call(session, stats, |s| s.insert_text(&t, Path::new("<insert>.toml")).map_err(session_failure))
    })
}

fn motion(translate: Option<Vec3>, rotate: Option<Vec3>, scale: f32) -> Motion {
    Motion {
        translate: translate.unwrap_or(Vec3::ZERO),
        rotate: rotate.unwrap_or(Vec3::ZERO),
        scale: Vec3::splat(scale),
        pivot: None,
    }
}

/// Moves the objects `name` names: scales by `scale` and rotates by
/// `rotate_deg` (x, y, z in turn; NULL: none) about the centre of their
/// bounds, then translates by `translate` (NULL: none).
///
/// # Safety
/// `name` is NULL or NUL-terminated; `translate` and `rotate_deg` are NULL
/// or point to three floats; `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_move(
    session: *mut retrace_session,
    name: *const c_char,
    translate: *const f32,
    rotate_deg: *const f32,
    scale: f32,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let (n, t, r) = unsafe { (c_str(name, "name")?.to_string(), opt_vec3(translate), opt_vec3(rotate_deg)) };
        let edit = Edit::Move { objects: vec![Selector(n)], motion: motion(t, r, scale) };
        edit_call(session, stats, |s| s.apply(&edit).map_err(edit_failure))
    })
}

/// `retrace_session_move` of the object with this id.
///
/// # Safety
/// As `retrace_session_move`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_move_id(
    session: *mut retrace_session,
    id: retrace_object_id,
    translate: *const f32,
    rotate_deg: *const f32,
    scale: f32,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let (t, r) = unsafe { (opt_vec3(translate), opt_vec3(rotate_deg)) };
        edit_call(session, stats, |s| {
            let edit = Edit::Move { objects: vec![Selector(name_of(s, id)?)], motion: motion(t, r, scale) };
            s.apply(&edit).map_err(edit_failure)
        })
    })
}

fn material_change(m: &retrace_material) -> MaterialChange {
    let v = |x: [f32; 3]| Vec3::from_array(x);
    let on = |bit: u32| m.set & bit != 0;
    MaterialChange {
        diffuse: on(RETRACE_MATERIAL_DIFFUSE).then(|| v(m.diffuse)),
        specular: on(RETRACE_MATERIAL_SPECULAR).then(|| v(m.specular)),
        roughness: on(RETRACE_MATERIAL_ROUGHNESS).then_some(m.roughness),
        reflect: on(RETRACE_MATERIAL_REFLECT).then(|| v(m.reflect)),
        transmit: on(RETRACE_MATERIAL_TRANSMIT).then(|| v(m.transmit)),
        ior: on(RETRACE_MATERIAL_IOR).then_some(m.ior),
        texture: None,
    }
}

fn read_material(m: *const retrace_material) -> Result<MaterialChange, Failure> {
    if m.is_null() {
        return Err((RETRACE_NULL_POINTER, "material is NULL".into()));
    }
    // Safety: non-null; the callers' contract says it points to a material.
    let m = unsafe { *m };
    if m.set & !63 != 0 || m.set == 0 {
        return Err((RETRACE_INVALID_ARGUMENT, format!("material: `set` must name fields (1..=63), got {}", m.set)));
    }
    Ok(material_change(&m))
}

/// Changes material attributes of the objects `name` names (a material
/// shared with other objects is copied first, so only these change).
///
/// # Safety
/// `name` is NULL or NUL-terminated; `material` is NULL or points to a
/// `retrace_material`; `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_set_material(
    session: *mut retrace_session,
    name: *const c_char,
    material: *const retrace_material,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let n = unsafe { c_str(name, "name") }?.to_string();
        let change = read_material(material)?;
        edit_call(session, stats, |s| {
            s.apply(&Edit::Material { objects: vec![Selector(n)], change }).map_err(edit_failure)
        })
    })
}

/// `retrace_session_set_material` of the object with this id.
///
/// # Safety
/// As `retrace_session_set_material`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_set_material_id(
    session: *mut retrace_session,
    id: retrace_object_id,
    material: *const retrace_material,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        let change = read_material(material)?;
        edit_call(session, stats, |s| {
            let edit = Edit::Material { objects: vec![Selector(name_of(s, id)?)], change };
            s.apply(&edit).map_err(edit_failure)
        })
    })
}

/// Changes a light, by name.
///
/// # Safety
/// `name` is NULL or NUL-terminated; `light` is NULL or points to a
/// `retrace_light`; `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_set_light(
    session: *mut retrace_session,
    name: *const c_char,
    light: *const retrace_light,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let n = unsafe { c_str(name, "name") }?.to_string();
        if light.is_null() {
            return Err((RETRACE_NULL_POINTER, "light is NULL".into()));
        }
        // Safety: non-null, a retrace_light per the contract.
        let l = unsafe { *light };
        if l.set & !7 != 0 || l.set == 0 {
            return Err((RETRACE_INVALID_ARGUMENT, format!("light: `set` must name fields (1..=7), got {}", l.set)));
        }
        let on = |bit: u32| l.set & bit != 0;
        let change = LightChange {
            color: on(RETRACE_LIGHT_COLOR).then(|| Vec3::from_array(l.color)),
            intensity: on(RETRACE_LIGHT_INTENSITY).then_some(l.intensity),
            position: on(RETRACE_LIGHT_POSITION).then(|| Vec3::from_array(l.position)),
        };
        edit_call(session, stats, |s| s.apply(&Edit::Light { name: n, change }).map_err(edit_failure))
    })
}

/// Moves the camera: turns left by `pan_deg` about its up vector, up by
/// `tilt_deg`, then steps forward by `step` (scene units). Interpolants
/// are kept: they do not depend on the view.
///
/// # Safety
/// `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_move_camera(
    session: *mut retrace_session,
    pan_deg: f32,
    tilt_deg: f32,
    step: f32,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        let v = ViewChange { pan: Some(pan_deg), tilt: Some(tilt_deg), step: Some(step), ..Default::default() };
        edit_call(session, stats, |s| s.apply(&Edit::Camera(v)).map_err(edit_failure))
    })
}

/// Applies every step of an edit script given as text (the format of
/// `retrace session --edits`), all or none.
///
/// # Safety
/// `text` is NULL or NUL-terminated; `stats` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn retrace_session_apply_edits(
    session: *mut retrace_session,
    text: *const c_char,
    stats: *mut retrace_edit_stats,
) -> retrace_status {
    guard(|| {
        // Safety: per this function's contract.
        let t = unsafe { c_str(text, "text") }?.to_string();
        edit_call(session, stats, |s| {
            let mut scene = s.scene().clone();
            let script = EditScript::parse(&t, Path::new("<edits>.toml"), &mut scene)
                .map_err(|e| (RETRACE_SCENE_ERROR, e.to_string()))?;
            s.apply_script_with(scene, &script).map_err(session_failure)
        })
    })
}

/// The link line a C program needs after `libretrace.a`.
/// Set by build.rs from the features this build has.
pub const LINK_LIBS: &str = env!("RETRACE_LINK_LIBS");
