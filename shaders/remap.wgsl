// Fisheye to latitude-longitude remap (SPEC §3, the paper's flow chart run target to source).
//
// One invocation per output pixel: output pixel -> unit direction (output projection) ->
// polar angle theta and azimuth phi -> normalised fisheye radius r (lens model) -> source
// position -> sample. Lens models and output projections are plain functions selected by the
// `lens` and `projection` codes in `Params`; adding one is a new function and a new case.

// Keep in sync with `GpuParams` in src/gpu/params.rs (byte offsets on the left).
struct Params {
    circle: vec4<f32>, //  0: cx, cy, radius (px), field of view (radians)
    view: vec4<f32>,   // 16: output width, output height, longitude span, latitude span
    fill: vec4<f32>,   // 32: colour outside the circle, in sample levels
    src: vec4<u32>,    // 48: source width, source height, interpolation, lens model
    dst: vec4<u32>,    // 64: output plane width, height, output projection, bytes a pixel (buffer path)
    plane: vec4<f32>,  // 80: plane to frame coordinates: frame = plane * xy + zw
}

const PI: f32 = 3.14159265358979;

const INTERP_NEAREST: u32 = 0u;
const INTERP_BILINEAR: u32 = 1u;
const LENS_EQUIDISTANT: u32 = 0u;
const PROJECTION_LATLONG: u32 = 0u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var src_tex: texture_2d<u32>;
@group(0) @binding(2) var dst8: texture_storage_2d<rgba8uint, write>;
@group(0) @binding(3) var dst16: texture_storage_2d<rgba16uint, write>;

// ---- output projections: output position (continuous pixels) -> unit direction ----

// Inverse of the paper's eq. 5 (SPEC §3): longitude 0 on the optical axis, negative to the left;
// colatitude 0 straight up.
fn latlong_direction(p: vec2<f32>) -> vec3<f32> {
    let lambda = (p.x / params.view.x - 0.5) * params.view.z;
    let colat = p.y / params.view.y * params.view.w;
    let s = sin(colat);
    return vec3<f32>(s * sin(lambda), cos(colat), s * cos(lambda));
}

fn output_direction(p: vec2<f32>) -> vec3<f32> {
    switch params.dst.z {
        default: { return latlong_direction(p); } // PROJECTION_LATLONG
    }
}

// ---- lens models: polar angle theta -> normalised fisheye radius (1 on the rim) ----

// Equidistant lens, eq. 3 inverted: r = 2 theta / alpha.
fn equidistant_radius(theta: f32) -> f32 {
    return 2.0 * theta / params.circle.w;
}

fn lens_radius(theta: f32) -> f32 {
    switch params.src.w {
        default: { return equidistant_radius(theta); } // LENS_EQUIDISTANT
    }
}

// Direction -> source position (xy) and normalised radius (z). theta = acos(d.z) is computed as
// atan2(|d.xy|, d.z), which keeps its digits near the optical axis where acos loses them in f32;
// cos phi and sin phi are d.x and d.y over sin theta = |d.xy| (eq. 2 inverted).
fn source_position(d: vec3<f32>) -> vec3<f32> {
    let sin_theta = length(d.xy);
    let theta = atan2(sin_theta, d.z);
    let r = lens_radius(theta);
    var cs = vec2<f32>(1.0, 0.0); // on the axis phi is arbitrary and r is 0
    if sin_theta > 0.0 {
        cs = d.xy / sin_theta;
    }
    let rr = params.circle.z * r;
    return vec3<f32>(params.circle.x + rr * cs.x, params.circle.y - rr * cs.y, r);
}

// ---- sampling (SPEC §4): pixel (i, j) is centred at (i + 0.5, j + 0.5); edges clamp ----

fn texel(i: vec2<i32>) -> vec4<f32> {
    let last = vec2<i32>(params.src.xy) - vec2<i32>(1);
    return vec4<f32>(textureLoad(src_tex, clamp(i, vec2<i32>(0), last), 0));
}

fn sample_nearest(p: vec2<f32>) -> vec4<f32> {
    return texel(vec2<i32>(floor(p)));
}

