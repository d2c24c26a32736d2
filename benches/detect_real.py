#!/usr/bin/env python3
"""`defish detect` on the real frames of ../shared/fixtures/real-more against the circles of
their README (tests/data/real_circles.csv): for each frame the circle found, how far it is off
(the largest of the centre's and the radius's errors, as a share of the radius), the
confidence, the housing where one is reported, and whether it is within the bar the tests
hold (1 % of the radius, or the table's pixels); then the Insta360 Air dual frame's halves
(`detect --dual`) and the TUM VI frame, whose circle is larger than the frame and must be
refused. Frames the table marks as not yet met are measured too.

    python3 benches/detect_real.py [DEFISH]     (the fixtures beside the repository)
"""
import csv
import json
import os
import subprocess
import sys
import time

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'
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
