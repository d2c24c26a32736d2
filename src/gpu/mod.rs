//! The GPU side: choosing an adapter, opening the device, and the remap pipeline that runs
//! `shaders/remap.wgsl` over an image. Device, pipelines and layouts are made once; each image
//! only writes its textures, dispatches and reads back.

pub mod params;
mod quiet;

pub use params::GpuParams;

use std::sync::{mpsc, Arc};

use wgpu::util::DeviceExt;

use crate::geometry::Mapping;
use crate::raster::{Channel, View};
use crate::error::check_size;
use crate::{Error, Interp};

/// The fixed-point sampling functions every 8-bit route shares (no bindings of its own).
pub const FIXED_POINT_WGSL: &str = include_str!("../../shaders/fixed_point.wgsl");

/// The WGSL source of the remap shader: shaders/fixed_point.wgsl, then shaders/remap.wgsl.
pub const REMAP_WGSL: &str =
    concat!(include_str!("../../shaders/fixed_point.wgsl"), "\n", include_str!("../../shaders/remap.wgsl"));

const WORKGROUP: u32 = 8;
/// Workgroups of a cached dispatch, whose invocations take rows until none are left: more than
/// a CPU adapter has compute threads (each takes an equal share of the workgroups, and the
/// first of a thread's workgroups takes rows as long as there are any). The cached route is
/// the CPU adapters' (a GPU takes it only when told to, as the tests do).
const STEAL_GROUPS: u32 = 64;
/// The features GPU stage times need: timestamps written between commands.
const TIMESTAMPS: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS);
/// Readback is done in bands of rows so that no staging buffer exceeds this many bytes.
const BAND_BYTES: u64 = 64 << 20;

/// Which kind of adapter to prefer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AdapterPreference {
    /// A hardware GPU when there is one, else a software (CPU) adapter such as lavapipe.
    #[default]
    Auto,
    /// A software adapter (lavapipe, llvmpipe) even when a GPU is present.
    Cpu,
}

/// An open GPU device with the adapter it came from.
#[derive(Debug, Clone)]
pub struct Context {
    /// The adapter in use.
    pub adapter: wgpu::Adapter,
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl Context {
    /// Opens a device on the best adapter for `pref`: Vulkan first, OpenGL when there is no
    /// Vulkan adapter, and hardware before software.
    pub fn new(pref: AdapterPreference) -> Result<Self, Error> {
        pollster::block_on(Self::new_async(pref))
    }

    async fn new_async(pref: AdapterPreference) -> Result<Self, Error> {
        let adapter = pick_adapter(pref).await.ok_or(Error::NoAdapter)?;
        Self::on(adapter).await
    }

    /// A second device on the same adapter, set up the same way: its own queue (on lavapipe,
    /// its own queue thread and compute threads).
    pub fn sibling(&self) -> Result<Self, Error> {
        pollster::block_on(Self::on(self.adapter.clone()))
    }

    async fn on(adapter: wgpu::Adapter) -> Result<Self, Error> {
        // On a CPU adapter all memory is host memory: mapping the shader's output buffer itself
        // saves a copy into a staging buffer and a copy out of it.
        let mappable = wgpu::Features::MAPPABLE_PRIMARY_BUFFERS;
        let cpu = adapter.get_info().device_type == wgpu::DeviceType::Cpu;
        let mut required_features = wgpu::Features::empty();
        if cpu && adapter.features().contains(mappable) {
            required_features |= mappable;
        }
        // GPU timestamps between commands, for the stage times of `defish bench`.
        if adapter.features().contains(TIMESTAMPS) {
            required_features |= TIMESTAMPS;
        }
        // Ask for the adapter's own limits: the defaults cap textures at 8192 px a side, while
        // lavapipe and most GPUs take 16384.
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("defish"),
                required_features,
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await?;
        // Errors are caught in error scopes around each operation; anything that escapes them
        // must not panic inside wgpu's callback.
        device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
            log_uncaptured(&e);
        }));
        Ok(Self { adapter, device, queue })
    }

    /// One line naming the adapter: name, kind and backend.
    pub fn describe(&self) -> String {
        let i = self.adapter.get_info();
        format!("{} ({:?}, {:?})", i.name, i.device_type, i.backend)
    }

    /// The largest image side the device takes, in pixels.
    pub fn max_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}

fn log_uncaptured(e: &wgpu::Error) {
    if std::env::var_os("DEFISH_DEBUG").is_some() {
        eprintln!("defish: uncaptured GPU error: {e}");
    }
}

/// Ranks adapters: hardware before software, Vulkan before GL; `None` for adapters that cannot
/// run compute shaders.
fn rank(adapter: &wgpu::Adapter, pref: AdapterPreference) -> Option<(u8, u8)> {
    let caps = adapter.get_downlevel_capabilities();
    if !caps.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
        return None;
    }
    let info = adapter.get_info();
    let kind = match (pref, info.device_type) {
        (AdapterPreference::Cpu, wgpu::DeviceType::Cpu) => 0,
        (AdapterPreference::Cpu, _) => return None,
        (_, wgpu::DeviceType::DiscreteGpu) => 0,
        (_, wgpu::DeviceType::IntegratedGpu) => 1,
        (_, wgpu::DeviceType::VirtualGpu) => 2,
        (_, wgpu::DeviceType::Other) => 3,
        (_, wgpu::DeviceType::Cpu) => 4,
    };
    let backend = if info.backend == wgpu::Backend::Vulkan { 0 } else { 1 };
    Some((kind, backend))
}

async fn pick_adapter(pref: AdapterPreference) -> Option<wgpu::Adapter> {
    // Vulkan alone first: probing the GL backend opens an EGL display, which on a headless
    // machine makes the driver print warnings (XDG_RUNTIME_DIR) that users should not see.
    quiet::silence_wayland_log();
    for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let best = instance
            .enumerate_adapters(backends)
            .await
            .into_iter()
            .filter_map(|a| rank(&a, pref).map(|r| (r, a)))
            .min_by_key(|(r, _)| *r);
        if let Some((_, a)) = best {
            return Some(a);
        }
    }
    None
}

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
}

impl PlaneFormat {
    /// Bytes a pixel on the host.
    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            PlaneFormat::Rgba8 => 4,
            PlaneFormat::Rgb8 => 3,
            PlaneFormat::Rgba16 => 8,
            PlaneFormat::Gray8 => 1,
        }
    }

    /// Bytes a texel of the source texture (RGB goes as RGBA words).
    fn texel_bytes(self) -> usize {
        if self == PlaneFormat::Rgb8 { 4 } else { self.bytes_per_pixel() as usize }
    }
}

