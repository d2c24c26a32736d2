//! Micro-benchmark of remap kernel shapes on the current adapter: the measurements behind
//! steps 10–12, 21, 26, 53, 60 and 72 of benches/NOTES.md.
//!
//!     cargo bench --bench kernels -- [SIDE] [KERNEL...]
//!
//! A lab instrument kept beside the notes, not an example of the library's use.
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
@group(0) @binding(1) var<storage, read> src_buf: array<u32>;
@group(0) @binding(2) var<storage, read> map2: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> map4: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> index_map: array<vec4<u32>>;
@group(0) @binding(5) var src_tex: texture_2d<u32>;
@group(0) @binding(6) var unorm_tex: texture_2d<f32>;
@group(0) @binding(7) var map_tex: texture_2d<f32>;
@group(0) @binding(8) var nearest: sampler;
@group(0) @binding(9) var linear: sampler;
@group(0) @binding(10) var<storage, read_write> dst: array<u32>;
@group(0) @binding(11) var<storage, read_write> dst4: array<vec4<u32>>;
@group(0) @binding(12) var fmap_tex: texture_2d<u32>;
@group(0) @binding(13) var fmap4_tex: texture_2d<u32>;
@group(0) @binding(14) var src8_tex: texture_2d<u32>;
@group(0) @binding(15) var gray_tex: texture_2d<u32>;
@group(0) @binding(16) var fmap_unorm: texture_2d<f32>;

const OUTSIDE: f32 = -1e30;

fn unpack_f(w: u32) -> vec4<f32> {
    return vec4<f32>(f32(w & 255u), f32((w >> 8u) & 255u), f32((w >> 16u) & 255u), f32(w >> 24u));
}
fn groups() -> u32 {
    return (params.dst.x + 3u) / 4u;
}
fn group_of(g: vec3<u32>) -> vec2<u32> {
    return min(g.xy, vec2<u32>(groups() - 1u, params.dst.y - 1u));
}
fn buf_word(i: vec2<i32>) -> u32 {
    let c = vec2<u32>(clamp(i, vec2<i32>(0), vec2<i32>(params.src.xy) - vec2<i32>(1)));
    return src_buf[c.y * params.src.x + c.x];
}
fn f32_mix(t00: u32, t10: u32, t01: u32, t11: u32, f: vec2<f32>) -> u32 {
    let top = mix(unpack_f(t00), unpack_f(t10), f.x);
    let bottom = mix(unpack_f(t01), unpack_f(t11), f.x);
    return pack8(vec4<u32>(floor(mix(top, bottom, f.y) + vec4<f32>(0.5))));
}
"#;

/// Name, what it shows, WGSL (appended to the prelude; with `main4`, a `value` function for
/// the common entry point `MAIN4`), bindings used, pixels an invocation.
struct Kernel {
    name: &'static str,
    what: &'static str,
    wgsl: &'static str,
    main4: bool,
    bindings: &'static [u32],
    pixels: u32,
}

/// The entry point of most kernels: four source positions from the storage-buffer map, four
/// `value`s, one vec4 store.
const MAIN4: &str = "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
    let id = group_of(g);
    let m = 2u * (id.y * groups() + id.x);
    let a = map4[m];
    let b = map4[m + 1u];
    dst4[id.y * groups() + id.x] = vec4<u32>(value(a.xy), value(a.zw), value(b.xy), value(b.zw));
}";

const KERNELS: &[Kernel] = &[
    Kernel {
        name: "store",
        what: "a constant vec4 store for four pixels, nothing else",
        wgsl: "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            let id = group_of(g);
            dst4[id.y * groups() + id.x] = vec4<u32>(id.x);
        }",
        main4: false,
        bindings: &[0, 11],
        pixels: 4,
    },
    Kernel {
        name: "store-rgb",
        what: "three scalar stores for four RGB pixels (BPP 3), nothing else",
        wgsl: "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            let id = group_of(g);
            let w = (id.y * groups() + id.x) * 3u;
            dst[w] = id.x;
            dst[w + 1u] = id.y;
            dst[w + 2u] = id.x ^ id.y;
        }",
        main4: false,
        bindings: &[0, 10],
        pixels: 4,
    },
    Kernel {
        name: "buffer-taps",
        what: "four storage-buffer loads a pixel at precomputed indices, no arithmetic",
        wgsl: "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            let id = group_of(g);
            let i = index_map[id.y * groups() + id.x];
            let w = params.src.x;
            dst4[id.y * groups() + id.x] = vec4<u32>(
                src_buf[i.x] ^ src_buf[i.x + 1u] ^ src_buf[i.x + w] ^ src_buf[i.x + w + 1u],
                src_buf[i.y] ^ src_buf[i.y + 1u] ^ src_buf[i.y + w] ^ src_buf[i.y + w + 1u],
                src_buf[i.z] ^ src_buf[i.z + 1u] ^ src_buf[i.z + w] ^ src_buf[i.z + w + 1u],
                src_buf[i.w] ^ src_buf[i.w + 1u] ^ src_buf[i.w + w] ^ src_buf[i.w + w + 1u]);
        }",
        main4: false,
        bindings: &[0, 1, 4, 11],
        pixels: 4,
    },
    Kernel {
        name: "buffer-f32",
        what: "the first cached kernel: f32 bilinear from a storage buffer, the sampler a uniform, early return, if for the fill, four scalar stores",
        wgsl: "fn sample(q: vec2<f32>) -> vec4<f32> {
            if params.src.z == 0u { return unpack_f(buf_word(vec2<i32>(floor(q)))); }
            let r = q - vec2<f32>(0.5);
            let r0 = floor(r);
            let f = r - r0;
            let i = vec2<i32>(r0);
            let top = mix(unpack_f(buf_word(i)), unpack_f(buf_word(i + vec2<i32>(1, 0))), f.x);
            let bottom = mix(unpack_f(buf_word(i + vec2<i32>(0, 1))), unpack_f(buf_word(i + vec2<i32>(1, 1))), f.x);
            return mix(top, bottom, f.y);
        }
        fn value(q: vec2<f32>) -> u32 {
            var v = params.fill;
            if q.x != OUTSIDE { v = sample(q); }
            return pack8(vec4<u32>(floor(v + vec4<f32>(0.5))));
        }
        @compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            if g.x * 4u >= params.dst.x || g.y >= params.dst.y { return; }
            let w = g.y * groups() * 4u + g.x * 4u;
            for (var k = 0u; k < 4u; k++) {
                let x = min(g.x * 4u + k, params.dst.x - 1u);
                dst[w + k] = value(map2[g.y * groups() * 4u + x]);
            }
        }",
        main4: false,
        bindings: &[0, 1, 2, 10],
        pixels: 4,
    },
    Kernel {
        name: "buffer-f32-lean",
        what: "the same arithmetic without early return, with select for the fill, the sampler a pipeline constant, one vec4 store",
        wgsl: "override INTERP: u32 = 1u;
        fn value(q: vec2<f32>) -> u32 {
            let inside = q.x != OUTSIDE;
            let p = select(vec2<f32>(0.5), q, inside);
            if INTERP == 0u { return buf_word(vec2<i32>(floor(p))); }
            let r = p - vec2<f32>(0.5);
            let r0 = floor(r);
            let i = vec2<i32>(r0);
            let v = f32_mix(buf_word(i), buf_word(i + vec2<i32>(1, 0)), buf_word(i + vec2<i32>(0, 1)), buf_word(i + vec2<i32>(1, 1)), r - r0);
            return select(0u, v, inside);
        }
",
        main4: true,
        bindings: &[0, 1, 3, 11],
        pixels: 4,
    },
    Kernel {
        name: "buffer-fixed",
        what: "buffer-f32-lean with the fixed-point mix",
        wgsl: "fn value(q: vec2<f32>) -> u32 {
            let inside = q.x != OUTSIDE;
            let f = footprint(select(vec2<f32>(0.5), q, inside));
            let i = f.texel;
            let v = mix8(buf_word(i), buf_word(i + vec2<i32>(1, 0)), buf_word(i + vec2<i32>(0, 1)), buf_word(i + vec2<i32>(1, 1)), f.weight);
            return select(0u, v, inside);
        }
