//! Video frame by frame through pipes: raw frames (as `ffmpeg -f rawvideo` reads and writes
//! them) or YUV4MPEG2, corrected with one GPU [`Plan`] made for the stream's shape.
//!
//! Two threads overlap with the GPU: one reads each frame straight into the upload buffers of
//! a free GPU plan (a chunk of rows at a time, packed on the way) and queues it, the calling
//! thread waits for the frames in order and writes them, where it can straight from the GPU's
//! mapped output buffers. Two plans go round between them (one for the texture route and very
//! large frames), so memory stays flat however long the stream is.
//!
//! YUV stays YUV: each plane is remapped at its own resolution, with its chroma siting, and the
//! output keeps the input's header (chroma format, frame rate, interlacing, comments) with the
//! size changed and square pixels (`A1:1`: the circle is a circle of pixels; `-v` notes an
//! input whose were not). Interlaced frames (`It`, `Ib`) are remapped field by field, each
//! field a plane of its own ([`PlaneSpec::field`]), and woven back. The container is read
//! by defish itself (`source.rs`): the header checked field by field ([`crate::y4m_header`]),
//! then each frame's `FRAME` line and its planes, at any depth ffmpeg writes (8 bits, or 9 to
//! 16 in two little-endian bytes); a frame cut short is an error naming the frame, not the end
//! of the stream. The formats are in `format.rs`; how each lays its frames out on the GPU,
//! its upload and its readback side by side, in `layout.rs`; the packing of 4:4:4 into words
//! for CPU adapters in `pack.rs`.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::time::Instant;

use image::{DynamicImage, GrayImage, ImageBuffer, RgbImage, RgbaImage};

use crate::detect::{detect, NoCircle};
use crate::model::{Circle, Mapping};
use crate::setup::{Circles, LensChoice, ViewChoice};
use crate::gpu::{Plan, PlaneFormat, PlaneSpec, Remapper, Route, Routing, Submitted};
use crate::error::{check_circle, first_frames};
use crate::{Error, Interp, Sampling};

mod format;
mod layout;
mod pack;
mod pair;
mod source;

use format::Chroma;
pub use format::RawFormat;
pub use pair::Pair;
use layout::{Layout, Output, Upload};
use pack::{pack_words, packs};
use source::{open, Source, CHUNK};

/// What the input stream is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// Raw frames of a size and pixel format given on the command line.
    Raw {
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
        /// Pixel format.
        format: RawFormat,
    },
    /// A YUV4MPEG2 stream, whose header gives the size and chroma format (8-bit).
    Y4m,
}

/// How to correct the stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The lens, the view (with the output frame size, `None` for geometry.md §9's default),
    /// the circle of an ideal lens (`None` detects it on the first frame with a picture, luma
    /// for YUV, and keeps it) and a dual-fisheye stream's options and lenses (geometry.md
    /// §11; its circles likewise detected in the halves where not given, and kept).
    pub job: crate::setup::Job,
    /// Sampling: the kernel and antialiasing.
    pub interp: Sampling,
    /// A virtual camera: the view's yaw, pitch, roll and hfov frame by frame (they replace
    /// the view's own).
    pub view_path: Option<crate::view_path::ViewPath>,
    /// A default output size is made even on both sides (rounded down; a cubemap's and a
    /// VR180 frame's by whole faces and eyes), as a 4:2:0 encoder takes it; a given one stays.
    pub even: bool,
}

/// `mapping`'s output size made even on both sides, rounded down (a cubemap by whole even
/// faces, a stereo pair by square even eyes); `None` where it is even already.
fn even_size(mapping: &Mapping) -> Option<(u32, u32)> {
    let (w, h) = mapping.output();
    if w % 2 == 0 && h % 2 == 0 {
        return None;
    }
    let even = |v: u32| (v - v % 2).max(2);
    Some(if let Some((cols, rows)) = mapping.view.projection.cube_faces() {
        let face = even(w / cols);
        (cols * face, rows * face)
    } else if mapping.dual.as_ref().is_some_and(|b| b.eyes.is_some()) {
        let eye = even(h);
        (2 * eye, eye)
    } else {
        (even(w), even(h))
    })
}

impl Options {
    /// The paper's options: an equidistant lens of `fov_deg` into latitude-longitude.
    pub fn paper(circle: Option<Circle>, fov_deg: f64, out_size: Option<(u32, u32)>, interp: Interp) -> Self {
        let lens = LensChoice::Ideal { kind: crate::model::Ideal::Equidistant, fov_deg };
        let job = crate::setup::Job { lens, view: ViewChoice { size: out_size, ..Default::default() }, circle, dual: None };
        Self { job, interp: interp.into(), view_path: None, even: false }
    }
}

