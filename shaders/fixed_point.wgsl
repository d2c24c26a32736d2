// Fixed-point bilinear sampling of 8-bit RGBA words: one arithmetic for every 8-bit route.
// The host puts this file in front of the rest of the remap shader (shaders/params.wgsl ...) (and examples/kernels.rs in front of
// its micro-kernels), so it declares no bindings.
//
// Every 8-bit route (textures, buffers, the cached map) fetches the same four texels as packed
// words and combines them with `mix8`, so the routes give the same bytes by construction. The
// weights are fixed point, as in GPU texture units: along x 8 bits, which keeps each row's two
// RGBA interpolations exact in two 16-bit fields a word (two channels an operation); along y
// 16 bits, one channel a 32-bit lane; one rounding at the end (halves up). Against exact
// arithmetic the result is off by at most the weights' rounding, 1/512 of the step between
// neighbours along x and 1/131072 along y, before the final rounding (benches/NOTES.md, step 12).

// Where a position falls among the texels: the top-left one of its 2 x 2 footprint and the
// fixed-point weights of the right column (0..256) and the bottom row (0..65536).
struct Footprint {
    texel: vec2<i32>,
    weight: vec2<u32>,
}

fn footprint(q: vec2<f32>) -> Footprint {
    let r = q - vec2<f32>(0.5);
    let r0 = floor(r);
    let w = vec2<u32>(floor((r - r0) * vec2<f32>(256.0, 65536.0) + vec2<f32>(0.5)));
    return Footprint(vec2<i32>(r0), w);
}

// 16-bit samples are mixed in f32 (fixed point would need more than 32 bits), with the
// position's fractions in steps of 1/65536 (rounded, at most 65535/65536) on every route, so
// that the cached route's map, which keeps them as a word (x | y << 16), gives the same
// samples: exact in f32, and the rounding moves a sample by at most one 16-bit level.
fn footprint16(q: vec2<f32>) -> Footprint {
    return footprint_bits(q, 16u);
}

// The footprint of position q with its fractions in steps of 2^-bits, rounded, at most
// (2^bits - 1) / 2^bits (no carry into the next texel).
fn footprint_bits(q: vec2<f32>, bits: u32) -> Footprint {
    let r = q - vec2<f32>(0.5);
    let r0 = floor(r);
    let w = min(vec2<u32>(floor((r - r0) * f32(1u << bits) + vec2<f32>(0.5))), vec2<u32>((1u << bits) - 1u));
    return Footprint(vec2<i32>(r0), w);
}

// Bilinear mix of four 16-bit texels (top left, top right, bottom left, bottom right) by the
// fractions of `footprint16`.
fn lerp16(t00: vec4<f32>, t10: vec4<f32>, t01: vec4<f32>, t11: vec4<f32>, w: vec2<u32>) -> vec4<f32> {
    let f = vec2<f32>(w) * (1.0 / 65536.0);
    return mix(mix(t00, t10, f.x), mix(t01, t11, f.x), f.y);
}

// Bilinear mix of four packed RGBA words: top left, top right, bottom left, bottom right.
// Each step is a + (b - a) w, one multiplication instead of two: the differences may wrap (and
// borrow from the next 16-bit field), but u32 arithmetic is modular and every field's result
// lies in 0..65280 (and the final sums below 2^32), so the sums come out exact.
fn mix8(t00: u32, t10: u32, t01: u32, t11: u32, w: vec2<u32>) -> u32 {
    let m = 0x00ff00ffu;
    // Rows: red and blue in one word, green and alpha in the other, 16 bits each (<= 65280).
    let top_rb = lerp_fields(t00 & m, t10 & m, w.x);
    let top_ga = lerp_fields((t00 >> 8u) & m, (t10 >> 8u) & m, w.x);
    let bot_rb = lerp_fields(t01 & m, t11 & m, w.x);
    let bot_ga = lerp_fields((t01 >> 8u) & m, (t11 >> 8u) & m, w.x);
    let top = vec4<u32>(top_rb & 0xffffu, top_ga & 0xffffu, top_rb >> 16u, top_ga >> 16u);
    let bot = vec4<u32>(bot_rb & 0xffffu, bot_ga & 0xffffu, bot_rb >> 16u, bot_ga >> 16u);
    // top (65536 - w.y) + bot w.y + 2^23 <= 65280 * 65536 + 2^23 < 2^32.
    return pack8(((top << vec4<u32>(16u)) + (bot - top) * w.y + vec4<u32>(0x800000u)) >> vec4<u32>(24u));
}

// a (256 - w) + b w for two 8-bit fields a word (bits 0-7 and 16-23), w in 0..256.
fn lerp_fields(a: u32, b: u32, w: u32) -> u32 {
    return (a << 8u) + (b - a) * w;
}

fn pack8(v: vec4<u32>) -> u32 {
    return v.x | (v.y << 8u) | (v.z << 16u) | (v.w << 24u);
}

fn unpack8(w: u32) -> vec4<u32> {
    return vec4<u32>(w & 255u, (w >> 8u) & 255u, (w >> 16u) & 255u, w >> 24u);
}
