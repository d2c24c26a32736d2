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
// them on upload). A plane of 16-bit samples (BPP 2, an r16uint source) keeps `footprint16`'s
// fractions in its weight words (x | y << 16) and mixes in f32 as `sample16` does, so that it
// gives the other routes' samples; its frames are one lens (the dual blend's bits are not free).
// Bicubic keeps `taps`' fractions (x | y << WIDE_BITS), its texel word the top-left texel
// of the 2 x 2 footprint as bilinear's, and gathers its 4 x 4 taps 2 x 2 at a time from the
// layer, whose margins hold the columns they reach past the strip; the weights are worked out
// each frame from the fractions, and the sums are `kernel_sample8`'s (the same bytes as the
// other routes). Its weight words' top six bits are free for a dual frame's blend, as 8-bit
// bilinear's are. (Lanczos-3 takes the buffer route: in this form its frames came out black
// from some pixel on, eight rows at a time, on lavapipe; benches/NOTES.md, step 66.)
//
// A dual frame's map has a second layer of the same layout below the first (from row
// 2 params.dst.y): where a pixel blends the two lenses, the first layer holds the front lens's
// footprint and the second the back lens's; elsewhere the first holds the one lens that sees
// it. The blend's weight (11 bits, in steps of 1 / BLEND_ONE) is kept in the weight words'
// spare top bits: its low 5 bits in the first layer's bits 26-30, bit 31 set where the pixel
// blends, its high 6 bits in the second layer's bits 26-31. Each frame the plain pass makes
// every pixel from the first layer alone, as for one lens, then the seam pass blends the plain
// pass's values (read back from the output) with the second layer's in the blocks of sixteen
// pixels that blend (a band along the seam), listed when the map is built. (lavapipe runs
// both sides of a branch that differs between a vector's lanes, masked: a branch to the blend
// in the plain pass, even one never taken, made it 2x slower, and a seam pass over every block
// that skipped those not on the seam cost twice the plain pass.)

@group(0) @binding(9) var map_tex: texture_2d<u32>;
// A dual frame's blocks of sixteen output pixels that blend the lenses, listed band by band of
// the output (the bands of `band`): the seam pass's dispatches (SeamList in
// src/gpu/routes/cached.rs). Words: [0] a band's rows, [1] the bands, nb, [2] the room of a
// band's list; from 4, each band's indirect dispatch (workgroups of 64, 1, 1); from 4 + 3 nb,
// each band's count; then a flag for every block of the output, row by row; then the lists,
// each block as x | row << 16.
@group(0) @binding(15) var<storage, read_write> seam: array<atomic<u32>>;

fn seam_counts() -> u32 {
    return 4u + 3u * atomicLoad(&seam[1]);
}

fn seam_lists(blocks: u32) -> u32 {
    return seam_counts() + atomicLoad(&seam[1]) + blocks * params.dst.y;
}
@group(0) @binding(8) var<storage, read_write> dst_quads: array<vec4<u32>>;

// The texel word of a pixel outside the circle.
const NO_SOURCE: u32 = 0xffffffffu;

// Whether the kernel is bicubic, whose taps reach `wide_reach()` texels before the footprint's
// top-left one and `wide_reach() + 1` after it (Lanczos-3 does not take this route).
override BICUBIC: bool = INTERP == INTERP_BICUBIC;
// Whether the map keeps finer fractions than 8-bit bilinear's: bicubic's, and 16-bit samples'.
override FINE_FRACTIONS: bool = BICUBIC || BPP == 2u;

// The map's texel word for texel c of the image (-1 allowed on either axis; for a dual frame
// of the back lens's half where `back`): x + 1 in its strip's layer (9 bits; the layer begins
// with bicubic's margin of `wide_reach()` columns, then its strip of params.dst.w
// pixels), the strip (7 bits), y + 1 (Strips in src/gpu/routes/cached.rs: each half of a dual
// frame is cut on its own).
fn strip_word(c: vec2<i32>, back: bool) -> u32 {
    let w = i32(params.dst.w);
    let split = select(i32(params.src.x), i32(params.dst.z), DUAL);
    let lo = select(0, split, back);
    let hi = select(split, i32(params.src.x), back);
    let first = select(0, (split + w - 1) / w, back);
    let x = c.x - lo;
    let s = min(max(x, 0) / w, (hi - lo - 1) / w);
    let margin = select(0, wide_reach(), BICUBIC);
    return u32(x - s * w + margin + 1) | (u32(first + s) << 9u) | (u32(c.y + 1) << 16u);
}