/// What a finished stream did.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Frames corrected and written.
    pub frames: u64,
    /// The circle used, and whether it was detected.
    pub circle: Option<Circle>,
    /// The frame `circle` was detected on (from 0: the first frame with a picture), where it
    /// was.
    pub detected: Option<u64>,
    /// Input and output frame sizes.
    pub in_size: (u32, u32),
    /// Output frame size.
    pub out_size: (u32, u32),
    /// The lens and the view, in words (for `-v`), where the stream had frames.
    pub chain: Option<String>,
    /// Wall time from the first byte to the last frame written, seconds.
    pub seconds: f64,
    /// What the output changes of the input's header, and why (for `-v`).
    pub notes: Vec<String>,
    /// What the user should know at any verbosity: turns that `--align` found where the
    /// pictures lie turned from each other ([`crate::align::Alignment::turns_note`]).
    pub remarks: Vec<String>,
}

/// The most bytes of frames that show nothing (a video's black leader) a stream holds back
/// while it waits for a picture to find the circle on.
const LEADER_BYTES: usize = 256 << 20;

/// The shape of the stream: frame sizes, planes, the output header.
struct Shape {
    in_size: (u32, u32),
    /// Bytes of an input frame (planes back to back).
    frame_len: usize,
    kind: Kind,
}

#[derive(Clone)]
enum Kind {
    Raw(RawFormat),
    /// YUV planes: a YUV4MPEG2 stream (with its header's fields) or raw planar frames (none);
    /// nv12 holds U and V interleaved; `packed`: its planes go to the GPU as one ([`packs`]);
    /// `fields`: interlaced frames (`It`, `Ib`), each plane's two fields remapped apart
    /// ([`Shape::planes`]).
    Yuv { chroma: Chroma, raw_params: Option<Vec<u8>>, nv12: bool, packed: bool, fields: bool },
}

/// The GPU planes of a YUV4MPEG2 stream (for `defish bench`'s y4m rows): what `stream
/// --format y4m` makes of its frames on a remapper.
#[derive(Debug, Clone)]
pub struct Y4mPlanes {
    /// The planes' specs.
    pub specs: Vec<PlaneSpec>,
    /// Whether the frame's three planes go as one of packed words ([`packs`]).
    packed: bool,
}

impl Y4mPlanes {
    /// The planes of frames `in_size` whose colour format is `tag` (the `C` field without the
    /// `C`, as `420jpeg` or `420p10`), remapped through `mapping` on `remapper`.
    pub fn new(remapper: &Remapper, tag: &str, in_size: (u32, u32), mapping: &Mapping) -> Result<Self, Error> {
        let chroma = Chroma::of(tag)?;
        let packed = packs(&chroma, remapper);
        let shape = Shape { in_size, frame_len: chroma.frame_len(in_size), kind: Kind::Yuv { chroma, raw_params: None, nv12: false, packed, fields: false } };
        Ok(Self { specs: shape.planes(mapping), packed })
    }

    /// A frame's planes (Y, U, V; Y alone for mono) as the GPU takes them.
    pub fn inputs(&self, planes: &[&[u8]]) -> Vec<Vec<u8>> {
        match planes {
            [y, u, v, a @ ..] if self.packed => {
                let mut words = vec![0; y.len() * 4];
                pack_words(&mut words, [y, u, v], a.first().copied());
                vec![words]
            }
            _ => planes.iter().map(|p| p.to_vec()).collect(),
        }
    }
}

