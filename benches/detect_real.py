#!/usr/bin/env python3
"""`defish detect` on the real frames of ../shared/fixtures/real-more against the circles of
their README (tests/data/real_circles.csv): for each frame the circle found, how far it is off
(the largest of the centre's and the radius's errors, as a share of the radius), the
confidence, the housing where one is reported, and whether it is within the bar the tests
hold (1 % of the radius, or the table's pixels); then the Insta360 Air dual frame's halves
(`detect --dual`) and the TUM VI frame, whose circle is larger than the frame and must be
refused. Frames the table marks as not yet met are measured too.

With --variants, the same frames changed as other cameras, lenses, crops and encoders change a
picture (scaled by 0.5, 2 and 3 with Lanczos, JPEG at quality 40, Gaussian noise of 8 levels,
the exposure halved, the levels inverted so that the surround is white, vignetted by
1 - 0.35 d² and 1 - 0.6 d² of the distance d from the centre in radii, cut at the top and the
bottom to 0.9, 0.8 and 0.7 of the radius from the centre, on the left to 0.8, on the right and
at the top to 0.85, on the left and at the bottom to 0.75; scaled by 3 and 4 with noise of 6
and 10 levels and written as JPEG at quality 88, as a larger sensor's picture; white beyond
1.03 and 1.08 radii, the dark band between left as it was), each against
the table's circle moved with it (the bar scaled too): how many stay within their bar, which
do not and at what confidence (0.5 or more outside the bar is a confident wrong circle); then
the totals; then the frames cut to full-frame pictures inside their circles, and
scikit-image's photographs where it is installed, which must all be refused. The
changed frames are written losslessly (PNG) but for the JPEG ones. This needs numpy and Pillow
(whose JPEG decoder differs from the image crate's by a level here and there: the tests, which
decode with the latter, can differ from these counts on a frame whose evidence is weak).

    python3 benches/detect_real.py [--variants] [DEFISH]     (the fixtures beside the repository)
"""
import csv
import json
import os
import subprocess
import sys
import time

ARGS = [a for a in sys.argv[1:] if a != '--variants']
VARIANTS = len(ARGS) < len(sys.argv) - 1
DEFISH = ARGS[0] if ARGS else 'target/release/defish'
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXTURES = os.path.join(ROOT, '..', 'shared', 'fixtures')
if not os.path.isdir(os.path.join(FIXTURES, 'real-more')):
    sys.exit(f'no fixtures at {FIXTURES}/real-more')


def detect(path, *extra):
    start = time.perf_counter()
    r = subprocess.run([DEFISH, 'detect', path, '--json', *extra], capture_output=True, text=True)
    ms = (time.perf_counter() - start) * 1e3
    return (json.loads(r.stdout) if r.returncode == 0 else r.stderr.strip().splitlines()[-1]), ms


with open(os.path.join(ROOT, 'tests', 'data', 'real_circles.csv')) as f:
    rows = list(csv.DictReader(line for line in f if not line.startswith('#')))


