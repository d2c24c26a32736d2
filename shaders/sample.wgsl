// ---- sampling (geometry.md §4): pixel (i, j) is centred at (i + 0.5, j + 0.5); edges clamp ----

// Marks an output pixel with no source (no source position is this far out).
const OUTSIDE: f32 = -1e30;

// The whole chain for pixel `id` of the output plane: its source position in the plane's own
// coordinates, or OUTSIDE (no direction, beyond the lens's field, or outside the picture). A
// plane's samples sit on the frame's grid at `plane * xy + zw` (1 and 0 for full resolution;
// subsampled chroma by its siting): the chain runs in frame coordinates, and the source position
// goes back to the plane's before sampling.
fn plane_source(id: vec2<u32>) -> vec2<f32> {
    return plane_source_at(vec2<f32>(id) + vec2<f32>(0.5));
}

// The chain for output plane position c (continuous, plane pixels). A picture larger than one
// texture is done in tiles: the output is the part of its plane from params.tile.zw, and the
// source texture holds the part of the source plane (params.src.zw) from params.tile.xy. Both
// are whole pixels, and the chain and the footprint run in the planes' coordinates, the source
// position moving into the texture's only to be sampled (tex_sample8, sample16): so a tile's
// samples are the untiled picture's, bit for bit.
fn plane_source_at(c: vec2<f32>) -> vec2<f32> {
    let v = camera_direction(c);
    let s = lens_position(v.xyz, false);
    let q = to_plane(s.xy);
    if v.w == 0.0 || s.z > 1.0 || any(q < vec2<f32>(0.0)) || any(q > vec2<f32>(params.src.zw)) {
        return vec2<f32>(OUTSIDE);
    }
    return q;
}

// The direction of output plane position c in the camera's frame (the front lens's for a dual
// frame), with w = 0 where the projection has none.
fn camera_direction(c: vec2<f32>) -> vec4<f32> {
    let p = (c + params.tile.zw) * params.plane.xy + params.plane.zw;
    let v = output_direction(p);
    return vec4<f32>(rotate(v.xyz), v.w);
}

// A lens's source position (frame coordinates) in the plane's.
fn to_plane(s: vec2<f32>) -> vec2<f32> {
    return (s - params.plane.zw) / params.plane.xy;
}

// ---- antialiasing (geometry.md §10): the kernel spread over the output pixel's footprint ----
//
// The footprint of output pixel `id` in the source is the parallelogram of the chain's
// Jacobian there, its columns the source steps of one output pixel right and down (by
// differences of the chain, forward, or backward where the next pixel has no source). Along
// each column of length s > 1 the kernel is widened to the footprint (as Heckbert's EWA widens
// it by max(1, s)): averaged over a segment of L = s - 1/s source pixels along the column
// (the footprint's box at large s, nothing at s = 1, growing smoothly from there), at the
// midpoints of n = max(2, ceil(L)) equal parts (up to AA_MAX), so no more than a source pixel
// apart. At s <= 1 that is the plain kernel itself, and just above 1 two samples a hair apart
// whose mean differs from the plain sample only to second order: the filter grows from the
// plain kernel continuously as the view starts to shrink, and only along the axis that
// shrinks. The f64 twin is `antialiased` in src/reference.rs.

const AA_MAX: f32 = 8.0;

struct Footprint2 {
    jx: vec2<f32>,
    jy: vec2<f32>,
    // Samples along each column.
    n: vec2<u32>,
    // The segment's length along each column, as a fraction of the column: L / |column|.
    span: vec2<f32>,
}

// The step of one lens's source position (the back lens's of a dual frame where `back`) from
// pixel `id` (source q) to its neighbour `step` away.
fn jacobian_step(id: vec2<u32>, q: vec2<f32>, step: vec2<f32>, back: bool) -> vec2<f32> {
    let c = vec2<f32>(id) + vec2<f32>(0.5);
    let ahead = lens_source_at(c + step, back);
    if ahead.x != OUTSIDE {
        return ahead - q;
    }
    let behind = lens_source_at(c - step, back);
    if behind.x != OUTSIDE {
        return q - behind;
    }
    return vec2<f32>(0.0);
}

