#!/usr/bin/env python3
"""`defish map` and `correct` against an f64 implementation of geometry.md §4, §7-§11 written from
our text.

    pip install opencv-python-headless numpy pyyaml
    cargo build --release && python3 benches/spec_check.py SEED COUNT [path/to/defish]

Random option sets: the four ideal lenses at random fields of view and circles; the OpenCV XML,
kalibr (both cameras) and OCamCalib calibrations of ../shared/fixtures/real at their size and
resized (a half, a quarter, rounded to whole pixels); dual frames with turned back lenses; all
five projections with random fields of view, rotations and output sizes, or their default sizes
(a perspective view without --hfov of an OpenCV or kalibr calibration: the lens's own camera
matrix at the picture's size, scaled with --size, geometry.md §13).
Each map (its 32-bit float TIFF) is compared with the positions docs/geometry.md gives: the worst distance
in pixels where both have a source, and the pixels where one has a source and the other not,
leaving out those within 1e-4 rad of the lens's limit or 2e-3 px of the frame's (or a dual
half's) edge, where f32 may fall either side. In a dual map a direction seen by both lenses
takes the one nearer its own axis (either, within 1e-5 rad of the seam, including a 180° pair's
seam, which lies on both lenses' limits). Every other single-lens case also runs `correct` on a
picture of smooth colour content with each kernel in turn (nearest, bilinear, bicubic,
Lanczos-3), against the kernel of geometry.md §4 and §10 at our positions, rounded (away from the
mask's edges, and for nearest from pixel boundaries). A case is flagged past 0.02 px, with any
such pixel, or with a sample more than a level apart (any for nearest) or fewer identical than
the bars below; the exit status is 1 if any was."""
import math, os, random, subprocess, sys, re, tempfile
import numpy as np, cv2, yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIX = os.path.join(ROOT, "..", "shared", "fixtures", "real")
seed = int(sys.argv[1]); count = int(sys.argv[2])
B = sys.argv[3] if len(sys.argv) > 3 else os.path.join(ROOT, "target", "release", "defish")
R = random.Random(seed)
D = tempfile.mkdtemp(prefix="spec_check")
rad = math.radians

def Ry(a): c, s = math.cos(a), math.sin(a); return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
def Rx(b): c, s = math.cos(b), math.sin(b); return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
def Rz(c_): c, s = math.cos(c_), math.sin(c_); return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

# ---------- views (§9): direction of each output pixel centre, (H, W, 3), and a valid mask
def view_dirs(proj, W, H, hfov, vfov, vfov_given, intrinsics=None):
    c = np.arange(W) + 0.5; k = np.arange(H) + 0.5
    px, py = np.meshgrid(c, k)
    qx, qy = px - W / 2, H / 2 - py
    rho = np.hypot(qx, qy)
    ok = np.ones((H, W), bool)
    if proj == "latlong":
        lam = (px / W - 0.5) * rad(hfov); lat = (0.5 - py / H) * rad(vfov)
        d = np.stack([np.cos(lat) * np.sin(lam), np.sin(lat), np.cos(lat) * np.cos(lam)], -1)
    elif proj == "perspective" and intrinsics:
        # §13: a calibrated lens's own camera matrix (fx, fy, skew, and the principal point in
        # these coordinates), camera frame y down.
        fx, fy, skew, cx, cy = intrinsics
        y = (py - cy) / fy; x = (px - cx - skew * y) / fx
        d = np.stack([x, -y, np.ones_like(x)], -1)
    elif proj == "perspective":
        f = (W / 2) / math.tan(rad(hfov) / 2)
        d = np.stack([qx / f, qy / f, np.ones_like(qx)], -1)
    elif proj == "cylindrical":
        lam = (px / W - 0.5) * rad(hfov)
        h = (0.5 - py / H) * 2 * math.tan(rad(vfov) / 2) if vfov_given else qy * rad(hfov) / W
        d = np.stack([np.sin(lam), h, np.cos(lam)], -1)
    elif proj == "stereographic":
        fs = (W / 2) / (2 * math.tan(rad(hfov) / 4)); t = 2 * np.arctan(rho / (2 * fs))
        rs = np.where(rho > 0, rho, 1)
        d = np.stack([np.sin(t) * qx / rs, np.sin(t) * qy / rs, np.cos(t)], -1)
    elif proj == "fisheye":
        t = rho / (W / 2) * rad(hfov) / 2
        rs = np.where(rho > 0, rho, 1)
        d = np.stack([np.sin(t) * qx / rs, np.sin(t) * qy / rs, np.cos(t)], -1)
        ok = rho <= W / 2
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return d, ok

