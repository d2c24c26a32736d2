//! Step 4: the picture's edge, by consensus of the rays.
//!
//! The image circle is where the scene ends (the lens's field stop). Outside it there may be a
//! lit housing ring, a dim halo of scattered light or plain surround; inside it, dark content
//! may touch it. So no single step on a ray is trusted:
//!
//! 1. **Candidates.** On each of [`RAYS`] rays from the seed's centre, the radial profile of the
//!    departure from the surround (averaged across the ray) is searched over 0.7-1.3 seed radii.
//!    Every significant fall (inside brighter than outside, in the surround's sense, by five
//!    times the noise of the same fall measured across the surround in the frame's corners) is a
//!    candidate, weighted by its strength times how far the level beyond it has come down to
//!    the surround: the picture's edge falls steeply and far, a fold of dark content inside the
//!    picture or the faint outer edge of a halo less so. Where the scene at the rim is darker
//!    than a lit housing ring outside it, the picture's edge is a rise into the ring: a rise
//!    into a smooth band at most 5 % of the radius wide whose light comes down to the surround
//!    is a candidate too, unless a stronger fall lies within that band.
//! 2. **Consensus.** The circle is the one the candidates of the most rays support: a vote over
//!    centres on a grid around the seed's and radii in bins of the profile's step, where each ray
//!    gives each radius at most its best candidate's weight (a Hough transform counting rays,
//!    not edges). A coarse grid on every fourth ray, its distinct circles voted again by all
//!    the rays, then a fine grid about the winner; the rays and the grid's rows are shared
//!    among the cores.
//! 3. **Fit.** Each ray's candidate nearest that circle, where it is near, supports it; a
//!    least-squares circle through the supporters, their outliers dropped, is the result.
//! 4. **Housing.** A second, larger circle about the same centre that a quarter of the rays
//!    support is the housing ring (or the halo's end), reported beside the circle.
//!
//! The confidence is the fraction of the rays inside the frame that support the circle, lowered
//! where another circle (not concentric with it) has nearly as many votes.

use glam::DVec2;

use super::fit::{fit_circle, residual};
use super::surround::{median, rgb_at, Background, Pixels};
use super::RAYS;
use crate::model::Circle;

/// One ray's candidate: its distance from the rays' centre, where its fall ends (the light's
/// end beyond a soft rim or a housing ring's falloff joined to it) and its weight.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    t: f64,
    end: f64,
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
/// `sigma` is the surround's noise at full resolution, a pixel's (what the roughness beyond a
/// fall discounts, and the threshold's base where no corner of the frame is surround).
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
    // Five times the noise of a fall where there is only surround, measured as the rays
    // measure (the single pixel's noise overstates it several times over once the profile
    // averages across the ray and along it, and a glow or burnt-in text in a corner inflates
    // the pixels' spread, not the falls').
    let threshold = (5.0 * fall_noise(px, bg, step).unwrap_or(sigma)).max(LEAST_FALL);
    // The widest lit housing ring: 5 % of the radius.
    let ring = ((0.05 * radius / step).round() as usize).max(4);
    // One ray: its direction, whether its point at the seed's radius is inside the frame,
    // and its candidates.
    let ray = |k: usize, profile: &mut Vec<f32>| {
        let a = k as f64 / RAYS as f64 * std::f64::consts::TAU;
        let u = DVec2::new(a.cos(), a.sin());
        let across = DVec2::new(-u.y, u.x) * (1.5 * step);
        let rim = centre + u * radius;
        let in_frame = rim.x > 1.0 && rim.y > 1.0 && rim.x < w - 1.0 && rim.y < h - 1.0;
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
        let mut found = candidates(profile, win, beyond, threshold, sigma);
        // A rise into a band that ends in a stronger fall is the scene's last stretch before
        // the picture's edge (after something darker), not a ring outside it: a lit barrel's
        // outer edge falls less than the picture's edge rises into it.
        let rises = ring_edges(profile, win, ring, threshold, sigma);
        let kept: Vec<_> = rises.into_iter().filter(|&(t, end, w)| !found.iter().any(|&(f, _, fw)| f > t && f <= end && fw > w)).collect();
        found.extend(kept);
        let cands: Vec<Candidate> = found.into_iter().map(|(i, end, weight)| Candidate { t: lo + step * i, end: lo + step * end, weight }).collect();
        (u, in_frame, cands)
    };
    // The rays are independent, and their samples mostly miss the cache on a large photo:
    // the machine's cores share them.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(4);
    let per = RAYS.div_ceil(threads);
    let parts: Vec<Vec<(DVec2, bool, Vec<Candidate>)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let ray = &ray;
                s.spawn(move || {
                    let mut profile = Vec::with_capacity(n);
                    (t * per..((t + 1) * per).min(RAYS)).map(|k| ray(k, &mut profile)).collect()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a ray thread panicked")).collect()
    });
    let mut dirs = Vec::with_capacity(RAYS);
    let mut cands = Vec::with_capacity(RAYS);
    let mut in_frame = 0;
    for (u, inside, c) in parts.into_iter().flatten() {
        dirs.push(u);
        in_frame += usize::from(inside);
        cands.push(c);
    }
    Rays { centre, dirs, cands, in_frame, step, radius }
}

