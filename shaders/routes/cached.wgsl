// ---- the cached route: a stream's source positions computed once ----
//
// For the frames of a stream on a CPU adapter the chain is computed once into a map, and each
// frame is sampling alone. The map holds each pixel's footprint as two words, worked out once
// by `footprint`: the texel word, its top-left texel plus one (x | y << 16, clamped to the
// plane plus a border of one, which clamp to edge makes the same samples) or NO_SOURCE outside
// the circle, and the weight word (x | y << 9). For nearest sampling the texel word is the texel
// itself. The map is an r32uint texture: group g of row y (pixels 4 g .. 4 g + 3; past the row's
// end its last pixel again) owns the 2 x 2 texels from (4 g, 2 y) for its texel words and the
// 2 x 2 from (4 g + 2, 2 y) for its weight words, pixels 0 and 1 in the top row, 2 and 3 in the
// bottom one, so that one textureGather fetches four pixels' words (on lavapipe a gather of
// 32-bit texels is four vector gathers; an rg32float map took 64 scalar loads).
// Each frame: two gathers of the map for four pixels, one textureGather and `mix8` a pixel,
// BPP vec4 stores for sixteen pixels. RGB sources arrive as packed RGBA words (the host packs
// them on upload).

@group(0) @binding(9) var map_tex: texture_2d<u32>;
@group(0) @binding(8) var<storage, read_write> dst_quads: array<vec4<u32>>;

// The texel word of a pixel outside the circle.
const NO_SOURCE: u32 = 0xffffffffu;

// The map's texel word for texel c of the image (-1 allowed on either axis): x + 1 in its
// strip of params.dst.w pixels (9 bits), the strip (7 bits), y + 1 (Strips in src/gpu/mod.rs).
fn strip_word(c: vec2<i32>) -> u32 {
    let w = i32(params.dst.w);
    let s = min(max(c.x, 0) / w, (i32(params.src.x) - 1) / w);
    return u32(c.x - s * w + 1) | (u32(s) << 9u) | (u32(c.y + 1) << 16u);
}

// The map words of one pixel: its footprint, or NO_SOURCE.
fn map_words(id: vec2<u32>) -> vec2<u32> {
    let plane_q = plane_source(id);
    if plane_q.x == OUTSIDE {
        return vec2<u32>(NO_SOURCE, 0u);
    }
    let q = plane_q - params.tile.xy;
    if INTERP == INTERP_NEAREST {
        return vec2<u32>(strip_word(clamp_texel(vec2<i32>(floor(q)))), 0u);
    }
    let f = footprint(q);
    let t = clamp(f.texel, vec2<i32>(-1), vec2<i32>(params.src.xy) - vec2<i32>(1));
    return vec2<u32>(strip_word(t), f.weight.x | (f.weight.y << 9u));
}

// The map is built a band of rows at a time into a buffer that is then copied into the map
// texture (storage-texture stores are a loop over the lanes for each texel; a vec4 store is one
// loop for four words). `band`: the band's first output row, its rows, the buffer's row length
// in vec4s. Group g of row y writes the two vec4s of its texels (and weights): (texel 0,
// texel 1, weight 0, weight 1) in buffer row 2 (y - first) and pixels 2 and 3 in the next.
@compute @workgroup_size(8, 8)
fn build_map(@builtin(global_invocation_id) gid: vec3<u32>) {
    let groups = (params.dst.x + 3u) / 4u;
    let id = min(vec2<u32>(gid.x, band.x + gid.y), vec2<u32>(groups - 1u, band.x + band.y - 1u));
    let a = map_words(quad(id, 0u));
    let b = map_words(quad(id, 1u));
    let c = map_words(quad(id, 2u));
    let d = map_words(quad(id, 3u));
    let at = 2u * (id.y - band.x) * band.z + id.x;
    dst_quads[at] = vec4<u32>(a.x, b.x, a.y, b.y);
    dst_quads[at + band.z] = vec4<u32>(c.x, d.x, c.y, d.y);
}

// What every pixel of a dispatch uses, worked out once an invocation (on lavapipe the uniforms
// are read again after each texture fetch, which is a call, and the fill colour was 32 scalar
// loads each time): one over the sizes of the map and of the source (texel positions to
// texture coordinates), the fill as a packed word, the index of a row's last group.
struct Inverse {
    map: vec2<f32>,
    src: vec2<f32>,
    fill: u32,
    last_group: u32,
}

// The texel and weight words of group `id`'s four pixels, from the map.
struct Group {
    texel: vec4<u32>,
    weight: vec4<u32>,
}

fn map_group(id: vec2<u32>, inv: Inverse) -> Group {
    // The centres of the group's two 2 x 2 blocks; gather order (0, 1), (1, 1), (1, 0), (0, 0).
    let y = f32(2u * id.y + 1u) * inv.map.y;
    let t = textureGather(0, map_tex, src_sampler, vec2<f32>(f32(4u * id.x + 1u) * inv.map.x, y));
    let w = textureGather(0, map_tex, src_sampler, vec2<f32>(f32(4u * id.x + 3u) * inv.map.x, y));
    return Group(t.wzxy, w.wzxy);
}

