//! The buffer route: a texture in, a storage buffer out, made in bands of rows that fit one
//! binding each. Rows are whole invocations' worth of pixels.

use crate::gpu::*;

/// Pixels of a row one invocation makes at a time on a buffer route: a group of four (the
/// buffer route) or a block of sixteen (the cached route, whose invocations make whole rows).
pub(in crate::gpu) fn pixels_per_invocation(route: Route) -> u32 {
    if route == Route::Cached { 16 } else { 4 }
}

/// Bytes of an output row on a buffer route: whole invocations' worth of pixels, as the shader
/// writes them.
pub(in crate::gpu) fn row_bytes(spec: &PlaneSpec, route: Route) -> u32 {
    let px = pixels_per_invocation(route);
    spec.out_width.div_ceil(px) * px * spec.format.bytes_per_pixel()
}

pub(in crate::gpu) fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}