/// The noise of a profile's fall (see [`candidates`]) where there is nothing but surround: the
/// robust deviation of falls measured along rows of the frame's corners, sampled as the rays
/// sample (`step` apart, three samples across `1.5 step` apart), in the corners whose median
/// departure is that of surround. `None` where no corner is surround or the corners are too
/// small.
fn fall_noise(px: &Pixels<'_>, bg: &Background, step: f64) -> Option<f32> {
    let side = (px.width.min(px.height) / 25).clamp(8, 96).min(px.width).min(px.height);
    let n = ((f64::from(side) - 4.0) / step) as usize;
    if n < 8 {
        return None;
    }
    // Rows far enough from the frame's edge that the samples across them stay inside it.
    let margin = (1.5 * step).ceil() as u32 + 2;
    let mut falls = Vec::new();
    for (x0, y0) in [(0, 0), (px.width - side, 0), (0, px.height - side), (px.width - side, px.height - side)] {
        let mut here = Vec::new();
        let mut levels = Vec::new();
        for row in (margin..side.saturating_sub(margin)).step_by(2) {
            let y = f64::from(y0 + row);
            let p: Vec<f32> = (0..n)
                .map(|i| {
                    let x = f64::from(x0) + 2.0 + step * i as f64;
                    let mut rgb = [0f32; 3];
                    for dy in [-1.5 * step, 0.0, 1.5 * step] {
                        for (s, v) in rgb.iter_mut().zip(rgb_at(px, DVec2::new(x, y + dy))) {
                            *s += v / 3.0;
                        }
                    }
                    bg.departure(rgb)
                })
                .collect();
            levels.extend_from_slice(&p);
            here.extend((2..n - 2).map(|i| (p[i - 2] + p[i - 1] - p[i + 1] - p[i + 2]) / 2.0));
        }
        if !levels.is_empty() && median(&mut levels) < 0.08 {
            falls.extend(here);
        }
    }
    if falls.len() < 50 {
        return None;
    }
    let mid = median(&mut falls.clone());
    let mut dev: Vec<f32> = falls.iter().map(|f| (f - mid).abs()).collect();
    Some(1.4826 * median(&mut dev) + 1e-4)
}

/// Where between samples a steepest difference `f` lies, given its neighbours' (the vertex of
/// a parabola through the three, within half a sample).
fn vertex(prev: f32, f: f32, next: f32) -> f64 {
    let curve = prev - 2.0 * f + next;
    let off = if curve < 0.0 { f64::from(0.5 * (prev - next) / curve) } else { 0.0 };
    off.clamp(-0.5, 0.5)
}

