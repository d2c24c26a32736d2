//! The chain from an output pixel back to a source position (geometry.md §7-§11) in f64: a
//! [`Mapping`] of a lens (or a dual pair, with its back lens's turn, blend and gains) and a
//! view. This is the independent reference that the WGSL shader is tested against.

use std::f64::consts::PI;

use glam::{DMat3, DVec2, DVec3};

use super::paper::Circle;
use super::{Lens, Projection, View};

/// Everything that decides where an output pixel comes from: the lens and the view
/// (geometry.md §7-§9). [`Mapping::new`] makes the paper's (an equidistant lens into latitude-longitude);
/// [`crate::setup::mapping`] makes any other from the command line's options.
#[derive(Debug, Clone, PartialEq)]
pub struct Mapping {
    /// The lens: source positions of directions (with [`Mapping::dual`], the front lens, in
    /// the left half of the frame).
    pub lens: Lens,
    /// The output: directions of output positions.
    pub view: View,
    /// A dual-fisheye frame's back lens (geometry.md §11), or `None` for one lens.
    pub dual: Option<Back>,
}

/// The back lens of a dual-fisheye frame (geometry.md §11): the right half of the frame, looking the
/// other way. It sees direction `(x, y, z)` of the front lens's frame as
/// `rotationᵀ · (-x, y, -z)`: `rotation` turns it from exactly back to back (yaw, pitch, roll
/// as geometry.md §9's, [`crate::model::view::rotation`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Back {
    /// The back lens, its positions in frame coordinates (the right half).
    pub lens: Lens,
    /// How the back lens is turned from exactly back to back.
    pub rotation: DMat3,
    /// The width of the seam's blend in radians (0: a hard seam).
    pub blend: f64,
    /// The frame column between the halves: the front lens reads `x < split`, the back one
    /// `x >= split`.
    pub split: u32,
    /// The two lenses' exposure gains (`--match-exposure`), or none.
    pub gains: Option<Gains>,
    /// How each lens's picture is turned in the frame (`--dual-turns`: front, back; radians,
    /// counter-clockwise). They are in `rotation` and the view's rotation already (a picture
    /// turned by `t` is its lens rolled by `t` about its axis): these are for turning
    /// `--back-rotation`'s angles into `rotation` and back ([`Back::user_rotation`]).
    pub turns: [f64; 2],
    /// A stereo pair's two eyes side by side in the output (VR180), or `None` for a dual
    /// pair's sphere: each lens makes its own half of the output, with no seam between them.
    pub eyes: Option<Eyes>,
}

/// How a stereo pair's lenses share the output (a VR180 frame): the front lens (the left half
/// of the source) makes the output left of `split` where `front_left`, else right of it, and
/// the back lens the other half. The view is a 360° latlong turned so that each half is one
/// eye's 180° (`crate::setup::stereo_mapping`): the halves meet where the lenses' hemispheres
/// do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eyes {
    /// The output column (frame px) between the eyes.
    pub split: f64,
    /// Whether the front lens makes the left half.
    pub front_left: bool,
}

impl Eyes {
    /// Whether output position `out` (frame px) is the front lens's.
    pub fn front_at(&self, out: DVec2) -> bool {
        (out.x < self.split) == self.front_left
    }
}

/// The exposure gains of a dual frame's two lenses, a factor a lens and RGB channel in steps of
/// 1/4096: each lens's samples are moved away from the plane's fill (black: 0 in RGB, video
/// black for luma, neutral for chroma) by its factor, rounded and clamped, before the blend, so
/// that the two lenses agree where both see the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// The front lens's factors, red, green, blue.
    pub front: [f64; 3],
    /// The back lens's.
    pub back: [f64; 3],
}

