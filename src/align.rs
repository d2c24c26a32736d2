//! `--align` (geometry.md §11): the back lens's rotation of a dual-fisheye frame, estimated by making
//! the two lenses agree where both see the scene.
//!
//! The overlap is a band around the seam (polar angles from the front lens's axis within the
//! overlap, `π - α/2 .. α/2`). For a grid of directions in it, the residual is the difference
//! of the two lenses' luma there: the front lens's image at the front position, the back
//! lens's at the back position of the turned lens. A few Gauss-Newton steps on yaw, pitch and
//! roll (the Jacobian by central differences) minimise its sum of squares, coarse to fine: on
//! the pictures blurred by 8, 4, then 2 px (box blurs three times over, nearly Gaussian), so
//! that a start a few degrees off still falls into the right basin. All in f64 on the CPU: a
//! few thousand directions, well under a second.

use glam::{DMat3, DVec2, DVec3};
use image::DynamicImage;

use crate::model::Mapping;
use crate::model::rotation;

/// What [`estimate`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// Yaw, pitch and roll of the back lens in degrees (for `--back-rotation`).
    pub yaw_pitch_roll_deg: [f64; 3],
    /// The root mean square of the luma difference in the overlap (0-255 levels) at the start,
    /// and at the end, on the unblurred pictures.
    pub rms_before: f64,
    /// See `rms_before`.
    pub rms_after: f64,
    /// Directions of the overlap used.
    pub samples: usize,
    /// How each lens's picture is turned in the frame, degrees (front, back): as given, or
    /// as [`estimate_turns`] found them.
    pub turns_deg: [f64; 2],
    /// The scene's layers on which [`estimate_turns`] decided the pair's up (about the frame's
    /// axes before it), where the turns were searched.
    pub layers: Option<Layers>,
}

/// Why no alignment was made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignError {
    /// The mapping is of one lens.
    #[error("--align is for dual-fisheye frames")]
    NotDual,
    /// The lenses do not overlap (fields of view of 180° or less).
    #[error("the lenses do not overlap (--fov {0:.1}°): there is nothing to align on")]
    NoOverlap(f64),
    /// Too few directions of the overlap fall inside both pictures.
    #[error("only {0} directions of the overlap fall inside both lenses' pictures")]
    TooFew(usize),
    /// The overlap shows (next to) no detail in a lens's picture: a flat or black frame, where
    /// every rotation agrees as well as any other.
    #[error("the overlap shows no detail to align on in the {lens} lens's picture (its luma varies by {rms:.2} levels rms there, at least {MIN_DETAIL} are needed); pass --back-rotation")]
    Featureless {
        /// "front" or "back".
        lens: &'static str,
        /// The luma's standard deviation over the overlap (0-255 levels).
        rms: f64,
    },
    /// The overlap is black (or next to it) in a lens's picture: there is no exposure to match.
    #[error("the overlap is black in the {lens} lens's picture (its mean luma is {level:.2} levels above black, at least {MIN_LIGHT} are needed): there is no exposure to match")]
    Unlit {
        /// "front" or "back".
        lens: &'static str,
        /// The mean luma above black over the overlap (0-255 levels).
        level: f64,
    },
    /// Too few directions of the overlap are below white in both pictures (a clipped sample
    /// says nothing of a lens's exposure).
    #[error("only {usable} of the overlap's {of} directions are below white in both lenses' pictures (clipped samples say nothing of exposure)")]
    Clipped {
        /// The directions left.
        usable: usize,
        /// The directions both lenses see.
        of: usize,
    },
}

/// A luma picture in f64 (0-255), one half of the frame, and where its lens's picture is.
struct Luma {
    width: usize,
    height: usize,
    /// The half's first column in the frame.
    x0: f64,
    data: Vec<f64>,
    /// 1 inside the lens's image circle, 0 outside.
    mask: Vec<f64>,
}

