//! Interleaved pixel data shared by the CPU reference and the GPU path: the channel types
//! (8 and 16 bits) and a borrowed view with SPEC §4's samplers.

use glam::DVec2;

use crate::Interp;

/// A channel type the reference can read and write: 8- or 16-bit unsigned.
pub trait Channel: Copy + Default + Into<f64> + Send + Sync + 'static {
    /// The largest value (white, opaque).
    const MAX: Self;
    /// `v` rounded to the nearest level (halves up) and clamped to the type's range.
    fn from_f64(v: f64) -> Self;
}

impl Channel for u8 {
    const MAX: Self = u8::MAX;
    fn from_f64(v: f64) -> Self {
        (v + 0.5).floor().clamp(0.0, 255.0) as u8
    }
}

impl Channel for u16 {
    const MAX: Self = u16::MAX;
    fn from_f64(v: f64) -> Self {
        (v + 0.5).floor().clamp(0.0, 65535.0) as u16
    }
}

/// A borrowed interleaved image: `channels` samples a pixel, rows packed with no padding.
#[derive(Debug, Clone, Copy)]
pub struct View<'a, T> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Samples a pixel.
    pub channels: usize,
    /// `width * height * channels` samples, row by row.
    pub data: &'a [T],
}

impl<T: Channel> View<'_, T> {
    fn texel(&self, i: i64, j: i64, ch: usize) -> f64 {
        let i = i.clamp(0, i64::from(self.width) - 1) as usize;
        let j = j.clamp(0, i64::from(self.height) - 1) as usize;
        self.data[(j * self.width as usize + i) * self.channels + ch].into()
    }

    /// SPEC §4 sampling of channel `ch` at continuous position `p` (edges clamp).
    pub fn sample(&self, p: DVec2, ch: usize, interp: Interp) -> f64 {
        match interp {
            Interp::Nearest => self.texel(p.x.floor() as i64, p.y.floor() as i64, ch),
            Interp::Bilinear => {
                // The four pixels whose centres surround p, weighted by distance to them.
                let q = p - DVec2::splat(0.5);
                let (i, j) = (q.x.floor(), q.y.floor());
                let (fx, fy) = (q.x - i, q.y - j);
                let (i, j) = (i as i64, j as i64);
                let top = self.texel(i, j, ch) * (1.0 - fx) + self.texel(i + 1, j, ch) * fx;
                let bottom =
                    self.texel(i, j + 1, ch) * (1.0 - fx) + self.texel(i + 1, j + 1, ch) * fx;
                top * (1.0 - fy) + bottom * fy
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_at_centres_is_exact_and_halfway_is_the_mean() {
        let data = [0u8, 100, 200, 50];
        let v = View { width: 2, height: 2, channels: 1, data: &data };
        assert_eq!(v.sample(DVec2::new(0.5, 0.5), 0, Interp::Bilinear), 0.0);
        assert_eq!(v.sample(DVec2::new(1.5, 1.5), 0, Interp::Bilinear), 50.0);
        assert_eq!(v.sample(DVec2::new(1.0, 0.5), 0, Interp::Bilinear), 50.0);
        assert_eq!(v.sample(DVec2::new(1.0, 1.0), 0, Interp::Bilinear), 87.5);
        // Edges clamp to the edge pixel.
        assert_eq!(v.sample(DVec2::new(-3.0, 0.2), 0, Interp::Bilinear), 0.0);
        assert_eq!(v.sample(DVec2::new(1.99, 0.0), 0, Interp::Nearest), 100.0);
        assert_eq!(v.sample(DVec2::new(2.0, 0.0), 0, Interp::Nearest), 100.0);
    }
}
