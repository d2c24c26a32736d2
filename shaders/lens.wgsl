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

// OpenCV fisheye / kalibr equidistant (Kannala-Brandt), in the y-down frame (x, -y, z).
fn kannala_brandt_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let c = vec3<f32>(d.x, -d.y, d.z);
    let n = length(c.xy);
    let theta = atan2(n, c.z);
    let t2 = theta * theta;
    let k = lens_coef(back, 0u);
    let td = theta * (1.0 + t2 * (k.x + t2 * (k.y + t2 * (k.z + t2 * k.w))));
    var a = vec2<f32>(0.0);
    if n > 0.0 {
        a = c.xy / n;
    }
    let xd = td * a;
    let uv = vec2<f32>(la.x * xd.x + lb.x * xd.y + la.z, la.y * xd.y + la.w);
    return vec3<f32>(uv, select(0.0, 2.0, theta > lb.y));
}

// kalibr ds: the double sphere model, defined where z > -w2 |P|.
fn double_sphere_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let c = vec3<f32>(d.x, -d.y, d.z);
    let d1 = length(c);
    let xi = lb.x;
    let alpha = lb.y;
    let k = xi * d1 + c.z;
    let d2 = length(vec3<f32>(c.xy, k));
    let den = alpha * d2 + (1.0 - alpha) * k;
    let uv = la.xy * c.xy / den + la.zw;
    let theta = atan2(length(c.xy), c.z);
    let invalid = c.z <= -lb.z * d1 || theta > lb.w;
    return vec3<f32>(uv, select(0.0, 2.0, invalid));
}

// OCamCalib, in its frame (X, Y, Z) = (-y, x, -z): rho = invpol(atan(Z / |XY|)), then the
// affine terms (rows from c, d; columns from e).
fn ocam_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let c = vec3<f32>(-d.y, d.x, -d.z);
    let n = length(c.xy);
    let t = atan2(c.z, n);
    let terms = u32(lb.z);
    var rho = 0.0;
    for (var i = terms; i > 0u; i--) {
        rho = rho * t + lens_coef(back, (i - 1u) / 4u)[(i - 1u) % 4u];
    }
    var xy = vec2<f32>(0.0);
    if n > 0.0 {
        xy = c.xy * (rho / n);
    }
    let row = la.z * xy.x + la.w * xy.y + la.y;
    let col = lb.x * xy.x + xy.y + la.x;
    let theta = atan2(n, d.z);
    return vec3<f32>(col, row, select(0.0, 2.0, theta > lb.y));
}

// The extended unified model (EUCM; the unified model is its case beta = 1), in the y-down
// frame: rho = sqrt(beta |XY|^2 + Z^2), den = alpha rho + (1 - alpha) Z; defined where
// Z > -w rho (lens2: alpha, beta, w, theta_max).
fn eucm_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let c = vec3<f32>(d.x, -d.y, d.z);
    let rho = sqrt(lb.y * dot(c.xy, c.xy) + c.z * c.z);
    let den = lb.x * rho + (1.0 - lb.x) * c.z;
    let uv = la.xy * c.xy / den + la.zw;
    let theta = atan2(length(c.xy), c.z);
    let invalid = c.z <= -lb.z * rho || theta > lb.w;
    return vec3<f32>(uv, select(0.0, 2.0, invalid));
}

fn lens_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    switch LENS {
        case LENS_KANNALA_BRANDT: { return kannala_brandt_position(d, back); }
        case LENS_DOUBLE_SPHERE: { return double_sphere_position(d, back); }
        case LENS_OCAM: { return ocam_position(d, back); }
        case LENS_EUCM: { return eucm_position(d, back); }
        default: { return ideal_position(d, back); } // the ideal lenses
    }
}
