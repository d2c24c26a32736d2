// ---- output projection cylindrical (geometry.md §9): cylindrical; its f64 twin is src/model/view/cylindrical.rs ----

// Height (0.5 - p.y / H) * proj.x: proj.x = 2 tan(vfov/2), or H hfov / W without --vfov.
fn cylindrical_direction(p: vec2<f32>) -> vec4<f32> {
    let lambda = longitude(p);
    return vec4<f32>(sin(lambda), (0.5 - p.y / params.view.y) * params.proj.x, cos(lambda), 1.0);
}
