//! Output projections and the view's rotation in f64 (geometry.md §9): an output pixel position to
//! the direction it looks along, in the camera frame, and back.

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

    /// The `--projection` name.
    pub fn name(self) -> &'static str {
        match self {
            Projection::Latlong => "latlong",
            Projection::Perspective => "perspective",
            Projection::Cylindrical => "cylindrical",
            Projection::Stereographic => "stereographic",
            Projection::Fisheye => "fisheye",
            Projection::Cubemap => "cubemap",
            Projection::Cubemap6x1 => "cubemap 6x1",
            Projection::Cubemap1x6 => "cubemap 1x6",
            Projection::CubemapSv3d => "cubemap 3x2-sv3d",
            Projection::Eac => "eac",
        }
    }

    /// A cubemap's faces across and down; `None` for the other projections.
    pub fn cube_faces(self) -> Option<(u32, u32)> {
        match self {
            Projection::Cubemap | Projection::CubemapSv3d | Projection::Eac => Some((3, 2)),
            Projection::Cubemap6x1 => Some((6, 1)),
            Projection::Cubemap1x6 => Some((1, 6)),
            _ => None,
        }
    }

    /// Whether `hfov` (radians) is allowed: (0, 180°) for perspective, (0, 360°) for
    /// stereographic, (0, 360°] for the others.
    pub fn allows_hfov(self, hfov: f64) -> bool {
        match self {
            // A cubemap always spans the sphere.
            _ if self.cube_faces().is_some() => false,
            Projection::Perspective => hfov > 0.0 && hfov < PI,
            Projection::Stereographic => hfov > 0.0 && hfov < 2.0 * PI,
            _ => hfov > 0.0 && hfov <= 2.0 * PI,
        }
    }

    /// Whether the projection takes `--vfov` (latlong and cylindrical) and which values:
    /// (0, 180°] for latlong, (0, 180°) for cylindrical (a perspective height).
    pub fn allows_vfov(self, vfov: f64) -> Option<bool> {
        match self {
            Projection::Latlong => Some(vfov > 0.0 && vfov <= PI),
            Projection::Cylindrical => Some(vfov > 0.0 && vfov < PI),
            _ => None,
        }
    }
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

/// A cube face's direction (our frame) at the face's own `u` (right) and `v` (down) in
/// [-1, 1]: faces 0-5 right, left, up, down, front, back, oriented as ffmpeg v360's (whose
/// frame has z backward).
fn cube_face(face: usize, u: f64, v: f64) -> DVec3 {
    match face {
        0 => DVec3::new(1.0, -v, -u),
        1 => DVec3::new(-1.0, -v, u),
        2 => DVec3::new(u, 1.0, v),
        3 => DVec3::new(u, -1.0, -v),
        4 => DVec3::new(u, -v, 1.0),
        _ => DVec3::new(-u, -v, -1.0),
    }
}

/// Whether face `face` of a cubemap in `projection` is turned a half turn from v360's `c3x2`
/// (V2's up and down faces).
fn half_turned(projection: Projection, face: usize) -> bool {
    projection == Projection::CubemapSv3d && (face == 2 || face == 3)
}

/// The inverse of [`cube_face`]: the face a direction meets and its `u`, `v` there.
fn cube_face_of(d: DVec3) -> (usize, f64, f64) {
    let a = d.abs();
    if a.x >= a.y && a.x >= a.z {
        if d.x > 0.0 { (0, -d.z / d.x, -d.y / d.x) } else { (1, -d.z / d.x, d.y / d.x) }
    } else if a.y >= a.z {
        if d.y > 0.0 { (2, d.x / d.y, d.z / d.y) } else { (3, -d.x / d.y, d.z / d.y) }
    } else if d.z > 0.0 {
        (4, d.x / d.z, -d.y / d.z)
    } else {
        (5, d.x / d.z, d.y / d.z)
    }
}