/// The falls of one profile: (position in samples, where the fall ends, weight). A fall is a run of samples where
/// the level comes down faster than noise does: a crisp edge in a few samples, a soft or
/// vignetted rim over many (one fall, not many small ones), split where it pauses (content's
/// edge just inside the rim and the rim are two). Its position is its steepest difference, its
/// strength the whole way down. Its drop compares the median level over `win`
/// samples before it with the 90th percentile over up to `beyond` samples after it (at least
/// `win`): the picture's edge has the surround, a halo or a housing ring beyond it, an edge
/// inside the picture more picture.
fn candidates(p: &[f32], win: usize, beyond: usize, threshold: f32, noise: f32) -> Vec<(f64, f64, f32)> {
    const S: usize = 2;
    let n = p.len();
    if n < 2 * win + 2 * S + 8 {
        return Vec::new();
    }
    // fall[i]: the mean of the S samples before i less the mean of the S after it.
    let fall = |i: usize| (p[i - S..i].iter().sum::<f32>() - p[i + 1..=i + S].iter().sum::<f32>()) / S as f32;
    let mut scratch = Vec::with_capacity(beyond.max(win));
    let mut quantile = |s: &[f32], q: f32| {
        scratch.clear();
        scratch.extend_from_slice(s);
        let k = ((scratch.len() - 1) as f32 * q) as usize;
        *scratch.select_nth_unstable_by(k, f32::total_cmp).1
    };
    let (first, last) = (win + S + 2, n - win - S - 3);
    let falls: Vec<f32> = (first..last).map(fall).collect();
    // The runs above the threshold (as index ranges into `falls`), each split where the fall
    // comes down to less than half of the peaks either side of it: content's edge just
    // inside the rim is one fall, the rim another.
    let mut segments = Vec::new();
    let mut i = 0;
    while i < falls.len() {
        if falls[i] <= threshold {
            i += 1;
            continue;
        }
        let start = i;
        while i + 1 < falls.len() && falls[i + 1] > threshold {
            i += 1;
        }
        let end = i;
        i += 1;
        let mut from = start;
        for m in start + 1..end {
            if falls[m] <= falls[m - 1] && falls[m] < falls[m + 1] {
                let left = falls[from..m].iter().copied().fold(0f32, f32::max);
                let right = falls[m + 1..=end].iter().copied().fold(0f32, f32::max);
                if falls[m] < 0.5 * left.min(right) {
                    segments.push((from, m - 1));
                    from = m + 1;
                }
            }
        }
        segments.push((from, end));
    }
    let mut out = Vec::new();
    for (a, b) in segments {
        let (start, end) = (first + a, first + b);
        let steepest = (a..=b).map(|k| (first + k, falls[k])).fold((start, f32::MIN), |m, x| if x.1 > m.1 { x } else { m });
        // The levels either side: the S samples before the run's first difference and after
        // its last.
        let (before, after) = (start - S, end + S);
        let (hi, lo) = (p[before], p[after]);
        let total = (hi - lo).max(steepest.1);
        let inside = quantile(&p[before.saturating_sub(win)..before], 0.5);
        let far = &p[after + 1..(after + 1 + beyond).min(n)];
        if far.len() < 3 {
            continue;
        }
        let outside = quantile(far, 0.9);
        let drop = (inside - outside) / inside.max(1e-3);
        // Beyond the picture's edge the light is smooth (surround, halo, a housing ring's
        // falloff); beyond an edge inside the picture there is texture. The roughness is the
        // total variation beyond less its net change, on means of 3 samples, less what noise
        // alone gives, as a share of the level inside.
        let means: Vec<f32> = far.chunks_exact(3).map(|c| (c[0] + c[1] + c[2]) / 3.0).collect();
        let tv: f32 = means.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        let net = (means.last().unwrap_or(&0.0) - means.first().unwrap_or(&0.0)).abs();
        let rough = ((tv - net - noise * means.len() as f32) / inside.max(1e-3)).max(0.0);
        let smooth = (1.0 - rough).max(0.0);
        if drop > LEAST_DROP && smooth > 0.0 {
            let (j, f) = steepest;
            out.push((j as f64 + vertex(fall(j - 1), f, fall(j + 1)), end as f64, total * drop.min(1.0) * smooth));
        }
    }
    out
}

