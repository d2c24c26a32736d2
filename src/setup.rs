//! From the command line's lens and view options (geometry.md §7-§9) to a checked [`Mapping`]: ranges,
//! defaults (spans, sizes) and the calibration's scaling to the picture, in one place that
//! `correct`, `stream` and `bench` share.

use std::f64::consts::PI;

use crate::calib::Calibration;
use crate::model::{Circle, Mapping, ParamError};
use crate::model::{rotation, Ideal, Lens, Projection, View};

/// The lens as the user gave it.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // one a job, not worth a box
pub enum LensChoice {
    /// `--lens`, `--fov` (degrees) and the circle (given or detected).
    Ideal {
        /// The model.
        kind: Ideal,
        /// Field of view, degrees.
        fov_deg: f64,
    },
    /// `--calib FILE`, with `--fov` (degrees) as a further limit when given.
    Calibrated {
        /// The file's lens.
        calib: Calibration,
        /// `--fov`, degrees.
        fov_deg: Option<f64>,
    },
}

/// The view as the user gave it (angles in degrees; `None` for the defaults of geometry.md §9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewChoice {
    /// `--projection`.
    pub projection: Projection,
    /// `--hfov`.
    pub hfov_deg: Option<f64>,
    /// `--vfov`.
    pub vfov_deg: Option<f64>,
    /// `--yaw`, `--pitch`, `--roll`.
    pub yaw_pitch_roll: [f64; 3],
    /// The output size.
    pub size: Option<(u32, u32)>,
    /// `--fit`: a perspective view's focal length fitted to the picture.
    pub fit: Option<Fit>,
}

/// How `--fit` sizes a perspective view of the picture (OpenCV's `balance` 0 and 1 of
/// `estimateNewCameraMatrixForUndistortRectify`, exactly: over the whole border, not four
/// points): the view looks along the lens's axis (turned by --yaw, --pitch, --roll), square
/// pixels, its centre the output's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Fit {
    /// The largest view holding only pictured pixels: no fill anywhere.
    Valid,
    /// The smallest view holding all of the picture.
    All,
}

impl Default for ViewChoice {
    fn default() -> Self {
        Self { projection: Projection::Latlong, hfov_deg: None, vfov_deg: None, yaw_pitch_roll: [0.0; 3], size: None, fit: None }
    }
}

fn range(msg: String) -> ParamError {
    ParamError::Range(msg)
}

impl LensChoice {
    /// Checks the values that need no picture (usage errors): the field of view for the model.
    pub fn check(&self) -> Result<(), ParamError> {
        match self {
            LensChoice::Ideal { kind, fov_deg } => {
                if !kind.allows(fov_deg.to_radians()) || !fov_deg.is_finite() {
                    let allowed = match kind {
                        Ideal::Orthographic => "(0, 180]",
                        Ideal::Stereographic => "(0, 360)",
                        _ => "(0, 360]",
                    };
                    return Err(range(format!("--fov {fov_deg}° is outside {allowed} for the {} lens", kind.name())));
                }
                Ok(())
            }
            LensChoice::Calibrated { fov_deg: Some(f), .. } if !(*f > 0.0 && *f <= 360.0) => {
                Err(range(format!("--fov {f}° is outside (0, 360]")))
            }
            LensChoice::Calibrated { .. } => Ok(()),
        }
    }

    /// The field of view in radians: `--fov` for an ideal lens; a calibrated lens's
    /// `min(2·theta_max, 360°)` (geometry.md §8; its fold does not move when the file is scaled to a
    /// picture), within `--fov` where that is given.
    pub fn fov(&self) -> f64 {
        match self {
            LensChoice::Ideal { fov_deg, .. } => fov_deg.to_radians(),
            LensChoice::Calibrated { calib, fov_deg } => {
                let fov = (2.0 * calib.model.theta_max()).min(2.0 * PI);
                fov_deg.map_or(fov, |f| fov.min(f.to_radians()))
            }
        }
    }

