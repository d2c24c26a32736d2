//! `defish map`: the correction as an STMap.

use super::*;

/// `defish map`: the source positions of the chain, computed on the GPU as `correct` computes
/// them, written as an STMap in bands of rows (memory: the map and one band).
pub(crate) fn map(cli: &Cli, a: &MapArgs, log: &Log) -> anyhow::Result<()> {
    let format = match a.output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("tif" | "tiff") => image::ImageFormat::Tiff,
        Some("exr") => image::ImageFormat::OpenExr,
        _ => return Err(usage(&format!("the map is written as .tif, .tiff or .exr, not {}", a.output.display()))),
    };
    let (lens, view, dual) = a.dual.chain(&a.chain, a.size)?;
    say_lens(log, &lens);
    let (w, h) = (a.source_size.0, a.source_size.1);
    let mut job = setup::Job { lens, view, circle: a.chain.circle, dual };
    if let Some((choice, _)) = &mut job.dual {
        if choice.align || choice.match_exposure || choice.blend_deg.is_some_and(|b| b != 0.0) {
            return Err(usage(
                "an STMap holds one source a pixel, made without a picture: its seam is hard, so --blend, --align and --match-exposure are for correct and stream (give map the rotation --align prints, as --back-rotation)",
            ));
        }
        // One source a pixel: the blend's middle, where the lenses' polar angles are equal.
        choice.blend_deg = Some(0.0);
    }
    if job.detects() {
        return Err(usage(if job.dual.is_some() {
            "a map has no picture to detect the circles in: give --circles CX,CY,R:CX,CY,R (or --calib twice)"
        } else {
            "a map has no picture to detect the circle in: give --circle CX,CY,R (or --calib)"
        }));
    }
    check_writable(&a.output)?;
    let mapping = job.mapping(&job.view, job.given(), w, h)?;
    check_size("map", mapping.view.width, mapping.view.height, MAX_STILL_SIDE)?;
    // Three 32-bit floats a pixel.
    still::check_fits(&a.output, format, mapping.view.width, mapping.view.height, 12, ".exr")?;
    let remapper = open_gpu(cli, log)?;
    log.say(|| mapping.describe());
    let (ow, oh) = (mapping.view.width, mapping.view.height);
    let mut stmap = image::Rgb32FImage::new(ow, oh);
    let spec = defish::gpu::PlaneSpec::full(defish::gpu::PlaneFormat::Rgba8, w, h, &mapping);
    let band = (4u32 << 20).div_ceil(ow.max(1)).clamp(1, oh);
    let (sw, sh) = (f64::from(w), f64::from(h));
    for first in (0..oh).step_by(band as usize) {
        let rows = band.min(oh - first);
        let window = defish::gpu::Window { src_origin: [0, 0], src_plane: [w, h], out_origin: [0, first] };
        let spec = defish::gpu::PlaneSpec { out_height: rows, window: Some(window), ..spec };
        let positions = remapper.source_positions(&mapping, &spec)?;
        let pixels = stmap.as_mut().chunks_exact_mut(3).skip(first as usize * ow as usize);
        for (px, p) in pixels.zip(positions) {
            if let Some([x, y]) = p {
                px.copy_from_slice(&[(f64::from(x) / sw) as f32, (1.0 - f64::from(y) / sh) as f32, 1.0]);
            }
        }
    }
    log.say(|| format!("computed {ow}x{oh} source positions on the GPU"));
    still::save_as(&stmap.into(), &a.output, format)?;
    log.say(|| format!("wrote {}", a.output.display()));
    Ok(())
}
