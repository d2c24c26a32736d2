//! Two streams of one lens each, read in step as one stream of frames of both side by side:
//! a pair whose camera writes each lens apart (`defish stream --dual|--stereo --second-input`).
//! Each plane's rows are joined, the first stream's on the left; the streams must agree in
//! size and format (the YUV4MPEG2 headers field for field), and a stream that ends before the
//! other is an error naming the frame.

use std::io::{self, Read};

use super::format::Chroma;
use super::Input;

impl Input {
    /// The input of a [`Pair`] of two streams of this input: a raw one twice as wide.
    pub fn joined(self) -> Input {
        match self {
            Input::Raw { width, height, format } => Input::Raw { width: 2 * width, height, format },
            Input::Y4m => Input::Y4m,
        }
    }
}

/// The joined stream: `Read` gives the joined header (YUV4MPEG2) and frames.
pub struct Pair<A: Read, B: Read> {
    first: A,
    second: B,
    input: Input,
    /// Each plane of a half frame: bytes a row, rows.
    planes: Vec<(usize, usize)>,
    /// The joined bytes not yet read, from `at`.
    pending: Vec<u8>,
    at: usize,
    /// A half frame of each stream.
    halves: (Vec<u8>, Vec<u8>),
    /// Frames joined so far; `None` before the headers are read.
    frames: Option<u64>,
    done: bool,
    /// Each stream's frame size.
    size: (u32, u32),
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, message)
}

/// Each plane of a `w × h` frame of `chroma`: bytes a row, rows (luma, the chroma planes, or
/// one plane of both interleaved for nv12 and p010, then alpha).
fn plane_rows(chroma: &Chroma, (w, h): (u32, u32), interleaved: bool) -> Vec<(usize, usize)> {
    let sb = chroma.sample_bytes();
    let (cw, ch) = chroma.plane_size((w, h));
    let mut planes = vec![(w as usize * sb, h as usize)];
    match (chroma.planes, interleaved) {
        (0, _) => {}
        (_, true) => planes.push((2 * cw as usize * sb, ch as usize)),
        (n, false) => planes.extend(std::iter::repeat_n((cw as usize * sb, ch as usize), n)),
    }
    if chroma.alpha {
        planes.push((w as usize * sb, h as usize));
    }
    planes
}

impl<A: Read, B: Read> Pair<A, B> {
    /// The pair of `first` (the left half's lens) and `second`, both `input` (a raw input's
    /// size is each stream's own), their YUV4MPEG2 headers read and checked.
    /// [`Input::joined`] is what the joined stream is.
    pub fn new(first: A, second: B, input: Input) -> io::Result<Self> {
        let mut pair = Self { first, second, input, planes: Vec::new(), pending: Vec::new(), at: 0, halves: (Vec::new(), Vec::new()), frames: None, done: false, size: (0, 0) };
        pair.start()?;
        Ok(pair)
    }

    /// Each stream's frame size.
    pub fn half_size(&self) -> (u32, u32) {
        self.size
    }

    /// Reads both headers (YUV4MPEG2) or sets up the raw planes; the joined header goes into
    /// `pending`.
    fn start(&mut self) -> io::Result<()> {
        let (size, chroma, interleaved) = match self.input {
            Input::Raw { width, height, format } => match format.yuv() {
                Some((c, nv12)) => ((width, height), Some(c), nv12),
                None => {
                    self.planes = vec![(width as usize * format.bytes_per_pixel(), height as usize)];
                    ((width, height), None, false)
                }
            },
            Input::Y4m => {
                let read = |r: &mut dyn Read, which: &str| crate::y4m_header::read_line(&mut ReadRef(r)).map_err(|e| invalid(format!("the {which} input: {e}")));
                let (a, b) = (read(&mut self.first, "first")?, read(&mut self.second, "second")?);
                if a != b {
                    return Err(invalid(format!(
                        "the two inputs of a pair are one size and format, but their headers differ: '{}' and '{}'",
                        String::from_utf8_lossy(&a),
                        String::from_utf8_lossy(&b)
                    )));
                }
                let head = crate::y4m_header::parse(&a).map_err(|e| invalid(format!("the first input: {e}")))?;
                let c = Chroma::of(&head.colour).map_err(|e| invalid(e.to_string()))?;
                // The joined header: the first's, twice as wide.
                let line = String::from_utf8_lossy(&a).into_owned();
                let joined: Vec<String> = line.split(' ').map(|f| if f.starts_with('W') { format!("W{}", 2 * head.width) } else { f.to_owned() }).collect();
                self.pending = format!("{}\n", joined.join(" ")).into_bytes();
                ((head.width, head.height), Some(c), false)
            }
        };
        if let Some(c) = chroma {
            if size.0 % c.sub.0 != 0 {
                return Err(invalid(format!("the two inputs of a pair are joined side by side, so each one's width ({}) must be a multiple of its chroma's subsampling ({})", size.0, c.sub.0)));
            }
            self.planes = plane_rows(&c, size, interleaved);
        }
        self.size = size;
        let len: usize = self.planes.iter().map(|(b, r)| b * r).sum();
        self.halves = (vec![0; len], vec![0; len]);
        self.frames = Some(0);
        Ok(())
    }

