//! Dual-fisheye frames (geometry.md §11): two 190° lenses back to back rendered from one scene, the
//! back lens turned by a known small rotation, corrected into the whole sphere.

use defish::model::{Circle, Mapping};
use defish::setup::{DualChoice, LensChoice, ViewChoice};
use defish::{Interp, Sampling};
use glam::{DVec2, DVec3};
use image::DynamicImage;

mod common;

/// A smooth scene (no detail finer than a few degrees), so that resampling costs little and
/// what remains against the truth is the seam.
fn smooth(d: DVec3) -> DVec3 {
    let d = d.normalize();
    DVec3::new(
        0.5 + 0.35 * (2.0 * d.x + 0.7 * d.y).sin(),
        0.5 + 0.3 * (1.8 * d.y - 1.3 * d.z).cos(),
        0.5 + 0.3 * (2.2 * d.z + 1.1 * d.x * d.y).sin(),
    )
}

const TURN_DEG: [f64; 3] = [2.0, -1.5, 1.0];

/// The test pair: the smooth scene through two 190° lenses, the back one turned by
/// [`TURN_DEG`] (drawn once a test binary).
fn frame() -> (DynamicImage, (Circle, Circle)) {
    static FRAME: std::sync::OnceLock<DynamicImage> = std::sync::OnceLock::new();
    let circles = (Circle::new(250.0, 250.0, 244.0), Circle::new(751.0, 249.0, 243.0));
    let img = FRAME.get_or_init(|| {
        let [y, p, r] = TURN_DEG.map(f64::to_radians);
        defish::synth::render_dual(1000, 500, (&circles.0, &circles.1), 190.0, defish::model::rotation(y, p, r), &smooth, DVec3::ZERO).into()
    });
    (img.clone(), circles)
}

fn mapping(circles: (Circle, Circle), dual: DualChoice, view: ViewChoice) -> Mapping {
    let lens = LensChoice::Ideal { kind: defish::model::Ideal::Equidistant, fov_deg: 190.0 };
    defish::setup::dual_mapping((&lens, &lens), &view, &dual, Some(circles), 1000, 500).unwrap()
}

/// PSNR against the smooth scene over every pixel, and over the seam band (both lenses see it).
fn against_truth(out: &image::RgbImage, m: &Mapping) -> (f64, f64) {
    against_scene(out, m, &smooth)
}

/// [`against_truth`] for any scene.
fn against_scene(out: &image::RgbImage, m: &Mapping, scene: &dyn Fn(DVec3) -> DVec3) -> (f64, f64) {
    let (mut all, mut truth, mut seam) = (Vec::new(), Vec::new(), Vec::new());
    for (c, k, px) in out.enumerate_pixels() {
        let at = DVec2::new(f64::from(c) + 0.5, f64::from(k) + 0.5);
        let Some(s) = m.dual_source(at, 1000, 500) else { continue };
        let t = scene(m.view.direction(at).unwrap()) * 255.0;
        let both = s.front.is_some() && s.back.is_some();
        for ch in 0..3 {
            all.push(f64::from(px[ch]));
            truth.push(t[ch]);
            seam.push(both);
        }
    }
    let every = vec![true; all.len()];
    (common::psnr(&all, &truth, &every, 255.0), common::psnr(&all, &truth, &seam, 255.0))
}

/// The corrected sphere against the scene: with the back lens's rotation given the seam is as
/// good as the rest; without it the seam shows a double image; the GPU matches the f64 twin.
#[test]
fn the_sphere_matches_the_scene_with_the_rotation() {
    let gpu = common::gpu();
    let (img, circles) = frame();
    let turned = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() }, ViewChoice::default());
    assert_eq!((turned.view.width, turned.view.height), (976, 488), "latlong 360x180, H = 2R");
    let out = defish::still::correct(gpu, &img, &turned, Interp::Bilinear).unwrap().to_rgb8();
    let rgb = img.to_rgb8();
    let view = defish::raster::View { width: 1000, height: 500, channels: 3, data: rgb.as_raw() };
    let twin = defish::reference::render(view, &turned, Interp::Bilinear);
    let d = common::diff(out.as_raw(), &twin, 3, 1.0);
    eprintln!("against the f64 twin: {:.4} identical, {:.5} within a level, max {}", d.identical, d.within, d.max);
    // Measured: 99.8 % identical, the rest a level off (f32 against f64 rounding apart).
    assert!(d.within == 1.0 && d.identical > 0.995, "{d:?}");

    // Dual frames are not yet done in tiles: refused, not made wrong.
    let e = defish::still::correct_tiled(gpu, &img, &turned, Interp::Bilinear, 96).unwrap_err().to_string();
    assert!(e.contains("dual") && e.contains("tiles"), "{e}");
    let (sphere, seam) = against_truth(&out, &turned);
    let square = mapping(circles, DualChoice::default(), ViewChoice::default());
    let unturned = defish::still::correct(gpu, &img, &square, Interp::Bilinear).unwrap().to_rgb8();
    let (sphere0, seam0) = against_truth(&unturned, &square);
    eprintln!("with the rotation: sphere {sphere:.1} dB, seam {seam:.1} dB; without: sphere {sphere0:.1} dB, seam {seam0:.1} dB");
    // Measured 57.6 and 56.1 dB (the bar is 45); without the rotation 41.1 and 42.0.
    assert!(sphere >= 54.0 && seam >= 53.0, "sphere {sphere:.1} dB, seam {seam:.1} dB");
    assert!(seam0 < seam - 10.0, "without the rotation the seam is {seam0:.1} dB against {seam:.1}");
}

/// A perspective view looking across the seam (the hardest case for the blend), with every
/// kernel: GPU against the f64 twin, and the seam against the scene.
#[test]
fn a_view_across_the_seam() {
    let gpu = common::gpu();
    let (img, circles) = frame();
    let rgb = img.to_rgb8();
    let view = ViewChoice { projection: defish::model::Projection::Perspective, hfov_deg: Some(100.0), yaw_pitch_roll: [90.0, 10.0, 0.0], size: Some((300, 240)), ..Default::default() };
    let m = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() }, view);
    for interp in [Interp::Nearest, Interp::Bilinear, Interp::Bicubic, Interp::Lanczos3] {
        let out = defish::still::correct(gpu, &img, &m, interp).unwrap().to_rgb8();
        let src = defish::raster::View { width: 1000, height: 500, channels: 3, data: rgb.as_raw() };
        let twin = defish::reference::render(src, &m, interp);
        let d = common::diff(out.as_raw(), &twin, 3, 1.0);
        assert!(d.within == 1.0 && d.identical > 0.995, "{interp:?}: {d:?}");
        let (_, seam) = against_truth(&out, &m);
        eprintln!("{interp:?}: twin {d:?}; seam {seam:.1} dB");
        // Measured 52.2-53.3 dB.
        assert!(seam >= 50.0, "{interp:?}: seam {seam:.1} dB");
    }
}

/// Each lens's kernel reads only its own half: circles cut by the middle line (90° from each
/// axis lies on it, so the hard seam samples right next to it), a frame whose halves are two
/// flat colours, and every output pixel is one colour or the other, never a mix from across
/// the line.
#[test]
fn no_kernel_reads_the_other_half() {
    let gpu = common::gpu();
    let (a, b) = ([200u8, 40, 10], [10u8, 90, 230]);
    let img = image::RgbImage::from_fn(400, 200, |x, _| image::Rgb(if x < 200 { a } else { b }));
    // 90° at r = 180/190 of the radius: 100 px from the centre.
    let r = 100.0 * 190.0 / 180.0;
    let circles = (Circle::new(100.0, 100.0, r), Circle::new(300.0, 100.0, r));
    let lens = LensChoice::Ideal { kind: defish::model::Ideal::Equidistant, fov_deg: 190.0 };
    let m = defish::setup::dual_mapping((&lens, &lens), &ViewChoice::default(), &DualChoice { blend_deg: Some(0.0), ..Default::default() }, Some(circles), 400, 200).unwrap();
    for interp in [Interp::Bilinear, Interp::Bicubic, Interp::Lanczos3] {
        let out = defish::still::correct(gpu, &DynamicImage::ImageRgb8(img.clone()), &m, Sampling { interp, antialias: false }).unwrap().to_rgb8();
        let stray = out.pixels().filter(|p| p.0 != a && p.0 != b && p.0 != [0, 0, 0]).count();
        assert_eq!(stray, 0, "{interp:?}: {stray} pixels mix the halves");
        assert!(out.pixels().any(|p| p.0 == a) && out.pixels().any(|p| p.0 == b));
    }
}

/// The cached route (streams on CPU adapters) keeps each pixel's one footprint, or where the
/// lenses blend both and the weight, in its map: its frames are the buffer route's byte for
/// byte, for RGB and for 8-bit planes (full size, and chroma at half size sited left and
/// centred), with each kernel it takes, the sphere and a view across the seam; and on a frame whose
/// halves are two flat colours no pixel mixes them.
#[test]
fn the_cached_route_gives_the_buffer_routes_bytes() {
    use defish::gpu::{PlaneFormat, PlaneSpec, Route, Routing};
    let gpu = common::gpu();
    let (img, circles) = frame();
    let rgb = img.to_rgb8();
    let luma = img.to_luma8();
    let half = image::imageops::resize(&luma, 500, 250, image::imageops::FilterType::Triangle);
    let dual = DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() };
    let across = ViewChoice { projection: defish::model::Projection::Perspective, hfov_deg: Some(100.0), yaw_pitch_roll: [90.0, 10.0, 0.0], size: Some((300, 240)), ..Default::default() };
    for view in [ViewChoice::default(), across] {
        let m = mapping(circles, dual, view);
        let (w, h) = (m.view.width, m.view.height);
        let blended = (0..h).flat_map(|r| (0..w).map(move |c| (c, r))).filter(|&(c, r)| {
            let s = m.dual_source(DVec2::new(f64::from(c) + 0.5, f64::from(r) + 0.5), 1000, 500);
            s.is_some_and(|s| s.front_weight > 0.0 && s.front_weight < 1.0)
        });
        assert!(blended.count() as f64 > 0.05 * f64::from(w * h), "the seam is in the picture");
        let planes = [
            (PlaneFormat::Rgb8, rgb.as_raw().as_slice(), (1000, 500), (w, h), 1.0, 0.0),
            (PlaneFormat::Gray8, luma.as_raw().as_slice(), (1000, 500), (w, h), 1.0, 0.0),
            (PlaneFormat::Gray8, half.as_raw().as_slice(), (500, 250), (w.div_ceil(2), h.div_ceil(2)), 2.0, -0.5),
            (PlaneFormat::Gray8, half.as_raw().as_slice(), (500, 250), (w.div_ceil(2), h.div_ceil(2)), 2.0, 0.0),
        ];
        for (format, data, (width, height), (out_width, out_height), scale, offset) in planes {
            let spec = PlaneSpec { format, width, height, out_width, out_height, scale: [scale; 2], offset: [offset, 0.0], fill: [16.0, 0.0, 0.0, 0.0], peak: 255.0, gained: true, window: None };
            for interp in [Interp::Nearest, Interp::Bilinear, Interp::Bicubic] {
                let run = |route: Route| {
                    let plan = gpu.plan(&m, interp, &[spec], Routing::Force(route)).unwrap();
                    let mut out = vec![0u8; spec.output_len()];
                    gpu.run(&plan, &[data], &mut [&mut out]).unwrap();
                    out
                };
                let (cached, buffer) = (run(Route::Cached), run(Route::Buffer));
                let same = cached.iter().zip(&buffer).filter(|(a, b)| a == b).count();
                assert!(same == cached.len(), "{format:?} {width}x{height} at {offset} {interp:?}: {} of {} samples differ", cached.len() - same, cached.len());
            }
        }
    }

    // An output past 32 MiB, in several bands on the cached route (each with its seam list).
    let big = mapping(circles, dual, ViewChoice { size: Some((4096, 2304)), ..Default::default() });
    let rgba = img.to_rgba8();
    let run = |route| gpu.remap_bytes(PlaneFormat::Rgba8, defish::raster::View { width: 1000, height: 500, channels: 4, data: rgba.as_raw() }, &big, Interp::Bilinear, Routing::Force(route)).unwrap();
    let (cached, buffer) = (run(Route::Cached), run(Route::Buffer));
    let rows = (0..2304).filter(|&r| cached[r * 16384..(r + 1) * 16384] != buffer[r * 16384..(r + 1) * 16384]).count();
    assert_eq!(rows, 0, "4096x2304 RGBA: {rows} rows differ");

    let (a, b) = ([200u8, 40, 10], [10u8, 90, 230]);
    let halves = image::RgbImage::from_fn(400, 200, |x, _| image::Rgb(if x < 200 { a } else { b }));
    let r = 100.0 * 190.0 / 180.0;
    let lens = LensChoice::Ideal { kind: defish::model::Ideal::Equidistant, fov_deg: 190.0 };
    let hard = DualChoice { blend_deg: Some(0.0), ..Default::default() };
    let m = defish::setup::dual_mapping((&lens, &lens), &ViewChoice::default(), &hard, Some((Circle::new(100.0, 100.0, r), Circle::new(300.0, 100.0, r))), 400, 200).unwrap();
    let out = gpu.remap_bytes(PlaneFormat::Rgb8, defish::raster::View { width: 400, height: 200, channels: 3, data: halves.as_raw() }, &m, Interp::Bilinear, Routing::Force(Route::Cached)).unwrap();
    let stray = out.chunks_exact(3).filter(|p| *p != a && *p != b && *p != [0, 0, 0]).count();
    assert_eq!(stray, 0, "{stray} pixels mix the halves on the cached route");
}

