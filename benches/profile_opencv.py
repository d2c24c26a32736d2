#!/usr/bin/env python3
"""`defish map --lens-profile ID --projection perspective` (no --hfov: the lens's own camera
matrix and the picture's size) against OpenCV's cv2.fisheye.initUndistortRectifyMap(K, D, I, K,
size) with the profile's K and D, at the calibrated size and at half of it (K scaled about the
picture's corner, as a resize moves pixel centres: f/2, c' = (c + 0.5)/2 - 0.5).

OpenCV's map is in pixel indices (centres at integers), defish's STMap in geometry.md §1
coordinates (centres at +0.5): x_cv = R W - 0.5, y_cv = (1 - G) H - 0.5. Compared where defish has
a source. Needs opencv-python-headless and numpy.

  python3 benches/profile_opencv.py [DEFISH] [ID...]
"""
import os, subprocess, sys, tempfile
os.environ.setdefault('OPENCV_IO_ENABLE_OPENEXR', '1')
import cv2
import numpy as np

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'
IDS = sys.argv[2:] or [
    '-gopro-hero11blackmini-linear-3840x2160@50000-no-eis',
    'DJI/DJI_MINI 2_12.3__4k_16by9_3840x2160-29.97fps',
    'insta360-go2-linear-768x432@29970-eis',
]

import gzip
TABLE = [l.split('\t') for l in gzip.open(os.path.join(os.path.dirname(__file__), '..', 'assets', 'lens-profiles', 'gyroflow.tsv.gz'), 'rt', encoding='utf-8') if not l.startswith('#')]
worst_all = 0.0
for pid in IDS:
    # The profile's numbers, from the packed table the binary ships (its ID: the identifier,
    # else the file without .json).
    row = [r for r in TABLE if (r[0] or r[24].strip()[:-len('.json')]) == pid][0]
    fx, skew, cx, fy, cy = map(float, row[9:14])
    D = np.array(list(map(float, row[14:18])))
    prof = {'width': int(row[6]), 'height': int(row[7])}
    W, H = prof['width'], prof['height']
    for scale in (1, 2):
        w, h = W // scale, H // scale
        sx, sy = w / W, h / H
        K = np.array([[fx * sx, skew * sx, (cx + 0.5) * sx - 0.5], [0, fy * sy, (cy + 0.5) * sy - 0.5], [0, 0, 1]])
        m1, m2 = cv2.fisheye.initUndistortRectifyMap(K, D, np.eye(3), K, (w, h), cv2.CV_32FC1)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, 'map.tif')
            subprocess.run([DEFISH, 'map', '-o', path, '--source-size', f'{w}x{h}', '--lens-profile', pid, '--projection', 'perspective'], check=True)
            st = cv2.imread(path, cv2.IMREAD_UNCHANGED)[:, :, ::-1]  # BGR -> RGB
        assert st.shape[:2] == (h, w), (st.shape, w, h)
        x = st[:, :, 0].astype(np.float64) * w - 0.5
        y = (1.0 - st[:, :, 1].astype(np.float64)) * h - 0.5
        ok = st[:, :, 2] > 0.5
        err = np.hypot(x - m1, y - m2)[ok]
        worst = float(err.max())
        worst_all = max(worst_all, worst)
        print(f'{pid} at {w}x{h}: {ok.mean() * 100:.1f} % of the view has a source; worst {worst:.5f} px, mean {err.mean():.6f} px')
print(f'worst over all: {worst_all:.5f} px (bar 0.01)')
sys.exit(0 if worst_all <= 0.01 else 1)
