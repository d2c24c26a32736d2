//! A camera's digital lens (geometry.md §8): GoPro's SuperView and HyperView, which stretch the
//! sensor's 4:3 (or 8:7) wide picture non-linearly into a 16:9 frame, the centre least and the
//! sides most. The lens itself is Kannala-Brandt; the stretch is applied after it. The
//! stretches are Gyroflow's fits of what the cameras do (its distortion models
//! `gopro_superview`, `gopro6_superview` and `gopro_hyperview`, the lens-profile database's
//! `digital_lens`): in coordinates normalised to the recorded frame, `(x, y) = ((u - ox) / W,
//! (v - oy) / H)` about its centre, a map `S` from the recorded frame to the wide picture
//! (its x in units of the frame's width over `aspect`: 4/3 for SuperView, 14/9 for HyperView, 1
//! for the HERO6's SuperView, whose fit includes it). `S` is a fit over the frame, `[-0.5,
//! 0.5]²`; past it the map goes on with slope 1 from the frame's edge, as Gyroflow's, so that
//! a position off the frame stays off it.

use glam::{DVec2, DVec3, Vec4};

use super::{ours, resized, Calibrated, KannalaBrandt, Model};

/// Which stretch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stretch {
    /// GoPro SuperView (HERO5, HERO7 and later; `gopro_superview`).
    SuperView,
    /// The HERO6 Black's SuperView (`gopro6_superview`).
    SuperView6,
    /// GoPro HyperView (HERO11 and later, from the 8:7 sensor; `gopro_hyperview`).
    HyperView,
}

impl Stretch {
    /// Every stretch, in the order of their shader codes.
    pub const ALL: [Stretch; 3] = [Stretch::SuperView, Stretch::SuperView6, Stretch::HyperView];

    /// The stretch of a Gyroflow profile's `digital_lens`.
    pub fn from_gyroflow(name: &str) -> Option<Self> {
        match name {
            "gopro_superview" => Some(Stretch::SuperView),
            "gopro6_superview" => Some(Stretch::SuperView6),
            "gopro_hyperview" => Some(Stretch::HyperView),
            _ => None,
        }
    }

