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
/// Whether streams take the cached route on this device ([`Profile::cached_streams`]).
pub(in crate::gpu) fn preferred(ctx: &Context) -> bool {
    ctx.profile().cached_streams
}

pub(in crate::gpu) const STEAL_GROUPS: u32 = 64;

/// The texels of a row of the cached route's source layers: footprints along a column of the
/// source then lie a layer's row apart in memory, not an image row; a strip and its margin
/// columns make rows of 128 texels, 512 bytes of RGBA, as long as lavapipe's own rows, so that
/// its copy of a layer is one `memcpy` (benches/NOTES.md, steps 37–39).
pub(in crate::gpu) const LAYER_TEXELS: u32 = 128;

/// The most strips a source is cut into: the map's texel words have 7 bits for the strip.
pub(in crate::gpu) const MAX_STRIPS: u32 = 128;

/// The cached route's source layout: the image cut into vertical strips of `width` pixels,
/// each a layer of a texture array [`Strips::texels`] wide and as high as the image. A dual
/// frame's halves are cut each on its own (the back half from column `split`, its strips
/// starting a layer of their own), so that no footprint reaches across the middle line; one
/// lens's image is one piece (`split` its width). In each piece, layer `s` holds the piece's
/// columns `s * width - reach ..= (s + 1) * width + reach`, those outside the piece repeating
/// its first or last column, so that the taps of a pixel whose footprint's top-left texel lies
/// in strip `s` lie in its layer, as clamp to the piece's edge would make them: `reach` is 0
/// for the 2 x 2 footprints of nearest and bilinear, 1 for bicubic's 4 x 4 taps (the route's
/// only wide kernel: [`crate::Sampling::cacheable`]). The map's texel
/// words hold the texel's place in its layer plus one (9 bits), the layer (7 bits) and y + 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(in crate::gpu) struct Strips {
    pub(in crate::gpu) width: u32,
    pub(in crate::gpu) count: u32,
    pub(in crate::gpu) split: u32,
    pub(in crate::gpu) reach: u32,
}

impl Strips {
    /// Rows from one layer to the next in the upload layout: the height, made odd where there
    /// are several layers, so that the same row of every layer does not fall in the same cache
    /// set (layers a power of two of bytes apart made writing a row's pieces 2x slower).
    pub(in crate::gpu) fn layer_rows(&self, height: u32) -> u32 {
        if self.count > 1 { height | 1 } else { height }
    }

    /// The strips of plane `spec` on `route` for kernel `interp` (`first_back`: a dual frame's
    /// first column of the back half); `None` where the source is one texture (every route but
    /// the cached one).
    pub(in crate::gpu) fn of(spec: &PlaneSpec, route: Route, interp: Interp, first_back: Option<u32>) -> Option<Self> {
        if route != Route::Cached {
            return None;
        }
        let reach = if interp == Interp::Bicubic { 1 } else { 0 };
        // Two pieces take at most two strips more than the width over the strip's width.
        let (split, most) = match first_back {
            None => (spec.width, MAX_STRIPS),
            Some(s) => (s.min(spec.width), MAX_STRIPS - 2),
        };
        let width = spec.width.min(LAYER_TEXELS - 2 * reach - 1).max(spec.width.div_ceil(most));
        Some(Self { width, count: split.div_ceil(width) + (spec.width - split).div_ceil(width), split, reach })
    }

    /// Texels of a layer's row: the strip and its margins.
    pub(in crate::gpu) fn texels(&self) -> u32 {
        self.width + 2 * self.reach + 1
    }

    /// The pieces of an image `image_width` wide, each cut into strips of its own: its first
    /// column, its end and its first layer.
    pub(in crate::gpu) fn pieces(&self, image_width: u32) -> impl Iterator<Item = (u32, u32, u32)> {
        let front = self.split.div_ceil(self.width);
        [(0, self.split, 0), (self.split, image_width, front)].into_iter().filter(|(lo, hi, _)| hi > lo)
    }
}

