//! The GPU side: the remap pipeline that runs the remap shader (`shaders/`) over an image. Device,
//! pipelines and layouts are made once; each frame only writes its textures, dispatches and
//! reads back. The data flow, file by file:
//!
//! - `context.rs`: the adapter and its device;
//! - `uniforms.rs`: a [`Mapping`] as the shader's uniform block (and the lens and projection
//!   codes), `bindings.rs`: the binding numbers and types the WGSL declares;
//! - `pipelines.rs`: one pipeline a (kind, sampler, lens, projection), made on first use;
//! - `plan.rs`: a frame shape's resources, one pass a plane, on the route of `routes/`
//!   (`texture`, `buffer`, and `cached`, where all tuning for CPU adapters lives);
//! - `positions.rs`: the chain alone, its source positions read back as floats (maps, tiles);
//! - `transfer.rs`: a frame in (upload buffers), the dispatches, and the frame out (readback);
//! - `timing.rs`: stage times on the host's clock and GPU timestamps.

mod bindings;
/// The codes by which the shader tells kernels, lens models and projections apart (its
/// `INTERP`, `LENS` and `PROJECTION` pipeline constants): one table each, a code being its
/// name's place in the table. `build.rs` writes the WGSL constants from these tables into the
/// remap module (`const LENS_OCAM: u32 = 6u;` ...), and the host looks codes up by name with
/// [`codes::code`], so that the two sides cannot disagree, and a name missing from a table does not
/// compile. Its file is included by `build.rs` too: it holds nothing but the tables.
pub mod codes;
mod context;
mod profile;
mod pipelines;
mod specialize;
mod plan;
mod positions;
mod quiet;
mod routes;
mod timing;
mod transfer;
pub mod uniforms;

pub use context::{AdapterPreference, Context};
pub use profile::Profile;
pub use plan::{Plan, Submitted};
pub use timing::Stages;
pub use transfer::Fill;
pub use uniforms::GpuParams;

use std::sync::Arc;

use bindings::*;
use pipelines::{Kind, Pipeline, Variant};
use plan::{Input, Output, Pass};
use routes::buffer::row_bytes;
use routes::cached::{SeamList, Strips, STEAL_GROUPS};
use timing::{Timestamps, BAND, TIMESTAMPS};

use crate::model::Mapping;
use crate::raster::{Channel, View};
use crate::error::check_size;
use crate::{Error, Interp, Sampling};

/// The fixed-point sampling functions every 8-bit route shares (no bindings of its own).
pub const FIXED_POINT_WGSL: &str = include_str!("../../shaders/fixed_point.wgsl");

