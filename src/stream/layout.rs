//! How a stream's frames travel between their bytes and the GPU's planes: one [`Layout`] a way
//! of laying them out, decided once for the stream's format and plan, each with its upload
//! (a frame's bytes into the plan's upload buffers) and its readback (the GPU's output planes
//! into the output frame's bytes) side by side.

use std::io::Write;

use super::pack::{pack_words, unpack_frame};
use super::{write_error, Kind, RawFormat, CHUNK};
use crate::gpu::{Fill, Plan, PlaneFormat, PlaneSpec, Remapper, Submitted};
use crate::Error;

/// How a stream's frames are laid out on the GPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Layout {
    /// Raw frames whose rows the GPU takes as they are (rgb24 on a buffer route, rgba, gray),
    /// a chunk of rows at a time.
    RawRows,
    /// rgb24 as the RGBA a still RGB picture becomes (the texture route), so that frames equal
    /// stills.
    Rgb24AsRgba,
    /// gray16le (1 channel) and rgb48le (3) as 16-bit RGBA.
    Wide(usize),
    /// Planar YUV: each plane as it is.
    Planes,
    /// nv12: Y, then U and V interleaved in one plane, taken apart into two.
    Nv12,
    /// p010le: nv12 of 16-bit samples holding their 10 bits at the top.
    P010,
    /// 8-bit 4:4:4 (and alpha, where there is one) packed into one plane of words (CPU
    /// adapters).
    Words { alpha: bool },
    /// Interlaced frames: each plane's two fields a plane of their own.
    Fields,
}

impl Layout {
    /// The layout of frames of `kind` on planes `specs`.
    pub(super) fn of(kind: &Kind, specs: &[PlaneSpec]) -> Self {
        match kind {
            Kind::Raw(RawFormat::Rgb24) if specs[0].format == PlaneFormat::Rgba8 => Layout::Rgb24AsRgba,
            Kind::Raw(f @ (RawFormat::Gray16le | RawFormat::Rgb48le)) => Layout::Wide(f.bytes_per_pixel() / 2),
            Kind::Raw(_) => Layout::RawRows,
            Kind::Yuv { packed: true, chroma, .. } => Layout::Words { alpha: chroma.alpha },
            Kind::Yuv { nv12: true, chroma, .. } if chroma.bits > 8 => Layout::P010,
            Kind::Yuv { nv12: true, .. } => Layout::Nv12,
            Kind::Yuv { fields: true, .. } => Layout::Fields,
            Kind::Yuv { .. } => Layout::Planes,
        }
    }

    /// Whether the GPU's output goes through 16-bit or 8-bit RGBA on the host.
    pub(super) fn through_rgba(self) -> bool {
        matches!(self, Layout::Rgb24AsRgba | Layout::Wide(_))
    }

    /// Whether the output frame is the GPU's output planes as they are, one after the other.
    pub(super) fn as_planes(self) -> bool {
        matches!(self, Layout::RawRows | Layout::Planes)
    }
}

// Each layout's upload and readback. `up_*` writes a frame (or rows of one) into `fill`,
// through `converted` where the bytes change; `down_*` makes the output frame `out` of the
// GPU's planes.

/// rgb24 to RGBA, opaque: the same RGBA data a still RGB picture becomes.
fn up_rgb24(converted: &mut Vec<u8>, rows: &[u8]) {
    converted.resize(rows.len() / 3 * 4, 0);
    crate::raster::rgb_to_rgba(wgpu::WriteOnly::from_mut(&mut converted[..]), rows);
}

/// RGBA back to rgb24.
fn down_rgb24(out: &mut [u8], rgba: &[u8]) {
    for (d, s) in out.chunks_exact_mut(3).zip(rgba.chunks_exact(4)) {
        d.copy_from_slice(&s[..3]);
    }
}

/// Little-endian 16-bit gray (`ch` 1) or RGB (`ch` 3) to native 16-bit RGBA, gray in every
/// colour channel, opaque.
fn up_wide(ch: usize, converted: &mut Vec<u8>, rows: &[u8]) {
    converted.resize(rows.len() / (2 * ch) * 8, 0);
    for (d, s) in converted.chunks_exact_mut(8).zip(rows.chunks_exact(2 * ch)) {
        let px = |c: usize| u16::from_le_bytes([s[2 * c], s[2 * c + 1]]);
        let rgb = if ch == 1 { [px(0); 3] } else { [px(0), px(1), px(2)] };
        for (k, v) in rgb.into_iter().chain([u16::MAX]).enumerate() {
            d[2 * k..2 * k + 2].copy_from_slice(&v.to_ne_bytes());
        }
    }
}

