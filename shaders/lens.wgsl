// ---- lens models (geometry.md §7-§8): camera direction -> source position ----
//
// Each returns the source position (frame coordinates) in xy and, in z, a value above 1 where
// the lens has no image of the direction (for the ideal lenses the normalised radius itself).
// `back` picks a dual frame's back lens's parameters (a constant at every call, so the choice
// folds away).

fn lens_a(back: bool) -> vec4<f32> {
    return select(params.lens, params.back_lens, back);
}

fn lens_b(back: bool) -> vec4<f32> {
    return select(params.lens2, params.back_lens2, back);
}

fn lens_coef(back: bool, i: u32) -> vec4<f32> {
    return select(params.coef[i], params.back_coef[i], back);
}

// Polar angle theta = atan2(|d.xy|, d.z), which keeps its digits near the optical axis where
// acos loses them in f32 and works past 90°; cos phi and sin phi are d.x and d.y over |d.xy|
// (eq. 2 inverted).
fn ideal_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let sin_theta = length(d.xy);
    let theta = atan2(sin_theta, d.z);
    var r: f32;
    switch LENS {
        case LENS_EQUISOLID: { r = sin(0.5 * theta) * lb.x; }
        case LENS_STEREOGRAPHIC: { r = tan(0.5 * theta) * lb.x; }
        case LENS_ORTHOGRAPHIC: { r = sin(theta) * lb.x; }
        default: { r = 2.0 * theta / la.w; } // LENS_EQUIDISTANT, eq. 3 inverted
    }
    var cs = vec2<f32>(1.0, 0.0); // on the axis phi is arbitrary and r is 0
    if sin_theta > 0.0 {
        cs = d.xy / sin_theta;
    }
    let rr = la.z * r;
    // Orthographic folds back past 90°: nothing beyond theta_max.
    let beyond = select(r, 2.0, theta > lb.y);
    return vec3<f32>(la.x + rr * cs.x, la.y - rr * cs.y, beyond);
}

// The calibrated models are in shaders/lenses/, one file each.

fn lens_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    switch LENS {
        case LENS_KANNALA_BRANDT: { return kannala_brandt_position(d, back); }
        case LENS_DOUBLE_SPHERE: { return double_sphere_position(d, back); }
        case LENS_OCAM: { return ocam_position(d, back); }
        case LENS_EUCM: { return eucm_position(d, back); }
        default: { return ideal_position(d, back); } // the ideal lenses
    }
}
