//! Automatic image-circle detection on the CPU (SPEC §5, the paper's section 2), made robust.
//!
//! 1. **Surround.** The four corner patches of a fisheye picture lie outside the circle; the
//!    uniform ones give the surround colour (black, or white, or anything flat) and its noise.
//! 2. **Binarise.** Each pixel's distance from the surround colour (the largest channel
//!    difference) is thresholded with Otsu's method, lowered where needed so that a vignetted
//!    rim stays bright (never below 5σ of the surround noise). This runs on a reduced copy
//!    (at most [`COARSE_SIDE`] px a side); the largest connected region is the disc, which drops
//!    specks and burnt-in text outside it.
//! 3. **Tangents (eq. 1).** In each of [`ROTATIONS`] scan frames turned by `θ = m·90°/M`, the
//!    outermost disc pixels along the frame's x' and y' axes give four tangent lines
//!    `n·c ± R = t`. Turning the scan
//!    direction instead of the image, each tangent is already in image coordinates; tangents
//!    that touch the frame are not tangents (the disc is clipped there) and are dropped. The
//!    least-squares solution of the rest is the paper's average of the M estimates when none is
//!    dropped, and still defined when a clipped frame leaves only some.
//! 4. **Rim fit.** From that seed, rays are cast at [`RAYS`] angles through the full-resolution
//!    picture; on each, the rim is the outermost sustained crossing from surround into picture,
//!    placed to a fraction of a pixel at the local mid level between the two sides (so
//!    vignetting does not move it). Rays whose rim is outside the frame are skipped. A RANSAC
//!    circle fit with a least-squares polish keeps the rim points that agree; dark content that
//!    touches the rim (a black floor) gives points inside the circle, which are rejected.
//! 5. **Refusal.** With no uniform corners, too few rim points, or rim points that do not agree,
//!    there is no circle, and the caller is told why instead of being given a guess.

use glam::DVec2;
use image::DynamicImage;

use crate::geometry::Circle;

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

/// A detected image circle with the evidence for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The circle, SPEC §1 coordinates.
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
    /// The surround colour (RGB, 0–1) and the binarisation threshold on the distance from it.
    pub surround: [f32; 3],
    /// Threshold on the distance from the surround colour (0–1).
    pub threshold: f32,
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

/// Samples of an image, read as RGB in 0–1 whatever the layout (alpha is ignored).
struct Pixels<'a> {
    width: u32,
    height: u32,
    data: Samples<'a>,
    channels: usize,
}

enum Samples<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
    F32(&'a [f32]),
}

impl<'a> Pixels<'a> {
    fn new(img: &'a DynamicImage) -> Self {
        use DynamicImage as D;
        let channels = usize::from(img.color().channel_count());
        let data = match img {
            D::ImageLuma8(b) => Samples::U8(b.as_raw()),
            D::ImageLumaA8(b) => Samples::U8(b.as_raw()),
            D::ImageRgb8(b) => Samples::U8(b.as_raw()),
            D::ImageRgba8(b) => Samples::U8(b.as_raw()),
            D::ImageLuma16(b) => Samples::U16(b.as_raw()),
            D::ImageLumaA16(b) => Samples::U16(b.as_raw()),
            D::ImageRgb16(b) => Samples::U16(b.as_raw()),
            D::ImageRgba16(b) => Samples::U16(b.as_raw()),
            D::ImageRgb32F(b) => Samples::F32(b.as_raw()),
            D::ImageRgba32F(b) => Samples::F32(b.as_raw()),
            // The enum is non-exhaustive; `detect` converts any other layout first.
            _ => unreachable!("layout {:?} is converted before", img.color()),
        };
        Self { width: img.width(), height: img.height(), data, channels }
    }

