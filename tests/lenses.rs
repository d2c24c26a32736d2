//! Any lens to any view (geometry.md §7-§9) on the GPU against the f64 reference: every ideal lens
//! through a turned perspective view, every projection, every calibrated model (a scaled
//! calibration and a folding polynomial included), on every route; the fill where there is no
//! source; and the command line's options and errors.

mod common;


use common::{gpu, psnr, random_image, rng};
use defish::model::{Circle, Mapping};
use defish::gpu::{Route, Routing};
use defish::model::{rotation, Digital, DoubleSphere, Eucm, Ideal, KannalaBrandt, Lens, Lensfun, LensfunProjection, Model, Ocam, Projection, Stretch, View as OutView};
use defish::raster::View;
use defish::{reference, Interp};
use glam::{DMat3, DVec2};

const W: u32 = 400;
const H: u32 = 300;

/// What one case measures: interior PSNR (8-bit RGBA, bilinear) against the reference, and the
/// share of pixels whose fill-or-not differs from the reference away from the boundary.
struct Score {
    psnr: f64,
    fill_mismatch: f64,
    interior: usize,
}

fn score(m: &Mapping, route: Route, src: &[u8]) -> Score {
    let view = View { width: W, height: H, channels: 4, data: src };
    let want = reference::render(view, m, Interp::Bilinear);
    let got = gpu().remap_routed(view, m, Interp::Bilinear, Routing::Force(route)).unwrap();
    let (ow, oh) = m.output();
    let (mut a, mut b, mut mask) = (Vec::new(), Vec::new(), Vec::new());
    let (mut mismatch, mut counted) = (0usize, 0usize);
    for row in 0..oh {
        for col in 0..ow {
            let c = DVec2::new(f64::from(col) + 0.5, f64::from(row) + 0.5);
            let i = (row * ow + col) as usize * 4;
            let src_pos = m.source_in(c, W, H);
            let rim = m.rim_distance(c);
            // Away from the lens's rim, the picture's edges and (fisheye views) the disc's edge.
            let clear = rim.is_some_and(|r| r.abs() > 0.05)
                && m.source_position(c).is_none_or(|p| p.x.min(p.y).min(f64::from(W) - p.x).min(f64::from(H) - p.y).abs() > 0.05)
                && m.view.direction(c + DVec2::new(0.05, 0.05)).is_some() == m.view.direction(c - DVec2::new(0.05, 0.05)).is_some();
            if clear {
                counted += 1;
                let gpu_fill = got[i + 3] == 0;
                mismatch += usize::from(gpu_fill != src_pos.is_none());
            }
            let inside = src_pos.is_some_and(|p| p.x.min(p.y).min(f64::from(W) - p.x).min(f64::from(H) - p.y) >= 1.0)
                && rim.is_some_and(|r| r >= 1.0);
            for k in 0..4 {
                a.push(f64::from(got[i + k]));
                b.push(f64::from(want[i + k]));
                mask.push(inside);
            }
        }
    }
    let interior = mask.iter().filter(|&&m| m).count() / 4;
    Score { psnr: psnr(&a, &b, &mask, 255.0), fill_mismatch: mismatch as f64 / counted.max(1) as f64, interior }
}

fn source(test: &str) -> Vec<u8> {
    let mut r = rng(test);
    let mut img = random_image(&mut r, W, H, 4, 255.0, |v| v as u8);
    for px in img.chunks_exact_mut(4) {
        px[3] = 255;
    }
    img
}

/// Checks a case on every route: interior PSNR at least `bar` dB, fill agreeing with the
/// reference on all but 0.01 % of the clear pixels (0 measured), and enough interior to mean
/// something. 8-bit fixed-point bilinear against f64 measures 66 dB on every case here; a
/// slip of 0.05 px in the chain costs several dB.
fn check(name: &str, m: &Mapping, src: &[u8], bar: f64) {
    for route in [Route::Texture, Route::Buffer, Route::Cached] {
        let s = score(m, route, src);
        eprintln!("{name} {route:?}: interior {:.1} dB over {} px, fill mismatch {:.4} %", s.psnr, s.interior, s.fill_mismatch * 100.0);
        assert!(s.interior > 2000, "{name}: only {} interior pixels", s.interior);
        assert!(s.psnr >= bar, "{name} {route:?}: interior PSNR {:.1} dB < {bar}", s.psnr);
        assert!(s.fill_mismatch <= 1e-4, "{name} {route:?}: fill differs on {:.3} %", s.fill_mismatch * 100.0);
    }
}

fn view(projection: Projection, w: u32, h: u32, hfov_deg: f64, vfov_deg: Option<f64>, ypr: [f64; 3]) -> OutView {
    let [y, p, r] = ypr.map(f64::to_radians);
    OutView { projection, width: w, height: h, hfov: hfov_deg.to_radians(), vfov: vfov_deg.map(f64::to_radians), rotation: rotation(y, p, r), intrinsics: None }
}

/// Every ideal lens through a perspective view turned on all three axes, with a circle larger
/// than the picture on one side (so that the picture's edge cuts it: fill there).
#[test]
fn ideal_lenses_through_a_turned_perspective_view() {
    let src = source("ideal_lenses");
    for (kind, fov) in [(Ideal::Equidistant, 200.0), (Ideal::Equisolid, 190.0), (Ideal::Stereographic, 200.0), (Ideal::Orthographic, 180.0)] {
        let lens = Lens::Ideal { kind, circle: Circle::new(205.3, 148.7, 170.2), fov: f64::to_radians(fov) };
        let m = Mapping { lens, view: view(Projection::Perspective, 240, 180, 100.0, None, [35.0, -20.0, 15.0]), dual: None };
        check(&format!("{} {fov}°", kind.name()), &m, &src, 60.0);
    }
}