    /// The lens for a `width × height` picture: `circle` for an ideal lens; a calibration
    /// scaled to the picture, its fold and `--fov` applied.
    pub fn lens(&self, circle: Option<Circle>, width: u32, height: u32) -> Result<Lens, crate::Error> {
        self.check()?;
        Ok(match self {
            LensChoice::Ideal { kind, fov_deg } => {
                let circle = circle.ok_or_else(|| crate::Error::Unsupported("an ideal lens needs its circle".into()))?;
                if !(circle.radius > 0.0 && circle.radius.is_finite()) {
                    return Err(ParamError::Radius(circle.radius).into());
                }
                Lens::Ideal { kind: *kind, circle, fov: fov_deg.to_radians() }
            }
            LensChoice::Calibrated { calib, fov_deg } => {
                let (from, model) = calib.choose(width, height).map_err(|e| crate::Error::Unsupported(e.to_string()))?;
                if calib.size.is_some_and(|own| own != from) && !calib.others.is_empty() {
                    log::warn!(
                        "{} is calibrated at {}x{}; the {width}x{height} picture takes the same camera's calibration at {}x{}",
                        calib.origin,
                        calib.size.map_or(0, |s| s.0),
                        calib.size.map_or(0, |s| s.1),
                        from.0,
                        from.1
                    );
                }
                let mut theta_max = model.theta_max();
                if let Some(f) = fov_deg {
                    theta_max = theta_max.min(f.to_radians() / 2.0);
                }
                let lens = Lens::Calibrated { model, theta_max };
                check_reach(calib, &lens, width, height)?;
                lens
            }
        })
    }
}

/// A calibrated lens must image some direction inside the `width × height` picture: one whose
/// principal point lies far outside it (or whose model images nothing) is refused, naming the
/// principal point; one whose principal point lies outside but whose field reaches in works,
/// with a warning.
fn check_reach(calib: &Calibration, lens: &Lens, width: u32, height: u32) -> Result<(), crate::Error> {
    use glam::DVec3;
    let (w, h) = (f64::from(width), f64::from(height));
    let inside = |p: glam::DVec2| p.x >= 0.0 && p.x <= w && p.y >= 0.0 && p.y <= h;
    // Directions over the whole field: 90 rings of 180 from the axis to the fold.
    let reaches = (0..=90).any(|i| {
        let theta = lens.theta_max() * f64::from(i) / 90.0;
        (0..180).any(|k| {
            let phi = f64::from(k) * std::f64::consts::TAU / 180.0;
            let d = DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            lens.project(d).is_some_and(inside)
        })
    });
    let Lens::Calibrated { model, .. } = lens else { return Ok(()) };
    let pp = model.project_raw(DVec3::Z).unwrap_or_default() + glam::DVec2::splat(0.5);
    let fields = model.principal_point_fields();
    let at = format!("its principal point ({}) at ({:.1}, {:.1})", fields, pp.x, pp.y);
    if !reaches {
        return Err(crate::Error::Unsupported(format!(
            "{}: the lens images no direction inside the {width}x{height} picture ({at}); is it this camera's calibration?",
            calib.origin
        )));
    }
    if !inside(pp) {
        log::warn!(
            "{}: {at} lies outside the {width}x{height} picture; only the part of its field that reaches into the picture is corrected",
            calib.origin
        );
    }
    Ok(())
}

impl ViewChoice {
    /// Checks the values that need no lens (usage errors): `--hfov` and `--vfov` for the
    /// projection.
    pub fn check(&self) -> Result<(), ParamError> {
        let p = self.projection;
        if let (Some(_), Some(_)) = (self.hfov_deg, p.cube_faces()) {
            return Err(range(format!("--hfov is not for a {}: its faces cover the whole sphere", p.name())));
        }
        if let Some(h) = self.hfov_deg {
            if !p.allows_hfov(h.to_radians()) || !h.is_finite() {
                let allowed = p.unit().hfov().0;
                return Err(range(format!("--hfov {h}° is outside {allowed} for the {} projection", p.name())));
            }
        }
        if let Some(v) = self.vfov_deg {
            match p.allows_vfov(v.to_radians()) {
                None => return Err(range(format!("--vfov is for latlong and cylindrical, not {}", p.name()))),
                Some(false) => {
                    let allowed = p.unit().vfov().map_or("", |(words, _)| words);
                    return Err(range(format!("--vfov {v}° is outside {allowed} for the {} projection", p.name())));
                }
                Some(true) => {}
            }
        }
        if self.fit.is_some() && (p != Projection::Perspective || self.hfov_deg.is_some()) {
            return Err(range("--fit sizes a perspective view to the picture: with --projection perspective and without --hfov".into()));
        }
        if self.yaw_pitch_roll.iter().any(|a| !a.is_finite() || a.abs() > 3600.0) {
            return Err(range("--yaw, --pitch and --roll are degrees within ±3600".into()));
        }
        Ok(())
    }