    /// Adds the RGB (0–1) of pixels `x0..x1` of row `y` to `acc`; the layout is matched once
    /// a row, not once a sample.
    fn add_row(&self, y: u32, x0: u32, x1: u32, acc: &mut [f32; 3]) {
        fn sum<T: Copy + Into<f32>>(row: &[T], ch: usize, scale: f32, acc: &mut [f32; 3]) {
            let mut a = [0f32; 3];
            for p in row.chunks_exact(ch) {
                if ch < 3 {
                    a[0] += p[0].into();
                } else {
                    a[0] += p[0].into();
                    a[1] += p[1].into();
                    a[2] += p[2].into();
                }
            }
            if ch < 3 {
                a[1] = a[0];
                a[2] = a[0];
            }
            for c in 0..3 {
                acc[c] += a[c] * scale;
            }
        }
        let ch = self.channels;
        let range = (y as usize * self.width as usize + x0 as usize) * ch
            ..(y as usize * self.width as usize + x1 as usize) * ch;
        match &self.data {
            Samples::U8(d) => sum(&d[range], ch, 1.0 / 255.0, acc),
            Samples::U16(d) => sum(&d[range], ch, 1.0 / 65535.0, acc),
            Samples::F32(d) => sum(&d[range], ch, 1.0, acc),
        }
    }

    #[inline]
    fn rgb(&self, i: u32, j: u32) -> [f32; 3] {
        let k = (j as usize * self.width as usize + i as usize) * self.channels;
        let get = |o: usize| match &self.data {
            Samples::U8(d) => f32::from(d[k + o]) / 255.0,
            Samples::U16(d) => f32::from(d[k + o]) / 65535.0,
            Samples::F32(d) => d[k + o],
        };
        if self.channels < 3 {
            let v = get(0);
            [v, v, v]
        } else {
            [get(0), get(1), get(2)]
        }
    }
}

fn distance(rgb: [f32; 3], bg: [f32; 3]) -> f32 {
    (rgb[0] - bg[0]).abs().max((rgb[1] - bg[1]).abs()).max((rgb[2] - bg[2]).abs())
}

/// A reduced RGB copy: block averages of `f × f` pixels.
struct Coarse {
    width: u32,
    height: u32,
    factor: u32,
    rgb: Vec<[f32; 3]>,
}

impl Coarse {
    fn new(px: &Pixels<'_>) -> Self {
        let factor = px.width.max(px.height).div_ceil(COARSE_SIDE).max(1);
        let (cw, ch) = (px.width.div_ceil(factor), px.height.div_ceil(factor));
        let mut rgb = vec![[0f32; 3]; cw as usize * ch as usize];
        // Rows of blocks are independent: two threads share them (the machine has 2 cores and
        // this pass reads every pixel once, most of detection's time on a large photo).
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(4);
        let stride = if factor >= 4 { 2 } else { 1 };
        let rows_per = (ch as usize).div_ceil(threads).max(1);
        std::thread::scope(|s| {
            for (t, chunk) in rgb.chunks_mut(rows_per * cw as usize).enumerate() {
                s.spawn(move || {
                    for (r, row) in chunk.chunks_mut(cw as usize).enumerate() {
                        let by = (t * rows_per + r) as u32;
                        let (y0, y1) = (by * factor, ((by + 1) * factor).min(px.height));
                        for (bx, out) in row.iter_mut().enumerate() {
                            let bx = bx as u32;
                            let (x0, x1) = (bx * factor, ((bx + 1) * factor).min(px.width));
                            // Every row of small blocks; every other row of large ones (the
                            // copy only has to find the disc, the rim fit reads every pixel).
                            let mut acc = [0f32; 3];
                            let mut rows = 0;
                            for y in (y0..y1).step_by(stride) {
                                px.add_row(y, x0, x1, &mut acc);
                                rows += 1;
                            }
                            let n = (rows * (x1 - x0)) as f32;
                            *out = acc.map(|a| a / n);
                        }
                    }
                });
            }
        });
        Self { width: cw, height: ch, factor, rgb }
    }

    fn at(&self, i: u32, j: u32) -> [f32; 3] {
        self.rgb[(j * self.width + i) as usize]
    }
}