fn aa_footprint(id: vec2<u32>, q: vec2<f32>, back: bool) -> Footprint2 {
    let jx = jacobian_step(id, q, vec2<f32>(1.0, 0.0), back);
    let jy = jacobian_step(id, q, vec2<f32>(0.0, 1.0), back);
    let len = vec2<f32>(length(jx), length(jy));
    // (A footprint within 1e-3 of a pixel is one: the chain's f32 differences are not exact.)
    let s = max(len - vec2<f32>(1e-3), vec2<f32>(1.0));
    let stretch = s - vec2<f32>(1.0) / s;
    let none = stretch <= vec2<f32>(1e-6);
    let n = select(vec2<u32>(clamp(ceil(stretch - vec2<f32>(1e-3)), vec2<f32>(2.0), vec2<f32>(AA_MAX))), vec2<u32>(1u), none);
    let span = select(stretch / max(len, vec2<f32>(1.0)), vec2<f32>(0.0), none);
    return Footprint2(jx, jy, n, span);
}

// Sub-sample (i, j) of the footprint's n_x x n_y grid.
fn aa_position(q: vec2<f32>, f: Footprint2, i: u32, j: u32) -> vec2<f32> {
    let t = ((vec2<f32>(f32(i), f32(j)) + vec2<f32>(0.5)) / vec2<f32>(f.n) - vec2<f32>(0.5)) * f.span;
    return q + f.jx * t.x + f.jy * t.y;
}

// -- 8-bit samples: one arithmetic for every route --
//
// `footprint`, `mix8`, `pack8` and `unpack8` are in shaders/fixed_point.wgsl, which the host
// puts in front of this file.

// The fill colour as a packed word.
fn fill8() -> u32 {
    return pack8(vec4<u32>(params.fill));
}

// Texel positions clamp to the texture's edges, and in a dual frame to the edges of the half of
// the lens being sampled (set_half), so that no kernel reads the other lens.
var<private> half_lo: vec2<i32>;
var<private> half_hi: vec2<i32>;

fn clamp_texel(i: vec2<i32>) -> vec2<i32> {
    if DUAL {
        return clamp(i, half_lo, half_hi);
    }
    return clamp(i, vec2<i32>(0), vec2<i32>(params.src.xy) - vec2<i32>(1));
}

fn texel8(i: vec2<i32>) -> u32 {
    return textureLoad(src_tex, clamp_texel(i), 0).x;
}

// The 8-bit value at source plane position q (never OUTSIDE), on every 8-bit route: a packed word,
// or for an r8uint plane the sample in its low byte. One textureGather fetches the footprint: its
// coordinates are the footprint's centre, half a texel from any texel boundary, so the gather
// takes exactly those four texels, clamped at the edges like texel loads.
fn tex_sample8(plane_q: vec2<f32>) -> u32 {
    let q = plane_q - params.tile.xy;
    if WIDE {
        let v = clamp(floor(kernel_sample8(q) + vec4<f32>(0.5)), vec4<f32>(0.0), vec4<f32>(255.0));
        return pack8(vec4<u32>(v));
    }
    if INTERP == INTERP_NEAREST {
        return textureLoad(src_tex, clamp_texel(vec2<i32>(floor(q))), 0).x;
    }
    let f = footprint(q);
    if DUAL {
        // A gather would clamp at the texture's edges, not the half's.
        let t = f.texel;
        return mix8(texel8(t), texel8(t + vec2<i32>(1, 0)), texel8(t + vec2<i32>(0, 1)), texel8(t + vec2<i32>(1, 1)), f.weight);
    }
    let uv = (vec2<f32>(f.texel) + vec2<f32>(1.0)) / vec2<f32>(params.src.xy);
    // Gather order: (0, 1), (1, 1), (1, 0), (0, 0).
    let t = textureGather(0, src_tex, src_sampler, uv);
    return mix8(t.w, t.z, t.x, t.y, f.weight);
}

