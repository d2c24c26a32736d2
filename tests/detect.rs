//! Circle detection (geometry.md §5) on fisheye pictures drawn through the forward model with a known
//! circle: exact where the input is exact, statistical (several seeds, a bound on the worst)
//! where noise is involved, and a refusal where there is no circle.

mod common;

use defish::detect::{detect, Detection, NoCircle};
use defish::model::Circle;
use defish::synth;
use glam::{DVec2, DVec3};
use image::{DynamicImage, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn err(d: &Detection, truth: &Circle) -> (f64, f64) {
    let c = d.circle;
    ((c.cx - truth.cx).hypot(c.cy - truth.cy), (c.radius - truth.radius).abs())
}

/// Like [`check`], but gives the failure as a message, so that a test can report every seed;
/// and the rim points must agree at least `min_confidence` of the time.
fn try_check(name: &str, img: &DynamicImage, truth: &Circle, centre_tol: f64, radius_tol: f64, min_confidence: f64) -> Result<(f64, f64), String> {
    try_found(name, &detect(img), truth, centre_tol, radius_tol, min_confidence)
}

/// [`try_check`] of a detection already made.
fn try_found(name: &str, found: &Result<Detection, NoCircle>, truth: &Circle, centre_tol: f64, radius_tol: f64, min_confidence: f64) -> Result<(f64, f64), String> {
    let d = found.as_ref().map_err(|e| format!("{name}: true {truth:?}: no circle found: {e}"))?;
    let (ec, er) = err(d, truth);
    eprintln!("{name}: centre off {ec:.3}, radius off {er:.3}, confidence {:.2}", d.confidence);
    if ec <= centre_tol && er <= radius_tol && d.confidence >= min_confidence {
        Ok((ec, er))
    } else {
        Err(format!(
            "{name}: found {:?} (confidence {:.2}), true {truth:?}: centre off {ec:.3} px, radius off {er:.3} px",
            d.circle, d.confidence
        ))
    }
}

/// Panics with every failure of `results`.
fn all_pass(results: Vec<Result<(f64, f64), String>>) {
    let failed: Vec<String> = results.into_iter().filter_map(Result::err).collect();
    assert!(failed.is_empty(), "{} failed:\n{}", failed.len(), failed.join("\n"));
}

fn check(name: &str, img: &DynamicImage, truth: &Circle, centre_tol: f64, radius_tol: f64) -> (f64, f64) {
    let d = detect(img).unwrap_or_else(|e| panic!("{name}: no circle found: {e}"));
    let (ec, er) = err(&d, truth);
    eprintln!("{name}: centre off {ec:.3}, radius off {er:.3}, confidence {:.2}", d.confidence);
    assert!(
        ec <= centre_tol && er <= radius_tol,
        "{name}: found {:?} (confidence {:.2}), true {truth:?}: centre off {ec:.3} px, radius off {er:.3} px",
        d.circle, d.confidence
    );
    (ec, er)
}

fn rngs(n: u64) -> impl Iterator<Item = ChaCha8Rng> {
    (0..n).map(|s| ChaCha8Rng::seed_from_u64(0xdef1_5000 + s))
}

/// A random off-centre circle on a non-square canvas, wholly inside it.
fn random_circle(rng: &mut impl Rng, w: u32, h: u32) -> Circle {
    let r = rng.random_range(0.3..0.45) * f64::from(w.min(h));
    let cx = rng.random_range(r + 3.0..f64::from(w) - r - 3.0);
    let cy = rng.random_range(r + 3.0..f64::from(h) - r - 3.0);
    Circle::new(cx, cy, r)
}

/// An ideal disc drawn pixel by pixel (a pixel is white when its centre is inside) gives the
/// centre and radius to ±0.5 px.
#[test]
fn exact_disc() {
    for mut rng in rngs(6) {
        let (w, h) = (rng.random_range(300..700), rng.random_range(260..500));
        let c = random_circle(&mut rng, w, h);
        let img = RgbImage::from_fn(w, h, |i, j| {
            let d = (f64::from(i) + 0.5 - c.cx).hypot(f64::from(j) + 0.5 - c.cy);
            image::Rgb(if d <= c.radius { [255; 3] } else { [0; 3] })
        });
        check("exact disc", &img.into(), &c, 0.5, 0.5);
    }
}

/// A full fisheye picture on black, off-centre on a non-square canvas: within 0.5 px.
#[test]
fn full_circle_on_black() {
    for mut rng in rngs(4) {
        let (w, h) = (rng.random_range(400..720), rng.random_range(300..480));
        let c = random_circle(&mut rng, w, h);
        let img = synth::fisheye(w, h, &c, rng.random_range(160.0..220.0));
        check("full circle", &img.into(), &c, 0.5, 0.5);
    }
}

fn add_noise(img: &mut RgbImage, rng: &mut impl Rng, sigma: f64) {
    synth::add_noise(img, sigma, rng.random());
}

fn jpeg_round_trip(img: &RgbImage, quality: u8) -> DynamicImage {
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality).encode_image(img).unwrap();
    image::load_from_memory(&bytes).unwrap()
}

/// Sensor noise (σ = 8/255) and JPEG artefacts: within 1 px on every seed.
#[test]
fn noise_and_jpeg() {
    let mut results = Vec::new();
    let mut worst = (0f64, 0f64);
    for mut rng in rngs(6) {
        let (w, h) = (rng.random_range(400..720), rng.random_range(300..480));
        let c = random_circle(&mut rng, w, h);
        let mut img = synth::fisheye(w, h, &c, 185.0);
        add_noise(&mut img, &mut rng, 8.0 / 255.0);
        let j = jpeg_round_trip(&img, 80);
        let r = try_check("noise+jpeg", &j, &c, 1.0, 1.0, 0.0);
        if let Ok((ec, er)) = r {
            worst = (worst.0.max(ec), worst.1.max(er));
        }
        results.push(r);
    }
    eprintln!("noise+jpeg: worst centre {:.3} px, radius {:.3} px", worst.0, worst.1);
    all_pass(results);
}

/// Strong vignetting, the rim at 30 % of the centre's brightness: within 1.5 px.
#[test]
fn vignetting() {
    for mut rng in rngs(4) {
        let (w, h) = (rng.random_range(400..720), rng.random_range(300..480));
        let c = random_circle(&mut rng, w, h);
        let mut img = synth::fisheye(w, h, &c, 180.0);
        synth::vignette(&mut img, &c, 0.7);
        add_noise(&mut img, &mut rng, 2.0 / 255.0);
        check("vignetting", &img.into(), &c, 1.5, 1.5);
    }
}

