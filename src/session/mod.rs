//! A rendering session: a scene, its acceleration structure, the view and
//! quality settings, and the interpolants, rendered frame after frame and
//! edited between frames (paper §5). The one path by which the CLI, the
//! benchmarks and the C API render.
//!
//! An edit goes down the layers: the scene applies it whole or not at all
//! (`Scene::apply`), the acceleration structure follows a change of
//! geometry, and the interpolants it can affect are found and removed
//! (`Interpolator::invalidate`, through the ray segment trees when the
//! session is editable). The next frame builds what is missing.

use crate::accel::{self, Accel, AccelError, Backend};
use crate::interp::{
    FrameOptions, FrameOutput, InterpStats, Interpolator, Invalidation, Memory, ParamError, Params, PixelClass,
};
use crate::io::{self, IoError, WriteOptions};
use crate::render::{self, Frame, FrameStats, RenderOptions};
use crate::scene::{
    Camera, Change, Edit, EditError, EditScript, Region, Scene, SceneError, ViewChange, check_image_size,
};
use glam::Vec3;
use std::fmt;
use std::path::Path;
use std::time::Instant;

/// Default interpolation error bound ε (per channel, relative).
pub const DEFAULT_EPSILON: f32 = Params::DEFAULT_EPSILON;

/// The most worker threads a session takes (more only adds overhead).
pub const MAX_THREADS: usize = 256;

pub mod path;
pub mod pixels;
pub mod script;

use pixels::{FixedView, Marked};

#[derive(Debug)]
pub enum SessionError {
    Invalid(String),
    Edit(EditError),
    /// A step of an edit script failed (file, line, step, why).
    Script(SceneError),
    Accel(AccelError),
    Io(IoError),
}

impl fmt::Display for SessionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SessionError::Invalid(m) => f.write_str(m),
            SessionError::Edit(e) => write!(f, "{e}"),
            SessionError::Script(e) => write!(f, "{e}"),
            SessionError::Accel(e) => write!(f, "{e}"),
            SessionError::Io(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for SessionError {}

impl From<ParamError> for SessionError {
    fn from(e: ParamError) -> Self {
        SessionError::Invalid(e.0)
    }
}

/// A frame and what it took.
pub struct Rendered {
    pub frame: Frame,
    pub stats: FrameStats,
    /// With interpolation: its statistics and the class of every pixel.
    pub interp: Option<InterpStats>,
    pub classes: Option<Vec<PixelClass>>,
    /// Pixels rendered again while the view stood still (None: all of
    /// them were rendered).
    pub redone: Option<Vec<u32>>,
    /// Pixels interpolated by interpolants this frame built.
    pub fresh: Vec<u32>,
}

/// What an edit did below the scene.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct EditReport {
    /// Finding and removing the interpolants it affects.
    pub identify_seconds: f64,
    /// Updating the acceleration structure (geometry edits).
    pub accel_seconds: f64,
    pub invalidation: Invalidation,
    /// With the view standing still: the pixels marked for redoing and
    /// those updated in place.
    pub marked: Marked,
    #[serde(skip)]
    pub change: Change,
}

impl EditReport {
    /// Marking the pixels to redo and updating in place what follows the
    /// edit without redoing it (pixels by a multiply-add, interpolants
    /// carried over to a light's new emission): the next frame's work.
    pub fn update_seconds(&self) -> f64 {
        self.marked.seconds + self.invalidation.carry_seconds
    }
}

pub struct Session {
    scene: Scene,
    backend: Backend,
    accel: Option<Box<dyn Accel>>,
    width: u32,
    height: u32,
    threads: usize,
    /// Only this rectangle of the frame (a tile), if set.
    region: Option<Region>,
    params: Params,
    interpolate: bool,
    editable: bool,
    /// The interpolants, when interpolation is on; kept across frames
    /// (they do not depend on the view).
    interp: Option<Interpolator>,
    /// The last frame's per-pixel records, while the view stands still
    /// (editable sessions only).
    view: Option<FixedView>,
    last: Option<FrameStats>,
    last_interp: Option<InterpStats>,
}