fn median(v: &mut [f32]) -> f32 {
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// The surround colour from the uniform corner patches, and the noise of the distance from it
/// (robust standard deviation) at the coarse and at the full resolution.
fn surround(px: &Pixels<'_>, coarse: &Coarse) -> Result<([f32; 3], f32, f32), NoCircle> {
    let p = (coarse.width.min(coarse.height) / 25).max(2);
    let mut patches = Vec::new();
    for (x0, y0) in [
        (0, 0),
        (coarse.width - p, 0),
        (0, coarse.height - p),
        (coarse.width - p, coarse.height - p),
    ] {
        let cells: Vec<[f32; 3]> =
            (y0..y0 + p).flat_map(|j| (x0..x0 + p).map(move |i| (i, j))).map(|(i, j)| coarse.at(i, j)).collect();
        let mut med = [0f32; 3];
        for (c, m) in med.iter_mut().enumerate() {
            let mut v: Vec<f32> = cells.iter().map(|x| x[c]).collect();
            *m = median(&mut v);
        }
        let mut dev: Vec<f32> = cells.iter().map(|&x| distance(x, med)).collect();
        let spread = median(&mut dev);
        // A 90th percentile far above the median means content or a rim crosses the patch.
        let k90 = dev.len() * 9 / 10;
        let p90 = *dev.select_nth_unstable_by(k90, f32::total_cmp).1;
        patches.push((med, spread, p90));
    }
    let uniform: Vec<&([f32; 3], f32, f32)> =
        patches.iter().filter(|(_, s, p90)| *s < 0.06 && *p90 < 0.15).collect();
    // The surround is the colour most uniform patches agree on.
    let best = uniform
        .iter()
        .map(|a| (a, uniform.iter().filter(|b| distance(a.0, b.0) < 0.08).count()))
        .max_by_key(|(_, n)| *n);
    let Some((bg, agree)) = best else { return Err(NoCircle::NoSurround) };
    if agree < 2 {
        return Err(NoCircle::NoSurround);
    }
    let bg = bg.0;
    let sigma = |vals: Vec<f32>| {
        let mut v = vals;
        median(&mut v) * 1.4826 + 1e-3
    };
    let coarse_sigma = sigma(
        uniform
            .iter()
            .filter(|u| distance(u.0, bg) < 0.08)
            .map(|u| u.1)
            .collect(),
    );
    // Full-resolution noise from the same corners, pixel by pixel.
    let fp = (px.width.min(px.height) / 25).clamp(2, 64);
    let mut devs = Vec::new();
    for (x0, y0) in [(0, 0), (px.width - fp, 0), (0, px.height - fp), (px.width - fp, px.height - fp)] {
        let d: Vec<f32> = (y0..y0 + fp)
            .flat_map(|j| (x0..x0 + fp).map(move |i| (i, j)))
            .map(|(i, j)| distance(px.rgb(i, j), bg))
            .collect();
        let mut dd = d.clone();
        if median(&mut dd) < 0.08 {
            devs.extend(d);
        }
    }
    let full_sigma = if devs.is_empty() { coarse_sigma } else { sigma(devs) };
    Ok((bg, coarse_sigma, full_sigma))
}

/// Otsu's threshold on values in 0–1.
fn otsu(values: impl Iterator<Item = f32>) -> f32 {
    let mut hist = [0u64; 256];
    let mut n = 0u64;
    for v in values {
        hist[((v.clamp(0.0, 1.0) * 255.0) as usize).min(255)] += 1;
        n += 1;
    }
    let total: f64 = hist.iter().enumerate().map(|(i, &h)| i as f64 * h as f64).sum();
    let (mut w0, mut sum0, mut best, mut best_t) = (0f64, 0f64, -1f64, 0usize);
    for (t, &h) in hist.iter().enumerate() {
        w0 += h as f64;
        sum0 += t as f64 * h as f64;
        let w1 = n as f64 - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (total - sum0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_t = t;
        }
    }
    (best_t as f32 + 1.0) / 255.0
}

/// The largest 4-connected region of `mask` (w × h), as a mask. Works on runs of set pixels
/// (a disc is one or two runs a row): runs that overlap in consecutive rows are joined in a
/// union-find.
fn largest_region(mask: &[bool], w: u32, h: u32) -> Vec<bool> {
    let w = w as usize;
    // (row, start, end) of each run, and the index of each row's first run.
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    let mut row_start = Vec::with_capacity(h as usize + 1);
    for (j, row) in mask.chunks_exact(w).enumerate() {
        row_start.push(runs.len());
        let mut i = 0;
        while i < w {
            if row[i] {
                let a = i;
                while i < w && row[i] {
                    i += 1;
                }
                runs.push((j, a, i));
            } else {
                i += 1;
            }
        }
    }
    row_start.push(runs.len());
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for j in 1..h as usize {
        let (mut p, p_end) = (row_start[j - 1], row_start[j]);
        let (mut q, q_end) = (row_start[j], row_start[j + 1]);
        while p < p_end && q < q_end {
            let (a, b) = ((runs[p].1, runs[p].2), (runs[q].1, runs[q].2));
            if a.0 < b.1 && b.0 < a.1 {
                let (ra, rb) = (find(&mut parent, p), find(&mut parent, q));
                parent[ra.max(rb)] = ra.min(rb);
            }
            if a.1 < b.1 {
                p += 1;
            } else {
                q += 1;
            }
        }
    }
    let mut size = vec![0usize; runs.len()];
    for (k, &(_, a, b)) in runs.iter().enumerate() {
        let r = find(&mut parent, k);
        size[r] += b - a;
    }
    let mut out = vec![false; mask.len()];
    let Some(best) = (0..runs.len()).max_by_key(|&k| size[k]) else { return out };
    for (k, &(j, a, b)) in runs.iter().enumerate() {
        if find(&mut parent, k) == best {
            out[j * w + a..j * w + b].fill(true);
        }
    }
    out
}

/// Step 3: the tangent estimate from the region's outermost pixels in M directions. Returns
/// `None` when fewer than three tangents are unclipped.
fn tangent_estimate(region: &[bool], coarse: &Coarse, rotations: usize) -> Option<Circle> {
    let (w, h) = (coarse.width, coarse.height);
    let f = f64::from(coarse.factor);
    // Each row's outermost pixels hold every extreme the scans can meet (the extremes of a set
    // along any direction lie on its convex hull, and the hull's vertices are among them).
    let mut ends = Vec::new();
    for j in 0..h {
        let row = &region[(j * w) as usize..((j + 1) * w) as usize];
        if let (Some(a), Some(b)) = (row.iter().position(|&m| m), row.iter().rposition(|&m| m)) {
            ends.push((a as u32, j));
            if b != a {
                ends.push((b as u32, j));
            }
        }
    }
    if ends.is_empty() {
        return None;
    }
    // Full-resolution extent of the frame, to tell a real tangent from the frame's edge.
    let on_frame = |i: u32, j: u32| i == 0 || j == 0 || i + 1 == w || j + 1 == h;
    let mut rows: Vec<[f64; 3]> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    // Rotation m turns the scan frame by m·90°/M; its x' and y' scans are two directions.
    for k in 0..2 * rotations {
        let (m, quarter) = (k / 2, k % 2);
        let th = (m as f64 / rotations as f64 + quarter as f64) * std::f64::consts::FRAC_PI_2;
        let n = DVec2::new(th.cos(), th.sin());
        let (mut hi, mut lo) = ((f64::MIN, (0, 0)), (f64::MAX, (0, 0)));
        for &(i, j) in &ends {
            let p = (DVec2::new(f64::from(i), f64::from(j)) + 0.5) * f;
            let t = n.dot(p);
            if t > hi.0 {
                hi = (t, (i, j));
            }
            if t < lo.0 {
                lo = (t, (i, j));
            }
        }
        // A tangent touches the disc at the outer edge of its outermost pixel, half a pixel
        // beyond that pixel's centre (for θ = 0 this is SPEC §5's x2 + 1 and x1).
        hi.0 += 0.5 * f;
        lo.0 -= 0.5 * f;
        if !on_frame(hi.1 .0, hi.1 .1) {
            rows.push([n.x, n.y, 1.0]);
            rhs.push(hi.0);
        }
        if !on_frame(lo.1 .0, lo.1 .1) {
            rows.push([n.x, n.y, -1.0]);
            rhs.push(lo.0);
        }
    }
    let x = least_squares3(&rows, &rhs)?;
    (x[2] > 0.0).then(|| Circle::new(x[0], x[1], x[2]))
}

/// Least squares for three unknowns through the normal equations; `None` when singular.
fn least_squares3(rows: &[[f64; 3]], rhs: &[f64]) -> Option<[f64; 3]> {
    if rows.len() < 3 {
        return None;
    }
    let mut a = [[0f64; 3]; 3];
    let mut b = [0f64; 3];
    for (r, &y) in rows.iter().zip(rhs) {
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += r[i] * r[j];
            }
            b[i] += r[i] * y;
        }
    }
    solve3(a, b)
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let m = glam::DMat3::from_cols_array_2d(&a).transpose();
    if m.determinant().abs() < 1e-9 * m.to_cols_array().iter().map(|v| v.abs()).fold(0.0, f64::max).powi(3).max(1e-300) {
        return None;
    }
    let x = m.inverse() * glam::DVec3::from_array(b);
    Some(x.to_array())
}