    /// The view for `lens` (field of view α) on a `width × height` source: geometry.md §9's default
    /// spans and sizes.
    pub fn view(&self, lens: &Lens, width: u32, height: u32) -> Result<View, ParamError> {
        self.check()?;
        let p = self.projection;
        let alpha = lens.fov();
        let unit = p.unit();
        let hfov = match self.hfov_deg {
            _ if p.cube_faces().is_some() => 2.0 * PI,
            Some(h) => h.to_radians(),
            None => unit.default_hfov(alpha),
        };
        let vfov = self.vfov_deg.map(f64::to_radians);
        let r = lens.default_radius(width, height);
        let (w, h) = self.size.unwrap_or_else(|| unit.default_size(r, alpha, hfov, vfov));
        if w == 0 || h == 0 {
            return Err(ParamError::ZeroSize(w, h));
        }
        unit.check_size(w, h).map_err(range)?;
        let [yaw, pitch, roll] = self.yaw_pitch_roll.map(f64::to_radians);
        let rotation = rotation(yaw, pitch, roll);
        if let (Projection::Perspective, Some(fit)) = (p, self.fit) {
            let (w, h) = self.size.unwrap_or((width, height));
            let f = fit_focal(lens, &rotation, width, height, w, h, fit)?;
            let k = crate::model::Intrinsics { fx: f, fy: f, skew: 0.0, cx: f64::from(w) / 2.0, cy: f64::from(h) / 2.0 };
            let hfov = 2.0 * (f64::from(w) / 2.0 / f).atan();
            return Ok(View { projection: p, width: w, height: h, hfov, vfov, rotation, intrinsics: Some(k) });
        }
        // A perspective view of a calibrated lens with a camera matrix, without --hfov: that
        // matrix and the picture's size (OpenCV's initUndistortRectifyMap(K, D, I, K, size)),
        // the matrix scaled with the output where --size is another.
        if let (Projection::Perspective, None, Lens::Calibrated { model, .. }) = (p, self.hfov_deg, lens) {
            if let Some([fx, fy, skew, cx, cy]) = model.pinhole() {
                let (w, h) = self.size.unwrap_or((width, height));
                let (sx, sy) = (f64::from(w) / f64::from(width), f64::from(h) / f64::from(height));
                let k = crate::model::Intrinsics { fx: fx * sx, fy: fy * sy, skew: skew * sx, cx: (cx + 0.5) * sx, cy: (cy + 0.5) * sy };
                let hfov = 2.0 * (f64::from(w) / 2.0 / k.fx).atan();
                return Ok(View { projection: p, width: w, height: h, hfov, vfov, rotation, intrinsics: Some(k) });
            }
        }
        Ok(View { projection: p, width: w, height: h, hfov, vfov, rotation, intrinsics: None })
    }
}

/// The focal length (px) of a `w × h` perspective view turned by `rotation` that [`Fit`]s the
/// `width × height` picture of `lens`. A point of the picture's border (the outer pixels'
/// centres) at `(X, Y)` on the view's plane lies inside the view for focal lengths below
/// `g = min(w / 2|X|, h / 2|Y|)`: every point inside takes the smallest `g` (`all`), every point
/// outside the largest (`valid`), where the lens's field ending inside the picture (a circular
/// fisheye) bounds it too.
fn fit_focal(lens: &Lens, rotation: &glam::DMat3, width: u32, height: u32, w: u32, h: u32, fit: Fit) -> Result<f64, ParamError> {
    use glam::{DVec2, DVec3};
    let (fw, fh) = (f64::from(width), f64::from(height));
    // The border, once round for t in [0, 4): top, right, bottom, left.
    let border = |t: f64| -> DVec2 {
        let (side, u) = ((t.floor() as i32).rem_euclid(4), t - t.floor());
        let (x, y) = (0.5 + u * (fw - 1.0), 0.5 + u * (fh - 1.0));
        match side {
            0 => DVec2::new(x, 0.5),
            1 => DVec2::new(fw - 0.5, y),
            2 => DVec2::new(fw - x, fh - 0.5),
            _ => DVec2::new(0.5, fh - y),
        }
    };
    let g = |d: DVec3| {
        let v = rotation.transpose() * d;
        (v.z > 1e-9).then(|| {
            let (x, y) = ((v.x / v.z).abs(), (v.y / v.z).abs());
            (f64::from(w) / 2.0 / x).min(f64::from(h) / 2.0 / y)
        })
    };
    // `g` of the border point at t: `Err(true)` outside the lens's field, `Err(false)` at or
    // behind the view's horizon.
    let at = |t: f64| lens.unproject(border(t)).ok_or(true).and_then(|d| g(d).ok_or(false));
    let field = lens.theta_max();
    let cone = |t: f64| {
        let phi = t * std::f64::consts::FRAC_PI_2;
        g(DVec3::new(field.sin() * phi.cos(), field.sin() * phi.sin(), field.cos())).ok_or(false)
    };
    const N: u32 = 2048;
    let samples = |f: &dyn Fn(f64) -> Result<f64, bool>| (0..N).map(|i| (f64::from(i) * 4.0 / f64::from(N), f(f64::from(i) * 4.0 / f64::from(N)))).collect::<Vec<_>>();
    // The extreme (largest where `max`) of `f` over the samples' values, refined by a
    // golden-section search between the best sample's neighbours.
    let extreme = |f: &dyn Fn(f64) -> Result<f64, bool>, max: bool| -> Option<f64> {
        let better = |a: f64, b: f64| if max { a > b } else { a < b };
        let s = samples(f);
        let (t0, v0) = s.iter().filter_map(|(t, v)| v.ok().map(|v| (*t, v))).reduce(|a, b| if better(b.1, a.1) { b } else { a })?;
        let step = 4.0 / f64::from(N);
        let (mut lo, mut hi) = (t0 - step, t0 + step);
        let value = |t: f64| f(t).ok().unwrap_or(if max { f64::NEG_INFINITY } else { f64::INFINITY });
        let r = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..80 {
            let (a, b) = (hi - r * (hi - lo), lo + r * (hi - lo));
            if better(value(a), value(b)) { hi = b } else { lo = a }
        }
        let v = value(0.5 * (lo + hi));
        Some(if better(v, v0) { v } else { v0 })
    };
    let s = samples(&at);
    let unpictured = s.iter().any(|(_, v)| *v == Err(true));
    let behind = s.iter().any(|(_, v)| *v == Err(false));
    let f = match fit {
        Fit::All if behind => return Err(range("--fit all: the picture reaches 90° from the view's axis or past, which no perspective view holds; use --fit valid or a latlong view".into())),
        Fit::All => extreme(&at, false),
        Fit::Valid if unpictured && field >= std::f64::consts::FRAC_PI_2 => {
            return Err(range("--fit valid: the lens's field reaches 90° from the view's axis inside the picture, so every perspective view holds only pictured pixels; give --hfov".into()))
        }
        // The lens's field ending inside the picture is a border too.
        Fit::Valid if unpictured => [extreme(&at, true), extreme(&cone, true)].into_iter().flatten().reduce(f64::max),
        Fit::Valid => extreme(&at, true),
    };
    match f {
        Some(f) if f.is_finite() && f > 0.0 => Ok(f),
        _ => Err(range(format!("--fit {}: the picture's border gives no perspective view", if fit == Fit::All { "all" } else { "valid" }))),
    }
}

