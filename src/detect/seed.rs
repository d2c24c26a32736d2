//! Step 3, the paper's tangent estimate (eq. 1): the seed circle from the binarised disc's
//! outermost pixels in turned scan frames.

use glam::DVec2;

use super::surround::{Binarised, Coarse};
use super::NoCircle;
use crate::model::Circle;
use super::fit::least_squares3;

/// Step 3: the tangent estimate from the region's outermost pixels in M directions. Returns
/// `None` when fewer than three tangents are unclipped.
fn tangent_estimate(region: &[bool], coarse: &Coarse, rotations: usize) -> Option<Circle> {
    let (w, h) = (coarse.width, coarse.height);
    let f = f64::from(coarse.factor);
    // Each row's outermost pixels hold every extreme the scans can meet (the extremes of a set
    // along any direction lie on its convex hull, and the hull's vertices are among them).
    let mut ends = Vec::new();
    for j in 0..h {
        let row = &region[(j * w) as usize..((j + 1) * w) as usize];
        if let (Some(a), Some(b)) = (row.iter().position(|&m| m), row.iter().rposition(|&m| m)) {
            ends.push((a as u32, j));
            if b != a {
                ends.push((b as u32, j));
            }
        }
    }
    if ends.is_empty() {
        return None;
    }
    // Full-resolution extent of the frame, to tell a real tangent from the frame's edge.
    let on_frame = |i: u32, j: u32| i == 0 || j == 0 || i + 1 == w || j + 1 == h;
    let mut rows: Vec<[f64; 3]> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    // Rotation m turns the scan frame by m·90°/M; its x' and y' scans are two directions.
    for k in 0..2 * rotations {
        let (m, quarter) = (k / 2, k % 2);
        let th = (m as f64 / rotations as f64 + quarter as f64) * std::f64::consts::FRAC_PI_2;
        let n = DVec2::new(th.cos(), th.sin());
        let (mut hi, mut lo) = ((f64::MIN, (0, 0)), (f64::MAX, (0, 0)));
        for &(i, j) in &ends {
            let p = (DVec2::new(f64::from(i), f64::from(j)) + 0.5) * f;
            let t = n.dot(p);
            if t > hi.0 {
                hi = (t, (i, j));
            }
            if t < lo.0 {
                lo = (t, (i, j));
            }
        }
        // A tangent touches the disc at the outer edge of its outermost pixel, half a pixel
        // beyond that pixel's centre (for θ = 0 this is geometry.md §5's x2 + 1 and x1).
        hi.0 += 0.5 * f;
        lo.0 -= 0.5 * f;
        if !on_frame(hi.1 .0, hi.1 .1) {
            rows.push([n.x, n.y, 1.0]);
            rhs.push(hi.0);
        }
        if !on_frame(lo.1 .0, lo.1 .1) {
            rows.push([n.x, n.y, -1.0]);
            rhs.push(lo.0);
        }
    }
    let x = least_squares3(&rows, &rhs)?;
    (x[2] > 0.0).then(|| Circle::new(x[0], x[1], x[2]))
}

pub(super) fn seed_of(b: &Binarised, rotations: usize) -> Result<Circle, NoCircle> {
    tangent_estimate(&b.region, &b.coarse, rotations)
        .ok_or_else(|| {
            NoCircle::NoRim(
                "the bright region reaches the frame's edges on too many sides to have tangents inside it, as a full-frame picture does (a full-frame fisheye has no circle: name its lens with --lens-profile or --calib)"
                    .into(),
            )
        })
}