# ---------- lenses (§7, §8): direction (N, 3) -> (x, y), theta, theta_max
def ideal(lens, cx, cy, Rr, fov):
    a2 = rad(fov) / 2
    def f(d):
        th = np.arccos(np.clip(d[:, 2], -1, 1)); ph = np.arctan2(d[:, 1], d[:, 0])
        r = {"equidistant": th / a2, "equisolid": np.sin(th / 2) / math.sin(a2 / 2),
             "stereographic": np.tan(th / 2) / math.tan(a2 / 2),
             "orthographic": np.sin(th) / math.sin(a2)}[lens]
        return cx + Rr * r * np.cos(ph), cy - Rr * r * np.sin(ph), th, a2
    return f

def fold(g, hi=math.pi):
    """First theta where g stops increasing (scan + bisection), at most hi."""
    ts = np.linspace(0, hi, 200001)[1:]
    v = g(ts); dv = np.diff(v)
    i = np.nonzero(dv <= 0)[0]
    return ts[i[0]] if len(i) else hi

def kb(fx, fy, skew, cx, cy, k, fov):
    def td(t): return t * (1 + k[0] * t**2 + k[1] * t**4 + k[2] * t**6 + k[3] * t**8)
    tmax = fold(td)
    if fov is not None: tmax = min(tmax, rad(fov) / 2)
    def f(d):
        X, Y, Z = d[:, 0], -d[:, 1], d[:, 2]
        n = np.hypot(X, Y); th = np.arctan2(n, Z)
        ax, ay = np.where(n > 0, X / np.where(n > 0, n, 1), 0), np.where(n > 0, Y / np.where(n > 0, n, 1), 0)
        xd, yd = td(th) * ax, td(th) * ay
        u = fx * xd + skew * yd + cx; v = fy * yd + cy
        return u + 0.5, v + 0.5, th, tmax
    return f

def ds(xi, al, fu, fv, pu, pv, fov):
    w1 = al / (1 - al) if al <= 0.5 else (1 - al) / al
    w2 = (w1 + xi) / math.sqrt(2 * w1 * xi + xi * xi + 1)
    tlim = math.acos(max(-1, min(1, -w2)))
    def proj(t):  # radius on the image as a function of theta (unit fu)
        X, Z = np.sin(t), np.cos(t); k_ = xi + Z; d2 = np.sqrt(X * X + k_ * k_)
        return X / (al * d2 + (1 - al) * k_)
    tmax = min(tlim, fold(proj, tlim))
    if fov is not None: tmax = min(tmax, rad(fov) / 2)
    def f(d):
        X, Y, Z = d[:, 0], -d[:, 1], d[:, 2]
        d1 = np.sqrt(X * X + Y * Y + Z * Z); k_ = xi * d1 + Z; d2 = np.sqrt(X * X + Y * Y + k_ * k_)
        den = al * d2 + (1 - al) * k_
        th = np.arccos(np.clip(Z / d1, -1, 1))
        return fu * X / den + pu + 0.5, fv * Y / den + pv + 0.5, th, tmax
    return f

def ocam(invpol, xc, yc, c, dd, e, fov):
    def rho_t(t): return sum(a * t**i for i, a in enumerate(invpol))
    tmax = fold(lambda th: rho_t(th - math.pi / 2))
    if fov is not None: tmax = min(tmax, rad(fov) / 2)
    def f(d):
        X, Y, Z = -d[:, 1], d[:, 0], -d[:, 2]
        n = np.hypot(X, Y); n = np.where(n > 0, n, 1e-300)
        t = np.arctan(Z / n); rho = rho_t(t)
        row = c * (X * rho / n) + dd * (Y * rho / n) + xc
        col = e * (X * rho / n) + (Y * rho / n) + yc
        th = np.arccos(np.clip(d[:, 2], -1, 1))
        return col + 0.5, row + 0.5, th, tmax
    return f

def scaled(f, sx, sy):
    """The calibrated model for a picture resized by (sx, sy): each position moves with its pixel."""
    def g(d):
        x, y, th, tm = f(d)
        return x * sx, y * sy, th, tm
    return g