    /// Gyroflow's name of it.
    pub fn gyroflow_name(self) -> &'static str {
        match self {
            Stretch::SuperView => "gopro_superview",
            Stretch::SuperView6 => "gopro6_superview",
            Stretch::HyperView => "gopro_hyperview",
        }
    }

    /// The frame's width over the wide picture's unit of x.
    pub fn aspect(self) -> f64 {
        match self {
            Stretch::SuperView => 4.0 / 3.0,
            Stretch::SuperView6 => 1.0,
            Stretch::HyperView => 14.0 / 9.0,
        }
    }

    /// The aspect ratio of the sensor's picture it stretches, as Gyroflow tells a profile
    /// calibrated on it (`(100 w / h) as int`: 133 for 4:3, 114 for 8:7), and how much wider the
    /// frame is.
    pub fn widening(self) -> (u32, f64) {
        match self {
            Stretch::SuperView | Stretch::SuperView6 => (133, 4.0 / 3.0),
            Stretch::HyperView => (114, 14.0 / 9.0),
        }
    }

    /// `S` inside the frame and its Jacobian `[[dSx/dx, dSx/dy], [dSy/dx, dSy/dy]]`.
    fn inside(self, p: DVec2) -> (DVec2, [[f64; 2]; 2]) {
        let (x, y) = (p.x, p.y);
        let (x2, y2) = (x * x, y * y);
        match self {
            Stretch::SuperView => {
                let (a0, a1, a2) = (1.2100393, -1.2758402, 1.7751845);
                let (b0, b1, b2) = (0.9364505, 0.4465308, -0.7683315);
                let (c0, c1, c2) = (-0.3574087, 1.1584653, 0.3529348);
                let sx = x * (a0 + x2 * (a1 + x2 * a2));
                let sy = y * (b0 + (b1 + b2 * y2) * y2 + (c0 + c1 * y2 + c2 * x2) * x2);
                let dxx = a0 + x2 * (3.0 * a1 + 5.0 * a2 * x2);
                let dyy = b0 + 3.0 * b1 * y2 + 5.0 * b2 * y2 * y2 + c0 * x2 + 3.0 * c1 * y2 * x2 + c2 * x2 * x2;
                let dyx = y * x * (2.0 * c0 + 2.0 * c1 * y2 + 4.0 * c2 * x2);
                (DVec2::new(sx, sy), [[dxx, 0.0], [dyx, dyy]])
            }
            Stretch::SuperView6 => {
                let k = 0.943396;
                let x1 = x * (1.0 - 0.48 * x.abs());
                let sx = k * x1 * (1.0 + 0.157895 * x1.abs());
                let sy = k * y * (1.0 + 0.12 * y.abs());
                let dxx = k * (1.0 + 2.0 * 0.157895 * x1.abs()) * (1.0 - 0.96 * x.abs());
                let dyy = k * (1.0 + 0.24 * y.abs());
                (DVec2::new(sx, sy), [[dxx, 0.0], [0.0, dyy]])
            }
            Stretch::HyperView => {
                let h = [1.5805143, -8.1668825, 74.5198746, -451.5002441, 1551.2922363, -2735.5422363, 1923.1572266];
                let g = -0.1086027;
                let (e0, e1, e2, e3) = (1.0238225, -0.1025671, -0.2639930, 0.2979266);
                // q(x²) and its derivative in x².
                let q = h.iter().rev().fold(0.0, |acc, c| acc * x2 + c);
                let dq = h.iter().enumerate().skip(1).rev().fold(0.0, |acc, (i, c)| acc * x2 + i as f64 * c);
                let sx = x * (q + g * y2);
                let sy = y * (e0 + e1 * y2 + x2 * (e2 + e3 * x2));
                let dxx = q + 2.0 * x2 * dq + g * y2;
                let dxy = 2.0 * g * x * y;
                let dyy = e0 + 3.0 * e1 * y2 + x2 * (e2 + e3 * x2);
                let dyx = y * x * (2.0 * e2 + 4.0 * e3 * x2);
                (DVec2::new(sx, sy), [[dxx, dxy], [dyx, dyy]])
            }
        }
    }

    /// `S(p)`: a recorded frame's normalised position to the wide picture's, and its Jacobian;
    /// past the frame's edge the map goes on with slope 1.
    pub fn apply(self, p: DVec2) -> (DVec2, [[f64; 2]; 2]) {
        let c = p.clamp(DVec2::splat(-0.5), DVec2::splat(0.5));
        let (s, j) = self.inside(c);
        let (ix, iy) = (f64::from(u8::from(c.x == p.x)), f64::from(u8::from(c.y == p.y)));
        (s + (p - c), [[j[0][0] * ix + (1.0 - ix), j[0][1] * iy], [j[1][0] * ix, j[1][1] * iy + (1.0 - iy)]])
    }

    /// The recorded frame's normalised position whose wide position is `t`: Newton's method
    /// from `seed`.
    pub fn invert(self, t: DVec2, seed: DVec2) -> Option<DVec2> {
        let mut p = seed;
        for _ in 0..60 {
            let (s, j) = self.apply(p);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det <= 0.0 {
                return None;
            }
            let r = s - t;
            let step = DVec2::new(j[1][1] * r.x - j[0][1] * r.y, j[0][0] * r.y - j[1][0] * r.x) / det;
            p -= step;
            if step.length() < 1e-15 {
                break;
            }
        }
        ((self.apply(p).0 - t).length() < 1e-12).then_some(p)
    }
}

/// A Kannala-Brandt lens seen through a camera's digital lens, in the calibration tool's
/// pixels of the recorded frame (integer centres).
#[derive(Debug, Clone, PartialEq)]
pub struct Digital {
    /// The lens, imaging into the frame before the stretch: its principal point at the
    /// frame's centre, its focal lengths in pixels of the frame.
    pub lens: KannalaBrandt,
    /// The stretch.
    pub stretch: Stretch,
    /// The recorded frame's width and height (px) that normalise positions.
    pub frame: [f64; 2],
    /// The frame's centre (px, integer centres), about which it stretches.
    pub centre: [f64; 2],
}

impl Digital {
    /// A frame's position (tool pixels) normalised to it.
    fn normalised(&self, p: DVec2) -> DVec2 {
        (p - DVec2::from(self.centre)) / DVec2::from(self.frame)
    }