/// The full-resolution distance from the surround at continuous position `p`, bilinear.
fn distance_at(px: &Pixels<'_>, bg: [f32; 3], p: DVec2) -> f32 {
    let q = p - DVec2::splat(0.5);
    let (x0, y0) = (q.x.floor(), q.y.floor());
    let (fx, fy) = ((q.x - x0) as f32, (q.y - y0) as f32);
    let clampi = |v: f64, n: u32| (v.max(0.0) as u32).min(n - 1);
    let (i0, j0) = (clampi(x0, px.width), clampi(y0, px.height));
    let (i1, j1) = (clampi(x0 + 1.0, px.width), clampi(y0 + 1.0, px.height));
    let d = |i, j| distance(px.rgb(i, j), bg);
    let top = d(i0, j0) * (1.0 - fx) + d(i1, j0) * fx;
    let bottom = d(i0, j1) * (1.0 - fx) + d(i1, j1) * fx;
    top * (1.0 - fy) + bottom * fy
}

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

/// Step 4 on one ray: the rim point along direction `u` from `c`, searching radii `lo..hi`.
/// The march finds the rim on the binarised copy first (in steps of half its pixel), then to a
/// pixel at full resolution in a window around that, then to a fraction of a pixel. `None`
/// when the ray leaves the frame while still inside the picture (clipped), or finds no
/// crossing.
fn rim_on_ray(px: &Pixels<'_>, b: &Binarised, tau: f32, c: DVec2, u: DVec2, lo: f64, hi: f64) -> Option<f64> {
    let (w, h) = (f64::from(px.width), f64::from(px.height));
    let bg = b.bg;
    // How far the ray stays inside the frame (with a pixel's margin for the bilinear sample).
    let mut exit = f64::INFINITY;
    for (uc, cc, size) in [(u.x, c.x, w), (u.y, c.y, h)] {
        if uc > 1e-12 {
            exit = exit.min((size - 1.0 - cc) / uc);
        } else if uc < -1e-12 {
            exit = exit.min((1.0 - cc) / uc);
        }
    }
    let start = hi.min(exit);
    if start <= lo {
        return None;
    }
    let at = |t: f64| distance_at(px, bg, c + u * t);
    let f = f64::from(b.coarse.factor);
    let (from, to) = if b.coarse.factor > 1 {
        let at_coarse = |t: f64| b.coarse_distance(c + u * t);
        let tcc = march(at_coarse, b.coarse_tau, start, lo, f / 2.0)?;
        ((tcc + 2.0 * f).min(start), (tcc - 2.0 * f - 4.0).max(lo))
    } else {
        (start, lo)
    };
    let mut tc = march(at, tau, from, to, 0.5)?;
    if tc >= from - 0.25 && from < start {
        // Bright already where the window starts: the coarse guess was short; search the
        // whole ray.
        tc = march(at, tau, start, lo, 0.5)?;
    }
    if tc >= start - 0.25 {
        // Bright already where the ray leaves the frame: the rim is beyond it (clipped).
        return None;
    }
    // The local mid level between the two sides, then the crossing of it, to 1/8 px.
    let side = |a: f64, b: f64| {
        let mut v: Vec<f32> = (0..8).map(|k| at(a + (b - a) * f64::from(k) / 7.0)).collect();
        median(&mut v)
    };
    let inner = side(tc - 6.0, tc - 2.0);
    let outer = side((tc + 2.0).min(start), (tc + 6.0).min(start));
    if inner - outer < tau * 0.5 {
        return None;
    }
    let level = (inner + outer) / 2.0;
    let mut prev = (tc + 2.5, at(tc + 2.5));
    let mut t = tc + 2.5;
    while t > tc - 3.0 {
        t -= 0.125;
        let v = at(t);
        if v >= level && prev.1 < level {
            let f = f64::from((level - prev.1) / (v - prev.1));
            return Some(prev.0 + (t - prev.0) * f);
        }
        prev = (t, v);
    }
    None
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

/// Least-squares circle (algebraic fit, then Gauss-Newton on the geometric distance).
fn fit_circle(points: &[DVec2], start: Circle) -> Circle {
    let mut c = start;
    for _ in 0..10 {
        let centre = DVec2::new(c.cx, c.cy);
        let mut rows = Vec::with_capacity(points.len());
        let mut rhs = Vec::with_capacity(points.len());
        for &p in points {
            let d = p - centre;
            let len = d.length().max(1e-9);
            // residual r = |p - c| - R; Jacobian (-dx/len, -dy/len, -1)
            rows.push([-d.x / len, -d.y / len, -1.0]);
            rhs.push(-(len - c.radius));
        }
        let Some(step) = least_squares3(&rows, &rhs) else { break };
        c = Circle::new(c.cx + step[0], c.cy + step[1], c.radius + step[2]);
        if step.iter().map(|s| s.abs()).fold(0.0, f64::max) < 1e-6 {
            break;
        }
    }
    c
}

fn residual(c: &Circle, p: DVec2) -> f64 {
    ((p - DVec2::new(c.cx, c.cy)).length() - c.radius).abs()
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

/// The fraction of a circle's circumference inside a `w × h` frame.
fn visible_fraction(c: &Circle, w: u32, h: u32) -> f64 {
    let n = 720;
    let inside = (0..n)
        .filter(|&k| {
            let a = k as f64 / n as f64 * std::f64::consts::TAU;
            let p = DVec2::new(c.cx + c.radius * a.cos(), c.cy + c.radius * a.sin());
            p.x >= 0.0 && p.y >= 0.0 && p.x <= f64::from(w) && p.y <= f64::from(h)
        })
        .count();
    inside as f64 / n as f64
}

/// Steps 1–2 on a picture: the surround, the threshold and the disc region.
struct Binarised {
    coarse: Coarse,
    /// The coarse copy's distance from the surround, and the threshold the rays use on it.
    distance: Vec<f32>,
    coarse_tau: f32,
    bg: [f32; 3],
    full_sigma: f32,
    otsu: f32,
    region: Vec<bool>,
    area: usize,
}

/// `img` itself when the detector reads its layout directly, else an f32 RGB copy.
fn readable(img: &DynamicImage) -> std::borrow::Cow<'_, DynamicImage> {
    use DynamicImage as D;
    match img {
        D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_)
        | D::ImageLuma16(_) | D::ImageLumaA16(_) | D::ImageRgb16(_) | D::ImageRgba16(_)
        | D::ImageRgb32F(_) | D::ImageRgba32F(_) => std::borrow::Cow::Borrowed(img),
        other => std::borrow::Cow::Owned(D::ImageRgb32F(other.to_rgb32f())),
    }
}

