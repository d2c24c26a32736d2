//! The paper's own geometry (Yang & Cheng; geometry.md §2-§3) in f64: the image circle, the
//! fisheye model of equations 2-4 and the latitude-longitude output of equation 5, written the
//! way the paper writes them, not the way the shader computes them.
//!
//! Coordinates follow geometry.md §1: continuous image coordinates with the origin at the top-left
//! corner, `x` right, `y` down, pixel `(i, j)` centred at `(i + 0.5, j + 0.5)`.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

/// The image circle of a fisheye photograph, in geometry.md §1 coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre, x (column direction).
    pub cx: f64,
    /// Centre, y (row direction, down).
    pub cy: f64,
    /// Radius in pixels: the rim of the picture is at normalised radius `r = 1`.
    pub radius: f64,
}

impl Circle {
    /// A circle with centre `(cx, cy)` and radius `radius`.
    pub fn new(cx: f64, cy: f64, radius: f64) -> Self {
        Self { cx, cy, radius }
    }

    /// Whether any part of the disc lies inside a `width × height` image.
    pub fn meets_image(&self, width: u32, height: u32) -> bool {
        let nx = self.cx.clamp(0.0, f64::from(width));
        let ny = self.cy.clamp(0.0, f64::from(height));
        (nx - self.cx).hypot(ny - self.cy) < self.radius
    }
}

/// Normalised polar position of a fisheye point: eq. 2, with `phi` in the paper's branch form.
///
/// Returns `(r, phi)` with `r = 1` on the rim and `phi` in `(-pi, pi]`, measured from `+x`
/// towards `+y` (up).
pub fn fisheye_polar(circle: &Circle, p: DVec2) -> (f64, f64) {
    let u = (p.x - circle.cx) / circle.radius;
    let v = (circle.cy - p.y) / circle.radius;
    let r = (u * u + v * v).sqrt();
    (r, phi_branch_form(u, v, r))
}

/// The paper's eq. 2 for the polar angle: `arcsin(v / r)` on the right half, `pi - arcsin(v / r)`
/// on the left half (written here with the lower-left quadrant taken into `(-pi, -pi/2)` so that
/// the range matches `atan2`).
pub fn phi_branch_form(u: f64, v: f64, r: f64) -> f64 {
    if r == 0.0 {
        return 0.0;
    }
    let s = (v / r).clamp(-1.0, 1.0).asin();
    if u >= 0.0 {
        s
    } else if v >= 0.0 {
        PI - s
    } else {
        -PI - s
    }
}

/// Forward model, eqs. 2–4: a fisheye point to its unit direction in the camera frame
/// (`+x` right, `+y` up, `+z` along the optical axis). `fov` is the lens field of view in radians.
pub fn fisheye_to_direction(circle: &Circle, fov: f64, p: DVec2) -> DVec3 {
    let (r, phi) = fisheye_polar(circle, p);
    let theta = r * fov / 2.0; // eq. 3, equidistant lens
    DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()) // eq. 4
}

/// Inverse of [`fisheye_to_direction`]: the fisheye point a direction is imaged at, and its
/// normalised radius `r` (the point is inside the picture only where `r <= 1`).
pub fn direction_to_fisheye(circle: &Circle, fov: f64, d: DVec3) -> (DVec2, f64) {
    let d = d.normalize();
    let theta = d.z.clamp(-1.0, 1.0).acos();
    let phi = d.y.atan2(d.x);
    let r = 2.0 * theta / fov;
    let p = DVec2::new(
        circle.cx + circle.radius * r * phi.cos(),
        circle.cy - circle.radius * r * phi.sin(),
    );
    (p, r)
}

/// A latitude-longitude output image (geometry.md §3): `width × height` pixels spanning `lon_span`
/// radians of longitude and `pi` of colatitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatLong {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Horizontal span in radians, `min(fov, 2 pi)`.
    pub lon_span: f64,
}

impl LatLong {
    /// Output position (continuous coordinates) to direction: the inverse of eq. 5.
    pub fn direction(&self, p: DVec2) -> DVec3 {
        let lambda = (p.x / f64::from(self.width) - 0.5) * self.lon_span;
        let colat = p.y / f64::from(self.height) * PI;
        DVec3::new(
            colat.sin() * lambda.sin(),
            colat.cos(),
            colat.sin() * lambda.cos(),
        )
    }

    /// Direction to output position, eq. 5 forward, with the longitude measured from the optical
    /// axis (the paper's `Φ' - pi/2`, see geometry.md §3).
    pub fn position(&self, d: DVec3) -> DVec2 {
        let d = d.normalize();
        let lambda = d.x.atan2(d.z);
        let colat = d.y.clamp(-1.0, 1.0).acos();
        DVec2::new(
            (lambda / self.lon_span + 0.5) * f64::from(self.width),
            colat / PI * f64::from(self.height),
        )
    }
}
