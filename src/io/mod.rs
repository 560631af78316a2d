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
    /// Where the pixels lie in a larger frame, if the file says so (a tile).
    pub window: Option<Window>,
}

/// Where an image's pixels lie in its frame: EXR's data window inside its
/// display window, which OpenImageIO, `oiiotool` and compositors read. A
/// tile rendered with `--region` carries it, so `merge` needs nothing else.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// The top left pixel, from the frame's top left.
    pub x: i32,
    pub y: i32,
    pub full_width: u32,
    pub full_height: u32,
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
    /// The image is this part of a larger frame (EXR only).
    pub window: Option<Window>,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions { exposure: 1.0, half: false, window: None }
    }
}

/// Writes linear RGB pixels (rows top to bottom).
pub fn write_rgb(path: &Path, width: u32, height: u32, rgb: &[Vec3], opts: WriteOptions) -> Result<(), IoError> {
    if rgb.len() != width as usize * height as usize {
        return Err(err(path, format!("{} pixels for a {width}×{height} image", rgb.len())));
    }
    let format = format_of(path)?;
    if opts.window.is_some() && format != Format::Exr {
        return Err(err(path, "a tile keeps its place in the frame only in EXR: write it as .exr"));
    }
    let eight_bit = matches!(format, Format::Png | Format::Jpeg);
    let data: Vec<f32> = if eight_bit {
        rgb.iter().flat_map(|p| (*p * opts.exposure).to_array().map(linear_to_srgb)).collect()
    } else {
        rgb.iter().flat_map(|p| p.to_array()).collect()
    };
    let name = path.file_name().ok_or_else(|| err(path, "not a file name"))?.to_string_lossy();
    let tmp =
        path.with_file_name(format!(".{name}.partial.{}", path.extension().unwrap_or_default().to_string_lossy()));
    let result = write_raw(&tmp, format, width, height, &data, opts.half && format == Format::Exr, opts.window);
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| err(path, format!("cannot move the image into place: {e}"))),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(IoError { path: path.to_path_buf(), message: e.message })
        }
    }
}

#[cfg(feature = "oiio")]
fn write_raw(
    path: &Path,
    format: Format,
    w: u32,
    h: u32,
    data: &[f32],
    half: bool,
    window: Option<Window>,
) -> Result<(), IoError> {
    let bits = if matches!(format, Format::Png | Format::Jpeg) { 8 } else { 32 };
    oiio::write(path, w, h, 3, data, bits, half, window).map_err(|m| err(path, m))
}

#[cfg(not(feature = "oiio"))]
fn write_raw(
    path: &Path,
    format: Format,
    w: u32,
    h: u32,
    data: &[f32],
    _half: bool,
    window: Option<Window>,
) -> Result<(), IoError> {
    match window {
        Some(t) => write_exr_tile(path, w, h, data, t),
        None => write_with_image_crate(path, format, w, h, data),
    }
}

/// An EXR whose data window is `window` (the `image` crate writes whole
/// frames only), with the `exr` crate that `image` itself uses.
#[cfg_attr(feature = "oiio", allow(dead_code))]
fn write_exr_tile(path: &Path, w: u32, h: u32, data: &[f32], window: Window) -> Result<(), IoError> {
    use exr::prelude::*;
    let at = |p: Vec2<usize>| {
        let i = 3 * (p.y() * w as usize + p.x());
        (data[i], data[i + 1], data[i + 2])
    };
    let mut attributes = LayerAttributes::named("");
    attributes.layer_position = Vec2(window.x, window.y);
    let layer = Layer::new((w as usize, h as usize), attributes, Encoding::FAST_LOSSLESS, SpecificChannels::rgb(at));
    let mut image = exr::image::Image::from_layer(layer);
    image.attributes.display_window =
        IntegerBounds::new((0, 0), (window.full_width as usize, window.full_height as usize));
    image.write().to_file(path).map_err(|e| err(path, e.to_string()))
}

/// The pixels of an EXR tile's data window, with the `exr` crate.
#[cfg_attr(feature = "oiio", allow(dead_code))]
fn read_exr_tile(path: &Path, window: Window) -> Result<Image, IoError> {
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |size, _| (size.width(), vec![0f32; 3 * size.width() * size.height()]),
        |(w, px): &mut (usize, Vec<f32>), p: Vec2<usize>, (r, g, b, _): (f32, f32, f32, f32)| {
            let i = 3 * (p.y() * *w + p.x());
            px[i..i + 3].copy_from_slice(&[r, g, b]);
        },
    )
    .map_err(|e| err(path, e.to_string()))?;
    let size = img.layer_data.size;
    let pixels = img.layer_data.channel_data.pixels.1;
    Ok(self::Image {
        width: size.width() as u32,
        height: size.height() as u32,
        channels: 3,
        pixels,
        integer: false,
        window: Some(window),
    })
}