/// Where a plane's samples live on the GPU while it is remapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Route {
    /// A sampled texture in, a storage texture out: any size up to the texture limit, 8 or 16
    /// bits (RGB goes as RGBA). The route of 16-bit images, and of 8-bit ones whose output no
    /// buffer of the device holds.
    Texture,
    /// A texture in (one `textureGather` a pixel; RGB packed into words on upload), a storage
    /// buffer out, packed as on the host (in bands of rows where it is larger than one
    /// storage-buffer binding): 8-bit images. Much faster on CPU adapters, where storage
    /// textures are emulated.
    Buffer,
    /// The source position of every output pixel computed once, for the frames of a stream:
    /// each frame is then sampling alone, from a texture (one `textureGather` a pixel) into a
    /// storage buffer. 8-bit RGBA, RGB (packed into words on upload) and single planes.
    Cached,
}

/// How [`Remapper::plan`] picks each plane's [`Route`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Routing {
    /// One image: the buffer route where it fits, else textures.
    Still,
    /// Many frames of one shape: as `Still`, but with the cached map on CPU adapters (on GPUs
    /// the chain is cheap next to memory traffic and stays in the shader).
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
}

/// A compute pipeline and the layout of its bind group.
struct Pipeline {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

/// What a pipeline is made for besides its kind: the sampler, the lens model and the output
/// projection (the `INTERP`, `LENS` and `PROJECTION` pipeline constants).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Variant {
    interp: Interp,
    lens: u32,
    projection: u32,
}

impl Variant {
    fn of(mapping: &Mapping, interp: Interp) -> Self {
        Self { interp, lens: params::lens_code(&mapping.lens), projection: params::projection_code(mapping.view.projection) }
    }
}

/// The shader's pipelines: entry point, bindings and, for the buffer routes, bytes a pixel.
/// Each is built for one [`Variant`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Kind {
    TexU8,
    TexU16,
    TexPlane8,
    Buffer(PlaneFormat),
    Cached(PlaneFormat),
    BuildMap,
}

impl Kind {
    fn of(route: Route, format: PlaneFormat) -> Self {
        match (route, format) {
            (Route::Texture, PlaneFormat::Rgba16) => Kind::TexU16,
            (Route::Texture, PlaneFormat::Gray8) => Kind::TexPlane8,
            (Route::Texture, _) => Kind::TexU8,
            (Route::Buffer, f) => Kind::Buffer(f),
            (Route::Cached, f) => Kind::Cached(f),
        }
    }

    fn entry_point(self) -> &'static str {
        match self {
            Kind::TexU8 => "remap_u8",
            Kind::TexU16 => "remap_u16",
            Kind::TexPlane8 => "remap_plane8",
            Kind::Buffer(_) => "remap_buf",
            Kind::Cached(_) => "remap_cached",
            Kind::BuildMap => "build_map",
        }
    }

    fn bindings(self) -> Vec<wgpu::BindGroupLayoutEntry> {
        let rgba8 = storage_texture(wgpu::TextureFormat::Rgba8Uint);
        match self {
            Kind::TexU8 | Kind::TexPlane8 => {
                vec![entry(0, UNIFORM), entry(1, SAMPLED), entry(2, rgba8), entry(7, NEAREST)]
            }
            Kind::TexU16 => vec![
                entry(0, UNIFORM),
                entry(1, SAMPLED),
                entry(3, storage_texture(wgpu::TextureFormat::Rgba16Uint)),
            ],
            Kind::Buffer(_) => {
                vec![entry(0, UNIFORM), entry(1, SAMPLED), entry(7, NEAREST), entry(5, STORAGE), entry(10, UNIFORM)]
            }
            Kind::Cached(_) => vec![
                entry(0, UNIFORM),
                entry(14, SAMPLED_LAYERS),
                entry(9, SAMPLED),
                entry(7, NEAREST),
                entry(8, STORAGE),
                entry(10, UNIFORM),
                entry(13, STORAGE),
            ],
            Kind::BuildMap => vec![entry(0, UNIFORM), entry(8, STORAGE), entry(10, UNIFORM)],
        }
    }

    /// The `BPP` pipeline constant (bytes a pixel of the buffer routes).
    fn bpp(self) -> u32 {
        match self {
            Kind::Buffer(f) | Kind::Cached(f) => f.bytes_per_pixel(),
            _ => 4,
        }
    }
}

/// The compiled remap shader on one device, ready to correct any number of images. Each
/// pipeline is built the first time it is needed: on lavapipe each one is an LLVM compile, and
/// a command uses one or two of the twenty.
pub struct Remapper {
    ctx: Context,
    module: wgpu::ShaderModule,
    /// Nearest, clamp to edge: what `textureGather` needs to pick texels.
    sampler: wgpu::Sampler,
    /// GPU timestamps for [`Remapper::run_timed`], where the device has them.
    timestamps: Option<Timestamps>,
    pipelines: std::sync::Mutex<std::collections::HashMap<(Kind, Variant), Arc<Pipeline>>>,
}

/// The GPU resources for remapping frames of one shape: textures or buffers, parameters, bind
/// groups and readback buffers, made once by [`Remapper::plan`] and used for every frame.
pub struct Plan {
    passes: Vec<Pass>,
    /// The last submission that used the plan's buffers. (A plan is shared between the thread
    /// that fills and queues a stream's frames and the one that reads them.)
    last: std::sync::Mutex<Option<wgpu::SubmissionIndex>>,
}

/// A frame queued by [`Remapper::submit`], for [`Remapper::finish`].
#[must_use = "a submitted frame is read with Remapper::finish"]
#[derive(Debug)]
pub struct Submitted(wgpu::SubmissionIndex);

struct Pass {
    spec: PlaneSpec,
    route: Route,
    variant: Variant,
    shared: Shared,
    input: Input,
    output: Output,
    /// Bind groups and workgroups of the dispatches that make the plane: one, or one a band of
    /// rows for an output larger than one storage-buffer binding.
    dispatches: Vec<(wgpu::BindGroup, (u32, u32))>,
    /// Where the output is copied to be read back; `None` where the output buffer itself is
    /// mapped (CPU adapters).
    staging: Option<wgpu::Buffer>,
    /// The cached route's counters of rows taken, one a band, cleared before each frame.
    rows_taken: Option<wgpu::Buffer>,
}

/// What the passes of a plan and of its twins share: the uniforms and the cached route's map.
#[derive(Clone)]
struct Shared {
    uniforms: wgpu::Buffer,
    map: Option<wgpu::TextureView>,
}

/// A plane's source texture and the mapped upload buffer it is filled through: rows of
/// `stride` bytes (RGB packed into words on the way), copied into the texture at the head of
/// each frame's submission. Without an upload buffer (a plane larger than the device's largest
/// buffer) the texture is written with `Queue::write_texture`.
struct Input {
    texture: wgpu::Texture,
    upload: Option<wgpu::Buffer>,
    stride: u32,
    /// Rows from one layer to the next in the upload layout: the height, made odd where there
    /// are several layers, so that the same row of every layer does not fall in the same cache
    /// set (layers a power of two of bytes apart made writing a row's pieces 2x slower).
    layer_rows: u32,
    /// The layout of the texture's texels where the image is cut into strips.
    strips: Option<Strips>,
}

