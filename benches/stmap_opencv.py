#!/usr/bin/env python3
"""Applies a `defish map` STMap with OpenCV's remap and compares it with `defish correct`.

    pip install opencv-python-headless numpy
    python3 benches/stmap_opencv.py [path/to/defish]

Renders a synthetic 1600x1200 fisheye, writes the STMap of a turned perspective view and the
corrected picture, applies the map with cv2.remap (bilinear, edges replicated, the fill where the
map's blue channel is 0) and prints the PSNR between the two."""
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

defish = sys.argv[1] if len(sys.argv) > 1 else "target/release/defish"
view = ["--circle", "800,600,600", "--projection", "perspective", "--hfov", "120", "--yaw", "20"]
with tempfile.TemporaryDirectory() as d:
    src, stmap, out = (os.path.join(d, n) for n in ("fisheye.png", "map.tif", "out.png"))
    subprocess.run([defish, "synth", src, "--canvas", "1600x1200"], check=True)
    subprocess.run([defish, "map", "-o", stmap, "--source-size", "1600x1200", *view], check=True)
    subprocess.run([defish, "correct", src, "-o", out, *view], check=True)
    m = cv2.imread(stmap, cv2.IMREAD_UNCHANGED)[:, :, ::-1]  # OpenCV reads BGR
    picture = cv2.imread(src)
    h, w = picture.shape[:2]
    map_x = (m[:, :, 0] * w - 0.5).astype(np.float32)
    map_y = ((1.0 - m[:, :, 1]) * h - 0.5).astype(np.float32)
    applied = cv2.remap(picture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    applied[m[:, :, 2] == 0] = 0
    corrected = cv2.imread(out)
    mse = np.mean((applied.astype(float) - corrected.astype(float)) ** 2)
    worst = np.abs(applied.astype(int) - corrected.astype(int)).max()
    print(f"cv2.remap of the STMap against defish correct: {10 * np.log10(255**2 / mse):.1f} dB, worst {worst} levels")
