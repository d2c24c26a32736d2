// Fisheye remap (SPEC §3 and §7-§9, the paper's flow chart run target to source).
//
// One invocation per output pixel: output pixel -> view direction (output projection) -> the
// view's rotation -> camera direction -> lens model -> source position -> sample. Lens models
// and output projections are plain functions selected by the LENS and PROJECTION pipeline
// constants (so that each pipeline has only its own: on a CPU adapter both sides of a branch on
// a uniform run); their parameters are in `Params`. Adding a lens is a function here, a case in
// `lens_position`, and its uniforms in src/gpu/params.rs.

// Keep in sync with `GpuParams` in src/gpu/params.rs (byte offsets on the left).
struct Params {
    lens: vec4<f32>,              //   0: ideal: cx, cy, radius (px), fov (rad) | KB: fx, fy, cx, cy |
                                  //      DS: fu, fv, pu, pv | OCam: centre column, row, c, d (positions in SPEC px)
    lens2: vec4<f32>,             //  16: ideal: radius scale k, theta_max | KB: skew, theta_max |
                                  //      DS: xi, alpha, w2, theta_max | OCam: e, theta_max, invpol terms
    coef: array<vec4<f32>, 4>,    //  32: KB: k1..k4 | OCam: invpol, ascending (16 terms at most)
    view: vec4<f32>,              //  96: output frame width, height, hfov (rad), vfov (rad)
    proj: vec4<f32>,              // 112: the projection's constants (see output_direction)
    rot: array<vec4<f32>, 3>,     // 128: rows of the view's rotation (view to camera)
    fill: vec4<f32>,              // 176: colour where there is no source, in sample levels
    src: vec4<u32>,               // 192: source plane width, height
    dst: vec4<u32>,               // 208: output plane width, height, -, source strip width (cached route)
    plane: vec4<f32>,             // 224: plane to frame coordinates: frame = plane * xy + zw
}

const PI: f32 = 3.14159265358979;

const INTERP_NEAREST: u32 = 0u;
const INTERP_BILINEAR: u32 = 1u;

// Keep in sync with `lens_code` and `projection_code` in src/gpu/params.rs.
const LENS_EQUIDISTANT: u32 = 0u;
const LENS_EQUISOLID: u32 = 1u;
const LENS_STEREOGRAPHIC: u32 = 2u;
const LENS_ORTHOGRAPHIC: u32 = 3u;
const LENS_KANNALA_BRANDT: u32 = 4u;
const LENS_DOUBLE_SPHERE: u32 = 5u;
const LENS_OCAM: u32 = 6u;
const PROJECTION_LATLONG: u32 = 0u;
const PROJECTION_PERSPECTIVE: u32 = 1u;
const PROJECTION_CYLINDRICAL: u32 = 2u;
const PROJECTION_STEREOGRAPHIC: u32 = 3u;
const PROJECTION_FISHEYE: u32 = 4u;

// Pipeline constants: the sampler, the lens model, the output projection.
override INTERP: u32 = INTERP_BILINEAR;
override LENS: u32 = LENS_EQUIDISTANT;
override PROJECTION: u32 = PROJECTION_LATLONG;

@group(0) @binding(0) var<uniform> params: Params;
// The source. 8-bit RGBA as r32uint, one packed pixel (r | g << 8 | b << 16 | a << 24) a texel;
// one 8-bit plane as r8uint; 16-bit RGBA as rgba16uint.
@group(0) @binding(1) var src_tex: texture_2d<u32>;
// The cached route's source: the image in strips, one a layer (Strips in src/gpu/mod.rs).
@group(0) @binding(14) var src_strips: texture_2d_array<u32>;
@group(0) @binding(2) var dst8: texture_storage_2d<rgba8uint, write>;
@group(0) @binding(3) var dst16: texture_storage_2d<rgba16uint, write>;
// Non-filtering, clamp to edge: only for textureGather's choice of texels.
@group(0) @binding(7) var src_sampler: sampler;

// ---- output projections (SPEC §9): output position (continuous pixels) -> view direction ----
//
// Each returns the direction (any length) in xyz and 1 in w, or w = 0 where the projection
// has no direction. q is the position from the centre with y up.

