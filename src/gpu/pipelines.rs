//! The pipeline registry: each pipeline is an entry point of the remap shader built for one
//! [`Variant`] (sampler, lens model, output projection: pipeline constants), keyed by what it is
//! instead of an index, and made the first time it is needed.

use super::*;

/// A compute pipeline and the layout of its bind group.
pub(super) struct Pipeline {
    pub(super) layout: wgpu::BindGroupLayout,
    pub(super) pipeline: wgpu::ComputePipeline,
}

/// What a pipeline is made for besides its kind: the sampler, the lens model and the output
/// projection (the `INTERP`, `LENS` and `PROJECTION` pipeline constants).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) struct Variant {
    pub(super) interp: Interp,
    pub(super) antialias: bool,
    pub(super) lens: u32,
    pub(super) projection: u32,
    /// A dual-fisheye frame (the `DUAL` constant).
    pub(super) dual: bool,
    /// A dual frame's exposure gains (the `GAIN` constant).
    pub(super) gain: bool,
}

impl Variant {
    pub(super) fn of(mapping: &Mapping, sampling: Sampling) -> Self {
        Self {
            interp: sampling.interp,
            antialias: sampling.antialias,
            lens: uniforms::lens_code(&mapping.lens),
            projection: mapping.view.projection.code(),
            dual: mapping.dual.is_some(),
            gain: mapping.dual.as_ref().is_some_and(|b| b.gains.is_some()),
        }
    }
}

/// The shader's pipelines: entry point, bindings and, for the buffer routes, bytes a pixel.
/// Each is built for one [`Variant`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum Kind {
    TexU8,
    TexU16,
    TexPlane8,
    TexPlane16,
    Buffer(PlaneFormat),
    Cached(PlaneFormat),
    /// A dual frame's seam pass on the cached route.
    CachedSeam(PlaneFormat),
    /// The cached route's map, for planes of this format (16-bit samples keep finer weights).
    BuildMap(PlaneFormat),
    Positions,
}

impl Kind {
    pub(super) fn of(route: Route, format: PlaneFormat) -> Self {
        match (route, format) {
            (Route::Texture, PlaneFormat::Rgba16) => Kind::TexU16,
            (Route::Texture, PlaneFormat::Gray8) => Kind::TexPlane8,
            (Route::Texture, PlaneFormat::Gray16) => Kind::TexPlane16,
            (Route::Texture, _) => Kind::TexU8,
            (Route::Buffer, f) => Kind::Buffer(f),
            (Route::Cached, f) => Kind::Cached(f),
        }
    }

    pub(super) fn entry_point(self) -> &'static str {
        match self {
            Kind::TexU8 => "remap_u8",
            Kind::TexU16 => "remap_u16",
            Kind::TexPlane8 => "remap_plane8",
            Kind::TexPlane16 => "remap_plane16",
            Kind::Buffer(PlaneFormat::Rgba16 | PlaneFormat::Gray16) => "remap_buf16",
            Kind::Buffer(_) => "remap_buf",
            Kind::Cached(_) => "remap_cached",
            Kind::CachedSeam(_) => "remap_cached_seam",
            Kind::BuildMap(_) => "build_map",
            Kind::Positions => "source_positions",
        }
    }

    pub(super) fn bindings(self) -> Vec<wgpu::BindGroupLayoutEntry> {
        let rgba8 = storage_texture(wgpu::TextureFormat::Rgba8Uint);
        match self {
            Kind::TexU8 | Kind::TexPlane8 => {
                vec![entry(binding::PARAMS, UNIFORM), entry(binding::SRC_TEX, SAMPLED), entry(binding::DST8, rgba8), entry(binding::SRC_SAMPLER, NEAREST)]
            }
            Kind::TexU16 | Kind::TexPlane16 => vec![
                entry(binding::PARAMS, UNIFORM),
                entry(binding::SRC_TEX, SAMPLED),
                entry(binding::DST16, storage_texture(wgpu::TextureFormat::Rgba16Uint)),
            ],
            Kind::Buffer(_) => {
                vec![entry(binding::PARAMS, UNIFORM), entry(binding::SRC_TEX, SAMPLED), entry(binding::SRC_SAMPLER, NEAREST), entry(binding::DST_BUF, STORAGE), entry(binding::BAND, UNIFORM)]
            }
            // The plain pass takes rows from its counters; the seam pass reads its list.
            Kind::Cached(_) | Kind::CachedSeam(_) => vec![
                entry(binding::PARAMS, UNIFORM),
                entry(binding::SRC_STRIPS, SAMPLED_LAYERS),
                entry(binding::MAP_TEX, SAMPLED),
                entry(binding::SRC_SAMPLER, NEAREST),
                entry(binding::DST_QUADS, STORAGE),
                entry(binding::BAND, UNIFORM),
                entry(if matches!(self, Kind::Cached(_)) { binding::ROWS_TAKEN } else { binding::SEAM }, STORAGE),
            ],
            Kind::BuildMap(_) => vec![entry(binding::PARAMS, UNIFORM), entry(binding::DST_QUADS, STORAGE), entry(binding::BAND, UNIFORM), entry(binding::SEAM, STORAGE)],
            Kind::Positions => vec![entry(binding::PARAMS, UNIFORM), entry(binding::DST_QUADS, STORAGE), entry(binding::BAND, UNIFORM)],
        }
    }

    /// The `BPP` pipeline constant (bytes a pixel of the buffer routes).
    pub(super) fn bpp(self) -> u32 {
        match self {
            Kind::Buffer(f) | Kind::Cached(f) | Kind::CachedSeam(f) | Kind::BuildMap(f) => f.bytes_per_pixel(),
            _ => 4,
        }
    }
}

impl Remapper {
    /// The pipeline `kind` in `variant` (sampler, lens, projection), built on first use
    /// (inside the caller's error scope).
    pub(super) fn pipeline(&self, kind: Kind, variant: Variant) -> Arc<Pipeline> {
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
            let constants = [
                ("BPP", f64::from(kind.bpp())),
                ("INTERP", f64::from(variant.interp.shader_code())),
                ("LENS", f64::from(variant.lens)),
                ("PROJECTION", f64::from(variant.projection)),
                ("AA", f64::from(u8::from(variant.antialias))),
                ("DUAL", f64::from(u8::from(variant.dual))),
                ("GAIN", f64::from(u8::from(variant.gain))),
            ];
            // The shader of this variant alone, its constants folded (specialize.rs); the
            // source validated when the remapper was made, so this cannot fail on a valid one.
            let module = self.source.specialize(name, &constants).expect("the validated remap shader specialises");
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Naga(std::borrow::Cow::Owned(module)),
            });
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(name),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some(name),
                compilation_options: Default::default(),
                cache: None,
            });
            Arc::new(Pipeline { layout, pipeline })
        });
        made.clone()
    }
}

impl Remapper {
    pub(super) fn pipeline_of(&self, pass: &Pass) -> Arc<Pipeline> {
        self.pipeline(Kind::of(pass.route, pass.spec.format), pass.variant)
    }
}