impl Gains {
    /// The gains that bring lenses whose mean levels above black in the overlap are `front`
    /// and `back` (per channel) to their geometric mean, each by the square root of the ratio.
    pub fn meeting(front: [f64; 3], back: [f64; 3]) -> Self {
        let step = |g: f64| (g.clamp(0.25, 4.0) * 4096.0).round() / 4096.0;
        let g = |a: f64, b: f64| if a > 0.0 && b > 0.0 { (b / a).sqrt() } else { 1.0 };
        Self { front: [0, 1, 2].map(|c| step(g(front[c], back[c]))), back: [0, 1, 2].map(|c| step(g(back[c], front[c]))) }
    }

    /// Lens `back`'s factors for a plane of `channels` samples a pixel: red, green, blue (and 1
    /// for alpha), or for one channel (gray, or a YUV plane) the luma weights' mix of them.
    pub fn plane(&self, channels: usize, back: bool) -> [f64; 4] {
        let g = if back { self.back } else { self.front };
        if channels == 1 {
            let luma = 0.299 * g[0] + 0.587 * g[1] + 0.114 * g[2];
            return [(luma * 4096.0).round() / 4096.0; 4];
        }
        [g[0], g[1], g[2], 1.0]
    }

    /// Each lens's factor for luma in every channel: what a YUV frame's planes take, one by one
    /// or packed into words.
    pub fn luma(&self) -> Self {
        let l = |back: bool| [self.plane(1, back)[0]; 3];
        Self { front: l(false), back: l(true) }
    }

    /// The factors as `-v` prints them: `front R,G,B, back R,G,B`.
    pub fn describe(&self) -> String {
        let list = |g: [f64; 3]| g.map(|v| format!("{v:.3}")).join(",");
        format!("front {}, back {}", list(self.front), list(self.back))
    }
}

/// Sample `v` (in levels) with gain `g` (a factor of [`Gains::plane`]), in a plane whose fill
/// is `fill` and largest value `peak`: moved away from the fill by the factor, rounded (halves
/// up) and clamped, as the shader's `gained`.
pub fn gained(v: f64, g: f64, fill: f64, peak: f64) -> f64 {
    (fill + (v - fill) * g + 0.5).floor().clamp(0.0, peak)
}

/// Where a dual-fisheye output pixel comes from: each lens's source position (`None` where
/// that lens does not see the direction or its position is outside its half) and the front
/// lens's weight (the back one's is `1 - front_weight`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualSource {
    /// The front lens's source position.
    pub front: Option<DVec2>,
    /// The back lens's.
    pub back: Option<DVec2>,
    /// The front lens's weight, in [0, 1]: 1 where only it sees the direction.
    pub front_weight: f64,
}

/// The steps of a rendered blend's weight: the GPU takes the front lens's weight in
/// 1/`BLEND_STEPS` (keep in sync with `BLEND_ONE` in shaders/sample.wgsl).
pub const BLEND_STEPS: f64 = 2048.0;

impl Back {
    /// The first column of the back lens's half in a plane whose samples sit on the frame's
    /// grid at `plane · scale + offset` (a subsampled chroma plane, by its siting): the first
    /// whose position is at or right of the split.
    pub fn first_column(&self, scale: f64, offset: f64) -> u32 {
        ((f64::from(self.split) - offset) / scale).ceil().max(0.0) as u32
    }

    /// The back lens's rotation with the turns folded in, of `--back-rotation`'s `user`: the
    /// front turn `Tf` and the back one `Tb` (rolls about the lenses' axes) make it
    /// `Tfᵀ · user · Tbᵀ`. With the view turned by `Tf` the front lens sees directions rolled by
    /// its picture's turn, and the back lens (whose frame mirrors the front's, turning a roll
    /// round) by its own.
    pub fn folded(&self, user: DMat3) -> DMat3 {
        let [f, b] = self.turns.map(|t| crate::model::rotation(0.0, 0.0, t));
        f.transpose() * user * b.transpose()
    }

    /// `--back-rotation`'s rotation of this back lens: [`Back::folded`] undone.
    pub fn user_rotation(&self) -> DMat3 {
        let [f, b] = self.turns.map(|t| crate::model::rotation(0.0, 0.0, t));
        f * self.rotation * b
    }