/// Detail finer than the output: waves of about 3 source px (over the sphere, in directions).
fn fine(d: DVec3) -> DVec3 {
    let d = d.normalize();
    let w = |a: f64, b: f64, c: f64, ph: f64| (a * d.x + b * d.y + c * d.z + ph).sin();
    let v = (w(300.0, 40.0, 0.0, 0.0) + w(-60.0, 280.0, 90.0, 1.1) + w(0.0, 70.0, 310.0, 2.3)) / 3.0;
    DVec3::splat(0.5 + 0.35 * v)
}

/// `--antialias` on a dual frame: each lens's kernel spread over that lens's footprint. Shrunk
/// 8x into a small sphere, a scene of waves about 3 source px long comes much closer to its
/// box-filtered truth (the scene averaged over 8 x 8 directions of each output pixel) than
/// the plain kernel, over the sphere and in the seam band; the GPU matches the f64 twin.
#[test]
fn antialiasing_a_dual_frame() {
    let gpu = common::gpu();
    let (_, circles) = frame();
    let [y, p, r] = TURN_DEG.map(f64::to_radians);
    let img: DynamicImage = defish::synth::render_dual(1000, 500, (&circles.0, &circles.1), 190.0, defish::model::rotation(y, p, r), &fine, DVec3::ZERO).into();
    let rgb = img.to_rgb8();
    let view = ViewChoice { size: Some((122, 61)), ..Default::default() };
    let m = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() }, view);
    let (mut truth, mut seam) = (Vec::new(), Vec::new());
    for k in 0..122 * 61 {
        let (col, row) = (f64::from(k % 122), f64::from(k / 122));
        let mut acc = DVec3::ZERO;
        for j in 0..8 {
            for i in 0..8 {
                let c = DVec2::new(col + (f64::from(i) + 0.5) / 8.0, row + (f64::from(j) + 0.5) / 8.0);
                acc += fine(m.view.direction(c).unwrap());
            }
        }
        let s = m.dual_source(DVec2::new(col + 0.5, row + 0.5), 1000, 500).unwrap();
        truth.extend((acc / 64.0 * 255.0).to_array());
        seam.extend([s.front.is_some() && s.back.is_some(); 3]);
    }
    let every = vec![true; truth.len()];
    let src = defish::raster::View { width: 1000, height: 500, channels: 3, data: rgb.as_raw() };
    for interp in [Interp::Bilinear, Interp::Bicubic] {
        let mut scores = Vec::new();
        for antialias in [false, true] {
            let sampling = Sampling { interp, antialias };
            let out = defish::still::correct(gpu, &img, &m, sampling).unwrap().to_rgb8();
            let twin = defish::reference::render(src, &m, sampling);
            let d = common::diff(out.as_raw(), &twin, 3, 1.0);
            eprintln!("{sampling:?}: against the f64 twin {d:?}");
            // Measured: all within a level, 97.1-99.7 % identical.
            assert!(d.within == 1.0 && d.identical > 0.96, "{sampling:?}: {d:?}");
            let got: Vec<f64> = out.as_raw().iter().map(|&v| f64::from(v)).collect();
            scores.push((common::psnr(&got, &truth, &every, 255.0), common::psnr(&got, &truth, &seam, 255.0)));
        }
        let [(plain, plain_seam), (aa, aa_seam)] = scores[..] else { unreachable!() };
        eprintln!("{interp:?}: plain {plain:.1} dB (seam {plain_seam:.1}), antialiased {aa:.1} dB (seam {aa_seam:.1})");
        // Measured: bilinear 19.7 -> 44.5 dB (seam 20.5 -> 39.2), bicubic 18.5 -> 48.3 (19.4 ->
        // 43.1); the bar is a gain of 8.
        assert!(aa - plain >= 22.0 && aa_seam - plain_seam >= 16.0, "{interp:?}: plain {plain:.1}/{plain_seam:.1}, antialiased {aa:.1}/{aa_seam:.1}");
    }
}

/// An OpenCV fisheye YAML of a 500x500 half: Kannala-Brandt with focal length `f`, principal
/// point (cx, cy) in the calibration's pixel convention (centres at integers), coefficients `k`.
fn opencv_yaml(f: f64, (cx, cy): (f64, f64), k: [f64; 4]) -> String {
    format!(
        "%YAML:1.0\n---\nimage_width: 500\nimage_height: 500\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {f}, 0., {cx}, 0., {f}, {cy}, 0., 0., 1. ]\n\
         distortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ {}, {}, {}, {} ]\n",
        k[0], k[1], k[2], k[3]
    )
}

/// The same lens as a kalibr camchain camera.
fn kalibr_camera(name: &str, f: f64, (cx, cy): (f64, f64), k: [f64; 4]) -> String {
    format!(
        "{name}:\n  camera_model: pinhole\n  distortion_model: equidistant\n  distortion_coeffs: [{}, {}, {}, {}]\n  intrinsics: [{f}, {f}, {cx}, {cy}]\n  resolution: [500, 500]\n",
        k[0], k[1], k[2], k[3]
    )
}

/// A calibration file a lens (`--dual --calib FRONT --calib BACK`, each made on its half; or a
/// kalibr camchain with `--camera` twice): Kannala-Brandt calibrations of the synthetic pair's
/// equidistant lenses (no distortion) give the ideal lenses' sphere within a level; with
/// distortion the GPU matches its f64 twin; `correct` and `stream` take them from the command
/// line; a pair of different models and a lone calibration are refused.
#[test]
fn calibrated_lenses_of_a_dual_frame() {
    use defish::setup::LensChoice as L;
    let gpu = common::gpu();
    let (img, circles) = frame();
    let dir = tempfile::tempdir().unwrap();
    // Equidistant: r = f theta, f = R / 95°; the back circle in its half's own coordinates.
    let f = |c: &Circle| c.radius / 95f64.to_radians();
    let (front_c, back_c) = ((circles.0.cx - 0.5, circles.0.cy - 0.5), (circles.1.cx - 500.0 - 0.5, circles.1.cy - 0.5));
    let write = |name: &str, text: String| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let front_file = write("front.yaml", opencv_yaml(f(&circles.0), front_c, [0.0; 4]));
    let back_file = write("back.yaml", opencv_yaml(f(&circles.1), back_c, [0.0; 4]));
    let calibrated = |path: &std::path::Path| L::Calibrated { calib: defish::calib::load(path, None).unwrap(), fov_deg: Some(190.0) };
    let (front, back) = (calibrated(&front_file), calibrated(&back_file));
    let view = ViewChoice { size: Some((976, 488)), ..Default::default() };
    let dual = DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() };
    let m = defish::setup::dual_mapping((&front, &back), &view, &dual, None, 1000, 500).unwrap();
    let got = defish::still::correct(gpu, &img, &m, Interp::Bilinear).unwrap().to_rgb8();
    let ideal = defish::still::correct(gpu, &img, &mapping(circles, dual, view), Interp::Bilinear).unwrap().to_rgb8();
    let d = common::diff(got.as_raw(), ideal.as_raw(), 3, 1.0);
    eprintln!("calibrated against ideal lenses: {d:?}");
    // Measured: 99.9994 % identical, the rest a level off (two formulas of one lens in f32).
    assert!(d.within == 1.0 && d.identical > 0.9999, "{d:?}");

    // Distorted lenses (k1 = 0.02, k2 = -0.005): the GPU against the f64 twin.
    let k = [0.02, -0.005, 0.0, 0.0];
    let dist = |name: &str, c: &Circle, at: (f64, f64)| {
        let path = write(name, opencv_yaml(f(c), at, k));
        L::Calibrated { calib: defish::calib::load(&path, None).unwrap(), fov_deg: Some(190.0) }
    };
    let (df, db) = (dist("df.yaml", &circles.0, front_c), dist("db.yaml", &circles.1, back_c));
    let m2 = defish::setup::dual_mapping((&df, &db), &view, &dual, None, 1000, 500).unwrap();
    let out = defish::still::correct(gpu, &img, &m2, Interp::Bilinear).unwrap().to_rgb8();
    let rgb = img.to_rgb8();
    let twin = defish::reference::render(defish::raster::View { width: 1000, height: 500, channels: 3, data: rgb.as_raw() }, &m2, Interp::Bilinear);
    let d = common::diff(out.as_raw(), &twin, 3, 1.0);
    eprintln!("distorted calibrations against the f64 twin: {d:?}");
    // Measured: 99.82 % identical, the rest a level off.
    assert!(d.within == 1.0 && d.identical > 0.995, "{d:?}");
    assert!(common::diff(out.as_raw(), got.as_raw(), 3, 1.0).within < 0.9, "the distortion is applied");

    // The command line: two files, and one camchain with two cameras, give the library's
    // picture; so does a stream.
    let input = dir.path().join("dual.png");
    img.save(&input).unwrap();
    let p = |path: &std::path::Path| path.to_str().unwrap().to_owned();
    let turn = TURN_DEG.map(|v| v.to_string()).join(",");
    let chain_file = write("chain.yaml", kalibr_camera("cam0", f(&circles.0), front_c, [0.0; 4]) + &kalibr_camera("cam1", f(&circles.1), back_c, [0.0; 4]));
    let lenses = [vec!["--calib".to_owned(), p(&front_file), "--calib".into(), p(&back_file)], vec!["--calib".into(), p(&chain_file), "--camera".into(), "cam0".into(), "--camera".into(), "cam1".into()]];
    for (i, lens_args) in lenses.iter().enumerate() {
        let out_path = dir.path().join(format!("sphere{i}.png"));
        let mut args: Vec<String> = ["correct", &p(&input), "-o", &p(&out_path), "--dual", "--fov", "190", "--size", "976x488", "--back-rotation", &turn].iter().map(|s| s.to_string()).collect();
        args.extend(lens_args.iter().cloned());
        let o = defish(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{lens_args:?}: {}", String::from_utf8_lossy(&o.stderr));
        let cli = image::open(&out_path).unwrap().to_rgb8();
        assert_eq!(cli.as_raw(), got.as_raw(), "{lens_args:?}: correct --dual --calib against the library");
    }
    let mut args: Vec<String> = ["stream", "--size", "1000x500", "--pix-fmt", "rgb24", "--out-size", "976x488", "--dual", "--fov", "190", "--back-rotation", &turn].iter().map(|s| s.to_string()).collect();
    args.extend(lenses[0].iter().cloned());
    let o = common::run(env!("CARGO_BIN_EXE_defish"), &args.iter().map(String::as_str).collect::<Vec<_>>(), rgb.as_raw());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.stdout, *got.as_raw(), "stream --dual --calib against correct");

    // Two models, and one calibration alone, are refused.
    let ds = write("ds.yaml", "cam0:\n  camera_model: ds\n  distortion_model: none\n  distortion_coeffs: []\n  intrinsics: [-0.2, 0.6, 150.0, 150.0, 249.5, 249.5]\n  resolution: [500, 500]\n".into());
    let ds = L::Calibrated { calib: defish::calib::load(&ds, None).unwrap(), fov_deg: Some(190.0) };
    let e = defish::setup::dual_mapping((&front, &ds), &view, &dual, None, 1000, 500).unwrap_err().to_string();
    assert!(e.contains("one model") && e.contains("Kannala-Brandt") && e.contains("double sphere"), "{e}");
    let o = defish(&["correct", &p(&input), "-o", &p(&dir.path().join("x.png")), "--dual", "--calib", &p(&front_file)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(2) && err.contains("--calib FRONT --calib BACK"), "{err}");
    assert!(!dir.path().join("x.png").exists());
}

