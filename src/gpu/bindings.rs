//! The bind group layouts' building blocks: binding types, and the binding numbers the WGSL
//! declares, named once here for the layouts (`pipelines.rs`) and the bind groups (`plan.rs`,
//! `routes/cached.rs`); a unit test checks them against the shader's declarations.

/// The binding numbers of the remap shader's resources (group 0), by the WGSL names.
pub(super) mod binding {
    /// `params`: the uniform block.
    pub const PARAMS: u32 = 0;
    /// `src_tex`: the source texture.
    pub const SRC_TEX: u32 = 1;
    /// `dst8`: 8-bit storage texture output.
    pub const DST8: u32 = 2;
    /// `dst16`: 16-bit storage texture output.
    pub const DST16: u32 = 3;
    /// `dst_buf`: the buffer route's output words.
    pub const DST_BUF: u32 = 5;
    /// `src_sampler`: nearest, clamp to edge (for textureGather).
    pub const SRC_SAMPLER: u32 = 7;
    /// `dst_quads`: the cached route's output (and the map's build buffer).
    pub const DST_QUADS: u32 = 8;
    /// `map_tex`: the cached route's map.
    pub const MAP_TEX: u32 = 9;
    /// `band`: the band of rows a dispatch makes.
    pub const BAND: u32 = 10;
    /// `rows_taken`: the cached route's row counters.
    pub const ROWS_TAKEN: u32 = 13;
    /// `src_strips`: the cached route's source in strips.
    pub const SRC_STRIPS: u32 = 14;
    /// `seam`: the cached route's lists of the blocks that blend a dual frame's lenses.
    pub const SEAM: u32 = 15;

    /// Every binding with its WGSL name, for the test against the shader.
    #[cfg(test)]
    pub const ALL: [(&str, u32); 12] = [
        ("params", PARAMS),
        ("src_tex", SRC_TEX),
        ("dst8", DST8),
        ("dst16", DST16),
        ("dst_buf", DST_BUF),
        ("src_sampler", SRC_SAMPLER),
        ("dst_quads", DST_QUADS),
        ("map_tex", MAP_TEX),
        ("band", BAND),
        ("rows_taken", ROWS_TAKEN),
        ("src_strips", SRC_STRIPS),
        ("seam", SEAM),
    ];
}


pub(super) fn entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry { binding, visibility: wgpu::ShaderStages::COMPUTE, ty, count: None }
}

pub(super) const STORAGE: wgpu::BindingType = wgpu::BindingType::Buffer {
    ty: wgpu::BufferBindingType::Storage { read_only: false },
    has_dynamic_offset: false,
    min_binding_size: None,
};

pub(super) const UNIFORM: wgpu::BindingType = wgpu::BindingType::Buffer {
    ty: wgpu::BufferBindingType::Uniform,
    has_dynamic_offset: false,
    min_binding_size: None,
};

pub(super) const NEAREST: wgpu::BindingType = wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering);

pub(super) const SAMPLED: wgpu::BindingType = wgpu::BindingType::Texture {
    sample_type: wgpu::TextureSampleType::Uint,
    view_dimension: wgpu::TextureViewDimension::D2,
    multisampled: false,
};

pub(super) const SAMPLED_LAYERS: wgpu::BindingType = wgpu::BindingType::Texture {
    sample_type: wgpu::TextureSampleType::Uint,
    view_dimension: wgpu::TextureViewDimension::D2Array,
    multisampled: false,
};

pub(super) fn storage_texture(format: wgpu::TextureFormat) -> wgpu::BindingType {
    wgpu::BindingType::StorageTexture {
        access: wgpu::StorageTextureAccess::WriteOnly,
        format,
        view_dimension: wgpu::TextureViewDimension::D2,
    }
}

#[cfg(test)]
mod tests {
    /// The binding numbers named here are the ones the remap shader declares, and it declares
    /// no other.
    #[test]
    fn bindings_match_the_shader() {
        let module = naga::front::wgsl::parse_str(crate::gpu::REMAP_WGSL).unwrap();
        let mut wgsl: Vec<(String, u32)> = module
            .global_variables
            .iter()
            .filter_map(|(_, v)| Some((v.name.clone()?, v.binding.as_ref()?.binding)))
            .collect();
        wgsl.sort();
        let mut ours: Vec<(String, u32)> = super::binding::ALL.iter().map(|(n, b)| (n.to_string(), *b)).collect();
        ours.sort();
        assert_eq!(ours, wgsl);
    }
}
