#!/usr/bin/env python3
"""Dual-fisheye figures the docs quote, measured through the command line on a pair rendered
here: a smooth scene (waves of a few degrees) through two 190° equidistant lenses back to back,
circles (250, 250) r 244 and (751, 249) r 243 on a 1000 x 500 frame, the back lens turned by
(2°, -1.5°, 1°) (geometry.md §9's yaw, pitch, roll), 3 x 3 samples a pixel. Each corrected
sphere (the default 976 x 488 latlong) is compared with the scene in the direction of each of
its pixels: PSNR over the sphere and over the seam band (the directions both lenses see).

1. The sphere with the rotation given (`--back-rotation 2,-1.5,1`), and without it.
2. `--align` from no rotation on a textured pair of the same turn (`defish synth --dual`: the
   smooth scene has too little detail to align on): the rotation it finds against the truth.
3. `--antialias` on the pair: a scene of waves about 3 source px long (over the sphere) shrunk
   8x into a 122 x 61 sphere, bilinear and bicubic, plain and antialiased, against its
   box-filtered truth (the scene averaged over 8 x 8 directions of each output pixel).
4. `--dual-layout theta-s`: a frame laid out as a public converter of the Ricoh Theta S's raw
   video reads it (kozokomiya/opencv_theta_s: two 180° circles, (250, 250) and (750, 250)
   r 240, each picture turned a quarter turn, the two opposite ways), corrected to a 720 x 360
   sphere with the layout and with the opposite turns, against the scene (clear of the seam's
   columns, 4° each side).
5. `--match-exposure` (the rotation given) on the frame whose back lens is 20, 15 and 10 %
   darker in red, green and blue: the gains it finds, and the sphere against the scene at the
   pair's geometric-mean exposure (the front by the square root of the factors, the back by its
   inverse), against the same without `--match-exposure`.

    python3 benches/dual_quality.py [DEFISH]     (numpy, Pillow)
"""
import math
import os
import re
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'
W, H, FOV = 1000, 500, math.radians(190)
FRONT, BACK = (250.0, 250.0, 244.0), (751.0, 249.0, 243.0)
TURN = (2.0, -1.5, 1.0)
CIRCLES = '250,250,244:751,249,243'


def rotation(yaw, pitch, roll):
    """geometry.md §9: Ry(yaw) Rx(pitch) Rz(roll), degrees."""
    y, p, r = (math.radians(a) for a in (yaw, pitch, roll))
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), math.sin(p)], [0, -math.sin(p), math.cos(p)]])
    rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    return ry @ rx @ rz


def fine(d):
    """Detail finer than a shrunk output: waves of about 3 source px, in directions."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    w = lambda a, b, c, ph: np.sin(a * x + b * y + c * z + ph)
    v = (w(300, 40, 0, 0) + w(-60, 280, 90, 1.1) + w(0, 70, 310, 2.3)) / 3
    return np.repeat((0.5 + 0.35 * v)[..., None], 3, -1)


def smooth(d):
    """The scene: d (..., 3) unit directions of the front lens's frame, RGB in 0-1."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([0.5 + 0.35 * np.sin(2 * x + 0.7 * y), 0.5 + 0.3 * np.cos(1.8 * y - 1.3 * z),
                     0.5 + 0.3 * np.sin(2.2 * z + 1.1 * x * y)], -1)


def fisheye_directions(px, py, circle):
    """The equidistant lens's direction (its own frame) at positions px, py, and whether
    they are inside its circle."""
    cx, cy, r = circle
    u, v = (px - cx) / r, (cy - py) / r
    rr = np.hypot(u, v)
    theta, phi = rr * FOV / 2, np.arctan2(v, u)
    d = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)
    return d, rr <= 1