// The packed 8-bit value of output pixel `id`: the chain, then the sample (or the fill).
fn remap8(id: vec2<u32>) -> u32 {
    if DUAL {
        return dual_remap8(id);
    }
    let q = plane_source(id);
    let inside = q.x != OUTSIDE;
    if AA {
        if inside {
            return aa_sample8(id, q, false);
        }
    }
    return select(fill8(), tex_sample8(select(vec2<f32>(0.5), q, inside)), inside);
}

// The 8-bit value of pixel `id` (source q; of a dual frame's back lens where `back`) averaged
// over its footprint (each sub-sample rounded as the plain sample is, the mean rounded once
// more).
fn aa_sample8(id: vec2<u32>, q: vec2<f32>, back: bool) -> u32 {
    let f = aa_footprint(id, q, back);
    if all(f.n == vec2<u32>(1u)) {
        return tex_sample8(q);
    }
    var acc = vec4<f32>(0.0);
    for (var j = 0u; j < f.n.y; j++) {
        for (var i = 0u; i < f.n.x; i++) {
            acc += vec4<f32>(unpack8(tex_sample8(aa_position(q, f, i, j))));
        }
    }
    return pack8(vec4<u32>(floor(acc / f32(f.n.x * f.n.y) + vec4<f32>(0.5))));
}

// The 16-bit value of output pixel `id`, rounded: the chain, then the sample (antialiased where
// asked), or the fill.
fn remap16(id: vec2<u32>) -> vec4<u32> {
    if DUAL {
        return dual_remap16(id);
    }
    let q = plane_source(id);
    var v = params.fill;
    if q.x != OUTSIDE {
        if AA {
            v = aa_sample16(id, q, false);
        } else {
            v = sample16(q);
        }
    }
    return vec4<u32>(floor(v + vec4<f32>(0.5)));
}

// The 16-bit value (f32, before rounding) of pixel `id` averaged over its footprint.
fn aa_sample16(id: vec2<u32>, q: vec2<f32>, back: bool) -> vec4<f32> {
    let f = aa_footprint(id, q, back);
    if all(f.n == vec2<u32>(1u)) {
        return sample16(q);
    }
    var acc = vec4<f32>(0.0);
    for (var j = 0u; j < f.n.y; j++) {
        for (var i = 0u; i < f.n.x; i++) {
            acc += floor(sample16(aa_position(q, f, i, j)) + vec4<f32>(0.5));
        }
    }
    return acc / f32(f.n.x * f.n.y);
}

// -- 16-bit samples: f32 arithmetic (fixed point would need more than 32 bits) --

fn texel16(i: vec2<i32>) -> vec4<f32> {
    return vec4<f32>(textureLoad(src_tex, clamp_texel(i), 0));
}

fn sample16(plane_q: vec2<f32>) -> vec4<f32> {
    let q = plane_q - params.tile.xy;
    if WIDE {
        return clamp(kernel_sample16(q), vec4<f32>(0.0), vec4<f32>(params.peak.x));
    }
    if INTERP == INTERP_NEAREST {
        return texel16(vec2<i32>(floor(q)));
    }
    let f = footprint16(q);
    let i = f.texel;
    return lerp16(texel16(i), texel16(i + vec2<i32>(1, 0)), texel16(i + vec2<i32>(0, 1)), texel16(i + vec2<i32>(1, 1)), f.weight);
}

// -- wide kernels (geometry.md §10): bicubic and Lanczos-3, separable, in f32 on every sample depth --
//
// The taps are the 4 (6) texels whose centres surround q, clamped at the edges; each axis's
// weights are normalised to sum 1 (Keys' cubic sums to 1 already). The f64 twin is
// `View::sample` in src/raster.rs with `Interp::weight` in src/lib.rs.

// The weights of one axis's taps at fraction f of the position past its texel, normalised, the
// first four in `a` and Lanczos-3's last two in `b`: bicubic's taps lie at distances f + 1, f,
// 1 - f, 2 - f, Lanczos-3's at f + 2, f + 1, f, 1 - f, 2 - f, 3 - f.
// Each axis's weights are worked out at once, without a loop over the taps: Lanczos-3 from two
// sines and a cosine instead of twelve (on lavapipe 1.5x faster; bicubic as before).
struct AxisWeights {
    a: vec4<f32>,
    b: vec2<f32>,
}