/// The WGSL files of the remap shader, in the order they are put together: the fixed-point
/// sampling, the shared declarations, the projections, the lenses, the chain and samplers, then
/// one file a route with its entry points.
pub const REMAP_FILES: [(&str, &str); 23] = [
    ("shaders/fixed_point.wgsl", include_str!("../../shaders/fixed_point.wgsl")),
    ("codes.wgsl (generated from src/gpu/codes.rs)", include_str!(concat!(env!("OUT_DIR"), "/codes.wgsl"))),
    ("shaders/params.wgsl", include_str!("../../shaders/params.wgsl")),
    ("shaders/projection.wgsl", include_str!("../../shaders/projection.wgsl")),
    ("shaders/projections/latlong.wgsl", include_str!("../../shaders/projections/latlong.wgsl")),
    ("shaders/projections/perspective.wgsl", include_str!("../../shaders/projections/perspective.wgsl")),
    ("shaders/projections/cylindrical.wgsl", include_str!("../../shaders/projections/cylindrical.wgsl")),
    ("shaders/projections/stereographic.wgsl", include_str!("../../shaders/projections/stereographic.wgsl")),
    ("shaders/projections/fisheye.wgsl", include_str!("../../shaders/projections/fisheye.wgsl")),
    ("shaders/projections/cubemap.wgsl", include_str!("../../shaders/projections/cubemap.wgsl")),
    ("shaders/projections/eac.wgsl", include_str!("../../shaders/projections/eac.wgsl")),
    ("shaders/lens.wgsl", include_str!("../../shaders/lens.wgsl")),
    ("shaders/lenses/kannala_brandt.wgsl", include_str!("../../shaders/lenses/kannala_brandt.wgsl")),
    ("shaders/lenses/double_sphere.wgsl", include_str!("../../shaders/lenses/double_sphere.wgsl")),
    ("shaders/lenses/ocam.wgsl", include_str!("../../shaders/lenses/ocam.wgsl")),
    ("shaders/lenses/eucm.wgsl", include_str!("../../shaders/lenses/eucm.wgsl")),
    ("shaders/lenses/lensfun.wgsl", include_str!("../../shaders/lenses/lensfun.wgsl")),
    ("shaders/lenses/digital.wgsl", include_str!("../../shaders/lenses/digital.wgsl")),
    ("shaders/sample.wgsl", include_str!("../../shaders/sample.wgsl")),
    ("shaders/routes/texture.wgsl", include_str!("../../shaders/routes/texture.wgsl")),
    ("shaders/routes/buffer.wgsl", include_str!("../../shaders/routes/buffer.wgsl")),
    ("shaders/routes/cached.wgsl", include_str!("../../shaders/routes/cached.wgsl")),
    ("shaders/routes/positions.wgsl", include_str!("../../shaders/routes/positions.wgsl")),
];

/// The WGSL source of the remap shader: [`REMAP_FILES`] one after the other.
pub const REMAP_WGSL: &str = concat!(
    include_str!("../../shaders/fixed_point.wgsl"),
    "\n",
    include_str!(concat!(env!("OUT_DIR"), "/codes.wgsl")),
    "\n",
    include_str!("../../shaders/params.wgsl"),
    "\n",
    include_str!("../../shaders/projection.wgsl"),
    "\n",
    include_str!("../../shaders/projections/latlong.wgsl"),
    "\n",
    include_str!("../../shaders/projections/perspective.wgsl"),
    "\n",
    include_str!("../../shaders/projections/cylindrical.wgsl"),
    "\n",
    include_str!("../../shaders/projections/stereographic.wgsl"),
    "\n",
    include_str!("../../shaders/projections/fisheye.wgsl"),
    "\n",
    include_str!("../../shaders/projections/cubemap.wgsl"),
    "\n",
    include_str!("../../shaders/projections/eac.wgsl"),
    "\n",
    include_str!("../../shaders/lens.wgsl"),
    "\n",
    include_str!("../../shaders/lenses/kannala_brandt.wgsl"),
    "\n",
    include_str!("../../shaders/lenses/double_sphere.wgsl"),
    "\n",
    include_str!("../../shaders/lenses/ocam.wgsl"),
    "\n",
    include_str!("../../shaders/lenses/eucm.wgsl"),
    "\n",
    include_str!("../../shaders/lenses/lensfun.wgsl"),
    "\n",
    include_str!("../../shaders/lenses/digital.wgsl"),
    "\n",
    include_str!("../../shaders/sample.wgsl"),
    "\n",
    include_str!("../../shaders/routes/texture.wgsl"),
    "\n",
    include_str!("../../shaders/routes/buffer.wgsl"),
    "\n",
    include_str!("../../shaders/routes/cached.wgsl"),
    "\n",
    include_str!("../../shaders/routes/positions.wgsl"),
);

const WORKGROUP: u32 = 8;
/// Readback is done in bands of rows so that no staging buffer exceeds this many bytes.
const BAND_BYTES: u64 = 64 << 20;

/// How one plane's samples are laid out on the host (and so in the GPU's buffers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlaneFormat {
    /// 4 × 8 bits a pixel.
    Rgba8,
    /// 3 × 8 bits a pixel (buffer routes only; convert to RGBA for the texture route).
    Rgb8,
    /// 4 × 16 bits a pixel, native endian (texture route only).
    Rgba16,
    /// 1 × 8 bits a pixel: a gray image or one plane of a YUV frame.
    Gray8,
    /// 1 × 16 bits a pixel, native endian: one plane of a 10-, 12- or 16-bit YUV frame
    /// (texture route only).
    Gray16,
}

