// ---- output projections (geometry.md §9): output position (continuous pixels) -> view direction ----
//
// Each projection's function is in shaders/projections/NAME.wgsl, its f64 twin in
// src/model/view/NAME.rs. Each returns the direction (any length) in xyz and 1 in w, or w = 0
// where the projection has no direction. q is the position from the centre with y up.

fn longitude(p: vec2<f32>) -> f32 {
    return (p.x / params.view.x - 0.5) * params.view.z;
}

// A direction at angle t from the view's axis, towards q.
fn radial_direction(q: vec2<f32>, rho: f32, t: f32) -> vec4<f32> {
    var a = vec2<f32>(0.0);
    if rho > 0.0 {
        a = q / rho;
    }
    return vec4<f32>(sin(t) * a, cos(t), 1.0);
}

fn output_direction(p: vec2<f32>) -> vec4<f32> {
    let q = vec2<f32>(p.x - 0.5 * params.view.x, 0.5 * params.view.y - p.y);
    switch PROJECTION {
        case PROJECTION_PERSPECTIVE: { return perspective_direction(p); }
        case PROJECTION_CYLINDRICAL: { return cylindrical_direction(p); }
        case PROJECTION_STEREOGRAPHIC: { return stereographic_direction(q); }
        case PROJECTION_FISHEYE: { return fisheye_direction(q); }
        case PROJECTION_CUBEMAP: { return cubemap_direction(p); }
        case PROJECTION_EAC: { return eac_direction(p); }
        default: { return latlong_direction(p); } // PROJECTION_LATLONG
    }
}

// The view's rotation, view to camera (geometry.md §9: Ry(yaw) Rx(pitch) Rz(roll)).
fn rotate(d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(params.rot[0].xyz, d), dot(params.rot[1].xyz, d), dot(params.rot[2].xyz, d));
}