impl Shape {
    /// The GPU planes of a frame.
    fn planes(&self, mapping: &Mapping) -> Vec<PlaneSpec> {
        let out = (mapping.view.width, mapping.view.height);
        match &self.kind {
            Kind::Raw(f) => vec![PlaneSpec::full(f.plane_format(), self.in_size.0, self.in_size.1, mapping)],
            Kind::Yuv { chroma, packed, fields, .. } => {
                // Black and neutral chroma at the samples' depth (16 and 128 at 8 bits).
                let (black, neutral) = ((16u32 << (chroma.bits - 8)) as f32, (128u32 << (chroma.bits - 8)) as f32);
                let peak = ((1u32 << chroma.bits) - 1) as f32;
                let luma = PlaneSpec { fill: [black; 4], peak, ..PlaneSpec::full(chroma.format(), self.in_size.0, self.in_size.1, mapping) };
                if *packed {
                    // Alpha (transparent outside) in the fourth byte, 0 where there is none.
                    return vec![PlaneSpec { format: PlaneFormat::Rgba8, fill: [black, neutral, neutral, 0.0], ..luma }];
                }
                let mut v = vec![luma];
                for _ in 0..chroma.planes {
                    let (w, h) = chroma.plane_size(self.in_size);
                    let (ow, oh) = chroma.plane_size(out);
                    v.push(PlaneSpec {
                        format: chroma.format(),
                        width: w,
                        height: h,
                        out_width: ow,
                        out_height: oh,
                        scale: [chroma.sub.0 as f32, chroma.sub.1 as f32],
                        // A block's centre is at (sub/2) on the luma grid; the siting moves it.
                        offset: [
                            if chroma.sub.0 > 1 { chroma.offset[0] } else { 0.0 },
                            if chroma.sub.1 > 1 { chroma.offset[1] } else { 0.0 },
                        ],
                        fill: [neutral; 4],
                        peak,
                        gained: true,
                        window: None,
                    });
                }
                if chroma.alpha {
                    v.push(PlaneSpec { fill: [0.0; 4], gained: false, ..luma });
                }
                if *fields {
                    return v.iter().flat_map(|s| [0, 1].map(|p| s.field(p))).collect();
                }
                v
            }
        }
    }

    /// Settles how the frames of an `out`-sized output go to the GPU: fields remapped apart
    /// need at least two rows each, in and out, and are not packed; the rest packed where the
    /// adapter gains by it ([`packs`]).
    fn settle(&mut self, out: (u32, u32), remapper: &Remapper) {
        if let Kind::Yuv { chroma, packed, fields, .. } = &mut self.kind {
            *fields &= self.in_size.1 >= 4 && out.1 >= 4;
            *packed = !*fields && packs(chroma, remapper);
        }
    }

    /// Bytes of an output frame.
    fn out_len(&self, mapping: &Mapping) -> usize {
        let pixels = mapping.view.width as usize * mapping.view.height as usize;
        match &self.kind {
            Kind::Raw(f) => pixels * f.bytes_per_pixel(),
            Kind::Yuv { chroma, .. } => chroma.frame_len((mapping.view.width, mapping.view.height)),
        }
    }

    /// The output stream's header, if it has one: the input's fields with the new size.
    fn out_header(&self, out: (u32, u32)) -> Option<Vec<u8>> {
        let Kind::Yuv { raw_params: Some(raw_params), fields, .. } = &self.kind else { return None };
        let mut h = b"YUV4MPEG2".to_vec();
        for field in raw_params.split(|&b| b == b' ').filter(|f| !f.is_empty()) {
            h.push(b' ');
            // The output is a new picture of square pixels, its fields remapped apart where
            // they were, else made whole (see `notes`).
            match field[0] {
                b'W' => h.extend_from_slice(format!("W{}", out.0).as_bytes()),
                b'H' => h.extend_from_slice(format!("H{}", out.1).as_bytes()),
                b'I' if !fields => h.extend_from_slice(b"Ip"),
                b'A' => h.extend_from_slice(b"A1:1"),
                _ => h.extend_from_slice(field),
            }
        }
        h.push(b'\n');
        Some(h)
    }

    /// What `-v` says of a YUV4MPEG2 header that the output's changes: interlaced frames whose
    /// fields are not remapped apart (`Im`, whose order changes from frame to frame, and
    /// frames too short for two fields) are corrected as whole pictures, their fields
    /// together, and marked progressive; pixels of another aspect than 1:1 are taken as square
    /// (the circle a circle of pixels), and the output's are square.
    fn notes(&self) -> Vec<String> {
        let Kind::Yuv { raw_params: Some(raw_params), fields, .. } = &self.kind else { return Vec::new() };
        let mut notes = Vec::new();
        for field in raw_params.split(|&b| b == b' ').filter(|f| !f.is_empty()) {
            let value = String::from_utf8_lossy(&field[1..]);
            match (field[0], &*value) {
                (b'I', v @ ("t" | "b" | "m")) if !fields => {
                    let order = match v {
                        "t" => "top field first",
                        "b" => "bottom field first",
                        _ => "fields in mixed order",
                    };
                    notes.push(format!(
                        "the input is interlaced (I{v}: {order}); each frame is corrected as one picture, its two fields together (where there is motion they blend): deinterlace first for clean frames (ffmpeg -vf bwdif); the output is marked progressive (Ip)"
                    ));
                }
                (b'A', a) if !matches!(a.split_once(':'), Some((n, d)) if n == d) => notes.push(format!(
                    "the input's pixels are not square (A{a}); they are taken as square (the image circle a circle of pixels): make them square first for exact geometry (ffmpeg -vf scale=iw*sar:ih,setsar=1); the output's pixels are square (A1:1)"
                )),
                _ => {}
            }
        }
        notes
    }