/// Every projection, each turned a little, from an equidistant 190° lens; the cubemaps and
/// the equi-angular cubemap with their faces' shared edges in the interior measured (a seam
/// there would cost the 60 dB).
#[test]
fn every_projection() {
    let src = source("every_projection");
    let lens = Lens::Ideal { kind: Ideal::Equidistant, circle: Circle::new(200.5, 150.0, 140.0), fov: 190f64.to_radians() };
    for (p, hfov, vfov, (w, h)) in [
        (Projection::Latlong, 190.0, Some(120.0), (260, 200)),
        (Projection::Perspective, 120.0, None, (260, 200)),
        (Projection::Cylindrical, 180.0, None, (260, 200)),
        (Projection::Cylindrical, 150.0, Some(100.0), (260, 200)),
        (Projection::Stereographic, 200.0, None, (260, 200)),
        (Projection::Fisheye, 180.0, None, (260, 200)),
        (Projection::Cubemap, 360.0, None, (300, 200)),
        (Projection::Cubemap6x1, 360.0, None, (600, 100)),
        (Projection::Cubemap1x6, 360.0, None, (100, 600)),
        (Projection::CubemapSv3d, 360.0, None, (300, 200)),
        (Projection::Eac, 360.0, None, (300, 200)),
    ] {
        let m = Mapping { lens: lens.clone(), view: view(p, w, h, hfov, vfov, [10.0, 5.0, -8.0]), dual: None };
        check(&format!("{} {hfov}°", p.name()), &m, &src, 60.0);
    }
}

/// A Kannala-Brandt lens shaped like an action camera's at 1000 x 750 (made-up numbers of the
/// size OpenCV's fits give), with skew.
fn kb_action_camera(scale: f64) -> Model {
    Model::KannalaBrandt(KannalaBrandt { fx: 441.2, fy: 439.6, skew: 3.0, cx: 497.8, cy: 374.3, k: [0.0327, 0.0512, -0.0436, 0.0124] }).scaled(scale, scale)
}

/// An OCamCalib lens of a 748 x 480 camera: a made-up `ss`, and `invpol` fitted to its inverse
/// (12 terms, least squares over the picture's radii, rounded to 6 decimals, as OCamCalib
/// writes them).
fn ocam_748x480() -> Model {
    Model::Ocam(Ocam {
        ss: vec![-2.104e+02, 0.0, 2.2e-03, -4.6e-06, 1.85e-08],
        invpol: vec![
            293.451161, 148.740368, -10.923965, 28.389415, 6.693188, -0.789557, 10.596211, 1.419701, -5.389843, 0.543889,
            2.536436, 0.677487,
        ],
        xc: 240.5,
        yc: 380.25,
        c: 0.999105,
        d: -0.0375,
        e: 0.0412,
    })
}

/// OCamCalib's two polynomials are separate fits (`invpol` approximates the inverse of `ss`):
/// a pixel of the picture goes through `ss` and back through `invpol` to within 0.004 px
/// (0.0027 px measured for `ocam_748x480` inside its picture; the real calibration of the
/// fixtures, whose `invpol` is OCamCalib's own fit, 0.021 px).
#[test]
fn ocam_polynomials_agree_inside_the_picture() {
    let lens = Lens::Calibrated { theta_max: std::f64::consts::PI, model: ocam_748x480() };
    let mut worst = 0f64;
    for j in (0..480).step_by(8) {
        for i in (0..748).step_by(8) {
            let p = DVec2::new(f64::from(i) + 0.5, f64::from(j) + 0.5);
            let q = lens.project(lens.unproject(p).unwrap()).unwrap();
            worst = worst.max((q - p).length());
        }
    }
    eprintln!("OCam ss -> invpol round trip: worst {worst:.4} px");
    assert!(worst < 0.004, "worst {worst} px");
}

/// Kannala-Brandt (an action camera's lens with skew, scaled from 1000 x 750 to the 400 x 300
/// source), a folding polynomial (nothing past its fold: fill), the double sphere, OCamCalib,
/// the extended unified model (EUCM, alpha above a half: its valid region ends at 109° from
/// the axis), the unified model (UCM, from kalibr's omni numbers), lensfun's model of each
/// projection type and a Kannala-Brandt lens through each digital lens, each into a latlong
/// and a turned perspective view, on every route.
#[test]
fn calibrated_lenses() {
    let src = source("calibrated_lenses");
    let fold = Model::KannalaBrandt(KannalaBrandt { fx: 110.0, fy: 110.0, skew: 0.0, cx: 199.5, cy: 149.5, k: [-0.12, 0.0, 0.0, 0.0] });
    let ds = Model::DoubleSphere(DoubleSphere { xi: -0.18, alpha: 0.58, fu: 120.0, fv: 119.6, pu: 199.2, pv: 150.3 });
    let ocam = ocam_748x480().scaled(400.0 / 748.0, 400.0 / 748.0);
    let eucm = Model::Eucm(Eucm { alpha: 0.63, beta: 1.04, fu: 92.4, fv: 92.1, pu: 199.3, pv: 149.8 });
    let ucm = Model::Eucm(Eucm::unified(0.9, 190.0, 189.6, 200.1, 149.4));
    // lensfun's model of each projection type, a PanoTools polynomial of the size its
    // fisheyes have, the lens calibrated on a larger sensor and another aspect ratio.
    let lensfun = LensfunProjection::ALL.map(|projection| {
        let focal = if projection == LensfunProjection::Rectilinear { 12.0 } else { 4.5 };
        let m = Lensfun { projection, poly: [1.03, -0.04, 0.02, -0.01, 0.0], focal, lens_crop: 1.5, aspect: 1.5, centre: [0.01, -0.02], crop: 1.6, size: [400.0, 300.0], dx: 0.0 };
        (projection.name(), Model::Lensfun(m))
    });
    // A GoPro's digital lenses: its Kannala-Brandt lens, then each stretch into the 400 x 300
    // frame about its centre.
    let digital = Stretch::ALL.map(|stretch| {
        let lens = KannalaBrandt { fx: 78.0, fy: 77.6, skew: 0.0, cx: 199.5, cy: 149.5, k: [0.04, 0.012, -0.003, 0.0004] };
        (stretch.gyroflow_name(), Model::Digital(Digital { lens, stretch, frame: [400.0, 300.0], centre: [199.5, 149.5] }))
    });
    let all = [("kannala-brandt", kb_action_camera(0.4)), ("folding", fold), ("double sphere", ds), ("ocam", ocam), ("eucm", eucm), ("ucm", ucm)];
    let each = |(name, model): (&str, Model)| {
        let theta_max = model.theta_max();
        if name == "folding" {
            assert!((theta_max - (1.0f64 / 0.36).sqrt()).abs() < 1e-9, "fold at {theta_max}");
        }
        let lens = Lens::Calibrated { model, theta_max };
        let alpha = lens.fov();
        let own = defish::model::Intrinsics { fx: 95.0, fy: 94.2, skew: 0.8, cx: 121.3, cy: 88.6 };
        let with_k = OutView { intrinsics: Some(own), ..view(Projection::Perspective, 240, 180, 110.0, None, [5.0, -3.0, 2.0]) };
        for v in [view(Projection::Latlong, 300, 200, alpha.to_degrees().min(360.0), None, [0.0; 3]), view(Projection::Perspective, 240, 180, 110.0, None, [-25.0, 15.0, 10.0]), with_k] {
            let m = Mapping { lens: lens.clone(), view: v, dual: None };
            check(&format!("{name} {}", v.projection.name()), &m, &src, 60.0);
        }
    };
    // Two models at a time (each makes nine pipelines, which a CPU adapter compiles).
    let models: Vec<(&str, Model)> = all.into_iter().chain(lensfun).chain(digital).collect();
    let (a, b) = models.split_at(models.len() / 2);
    std::thread::scope(|s| {
        let other = s.spawn(|| b.iter().cloned().for_each(each));
        a.iter().cloned().for_each(each);
        other.join().expect("the other models pass");
    });
}

