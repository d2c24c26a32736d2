//! The uniform block of `shaders/remap.wgsl`, mirrored field for field.
//!
//! Keep in sync with `struct Params` in shaders/remap.wgsl; a unit test compares this layout with
//! the one naga computes for the WGSL struct.

use bytemuck::{Pod, Zeroable};
use glam::{UVec4, Vec4};

use super::PlaneSpec;
use crate::geometry::Mapping;
use crate::Interp;

/// Shader code of the equidistant lens model (`Params.src.w`).
pub const LENS_EQUIDISTANT: u32 = 0;
/// Shader code of the latitude-longitude output projection (`Params.dst.z`).
pub const PROJECTION_LATLONG: u32 = 0;

/// The GPU copy of a [`Mapping`] plus the sampling choices, as the shader reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuParams {
    /// Offset 0: cx, cy, radius (px), field of view (radians).
    pub circle: Vec4,
    /// Offset 16: output width, output height, longitude span, latitude span.
    pub view: Vec4,
    /// Offset 32: colour outside the circle, in sample levels.
    pub fill: Vec4,
    /// Offset 48: source width, source height, interpolation code, lens model code.
    pub src: UVec4,
    /// Offset 64: output plane width, output plane height, projection code, unused.
    pub dst: UVec4,
    /// Offset 80: plane to frame coordinates, `frame = plane · xy + zw` (chroma siting).
    pub plane: Vec4,
}

impl GpuParams {
    /// The uniform block for remapping plane `spec` through `mapping`.
    pub fn new(mapping: &Mapping, interp: Interp, spec: &PlaneSpec) -> Self {
        let c = &mapping.circle;
        let o = &mapping.output;
        Self {
            circle: Vec4::new(c.cx as f32, c.cy as f32, c.radius as f32, mapping.fov as f32),
            view: Vec4::new(
                o.width as f32,
                o.height as f32,
                o.lon_span as f32,
                std::f32::consts::PI,
            ),
            fill: Vec4::from_array(spec.fill),
            src: UVec4::new(spec.width, spec.height, interp.shader_code(), LENS_EQUIDISTANT),
            dst: UVec4::new(spec.out_width, spec.out_height, PROJECTION_LATLONG, 0),
            plane: Vec4::new(spec.scale[0], spec.scale[1], spec.offset[0], spec.offset[1]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// The Rust struct has the byte layout naga gives the WGSL struct.
    #[test]
    fn layout_matches_wgsl() {
        let module = naga::front::wgsl::parse_str(crate::gpu::REMAP_WGSL).unwrap();
        let (_, span, members) = module
            .types
            .iter()
            .find_map(|(_, t)| match (&t.name, &t.inner) {
                (Some(n), naga::TypeInner::Struct { members, span }) if n == "Params" => {
                    Some((t, *span, members.clone()))
                }
                _ => None,
            })
            .expect("struct Params in remap.wgsl");
        let rust = [
            ("circle", offset_of!(GpuParams, circle)),
            ("view", offset_of!(GpuParams, view)),
            ("fill", offset_of!(GpuParams, fill)),
            ("src", offset_of!(GpuParams, src)),
            ("dst", offset_of!(GpuParams, dst)),
            ("plane", offset_of!(GpuParams, plane)),
        ];
        let wgsl: Vec<(String, usize)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap(), m.offset as usize))
            .collect();
        let rust: Vec<(String, usize)> = rust.iter().map(|(n, o)| (n.to_string(), *o)).collect();
        assert_eq!(rust, wgsl);
        assert_eq!(size_of::<GpuParams>(), span as usize);
    }
}
