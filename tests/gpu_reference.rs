//! The GPU shader against the f64 CPU reference (geometry.md §3–4) on random fisheye content, random
//! circles, fields of view (90°–270°) and output sizes.

mod common;

use common::{diff, dump_rgba8, gpu, random_image, rng};
use defish::model::{Circle, Mapping};
use defish::raster::View;
use defish::reference::Plane;
use defish::gpu::{PlaneFormat, Route, Routing};
use defish::{reference, Interp, Sampling};
use glam::DVec2;
use rand::Rng;

/// A random case: source size, circle (anywhere that leaves most of it in the picture), fov and
/// output size.
fn random_mapping(rng: &mut impl Rng) -> (u32, u32, Mapping) {
    let (w, h) = (rng.random_range(64..420), rng.random_range(64..420));
    let r = rng.random_range(20.0..f64::from(w.max(h)) * 0.6);
    let cx = rng.random_range(0.0..f64::from(w));
    let cy = rng.random_range(0.0..f64::from(h));
    let fov = rng.random_range(90.0..270.0);
    let size = (rng.random_range(16..360), rng.random_range(16..360));
    (w, h, Mapping::new(Circle::new(cx, cy, r), fov, Some(size)).unwrap())
}

const CASES: usize = 12;

/// An 8-bit plane of a `w × h` frame subsampled by `scale` and sited by `offset` (a chroma
/// plane; scale 1 and offset 0 for luma), remapped through `m`, fill 128.
fn chroma_plane(w: u32, h: u32, m: &Mapping, scale: [f32; 2], offset: [f32; 2]) -> defish::gpu::PlaneSpec {
    let (sx, sy) = (scale[0] as u32, scale[1] as u32);
    defish::gpu::PlaneSpec {
        format: PlaneFormat::Gray8,
        width: w.div_ceil(sx),
        height: h.div_ceil(sy),
        out_width: m.view.width.div_ceil(sx),
        out_height: m.view.height.div_ceil(sy),
        scale,
        offset,
        fill: [128.0; 4],
        peak: 255.0,
        gained: true,
        window: None,
    }
}

/// The pixels (or samples) of one case allowed to miss: not identical with `nearest`, more than
/// one level off with `bilinear`. Per case, since a pooled share could hide one bad case inside
/// a large one: 0.1 % of them, and at least three (the smallest cases have about a hundred
/// samples). Over 180 random cases of each test the most measured was 0.03 % (nearest), 0.013 %
/// (bilinear, 8 and 16 bits) and 4 of 7748 samples (planes).
fn misses_allowed(n: usize) -> usize {
    ((n as f64 * 0.001).ceil() as usize).max(3)
}

/// The tests of 8-bit data take each route in turn.
const ROUTES: [Route; 3] = [Route::Texture, Route::Buffer, Route::Cached];

/// 16-bit: nearest is identical to the reference, case by case, on every pixel but those whose
/// f64 source lies within 1e-3 px of a pixel boundary or of the rim (a texel shifted by one
/// passed every test before this one: it fails here on most pixels of every case).
#[test]
fn nearest_u16_matches_reference() {
    let mut rng = rng("nearest_u16");
    for case in 0..CASES / 2 {
        let (w, h, m) = random_mapping(&mut rng);
        let src = random_image(&mut rng, w, h, 4, 65535.0, |v| v as u16);
        let view = View { width: w, height: h, channels: 4, data: &src };
        let want = reference::render(view, &m, Interp::Nearest);
        let got = gpu().remap(view, &m, Interp::Nearest).unwrap();
        let ow = m.view.width;
        let (mut same, mut unexplained) = (0usize, 0usize);
        for (k, (g, e)) in got.chunks_exact(4).zip(want.chunks_exact(4)).enumerate() {
            if g == e {
                same += 1;
                continue;
            }
            let centre = DVec2::new(f64::from(k as u32 % ow) + 0.5, f64::from(k as u32 / ow) + 0.5);
            let p = m.source_position(centre).unwrap_or(DVec2::NAN);
            let to_edge = |v: f64| (v - v.round()).abs();
            let explained = to_edge(p.x) < 1e-3 || to_edge(p.y) < 1e-3 || m.rim_distance(centre).unwrap().abs() < 1e-3;
            unexplained += usize::from(!explained);
        }
        let n = got.len() / 4;
        assert_eq!(unexplained, 0, "case {case} {m:?}: {unexplained} of {n} pixels differ away from any boundary ({same} identical)");
    }
}

