//! Rectilinear (geometry.md §9): straight lines stay straight; a view of span `--hfov` (below
//! 180°, default 90°), or of a camera matrix of its own (`Intrinsics`: a calibrated lens's, or
//! `--fit`'s).

use std::f64::consts::PI;

use glam::{DVec2, DVec3, Vec4};

use super::{Range, Unit, View};

pub(super) struct Perspective;

impl Unit for Perspective {
    fn name(&self) -> &'static str {
        "perspective"
    }

    fn code(&self) -> u32 {
        const { crate::gpu::codes::code(&crate::gpu::codes::PROJECTION, "PROJECTION_PERSPECTIVE") }
    }

    fn hfov(&self) -> Range {
        ("(0, 180)", |h| h > 0.0 && h < PI)
    }

    fn default_hfov(&self, _alpha: f64) -> f64 {
        PI / 2.0
    }

    fn direction(&self, view: &View, p: DVec2) -> Option<DVec3> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        Some(match &view.intrinsics {
            Some(k) => {
                let [a, b, c, ox, oy] = k.linear();
                let (dx, dy) = (p.x - ox, p.y - oy);
                DVec3::new(dx * a + dy * b, -dy * c, 1.0)
            }
            None => {
                let q = DVec2::new(p.x - w / 2.0, h / 2.0 - p.y);
                let f = (w / 2.0) / (view.hfov / 2.0).tan();
                DVec3::new(q.x / f, q.y / f, 1.0)
            }
        })
    }

    fn position(&self, view: &View, v: DVec3) -> Option<DVec2> {
        if v.z <= 0.0 {
            return None;
        }
        if let Some(k) = &view.intrinsics {
            let (x, y) = (v.x / v.z, -v.y / v.z);
            return Some(DVec2::new(k.fx * x + k.skew * y + k.cx, k.fy * y + k.cy));
        }
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let f = (w / 2.0) / (view.hfov / 2.0).tan();
        Some(DVec2::new(v.x / v.z * f + w / 2.0, h / 2.0 - v.y / v.z * f))
    }

    // d = ((p.x - ox) a + (p.y - oy) b, -(p.y - oy) c, 1), the principal point in `centre`.
    fn uniforms(&self, view: &View) -> Vec4 {
        match &view.intrinsics {
            Some(k) => {
                let [a, b, c, _, _] = k.linear();
                Vec4::new(a as f32, b as f32, c as f32, 0.0)
            }
            None => {
                let s = ((view.hfov / 2.0).tan() / (f64::from(view.width) / 2.0)) as f32;
                Vec4::new(s, 0.0, s, 0.0)
            }
        }
    }
}