    /// The back lens's frame direction of front-frame direction `d`.
    pub fn direction(&self, d: DVec3) -> DVec3 {
        self.rotation.transpose() * DVec3::new(-d.x, d.y, -d.z)
    }

    /// The front lens's weight at front-frame direction `d` where both lenses see it: half the
    /// difference of the two polar angles (0 on the seam, where they are equal) through a
    /// smoothstep across the blend, 1 towards the front lens's axis.
    pub fn front_weight(&self, d: DVec3) -> f64 {
        let polar = |d: DVec3| d.truncate().length().atan2(d.z);
        let s = (polar(self.direction(d)) - polar(d)) / 2.0;
        if self.blend <= 0.0 {
            return if s >= 0.0 { 1.0 } else { 0.0 };
        }
        let t = (s / self.blend + 0.5).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    }
}

/// Why a set of correction parameters was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// The field of view is outside (0, 360] degrees.
    #[error("field of view {0}° is outside (0, 360]")]
    Fov(f64),
    /// The circle radius is not a positive finite number.
    #[error("circle radius {0} must be a positive number of pixels")]
    Radius(f64),
    /// The circle centre is not finite.
    #[error("circle centre ({0}, {1}) is not a finite position")]
    Centre(f64, f64),
    /// The output size has a zero side.
    #[error("output size {0}x{1} has a zero side")]
    ZeroSize(u32, u32),
    /// Another out-of-range value, said in words.
    #[error("{0}")]
    Range(String),
}

impl Mapping {
    /// The paper's mapping: an equidistant lens (field of view in degrees) into a
    /// latitude-longitude output spanning `min(fov, 360°)` by 180°, of geometry.md §3's default size
    /// when `size` is `None`: `H = round(2R)`, `W = round(H · LON / pi)`.
    pub fn new(circle: Circle, fov_deg: f64, size: Option<(u32, u32)>) -> Result<Self, ParamError> {
        if !(fov_deg > 0.0 && fov_deg <= 360.0) {
            return Err(ParamError::Fov(fov_deg));
        }
        if !(circle.radius > 0.0 && circle.radius.is_finite()) {
            return Err(ParamError::Radius(circle.radius));
        }
        if !(circle.cx.is_finite() && circle.cy.is_finite()) {
            return Err(ParamError::Centre(circle.cx, circle.cy));
        }
        let fov = fov_deg.to_radians();
        let lon_span = fov.min(2.0 * PI);
        let (width, height) = match size {
            Some(s) => s,
            None => Self::default_size(circle.radius, lon_span),
        };
        if width == 0 || height == 0 {
            return Err(ParamError::ZeroSize(width, height));
        }
        let view = View { projection: Projection::Latlong, width, height, hfov: lon_span, vfov: None, rotation: DMat3::IDENTITY, intrinsics: None };
        Ok(Self { lens: Lens::equidistant(circle, fov), view, dual: None })
    }

    /// geometry.md §3's default output size for a circle of radius `radius` and a longitude span.
    pub fn default_size(radius: f64, lon_span: f64) -> (u32, u32) {
        let h = (2.0 * radius).round().max(1.0);
        let w = (h * lon_span / PI).round().max(1.0);
        (w as u32, h as u32)
    }

    /// The output size.
    pub fn output(&self) -> (u32, u32) {
        (self.view.width, self.view.height)
    }

    /// The chain for one output position (continuous coordinates): the source position it
    /// samples, or `None` where it gets the fill colour because the lens does not see its
    /// direction. (Positions outside the picture get the fill too: see [`Mapping::source_in`].)
    pub fn source_position(&self, out: DVec2) -> Option<DVec2> {
        self.lens.project(self.view.direction(out)?)
    }

    /// [`Mapping::source_position`] kept only inside a `width × height` picture (geometry.md §8's last
    /// rule): `x` in `[0, width]`, `y` in `[0, height]`.
    pub fn source_in(&self, out: DVec2, width: u32, height: u32) -> Option<DVec2> {
        self.source_position(out)
            .filter(|p| p.x >= 0.0 && p.y >= 0.0 && p.x <= f64::from(width) && p.y <= f64::from(height))
    }

