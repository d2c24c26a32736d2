//! Automatic image-circle detection on the CPU (geometry.md §5, the paper's section 2), made robust.
//!
//! 1. **Surround.** The four corner patches of a fisheye picture lie outside the circle; the
//!    uniform ones give the surround colour (black, or white, or anything flat) and its noise.
//! 2. **Binarise.** Each pixel's departure from the surround colour (the largest channel
//!    difference, the way a picture departs from that surround: see step 4) is thresholded with Otsu's method, lowered where needed so that a vignetted
//!    rim stays bright (to 0.3 of it at most, and never below 5σ of the surround noise; to
//!    0.15 in a second look where the first finds no rim). This runs on a reduced copy
//!    (at most [`COARSE_SIDE`] px a side); the largest connected region is the disc, which drops
//!    specks and burnt-in text outside it.
//! 3. **Tangents (eq. 1).** In each of [`ROTATIONS`] scan frames turned by `θ = m·90°/M`, the
//!    outermost disc pixels along the frame's x' and y' axes give four tangent lines
//!    `n·c ± R = t`. Turning the scan
//!    direction instead of the image, each tangent is already in image coordinates; tangents
//!    that touch the frame are not tangents (the disc is clipped there) and are dropped. The
//!    least-squares solution of the rest is the paper's average of the M estimates when none is
//!    dropped, and still defined when a clipped frame leaves only some.
//! 4. **The picture's edge.** The image circle is where the scene ends; a lit housing ring or
//!    a halo may lie beyond it. Two searches run from the seed: the outer boundary, where the
//!    light ends (`outer`: on each of [`RAYS`] rays the outermost sustained departure from
//!    the surround, then a RANSAC fit), and the picture's edge by the consensus of the rays'
//!    candidate falls, and rises into a lit ring (`rim`: a vote over centres and radii in
//!    which each ray counts once, circles that leave the picture's light outside them passed
//!    over; the rays cast again from the circle found, up to five times, while it lies
//!    away from their centre). Where the consensus circle lies inside the outer boundary
//!    about the same centre and the boundary holds it all round (by more than the fits'
//!    scatter), it is the circle and the boundary its `housing`; where the two agree, or
//!    differ and the boundary has the larger share of the rays, the boundary's fit stands;
//!    where one alone is found, it does.
//!    The supporting points' scatter is the fit's residual; where they show an ellipse (pixels
//!    that are not square), it is reported beside the circle (`fit`).
//! 5. **Refusal.** With no uniform corners, too few rim points, rim points that do not agree,
//!    light outside the circle found, or more texture beyond the circle than inside it (the
//!    edge of something in a full-frame picture's scene), there is no circle, and the caller is
//!    told why instead of being given a guess.

mod fit;
mod outer;
mod report;
mod rim;
mod seed;
mod surround;

use glam::DVec2;
use image::DynamicImage;

pub use report::overlay;

use crate::model::Circle;
use fit::{ellipse_of, visible_fraction};
use seed::seed_of;
use surround::{binarise, readable, Pixels, LOWERED};

/// Scan frames for the tangent estimate (the paper's M), each turned 90°/M from the last: 2M
/// scan directions 5.625° apart. Chosen by measurement on 12 random synthetic discs
/// (`cargo test --release --test detect more_scan -- --nocapture`): the seed centre's mean
/// error falls from 0.19 px with M = 1 to 0.04 px at M = 8 and 0.03 px at M = 16, and gains
/// under 0.01 px beyond; the cost, 2M passes over the disc's row ends, stays far below a
/// millisecond.
pub const ROTATIONS: usize = 16;
/// Rays cast from the seed centre for the rim fit.
pub const RAYS: usize = 720;
/// The binarised copy's longest side.
pub const COARSE_SIDE: u32 = 800;
/// The most times the rays are cast again from the circle they found: a seed 60 px off on a
/// stereo frame cut on two sides takes more than three casts to reach the rim (with three it
/// stops 5.9 px short; `real_frames_clipped_further`).
const ROUNDS: usize = 5;
/// The least confidence a circle is reported with.
const MIN_CONFIDENCE: f64 = 0.3;
/// How far Otsu's threshold is lowered in the look again where the first finds no rim (see
/// [`surround::LOWERED`] for the first).
const LOWERED_AGAIN: f32 = 0.15;