    /// Joins the next frame into `pending`; false at the end of both streams.
    fn next_frame(&mut self) -> io::Result<bool> {
        let index = self.frames.expect("started");
        let y4m = matches!(self.input, Input::Y4m);
        let first = read_half(&mut self.first, &mut self.halves.0, y4m, index, "first")?;
        let second = read_half(&mut self.second, &mut self.halves.1, y4m, index, "second")?;
        match (first, second) {
            (false, false) => return Ok(false),
            (true, true) => {}
            (ended, _) => {
                let (short, long) = if ended { ("second", "first") } else { ("first", "second") };
                return Err(invalid(format!("the {short} input of the pair ends after {index} frames, the {long} one goes on")));
            }
        }
        self.pending.clear();
        self.at = 0;
        if y4m {
            self.pending.extend_from_slice(b"FRAME\n");
        }
        let mut offset = 0;
        for &(row, rows) in &self.planes {
            for r in 0..rows {
                let span = offset + r * row..offset + (r + 1) * row;
                self.pending.extend_from_slice(&self.halves.0[span.clone()]);
                self.pending.extend_from_slice(&self.halves.1[span]);
            }
            offset += row * rows;
        }
        self.frames = Some(index + 1);
        Ok(true)
    }
}

/// One stream's frame `index` into `buf` (after its FRAME line in a YUV4MPEG2 stream, read
/// as the stream reader reads it): false where the stream ends before it; a frame cut short is
/// an error.
fn read_half(r: &mut impl Read, buf: &mut [u8], y4m: bool, index: u64, which: &str) -> io::Result<bool> {
    if y4m && !super::source::frame_line(r, index, buf.len()).map_err(|e| invalid(format!("the {which} input: {e}")))? {
        return Ok(false);
    }
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) if got == 0 && !y4m => return Ok(false),
            Ok(0) => return Err(invalid(format!("the {which} input ends inside frame {} ({got} of {} bytes)", index + 1, buf.len()))),
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(true)
}

/// A `&mut dyn Read` as a sized reader.
struct ReadRef<'a>(&'a mut dyn Read);

impl Read for ReadRef<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

impl<A: Read, B: Read> Read for Pair<A, B> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        while self.at == self.pending.len() {
            if self.done || !self.next_frame()? {
                self.done = true;
                return Ok(0);
            }
        }
        let n = buf.len().min(self.pending.len() - self.at);
        buf[..n].copy_from_slice(&self.pending[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::RawFormat;

    /// Two raw rgb24 streams of 2 x 1 pixels, two frames: each row joined, the first's left;
    /// the second ending a frame early is an error naming it.
    #[test]
    fn rows_are_joined() {
        let a: Vec<u8> = (0..12).collect();
        let b: Vec<u8> = (100..112).collect();
        let input = Input::Raw { width: 2, height: 1, format: RawFormat::Rgb24 };
        let mut out = Vec::new();
        Pair::new(&a[..], &b[..], input).unwrap().read_to_end(&mut out).unwrap();
        assert_eq!(out, [&a[..6], &b[..6], &a[6..], &b[6..]].concat());
        let e = Pair::new(&a[..], &b[..6], input).unwrap().read_to_end(&mut Vec::new()).unwrap_err();
        assert!(e.to_string().contains("second input of the pair ends after 1 frames"), "{e}");
    }
}