impl Luma {
    fn half(gray: &image::ImageBuffer<image::Luma<f32>, Vec<f32>>, x0: u32, x1: u32, lens: &crate::model::Lens) -> Self {
        let (w, h) = ((x1 - x0) as usize, gray.height() as usize);
        let mut data = Vec::with_capacity(w * h);
        let mut mask = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in x0 as usize..x1 as usize {
                data.push(f64::from(gray.as_raw()[y * gray.width() as usize + x]) * 255.0);
                let inside = match lens {
                    crate::model::Lens::Ideal { circle, .. } => {
                        (x as f64 + 0.5 - circle.cx).hypot(y as f64 + 0.5 - circle.cy) <= circle.radius - 0.5
                    }
                    crate::model::Lens::Calibrated { .. } => lens.unproject(glam::DVec2::new(x as f64 + 0.5, y as f64 + 0.5)).is_some(),
                };
                mask.push(if inside { 1.0 } else { 0.0 });
            }
        }
        Self { width: w, height: h, x0: f64::from(x0), data, mask }
    }

    /// Blurred by about a Gaussian of sigma `r` (three box blurs along each axis), inside the
    /// lens's circle only (normalised by the blurred mask), so that the dark surround does not
    /// bleed into the rim, where the overlap lies.
    fn blurred(&self, r: usize) -> Self {
        let weighted: Vec<f64> = self.data.iter().zip(&self.mask).map(|(v, m)| v * m).collect();
        let (sum, weight) = (self.box3(weighted, r), self.box3(self.mask.clone(), r));
        let data = sum.iter().zip(&weight).map(|(s, w)| if *w > 1e-6 { s / w } else { 0.0 }).collect();
        Self { width: self.width, height: self.height, x0: self.x0, data, mask: self.mask.clone() }
    }

    /// Three box blurs of radius `r` along each axis of `data` (this picture's size).
    fn box3(&self, mut data: Vec<f64>, r: usize) -> Vec<f64> {
        let (w, h) = (self.width, self.height);
        let mut line = Vec::new();
        for _ in 0..3 {
            for y in 0..h {
                line.clear();
                line.extend_from_slice(&data[y * w..(y + 1) * w]);
                box_line(&line, &mut data[y * w..(y + 1) * w], r);
            }
            for x in 0..w {
                line.clear();
                line.extend((0..h).map(|y| data[y * w + x]));
                let mut col = vec![0.0; h];
                box_line(&line, &mut col, r);
                for (y, v) in col.into_iter().enumerate() {
                    data[y * w + x] = v;
                }
            }
        }
        data
    }

    /// Bilinear at frame position `p` (geometry.md §1), clamped to the half.
    fn at(&self, p: DVec2) -> f64 {
        bilinear(p, self.x0, (self.width, self.height), |a, b| self.data[b * self.width + a])
    }
}