    fn pixel(&self, n: DVec2) -> DVec2 {
        DVec2::from(self.centre) + n * DVec2::from(self.frame)
    }
}

impl Calibrated for Digital {
    const NAME: &'static str = "Kannala-Brandt";
    const CODE: u32 = crate::gpu::codes::code(&crate::gpu::codes::LENS, "LENS_DIGITAL");
    const PRINCIPAL_POINT: &'static str = "cx, cy";
    const SHAPE: &'static str = "the distortion coefficients k1..k4";

    fn scaled(&self, sx: f64, sy: f64) -> Self {
        Self {
            lens: self.lens.scaled(sx, sy),
            stretch: self.stretch,
            frame: [self.frame[0] * sx, self.frame[1] * sy],
            centre: [resized(self.centre[0], sx), resized(self.centre[1], sy)],
        }
    }

    fn shifted(&self, dx: f64) -> Self {
        Self { lens: self.lens.shifted(dx), centre: [self.centre[0] + dx, self.centre[1]], ..self.clone() }
    }

    /// The lens's position, normalised, the stretch's aspect applied, then `S` inverted from
    /// the unstretched position (inside the frame wherever the answer is).
    fn project_raw(&self, d: DVec3) -> Option<DVec2> {
        let n = self.normalised(self.lens.project_raw(d)?);
        let t = DVec2::new(n.x * self.stretch.aspect(), n.y);
        Some(self.pixel(self.stretch.invert(t, n)?))
    }

    fn unproject_raw(&self, p: DVec2) -> Option<DVec3> {
        let s = self.stretch.apply(self.normalised(p)).0;
        self.lens.unproject_raw(self.pixel(DVec2::new(s.x / self.stretch.aspect(), s.y)))
    }

    fn theta_max(&self) -> f64 {
        self.lens.theta_max()
    }

    fn numbers(&self) -> Vec<f64> {
        let mut n = self.lens.numbers();
        n.extend(self.frame.into_iter().chain(self.centre));
        n
    }

    fn check(&self) -> Result<(), String> {
        if !(self.frame[0] > 0.0 && self.frame[1] > 0.0) {
            return Err("the frame's size must be positive".into());
        }
        self.lens.check()
    }

    /// The lens's own (the view of the picture before the stretch).
    fn pinhole(&self) -> Option<[f64; 5]> {
        self.lens.pinhole()
    }

    /// As [`KannalaBrandt`]'s, with `lens2` z, w the stretch's code (its index in
    /// [`Stretch::ALL`]) and aspect, `coef[1]` the frame's centre (our pixels) and size.
    fn uniforms(&self, theta_max: f32) -> (Vec4, Vec4, [Vec4; 4]) {
        let (lens, mut lens2, mut coef) = self.lens.uniforms(theta_max);
        let code = Stretch::ALL.iter().position(|s| *s == self.stretch).expect("every stretch is in ALL");
        lens2.z = code as f32;
        lens2.w = self.stretch.aspect() as f32;
        coef[1] = Vec4::new(ours(self.centre[0]), ours(self.centre[1]), self.frame[0] as f32, self.frame[1] as f32);
        (lens, lens2, coef)
    }
}

