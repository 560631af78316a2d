//! Camera paths (`retrace render --camera-path`): the camera at each frame
//! of an animation, from keyframes in time or from a list of frames.
//!
//! Keyframes are eased through by a cubic Hermite spline with Catmull–Rom
//! tangents in time (eye and target; it passes through every key and its
//! velocity is continuous), `up` and `fov` linearly; the path is sampled
//! at `fps` frames per unit of `time`, from the first key to the last. The
//! format is documented in `scenes/README.md`, "Camera paths".

use super::toml::{Ctx, Table, root};
use super::{Camera, Scene, SceneError, read_file, utf8};
use glam::DVec3;
use std::path::{Path, PathBuf};

/// Frames a path may have.
pub const MAX_PATH_FRAMES: usize = 100_000;

/// The camera of every frame of a path (size from the scene).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraPath {
    pub file: PathBuf,
    pub frames: Vec<Camera>,
}

/// A keyframe: the camera at a time.
#[derive(Clone, Copy, Debug)]
struct Key {
    time: f64,
    eye: DVec3,
    look_at: DVec3,
    up: DVec3,
    fov: f64,
}

impl CameraPath {
    pub fn load(path: &Path, scene: &Scene) -> Result<CameraPath, SceneError> {
        let bytes = read_file(path, "camera path")?;
        Self::parse(utf8(&bytes, path)?, path, scene)
    }

    /// Reads a path for `scene` (whose camera gives the defaults of `up`
    /// and `fov`, and the frame size).
    pub fn parse(text: &str, path: &Path, scene: &Scene) -> Result<CameraPath, SceneError> {
        let ctx = Ctx { text, file: path };
        let root = root(&ctx, text)?;
        let top = Table::new(&ctx, root.get_ref(), root.span(), "camera path".into());
        let base = &scene.camera;
        let read = |t: &Table, time: bool| -> Result<Key, SceneError> {
            let time =
                if time { f64::from(t.f32_checked("time", None, "a finite number", |x| x.is_finite())?) } else { 0.0 };
            let eye = t.req_vec3("eye")?;
            let look_at = t.req_vec3("look_at")?;
            let up = t.direction("up", Some(base.up))?;
            let fov = t.f32_checked("fov", Some(base.fov), "in (0, 180) degrees", |x| x > 0.0 && x < 180.0)?;
            t.finish()?;
            let key =
                Key { time, eye: eye.as_dvec3(), look_at: look_at.as_dvec3(), up: up.as_dvec3(), fov: fov.into() };
            // Each key is a camera of its own.
            camera(&key, base).check().map_err(|m| t.err(t.span.clone(), m))?;
            Ok(key)
        };
        let keys = top.tables("keys")?;
        let listed = top.tables("frames")?;
        let fps = match top.get("fps") {
            Some(_) if keys.is_empty() => return Err(top.err(top.span.clone(), "camera path: `fps` goes with `keys`")),
            Some(_) => f64::from(top.f32_checked("fps", None, "in (0, 1000]", |x| x > 0.0 && x <= 1000.0)?),
            None => 24.0,
        };
        top.finish()?;
        let frames = match (keys.is_empty(), listed.is_empty()) {
            (false, true) => {
                if keys.len() < 2 {
                    return Err(top.err(top.span.clone(), "camera path: `keys` needs at least two keyframes"));
                }
                let mut ks = Vec::with_capacity(keys.len());
                for t in &keys {
                    let k = read(t, true)?;
                    if ks.last().is_some_and(|p: &Key| k.time <= p.time) {
                        return Err(
                            t.err(t.span.clone(), format!("{}: `time` must be later than the key before", t.what))
                        );
                    }
                    ks.push(k);
                }
                let span = ks[ks.len() - 1].time - ks[0].time;
                let n = (span * fps + 1e-9).floor() + 1.0;
                if n.is_nan() || n > MAX_PATH_FRAMES as f64 {
                    return Err(top.err(top.span.clone(), format!("camera path: more than {MAX_PATH_FRAMES} frames")));
                }
                let mut out = Vec::with_capacity(n as usize);
                for i in 0..n as usize {
                    let c = camera(&sample(&ks, ks[0].time + i as f64 / fps), base);
                    // Between keys the spline can pass where no camera can
                    // be (its eye on its target).
                    c.check().map_err(|m| top.err(top.span.clone(), format!("camera path, frame {i}: {m}")))?;
                    out.push(c);
                }
                out
            }
            (true, false) => {
                if listed.len() > MAX_PATH_FRAMES {
                    return Err(top.err(top.span.clone(), format!("camera path: more than {MAX_PATH_FRAMES} frames")));
                }
                listed.iter().map(|t| read(t, false).map(|k| camera(&k, base))).collect::<Result<_, _>>()?
            }
            _ => return Err(top.err(top.span.clone(), "camera path: give either `keys` or `frames`, one of them")),
        };
        Ok(CameraPath { file: path.to_path_buf(), frames })
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

fn camera(k: &Key, base: &Camera) -> Camera {
    Camera {
        eye: k.eye.as_vec3(),
        look_at: k.look_at.as_vec3(),
        up: k.up.as_vec3(),
        fov: k.fov as f32,
        width: base.width,
        height: base.height,
    }
}

/// The keyframes' camera at time t (within their span).
fn sample(ks: &[Key], t: f64) -> Key {
    let last = ks.len() - 1;
    let i = ks.partition_point(|k| k.time <= t).saturating_sub(1).min(last - 1);
    let (a, b) = (&ks[i], &ks[i + 1]);
    let dt = b.time - a.time;
    let s = ((t - a.time) / dt).clamp(0.0, 1.0);
    // Catmull–Rom tangents for uneven times; one-sided at the ends.
    let tangent = |j: usize, f: fn(&Key) -> DVec3| {
        let (p, n) = (j.saturating_sub(1), (j + 1).min(last));
        (f(&ks[n]) - f(&ks[p])) / (ks[n].time - ks[p].time)
    };
    let (s2, s3) = (s * s, s * s * s);
    let (h00, h10, h01, h11) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
    let hermite =
        |f: fn(&Key) -> DVec3| f(a) * h00 + tangent(i, f) * (h10 * dt) + f(b) * h01 + tangent(i + 1, f) * (h11 * dt);
    let up = a.up.lerp(b.up, s);
    Key {
        time: t,
        eye: hermite(|k| k.eye),
        look_at: hermite(|k| k.look_at),
        // Opposite ups between keys would pass through zero.
        up: if up.length_squared() > 1e-12 { up.normalize() } else { a.up },
        fov: a.fov + (b.fov - a.fov) * s,
    }
}

/// Frame numbers `A..B` (B excluded) of a path of `n` frames.
pub fn parse_range(text: &str, n: usize) -> Result<std::ops::Range<usize>, String> {
    let bad = || format!("--frames must be A..B with 0 <= A < B <= {n} (the path's frame count), got `{text}`");
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let (a, b): (usize, usize) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if a >= b || b > n {
        return Err(bad());
    }
    Ok(a..b)
}

/// For tests: a path from explicit cameras.
impl From<Vec<Camera>> for CameraPath {
    fn from(frames: Vec<Camera>) -> Self {
        CameraPath { file: PathBuf::from("<cameras>"), frames }
    }
}
