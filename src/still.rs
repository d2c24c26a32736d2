//! Still images: reading them, correcting them on the GPU with their channels and bit depth
//! kept, and writing the result so that a failure never leaves a partial file.

use std::fs;
use std::io::BufWriter;
use std::path::Path;

use image::{DynamicImage, ImageBuffer, ImageFormat};

use crate::geometry::Mapping;
use crate::gpu::{GpuChannel, PlaneFormat, PlaneSpec, Remapper, Route, Routing};
use crate::decode::{self, Budget};
use crate::error::check_circle;
use crate::interrupt;
use crate::{Error, Sampling};

/// The output formats, chosen by file extension.
pub const OUTPUT_EXTENSIONS: &str = ".png, .jpg, .jpeg, .tif or .tiff";

/// The image format an output path's extension names.
pub fn output_format(path: &Path) -> Result<ImageFormat, Error> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(ImageFormat::Png),
        Some("jpg" | "jpeg") => Ok(ImageFormat::Jpeg),
        Some("tif" | "tiff") => Ok(ImageFormat::Tiff),
        Some(e) => Err(Error::Unsupported(format!(
            "unknown output extension '.{e}' in {} (use {OUTPUT_EXTENSIONS})",
            path.display()
        ))),
        None => Err(Error::Unsupported(format!(
            "output {} has no extension to name its format (use {OUTPUT_EXTENSIONS})",
            path.display()
        ))),
    }
}

/// Reads and decodes an image file (PNG, JPEG or TIFF; the format is read from its content)
/// within [`Budget::CPU`]; `-` reads standard input.
pub fn load(path: &Path) -> Result<DynamicImage, Error> {
    decode::read(path, Budget::CPU)?.decode()
}

/// Whether `a` and `b` are the same file, through symbolic links, `..` and hard links. A path
/// that does not exist is no file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if decode::is_stdin(a) || decode::is_stdin(b) {
        return false;
    }
    match (fs::metadata(a), fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(x), Ok(y)) => {
            use std::os::unix::fs::MetadataExt;
            (x.dev(), x.ino()) == (y.dev(), y.ino())
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => matches!((fs::canonicalize(a), fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y),
        _ => false,
    }
}

/// [`Error::Unsupported`] if `output` is the file `input`: no command writes onto its input.
pub fn check_not_input(input: &Path, output: &Path) -> Result<(), Error> {
    if same_file(input, output) {
        return Err(Error::Unsupported(format!(
            "output {} is the input file; write the result to another file",
            output.display()
        )));
    }
    Ok(())
}

/// Checks before any work that `output`, written as `format`, can hold an image of colour type
/// `color` (JPEG holds neither alpha nor 16 bits) and that it is not the input file.
pub fn check_output(input: &Path, output: &Path, format: ImageFormat, color: image::ColorType) -> Result<(), Error> {
    check_not_input(input, output)?;
    if matches!(color, image::ColorType::Rgb32F | image::ColorType::Rgba32F) {
        return Err(Error::Unsupported(format!(
            "cannot correct {}: it holds 32-bit float samples ({color:?}, as OpenEXR does), and defish corrects pictures of 8 or 16 bits a channel; convert it first (to a 16-bit PNG or TIFF)",
            input.display()
        )));
    }
    let sixteen_bit = color.bytes_per_pixel() > color.channel_count();
    if format == ImageFormat::Jpeg && (color.has_alpha() || sixteen_bit) {
        let what = if sixteen_bit { "16 bits a channel" } else { "an alpha channel" };
        return Err(Error::Unsupported(format!(
            "the input has {what}, which JPEG cannot hold; write {} as .png or .tif instead",
            output.display()
        )));
    }
    if format == ImageFormat::Tiff && color.channel_count() == 2 {
        return Err(Error::Unsupported(format!(
            "the input is gray with alpha, which defish cannot write as TIFF; write {} as .png",
            output.display()
        )));
    }
    Ok(())
}