/// A detected image circle with the evidence for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The circle, geometry.md §1 coordinates.
    pub circle: Circle,
    /// The fraction of the rim rays inside the frame whose rim point supports the fit.
    pub confidence: f64,
    /// The fraction of the circle's circumference that lies inside the frame.
    pub rim_visible: f64,
    /// The tangent estimate (step 3), before the rim fit.
    pub seed: Circle,
    /// Rim points that support the fit.
    pub inliers: Vec<DVec2>,
    /// Rim points rejected by the fit (dark content at the rim, specks, clipping).
    pub outliers: Vec<DVec2>,
    /// The root-mean-square distance of the supporting rim points from the circle, px.
    pub residual: f64,
    /// The rim as an ellipse, where it is measurably one (sensor pixels that are not square,
    /// a calibration's affine terms); `circle` is still the circle that `--circle` takes.
    pub ellipse: Option<Ellipse>,
    /// The housing ring's outer edge (or a halo's end) about the circle, where one is seen: a
    /// lit barrel between the picture and the surround lies outside the picture's edge.
    pub housing: Option<Circle>,
    /// The surround colour (RGB, 0–1).
    pub surround: [f32; 3],
}

/// An image circle drawn slightly out of round: centre, semi-axes (px) and the direction of
/// the major axis (degrees from the x axis towards +y, clockwise on the screen, in [0, 180)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    pub cx: f64,
    pub cy: f64,
    pub major: f64,
    pub minor: f64,
    pub angle_deg: f64,
}

/// Why no circle was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoCircle {
    /// The image is too small to look at.
    #[error("the image is too small ({0}x{1}) to find a circle in")]
    TooSmall(u32, u32),
    /// No flat surround in the corners: a full-frame picture or an ordinary photo.
    #[error("the corners show no uniform surround around a picture circle")]
    NoSurround,
    /// Nothing stands out from the surround.
    #[error("nothing in the image stands out from its surround")]
    NoContent,
    /// The bright region does not have a circle's rim.
    #[error("{0}")]
    NoRim(String),
}

/// The paper's estimate alone (steps 1–3): the four tangents of the disc in each of
/// `rotations` scan frames (the paper's M, turned by 90°/M each), turned back and averaged,
/// with no rim fit. [`detect`] starts from it with [`ROTATIONS`].
pub fn tangent_seed(img: &DynamicImage, rotations: usize) -> Result<Circle, NoCircle> {
    let img = readable(img);
    let px = Pixels::new(&img);
    seed_of(&binarise(&px, LOWERED)?, rotations.max(1))
}

/// The image circles of a dual-fisheye frame (geometry.md §11): [`detect`] in the left half (the front
/// lens) and in the right half (the back lens), both in the frame's coordinates; on failure,
/// which half (`true` for the back) and why.
pub fn detect_dual(img: &DynamicImage) -> Result<(Detection, Detection), (bool, NoCircle)> {
    let split = img.width() / 2;
    // A circle fitted to the rim seen in one half but centred outside it, or on its edge, is
    // one circle across the frame (a single fisheye picture), not one of two side by side
    // (whose centres lie a radius or so inside their halves).
    let within = |d: Detection, width: u32, back: bool| {
        let c = d.circle;
        let margin = c.radius / 4.0;
        if c.cx >= margin && c.cx <= f64::from(width) - margin {
            return Ok(d);
        }
        let at = if back { c.cx + f64::from(split) } else { c.cx };
        Err((back, NoCircle::NoRim(format!(
            "the rim seen there fits a circle centred outside that half or on its edge, ({at:.2}, {:.2}) r {:.2} in the frame: one picture across the frame, not two side by side",
            c.cy, c.radius
        ))))
    };
    let front = detect(&img.crop_imm(0, 0, split, img.height())).map_err(|e| (false, e))?;
    let front = within(front, split, false)?;
    let back = detect(&img.crop_imm(split, 0, img.width() - split, img.height())).map_err(|e| (true, e))?;
    let mut back = within(back, img.width() - split, true)?;
    let dx = f64::from(split);
    back.circle.cx += dx;
    back.seed.cx += dx;
    for p in back.inliers.iter_mut().chain(back.outliers.iter_mut()) {
        p.x += dx;
    }
    if let Some(h) = back.housing.as_mut() {
        h.cx += dx;
    }
    Ok((front, back))
}