/// `stream --dual` frames equal `correct --dual` for a calibrated pair through views across the
/// seam (perspective, stereographic, fisheye): the kalibr camchain of ../shared/fixtures/real
/// (two 512 x 512 cameras side by side; skipped where the folder is absent, CI has it). On a CPU
/// adapter a dual still takes the stream's route: on the buffer route's kernel, compiled apart
/// from the cached route's map, this pair's f32 chain rounded apart at 12 to 21 of 360 000
/// samples in each of these views.
#[test]
fn a_calibrated_pair_streams_as_it_corrects() {
    let Some(real) = common::fixtures("real") else { return };
    let chain = real.join("kb_tumvi_camchain-imucam-imucalib.yaml");
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("pair.png");
    assert!(defish(&["synth", input.to_str().unwrap(), "--canvas", "1024x512", "--dual", "--fov", "190"]).status.success());
    // A fine pattern on the scene, so that neighbouring samples differ and a footprint's
    // weights show in the result.
    let mut rgb = image::open(&input).unwrap().to_rgb8();
    for (x, y, p) in rgb.enumerate_pixels_mut() {
        let n = ((x * 7 + y * 13) % 41) as i32 - 20;
        for (c, sign) in [1, -1, 1].into_iter().enumerate() {
            p[c] = (i32::from(p[c]) + sign * n).clamp(0, 255) as u8;
        }
    }
    rgb.save(&input).unwrap();
    let still = dir.path().join("view.png");
    let lens = ["--dual", "--calib", chain.to_str().unwrap(), "--camera", "cam0", "--camera", "cam1"];
    for (projection, hfov, yaw) in [("perspective", "100", "-30"), ("stereographic", "60", "80"), ("fisheye", "100", "-30")] {
        let view = ["--projection", projection, "--hfov", hfov, "--yaw", yaw, "--pitch", "10", "--roll", "5"];
        let o = defish(&[&["correct", input.to_str().unwrap(), "-o", still.to_str().unwrap(), "--size", "400x300"][..], &lens, &view].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let want = image::open(&still).unwrap().to_rgb8();
        let o = common::run(env!("CARGO_BIN_EXE_defish"), &[&["stream", "--size", "1024x512", "--pix-fmt", "rgb24", "--out-size", "400x300"][..], &lens, &view].concat(), rgb.as_raw());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let off = o.stdout.iter().zip(want.as_raw()).filter(|(a, b)| a != b).count();
        assert!(o.stdout.len() == want.as_raw().len() && off == 0, "{projection}: {off} samples of the stream's frame differ from correct's");
    }
}

use common::defish;

/// `map --dual` (geometry.md §12 with §11): each pixel's source is the lens whose polar angle is the
/// smaller, the f64 chain's within 0.005 px, its coverage the chain's; applied to the frame
/// with bilinear sampling it gives `correct --dual --blend 0` (a hard seam) but for the
/// kernels at the middle line (the map's user samples the whole frame, defish each half);
/// and across the seam the map takes both lenses, the scene continuous there.
#[test]
fn the_dual_stmap_takes_the_nearer_lens() {
    let dir = tempfile::tempdir().unwrap();
    let p = |path: &std::path::Path| path.to_str().unwrap().to_owned();
    let (img, circles) = frame();
    let given = format!("{},{},{}:{},{},{}", circles.0.cx, circles.0.cy, circles.0.radius, circles.1.cx, circles.1.cy, circles.1.radius);
    let turn = TURN_DEG.map(|v| v.to_string()).join(",");
    let tif = dir.path().join("dual.tif");
    let chain = ["--dual", "--circles", &given, "--back-rotation", &turn];
    let mut args = vec!["map", "-o", &p(&tif), "--source-size", "1000x500"].into_iter().map(String::from).collect::<Vec<_>>();
    args.extend(chain.iter().map(|s| s.to_string()));
    let out = defish(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let map = image::open(&tif).unwrap().into_rgb32f();
    let m = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, blend_deg: Some(0.0), ..Default::default() }, ViewChoice::default());
    assert_eq!(map.dimensions(), m.output());
    let (mut worst, mut disagree, mut lenses) = (0.0f64, 0usize, [0usize; 2]);
    for (c, k, px) in map.enumerate_pixels() {
        let at = DVec2::new(f64::from(c) + 0.5, f64::from(k) + 0.5);
        let truth = m.dual_source(at, 1000, 500).and_then(|s| if s.front_weight >= 0.5 { s.front } else { s.back });
        let got = (px[2] == 1.0).then(|| DVec2::new(f64::from(px[0]) * 1000.0, (1.0 - f64::from(px[1])) * 500.0));
        match (truth, got) {
            (Some(t), Some(g)) => {
                worst = worst.max((t - g).length());
                lenses[usize::from(g.x >= 500.0)] += 1;
            }
            (None, None) => {}
            _ => disagree += 1,
        }
    }
    eprintln!("positions within {worst:.4} px of the f64 chain; coverage differs on {disagree} pixels; front {}, back {}", lenses[0], lenses[1]);
    // Measured 0.0005 px (f32 against f64) and 0 pixels; the sphere half and half.
    assert!(worst < 0.005 && disagree <= 4, "worst {worst} px, {disagree} pixels");
    let total = (map.width() * map.height()) as usize;
    assert!(lenses.iter().all(|&n| n > total * 45 / 100), "{lenses:?} of {total}");

    let input = dir.path().join("dual.png");
    img.save(&input).unwrap();
    let hard = dir.path().join("hard.png");
    let mut args = vec!["correct".to_owned(), p(&input), "-o".into(), p(&hard), "--blend".into(), "0".into()];
    args.extend(chain.iter().map(|s| s.to_string()));
    let out = defish(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let want = image::open(&hard).unwrap().to_rgb8();
    let rgb = img.to_rgb8();
    let view = defish::raster::View { width: 1000, height: 500, channels: 3, data: rgb.as_raw() };
    let (mut applied, mut truth) = (Vec::new(), Vec::new());
    for ((_, _, px), c) in map.enumerate_pixels().zip(want.pixels()) {
        let q = DVec2::new(f64::from(px[0]) * 1000.0, (1.0 - f64::from(px[1])) * 500.0);
        for ch in 0..3 {
            applied.push(if px[2] == 1.0 { view.sample(q, ch, Interp::Bilinear).round() } else { 0.0 });
            truth.push(f64::from(c[ch]));
        }
    }
    let psnr = common::psnr(&applied, &truth, &vec![true; applied.len()], 255.0);
    let (sphere, seam) = against_truth(&want, &m);
    eprintln!("the map applied gives correct --blend 0's sphere to {psnr:.1} dB; that sphere against the scene {sphere:.1} dB, seam band {seam:.1} dB");
    // Measured 81.0 dB (a level apart on a few pixels: f32 positions, the halves' kernels at
    // the middle line); the hard seam, with the rotation given, 57.9 and 57.7 dB from the
    // smooth scene.
    assert!(psnr > 70.0, "{psnr:.1} dB");
    assert!(sphere > 55.0 && seam > 55.0, "sphere {sphere:.1} dB, seam {seam:.1} dB");
}

/// A single fisheye picture is not taken for a dual frame: each half sees part of one circle
/// and the detector fits that circle in both, centred in neither half (the fit of the left
/// half's rim lies at or past the middle line), so `detect --dual` and `correct --dual` say so
/// and write nothing; the circle centred or off to one side alike.
#[test]
fn one_circle_across_the_frame_is_not_a_dual_frame() {
    let dir = tempfile::tempdir().unwrap();
    let p = |path: &std::path::Path| path.to_str().unwrap().to_owned();
    for cx in [500.0, 440.0, 560.0] {
        let input = dir.path().join(format!("single-{cx}.png"));
        DynamicImage::from(defish::synth::fisheye(1000, 500, &Circle::new(cx, 250.0, 240.0), 190.0)).save(&input).unwrap();
        let out = defish(&["detect", "--dual", &p(&input)]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "circle at {cx}: {err}{}", String::from_utf8_lossy(&out.stdout));
        assert!(err.contains("one picture across the frame, not two side by side"), "{err}");
        let sphere = dir.path().join("sphere.png");
        let out = defish(&["correct", "--dual", &p(&input), "-o", &p(&sphere)]);
        assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(!sphere.exists());
    }
}

/// The command line: `detect --dual` finds both circles; `correct --dual` with them and the
/// rotation gives the library's picture; `stream --dual` gives it frame by frame, in rgb24 and
/// in y4m (whose luma is `correct` of the luma).
#[test]
fn detect_correct_and_stream_a_dual_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (img, circles) = frame();
    let input = dir.path().join("dual.png");
    img.save(&input).unwrap();
    let p = |path: &std::path::Path| path.to_str().unwrap().to_owned();
    let out = defish(&["detect", "--dual", "--json", &p(&input)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (which, c) in [("front", circles.0), ("back", circles.1)] {
        let found = [j[which]["cx"].as_f64().unwrap(), j[which]["cy"].as_f64().unwrap(), j[which]["radius"].as_f64().unwrap()];
        let worst = (found[0] - c.cx).abs().max((found[1] - c.cy).abs()).max((found[2] - c.radius).abs());
        assert!(worst < 0.5, "{which}: {found:?} against {c:?}");
    }
    let given = format!("{},{},{}:{},{},{}", circles.0.cx, circles.0.cy, circles.0.radius, circles.1.cx, circles.1.cy, circles.1.radius);
    let turn = TURN_DEG.map(|v| v.to_string()).join(",");
    let chain = ["--dual", "--circles", &given, "--back-rotation", &turn];
    let corrected = dir.path().join("sphere.png");
    let mut args = vec!["correct".to_owned(), p(&input), "-o".into(), p(&corrected)];
    args.extend(chain.iter().map(|s| s.to_string()));
    let out = defish(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() }, ViewChoice::default());
    let want = defish::still::correct(common::gpu(), &img, &m, Interp::Bilinear).unwrap().to_rgb8();
    let got = image::open(&corrected).unwrap().to_rgb8();
    assert_eq!(got.as_raw(), want.as_raw(), "correct --dual against the library");

    // Two rgb24 frames through a pipe.
    let rgb = img.to_rgb8();
    let frames = [rgb.as_raw().as_slice(), rgb.as_raw().as_slice()].concat();
    let mut args = vec!["stream", "--size", "1000x500", "--pix-fmt", "rgb24"];
    args.extend(chain);
    let out = common::run(env!("CARGO_BIN_EXE_defish"), &args, &frames);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.stdout.len(), 2 * want.as_raw().len());
    for f in out.stdout.chunks_exact(want.as_raw().len()) {
        assert_eq!(f, want.as_raw().as_slice(), "stream --dual rgb24 frame against correct");
    }

    // y4m 4:4:4: the luma plane is `correct` of the luma picture.
    let luma = img.to_luma8();
    let mut y4m = b"YUV4MPEG2 W1000 H500 F25:1 Ip A1:1 C444\n".to_vec();
    y4m.extend_from_slice(b"FRAME\n");
    y4m.extend_from_slice(luma.as_raw());
    y4m.extend(std::iter::repeat_n(128u8, 2 * luma.as_raw().len()));
    let mut args = vec!["stream", "--format", "y4m"];
    args.extend(chain);
    let out = common::run(env!("CARGO_BIN_EXE_defish"), &args, &y4m);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let want_y = defish::still::correct(common::gpu(), &DynamicImage::ImageLuma8(luma), &m, Interp::Bilinear).unwrap().to_luma8();
    let header_end = out.stdout.iter().position(|&b| b == b'\n').unwrap() + 1 + b"FRAME\n".len();
    let y = &out.stdout[header_end..header_end + want_y.as_raw().len()];
    assert_eq!(y, want_y.as_raw().as_slice(), "stream --dual y4m luma against correct");
}