    /// How far inside the lens's field the source of output position `out` lies, in source
    /// pixels, negative outside it: `R (1 - r)` for an ideal lens, and for a calibrated one the
    /// angle to `theta_max` times the picture's pixels a radian there. `None` where the view
    /// has no direction. Tests keep away from the rim with it.
    pub fn rim_distance(&self, out: DVec2) -> Option<f64> {
        let d = self.view.direction(out)?;
        let theta = d.truncate().length().atan2(d.z);
        Some(match &self.lens {
            Lens::Ideal { kind, circle, fov } => {
                let r = kind.radius(theta, *fov);
                let r = if *kind == crate::model::Ideal::Orthographic && theta > fov / 2.0 { 2.0 - r } else { r };
                circle.radius * (1.0 - r)
            }
            Lens::Calibrated { theta_max, .. } => {
                let at = |t: f64| {
                    let a = d.truncate().normalize_or(DVec2::X);
                    self.lens.project(DVec3::new(t.sin() * a.x, t.sin() * a.y, t.cos()))
                };
                let t = theta.min(theta_max - 1e-4).max(0.0);
                let scale = match (at(t), at(t + 1e-4)) {
                    (Some(p), Some(q)) => (q - p).length() / 1e-4,
                    _ => 0.0,
                };
                (theta_max - theta) * scale
            }
        })
    }

    /// The mapping in one line (for `-v`): the lens (both, for a dual frame) and the view.
    pub fn describe(&self) -> String {
        match &self.dual {
            None => format!("{}; {}", self.lens.describe(), self.view.describe()),
            Some(b) if b.eyes.is_some() => {
                let sides = if b.eyes.is_some_and(|e| e.front_left) { ("left", "right") } else { ("right", "left") };
                format!("stereo pair: the {} eye {}; the {} eye {}; {}, the eyes side by side", sides.0, self.lens.describe(), sides.1, b.lens.describe(), self.view.describe())
            }
            Some(b) => {
                let [y, p, r] = crate::model::angles(b.user_rotation());
                let gains = b.gains.map_or(String::new(), |g| format!(", gains {}", g.describe()));
                let [tf, tb] = b.turns.map(f64::to_degrees);
                let turns = if b.turns == [0.0; 2] { String::new() } else { format!(" (pictures turned {tf:.0},{tb:.0}° in the frame)") };
                format!(
                    "front: {}; back: {}, turned {:.3},{:.3},{:.3}°{turns}, blend {:.2}°{gains}; {}",
                    self.lens.describe(),
                    b.lens.describe(),
                    y.to_degrees(),
                    p.to_degrees(),
                    r.to_degrees(),
                    b.blend.to_degrees(),
                    self.view.describe()
                )
            }
        }
    }

    /// The chain of a dual-fisheye frame `width × height` for one output position: both
    /// lenses' source positions, each only inside its own half, and the blend's weight; `None`
    /// where neither lens sees it (or for a mapping of one lens).
    pub fn dual_source(&self, out: DVec2, width: u32, height: u32) -> Option<DualSource> {
        let split = f64::from(self.dual.as_ref()?.split);
        let (w, h) = (f64::from(width), f64::from(height));
        let within = |p: DVec2, x0: f64, x1: f64| p.x >= x0 && p.x <= x1 && p.y >= 0.0 && p.y <= h;
        self.dual_source_within(out, |p| within(p, 0.0, split), |p| within(p, split, w))
    }

