//! OCamCalib (Scaramuzza; geometry.md §8): the image radius a polynomial `invpol` of the
//! elevation, the elevation from the radius by `ss`, and affine terms for the sensor.

use std::f64::consts::PI;

use glam::{DVec2, DVec3, Vec4};

use super::{fold, ours, poly, resized, Calibrated, Model};

/// The most `invpol` terms the uniform block holds.
pub const MAX_INVPOL: usize = 16;

/// An OCamCalib lens: polynomials, centre (row, column) and affine terms.
#[derive(Debug, Clone, PartialEq)]
pub struct Ocam {
    /// `ss`: the direct polynomial (cam2world), ascending.
    pub ss: Vec<f64>,
    /// `invpol`: the inverse polynomial (world2cam), ascending.
    pub invpol: Vec<f64>,
    /// Centre row.
    pub xc: f64,
    /// Centre column.
    pub yc: f64,
    /// Affine terms.
    pub c: f64,
    /// See `c`.
    pub d: f64,
    /// See `c`.
    pub e: f64,
}

impl Calibrated for Ocam {
    const NAME: &'static str = "OCamCalib";
    const CODE: u32 = crate::gpu::codes::code(&crate::gpu::codes::LENS, "LENS_OCAM");
    const PRINCIPAL_POINT: &'static str = "the centre xc, yc";
    const SHAPE: &'static str = "the inverse polynomial invpol";

    /// The radius in columns' pixels: `rho' = sx rho`, `ss'(rho') = sx ss(rho' / sx)` keeps the
    /// direction (it is defined up to scale); a row is then `sy / sx` of the affine terms' row
    /// (`row = c X + d Y + xc`, `col = e X + Y + yc`).
    fn scaled(&self, sx: f64, sy: f64) -> Self {
        Self {
            ss: self.ss.iter().enumerate().map(|(i, a)| a * sx.powi(1 - i as i32)).collect(),
            invpol: self.invpol.iter().map(|a| a * sx).collect(),
            xc: resized(self.xc, sy),
            yc: resized(self.yc, sx),
            c: self.c * sy / sx,
            d: self.d * sy / sx,
            e: self.e,
        }
    }

    /// OCamCalib's `yc` is the column.
    fn shifted(&self, dx: f64) -> Self {
        Self { yc: self.yc + dx, ..self.clone() }
    }

    fn project_raw(&self, d: DVec3) -> Option<DVec2> {
        let (x, y, z) = (-d.y, d.x, -d.z);
        let n = x.hypot(y);
        if n == 0.0 {
            return Some(DVec2::new(self.yc, self.xc));
        }
        let rho = poly(&self.invpol, (z / n).atan());
        let (xp, yp) = (x * rho / n, y * rho / n);
        let row = self.c * xp + self.d * yp + self.xc;
        let col = self.e * xp + yp + self.yc;
        Some(DVec2::new(col, row))
    }

    /// The affine terms undone, then `z` from `ss` of the radius.
    fn unproject_raw(&self, p: DVec2) -> Option<DVec3> {
        let (row, col) = (p.y - self.xc, p.x - self.yc);
        let det = self.c - self.d * self.e;
        let xp = (row - self.d * col) / det;
        let yp = (-self.e * row + self.c * col) / det;
        let z = poly(&self.ss, xp.hypot(yp));
        // OCam frame (X, Y, Z) = (xp, yp, z) = (-y, x, -z).
        Some(DVec3::new(yp, -xp, -z).normalize())
    }

    /// Where `rho` stops increasing with the polar angle (its elevation is `θ - π/2`).
    fn theta_max(&self) -> f64 {
        let slope: Vec<f64> = self.invpol.iter().enumerate().skip(1).map(|(i, a)| i as f64 * a).collect();
        fold(|t| poly(&slope, t - PI / 2.0))
    }

    fn numbers(&self) -> Vec<f64> {
        self.ss.iter().chain(&self.invpol).copied().chain([self.xc, self.yc, self.c, self.d, self.e]).collect()
    }

    fn check(&self) -> Result<(), String> {
        if (self.c - self.d * self.e).abs() < 1e-12 {
            return Err("the affine terms c, d, e are singular".into());
        }
        Ok(())
    }

    /// `lens` column, row (our pixels), c, d; `lens2` e, θmax, the number of terms;
    /// `coef` invpol (up to [`MAX_INVPOL`] terms).
    fn uniforms(&self, theta_max: f32) -> (Vec4, Vec4, [Vec4; 4]) {
        let mut coef = [Vec4::ZERO; 4];
        for (i, a) in self.invpol.iter().take(MAX_INVPOL).enumerate() {
            coef[i / 4][i % 4] = *a as f32;
        }
        (
            Vec4::new(ours(self.yc), ours(self.xc), self.c as f32, self.d as f32),
            Vec4::new(self.e as f32, theta_max, self.invpol.len().min(MAX_INVPOL) as f32, 0.0),
            coef,
        )
    }
}

impl From<Ocam> for Model {
    fn from(m: Ocam) -> Self {
        Model::Ocam(m)
    }
}