/// 8-bit: nearest is identical on all but [`misses_allowed`] pixels of every case, and every pixel that
/// differs is explained: its f64 source position lies within 1e-3 px of a pixel boundary or of
/// the rim, where f32 rounding (about 1e-4 px at these sizes) may pick the other side.
#[test]
fn nearest_u8_matches_reference() {
    let mut rng = rng("nearest_u8");
    let (mut total, mut same) = (0usize, 0usize);
    for case in 0..CASES {
        let (w, h, m) = random_mapping(&mut rng);
        let src = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
        let view = View { width: w, height: h, channels: 4, data: &src };
        let want = reference::render(view, &m, Interp::Nearest);
        let got = gpu().remap_routed(view, &m, Interp::Nearest, Routing::Force(ROUTES[case % 3])).unwrap();
        let ow = m.view.width;
        let (case_total, case_same) = (total, same);
        for (k, (g, e)) in got.chunks_exact(4).zip(want.chunks_exact(4)).enumerate() {
            total += 1;
            if g == e {
                same += 1;
                continue;
            }
            let (col, row) = (k as u32 % ow, k as u32 / ow);
            let centre = DVec2::new(f64::from(col) + 0.5, f64::from(row) + 0.5);
            let p = m.source_position(centre).unwrap_or(DVec2::NAN);
            let rim = m.rim_distance(centre).unwrap();
            let to_edge = |v: f64| (v - v.round()).abs();
            let explained = to_edge(p.x) < 1e-3 || to_edge(p.y) < 1e-3 || rim.abs() < 1e-3;
            if !explained {
                let dir = dump_rgba8("nearest_u8", ow, m.view.height, &got, &want);
                panic!(
                    "case {case} {m:?}: pixel ({col}, {row}) is {g:?}, reference {e:?}, source {p} \
                     {rim} px inside the rim is not near a boundary; images in {}",
                    dir.display()
                );
            }
        }
        let (n, misses) = (total - case_total, (total - case_total) - (same - case_same));
        eprintln!("nearest_u8 case {case}: {misses} of {n} pixels differ");
        assert!(misses <= misses_allowed(n), "case {case} {m:?}: {misses} of {n} pixels differ");
    }
    let identical = same as f64 / total as f64;
    eprintln!("nearest_u8: identical {identical:.5} of {total} pixels");
}

/// 8-bit: bilinear within 1 level on all but [`misses_allowed`] pixels of every case and never more than 2
/// off inside the circle. Position errors of 1e-4 px times gradients of up to ~100 levels a
/// pixel move a value by ~0.01, which turns the rounding of values near a half either way:
/// 1 level. Pixels within 0.01 px of the rim may flip between fill and content.
#[test]
fn bilinear_u8_matches_reference() {
    let mut rng = rng("bilinear_u8");
    let (mut total, mut within, mut identical) = (0.0, 0.0, 0.0);
    for case in 0..CASES {
        let (w, h, m) = random_mapping(&mut rng);
        let src = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
        let view = View { width: w, height: h, channels: 4, data: &src };
        let want = reference::render(view, &m, Interp::Bilinear);
        let got = gpu().remap_routed(view, &m, Interp::Bilinear, Routing::Force(ROUTES[case % 3])).unwrap();
        let d = diff(&got, &want, 4, 1.0);
        let n = f64::from(m.view.width * m.view.height);
        total += n;
        within += d.within * n;
        identical += d.identical * n;
        let misses = ((1.0 - d.within) * n).round() as usize;
        eprintln!("bilinear_u8 case {case}: {misses} of {n} pixels more than 1 level off");
        assert!(misses <= misses_allowed(n as usize), "case {case} {m:?}: {misses} of {n} pixels more than 1 level off");
        let interior_max = interior_max_diff(&got, &want, &m, (f64::from(w), f64::from(h)));
        if interior_max > 2.0 {
            let dir = dump_rgba8("bilinear_u8", m.view.width, m.view.height, &got, &want);
            panic!("case {case} {m:?}: {d:?}, interior max {interior_max}; images in {}", dir.display());
        }
    }
    // For the record (--nocapture): how often the fixed-point weights land on the reference.
    eprintln!("bilinear_u8: identical {:.4}, within 1 level {:.5} of {total} pixels", identical / total, within / total);
    assert!(within / total >= 0.999, "within 1 level on {} of {total} pixels", within / total);
}

