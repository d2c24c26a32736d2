//! The `defish correct` command as geometry.md §6 fixes it: results against the f64 reference through
//! real files, channels and bit depth kept, and every bad input refused with an `error:` line,
//! exit status 1 or 2 and no output file left behind.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{psnr, random_image, rng};
use defish::model::{Circle, Mapping};
use defish::raster::View;
use defish::{reference, synth, Interp};
use glam::DVec2;
use image::DynamicImage;

use common::{defish, p, stderr};

/// Interior PSNR of the CLI's output against the f64 reference rendered from the same input
/// file: the outside check's measure. Interior = source at least 1 px inside the rim.
fn interior_psnr(input: &DynamicImage, output: &DynamicImage, m: &Mapping) -> f64 {
    let src = input.to_rgb8();
    let view = View { width: src.width(), height: src.height(), channels: 3, data: src.as_raw() };
    let want = reference::render(view, m, Interp::Bilinear);
    let got = output.to_rgb8();
    assert_eq!((got.width(), got.height()), (m.view.width, m.view.height));
    let mut mask = Vec::new();
    for row in 0..m.view.height {
        for col in 0..m.view.width {
            mask.extend([m.rim_distance(DVec2::new(f64::from(col) + 0.5, f64::from(row) + 0.5)).unwrap() >= 1.0; 3]);
        }
    }
    let a: Vec<f64> = got.as_raw().iter().map(|&v| f64::from(v)).collect();
    let b: Vec<f64> = want.iter().map(|&v| f64::from(v)).collect();
    psnr(&a, &b, &mask, 255.0)
}

