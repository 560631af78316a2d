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
        write_rgb(&p, w, h, &px, WriteOptions { exposure: 1.0, half }).unwrap();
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
