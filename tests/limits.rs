//! What does not fit, and what cannot be: a standard error that cannot be written (the work
//! and its exit status stand), metadata larger than its container (left out with a warning,
//! and every output decodes cleanly with the reference decoders), samples beyond their format's
//! depth (clamped on reading), calibrations that image nothing (refused, naming the field),
//! inputs defish cannot read (refused, naming the file and the cause), and a dual frame whose
//! back lens is black (no exposure to match).

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use defish::model::Circle;
use defish::synth;
use image::{DynamicImage, ImageEncoder};

use common::{bin, defish, p};

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit status 1 with one `error:` line that names every needle.
fn refused(name: &str, o: &Output, needles: &[&str]) {
    let e = err(o);
    assert_eq!(o.status.code(), Some(1), "{name}: {e}");
    assert!(e.starts_with("error:") && e.lines().count() == 1, "{name}: one error line: {e}");
    for n in needles {
        assert!(e.contains(n), "{name}: should name '{n}': {e}");
    }
}

/// A small fisheye picture, written as `name` in `dir`.
fn picture(dir: &Path, name: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    DynamicImage::from(synth::fisheye(160, 120, &Circle::new(80.0, 60.0, 55.0), 180.0)).save(&path).unwrap();
    path
}

/// The reference decoder of `path`'s format (libjpeg's djpeg, pngcheck, libtiff's tiffinfo)
/// reads it without a warning or an error. Missing tools skip locally and fail in CI.
fn decodes_cleanly(path: &Path) -> bool {
    let ext = path.extension().unwrap().to_str().unwrap();
    let (tool, args): (&str, Vec<&str>) = match ext {
        "jpg" => ("djpeg", vec!["-outfile", "/dev/null", p(path)]),
        "png" => ("pngcheck", vec!["-q", p(path)]),
        "tif" => ("tiffinfo", vec!["-D", p(path)]),
        _ => panic!("{ext}"),
    };
    let Ok(o) = Command::new(tool).args(&args).stdout(Stdio::null()).output() else {
        assert!(std::env::var_os("CI").is_none(), "{tool} is missing in CI");
        eprintln!("skipped the {tool} check: {tool} is not on PATH");
        return true;
    };
    let e = err(&o);
    let clean = o.status.success() && (ext != "jpg" || e.is_empty()) && (ext != "tif" || !e.to_lowercase().contains("error"));
    if !clean {
        eprintln!("{tool} {}: {e}", path.display());
    }
    clean
}

/// Standard error on a full device (`2>/dev/full`) or on a pipe whose reader went away (`2>&1
/// | head -1`): `correct -v` and `stream -v` finish their work with the same bytes and exit 0,
/// and an ordinary error exits 1. Before, printing panicked (exit 101, the correction lost).
#[cfg(unix)]
#[test]
fn a_failed_stderr_decides_nothing() {
    use std::os::fd::{FromRawFd, OwnedFd};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = picture(d, "in.png");
    let full = || Stdio::from(std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full"));
    let closed_pipe = || {
        let mut fds = [0; 2];
        // SAFETY: pipe writes two new descriptors into the array; each is owned once below.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        drop(unsafe { OwnedFd::from_raw_fd(fds[0]) });
        Stdio::from(unsafe { OwnedFd::from_raw_fd(fds[1]) })
    };
    let plain = d.join("plain.png");
    assert!(defish(&["correct", p(&input), "-o", p(&plain), "--circle", "80,60,55"]).status.success());
    let frame = image::open(&input).unwrap().to_rgb8().into_raw();
    let stream_args = ["-v", "stream", "--size", "160x120", "--pix-fmt", "rgb24", "--circle", "80,60,55"];
    let streamed = common::run(&bin(), &stream_args, &frame.repeat(3));
    assert!(streamed.status.success());
    for (how, stderr) in [("/dev/full", &full as &dyn Fn() -> Stdio), ("a closed pipe", &closed_pipe)] {
        let out = d.join("out.png");
        let o = Command::new(bin())
            .args(["-v", "correct", p(&input), "-o", p(&out), "--circle", "80,60,55"])
            .stderr(stderr())
            .status()
            .unwrap();
        assert_eq!(o.code(), Some(0), "correct -v with stderr on {how}");
        assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&plain).unwrap(), "{how}: the output");
        std::fs::remove_file(&out).unwrap();
        let o = Command::new(bin()).args(["correct", p(&d.join("missing.png")), "-o", p(&out)]).stderr(stderr()).status().unwrap();
        assert_eq!(o.code(), Some(1), "an error with stderr on {how}");
        let mut child = Command::new(bin()).args(stream_args).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(stderr()).spawn().unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let data = frame.repeat(3);
        let feeder = std::thread::spawn(move || std::io::Write::write_all(&mut stdin, &data));
        let o = child.wait_with_output().unwrap();
        feeder.join().unwrap().unwrap();
        assert_eq!(o.status.code(), Some(0), "stream -v with stderr on {how}");
        assert!(o.stdout == streamed.stdout, "{how}: the stream's frames");
    }
}

