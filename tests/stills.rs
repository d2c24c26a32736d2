//! Stills as photographers use them (geometry.md §12): the colour profile and EXIF kept, the EXIF
//! orientation applied on reading and reset to 1, the JPEG quality chosen.

use std::io::Cursor;
use std::path::Path;

use defish::model::Circle;

mod common;
use image::{DynamicImage, ImageDecoder, ImageEncoder};

use common::{defish, p};

/// A made-up ICC profile: the bytes are carried, not interpreted.
fn icc() -> Vec<u8> {
    (0..600u32).map(|i| (i * 7 % 251) as u8).collect()
}

/// An EXIF block (little-endian TIFF) whose IFD0 holds one entry: the orientation.
fn exif(orientation: u16) -> Vec<u8> {
    let mut b = b"II*\x00\x08\x00\x00\x00".to_vec();
    b.extend(1u16.to_le_bytes());
    b.extend(0x0112u16.to_le_bytes());
    b.extend(3u16.to_le_bytes());
    b.extend(1u32.to_le_bytes());
    b.extend(orientation.to_le_bytes());
    b.extend([0, 0]);
    b.extend(0u32.to_le_bytes());
    b
}

fn write_png(img: &DynamicImage, path: &Path, icc: Option<Vec<u8>>, exif: Option<Vec<u8>>) {
    let mut bytes = Vec::new();
    let mut e = image::codecs::png::PngEncoder::new(Cursor::new(&mut bytes));
    if let Some(i) = icc {
        e.set_icc_profile(i).unwrap();
    }
    if let Some(x) = exif {
        e.set_exif_metadata(x).unwrap();
    }
    img.write_with_encoder(e).unwrap();
    std::fs::write(path, bytes).unwrap();
}

fn metadata(path: &Path) -> (Option<Vec<u8>>, Option<Vec<u8>>, image::metadata::Orientation) {
    let mut d = image::ImageReader::open(path).unwrap().with_guessed_format().unwrap().into_decoder().unwrap();
    (d.icc_profile().unwrap(), d.exif_metadata().unwrap(), d.orientation().unwrap())
}

/// The input's ICC profile reaches PNG, JPEG and TIFF outputs, and its EXIF PNG and JPEG ones.
#[test]
fn colour_profile_and_exif_are_kept() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let img: DynamicImage = defish::synth::fisheye(240, 180, &Circle::new(120.0, 90.0, 85.0), 180.0).into();
    write_png(&img, &input, Some(icc()), Some(exif(1)));
    for ext in ["png", "jpg", "tif"] {
        let out = dir.path().join(format!("out.{ext}"));
        let o = defish(&["correct", p(&input), "-o", p(&out), "--circle", "120,90,85"]);
        assert!(o.status.success(), "{ext}: {}", String::from_utf8_lossy(&o.stderr));
        let (i, x, _) = metadata(&out);
        assert_eq!(i.as_deref(), Some(&icc()[..]), "{ext}: the ICC profile");
        if ext != "tif" {
            assert_eq!(x.as_deref(), Some(&exif(1)[..]), "{ext}: the EXIF block");
        }
    }
}