def variants():
    """The frames changed (see the module's note), each change's count within the bar."""
    import tempfile
    import numpy as np
    from PIL import Image
    rng = np.random.default_rng(1)
    same = lambda a, d: a
    def vignette(k):
        return lambda a, d: a * np.clip(1.0 - k * d() ** 2, 0.2, 1.0)[..., None]
    # (name, scale, change of the levels given the distance from the centre in radii (a
    # function: only the vignettes ask for it), JPEG
    # quality or None for PNG, the cut as (left, top, right, bottom) in radii from the centre
    # or None for the frame's edge)
    changes = [(f'scaled {s}', s, same, None, None) for s in (0.5, 2.0, 3.0)]
    changes += [('JPEG quality 40', 1.0, same, 40, None),
                ('noise 8 levels', 1.0, lambda a, d: a + rng.normal(0.0, 8.0, a.shape), None, None),
                ('exposure halved', 1.0, lambda a, d: a * 0.5, None, None),
                ('inverted (a white surround)', 1.0, lambda a, d: 255.0 - a, None, None),
                ('vignetted by 1 - 0.35 d²', 1.0, vignette(0.35), None, None),
                ('vignetted by 1 - 0.6 d²', 1.0, vignette(0.6), None, None)]
    changes += [(f'cut at the top and the bottom to {k}', 1.0, same, None, (None, k, None, k)) for k in (0.9, 0.8, 0.7)]
    changes += [('cut on the left to 0.8', 1.0, same, None, (0.8, None, None, None)),
                ('cut on the right and at the top to 0.85', 1.0, same, None, (None, 0.85, 0.85, None)),
                ('cut on the left and at the bottom to 0.75', 1.0, same, None, (0.75, None, None, 0.75))]
    # A larger sensor's picture: scaled up, with the noise of its own pixels, as a camera's JPEG.
    changes += [(f'scaled {s:.0f} with noise of {n:.0f} levels, JPEG quality 88', s, lambda a, d, n=n: a + rng.normal(0.0, n, a.shape), 88, None)
                for s, n in ((3.0, 6.0), (4.0, 10.0))]
    # A white surround beyond the camera's own dark one (a print or a page the picture was
    # laid on): the dark band left between the picture's edge and the white, 3 % of the radius.
    changes += [(f'white beyond {m} r (a dark band between)', 1.0, lambda a, d, m=m: np.where((d() > m)[..., None], 245.0, a), None, None)
                for m in (1.03, 1.08)]
    total = total_met = total_confident = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, scale, change, quality, cut in changes:
            path = os.path.join(tmp, 'frame.jpg' if quality else 'frame.png')
            met, off_bar, confident = 0, [], 0
            for row in rows:
                img = Image.open(os.path.join(FIXTURES, 'real-more', row['file'])).convert('RGB')
                w, h = img.size
                if scale != 1.0:
                    img = img.resize((round(w * scale), round(h * scale)), Image.LANCZOS)
                sx, sy = img.size[0] / w, img.size[1] / h
                x, y, r, px = (float(row[k]) for k in ('cx', 'cy', 'r', 'tolerance_px'))
                # Positions from the top-left corner scale with the picture.
                x, y, r = x * sx, y * sy, r * sx
                tol = max(0.01 * r, px * sx)
                a = np.asarray(img).astype(np.float32)
                def distance():
                    yy, xx = np.mgrid[0:a.shape[0], 0:a.shape[1]]
                    return np.hypot(xx - x, yy - y) / r
                a = change(a, distance)
                x0 = y0 = 0
                if cut:
                    left, top, right, bottom = cut
                    x0 = max(0, round(x - left * r)) if left else 0
                    y0 = max(0, round(y - top * r)) if top else 0
                    x1 = min(a.shape[1], round(x + right * r)) if right else a.shape[1]
                    y1 = min(a.shape[0], round(y + bottom * r)) if bottom else a.shape[0]
                    a = a[y0:y1, x0:x1]
                    x, y = x - x0, y - y0
                out = Image.fromarray(np.clip(a + 0.5, 0, 255).astype(np.uint8))
                out.save(path, **({'quality': quality} if quality else {}))
                found, _ = detect(path)
                if isinstance(found, str):
                    off_bar.append(f"{row['file']} refused")
                    continue
                off = max(abs(found['cx'] - x), abs(found['cy'] - y), abs(found['radius'] - r))
                if off <= tol:
                    met += 1
                else:
                    confident += found['confidence'] >= 0.5
                    off_bar.append(f"{row['file']} {off:.1f} px off (bar {tol:.1f}), confidence {found['confidence']:.2f}")
            total, total_met, total_confident = total + len(rows), total_met + met, total_confident + confident
            print(f"{name}: {met} of {len(rows)} within their bar, {confident} outside it at confidence 0.5 or more; off: {'; '.join(off_bar) or 'none'}")
    print(f'in all: {total_met} of {total} within their bar, {total_confident} outside it at confidence 0.5 or more')


