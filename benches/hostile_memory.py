#!/usr/bin/env python3
"""Peak memory of `defish correct` and `defish detect` refusing a header bomb: a PNG of 68
bytes whose header claims 100000 x 100000 RGB pixels (30 GB decoded). Each command must refuse
it from its header, naming the size and the limit; printed: the exit status, the peak resident
memory (GNU time's maximum resident set size, GPU driver included) and the error line.

    python3 benches/hostile_memory.py [DEFISH]     (Linux, /usr/bin/time)
"""
import os
import struct
import subprocess
import sys
import tempfile
import zlib

DEFISH = sys.argv[1] if len(sys.argv) > 1 else 'target/release/defish'


def chunk(kind, data):
    return struct.pack('>I', len(data)) + kind + data + struct.pack('>I', zlib.crc32(kind + data))


def png_bomb(w, h):
    # A stored (uncompressed) deflate block of ten zero bytes in a zlib wrapper.
    idat = bytes([0x78, 0x01, 0x01, 0x0A, 0x00, 0xF5, 0xFF] + [0] * 10 + [0x0A, 0x00, 0x01])
    return b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0)) + chunk(b'IDAT', idat) + chunk(b'IEND', b'')


with tempfile.TemporaryDirectory() as d:
    bomb = os.path.join(d, 'bomb.png')
    with open(bomb, 'wb') as f:
        f.write(png_bomb(100000, 100000))
    print(f'{os.path.getsize(bomb)}-byte PNG claiming 100000x100000')
    for args in (['correct', bomb, '-o', os.path.join(d, 'out.png')], ['detect', bomb]):
        r = subprocess.run(['/usr/bin/time', '-f', 'PEAK %M', DEFISH, *args], capture_output=True, text=True)
        lines = r.stderr.strip().splitlines()
        peak = next(int(l.split()[1]) for l in lines if l.startswith('PEAK '))
        error = next((l for l in lines if l.startswith('error:')), '')
        print(f'{args[0]}: exit {r.returncode}, peak {peak / 1024:.0f} MiB: {error}')