/// A sky blown out all round the rim (a camera pointed up on a bright day) over a noisy black
/// surround: the clipped band inside the circle has no texture and the surround's noise some,
/// which is no sign of a scene beyond the circle. Within 0.1 px (measured 0.001-0.013), never
/// refused (as all four were while clipped samples counted as texture).
#[test]
fn blown_out_sky_at_the_rim() {
    let mut results = Vec::new();
    for mut rng in rngs(4) {
        let (w, h) = (rng.random_range(400..720), rng.random_range(300..480));
        let c = random_circle(&mut rng, w, h);
        let fov = 190f64.to_radians();
        let sky = |d: DVec3| if d.z < 0.35 { DVec3::ONE } else { synth::scene(d) };
        let mut img = synth::render(w, h, &c, 190.0, &sky, DVec3::ZERO);
        add_noise(&mut img, &mut rng, 4.0 / 255.0);
        // The sensor clips after its noise: the sky's pixels are flat white.
        for (x, y, p) in img.enumerate_pixels_mut() {
            let q = DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
            if (q - DVec2::new(c.cx, c.cy)).length() < c.radius - 1.0 && synth::equidistant_direction(&c, fov, q).z < 0.35 {
                *p = image::Rgb([255; 3]);
            }
        }
        results.push(try_check("blown-out sky", &img.into(), &c, 0.1, 0.1, 0.5));
    }
    all_pass(results);
}

/// Dark content touching the rim (a black floor filling the lower part of the circle):
/// within 2 px, resting on the rim that is visible.
#[test]
fn dark_floor_at_the_rim() {
    for mut rng in rngs(4) {
        let (w, h) = (rng.random_range(400..720), rng.random_range(300..480));
        let c = random_circle(&mut rng, w, h);
        let mut img = synth::render(w, h, &c, 180.0, &synth::dark_floor_scene, DVec3::ZERO);
        add_noise(&mut img, &mut rng, 3.0 / 255.0);
        check("dark floor", &img.into(), &c, 2.0, 2.0);
    }
}

/// A circle clipped by the frame at top and bottom, and at all four sides: centre within
/// 1 px, radius within 1 %.
#[test]
fn clipped_by_the_frame() {
    for mut rng in rngs(4) {
        // Top and bottom.
        let (w, h) = (rng.random_range(640..760), rng.random_range(380..460));
        let r = f64::from(h) * rng.random_range(0.58..0.66);
        let c = Circle::new(f64::from(w) / 2.0 + rng.random_range(-20.0..20.0), f64::from(h) / 2.0 + rng.random_range(-8.0..8.0), r);
        let img = synth::fisheye(w, h, &c, 190.0);
        check("clipped top+bottom", &img.into(), &c, 1.0, 0.01 * r);
        // All four sides, corners still outside.
        let (w, h) = (rng.random_range(500..560), rng.random_range(440..480));
        let r = f64::from(w) * rng.random_range(0.53..0.58);
        let c = Circle::new(f64::from(w) / 2.0 + rng.random_range(-5.0..5.0), f64::from(h) / 2.0 + rng.random_range(-5.0..5.0), r);
        let img = synth::fisheye(w, h, &c, 190.0);
        check("clipped four sides", &img.into(), &c, 1.0, 0.01 * r);
    }
}

/// A white or bright surround instead of black: within 1 px.
#[test]
fn bright_surround() {
    for (mut rng, level) in rngs(4).zip([1.0, 0.92, 1.0, 0.85]) {
        let (w, h) = (rng.random_range(400..720), rng.random_range(300..480));
        let c = random_circle(&mut rng, w, h);
        let mut img = synth::render(w, h, &c, 180.0, &synth::scene, DVec3::splat(level));
        add_noise(&mut img, &mut rng, 2.0 / 255.0);
        check("bright surround", &img.into(), &c, 1.0, 1.0);
    }
}

/// A white surround beyond the camera's own black one (a print, a page the picture was laid
/// on): the camera's dark band (black to a grey of 0.2, as one of the real cameras writes it)
/// 2-8 % of the radius wide between the picture and the white. The circle
/// is the picture's edge within 0.1 px (measured 0.006-0.046), and the white's edge is the
/// housing within 0.1 px (measured 0.001-0.013).
/// (Without the black surround's second look the white's edge was taken for the circle, at a
/// confidence of 1.)
#[test]
fn white_beyond_a_dark_surround() {
    let mut results = Vec::new();
    for (mut rng, (level, dark)) in rngs(4).zip([(1.0, 0.0), (0.92, 0.2), (0.96, 0.08), (0.85, 0.12)]) {
        let (w, h) = (rng.random_range(500..720), rng.random_range(380..480));
        let c = random_circle(&mut rng, w, h);
        let band = c.radius * rng.random_range(1.02..1.08);
        let mut img = synth::render(w, h, &c, 185.0, &synth::scene, DVec3::splat(dark));
        let white = (level * 255.0) as u8;
        for (x, y, p) in img.enumerate_pixels_mut() {
            if (f64::from(x) + 0.5 - c.cx).hypot(f64::from(y) + 0.5 - c.cy) > band {
                *p = image::Rgb([white; 3]);
            }
        }
        let found = detect(&noisy_jpeg(img, &mut rng, 2.0, 92));
        results.push(try_found("white beyond a dark surround", &found, &c, 0.1, 0.1, 0.5).and_then(|e| match found.as_ref().unwrap().housing {
            Some(h) if (h.radius - band).abs() < 0.1 => {
                eprintln!("  the housing {:.3} px off the white's edge", (h.radius - band).abs());
                Ok(e)
            }
            other => Err(format!("the white's edge r {band:.1} is not the housing: {other:?}")),
        }));
    }
    all_pass(results);
}

/// Bright specks and a burnt-in timestamp outside the circle: within 1 px.
#[test]
fn specks_and_timestamp() {
    for mut rng in rngs(4) {
        let (w, h) = (rng.random_range(560..720), rng.random_range(360..480));
        let r = f64::from(h) * 0.4;
        let c = Circle::new(f64::from(w) * 0.42, f64::from(h) * 0.47, r);
        let mut img = synth::fisheye(w, h, &c, 180.0);
        let outside = |x: f64, y: f64| (x - c.cx).hypot(y - c.cy) > c.radius + 4.0;
        for _ in 0..60 {
            let (x, y) = (rng.random_range(0..w - 3), rng.random_range(0..h - 3));
            if outside(f64::from(x), f64::from(y)) && outside(f64::from(x + 2), f64::from(y + 2)) {
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    img.put_pixel(x + dx, y + dy, image::Rgb([255, 255, 240]));
                }
            }
        }
        // A timestamp: eight blocky orange digits near the bottom-right corner.
        let (x0, y0) = (w - 150, h - 30);
        for k in 0..8u32 {
            for (dx, dy) in [(0, 0), (1, 0), (2, 0), (0, 1), (2, 1), (0, 2), (1, 2), (2, 2), (0, 3), (2, 3), (0, 4), (1, 4), (2, 4)] {
                if (k + dx + dy) % 3 == 0 && dx == 1 {
                    continue;
                }
                for yy in 0..3 {
                    for xx in 0..3 {
                        img.put_pixel(x0 + k * 16 + dx * 3 + xx, y0 + dy * 3 + yy, image::Rgb([255, 160, 40]));
                    }
                }
            }
        }
        check("specks+timestamp", &img.into(), &c, 1.0, 1.0);
    }
}