/// The inner edges of a lit housing ring on one profile: (position in samples, where the
/// ring's light ends, weight). Where the scene inside the picture's edge is darker than a lit
/// barrel outside it, the edge is a rise, not a fall: a rise into a smooth band, at most
/// `ring` samples wide, whose light then comes down to the surround. The band's roughness (its
/// total variation beyond what one rise and one fall give, less noise's) must be small, as a
/// ring's is and a bright object's inside the picture is not.
fn ring_edges(p: &[f32], win: usize, ring: usize, threshold: f32, noise: f32) -> Vec<(f64, f64, f32)> {
    const S: usize = 2;
    let n = p.len();
    let mut out = Vec::new();
    if n < win + 2 * S + 8 {
        return out;
    }
    let rise = |i: usize| (p[i + 1..=i + S].iter().sum::<f32>() - p[i - S..i].iter().sum::<f32>()) / S as f32;
    let (first, last) = (win + S + 2, n - S - 3);
    let mut i = first;
    while i < last {
        if rise(i) <= threshold {
            i += 1;
            continue;
        }
        let start = i;
        let mut steepest = (i, rise(i));
        while i + 1 < last && rise(i + 1) > threshold {
            i += 1;
            if rise(i) > steepest.1 {
                steepest = (i, rise(i));
            }
        }
        let (before, after) = (start - S, i + S);
        i += 1;
        let inside = p[before];
        // The band: from the rise's top to where its light has come down by three quarters
        // of its height above the scene inside, and close to the surround (0): within the
        // threshold or a quarter of its peak, and a quarter of the scene's level inside.
        let mut peak = p[after];
        let mut end = None;
        for (k, &v) in p.iter().enumerate().take((after + ring).min(n)).skip(after) {
            peak = peak.max(v);
            let scene = inside.clamp(0.0, peak);
            if v <= 0.25 * scene + threshold.min(0.25 * peak) && peak - v > 0.75 * (peak - scene) {
                end = Some(k);
                break;
            }
        }
        let Some(end) = end else { continue };
        // The scene inside must be darker than the ring by half the ring's light at least: a
        // lighter patch of the scene just inside the rim is no ring.
        let height = peak - inside;
        if height <= threshold || height < 0.5 * peak || end < after + 3 {
            continue;
        }
        let band = &p[after..=end];
        let tv: f32 = band.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        let shape = (peak - band[0]) + (peak - band[band.len() - 1]);
        let rough = ((tv - shape - noise * band.len() as f32) / peak.max(1e-3)).max(0.0);
        let smooth = (1.0 - 2.0 * rough).max(0.0);
        if smooth > 0.0 {
            let (j, f) = steepest;
            out.push((j as f64 + vertex(rise(j - 1), f, rise(j + 1)), end as f64, height * smooth));
        }
    }
    out
}

/// The rays' candidates as points relative to the rays' centre (f32: a vote runs a million of
/// them), with their ray and weight, grouped by ray.
struct Points {
    ray: Vec<u32>,
    x: Vec<f32>,
    y: Vec<f32>,
    weight: Vec<f32>,
}

impl Points {
    /// The candidates of every `every`-th ray.
    fn of(rays: &Rays, every: usize) -> Self {
        let mut p = Points { ray: Vec::new(), x: Vec::new(), y: Vec::new(), weight: Vec::new() };
        for (k, (u, cands)) in rays.dirs.iter().zip(&rays.cands).enumerate().step_by(every) {
            for cand in cands {
                let q = *u * cand.t;
                p.ray.push(k as u32);
                p.x.push(q.x as f32);
                p.y.push(q.y as f32);
                p.weight.push(cand.weight);
            }
        }
        p
    }
}

/// The vote of the rays' candidates for a circle centred at `c` (relative to the rays'
/// centre): for each radius bin (of width `bin`, from 0), the sum over rays of the best weight
/// within a bin either side.
fn votes(pts: &Points, c: DVec2, bin: f64, acc: &mut [f32], stamp: &mut [u32], cur: &mut [f32]) {
    acc.fill(0.0);
    stamp.fill(u32::MAX);
    let bins = acc.len();
    let (cx, cy, inv) = (c.x as f32, c.y as f32, (1.0 / bin) as f32);
    let mut touched: Vec<usize> = Vec::with_capacity(64);
    let mut ray = u32::MAX;
    let flush = |touched: &mut Vec<usize>, cur: &[f32], acc: &mut [f32]| {
        for &bb in touched.iter() {
            acc[bb] += cur[bb];
        }
        touched.clear();
    };
    for i in 0..pts.ray.len() {
        if pts.ray[i] != ray {
            flush(&mut touched, cur, acc);
            ray = pts.ray[i];
        }
        let (dx, dy) = (pts.x[i] - cx, pts.y[i] - cy);
        // Truncation after adding a half is rounding here (distances are positive), without
        // a call into libm.
        let b = ((dx * dx + dy * dy).sqrt() * inv + 0.5) as usize;
        let w = pts.weight[i];
        for bb in b.saturating_sub(1)..=(b + 1).min(bins - 1) {
            if stamp[bb] != ray {
                stamp[bb] = ray;
                cur[bb] = w;
                touched.push(bb);
            } else if w > cur[bb] {
                cur[bb] = w;
            }
        }
    }
    flush(&mut touched, cur, acc);
}

