#!/usr/bin/env python3
"""`defish map --lens-profile NAME --projection perspective` (no --hfov: the lens's own focal
length and the picture's size) against lensfun's own modifier, through lensfunpy (PyPI, which
bundles lensfun 0.3): Modifier(lens, crop, w, h).initialize(focal, aperture, distance, scale=1,
targeom=RECTILINEAR) and its geometry-and-distortion map, for lenses of every projection type
lensfun's database holds, each distortion model, a zoom between its calibrated focal lengths, real
focal lengths, and cameras of other sensors than the calibration's.

Both read the same database (lensfun's XML where it is installed, /usr/share/lensfun/version_1 or
$LENSFUN_DB). lensfun's map is in pixel indices (centres at integers), defish's STMap in
geometry.md §1 coordinates (centres at +0.5): x_lf = R W - 0.5, y_lf = (1 - G) H - 0.5. lensfun
computes in single precision and steps along a row by adding its scale, which drifts by up to half
a pixel over a 6000 px row: its map is taken one pixel a call (apply_geometry_distortion(x, y, 1, 1))
on a grid, which keeps its own error near 0.0005 px. Compared where defish has a source.

    pip install lensfunpy opencv-python-headless numpy
    python3 benches/lensfun_lensfunpy.py [DEFISH]
"""
import glob
import os
import subprocess
import sys
import tempfile

import cv2
import lensfunpy
import numpy as np

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'
DB_DIR = os.environ.get('LENSFUN_DB', '/usr/share/lensfun/version_1')
db = lensfunpy.Database(paths=sorted(glob.glob(os.path.join(DB_DIR, '*.xml'))))

# (maker, lens, its calibration's crop factor, the camera's crop factor, picture size, focal mm)
CASES = [
    ('Sigma', 'Sigma 8mm f/3.5 EX DG Circular', 1.523, 1.6, (3000, 2000), 8),  # equisolid, ptlens, another sensor
    ('Sigma', 'Sigma 8mm f/3.5 EX DG Circular', 1.620, 1.62, (2592, 1728), 8),  # poly3
    ('Canon', 'Canon EF 8-15mm f/4L Fisheye USM', 1, 1, (2736, 1824), 11),  # equisolid zoom, interpolated
    ('Samyang', 'Samyang 12mm f/2.8 Fish-Eye ED AS NCS', 1, 1, (3000, 2000), 12),  # stereographic
    ('Samyang', 'Samyang 8mm f/2.8 UMC Fish-eye', 1.534, 1.534, (3000, 2000), 8),  # stereographic, real focal
    ('Sigma', 'Sigma 4.5mm f/2.8 EX DC HSM circular fisheye', 1.534, 1.534, (3000, 2000), 4.5),  # fisheye (equidistant), real focal
    ('Samyang', 'Samyang 7.5mm f/3.5 UMC Fish-eye MFT', 2, 2, (2000, 1500), 7.5),  # fisheye, 4:3
    ('Olympus', 'Olympus 9mm Body Cap Lens Fisheye', 2, 2, (2304, 1728), 9),  # stereographic, poly3
    ('GoPro', 'HERO4', 7.66, 7.66, (2000, 1500), 3),  # equisolid action camera
    ('Sigma', 'Sigma 18-200mm f/3.5-6.3 DC', 1.53, 1.53, (3000, 2000), 30),  # rectilinear zoom, ptlens, real focal, interpolated
    ('Sigma', 'Sigma 18-200mm f/3.5-6.3 DC', 1.53, 1.53, (3000, 2000), 18),  # at a calibrated focal length
]


def find(maker, model, crop):
    ls = [l for l in db.lenses if l.maker == maker and l.model == model and abs(l.crop_factor - crop) < 1e-3]
    if not ls:
        raise SystemExit(f'{maker} {model} (crop {crop}) is not in {DB_DIR}')
    return ls[0]


def lensfun_points(lens, crop, w, h, focal, step):
    m = lensfunpy.Modifier(lens, crop, w, h)
    m.initialize(focal, 8.0, 1000.0, scale=1.0, targeom=lensfunpy.LensType.RECTILINEAR,
                 flags=lensfunpy.ModifyFlags.GEOMETRY | lensfunpy.ModifyFlags.DISTORTION)
    ys = np.array(sorted(set(range(0, h, step)) | {h - 1}))
    xs = np.array(sorted(set(range(0, w, step)) | {w - 1}))
    out = np.array([[m.apply_geometry_distortion(int(x), int(y), 1, 1)[0, 0] for x in xs] for y in ys], dtype=np.float64)
    return ys, xs, out