/// The two circles of a frame about twice as wide as tall (16:9 to 2.4:1: a 360° camera's or a
/// stereo rig's two lenses side by side) where each half shows one with confidence (0.5) and
/// the two are within 10 % of one size: a frame in which one circle is not found may be such a
/// pair.
pub fn two_circles(img: &DynamicImage) -> Option<(Circle, Circle)> {
    let aspect = f64::from(img.width()) / f64::from(img.height().max(1));
    if !(1.7..=2.4).contains(&aspect) {
        return None;
    }
    let (f, b) = detect_dual(img).ok()?;
    let (rf, rb) = (f.circle.radius, b.circle.radius);
    (f.confidence >= 0.5 && b.confidence >= 0.5 && (rf - rb).abs() <= 0.1 * rf.max(rb)).then_some((f.circle, b.circle))
}

/// The other circle of such a pair where `c`, found as the frame's one circle, lies in one half
/// of it: `c` is then one lens of two.
pub fn beside(img: &DynamicImage, c: &Circle) -> Option<Circle> {
    let split = f64::from(img.width()) / 2.0;
    let in_half = c.cx + 0.95 * c.radius <= split || c.cx - 0.95 * c.radius >= split;
    let (f, b) = in_half.then(|| two_circles(img)).flatten()?;
    if rim::same_circle(&f, c) {
        Some(b)
    } else {
        rim::same_circle(&b, c).then_some(f)
    }
}

/// How an error says that a frame holds two circles side by side (empty where it does not).
pub fn said_of_two(two: Option<(Circle, Circle)>) -> String {
    two.map_or(String::new(), |(f, b)| {
        format!(
            "; the frame holds two circles side by side, ({:.2}, {:.2}) r {:.2} and ({:.2}, {:.2}) r {:.2}: a dual-fisheye frame takes --dual, a stereo pair --stereo",
            f.cx, f.cy, f.radius, b.cx, b.cy, b.radius
        )
    })
}

/// Whether the outer boundary `outer` lies about the picture's edge `edge` as a housing ring or
/// a halo does: about the same centre (within 5 % of the radius), larger by more than the
/// fits' scatter (0.4 % of the radius, 1.5 px at least) but by less than 15 %, and holding it
/// all round (to that scatter): an edge that crosses the boundary is another circle, not the
/// picture inside its ring.
fn lies_about(outer: &Circle, edge: &Circle) -> bool {
    let off = (outer.cx - edge.cx).hypot(outer.cy - edge.cy);
    let scatter = (0.004 * outer.radius).max(1.5);
    off < 0.05 * outer.radius && edge.radius < outer.radius - scatter && edge.radius > 0.85 * outer.radius && edge.radius + off < outer.radius + scatter
}

/// Finds the image circle of a fisheye picture.
///
/// On a white surround (a print, a page the picture was laid on) the camera's own dark
/// surround may lie between the picture and the white: the white's edge is then the housing,
/// and the picture's edge is found inside it against the dark band. Where no rim is found, the
/// picture is looked at once more with its disc binarised lower (a strong vignette over dark
/// content at the rim). A circle with more texture beyond it than inside it is refused (see
/// [`NoCircle::NoRim`]'s reasons).
pub fn detect(img: &DynamicImage) -> Result<Detection, NoCircle> {
    // Where no rim is found, the disc may have been cut short: a strong vignette over dark
    // content at the rim leaves the region above the lowered threshold a part of the picture,
    // and its seed tens of pixels off, beyond the vote's reach. One more look, from the region
    // above half that threshold; the first look's reason stands if it finds nothing either.
    let d = match picture_edge(img) {
        Err(NoCircle::NoRim(why)) => look(img, LOWERED_AGAIN).map_err(|_| NoCircle::NoRim(why))?,
        other => other?,
    };
    // A picture's edge has the scene inside it and a surround, a ring or a halo, all smooth,
    // outside; where the light beyond the circle is the more textured (a full-frame picture
    // whose sky or wall was taken for the surround), the circle is the edge of something in the
    // scene.
    if let Some((inside, outside)) = texture_across(&readable(img), &d.circle, d.housing.as_ref().unwrap_or(&d.circle)) {
        if outside > TEXTURE_BEYOND * inside && outside > TEXTURE_FLOOR {
            return Err(NoCircle::NoRim(format!(
                "the best circle, ({:.2}, {:.2}) r {:.2}, has more texture beyond it than inside it ({:.1} against {:.1} levels a pixel): the edge of something in the scene rather than of a picture; a full-frame picture has no circle (a full-frame fisheye: name its lens with --lens-profile or --calib)",
                d.circle.cx, d.circle.cy, d.circle.radius, outside * 255.0, inside * 255.0
            )));
        }
    }
    Ok(d)
}

