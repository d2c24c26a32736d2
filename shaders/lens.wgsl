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

// The polar angle atan2(n, z) of a direction with n = |d.xy| >= 0, to about an ulp of f32
// (Cephes' atanf: the ratio below 1 folded to [0, tan(pi/8)] and an odd polynomial there): the
// built-in atan2 of a CPU adapter's driver is allowed, and seen, to lose ten times that, which
// a calibrated lens multiplies by its focal length.
fn polar_angle(n: f32, z: f32) -> f32 {
    let big = n > abs(z);
    var t = select(n / abs(z), abs(z) / n, big);
    if n == 0.0 && z == 0.0 {
        t = 0.0;
    }
    let folded = t > 0.41421356237;
    let x = select(t, (t - 1.0) / (t + 1.0), folded);
    let x2 = x * x;
    var a = (((0.0805374449538 * x2 - 0.138776856032) * x2 + 0.199777106478) * x2 - 0.333329491539) * x2 * x + x;
    a = a + select(0.0, 0.78539816339744831, folded);
    a = select(a, 1.5707963267948966 - a, big);
    return select(a, 3.14159265358979 - a, z < 0.0);
}

// Polar angle theta = atan2(|d.xy|, d.z) (`polar_angle`), which keeps its digits near the optical axis where
// acos loses them in f32 and works past 90°; cos phi and sin phi are d.x and d.y over |d.xy|
// (eq. 2 inverted).
fn ideal_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let sin_theta = length(d.xy);
    let theta = polar_angle(sin_theta, d.z);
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
        case LENS_LENSFUN: { return lensfun_position(d, back); }
        case LENS_DIGITAL: { return digital_position(d, back); }
        default: { return ideal_position(d, back); } // the ideal lenses
    }
}