/// An EXIF block of the given size (a TIFF structure whose IFD0 holds an ImageDescription of
/// `text` bytes and an orientation of `orientation`).
fn exif(text: usize, orientation: u16) -> Vec<u8> {
    let mut b = b"II*\0".to_vec();
    b.extend(8u32.to_le_bytes());
    b.extend(2u16.to_le_bytes());
    let data_at = 8 + 2 + 2 * 12 + 4;
    // ImageDescription, ASCII, text + NUL bytes at data_at.
    b.extend(0x010Eu16.to_le_bytes());
    b.extend(2u16.to_le_bytes());
    b.extend((text as u32 + 1).to_le_bytes());
    b.extend((data_at as u32).to_le_bytes());
    // Orientation, SHORT, 1 value.
    b.extend(0x0112u16.to_le_bytes());
    b.extend(3u16.to_le_bytes());
    b.extend(1u32.to_le_bytes());
    b.extend(orientation.to_le_bytes());
    b.extend([0, 0]);
    b.extend(0u32.to_le_bytes());
    b.extend(std::iter::repeat_n(b'a', text));
    b.push(0);
    b
}

/// `img` encoded as `format` with `icc` and `exif`.
fn encoded(img: &DynamicImage, format: image::ImageFormat, icc: Option<Vec<u8>>, exif: Option<Vec<u8>>) -> Vec<u8> {
    let mut out = Vec::new();
    let rgb = img.to_rgb8();
    let (w, h) = rgb.dimensions();
    macro_rules! with {
        ($e:expr) => {{
            let mut e = $e;
            if let Some(i) = icc {
                e.set_icc_profile(i).unwrap();
            }
            if let Some(x) = exif {
                e.set_exif_metadata(x).unwrap();
            }
            e.write_image(rgb.as_raw(), w, h, image::ExtendedColorType::Rgb8).unwrap();
        }};
    }
    match format {
        image::ImageFormat::Png => with!(image::codecs::png::PngEncoder::new(&mut out)),
        image::ImageFormat::Jpeg => with!(image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90)),
        _ => unreachable!(),
    }
    out
}

/// A classic little-endian TIFF's ICC profile (tag 34675), read by hand: the image crate's
/// decoder drops one over 1 MiB.
fn tiff_icc(b: &[u8]) -> Option<Vec<u8>> {
    let u16_at = |at: usize| u16::from_le_bytes([b[at], b[at + 1]]);
    let u32_at = |at: usize| u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]) as usize;
    assert_eq!(&b[..4], b"II*\0");
    let ifd = u32_at(4);
    (0..usize::from(u16_at(ifd))).map(|i| ifd + 2 + 12 * i).find(|&at| u16_at(at) == 34675).map(|at| b[u32_at(at + 8)..u32_at(at + 8) + u32_at(at + 4)].to_vec())
}

fn read_metadata(path: &Path) -> (Option<Vec<u8>>, Option<Vec<u8>>) {
    use image::ImageDecoder;
    if path.extension().is_some_and(|e| e == "tif") {
        return (tiff_icc(&std::fs::read(path).unwrap()), None);
    }
    let mut d = image::ImageReader::open(path).unwrap().with_guessed_format().unwrap().into_decoder().unwrap();
    (d.icc_profile().unwrap(), d.exif_metadata().unwrap())
}

/// A JPEG segment's ICC chunks joined, as a reader that takes all 255 does (the image crate's
/// JPEG decoder drops a profile of 255 chunks).
fn jpeg_icc_chunks(b: &[u8]) -> (usize, Vec<u8>) {
    let mut i = 2;
    let (mut n, mut icc) = (0, Vec::new());
    while b[i] == 0xFF && b[i + 1] != 0xDA {
        let len = usize::from(u16::from_be_bytes([b[i + 2], b[i + 3]]));
        let data = &b[i + 4..i + 2 + len];
        if b[i + 1] == 0xE2 && data.starts_with(b"ICC_PROFILE\0") {
            n += 1;
            icc.extend_from_slice(&data[14..]);
        }
        i += 2 + len;
    }
    (n, icc)
}

