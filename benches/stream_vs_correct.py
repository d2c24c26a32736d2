#!/usr/bin/env python3
"""Random sweep: every `defish stream` frame against `defish correct` on the same picture.

    python3 benches/stream_vs_correct.py [SEED] [COUNT] [view-path]   (needs numpy, pillow, ffmpeg)

Each case draws a lens (ideal: model and field of view; or a calibration file from
../shared/fixtures/real when that folder is there), one lens or a dual frame (ideal lenses,
the back one turned, or the kalibr camchain's two cameras side by side), a projection and a
turned view, a kernel, antialiasing, an output size and an input format (rgb24, gray,
gray16le, rgb48le raw; 4:2:0 and 4:4:4 y4m, nv12, yuv422p), runs `correct` on the picture
and `stream` on the same picture as one frame, and compares the bytes (YUV: the luma plane
against the gray still inside the circle, video black outside). Prints each case that
differs (pixels off and by how much) and a count at the end. With `view-path`, each case's
view (yaw, pitch, roll and an --hfov drawn where the case has none) goes to `stream` as a
`--view-path` file of one key frame instead of options, so that the stream takes the moving
view's route. Uses target/release/defish.
"""
import os
import random
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFISH = os.path.join(REPO, "target", "release", "defish")
REAL = os.path.join(REPO, "..", "shared", "fixtures", "real")
CALIBS = [
    ("ocam190_OcamCalib.yml", (752, 480)),
    ("ocam_fisheye2_calib_results.txt", (748, 480)),
    ("kb_tumvi_camchain-imucam-imucalib.yaml", (512, 512)),
    ("kb_gopro3_out_camera_fisheye_data.xml", (1000, 750)),
]
CAMCHAIN = "kb_tumvi_camchain-imucam-imucalib.yaml"


def run(args, data=None):
    return subprocess.run([DEFISH] + args, input=data, capture_output=True)


def ffmpeg_raw(path, pix_fmt):
    return subprocess.run(["ffmpeg", "-v", "error", "-i", path, "-f", "rawvideo", "-pix_fmt", pix_fmt, "-"], capture_output=True, check=True).stdout


class Pictures:
    """The test pictures of each size, made once: RGB with noise (so kernels differ), its gray,
    and a 16-bit RGB copy (ffmpeg's, whose samples are read back as they are)."""

    def __init__(self, work):
        self.work = work
        self.made = {}

    def get(self, name, size, dual):
        if name in self.made:
            return self.made[name]
        w, h = size
        png = os.path.join(self.work, name + ".png")
        synth = ["synth", png, "--canvas", f"{w}x{h}"] + (["--dual", "--fov", "190"] if dual else ["--fov", "200"])
        if name == "one":
            synth += ["--circle", "322,238,230"]
        if name == "two":
            synth += ["--back-rotation", "1,-1,0.5"]
        assert run(synth).returncode == 0
        rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
        rgb = np.clip(rgb + np.random.default_rng(1).integers(-20, 21, rgb.shape), 0, 255).astype(np.uint8)
        Image.fromarray(rgb).save(png)
        gray = os.path.join(self.work, name + "_g.png")
        Image.fromarray(rgb).convert("L").save(gray)
        deep = os.path.join(self.work, name + "_16.png")
        subprocess.run(["ffmpeg", "-v", "error", "-y", "-i", png, "-pix_fmt", "rgb48be", deep], check=True)
        white = os.path.join(self.work, name + "_white.png")
        Image.new("L", size, 255).save(white)
        self.made[name] = {"size": size, "png": png, "gray": gray, "deep": deep, "white": white,
                           "rgb": rgb.tobytes(), "y": np.asarray(Image.open(gray)).tobytes(), "rgb48": ffmpeg_raw(deep, "rgb48le")}
        return self.made[name]


