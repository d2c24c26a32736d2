//! The GPU side: choosing an adapter, opening the device, and the remap pipeline that runs
//! `shaders/remap.wgsl` over an image. Device, pipelines and layouts are made once; each image
//! only writes its textures, dispatches and reads back.

mod params;
mod quiet;

pub use params::GpuParams;

use std::sync::mpsc;

use wgpu::util::DeviceExt;

use crate::geometry::Mapping;
use crate::raster::{Channel, View};
use crate::{Error, Interp};

/// The WGSL source of the remap shader.
pub const REMAP_WGSL: &str = include_str!("../../shaders/remap.wgsl");

const WORKGROUP: u32 = 8;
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
        // Ask for the adapter's own limits: the defaults cap textures at 8192 px a side, while
        // lavapipe and most GPUs take 16384.
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("defish"),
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

/// How one plane's samples are laid out, on the host and on the GPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlaneFormat {
    /// 4 × 8 bits a pixel (RGB and gray images go through as RGBA).
    Rgba8,
    /// 4 × 16 bits a pixel, native endian.
    Rgba16,
    /// 1 × 8 bits a pixel: a gray image or one plane of a YUV frame. The shader writes four
    /// horizontal neighbours into one RGBA8 texel (8-bit single-channel storage textures are not
    /// in WebGPU's core).
    Gray8,
}

impl PlaneFormat {
    fn texture(self) -> wgpu::TextureFormat {
        match self {
            PlaneFormat::Rgba8 => wgpu::TextureFormat::Rgba8Uint,
            PlaneFormat::Rgba16 => wgpu::TextureFormat::Rgba16Uint,
            PlaneFormat::Gray8 => wgpu::TextureFormat::R8Uint,
        }
    }

    /// Bytes a pixel on the host.
    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            PlaneFormat::Rgba8 => 4,
            PlaneFormat::Rgba16 => 8,
            PlaneFormat::Gray8 => 1,
        }
    }

    /// Output pixels a storage texel.
    fn pixels_per_texel(self) -> u32 {
        if self == PlaneFormat::Gray8 { 4 } else { 1 }
    }

    fn pipeline(self) -> usize {
        self as usize
    }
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
            out_width: mapping.output.width,
            out_height: mapping.output.height,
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

struct Pipeline {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
    out_binding: u32,
}

/// The compiled remap shader on one device, ready to correct any number of images.
pub struct Remapper {
    ctx: Context,
    pipelines: [Pipeline; 3],
}

/// The GPU resources for remapping frames of one shape: textures, parameters, bind groups and
/// readback buffers, made once by [`Remapper::plan`] and used for every frame.
pub struct Plan {
    passes: Vec<Pass>,
}

struct Pass {
    spec: PlaneSpec,
    src: wgpu::Texture,
    dst: wgpu::Texture,
    bind: wgpu::BindGroup,
    staging: wgpu::Buffer,
    /// Output texels a row, and bytes a row in the staging buffer (padded to 256).
    texels: u32,
    padded: u32,
    band_rows: u32,
}

impl Plan {
    /// The planes, in the order [`Remapper::run`] takes them.
    pub fn planes(&self) -> impl Iterator<Item = &PlaneSpec> {
        self.passes.iter().map(|p| &p.spec)
    }
}

