// A calibrated lens model's WGSL function (src/model/lens/kannala_brandt.rs is its f64 twin and packs
// its numbers); `lens_position` in shaders/lens.wgsl dispatches on its code.

// OpenCV fisheye / kalibr equidistant (Kannala-Brandt), in the y-down frame (x, -y, z).
fn kannala_brandt_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let la = lens_a(back);
    let lb = lens_b(back);
    let c = vec3<f32>(d.x, -d.y, d.z);
    let n = length(c.xy);
    let theta = polar_angle(n, c.z);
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
