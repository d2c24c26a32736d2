#!/usr/bin/env python3
"""Quality figures the docs quote, measured through the command line:

1. Antialiasing shrinking 8x: a 640² 16-bit source of waves 2.3-3.6 px long through a 180° lens
   (circle r = 320) into an 80² latlong, plain and `--antialias`, bilinear and bicubic, against
   the box-filtered truth: the signal averaged over 16 x 16 points of each output pixel, whose
   source positions come from `defish map` of the same view at 16 times the size.
2. Antialiasing at the picture's scale: the 800² synthetic scene through a 180° lens (circle
   r = 400) into its default 800² latlong, bicubic: the share of samples `--antialias` changes.
3. Cubemaps against ffmpeg's v360: a 190° fisheye of a smooth scene (rendered here by its
   equidistant model) into c3x2, c6x1, c1x6, eac, and Spherical Video V2's cubemap
   (`--cube-layout 3x2-sv3d` against v360's c3x2 with `out_frot=002200`), bilinear both: PSNR
   where both have a picture and the view is within 93° of the lens's axis.
4. Enlarging 4x: a 320² 16-bit signal of five smooth waves through a 180° lens (circle r = 160)
   into a turned 400² perspective view of 4 times the lens's central scale, each kernel,
   against the signal at each output pixel's exact source position (from `defish map`), more
   than 4 px inside the picture.

    python3 benches/quality.py [DEFISH]     (numpy, Pillow, ffmpeg on PATH)
"""
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'


def run(*args):
    subprocess.run([DEFISH, *args], check=True, stderr=subprocess.DEVNULL)


def fine(x, y):
    waves = [(2.1, 1.1, 0.0), (-1.3, 2.2, 1.1), (1.6, -1.9, 2.3)]
    return 32768.0 + 9000.0 * sum(np.sin(a * x + b * y + ph) for a, b, ph in waves)


def stmap(path, w, h):
    """Source positions (geometry.md §1 coordinates) and validity of an STMap TIFF."""
    import cv2  # Pillow cannot read 32-bit float RGB TIFFs
    st = cv2.imread(path, cv2.IMREAD_UNCHANGED)[:, :, ::-1].astype(np.float64)
    return st[:, :, 0] * w, (1.0 - st[:, :, 1]) * h, st[:, :, 2] > 0.5


def psnr(a, b, mask, peak):
    e = np.mean((a[mask] - b[mask]) ** 2)
    return 10 * math.log10(peak * peak / e)


def antialias_8x(d):
    n = 640
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    v = np.round(fine(xx, yy)).astype(np.uint16)
    src = os.path.join(d, 'fine.png')
    import cv2
    cv2.imwrite(src, v)
    view = ['--circle', '320,320,320', '--fov', '180']
    big = os.path.join(d, 'big.tif')
    run('map', '-o', big, '--source-size', f'{n}x{n}', *view, '--size', '1280x1280')
    x, y, ok = stmap(big, n, n)
    truth = fine(x, y).reshape(80, 16, 80, 16).mean(axis=(1, 3))
    full = ok.reshape(80, 16, 80, 16).all(axis=(1, 3))
    # Clear of the rim by two output pixels' footprints: r < R - 2 * 8 px.
    r = np.hypot(x - 320, y - 320).reshape(80, 16, 80, 16).max(axis=(1, 3))
    mask = full & (r < 320 - 16)
    for interp in ('bilinear', 'bicubic'):
        got = {}
        for aa in (False, True):
            out = os.path.join(d, f'aa-{interp}-{aa}.png')
            run('correct', src, '-o', out, *view, '--size', '80x80', '--interp', interp, *(['--antialias'] if aa else []))
            got[aa] = cv2.imread(out, cv2.IMREAD_UNCHANGED).astype(np.float64)
            if got[aa].ndim == 3:
                got[aa] = got[aa][:, :, 0]
        print(f'shrinking 8x, {interp}: plain {psnr(got[False], truth, mask, 65535):.2f} dB, '
              f'antialiased {psnr(got[True], truth, mask, 65535):.2f} dB against the box-filtered truth')


def antialias_at_scale(d):
    src = os.path.join(d, 'scene.png')
    run('synth', src, '--canvas', '800x800', '--circle', '400,400,400', '--fov', '180')
    outs = []
    for aa in (False, True):
        out = os.path.join(d, f'scale-{aa}.png')
        run('correct', src, '-o', out, '--circle', '400,400,400', '--fov', '180', '--interp', 'bicubic', *(['--antialias'] if aa else []))
        outs.append(np.asarray(Image.open(out)).astype(np.int32))
    diff = np.abs(outs[0] - outs[1])
    print(f'default latlong of a 180° lens (800²), bicubic: --antialias changes {np.mean(diff > 0) * 100:.1f} % of samples, '
          f'{np.mean(diff > 1) * 100:.2f} % by more than a level')