impl Session {
    pub fn new(scene: Scene) -> Self {
        let (width, height) = (scene.camera.width, scene.camera.height);
        Session {
            scene,
            backend: Backend::default(),
            accel: None,
            width,
            height,
            threads: 0,
            region: None,
            params: Params::default(),
            interpolate: false,
            editable: false,
            interp: None,
            view: None,
            last: None,
            last_interp: None,
        }
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn resolution(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    pub fn set_resolution(&mut self, width: u32, height: u32) -> Result<(), SessionError> {
        check_image_size(width, height).map_err(SessionError::Invalid)?;
        if (width, height) != (self.width, self.height) {
            self.view = None;
        }
        (self.width, self.height) = (width, height);
        Ok(())
    }

    /// Renders only `region` of the frame, as an image of its size, with the
    /// whole frame's eye rays: tiles rendered so are the whole frame put
    /// together (bit for bit with the base tracer). Not with edits, whose
    /// fixed-view records cover the whole frame.
    pub fn set_region(&mut self, region: Option<Region>) -> Result<(), SessionError> {
        if let Some(r) = region {
            r.check(self.width, self.height).map_err(SessionError::Invalid)?;
            if self.editable {
                return Err(SessionError::Invalid("a region is not rendered in an editable session".into()));
            }
        }
        self.region = region;
        Ok(())
    }

    pub fn region(&self) -> Option<Region> {
        self.region
    }

    /// Where the frames rendered lie in the whole frame: the region's place,
    /// which a tile's EXR keeps (None without a region).
    pub fn window(&self) -> Option<io::Window> {
        self.region.map(|r| io::Window {
            x: r.x0 as i32,
            y: r.y0 as i32,
            full_width: self.width,
            full_height: self.height,
        })
    }

    /// Worker threads, 0 = all cores; at most [`MAX_THREADS`]. The image does
    /// not depend on it.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), SessionError> {
        if threads > MAX_THREADS {
            return Err(SessionError::Invalid(format!("threads must be at most {MAX_THREADS}, got {threads}")));
        }
        self.threads = threads;
        Ok(())
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn set_backend(&mut self, backend: Backend) {
        if backend != self.backend {
            self.backend = backend;
            self.accel = None;
            self.view = None;
        }
    }

    pub fn backend(&self) -> Backend {
        self.backend
    }

    pub fn params(&self) -> Params {
        self.params
    }

    /// The interpolants' parameters, checked; new ones (but for the memory
    /// cap) discard the interpolants built for the old.
    pub fn set_params(&mut self, params: Params) -> Result<(), SessionError> {
        params.validate()?;
        let same = Params { memory_limit: self.params.memory_limit, ..params } == self.params;
        self.params = params;
        match &mut self.interp {
            Some(ip) if same => ip.params.memory_limit = params.memory_limit,
            Some(_) => self.reset_interpolants()?,
            None => {}
        }
        Ok(())
    }

    /// ε of the interpolants.
    pub fn set_epsilon(&mut self, epsilon: f32) -> Result<(), SessionError> {
        self.set_params(Params { epsilon, ..self.params })
    }

    pub fn epsilon(&self) -> f32 {
        self.params.epsilon
    }

    /// Memory cap of the interpolants in bytes; 0 = none.
    pub fn set_memory_limit(&mut self, bytes: u64) {
        let p = Params { memory_limit: bytes.min(usize::MAX as u64) as usize, ..self.params };
        self.set_params(p).expect("only the cap changed");
    }

    pub fn memory_limit(&self) -> u64 {
        self.params.memory_limit as u64
    }

    /// Turns radiance interpolation on or off.
    pub fn set_interpolate(&mut self, on: bool) {
        if on != self.interpolate {
            self.view = None;
        }
        self.interpolate = on;
        if !on {
            self.interp = None;
        }
    }

    pub fn interpolating(&self) -> bool {
        self.interpolate
    }

    /// Expects edits: interpolants keep their dependencies, indexed in ray
    /// segment trees, so that an edit removes only those it affects. Off, a
    /// plain render pays nothing for them, and an edit drops every
    /// interpolant it could touch.
    pub fn set_editable(&mut self, on: bool) -> Result<(), SessionError> {
        if on && self.region.is_some() {
            return Err(SessionError::Invalid("a region is not rendered in an editable session".into()));
        }
        if on != self.editable {
            self.editable = on;
            self.reset_interpolants()?;
        }
        Ok(())
    }

    fn reset_interpolants(&mut self) -> Result<(), SessionError> {
        self.interp = None;
        self.view = None;
        Ok(())
    }

    /// Moves the camera (view changes invalidate no interpolant).
    pub fn set_camera(&mut self, eye: Vec3, look_at: Vec3, up: Vec3, fov: f32) -> Result<(), SessionError> {
        let c = &self.scene.camera;
        let camera = Camera { eye, look_at, up, fov, width: c.width, height: c.height };
        camera.check().map_err(SessionError::Invalid)?;
        if camera != self.scene.camera {
            self.view = None;
        }
        self.scene.camera = camera;
        Ok(())
    }

    /// Moves the camera by a view change (pan, tilt, step, or new values).
    pub fn move_camera(&mut self, v: &ViewChange) -> Result<(), SessionError> {
        self.apply(&Edit::Camera(v.clone())).map(|_| ())
    }

    fn ensure_accel(&mut self) -> Result<(), SessionError> {
        if self.accel.is_none() {
            self.accel = Some(accel::build(&self.scene, self.backend).map_err(SessionError::Accel)?);
        }
        Ok(())
    }

    /// The acceleration structure, built if needed.
    pub fn accel(&mut self) -> Result<&dyn Accel, SessionError> {
        self.ensure_accel()?;
        Ok(self.accel.as_deref().expect("just built"))
    }

    fn ensure_interp(&mut self) -> Result<(), SessionError> {
        if self.interpolate && self.interp.is_none() {
            let ip = Interpolator::new(&self.scene, self.params)?;
            self.interp = Some(if self.editable { ip.editable(&self.scene) } else { ip });
        }
        Ok(())
    }

    /// The camera of the session's frames (the scene's, at the session's
    /// size).
    fn frame_camera(&self) -> Camera {
        Camera { width: self.width, height: self.height, ..self.scene.camera.clone() }
    }

    /// Renders a frame of the session's view. In an editable session whose
    /// view stood still since the last frame, only the pixels the edits
    /// since then can reach are rendered (`pixels`).
    pub fn render(&mut self) -> Result<Rendered, SessionError> {
        self.ensure_accel()?;
        self.ensure_interp()?;
        let camera = self.frame_camera();
        if self.view.as_ref().is_some_and(|v| v.camera == camera) {
            return self.render_dirty();
        }
        let accel = self.accel.as_deref().expect("built above");
        let record = self.editable;
        let (w, h, threads, region) = (self.width, self.height, self.threads, self.region);
        if let Some(r) = region {
            r.check(w, h).map_err(SessionError::Invalid)?;
        }
        let out = match &mut self.interp {
            Some(ip) => {
                let opts = FrameOptions { record, region, ..FrameOptions::new(w, h, threads) };
                let mut o = ip.render_with(&self.scene, accel, &opts);
                if let Some(rec) = o.records {
                    // The view's records are part of the frame's cost.
                    let t = Instant::now();
                    let mut v = FixedView::new(camera, o.frame.rgb.clone(), o.classes.clone(), rec, &self.scene);
                    v.mark_served(&o.interp.evicted_handles);
                    self.view = Some(v);
                    o.stats.seconds += t.elapsed().as_secs_f64();
                }
                Rendered {
                    frame: o.frame,
                    stats: o.stats,
                    interp: Some(o.interp),
                    classes: Some(o.classes),
                    redone: None,
                    fresh: o.fresh,
                }
            }
            None => {
                let opts = RenderOptions { region, ..RenderOptions::new(w, h, threads) };
                let (frame, stats) = if record {
                    let (frame, mut stats, rec) = render::render_logged(&self.scene, accel, &opts, None);
                    let t = Instant::now();
                    let classes = vec![PixelClass::Never; frame.rgb.len()];
                    self.view = Some(FixedView::new(camera, frame.rgb.clone(), classes, rec, &self.scene));
                    stats.seconds += t.elapsed().as_secs_f64();
                    (frame, stats)
                } else {
                    render::render(&self.scene, accel, &opts)
                };
                Rendered { frame, stats, interp: None, classes: None, redone: None, fresh: Vec::new() }
            }
        };
        self.last = Some(out.stats.clone());
        self.last_interp = out.interp.clone();
        Ok(out)
    }

    /// The last frame with the pixels marked since rendered again.
    fn render_dirty(&mut self) -> Result<Rendered, SessionError> {
        let start = Instant::now();
        let accel = self.accel.as_deref().expect("built");
        let view = self.view.as_mut().expect("a fixed view");
        let pixels = view.dirty();
        let (w, h, threads) = (self.width, self.height, self.threads);
        let mut stats = FrameStats::default();
        let mut interp = None;
        if !pixels.is_empty() {
            match &mut self.interp {
                // With no interpolant left (a light moved), the pixels are
                // traced: the plain logged path, without the lookups.
                Some(ip) if ip.interpolant_count() > 0 => {
                    let opts = FrameOptions {
                        pixels: Some(pixels.clone()),
                        builds: false,
                        record: true,
                        ..FrameOptions::new(w, h, threads)
                    };
                    let o = ip.render_with(&self.scene, accel, &opts);
                    view.merge(o.records.expect("a partial frame keeps records"), &self.scene);
                    view.mark_served(&o.interp.evicted_handles);
                    stats.rays = o.stats.rays;
                    interp = Some(o.interp);
                }
                _ => {
                    let opts = RenderOptions::new(w, h, threads);
                    let (_, s, rec) = render::render_logged(&self.scene, accel, &opts, Some(&pixels));
                    view.merge(rec, &self.scene);
                    stats.rays = s.rays;
                }
            }
        }
        // The view's buffer, shared: the next edit writes its own copy
        // only if this frame is still held.
        let frame = Frame { width: w, height: h, rgb: view.rgb.clone() };
        stats.seconds = start.elapsed().as_secs_f64();
        let out = Rendered {
            frame,
            stats,
            classes: self.interp.is_some().then(|| view.classes.clone()),
            interp,
            redone: Some(pixels),
            fresh: Vec::new(),
        };
        self.last = Some(out.stats.clone());
        self.last_interp = out.interp.clone();
        Ok(out)
    }

    /// Renders part of a frame as `opts` asks (interpolation must be on).
    pub fn render_with(&mut self, opts: &FrameOptions) -> Result<FrameOutput, SessionError> {
        self.ensure_accel()?;
        self.ensure_interp()?;
        let accel = self.accel.as_deref().expect("built above");
        let ip = self.interp.as_mut().ok_or_else(|| SessionError::Invalid("interpolation is off".into()))?;
        Ok(ip.render_with(&self.scene, accel, opts))
    }

    pub fn render_to_file(&mut self, path: &Path) -> Result<(), SessionError> {
        let r = self.render()?;
        let opts = WriteOptions { exposure: self.scene.settings.exposure, half: false, window: self.window() };
        io::write_rgb(path, r.frame.width, r.frame.height, &r.frame.rgb, opts).map_err(SessionError::Io)
    }

    /// Applies an edit: the scene whole or not at all, then the layers
    /// below it. A failed edit leaves the session as it was.
    pub fn apply(&mut self, edit: &Edit) -> Result<EditReport, SessionError> {
        let mut scene = self.scene.clone();
        let change = scene.apply(edit).map_err(SessionError::Edit)?;
        self.commit(scene, change)
    }

    /// Inserts the objects of scene text (`[[objects]]`, with any
    /// `[materials.X]` they use), whole or not at all.
    pub fn insert_text(&mut self, text: &str, origin: &Path) -> Result<EditReport, SessionError> {
        let mut scene = self.scene.clone();
        let edit = EditScript::parse_insert(text, origin, &mut scene).map_err(SessionError::Script)?;
        let change = scene.apply(&edit).map_err(SessionError::Edit)?;
        self.commit(scene, change)
    }

    /// Applies every step of an edit script, all or none.
    pub fn apply_script(&mut self, script: &EditScript) -> Result<EditReport, SessionError> {
        self.apply_script_with(self.scene.clone(), script)
    }

    /// `apply_script` on a copy of the session's scene that may hold more
    /// (the materials a script defines, added as it was read).
    pub fn apply_script_with(&mut self, mut scene: Scene, script: &EditScript) -> Result<EditReport, SessionError> {
        let mut change = Change::default();
        for i in 0..script.steps.len() {
            change.merge(script.apply(i, &mut scene).map_err(SessionError::Script)?);
        }
        self.commit(scene, change)
    }

    /// Applies a step of an edit script, whole or not at all.
    pub fn apply_step(&mut self, script: &EditScript, step: usize) -> Result<EditReport, SessionError> {
        let mut scene = self.scene.clone();
        let change = script.apply(step, &mut scene).map_err(SessionError::Script)?;
        self.commit(scene, change)
    }

    /// Takes an edited scene, and brings the layers below it up to the
    /// edit. The acceleration structure is built first: if that fails, the
    /// session is as it was.
    fn commit(&mut self, scene: Scene, mut change: Change) -> Result<EditReport, SessionError> {
        change.settle(&scene);
        let mut report = EditReport::default();
        if change.geometry() && self.accel.is_some() {
            let t = Instant::now();
            let accel = accel::build(&scene, self.backend).map_err(SessionError::Accel)?;
            self.accel = Some(accel);
            report.accel_seconds = t.elapsed().as_secs_f64();
        }
        self.scene = scene;
        let t = Instant::now();
        if let Some(ip) = &mut self.interp {
            report.invalidation = ip.invalidate(&change, &self.scene);
        }
        // Carrying interpolants over to a light's new emission is an update
        // of what survives: the next frame's work (`update_seconds`).
        report.identify_seconds = t.elapsed().as_secs_f64() - report.invalidation.carry_seconds;
        if change.camera {
            self.view = None;
        }
        if let Some(v) = &mut self.view {
            let index = self.interp.as_ref().map(|ip| ip.boxes());
            report.marked = v.note(&change, &report.invalidation, &self.scene, self.accel.as_deref(), index);
        }
        report.change = change;
        Ok(report)
    }

    /// Replaces the scene (for a scene edited outside, e.g. one step of an
    /// edit script applied to a copy): everything below is rebuilt.
    pub fn replace_scene(&mut self, scene: Scene) {
        self.scene = scene;
        self.accel = None;
        self.interp = None;
        self.view = None;
    }

    pub fn interpolator(&self) -> Option<&Interpolator> {
        self.interp.as_ref()
    }

    /// Bytes the interpolants hold.
    pub fn memory(&self) -> Memory {
        self.interp.as_ref().map(Interpolator::memory).unwrap_or_default()
    }

    /// The per-pixel records of the view, if kept.
    pub fn fixed_view(&self) -> Option<&FixedView> {
        self.view.as_ref()
    }

    /// The same, to mark pixels by hand (benchmarks of the partial frame).
    pub fn fixed_view_mut(&mut self) -> Option<&mut FixedView> {
        self.view.as_mut()
    }

    /// Bytes of the per-pixel records kept while the view stands still.
    pub fn view_bytes(&self) -> usize {
        self.view.as_ref().map_or(0, FixedView::bytes)
    }

    /// Statistics of the last frame.
    pub fn last_stats(&self) -> Option<&FrameStats> {
        self.last.as_ref()
    }

    /// Interpolant statistics of the last frame, if it interpolated.
    pub fn last_interp_stats(&self) -> Option<&InterpStats> {
        self.last_interp.as_ref()
    }
}

#[cfg(test)]
mod tests;