/// `--align` on a frame whose overlap shows nothing in a lens (two flat white discs; a
/// checkered front disc and a flat dark back one) is refused naming the lens, in `correct` and in `stream`, rather than
/// "aligned": every rotation agrees as well there, and the steps followed the rims' leftovers
/// (the flat pair came out 1.3° off with a worse difference than at the start).
#[test]
fn align_refuses_an_overlap_without_detail() {
    let dir = tempfile::tempdir().unwrap();
    let p = |path: &std::path::Path| path.to_str().unwrap().to_owned();
    let (w, h) = (400u32, 200u32);
    let disc = |x: u32, y: u32, cx: f64| (f64::from(x) + 0.5 - cx).hypot(f64::from(y) + 0.5 - 100.0) < 99.0;
    for (name, striped, back_level, lens) in [("flat", false, 255u8, "front"), ("dark back", true, 1, "back")] {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            let front = if striped && (x / 6 + y / 6) % 2 == 0 { 60 } else { 255 };
            let v = if disc(x, y, 100.0) { front } else if disc(x, y, 300.0) { back_level } else { 0 };
            image::Rgb([v, v, v])
        });
        let input = dir.path().join("flat.png");
        img.save(&input).unwrap();
        let out = defish(&["correct", "--dual", &p(&input), "-o", &p(&dir.path().join("s.png")), "--circles", "100,100,99:300,100,99", "--align"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(&format!("the overlap shows no detail to align on in the {lens} lens's picture")), "{name}: {err}");
        let out = common::run(env!("CARGO_BIN_EXE_defish"), &["stream", "--size", "400x200", "--pix-fmt", "rgb24", "--dual", "--circles", "100,100,99:300,100,99", "--align"], img.as_raw());
        assert_eq!(out.status.code(), Some(1), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(out.stdout.is_empty(), "{name}: a frame was written");
    }
}

