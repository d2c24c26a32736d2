//! Interleaved pixel data shared by the CPU reference and the GPU path: the channel types
//! (8 and 16 bits) and a borrowed view with geometry.md §4's samplers.

use glam::DVec2;
use wgpu::WriteOnly;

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

    /// geometry.md §4 sampling of channel `ch` at continuous position `p` (edges clamp).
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
            // Separable kernels on the `taps` pixels whose centres surround p, each axis's weights
            // normalised to sum 1 (Keys' cubic sums to 1 already; Lanczos-3 does not).
            Interp::Bicubic | Interp::Lanczos3 => {
                let n = interp.taps() as i64;
                let q = p - DVec2::splat(0.5);
                let (i0, j0) = (q.x.floor() as i64 - (n / 2 - 1), q.y.floor() as i64 - (n / 2 - 1));
                let weights = |base: i64, x: f64| -> Vec<f64> {
                    let w: Vec<f64> = (0..n).map(|k| interp.weight(x - (base + k) as f64)).collect();
                    let s: f64 = w.iter().sum();
                    w.into_iter().map(|v| v / s).collect()
                };
                let (wx, wy) = (weights(i0, q.x), weights(j0, q.y));
                let mut v = 0.0;
                for (dj, wj) in wy.iter().enumerate() {
                    let row: f64 = wx.iter().enumerate().map(|(di, wi)| wi * self.texel(i0 + di as i64, j0 + dj as i64, ch)).sum();
                    v += wj * row;
                }
                v
            }
        }
    }
}

/// The CPU twin of the 8-bit routes' fixed-point bilinear sampling (`footprint` and `mix8` in
/// shaders/fixed_point.wgsl), step for step: the position `q` in f32, the weights rounded to
/// 1/256 across and 1/65536 down, each row exact in 16 bits, one rounding (halves up) at the
/// end. It tells the arithmetic's own rounding apart from the chain's, and is what a change to
/// `mix8` is held to.
pub fn bilinear8_fixed(src: View<'_, u8>, q: glam::Vec2, ch: usize) -> u8 {
    let r = q - glam::Vec2::splat(0.5);
    let r0 = r.floor();
    let wx = ((r.x - r0.x) * 256.0 + 0.5).floor() as u32;
    let wy = ((r.y - r0.y) * 65536.0 + 0.5).floor() as u32;
    let (i, j) = (r0.x as i64, r0.y as i64);
    let t = |di: i64, dj: i64| src.texel(i + di, j + dj, ch) as u32;
    // Each row a (256 - w) + b w in 16 bits, then top (65536 - wy) + bottom wy, rounded.
    let top = (t(0, 0) << 8) + t(1, 0) * wx - t(0, 0) * wx;
    let bottom = (t(0, 1) << 8) + t(1, 1) * wx - t(0, 1) * wx;
    let v = (u64::from(top) << 16) + u64::from(bottom) * u64::from(wy) - u64::from(top) * u64::from(wy) + 0x80_0000;
    (v >> 24) as u8
}

/// RGB pixels to RGBA words with alpha 255, written straight into `dst` (a mapped GPU buffer,
/// or ordinary memory through [`WriteOnly::from_mut`]), which holds exactly the RGBA pixels.
/// Sixteen pixels at a time, with byte shuffles where the CPU has SSSE3 (x86-64 CPUs since
/// 2006), else as three words in and four out; the rest one by one.
pub fn rgb_to_rgba(dst: WriteOnly<'_, [u8]>, src: &[u8]) {
    #[cfg(target_arch = "x86_64")]
    let simd = std::arch::is_x86_feature_detected!("ssse3");
    #[cfg(not(target_arch = "x86_64"))]
    let simd = false;
    rgb_to_rgba_with(dst, src, simd);
}

fn rgb_to_rgba_with(dst: WriteOnly<'_, [u8]>, src: &[u8], simd: bool) {
    assert!(src.len() % 3 == 0 && dst.len() == src.len() / 3 * 4, "RGB pixels and room for exactly them as RGBA");
    #[cfg(target_arch = "x86_64")]
    if simd && src.len() > 48 && src.len() % 48 != 0 {
        // Sixteen pixels at a time, and the last sixteen once more, overlapping the blocks
        // before (the same values written twice), instead of the rest one by one: the cached
        // route writes rows in pieces of 128 pixels, the last one narrower (src/gpu/mod.rs,
        // `Strips`).
        let mut dst = dst;
        let n = src.len() / 3;
        let whole = n / 16 * 16;
        // SAFETY: `simd` is only true where the CPU has SSSE3.
        unsafe {
            rgb_to_rgba_ssse3(dst.slice(..4 * whole).into_chunks::<64>().0, &src[..3 * whole]);
            rgb_to_rgba_ssse3(dst.slice(4 * (n - 16)..).into_chunks::<64>().0, &src[3 * (n - 16)..]);
        }
        return;
    }
    let (blocks, mut rest) = dst.into_chunks::<64>();
    let (whole, tail) = src.split_at(blocks.len() * 48);
    if simd {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `simd` is only true where the CPU has SSSE3.
        unsafe {
            rgb_to_rgba_ssse3(blocks, whole)
        };
    } else {
        for (d, s) in blocks.into_iter().zip(whole.chunks_exact(48)) {
            let mut px = [0; 64];
            rgb_to_rgba_words(&mut px, s);
            d.write(px);
        }
    }
    let mut px = [0; 64];
    rgb_to_rgba_words(&mut px[..rest.len()], tail);
    rest.copy_from_slice(&px[..rest.len()]);
}