/// The most pixel bytes a TIFF file holds here: its offsets are 32-bit (defish writes classic
/// TIFF, not BigTIFF), and the tags, the strips' tables (8 bytes a strip of about 1 MB), the
/// ICC profile and the EXIF follow the pixels (4 MiB left for them: an 18900² float map, 4.29
/// GB, is written).
pub const TIFF_MAX_PIXEL_BYTES: u64 = u32::MAX as u64 - (4 << 20);

/// Checks before any work that a `width × height` picture of `bytes_per_pixel` fits the file
/// format `format` (`instead`: the format to suggest where it does not): a TIFF file holds at
/// most 4 GiB.
pub fn check_fits(output: &Path, format: ImageFormat, width: u32, height: u32, bytes_per_pixel: u64, instead: &str) -> Result<(), Error> {
    let bytes = u64::from(width) * u64::from(height) * bytes_per_pixel;
    if format == ImageFormat::Tiff && bytes > TIFF_MAX_PIXEL_BYTES {
        return Err(Error::Unsupported(format!(
            "a {width}x{height} output of {bytes_per_pixel} bytes a pixel is {bytes} bytes ({:.2} GB), more than the {TIFF_MAX_PIXEL_BYTES} bytes of pixels a TIFF file can hold (its offsets are 32-bit); write {} as {instead}, or make it smaller with --size",
            bytes as f64 * 1e-9,
            output.display()
        )));
    }
    Ok(())
}

/// Corrects `img` through `mapping` on the GPU. The result has the input's channels (gray,
/// gray+alpha, RGB, RGBA) and bit depth; outside the circle it is black, and transparent where
/// the image has alpha. A picture or an output larger than one texture of the device is done in
/// tiles ([`correct_tiled`]).
pub fn correct(
    remapper: &Remapper,
    img: &DynamicImage,
    mapping: &Mapping,
    interp: impl Into<Sampling>,
) -> Result<DynamicImage, Error> {
    let interp = interp.into();
    let (w, h) = (img.width(), img.height());
    if let crate::model::Lens::Ideal { circle, .. } = &mapping.lens {
        check_circle(circle, w, h)?;
    }
    let max = remapper.context().max_side();
    let (ow, oh) = (mapping.view.width, mapping.view.height);
    if w.max(h).max(ow).max(oh) > max {
        return correct_tiled(remapper, img, mapping, interp, max.min(TILE_SIDE));
    }
    correct_part(remapper, img, mapping, interp, None, (ow, oh))
}

/// The largest tile side of a picture done in tiles: a 64 MiB RGBA texture, so that memory
/// holds the decoded picture and its output and little more.
pub const TILE_SIDE: u32 = 2048;

/// [`correct`] in tiles of at most `side` pixels a side, whatever the sizes of the picture and
/// of the output: the output is cut into rectangles, the chain's source positions of each are
/// computed on the GPU ([`Remapper::source_positions`]), and the part of the picture they and
/// their kernels reach (a rectangle that is split again until that part fits `side`) is sent
/// as the source of that rectangle. The source positions are the untiled ones, shifted by
/// whole pixels, so the result is the untiled one (antialiasing across a jump of the map, such
/// as the back seam of a 360° view, reaches [`AA_REACH`] pixels at most).
pub fn correct_tiled(
    remapper: &Remapper,
    img: &DynamicImage,
    mapping: &Mapping,
    interp: impl Into<Sampling>,
    side: u32,
) -> Result<DynamicImage, Error> {
    let sampling = interp.into();
    let (w, h) = (img.width(), img.height());
    let (ow, oh) = (mapping.view.width, mapping.view.height);
    if mapping.dual.is_some() {
        return Err(Error::Unsupported(format!(
            "a dual-fisheye frame of {w}x{h} into {ow}x{oh} is larger than one texture of this adapter, and dual frames are not yet done in tiles"
        )));
    }
    let mut out = DynamicImage::new(ow, oh, img.color());
    // Rectangles of whole rows where they fit, else of `side` columns.
    let band = (side / 2).max(1);
    let mut todo: Vec<[u32; 4]> = Vec::new();
    for y in (0..oh).step_by(band as usize) {
        for x in (0..ow).step_by(side as usize) {
            todo.push([x, y, side.min(ow - x), band.min(oh - y)]);
        }
    }
    todo.reverse();
    while let Some([x, y, rw, rh]) = todo.pop() {
        let window = crate::gpu::Window { src_origin: [0, 0], src_plane: [w, h], out_origin: [x, y] };
        let probe = PlaneSpec { out_width: rw, out_height: rh, window: Some(window), ..PlaneSpec::full(PlaneFormat::Rgba8, w, h, mapping) };
        let positions = remapper.source_positions(mapping, &probe)?;
        let Some([sx, sy, sw, sh]) = reach(&positions, rw, sampling, w, h) else {
            // No source anywhere in the rectangle: it stays the fill (black, transparent).
            continue;
        };
        if sw > side || sh > side {
            if rw == 1 && rh == 1 {
                return Err(Error::Unsupported(format!("output pixel ({x}, {y}) reaches {sw}x{sh} source pixels, more than a tile of {side}")));
            }
            // Split along the longer side and try each half.
            let halves = if rw >= rh {
                [[x, y, rw / 2, rh], [x + rw / 2, y, rw - rw / 2, rh]]
            } else {
                [[x, y, rw, rh / 2], [x, y + rh / 2, rw, rh - rh / 2]]
            };
            todo.extend(halves.iter().rev().filter(|r| r[2] > 0 && r[3] > 0));
            continue;
        }
        let crop = img.crop_imm(sx, sy, sw, sh);
        let window = crate::gpu::Window { src_origin: [sx, sy], src_plane: [w, h], out_origin: [x, y] };
        let part = correct_part(remapper, &crop, mapping, sampling, Some(window), (rw, rh))?;
        paste(&mut out, &part, x, y);
    }
    Ok(out)
}