// The same arithmetic as buf_sample below (a function cannot take the texture or the buffer as
// a parameter, and a pipeline must bind every resource its entry point reaches): keep the two
// in step; the routes_agree test checks they give the same bytes.
fn sample_bilinear(p: vec2<f32>) -> vec4<f32> {
    let q = p - vec2<f32>(0.5);
    let q0 = floor(q);
    let f = q - q0;
    let i = vec2<i32>(q0);
    let top = mix(texel(i), texel(i + vec2<i32>(1, 0)), f.x);
    let bottom = mix(texel(i + vec2<i32>(0, 1)), texel(i + vec2<i32>(1, 1)), f.x);
    return mix(top, bottom, f.y);
}

// Marks an output pixel outside the image circle (no source position is this far out).
const OUTSIDE: f32 = -1e30;

// The whole chain for pixel `id` of the output plane: its source position in the plane's own
// coordinates, or OUTSIDE. A plane's samples sit on the frame's grid at `plane * xy + zw` (1 and
// 0 for full resolution; subsampled chroma by its siting): the chain runs in frame coordinates,
// and the source position goes back to the plane's before sampling.
fn plane_source(id: vec2<u32>) -> vec2<f32> {
    let p = (vec2<f32>(id) + vec2<f32>(0.5)) * params.plane.xy + params.plane.zw;
    let s = source_position(output_direction(p));
    if s.z > 1.0 {
        return vec2<f32>(OUTSIDE);
    }
    return (s.xy - params.plane.zw) / params.plane.xy;
}

// The texture path's value of output pixel `id`, in sample levels, rounded (halves up).
fn remap(id: vec2<u32>) -> vec4<u32> {
    let q = plane_source(id);
    var v = params.fill;
    if q.x != OUTSIDE {
        switch params.src.z {
            case INTERP_NEAREST: { v = sample_nearest(q); }
            default: { v = sample_bilinear(q); } // INTERP_BILINEAR
        }
    }
    return vec4<u32>(floor(v + vec4<f32>(0.5)));
}

@compute @workgroup_size(8, 8)
fn remap_u8(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= params.dst.xy) {
        return;
    }
    textureStore(dst8, id.xy, remap(id.xy));
}

@compute @workgroup_size(8, 8)
fn remap_u16(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= params.dst.xy) {
        return;
    }
    textureStore(dst16, id.xy, remap(id.xy));
}

// One 8-bit plane: four horizontal neighbours packed into one RGBA8 texel.
@compute @workgroup_size(8, 8)
fn remap_plane8(@builtin(global_invocation_id) id: vec3<u32>) {
    let x0 = id.x * 4u;
    if x0 >= params.dst.x || id.y >= params.dst.y {
        return;
    }
    var v = vec4<u32>(0u);
    for (var k = 0u; k < 4u; k++) {
        if x0 + k < params.dst.x {
            v[k] = remap(vec2<u32>(x0 + k, id.y)).x;
        }
    }
    textureStore(dst8, id.xy, v);
}

// ---- the buffer path: 8-bit samples packed in storage buffers ----
//
// On a CPU adapter (lavapipe) storage-buffer loads and stores are plain memory accesses, while
// textures go through the sampler and image-store paths; for 8-bit images that fit a
// storage-buffer binding the host uses this path. Source samples are packed as the host holds
// them, BPP bytes a pixel (1 gray, 3 RGB, 4 RGBA; a pipeline constant, so the branches on it
// fold away), rows back to back. Each invocation makes four neighbouring pixels of a row, which
// are BPP whole words of the output; output rows are padded to whole groups of four. The
// values are the same as the texture path's, bit for bit.

override BPP: u32 = 4u;

@group(0) @binding(4) var<storage, read> src_buf: array<u32>;
@group(0) @binding(5) var<storage, read_write> dst_buf: array<u32>;
// Cached source positions (plane coordinates) of every output pixel, row by row; OUTSIDE marks
// the fill.
@group(0) @binding(6) var<storage, read_write> map_buf: array<vec2<f32>>;

fn buf_texel(i: vec2<i32>) -> vec4<f32> {
    let last = vec2<i32>(params.src.xy) - vec2<i32>(1);
    let c = vec2<u32>(clamp(i, vec2<i32>(0), last));
    let b = (c.y * params.src.x + c.x) * BPP; // byte offset
    let sh = (b & 3u) * 8u;
    let w0 = src_buf[b >> 2u];
    if BPP == 1u {
        let g = f32((w0 >> sh) & 255u);
        return vec4<f32>(g, g, g, 255.0);
    }
    if BPP == 4u {
        return vec4<f32>(f32(w0 & 255u), f32((w0 >> 8u) & 255u), f32((w0 >> 16u) & 255u), f32(w0 >> 24u));
    }
    // RGB: the pixel may straddle two words (the buffer has a spare word at the end).
    let w1 = src_buf[(b >> 2u) + 1u];
    let v = (w0 >> sh) | select(0u, w1 << ((32u - sh) & 31u), sh != 0u);
    return vec4<f32>(f32(v & 255u), f32((v >> 8u) & 255u), f32((v >> 16u) & 255u), 255.0);
}

