//! Step 4: the picture's edge, by consensus of the rays.
//!
//! The image circle is where the scene ends (the lens's field stop). Outside it there may be a
//! lit housing ring, a dim halo of scattered light or plain surround; inside it, dark content
//! may touch it. So no single step on a ray is trusted:
//!
//! 1. **Candidates.** On each of [`RAYS`] rays from the seed's centre, the radial profile of the
//!    departure from the surround (averaged across the ray) is searched over 0.7-1.3 seed radii.
//!    Every significant fall (inside brighter than outside, in the surround's sense) is a
//!    candidate, weighted by its strength times how far the level beyond it has come down to
//!    the surround: the picture's edge falls steeply and far, a fold of dark content inside the
//!    picture or the faint outer edge of a halo less so.
//! 2. **Consensus.** The circle is the one the candidates of the most rays support: a vote over
//!    centres on a grid around the seed's and radii in bins of the profile's step, where each ray
//!    gives each radius at most its best candidate's weight (a Hough transform counting rays,
//!    not edges). A coarse grid, then a fine one about its winner.
//! 3. **Fit.** Each ray's candidate nearest that circle, where it is near, supports it; a
//!    least-squares circle through the supporters, their outliers dropped, is the result.
//! 4. **Housing.** A second, larger circle about the same centre that a quarter of the rays
//!    support is the housing ring (or the halo's end), reported beside the circle.
//!
//! The confidence is the fraction of the rays inside the frame that support the circle, lowered
//! where another circle (not concentric with it) has nearly as many votes.

use glam::DVec2;

use super::fit::{fit_circle, residual};
use super::surround::{rgb_at, Background, Pixels};
use super::RAYS;
use crate::geometry::Circle;

/// One ray's candidate: its distance from the rays' centre and its weight.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    t: f64,
    weight: f32,
}

/// The rays cast from one centre, with their candidates.
pub(super) struct Rays {
    centre: DVec2,
    /// The rays' directions, [`RAYS`] of them.
    dirs: Vec<DVec2>,
    cands: Vec<Vec<Candidate>>,
    /// Rays whose point at the seed's radius lies inside the frame.
    pub(super) in_frame: usize,
    /// The profile's step, px.
    step: f64,
    radius: f64,
}

/// What the vote found.
pub(super) struct Rim {
    pub(super) circle: Circle,
    /// The supporting candidates' positions, and the other rays' strongest candidates.
    pub(super) inliers: Vec<DVec2>,
    pub(super) outliers: Vec<DVec2>,
    /// The supporting rays' share of the rays inside the frame, lowered for ambiguity.
    pub(super) confidence: f64,
    /// The housing ring's (or halo's) outer edge, concentric with the circle, where seen.
    pub(super) housing: Option<Circle>,
}

/// The least fall of the departure that makes a candidate (4 levels of 255), and the least
/// share of it that the level beyond must come down by.
const LEAST_FALL: f32 = 4.0 / 255.0;
const LEAST_DROP: f32 = 0.3;

/// Casts the rays from `seed`'s centre and finds each one's candidates (see the module's note):
/// `sigma` is the surround's noise at full resolution.
pub(super) fn cast(px: &Pixels<'_>, bg: &Background, sigma: f32, seed: &Circle) -> Rays {
    let centre = DVec2::new(seed.cx, seed.cy);
    let radius = seed.radius;
    // About 500 samples a radius, and never below a pixel.
    let step = (radius / 500.0).max(1.0);
    let (w, h) = (f64::from(px.width), f64::from(px.height));
    let lo = 0.7 * radius;
    let hi = 1.3 * radius;
    let n = ((hi - lo) / step) as usize;
    // The windows each side of a fall that say how far it came down: 1.5 % of the radius.
    let win = ((0.015 * radius / step).round() as usize).max(4);
    // How far beyond a fall the level must stay down: 8 % of the radius.
    let beyond = ((0.08 * radius / step).round() as usize).max(win);
    let threshold = (5.0 * sigma).max(LEAST_FALL);
    let mut dirs = Vec::with_capacity(RAYS);
    let mut cands = Vec::with_capacity(RAYS);
    let mut in_frame = 0;
    let mut profile = Vec::with_capacity(n);
    for k in 0..RAYS {
        let a = k as f64 / RAYS as f64 * std::f64::consts::TAU;
        let u = DVec2::new(a.cos(), a.sin());
        let across = DVec2::new(-u.y, u.x) * (1.5 * step);
        dirs.push(u);
        let rim = centre + u * radius;
        if rim.x > 1.0 && rim.y > 1.0 && rim.x < w - 1.0 && rim.y < h - 1.0 {
            in_frame += 1;
        }
        // The profile as far as the ray stays inside the frame.
        profile.clear();
        for i in 0..n {
            let p = centre + u * (lo + step * i as f64);
            let inside = |q: DVec2| q.x >= 0.5 && q.y >= 0.5 && q.x <= w - 0.5 && q.y <= h - 0.5;
            if !(inside(p - across) && inside(p + across)) {
                break;
            }
            let mut rgb = [0f32; 3];
            for q in [p - across, p, p + across] {
                let c = rgb_at(px, q);
                for (s, v) in rgb.iter_mut().zip(c) {
                    *s += v / 3.0;
                }
            }
            profile.push(bg.departure(rgb));
        }
        cands.push(candidates(&profile, win, beyond, threshold, sigma).into_iter().map(|(i, weight)| Candidate { t: lo + step * i, weight }).collect());
    }
    Rays { centre, dirs, cands, in_frame, step, radius }
}

