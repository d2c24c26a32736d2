//! The texture route: the source texture in, a storage texture out (RGBA8, or four 8-bit
//! samples a texel for a plane, or RGBA16), read back in bands of rows. Every device takes it,
//! 16-bit samples only take it.

use crate::gpu::plan::{PassBuilder, Shared};
use crate::gpu::*;

/// The plane's pass on the texture route.
pub(in crate::gpu) fn pass(b: &PassBuilder<'_>, shared: Shared) -> Pass {
    let (out_format, texel_bytes, per_texel) = match b.spec.format {
        PlaneFormat::Rgba16 => (wgpu::TextureFormat::Rgba16Uint, 8, 1),
        // Four 16-bit samples a storage texel, as for 8-bit planes.
        PlaneFormat::Gray16 => (wgpu::TextureFormat::Rgba16Uint, 8, 4),
        // Four 8-bit samples a storage texel: single-channel 8-bit storage
        // textures are not in WebGPU's core.
        PlaneFormat::Gray8 => (wgpu::TextureFormat::Rgba8Uint, 4, 4),
        _ => (wgpu::TextureFormat::Rgba8Uint, 4, 1),
    };
    let (src, src_view) = b.source_texture();
    let texels = b.spec.out_width.div_ceil(per_texel);
    let dst = b.texture(
        "latlong",
        texels,
        b.spec.out_height,
        1,
        out_format,
        wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
    );
    let dst_view = dst.create_view(&Default::default());
    let src_entry = (binding::SRC_TEX, wgpu::BindingResource::TextureView(&src_view));
    let bind = if matches!(b.spec.format, PlaneFormat::Rgba16 | PlaneFormat::Gray16) {
        b.bind(
            &b.pipe.layout,
            &[(binding::PARAMS, b.uniforms.as_entire_binding()), src_entry, (binding::DST16, wgpu::BindingResource::TextureView(&dst_view))],
        )
    } else {
        b.bind(
            &b.pipe.layout,
            &[
                (binding::PARAMS, b.uniforms.as_entire_binding()),
                src_entry,
                (binding::DST8, wgpu::BindingResource::TextureView(&dst_view)),
                (binding::SRC_SAMPLER, b.sampler()),
            ],
        )
    };
    let padded = (texels * texel_bytes).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let band_rows = ((BAND_BYTES / u64::from(padded)) as u32).clamp(1, b.spec.out_height);
    let staging = Some(b.buffer(
        "readback",
        u64::from(padded) * u64::from(band_rows),
        wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
    ));
    Pass {
        spec: b.spec,
        route: b.route,
        variant: b.variant,
        shared,
        input: src,
        output: Output::Texture { texture: dst, texels, padded, band_rows },
        dispatches: vec![(bind, (texels.div_ceil(WORKGROUP), b.spec.out_height.div_ceil(WORKGROUP)))],
        staging,
        rows_taken: None,
        seam_dispatches: Vec::new(),
    }
}