impl PlaneFormat {
    /// Bytes a pixel on the host.
    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            PlaneFormat::Rgba8 => 4,
            PlaneFormat::Rgb8 => 3,
            PlaneFormat::Rgba16 => 8,
            PlaneFormat::Gray8 => 1,
            PlaneFormat::Gray16 => 2,
        }
    }

    /// Bytes a texel of the source texture (RGB goes as RGBA words).
    fn texel_bytes(self) -> usize {
        if self == PlaneFormat::Rgb8 { 4 } else { self.bytes_per_pixel() as usize }
    }

    /// Samples a pixel: 1 for a plane, 3 for RGB, 4 for RGBA.
    pub fn channels(self) -> usize {
        match self {
            PlaneFormat::Gray8 | PlaneFormat::Gray16 => 1,
            PlaneFormat::Rgb8 => 3,
            PlaneFormat::Rgba8 | PlaneFormat::Rgba16 => 4,
        }
    }
}

/// Where a plane's samples live on the GPU while it is remapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Route {
    /// A sampled texture in, a storage texture out: any size up to the texture limit, 8 or 16
    /// bits (RGB goes as RGBA). The route of images whose output no buffer of the device holds.
    Texture,
    /// A texture in (one `textureGather` a pixel; RGB packed into words on upload), a storage
    /// buffer out, packed as on the host (in bands of rows where it is larger than one
    /// storage-buffer binding): 8- and 16-bit images. Much faster on CPU adapters, where storage
    /// textures are emulated.
    Buffer,
    /// The source position of every output pixel computed once, for the frames of a stream:
    /// each frame is then sampling alone, from a texture (one `textureGather` a pixel) into a
    /// storage buffer. 8-bit RGBA, RGB (packed into words on upload) and single planes, and
    /// 16-bit planes of one lens.
    Cached,
}

/// How [`Remapper::plan`] picks each plane's [`Route`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Routing {
    /// One image, or the frames of a moving view (whose uniforms change): the buffer route
    /// where it fits, else textures.
    Still,
    /// Many frames of one shape: as `Still`, but with the cached map on CPU adapters (on GPUs
    /// the chain is cheap next to memory traffic and stays in the shader). Dual stills take
    /// it too, so that they are a stream's frames byte for byte (`still::run_plane`).
    Stream,
    /// This route for every plane (tests and benchmarks).
    Force(Route),
}

/// A channel type [`Remapper::remap`] takes: 8 or 16 bits.
pub trait GpuChannel: Channel + bytemuck::Pod {
    /// The RGBA plane format holding it.
    const FORMAT: PlaneFormat;
}

impl GpuChannel for u8 {
    const FORMAT: PlaneFormat = PlaneFormat::Rgba8;
}

impl GpuChannel for u16 {
    const FORMAT: PlaneFormat = PlaneFormat::Rgba16;
}

/// One plane of a frame: its format, its size and the output's, where its samples sit on the
/// frame's pixel grid, and the colour outside the circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneSpec {
    /// Sample layout.
    pub format: PlaneFormat,
    /// Source plane size.
    pub width: u32,
    /// Source plane height.
    pub height: u32,
    /// Output plane size.
    pub out_width: u32,
    /// Output plane height.
    pub out_height: u32,
    /// Plane to frame coordinates, per axis: `frame = plane · scale + offset` (1 and 0 for a
    /// full-resolution plane; 2 and 0 or −0.5 for subsampled chroma, by its siting).
    pub scale: [f32; 2],
    /// See `scale`.
    pub offset: [f32; 2],
    /// The colour outside the image circle, in sample levels.
    pub fill: [f32; 4],
    /// The largest sample value: 255 for 8 bits, 65535 for 16, 1023 for a 10-bit plane held
    /// in 16 bits (wide kernels overshoot and are clamped to it).
    pub peak: f32,
    /// Whether a dual frame's exposure gains apply to it: not to an alpha plane (coverage,
    /// not light), which keeps its samples as one lens's.
    pub gained: bool,
    /// For a picture done in tiles: which part of the source plane the source holds and which
    /// part of the output plane this output is; `None` for the whole of both.
    pub window: Option<Window>,
}