/// Native 16-bit RGBA back to `ch` little-endian channels.
fn down_wide(ch: usize, out: &mut [u8], rgba: &[u8]) {
    for (d, s) in out.chunks_exact_mut(2 * ch).zip(rgba.chunks_exact(8)) {
        for c in 0..ch {
            let v = u16::from_ne_bytes([s[2 * c], s[2 * c + 1]]);
            d[2 * c..2 * c + 2].copy_from_slice(&v.to_le_bytes());
        }
    }
}

/// Planar frames: each plane `specs` says, one after the other.
fn up_planes(fill: &mut Fill, specs: &[PlaneSpec], frame: &[u8]) {
    let mut rest = frame;
    for (i, s) in specs.iter().enumerate() {
        let (plane, tail) = rest.split_at(s.input_len());
        fill.write_rows(i, 0, plane);
        rest = tail;
    }
}

/// The output frame's planes, one after the other, for the GPU to fill.
fn down_planes<'a>(specs: &[PlaneSpec], out: &'a mut [u8]) -> Vec<&'a mut [u8]> {
    let mut outs: Vec<&mut [u8]> = Vec::with_capacity(specs.len());
    let mut rest = out;
    for s in specs {
        let (a, b) = rest.split_at_mut(s.output_len());
        outs.push(a);
        rest = b;
    }
    outs
}

/// nv12: Y, then U and V taken apart from their interleaved plane.
fn up_nv12(fill: &mut Fill, specs: &[PlaneSpec], converted: &mut Vec<u8>, frame: &[u8]) {
    let (y, uv) = frame.split_at(specs[0].input_len());
    fill.write_rows(0, 0, y);
    let n = specs[1].input_len();
    converted.resize(2 * n, 0);
    let (u, v) = converted.split_at_mut(n);
    for ((pair, a), b) in uv.chunks_exact(2).zip(u.iter_mut()).zip(v.iter_mut()) {
        (*a, *b) = (pair[0], pair[1]);
    }
    fill.write_rows(1, 0, &converted[..n]);
    fill.write_rows(2, 0, &converted[n..]);
}

/// nv12: U and V come back as planes and go out interleaved after Y.
fn down_nv12(remapper: &Remapper, plan: &Plan, done: Submitted, specs: &[PlaneSpec], planes: &mut Vec<u8>, out: &mut [u8]) -> Result<(), Error> {
    let (y, uv) = out.split_at_mut(specs[0].output_len());
    let n = specs[1].output_len();
    planes.resize(2 * n, 0);
    let (u, v) = planes.split_at_mut(n);
    remapper.finish(plan, done, &mut [y, u, v])?;
    for ((pair, a), b) in uv.chunks_exact_mut(2).zip(u.iter()).zip(v.iter()) {
        pair.copy_from_slice(&[*a, *b]);
    }
    Ok(())
}

/// p010le: the samples down to their 10 bits, U and V taken apart.
fn up_p010(fill: &mut Fill, specs: &[PlaneSpec], converted: &mut Vec<u8>, frame: &[u8]) {
    let (y, uv) = frame.split_at(specs[0].input_len());
    let n = specs[1].input_len();
    converted.resize(y.len() + 2 * n, 0);
    let down = |s: &[u8]| (u16::from_le_bytes([s[0], s[1]]) >> 6).to_ne_bytes();
    let (yc, rest) = converted.split_at_mut(y.len());
    for (d, s) in yc.chunks_exact_mut(2).zip(y.chunks_exact(2)) {
        d.copy_from_slice(&down(s));
    }
    let (u, v) = rest.split_at_mut(n);
    for ((pair, a), b) in uv.chunks_exact(4).zip(u.chunks_exact_mut(2)).zip(v.chunks_exact_mut(2)) {
        a.copy_from_slice(&down(&pair[..2]));
        b.copy_from_slice(&down(&pair[2..]));
    }
    fill.write_rows(0, 0, yc);
    fill.write_rows(1, 0, u);
    fill.write_rows(2, 0, v);
}