",
        main4: true,
        bindings: &[0, 1, 3, 11],
        pixels: 4,
    },
    Kernel {
        name: "load4-fixed",
        what: "four textureLoads of an r32uint texture a pixel, fixed-point mix",
        wgsl: "fn value(q: vec2<f32>) -> u32 {
            let inside = q.x != OUTSIDE;
            let f = footprint(select(vec2<f32>(0.5), q, inside));
            let last = vec2<i32>(params.src.xy) - vec2<i32>(1);
            let i = clamp(f.texel, vec2<i32>(0), last);
            let j = clamp(f.texel + vec2<i32>(1), vec2<i32>(0), last);
            let v = mix8(textureLoad(src_tex, i, 0).x, textureLoad(src_tex, vec2<i32>(j.x, i.y), 0).x,
                textureLoad(src_tex, vec2<i32>(i.x, j.y), 0).x, textureLoad(src_tex, j, 0).x, f.weight);
            return select(0u, v, inside);
        }
",
        main4: true,
        bindings: &[0, 3, 5, 11],
        pixels: 4,
    },
    Kernel {
        name: "sampler-bilinear",
        what: "the sampler's own bilinear filter (rgba8unorm, linear), as levels",
        wgsl: "fn value(q: vec2<f32>) -> u32 {
            let v = textureSampleLevel(unorm_tex, linear, q / vec2<f32>(params.src.xy), 0.0);
            return pack8(vec4<u32>(v * 255.0 + vec4<f32>(0.5)));
        }
",
        main4: true,
        bindings: &[0, 3, 6, 9, 11],
        pixels: 4,
    },
    Kernel {
        name: "gather-f32",
        what: "one textureGather of an r32uint texture a pixel, f32 mix",
        wgsl: "fn value(q: vec2<f32>) -> u32 {
            let inside = q.x != OUTSIDE;
            let r = select(vec2<f32>(0.5), q, inside) - vec2<f32>(0.5);
            let r0 = floor(r);
            let t = textureGather(0, src_tex, nearest, (r0 + vec2<f32>(1.0)) / vec2<f32>(params.src.xy));
            return select(0u, f32_mix(t.w, t.z, t.x, t.y, r - r0), inside);
        }
",
        main4: true,
        bindings: &[0, 3, 5, 8, 11],
        pixels: 4,
    },
    Kernel {
        name: "gather-fixed",
        what: "one textureGather a pixel, fixed-point mix (map in a storage buffer)",
        wgsl: "fn value(q: vec2<f32>) -> u32 {
            let inside = q.x != OUTSIDE;
            let f = footprint(select(vec2<f32>(0.5), q, inside));
            let t = textureGather(0, src_tex, nearest, (vec2<f32>(f.texel) + vec2<f32>(1.0)) / vec2<f32>(params.src.xy));
            return select(0u, mix8(t.w, t.z, t.x, t.y, f.weight), inside);
        }