/// Metadata larger than its container: a 70 kB EXIF block (over a JPEG APP1 segment's 65527
/// bytes) written as JPEG is left out with a warning naming it (before, its length wrapped and
/// the rest landed in the marker stream: "Corrupt JPEG data: 65536 extraneous bytes"), and kept
/// in a PNG; an ICC profile of 255 chunks, the largest a JPEG holds, is kept whole (before, it
/// was dropped). An invalid EXIF orientation (0, 9, 255) is written as 1. Every output decodes
/// cleanly with the reference decoders.
#[test]
fn metadata_fits_its_container() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let img = DynamicImage::from(synth::fisheye(160, 120, &Circle::new(80.0, 60.0, 55.0), 180.0));
    let chain = ["--circle", "80,60,55"];
    let run = |input: &Path, out: &Path| {
        let mut args = vec!["correct", p(input), "-o", p(out)];
        args.extend(chain);
        defish(&args)
    };

    let big = exif(70_000, 1);
    let input = d.join("big-exif.png");
    std::fs::write(&input, encoded(&img, image::ImageFormat::Png, None, Some(big.clone()))).unwrap();
    let jpg = d.join("big-exif.jpg");
    let o = run(&input, &jpg);
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).starts_with("warning:") && err(&o).contains("EXIF block is 70039 bytes"), "{}", err(&o));
    assert!(decodes_cleanly(&jpg), "the JPEG with the EXIF left out");
    assert_eq!(read_metadata(&jpg).1, None, "the EXIF is left out of the JPEG");
    let png = d.join("big-exif-out.png");
    let o = run(&input, &png);
    assert!(o.status.success() && o.stderr.is_empty(), "{}", err(&o));
    assert!(decodes_cleanly(&png));
    assert_eq!(read_metadata(&png).1.as_deref(), Some(&big[..]), "a PNG keeps the large EXIF");

    // The largest ICC profile a JPEG holds: 255 chunks of 65519 bytes.
    let mut icc: Vec<u8> = (0..255 * 65519u32).map(|i| (i % 251) as u8).collect();
    let len = icc.len() as u32;
    icc[..4].copy_from_slice(&len.to_be_bytes());
    let input = d.join("big-icc.jpg");
    std::fs::write(&input, encoded(&img, image::ImageFormat::Jpeg, Some(icc.clone()), None)).unwrap();
    assert_eq!(jpeg_icc_chunks(&std::fs::read(&input).unwrap()).0, 255);
    for name in ["big-icc-out.jpg", "big-icc-out.png", "big-icc-out.tif"] {
        let out = d.join(name);
        let o = run(&input, &out);
        assert!(o.status.success() && o.stderr.is_empty(), "{name}: {}", err(&o));
        assert!(decodes_cleanly(&out), "{name}");
        let kept = if name.ends_with("jpg") {
            let (n, joined) = jpeg_icc_chunks(&std::fs::read(&out).unwrap());
            assert_eq!(n, 255, "{name}: chunks");
            Some(joined)
        } else {
            read_metadata(&out).0
        };
        assert!(kept.as_deref() == Some(&icc[..]), "{name}: the ICC profile is not kept whole");
    }
    // Read back from the TIFF (whose decoder drops a profile over 1 MiB) into a PNG.
    let png = d.join("from-tif.png");
    let o = run(&d.join("big-icc-out.tif"), &png);
    assert!(o.status.success(), "{}", err(&o));
    assert!(read_metadata(&png).0.as_deref() == Some(&icc[..]), "a TIFF's large ICC profile is not kept");

    for v in [0u16, 9, 255] {
        let input = d.join(format!("orientation-{v}.jpg"));
        std::fs::write(&input, encoded(&img, image::ImageFormat::Jpeg, None, Some(exif(4, v)))).unwrap();
        let out = d.join(format!("orientation-{v}-out.jpg"));
        let o = run(&input, &out);
        assert!(o.status.success(), "{}", err(&o));
        assert!(decodes_cleanly(&out));
        let kept = read_metadata(&out).1.expect("EXIF kept");
        assert_eq!(kept, exif(4, 1), "orientation {v} is written as 1, the rest as it was");
    }
}

