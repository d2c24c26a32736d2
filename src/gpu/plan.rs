//! A plan: the GPU resources for remapping frames of one shape (textures or buffers, uniforms,
//! bind groups, readback), made once and used for every frame. The route of each plane decides
//! what its pass holds (see `routes/`).

use super::*;
use wgpu::util::DeviceExt;

/// The GPU resources for remapping frames of one shape: textures or buffers, parameters, bind
/// groups and readback buffers, made once by [`Remapper::plan`] and used for every frame.
pub struct Plan {
    pub(super) passes: Vec<Pass>,
    /// The last submission that used the plan's buffers. (A plan is shared between the thread
    /// that fills and queues a stream's frames and the one that reads them.)
    pub(super) last: std::sync::Mutex<Option<wgpu::SubmissionIndex>>,
}

/// A frame queued by [`Remapper::submit`], for [`Remapper::finish`].
#[must_use = "a submitted frame is read with Remapper::finish"]
#[derive(Debug)]
pub struct Submitted(pub(super) wgpu::SubmissionIndex);

pub(super) struct Pass {
    pub(super) spec: PlaneSpec,
    pub(super) route: Route,
    pub(super) variant: Variant,
    pub(super) shared: Shared,
    pub(super) input: Input,
    pub(super) output: Output,
    /// Bind groups and workgroups of the dispatches that make the plane: one, or one a band of
    /// rows for an output larger than one storage-buffer binding.
    pub(super) dispatches: Vec<(wgpu::BindGroup, (u32, u32))>,
    /// A dual frame's seam pass on the cached route (one indirect dispatch a band, after the
    /// plain ones: the bind group and the offset of its arguments in `Shared::seam`); empty
    /// elsewhere.
    pub(super) seam_dispatches: Vec<(wgpu::BindGroup, u64)>,
    /// Where the output is copied to be read back; `None` where the output buffer itself is
    /// mapped (CPU adapters).
    pub(super) staging: Option<wgpu::Buffer>,
    /// The cached route's counters of rows taken, one a band, cleared before each frame.
    pub(super) rows_taken: Option<wgpu::Buffer>,
}

/// What the passes of a plan and of its twins share: the uniforms, and the cached route's map
/// and the layout of the source it reads.
#[derive(Clone)]
pub(super) struct Shared {
    pub(super) uniforms: wgpu::Buffer,
    pub(super) map: Option<wgpu::TextureView>,
    /// The cached route's lists of a dual frame's blocks that blend ([`SeamList`]).
    pub(super) seam: Option<SeamList>,
    pub(super) strips: Option<Strips>,
}

/// A plane's source texture and the mapped upload buffer it is filled through: rows of
/// `stride` bytes (RGB packed into words on the way), copied into the texture at the head of
/// each frame's submission. Without an upload buffer (a plane larger than the device's largest
/// buffer) the texture is written with `Queue::write_texture`.
pub(super) struct Input {
    pub(super) texture: wgpu::Texture,
    pub(super) upload: Option<wgpu::Buffer>,
    pub(super) stride: u32,
    /// Rows from one layer to the next in the upload layout: the height, made odd where there
    /// are several layers, so that the same row of every layer does not fall in the same cache
    /// set (layers a power of two of bytes apart made writing a row's pieces 2x slower).
    pub(super) layer_rows: u32,
    /// The layout of the texture's texels where the image is cut into strips.
    pub(super) strips: Option<Strips>,
}

pub(super) enum Output {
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

impl Remapper {
    /// Makes the GPU resources for frames whose planes are `planes`, remapped through
    /// `mapping` (whose output size is the frame's; each plane's output size is its own).
    pub fn plan(&self, mapping: &Mapping, sampling: impl Into<Sampling>, planes: &[PlaneSpec], routing: Routing) -> Result<Plan, Error> {
        let sampling = sampling.into();
        let max = self.ctx.max_side();
        for p in planes {
            check_size("input image", p.width, p.height, max)?;
            check_size("output", p.out_width, p.out_height, max)?;
        }
        // The cached route's map holds one footprint a pixel: antialiasing takes the buffer
        // route, and so does a dual frame whose map's two layers are taller than a texture or
        // whose samples are 16-bit (the seam pass blends 8-bit words, and 16-bit bilinear's
        // weight words have no bits free for the blend).
        let side = self.ctx.max_side();
        let dual_fits = planes.iter().all(|p| 4 * p.out_height <= side && p.format != PlaneFormat::Gray16);
        let cacheable = sampling.cacheable() && (mapping.dual.is_none() || dual_fits);
        let routes: Vec<Route> = planes
            .iter()
            .map(|p| match self.route_for(p, routing) {
                Route::Cached if !cacheable && routing == Routing::Stream => Route::Buffer,
                r => r,
            })
            .collect();
        if !cacheable && routes.contains(&Route::Cached) {
            return Err(Error::Unsupported(format!("the cached route samples without antialiasing (a dual frame's map at most half a texture high, of 8-bit samples), not {sampling:?}")));
        }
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
        let variant = Variant::of(mapping, sampling);
        self.make_plan(|| planes.iter().zip(&routes).map(|(spec, &route)| self.pass(mapping, variant, spec, route)).collect())
    }

