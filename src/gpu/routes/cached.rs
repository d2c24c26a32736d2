//! The cached route, the CPU adapters' (lavapipe's) route for streams: the chain is computed
//! once into a map of footprints, and each frame is sampling alone, from the source cut into
//! strips that are the layers of a texture array. Everything tuned for lavapipe lives here:
//! the strip width, the odd row spacing of the upload layout, the workgroups that take rows
//! until none are left (benches/NOTES.md, steps 20-39).

use crate::gpu::*;
use wgpu::util::DeviceExt;

/// Workgroups of a cached dispatch, whose invocations take rows until none are left: more than
/// a CPU adapter has compute threads (each takes an equal share of the workgroups, and the
/// first of a thread's workgroups takes rows as long as there are any). The cached route is
/// the CPU adapters' (a GPU takes it only when told to, as the tests do).
/// Whether streams take the cached route on this device: on CPU adapters. (On a GPU the chain
/// costs less than the map's fetches; it takes the route only when told to, as the tests do.)
pub(in crate::gpu) fn preferred(ctx: &Context) -> bool {
    ctx.is_cpu()
}

pub(in crate::gpu) const STEAL_GROUPS: u32 = 64;

/// The width of the cached route's source strips (the last one narrower): footprints along
/// a column of the source then lie a strip's row apart in memory, not an image row; with the
/// margin column a strip's rows are 128 texels, 512 bytes of RGBA, as long as lavapipe's own
/// rows, so that its copy of a layer is one `memcpy` (benches/NOTES.md, steps 37–39).
pub(in crate::gpu) const STRIP_PIXELS: u32 = 127;

/// The most strips a source is cut into: the map's texel words have 7 bits for the strip.
pub(in crate::gpu) const MAX_STRIPS: u32 = 128;

/// The cached route's source layout: `count` vertical strips of `width` pixels (the last one
/// narrower, and one strip for images up to `STRIP_PIXELS` wide), each a layer of a texture
/// array `width + 1` texels wide and as high as the image. Layer `s` holds image columns
/// `s * width ..= (s + 1) * width`, the last of them repeating the next strip's first column
/// (or the image's last one), so that a 2 x 2 footprint lies in one layer, as clamp to edge
/// would make it. The map's texel words hold x + 1 (9 bits), the layer (7 bits) and y + 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(in crate::gpu) struct Strips {
    pub(in crate::gpu) width: u32,
    pub(in crate::gpu) count: u32,
}

impl Strips {
    /// Rows from one layer to the next in the upload layout: the height, made odd where there
    /// are several layers, so that the same row of every layer does not fall in the same cache
    /// set (layers a power of two of bytes apart made writing a row's pieces 2x slower).
    pub(in crate::gpu) fn layer_rows(&self, height: u32) -> u32 {
        if self.count > 1 { height | 1 } else { height }
    }

    /// The strips of plane `spec` on `route`; `None` where the source is one texture
    /// (every route but the cached one).
    pub(in crate::gpu) fn of(spec: &PlaneSpec, route: Route) -> Option<Self> {
        if route != Route::Cached {
            return None;
        }
        let width = spec.width.min(STRIP_PIXELS).max(spec.width.div_ceil(MAX_STRIPS));
        Some(Self { width, count: spec.width.div_ceil(width) })
    }
}