/// 10-bit samples whose 16-bit words exceed 1023 (YUV4MPEG2 `C420p10`, raw `yuv420p10le`) are
/// clamped to 1023 on reading: the output is the output of the clamped input, every sample
/// within 10 bits, with every kernel. Before, samples up to 65535 came out.
#[test]
fn deep_samples_are_clamped_to_their_depth() {
    let (w, h) = (64usize, 48usize);
    let mut rng = common::rng("deep_samples_are_clamped_to_their_depth");
    let n = w * h + 2 * (w / 2) * (h / 2);
    let words: Vec<u16> = (0..n).map(|_| rand::Rng::random_range(&mut rng, 0..=u16::MAX)).collect();
    let clamped: Vec<u16> = words.iter().map(|&v| v.min(1023)).collect();
    let bytes = |v: &[u16]| v.iter().flat_map(|s| s.to_le_bytes()).collect::<Vec<u8>>();
    let head = b"YUV4MPEG2 W64 H48 F25:1 Ip A1:1 C420p10\n";
    let y4m = |v: &[u16]| [&head[..], b"FRAME\n", &bytes(v)].concat();
    for interp in ["nearest", "bilinear", "bicubic", "lanczos3"] {
        let run = |args: &[&str], input: &[u8]| {
            let mut a = vec!["stream", "--circle", "32,24,23", "--interp", interp];
            a.extend(args);
            let o = common::run(&bin(), &a, input);
            assert!(o.status.success(), "{}", err(&o));
            o.stdout
        };
        let samples = |b: &[u8]| b.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect::<Vec<_>>();
        let frame = |out: Vec<u8>| out[out.windows(6).position(|x| x == b"FRAME\n").unwrap() + 6..].to_vec();
        let wild = frame(run(&["--format", "y4m"], &y4m(&words)));
        assert_eq!(wild, frame(run(&["--format", "y4m"], &y4m(&clamped))), "{interp}: y4m against its clamped input");
        assert!(samples(&wild).iter().all(|&v| v <= 1023), "{interp}: a y4m sample beyond 10 bits");
        let raw = ["--size", "64x48", "--pix-fmt", "yuv420p10le"];
        let wild = run(&raw, &bytes(&words));
        assert_eq!(wild, run(&raw, &bytes(&clamped)), "{interp}: raw against its clamped input");
        assert!(samples(&wild).iter().all(|&v| v <= 1023), "{interp}: a raw sample beyond 10 bits");
    }
}

/// An OCamCalib `calib_results.txt` with the given polynomials and centre (row, column), for a
/// 480 x 640 picture.
fn ocam_txt(ss: &str, invpol: &str, centre: (f64, f64)) -> String {
    format!(
        "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world\n\n{ss}\n\n\
#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam\n\n{invpol}\n\n\
#center: \"row\" and \"column\", starting from 0 (C convention)\n\n{} {}\n\n#affine parameters \"c\", \"d\", \"e\"\n\n1 0 0\n\n#image size: \"height\" and \"width\"\n\n480 640\n",
        centre.0, centre.1
    )
}

/// An OpenCV fisheye calibration of a 640 x 480 picture, equidistant (f 200 px), centred at
/// `(cx, cy)`.
fn opencv_yaml(cx: f64, cy: f64) -> String {
    format!(
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 200., 0., {cx}, 0., 200., {cy}, 0., 0., 1. ]\n\
distortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ 0., 0., 0., 0. ]\n"
    )
}

