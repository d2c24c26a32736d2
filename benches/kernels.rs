//! Micro-benchmark of the cached route's kernels on the current adapter, cut into their parts:
//! the measurements behind the tables of steps 26, 53 and 60 of benches/NOTES.md.
//!
//!     cargo bench --bench kernels -- [SIDE] [KERNEL...]
//!
//! A lab instrument kept beside the notes, not an example of the library's use. It holds the
//! kernels as the cached route makes them (RGB and one 8-bit plane) and the cuts that take one
//! part away at a time (the map, the source, the mix, all but the stores), so that where a
//! frame's kernel time goes can be measured again on another adapter. The variants tried and
//! not kept (steps 10-72: other map and source layouts, fetch kinds, widths, workgroup shapes)
//! have their results in the notes and were dropped from the lab; they are in the history
//! (`git show 00c26ca:benches/kernels.rs`).
//!
//! Each kernel makes a SIDE × SIDE output (default 1920; RGBA, or RGB where its name says) from a SIDE × SIDE source
//! through the source positions of the real geometry.md §3 mapping (a centred inscribed circle, 180°),
//! computed once on the host. Only the dispatch is timed (submit and wait), seven times; the
//! minimum and median are printed. The kernels are cut-down versions of the remap shader (shaders/) that
//! differ in one respect at a time, so that the differences between their times are what that
//! respect costs; their outputs are not checked (the real shader's are, by the tests).

use std::time::Instant;

use defish::model::{Circle, Mapping};
use glam::DVec2;
use wgpu::util::DeviceExt;

const PRELUDE: &str = r#"
struct P { src: vec4<u32>, dst: vec4<u32>, fill: vec4<f32> }
@group(0) @binding(0) var<uniform> params: P;
@group(0) @binding(5) var src_tex: texture_2d<u32>;
@group(0) @binding(8) var nearest: sampler;
@group(0) @binding(11) var<storage, read_write> dst4: array<vec4<u32>>;
@group(0) @binding(12) var fmap_tex: texture_2d<u32>;
@group(0) @binding(15) var gray_tex: texture_2d<u32>;

fn groups() -> u32 {
    return (params.dst.x + 3u) / 4u;
}
fn group_of(g: vec3<u32>) -> vec2<u32> {
    return min(g.xy, vec2<u32>(groups() - 1u, params.dst.y - 1u));
}
"#;

/// Name, what it shows, WGSL (appended to the prelude), bindings used, pixels an invocation.
struct Kernel {
    name: &'static str,
    what: &'static str,
    wgsl: &'static str,
    bindings: &'static [u32],
    pixels: u32,
}