/// A dual frame's blocks of sixteen output pixels that blend the two lenses, listed band by
/// band of the output by the map's build on the GPU (`list`, whose layout is `seam`'s in
/// shaders/routes/cached.wgsl), and each band's indirect dispatch of the seam pass, copied
/// from the list's words into `args` after the build (a buffer bound for storage cannot be
/// a dispatch's arguments).
#[derive(Clone)]
pub(in crate::gpu) struct SeamList {
    pub(in crate::gpu) list: wgpu::Buffer,
    pub(in crate::gpu) args: wgpu::Buffer,
}

impl SeamList {
    /// The buffer's words before the build (the header, each band's dispatch at (0, 1, 1),
    /// zero counts, flags and lists; one word where the frame is not dual) and the bands.
    fn initial(device: &wgpu::Device, spec: &PlaneSpec, dual: bool) -> (Vec<u32>, u32) {
        if !dual {
            return (vec![0], 0);
        }
        let (band_rows, bands) = super::buffer::bands(&device.limits(), spec, Route::Cached);
        let blocks = spec.out_width.div_ceil(16);
        let room = blocks * band_rows;
        let mut words = vec![band_rows, bands, room, 0];
        for _ in 0..bands {
            words.extend([0, 1, 1]);
        }
        words.resize(words.len() + bands as usize + (blocks * spec.out_height) as usize + (bands * room) as usize, 0);
        (words, bands)
    }

    /// Where band `k`'s dispatch arguments are in `args`, in bytes.
    pub(in crate::gpu) fn dispatch_offset(k: u32) -> u64 {
        12 * u64::from(k)
    }
}

impl Remapper {
    /// The cached route's map for plane `spec` (`uniforms`: its parameters): built band by
    /// band of rows into a scratch buffer, each band copied into the map texture (both of a
    /// dual frame's layers), all in one submission; and a dual frame's list of the blocks
    /// that blend, with the seam pass's dispatches ([`SeamList`]; a word for one lens).
    pub(in crate::gpu) fn build_map(&self, spec: &PlaneSpec, variant: Variant, uniforms: &wgpu::Buffer) -> (wgpu::TextureView, SeamList) {
        let device = &self.ctx.device;
        let groups = spec.out_width.div_ceil(4);
        let layers = if variant.dual { 2 } else { 1 };
        let size = wgpu::Extent3d { width: 4 * groups, height: 2 * layers * spec.out_height, depth_or_array_layers: 1 };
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
        // copy; bands as large as a cached output's band ([`CACHED_BAND_BYTES`]: lavapipe loses
        // stores past 32 MiB of a binding) that fit one binding. Few bands: lavapipe (Mesa
        // 22.3) builds the dual map's shader again at each band's bind, inlining uniform
        // values, so 4 MiB bands took 28 builds of it for a 3840x1920 dual map, 0.75 s from
        // Mesa's shader cache and 17 s without it (benches/NOTES.md, steps 63 and 64).
        let row = u64::from(16 * groups).next_multiple_of(u64::from(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT));
        let limits = device.limits();
        let cap = super::buffer::CACHED_BAND_BYTES.min(limits.max_storage_buffer_binding_size).min(limits.max_buffer_size);
        let band_rows = ((cap / (2 * row * u64::from(layers))) as u32).clamp(1, spec.out_height);
        // A dual frame's second layer after the first's rows.
        let second = 2 * row * u64::from(band_rows);
        let scratch = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("map band"),
            size: second * u64::from(layers),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let (initial, bands) = SeamList::initial(device, spec, variant.dual);
        let seam = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("seam list"),
            contents: bytemuck::cast_slice(&initial),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        });
        let args_len = SeamList::dispatch_offset(bands);
        let args = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("seam dispatches"),
            size: args_len.max(12),
            usage: wgpu::BufferUsages::INDIRECT | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let b = self.pipeline(Kind::BuildMap(spec.format), variant);
        let mut enc = device.create_command_encoder(&Default::default());
        for first in (0..spec.out_height).step_by(band_rows as usize) {
            let rows = band_rows.min(spec.out_height - first);
            let band = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("map band rows"),
                contents: bytemuck::cast_slice(&[first, rows, (row / 16) as u32, (second / 16) as u32]),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("build_map"),
                layout: &b.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: binding::PARAMS, resource: uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: binding::DST_QUADS, resource: scratch.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: binding::BAND, resource: band.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: binding::SEAM, resource: seam.as_entire_binding() },
                ],
            });
            {
                let mut cp = enc.begin_compute_pass(&Default::default());
                cp.set_pipeline(&b.pipeline);
                cp.set_bind_group(0, &bind, &[]);
                cp.dispatch_workgroups(groups.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP), 1);
            }
            for layer in 0..layers {
                enc.copy_buffer_to_texture(
                    wgpu::TexelCopyBufferInfo {
                        buffer: &scratch,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: second * u64::from(layer),
                            bytes_per_row: Some(row as u32),
                            rows_per_image: Some(2 * rows),
                        },
                    },
                    wgpu::TexelCopyTextureInfo {
                        texture: &map,
                        mip_level: 0,
                        origin: wgpu::Origin3d { x: 0, y: 2 * (layer * spec.out_height + first), z: 0 },
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::Extent3d { width: size.width, height: 2 * rows, depth_or_array_layers: 1 },
                );
            }
        }
        if args_len > 0 {
            enc.copy_buffer_to_buffer(&seam, 16, &args, 0, args_len);
        }
        self.ctx.queue.submit([enc.finish()]);
        (map.create_view(&Default::default()), SeamList { list: seam, args })
    }
}

