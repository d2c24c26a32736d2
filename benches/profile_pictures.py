#!/usr/bin/env python3
"""The pictures of docs/lenses-and-views.md's lens-profile section: a GoPro HERO11 Black Wide
frame rendered by OpenCV's fisheye model from the demo scene, and defish's correction of it by
the camera's Gyroflow profile, checked against OpenCV's own undistortion of the same frame; the
same camera's SuperView frame by Gyroflow's model of GoPro's digital lens, checked likewise; and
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

scene = cv2.imread(os.path.join(ASSETS, 'demo-fisheye.png'))


def render(pts, K, D, name):
    """The frame whose pixels lie at `pts` (OpenCV pixel indices, one a pixel) of a lens of K
    and D: each one's direction by OpenCV's model, then its place in the demo's equidistant
    circle; written as JPEG."""
    und = cv2.fisheye.undistortPoints(pts.reshape(-1, 1, 2), K, D, criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)).reshape(-1, 2)
    theta = np.arctan(np.hypot(und[:, 0], und[:, 1]))
    phi = np.arctan2(und[:, 1], und[:, 0])
    rho = 575.0 * theta / np.radians(95.0)
    map_x = (820.5 - 0.5 + rho * np.cos(phi)).reshape(H, W).astype(np.float32)
    map_y = (610.0 - 0.5 + rho * np.sin(phi)).reshape(H, W).astype(np.float32)
    path = os.path.join(ASSETS, name)
    cv2.imwrite(path, cv2.remap(scene, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), [cv2.IMWRITE_JPEG_QUALITY, 92])
    print(f'{path}: {W}x{H}, the widest direction {np.degrees(theta.max()):.1f} deg from the axis')
    return path


u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
gopro = render(np.stack([u, v], axis=-1), K, D, 'demo-gopro.jpg')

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

# The same camera's SuperView (its Wide 4:3 calibration through GoPro's digital lens, as
# Gyroflow's profile setting has it), by Gyroflow's model: each pixel of the 960x540 frame
# normalised to it, through Gyroflow's SuperView polynomial S to the wide picture (its x over
# 4/3), that pixel a direction by cv2.fisheye.undistortPoints with the Wide calibration scaled to
# the frame (by 540/3984, its principal point the frame's centre, as Gyroflow places it), looked
# up in the scene. defish's correction is checked against the same model undistorting the
# frame: each output pixel's ray through cv2.fisheye.distortPoints, S inverted by Gyroflow's
# fixed-point steps (run to convergence), cv2.remap.
SV = 'gopro-hero11black-super-1920x1080@29970-no-eis'
row = next(r for r in rows if r[0] == SV)
assert row[21] == 'gopro_superview' and (int(row[25]), int(row[26])) == (5312, 3984), row
r = H / 3984
Ksv = np.array([[float(row[9]) * r, 0, W / 2 - 0.5], [0, float(row[12]) * r, H / 2 - 0.5], [0, 0, 1]])
Dsv = np.array(list(map(float, row[14:18])))


def superview(x, y):
    x2, y2 = x * x, y * y
    return (x * (1.2100393 + x2 * (-1.2758402 + x2 * 1.7751845)),
            y * (0.9364505 + (0.4465308 - 0.7683315 * y2) * y2 + (-0.3574087 + 1.1584653 * y2 + 0.3529348 * x2) * x2))


nx, ny = (u + 0.5) / W - 0.5, (v + 0.5) / H - 0.5
sx, sy = superview(nx, ny)
sv = render(np.stack([(sx / (4 / 3) + 0.5) * W - 0.5, (sy + 0.5) * H - 0.5], axis=-1), Ksv, Dsv, 'demo-superview.jpg')
out = os.path.join(ASSETS, 'demo-superview-straight.jpg')
subprocess.run([DEFISH, 'correct', sv, '-o', out, '--lens-profile', SV, '--projection', 'perspective'], check=True)
print(f'{out}: defish correct assets/demo-superview.jpg -o assets/demo-superview-straight.jpg --lens-profile {SV} --projection perspective')
rays = np.stack([(u - Ksv[0, 2]) / Ksv[0, 0], (v - Ksv[1, 2]) / Ksv[1, 1]], axis=-1).reshape(-1, 1, 2)
dist = cv2.fisheye.distortPoints(rays, Ksv, Dsv).reshape(H, W, 2)
tx, ty = ((dist[..., 0] + 0.5) / W - 0.5) * (4 / 3), (dist[..., 1] + 0.5) / H - 0.5
qx, qy = tx / (4 / 3), ty.copy()
for _ in range(200):
    sx, sy = superview(np.clip(qx, -0.5, 0.5), np.clip(qy, -0.5, 0.5))
    sx, sy = sx + qx - np.clip(qx, -0.5, 0.5), sy + qy - np.clip(qy, -0.5, 0.5)
    qx, qy = qx - (sx - tx), qy - (sy - ty)
m1, m2 = ((qx + 0.5) * W - 0.5).astype(np.float32), ((qy + 0.5) * H - 0.5).astype(np.float32)
src = cv2.imread(sv)
want = cv2.remap(src, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).astype(np.float64)
got = cv2.imread(out).astype(np.float64)
inside = (m1 > 2) & (m1 < W - 3) & (m2 > 2) & (m2 < H - 3)
mse = ((got - want)[inside] ** 2).mean()
print(f"defish against Gyroflow's SuperView model + remap: {10 * np.log10(255 ** 2 / mse):.1f} dB over {inside.mean() * 100:.1f} % of the view (defish's written as JPEG)")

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
