//! `defish synth`: synthetic fisheye pictures.

use super::*;

/// The largest canvas `synth` renders (on the CPU, in f64): lavapipe's texture limit.
pub(crate) const SYNTH_MAX_SIDE: u32 = 16384;

pub(crate) fn synth(a: &SynthArgs, log: &Log) -> anyhow::Result<()> {
    let (w, h) = a.canvas;
    if w.max(h) > SYNTH_MAX_SIDE {
        return Err(usage(&format!("--canvas {w}x{h} is beyond synth's {SYNTH_MAX_SIDE} px a side")));
    }
    let circle = a.circle.unwrap_or_else(|| {
        Circle::new(f64::from(w) / 2.0, f64::from(h) / 2.0, f64::from(w.min(h)) / 2.0)
    });
    let format = still::output_format(&a.output)?;
    if a.dual {
        let half = w / 2;
        let r = f64::from(half.min(h)) / 2.0;
        let front = Circle::new(f64::from(half) / 2.0, f64::from(h) / 2.0, r);
        let back = Circle::new(f64::from(half) + f64::from(w - half) / 2.0, f64::from(h) / 2.0, r);
        let [y, p, rr] = a.back_rotation.unwrap_or([0.0; 3]).map(f64::to_radians);
        let surround = glam::DVec3::splat(f64::from(a.surround) / 255.0);
        let mut img = defish::synth::render_dual(w, h, (&front, &back), a.fov, defish::model::rotation(y, p, rr), &defish::synth::scene, surround);
        if let Some(g) = a.back_exposure {
            defish::synth::expose(&mut img, half, g);
        }
        still::save_as(&img.into(), &a.output, format)?;
        log.say(|| format!("wrote {} ({w}x{h}, dual, circles {},{},{}:{},{},{}, fov {}°)", a.output.display(), front.cx, front.cy, r, back.cx, back.cy, r, a.fov));
        return Ok(());
    }
    let scene: &(dyn Fn(glam::DVec3) -> glam::DVec3 + Sync) =
        if a.dark_floor { &defish::synth::dark_floor_scene } else { &defish::synth::scene };
    let surround = glam::DVec3::splat(f64::from(a.surround) / 255.0);
    let mut img = defish::synth::render(w, h, &circle, a.fov, scene, surround);
    if a.vignette > 0.0 {
        defish::synth::vignette(&mut img, &circle, a.vignette);
    }
    if a.noise > 0.0 {
        defish::synth::add_noise(&mut img, a.noise / 255.0, 1);
    }
    still::save_as(&img.into(), &a.output, format)?;
    log.say(|| {
        format!(
            "wrote {} ({w}x{h}, circle {},{},{}, fov {}°)",
            a.output.display(),
            circle.cx,
            circle.cy,
            circle.radius,
            a.fov
        )
    });
    Ok(())
}