enum Output {
    /// A storage texture `texels` wide, read back in bands of `band_rows` rows of `padded`
    /// bytes (the 256-byte row alignment of texture copies).
    Texture { texture: wgpu::Texture, texels: u32, padded: u32, band_rows: u32 },
    /// A storage buffer of `size` bytes in rows of `row` bytes ([`row_bytes`]), read back whole.
    Buffer { buffer: wgpu::Buffer, size: u64, row: u32 },
}

impl Plan {
    /// The planes, in the order [`Remapper::run`] takes them.
    pub fn planes(&self) -> impl Iterator<Item = &PlaneSpec> {
        self.passes.iter().map(|p| &p.spec)
    }

    /// The route each plane takes.
    pub fn routes(&self) -> impl Iterator<Item = Route> + '_ {
        self.passes.iter().map(|p| p.route)
    }

    /// Whether every plane's readback buffer holds exactly its output bytes (a buffer route
    /// whose rows need no padding), so that [`Remapper::finish_mapped`] can hand them over.
    pub fn maps_output(&self) -> bool {
        self.passes.iter().all(|p| matches!(p.output, Output::Buffer { size, .. } if size == p.spec.output_len() as u64))
    }
}

/// Pixels of a row one invocation makes at a time on a buffer route: a group of four (the
/// buffer route) or a block of sixteen (the cached route, whose invocations make whole rows).
fn pixels_per_invocation(route: Route) -> u32 {
    if route == Route::Cached { 16 } else { 4 }
}

/// Bytes of an output row on a buffer route: whole invocations' worth of pixels, as the shader
/// writes them.
fn row_bytes(spec: &PlaneSpec, route: Route) -> u32 {
    let px = pixels_per_invocation(route);
    spec.out_width.div_ceil(px) * px * spec.format.bytes_per_pixel()
}

/// The width of the cached route's source strips (the last one narrower): footprints along
/// a column of the source then lie a strip's row apart in memory, not an image row; with the
/// margin column a strip's rows are 128 texels, 512 bytes of RGBA, as long as lavapipe's own
/// rows, so that its copy of a layer is one `memcpy` (benches/NOTES.md, steps 37–39).
const STRIP_PIXELS: u32 = 127;
/// The most strips a source is cut into: the map's texel words have 7 bits for the strip.
const MAX_STRIPS: u32 = 128;

/// The cached route's source layout: `count` vertical strips of `width` pixels (the last one
/// narrower, and one strip for images up to `STRIP_PIXELS` wide), each a layer of a texture
/// array `width + 1` texels wide and as high as the image. Layer `s` holds image columns
/// `s * width ..= (s + 1) * width`, the last of them repeating the next strip's first column
/// (or the image's last one), so that a 2 x 2 footprint lies in one layer, as clamp to edge
/// would make it. The map's texel words hold x + 1 (9 bits), the layer (7 bits) and y + 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Strips {
    width: u32,
    count: u32,
}

impl Strips {
    /// The strips of plane `spec` on `route`; `None` where the source is one texture
    /// (every route but the cached one).
    fn of(spec: &PlaneSpec, route: Route) -> Option<Self> {
        if route != Route::Cached {
            return None;
        }
        let width = spec.width.min(STRIP_PIXELS).max(spec.width.div_ceil(MAX_STRIPS));
        Some(Self { width, count: spec.width.div_ceil(width) })
    }
}

fn entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry { binding, visibility: wgpu::ShaderStages::COMPUTE, ty, count: None }
}

const STORAGE: wgpu::BindingType = wgpu::BindingType::Buffer {
    ty: wgpu::BufferBindingType::Storage { read_only: false },
    has_dynamic_offset: false,
    min_binding_size: None,
};

const UNIFORM: wgpu::BindingType = wgpu::BindingType::Buffer {
    ty: wgpu::BufferBindingType::Uniform,
    has_dynamic_offset: false,
    min_binding_size: None,
};

const NEAREST: wgpu::BindingType = wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering);

const SAMPLED: wgpu::BindingType = wgpu::BindingType::Texture {
    sample_type: wgpu::TextureSampleType::Uint,
    view_dimension: wgpu::TextureViewDimension::D2,
    multisampled: false,
};

const SAMPLED_LAYERS: wgpu::BindingType = wgpu::BindingType::Texture {
    sample_type: wgpu::TextureSampleType::Uint,
    view_dimension: wgpu::TextureViewDimension::D2Array,
    multisampled: false,
};

fn storage_texture(format: wgpu::TextureFormat) -> wgpu::BindingType {
    wgpu::BindingType::StorageTexture {
        access: wgpu::StorageTextureAccess::WriteOnly,
        format,
        view_dimension: wgpu::TextureViewDimension::D2,
    }
}

