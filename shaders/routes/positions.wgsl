// ---- source positions: the chain alone, read back as floats ----
//
// For `defish map` (the remap as an STMap) and for cutting a picture of one lens larger than
// one texture into tiles: the source position of each output pixel, in the source plane's coordinates, or
// OUTSIDE where it has none. Two pixels an invocation, one vec4 of f32 bits (x0, y0, x1, y1);
// `band`: the band's first output row, its rows, a row's length in vec4s.
@compute @workgroup_size(8, 8)
fn source_positions(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= band.z || gid.y >= band.y {
        return;
    }
    let y = band.x + gid.y;
    let a = position(vec2<u32>(2u * gid.x, y));
    let b = position(vec2<u32>(min(2u * gid.x + 1u, params.dst.x - 1u), y));
    dst_quads[gid.y * band.z + gid.x] = bitcast<vec4<u32>>(vec4<f32>(a, b));
}

// Pixel id's source position; for a dual frame the lens whose weight is at least a half (the
// middle of the blend: a hard seam, one source a pixel, as an STMap holds).
fn position(id: vec2<u32>) -> vec2<f32> {
    if DUAL {
        let s = dual_source(id);
        return select(s.back, s.front, 2u * s.k >= BLEND_ONE);
    }
    return plane_source(id);
}
