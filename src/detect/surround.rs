//! Steps 1-2: the picture's samples, the surround from the uniform corners, and the disc
//! binarised on a reduced copy.

use glam::DVec2;
use image::DynamicImage;

use super::{NoCircle, COARSE_SIDE};

/// The smallest departure from the surround that counts as light (3 levels of 255): a clean
/// synthetic surround has no noise to scale a threshold by.
const LEAST_DEPARTURE: f32 = 3.0 / 255.0;

/// Samples of an image, read as RGB in 0–1 whatever the layout (alpha is ignored).
pub(super) struct Pixels<'a> {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) data: Samples<'a>,
    pub(super) channels: usize,
}

pub(super) enum Samples<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
    F32(&'a [f32]),
}

impl<'a> Pixels<'a> {
    pub(super) fn new(img: &'a DynamicImage) -> Self {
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
pub(super) struct Background {
    pub(super) colour: [f32; 3],
    pub(super) polarity: Polarity,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Polarity {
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
    pub(super) fn departure(&self, rgb: [f32; 3]) -> f32 {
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
pub(super) struct Coarse {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) factor: u32,
    pub(super) rgb: Vec<[f32; 3]>,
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

pub(super) fn median(v: &mut [f32]) -> f32 {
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


/// The full-resolution colour (RGB, 0–1) at continuous position `p`, bilinear, clamped to
/// the frame.
pub(super) fn rgb_at(px: &Pixels<'_>, p: DVec2) -> [f32; 3] {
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


/// Steps 1–2 on a picture: the surround, the threshold and the disc region.
pub(super) struct Binarised {
    pub(super) coarse: Coarse,
    /// The coarse copy's departure from the surround ([`Background::departure`]), and the
    /// threshold the rays use on it.
    pub(super) distance: Vec<f32>,
    pub(super) coarse_tau: f32,
    pub(super) bg: Background,
    pub(super) full_sigma: f32,
    pub(super) otsu: f32,
    pub(super) region: Vec<bool>,
    pub(super) area: usize,
}

/// `img` itself when the detector reads its layout directly, else an f32 RGB copy.
pub(super) fn readable(img: &DynamicImage) -> std::borrow::Cow<'_, DynamicImage> {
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
    pub(super) fn coarse_distance(&self, p: DVec2) -> f32 {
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

/// How far Otsu's threshold is lowered towards the noise floor: to this share of it at most.
pub(super) const LOWERED: f32 = 0.3;

/// Steps 1-2: the surround, and the disc's region above Otsu's threshold lowered to the share
/// `lowered` of it (but not into the surround's noise).
pub(super) fn binarise(px: &Pixels<'_>, lowered: f32) -> Result<Binarised, NoCircle> {
    if px.width < 16 || px.height < 16 {
        return Err(NoCircle::TooSmall(px.width, px.height));
    }
    let coarse = Coarse::new(px);
    let Surround { background: bg, coarse_sigma, full_sigma, coarse_departure } = surround(px, &coarse)?;
    // Otsu on the distance from the surround, lowered towards the noise floor so that a
    // vignetted rim stays above it.
    let dist: Vec<f32> = coarse.rgb.iter().map(|&c| bg.departure(c)).collect();
    let t_otsu = otsu(dist.iter().copied());
    let tau = t_otsu.min(floor(coarse_sigma).max(lowered * t_otsu));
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