",
        main4: true,
        bindings: &[0, 3, 5, 8, 11],
        pixels: 4,
    },
    Kernel {
        name: "gather-fixed-map-gathered",
        what: "gather-fixed with the map as rg32float, 2 x 2 texels a group, read by two textureGathers (remap_cached to step 20)",
        wgsl: "fn value(q: vec2<f32>) -> u32 {
            let inside = q.x != OUTSIDE;
            let f = footprint(select(vec2<f32>(0.5), q, inside));
            let t = textureGather(0, src_tex, nearest, (vec2<f32>(f.texel) + vec2<f32>(1.0)) / vec2<f32>(params.src.xy));
            return select(0u, mix8(t.w, t.z, t.x, t.y, f.weight), inside);
        }
        @compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            let id = group_of(g);
            let uv = vec2<f32>(2u * id + vec2<u32>(1u)) / vec2<f32>(textureDimensions(map_tex));
            let x = textureGather(0, map_tex, nearest, uv);
            let y = textureGather(1, map_tex, nearest, uv);
            dst4[id.y * groups() + id.x] = vec4<u32>(value(vec2<f32>(x.w, y.w)), value(vec2<f32>(x.z, y.z)),
                value(vec2<f32>(x.x, y.x)), value(vec2<f32>(x.y, y.y)));
        }",
        main4: false,
        bindings: &[0, 5, 7, 8, 11],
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
        main4: false,
        bindings: &[0, 11],
        pixels: 16,
    },
    Kernel {
        name: "store-rgb32",
        what: "six vec4 stores for thirty-two RGB pixels",
        wgsl: "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
            let id = min(g.xy, vec2<u32>((params.dst.x + 31u) / 32u - 1u, params.dst.y - 1u));
            let v = (id.y * ((params.dst.x + 31u) / 32u) + id.x) * 6u;
            dst4[v] = vec4<u32>(id.x);
            dst4[v + 1u] = vec4<u32>(id.y);
            dst4[v + 2u] = vec4<u32>(id.x ^ id.y);
            dst4[v + 3u] = vec4<u32>(id.x + 1u);
            dst4[v + 4u] = vec4<u32>(id.y + 1u);
            dst4[v + 5u] = vec4<u32>(id.x ^ id.y + 1u);
        }",
        main4: false,
        bindings: &[0, 11],
        pixels: 32,
    },
    Kernel {
        name: "footprint-map",
        what: "gather-fixed-map-gathered with the map as r32uint footprints (texel and weight words, 4 x 2 texels a group)",
        wgsl: FOOTPRINT_MAP,
        main4: false,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 4,
    },
    Kernel {
        name: "footprint-map-rgb",
        what: "footprint-map writing RGB: three scalar stores for four pixels (remap_cached_packed to step 20)",
        wgsl: FOOTPRINT_MAP_RGB,
        main4: false,
        bindings: &[0, 5, 8, 10, 12],
        pixels: 4,
    },
    Kernel {
        name: "footprint-map4-rgb16",
        what: "footprint-map-rgb16 with the map as rgba32uint (a group's four texel words in one texel, weights in the next), two textureLoads a group",
        wgsl: FOOTPRINT_MAP4_RGB16,
        main4: false,
        bindings: &[0, 5, 8, 11, 13],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-no-map",
        what: "footprint-map-rgb16 with each pixel's words made from its position instead of read from the map",
        wgsl: FP_NO_MAP,
        main4: false,
        bindings: &[0, 5, 8, 11],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-no-source",
        what: "footprint-map-rgb16 with the map read but no source gather or mix (the words combined instead)",
        wgsl: FP_NO_SOURCE,
        main4: false,
        bindings: &[0, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-gather-only",
        what: "fp-rgb16-no-map with the four gathered texels xor-ed instead of mixed",
        wgsl: FP_GATHER_ONLY,
        main4: false,
        bindings: &[0, 5, 8, 11],
        pixels: 16,
    },
    Kernel {
        name: "fp-rgb16-mix-only",
        what: "fp-rgb16-no-map with the texels made from the position instead of gathered",
        wgsl: FP_MIX_ONLY,
        main4: false,
        bindings: &[0, 5, 8, 11],
        pixels: 16,
    },
    Kernel {
        name: "footprint-map-rgb32",
        what: "footprint-map-rgb16 with thirty-two pixels an invocation, six vec4 stores",
        wgsl: FOOTPRINT_MAP_RGB32,
        main4: false,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 32,
    },
    Kernel {
        name: "fp16-rgba8-loads",
        what: "footprint-map-rgb16 with the source as rgba8uint, four textureLoads a pixel repacked into words (lavapipe inlines fetches of rgba8 formats; r32uint ones are calls)",
        wgsl: FP16_RGBA8_LOADS,
        main4: false,
        bindings: &[0, 8, 11, 12, 14],
        pixels: 16,
    },
    Kernel {
        name: "fp16-rgba8-gathers",
        what: "footprint-map-rgb16 with the source as rgba8uint, one textureGather a channel, repacked into words",
        wgsl: FP16_RGBA8_GATHERS,
        main4: false,
        bindings: &[0, 8, 11, 12, 14],
        pixels: 16,
    },
    Kernel {
        name: "fp16-unorm-gathers-f32",
        what: "footprint-map-rgb16 with the source as rgba8unorm (fetched inline by lavapipe): a textureGather a channel, f32 bilinear",
        wgsl: FP16_UNORM_GATHERS,
        main4: false,
        bindings: &[0, 6, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "fp16-unorm-loads-f32",
        what: "footprint-map-rgb16 with the source as rgba8unorm (fetched inline by lavapipe): four textureLoads a pixel, f32 bilinear",
        wgsl: FP16_UNORM_LOADS,
        main4: false,
        bindings: &[0, 6, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "fp16-mix3",
        what: "footprint-map-rgb16 with a three-channel mix (no alpha: RGB output drops it)",
        wgsl: FP16_MIX3,
        main4: false,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "fp16-mix-8bit",
        what: "footprint-map-rgb16 with 8-bit weights both ways, y then x, two channels an operation in both steps (two roundings: less exact than mix8)",
        wgsl: FP16_MIX_8BIT,
        main4: false,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "fp16-early-stores",
        what: "footprint-map-rgb16 storing each vec4 as soon as its words are made (fewer values live across the gathers' calls)",
        wgsl: FP16_EARLY_STORES,
        main4: false,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "footprint-map-rgb16",
        what: "footprint-map writing RGB, sixteen pixels an invocation, three vec4 stores",
        wgsl: FOOTPRINT_MAP_RGB16,
        main4: false,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "gray16-r8-gather",
        what: "one 8-bit plane (as remap_cached with BPP 1): an r8uint source, a gather and a one-channel mix a pixel, one vec4 store",
        wgsl: GRAY16_R8_GATHER,
        main4: false,
        bindings: &[0, 8, 11, 12, 15],
        pixels: 16,
    },
    Kernel {
        name: "gray16-quad-load",
        what: "gray16-r8-gather with the source as r32uint quads (texel x, y holding the 2 x 2 samples from x, y), one textureLoad a pixel",
        wgsl: GRAY16_QUAD_LOAD,
        main4: false,
        bindings: &[0, 5, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "gray16-unorm-quad",
        what: "gray16-quad-load with the quads as rgba8unorm texels (fetched inline by lavapipe), turned back into integers",
        wgsl: GRAY16_UNORM_QUAD,
        main4: false,
        bindings: &[0, 6, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "gray16-unorm-all",
        what: "gray16-unorm-quad with the map's words as rgba8unorm texels too (a textureLoad a word)",
        wgsl: GRAY16_UNORM_ALL,
        main4: false,
        bindings: &[0, 6, 8, 11, 16],
        pixels: 16,
    },
    Kernel {
        name: "gray16-map-only",
        what: "gray16-quad-no-source without the mix: the map and the stores",
        wgsl: GRAY16_MAP_ONLY,
        main4: false,
        bindings: &[0, 8, 11, 12],
        pixels: 16,
    },
    Kernel {
        name: "gray16-fmap4",
        what: "gray16-r8-gather with the map as rgba32uint texels (a group's four texel words, then its four weight words), two textureLoads a group",
        wgsl: GRAY16_FMAP4,
        main4: false,
        bindings: &[0, 8, 11, 13, 15],
        pixels: 16,
    },
    Kernel {
        name: "gray16-bufmap",
        what: "gray16-r8-gather with the map in a storage buffer (a group's words as two vec4 loads)",
        wgsl: GRAY16_BUFMAP,
        main4: false,
        bindings: &[0, 8, 11, 15, 17],
        pixels: 16,
    },
    Kernel {
        name: "uv16-shared-map",
        what: "two 8-bit planes through one map (as U and V of a subsampled frame): gray16-r8-gather with a second source and a second store",
        wgsl: UV16_SHARED,
        main4: false,
        bindings: &[0, 8, 11, 12, 15, 18],
        pixels: 16,
    },
    Kernel {
        name: "gray16-pair-gather",
        what: "gray16-r8-gather with the source as r32uint 2 x 2 blocks: one gather (a 4 x 4 window) for a pair of neighbouring pixels, a second only where the pair does not fit in it",
        wgsl: GRAY16_PAIR_GATHER,
        main4: false,
        bindings: &[0, 8, 11, 12, 19],
        pixels: 16,
    },
    Kernel {
        name: "gray16-stores-only",
        what: "gray16 without the map and the source: words made from the position, the stores",
        wgsl: GRAY16_STORES_ONLY,
        main4: false,
        bindings: &[0, 11],
        pixels: 16,
    },
    Kernel {
        name: "gray16-quad-no-source",
        what: "gray16-quad-load without the source: the map, the mix of words made from it, the stores",
        wgsl: GRAY16_QUAD_NO_SOURCE,
        main4: false,
        bindings: &[0, 8, 11, 12],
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

/// The two corners of a footprint's 2 x 2 texels from its texel word (clamped to the source; a
/// pixel outside the circle takes texel 0), for the variants that load texels one by one.
macro_rules! fp_corners {
    () => {
        "
struct Corners {
    c0: vec2<i32>,
    c1: vec2<i32>,
}

fn fp_corners(texel: u32) -> Corners {
    let inside = texel != 0xffffffffu;
    let c = select(vec2<i32>(0), vec2<i32>(vec2<u32>(texel & 0xffffu, texel >> 16u)), inside) - vec2<i32>(1);
    let m = vec2<i32>(params.src.xy) - vec2<i32>(1);
    return Corners(clamp(c, vec2<i32>(0), m), clamp(c + vec2<i32>(1), vec2<i32>(0), m));
}
"
    };
}

/// The weight word as f32 weights (1/256 across, 1/65536 down), for the f32 variants.
macro_rules! fp_weights {
    () => {
        "
fn fp_weights(weight: u32) -> vec2<f32> {
    return vec2<f32>(f32(weight & 0x1ffu) * (1.0 / 256.0), f32(weight >> 9u) * (1.0 / 65536.0));
}
"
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

const FOOTPRINT_MAP: &str = concat!(
    footprint_fns!(),
    "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
        let id = group_of(g);
        dst4[id.y * groups() + id.x] = fp_quad(id);
    }"
);

const FOOTPRINT_MAP_RGB: &str = concat!(
    footprint_fns!(),
    rgb3!(),
    "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
        let id = group_of(g);
        let v = rgb3(fp_quad(id));
        let w = (id.y * groups() + id.x) * 3u;
        dst[w] = v.x;
        dst[w + 1u] = v.y;
        dst[w + 2u] = v.z;
    }"
);

const FOOTPRINT_MAP_RGB16: &str = concat!(footprint_fns!(), rgb3!(), quad_q!(), main16!());

const FOOTPRINT_MAP_RGB32: &str = concat!(
    footprint_fns!(),
    rgb3!(),
    quad_q!(),
    "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
        let blocks = (params.dst.x + 31u) / 32u;
        let b = min(g.xy, vec2<u32>(blocks - 1u, params.dst.y - 1u));
        let x = 8u * b.x;
        let a = q(x, b.y);
        let c = q(x + 1u, b.y);
        let d = q(x + 2u, b.y);
        let e = q(x + 3u, b.y);
        let a2 = q(x + 4u, b.y);
        let c2 = q(x + 5u, b.y);
        let d2 = q(x + 6u, b.y);
        let e2 = q(x + 7u, b.y);
        let v = (b.y * blocks + b.x) * 6u;
        dst4[v] = vec4<u32>(a, c.x);
        dst4[v + 1u] = vec4<u32>(c.yz, d.xy);
        dst4[v + 2u] = vec4<u32>(d.z, e);
        dst4[v + 3u] = vec4<u32>(a2, c2.x);
        dst4[v + 4u] = vec4<u32>(c2.yz, d2.xy);
        dst4[v + 5u] = vec4<u32>(d2.z, e2);
    }"
);

const FOOTPRINT_MAP4_RGB16: &str = concat!(
    fp_value!(),
    rgb3!(),
    "fn q(g: u32, y: u32) -> vec3<u32> {
        let x = min(g, groups() - 1u);
        let t = textureLoad(fmap4_tex, vec2<u32>(2u * x, y), 0);
        let w = textureLoad(fmap4_tex, vec2<u32>(2u * x + 1u, y), 0);
        let inv = 1.0 / vec2<f32>(params.src.xy);
        return rgb3(vec4<u32>(fp_value(t.x, w.x, inv), fp_value(t.y, w.y, inv), fp_value(t.z, w.z, inv), fp_value(t.w, w.w, inv)));
    }",
    main16!()
);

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

const FP16_RGBA8_LOADS: &str = concat!(
    fp_corners!(),
    "fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let k = fp_corners(texel);
        let c0 = k.c0;
        let c1 = k.c1;
        let t00 = pack8(textureLoad(src8_tex, c0, 0));
        let t10 = pack8(textureLoad(src8_tex, vec2<i32>(c1.x, c0.y), 0));
        let t01 = pack8(textureLoad(src8_tex, vec2<i32>(c0.x, c1.y), 0));
        let t11 = pack8(textureLoad(src8_tex, c1, 0));
        return select(0u, mix8(t00, t10, t01, t11, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }",
    fp_quad!(),
    rgb3!(),
    quad_q!(),
    main16!()
);

const FP16_UNORM_GATHERS: &str = concat!(
    fp_weights!(),
    "fn lerp4(g: vec4<f32>, w: vec2<f32>) -> f32 {
        // Gather order: (0, 1), (1, 1), (1, 0), (0, 0).
        let top = g.w + (g.z - g.w) * w.x;
        let bot = g.x + (g.y - g.x) * w.x;
        return top + (bot - top) * w.y;
    }
    fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
        let uv = vec2<f32>(c) * inv;
        let w = fp_weights(weight);
        let r = u32(lerp4(textureGather(0, unorm_tex, nearest, uv), w) * 255.0 + 0.5);
        let g = u32(lerp4(textureGather(1, unorm_tex, nearest, uv), w) * 255.0 + 0.5);
        let b = u32(lerp4(textureGather(2, unorm_tex, nearest, uv), w) * 255.0 + 0.5);
        return select(0u, r | (g << 8u) | (b << 16u) | 0xff000000u, inside);
    }",
    fp_quad!(),
    rgb3!(),
    quad_q!(),
    main16!()
);

const FP16_UNORM_LOADS: &str = concat!(
    fp_corners!(),
    fp_weights!(),
    "fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let k = fp_corners(texel);
        let c0 = k.c0;
        let c1 = k.c1;
        let w = fp_weights(weight);
        let t00 = textureLoad(unorm_tex, c0, 0).xyz;
        let t10 = textureLoad(unorm_tex, vec2<i32>(c1.x, c0.y), 0).xyz;
        let t01 = textureLoad(unorm_tex, vec2<i32>(c0.x, c1.y), 0).xyz;
        let t11 = textureLoad(unorm_tex, c1, 0).xyz;
        let top = t00 + (t10 - t00) * w.x;
        let bot = t01 + (t11 - t01) * w.x;
        let v = vec3<u32>((top + (bot - top) * w.y) * 255.0 + vec3<f32>(0.5));
        return select(0u, v.x | (v.y << 8u) | (v.z << 16u) | 0xff000000u, inside);
    }",
    fp_quad!(),
    rgb3!(),
    quad_q!(),
    main16!()
);

const FP16_RGBA8_GATHERS: &str = concat!(
    "fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
        let uv = vec2<f32>(c) * inv;
        let r = textureGather(0, src8_tex, nearest, uv);
        let g = textureGather(1, src8_tex, nearest, uv);
        let b = textureGather(2, src8_tex, nearest, uv);
        let a = textureGather(3, src8_tex, nearest, uv);
        let t = r | (g << vec4<u32>(8u)) | (b << vec4<u32>(16u)) | (a << vec4<u32>(24u));
        return select(0u, mix8(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }",
    fp_quad!(),
    rgb3!(),
    quad_q!(),
    main16!()
);

const FP16_MIX_8BIT: &str = concat!(
    "fn mix_8bit(t00: u32, t10: u32, t01: u32, t11: u32, w: vec2<u32>) -> u32 {
        let m = 0x00ff00ffu;
        let wy = (w.y + 128u) >> 8u;
        let ay = 256u - wy;
        let ax = 256u - w.x;
        // Columns (y first), rounded back to 8 bits a channel, then the row (x).
        let l_rb = (((t00 & m) * ay + (t01 & m) * wy + 0x00800080u) >> 8u) & m;
        let l_ga = ((((t00 >> 8u) & m) * ay + ((t01 >> 8u) & m) * wy + 0x00800080u) >> 8u) & m;
        let r_rb = (((t10 & m) * ay + (t11 & m) * wy + 0x00800080u) >> 8u) & m;
        let r_ga = ((((t10 >> 8u) & m) * ay + ((t11 >> 8u) & m) * wy + 0x00800080u) >> 8u) & m;
        let rb = ((l_rb * ax + r_rb * w.x + 0x00800080u) >> 8u) & m;
        let ga = (l_ga * ax + r_ga * w.x + 0x00800080u) & 0xff00ff00u;
        return rb | ga;
    }
    fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
        let t = textureGather(0, src_tex, nearest, vec2<f32>(c) * inv);
        return select(0u, mix_8bit(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }",
    fp_quad!(),
    rgb3!(),
    quad_q!(),
    main16!()
);

const FP16_EARLY_STORES: &str = concat!(
    footprint_fns!(),
    rgb3!(),
    quad_q!(),
    "@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {
        let blocks = (params.dst.x + 15u) / 16u;
        let b = min(g.xy, vec2<u32>(blocks - 1u, params.dst.y - 1u));
        let v = (b.y * blocks + b.x) * 3u;
        let a = q(4u * b.x, b.y);
        let c = q(4u * b.x + 1u, b.y);
        dst4[v] = vec4<u32>(a, c.x);
        let d = q(4u * b.x + 2u, b.y);
        dst4[v + 1u] = vec4<u32>(c.yz, d.xy);
        let e = q(4u * b.x + 3u, b.y);
        dst4[v + 2u] = vec4<u32>(d.z, e);
    }"
);

const FP16_MIX3: &str = concat!(
    "fn mix3(t00: u32, t10: u32, t01: u32, t11: u32, w: vec2<u32>) -> u32 {
        let m = 0x00ff00ffu;
        let ax = 256u - w.x;
        let top_rb = (t00 & m) * ax + (t10 & m) * w.x;
        let top_g = ((t00 >> 8u) & 255u) * ax + ((t10 >> 8u) & 255u) * w.x;
        let bot_rb = (t01 & m) * ax + (t11 & m) * w.x;
        let bot_g = ((t01 >> 8u) & 255u) * ax + ((t11 >> 8u) & 255u) * w.x;
        let top = vec3<u32>(top_rb & 0xffffu, top_g, top_rb >> 16u);
        let bot = vec3<u32>(bot_rb & 0xffffu, bot_g, bot_rb >> 16u);
        let v = (top * (65536u - w.y) + bot * w.y + vec3<u32>(0x800000u)) >> vec3<u32>(24u);
        return v.x | (v.y << 8u) | (v.z << 16u);
    }
    fn fp_value(texel: u32, weight: u32, inv: vec2<f32>) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(0u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside);
        let t = textureGather(0, src_tex, nearest, vec2<f32>(c) * inv);
        return select(0u, mix3(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }",
    fp_quad!(),
    rgb3!(),
    quad_q!(),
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
/// A gray group from its map words `t` (texel) and `w` (weight), as WGSL `gq_of`.
macro_rules! gray_group {
    () => {
        "
fn gq_of(t: vec4<u32>, w: vec4<u32>) -> u32 {
    return gword(vec4<u32>(g(t.x, w.x), g(t.y, w.y), g(t.z, w.z), g(t.w, w.w)));
}
"
    };
}
const GRAY16_FMAP4: &str = concat!(mix1!(), gray_g!(), gray_main!(), gray_group!(), "
fn gq(gx: u32, y: u32) -> u32 {
    let id = vec2<u32>(min(gx, groups() - 1u), y);
    return gq_of(textureLoad(fmap4_tex, vec2<u32>(2u * id.x, id.y), 0), textureLoad(fmap4_tex, vec2<u32>(2u * id.x + 1u, id.y), 0));
}
");
const GRAY16_BUFMAP: &str = concat!(mix1!(), gray_g!(), gray_main!(), gray_group!(), "
@group(0) @binding(17) var<storage, read> fmap_buf: array<vec4<u32>>;
fn gq(gx: u32, y: u32) -> u32 {
    let at = 2u * (y * groups() + min(gx, groups() - 1u));
    return gq_of(fmap_buf[at], fmap_buf[at + 1u]);
}
");
/// Two gray planes (gray_tex and gray2_tex) through one map: a group's two words, a block's
/// two vec4 stores.
const UV16_SHARED: &str = concat!(mix1!(), gray_g!(), gray_map!(), "
@group(0) @binding(18) var gray2_tex: texture_2d<u32>;
fn word_of(tex: texture_2d<u32>, m: array<vec4<u32>, 2>) -> u32 {
    let v = vec4<u32>(gt(tex, m[0].x, m[1].x), gt(tex, m[0].y, m[1].y), gt(tex, m[0].z, m[1].z), gt(tex, m[0].w, m[1].w));
    return (v.x & 255u) | ((v.y & 255u) << 8u) | ((v.z & 255u) << 16u) | (v.w << 24u);
}
fn gq(gx: u32, y: u32) -> vec2<u32> {
    let m = map_words(vec2<u32>(min(gx, groups() - 1u), y));
    return vec2<u32>(word_of(gray_tex, m), word_of(gray2_tex, m));
}
@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let blocks = (params.dst.x + 15u) / 16u;
    let b = min(gid.xy, vec2<u32>(blocks - 1u, params.dst.y - 1u));
    let q = array<vec2<u32>, 4>(gq(4u * b.x, b.y), gq(4u * b.x + 1u, b.y), gq(4u * b.x + 2u, b.y), gq(4u * b.x + 3u, b.y));
    dst4[b.y * blocks + b.x] = vec4<u32>(q[0].x, q[1].x, q[2].x, q[3].x);
    dst4[blocks * params.dst.y + b.y * blocks + b.x] = vec4<u32>(q[0].y, q[1].y, q[2].y, q[3].y);
}
");
/// A pair of gray pixels from one gather of 2 x 2 blocks (`block_tex`, texel (bx, by) the
/// samples (2 bx, 2 by), (2 bx + 1, 2 by), (2 bx, 2 by + 1), (2 bx + 1, 2 by + 1), byte by
/// byte): the 4 x 4 window from block `b`; a second gather for the second pixel where its
/// footprint leaves the window (a loop, which lavapipe skips when no lane takes it).
const GRAY16_PAIR_GATHER: &str = concat!(mix1!(), gray_main!(), gray_map!(), "
@group(0) @binding(19) var block_tex: texture_2d<u32>;
fn corner(c: vec2<i32>) -> vec2<i32> {
    return (c + vec2<i32>(2)) / 2 - vec2<i32>(1);
}
fn window(b: vec2<i32>) -> vec4<u32> {
    let inv = 1.0 / vec2<f32>(textureDimensions(block_tex));
    // Gather order (0, 1), (1, 1), (1, 0), (0, 0): returned as top-left, top-right, bottom-left, bottom-right.
    return textureGather(0, block_tex, nearest, (vec2<f32>(b) + vec2<f32>(1.0)) * inv).wzxy;
}
// Sample (i, j) of the window (0 to 3 each way).
fn at(w: vec4<u32>, i: u32, j: u32) -> u32 {
    let top = select(w.x, w.y, i >= 2u);
    let bottom = select(w.z, w.w, i >= 2u);
    let word = select(top, bottom, j >= 2u);
    return (word >> (8u * ((i & 1u) + 2u * (j & 1u)))) & 255u;
}
fn pixel(w: vec4<u32>, b: vec2<i32>, c: vec2<i32>, weight: u32) -> u32 {
    let o = vec2<u32>(c - 2 * b);
    return mix1(at(w, o.x, o.y), at(w, o.x + 1u, o.y), at(w, o.x, o.y + 1u), at(w, o.x + 1u, o.y + 1u), vec2<u32>(weight & 0x1ffu, weight >> 9u));
}
fn texel_of(t: u32) -> vec2<i32> {
    let inside = t != 0xffffffffu;
    return select(vec2<i32>(0), vec2<i32>(i32(t & 0xffffu), i32(t >> 16u)) - vec2<i32>(1), inside);
}
fn pair(ta: u32, wa: u32, tb: u32, wb: u32) -> vec2<u32> {
    let ca = texel_of(ta);
    let cb = texel_of(tb);
    let b = corner(min(ca, cb));
    let w = window(b);
    let fits = all(max(ca, cb) - 2 * b <= vec2<i32>(2));
    var w2 = w;
    var b2 = b;
    for (var k = select(1u, 0u, fits); k < 1u; k++) {
        b2 = corner(cb);
        w2 = window(b2);
    }
    let a = select(0u, pixel(w, b, ca, wa), ta != 0xffffffffu);
    let v = select(0u, pixel(w2, b2, cb, wb), tb != 0xffffffffu);
    return vec2<u32>(a, v);
}
fn gq(gx: u32, y: u32) -> u32 {
    let m = map_words(vec2<u32>(min(gx, groups() - 1u), y));
    let p = pair(m[0].x, m[1].x, m[0].y, m[1].y);
    let q = pair(m[0].z, m[1].z, m[0].w, m[1].w);
    return gword(vec4<u32>(p.x, p.y, q.x, q.y));
}
");
const GRAY16_STORES_ONLY: &str = concat!(gray_main!(), "fn gq(gx: u32, y: u32) -> u32 {
    return (gx * 0x9e3779b1u) ^ y;
}");
const GRAY16_QUAD_LOAD: &str = concat!(
    "fn g(texel: u32, weight: u32) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(1u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside) - vec2<u32>(1u);
        let q = textureLoad(src_tex, c, 0).x;
        return select(0u, mix1(q & 255u, (q >> 8u) & 255u, (q >> 16u) & 255u, q >> 24u, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }",
    gray16!()
);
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
/// A gray pixel from its 2 x 2 samples, an rgba8unorm texel of the quads (`unorm_tex`).
macro_rules! unorm_quad_g {
    () => {
        "fn g(texel: u32, weight: u32) -> u32 {
        let inside = texel != 0xffffffffu;
        let c = select(vec2<u32>(1u), vec2<u32>(texel & 0xffffu, texel >> 16u), inside) - vec2<u32>(1u);
        let q = vec4<u32>(textureLoad(unorm_tex, c, 0) * 255.0 + vec4<f32>(0.5));
        return select(0u, mix1(q.x, q.y, q.z, q.w, vec2<u32>(weight & 0x1ffu, weight >> 9u)), inside);
    }
"
    };
}
const GRAY16_UNORM_QUAD: &str = concat!(unorm_quad_g!(), gray16!());
/// gray16 with the map's words read one by one from an rgba8unorm copy of the map.
const GRAY16_UNORM_ALL: &str = concat!(
    mix1!(),
    unorm_quad_g!(),
    "fn word(c: vec2<u32>) -> u32 {
        let v = vec4<u32>(textureLoad(fmap_unorm, c, 0) * 255.0 + vec4<f32>(0.5));
        return v.x | (v.y << 8u) | (v.z << 16u) | (v.w << 24u);
    }
    fn gq(gx: u32, y: u32) -> u32 {
        let id = vec2<u32>(min(gx, groups() - 1u), y);
        let x = 4u * id.x;
        let r = 2u * id.y;
        let a = g(word(vec2<u32>(x, r)), word(vec2<u32>(x + 2u, r)));
        let b = g(word(vec2<u32>(x + 1u, r)), word(vec2<u32>(x + 3u, r)));
        let c = g(word(vec2<u32>(x, r + 1u)), word(vec2<u32>(x + 2u, r + 1u)));
        let d = g(word(vec2<u32>(x + 1u, r + 1u)), word(vec2<u32>(x + 3u, r + 1u)));
        return (a & 255u) | ((b & 255u) << 8u) | ((c & 255u) << 16u) | (d << 24u);
    }
    @compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
        let blocks = (params.dst.x + 15u) / 16u;
        let b = min(gid.xy, vec2<u32>(blocks - 1u, params.dst.y - 1u));
        dst4[b.y * blocks + b.x] = vec4<u32>(gq(4u * b.x, b.y), gq(4u * b.x + 1u, b.y), gq(4u * b.x + 2u, b.y), gq(4u * b.x + 3u, b.y));
    }"
);
/// The binding types of the prelude's bindings.
fn binding_type(binding: u32) -> wgpu::BindingType {
    let buffer = |ty| wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None };
    let texture = |sample_type| wgpu::BindingType::Texture {
        sample_type,
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    };
    match binding {
        0 => buffer(wgpu::BufferBindingType::Uniform),
        1..=4 => buffer(wgpu::BufferBindingType::Storage { read_only: true }),
        5 | 12 | 13 | 14 | 15 | 18 | 19 => texture(wgpu::TextureSampleType::Uint),
        6 | 16 => texture(wgpu::TextureSampleType::Float { filterable: true }),
        7 => texture(wgpu::TextureSampleType::Float { filterable: false }),
        8 => wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering),
        9 => wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        17 => buffer(wgpu::BufferBindingType::Storage { read_only: true }),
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
    // The kernels (8 x 8 workgroups), then footprint-map-rgb16 in other workgroup shapes
    // (`fp16-wg16x4` and so on).
    let fp16 = KERNELS.iter().find(|k| k.name == "footprint-map-rgb16").expect("footprint-map-rgb16");
    // Name, what it shows, WGSL, `main4`, bindings, pixels an invocation, workgroup shape.
    type Run<'a> = (String, String, String, bool, &'a [u32], u32, (u32, u32));
    let mut kernels: Vec<Run<'_>> =
        KERNELS.iter().map(|k| (k.name.into(), k.what.into(), k.wgsl.into(), k.main4, k.bindings, k.pixels, (8, 8))).collect();
    for (x, y) in [(16u32, 4u32), (32, 2), (4, 16), (16, 8), (8, 16), (32, 4)] {
        let wgsl = fp16.wgsl.replace("@workgroup_size(8, 8)", &format!("@workgroup_size({x}, {y})"));
        let what = format!("footprint-map-rgb16 in {x} x {y} workgroups");
        kernels.push((format!("fp16-wg{x}x{y}"), what, wgsl, false, fp16.bindings, 16, (x, y)));
    }
    let ctx = defish::Context::new(defish::AdapterPreference::Auto).expect("a GPU adapter");
    let (device, queue) = (&ctx.device, &ctx.queue);
    println!("adapter: {}; {side}x{side} RGBA, min and median of 7 dispatches", ctx.describe());

    // The real map: source positions of every output pixel (OUTSIDE beyond the rim), and the
    // clamped top-left texel index of each footprint.
    let h = f64::from(side) / 2.0;
    let mapping = Mapping::new(Circle::new(h, h, h), 180.0, Some((side, side))).expect("mapping");
    let n = (side * side) as usize;
    let groups = side.div_ceil(4);
    let mut map = vec![[-1e30f32; 2]; (groups * 4 * side) as usize];
    let mut index = vec![0u32; (groups * 4 * side) as usize];
    // The rg32float map texture: group g of row y owns texels (2g.., 2y..), pixel k at (k & 1, k >> 1).
    let mut map_texels = vec![[0f32; 2]; (groups * 2 * side * 2) as usize];
    let mut footprints = vec![0u32; (groups * 4 * side * 2) as usize];
    let mut footprints4 = vec![0u32; (groups * 8 * side) as usize];
    for y in 0..side {
        for x in 0..groups * 4 {
            let found = mapping.source_position(DVec2::new(f64::from(x.min(side - 1)) + 0.5, f64::from(y) + 0.5));
            let (p, r) = found.map_or((DVec2::ZERO, 2.0), |p| (p, 0.0));
            let q = if r <= 1.0 { [p.x as f32, p.y as f32] } else { [-1e30, -1e30] };
            let k = (y * groups * 4 + x) as usize;
            map[k] = q;
            let c = |v: f64| ((v - 0.5).floor().clamp(0.0, f64::from(side - 2))) as u32;
            index[k] = if r <= 1.0 { c(p.y) * side + c(p.x) } else { 0 };
            let (g, j) = (x / 4, x % 4);
            let at = ((2 * y + (j >> 1)) * groups * 2 + 2 * g + (j & 1)) as usize;
            map_texels[at] = q;
            // The footprint map: texel word (top-left texel + 1, clamped) and weight word.
            let (t, w) = if r <= 1.0 {
                let (rx, ry) = (q[0] - 0.5, q[1] - 0.5);
                let (fx, fy) = (rx.floor(), ry.floor());
                let wx = ((rx - fx) * 256.0 + 0.5).floor() as u32;
                let wy = ((ry - fy) * 65536.0 + 0.5).floor() as u32;
                let c = |v: f32| (v.clamp(-1.0, side as f32 - 1.0) + 1.0) as u32;
                (c(fx) | c(fy) << 16, wx | wy << 9)
            } else {
                (u32::MAX, 0)
            };
            let at = ((2 * y + (j >> 1)) * groups * 4 + 4 * g + (j & 1)) as usize;
            footprints[at] = t;
            footprints[at + 2] = w;
            let at4 = ((y * groups * 2 + 2 * g) * 4 + j) as usize;
            footprints4[at4] = t;
            footprints4[at4 + 4] = w;
        }
    }
    let content: Vec<u32> = (0..n as u32).map(|i| i.wrapping_mul(2_654_435_761)).collect();
    let init = |contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: None, contents, usage })
    };
    let params: [u32; 12] = [side, side, 1, 0, side, side, 0, 4, 0, 0, 0, 0];
    let uniforms = init(bytemuck::cast_slice(&params), wgpu::BufferUsages::UNIFORM);
    let storage = wgpu::BufferUsages::STORAGE;
    let src_buf = init(bytemuck::cast_slice(&content), storage);
    let map2 = init(bytemuck::cast_slice(&map), storage);
    let index_map = init(bytemuck::cast_slice(&index), storage);
    let fmap_buf = init(bytemuck::cast_slice(&footprints4), storage);
    let dst = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: u64::from(groups * 16 * side) * 2,
        usage: storage,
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
    let unorm_tex = texture(side, side, wgpu::TextureFormat::Rgba8Unorm, bytes, side * 4);
    let src8_tex = texture(side, side, wgpu::TextureFormat::Rgba8Uint, bytes, side * 4);
    let gray_tex = texture(side, side, wgpu::TextureFormat::R8Uint, &bytes[..n], side);
    let gray2_tex = texture(side, side, wgpu::TextureFormat::R8Uint, &bytes[n..2 * n], side);
    // gray_tex's samples as 2 x 2 blocks, one r32uint texel each (`side` even).
    let half = side / 2;
    let blocks: Vec<u32> = (0..half * half)
        .map(|k| {
            let (bx, by) = ((k % half) as usize, (k / half) as usize);
            let s = |x: usize, y: usize| u32::from(bytes[y * side as usize + x]);
            s(2 * bx, 2 * by) | s(2 * bx + 1, 2 * by) << 8 | s(2 * bx, 2 * by + 1) << 16 | s(2 * bx + 1, 2 * by + 1) << 24
        })
        .collect();
    let block_tex = texture(half, half, wgpu::TextureFormat::R32Uint, bytemuck::cast_slice(&blocks), half * 4);
    let map_tex = texture(groups * 2, side * 2, wgpu::TextureFormat::Rg32Float, bytemuck::cast_slice(&map_texels), groups * 16);
    let fmap_tex = texture(groups * 4, side * 2, wgpu::TextureFormat::R32Uint, bytemuck::cast_slice(&footprints), groups * 16);
    let fmap4_tex = texture(groups * 2, side, wgpu::TextureFormat::Rgba32Uint, bytemuck::cast_slice(&footprints4), groups * 32);
    let fmap_unorm = texture(groups * 4, side * 2, wgpu::TextureFormat::Rgba8Unorm, bytemuck::cast_slice(&footprints), groups * 16);
    let nearest = device.create_sampler(&Default::default());
    let linear = device.create_sampler(&wgpu::SamplerDescriptor {
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let resource = |b: u32| -> wgpu::BindingResource<'_> {
        match b {
            0 => uniforms.as_entire_binding(),
            1 => src_buf.as_entire_binding(),
            2 | 3 => map2.as_entire_binding(),
            4 => index_map.as_entire_binding(),
            5 => wgpu::BindingResource::TextureView(&src_tex),
            6 => wgpu::BindingResource::TextureView(&unorm_tex),
            7 => wgpu::BindingResource::TextureView(&map_tex),
            8 => wgpu::BindingResource::Sampler(&nearest),
            9 => wgpu::BindingResource::Sampler(&linear),
            12 => wgpu::BindingResource::TextureView(&fmap_tex),
            13 => wgpu::BindingResource::TextureView(&fmap4_tex),
            14 => wgpu::BindingResource::TextureView(&src8_tex),
            15 => wgpu::BindingResource::TextureView(&gray_tex),
            16 => wgpu::BindingResource::TextureView(&fmap_unorm),
            17 => fmap_buf.as_entire_binding(),
            18 => wgpu::BindingResource::TextureView(&gray2_tex),
            19 => wgpu::BindingResource::TextureView(&block_tex),
            _ => dst.as_entire_binding(),
        }
    };

    for (name, what, wgsl, main4, bindings, pixels, shape) in
        kernels.iter().filter(|k| only.is_empty() || only.contains(&k.0))
    {
        // shaders/fixed_point.wgsl (footprint, mix8, pack8) as in front of the remap shader.
        let main = if *main4 { MAIN4 } else { "" };
        let source = format!("{}\n{PRELUDE}\n{}\n{main}", defish::gpu::FIXED_POINT_WGSL, wgsl);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        // Explicit layouts: an automatic one would take the rg32float map for filterable.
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
                    pass.dispatch_workgroups(side.div_ceil(pixels * shape.0), side.div_ceil(shape.1), 1);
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
