//! The uniform block of the remap shader (`shaders/params.wgsl`), mirrored field for field.
//!
//! Keep in sync with `struct Params` in shaders/params.wgsl; a unit test compares this layout with
//! the one naga computes for the WGSL struct.

use bytemuck::{Pod, Zeroable};
use glam::{UVec4, Vec4};

use super::{codes, PlaneSpec};
use crate::model::Mapping;
use crate::model::{Ideal, Lens};

/// The most OCamCalib `invpol` terms the uniform block holds.
pub use crate::model::lens::MAX_INVPOL;

/// The shader's code of a lens model (the `LENS` pipeline constant; the table is
/// [`codes::LENS`]; a calibrated model's is its unit's).
pub fn lens_code(lens: &Lens) -> u32 {
    match lens {
        Lens::Ideal { kind: Ideal::Equidistant, .. } => const { codes::code(&codes::LENS, "LENS_EQUIDISTANT") },
        Lens::Ideal { kind: Ideal::Equisolid, .. } => const { codes::code(&codes::LENS, "LENS_EQUISOLID") },
        Lens::Ideal { kind: Ideal::Stereographic, .. } => const { codes::code(&codes::LENS, "LENS_STEREOGRAPHIC") },
        Lens::Ideal { kind: Ideal::Orthographic, .. } => const { codes::code(&codes::LENS, "LENS_ORTHOGRAPHIC") },
        Lens::Calibrated { model, .. } => model.code(),
    }
}

/// The GPU copy of a [`Mapping`] for one plane, as the shader reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuParams {
    /// Offset 0: the lens's first four numbers (see `struct Params` in params.wgsl).
    pub lens: Vec4,
    /// Offset 16: the lens's next four.
    pub lens2: Vec4,
    /// Offset 32: Kannala-Brandt's k1..k4, or OCam's `invpol`.
    pub coef: [Vec4; 4],
    /// Offset 96: output frame width, height, hfov, vfov (radians).
    pub view: Vec4,
    /// Offset 112: the projection's constants.
    pub proj: Vec4,
    /// Offset 128: the rows of the view's rotation.
    pub rot: [Vec4; 3],
    /// Offset 176: colour where there is no source, in sample levels.
    pub fill: Vec4,
    /// Offset 192: source texture width, height; the whole source plane's width, height.
    pub src: UVec4,
    /// Offset 208: output plane width, height; a dual frame's first column of the back lens's
    /// half in the source plane; the source strip width (cached route).
    pub dst: UVec4,
    /// Offset 224: plane to frame coordinates, `frame = plane · xy + zw` (chroma siting).
    pub plane: Vec4,
    /// Offset 240: where the source texture (xy) and the output (zw) begin in their planes
    /// (a picture done in tiles; 0 otherwise).
    pub tile: Vec4,
    /// Offset 256: a dual frame's back lens, as `lens`.
    pub back_lens: Vec4,
    /// Offset 272: as `lens2`.
    pub back_lens2: Vec4,
    /// Offset 288: as `coef`.
    pub back_coef: [Vec4; 4],
    /// Offset 352: the rows of the transpose of the back lens's turn.
    pub back_rot: [Vec4; 3],
    /// Offset 400: the seam's blend width (radians), the split column (frame px); a stereo
    /// pair's output column between the eyes (frame px; 0 for a dual pair) and 1 where the front
    /// lens makes the left eye.
    pub dual: Vec4,
    /// Offset 416: the largest sample value in x.
    pub peak: Vec4,
    /// Offset 432: a dual frame's exposure gains, the front lens's channels then the back's (1
    /// without `--match-exposure`).
    pub gain: [Vec4; 2],
    /// Offset 464: a perspective view's principal point (frame px) in x, y.
    pub centre: Vec4,
}

/// "No limit" for a polar angle in f32.
const NO_LIMIT: f32 = 1e30;

