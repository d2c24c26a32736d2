//! Circles and ellipses fitted to rim points: least squares on the geometric distance, the
//! points' ellipse where they show one, and how much of a circle a frame holds.

use glam::DVec2;

use super::Ellipse;
use crate::model::Circle;
use crate::lsq::least_squares;

/// Least-squares circle (algebraic fit, then Gauss-Newton on the geometric distance).
pub(super) fn fit_circle(points: &[DVec2], start: Circle) -> Circle {
    let mut c = start;
    for _ in 0..10 {
        let centre = DVec2::new(c.cx, c.cy);
        let mut rows = Vec::with_capacity(points.len());
        let mut rhs = Vec::with_capacity(points.len());
        for &p in points {
            let d = p - centre;
            let len = d.length().max(1e-9);
            // residual r = |p - c| - R; Jacobian (-dx/len, -dy/len, -1)
            rows.push([-d.x / len, -d.y / len, -1.0]);
            rhs.push(-(len - c.radius));
        }
        let Some(step) = least_squares3(&rows, &rhs) else { break };
        c = Circle::new(c.cx + step[0], c.cy + step[1], c.radius + step[2]);
        if step.iter().map(|s| s.abs()).fold(0.0, f64::max) < 1e-6 {
            break;
        }
    }
    c
}

pub(super) fn residual(c: &Circle, p: DVec2) -> f64 {
    ((p - DVec2::new(c.cx, c.cy)).length() - c.radius).abs()
}

/// The rim as an ellipse, where the supporting points show one. Close to a circle an ellipse's
/// distance from the circle's centre is `r(φ) ≈ R + dx·cos φ + dy·sin φ + m·cos 2(φ - θ)`
/// (the first harmonic moves the centre; the second is the ellipse, semi-axes `R ± m`, the
/// major one at θ; the terms left out are of order m²/R, thousandths of a pixel at 0.5 %),
/// which is linear in its five unknowns. The ellipse is reported when `m` is at least five of
/// its standard errors, at least the points' scatter about the ellipse, and 0.05 % of R: a
/// difference the points measure, not the noise of a soft or flared rim. The points must go
/// round at least half the circle (in 10° sectors), and `m` be under 5 % of R: on a shorter arc
/// the second harmonic and the centre's shift are not told apart, and the model holds only
/// close to a circle.
pub(super) fn ellipse_of(points: &[DVec2], c: &Circle) -> Option<Ellipse> {
    if points.len() < 20 {
        return None;
    }
    let centre = DVec2::new(c.cx, c.cy);
    let mut sectors = [false; 36];
    for &p in points {
        let d = p - centre;
        sectors[((d.y.atan2(d.x).to_degrees() + 180.0) / 10.0) as usize % 36] = true;
    }
    if sectors.iter().filter(|&&s| s).count() < 18 {
        return None;
    }
    let (rows, rhs): (Vec<[f64; 5]>, Vec<f64>) = points
        .iter()
        .map(|&p| {
            let d = p - centre;
            let phi = d.y.atan2(d.x);
            ([1.0, phi.cos(), phi.sin(), (2.0 * phi).cos(), (2.0 * phi).sin()], d.length())
        })
        .unzip();
    let (x, cov) = least_squares(&rows, &rhs)?;
    let rms = (rows
        .iter()
        .zip(&rhs)
        .map(|(r, y)| (y - r.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>()).powi(2))
        .sum::<f64>()
        / (points.len() - 5) as f64)
        .sqrt();
    let m = x[3].hypot(x[4]);
    let sigma_m = rms * ((cov[3][3] + cov[4][4]) / 2.0).sqrt();
    if m < 5.0 * sigma_m || m < rms || 2.0 * m < 0.0005 * x[0] || m > 0.05 * x[0] {
        return None;
    }
    let angle = (x[4].atan2(x[3]) / 2.0).to_degrees().rem_euclid(180.0);
    Some(Ellipse { cx: c.cx + x[1], cy: c.cy + x[2], major: x[0] + m, minor: x[0] - m, angle_deg: angle })
}

/// The fraction of a circle's circumference inside a `w × h` frame.
pub(super) fn visible_fraction(c: &Circle, w: u32, h: u32) -> f64 {
    let n = 720;
    let inside = (0..n)
        .filter(|&k| {
            let a = k as f64 / n as f64 * std::f64::consts::TAU;
            let p = DVec2::new(c.cx + c.radius * a.cos(), c.cy + c.radius * a.sin());
            p.x >= 0.0 && p.y >= 0.0 && p.x <= f64::from(w) && p.y <= f64::from(h)
        })
        .count();
    inside as f64 / n as f64
}

/// Least squares for three unknowns; `None` when singular.
pub(super) fn least_squares3(rows: &[[f64; 3]], rhs: &[f64]) -> Option<[f64; 3]> {
    if rows.len() < 3 {
        return None;
    }
    least_squares(rows, rhs).map(|(x, _)| x)
}