/// A dual-fisheye frame's options (geometry.md §11) besides the lens and the view.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DualChoice {
    /// `--back-rotation`: yaw, pitch, roll of the back lens from back to back, degrees.
    pub back_rotation_deg: [f64; 3],
    /// `--blend`: the seam's blend width in degrees; `None` for the whole overlap.
    pub blend_deg: Option<f64>,
    /// `--align`: estimate the back lens's rotation from the overlap (starting from
    /// `back_rotation_deg`), on each picture or a stream's first frame.
    pub align: bool,
    /// `--match-exposure`: estimate a gain a lens and channel from the overlap (after any
    /// alignment), on each picture or a stream's first frame.
    pub match_exposure: bool,
    /// `--dual-turns`: how each lens's picture (front, back) is turned in the frame,
    /// counter-clockwise, degrees (multiples of 90); `None` where not given: none, and with
    /// `align` the back one is searched for.
    pub turns_deg: Option<[f64; 2]>,
    /// `--stereo`: the two lenses are a stereo pair, made into a VR180 frame; `None` for a
    /// dual pair's sphere.
    pub stereo: Option<Stereo>,
}

/// How a dual-fisheye frame's two lenses are given (geometry.md §11).
#[derive(Debug, Clone, PartialEq)]
pub enum DualLenses {
    /// Ideal lenses of the command's `--lens` and `--fov`, with their circles (front, back;
    /// frame coordinates), or `None` to detect them in each half.
    Ideal(Option<(Circle, Circle)>),
    /// A calibration a lens: the back one's (the command's lens is the front one's). Each was
    /// made on its own half of the frame (or a picture that scales to it).
    Calibrated(LensChoice),
}

impl DualLenses {
    /// The back lens's choice: its own calibration, or for ideal lenses the command's lens,
    /// `front`.
    pub fn back<'a>(&'a self, front: &'a LensChoice) -> &'a LensChoice {
        match self {
            DualLenses::Calibrated(back) => back,
            DualLenses::Ideal(_) => front,
        }
    }
}

/// The seam's blend width in radians: `--blend` (degrees) checked against the overlap of two
/// lenses whose smaller field of view is `alpha` (radians), or the whole overlap without it.
pub fn blend_width(blend_deg: Option<f64>, alpha: f64) -> Result<f64, ParamError> {
    let overlap = (alpha - PI).max(0.0);
    match blend_deg {
        None => Ok(overlap),
        Some(b) if b < 0.0 || !b.is_finite() => Err(ParamError::Range(format!("--blend {b}° must be 0 or more"))),
        Some(b) if b.to_radians() > overlap + 1e-9 => Err(ParamError::Range(format!(
            "--blend {b}° is wider than the lenses' overlap, {:.1}° (the smaller field of view minus 180°)",
            overlap.to_degrees()
        ))),
        Some(b) => Ok(b.to_radians()),
    }
}