impl GpuParams {
    /// The uniform block for remapping plane `spec` through `mapping`.
    pub fn new(mapping: &Mapping, spec: &PlaneSpec) -> Self {
        let (lens, lens2, coef) = lens_block(&mapping.lens);
        let (back_lens, back_lens2, back_coef, back_rot, dual) = match &mapping.dual {
            None => (Vec4::ZERO, Vec4::ZERO, [Vec4::ZERO; 4], [Vec4::ZERO; 3], Vec4::ZERO),
            Some(b) => {
                let (l, l2, c) = lens_block(&b.lens);
                let t = b.rotation.transpose();
                let row = |i: usize| Vec4::new(t.row(i).x as f32, t.row(i).y as f32, t.row(i).z as f32, 0.0);
                {
                    // A stereo pair's output split (frame px) and whether the front lens makes the left half.
                    let (eyes, front_left) = b.eyes.map_or((0.0, 0.0), |e| (e.split as f32, if e.front_left { 1.0 } else { 0.0 }));
                    (l, l2, c, [row(0), row(1), row(2)], Vec4::new(b.blend as f32, b.split as f32, eyes, front_left))
                }
            }
        };
        let v = &mapping.view;
        let (w, h) = (f64::from(v.width), f64::from(v.height));
        // The projection's numbers, as its unit packs them.
        let proj = v.projection.unit().uniforms(v);
        let (plane_w, plane_h, tile) = match spec.window {
            None => (spec.width, spec.height, Vec4::ZERO),
            Some(w) => {
                let [sx, sy] = w.src_origin.map(|v| v as f32);
                let [ox, oy] = w.out_origin.map(|v| v as f32);
                (w.src_plane[0], w.src_plane[1], Vec4::new(sx, sy, ox, oy))
            }
        };
        let r = v.rotation;
        let row = |i: usize| Vec4::new(r.row(i).x as f32, r.row(i).y as f32, r.row(i).z as f32, 0.0);
        Self {
            lens,
            lens2,
            coef,
            view: Vec4::new(w as f32, h as f32, v.hfov as f32, v.vfov.unwrap_or(0.0) as f32),
            proj,
            rot: [row(0), row(1), row(2)],
            fill: Vec4::from_array(spec.fill),
            src: UVec4::new(spec.width, spec.height, plane_w, plane_h),
            dst: UVec4::new(spec.out_width, spec.out_height, first_back(mapping, spec).unwrap_or(0), 0),
            plane: Vec4::new(spec.scale[0], spec.scale[1], spec.offset[0], spec.offset[1]),
            tile,
            back_lens,
            back_lens2,
            back_coef,
            back_rot,
            dual,
            peak: Vec4::new(spec.peak, 0.0, 0.0, 0.0),
            gain: [false, true].map(|back| {
                let g = mapping.dual.as_ref().and_then(|b| b.gains).filter(|_| spec.gained).map_or([1.0; 4], |g| g.plane(spec.format.channels(), back));
                Vec4::from_array(g.map(|v| v as f32))
            }),
            centre: match &v.intrinsics {
                Some(k) => Vec4::new(k.cx as f32, k.cy as f32, 0.0, 0.0),
                None => Vec4::new((w / 2.0) as f32, (h / 2.0) as f32, 0.0, 0.0),
            },
        }
    }
}

/// A dual frame's first column of the back lens's half in plane `spec`, or `None` for one lens.
pub(super) fn first_back(mapping: &Mapping, spec: &PlaneSpec) -> Option<u32> {
    mapping.dual.as_ref().map(|b| b.first_column(f64::from(spec.scale[0]), f64::from(spec.offset[0])).min(spec.width))
}

/// A lens's three uniform fields (`lens`, `lens2`, `coef`), front or back.
fn lens_block(lens: &Lens) -> (Vec4, Vec4, [Vec4; 4]) {
    let mut coef = [Vec4::ZERO; 4];
    let (a, b) = match lens {
        Lens::Ideal { kind, circle: c, fov } => {
            let k = match kind {
                Ideal::Equidistant => 0.0,
                Ideal::Equisolid => 1.0 / (fov / 4.0).sin(),
                Ideal::Stereographic => 1.0 / (fov / 4.0).tan(),
                Ideal::Orthographic => 1.0 / (fov / 2.0).sin(),
            };
            // Only orthographic's radius turns back within pi; the others stop at r = 1.
            let tmax = if *kind == Ideal::Orthographic { (fov / 2.0) as f32 } else { NO_LIMIT };
            (Vec4::new(c.cx as f32, c.cy as f32, c.radius as f32, *fov as f32), Vec4::new(k as f32, tmax, 0.0, 0.0))
        }
        Lens::Calibrated { model, theta_max } => {
            let (a, b, c) = model.uniforms(*theta_max as f32);
            coef = c;
            (a, b)
        }
    };
    (a, b, coef)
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
                (Some(n), naga::TypeInner::Struct { members, span }) if n == "Params" => Some((t, *span, members.clone())),
                _ => None,
            })
            .expect("struct Params in params.wgsl");
        let rust = [
            ("lens", offset_of!(GpuParams, lens)),
            ("lens2", offset_of!(GpuParams, lens2)),
            ("coef", offset_of!(GpuParams, coef)),
            ("view", offset_of!(GpuParams, view)),
            ("proj", offset_of!(GpuParams, proj)),
            ("rot", offset_of!(GpuParams, rot)),
            ("fill", offset_of!(GpuParams, fill)),
            ("src", offset_of!(GpuParams, src)),
            ("dst", offset_of!(GpuParams, dst)),
            ("plane", offset_of!(GpuParams, plane)),
            ("tile", offset_of!(GpuParams, tile)),
            ("back_lens", offset_of!(GpuParams, back_lens)),
            ("back_lens2", offset_of!(GpuParams, back_lens2)),
            ("back_coef", offset_of!(GpuParams, back_coef)),
            ("back_rot", offset_of!(GpuParams, back_rot)),
            ("dual", offset_of!(GpuParams, dual)),
            ("peak", offset_of!(GpuParams, peak)),
            ("gain", offset_of!(GpuParams, gain)),
            ("centre", offset_of!(GpuParams, centre)),
        ];
        let wgsl: Vec<(String, usize)> = members.iter().map(|m| (m.name.clone().unwrap(), m.offset as usize)).collect();
        let rust: Vec<(String, usize)> = rust.iter().map(|(n, o)| (n.to_string(), *o)).collect();
        assert_eq!(rust, wgsl);
        assert_eq!(size_of::<GpuParams>(), span as usize);
    }
}