// The map words of source plane position plane_q (of the back lens's half where `back`).
fn lens_words(plane_q: vec2<f32>, back: bool) -> vec2<u32> {
    let q = plane_q - params.tile.xy;
    if DUAL {
        set_half(back);
    } else {
        half_lo = vec2<i32>(0);
        half_hi = vec2<i32>(params.src.xy) - vec2<i32>(1);
    }
    if INTERP == INTERP_NEAREST {
        return vec2<u32>(strip_word(clamp(vec2<i32>(floor(q)), half_lo, half_hi), back), 0u);
    }
    if FINE_FRACTIONS {
        // Bicubic's fractions in WIDE_BITS each way (the top six bits free for a dual frame's
        // blend), 16-bit bilinear's in 16.
        let bits = select(16u, WIDE_BITS, BICUBIC);
        let f = footprint_bits(q, bits);
        let t = clamp(f.texel, half_lo - vec2<i32>(1), half_hi);
        return vec2<u32>(strip_word(t, back), f.weight.x | (f.weight.y << bits));
    }
    let f = footprint(q);
    let t = clamp(f.texel, half_lo - vec2<i32>(1), half_hi);
    return vec2<u32>(strip_word(t, back), f.weight.x | (f.weight.y << 9u));
}

// The map words of one pixel: its footprint, or NO_SOURCE; for a dual frame (xy) the first
// layer's and (zw) the second's.
fn map_words(id: vec2<u32>) -> vec4<u32> {
    // Outside: no second layer needed.
    let none = vec4<u32>(NO_SOURCE, 0u, NO_SOURCE, 0u);
    if DUAL {
        let s = dual_source(id);
        if s.front.x == OUTSIDE && s.back.x == OUTSIDE {
            return none;
        }
        if s.front.x == OUTSIDE || s.k == 0u {
            return vec4<u32>(lens_words(s.back, true), NO_SOURCE, 0u);
        }
        let front = lens_words(s.front, false);
        if s.k == BLEND_ONE {
            return vec4<u32>(front, NO_SOURCE, 0u);
        }
        let back = lens_words(s.back, true);
        let low = ((s.k & 31u) << 26u) | 0x80000000u;
        return vec4<u32>(front.x, front.y | low, back.x, back.y | ((s.k >> 5u) << 26u));
    }
    let plane_q = plane_source(id);
    if plane_q.x == OUTSIDE {
        return none;
    }
    return vec4<u32>(lens_words(plane_q, false), NO_SOURCE, 0u);
}

// The map is built a band of rows at a time into a buffer that is then copied into the map
// texture (storage-texture stores are a loop over the lanes for each texel; a vec4 store is one
// loop for four words). `band`: the band's first output row, its rows, the buffer's row length
// in vec4s, and for a dual frame where the second layer's rows begin in the buffer (vec4s).
// Group g of row y writes the two vec4s of its texels (and weights): (texel 0, texel 1,
// weight 0, weight 1) in buffer row 2 (y - first) and pixels 2 and 3 in the next.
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
    if DUAL {
        dst_quads[band.w + at] = vec4<u32>(a.z, b.z, a.w, b.w);
        dst_quads[band.w + at + band.z] = vec4<u32>(c.z, d.z, c.w, d.w);
        if ((a.y | b.y | c.y | d.y) >> 31u) != 0u {
            // The first of the block's groups to blend lists it in its band.
            let blocks = (params.dst.x + 15u) / 16u;
            if atomicOr(&seam[seam_counts() + atomicLoad(&seam[1]) + id.y * blocks + id.x / 4u], 1u) == 0u {
                let k = id.y / atomicLoad(&seam[0]);
                let i = atomicAdd(&seam[seam_counts() + k], 1u);
                if i % 64u == 0u {
                    atomicAdd(&seam[4u + 3u * k], 1u);
                }
                atomicStore(&seam[seam_lists(blocks) + k * atomicLoad(&seam[2]) + i], (id.x / 4u) | (id.y << 16u));
            }
        }
    }
}

