//! Lens models in f64 (geometry.md §7-§8): where a direction of the camera frame is imaged in the
//! source picture, and back. The ideal lenses are given by their image circle and field of
//! view; calibrated ones by the intrinsics of a calibration file (see [`crate::calib`]).
//!
//! Frames: our camera frame has `+x` right, `+y` up, `+z` along the optical axis. The
//! calibration tools' frames have `y` down: `(X, Y, Z) = (x, -y, z)` (OpenCV, kalibr), and
//! OCamCalib's is `(X, Y, Z) = (-y, x, -z)`. Their pixel centres sit at integers; ours at
//! `+ 0.5`. Every function here takes and returns our coordinates.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

use crate::model::Circle;

/// The ideal lens models of geometry.md §7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Ideal {
    /// `r = theta / (α/2)`: the paper's model.
    Equidistant,
    /// `r = sin(theta/2) / sin(α/4)`.
    Equisolid,
    /// `r = tan(theta/2) / tan(α/4)`.
    Stereographic,
    /// `r = sin(theta) / sin(α/2)`.
    Orthographic,
}

impl Ideal {
    /// Every ideal model.
    pub const ALL: [Ideal; 4] = [Ideal::Equidistant, Ideal::Equisolid, Ideal::Stereographic, Ideal::Orthographic];

    /// The `--lens` name.
    pub fn name(self) -> &'static str {
        match self {
            Ideal::Equidistant => "equidistant",
            Ideal::Equisolid => "equisolid",
            Ideal::Stereographic => "stereographic",
            Ideal::Orthographic => "orthographic",
        }
    }

    /// Whether field of view `fov` (radians) is allowed: (0, 360°], (0, 360°) for stereographic,
    /// (0, 180°] for orthographic.
    pub fn allows(self, fov: f64) -> bool {
        let max = match self {
            Ideal::Orthographic => PI,
            _ => 2.0 * PI,
        };
        fov > 0.0 && (fov < max || (fov == max && self != Ideal::Stereographic))
    }

    /// The normalised radius (1 on the rim) of polar angle `theta` for field of view `fov`.
    pub fn radius(self, theta: f64, fov: f64) -> f64 {
        match self {
            Ideal::Equidistant => theta / (fov / 2.0),
            Ideal::Equisolid => (theta / 2.0).sin() / (fov / 4.0).sin(),
            Ideal::Stereographic => (theta / 2.0).tan() / (fov / 4.0).tan(),
            Ideal::Orthographic => theta.sin() / (fov / 2.0).sin(),
        }
    }

    /// The polar angle of normalised radius `r` (the inverse of [`Ideal::radius`]).
    pub fn theta(self, r: f64, fov: f64) -> f64 {
        match self {
            Ideal::Equidistant => r * fov / 2.0,
            Ideal::Equisolid => 2.0 * (r * (fov / 4.0).sin()).clamp(-1.0, 1.0).asin(),
            Ideal::Stereographic => 2.0 * (r * (fov / 4.0).tan()).atan(),
            Ideal::Orthographic => (r * (fov / 2.0).sin()).clamp(-1.0, 1.0).asin(),
        }
    }
}

mod digital;
mod double_sphere;
mod eucm;
mod kannala_brandt;
mod lensfun;
mod ocam;

pub use digital::{Digital, Stretch};
pub use double_sphere::DoubleSphere;
pub use eucm::Eucm;
pub use kannala_brandt::KannalaBrandt;
pub use lensfun::{Lensfun, LensfunProjection};
pub use ocam::{Ocam, MAX_INVPOL};