/// The data window of an EXR file, where it is not the whole display window.
#[cfg_attr(feature = "oiio", allow(dead_code))]
fn exr_window(path: &Path) -> Result<Option<Window>, IoError> {
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| err(path, e.to_string()))?;
    let Some(header) = meta.headers.first() else { return Ok(None) };
    let full = header.shared_attributes.display_window;
    let (pos, size) = (header.own_attributes.layer_position, header.layer_size);
    if pos == full.position && size == full.size {
        return Ok(None);
    }
    Ok(Some(Window {
        x: pos.x() - full.position.x(),
        y: pos.y() - full.position.y(),
        full_width: full.size.width() as u32,
        full_height: full.size.height() as u32,
    }))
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
    // `image` spreads a tile over its whole frame: a tile is read as one.
    if format_of(path).ok() == Some(Format::Exr)
        && let Some(window) = exr_window(path)?
    {
        return read_exr_tile(path, window);
    }
    let img = image::open(path).map_err(|e| err(path, e.to_string()))?;
    let integer = !matches!(img.color(), image::ColorType::Rgb32F | image::ColorType::Rgba32F);
    let rgb = img.to_rgb32f();
    Ok(Image { width: rgb.width(), height: rgb.height(), channels: 3, pixels: rgb.into_raw(), integer, window: None })
}

/// Puts tiles (EXR files whose data window says where they lie, as
/// `render --region` writes them) together into their frame: width,
/// height, linear RGB. The tiles must agree on the frame and cover each of
/// its pixels exactly once: a missing or doubled tile is an error naming
/// it, not a black hole or a silent overwrite.
pub fn merge_tiles(tiles: &[PathBuf]) -> Result<(u32, u32, Vec<Vec3>), IoError> {
    let first = tiles.first().ok_or_else(|| err(Path::new("merge"), "no tiles given"))?;
    if tiles.len() >= u16::MAX as usize {
        return Err(err(first, format!("{} tiles: at most {} can be merged", tiles.len(), u16::MAX - 1)));
    }
    let mut frame: Option<(u32, u32, Vec<Vec3>, Vec<u16>)> = None;
    for (index, path) in tiles.iter().enumerate() {
        let img = read_image(path)?;
        let win = img.window.unwrap_or(Window { x: 0, y: 0, full_width: img.width, full_height: img.height });
        let (fw, fh) = (win.full_width, win.full_height);
        // The file's word on its frame is checked before it is allocated.
        crate::scene::check_image_size(fw, fh).map_err(|e| err(path, format!("its frame: {e}")))?;
        let (w, h, rgb, owner) = frame.get_or_insert_with(|| {
            let n = fw as usize * fh as usize;
            (fw, fh, vec![Vec3::ZERO; n], vec![u16::MAX; n])
        });
        if (fw, fh) != (*w, *h) {
            return Err(err(path, format!("is a tile of a {fw}×{fh} frame, {} of a {w}×{h} one", first.display())));
        }
        let inside = win.x >= 0
            && win.y >= 0
            && win.x as u64 + img.width as u64 <= fw as u64
            && win.y as u64 + img.height as u64 <= fh as u64;
        if !inside {
            return Err(err(
                path,
                format!(
                    "its {}×{} pixels at ({}, {}) reach outside its {fw}×{fh} frame",
                    img.width, img.height, win.x, win.y
                ),
            ));
        }
        let values = img.linear_rgb();
        for ty in 0..img.height {
            for tx in 0..img.width {
                let px = (win.y as u32 + ty) as usize * fw as usize + (win.x as u32 + tx) as usize;
                if owner[px] != u16::MAX {
                    let other = &tiles[owner[px] as usize];
                    return Err(err(
                        path,
                        format!("overlaps {} at pixel ({}, {})", other.display(), px % fw as usize, px / fw as usize),
                    ));
                }
                owner[px] = index as u16;
                rgb[px] = values[(ty * img.width + tx) as usize];
            }
        }
    }
    let (w, h, rgb, owner) = frame.expect("at least one tile");
    if let Some(px) = owner.iter().position(|&o| o == u16::MAX) {
        let missing = owner.iter().filter(|&&o| o == u16::MAX).count();
        return Err(err(
            first,
            format!(
                "the tiles leave {missing} pixels of the {w}×{h} frame uncovered, the first at ({}, {})",
                px % w as usize,
                px / w as usize
            ),
        ));
    }
    Ok((w, h, rgb))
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