fn axis_weights(f: f32) -> AxisWeights {
    if INTERP == INTERP_LANCZOS3 {
        return lanczos3_weights(f);
    }
    // Keys cubic convolution, a = -0.5 (Catmull-Rom): one polynomial for the inner taps
    // (|t| <= 1), the other for the outer ones (1 <= |t| <= 2; both are 0 at 1).
    let a = -0.5;
    let i = vec2<f32>(f, 1.0 - f);
    let o = vec2<f32>(1.0 + f, 2.0 - f);
    let inner = ((a + 2.0) * i - (a + 3.0)) * i * i + 1.0;
    let outer = ((a * o - 5.0 * a) * o + 8.0 * a) * o - 4.0 * a;
    let w = vec4<f32>(outer.x, inner, outer.y);
    return AxisWeights(w / (((w.x + w.y) + w.z) + w.w), vec2<f32>(0.0));
}

// sinc(t) sinc(t / 3) at the six taps t = f + 2 - k (k = 0 .. 5), from one sine and cosine of
// pi f and of pi f / 3: sin(pi t) = (-1)^k sin(pi f) and sin(pi t / 3) by the angle's sum.
fn lanczos3_weights(f: f32) -> AxisWeights {
    let s1 = sin(PI * f);
    let s3 = sin(PI * f / 3.0);
    let c3 = cos(PI * f / 3.0);
    // cos and sin of pi (2 - k) / 3, k = 0 .. 5.
    let h = 0.866025403784439;
    let ca = vec4<f32>(-0.5, 0.5, 1.0, 0.5);
    let sa = vec4<f32>(h, h, 0.0, -h);
    let cb = vec2<f32>(-0.5, -1.0);
    let sb = vec2<f32>(-h, 0.0);
    let ta = vec4<f32>(f + 2.0, f + 1.0, f, f - 1.0);
    let tb = vec2<f32>(f - 2.0, f - 3.0);
    let sign_a = vec4<f32>(1.0, -1.0, 1.0, -1.0);
    let sign_b = vec2<f32>(1.0, -1.0);
    let na = 3.0 * sign_a * s1 * (s3 * ca + c3 * sa);
    let nb = 3.0 * sign_b * s1 * (s3 * cb + c3 * sb);
    let da = PI * PI * ta * ta;
    let db = PI * PI * tb * tb;
    // At t = 0 the weight is 1 (f = 0: the other taps' sines are 0).
    let wa = select(na / da, vec4<f32>(0.0, 0.0, 1.0, 0.0), vec4<bool>(f < 1e-6));
    let wb = select(nb / db, vec2<f32>(0.0), vec2<bool>(f < 1e-6));
    let sum = (wa.x + wa.y) + (wa.z + wa.w) + (wb.x + wb.y);
    return AxisWeights(wa / sum, wb / sum);
}

fn axis_weight(w: AxisWeights, k: i32) -> f32 {
    if k < 4 {
        return w.a[k];
    }
    return w.b[k - 4];
}

// The taps of position q: the first texel, their count a side and each axis's weights.
struct Taps {
    first: vec2<i32>,
    n: i32,
    wx: AxisWeights,
    wy: AxisWeights,
}

// Taps a side of the wide kernel, and how many of them lie left of (above) the texel whose
// centre is at or before the position.
fn wide_taps() -> i32 {
    return select(4, 6, INTERP == INTERP_LANCZOS3);
}

fn wide_reach() -> i32 {
    return wide_taps() / 2 - 1;
}

// Bits of a wide kernel's fractions each way: the cached route's weight words keep both and a
// dual frame's six bits of blend.
const WIDE_BITS: u32 = 13u;

// A wide kernel's taps at position q: its footprint's top-left texel, as bilinear's, and the
// fractions in steps of 2^-WIDE_BITS (`footprint_bits`) on every route, so that the cached
// route's map, which keeps them as a word (x | y << WIDE_BITS), gives the same weights (at most
// 2^-14 px from the f32 position, which at 4096 px carries 2^-12 of rounding itself).
fn taps(q: vec2<f32>) -> Taps {
    let f = footprint_bits(q, WIDE_BITS);
    return taps_at(f.texel, f.weight);
}

