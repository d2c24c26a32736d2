// A calibrated lens model's WGSL function (src/model/lens/double_sphere.rs is its f64 twin and packs
// its numbers); `lens_position` in shaders/lens.wgsl dispatches on its code.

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
    let theta = polar_angle(length(c.xy), c.z);
    let invalid = c.z <= -lb.z * d1 || theta > lb.w;
    return vec3<f32>(uv, select(0.0, 2.0, invalid));
}