/// Bilinear at frame position `p` (geometry.md §1) in a half of the frame `width × height` from
/// column `x0`, whose samples are `v(x, y)` (in the half), clamped to the half.
fn bilinear(p: DVec2, x0: f64, (width, height): (usize, usize), v: impl Fn(usize, usize) -> f64) -> f64 {
    let x = (p.x - x0 - 0.5).clamp(0.0, (width - 1) as f64);
    let y = (p.y - 0.5).clamp(0.0, (height - 1) as f64);
    let (i, j) = ((x.floor() as usize).min(width.saturating_sub(2)), (y.floor() as usize).min(height.saturating_sub(2)));
    let (i1, j1) = ((i + 1).min(width - 1), (j + 1).min(height - 1));
    let (fx, fy) = (x - i as f64, y - j as f64);
    let top = v(i, j) * (1.0 - fx) + v(i1, j) * fx;
    let bottom = v(i, j1) * (1.0 - fx) + v(i1, j1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// A box average of radius `r` (clamped at the ends) of `src` into `dst`.
fn box_line(src: &[f64], dst: &mut [f64], r: usize) {
    let n = src.len();
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for &v in src {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + v);
    }
    for (i, d) in dst.iter_mut().enumerate() {
        let (a, b) = (i.saturating_sub(r), (i + r + 1).min(n));
        *d = (prefix[b] - prefix[a]) / (b - a) as f64;
    }
}

/// A dual frame's two lenses' luma, sharp and blurred by each radius of the alignment's
/// coarse-to-fine steps: made once for every turn tried (the turns change the rotation, not the
/// pictures).
struct Pictures {
    width: u32,
    height: u32,
    front: Luma,
    back: Luma,
    /// Front and back blurred by 8, 4 and 2 px, coarse to fine.
    blurred: Vec<(Luma, Luma)>,
}

impl Pictures {
    /// The sharp pictures alone (what [`layers`] reads).
    fn sharp(img: &DynamicImage, mapping: &Mapping, back: &crate::model::Back) -> Self {
        let (w, h) = (img.width(), img.height());
        let gray = img.to_luma32f();
        let front = Luma::half(&gray, 0, back.split, &mapping.lens);
        let behind = Luma::half(&gray, back.split, w, &back.lens);
        Self { width: w, height: h, front, back: behind, blurred: Vec::new() }
    }

    /// The sharp and the blurred pictures (what [`estimate`] reads).
    fn new(img: &DynamicImage, mapping: &Mapping, back: &crate::model::Back) -> Self {
        let sharp = Self::sharp(img, mapping, back);
        // The six blurs on their own threads (each reads the sharp pictures alone).
        let blurred = std::thread::scope(|s| {
            let (front, back) = (&sharp.front, &sharp.back);
            let pairs: Vec<_> = [8, 4, 2].into_iter().map(|r| (s.spawn(move || front.blurred(r)), s.spawn(move || back.blurred(r)))).collect();
            pairs.into_iter().map(|(f, b)| (f.join().expect("a blur"), b.join().expect("a blur"))).collect()
        });
        Self { blurred, ..sharp }
    }
}

/// Estimates the back lens's rotation of the dual-fisheye frame `img` for `mapping` (its
/// circles and lenses; its back rotation is the start).
pub fn estimate(img: &DynamicImage, mapping: &Mapping) -> Result<Alignment, AlignError> {
    let back = mapping.dual.as_ref().ok_or(AlignError::NotDual)?;
    estimate_on(&Pictures::new(img, mapping, back), mapping)
}

/// [`estimate`] on the frame's [`Pictures`].
fn estimate_on(pictures: &Pictures, mapping: &Mapping) -> Result<Alignment, AlignError> {
    let back = mapping.dual.as_ref().ok_or(AlignError::NotDual)?;
    let (w, h) = (pictures.width, pictures.height);
    let (front_img, back_img) = (&pictures.front, &pictures.back);
    let used = overlap(mapping, back, w, h)?;
    let residuals = |front: &Luma, behind: &Luma, r: DMat3| -> Vec<f64> {
        let turned = crate::model::Back { rotation: r, ..back.clone() };
        used.iter()
            .map(|(d, f, _)| {
                match back.lens.project(turned.direction(*d)) {
                    Some(p) => front.at(*f) - behind.at(p),
                    None => 0.0,
                }
            })
            .collect()
    };
    let rms = |r: &[f64]| (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
    // Without detail in the overlap the rotation is not observable: the steps below would
    // follow the rims' and the blur's leftovers (a flat frame was "aligned" 1.3° off).
    let spread = |values: Vec<f64>| {
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        rms(&values.iter().map(|v| v - mean).collect::<Vec<_>>())
    };
    let front_spread = spread(used.iter().map(|u| front_img.at(u.1)).collect());
    let back_spread = spread(used.iter().map(|u| back_img.at(u.2)).collect());
    for (lens, rms) in [("front", front_spread), ("back", back_spread)] {
        if rms < MIN_DETAIL {
            return Err(AlignError::Featureless { lens, rms });
        }
    }
    let start = crate::model::angles(back.rotation);
    let rms_before = rms(&residuals(front_img, back_img, back.rotation));
    let mut x = start;
    let step = 0.02f64.to_radians();
    for (fb, bb) in &pictures.blurred {
        for _ in 0..8 {
            let r0 = residuals(fb, bb, rotation(x[0], x[1], x[2]));
            let mut jac = vec![[0.0; 3]; r0.len()];
            for k in 0..3 {
                let (mut plus, mut minus) = (x, x);
                plus[k] += step;
                minus[k] -= step;
                let rp = residuals(fb, bb, rotation(plus[0], plus[1], plus[2]));
                let rm = residuals(fb, bb, rotation(minus[0], minus[1], minus[2]));
                for (j, (a, b)) in jac.iter_mut().zip(rp.iter().zip(&rm)) {
                    j[k] = (a - b) / (2.0 * step);
                }
            }
            // Normal equations, with a little damping (Levenberg) for a flat direction.
            let mut a = [[0.0; 3]; 3];
            let mut g = [0.0; 3];
            for (j, r) in jac.iter().zip(&r0) {
                for p in 0..3 {
                    g[p] += j[p] * r;
                    for q in 0..3 {
                        a[p][q] += j[p] * j[q];
                    }
                }
            }
            for (p, row) in a.iter_mut().enumerate() {
                row[p] *= 1.0 + 1e-3;
            }
            let Some((dx, _)) = crate::lsq::solve(a, g) else { break };
            // Steps of at most a degree (the residual is far from linear beyond that), halved
            // until the residual falls.
            let mut dx = dx.map(|v| v.clamp(-1f64.to_radians(), 1f64.to_radians()));
            let now = rms(&r0);
            let mut moved = false;
            for _ in 0..6 {
                let t = [x[0] - dx[0], x[1] - dx[1], x[2] - dx[2]];
                if rms(&residuals(fb, bb, rotation(t[0], t[1], t[2]))) < now {
                    x = t;
                    moved = true;
                    break;
                }
                dx = dx.map(|v| v / 2.0);
            }
            if !moved || dx.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-4f64.to_radians() {
                break;
            }
        }
    }
    let mut rms_after = rms(&residuals(front_img, back_img, rotation(x[0], x[1], x[2])));
    // The steps made the blurred pictures agree; where the sharp ones agree less, the start
    // stands.
    if rms_after >= rms_before {
        (x, rms_after) = (start, rms_before);
    }
    // The angles `--back-rotation` takes: the picture's turns (folded into the rotation
    // estimated) taken out.
    let user = crate::model::Back { rotation: rotation(x[0], x[1], x[2]), ..back.clone() }.user_rotation();
    Ok(Alignment {
        yaw_pitch_roll_deg: crate::model::angles(user).map(f64::to_degrees),
        rms_before,
        rms_after,
        samples: used.len(),
        turns_deg: back.turns.map(f64::to_degrees),
        layers: None,
    })
}

impl Alignment {
    /// The quarter turn of the whole pair taken for the scene's up (degrees counter-clockwise,
    /// in [0, 360); 0 where the frame's own up was kept, or the turns were given).
    pub fn up_deg(&self) -> f64 {
        self.layers.map_or(0.0, |l| l.up_turn().to_degrees().rem_euclid(360.0))
    }

    /// What to tell a user whose pictures' turns were found (not given) and lie turned from
    /// each other, as a Theta's raw frame's do, or whose pair was taken as turned a quarter
    /// in the frame: the relative turn is the overlap's to find, up the scene's layers'.
    pub fn turns_note(&self) -> Option<String> {
        let [front, back] = self.turns_deg.map(|t| t.rem_euclid(360.0));
        let relative = (back - front).rem_euclid(360.0);
        let turned = relative.round() as i64 % 360 != 0;
        let up = self.up_deg().round() as i64 % 360 != 0;
        let fix = "if the sphere comes out on its side or upside down, give the camera's layout (--dual-layout theta-s for a Ricoh Theta S's raw frames) or both turns (--dual-turns FRONT,BACK)";
        match (turned, up) {
            (_, true) => Some(format!(
                "--align took the pair as turned {:.0}° in the frame (--dual-turns {front:.0},{back:.0}): the scene's horizon lies across the frame's up, and its smoother side was taken for the sky; {fix}",
                self.up_deg()
            )),
            (true, false) => Some(format!(
                "--align found the back picture turned {relative:.0}° from the front one in the frame (--dual-turns {front:.0},{back:.0}); which way is up the overlap cannot tell: {fix}"
            )),
            (false, false) => None,
        }
    }

    /// This alignment with the whole pair turned by `q` (radians) in the frame: the front
    /// picture's turn `+q`, the back's `-q` (the back lens's frame mirrors the front's), the
    /// back lens's rotation seen from the turned front lens (`Rz(q) · R · Rz(-q)`).
    fn turned_by(&self, q: f64) -> Self {
        let [y, p, r] = self.yaw_pitch_roll_deg.map(f64::to_radians);
        let turn = rotation(0.0, 0.0, q);
        let user = turn * rotation(y, p, r) * turn.transpose();
        let [f, b] = self.turns_deg;
        let qd = q.to_degrees();
        Self {
            yaw_pitch_roll_deg: crate::model::angles(user).map(f64::to_degrees),
            turns_deg: [(f + qd).rem_euclid(360.0), (b - qd).rem_euclid(360.0)],
            ..*self
        }
    }
}

/// How the scene on a dual pair's sphere lies about the two axes that can be its up: the
/// frame's own (the front picture's up) and the one a quarter turn from it. Real scenes are
/// layered by height (sky, horizon, ground; ceiling, walls, floor): the elevation about the
/// true up explains more of the luma's variance, and more of its texture's (a smooth sky or
/// ceiling, a detailed ground), than about a horizontal axis, and the end above is the smoother.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layers {
    /// The share of the luma's variance explained by 15° bands of elevation about the frame's
    /// up (`[0]`) and about the axis a quarter turn counter-clockwise from it (`[1]`).
    pub explained: [f64; 2],
    /// The same of the texture's (the log of 1 + the luma's change over 0.5°).
    pub textured: [f64; 2],
    /// The mean luma difference between directions 0.5° apart (levels), within 50° of the
    /// quarter-turned axis's two ends: `[its +end, its -end]`.
    pub texture: [f64; 2],
    /// Directions of the sphere sampled.
    pub samples: usize,
}

/// The least share of the luma's variance the quarter-turned axis must explain, and how many
/// times the frame's own axis's product of the two shares its own must be, before the pair is
/// taken as turned a quarter in the frame.
const LAYERED: f64 = 0.1;
const LAYERED_RATIO: f64 = 5.0;

impl Layers {
    /// The quarter turn (radians, counter-clockwise) of the pair that brings the scene's up to
    /// the output's: a quarter turn either way where the quarter-turned axis is the layered
    /// one (its smoother end up), else none (the frame's own up is kept, upside down or not).
    pub fn up_turn(&self) -> f64 {
        let [own, quarter] = [0, 1].map(|i| self.explained[i] * self.textured[i]);
        if self.explained[1] < LAYERED || quarter < LAYERED_RATIO * own {
            return 0.0;
        }
        if self.texture[0] <= self.texture[1] { std::f64::consts::FRAC_PI_2 } else { -std::f64::consts::FRAC_PI_2 }
    }
}

/// [`Layers`] of dual frame `img` through `mapping` (aligned): a near-uniform spiral of
/// directions over the sphere, each sampled in the lens whose axis it is nearer.
pub fn layers(img: &DynamicImage, mapping: &Mapping) -> Result<Layers, AlignError> {
    let back = mapping.dual.as_ref().ok_or(AlignError::NotDual)?;
    layers_on(&Pictures::sharp(img, mapping, back), mapping)
}

/// [`layers`] on the frame's [`Pictures`].
fn layers_on(pictures: &Pictures, mapping: &Mapping) -> Result<Layers, AlignError> {
    let back = mapping.dual.as_ref().ok_or(AlignError::NotDual)?;
    let (front_img, back_img) = (&pictures.front, &pictures.back);
    let (split, fw, fh) = (f64::from(back.split), f64::from(pictures.width), f64::from(pictures.height));
    let inside = |p: &DVec2, x0: f64, x1: f64| p.x >= x0 + 1.0 && p.x <= x1 - 1.0 && p.y >= 1.0 && p.y <= fh - 1.0;
    let luma = |d: DVec3| -> Option<f64> {
        let front = || mapping.lens.project(d).filter(|p| inside(p, 0.0, split)).map(|p| front_img.at(p));
        let behind = || back.lens.project(back.direction(d)).filter(|p| inside(p, split, fw)).map(|p| back_img.at(p));
        if d.z >= 0.0 { front().or_else(behind) } else { behind().or_else(front) }
    };
    // The two axes in the front lens's frame: the output's up turned by the front picture's
    // turn (as the view is), and a quarter turn counter-clockwise from it.
    let tf = back.turns[0];
    let axes = [rotation(0.0, 0.0, tf) * DVec3::Y, rotation(0.0, 0.0, tf + std::f64::consts::FRAC_PI_2) * DVec3::Y];
    let n = 6000;
    let step = 0.5f64.to_radians();
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut seen = Vec::with_capacity(n);
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let (s, a) = ((1.0 - z * z).sqrt(), golden * i as f64);
        let d = DVec3::new(s * a.cos(), s * a.sin(), z);
        let Some(v) = luma(d) else { continue };
        // The luma's change over 0.5° along two directions across `d`.
        let t1 = d.cross(if d.x.abs() < 0.9 { DVec3::X } else { DVec3::Y }).normalize();
        let t2 = d.cross(t1);
        let change = [t1, t2].iter().filter_map(|&t| Some(luma((d + step * t).normalize())? - luma((d - step * t).normalize())?)).map(|g| g * g).sum::<f64>().sqrt() / 2.0;
        seen.push((d, v, change));
    }
    if seen.len() < MIN_DIRECTIONS {
        return Err(AlignError::TooFew(seen.len()));
    }
    // The share of the variance of `value` (of a sample) that 15° bands of elevation about
    // `axis` explain.
    let explained = |axis: DVec3, value: &dyn Fn(&(DVec3, f64, f64)) -> f64| {
        let mean = seen.iter().map(value).sum::<f64>() / seen.len() as f64;
        let total: f64 = seen.iter().map(|s| (value(s) - mean).powi(2)).sum();
        let mut bands = [(0.0f64, 0usize); 12];
        for s in &seen {
            let e = s.0.dot(axis).clamp(-1.0, 1.0).asin();
            let k = (((e + std::f64::consts::FRAC_PI_2) / std::f64::consts::PI * 12.0) as usize).min(11);
            bands[k].0 += value(s);
            bands[k].1 += 1;
        }
        let between: f64 = bands.iter().filter(|b| b.1 > 0).map(|(sum, k)| *k as f64 * (sum / *k as f64 - mean).powi(2)).sum();
        if total > 0.0 { between / total } else { 0.0 }
    };
    let cap = |end: f64| {
        let near: Vec<f64> = seen.iter().filter(|(d, _, _)| end * d.dot(axes[1]) > 40f64.to_radians().sin()).map(|s| s.2).collect();
        near.iter().sum::<f64>() / near.len().max(1) as f64
    };
    Ok(Layers {
        explained: axes.map(|a| explained(a, &|s| s.1)),
        textured: axes.map(|a| explained(a, &|s| s.2.ln_1p())),
        texture: [cap(1.0), cap(-1.0)],
        samples: seen.len(),
    })
}

