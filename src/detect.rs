//! Automatic image-circle detection on the CPU (SPEC §5, the paper's section 2), made robust.
//!
//! 1. **Surround.** The four corner patches of a fisheye picture lie outside the circle; the
//!    uniform ones give the surround colour (black, or white, or anything flat) and its noise.
//! 2. **Binarise.** Each pixel's departure from the surround colour (the largest channel
//!    difference, the way a picture departs from that surround: see step 4) is thresholded with Otsu's method, lowered where needed so that a vignetted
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
//!    picture. The rim is where the light ends: on each ray, the outermost sustained departure
//!    from the surround (anything that is not the surround, a dim housing ring included), found
//!    on the reduced copy first, then on a profile averaged across the ray, against the level
//!    and noise of the surround on that ray just outside it. Which way is a departure depends on
//!    the surround: lighter than a dark one (a black barrel darker than the sensor's glow in the
//!    corners is not light), darker than a white one. A glow fainter than a tenth of the rim's
//!    contrast (flare, JPEG ringing) is passed over; a rim blurred or vignetted into the surround
//!    is followed up to its top; the rim point is placed to a fraction of a pixel at the mid
//!    level between the two sides. Rays whose rim is outside the frame are skipped. A RANSAC
//!    circle fit with a least-squares polish keeps the rim points that agree; dark content that
//!    touches the rim (a black floor) gives points inside the circle, which are rejected. Where
//!    the fit moved the centre by more than 1 % of the radius (a seed pulled aside by a ring that
//!    the binarised copy holds only in part), the rays are cast again from the fitted centre. A
//!    ring seen on part of the rim only (the rays elsewhere find the picture's edge) is told by
//!    a consistent gap outside the circle of the steepest edges, which shares its centre.
//!    The supporting points' scatter is the fit's residual; where they show an ellipse (pixels
//!    that are not square), it is reported beside the circle.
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
    /// The root-mean-square distance of the supporting rim points from the circle, px.
    pub residual: f64,
    /// The rim as an ellipse, where it is measurably one (sensor pixels that are not square,
    /// a calibration's affine terms); `circle` is still the circle that `--circle` takes.
    pub ellipse: Option<Ellipse>,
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

/// The surround colour, and which way a picture departs from it: lighter than a dark surround
/// (no light reaches it; where a black lens barrel is darker still than the sensor's glow in
/// the corners, that is not light), darker than a bright one, either way from a mid grey.
#[derive(Debug, Clone, Copy)]
struct Background {
    colour: [f32; 3],
    polarity: Polarity,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Polarity {
    Lighter,
    Darker,
    Either,
}

impl Background {
    fn new(colour: [f32; 3]) -> Self {
        let mean = colour.iter().sum::<f32>() / 3.0;
        let polarity = if mean < 0.3 {
            Polarity::Lighter
        } else if mean > 0.7 {
            Polarity::Darker
        } else {
            Polarity::Either
        };
        Self { colour, polarity }
    }

