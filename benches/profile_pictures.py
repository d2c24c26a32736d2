#!/usr/bin/env python3
"""The pictures of docs/lenses-and-views.md's lens-profile section: a GoPro HERO11 Black Wide
frame rendered by OpenCV's fisheye model from the demo scene, and defish's correction of it by
the camera's Gyroflow profile, checked against OpenCV's own undistortion of the same frame; and
a Sigma 8 mm circular fisheye photo rendered by lensfun's own modifier, corrected by its lensfun
profile and checked against lensfun's correction.

The frame is 960x540, a quarter of the profile's 3840x2160 (K scaled about the picture's
corner, as a resize moves pixel centres: f/4, c' = (c + 0.5)/4 - 0.5). Each of its pixels is
a direction by cv2.fisheye.undistortPoints with the profile's K and D, and the direction is
looked up in assets/demo-fisheye.png (the procedural scene through an ideal equidistant 190°
lens, circle (820.5, 610) r 575), so the frame is what that camera would have seen of the
scene, by OpenCV's model and not by defish's. Then:

  defish correct assets/demo-gopro.jpg -o assets/demo-gopro-straight.jpg --lens-profile ID --projection perspective
  defish correct assets/demo-gopro.jpg -o assets/demo-gopro-all.jpg --lens-profile ID --projection perspective --fit all

and the first against cv2.fisheye.initUndistortRectifyMap(K, D, I, K) + cv2.remap of the same
frame (PSNR where both have a source, away from the frame's edge).

The photo is 1536x1024 on a full-frame sensor (crop factor 1: the database's calibration of the
lens on a Canon 5D Mark III, equisolid with a ptlens distortion), each pixel a direction by
lensfunpy's reverse modifier (the lens's picture from an equidistant one of the same focal
length, whose radius is f theta; f in pixels measured from the reverse modifier to rectilinear
as well, where r_rect / r_eqd = tan theta / theta), looked up in the demo scene as above, black
past 90 degrees (the lens's field stop). Then

  defish correct assets/demo-sigma8.jpg -o assets/demo-sigma8-straight.jpg --lens-profile "Sigma 8mm f/3.5 EX DG Circular" --crop-factor 1 --projection perspective
  defish correct assets/demo-sigma8.jpg -o assets/demo-sigma8-latlong.jpg --lens-profile "Sigma 8mm f/3.5 EX DG Circular" --crop-factor 1 --hfov 180

and the first against lensfun's own correction (Modifier.initialize(scale=1,
targeom=RECTILINEAR), cv2.remap). Needs opencv-python-headless, lensfunpy and numpy, and
lensfun's database (Debian's liblensfun-data-v1).

  python3 benches/profile_pictures.py [DEFISH]
"""
import glob, gzip, os, subprocess, sys
import cv2
import lensfunpy
import numpy as np

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
ASSETS = os.path.relpath(os.path.join(ROOT, 'assets'))
PID = 'gopro-hero11black-wide-3840x2160@119880-no-eis'
W, H = 960, 540

rows = [l.rstrip('\n').split('\t') for l in gzip.open(os.path.join(ASSETS, 'lens-profiles', 'gyroflow.tsv.gz'), 'rt', encoding='utf-8') if not l.startswith('#')]
row = next(r for r in rows if r[0] == PID)
fx, skew, cx, fy, cy = map(float, row[9:14])
D = np.array(list(map(float, row[14:18])))
s = W / int(row[6])
assert abs(H / int(row[7]) - s) < 1e-12
K = np.array([[fx * s, skew * s, (cx + 0.5) * s - 0.5], [0, fy * s, (cy + 0.5) * s - 0.5], [0, 0, 1]])

