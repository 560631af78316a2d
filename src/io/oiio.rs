//! The cxx bridge to OpenImageIO (`ffi/oiio_bridge.{h,cc}`). C++ exceptions
//! arrive as `Err` with OIIO's own message. OpenImageIO itself is in a
//! plugin the bridge loads at the first image (`plugin`), so that commands
//! without images never load its libraries.
#![allow(unsafe_code)]

use super::{Image, Window};
use std::path::{Path, PathBuf};

// The bridge passes the plugin path with each call: 9 arguments.
#[allow(clippy::too_many_arguments)]
#[cxx::bridge(namespace = "retrace")]
mod bridge {
    /// `retrace_oiio_window` (ffi/oiio_plugin.h): full_width 0 for a whole frame.
    struct Window {
        x: i32,
        y: i32,
        full_width: u32,
        full_height: u32,
    }

    struct ImageData {
        width: u32,
        height: u32,
        channels: u32,
        integer: bool,
        pixels: Vec<f32>,
        window: Window,
    }

    unsafe extern "C++" {
        include!("retrace/ffi/oiio_bridge.h");
        fn oiio_write(
            plugin_path: &str,
            path: &str,
            width: u32,
            height: u32,
            channels: u32,
            pixels: &[f32],
            bits: u32,
            half_float: bool,
            window: Window,
        ) -> Result<()>;
        fn oiio_read(plugin_path: &str, path: &str) -> Result<ImageData>;
    }
}

/// Where the plugin is: `RETRACE_OIIO_PLUGIN` if set and not empty, else beside the
/// executable (an installed copy), else where the build put it.
pub fn plugin() -> PathBuf {
    const NAME: &str = "libretrace_oiio.so";
    // Empty counts as unset (dlopen of "" would open the program itself).
    if let Some(p) = std::env::var_os("RETRACE_OIIO_PLUGIN").filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    let beside = std::env::current_exe().ok().and_then(|e| Some(e.parent()?.join(NAME)));
    match beside {
        Some(b) if b.exists() => b,
        _ => PathBuf::from(env!("RETRACE_OIIO_PLUGIN_BUILT")),
    }
}

fn path_str(path: &Path) -> Result<&str, String> {
    path.to_str().ok_or_else(|| "path is not valid UTF-8".to_string())
}

#[allow(clippy::too_many_arguments)]
pub(super) fn write(
    path: &Path,
    w: u32,
    h: u32,
    channels: u32,
    data: &[f32],
    bits: u32,
    half: bool,
    window: Option<Window>,
) -> Result<(), String> {
    let p = plugin();
    let window = match window {
        Some(t) => bridge::Window { x: t.x, y: t.y, full_width: t.full_width, full_height: t.full_height },
        None => bridge::Window { x: 0, y: 0, full_width: 0, full_height: 0 },
    };
    bridge::oiio_write(path_str(&p)?, path_str(path)?, w, h, channels, data, bits, half, window)
        .map_err(|e| e.what().to_string())
}

pub(super) fn read(path: &Path) -> Result<Image, String> {
    let p = plugin();
    let d = bridge::oiio_read(path_str(&p)?, path_str(path)?).map_err(|e| e.what().to_string())?;
    if d.channels == 0 {
        return Err("image has no channels".into());
    }
    let t = &d.window;
    let window =
        (t.full_width > 0).then_some(Window { x: t.x, y: t.y, full_width: t.full_width, full_height: t.full_height });
    Ok(Image { width: d.width, height: d.height, channels: d.channels, pixels: d.pixels, integer: d.integer, window })
}