impl Remapper {
    /// Compiles the shader (and validates it) on `ctx`'s device.
    pub fn new(ctx: &Context) -> Result<Self, Error> {
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("remap.wgsl"),
            source: wgpu::ShaderSource::Wgsl(REMAP_WGSL.into()),
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("compiling the remap shader: {e}")));
        }
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor { label: Some("nearest"), ..Default::default() });
        // Timestamps on GPUs. lavapipe has them, but its values do not bracket the work between
        // them: the same 16 MB texture copy read 2.5-3 ms on one plan and 0.1 ms on another
        // (benches/NOTES.md, step 19); there the host's timers are the measure.
        // DEFISH_GPU_TIMESTAMPS=1 asks for them anyway (tests of the mechanics).
        let cpu = ctx.adapter.get_info().device_type == wgpu::DeviceType::Cpu;
        let forced = std::env::var_os("DEFISH_GPU_TIMESTAMPS").is_some_and(|v| v == "1");
        let timestamps = (device.features().contains(TIMESTAMPS) && (!cpu || forced)).then(|| Timestamps::new(ctx));
        Ok(Self { ctx: ctx.clone(), module, sampler, timestamps, pipelines: Default::default() })
    }

    /// The pipeline `kind` in `variant` (sampler, lens, projection), built on first use
    /// (inside the caller's error scope).
    fn pipeline(&self, kind: Kind, variant: Variant) -> Arc<Pipeline> {
        let mut pipelines = self.pipelines.lock().unwrap_or_else(|p| p.into_inner());
        let made = pipelines.entry((kind, variant)).or_insert_with(|| {
            let device = &self.ctx.device;
            let name = kind.entry_point();
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(name),
                entries: &kind.bindings(),
            });
            let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(name),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(name),
                layout: Some(&pipeline_layout),
                module: &self.module,
                entry_point: Some(name),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &[
                        ("BPP", f64::from(kind.bpp())),
                        ("INTERP", f64::from(variant.interp.shader_code())),
                        ("LENS", f64::from(variant.lens)),
                        ("PROJECTION", f64::from(variant.projection)),
                    ],
                    ..Default::default()
                },
                cache: None,
            });
            Arc::new(Pipeline { layout, pipeline })
        });
        made.clone()
    }

    /// The device this remapper runs on.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// Whether plane `spec` can take `route` (a buffer route) on this device: 8-bit, its
    /// output fits one buffer (it is made in bands of rows that fit one binding each), and for
    /// [`Route::Cached`] its map (4 × 2 texels a group of four output pixels) fits the texture
    /// limit.
    pub fn fits_buffers(&self, spec: &PlaneSpec, route: Route) -> bool {
        let max = self.ctx.device.limits().max_buffer_size;
        let fits = u64::from(row_bytes(spec, route)) * u64::from(spec.out_height) <= max;
        match (route, spec.format) {
            (_, PlaneFormat::Rgba16) | (Route::Texture, _) => false,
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
        let cpu = self.ctx.adapter.get_info().device_type == wgpu::DeviceType::Cpu;
        match routing {
            Routing::Force(r) => r,
            Routing::Stream if cpu && self.fits_buffers(spec, Route::Cached) => Route::Cached,
            _ if self.fits_buffers(spec, Route::Buffer) => Route::Buffer,
            _ => Route::Texture,
        }
    }

    /// Makes the GPU resources for frames whose planes are `planes`, remapped through
    /// `mapping` (whose output size is the frame's; each plane's output size is its own).
    pub fn plan(&self, mapping: &Mapping, interp: Interp, planes: &[PlaneSpec], routing: Routing) -> Result<Plan, Error> {
        let max = self.ctx.max_side();
        for p in planes {
            check_size("input image", p.width, p.height, max)?;
            check_size("output", p.out_width, p.out_height, max)?;
        }
        let routes: Vec<Route> = planes.iter().map(|p| self.route_for(p, routing)).collect();
        for (p, &r) in planes.iter().zip(&routes) {
            let ok = match r {
                Route::Texture => p.format != PlaneFormat::Rgb8,
                _ => self.fits_buffers(p, r),
            };
            if !ok {
                return Err(Error::Unsupported(format!(
                    "a {}x{} {:?} plane cannot take the {r:?} route on this device",
                    p.width, p.height, p.format
                )));
            }
        }
        let variant = Variant::of(mapping, interp);
        let device = &self.ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let passes: Vec<Pass> =
            planes.iter().zip(&routes).map(|(spec, &route)| self.pass(mapping, variant, spec, route)).collect();
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(Error::Gpu(format!("out of GPU memory: {e}")));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Plan { passes, last: Default::default() })
    }

    /// A second plan for the frames of `plan`: its own inputs, outputs and readback, the same
    /// uniforms and maps. Two plans let a stream keep one frame on the GPU while the host
    /// fills the other.
    pub fn twin(&self, plan: &Plan) -> Result<Plan, Error> {
        let device = &self.ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let passes =
            plan.passes.iter().map(|p| self.pass_with(p.spec, p.route, p.variant, p.shared.clone())).collect();
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(Error::Gpu(format!("out of GPU memory: {e}")));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Plan { passes, last: Default::default() })
    }

    /// The resources of one plane that depend on the mapping alone (its uniforms and, on
    /// the cached route, the map, built here), then the rest of its pass.
    fn pass(&self, mapping: &Mapping, variant: Variant, spec: &PlaneSpec, route: Route) -> Pass {
        let device = &self.ctx.device;
        let mut params = GpuParams::new(mapping, spec);
        if let Some(strips) = Strips::of(spec, route) {
            params.dst.w = strips.width;
        }
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let map = (route == Route::Cached).then(|| self.build_map(spec, variant, &uniforms));
        self.pass_with(*spec, route, variant, Shared { uniforms, map })
    }

    /// The cached route's map for plane `spec` (`uniforms`: its parameters): built band by
    /// band of rows into a scratch buffer, each band copied into the map texture, all in one
    /// submission.
    fn build_map(&self, spec: &PlaneSpec, variant: Variant, uniforms: &wgpu::Buffer) -> wgpu::TextureView {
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
                    wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 8, resource: scratch.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 10, resource: band.as_entire_binding() },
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

    /// A plane's pass around its shared resources: inputs, outputs, readback and bind group.
    fn pass_with(&self, spec: PlaneSpec, route: Route, variant: Variant, shared: Shared) -> Pass {
        let device = &self.ctx.device;
        let spec = &spec;
        let uniforms = &shared.uniforms;
        let buffer = |label, size: u64, usage| {
            device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        let texture = |label, width, height, layers, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width, height, depth_or_array_layers: layers },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let bind = |layout: &wgpu::BindGroupLayout, entries: &[(u32, wgpu::BindingResource<'_>)]| {
            let entries: Vec<wgpu::BindGroupEntry<'_>> = entries
                .iter()
                .map(|(binding, resource)| wgpu::BindGroupEntry { binding: *binding, resource: resource.clone() })
                .collect();
            device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("remap"), layout, entries: &entries })
        };
        let pipe = self.pipeline(Kind::of(route, spec.format), variant);
        // Every route's source texture, filled through a mapped upload buffer: a packed 8-bit
        // RGBA pixel (RGB packed on the way) an r32uint texel, so that one textureGather fetches
        // a footprint's four pixels; an 8-bit plane as r8uint; 16-bit RGBA as rgba16uint.
        let source_texture = || {
            let format = match spec.format {
                PlaneFormat::Rgba16 => wgpu::TextureFormat::Rgba16Uint,
                PlaneFormat::Gray8 => wgpu::TextureFormat::R8Uint,
                _ => wgpu::TextureFormat::R32Uint,
            };
            let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
            let strips = Strips::of(spec, route);
            let (width, layers) = strips.map_or((spec.width, 1), |s| (s.width + 1, s.count));
            let src = texture("fisheye", width, spec.height, layers, format, usage);
            let dimension = Some(if strips.is_some() {
                wgpu::TextureViewDimension::D2Array
            } else {
                wgpu::TextureViewDimension::D2
            });
            let view = src.create_view(&wgpu::TextureViewDescriptor { dimension, ..Default::default() });
            let texel = format.block_copy_size(None).expect("an uncompressed format");
            let stride = (width * texel).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
            let layer_rows = if layers > 1 { spec.height | 1 } else { spec.height };
            let size = u64::from(stride) * u64::from(layer_rows) * u64::from(layers);
            let upload = (size <= device.limits().max_buffer_size)
                .then(|| buffer("upload", size, wgpu::BufferUsages::MAP_WRITE | wgpu::BufferUsages::COPY_SRC));
            (Input { texture: src, upload, stride, layer_rows, strips }, view)
        };
        let sampler = wgpu::BindingResource::Sampler(&self.sampler);
        match route {
            Route::Texture => {
                let (out_format, texel_bytes, per_texel) = match spec.format {
                    PlaneFormat::Rgba16 => (wgpu::TextureFormat::Rgba16Uint, 8, 1),
                    // Four 8-bit samples a storage texel: single-channel 8-bit storage
                    // textures are not in WebGPU's core.
                    PlaneFormat::Gray8 => (wgpu::TextureFormat::Rgba8Uint, 4, 4),
                    _ => (wgpu::TextureFormat::Rgba8Uint, 4, 1),
                };
                let (src, src_view) = source_texture();
                let texels = spec.out_width.div_ceil(per_texel);
                let dst = texture(
                    "latlong",
                    texels,
                    spec.out_height,
                    1,
                    out_format,
                    wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
                );
                let dst_view = dst.create_view(&Default::default());
                let src_entry = (1, wgpu::BindingResource::TextureView(&src_view));
                let bind = if spec.format == PlaneFormat::Rgba16 {
                    bind(
                        &pipe.layout,
                        &[(0, uniforms.as_entire_binding()), src_entry, (3, wgpu::BindingResource::TextureView(&dst_view))],
                    )
                } else {
                    bind(
                        &pipe.layout,
                        &[
                            (0, uniforms.as_entire_binding()),
                            src_entry,
                            (2, wgpu::BindingResource::TextureView(&dst_view)),
                            (7, sampler),
                        ],
                    )
                };
                let padded = (texels * texel_bytes).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
                let band_rows = ((BAND_BYTES / u64::from(padded)) as u32).clamp(1, spec.out_height);
                let staging = Some(buffer(
                    "readback",
                    u64::from(padded) * u64::from(band_rows),
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                ));
                Pass {
                    spec: *spec,
                    route,
                    variant,
                    shared,
                    input: src,
                    output: Output::Texture { texture: dst, texels, padded, band_rows },
                    dispatches: vec![(bind, (texels.div_ceil(WORKGROUP), spec.out_height.div_ceil(WORKGROUP)))],
                    staging,
                    rows_taken: None,
                }
            }
            Route::Buffer | Route::Cached => {
                let row = row_bytes(spec, route);
                let invocations = spec.out_width.div_ceil(pixels_per_invocation(route));
                let size = u64::from(row) * u64::from(spec.out_height);
                let direct = device.features().contains(wgpu::Features::MAPPABLE_PRIMARY_BUFFERS);
                let usage = if direct { wgpu::BufferUsages::MAP_READ } else { wgpu::BufferUsages::COPY_SRC };
                let dst = buffer("latlong", size, wgpu::BufferUsages::STORAGE | usage);
                let (src, src_view) = source_texture();
                // Bands of rows, each within one binding, starting at aligned offsets.
                let limits = device.limits();
                let align = u64::from(limits.min_storage_buffer_offset_alignment);
                let step = align / gcd(u64::from(row), align);
                let fit = limits.max_storage_buffer_binding_size / u64::from(row);
                let band_rows = (fit / step * step).clamp(1, u64::from(spec.out_height)) as u32;
                let bands = spec.out_height.div_ceil(band_rows);
                let rows_taken = (route == Route::Cached).then(|| {
                    let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
                    buffer("rows taken", 4 * u64::from(bands.max(4)), usage)
                });
                let dispatches = (0..bands)
                    .map(|k| {
                        let first = k * band_rows;
                        let rows = band_rows.min(spec.out_height - first);
                        let band = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some("band"),
                            contents: bytemuck::cast_slice(&[first, rows, 0, k]),
                            usage: wgpu::BufferUsages::UNIFORM,
                        });
                        let out = wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &dst,
                            offset: u64::from(first) * u64::from(row),
                            size: std::num::NonZeroU64::new(u64::from(rows) * u64::from(row)),
                        });
                        let binding = if route == Route::Cached { 14 } else { 1 };
                        let src_entry = (binding, wgpu::BindingResource::TextureView(&src_view));
                        let (uniforms, band) = (uniforms.as_entire_binding(), (10, band.as_entire_binding()));
                        match (&shared.map, &rows_taken) {
                            (Some(map), Some(taken)) => {
                                let map = (9, wgpu::BindingResource::TextureView(map));
                                let taken = (13, taken.as_entire_binding());
                                let entries = [(0, uniforms), src_entry, map, (7, sampler.clone()), (8, out), band, taken];
                                (bind(&pipe.layout, &entries), (STEAL_GROUPS, 1))
                            }
                            _ => {
                                let entries = [(0, uniforms), src_entry, (7, sampler.clone()), (5, out), band];
                                (bind(&pipe.layout, &entries), (invocations.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP)))
                            }
                        }
                    })
                    .collect();
                let staging = (!direct)
                    .then(|| buffer("readback", size, wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST));
                let output = Output::Buffer { buffer: dst, size, row };
                Pass { spec: *spec, route, variant, shared, input: src, output, dispatches, staging, rows_taken }
            }
        }
    }

    fn pipeline_of(&self, pass: &Pass) -> Arc<Pipeline> {
        self.pipeline(Kind::of(pass.route, pass.spec.format), pass.variant)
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

    /// [`Remapper::submit`] in two steps, for a frame written row by row as it arrives (a
    /// stream reads its input straight into the upload buffers): waits until the plan's last
    /// frame is done with its upload buffers and maps them for writing. The [`Fill`] may go
    /// to another thread; [`Remapper::submit_filled`] queues it.
    pub fn fill_begin(&self, plan: &Plan) -> Result<Fill, Error> {
        let uploads: Vec<(&wgpu::Buffer, u64)> =
            plan.passes.iter().filter_map(|p| p.input.upload.as_ref().map(|b| (b, b.size()))).collect();
        let last = plan.last.lock().expect("plan lock").take();
        self.map_wait(&uploads, wgpu::MapMode::Write, last)?;
        // The Fill owns the mapped buffers from here (it unmaps them when dropped).
        let mut fill = Fill { planes: Vec::with_capacity(plan.passes.len()) };
        for pass in &plan.passes {
            let spec = pass.spec;
            let texture = &pass.input.texture;
            let (stride, rows) = match &pass.input.upload {
                Some(buffer) => (pass.input.stride as usize, Rows::Mapped { buffer: buffer.clone(), view: None }),
                None => {
                    let stride = texture.width() as usize * spec.format.texel_bytes();
                    let rows = pass.input.layer_rows * texture.depth_or_array_layers();
                    (stride, Rows::Host(vec![0; stride * rows as usize]))
                }
            };
            let (strips, layer_rows) = (pass.input.strips, pass.input.layer_rows as usize);
            fill.planes.push(FillPlane { spec, stride, layer_rows, rows, strips });
        }
        for plane in &mut fill.planes {
            if let Rows::Mapped { buffer, view } = &mut plane.rows {
                let mapped = buffer.slice(..).get_mapped_range_mut();
                *view = Some(mapped.map_err(|e| Error::Gpu(format!("writing the upload buffer: {e}")))?);
            }
        }
        Ok(fill)
    }

    /// Queues the frame written into `fill` (from [`Remapper::fill_begin`] on the same plan):
    /// the second half of [`Remapper::submit`].
    pub fn submit_filled(&self, plan: &Plan, fill: Fill) -> Result<Submitted, Error> {
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.release(plan, fill);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        self.encode_copy_in(plan, &mut enc);
        self.encode_compute(plan, &mut enc);
        self.encode_copy_out(plan, &mut enc);
        let index = self.ctx.queue.submit([enc.finish()]);
        *plan.last.lock().expect("plan lock") = Some(index.clone());
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Submitted(index))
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

    /// [`Remapper::finish`]; with `stamps`, the GPU time of the band copies of large textures
    /// (ns), which come after the frame's submission.
    fn finish_timed(
        &self,
        plan: &Plan,
        frame: Submitted,
        outputs: &mut [&mut [u8]],
        stamps: Option<&Timestamps>,
    ) -> Result<f64, Error> {
        assert_eq!(outputs.len(), plan.passes.len(), "one output a plane");
        for (pass, output) in plan.passes.iter().zip(outputs.iter()) {
            assert_eq!(output.len(), pass.spec.output_len(), "output plane size");
        }
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let whole: Vec<usize> = (0..plan.passes.len()).filter(|&i| plan.passes[i].whole()).collect();
        self.read_out(&plan.passes, &whole, 0, outputs, Some(frame.0))?;
        // Textures too large for one band: a copy, a wait and a read for each band.
        let mut bands_ns = 0.0;
        for (i, pass) in plan.passes.iter().enumerate().filter(|(_, p)| !p.whole()) {
            let Output::Texture { band_rows, .. } = pass.output else { unreachable!("buffers are whole") };
            let mut y0 = 0;
            while y0 < pass.spec.out_height {
                let mut enc = self.ctx.device.create_command_encoder(&Default::default());
                stamps.inspect(|t| enc.write_timestamp(&t.set, BAND));
                pass.copy_out(&mut enc, y0);
                stamps.inspect(|t| enc.write_timestamp(&t.set, BAND + 1));
                let index = self.ctx.queue.submit([enc.finish()]);
                self.read_out(&plan.passes, &[i], y0, outputs, Some(index))?;
                if let Some(t) = stamps {
                    let ns = t.read(&self.ctx, BAND..BAND + 2)?;
                    bands_ns += ns[1] - ns[0];
                }
                y0 += band_rows;
            }
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(bands_ns)
    }

    /// [`Remapper::run`] with each stage waited for in turn and timed: upload (filling the
    /// upload buffers and copying them into the textures), compute, readback (copying out and
    /// reading the mapped output), in seconds, on the host's clock and, where the device has
    /// timestamps, on the GPU's (the GPU's share of each stage).
    pub fn run_timed(&self, plan: &Plan, inputs: &[&[u8]], outputs: &mut [&mut [u8]]) -> Result<Stages, Error> {
        let device = &self.ctx.device;
        let queue = &self.ctx.queue;
        let stamps = self.timestamps.as_ref();
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let wait = |index: wgpu::SubmissionIndex| -> Result<(), Error> {
            device
                .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None })
                .map(|_| ())
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))
        };
        // Each stage's commands between two timestamps: 0-1 upload, 2-3 compute, 4-5 readback.
        let stage = |first: u32, encode: &dyn Fn(&mut wgpu::CommandEncoder)| {
            let mut enc = device.create_command_encoder(&Default::default());
            stamps.inspect(|t| enc.write_timestamp(&t.set, first));
            encode(&mut enc);
            stamps.inspect(|t| enc.write_timestamp(&t.set, first + 1));
            queue.submit([enc.finish()])
        };
        let clock = std::time::Instant::now();
        let fill = self.fill_all(plan, inputs)?;
        self.release(plan, fill);
        wait(stage(0, &|enc| self.encode_copy_in(plan, enc)))?;
        let uploaded = clock.elapsed().as_secs_f64();
        wait(stage(2, &|enc| self.encode_compute(plan, enc)))?;
        let computed = clock.elapsed().as_secs_f64();
        let index = stage(4, &|enc| self.encode_copy_out(plan, enc));
        *plan.last.lock().expect("plan lock") = Some(index.clone());
        let bands_ns = self.finish_timed(plan, Submitted(index), outputs, stamps)?;
        let done = clock.elapsed().as_secs_f64();
        let gpu = match stamps {
            Some(t) => {
                let ns = t.read(&self.ctx, 0..6)?;
                Some([ns[1] - ns[0], ns[3] - ns[2], ns[5] - ns[4] + bands_ns].map(|v| v.max(0.0) * 1e-9))
            }
            None => None,
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Stages { host: [uploaded, computed - uploaded, done - computed], gpu })
    }

    /// A [`Fill`] of the plan's planes from `inputs` (each [`PlaneSpec::input_len`] bytes).
    fn fill_all(&self, plan: &Plan, inputs: &[&[u8]]) -> Result<Fill, Error> {
        assert_eq!(inputs.len(), plan.passes.len(), "one input a plane");
        let mut fill = self.fill_begin(plan)?;
        for (i, (pass, input)) in plan.passes.iter().zip(inputs).enumerate() {
            assert_eq!(input.len(), pass.spec.input_len(), "input plane size");
            fill.write_rows(i, 0, input);
        }
        Ok(fill)
    }

    /// Hands a filled frame to its textures: unmaps the upload buffers (copied at the head of
    /// the frame's commands) and writes the planes held on the host through the queue.
    fn release(&self, plan: &Plan, mut fill: Fill) {
        assert_eq!(fill.planes.len(), plan.passes.len(), "a fill of this plan");
        for (pass, plane) in plan.passes.iter().zip(std::mem::take(&mut fill.planes)) {
            match plane.rows {
                Rows::Mapped { buffer, view } => {
                    assert!(Some(&buffer) == pass.input.upload.as_ref(), "a fill of this plan");
                    drop(view);
                    buffer.unmap();
                }
                Rows::Host(data) => {
                    let texture = &pass.input.texture;
                    self.ctx.queue.write_texture(
                        texture.as_image_copy(),
                        &data,
                        wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(plane.stride as u32),
                            rows_per_image: Some(pass.input.layer_rows),
                        },
                        texture.size(),
                    );
                }
            }
        }
    }

    /// The copies of the upload buffers into the source textures.
    fn encode_copy_in(&self, plan: &Plan, enc: &mut wgpu::CommandEncoder) {
        for pass in &plan.passes {
            let Input { texture, upload: Some(upload), stride, layer_rows, .. } = &pass.input else { continue };
            enc.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer: upload,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(*stride),
                        rows_per_image: Some(*layer_rows),
                    },
                },
                texture.as_image_copy(),
                texture.size(),
            );
        }
    }

    /// The compute passes of all planes.
    fn encode_compute(&self, plan: &Plan, enc: &mut wgpu::CommandEncoder) {
        for pass in &plan.passes {
            if let Some(taken) = &pass.rows_taken {
                enc.clear_buffer(taken, 0, None);
            }
            let mut cp = enc.begin_compute_pass(&Default::default());
            cp.set_pipeline(&self.pipeline_of(pass).pipeline);
            for (bind, groups) in &pass.dispatches {
                cp.set_bind_group(0, bind, &[]);
                cp.dispatch_workgroups(groups.0, groups.1, 1);
            }
        }
    }

    /// The copies into the staging buffers of the planes read back whole.
    fn encode_copy_out(&self, plan: &Plan, enc: &mut wgpu::CommandEncoder) {
        for pass in plan.passes.iter().filter(|p| p.whole()) {
            pass.copy_out(enc, 0);
        }
    }

    /// Maps the first `len` bytes of each of `buffers` for `mode` and waits until they are:
    /// for submission `after` (the last one that uses them), or for all work queued. Buffers
    /// that no queued work uses (a plan's first frame) are mapped at once, without waiting for
    /// the work queued before (the stream's map builds: benches/NOTES.md, step 35).
    fn map_wait(
        &self,
        buffers: &[(&wgpu::Buffer, u64)],
        mode: wgpu::MapMode,
        after: Option<wgpu::SubmissionIndex>,
    ) -> Result<(), Error> {
        if buffers.is_empty() {
            return Ok(());
        }
        let (tx, rx) = mpsc::channel();
        for &(b, len) in buffers {
            let tx = tx.clone();
            b.slice(..len).map_async(mode, move |r| {
                let _ = tx.send(r);
            });
        }
        drop(tx);
        let device = &self.ctx.device;
        let poll_error = |e| Error::Gpu(format!("waiting for the GPU: {e}"));
        device.poll(wgpu::PollType::Poll).map_err(poll_error)?;
        let mut mapped = 0;
        while let Ok(r) = rx.try_recv() {
            r.map_err(|e| Error::Gpu(format!("mapping a buffer: {e}")))?;
            mapped += 1;
        }
        if mapped < buffers.len() {
            device.poll(wgpu::PollType::Wait { submission_index: after, timeout: None }).map_err(poll_error)?;
            for r in rx.iter() {
                r.map_err(|e| Error::Gpu(format!("mapping a buffer: {e}")))?;
            }
        }
        Ok(())
    }

    /// Maps the readback buffers of passes `which` (rows from `y0`), waits, and copies the
    /// pixels out without the row padding and the packing's slack.
    fn read_out(
        &self,
        passes: &[Pass],
        which: &[usize],
        y0: u32,
        outputs: &mut [&mut [u8]],
        after: Option<wgpu::SubmissionIndex>,
    ) -> Result<(), Error> {
        if which.is_empty() {
            return Ok(());
        }
        let buffers: Vec<(&wgpu::Buffer, u64)> =
            which.iter().map(|&i| (passes[i].readback(), passes[i].mapped_len(y0))).collect();
        self.map_wait(&buffers, wgpu::MapMode::Read, after)?;
        for &i in which {
            let p = &passes[i];
            {
                let view = p
                    .readback()
                    .slice(..p.mapped_len(y0))
                    .get_mapped_range()
                    .map_err(|e| Error::Gpu(format!("reading the readback buffer: {e}")))?;
                let out = &mut *outputs[i];
                let line = (p.spec.out_width * p.spec.format.bytes_per_pixel()) as usize;
                let (stride, rows) = match p.output {
                    Output::Buffer { row, .. } => (row as usize, p.spec.out_height as usize),
                    Output::Texture { padded, band_rows, .. } => {
                        (padded as usize, band_rows.min(p.spec.out_height - y0) as usize)
                    }
                };
                let out = &mut out[y0 as usize * line..(y0 as usize + rows) * line];
                if stride == line {
                    out.copy_from_slice(&view[..out.len()]);
                } else {
                    for (dst, src) in out.chunks_exact_mut(line).zip(view.chunks(stride)) {
                        dst.copy_from_slice(&src[..line]);
                    }
                }
            }
            p.readback().unmap();
        }
        Ok(())
    }

    /// Remaps a whole RGBA image (`src.channels == 4`) through `mapping` and returns the output,
    /// `mapping.view.width × height` RGBA pixels, transparent black outside the circle.
    pub fn remap<T: GpuChannel>(&self, src: View<'_, T>, mapping: &Mapping, interp: Interp) -> Result<Vec<T>, Error> {
        self.remap_routed(src, mapping, interp, Routing::Still)
    }

    /// [`Remapper::remap`] with the route chosen by `routing`.
    pub fn remap_routed<T: GpuChannel>(
        &self,
        src: View<'_, T>,
        mapping: &Mapping,
        interp: Interp,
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
        interp: Interp,
        routing: Routing,
    ) -> Result<Vec<u8>, Error> {
        let spec = PlaneSpec::full(format, src.width, src.height, mapping);
        let mut out = vec![0u8; spec.output_len()];
        let plan = self.plan(mapping, interp, &[spec], routing)?;
        self.run(&plan, &[src.data], &mut [&mut out])?;
        Ok(out)
    }
}