fn longitude(p: vec2<f32>) -> f32 {
    return (p.x / params.view.x - 0.5) * params.view.z;
}

// SPEC §3 and §9: colatitude = p.y / H * vfov + (pi - vfov) / 2 (proj.y = vfov, proj.x the
// offset: 0 at 180°, which keeps the paper's arithmetic exactly).
fn latlong_direction(p: vec2<f32>) -> vec4<f32> {
    let lambda = longitude(p);
    let colat = p.y / params.view.y * params.proj.y + params.proj.x;
    let s = sin(colat);
    return vec4<f32>(s * sin(lambda), cos(colat), s * cos(lambda), 1.0);
}

// proj.x = 1 / f, f = (W/2) / tan(hfov/2).
fn perspective_direction(q: vec2<f32>) -> vec4<f32> {
    return vec4<f32>(q * params.proj.x, 1.0, 1.0);
}

// Height (0.5 - p.y / H) * proj.x: proj.x = 2 tan(vfov/2), or H hfov / W without --vfov.
fn cylindrical_direction(p: vec2<f32>) -> vec4<f32> {
    let lambda = longitude(p);
    return vec4<f32>(sin(lambda), (0.5 - p.y / params.view.y) * params.proj.x, cos(lambda), 1.0);
}

// A direction at angle t from the view's axis, towards q.
fn radial_direction(q: vec2<f32>, rho: f32, t: f32) -> vec4<f32> {
    var a = vec2<f32>(0.0);
    if rho > 0.0 {
        a = q / rho;
    }
    return vec4<f32>(sin(t) * a, cos(t), 1.0);
}

// t = 2 atan(rho / (2 fs)): proj.x = 1 / (2 fs), fs = (W/2) / (2 tan(hfov/4)).
fn stereographic_direction(q: vec2<f32>) -> vec4<f32> {
    let rho = length(q);
    return radial_direction(q, rho, 2.0 * atan(rho * params.proj.x));
}

// t = rho hfov / W (proj.x = hfov / W); nothing past rho = W/2.
fn fisheye_direction(q: vec2<f32>) -> vec4<f32> {
    let rho = length(q);
    var d = radial_direction(q, rho, rho * params.proj.x);
    d.w = select(1.0, 0.0, rho > 0.5 * params.view.x);
    return d;
}

fn output_direction(p: vec2<f32>) -> vec4<f32> {
    let q = vec2<f32>(p.x - 0.5 * params.view.x, 0.5 * params.view.y - p.y);
    switch PROJECTION {
        case PROJECTION_PERSPECTIVE: { return perspective_direction(q); }
        case PROJECTION_CYLINDRICAL: { return cylindrical_direction(p); }
        case PROJECTION_STEREOGRAPHIC: { return stereographic_direction(q); }
        case PROJECTION_FISHEYE: { return fisheye_direction(q); }
        default: { return latlong_direction(p); } // PROJECTION_LATLONG
    }
}

// The view's rotation, view to camera (SPEC §9: Ry(yaw) Rx(pitch) Rz(roll)).
fn rotate(d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(params.rot[0].xyz, d), dot(params.rot[1].xyz, d), dot(params.rot[2].xyz, d));
}

// ---- lens models (SPEC §7-§8): camera direction -> source position ----
//
// Each returns the source position (frame coordinates) in xy and, in z, a value above 1 where
// the lens has no image of the direction (for the ideal lenses the normalised radius itself).

// Polar angle theta = atan2(|d.xy|, d.z), which keeps its digits near the optical axis where
// acos loses them in f32 and works past 90°; cos phi and sin phi are d.x and d.y over |d.xy|
// (eq. 2 inverted).
fn ideal_position(d: vec3<f32>) -> vec3<f32> {
    let sin_theta = length(d.xy);
    let theta = atan2(sin_theta, d.z);
    var r: f32;
    switch LENS {
        case LENS_EQUISOLID: { r = sin(0.5 * theta) * params.lens2.x; }
        case LENS_STEREOGRAPHIC: { r = tan(0.5 * theta) * params.lens2.x; }
        case LENS_ORTHOGRAPHIC: { r = sin(theta) * params.lens2.x; }
        default: { r = 2.0 * theta / params.lens.w; } // LENS_EQUIDISTANT, eq. 3 inverted
    }
    var cs = vec2<f32>(1.0, 0.0); // on the axis phi is arbitrary and r is 0
    if sin_theta > 0.0 {
        cs = d.xy / sin_theta;
    }
    let rr = params.lens.z * r;
    // Orthographic folds back past 90°: nothing beyond theta_max.
    let beyond = select(r, 2.0, theta > params.lens2.y);
    return vec3<f32>(params.lens.x + rr * cs.x, params.lens.y - rr * cs.y, beyond);
}

