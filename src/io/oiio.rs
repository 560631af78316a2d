//! The cxx bridge to OpenImageIO (`ffi/oiio_bridge.{h,cc}`). C++ exceptions
//! arrive as `Err` with OIIO's own message.
#![allow(unsafe_code)]

use super::Image;
use std::path::Path;

#[cxx::bridge(namespace = "retrace")]
mod bridge {
    struct ImageData {
        width: u32,
        height: u32,
        channels: u32,
        integer: bool,
        pixels: Vec<f32>,
    }

    unsafe extern "C++" {
        include!("retrace/ffi/oiio_bridge.h");
        fn oiio_write(
            path: &str,
            width: u32,
            height: u32,
            channels: u32,
            pixels: &[f32],
            bits: u32,
            half_float: bool,
        ) -> Result<()>;
        fn oiio_read(path: &str) -> Result<ImageData>;
    }
}

fn path_str(path: &Path) -> Result<&str, String> {
    path.to_str().ok_or_else(|| "path is not valid UTF-8".to_string())
}

pub(super) fn write(
    path: &Path,
    w: u32,
    h: u32,
    channels: u32,
    data: &[f32],
    bits: u32,
    half: bool,
) -> Result<(), String> {
    bridge::oiio_write(path_str(path)?, w, h, channels, data, bits, half).map_err(|e| e.what().to_string())
}

pub(super) fn read(path: &Path) -> Result<Image, String> {
    let d = bridge::oiio_read(path_str(path)?).map_err(|e| e.what().to_string())?;
    if d.channels == 0 {
        return Err("image has no channels".into());
    }
    Ok(Image { width: d.width, height: d.height, channels: d.channels, pixels: d.pixels, integer: d.integer })
}