/// A tile of a picture too large for one texture: the source given is the part of the whole
/// source plane from `src_origin` (its size the spec's `width × height`), and the output made
/// is the part of the whole output plane from `out_origin` (its size the spec's output size).
/// Sampling clamps at the source's edges, so the source must hold every texel the output's
/// kernels reach, except across the plane's own edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// The source's first column and row in the source plane.
    pub src_origin: [u32; 2],
    /// The whole source plane's width and height.
    pub src_plane: [u32; 2],
    /// The output's first column and row in the output plane.
    pub out_origin: [u32; 2],
}

impl PlaneSpec {
    /// A full-resolution plane: the whole image, source and output at the mapping's sizes.
    pub fn full(format: PlaneFormat, width: u32, height: u32, mapping: &Mapping) -> Self {
        Self {
            format,
            width,
            height,
            out_width: mapping.view.width,
            out_height: mapping.view.height,
            scale: [1.0, 1.0],
            offset: [0.0, 0.0],
            fill: [0.0; 4],
            peak: if matches!(format, PlaneFormat::Rgba16 | PlaneFormat::Gray16) { 65535.0 } else { 255.0 },
            gained: true,
            window: None,
        }
    }

    /// Bytes of one source plane on the host.
    pub fn input_len(&self) -> usize {
        self.width as usize * self.height as usize * self.format.bytes_per_pixel() as usize
    }

    /// Bytes of one output plane on the host.
    pub fn output_len(&self) -> usize {
        self.out_width as usize * self.out_height as usize * self.format.bytes_per_pixel() as usize
    }

    /// Field `parity` of an interlaced plane (0 the top field: rows 0, 2, 4, ...; 1 the
    /// bottom one), in and out, as a plane of its own: its row j is the plane's row 2j +
    /// parity, so it sits on the frame's grid at twice the plane's vertical scale, moved by
    /// (parity − 1/2) of the plane's rows. (For 4:2:0 chroma, sited 2 and 0 on the frame,
    /// that puts the top field's chroma a quarter of the way between its luma rows and the
    /// bottom field's three quarters, as MPEG-2's interlaced 4:2:0.)
    pub fn field(&self, parity: u32) -> Self {
        let rows = |h: u32| (h + 1 - parity) / 2;
        Self {
            height: rows(self.height),
            out_height: rows(self.out_height),
            scale: [self.scale[0], 2.0 * self.scale[1]],
            offset: [self.offset[0], self.offset[1] + self.scale[1] * (parity as f32 - 0.5)],
            ..*self
        }
    }
}

/// The compiled remap shader on one device, ready to correct any number of images. Each
/// pipeline is built the first time it is needed: on lavapipe each one is an LLVM compile, and
/// a command uses one or two of the twenty.
pub struct Remapper {
    ctx: Context,
    /// The shader's IR, specialised for each pipeline ([`specialize`]).
    source: specialize::Source,
    /// Nearest, clamp to edge: what `textureGather` needs to pick texels.
    sampler: wgpu::Sampler,
    /// GPU timestamps for [`Remapper::run_timed`], where the device has them.
    timestamps: Option<Timestamps>,
    pipelines: std::sync::Mutex<std::collections::HashMap<(Kind, Variant), Arc<Pipeline>>>,
}

