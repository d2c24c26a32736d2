//! Reading pictures without trusting them: from a file, a pipe or standard input (`-`), the
//! header first and checked against a size budget before any pixel is decoded, the input read
//! only as far as a picture of that size can reach, and data that ends early refused instead of
//! decoded into a grey half.
//!
//! A header that claims 100000 × 100000 pixels costs the bytes of its header and nothing more;
//! `/dev/zero` is refused from its first sixteen bytes (no format starts with zeros); a stream
//! that goes on past what its header's picture can hold is cut off at that bound.

use std::fs;
use std::io::{Cursor, Read};
use std::path::Path;

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader, Limits};

use crate::Error;

/// The largest picture a command decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Pixels a side at most.
    pub max_side: u32,
    /// Who sets the limit, for the message ("this GPU adapter handles").
    pub by: &'static str,
}

impl Budget {
    /// The budget of a command that sends the picture to a GPU device taking `max_side` a side.
    pub fn gpu(max_side: u32) -> Self {
        Self { max_side, by: "this GPU adapter handles" }
    }

    /// The budget of commands that work on the CPU alone (`detect`): the largest texture side
    /// of today's GPUs, so that whatever `correct` can take on some device, `detect` reads.
    pub const CPU: Budget = Budget { max_side: 32768, by: "defish reads" };

    /// [`Error::PictureTooLarge`] unless `width × height` fits.
    pub fn check(&self, name: &str, width: u32, height: u32) -> Result<(), Error> {
        if width > self.max_side || height > self.max_side {
            return Err(Error::PictureTooLarge {
                name: name.to_owned(),
                width,
                height,
                max: self.max_side,
                by: self.by,
            });
        }
        Ok(())
    }
}

/// What an image file's header says, read without decoding the pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Channels and bit depth.
    pub color: image::ColorType,
    /// The EXIF orientation, applied on decoding: `width` and `height` are the upright
    /// picture's.
    pub orientation: image::metadata::Orientation,
}

impl Header {
    /// Bytes of the decoded picture.
    pub fn decoded_len(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height) * u64::from(self.color.bytes_per_pixel())
    }
}

/// A picture read into memory and not yet decoded; its header has passed the budget.
pub struct Encoded {
    /// How messages name it: the path, or "standard input".
    pub name: String,
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// The format, from the content (never from the extension alone).
    pub format: ImageFormat,
    /// The header.
    pub header: Header,
}

/// The formats read, for messages.
const READ_FORMATS: &str = "PNG, JPEG, TIFF";

/// Bytes read first, in which the header of nearly every picture lies; doubled while the header
/// is not complete, up to [`HEAD_MAX`] (a JPEG's APP segments, a PNG's text chunks).
const HEAD_FIRST: usize = 1 << 20;
const HEAD_MAX: usize = 64 << 20;

