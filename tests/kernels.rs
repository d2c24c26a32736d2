//! Sampling quality (geometry.md §10): how close each kernel comes to the truth when the remap
//! enlarges, on a band-limited test signal whose value at any source position is known.

mod common;

use common::{gpu, psnr};
use defish::model::{Circle, Mapping};
use defish::model::{rotation, Ideal, Lens, Projection, View as OutView};
use defish::raster::View;
use defish::Interp;
use glam::DVec2;

/// A smooth signal on the source plane: sinusoids of wavelengths 5.5 to 14 px in several
/// directions, in 16-bit levels (between 8000 and 57000).
fn signal(p: DVec2) -> f64 {
    let waves = [(0.71, 0.23, 0.0), (-0.31, 0.83, 1.3), (0.52, -0.47, 2.1), (0.13, 0.45, 0.7), (1.05, 0.31, 2.9)];
    let v: f64 = waves.iter().map(|&(a, b, ph)| (a * p.x + b * p.y + ph).sin()).sum();
    32768.0 + 4900.0 * v
}

/// Interior PSNR (16-bit peak) of each kernel's output against the signal at each output
/// pixel's exact source position, for a mapping that enlarges about 4x.
fn enlarge_scores() -> Vec<(Interp, f64)> {
    let (w, h) = (320u32, 320u32);
    let src: Vec<u16> = (0..w * h)
        .flat_map(|k| {
            let v = signal(DVec2::new(f64::from(k % w) + 0.5, f64::from(k / w) + 0.5)).round() as u16;
            [v, v, v, 65535]
        })
        .collect();
    // A 180° lens of radius 160: 102 px a radian at the centre; a perspective view of 400 px
    // whose focal length is 4 times that.
    let lens = Lens::Ideal { kind: Ideal::Equidistant, circle: Circle::new(160.0, 160.0, 160.0), fov: std::f64::consts::PI };
    let f = 4.0 * 160.0 / (std::f64::consts::PI / 2.0);
    let hfov = 2.0 * (200.0 / f).atan();
    let view = OutView { projection: Projection::Perspective, width: 400, height: 400, hfov, vfov: None, rotation: rotation(0.15, -0.1, 0.0), intrinsics: None };
    let m = Mapping { lens, view, dual: None };
    let (mut truth, mut mask) = (Vec::new(), Vec::new());
    for k in 0..400 * 400u32 {
        let c = DVec2::new(f64::from(k % 400) + 0.5, f64::from(k / 400) + 0.5);
        let s = m.source_in(c, w, h);
        let inside = s.is_some_and(|p| p.x.min(p.y).min(f64::from(w) - p.x).min(f64::from(h) - p.y) > 4.0);
        truth.push(s.map_or(0.0, signal));
        mask.push(inside);
    }
    let view_src = View { width: w, height: h, channels: 4, data: &src };
    [Interp::Bilinear, Interp::Bicubic, Interp::Lanczos3]
        .into_iter()
        .map(|interp| {
            let got = gpu().remap(view_src, &m, interp).unwrap();
            let red: Vec<f64> = got.chunks_exact(4).map(|p| f64::from(p[0])).collect();
            (interp, psnr(&red, &truth, &mask, 65535.0))
        })
        .collect()
}

/// Enlarging 4x a smooth signal: bicubic is at least 13 dB closer to the truth than bilinear,
/// and Lanczos-3 at least 2.5 dB closer than bicubic (measured 42.5, 57.8 and 61.2 dB: gains
/// of 15.3 and 3.4 dB, above the bars of 3.5 and 1.5).
#[test]
fn wider_kernels_enlarge_closer_to_the_truth() {
    let s = enlarge_scores();
    for (k, v) in &s {
        eprintln!("enlarging 4x, {k:?}: {v:.2} dB against the truth");
    }
    let (bilinear, bicubic, lanczos) = (s[0].1, s[1].1, s[2].1);
    assert!(bicubic - bilinear >= 13.0, "bicubic {bicubic:.2} dB against bilinear {bilinear:.2}");
    assert!(lanczos - bicubic >= 2.5, "lanczos3 {lanczos:.2} dB against bicubic {bicubic:.2}");
}

