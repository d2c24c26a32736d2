// ---- sampling (SPEC §4): pixel (i, j) is centred at (i + 0.5, j + 0.5); edges clamp ----

// Marks an output pixel with no source (no source position is this far out).
const OUTSIDE: f32 = -1e30;

// The whole chain for pixel `id` of the output plane: its source position in the plane's own
// coordinates, or OUTSIDE (no direction, beyond the lens's field, or outside the picture). A
// plane's samples sit on the frame's grid at `plane * xy + zw` (1 and 0 for full resolution;
// subsampled chroma by its siting): the chain runs in frame coordinates, and the source position
// goes back to the plane's before sampling.
fn plane_source(id: vec2<u32>) -> vec2<f32> {
    let p = (vec2<f32>(id) + vec2<f32>(0.5)) * params.plane.xy + params.plane.zw;
    let v = output_direction(p);
    let s = lens_position(rotate(v.xyz));
    let q = (s.xy - params.plane.zw) / params.plane.xy;
    if v.w == 0.0 || s.z > 1.0 || any(q < vec2<f32>(0.0)) || any(q > vec2<f32>(params.src.xy)) {
        return vec2<f32>(OUTSIDE);
    }
    return q;
}

// -- 8-bit samples: one arithmetic for every route --
//
// `footprint`, `mix8`, `pack8` and `unpack8` are in shaders/fixed_point.wgsl, which the host
// puts in front of this file.

// The fill colour as a packed word.
fn fill8() -> u32 {
    return pack8(vec4<u32>(params.fill));
}

fn clamp_texel(i: vec2<i32>) -> vec2<i32> {
    return clamp(i, vec2<i32>(0), vec2<i32>(params.src.xy) - vec2<i32>(1));
}

// The 8-bit value at plane position q (never OUTSIDE), on every 8-bit route: a packed word,
// or for an r8uint plane the sample in its low byte. One textureGather fetches the footprint: its
// coordinates are the footprint's centre, half a texel from any texel boundary, so the gather
// takes exactly those four texels, clamped at the edges like texel loads.
fn tex_sample8(q: vec2<f32>) -> u32 {
    if INTERP == INTERP_NEAREST {
        return textureLoad(src_tex, clamp_texel(vec2<i32>(floor(q))), 0).x;
    }
    let f = footprint(q);
    let uv = (vec2<f32>(f.texel) + vec2<f32>(1.0)) / vec2<f32>(params.src.xy);
    // Gather order: (0, 1), (1, 1), (1, 0), (0, 0).
    let t = textureGather(0, src_tex, src_sampler, uv);
    return mix8(t.w, t.z, t.x, t.y, f.weight);
}

// The packed 8-bit value of output pixel `id`: the chain, then the sample (or the fill).
fn remap8(id: vec2<u32>) -> u32 {
    let q = plane_source(id);
    let inside = q.x != OUTSIDE;
    return select(fill8(), tex_sample8(select(vec2<f32>(0.5), q, inside)), inside);
}

// -- 16-bit samples: f32 arithmetic (fixed point would need more than 32 bits) --

fn texel16(i: vec2<i32>) -> vec4<f32> {
    return vec4<f32>(textureLoad(src_tex, clamp_texel(i), 0));
}

fn sample16(q: vec2<f32>) -> vec4<f32> {
    if INTERP == INTERP_NEAREST {
        return texel16(vec2<i32>(floor(q)));
    }
    let r = q - vec2<f32>(0.5);
    let r0 = floor(r);
    let f = r - r0;
    let i = vec2<i32>(r0);
    let top = mix(texel16(i), texel16(i + vec2<i32>(1, 0)), f.x);
    let bottom = mix(texel16(i + vec2<i32>(0, 1)), texel16(i + vec2<i32>(1, 1)), f.x);
    return mix(top, bottom, f.y);
}
