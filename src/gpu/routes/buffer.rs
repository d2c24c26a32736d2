//! The buffer route: a texture in, a storage buffer out, made in bands of rows that fit one
//! binding each. Rows are whole invocations' worth of pixels.

use wgpu::util::DeviceExt;

use crate::gpu::plan::{PassBuilder, Shared};
use crate::gpu::*;

/// Pixels of a row one invocation makes at a time on a buffer route: a group of four (the
/// buffer route) or a block of sixteen (the cached route, whose invocations make whole rows).
pub(in crate::gpu) fn pixels_per_invocation(route: Route) -> u32 {
    if route == Route::Cached { 16 } else { 4 }
}

/// Bytes of an output row on a buffer route: whole invocations' worth of pixels, as the shader
/// writes them.
pub(in crate::gpu) fn row_bytes(spec: &PlaneSpec, route: Route) -> u32 {
    let px = pixels_per_invocation(route);
    spec.out_width.div_ceil(px) * px * spec.format.bytes_per_pixel()
}

pub(in crate::gpu) fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The most bytes of a cached band: on lavapipe, with an 8192x4096 RGBA output one binding of
/// 128 MiB, the stores of one vector of invocations (eight rows one after the other) next to
/// each 32 MiB were lost from the middle of the row on, 24 black rows a frame (benches/NOTES.md,
/// step 51); in bands of at most 32 MiB none are.
pub(in crate::gpu) const CACHED_BAND_BYTES: u64 = 32 << 20;

/// The bands of rows plane `spec`'s output is made in on `route`, each within one
/// storage-buffer binding (on the cached route at most [`CACHED_BAND_BYTES`]) and starting at
/// an aligned offset: a band's rows and the bands.
pub(in crate::gpu) fn bands(limits: &wgpu::Limits, spec: &PlaneSpec, route: Route) -> (u32, u32) {
    let row = row_bytes(spec, route);
    let align = u64::from(limits.min_storage_buffer_offset_alignment);
    let step = align / gcd(u64::from(row), align);
    let binding = match route {
        Route::Cached => limits.max_storage_buffer_binding_size.min(CACHED_BAND_BYTES),
        _ => limits.max_storage_buffer_binding_size,
    };
    let fit = binding / u64::from(row);
    let band_rows = (fit / step * step).clamp(1, u64::from(spec.out_height)) as u32;
    (band_rows, spec.out_height.div_ceil(band_rows))
}

/// The plane's pass on the buffer route, or on the cached route (the same output buffer and
/// bands; the cached route's bind groups add its map and row counters, and its dispatch is
/// [`STEAL_GROUPS`] workgroups that take rows until none are left).
pub(in crate::gpu) fn pass(b: &PassBuilder<'_>, shared: Shared) -> Pass {
    let (spec, route) = (&b.spec, b.route);
    let row = row_bytes(spec, route);
    let invocations = b.spec.out_width.div_ceil(pixels_per_invocation(route));
    let size = u64::from(row) * u64::from(b.spec.out_height);
    let direct = b.device.features().contains(wgpu::Features::MAPPABLE_PRIMARY_BUFFERS);
    let usage = if direct { wgpu::BufferUsages::MAP_READ } else { wgpu::BufferUsages::COPY_SRC };
    let dst = b.buffer("latlong", size, wgpu::BufferUsages::STORAGE | usage);
    let (src, src_view) = b.source_texture();
    let (band_rows, bands) = bands(&b.device.limits(), spec, route);
    let rows_taken = (route == Route::Cached).then(|| {
        let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        b.buffer("rows taken", 4 * u64::from(bands.max(4)), usage)
    });
    let (dispatches, seam_dispatches): (Vec<_>, Vec<_>) = (0..bands)
        .map(|k| {
            let first = k * band_rows;
            let rows = band_rows.min(b.spec.out_height - first);
            let band = b.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("band"),
                contents: bytemuck::cast_slice(&[first, rows, 0, k]),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let out = wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &dst,
                offset: u64::from(first) * u64::from(row),
                size: std::num::NonZeroU64::new(u64::from(rows) * u64::from(row)),
            });
            let source = if route == Route::Cached { binding::SRC_STRIPS } else { binding::SRC_TEX };
            let src_entry = (source, wgpu::BindingResource::TextureView(&src_view));
            let (uniforms, band) = (b.uniforms.as_entire_binding(), (binding::BAND, band.as_entire_binding()));
            match (&shared.map, &rows_taken) {
                (Some(map), Some(taken)) => {
                    let map = (binding::MAP_TEX, wgpu::BindingResource::TextureView(map));
                    let common = [(binding::PARAMS, uniforms), src_entry, map, (binding::SRC_SAMPLER, b.sampler()), (binding::DST_QUADS, out), band];
                    let taken = (binding::ROWS_TAKEN, taken.as_entire_binding());
                    let plain = (b.bind(&b.pipe.layout, &[common.as_slice(), &[taken]].concat()), (STEAL_GROUPS, 1));
                    // A dual frame's seam pass: a listed block an invocation, its workgroups
                    // counted when the map was built.
                    let seam = b.seam_pipe.as_ref().zip(shared.seam.as_ref()).map(|(pipe, list)| {
                        let entry = (binding::SEAM, list.list.as_entire_binding());
                        (b.bind(&pipe.layout, &[common.as_slice(), &[entry]].concat()), SeamList::dispatch_offset(k))
                    });
                    (plain, seam)
                }
                _ => {
                    let entries = [(binding::PARAMS, uniforms), src_entry, (binding::SRC_SAMPLER, b.sampler()), (binding::DST_BUF, out), band];
                    ((b.bind(&b.pipe.layout, &entries), (invocations.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP))), None)
                }
            }
        })
        .unzip();
    let seam_dispatches = seam_dispatches.into_iter().flatten().collect();
    let staging = (!direct)
        .then(|| b.buffer("readback", size, wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST));
    let output = Output::Buffer { buffer: dst, size, row };
    Pass { spec: b.spec, route: b.route, variant: b.variant, shared, input: src, output, dispatches, seam_dispatches, staging, rows_taken }
}
