// A calibrated lens model's WGSL function (src/model/lens/lensfun.rs is its f64 twin and packs
// its numbers); `lens_position` in shaders/lens.wgsl dispatches on its code.

// lensfun's model, in the y-down frame: ru = F g(theta) in normalised units (g the projection
// of lens2.y's code, in the order of LensfunProjection::ALL), rd = ru (p0 + p1 ru + p2 ru^2 +
// p3 ru^3 + p4 ru^4), the source rd units from the origin (lens: F, pixels a unit, origin;
// lens2: theta_max, projection).
fn lensfun_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let c = vec3<f32>(d.x, -d.y, d.z);
    let n = length(c.xy);
    let theta = polar_angle(n, c.z);
    var g: f32;
    switch u32(lb.y) {
        case 0u: { g = tan(theta); }
        case 1u: { g = theta; }
        case 2u: { g = 2.0 * sin(0.5 * theta); }
        case 3u: { g = 2.0 * tan(0.5 * theta); }
        case 4u: { g = sin(theta); }
        default: { g = 1.47 * sin(0.713 * theta); }
    }
    let ru = la.x * g;
    let p = lens_coef(back, 0u);
    let p4 = lens_coef(back, 1u).x;
    let rd = ru * (p.x + ru * (p.y + ru * (p.z + ru * (p.w + ru * p4))));
    var a = vec2<f32>(0.0);
    if n > 0.0 {
        a = c.xy / n;
    }
    let uv = la.zw + a * (rd * la.y);
    return vec3<f32>(uv, select(0.0, 2.0, theta > lb.x));
}