// What every pixel of a dispatch uses, worked out once an invocation (on lavapipe the uniforms
// are read again after each texture fetch, which is a call, and the fill colour was 32 scalar
// loads each time): one over the sizes of the map and of the source (texel positions to
// texture coordinates), the fill as a packed word (16-bit samples: the value), the index of a
// row's last group.
struct Inverse {
    map: vec2<f32>,
    src: vec2<f32>,
    fill: u32,
    last_group: u32,
    // A dual frame's first strip of the back lens's half (its exposure gains).
    back_layer: u32,
}

// The dispatch's `Inverse`.
fn inverse() -> Inverse {
    return Inverse(
        1.0 / vec2<f32>(textureDimensions(map_tex)),
        1.0 / vec2<f32>(textureDimensions(src_strips)),
        select(fill8(), u32(floor(params.fill.x + 0.5)), BPP == 2u),
        (params.dst.x + 3u) / 4u - 1u,
        (params.dst.z + params.dst.w - 1u) / params.dst.w,
    );
}

// The texel and weight words of group `id`'s four pixels, from the map.
struct Group {
    texel: vec4<u32>,
    weight: vec4<u32>,
}

// `layer`: the first row of the map's layer (0, or 2 params.dst.y for a dual frame's second).
fn map_group(id: vec2<u32>, layer: u32, inv: Inverse) -> Group {
    // The centres of the group's two 2 x 2 blocks; gather order (0, 1), (1, 1), (1, 0), (0, 0).
    let y = f32(layer + 2u * id.y + 1u) * inv.map.y;
    let t = textureGather(0, map_tex, src_sampler, vec2<f32>(f32(4u * id.x + 1u) * inv.map.x, y));
    let w = textureGather(0, map_tex, src_sampler, vec2<f32>(f32(4u * id.x + 3u) * inv.map.x, y));
    return Group(t.wzxy, w.wzxy);
}

// Bicubic's sum from a pixel's map words (its footprint's gather coordinates c in the
// layer, and its fractions), the taps gathered 2 x 2 from the layer (a layer's margins and
// the texture's edges clamp them as texel loads would) and summed as `kernel_sample8` and
// `kernel_sample16` do.
fn cached_kernel(c: vec2<u32>, layer: u32, weight: u32, inv: Inverse) -> vec4<f32> {
    let low = (1u << WIDE_BITS) - 1u;
    let t = taps_at(vec2<i32>(0), vec2<u32>(weight & low, (weight >> WIDE_BITS) & low));
    let first = vec2<f32>(c) - vec2<f32>(f32(wide_reach()));
    var v = vec4<f32>(0.0);
    for (var by = 0; by < t.n; by += 2) {
        for (var bx = 0; bx < t.n; bx += 2) {
            // Gather order: (0, 1), (1, 1), (1, 0), (0, 0).
            let g = textureGather(0, src_strips, src_sampler, (first + vec2<f32>(f32(bx), f32(by))) * inv.src, layer);
            if BPP == 2u {
                v += block_sum(t, bx, by, vec4<f32>(f32(g.w), 0.0, 0.0, 0.0), vec4<f32>(f32(g.z), 0.0, 0.0, 0.0), vec4<f32>(f32(g.x), 0.0, 0.0, 0.0), vec4<f32>(f32(g.y), 0.0, 0.0, 0.0));
            } else {
                v += block_sum(t, bx, by, vec4<f32>(unpack8(g.w)), vec4<f32>(unpack8(g.z)), vec4<f32>(unpack8(g.x)), vec4<f32>(unpack8(g.y)));
            }
        }
    }
    return v;
}