    /// Black and white in the levels of [`Shape::first_image`], normalised to 0-1 as the image
    /// crate normalises them: 0 and 1 for RGB, video black and the depth's largest value for
    /// YUV (deeper samples than 8 bits in a 16-bit picture).
    fn levels(&self) -> (f64, f64) {
        match &self.kind {
            Kind::Yuv { chroma, .. } if chroma.bits > 8 => {
                (f64::from(16u32 << (chroma.bits - 8)) / 65535.0, f64::from((1u32 << chroma.bits) - 1) / 65535.0)
            }
            Kind::Yuv { .. } => (16.0 / 255.0, 1.0),
            Kind::Raw(_) => (0.0, 1.0),
        }
    }

    /// The first frame as an image, for detection (luma alone for YUV).
    fn first_image(&self, frame: &[u8]) -> DynamicImage {
        let (w, h) = self.in_size;
        let luma = || GrayImage::from_raw(w, h, frame[..(w * h) as usize].to_vec()).expect("frame size");
        match &self.kind {
            // (Planar YUV formats are Kind::Yuv from the start.)
            // Deep samples at the low end of their 16 bits (1023 is 10-bit white) brought to
            // the full range, as the detector reads 16-bit pictures; p010le's are there already.
            Kind::Yuv { chroma, nv12, .. } if chroma.bits > 8 => {
                let n = (w * h) as usize;
                let shift = if *nv12 { 0 } else { 16 - chroma.bits };
                let luma = le16(&frame[..2 * n]).into_iter().map(|v| v.min(u16::MAX >> shift) << shift).collect();
                DynamicImage::ImageLuma16(ImageBuffer::from_raw(w, h, luma).expect("frame size"))
            }
            Kind::Yuv { .. } | Kind::Raw(RawFormat::Gray) => luma().into(),
            Kind::Raw(RawFormat::Yuv420p | RawFormat::Yuv422p | RawFormat::Yuv444p | RawFormat::Yuva444p | RawFormat::Nv12) => luma().into(),
            Kind::Raw(RawFormat::Yuv420p10le | RawFormat::Yuv422p10le | RawFormat::Yuv444p10le | RawFormat::P010le) => {
                unreachable!("planar formats are Kind::Yuv")
            }
            Kind::Raw(RawFormat::Rgb24) => RgbImage::from_raw(w, h, frame.to_vec()).expect("frame size").into(),
            Kind::Raw(RawFormat::Rgba) => RgbaImage::from_raw(w, h, frame.to_vec()).expect("frame size").into(),
            Kind::Raw(RawFormat::Gray16le) => {
                DynamicImage::ImageLuma16(ImageBuffer::from_raw(w, h, le16(frame)).expect("frame size"))
            }
            Kind::Raw(RawFormat::Rgb48le) => {
                DynamicImage::ImageRgb16(ImageBuffer::from_raw(w, h, le16(frame)).expect("frame size"))
            }
        }
    }
}

fn le16(b: &[u8]) -> Vec<u16> {
    b.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()
}

/// A write error of the output; a reader that went away is [`Error::Closed`].
fn write_error(e: io::Error) -> Error {
    if e.kind() == io::ErrorKind::BrokenPipe { Error::Closed } else { Error::StreamWrite(e) }
}

/// What the uploading thread hands the writing one once it knows the stream: the report so
/// far, the output header, and (unless the stream is empty) the plans and how their output
/// becomes frames.
struct Setup {
    report: Report,
    header: Option<Vec<u8>>,
    frames: Option<(Arc<Vec<Plan>>, Output)>,
}

