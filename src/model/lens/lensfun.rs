//! lensfun's lens model (geometry.md §8, lensfun's modifier as its 0.3 releases define it): an
//! ideal projection of the lens's `<type>` at its real focal length, then a radial polynomial
//! of its `<distortion>` (PanoTools' `ptlens`, `poly3`, `poly5`), both in lensfun's normalised
//! units, which tie the picture to the calibration's sensor through the two crop factors and
//! aspect ratios.
//!
//! lensfun's pixel centres are integers, its origin the picture's centre `((w - 1) / 2,
//! (h - 1) / 2)` moved by the lens's `<center>`; one normalised unit is `NormUnScale` pixels,
//! `min(w - 1, h - 1) / 2` divided by `c = √(ar_cal² + 1) / √(ar_pic² + 1) · crop_cal / crop_pic`
//! (so that one unit is half the short side of the calibration's sensor, the crop factors
//! being defined by the diagonal); the focal length in units is `f / (21.633 mm / √(ar_cal² + 1)
//! / crop_cal)`. A direction at polar angle θ lies at `ru = F g(θ)` (g the projection), the
//! source at `rd = ru (d + c ru + b ru² + a ru³ + k2 ru⁴)`.

use std::f64::consts::{FRAC_PI_2, PI};

use glam::{DVec2, DVec3, Vec4};

use super::{fold, ours, Calibrated, Model};

/// Half the diagonal of a 36 × 24 mm frame, the crop factors' reference (mm).
const HALF_DIAGONAL_35MM: f64 = 21.633_307_652_783_937;

/// lensfun's projection types (`<type>`): the radius in focal lengths of a direction at polar
/// angle θ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensfunProjection {
    /// `rectilinear` (or no `<type>`): `tan θ`.
    Rectilinear,
    /// `fisheye`, the equidistant projection: `θ`.
    Fisheye,
    /// `equisolid`: `2 sin(θ/2)`.
    Equisolid,
    /// `stereographic`: `2 tan(θ/2)`.
    Stereographic,
    /// `orthographic`: `sin θ`.
    Orthographic,
    /// `fisheye_thoby` (Thoby's fit of the Nikkor 10.5 mm): `1.47 sin(0.713 θ)`.
    Thoby,
}

impl LensfunProjection {
    /// Every projection, in the order of their shader codes (`lens2.z`).
    pub const ALL: [LensfunProjection; 6] = [Self::Rectilinear, Self::Fisheye, Self::Equisolid, Self::Stereographic, Self::Orthographic, Self::Thoby];

    /// lensfun's `<type>` name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rectilinear => "rectilinear",
            Self::Fisheye => "fisheye",
            Self::Equisolid => "equisolid",
            Self::Stereographic => "stereographic",
            Self::Orthographic => "orthographic",
            Self::Thoby => "fisheye_thoby",
        }
    }

    /// The projection of a `<type>` name; `None` for the ones that are no lens's (panoramic,
    /// equirectangular) or unknown.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The radius in focal lengths at polar angle `theta` (below [`Self::limit`]).
    pub fn radius(self, theta: f64) -> f64 {
        match self {
            Self::Rectilinear => theta.tan(),
            Self::Fisheye => theta,
            Self::Equisolid => 2.0 * (theta / 2.0).sin(),
            Self::Stereographic => 2.0 * (theta / 2.0).tan(),
            Self::Orthographic => theta.sin(),
            Self::Thoby => 1.47 * (0.713 * theta).sin(),
        }
    }

    /// The polar angle at radius `g` in focal lengths (the inverse of [`Self::radius`]).
    pub fn theta(self, g: f64) -> f64 {
        match self {
            Self::Rectilinear => g.atan(),
            Self::Fisheye => g,
            Self::Equisolid => 2.0 * (g / 2.0).clamp(-1.0, 1.0).asin(),
            Self::Stereographic => 2.0 * (g / 2.0).atan(),
            Self::Orthographic => g.clamp(-1.0, 1.0).asin(),
            Self::Thoby => (g / 1.47).clamp(-1.0, 1.0).asin() / 0.713,
        }
    }

    /// Where the radius stops increasing: 90° for rectilinear and orthographic, 126° for
    /// Thoby's, 180° for the others.
    pub fn limit(self) -> f64 {
        match self {
            Self::Rectilinear | Self::Orthographic => FRAC_PI_2,
            Self::Thoby => FRAC_PI_2 / 0.713,
            _ => PI,
        }
    }

    fn slope(self, theta: f64) -> f64 {
        match self {
            Self::Rectilinear => 1.0 / (theta.cos() * theta.cos()),
            Self::Fisheye => 1.0,
            Self::Equisolid => (theta / 2.0).cos(),
            Self::Stereographic => 1.0 / ((theta / 2.0).cos() * (theta / 2.0).cos()),
            Self::Orthographic => theta.cos(),
            Self::Thoby => 1.47 * 0.713 * (0.713 * theta).cos(),
        }
    }
}

