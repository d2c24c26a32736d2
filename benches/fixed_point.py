#!/usr/bin/env python3
"""How far fixed-point bilinear weights move 8-bit results from exact rounding (NOTES step 12).

Random 2 x 2 footprints like the tests' content (a smooth level plus up to ±38 levels of noise
per texel) and random f32 fractions; each variant against round(exact bilinear):

- pure: 8-bit weights both ways, rounding after each pass (two channels a word);
- hybrid16: each row exact in a 16-bit field (8-bit x weight), 16-bit y weight, one rounding
  (what mix8 in shaders/fixed_point.wgsl does);
- hybrid8: the same with an 8-bit y weight.

    pip install numpy
    python3 benches/fixed_point.py
"""
import numpy as np

rng = np.random.default_rng(1)
N = 2_000_000
base = rng.uniform(0.15, 0.85, N) * 255


def texel():
    return np.clip(np.round(base + rng.uniform(-38, 38, N) + rng.uniform(-5, 5, N)), 0, 255)


a, b, c, d = texel(), texel(), texel(), texel()
fx = rng.random(N).astype(np.float32)
fy = rng.random(N).astype(np.float32)
exact = (a * (1 - fx.astype(np.float64)) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy
want = np.floor(exact + 0.5)

A, B, C, D = (v.astype(np.int64) for v in (a, b, c, d))
wx = np.floor(fx * 256 + 0.5).astype(np.int64)
wy = np.floor(fy * 256 + 0.5).astype(np.int64)
wy16 = np.floor(fy.astype(np.float64) * 65536 + 0.5).astype(np.int64)

top = (A * (256 - wx) + B * wx + 128) >> 8
bot = (C * (256 - wx) + D * wx + 128) >> 8
pure = (top * (256 - wy) + bot * wy + 128) >> 8
top16 = A * (256 - wx) + B * wx
bot16 = C * (256 - wx) + D * wx
hybrid16 = (top16 * (65536 - wy16) + bot16 * wy16 + (1 << 23)) >> 24
hybrid8 = (top16 * (256 - wy) + bot16 * wy + (1 << 15)) >> 16
assert (top16 * (65536 - wy16) + bot16 * wy16 + (1 << 23)).max() < 2**32, "overflows 32 bits"

for name, got in [("pure", pure), ("hybrid16", hybrid16), ("hybrid8", hybrid8)]:
    diff = np.abs(got - want)
    print(f"{name:9} equal {(diff == 0).mean():.3f}  within 1 level {(diff <= 1).mean():.4f}  max {diff.max():.0f}")