def render(turn, scene=None):
    """The pair of `scene` (`smooth` by default), 3 x 3 samples a pixel, as synth's dual frames
    are drawn."""
    scene = scene or smooth
    rot = rotation(*turn)
    acc = np.zeros((H, W, 3))
    xs, ys = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    for sy in range(3):
        for sx in range(3):
            px, py = xs + (sx + 0.5) / 3, ys + (sy + 0.5) / 3
            back = xs >= W // 2
            df, inf = fisheye_directions(px, py, FRONT)
            db, inb = fisheye_directions(px - 0.0, py, BACK)
            # The back lens's direction b is the front frame's (-f.x, f.y, -f.z), f = R b.
            f = db @ rot.T
            fb = np.stack([-f[..., 0], f[..., 1], -f[..., 2]], -1)
            col = np.where(back[..., None], np.where(inb[..., None], scene(fb), 0), np.where(inf[..., None], scene(df), 0))
            acc += col
    return np.clip(np.floor(acc / 9 * 255 + 0.5), 0, 255).astype(np.uint8)


def sphere_directions(xs, ys, w, h):
    """The directions of latlong positions (the whole sphere, w x h)."""
    lon, lat = (xs / w - 0.5) * 2 * math.pi, (0.5 - ys / h) * math.pi
    return np.stack([np.cos(lat) * np.sin(lon), np.sin(lat), np.cos(lat) * np.cos(lon)], -1)


def truth_and_seam(turn, w=976, h=488, scene=None, n=1):
    """The scene at each latlong pixel of the sphere (averaged over n x n directions of it), and
    where both lenses see its centre."""
    scene = scene or smooth
    xs, ys = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    truth = sum(scene(sphere_directions(xs + (i + 0.5) / n, ys + (j + 0.5) / n, w, h)) for j in range(n) for i in range(n)) / (n * n)
    d = sphere_directions(xs + 0.5, ys + 0.5, w, h)
    b = np.stack([-d[..., 0], d[..., 1], -d[..., 2]], -1) @ rotation(*turn)  # R^T (-x, y, -z)
    seam = (np.arccos(np.clip(d[..., 2], -1, 1)) <= FOV / 2) & (np.arccos(np.clip(b[..., 2], -1, 1)) <= FOV / 2)
    return truth * 255, seam


def psnr(a, b, mask):
    e = np.mean((a[mask] - b[mask]) ** 2)
    return 10 * math.log10(255 ** 2 / e)


def correct(frame, out, *extra):
    r = subprocess.run([DEFISH, '-v', 'correct', '--dual', frame, '-o', out, '--fov', '190', '--circles', CIRCLES, *extra],
                       check=True, capture_output=True, text=True)
    return np.asarray(Image.open(out).convert('RGB')).astype(np.float64), r.stderr


def scores(img, truth, seam):
    every = np.ones(seam.shape, bool)
    return psnr(img, truth, every), psnr(img, truth, seam)