def read_calib(name, cam, W, H, fov):
    p = os.path.join(FIX, name); s = open(p).read()
    if name.endswith(".xml"):
        def mat(tag):
            m = re.search(rf"<{tag}[^>]*>.*?<data>(.*?)</data>", s, re.S)
            return [float(x) for x in m.group(1).split()]
        K = mat("camera_matrix"); k = mat("distortion_coefficients")
        w0 = int(re.search(r"<image_width>(\d+)", s).group(1)); h0 = int(re.search(r"<image_height>(\d+)", s).group(1))
        f, pp = kb(K[0], K[4], K[1], K[2], K[5], k, fov), (K[2] + .5, K[5] + .5)
        pin = (K[0], K[4], K[1])
    elif name.endswith(".yaml"):
        y = yaml.safe_load(s)[cam]; w0, h0 = y["resolution"]
        fu, fv, pu, pv = y["intrinsics"]
        f, pp = kb(fu, fv, 0, pu, pv, y["distortion_coeffs"], fov), (pu + .5, pv + .5)
        pin = (fu, fv, 0.0)
    elif name.endswith(".txt"):
        lines = [l for l in s.splitlines() if l.strip() and not l.startswith("#")]
        inv = [float(x) for x in lines[1].split()]; inv = inv[1:1 + int(inv[0])]
        xc, yc = map(float, lines[2].split()); c, dd, e = map(float, lines[3].split())
        h0, w0 = map(int, lines[4].split())
        f, pp = ocam(inv, xc, yc, c, dd, e, fov), (yc + .5, xc + .5)
        pin = None
    sx, sy = W / w0, H / h0
    # The camera matrix at the picture's size (§13 keeps it for a perspective view): none for
    # OCamCalib, which has no pinhole of its own.
    pinhole = (pin[0] * sx, pin[1] * sy, pin[2] * sx, pp[0] * sx, pp[1] * sy) if pin else None
    return scaled(f, sx, sy), pp[0] * sx, pp[1] * sy, pinhole

CAL = {  # the calibrated sizes
    "kb_gopro3_out_camera_fisheye_data.xml": (1000, 750), "kb_tumvi_camchain-imucam-imucalib.yaml": (512, 512),
       "ocam_fisheye2_calib_results.txt": (748, 480)}

# ---------- kernels (§4, §10): an 8-bit picture (H, W, 3) sampled at positions, fill 0 where none
def keys(t):
    t = np.abs(t); a = -0.5
    return np.where(t <= 1, (a + 2) * t**3 - (a + 3) * t**2 + 1, np.where(t < 2, a * t**3 - 5 * a * t**2 + 8 * a * t - 4 * a, 0))

def lanczos(t):
    return np.where(np.abs(t) < 3, np.sinc(t) * np.sinc(t / 3), 0)

def sample(img, x, y, has, interp):
    H, W = img.shape[:2]; img = img.astype(np.float64)
    if interp == "nearest":
        i = np.clip(np.floor(x), 0, W - 1).astype(int); j = np.clip(np.floor(y), 0, H - 1).astype(int)
        v = img[j, i]
    else:
        u, w = x - 0.5, y - 0.5; i0, j0 = np.floor(u), np.floor(w); fu, fw = u - i0, w - j0
        taps = {"bilinear": (0, 2), "bicubic": (-1, 3), "lanczos3": (-2, 4)}[interp]
        ks = np.arange(*taps)
        def wts(f):
            t = f[:, None] - ks[None, :]
            if interp == "bilinear": wt = np.maximum(0, 1 - np.abs(t))
            elif interp == "bicubic": wt = keys(t)
            else: wt = lanczos(t)
            return wt / wt.sum(1, keepdims=True)
        wx, wy = wts(fu), wts(fw)
        ii = np.clip(i0[:, None] + ks[None, :], 0, W - 1).astype(int); jj = np.clip(j0[:, None] + ks[None, :], 0, H - 1).astype(int)
        v = np.zeros((len(x), 3))
        for a in range(len(ks)):
            for b in range(len(ks)):
                v += (wy[:, a] * wx[:, b])[:, None] * img[jj[:, a], ii[:, b]]
    v = np.clip(np.floor(v + 0.5), 0, 255)
    return np.where(has[:, None], v, 0)

def picture(W, H):
    """Smooth colour content with some detail, 8-bit RGB."""
    yy, xx = np.mgrid[0:H, 0:W] + 0.5
    ch = [127.5 + 80 * np.sin(xx / (3 + 2 * k) + k) * np.cos(yy / (4 + k)) + 40 * np.sin((xx + yy) / 7.0 + k) for k in range(3)]
    return np.clip(np.floor(np.stack(ch, -1) + 0.5), 0, 255).astype(np.uint8)