/// No circle at all: an ordinary photo (a perspective view of the same scene) and a
/// full-frame fisheye (the circle larger than the frame's diagonal) are refused, saying that
/// a full-frame picture has none and how to name its lens.
#[test]
fn no_circle_is_not_invented() {
    let (w, h) = (640u32, 480u32);
    let photo = RgbImage::from_fn(w, h, |i, j| {
        let d = DVec3::new((f64::from(i) - 320.0) / 400.0, (240.0 - f64::from(j)) / 400.0, 1.0);
        let c = synth::scene(d) * 255.0;
        image::Rgb([c.x as u8, c.y as u8, c.z as u8])
    });
    let full_frame = synth::fisheye(w, h, &Circle::new(320.0, 240.0, 420.0), 180.0);
    for (name, img) in [("photo", photo), ("full-frame fisheye", full_frame)] {
        match detect(&img.into()) {
            Ok(d) => panic!("{name}: invented a circle {:?} (confidence {:.2})", d.circle, d.confidence),
            Err(e) => {
                eprintln!("{name}: refused: {e}");
                assert!(e.to_string().contains("as a full-frame picture does (a full-frame fisheye has no circle: name its lens with --lens-profile or --calib)"), "{name}: {e}");
            }
        }
    }
    let black = DynamicImage::ImageLuma8(image::GrayImage::new(300, 200));
    assert_eq!(detect(&black).unwrap_err(), NoCircle::NoContent);
}

/// The paper's estimate (eq. 1) improves with more scan frames: on random synthetic discs the
/// centre error of the seed with the chosen M ([`ROTATIONS`]) is below that with one frame (the
/// four axis-aligned tangents) in the mean and in the worst case, and within half a pixel. Run
/// with `--nocapture` for the table that chose M.
#[test]
fn more_scan_frames_help_the_seed() {
    use defish::detect::{tangent_seed, ROTATIONS};
    let ms = [1usize, 2, 4, 8, 16, 32];
    let n = 12;
    let cases: Vec<(DynamicImage, Circle)> = rngs(n)
        .map(|mut rng| {
            let (w, h) = (rng.random_range(500..720), rng.random_range(380..480));
            let c = random_circle(&mut rng, w, h);
            let mut img = synth::fisheye(w, h, &c, 180.0);
            add_noise(&mut img, &mut rng, 2.0 / 255.0);
            (img.into(), c)
        })
        .collect();
    let mut table = Vec::new();
    for &m in &ms {
        let (mut mean, mut worst, mut radius) = (0f64, 0f64, 0f64);
        for (img, c) in &cases {
            let s = tangent_seed(img, m).unwrap();
            let e = (s.cx - c.cx).hypot(s.cy - c.cy);
            mean += e / n as f64;
            worst = worst.max(e);
            radius += (s.radius - c.radius) / n as f64;
        }
        eprintln!(
            "M = {m:2} (step {:5.2}°): centre error mean {mean:.3} px, worst {worst:.3} px; radius bias {radius:+.3} px",
            90.0 / m as f64
        );
        table.push((m, mean, worst));
    }
    let (_, mean1, worst1) = table[0];
    let &(_, mean, worst) = table.iter().find(|t| t.0 == ROTATIONS).unwrap();
    assert!(mean < mean1 && worst < worst1, "M = {ROTATIONS} does not beat M = 1: {table:?}");
    assert!(worst < 0.5, "seed centre error with M = {ROTATIONS}: {table:?}");
}

/// A real photograph of ../shared/fixtures/real (skipped where the folder is absent, failing in
/// CI; their licences keep them out of the repository).
fn fixture(name: &str) -> Option<DynamicImage> {
    Some(image::open(common::fixtures("real")?.join(name)).unwrap())
}

/// A row of `tests/data/real_circles.csv`: a real frame of `../shared/fixtures/real-more`, its
/// README's circle, the tolerance in pixels where it is more than 1 % of the radius (0: 1 %),
/// and whether the detector is held to it.
struct RealCircle {
    file: &'static str,
    cx: f64,
    cy: f64,
    r: f64,
    tol_px: f64,
    held: bool,
}

impl RealCircle {
    /// The frame's bar: 1 % of the radius, or the table's pixels where more.
    fn bar(&self) -> f64 {
        (0.01 * self.r).max(self.tol_px)
    }
}