/// The fixed-point arithmetic itself, case by case: the GPU's 8-bit bilinear equals its CPU
/// twin (`raster::bilinear8_fixed`, fed the f64 chain's position in f32) on ≥ 98.5 % of the
/// interior samples of every case, and against the f64 reference it is identical on ≥ 96.5 %
/// with a mean signed error within ±0.015 levels. Over 240 random cases: at least 99.17 %,
/// 97.48 % and at most 0.0088 (the twin's misses are the f32 chain's own rounding moving a
/// weight by one step). A `mix8` that truncates instead of rounding measures 50 %, 50 % and
/// -0.50: it fails all three.
#[test]
fn fixed_point_bilinear_is_unbiased() {
    use defish::raster::bilinear8_fixed;
    let mut rng = rng("fixed_point");
    for case in 0..CASES {
        let (w, h, m) = random_mapping(&mut rng);
        let src = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
        let view = View { width: w, height: h, channels: 4, data: &src };
        let want = reference::render(view, &m, Interp::Bilinear);
        let got = gpu().remap_routed(view, &m, Interp::Bilinear, Routing::Force(ROUTES[case % 3])).unwrap();
        let (ow, oh) = m.output();
        let (mut n, mut twin_same, mut ref_same, mut bias) = (0usize, 0usize, 0usize, 0f64);
        for row in 0..oh {
            for col in 0..ow {
                let c = DVec2::new(f64::from(col) + 0.5, f64::from(row) + 0.5);
                let Some(p) = m.source_in(c, w, h) else { continue };
                if m.rim_distance(c).unwrap() < 1.0 || p.x.min(p.y).min(f64::from(w) - p.x).min(f64::from(h) - p.y) < 1.0 {
                    continue;
                }
                let i = (row * ow + col) as usize * 4;
                for ch in 0..4 {
                    n += 1;
                    let twin = bilinear8_fixed(view, p.as_vec2(), ch);
                    twin_same += usize::from(twin == got[i + ch]);
                    ref_same += usize::from(want[i + ch] == got[i + ch]);
                    bias += f64::from(got[i + ch]) - f64::from(want[i + ch]);
                }
            }
        }
        if n < 2000 {
            continue; // a circle almost outside its picture: too few samples to judge
        }
        let (twin, same, bias) = (twin_same as f64 / n as f64, ref_same as f64 / n as f64, bias / n as f64);
        eprintln!("case {case}: {n} samples, equal to the twin {twin:.4}, identical to the reference {same:.4}, bias {bias:+.4}");
        assert!(twin >= 0.985, "case {case} {m:?}: equal to the fixed-point twin on {twin:.4}");
        assert!(same >= 0.965, "case {case} {m:?}: identical to the reference on {same:.4}");
        assert!(bias.abs() <= 0.015, "case {case} {m:?}: mean signed error {bias:+.4} levels");
    }
}

/// 16-bit: the same budgets in 16-bit levels (1 level of 8 bits = 257), and the output carries
/// more than 8 bits: the low bytes are not just copies of the high ones.
#[test]
fn bilinear_u16_matches_reference() {
    let mut rng = rng("bilinear_u16");
    let (mut total, mut within) = (0.0, 0.0);
    for case in 0..CASES / 2 {
        let (w, h, m) = random_mapping(&mut rng);
        let src = random_image(&mut rng, w, h, 4, 65535.0, |v| v as u16);
        let view = View { width: w, height: h, channels: 4, data: &src };
        let want = reference::render(view, &m, Interp::Bilinear);
        let got = gpu().remap(view, &m, Interp::Bilinear).unwrap();
        let d = diff(&got, &want, 4, 257.0);
        let n = f64::from(m.view.width * m.view.height);
        total += n;
        within += d.within * n;
        let misses = ((1.0 - d.within) * n).round() as usize;
        eprintln!("bilinear_u16 case {case}: {misses} of {n} pixels more than 257 levels off");
        assert!(misses <= misses_allowed(n as usize), "case {case} {m:?}: {misses} of {n} pixels more than 257 levels off");
        let interior_max = interior_max_diff(&got, &want, &m, (f64::from(w), f64::from(h)));
        assert!(interior_max <= 514.0, "case {case} {m:?}: {d:?}, interior max {interior_max}");
        // Random 16-bit content hits a multiple of 257 once in 257 samples.
        let content: Vec<u16> = got.chunks_exact(4).filter(|p| p[3] != 0).flatten().copied().collect();
        let not_8bit = content.iter().filter(|&&v| v % 257 != 0).count();
        assert!(
            not_8bit as f64 > 0.9 * content.len() as f64,
            "16-bit output looks 8-bit: {not_8bit} of {} samples",
            content.len()
        );
    }
    assert!(within / total >= 0.999, "within 257 levels on {} of {total} pixels", within / total);
}

/// The largest difference over pixels whose source lies clearly inside the circle.
fn interior_max_diff<T: Copy + Into<f64>>(got: &[T], want: &[T], m: &Mapping, (src_w, src_h): (f64, f64)) -> f64 {
    let mut max = 0f64;
    for row in 0..m.view.height {
        for col in 0..m.view.width {
            let c = DVec2::new(f64::from(col) + 0.5, f64::from(row) + 0.5);
            let near_edge = m.source_position(c).is_some_and(|p| p.x.min(p.y).min(src_w - p.x).min(src_h - p.y).abs() < 1e-2);
            if m.rim_distance(c).unwrap() < 1e-2 || near_edge {
                continue;
            }
            let i = (row * m.view.width + col) as usize * 4;
            for c in 0..4 {
                max = max.max((got[i + c].into() - want[i + c].into()).abs());
            }
        }
    }
    max
}