/// The stage times of one frame from [`Remapper::run_timed`] (seconds): upload, compute,
/// readback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stages {
    /// On the host's clock, each stage waited for in turn.
    pub host: [f64; 3],
    /// The GPU's own time for each stage's commands, from timestamps, where the device has them.
    pub gpu: Option<[f64; 3]>,
}

/// The first of the two timestamps around each band copy of a large texture.
const BAND: u32 = 6;

/// A query set of GPU timestamps and the buffers to read it back.
struct Timestamps {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    /// Nanoseconds a timestamp tick.
    period: f64,
}

impl Timestamps {
    fn new(ctx: &Context) -> Self {
        let count = BAND + 2;
        let size = u64::from(count) * 8;
        let buffer = |label, usage| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        Self {
            set: ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("stages"),
                ty: wgpu::QueryType::Timestamp,
                count,
            }),
            resolve: buffer("timestamps", wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            read: buffer("timestamps read", wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST),
            period: f64::from(ctx.queue.get_timestamp_period()),
        }
    }

    /// The timestamps `range` (written and submitted before), in nanoseconds.
    fn read(&self, ctx: &Context, range: std::ops::Range<u32>) -> Result<Vec<f64>, Error> {
        let len = u64::from(range.end - range.start) * 8;
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.resolve_query_set(&self.set, range, &self.resolve, 0);
        enc.copy_buffer_to_buffer(&self.resolve, 0, &self.read, 0, len);
        let index = ctx.queue.submit([enc.finish()]);
        let slice = self.read.slice(..len);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        ctx.device
            .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        rx.recv()
            .map_err(|_| Error::Gpu("reading timestamps: no answer".into()))?
            .map_err(|e| Error::Gpu(format!("reading timestamps: {e}")))?;
        let ticks: Vec<f64> = {
            let view = slice.get_mapped_range().map_err(|e| Error::Gpu(format!("reading timestamps: {e}")))?;
            view.chunks_exact(8)
                .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as f64 * self.period)
                .collect()
        };
        self.read.unmap();
        Ok(ticks)
    }
}

