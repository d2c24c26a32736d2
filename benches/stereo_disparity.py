#!/usr/bin/env python3
"""The VR180 frames of the real fisheye stereo rig (../shared/fixtures/real-more: kb_stereo_left*
and kb_stereo_right*, their cv::fisheye::stereoCalibrate file kb_stereo_mystereocalib.yml)
through `defish correct --stereo LEFT RIGHT --calib STEREO.yml`, with the calibration's R and
with R replaced by the identity: the vertical disparity of far points between the two eyes.

Far points are corners of the left eye within 60° of its centre (cv2.goodFeaturesToTrack)
followed into the right eye with sub-pixel Lucas-Kanade (kept where tracking back lands within
0.2 px), whose horizontal disparity is under 6 px of the eye's latlong (at about 3.2 px a
degree: under 2°, beyond about 3 m for the rig's 11 cm baseline). Printed: their count and
the median absolute vertical disparity, for each pair and over all.

    python3 benches/stereo_disparity.py [DEFISH]     (opencv-python-headless, numpy)
"""
import glob
import os
import re
import subprocess
import sys
import tempfile

import cv2
import numpy as np

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'
HERE = os.path.dirname(os.path.abspath(__file__))
FIX = os.path.join(HERE, '..', '..', 'shared', 'fixtures', 'real-more')
CALIB = os.path.join(FIX, 'kb_stereo_mystereocalib.yml')


def identity_r(text):
    return re.sub(r'(\nR: !!opencv-matrix\n(?:.*\n)*?\s+data: \[)[^\]]*\]', r'\1 1., 0., 0., 0., 1., 0., 0., 0., 1. ]', text, count=1)


def far_dy(path):
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    h, w2 = img.shape
    w = w2 // 2
    left, right = np.ascontiguousarray(img[:, :w]), np.ascontiguousarray(img[:, w:])
    px_per_deg = w / 180.0
    mask = np.zeros_like(left)
    c = int(60 * px_per_deg)
    mask[h // 2 - c:h // 2 + c, w // 2 - c:w // 2 + c] = 255
    pts = cv2.goodFeaturesToTrack(left, 2000, 0.01, 5, mask=mask)
    lk = dict(winSize=(21, 21), maxLevel=3, criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 0.001))
    fwd, ok1, _ = cv2.calcOpticalFlowPyrLK(left, right, pts, None, **lk)
    back, ok2, _ = cv2.calcOpticalFlowPyrLK(right, left, fwd, None, **lk)
    good = (ok1[:, 0] == 1) & (ok2[:, 0] == 1) & (np.linalg.norm((back - pts)[:, 0], axis=1) < 0.2)
    d = (fwd - pts)[good, 0]
    far = np.abs(d[:, 0]) < 6
    return np.abs(d[far, 1])


with tempfile.TemporaryDirectory() as d:
    no_r = os.path.join(d, 'no_r.yml')
    text = open(CALIB).read()
    changed = identity_r(text)
    assert changed != text, 'R not found in the calibration file'
    open(no_r, 'w').write(changed)
    totals = {'with R': [], 'without R': []}
    for left in sorted(glob.glob(os.path.join(FIX, 'kb_stereo_left*_960x600.jpg'))):
        right = left.replace('_left', '_right')
        row = []
        for name, calib in (('with R', CALIB), ('without R', no_r)):
            out = os.path.join(d, 'vr180.png')
            subprocess.run([DEFISH, 'correct', '--stereo', left, right, '--calib', calib, '-o', out], check=True)
            dy = far_dy(out)
            totals[name].append(dy)
            row.append(f'{name}: {len(dy)} far points, median |dy| {np.median(dy):.2f} px')
        print(os.path.basename(left), '|', ' | '.join(row))
    for name, parts in totals.items():
        dy = np.concatenate(parts)
        print(f'all pairs {name}: {len(dy)} far points, median vertical disparity {np.median(dy):.2f} px')