/// One calibrated lens model, a unit of its own (one file in this folder): its f64 model in the
/// calibration tool's frame and pixels, what messages call it and its fields, its checks, and
/// its numbers for the GPU's uniform block (its WGSL function is `shaders/lens.wgsl`'s case of
/// its code). A new model implements this and `From` itself into [`Model`], gets a variant in
/// [`Model`] and a line in [`each_model!`] (its registration), a name in `gpu::codes::LENS` and
/// its WGSL function.
pub trait Calibrated: Clone + PartialEq + std::fmt::Debug {
    /// The model's name for messages and `-v`.
    const NAME: &'static str;
    /// Its shader code (a name of `gpu::codes::LENS`, looked up when this compiles).
    const CODE: u32;
    /// The calibration's names of its principal point's fields, for messages.
    const PRINCIPAL_POINT: &'static str;
    /// The fields that shape its radial function, for the message of a model that images no
    /// field of view.
    const SHAPE: &'static str;
    /// The same lens for a picture `sx` times the calibrated width and `sy` times its height
    /// (a picture resized from the calibrated one): pixel lengths scale along their axis, and a
    /// position scales about the picture's corner in our coordinates (`u' + 0.5 = sx (u + 0.5)`,
    /// `v' + 0.5 = sy (v + 0.5)`), so every direction lands where the resize moved its pixel.
    fn scaled(&self, sx: f64, sy: f64) -> Self;
    /// The same lens in a picture whose columns are `dx` further right (a dual frame's back
    /// half, calibrated on its own): the principal point moves, nothing else.
    fn shifted(&self, dx: f64) -> Self;
    /// The calibration tool's pixel `(u, v)` of direction `d` (any length, our frame), or `None`
    /// where the model has no image of it.
    fn project_raw(&self, d: DVec3) -> Option<DVec2>;
    /// The direction (unit, our frame) of the calibration tool's pixel `(u, v)`.
    fn unproject_raw(&self, p: DVec2) -> Option<DVec3>;
    /// The largest usable polar angle: where the image radius stops increasing (the fold of a
    /// fitted polynomial) or the model's valid region ends, and never past pi.
    fn theta_max(&self) -> f64;
    /// Every number of the model, for the checks that they are finite and fit in f32.
    fn numbers(&self) -> Vec<f64>;
    /// The model's own constraints (positive focal lengths, ranges), as a message.
    fn check(&self) -> Result<(), String>;
    /// Its part of the uniform block: `lens`, `lens2` and `coef` (positions in our pixels).
    fn uniforms(&self, theta_max: f32) -> (glam::Vec4, glam::Vec4, [glam::Vec4; 4]);
    /// Whether the model is normalised to the picture it is made for (lensfun's), so that
    /// [`Calibrated::scaled`] to a picture of any size and aspect ratio is that picture's lens.
    const ANY_PICTURE: bool = false;
    /// A pinhole camera matrix of its own, where it has one (a perspective view without
    /// `--hfov` keeps it): fx, fy, skew and the principal point in the tool's pixels.
    fn pinhole(&self) -> Option<[f64; 5]> {
        None
    }
}

/// A calibrated lens model, in the calibration tool's own frame and pixel convention: one
/// variant a unit.
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// OpenCV `cv::fisheye` and kalibr `pinhole` + `equidistant`.
    KannalaBrandt(KannalaBrandt),
    /// kalibr `ds`.
    DoubleSphere(DoubleSphere),
    /// OCamCalib.
    Ocam(Ocam),
    /// kalibr `eucm`, and `omni` (the unified model) as its special case.
    Eucm(Eucm),
    /// lensfun's database: a projection type and a PanoTools polynomial.
    Lensfun(Lensfun),
    /// Kannala-Brandt seen through a camera's digital lens (GoPro SuperView, HyperView).
    Digital(Digital),
}

/// `$body` with `$m` bound to the model of whichever variant `$model` is, and `$T` to its type.
#[macro_export]
macro_rules! each_model {
    ($model:expr, $m:ident : $T:ident => $body:expr) => {
        match $model {
            $crate::model::lens::Model::KannalaBrandt($m) => { type $T = $crate::model::lens::KannalaBrandt; $body }
            $crate::model::lens::Model::DoubleSphere($m) => { type $T = $crate::model::lens::DoubleSphere; $body }
            $crate::model::lens::Model::Ocam($m) => { type $T = $crate::model::lens::Ocam; $body }
            $crate::model::lens::Model::Eucm($m) => { type $T = $crate::model::lens::Eucm; $body }
            $crate::model::lens::Model::Lensfun($m) => { type $T = $crate::model::lens::Lensfun; $body }
            $crate::model::lens::Model::Digital($m) => { type $T = $crate::model::lens::Digital; $body }
        }
    };
}
pub use each_model;