impl Remapper {
    /// The cached route's map for plane `spec` (`uniforms`: its parameters): built band by
    /// band of rows into a scratch buffer, each band copied into the map texture, all in one
    /// submission.
    pub(in crate::gpu) fn build_map(&self, spec: &PlaneSpec, variant: Variant, uniforms: &wgpu::Buffer) -> wgpu::TextureView {
        let device = &self.ctx.device;
        let groups = spec.out_width.div_ceil(4);
        let size = wgpu::Extent3d { width: 4 * groups, height: 2 * spec.out_height, depth_or_array_layers: 1 };
        let map = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("map"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Uint,
            usage: wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        // Two texture rows of 4 x groups words an output row, each buffer row aligned for the
        // copy; bands of at most 4 MiB (a small scratch: wgpu clears a buffer before its first
        // use) that fit one binding.
        let row = u64::from(16 * groups).next_multiple_of(u64::from(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT));
        let limits = device.limits();
        let cap = (4 << 20).min(limits.max_storage_buffer_binding_size).min(limits.max_buffer_size);
        let band_rows = ((cap / (2 * row)) as u32).clamp(1, spec.out_height);
        let scratch = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("map band"),
            size: 2 * row * u64::from(band_rows),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let b = self.pipeline(Kind::BuildMap, variant);
        let mut enc = device.create_command_encoder(&Default::default());
        for first in (0..spec.out_height).step_by(band_rows as usize) {
            let rows = band_rows.min(spec.out_height - first);
            let band = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("map band rows"),
                contents: bytemuck::cast_slice(&[first, rows, (row / 16) as u32, 0]),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("build_map"),
                layout: &b.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: binding::PARAMS, resource: uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: binding::DST_QUADS, resource: scratch.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: binding::BAND, resource: band.as_entire_binding() },
                ],
            });
            {
                let mut cp = enc.begin_compute_pass(&Default::default());
                cp.set_pipeline(&b.pipeline);
                cp.set_bind_group(0, &bind, &[]);
                cp.dispatch_workgroups(groups.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP), 1);
            }
            enc.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer: &scratch,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(row as u32),
                        rows_per_image: Some(2 * rows),
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture: &map,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: 2 * first, z: 0 },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d { width: size.width, height: 2 * rows, depth_or_array_layers: 1 },
            );
        }
        self.ctx.queue.submit([enc.finish()]);
        map.create_view(&Default::default())
    }
}

impl Remapper {
    /// A second plan for the frames of a stream's `plan` (made from `mapping`, `interp`,
    /// `planes` and `routing`), so that one frame is on the GPU while the host fills the other. On a CPU
    /// adapter it is made on a second device: lavapipe runs each device's commands on its own
    /// queue thread and compute threads, so that one frame's upload copy overlaps the other's
    /// compute, and a core that one device's dispatch leaves idle (each is split into fixed
    /// halves) the other's fills; the device comes back with it. Elsewhere, or where a second
    /// device cannot be had, it shares this device, its uniforms and its map ([`Remapper::twin`]).
    pub fn stream_twin(
        &self,
        plan: &Plan,
        mapping: &Mapping,
        interp: impl Into<Sampling>,
        planes: &[PlaneSpec],
        routing: Routing,
    ) -> Result<(Plan, Option<Remapper>), Error> {
        let interp = interp.into();
        if self.ctx.is_cpu() {
            let sibling = || -> Result<(Remapper, Plan), Error> {
                let other = Remapper::new(&self.ctx.sibling()?)?;
                let plan = other.plan(mapping, interp, planes, routing)?;
                Ok((other, plan))
            };
            if let Ok((other, plan)) = sibling() {
                return Ok((plan, Some(other)));
            }
        }
        Ok((self.twin(plan)?, None))
    }
}

#[cfg(test)]
mod tests {
    /// Every source width the devices take is cut into at most 128 strips (the map's texel
    /// words have 7 bits for the strip) of at most 510 pixels (9 bits for x + 1), which cover
    /// it with no strip left empty, 127 px wide up to 16256 px.
    #[test]
    fn strips_fit_the_texel_word() {
        use crate::gpu::{PlaneFormat, PlaneSpec, Route, Strips};
        for width in [1, 2, 126, 127, 128, 255, 1001, 1920, 4096, 16256, 16257, 16383, 16384, 32768] {
            let spec = PlaneSpec { width, height: 8, out_width: 8, out_height: 8, scale: [1.0; 2], offset: [0.0; 2], fill: [0.0; 4], peak: 255.0, format: PlaneFormat::Rgba8, window: None };
            assert_eq!(Strips::of(&spec, Route::Buffer), None);
            let s = Strips::of(&spec, Route::Cached).unwrap();
            assert!(s.count <= 128 && s.width + 1 < 512, "{width}: {s:?}");
            assert!(s.count * s.width >= width && (s.count - 1) * s.width < width, "{width}: {s:?}");
            if width <= 16256 {
                assert_eq!(s.width, width.min(127), "{width}: {s:?}");
            }
        }
    }

}