/// Single 8-bit planes, full resolution and subsampled with each chroma siting (4:2:0 centred,
/// left and top-left, 4:2:2 left), against the f64 reference of the same plane geometry:
/// within 1 level on ≥ 99.9 % of pixels over all cases, never more than 2 off inside the
/// circle, and the fill outside.
#[test]
fn planes_match_reference() {
    let mut rng = rng("planes");
    let sitings: [([f32; 2], [f32; 2]); 5] = [
        ([1.0, 1.0], [0.0, 0.0]),
        ([2.0, 2.0], [0.0, 0.0]),
        ([2.0, 2.0], [-0.5, 0.0]),
        ([2.0, 2.0], [-0.5, -0.5]),
        ([2.0, 1.0], [-0.5, 0.0]),
    ];
    let (mut total, mut within) = (0usize, 0usize);
    for case in 0..CASES {
        let (w, h, m) = random_mapping(&mut rng);
        let (scale, offset) = sitings[case % sitings.len()];
        let spec = chroma_plane(w, h, &m, scale, offset);
        let src = random_image(&mut rng, spec.width, spec.height, 1, 255.0, |v| v as u8);
        let plan = gpu().plan(&m, Interp::Bilinear, &[spec], Routing::Force(ROUTES[case % 3])).unwrap();
        let mut got = vec![0u8; spec.output_len()];
        gpu().run(&plan, &[&src], &mut [&mut got]).unwrap();
        let view = View { width: spec.width, height: spec.height, channels: 1, data: &src };
        let to64 = |a: [f32; 2]| DVec2::new(f64::from(a[0]), f64::from(a[1]));
        let want = reference::render_plane(view, &m, Interp::Bilinear, Plane::new((spec.out_width, spec.out_height), to64(scale), to64(offset), 128u8));
        let (case_total, case_within) = (total, within);
        for (k, (&g, &e)) in got.iter().zip(&want).enumerate() {
            total += 1;
            within += usize::from(g.abs_diff(e) <= 1);
            let (col, row) = (k as u32 % spec.out_width, k as u32 / spec.out_width);
            let frame = (DVec2::new(f64::from(col), f64::from(row)) + 0.5) * to64(scale) + to64(offset);
            // Clear of the rim and of the plane's edges (geometry.md §8: no source outside the picture).
            let clear_of_edges = m.source_position(frame).is_none_or(|p| {
                let q = (p - to64(offset)) / to64(scale);
                q.x.min(q.y).min(f64::from(spec.width) - q.x).min(f64::from(spec.height) - q.y).abs() > 1e-2
            });
            let interior = m.rim_distance(frame).unwrap() > 1e-2 && clear_of_edges;
            assert!(
                !interior || g.abs_diff(e) <= 2,
                "case {case} siting {scale:?} {offset:?}: pixel ({col}, {row}) {g} vs {e}"
            );
        }
        let (n, misses) = (total - case_total, (total - case_total) - (within - case_within));
        eprintln!("planes case {case}: {misses} of {n} samples more than 1 level off");
        assert!(misses <= misses_allowed(n), "case {case} siting {scale:?} {offset:?}: {misses} of {n} samples more than 1 level off");
    }
    assert!(within as f64 >= 0.999 * total as f64, "within 1 level on {within} of {total}");
}

/// The routes give the same bytes, bit for bit, for RGBA, RGB and gray, with every kernel (the
/// three routes; Lanczos-3 the texture and buffer routes, the cached one refuses it): they
/// share the chain and the sampling arithmetic.
#[test]
fn routes_agree() {
    let mut rng = rng("routes_agree");
    for case in 0..6 {
        let (w, h, m) = random_mapping(&mut rng);
        let interp = [Interp::Bilinear, Interp::Nearest, Interp::Bicubic, Interp::Lanczos3][case % 4];
        let routes: Vec<Route> = ROUTES.into_iter().filter(|&r| r != Route::Cached || defish::Sampling::from(interp).cacheable()).collect();
        let rgba = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
        let view = View { width: w, height: h, channels: 4, data: &rgba };
        let by_route: Vec<Vec<u8>> =
            routes.iter().map(|&r| gpu().remap_routed(view, &m, interp, Routing::Force(r)).unwrap()).collect();
        assert!(by_route.iter().all(|b| *b == by_route[0]), "case {case} {interp:?}: RGBA routes differ");
        // RGB through the buffer routes equals the RGB of the RGBA result.
        let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        let rgb_view = View { width: w, height: h, channels: 3, data: &rgb };
        let want_rgb: Vec<u8> = by_route[0].chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        for &r in &routes[1..] {
            let got = gpu().remap_bytes(PlaneFormat::Rgb8, rgb_view, &m, interp, Routing::Force(r)).unwrap();
            assert!(got == want_rgb, "case {case}: RGB on {r:?} differs");
        }
        // Gray: every route equals the red channel of an RGBA image with r = g = b.
        let gray: Vec<u8> = rgba.chunks_exact(4).map(|p| p[0]).collect();
        let gray_view = View { width: w, height: h, channels: 1, data: &gray };
        let grey4: Vec<u8> = gray.iter().flat_map(|&g| [g, g, g, 255]).collect();
        let want_gray: Vec<u8> = gpu()
            .remap_routed(View { width: w, height: h, channels: 4, data: &grey4 }, &m, interp, Routing::Force(Route::Texture))
            .unwrap()
            .chunks_exact(4)
            .map(|p| p[0])
            .collect();
        for &r in &routes {
            let got = gpu().remap_bytes(PlaneFormat::Gray8, gray_view, &m, interp, Routing::Force(r)).unwrap();
            assert!(got == want_gray, "case {case}: gray on {r:?} differs");
        }
    }
}