def cubemaps(d):
    n = 600
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    # The equidistant model of geometry.md §2: circle (300, 300) r 300, 190°.
    u, v = (xx - 300) / 300, (300 - yy) / 300
    rr = np.hypot(u, v)
    theta = rr * math.radians(95)
    phi = np.arctan2(v, u)
    dx, dy, dz = np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)
    rgb = np.stack([0.5 + 0.3 * np.sin(2 * dx + dy), 0.5 + 0.3 * np.cos(1.5 * dy - dz), 0.5 + 0.25 * np.sin(dx * dz * 3)], -1)
    rgb[rr > 1] = 0
    src = os.path.join(d, 'smooth.png')
    Image.fromarray(np.round(rgb * 255).astype(np.uint8)).save(src)
    for v360, ours, (w, h) in [('c3x2', ['cubemap'], (600, 400)), ('c6x1', ['cubemap', '--cube-layout', '6x1'], (1200, 200)),
                               ('c1x6', ['cubemap', '--cube-layout', '1x6'], (200, 1200)), ('eac', ['eac'], (600, 400)),
                               ('c3x2:out_frot=002200', ['cubemap', '--cube-layout', '3x2-sv3d'], (600, 400))]:
        name = v360.replace(':', '-').replace('=', '-')
        theirs, mine = os.path.join(d, f'{name}-v360.png'), os.path.join(d, f'{name}.png')
        subprocess.run(['ffmpeg', '-v', 'error', '-y', '-i', src, '-vf', f'v360=fisheye:{v360}:ih_fov=190:iv_fov=190:w={w}:h={h}:interp=linear', theirs], check=True)
        run('correct', src, '-o', mine, '--circle', '300,300,300', '--fov', '190', '--size', f'{w}x{h}', '--projection', *ours)
        stm = os.path.join(d, f'{name}.tif')
        run('map', '-o', stm, '--source-size', f'{n}x{n}', '--circle', '300,300,300', '--fov', '190', '--size', f'{w}x{h}', '--projection', *ours)
        x, y, ok = stmap(stm, n, n)
        inside = ok & (np.hypot(x - 300, y - 300) < 300 * 93 / 95)
        a = np.asarray(Image.open(theirs).convert('RGB')).astype(np.float64)
        b = np.asarray(Image.open(mine).convert('RGB')).astype(np.float64)
        m = np.repeat(inside[:, :, None], 3, axis=2)
        print(f'{v360}: {psnr(a, b, m, 255):.2f} dB against ffmpeg v360 over {inside.sum()} px within 93° of the axis')


def enlarge_4x(d):
    n = 320
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    waves = [(0.71, 0.23, 0.0), (-0.31, 0.83, 1.3), (0.52, -0.47, 2.1), (0.13, 0.45, 0.7), (1.05, 0.31, 2.9)]
    signal = lambda x, y: 32768.0 + 4900.0 * sum(np.sin(a * x + b * y + ph) for a, b, ph in waves)
    src = os.path.join(d, 'signal.png')
    import cv2
    cv2.imwrite(src, np.round(signal(xx, yy)).astype(np.uint16))
    # 102 px a radian at the lens's centre; a 400 px view whose focal length is 4 times that.
    f = 4 * 160 / (math.pi / 2)
    view = ['--circle', '160,160,160', '--fov', '180', '--projection', 'perspective', '--size', '400x400',
            '--hfov', f'{math.degrees(2 * math.atan(200 / f)):.9f}', '--yaw', f'{math.degrees(0.15):.9f}', '--pitch', f'{math.degrees(-0.1):.9f}']
    stm = os.path.join(d, 'enlarge.tif')
    run('map', '-o', stm, '--source-size', f'{n}x{n}', *view)
    x, y, ok = stmap(stm, n, n)
    mask = ok & (np.minimum(np.minimum(x, y), np.minimum(n - x, n - y)) > 4)
    truth = signal(x, y)
    scores = {}
    for interp in ['bilinear', 'bicubic', 'lanczos3']:
        out = os.path.join(d, f'enlarge-{interp}.png')
        run('correct', src, '-o', out, *view, '--interp', interp)
        got = cv2.imread(out, cv2.IMREAD_UNCHANGED).astype(np.float64)
        scores[interp] = psnr(got, truth, mask, 65535)
    print('enlarging 4x: ' + ', '.join(f'{k} {v:.2f} dB' for k, v in scores.items())
          + f' (bicubic {scores["bicubic"] - scores["bilinear"]:+.1f} dB on bilinear, lanczos3 {scores["lanczos3"] - scores["bicubic"]:+.1f} on bicubic)')


with tempfile.TemporaryDirectory() as d:
    antialias_8x(d)
    antialias_at_scale(d)
    cubemaps(d)
    enlarge_4x(d)
