//! Encoding a picture with the input's metadata (ICC profile, EXIF) and, for a latlong
//! output, the Photo Sphere XMP that panorama viewers read.

use std::path::Path;

use image::{DynamicImage, ImageFormat};

use super::output::{output_format, write_atomic};
use crate::decode;
use crate::interrupt;
use crate::Error;

/// Writes `img` to `path` in `format`: first to a temporary file in the same folder, renamed to
/// `path` only once everything is written, so a failure or a signal leaves no partial output
/// (the temporary file is registered with [`crate::interrupt`]). `-` writes the
/// encoded picture to standard output in one piece.
pub fn save_as(img: &DynamicImage, path: &Path, format: ImageFormat) -> Result<(), Error> {
    save_with(img, path, format, &Encoding::default())
}

/// How a picture is written besides its pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Encoding {
    /// The input's colour profile and EXIF, kept (geometry.md §12): the ICC profile in PNG, JPEG and
    /// TIFF, the EXIF in PNG and JPEG.
    pub metadata: decode::Metadata,
    /// JPEG quality, 1-100.
    pub jpeg_quality: u8,
    /// An XMP packet for PNG (iTXt `XML:com.adobe.xmp`) and JPEG (APP1) outputs: the Photo
    /// Sphere fields of a latlong output ([`photo_sphere_xmp`]).
    pub xmp: Option<String>,
}

impl Default for Encoding {
    fn default() -> Self {
        Self { metadata: decode::Metadata::default(), jpeg_quality: 92, xmp: None }
    }
}

/// geometry.md §12's Photo Sphere (GPano) XMP for a latlong output `width × height` spanning `hfov` by
/// `vfov` (radians), centred in the full sphere: viewers that read it open the output as (part
/// of) a panorama.
pub fn photo_sphere_xmp(width: u32, height: u32, hfov: f64, vfov: f64) -> String {
    let full_w = (f64::from(width) * std::f64::consts::TAU / hfov).round() as u32;
    let full_h = (f64::from(height) * std::f64::consts::PI / vfov).round() as u32;
    let left = full_w.saturating_sub(width) / 2;
    let top = full_h.saturating_sub(height) / 2;
    format!(
        "<?xpacket begin=\"\u{feff}\" id=\"W5M0MpCehiHzreSzNTczkc9d\"?>\n\
<x:xmpmeta xmlns:x=\"adobe:ns:meta/\">\n\
 <rdf:RDF xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\">\n\
  <rdf:Description rdf:about=\"\" xmlns:GPano=\"http://ns.google.com/photos/1.0/panorama/\"\n\
   GPano:ProjectionType=\"equirectangular\"\n\
   GPano:UsePanoramaViewer=\"True\"\n\
   GPano:FullPanoWidthPixels=\"{full_w}\"\n\
   GPano:FullPanoHeightPixels=\"{full_h}\"\n\
   GPano:CroppedAreaImageWidthPixels=\"{width}\"\n\
   GPano:CroppedAreaImageHeightPixels=\"{height}\"\n\
   GPano:CroppedAreaLeftPixels=\"{left}\"\n\
   GPano:CroppedAreaTopPixels=\"{top}\"/>\n\
 </rdf:RDF>\n\
</x:xmpmeta>\n\
<?xpacket end=\"w\"?>"
    )
}

/// Puts an XMP packet into an encoded PNG (an iTXt chunk after IHDR) or JPEG (an APP1 segment
/// after SOI and any APP0), by way of `img-parts`; other formats are left as they are.
fn insert_xmp(bytes: Vec<u8>, format: ImageFormat, xmp: &str) -> image::ImageResult<Vec<u8>> {
    use img_parts::{jpeg, png, Bytes};
    let parts = |e: img_parts::Error| image::ImageError::IoError(std::io::Error::other(format!("cannot add the XMP packet: {e}")));
    match format {
        ImageFormat::Png => {
            let mut png = png::Png::from_bytes(Bytes::from(bytes)).map_err(parts)?;
            // Keyword, no compression (flag and method), no language tag, no translated keyword.
            let text = [&b"XML:com.adobe.xmp\0\0\0\0\0"[..], xmp.as_bytes()].concat();
            png.chunks_mut().insert(1, png::PngChunk::new(*b"iTXt", Bytes::from(text)));
            Ok(png.encoder().bytes().to_vec())
        }
        ImageFormat::Jpeg if xmp.len() > JPEG_MAX_XMP => {
            log::warn!("the XMP packet is {} bytes, more than the {JPEG_MAX_XMP} a JPEG's APP1 holds; it is left out", xmp.len());
            Ok(bytes)
        }
        ImageFormat::Jpeg => {
            let mut jpeg = jpeg::Jpeg::from_bytes(Bytes::from(bytes)).map_err(parts)?;
            let after = usize::from(jpeg.segments().first().is_some_and(|s| s.marker() == jpeg::markers::APP0));
            let payload = [&b"http://ns.adobe.com/xap/1.0/\0"[..], xmp.as_bytes()].concat();
            jpeg.segments_mut().insert(after, jpeg::JpegSegment::new_with_contents(jpeg::markers::APP1, Bytes::from(payload)));
            Ok(jpeg.encoder().bytes().to_vec())
        }
        _ => Ok(bytes),
    }
}