/// Whether `path` names standard input.
pub fn is_stdin(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Reads the picture at `path` (`-` for standard input; pipes and other non-regular files are
/// read as streams) as far as its header, checks the header against `budget`, then reads the
/// rest, at most what a picture of that size can take.
pub fn read(path: &Path, budget: Budget) -> Result<Encoded, Error> {
    let name = if is_stdin(path) { "standard input".to_owned() } else { path.display().to_string() };
    let io = |what: &'static str| move |source| Error::Io { what, path: path.to_owned(), source };
    let mut source: Box<dyn Read> = if is_stdin(path) {
        Box::new(std::io::stdin().lock())
    } else {
        let meta = fs::metadata(path).map_err(io("cannot open input"))?;
        if meta.is_dir() {
            return Err(Error::Unsupported(format!("input {name} is a folder")));
        }
        Box::new(fs::File::open(path).map_err(io("cannot open input"))?)
    };
    read_from(name, &mut source, budget).map_err(|e| match e {
        Error::Io { what, source, .. } => Error::Io { what, path: path.to_owned(), source },
        e => e,
    })
}

/// [`read`] from any reader; `name` is how messages call it.
pub fn read_from(name: String, source: &mut dyn Read, budget: Budget) -> Result<Encoded, Error> {
    let io = |source| Error::Io { what: "cannot read input", path: name.clone().into(), source };
    let mut bytes = Vec::new();
    let mut ended = fill(source, &mut bytes, 16).map_err(io)?;
    if bytes.is_empty() {
        return Err(Error::Unsupported(format!("{name} is empty")));
    }
    let format = image::guess_format(&bytes).map_err(|_| {
        Error::Unsupported(format!("{name} is not an image in a format defish reads ({READ_FORMATS})"))
    })?;
    let mut want = HEAD_FIRST;
    let header = loop {
        if !ended {
            ended = fill(source, &mut bytes, want).map_err(io)?;
        }
        match probe(&bytes, format) {
            Ok(h) => break h,
            Err(e) if ended || bytes.len() >= HEAD_MAX => return Err(decode_error(&name, &bytes, e)),
            Err(_) => want = (want * 2).min(HEAD_MAX),
        }
    };
    budget.check(&name, header.width, header.height)?;
    if !ended {
        // Compressed data is smaller than the pixels but for a little overhead; metadata
        // (profiles, thumbnails, a motion photo's video) adds some more.
        let limit = usize::try_from(header.decoded_len().saturating_mul(2).saturating_add(64 << 20)).unwrap_or(usize::MAX);
        ended = fill(source, &mut bytes, limit.saturating_add(1)).map_err(io)?;
        if !ended || bytes.len() > limit {
            return Err(Error::Unsupported(format!(
                "{name} goes on past {} MiB, more than a {}x{} picture can hold",
                limit >> 20,
                header.width,
                header.height
            )));
        }
    }
    Ok(Encoded { name, bytes, format, header })
}

/// Reads from `source` until `buf` holds `want` bytes or the input ends; whether it ended.
fn fill(source: &mut dyn Read, buf: &mut Vec<u8>, want: usize) -> std::io::Result<bool> {
    let need = want.saturating_sub(buf.len()) as u64;
    let got = source.take(need).read_to_end(buf)? as u64;
    Ok(got < need)
}

fn probe(bytes: &[u8], format: ImageFormat) -> image::ImageResult<Header> {
    use image::metadata::Orientation as O;
    let mut decoder = ImageReader::with_format(Cursor::new(bytes), format).into_decoder()?;
    let (w, h) = decoder.dimensions();
    let orientation = decoder.orientation().unwrap_or(O::NoTransforms);
    let turned = matches!(orientation, O::Rotate90 | O::Rotate270 | O::Rotate90FlipH | O::Rotate270FlipH);
    let (width, height) = if turned { (h, w) } else { (w, h) };
    Ok(Header { width, height, color: decoder.color_type(), orientation })
}

/// What a picture carries besides its pixels, kept for its corrected version: the colour
/// profile, and the EXIF data with its orientation reset to 1 (the pixels are turned upright
/// on decoding).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metadata {
    /// The ICC profile.
    pub icc: Option<Vec<u8>>,
    /// The EXIF block (TIFF structure), orientation 1.
    pub exif: Option<Vec<u8>>,
}

impl Encoded {
    /// Decodes the picture, turned upright by its EXIF orientation; data that ends before the
    /// picture does is [`Error::Truncated`].
    pub fn decode(&self) -> Result<DynamicImage, Error> {
        self.decode_with_metadata().map(|(img, _)| img)
    }

    /// The picture's EXIF block (its TIFF structure), read without decoding the picture.
    pub fn exif(&self) -> Result<Option<Vec<u8>>, Error> {
        let reader = ImageReader::with_format(Cursor::new(&self.bytes[..]), self.format);
        let err = |e| decode_error(&self.name, &self.bytes, e);
        reader.into_decoder().map_err(err)?.exif_metadata().map_err(err)
    }

    /// [`Encoded::decode`] with the picture's [`Metadata`].
    pub fn decode_with_metadata(&self) -> Result<(DynamicImage, Metadata), Error> {
        if self.format == ImageFormat::Jpeg {
            check_jpeg(&self.bytes, &self.header).map_err(|()| Error::Truncated { name: self.name.clone() })?;
        }
        let mut reader = ImageReader::with_format(Cursor::new(&self.bytes[..]), self.format);
        let mut limits = Limits::no_limits();
        // (The header's sides are the upright picture's: either may be the stored width.)
        let side = self.header.width.max(self.header.height);
        limits.max_image_width = Some(side);
        limits.max_image_height = Some(side);
        // The picture itself and the decoders' working buffers (rows, strips, chunks).
        limits.max_alloc = Some(self.header.decoded_len() + (256 << 20));
        reader.limits(limits);
        let err = |e| decode_error(&self.name, &self.bytes, e);
        let mut decoder = reader.into_decoder().map_err(err)?;
        let mut icc = decoder.icc_profile().map_err(err)?;
        if icc.is_none() && self.format == ImageFormat::Jpeg {
            // The JPEG decoder drops a profile of 255 chunks, the largest a JPEG holds.
            icc = jpeg_icc(&self.bytes);
        }
        if icc.is_none() && self.format == ImageFormat::Tiff {
            icc = tiff_icc(&self.bytes);
        }
        let mut exif = decoder.exif_metadata().map_err(err)?;
        if let Some(chunk) = exif.as_mut() {
            reset_orientation(chunk);
        }
        let mut img = DynamicImage::from_decoder(decoder).map_err(err)?;
        img.apply_orientation(self.header.orientation);
        Ok((img, Metadata { icc, exif }))
    }
}

/// A JPEG's ICC profile from its APP2 `ICC_PROFILE` segments (up to 255 chunks, each numbered
/// and counting the whole), joined in their order; `None` where there is none, or where the
/// chunks do not make one whole profile (numbers missing, repeated or disagreeing).
fn jpeg_icc(b: &[u8]) -> Option<Vec<u8>> {
    let mut chunks: Vec<(u8, u8, &[u8])> = Vec::new();
    let mut i = 2;
    while i + 4 <= b.len() && b[i] == 0xFF {
        let marker = b[i + 1];
        match marker {
            0xFF => {
                i += 1;
                continue;
            }
            // Markers without a length.
            0x01 | 0xD0..=0xD7 => {
                i += 2;
                continue;
            }
            0xDA | 0xD9 => break,
            _ => {}
        }
        let len = usize::from(u16::from_be_bytes([b[i + 2], b[i + 3]]));
        let data = b.get(i + 4..i + 2 + len)?;
        if marker == 0xE2 && data.len() >= 14 && data.starts_with(b"ICC_PROFILE\0") {
            chunks.push((data[12], data[13], &data[14..]));
        }
        i += 2 + len;
    }
    let count = chunks.first()?.1;
    chunks.sort_by_key(|c| c.0);
    let whole = chunks.len() == usize::from(count)
        && chunks.iter().enumerate().all(|(k, c)| c.1 == count && usize::from(c.0) == k + 1);
    whole.then(|| chunks.iter().flat_map(|c| c.2.iter().copied()).collect())
}

/// Sets an EXIF block's orientation tag (IFD0's 0x0112) to 1, whatever it held: the pixels are
/// turned upright on decoding, and an invalid value (0, 9, 255: the decoder applies none) must
/// not reach the output either, where a viewer would guess at it.
fn reset_orientation(chunk: &mut [u8]) {
    let Some(t) = Tiff::new(chunk) else { return };
    let big = t.big;
    let Some(at) = t.entries().find(|&e| t.u16(e) == Some(0x0112) && t.u32(e + 4) == Some(1)) else { return };
    // The value sits in the entry's last four bytes, at their start, in the type's width.
    let one: Vec<u8> = match t.u16(at + 2) {
        Some(1 | 6) => vec![1],
        Some(3 | 8) => if big { 1u16.to_be_bytes().to_vec() } else { 1u16.to_le_bytes().to_vec() },
        Some(4 | 9) => if big { 1u32.to_be_bytes().to_vec() } else { 1u32.to_le_bytes().to_vec() },
        _ => return,
    };
    if let Some(v) = chunk.get_mut(at + 8..at + 8 + one.len()) {
        v.copy_from_slice(&one);
    }
}

/// A TIFF structure (a TIFF file, or an EXIF block) read in its byte order: its header checked,
/// the entries of its first directory.
#[derive(Clone, Copy)]
struct Tiff<'a> {
    b: &'a [u8],
    /// Big-endian (`MM`).
    big: bool,
}

