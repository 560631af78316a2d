use super::*;
use glam::Vec3;

fn gradient(w: u32, h: u32) -> Vec<Vec3> {
    (0..w * h).map(|i| Vec3::new((i % w) as f32 / w as f32, (i / w) as f32 / h as f32, 0.25) * 2.0).collect()
}

#[test]
fn exr_round_trips_linear_floats() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (17, 9);
    let px = gradient(w, h);
    for half in [false, true] {
        let p = dir.path().join(format!("a{half}.exr"));
        write_rgb(&p, w, h, &px, WriteOptions { exposure: 1.0, half, window: None }).unwrap();
        let img = read_image(&p).unwrap();
        assert_eq!((img.width, img.height, img.integer), (w, h, false));
        let tol = if half { 2e-3 } else { 0.0 };
        for (a, b) in img.rgb().iter().zip(&px) {
            assert!((*a - *b).abs().max_element() <= tol * b.max_element().max(1.0), "{a} vs {b}");
        }
        // Values above 1 survive: radiance, not display values.
        assert!(img.rgb().iter().any(|p| p.x > 1.5));
    }
}

#[test]
fn exr_written_here_is_read_by_the_other_library() {
    // Whatever library wrote it, the pure-Rust reader agrees.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.exr");
    let px = gradient(8, 4);
    write_rgb(&p, 8, 4, &px, WriteOptions::default()).unwrap();
    let img = read_with_image_crate(&p).unwrap();
    assert_eq!((img.width, img.height), (8, 4));
    assert!((img.rgb()[9] - px[9]).abs().max_element() < 1e-6);
}

#[test]
fn png_is_srgb_encoded_and_decodes_back() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.png");
    let px = vec![Vec3::new(0.0, 0.2140, 1.0), Vec3::splat(4.0)];
    write_rgb(&p, 2, 1, &px, WriteOptions::default()).unwrap();
    let img = read_image(&p).unwrap();
    assert!(img.integer);
    let enc = img.rgb();
    // 0.214 linear is 0.5 in sRGB; values over 1 clamp.
    assert!((enc[0].y - 0.5).abs() < 2.0 / 255.0, "{}", enc[0].y);
    assert_eq!(enc[1], Vec3::ONE);
    let lin = img.linear_rgb();
    assert!((lin[0].y - 0.214).abs() < 0.005);
}

#[test]
fn every_format_writes() {
    let dir = tempfile::tempdir().unwrap();
    for ext in ["exr", "hdr", "tif", "png", "jpg"] {
        let p = dir.path().join(format!("f.{ext}"));
        write_rgb(&p, 4, 3, &gradient(4, 3), WriteOptions::default()).unwrap_or_else(|e| panic!("{ext}: {e}"));
        let img = read_image(&p).unwrap();
        assert_eq!((img.width, img.height), (4, 3), "{ext}");
    }
}

#[test]
fn failures_are_errors_and_keep_earlier_files() {
    let dir = tempfile::tempdir().unwrap();
    let e = write_rgb(&dir.path().join("a.bmpx"), 1, 1, &[Vec3::ONE], WriteOptions::default()).unwrap_err();
    assert!(e.message.contains("unknown image format"), "{e}");
    let e = write_rgb(&dir.path().join("a.png"), 2, 2, &[Vec3::ONE], WriteOptions::default()).unwrap_err();
    assert!(e.message.contains("pixels"), "{e}");
    // A write into a missing folder fails without touching anything.
    let e = write_rgb(&dir.path().join("no/such/dir/a.exr"), 1, 1, &[Vec3::ONE], WriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("a.exr"), "{e}");
    // An existing image survives a failed overwrite.
    let keep = dir.path().join("keep.png");
    write_rgb(&keep, 1, 1, &[Vec3::ONE], WriteOptions::default()).unwrap();
    let before = std::fs::read(&keep).unwrap();
    assert!(write_rgb(&keep, 3, 3, &[Vec3::ONE], WriteOptions::default()).is_err());
    assert_eq!(std::fs::read(&keep).unwrap(), before);
    assert!(read_image(&dir.path().join("missing.png")).is_err());
    std::fs::write(dir.path().join("junk.png"), b"not a png").unwrap();
    assert!(read_image(&dir.path().join("junk.png")).is_err());
}