/// A lens of lensfun's database made for one picture: its projection, its distortion at the
/// focal length the picture was taken at, the calibration's sensor and the picture's.
#[derive(Debug, Clone, PartialEq)]
pub struct Lensfun {
    /// The projection (`<type>`).
    pub projection: LensfunProjection,
    /// The coefficients of `rd / ru` in powers of `ru` (0 to 4), normalised units: `ptlens`
    /// `[1 - a - b - c, c, b, a, 0]`, `poly3` `[1 - k1, 0, k1, 0, 0]`, `poly5`
    /// `[1, 0, k1, 0, k2]`, none `[1, 0, 0, 0, 0]`.
    pub poly: [f64; 5],
    /// The focal length the projection takes, mm (lensfun's: the real focal length where the
    /// database measured one, divided by the polynomial's `poly[0]`; else the nominal one).
    pub focal: f64,
    /// The calibration's crop factor (`<cropfactor>`).
    pub lens_crop: f64,
    /// The calibration's aspect ratio, at least 1 (`<aspect-ratio>`, default 3:2).
    pub aspect: f64,
    /// The lens's centre offset in normalised units (`<center x y>`).
    pub centre: [f64; 2],
    /// The picture's crop factor (its camera's).
    pub crop: f64,
    /// The picture's width and height (px).
    pub size: [f64; 2],
    /// How far right of the picture's own centre its columns lie (a dual frame's back half).
    pub dx: f64,
}

/// The numbers of a [`Lensfun`] lens in the picture's pixels.
struct Frame {
    /// The focal length in normalised units.
    f: f64,
    /// Pixels a normalised unit.
    unit: f64,
    /// The origin (px, integer centres).
    c: DVec2,
}

impl Lensfun {
    fn frame(&self) -> Frame {
        let (w, h) = ((self.size[0] - 1.0).max(1.0), (self.size[1] - 1.0).max(1.0));
        let short = w.min(h);
        let ratio = w.max(h) / short;
        let correction = (self.aspect * self.aspect + 1.0).sqrt() / (ratio * ratio + 1.0).sqrt() * self.lens_crop / self.crop;
        let unit = short * 0.5 / correction;
        let mm_per_unit = HALF_DIAGONAL_35MM / (self.aspect * self.aspect + 1.0).sqrt() / self.lens_crop;
        let c = DVec2::new(w * 0.5 + self.centre[0] * unit + self.dx, h * 0.5 + self.centre[1] * unit);
        Frame { f: self.focal / mm_per_unit, unit, c }
    }

    /// `rd` of `ru` (normalised units).
    fn distorted(&self, ru: f64) -> f64 {
        ru * super::poly(&self.poly, ru)
    }

    /// The slope of `rd` in `ru`.
    fn distorted_slope(&self, ru: f64) -> f64 {
        let p = &self.poly;
        p[0] + ru * (2.0 * p[1] + ru * (3.0 * p[2] + ru * (4.0 * p[3] + ru * 5.0 * p[4])))
    }
}

impl Calibrated for Lensfun {
    const NAME: &'static str = "lensfun";
    const CODE: u32 = crate::gpu::codes::code(&crate::gpu::codes::LENS, "LENS_LENSFUN");
    const PRINCIPAL_POINT: &'static str = "center";
    const SHAPE: &'static str = "the distortion terms";
    const ANY_PICTURE: bool = true;

