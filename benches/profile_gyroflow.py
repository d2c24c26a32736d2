#!/usr/bin/env python3
"""`defish map --lens-profile ID --projection perspective` (no --hfov: the lens's own camera
matrix and the picture's size) against Gyroflow's own reading of the same profile, for profiles
seen through a digital lens (GoPro SuperView, HyperView) and a stabilisation crop, written here
from Gyroflow's sources (lens_profile.rs: a compatible setting's scaling, the principal point at
calib_dimension / 2 where the profile is not `asymmetrical`, fx / crop; the models' adjust_lens_profile,
which widens a 4:3 or 8:7 calibration to the 16:9 frame; the kernel's uv = f * distort(x, y, z) + c
then digital_distort_point) and read from the profile's JSON file in a checkout of the database,
not from defish's packed table.

Gyroflow inverts the stretch by 12 fixed-point steps to 1e-6 of the frame; the reference here
runs them to convergence (1e-13) and reports how far Gyroflow's 12 steps stop from it. The
video's frame is the setting's size; where Gyroflow's calib_dimension differs from it (it rounds
a setting's size to even pixels before widening: 5311 for a 5312 HyperView frame), its camera
matrix is scaled by the video's size over it, as Gyroflow does when it loads a video. Every
third pixel of every third row is compared. Positions
are in geometry.md §1 coordinates (the frame's left edge 0), as Gyroflow's uv / size - 0.5 takes
them; defish's STMap gives x = R W, y = (1 - G) H. Compared where defish has a source. Needs numpy
and opencv-python-headless (to read the STMap).

  python3 benches/profile_gyroflow.py [DEFISH] [DB] [ID...]
"""
import glob, json, os, subprocess, sys, tempfile
os.environ.setdefault('OPENCV_IO_ENABLE_OPENEXR', '1')
import cv2
import numpy as np

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'
DB = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'lens-profiles', 'gyroflow')
IDS = sys.argv[3:] or [
    'gopro-hero10black-super-5312x2988@29970-no-eis',   # SuperView, a setting of the Wide 4:3 profile
    'gopro-hero10black-super-1920x1080@29970-hseis',    # the same through the 0.928 crop
    'gopro-hero11black-hyper-5312x2988@29970-no-eis',   # HyperView, a setting of the Wide 8:7 profile
    'gopro-hero8black-super-3840x2160@29970-no-eis',    # SuperView, calibrated at 16:9
    'gopro-hero6black-super-3840x2160@29970-no-eis',    # the HERO6's, calibrated at 4:3 (3605x2028)
]


def superview(x, y):
    x2, y2 = x * x, y * y
    return (x * (1.2100393 + x2 * (-1.2758402 + x2 * 1.7751845)),
            y * (0.9364505 + (0.4465308 - 0.7683315 * y2) * y2 + (-0.3574087 + 1.1584653 * y2 + 0.3529348 * x2) * x2))


def superview6(x, y):
    x = x * (1.0 - 0.48 * abs(x))
    x = x * 0.943396 * (1.0 + 0.157895 * abs(x))
    y = y * 0.943396 * (1.0 + 0.060000 * abs(y * 2.0))
    return x, y


def hyperview(x, y):
    x2, y2 = x * x, y * y
    return (x * (1.5805143 + x2 * (-8.1668825 + x2 * (74.5198746 + x2 * (-451.5002441 + x2 * (1551.2922363 + x2 * (-2735.5422363 + x2 * 1923.1572266))))) + y2 * -0.1086027),
            y * (1.0238225 + y2 * -0.1025671 + x2 * (-0.2639930 + x2 * 0.2979266)))


# name: (the map, the frame's width over the wide picture's unit, the calibration aspect it widens, by how much)
MODELS = {'gopro_superview': (superview, 1.333333333, 133, 1.3333333333333),
          'gopro6_superview': (superview6, 1.0, 133, 1.3333333333333),
          'gopro_hyperview': (hyperview, 1.555555555, 114, 1.55555555555)}


def stretch(f, x, y):
    """The model clamped to the frame and continued with slope 1 past it (Gyroflow's)."""
    cx, cy = np.clip(x, -0.5, 0.5), np.clip(y, -0.5, 0.5)
    sx, sy = f(cx, cy)
    return sx + (x - cx), sy + (y - cy)


def find(identifier):
    for path in sorted(glob.glob(os.path.join(DB, '**', '*.json'), recursive=True)):
        with open(path, encoding='utf-8') as fh:
            try:
                j = json.load(fh)
            except ValueError:
                continue
        if not isinstance(j, dict):
            continue
        if j.get('identifier') == identifier:
            return j, None
        for c in j.get('compatible_settings') or []:
            if isinstance(c, dict) and c.get('identifier') == identifier:
                return j, c
    raise SystemExit(f'{identifier}: not in {DB}')


