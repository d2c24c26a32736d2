//! The double sphere (kalibr `ds`, Usenko et al. 2018; geometry.md §8): a point projected onto
//! two unit spheres `ξ` apart, then onto a plane through a pinhole moved by `α`.

use glam::{DVec2, DVec3, Vec4};

use super::{ours, resized, Calibrated, Model};

/// A double sphere lens, in the calibration tool's pixels (integer centres).
#[derive(Debug, Clone, PartialEq)]
pub struct DoubleSphere {
    /// ξ.
    pub xi: f64,
    /// α.
    pub alpha: f64,
    /// Focal lengths and principal point (px, integer centres).
    pub fu: f64,
    /// See `fu`.
    pub fv: f64,
    /// See `fu`.
    pub pu: f64,
    /// See `fu`.
    pub pv: f64,
}

impl DoubleSphere {
    /// `w2` of geometry.md §8: the valid region is `Z > -w2 |P|`.
    pub fn w2(&self) -> f64 {
        let (xi, alpha) = (self.xi, self.alpha);
        let w1 = if alpha <= 0.5 { alpha / (1.0 - alpha) } else { (1.0 - alpha) / alpha };
        (w1 + xi) / (2.0 * w1 * xi + xi * xi + 1.0).sqrt()
    }
}

impl Calibrated for DoubleSphere {
    const NAME: &'static str = "double sphere";
    const CODE: u32 = crate::gpu::codes::code(&crate::gpu::codes::LENS, "LENS_DOUBLE_SPHERE");
    const PRINCIPAL_POINT: &'static str = "pu, pv";
    const SHAPE: &'static str = "xi and alpha";

    fn scaled(&self, sx: f64, sy: f64) -> Self {
        Self { fu: sx * self.fu, fv: sy * self.fv, pu: resized(self.pu, sx), pv: resized(self.pv, sy), ..self.clone() }
    }

    fn shifted(&self, dx: f64) -> Self {
        Self { pu: self.pu + dx, ..self.clone() }
    }

    fn project_raw(&self, d: DVec3) -> Option<DVec2> {
        let (x, y, z) = (d.x, -d.y, d.z);
        let d1 = (x * x + y * y + z * z).sqrt();
        if z <= -self.w2() * d1 {
            return None;
        }
        let k = self.xi * d1 + z;
        let d2 = (x * x + y * y + k * k).sqrt();
        let den = self.alpha * d2 + (1.0 - self.alpha) * k;
        Some(DVec2::new(self.fu * x / den + self.pu, self.fv * y / den + self.pv))
    }

    /// The closed form of the paper.
    fn unproject_raw(&self, p: DVec2) -> Option<DVec3> {
        let (xi, alpha) = (self.xi, self.alpha);
        let mx = (p.x - self.pu) / self.fu;
        let my = (p.y - self.pv) / self.fv;
        let r2 = mx * mx + my * my;
        let disc = 1.0 - (2.0 * alpha - 1.0) * r2;
        if alpha > 0.5 && disc < 0.0 {
            return None;
        }
        let mz = (1.0 - alpha * alpha * r2) / (alpha * disc.sqrt() + 1.0 - alpha);
        let k = (mz * xi + (mz * mz + (1.0 - xi * xi) * r2).sqrt()) / (mz * mz + r2);
        Some(DVec3::new(k * mx, -(k * my), k * mz - xi).normalize())
    }

    /// The edge of the valid region.
    fn theta_max(&self) -> f64 {
        (-self.w2()).clamp(-1.0, 1.0).acos()
    }

    fn numbers(&self) -> Vec<f64> {
        vec![self.xi, self.alpha, self.fu, self.fv, self.pu, self.pv]
    }

    fn check(&self) -> Result<(), String> {
        if self.fu <= 0.0 || self.fv <= 0.0 || !(0.0..=1.0).contains(&self.alpha) {
            return Err("the double sphere needs positive focal lengths and alpha in [0, 1]".into());
        }
        Ok(())
    }

    /// `lens` fu, fv, pu, pv (our pixels); `lens2` ξ, α, w2, θmax.
    fn uniforms(&self, theta_max: f32) -> (Vec4, Vec4, [Vec4; 4]) {
        (
            Vec4::new(self.fu as f32, self.fv as f32, ours(self.pu), ours(self.pv)),
            Vec4::new(self.xi as f32, self.alpha as f32, self.w2() as f32, theta_max),
            [Vec4::ZERO; 4],
        )
    }
}

impl From<DoubleSphere> for Model {
    fn from(m: DoubleSphere) -> Self {
        Model::DoubleSphere(m)
    }
}