    /// A plan of the passes `make` makes, inside error scopes that turn the device's
    /// validation and out-of-memory errors into ours.
    fn make_plan(&self, make: impl FnOnce() -> Vec<Pass>) -> Result<Plan, Error> {
        let device = &self.ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let passes = make();
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(Error::Gpu(format!("out of GPU memory: {e}")));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Plan { passes, last: Default::default() })
    }
}

impl Remapper {
    /// Changes the mapping `plan` remaps through (a stream's view moving from frame to frame):
    /// the uniforms of each of its passes are rewritten, taking effect from the next frame
    /// submitted. The lens model, the projection and the output size stay the plan's; the
    /// cached route, whose map is made once, cannot take it.
    pub fn set_mapping(&self, plan: &Plan, mapping: &Mapping) -> Result<(), Error> {
        for pass in &plan.passes {
            if pass.route == Route::Cached {
                return Err(Error::Unsupported("the cached route's map is made once; a moving view takes another route".into()));
            }
            if Variant::of(mapping, Sampling { interp: pass.variant.interp, antialias: pass.variant.antialias }) != pass.variant {
                return Err(Error::Unsupported("a plan's lens model and projection stay the same".into()));
            }
        }
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        for pass in &plan.passes {
            let params = GpuParams::new(mapping, &pass.spec);
            self.ctx.queue.write_buffer(&pass.shared.uniforms, 0, bytemuck::bytes_of(&params));
        }
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(Error::Gpu(format!("changing the view: {e}"))),
            None => Ok(()),
        }
    }

    /// A second plan for the frames of `plan`: its own inputs, outputs and readback, the same
    /// uniforms and maps. Two plans let a stream keep one frame on the GPU while the host
    /// fills the other.
    pub fn twin(&self, plan: &Plan) -> Result<Plan, Error> {
        self.make_plan(|| plan.passes.iter().map(|p| self.pass_with(p.spec, p.route, p.variant, p.shared.clone())).collect())
    }
}

impl Remapper {
    /// The resources of one plane that depend on the mapping alone (its uniforms and, on
    /// the cached route, the map, built here), then the rest of its pass.
    pub(super) fn pass(&self, mapping: &Mapping, variant: Variant, spec: &PlaneSpec, route: Route) -> Pass {
        let device = &self.ctx.device;
        let mut params = GpuParams::new(mapping, spec);
        let strips = Strips::of(spec, route, variant.interp, uniforms::first_back(mapping, spec));
        if let Some(strips) = strips {
            params.dst.w = strips.width;
        }
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&params),
            // COPY_DST: a moving view rewrites them (set_mapping).
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let (map, seam) = match route {
            Route::Cached => {
                let (map, seam) = self.build_map(spec, variant, &uniforms);
                (Some(map), Some(seam))
            }
            _ => (None, None),
        };
        self.pass_with(*spec, route, variant, Shared { uniforms, map, seam, strips })
    }
}

impl Remapper {
    /// A plane's pass around its shared resources: inputs, outputs, readback and bind group,
    /// as its route makes them.
    pub(super) fn pass_with(&self, spec: PlaneSpec, route: Route, variant: Variant, shared: Shared) -> Pass {
        let pipe = self.pipeline(Kind::of(route, spec.format), variant);
        let uniforms = shared.uniforms.clone();
        let strips = shared.strips;
        let seam_pipe = (route == Route::Cached && variant.dual).then(|| self.pipeline(Kind::CachedSeam(spec.format), variant));
        let b = PassBuilder { device: &self.ctx.device, sampler: &self.sampler, spec, route, variant, pipe, seam_pipe, uniforms, strips };
        match route {
            Route::Texture => routes::texture::pass(&b, shared),
            Route::Buffer | Route::Cached => routes::buffer::pass(&b, shared),
        }
    }
}