// The taps around texel `texel` (at or before the position) at fractions `weight` (steps of
// 2^-WIDE_BITS).
fn taps_at(texel: vec2<i32>, weight: vec2<u32>) -> Taps {
    let f = vec2<f32>(weight) * (1.0 / f32(1u << WIDE_BITS));
    return Taps(texel - vec2<i32>(wide_reach()), wide_taps(), axis_weights(f.x), axis_weights(f.y));
}

// Block (bx, by) of the taps (its top-left tap's place among them), its texels t00 (top left),
// t10, t01 and t11 (bottom right), weighted: its part of the kernel's sum. Every route and
// sample depth sums a kernel's blocks in this order (rows of the block by x, then the rows by
// y), so that they give the same samples, bit for bit.
fn block_sum(t: Taps, bx: i32, by: i32, t00: vec4<f32>, t10: vec4<f32>, t01: vec4<f32>, t11: vec4<f32>) -> vec4<f32> {
    let wx = vec2<f32>(axis_weight(t.wx, bx), axis_weight(t.wx, bx + 1));
    let top = wx.x * t00 + wx.y * t10;
    let bottom = wx.x * t01 + wx.y * t11;
    return axis_weight(t.wy, by) * top + axis_weight(t.wy, by + 1) * bottom;
}

// 8-bit samples (packed RGBA words, or an 8-bit plane's sample in x): the taps fetched 2 x 2 at
// a time with textureGather (one fetch for four texels: what a CPU adapter pays for), its
// coordinates the block's centre, clamped at the edges like texel loads.
fn kernel_sample8(q: vec2<f32>) -> vec4<f32> {
    let t = taps(q);
    let inv = 1.0 / vec2<f32>(params.src.xy);
    var v = vec4<f32>(0.0);
    for (var by = 0; by < t.n; by += 2) {
        for (var bx = 0; bx < t.n; bx += 2) {
            let i = t.first + vec2<i32>(bx, by);
            if DUAL {
                // Texel by texel, clamped to the lens's half (a gather clamps at the texture's edges).
                let t00 = vec4<f32>(unpack8(texel8(i)));
                let t10 = vec4<f32>(unpack8(texel8(i + vec2<i32>(1, 0))));
                let t01 = vec4<f32>(unpack8(texel8(i + vec2<i32>(0, 1))));
                let t11 = vec4<f32>(unpack8(texel8(i + vec2<i32>(1, 1))));
                v += block_sum(t, bx, by, t00, t10, t01, t11);
            } else {
                // Gather order: (0, 1), (1, 1), (1, 0), (0, 0).
                let g = textureGather(0, src_tex, src_sampler, (vec2<f32>(i) + vec2<f32>(1.0)) * inv);
                v += block_sum(t, bx, by, vec4<f32>(unpack8(g.w)), vec4<f32>(unpack8(g.z)), vec4<f32>(unpack8(g.x)), vec4<f32>(unpack8(g.y)));
            }
        }
    }
    return v;
}

// 16-bit RGBA samples (or a 16-bit plane's in x), texel by texel.
fn kernel_sample16(q: vec2<f32>) -> vec4<f32> {
    let t = taps(q);
    var v = vec4<f32>(0.0);
    for (var by = 0; by < t.n; by += 2) {
        for (var bx = 0; bx < t.n; bx += 2) {
            let i = t.first + vec2<i32>(bx, by);
            v += block_sum(t, bx, by, texel16(i), texel16(i + vec2<i32>(1, 0)), texel16(i + vec2<i32>(0, 1)), texel16(i + vec2<i32>(1, 1)));
        }
    }
    return v;
}

