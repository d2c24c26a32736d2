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

/// A channel type the GPU path handles, with its texture format and entry point.
pub trait GpuChannel: Channel + bytemuck::Pod {
    /// The 4-channel unsigned-integer texture format holding it.
    const FORMAT: wgpu::TextureFormat;
    /// The shader entry point that writes it.
    const ENTRY: &'static str;
    /// Which of the pipelines in [`Remapper`] serves it.
    const INDEX: usize;
}

impl GpuChannel for u8 {
    const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Uint;
    const ENTRY: &'static str = "remap_u8";
    const INDEX: usize = 0;
}

impl GpuChannel for u16 {
    const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Uint;
    const ENTRY: &'static str = "remap_u16";
    const INDEX: usize = 1;
}

struct Pipeline {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
    out_binding: u32,
}

/// The compiled remap shader on one device, ready to correct any number of images.
pub struct Remapper {
    ctx: Context,
    pipelines: [Pipeline; 2],
}

impl Remapper {
    /// Compiles the shader and builds the pipelines for 8- and 16-bit images.
    pub fn new(ctx: &Context) -> Result<Self, Error> {
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("remap.wgsl"),
            source: wgpu::ShaderSource::Wgsl(REMAP_WGSL.into()),
        });
        let pipelines = [
            Self::pipeline(device, &module, u8::FORMAT, u8::ENTRY, 2),
            Self::pipeline(device, &module, u16::FORMAT, u16::ENTRY, 3),
        ];
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("building the remap pipeline: {e}")));
        }
        Ok(Self { ctx: ctx.clone(), pipelines })
    }

    fn pipeline(
        device: &wgpu::Device,
        module: &wgpu::ShaderModule,
        format: wgpu::TextureFormat,
        entry: &str,
        out_binding: u32,
    ) -> Pipeline {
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
                    format,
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

    /// Remaps an RGBA image (`src.channels == 4`) through `mapping` on the GPU and returns the
    /// output, `mapping.output.width × height` RGBA pixels. Outside the circle the output is 0
    /// in every channel (transparent black).
    pub fn remap<T: GpuChannel>(
        &self,
        src: View<'_, T>,
        mapping: &Mapping,
        interp: Interp,
    ) -> Result<Vec<T>, Error> {
        assert_eq!(src.channels, 4, "the GPU path takes RGBA data");
        let (ow, oh) = (mapping.output.width, mapping.output.height);
        let max = self.ctx.max_side();
        for (what, w, h) in [("input image", src.width, src.height), ("output", ow, oh)] {
            if w > max || h > max {
                return Err(Error::TooLarge { what, width: w, height: h, max });
            }
        }
        let device = &self.ctx.device;
        let queue = &self.ctx.queue;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);

        let texel = 4 * std::mem::size_of::<T>() as u32;
        let src_tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("fisheye"),
            size: wgpu::Extent3d { width: src.width, height: src.height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: T::FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        queue.write_texture(
            src_tex.as_image_copy(),
            bytemuck::cast_slice(src.data),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(src.width * texel),
                rows_per_image: Some(src.height),
            },
            src_tex.size(),
        );
        let dst_tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("latlong"),
            size: wgpu::Extent3d { width: ow, height: oh, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: T::FORMAT,
            usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        // A uniform buffer per call, so that remaps from several threads cannot see each
        // other's parameters.
        let params = GpuParams::new(mapping, interp, src.width, src.height);
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });

        let p = &self.pipelines[T::INDEX];
        let src_view = src_tex.create_view(&Default::default());
        let dst_view = dst_tex.create_view(&Default::default());
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("remap"),
            layout: &p.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&src_view),
                },
                wgpu::BindGroupEntry {
                    binding: p.out_binding,
                    resource: wgpu::BindingResource::TextureView(&dst_view),
                },
            ],
        });
        let mut enc = device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&p.pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(ow.div_ceil(WORKGROUP), oh.div_ceil(WORKGROUP), 1);
        }
        queue.submit([enc.finish()]);

        let out = self.read_back::<T>(&dst_tex, ow, oh)?;
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(Error::Gpu(format!("out of GPU memory: {e}")));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(out)
    }

    /// Copies `tex` back to the host in bands of rows, stripping the 256-byte row padding.
    fn read_back<T: GpuChannel>(
        &self,
        tex: &wgpu::Texture,
        width: u32,
        height: u32,
    ) -> Result<Vec<T>, Error> {
        let device = &self.ctx.device;
        let texel = 4 * std::mem::size_of::<T>() as u32;
        let row = width * texel;
        let padded = row.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let band_rows = ((BAND_BYTES / u64::from(padded)) as u32).clamp(1, height);
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded) * u64::from(band_rows),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut out = vec![T::default(); width as usize * height as usize * 4];
        let out_bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut out);
        let mut y0 = 0;
        while y0 < height {
            let rows = band_rows.min(height - y0);
            let mut enc = device.create_command_encoder(&Default::default());
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: tex,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: y0, z: 0 },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &staging,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(rows),
                    },
                },
                wgpu::Extent3d { width, height: rows, depth_or_array_layers: 1 },
            );
            self.ctx.queue.submit([enc.finish()]);
            let used = u64::from(padded) * u64::from(rows);
            let slice = staging.slice(..used);
            let (tx, rx) = mpsc::channel();
            slice.map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
            rx.recv()
                .map_err(|_| Error::Gpu("readback was cancelled".into()))?
                .map_err(|e| Error::Gpu(format!("mapping the readback buffer: {e}")))?;
            {
                let view = slice
                    .get_mapped_range()
                    .map_err(|e| Error::Gpu(format!("reading the readback buffer: {e}")))?;
                let dst_rows = out_bytes
                    [y0 as usize * row as usize..(y0 + rows) as usize * row as usize]
                    .chunks_exact_mut(row as usize);
                for (dst, src) in dst_rows.zip(view.chunks(padded as usize)) {
                    dst.copy_from_slice(&src[..row as usize]);
                }
            }
            staging.unmap();
            y0 += rows;
        }
        Ok(out)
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