# Each pixel's direction by OpenCV's model, then its place in the demo's equidistant circle.
u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
und = cv2.fisheye.undistortPoints(pts, K, D, criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)).reshape(-1, 2)
theta = np.arctan(np.hypot(und[:, 0], und[:, 1]))
phi = np.arctan2(und[:, 1], und[:, 0])
rho = 575.0 * theta / np.radians(95.0)
map_x = (820.5 - 0.5 + rho * np.cos(phi)).reshape(H, W).astype(np.float32)
map_y = (610.0 - 0.5 + rho * np.sin(phi)).reshape(H, W).astype(np.float32)
scene = cv2.imread(os.path.join(ASSETS, 'demo-fisheye.png'))
frame = cv2.remap(scene, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
gopro = os.path.join(ASSETS, 'demo-gopro.jpg')
cv2.imwrite(gopro, frame, [cv2.IMWRITE_JPEG_QUALITY, 92])
print(f'{gopro}: {W}x{H}, the widest direction {np.degrees(theta.max()):.1f} deg from the axis')

outs = {}
for name, more in (('demo-gopro-straight.jpg', []), ('demo-gopro-all.jpg', ['--fit', 'all'])):
    out = os.path.join(ASSETS, name)
    subprocess.run([DEFISH, 'correct', gopro, '-o', out, '--lens-profile', PID, '--projection', 'perspective'] + more, check=True)
    outs[name] = out
    print(f'{out}: {" ".join(["defish correct assets/demo-gopro.jpg -o assets/" + name, "--lens-profile", PID, "--projection perspective"] + more)}')

# defish's default view against OpenCV's undistortion of the same (decoded) frame, both
# written as JPEG at defish's quality here: compare the decoded pixels, away from the edge
# where either lacks a source.
src = cv2.imread(gopro)
m1, m2 = cv2.fisheye.initUndistortRectifyMap(K, D, np.eye(3), K, (W, H), cv2.CV_32FC1)
want = cv2.remap(src, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).astype(np.float64)
got = cv2.imread(outs['demo-gopro-straight.jpg']).astype(np.float64)
inside = (m1 > 2) & (m1 < W - 3) & (m2 > 2) & (m2 < H - 3)
mse = ((got - want)[inside] ** 2).mean()
print(f"defish against cv2.fisheye.initUndistortRectifyMap + remap: {10 * np.log10(255 ** 2 / mse):.1f} dB over {inside.mean() * 100:.1f} % of the view (defish's written as JPEG)")

# The Sigma 8 mm photo, by lensfun's model.
LENS, CROP, (SW, SH) = 'Sigma 8mm f/3.5 EX DG Circular', 1.0, (1536, 1024)
db = lensfunpy.Database(paths=sorted(glob.glob(os.path.join(os.environ.get('LENSFUN_DB', '/usr/share/lensfun/version_1'), '*.xml'))))
lens = next(l for l in db.lenses if l.model == LENS and abs(l.crop_factor - CROP) < 1e-3)


def lensfun_map(geometry, reverse):
    m = lensfunpy.Modifier(lens, CROP, SW, SH)
    m.initialize(8, 8, 1000, scale=1, targeom=geometry, reverse=reverse)
    return m.apply_geometry_distortion()


eqd = lensfun_map(lensfunpy.LensType.FISHEYE, True).astype(np.float64)
rect = lensfun_map(lensfunpy.LensType.RECTILINEAR, True).astype(np.float64)
c = np.array([(SW - 1) / 2, (SH - 1) / 2])
r_eqd = np.hypot(eqd[..., 0] - c[0], eqd[..., 1] - c[1])
r_rect = np.hypot(rect[..., 0] - c[0], rect[..., 1] - c[1])
# tan t / t = q, solved by Newton over a band of moderate angles; f = r_eqd / t.
band = (r_eqd > 100) & (r_eqd < 300)
q = r_rect[band] / r_eqd[band]
t = np.full(q.shape, 0.5)
for _ in range(60):
    t -= (np.tan(t) / t - q) / ((1 / np.cos(t) ** 2) / t - np.tan(t) / t ** 2)
f = float(np.median(r_eqd[band] / t))
theta = r_eqd / f
phi = np.arctan2(eqd[..., 1] - c[1], eqd[..., 0] - c[0])
rho = 575.0 * theta / np.radians(95.0)
map_x = (820.5 - 0.5 + rho * np.cos(phi)).astype(np.float32)
map_y = (610.0 - 0.5 + rho * np.sin(phi)).astype(np.float32)
photo = cv2.remap(scene, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
# The lens's 180 degree circle: where theta first reaches 90 degrees along the row through the
# centre (past it the reverse map folds back); black outside it, as the lens's field stop is.
yy, xx = np.mgrid[0:SH, 0:SW]
radius = np.hypot(xx - c[0], yy - c[1])
row = int(round(c[1]))
edge = float(radius[row, int(c[0]):][np.argmax(theta[row, int(c[0]):] >= np.pi / 2)])
photo[(radius > edge) | (theta > np.pi / 2)] = 0
sigma = os.path.join(ASSETS, 'demo-sigma8.jpg')
cv2.imwrite(sigma, photo, [cv2.IMWRITE_JPEG_QUALITY, 92])
print(f'{sigma}: {SW}x{SH}, f {f:.3f} px (spread {np.ptp(r_eqd[band] / t):.2e} px), the 180 degree circle r {edge:.1f} px')
outs = {}
for name, more in (('demo-sigma8-straight.jpg', ['--projection', 'perspective']), ('demo-sigma8-latlong.jpg', ['--hfov', '180'])):
    out = os.path.join(ASSETS, name)
    subprocess.run([DEFISH, 'correct', sigma, '-o', out, '--lens-profile', LENS, '--crop-factor', '1'] + more, check=True)
    outs[name] = out
    print(f'{out}: defish correct assets/demo-sigma8.jpg -o assets/{name} --lens-profile "{LENS}" --crop-factor 1 {" ".join(more)}')
src = cv2.imread(sigma)
fwd = lensfun_map(lensfunpy.LensType.RECTILINEAR, False)
want = cv2.remap(src, fwd[..., 0], fwd[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).astype(np.float64)
got = cv2.imread(outs['demo-sigma8-straight.jpg']).astype(np.float64)
inside = (fwd[..., 0] > 2) & (fwd[..., 0] < SW - 3) & (fwd[..., 1] > 2) & (fwd[..., 1] < SH - 3)
inside &= cv2.remap(np.ones((SH, SW), np.float32), fwd[..., 0], fwd[..., 1], cv2.INTER_NEAREST) > 0
inside &= cv2.remap((theta <= np.pi / 2 - 0.02).astype(np.float32), fwd[..., 0], fwd[..., 1], cv2.INTER_NEAREST) > 0
mse = ((got - want)[inside] ** 2).mean()
print(f"defish against lensfun's modifier + remap: {10 * np.log10(255 ** 2 / mse):.1f} dB over {inside.mean() * 100:.1f} % of the view (defish's written as JPEG)")