    fn scaled(&self, sx: f64, sy: f64) -> Self {
        Self { size: [self.size[0] * sx, self.size[1] * sy], dx: self.dx * sx, ..self.clone() }
    }

    fn shifted(&self, dx: f64) -> Self {
        Self { dx: self.dx + dx, ..self.clone() }
    }

    fn project_raw(&self, d: DVec3) -> Option<DVec2> {
        let (x, y, z) = (d.x, -d.y, d.z);
        let n = x.hypot(y);
        let theta = n.atan2(z);
        if theta >= self.projection.limit() {
            return None;
        }
        let fr = self.frame();
        let rd = self.distorted(fr.f * self.projection.radius(theta));
        let a = if n > 0.0 { DVec2::new(x, y) / n } else { DVec2::ZERO };
        Some(fr.c + a * rd * fr.unit)
    }

    /// Newton on `rd`, which increases on `[0, ru(θmax)]`, from `ru = rd`.
    fn unproject_raw(&self, p: DVec2) -> Option<DVec3> {
        let fr = self.frame();
        let v = (p - fr.c) / fr.unit;
        let rd = v.length();
        let top = fr.f * self.projection.radius(self.theta_max());
        let mut ru = rd.min(top);
        for _ in 0..60 {
            let s = self.distorted_slope(ru);
            if s <= 0.0 {
                return None;
            }
            ru = (ru - (self.distorted(ru) - rd) / s).clamp(0.0, top);
        }
        if (self.distorted(ru) - rd).abs() > 1e-10 * rd.max(1.0) {
            return None;
        }
        let theta = self.projection.theta(ru / fr.f);
        let a = if rd > 0.0 { v / rd } else { DVec2::ZERO };
        // (X, Y, Z) = (x, -y, z).
        Some(DVec3::new(theta.sin() * a.x, -theta.sin() * a.y, theta.cos()).normalize())
    }

    /// The first of the projection's limit and the polynomial's fold.
    fn theta_max(&self) -> f64 {
        let f = self.frame().f;
        let limit = self.projection.limit();
        fold(|t| if t >= limit { -1.0 } else { self.distorted_slope(f * self.projection.radius(t)) * self.projection.slope(t) }).min(limit)
    }

    fn numbers(&self) -> Vec<f64> {
        let mut v = self.poly.to_vec();
        v.extend([self.focal, self.lens_crop, self.aspect, self.centre[0], self.centre[1], self.crop, self.size[0], self.size[1], self.dx]);
        v
    }

    fn check(&self) -> Result<(), String> {
        if self.focal <= 0.0 || self.lens_crop <= 0.0 || self.crop <= 0.0 || self.aspect < 1.0 {
            return Err("the focal length and the crop factors must be positive and the aspect ratio at least 1".into());
        }
        if self.poly[0] <= 0.0 {
            return Err("the distortion's terms leave no positive magnification at the centre (1 - a - b - c)".into());
        }
        Ok(())
    }

    /// lensfun's rectilinear target at scale 1: the focal length in pixels, about the origin.
    fn pinhole(&self) -> Option<[f64; 5]> {
        let fr = self.frame();
        let f = fr.f * fr.unit;
        Some([f, f, 0.0, fr.c.x, fr.c.y])
    }

    /// `lens` F (units), pixels a unit, the origin (our pixels); `lens2` θmax, the projection's
    /// code; `coef[0]` the polynomial's terms 0-3, `coef[1].x` its term 4.
    fn uniforms(&self, theta_max: f32) -> (Vec4, Vec4, [Vec4; 4]) {
        let fr = self.frame();
        let projection = LensfunProjection::ALL.iter().position(|p| *p == self.projection).expect("in ALL");
        let p = self.poly.map(|c| c as f32);
        let mut coef = [Vec4::ZERO; 4];
        coef[0] = Vec4::new(p[0], p[1], p[2], p[3]);
        coef[1] = Vec4::new(p[4], 0.0, 0.0, 0.0);
        (Vec4::new(fr.f as f32, fr.unit as f32, ours(fr.c.x), ours(fr.c.y)), Vec4::new(theta_max, projection as f32, 0.0, 0.0), coef)
    }
}

impl From<Lensfun> for Model {
    fn from(m: Lensfun) -> Self {
        Model::Lensfun(m)
    }
}