/// Copies `part` into `out` at `(x, y)`, sample for sample (`DynamicImage`'s own `copy_from`
/// goes through 8-bit RGBA).
fn paste(out: &mut DynamicImage, part: &DynamicImage, x: u32, y: u32) {
    use image::GenericImage;
    use DynamicImage as D;
    let done = match (out, part) {
        (D::ImageLuma8(o), D::ImageLuma8(p)) => o.copy_from(p, x, y),
        (D::ImageLumaA8(o), D::ImageLumaA8(p)) => o.copy_from(p, x, y),
        (D::ImageRgb8(o), D::ImageRgb8(p)) => o.copy_from(p, x, y),
        (D::ImageRgba8(o), D::ImageRgba8(p)) => o.copy_from(p, x, y),
        (D::ImageLuma16(o), D::ImageLuma16(p)) => o.copy_from(p, x, y),
        (D::ImageLumaA16(o), D::ImageLumaA16(p)) => o.copy_from(p, x, y),
        (D::ImageRgb16(o), D::ImageRgb16(p)) => o.copy_from(p, x, y),
        (D::ImageRgba16(o), D::ImageRgba16(p)) => o.copy_from(p, x, y),
        _ => unreachable!("a part has its picture's colour type"),
    };
    done.expect("the part lies inside the output");
}

/// The most pixels the antialiasing footprint of a tile's pixel is allowed to reach beyond its
/// own source position when a tile's source is cut out (a bound across jumps of the map).
pub const AA_REACH: f64 = 64.0;

