// A calibrated lens model's WGSL function (src/model/lens/ocam.rs is its f64 twin and packs
// its numbers); `lens_position` in shaders/lens.wgsl dispatches on its code.

// OCamCalib, in its frame (X, Y, Z) = (-y, x, -z): rho = invpol(atan(Z / |XY|)), then the
// affine terms (rows from c, d; columns from e).
fn ocam_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let c = vec3<f32>(-d.y, d.x, -d.z);
    let n = length(c.xy);
    let t = 1.5707963267948966 - polar_angle(n, c.z);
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
    let theta = polar_angle(n, d.z);
    return vec3<f32>(col, row, select(0.0, 2.0, theta > lb.y));
}