/// A stereo pair's options (`--stereo`): two lenses side by side looking the same way, each
/// made into one eye of a VR180 frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stereo {
    /// How the right eye's camera is turned from the left one's (a stereo calibration's `R`:
    /// a direction in the left camera's frame is `turn · d` in the right one's).
    pub turn: glam::DMat3,
    /// `--swap-eyes`: the left eye's picture is the right half of the source.
    pub swapped: bool,
}

/// The two lenses of a frame of two pictures side by side (a dual pair's front and back, a
/// stereo pair's left and right halves): ideal ones with their `circles` (frame coordinates,
/// each in its half), calibrated ones scaled to their halves (the second one's positions moved
/// into the frame's right half). Both take one model (the shader runs one lens model a
/// pipeline).
fn lens_pair(
    (front, back): (&LensChoice, &LensChoice),
    circles: Option<(Circle, Circle)>,
    width: u32,
    height: u32,
) -> Result<(Lens, Lens), crate::Error> {
    let split = width / 2;
    if let Some((f, b)) = circles {
        if f.cx >= f64::from(split) || b.cx < f64::from(split) {
            return Err(crate::Error::Unsupported(format!(
                "the first circle's centre ({:.1}) must lie in the frame's left half and the second one's ({:.1}) in its right half (split at {split}); a pair of files takes each file's own circle",
                f.cx, b.cx
            )));
        }
    }
    let one = |lens: &LensChoice, circle: Option<Circle>, back: bool| -> Result<Lens, crate::Error> {
        Ok(match lens {
            LensChoice::Ideal { .. } => {
                let circle = circle.ok_or_else(|| crate::Error::Unsupported("ideal lenses of a frame of two need their circles".into()))?;
                lens.lens(Some(circle), width, height)?
            }
            LensChoice::Calibrated { .. } => {
                let half = if back { width - split } else { split };
                match lens.lens(None, half, height)? {
                    Lens::Calibrated { model, theta_max } if back => Lens::Calibrated { model: model.shifted(f64::from(split)), theta_max },
                    l => l,
                }
            }
        })
    };
    let front_lens = one(front, circles.map(|c| c.0), false)?;
    let back_lens = one(back, circles.map(|c| c.1), true)?;
    let kind = |l: &Lens| match l {
        Lens::Ideal { kind, .. } => kind.name(),
        Lens::Calibrated { model, .. } => model.name(),
    };
    if kind(&front_lens) != kind(&back_lens) {
        return Err(crate::Error::Unsupported(format!(
            "the two lenses of a frame of two take one model; the first one is {}, the second one {}",
            kind(&front_lens),
            kind(&back_lens)
        )));
    }
    Ok((front_lens, back_lens))
}

/// The mapping of a dual-fisheye `width × height` frame (geometry.md §11): lens `front` in the left
/// half and `back` in the right one (ideal ones with their circles, calibrated ones scaled to
/// their halves; both of one model), through `view`, whose latlong and
/// cylindrical spans default to 360° (with a latlong's 180°, `W = 2H`, `H = 2R`); with
/// `dual.stereo`, a stereo pair's VR180 frame ([`stereo_mapping`]).
pub fn dual_mapping(
    lenses: (&LensChoice, &LensChoice),
    view: &ViewChoice,
    dual: &DualChoice,
    circles: Option<(Circle, Circle)>,
    width: u32,
    height: u32,
) -> Result<Mapping, crate::Error> {
    let (front_lens, back_lens) = lens_pair(lenses, circles, width, height)?;
    if let Some(stereo) = &dual.stereo {
        return stereo_mapping(front_lens, back_lens, view, stereo, width, height);
    }
    let split = width / 2;
    let blend = blend_width(dual.blend_deg, front_lens.fov().min(back_lens.fov()))?;
    let spans = view.projection.unit().spans_longitude();
    let view = ViewChoice { hfov_deg: view.hfov_deg.or(spans.then_some(360.0)), ..*view };
    let mut view = view.view(&front_lens, width, height)?;
    let [yaw, pitch, roll] = dual.back_rotation_deg.map(f64::to_radians);
    let turns = dual.turns_deg.unwrap_or([0.0; 2]).map(f64::to_radians);
    let mut back = crate::model::Back { lens: back_lens, rotation: glam::DMat3::IDENTITY, blend, split, gains: None, turns, eyes: None };
    back.rotation = back.folded(rotation(yaw, pitch, roll));
    // The front lens's picture turned by t is the lens rolled by t: the view turns with it.
    view.rotation = rotation(0.0, 0.0, turns[0]) * view.rotation;
    Ok(Mapping { lens: front_lens, view, dual: Some(back) })
}