/// Corrects a stream from `reader` to `writer`. `progress` is called after each frame with the
/// frames done and the seconds since the start. Frames already written stay written when it
/// fails; a closed output ends it with [`Error::Closed`].
///
/// Two threads: one reads each frame straight into the upload buffers of a free GPU plan and
/// queues it (reading blocks on the input alone), this one waits for the frames in order and
/// writes them (waiting on the GPU alone, so that a finished frame never waits for more
/// input). Plans go back to the reading thread as their frames are written.
pub fn run<R: Read + Send, W: Write + Send>(
    remapper: &Remapper,
    input: Input,
    opts: &Options,
    reader: R,
    writer: W,
    mut progress: impl FnMut(u64, f64),
) -> Result<Report, Error> {
    let start = Instant::now();
    std::thread::scope(|scope| {
        let (setup_tx, setup_rx) = sync_channel::<Setup>(1);
        let (done_tx, done_rx) = sync_channel::<(usize, Submitted)>(2);
        let (free_tx, free_rx) = sync_channel::<usize>(2);
        let uploader = scope.spawn(move || upload(remapper, input, opts, reader, setup_tx, free_rx, done_tx));
        let written = write_frames(remapper, writer, setup_rx, done_rx, free_tx, start, &mut progress);
        let uploaded = uploader.join().unwrap_or_else(|_| Err(Error::StreamHeader("the reader thread panicked".into())));
        // The reader's error (a frame cut short) comes after every complete frame was written.
        match (written, uploaded) {
            (Err(e), _) => Err(e),
            (Ok(_), Err(e)) => Err(e),
            (Ok(Some(report)), Ok(())) => Ok(report),
            (Ok(None), Ok(())) => Err(Error::StreamHeader("no input".into())),
        }
    })
}

/// The first frame that shows a picture, found where the circle is to be detected or a dual
/// pair's rotation or exposure estimated: frames that show nothing yet (a video's black
/// leader, a fade from black) are held, up to [`LEADER_BYTES`] of them, and all go out in
/// order.
struct First {
    /// Whether the stream has a frame at all.
    any: bool,
    /// The frames held back before it.
    leader: VecDeque<Vec<u8>>,
    /// The frame itself (the stream's first, where nothing is found on it).
    held: Vec<u8>,
    /// The circles detected on it (one lens's, or a dual frame's in its halves), where looked
    /// for.
    found: Option<Result<Circles, Error>>,
    /// The second circle beside the one found, where the frame holds two side by side
    /// ([`crate::detect::beside`]).
    beside: Option<Circle>,
}

impl First {
    /// Reads frames from `source` up to the first with a picture, or only the first where
    /// `job` finds and estimates nothing.
    fn read<R: Read>(shape: &Shape, source: &mut Source<R>, job: &crate::setup::Job) -> Result<Self, Error> {
        let mut held = vec![0; shape.frame_len];
        let any = source.next(&mut held, 0)?;
        let mut leader: VecDeque<Vec<u8>> = VecDeque::new();
        let mut found = None;
        let mut beside = None;
        if any && (job.detects() || job.estimates()) {
            loop {
                // With the circles given, the detection only tells a frame that shows nothing.
                let img = shape.first_image(&held);
                let held_back = leader.len() as u64;
                let blank = if job.dual.is_some() {
                    let d = crate::detect::detect_dual(&img);
                    let blank = matches!(d, Err((_, NoCircle::NoContent)));
                    found = Some(d.map(|(f, b)| Circles::Two(f.circle, b.circle)).map_err(|(back, reason)| Error::NoCircles {
                        half: if back { "right" } else { "left" },
                        held: held_back,
                        reason,
                    }));
                    blank
                } else {
                    let d = detect(&img);
                    let blank = matches!(d, Err(NoCircle::NoContent));
                    // Looked for only where the circle found is the one taken.
                    beside = d.as_ref().ok().filter(|_| job.detects()).and_then(|d| crate::detect::beside(&img, &d.circle));
                    found = Some(d.map(|d| Circles::One(d.circle)).map_err(|reason| {
                        let two = if blank { None } else { crate::detect::two_circles(&img) };
                        Error::NoCircle { held: held_back, reason, two }
                    }));
                    blank
                };
                let mut next = vec![0; shape.frame_len];
                if !blank || (leader.len() + 2) * shape.frame_len > LEADER_BYTES || !source.next(&mut next, held_back + 1)? {
                    break;
                }
                leader.push_back(std::mem::replace(&mut held, next));
            }
        }
        Ok(First { any, leader, held, found, beside })
    }

    /// The index of the frame itself.
    fn index(&self) -> u64 {
        self.leader.len() as u64
    }
}

/// A stream's job resolved on its first picture: the checked mapping (none where there are no
/// frames and no circle), and what makes each frame's mapping of a moving view.
struct Resolved<'a> {
    opts: &'a Options,
    circles: Circles,
    estimates: crate::setup::Estimates,
    yuv: bool,
    in_size: (u32, u32),
    out_size: (u32, u32),
    mapping: Option<Mapping>,
}