/// [`estimate`] for each quarter turn of the back lens's picture in the frame (the front's as
/// `mapping` has it), from `mapping`'s back rotation: the turn whose overlap agrees best. How
/// the pair as a whole lies in the frame, which way is up, the overlap cannot tell: the
/// scene's [`Layers`] then say whether it lies a quarter turn from the frame's up.
pub fn estimate_turns(img: &DynamicImage, mapping: &Mapping) -> Result<Alignment, AlignError> {
    let back = mapping.dual.as_ref().ok_or(AlignError::NotDual)?;
    let pictures = Pictures::new(img, mapping, back);
    let user = back.user_rotation();
    // The four turns tried side by side (each on its own thread), then compared in order.
    let tries: Vec<Result<Alignment, AlignError>> = std::thread::scope(|s| {
        let tries: Vec<_> = [0.0f64, 90.0, 180.0, 270.0]
            .into_iter()
            .map(|turn| {
                let mut m = mapping.clone();
                let b = m.dual.as_mut().expect("a dual mapping");
                b.turns = [back.turns[0], turn.to_radians()];
                b.rotation = b.folded(user);
                let pictures = &pictures;
                s.spawn(move || estimate_on(pictures, &m))
            })
            .collect();
        tries.into_iter().map(|t| t.join().expect("a turn's alignment")).collect()
    });
    let mut best: Option<Alignment> = None;
    let mut last_error = None;
    for tried in tries {
        match tried {
            Ok(a) if best.as_ref().is_none_or(|b| a.rms_after < b.rms_after) => best = Some(a),
            Ok(_) => {}
            Err(e) => last_error = Some(e),
        }
    }
    let best = best.ok_or_else(|| last_error.expect("four tries"))?;
    // Too little of the sphere seen to tell its layers: the frame's own up stands.
    let Ok(found) = layers_on(&pictures, &apply(mapping, &best)) else { return Ok(best) };
    let best = Alignment { layers: Some(found), ..best };
    let q = found.up_turn();
    Ok(if q == 0.0 { best } else { best.turned_by(q) })
}

