//! What a stream's frames hold: the raw pixel formats (as ffmpeg names them) and the
//! YUV4MPEG2 chroma formats, with their planes' sizes and sitings.

use super::Error;
use crate::gpu::PlaneFormat;

/// Raw pixel formats, named as ffmpeg names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum RawFormat {
    /// 8-bit RGB.
    Rgb24,
    /// 8-bit RGBA.
    Rgba,
    /// 8-bit gray.
    Gray,
    /// 16-bit gray, little endian.
    Gray16le,
    /// 16-bit RGB, little endian.
    Rgb48le,
    /// Planar YUV 4:2:0, 8-bit: Y, then U and V at half size each way.
    Yuv420p,
    /// Planar YUV 4:2:2, 8-bit.
    Yuv422p,
    /// Planar YUV 4:4:4, 8-bit.
    Yuv444p,
    /// Planar YUV 4:4:4 with alpha, 8-bit: Y, U, V, then A (0 transparent, 255 opaque).
    Yuva444p,
    /// YUV 4:2:0, 8-bit, with U and V interleaved in one plane after Y.
    Nv12,
    /// Planar YUV 4:2:0, 10-bit, little endian (two bytes a sample).
    Yuv420p10le,
    /// Planar YUV 4:2:2, 10-bit, little endian.
    Yuv422p10le,
    /// Planar YUV 4:4:4, 10-bit, little endian.
    Yuv444p10le,
    /// YUV 4:2:0, 10-bit, as nv12 with 16-bit little-endian samples holding the 10 bits at
    /// the top (the low six zero).
    P010le,
}

impl RawFormat {
    /// The planar YUV formats' chroma, sited as the YUV4MPEG2 tag ffmpeg writes for them
    /// (4:2:0 centred as `C420jpeg`, 4:2:2 co-sited left as `C422`), so that a raw frame gives
    /// the same planes as the y4m path; and whether U and V are interleaved (nv12).
    pub(super) fn yuv(self) -> Option<(Chroma, bool)> {
        let c = |sub, offset, bits| Chroma { planes: 2, sub, offset, bits, alpha: false };
        match self {
            RawFormat::Yuv420p => Some((c((2, 2), [0.0, 0.0], 8), false)),
            RawFormat::Nv12 => Some((c((2, 2), [0.0, 0.0], 8), true)),
            RawFormat::Yuv422p => Some((c((2, 1), [-0.5, 0.0], 8), false)),
            RawFormat::Yuv444p => Some((c((1, 1), [0.0, 0.0], 8), false)),
            RawFormat::Yuva444p => Some((Chroma { alpha: true, ..c((1, 1), [0.0, 0.0], 8) }, false)),
            RawFormat::Yuv420p10le => Some((c((2, 2), [0.0, 0.0], 10), false)),
            RawFormat::Yuv422p10le => Some((c((2, 1), [-0.5, 0.0], 10), false)),
            RawFormat::Yuv444p10le => Some((c((1, 1), [0.0, 0.0], 10), false)),
            RawFormat::P010le => Some((c((2, 2), [0.0, 0.0], 10), true)),
            _ => None,
        }
    }

    /// Bytes a pixel (the packed formats; a planar format's luma).
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            RawFormat::Rgb24 => 3,
            RawFormat::Rgba => 4,
            RawFormat::Gray => 1,
            RawFormat::Gray16le => 2,
            RawFormat::Rgb48le => 6,
            RawFormat::Yuv420p | RawFormat::Yuv422p | RawFormat::Yuv444p | RawFormat::Yuva444p | RawFormat::Nv12 => 1,
            RawFormat::Yuv420p10le | RawFormat::Yuv422p10le | RawFormat::Yuv444p10le | RawFormat::P010le => 2,
        }
    }

    pub(super) fn plane_format(self) -> PlaneFormat {
        match self {
            RawFormat::Rgb24 => PlaneFormat::Rgb8,
            RawFormat::Rgba => PlaneFormat::Rgba8,
            RawFormat::Gray | RawFormat::Yuv420p | RawFormat::Yuv422p | RawFormat::Yuv444p | RawFormat::Yuva444p | RawFormat::Nv12 => {
                PlaneFormat::Gray8
            }
            RawFormat::Yuv420p10le | RawFormat::Yuv422p10le | RawFormat::Yuv444p10le | RawFormat::P010le => PlaneFormat::Gray16,
            RawFormat::Gray16le | RawFormat::Rgb48le => PlaneFormat::Rgba16,
        }
    }
}

