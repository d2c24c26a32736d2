//! The overlay: a picture of what the detector found.

use glam::DVec2;
use image::DynamicImage;

use super::Detection;

/// A picture of what the detector found: the input (as 8-bit RGB, dimmed a little) with the
/// fitted circle and its centre in green, the housing ring's (or halo's) outer edge, where one
/// is seen, dashed in orange, the rim points that support it in cyan and the ones rejected in
/// red.
pub fn overlay(img: &DynamicImage, d: &Detection) -> image::RgbImage {
    let mut out = img.to_rgb8();
    for p in out.pixels_mut() {
        p.0 = p.0.map(|v| (u16::from(v) * 3 / 4) as u8);
    }
    let (w, h) = (out.width(), out.height());
    let thick = (f64::from(w.min(h)) / 300.0).max(1.5);
    let mut dot = |p: DVec2, r: f64, c: [u8; 3]| {
        let (x0, x1) = ((p.x - r).floor().max(0.0) as u32, (p.x + r).ceil().min(f64::from(w)) as u32);
        let (y0, y1) = ((p.y - r).floor().max(0.0) as u32, (p.y + r).ceil().min(f64::from(h)) as u32);
        for y in y0..y1 {
            for x in x0..x1 {
                let q = DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
                if (q - p).length() <= r {
                    out.put_pixel(x, y, image::Rgb(c));
                }
            }
        }
    };
    let c = d.circle;
    let centre = DVec2::new(c.cx, c.cy);
    let steps = (c.radius * std::f64::consts::TAU / (thick * 0.5)).ceil() as usize;
    for k in 0..steps {
        let a = k as f64 / steps as f64 * std::f64::consts::TAU;
        dot(centre + DVec2::new(a.cos(), a.sin()) * c.radius, thick / 2.0, [40, 255, 80]);
    }
    if let Some(hc) = d.housing {
        let at = DVec2::new(hc.cx, hc.cy);
        let steps = (hc.radius * std::f64::consts::TAU / (thick * 0.5)).ceil() as usize;
        // Dashes about 12 lines' widths long.
        let dash = ((thick * 12.0) / (thick * 0.5)) as usize;
        for k in (0..steps).filter(|k| (k / dash.max(1)) % 2 == 0) {
            let a = k as f64 / steps as f64 * std::f64::consts::TAU;
            dot(at + DVec2::new(a.cos(), a.sin()) * hc.radius, thick / 2.0, [255, 160, 20]);
        }
    }
    let arm = thick * 8.0;
    let n = (arm * 2.0 / (thick * 0.5)).ceil() as usize;
    for k in 0..=n {
        let t = -arm + 2.0 * arm * k as f64 / n as f64;
        dot(centre + DVec2::new(t, 0.0), thick / 2.0, [40, 255, 80]);
        dot(centre + DVec2::new(0.0, t), thick / 2.0, [40, 255, 80]);
    }
    for &p in &d.inliers {
        dot(p, thick * 0.9, [0, 220, 255]);
    }
    for &p in &d.outliers {
        dot(p, thick * 1.2, [255, 40, 40]);
    }
    out
}