#[cfg(test)]
mod tests {
    /// Every source width the devices take is cut into at most 128 strips (the map's texel
    /// words have 7 bits for the strip) whose layers are at most 511 texels wide (9 bits for
    /// a texel's place plus one), which cover it with no strip left empty, 127 px wide up to
    /// 16256 px for nearest and bilinear (125 px with bicubic's margins, layers of 128 texels,
    /// up to 16000 px); and so is each half of a dual frame, wherever the split falls.
    #[test]
    fn strips_fit_the_texel_word() {
        use crate::gpu::{Interp, PlaneFormat, PlaneSpec, Route, Strips};
        for (interp, reach) in [(Interp::Nearest, 0), (Interp::Bilinear, 0), (Interp::Bicubic, 1)] {
            for width in [1, 2, 124, 125, 126, 127, 128, 255, 1001, 1920, 4096, 16000, 16001, 16256, 16257, 16383, 16384, 32768] {
                let spec = PlaneSpec { width, height: 8, out_width: 8, out_height: 8, scale: [1.0; 2], offset: [0.0; 2], fill: [0.0; 4], peak: 255.0, format: PlaneFormat::Rgba8, gained: true, window: None };
                assert_eq!(Strips::of(&spec, Route::Buffer, interp, None), None);
                let s = Strips::of(&spec, Route::Cached, interp, None).unwrap();
                assert!(s.count <= 128 && s.texels() < 512 && s.reach == reach, "{width}: {s:?}");
                assert!(s.count * s.width >= width && (s.count - 1) * s.width < width, "{width}: {s:?}");
                assert_eq!(s.pieces(width).collect::<Vec<_>>(), [(0, width, 0)]);
                if width <= 128 * (127 - 2 * reach) {
                    assert_eq!((s.width, s.texels()), (width.min(127 - 2 * reach), width.min(127 - 2 * reach) + 2 * reach + 1), "{width}: {s:?}");
                }
                for split in [0, 1, width / 2, (width / 2 + 63).min(width), width - 1, width] {
                    let s = Strips::of(&spec, Route::Cached, interp, Some(split)).unwrap();
                    assert!(s.count <= 128 && s.texels() < 512, "{width} split {split}: {s:?}");
                    let mut layer = 0;
                    for (lo, hi, first) in s.pieces(width) {
                        let n = (hi - lo).div_ceil(s.width);
                        assert!(first == layer && n * s.width >= hi - lo && (n - 1) * s.width < hi - lo, "{width} split {split}: {s:?}");
                        layer += n;
                    }
                    assert_eq!(layer, s.count, "{width} split {split}: {s:?}");
                }
            }
        }
    }
}