// The packed 8-bit value of a pixel from its map words: the same texels and weights as
// `tex_sample8` at the pixel's source position, or the fill (16-bit samples: `sample16`'s
// value, rounded).
fn cached_value(texel: u32, weight: u32, inv: Inverse) -> u32 {
    let inside = texel != NO_SOURCE;
    let c = select(vec2<u32>(1u), vec2<u32>(texel & 0x1ffu, texel >> 16u), inside);
    let layer = select(0u, (texel >> 9u) & 0x7fu, inside);
    var v: u32;
    if BICUBIC {
        let k = cached_kernel(c, layer, weight, inv);
        if BPP == 2u {
            v = u32(floor(clamp(k.x, 0.0, params.peak.x) + 0.5));
        } else {
            v = pack8(vec4<u32>(clamp(floor(k + vec4<f32>(0.5)), vec4<f32>(0.0), vec4<f32>(255.0))));
        }
    } else if INTERP == INTERP_NEAREST {
        v = textureLoad(src_strips, vec2<i32>(c) - vec2<i32>(1), layer, 0).x;
    } else if BPP == 2u {
        let t = vec4<f32>(textureGather(0, src_strips, src_sampler, vec2<f32>(c) * inv.src, layer));
        let m = lerp16(vec4<f32>(t.w), vec4<f32>(t.z), vec4<f32>(t.x), vec4<f32>(t.y), vec2<u32>(weight & 0xffffu, weight >> 16u));
        v = u32(floor(m.x + 0.5));
    } else {
        // The footprint's centre, half a texel from any texel boundary (as in tex_sample8).
        let t = textureGather(0, src_strips, src_sampler, vec2<f32>(c) * inv.src, layer);
        v = mix8(t.w, t.z, t.x, t.y, vec2<u32>(weight & 0x1ffu, (weight >> 9u) & 0x1ffffu));
    }
    if GAIN {
        // (16-bit samples of a dual frame take the buffer route.)
        v = gained8(v, layer >= inv.back_layer);
    }
    return select(inv.fill, v, inside);
}

// The four pixels of group `id` (clamped to the row's last group), from the map's first layer.
fn cached_group(id: vec2<u32>, inv: Inverse) -> vec4<u32> {
    let m = map_group(vec2<u32>(min(id.x, inv.last_group), id.y), 0u, inv);
    return vec4<u32>(
        cached_value(m.texel.x, m.weight.x, inv),
        cached_value(m.texel.y, m.weight.y, inv),
        cached_value(m.texel.z, m.weight.z, inv),
        cached_value(m.texel.w, m.weight.w, inv),
    );
}

// A dual frame's group `id` in the seam pass: `plain`, the plain pass's values, blended with
// the second layer's where the pixel blends (only the first layer's weight words are fetched
// again, for the weight's low bits and the flag).
fn seam_group(id: vec2<u32>, plain: vec4<u32>, inv: Inverse) -> vec4<u32> {
    let g = vec2<u32>(min(id.x, inv.last_group), id.y);
    let first = textureGather(0, map_tex, src_sampler, vec2<f32>(f32(4u * g.x + 3u) * inv.map.x, f32(2u * g.y + 1u) * inv.map.y)).wzxy;
    let s = map_group(g, 2u * params.dst.y, inv);
    let k = ((first >> vec4<u32>(26u)) & vec4<u32>(31u)) | ((s.weight >> vec4<u32>(26u)) << vec4<u32>(5u));
    let b = vec4<u32>(
        cached_value(s.texel.x, s.weight.x, inv),
        cached_value(s.texel.y, s.weight.y, inv),
        cached_value(s.texel.z, s.weight.z, inv),
        cached_value(s.texel.w, s.weight.w, inv),
    );
    let mixed = vec4<u32>(blend8(plain.x, b.x, k.x), blend8(plain.y, b.y, k.y), blend8(plain.z, b.z, k.z), blend8(plain.w, b.w, k.w));
    return select(plain, mixed, (first >> vec4<u32>(31u)) == vec4<u32>(1u));
}

// Rows taken so far, one counter a band (band.w), cleared before each frame's dispatches.
@group(0) @binding(13) var<storage, read_write> rows_taken: array<atomic<u32>>;

// The sixteen pixels of block b (x from 16 b.x, row b.y of the plane, row r of the band; four
// groups, past the row's end they repeat its last group and land in the padding), written as
// BPP vec4 stores: 1 gray, 2 16-bit gray, 3 RGB, 4 RGBA. On lavapipe a store is a loop over
// the lanes, with one pass for all of a vector's words, so whole vec4s a pixel block cost half
// of what three scalar stores for four RGB pixels did. Rows of the output are whole blocks of
// sixteen pixels.
fn cached_block(b: vec2<u32>, r: u32, blocks: u32, inv: Inverse) {
    let q0 = cached_group(vec2<u32>(4u * b.x, b.y), inv);
    let q1 = cached_group(vec2<u32>(4u * b.x + 1u, b.y), inv);
    let q2 = cached_group(vec2<u32>(4u * b.x + 2u, b.y), inv);
    let q3 = cached_group(vec2<u32>(4u * b.x + 3u, b.y), inv);
    store_block((r * blocks + b.x) * BPP, q0, q1, q2, q3);
}