impl Remapper {
    /// Parses and validates the shader for `ctx`'s device; each pipeline's specialisation of
    /// it is compiled when first needed (`specialize.rs`).
    pub fn new(ctx: &Context) -> Result<Self, Error> {
        let device = &ctx.device;
        let source = specialize::Source::new(REMAP_WGSL).map_err(|e| Error::Gpu(format!("compiling the remap shader: {e}")))?;
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor { label: Some("nearest"), ..Default::default() });
        // Timestamps where they bracket the work ([`Profile::timestamps`]);
        // DEFISH_GPU_TIMESTAMPS=1 asks for them anyway (tests of the mechanics).
        let forced = std::env::var_os("DEFISH_GPU_TIMESTAMPS").is_some_and(|v| v == "1");
        let timestamps = (device.features().contains(TIMESTAMPS) && (ctx.profile().timestamps || forced)).then(|| Timestamps::new(ctx));
        Ok(Self { ctx: ctx.clone(), source, sampler, timestamps, pipelines: Default::default() })
    }

    /// The device this remapper runs on.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// Whether plane `spec` can take `route` (a buffer route) on this device: its output fits
    /// one buffer (it is made in bands of rows that fit one binding each), and for
    /// [`Route::Cached`] it is 8-bit or a 16-bit plane and its map (4 × 2 texels a group of
    /// four output pixels) fits the texture limit.
    pub fn fits_buffers(&self, spec: &PlaneSpec, route: Route) -> bool {
        let max = self.ctx.device.limits().max_buffer_size;
        let fits = u64::from(row_bytes(spec, route)) * u64::from(spec.out_height) <= max;
        match (route, spec.format) {
            (Route::Cached, PlaneFormat::Rgba16) | (Route::Texture, _) => false,
            (Route::Buffer, _) => fits,
            // The map has 4 x 2 texels a group of four pixels.
            (Route::Cached, _) => {
                let side = self.ctx.max_side();
                fits && 2 * spec.out_height <= side && 4 * spec.out_width.div_ceil(4) <= side
            }
        }
    }

    /// The route [`Remapper::plan`] takes for `spec` under `routing`.
    pub fn route_for(&self, spec: &PlaneSpec, routing: Routing) -> Route {
        match routing {
            Routing::Force(r) => r,
            Routing::Stream if routes::cached::preferred(&self.ctx) && self.fits_buffers(spec, Route::Cached) => Route::Cached,
            _ if self.fits_buffers(spec, Route::Buffer) => Route::Buffer,
            _ => Route::Texture,
        }
    }

    /// Remaps one frame: `inputs[i]` holds plane `i` as [`PlaneSpec::input_len`] bytes, and
    /// `outputs[i]` receives its [`PlaneSpec::output_len`] bytes.
    pub fn run(&self, plan: &Plan, inputs: &[&[u8]], outputs: &mut [&mut [u8]]) -> Result<(), Error> {
        let frame = self.submit(plan, inputs)?;
        self.finish(plan, frame, outputs)
    }

    /// The first half of [`Remapper::run`]: uploads a frame's planes and queues its remap;
    /// returns at once. The inputs are copied before it returns. Until [`Remapper::finish`]
    /// takes the result, the host is free, for example to fill another plan with the next
    /// frame (a stream keeps two plans, one frame on the GPU while the host works on the
    /// next). A plan takes one frame at a time.
    pub fn submit(&self, plan: &Plan, inputs: &[&[u8]]) -> Result<Submitted, Error> {
        let fill = self.fill_all(plan, inputs)?;
        self.submit_filled(plan, fill)
    }

    /// The second half of [`Remapper::run`]: waits for `frame` (from [`Remapper::submit`] on
    /// the same plan) and copies its planes into `outputs`.
    pub fn finish(&self, plan: &Plan, frame: Submitted, outputs: &mut [&mut [u8]]) -> Result<(), Error> {
        self.finish_timed(plan, frame, outputs, None).map(|_| ())
    }

    /// [`Remapper::finish`] without the copy: waits for `frame` and calls `f` with each plane's
    /// output bytes where the GPU left them (the mapped readback buffers), for example to write
    /// them out. Only for plans whose [`Plan::maps_output`] holds.
    pub fn finish_mapped<R>(&self, plan: &Plan, frame: Submitted, f: impl FnOnce(&[&[u8]]) -> R) -> Result<R, Error> {
        assert!(plan.maps_output(), "finish_mapped takes plans whose readback is the output itself");
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let buffers: Vec<(&wgpu::Buffer, u64)> = plan.passes.iter().map(|p| (p.readback(), p.mapped_len(0))).collect();
        self.map_wait(&buffers, wgpu::MapMode::Read, Some(frame.0))?;
        let views = buffers
            .iter()
            .map(|(b, len)| b.slice(..*len).get_mapped_range())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| Error::Gpu(format!("reading the readback buffer: {e}")));
        let result = views.map(|views| f(&views.iter().map(|v| &v[..]).collect::<Vec<&[u8]>>()));
        for (b, _) in &buffers {
            b.unmap();
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        result
    }

    /// Remaps a whole RGBA image (`src.channels == 4`) through `mapping` and returns the output,
    /// `mapping.view.width × height` RGBA pixels, transparent black outside the circle.
    pub fn remap<T: GpuChannel>(&self, src: View<'_, T>, mapping: &Mapping, interp: impl Into<Sampling>) -> Result<Vec<T>, Error> {
        self.remap_routed(src, mapping, interp, Routing::Still)
    }

    /// [`Remapper::remap`] with the route chosen by `routing`.
    pub fn remap_routed<T: GpuChannel>(
        &self,
        src: View<'_, T>,
        mapping: &Mapping,
        interp: impl Into<Sampling>,
        routing: Routing,
    ) -> Result<Vec<T>, Error> {
        assert_eq!(src.channels, 4, "remap takes RGBA data");
        let spec = PlaneSpec::full(T::FORMAT, src.width, src.height, mapping);
        let mut out = vec![T::default(); spec.output_len() / std::mem::size_of::<T>()];
        let plan = self.plan(mapping, interp, &[spec], routing)?;
        self.run(&plan, &[bytemuck::cast_slice(src.data)], &mut [bytemuck::cast_slice_mut(&mut out)])?;
        Ok(out)
    }

    /// Remaps one 8-bit plane of `format` (gray, RGB or RGBA, packed) with the route chosen by
    /// `routing`; the fill is 0.
    pub fn remap_bytes(
        &self,
        format: PlaneFormat,
        src: View<'_, u8>,
        mapping: &Mapping,
        interp: impl Into<Sampling>,
        routing: Routing,
    ) -> Result<Vec<u8>, Error> {
        let spec = PlaneSpec::full(format, src.width, src.height, mapping);
        let mut out = vec![0u8; spec.output_len()];
        let plan = self.plan(mapping, interp, &[spec], routing)?;
        self.run(&plan, &[src.data], &mut [&mut out])?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    /// Every shader module the program builds parses and validates with naga, with errors that
    /// name the line: shaders/fixed_point.wgsl alone (the kernels example's prelude) and the
    /// remap module; [`REMAP_WGSL`] is [`REMAP_FILES`] in order, and every .wgsl file under
    /// shaders/ is one of them.
    #[test]
    fn shaders_validate() {
        let modules = [("shaders/fixed_point.wgsl", super::FIXED_POINT_WGSL), ("the remap module", super::REMAP_WGSL)];
        for (name, src) in modules {
            let module = naga::front::wgsl::parse_str(src)
                .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(src, name)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(src, name)));
        }
        let joined: Vec<&str> = super::REMAP_FILES.iter().map(|(_, s)| *s).collect();
        assert_eq!(joined.join("\n"), super::REMAP_WGSL);
        let root = env!("CARGO_MANIFEST_DIR");
        let mut found = Vec::new();
        let mut dirs = vec![std::path::PathBuf::from(root).join("shaders")];
        while let Some(dir) = dirs.pop() {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    dirs.push(path);
                } else if path.extension().is_some_and(|e| e == "wgsl") {
                    found.push(path.strip_prefix(root).unwrap().to_str().unwrap().to_owned());
                }
            }
        }
        for f in found {
            assert!(super::REMAP_FILES.iter().any(|(n, _)| *n == f), "{f} is in no shader module");
        }
    }
}