/// 16-bit samples take the texture and the buffer routes with the same arithmetic: the same
/// samples, bit for bit, for RGBA and single planes, with every kernel and antialiasing; and
/// 16-bit planes the cached route too, with every kernel (its map keeps the fractions the
/// others round to).
#[test]
fn routes_agree_at_16_bits() {
    let mut rng = rng("routes_agree_16");
    let samplings = [
        Sampling::from(Interp::Nearest),
        Sampling::from(Interp::Bilinear),
        Sampling::from(Interp::Bicubic),
        Sampling { interp: Interp::Bilinear, antialias: true },
    ];
    for (case, &sampling) in samplings.iter().enumerate() {
        let (w, h, m) = random_mapping(&mut rng);
        let rgba = random_image(&mut rng, w, h, 4, 65535.0, |v| v as u16);
        let view = View { width: w, height: h, channels: 4, data: &rgba };
        let [tex, buf] = [Route::Texture, Route::Buffer].map(|r| gpu().remap_routed(view, &m, sampling, Routing::Force(r)).unwrap());
        assert!(tex == buf, "case {case} ({sampling:?}): RGBA16 routes differ");
        assert!(tex.iter().any(|&v| v % 257 != 0), "case {case}: 16 bits carried");
        let gray: Vec<u16> = rgba.chunks_exact(4).map(|p| p[1]).collect();
        let bytes: &[u8] = bytemuck::cast_slice(&gray);
        let gray_view = View { width: w, height: h, channels: 1, data: bytes };
        let [tex, buf] = [Route::Texture, Route::Buffer]
            .map(|r| gpu().remap_bytes(PlaneFormat::Gray16, gray_view, &m, sampling, Routing::Force(r)).unwrap());
        assert!(tex == buf, "case {case} ({sampling:?}): 16-bit plane routes differ");
        if sampling.cacheable() {
            let cached = gpu().remap_bytes(PlaneFormat::Gray16, gray_view, &m, sampling, Routing::Force(Route::Cached)).unwrap();
            let differ = cached.chunks_exact(2).zip(tex.chunks_exact(2)).filter(|(a, b)| a != b).count();
            assert!(differ == 0, "case {case} ({sampling:?}): the cached 16-bit plane differs in {differ} of {} samples", tex.len() / 2);
        }
    }
}

/// The cached route cuts its source into strips 127 px wide for nearest and bilinear, each a
/// layer of a texture array with a column of margin (`Strips` in src/gpu/routes/cached.rs):
/// 1001 px makes eight strips, the last 112 px wide, and 730 px six, the last 95 px; bicubic's
/// strips are 125 px wide with a margin of one column before and two after (1001 px: nine,
/// the last one pixel wide; 730 px: six, the last 105); 260 px is three strips of each (the
/// last 6 and 10 px), which the 301 x 97 output enlarges, so that the columns next to every
/// edge are sampled densely. With circles larger than the picture every edge and corner is
/// sampled, and the cached route gives the buffer route's bytes for RGBA, RGB, gray and 16-bit
/// gray, with each kernel it takes. (A layer's margin columns left unfilled fail it: bicubic's
/// only on 260 px.)
#[test]
fn cached_strips_agree() {
    let mut rng = rng("cached_strips");
    for (w, h) in [(1001, 203), (730, 61), (260, 40)] {
        let c = Circle::new(f64::from(w) / 2.0 + 0.3, f64::from(h) / 2.0 - 0.2, f64::from(w) * 0.75);
        let m = Mapping::new(c, 120.0, Some((301, 97))).unwrap();
        let rgba = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
        let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        let gray: Vec<u8> = rgba.chunks_exact(4).map(|p| p[0]).collect();
        let gray16: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| (u16::from(p[1]) * 251 + u16::from(p[2])).to_le_bytes()).collect();
        for interp in [Interp::Bilinear, Interp::Nearest, Interp::Bicubic] {
            let formats = [(PlaneFormat::Rgba8, &rgba), (PlaneFormat::Rgb8, &rgb), (PlaneFormat::Gray8, &gray), (PlaneFormat::Gray16, &gray16)];
            for (format, data) in formats {
                let view = View { width: w, height: h, channels: format.bytes_per_pixel() as usize, data };
                let want = gpu().remap_bytes(format, view, &m, interp, Routing::Force(Route::Buffer)).unwrap();
                let got = gpu().remap_bytes(format, view, &m, interp, Routing::Force(Route::Cached)).unwrap();
                assert!(want == got, "{w}x{h} {format:?} {interp:?}: the cached route differs");
            }
        }
    }
}