/// `--interp bicubic` and `lanczos3` through the command line: a raw rgb24 stream's frame is
/// byte for byte the still of the same picture, and a 16-bit PNG stays 16-bit.
#[test]
fn wide_kernels_on_the_command_line() {
    use std::process::Command;
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let img = defish::synth::fisheye(240, 180, &Circle::new(120.0, 90.0, 85.0), 190.0);
    img.save(&input).unwrap();
    let bin = env!("CARGO_BIN_EXE_defish");
    for k in ["bicubic", "lanczos3"] {
        let out = dir.path().join(format!("{k}.png"));
        let args = ["--circle", "120,90,85", "--fov", "190", "--interp", k, "--projection", "perspective"];
        let o = Command::new(bin).args(["correct", input.to_str().unwrap(), "-o", out.to_str().unwrap()]).args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let still = image::open(&out).unwrap().to_rgb8();
        let s = common::run(bin, &[&["stream", "--size", "240x180", "--pix-fmt", "rgb24"][..], &args].concat(), img.as_raw());
        assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
        assert!(s.stdout == still.as_raw().as_slice(), "{k}: the stream's frame differs from the still");
        // 16 bits in, 16 bits out.
        let deep = dir.path().join("deep.png");
        image::DynamicImage::ImageRgb16(image::DynamicImage::from(img.clone()).to_rgb16()).save(&deep).unwrap();
        let out16 = dir.path().join(format!("{k}16.png"));
        let o = Command::new(bin).args(["correct", deep.to_str().unwrap(), "-o", out16.to_str().unwrap()]).args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(image::open(&out16).unwrap().color(), image::ColorType::Rgb16);
    }
}

/// A fine signal on the source plane: wavelengths of 2.3 to 3.6 px, far finer than an output
/// shrunk 8x can hold (16-bit levels).
fn fine(p: DVec2) -> f64 {
    let waves = [(2.1, 1.1, 0.0), (-1.3, 2.2, 1.1), (1.6, -1.9, 2.3)];
    let v: f64 = waves.iter().map(|&(a, b, ph)| (a * p.x + b * p.y + ph).sin()).sum();
    32768.0 + 9000.0 * v
}

struct Shrunk {
    mapping: Mapping,
    src: Vec<u16>,
    truth: Vec<f64>,
    mask: Vec<bool>,
}

/// A 640 x 640 source of the fine signal through a 180° lens into a latlong output `side` px
/// square (640 / side times smaller), with the box-filtered truth of each output pixel (the
/// signal averaged over 16 x 16 points of the pixel mapped through the chain).
fn shrunk(side: u32) -> Shrunk {
    let w = 640u32;
    let src: Vec<u16> = (0..w * w)
        .flat_map(|k| {
            let v = fine(DVec2::new(f64::from(k % w) + 0.5, f64::from(k / w) + 0.5)).round() as u16;
            [v, v, v, 65535]
        })
        .collect();
    let mapping = Mapping::new(Circle::new(320.0, 320.0, 320.0), 180.0, Some((side, side))).unwrap();
    let (mut truth, mut mask) = (Vec::new(), Vec::new());
    for k in 0..side * side {
        let (col, row) = (f64::from(k % side), f64::from(k / side));
        let (mut acc, mut n) = (0.0, 0);
        for j in 0..16 {
            for i in 0..16 {
                let c = DVec2::new(col + (f64::from(i) + 0.5) / 16.0, row + (f64::from(j) + 0.5) / 16.0);
                if let Some(p) = mapping.source_in(c, w, w) {
                    acc += fine(p);
                    n += 1;
                }
            }
        }
        let c = DVec2::new(col + 0.5, row + 0.5);
        // Clear of the rim by two output pixels' footprints.
        mask.push(n == 256 && mapping.rim_distance(c).is_some_and(|r| r > 2.0 * 640.0 / f64::from(side)));
        truth.push(if n > 0 { acc / f64::from(n) } else { 0.0 });
    }
    Shrunk { mapping, src, truth, mask }
}

fn score(s: &Shrunk, sampling: defish::Sampling) -> (f64, Vec<u16>) {
    let view = View { width: 640, height: 640, channels: 4, data: &s.src };
    let got = gpu().remap(view, &s.mapping, sampling).unwrap();
    let red: Vec<f64> = got.chunks_exact(4).map(|p| f64::from(p[0])).collect();
    (psnr(&red, &s.truth, &s.mask, 65535.0), got)
}

