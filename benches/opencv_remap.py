#!/usr/bin/env python3
"""OpenCV's cv2.remap on a precomputed map, the same geometry as defish (geometry.md §3: a centred
inscribed circle, 180° lens, 180° × 180° latitude-longitude output), bilinear, edges clamped.

Prints one line a size: the median (min-max) milliseconds of cv2.remap alone on an RGBA frame,
the map built once beforehand, as `defish bench` measures its stream case. Compare with the
`stream` rows of `defish bench` on the same machine.

    pip install numpy opencv-python-headless
    python3 benches/opencv_remap.py 1024 2048 4096
"""
import statistics
import sys
import time

import cv2
import numpy as np


def latlong_map(side: int):
    """Source positions (x, y) of every output pixel centre, geometry.md §3, in f64, as float32 maps
    in OpenCV's convention (pixel centres at integers: subtract 0.5)."""
    c = r = side / 2.0
    fov = np.pi
    cols = (np.arange(side) + 0.5) / side
    rows = (np.arange(side) + 0.5) / side
    lam = (cols - 0.5) * fov
    colat = rows * np.pi
    lam, colat = np.meshgrid(lam, colat)
    d = np.stack([np.sin(colat) * np.sin(lam), np.cos(colat), np.sin(colat) * np.cos(lam)])
    theta = np.arccos(np.clip(d[2], -1, 1))
    phi = np.arctan2(d[1], d[0])
    rr = 2 * theta / fov
    x = c + r * rr * np.cos(phi)
    y = c - r * rr * np.sin(phi)
    return (x - 0.5).astype(np.float32), (y - 0.5).astype(np.float32)


def frame(side: int):
    yy, xx = np.mgrid[0:side, 0:side]
    img = np.zeros((side, side, 4), np.uint8)
    img[..., 0] = (xx * 7 ^ yy * 3) & 255
    img[..., 1] = (yy * 5) & 255
    img[..., 2] = ((xx + yy) * 2) & 255
    img[..., 3] = 255
    return img


def main():
    sizes = [int(s) for s in sys.argv[1:]] or [1024, 2048, 4096]
    print(f"cv2 {cv2.__version__}, {cv2.getNumThreads()} threads")
    for side in sizes:
        mx, my = latlong_map(side)
        # The fixed-point form cv2.remap uses internally, made once like the float map.
        m1, m2 = cv2.convertMaps(mx, my, cv2.CV_16SC2)
        img = frame(side)
        for name, a, b in [("float map", mx, my), ("fixed-point map", m1, m2)]:
            cv2.remap(img, a, b, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            times = []
            for _ in range(9 if side <= 2048 else 5):
                t = time.perf_counter()
                cv2.remap(img, a, b, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                times.append((time.perf_counter() - t) * 1e3)
            print(f"{side}x{side} RGBA, {name}: {statistics.median(times):.1f} ms "
                  f"({min(times):.1f}-{max(times):.1f})")


if __name__ == "__main__":
    main()
