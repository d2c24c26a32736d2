//! The extended unified camera model (EUCM, Khomutenko et al. 2016; kalibr `eucm`), and the
//! unified model it extends (UCM, Mei and Rives 2007; kalibr `omni` without distortion), one
//! parameter `ξ`, which is EUCM with `α = ξ / (1 + ξ)`, `β = 1` and the focal lengths divided
//! by `1 + ξ`. A point `P = (X, Y, Z)` of the tool's y-down frame goes to
//! `ρ = √(β (X² + Y²) + Z²)`, `den = α ρ + (1 - α) Z`, `(u, v) = (fu X / den + pu, fv Y / den + pv)`,
//! defined where `Z > -w ρ` (`w = α / (1 - α)` for `α ≤ 0.5`, else `(1 - α) / α`).

use glam::{DVec2, DVec3, Vec4};

use super::{fold, ours, resized, Calibrated, Model};

/// An EUCM (or UCM) lens, in the calibration tool's pixels (integer centres).
#[derive(Debug, Clone, PartialEq)]
pub struct Eucm {
    /// α, in [0, 1].
    pub alpha: f64,
    /// β, positive.
    pub beta: f64,
    /// Focal lengths and principal point (px, integer centres).
    pub fu: f64,
    /// See `fu`.
    pub fv: f64,
    /// See `fu`.
    pub pu: f64,
    /// See `fu`.
    pub pv: f64,
}

impl Eucm {
    /// The unified model (UCM) with mirror parameter `xi` and its focal lengths and principal
    /// point, as this model.
    pub fn unified(xi: f64, fu: f64, fv: f64, pu: f64, pv: f64) -> Self {
        Self { alpha: xi / (1.0 + xi), beta: 1.0, fu: fu / (1.0 + xi), fv: fv / (1.0 + xi), pu, pv }
    }

    /// The valid region's `w`: a direction is imaged where `Z > -w ρ`.
    pub fn w(&self) -> f64 {
        if self.alpha <= 0.5 { self.alpha / (1.0 - self.alpha) } else { (1.0 - self.alpha) / self.alpha }
    }

    /// The image radius (in focal lengths) at polar angle `theta`, where it is defined.
    fn radial(&self, theta: f64) -> f64 {
        let (s, c) = theta.sin_cos();
        let rho = (self.beta * s * s + c * c).sqrt();
        s / (self.alpha * rho + (1.0 - self.alpha) * c)
    }
}

impl Calibrated for Eucm {
    const NAME: &'static str = "extended unified (EUCM)";
    const CODE: u32 = crate::gpu::codes::code(&crate::gpu::codes::LENS, "LENS_EUCM");
    const PRINCIPAL_POINT: &'static str = "pu, pv";
    const SHAPE: &'static str = "alpha and beta";

    fn scaled(&self, sx: f64, sy: f64) -> Self {
        Self { fu: sx * self.fu, fv: sy * self.fv, pu: resized(self.pu, sx), pv: resized(self.pv, sy), ..self.clone() }
    }

    fn shifted(&self, dx: f64) -> Self {
        Self { pu: self.pu + dx, ..self.clone() }
    }

    fn project_raw(&self, d: DVec3) -> Option<DVec2> {
        let (x, y, z) = (d.x, -d.y, d.z);
        let rho = (self.beta * (x * x + y * y) + z * z).sqrt();
        if z <= -self.w() * rho {
            return None;
        }
        let den = self.alpha * rho + (1.0 - self.alpha) * z;
        Some(DVec2::new(self.fu * x / den + self.pu, self.fv * y / den + self.pv))
    }

    /// The closed form: with `m = ((u - pu) / fu, (v - pv) / fv)` and `r² = |m|²`, the point is
    /// `(m, (1 - α² β r²) / (α √(1 - (2α - 1) β r²) + 1 - α))`.
    fn unproject_raw(&self, p: DVec2) -> Option<DVec3> {
        let (alpha, beta) = (self.alpha, self.beta);
        let mx = (p.x - self.pu) / self.fu;
        let my = (p.y - self.pv) / self.fv;
        let r2 = mx * mx + my * my;
        let disc = 1.0 - (2.0 * alpha - 1.0) * beta * r2;
        if disc < 0.0 {
            return None;
        }
        let mz = (1.0 - alpha * alpha * beta * r2) / (alpha * disc.sqrt() + 1.0 - alpha);
        Some(DVec3::new(mx, -my, mz).normalize())
    }

    /// The edge of the valid region (`cos θ = -w ρ(θ)`), or where the image radius stops
    /// growing, whichever comes first.
    fn theta_max(&self) -> f64 {
        let w = self.w();
        let inside = |t: f64| {
            let (s, c) = t.sin_cos();
            c + w * (self.beta * s * s + c * c).sqrt() > 0.0
        };
        let h = 1e-7;
        fold(|t| if inside(t + h) && inside(t - h) { self.radial(t + h) - self.radial(t - h) } else { -1.0 })
    }

    fn numbers(&self) -> Vec<f64> {
        vec![self.alpha, self.beta, self.fu, self.fv, self.pu, self.pv]
    }

    fn check(&self) -> Result<(), String> {
        if self.fu <= 0.0 || self.fv <= 0.0 || !(0.0..=1.0).contains(&self.alpha) || self.beta <= 0.0 {
            return Err("the extended unified model needs positive focal lengths, alpha in [0, 1] and a positive beta".into());
        }
        Ok(())
    }

    /// `lens` fu, fv, pu, pv (our pixels); `lens2` α, β, w, θmax.
    fn uniforms(&self, theta_max: f32) -> (Vec4, Vec4, [Vec4; 4]) {
        (
            Vec4::new(self.fu as f32, self.fv as f32, ours(self.pu), ours(self.pv)),
            Vec4::new(self.alpha as f32, self.beta as f32, self.w() as f32, theta_max),
            [Vec4::ZERO; 4],
        )
    }
}

impl From<Eucm> for Model {
    fn from(m: Eucm) -> Self {
        Model::Eucm(m)
    }
}