/// Bicubic on the cached route at a stream's sizes: a 1280 x 640 picture of a 190° lens into
/// 640² and 1280 x 640 latlongs, RGB, gray and 16-bit gray, gives the buffer route's bytes. (A
/// fault that loses a vector of rows, as Lanczos-3 in the same form did on lavapipe, eight rows
/// black from some pixel on, shows only on outputs this tall: `cached_strips_agree`'s 97 rows
/// passed with it.)
#[test]
fn cached_bicubic_at_stream_sizes() {
    let mut rng = rng("cached_bicubic_sizes");
    let (w, h) = (1280, 640);
    let rgba = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
    let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    let gray: Vec<u8> = rgba.chunks_exact(4).map(|p| p[0]).collect();
    let gray16: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| (u16::from(p[1]) * 251 + u16::from(p[2])).to_le_bytes()).collect();
    for size in [(640, 640), (1280, 640)] {
        let m = Mapping::new(Circle::new(320.0, 320.0, 320.0), 190.0, Some(size)).unwrap();
        for (format, data) in [(PlaneFormat::Rgb8, &rgb), (PlaneFormat::Gray8, &gray), (PlaneFormat::Gray16, &gray16)] {
            let view = View { width: w, height: h, channels: format.bytes_per_pixel() as usize, data };
            let want = gpu().remap_bytes(format, view, &m, Interp::Bicubic, Routing::Force(Route::Buffer)).unwrap();
            let got = gpu().remap_bytes(format, view, &m, Interp::Bicubic, Routing::Force(Route::Cached)).unwrap();
            let differ = got.iter().zip(&want).filter(|(a, b)| a != b).count();
            assert!(differ == 0, "{size:?} {format:?}: {differ} of {} bytes differ", got.len());
        }
    }
}

/// On CPU adapters the output buffer is mapped directly; on GPUs it is copied into a staging
/// buffer first; a source larger than the device's largest buffer is written through the queue
/// instead of an upload buffer; an output larger than one storage binding is made in bands of
/// rows. A device without `MAPPABLE_PRIMARY_BUFFERS`, with 640 KiB buffers and 16 KiB bindings
/// takes all of those ways here (a 400 × 400 source needs a 700 KiB upload buffer, a 120 × 90
/// one 45 KiB; the 200 × 150 output takes 6–8 bands), and every buffer route gives the same
/// bytes as on the tests' own device, for RGBA and RGB.
#[test]
fn staged_queued_and_banded_transfers_agree() {
    let ctx = gpu().context();
    let limits = wgpu::Limits {
        max_buffer_size: 640 << 10,
        max_storage_buffer_binding_size: 16 << 10,
        ..ctx.adapter.limits()
    };
    let (device, queue) = pollster::block_on(ctx.adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("no mappable primary buffers, small buffers"),
        required_limits: limits,
        ..Default::default()
    }))
    .expect("a second device");
    assert!(!device.features().contains(wgpu::Features::MAPPABLE_PRIMARY_BUFFERS));
    let other = defish::Remapper::new(&defish::Context::with_device(ctx.adapter.clone(), device, queue)).unwrap();
    let mut rng = rng("staged_and_queued");
    for (w, h) in [(400, 400), (120, 90)] {
        let r = f64::from(w.min(h)) * rng.random_range(0.4..0.5);
        let c = Circle::new(f64::from(w) / 2.0 + rng.random_range(-5.0..5.0), f64::from(h) / 2.0, r);
        let m = Mapping::new(c, rng.random_range(150.0..220.0), Some((200, 150))).unwrap();
        let rgba = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
        let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        for route in [Route::Buffer, Route::Cached] {
            for (format, data) in [(PlaneFormat::Rgba8, &rgba), (PlaneFormat::Rgb8, &rgb)] {
                let channels = format.bytes_per_pixel() as usize;
                let view = View { width: w, height: h, channels, data };
                let want = gpu().remap_bytes(format, view, &m, Interp::Bilinear, Routing::Force(route)).unwrap();
                let got = other.remap_bytes(format, view, &m, Interp::Bilinear, Routing::Force(route)).unwrap();
                assert!(want == got, "{w}x{h} {m:?}: {format:?} on {route:?} differs on the other device");
            }
        }
    }
}

