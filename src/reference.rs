//! The f64 CPU reference renderer: SPEC §3 and §7-§9's chain through [`Mapping`] and SPEC §4's samplers,
//! pixel by pixel. It is slow and plain on purpose; the GPU result is tested against it.

use glam::DVec2;

use crate::geometry::Mapping;
use crate::raster::{Channel, View};
use crate::Interp;

/// Renders the corrected image of `src` on the CPU in f64. Outside the image circle every
/// channel gets the fill (0: black, and transparent where the last channel is alpha).
pub fn render<T: Channel>(src: View<'_, T>, mapping: &Mapping, interp: Interp) -> Vec<T> {
    let (w, h) = (mapping.view.width, mapping.view.height);
    render_plane(src, mapping, interp, (w, h), DVec2::ONE, DVec2::ZERO, T::default())
}

/// Renders one plane whose samples sit on the frame's grid at `plane · scale + offset` (a
/// subsampled chroma plane, by its siting) into an `out_size` plane of the same kind: the
/// chain runs in frame coordinates, as the shader's does. `fill` goes outside the circle.
pub fn render_plane<T: Channel>(
    src: View<'_, T>,
    mapping: &Mapping,
    interp: Interp,
    out_size: (u32, u32),
    scale: DVec2,
    offset: DVec2,
    fill: T,
) -> Vec<T> {
    let (w, h) = out_size;
    let mut out = vec![fill; w as usize * h as usize * src.channels];
    for row in 0..h {
        for col in 0..w {
            let frame = (DVec2::new(f64::from(col), f64::from(row)) + 0.5) * scale + offset;
            let Some(p) = mapping.source_position(frame) else { continue };
            let q = (p - offset) / scale;
            // Outside the picture there is no source either (SPEC §8).
            if q.x < 0.0 || q.y < 0.0 || q.x > f64::from(src.width) || q.y > f64::from(src.height) {
                continue;
            }
            let base = (row as usize * w as usize + col as usize) * src.channels;
            for ch in 0..src.channels {
                out[base + ch] = T::from_f64(src.sample(q, ch, interp));
            }
        }
    }
    out
}