const KERNELS: &[Kernel] = &[
    Kernel {
        name: "store",
        what: "a constant vec4 store for four pixels, nothing else",
        wgsl: "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            let id = group_of(g);
            dst4[id.y * groups() + id.x] = vec4<u32>(id.x);
        }",
        bindings: &[0, 11],
        pixels: 4,
    },
    Kernel {
        name: "store-rgb16",
        what: "three vec4 stores for sixteen RGB pixels (twelve words), nothing else",
        wgsl: "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            let id = min(g.xy, vec2<u32>((params.dst.x + 15u) / 16u - 1u, params.dst.y - 1u));
            let v = (id.y * ((params.dst.x + 15u) / 16u) + id.x) * 3u;
            dst4[v] = vec4<u32>(id.x);
            dst4[v + 1u] = vec4<u32>(id.y);
            dst4[v + 2u] = vec4<u32>(id.x ^ id.y);
        }",
        bindings: &[0, 11],
        pixels: 16,
    },
    Kernel {
        name: "footprint-map-rgb16",
        what: "the cached route's RGB kernel (remap_cached with BPP 3): footprints from the r32uint map by two gathers a group of four, a source gather and mix8 a pixel, sixteen pixels an invocation, three vec4 stores",
        wgsl: FOOTPRINT_MAP_RGB16,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-no-map",
        what: "footprint-map-rgb16 with each pixel's words made from its position instead of read from the map",
        wgsl: FP_NO_MAP,
        bindings: &[0, 5, 8, 11],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-gather-only",
        what: "fp-rgb16-no-map with the four gathered texels xor-ed instead of mixed",
        wgsl: FP_GATHER_ONLY,
        bindings: &[0, 5, 8, 11],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-mix-only",
        what: "fp-rgb16-no-map with the texels made from the position instead of gathered",
        wgsl: FP_MIX_ONLY,
        bindings: &[0, 5, 8, 11],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-no-source",
        what: "footprint-map-rgb16 with the map read but no source gather or mix (the words combined instead)",
        wgsl: FP_NO_SOURCE,
        bindings: &[0, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "gray16-r8-gather",
        what: "one 8-bit plane (as remap_cached with BPP 1): an r8uint source, a gather and a one-channel mix a pixel, one vec4 store",
        wgsl: GRAY16_R8_GATHER,
        bindings: &[0, 8, 11, 12, 15],
        pixels: 16,
    },
    Kernel {
        name: "gray16-quad-no-source",
        what: "gray16-r8-gather without the source: the map, the mix of words made from it, the stores",
        wgsl: GRAY16_QUAD_NO_SOURCE,
        bindings: &[0, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "gray16-map-only",
        what: "gray16-r8-gather without the source and the mix: the map and the stores",
        wgsl: GRAY16_MAP_ONLY,
        bindings: &[0, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "gray16-stores-only",
        what: "gray16-r8-gather without the map and the source: words made from the position, the stores",
        wgsl: GRAY16_STORES_ONLY,
        bindings: &[0, 11],
        pixels: 16,
    },
];

// WGSL pieces of the footprint-map kernels (each kernel differs from `footprint-map-rgb16` in
// the piece it replaces).

/// One pixel from its map words: a gather of the source and `mix8` (as `cached_value`).
macro_rules! fp_value {
    () => {
        "
fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
    let inside = texel != 0xffffffffu;
    let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
    let t = textureGather(0, src_tex, nearest, vec2<f32>(c) * inv);
    return select(0u, mix8(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
}
"
    };
}

/// A group's four pixels: its words from the footprint map by two gathers, then `fp_value`.
macro_rules! fp_quad {
    () => {
        "
fn fp_quad(id: vec2<u32>) -> vec4<u32> {
    let minv = 1.0 / vec2<f32>(textureDimensions(fmap_tex));
    let y = f32(2u * id.y + 1u) * minv.y;
    let t = textureGather(0, fmap_tex, nearest, vec2<f32>(f32(4u * id.x + 1u) * minv.x, y)).wzxy;
    let w = textureGather(0, fmap_tex, nearest, vec2<f32>(f32(4u * id.x + 3u) * minv.x, y)).wzxy;
    let inv = 1.0 / vec2<f32>(params.src.xy);
    return vec4<u32>(fp_value(t.x, w.x, inv), fp_value(t.y, w.y, inv), fp_value(t.z, w.z, inv), fp_value(t.w, w.w, inv));
}
"
    };
}

macro_rules! footprint_fns {
    () => {
        concat!(fp_value!(), fp_quad!())
    };
}



/// Four RGBA words to three words of packed RGB.
macro_rules! rgb3 {
    () => {
        "
fn rgb3(v: vec4<u32>) -> vec3<u32> {
    return vec3<u32>((v.x & 0xffffffu) | (v.y << 24u), ((v.y >> 8u) & 0xffffu) | (v.z << 16u), ((v.z >> 16u) & 255u) | (v.w << 8u));
}
"
    };
}

/// Group `g` of row `y` (clamped to the row's last group) as packed RGB, through `fp_quad`.
macro_rules! quad_q {
    () => {
        "
fn q(g: u32, y: u32) -> vec3<u32> {
    return rgb3(fp_quad(vec2<u32>(min(g, groups() - 1u), y)));
}
"
    };
}

/// Group `g` of row `y` with its map words made from its position instead of read.
macro_rules! made_q {
    () => {
        "
fn q(g: u32, y: u32) -> vec3<u32> {
    let inv = 1.0 / vec2<f32>(params.src.xy);
    let x = 4u * g;
    let t = vec4<u32>(x + 1u, x + 2u, x + 3u, x + 4u) | vec4<u32>((y + 1u) << 16u);
    let w = vec4<u32>(x * 37u) & vec4<u32>(0x1ffffffu);
    return rgb3(vec4<u32>(fp_value(t.x, w.x, inv), fp_value(t.y, w.y, inv), fp_value(t.z, w.z, inv), fp_value(t.w, w.w, inv)));
}
"
    };
}

/// Sixteen RGB pixels an invocation (four groups from `q`), three vec4 stores.
macro_rules! main16 {
    () => {
        "
@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
    let blocks = (params.dst.x + 15u) / 16u;
    let b = min(g.xy, vec2<u32>(blocks - 1u, params.dst.y - 1u));
    let a = q(4u * b.x, b.y);
    let c = q(4u * b.x + 1u, b.y);
    let d = q(4u * b.x + 2u, b.y);
    let e = q(4u * b.x + 3u, b.y);
    let v = (b.y * blocks + b.x) * 3u;
    dst4[v] = vec4<u32>(a, c.x);
    dst4[v + 1u] = vec4<u32>(c.yz, d.xy);
    dst4[v + 2u] = vec4<u32>(d.z, e);
}
"
    };
}



const FOOTPRINT_MAP_RGB16: &str = concat!(footprint_fns!(), rgb3!(), quad_q!(), main16!());



const FP_NO_MAP: &str = concat!(fp_value!(), rgb3!(), made_q!(), main16!());

const FP_GATHER_ONLY: &str = concat!(
    "fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
        let t = textureGather(0, src_tex, nearest, vec2<f32>(c) * inv);
        return select(0u, t.x ^ t.y ^ t.z ^ (t.w + weight), inside);
    }",
    rgb3!(),
    made_q!(),
    main16!()
);

const FP_MIX_ONLY: &str = concat!(
    "fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
        let t = vec4<u32>(c.x * 0x01010101u, c.y * 0x01010101u, (c.x ^ c.y) * 0x01010101u, c.x + c.y) + vec4<u32>(u32(inv.x));
        return select(0u, mix8(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }",
    rgb3!(),
    made_q!(),
    main16!()
);

const FP_NO_SOURCE: &str = concat!(
    rgb3!(),
    "fn q(g: u32, y: u32) -> vec3<u32> {
        let id = vec2<u32>(min(g, groups() - 1u), y);
        let minv = 1.0 / vec2<f32>(textureDimensions(fmap_tex));
        let yy = f32(2u * id.y + 1u) * minv.y;
        let t = textureGather(0, fmap_tex, nearest, vec2<f32>(f32(4u * id.x + 1u) * minv.x, yy)).wzxy;
        let w = textureGather(0, fmap_tex, nearest, vec2<f32>(f32(4u * id.x + 3u) * minv.x, yy)).wzxy;
        return rgb3(t ^ (w << vec4<u32>(3u)));
    }",
    main16!()
);








/// A one-channel `mix8` (the same arithmetic on one field), and sixteen gray pixels an
/// invocation from `g(group, row)`, one vec4 store.
macro_rules! mix1 {
    () => {
        "
fn mix1(t00: u32, t10: u32, t01: u32, t11: u32, w: vec2<u32>) -> u32 {
    let top = (t00 << 8u) + (t10 - t00) * w.x;
    let bot = (t01 << 8u) + (t11 - t01) * w.x;
    return ((top << 16u) + (bot - top) * w.y + 0x800000u) >> 24u;
}
"
    };
}
/// The stores of a block of sixteen gray pixels, four `gq` groups of a row (WGSL `gword`,
/// `main`).
macro_rules! gray_main {
    () => {
        "
fn gword(v: vec4<u32>) -> u32 {
    return (v.x & 255u) | ((v.y & 255u) << 8u) | ((v.z & 255u) << 16u) | (v.w << 24u);
}
@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let blocks = (params.dst.x + 15u) / 16u;
    let b = min(gid.xy, vec2<u32>(blocks - 1u, params.dst.y - 1u));
    dst4[b.y * blocks + b.x] = vec4<u32>(gq(4u * b.x, b.y), gq(4u * b.x + 1u, b.y), gq(4u * b.x + 2u, b.y), gq(4u * b.x + 3u, b.y));
}
"
    };
}
/// A group's texel and weight words from the r32uint map texture, two gathers (WGSL
/// `map_words`).
macro_rules! gray_map {
    () => {
        "
fn map_words(id: vec2<u32>) -> array<vec4<u32>, 2> {
    let minv = 1.0 / vec2<f32>(textureDimensions(fmap_tex));
    let yy = f32(2u * id.y + 1u) * minv.y;
    let t = textureGather(0, fmap_tex, nearest, vec2<f32>(f32(4u * id.x + 1u) * minv.x, yy)).wzxy;
    let w = textureGather(0, fmap_tex, nearest, vec2<f32>(f32(4u * id.x + 3u) * minv.x, yy)).wzxy;
    return array<vec4<u32>, 2>(t, w);
}
"
    };
}
/// gray16: a gray plane through the r32uint map, a pixel's value `g(texel, weight)`.
macro_rules! gray16 {
    () => {
        concat!(mix1!(), gray_main!(), gray_map!(), "
fn gq(gx: u32, y: u32) -> u32 {
    let m = map_words(vec2<u32>(min(gx, groups() - 1u), y));
    return gword(vec4<u32>(g(m[0].x, m[1].x), g(m[0].y, m[1].y), g(m[0].z, m[1].z), g(m[0].w, m[1].w)));
}
")
    };
}
/// A gray pixel from a gather of `tex` at its texel word, mixed by its weight word (WGSL `gt`,
/// and `g` for `gray_tex`).
macro_rules! gray_g {
    () => {
        "
fn gt(tex: texture_2d<u32>, texel: u32, weight: u32) -> u32 {
    let inside = texel != 0xffffffffu;
    let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
    let t = textureGather(0, tex, nearest, vec2<f32>(c) / vec2<f32>(params.src.xy));
    return select(0u, mix1(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
}
fn g(texel: u32, weight: u32) -> u32 {
    return gt(gray_tex, texel, weight);
}
"
    };
}
const GRAY16_R8_GATHER: &str = concat!(gray_g!(), gray16!());
const GRAY16_STORES_ONLY: &str = concat!(gray_main!(), "fn gq(gx: u32, y: u32) -> u32 {
    return (gx * 0x9e3779b1u) ^ y;
}");
const GRAY16_QUAD_NO_SOURCE: &str = concat!(
    "fn g(texel: u32, weight: u32) -> u32 {
        let inside = texel != 0xffffffffu;
        let q = texel * 0x9e3779b1u;
        return select(0u, mix1(q & 255u, (q >> 8u) & 255u, (q >> 16u) & 255u, q >> 24u, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }",
    gray16!()
);
const GRAY16_MAP_ONLY: &str = concat!(
    "fn g(texel: u32, weight: u32) -> u32 {
        return texel ^ weight;
    }",
    gray16!()
);
/// The binding types of the prelude's bindings.
fn binding_type(binding: u32) -> wgpu::BindingType {
    let texture = wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Uint,
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    };
    let buffer = |ty| wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None };
    match binding {
        0 => buffer(wgpu::BufferBindingType::Uniform),
        5 | 12 | 15 => texture,
        8 => wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering),
        _ => buffer(wgpu::BufferBindingType::Storage { read_only: false }),
    }
}