def case():
    args = []; dual = R.random() < 0.25
    calib = None if dual else (R.choice(list(CAL)) if R.random() < 0.35 else None)
    fov = None
    if calib:
        w0, h0 = CAL[calib]; sc = R.choice([1, 1, 0.5, 0.25]); SW, SH = round(w0 * sc), round(h0 * sc)
        cam = "cam0"
        if calib.endswith(".yaml") and R.random() < 0.5: cam = "cam1"; args += ["--camera", cam]
        args += ["--calib", os.path.join(FIX, calib)]
        if R.random() < 0.3: fov = R.choice([120, 160, 180, 200]); args += ["--fov", str(fov)]
        lensf, ppx, ppy, pinhole = read_calib(calib, cam, SW, SH, fov)
        lenses = [lensf]; Rr = min(ppx, ppy, SW - ppx, SH - ppy)
    else:
        lens = R.choice(["equidistant", "equisolid", "stereographic", "orthographic"])
        fmax = {"orthographic": 180, "stereographic": 300}.get(lens, 300)
        fov = R.choice([90, 150, 180, 190, 200, 220, 270, fmax, round(R.uniform(40, fmax), 2)])
        fov = min(fov, fmax)
        if dual:
            fov = R.choice([190, 200, 185, 210]) if lens != "orthographic" else 180
            SW, SH = R.choice([(256, 128), (200, 100), (300, 140)])
            cs = [(SW / 4 + R.uniform(-3, 3), SH / 2 + R.uniform(-3, 3), SH / 2 + R.uniform(-4, 2)),
                  (3 * SW / 4 + R.uniform(-3, 3), SH / 2 + R.uniform(-3, 3), SH / 2 + R.uniform(-4, 2))]
            cs = [tuple(round(v, 2) for v in c_) for c_ in cs]
            args += ["--dual", "--circles", ":".join(",".join(str(v) for v in c_) for c_ in cs)]
            lenses = [ideal(lens, *c_, fov) for c_ in cs]; Rr = cs[0][2]
        else:
            SW, SH = R.choice([(160, 120), (200, 200), (123, 97)])
            cx, cy = round(SW / 2 + R.uniform(-10, 10), 2), round(SH / 2 + R.uniform(-10, 10), 2)
            Rr = round(R.uniform(0.3, 0.7) * min(SW, SH), 2)
            args += ["--circle", f"{cx},{cy},{Rr}"]
            lenses = [ideal(lens, cx, cy, Rr, fov)]
        args += ["--lens", lens, "--fov", str(fov)]
    alpha = min(2 * math.degrees(lenses[0](np.array([[0, 0, 1.0]]))[3]), 360) if not dual else fov
    proj = R.choice(["latlong", "latlong", "perspective", "cylindrical", "stereographic", "fisheye"])
    args += ["--projection", proj]
    hfov = {"latlong": min(alpha, 360) if not dual else 360, "cylindrical": min(alpha, 360) if not dual else 360,
            "perspective": 90, "stereographic": 180, "fisheye": 180}[proj]
    vfov = 180; vfov_given = False
    if R.random() < 0.5:
        hfov = {"perspective": R.uniform(30, 170), "stereographic": R.uniform(30, 300), "fisheye": R.uniform(30, 360),
                "latlong": R.uniform(30, 360), "cylindrical": R.uniform(30, 300)}[proj]
        hfov = round(hfov, 3); args += ["--hfov", str(hfov)]
    if proj in ("latlong", "cylindrical") and R.random() < 0.4:
        vfov = round(R.uniform(20, 180 if proj == "latlong" else 150), 3); vfov_given = True; args += ["--vfov", str(vfov)]
    rot = [0, 0, 0]
    for i, n in enumerate(["--yaw", "--pitch", "--roll"]):
        if R.random() < 0.4: rot[i] = round(R.uniform(-180, 180), 3); args += [n, str(rot[i])]
    back = [0, 0, 0]
    if dual and R.random() < 0.5:
        back = [round(R.uniform(-5, 5), 3) for _ in range(3)]; args += ["--back-rotation", ",".join(map(str, back))]
    # §13: a perspective view without --hfov of a lens with a camera matrix keeps it and the
    # picture's size; --size scales the matrix with the output.
    keeps = proj == "perspective" and "--hfov" not in args and calib is not None and pinhole is not None
    intrinsics = None
    if R.random() < 0.6 or proj == "cylindrical" and not vfov_given:
        OW, OH = R.choice([(96, 64), (64, 64), (77, 51), (128, 64)]); args += ["--size", f"{OW}x{OH}"]
    elif keeps:
        OW, OH = SW, SH
    else:
        if proj in ("latlong", "cylindrical"):
            if dual and not ("--hfov" in args or vfov_given):
                OH = math.floor(2 * Rr + .5); OW = 2 * OH
            else:
                OH = math.floor(2 * Rr * vfov / 180 + .5); OW = math.floor(OH * hfov / vfov + .5)
        else:
            OW = OH = math.floor(2 * Rr + .5)
    if keeps:
        fx, fy, skew, cx, cy = pinhole; ax, ay = OW / SW, OH / SH
        intrinsics = (fx * ax, fy * ay, skew * ax, cx * ax, cy * ay)
    return args, dict(dual=dual, lenses=lenses, proj=proj, hfov=hfov, vfov=vfov, vfov_given=vfov_given,
                      rot=rot, back=back, SW=SW, SH=SH, OW=OW, OH=OH, fov=fov, intrinsics=intrinsics)