impl<'a> Tiff<'a> {
    fn new(b: &'a [u8]) -> Option<Self> {
        let big = match b.get(..4)? {
            [0x49, 0x49, 42, 0] => false,
            [0x4D, 0x4D, 0, 42] => true,
            _ => return None,
        };
        Some(Self { b, big })
    }

    fn u16(&self, at: usize) -> Option<u16> {
        let v = self.b.get(at..at + 2)?;
        Some(if self.big { u16::from_be_bytes([v[0], v[1]]) } else { u16::from_le_bytes([v[0], v[1]]) })
    }

    fn u32(&self, at: usize) -> Option<u32> {
        let v = self.b.get(at..at + 4)?;
        let v = [v[0], v[1], v[2], v[3]];
        Some(if self.big { u32::from_be_bytes(v) } else { u32::from_le_bytes(v) })
    }

    /// The first directory's offset and its number of entries.
    fn ifd(&self) -> Option<(usize, usize)> {
        let ifd = self.u32(4)? as usize;
        Some((ifd, usize::from(self.u16(ifd)?)))
    }

    /// Where each entry of the first directory starts (none where the directory is unreadable).
    fn entries(&self) -> impl Iterator<Item = usize> {
        let (ifd, n) = self.ifd().unwrap_or((0, 0));
        (0..n).map(move |k| ifd + 2 + 12 * k)
    }