    /// [`Mapping::dual_source`] with each lens's source kept where `front_ok` or `back_ok`
    /// holds of it (its half of the frame, or of a subsampled plane).
    pub fn dual_source_within(&self, out: DVec2, front_ok: impl Fn(DVec2) -> bool, back_ok: impl Fn(DVec2) -> bool) -> Option<DualSource> {
        let back = self.dual.as_ref()?;
        let d = self.view.direction(out)?;
        // A stereo pair's eyes each make their own half.
        let (front_side, back_side) = back.eyes.map_or((true, true), |e| (e.front_at(out), !e.front_at(out)));
        let front = self.lens.project(d).filter(|&p| front_side && front_ok(p));
        let back_pos = back.lens.project(back.direction(d)).filter(|&p| back_side && back_ok(p));
        let front_weight = match (front, back_pos) {
            (None, None) => return None,
            (Some(_), None) => 1.0,
            (None, Some(_)) => 0.0,
            (Some(_), Some(_)) => back.front_weight(d),
        };
        Some(DualSource { front, back: back_pos, front_weight })
    }

    /// The source position for the centre of output pixel `(col, row)`, or `None` where it
    /// gets the fill colour.
    pub fn source_of_pixel(&self, col: u32, row: u32) -> Option<DVec2> {
        self.source_position(DVec2::new(f64::from(col) + 0.5, f64::from(row) + 0.5))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::paper::*;
    use proptest::prelude::*;

    fn circle() -> impl Strategy<Value = Circle> {
        (-500.0..3000.0f64, -500.0..3000.0f64, 5.0..2000.0f64)
            .prop_map(|(cx, cy, r)| Circle::new(cx, cy, r))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// eq. 2's arcsin branches give the same angle as atan2 in every quadrant.
        #[test]
        fn branch_form_equals_atan2(u in -2.0..2.0f64, v in -2.0..2.0f64) {
            let r = (u * u + v * v).sqrt();
            prop_assume!(r > 1e-12);
            let a = phi_branch_form(u, v, r);
            let b = v.atan2(u);
            // atan2 returns pi for (u<0, v=+0) and the branch form gives pi as well; compare on
            // the circle so that -pi and pi are the same angle.
            let diff = (a - b).rem_euclid(2.0 * PI);
            prop_assert!(diff.min(2.0 * PI - diff) < 1e-9, "u={u} v={v}: {a} vs {b}");
        }

        /// The fisheye model and its inverse undo each other inside the picture.
        #[test]
        fn fisheye_round_trip(c in circle(), fov_deg in 10.0..360.0f64,
                              r in 0.0..1.0f64, phi in -PI..PI) {
            let fov = fov_deg.to_radians();
            let p = DVec2::new(c.cx + c.radius * r * phi.cos(), c.cy - c.radius * r * phi.sin());
            let d = fisheye_to_direction(&c, fov, p);
            prop_assert!((d.length() - 1.0).abs() < 1e-12);
            let (q, rr) = direction_to_fisheye(&c, fov, d);
            prop_assert!((rr - r).abs() < 1e-9);
            // acos loses digits where theta is near 0 or pi (the pole); measure in pixels.
            prop_assert!((q - p).length() < 1e-9 * c.radius.max(1.0) * 10.0,
                         "{p} -> {d} -> {q}");
        }

        /// The latitude-longitude mapping and its inverse undo each other.
        #[test]
        fn latlong_round_trip(w in 1u32..20000, h in 1u32..20000, fov_deg in 10.0..360.0f64,
                              fx in 0.001..0.999f64, fy in 0.001..0.999f64) {
            let view = LatLong { width: w, height: h, lon_span: fov_deg.to_radians().min(2.0 * PI) };
            let p = DVec2::new(fx * f64::from(w), fy * f64::from(h));
            let q = view.position(view.direction(p));
            prop_assert!((q - p).length() < 1e-9 * f64::from(w.max(h)), "{p} -> {q}");
        }

        /// An output pixel's centre maps to a source position whose forward image (fisheye model,
        /// then eq. 5) is that same pixel centre.
        #[test]
        fn pixel_centre_round_trip(c in circle(), fov_deg in 90.0..270.0f64,
                                   w in 16u32..4000, h in 16u32..4000,
                                   fx in 0.0..1.0f64, fy in 0.0..1.0f64) {
            let m = Mapping::new(c, fov_deg, Some((w, h))).unwrap();
            let col = ((fx * f64::from(w)) as u32).min(w - 1);
            let row = ((fy * f64::from(h)) as u32).min(h - 1);
            let centre = DVec2::new(f64::from(col) + 0.5, f64::from(row) + 0.5);
            let Some(src) = m.source_position(centre) else { return Ok(()) };
            // Keep away from the poles of the output (top and bottom rows), where longitude is
            // undefined and the forward image of a point is the whole row.
            prop_assume!(row > 0 && row < h - 1);
            let out = LatLong { width: w, height: h, lon_span: fov_deg.to_radians().min(2.0 * PI) };
            let back = out.position(fisheye_to_direction(&c, fov_deg.to_radians(), src));
            // Next to the poles a longitude's error moves x by 1 / sin(colatitude) times as
            // much (row 1 of 1829: 400x), so x is measured along the parallel: over 4 million
            // cases the worst was 9.2e-9 px this way (2.7e-6 px in plain x).
            let along = (back.x - centre.x).abs() * (centre.y / f64::from(h) * PI).sin();
            prop_assert!(along + (back.y - centre.y).abs() < 5e-8, "{centre} -> {src} -> {back}");
        }
    }

    #[test]
    fn axis_maps_to_centre_and_rim_to_edge() {
        let c = Circle::new(700.0, 400.0, 300.0);
        let m = Mapping::new(c, 180.0, None).unwrap();
        assert_eq!((m.view.width, m.view.height), (600, 600));
        // The optical axis (output centre) lands on the circle centre.
        let p = m.source_position(DVec2::new(300.0, 300.0)).unwrap();
        assert!((p - DVec2::new(700.0, 400.0)).length() < 1e-9);
        // 90° to the right on the horizon is the right end of the rim: x = cx + R.
        let p = m.source_position(DVec2::new(600.0 - 1e-9, 300.0)).unwrap();
        assert!((p - DVec2::new(1000.0, 400.0)).length() < 1e-6);
        assert!(m.source_position(DVec2::new(600.0 + 1e-6, 300.0)).is_none(), "past the rim");
        // Straight up is the top of the rim (v points up, y down).
        let p = m.source_position(DVec2::new(300.0, 0.0)).unwrap();
        assert!((p - DVec2::new(700.0, 100.0)).length() < 1e-9);
    }

    #[test]
    fn default_size_follows_the_span() {
        let c = Circle::new(0.0, 0.0, 100.0);
        let o = |fov| Mapping::new(c, fov, None).unwrap().view;
        assert_eq!((o(180.0).width, o(180.0).height), (200, 200));
        assert_eq!((o(270.0).width, o(270.0).height), (300, 200));
        assert_eq!((o(360.0).width, o(360.0).height), (400, 200));
    }

    #[test]
    fn refuses_bad_parameters() {
        let c = Circle::new(10.0, 10.0, 5.0);
        assert_eq!(Mapping::new(c, 0.0, None), Err(ParamError::Fov(0.0)));
        assert_eq!(Mapping::new(c, 360.5, None), Err(ParamError::Fov(360.5)));
        assert!(Mapping::new(c, 360.0, None).is_ok());
        assert!(Mapping::new(Circle::new(1.0, 1.0, 0.0), 180.0, None).is_err());
        assert!(Mapping::new(Circle::new(1.0, 1.0, -3.0), 180.0, None).is_err());
        assert!(Mapping::new(c, 180.0, Some((0, 10))).is_err());
    }

    #[test]
    fn circle_meets_image() {
        assert!(Circle::new(50.0, 50.0, 10.0).meets_image(100, 100));
        assert!(Circle::new(-5.0, 50.0, 10.0).meets_image(100, 100));
        assert!(!Circle::new(-15.0, 50.0, 10.0).meets_image(100, 100));
        // Off the corner: the box overlaps but the disc does not.
        assert!(!Circle::new(-8.0, -8.0, 10.0).meets_image(100, 100));
    }
}