/// What [`exposure`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exposure {
    /// The gains (for the mapping's `Back::gains`).
    pub gains: crate::model::Gains,
    /// The mean absolute luma difference of the two lenses in the overlap (0-255 levels), before
    /// and after the gains.
    pub difference_before: f64,
    /// See `difference_before`.
    pub difference_after: f64,
    /// Directions of the overlap used.
    pub samples: usize,
}

/// `--match-exposure`: a gain a lens and channel that brings the two lenses' mean
/// levels in the overlap (above black) to their geometric mean, measured where both see the
/// scene through `mapping` (aligned first, where it is) on `img`, a dual frame (its luma for
/// YUV). `(black, white)`: the frame's black and white in the picture's normalised levels
/// (0 and 1 for RGB; video black and the depth's largest value for YUV luma, which deep
/// samples hold in a 16-bit picture). Samples near white in either lens, which a gain cannot
/// match, are left out.
pub fn exposure(img: &DynamicImage, mapping: &Mapping, (black, white): (f64, f64)) -> Result<Exposure, AlignError> {
    let back = mapping.dual.as_ref().ok_or(AlignError::NotDual)?;
    let (w, h) = (img.width(), img.height());
    let rgb = img.to_rgb32f();
    // Kept in the lens's half, columns x0..x1.
    let at = |p: DVec2, x0: u32, x1: u32| -> [f64; 3] {
        let size = ((x1 - x0) as usize, h as usize);
        [0, 1, 2].map(|c| bilinear(p, f64::from(x0), size, |a, b| f64::from(rgb.get_pixel(x0 + a as u32, b as u32)[c])))
    };
    let seen = overlap(mapping, back, w, h)?;
    let pairs: Vec<([f64; 3], [f64; 3])> = seen
        .iter()
        .map(|&(_, f, b)| (at(f, 0, back.split), at(b, back.split, w)))
        .filter(|(f, b)| f.iter().chain(b).all(|&v| v < 0.98 * white))
        .collect();
    if pairs.len() < MIN_DIRECTIONS {
        return Err(AlignError::Clipped { usable: pairs.len(), of: seen.len() });
    }
    let n = pairs.len() as f64;
    let mean = |back: bool| [0, 1, 2].map(|c| pairs.iter().map(|(f, b)| if back { b[c] } else { f[c] }).sum::<f64>() / n - black);
    // A lens whose overlap is black has no exposure to match: its gain is not observable.
    for (lens, m) in [("front", mean(false)), ("back", mean(true))] {
        let level = 255.0 * (0.299 * m[0] + 0.587 * m[1] + 0.114 * m[2]) / (white - black);
        if level < MIN_LIGHT {
            return Err(AlignError::Unlit { lens, level });
        }
    }
    let gains = crate::model::Gains::meeting(mean(false), mean(true));
    let luma = |v: [f64; 3]| 0.299 * v[0] + 0.587 * v[1] + 0.114 * v[2];
    let gained = |v: [f64; 3], g: [f64; 3]| [0, 1, 2].map(|c| black + (v[c] - black) * g[c]);
    let difference = |gf: [f64; 3], gb: [f64; 3]| 255.0 * pairs.iter().map(|(f, b)| (luma(gained(*f, gf)) - luma(gained(*b, gb))).abs()).sum::<f64>() / n;
    Ok(Exposure {
        gains,
        difference_before: difference([1.0; 3], [1.0; 3]),
        difference_after: difference(gains.front, gains.back),
        samples: pairs.len(),
    })
}