impl Pass {
    /// Whether the output comes back in one piece (buffers, and textures of one band).
    fn whole(&self) -> bool {
        match self.output {
            Output::Buffer { .. } => true,
            Output::Texture { band_rows, .. } => band_rows == self.spec.out_height,
        }
    }

    /// The buffer mapped to read the output: the staging buffer, or the output buffer itself.
    fn readback(&self) -> &wgpu::Buffer {
        match (&self.staging, &self.output) {
            (Some(staging), _) => staging,
            (None, Output::Buffer { buffer, .. }) => buffer,
            (None, Output::Texture { .. }) => unreachable!("textures are read through a staging buffer"),
        }
    }

    /// Bytes of the readback buffer that hold the band from row `y0`.
    fn mapped_len(&self, y0: u32) -> u64 {
        match self.output {
            Output::Buffer { size, .. } => size,
            Output::Texture { padded, band_rows, .. } => {
                u64::from(padded) * u64::from(band_rows.min(self.spec.out_height - y0))
            }
        }
    }

    fn copy_out(&self, enc: &mut wgpu::CommandEncoder, y0: u32) {
        match &self.output {
            Output::Buffer { buffer, size, .. } => {
                if let Some(staging) = &self.staging {
                    enc.copy_buffer_to_buffer(buffer, 0, staging, 0, *size);
                }
            }
            Output::Texture { texture, texels, padded, band_rows } => {
                let rows = (*band_rows).min(self.spec.out_height - y0);
                enc.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture,
                        mip_level: 0,
                        origin: wgpu::Origin3d { x: 0, y: y0, z: 0 },
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer: self.readback(),
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(*padded),
                            rows_per_image: Some(rows),
                        },
                    },
                    wgpu::Extent3d { width: *texels, height: rows, depth_or_array_layers: 1 },
                );
            }
        }
    }
}

