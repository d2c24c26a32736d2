//! Synthetic fisheye pictures: a procedural scene (sky, skyline, tiled floor) seen through the
//! forward model of geometry.md §2, with a known circle. They are the demo input, the benchmark's
//! frames and test content whose true geometry is known exactly.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};
use image::RgbImage;

use crate::model::Circle;

/// The colour of the scene in direction `d` (camera frame: x right, y up, z forward), each
/// channel in [0, 1].
pub fn scene(d: DVec3) -> DVec3 {
    let d = d.normalize();
    if d.y < 0.0 {
        // Floor plane one unit below the camera, 1-unit tiles, fading into haze far away.
        let t = -1.0 / d.y;
        let p = d * t;
        let checker = ((p.x.floor() + p.z.floor()) as i64).rem_euclid(2) == 0;
        let tile = if checker { DVec3::new(0.85, 0.8, 0.7) } else { DVec3::new(0.25, 0.3, 0.35) };
        let haze = (1.0 - (-t / 12.0).exp()).clamp(0.0, 1.0);
        return tile.lerp(DVec3::splat(0.6), haze);
    }
    // Above the tallest block (0.38 rad; asin 0.372 = 0.381) it is sky: no angles needed.
    if d.y > 0.372 {
        return sky(d);
    }
    let lon = d.x.atan2(d.z);
    let elev = d.y.clamp(-1.0, 1.0).asin();
    // Skyline: 24 blocks round the horizon, heights and colours from a fixed hash.
    let block = ((lon + PI) / (2.0 * PI) * 24.0).floor() as u32 % 24;
    let h = hash(block);
    let top = 0.08 + 0.3 * (h & 0xff) as f64 / 255.0;
    if elev < top {
        let base = DVec3::new(
            0.3 + 0.6 * ((h >> 8) & 0xff) as f64 / 255.0,
            0.2 + 0.5 * ((h >> 16) & 0xff) as f64 / 255.0,
            0.2 + 0.6 * ((h >> 24) & 0xff) as f64 / 255.0,
        );
        // Windows: a grid of lighter cells on each block.
        let wx = ((lon + PI) / (2.0 * PI) * 24.0 * 6.0).fract();
        let wy = (elev / 0.04).fract();
        let window = wx > 0.25 && wx < 0.75 && wy > 0.3 && wy < 0.8;
        return if window { base * 0.5 + DVec3::splat(0.45) } else { base * 0.8 };
    }
    sky(d)
}

/// The sky of [`scene`] in unit direction `d`: darker blue towards the zenith, and a sun.
fn sky(d: DVec3) -> DVec3 {
    let sun = DVec3::new(0.5, 0.6, 0.62).normalize();
    if d.dot(sun) > 0.998 {
        return DVec3::new(1.0, 0.95, 0.7);
    }
    DVec3::new(0.55, 0.75, 0.95).lerp(DVec3::new(0.15, 0.3, 0.7), d.y)
}

fn hash(mut x: u32) -> u32 {
    x = x.wrapping_mul(0x9E37_79B9) ^ 0x5bd1_e995;
    x ^= x >> 15;
    x = x.wrapping_mul(0x2c1b_3c6d);
    x ^= x >> 12;
    x = x.wrapping_mul(0x297a_2d39);
    x ^ (x >> 15)
}

/// The direction that an equidistant lens of field of view `fov` (radians) with image circle
/// `circle` sees at `p`: the forward model of geometry.md §2 (as
/// [`fisheye_to_direction`](crate::model::fisheye_to_direction), which follows the paper's
/// equations), with the polar angle's cosine and sine taken from the position itself instead of
/// through an arcsine and back: two of its three angle functions fewer. The two agree but in
/// the last bits, which move a drawn level only where distant floor tiles alias (a level in
/// about 1 pixel in 2500 of the demo picture).
pub fn equidistant_direction(circle: &Circle, fov: f64, p: DVec2) -> DVec3 {
    let u = (p.x - circle.cx) / circle.radius;
    let v = (circle.cy - p.y) / circle.radius;
    let r = (u * u + v * v).sqrt();
    if r == 0.0 {
        return DVec3::Z;
    }
    let (sin, cos) = (r * fov / 2.0).sin_cos();
    DVec3::new(sin * (u / r), sin * (v / r), cos)
}

/// Renders [`scene`] as an equidistant fisheye of field of view `fov_deg` on a `width × height`
/// black canvas, 3×3 samples a pixel; the rim pixels are covered partially, as a real sensor
/// integrates them.
pub fn fisheye(width: u32, height: u32, circle: &Circle, fov_deg: f64) -> RgbImage {
    render(width, height, circle, fov_deg, &scene, DVec3::ZERO)
}

/// Renders any scene (direction to RGB in 0–1) as an equidistant fisheye on a canvas of colour
/// `surround`, 3×3 samples a pixel.
pub fn render(
    width: u32,
    height: u32,
    circle: &Circle,
    fov_deg: f64,
    scene: &(dyn Fn(DVec3) -> DVec3 + Sync),
    surround: DVec3,
) -> RgbImage {
    let fov = fov_deg.to_radians();
    draw(width, height, &|p| {
        if (p - DVec2::new(circle.cx, circle.cy)).length() <= circle.radius {
            scene(equidistant_direction(circle, fov, p))
        } else {
            surround
        }
    })
}

