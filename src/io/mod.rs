//! Images in and out. OpenImageIO through a cxx bridge (feature `oiio`, on by
//! default) or the pure-Rust `image` crate. The format follows the
//! extension: EXR (float or half), HDR and TIFF keep linear float radiance;
//! PNG and JPEG get exposure, clamping and the sRGB transfer, 8 bits.
//! Files are written beside the target and renamed into place, so a failed
//! write never destroys an earlier image.

#[cfg(feature = "oiio")]
mod oiio;

use glam::Vec3;
use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Debug)]
pub struct IoError {
    pub path: PathBuf,
    pub message: String,
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}
impl std::error::Error for IoError {}

fn err(path: &Path, message: impl Into<String>) -> IoError {
    IoError { path: path.to_path_buf(), message: message.into() }
}

/// A decoded image: `channels` floats per pixel, rows top to bottom.
/// `integer` is set when the file stored integers (so it holds sRGB-encoded
/// values in [0, 1], not linear radiance).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub channels: u32,
    pub pixels: Vec<f32>,
    pub integer: bool,
}

impl Image {
    /// RGB per pixel (grey replicated, alpha dropped), in the file's encoding.
    pub fn rgb(&self) -> Vec<Vec3> {
        let c = self.channels as usize;
        self.pixels
            .chunks_exact(c.max(1))
            .map(|p| match c {
                1 | 2 => Vec3::splat(p[0]),
                _ => Vec3::new(p[0], p[1], p[2]),
            })
            .collect()
    }
    /// Linear RGB: sRGB-decodes integer files (textures are authored so).
    pub fn linear_rgb(&self) -> Vec<Vec3> {
        let rgb = self.rgb();
        if !self.integer {
            return rgb;
        }
        rgb.into_iter().map(|p| Vec3::new(srgb_to_linear(p.x), srgb_to_linear(p.y), srgb_to_linear(p.z))).collect()
    }
}

pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.0031308 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Exr,
    Hdr,
    Tiff,
    Png,
    Jpeg,
}

fn format_of(path: &Path) -> Result<Format, IoError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
    Ok(match ext.as_str() {
        "exr" => Format::Exr,
        "hdr" => Format::Hdr,
        "tif" | "tiff" => Format::Tiff,
        "png" => Format::Png,
        "jpg" | "jpeg" => Format::Jpeg,
        _ => return Err(err(path, "unknown image format (use .exr, .hdr, .tif, .png or .jpg)")),
    })
}

/// How to write a linear RGB frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriteOptions {
    /// Multiplier before the sRGB transfer of 8-bit formats.
    pub exposure: f32,
    /// EXR as 16-bit half floats instead of 32-bit.
    pub half: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions { exposure: 1.0, half: false }
    }
}

/// Writes linear RGB pixels (rows top to bottom).
pub fn write_rgb(path: &Path, width: u32, height: u32, rgb: &[Vec3], opts: WriteOptions) -> Result<(), IoError> {
    if rgb.len() != width as usize * height as usize {
        return Err(err(path, format!("{} pixels for a {width}×{height} image", rgb.len())));
    }
    let format = format_of(path)?;
    let eight_bit = matches!(format, Format::Png | Format::Jpeg);
    let data: Vec<f32> = if eight_bit {
        rgb.iter().flat_map(|p| (*p * opts.exposure).to_array().map(linear_to_srgb)).collect()
    } else {
        rgb.iter().flat_map(|p| p.to_array()).collect()
    };
    let name = path.file_name().ok_or_else(|| err(path, "not a file name"))?.to_string_lossy();
    let tmp =
        path.with_file_name(format!(".{name}.partial.{}", path.extension().unwrap_or_default().to_string_lossy()));
    let result = write_raw(&tmp, format, width, height, &data, opts.half && format == Format::Exr);
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| err(path, format!("cannot move the image into place: {e}"))),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(IoError { path: path.to_path_buf(), message: e.message })
        }
    }
}

#[cfg(feature = "oiio")]
fn write_raw(path: &Path, format: Format, w: u32, h: u32, data: &[f32], half: bool) -> Result<(), IoError> {
    let bits = if matches!(format, Format::Png | Format::Jpeg) { 8 } else { 32 };
    oiio::write(path, w, h, 3, data, bits, half).map_err(|m| err(path, m))
}

#[cfg(not(feature = "oiio"))]
fn write_raw(path: &Path, format: Format, w: u32, h: u32, data: &[f32], _half: bool) -> Result<(), IoError> {
    write_with_image_crate(path, format, w, h, data)
}

#[cfg_attr(feature = "oiio", allow(dead_code))]
fn write_with_image_crate(path: &Path, format: Format, w: u32, h: u32, data: &[f32]) -> Result<(), IoError> {
    use image::{ImageFormat, Rgb32FImage, RgbImage};
    let fail = |e: image::ImageError| err(path, e.to_string());
    match format {
        Format::Png | Format::Jpeg => {
            let bytes: Vec<u8> = data.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
            let img = RgbImage::from_raw(w, h, bytes).ok_or_else(|| err(path, "buffer size"))?;
            let f = if format == Format::Png { ImageFormat::Png } else { ImageFormat::Jpeg };
            img.save_with_format(path, f).map_err(fail)
        }
        Format::Exr | Format::Hdr | Format::Tiff => {
            let img = Rgb32FImage::from_raw(w, h, data.to_vec()).ok_or_else(|| err(path, "buffer size"))?;
            let f = match format {
                Format::Exr => ImageFormat::OpenExr,
                Format::Hdr => ImageFormat::Hdr,
                _ => ImageFormat::Tiff,
            };
            image::DynamicImage::ImageRgb32F(img).save_with_format(path, f).map_err(fail)
        }
    }
}

pub fn read_image(path: &Path) -> Result<Image, IoError> {
    if !path.exists() {
        return Err(err(path, "no such file"));
    }
    read_raw(path)
}

#[cfg(feature = "oiio")]
fn read_raw(path: &Path) -> Result<Image, IoError> {
    oiio::read(path).map_err(|m| err(path, m))
}

#[cfg(not(feature = "oiio"))]
fn read_raw(path: &Path) -> Result<Image, IoError> {
    read_with_image_crate(path)
}

#[cfg_attr(feature = "oiio", allow(dead_code))]
fn read_with_image_crate(path: &Path) -> Result<Image, IoError> {
    let img = image::open(path).map_err(|e| err(path, e.to_string()))?;
    let integer = !matches!(img.color(), image::ColorType::Rgb32F | image::ColorType::Rgba32F);
    let rgb = img.to_rgb32f();
    Ok(Image { width: rgb.width(), height: rgb.height(), channels: 3, pixels: rgb.into_raw(), integer })
}

/// The OpenImageIO plugin this build loads at its first image (None
/// without feature `oiio`).
pub fn oiio_plugin() -> Option<PathBuf> {
    #[cfg(feature = "oiio")]
    return Some(oiio::plugin());
    #[cfg(not(feature = "oiio"))]
    None
}

/// Which image library this build writes with.
pub fn library() -> &'static str {
    if cfg!(feature = "oiio") { "OpenImageIO" } else { "image crate" }
}

#[cfg(test)]
mod tests;