def gyroflow_profile(j, c):
    """Gyroflow's profile of file `j` or its compatible setting `c` (get_all_matching_profiles,
    then resolve_interpolations' adjust_lens_profile): (K, D, calib size, digital lens)."""
    K = np.array(j['fisheye_params']['camera_matrix'], dtype=float)
    D = np.array(j['fisheye_params']['distortion_coeffs'], dtype=float)
    w, h = j['calib_dimension']['w'], j['calib_dimension']['h']
    digital, crop = j.get('digital_lens'), j.get('crop')
    if c is not None:
        rw, rh = c['width'] / w, c['height'] / h
        rw /= {'gopro_superview': 1.33333333333, 'gopro_hyperview': 1.55555555555}.get(c.get('digital_lens'), 1.0)
        pad = lambda v, r: int(round(v * r)) - (int(round(v * r)) % 2)
        w, h = pad(w, rw), pad(h, rh)
        if abs(rw - rh) < 0.001:
            K[0, 0] *= rw; K[0, 2] *= rw; K[1, 1] *= rh; K[1, 2] *= rh
        if 'crop' in c:
            crop = c['crop']
        if 'digital_lens' in c:
            digital = c['digital_lens']
    if digital:
        aspect = int(w / h * 100)
        if aspect == MODELS[digital][2]:
            w = int(round(w * MODELS[digital][3]))
    if not j.get('asymmetrical'):
        K[0, 2], K[1, 2] = w / 2.0, h / 2.0
    if crop:
        K[0, 0] /= crop; K[1, 1] /= crop
    return K, D, (w, h), digital


def reference(K, D, size, digital, steps):
    """Each compared output pixel's source position (geometry.md §1 coordinates) in the view
    that keeps K: its pinhole ray, the fisheye model, then the digital lens inverted by `steps`
    fixed-point steps (Gyroflow's 12, to 1e-6) or to convergence."""
    w, h = size
    u, v = np.meshgrid(np.arange(0, w, 3) + 0.5, np.arange(0, h, 3) + 0.5)
    y = (v - K[1, 2]) / K[1, 1]
    x = (u - K[0, 2] - K[0, 1] * y) / K[0, 0]
    r = np.hypot(x, y)
    t = np.arctan(r)
    t2 = t * t
    td = t * (1 + t2 * (D[0] + t2 * (D[1] + t2 * (D[2] + t2 * D[3]))))
    s = np.where(r > 0, td / np.where(r > 0, r, 1), 1.0)
    px, py = K[0, 0] * x * s + K[0, 1] * y * s + K[0, 2], K[1, 1] * y * s + K[1, 2]
    if not digital:
        return px, py, np.zeros_like(px)
    f, a = MODELS[digital][0], MODELS[digital][1]
    nx, ny = px / w - 0.5, py / h - 0.5
    tx, ty = nx * a, ny
    qx, qy = nx.copy(), ny.copy()
    moving = np.ones_like(qx, dtype=bool)
    for _ in range(steps):
        if not moving.any():
            break
        sx, sy = stretch(f, qx, qy)
        dx, dy = sx - tx, sy - ty
        done = (np.abs(dx) < (1e-6 if steps == 12 else 1e-13)) & (np.abs(dy) < (1e-6 if steps == 12 else 1e-13))
        moving &= ~done
        qx = np.where(moving, qx - dx, qx)
        qy = np.where(moving, qy - dy, qy)
    sx, sy = stretch(f, qx, qy)
    left = np.hypot((sx - tx) * w, (sy - ty) * h)
    return (qx + 0.5) * w, (qy + 0.5) * h, left


worst_all = 0.0
for pid in IDS:
    j, c = find(pid)
    K, D, (cw, ch), digital = gyroflow_profile(j, c)
    w, h = (c['width'], c['height']) if c else (cw, ch)
    K[0] *= w / cw
    K[1] *= h / ch
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, 'map.tif')
        subprocess.run([DEFISH, 'map', '-o', path, '--source-size', f'{w}x{h}', '--lens-profile', pid, '--projection', 'perspective'], check=True)
        st = cv2.imread(path, cv2.IMREAD_UNCHANGED)[:, :, ::-1]  # BGR -> RGB
    assert st.shape[:2] == (h, w), (st.shape, w, h)
    st = st[::3, ::3]
    x = st[:, :, 0].astype(np.float64) * w
    y = (1.0 - st[:, :, 1].astype(np.float64)) * h
    ok = st[:, :, 2] > 0.5
    rx, ry, left = reference(K, D, (w, h), digital, 200)
    gx, gy, _ = reference(K, D, (w, h), digital, 12)
    ok &= left < 1e-6
    err = np.hypot(x - rx, y - ry)[ok]
    own = np.hypot(gx - rx, gy - ry)[ok]
    worst = float(err.max())
    worst_all = max(worst_all, worst)
    crop = (c or {}).get('crop') or j.get('crop')
    print(f'{pid} ({digital or "no digital lens"}{f", crop {crop}" if crop else ""}; Gyroflow\'s calib_dimension {cw}x{ch}) at {w}x{h}: {ok.mean() * 100:.1f} % of the view has a source;'
          f' defish against Gyroflow\'s model: worst {worst:.5f} px, mean {err.mean():.6f} px;'
          f' Gyroflow\'s 12 steps stop up to {own.max():.4f} px from it')
print(f'worst over all: {worst_all:.5f} px (bar 0.01)')
sys.exit(0 if worst_all <= 0.01 else 1)