/// Calibrations that image nothing are refused, naming the field: OCamCalib polynomials of
/// zeros (text and YAML), a principal point a million pixels away, a Kannala-Brandt lens whose
/// radius stops growing at once. One whose principal point lies just outside the picture works
/// (its output is of a usable size) and says so. Before, each gave exit 0 and a black picture
/// of 1 x 299 or 4 x 2 pixels.
#[test]
fn degenerate_calibrations_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("in.png");
    DynamicImage::from(synth::fisheye(640, 480, &Circle::new(320.0, 240.0, 235.0), 180.0)).save(&input).unwrap();
    let out = d.join("out.png");
    let good_ss = "3 -200 0 0.0012";
    let good_inv = "4 250 160 -10 5";
    let yaml_zero = "image:\n  width: 640\n  height: 480\nparameter:\n  c: 1\n  d: 0\n  e: 0\n  cx: 320\n  cy: 240\n  coefficients:\n    projection: [0, 0, 0, 0]\n    unprojection: [0, 0, 0]\n";
    let cases = [
        ("zero ss", "ocam.txt", ocam_txt("3 0 0 0", good_inv, (240.0, 320.0)), vec!["'ss'", "all zeros"]),
        ("zero invpol", "ocam.txt", ocam_txt(good_ss, "4 0 0 0 0", (240.0, 320.0)), vec!["'invpol'", "all zeros"]),
        ("zero YAML", "ocam.yml", yaml_zero.to_owned(), vec!["coefficients.unprojection", "all zeros"]),
        ("far centre", "ocam.txt", ocam_txt(good_ss, good_inv, (1e6, -1e6)), vec!["principal point", "xc, yc", "no direction inside the 640x480 picture"]),
        ("far pp", "cv.yml", opencv_yaml(1e6, -1e6), vec!["principal point", "cx, cy", "no direction inside the 640x480 picture"]),
        ("folding k", "cv.yml", opencv_yaml(320.0, 240.0).replace("[ 0., 0., 0., 0. ]", "[ -10000., 0., 0., 0. ]"), vec!["k1..k4", "images no field of view"]),
    ];
    for (name, file, text, needles) in cases {
        let calib = d.join(file);
        std::fs::write(&calib, text).unwrap();
        let o = defish(&["correct", p(&input), "-o", p(&out), "--calib", p(&calib)]);
        let mut needles = needles;
        needles.push(p(&calib));
        refused(name, &o, &needles);
        assert!(!out.exists(), "{name}: an output was written");
    }
    let calib = d.join("near.yml");
    std::fs::write(&calib, opencv_yaml(700.0, 240.0)).unwrap();
    let o = defish(&["correct", p(&input), "-o", p(&out), "--calib", p(&calib)]);
    let e = err(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.starts_with("warning:") && e.contains("principal point (cx, cy) at (700.5, 240.5) lies outside the 640x480 picture"), "{e}");
    let (w, h) = image::image_dimensions(&out).unwrap();
    // The default latlong of R = half the shorter side: 480 high, 960 wide.
    assert_eq!((w, h), (960, 480));
}

/// Inputs defish cannot read are refused naming the file and the real cause: a YCbCr TIFF (its
/// colour space, not "24 bits a pixel"), an OpenEXR picture given to `correct` (float samples;
/// before, "Rgb32F images are not supported" without the file).
#[test]
fn unreadable_inputs_name_their_cause() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out.png");
    // An uncompressed 8-bit YCbCr TIFF (PhotometricInterpretation 6), 1:1 subsampling.
    let (w, h) = (16u16, 8u16);
    let entries: [(u16, u16, u32, u32); 11] = [
        (256, 3, 1, u32::from(w)),
        (257, 3, 1, u32::from(h)),
        (258, 3, 3, 8 + 2 + 11 * 12 + 4),
        (259, 3, 1, 1),
        (262, 3, 1, 6),
        (273, 4, 1, 8 + 2 + 11 * 12 + 4 + 6),
        (277, 3, 1, 3),
        (278, 3, 1, u32::from(h)),
        (279, 4, 1, u32::from(w) * u32::from(h) * 3),
        (284, 3, 1, 1),
        (530, 3, 2, 1 | 1 << 16),
    ];
    let mut tif = b"II*\0".to_vec();
    tif.extend(8u32.to_le_bytes());
    tif.extend(11u16.to_le_bytes());
    for (tag, kind, count, value) in entries {
        tif.extend(tag.to_le_bytes());
        tif.extend(kind.to_le_bytes());
        tif.extend(count.to_le_bytes());
        tif.extend(value.to_le_bytes());
    }
    tif.extend(0u32.to_le_bytes());
    tif.extend([8, 0, 8, 0, 8, 0]);
    tif.extend(std::iter::repeat_n(128u8, usize::from(w) * usize::from(h) * 3));
    let ycbcr = d.join("ycbcr.tif");
    std::fs::write(&ycbcr, tif).unwrap();
    let o = defish(&["correct", p(&ycbcr), "-o", p(&out), "--circle", "8,4,4"]);
    refused("YCbCr TIFF", &o, &[p(&ycbcr), "YCbCr"]);
    assert!(!err(&o).contains("bits a pixel"), "{}", err(&o));

    let exr = d.join("float.exr");
    DynamicImage::ImageRgb32F(image::Rgb32FImage::from_pixel(32, 32, image::Rgb([0.5, 0.25, 0.125]))).save(&exr).unwrap();
    for args in [vec!["correct", p(&exr), "-o", p(&out), "--circle", "16,16,15"], vec!["correct", p(&exr), "-o", p(&out)]] {
        refused("EXR", &defish(&args), &[p(&exr), "32-bit float"]);
    }
    assert!(!out.exists());
}