impl Remapper {
    /// Compiles the shader and builds the pipelines for every [`PlaneFormat`].
    pub fn new(ctx: &Context) -> Result<Self, Error> {
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("remap.wgsl"),
            source: wgpu::ShaderSource::Wgsl(REMAP_WGSL.into()),
        });
        let pipelines = [
            Self::pipeline(device, &module, PlaneFormat::Rgba8, "remap_u8", 2),
            Self::pipeline(device, &module, PlaneFormat::Rgba16, "remap_u16", 3),
            Self::pipeline(device, &module, PlaneFormat::Gray8, "remap_plane8", 2),
        ];
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("building the remap pipeline: {e}")));
        }
        Ok(Self { ctx: ctx.clone(), pipelines })
    }

    fn pipeline(
        device: &wgpu::Device,
        module: &wgpu::ShaderModule,
        format: PlaneFormat,
        entry: &str,
        out_binding: u32,
    ) -> Pipeline {
        let out_format = match format {
            PlaneFormat::Rgba16 => wgpu::TextureFormat::Rgba16Uint,
            _ => wgpu::TextureFormat::Rgba8Uint,
        };
        let entries = [
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Uint,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: out_binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format: out_format,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                count: None,
            },
        ];
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(entry),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(entry),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&pipeline_layout),
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        Pipeline { layout, pipeline, out_binding }
    }

    /// The device this remapper runs on.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// Makes the GPU resources for frames whose planes are `planes`, remapped through
    /// `mapping` (whose output size is the frame's; each plane's output size is its own).
    pub fn plan(&self, mapping: &Mapping, interp: Interp, planes: &[PlaneSpec]) -> Result<Plan, Error> {
        let max = self.ctx.max_side();
        for p in planes {
            for (what, w, h) in [("input image", p.width, p.height), ("output", p.out_width, p.out_height)] {
                if w > max || h > max {
                    return Err(Error::TooLarge { what, width: w, height: h, max });
                }
            }
        }
        let device = &self.ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let passes = planes.iter().map(|spec| self.pass(mapping, interp, spec)).collect();
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(Error::Gpu(format!("out of GPU memory: {e}")));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Plan { passes })
    }

    fn pass(&self, mapping: &Mapping, interp: Interp, spec: &PlaneSpec) -> Pass {
        let device = &self.ctx.device;
        let pipe = &self.pipelines[spec.format.pipeline()];
        let texture = |label, width, height, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let src = texture(
            "fisheye",
            spec.width,
            spec.height,
            spec.format.texture(),
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        );
        let (texel_bytes, out_format) = match spec.format {
            PlaneFormat::Rgba16 => (8, wgpu::TextureFormat::Rgba16Uint),
            _ => (4, wgpu::TextureFormat::Rgba8Uint),
        };
        let texels = spec.out_width.div_ceil(spec.format.pixels_per_texel());
        let dst = texture(
            "latlong",
            texels,
            spec.out_height,
            out_format,
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let params = GpuParams::new(mapping, interp, spec);
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let src_view = src.create_view(&Default::default());
        let dst_view = dst.create_view(&Default::default());
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("remap"),
            layout: &pipe.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&src_view) },
                wgpu::BindGroupEntry {
                    binding: pipe.out_binding,
                    resource: wgpu::BindingResource::TextureView(&dst_view),
                },
            ],
        });
        let padded = (texels * texel_bytes).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let band_rows = ((BAND_BYTES / u64::from(padded)) as u32).clamp(1, spec.out_height);
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded) * u64::from(band_rows),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Pass { spec: *spec, src, dst, bind, staging, texels, padded, band_rows }
    }

    /// Remaps one frame: `inputs[i]` holds plane `i` as [`PlaneSpec::input_len`] bytes, and
    /// `outputs[i]` receives its [`PlaneSpec::output_len`] bytes.
    pub fn run(&self, plan: &Plan, inputs: &[&[u8]], outputs: &mut [&mut [u8]]) -> Result<(), Error> {
        assert_eq!(inputs.len(), plan.passes.len(), "one input a plane");
        assert_eq!(outputs.len(), plan.passes.len(), "one output a plane");
        let device = &self.ctx.device;
        let queue = &self.ctx.queue;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        for ((pass, input), output) in plan.passes.iter().zip(inputs).zip(outputs.iter()) {
            assert_eq!(input.len(), pass.spec.input_len(), "input plane size");
            assert_eq!(output.len(), pass.spec.output_len(), "output plane size");
            queue.write_texture(
                pass.src.as_image_copy(),
                input,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(pass.spec.width * pass.spec.format.bytes_per_pixel()),
                    rows_per_image: Some(pass.spec.height),
                },
                pass.src.size(),
            );
        }
        // All planes in one submission; planes that fit one band are copied out with it.
        let mut enc = device.create_command_encoder(&Default::default());
        for pass in &plan.passes {
            let pipe = &self.pipelines[pass.spec.format.pipeline()];
            let mut cp = enc.begin_compute_pass(&Default::default());
            cp.set_pipeline(&pipe.pipeline);
            cp.set_bind_group(0, &pass.bind, &[]);
            cp.dispatch_workgroups(pass.texels.div_ceil(WORKGROUP), pass.spec.out_height.div_ceil(WORKGROUP), 1);
        }
        for pass in plan.passes.iter().filter(|p| p.band_rows == p.spec.out_height) {
            pass.copy_band(&mut enc, 0, pass.spec.out_height);
        }
        queue.submit([enc.finish()]);
        let single: Vec<usize> =
            (0..plan.passes.len()).filter(|&i| plan.passes[i].band_rows == plan.passes[i].spec.out_height).collect();
        self.read_bands(&plan.passes, &single, 0, outputs)?;
        // Planes too large for one band: a copy, a wait and a read for each band.
        for (i, pass) in plan.passes.iter().enumerate().filter(|(i, _)| !single.contains(i)) {
            let mut y0 = 0;
            while y0 < pass.spec.out_height {
                let rows = pass.band_rows.min(pass.spec.out_height - y0);
                let mut enc = device.create_command_encoder(&Default::default());
                pass.copy_band(&mut enc, y0, rows);
                queue.submit([enc.finish()]);
                self.read_bands(&plan.passes, &[i], y0, outputs)?;
                y0 += rows;
            }
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(())
    }

    /// Maps the staging buffers of passes `which` (holding rows from `y0`), waits, and copies
    /// the pixels out, without the row padding and the packing's slack.
    fn read_bands(&self, passes: &[Pass], which: &[usize], y0: u32, outputs: &mut [&mut [u8]]) -> Result<(), Error> {
        if which.is_empty() {
            return Ok(());
        }
        let (tx, rx) = mpsc::channel();
        for &i in which {
            let p = &passes[i];
            let rows = p.band_rows.min(p.spec.out_height - y0);
            let tx = tx.clone();
            p.staging.slice(..u64::from(p.padded) * u64::from(rows)).map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        }
        drop(tx);
        self.ctx
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        for r in rx.iter() {
            r.map_err(|e| Error::Gpu(format!("mapping the readback buffer: {e}")))?;
        }
        for &i in which {
            let p = &passes[i];
            let rows = p.band_rows.min(p.spec.out_height - y0);
            let line = (p.spec.out_width * p.spec.format.bytes_per_pixel()) as usize;
            {
                let slice = p.staging.slice(..u64::from(p.padded) * u64::from(rows));
                let view = slice
                    .get_mapped_range()
                    .map_err(|e| Error::Gpu(format!("reading the readback buffer: {e}")))?;
                let out = &mut outputs[i][y0 as usize * line..(y0 + rows) as usize * line];
                for (dst, src) in out.chunks_exact_mut(line).zip(view.chunks(p.padded as usize)) {
                    dst.copy_from_slice(&src[..line]);
                }
            }
            p.staging.unmap();
        }
        Ok(())
    }

    /// Remaps a whole RGBA image (`src.channels == 4`) through `mapping` and returns the output,
    /// `mapping.output.width × height` RGBA pixels, transparent black outside the circle.
    pub fn remap<T: GpuChannel>(&self, src: View<'_, T>, mapping: &Mapping, interp: Interp) -> Result<Vec<T>, Error> {
        assert_eq!(src.channels, 4, "remap takes RGBA data");
        let spec = PlaneSpec::full(T::FORMAT, src.width, src.height, mapping);
        let mut out = vec![T::default(); spec.output_len() / std::mem::size_of::<T>()];
        self.run_once(spec, mapping, interp, bytemuck::cast_slice(src.data), bytemuck::cast_slice_mut(&mut out))?;
        Ok(out)
    }

    /// Remaps a single-channel 8-bit image; black (0) outside the circle.
    pub fn remap_gray8(&self, src: View<'_, u8>, mapping: &Mapping, interp: Interp) -> Result<Vec<u8>, Error> {
        assert_eq!(src.channels, 1, "remap_gray8 takes one channel");
        let spec = PlaneSpec::full(PlaneFormat::Gray8, src.width, src.height, mapping);
        let mut out = vec![0u8; spec.output_len()];
        self.run_once(spec, mapping, interp, src.data, &mut out)?;
        Ok(out)
    }

    fn run_once(&self, spec: PlaneSpec, mapping: &Mapping, interp: Interp, input: &[u8], output: &mut [u8]) -> Result<(), Error> {
        let plan = self.plan(mapping, interp, &[spec])?;
        self.run(&plan, &[input], &mut [output])
    }
}

impl Pass {
    fn copy_band(&self, enc: &mut wgpu::CommandEncoder, y0: u32, rows: u32) {
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.dst,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: y0, z: 0 },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded),
                    rows_per_image: Some(rows),
                },
            },
            wgpu::Extent3d { width: self.texels, height: rows, depth_or_array_layers: 1 },
        );
    }
}

#[cfg(test)]
mod tests {
    /// Every WGSL file in shaders/ parses and validates with naga, with errors that name the line.
    #[test]
    fn shaders_validate() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
        let mut n = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "wgsl") {
                continue;
            }
            let src = std::fs::read_to_string(&path).unwrap();
            let name = path.display().to_string();
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&src, &name)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::all(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&src, &name)));
            n += 1;
        }
        assert!(n > 0, "no .wgsl files in {dir}");
    }
}