/// The part of a `w × h` picture that the output pixels of `positions` (rows of `width`) read:
/// their source positions, plus the kernel's reach and, antialiased, the footprint's, as
/// `[x, y, width, height]` clamped to the picture; `None` where no pixel has a source.
fn reach(positions: &[Option<[f32; 2]>], width: u32, sampling: Sampling, w: u32, h: u32) -> Option<[u32; 4]> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut footprint = 0.0f64;
    let width = width as usize;
    for (i, p) in positions.iter().enumerate() {
        let Some(p) = p else { continue };
        let (x, y) = (f64::from(p[0]), f64::from(p[1]));
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
        if sampling.antialias {
            // The footprint's columns, by differences as the shader takes them.
            let step = |q: Option<&Option<[f32; 2]>>| match q {
                Some(Some(q)) => ((f64::from(q[0]) - x).abs() + (f64::from(q[1]) - y).abs()).min(AA_REACH),
                _ => 0.0,
            };
            let right = if (i + 1) % width != 0 { step(positions.get(i + 1)) } else { 0.0 };
            let down = step(positions.get(i + width));
            footprint = footprint.max(right + down);
        }
    }
    if lo[0] > hi[0] {
        return None;
    }
    // Taps from floor(q - 0.5) - (n/2 - 1) to floor(q - 0.5) + n/2 (n = 2, 4, 6), a pixel more
    // for f32 rounding, and half the footprint each way (a pixel more at the rectangle's rim,
    // whose footprints use the neighbours outside it).
    let taps = (sampling.interp.taps().max(2) / 2) as f64;
    let margin = taps + 1.0 + if sampling.antialias { footprint / 2.0 + 1.0 } else { 0.0 };
    let x0 = (lo[0] - margin).floor().clamp(0.0, f64::from(w - 1)) as u32;
    let y0 = (lo[1] - margin).floor().clamp(0.0, f64::from(h - 1)) as u32;
    let x1 = (hi[0] + margin).ceil().clamp(f64::from(x0 + 1), f64::from(w)) as u32;
    let y1 = (hi[1] + margin).ceil().clamp(f64::from(y0 + 1), f64::from(h)) as u32;
    Some([x0, y0, x1 - x0, y1 - y0])
}

/// The output `out` (its size) of `img` through `mapping`, `img` being the part of the picture
/// that `window` says (or all of it).
fn correct_part(
    remapper: &Remapper,
    img: &DynamicImage,
    mapping: &Mapping,
    interp: Sampling,
    window: Option<crate::gpu::Window>,
    (ow, oh): (u32, u32),
) -> Result<DynamicImage, Error> {
    let (w, h) = (img.width(), img.height());
    let channels = usize::from(img.color().channel_count());
    let alpha = img.color().has_alpha();
    use DynamicImage as D;
    let spec = |format| PlaneSpec { out_width: ow, out_height: oh, window, ..PlaneSpec::full(format, w, h, mapping) };
    let bytes = |format, data: &[u8]| run_plane::<u8>(remapper, mapping, interp, spec(format), data);
    let fits = |format| remapper.fits_buffers(&spec(format), Route::Buffer);
    Ok(match img {
        // Gray and RGB go to the GPU as they are; RGB needs the buffer route for that.
        D::ImageLuma8(gray) => D::ImageLuma8(buffer(ow, oh, bytes(PlaneFormat::Gray8, gray.as_raw())?)),
        D::ImageRgb8(rgb) if fits(PlaneFormat::Rgb8) => {
            D::ImageRgb8(buffer(ow, oh, bytes(PlaneFormat::Rgb8, rgb.as_raw())?))
        }
        D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
            let rgba = img.to_rgba8();
            let rgba = run_plane::<u8>(remapper, mapping, interp, spec(PlaneFormat::Rgba8), rgba.as_raw())?;
            let data = select_channels(rgba, channels, alpha);
            match channels {
                2 => D::ImageLumaA8(buffer(ow, oh, data)),
                3 => D::ImageRgb8(buffer(ow, oh, data)),
                _ => D::ImageRgba8(buffer(ow, oh, data)),
            }
        }
        D::ImageLuma16(_) | D::ImageLumaA16(_) | D::ImageRgb16(_) | D::ImageRgba16(_) => {
            let rgba = img.to_rgba16();
            let rgba = run_plane::<u16>(remapper, mapping, interp, spec(PlaneFormat::Rgba16), bytemuck::cast_slice(rgba.as_raw()))?;
            let data = select_channels(rgba, channels, alpha);
            match channels {
                1 => D::ImageLuma16(buffer(ow, oh, data)),
                2 => D::ImageLumaA16(buffer(ow, oh, data)),
                3 => D::ImageRgb16(buffer(ow, oh, data)),
                _ => D::ImageRgba16(buffer(ow, oh, data)),
            }
        }
        other => {
            return Err(Error::Unsupported(format!(
                "{:?} images are not supported; use 8 or 16 bits a channel",
                other.color()
            )))
        }
    })
}