def reference(c):
    d, ok = view_dirs(c["proj"], c["OW"], c["OH"], c["hfov"], c["vfov"], c["vfov_given"], c["intrinsics"])
    M = Ry(rad(c["rot"][0])) @ Rx(rad(c["rot"][1])) @ Rz(rad(c["rot"][2]))
    d = d.reshape(-1, 3) @ M.T
    SW, SH = c["SW"], c["SH"]
    if not c["dual"]:
        x, y, th, tm = c["lenses"][0](d)
        has = (th <= tm) & (x >= 0) & (x <= SW) & (y >= 0) & (y <= SH)
        edge = (np.abs(th - tm) < 1e-4) | (np.minimum.reduce([np.abs(x), np.abs(x - SW), np.abs(y), np.abs(y - SH)]) < 2e-3)
        return x, y, has & ok.ravel(), edge, None
    Bm = Ry(rad(c["back"][0])) @ Rx(rad(c["back"][1])) @ Rz(rad(c["back"][2]))
    db = np.stack([-d[:, 0], d[:, 1], -d[:, 2]], -1) @ Bm  # R^T applied (row vectors)
    xf, yf, tf, tm = c["lenses"][0](d); xb, yb, tb, _ = c["lenses"][1](db)
    vf = (tf <= tm) & (xf >= 0) & (xf <= SW / 2) & (yf >= 0) & (yf <= SH)
    vb = (tb <= tm) & (xb >= SW / 2) & (xb <= SW) & (yb >= 0) & (yb <= SH)
    front = vf & (~vb | (tf <= tb))  # the lens that sees it, nearer its own axis where both do
    x = np.where(front, xf, xb); y = np.where(front, yf, yb)
    has = vf | vb
    def near(x, y, lo, hi): return np.minimum.reduce([np.abs(x - lo), np.abs(x - hi), np.abs(y), np.abs(y - SH)]) < 2e-3
    edge = (np.abs(tf - tm) < 1e-4) | (np.abs(tb - tm) < 1e-4) | near(xf, yf, 0, SW / 2) | near(xb, yb, SW / 2, SW)
    # On the seam (the two angles within 1e-5 rad) either lens is the right source, seen by both
    # or within 1e-4 rad of a lens's limit (a 180° pair meets exactly there, where f64 may put
    # a direction just past one limit and f32 just inside it).
    at_limit_f = np.abs(tf - tm) < 1e-4; at_limit_b = np.abs(tb - tm) < 1e-4
    tie = (np.abs(tf - tb) < 1e-5) & (vf | at_limit_f) & (vb | at_limit_b)
    return x, y, has & ok.ravel(), edge, (tie, xf, yf, xb, yb)

