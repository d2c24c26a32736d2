//! Cubemaps of six 90° faces, as ffmpeg's v360 lays them out: `c3x2` (its default face order
//! `rludfb`: right, left, up; down, front, back, each face's own up its top), `c6x1` and `c1x6`
//! (the same faces in a row or a column), and Spherical Video V2's cubemap (its `cbmp` layout
//! 0: `c3x2` with the up face's top towards the front and the down face's towards the back,
//! v360's `c3x2` with `out_frot=002200`).

use glam::{DVec2, DVec3, Vec4};

use super::{Unit, View};

/// One layout of the faces.
pub(super) struct Cubemap {
    pub(super) name: &'static str,
    /// Faces across and down.
    pub(super) faces: (u32, u32),
    /// The up and down faces turned a half turn (V2's layout).
    pub(super) v2: bool,
}

pub(super) const C3X2: Cubemap = Cubemap { name: "cubemap", faces: (3, 2), v2: false };
pub(super) const C6X1: Cubemap = Cubemap { name: "cubemap 6x1", faces: (6, 1), v2: false };
pub(super) const C1X6: Cubemap = Cubemap { name: "cubemap 1x6", faces: (1, 6), v2: false };
pub(super) const SV3D: Cubemap = Cubemap { name: "cubemap 3x2-sv3d", faces: (3, 2), v2: true };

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

impl Cubemap {
    /// Whether face `face` is turned a half turn from v360's `c3x2` (V2's up and down faces).
    fn half_turned(&self, face: usize) -> bool {
        self.v2 && (face == 2 || face == 3)
    }
}

impl Unit for Cubemap {
    fn name(&self) -> &'static str {
        self.name
    }

    fn code(&self) -> u32 {
        const { crate::gpu::codes::code(&crate::gpu::codes::PROJECTION, "PROJECTION_CUBEMAP") }
    }

    fn cube_faces(&self) -> Option<(u32, u32)> {
        Some(self.faces)
    }

    fn check_size(&self, w: u32, h: u32) -> Result<(), String> {
        let (cols, rows) = self.faces;
        if w % cols != 0 || h % rows != 0 {
            return Err(format!(
                "a {} is {cols} faces across and {rows} down: its width must be a multiple of {cols} and its height of {rows}, not {w}x{h}",
                self.name
            ));
        }
        Ok(())
    }

    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let (cols, rows) = self.faces;
        let (ew, eh) = (w / f64::from(cols), h / f64::from(rows));
        let (col, row) = ((p.x / ew).floor().clamp(0.0, f64::from(cols - 1)), (p.y / eh).floor().clamp(0.0, f64::from(rows - 1)));
        let (u, v) = (2.0 * (p.x - col * ew) / ew - 1.0, 2.0 * (p.y - row * eh) / eh - 1.0);
        let face = (col + f64::from(cols) * row) as usize;
        let (u, v) = if self.half_turned(face) { (-u, -v) } else { (u, v) };
        Some(cube_face(face, u, v))
    }

    fn position(&self, view: &View, v: DVec3) -> Option<DVec2> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let (cols, rows) = self.faces;
        let (face, u, vv) = cube_face_of(v);
        let (u, vv) = if self.half_turned(face) { (-u, -vv) } else { (u, vv) };
        let (col, row) = (f64::from(face as u32 % cols), f64::from(face as u32 / cols));
        Some(DVec2::new((col + (u + 1.0) / 2.0) * w / f64::from(cols), (row + (vv + 1.0) / 2.0) * h / f64::from(rows)))
    }

    // The faces across and down, and 1 where the up and down faces are turned a half turn.
    fn uniforms(&self, _view: &View) -> Vec4 {
        Vec4::new(self.faces.0 as f32, self.faces.1 as f32, if self.v2 { 1.0 } else { 0.0 }, 0.0)
    }
}