impl Model {
    /// The model name for messages and `-v`.
    pub fn name(&self) -> &'static str {
        each_model!(self, _m: T => T::NAME)
    }

    /// The shader's code of the model.
    pub fn code(&self) -> u32 {
        each_model!(self, _m: T => T::CODE)
    }

    /// The calibration's names of its principal point's fields, for messages.
    pub fn principal_point_fields(&self) -> &'static str {
        each_model!(self, _m: T => T::PRINCIPAL_POINT)
    }

    /// The fields that shape the model's radial function, for messages.
    pub fn shape_fields(&self) -> &'static str {
        each_model!(self, _m: T => T::SHAPE)
    }

    /// See [`Calibrated::ANY_PICTURE`].
    pub fn any_picture(&self) -> bool {
        each_model!(self, _m: T => T::ANY_PICTURE)
    }

    /// See [`Calibrated::scaled`].
    pub fn scaled(&self, sx: f64, sy: f64) -> Model {
        each_model!(self, m: _T => m.scaled(sx, sy).into())
    }

    /// See [`Calibrated::shifted`].
    pub fn shifted(&self, dx: f64) -> Model {
        each_model!(self, m: _T => m.shifted(dx).into())
    }

    /// The polar angle from the optical axis of a direction in our frame.
    fn theta(d: DVec3) -> f64 {
        d.truncate().length().atan2(d.z)
    }

    /// See [`Calibrated::project_raw`].
    pub fn project_raw(&self, d: DVec3) -> Option<DVec2> {
        each_model!(self, m: _T => m.project_raw(d))
    }

    /// See [`Calibrated::theta_max`].
    pub fn theta_max(&self) -> f64 {
        each_model!(self, m: _T => m.theta_max())
    }

    /// See [`Calibrated::unproject_raw`].
    pub fn unproject_raw(&self, p: DVec2) -> Option<DVec3> {
        each_model!(self, m: _T => m.unproject_raw(p))
    }

    /// See [`Calibrated::numbers`].
    pub fn numbers(&self) -> Vec<f64> {
        each_model!(self, m: _T => m.numbers())
    }

    /// See [`Calibrated::check`].
    pub fn check(&self) -> Result<(), String> {
        each_model!(self, m: _T => m.check())
    }

    /// See [`Calibrated::pinhole`].
    pub fn pinhole(&self) -> Option<[f64; 5]> {
        each_model!(self, m: _T => m.pinhole())
    }

    /// See [`Calibrated::uniforms`].
    pub fn uniforms(&self, theta_max: f32) -> (glam::Vec4, glam::Vec4, [glam::Vec4; 4]) {
        each_model!(self, m: _T => m.uniforms(theta_max))
    }
}

/// A calibration tool's pixel position `u` (integer centres) in a picture resized by `s`: it
/// scales about the picture's corner in our coordinates, `u' + 0.5 = s (u + 0.5)`.
pub(crate) fn resized(u: f64, s: f64) -> f64 {
    s * (u + 0.5) - 0.5
}

/// A calibration tool's pixel position in our pixels (centres at + 0.5), as the GPU takes it.
pub(crate) fn ours(u: f64) -> f32 {
    (u + 0.5) as f32
}

/// The first polar angle in `(0, pi]` where `slope` is no longer positive (a radial function's
/// fold, or the edge of a model's valid region), found by a scan and bisection; pi where there
/// is none.
pub(crate) fn fold(slope: impl Fn(f64) -> f64) -> f64 {
    const STEPS: usize = 20_000;
    let h = PI / STEPS as f64;
    for i in 1..=STEPS {
        let t = i as f64 * h;
        if slope(t) <= 0.0 {
            let (mut lo, mut hi) = (t - h, t);
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if slope(m) > 0.0 { lo = m } else { hi = m }
            }
            return lo;
        }
    }
    PI
}