// The packed 8-bit value of a pixel from its map words: the same texels and weights as
// `tex_sample8` at the pixel's source position, or the fill.
fn cached_value(texel: u32, weight: u32, inv: Inverse) -> u32 {
    let inside = texel != NO_SOURCE;
    let c = select(vec2<u32>(1u), vec2<u32>(texel & 0x1ffu, texel >> 16u), inside);
    let layer = select(0u, (texel >> 9u) & 0x7fu, inside);
    var v: u32;
    if INTERP == INTERP_NEAREST {
        v = textureLoad(src_strips, vec2<i32>(c) - vec2<i32>(1), layer, 0).x;
    } else {
        // The footprint's centre, half a texel from any texel boundary (as in tex_sample8).
        let t = textureGather(0, src_strips, src_sampler, vec2<f32>(c) * inv.src, layer);
        v = mix8(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, weight >> 9u));
    }
    return select(inv.fill, v, inside);
}

// The four pixels of group `id` (clamped to the row's last group).
fn cached_group(id: vec2<u32>, inv: Inverse) -> vec4<u32> {
    let m = map_group(vec2<u32>(min(id.x, inv.last_group), id.y), inv);
    return vec4<u32>(
        cached_value(m.texel.x, m.weight.x, inv),
        cached_value(m.texel.y, m.weight.y, inv),
        cached_value(m.texel.z, m.weight.z, inv),
        cached_value(m.texel.w, m.weight.w, inv),
    );
}

// Rows taken so far, one counter a band (band.w), cleared before each frame's dispatches.
@group(0) @binding(13) var<storage, read_write> rows_taken: array<atomic<u32>>;

// The sixteen pixels of block b (x from 16 b.x, row b.y of the plane, row r of the band; four
// groups, past the row's end they repeat its last group and land in the padding), written as
// BPP vec4 stores: 1 gray, 3 RGB, 4 RGBA. On lavapipe a store is a loop over the lanes, with one
// pass for all of a vector's words, so whole vec4s a pixel block cost half of what three scalar
// stores for four RGB pixels did. Rows of the output are whole blocks of sixteen pixels.
fn cached_block(b: vec2<u32>, r: u32, blocks: u32, inv: Inverse) {
    let q0 = cached_group(vec2<u32>(4u * b.x, b.y), inv);
    let q1 = cached_group(vec2<u32>(4u * b.x + 1u, b.y), inv);
    let q2 = cached_group(vec2<u32>(4u * b.x + 2u, b.y), inv);
    let q3 = cached_group(vec2<u32>(4u * b.x + 3u, b.y), inv);
    let at = (r * blocks + b.x) * BPP;
    if BPP == 1u {
        dst_quads[at] = vec4<u32>(gray_word(q0), gray_word(q1), gray_word(q2), gray_word(q3));
    } else if BPP == 3u {
        let a = rgb_words(q0);
        let c = rgb_words(q1);
        let d = rgb_words(q2);
        let e = rgb_words(q3);
        dst_quads[at] = vec4<u32>(a, c.x);
        dst_quads[at + 1u] = vec4<u32>(c.yz, d.xy);
        dst_quads[at + 2u] = vec4<u32>(d.z, e);
    } else {
        dst_quads[at] = q0;
        dst_quads[at + 1u] = q1;
        dst_quads[at + 2u] = q2;
        dst_quads[at + 3u] = q3;
    }
}

// Each invocation takes whole rows of the band, one at a time, until none are left, so that a
// compute thread that is held up makes fewer rows instead of keeping the others waiting
// (lavapipe gives each of its threads an equal share of a dispatch's workgroups, and a
// dispatch ends when the last share does). Only the last row an invocation takes can leave a
// vector's lanes partly idle.
@compute @workgroup_size(64)
fn remap_cached(@builtin(workgroup_id) wg: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let blocks = (params.dst.x + 15u) / 16u;
    let inv = Inverse(
        1.0 / vec2<f32>(textureDimensions(map_tex)),
        1.0 / vec2<f32>(textureDimensions(src_strips)),
        fill8(),
        (params.dst.x + 3u) / 4u - 1u,
    );
    let first = band.x;
    let rows = band.y;
    let counter = band.w;
    // The first half of the workgroups takes rows from the top of the band, the second half
    // from the bottom (the counter's low and high 16 bits), so that each of lavapipe's two
    // compute threads, which run one half each, sweeps neighbouring rows in turn and finds
    // the source rows of its last ones still in its cache; the two meet wherever the rows run
    // out. A band has at most half the largest texture side in rows (the map has two texture
    // rows for each), 16384 on any device, and each invocation fails one claim, so neither
    // half of the counter reaches 2^16.
    let from_bottom = 2u * wg.x >= groups.x;
    loop {
        let taken = atomicAdd(&rows_taken[counter], select(1u, 0x10000u, from_bottom));
        let top = taken & 0xffffu;
        let bottom = taken >> 16u;
        if top + bottom >= rows {
            break;
        }
        let r = select(top, rows - 1u - bottom, from_bottom);
        for (var x = 0u; x < blocks; x++) {
            cached_block(vec2<u32>(x, first + r), r, blocks, inv);
        }
    }
}
