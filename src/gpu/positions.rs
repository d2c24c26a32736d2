//! The chain alone: the source position of every output pixel, computed by the same shader
//! functions as every remap and read back as floats. `defish map` writes them as an STMap;
//! a picture larger than one texture is cut into tiles by them.

use super::*;
use wgpu::util::DeviceExt;

/// The largest band of positions computed and read back at once.
const POSITIONS_BAND_BYTES: u64 = 32 << 20;

impl Remapper {
    /// The source position of each output pixel of plane `spec` through `mapping`, row by row
    /// (`spec.out_width × spec.out_height`, from the window's output origin where it has one),
    /// in the whole source plane's continuous coordinates (geometry.md §1), or `None` where the pixel
    /// has no source. The format, fill and source origin of `spec` play no part.
    /// (The chain runs in the planes' coordinates; only sampling moves into the source's.)
    pub fn source_positions(&self, mapping: &Mapping, spec: &PlaneSpec) -> Result<Vec<Option<[f32; 2]>>, Error> {
        let device = &self.ctx.device;
        let params = GpuParams::new(mapping, spec);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("positions params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let pairs = spec.out_width.div_ceil(2);
        let row = 16 * u64::from(pairs);
        let limits = device.limits();
        let cap = POSITIONS_BAND_BYTES.min(limits.max_storage_buffer_binding_size).min(limits.max_buffer_size);
        let band_rows = ((cap / row) as u32).clamp(1, spec.out_height.max(1));
        let size = row * u64::from(band_rows);
        let buffer = |label, usage| device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false });
        let out = buffer("positions", wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC);
        let readback = buffer("positions readback", wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST);
        let pipe = self.pipeline(Kind::Positions, Variant::of(mapping, Interp::Nearest.into()));
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(Error::Gpu(format!("out of GPU memory: {e}")));
        }
        let (w, h) = (spec.out_width as usize, spec.out_height as usize);
        let mut positions = Vec::with_capacity(w * h);
        for first in (0..spec.out_height).step_by(band_rows as usize) {
            let rows = band_rows.min(spec.out_height - first);
            let band = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("positions band"),
                contents: bytemuck::cast_slice(&[first, rows, pairs, 0]),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("source_positions"),
                layout: &pipe.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: binding::PARAMS, resource: uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: binding::DST_QUADS, resource: out.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: binding::BAND, resource: band.as_entire_binding() },
                ],
            });
            let mut enc = device.create_command_encoder(&Default::default());
            {
                let mut cp = enc.begin_compute_pass(&Default::default());
                cp.set_pipeline(&pipe.pipeline);
                cp.set_bind_group(0, &bind, &[]);
                cp.dispatch_workgroups(pairs.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP), 1);
            }
            let len = row * u64::from(rows);
            enc.copy_buffer_to_buffer(&out, 0, &readback, 0, len);
            let index = self.ctx.queue.submit([enc.finish()]);
            self.map_wait(&[(&readback, len)], wgpu::MapMode::Read, Some(index))?;
            {
                let view = readback.slice(..len).get_mapped_range().map_err(|e| Error::Gpu(format!("reading positions: {e}")))?;
                let floats: &[f32] = bytemuck::cast_slice(&view);
                for r in floats.chunks_exact(4 * pairs as usize) {
                    positions.extend(r.chunks_exact(2).take(w).map(|p| (p[0] != OUTSIDE).then_some([p[0], p[1]])));
                }
            }
            readback.unmap();
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        debug_assert_eq!(positions.len(), w * h);
        Ok(positions)
    }
}

/// The shader's mark of a pixel with no source (`OUTSIDE` in shaders/sample.wgsl).
const OUTSIDE: f32 = -1e30;