fn buf_sample(q: vec2<f32>) -> vec4<f32> {
    if params.src.z == INTERP_NEAREST {
        return buf_texel(vec2<i32>(floor(q)));
    }
    let r = q - vec2<f32>(0.5);
    let r0 = floor(r);
    let f = r - r0;
    let i = vec2<i32>(r0);
    let top = mix(buf_texel(i), buf_texel(i + vec2<i32>(1, 0)), f.x);
    let bottom = mix(buf_texel(i + vec2<i32>(0, 1)), buf_texel(i + vec2<i32>(1, 1)), f.x);
    return mix(top, bottom, f.y);
}

fn buf_value(q: vec2<f32>) -> vec4<u32> {
    var v = params.fill;
    if q.x != OUTSIDE {
        v = buf_sample(q);
    }
    return vec4<u32>(floor(v + vec4<f32>(0.5)));
}

fn pack4(v: vec4<u32>) -> u32 {
    return v.x | (v.y << 8u) | (v.z << 16u) | (v.w << 24u);
}

// Writes pixels 4 id.x .. 4 id.x + 3 of row id.y: BPP words.
fn store4(id: vec2<u32>, a: vec4<u32>, b: vec4<u32>, c: vec4<u32>, d: vec4<u32>) {
    let w = id.y * ((params.dst.x + 3u) / 4u) * BPP + id.x * BPP;
    if BPP == 1u {
        dst_buf[w] = a.x | (b.x << 8u) | (c.x << 16u) | (d.x << 24u);
    } else if BPP == 3u {
        dst_buf[w] = a.x | (a.y << 8u) | (a.z << 16u) | (b.x << 24u);
        dst_buf[w + 1u] = b.y | (b.z << 8u) | (c.x << 16u) | (c.y << 24u);
        dst_buf[w + 2u] = c.z | (d.x << 8u) | (d.y << 16u) | (d.z << 24u);
    } else {
        dst_buf[w] = pack4(a);
        dst_buf[w + 1u] = pack4(b);
        dst_buf[w + 2u] = pack4(c);
        dst_buf[w + 3u] = pack4(d);
    }
}

// The four pixels of an invocation; those past the row's end repeat its last pixel and land in
// the padding.
fn quad(id: vec2<u32>, k: u32) -> vec2<u32> {
    return vec2<u32>(min(id.x * 4u + k, params.dst.x - 1u), id.y);
}

@compute @workgroup_size(8, 8)
fn remap_buf(@builtin(global_invocation_id) gid: vec3<u32>) {
    let id = gid.xy;
    if id.x * 4u >= params.dst.x || id.y >= params.dst.y {
        return;
    }
    store4(
        id,
        buf_value(plane_source(quad(id, 0u))),
        buf_value(plane_source(quad(id, 1u))),
        buf_value(plane_source(quad(id, 2u))),
        buf_value(plane_source(quad(id, 3u))),
    );
}

// Fills the cache of source positions once for a stream.
@compute @workgroup_size(8, 8)
fn build_map(@builtin(global_invocation_id) gid: vec3<u32>) {
    let id = gid.xy;
    if id.x >= params.dst.x || id.y >= params.dst.y {
        return;
    }
    map_buf[id.y * params.dst.x + id.x] = plane_source(id);
}

fn cached(p: vec2<u32>) -> vec4<u32> {
    return buf_value(map_buf[p.y * params.dst.x + p.x]);
}

@compute @workgroup_size(8, 8)
fn remap_cached(@builtin(global_invocation_id) gid: vec3<u32>) {
    let id = gid.xy;
    if id.x * 4u >= params.dst.x || id.y >= params.dst.y {
        return;
    }
    store4(id, cached(quad(id, 0u)), cached(quad(id, 1u)), cached(quad(id, 2u)), cached(quad(id, 3u)));
}
