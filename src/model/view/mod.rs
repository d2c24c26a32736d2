//! Output projections and the view's rotation in f64 (geometry.md §9): an output pixel position to
//! the direction it looks along, in the camera frame, and back. Each projection is a unit of its
//! own, one file in this folder (`Unit`); `Projection::unit` registers them.

use std::f64::consts::PI;

use glam::{DMat3, DVec2, DVec3};

/// The output projections of geometry.md §9.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Projection {
    /// Equirectangular: longitude across, latitude down (the paper's eq. 5).
    Latlong,
    /// Rectilinear: straight lines stay straight.
    Perspective,
    /// Longitude across, a perspective height up.
    Cylindrical,
    /// Stereographic ("little planet" when turned to look down).
    Stereographic,
    /// Equidistant fisheye.
    Fisheye,
    /// A cubemap of six 90° faces, three by two in ffmpeg v360's `c3x2` order (`rludfb`: right,
    /// left, up; down, front, back), each face's own up its top.
    Cubemap,
    /// The cubemap's faces in a row, v360's `c6x1` (`--projection cubemap --cube-layout 6x1`).
    #[cfg_attr(feature = "cli", value(skip))]
    Cubemap6x1,
    /// The cubemap's faces in a column, v360's `c1x6` (`--cube-layout 1x6`).
    #[cfg_attr(feature = "cli", value(skip))]
    Cubemap1x6,
    /// Spherical Video V2's cubemap (its `cbmp` layout 0, `--cube-layout 3x2-sv3d`): the
    /// faces of `c3x2`, the up face's top towards the front and the down face's towards the
    /// back (v360's `c3x2` with `out_frot=002200`).
    #[cfg_attr(feature = "cli", value(skip))]
    CubemapSv3d,
    /// YouTube's equi-angular cubemap as v360's `eac` lays it out: left, front, right above;
    /// down, back, up below, turned; each face's angle even across it.
    Eac,
}

impl Projection {
    /// Every projection.
    pub const ALL: [Projection; 10] = [
        Projection::Latlong,
        Projection::Perspective,
        Projection::Cylindrical,
        Projection::Stereographic,
        Projection::Fisheye,
        Projection::Cubemap,
        Projection::Cubemap6x1,
        Projection::Cubemap1x6,
        Projection::CubemapSv3d,
        Projection::Eac,
    ];

    /// The projection's unit (its file in this folder): the one place each projection is
    /// registered.
    pub(crate) fn unit(self) -> &'static dyn Unit {
        match self {
            Projection::Latlong => &latlong::Latlong,
            Projection::Perspective => &perspective::Perspective,
            Projection::Cylindrical => &cylindrical::Cylindrical,
            Projection::Stereographic => &stereographic::Stereographic,
            Projection::Fisheye => &fisheye::Fisheye,
            Projection::Cubemap => &cubemap::C3X2,
            Projection::Cubemap6x1 => &cubemap::C6X1,
            Projection::Cubemap1x6 => &cubemap::C1X6,
            Projection::CubemapSv3d => &cubemap::SV3D,
            Projection::Eac => &eac::Eac,
        }
    }

    /// The `--projection` name.
    pub fn name(self) -> &'static str {
        self.unit().name()
    }

    /// A cubemap's faces across and down; `None` for the other projections.
    pub fn cube_faces(self) -> Option<(u32, u32)> {
        self.unit().cube_faces()
    }

    /// Whether `hfov` (radians) is allowed: (0, 180°) for perspective, (0, 360°) for
    /// stereographic, (0, 360°] for the others; a cubemap always spans the sphere.
    pub fn allows_hfov(self, hfov: f64) -> bool {
        self.cube_faces().is_none() && (self.unit().hfov().1)(hfov)
    }

    /// Whether the projection takes `--vfov` (latlong and cylindrical) and which values:
    /// (0, 180°] for latlong, (0, 180°) for cylindrical (a perspective height).
    pub fn allows_vfov(self, vfov: f64) -> Option<bool> {
        self.unit().vfov().map(|(_, allows)| allows(vfov))
    }

    /// The shader's code of the projection (the `PROJECTION` pipeline constant; the table is
    /// `gpu::codes::PROJECTION`).
    pub fn code(self) -> u32 {
        self.unit().code()
    }
}

mod cubemap;
mod cylindrical;
mod eac;
mod fisheye;
mod latlong;
mod perspective;
mod stereographic;

