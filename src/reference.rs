//! The f64 CPU reference renderer: geometry.md §3 and §7-§9's chain through [`Mapping`] and geometry.md §4's samplers,
//! pixel by pixel. It is slow and plain on purpose; the GPU result is tested against it.

use glam::DVec2;

use crate::model::{gained, Mapping, BLEND_STEPS};
use crate::raster::{Channel, View};
use crate::Sampling;

/// Renders the corrected image of `src` on the CPU in f64. Outside the image circle every
/// channel gets the fill (0: black, and transparent where the last channel is alpha).
pub fn render<T: Channel>(src: View<'_, T>, mapping: &Mapping, interp: impl Into<Sampling>) -> Vec<T> {
    let (w, h) = (mapping.view.width, mapping.view.height);
    render_plane(src, mapping, interp, Plane::new((w, h), DVec2::ONE, DVec2::ZERO, T::default()))
}

/// A plane for [`render_plane`]: its output size, where its samples sit on the frame's grid
/// (`plane · scale + offset`: 1 and 0 for a full plane, 2 and 0 or −0.5 for subsampled chroma
/// by its siting), the fill outside the circle, and its largest sample value, which samples
/// are clamped to (a 10-bit plane in 16-bit samples: 1023; wide kernels overshoot and gains
/// brighten), as the shader's `params.peak`.
#[derive(Debug, Clone, Copy)]
pub struct Plane<T> {
    /// The output plane's width and height.
    pub out_size: (u32, u32),
    /// Plane to frame coordinates, per axis.
    pub scale: DVec2,
    /// See `scale`.
    pub offset: DVec2,
    /// The value outside the circle.
    pub fill: T,
    /// The largest sample value.
    pub peak: T,
}

impl<T: Channel> Plane<T> {
    /// A plane whose samples may take every value of `T`.
    pub fn new(out_size: (u32, u32), scale: DVec2, offset: DVec2, fill: T) -> Self {
        Self { out_size, scale, offset, fill, peak: T::MAX }
    }

    /// The same plane with samples up to `peak`.
    pub fn with_peak(self, peak: T) -> Self {
        Self { peak, ..self }
    }
}

/// Renders one plane of `src`'s kind whose samples sit on the frame's grid as `plane` says:
/// the chain runs in frame coordinates, as the shader's does.
pub fn render_plane<T: Channel>(src: View<'_, T>, mapping: &Mapping, interp: impl Into<Sampling>, plane: Plane<T>) -> Vec<T> {
    let sampling = interp.into();
    let Plane { out_size, scale, offset, fill, peak } = plane;
    let peak: f64 = peak.into();
    let (w, h) = out_size;
    let mut out = vec![fill; w as usize * h as usize * src.channels];
    // The chain for output plane position c: the source position in plane coordinates, or
    // none (no direction, past the lens's field, outside the picture: geometry.md §8).
    let source = |c: DVec2| -> Option<DVec2> {
        let q = (mapping.source_position(c * scale + offset)? - offset) / scale;
        let inside = q.x >= 0.0 && q.y >= 0.0 && q.x <= f64::from(src.width) && q.y <= f64::from(src.height);
        inside.then_some(q)
    };
    if let Some(back) = &mapping.dual {
        return render_dual(src, mapping, back, sampling, out, plane);
    }
    for row in 0..h {
        for col in 0..w {
            let c = DVec2::new(f64::from(col), f64::from(row)) + 0.5;
            let Some(q) = source(c) else { continue };
            let base = (row as usize * w as usize + col as usize) * src.channels;
            let grid = sampling.antialias.then(|| footprint(&source, c, q));
            for ch in 0..src.channels {
                out[base + ch] = value(|q: DVec2| T::from_f64(src.sample(q, ch, sampling.interp).min(peak)), q, grid);
            }
        }
    }
    out
}

/// The value at source `q` from `plain` (a rounded plain sample at a source position): the
/// plain sample, or with an antialiasing `grid` (geometry.md §10) the kernel averaged along the
/// footprint's segments, each sub-sample rounded as a plain sample is, the mean rounded once
/// more (as the shader).
fn value<T: Channel>(plain: impl Fn(DVec2) -> T, q: DVec2, grid: Option<Grid>) -> T {
    let Some(g) = grid.filter(|g| g.n != (1, 1)) else { return plain(q) };
    let (nx, ny) = g.n;
    let at = |i: u32, n: u32, span: f64| ((f64::from(i) + 0.5) / f64::from(n) - 0.5) * span;
    let mut acc = 0.0;
    for j in 0..ny {
        for i in 0..nx {
            acc += plain(q + g.jx * at(i, nx, g.span.x) + g.jy * at(j, ny, g.span.y)).into();
        }
    }
    T::from_f64(acc / f64::from(nx * ny))
}

/// The most sub-samples a side of an antialiased pixel (as the shader's `AA_MAX`).
pub const AA_MAX: u32 = 8;

/// An output pixel's footprint in the source (geometry.md §10): the source steps of one output
/// pixel right and down, the samples along each, and the segment they span as a fraction of
/// each step.
#[derive(Debug, Clone, Copy)]
struct Grid {
    jx: DVec2,
    jy: DVec2,
    n: (u32, u32),
    span: DVec2,
}