/// Remaps one plane `spec` (source bytes `data`) on the route a still takes; its samples are
/// `T`s. A dual frame takes the route its frames take in a stream (on a CPU adapter the
/// cached map), so that a stream's frames are its stills byte for byte: there the buffer
/// route's kernel and the cached route's map are two compilations of the f32 chain, and for a
/// calibrated pair they rounded apart at up to 0.006 % of the samples (benches/NOTES.md,
/// step 73). On lavapipe a 3840x1920 dual still's GPU part takes about half as long again.
fn run_plane<T: GpuChannel>(remapper: &Remapper, mapping: &Mapping, sampling: Sampling, spec: PlaneSpec, data: &[u8]) -> Result<Vec<T>, Error> {
    let mut out = vec![T::default(); spec.output_len() / std::mem::size_of::<T>()];
    let routing = if mapping.dual.is_some() { Routing::Stream } else { Routing::Still };
    let plan = remapper.plan(mapping, sampling, &[spec], routing)?;
    remapper.run(&plan, &[data], &mut [bytemuck::cast_slice_mut(&mut out)])?;
    Ok(out)
}

fn buffer<P: image::Pixel>(w: u32, h: u32, data: Vec<P::Subpixel>) -> ImageBuffer<P, Vec<P::Subpixel>> {
    ImageBuffer::from_raw(w, h, data).expect("the GPU returns whole images")
}