impl<'a> Resolved<'a> {
    /// The circles (given, or detected on `first`), checked against the picture; the mapping of
    /// the first frame's view (every key frame of a view path checked first); a dual pair's
    /// estimates on `first`; and the report so far (its notes are the caller's, once the
    /// shape is settled).
    fn new(opts: &'a Options, shape: &Shape, first: &mut First) -> Result<(Self, Report), Error> {
        let job = &opts.job;
        let (iw, ih) = shape.in_size;
        // YUV planes take each lens's gain for luma (Gains::plane), packed ones in every
        // channel: the mapping holds those, and -v prints them.
        let yuv = matches!(shape.kind, Kind::Yuv { .. });
        let detecting = job.detects();
        let circles = match (job.given(), first.found.take()) {
            (Circles::None, Some(found)) if detecting => found?,
            (given, _) => given,
        };
        let circle = match circles {
            Circles::One(c) | Circles::Two(c, _) => Some(c),
            Circles::None => None,
        };
        let at = first.index();
        let detected = if job.dual.is_some() { detecting.then_some(at) } else { (detecting && circle.is_some()).then_some(at) };
        for c in circles.each() {
            check_circle(&c, iw, ih)?;
        }
        let mut r = Resolved { opts, circles, estimates: Default::default(), yuv, in_size: shape.in_size, out_size: (0, 0), mapping: None };
        // Every key frame of a view path is a view the projection takes, checked before any
        // frame is made (the error names the file's line), at the size the first key frame
        // gives the stream (as `at` below makes them).
        let can_map = circle.is_some() || !matches!(job.lens, LensChoice::Ideal { .. });
        if let (Some(p), true) = (&opts.view_path, can_map) {
            let mut size = job.view.size;
            p.check_each(|k| {
                let m = r.make(&ViewChoice { size, ..r.view_at(&job.view, k.frame) })?;
                size = size.or(Some(m.output()));
                Ok::<(), crate::Error>(())
            })?;
        }
        // With no frames and no circle, the (empty) output keeps the input's size.
        let first_view = r.view_at(&job.view, 0);
        let mut mapping = if can_map { Some(r.make(&first_view)?) } else { None };
        if let (true, None, Some(size)) = (opts.even, job.view.size, mapping.as_ref().and_then(even_size)) {
            mapping = Some(r.make(&ViewChoice { size: Some(size), ..first_view })?);
        }
        // --align and --match-exposure: the back lens's rotation and the lenses' gains from the
        // first frame with a picture, kept for the rest.
        if let (Some(m), true, true) = (&mapping, job.estimates(), first.any) {
            r.estimates = job.estimate(&shape.first_image(&first.held), m, shape.levels()).map_err(|e| match e {
                Error::Align(e) => Error::Setup(format!("cannot align {}: {e}", first_frames(at))),
                Error::Exposure(e) => Error::Setup(format!("cannot match the exposure of {}: {e}", first_frames(at))),
                other => other,
            })?;
            mapping = Some(r.estimates.apply(m, |g| r.gains(g)));
        }
        let out_size = mapping.as_ref().map_or(job.view.size.unwrap_or(shape.in_size), Mapping::output);
        let estimated = if r.estimates.alignment.is_some() || r.estimates.exposure.is_some() { format!(" (estimated on frame {})", at + 1) } else { String::new() };
        let chain = mapping.as_ref().map(|m| m.describe() + &estimated);
        r.out_size = out_size;
        r.mapping = mapping;
        let searched = job.dual.as_ref().is_some_and(|(choice, _)| choice.turns_deg.is_none());
        let mut remarks: Vec<String> = r.estimates.alignment.filter(|_| searched).and_then(|a| a.turns_note()).into_iter().collect();
        if let Some(o) = first.beside {
            remarks.push(format!(
                "{} holds a second circle beside the one taken, ({:.2}, {:.2}) r {:.2}: a dual-fisheye stream takes --dual, a stereo pair --stereo",
                first_frames(at),
                o.cx,
                o.cy,
                o.radius
            ));
        }
        Ok((r, Report { frames: 0, circle, detected, in_size: shape.in_size, out_size, seconds: 0.0, chain, notes: Vec::new(), remarks }))
    }

    /// The gains of the planes: luma's for YUV.
    fn gains(&self, g: crate::model::Gains) -> crate::model::Gains {
        if self.yuv { g.luma() } else { g }
    }

    /// One lens or two, through `view`.
    fn make(&self, view: &ViewChoice) -> Result<Mapping, crate::Error> {
        self.opts.job.mapping(view, self.circles, self.in_size.0, self.in_size.1)
    }