/// The footprint of output position `c` (source `q`): the source steps of one output pixel
/// right and down (forward differences, backward where the next pixel has no source); along a
/// step of length `s > 1` the kernel is averaged over `L = s - 1/s` source pixels (the
/// footprint's box at large `s`, nothing at 1), at the midpoints of `max(2, ceil(L))` equal
/// parts up to [`AA_MAX`]; at `s <= 1` one sample.
fn footprint(source: &impl Fn(DVec2) -> Option<DVec2>, c: DVec2, q: DVec2) -> Grid {
    let step = |d: DVec2| match (source(c + d), source(c - d)) {
        (Some(a), _) => a - q,
        (None, Some(b)) => q - b,
        _ => DVec2::ZERO,
    };
    let (jx, jy) = (step(DVec2::X), step(DVec2::Y));
    // The shader's arithmetic is f32: so is the sample count's.
    let axis = |j: DVec2| {
        let len = j.as_vec2().length();
        let s = (len - 1e-3).max(1.0);
        let stretch = s - 1.0 / s;
        if stretch <= 1e-6 {
            (1, 0.0)
        } else {
            ((stretch - 1e-3).ceil().clamp(2.0, AA_MAX as f32) as u32, f64::from(stretch / len.max(1.0)))
        }
    };
    let ((nx, sx), (ny, sy)) = (axis(jx), axis(jy));
    Grid { jx, jy, n: (nx, ny), span: DVec2::new(sx, sy) }
}

/// geometry.md §11: a dual-fisheye frame, each lens sampled in its own half (a copy of it, so that its
/// kernel clamps at the middle), with the lenses' exposure gains where there are some
/// ([`crate::model::gained`], about the plane's `fill`), the two plain samples blended
/// by the front lens's weight and rounded once more (as the shader's `dual_remap8` and
/// `dual_remap16`).
fn render_dual<T: Channel>(src: View<'_, T>, mapping: &Mapping, back: &crate::model::Back, sampling: Sampling, mut out: Vec<T>, plane: Plane<T>) -> Vec<T> {
    let Plane { out_size: (w, h), scale, offset, fill, peak } = plane;
    let (fill, peak): (f64, f64) = (fill.into(), peak.into());
    // The first column of the back lens's half, in plane coordinates.
    let first_back = back.first_column(scale.x, offset.x);
    let split = (f64::from(back.split) - offset.x) / scale.x;
    let half = |x0: u32, x1: u32| -> Vec<T> {
        let n = src.channels;
        (0..src.height as usize)
            .flat_map(|y| src.data[(y * src.width as usize + x0 as usize) * n..(y * src.width as usize + x1 as usize) * n].iter().copied())
            .collect()
    };
    let (left, right) = (half(0, first_back), half(first_back, src.width));
    let left = View { width: first_back, height: src.height, channels: src.channels, data: &left };
    let right = View { width: src.width - first_back, height: src.height, channels: src.channels, data: &right };
    let (pw, ph) = (f64::from(src.width), f64::from(src.height));
    let to_plane = |p: DVec2| (p - offset) / scale;
    let front_ok = |p: DVec2| {
        let q = to_plane(p);
        q.x >= 0.0 && q.y >= 0.0 && q.x <= split && q.y <= ph
    };
    let back_ok = |p: DVec2| {
        let q = to_plane(p);
        q.x >= split && q.y >= 0.0 && q.x <= pw && q.y <= ph
    };
    // One lens's chain for output plane position c, kept in its half (antialiasing's
    // footprints).
    let lens_source = |c: DVec2, in_back: bool| -> Option<DVec2> {
        let d = mapping.view.direction(c * scale + offset)?;
        let p = if in_back { back.lens.project(back.direction(d)).filter(|&p| back_ok(p)) } else { mapping.lens.project(d).filter(|&p| front_ok(p)) }?;
        Some(to_plane(p))
    };
    let shift = DVec2::new(f64::from(first_back), 0.0);
    let gains = back.gains.map(|g| (g.plane(src.channels, false), g.plane(src.channels, true)));
    for row in 0..h {
        for col in 0..w {
            let c = DVec2::new(f64::from(col), f64::from(row)) + 0.5;
            let Some(s) = mapping.dual_source_within(c * scale + offset, front_ok, back_ok) else { continue };
            let base = (row as usize * w as usize + col as usize) * src.channels;
            // The weight in the shader's steps.
            let k = (s.front_weight * BLEND_STEPS).round() / BLEND_STEPS;
            let grid = |q: DVec2, in_back: bool| sampling.antialias.then(|| footprint(&|c| lens_source(c, in_back), c, q));
            for ch in 0..src.channels {
                let a: f64 = s.front.map_or(0.0, |p| {
                    let q = to_plane(p);
                    value(|q| T::from_f64(left.sample(q, ch, sampling.interp).min(peak)), q, grid(q, false)).into()
                });
                let b: f64 = s.back.map_or(0.0, |p| {
                    let q = to_plane(p);
                    value(|q| T::from_f64(right.sample(q - shift, ch, sampling.interp).min(peak)), q, grid(q, true)).into()
                });
                let (a, b) = match &gains {
                    Some((front, behind)) => (gained(a, front[ch], fill, peak), gained(b, behind[ch], fill, peak)),
                    None => (a, b),
                };
                out[base + ch] = T::from_f64(a * k + b * (1.0 - k));
            }
        }
    }
    out
}