/// One output projection, a unit of its own (one file in this folder): its f64 model (an
/// output position to the direction it looks along in the view's own frame, and back), its
/// name, its fields of view and default size, and its numbers for the GPU's uniform block (its
/// WGSL function is `shaders/projections/NAME.wgsl`). A new projection implements this, gets a
/// variant of [`Projection`] and its line in [`Projection::unit`] (its registration), a name in
/// `gpu::codes::PROJECTION` and its WGSL file.
pub(crate) trait Unit: Sync {
    /// The `--projection` name.
    fn name(&self) -> &'static str;
    /// Its shader code (a name of `gpu::codes::PROJECTION`, looked up when this compiles).
    fn code(&self) -> u32;
    /// A cubemap's faces across and down.
    fn cube_faces(&self) -> Option<(u32, u32)> {
        None
    }
    /// `--hfov`'s range in words, and whether an `hfov` (radians) lies in it.
    fn hfov(&self) -> Range {
        ("(0, 360]", |h| h > 0.0 && h <= 2.0 * PI)
    }
    /// `--vfov`'s range in words and its test, where the projection takes one.
    fn vfov(&self) -> Option<Range> {
        None
    }
    /// Whether its width spans longitude (latlong, cylindrical): its default span is the
    /// lens's field of view, and a dual pair's the whole 360°.
    fn spans_longitude(&self) -> bool {
        false
    }
    /// The span without `--hfov`, for a lens of field of view `alpha`: a cubemap's the sphere,
    /// a span of longitude the lens's field (up to 360°), else 180°.
    fn default_hfov(&self, alpha: f64) -> f64 {
        match (self.cube_faces(), self.spans_longitude()) {
            (Some(_), _) => 2.0 * PI,
            (None, true) => alpha.min(2.0 * PI),
            (None, false) => PI,
        }
    }
    /// The size without `--size`, for a lens whose image circle is `r` px for a field of view
    /// `alpha`: a cubemap's faces of 90° at the lens's own scale at its centre; a span of
    /// longitude `H = 2 r vfov / 180°` (the circle's diameter at 180°) and `W = H hfov / vfov`;
    /// else a square of the circle's diameter.
    fn default_size(&self, r: f64, alpha: f64, hfov: f64, vfov: Option<f64>) -> (u32, u32) {
        match (self.cube_faces(), self.spans_longitude()) {
            (Some((cols, rows)), _) => {
                let face = (r * (PI / 2.0) / (alpha / 2.0)).round().max(1.0) as u32;
                (cols * face, rows * face)
            }
            (None, true) => {
                let v = vfov.unwrap_or(PI);
                let h = (2.0 * r * v / PI).round().max(1.0);
                let w = (h * hfov / v).round().max(1.0);
                (w as u32, h as u32)
            }
            (None, false) => {
                let s = (2.0 * r).round().max(1.0) as u32;
                (s, s)
            }
        }
    }
    /// A size the projection cannot take, in words (a cubemap's sides not whole faces).
    fn check_size(&self, _w: u32, _h: u32) -> Result<(), String> {
        Ok(())
    }
    /// The direction (not normalised) that output position `p` looks along in the view's own
    /// frame, or `None` where the projection has no direction (outside a fisheye disc).
    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3>;
    /// The output position of view-frame direction `v` (unit).
    fn position(&self, view: &View, v: DVec3) -> Option<DVec2>;
    /// Its part of the uniform block (`proj`).
    fn uniforms(&self, view: &View) -> glam::Vec4;
}