def full_frame():
    """Pictures with no circle, which must be refused: each frame cut to a full-frame picture
    inside its circle (0.8 by 0.6 and 0.92 by 0.38 of the radius either side of the centre, as
    a diagonal fisheye and a wide crop show), and the ordinary photographs that scikit-image
    ships, where it is installed: how many are refused, given at a confidence under 0.5, or
    given a circle at 0.5 or more (a confident invented circle)."""
    import glob
    import tempfile
    from PIL import Image
    pictures = []
    with tempfile.TemporaryDirectory() as tmp:
        for row in rows:
            img = Image.open(os.path.join(FIXTURES, 'real-more', row['file'])).convert('RGB')
            x, y, r = (float(row[k]) for k in ('cx', 'cy', 'r'))
            for name, (hw, hh) in (('0.8 by 0.6', (0.8, 0.6)), ('0.92 by 0.38', (0.92, 0.38))):
                hh = min(hh * r, y - 1, img.size[1] - y - 1)
                box = (max(0, round(x - hw * r)), round(y - hh), min(img.size[0], round(x + hw * r)), round(y + hh))
                path = os.path.join(tmp, f"{row['file'][:-4]} cut {name}.png")
                img.crop(box).save(path)
                pictures.append(path)
        try:
            import skimage
            data = os.path.join(os.path.dirname(skimage.__file__), 'data')
            # The photographs (not the drawings, the micrographs, the colour wheel or the
            # retina, which hold circles).
            photos = ['astronaut.png', 'brick.png', 'camera.png', 'chelsea.png', 'clock_motion.png', 'coffee.png',
                      'coins.png', 'grass.png', 'gravel.png', 'hubble_deep_field.jpg', 'moon.png', 'motorcycle_left.png',
                      'page.png', 'rocket.jpg', 'text.png']
            pictures += [os.path.join(data, f) for f in photos if os.path.exists(os.path.join(data, f))]
        except ImportError:
            print('(scikit-image is not installed: its photographs are left out)')
        refused, weak, invented = 0, [], []
        for path in pictures:
            found, _ = detect(path)
            if isinstance(found, str):
                refused += 1
            elif found['confidence'] < 0.5:
                weak.append(f"{os.path.basename(path)} ({found['confidence']:.2f})")
            else:
                invented.append(f"{os.path.basename(path)} r {found['radius']:.1f} ({found['confidence']:.2f})")
        print(f"no circle to find: {refused} of {len(pictures)} refused; {len(weak)} given at a confidence under 0.5: "
              f"{'; '.join(weak) or 'none'}; {len(invented)} given at 0.5 or more: {'; '.join(invented) or 'none'}")


if VARIANTS:
    variants()
    full_frame()
    sys.exit(0)
met = held = 0
for row in rows:
    x, y, r, px = (float(row[k]) for k in ('cx', 'cy', 'r', 'tolerance_px'))
    tol = max(0.01 * r, px)
    found, ms = detect(os.path.join(FIXTURES, 'real-more', row['file']))
    if isinstance(found, str):
        print(f"{row['file']}: refused ({found}), {ms:.0f} ms")
        continue
    off = max(abs(found['cx'] - x), abs(found['cy'] - y), abs(found['radius'] - r))
    within = off <= tol
    met += within
    held += row['held'] == '1'
    housing = f", housing r {found['housing']['radius']:.1f}" if found.get('housing') else ''
    mark = 'within' if within else 'OFF'
    print(f"{row['file']}: ({found['cx']:.1f}, {found['cy']:.1f}) r {found['radius']:.1f} against ({x}, {y}) r {r}: "
          f"{100 * off / r:.2f} % off ({mark} {tol:.1f} px{'' if row['held'] == '1' else ', not held'}), confidence {found['confidence']:.2f}{housing}, {ms:.0f} ms")
print(f'{met} of {len(rows)} within their bar ({held} held by the tests)')
found, ms = detect(os.path.join(FIXTURES, 'real-more', 'dual_insta360air_room_1920x960.png'), '--dual')
# The README's circles of the two halves (the tests hold each within 3 px).
for half, (x, y, r) in [('front', (476.7, 473.6, 494.5)), ('back', (1437.9, 484.3, 494.7))]:
    if isinstance(found, str):
        print(f'insta360 air dual frame: refused ({found})')
        break
    c = found[half]
    off = max(abs(c['cx'] - x), abs(c['cy'] - y), abs(c['radius'] - r))
    print(f"insta360 air {half}: ({c['cx']:.1f}, {c['cy']:.1f}) r {c['radius']:.1f} against ({x}, {y}) r {r}: {off:.1f} px off, confidence {c['confidence']:.2f}")
print(f'insta360 air dual frame: {ms:.0f} ms')
found, ms = detect(os.path.join(FIXTURES, 'real', 'kb_tumvi_cam0_512x512_16bit.png'))
print(f"TUM VI frame (no circle to find): {'refused: ' + found if isinstance(found, str) else 'found ' + str(found)}, {ms:.0f} ms")