worst_all = 0.0
for maker, model, lens_crop, crop, (w, h), focal in CASES:
    lens = find(maker, model, lens_crop)
    ys, xs, ref = lensfun_points(lens, crop, w, h, focal, step=max(w, h) // 60)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, 'map.tif')
        subprocess.run([DEFISH, 'map', '-o', path, '--source-size', f'{w}x{h}', '--lens-profile', model, '--focal', str(focal),
                        '--crop-factor', str(crop), '--projection', 'perspective'], check=True)
        st = cv2.imread(path, cv2.IMREAD_UNCHANGED)[:, :, ::-1]  # BGR -> RGB
    assert st.shape[:2] == (h, w), (st.shape, w, h)
    st = st[ys][:, xs].astype(np.float64)
    x = st[:, :, 0] * w - 0.5
    y = (1.0 - st[:, :, 1]) * h - 0.5
    ok = st[:, :, 2] > 0.5
    err = np.hypot(x - ref[:, :, 0], y - ref[:, :, 1])[ok]
    worst = float(err.max())
    worst_all = max(worst_all, worst)
    kind = str(lens.type).split('.')[-1].lower()
    dist = lens.calib_distortion[0].model.name.lower() if lens.calib_distortion else 'none'
    print(f'{model} ({kind}, {dist}; calibrated at crop {lens_crop}, camera {crop}) {w}x{h} at {focal} mm: '
          f'{ok.mean() * 100:.1f} % of {ok.size} points have a source; worst {worst:.5f} px, mean {err.mean():.6f} px')
print(f'worst over all: {worst_all:.5f} px (bar 0.05)')

# A fixed-lens camera's lens where the EXIF names none: `--lens-profile auto` on a small JPEG
# whose EXIF holds the camera's Make and Model (and a FocalLength the lens is calibrated at),
# against the lenses lensfun's own find_lenses(camera) gives: one lens name, or several (an
# interchangeable mount, where auto must find none). Every camera lensfun gives one lens, and
# every fifth of the others; two at a time.
from concurrent.futures import ThreadPoolExecutor
from PIL import Image, TiffImagePlugin

only = lensfunpy.Database(paths=sorted(glob.glob(os.path.join(DB_DIR, '*.xml'))), load_common=False, load_bundled=False)
cams = []
for k, c in enumerate(only.cameras):
    names = sorted({l.model for l in only.find_lenses(c)})
    if len(names) == 1 or k % 5 == 0:
        focal = next((l.min_focal for l in only.find_lenses(c) if l.min_focal), 10.0) if names else 10.0
        cams.append((c.maker, c.model, names[0] if len(names) == 1 else None, focal))


def auto_lens(case, d):
    maker, model, _, focal = case
    path = os.path.join(d, f'{abs(hash((maker, model)))}.jpg')
    exif = Image.Exif()
    exif[0x010F], exif[0x0110] = maker, model
    exif.get_ifd(0x8769)[0x920A] = TiffImagePlugin.IFDRational(round(focal * 100), 100)
    Image.new('RGB', (48, 32), (90, 90, 90)).save(path, exif=exif)
    r = subprocess.run([DEFISH, '-v', 'correct', path, '-o', path + '.png', '--lens-profile', 'auto', '--size', '16x16'], capture_output=True, text=True)
    said = [l for l in r.stderr.splitlines() if "lens: lensfun lens '" in l]
    return said[0].split("lens: lensfun lens '", 1)[1].split("' (", 1)[0] if said else None


with tempfile.TemporaryDirectory() as d, ThreadPoolExecutor(2) as pool:
    got = list(pool.map(lambda c: auto_lens(c, d), cams))
differ = [(c[0], c[1], c[2], g) for c, g in zip(cams, got) if c[2] != g]
ones = sum(c[2] is not None for c in cams)
print(f'fixed lenses: {len(cams)} of {len(only.cameras)} cameras tried ({ones} with one lens in lensfun, {len(cams) - ones} with several); '
      f'{len(differ)} differ from lensfun{": " + "; ".join(f"{m} {n}: lensfun {w}, defish {g}" for m, n, w, g in differ[:8]) if differ else ""}')
sys.exit(0 if worst_all <= 0.05 and not differ else 1)