def draw(rng, have_real):
    """One case: (picture name, size, dual, options, output size or None, format)."""
    kinds = ["one", "one", "two"] + (["calib", "calib", "dualcalib"] if have_real else [])
    kind = rng.choice(kinds)
    o = []
    if kind == "calib":
        file, size = rng.choice(CALIBS)
        name, dual = file, False
        o += ["--calib", os.path.join(REAL, file)]
        if rng.random() < 0.5:
            o += ["--fov", str(rng.choice([120, 160, 180, 190]))]
    elif kind == "dualcalib":
        name, size, dual = "dualcalib", (1024, 512), True
        o += ["--dual", "--calib", os.path.join(REAL, CAMCHAIN), "--camera", "cam0", "--camera", "cam1"]
    else:
        lens = rng.choice(["equidistant", "equisolid", "stereographic", "orthographic"])
        if kind == "two":
            name, size, dual = "two", (800, 400), True
            fov = 180 if lens == "orthographic" else rng.choice([190, 195])
            o += ["--dual", "--circles", "200,200,200:600,200,200", "--back-rotation", "1,-1,0.5"]
            if fov > 180 and rng.random() < 0.4:
                o += ["--blend", str(rng.choice([0, 3]))]
        else:
            name, size, dual = "one", (640, 480), False
            fov = {"orthographic": rng.choice([170, 180]), "stereographic": rng.choice([180, 190, 200])}.get(lens, rng.choice([180, 190, 200, 210]))
            o += ["--circle", "322,238,230"]
        o += ["--lens", lens, "--fov", str(fov)]
    proj = rng.choice(["latlong", "perspective", "cylindrical", "stereographic", "fisheye"])
    o += ["--projection", proj]
    if proj == "perspective":
        o += ["--hfov", str(rng.choice([60, 90, 120]))]
    if proj == "cylindrical":
        o += ["--hfov", str(rng.choice([120, 180])), "--vfov", str(rng.choice([60, 90]))]
    if proj in ("fisheye", "stereographic") and rng.random() < 0.5:
        o += ["--hfov", str(rng.choice([120, 180, 200]))]
    if rng.random() < 0.6:
        o += ["--yaw", str(rng.choice([0, 15, -30, 90])), "--pitch", str(rng.choice([0, 10, -20])), "--roll", str(rng.choice([0, 5, -45]))]
    interp = rng.choice(["nearest", "bilinear", "bicubic", "lanczos3"])
    o += ["--interp", interp]
    if interp != "nearest" and rng.random() < 0.3:
        o += ["--antialias"]
    out = f"{rng.randint(60, 700)}x{rng.randint(50, 500)}" if rng.random() < 0.7 else None
    fmt = rng.choice(["rgb24", "gray", "gray16le", "rgb48le", "y4m420", "y4m444", "nv12", "yuv422p"])
    return name, size, dual, o, out, fmt


def as_view_path(work, o, dual):
    """`o` with an --hfov (drawn where it has none), and the stream's options: the view's
    yaw, pitch, roll and hfov as a --view-path file of one key frame."""
    o = list(o)
    if "--hfov" not in o:
        proj = o[o.index("--projection") + 1]
        o += ["--hfov", str({"latlong": 360 if dual else 180, "cylindrical": 150, "perspective": 90}.get(proj, 180))]
    view = {"--yaw": "0", "--pitch": "0", "--roll": "0"}
    streamed = []
    i = 0
    while i < len(o):
        if o[i] in ("--yaw", "--pitch", "--roll", "--hfov"):
            view[o[i]] = o[i + 1]
            i += 2
        else:
            streamed.append(o[i])
            i += 1
    csv = os.path.join(work, "view.csv")
    with open(csv, "w") as f:
        f.write(f"frame,yaw,pitch,roll,hfov\n0,{view['--yaw']},{view['--pitch']},{view['--roll']},{view['--hfov']}\n")
    return o, streamed + ["--view-path", csv]