/// A picture stored on its side with EXIF orientation 6 (turn 90° clockwise) is corrected as
/// the upright picture is, `--circle` in the upright picture's coordinates, byte for byte, and
/// the output's EXIF orientation is 1.
#[test]
fn exif_orientation_is_applied_and_reset() {
    let dir = tempfile::tempdir().unwrap();
    let upright: DynamicImage = defish::synth::fisheye(200, 300, &Circle::new(100.0, 150.0, 95.0), 180.0).into();
    let a = dir.path().join("upright.png");
    write_png(&upright, &a, None, None);
    let b = dir.path().join("sideways.png");
    write_png(&upright.rotate270(), &b, None, Some(exif(6)));
    let (oa, ob) = (dir.path().join("a.png"), dir.path().join("b.png"));
    for (i, o) in [(&a, &oa), (&b, &ob)] {
        let r = defish(&["correct", p(i), "-o", p(o), "--circle", "100,150,95"]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    assert_eq!(image::open(&oa).unwrap().to_rgb8(), image::open(&ob).unwrap().to_rgb8());
    assert_eq!(metadata(&ob).2, image::metadata::Orientation::NoTransforms);
    assert!(metadata(&ob).1.is_some(), "the EXIF block is kept");
    // Detection sees the upright picture too.
    let r = defish(&["detect", p(&b), "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!((json["width"].as_u64(), json["height"].as_u64()), (Some(200), Some(300)));
}

/// `--jpeg-quality`: a lower quality makes a smaller file; out of 1-100 is a usage error.
#[test]
fn jpeg_quality_is_chosen() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    defish::synth::fisheye(320, 240, &Circle::new(160.0, 120.0, 115.0), 180.0).save(&input).unwrap();
    let size = |q: &str| {
        let out = dir.path().join(format!("q{q}.jpg"));
        let o = defish(&["correct", p(&input), "-o", p(&out), "--circle", "160,120,115", "--jpeg-quality", q]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::metadata(&out).unwrap().len()
    };
    let (low, high) = (size("30"), size("95"));
    assert!(low * 2 < high, "quality 30: {low} bytes, 95: {high} bytes");
    for q in ["0", "101"] {
        let o = defish(&["correct", p(&input), "-o", p(&dir.path().join("x.jpg")), "--circle", "160,120,115", "--jpeg-quality", q]);
        assert_eq!(o.status.code(), Some(2), "{q}");
    }
}

/// The XMP packet of a PNG (iTXt `XML:com.adobe.xmp`) or JPEG (APP1), found by its marker.
fn xmp_of(bytes: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(bytes);
    let start = text.find("<x:xmpmeta")?;
    let end = text[start..].find("</x:xmpmeta>")? + start;
    Some(text[start..end].to_string())
}

fn gpano(xmp: &str, field: &str) -> Option<u64> {
    let key = format!("GPano:{field}=\"");
    let at = xmp.find(&key)? + key.len();
    xmp[at..].split('"').next()?.parse().ok()
}

/// Latlong outputs carry geometry.md §12's Photo Sphere XMP, in PNG and JPEG, and still decode; a
/// 180° lens into 360 x 180 px: the full panorama 720 x 180, the crop centred at 180, 0; a
/// 120° x 90° latlong: 1080 x 360 with the crop at 360, 135. Perspective outputs carry none.
#[test]
fn latlong_outputs_are_photo_spheres() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    defish::synth::fisheye(400, 300, &Circle::new(200.0, 150.0, 140.0), 180.0).save(&input).unwrap();
    for (ext, extra, want) in [
        ("png", vec!["--size", "360x180"], Some([720, 180, 360, 180, 180, 0])),
        ("jpg", vec!["--size", "360x180"], Some([720, 180, 360, 180, 180, 0])),
        ("png", vec!["--size", "360x270", "--hfov", "120", "--vfov", "90"], Some([1080, 540, 360, 270, 360, 135])),
        ("png", vec!["--projection", "perspective"], None),
    ] {
        let out = dir.path().join(format!("out.{ext}"));
        let o = defish(&[&["correct", p(&input), "-o", p(&out), "--circle", "200,150,140"][..], &extra].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        image::load_from_memory(&bytes).expect("the output still decodes");
        let xmp = xmp_of(&bytes);
        match want {
            None => assert!(xmp.is_none(), "a perspective view is no panorama"),
            Some(w) => {
                let x = xmp.expect("XMP in a latlong output");
                assert!(x.contains("GPano:ProjectionType=\"equirectangular\""), "{x}");
                let fields = ["FullPanoWidthPixels", "FullPanoHeightPixels", "CroppedAreaImageWidthPixels", "CroppedAreaImageHeightPixels", "CroppedAreaLeftPixels", "CroppedAreaTopPixels"];
                let got: Vec<u64> = fields.iter().map(|f| gpano(&x, f).unwrap_or_else(|| panic!("{f} in {x}"))).collect();
                assert_eq!(got, w, "{ext} {extra:?}");
            }
        }
    }
}

/// A batch (geometry.md §12): mixed PNG, JPEG and TIFF inputs with one broken file are written into
/// the folder under their own names, each equal to the one-by-one output; the broken one is
/// named, and the exit status is 1. `--same-circle` gives every file the first one's circle.
#[test]
fn a_batch_writes_every_good_file_and_names_the_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let (ins, outs, one) = (dir.path().join("in"), dir.path().join("out"), dir.path().join("one"));
    for d in [&ins, &outs, &one] {
        std::fs::create_dir(d).unwrap();
    }
    // Different circles, so that a batch that reused one file's circle would show it.
    let circles = [Circle::new(120.0, 90.0, 85.0), Circle::new(115.0, 95.0, 80.0), Circle::new(125.0, 88.0, 86.0)];
    let names = ["a.png", "b.jpg", "c.tif"];
    let mut inputs = Vec::new();
    for (name, c) in names.iter().zip(&circles) {
        let path = ins.join(name);
        let img: DynamicImage = defish::synth::fisheye(240, 180, c, 180.0).into();
        img.to_rgb8().save(&path).unwrap();
        inputs.push(path);
    }
    let broken = ins.join("broken.jpg");
    std::fs::write(&broken, &std::fs::read(&inputs[1]).unwrap()[..3000]).unwrap();
    inputs.insert(1, broken.clone());
    let mut args = vec!["correct"];
    args.extend(inputs.iter().map(|p| p.to_str().unwrap()));
    args.extend(["-o", p(&outs)]);
    let out = defish(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 2, "{stderr}");
    assert!(errors[0].contains(p(&broken)) && errors[0].contains("ends early"), "{stderr}");
    assert!(errors[1].contains("1 of 4 inputs failed"), "{stderr}");
    assert!(!outs.join("broken.jpg").exists());
    for name in names {
        let single = defish(&["correct", p(&ins.join(name)), "-o", p(&one.join(name))]);
        assert!(single.status.success(), "{}", String::from_utf8_lossy(&single.stderr));
        assert_eq!(std::fs::read(outs.join(name)).unwrap(), std::fs::read(one.join(name)).unwrap(), "{name}");
    }
    // Nothing but the outputs in the folder (no temporary file left behind).
    assert_eq!(std::fs::read_dir(&outs).unwrap().count(), 3);

    // --same-circle: the first picture's circle, detected once, for all of them.
    let same = dir.path().join("same");
    std::fs::create_dir(&same).unwrap();
    let good: Vec<String> = names.iter().map(|n| p(&ins.join(n)).to_owned()).collect();
    let good: Vec<&str> = good.iter().map(String::as_str).collect();
    let mut args = vec!["correct", "--same-circle"];
    args.extend(&good);
    args.extend(["-o", p(&same)]);
    let out = defish(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let detected = defish(&["detect", "--json", good[0]]);
    let d: serde_json::Value = serde_json::from_slice(&detected.stdout).unwrap();
    let circle = format!("{},{},{}", d["cx"], d["cy"], d["radius"]);
    let fixed = dir.path().join("fixed.tif");
    let out = defish(&["correct", good[2], "--circle", &circle, "-o", p(&fixed)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let a = image::open(same.join("c.tif")).unwrap().to_rgb8();
    let b = image::open(&fixed).unwrap().to_rgb8();
    let worst = a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
    // --json rounds the circle to 0.001 px: a level at most where an edge moves that much.
    assert!(worst <= 2, "c.tif differs from the first file's circle by {worst} levels");
    assert_ne!(std::fs::read(same.join("c.tif")).unwrap(), std::fs::read(one.join("c.tif")).unwrap());
}

/// Usage errors of a batch: several inputs need an existing folder, and standard output is
/// no folder.
#[test]
fn a_batch_needs_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    let img: DynamicImage = defish::synth::fisheye(64, 48, &Circle::new(32.0, 24.0, 22.0), 180.0).into();
    img.save(&a).unwrap();
    for (args, want) in [
        (vec!["correct", p(&a), p(&a), "-o", p(&dir.path().join("nowhere"))], "is not one"),
        (vec!["correct", p(&a), p(&a), "-o", "-", "--format", "png"], "not standard output"),
        (vec!["correct", p(&a), "-o", p(&dir.path().join("x.png")), "--same-circle"], "for a batch"),
    ] {
        let out = defish(&args);
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(want), "{args:?}: {e}");
    }
}

/// `defish map` (geometry.md §12): the STMap's positions are the f64 chain's within 0.02 px (a
/// turned perspective view of an equisolid lens, and a latlong one), its coverage channel is
/// 1 where the chain has a source, the EXR holds the TIFF's values, and applying it with
/// bilinear sampling gives what `correct` gives.
#[test]
fn the_stmap_is_the_chain() {
    use defish::model::{Ideal, Projection};
    use defish::setup::{LensChoice, ViewChoice};
    use glam::DVec2;
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (640u32, 480u32);
    let circle = Circle::new(330.0, 236.0, 228.0);
    let cases = [
        (Ideal::Equisolid, "equisolid", Projection::Perspective, "perspective", [25.0, -10.0, 5.0], Some(100.0)),
        (Ideal::Equidistant, "equidistant", Projection::Latlong, "latlong", [0.0; 3], None),
    ];
    for (kind, lens_name, projection, projection_name, [yaw, pitch, roll], hfov) in cases {
        let tif = dir.path().join(format!("{projection_name}.tif"));
        let exr = dir.path().join(format!("{projection_name}.exr"));
        let (yaw_s, pitch_s, roll_s) = (yaw.to_string(), pitch.to_string(), roll.to_string());
        let hfov_s = hfov.map(|v: f64| v.to_string());
        let mut chain = vec![
            "--source-size", "640x480", "--circle", "330,236,228", "--fov", "190", "--lens", lens_name,
            "--projection", projection_name, "--yaw", &yaw_s, "--pitch", &pitch_s, "--roll", &roll_s,
        ];
        if let Some(v) = &hfov_s {
            chain.extend(["--hfov", v]);
        }
        for path in [&tif, &exr] {
            let mut args = vec!["map", "-o", p(path)];
            args.extend(&chain);
            let out = defish(&args);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        }
        let map = image::open(&tif).unwrap().into_rgb32f();
        let from_exr = image::open(&exr).unwrap().into_rgb32f();
        assert_eq!(map.as_raw(), from_exr.as_raw(), "{projection_name}: EXR and TIFF hold the same map");

        let lens = LensChoice::Ideal { kind, fov_deg: 190.0 };
        let view = ViewChoice { projection, hfov_deg: hfov, vfov_deg: None, yaw_pitch_roll: [yaw, pitch, roll], size: None, fit: None };
        let mapping = defish::setup::mapping(&lens, &view, Some(circle), w, h).unwrap();
        assert_eq!(map.dimensions(), mapping.output());
        let (mut worst, mut covered, mut disagree) = (0.0f64, 0usize, 0usize);
        for (c, k, px) in map.enumerate_pixels() {
            let at = DVec2::new(f64::from(c) + 0.5, f64::from(k) + 0.5);
            let truth = mapping.source_in(at, w, h);
            let stmap = (px[2] == 1.0).then(|| DVec2::new(f64::from(px[0]) * 640.0, (1.0 - f64::from(px[1])) * 480.0));
            match (truth, stmap) {
                (Some(t), Some(s)) => {
                    covered += 1;
                    worst = worst.max((t - s).length());
                }
                (None, None) => {}
                // f32 and f64 may differ on pixels within a hair of the rim or the picture's edge.
                _ => disagree += 1,
            }
            assert!(px[2] == 0.0 || px[2] == 1.0);
        }
        let total = (map.width() * map.height()) as usize;
        assert!(covered > total / 3, "{projection_name}: {covered} of {total} covered");
        eprintln!("{projection_name}: positions within {worst:.4} px of the f64 chain, coverage differs on {disagree} pixels");
        // Measured 0.0005 px (f32 against f64); our users need 0.02.
        assert!(worst < 0.005, "{projection_name}: positions {worst} px from the f64 chain");
        assert!(disagree <= 4, "{projection_name}: coverage differs on {disagree} pixels");

        // The map applied with bilinear sampling (geometry.md §4) against `correct`.
        let input = dir.path().join("in.png");
        let img: DynamicImage = defish::synth::fisheye(w, h, &circle, 190.0).into();
        img.to_rgb8().save(&input).unwrap();
        let corrected = dir.path().join("c.png");
        let mut args = vec!["correct", p(&input), "-o", p(&corrected)];
        args.extend(&chain[2..]);
        let out = defish(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let src = img.to_rgb8();
        let view = defish::raster::View { width: w, height: h, channels: 3, data: src.as_raw() };
        let want = image::open(&corrected).unwrap().to_rgb8();
        let (mut applied, mut truth) = (Vec::new(), Vec::new());
        for ((_, _, m), c) in map.enumerate_pixels().zip(want.pixels()) {
            let q = DVec2::new(f64::from(m[0]) * 640.0, (1.0 - f64::from(m[1])) * 480.0);
            for ch in 0..3 {
                applied.push(if m[2] == 1.0 { view.sample(q, ch, defish::Interp::Bilinear).round() } else { 0.0 });
                truth.push(f64::from(c[ch]));
            }
        }
        let psnr = common::psnr(&applied, &truth, &vec![true; applied.len()], 255.0);
        eprintln!("{projection_name}: the map applied gives correct's output to {psnr:.1} dB");
        // Measured 73-75 dB: a level off now and then where f32 and f64 round apart.
        assert!(psnr > 70.0, "{projection_name}: the applied map is {psnr:.1} dB from correct");
    }
}

/// A picture done in tiles (geometry.md §12, any size) equals the untiled one: tiles of 96 px, far
/// smaller than the picture and the output, with every kernel, antialiasing, 8 and 16 bits,
/// gray, RGB and RGBA, and a turned perspective view besides latlong.
#[test]
fn tiles_give_the_untiled_picture() {
    use defish::model::{Ideal, Projection};
    use defish::setup::{LensChoice, ViewChoice};
    use defish::{Interp, Sampling};
    let gpu = common::gpu();
    let (w, h) = (420u32, 300u32);
    let circle = Circle::new(212.0, 148.0, 140.0);
    let rgb = defish::synth::fisheye(w, h, &circle, 200.0);
    let base: DynamicImage = rgb.clone().into();
    let mut rgba = base.to_rgba8();
    for (i, px) in rgba.pixels_mut().enumerate() {
        px[3] = (i * 7 % 256) as u8;
    }
    let pictures: [(&str, DynamicImage); 4] = [
        ("rgb8", DynamicImage::ImageRgb8(base.to_rgb8())),
        ("gray8", DynamicImage::ImageLuma8(base.to_luma8())),
        ("rgba8", DynamicImage::ImageRgba8(rgba)),
        ("rgb16", DynamicImage::ImageRgb16(base.to_rgb16())),
    ];
    let lens = LensChoice::Ideal { kind: Ideal::Equidistant, fov_deg: 200.0 };
    let views = [
        ViewChoice { size: Some((500, 260)), ..Default::default() },
        ViewChoice { projection: Projection::Perspective, hfov_deg: Some(110.0), yaw_pitch_roll: [30.0, 15.0, -10.0], size: Some((330, 250)), ..Default::default() },
    ];
    let samplings = [
        Sampling { interp: Interp::Nearest, antialias: false },
        Sampling { interp: Interp::Bilinear, antialias: false },
        Sampling { interp: Interp::Bicubic, antialias: false },
        Sampling { interp: Interp::Lanczos3, antialias: false },
        Sampling { interp: Interp::Bilinear, antialias: true },
    ];
    // A shrinking view too, where antialiasing spreads over several source pixels.
    let small = ViewChoice { size: Some((120, 64)), ..Default::default() };
    // Every kernel on RGB (the 8-bit buffer route); the other layouts (gray, RGBA on the buffer
    // route, 16 bits on the texture route) with bilinear and antialiased bicubic.
    let mut cases = Vec::new();
    for (name, img) in &pictures {
        for view in &views {
            for s in samplings.iter().filter(|s| *name == "rgb8" || s.interp == Interp::Bilinear && !s.antialias) {
                cases.push((*name, img, view, *s));
            }
        }
        cases.push((*name, img, &small, Sampling { interp: Interp::Bicubic, antialias: true }));
    }
    for (name, img, view, sampling) in cases {
        let mapping = defish::setup::mapping(&lens, view, Some(circle), w, h).unwrap();
        let whole = defish::still::correct(gpu, img, &mapping, sampling).unwrap();
        let tiled = defish::still::correct_tiled(gpu, img, &mapping, sampling, 96).unwrap();
        assert_eq!(tiled.color(), whole.color());
        let differ = whole.as_bytes().iter().zip(tiled.as_bytes()).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "{name} {:?} {sampling:?}: {differ} bytes differ", view.projection);
    }
}

/// `--shard I/N`: four shards side by side, each given the inputs in another order, do every
/// input exactly once between them (the list is sorted first); a shard out of range and
/// `--shard` without a batch are usage errors.
#[test]
fn shards_share_a_batch() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let img = defish::synth::fisheye(120, 90, &defish::model::Circle::new(60.0, 45.0, 44.0), 180.0);
    let inputs: Vec<std::path::PathBuf> = (0..9).map(|k| d.join(format!("in{k}.png"))).collect();
    for p in &inputs {
        img.save(p).unwrap();
    }
    let children: Vec<_> = (0..4)
        .map(|i| {
            let out = d.join(format!("shard{i}"));
            std::fs::create_dir(&out).unwrap();
            let mut order: Vec<&str> = inputs.iter().map(|p| p.to_str().unwrap()).collect();
            order.rotate_left(i * 2);
            if i % 2 == 1 {
                order.reverse();
            }
            let shard = format!("{i}/4");
            let mut args = vec!["correct"];
            args.extend(order);
            args.extend(["-o", out.to_str().unwrap(), "--circle", "60,45,44", "--shard", &shard]);
            std::process::Command::new(common::bin()).args(&args).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut done: Vec<String> = Vec::new();
    for i in 0..4 {
        let names: Vec<String> = std::fs::read_dir(d.join(format!("shard{i}"))).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert!(names.len() == 2 || names.len() == 3, "shard {i}: {names:?}");
        done.extend(names);
    }
    done.sort();
    let want: Vec<String> = (0..9).map(|k| format!("in{k}.png")).collect();
    assert_eq!(done, want, "every input once");
    let out = d.join("shard0");
    for bad in ["4/4", "1/0", "x"] {
        let o = common::defish(&["correct", inputs[0].to_str().unwrap(), inputs[1].to_str().unwrap(), "-o", out.to_str().unwrap(), "--shard", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
    let o = common::defish(&["correct", inputs[0].to_str().unwrap(), "-o", d.join("one.png").to_str().unwrap(), "--shard", "0/2"]);
    assert_eq!(o.status.code(), Some(2));
}
