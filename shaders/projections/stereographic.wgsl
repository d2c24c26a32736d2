// ---- output projection stereographic (geometry.md §9): stereographic; its f64 twin is src/model/view/stereographic.rs ----

// t = 2 atan(rho / (2 fs)): proj.x = 1 / (2 fs), fs = (W/2) / (2 tan(hfov/4)).
fn stereographic_direction(q: vec2<f32>) -> vec4<f32> {
    let rho = length(q);
    return radial_direction(q, rho, 2.0 * atan(rho * params.proj.x));
}