impl Binarised {
    /// The coarse distance map at full-resolution position `p`, bilinear.
    fn coarse_distance(&self, p: DVec2) -> f32 {
        let (w, h) = (self.coarse.width, self.coarse.height);
        let q = p / f64::from(self.coarse.factor) - DVec2::splat(0.5);
        let (x0, y0) = (q.x.floor(), q.y.floor());
        let (fx, fy) = ((q.x - x0) as f32, (q.y - y0) as f32);
        let clampi = |v: f64, n: u32| (v.max(0.0) as u32).min(n - 1);
        let (i0, j0) = (clampi(x0, w), clampi(y0, h));
        let (i1, j1) = (clampi(x0 + 1.0, w), clampi(y0 + 1.0, h));
        let d = |i: u32, j: u32| self.distance[(j * w + i) as usize];
        let top = d(i0, j0) * (1.0 - fx) + d(i1, j0) * fx;
        let bottom = d(i0, j1) * (1.0 - fx) + d(i1, j1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

fn floor(sigma: f32) -> f32 {
    5.0 * sigma + 0.02
}

fn binarise(px: &Pixels<'_>) -> Result<Binarised, NoCircle> {
    if px.width < 16 || px.height < 16 {
        return Err(NoCircle::TooSmall(px.width, px.height));
    }
    let coarse = Coarse::new(px);
    let (bg, coarse_sigma, full_sigma) = surround(px, &coarse)?;
    // Otsu on the distance from the surround, lowered towards the noise floor so that a
    // vignetted rim stays above it.
    let dist: Vec<f32> = coarse.rgb.iter().map(|&c| distance(c, bg)).collect();
    let t_otsu = otsu(dist.iter().copied());
    let tau = t_otsu.min(floor(coarse_sigma).max(0.3 * t_otsu));
    let mask: Vec<bool> = dist.iter().map(|&d| d > tau).collect();
    // The rays look for the outermost content, above the noise floor alone.
    let march_tau = t_otsu.min(floor(coarse_sigma));
    let region = largest_region(&mask, coarse.width, coarse.height);
    let area = region.iter().filter(|&&m| m).count();
    if area < (coarse.width * coarse.height / 50) as usize {
        return Err(NoCircle::NoContent);
    }
    Ok(Binarised { coarse, distance: dist, coarse_tau: march_tau, bg, full_sigma, otsu: t_otsu, region, area })
}

fn seed_of(b: &Binarised, rotations: usize) -> Result<Circle, NoCircle> {
    tangent_estimate(&b.region, &b.coarse, rotations)
        .ok_or_else(|| NoCircle::NoRim("the bright region has too few tangents inside the frame".into()))
}

/// The paper's estimate alone (steps 1–3): the four tangents of the disc in each of
/// `rotations` scan frames (the paper's M, turned by 90°/M each), turned back and averaged,
/// with no rim fit. [`detect`] starts from it with [`ROTATIONS`].
pub fn tangent_seed(img: &DynamicImage, rotations: usize) -> Result<Circle, NoCircle> {
    let img = readable(img);
    let px = Pixels::new(&img);
    seed_of(&binarise(&px)?, rotations.max(1))
}

/// The image circles of a dual-fisheye frame (SPEC §11): [`detect`] in the left half (the front
/// lens) and in the right half (the back lens), both in the frame's coordinates; on failure,
/// which half (`true` for the back) and why.
pub fn detect_dual(img: &DynamicImage) -> Result<(Detection, Detection), (bool, NoCircle)> {
    let split = img.width() / 2;
    let front = detect(&img.crop_imm(0, 0, split, img.height())).map_err(|e| (false, e))?;
    let mut back = detect(&img.crop_imm(split, 0, img.width() - split, img.height())).map_err(|e| (true, e))?;
    let dx = f64::from(split);
    back.circle.cx += dx;
    back.seed.cx += dx;
    for p in back.inliers.iter_mut().chain(back.outliers.iter_mut()) {
        p.x += dx;
    }
    Ok((front, back))
}

/// Finds the image circle of a fisheye picture.
pub fn detect(img: &DynamicImage) -> Result<Detection, NoCircle> {
    let img = readable(img);
    let px = Pixels::new(&img);
    let b = binarise(&px)?;
    let seed = seed_of(&b, ROTATIONS)?;
    let (coarse, bg, region, area) = (&b.coarse, b.bg, &b.region, b.area);

    // Step 4: rim points at full resolution, then a robust fit.
    // On the rays the rim is the outermost content that stands out from the surround's noise.
    let tau = b.otsu.min(floor(b.full_sigma));
    let centre = DVec2::new(seed.cx, seed.cy);
    let margin = 0.2 * seed.radius + 3.0 * f64::from(coarse.factor);
    let (lo, hi) = ((seed.radius - margin).max(1.0), seed.radius + margin);
    let mut points = Vec::new();
    let mut in_frame = 0usize;
    for k in 0..RAYS {
        let a = k as f64 / RAYS as f64 * std::f64::consts::TAU;
        let u = DVec2::new(a.cos(), a.sin());
        let rim = centre + u * seed.radius;
        let inside = rim.x > 1.0 && rim.y > 1.0 && rim.x < f64::from(px.width) - 1.0 && rim.y < f64::from(px.height) - 1.0;
        if !inside {
            continue;
        }
        in_frame += 1;
        if let Some(t) = rim_on_ray(&px, &b, tau, centre, u, lo, hi) {
            points.push(centre + u * t);
        }
    }
    if points.len() < 12 {
        return Err(NoCircle::NoRim(format!(
            "only {} rim points were found on {in_frame} rays inside the frame",
            points.len()
        )));
    }
    let (circle, mask) = robust_fit(&points, seed);
    let (inliers, outliers): (Vec<_>, Vec<_>) = points.iter().zip(&mask).partition(|(_, &m)| m);
    let inliers: Vec<DVec2> = inliers.into_iter().map(|(p, _)| *p).collect();
    let outliers: Vec<DVec2> = outliers.into_iter().map(|(p, _)| *p).collect();
    let rim_visible = visible_fraction(&circle, px.width, px.height);
    let confidence = inliers.len() as f64 / in_frame.max(1) as f64;
    if confidence < 0.4 || inliers.len() < 12 {
        return Err(NoCircle::NoRim(format!(
            "only {:.0} % of the rim rays agree on one circle",
            confidence * 100.0
        )));
    }
    // The region must look like a disc: mostly inside the circle.
    let f = f64::from(coarse.factor);
    let outside = region
        .iter()
        .enumerate()
        .filter(|(k, &m)| {
            let p = DVec2::new(
                (*k as u32 % coarse.width) as f64 + 0.5,
                (*k as u32 / coarse.width) as f64 + 0.5,
            ) * f;
            m && (p - DVec2::new(circle.cx, circle.cy)).length() > circle.radius + 2.0 * f + 2.0
        })
        .count();
    if outside as f64 > 0.05 * area as f64 {
        return Err(NoCircle::NoRim(format!(
            "{:.0} % of the bright region lies outside the best circle",
            outside as f64 / area as f64 * 100.0
        )));
    }
    Ok(Detection { circle, confidence, rim_visible, seed, inliers, outliers, surround: bg, threshold: tau })
}

/// A picture of what the detector found: the input (as 8-bit RGB, dimmed a little) with the
/// fitted circle and its centre in green, the rim points that support it in cyan and the ones
/// rejected in red.
pub fn overlay(img: &DynamicImage, d: &Detection) -> image::RgbImage {
    let mut out = img.to_rgb8();
    for p in out.pixels_mut() {
        p.0 = p.0.map(|v| (u16::from(v) * 3 / 4) as u8);
    }
    let (w, h) = (out.width(), out.height());
    let thick = (f64::from(w.min(h)) / 300.0).max(1.5);
    let mut dot = |p: DVec2, r: f64, c: [u8; 3]| {
        let (x0, x1) = ((p.x - r).floor().max(0.0) as u32, (p.x + r).ceil().min(f64::from(w)) as u32);
        let (y0, y1) = ((p.y - r).floor().max(0.0) as u32, (p.y + r).ceil().min(f64::from(h)) as u32);
        for y in y0..y1 {
            for x in x0..x1 {
                let q = DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
                if (q - p).length() <= r {
                    out.put_pixel(x, y, image::Rgb(c));
                }
            }
        }
    };
    let c = d.circle;
    let centre = DVec2::new(c.cx, c.cy);
    let steps = (c.radius * std::f64::consts::TAU / (thick * 0.5)).ceil() as usize;
    for k in 0..steps {
        let a = k as f64 / steps as f64 * std::f64::consts::TAU;
        dot(centre + DVec2::new(a.cos(), a.sin()) * c.radius, thick / 2.0, [40, 255, 80]);
    }
    let arm = thick * 8.0;
    let n = (arm * 2.0 / (thick * 0.5)).ceil() as usize;
    for k in 0..=n {
        let t = -arm + 2.0 * arm * k as f64 / n as f64;
        dot(centre + DVec2::new(t, 0.0), thick / 2.0, [40, 255, 80]);
        dot(centre + DVec2::new(0.0, t), thick / 2.0, [40, 255, 80]);
    }
    for &p in &d.inliers {
        dot(p, thick * 0.9, [0, 220, 255]);
    }
    for &p in &d.outliers {
        dot(p, thick * 1.2, [255, 40, 40]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_region_joins_overlapping_runs_only() {
        // Two regions: a U shape (joined only through its bottom row) and a larger bar that
        // touches the U diagonally, which 4-connectivity does not join.
        let rows = [
            "#..#......",
            "#..#......",
            "####......",
            "....######",
            "....######",
        ];
        let mask: Vec<bool> = rows.iter().flat_map(|r| r.chars().map(|c| c == '#')).collect();
        let got = largest_region(&mask, 10, 5);
        let want: Vec<bool> = rows
            .iter()
            .enumerate()
            .flat_map(|(j, r)| r.chars().map(move |c| c == '#' && j >= 3))
            .collect();
        assert_eq!(got, want);
        let u_only: Vec<bool> = mask.iter().enumerate().map(|(k, &m)| m && k < 30).collect();
        assert_eq!(largest_region(&u_only, 10, 5), u_only);
    }
}
