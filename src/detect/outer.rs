//! Step 4a: the outer boundary, where the light ends: on each ray the outermost sustained
//! departure from the surround (a dim housing ring included), found on the reduced copy first,
//! then on a full-resolution profile against the surround's level and noise on that ray; a
//! RANSAC circle fit with a least-squares polish keeps the rim points that agree, and a ring
//! seen on part of the rim only is told by a consistent gap outside the steepest edges' circle.
//! Where a housing ring or a halo lies outside the picture this is their edge, not the
//! picture's: [`super::rim`] finds that, and [`super::detect`] weighs the two.

use glam::DVec2;

use super::fit::{fit_circle, residual};
use super::surround::{median, rgb_at, Background, Binarised, Pixels};
use super::RAYS;
use crate::model::Circle;

/// The first of three consecutive samples above `tau`, marching inward from `start` to `lo`.
fn march(at: impl Fn(f64) -> f32, tau: f32, start: f64, lo: f64, step: f64) -> Option<f64> {
    let mut t = start;
    let mut run = 0;
    while t > lo {
        if at(t) > tau {
            run += 1;
            if run == 3 {
                return Some(t + 2.0 * step);
            }
        } else {
            run = 0;
        }
        t -= step;
    }
    None
}


/// Samples across a ray that the rim profile averages on each side of it (perpendicular,
/// [`ACROSS_STEP`] px apart; with the bilinear footprint they cover about 5 px).
const ACROSS: i32 = 1;
const ACROSS_STEP: f64 = 1.5;
/// The profile's step along a ray, px.
const STEP: f64 = 0.5;
/// The smallest departure from the surround that counts as light (3 levels of 255): a clean
/// synthetic surround has no noise to scale a threshold by.
const LEAST_DEPARTURE: f32 = 3.0 / 255.0;

/// One ray's radial profile at full resolution, sampled every [`STEP`] px inward from radius
/// `outer`: how far the colour averaged across the ray departs from the surround. The average
/// is taken before the departure, so noise averages out instead of adding up, and a faint rim
/// (a dim housing ring, a vignetted edge) stands out of a noisy surround. Samples are taken as
/// far in as they are asked for.
struct Profile<'a> {
    px: &'a Pixels<'a>,
    bg: Background,
    c: DVec2,
    u: DVec2,
    outer: f64,
    values: Vec<f32>,
}

impl<'a> Profile<'a> {
    fn new(px: &'a Pixels<'a>, bg: Background, c: DVec2, u: DVec2, outer: f64) -> Self {
        Self { px, bg, c, u, outer, values: Vec::new() }
    }

    fn t(&self, i: usize) -> f64 {
        self.outer - STEP * i as f64
    }

    /// The index of the first sample at or inside radius `t`, with the samples up to it taken.
    fn index(&mut self, t: f64) -> usize {
        let i = ((self.outer - t) / STEP).ceil().max(0.0) as usize;
        let v = DVec2::new(-self.u.y, self.u.x);
        while self.values.len() <= i {
            let p = self.c + self.u * self.t(self.values.len());
            let mut acc = [0f32; 3];
            for k in -ACROSS..=ACROSS {
                for (a, x) in acc.iter_mut().zip(rgb_at(self.px, p + v * (ACROSS_STEP * f64::from(k)))) {
                    *a += x;
                }
            }
            self.values.push(self.bg.departure(acc.map(|a| a / (2 * ACROSS + 1) as f32)));
        }
        i
    }

    /// The median of the samples between radii `a > b`.
    fn median(&mut self, a: f64, b: f64) -> f32 {
        let (i, j) = (self.index(a), self.index(b));
        median(&mut self.values[i..=j].to_vec())
    }