    /// Where the first directory's entry of `tag` starts.
    fn entry(&self, tag: u16) -> Option<usize> {
        self.entries().find(|&e| self.u16(e) == Some(tag))
    }
}

/// The error of a decoder, with data that ends early told apart: by the file's own structure
/// ([`cut_short`]), not by the decoder's words.
fn decode_error(name: &str, bytes: &[u8], source: image::ImageError) -> Error {
    use image::ImageError as E;
    let early = matches!(&source, E::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof) || cut_short(bytes);
    if early {
        Error::Truncated { name: name.to_owned() }
    } else if let E::Unsupported(u) = &source {
        match u.kind() {
            // The decoder's own words name no format ("the color type `Unknown(32)`").
            image::error::UnsupportedErrorKind::Color(c) => {
                // A TIFF in a colour space its decoder does not read: say which.
                if let Some(space) = tiff_photometric(bytes).and_then(colour_space) {
                    return Error::Unsupported(format!(
                        "cannot read image {name}: it is a TIFF in the {space} colour space, which its decoder does not read; save it as RGB or gray (8 or 16 bits a channel)"
                    ));
                }
                let what = match c {
                    image::ExtendedColorType::Unknown(bits) => format!("{bits} bits a pixel"),
                    other => format!("{other:?}"),
                };
                Error::Unsupported(format!(
                    "cannot read image {name}: its pixel format ({what}) is not one its decoder reads; save it with 8 or 16 bits a channel"
                ))
            }
            _ => Error::Decode { name: name.to_owned(), source },
        }
    } else {
        Error::Decode { name: name.to_owned(), source }
    }
}

/// A TIFF's first IFD entry of `tag`: its type, its count and its value field (the value
/// itself where it fits in four bytes, else the offset of the values), in the file's byte order.
fn tiff_entry(b: &[u8], tag: u16) -> Option<(u16, u32, u32, bool)> {
    let t = Tiff::new(b)?;
    let at = t.entry(tag)?;
    let kind = t.u16(at + 2)?;
    // A SHORT value sits in the field's first two bytes.
    let value = if kind == 3 { u32::from(t.u16(at + 8)?) } else { t.u32(at + 8)? };
    Some((kind, t.u32(at + 4)?, value, t.big))
}

/// The PhotometricInterpretation (tag 262) of a TIFF's first image, where it is given.
fn tiff_photometric(b: &[u8]) -> Option<u16> {
    match tiff_entry(b, 262)? {
        (3, 1, v, _) => u16::try_from(v).ok(),
        _ => None,
    }
}

