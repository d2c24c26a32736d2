//! `defish detect`, and the detection other commands run when no circle is given.

use super::*;

/// Detects the circle for a command that was not given one, saying what it found under `-v`.
pub(crate) fn find_circle(img: &image::DynamicImage, name: &str, log: &Log) -> anyhow::Result<Circle> {
    let t = Instant::now();
    let d = defish::detect::detect(img).map_err(|e| no_circle(img, name, e))?;
    beside(img, name, &d.circle);
    log.say(|| {
        format!(
            "detected circle ({:.2}, {:.2}) r {:.2}, confidence {:.2}, in {:.1} ms",
            d.circle.cx,
            d.circle.cy,
            d.circle.radius,
            d.confidence,
            t.elapsed().as_secs_f64() * 1e3
        )
    });
    Ok(d.circle)
}

/// What `--match-exposure` found, for `-v`.
pub(crate) fn matched(e: &defish::align::Exposure) -> String {
    format!(
        "exposure matched on {} directions of the overlap: gains {} (mean luma difference {:.2} -> {:.2} levels)",
        e.samples,
        e.gains.describe(),
        e.difference_before,
        e.difference_after
    )
}

/// What `--align` found, for `-v`.
pub(crate) fn aligned(a: &defish::align::Alignment) -> String {
    let [y, p, r] = a.yaw_pitch_roll_deg;
    let [tf, tb] = a.turns_deg;
    let up = a.layers.map_or(String::new(), |l| {
        format!(
            "; up: 15° bands of elevation explain {:.2} of the luma's variance and {:.2} of its texture's about the frame's up, {:.2} and {:.2} a quarter turn from it (the pair turned {:.0}°)",
            l.explained[0], l.textured[0], l.explained[1], l.textured[1], a.up_deg()
        )
    });
    format!(
        "aligned on {} directions of the overlap: --dual-turns {tf:.0},{tb:.0} --back-rotation {y:.3},{p:.3},{r:.3} (luma difference {:.2} -> {:.2} levels rms){up}",
        a.samples, a.rms_before, a.rms_after
    )
}

/// Both circles' detections of dual-fisheye frame `name`, or an error naming the half that has
/// none.
pub(crate) fn detect_both(img: &image::DynamicImage, name: &str) -> anyhow::Result<(defish::detect::Detection, defish::detect::Detection)> {
    defish::detect::detect_dual(img).map_err(|(back, e)| {
        let half = if back { "the right half (back lens)" } else { "the left half (front lens)" };
        anyhow::anyhow!("no image circle found in {half} of {name}: {e}; pass both with --circles CX,CY,R:CX,CY,R")
    })
}

/// Detects both circles of a dual-fisheye frame, saying what it found under `-v`.
pub(crate) fn find_circles(img: &image::DynamicImage, name: &str, log: &Log) -> anyhow::Result<(Circle, Circle)> {
    let (f, b) = detect_both(img, name)?;
    for (which, d) in [("front", &f), ("back", &b)] {
        log.say(|| format!("detected {which} circle ({:.2}, {:.2}) r {:.2}, confidence {:.2}", d.circle.cx, d.circle.cy, d.circle.radius, d.confidence));
    }
    Ok((f.circle, b.circle))
}

/// No circle in `img`: the reason, how to go on, and where the frame holds two circles side by
/// side, that it is a dual-fisheye frame.
pub(crate) fn no_circle(img: &image::DynamicImage, name: &str, e: defish::detect::NoCircle) -> anyhow::Error {
    let two = defish::detect::said_of_two(defish::detect::two_circles(img));
    anyhow::anyhow!("no image circle found in {name}: {e}; pass it with --circle CX,CY,R{two}")
}

/// Warns where the circle found is one of two side by side ([`defish::detect::beside`]).
pub(crate) fn beside(img: &image::DynamicImage, name: &str, c: &Circle) {
    if let Some(other) = defish::detect::beside(img, c) {
        say!(
            "warning: {name} holds a second circle beside the one taken, ({:.2}, {:.2}) r {:.2}: a dual-fisheye frame takes --dual, a stereo pair --stereo",
            other.cx, other.cy, other.radius
        );
    }
}

pub(crate) fn detect(a: &DetectArgs, log: &Log) -> anyhow::Result<()> {
    let overlay_format = a.overlay.as_deref().map(still::output_format).transpose()?;
    if let Some(path) = &a.overlay {
        still::check_not_input(&a.input, path)?;
        check_writable(path)?;
    }
    let input = decode::read(&a.input, Budget::CPU)?;
    let img = input.decode()?;
    log.say(|| format!("read {} ({}x{})", input.name, img.width(), img.height()));
    if a.dual {
        return detect_dual(a, &img, &input.name, overlay_format, log);
    }
    let t = Instant::now();
    let d = defish::detect::detect(&img).map_err(|e| no_circle(&img, &input.name, e))?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    log.say(|| format!("detected in {ms:.1} ms; seed from the tangents {:?}", d.seed));
    beside(&img, &input.name, &d.circle);
    let c = d.circle;
    if a.json {
        let mut obj = detection_json(&d);
        obj["width"] = img.width().into();
        obj["height"] = img.height().into();
        print_out(&format!("{obj}\n"))?;
    } else {
        print_out(&format!(
            "centre ({:.2}, {:.2}) radius {:.2}; {:.0} % of the rim in the frame supports it (within {:.2} px rms), {:.0} % of the circle is in the frame\n{}{}{}use: --circle {:.2},{:.2},{:.2}\n",
            c.cx, c.cy, c.radius, d.confidence * 100.0, d.residual, d.rim_visible * 100.0, ellipse_line(&d), housing_line(&d), doubt_line(&d), c.cx, c.cy, c.radius
        ))?;
    }
    if let (Some(path), Some(format)) = (&a.overlay, overlay_format) {
        let pic = defish::detect::overlay(&img, &d);
        still::save_as(&pic.into(), path, format)?;
        log.say(|| format!("wrote {}", path.display()));
    }
    Ok(())
}

