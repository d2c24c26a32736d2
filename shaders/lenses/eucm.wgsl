// A calibrated lens model's WGSL function (src/model/lens/eucm.rs is its f64 twin and packs
// its numbers); `lens_position` in shaders/lens.wgsl dispatches on its code.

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
    let theta = polar_angle(length(c.xy), c.z);
    let invalid = c.z <= -lb.z * rho || theta > lb.w;
    return vec3<f32>(uv, select(0.0, 2.0, invalid));
}