    /// `view` at frame `index`: with a view path its key frames' view, else `view` itself.
    fn view_at(&self, view: &ViewChoice, index: u64) -> ViewChoice {
        match &self.opts.view_path {
            Some(p) => {
                let k = p.at(index);
                ViewChoice { yaw_pitch_roll: k.yaw_pitch_roll, hfov_deg: Some(k.hfov), ..*view }
            }
            None => *view,
        }
    }

    /// The mapping of frame `index` of a moving view, at the stream's output size.
    fn at(&self, index: u64) -> Result<Mapping, crate::Error> {
        let sized = ViewChoice { size: Some(self.out_size), ..self.opts.job.view };
        Ok(self.estimates.apply(&self.make(&self.view_at(&sized, index))?, |g| self.gains(g)))
    }
}

/// The GPU side of a stream: its plans (two where they fit, so that one frame is on the GPU
/// while the next is filled), how frames are uploaded into them and how their output becomes
/// frames. The planes' formats are chosen here for the adapter.
fn plans(remapper: &Remapper, shape: &Shape, mapping: &Mapping, opts: &Options) -> Result<(Arc<Vec<Plan>>, Upload, Output), Error> {
    let mut planes = shape.planes(mapping);
    // rgb24 goes to the GPU as it is where a buffer route takes it (the cached route packs it
    // into words on upload, in one pass); else, like a still, as RGBA.
    if planes[0].format == PlaneFormat::Rgb8 && remapper.route_for(&planes[0], Routing::Stream) == Route::Texture {
        planes[0].format = PlaneFormat::Rgba8;
    }
    // A moving view is made on the buffer or texture routes, whose uniforms change per frame.
    let routing = if opts.view_path.is_some() { Routing::Still } else { Routing::Stream };
    let plan = remapper.plan(mapping, opts.interp, &planes, routing)?;
    let specs: Vec<PlaneSpec> = plan.planes().copied().collect();
    let layout = Layout::of(&shape.kind, &specs);
    let direct = layout.as_planes() && plan.maps_output();
    let output = Output {
        layout,
        specs: specs.clone(),
        direct,
        frame: vec![0; if direct { 0 } else { shape.out_len(mapping) }],
        rgba: vec![0; if layout.through_rgba() || (matches!(layout, Layout::Words { .. }) && !plan.maps_output()) { specs[0].output_len() } else { 0 }],
    };
    // Two plans (the cached and buffer routes, frames up to 256 MiB out): frame N is on the GPU
    // while one thread fills frame N + 1 and the other writes frame N - 1. The texture route
    // (outputs larger than a buffer) and larger frames keep one, to hold memory down; the next
    // frame is then read into host memory while the GPU works.
    let out_bytes: usize = specs.iter().map(PlaneSpec::output_len).sum();
    let depth = if plan.routes().any(|r| r == Route::Texture) || out_bytes > 256 << 20 { 1 } else { 2 };
    // The second plan shares the first's device, uniforms and map (benches/NOTES.md, step 61:
    // on a device of its own it gained nothing measurable and cost a second map).
    let mut plans = vec![plan];
    if depth == 2 {
        plans.push(remapper.twin(&plans[0])?);
    }
    let up = Upload { layout, specs, chunk: Vec::new(), converted: Vec::new() };
    Ok((Arc::new(plans), up, output))
}