/// A detection as `detect --json` prints it: the circle, how far to trust it (confidence, the
/// rim fit's rms residual in px, how much of the rim is in the frame) and, where the rim is
/// measurably elliptical, the ellipse.
pub(crate) fn detection_json(d: &defish::detect::Detection) -> serde_json::Value {
    let round = |v: f64| (v * 1000.0).round() / 1000.0;
    let mut obj = serde_json::json!({
        "cx": round(d.circle.cx),
        "cy": round(d.circle.cy),
        "radius": round(d.circle.radius),
        "confidence": round(d.confidence),
        "residual": round(d.residual),
        "rim_visible": round(d.rim_visible),
    });
    if let Some(e) = d.ellipse {
        obj["ellipse"] = serde_json::json!({
            "cx": round(e.cx),
            "cy": round(e.cy),
            "major": round(e.major),
            "minor": round(e.minor),
            "angle": round(e.angle_deg),
            "note": "the rim is elliptical (semi-axes in px, major axis in degrees from the x axis towards +y); --circle takes the circle (cx, cy, radius): their mean",
        });
    }
    if let Some(h) = d.housing {
        obj["housing"] = serde_json::json!({
            "cx": round(h.cx),
            "cy": round(h.cy),
            "radius": round(h.radius),
            "note": "a lit housing ring, a halo or a white surround outside the picture's edge; the circle is the edge",
        });
    }
    obj
}

/// The text line for an elliptical rim (empty when it is round).
pub(crate) fn ellipse_line(d: &defish::detect::Detection) -> String {
    d.ellipse.map_or_else(String::new, |e| {
        format!(
            "the rim is {:.2} % elliptical: semi-axes {:.2} and {:.2}, the major at {:.1}° from the x axis; --circle takes the circle\n",
            (e.major / e.minor - 1.0) * 100.0,
            e.major,
            e.minor,
            e.angle_deg
        )
    })
}

/// The least confidence that the text report gives without a word of doubt (the outside bar
/// of a confident circle).
const SURE: f64 = 0.5;

/// The text line that doubts a circle found on weak evidence (empty where it is not weak).
pub(crate) fn doubt_line(d: &defish::detect::Detection) -> String {
    if d.confidence >= SURE {
        return String::new();
    }
    format!(
        "the evidence is weak (confidence {:.2}: under half the rim in the frame supports the circle, or another fits nearly as well): look at it with --overlay before you use it\n",
        d.confidence
    )
}

/// The text line for a housing ring or halo seen outside the circle (empty where none is).
pub(crate) fn housing_line(d: &defish::detect::Detection) -> String {
    d.housing.map_or_else(String::new, |h| {
        format!("a lit housing ring, a halo or a white surround reaches radius {:.2} outside the picture's edge; the circle is the edge\n", h.radius)
    })
}

/// `detect --dual`: both circles of a dual-fisheye frame.
pub(crate) fn detect_dual(a: &DetectArgs, img: &image::DynamicImage, name: &str, overlay_format: Option<image::ImageFormat>, log: &Log) -> anyhow::Result<()> {
    let (f, b) = detect_both(img, name)?;
    let circles = format!(
        "{:.2},{:.2},{:.2}:{:.2},{:.2},{:.2}",
        f.circle.cx, f.circle.cy, f.circle.radius, b.circle.cx, b.circle.cy, b.circle.radius
    );
    if a.json {
        let obj = serde_json::json!({ "front": detection_json(&f), "back": detection_json(&b), "width": img.width(), "height": img.height() });
        print_out(&format!("{obj}\n"))?;
    } else {
        let line = |which: &str, d: &defish::detect::Detection| {
            format!(
                "{which}: centre ({:.2}, {:.2}) radius {:.2}; {:.0} % of the rim in its half supports it\n{}",
                d.circle.cx,
                d.circle.cy,
                d.circle.radius,
                d.confidence * 100.0,
                doubt_line(d)
            )
        };
        print_out(&format!("{}{}use: --dual --circles {circles}\n", line("front (left)", &f), line("back (right)", &b)))?;
    }
    if let (Some(path), Some(format)) = (&a.overlay, overlay_format) {
        let pic = defish::detect::overlay(&defish::detect::overlay(img, &f).into(), &b);
        still::save_as(&pic.into(), path, format)?;
        log.say(|| format!("wrote {}", path.display()));
    }
    Ok(())
}