/// geometry.md §8's last rule: where the circle is cut by the picture's edge, the output beyond it is
/// the fill (transparent), not the edge pixel smeared outward.
#[test]
fn outside_the_picture_is_fill() {
    let src = source("outside_is_fill");
    // A circle much larger than the picture: most of the lat-long output has no source.
    let m = Mapping::new(Circle::new(200.0, 150.0, 400.0), 180.0, Some((200, 200))).unwrap();
    let view = View { width: W, height: H, channels: 4, data: &src };
    let got = gpu().remap(view, &m, Interp::Bilinear).unwrap();
    let centre = |c: u32, r: u32| got[((r * 200 + c) * 4 + 3) as usize];
    assert_eq!(centre(100, 100), 255, "the centre has a source");
    assert_eq!(centre(5, 100), 0, "far left is outside the picture");
    assert_eq!(centre(100, 5), 0, "the top is outside the picture");
    assert!(m.source_position(DVec2::new(5.5, 100.5)).is_some() && m.source_in(DVec2::new(5.5, 100.5), W, H).is_none());
}

/// With no view option the mapping is the paper's: an identity rotation is exact.
#[test]
fn default_view_is_the_papers() {
    let m = Mapping::new(Circle::new(200.0, 150.0, 140.0), 185.0, None).unwrap();
    assert_eq!((m.view.projection, m.view.rotation, m.view.vfov), (Projection::Latlong, DMat3::IDENTITY, None));
    assert!((m.view.hfov - 185f64.to_radians()).abs() < 1e-15);
}

use common::defish;

/// The command line: bad combinations are usage errors (exit 2) naming the option; calibration
/// files with a missing field or another aspect ratio are errors (exit 1) naming the file and
/// the field; `-v` names the lens and the view.
#[test]
fn command_line_lenses_and_views() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("in.png");
    let img = defish::synth::fisheye(400, 300, &Circle::new(200.0, 150.0, 140.0), 190.0);
    img.save(&input).unwrap();
    let out = d.join("out.png");
    let (i, o) = (input.to_str().unwrap(), out.to_str().unwrap());
    let c = "200,150,140";
    let yaml = d.join("cal.yaml");
    std::fs::write(&yaml, "%YAML:1.0\n---\nimage_width: 800\nimage_height: 600\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 90., 0., 399.5, 0., 90., 299.5, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ 0.01, -0.002, 0., 0. ]\n").unwrap();
    let no_field = d.join("nofield.yaml");
    std::fs::write(&no_field, "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 90., 0., 399.5, 0., 90., 299.5, 0., 0., 1. ]\n").unwrap();
    let other = d.join("other.yaml");
    std::fs::write(&other, std::fs::read_to_string(&yaml).unwrap().replace("image_height: 600", "image_height: 700")).unwrap();
    let (y, nf, ot) = (yaml.to_str().unwrap(), no_field.to_str().unwrap(), other.to_str().unwrap());
    for (name, args, code, needle) in [
        ("perspective at 180", vec!["correct", i, "-o", o, "--circle", c, "--projection", "perspective", "--hfov", "180"], 2, "--hfov"),
        ("orthographic past 180", vec!["correct", i, "-o", o, "--circle", c, "--lens", "orthographic", "--fov", "200"], 2, "--fov"),
        ("vfov with perspective", vec!["correct", i, "-o", o, "--circle", c, "--projection", "perspective", "--vfov", "60"], 2, "--vfov"),
        ("stereographic lens at 360", vec!["correct", i, "-o", o, "--circle", c, "--lens", "stereographic", "--fov", "360"], 2, "--fov"),
        ("calib with circle", vec!["correct", i, "-o", o, "--circle", c, "--calib", y], 2, "--circle"),
        ("camera without calib", vec!["correct", i, "-o", o, "--camera", "cam1"], 2, "--calib"),
        ("calib without a field", vec!["correct", i, "-o", o, "--calib", nf], 1, "distortion_coefficients"),
        ("calib of another aspect", vec!["correct", i, "-o", o, "--calib", ot], 1, "aspect ratio"),
        ("calib missing", vec!["correct", i, "-o", o, "--calib", "/no/such.yaml"], 1, "/no/such.yaml"),
    ] {
        let r = defish(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(code), "{name}: {err}");
        assert!(err.starts_with("error:") && err.contains(needle), "{name}: {err}");
        assert!(!out.exists(), "{name}: wrote output");
    }
    // A calibration for 800 x 600 on the 400 x 300 picture (scaled), turned perspective, -v.
    let r = defish(&["-v", "correct", i, "-o", o, "--calib", y, "--projection", "perspective", "--yaw", "20", "--size", "200x150"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("Kannala-Brandt") && err.contains("perspective view 200x150"), "{err}");
    let pic = image::open(&out).unwrap();
    assert_eq!((pic.width(), pic.height()), (200, 150));
    // The same through `stream`: raw rgb24 frames equal the still.
    let raw = image::open(&input).unwrap().to_rgb8().into_raw();
    let args = ["stream", "--size", "400x300", "--pix-fmt", "rgb24", "--calib", y, "--projection", "perspective", "--yaw", "20", "--out-size", "200x150"];
    let s = common::run(env!("CARGO_BIN_EXE_defish"), &args, &raw);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    assert_eq!(s.stdout, pic.to_rgb8().into_raw(), "the stream's frame equals the still");
}

