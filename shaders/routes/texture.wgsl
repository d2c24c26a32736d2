// ---- the texture route: the source texture in, a storage texture out ----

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

// One 16-bit plane: four horizontal neighbours a rgba16uint texel (the sample in x of the
// r16uint source's texels).
@compute @workgroup_size(8, 8)
fn remap_plane16(@builtin(global_invocation_id) id: vec3<u32>) {
    let x0 = id.x * 4u;
    if x0 >= params.dst.x || id.y >= params.dst.y {
        return;
    }
    var v = vec4<u32>(0u);
    for (var k = 0u; k < 4u; k++) {
        if x0 + k < params.dst.x {
            v[k] = remap16(vec2<u32>(x0 + k, id.y)).x;
        }
    }
    textureStore(dst16, id.xy, v);
}

@compute @workgroup_size(8, 8)
fn remap_u16(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= params.dst.xy) {
        return;
    }
    textureStore(dst16, id.xy, remap16(id.xy));
}
