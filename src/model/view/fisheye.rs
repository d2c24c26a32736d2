//! An equidistant fisheye output (geometry.md §9): angle from the axis in proportion to the
//! radius, the width spanning `--hfov`; nothing outside its disc.

use glam::{DVec2, DVec3, Vec4};

use super::{radial_direction, radial_position, Unit, View};

pub(super) struct Fisheye;

impl Unit for Fisheye {
    fn name(&self) -> &'static str {
        "fisheye"
    }

    fn code(&self) -> u32 {
        const { crate::gpu::codes::code(&crate::gpu::codes::PROJECTION, "PROJECTION_FISHEYE") }
    }

    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let rho = DVec2::new(p.x - w / 2.0, h / 2.0 - p.y).length();
        if rho > w / 2.0 {
            return None;
        }
        Some(radial_direction(view, p, |rho| rho / (w / 2.0) * view.hfov / 2.0))
    }

    fn position(&self, view: &View, v: DVec3) -> Option<DVec2> {
        let w = f64::from(view.width);
        Some(radial_position(view, v, |t| t / (view.hfov / 2.0) * (w / 2.0)))
    }

    // hfov / W (`shaders/projections/fisheye.wgsl`).
    fn uniforms(&self, view: &View) -> Vec4 {
        Vec4::new((view.hfov / f64::from(view.width)) as f32, 0.0, 0.0, 0.0)
    }
}
