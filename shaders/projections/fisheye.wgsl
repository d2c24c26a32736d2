// ---- output projection fisheye (geometry.md §9): an equidistant fisheye; its f64 twin is src/model/view/fisheye.rs ----

// t = rho hfov / W (proj.x = hfov / W); nothing past rho = W/2.
fn fisheye_direction(q: vec2<f32>) -> vec4<f32> {
    let rho = length(q);
    var d = radial_direction(q, rho, rho * params.proj.x);
    d.w = select(1.0, 0.0, rho > 0.5 * params.view.x);
    return d;
}