    /// The outermost radius from `from` inward (to `to`) where three consecutive samples stand
    /// above `tau`.
    fn march(&mut self, tau: f32, from: f64, to: f64) -> Option<f64> {
        let (i0, i1) = (self.index(from), self.index(to));
        let mut run = 0;
        for i in i0..=i1 {
            if self.values[i] > tau {
                run += 1;
                if run == 3 {
                    return Some(self.t(i - 2));
                }
            } else {
                run = 0;
            }
        }
        None
    }
}

/// How far the ray from `c` along `u` stays inside the frame (with a pixel's margin for the
/// bilinear sample).
fn frame_exit(px: &Pixels<'_>, c: DVec2, u: DVec2) -> f64 {
    let (w, h) = (f64::from(px.width), f64::from(px.height));
    let mut exit = f64::INFINITY;
    for (uc, cc, size) in [(u.x, c.x, w), (u.y, c.y, h)] {
        if uc > 1e-12 {
            exit = exit.min((size - 1.0 - cc) / uc);
        } else if uc < -1e-12 {
            exit = exit.min((1.0 - cc) / uc);
        }
    }
    exit
}

/// Step 4 on one ray: the rim point along direction `u` from `c`, searching radii `lo..hi`.
/// The rim is where the light ends: the outermost sustained departure from the surround. It is
/// found on the binarised copy first (in steps of half its pixel), then on the full-resolution
/// profile in a window around that, against the surround level and noise measured on the same
/// profile just outside the window (so a surround that is grey, noisy or JPEG-blocky sets its
/// own threshold) and at least a tenth of the rim's contrast (so a glow is passed over). From
/// there the profile is followed inward while it still rises steeply (up a rim that is soft,
/// blurred or fading into a halo, at most `soft` px), and the rim is placed to a
/// fraction of a pixel at the mid level between the surround and the level reached (so
/// vignetting does not move it). `None` when the ray leaves the frame while still inside the
/// picture (clipped), or finds no crossing.
fn rim_on_ray(px: &Pixels<'_>, b: &Binarised, c: DVec2, u: DVec2, (lo, hi): (f64, f64), soft: f64) -> Option<f64> {
    let start = hi.min(frame_exit(px, c, u));
    if start <= lo + 8.0 {
        return None;
    }
    let f = f64::from(b.coarse.factor);
    let tcc = march(|t| b.coarse_distance(c + u * t), b.coarse_tau, start, lo, f / 2.0)?;
    let (from, to) = ((tcc + 2.0 * f + 2.0).min(start), (tcc - 2.0 * f - 4.0).max(lo));
    // The window, and 8 px beyond it for the surround.
    let mut profile = Profile::new(px, b.bg, c, u, (from + 8.0).min(start));
    // The surround on this ray: the profile's level and noise beyond the window; where the
    // frame ends first, the corners' pixel noise halved (the profile averages about four
    // pixels' worth).
    let n_out = profile.index(from);
    let (level, noise) = if n_out >= 8 {
        let mut v = profile.values[..n_out].to_vec();
        let m = median(&mut v);
        let mut dev: Vec<f32> = v.iter().map(|v| (v - m).abs()).collect();
        (m, median(&mut dev) * 1.4826)
    } else {
        (0.0, b.full_sigma / 2.0)
    };
    let tau = (level + (5.0 * noise).max(LEAST_DEPARTURE)).min(b.otsu.max(level + LEAST_DEPARTURE));
    let mut tc = profile.march(tau, from, to)?;
    if tc >= from - 0.25 && from < start {
        // Light already where the window starts: the coarse guess was short; search the
        // whole ray.
        profile = Profile::new(px, b.bg, c, u, start);
        tc = profile.march(tau, start, lo)?;
    }
    if tc >= start - 0.25 {
        // Light already where the ray leaves the frame: the rim is beyond it (clipped).
        return None;
    }
    // A glow or a halo outside the rim (scattered light, a lens flare, JPEG ringing) departs
    // from the surround too, but faintly for the rim's contrast: the rim is where the profile
    // first reaches a tenth of the highest level within `soft` px inside (a housing ring's
    // step is all of its own level, the ring being wider than that).
    // Where that moves the rim inward, it is looked for again from there (a long glow).
    let (mut tc, mut tau) = (tc, tau);
    for _ in 0..3 {
        let (i, j) = (profile.index(tc), profile.index((tc - soft).max(lo)));
        let peak = profile.values[i..=j].windows(4).map(|w| w.iter().copied().fold(f32::MAX, f32::min)).fold(level, f32::max);
        tau = tau.max(level + 0.1 * (peak - level));
        let next = profile.march(tau, tc + STEP, (tc - soft).max(lo))?;
        let moved = next < tc - 1.0;
        tc = next;
        if !moved {
            break;
        }
    }
    // Up the rim, a pixel at a time (2 px medians), while it still rises by more than the noise
    // could make it and by at least a quarter of its steepest rise so far: a rim blurred or
    // vignetted into the surround, or a glow into a sharp edge, rises over several pixels and
    // is followed to its top; a sharp rim stops at once, before content just inside it.
    let rise = (2.0 * noise).max(LEAST_DEPARTURE / 4.0);
    let mut top = tc - 1.0;
    let mut inner = profile.median(top, top - 2.0);
    let mut steepest = (inner - profile.median(tc + 2.0, tc)) / 2.0;
    while top > (tc - soft).max(lo) {
        let next = profile.median(top - 1.0, top - 3.0);
        let slope = next - inner;
        if slope <= rise.max(0.25 * steepest) {
            break;
        }
        steepest = steepest.max(slope);
        (top, inner) = (top - 1.0, next);
    }
    let outer = if (tc + 2.0).min(start) > tc + 0.5 { profile.median((tc + 6.0).min(start), (tc + 2.0).min(start)) } else { level };
    if inner - outer < (tau - level) * 0.5 {
        return None;
    }
    let mid = (inner + outer) / 2.0;
    let (i0, i1) = (profile.index(tc + 2.5).max(1), profile.index(top - 2.0));
    (i0..=i1).find(|&i| profile.values[i] >= mid && profile.values[i - 1] < mid).map(|i| {
        let (a, b) = (profile.values[i - 1], profile.values[i]);
        profile.t(i - 1) - STEP * f64::from((mid - a) / (b - a))
    })
}