/// The falls of one profile: (position in samples, weight). A fall's drop compares the median
/// level over `win` samples inside it with the 90th percentile over up to `beyond` samples
/// outside it (at least `win`): the picture's edge has the surround, a halo or a housing ring
/// beyond it, an edge inside the picture more picture.
fn candidates(p: &[f32], win: usize, beyond: usize, threshold: f32, noise: f32) -> Vec<(f64, f32)> {
    const S: usize = 2;
    let n = p.len();
    if n < 2 * win + 2 * S + 8 {
        return Vec::new();
    }
    // fall[i]: the mean of the S samples before i less the mean of the S after it.
    let fall = |i: usize| (p[i - S..i].iter().sum::<f32>() - p[i + 1..=i + S].iter().sum::<f32>()) / S as f32;
    let quantile = |s: &[f32], q: f32| {
        let mut v = s.to_vec();
        let k = ((v.len() - 1) as f32 * q) as usize;
        *v.select_nth_unstable_by(k, f32::total_cmp).1
    };
    let mut out = Vec::new();
    let (first, last) = (win + S + 2, n - win - S - 3);
    let mut prev = fall(first - 1);
    let mut here = fall(first);
    for i in first..last {
        let next = fall(i + 1);
        if here > threshold && here >= prev && here > next {
            let inside = quantile(&p[i - 2 - win..i - 2], 0.5);
            let outside = quantile(&p[i + 3..(i + 3 + beyond).min(n)], 0.9);
            let drop = (inside - outside) / inside.max(1e-3);
            // Beyond the picture's edge the light is smooth (surround, halo, a housing ring's
            // falloff); beyond an edge inside the picture there is texture. The roughness is
            // the total variation beyond less its net change, on means of 3 samples, less
            // what noise alone gives, as a share of the level inside.
            let far = &p[i + 3..(i + 3 + beyond).min(n)];
            let means: Vec<f32> = far.chunks_exact(3).map(|c| (c[0] + c[1] + c[2]) / 3.0).collect();
            let tv: f32 = means.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
            let net = (means.last().unwrap_or(&0.0) - means.first().unwrap_or(&0.0)).abs();
            let rough = ((tv - net - noise * means.len() as f32) / inside.max(1e-3)).max(0.0);
            let smooth = (1.0 - rough).max(0.0);
            if drop > LEAST_DROP && smooth > 0.0 {
                let curve = prev - 2.0 * here + next;
                let off = if curve < 0.0 { f64::from(0.5 * (prev - next) / curve) } else { 0.0 };
                out.push((i as f64 + off.clamp(-0.5, 0.5), here * drop.min(1.0) * smooth));
            }
        }
        (prev, here) = (here, next);
    }
    out
}