/// The mapping of a stereo pair's `width × height` frame (the lenses as [`dual_mapping`] takes
/// them, the left half's first) into a VR180 frame: each eye a 180° × 180° latlong (of the
/// left eye's default size, or half of `view`'s), the left eye on the left; `view`'s rotation
/// turns both.
///
/// It is a dual pair's mapping whose view is one 360° latlong of both halves, turned a quarter
/// turn so that each half is one lens's hemisphere, and whose lenses each make their own half
/// ([`crate::model::Eyes`]). With `V` the eyes' view rotation, `T` the right camera's turn,
/// `Y(a)` a yaw by `a` and `F = diag(-1, 1, -1)` the back lens's half turn: the left half's
/// direction `d` is the left eye's `Y(90°) d`, the right half's the right eye's `F Y(90°) d`,
/// so the view's rotation is `V Y(90°)` and the back lens's `F V F Vᵀ Tᵀ`; with the eyes
/// swapped the front lens is the right eye, on the right: `T V Y(-90°)` and `F T V F Vᵀ`.
pub fn stereo_mapping(front_lens: Lens, back_lens: Lens, view: &ViewChoice, stereo: &Stereo, width: u32, height: u32) -> Result<Mapping, crate::Error> {
    if view.projection != Projection::Latlong || view.hfov_deg.is_some() || view.vfov_deg.is_some() {
        return Err(crate::Error::Unsupported("a stereo pair is made into a VR180 frame, each eye a 180° x 180° latlong: no other projection, --hfov or --vfov".into()));
    }
    let eye_size = match view.size {
        Some((w, h)) if w % 2 == 0 => Some((w / 2, h)),
        Some((w, h)) => return Err(ParamError::Range(format!("--size {w}x{h}: a VR180 frame is two eyes side by side, so its width is even")).into()),
        None => None,
    };
    let split = width / 2;
    // The default size is the left eye's, in its own picture (the back lens's positions moved
    // back out of the frame's right half).
    let (left, left_width) = match (stereo.swapped, &back_lens) {
        (true, Lens::Calibrated { model, theta_max }) => (Lens::Calibrated { model: model.shifted(-f64::from(split)), theta_max: *theta_max }, width - split),
        (true, l) => (l.clone(), width - split),
        (false, _) => (front_lens.clone(), split),
    };
    let eye = ViewChoice { hfov_deg: Some(180.0), vfov_deg: Some(180.0), size: eye_size, ..*view }.view(&left, left_width, height)?;
    let (v, t) = (eye.rotation, stereo.turn);
    let f = glam::DMat3::from_diagonal(glam::DVec3::new(-1.0, 1.0, -1.0));
    let quarter = |a: f64| rotation(a, 0.0, 0.0);
    let (view_rotation, back_rotation) = if stereo.swapped {
        (t * v * quarter(-PI / 2.0), f * t * v * f * v.transpose())
    } else {
        (v * quarter(PI / 2.0), f * v * f * v.transpose() * t.transpose())
    };
    let whole = crate::model::View { width: 2 * eye.width, hfov: 2.0 * PI, rotation: view_rotation, ..eye };
    let eyes = crate::model::Eyes { split: f64::from(eye.width), front_left: !stereo.swapped };
    let back = crate::model::Back { lens: back_lens, rotation: back_rotation, blend: 0.0, split, gains: None, turns: [0.0; 2], eyes: Some(eyes) };
    Ok(Mapping { lens: front_lens, view: whole, dual: Some(back) })
}

/// The mapping of `lens` through `view` for a `width × height` source picture.
pub fn mapping(lens: &LensChoice, view: &ViewChoice, circle: Option<Circle>, width: u32, height: u32) -> Result<Mapping, crate::Error> {
    let lens = lens.lens(circle, width, height)?;
    let view = view.view(&lens, width, height)?;
    Ok(Mapping { lens, view, dual: None })
}

/// What a command asks for: the lens, the view, the circle where given and the dual pair. One
/// job is resolved the same way by `correct` (each picture), `map` (no picture) and `stream`
/// (the first frame with a picture): [`Job::mapping`] for the checked mapping of a picture's size
/// and circles, [`Job::estimate`] for a dual pair's rotation and exposure on a picture.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// The lens (for a dual pair, the front one).
    pub lens: LensChoice,
    /// The view, with the output size (`None` for the default).
    pub view: ViewChoice,
    /// `--circle` of an ideal lens; `None` to detect it.
    pub circle: Option<Circle>,
    /// `--dual`: its options and how the lenses are given.
    pub dual: Option<(DualChoice, DualLenses)>,
}