/// v360's `eac` at frame fractions `(u, v)` (pixel centres), with its 2-pixel padding (`pu`,
/// `pv` as fractions) at the frame's sides and at the top and bottom of each row, where the
/// face's coordinate runs on linearly instead of by its angle.
fn eac_direction(u: f64, v: f64, pu: f64, pv: f64) -> DVec3 {
    let mut uf = 3.0 * (u - pu) / (1.0 - 2.0 * pu);
    let u_face = if uf < 0.0 {
        uf -= 0.5;
        0.0
    } else if uf >= 3.0 {
        uf -= 2.5;
        2.0
    } else {
        let f = uf.floor();
        uf = uf - f - 0.5;
        f
    };
    let v_face = (v * 2.0).floor().clamp(0.0, 1.0);
    let vf = (v - pv - 0.5 * v_face) / (0.5 - 2.0 * pv) - 0.5;
    let angle = |t: f64| if (-0.5..0.5).contains(&t) { (PI / 2.0 * t).tan() } else { 2.0 * t };
    let (uf, vf) = (angle(uf), angle(vf));
    match (u_face + 3.0 * v_face) as usize {
        0 => DVec3::new(-1.0, -vf, uf),
        1 => DVec3::new(uf, -vf, 1.0),
        2 => DVec3::new(1.0, -vf, -uf),
        3 => DVec3::new(-vf, -1.0, -uf),
        4 => DVec3::new(-vf, uf, -1.0),
        _ => DVec3::new(-vf, 1.0, uf),
    }
}