/// Circle through three points; `None` when they are (nearly) on a line.
fn circle3(a: DVec2, b: DVec2, c: DVec2) -> Option<Circle> {
    let d = 2.0 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
    if d.abs() < 1e-9 {
        return None;
    }
    let (a2, b2, c2) = (a.length_squared(), b.length_squared(), c.length_squared());
    let x = (a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d;
    let y = (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d;
    let centre = DVec2::new(x, y);
    Some(Circle::new(x, y, (a - centre).length()))
}


/// RANSAC over the rim points, then a least-squares polish on the inliers.
fn robust_fit(points: &[DVec2], seed: Circle) -> (Circle, Vec<bool>) {
    let tol = |c: &Circle| (0.004 * c.radius).max(1.5);
    let count = |c: &Circle| points.iter().filter(|&&p| residual(c, p) < tol(c)).count();
    let mut best = (count(&seed), seed);
    // A fixed-seed generator: the same picture always gives the same circle.
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    let n = points.len();
    for _ in 0..400 {
        let (i, j, k) = (next(n), next(n), next(n));
        if i == j || j == k || i == k {
            continue;
        }
        let Some(c) = circle3(points[i], points[j], points[k]) else { continue };
        if !(c.radius > seed.radius * 0.5 && c.radius < seed.radius * 1.5) {
            continue;
        }
        let s = count(&c);
        if s > best.0 {
            best = (s, c);
        }
    }
    // Polish: least squares on the inliers. A real rim is soft and its points scatter more than
    // a synthetic one's, so the band widens to three robust standard deviations of the
    // residuals near the circle, within 1 % of the radius.
    let mut c = best.1;
    let mut band = tol(&c);
    for _ in 0..5 {
        let inl: Vec<DVec2> = points.iter().copied().filter(|&p| residual(&c, p) < band).collect();
        if inl.len() < 3 {
            break;
        }
        c = fit_circle(&inl, c);
        let mut near: Vec<f32> = points
            .iter()
            .map(|&p| residual(&c, p) as f32)
            .filter(|&r| f64::from(r) < 0.02 * c.radius)
            .collect();
        if near.len() >= 3 {
            let sigma = f64::from(median(&mut near)) * 1.4826;
            band = (3.0 * sigma).min(0.01 * c.radius).max(tol(&c));
        }
    }
    let mask = points.iter().map(|&p| residual(&c, p) < band).collect();
    (c, mask)
}


/// The steepest rise from the surround into the picture along a ray on the reduced copy
/// (radii `lo..hi`): the picture's own edge, where a housing ring lies outside it.
fn steepest_edge(b: &Binarised, c: DVec2, u: DVec2, lo: f64, hi: f64) -> Option<f64> {
    let f = f64::from(b.coarse.factor);
    let step = f / 2.0;
    let d: Vec<f32> = (0..).map(|k| hi - step * f64::from(k)).take_while(|&t| t > lo).map(|t| b.coarse_distance(c + u * t)).collect();
    (2..d.len().saturating_sub(2))
        .map(|i| (i, d[i + 2] - d[i - 2]))
        .filter(|&(_, rise)| rise > b.coarse_tau)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| hi - step * i as f64)
}

/// Step 4's rays: the rim points on [`RAYS`] rays cast from `around`'s centre whose rim point
/// (at `around`'s radius) is inside the frame, searching from a fifth of the radius outside it
/// to a fifth inside; the steepest edge on each of those rays; and how many rays were cast.
fn rim_points(px: &Pixels<'_>, b: &Binarised, around: &Circle) -> (Vec<DVec2>, Vec<DVec2>, usize) {
    let centre = DVec2::new(around.cx, around.cy);
    let margin = 0.2 * around.radius + 3.0 * f64::from(b.coarse.factor);
    let (lo, hi) = ((around.radius - margin).max(1.0), around.radius + margin);
    // How far a soft rim may rise: 1.5 % of the radius, at least 8 px.
    let soft = (0.015 * around.radius).max(8.0);
    let (mut points, mut edges) = (Vec::new(), Vec::new());
    let mut in_frame = 0usize;
    for k in 0..RAYS {
        let a = k as f64 / RAYS as f64 * std::f64::consts::TAU;
        let u = DVec2::new(a.cos(), a.sin());
        let rim = centre + u * around.radius;
        let inside = rim.x > 1.0 && rim.y > 1.0 && rim.x < f64::from(px.width) - 1.0 && rim.y < f64::from(px.height) - 1.0;
        if !inside {
            continue;
        }
        in_frame += 1;
        if let Some(t) = rim_on_ray(px, b, centre, u, (lo, hi), soft) {
            points.push(centre + u * t);
        }
        if let Some(t) = steepest_edge(b, centre, u, lo, hi.min(frame_exit(px, centre, u))) {
            edges.push(centre + u * t);
        }
    }
    (points, edges, in_frame)
}

/// A housing ring that the rim points show on part of the rim only (lit on one side, too
/// faint on the other, where the rays find the picture's own edge): the fit of those mixed
/// points is a circle shifted between the two. The ring and the picture share their centre,
/// so where at least a fifth of the rays find the rim outside the picture's edge circle by a
/// consistent gap, the circle is the ring's: the edge circle's centre and the rays' median
/// distance on the ring, supported by the rim points on the ring or on the picture's edge.
/// `None` when the rim points show no such ring, or where the ring and its picture explain no
/// more rays than the fit alone (`supported` of them).
fn partial_ring(points: &[DVec2], edges: &[DVec2], (fitted, supported): (&Circle, usize), in_frame: usize, f: f64) -> Option<(Circle, Vec<bool>)> {
    if edges.len() < 12 {
        return None;
    }
    let (edge, _) = robust_fit(edges, *fitted);
    let centre = DVec2::new(edge.cx, edge.cy);
    let gap = |p: DVec2| (p - centre).length() - edge.radius;
    let least = (2.0 * f).max(3.0);
    let ring: Vec<usize> = (0..points.len()).filter(|&k| gap(points[k]) > least).collect();
    if (ring.len() as f64) < 0.2 * in_frame as f64 {
        return None;
    }
    let mut gaps: Vec<f32> = ring.iter().map(|&k| gap(points[k]) as f32).collect();
    let g = f64::from(median(&mut gaps));
    let mut dev: Vec<f32> = gaps.iter().map(|&v| (f64::from(v) - g).abs() as f32).collect();
    if f64::from(median(&mut dev)) * 1.4826 > (2.0 * f).max(0.25 * g) {
        return None;
    }
    let mut radii: Vec<f32> = ring.iter().map(|&k| (points[k] - centre).length() as f32).collect();
    let circle = Circle::new(edge.cx, edge.cy, f64::from(median(&mut radii)));
    let tol = (0.004 * circle.radius).max(1.5).max(f);
    let on = |c: &Circle, p: DVec2| residual(c, p) < tol;
    let mask: Vec<bool> = points.iter().map(|&p| on(&circle, p) || on(&edge, p)).collect();
    // Only where the ring and its picture explain more rays than the fit alone.
    (mask.iter().filter(|&&m| m).count() > supported).then_some((circle, mask))
}

/// The outer boundary about `seed`: the circle, its supporting and rejected rim points, and the
/// share of the rays inside the frame that support it.
pub(super) fn boundary(px: &Pixels<'_>, b: &Binarised, seed: &Circle) -> Result<(Circle, Vec<DVec2>, Vec<DVec2>, f64), String> {
    let (points, edges, in_frame) = rim_points(px, b, seed);
    if points.len() < 12 {
        return Err(format!("only {} rim points were found on {in_frame} rays inside the frame", points.len()));
    }
    let (mut circle, mut mask) = robust_fit(&points, *seed);
    // Rays again from the fitted centre where it moved from the seed's by more than 1 % of the
    // radius: a seed pulled aside by a rim that the binarised copy holds only in part (a housing
    // ring lit on one side) casts its rays obliquely across the rim, their windows off-centre.
    let (mut points, mut edges, mut in_frame) = (points, edges, in_frame);
    if (circle.cx - seed.cx).hypot(circle.cy - seed.cy) > (0.01 * circle.radius).max(1.0) {
        let (again, e, n) = rim_points(px, b, &circle);
        if again.len() >= 12 {
            (circle, mask) = robust_fit(&again, circle);
            (points, edges, in_frame) = (again, e, n);
        }
    }
    if let Some((ring, on)) = partial_ring(&points, &edges, (&circle, mask.iter().filter(|&&m| m).count()), in_frame, f64::from(b.coarse.factor)) {
        (circle, mask) = (ring, on);
    }
    let (inliers, outliers): (Vec<_>, Vec<_>) = points.iter().zip(&mask).partition(|(_, &m)| m);
    let inliers: Vec<DVec2> = inliers.into_iter().map(|(p, _)| *p).collect();
    let outliers: Vec<DVec2> = outliers.into_iter().map(|(p, _)| *p).collect();
    let confidence = inliers.len() as f64 / in_frame.max(1) as f64;
    if confidence < 0.4 || inliers.len() < 12 {
        return Err(format!("only {:.0} % of the rim rays agree on one circle", confidence * 100.0));
    }
    Ok((circle, inliers, outliers, confidence))
}