/// `--align`: from exactly back to back, the estimate finds the back lens's turn within a
/// twentieth of a degree, and the seam is within 3 dB of the one with the rotation given; the
/// command line prints it with `-v`.
#[test]
fn align_finds_the_back_lens_rotation() {
    let gpu = common::gpu();
    // The textured scene (edges to align on); the smooth one's luma differs by 1.4 levels rms.
    let (_, circles) = frame();
    let [y, p, r] = TURN_DEG.map(f64::to_radians);
    let img: DynamicImage = defish::synth::render_dual(1000, 500, (&circles.0, &circles.1), 190.0, defish::model::rotation(y, p, r), &defish::synth::scene, DVec3::ZERO).into();
    let square = mapping(circles, DualChoice::default(), ViewChoice::default());
    let a = defish::align::estimate(&img, &square).unwrap();
    let err = a.yaw_pitch_roll_deg.iter().zip(TURN_DEG).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    eprintln!("aligned: {:?} (truth {TURN_DEG:?}), {} directions, rms {:.2} -> {:.2}", a.yaw_pitch_roll_deg, a.samples, a.rms_before, a.rms_after);
    // Measured 0.016°.
    assert!(err < 0.05, "{:?} against {TURN_DEG:?}", a.yaw_pitch_roll_deg);
    let found = defish::align::apply(&square, &a);
    let given = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() }, ViewChoice::default());
    let seam = |m: &Mapping| against_scene(&defish::still::correct(gpu, &img, m, Interp::Bilinear).unwrap().to_rgb8(), m, &defish::synth::scene).1;
    let (s_found, s_given) = (seam(&found), seam(&given));
    eprintln!("seam: aligned {s_found:.1} dB, given {s_given:.1} dB");
    assert!(s_found > s_given - 3.0, "aligned seam {s_found:.1} dB against {s_given:.1}");

    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("dual.png");
    img.save(&input).unwrap();
    let out = defish(&["-v", "correct", "--dual", "--align", input.to_str().unwrap(), "-o", dir.path().join("s.png").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    // The printed turn, reusable as --back-rotation, is the truth's to the estimate's error.
    let printed: Vec<f64> = err
        .split("--back-rotation ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_default();
    assert!(err.contains("aligned on") && printed.len() == 3, "{err}");
    assert!(printed.iter().zip(TURN_DEG).all(|(a, b)| (a - b).abs() < 0.05), "{printed:?}: {err}");
}

/// A dual stream that starts black (a video's leader) waits for its picture: its circles are
/// found, and its pair aligned and its exposure matched, on the first frame that shows one,
/// every frame going out in order (the black ones black); with the circles given as well.
/// Before, `--align` was refused on the black first frame ("no detail") and
/// `--match-exposure` took gains of 1 from it and kept them.
#[test]
fn a_dual_stream_that_starts_black_aligns_on_its_picture() {
    let (_, circles) = frame();
    let [y, p, r] = TURN_DEG.map(f64::to_radians);
    let img: DynamicImage = defish::synth::render_dual(1000, 500, (&circles.0, &circles.1), 190.0, defish::model::rotation(y, p, r), &defish::synth::scene, DVec3::ZERO).into();
    let mut rgb = img.to_rgb8();
    defish::synth::expose(&mut rgb, 500, [0.8, 0.85, 0.9]);
    let picture = rgb.as_raw();
    let black = vec![0u8; picture.len()];
    let leader = 3;
    let stream = |frames: &[&[u8]], extra: &[&str]| {
        // The pictures are upright (`--dual-turns 0,0`): the search over their turns is
        // `pictures_turned_in_the_frame`'s.
        let mut args = vec!["-v", "stream", "--size", "1000x500", "--pix-fmt", "rgb24", "--dual", "--match-exposure", "--dual-turns", "0,0"];
        args.extend(extra);
        common::run(env!("CARGO_BIN_EXE_defish"), &args, &frames.concat())
    };
    let given = format!("{},{},{}:{},{},{}", circles.0.cx, circles.0.cy, circles.0.radius, circles.1.cx, circles.1.cy, circles.1.radius);
    let with_leader: Vec<&[u8]> = [&black[..]; 3].into_iter().chain([&picture[..]; 2]).collect();
    for extra in [&["--align", "--circles", given.as_str()][..], &["--align"], &["--circles", given.as_str()]] {
        let plain = stream(&[picture, picture], extra);
        let held = stream(&with_leader, extra);
        let err = String::from_utf8_lossy(&held.stderr);
        assert!(plain.status.success() && held.status.success(), "{extra:?}: {err}");
        assert!(err.contains(&format!("(estimated on frame {})", leader + 1)), "{extra:?}: {err}");
        let n = plain.stdout.len() / 2;
        assert_eq!(held.stdout.len(), (leader + 2) * n, "{extra:?}: frame count");
        // The same rotation and gains as without the leader: the same bytes.
        assert_eq!(&held.stdout[leader * n..], plain.stdout.as_slice(), "{extra:?}: the frames after the leader");
        assert!(held.stdout[..leader * n].iter().all(|&v| v == 0), "{extra:?}: a leader frame is not black");
    }
    let all_black = stream(&[&black[..]; 3], &["--align", "--circles", &given]);
    let err = String::from_utf8_lossy(&all_black.stderr);
    assert_eq!(all_black.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot align frame 3 (the 2 before it show nothing)"), "{err}");
    assert!(all_black.stdout.is_empty(), "frames were written");
}

/// `--match-exposure`: the back lens of the test pair darker by 20, 15 and 10 % in red, green
/// and blue. The gains found meet at the geometric mean (front by √d, back by 1/√d), and the
/// sphere then matches the scene at that exposure over the sphere and in the seam, where
/// without them each half is off; the GPU matches its f64 twin (8 and 16 bits, and a 10-bit
/// plane whose gained samples are clamped to its depth), and the cached route (a stream's)
/// gives the buffer route's bytes, RGB and a gray plane.
#[test]
fn matching_the_lenses_exposure() {
    use defish::gpu::{PlaneFormat, PlaneSpec, Route, Routing};
    let gpu = common::gpu();
    let (img, circles) = frame();
    let dim = [0.8, 0.85, 0.9];
    let mut rgb = img.to_rgb8();
    defish::synth::expose(&mut rgb, 500, dim);
    let dimmed = DynamicImage::ImageRgb8(rgb.clone());
    let m = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, ..Default::default() }, ViewChoice::default());
    let e = defish::align::exposure(&dimmed, &m, (0.0, 1.0)).unwrap();
    eprintln!("{e:?}");
    for (c, d) in dim.iter().enumerate() {
        let (f, b) = (d.sqrt(), 1.0 / d.sqrt());
        assert!((e.gains.front[c] - f).abs() < 0.01 && (e.gains.back[c] - b).abs() < 0.01, "channel {c}: {:?}, want {f:.3} and {b:.3}", e.gains);
    }
    // A back lens clipped white all over says nothing of its exposure: refused, saying so.
    let mut white = rgb.clone();
    white.enumerate_pixels_mut().filter(|(x, _, _)| *x >= 500).for_each(|(_, _, p)| *p = image::Rgb([255; 3]));
    let clipped = defish::align::exposure(&DynamicImage::ImageRgb8(white), &m, (0.0, 1.0)).unwrap_err();
    assert!(matches!(clipped, defish::align::AlignError::Clipped { usable: 0, of } if of >= 500), "{clipped}");
    // A black back lens has no exposure to match: refused naming it (before: gains of 1).
    let mut black = rgb.clone();
    black.enumerate_pixels_mut().filter(|(x, _, _)| *x >= 500).for_each(|(_, _, p)| *p = image::Rgb([0; 3]));
    let unlit = defish::align::exposure(&DynamicImage::ImageRgb8(black.clone()), &m, (0.0, 1.0)).unwrap_err();
    assert!(matches!(unlit, defish::align::AlignError::Unlit { lens: "back", level } if level < 0.01), "{unlit}");
    let dir = tempfile::tempdir().unwrap();
    let (input, output) = (dir.path().join("black-back.png"), dir.path().join("out.png"));
    black.save(&input).unwrap();
    let given = format!("{},{},{}:{},{},{}", circles.0.cx, circles.0.cy, circles.0.radius, circles.1.cx, circles.1.cy, circles.1.radius);
    let o = defish(&["correct", "--dual", input.to_str().unwrap(), "-o", output.to_str().unwrap(), "--circles", &given, "--match-exposure"]);
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(msg.contains("cannot match the exposure of") && msg.contains("black in the back lens's picture"), "{msg}");
    assert!(!output.exists());
    let gained = defish::align::with_gains(&m, e.gains);
    let at_mean = |d: DVec3| smooth(d) * DVec3::from_array(dim.map(f64::sqrt));
    let out = defish::still::correct(gpu, &dimmed, &gained, Interp::Bilinear).unwrap().to_rgb8();
    let plain = defish::still::correct(gpu, &dimmed, &m, Interp::Bilinear).unwrap().to_rgb8();
    let (sphere, seam) = against_scene(&out, &gained, &at_mean);
    let (sphere0, seam0) = against_scene(&plain, &m, &at_mean);
    eprintln!("with the gains: sphere {sphere:.1} dB, seam {seam:.1} dB; without: sphere {sphere0:.1} dB, seam {seam0:.1} dB");
    // Measured 52.9 and 53.1 dB; without the gains 27.5 and 31.7.
    assert!(sphere >= 50.0 && seam >= 50.0 && seam0 < seam - 18.0, "sphere {sphere:.1}/{sphere0:.1} dB, seam {seam:.1}/{seam0:.1} dB");

    let view = defish::raster::View { width: 1000, height: 500, channels: 3, data: rgb.as_raw() };
    let twin = defish::reference::render(view, &gained, Interp::Bilinear);
    let d = common::diff(out.as_raw(), &twin, 3, 1.0);
    eprintln!("against the f64 twin: {:.4} identical, {:.5} within a level, max {}", d.identical, d.within, d.max);
    // Measured 99.86 % identical, 99.994 % within a level: where f32 and f64 put a lens's
    // sample a level apart, its gain (up to 1.12) can carry that to 2 after rounding.
    assert!(d.identical > 0.995 && d.within > 0.9999 && d.max <= 2.0, "{d:?}");

    // 16-bit samples (the buffer route's dual_remap16) against the twin too.
    let rgba16: Vec<u16> = rgb.pixels().flat_map(|p| [p[0], p[1], p[2], 255].map(|v| u16::from(v) * 257)).collect();
    let view16 = defish::raster::View { width: 1000, height: 500, channels: 4, data: &rgba16 };
    let got16 = gpu.remap(view16, &gained, Interp::Bilinear).unwrap();
    let twin16 = defish::reference::render(view16, &gained, Interp::Bilinear);
    let off = got16.iter().zip(&twin16).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
    let same = got16.iter().zip(&twin16).filter(|(a, b)| a == b).count() as f64 / got16.len() as f64;
    eprintln!("16-bit against the f64 twin: {same:.4} identical, at most {off} of 65535 off");
    // Measured 98.6 % identical, at most 9 of 65535 off: the 16-bit path mixes in f32 (4 of
    // 65535 without gains, `deep_yuv_stays_deep`), and the gain's f32 product stretches that.
    assert!(same > 0.98 && off <= 10, "16-bit: {same:.4} identical, {off} off");

    // A 10-bit plane in 16-bit samples, bright enough that the back lens's gain takes many
    // samples past 1023: the GPU clamps them to the plane's depth, as the twin does with it.
    let luma = dimmed.to_luma8();
    let deep: Vec<u16> = luma.as_raw().iter().map(|&v| (u16::from(v) * 4 + 300).min(1023)).collect();
    let (w, h) = (gained.view.width, gained.view.height);
    let spec = PlaneSpec { format: PlaneFormat::Gray16, width: 1000, height: 500, out_width: w, out_height: h, scale: [1.0; 2], offset: [0.0; 2], fill: [64.0; 4], peak: 1023.0, gained: true, window: None };
    let plan = gpu.plan(&gained, Interp::Bilinear, &[spec], Routing::Stream).unwrap();
    let mut bytes = vec![0u8; spec.output_len()];
    gpu.run(&plan, &[bytemuck::cast_slice(&deep)], &mut [&mut bytes]).unwrap();
    let got: Vec<u16> = bytes.chunks_exact(2).map(|b| u16::from_ne_bytes([b[0], b[1]])).collect();
    let view = defish::raster::View { width: 1000, height: 500, channels: 1, data: &deep };
    let plane = defish::reference::Plane::new((w, h), DVec2::ONE, DVec2::ZERO, 64u16);
    let past = defish::reference::render_plane(view, &gained, Interp::Bilinear, plane).iter().filter(|&&v| v > 1023).count();
    let twin = defish::reference::render_plane(view, &gained, Interp::Bilinear, plane.with_peak(1023));
    let off = got.iter().zip(&twin).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
    let same = got.iter().zip(&twin).filter(|(a, b)| a == b).count() as f64 / got.len() as f64;
    eprintln!("10-bit: {past} samples of the twin past 1023 unclamped; against the twin at 10 bits {same:.4} identical, at most {off} off");
    assert!(past > 1000 && got.iter().all(|&v| v <= 1023), "10-bit: {past} past 1023");
    // Measured 99.98 % identical, at most 2 off (a level's f32/f64 difference times the gain,
    // as in RGB above).
    assert!(same > 0.999 && off <= 2, "10-bit: {same:.4} identical, {off} off");

    let planes = [(PlaneFormat::Rgb8, rgb.as_raw().as_slice(), 0.0, Interp::Bilinear), (PlaneFormat::Gray8, luma.as_raw().as_slice(), 16.0, Interp::Bilinear), (PlaneFormat::Rgb8, rgb.as_raw().as_slice(), 0.0, Interp::Bicubic)];
    for (format, data, black, interp) in planes {
        let (w, h) = (gained.view.width, gained.view.height);
        let spec = PlaneSpec { format, width: 1000, height: 500, out_width: w, out_height: h, scale: [1.0; 2], offset: [0.0; 2], fill: [black; 4], peak: 255.0, gained: true, window: None };
        let run = |route: Route| {
            let plan = gpu.plan(&gained, interp, &[spec], Routing::Force(route)).unwrap();
            let mut out = vec![0u8; spec.output_len()];
            gpu.run(&plan, &[data], &mut [&mut out]).unwrap();
            out
        };
        let (cached, buffer) = (run(Route::Cached), run(Route::Buffer));
        let differ = cached.iter().zip(&buffer).filter(|(a, b)| a != b).count();
        assert!(differ == 0, "{format:?} {interp:?}: {differ} of {} samples differ between the routes", cached.len());
        if format == PlaneFormat::Rgb8 && interp == Interp::Bilinear {
            assert!(buffer == out.as_raw()[..], "the RGB plane is the still");
        }
    }

    // The command line: `correct` and `stream` (rgb24, the gains from the first frame, kept)
    // give the library's picture, and -v prints the gains.
    let dir = tempfile::tempdir().unwrap();
    let (input, corrected) = (dir.path().join("dim.png"), dir.path().join("sphere.png"));
    dimmed.save(&input).unwrap();
    let given = format!("{},{},{}:{},{},{}", circles.0.cx, circles.0.cy, circles.0.radius, circles.1.cx, circles.1.cy, circles.1.radius);
    let turn = TURN_DEG.map(|v| v.to_string()).join(",");
    let chain = ["--dual", "--circles", &given, "--back-rotation", &turn, "--match-exposure"];
    let p = |path: &std::path::Path| path.to_str().unwrap().to_owned();
    let mut args = vec!["-v".to_owned(), "correct".into(), p(&input), "-o".into(), p(&corrected)];
    args.extend(chain.iter().map(|s| s.to_string()));
    let o = defish(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && log.contains("exposure matched") && log.contains("gains front 0.892,0.920,0.947"), "{log}");
    assert!(image::open(&corrected).unwrap().to_rgb8().as_raw() == out.as_raw(), "correct --match-exposure against the library");
    let frames = [rgb.as_raw().as_slice(), rgb.as_raw().as_slice()].concat();
    let mut args = vec!["stream", "--size", "1000x500", "--pix-fmt", "rgb24"];
    args.extend(chain);
    let o = common::run(env!("CARGO_BIN_EXE_defish"), &args, &frames);
    assert!(o.status.success() && o.stdout.len() == 2 * out.as_raw().len(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stdout.chunks_exact(out.as_raw().len()).all(|f| f == out.as_raw().as_slice()), "stream --match-exposure frames against correct");
}

/// `frame` (two square halves) with each half turned counter-clockwise by a multiple of 90°
/// about its centre.
fn turn_halves(frame: &image::RgbImage, front: u32, back: u32) -> DynamicImage {
    let (w, h) = frame.dimensions();
    let ccw = |half: &image::RgbImage, t: u32| match t {
        90 => image::imageops::rotate270(half),
        180 => image::imageops::rotate180(half),
        270 => image::imageops::rotate90(half),
        _ => half.clone(),
    };
    let mut out = image::RgbImage::new(w, h);
    image::imageops::replace(&mut out, &ccw(&image::imageops::crop_imm(frame, 0, 0, w / 2, h).to_image(), front), 0, 0);
    image::imageops::replace(&mut out, &ccw(&image::imageops::crop_imm(frame, w / 2, 0, w / 2, h).to_image(), back), i64::from(w / 2), 0);
    DynamicImage::ImageRgb8(out)
}

/// `--dual-turns`: a frame whose camera wrote each lens's picture turned in the frame (here a
/// quarter turn each, opposite ways as a Theta-style camera does, and the same way) corrects to
/// the sphere of the frame as rendered, within a level; without the turns given, `--align`
/// finds the back picture's turn relative to the front one (the pair rolled as a whole, which
/// way is up, the overlap cannot tell), and its overlap then agrees as well as with the turn
/// given, and a scene with no up (this smooth one) keeps the frame's.
#[test]
fn pictures_turned_in_the_frame() {
    let gpu = common::gpu();
    let circles = (Circle::new(250.0, 250.0, 244.0), Circle::new(750.0, 250.0, 244.0));
    let [y, p, r] = TURN_DEG.map(f64::to_radians);
    let plain = defish::synth::render_dual(1000, 500, (&circles.0, &circles.1), 190.0, defish::model::rotation(y, p, r), &smooth, DVec3::ZERO);
    let turned = |front: u32, back: u32| turn_halves(&plain, front, back);
    let sphere = |img: &DynamicImage, turns: Option<[f64; 2]>| {
        let m = mapping(circles, DualChoice { back_rotation_deg: TURN_DEG, turns_deg: turns, ..Default::default() }, ViewChoice::default());
        defish::still::correct(gpu, img, &m, Interp::Bilinear).unwrap().to_rgb8()
    };
    let want = sphere(&DynamicImage::ImageRgb8(plain.clone()), None);
    for (f, b) in [(90, 270), (90, 90), (180, 0)] {
        let got = sphere(&turned(f, b), Some([f64::from(f), f64::from(b)]));
        let worst = want.as_raw().iter().zip(got.as_raw()).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
        let off = want.as_raw().iter().zip(got.as_raw()).filter(|(a, b)| a != b).count() as f64 / want.as_raw().len() as f64;
        eprintln!("turned {f},{b}: {:.2} % of samples off the unturned sphere, by {worst} at most", off * 100.0);
        assert!(worst <= 1 && off < 0.005, "turned {f},{b}: {worst} levels, {off}");
    }
    // The search: the same-way pair (90, 90) is the pair rolled by 90° with the back picture
    // turned 180° more; from no rotation, --align finds that turn.
    let img = turned(90, 90);
    let start = mapping(circles, DualChoice::default(), ViewChoice::default());
    let found = defish::align::estimate_turns(&img, &start).unwrap();
    let unturned = defish::align::estimate(&img, &start).unwrap();
    eprintln!("search: turns {:?}, {:.2} -> {:.2} levels rms (no turn: {:.2})", found.turns_deg, found.rms_before, found.rms_after, unturned.rms_after);
    assert_eq!(found.turns_deg, [0.0, 180.0]);
    assert!(found.rms_after < 0.1 * unturned.rms_after, "{} against {}", found.rms_after, unturned.rms_after);
    // Turns found where the pictures lie turned from each other are said at any verbosity,
    // with what to give where up is wrong; pictures turned alike need no word.
    let note = found.turns_note().expect("a note for a relative turn");
    assert!(note.contains("turned 180°") && note.contains("--dual-turns 0,180") && note.contains("--dual-layout"), "{note}");
    assert_eq!(defish::align::Alignment { turns_deg: [90.0, 90.0], ..found }.turns_note(), None);
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("turned.png");
    img.save(&frame).unwrap();
    let run = |extra: &[&str]| {
        let out = dir.path().join("s.png");
        let o = defish(&[&["correct", "--dual", common::p(&frame), "-o", common::p(&out), "--fov", "190", "--circles", "250,250,244:750,250,244", "--align"][..], extra].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let said = run(&[]);
    assert!(said.contains("note:") && said.contains("--dual-turns 0,180"), "{said}");
    assert!(!run(&["--dual-turns", "90,90"]).contains("note:"), "turns given: no note");
}

/// `correct --dual FRONT BACK`: a camera that writes each lens to its own file (a GoPro Fusion
/// pair) gives the bytes of the same two pictures side by side in one frame, with each file's
/// own circle given (`--circles` in each file's coordinates, or fusion2sphere's parameter file)
/// and with the circles detected; a back circle in a frame's front half, and two files of
/// different sizes, are errors that say why, and write nothing.
#[test]
fn a_pair_of_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let circles = (Circle::new(250.0, 250.0, 244.0), Circle::new(750.0, 250.0, 244.0));
    let [y, p, r] = TURN_DEG.map(f64::to_radians);
    let frame = defish::synth::render_dual(1000, 500, (&circles.0, &circles.1), 190.0, defish::model::rotation(y, p, r), &smooth, DVec3::ZERO);
    let (whole, front, back) = (d.join("frame.png"), d.join("front.png"), d.join("back.png"));
    frame.save(&whole).unwrap();
    image::imageops::crop_imm(&frame, 0, 0, 500, 500).to_image().save(&front).unwrap();
    image::imageops::crop_imm(&frame, 500, 0, 500, 500).to_image().save(&back).unwrap();
    let run = |inputs: &[&std::path::Path], out: &str, extra: &[&str]| {
        let out = d.join(out);
        let mut args: Vec<&str> = vec!["correct"];
        args.extend(inputs.iter().map(|p| common::p(p)));
        args.extend(["-o", common::p(&out), "--dual", "--back-rotation", "2,-1.5,1"]);
        args.extend(extra);
        let o = common::defish(&args);
        assert!(o.status.success(), "{args:?}: {}", common::stderr(&o));
        image::open(&out).unwrap().to_rgb8()
    };
    let by_frame = run(&[&whole], "a.png", &["--circles", "250,250,244:750,250,244"]);
    let by_pair = run(&[&front, &back], "b.png", &["--circles", "250,250,244:250,250,244"]);
    assert!(by_frame == by_pair, "a pair with each file's circle, as one frame");
    // fusion2sphere's parameter file gives the same circles.
    let params = d.join("params.txt");
    std::fs::write(&params, "# left/front - 500 x 500\nIMAGE: \nRADIUS: 244\nCENTER: 250 250\nFOV: 190\n\n# right/back\nIMAGE: \nRADIUS: 244\nCENTER: 250 250\nFOV: 190\n").unwrap();
    assert!(run(&[&front, &back], "f.png", &["--circles", common::p(&params)]) == by_pair, "the circles of a fusion2sphere file");
    // Each file's circles given for one frame: the back one's centre lies in the front half.
    let o = common::defish(&["correct", common::p(&whole), "-o", common::p(&d.join("y.png")), "--dual", "--circles", common::p(&params)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("in its right half"), "{}", common::stderr(&o));
    assert!(run(&[&whole], "c.png", &[]) == run(&[&front, &back], "e.png", &[]), "circles detected in each");
    let small = d.join("small.png");
    image::imageops::crop_imm(&frame, 500, 0, 400, 500).to_image().save(&small).unwrap();
    let out = d.join("x.png");
    let o = common::defish(&["correct", common::p(&front), common::p(&small), "-o", common::p(&out), "--dual"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("one size") && common::stderr(&o).contains("500x500") && common::stderr(&o).contains("400x500"), "{}", common::stderr(&o));
    assert!(!out.exists());
}

/// `correct --stereo`: two forward-looking lenses whose right camera is turned by a known
/// rotation (no baseline, so that every point is "far"), with an OpenCV stereo calibration
/// saying so (or a kalibr camchain of the same rig: the same bytes): the right eye turned by
/// `R` sees what the left eye sees, within a level of resampling; with `R` the identity it
/// does not. One frame of both and two files give the same
/// bytes, and a frame with the right eye on the left the same with `--swap-eyes` but for a
/// level at a few samples (its f32 rotations are composed the other way; 8-11 of 960000
/// measured; the two cameras differ, so a lens or circle given to the wrong eye shows); an odd
/// `--size` is a usage error, as are a back-to-back pair's options (`--align`, `--match-exposure`,
/// `--dual-turns`, `--blend`: refused, not ignored); `map --stereo` gives the f64 mapping's positions.
#[test]
fn stereo_eyes_look_the_same_way() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The two cameras differ: their circles (so their camera matrices) too.
    let (circle, circle2) = (Circle::new(300.0, 300.0, 290.0), Circle::new(310.0, 295.0, 280.0));
    // The right camera's turn, in our frame; OpenCV's R is F R F (F = diag(1, -1, 1)).
    let r = defish::model::rotation(3f64.to_radians(), -2f64.to_radians(), 1.5f64.to_radians());
    let left = defish::synth::render(600, 600, &circle, 180.0, &smooth, DVec3::ZERO);
    let right = defish::synth::render(600, 600, &circle2, 180.0, &|v: DVec3| smooth(r.transpose() * v), DVec3::ZERO);
    let (lp, rp) = (d.join("left.png"), d.join("right.png"));
    left.save(&lp).unwrap();
    right.save(&rp).unwrap();
    let f = glam::DMat3::from_diagonal(DVec3::new(1.0, -1.0, 1.0));
    let cv = f * r * f;
    let rows: Vec<String> = (0..3).flat_map(|i| (0..3).map(move |j| format!("{:e}", cv.row(i)[j]))).collect();
    // The equidistant lens of the circle as Kannala-Brandt: f = R / (pi/2), k = 0, centres at integers.
    let k = |c: &Circle| {
        let f = c.radius / std::f64::consts::FRAC_PI_2;
        format!("!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {f:e}, 0., {:e}, 0., {f:e}, {:e}, 0., 0., 1. ]", c.cx - 0.5, c.cy - 0.5)
    };
    let (k1, k2) = (k(&circle), k(&circle2));
    let yaml = |rot: &str| format!("%YAML:1.0\nK1: {k1}\nK2: {k2}\nD1: [ 0., 0., 0., 0. ]\nD2: [ 0., 0., 0., 0. ]\nR: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {rot} ]\nT: [ -0.1, 0., 0. ]\n");
    let (calib, flat) = (d.join("stereo.yml"), d.join("flat.yml"));
    std::fs::write(&calib, yaml(&rows.join(", "))).unwrap();
    std::fs::write(&flat, yaml("1., 0., 0., 0., 1., 0., 0., 0., 1.")).unwrap();
    let run = |inputs: &[&std::path::Path], calib: &std::path::Path, out: &str| {
        let out = d.join(out);
        let mut args: Vec<&str> = vec!["correct", "--stereo"];
        args.extend(inputs.iter().map(|p| common::p(p)));
        args.extend(["-o", common::p(&out), "--calib", common::p(calib), "--size", "800x400"]);
        let o = common::defish(&args);
        assert!(o.status.success(), "{}", common::stderr(&o));
        image::open(&out).unwrap().to_rgb8()
    };
    // The eyes against each other within 60° of the centre (clear of each lens's rim).
    let eyes_differ = |img: &image::RgbImage| {
        let (mut worst, mut sum, mut n) = (0u8, 0u64, 0u64);
        for y in 67..333u32 {
            for x in 67..333u32 {
                let (a, b) = (img.get_pixel(x, y), img.get_pixel(x + 400, y));
                for c in 0..3 {
                    worst = worst.max(a[c].abs_diff(b[c]));
                    sum += u64::from(a[c].abs_diff(b[c]));
                    n += 1;
                }
            }
        }
        (worst, sum as f64 / n as f64)
    };
    let turned = run(&[&lp, &rp], &calib, "vr180.png");
    // The same rig as a kalibr camchain (cam0 left, cam1 right with T_cn_cnm1 = [R | T]) gives
    // the same bytes; a camchain without cam1's T_cn_cnm1 is an error naming it.
    let cam = |c: &Circle| {
        let f = c.radius / std::f64::consts::FRAC_PI_2;
        format!("  camera_model: pinhole\n  distortion_model: equidistant\n  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]\n  intrinsics: [{f:e}, {f:e}, {:e}, {:e}]\n  resolution: [600, 600]\n", c.cx - 0.5, c.cy - 0.5)
    };
    let t: Vec<String> = (0..3).map(|i| format!("  - [{:e}, {:e}, {:e}, {}]", cv.row(i)[0], cv.row(i)[1], cv.row(i)[2], if i == 0 { "-0.1" } else { "0.0" })).collect();
    let chain = d.join("camchain.yaml");
    std::fs::write(&chain, format!("cam0:\n{}cam1:\n{}  T_cn_cnm1:\n{}\n  - [0.0, 0.0, 0.0, 1.0]\n", cam(&circle), cam(&circle2), t.join("\n"))).unwrap();
    assert!(run(&[&lp, &rp], &chain, "kalibr.png") == turned, "a kalibr camchain of the rig");
    let no_t = d.join("no-t.yaml");
    std::fs::write(&no_t, format!("cam0:\n{}cam1:\n{}", cam(&circle), cam(&circle2))).unwrap();
    let o = common::defish(&["correct", "--stereo", common::p(&lp), common::p(&rp), "-o", common::p(&d.join("x.png")), "--calib", common::p(&no_t)]);
    assert!(o.status.code() == Some(1) && common::stderr(&o).contains("cam1.T_cn_cnm1"), "{}", common::stderr(&o));
    let (worst, mean) = eyes_differ(&turned);
    let (flat_worst, flat_mean) = eyes_differ(&run(&[&lp, &rp], &flat, "flat.png"));
    eprintln!("stereo: the eyes differ by {mean:.3} levels on average, {worst} at most; with R the identity {flat_mean:.2}, {flat_worst}");
    assert!(worst <= 1 && mean < 0.15, "{worst} {mean}");
    assert!(flat_mean > 10.0 * mean.max(0.1), "{flat_mean}");
    // One frame of both eyes gives the same bytes.
    let frame = d.join("frame.png");
    let mut both = image::RgbImage::new(1200, 600);
    image::imageops::replace(&mut both, &left, 0, 0);
    image::imageops::replace(&mut both, &right, 600, 0);
    both.save(&frame).unwrap();
    assert!(run(&[&frame], &calib, "one.png") == turned, "one frame as two files");
    // A camera that writes the right eye on the left (--swap-eyes): the same VR180 frame, the
    // calibration's cameras and the circles, detected or given, following their pictures.
    let swapped = d.join("swapped.png");
    let mut other = image::RgbImage::new(1200, 600);
    image::imageops::replace(&mut other, &right, 0, 0);
    image::imageops::replace(&mut other, &left, 600, 0);
    other.save(&swapped).unwrap();
    let vr180 = |frame: &std::path::Path, extra: &[&str], out: &str| {
        let out = d.join(out);
        let o = common::defish(&[&["correct", "--stereo", common::p(frame), "-o", common::p(&out), "--size", "800x400"][..], extra].concat());
        assert!(o.status.success(), "{}", common::stderr(&o));
        image::open(&out).unwrap().to_rgb8()
    };
    let same = |a: &image::RgbImage, b: &image::RgbImage, what: &str| {
        let (mut worst, mut off) = (0u8, 0usize);
        for (p, q) in a.as_raw().iter().zip(b.as_raw()) {
            worst = worst.max(p.abs_diff(*q));
            off += usize::from(p != q);
        }
        eprintln!("stereo: {what} within {worst} level at {off} of {} samples", a.as_raw().len());
        a.dimensions() == b.dimensions() && worst <= 1 && off * 10_000 <= a.as_raw().len()
    };
    assert!(same(&vr180(&swapped, &["--swap-eyes", "--calib", common::p(&calib)], "s1.png"), &turned, "--swap-eyes"), "--swap-eyes with the calibration");
    let detected = vr180(&frame, &[], "d0.png");
    assert!(same(&vr180(&swapped, &["--swap-eyes"], "d1.png"), &detected, "--swap-eyes"), "--swap-eyes, circles detected");
    let given = vr180(&frame, &["--circles", "300,300,290:910,295,280"], "g0.png");
    assert!(same(&vr180(&swapped, &["--swap-eyes", "--circles", "310,295,280:900,300,290"], "g1.png"), &given, "--swap-eyes"), "--swap-eyes, circles given");
    let o = common::defish(&["correct", "--stereo", common::p(&frame), "-o", common::p(&d.join("x.png")), "--calib", common::p(&calib), "--size", "801x400"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    // A back-to-back pair's options are refused, not ignored.
    for extra in [&["--align"][..], &["--match-exposure"], &["--dual-turns", "90,-90"], &["--blend", "2"]] {
        let o = common::defish(&[&["correct", "--stereo", common::p(&frame), "-o", common::p(&d.join("x.png")), "--calib", common::p(&calib)][..], extra].concat());
        assert!(o.status.code() == Some(2) && common::stderr(&o).contains(&format!("{} is for a back-to-back pair", extra[0])), "{extra:?}: {}", common::stderr(&o));
    }
    assert!(!d.join("x.png").exists());
    // A stream of the frame (rgb24 through the stream's own route) is the still's, within a
    // level where the routes round apart.
    let frames = [both.as_raw().as_slice(), both.as_raw().as_slice()].concat();
    let o = common::run(env!("CARGO_BIN_EXE_defish"), &["stream", "--stereo", "--size", "1200x600", "--pix-fmt", "rgb24", "--out-size", "800x400", "--calib", common::p(&calib)], &frames);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.stdout.len(), 2 * 800 * 400 * 3);
    for f in o.stdout.chunks_exact(800 * 400 * 3) {
        assert!(same(&image::RgbImage::from_raw(800, 400, f.to_vec()).unwrap(), &turned, "a stream's frame"), "the stream's frame");
    }
    // The STMap of the pair: every pixel's source position is the f64 mapping's, of the eye
    // whose half it is in (and none where that eye sees nothing).
    let stmap = d.join("vr180.exr");
    let o = common::defish(&["map", "--stereo", "-o", common::p(&stmap), "--source-size", "1200x600", "--calib", common::p(&calib), "--size", "800x400"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let stmap = image::open(&stmap).unwrap().to_rgb32f();
    let pair = defish::calib::load_stereo(&calib).unwrap();
    let (l, r) = (LensChoice::Calibrated { calib: pair.left, fov_deg: None }, LensChoice::Calibrated { calib: pair.right, fov_deg: None });
    let choice = DualChoice { stereo: Some(defish::setup::Stereo { turn: pair.rotation, swapped: false }), ..Default::default() };
    let m = defish::setup::dual_mapping((&l, &r), &ViewChoice { size: Some((800, 400)), ..Default::default() }, &choice, None, 1200, 600).unwrap();
    let (mut worst, mut seen) = (0f64, 0);
    for (x, y, px) in stmap.enumerate_pixels() {
        let s = m.dual_source(DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5), 1200, 600);
        let want = s.and_then(|s| if x < 400 { s.front } else { s.back });
        match (want, px[2] > 0.5) {
            (Some(p), true) => {
                worst = worst.max((DVec2::new(f64::from(px[0]) * 1200.0, (1.0 - f64::from(px[1])) * 600.0) - p).length());
                seen += 1;
            }
            (None, false) => {}
            (w, _) => panic!("{x},{y}: {w:?} against {px:?}"),
        }
    }
    eprintln!("stereo: the STMap within {worst:.5} px of the f64 mapping at {seen} pixels");
    assert!(seen > 200_000 && worst < 0.002, "{seen} {worst} (0.00019 measured)");
}

/// A stereo pair's mapping (one 360° latlong over both halves, each lens making its own half)
/// is the two eyes' own 180° x 180° mappings side by side: the left eye's through the view,
/// the right eye's turned by the calibration's `R` as well, for the eyes in either order in
/// the frame and any view rotation. In f64 at every 7th pixel: each position within 1e-9 px of
/// its eye's, the other lens giving none.
#[test]
fn a_stereo_mapping_is_the_two_eyes_side_by_side() {
    use defish::setup::{dual_mapping, mapping, Stereo};
    let lens = LensChoice::Ideal { kind: defish::model::Ideal::Equidistant, fov_deg: 190.0 };
    let (w, h) = (1600u32, 760u32);
    let circles = (Circle::new(400.0, 380.0, 370.0), Circle::new(1205.0, 375.0, 360.0));
    let turn = defish::model::rotation(3f64.to_radians(), -2f64.to_radians(), 1.5f64.to_radians());
    let mut checked = 0;
    for swapped in [false, true] {
        for yaw_pitch_roll in [[0.0; 3], [10.0, 5.0, 3.0], [-7.0, 4.0, -2.0]] {
            let view = ViewChoice { yaw_pitch_roll, ..Default::default() };
            let choice = DualChoice { stereo: Some(Stereo { turn, swapped }), ..Default::default() };
            let m = dual_mapping((&lens, &lens), &view, &choice, Some(circles), w, h).unwrap();
            let (lc, rc) = if swapped { (circles.1, circles.0) } else { circles };
            let eye = ViewChoice { hfov_deg: Some(180.0), vfov_deg: Some(180.0), ..view };
            let left = mapping(&lens, &eye, Some(lc), w, h).unwrap();
            let mut right = mapping(&lens, &ViewChoice { size: Some((left.view.width, left.view.height)), ..eye }, Some(rc), w, h).unwrap();
            right.view.rotation = turn * right.view.rotation;
            let ew = left.view.width;
            assert_eq!((m.view.width, m.view.height), (2 * ew, left.view.height));
            for y in (0..m.view.height).step_by(7) {
                for x in (0..m.view.width).step_by(7) {
                    let (eye_map, ex) = if x < ew { (&left, x) } else { (&right, x - ew) };
                    let want = eye_map.source_position(DVec2::new(f64::from(ex) + 0.5, f64::from(y) + 0.5));
                    let s = m.dual_source(DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5), w, h);
                    // The left half is the front lens's (the frame's left picture) unless swapped.
                    let front = (x < ew) != swapped;
                    let got = s.and_then(|s| {
                        assert!(if front { s.back.is_none() && s.front_weight == 1.0 } else { s.front.is_none() && s.front_weight == 0.0 }, "{x},{y}: {s:?}");
                        if front { s.front } else { s.back }
                    });
                    match (want, got) {
                        (Some(a), Some(b)) => assert!((a - b).length() < 1e-9, "swapped {swapped}, {yaw_pitch_roll:?}, {x},{y}: {a} against {b}"),
                        (None, None) => {}
                        (a, b) => panic!("swapped {swapped}, {yaw_pitch_roll:?}, {x},{y}: {a:?} against {b:?}"),
                    }
                    checked += usize::from(want.is_some());
                }
            }
        }
    }
    assert!(checked > 50_000, "{checked}");
}

/// `--dual-layout theta-s`: a frame drawn as a public Theta S converter reads the camera's raw
/// dual-fisheye video (kozokomiya/opencv_theta_s, `ThetaConversion::makeMap`: equidistant
/// 180° circles; a world of z up, the front lens along -x and the back along +x; in the front
/// circle the picture's x runs along -z and its y along +y, in the back circle x along +z)
/// corrects to the sphere of the scene, as the frame of upright pictures does, and is
/// `--dual-turns 90,-90`; the opposite turns give it upside down.
#[test]
fn the_theta_s_layout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (r, cy, cx) = (240.0, 250.0, [250.0, 750.0]);
    // The converter's lens picture position to a direction in our front frame (x right, y up,
    // z forward): its output's column x is longitude 2 pi x / W from the back, its row
    // colatitude, so its world (x1, y1, z) is ours as (-y1, z, -x1).
    let theta = image::RgbImage::from_fn(1000, 500, |x, y| {
        let back = x >= 500;
        let (u, v) = (f64::from(x) + 0.5 - cx[usize::from(back)], f64::from(y) + 0.5 - cy);
        let r0 = u.hypot(v) / r;
        if r0 > 1.0 {
            return image::Rgb([0, 0, 0]);
        }
        let angle = r0 * std::f64::consts::FRAC_PI_2;
        let (c, s) = if r0 > 0.0 { (u / (r * r0), v / (r * r0)) } else { (1.0, 0.0) };
        // cos th2, sin th2 of the converter: front (u, v) = R r0 (cos, sin), back (-cos, sin).
        let (cos_t, sin_t) = if back { (-c, s) } else { (c, s) };
        let rho = angle.sin();
        let (y1, z) = (sin_t * rho, -cos_t * rho);
        let x1 = if back { angle.cos() } else { -angle.cos() };
        let col = smooth(DVec3::new(-y1, z, -x1));
        image::Rgb([0, 1, 2].map(|i| (col[i] * 255.0).round().clamp(0.0, 255.0) as u8))
    });
    let frame = d.join("theta.png");
    theta.save(&frame).unwrap();
    let sphere = |extra: &[&str], name: &str| {
        let out = d.join(name);
        let o = common::defish(&[&["correct", common::p(&frame), "-o", common::p(&out), "--dual", "--fov", "180", "--circles", "250,250,240:750,250,240", "--size", "720x360"][..], extra].concat());
        assert!(o.status.success(), "{}", common::stderr(&o));
        image::open(&out).unwrap().to_rgb8()
    };
    // The scene's own sphere: the latlong's directions, clear of the seam's columns.
    let view = ViewChoice { size: Some((720, 360)), ..Default::default() }.view(&defish::model::Lens::equidistant(Circle::new(250.0, 250.0, 240.0), std::f64::consts::PI), 1000, 500).unwrap();
    let view = defish::model::View { hfov: 2.0 * std::f64::consts::PI, ..view };
    let score = |img: &image::RgbImage| {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (x, y, p) in img.enumerate_pixels() {
            let lon = (f64::from(x) + 0.5) / 720.0 * 360.0 - 180.0;
            if (lon.abs() - 90.0).abs() < 4.0 {
                continue;
            }
            let c = smooth(view.direction(DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5)).unwrap());
            for i in 0..3 {
                a.push(f64::from(p[i]));
                b.push(c[i] * 255.0);
            }
        }
        common::psnr(&a, &b, &vec![true; a.len()], 255.0)
    };
    let (layout, turns, opposite) = (sphere(&["--dual-layout", "theta-s"], "a.png"), sphere(&["--dual-turns", "90,-90"], "b.png"), sphere(&["--dual-turns", "-90,90"], "c.png"));
    assert!(layout == turns, "the layout is its turns");
    let (good, bad) = (score(&layout), score(&opposite));
    eprintln!("theta-s: {good:.1} dB against the scene's sphere; the opposite turns {bad:.1} dB");
    assert!(good >= 41.0 && bad < 15.0, "{good:.1} {bad:.1} (42.8 and 9.6 measured; upright pictures: 42.4)");
}

/// A pair whose two pictures lie turned a quarter in the frame as one, as a Ricoh Theta S
/// writes them (front counter-clockwise, back clockwise), is a camera rolled by a quarter turn
/// to the overlap; `--align` without turns takes up from the scene's layers: the street
/// scene's pair comes out with the turns that made it (90,270 and 270,90) and upright keeps its
/// own up; the smooth test scene, which has no up (its layers lie 4.5 times more across its x
/// than its y, under the 5 asked), keeps the frame's. On a real frame, the Insta360 Air room,
/// upright it keeps its up, and laid out as the Theta S lays it, `--align` alone gives the
/// bytes of `--dual-layout theta-s --align`, with a note naming the turns.
#[test]
fn up_is_found_for_a_pair_turned_a_quarter() {
    // Small frames: the layers are the scene's, not the detail's.
    let circles = (Circle::new(125.0, 125.0, 122.0), Circle::new(375.0, 125.0, 122.0));
    let [y, p, r] = TURN_DEG.map(f64::to_radians);
    let lens = LensChoice::Ideal { kind: defish::model::Ideal::Equidistant, fov_deg: 190.0 };
    let start = defish::setup::dual_mapping((&lens, &lens), &ViewChoice::default(), &DualChoice::default(), Some(circles), 500, 250).unwrap();
    for (name, scene, cases) in [("street", defish::synth::scene as fn(DVec3) -> DVec3, &[(0, 0), (90, 270), (270, 90)][..]), ("smooth", smooth, &[(0, 0)])] {
        let plain = defish::synth::render_dual(500, 250, (&circles.0, &circles.1), 190.0, defish::model::rotation(y, p, r), &scene, DVec3::ZERO);
        for &(f, b) in cases {
            let img = turn_halves(&plain, f, b);
            let a = defish::align::estimate_turns(&img, &start).unwrap();
            let layers = defish::align::layers(&img, &defish::align::apply(&start, &a)).unwrap();
            eprintln!("{name} turned {f},{b}: found {:?} (up {}), then {layers:?}", a.turns_deg, a.up_deg());
            let want = if name == "street" { [f64::from(f), f64::from(b)] } else { [0.0, 0.0] };
            assert_eq!(a.turns_deg, want, "{name} turned {f},{b}");
        }
    }
    let Some(real) = common::fixtures("real-more") else { return };
    // At half size (each half 480 x 480), to keep the test short.
    let air = image::open(real.join("dual_insta360air_room_1920x960.png")).unwrap().resize_exact(960, 480, image::imageops::FilterType::Triangle).to_rgb8();
    // Upright, as the camera writes it, the room keeps its up.
    let upright = DynamicImage::ImageRgb8(air.clone());
    let (f, b) = defish::detect::detect_dual(&upright).unwrap();
    let m = defish::setup::dual_mapping((&lens, &lens), &ViewChoice::default(), &DualChoice::default(), Some((f.circle, b.circle)), 960, 480).unwrap();
    let a = defish::align::estimate_turns(&upright, &m).unwrap();
    eprintln!("the Air room upright: found {:?}, layers {:?}", a.turns_deg, a.layers);
    assert_eq!(a.turns_deg, [0.0, 0.0], "the Air room upright");
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("theta-style.png");
    turn_halves(&air, 90, 270).save(&frame).unwrap();
    let run = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        let o = defish(&[&["correct", "--dual", common::p(&frame), "-o", common::p(&out), "--align", "--size", "480x240"][..], extra].concat());
        assert!(o.status.success(), "{}", common::stderr(&o));
        (std::fs::read(&out).unwrap(), common::stderr(&o))
    };
    let ((found, note), (layout, _)) = (run(&[], "a.png"), run(&["--dual-layout", "theta-s"], "b.png"));
    assert!(note.contains("note:") && note.contains("--dual-turns 90,270"), "{note}");
    assert!(found == layout, "--align alone and --dual-layout theta-s differ");
}

/// `stream --dual --second-input`: a pair written apart, each lens a stream of its own (here a
/// file; a named pipe the same), read in step and corrected as the frame of both side by side:
/// the same bytes as the joined stream, for 4:2:0 and 4:4:4 YUV4MPEG2 and raw rgb24, with each
/// stream's own circles given; streams that disagree in their headers, or one that ends first,
/// are errors that say so.
#[test]
fn a_pair_of_streams() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (img, _) = frame();
    let rgb = img.to_rgb8();
    let half = |x0: u32| image::imageops::crop_imm(&rgb, x0, 0, 500, 500).to_image();
    let (left, right) = (half(0), half(500));
    // A y4m stream of two frames of `img` (Y, U, V from R, G, B; chroma taken every `sub` px).
    let y4m = |img: &image::RgbImage, colour: &str, sub: u32| {
        let (w, h) = img.dimensions();
        let mut out = format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 C{colour}\n").into_bytes();
        for k in 0..2u8 {
            out.extend_from_slice(b"FRAME\n");
            out.extend(img.pixels().map(|p| p[0].wrapping_add(k)));
            for c in 1..3 {
                for y in (0..h).step_by(sub as usize) {
                    for x in (0..w).step_by(sub as usize) {
                        out.push(img.get_pixel(x, y)[c]);
                    }
                }
            }
        }
        out
    };
    let raw = |img: &image::RgbImage| [img.as_raw().as_slice(), img.as_raw().as_slice()].concat();
    let run = |input: &[u8], extra: &[&str]| {
        let mut args = vec!["stream", "--dual", "--blend", "0"];
        args.extend(extra);
        common::run(env!("CARGO_BIN_EXE_defish"), &args, input)
    };
    let joined_circles = ["--circles", "250,250,244:751,249,243"];
    let own_circles = ["--circles", "250,250,244:251,249,243"];
    for (colour, sub) in [("420jpeg", 2), ("444", 1)] {
        let second = d.join(format!("right-{colour}.y4m"));
        std::fs::write(&second, y4m(&right, colour, sub)).unwrap();
        let whole = run(&y4m(&rgb, colour, sub), &[&["--format", "y4m"][..], &joined_circles].concat());
        assert!(whole.status.success(), "{}", String::from_utf8_lossy(&whole.stderr));
        let pair = run(&y4m(&left, colour, sub), &[&["--format", "y4m", "--second-input", common::p(&second)][..], &own_circles].concat());
        assert!(pair.status.success(), "{}", String::from_utf8_lossy(&pair.stderr));
        assert!(whole.stdout.len() > 1000 && pair.stdout == whole.stdout, "C{colour}: the pair's frames against the joined stream's");
    }
    let second = d.join("right.rgb");
    std::fs::write(&second, raw(&right)).unwrap();
    let whole = run(&raw(&rgb), &[&["--size", "1000x500", "--pix-fmt", "rgb24"][..], &joined_circles].concat());
    let pair = run(&raw(&left), &[&["--size", "500x500", "--pix-fmt", "rgb24", "--second-input", common::p(&second)][..], &own_circles].concat());
    assert!(whole.status.success() && pair.status.success(), "{}", String::from_utf8_lossy(&pair.stderr));
    assert!(whole.stdout.len() == 2 * 3 * 976 * 488 && pair.stdout == whole.stdout, "rgb24: {} bytes", pair.stdout.len());
    // Headers that differ; a second stream a frame short.
    let other = d.join("other.y4m");
    std::fs::write(&other, y4m(&image::imageops::crop_imm(&right, 0, 0, 500, 400).to_image(), "444", 1)).unwrap();
    let o = run(&y4m(&left, "444", 1), &[&["--format", "y4m", "--second-input", common::p(&other)][..], &own_circles].concat());
    assert!(o.status.code() == Some(1) && String::from_utf8_lossy(&o.stderr).contains("headers differ"), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(&second, &raw(&right)[..500 * 500 * 3]).unwrap();
    let o = run(&raw(&left), &[&["--size", "500x500", "--pix-fmt", "rgb24", "--second-input", common::p(&second)][..], &own_circles].concat());
    assert!(o.status.code() == Some(1) && String::from_utf8_lossy(&o.stderr).contains("ends after 1 frames"), "{}", String::from_utf8_lossy(&o.stderr));
}