/// [`rgb_to_rgba`] of whole groups of sixteen pixels, 48 bytes in and 64 out.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "ssse3")]
fn rgb_to_rgba_ssse3(dst: WriteOnly<'_, [[u8; 64]]>, src: &[u8]) {
    use std::arch::x86_64::{__m128i, _mm_loadu_si128, _mm_or_si128, _mm_set1_epi32, _mm_setr_epi8, _mm_shuffle_epi8};
    // Bytes 0-11 of a 16-byte load (or 4-15 for the last one) to four RGBA words, alpha 0.
    let spread = _mm_setr_epi8(0, 1, 2, -1, 3, 4, 5, -1, 6, 7, 8, -1, 9, 10, 11, -1);
    let spread_last = _mm_setr_epi8(4, 5, 6, -1, 7, 8, 9, -1, 10, 11, 12, -1, 13, 14, 15, -1);
    let alpha = _mm_set1_epi32(0xff00_0000_u32 as i32);
    for (d, s) in dst.into_iter().zip(src.chunks_exact(48)) {
        let s = s.as_ptr();
        // SAFETY: `s` points at 48 readable bytes: the loads read bytes 0-15, 12-27, 24-39 and
        // 32-47 (unaligned).
        let px: [__m128i; 4] = unsafe {
            [
                _mm_shuffle_epi8(_mm_loadu_si128(s.cast::<__m128i>()), spread),
                _mm_shuffle_epi8(_mm_loadu_si128(s.add(12).cast::<__m128i>()), spread),
                _mm_shuffle_epi8(_mm_loadu_si128(s.add(24).cast::<__m128i>()), spread),
                _mm_shuffle_epi8(_mm_loadu_si128(s.add(32).cast::<__m128i>()), spread_last),
            ]
        };
        // SAFETY: four 16-byte vectors are 64 bytes, any bit pattern a valid byte.
        d.write(unsafe { std::mem::transmute::<[__m128i; 4], [u8; 64]>(px.map(|p| _mm_or_si128(p, alpha))) });
    }
}

/// [`rgb_to_rgba`] without SIMD: four pixels at a time as three words in and four out, the
/// rest one by one.
fn rgb_to_rgba_words(dst: &mut [u8], src: &[u8]) {
    const ALPHA: u32 = 0xff00_0000;
    let mut d = dst.chunks_exact_mut(16);
    let mut s = src.chunks_exact(12);
    for (d, s) in (&mut d).zip(&mut s) {
        let word = |i: usize| u32::from_le_bytes(s[i..i + 4].try_into().expect("four bytes"));
        let (a, b, c) = (word(0), word(4), word(8));
        let px = [a | ALPHA, (a >> 24) | (b << 8) | ALPHA, (b >> 16) | (c << 16) | ALPHA, (c >> 8) | ALPHA];
        for (d, p) in d.chunks_exact_mut(4).zip(px) {
            d.copy_from_slice(&p.to_le_bytes());
        }
    }
    for (d, s) in d.into_remainder().chunks_exact_mut(4).zip(s.remainder().chunks_exact(3)) {
        d.copy_from_slice(&[s[0], s[1], s[2], 255]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb_becomes_rgba_words() {
        // Every length from none to 40 pixels: groups of sixteen (the SIMD path, with the last
        // sixteen again past the first sixteen), of four, and pixels left over; and the word
        // path alone on the same data.
        for n in 0..=40usize {
            let rgb: Vec<u8> = (0..3 * n).map(|i| (i * 7 + 1) as u8).collect();
            let want: Vec<u8> = rgb.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect();
            let mut rgba = vec![0u8; 4 * n];
            rgb_to_rgba(WriteOnly::from_mut(&mut rgba[..]), &rgb);
            assert_eq!(rgba, want, "{n} pixels");
            let mut words = vec![0u8; 4 * n];
            rgb_to_rgba_with(WriteOnly::from_mut(&mut words[..]), &rgb, false);
            assert_eq!(words, want, "{n} pixels without SIMD");
        }
    }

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