/// A field of view's range in words, and its test (radians).
pub(crate) type Range = (&'static str, fn(f64) -> bool);

/// The direction at angle `t(ρ)` from the view's axis towards output position `p`, `ρ` its
/// distance from the view's centre (the radial projections).
fn radial_direction(view: &View, p: DVec2, t: impl Fn(f64) -> f64) -> DVec3 {
    let (w, h) = (f64::from(view.width), f64::from(view.height));
    let q = DVec2::new(p.x - w / 2.0, h / 2.0 - p.y);
    let rho = q.length();
    let t = t(rho);
    let a = if rho > 0.0 { q / rho } else { DVec2::ZERO };
    DVec3::new(t.sin() * a.x, t.sin() * a.y, t.cos())
}

/// The output position at radius `ρ(t)` from the view's centre towards view-frame direction
/// `v`, `t` its angle from the axis (the radial projections).
fn radial_position(view: &View, v: DVec3, rho: impl Fn(f64) -> f64) -> DVec2 {
    let (w, h) = (f64::from(view.width), f64::from(view.height));
    let t = v.truncate().length().atan2(v.z);
    let n = v.truncate().length();
    let a = if n > 0.0 { v.truncate() / n } else { DVec2::ZERO };
    let q = a * rho(t);
    DVec2::new(q.x + w / 2.0, h / 2.0 - q.y)
}

/// geometry.md §9's rotation `Ry(yaw) · Rx(pitch) · Rz(roll)`, angles in radians.
pub fn rotation(yaw: f64, pitch: f64, roll: f64) -> DMat3 {
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    // Columns (glam is column-major): the matrices of geometry.md §9 written row by row, transposed.
    let ry = DMat3::from_cols(DVec3::new(cy, 0.0, -sy), DVec3::Y, DVec3::new(sy, 0.0, cy));
    let rx = DMat3::from_cols(DVec3::X, DVec3::new(0.0, cp, -sp), DVec3::new(0.0, sp, cp));
    let rz = DMat3::from_cols(DVec3::new(cr, sr, 0.0), DVec3::new(-sr, cr, 0.0), DVec3::Z);
    ry * rx * rz
}

/// The yaw, pitch and roll (radians) of a rotation made by [`rotation`]: its inverse.
pub fn angles(r: DMat3) -> [f64; 3] {
    // geometry.md §9's pitch turns up, a negative turn about +x in glam's convention.
    let (yaw, pitch, roll) = r.to_euler(glam::EulerRot::YXZ);
    [yaw, -pitch, roll]
}

/// An output picture: projection, size, spans and the view's rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// The projection.
    pub projection: Projection,
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Horizontal field of view (radians).
    pub hfov: f64,
    /// Vertical field of view (radians): latlong's span (default pi), cylindrical's when given.
    pub vfov: Option<f64>,
    /// View to camera: `d_cam = rotation · d_view`.
    pub rotation: DMat3,
    /// A perspective view with a camera matrix of its own instead of `hfov` (a calibrated
    /// lens's, kept where no `--hfov` is given, as OpenCV's `initUndistortRectifyMap(K, D, I, K)`).
    pub intrinsics: Option<Intrinsics>,
}

/// A pinhole camera matrix in our output pixels: focal lengths, skew (`K[0][1]`) and the
/// principal point's position (geometry.md §1 coordinates: a calibration's `cx + 0.5`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, px.
    pub fx: f64,
    /// Focal length along y, px.
    pub fy: f64,
    /// `K[0][1]`.
    pub skew: f64,
    /// The principal point, x.
    pub cx: f64,
    /// The principal point, y.
    pub cy: f64,
}

impl Intrinsics {
    /// The perspective view's linear map from output position to direction:
    /// `d = ((p.x - ox) a + (p.y - oy) b, -(p.y - oy) c, 1)`, as `(a, b, c, ox, oy)`; for a
    /// plain view of width `w`, height `h` and span `hfov` this is `(s, 0, s, w/2, h/2)`.
    pub fn linear(&self) -> [f64; 5] {
        [1.0 / self.fx, -self.skew / (self.fx * self.fy), 1.0 / self.fy, self.cx, self.cy]
    }
}

impl View {
    /// The direction (not normalised) output position `p` looks along in the view's own frame,
    /// or `None` where the projection has no direction (outside a fisheye disc).
    pub fn view_direction(&self, p: DVec2) -> Option<DVec3> {
        self.projection.unit().direction(self, p)
    }

    /// The camera-frame direction (unit) of output position `p`.
    pub fn direction(&self, p: DVec2) -> Option<DVec3> {
        self.view_direction(p).map(|d| (self.rotation * d).normalize())
    }

    /// The output position of camera-frame direction `d` (the inverse of [`View::direction`]):
    /// for tests, and an EAC video's mesh (`crate::spherical`).
    pub fn position(&self, d: DVec3) -> Option<DVec2> {
        let v = (self.rotation.transpose() * d).normalize();
        self.projection.unit().position(self, v)
    }

    /// One line for `-v`.
    pub fn describe(&self) -> String {
        let vfov = self.vfov.map_or(String::new(), |v| format!(" x {}", degrees(v)));
        match &self.intrinsics {
            Some(k) => format!(
                "{} view {}x{} with camera matrix (fx {:.2}, fy {:.2}, centre {:.2}, {:.2})",
                self.projection.name(),
                self.width,
                self.height,
                k.fx,
                k.fy,
                k.cx,
                k.cy
            ),
            None => format!("{} view {}x{}, {}{vfov}", self.projection.name(), self.width, self.height, degrees(self.hfov)),
        }
    }
}