/// A TIFF's ICC profile (tag 34675, bytes at an offset), read where the decoder gives none: it
/// drops profiles larger than its limit for one tag's values (1 MiB).
fn tiff_icc(b: &[u8]) -> Option<Vec<u8>> {
    match tiff_entry(b, 34675)? {
        (1 | 7, n, at, _) if n > 4 => b.get(at as usize..at as usize + n as usize).map(<[u8]>::to_vec),
        _ => None,
    }
}

/// The colour spaces of TIFF's PhotometricInterpretation that the decoder does not read.
fn colour_space(photometric: u16) -> Option<&'static str> {
    Some(match photometric {
        5 => "CMYK (separated)",
        6 => "YCbCr",
        8 => "CIELab",
        9 => "ICCLab",
        10 => "ITULab",
        32844 => "LogL",
        32845 => "LogLuv",
        _ => return None,
    })
}

/// Whether a PNG, JPEG or TIFF file ends before its structure does: a PNG's chunks do not run
/// whole to IEND, a JPEG's segments or scan do not reach EOI, a TIFF's first directory or one
/// of its strips or tiles lies past the end. Other formats: false.
fn cut_short(b: &[u8]) -> bool {
    match b.get(..4) {
        Some([0x89, b'P', b'N', b'G']) => !png_whole(b),
        Some([0xFF, 0xD8, ..]) => jpeg_scan_bytes(b).is_none(),
        _ if Tiff::new(b).is_some() => !tiff_whole(b),
        _ => false,
    }
}

/// Whether a PNG's chunks, each its length, type, data and CRC, run whole from the signature
/// to IEND.
fn png_whole(b: &[u8]) -> bool {
    let mut i = 8;
    while let Some(len) = b.get(i..i + 4) {
        let len = u32::from_be_bytes([len[0], len[1], len[2], len[3]]) as usize;
        let Some(end) = (i + 12).checked_add(len).filter(|&e| e <= b.len()) else { return false };
        if &b[i + 4..i + 8] == b"IEND" {
            return true;
        }
        i = end;
    }
    false
}

/// Whether a TIFF's first directory and every strip or tile it points to lie inside the file.
fn tiff_whole(b: &[u8]) -> bool {
    let Some(t) = Tiff::new(b) else { return false };
    let Some((ifd, entries)) = t.ifd() else { return false };
    // The entries and the next directory's offset.
    if ifd + 2 + 12 * entries + 4 > b.len() {
        return false;
    }
    // A tag's values, SHORT or LONG (`Some(None)` for other types), in the entry's value
    // field where they fit in its four bytes, else at the offset it holds.
    let values = |tag: u16| -> Option<Option<Vec<u64>>> {
        let entry = t.entry(tag)?;
        let width = match t.u16(entry + 2)? {
            3 => 2,
            4 => 4,
            _ => return Some(None),
        };
        let count = t.u32(entry + 4)? as usize;
        let at = if count.saturating_mul(width) <= 4 { entry + 8 } else { t.u32(entry + 8)? as usize };
        let read = |k: usize| if width == 2 { t.u16(at + 2 * k).map(u64::from) } else { t.u32(at + 4 * k).map(u64::from) };
        // Values that lie past the end: the file is cut short.
        Some(Some((0..count).map(read).collect::<Option<Vec<u64>>>().unwrap_or_else(|| vec![u64::MAX])))
    };
    for (offsets, counts) in [(273, 279), (324, 325)] {
        match (values(offsets), values(counts)) {
            (None, _) | (_, None) => continue,
            // Values of other types are the decoder's to judge.
            (Some(Some(o)), Some(Some(c))) => return o.iter().zip(&c).all(|(&o, &c)| o.saturating_add(c) <= b.len() as u64),
            (Some(None), _) | (_, Some(None)) => return true,
        }
    }
    true
}

/// Checks a JPEG's structure before decoding it, since the decoder pads data that ends early
/// with grey: it must reach EOI ([`jpeg_scan_bytes`]) and be large enough to hold the header's
/// pixels (at least one byte a 4096 pixels: a flat grey picture with optimised Huffman tables
/// needs about one a 300).
fn check_jpeg(b: &[u8], h: &Header) -> Result<(), ()> {
    let data = jpeg_scan_bytes(b).ok_or(())?;
    let pixels = u64::from(h.width) * u64::from(h.height);
    if data * 4096 >= pixels { Ok(()) } else { Err(()) }
}

