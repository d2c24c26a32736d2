#!/usr/bin/env python3
"""defish --calib against OpenCV's cv::fisheye on a real calibrated photograph.

The TUM VI camera of ../shared/fixtures/real/ (512 x 512, 16-bit) with its kalibr
Kannala-Brandt calibration, corrected into perspective views by `defish correct --calib` and
by cv2.fisheye.initUndistortRectifyMap + cv2.remap (bilinear); prints the PSNR (16-bit peak)
over the output pixels whose source is at least a pixel inside the picture.

    pip install opencv-python-headless numpy
    cargo build --release && python3 benches/opencv_fisheye.py
"""
import math
import os
import re
import subprocess
import sys
import tempfile

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIX = os.path.join(ROOT, "..", "shared", "fixtures", "real")
PHOTO = os.path.join(FIX, "kb_tumvi_cam0_512x512_16bit.png")
CALIB = os.path.join(FIX, "kb_tumvi_camchain-imucam-imucalib.yaml")
DEFISH = os.path.join(ROOT, "target", "release", "defish")


def camchain_cam0(path):
    """cam0's `intrinsics` (fu, fv, pu, pv) and `distortion_coeffs` (k1..k4) of a kalibr
    camchain, read from the file (its flow lists may run over several lines)."""
    text = open(path).read()
    block = re.search(r"^cam0:\n((?:[ \t].*\n?|\n)*)", text, re.M).group(1)
    field = lambda name: [float(v) for v in re.search(name + r":\s*\[([^\]]*)\]", block, re.S).group(1).split(",")]
    return field("intrinsics"), np.array(field("distortion_coeffs"))


(FU, FV, PU, PV), KB = camchain_cam0(CALIB)


def rotation(yaw, pitch, roll):
    """geometry.md §9: Ry(yaw) Rx(pitch) Rz(roll), degrees, in our y-up frame."""
    y, p, r = map(math.radians, (yaw, pitch, roll))
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), math.sin(p)], [0, -math.sin(p), math.cos(p)]])
    rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    return ry @ rx @ rz


def compare(w, h, hfov, ypr):
    src = cv2.imread(PHOTO, cv2.IMREAD_UNCHANGED).astype(np.float32)
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "out.png")
        yaw, pitch, roll = ypr
        subprocess.run([DEFISH, "correct", PHOTO, "-o", out, "--calib", CALIB, "--projection", "perspective",
                        "--hfov", str(hfov), "--yaw", str(yaw), "--pitch", str(pitch), "--roll", str(roll),
                        "--size", f"{w}x{h}"], check=True)
        got = cv2.imread(out, cv2.IMREAD_UNCHANGED).astype(np.float32)
    f = (w / 2) / math.tan(math.radians(hfov) / 2)
    # OpenCV's pixel centres are at integers: our centre W/2 is W/2 - 0.5.
    p = np.array([[f, 0, w / 2 - 0.5], [0, f, h / 2 - 0.5], [0, 0, 1]])
    k = np.array([[FU, 0, PU], [0, FV, PV], [0, 0, 1]])
    flip = np.diag([1.0, -1.0, 1.0])  # our y up against OpenCV's y down
    r_cv = flip @ rotation(*ypr) @ flip
    # initUndistortRectifyMap turns each output ray by R^-1.
    m1, m2 = cv2.fisheye.initUndistortRectifyMap(k, KB, np.linalg.inv(r_cv), p, (w, h), cv2.CV_32FC1)
    ref = cv2.remap(src, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    valid = (m1 >= 1) & (m2 >= 1) & (m1 <= src.shape[1] - 2) & (m2 <= src.shape[0] - 2)
    mse = float(np.mean((ref[valid] - got[valid]) ** 2))
    psnr = 10 * math.log10(65535.0 ** 2 / mse)
    print(f"{w}x{h} perspective {hfov}° yaw/pitch/roll {ypr}: {psnr:.1f} dB over {int(valid.sum())} px, "
          f"largest difference {np.abs(ref[valid] - got[valid]).max():.0f} of 65535")
    return psnr


if __name__ == "__main__":
    if not os.path.exists(PHOTO):
        sys.exit("no ../shared/fixtures/real/ here")
    worst = min(compare(600, 600, 120, (0, 0, 0)), compare(500, 400, 100, (25, -10, 5)))
    sys.exit(0 if worst >= 45 else 1)
