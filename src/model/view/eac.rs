//! YouTube's equi-angular cubemap as ffmpeg's v360 lays it out (`eac`): left, front, right
//! above; down, back, up below, turned; each face's angle even across it, with v360's 2-pixel
//! padding at the frame's sides and at the top and bottom of each row.

use std::f64::consts::PI;

use glam::{DVec2, DVec3, Vec4};

use super::{Unit, View};

pub(super) struct Eac;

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

impl Unit for Eac {
    fn name(&self) -> &'static str {
        "eac"
    }

    fn code(&self) -> u32 {
        const { crate::gpu::codes::code(&crate::gpu::codes::PROJECTION, "PROJECTION_EAC") }
    }

    fn cube_faces(&self) -> Option<(u32, u32)> {
        Some((3, 2))
    }

    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        Some(eac_direction(p.x / w, p.y / h, 2.0 / w, 2.0 / h))
    }

    fn position(&self, view: &View, v: DVec3) -> Option<DVec2> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let (face, uf, vf) = eac_face_of(v);
        let (u_face, v_face) = (f64::from(face as u32 % 3), f64::from(face as u32 / 3));
        let (ua, va) = (2.0 / PI * uf.atan() + 0.5, 2.0 / PI * vf.atan() + 0.5);
        let (u_pad, v_pad) = (2.0 / w, 2.0 / h);
        let u = (ua + u_face) * (1.0 - 2.0 * u_pad) / 3.0 + u_pad;
        let vv = va * (0.5 - 2.0 * v_pad) + v_pad + 0.5 * v_face;
        Some(DVec2::new(u * w, vv * h))
    }

    // The faces across and down (`shaders/projections/eac.wgsl`).
    fn uniforms(&self, _view: &View) -> Vec4 {
        Vec4::new(3.0, 2.0, 0.0, 0.0)
    }
}
