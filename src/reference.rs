//! The f64 CPU reference renderer: SPEC §3's chain through [`Mapping`] and SPEC §4's samplers,
//! pixel by pixel. It is slow and plain on purpose; the GPU result is tested against it.

use crate::geometry::Mapping;
use crate::raster::{Channel, View};
use crate::Interp;

/// Renders the corrected image of `src` on the CPU in f64. Outside the image circle every
/// channel gets the fill (0: black, and transparent where the last channel is alpha).
pub fn render<T: Channel>(src: View<'_, T>, mapping: &Mapping, interp: Interp) -> Vec<T> {
    let (w, h) = (mapping.output.width, mapping.output.height);
    let mut out = vec![T::default(); w as usize * h as usize * src.channels];
    for row in 0..h {
        for col in 0..w {
            let Some(p) = mapping.source_of_pixel(col, row) else { continue };
            let base = (row as usize * w as usize + col as usize) * src.channels;
            for ch in 0..src.channels {
                out[base + ch] = T::from_f64(src.sample(p, ch, interp));
            }
        }
    }
    out
}