/// The circles the vote finds over a `side × side` grid of centres `spacing` apart about
/// `around`, in radius bins of `bin` px: for each centre its strongest local peaks over radius
/// (enough that concentric circles are all seen) with their votes, best first.
fn grid(rays: &Rays, pts: &Points, around: DVec2, spacing: f64, side: i32, bin: f64) -> Vec<(f32, Circle)> {
    const PEAKS: usize = 8;
    let bins = (2.0 * rays.radius / bin) as usize + 4;
    let half = side / 2;
    // The rows of centres are independent: the machine's cores share them.
    let row = |j: i32, found: &mut Vec<(f32, Circle)>, acc: &mut [f32], stamp: &mut [u32], cur: &mut [f32]| {
        let mut here: Vec<(f32, usize)> = Vec::new();
        for i in -half..=half {
            let c = around + DVec2::new(f64::from(i), f64::from(j)) * spacing;
            votes(pts, c - rays.centre, bin, acc, stamp, cur);
            here.clear();
            for b in 1..bins - 1 {
                if acc[b] > 0.0 && acc[b] >= acc[b - 1] && acc[b] > acc[b + 1] {
                    here.push((acc[b], b));
                }
            }
            if here.len() > PEAKS {
                here.select_nth_unstable_by(PEAKS - 1, |a, b| b.0.total_cmp(&a.0));
                here.truncate(PEAKS);
            }
            found.extend(here.iter().map(|&(v, b)| (v, Circle::new(c.x, c.y, b as f64 * bin))));
        }
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(4).min(side as usize) as i32;
    let mut found: Vec<(f32, Circle)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let row = &row;
                s.spawn(move || {
                    let (mut acc, mut stamp, mut cur) = (vec![0f32; bins], vec![0u32; bins], vec![0f32; bins]);
                    let mut found = Vec::new();
                    for j in (-half + t..=half).step_by(threads as usize) {
                        row(j, &mut found, &mut acc, &mut stamp, &mut cur);
                    }
                    found
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a vote thread panicked")).collect()
    });
    // Sorted by vote, ties by position, so that the result does not depend on the threads.
    found.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cy.total_cmp(&b.1.cy)).then(a.1.cx.total_cmp(&b.1.cx)).then(a.1.radius.total_cmp(&b.1.radius)));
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

/// Whether `a` and `b` are one circle found twice: centres and radii within 1 % of `b`'s radius.
pub(super) fn same_circle(a: &Circle, b: &Circle) -> bool {
    (a.cx - b.cx).hypot(a.cy - b.cy) < 0.01 * b.radius && (a.radius - b.radius).abs() < 0.01 * b.radius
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
    // The coarse grid on every fourth ray (180 rays still outvote any content), its distinct
    // circles voted again by every ray on the 3 × 3 centres about each.
    let pts = Points::of(rays, 1);
    let coarse = grid(rays, &Points::of(rays, 4), rays.centre, spacing, 41, 2.0 * rays.step);
    let mut again: Vec<(f32, Circle)> = distinct(&coarse, r)
        .into_iter()
        .filter_map(|(_, c)| grid(rays, &pts, DVec2::new(c.cx, c.cy), spacing, 3, 2.0 * rays.step).into_iter().find(|f| (f.1.radius - c.radius).abs() < 0.01 * r))
        .collect();
    again.sort_by(|a, b| b.0.total_cmp(&a.0));
    // Only circles that hold the picture's light (the binarised disc) can be its edge.
    let peaks: Vec<(f32, Circle)> = distinct(&again, r).into_iter().filter(|(_, c)| encloses(c)).collect();
    let chosen = *peaks.first()?;
    let (chosen_vote, chosen) = chosen;
    // Fine: a fifth of that spacing about the winner.
    let fine = grid(rays, &pts, DVec2::new(chosen.cx, chosen.cy), spacing / 5.0, 11, rays.step);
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
        .filter(|(_, c)| !(concentric(c, &circle) || inside(c, &circle) || (inside(&circle, c) && c.radius < 1.15 * circle.radius)))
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
/// the circle (by 0.5-12 % of it) where the most rays have a candidate or a fall's end, if a
/// quarter of the rays inside the frame do.
fn housing(rays: &Rays, circle: &Circle) -> Option<Circle> {
    let centre = DVec2::new(circle.cx, circle.cy);
    let (lo, hi) = (circle.radius + (0.005 * circle.radius).max(3.0 * rays.step), 1.12 * circle.radius);
    let bin = rays.step;
    let bins = ((hi - lo) / bin) as usize + 2;
    let mut count = vec![0usize; bins];
    let mut sum = vec![0f64; bins];
    for (u, cands) in rays.dirs.iter().zip(&rays.cands) {
        let mut seen = vec![false; bins];
        for d in cands.iter().flat_map(|c| [c.t, c.end]).map(|t| (rays.centre + *u * t - centre).length()) {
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