/// [`save_as`] with the metadata and quality of `enc`.
pub fn save_with(img: &DynamicImage, path: &Path, format: ImageFormat, enc: &Encoding) -> Result<(), Error> {
    if decode::is_stdin(path) {
        return write_stdout(img, format, enc);
    }
    write_atomic(path, |w| {
        use std::io::Write;
        let failed = |source| Error::Encode { path: path.to_owned(), source };
        if enc.xmp.is_none() {
            // Straight into the file: a large picture (a 16-bit still, a float map) is not held
            // in memory a second time, encoded (`large_maps_are_written_from_one_copy`).
            return encode_pixels(img, w, format, enc).map_err(failed);
        }
        let mut bytes = Vec::new();
        encode(img, &mut std::io::Cursor::new(&mut bytes), format, enc).map_err(failed)?;
        w.write_all(&bytes).map_err(|source| Error::Io { what: "cannot write output", path: path.to_owned(), source })
    })
}

/// Encodes `img` as `format` into `w` with `enc`'s metadata, XMP and quality.
fn encode(img: &DynamicImage, w: &mut std::io::Cursor<&mut Vec<u8>>, format: ImageFormat, enc: &Encoding) -> image::ImageResult<()> {
    encode_pixels(img, w, format, enc)?;
    if let Some(xmp) = &enc.xmp {
        let buf: &mut Vec<u8> = w.get_mut();
        let done = std::mem::take(buf);
        *buf = insert_xmp(done, format, xmp)?;
    }
    Ok(())
}

/// The largest EXIF block a JPEG holds: an APP1 segment's 65533 bytes less its `Exif\0\0`.
const JPEG_MAX_EXIF: usize = 65533 - 6;
/// The largest ICC profile a JPEG holds: 255 APP2 chunks of 65533 bytes less their 14-byte
/// `ICC_PROFILE\0` header, sequence number and count.
const JPEG_MAX_ICC: usize = 255 * (65533 - 14);
/// The largest XMP packet a JPEG's APP1 holds beside its 29-byte namespace.
const JPEG_MAX_XMP: usize = 65533 - 29;

/// `m` less the blocks that `format` cannot hold, each left out with a warning naming it (a
/// JPEG's segments hold at most 64 KiB each: EXIF in one, an ICC profile in up to 255).
fn fitting(m: &decode::Metadata, format: ImageFormat) -> decode::Metadata {
    let mut m = m.clone();
    if format == ImageFormat::Jpeg {
        if let Some(x) = m.exif.take_if(|x| x.len() > JPEG_MAX_EXIF) {
            log::warn!("the input's EXIF block is {} bytes, more than the {JPEG_MAX_EXIF} a JPEG holds; it is left out (write .png to keep it)", x.len());
        }
        if let Some(p) = m.icc.take_if(|p| p.len() > JPEG_MAX_ICC) {
            log::warn!("the input's ICC profile is {} bytes, more than the {JPEG_MAX_ICC} a JPEG holds; it is left out (write .png or .tif to keep it)", p.len());
        }
    }
    m
}

fn encode_pixels(img: &DynamicImage, w: &mut (impl std::io::Write + std::io::Seek), format: ImageFormat, enc: &Encoding) -> image::ImageResult<()> {
    use image::codecs::{jpeg::JpegEncoder, png::PngEncoder, tiff::TiffEncoder};
    use image::ImageEncoder;
    let metadata = fitting(&enc.metadata, format);
    fn with_meta<E: ImageEncoder>(mut e: E, img: &DynamicImage, m: &decode::Metadata, exif: bool) -> image::ImageResult<()> {
        if let Some(icc) = &m.icc {
            let _ = e.set_icc_profile(icc.clone());
        }
        if let (true, Some(x)) = (exif, &m.exif) {
            let _ = e.set_exif_metadata(x.clone());
        }
        img.write_with_encoder(e)
    }
    match format {
        ImageFormat::Png => with_meta(PngEncoder::new(w), img, &metadata, true),
        ImageFormat::Jpeg => with_meta(JpegEncoder::new_with_quality(w, enc.jpeg_quality), img, &metadata, true),
        ImageFormat::Tiff => with_meta(TiffEncoder::new(w), img, &metadata, false),
        other => img.write_to(w, other),
    }
}

/// Encodes `img` in memory and writes it to standard output in one critical section.
fn write_stdout(img: &DynamicImage, format: ImageFormat, enc: &Encoding) -> Result<(), Error> {
    use std::io::Write;
    let stdout = Path::new("standard output");
    let mut bytes = Vec::new();
    encode(img, &mut std::io::Cursor::new(&mut bytes), format, enc)
        .map_err(|source| Error::Encode { path: stdout.to_owned(), source })?;
    let _c = interrupt::critical();
    let mut out = std::io::stdout().lock();
    out.write_all(&bytes)
        .and_then(|()| out.flush())
        .map_err(|source| Error::Io { what: "cannot write to", path: stdout.to_owned(), source })
}

/// [`save_as`] in the format the extension names.
pub fn save(img: &DynamicImage, path: &Path) -> Result<(), Error> {
    save_as(img, path, output_format(path)?)
}
