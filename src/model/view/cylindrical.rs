//! Cylindrical (geometry.md §9): longitude across, a perspective height up; `--vfov` (below
//! 180°) its height, else the height of a pixel a column's angle.

use std::f64::consts::PI;

use glam::{DVec2, DVec3, Vec4};

use super::{Range, Unit, View};

pub(super) struct Cylindrical;

impl Unit for Cylindrical {
    fn name(&self) -> &'static str {
        "cylindrical"
    }

    fn code(&self) -> u32 {
        const { crate::gpu::codes::code(&crate::gpu::codes::PROJECTION, "PROJECTION_CYLINDRICAL") }
    }

    fn vfov(&self) -> Option<Range> {
        Some(("(0, 180)", |v| v > 0.0 && v < PI))
    }

    fn spans_longitude(&self) -> bool {
        true
    }

    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let lambda = (p.x / w - 0.5) * view.hfov;
        let height = match view.vfov {
            Some(v) => (0.5 - p.y / h) * 2.0 * (v / 2.0).tan(),
            None => (h / 2.0 - p.y) * view.hfov / w,
        };
        Some(DVec3::new(lambda.sin(), height, lambda.cos()))
    }

    fn position(&self, view: &View, v: DVec3) -> Option<DVec2> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let height = v.y / v.x.hypot(v.z);
        let y = match view.vfov {
            Some(vf) => (0.5 - height / (2.0 * (vf / 2.0).tan())) * h,
            None => h / 2.0 - height * w / view.hfov,
        };
        Some(DVec2::new((v.x.atan2(v.z) / view.hfov + 0.5) * w, y))
    }

    // The height's scale (`shaders/projections/cylindrical.wgsl`).
    fn uniforms(&self, view: &View) -> Vec4 {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let scale = view.vfov.map_or(h * view.hfov / w, |vf| 2.0 * (vf / 2.0).tan());
        Vec4::new(scale as f32, 0.0, 0.0, 0.0)
    }
}