/// How many times more textured than the picture inside it the light beyond a circle may be.
const TEXTURE_BEYOND: f32 = 1.5;
/// The texture a surround's noise gives (0–1 a pixel, along the circle): the real frames'
/// surrounds, JPEG, show 0.13-0.27 levels of 255 beyond their circles.
const TEXTURE_FLOOR: f32 = 0.35 / 255.0;

/// The level from which a sample is taken to be clipped.
const CLIPPED: f32 = 0.98;

/// The texture just inside circle `c` (91-97 % of its radius) and just beyond `outer` (the
/// circle itself, or the housing about it: 103-109 % of its radius): the level's change along
/// the circle (the mean of the channels, 1 px either way; clipped samples left out), so that a
/// concentric step (a halo's end, a ring's shading) counts for little; of 72 sectors of 5°,
/// each the median of its samples, the median over the sectors that lie in the frame, where
/// at least six do on both sides.
fn texture_across(img: &DynamicImage, c: &Circle, outer: &Circle) -> Option<(f32, f32)> {
    let px = Pixels::new(img);
    let (w, h) = (f64::from(px.width), f64::from(px.height));
    let level = |p: DVec2| {
        let rgb = surround::rgb_at(&px, p);
        (rgb[0] + rgb[1] + rgb[2]) / 3.0
    };
    let band = |c: &Circle, radii: [f64; 4]| {
        let mut sectors = Vec::new();
        for s in 0..72 {
            let mut g = Vec::with_capacity(32);
            for k in 0..8 {
                let a = (f64::from(s) * 5.0 + (f64::from(k) + 0.5) * 5.0 / 8.0).to_radians();
                let (out, along) = (DVec2::new(a.cos(), a.sin()), DVec2::new(-a.sin(), a.cos()));
                for f in radii {
                    let p = DVec2::new(c.cx, c.cy) + f * c.radius * out;
                    if p.x > 1.5 && p.y > 1.5 && p.x < w - 1.5 && p.y < h - 1.5 {
                        let (ahead, behind) = (level(p + along), level(p - along));
                        // A clipped highlight (a sky blown out) says nothing of texture.
                        if ahead.max(behind) < CLIPPED {
                            g.push(0.5 * (ahead - behind).abs());
                        }
                    }
                }
            }
            if g.len() >= 16 {
                sectors.push(surround::median(&mut g));
            }
        }
        (sectors.len() >= 6).then(|| surround::median(&mut sectors))
    };
    Some((band(c, [0.91, 0.93, 0.95, 0.97])?, band(outer, [1.03, 1.05, 1.07, 1.09])?))
}

/// The picture's edge: [`look`], and a second look where a white surround lies beyond
/// the camera's own dark one.
fn picture_edge(img: &DynamicImage) -> Result<Detection, NoCircle> {
    let d = look(img, LOWERED)?;
    let level = d.surround.iter().sum::<f32>() / 3.0;
    let Some(band) = (level > 0.6).then(|| dark_band_inside(&readable(img), &d.circle, 0.3 * level)).flatten() else {
        return Ok(d);
    };
    // The picture as the camera wrote it: black beyond the white's edge, or else (where the
    // band is grey enough to be its own step against black) the band's colour.
    let c = d.circle;
    let mut copy = DynamicImage::ImageRgb16(img.to_rgb16());
    for fill in [[0.0; 3], band] {
        let fill = image::Rgb(fill.map(|v| (v.clamp(0.0, 1.0) * 65535.0).round() as u16));
        for (x, y, p) in copy.as_mut_rgb16().expect("an RGB16 copy").enumerate_pixels_mut() {
            if (f64::from(x) + 0.5 - c.cx).hypot(f64::from(y) + 0.5 - c.cy) > c.radius {
                *p = fill;
            }
        }
        match look(&copy, LOWERED) {
            Ok(inner)
                if (inner.circle.cx - c.cx).hypot(inner.circle.cy - c.cy) < 0.05 * c.radius
                    && (0.85 * c.radius..0.995 * c.radius).contains(&inner.circle.radius) =>
            {
                return Ok(Detection { housing: Some(c), surround: d.surround, ..inner });
            }
            _ => {}
        }
    }
    Ok(d)
}