/// Shrinking 8x a signal finer than the output: `--antialias` comes 27.7 and 29.0 dB closer to
/// the box-filtered truth than the plain kernel, bilinear and bicubic (measured 47.55 and 46.24
/// dB against 19.83 and 17.25; the bar is within 0.4 dB of them, which the filter widened or
/// narrowed by 20 % misses);
/// where nothing shrinks (the identity, an enlarging view) it gives the plain kernel's bytes.
#[test]
fn antialiasing_averages_out_detail_finer_than_the_output() {
    use defish::Sampling;
    let s = shrunk(80);
    for interp in [Interp::Bilinear, Interp::Bicubic] {
        let (plain, _) = score(&s, Sampling { interp, antialias: false });
        let (aa, _) = score(&s, Sampling { interp, antialias: true });
        eprintln!("shrinking 8x, {interp:?}: plain {plain:.2} dB, antialiased {aa:.2} dB against the box-filtered truth");
        let measured = if interp == Interp::Bilinear { 47.55 } else { 46.24 };
        assert!(aa >= measured - 0.4 && aa - plain >= 24.0, "{interp:?}: antialiased {aa:.2} dB against plain {plain:.2}");
    }
    // Where nothing shrinks: the 4x enlarging view, and a fisheye view of the lens itself at its
    // own size (the identity), give the plain kernel's bytes.
    let (w, h) = (320u32, 320u32);
    let src: Vec<u16> = (0..w * h).flat_map(|k| { let v = fine(DVec2::new(f64::from(k % w), f64::from(k / w))) as u16; [v, v, v, 65535] }).collect();
    let view = View { width: w, height: h, channels: 4, data: &src };
    let lens = Lens::Ideal { kind: Ideal::Equidistant, circle: Circle::new(160.0, 160.0, 160.0), fov: std::f64::consts::PI };
    let identity = OutView { projection: Projection::Fisheye, width: 320, height: 320, hfov: std::f64::consts::PI, vfov: None, rotation: glam::DMat3::IDENTITY, intrinsics: None };
    let f = 4.0 * 160.0 / (std::f64::consts::PI / 2.0);
    let enlarging = OutView { projection: Projection::Perspective, width: 400, height: 400, hfov: 2.0 * (200.0 / f).atan(), vfov: None, rotation: rotation(0.15, -0.1, 0.0), intrinsics: None };
    // A perspective view at the lens's own scale at its centre (f = R / (pi/2)) shrinks
    // nowhere either (radially by cos² θ, across by θ / tan θ).
    let at_scale = OutView { projection: Projection::Perspective, width: 320, height: 320, hfov: 2.0 * (std::f64::consts::PI / 2.0).atan(), vfov: None, rotation: glam::DMat3::IDENTITY, intrinsics: None };
    for (name, v, changed_at_most) in [("identity", identity, 0.0), ("enlarging 4x", enlarging, 0.0), ("perspective at the lens's scale", at_scale, 0.0)] {
        let m = Mapping { lens: lens.clone(), view: v, dual: None };
        for interp in [Interp::Bilinear, Interp::Bicubic] {
            let plain = gpu().remap(view, &m, Sampling { interp, antialias: false }).unwrap();
            let aa = gpu().remap(view, &m, Sampling { interp, antialias: true }).unwrap();
            let changed = plain.iter().zip(&aa).filter(|(a, b)| a != b).count() as f64 / plain.len() as f64;
            let worst = plain.iter().zip(&aa).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
            eprintln!("{name}, {interp:?}: antialiasing changed {:.3} % of samples, by {worst} levels at most (of 65535)", changed * 100.0);
            assert!(changed <= changed_at_most, "{name} {interp:?}: changed {changed:.5}");
        }
    }
}

/// `--interp nearest --antialias` is a usage error (exit 2) that says why; with bilinear it runs.
#[test]
fn antialias_with_nearest_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    defish::synth::fisheye(120, 90, &Circle::new(60.0, 45.0, 44.0), 180.0).save(&input).unwrap();
    let out = dir.path().join("out.png");
    let run = |k: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_defish"))
            .args(["correct", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--circle", "60,45,44", "--interp", k, "--antialias"])
            .output()
            .unwrap()
    };
    let o = run("nearest");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error:") && err.contains("--antialias") && err.contains("nearest"), "{err}");
    assert!(!out.exists());
    assert!(run("bilinear").status.success());
}

