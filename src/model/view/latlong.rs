//! Equirectangular (the paper's equation 5, geometry.md §3 and §9): longitude across, latitude
//! down, `--vfov` its height (default 180°).

use std::f64::consts::PI;

use glam::{DVec2, DVec3, Vec4};

use super::{Range, Unit, View};

pub(super) struct Latlong;

impl Unit for Latlong {
    fn name(&self) -> &'static str {
        "latlong"
    }

    fn code(&self) -> u32 {
        const { crate::gpu::codes::code(&crate::gpu::codes::PROJECTION, "PROJECTION_LATLONG") }
    }

    fn vfov(&self) -> Option<Range> {
        Some(("(0, 180]", |v| v > 0.0 && v <= PI))
    }

    fn spans_longitude(&self) -> bool {
        true
    }

    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let lambda = (p.x / w - 0.5) * view.hfov;
        let lat = (0.5 - p.y / h) * view.vfov.unwrap_or(PI);
        Some(DVec3::new(lat.cos() * lambda.sin(), lat.sin(), lat.cos() * lambda.cos()))
    }

    fn position(&self, view: &View, v: DVec3) -> Option<DVec2> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let lat = v.y.clamp(-1.0, 1.0).asin();
        Some(DVec2::new((v.x.atan2(v.z) / view.hfov + 0.5) * w, (0.5 - lat / view.vfov.unwrap_or(PI)) * h))
    }

    // The colatitude's offset and span (`shaders/projections/latlong.wgsl`).
    fn uniforms(&self, view: &View) -> Vec4 {
        let vfov = view.vfov.unwrap_or(PI);
        Vec4::new(((PI - vfov) / 2.0) as f32, vfov as f32, 0.0, 0.0)
    }
}