/// p010le: the samples back up to the top bits, U and V interleaved after Y.
fn down_p010(remapper: &Remapper, plan: &Plan, done: Submitted, specs: &[PlaneSpec], planes: &mut Vec<u8>, out: &mut [u8]) -> Result<(), Error> {
    let (ny, n) = (specs[0].output_len(), specs[1].output_len());
    planes.resize(ny + 2 * n, 0);
    let (y, rest) = planes.split_at_mut(ny);
    let (u, v) = rest.split_at_mut(n);
    remapper.finish(plan, done, &mut [&mut *y, &mut *u, &mut *v])?;
    let up = |s: &[u8]| (u16::from_ne_bytes([s[0], s[1]]) << 6).to_le_bytes();
    let (oy, ouv) = out.split_at_mut(ny);
    for (d, s) in oy.chunks_exact_mut(2).zip(y.chunks_exact(2)) {
        d.copy_from_slice(&up(s));
    }
    for ((quad, a), b) in ouv.chunks_exact_mut(4).zip(u.chunks_exact(2)).zip(v.chunks_exact(2)) {
        quad[..2].copy_from_slice(&up(a));
        quad[2..].copy_from_slice(&up(b));
    }
    Ok(())
}

/// 4:4:4 as words: the three planes (and alpha) packed, a chunk of rows at a time.
fn up_words(fill: &mut Fill, specs: &[PlaneSpec], alpha: bool, converted: &mut Vec<u8>, frame: &[u8]) {
    let (width, height) = (specs[0].width as usize, specs[0].height as usize);
    let p: Vec<&[u8]> = frame.chunks_exact(width * height).collect();
    let per = (CHUNK / (4 * width)).max(1);
    converted.resize(per * 4 * width, 0);
    for first in (0..height).step_by(per) {
        let rows = first * width..(first + per).min(height) * width;
        let words = &mut converted[..4 * rows.len()];
        let a = alpha.then(|| &p[3][rows.clone()]);
        pack_words(words, [&p[0][rows.clone()], &p[1][rows.clone()], &p[2][rows]], a);
        fill.write_rows(0, first, words);
    }
}

/// 4:4:4 as words: taken apart where the GPU left them, or on the texture route after a copy.
fn down_words(remapper: &Remapper, plan: &Plan, done: Submitted, words: &mut [u8], out: &mut [u8]) -> Result<(), Error> {
    if plan.maps_output() {
        return remapper.finish_mapped(plan, done, |planes| unpack_frame(out, planes[0]));
    }
    remapper.finish(plan, done, &mut [words])?;
    unpack_frame(out, words);
    Ok(())
}

/// Interlaced: each plane's even rows (the top field) and odd rows, each a plane of its own.
fn up_fields(fill: &mut Fill, specs: &[PlaneSpec], frame: &[u8]) {
    let mut rest = frame;
    for (i, pair) in specs.chunks_exact(2).enumerate() {
        let row = pair[0].width as usize * pair[0].format.bytes_per_pixel() as usize;
        let (plane, tail) = rest.split_at(pair[0].input_len() + pair[1].input_len());
        for p in 0..2 {
            for (j, r) in plane.chunks_exact(row).skip(p).step_by(2).enumerate() {
                fill.write_rows(2 * i + p, j, r);
            }
        }
        rest = tail;
    }
}

/// Interlaced: each plane's two fields come back one after the other and go out woven.
fn down_fields(remapper: &Remapper, plan: &Plan, done: Submitted, specs: &[PlaneSpec], fields: &mut Vec<u8>, out: &mut [u8]) -> Result<(), Error> {
    fields.resize(specs.iter().map(PlaneSpec::output_len).sum(), 0);
    remapper.finish(plan, done, &mut down_planes(specs, fields))?;
    let (mut from, mut to) = (&fields[..], out);
    for pair in specs.chunks_exact(2) {
        let row = pair[0].out_width as usize * pair[0].format.bytes_per_pixel() as usize;
        let (top, rest) = from.split_at(pair[0].output_len());
        let (bottom, rest) = rest.split_at(pair[1].output_len());
        let (plane, tail) = std::mem::take(&mut to).split_at_mut(top.len() + bottom.len());
        for (r, d) in plane.chunks_exact_mut(row).enumerate() {
            let field = if r % 2 == 0 { top } else { bottom };
            d.copy_from_slice(&field[r / 2 * row..(r / 2 + 1) * row]);
        }
        (from, to) = (rest, tail);
    }
    Ok(())
}

/// The uploading side of a stream: its layout, the plan's planes and the buffers the
/// conversions use.
pub(super) struct Upload {
    pub(super) layout: Layout,
    /// The plan's planes.
    pub(super) specs: Vec<PlaneSpec>,
    /// The chunk of input rows being read.
    pub(super) chunk: Vec<u8>,
    /// The chunk's rows converted.
    pub(super) converted: Vec<u8>,
}

impl Upload {
    /// Bytes of a row of a raw frame.
    pub(super) fn raw_line(&self) -> usize {
        let width = self.specs[0].width as usize;
        match self.layout {
            Layout::RawRows => width * self.specs[0].format.bytes_per_pixel() as usize,
            Layout::Rgb24AsRgba => width * 3,
            Layout::Wide(ch) => width * 2 * ch,
            _ => unreachable!("raw frames only"),
        }
    }