/// Bicubic and Lanczos-3 (geometry.md §10) against their f64 twins, case by case, 8 bits on each of
/// the three routes in turn and 16 bits: within one level (257 at 16 bits) on all but
/// [`misses_allowed`] pixels, never more than 1 (8-bit, 514 at 16 bits) off inside the circle,
/// identical on ≥ 98 % of the pixels of every 8-bit case (99.3-100 % measured), 16 bits carried.
#[test]
fn wide_kernels_match_reference() {
    let mut rng = rng("wide_kernels");
    for interp in [Interp::Bicubic, Interp::Lanczos3] {
        for case in 0..CASES / 2 {
            let (w, h, m) = random_mapping(&mut rng);
            // Lanczos-3 takes the texture and buffer routes (the cached one refuses it).
            let routes: Vec<Route> = ROUTES.into_iter().filter(|&r| r != Route::Cached || interp != Interp::Lanczos3).collect();
            let route = routes[case % routes.len()];
            let src = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
            let view = View { width: w, height: h, channels: 4, data: &src };
            let want = reference::render(view, &m, interp);
            let got = gpu().remap_routed(view, &m, interp, Routing::Force(route)).unwrap();
            let d = diff(&got, &want, 4, 1.0);
            let n = (m.view.width * m.view.height) as usize;
            let misses = ((1.0 - d.within) * n as f64).round() as usize;
            let interior_max = interior_max_diff(&got, &want, &m, (f64::from(w), f64::from(h)));
            eprintln!("{interp:?} u8 case {case} {route:?}: {misses} of {n} more than 1 level off, identical {:.4}, interior max {interior_max}", d.identical);
            assert!(misses <= misses_allowed(n) && interior_max <= 1.0, "{interp:?} case {case} {m:?}: {d:?}, interior max {interior_max}");
            // f32 against f64 weights: identical on 99.3-100 % of pixels measured.
            assert!(d.identical >= 0.98 || n < 2000, "{interp:?} case {case}: identical on {:.4}", d.identical);

            let src16 = random_image(&mut rng, w, h, 4, 65535.0, |v| v as u16);
            let view16 = View { width: w, height: h, channels: 4, data: &src16 };
            let want = reference::render(view16, &m, interp);
            let got = gpu().remap(view16, &m, interp).unwrap();
            let d = diff(&got, &want, 4, 257.0);
            let misses = ((1.0 - d.within) * n as f64).round() as usize;
            let interior_max = interior_max_diff(&got, &want, &m, (f64::from(w), f64::from(h)));
            assert!(misses <= misses_allowed(n) && interior_max <= 514.0, "{interp:?} 16-bit case {case}: {d:?}, interior max {interior_max}");
            let content: Vec<u16> = got.chunks_exact(4).filter(|p| p[3] != 0).flatten().copied().collect();
            assert!(content.iter().filter(|&&v| v % 257 != 0).count() as f64 > 0.9 * content.len() as f64, "16 bits carried");
        }
        if interp == Interp::Lanczos3 {
            let (w, h, m) = random_mapping(&mut rng);
            let src = vec![0u8; (w * h * 4) as usize];
            let view = View { width: w, height: h, channels: 4, data: &src };
            assert!(gpu().remap_routed(view, &m, interp, Routing::Force(Route::Cached)).is_err());
            assert!(gpu().remap_routed(view, &m, interp, Routing::Stream).is_ok(), "streams fall back to the buffer route");
        }
    }
}

/// Bicubic and Lanczos-3 on 8-bit planes (gray, and YUV chroma at its siting) as streams take
/// them (on a CPU adapter bicubic the cached route, Lanczos-3 the buffer route): within one
/// level of the f64 twin on all but [`misses_allowed`] samples of every case.
#[test]
fn wide_kernels_on_planes() {
    let mut rng = rng("wide_planes");
    for (case, interp) in [Interp::Bicubic, Interp::Lanczos3, Interp::Bicubic, Interp::Lanczos3].into_iter().enumerate() {
        let (w, h, m) = random_mapping(&mut rng);
        let (scale, offset) = [([1.0f32, 1.0f32], [0.0f32, 0.0f32]), ([2.0, 2.0], [-0.5, 0.0])][case % 2];
        let spec = chroma_plane(w, h, &m, scale, offset);
        let src = random_image(&mut rng, spec.width, spec.height, 1, 255.0, |v| v as u8);
        let plan = gpu().plan(&m, interp, &[spec], Routing::Stream).unwrap();
        let route = if interp == Interp::Lanczos3 { Route::Buffer } else { gpu().route_for(&spec, Routing::Stream) };
        assert!(plan.routes().all(|r| r == route), "{interp:?}: {:?}", plan.routes().collect::<Vec<_>>());
        let mut got = vec![0u8; spec.output_len()];
        gpu().run(&plan, &[&src], &mut [&mut got]).unwrap();
        let to64 = |a: [f32; 2]| DVec2::new(f64::from(a[0]), f64::from(a[1]));
        let view = View { width: spec.width, height: spec.height, channels: 1, data: &src };
        let want = reference::render_plane(view, &m, interp, Plane::new((spec.out_width, spec.out_height), to64(scale), to64(offset), 128u8));
        let misses = got.iter().zip(&want).filter(|(g, e)| g.abs_diff(**e) > 1).count();
        eprintln!("{interp:?} plane case {case}: {misses} of {} samples more than 1 level off", got.len());
        assert!(misses <= misses_allowed(got.len()), "{interp:?} plane case {case}: {misses} of {} off", got.len());
    }
}

