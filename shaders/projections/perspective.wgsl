// ---- output projection perspective (geometry.md §9): rectilinear; its f64 twin is src/model/view/perspective.rs ----

// d = ((p - c).x a + (p - c).y b, -(p - c).y c', 1) with proj = (a, b, c'), c = centre.xy: for a
// view of span hfov a = c' = 1 / f, f = (W/2) / tan(hfov/2), b = 0 and the centre the frame's;
// for a camera matrix of its own a = 1 / fx, b = -skew / (fx fy), c' = 1 / fy and its
// principal point.
fn perspective_direction(p: vec2<f32>) -> vec4<f32> {
    let d = p - params.centre.xy;
    return vec4<f32>(d.x * params.proj.x + d.y * params.proj.y, -d.y * params.proj.z, 1.0, 1.0);
}