/// An angle for messages: degrees to two decimals, without trailing zeros (`120°`, `92.5°`),
/// not the last bits of its trip through radians (`119.99999999999999°`).
pub(crate) fn degrees(rad: f64) -> String {
    let s = format!("{:.2}", rad.to_degrees());
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{}°", if s == "-0" { "0" } else { s })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn degrees_for_messages() {
        let d = |deg: f64| degrees(deg.to_radians());
        assert_eq!([d(120.0), d(92.5), d(190.0), d(0.0), d(-0.001), d(-12.3), d(1e-3)], ["120°", "92.5°", "190°", "0°", "0°", "-12.3°", "0°"]);
        assert_eq!(degrees(120f64.to_radians() - 1e-15), "120°");
    }

    #[test]
    fn rotation_signs() {
        let deg = f64::to_radians;
        // +yaw looks right, +pitch looks up, +roll turns the view counter-clockwise.
        let yaw = rotation(deg(30.0), 0.0, 0.0) * DVec3::Z;
        assert!(yaw.x > 0.0 && yaw.y.abs() < 1e-15);
        let pitch = rotation(0.0, deg(30.0), 0.0) * DVec3::Z;
        assert!(pitch.y > 0.0 && pitch.x.abs() < 1e-15);
        // Rolled counter-clockwise, the view's up (+y) leans to the camera's left (-x).
        let roll = rotation(0.0, 0.0, deg(30.0)) * DVec3::Y;
        assert!(roll.x < 0.0 && (roll.y - deg(30.0).cos()).abs() < 1e-15);
        // geometry.md §9's Ry entry by entry.
        let r = rotation(0.3, 0.0, 0.0);
        assert!((r.row(0) - DVec3::new(0.3f64.cos(), 0.0, 0.3f64.sin())).length() < 1e-15);
        assert!((r.row(2) - DVec3::new(-0.3f64.sin(), 0.0, 0.3f64.cos())).length() < 1e-15);
    }

    /// `angles` undoes `rotation`, each sign included.
    #[test]
    fn angles_undo_rotation() {
        for ypr in [[3.0f64, -2.0, 1.5], [-40.0, 25.0, -70.0], [0.0, 0.0, 0.0]] {
            let [y, p, r] = ypr.map(f64::to_radians);
            let back = angles(rotation(y, p, r));
            for (a, b) in back.iter().zip([y, p, r]) {
                assert!((a - b).abs() < 1e-12, "{ypr:?}: {back:?}");
            }
        }
    }

    #[test]
    fn latlong_at_180_is_spec_section_3() {
        let v = View { projection: Projection::Latlong, width: 400, height: 300, hfov: 3.0, vfov: None, rotation: DMat3::IDENTITY, intrinsics: None };
        let old = crate::model::LatLong { width: 400, height: 300, lon_span: 3.0 };
        for p in [DVec2::new(0.5, 0.5), DVec2::new(123.5, 77.5), DVec2::new(399.5, 299.5)] {
            assert!((v.direction(p).unwrap() - old.direction(p)).length() < 1e-12);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1000))]

        /// Every projection, turned: position -> direction -> position.
        #[test]
        fn projections_round_trip(which in 0usize..9, hfov_deg in 10.0..350.0f64, vfov_deg in prop::option::of(10.0..175.0f64),
                                  yaw in -3.0..3.0f64, pitch in -1.5..1.5f64, roll in -3.0..3.0f64,
                                  fx in 0.02..0.98f64, fy in 0.02..0.98f64) {
            let projection = Projection::ALL[which];
            let cube = projection.cube_faces().is_some();
            let hfov = if cube { 2.0 * PI } else { hfov_deg.to_radians() };
            prop_assume!(cube || projection.allows_hfov(hfov));
            // The equi-angular cubemap's 2-pixel padding runs on linearly, outside the faces.
            let (px, py) = (fx * 640.0, fy * 480.0);
            prop_assume!(projection != Projection::Eac || ((px - 2.5).min(637.5 - px) > 0.0 && (py % 240.0 - 2.5).min(237.5 - py % 240.0) > 0.0));
            let vfov = vfov_deg.map(f64::to_radians).filter(|_| projection.allows_vfov(1.0).is_some());
            let v = View { projection, width: 640, height: 480, hfov, vfov, rotation: rotation(yaw, pitch, roll), intrinsics: None };
            let p = DVec2::new(fx * 640.0, fy * 480.0);
            let Some(d) = v.direction(p) else { return Ok(()) };
            let q = v.position(d).unwrap();
            prop_assert!((q - p).length() < 1e-6, "{projection:?}: {p} -> {d} -> {q}");
        }
    }
}
