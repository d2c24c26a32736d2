//! `defish correct --stereo`: a VR180 frame from two lenses side by side looking the same way.

use super::*;

/// The two eyes' pictures (left, right), their metadata and name: one frame split in its
/// halves, or two files of one size.
fn eyes(a: &CorrectArgs, format: image::ImageFormat) -> anyhow::Result<(image::DynamicImage, image::DynamicImage, decode::Metadata, String)> {
    let read = |p: &std::path::Path| -> anyhow::Result<(image::DynamicImage, decode::Metadata, String)> {
        let e = decode::read(p, Budget::CPU)?;
        still::check_output(p, &a.output, format, e.header.color)?;
        let (img, meta) = e.decode_with_metadata()?;
        Ok((img, meta, e.name))
    };
    let (l, r, meta, name) = match &a.inputs[..] {
        [one] => {
            let (img, meta, name) = read(one)?;
            if img.width() % 2 != 0 {
                anyhow::bail!("{name} is {}x{}: a stereo frame's two halves are one width, so its width is even", img.width(), img.height());
            }
            let w = img.width() / 2;
            (img.crop_imm(0, 0, w, img.height()), img.crop_imm(w, 0, w, img.height()), meta, name)
        }
        [left, right] => {
            let (l, meta, ln) = read(left)?;
            let (r, _, rn) = read(right)?;
            if (l.width(), l.height()) != (r.width(), r.height()) {
                anyhow::bail!("the two files of a stereo pair are one size: {ln} is {}x{}, {rn} is {}x{}", l.width(), l.height(), r.width(), r.height());
            }
            (l, r, meta, format!("{ln} + {rn}"))
        }
        _ => return Err(usage("--stereo takes one frame (the left eye on the left) or two files (left, then right)")),
    };
    Ok(if a.dual.swap_eyes { (r, l, meta, name) } else { (l, r, meta, name) })
}

/// `correct --stereo`: each eye's lens through a 180° x 180° latlong (the right eye turned by
/// the stereo calibration's `R`), the two side by side.
pub(crate) fn stereo(cli: &Cli, a: &CorrectArgs, log: &Log) -> anyhow::Result<()> {
    let format = output_format(&a.output, a.format)?;
    let sampling = a.sampling.sampling()?;
    let view = a.chain.view_choice(None)?;
    if view.projection != defish::model::Projection::Latlong || view.hfov_deg.is_some() || view.vfov_deg.is_some() {
        return Err(usage("--stereo writes each eye as a 180° x 180° latlong (VR180): no --projection, --hfov or --vfov"));
    }
    if a.chain.lens_profile.is_some() {
        return Err(usage("--stereo takes its lenses from --calib (a stereo calibration) or --circles"));
    }
    let eye_size = match a.size {
        Some((w, h)) if w % 2 == 0 => Some((w / 2, h)),
        Some((w, h)) => return Err(usage(&format!("--size {w}x{h}: a VR180 frame is two eyes side by side, so its width is even"))),
        None => None,
    };
    let eye_view = ViewChoice { hfov_deg: Some(180.0), vfov_deg: Some(180.0), size: eye_size, ..view };
    let (left, right, metadata, name) = eyes(a, format)?;
    let (w, h) = (left.width(), left.height());
    log.say(|| format!("read {name} ({w}x{h} an eye, {:?})", left.color()));
    let fov = a.chain.fov;
    let (lenses, turn, circles) = match &a.chain.calib[..] {
        [] => {
            let lens = LensChoice::Ideal { kind: a.chain.lens, fov_deg: fov.unwrap_or(180.0) };
            lens.check().map_err(|e| usage(&e.to_string()))?;
            // Given for one frame in its coordinates (the second half's moves left by a half),
            // for two files in each file's, first then second: with --swap-eyes the second is
            // the left eye's. Else detected in each eye's picture.
            let circles = match (a.dual.circles, a.inputs.len()) {
                (Some((first, mut second)), n) => {
                    if n == 1 {
                        second.cx -= f64::from(w);
                    }
                    if a.dual.swap_eyes { (second, first) } else { (first, second) }
                }
                (None, _) => (find_circle(&left, &format!("{name} (left eye)"), log)?, find_circle(&right, &format!("{name} (right eye)"), log)?),
            };
            ((lens.clone(), lens), glam::DMat3::IDENTITY, (Some(circles.0), Some(circles.1)))
        }
        [path] => {
            // K1 is the left camera's, whichever side of the frame its picture is on.
            let s = defish::calib::load_stereo(path)?;
            ((LensChoice::Calibrated { calib: s.left, fov_deg: fov }, LensChoice::Calibrated { calib: s.right, fov_deg: fov }), s.rotation, (None, None))
        }
        _ => return Err(usage("--stereo takes one --calib: the pair's stereo calibration (K1 D1 K2 D2 R T)")),
    };
    let left_map = setup::mapping(&lenses.0, &eye_view, circles.0, w, h)?;
    // Both eyes at the left one's size.
    let right_view = ViewChoice { size: Some((left_map.view.width, left_map.view.height)), ..eye_view };
    let mut right_map = setup::mapping(&lenses.1, &right_view, circles.1, w, h)?;
    right_map.view.rotation = turn * right_map.view.rotation;
    check_size("output", 2 * left_map.view.width, left_map.view.height, MAX_STILL_SIDE)?;
    log.say(|| format!("left eye: {}", left_map.describe()));
    log.say(|| format!("right eye: {}, turned {:?}° to look as the left", right_map.describe(), defish::model::angles(turn).map(|a| (a.to_degrees() * 1000.0).round() / 1000.0)));
    let remapper = open_gpu(cli, log)?;
    let l = still::correct(&remapper, &left, &left_map, sampling)?;
    let r = still::correct(&remapper, &right, &right_map, sampling)?;
    let out = side_by_side(&l, &r);
    still::save_with(&out, &a.output, format, &still::Encoding { metadata, jpeg_quality: a.jpeg_quality, xmp: None })?;
    log.say(|| format!("wrote {} ({}x{}, the two eyes side by side)", a.output.display(), out.width(), out.height()));
    Ok(())
}