/// An ascending polynomial at `x` (Horner).
pub fn poly(a: &[f64], x: f64) -> f64 {
    a.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

/// A lens: ideal (circle and field of view) or calibrated.
#[derive(Debug, Clone, PartialEq)]
pub enum Lens {
    /// geometry.md §7.
    Ideal {
        /// The model.
        kind: Ideal,
        /// The image circle.
        circle: Circle,
        /// The field of view α in radians.
        fov: f64,
    },
    /// geometry.md §8.
    Calibrated {
        /// The model, already scaled to the picture.
        model: Model,
        /// The largest usable polar angle (the fold, and `--fov / 2` when given).
        theta_max: f64,
    },
}

impl Lens {
    /// The paper's lens: equidistant with this circle and field of view (radians).
    pub fn equidistant(circle: Circle, fov: f64) -> Self {
        Lens::Ideal { kind: Ideal::Equidistant, circle, fov }
    }

    /// The lens's field of view α in radians (geometry.md §8's `min(2 theta_max, 360°)` for a
    /// calibrated lens).
    pub fn fov(&self) -> f64 {
        match self {
            Lens::Ideal { fov, .. } => *fov,
            Lens::Calibrated { theta_max, .. } => (2.0 * theta_max).min(2.0 * PI),
        }
    }

    /// The polar angle past which nothing is sampled.
    pub fn theta_max(&self) -> f64 {
        match self {
            Lens::Ideal { fov, .. } => fov / 2.0,
            Lens::Calibrated { theta_max, .. } => *theta_max,
        }
    }

    /// The source position (geometry.md §1 coordinates, before the picture's bounds are applied) of
    /// direction `d` of the camera frame, or `None` past the lens's field of view.
    pub fn project(&self, d: DVec3) -> Option<DVec2> {
        let d = d.normalize();
        let theta = d.truncate().length().atan2(d.z);
        if theta > self.theta_max() {
            return None;
        }
        match self {
            Lens::Ideal { kind, circle, fov } => {
                let r = kind.radius(theta, *fov);
                let phi = d.y.atan2(d.x);
                Some(DVec2::new(circle.cx + circle.radius * r * phi.cos(), circle.cy - circle.radius * r * phi.sin()))
            }
            Lens::Calibrated { model, .. } => model.project_raw(d).map(|uv| uv + DVec2::splat(0.5)),
        }
    }

    /// The direction (unit) imaged at source position `p` (geometry.md §1 coordinates), or `None`
    /// outside the lens's field.
    pub fn unproject(&self, p: DVec2) -> Option<DVec3> {
        let d = match self {
            Lens::Ideal { kind, circle, fov } => {
                let u = (p.x - circle.cx) / circle.radius;
                let v = (circle.cy - p.y) / circle.radius;
                let r = u.hypot(v);
                let theta = kind.theta(r, *fov);
                let phi = v.atan2(u);
                DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
            }
            Lens::Calibrated { model, .. } => model.unproject_raw(p - DVec2::splat(0.5))?,
        };
        (Model::theta(d) <= self.theta_max() + 1e-12).then_some(d)
    }

    /// The `R` of geometry.md §9's default sizes: the circle's radius, or for a calibrated lens the
    /// distance from the principal point to the nearest edge of a `width × height` picture
    /// (half the shorter side where the principal point lies outside it).
    pub fn default_radius(&self, width: u32, height: u32) -> f64 {
        match self {
            Lens::Ideal { circle, .. } => circle.radius,
            Lens::Calibrated { model, .. } => {
                let c = model.project_raw(DVec3::Z).unwrap_or_default() + DVec2::splat(0.5);
                let (w, h) = (f64::from(width), f64::from(height));
                let to_edge = c.x.min(w - c.x).min(c.y).min(h - c.y);
                // A principal point outside the picture: half its shorter side.
                if to_edge <= 0.0 { 0.5 * w.min(h) } else { to_edge.max(1.0) }
            }
        }
    }

    /// One line for `-v`.
    pub fn describe(&self) -> String {
        match self {
            Lens::Ideal { kind, circle, fov } => format!(
                "{} lens, circle ({:.2}, {:.2}) r {:.2}, fov {}",
                kind.name(),
                circle.cx,
                circle.cy,
                circle.radius,
                super::view::degrees(*fov)
            ),
            Lens::Calibrated { model, theta_max } => {
                let through = if let Model::Digital(d) = model { format!(" through the digital lens {}", d.stretch.gyroflow_name()) } else { String::new() };
                format!("calibrated {} lens{through}, sampled to {:.2}° from the axis", model.name(), theta_max.to_degrees())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn kb() -> Model {
        // A Kannala-Brandt lens shaped like an action camera's at 1000 x 750 (made-up numbers
        // of the size OpenCV's fits give; the fixtures' own files are not copied here).
        Model::KannalaBrandt(KannalaBrandt { fx: 441.2, fy: 439.6, skew: 0.0, cx: 497.8, cy: 374.3, k: [0.0327, 0.0512, -0.0436, 0.0124] })
    }

    fn ds() -> Model {
        // Typical of kalibr's ds fits of 190° lenses.
        Model::DoubleSphere(DoubleSphere { xi: -0.2, alpha: 0.59, fu: 156.0, fv: 155.9, pu: 254.9, pv: 256.9 })
    }

    fn ocam() -> Model {
        // A small made-up OCamCalib lens of a 748 x 480 camera: `invpol` equidistant (the radius
        // in proportion to the angle from the axis, -pi/2 there), `ss` of the same kind. (A
        // realistic 12-term pair and its round trip: tests/lenses.rs.)
        Model::Ocam(Ocam { ss: vec![-180.0, 0.0, 1.2e-3], invpol: vec![282.743339, 180.0], xc: 240.5, yc: 380.25, c: 0.999105, d: -0.0375, e: 0.0412 })
    }

    fn eucm() -> Model {
        // Of the size basalt's and kalibr's EUCM fits of 190° lenses give at 512 x 512.
        Model::Eucm(Eucm { alpha: 0.63, beta: 1.04, fu: 190.5, fv: 190.4, pu: 254.9, pv: 256.9 })
    }

    fn lensfun(projection: LensfunProjection) -> Model {
        // The Sigma 4.5 mm's ptlens terms (d = 2.13, folding at 104° from the axis) on another
        // sensor and aspect ratio than the calibration's, its centre moved.
        let poly = [2.13126, -0.47357, -0.44076, -0.21693, 0.0];
        Model::Lensfun(Lensfun { projection, poly, focal: 2.127, lens_crop: 1.534, aspect: 1.5, centre: [0.01, -0.005], crop: 1.6, size: [1000.0, 750.0], dx: 0.0 })
    }

    fn ucm() -> Model {
        // kalibr omni numbers (xi, fu, fv, pu, pv) of the same kind.
        Model::Eucm(Eucm::unified(1.1, 400.2, 400.0, 255.3, 256.1))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1000))]

        /// Every ideal lens: project and unproject undo each other inside the field.
        #[test]
        fn ideal_round_trip(which in 0usize..4, fov_deg in 20.0..360.0f64, r in 0.0..1.0f64, phi in -PI..PI) {
            let kind = Ideal::ALL[which];
            let fov = fov_deg.to_radians();
            prop_assume!(kind.allows(fov));
            let lens = Lens::Ideal { kind, circle: Circle::new(500.0, 400.0, 300.0), fov };
            let p = DVec2::new(500.0 + 300.0 * r * phi.cos(), 400.0 - 300.0 * r * phi.sin());
            let d = lens.unproject(p).unwrap();
            let q = lens.project(d).unwrap();
            prop_assert!((q - p).length() < 1e-7, "{kind:?} {fov_deg}: {p} -> {d} -> {q}");
        }

        /// Kannala-Brandt, the double sphere, EUCM, UCM and lensfun's model of each projection
        /// type: project then unproject gives the
        /// direction back, directions past 90° included (atan2), up to the fold or the valid
        /// region.
        #[test]
        fn calibrated_round_trip(which in 0usize..10, f in 0.0..0.999f64, phi in -PI..PI) {
            let model = if which < 4 { [kb(), ds(), eucm(), ucm()][which].clone() } else { lensfun(LensfunProjection::ALL[which - 4]) };
            let tmax = model.theta_max();
            let lens = Lens::Calibrated { model, theta_max: tmax };
            let theta = f * tmax;
            let d = DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            let p = lens.project(d).unwrap();
            let back = lens.unproject(p).unwrap();
            prop_assert!((back - d).length() < 1e-6, "{which}: {d} -> {p} -> {back}");
        }
    }

    #[test]
    fn a_folding_polynomial_stops_at_its_fold() {
        // theta_d = theta (1 - 0.1 theta^2) turns back where 1 - 0.3 theta^2 = 0.
        let m = Model::KannalaBrandt(KannalaBrandt { fx: 100.0, fy: 100.0, skew: 0.0, cx: 0.0, cy: 0.0, k: [-0.1, 0.0, 0.0, 0.0] });
        let want = (1.0f64 / 0.3).sqrt();
        assert!((m.theta_max() - want).abs() < 1e-9, "{} against {want}", m.theta_max());
        let lens = Lens::Calibrated { theta_max: m.theta_max(), model: m };
        let past = want + 0.01;
        assert!(lens.project(DVec3::new(past.sin(), 0.0, past.cos())).is_none());
        // A monotonic one is usable to pi.
        assert_eq!(kb().theta_max(), PI);
    }

    #[test]
    fn double_sphere_region() {
        let m = ds();
        let tmax = m.theta_max();
        // alpha 0.59, xi -0.2: w1 = 0.695, w2 = (0.695 - 0.2) / sqrt(1 - 0.278 + 0.04) = 0.567.
        assert!((tmax.to_degrees() - 124.5).abs() < 0.5, "{}", tmax.to_degrees());
        assert!(m.project_raw(DVec3::new((tmax + 0.01).sin(), 0.0, (tmax + 0.01).cos())).is_none());
    }

    /// The unified model as its own paper writes it, `u = fu X / (Z + ξ |P|) + pu`, is
    /// [`Eucm::unified`]'s image of every direction (to 1e-9 px); its valid region ends where
    /// `Z = -|P| / ξ` (ξ > 1), and EUCM's with β = 1 at `cos θ = -w`.
    #[test]
    fn unified_and_extended_unified_models() {
        let (xi, fu, fv, pu, pv) = (1.1, 400.2, 400.0, 255.3, 256.1);
        let m = ucm();
        let mut worst = 0f64;
        for i in 0..200 {
            let theta = i as f64 / 200.0 * m.theta_max();
            let phi = i as f64 * 0.7;
            let d = DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            let (x, y, z) = (d.x, -d.y, d.z);
            let den = z + xi * d.length();
            let want = DVec2::new(fu * x / den + pu, fv * y / den + pv);
            worst = worst.max((m.project_raw(d).unwrap() - want).length());
        }
        assert!(worst < 1e-9, "UCM off by {worst} px");
        assert!((m.theta_max() - (-1.0 / xi).acos()).abs() < 1e-6, "{} against {}", m.theta_max(), (-1.0f64 / xi).acos());
        let e = Eucm { alpha: 0.63, beta: 1.0, fu: 190.0, fv: 190.0, pu: 0.0, pv: 0.0 };
        assert!((e.theta_max() - (-e.w()).acos()).abs() < 1e-6, "{} against {}", e.theta_max(), (-e.w()).acos());
        let past = e.theta_max() + 0.01;
        assert!(e.project_raw(DVec3::new(past.sin(), 0.0, past.cos())).is_none());
    }

    #[test]
    fn pixel_centres_and_frames() {
        // The principal point (integer-centred) is our +0.5; +y (up) is a smaller v.
        let lens = Lens::Calibrated { theta_max: PI, model: kb() };
        let c = lens.project(DVec3::Z).unwrap();
        assert!((c - DVec2::new(498.3, 374.8)).length() < 1e-12);
        let up = lens.project(DVec3::new(0.0, 0.3, 1.0)).unwrap();
        assert!(up.y < c.y && (up.x - c.x).abs() < 1e-9);
        let right = lens.project(DVec3::new(0.3, 0.0, 1.0)).unwrap();
        assert!(right.x > c.x);
        // OCam: the centre is (column, row) = (yc, xc) + 0.5; right is a larger column.
        let o = Lens::Calibrated { theta_max: PI, model: ocam() };
        let oc = o.project(DVec3::Z).unwrap();
        assert!((oc - DVec2::new(380.75, 241.0)).length() < 1e-9);
        assert!(o.project(DVec3::new(0.3, 0.0, 1.0)).unwrap().x > oc.x);
        assert!(o.project(DVec3::new(0.0, 0.3, 1.0)).unwrap().y < oc.y);
    }

    /// lensfun's normalisation: the focal length in pixels is the focal length times the
    /// camera's crop factor times half the picture's diagonal (between the outer pixel centres)
    /// over a 35 mm frame's, whatever the calibration's sensor and the picture's aspect ratio;
    /// the origin is the picture's centre moved by `<center>` in units of the calibration's
    /// half short side.
    #[test]
    fn lensfun_normalises_to_the_picture() {
        let Model::Lensfun(base) = lensfun(LensfunProjection::Fisheye) else { unreachable!() };
        for (size, crop, lens_crop, aspect) in [([1501.0, 1001.0], 1.5, 1.5, 1.5), ([1501.0, 1001.0], 3.0, 1.5, 1.5), ([1201.0, 901.0], 2.0, 1.0, 1.5), ([801.0, 801.0], 2.0, 2.0, 4.0 / 3.0)] {
            let m = Lensfun { size, crop, lens_crop, aspect, centre: [0.0, 0.0], ..base.clone() };
            let [fx, fy, _, cx, cy] = m.pinhole().unwrap();
            let want = m.focal * crop * (size[0] - 1.0).hypot(size[1] - 1.0) / 2.0 / 36f64.hypot(24.0) * 2.0;
            assert!((fx - want).abs() < 1e-9 * want && fx == fy, "{size:?} {crop} {lens_crop}: {fx} against {want}");
            assert_eq!((cx, cy), ((size[0] - 1.0) / 2.0, (size[1] - 1.0) / 2.0));
            // The centre offset, in halves of the calibration sensor's short side at this crop.
            let moved = Lensfun { centre: [0.1, 0.0], ..m.clone() };
            let unit = (size[0] - 1.0).min(size[1] - 1.0) / 2.0 * ((size[0] - 1.0).max(size[1] - 1.0) / (size[0] - 1.0).min(size[1] - 1.0)).hypot(1.0) / aspect.hypot(1.0) * crop / lens_crop;
            assert!((moved.pinhole().unwrap()[3] - cx - 0.1 * unit).abs() < 1e-9, "{size:?}");
        }
    }

    #[test]
    fn scaling_keeps_the_picture_fractions() {
        // A direction lands on the same fraction of the picture at half and double size, and
        // where a resize to a slightly other aspect ratio (1000x750 to 250x188) moved it.
        for m in [kb(), ds(), ocam()] {
            let d = DVec3::new(0.4, -0.2, 0.8);
            let p = m.project_raw(d).unwrap() + DVec2::splat(0.5);
            for (sx, sy) in [(0.5, 0.5), (2.0, 2.0), (0.25, 188.0 / 750.0)] {
                let s = DVec2::new(sx, sy);
                let q = m.scaled(sx, sy).project_raw(d).unwrap() + DVec2::splat(0.5);
                assert!((q - p * s).length() < 1e-9 * sx * 1000.0, "{}: {p} x {s} -> {q}", m.name());
                // The direct model scales with it: the same direction at the scaled pixel.
                let (a, b) = (m.unproject_raw(p - DVec2::splat(0.5)).unwrap(), m.scaled(sx, sy).unproject_raw(q - DVec2::splat(0.5)).unwrap());
                assert!((a - b).length() < 1e-9, "{}: {a} against {b}", m.name());
            }
        }
    }
}