impl From<Digital> for Model {
    fn from(m: Digital) -> Self {
        Model::Digital(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `S` against Gyroflow's formulas written out at a few points, its Jacobian against
    /// differences, and `S` increasing along each axis over the whole frame (so that it has
    /// one inverse).
    #[test]
    fn the_stretches_are_gyroflows() {
        // SuperView at (0.5, 0): 0.5 (1.2100393 - 1.2758402 / 4 + 1.7751845 / 16).
        let (s, _) = Stretch::SuperView.apply(DVec2::new(0.5, 0.0));
        assert!((s.x - 0.5 * (1.2100393 - 1.2758402 / 4.0 + 1.7751845 / 16.0)).abs() < 1e-15 && s.y == 0.0);
        // The HERO6's at (0.5, 0.5): x 0.5 * 0.76 = 0.38, then 0.943396 * 0.38 (1 + 0.157895 * 0.38).
        let (s, _) = Stretch::SuperView6.apply(DVec2::new(0.5, 0.5));
        assert!((s.x - 0.943396 * 0.38 * (1.0 + 0.157895 * 0.38)).abs() < 1e-15 && (s.y - 0.943396 * 0.5 * 1.06).abs() < 1e-15);
        // Past the frame, slope 1.
        let (a, _) = Stretch::HyperView.apply(DVec2::new(0.5, 0.1));
        let (b, j) = Stretch::HyperView.apply(DVec2::new(0.7, 0.1));
        assert!((b.x - a.x - 0.2).abs() < 1e-12 && (b.y - a.y).abs() < 1e-12 && j[0][0] == 1.0);
        for stretch in Stretch::ALL {
            for i in -10..=10 {
                for k in -10..=10 {
                    let p = DVec2::new(f64::from(i) / 20.5, f64::from(k) / 20.5);
                    let (_, j) = stretch.apply(p);
                    let h = 1e-6;
                    let dx = (stretch.apply(p + DVec2::X * h).0 - stretch.apply(p - DVec2::X * h).0) / (2.0 * h);
                    let dy = (stretch.apply(p + DVec2::Y * h).0 - stretch.apply(p - DVec2::Y * h).0) / (2.0 * h);
                    let off = [(j[0][0] - dx.x), (j[1][0] - dx.y), (j[0][1] - dy.x), (j[1][1] - dy.y)].map(f64::abs);
                    assert!(off.iter().all(|e| *e < 1e-6), "{stretch:?} at {p}: {j:?} against {dx} {dy}");
                    assert!(j[0][0] > 0.0 && j[1][1] > 0.0, "{stretch:?} at {p}: {j:?}");
                }
            }
        }
    }

    /// The stretch fills the frame with the sensor's picture: the wide picture's edges (x
    /// ±0.5 of its own width, the frame's over the widening; y ±0.5) land on the recorded
    /// frame's edges, to 1 % (the HERO6's fit leaves 0.9 % at the sides).
    #[test]
    fn the_sensor_fills_the_frame() {
        for stretch in Stretch::ALL {
            let widening = stretch.widening().1;
            for n in [DVec2::new(0.5 / widening, 0.0), DVec2::new(-0.5 / widening, 0.0), DVec2::new(0.0, 0.5), DVec2::new(0.0, -0.5)] {
                let p = stretch.invert(DVec2::new(n.x * stretch.aspect(), n.y), n).unwrap();
                let edge = if n.x != 0.0 { p.x.abs() } else { p.y.abs() };
                assert!((edge - 0.5).abs() < 0.01, "{stretch:?}: the picture's edge {n} lands at {p}");
            }
        }
    }

    fn hero() -> Digital {
        let lens = KannalaBrandt { fx: 1780.0, fy: 1779.0, skew: 0.0, cx: 2655.5, cy: 1493.5, k: [0.05, 0.01, -0.002, 0.0005] };
        Digital { lens, stretch: Stretch::SuperView, frame: [5312.0, 2988.0], centre: [2655.5, 1493.5] }
    }

    /// Project and unproject undo each other over the frame, and the frame's centre is the
    /// lens's axis.
    #[test]
    fn a_digital_lens_round_trip() {
        for stretch in Stretch::ALL {
            let m = Digital { stretch, ..hero() };
            assert!((m.project_raw(DVec3::Z).unwrap() - DVec2::new(2655.5, 1493.5)).length() < 1e-9);
            let mut worst = 0f64;
            for j in (0..2988).step_by(97) {
                for i in (0..5312).step_by(101) {
                    let p = DVec2::new(f64::from(i), f64::from(j));
                    let q = m.project_raw(m.unproject_raw(p).unwrap()).unwrap();
                    worst = worst.max((q - p).length());
                }
            }
            assert!(worst < 1e-8, "{stretch:?}: {worst} px");
        }
    }

    /// Scaled to another size, a direction lands on the same fraction of the frame.
    #[test]
    fn a_digital_lens_scales_with_its_frame() {
        let m = hero();
        let d = DVec3::new(0.5, -0.3, 0.7);
        let p = m.project_raw(d).unwrap() + DVec2::splat(0.5);
        let q = m.scaled(1920.0 / 5312.0, 1080.0 / 2988.0).project_raw(d).unwrap() + DVec2::splat(0.5);
        assert!((q - p * DVec2::new(1920.0 / 5312.0, 1080.0 / 2988.0)).length() < 1e-9, "{p} {q}");
    }
}