/// RGBA samples to `channels` samples a pixel: gray is the red channel (the GPU copy had
/// r = g = b), and alpha, where the image has it, stays last.
fn select_channels<T: Copy>(rgba: Vec<T>, channels: usize, alpha: bool) -> Vec<T> {
    if channels == 4 {
        return rgba;
    }
    let pick: &[usize] = match (channels, alpha) {
        (1, _) => &[0],
        (2, _) => &[0, 3],
        _ => &[0, 1, 2],
    };
    rgba.chunks_exact(4).flat_map(|px| pick.iter().map(move |&i| px[i])).collect()
}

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
/// after SOI and any APP0); other formats are left as they are.
fn insert_xmp(bytes: Vec<u8>, format: ImageFormat, xmp: &str) -> Vec<u8> {
    match format {
        ImageFormat::Png => {
            // 8-byte signature, then IHDR: length 13, type, data, CRC = 25 bytes.
            let at = 8 + 25;
            let mut data = b"XML:com.adobe.xmp\0\0\0\0\0".to_vec();
            data.extend_from_slice(xmp.as_bytes());
            let mut chunk = (data.len() as u32).to_be_bytes().to_vec();
            let mut body = b"iTXt".to_vec();
            body.extend_from_slice(&data);
            chunk.extend_from_slice(&body);
            chunk.extend_from_slice(&crc32fast::hash(&body).to_be_bytes());
            [&bytes[..at], &chunk[..], &bytes[at..]].concat()
        }
        ImageFormat::Jpeg if xmp.len() > JPEG_MAX_XMP => {
            log::warn!("the XMP packet is {} bytes, more than the {JPEG_MAX_XMP} a JPEG's APP1 holds; it is left out", xmp.len());
            bytes
        }
        ImageFormat::Jpeg => {
            let mut at = 2;
            if bytes.get(2..4) == Some(&[0xFF, 0xE0]) {
                at += 2 + (usize::from(bytes[4]) << 8 | usize::from(bytes[5]));
            }
            let mut payload = b"http://ns.adobe.com/xap/1.0/\0".to_vec();
            payload.extend_from_slice(xmp.as_bytes());
            let mut seg = vec![0xFF, 0xE1];
            seg.extend_from_slice(&((payload.len() + 2) as u16).to_be_bytes());
            seg.extend_from_slice(&payload);
            [&bytes[..at], &seg[..], &bytes[at..]].concat()
        }
        _ => bytes,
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
        *buf = insert_xmp(done, format, xmp);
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

/// Writes a file through `write` by way of a temporary file beside it (registered with
/// [`crate::interrupt`]), renamed to `path` once `write` succeeded and the data is on
/// disk; on any failure the temporary file is removed and `path` is untouched. The file gets
/// the permissions any new file gets (0666 less the umask), not a temporary file's 0600.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<fs::File>) -> Result<(), Error>,
) -> Result<(), Error> {
    let io = |what| move |source| Error::Io { what, path: path.to_owned(), source };
    let tmp = {
        let mut c = interrupt::critical();
        let tmp = temp_file(path).map_err(io("cannot create output"))?;
        c.register(tmp.path());
        tmp
    };
    let name = tmp.path().to_owned();
    let result = (|| {
        let mut w = BufWriter::new(tmp.reopen().map_err(io("cannot write output"))?);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error()).map_err(io("cannot write output"))?;
        file.sync_all().map_err(io("cannot write output"))
    })();
    let mut c = interrupt::critical();
    // Persisted (renamed into place), or dropped, which removes it.
    let result = result.and_then(|()| tmp.persist(path).map(drop).map_err(|e| e.error).map_err(io("cannot write output")));
    c.forget(&name);
    result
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

/// The longest file name that every common file system takes (ext4, XFS, Btrfs, APFS, NTFS).
const NAME_MAX: usize = 255;

/// A new hidden temporary file beside `path` (`.NAME.XXXXXX.defish.tmp`, a random part
/// making it unique), its name no longer than the final name's limit: a long name is shortened
/// (at a character boundary) to make room.
fn temp_file(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    const SUFFIX: &str = ".defish.tmp";
    const RANDOM: usize = 8;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let room = NAME_MAX.saturating_sub(1 + 1 + RANDOM + SUFFIX.len());
    let mut keep = name.len().min(room);
    while !name.is_char_boundary(keep) {
        keep -= 1;
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let prefix = format!(".{}.", &name[..keep]);
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(SUFFIX).rand_bytes(RANDOM);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_are_picked_from_rgba() {
        let rgba = vec![1u8, 1, 1, 9, 2, 2, 2, 8];
        assert_eq!(select_channels(rgba.clone(), 1, false), vec![1, 2]);
        assert_eq!(select_channels(rgba.clone(), 2, true), vec![1, 9, 2, 8]);
        assert_eq!(select_channels(rgba.clone(), 3, false), vec![1, 1, 1, 2, 2, 2]);
        assert_eq!(select_channels(rgba.clone(), 4, true), rgba);
    }

    #[test]
    fn output_format_by_extension() {
        assert_eq!(output_format(Path::new("a.PNG")).unwrap(), ImageFormat::Png);
        assert_eq!(output_format(Path::new("a.jpeg")).unwrap(), ImageFormat::Jpeg);
        assert_eq!(output_format(Path::new("a.tif")).unwrap(), ImageFormat::Tiff);
        assert!(output_format(Path::new("a.xyz")).is_err());
        assert!(output_format(Path::new("a")).is_err());
    }

    #[test]
    fn temporary_names_fit_where_the_name_fits() {
        let dir = tempfile::tempdir().unwrap();
        for len in [1, 100, 200, 236, 245, 255] {
            let name = format!("{}.png", "é".repeat(len / 2)); // two bytes a character
            let name = &name[..name.len().min(255)];
            let t = temp_file(&dir.path().join(name)).unwrap();
            let t = t.path().file_name().unwrap().to_str().unwrap().to_owned();
            assert!(t.len() <= 255, "{} bytes for a name of {}", t.len(), name.len());
            assert!(t.starts_with('.') && t.ends_with(".tmp"), "{t}");
        }
        let (a, b) = (temp_file(&dir.path().join("x.png")).unwrap(), temp_file(&dir.path().join("x.png")).unwrap());
        assert_ne!(a.path(), b.path(), "two temporary names in one process");
    }

    /// A written file has a new file's permissions (0666 less the umask, as `open` gives),
    /// not a temporary file's 0600.
    #[cfg(unix)]
    #[test]
    fn written_files_get_the_umask_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        fs::File::create(&plain).unwrap();
        let atomic = dir.path().join("atomic");
        write_atomic(&atomic, |w| std::io::Write::write_all(w, b"x").map_err(|e| Error::Io { what: "write", path: atomic.clone(), source: e })).unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
        assert_eq!(fs::read(&atomic).unwrap(), b"x");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 2, "no temporary file left");
    }
}