/// The directions of a dual frame's overlap band both lenses see inside their halves of a
/// `w × h` frame, with their front and back positions (frame coordinates).
fn overlap(mapping: &Mapping, back: &crate::model::Back, w: u32, h: u32) -> Result<Vec<(DVec3, DVec2, DVec2)>, AlignError> {
    let alpha = mapping.lens.fov();
    let overlap = alpha - std::f64::consts::PI;
    if overlap <= 0.0 {
        return Err(AlignError::NoOverlap(alpha.to_degrees()));
    }
    // Directions of the overlap band: polar angle from the front axis across the band (its
    // outer tenths left out, where a lens's rim is near), all the way round.
    let mut dirs = Vec::new();
    let (rings, around) = (12, 720);
    for i in 0..rings {
        let t = std::f64::consts::FRAC_PI_2 + overlap * 0.4 * ((i as f64 + 0.5) / rings as f64 * 2.0 - 1.0);
        for k in 0..around {
            let phi = k as f64 / around as f64 * std::f64::consts::TAU;
            dirs.push(DVec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos()));
        }
    }
    let (split, fw, fh) = (f64::from(back.split), f64::from(w), f64::from(h));
    let inside = |p: &DVec2, x0: f64, x1: f64| p.x >= x0 + 1.0 && p.x <= x1 - 1.0 && p.y >= 1.0 && p.y <= fh - 1.0;
    // The directions both lenses see, with their front and back positions.
    let used: Vec<(DVec3, DVec2, DVec2)> = dirs
        .into_iter()
        .filter_map(|d| {
            let f = mapping.lens.project(d).filter(|p| inside(p, 0.0, split))?;
            let b = back.lens.project(back.direction(d)).filter(|p| inside(p, split, fw))?;
            Some((d, f, b))
        })
        .collect();
    if used.len() < MIN_DIRECTIONS {
        return Err(AlignError::TooFew(used.len()));
    }
    Ok(used)
}