/// The image circles a mapping is made with: one lens's, a dual frame's two (front, back;
/// frame coordinates), or none (calibrated lenses need none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Circles {
    /// No circle: calibrated lenses.
    None,
    /// One lens's.
    One(Circle),
    /// A dual frame's front and back.
    Two(Circle, Circle),
}

impl Circles {
    /// Each circle.
    pub fn each(&self) -> Vec<Circle> {
        match *self {
            Circles::None => Vec::new(),
            Circles::One(c) => vec![c],
            Circles::Two(f, b) => vec![f, b],
        }
    }
}

/// A dual pair's estimates from a picture (`--align`, `--match-exposure`), kept for a stream's
/// later frames.
#[derive(Debug, Clone, Default)]
pub struct Estimates {
    /// The back lens's rotation.
    pub alignment: Option<crate::align::Alignment>,
    /// The lenses' exposure gains.
    pub exposure: Option<crate::align::Exposure>,
}

impl Estimates {
    /// `mapping` with the estimates: the rotation, then the gains (through `gains`, which turns
    /// them into the planes' own: luma's for YUV).
    pub fn apply(&self, mapping: &Mapping, gains: impl Fn(crate::model::Gains) -> crate::model::Gains) -> Mapping {
        let m = match &self.alignment {
            Some(a) => crate::align::apply(mapping, a),
            None => mapping.clone(),
        };
        match &self.exposure {
            Some(e) => crate::align::with_gains(&m, gains(e.gains)),
            None => m,
        }
    }
}

impl Job {
    /// Whether the circles are to be found in the picture: an ideal lens without `--circle`,
    /// or a dual pair of ideal lenses without `--circles`.
    pub fn detects(&self) -> bool {
        match &self.dual {
            Some((_, lenses)) => matches!(lenses, DualLenses::Ideal(None)),
            None => self.circle.is_none() && matches!(self.lens, LensChoice::Ideal { .. }),
        }
    }

    /// Whether a dual pair's rotation or exposure is to be estimated on a picture.
    pub fn estimates(&self) -> bool {
        self.dual.as_ref().is_some_and(|(choice, _)| choice.align || choice.match_exposure)
    }

    /// The circles the command gave (`Circles::None` where they are detected, or for
    /// calibrated lenses).
    pub fn given(&self) -> Circles {
        match (&self.dual, self.circle) {
            (Some((_, DualLenses::Ideal(Some((f, b))))), _) => Circles::Two(*f, *b),
            (Some(_), _) => Circles::None,
            (None, Some(c)) => Circles::One(c),
            (None, None) => Circles::None,
        }
    }

    /// The checked mapping of a `width × height` picture with `circles` (given or found; each
    /// must meet the picture), through `view` (the job's own, or one frame's of a moving view).
    pub fn mapping(&self, view: &ViewChoice, circles: Circles, width: u32, height: u32) -> Result<Mapping, crate::Error> {
        for c in circles.each() {
            crate::error::check_circle(&c, width, height)?;
        }
        match (&self.dual, circles) {
            (Some((choice, lenses)), Circles::Two(f, b)) => dual_mapping((&self.lens, lenses.back(&self.lens)), view, choice, Some((f, b)), width, height),
            (Some((choice, lenses)), _) => dual_mapping((&self.lens, lenses.back(&self.lens)), view, choice, None, width, height),
            (None, Circles::One(c)) => mapping(&self.lens, view, Some(c), width, height),
            (None, _) => mapping(&self.lens, view, None, width, height),
        }
    }