    /// Writes `rows` (whole rows of a raw frame, from row `first`) into `fill`.
    pub(super) fn raw_rows(&mut self, fill: &mut Fill, first: usize, rows: &[u8]) {
        match self.layout {
            Layout::Rgb24AsRgba => {
                up_rgb24(&mut self.converted, rows);
                fill.write_rows(0, first, &self.converted);
            }
            Layout::Wide(ch) => {
                up_wide(ch, &mut self.converted, rows);
                fill.write_rows(0, first, &self.converted);
            }
            _ => fill.write_rows(0, first, rows),
        }
    }

    /// Writes a whole frame held on the host into `fill`.
    pub(super) fn frame(&mut self, fill: &mut Fill, frame: &[u8]) {
        match self.layout {
            Layout::RawRows | Layout::Rgb24AsRgba | Layout::Wide(_) => {
                let line = self.raw_line();
                let per = (CHUNK / line).max(1);
                for (i, rows) in frame.chunks(per * line).enumerate() {
                    self.raw_rows(fill, i * per, rows);
                }
            }
            Layout::Words { alpha } => up_words(fill, &self.specs, alpha, &mut self.converted, frame),
            Layout::P010 => up_p010(fill, &self.specs, &mut self.converted, frame),
            Layout::Nv12 => up_nv12(fill, &self.specs, &mut self.converted, frame),
            Layout::Fields => up_fields(fill, &self.specs, frame),
            Layout::Planes => up_planes(fill, &self.specs, frame),
        }
    }
}

/// How the GPU's output planes become output frames.
pub(super) struct Output {
    pub(super) layout: Layout,
    pub(super) specs: Vec<PlaneSpec>,
    /// Written straight from the GPU's mapped output buffers, which hold the frame's planes
    /// unpadded (8-bit planes on a buffer route); else copied out into `frame` first.
    pub(super) direct: bool,
    pub(super) frame: Vec<u8>,
    /// The RGBA the GPU makes for rgb24 on the texture route and for 16-bit samples, the
    /// words of 4:4:4 copied off the texture route; the planes of nv12 and of interlaced
    /// frames' fields before they are interleaved.
    pub(super) rgba: Vec<u8>,
}

impl Output {
    /// Waits for `done` on `plan` and writes the frame (after `frame_header`) to `w`.
    pub(super) fn write(&mut self, remapper: &Remapper, plan: &Plan, done: Submitted, w: &mut impl Write, frame_header: &[u8]) -> Result<(), Error> {
        // Each frame leaves whole, as soon as it is done (a pipe's reader sees it now), inside a
        // critical section: a signal waits for it instead of cutting it.
        if self.direct {
            remapper
                .finish_mapped(plan, done, |planes| {
                    let _c = crate::interrupt::critical();
                    w.write_all(frame_header)?;
                    planes.iter().try_for_each(|p| w.write_all(p))?;
                    w.flush()
                })?
                .map_err(write_error)
        } else {
            self.finish(remapper, plan, done)?;
            let _c = crate::interrupt::critical();
            w.write_all(frame_header).and_then(|_| w.write_all(&self.frame)).and_then(|_| w.flush()).map_err(write_error)
        }
    }

    /// Waits for `done` on `plan` and copies the corrected frame into `self.frame`.
    fn finish(&mut self, remapper: &Remapper, plan: &Plan, done: Submitted) -> Result<(), Error> {
        let out = &mut self.frame;
        match self.layout {
            Layout::Rgb24AsRgba => {
                remapper.finish(plan, done, &mut [&mut self.rgba])?;
                down_rgb24(out, &self.rgba);
                Ok(())
            }
            Layout::Wide(ch) => {
                remapper.finish(plan, done, &mut [&mut self.rgba])?;
                down_wide(ch, out, &self.rgba);
                Ok(())
            }
            Layout::RawRows => remapper.finish(plan, done, &mut [out]),
            Layout::Words { .. } => down_words(remapper, plan, done, &mut self.rgba, out),
            Layout::P010 => down_p010(remapper, plan, done, &self.specs, &mut self.rgba, out),
            Layout::Nv12 => down_nv12(remapper, plan, done, &self.specs, &mut self.rgba, out),
            Layout::Fields => down_fields(remapper, plan, done, &self.specs, &mut self.rgba, out),
            Layout::Planes => remapper.finish(plan, done, &mut down_planes(&self.specs, out)),
        }
    }
}