/// The uploading thread of [`run`]: opens the input, resolves the job on the first frame with
/// a picture, makes the plans, then fills and queues frame after frame.
fn upload<R: Read>(
    remapper: &Remapper,
    input: Input,
    opts: &Options,
    reader: R,
    setup_tx: SyncSender<Setup>,
    free_rx: Receiver<usize>,
    done_tx: SyncSender<(usize, Submitted)>,
) -> Result<(), Error> {
    let (mut shape, mut source) = open(input, reader, remapper.context().max_side())?;
    let mut first = First::read(&shape, &mut source, &opts.job)?;
    let (resolved, mut report) = Resolved::new(opts, &shape, &mut first)?;
    shape.settle(report.out_size, remapper);
    report.notes = shape.notes();
    let header = shape.out_header(report.out_size);
    let Some(mapping) = resolved.mapping.as_ref().filter(|_| first.any) else {
        let _ = setup_tx.send(Setup { report, header, frames: None });
        return Ok(());
    };
    let (plans, mut up, output) = plans(remapper, &shape, mapping, opts)?;
    if setup_tx.send(Setup { report, header, frames: Some((plans.clone(), output)) }).is_err() {
        return Ok(());
    }
    let depth = plans.len();
    let mut free: VecDeque<usize> = (0..depth).collect();
    // The frames read before the plans were made (the first, after any leader held back); then
    // with one plan each frame is read into host memory, with two straight into the plan's
    // upload buffers.
    let mut read = first.leader;
    read.push_back(first.held);
    let mut buffer = Vec::new();
    for index in 0.. {
        let early = read.pop_front();
        if early.is_none() && depth == 1 && !source.next(&mut buffer, index)? {
            return Ok(());
        }
        let k = match free.pop_front() {
            Some(k) => k,
            None => match free_rx.recv() {
                Ok(k) => k,
                Err(_) => return Ok(()), // the writer stopped; its error says why
            },
        };
        let plan = &plans[k];
        if opts.view_path.is_some() && index > 0 {
            remapper.set_mapping(plan, &resolved.at(index)?)?;
        }
        let mut fill = remapper.fill_begin(plan)?;
        if let Some(frame) = early {
            up.frame(&mut fill, &frame);
            buffer = frame;
        } else if depth == 1 {
            up.frame(&mut fill, &buffer);
        } else if !source.next_into(&mut up, &mut fill, index)? {
            return Ok(());
        }
        if done_tx.send((k, remapper.submit_filled(plan, fill)?)).is_err() {
            return Ok(());
        }
    }
    Ok(())
}

/// The writing thread of [`run`]: the header, then each frame as the GPU finishes it.
fn write_frames<W: Write>(
    remapper: &Remapper,
    writer: W,
    setup_rx: Receiver<Setup>,
    done_rx: Receiver<(usize, Submitted)>,
    free_tx: SyncSender<usize>,
    start: Instant,
    progress: &mut impl FnMut(u64, f64),
) -> Result<Option<Report>, Error> {
    // No setup: the uploading thread failed, and its error says why.
    let Ok(Setup { mut report, header, frames }) = setup_rx.recv() else { return Ok(None) };
    let mut w = io::BufWriter::with_capacity(1 << 16, writer);
    if let Some(h) = &header {
        w.write_all(h).map_err(write_error)?;
    }
    if let Some((plans, mut output)) = frames {
        let frame_header: &[u8] = if header.is_some() { b"FRAME\n" } else { b"" };
        while let Ok((k, done)) = done_rx.recv() {
            output.write(remapper, &plans[k], done, &mut w, frame_header)?;
            report.frames += 1;
            progress(report.frames, start.elapsed().as_secs_f64());
            let _ = free_tx.send(k);
        }
    }
    w.flush().map_err(write_error)?;
    report.seconds = start.elapsed().as_secs_f64();
    Ok(Some(report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Projection;

    /// A default size made even: a latlong's odd side a pixel less, a cubemap's by whole even
    /// faces, a stereo pair's by square even eyes; an even one stays.
    #[test]
    fn default_sizes_made_even() {
        let lens = LensChoice::Ideal { kind: crate::model::Ideal::Equidistant, fov_deg: 190.0 };
        let circle = Circle::new(300.0, 300.0, 100.5);
        let size = |projection: Projection| {
            let m = crate::setup::mapping(&lens, &ViewChoice { projection, ..Default::default() }, Some(circle), 600, 600).unwrap();
            (m.output(), even_size(&m))
        };
        assert_eq!(size(Projection::Latlong), ((212, 201), Some((212, 200))));
        // 3x2 faces of 95 (90° of a 190° lens of radius 100.5) become 94.
        assert_eq!(size(Projection::Cubemap), ((285, 190), Some((282, 188))));
        assert_eq!(size(Projection::Cubemap6x1), ((570, 95), Some((564, 94))));
        let choice = crate::setup::DualChoice { stereo: Some(crate::setup::Stereo { turn: glam::DMat3::IDENTITY, swapped: false }), ..Default::default() };
        let circles = (Circle::new(150.0, 150.0, 100.5), Circle::new(450.0, 150.0, 100.5));
        let m = crate::setup::dual_mapping((&lens, &lens), &ViewChoice::default(), &choice, Some(circles), 600, 300).unwrap();
        assert_eq!((m.output(), even_size(&m)), ((402, 201), Some((400, 200))));
        let even = crate::setup::mapping(&lens, &ViewChoice { size: Some((200, 100)), ..Default::default() }, Some(circle), 600, 600).unwrap();
        assert_eq!(even_size(&even), None);
    }
}