/// The default view of a 180° lens (circle r = 400 on 800², its 800² latlong), bicubic, against
/// a finely supersampled truth of the scene: the latlong is 1:1 along its equator and middle
/// column and shrinks towards its sides (across, by λ / sin λ, to 1.57 at 90°). Where an
/// output pixel's footprint (the f64 chain's steps) is within 1.001 of a pixel the bytes are the
/// plain kernel's, up to 1.03 within a level; and `--antialias` loses nothing against the
/// truth, over the picture and in the central rows (a filter averaged over one whole pixel lost
/// 1.6 and 2.0 dB there).
#[test]
fn antialiasing_keeps_a_view_at_the_pictures_scale_sharp() {
    use defish::Sampling;
    let (side, r) = (800u32, 400.0);
    let circle = Circle::new(r, r, r);
    let img = image::DynamicImage::ImageRgb8(defish::synth::fisheye(side, side, &circle, 180.0)).to_rgba8();
    let view = View { width: side, height: side, channels: 4, data: img.as_raw() };
    let m = Mapping::new(circle, 180.0, None).unwrap();
    assert_eq!((m.view.width, m.view.height), (side, side));
    let run = |antialias| gpu().remap(view, &m, Sampling { interp: Interp::Bicubic, antialias }).unwrap();
    let (plain, aa) = (run(false), run(true));
    let (mut truth, mut mask, mut band) = (Vec::new(), Vec::new(), Vec::new());
    let (mut same_bad, mut near_bad, mut near, mut one) = (0, 0, 0, 0);
    // The scene averaged over 6 x 6 points of each output pixel that the lens sees (its
    // direction in front of the lens: inside the circle, which fills the picture), and how
    // many there were, the rows shared among the cores.
    let supersampled = |k: u32| {
        let (col, row) = (f64::from(k % side), f64::from(k / side));
        let (mut acc, mut n) = (glam::DVec3::ZERO, 0);
        for j in 0..6 {
            for i in 0..6 {
                let at = DVec2::new(col + (f64::from(i) + 0.5) / 6.0, row + (f64::from(j) + 0.5) / 6.0);
                if let Some(d) = m.view.direction(at).filter(|d| d.z > 0.0) {
                    acc += defish::synth::scene(d);
                    n += 1;
                }
            }
        }
        (acc, n)
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u32;
    let per = (side * side).div_ceil(threads);
    let samples: Vec<(glam::DVec3, u32)> = std::thread::scope(|s| {
        let parts: Vec<_> = (0..threads).map(|t| s.spawn(move || (t * per..((t + 1) * per).min(side * side)).map(supersampled).collect::<Vec<_>>())).collect();
        parts.into_iter().flat_map(|p| p.join().unwrap()).collect()
    });
    for k in 0..side * side {
        let (col, row) = (f64::from(k % side), f64::from(k / side));
        let c = DVec2::new(col + 0.5, row + 0.5);
        let (acc, n) = samples[k as usize];
        let t = acc / f64::from(n.max(1)) * 255.0;
        truth.extend([t.x, t.y, t.z, 255.0]);
        let inside = n == 36 && m.rim_distance(c).is_some_and(|d| d > 3.0);
        mask.extend([inside, inside, inside, false]);
        let in_band = inside && (300.0..400.0).contains(&row);
        band.extend([in_band, in_band, in_band, false]);
        // The footprint: the longer of the chain's steps one pixel right and down.
        let (Some(q), Some(qx), Some(qy)) = (m.source_position(c), m.source_position(c + DVec2::X), m.source_position(c + DVec2::Y)) else { continue };
        if !inside {
            continue;
        }
        let s = (qx - q).length().max((qy - q).length());
        let px = (k as usize) * 4;
        let diff = (0..3).map(|i| plain[px + i].abs_diff(aa[px + i])).max().unwrap();
        if s <= 1.001 {
            one += 1;
            same_bad += usize::from(diff != 0);
        } else if s <= 1.03 {
            near += 1;
            near_bad += usize::from(diff > 1);
        }
    }
    let score = |got: &[u8], mask: &[bool]| psnr(&got.iter().map(|&v| f64::from(v)).collect::<Vec<_>>(), &truth, mask, 255.0);
    let (p_all, a_all, p_band, a_band) = (score(&plain, &mask), score(&aa, &mask), score(&plain, &band), score(&aa, &band));
    let changed = plain.iter().zip(&aa).filter(|(a, b)| a != b).count() as f64 / plain.len() as f64;
    eprintln!("default latlong, bicubic: plain {p_all:.2} dB (rows 300-400 {p_band:.2}), antialiased {a_all:.2} dB ({a_band:.2}); {:.1} % of samples changed; footprint within 1.001: {one} px, {same_bad} changed; within 1.03: {near} px, {near_bad} more than a level off", changed * 100.0);
    assert!(one > 20_000 && same_bad == 0, "{same_bad} of {one} 1:1 pixels changed");
    assert!(near > 20_000 && near_bad == 0, "{near_bad} of {near} pixels just above 1:1 more than a level off");
    assert!(a_all >= p_all && a_band >= p_band, "antialiased {a_all:.2} / {a_band:.2} dB against plain {p_all:.2} / {p_band:.2}");
}