// ---- dual fisheye (geometry.md §11): two lenses back to back, blended across the seam ----
//
// The front lens is the left half of the frame, the back lens the right half, seeing direction
// (x, y, z) as back_rot · (-x, y, -z) (the host writes the rows of its turn's transpose). Where
// both see a direction, the front lens's weight falls from 1 to 0 across the seam by a
// smoothstep of half the difference of the two polar angles over the blend's width
// (params.dual.x; 0: a hard seam); where one sees it, that one alone. Each lens's sample is
// its plain sample (rounded as one lens's is), the blend rounded once more. The weight is
// taken in steps of 1/BLEND_ONE and the blend is integer arithmetic, exact, so that every
// route (the cached one keeps the steps in its map) gives the same bytes. The f64 twin is
// `Mapping::dual_source` in src/geometry.rs and the dual branch of src/reference.rs.

struct DualSource {
    front: vec2<f32>,
    back: vec2<f32>,
    // The front lens's weight in steps of 1 / BLEND_ONE.
    k: u32,
}

// Steps of the blend's weight (keep in sync with `BLEND_STEPS` in src/geometry.rs).
const BLEND_ONE: u32 = 2048u;

// a k + b (BLEND_ONE - k) over BLEND_ONE, rounded (halves up), for 8-bit packed words.
fn blend8(a: u32, b: u32, k: u32) -> u32 {
    return pack8(blend(unpack8(a), unpack8(b), k));
}

// The same for samples of up to 16 bits (65535 BLEND_ONE + BLEND_ONE / 2 < 2^32).
fn blend(a: vec4<u32>, b: vec4<u32>, k: u32) -> vec4<u32> {
    return (a * k + b * (BLEND_ONE - k) + vec4<u32>(BLEND_ONE / 2u)) / BLEND_ONE;
}

fn back_direction(d: vec3<f32>) -> vec3<f32> {
    let f = vec3<f32>(-d.x, d.y, -d.z);
    return vec3<f32>(dot(params.back_rot[0].xyz, f), dot(params.back_rot[1].xyz, f), dot(params.back_rot[2].xyz, f));
}

// The line between the halves, in plane coordinates (the back lens's first column is its
// ceiling).
fn plane_split() -> f32 {
    return (params.dual.y - params.plane.z) / params.plane.x;
}

// Whether lens position q (plane coordinates) lies in the half of its lens (the back one
// where `back`).
fn in_half(q: vec2<f32>, back: bool) -> bool {
    let split = plane_split();
    let size = vec2<f32>(params.src.zw);
    if back {
        return q.x >= split && q.y >= 0.0 && all(q <= size);
    }
    return all(q >= vec2<f32>(0.0)) && q.x <= split && q.y <= size.y;
}

// The chain of one lens (the back lens of a dual frame where `back`) for output plane position
// c: its source position in the plane, inside its half, or OUTSIDE. For one lens, the chain.
fn lens_source_at(c: vec2<f32>, back: bool) -> vec2<f32> {
    if !DUAL {
        return plane_source_at(c);
    }
    let v = camera_direction(c);
    var d = v.xyz;
    if back {
        d = back_direction(d);
    }
    let s = lens_position(d, back);
    let q = to_plane(s.xy);
    return select(vec2<f32>(OUTSIDE), q, v.w != 0.0 && s.z <= 1.0 && in_half(q, back));
}

fn dual_source(id: vec2<u32>) -> DualSource {
    let v = camera_direction(vec2<f32>(id) + vec2<f32>(0.5));
    let d = v.xyz;
    let db = back_direction(d);
    // Both chains for every pixel: branching to skip one costs more on a CPU adapter than it
    // saves (benches/NOTES.md, step 47).
    let sf = lens_position(d, false);
    let sb = lens_position(db, true);
    let qf = to_plane(sf.xy);
    let qb = to_plane(sb.xy);
    let seen = v.w != 0.0;
    var fv = seen && sf.z <= 1.0 && in_half(qf, false);
    var bv = seen && sb.z <= 1.0 && in_half(qb, true);
    let s = 0.5 * (atan2(length(db.xy), db.z) - atan2(length(d.xy), d.z));
    var w = select(0.0, 1.0, s >= 0.0);
    if params.dual.x > 0.0 {
        w = smoothstep(-0.5 * params.dual.x, 0.5 * params.dual.x, s);
    }
    // A stereo pair (Eyes in src/geometry.rs): each lens makes its own half of the output.
    if params.dual.z > 0.0 {
        let p = (vec2<f32>(id) + vec2<f32>(0.5) + params.tile.zw) * params.plane.xy + params.plane.zw;
        let front_side = (p.x < params.dual.z) == (params.dual.w > 0.5);
        fv = fv && front_side;
        bv = bv && !front_side;
        w = select(0.0, 1.0, front_side);
    }
    w = select(w, 0.0, !fv);
    w = select(w, 1.0, !bv);
    let k = u32(round(w * f32(BLEND_ONE)));
    return DualSource(select(vec2<f32>(OUTSIDE), qf, fv), select(vec2<f32>(OUTSIDE), qb, bv), k);
}

