// ---- output projection eac (geometry.md §9): the equi-angular cubemap; its f64 twin is src/model/view/eac.rs ----

// v360's eac (src/model/view/eac.rs, eac_direction): the faces' angle even across them, with its
// 2-pixel padding at the frame's sides and each row's top and bottom running on linearly.
fn eac_angle(t: f32) -> f32 {
    if t >= -0.5 && t < 0.5 {
        return tan(1.5707963267948966 * t);
    }
    return 2.0 * t;
}

fn eac_direction(p: vec2<f32>) -> vec4<f32> {
    let f = p / params.view.xy;
    let pad = vec2<f32>(2.0) / params.view.xy;
    var uf = 3.0 * (f.x - pad.x) / (1.0 - 2.0 * pad.x);
    var u_face = 0.0;
    if uf < 0.0 {
        uf -= 0.5;
    } else if uf >= 3.0 {
        u_face = 2.0;
        uf -= 2.5;
    } else {
        u_face = floor(uf);
        uf = uf - u_face - 0.5;
    }
    let v_face = clamp(floor(f.y * 2.0), 0.0, 1.0);
    let vf = eac_angle((f.y - pad.y - 0.5 * v_face) / (0.5 - 2.0 * pad.y) - 0.5);
    let u = eac_angle(uf);
    var d: vec3<f32>;
    switch u32(u_face + 3.0 * v_face) {
        case 0u: { d = vec3<f32>(-1.0, -vf, u); }
        case 1u: { d = vec3<f32>(u, -vf, 1.0); }
        case 2u: { d = vec3<f32>(1.0, -vf, -u); }
        case 3u: { d = vec3<f32>(-vf, -1.0, -u); }
        case 4u: { d = vec3<f32>(-vf, u, -1.0); }
        default: { d = vec3<f32>(-vf, 1.0, u); }
    }
    return vec4<f32>(d, 1.0);
}