/// Draws any picture given as a colour (RGB in 0–1) at each position (geometry.md §1 coordinates),
/// 3×3 samples a pixel, so that edges cover pixels partially, as a real sensor integrates
/// them; 8 bits a channel.
pub fn draw(width: u32, height: u32, shade: &(dyn Fn(DVec2) -> DVec3 + Sync)) -> RgbImage {
    const N: u32 = 3;
    let mut img = RgbImage::new(width, height);
    let row_bytes = width as usize * 3;
    on_every_core(&mut img, row_bytes, |first, rows| {
        for (r, row) in rows.chunks_mut(row_bytes).enumerate() {
            let j = (first + r) as u32;
            for (i, px) in row.chunks_exact_mut(3).enumerate() {
                let mut acc = DVec3::ZERO;
                for sy in 0..N {
                    for sx in 0..N {
                        acc += shade(DVec2::new(
                            i as f64 + (f64::from(sx) + 0.5) / f64::from(N),
                            f64::from(j) + (f64::from(sy) + 0.5) / f64::from(N),
                        ));
                    }
                }
                let c = acc / f64::from(N * N) * 255.0;
                for (o, v) in px.iter_mut().zip([c.x, c.y, c.z]) {
                    *o = (v + 0.5).clamp(0.0, 255.0) as u8;
                }
            }
        }
    });
    img
}

/// `work(first, part)` on every core, each with a part of `data` of whole units of `unit`
/// items (rows of a picture, say) and the number of units before it.
fn on_every_core<T: Send>(data: &mut [T], unit: usize, work: impl Fn(usize, &mut [T]) + Sync) {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let per = (data.len() / unit.max(1)).div_ceil(threads).max(1);
    let work = &work;
    std::thread::scope(|s| {
        for (t, part) in data.chunks_mut(per * unit.max(1)).enumerate() {
            s.spawn(move || work(t * per, part));
        }
    });
}

/// A dual-fisheye frame of `scene` (geometry.md §11): two equidistant lenses of `fov_deg`, the front
/// one in the left half with circle `front`, the back one in the right half with `back` (frame
/// coordinates), turned by `back_rotation` from back to back (the back lens sees direction `d`
/// of the front lens's frame as `back_rotationᵀ · (-x, y, -z)`).
pub fn render_dual(
    width: u32,
    height: u32,
    (front, back): (&Circle, &Circle),
    fov_deg: f64,
    back_rotation: glam::DMat3,
    scene: &(dyn Fn(DVec3) -> DVec3 + Sync),
    surround: DVec3,
) -> RgbImage {
    let split = width / 2;
    let left = render(split, height, front, fov_deg, scene, surround);
    // The back lens's direction b is front-frame direction (-f.x, f.y, -f.z), f = R b.
    let back_scene = |b: DVec3| {
        let f = back_rotation * b;
        scene(DVec3::new(-f.x, f.y, -f.z))
    };
    let local = Circle::new(back.cx - f64::from(split), back.cy, back.radius);
    let right = render(width - split, height, &local, fov_deg, &back_scene, surround);
    let mut img = RgbImage::new(width, height);
    image::imageops::replace(&mut img, &left, 0, 0);
    image::imageops::replace(&mut img, &right, i64::from(split), 0);
    img
}

/// Scales the samples of columns `from..` (a dual frame's back lens) by `factors`, red, green,
/// blue: a pair whose lenses meter on their own.
pub fn expose(img: &mut RgbImage, from: u32, factors: [f64; 3]) {
    for (x, _, px) in img.enumerate_pixels_mut() {
        if x >= from {
            px.0 = [0, 1, 2].map(|c| (f64::from(px[c]) * factors[c]).round().min(255.0) as u8);
        }
    }
}

/// [`scene`] with the floor painted black from 20° below the horizon: dark content that
/// touches the rim, the hard case for circle detection.
pub fn dark_floor_scene(d: DVec3) -> DVec3 {
    if d.normalize().y < -0.35 {
        DVec3::ZERO
    } else {
        scene(d)
    }
}

/// Darkens the picture towards the rim: brightness `1 - strength · r²` at normalised radius
/// `r` (so the rim is at `1 - strength` of the centre).
pub fn vignette(img: &mut RgbImage, circle: &Circle, strength: f64) {
    for (i, j, p) in img.enumerate_pixels_mut() {
        let r = (f64::from(i) + 0.5 - circle.cx).hypot(f64::from(j) + 0.5 - circle.cy) / circle.radius;
        let g = 1.0 - strength * r.min(1.0).powi(2);
        p.0 = p.0.map(|v| (f64::from(v) * g).round() as u8);
    }
}

/// Adds Gaussian noise of standard deviation `sigma` (in 0–1 units) to every sample, from a
/// fixed-seed generator so that the same call gives the same picture.
pub fn add_noise(img: &mut RgbImage, sigma: f64, seed: u64) {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    // Blocks of samples: each sample's two uniforms drawn in turn from the one generator, then
    // its Box-Muller normal (the costly part) on every core.
    let mut pairs = Vec::new();
    for block in img.chunks_mut(1 << 20) {
        pairs.clear();
        pairs.extend((0..block.len()).map(|_| {
            let a = uniform();
            (a, uniform())
        }));
        let pairs = &pairs;
        on_every_core(block, 1, |first, samples| {
            for (v, (a, b)) in samples.iter_mut().zip(&pairs[first..]) {
                let n = (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
                *v = (f64::from(*v) + n * sigma * 255.0).round().clamp(0.0, 255.0) as u8;
            }
        });
    }
}
