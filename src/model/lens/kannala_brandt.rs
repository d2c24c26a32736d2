//! Kannala-Brandt (OpenCV `cv::fisheye`, kalibr `pinhole` + `equidistant`; geometry.md §8):
//! the image radius an odd polynomial of the polar angle, `θd = θ (1 + k1 θ² + … + k4 θ⁸)`.

use glam::{DVec2, DVec3, Vec4};

use super::{fold, ours, resized, Calibrated, Model};

/// A Kannala-Brandt lens, in the calibration tool's pixels (integer centres).
#[derive(Debug, Clone, PartialEq)]
pub struct KannalaBrandt {
    /// Focal lengths (px).
    pub fx: f64,
    /// Focal lengths (px).
    pub fy: f64,
    /// `K[0][1]`.
    pub skew: f64,
    /// Principal point (px, integer centres).
    pub cx: f64,
    /// Principal point (px, integer centres).
    pub cy: f64,
    /// k1..k4.
    pub k: [f64; 4],
}

impl KannalaBrandt {
    fn radial(&self, theta: f64) -> f64 {
        let (k, t2) = (&self.k, theta * theta);
        theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))))
    }

    fn radial_slope(&self, theta: f64) -> f64 {
        let (k, t2) = (&self.k, theta * theta);
        1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])))
    }
}

impl Calibrated for KannalaBrandt {
    const NAME: &'static str = "Kannala-Brandt";
    const CODE: u32 = crate::gpu::codes::code(&crate::gpu::codes::LENS, "LENS_KANNALA_BRANDT");
    const PRINCIPAL_POINT: &'static str = "cx, cy";
    const SHAPE: &'static str = "the distortion coefficients k1..k4";

    fn scaled(&self, sx: f64, sy: f64) -> Self {
        Self { fx: sx * self.fx, fy: sy * self.fy, skew: sx * self.skew, cx: resized(self.cx, sx), cy: resized(self.cy, sy), k: self.k }
    }

    fn shifted(&self, dx: f64) -> Self {
        Self { cx: self.cx + dx, ..self.clone() }
    }

    fn project_raw(&self, d: DVec3) -> Option<DVec2> {
        let (x, y, z) = (d.x, -d.y, d.z);
        let n = x.hypot(y);
        let td = self.radial(n.atan2(z));
        let (ax, ay) = if n > 0.0 { (x / n, y / n) } else { (0.0, 0.0) };
        let (xd, yd) = (td * ax, td * ay);
        Some(DVec2::new(self.fx * xd + self.skew * yd + self.cx, self.fy * yd + self.cy))
    }

    /// Newton on `θd`, which increases on `[0, θmax]`, from `θ = θd`.
    fn unproject_raw(&self, p: DVec2) -> Option<DVec3> {
        let yd = (p.y - self.cy) / self.fy;
        let xd = (p.x - self.cx - self.skew * yd) / self.fx;
        let td = xd.hypot(yd);
        let tmax = self.theta_max();
        let mut t = td.min(tmax);
        for _ in 0..50 {
            let f = self.radial(t) - td;
            let df = (self.radial(t + 1e-7) - self.radial(t - 1e-7)) / 2e-7;
            if df <= 0.0 {
                return None;
            }
            t = (t - f / df).clamp(0.0, tmax);
        }
        if (self.radial(t) - td).abs() > 1e-9 * td.max(1.0) {
            return None;
        }
        let (ax, ay) = if td > 0.0 { (xd / td, yd / td) } else { (0.0, 0.0) };
        // (X, Y, Z) = (x, -y, z).
        Some(DVec3::new(t.sin() * ax, -t.sin() * ay, t.cos()).normalize())
    }

    fn theta_max(&self) -> f64 {
        fold(|t| self.radial_slope(t))
    }

    fn numbers(&self) -> Vec<f64> {
        [self.fx, self.fy, self.skew, self.cx, self.cy].into_iter().chain(self.k).collect()
    }

    fn check(&self) -> Result<(), String> {
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err("the focal lengths must be positive".into());
        }
        Ok(())
    }

    /// The camera matrix: OpenCV's `initUndistortRectifyMap(K, D, I, K)` keeps it.
    fn pinhole(&self) -> Option<[f64; 5]> {
        Some([self.fx, self.fy, self.skew, self.cx, self.cy])
    }

    /// `lens` fx, fy, cx, cy (our pixels); `lens2` skew, θmax; `coef[0]` k1..k4.
    fn uniforms(&self, theta_max: f32) -> (Vec4, Vec4, [Vec4; 4]) {
        let mut coef = [Vec4::ZERO; 4];
        coef[0] = Vec4::new(self.k[0] as f32, self.k[1] as f32, self.k[2] as f32, self.k[3] as f32);
        (Vec4::new(self.fx as f32, self.fy as f32, ours(self.cx), ours(self.cy)), Vec4::new(self.skew as f32, theta_max, 0.0, 0.0), coef)
    }
}

impl From<KannalaBrandt> for Model {
    fn from(m: KannalaBrandt) -> Self {
        Model::KannalaBrandt(m)
    }
}