// OpenCV fisheye / kalibr equidistant (Kannala-Brandt), in the y-down frame (x, -y, z).
fn kannala_brandt_position(d: vec3<f32>) -> vec3<f32> {
    let c = vec3<f32>(d.x, -d.y, d.z);
    let n = length(c.xy);
    let theta = atan2(n, c.z);
    let t2 = theta * theta;
    let k = params.coef[0];
    let td = theta * (1.0 + t2 * (k.x + t2 * (k.y + t2 * (k.z + t2 * k.w))));
    var a = vec2<f32>(0.0);
    if n > 0.0 {
        a = c.xy / n;
    }
    let xd = td * a;
    let uv = vec2<f32>(params.lens.x * xd.x + params.lens2.x * xd.y + params.lens.z, params.lens.y * xd.y + params.lens.w);
    return vec3<f32>(uv, select(0.0, 2.0, theta > params.lens2.y));
}

// kalibr ds: the double sphere model, defined where z > -w2 |P|.
fn double_sphere_position(d: vec3<f32>) -> vec3<f32> {
    let c = vec3<f32>(d.x, -d.y, d.z);
    let d1 = length(c);
    let xi = params.lens2.x;
    let alpha = params.lens2.y;
    let k = xi * d1 + c.z;
    let d2 = length(vec3<f32>(c.xy, k));
    let den = alpha * d2 + (1.0 - alpha) * k;
    let uv = params.lens.xy * c.xy / den + params.lens.zw;
    let theta = atan2(length(c.xy), c.z);
    let invalid = c.z <= -params.lens2.z * d1 || theta > params.lens2.w;
    return vec3<f32>(uv, select(0.0, 2.0, invalid));
}

// OCamCalib, in its frame (X, Y, Z) = (-y, x, -z): rho = invpol(atan(Z / |XY|)), then the
// affine terms (rows from c, d; columns from e).
fn ocam_position(d: vec3<f32>) -> vec3<f32> {
    let c = vec3<f32>(-d.y, d.x, -d.z);
    let n = length(c.xy);
    let t = atan2(c.z, n);
    let terms = u32(params.lens2.z);
    var rho = 0.0;
    for (var i = terms; i > 0u; i--) {
        rho = rho * t + params.coef[(i - 1u) / 4u][(i - 1u) % 4u];
    }
    var xy = vec2<f32>(0.0);
    if n > 0.0 {
        xy = c.xy * (rho / n);
    }
    let row = params.lens.z * xy.x + params.lens.w * xy.y + params.lens.y;
    let col = params.lens2.x * xy.x + xy.y + params.lens.x;
    let theta = atan2(n, d.z);
    return vec3<f32>(col, row, select(0.0, 2.0, theta > params.lens2.y));
}

fn lens_position(d: vec3<f32>) -> vec3<f32> {
    switch LENS {
        case LENS_KANNALA_BRANDT: { return kannala_brandt_position(d); }
        case LENS_DOUBLE_SPHERE: { return double_sphere_position(d); }
        case LENS_OCAM: { return ocam_position(d); }
        default: { return ideal_position(d); } // the ideal lenses
    }
}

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

@compute @workgroup_size(8, 8)
fn remap_u8(@builtin(global_invocation_id) id: vec3<u32>) {
    // Invocations past the edge make the edge pixel again (no early return: on lavapipe that
    // leaves the rest under a partial execution mask, 1.5x the time with this mix8).
    let p = min(id.xy, params.dst.xy - vec2<u32>(1u));
    textureStore(dst8, p, unpack8(remap8(p)));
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
            v[k] = remap8(vec2<u32>(x0 + k, id.y)) & 255u;
        }
    }
    textureStore(dst8, id.xy, v);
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