/// `defish correct --calib` of a real photograph of `../shared/fixtures/real/` into a turned
/// perspective view, against the f64 reference of the same parsed calibration, at the
/// picture's own depth (8 or 16 bits): the PSNR over the output pixels whose source is at
/// least a pixel inside the picture. `None` where the fixtures are absent.
fn real_calibrated(photo: &str, calib: &str, hfov: f64, ypr: [f64; 3], size: (u32, u32)) -> Option<f64> {
    let dir = common::fixtures("real")?;
    let (photo, calib) = (dir.join(photo), dir.join(calib));
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out.png");
    let (p, c, o) = (photo.to_str().unwrap(), calib.to_str().unwrap(), out.to_str().unwrap());
    let (h, y, pi, r, s) = (hfov.to_string(), ypr[0].to_string(), ypr[1].to_string(), ypr[2].to_string(), format!("{}x{}", size.0, size.1));
    let run = defish(&["correct", p, "-o", o, "--calib", c, "--projection", "perspective", "--hfov", &h, "--yaw", &y, "--pitch", &pi, "--roll", &r, "--size", &s]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let src = image::open(&photo).unwrap();
    let (sw, sh) = (src.width(), src.height());
    let cal = defish::calib::load(&calib, None).unwrap();
    let lens = defish::setup::LensChoice::Calibrated { calib: cal, fov_deg: None };
    let view = defish::setup::ViewChoice { projection: Projection::Perspective, hfov_deg: Some(hfov), yaw_pitch_roll: ypr, size: Some(size), ..Default::default() };
    let m = defish::setup::mapping(&lens, &view, None, sw, sh).unwrap();
    let got = image::open(&out).unwrap();
    fn against<T: defish::raster::Channel>(got: &[T], src: &[T], (sw, sh): (u32, u32), m: &Mapping) -> (Vec<f64>, Vec<f64>) {
        let want = reference::render(View { width: sw, height: sh, channels: 1, data: src }, m, Interp::Bilinear);
        (got.iter().map(|&v| v.into()).collect(), want.into_iter().map(Into::into).collect())
    }
    let sixteen = src.color().bytes_per_pixel() / src.color().channel_count() == 2;
    let ((a, b), peak) = if sixteen {
        (against(got.to_luma16().as_raw(), src.to_luma16().as_raw(), (sw, sh), &m), 65535.0)
    } else {
        (against(got.to_luma8().as_raw(), src.to_luma8().as_raw(), (sw, sh), &m), 255.0)
    };
    let (fw, fh) = (f64::from(sw), f64::from(sh));
    let mask: Vec<bool> = (0..a.len())
        .map(|k| {
            let c = DVec2::new((k as u32 % size.0) as f64 + 0.5, (k as u32 / size.0) as f64 + 0.5);
            m.source_in(c, sw, sh).is_some_and(|s| s.x.min(s.y).min(fw - s.x).min(fh - s.y) >= 1.0)
        })
        .collect();
    let score = psnr(&a, &b, &mask, peak);
    eprintln!("{}: {score:.1} dB over {} px", photo.display(), mask.iter().filter(|&&m| m).count());
    Some(score)
}

/// The TUM VI photograph (16-bit, kalibr Kannala-Brandt): 101.9 dB measured (bar 95). (Against
/// OpenCV's cv::fisheye: `benches/opencv_fisheye.py`.)
#[test]
fn real_calibrated_photograph() {
    if let Some(score) = real_calibrated("kb_tumvi_cam0_512x512_16bit.png", "kb_tumvi_camchain-imucam-imucalib.yaml", 110.0, [-20.0, 10.0, 0.0], (400, 300)) {
        assert!(score >= 95.0, "interior PSNR {score:.1} dB");
    }
}

/// The 190° lens's chessboard (8-bit JPEG) through its OCamCalib numbers in YAML, looking
/// past 90° from the axis at one side: 73.4 dB measured (bar 68; with the affine terms d and
/// e swapped in the shader, a move of about 0.1 px at the rim, 56.0 dB).
#[test]
fn real_ocam_yaml_photograph() {
    if let Some(score) = real_calibrated("ocam190_chessboard_752x480.jpg", "ocam190_OcamCalib.yml", 150.0, [60.0, -10.0, 5.0], (480, 360)) {
        assert!(score >= 68.0, "interior PSNR {score:.1} dB");
    }
}

/// Lens profiles: `lens search hero 11` lists the HERO11 profiles (one a line, the ID first;
/// `--json` the same list); `--lens-profile ID` corrects a picture of half the profile's size
/// with exactly the bytes of `--calib` given the profile's numbers as an OpenCV file; a picture
/// of another aspect ratio takes the camera's profile of that ratio; a profile the camera
/// stretched (`digital_lens`) corrects its frame; an unknown ID is an error that says why.
#[test]
fn lens_profiles_by_id() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = defish(&["lens", "search", "hero", "11", "--json"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let list: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let list = list.as_array().unwrap();
    assert!(list.len() >= 10, "{} HERO11 profiles", list.len());
    assert!(list.iter().all(|p| p["model"].as_str().unwrap().contains("HERO11")), "{list:?}");
    let text = defish(&["lens", "search", "hero", "11"]);
    assert_eq!(String::from_utf8_lossy(&text.stdout).lines().count(), list.len());

    let db = defish::profiles::Database::shipped().unwrap();
    let p = db.get("-gopro-hero11blackmini-linear-3840x2160@50000-no-eis").unwrap();
    let [fx, skew, cx, fy, cy] = p.k;
    let [k1, k2, k3, k4] = p.d;
    let yaml = format!(
        "%YAML:1.0\n---\nimage_width: {}\nimage_height: {}\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {fx:?}, {skew:?}, {cx:?}, 0., {fy:?}, {cy:?}, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ {k1:?}, {k2:?}, {k3:?}, {k4:?} ]\n",
        p.size.0, p.size.1
    );
    let calib = d.join("hero11.yml");
    std::fs::write(&calib, yaml).unwrap();
    let input = d.join("in.png");
    defish::synth::fisheye(1920, 1080, &Circle::new(960.0, 540.0, 1000.0), 160.0).save(&input).unwrap();
    let (a, b) = (d.join("profile.png"), d.join("calib.png"));
    let view = ["--projection", "perspective", "--hfov", "100", "--size", "480x270"];
    let by_profile = defish(&[&["correct", common::p(&input), "-o", common::p(&a), "--lens-profile", &p.id][..], &view[..]].concat());
    assert!(by_profile.status.success(), "{}", common::stderr(&by_profile));
    let by_calib = defish(&[&["correct", common::p(&input), "-o", common::p(&b), "--calib", common::p(&calib)][..], &view[..]].concat());
    assert!(by_calib.status.success(), "{}", common::stderr(&by_calib));
    assert_eq!(image::open(&a).unwrap().to_rgb8(), image::open(&b).unwrap().to_rgb8(), "--lens-profile and --calib of its numbers");

    // A 4:3 picture with the 16:9 profile's ID takes the same camera's 4:3 profile (4000x3000,
    // scaled by a half), with a warning: the bytes of that profile named; a square picture,
    // of no profile's ratio, is an error naming the sizes there are.
    let four_three = d.join("in43.png");
    defish::synth::fisheye(2000, 1500, &Circle::new(1000.0, 750.0, 900.0), 160.0).save(&four_three).unwrap();
    let sibling = "-gopro-hero11blackmini-linear-4000x3000@50000-no-eis";
    let (c, e) = (d.join("by169.png"), d.join("by43.png"));
    let by_169 = defish(&[&["correct", common::p(&four_three), "-o", common::p(&c), "--lens-profile", &p.id][..], &view[..]].concat());
    assert!(by_169.status.success() && common::stderr(&by_169).contains("takes the same camera's calibration at 4000x3000"), "{}", common::stderr(&by_169));
    assert!(defish(&[&["correct", common::p(&four_three), "-o", common::p(&e), "--lens-profile", sibling][..], &view[..]].concat()).status.success());
    assert_eq!(image::open(&c).unwrap().to_rgb8(), image::open(&e).unwrap().to_rgb8(), "the 4:3 sibling, as if named");
    let square = d.join("square.png");
    defish::synth::fisheye(600, 600, &Circle::new(300.0, 300.0, 290.0), 160.0).save(&square).unwrap();
    let none = defish(&["correct", common::p(&square), "-o", common::p(&d.join("x.png")), "--lens-profile", &p.id]);
    assert_eq!(none.status.code(), Some(1));
    assert!(common::stderr(&none).contains(&format!("error: lens profile '{}': calibrated at 3840x2160, 4000x3000, none of them the aspect ratio of the 600x600 picture", p.id)), "{}", common::stderr(&none));

    // A SuperView setting (the camera's digital lens) corrects its frame, and differs from the
    // Wide mode's profile at the same size.
    let (sv, wide) = (d.join("sv.png"), d.join("wide.png"));
    for (id, out) in [("gopro-hero10black-super-1920x1080@29970-no-eis", &sv), ("gopro-hero10black-wide-1920x1080@29970-no-eis", &wide)] {
        let o = defish(&[&["correct", common::p(&input), "-o", common::p(out), "--lens-profile", id][..], &view[..]].concat());
        assert!(o.status.success(), "{id}: {}", common::stderr(&o));
    }
    assert_ne!(image::open(&sv).unwrap().to_rgb8(), image::open(&wide).unwrap().to_rgb8());
    let e = defish(&["correct", common::p(&input), "-o", common::p(&d.join("x.png")), "--lens-profile", "no-such-camera"]);
    assert_eq!(e.status.code(), Some(1));
    assert!(common::stderr(&e).contains("no lens profile 'no-such-camera'") && common::stderr(&e).contains("lens search"), "{}", common::stderr(&e));
    assert!(!d.join("x.png").exists());
}

/// `--lens-profile auto` on an action camera's still, from Gyroflow's profiles: a calibration's
/// settings at other frame rates are one lens (the HERO6 Black's wide at 1280x720: two IDs,
/// one calibration, its 4K one scaled; its SuperView settings at that size, video modes
/// through a digital lens and a crop, are not a still's), taken with the bytes of an ID of it
/// named; where the
/// camera has several lens modes at the size (the HERO10 Black at 1920x1080: 11
/// calibrations), an error names one ID of each with its mode; where it has none at the size,
/// the error names the sizes it has.
#[test]
fn auto_takes_a_gopro_calibration_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let still = |name: &str, model: &str, w: u32, h: u32| {
        use image::ImageEncoder;
        let path = d.join(name);
        let img = defish::synth::fisheye(w, h, &Circle::new(f64::from(w) / 2.0, f64::from(h) / 2.0, f64::from(w) / 2.0), 160.0);
        let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(std::fs::File::create(&path).unwrap(), 92);
        enc.set_exif_metadata(common::exif_block("GoPro", model, "", 3.0)).unwrap();
        img.write_with_encoder(enc).unwrap();
        path
    };
    let hero6 = still("hero6.jpg", "HERO6 Black", 1280, 720);
    let view = ["--projection", "perspective", "--hfov", "100", "--size", "320x240"];
    let (a, b) = (d.join("auto.png"), d.join("named.png"));
    let auto = defish(&[&["correct", common::p(&hero6), "-o", common::p(&a), "--lens-profile", "auto", "-v"][..], &view[..]].concat());
    assert!(auto.status.success(), "{}", common::stderr(&auto));
    assert!(common::stderr(&auto).contains("lens: lens profile 'gopro-hero6black-wide-1280x720@"), "{}", common::stderr(&auto));
    let named = defish(&[&["correct", common::p(&hero6), "-o", common::p(&b), "--lens-profile", "gopro-hero6black-wide-1280x720@59940-no-eis"][..], &view[..]].concat());
    assert!(named.status.success(), "{}", common::stderr(&named));
    assert_eq!(image::open(&a).unwrap().to_rgb8(), image::open(&b).unwrap().to_rgb8(), "auto and an ID of the calibration named");

    let hero10 = still("hero10.jpg", "HERO10 Black", 1920, 1080);
    let e = defish(&["correct", common::p(&hero10), "-o", common::p(&d.join("x.png")), "--lens-profile", "auto"]);
    assert_eq!(e.status.code(), Some(1));
    let said = common::stderr(&e);
    assert!(said.contains("11 calibrations of GoPro HERO10 Black at 1920x1080") && said.contains("gopro-hero10black-linear-1920x1080@23976-no-eis (Linear), "), "{said}");
    // A still of no calibrated size (a photo mode) is not guessed at: the sizes there are named.
    let photo = still("photo.jpg", "HERO6 Black", 1000, 750);
    let e = defish(&["correct", common::p(&photo), "-o", common::p(&d.join("x.png")), "--lens-profile", "auto"]);
    assert_eq!(e.status.code(), Some(1));
    let said = common::stderr(&e);
    assert!(said.contains("profiles of GoPro HERO6 Black are at 1280x720, 1920x1080, 1920x1440, 2704x1520, 2704x2028, 3840x2160, 4000x3000, none at the 1000x750"), "{said}");
    assert!(!d.join("x.png").exists());
}

/// The shipped table is the database it was packed from: `--lens-db` of the checkout
/// (../shared/lens-profiles/gyroflow, where present) reads the same 12302 profiles and
/// compatible settings, field for field, as assets/lens-profiles/pack.py wrote them.
#[test]
fn the_shipped_profiles_are_the_checkouts() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/lens-profiles/gyroflow");
    if !dir.is_dir() {
        eprintln!("skipped: {} is absent (the checkout the table was packed from)", dir.display());
        return;
    }
    let shipped = defish::profiles::Database::shipped().unwrap();
    let read = defish::profiles::Database::from_dir(&dir).unwrap();
    assert_eq!((shipped.profiles.len(), read.profiles.len()), (12302, 12302));
    let by_id: std::collections::HashMap<&str, &defish::profiles::Profile> = read.profiles.iter().map(|p| (p.id.as_str(), p)).collect();
    for p in &shipped.profiles {
        assert_eq!(Some(&p), by_id.get(p.id.as_str()), "{}", p.id);
    }
}

