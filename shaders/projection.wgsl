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

// A cube face's direction at its own u (right) and v (down) in [-1, 1]: faces 0-5 right,
// left, up, down, front, back, oriented as ffmpeg v360's (src/model/view.rs, cube_face).
fn cube_face(face: u32, u: f32, v: f32) -> vec3<f32> {
    switch face {
        case 0u: { return vec3<f32>(1.0, -v, -u); }
        case 1u: { return vec3<f32>(-1.0, -v, u); }
        case 2u: { return vec3<f32>(u, 1.0, v); }
        case 3u: { return vec3<f32>(u, -1.0, -v); }
        case 4u: { return vec3<f32>(u, -v, 1.0); }
        default: { return vec3<f32>(-u, -v, -1.0); }
    }
}

// A cubemap of proj.x faces across and proj.y down, in v360's face order; with proj.z the
// up and down faces turned a half turn (Spherical Video V2's layout).
fn cubemap_direction(p: vec2<f32>) -> vec4<f32> {
    let faces = params.proj.xy;
    let e = params.view.xy / faces;
    let cell = clamp(floor(p / e), vec2<f32>(0.0), faces - vec2<f32>(1.0));
    var uv = 2.0 * (p - cell * e) / e - vec2<f32>(1.0);
    let face = u32(cell.x + faces.x * cell.y);
    if params.proj.z > 0.5 && (face == 2u || face == 3u) {
        uv = -uv;
    }
    return vec4<f32>(cube_face(face, uv.x, uv.y), 1.0);
}

// v360's eac (src/model/view.rs, eac_direction): the faces' angle even across them, with its
// 2-pixel padding at the frame's sides and each row's top and bottom running on linearly.
fn eac_angle(t: f32) -> f32 {
    if t >= -0.5 && t < 0.5 {
        return tan(1.5707963267948966 * t);
    }
    return 2.0 * t;
}

fn eac_direction(p: vec2<f32>) -> vec4<f32> {
    let f = p / params.view.xy;
    let pad = vec2<f32>(2.0) / params.view.xy;
    var uf = 3.0 * (f.x - pad.x) / (1.0 - 2.0 * pad.x);
    var u_face = 0.0;
    if uf < 0.0 {
        uf -= 0.5;
    } else if uf >= 3.0 {
        u_face = 2.0;
        uf -= 2.5;
    } else {
        u_face = floor(uf);
        uf = uf - u_face - 0.5;
    }
    let v_face = clamp(floor(f.y * 2.0), 0.0, 1.0);
    let vf = eac_angle((f.y - pad.y - 0.5 * v_face) / (0.5 - 2.0 * pad.y) - 0.5);
    let u = eac_angle(uf);
    var d: vec3<f32>;
    switch u32(u_face + 3.0 * v_face) {
        case 0u: { d = vec3<f32>(-1.0, -vf, u); }
        case 1u: { d = vec3<f32>(u, -vf, 1.0); }
        case 2u: { d = vec3<f32>(1.0, -vf, -u); }
        case 3u: { d = vec3<f32>(-vf, -1.0, -u); }
        case 4u: { d = vec3<f32>(-vf, u, -1.0); }
        default: { d = vec3<f32>(-vf, 1.0, u); }
    }
    return vec4<f32>(d, 1.0);
}

fn output_direction(p: vec2<f32>) -> vec4<f32> {
    let q = vec2<f32>(p.x - 0.5 * params.view.x, 0.5 * params.view.y - p.y);
    switch PROJECTION {
        case PROJECTION_PERSPECTIVE: { return perspective_direction(p); }
        case PROJECTION_CYLINDRICAL: { return cylindrical_direction(p); }
        case PROJECTION_STEREOGRAPHIC: { return stereographic_direction(q); }
        case PROJECTION_FISHEYE: { return fisheye_direction(q); }
        case PROJECTION_CUBEMAP: { return cubemap_direction(p); }
        case PROJECTION_EAC: { return eac_direction(p); }
        default: { return latlong_direction(p); } // PROJECTION_LATLONG
    }
}

// The view's rotation, view to camera (geometry.md §9: Ry(yaw) Rx(pitch) Rz(roll)).
fn rotate(d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(params.rot[0].xyz, d), dot(params.rot[1].xyz, d), dot(params.rot[2].xyz, d));
}