    /// How far `rgb` departs from the surround, the way a picture would (largest channel).
    #[inline]
    fn departure(&self, rgb: [f32; 3]) -> f32 {
        let d = |k: usize| match self.polarity {
            Polarity::Lighter => (rgb[k] - self.colour[k]).max(0.0),
            Polarity::Darker => (self.colour[k] - rgb[k]).max(0.0),
            Polarity::Either => (rgb[k] - self.colour[k]).abs(),
        };
        d(0).max(d(1)).max(d(2))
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

/// What the uniform corner patches say about the surround.
struct Surround {
    /// Its colour (RGB, 0–1) and polarity.
    background: Background,
    /// The robust standard deviation of the distance from it, on the coarse copy and at full
    /// resolution.
    coarse_sigma: f32,
    full_sigma: f32,
    /// The least distance from it on the coarse copy that stands out of its noise: the median
    /// distance of its cells plus five robust deviations about that median (the distance, the
    /// largest of three channels' differences, is never negative, so noise has a level).
    coarse_departure: f32,
}

/// A corner patch of the reduced copy: its median colour, the median and 90th percentile of
/// its cells' distances from that, and the cells.
struct Patch {
    median: [f32; 3],
    spread: f32,
    p90: f32,
    cells: Vec<[f32; 3]>,
}

/// The surround from the uniform corner patches.
fn surround(px: &Pixels<'_>, coarse: &Coarse) -> Result<Surround, NoCircle> {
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
        patches.push(Patch { median: med, spread, p90, cells });
    }
    let uniform: Vec<&Patch> = patches.iter().filter(|q| q.spread < 0.06 && q.p90 < 0.15).collect();
    // The surround is the colour most uniform patches agree on.
    let best = uniform
        .iter()
        .map(|a| (a, uniform.iter().filter(|b| distance(a.median, b.median) < 0.08).count()))
        .max_by_key(|(_, n)| *n);
    let Some((bg, agree)) = best else { return Err(NoCircle::NoSurround) };
    if agree < 2 {
        return Err(NoCircle::NoSurround);
    }
    let background = Background::new(bg.median);
    let bg = bg.median;
    let sigma = |vals: Vec<f32>| {
        let mut v = vals;
        median(&mut v) * 1.4826 + 1e-3
    };
    let agreeing = || uniform.iter().filter(|u| distance(u.median, bg) < 0.08);
    let coarse_sigma = sigma(agreeing().map(|u| u.spread).collect());
    let mut cells: Vec<f32> = agreeing().flat_map(|u| u.cells.iter().map(|&c| background.departure(c))).collect();
    let level = median(&mut cells);
    let mut dev: Vec<f32> = cells.iter().map(|d| (d - level).abs()).collect();
    let coarse_departure = level + 5.0 * 1.4826 * median(&mut dev);
    // Full-resolution noise from the same corners, pixel by pixel.
    let fp = (px.width.min(px.height) / 25).clamp(2, 64);
    let mut devs = Vec::new();
    for (x0, y0) in [(0, 0), (px.width - fp, 0), (0, px.height - fp), (px.width - fp, px.height - fp)] {
        let d: Vec<f32> = (y0..y0 + fp)
            .flat_map(|j| (x0..x0 + fp).map(move |i| (i, j)))
            .map(|(i, j)| background.departure(px.rgb(i, j)))
            .collect();
        let mut dd = d.clone();
        if median(&mut dd) < 0.08 {
            devs.extend(d);
        }
    }
    let full_sigma = if devs.is_empty() { coarse_sigma } else { sigma(devs) };
    Ok(Surround { background, coarse_sigma, full_sigma, coarse_departure })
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

/// Least squares for three unknowns; `None` when singular.
fn least_squares3(rows: &[[f64; 3]], rhs: &[f64]) -> Option<[f64; 3]> {
    if rows.len() < 3 {
        return None;
    }
    least_squares(rows, rhs).map(|(x, _)| x)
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

/// The full-resolution colour (RGB, 0–1) at continuous position `p`, bilinear, clamped to
/// the frame.
fn rgb_at(px: &Pixels<'_>, p: DVec2) -> [f32; 3] {
    fn lerp4<T: Copy + Into<f32>>(d: &[T], ch: usize, k: [usize; 4], w: [f32; 4], scale: f32) -> [f32; 3] {
        let mut out = [0f32; 3];
        for (&k, &w) in k.iter().zip(&w) {
            if ch < 3 {
                let v = d[k].into() * w;
                out = out.map(|o| o + v);
            } else {
                for (o, c) in out.iter_mut().zip(&d[k..k + 3]) {
                    *o += (*c).into() * w;
                }
            }
        }
        out.map(|o| o * scale)
    }
    // Clamped to the first and last pixel centres first, so that truncation is the floor (a
    // call into libm on x86-64's baseline, and this runs a few hundred thousand times).
    let (w, h) = (px.width as usize, px.height as usize);
    let q = (p - DVec2::splat(0.5)).max(DVec2::ZERO).min(DVec2::new((w - 1) as f64, (h - 1) as f64));
    let (i0, j0) = (q.x as usize, q.y as usize);
    let (fx, fy) = ((q.x - i0 as f64) as f32, (q.y - j0 as f64) as f32);
    let (i1, j1) = ((i0 + 1).min(w - 1), (j0 + 1).min(h - 1));
    let ch = px.channels;
    let k = [(j0 * w + i0) * ch, (j0 * w + i1) * ch, (j1 * w + i0) * ch, (j1 * w + i1) * ch];
    let wt = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
    match &px.data {
        Samples::U8(d) => lerp4(d, ch, k, wt, 1.0 / 255.0),
        Samples::U16(d) => lerp4(d, ch, k, wt, 1.0 / 65535.0),
        Samples::F32(d) => lerp4(d, ch, k, wt, 1.0),
    }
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

/// Least squares through the normal equations for `N` unknowns; the solution and the inverse
/// of the normal matrix (the covariance up to the residual variance), `None` when singular.
fn least_squares<const N: usize>(rows: &[[f64; N]], rhs: &[f64]) -> Option<([f64; N], [[f64; N]; N])> {
    let mut a = [[0f64; N]; N];
    let mut b = [0f64; N];
    for (r, &y) in rows.iter().zip(rhs) {
        for i in 0..N {
            for j in 0..N {
                a[i][j] += r[i] * r[j];
            }
            b[i] += r[i] * y;
        }
    }
    // Gauss-Jordan with partial pivoting on [a | I].
    let mut inv = [[0f64; N]; N];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale = a.iter().flatten().fold(0f64, |m, v| m.max(v.abs()));
    for col in 0..N {
        let p = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, p);
        inv.swap(col, p);
        b.swap(col, p);
        let d = a[col][col];
        for j in 0..N {
            a[col][j] /= d;
            inv[col][j] /= d;
        }
        b[col] /= d;
        for i in 0..N {
            if i != col {
                let k = a[i][col];
                for j in 0..N {
                    a[i][j] -= k * a[col][j];
                    inv[i][j] -= k * inv[col][j];
                }
                b[i] -= k * b[col];
            }
        }
    }
    Some((b, inv))
}

/// The rim as an ellipse, where the supporting points show one. Close to a circle an ellipse's
/// distance from the circle's centre is `r(φ) ≈ R + dx·cos φ + dy·sin φ + m·cos 2(φ - θ)`
/// (the first harmonic moves the centre; the second is the ellipse, semi-axes `R ± m`, the
/// major one at θ; the terms left out are of order m²/R, thousandths of a pixel at 0.5 %),
/// which is linear in its five unknowns. The ellipse is reported when `m` is at least five of
/// its standard errors, at least the points' scatter about the ellipse, and 0.05 % of R: a
/// difference the points measure, not the noise of a soft or flared rim.
fn ellipse_of(points: &[DVec2], c: &Circle) -> Option<Ellipse> {
    if points.len() < 20 {
        return None;
    }
    let centre = DVec2::new(c.cx, c.cy);
    let (rows, rhs): (Vec<[f64; 5]>, Vec<f64>) = points
        .iter()
        .map(|&p| {
            let d = p - centre;
            let phi = d.y.atan2(d.x);
            ([1.0, phi.cos(), phi.sin(), (2.0 * phi).cos(), (2.0 * phi).sin()], d.length())
        })
        .unzip();
    let (x, cov) = least_squares(&rows, &rhs)?;
    let rms = (rows
        .iter()
        .zip(&rhs)
        .map(|(r, y)| (y - r.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>()).powi(2))
        .sum::<f64>()
        / (points.len() - 5) as f64)
        .sqrt();
    let m = x[3].hypot(x[4]);
    let sigma_m = rms * ((cov[3][3] + cov[4][4]) / 2.0).sqrt();
    if m < 5.0 * sigma_m || m < rms || 2.0 * m < 0.0005 * x[0] {
        return None;
    }
    let angle = (x[4].atan2(x[3]) / 2.0).to_degrees().rem_euclid(180.0);
    Some(Ellipse { cx: c.cx + x[1], cy: c.cy + x[2], major: x[0] + m, minor: x[0] - m, angle_deg: angle })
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
    /// The coarse copy's departure from the surround ([`Background::departure`]), and the
    /// threshold the rays use on it.
    distance: Vec<f32>,
    coarse_tau: f32,
    bg: Background,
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
    /// The coarse copy's departure from the surround at full-resolution position `p`, bilinear.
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
    let Surround { background: bg, coarse_sigma, full_sigma, coarse_departure } = surround(px, &coarse)?;
    // Otsu on the distance from the surround, lowered towards the noise floor so that a
    // vignetted rim stays above it.
    let dist: Vec<f32> = coarse.rgb.iter().map(|&c| bg.departure(c)).collect();
    let t_otsu = otsu(dist.iter().copied());
    let tau = t_otsu.min(floor(coarse_sigma).max(0.3 * t_otsu));
    let mask: Vec<bool> = dist.iter().map(|&d| d > tau).collect();
    // The rays look for the outermost content, above the noise floor alone.
    let march_tau = t_otsu.min(coarse_departure.max(LEAST_DEPARTURE));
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
    Ok((front, back))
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

/// Finds the image circle of a fisheye picture.
pub fn detect(img: &DynamicImage) -> Result<Detection, NoCircle> {
    let img = readable(img);
    let px = Pixels::new(&img);
    let b = binarise(&px)?;
    let seed = seed_of(&b, ROTATIONS)?;
    let (coarse, bg, region, area) = (&b.coarse, b.bg, &b.region, b.area);

    // Step 4: rim points at full resolution, then a robust fit.
    let (points, edges, in_frame) = rim_points(&px, &b, &seed);
    if points.len() < 12 {
        return Err(NoCircle::NoRim(format!(
            "only {} rim points were found on {in_frame} rays inside the frame",
            points.len()
        )));
    }
    let (mut circle, mut mask) = robust_fit(&points, seed);
    // Rays again from the fitted centre where it moved from the seed's by more than 1 % of the
    // radius: a seed pulled aside by a rim that the binarised copy holds only in part (a housing
    // ring lit on one side) casts its rays obliquely across the rim, their windows off-centre.
    let (mut points, mut edges, mut in_frame) = (points, edges, in_frame);
    if (circle.cx - seed.cx).hypot(circle.cy - seed.cy) > (0.01 * circle.radius).max(1.0) {
        let (again, e, n) = rim_points(&px, &b, &circle);
        if again.len() >= 12 {
            (circle, mask) = robust_fit(&again, circle);
            (points, edges, in_frame) = (again, e, n);
        }
    }
    if let Some((ring, on)) = partial_ring(&points, &edges, (&circle, mask.iter().filter(|&&m| m).count()), in_frame, f64::from(coarse.factor)) {
        (circle, mask) = (ring, on);
    }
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
    // The scatter of the points on the circle (a partial ring's picture-edge supporters apart).
    let near: Vec<f64> = inliers.iter().map(|&p| residual(&circle, p)).filter(|&r| r < (0.01 * circle.radius).max(3.0)).collect();
    let residual = (near.iter().map(|r| r * r).sum::<f64>() / near.len().max(1) as f64).sqrt();
    let ellipse = ellipse_of(&inliers, &circle);
    Ok(Detection { circle, confidence, rim_visible, seed, inliers, outliers, residual, ellipse, surround: bg.colour })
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
