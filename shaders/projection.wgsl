// ---- output projections (geometry.md §9): output position (continuous pixels) -> view direction ----
//
// Each returns the direction (any length) in xyz and 1 in w, or w = 0 where the projection
// has no direction. q is the position from the centre with y up.

fn longitude(p: vec2<f32>) -> f32 {
    return (p.x / params.view.x - 0.5) * params.view.z;
}

// geometry.md §3 and §9: colatitude = p.y / H * vfov + (pi - vfov) / 2 (proj.y = vfov, proj.x the
// offset: 0 at 180°, which keeps the paper's arithmetic exactly).
fn latlong_direction(p: vec2<f32>) -> vec4<f32> {
    let lambda = longitude(p);
    let colat = p.y / params.view.y * params.proj.y + params.proj.x;
    let s = sin(colat);
    return vec4<f32>(s * sin(lambda), cos(colat), s * cos(lambda), 1.0);
}

// d = ((p - c).x a + (p - c).y b, -(p - c).y c', 1) with proj = (a, b, c'), c = centre.xy: for a
// view of span hfov a = c' = 1 / f, f = (W/2) / tan(hfov/2), b = 0 and the centre the frame's;
// for a camera matrix of its own a = 1 / fx, b = -skew / (fx fy), c' = 1 / fy and its
// principal point.
fn perspective_direction(p: vec2<f32>) -> vec4<f32> {
    let d = p - params.centre.xy;
    return vec4<f32>(d.x * params.proj.x + d.y * params.proj.y, -d.y * params.proj.z, 1.0, 1.0);
}

// Height (0.5 - p.y / H) * proj.x: proj.x = 2 tan(vfov/2), or H hfov / W without --vfov.
fn cylindrical_direction(p: vec2<f32>) -> vec4<f32> {
    let lambda = longitude(p);
    return vec4<f32>(sin(lambda), (0.5 - p.y / params.view.y) * params.proj.x, cos(lambda), 1.0);
}

// A direction at angle t from the view's axis, towards q.
fn radial_direction(q: vec2<f32>, rho: f32, t: f32) -> vec4<f32> {
    var a = vec2<f32>(0.0);
    if rho > 0.0 {
        a = q / rho;
    }
    return vec4<f32>(sin(t) * a, cos(t), 1.0);
}

// t = 2 atan(rho / (2 fs)): proj.x = 1 / (2 fs), fs = (W/2) / (2 tan(hfov/4)).
fn stereographic_direction(q: vec2<f32>) -> vec4<f32> {
    let rho = length(q);
    return radial_direction(q, rho, 2.0 * atan(rho * params.proj.x));
}

// t = rho hfov / W (proj.x = hfov / W); nothing past rho = W/2.
fn fisheye_direction(q: vec2<f32>) -> vec4<f32> {
    let rho = length(q);
    var d = radial_direction(q, rho, rho * params.proj.x);
    d.w = select(1.0, 0.0, rho > 0.5 * params.view.x);
    return d;
}

fn output_direction(p: vec2<f32>) -> vec4<f32> {
    let q = vec2<f32>(p.x - 0.5 * params.view.x, 0.5 * params.view.y - p.y);
    switch PROJECTION {
        case PROJECTION_PERSPECTIVE: { return perspective_direction(p); }
        case PROJECTION_CYLINDRICAL: { return cylindrical_direction(p); }
        case PROJECTION_STEREOGRAPHIC: { return stereographic_direction(q); }
        case PROJECTION_FISHEYE: { return fisheye_direction(q); }
        default: { return latlong_direction(p); } // PROJECTION_LATLONG
    }
}

// The view's rotation, view to camera (geometry.md §9: Ry(yaw) Rx(pitch) Rz(roll)).
fn rotate(d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(params.rot[0].xyz, d), dot(params.rot[1].xyz, d), dot(params.rot[2].xyz, d));
}