/// A YUV4MPEG2 chroma format: subsampling and siting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Chroma {
    /// Chroma planes (0 for mono, else 2).
    pub(super) planes: usize,
    /// Luma pixels a chroma sample, per axis.
    pub(super) sub: (u32, u32),
    /// Where a chroma sample sits, in luma pixels from the centre of its block (geometry.md §1 axes).
    pub(super) offset: [f32; 2],
    /// Bits a sample: 8, or 10 and 12 (two bytes a sample, little endian, as ffmpeg writes
    /// them), which stay at their depth through the GPU (16-bit planes).
    pub(super) bits: u32,
    /// An alpha plane after V, at luma's size (`C444alpha`, ffmpeg's yuva444p): remapped as
    /// luma is, transparent (0) where there is no source.
    pub(super) alpha: bool,
}

impl Chroma {
    /// The format a YUV4MPEG2 `C` tag names (without the `C`).
    pub(super) fn of(tag: &str) -> Result<Self, Error> {
        // Siting as ffmpeg reads these tags: 420 and 420jpeg centred, 420mpeg2 left (co-sited
        // horizontally with the even luma column), 420paldv top-left; 4:2:2 co-sited left, and
        // 4:1:1 (NTSC DV's) co-sited with the first of its four luma columns, 1.5 luma pixels
        // left of their centre.
        // ffmpeg writes its 9- to 16-bit 4:2:0 with centred chroma (as C420jpeg).
        let at = |planes, sub, offset: [f32; 2], bits| Self { planes, sub, offset, bits, alpha: false };
        let deep = |name: &str, prefix: &str| name.strip_prefix(prefix).and_then(|b| b.parse::<u32>().ok()).filter(|b| (9..=16).contains(b));
        Ok(match tag {
            "mono" => at(0, (1, 1), [0.0, 0.0], 8),
            "420" | "420jpeg" => at(2, (2, 2), [0.0, 0.0], 8),
            "420mpeg2" => at(2, (2, 2), [-0.5, 0.0], 8),
            "420paldv" => at(2, (2, 2), [-0.5, -0.5], 8),
            "411" => at(2, (4, 1), [-1.5, 0.0], 8),
            "422" => at(2, (2, 1), [-0.5, 0.0], 8),
            "444" => at(2, (1, 1), [0.0, 0.0], 8),
            "444alpha" => Self { alpha: true, ..at(2, (1, 1), [0.0, 0.0], 8) },
            t => match (deep(t, "mono"), deep(t, "420p"), deep(t, "422p"), deep(t, "444p")) {
                (Some(b), ..) => at(0, (1, 1), [0.0, 0.0], b),
                (_, Some(b), ..) => at(2, (2, 2), [0.0, 0.0], b),
                (_, _, Some(b), _) => at(2, (2, 1), [-0.5, 0.0], b),
                (.., Some(b)) => at(2, (1, 1), [0.0, 0.0], b),
                _ => {
                    return Err(Error::StreamHeader(format!(
                        "colour format C{t} is not one defish streams (mono, 420, 420jpeg, 420mpeg2, 420paldv, 411, 422, 444, 444alpha, and mono, 420p, 422p, 444p with 9 to 16 bits)"
                    )))
                }
            },
        })
    }

    /// Bytes a sample.
    pub(super) fn sample_bytes(&self) -> usize {
        if self.bits > 8 { 2 } else { 1 }
    }

    /// The planes' format on the GPU.
    pub(super) fn format(&self) -> PlaneFormat {
        if self.bits > 8 { PlaneFormat::Gray16 } else { PlaneFormat::Gray8 }
    }

    /// Bytes of a frame of `size`: luma, the chroma planes and alpha.
    pub(super) fn frame_len(&self, (w, h): (u32, u32)) -> usize {
        let (cw, ch) = self.plane_size((w, h));
        let full = (w * h) as usize * (1 + usize::from(self.alpha));
        (full + self.planes * (cw * ch) as usize) * self.sample_bytes()
    }

    pub(super) fn plane_size(&self, (w, h): (u32, u32)) -> (u32, u32) {
        (w.div_ceil(self.sub.0), h.div_ceil(self.sub.1))
    }
}
