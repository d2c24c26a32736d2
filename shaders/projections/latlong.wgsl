// ---- output projection latlong (geometry.md §9): equirectangular (the paper's eq. 5); its f64 twin is src/model/view/latlong.rs ----

// geometry.md §3 and §9: colatitude = p.y / H * vfov + (pi - vfov) / 2 (proj.y = vfov, proj.x the
// offset: 0 at 180°, which keeps the paper's arithmetic exactly).
fn latlong_direction(p: vec2<f32>) -> vec4<f32> {
    let lambda = longitude(p);
    let colat = p.y / params.view.y * params.proj.y + params.proj.x;
    let s = sin(colat);
    return vec4<f32>(s * sin(lambda), cos(colat), s * cos(lambda), 1.0);
}