#[test]
fn the_pure_rust_fallback_writes_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let data: Vec<f32> = gradient(4, 3).iter().flat_map(|p| p.to_array()).map(|x| x.min(1.0)).collect();
    for (ext, f) in
        [("exr", Format::Exr), ("hdr", Format::Hdr), ("tif", Format::Tiff), ("png", Format::Png), ("jpg", Format::Jpeg)]
    {
        let p = dir.path().join(format!("r.{ext}"));
        write_with_image_crate(&p, f, 4, 3, &data).unwrap_or_else(|e| panic!("{ext}: {e}"));
        let img = read_with_image_crate(&p).unwrap();
        assert_eq!((img.width, img.height), (4, 3), "{ext}");
        if f == Format::Exr {
            assert!((img.rgb()[5] - Vec3::from_slice(&data[15..18])).abs().max_element() < 1e-6);
        }
    }
}

/// Writes the (x0, y0, w, h) rectangle of a `full` frame as a tile.
fn tile(dir: &Path, name: &str, full: (u32, u32), px: &[Vec3], (x0, y0, w, h): (u32, u32, u32, u32)) -> PathBuf {
    let p = dir.join(name);
    let rgb: Vec<Vec3> =
        (0..h).flat_map(|y| (0..w).map(move |x| ((y0 + y) * full.0 + x0 + x) as usize)).map(|i| px[i]).collect();
    let window = Window { x: x0 as i32, y: y0 as i32, full_width: full.0, full_height: full.1 };
    write_rgb(&p, w, h, &rgb, WriteOptions { window: Some(window), ..Default::default() }).unwrap();
    p
}

#[test]
fn tiles_keep_their_place_and_merge_into_the_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (23, 11);
    let px = gradient(w, h);
    let a = tile(dir.path(), "a.exr", (w, h), &px, (0, 0, 9, 11));
    let b = tile(dir.path(), "b.exr", (w, h), &px, (9, 0, 14, 4));
    let c = tile(dir.path(), "c.exr", (w, h), &px, (9, 4, 14, 7));
    let img = read_image(&b).unwrap();
    assert_eq!((img.width, img.height), (14, 4));
    assert_eq!(img.window, Some(Window { x: 9, y: 0, full_width: w, full_height: h }));
    // Whichever library wrote the tile, the pure-Rust reader agrees.
    assert_eq!(read_with_image_crate(&b).unwrap(), img);
    // A whole frame has no window.
    let whole = dir.path().join("whole.exr");
    write_rgb(&whole, w, h, &px, WriteOptions::default()).unwrap();
    assert_eq!(read_image(&whole).unwrap().window, None);
    // In any order, the tiles are the frame, bit for bit.
    let (mw, mh, rgb) = merge_tiles(&[c.clone(), a.clone(), b.clone()]).unwrap();
    assert_eq!((mw, mh), (w, h));
    assert_eq!(rgb, px);
    // A gap, an overlap, a tile of another frame, a whole frame among
    // tiles, a tile outside PNG: each refused, naming the file.
    let gap = merge_tiles(&[a.clone(), b.clone()]).unwrap_err();
    assert!(gap.message.contains("98 pixels") && gap.message.contains("(9, 4)"), "{gap}");
    let twice = tile(dir.path(), "twice.exr", (w, h), &px, (8, 3, 2, 2));
    let over = merge_tiles(&[a.clone(), b.clone(), c.clone(), twice.clone()]).unwrap_err();
    assert!(over.path == twice && over.message.contains("overlaps"), "{over}");
    let other = tile(dir.path(), "other.exr", (w + 1, h), &gradient(w + 1, h), (0, 0, 9, 11));
    let e = merge_tiles(&[a.clone(), other.clone()]).unwrap_err();
    assert!(e.path == other && e.message.contains("24×11"), "{e}");
    assert!(merge_tiles(&[whole, a]).is_err());
    // A tile claiming a frame past the size limit: an error, not a 480 GB
    // allocation.
    let huge = dir.path().join("huge.exr");
    let window = Some(Window { x: 0, y: 0, full_width: 200_000, full_height: 200_000 });
    write_rgb(&huge, 2, 2, &px[..4], WriteOptions { window, ..Default::default() }).unwrap();
    let e = merge_tiles(&[huge]).unwrap_err();
    assert!(e.message.contains("out of range"), "{e}");
    assert!(merge_tiles(&[]).is_err());
    let png = dir.path().join("t.png");
    let window = Some(Window { x: 0, y: 0, full_width: 4, full_height: 4 });
    let e = write_rgb(&png, 2, 2, &px[..4], WriteOptions { window, ..Default::default() }).unwrap_err();
    assert!(e.message.contains("EXR"), "{e}");
}
