//! A rendering session: a scene, its acceleration structure and the view
//! and quality settings, rendered frame after frame. Scene edits (paper §5)
//! will arrive here; the C API wraps this type.

use crate::accel::{self, Accel, AccelError, Backend};
use crate::interp::{InterpStats, Interpolator, Params};
use crate::io::{self, IoError, WriteOptions};
use crate::render::{self, Frame, FrameStats, RenderOptions};
use crate::scene::{Camera, Scene};
use glam::Vec3;
use std::fmt;
use std::path::Path;

/// Default interpolation error bound ε (per channel, relative).
pub const DEFAULT_EPSILON: f32 = Params::DEFAULT_EPSILON;

#[derive(Debug)]
pub enum SessionError {
    Invalid(String),
    Accel(AccelError),
    Io(IoError),
}

impl fmt::Display for SessionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SessionError::Invalid(m) => f.write_str(m),
            SessionError::Accel(e) => write!(f, "{e}"),
            SessionError::Io(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for SessionError {}

pub struct Session {
    scene: Scene,
    backend: Backend,
    accel: Option<Box<dyn Accel>>,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    epsilon: f32,
    memory_limit: u64,
    /// The interpolants, when interpolation is on; kept across frames
    /// (they do not depend on the view).
    interp: Option<Interpolator>,
    last: Option<FrameStats>,
    last_interp: Option<InterpStats>,
}

impl Session {
    pub fn new(scene: Scene) -> Self {
        let (width, height) = (scene.camera.width, scene.camera.height);
        Session {
            scene,
            backend: Backend::Embree,
            accel: None,
            width,
            height,
            threads: 0,
            epsilon: DEFAULT_EPSILON,
            memory_limit: 0,
            interp: None,
            last: None,
            last_interp: None,
        }
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn set_resolution(&mut self, width: u32, height: u32) -> Result<(), SessionError> {
        if width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(SessionError::Invalid(format!("resolution {width}×{height} out of range (1..=16384)")));
        }
        (self.width, self.height) = (width, height);
        Ok(())
    }

    pub fn set_backend(&mut self, backend: Backend) {
        if backend != self.backend {
            self.backend = backend;
            self.accel = None;
        }
    }

    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// ε of the interpolants; a new ε discards the interpolants built for
    /// the old one.
    pub fn set_epsilon(&mut self, epsilon: f32) -> Result<(), SessionError> {
        if !(epsilon.is_finite() && epsilon > 0.0 && epsilon < 1.0) {
            return Err(SessionError::Invalid(format!("epsilon must be in (0, 1), got {epsilon}")));
        }
        if epsilon != self.epsilon {
            self.epsilon = epsilon;
            self.reset_interpolants();
        }
        Ok(())
    }

    /// Turns radiance interpolation on or off.
    pub fn set_interpolate(&mut self, on: bool) {
        match (on, self.interp.is_some()) {
            (true, false) => self.interp = Some(Interpolator::new(&self.scene, self.params())),
            (false, true) => self.interp = None,
            _ => {}
        }
    }

    fn params(&self) -> Params {
        Params { memory_limit: self.memory_limit as usize, ..Params::new(self.epsilon) }
    }

    fn reset_interpolants(&mut self) {
        if self.interp.is_some() {
            self.interp = Some(Interpolator::new(&self.scene, self.params()));
        }
    }

    pub fn epsilon(&self) -> f32 {
        self.epsilon
    }

    /// Memory cap of the interpolants in bytes; 0 = none.
    pub fn set_memory_limit(&mut self, bytes: u64) {
        self.memory_limit = bytes;
        if let Some(ip) = &mut self.interp {
            ip.params.memory_limit = bytes as usize;
        }
    }

    pub fn memory_limit(&self) -> u64 {
        self.memory_limit
    }

    /// Moves the camera (view changes invalidate no interpolant).
    pub fn set_camera(&mut self, eye: Vec3, look_at: Vec3, up: Vec3, fov: f32) -> Result<(), SessionError> {
        let bad = |m: &str| Err(SessionError::Invalid(m.to_string()));
        if !(eye.is_finite() && look_at.is_finite() && up.is_finite() && fov.is_finite()) {
            return bad("camera values must be finite");
        }
        if (look_at - eye).length() <= 0.0 {
            return bad("eye and look_at must differ");
        }
        if up.length() <= 0.0 || (look_at - eye).normalize().cross(up.normalize()).length() < 1e-6 {
            return bad("up must be non-zero and not parallel to the view direction");
        }
        if !(fov > 0.0 && fov < 180.0) {
            return bad("fov must be in (0, 180) degrees");
        }
        let c = &self.scene.camera;
        self.scene.camera = Camera { eye, look_at, up, fov, width: c.width, height: c.height };
        Ok(())
    }

    fn accel(&mut self) -> Result<&dyn Accel, SessionError> {
        if self.accel.is_none() {
            self.accel = Some(accel::build(&self.scene, self.backend).map_err(SessionError::Accel)?);
        }
        Ok(self.accel.as_deref().expect("just built"))
    }

    pub fn render(&mut self) -> Result<Frame, SessionError> {
        let opts = RenderOptions { width: self.width, height: self.height, threads: self.threads, progress: false };
        self.accel()?;
        let accel = self.accel.as_deref().expect("built above");
        let (frame, stats) = match &mut self.interp {
            Some(ip) => {
                let (frame, stats, istats, _) = ip.render(&self.scene, accel, self.width, self.height, self.threads);
                self.last_interp = Some(istats);
                (frame, stats)
            }
            None => {
                self.last_interp = None;
                render::render(&self.scene, accel, &opts)
            }
        };
        self.last = Some(stats);
        Ok(frame)
    }

    pub fn render_to_file(&mut self, path: &Path) -> Result<(), SessionError> {
        let frame = self.render()?;
        let opts = WriteOptions { exposure: self.scene.settings.exposure, half: false };
        io::write_rgb(path, frame.width, frame.height, &frame.rgb, opts).map_err(SessionError::Io)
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