    /// A dual pair's `--align` (on `mapping`) and `--match-exposure` (after it, the samples'
    /// black and white at `levels`) estimated on `img`; none for one lens.
    /// [`crate::Error::Align`] or [`crate::Error::Exposure`] says which failed, and why.
    pub fn estimate(&self, img: &image::DynamicImage, mapping: &Mapping, levels: (f64, f64)) -> Result<Estimates, crate::Error> {
        let mut found = Estimates::default();
        let Some((choice, _)) = &self.dual else { return Ok(found) };
        let mut m = mapping.clone();
        if choice.align {
            let a = if choice.turns_deg.is_some() { crate::align::estimate(img, &m) } else { crate::align::estimate_turns(img, &m) };
            let a = a.map_err(crate::Error::Align)?;
            m = crate::align::apply(&m, &a);
            found.alignment = Some(a);
        }
        if choice.match_exposure {
            found.exposure = Some(crate::align::exposure(img, &m, levels).map_err(crate::Error::Exposure)?);
        }
        Ok(found)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A perspective view without --hfov of a Kannala-Brandt lens keeps its camera matrix (our
    /// pixels: the principal point + 0.5) and the picture's size; --size scales the matrix;
    /// with --hfov it is the plain centred view; an ideal lens has none.
    #[test]
    fn a_calibrated_perspective_view_keeps_the_camera_matrix() {
        use crate::model::{KannalaBrandt, Model};
        let model = Model::KannalaBrandt(KannalaBrandt { fx: 441.2, fy: 439.6, skew: 1.5, cx: 497.8, cy: 374.3, k: [0.03, 0.05, -0.04, 0.01] });
        let lens = Lens::Calibrated { theta_max: model.theta_max(), model };
        let choice = ViewChoice { projection: Projection::Perspective, ..Default::default() };
        let v = choice.view(&lens, 1000, 750).unwrap();
        assert_eq!((v.width, v.height), (1000, 750));
        assert_eq!(v.intrinsics, Some(crate::model::Intrinsics { fx: 441.2, fy: 439.6, skew: 1.5, cx: 498.3, cy: 374.8 }));
        // The principal point looks along the axis; one focal length right, 45°.
        let d = v.direction(glam::DVec2::new(498.3, 374.8)).unwrap();
        assert!((d - glam::DVec3::Z).length() < 1e-12, "{d}");
        let d = v.direction(glam::DVec2::new(498.3 + 441.2, 374.8)).unwrap();
        assert!((d.x.atan2(d.z) - std::f64::consts::FRAC_PI_4).abs() < 1e-12, "{d}");
        let p = glam::DVec2::new(123.4, 567.8);
        assert!((v.position(v.direction(p).unwrap()).unwrap() - p).length() < 1e-9);
        let half = ViewChoice { size: Some((500, 375)), ..choice }.view(&lens, 1000, 750).unwrap();
        assert_eq!(half.intrinsics.map(|k| (k.fx, k.cx)), Some((220.6, 249.15)));
        assert!(ViewChoice { hfov_deg: Some(90.0), ..choice }.view(&lens, 1000, 750).unwrap().intrinsics.is_none());
        let ideal = Lens::Ideal { kind: Ideal::Equidistant, circle: Circle::new(500.0, 375.0, 370.0), fov: PI };
        assert!(choice.view(&ideal, 1000, 750).unwrap().intrinsics.is_none());
    }

    #[test]
    fn the_papers_options_give_the_papers_mapping() {
        let c = Circle::new(352.3, 228.7, 214.6);
        for fov in [180.0, 200.0, 360.0] {
            let lens = LensChoice::Ideal { kind: Ideal::Equidistant, fov_deg: fov };
            let m = mapping(&lens, &ViewChoice::default(), Some(c), 700, 480).unwrap();
            assert_eq!(m, Mapping::new(c, fov, None).unwrap(), "fov {fov}");
        }
    }

    #[test]
    fn ranges_are_checked() {
        let v = |projection, hfov: Option<f64>, vfov: Option<f64>| ViewChoice { projection, hfov_deg: hfov, vfov_deg: vfov, ..Default::default() }.check();
        assert!(v(Projection::Perspective, Some(180.0), None).unwrap_err().to_string().contains("(0, 180)"));
        assert!(v(Projection::Perspective, Some(179.0), None).is_ok());
        assert!(v(Projection::Perspective, None, Some(60.0)).unwrap_err().to_string().contains("--vfov"));
        assert!(v(Projection::Stereographic, Some(360.0), None).is_err());
        assert!(v(Projection::Fisheye, Some(360.0), None).is_ok());
        assert!(v(Projection::Cylindrical, None, Some(180.0)).is_err());
        assert!(v(Projection::Latlong, None, Some(180.0)).is_ok());
        let l = |kind, fov_deg| LensChoice::Ideal { kind, fov_deg }.check();
        assert!(l(Ideal::Orthographic, 200.0).unwrap_err().to_string().contains("(0, 180]"));
        assert!(l(Ideal::Orthographic, 180.0).is_ok());
        assert!(l(Ideal::Stereographic, 360.0).is_err());
        assert!(l(Ideal::Equisolid, 360.0).is_ok());
    }

    #[test]
    fn default_sizes() {
        let c = Some(Circle::new(500.0, 400.0, 300.0));
        let lens = LensChoice::Ideal { kind: Ideal::Equidistant, fov_deg: 180.0 };
        let size = |projection, vfov_deg| {
            let m = mapping(&lens, &ViewChoice { projection, vfov_deg, ..Default::default() }, c, 1000, 800).unwrap();
            (m.view.width, m.view.height)
        };
        assert_eq!(size(Projection::Perspective, None), (600, 600));
        assert_eq!(size(Projection::Latlong, Some(90.0)), (600, 300));
        assert_eq!(size(Projection::Cylindrical, None), (600, 600));
        assert_eq!(size(Projection::Stereographic, None), (600, 600));
    }
}
