//! 8-bit 4:4:4 planes packed into RGBA words for CPU adapters, and taken apart again.

use super::format::Chroma;
use crate::gpu::Remapper;

/// Whether `chroma`'s frames go to `remapper`'s GPU packed ([`crate::gpu::Profile::packs_444`]):
/// 4:4:4 frames, whose three planes (four with alpha) share one grid, go as one plane
/// of (Y, U, V, 0) or (Y, U, V, A) words, packed on upload and taken apart on readback: one
/// footprint a pixel samples them all, with the same bytes as plane by plane. (Subsampled U and V as one plane of pairs
/// were no faster: the packing cost what the GPU saved.)
pub(super) fn packs(chroma: &Chroma, remapper: &Remapper) -> bool {
    remapper.context().profile().packs_444 && chroma.bits == 8 && chroma.planes == 2 && chroma.sub == (1, 1)
}

/// Packs the samples of three planes of the same size, and an alpha plane if there is one,
/// into RGBA words, the fourth byte alpha or 0 (sixteen pixels at a time in SSE2 on x86-64;
/// the rest one by one).
pub(super) fn pack_words(dst: &mut [u8], [y, u, v]: [&[u8]; 3], a: Option<&[u8]>) {
    let n = dst.len() / 4;
    #[cfg(target_arch = "x86_64")]
    let done = {
        let done = n / 16 * 16;
        // SAFETY: SSE2 is part of x86-64.
        unsafe { sse2::pack(&mut dst[..4 * done], [y, u, v], a) };
        done
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    for i in done..n {
        dst[4 * i..4 * i + 4].copy_from_slice(&[y[i], u[i], v[i], a.map_or(0, |a| a[i])]);
    }
}

/// The inverse of [`pack_words`]: the words' bytes into three planes, or four (alpha last).
pub(super) fn unpack_words(words: &[u8], planes: &mut [&mut [u8]]) {
    let n = words.len() / 4;
    #[cfg(target_arch = "x86_64")]
    let done = {
        let done = n / 16 * 16;
        // SAFETY: SSE2 is part of x86-64.
        unsafe { sse2::unpack(&words[..4 * done], planes) };
        done
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    for i in done..n {
        for (c, plane) in planes.iter_mut().enumerate() {
            plane[i] = words[4 * i + c];
        }
    }
}

/// [`pack_words`] and [`unpack_words`] on whole blocks of sixteen pixels, in SSE2 (part of
/// x86-64).
#[cfg(target_arch = "x86_64")]
mod sse2 {
    use std::arch::x86_64::*;

    /// The sixteen bytes from byte `16 k` of `p`.
    #[target_feature(enable = "sse2")]
    fn load(p: &[u8], k: usize) -> __m128i {
        let b: &[u8; 16] = p[16 * k..16 * k + 16].try_into().expect("16 bytes");
        // SAFETY: 16 readable bytes (checked above); an unaligned load.
        unsafe { _mm_loadu_si128(b.as_ptr().cast()) }
    }

    #[target_feature(enable = "sse2")]
    fn store(p: &mut [u8], k: usize, v: __m128i) {
        let b: &mut [u8; 16] = (&mut p[16 * k..16 * k + 16]).try_into().expect("16 bytes");
        // SAFETY: 16 writable bytes (checked above); an unaligned store.
        unsafe { _mm_storeu_si128(b.as_mut_ptr().cast(), v) }
    }

    /// `dst`: whole blocks of sixteen words.
    #[target_feature(enable = "sse2")]
    pub(super) fn pack(dst: &mut [u8], [y, u, v]: [&[u8]; 3], alpha: Option<&[u8]>) {
        for k in 0..dst.len() / 64 {
            let (a, b, c) = (load(y, k), load(u, k), load(v, k));
            let d = alpha.map_or(_mm_setzero_si128(), |p| load(p, k));
            // (Y, U) byte pairs and (V, A) byte pairs, pixels 0-7 and 8-15.
            let yu = [_mm_unpacklo_epi8(a, b), _mm_unpackhi_epi8(a, b)];
            let v0 = [_mm_unpacklo_epi8(c, d), _mm_unpackhi_epi8(c, d)];
            for h in 0..2 {
                store(dst, 4 * k + 2 * h, _mm_unpacklo_epi16(yu[h], v0[h]));
                store(dst, 4 * k + 2 * h + 1, _mm_unpackhi_epi16(yu[h], v0[h]));
            }
        }
    }

    /// `words`: whole blocks of sixteen words; `planes`: three or four.
    #[target_feature(enable = "sse2")]
    pub(super) fn unpack(words: &[u8], planes: &mut [&mut [u8]]) {
        let byte = _mm_set1_epi32(0xff);
        for k in 0..words.len() / 64 {
            let w = [0, 1, 2, 3].map(|j| load(words, 4 * k + j));
            for (c, plane) in planes.iter_mut().enumerate() {
                // Byte c of the sixteen words, narrowed twice (each value below 256).
                let b = w.map(|v| _mm_and_si128(_mm_srl_epi32(v, _mm_cvtsi32_si128(8 * c as i32)), byte));
                store(plane, k, _mm_packus_epi16(_mm_packs_epi32(b[0], b[1]), _mm_packs_epi32(b[2], b[3])));
            }
        }
    }
}

/// An output frame of packed 4:4:4 from the GPU's output plane `words` into `out` (Y, U, V
/// and, where `out` has room for it, A planes back to back).
pub(super) fn unpack_frame(out: &mut [u8], words: &[u8]) {
    let mut planes: Vec<&mut [u8]> = out.chunks_exact_mut(words.len() / 4).collect();
    unpack_words(words, &mut planes);
}