/// The vote of the rays' candidates for a circle centred at `c`: for each radius bin (of width
/// `bin`, from 0), the sum over rays of the best weight within a bin either side.
fn votes(rays: &Rays, c: DVec2, bin: f64, bins: usize, acc: &mut Vec<f32>, stamp: &mut Vec<u32>, cur: &mut Vec<f32>) {
    acc.clear();
    acc.resize(bins, 0.0);
    stamp.clear();
    stamp.resize(bins, u32::MAX);
    cur.resize(bins, 0.0);
    let mut touched = Vec::with_capacity(64);
    for (k, (u, cands)) in rays.dirs.iter().zip(&rays.cands).enumerate() {
        touched.clear();
        for cand in cands {
            let p = rays.centre + *u * cand.t;
            let b = ((p - c).length() / bin).round() as usize;
            for bb in b.saturating_sub(1)..=(b + 1).min(bins - 1) {
                if stamp[bb] != k as u32 {
                    stamp[bb] = k as u32;
                    cur[bb] = cand.weight;
                    touched.push(bb);
                } else if cand.weight > cur[bb] {
                    cur[bb] = cand.weight;
                }
            }
        }
        for &bb in &touched {
            acc[bb] += cur[bb];
        }
    }
}

/// The circles the vote finds over a `side × side` grid of centres `spacing` apart about
/// `around`, in radius bins of `bin` px: for each centre its local peaks over radius with their
/// votes, best first.
fn grid(rays: &Rays, around: DVec2, spacing: f64, side: i32, bin: f64) -> Vec<(f32, Circle)> {
    let bins = (2.0 * rays.radius / bin) as usize + 4;
    let (mut acc, mut stamp, mut cur) = (Vec::new(), Vec::new(), Vec::new());
    let mut found = Vec::new();
    let half = side / 2;
    for j in -half..=half {
        for i in -half..=half {
            let c = around + DVec2::new(f64::from(i), f64::from(j)) * spacing;
            votes(rays, c, bin, bins, &mut acc, &mut stamp, &mut cur);
            // Every local peak over radius, so that concentric circles are all seen.
            for b in 1..bins - 1 {
                if acc[b] > 0.0 && acc[b] >= acc[b - 1] && acc[b] > acc[b + 1] {
                    found.push((acc[b], Circle::new(c.x, c.y, b as f64 * bin)));
                }
            }
        }
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found
}

/// Each ray's candidate nearest `c` within `tol`, as points.
fn supporters(rays: &Rays, c: &Circle, tol: f64) -> Vec<(usize, DVec2)> {
    rays.dirs
        .iter()
        .zip(&rays.cands)
        .enumerate()
        .filter_map(|(k, (u, cands))| {
            cands
                .iter()
                .map(|cand| rays.centre + *u * cand.t)
                .map(|p| (residual(c, p), p))
                .filter(|(r, _)| *r < tol)
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, p)| (k, p))
        })
        .collect()
}

/// The distinct circles among `found` (best first): each is kept unless a stronger one kept
/// before lies within 5 % of the radius of it in centre and radius.
fn distinct(found: &[(f32, Circle)], r: f64) -> Vec<(f32, Circle)> {
    let mut kept: Vec<(f32, Circle)> = Vec::new();
    for &(v, c) in found {
        let same = |k: &Circle| (k.cx - c.cx).hypot(k.cy - c.cy) < 0.05 * r && (k.radius - c.radius).abs() < 0.05 * r;
        if !kept.iter().any(|(_, k)| same(k)) {
            kept.push((v, c));
            if kept.len() == 24 {
                break;
            }
        }
    }
    kept
}

/// Whether circles `a` and `b` share their centre (to 5 % of `a`'s radius): the same rim
/// seen a little off-centre, or a ring about it.
fn concentric(a: &Circle, b: &Circle) -> bool {
    (a.cx - b.cx).hypot(a.cy - b.cy) < 0.05 * a.radius
}

/// Whether circle `inner` lies inside `outer` (to 1 % of its radius).
fn inside(inner: &Circle, outer: &Circle) -> bool {
    (inner.cx - outer.cx).hypot(inner.cy - outer.cy) + inner.radius <= outer.radius * 1.01
}

