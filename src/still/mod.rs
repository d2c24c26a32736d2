//! Still images: reading them, correcting them on the GPU with their channels and bit depth
//! kept ([`correct`], in tiles where they are large), and writing the result: encoded with the
//! input's metadata ([`save_with`], `encode.rs`) into a file that a failure never leaves
//! half-written ([`write_atomic`], `output.rs`).

mod encode;
mod output;

pub use encode::{photo_sphere_xmp, save, save_as, save_with, Encoding};
pub use output::{check_fits, check_not_input, check_output, output_format, same_file, write_atomic, OUTPUT_EXTENSIONS, TIFF_MAX_PIXEL_BYTES};

use std::path::Path;

use image::{DynamicImage, ImageBuffer};

use crate::model::Mapping;
use crate::gpu::{GpuChannel, PlaneFormat, PlaneSpec, Remapper, Route, Routing};
use crate::decode::{self, Budget};
use crate::error::check_circle;
use crate::{Error, Sampling};

/// Reads and decodes an image file (PNG, JPEG or TIFF; the format is read from its content)
/// within [`Budget::CPU`]; `-` reads standard input.
pub fn load(path: &Path) -> Result<DynamicImage, Error> {
    decode::read(path, Budget::CPU)?.decode()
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
}