/// The colour of the band just inside circle `c` (96-99.5 % of its radius, the median of each
/// channel), where it is dark all round the frame's part of it: the median level under `dark`.
fn dark_band_inside(img: &DynamicImage, c: &Circle, dark: f32) -> Option<[f32; 3]> {
    let px = Pixels::new(img);
    let (w, h) = (f64::from(px.width), f64::from(px.height));
    let mut samples: [Vec<f32>; 4] = Default::default();
    for k in 0..360 {
        let a = f64::from(k).to_radians();
        for f in [0.96, 0.97, 0.98, 0.99, 0.995] {
            let p = DVec2::new(c.cx + f * c.radius * a.cos(), c.cy + f * c.radius * a.sin());
            if p.x > 0.5 && p.y > 0.5 && p.x < w - 0.5 && p.y < h - 0.5 {
                let rgb = surround::rgb_at(&px, p);
                for (v, s) in rgb.iter().chain([(rgb[0] + rgb[1] + rgb[2]) / 3.0].iter()).zip(&mut samples) {
                    s.push(*v);
                }
            }
        }
    }
    let [r, g, b, mut level] = samples;
    if level.len() < 100 || surround::median(&mut level) >= dark {
        return None;
    }
    Some([r, g, b].map(|mut v| surround::median(&mut v)))
}