/// Steps 2-4 (see the module's note); `None` when no circle has 12 supporting rays, or none
/// that `encloses` (the light of the picture) has a peak of the vote.
///
/// Of the circles the vote finds, the picture's edge holds the scene: a circle that other
/// content draws (a chessboard's edge, a dark object's outline) leaves light outside it, and
/// is passed over. Of the others, one that holds the winner closely (a housing ring, a halo)
/// is not a rival, nor is one inside it.
pub(super) fn vote(rays: &Rays, reach: f64, encloses: &dyn Fn(&Circle) -> bool) -> Option<Rim> {
    let r = rays.radius;
    // Coarse: centres within `reach` of the radius of the rays' centre, a twentieth of that
    // apart, in radius bins of 0.4 %.
    let spacing = reach * r / 20.0;
    let coarse = grid(rays, rays.centre, spacing, 41, 2.0 * rays.step);
    // Only circles that hold the picture's light (the binarised disc) can be its edge.
    let peaks: Vec<(f32, Circle)> = distinct(&coarse, r).into_iter().filter(|(_, c)| encloses(c)).collect();
    let chosen = *peaks.first()?;
    let (chosen_vote, chosen) = chosen;
    // Fine: a tenth of that spacing about the winner.
    let fine = grid(rays, DVec2::new(chosen.cx, chosen.cy), spacing / 10.0, 21, rays.step);
    let mut circle = fine.iter().find(|(_, c)| (c.radius - chosen.radius).abs() < 0.01 * r).map_or(chosen, |f| f.1);
    // Fit: the supporters within a band, refitted twice with the band at three robust
    // deviations (a real rim is soft and its points scatter).
    let mut band = (1.5 * rays.step).max(0.004 * r);
    let mut support = supporters(rays, &circle, band);
    for _ in 0..3 {
        if support.len() < 12 {
            return None;
        }
        let points: Vec<DVec2> = support.iter().map(|s| s.1).collect();
        circle = fit_circle(&points, circle);
        let mut res: Vec<f64> = points.iter().map(|&p| residual(&circle, p)).collect();
        res.sort_by(f64::total_cmp);
        let sigma = 1.4826 * res[res.len() / 2];
        band = (3.0 * sigma).clamp((1.5 * rays.step).max(0.004 * r), 0.01 * r.max(150.0));
        support = supporters(rays, &circle, band);
    }
    if support.len() < 12 {
        return None;
    }
    // Another circle, neither concentric with this one nor inside it, with nearly its vote:
    // the evidence does not decide between them.
    let rival = peaks
        .iter()
        .filter(|(_, c)| !concentric(c, &circle) && !inside(c, &circle) && !(inside(&circle, c) && c.radius < 1.15 * circle.radius))
        .map(|(v, _)| *v)
        .fold(0f32, f32::max);
    let clear = ((1.0 - f64::from(rival / chosen_vote)) / 0.3).clamp(0.0, 1.0);
    let confidence = (support.len() as f64 / rays.in_frame.max(1) as f64 * clear).min(1.0);
    let housing = housing(rays, &circle);
    let on: std::collections::HashSet<usize> = support.iter().map(|s| s.0).collect();
    let inliers = support.iter().map(|s| s.1).collect();
    let outliers = (0..RAYS)
        .filter(|k| !on.contains(k))
        .filter_map(|k| {
            let best = rays.cands[k].iter().max_by(|a, b| a.weight.total_cmp(&b.weight))?;
            Some(rays.centre + rays.dirs[k] * best.t)
        })
        .collect();
    Some(Rim { circle, inliers, outliers, confidence, housing })
}

/// A housing ring's outer edge (or a halo's end) about `circle`'s centre: the radius beyond
/// the circle (by 0.5-12 % of it) where the most rays have a candidate, if a quarter of the
/// rays inside the frame do.
fn housing(rays: &Rays, circle: &Circle) -> Option<Circle> {
    let centre = DVec2::new(circle.cx, circle.cy);
    let (lo, hi) = (circle.radius + (0.005 * circle.radius).max(3.0 * rays.step), 1.12 * circle.radius);
    let bin = rays.step;
    let bins = ((hi - lo) / bin) as usize + 2;
    let mut count = vec![0usize; bins];
    let mut sum = vec![0f64; bins];
    for (u, cands) in rays.dirs.iter().zip(&rays.cands) {
        let mut seen = vec![false; bins];
        for cand in cands {
            let d = (rays.centre + *u * cand.t - centre).length();
            if d < lo || d >= hi {
                continue;
            }
            let b = ((d - lo) / bin) as usize;
            for bb in b.saturating_sub(1)..=(b + 1).min(bins - 1) {
                if !seen[bb] {
                    seen[bb] = true;
                    count[bb] += 1;
                    sum[bb] += d;
                }
            }
        }
    }
    let (b, &n) = count.iter().enumerate().max_by_key(|(_, &n)| n)?;
    (n as f64 >= 0.25 * rays.in_frame as f64).then(|| Circle::new(circle.cx, circle.cy, sum[b] / n as f64))
}