fn main() {
    // `cargo bench` adds `--bench` to the arguments.
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench").peekable();
    let side: u32 = match args.peek().and_then(|a| a.parse().ok()) {
        Some(s) => {
            args.next();
            s
        }
        None => 1920,
    };
    let only: Vec<String> = args.collect();
    let ctx = defish::Context::new(defish::AdapterPreference::Auto).expect("a GPU adapter");
    let (device, queue) = (&ctx.device, &ctx.queue);
    println!("adapter: {}; {side}x{side}, min and median of 7 dispatches", ctx.describe());

    // The real map as the cached route's footprints: each output pixel's texel word (its
    // top-left texel + 1, clamped; all ones beyond the rim) and weight word (x in 1/256, y in
    // 1/65536), group g of four pixels of row y owning texels (4g.., 2y..).
    let h = f64::from(side) / 2.0;
    let mapping = Mapping::new(Circle::new(h, h, h), 180.0, Some((side, side))).expect("mapping");
    let n = (side * side) as usize;
    let groups = side.div_ceil(4);
    let mut footprints = vec![0u32; (groups * 4 * side * 2) as usize];
    for y in 0..side {
        for x in 0..groups * 4 {
            let found = mapping.source_position(DVec2::new(f64::from(x.min(side - 1)) + 0.5, f64::from(y) + 0.5));
            let (t, w) = match found {
                Some(p) => {
                    let (rx, ry) = (p.x as f32 - 0.5, p.y as f32 - 0.5);
                    let (fx, fy) = (rx.floor(), ry.floor());
                    let wx = ((rx - fx) * 256.0 + 0.5).floor() as u32;
                    let wy = ((ry - fy) * 65536.0 + 0.5).floor() as u32;
                    let c = |v: f32| (v.clamp(-1.0, side as f32 - 1.0) + 1.0) as u32;
                    (c(fx) | c(fy) << 16, wx | wy << 9)
                }
                None => (u32::MAX, 0),
            };
            let (g, j) = (x / 4, x % 4);
            let at = ((2 * y + (j >> 1)) * groups * 4 + 4 * g + (j & 1)) as usize;
            footprints[at] = t;
            footprints[at + 2] = w;
        }
    }
    let content: Vec<u32> = (0..n as u32).map(|i| i.wrapping_mul(2_654_435_761)).collect();
    let init = |contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: None, contents, usage })
    };
    let params: [u32; 12] = [side, side, 1, 0, side, side, 0, 4, 0, 0, 0, 0];
    let uniforms = init(bytemuck::cast_slice(&params), wgpu::BufferUsages::UNIFORM);
    let dst = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: u64::from(groups * 16 * side) * 2,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let texture = |w: u32, h: u32, format, data: &[u8], row: u32| {
        let t = device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        queue.write_texture(
            t.as_image_copy(),
            data,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
            t.size(),
        );
        t.create_view(&Default::default())
    };
    let bytes: &[u8] = bytemuck::cast_slice(&content);
    let src_tex = texture(side, side, wgpu::TextureFormat::R32Uint, bytes, side * 4);
    let gray_tex = texture(side, side, wgpu::TextureFormat::R8Uint, &bytes[..n], side);
    let fmap_tex = texture(groups * 4, side * 2, wgpu::TextureFormat::R32Uint, bytemuck::cast_slice(&footprints), groups * 16);
    let nearest = device.create_sampler(&Default::default());
    let resource = |b: u32| -> wgpu::BindingResource<'_> {
        match b {
            0 => uniforms.as_entire_binding(),
            5 => wgpu::BindingResource::TextureView(&src_tex),
            8 => wgpu::BindingResource::Sampler(&nearest),
            12 => wgpu::BindingResource::TextureView(&fmap_tex),
            15 => wgpu::BindingResource::TextureView(&gray_tex),
            _ => dst.as_entire_binding(),
        }
    };

    for kernel in KERNELS.iter().filter(|k| only.is_empty() || only.iter().any(|o| o == k.name)) {
        let Kernel { name, what, wgsl, bindings, pixels } = kernel;
        // shaders/fixed_point.wgsl (footprint, mix8, pack8) as in front of the remap shader.
        let source = format!("{}\n{PRELUDE}\n{wgsl}", defish::gpu::FIXED_POINT_WGSL);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        // An explicit layout of the bindings the kernel names.
        let layout_entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .map(|&b| wgpu::BindGroupLayoutEntry {
                binding: b,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: binding_type(b),
                count: None,
            })
            .collect();
        let bind_layout =
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: None, entries: &layout_entries });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &[Some(&bind_layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(name),
            layout: Some(&layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let entries: Vec<wgpu::BindGroupEntry<'_>> =
            bindings.iter().map(|&b| wgpu::BindGroupEntry { binding: b, resource: resource(b) }).collect();
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &bind_layout,
            entries: &entries,
        });
        let mut ms: Vec<f64> = (0..7)
            .map(|_| {
                let t = Instant::now();
                let mut enc = device.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_pipeline(&pipeline);
                    pass.set_bind_group(0, &bind, &[]);
                    pass.dispatch_workgroups(side.div_ceil(pixels * 8), side.div_ceil(8), 1);
                }
                queue.submit([enc.finish()]);
                device.poll(wgpu::PollType::wait_indefinitely()).expect("GPU wait");
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        println!("{name:26} {:6.1} {:6.1} ms  {what}", ms[0], ms[3]);
    }
}
