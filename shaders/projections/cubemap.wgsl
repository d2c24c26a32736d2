// ---- output projection cubemap (geometry.md §9): v360's cubemaps and V2's; its f64 twin is src/model/view/cubemap.rs ----

// A cube face's direction at its own u (right) and v (down) in [-1, 1]: faces 0-5 right,
// left, up, down, front, back, oriented as ffmpeg v360's (src/model/view/cubemap.rs, cube_face).
fn cube_face(face: u32, u: f32, v: f32) -> vec3<f32> {
    switch face {
        case 0u: { return vec3<f32>(1.0, -v, -u); }
        case 1u: { return vec3<f32>(-1.0, -v, u); }
        case 2u: { return vec3<f32>(u, 1.0, v); }
        case 3u: { return vec3<f32>(u, -1.0, -v); }
        case 4u: { return vec3<f32>(u, -v, 1.0); }
        default: { return vec3<f32>(-u, -v, -1.0); }
    }
}

// A cubemap of proj.x faces across and proj.y down, in v360's face order; with proj.z the
// up and down faces turned a half turn (Spherical Video V2's layout).
fn cubemap_direction(p: vec2<f32>) -> vec4<f32> {
    let faces = params.proj.xy;
    let e = params.view.xy / faces;
    let cell = clamp(floor(p / e), vec2<f32>(0.0), faces - vec2<f32>(1.0));
    var uv = 2.0 * (p - cell * e) / e - vec2<f32>(1.0);
    let face = u32(cell.x + faces.x * cell.y);
    if params.proj.z > 0.5 && (face == 2u || face == 3u) {
        uv = -uv;
    }
    return vec4<f32>(cube_face(face, uv.x, uv.y), 1.0);
}