@compute @workgroup_size(8, 8)
fn remap_u16(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= params.dst.xy) {
        return;
    }
    let q = plane_source(id.xy);
    var v = params.fill;
    if q.x != OUTSIDE {
        v = sample16(q);
    }
    textureStore(dst16, id.xy, vec4<u32>(floor(v + vec4<f32>(0.5))));
}

// ---- the buffer route: a texture in, a storage buffer out ----
//
// On a CPU adapter (lavapipe) a textureGather is the cheapest way to fetch a footprint, while
// storage textures go through the image-store path and storage-buffer loads through a loop
// over the lanes; plain storage-buffer stores are cheap. So for 8-bit images the host uses
// this route (an output larger than one binding is made in bands): the source in an r32uint
// (RGBA, and RGB packed into words on upload) or r8uint texture, the output packed as the host
// holds it, BPP bytes a pixel (1 gray, 3 RGB, 4 RGBA; a pipeline constant, so the branches on it
// fold away).
// Each invocation makes four neighbouring pixels of a row, which are BPP whole words of the
// output; output rows are padded to whole groups of four. Out-of-range invocations are clamped
// onto the last group instead of returning early, so that no load runs under a partial
// execution mask (which costs on lavapipe); they write the same values again.

override BPP: u32 = 4u;

@group(0) @binding(5) var<storage, read_write> dst_buf: array<u32>;
// The band of output rows this dispatch makes: first row, rows. An output larger than one
// storage-buffer binding is made in bands, each bound to its own range of the buffer.
@group(0) @binding(10) var<uniform> band: vec4<u32>;

// Pixels packed as the host holds them: four RGB pixels in three words, four gray ones in one.
fn rgb_words(v: vec4<u32>) -> vec3<u32> {
    return vec3<u32>((v.x & 0xffffffu) | (v.y << 24u), ((v.y >> 8u) & 0xffffu) | (v.z << 16u), ((v.z >> 16u) & 255u) | (v.w << 8u));
}

fn gray_word(v: vec4<u32>) -> u32 {
    return pack8(v & vec4<u32>(255u));
}

// Writes pixels 4 id.x .. 4 id.x + 3 of row id.y (a row of the plane, in the band): BPP words.
fn store4(id: vec2<u32>, v: vec4<u32>) {
    let w = (id.y - band.x) * ((params.dst.x + 3u) / 4u) * BPP + id.x * BPP;
    if BPP == 1u {
        dst_buf[w] = gray_word(v);
    } else if BPP == 3u {
        let r = rgb_words(v);
        dst_buf[w] = r.x;
        dst_buf[w + 1u] = r.y;
        dst_buf[w + 2u] = r.z;
    } else {
        dst_buf[w] = v.x;
        dst_buf[w + 1u] = v.y;
        dst_buf[w + 2u] = v.z;
        dst_buf[w + 3u] = v.w;
    }
}

// The four pixels of an invocation; those past the row's end repeat its last pixel and land in
// the padding.
fn quad(id: vec2<u32>, k: u32) -> vec2<u32> {
    return vec2<u32>(min(id.x * 4u + k, params.dst.x - 1u), id.y);
}

// The group of four pixels (x from 4 g.x, row band.x + g.y) this invocation makes, clamped to
// the band.
fn clamp_group(g: vec2<u32>) -> vec2<u32> {
    return min(vec2<u32>(g.x, band.x + g.y), vec2<u32>((params.dst.x + 3u) / 4u - 1u, band.x + band.y - 1u));
}

@compute @workgroup_size(8, 8)
fn remap_buf(@builtin(global_invocation_id) gid: vec3<u32>) {
    let id = clamp_group(gid.xy);
    store4(id, vec4<u32>(remap8(quad(id, 0u)), remap8(quad(id, 1u)), remap8(quad(id, 2u)), remap8(quad(id, 3u))));
}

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
    let q = plane_source(id);
    if q.x == OUTSIDE {
        return vec2<u32>(NO_SOURCE, 0u);
    }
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