/// A frame's source planes being written on the host ([`Remapper::fill_begin`]): each
/// plane's mapped upload buffer or, for a plane larger than the device's largest buffer, host
/// memory that goes to its texture through the queue. Dropped without being queued, it unmaps
/// its buffers.
pub struct Fill {
    planes: Vec<FillPlane>,
}

struct FillPlane {
    spec: PlaneSpec,
    /// Bytes from the start of one row to the next.
    stride: usize,
    /// Rows from one layer to the next.
    layer_rows: usize,
    rows: Rows,
    strips: Option<Strips>,
}

enum Rows {
    Mapped { buffer: wgpu::Buffer, view: Option<wgpu::BufferViewMut> },
    Host(Vec<u8>),
}

impl Fill {
    /// Writes rows `first..` of plane `plane` from `src`: whole rows in the plane's layout on
    /// the host (RGB is packed into words on the way).
    pub fn write_rows(&mut self, plane: usize, first: usize, src: &[u8]) {
        let p = &mut self.planes[plane];
        let line = p.spec.width as usize * p.spec.format.bytes_per_pixel() as usize;
        assert!(src.len() % line == 0 && first + src.len() / line <= p.spec.height as usize, "rows of the plane");
        // Rows as the texture holds them: RGB packed into words on the way; where the image is
        // in strips, each row in pieces, one a layer (row by row: strip by strip, reading each
        // row once a strip, was 1.05x the wall time of a stream).
        let bpp = p.spec.format.bytes_per_pixel() as usize;
        let (texel, px) = (p.spec.format.texel_bytes(), line / bpp);
        for (y, row) in (first..).zip(src.chunks_exact(line)) {
            let Some(strips) = p.strips else {
                p.put(y * p.stride, row);
                continue;
            };
            let width = strips.width as usize;
            for s in 0..strips.count as usize {
                // Columns s w ..= (s + 1) w, the last of them the image's last where it ends.
                let x0 = s * width;
                let end = (x0 + width + 1).min(px);
                let at = (s * p.layer_rows + y) * p.stride;
                p.put(at, &row[x0 * bpp..end * bpp]);
                if end - x0 <= width {
                    p.put(at + (end - x0) * texel, &row[(px - 1) * bpp..]);
                }
            }
        }
    }
}