/// The bytes of a JPEG's entropy-coded data, where the segments from SOI to the first scan are
/// whole and the data after it ends in an EOI marker; `None` where the file ends first.
fn jpeg_scan_bytes(b: &[u8]) -> Option<u64> {
    if b.len() < 4 || b[0] != 0xFF || b[1] != 0xD8 {
        return None;
    }
    let mut i = 2;
    // Marker segments up to the first SOS (thumbnails inside APP1 are skipped whole).
    loop {
        while i < b.len() && b[i] == 0xFF && b.get(i + 1) == Some(&0xFF) {
            i += 1; // fill bytes
        }
        let (&ff, &m) = (b.get(i)?, b.get(i + 1)?);
        if ff != 0xFF {
            return None;
        }
        if matches!(m, 0x01 | 0xD0..=0xD7) {
            i += 2;
            continue;
        }
        let len = usize::from(*b.get(i + 2)?) << 8 | usize::from(*b.get(i + 3)?);
        if len < 2 || i + 2 + len > b.len() {
            return None;
        }
        i += 2 + len;
        if m == 0xDA {
            break;
        }
    }
    // In entropy-coded data a 0xFF byte is followed by 0x00 (stuffing), a restart marker or
    // another marker of the picture; the picture ends at EOI.
    let scan_start = i;
    while i + 1 < b.len() {
        if b[i] == 0xFF && b[i + 1] == 0xD9 {
            return Some((i - scan_start) as u64);
        }
        i += 1;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_fn(w, h, |i, j| image::Rgb([(i * 3) as u8, (j * 5) as u8, 90]));
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), ImageFormat::Jpeg).unwrap();
        out
    }

    #[test]
    fn whole_jpeg_passes_and_cut_ones_do_not() {
        let b = jpeg(64, 48);
        let h = Header { width: 64, height: 48, color: image::ColorType::Rgb8, orientation: image::metadata::Orientation::NoTransforms };
        assert_eq!(check_jpeg(&b, &h), Ok(()));
        for cut in [b.len() - 1, b.len() - 2, b.len() / 2, 20, 3] {
            assert_eq!(check_jpeg(&b[..cut], &h), Err(()), "cut at {cut} of {}", b.len());
        }
        // The same data claiming far more pixels than it can hold.
        let big = Header { width: 60000, height: 60000, ..h };
        assert_eq!(check_jpeg(&b, &big), Err(()));
    }

    #[test]
    fn files_cut_short_are_told_by_their_structure() {
        let img = image::RgbImage::from_fn(64, 48, |i, j| image::Rgb([(i * 3) as u8, (j * 5) as u8, 90]));
        for format in [ImageFormat::Png, ImageFormat::Jpeg, ImageFormat::Tiff] {
            let mut b = Vec::new();
            img.write_to(&mut Cursor::new(&mut b), format).unwrap();
            assert!(!cut_short(&b), "{format:?} whole");
            for cut in [b.len() - 1, b.len() * 9 / 10, b.len() / 2, b.len() / 10, 9] {
                assert!(cut_short(&b[..cut]), "{format:?} cut at {cut} of {}", b.len());
                // A PNG without its last byte (IEND's CRC) still holds the whole picture.
                if format == ImageFormat::Png && cut == b.len() - 1 {
                    continue;
                }
                let e = read_from("cut".into(), &mut &b[..cut], Budget::gpu(16384)).and_then(|e| e.decode()).map(drop);
                assert!(matches!(e, Err(Error::Truncated { .. })), "{format:?} cut at {cut}: {e:?}");
            }
        }
    }

    #[test]
    fn budget_names_size_and_limit() {
        let e = Budget::gpu(16384).check("in.png", 100000, 5).unwrap_err().to_string();
        assert!(e.contains("100000x5") && e.contains("16384") && e.contains("in.png"), "{e}");
        assert!(Budget::gpu(16384).check("in.png", 16384, 16384).is_ok());
    }
}