/// A profiled action camera at its full 3840x2160 (the GoPro HERO11 Black Mini's linear
/// profile), the perspective view that keeps its camera matrix: `defish map`'s positions are the
/// f64 chain's within 0.0015 px everywhere and 0.0007 px in the central quarter (measured 0.0007
/// and 0.00047; with the driver's atan2 for the polar angle lavapipe gave 0.0124 and 0.0039).
#[test]
fn a_profiled_lens_maps_to_a_thousandth_of_a_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let tif = dir.path().join("map.tif");
    let id = "-gopro-hero11blackmini-linear-3840x2160@50000-no-eis";
    let out = defish(&["map", "-o", common::p(&tif), "--source-size", "3840x2160", "--lens-profile", id, "--projection", "perspective"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let map = image::open(&tif).unwrap().into_rgb32f();
    let calib = defish::profiles::Database::shipped().unwrap().get(id).unwrap().calibration().unwrap();
    let lens = defish::setup::LensChoice::Calibrated { calib, fov_deg: None };
    let view = defish::setup::ViewChoice { projection: Projection::Perspective, ..Default::default() };
    let mapping = defish::setup::mapping(&lens, &view, None, 3840, 2160).unwrap();
    assert_eq!(map.dimensions(), (3840, 2160));
    let (mut worst, mut central) = (0f64, 0f64);
    for (c, k, px) in map.enumerate_pixels().filter(|(c, k, _)| c % 3 == 0 && k % 3 == 0) {
        let at = DVec2::new(f64::from(c) + 0.5, f64::from(k) + 0.5);
        let (Some(t), true) = (mapping.source_in(at, 3840, 2160), px[2] == 1.0) else { continue };
        let s = DVec2::new(f64::from(px[0]) * 3840.0, (1.0 - f64::from(px[1])) * 2160.0);
        let e = (t - s).length();
        worst = worst.max(e);
        if (960..2880).contains(&c) && (540..1620).contains(&k) {
            central = central.max(e);
        }
    }
    eprintln!("profiled lens map: worst {worst:.5} px, central quarter {central:.5} px");
    assert!(worst < 0.0015 && central < 0.0007, "worst {worst} px, central {central} px");
}

/// lensfun's lenses: `lens search` lists a lens calibrated on three sensors once a sensor;
/// `--lens-profile NAME` with --focal and --crop-factor, and `--lens-profile auto` reading the
/// same from a JPEG's EXIF (Make, Model: the camera's crop factor in lensfun; LensModel as
/// the camera writes it; FocalLength), give the same bytes; what a lens needs and the EXIF
/// does not say is an error naming the option; EXIF naming no lens is an error naming what
/// it read, and writes nothing.
#[test]
fn lensfun_lenses_by_name_and_by_exif() {
    if !common::lensfun_installed() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = defish(&["lens", "search", "sigma", "8mm", "circular", "--json"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let list: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let crops: Vec<f64> = list.as_array().unwrap().iter().filter(|l| l["source"] == "lensfun").map(|l| l["crop_factor"].as_f64().unwrap()).collect();
    assert_eq!(crops, [1.523, 1.62, 1.0], "{list}");

    let img = defish::synth::fisheye(900, 600, &Circle::new(450.0, 300.0, 300.0), 180.0);
    let jpeg = |name: &str, exif: Vec<u8>| {
        use image::ImageEncoder;
        let path = d.join(name);
        let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(std::fs::File::create(&path).unwrap(), 92);
        enc.set_exif_metadata(exif).unwrap();
        img.write_with_encoder(enc).unwrap();
        path
    };
    let canon = jpeg("canon.jpg", common::exif_block("Canon", "Canon EOS 5D Mark III", "EF8-15mm f/4L FISHEYE USM", 11.0));
    let view = ["--projection", "perspective", "--size", "300x200"];
    // `picture` by `--lens-profile auto` and by the lens named with `named` options: the same
    // bytes; what -v said of auto's lens.
    let auto_and_named = |picture: &std::path::Path, named: &[&str]| {
        let (a, b) = (d.join("named.png"), d.join("auto.png"));
        let by_name = defish(&[&["correct", common::p(picture), "-o", common::p(&a), "--lens-profile"][..], named, &view[..]].concat());
        assert!(by_name.status.success(), "{}", common::stderr(&by_name));
        let auto = defish(&[&["correct", common::p(picture), "-o", common::p(&b), "--lens-profile", "auto", "-v"][..], &view[..]].concat());
        assert!(auto.status.success(), "{}", common::stderr(&auto));
        assert_eq!(image::open(&a).unwrap().to_rgba8(), image::open(&b).unwrap().to_rgba8(), "auto and the lens named: {named:?}");
        common::stderr(&auto)
    };
    let lens = "Canon EF 8-15mm f/4L Fisheye USM";
    let said = auto_and_named(&canon, &[lens, "--focal", "11", "--crop-factor", "1"]);
    assert!(said.contains(&format!("lens: lensfun lens '{lens}'")) && said.contains("at 11 mm, crop factor 1 (camera Canon Canon EOS 5D Mark III"), "{said}");

    // A zoom without its focal length, a lens of three sensors without the camera's.
    let e = defish(&["correct", common::p(&canon), "-o", common::p(&d.join("x.png")), "--lens-profile", lens]);
    assert_eq!(e.status.code(), Some(2));
    assert!(common::stderr(&e).contains("--focal MM") && common::stderr(&e).contains("8, 10, 12, 14, 15 mm"), "{}", common::stderr(&e));
    let e = defish(&["correct", common::p(&canon), "-o", common::p(&d.join("x.png")), "--lens-profile", "Sigma 8mm f/3.5 EX DG Circular"]);
    assert_eq!(e.status.code(), Some(1));
    assert!(common::stderr(&e).contains("crop factor 1.523, 1.62, 1: give the camera's with --crop-factor"), "{}", common::stderr(&e));
    // A fixed-lens camera names no lens: its own is the one lens on its mount, as lensfun finds
    // it (`benches/lensfun_lensfunpy.py` compares the rule with lensfun's on every camera); an
    // interchangeable-lens camera naming none has no such lens.
    let drone = jpeg("drone.jpg", common::exif_block("DJI", "FC6310", "", 8.8));
    let fixed = "FC6310 & compatibles";
    let said = auto_and_named(&drone, &[fixed, "--crop-factor", "2.73"]);
    assert!(said.contains(&format!("lens: lensfun lens '{fixed}'")) && said.contains("chosen by the only lens on the mount 'djiFC6310' of camera DJI FC6310"), "{said}");
    let body = jpeg("body.jpg", common::exif_block("Canon", "Canon EOS 5D Mark III", "", 11.0));
    let e = defish(&["correct", common::p(&body), "-o", common::p(&d.join("x.png")), "--lens-profile", "auto"]);
    assert_eq!(e.status.code(), Some(1));
    assert!(common::stderr(&e).contains("no lens profile matches the EXIF") && common::stderr(&e).contains("LensModel ''"), "{}", common::stderr(&e));
    let other = jpeg("other.jpg", common::exif_block("Acme", "Acme Cam 1", "Acme 3mm Wonder", 3.0));
    let e = defish(&["correct", common::p(&other), "-o", common::p(&d.join("x.png")), "--lens-profile", "auto"]);
    assert_eq!(e.status.code(), Some(1));
    assert!(common::stderr(&e).contains("Make 'Acme', Model 'Acme Cam 1', LensModel 'Acme 3mm Wonder', FocalLength 3 mm"), "{}", common::stderr(&e));
    assert!(!d.join("x.png").exists());
}

/// `--fit`: `valid` is the largest perspective view of a strongly distorted action camera
/// (Kannala-Brandt, 400 x 300) with a source at every output pixel, `all` the smallest whose
/// output holds every point of the picture's border; 1 % wider (`valid`) or narrower (`all`)
/// breaks that. A circular fisheye's `valid` view stays inside its field. The view off the
/// perspective projection or with --hfov is a usage error.
#[test]
fn fit_valid_and_all() {
    use defish::setup::{Fit, LensChoice, ViewChoice};
    let calib = defish::calib::Calibration { origin: defish::calib::Origin::File("kb".into()), format: "test", model: kb_action_camera(0.4), size: Some((400, 300)), others: Vec::new() };
    let lens = LensChoice::Calibrated { calib, fov_deg: None };
    let (w, h) = (400u32, 300u32);
    let view = |fit, scale: f64| {
        let m = defish::setup::mapping(&lens, &ViewChoice { projection: Projection::Perspective, fit: Some(fit), ..Default::default() }, None, w, h).unwrap();
        let mut m = m;
        let k = m.view.intrinsics.as_mut().unwrap();
        k.fx *= scale;
        k.fy *= scale;
        m
    };
    let every_pixel_sourced = |m: &Mapping| (0..h).step_by(2).all(|r| (0..w).step_by(2).all(|c| m.source_in(DVec2::new(f64::from(c) + 0.5, f64::from(r) + 0.5), w, h).is_some()) && (0..h).all(|r| [0, w - 1].iter().all(|&c| m.source_in(DVec2::new(f64::from(c) + 0.5, f64::from(r) + 0.5), w, h).is_some())));
    assert!(every_pixel_sourced(&view(Fit::Valid, 1.0)), "valid: every pixel has a source");
    assert!(!every_pixel_sourced(&view(Fit::Valid, 0.99)), "valid 1 % wider: some pixel has none");
    // Every border point of the picture lands inside the output.
    let border_inside = |m: &Mapping| {
        let k = m.view.intrinsics.unwrap();
        (0..=200).all(|i| {
            let t = f64::from(i) / 200.0;
            [DVec2::new(0.5 + t * 399.0, 0.5), DVec2::new(0.5 + t * 399.0, 299.5), DVec2::new(0.5, 0.5 + t * 299.0), DVec2::new(399.5, 0.5 + t * 299.0)].iter().all(|&p| {
                let d = m.lens.unproject(p).unwrap();
                let (x, y) = (k.cx + k.fx * d.x / d.z, k.cy - k.fy * d.y / d.z);
                x >= 0.0 && x <= f64::from(w) && y >= 0.0 && y <= f64::from(h)
            })
        })
    };
    assert!(border_inside(&view(Fit::All, 1.0)), "all: the whole border is in the view");
    assert!(!border_inside(&view(Fit::All, 1.01)), "all 1 % narrower: some of it is not");
    let (fv, fa) = (view(Fit::Valid, 1.0).view.intrinsics.unwrap().fx, view(Fit::All, 1.0).view.intrinsics.unwrap().fx);
    eprintln!("fit: valid f {fv:.2} px, all f {fa:.2} px");
    assert!(fv > 1.2 * fa, "this lens's corners bend far: valid {fv} against all {fa}");

    // A 150° circular fisheye inside its picture: the valid view is inside the circle (its
    // corners on it); a 180° field reaches the view's horizon, and no view holds all of it.
    let circle = |fov_deg: f64, fit| {
        let lens = LensChoice::Ideal { kind: defish::model::Ideal::Equidistant, fov_deg };
        defish::setup::mapping(&lens, &ViewChoice { projection: Projection::Perspective, fit: Some(fit), ..Default::default() }, Some(Circle::new(200.0, 150.0, 140.0)), w, h)
    };
    let m = circle(150.0, Fit::Valid).unwrap();
    let f = m.view.intrinsics.unwrap().fx;
    assert!((f - 250.0 / 75f64.to_radians().tan()).abs() < 0.05, "the corners on the field's edge: f {f}");
    assert!(every_pixel_sourced(&m));
    for fov in [180.0, 200.0] {
        assert!(circle(fov, Fit::Valid).is_err() && circle(fov, Fit::All).is_err(), "{fov}");
    }

    let dir = tempfile::tempdir().unwrap();
    let tif = dir.path().join("m.tif");
    for bad in [&["--fit", "valid"][..], &["--projection", "perspective", "--hfov", "90", "--fit", "all"][..]] {
        let out = defish(&[&["map", "-o", common::p(&tif), "--source-size", "400x300"][..], bad].concat());
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {}", common::stderr(&out));
        assert!(common::stderr(&out).contains("--fit") || common::stderr(&out).contains("--hfov"), "{}", common::stderr(&out));
    }
}

/// The cube layouts and the equi-angular cubemap against ffmpeg's v360 (`fisheye` in,
/// `c3x2`, `c6x1`, `c1x6`, `c3x2` with the up and down faces turned (Spherical Video V2's
/// layout: `out_frot=002200`), `eac` out, bilinear) on the same 190° fisheye of a smooth scene:
/// where both have a picture, away from the lens's rim, 54.5 dB measured (the bar 53); and the
/// same pixels have a picture in both (v360's pixel centres sit half a pixel from ours, which a smooth
/// scene barely shows).
#[test]
fn cubemaps_agree_with_ffmpeg_v360() {
    let Some(ff) = common::ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let smooth = |v: glam::DVec3| {
        let v = v.normalize();
        glam::DVec3::new(0.5 + 0.3 * (2.0 * v.x + v.y).sin(), 0.5 + 0.3 * (1.5 * v.y - v.z).cos(), 0.5 + 0.25 * (v.x * v.z * 3.0).sin())
    };
    let circle = Circle::new(300.0, 300.0, 300.0);
    let input = d.join("in.png");
    defish::synth::render(600, 600, &circle, 190.0, &smooth, glam::DVec3::ZERO).save(&input).unwrap();
    for (v360, ours, (w, h)) in [("c3x2", &["cubemap"][..], (600, 400)), ("c6x1", &["cubemap", "--cube-layout", "6x1"][..], (1200, 200)), ("c1x6", &["cubemap", "--cube-layout", "1x6"][..], (200, 1200)), ("c3x2:out_frot=002200", &["cubemap", "--cube-layout", "3x2-sv3d"][..], (600, 400)), ("eac", &["eac"][..], (600, 400))] {
        let theirs = d.join(format!("{}-v360.png", v360.replace(':', "-")));
        let filter = format!("v360=fisheye:{v360}:ih_fov=190:iv_fov=190:w={w}:h={h}:interp=linear");
        let o = common::run(ff, &["-v", "error", "-y", "-i", common::p(&input), "-vf", &filter, common::p(&theirs)], &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mine = d.join(format!("{}.png", v360.replace(':', "-")));
        let size = format!("{w}x{h}");
        let o = defish(&[&["correct", common::p(&input), "-o", common::p(&mine), "--circle", "300,300,300", "--fov", "190", "--size", &size, "--projection"][..], ours].concat());
        assert!(o.status.success(), "{}", common::stderr(&o));
        let (a, b) = (image::open(&theirs).unwrap().to_rgb8(), image::open(&mine).unwrap().to_rgb8());
        assert_eq!(a.dimensions(), b.dimensions());
        // Where the view looks within 93° of the lens's axis (its rim at 95°).
        let choice = defish::setup::ViewChoice { projection: ours_projection(ours), size: Some((w, h)), ..Default::default() };
        let lens = defish::setup::LensChoice::Ideal { kind: Ideal::Equidistant, fov_deg: 190.0 };
        let m = defish::setup::mapping(&lens, &choice, Some(circle), 600, 600).unwrap();
        let (mut x, mut y, mut mask, mut lit_differs, mut counted) = (Vec::new(), Vec::new(), Vec::new(), 0, 0);
        for (c, r, pa) in a.enumerate_pixels() {
            let pb = b.get_pixel(c, r);
            let dir = m.view.direction(DVec2::new(f64::from(c) + 0.5, f64::from(r) + 0.5)).unwrap();
            let theta = dir.truncate().length().atan2(dir.z).to_degrees();
            let inside = theta < 93.0;
            if !(93.0..=97.0).contains(&theta) {
                counted += 1;
                lit_differs += usize::from((pa.0.iter().map(|&v| u32::from(v)).sum::<u32>() > 0) != (pb.0.iter().map(|&v| u32::from(v)).sum::<u32>() > 0));
            }
            for k in 0..3 {
                x.push(f64::from(pa[k]));
                y.push(f64::from(pb[k]));
                mask.push(inside);
            }
        }
        let score = psnr(&x, &y, &mask, 255.0);
        eprintln!("{v360}: {score:.2} dB against ffmpeg's v360 over {} px; picture or none differs on {lit_differs} of {counted} px", mask.iter().filter(|&&m| m).count() / 3);
        assert!(score >= 53.0, "{v360}: {score:.2} dB");
        assert_eq!(lit_differs, 0, "{v360}: of {counted}");
    }
}

fn ours_projection(args: &[&str]) -> Projection {
    match args {
        ["eac"] => Projection::Eac,
        [_, _, "6x1"] => Projection::Cubemap6x1,
        [_, _, "1x6"] => Projection::Cubemap1x6,
        [_, _, "3x2-sv3d"] => Projection::CubemapSv3d,
        _ => Projection::Cubemap,
    }
}
