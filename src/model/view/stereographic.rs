//! Stereographic (geometry.md §9): angle from the axis `t = 2 atan(ρ / 2 fs)`, `--hfov` below
//! 360° ("little planet" when turned to look down).

use std::f64::consts::PI;

use glam::{DVec2, DVec3, Vec4};

use super::{radial_direction, radial_position, Range, Unit, View};

pub(super) struct Stereographic;

/// The stereographic focal length of a view: its width spans `hfov`.
fn focal(view: &View) -> f64 {
    (f64::from(view.width) / 2.0) / (2.0 * (view.hfov / 4.0).tan())
}

impl Unit for Stereographic {
    fn name(&self) -> &'static str {
        "stereographic"
    }

    fn code(&self) -> u32 {
        const { crate::gpu::codes::code(&crate::gpu::codes::PROJECTION, "PROJECTION_STEREOGRAPHIC") }
    }

    fn hfov(&self) -> Range {
        ("(0, 360)", |h| h > 0.0 && h < 2.0 * PI)
    }

    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3> {
        let fs = focal(view);
        Some(radial_direction(view, p, |rho| 2.0 * (rho / (2.0 * fs)).atan()))
    }

    fn position(&self, view: &View, v: DVec3) -> Option<DVec2> {
        let fs = focal(view);
        Some(radial_position(view, v, |t| 2.0 * fs * (t / 2.0).tan()))
    }

    // 1 / (2 fs) (`shaders/projections/stereographic.wgsl`).
    fn uniforms(&self, view: &View) -> Vec4 {
        Vec4::new((1.0 / (2.0 * focal(view))) as f32, 0.0, 0.0, 0.0)
    }
}