/// The inverse of [`eac_direction`] inside the faces: the face and its tangent-domain `u`, `v`.
fn eac_face_of(d: DVec3) -> (usize, f64, f64) {
    let a = d.abs();
    if a.x >= a.y && a.x >= a.z {
        if d.x < 0.0 { (0, -d.z / d.x, d.y / d.x) } else { (2, -d.z / d.x, -d.y / d.x) }
    } else if a.y >= a.z {
        if d.y < 0.0 { (3, d.z / d.y, d.x / d.y) } else { (5, d.z / d.y, -d.x / d.y) }
    } else if d.z > 0.0 {
        (1, d.x / d.z, -d.y / d.z)
    } else {
        (4, -d.y / d.z, d.x / d.z)
    }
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
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let q = DVec2::new(p.x - w / 2.0, h / 2.0 - p.y);
        let rho = q.length();
        let lambda = (p.x / w - 0.5) * self.hfov;
        let radial = |t: f64| {
            let a = if rho > 0.0 { q / rho } else { DVec2::ZERO };
            DVec3::new(t.sin() * a.x, t.sin() * a.y, t.cos())
        };
        Some(match self.projection {
            Projection::Latlong => {
                let lat = (0.5 - p.y / h) * self.vfov.unwrap_or(PI);
                DVec3::new(lat.cos() * lambda.sin(), lat.sin(), lat.cos() * lambda.cos())
            }
            Projection::Perspective => match &self.intrinsics {
                Some(k) => {
                    let [a, b, c, ox, oy] = k.linear();
                    let (dx, dy) = (p.x - ox, p.y - oy);
                    DVec3::new(dx * a + dy * b, -dy * c, 1.0)
                }
                None => {
                    let f = (w / 2.0) / (self.hfov / 2.0).tan();
                    DVec3::new(q.x / f, q.y / f, 1.0)
                }
            },
            Projection::Cylindrical => {
                let height = match self.vfov {
                    Some(v) => (0.5 - p.y / h) * 2.0 * (v / 2.0).tan(),
                    None => q.y * self.hfov / w,
                };
                DVec3::new(lambda.sin(), height, lambda.cos())
            }
            Projection::Stereographic => {
                let fs = (w / 2.0) / (2.0 * (self.hfov / 4.0).tan());
                radial(2.0 * (rho / (2.0 * fs)).atan())
            }
            Projection::Fisheye => {
                if rho > w / 2.0 {
                    return None;
                }
                radial(rho / (w / 2.0) * self.hfov / 2.0)
            }
            Projection::Cubemap | Projection::Cubemap6x1 | Projection::Cubemap1x6 | Projection::CubemapSv3d => {
                let (cols, rows) = self.projection.cube_faces().expect("a cubemap");
                let (ew, eh) = (w / f64::from(cols), h / f64::from(rows));
                let (col, row) = ((p.x / ew).floor().clamp(0.0, f64::from(cols - 1)), (p.y / eh).floor().clamp(0.0, f64::from(rows - 1)));
                let (u, v) = (2.0 * (p.x - col * ew) / ew - 1.0, 2.0 * (p.y - row * eh) / eh - 1.0);
                let face = (col + f64::from(cols) * row) as usize;
                let (u, v) = if half_turned(self.projection, face) { (-u, -v) } else { (u, v) };
                cube_face(face, u, v)
            }
            Projection::Eac => eac_direction(p.x / w, p.y / h, 2.0 / w, 2.0 / h),
        })
    }

    /// The camera-frame direction (unit) of output position `p`.
    pub fn direction(&self, p: DVec2) -> Option<DVec3> {
        self.view_direction(p).map(|d| (self.rotation * d).normalize())
    }

    /// The output position of camera-frame direction `d` (the inverse of [`View::direction`]):
    /// for tests, and an EAC video's mesh (`crate::spherical`).
    pub fn position(&self, d: DVec3) -> Option<DVec2> {
        let v = (self.rotation.transpose() * d).normalize();
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let from_q = |q: DVec2| DVec2::new(q.x + w / 2.0, h / 2.0 - q.y);
        let lambda_x = |lambda: f64| (lambda / self.hfov + 0.5) * w;
        let radial = |rho: f64| {
            let n = v.truncate().length();
            let a = if n > 0.0 { v.truncate() / n } else { DVec2::ZERO };
            from_q(a * rho)
        };
        let t = v.truncate().length().atan2(v.z);
        Some(match self.projection {
            Projection::Latlong => {
                let lat = v.y.clamp(-1.0, 1.0).asin();
                DVec2::new(lambda_x(v.x.atan2(v.z)), (0.5 - lat / self.vfov.unwrap_or(PI)) * h)
            }
            Projection::Perspective => {
                if v.z <= 0.0 {
                    return None;
                }
                if let Some(k) = &self.intrinsics {
                    let (x, y) = (v.x / v.z, -v.y / v.z);
                    return Some(DVec2::new(k.fx * x + k.skew * y + k.cx, k.fy * y + k.cy));
                }
                let f = (w / 2.0) / (self.hfov / 2.0).tan();
                from_q(DVec2::new(v.x / v.z * f, v.y / v.z * f))
            }
            Projection::Cylindrical => {
                let n = v.x.hypot(v.z);
                let height = v.y / n;
                let y = match self.vfov {
                    Some(vf) => (0.5 - height / (2.0 * (vf / 2.0).tan())) * h,
                    None => h / 2.0 - height * w / self.hfov,
                };
                DVec2::new(lambda_x(v.x.atan2(v.z)), y)
            }
            Projection::Stereographic => {
                let fs = (w / 2.0) / (2.0 * (self.hfov / 4.0).tan());
                radial(2.0 * fs * (t / 2.0).tan())
            }
            Projection::Fisheye => radial(t / (self.hfov / 2.0) * (w / 2.0)),
            Projection::Cubemap | Projection::Cubemap6x1 | Projection::Cubemap1x6 | Projection::CubemapSv3d => {
                let (cols, rows) = self.projection.cube_faces().expect("a cubemap");
                let (face, u, vv) = cube_face_of(v);
                let (u, vv) = if half_turned(self.projection, face) { (-u, -vv) } else { (u, vv) };
                let (col, row) = (f64::from(face as u32 % cols), f64::from(face as u32 / cols));
                DVec2::new((col + (u + 1.0) / 2.0) * w / f64::from(cols), (row + (vv + 1.0) / 2.0) * h / f64::from(rows))
            }
            Projection::Eac => {
                let (face, uf, vf) = eac_face_of(v);
                let (u_face, v_face) = (f64::from(face as u32 % 3), f64::from(face as u32 / 3));
                let (ua, va) = (2.0 / PI * uf.atan() + 0.5, 2.0 / PI * vf.atan() + 0.5);
                let (u_pad, v_pad) = (2.0 / w, 2.0 / h);
                let u = (ua + u_face) * (1.0 - 2.0 * u_pad) / 3.0 + u_pad;
                let vv = va * (0.5 - 2.0 * v_pad) + v_pad + 0.5 * v_face;
                DVec2::new(u * w, vv * h)
            }
        })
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