with tempfile.TemporaryDirectory() as d:
    frame = os.path.join(d, 'pair.png')
    pair = render(TURN)
    Image.fromarray(pair).save(frame)
    truth, seam = truth_and_seam(TURN)
    turn = ','.join(str(a) for a in TURN)
    given, _ = correct(frame, os.path.join(d, 'given.png'), '--back-rotation', turn)
    plain, _ = correct(frame, os.path.join(d, 'plain.png'))
    print('the rotation given: sphere %.1f dB, seam band %.1f dB' % scores(given, truth, seam))
    print('without it:         sphere %.1f dB, seam band %.1f dB' % scores(plain, truth, seam))
    textured = os.path.join(d, 'textured.png')
    subprocess.run([DEFISH, 'synth', textured, '--dual', '--canvas', f'{W}x{H}', '--fov', '190', '--back-rotation', turn], check=True, capture_output=True)
    r = subprocess.run([DEFISH, '-v', 'correct', '--dual', textured, '-o', os.path.join(d, 'aligned.png'), '--fov', '190',
                        '--circles', '250,250,250:750,250,250', '--align', '--dual-turns', '0,0'], check=True, capture_output=True, text=True)
    line = re.search(r'aligned on .*', r.stderr).group(0)
    found = [float(v) for v in re.search(r'--back-rotation (-?[\d.]+),(-?[\d.]+),(-?[\d.]+)', line).groups()]
    print(f'--align on the textured pair: {line}; off the truth by {max(abs(a - b) for a, b in zip(found, TURN)):.3f}° at most')
    finer = os.path.join(d, 'fine.png')
    Image.fromarray(render(TURN, fine)).save(finer)
    fine_truth, fine_seam = truth_and_seam(TURN, 122, 61, fine, 8)
    for interp in ['bilinear', 'bicubic']:
        row = []
        for aa in [[], ['--antialias']]:
            out, _ = correct(finer, os.path.join(d, 'small.png'), '--back-rotation', turn, '--size', '122x61', '--interp', interp, *aa)
            row.append(scores(out, fine_truth, fine_seam))
        print('shrunk 8x, %s: plain %.1f dB (seam band %.1f), --antialias %.1f dB (seam band %.1f)' % (interp, *row[0], *row[1]))
    # The Theta S layout, drawn by the converter's geometry: its lens picture position to a
    # direction of its output's world (x1, y1, z), ours as (-y1, z, -x1).
    xs, ys = np.meshgrid(np.arange(1000) + 0.5, np.arange(500) + 0.5)
    back = xs >= 500
    u, v = xs - np.where(back, 750.0, 250.0), ys - 250.0
    r0 = np.hypot(u, v) / 240
    angle = r0 * math.pi / 2
    c, s_ = np.where(r0 > 0, u / (240 * np.maximum(r0, 1e-12)), 1.0), np.where(r0 > 0, v / (240 * np.maximum(r0, 1e-12)), 0.0)
    cos_t = np.where(back, -c, c)
    rho = np.sin(angle)
    y1, z = s_ * rho, -cos_t * rho
    x1 = np.where(back, np.cos(angle), -np.cos(angle))
    col = np.where((r0 <= 1)[..., None], smooth(np.stack([-y1, z, -x1], -1)), 0)
    theta = os.path.join(d, 'theta.png')
    Image.fromarray(np.clip(np.round(col * 255), 0, 255).astype(np.uint8)).save(theta)
    txs, tys = np.meshgrid(np.arange(720, dtype=np.float64), np.arange(360, dtype=np.float64))
    t_truth = smooth(sphere_directions(txs + 0.5, tys + 0.5, 720, 360)) * 255
    lon = (txs + 0.5) / 720 * 360 - 180
    clear = np.abs(np.abs(lon) - 90) >= 4
    theta_scores = []
    for turns in (['--dual-layout', 'theta-s'], ['--dual-turns', '-90,90']):
        r = subprocess.run([DEFISH, 'correct', '--dual', theta, '-o', os.path.join(d, 'theta-sphere.png'), '--fov', '180',
                            '--circles', '250,250,240:750,250,240', '--size', '720x360', *turns], check=True, capture_output=True)
        got = np.asarray(Image.open(os.path.join(d, 'theta-sphere.png')).convert('RGB')).astype(np.float64)
        theta_scores.append(psnr(got, t_truth, clear))
    print('a Theta-S-layout frame: --dual-layout theta-s %.1f dB against the scene, the opposite turns %.1f dB' % tuple(theta_scores))
    # The back lens darker: as synth's expose scales the right half's samples.
    factors = np.array([0.8, 0.85, 0.9])
    dark = pair.astype(np.float64)
    dark[:, W // 2:] = np.minimum(np.round(dark[:, W // 2:] * factors), 255)
    darker = os.path.join(d, 'darker.png')
    Image.fromarray(dark.astype(np.uint8)).save(darker)
    at_mean = truth * np.sqrt(factors)
    matched, said = correct(darker, os.path.join(d, 'matched.png'), '--back-rotation', turn, '--match-exposure')
    unmatched, _ = correct(darker, os.path.join(d, 'unmatched.png'), '--back-rotation', turn)
    gains = re.search(r'gains? .*', said)
    print('--match-exposure: ' + (gains.group(0) if gains else 'no gains printed'))
    print('  sphere %.1f dB, seam band %.1f dB at the geometric-mean exposure' % scores(matched, at_mean, seam))
    print('  without it: sphere %.1f dB, seam band %.1f dB' % scores(unmatched, at_mean, seam))