/// An off-centre circle on a non-square canvas at 180° and 200°, with an explicit output size:
/// interior PSNR ≥ 70 dB against the reference (74-75 measured; a half-pixel slip scores about 45), and nothing
/// on stderr.
#[test]
fn correct_matches_reference() {
    let dir = tempfile::tempdir().unwrap();
    let circle = Circle::new(352.3, 228.7, 214.6);
    for fov in [180.0, 200.0] {
        let input = dir.path().join(format!("fish{fov}.png"));
        let output = dir.path().join(format!("out{fov}.png"));
        let img: DynamicImage = synth::fisheye(700, 480, &circle, fov).into();
        img.save(&input).unwrap();
        let o = defish(&[
            "correct", p(&input), "-o", p(&output), "--fov", &fov.to_string(),
            "--circle", "352.3,228.7,214.6", "--interp", "bilinear", "--size", "520x410",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(stderr(&o), "", "stderr must stay quiet");
        let m = Mapping::new(circle, fov, Some((520, 410))).unwrap();
        let score = interior_psnr(&img, &image::open(&output).unwrap(), &m);
        eprintln!("fov {fov}: interior PSNR {score:.1} dB");
        assert!(score >= 70.0, "fov {fov}: interior PSNR {score:.1} dB (74-75 measured)");
    }
}

/// Gray, gray+alpha, RGB and RGBA at 8 and 16 bits come out with the same channels and depth,
/// match the reference (1 level of 8 bits), carry 16 bits where the input has them, and are
/// transparent outside the circle where they have alpha.
#[test]
fn channels_and_depth_are_kept() {
    use image::ColorType as C;
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rng("channels_and_depth");
    let (w, h) = (160, 120);
    let circle = Circle::new(78.5, 61.0, 55.0);
    let m = Mapping::new(circle, 160.0, None).unwrap();
    for (color, ext) in [
        (C::L8, "png"), (C::La8, "png"), (C::Rgb8, "tif"), (C::Rgba8, "png"),
        (C::L16, "png"), (C::La16, "png"), (C::Rgb16, "png"), (C::Rgba16, "tif"),
    ] {
        let channels = usize::from(color.channel_count());
        let sixteen = color.bytes_per_pixel() > color.channel_count();
        let max = if sixteen { 65535.0 } else { 255.0 };
        let data = random_image(&mut rng, w, h, channels, max, |v| v as u16);
        let img = make_image(color, w, h, &data);
        let input = dir.path().join(format!("in-{color:?}.{ext}"));
        let output = dir.path().join(format!("out-{color:?}.{ext}"));
        img.save(&input).unwrap();
        let o = defish(&["correct", p(&input), "-o", p(&output), "--fov", "160", "--circle", "78.5,61,55"]);
        assert!(o.status.success(), "{color:?}: {}", stderr(&o));
        let out = image::open(&output).unwrap();
        assert_eq!(out.color(), color, "{color:?} in, {:?} out", out.color());
        let got = samples(&out);
        let view = View { width: w, height: h, channels, data: &data };
        let want = reference::render(view, &m, Interp::Bilinear);
        let tol = max / 255.0;
        let within = got.iter().zip(&want).filter(|(a, b)| (f64::from(**a) - f64::from(**b)).abs() <= tol).count();
        assert!(within as f64 >= 0.999 * got.len() as f64, "{color:?}: {within} of {} within {tol}", got.len());
        if sixteen {
            let low = got.iter().filter(|&&v| v != 0 && v % 257 != 0).count();
            assert!(low as f64 > 0.5 * got.len() as f64, "{color:?}: output carries 8 bits only");
        }
        if color.has_alpha() {
            // The corner of the output looks straight up, 90° off the axis of a 160° lens.
            assert_eq!(got[channels - 1], 0, "{color:?}: fill must be transparent");
        }
    }
}

fn make_image(color: image::ColorType, w: u32, h: u32, d: &[u16]) -> DynamicImage {
    use image::{ColorType as C, ImageBuffer as B};
    let d8 = || d.iter().map(|&v| v as u8).collect::<Vec<u8>>();
    match color {
        C::L8 => B::from_raw(w, h, d8()).map(DynamicImage::ImageLuma8),
        C::La8 => B::from_raw(w, h, d8()).map(DynamicImage::ImageLumaA8),
        C::Rgb8 => B::from_raw(w, h, d8()).map(DynamicImage::ImageRgb8),
        C::Rgba8 => B::from_raw(w, h, d8()).map(DynamicImage::ImageRgba8),
        C::L16 => B::from_raw(w, h, d.to_vec()).map(DynamicImage::ImageLuma16),
        C::La16 => B::from_raw(w, h, d.to_vec()).map(DynamicImage::ImageLumaA16),
        C::Rgb16 => B::from_raw(w, h, d.to_vec()).map(DynamicImage::ImageRgb16),
        _ => B::from_raw(w, h, d.to_vec()).map(DynamicImage::ImageRgba16),
    }
    .unwrap()
}

fn samples(img: &DynamicImage) -> Vec<u16> {
    match img {
        DynamicImage::ImageLuma8(b) => b.as_raw().iter().map(|&v| u16::from(v)).collect(),
        DynamicImage::ImageLumaA8(b) => b.as_raw().iter().map(|&v| u16::from(v)).collect(),
        DynamicImage::ImageRgb8(b) => b.as_raw().iter().map(|&v| u16::from(v)).collect(),
        DynamicImage::ImageRgba8(b) => b.as_raw().iter().map(|&v| u16::from(v)).collect(),
        DynamicImage::ImageLuma16(b) => b.as_raw().clone(),
        DynamicImage::ImageLumaA16(b) => b.as_raw().clone(),
        DynamicImage::ImageRgb16(b) => b.as_raw().clone(),
        DynamicImage::ImageRgba16(b) => b.as_raw().clone(),
        other => panic!("unexpected {:?}", other.color()),
    }
}

/// Runs a failing command and checks geometry.md §6's failure contract: exit 1 or 2 as expected, one
/// `error:` line first, no panic, no output file and no temporary file left in the folder.
fn assert_refused(name: &str, args: &[&str], code: i32, needle: &str, dir: &Path, output: &Path) {
    let before: Vec<PathBuf> = listing(dir);
    let o = defish(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{name}: exit status; stderr: {err}");
    assert!(err.starts_with("error:"), "{name}: stderr must start with 'error:': {err}");
    assert!(!err.contains("panicked"), "{name}: panicked: {err}");
    assert!(err.to_lowercase().contains(needle), "{name}: message should mention '{needle}': {err}");
    assert!(!output.exists(), "{name}: left an output file");
    assert_eq!(listing(dir), before, "{name}: left files behind");
}

fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

#[test]
fn bad_input_is_refused_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = d.join("good.png");
    let img: DynamicImage = synth::fisheye(200, 150, &Circle::new(100.0, 75.0, 70.0), 180.0).into();
    img.save(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(d.join("empty.png"), b"").unwrap();
    std::fs::write(d.join("truncated.png"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(d.join("text.png"), b"this is not an image\n").unwrap();
    let img16 = DynamicImage::ImageLuma16(image::ImageBuffer::from_pixel(64, 64, image::Luma([40000u16])));
    img16.save(d.join("deep.png")).unwrap();
    DynamicImage::ImageRgb16(image::ImageBuffer::from_pixel(64, 64, image::Rgb([40000u16, 20000, 100]))).save(d.join("deep-rgb.png")).unwrap();
    DynamicImage::ImageLumaA8(image::ImageBuffer::from_pixel(64, 64, image::LumaA([9u8, 200])))
        .save(d.join("ga.png"))
        .unwrap();
    // An ordinary photo (a perspective view): there is no image circle to find.
    let photo = image::RgbImage::from_fn(240, 160, |i, j| {
        let d = glam::DVec3::new((f64::from(i) - 120.0) / 150.0, (80.0 - f64::from(j)) / 150.0, 1.0);
        let c = synth::scene(d) * 255.0;
        image::Rgb([c.x as u8, c.y as u8, c.z as u8])
    });
    photo.save(d.join("photo.png")).unwrap();
    // Stills larger than a texture are done in tiles; beyond what defish reads they are refused.
    let max = defish::decode::Budget::CPU.max_side;
    let wide = d.join("wide.png");
    DynamicImage::ImageLuma8(image::ImageBuffer::new(max + 1, 2)).save(&wide).unwrap();
    // A 32-bit float gray TIFF (which the image crate's TIFF decoder does not read).
    std::fs::write(d.join("float.tif"), float_gray_tiff(8, 4)).unwrap();
    // A lens of a dual pair, calibrated on its half of the frame (an equidistant lens: k = 0).
    let half = d.join("half.yaml");
    std::fs::write(&half, "%YAML:1.0\n---\nimage_width: 100\nimage_height: 150\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 27., 0., 49.5, 0., 27., 74.5, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ 0., 0., 0., 0. ]\n").unwrap();
    let out = d.join("out.png");
    let (g, o) = (p(&good), p(&out));
    let c = "100,75,70";
    let cases: Vec<(&str, Vec<String>, i32, &str)> = vec![
        ("missing input", vec!["correct", p(&d.join("nope.png")), "-o", o, "--circle", c].into_iter().map(String::from).collect(), 1, "nope.png"),
        ("empty input", args(&["correct", p(&d.join("empty.png")), "-o", o, "--circle", c]), 1, "empty"),
        ("truncated input", args(&["correct", p(&d.join("truncated.png")), "-o", o, "--circle", c]), 1, "truncated.png"),
        ("not an image", args(&["correct", p(&d.join("text.png")), "-o", o, "--circle", c]), 1, "not an image"),
        ("float gray TIFF", args(&["correct", p(&d.join("float.tif")), "-o", o, "--circle", "4,2,2"]), 1, "its pixel format (32 bits a pixel) is not one its decoder reads"),
        ("unknown output extension", args(&["correct", g, "-o", p(&d.join("out.xyz")), "--circle", c]), 1, ".xyz"),
        ("output is the input", args(&["correct", g, "-o", g, "--circle", c]), 1, "is the input"),
        ("fov zero", args(&["correct", g, "-o", o, "--circle", c, "--fov", "0"]), 2, "fov"),
        ("fov too wide", args(&["correct", g, "-o", o, "--circle", c, "--fov", "361"]), 2, "fov"),
        ("fov not a number", args(&["correct", g, "-o", o, "--circle", c, "--fov", "wide"]), 2, "fov"),
        ("radius zero", args(&["correct", g, "-o", o, "--circle", "100,75,0"]), 2, "radius"),
        ("radius negative", args(&["correct", g, "-o", o, "--circle", "100,75,-4"]), 2, "radius"),
        ("circle malformed", args(&["correct", g, "-o", o, "--circle", "100,75"]), 2, "circle"),
        ("circle outside", args(&["correct", g, "-o", o, "--circle", "-500,75,70"]), 1, "outside"),
        ("blend negative", args(&["correct", g, "-o", o, "--dual", "--circles", "50,75,45:150,75,45", "--blend", "-1"]), 2, "--blend -1"),
        ("blend past the overlap", args(&["correct", g, "-o", o, "--dual", "--circles", "50,75,45:150,75,45", "--blend", "12"]), 2, "overlap, 10.0"),
        ("blend past a calibrated pair's overlap", args(&["correct", g, "-o", o, "--dual", "--calib", p(&half), "--calib", p(&half), "--fov", "196", "--blend", "17"]), 2, "overlap, 16.0"),
        ("calibration file that never ends", args(&["correct", g, "-o", o, "--calib", "/dev/zero"]), 1, "more than 64 mib"),
        ("calibration file not text", args(&["correct", g, "-o", o, "--calib", g]), 1, "not utf-8"),
        ("map beyond what defish writes", args(&["map", "-o", p(&d.join("m.exr")), "--source-size", "64x48", "--circle", "32,24,20", "--size", "32769x100"]), 1, "at most 32768"),
        ("size zero", args(&["correct", g, "-o", o, "--circle", c, "--size", "0x100"]), 2, "size"),
        ("size beyond the device", args(&["correct", g, "-o", o, "--circle", c, "--size", "100000x100"]), 1, "at most"),
        ("input beyond what defish reads", args(&["correct", p(&wide), "-o", o, "--circle", "100,1,50"]), 1, "at most"),
        ("no circle in the picture", args(&["correct", p(&d.join("photo.png")), "-o", o]), 1, "--circle"),
        ("16-bit to JPEG", args(&["correct", p(&d.join("deep.png")), "-o", p(&d.join("out.jpg")), "--circle", "32,32,30"]), 1, "jpeg"),
        ("gray+alpha to TIFF", args(&["correct", p(&d.join("ga.png")), "-o", p(&d.join("out.tif")), "--circle", "32,32,30"]), 1, "tiff"),
        // Classic TIFF holds 4 GiB: refused before the work (an 18900² map, 4.29 GB, is written).
        ("dual map without circles", args(&["map", "-o", p(&d.join("m.exr")), "--source-size", "200x100", "--dual"]), 2, "give --circles"),
        ("dual map with a blend", args(&["map", "-o", p(&d.join("m.exr")), "--source-size", "200x100", "--dual", "--circles", "50,50,48:150,50,48", "--blend", "4"]), 2, "its seam is hard"),
        ("dual map with --align", args(&["map", "-o", p(&d.join("m.exr")), "--source-size", "200x100", "--dual", "--circles", "50,50,48:150,50,48", "--align"]), 2, "an stmap holds one source a pixel"),
        ("map larger than a TIFF holds", args(&["map", "-o", p(&d.join("m.tif")), "--source-size", "64x48", "--circle", "32,24,20", "--size", "20000x20000"]), 1, "4800000000 bytes (4.80 gb), more than the 4290772991 bytes of pixels a tiff file can hold"),
        ("16-bit output larger than a TIFF holds", args(&["correct", p(&d.join("deep-rgb.png")), "-o", p(&d.join("out.tif")), "--circle", "32,32,30", "--size", "30000x24000"]), 1, "4320000000 bytes (4.32 gb), more than"),
        ("output folder missing", args(&["correct", g, "-o", p(&d.join("no/such/dir/out.png")), "--circle", c]), 1, "out.png"),
    ];
    for (name, a, code, needle) in &cases {
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        assert_refused(name, &a, *code, needle, d, &out);
    }
    // A failure does not touch an output file that already exists.
    std::fs::write(&out, b"keep me").unwrap();
    let o2 = defish(&["correct", g, "-o", o, "--circle", "-500,75,70"]);
    assert_eq!(o2.status.code(), Some(1));
    assert_eq!(std::fs::read(&out).unwrap(), b"keep me");
}

/// A little-endian baseline TIFF of `w × h` 32-bit float gray samples, one strip.
fn float_gray_tiff(w: u32, h: u32) -> Vec<u8> {
    let data_at = 8u32;
    let data_len = w * h * 4;
    let mut t = b"II*\0".to_vec();
    let ifd_at = data_at + data_len;
    t.extend(ifd_at.to_le_bytes());
    t.extend((0..w * h).flat_map(|i| (i as f32 / (w * h) as f32).to_le_bytes()));
    // (tag, type 3 short or 4 long, value)
    let tags: [(u16, u16, u32); 10] = [(256, 4, w), (257, 4, h), (258, 3, 32), (259, 3, 1), (262, 3, 1), (273, 4, data_at), (277, 3, 1), (278, 4, h), (279, 4, data_len), (339, 3, 3)];
    t.extend((tags.len() as u16).to_le_bytes());
    for (tag, kind, value) in tags {
        t.extend(tag.to_le_bytes());
        t.extend(kind.to_le_bytes());
        t.extend(1u32.to_le_bytes());
        t.extend(value.to_le_bytes());
    }
    t.extend(0u32.to_le_bytes());
    t
}

fn args(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// `-v` names the adapter; without it a successful run prints nothing at all.
#[test]
fn verbose_names_the_adapter() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let img: DynamicImage = synth::fisheye(120, 100, &Circle::new(60.0, 50.0, 45.0), 180.0).into();
    img.save(&input).unwrap();
    let out = dir.path().join("out.jpg");
    let o = defish(&["-v", "correct", p(&input), "-o", p(&out), "--circle", "60,50,45"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("adapter:"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("XDG_RUNTIME_DIR"), "driver noise: {}", stderr(&o));
    let o = defish(&["correct", p(&input), "-o", p(&out), "--circle", "60,50,45"]);
    assert!(o.status.success());
    assert!(o.stdout.is_empty() && o.stderr.is_empty(), "{}", stderr(&o));
}

/// An input exactly as wide as the device allows is corrected.
#[test]
fn input_at_the_device_limit_works() {
    let dir = tempfile::tempdir().unwrap();
    let max = common::gpu().context().max_side();
    let input = dir.path().join("wide.png");
    let circle = Circle::new(f64::from(max) / 2.0, 8.0, 6.0);
    let img: DynamicImage = synth::fisheye(max, 16, &circle, 180.0).into();
    img.save(&input).unwrap();
    let out = dir.path().join("out.png");
    let c = format!("{},8,6", f64::from(max) / 2.0);
    let o = defish(&["correct", p(&input), "-o", p(&out), "--circle", &c, "--size", "48x32"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = Mapping::new(circle, 180.0, Some((48, 32))).unwrap();
    let score = interior_psnr(&img, &image::open(&out).unwrap(), &m);
    eprintln!("at the device limit: interior PSNR {score:.1} dB");
    assert!(score >= 62.0, "interior PSNR {score:.1} dB (66.3 measured)");
}

/// `detect --json` prints geometry.md §6's object; `--overlay` writes a picture the input's size;
/// `correct` without `--circle` uses the detected circle and says so under `-v`.
#[test]
fn detect_command() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let circle = Circle::new(301.5, 218.25, 190.0);
    let img: DynamicImage = synth::fisheye(640, 440, &circle, 185.0).into();
    img.save(&input).unwrap();
    let overlay = dir.path().join("overlay.png");
    let o = defish(&["detect", p(&input), "--json", "--overlay", p(&overlay)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json = String::from_utf8(o.stdout).unwrap();
    let obj: serde_json::Value = serde_json::from_str(&json).unwrap_or_else(|e| panic!("{e}: {json}"));
    let field = |k: &str| obj[k].as_f64().unwrap_or_else(|| panic!("{k} in {json}"));
    assert!((field("cx") - 301.5).abs() < 0.5 && (field("cy") - 218.25).abs() < 0.5, "{json}");
    assert!((field("radius") - 190.0).abs() < 0.5, "{json}");
    assert!(field("confidence") > 0.9, "{json}");
    assert!(field("residual") < 0.1, "{json}"); // measured 0.06
    assert!(obj.get("ellipse").is_none(), "a round rim reported as an ellipse: {json}");
    let pic = image::open(&overlay).unwrap();
    assert_eq!((pic.width(), pic.height()), (640, 440));

    // correct without --circle: same result as with the true circle, to the detection's error.
    let out = dir.path().join("out.png");
    let o = defish(&["-v", "correct", p(&input), "-o", p(&out), "--fov", "185", "--size", "300x300"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("detected circle"), "{}", stderr(&o));
    let m = Mapping::new(circle, 185.0, Some((300, 300))).unwrap();
    let score = interior_psnr(&img, &image::open(&out).unwrap(), &m);
    assert!(score > 40.0, "PSNR with the detected circle {score:.1} dB");

    // Pixels 0.5 % wider than tall: the rim is an ellipse, reported beside the circle.
    let wide = dir.path().join("wide.png");
    image::imageops::resize(&img.to_rgb8(), 643, 440, image::imageops::FilterType::Triangle).save(&wide).unwrap();
    let o = defish(&["detect", p(&wide), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json = String::from_utf8(o.stdout).unwrap();
    let obj: serde_json::Value = serde_json::from_str(&json).unwrap();
    let e = &obj["ellipse"];
    let (major, minor, angle) = (e["major"].as_f64().unwrap(), e["minor"].as_f64().unwrap(), e["angle"].as_f64().unwrap());
    eprintln!("stretched 643/640: {json}");
    assert!((major - 190.0 * 643.0 / 640.0).abs() < 0.2 && (minor - 190.0).abs() < 0.2, "{json}");
    assert!(angle.min(180.0 - angle) < 3.0, "{json}");
    assert!(e["note"].as_str().unwrap().contains("--circle"), "{json}");
    let o = defish(&["detect", p(&wide)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("% elliptical"), "{text}");

    // No circle: exit 1, an error line that says so and how to go on.
    let photo = dir.path().join("photo.png");
    DynamicImage::ImageLuma8(image::GrayImage::from_fn(200, 150, |i, j| image::Luma([((i * 7 + j * 13) % 256) as u8])))
        .save(&photo)
        .unwrap();
    let o = defish(&["detect", p(&photo), "--overlay", p(&dir.path().join("no.png"))]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.starts_with("error: no image circle found") && err.contains("--circle"), "{err}");
    assert!(!err.contains("--dual"), "{err}");
    assert!(!dir.path().join("no.png").exists());
}

/// `detect`'s report doubts a circle found on weak evidence (confidence under 0.5) and says to
/// look at it, and only then: a disc clipped at the bottom whose dark floor hides most of the
/// rim left in the frame (confidence 0.48 measured, the circle right) against the same disc
/// whole in its frame (0.62).
#[test]
fn weak_evidence_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let pic = dir.path().join("s.png");
    for (canvas, circle, weak) in [("800x500", "400,200,290", true), ("800x600", "400,300,290", false)] {
        let o = defish(&["synth", p(&pic), "--canvas", canvas, "--circle", circle, "--fov", "190", "--dark-floor"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let o = defish(&["detect", p(&pic)]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = String::from_utf8(o.stdout).unwrap();
        eprintln!("{canvas}: {text}");
        assert_eq!(text.contains("the evidence is weak (confidence 0.4") && text.contains("--overlay"), weak, "{text}");
    }
}

/// A dual-fisheye frame given as one picture: where its circles touch and no one circle is
/// found, `detect`, `correct` and `stream` say that the frame holds two side by side, with
/// their circles (within 0.05 px of those drawn), and that it takes `--dual`; where one circle
/// is found in its half, they take it and say so of the other.
#[test]
fn a_dual_frame_without_dual_is_said_to_be_one() {
    let dir = tempfile::tempdir().unwrap();
    // The circles said: "(CX, CY) r R and (CX, CY) r R", or the other one alone.
    let circles = |text: &str, after: &str| -> Vec<f64> {
        let said = text.split(after).nth(1).unwrap_or_else(|| panic!("{text}"));
        said.split(|c: char| !(c.is_ascii_digit() || c == '.')).filter(|t| !t.is_empty()).take(6).map(|t| t.parse().unwrap()).collect()
    };
    let near = |got: &[f64], want: &[Circle], text: &str| {
        let want: Vec<f64> = want.iter().flat_map(|c| [c.cx, c.cy, c.radius]).collect();
        assert_eq!(got.len().min(want.len()), want.len(), "{text}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 0.05, "{g} for {w}: {text}");
        }
    };
    for (name, front, back) in [
        ("touching", Circle::new(250.0, 250.0, 250.0), Circle::new(750.0, 250.0, 250.0)),
        ("apart", Circle::new(250.0, 250.0, 244.0), Circle::new(751.0, 249.0, 243.0)),
    ] {
        let frame = dir.path().join(format!("{name}.png"));
        let img = synth::render_dual(1000, 500, (&front, &back), 190.0, glam::DMat3::IDENTITY, &synth::scene, glam::DVec3::ZERO);
        DynamicImage::from(img.clone()).save(&frame).unwrap();
        let out = dir.path().join(format!("{name}-out.png"));
        for cmd in [&["detect", p(&frame)][..], &["correct", p(&frame), "-o", p(&out)]] {
            let o = defish(cmd);
            let err = stderr(&o);
            eprintln!("{name}: {err}");
            if name == "touching" {
                assert_eq!(o.status.code(), Some(1), "{cmd:?}");
                assert!(err.starts_with("error: no image circle found") && err.contains("takes --dual"), "{err}");
                near(&circles(&err, "side by side, "), &[front, back], &err);
            } else {
                assert!(o.status.success(), "{err}");
                assert!(err.starts_with("warning: ") && err.contains("takes --dual"), "{err}");
                near(&circles(&err, "the one taken, "), &[back], &err);
            }
        }
        assert_eq!(out.exists(), name == "apart");
        // A stream of two such frames: the same words about its first frame, a note where it
        // goes on with the one circle.
        let o = common::defish_in(&["stream", "--size", "1000x500", "--pix-fmt", "rgb24"], &[img.as_raw().as_slice(), img.as_raw()].concat());
        let err = stderr(&o);
        eprintln!("{name}, a stream: {err}");
        if name == "touching" {
            assert_eq!(o.status.code(), Some(1));
            assert!(err.starts_with("error: no image circle found on the first frame") && err.contains("takes --dual"), "{err}");
            near(&circles(&err, "side by side, "), &[front, back], &err);
        } else {
            assert!(o.status.success() && err.starts_with("note: the first frame holds a second circle") && err.contains("takes --dual"), "{err}");
            near(&circles(&err, "the one taken, "), &[back], &err);
        }
        // With --dual the frame is found, and nothing is said.
        let o = defish(&["detect", "--dual", p(&frame), "--json"]);
        assert!(o.status.success() && o.stderr.is_empty(), "{}", stderr(&o));
    }
}

/// `defish bench --json` writes one object a case with the fields geometry.md §6 and the bench case names,
/// and `--plot` an SVG; small sizes keep it quick.
#[test]
fn bench_writes_json_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("bench.json");
    let svg = dir.path().join("bench.svg");
    let o = defish(&["bench", "--sizes", "64,128", "--json", p(&json), "--plot", p(&svg)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8(o.stdout).unwrap();
    assert!(table.starts_with("adapter: "), "{table}");
    let list: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let cases = list.as_array().unwrap();
    let names: Vec<&str> = cases.iter().map(|c| c["name"].as_str().unwrap()).collect();
    let size = ["still", "stream", "perspective", "y4m", "y4m-10bit"];
    assert_eq!(names, [&size[..], &size[..], &["detect"]].concat(), "{names:?}");
    for c in cases {
        for k in ["width", "height", "ms_per_frame", "mpix_per_s"] {
            assert!(c[k].as_f64().is_some_and(|v| v > 0.0), "{k} in {c}");
        }
    }
    // Stage times: GPU timestamps where the adapter has them (lavapipe does), else host timers;
    // the GPU's compute time lies inside the host's wait for it.
    for c in cases.iter().filter(|c| c["name"] != "detect") {
        let clock = c["stage_clock"].as_str().unwrap();
        assert!(clock == "gpu timestamps" || clock == "host timers", "{c}");
        let (shown, host) = (c["compute_ms"].as_f64().unwrap(), c["host_compute_ms"].as_f64().unwrap());
        assert!(shown > 0.0 && shown <= host + 0.1, "compute {shown} ms against {host} ms on the host: {c}");
    }
    assert_eq!(cases[5]["width"], 128);
    assert_eq!(cases[9]["route"], cases[6]["route"], "10-bit y4m planes take the stream's route");
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("stream"), "not an SVG plot");
}

/// The GPU-timestamp path of the stage times runs (lavapipe's values are not meaningful, so
/// only their sanity is checked): every stage non-negative, compute inside the host's wait.
#[test]
fn bench_with_gpu_timestamps() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("bench.json");
    let o = Command::new(env!("CARGO_BIN_EXE_defish"))
        .args(["bench", "--sizes", "64", "--json", p(&json)])
        .env("DEFISH_GPU_TIMESTAMPS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8(o.stdout).unwrap();
    let list: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for c in list.as_array().unwrap().iter().filter(|c| c["name"] != "detect") {
        assert_eq!(c["stage_clock"], "gpu timestamps", "{c}");
        for k in ["upload_ms", "compute_ms", "readback_ms"] {
            assert!(c[k].as_f64().is_some_and(|v| v >= 0.0 && v.is_finite()), "{k} in {c}");
        }
        assert!(c["compute_ms"].as_f64().unwrap() <= c["host_compute_ms"].as_f64().unwrap() + 0.1, "{c}");
    }
    assert!(table.contains("GPU timestamps"), "{table}");
}

/// A reader of stdout that goes away (`defish detect ... | head -c 0`) is not a panic.
#[test]
fn closed_stdout_is_quiet() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let img: DynamicImage = synth::fisheye(160, 120, &Circle::new(80.0, 60.0, 55.0), 180.0).into();
    img.save(&input).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_defish"))
        .args(["detect", p(&input)])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // closed before anything is written
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert!(o.status.success() && !err.contains("panicked"), "{:?}: {err}", o.status);
}
