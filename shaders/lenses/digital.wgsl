// A calibrated lens model's WGSL function (src/model/lens/digital.rs is its f64 twin and packs
// its numbers); `lens_position` in shaders/lens.wgsl dispatches on its code.

// S, a camera's digital lens (GoPro SuperView, HyperView) from the recorded frame's normalised
// position to the wide picture's, and its Jacobian (columns d/dx, d/dy) inside the frame; the
// stretch by its code in Stretch::ALL's order.
struct Stretched {
    s: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
}

fn stretch_inside(code: u32, p: vec2<f32>) -> Stretched {
    let x = p.x;
    let y = p.y;
    let x2 = x * x;
    let y2 = y * y;
    var o: Stretched;
    switch code {
        case 0u: { // SuperView
            o.s = vec2<f32>(
                x * (1.2100393 + x2 * (-1.2758402 + x2 * 1.7751845)),
                y * (0.9364505 + (0.4465308 - 0.7683315 * y2) * y2 + (-0.3574087 + 1.1584653 * y2 + 0.3529348 * x2) * x2));
            o.dx = vec2<f32>(1.2100393 + x2 * (-3.8275206 + 8.8759225 * x2), y * x * (-0.7148174 + 2.3169306 * y2 + 1.4117392 * x2));
            o.dy = vec2<f32>(0.0, 0.9364505 + 1.3395924 * y2 - 3.8416575 * y2 * y2 - 0.3574087 * x2 + 3.4753959 * y2 * x2 + 0.3529348 * x2 * x2);
        }
        case 1u: { // the HERO6's SuperView
            let x1 = x * (1.0 - 0.48 * abs(x));
            o.s = vec2<f32>(0.943396 * x1 * (1.0 + 0.157895 * abs(x1)), 0.943396 * y * (1.0 + 0.12 * abs(y)));
            o.dx = vec2<f32>(0.943396 * (1.0 + 0.31579 * abs(x1)) * (1.0 - 0.96 * abs(x)), 0.0);
            o.dy = vec2<f32>(0.0, 0.943396 * (1.0 + 0.24 * abs(y)));
        }
        default: { // HyperView
            let q = 1.5805143 + x2 * (-8.1668825 + x2 * (74.5198746 + x2 * (-451.5002441 + x2 * (1551.2922363 + x2 * (-2735.5422363 + x2 * 1923.1572266)))));
            let dq = -8.1668825 + x2 * (149.0397492 + x2 * (-1354.5007323 + x2 * (6205.1689452 + x2 * (-13677.7111815 + x2 * 11538.9433596))));
            o.s = vec2<f32>(x * (q - 0.1086027 * y2), y * (1.0238225 - 0.1025671 * y2 + x2 * (-0.2639930 + 0.2979266 * x2)));
            o.dx = vec2<f32>(q + 2.0 * x2 * dq - 0.1086027 * y2, y * x * (-0.527986 + 1.1917064 * x2));
            o.dy = vec2<f32>(-0.2172054 * x * y, 1.0238225 - 0.3077013 * y2 + x2 * (-0.2639930 + 0.2979266 * x2));
        }
    }
    return o;
}

// S everywhere: past the frame's edge it goes on with slope 1.
fn stretch_apply(code: u32, p: vec2<f32>) -> Stretched {
    let c = clamp(p, vec2<f32>(-0.5), vec2<f32>(0.5));
    var o = stretch_inside(code, c);
    let inside = vec2<f32>(select(0.0, 1.0, c.x == p.x), select(0.0, 1.0, c.y == p.y));
    o.s = o.s + (p - c);
    o.dx = o.dx * inside.x + vec2<f32>(1.0 - inside.x, 0.0);
    o.dy = o.dy * inside.y + vec2<f32>(0.0, 1.0 - inside.y);
    return o;
}

// Kannala-Brandt into the frame before the stretch, then S inverted by Newton's method from the
// unstretched position (lens2: skew, theta_max, the stretch's code, its aspect; coef[1]: the
// frame's centre and size).
fn digital_position(d: vec3<f32>, back: bool) -> vec3<f32> {
    let wide = kannala_brandt_position(d, back);
    let lb = lens_b(back);
    let f = lens_coef(back, 1u);
    let code = u32(lb.z);
    let n = (wide.xy - f.xy) / f.zw;
    let t = vec2<f32>(n.x * lb.w, n.y);
    var p = n;
    for (var i = 0; i < 6; i++) {
        let o = stretch_apply(code, p);
        let det = o.dx.x * o.dy.y - o.dy.x * o.dx.y;
        if !(det > 0.0) {
            break;
        }
        let r = o.s - t;
        p = p - vec2<f32>(o.dy.y * r.x - o.dy.x * r.y, o.dx.x * r.y - o.dx.y * r.x) / det;
    }
    return vec3<f32>(f.xy + p * f.zw, wide.z);
}
