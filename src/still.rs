//! Still images: reading them, correcting them on the GPU with their channels and bit depth
//! kept, and writing the result so that a failure never leaves a partial file.

use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageBuffer, ImageFormat, ImageReader, Limits};

use crate::geometry::Mapping;
use crate::gpu::{GpuChannel, PlaneFormat, PlaneSpec, Remapper, Route, Routing};
use crate::raster::View;
use crate::error::check_circle;
use crate::{Error, Interp};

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

fn reader(path: &Path) -> Result<ImageReader<std::io::BufReader<fs::File>>, Error> {
    let io = |what| move |source| Error::Io { what, path: path.to_owned(), source };
    let meta = fs::metadata(path).map_err(io("cannot open input"))?;
    if meta.is_dir() {
        return Err(Error::Unsupported(format!("input {} is a folder", path.display())));
    }
    if meta.len() == 0 {
        return Err(Error::Unsupported(format!("input {} is empty", path.display())));
    }
    // The format comes from the content, never from the extension alone.
    let mut magic = [0u8; 16];
    let n = fs::File::open(path)
        .and_then(|mut f| std::io::Read::read(&mut f, &mut magic))
        .map_err(io("cannot read input"))?;
    let format = image::guess_format(&magic[..n]).map_err(|_| {
        Error::Unsupported(format!(
            "input {} is not an image in a format defish reads (PNG, JPEG, TIFF)",
            path.display()
        ))
    })?;
    let mut reader = ImageReader::open(path).map_err(io("cannot open input"))?;
    reader.set_format(format);
    // The image crate's default allocation cap (512 MiB) is below a 16384² 16-bit RGBA image;
    // the size is checked against the GPU's limit from the header before decoding instead.
    reader.limits(Limits::no_limits());
    Ok(reader)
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
}

/// Reads an image file's header.
pub fn probe(path: &Path) -> Result<Header, Error> {
    use image::ImageDecoder;
    let decoder = reader(path)?
        .into_decoder()
        .map_err(|source| Error::Decode { path: path.to_owned(), source })?;
    let (width, height) = decoder.dimensions();
    Ok(Header { width, height, color: decoder.color_type() })
}

/// Reads and decodes an image file (PNG, JPEG or TIFF; the format is read from its content).
pub fn load(path: &Path) -> Result<DynamicImage, Error> {
    reader(path)?.decode().map_err(|source| Error::Decode { path: path.to_owned(), source })
}

/// Checks before any work that `output` can hold an image of colour type `color` (JPEG holds
/// neither alpha nor 16 bits) and that it is not the input file.
pub fn check_output(input: &Path, output: &Path, color: image::ColorType) -> Result<ImageFormat, Error> {
    let format = output_format(output)?;
    if let (Ok(a), Ok(b)) = (fs::canonicalize(input), fs::canonicalize(output)) {
        if a == b {
            return Err(Error::Unsupported(format!(
                "output {} is the input file; write the result to another file",
                output.display()
            )));
        }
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
    Ok(format)
}

/// Corrects `img` through `mapping` on the GPU. The result has the input's channels (gray,
/// gray+alpha, RGB, RGBA) and bit depth; outside the circle it is black, and transparent where
/// the image has alpha.
pub fn correct(
    remapper: &Remapper,
    img: &DynamicImage,
    mapping: &Mapping,
    interp: Interp,
) -> Result<DynamicImage, Error> {
    let (w, h) = (img.width(), img.height());
    check_circle(&mapping.circle, w, h)?;
    let (ow, oh) = (mapping.output.width, mapping.output.height);
    let channels = usize::from(img.color().channel_count());
    let alpha = img.color().has_alpha();
    use DynamicImage as D;
    let bytes = |format, data: &[u8]| {
        let view = View { width: w, height: h, channels: format_channels(format), data };
        remapper.remap_bytes(format, view, mapping, interp, Routing::Still)
    };
    let fits = |format| remapper.fits_buffers(&PlaneSpec::full(format, w, h, mapping), Route::Buffer);
    Ok(match img {
        // Gray and RGB go to the GPU as they are; RGB needs the buffer route for that.
        D::ImageLuma8(gray) => D::ImageLuma8(buffer(ow, oh, bytes(PlaneFormat::Gray8, gray.as_raw())?)),
        D::ImageRgb8(rgb) if fits(PlaneFormat::Rgb8) => {
            D::ImageRgb8(buffer(ow, oh, bytes(PlaneFormat::Rgb8, rgb.as_raw())?))
        }
        D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
            let rgba = remap_rgba::<u8>(remapper, &img.to_rgba8(), mapping, interp)?;
            let data = select_channels(rgba, channels, alpha);
            match channels {
                2 => D::ImageLumaA8(buffer(ow, oh, data)),
                3 => D::ImageRgb8(buffer(ow, oh, data)),
                _ => D::ImageRgba8(buffer(ow, oh, data)),
            }
        }
        D::ImageLuma16(_) | D::ImageLumaA16(_) | D::ImageRgb16(_) | D::ImageRgba16(_) => {
            let rgba = remap_rgba::<u16>(remapper, &img.to_rgba16(), mapping, interp)?;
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

fn format_channels(format: PlaneFormat) -> usize {
    match format {
        PlaneFormat::Gray8 => 1,
        PlaneFormat::Rgb8 => 3,
        _ => 4,
    }
}

fn remap_rgba<T: GpuChannel>(
    remapper: &Remapper,
    rgba: &ImageBuffer<image::Rgba<T>, Vec<T>>,
    mapping: &Mapping,
    interp: Interp,
) -> Result<Vec<T>, Error>
where
    image::Rgba<T>: image::Pixel<Subpixel = T>,
{
    let view = View { width: rgba.width(), height: rgba.height(), channels: 4, data: rgba.as_raw() };
    remapper.remap(view, mapping, interp)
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
/// `path` only once everything is written, so a failure leaves no partial output.
pub fn save_as(img: &DynamicImage, path: &Path, format: ImageFormat) -> Result<(), Error> {
    let tmp = temp_path(path);
    let result = (|| {
        let io = |what| move |source| Error::Io { what, path: path.to_owned(), source };
        let file = fs::File::create(&tmp).map_err(io("cannot create output"))?;
        let mut w = BufWriter::new(file);
        img.write_to(&mut w, format)
            .map_err(|source| Error::Encode { path: path.to_owned(), source })?;
        let file = w.into_inner().map_err(|e| e.into_error()).map_err(io("cannot write output"))?;
        file.sync_all().map_err(io("cannot write output"))?;
        fs::rename(&tmp, path).map_err(io("cannot write output"))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// [`save_as`] in the format the extension names.
pub fn save(img: &DynamicImage, path: &Path) -> Result<(), Error> {
    save_as(img, path, output_format(path)?)
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.defish-{}.tmp", std::process::id()))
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
}