// Clamps the texels that follow to one lens's half (texture coordinates: the tile's shift).
// The back lens's first column of the plane is params.dst.z (the host's
// `Back::first_column`).
fn set_half(back: bool) {
    let first_back = i32(params.dst.z);
    let top = vec2<i32>(params.tile.xy);
    let lo = select(vec2<i32>(0, 0), vec2<i32>(first_back, 0), back) - top;
    let hi = select(vec2<i32>(first_back - 1, i32(params.src.w) - 1), vec2<i32>(params.src.zw) - vec2<i32>(1), back) - top;
    half_lo = max(lo, vec2<i32>(0));
    half_hi = min(hi, vec2<i32>(params.src.xy) - vec2<i32>(1));
}

// A sample of lens `back` with its exposure gains (GAIN): moved away from the plane's fill by
// its factor a channel, rounded (halves up) and clamped (`gained` in src/geometry.rs).
fn gained(v: vec4<u32>, back: bool) -> vec4<u32> {
    let g = select(params.gain[0], params.gain[1], back);
    let x = params.fill + (vec4<f32>(v) - params.fill) * g;
    return vec4<u32>(clamp(floor(x + vec4<f32>(0.5)), vec4<f32>(0.0), vec4<f32>(params.peak.x)));
}

fn gained8(v: u32, back: bool) -> u32 {
    return pack8(gained(unpack8(v), back));
}

fn dual_remap8(id: vec2<u32>) -> u32 {
    let s = dual_source(id);
    if s.front.x == OUTSIDE && s.back.x == OUTSIDE {
        return fill8();
    }
    var a = 0u;
    var b = 0u;
    if s.front.x != OUTSIDE {
        set_half(false);
        if AA {
            a = aa_sample8(id, s.front, false);
        } else {
            a = tex_sample8(s.front);
        }
    }
    if s.back.x != OUTSIDE {
        set_half(true);
        if AA {
            b = aa_sample8(id, s.back, true);
        } else {
            b = tex_sample8(s.back);
        }
    }
    if GAIN {
        a = gained8(a, false);
        b = gained8(b, true);
    }
    return blend8(a, b, s.k);
}

fn dual_remap16(id: vec2<u32>) -> vec4<u32> {
    let s = dual_source(id);
    if s.front.x == OUTSIDE && s.back.x == OUTSIDE {
        return vec4<u32>(floor(params.fill + vec4<f32>(0.5)));
    }
    var a = vec4<u32>(0u);
    var b = vec4<u32>(0u);
    if s.front.x != OUTSIDE {
        set_half(false);
        if AA {
            a = vec4<u32>(floor(aa_sample16(id, s.front, false) + vec4<f32>(0.5)));
        } else {
            a = vec4<u32>(floor(sample16(s.front) + vec4<f32>(0.5)));
        }
    }
    if s.back.x != OUTSIDE {
        set_half(true);
        if AA {
            b = vec4<u32>(floor(aa_sample16(id, s.back, true) + vec4<f32>(0.5)));
        } else {
            b = vec4<u32>(floor(sample16(s.back) + vec4<f32>(0.5)));
        }
    }
    if GAIN {
        a = gained(a, false);
        b = gained(b, true);
    }
    return blend(a, b, s.k);
}