def case(pics, work, name, size, dual, o, out, fmt, view_path=False):
    """None where the stream's frame is the still's, else what differs."""
    p = pics.get(name, size, dual)
    so = o
    if view_path:
        o, so = as_view_path(work, o, dual)
    w, h = size
    still = os.path.join(work, "still.png")
    sized = ["--size", out] if out else []
    source = {"rgb24": p["png"], "rgb48le": p["deep"], "gray16le": p["deep"]}.get(fmt, p["gray"])
    if fmt == "gray16le":
        # A 16-bit gray still of the deep picture's red channel, and its samples raw.
        source = os.path.join(work, name + "_r16.png")
        if not os.path.exists(source):
            red = np.frombuffer(p["rgb48"], "<u2").reshape(h, w, 3)[..., 0].copy()
            Image.fromarray(red).save(source)
    c = run(["correct", source, "-o", still] + o + sized)
    streamed = ["--out-size", out] if out else []
    if fmt in ("rgb24", "gray", "gray16le", "rgb48le"):
        data = {"rgb24": p["rgb"], "gray": p["y"], "rgb48le": p["rgb48"]}.get(fmt)
        if fmt == "gray16le":
            data = np.asarray(Image.open(source)).astype("<u2").tobytes()
        s = run(["stream", "--size", f"{w}x{h}", "--pix-fmt", fmt] + so + streamed, data)
    else:
        cw, ch = {"y4m420": ((w + 1) // 2, (h + 1) // 2), "nv12": ((w + 1) // 2, (h + 1) // 2), "y4m444": (w, h), "yuv422p": ((w + 1) // 2, h)}[fmt]
        frame = p["y"] + bytes([128]) * (cw * ch * 2)
        if fmt.startswith("y4m"):
            tag = {"y4m420": "C420jpeg", "y4m444": "C444"}[fmt]
            s = run(["stream", "--format", "y4m"] + so + streamed, f"YUV4MPEG2 W{w} H{h} F25:1 Ip {tag}\nFRAME\n".encode() + frame)
        else:
            s = run(["stream", "--size", f"{w}x{h}", "--pix-fmt", fmt] + so + streamed, frame)
    if c.returncode or s.returncode:
        return None if c.returncode == s.returncode else f"exit {c.returncode} against {s.returncode}: {c.stderr[-200:]} {s.stderr[-200:]}"
    if fmt == "rgb48le":
        want = np.frombuffer(ffmpeg_raw(still, "rgb48le"), "<u2")
        got = np.frombuffer(s.stdout, "<u2")
    elif fmt == "gray16le":
        want = np.asarray(Image.open(still)).astype(np.uint16)
        got = np.frombuffer(s.stdout, "<u2")
    else:
        want = np.asarray(Image.open(still))
        got = s.stdout
        if fmt.startswith("y4m"):
            got = got[got.index(b"\n") + 1 + 6:]
        got = np.frombuffer(got[: want.nbytes], want.dtype).reshape(want.shape)
        if fmt not in ("rgb24", "gray", "gray16le"):
            # Luma: inside the circle the gray still's, outside video black (the still's 0).
            assert run(["correct", p["white"], "-o", os.path.join(work, "mask.png")] + o + sized).returncode == 0
            inside = np.asarray(Image.open(os.path.join(work, "mask.png"))) > 0
            if not (got[~inside] == 16).all():
                return "outside the circle, luma is not video black"
            got = np.where(inside, got, want)
    if want.size != got.size:
        return f"sizes {want.size} and {got.size}"
    d = np.abs(want.astype(int).ravel() - got.astype(int).ravel())
    if d.max() == 0:
        return None
    return f"{(d > 0).sum()} of {d.size} samples off, by at most {d.max()} ({100 * (d > 0).mean():.4f} %)"


def main():
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 100
    view_path = len(sys.argv) > 3 and sys.argv[3] == "view-path"
    rng = random.Random(seed)
    have_real = os.path.isdir(REAL)
    differ = 0
    with tempfile.TemporaryDirectory() as work:
        pics = Pictures(work)
        for k in range(count):
            name, size, dual, o, out, fmt = draw(rng, have_real)
            if name == "dualcalib" and name not in pics.made:
                # The camchain's two 512 x 512 cameras side by side.
                pics.get(name, size, True)
            problem = case(pics, work, name, size, dual, o, out, fmt, view_path)
            if problem:
                differ += 1
                print(f"case {k}: {fmt} {' '.join(o)} {out or ''}: {problem}", flush=True)
    print(f"{count} cases, {differ} differ")


if __name__ == "__main__":
    main()
