// The remap shader's shared declarations: the uniform block, the lens and projection codes,
// the pipeline constants, and the bindings every route uses. The host builds one module from
// shaders/fixed_point.wgsl, this file, projection.wgsl, lens.wgsl, sample.wgsl and the route
// files in shaders/routes/ (REMAP_WGSL in src/gpu/mod.rs), one entry point a route.
//
// The chain, per output pixel (geometry.md §3 and §7-§9, the paper's flow chart run target to source):
// output pixel -> view direction (projection.wgsl) -> the view's rotation -> camera direction
// -> lens model (lens.wgsl) -> source position -> sample (sample.wgsl). Lens models and
// output projections are plain functions selected by the LENS and PROJECTION pipeline
// constants (so that each pipeline has only its own: on a CPU adapter both sides of a branch on
// a uniform run); their parameters are in `Params`.

// Keep in sync with `GpuParams` in src/gpu/uniforms.rs (byte offsets on the left).
struct Params {
    lens: vec4<f32>,              //   0: ideal: cx, cy, radius (px), fov (rad) | KB: fx, fy, cx, cy |
                                  //      DS: fu, fv, pu, pv | OCam: centre column, row, c, d (positions in geometry.md §1 px)
    lens2: vec4<f32>,             //  16: ideal: radius scale k, theta_max | KB: skew, theta_max |
                                  //      DS: xi, alpha, w2, theta_max | OCam: e, theta_max, invpol terms
    coef: array<vec4<f32>, 4>,    //  32: KB: k1..k4 | OCam: invpol, ascending (16 terms at most)
    view: vec4<f32>,              //  96: output frame width, height, hfov (rad), vfov (rad)
    proj: vec4<f32>,              // 112: the projection's constants (see output_direction)
    rot: array<vec4<f32>, 3>,     // 128: rows of the view's rotation (view to camera)
    fill: vec4<f32>,              // 176: colour where there is no source, in sample levels
    src: vec4<u32>,               // 192: source texture width, height; the whole source plane's width, height
    dst: vec4<u32>,               // 208: output plane width, height, a dual frame's first column of the
                                  //      back lens's half (source plane), source strip width (cached route)
    plane: vec4<f32>,             // 224: plane to frame coordinates: frame = plane * xy + zw
    tile: vec4<f32>,              // 240: where the source texture (xy) and the output (zw) sit in their
                                  //      planes: both 0 but for a picture done in tiles
    back_lens: vec4<f32>,         // 256: a dual frame's back lens: as lens, lens2 and coef
    back_lens2: vec4<f32>,        // 272
    back_coef: array<vec4<f32>, 4>, // 288
    back_rot: array<vec4<f32>, 3>,  // 352: rows of the back lens's turn (its frame from back to back)
    dual: vec4<f32>,              // 400: the blend's width (rad), the split column (frame px); a stereo
                                  //      pair's output column between the eyes (frame px; 0: none), 1 where
                                  //      the front lens makes the left eye
    peak: vec4<f32>,              // 416: the largest sample value (255, 1023, 4095, 65535) in x
    gain: array<vec4<f32>, 2>,    // 432: a dual frame's exposure gains a channel, front then back lens
    centre: vec4<f32>,            // 464: a perspective view's principal point (frame px) in xy
}

const PI: f32 = 3.14159265358979;

// The codes INTERP_*, LENS_* and PROJECTION_* are generated from src/gpu/codes.rs (build.rs)
// into the module before this file.

// Pipeline constants: the sampler, the lens model, the output projection.
override INTERP: u32 = INTERP_BILINEAR;
override LENS: u32 = LENS_EQUIDISTANT;
override PROJECTION: u32 = PROJECTION_LATLONG;
// Antialiasing (sample.wgsl): the kernel spread over each output pixel's footprint.
override AA: bool = false;
// A dual-fisheye frame (geometry.md §11, sample.wgsl): two lenses, blended across the seam.
override DUAL: bool = false;
// A dual frame's exposure gains (`gained`, sample.wgsl).
override GAIN: bool = false;
// The wide kernels, bicubic and Lanczos-3 (from INTERP).
override WIDE: bool = INTERP == INTERP_BICUBIC || INTERP == INTERP_LANCZOS3;
// The host cuts away the branches these constants decide before the driver sees the shader
// (src/gpu/specialize.rs): an `if` on a constant, or on `!`, `&&` and `||` of constants, and a
// `switch` on one. Write such a test on its own (`if AA { if inside {...} }`, not `if AA &&
// inside`, whose short circuit becomes a variable the host cannot see through), or as an
// override like WIDE.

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