impl FillPlane {
    /// Writes the pixels `src` (whole pixels of the plane's format) at byte `at` of the
    /// texture's rows.
    fn put(&mut self, at: usize, src: &[u8]) {
        let len = src.len() / self.spec.format.bytes_per_pixel() as usize * self.spec.format.texel_bytes();
        let mut dst = match &mut self.rows {
            Rows::Mapped { view, .. } => view.as_mut().expect("mapped").slice(at..at + len),
            Rows::Host(data) => wgpu::WriteOnly::from_mut(&mut data[at..at + len]),
        };
        if self.spec.format == PlaneFormat::Rgb8 {
            crate::raster::rgb_to_rgba(dst, src);
        } else {
            dst.copy_from_slice(src);
        }
    }
}

impl Drop for Fill {
    fn drop(&mut self) {
        for plane in &mut self.planes {
            if let Rows::Mapped { buffer, view } = &mut plane.rows {
                view.take();
                buffer.unmap();
            }
        }
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

#[cfg(test)]
mod tests {
    /// Every source width the devices take is cut into at most 128 strips (the map's texel
    /// words have 7 bits for the strip) of at most 510 pixels (9 bits for x + 1), which cover
    /// it with no strip left empty, 127 px wide up to 16256 px.
    #[test]
    fn strips_fit_the_texel_word() {
        use super::{PlaneFormat, PlaneSpec, Route, Strips};
        for width in [1, 2, 126, 127, 128, 255, 1001, 1920, 4096, 16256, 16257, 16383, 16384, 32768] {
            let spec = PlaneSpec { width, height: 8, out_width: 8, out_height: 8, scale: [1.0; 2], offset: [0.0; 2], fill: [0.0; 4], format: PlaneFormat::Rgba8 };
            assert_eq!(Strips::of(&spec, Route::Buffer), None);
            let s = Strips::of(&spec, Route::Cached).unwrap();
            assert!(s.count <= 128 && s.width + 1 < 512, "{width}: {s:?}");
            assert!(s.count * s.width >= width && (s.count - 1) * s.width < width, "{width}: {s:?}");
            if width <= 16256 {
                assert_eq!(s.width, width.min(127), "{width}: {s:?}");
            }
        }
    }

    /// Every shader module the program builds parses and validates with naga, with errors that
    /// name the line: shaders/fixed_point.wgsl alone and in front of shaders/remap.wgsl. Every
    /// .wgsl file in shaders/ is one of them.
    #[test]
    fn shaders_validate() {
        let modules = [("shaders/fixed_point.wgsl", super::FIXED_POINT_WGSL), ("fixed_point + remap", super::REMAP_WGSL)];
        for (name, src) in modules {
            let module = naga::front::wgsl::parse_str(src)
                .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(src, name)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(src, name)));
        }
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let name = path.file_name().unwrap().to_str().unwrap();
                assert!(["fixed_point.wgsl", "remap.wgsl"].contains(&name), "{name} is in no shader module");
            }
        }
    }
}