impl Pass {
    /// Whether the output comes back in one piece (buffers, and textures of one band).
    pub(super) fn whole(&self) -> bool {
        match self.output {
            Output::Buffer { .. } => true,
            Output::Texture { band_rows, .. } => band_rows == self.spec.out_height,
        }
    }

    /// The buffer mapped to read the output: the staging buffer, or the output buffer itself.
    pub(super) fn readback(&self) -> &wgpu::Buffer {
        match (&self.staging, &self.output) {
            (Some(staging), _) => staging,
            (None, Output::Buffer { buffer, .. }) => buffer,
            (None, Output::Texture { .. }) => unreachable!("textures are read through a staging buffer"),
        }
    }

    /// Bytes of the readback buffer that hold the band from row `y0`.
    pub(super) fn mapped_len(&self, y0: u32) -> u64 {
        match self.output {
            Output::Buffer { size, .. } => size,
            Output::Texture { padded, band_rows, .. } => {
                u64::from(padded) * u64::from(band_rows.min(self.spec.out_height - y0))
            }
        }
    }

    pub(super) fn copy_out(&self, enc: &mut wgpu::CommandEncoder, y0: u32) {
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

/// What a route needs to make a plane's pass: the device, the plane, its pipeline and
/// uniforms, and the resources every route makes the same way.
pub(super) struct PassBuilder<'a> {
    pub(super) device: &'a wgpu::Device,
    pub(super) sampler: &'a wgpu::Sampler,
    pub(super) spec: PlaneSpec,
    pub(super) route: Route,
    pub(super) variant: Variant,
    pub(super) pipe: Arc<Pipeline>,
    /// A dual frame's seam pass on the cached route.
    pub(super) seam_pipe: Option<Arc<Pipeline>>,
    pub(super) uniforms: wgpu::Buffer,
    /// The cached route's source layout.
    pub(super) strips: Option<Strips>,
}

impl PassBuilder<'_> {
    pub(super) fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
    }

    pub(super) fn texture(
        &self,
        label: &str,
        width: u32,
        height: u32,
        layers: u32,
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> wgpu::Texture {
        self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: layers },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    }

    pub(super) fn bind(&self, layout: &wgpu::BindGroupLayout, entries: &[(u32, wgpu::BindingResource<'_>)]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry<'_>> = entries
            .iter()
            .map(|(binding, resource)| wgpu::BindGroupEntry { binding: *binding, resource: resource.clone() })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("remap"), layout, entries: &entries })
    }

    pub(super) fn sampler(&self) -> wgpu::BindingResource<'_> {
        wgpu::BindingResource::Sampler(self.sampler)
    }

    /// Every route's source texture, filled through a mapped upload buffer: a packed 8-bit
    /// RGBA pixel (RGB packed on the way) an r32uint texel, so that one textureGather fetches
    /// a footprint's four pixels; an 8-bit plane as r8uint; 16-bit RGBA as rgba16uint. The
    /// cached route's is in strips, one a layer ([`Strips`]).
    pub(super) fn source_texture(&self) -> (Input, wgpu::TextureView) {
        let spec = &self.spec;
        let format = match spec.format {
            PlaneFormat::Rgba16 => wgpu::TextureFormat::Rgba16Uint,
            PlaneFormat::Gray8 => wgpu::TextureFormat::R8Uint,
            PlaneFormat::Gray16 => wgpu::TextureFormat::R16Uint,
            _ => wgpu::TextureFormat::R32Uint,
        };
        let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
        let strips = self.strips;
        let (width, layers) = strips.map_or((spec.width, 1), |s| (s.texels(), s.count));
        let src = self.texture("fisheye", width, spec.height, layers, format, usage);
        let dimension = Some(if strips.is_some() { wgpu::TextureViewDimension::D2Array } else { wgpu::TextureViewDimension::D2 });
        let view = src.create_view(&wgpu::TextureViewDescriptor { dimension, ..Default::default() });
        let texel = format.block_copy_size(None).expect("an uncompressed format");
        let stride = (width * texel).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let layer_rows = strips.map_or(spec.height, |s| s.layer_rows(spec.height));
        let size = u64::from(stride) * u64::from(layer_rows) * u64::from(layers);
        let upload = (size <= self.device.limits().max_buffer_size)
            .then(|| self.buffer("upload", size, wgpu::BufferUsages::MAP_WRITE | wgpu::BufferUsages::COPY_SRC));
        (Input { texture: src, upload, stride, layer_rows, strips }, view)
    }
}
