//! Where a stream's frames come from: raw frames of a given size and format, or a YUV4MPEG2
//! stream (its header checked, then each frame's `FRAME` line and planes), read whole or a
//! chunk of rows at a time straight into the GPU's upload buffers.

use std::io::{self, Read};

use super::format::Chroma;
use super::{Input, Kind, Shape, Error, Upload};
use crate::error::check_size;
use crate::gpu::Fill;
use crate::y4m_header::Line;

/// Where frames come from.
pub(super) enum Source<R: Read> {
    Raw { reader: R, frame_len: usize },
    /// Raw planar YUV: whole frames read into `buf`, split into planes on upload; `bits`: see
    /// [`clamp_samples`].
    Planar { reader: R, frame_len: usize, buf: Vec<u8>, bits: u32 },
    /// YUV4MPEG2: each frame's `FRAME` line, then its planes, read into `buf`.
    Y4m { reader: R, frame_len: usize, buf: Vec<u8>, bits: u32 },
}

impl<R: Read> Source<R> {
    /// Fills `buf` with the next frame; `Ok(false)` at a clean end of the stream.
    pub(super) fn next(&mut self, buf: &mut [u8], index: u64) -> Result<bool, Error> {
        let (more, bits) = match self {
            Source::Raw { reader, frame_len } => {
                (read_full(reader, &mut buf[..*frame_len]).map(|g| (g, *frame_len))?, 16)
            }
            Source::Planar { reader, frame_len, bits, .. } => {
                (read_full(reader, &mut buf[..*frame_len]).map(|g| (g, *frame_len))?, *bits)
            }
            Source::Y4m { reader, frame_len, bits, .. } => {
                if !frame_line(reader, index, *frame_len)? {
                    return Ok(false);
                }
                match read_full(reader, &mut buf[..*frame_len])? {
                    0 => return Err(Error::FrameCut { frame: index + 1, got: 0, expected: *frame_len }),
                    g => ((g, *frame_len), *bits),
                }
            }
        };
        match more {
            (0, _) => Ok(false),
            (g, len) if g == len => {
                clamp_samples(&mut buf[..len], bits);
                Ok(true)
            }
            (g, len) => Err(Error::FrameCut { frame: index + 1, got: g, expected: len }),
        }
    }

    /// Reads the next frame straight into `fill` (through `up`'s conversions); `Ok(false)` at
    /// a clean end of the stream. Raw frames go a chunk of rows at a time.
    pub(super) fn next_into(&mut self, up: &mut Upload, fill: &mut Fill, index: u64) -> Result<bool, Error> {
        // Whole frames (planar YUV, raw or in YUV4MPEG2) are read as `next` reads them, into
        // the source's buffer, then split into their planes.
        if let Source::Planar { buf, .. } | Source::Y4m { buf, .. } = self {
            let mut frame = std::mem::take(buf);
            let more = self.next(&mut frame, index);
            if let Ok(true) = more {
                up.frame(fill, &frame);
            }
            if let Source::Planar { buf, .. } | Source::Y4m { buf, .. } = self {
                *buf = frame;
            }
            return more;
        }
        let Source::Raw { reader, frame_len } = self else { unreachable!("whole frames are read above") };
        let line = up.raw_line();
        let rows = *frame_len / line;
        let per = (CHUNK / line).max(1);
        let mut chunk = std::mem::take(&mut up.chunk);
        chunk.resize(per.min(rows) * line, 0);
        let (mut y, mut got) = (0, 0);
        let result = loop {
            if y == rows {
                break Ok(true);
            }
            let n = per.min(rows - y);
            let buf = &mut chunk[..n * line];
            let read = match read_full(reader, buf) {
                Ok(r) => r,
                Err(e) => break Err(e),
            };
            got += read;
            if read < buf.len() {
                break match got {
                    0 => Ok(false),
                    g => Err(Error::FrameCut { frame: index + 1, got: g, expected: *frame_len }),
                };
            }
            up.raw_rows(fill, y, buf);
            y += n;
        };
        up.chunk = chunk;
        result
    }
}