/// The rows of `tests/data/real_circles.csv` (the bench `benches/detect_real.py` reads it too).
fn real_circles() -> Vec<RealCircle> {
    include_str!("data/real_circles.csv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("file,"))
        .map(|l| {
            let f: Vec<&'static str> = l.split(',').collect();
            let n = |i: usize| f[i].parse::<f64>().expect("a number");
            RealCircle { file: f[0], cx: n(1), cy: n(2), r: n(3), tol_px: n(4), held: f[5] == "1" }
        })
        .collect()
}

/// The real frames of `../shared/fixtures/real-more` (stereo pair, 190° lens, the 180° room
/// camera, the near-full-frame chessboard camera, a GoPro Fusion frame with a lit housing ring,
/// the Insta360 Air's dual frame): each circle within 1 % of its radius, in centre and radius,
/// of the README's value (its rim measured as the strongest step where the picture ends; ±3 px
/// for the room camera, whose rim dark objects hide). Measured worst: 0.27 % (stereo), 0.53 %
/// (190°), 2.7 px (room camera), 0.52 % (chessboard camera), 0.10 % (GoPro). The
/// GoPro's ring is reported as the housing, outside the circle; the TUM VI frame, whose circle
/// is larger than the frame, is refused. (Not met: the chessboard camera's frames 2 and 3,
/// whose soft rim fades into a grey glow: their radius is found 1.5 % and 0.8 % inside the
/// README's threshold value, their centres 14.3 and 6.4 px below its; the README's three
/// values for this one fixed camera differ among themselves by 12 px: `one_camera_one_circle`.)
#[test]
fn real_frames_of_six_cameras() {
    let Some(dir) = common::fixtures("real-more") else { return };
    // The README's circles, in a table the bench `benches/detect_real.py` reads too; the frames
    // not yet met are measured there, not held here.
    let cases: Vec<RealCircle> = real_circles().into_iter().filter(|c| c.held).collect();
    assert_eq!(cases.len(), 19, "the held frames of tests/data/real_circles.csv");
    let mut failed = Vec::new();
    for case in &cases {
        let (name, x, y, r, tol) = (case.file, case.cx, case.cy, case.r, case.bar());
        let img = image::open(dir.join(name)).unwrap();
        match detect(&img) {
            Ok(d) => {
                let c = d.circle;
                let (dx, dy, dr) = ((c.cx - x).abs(), (c.cy - y).abs(), (c.radius - r).abs());
                eprintln!("{name}: ({:.1}, {:.1}) r {:.1}, off {:.2} %, confidence {:.2}, housing {:?}", c.cx, c.cy, c.radius, 100.0 * dx.max(dy).max(dr) / r, d.confidence, d.housing.map(|h| h.radius));
                if dx > tol || dy > tol || dr > tol {
                    failed.push(format!("{name}: found {c:?}, want ({x}, {y}) r {r} within {tol:.1} px"));
                }
                if name.starts_with("ring_") && !d.housing.is_some_and(|h| h.radius > c.radius + 5.0 && h.radius < c.radius + 25.0) {
                    failed.push(format!("{name}: the lit ring is not reported as the housing: {:?}", d.housing));
                }
            }
            Err(e) => failed.push(format!("{name}: refused: {e}")),
        }
    }
    // The TUM VI frame: the circle is larger than the frame and only the corners are dark;
    // the README gives no circle, and none is to be invented.
    let tumvi = dir.join("../real/kb_tumvi_cam0_512x512_16bit.png");
    if let Ok(d) = detect(&image::open(&tumvi).unwrap()) {
        failed.push(format!("kb_tumvi: a circle invented where none is determinable: {:?}", d.circle));
    }
    // The Insta360 Air's dual frame: circles clipped on three sides and touching in the middle,
    // each half's within ±3 px of the README's (measured 1.3 and 0.9 px).
    let dual = image::open(dir.join("dual_insta360air_room_1920x960.png")).unwrap();
    match defish::detect::detect_dual(&dual) {
        Ok((f, b)) => {
            for (which, d, (x, y, r)) in [("front", &f, (476.7, 473.6, 494.5)), ("back", &b, (1437.9, 484.3, 494.7))] {
                let c = d.circle;
                eprintln!("insta360 {which}: ({:.1}, {:.1}) r {:.1}", c.cx, c.cy, c.radius);
                if (c.cx - x).abs() > 3.0 || (c.cy - y).abs() > 3.0 || (c.radius - r).abs() > 3.0 {
                    failed.push(format!("insta360 {which}: found {c:?}, want ({x}, {y}) r {r}"));
                }
            }
        }
        Err((back, e)) => failed.push(format!("insta360: the {} half refused: {e}", if back { "back" } else { "front" })),
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// The held real frames clipped further, as other sensors and crops clip a circle: cut at the
/// top and the bottom to 0.8 of the radius from the centre, and the stereo pair's also on the
/// right and at the top to 0.85 (about 40 % of the rim left in the frame): each circle within
/// its bar, as at full size. Measured worst: 1.03 px (stereo, both cuts), 0.66 px (190°),
/// 2.77 px (chessboard camera), 0.81 px (GoPro). (Before, the GoPro Fusion frame so cut kept
/// only its sides, where the scene is darker than the lit ring and the picture's edge is a
/// rise, not a fall: the ring's outer edge was taken, 10.7 px off at confidence 0.63; on three
/// stereo frames cut on two sides the seed lay 60 px off and one cast of rays again did not
/// reach the rim: up to 25.6 px off.) Not held: the room camera's frames, already cut at
/// about 0.83 of the radius, whose rim dark objects hide: nine rows more off the top and the
/// bottom put two of the four 3.2 and 5.9 px off their ±3 px bar, before this test as after.
#[test]
fn real_frames_clipped_further() {
    let Some(dir) = common::fixtures("real-more") else { return };
    let mut failed = Vec::new();
    let mut worst = 0f64;
    for case in real_circles().into_iter().filter(|c| c.held && !c.file.starts_with("ocam_fisheye2")) {
        let (file, x, y, r, tol) = (case.file, case.cx, case.cy, case.r, case.bar());
        let img = image::open(dir.join(file)).unwrap();
        let (w, h) = (f64::from(img.width()), f64::from(img.height()));
        let mut cuts = vec![("top and bottom", 0.0, (y - 0.8 * r).round().max(0.0), w, (y + 0.8 * r).round().min(h))];
        if file.starts_with("kb_stereo") {
            cuts.push(("right and top", 0.0, (y - 0.85 * r).round().max(0.0), (x + 0.85 * r).round().min(w), h));
        }
        for (cut, x0, y0, x1, y1) in cuts {
            let part = img.crop_imm(x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32);
            match detect(&part) {
                Ok(d) => {
                    let c = d.circle;
                    let off = (c.cx + x0 - x).abs().max((c.cy + y0 - y).abs()).max((c.radius - r).abs());
                    eprintln!("{} cut at the {cut}: off {off:.2} px (bar {tol:.1}), confidence {:.2}", file, d.confidence);
                    worst = worst.max(off / tol);
                    if off > tol {
                        failed.push(format!("{} cut at the {cut}: {off:.1} px off (bar {tol:.1}): {c:?}", file));
                    }
                }
                Err(e) => failed.push(format!("{} cut at the {cut}: refused: {e}", file)),
            }
        }
    }
    eprintln!("worst: {:.0} % of the bar", 100.0 * worst);
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// No circle in a full-frame picture: every real frame cut inside its circle (0.8 by 0.6 and
/// 0.92 by 0.38 of the radius either side of the centre, as a diagonal fisheye and a wide crop
/// show) is refused or given at a confidence under 0.5, never at 0.5 or more. Measured: 40 of
/// the 42 refused, two at 0.40 and 0.495 (the room camera's frame 5 cut 0.8 by 0.6; the 190°
/// lens's frame 3 cut 0.92 by 0.38, inside whose circle the white board is clipped). (Before the
/// texture on either side of the circle was weighed, the GoPro's overcast sky was taken for
/// a surround and the treeline for a circle at a confidence of 0.66.)
#[test]
fn real_frames_cut_to_full_frame_are_refused() {
    let Some(dir) = common::fixtures("real-more") else { return };
    let (mut refused, mut weak, mut invented) = (0, Vec::new(), Vec::new());
    for case in real_circles() {
        let (file, x, y, r) = (case.file, case.cx, case.cy, case.r);
        let img = image::open(dir.join(file)).unwrap();
        let (w, h) = (f64::from(img.width()), f64::from(img.height()));
        for (hw, hh) in [(0.8, 0.6), (0.92, 0.38)] {
            let hh = (hh * r).min(y - 1.0).min(h - y - 1.0);
            let (x0, y0) = ((x - hw * r).round().max(0.0), (y - hh).round());
            let (x1, y1) = ((x + hw * r).round().min(w), (y + hh).round());
            let part = img.crop_imm(x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32);
            match detect(&part) {
                Err(_) => refused += 1,
                Ok(d) if d.confidence < 0.5 => weak.push(format!("{} cut {hw} by {hh:.0} px: {:.2}", file, d.confidence)),
                Ok(d) => invented.push(format!("{} cut {hw} by {hh:.0} px: {:?} at {:.2}", file, d.circle, d.confidence)),
            }
        }
    }
    eprintln!("{refused} refused; weak: {weak:?}");
    assert!(invented.is_empty() && weak.len() <= 2, "circles in full-frame pictures:\n{}", invented.iter().chain(&weak).cloned().collect::<Vec<_>>().join("\n"));
}

/// A short arc is no ellipse: the stereo frame cut at the left and the bottom to 0.75 of the
/// radius keeps under a quarter of its rim, along which an ellipse's second harmonic and a
/// shift of its centre are not told apart. No ellipse is reported (one with semi-axes of 127
/// and -252 px was, for a circle of radius 430).
#[test]
fn a_short_arc_is_no_ellipse() {
    let Some(dir) = common::fixtures("real-more") else { return };
    let img = image::open(dir.join("kb_stereo_left4_960x600.jpg")).unwrap();
    let (x, y, r) = (471.2f64, 307.6f64, 384.6f64);
    let (x0, y1) = ((x - 0.75 * r).round() as u32, (y + 0.75 * r).round() as u32);
    let part = img.crop_imm(x0, 0, img.width() - x0, y1);
    if let Ok(d) = detect(&part) {
        eprintln!("{:?}, confidence {:.2}, {:.0} % of the circle in the frame, ellipse {:?}", d.circle, d.confidence, 100.0 * d.rim_visible, d.ellipse);
        assert!(d.ellipse.is_none(), "an ellipse from a short arc: {:?}", d.ellipse);
    }
}

/// One camera, one circle: the chessboard camera's three frames, taken with the lens and the
/// sensor fixed (its rim's features, a lit band and the glow's knee, lie at the same radii in
/// each), give circles within 2 px of each other in centre and radius. Measured: 1.6 px apart
/// at most, the radii 526.5-528.2. (Before the threshold for a fall came from the noise of
/// the falls themselves, frame 2's corners, with the glow of its bright ceiling and a burnt-in
/// "0.0000 fps", set it at 16 levels, three times frame 4's: the faint rim at the bottom right
/// found no candidate, and the circle through the rest, (545.3, 360.9) r 521.8, lay 14 px
/// inside the picture there.)
#[test]
fn one_camera_one_circle() {
    let Some(dir) = common::fixtures("real-more") else { return };
    let found: Vec<Circle> = [2, 3, 4]
        .iter()
        .map(|k| {
            let name = format!("ocam_fisheye1_chessboard{k}_1032x778.jpg");
            let d = detect(&image::open(dir.join(&name)).unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"));
            eprintln!("{name}: {:?}, confidence {:.2}", d.circle, d.confidence);
            d.circle
        })
        .collect();
    let mut apart = 0f64;
    for a in &found {
        for b in &found {
            apart = apart.max((a.cx - b.cx).abs()).max((a.cy - b.cy).abs()).max((a.radius - b.radius).abs());
        }
    }
    eprintln!("apart: {apart:.2} px");
    assert!(apart <= 2.0, "one lens, three circles {apart:.1} px apart: {found:?}");
}

/// A larger sensor's picture with the noise of its own pixels: the room camera's frame 4
/// scaled by 3 (Lanczos-3) with Gaussian noise of 6 levels on every sample, written without
/// compression, is found within its bar (3 px at the original size, 9 here). Measured: the
/// radius 5.5 px off, the centre 1.3 px, confidence 0.81. (When a fall had to exceed five
/// times a single pixel's noise, which the profile's averaging across and along the ray
/// divides several times over, only 4 % of the rays agreed and it was refused.)
#[test]
fn a_larger_sensors_noise() {
    let Some(dir) = common::fixtures("real-more") else { return };
    let img = image::open(dir.join("ocam_fisheye2_chessboard4_748x480.jpg")).unwrap().to_rgb8();
    let mut big = image::imageops::resize(&img, 3 * 748, 3 * 480, image::imageops::FilterType::Lanczos3);
    synth::add_noise(&mut big, 6.0 / 255.0, 7);
    // The table's circle (385, 240.5) r 289 at three times the size (pixel centres).
    let truth = Circle::new(3.0 * 385.0 + 1.0, 3.0 * 240.5 + 1.0, 3.0 * 289.0);
    all_pass(vec![try_check("larger sensor", &big.into(), &truth, 9.0, 9.0, 0.5)]);
}

/// A strong vignette over dark content at the rim: the stereo pair's ten frames, their light
/// multiplied by 1 - 0.6 d² (d the distance from the table's centre in radii; 40 % left at
/// the rim, a fifth at least), each found within its bar (1 % of the radius). Measured: 0.83 px
/// at worst. (With the disc binarised at the first look's threshold only, the dark desk at the
/// bottom fell below it, the seed lay 52 px off, beyond the vote's reach, and two of the left
/// camera's five were refused, three as Pillow decodes them.)
#[test]
fn a_strong_vignette_over_dark_content() {
    let Some(dir) = common::fixtures("real-more") else { return };
    let mut failed = Vec::new();
    let mut worst = 0f64;
    for case in real_circles().into_iter().filter(|c| c.file.starts_with("kb_stereo")) {
        let (file, x, y, r) = (case.file, case.cx, case.cy, case.r);
        let mut img = image::open(dir.join(file)).unwrap().to_rgb8();
        for (i, j, p) in img.enumerate_pixels_mut() {
            let d = (f64::from(i) + 0.5 - x).hypot(f64::from(j) + 0.5 - y) / r;
            let gain = (1.0 - 0.6 * d * d).clamp(0.2, 1.0);
            p.0 = p.0.map(|v| (f64::from(v) * gain).round() as u8);
        }
        match detect(&img.into()) {
            Ok(d) => {
                let c = d.circle;
                let off = (c.cx - x).abs().max((c.cy - y).abs()).max((c.radius - r).abs());
                eprintln!("{}: off {off:.2} px, confidence {:.2}", file, d.confidence);
                worst = worst.max(off);
                if off > 0.01 * r {
                    failed.push(format!("{}: {off:.1} px off: {c:?}", file));
                }
            }
            Err(e) => failed.push(format!("{}: refused: {e}", file)),
        }
    }
    eprintln!("worst: {worst:.2} px");
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// A soft rim is the same circle at twice the size: the chessboard camera's frame 3 (a rim
/// that fades into a grey glow over 20-30 px) and the frame scaled by 2 (Lanczos-3) give one
/// circle, within 0.2 % of the radius. At twice the size the rays cast again from the circle
/// the first vote found see the same rim with less support than the first vote's; that vote had
/// been dropped for it, below the least confidence, and the glow's end (r 554 at the original
/// size) taken instead at confidence 0.66. Measured: 0.29 px apart (confidence 0.49 and 0.53).
#[test]
fn a_soft_rim_is_one_circle_at_twice_the_size() {
    let Some(dir) = common::fixtures("real-more") else { return };
    let img = image::open(dir.join("ocam_fisheye1_chessboard3_1032x778.jpg")).unwrap();
    let big = DynamicImage::from(image::imageops::resize(&img.to_rgb8(), 2064, 1556, image::imageops::FilterType::Lanczos3));
    let (one, two) = (detect(&img).unwrap(), detect(&big).unwrap());
    let (a, b) = (one.circle, two.circle);
    eprintln!("at 1: {a:?}, confidence {:.2}; at 2: {b:?}, confidence {:.2}", one.confidence, two.confidence);
    let off = (b.cx / 2.0 - a.cx).abs().max((b.cy / 2.0 - a.cy).abs()).max((b.radius / 2.0 - a.radius).abs());
    assert!(off < 0.002 * a.radius, "{off:.2} px apart: {a:?} and half of {b:?}");
}

/// The station hall: the known circle (1762, 1790) r 1695 is itself a threshold fit good to
/// ±1 % (17 px); the detection must agree with it within that.
#[test]
fn real_station_photo() {
    let Some(img) = fixture("circ_full_black_station_3479x3510.jpg") else { return };
    let d = detect(&img).unwrap();
    let c = d.circle;
    eprintln!("station: {c:?}, confidence {:.2}", d.confidence);
    let off = (c.cx - 1762.0).hypot(c.cy - 1790.0);
    assert!(off < 17.0 && (c.radius - 1695.0).abs() < 17.0, "station: {c:?}");
}

/// The 190° chessboard: clipped at top and bottom; the circle centre agrees with the optical
/// centre of the OCamCalib calibration (359.83, 243.61) to 2 px, and the radius is in the
/// 285–295 px the fixture notes give.
#[test]
fn real_chessboard_photo() {
    let Some(img) = fixture("ocam190_chessboard_752x480.jpg") else { return };
    let d = detect(&img).unwrap();
    let c = d.circle;
    eprintln!("chessboard: {c:?}, confidence {:.2}, rim visible {:.2}", d.confidence, d.rim_visible);
    assert!((c.cx - 359.83).hypot(c.cy - 243.61) < 2.0, "chessboard: {c:?}");
    assert!((285.0..=295.0).contains(&c.radius), "chessboard: {c:?}");
}

// ---- Real-lens rims: housing rings, one-sided soft rims, ellipses, corner arcs ----

/// The scene through an equidistant lens whose picture fills `c`.
fn picture(c: &Circle, fov_deg: f64, p: DVec2) -> DVec3 {
    synth::scene(synth::equidistant_direction(c, fov_deg.to_radians(), p))
}

/// `img` with sensor noise of `sigma` levels, through a JPEG of `quality`.
fn noisy_jpeg(mut img: RgbImage, rng: &mut impl Rng, sigma: f64, quality: u8) -> DynamicImage {
    add_noise(&mut img, rng, sigma / 255.0);
    jpeg_round_trip(&img, quality)
}

fn polar(c: &Circle, p: DVec2) -> (f64, f64) {
    let d = p - DVec2::new(c.cx, c.cy);
    (d.length(), d.y.atan2(d.x))
}

/// A dark housing ring (the lit inside of the lens barrel, brown or green, 3-13 levels above the
/// surround, brighter on one side and towards the picture, 3-12 % of the radius wide) between
/// the picture and a not-quite-black, noisy, JPEG-compressed surround: the circle is the
/// picture's edge, where the scene ends, inside the ring, within 0.5 px (measured 0.002-0.084),
/// three quarters of the rim rays find it, and the ring's outer edge is reported as the housing
/// within 1.5 px (measured 0.1-1.1). (The outer edge alone, "where the light ends", was taken
/// for the circle before: 33-81 px too large.)
#[test]
fn housing_ring() {
    all_pass(rings(|rng| (rng.random_range(0.012..0.02), rng.random_range(0.025..0.05)), 0.5, 0.75, 1.5));
}

/// A housing ring lit on one side only (4-6 levels at its outer edge there), fading to nothing
/// on the other: the circle is the picture's edge inside the ring within 1.5 px, and the ring's
/// outer edge, where it is seen, the housing within 1.5 px.
#[test]
fn housing_ring_lit_on_one_side() {
    all_pass(rings(|rng| (0.0, rng.random_range(0.015..0.025)), 1.5, 0.5, 1.5));
}

/// A lit housing ring drawn as the real ones look (the GoPro Fusion's, the stereo pair's): the
/// picture's edge blurred over a pixel or two; outside it a barrel ring 1-2 % of the radius
/// wide, lit at 15-45 % of the scene's level on one side and 3-8 % on the other, its outer edge
/// soft; over both a halo of scattered light, 5-10 % of the scene's brightness at the rim
/// falling off over 1-2 % of the radius; a not-quite-black, noisy, JPEG-compressed surround.
/// The circle is the picture's edge within 0.5 px (measured 0.02-0.34 in centre, 0.003-0.19 in
/// radius) and the housing lies outside it, between the ring's middle and twice the halo's
/// reach beyond the ring. (Before, a thin ring's outer edge was taken where it lay within 1 %
/// of the picture's edge: 2.7 and 4.7 px too large on two of the six.)
#[test]
fn lit_ring_with_halo() {
    let mut results = Vec::new();
    for mut rng in rngs(6) {
        let (w, h) = (rng.random_range(1200..1800), rng.random_range(1000..1400));
        let c = random_circle(&mut rng, w, h);
        let ring = c.radius * rng.random_range(0.01..0.02);
        let (lit, dim) = (rng.random_range(0.15..0.45), rng.random_range(0.03..0.08));
        let halo = rng.random_range(0.05..0.10);
        let reach = c.radius * rng.random_range(0.01..0.02);
        let floor = rng.random_range(0.01..0.03);
        let phi0 = rng.random_range(-3.1..3.1);
        let blur = rng.random_range(0.6..1.2);
        let fov = rng.random_range(185.0..200.0);
        let cast = DVec3::new(0.8, 0.62, 0.45);
        let shade = |p: DVec2| {
            // Deep inside the picture `cover` is 1 to the last bit, so the barrel and the halo
            // add nothing there; far outside, past the barrel's and the halo's fall-offs (e^-40),
            // the floor alone is left to the level (the drawn frames hash the same as with the
            // whole sum everywhere).
            let r = (p - DVec2::new(c.cx, c.cy)).length();
            if r < c.radius - 40.0 * blur {
                return DVec3::splat(floor) + picture(&c, fov, p);
            }
            if r > c.radius + ring + 60.0 && r > c.radius + 40.0 * reach && r > c.radius + 40.0 * blur {
                return DVec3::splat(floor);
            }
            let (r, phi) = polar(&c, p);
            let cover = 1.0 / (1.0 + ((r - c.radius) / blur).exp());
            let side = 0.5 + 0.5 * (phi - phi0).cos();
            let barrel = cast * (dim + (lit - dim) * side) / (1.0 + ((r - c.radius - ring) / 1.5).exp());
            // The halo: the scene just inside the rim, where its light comes from, fading out
            // (where `1 - cover` or its fall-off is below e^-40 it adds nothing a level shows,
            // and the scene is not looked up there).
            let glow = if r > c.radius - 40.0 * blur && r < c.radius + 40.0 * reach {
                let edge = DVec2::new(c.cx, c.cy) + (p - DVec2::new(c.cx, c.cy)) * ((c.radius - 2.0) / r.max(1e-9));
                picture(&c, fov, edge) * halo * (-(r - c.radius).max(0.0) / reach).exp()
            } else {
                DVec3::ZERO
            };
            let scene = if r < c.radius + 4.0 { picture(&c, fov, p) } else { DVec3::ZERO };
            DVec3::splat(floor) + scene * cover + (barrel + glow) * (1.0 - cover)
        };
        let img = noisy_jpeg(synth::draw(w, h, &shade), &mut rng, 3.0, 85);
        let detected = detect(&img);
        let found = try_found("lit ring with halo", &detected, &c, 0.5, 0.5, 0.5);
        let housing = detected.ok().and_then(|d| d.housing);
        eprintln!("lit ring with halo: housing {housing:?}, ring's outer edge {:.1}, halo {:.1}", c.radius + ring, c.radius + ring + reach);
        let outside = match housing {
            Some(hc) if hc.radius > c.radius + 0.5 * ring && hc.radius < c.radius + ring + 2.0 * reach => Ok((0.0, 0.0)),
            other => Err(format!("lit ring with halo: housing {other:?}, circle {c:?}, ring {ring:.1} px, halo {reach:.1} px")),
        };
        results.push(found.and(outside));
    }
    all_pass(results);
}

/// A dual-fisheye frame (2:1) whose circles are clipped at the top, the bottom and their
/// outer sides and touch in the middle with no surround between them, as the Insta360 Air
/// writes them; each lens's picture is its own scene and brightness. Each half's circle is
/// found within 0.25 px (measured 0.005-0.085).
#[test]
fn dual_frame_with_touching_circles() {
    let mut results = Vec::new();
    for mut rng in rngs(4) {
        let h = rng.random_range(480..720) as u32;
        let w = 2 * h;
        let r = f64::from(h) * rng.random_range(0.51..0.53);
        let half = f64::from(h);
        let front = Circle::new(0.5 * half + rng.random_range(-3.0..3.0), 0.5 * half + rng.random_range(-4.0..4.0), r);
        let back = Circle::new(1.5 * half + rng.random_range(-3.0..3.0), 0.5 * half + rng.random_range(-4.0..4.0), r + rng.random_range(-1.0..1.0));
        let floor = rng.random_range(0.02..0.05);
        let gain = rng.random_range(0.8..1.1);
        let shade = |p: DVec2| {
            let (c, g) = if p.x < half { (&front, 1.0) } else { (&back, gain) };
            let (d, _) = polar(c, p);
            let cover = 1.0 / (1.0 + ((d - c.radius) / 0.7).exp());
            DVec3::splat(floor) + picture(c, 190.0, p) * g * cover
        };
        let img = noisy_jpeg(synth::draw(w, h, &shade), &mut rng, 2.0, 85);
        results.push(match defish::detect::detect_dual(&img) {
            Ok((f, b)) => {
                let (ef, eb) = (err(&f, &front), err(&b, &back));
                eprintln!("touching dual: front off {:.3} / {:.3} px, back off {:.3} / {:.3} px", ef.0, ef.1, eb.0, eb.1);
                if ef.0.max(ef.1).max(eb.0).max(eb.1) <= 0.25 {
                    Ok((ef.0.max(eb.0), ef.1.max(eb.1)))
                } else {
                    Err(format!("touching dual: front {:?} want {front:?}; back {:?} want {back:?}", f.circle, b.circle))
                }
            }
            Err((back, e)) => Err(format!("touching dual: the {} half refused: {e}", if back { "back" } else { "front" })),
        });
    }
    all_pass(results);
}

/// Six pictures of about 2000×1600 with a housing ring, its outer edge's brightness above the
/// surround going from `levels().0` on its dark side to `levels().1` on its lit side; each
/// checked to `tol` px with at least `min_confidence` of the rays agreeing.
fn rings(levels: impl Fn(&mut ChaCha8Rng) -> (f64, f64), tol: f64, min_confidence: f64, housing_tol: f64) -> Vec<Result<(f64, f64), String>> {
    let casts = [DVec3::new(1.0, 0.72, 0.45), DVec3::new(0.62, 1.0, 0.55), DVec3::new(0.9, 0.8, 0.6), DVec3::new(1.0, 0.6, 0.4)];
    let mut results = Vec::new();
    for (k, mut rng) in rngs(6).enumerate() {
        let (w, h) = (rng.random_range(1800..2600), rng.random_range(1500..1800));
        let c = random_circle(&mut rng, w, h);
        let width = c.radius * rng.random_range(0.03..0.12);
        let inner = Circle::new(c.cx, c.cy, c.radius - width);
        let cast = casts[k % casts.len()];
        let (dim, lit) = levels(&mut rng);
        let floor = rng.random_range(0.01..0.04);
        let phi0 = rng.random_range(-3.1..3.1);
        let fov = rng.random_range(180.0..200.0);
        let shade = |p: DVec2| {
            // The angle only where the ring needs it (the same values, without an atan2 for
            // every sample).
            let r = (p - DVec2::new(c.cx, c.cy)).length();
            if r <= inner.radius {
                picture(&inner, fov, p)
            } else if r <= c.radius {
                let (_, phi) = polar(&c, p);
                let side = 0.5 + 0.5 * (phi - phi0).cos();
                let towards = (c.radius - r) / width;
                DVec3::splat(floor) + cast * (dim + (lit - dim) * side) * (1.0 + 1.5 * towards)
            } else {
                DVec3::splat(floor)
            }
        };
        let img = noisy_jpeg(synth::draw(w, h, &shade), &mut rng, 3.0, 80);
        let detected = detect(&img);
        let found = try_found("housing ring", &detected, &inner, tol, tol, min_confidence);
        // The ring's outer edge is reported as the housing, about the same centre.
        let housing = detected.ok().and_then(|d| d.housing);
        let ring = match housing {
            Some(hc) if (hc.cx - c.cx).hypot(hc.cy - c.cy) <= housing_tol && (hc.radius - c.radius).abs() <= housing_tol => Ok((0.0, 0.0)),
            other => Err(format!("housing ring: housing {other:?}, the ring's outer edge {c:?}")),
        };
        eprintln!("housing ring: housing {housing:?}, ring {c:?}");
        results.push(found.and(ring));
    }
    results
}

/// A rim vignetted almost into a dark-grey, noisy surround on one side and soft there (a blur
/// growing to a few pixels), crisp and bright on the other.
#[test]
fn one_sided_soft_rim() {
    let mut results = Vec::new();
    for mut rng in rngs(6) {
        let (w, h) = (rng.random_range(500..720), rng.random_range(400..480));
        let c = random_circle(&mut rng, w, h);
        let grey = rng.random_range(0.06..0.12);
        let phi0 = rng.random_range(-3.1..3.1);
        let shade = |p: DVec2| {
            let (r, phi) = polar(&c, p);
            let side = 0.5 + 0.5 * (phi - phi0).cos();
            let blur = 0.5 + 3.5 * side;
            // Coverage of a rim blurred by a logistic of width `blur`.
            let cover = 1.0 / (1.0 + ((r - c.radius) / (0.55 * blur)).exp());
            let gain = 1.0 - 0.75 * side * (r / c.radius).min(1.0).powi(2);
            // Light adds to the surround's black level; none reaches past the rim.
            let light = if r < c.radius + 6.0 * blur { picture(&c, 185.0, p) * gain } else { DVec3::ZERO };
            DVec3::splat(grey) + light * cover
        };
        let img = noisy_jpeg(synth::draw(w, h, &shade), &mut rng, 4.0, 75);
        results.push(try_check("one-sided soft rim", &img, &c, 1.0, 1.0, 0.0));
    }
    all_pass(results);
}

/// An image circle 0.5 % elliptical (non-square pixels): the circle is the ellipse's centre and
/// mean radius within 0.1 px, and the ellipse is reported (semi-axes within 0.1 px, the major
/// axis's direction within 3°); the same picture drawn round reports no ellipse.
#[test]
fn slightly_elliptical() {
    let mut failed = Vec::new();
    for mut rng in rngs(6) {
        let (w, h) = (rng.random_range(500..720), rng.random_range(400..480));
        let c = random_circle(&mut rng, w, h);
        let angle: f64 = rng.random_range(0.0..180.0);
        let (ca, sa) = (angle.to_radians().cos(), angle.to_radians().sin());
        for (a, b) in [(c.radius * 1.0025, c.radius * 0.9975), (c.radius, c.radius)] {
            // The picture of the round lens, stretched by a/R along the major axis and by b/R
            // across it.
            let shade = |p: DVec2| {
                let d = p - DVec2::new(c.cx, c.cy);
                let (u, v) = ((d.x * ca + d.y * sa) * c.radius / a, (-d.x * sa + d.y * ca) * c.radius / b);
                let q = DVec2::new(c.cx + u * ca - v * sa, c.cy + u * sa + v * ca);
                if (q - DVec2::new(c.cx, c.cy)).length() <= c.radius { picture(&c, 185.0, q) } else { DVec3::ZERO }
            };
            let mut img = synth::draw(w, h, &shade);
            add_noise(&mut img, &mut rng, 2.0 / 255.0);
            let d = match detect(&img.into()) {
                Ok(d) => d,
                Err(e) => {
                    failed.push(format!("{a:.2}x{b:.2}: no circle: {e}"));
                    continue;
                }
            };
            let (ec, er) = err(&d, &c);
            eprintln!("ellipse {a:.2}x{b:.2} at {angle:.1}°: centre off {ec:.3}, radius off {er:.3}, reported {:?}", d.ellipse);
            if ec > 0.1 || er > 0.1 {
                failed.push(format!("{a:.2}x{b:.2}: circle {:?} for {c:?}", d.circle));
            }
            match d.ellipse {
                Some(e) if a != b => {
                    let turn = (e.angle_deg - angle).rem_euclid(180.0);
                    if (e.major - a).abs() > 0.1 || (e.minor - b).abs() > 0.1 || turn.min(180.0 - turn) > 3.0 {
                        failed.push(format!("{a:.2}x{b:.2} at {angle:.1}°: reported {e:?}"));
                    }
                }
                None if a == b => {}
                other => failed.push(format!("{a:.2}x{b:.2}: reported {other:?}")),
            }
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// A circle larger than the frame with only the four corners dark: found from the corner arcs
/// within 1 % of the radius, or refused, never a wrong circle; while the corners hold a fair
/// arc (the radius up to 95 % of the half-diagonal) it is found.
#[test]
fn only_the_corners_dark() {
    let mut failed = Vec::new();
    for (k, mut rng) in rngs(8).enumerate() {
        let (w, h) = (rng.random_range(560..720), rng.random_range(420..480));
        let half_diagonal = f64::from(w).hypot(f64::from(h)) / 2.0;
        let share = 0.86 + 0.0175 * k as f64;
        let c = Circle::new(
            f64::from(w) / 2.0 + rng.random_range(-6.0..6.0),
            f64::from(h) / 2.0 + rng.random_range(-6.0..6.0),
            half_diagonal * share,
        );
        let mut img = synth::fisheye(w, h, &c, 190.0);
        add_noise(&mut img, &mut rng, 2.0 / 255.0);
        match detect(&img.into()) {
            Ok(d) => {
                let (ec, er) = err(&d, &c);
                eprintln!("corners: r/half-diagonal {share:.3}: found, centre off {ec:.2}, radius off {er:.2}");
                if ec > 0.01 * c.radius || er > 0.01 * c.radius {
                    failed.push(format!("r/half-diagonal {share:.3}: found {:?} for {c:?}", d.circle));
                }
            }
            Err(e) => {
                eprintln!("corners: r/half-diagonal {share:.3}: refused: {e}");
                if share <= 0.95 {
                    failed.push(format!("r/half-diagonal {share:.3}: refused: {e}"));
                }
            }
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