/// The least mean level above black (0-255 levels) in each lens's overlap that an exposure is
/// matched on.
const MIN_LIGHT: f64 = 2.0;

/// The least detail (the luma's standard deviation over the overlap, 0-255 levels) in each
/// lens's picture that an alignment is made on.
const MIN_DETAIL: f64 = 2.0;

/// The fewest directions of the overlap an alignment or an exposure match is made on (of the
/// 8640 it tries).
const MIN_DIRECTIONS: usize = 500;

/// `mapping` with the lenses' exposure `gains` (a dual mapping; one lens's is returned as it is).
pub fn with_gains(mapping: &Mapping, gains: crate::model::Gains) -> Mapping {
    let mut m = mapping.clone();
    if let Some(back) = &mut m.dual {
        back.gains = Some(gains);
    }
    m
}

/// `mapping` with the back lens turned as `a` found.
pub fn apply(mapping: &Mapping, a: &Alignment) -> Mapping {
    let mut m = mapping.clone();
    if let Some(back) = &mut m.dual {
        let [y, p, r] = a.yaw_pitch_roll_deg.map(f64::to_radians);
        let [front, behind] = a.turns_deg.map(f64::to_radians);
        // A front picture turned otherwise turns the view with it (as the mapping's set-up does).
        m.view.rotation = rotation(0.0, 0.0, front - back.turns[0]) * m.view.rotation;
        back.turns = [front, behind];
        back.rotation = back.folded(rotation(y, p, r));
    }
    m
}