/// Opens the input: for YUV4MPEG2, reads and checks the header (no frame buffer is made
/// before the size has passed the device's limit).
pub(super) fn open<R: Read>(input: Input, reader: R, max_side: u32) -> Result<(Shape, Source<R>), Error> {
    match input {
        Input::Raw { width, height, format } if format.yuv().is_some() => {
            check_size("input frame", width, height, max_side)?;
            let (chroma, nv12) = format.yuv().expect("checked");
            let frame_len = chroma.frame_len((width, height));
            Ok((
                Shape { in_size: (width, height), frame_len, kind: Kind::Yuv { chroma, raw_params: None, nv12, packed: false, fields: false } },
                // p010le's samples are taken down to their 10 bits on upload: all 16 are read.
                Source::Planar { reader, frame_len, buf: vec![0; frame_len], bits: if nv12 { 16 } else { chroma.bits } },
            ))
        }
        Input::Raw { width, height, format } => {
            check_size("input frame", width, height, max_side)?;
            let frame_len = width as usize * height as usize * format.bytes_per_pixel();
            Ok((
                Shape { in_size: (width, height), frame_len, kind: Kind::Raw(format) },
                Source::Raw { reader, frame_len },
            ))
        }
        Input::Y4m => {
            // The header is checked field by field; the frames follow it.
            let mut reader = reader;
            let line = crate::y4m_header::read_line(&mut reader)?;
            let head = crate::y4m_header::parse(&line)?;
            if head.width > max_side || head.height > max_side {
                return Err(Error::StreamHeader(format!(
                    "frame size {}x{} is beyond this GPU adapter's {max_side} px a side",
                    head.width, head.height
                )));
            }
            let chroma = Chroma::of(&head.colour)?;
            let (w, h) = (head.width, head.height);
            let frame_len = chroma.frame_len((w, h));
            let bits = chroma.bits;
            let raw_params = line.strip_prefix(b"YUV4MPEG2").unwrap_or_default().to_vec();
            Ok((
                Shape { in_size: (w, h), frame_len, kind: Kind::Yuv { chroma, raw_params: Some(raw_params), nv12: false, packed: false, fields: head.interlaced() } },
                Source::Y4m { reader, frame_len, buf: vec![0; frame_len], bits },
            ))
        }
    }
}

/// Clamps a frame of `bits`-bit samples held in 16-bit little-endian words (9 to 15 bits, as
/// ffmpeg's `yuv420p10le` and YUV4MPEG2's `C420p10` hold them) to the largest value of that
/// depth: a word above it (1023 for 10 bits) is out of the format's range, and would come out
/// as a sample no N-bit reader expects. 8- and 16-bit frames are left as they are.
fn clamp_samples(frame: &mut [u8], bits: u32) {
    if !(9..16).contains(&bits) {
        return;
    }
    let max = (1u16 << bits) - 1;
    for w in frame.chunks_exact_mut(2) {
        let v = u16::from_le_bytes([w[0], w[1]]);
        if v > max {
            w.copy_from_slice(&max.to_le_bytes());
        }
    }
}

/// Bytes of input read at a time while a raw frame is written into the GPU's upload
/// buffers: small enough to stay in the cache between the read and the packing.
pub(super) const CHUNK: usize = 256 << 10;

/// Reads until `buf` is full or the input ends; the bytes read.
fn read_full(reader: &mut impl Read, buf: &mut [u8]) -> Result<usize, Error> {
    let mut got = 0;
    while got < buf.len() {
        match reader.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(Error::StreamRead(e)),
        }
    }
    Ok(got)
}

/// Reads a YUV4MPEG2 frame's `FRAME` line (its parameters, if any, are not used): `Ok(false)`
/// at a clean end of the stream, before any byte of a frame.
pub(super) fn frame_line(reader: &mut impl Read, index: u64, frame_len: usize) -> Result<bool, Error> {
    // What stands where a FRAME line should be: a stream of frames of another size than its
    // header's, most likely.
    let not_a_frame_line = |line: &[u8]| {
        Error::StreamHeader(format!(
            "frame {}: '{}' where a FRAME line should be (frames of another size than the header's W, H and C?)",
            index + 1,
            String::from_utf8_lossy(&line[..line.len().min(40)]).escape_debug()
        ))
    };
    match crate::y4m_header::line(reader).map_err(Error::StreamRead)? {
        Line::Whole(line) if line == b"FRAME" || line.starts_with(b"FRAME ") => Ok(true),
        Line::Whole(line) => Err(not_a_frame_line(&line)),
        Line::Ended(line) if line.is_empty() => Ok(false),
        // The input ends inside the FRAME line, or inside bytes that are not one.
        Line::Ended(line) if b"FRAME".starts_with(&line) || line.starts_with(b"FRAME") => {
            Err(Error::FrameCut { frame: index + 1, got: 0, expected: frame_len })
        }
        Line::Ended(line) => Err(not_a_frame_line(&line)),
        Line::Long(line) if line.starts_with(b"FRAME") => {
            Err(Error::StreamHeader(format!("frame {}: its FRAME line is longer than {} bytes", index + 1, crate::y4m_header::MAX_LINE)))
        }
        Line::Long(line) => Err(not_a_frame_line(&line)),
    }
}