worst = 0; flagged = 0; ran = 0
kernels = {k: (0, 1.0) for k in ["nearest", "bilinear", "bicubic", "lanczos3"]}
for i in range(count):
    args, c = case()
    out = os.path.join(D, "m.tif")
    r = subprocess.run([B, "map", "-o", out, "--source-size", f"{c['SW']}x{c['SH']}"] + args, capture_output=True, text=True)
    if r.returncode != 0:
        print(f"case {i}: exit {r.returncode}: {r.stderr.strip()}  {' '.join(args)}  <-- CHECK"); continue
    m = cv2.imread(out, cv2.IMREAD_UNCHANGED)[:, :, ::-1].astype(np.float64)
    if m.shape[:2] != (c["OH"], c["OW"]):
        print(f"case {i}: SIZE {m.shape[:2]} expected {(c['OH'], c['OW'])}  {' '.join(args)}  <-- CHECK"); continue
    gx = (m[:, :, 0] * c["SW"]).ravel(); gy = ((1 - m[:, :, 1]) * c["SH"]).ravel(); gh = m[:, :, 2].ravel() > 0.5
    x, y, has, edge, seam = reference(c)
    both = has & gh
    e = np.hypot(gx - x, gy - y)
    if seam is not None:
        tie, xf, yf, xb, yb = seam
        e = np.where(tie, np.minimum(np.hypot(gx - xf, gy - yf), np.hypot(gx - xb, gy - yb)), e)
    err = np.max(e[both]) if both.any() else 0
    mism = (has != gh) & ~edge
    if os.environ.get("DBG") and (mism.sum() or err > 0.02):
        idx = np.nonzero(mism | (both & (e > 0.02)))[0][:8]
        for j in idx:
            print(f"   px ({j % c['OW']}, {j // c['OW']}) ref has {has[j]} ({x[j]:.4f}, {y[j]:.4f}) defish has {gh[j]} ({gx[j]:.4f}, {gy[j]:.4f})")
    flag = "" if err < 0.02 and mism.sum() == 0 else "  <-- CHECK"
    if not c["dual"] and i % 2 == 0:
        # The same case through `correct` with a kernel, against the kernel sampled at our positions.
        interp = ["nearest", "bilinear", "bicubic", "lanczos3"][(i // 2) % 4]
        pic = picture(c["SW"], c["SH"]); src, outp = os.path.join(D, "s.png"), os.path.join(D, "o.png")
        cv2.imwrite(src, pic[:, :, ::-1])
        r = subprocess.run([B, "correct", src, "-o", outp, "--interp", interp] + args, capture_output=True, text=True)
        got = cv2.imread(outp)[:, :, ::-1].reshape(-1, 3).astype(int) if r.returncode == 0 else None
        if got is None or got.shape[0] != has.size:
            print(f"case {i}: correct failed: {r.stderr.strip()}  <-- CHECK"); flagged += 1; continue
        want = sample(pic, x, y, has, interp).astype(int)
        # Away from the edges of the mask and, for nearest, from pixel boundaries (f32 may fall either side).
        keep = ~edge & (has == gh)
        if interp == "nearest":
            keep &= (np.abs(x - np.round(x)) > 2e-3) & (np.abs(y - np.round(y)) > 2e-3)
        dv = np.abs(got - want)[keep]
        off1 = (dv > 1).any(1).mean() if dv.size else 0; worst_level = dv.max() if dv.size else 0
        same = (dv == 0).all(1).mean() if dv.size else 1
        # Bars a little under what is measured: 8-bit bilinear's fixed-point weights (1/256 px
        # across) give 97.5-98.3 % identical, bicubic and Lanczos-3 99.9 %; a bicubic of a = -0.6
        # instead of -0.5 gives 78 % and 96 %.
        kernels[interp] = (max(kernels[interp][0], int(worst_level)), min(kernels[interp][1], round(same, 4)))
        level_flag = worst_level > (0 if interp == "nearest" else 1) or same < {"nearest": 1, "bilinear": 0.95}.get(interp, 0.99)
        print(f"case {i}, correct --interp {interp}: {same * 100:.2f} % identical, "
              f"{off1 * 100:.3f} % more than 1 level off, worst {worst_level}" + ("  <-- CHECK" if level_flag else ""))
        if level_flag: flag = "  <-- CHECK"
    worst = max(worst, err); flagged += bool(flag); ran += 1
    if os.environ.get("DBG"): print("   source", c["SW"], c["SH"], "out", c["OW"], c["OH"])
    print(f"case {i}: err {err:.2e} px, mask differs {mism.sum()} of {has.size} (source {has.sum()}){flag}  {' '.join(args)}", flush=True)
print("correct, by kernel (worst level apart, least share identical):", kernels)
print(f"{ran} maps of {count} cases compared, {flagged} flagged; worst position {worst:.2e} px")
sys.exit(1 if flagged or ran < count else 0)