/// Antialiasing against its f64 twin (`reference::render` with `Sampling::antialias`), case by
/// case, on outputs 2-8x smaller than their sources: 8-bit bilinear and bicubic, and 16-bit
/// bilinear, within one level (257) on all but [`misses_allowed`] pixels. (Where f32 and f64
/// put a footprint's length on either side of a whole number the two grids differ: a few
/// pixels.)
#[test]
fn antialiasing_matches_reference() {
    use defish::Sampling;
    let mut rng = rng("antialias");
    for case in 0..CASES / 2 {
        let (w, h) = (rng.random_range(200..420), rng.random_range(200..420));
        let r = rng.random_range(60.0..f64::from(w.min(h)) * 0.5);
        let c = Circle::new(rng.random_range(r..f64::from(w) - r + 1.0), rng.random_range(r..f64::from(h) - r + 1.0), r);
        let size = (rng.random_range(16..(r as u32 / 2).max(17)), rng.random_range(16..(r as u32 / 2).max(17)));
        let m = Mapping::new(c, rng.random_range(120.0..250.0), Some(size)).unwrap();
        let interp = [Interp::Bilinear, Interp::Bicubic][case % 2];
        let sampling = Sampling { interp, antialias: true };
        let src = random_image(&mut rng, w, h, 4, 255.0, |v| v as u8);
        let view = View { width: w, height: h, channels: 4, data: &src };
        let want = reference::render(view, &m, sampling);
        let got = gpu().remap_routed(view, &m, sampling, Routing::Force([Route::Texture, Route::Buffer][case % 2])).unwrap();
        let n = (m.view.width * m.view.height) as usize;
        let d = diff(&got, &want, 4, 1.0);
        let misses = ((1.0 - d.within) * n as f64).round() as usize;
        eprintln!("antialias case {case} {interp:?}: {misses} of {n} more than 1 level off, identical {:.4}", d.identical);
        assert!(misses <= misses_allowed(n), "case {case} {m:?}: {d:?}");
        let src16 = random_image(&mut rng, w, h, 4, 65535.0, |v| v as u16);
        let view16 = View { width: w, height: h, channels: 4, data: &src16 };
        let want = reference::render(view16, &m, Sampling { interp: Interp::Bilinear, antialias: true });
        let got = gpu().remap(view16, &m, Sampling { interp: Interp::Bilinear, antialias: true }).unwrap();
        let d = diff(&got, &want, 4, 257.0);
        let misses = ((1.0 - d.within) * n as f64).round() as usize;
        assert!(misses <= misses_allowed(n), "16-bit case {case}: {d:?}");
    }
}

/// Outputs past 32 MiB on the cached route (an 8192x4096 RGBA frame, 134 MB) give the buffer
/// route's bytes: on lavapipe, with the whole output one binding, eight rows (one vector of
/// invocations) next to each 32 MiB came out black from the middle of the row on, 24 rows in
/// each of two runs; the cached route's bands stop at 32 MiB.
#[test]
fn cached_outputs_past_32_mib() {
    let mut rng = rng("cached_32_mib");
    let src = random_image(&mut rng, 600, 600, 4, 255.0, |v| v as u8);
    let view = View { width: 600, height: 600, channels: 4, data: &src };
    let m = Mapping::new(Circle::new(300.0, 300.0, 300.0), 190.0, Some((8192, 4096))).unwrap();
    let run = |route| gpu().remap_bytes(PlaneFormat::Rgba8, view, &m, Interp::Bilinear, Routing::Force(route)).unwrap();
    let (cached, buffer) = (run(Route::Cached), run(Route::Buffer));
    let rows: Vec<usize> = (0..4096).filter(|&r| cached[r * 32768..(r + 1) * 32768] != buffer[r * 32768..(r + 1) * 32768]).collect();
    assert!(rows.is_empty(), "{} rows differ: {:?}", rows.len(), &rows[..rows.len().min(16)]);
}
