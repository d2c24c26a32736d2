#!/usr/bin/env python3
"""Packs Gyroflow's lens-profile database (a checkout of gyroflow/lens_profiles, CC0 1.0) into
the compact table defish ships: gyroflow.tsv.gz, one profile a line, tab-separated:

  id  brand  model  lens  setting  note  width  height  fps  fx  skew  cx  fy  cy  k1  k2  k3  k4
  h_stretch  v_stretch  asymmetrical  digital_lens  official  rms  file  calib_width  calib_height
  crop

`id` is the profile's `identifier` where it has a unique one, else empty, and the profile's ID
is its file's path in the database without `.json` (most profiles have no identifier). After a
profile come its `compatible_settings` that are the same calibration at another size and frame
rate, or that mode seen through a stabilisation crop (`crop`) or a digital lens (`digital_lens`,
GoPro's SuperView and HyperView), with no other keys than `identifier`, `width`, `height`,
`fps`, `frame_readout_time`, `lens_model`, `crop` and `digital_lens`, one a line: their own
identifier, size, frame rate, lens name, digital lens and crop, the profile's numbers, and the
profile's size as `calib_width`, `calib_height` (a profile's own line has its own size there);
defish scales the numbers to the setting's size as it scales any calibration, and keeps only
the settings whose size is a resize of the profile's (widened by the digital lens). `crop` is
1 where the profile or setting has none. Numbers are written as Python's repr, the shortest text that
reads back to the same f64. Usage:

  python3 assets/lens-profiles/pack.py PATH/TO/lens_profiles COMMIT
"""
import collections, gzip, json, os, sys

root, commit = sys.argv[1], sys.argv[2]
files = sorted(os.path.relpath(os.path.join(d, f), root)
               for d, _, fs in os.walk(root) for f in fs if f.endswith('.json'))
profiles = []
for rel in files:
    with open(os.path.join(root, rel), encoding='utf-8') as fh:
        j = json.load(fh)
    fp = j.get('fisheye_params') or {}
    k, d = fp.get('camera_matrix'), fp.get('distortion_coeffs')
    if not k or not d or len(d) != 4 or j.get('distortion_model'):
        continue  # not the OpenCV fisheye model
    profiles.append((rel, j, k, d))


def fp_rms(j):
    return (j.get('fisheye_params') or {}).get('RMS_error') or 0

# The keys a compatible setting may have and be the profile's calibration at another size.
PLAIN = {'identifier', 'width', 'height', 'fps', 'frame_readout_time', 'lens_model', 'crop', 'digital_lens'}

def settings(j):
    for c in j.get('compatible_settings') or []:
        if (isinstance(c, dict) and set(c) <= PLAIN and c.get('identifier') and c.get('width') and c.get('height')
                and isinstance(c.get('digital_lens') or '', str) and isinstance(c.get('crop') or 1, (int, float))):
            yield c

# A profile's identifier is its ID where no other profile has it; a setting is kept where no
# profile and no other setting has its identifier.
count = collections.Counter((j.get('identifier') or '') for _, j, _, _ in profiles)
setting_count = collections.Counter(c['identifier'] for _, j, _, _ in profiles for c in settings(j))

def text(v):
    return ' '.join(str(v if v is not None else '').split())

def num(v):
    return repr(float(v))

lines = []
for rel, j, k, d in profiles:
    ident = j.get('identifier') or ''
    pid = ident if ident and count[ident] == 1 else ''  # empty: the file's path without .json
    dim = j.get('calib_dimension') or {}
    w, h = str(int(dim['w'])), str(int(dim['h']))
    row = [pid, text(j.get('camera_brand')), text(j.get('camera_model')), text(j.get('lens_model')),
           text(j.get('camera_setting')), text(j.get('note')), w, h,
           num(j.get('fps') or 0), num(k[0][0]), num(k[0][1]), num(k[0][2]), num(k[1][1]), num(k[1][2]),
           *map(num, d), num(j.get('input_horizontal_stretch') or 1), num(j.get('input_vertical_stretch') or 1),
           '1' if j.get('asymmetrical') else '0', text(j.get('digital_lens')), '1' if j.get('official') else '0',
           num(fp_rms(j)), rel, w, h, num(j.get('crop') or 1)]
    lines.append('\t'.join(row))
    for c in settings(j):
        if setting_count[c['identifier']] != 1 or count[c['identifier']]:
            continue
        srow = list(row)
        srow[0], srow[6], srow[7] = c['identifier'], str(int(c['width'])), str(int(c['height']))
        srow[8] = num(c.get('fps') or j.get('fps') or 0)
        if text(c.get('lens_model')):
            srow[3] = text(c['lens_model'])
        if 'digital_lens' in c:
            srow[21] = text(c['digital_lens'])
        if 'crop' in c:
            srow[27] = num(c['crop'] or 1)
        lines.append('\t'.join(srow))
out = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'gyroflow.tsv.gz')
head = f'# gyroflow/lens_profiles @ {commit} (CC0 1.0), {len(lines)} profiles, packed by assets/lens-profiles/pack.py\n'
with gzip.GzipFile(out, 'wb', mtime=0) as g:
    g.write((head + '\n'.join(lines) + '\n').encode('utf-8'))
print(f'{len(lines)} profiles of {len(files)} files -> {out} ({os.path.getsize(out)} bytes)')