fn store_block(at: u32, q0: vec4<u32>, q1: vec4<u32>, q2: vec4<u32>, q3: vec4<u32>) {
    if BPP == 1u {
        dst_quads[at] = vec4<u32>(gray_word(q0), gray_word(q1), gray_word(q2), gray_word(q3));
    } else if BPP == 2u {
        let s = vec4<u32>(16u);
        dst_quads[at] = vec4<u32>(q0.xz | (q0.yw << s.xy), q1.xz | (q1.yw << s.xy));
        dst_quads[at + 1u] = vec4<u32>(q2.xz | (q2.yw << s.xy), q3.xz | (q3.yw << s.xy));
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

// Group j's four pixels of the block stored at `at`, as `cached_group` gave them (RGB without
// its alpha, which the output drops): the inverse of `store_block`.
fn stored_group(at: u32, j: u32) -> vec4<u32> {
    if BPP == 1u {
        return unpack8(dst_quads[at][j]);
    }
    if BPP == 2u {
        let w = dst_quads[at + j / 2u];
        let pair = select(w.xy, w.zw, j % 2u == 1u);
        return vec4<u32>(pair.x & 0xffffu, pair.x >> 16u, pair.y & 0xffffu, pair.y >> 16u);
    }
    if BPP == 3u {
        let w0 = dst_quads[at + (3u * j) / 4u][(3u * j) % 4u];
        let w1 = dst_quads[at + (3u * j + 1u) / 4u][(3u * j + 1u) % 4u];
        let w2 = dst_quads[at + (3u * j + 2u) / 4u][(3u * j + 2u) % 4u];
        return vec4<u32>(w0 & 0xffffffu, (w0 >> 24u) | ((w1 & 0xffffu) << 8u), (w1 >> 16u) | ((w2 & 255u) << 16u), w2 >> 8u);
    }
    return dst_quads[at + j];
}

// Each invocation takes whole rows of the band, one at a time, until none are left, so that a
// compute thread that is held up makes fewer rows instead of keeping the others waiting
// (lavapipe gives each of its threads an equal share of a dispatch's workgroups, and a
// dispatch ends when the last share does). Only the last row an invocation takes can leave a
// vector's lanes partly idle.
@compute @workgroup_size(64)
fn remap_cached(@builtin(workgroup_id) wg: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let blocks = (params.dst.x + 15u) / 16u;
    let inv = inverse();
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

// A dual frame's seam pass, after the plain one: the blocks of band band.w's list, the plain
// pass's values blended with the second layer's where they blend. (Invocations past the
// list's end store nothing: a block blended twice would be wrong.)
@compute @workgroup_size(64)
fn remap_cached_seam(@builtin(global_invocation_id) gid: vec3<u32>) {
    let blocks = (params.dst.x + 15u) / 16u;
    let k = band.w;
    let count = atomicLoad(&seam[seam_counts() + k]);
    let e = atomicLoad(&seam[seam_lists(blocks) + k * atomicLoad(&seam[2]) + min(gid.x, count - 1u)]);
    let b = vec2<u32>(e & 0xffffu, e >> 16u);
    let at = ((b.y - band.x) * blocks + b.x) * BPP;
    let inv = inverse();
    let q0 = seam_group(vec2<u32>(4u * b.x, b.y), stored_group(at, 0u), inv);
    let q1 = seam_group(vec2<u32>(4u * b.x + 1u, b.y), stored_group(at, 1u), inv);
    let q2 = seam_group(vec2<u32>(4u * b.x + 2u, b.y), stored_group(at, 2u), inv);
    let q3 = seam_group(vec2<u32>(4u * b.x + 3u, b.y), stored_group(at, 3u), inv);
    if gid.x < count {
        store_block(at, q0, q1, q2, q3);
    }
}