/// One look for the circle: steps 1-4 of the module's note, the disc binarised at Otsu's
/// threshold lowered to the share `lowered` of it.
fn look(img: &DynamicImage, lowered: f32) -> Result<Detection, NoCircle> {
    let img = readable(img);
    let px = Pixels::new(&img);
    let b = binarise(&px, lowered)?;
    let seed = seed_of(&b, ROTATIONS)?;
    let (coarse, bg, region, area) = (&b.coarse, b.bg, &b.region, b.area);

    // Step 4: the picture's edge, by consensus of the rays' candidates.
    // The disc's cells (centres, full-resolution pixels), for the test that a circle holds it:
    // at most 5 % of them beyond the circle by two cells.
    let f = f64::from(coarse.factor);
    let cells: Vec<DVec2> = region
        .iter()
        .enumerate()
        .filter(|(_, &m)| m)
        .map(|(k, _)| DVec2::new((k as u32 % coarse.width) as f64 + 0.5, (k as u32 / coarse.width) as f64 + 0.5) * f)
        .collect();
    let beyond = |c: &Circle, reach: f64| {
        let centre = DVec2::new(c.cx, c.cy);
        cells.iter().filter(|p| (**p - centre).length() > reach + 2.0 * f + 2.0).count()
    };
    // The vote asks this of a few dozen circles: a sample of the cells, evenly spread, tells.
    let every = cells.len().div_ceil(40_000).max(1);
    let some: Vec<DVec2> = cells.iter().step_by(every).copied().collect();
    let encloses = |c: &Circle| {
        let (centre, reach) = (DVec2::new(c.cx, c.cy), c.radius * 1.02 + 2.0 * f + 2.0);
        let out = some.iter().filter(|p| (**p - centre).length_squared() > reach * reach).count();
        (out * every) as f64 <= 0.05 * area as f64
    };
    // Step 4a, the outer boundary (where the light ends), and step 4b, the picture's edge (by
    // consensus of the rays' candidates): the two read the picture independently, side by side.
    let (outer, rays) = std::thread::scope(|s| {
        let outer = s.spawn(|| outer::boundary(&px, &b, &seed));
        let rays = rim::cast(&px, &bg, b.full_sigma, &seed);
        (outer.join().expect("the outer boundary's thread panicked"), rays)
    });
    // Rays again from the circle a vote found where it lies away from the centre the rays were
    // cast from (by 2 % of the radius in centre, 5 % in radius): a seed misled by content at
    // the rim, or by a disc clipped on several sides, casts its rays off-centre, across the rim
    // at a slant; from a seed far off, each cast comes closer ([`ROUNDS`] at most). Where the
    // rays from there find the same circle with less support (a soft rim, crossed at other
    // points), or after the first cast any circle with less, the better-supported stands.
    let edge = rim::vote(&rays, 0.1, &encloses).map(|first| {
        let mut best = first;
        let mut from = seed;
        for round in 0..ROUNDS {
            let c = best.circle;
            if (c.cx - from.cx).hypot(c.cy - from.cy) <= 0.02 * c.radius && (c.radius - from.radius).abs() <= 0.05 * c.radius {
                break;
            }
            from = c;
            match rim::vote(&rim::cast(&px, &bg, b.full_sigma, &c), 0.05, &encloses) {
                Some(again) if again.confidence < best.confidence && (round > 0 || rim::same_circle(&again.circle, &c)) => break,
                Some(again) => best = again,
                None => break,
            }
        }
        best
    });
    let edge = edge.filter(|e| e.confidence >= MIN_CONFIDENCE);
    // The two weighed: the picture's edge where the outer boundary is not found, or lies about
    // it (a housing ring or a halo outside the picture, however thin, reported as the
    // housing); the outer boundary where the two agree (its fit is the finer on a crisp rim)
    // or where they are different circles and it has the greater share of the rays.
    let (circle, inliers, outliers, confidence, housing) = match (outer, edge) {
        (Err(why), None) => return Err(NoCircle::NoRim(why)),
        (Err(_), Some(e)) => (e.circle, e.inliers, e.outliers, e.confidence, e.housing),
        (Ok((c, i, o, conf)), None) => (c, i, o, conf, None),
        (Ok((c, i, o, conf)), Some(e)) => {
            let off = (c.cx - e.circle.cx).hypot(c.cy - e.circle.cy);
            let agree = off < 0.01 * c.radius && (c.radius - e.circle.radius).abs() < 0.01 * c.radius;
            if lies_about(&c, &e.circle) {
                (e.circle, e.inliers, e.outliers, e.confidence, e.housing.or(Some(c)))
            } else if agree || conf >= e.confidence {
                (c, i, o, conf, None)
            } else {
                (e.circle, e.inliers, e.outliers, e.confidence, e.housing)
            }
        }
    };
    let rim_visible = visible_fraction(&circle, px.width, px.height);
    if confidence < MIN_CONFIDENCE {
        return Err(NoCircle::NoRim(format!(
            "only {:.0} % of the rim rays agree on one circle",
            confidence * 100.0
        )));
    }
    // The region must look like a disc: mostly inside the circle (or its housing ring).
    let reach = housing.map_or(circle.radius, |h| h.radius);
    let outside = beyond(&circle, reach);
    if outside as f64 > 0.05 * area as f64 {
        return Err(NoCircle::NoRim(format!(
            "{:.0} % of the bright region lies outside the best circle",
            outside as f64 / area as f64 * 100.0
        )));
    }
    // The scatter of the supporting points about the circle.
    let residual = (inliers.iter().map(|&p| fit::residual(&circle, p).powi(2)).sum::<f64>() / inliers.len().max(1) as f64).sqrt();
    let ellipse = ellipse_of(&inliers, &circle);
    Ok(Detection { circle, confidence, rim_visible, seed, inliers, outliers, residual, ellipse, housing, surround: bg.colour })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring about the picture holds it; an edge 12 px off-centre that crosses the boundary
    /// (a stereo frame cut on the left: the edge (319.1, 309.5) r 374.6 inside the boundary
    /// (307.1, 309.1) r 384.2, found right) is not the picture inside its ring.
    #[test]
    fn a_housing_holds_the_picture() {
        let outer = Circle::new(307.1, 309.1, 384.2);
        assert!(lies_about(&outer, &Circle::new(307.5, 309.0, 379.5)));
        assert!(!lies_about(&outer, &Circle::new(319.1, 309.5, 374.6)));
        // The same circle twice, and a circle far inside, are not a picture in its ring.
        assert!(!lies_about(&outer, &Circle::new(307.1, 309.1, 383.5)));
        assert!(!lies_about(&outer, &Circle::new(307.1, 309.1, 300.0)));
    }
}
