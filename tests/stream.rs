//! `defish stream` through pipes: real ffmpeg on both sides, raw and YUV4MPEG2, against the f64
//! reference and against `defish correct`; faults; flat memory over a long stream.

mod common;

use std::io::{Read, Write};
use std::path::Path;
use std::process::{Command, Output, Stdio};

use common::{ffmpeg, psnr, run};
use defish::model::{Circle, Mapping};
use defish::raster::View;
use defish::reference::Plane;
use defish::{reference, synth, Interp};
use glam::DVec2;

const BIN: &str = env!("CARGO_BIN_EXE_defish");

fn ok(o: Output, what: &str) -> Vec<u8> {
    assert!(o.status.success(), "{what}: {}", String::from_utf8_lossy(&o.stderr));
    o.stdout
}

const W: u32 = 320;
const H: u32 = 240;
const CIRCLE: &str = "161.5,119.25,112.5";
const FRAMES: usize = 8;

fn circle() -> Circle {
    Circle::new(161.5, 119.25, 112.5)
}

/// A fisheye clip made by ffmpeg from a synthetic picture, its hue turning frame by frame, in
/// the given ffmpeg output format.
fn clip(ff: &str, dir: &Path, args: &[&str]) -> Vec<u8> {
    let png = dir.join("fish.png");
    synth::fisheye(W, H, &circle(), 190.0).save(&png).unwrap();
    let mut a = vec!["-v", "error", "-loop", "1", "-i", png.to_str().unwrap(), "-frames:v", "8", "-vf", "hue=h=t*90"];
    a.extend_from_slice(args);
    a.push("-");
    ok(run(ff, &a, b""), "ffmpeg making the clip")
}

/// Interior PSNR of an 8-bit plane against the reference.
fn plane_psnr(got: &[u8], want: &[u8], m: &Mapping, out: (u32, u32), scale: DVec2, offset: DVec2, ch: usize) -> f64 {
    let mut mask = Vec::new();
    for row in 0..out.1 {
        for col in 0..out.0 {
            let frame = (DVec2::new(f64::from(col), f64::from(row)) + 0.5) * scale + offset;
            mask.extend(std::iter::repeat_n(m.rim_distance(frame).unwrap() >= 2.0, ch));
        }
    }
    let a: Vec<f64> = got.iter().map(|&v| f64::from(v)).collect();
    let b: Vec<f64> = want.iter().map(|&v| f64::from(v)).collect();
    psnr(&a, &b, &mask, 255.0)
}

/// Raw rgb24 from ffmpeg through defish and back into ffmpeg: as many frames out as in, a chosen
/// frame within 48 dB of the f64 reference and byte for byte what `defish correct` gives for it.
#[test]
fn raw_rgb24_through_ffmpeg() {
    let Some(ff) = ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let raw = clip(ff, dir.path(), &["-f", "rawvideo", "-pix_fmt", "rgb24"]);
    let frame_in = (W * H * 3) as usize;
    assert_eq!(raw.len(), FRAMES * frame_in);
    let out = ok(run(BIN, &["stream", "--size", "320x240", "--pix-fmt", "rgb24", "--fov", "190", "--circle", CIRCLE], &raw), "defish stream");
    let m = Mapping::new(circle(), 190.0, None).unwrap();
    let (ow, oh) = (m.view.width, m.view.height);
    let frame_out = (ow * oh * 3) as usize;
    assert_eq!(out.len(), FRAMES * frame_out, "frames out");
    // ffmpeg reads the result back: one line of framemd5 a frame.
    let size = format!("{ow}x{oh}");
    let md5 = ok(run(ff, &["-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", &size, "-i", "-", "-f", "framemd5", "-"], &out), "ffmpeg reading back");
    let lines = String::from_utf8(md5).unwrap().lines().filter(|l| !l.starts_with('#')).count();
    assert_eq!(lines, FRAMES, "ffmpeg counts the frames");

    let k = 5;
    let src = &raw[k * frame_in..(k + 1) * frame_in];
    let got = &out[k * frame_out..(k + 1) * frame_out];
    let want = reference::render(View { width: W, height: H, channels: 3, data: src }, &m, Interp::Bilinear);
    let score = plane_psnr(got, &want, &m, (ow, oh), DVec2::ONE, DVec2::ZERO, 3);
    eprintln!("raw rgb24 frame {k}: interior PSNR {score:.1} dB");
    assert!(score >= 68.0, "frame {k}: interior PSNR {score:.1} dB (72.2 measured)");

    let png = dir.path().join("frame.png");
    image::RgbImage::from_raw(W, H, src.to_vec()).unwrap().save(&png).unwrap();
    let still = dir.path().join("still.png");
    ok(run(BIN, &["correct", png.to_str().unwrap(), "-o", still.to_str().unwrap(), "--fov", "190", "--circle", CIRCLE], b""), "defish correct");
    assert!(image::open(&still).unwrap().to_rgb8().as_raw() == got, "stream frame {k} differs from the still");
}

/// YUV4MPEG2 in 4:2:0 (each siting tag), 4:1:1, 4:2:2, 4:4:4 and mono: the header keeps its fields but
/// the size (and says square pixels), every plane of a chosen frame matches the f64 reference
/// of its own geometry, and ffmpeg reads the result back with the same number of frames. The
/// sitings below are ffmpeg's reading of the tags (its yuv4mpeg demuxer: 420jpeg centre,
/// 420mpeg2 left, 420paldv top left, 4:2:2 left; 4:1:1 left, as DV sites it), written here independently of the table in
/// src/stream/format.rs that they check.
#[test]
fn y4m_through_ffmpeg() {
    let Some(ff) = ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let m = Mapping::new(circle(), 190.0, None).unwrap();
    let out_size = (m.view.width, m.view.height);
    for (pix_fmt, tag, sub, offset) in [
        ("yuv420p", "C420jpeg", (2, 2), (0.0, 0.0)),
        ("yuv420p", "C420mpeg2", (2, 2), (-0.5, 0.0)),
        ("yuv420p", "C420paldv", (2, 2), (-0.5, -0.5)),
        ("yuv411p", "C411", (4, 1), (-1.5, 0.0)),
        ("yuv422p", "C422", (2, 1), (-0.5, 0.0)),
        ("yuv444p", "C444", (1, 1), (0.0, 0.0)),
        ("yuva444p", "C444alpha", (1, 1), (0.0, 0.0)),
        ("gray", "Cmono", (1, 1), (0.0, 0.0)),
    ] {
        let mut y4m = clip(ff, dir.path(), &["-pix_fmt", pix_fmt, "-f", "yuv4mpegpipe", "-strict", "-1"]);
        if tag == "C444alpha" {
            // The clip's alpha is opaque everywhere: give it each frame's luma, for detail.
            let n = (W * H) as usize;
            let body = y4m.iter().position(|&b| b == b'\n').unwrap() + 1;
            for f in y4m[body..].chunks_exact_mut(6 + 4 * n) {
                f.copy_within(6..6 + n, 6 + 3 * n);
            }
        }
        // Give the clip the siting tag under test.
        let nl = y4m.iter().position(|&b| b == b'\n').unwrap();
        let head = String::from_utf8(y4m[..nl].to_vec()).unwrap();
        let head: String = head.split(' ').map(|f| if f.starts_with('C') { tag.to_string() } else { f.to_string() }).collect::<Vec<_>>().join(" ");
        let y4m = [head.as_bytes(), &y4m[nl..]].concat();
        let out = ok(run(BIN, &["stream", "--format", "y4m", "--fov", "190", "--circle", CIRCLE], &y4m), "defish stream y4m");
        let onl = out.iter().position(|&b| b == b'\n').unwrap();
        let ohead = String::from_utf8(out[..onl].to_vec()).unwrap();
        let want_head: String = head
            .split(' ')
            .map(|f| match f.as_bytes()[0] {
                b'W' => format!("W{}", out_size.0),
                b'H' => format!("H{}", out_size.1),
                b'A' => "A1:1".into(),
                b'I' => "Ip".into(),
                _ => f.to_string(),
            })
            .collect::<Vec<_>>()
            .join(" ");
        assert_eq!(ohead, want_head, "{tag}: header");

        let planes = |size: (u32, u32)| -> Vec<(u32, u32)> {
            let c = (size.0.div_ceil(sub.0), size.1.div_ceil(sub.1));
            match tag {
                "Cmono" => vec![size],
                "C444alpha" => vec![size, c, c, size],
                _ => vec![size, c, c],
            }
        };
        let split = |data: &[u8], sizes: &[(u32, u32)]| -> Vec<Vec<Vec<u8>>> {
            let frame: usize = sizes.iter().map(|(w, h)| (w * h) as usize).sum();
            let body = &data[data.iter().position(|&b| b == b'\n').unwrap() + 1..];
            body.chunks(frame + 6)
                .map(|f| {
                    assert_eq!(&f[..6], b"FRAME\n");
                    let mut at = 6;
                    sizes.iter().map(|(w, h)| { let p = f[at..at + (w * h) as usize].to_vec(); at += (w * h) as usize; p }).collect()
                })
                .collect()
        };
        let ins = split(&y4m, &planes((W, H)));
        let outs = split(&out, &planes(out_size));
        assert_eq!(outs.len(), FRAMES, "{tag}: frames out");
        let k = 3;
        for (p, ((src, got), (sw, sh))) in ins[k].iter().zip(&outs[k]).zip(planes((W, H))).enumerate() {
            let (scale, off) = if p == 0 { (DVec2::ONE, DVec2::ZERO) } else {
                let s = DVec2::new(f64::from(sub.0), f64::from(sub.1));
                let o = DVec2::new(if sub.0 > 1 { offset.0 } else { 0.0 }, if sub.1 > 1 { offset.1 } else { 0.0 });
                (s, o)
            };
            let pout = planes(out_size)[p];
            // Alpha: transparent where there is no source.
            let fill = [16, 128, 128, 0][p];
            let want = reference::render_plane(View { width: sw, height: sh, channels: 1, data: src }, &m, Interp::Bilinear, Plane::new(pout, scale, off, fill));
            let score = plane_psnr(got, &want, &m, pout, scale, off, 1);
            // Measured 72.1-81.6 dB on every plane; C420mpeg2's chroma sited as 420jpeg's
            // measures 56.6 and 60.3 dB, which this bar catches (48 dB did not).
            eprintln!("{tag} plane {p}: interior PSNR {score:.1} dB");
            assert!(score >= 70.0, "{tag} plane {p}: interior PSNR {score:.1} dB");
        }
        let back = ok(run(ff, &["-v", "error", "-f", "yuv4mpegpipe", "-i", "-", "-f", "framemd5", "-"], &out), "ffmpeg reading y4m back");
        let lines = String::from_utf8(back).unwrap().lines().filter(|l| !l.starts_with('#')).count();
        assert_eq!(lines, FRAMES, "{tag}: ffmpeg counts the frames");
    }
}

/// Input that stops inside the sixth frame: five complete frames out, then an error naming the
/// frame and the bytes, exit 1. The same for YUV4MPEG2.
#[test]
fn truncated_input_keeps_complete_frames() {
    let frame = (64 * 48) as usize;
    let mut raw = Vec::new();
    for k in 0..5 {
        raw.extend(std::iter::repeat_n(40 + k as u8, frame));
    }
    raw.extend(std::iter::repeat_n(7u8, 1000));
    let o = run(BIN, &["stream", "--size", "64x48", "--pix-fmt", "gray", "--circle", "32,24,22", "--out-size", "40x30"], &raw);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(o.stdout.len(), 5 * 40 * 30, "five complete frames");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim(), "error: input ended inside frame 6 (got 1000 of 3072 bytes)");

    let mut y4m = b"YUV4MPEG2 W64 H48 F25:1 Ip C420jpeg\n".to_vec();
    let yframe = frame + 2 * 32 * 24;
    for _ in 0..5 {
        y4m.extend_from_slice(b"FRAME\n");
        y4m.extend(std::iter::repeat_n(90u8, yframe));
    }
    y4m.extend_from_slice(b"FRAME\n");
    y4m.extend(std::iter::repeat_n(90u8, 500));
    let o = run(BIN, &["stream", "--format", "y4m", "--circle", "32,24,22", "--out-size", "40x30"], &y4m);
    assert_eq!(o.status.code(), Some(1));
    let header = b"YUV4MPEG2 W40 H30 F25:1 Ip C420jpeg\n".len();
    assert_eq!(o.stdout.len(), header + 5 * (6 + 40 * 30 + 2 * 20 * 15));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim(), format!("error: input ended inside frame 6 (got 500 of {yframe} bytes)"));

    // Frames larger than the header's (4:4:4 under a C420jpeg header): what follows the first
    // frame's bytes is no FRAME line, whether the input goes on past a line's length or ends
    // before it; named as that (it was "a FRAME line longer than 1024 bytes" and "input ended
    // inside frame 2 (got 0 of ...)"), after the first frame was written.
    for tail in [frame * 3 - yframe, 300] {
        let mut y4m = b"YUV4MPEG2 W64 H48 F25:1 Ip C420jpeg\nFRAME\n".to_vec();
        y4m.extend(std::iter::repeat_n(b'Z', yframe + tail));
        let o = run(BIN, &["stream", "--format", "y4m", "--circle", "32,24,22", "--out-size", "40x30"], &y4m);
        assert_eq!(o.status.code(), Some(1));
        assert_eq!(o.stdout.len(), header + 6 + 40 * 30 + 2 * 20 * 15, "{tail}: the first frame");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("frame 2: '{}' where a FRAME line should be (frames of another size", "Z".repeat(40))), "{tail}: {err}");
    }
}

/// A reader that goes away, a header asking for absurd sizes, a malformed header, and streams
/// with no frames.
#[test]
fn faults_and_empty_streams() {
    // `| head -c 1000`: the output closes after 1000 bytes; defish stops quietly.
    let frame = vec![100u8; 64 * 48 * 3];
    let input: Vec<u8> = frame.iter().copied().cycle().take(frame.len() * 200).collect();
    let mut child = Command::new(BIN)
        .args(["stream", "--size", "64x48", "--pix-fmt", "rgb24", "--circle", "32,24,22"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let feeder = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let mut first = vec![0u8; 1000];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap(); // then dropped: closed
    let o = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && err.is_empty(), "closed output: {:?} {err}", o.status);

    for (name, input, needle) in [
        ("absurd size", &b"YUV4MPEG2 W100000 H100000 F25:1 C420jpeg\nFRAME\n"[..], "100000x100000"),
        ("malformed", &b"YUV4MPEG2 Wabc H48 F25:1\n"[..], "bad yuv4mpeg2"),
        ("not y4m", &b"RIFF....WAVEfmt \n"[..], "yuv4mpeg2"),
        ("unknown colour", &b"YUV4MPEG2 W64 H48 F25:1 Cweird\n"[..], "weird"),
    ] {
        let o = run(BIN, &["stream", "--format", "y4m"], input);
        let err = String::from_utf8_lossy(&o.stderr).to_lowercase();
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.starts_with("error:") && err.contains(needle) && !err.contains("panicked"), "{name}: {err}");
        assert!(o.stdout.is_empty(), "{name}: wrote output");
    }

    // No frames: an empty raw stream, and a y4m stream that is its header alone.
    let o = run(BIN, &["stream", "--size", "64x48", "--pix-fmt", "gray"], b"");
    assert!(o.status.success() && o.stdout.is_empty());
    let o = run(BIN, &["stream", "--format", "y4m", "--circle", "32,24,22"], b"YUV4MPEG2 W64 H48 F30000:1001 Ip A1:1 C422\n");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.stdout, b"YUV4MPEG2 W44 H44 F30000:1001 Ip A1:1 C422\n");
}

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// 10 000 frames: resident memory at the end is within 10 % of what it was after the first 100.
#[test]
fn memory_stays_flat_over_a_long_stream() {
    if !Path::new("/proc/self/status").exists() {
        eprintln!("skipped: no /proc");
        return;
    }
    let (w, h) = (96u32, 64u32);
    let frame = (w * h) as usize;
    let mut child = Command::new(BIN)
        .args(["stream", "--size", "96x64", "--pix-fmt", "gray", "--circle", "48,32,30", "--out-size", "64x64"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut stdin = child.stdin.take().unwrap();
    let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
    let feeder = std::thread::spawn(move || {
        let buf: Vec<u8> = (0..frame).map(|i| (i % 251) as u8).collect();
        for _ in 0..10_000 {
            stdin.write_all(&buf).unwrap();
        }
        // Keep the input open until the last frame has been measured.
        let _ = go_rx.recv();
    });
    let mut out = child.stdout.take().unwrap();
    let mut buf = vec![0u8; 64 * 64];
    let mut early = 0;
    for k in 1..=10_000 {
        out.read_exact(&mut buf).unwrap();
        if k == 100 {
            early = rss_kib(pid);
        }
    }
    let late = rss_kib(pid);
    go_tx.send(()).unwrap();
    feeder.join().unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("resident memory after 100 frames {early} KiB, after 10 000 {late} KiB");
    assert!((late as f64) <= early as f64 * 1.10, "memory grew from {early} to {late} KiB");
}

/// 16-bit raw frames (gray16le, rgb48le) carry 16 bits and equal `defish correct` on the same
/// frame as a 16-bit PNG.
#[test]
fn sixteen_bit_raw_frames_equal_stills() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (96u32, 72u32);
    for (fmt, channels) in [("gray16le", 1usize), ("rgb48le", 3)] {
        let samples: Vec<u16> = (0..(w * h) as usize * channels)
            .map(|k| ((k * 2654435761) % 65536) as u16 | 1)
            .collect();
        let raw: Vec<u8> = samples.iter().flat_map(|v| v.to_le_bytes()).collect();
        let size = format!("{w}x{h}");
        let out = ok(
            run(BIN, &["stream", "--size", &size, "--pix-fmt", fmt, "--circle", "48,36,33", "--out-size", "60x50"], &[raw.clone(), raw].concat()),
            fmt,
        );
        let frame_out = 60 * 50 * channels * 2;
        assert_eq!(out.len(), 2 * frame_out, "{fmt}: two frames");
        let png = dir.path().join(format!("{fmt}.png"));
        let img: image::DynamicImage = if channels == 1 {
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, samples).unwrap().into()
        } else {
            image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(w, h, samples).unwrap().into()
        };
        img.save(&png).unwrap();
        let still = dir.path().join(format!("{fmt}-out.png"));
        ok(run(BIN, &["correct", png.to_str().unwrap(), "-o", still.to_str().unwrap(), "--circle", "48,36,33", "--size", "60x50"], b""), "correct");
        let want: Vec<u8> = match image::open(&still).unwrap() {
            image::DynamicImage::ImageLuma16(b) => b.as_raw().iter().flat_map(|v| v.to_le_bytes()).collect(),
            image::DynamicImage::ImageRgb16(b) => b.as_raw().iter().flat_map(|v| v.to_le_bytes()).collect(),
            other => panic!("{fmt}: still came back as {:?}", other.color()),
        };
        assert!(out[..frame_out] == want[..], "{fmt}: stream frame differs from the still");
        let low = out[..frame_out].chunks_exact(2).filter(|b| b[0] != b[1]).count();
        assert!(low > frame_out / 4, "{fmt}: 16 bits not carried");
    }
}

/// Raw planar YUV (`--pix-fmt yuv420p|yuv422p|yuv444p|yuva444p|nv12`, as `ffmpeg -f rawvideo`
/// reads and writes them) gives the same planes as the y4m path with the tag ffmpeg writes for
/// each (C420jpeg, C422, C444, C444alpha); nv12's interleaved chroma is the 4:2:0 planes'
/// interleaved.
#[test]
fn raw_planar_yuv_equals_the_y4m_path() {
    let (w, h) = (W, H);
    let luma: Vec<u8> = synth::fisheye(w, h, &circle(), 190.0).pixels().map(|p| p[1]).collect();
    let plane = |cw: u32, ch: u32, k: u32| -> Vec<u8> { (0..cw * ch).map(|i| ((i % cw) * 3 + (i / cw) * 5 + k * 40) as u8).collect() };
    for (fmt, tag, sub) in [("yuv420p", "C420jpeg", (2, 2)), ("yuv422p", "C422", (2, 1)), ("yuv444p", "C444", (1, 1)), ("yuva444p", "C444alpha", (1, 1))] {
        let (cw, ch) = (w.div_ceil(sub.0), h.div_ceil(sub.1));
        let mut frame: Vec<u8> = [luma.clone(), plane(cw, ch, 1), plane(cw, ch, 2)].concat();
        if tag == "C444alpha" {
            frame.extend(plane(w, h, 3));
        }
        let raw: Vec<u8> = [frame.clone(), frame.clone()].concat();
        let mut y4m = format!("YUV4MPEG2 W{w} H{h} F25:1 {tag}\n").into_bytes();
        for _ in 0..2 {
            y4m.extend_from_slice(b"FRAME\n");
            y4m.extend_from_slice(&frame);
        }
        let size = format!("{w}x{h}");
        let args = ["--fov", "190", "--circle", CIRCLE, "--projection", "perspective", "--hfov", "120"];
        let from_raw = ok(run(BIN, &[&["stream", "--size", &size, "--pix-fmt", fmt][..], &args].concat(), &raw), "raw");
        let from_y4m = ok(run(BIN, &[&["stream", "--format", "y4m"][..], &args].concat(), &y4m), "y4m");
        let body = &from_y4m[from_y4m.iter().position(|&b| b == b'\n').unwrap() + 1..];
        let out_frame = from_raw.len() / 2;
        assert_eq!(from_raw.len() % 2, 0);
        let mut planes_y4m = Vec::new();
        for f in body.chunks(out_frame + 6) {
            assert_eq!(&f[..6], b"FRAME\n");
            planes_y4m.extend_from_slice(&f[6..]);
        }
        assert!(planes_y4m == from_raw, "{fmt}: raw frames differ from the y4m path's planes");
        if fmt == "yuv420p" {
            // nv12: the same frame with U and V interleaved, in and out.
            let n = (cw * ch) as usize;
            let (y, uv) = frame.split_at(luma.len());
            let inter: Vec<u8> = (0..n).flat_map(|i| [uv[i], uv[n + i]]).collect();
            let nv12: Vec<u8> = [y.to_vec(), inter].concat();
            let out = ok(run(BIN, &[&["stream", "--size", &size, "--pix-fmt", "nv12"][..], &args].concat(), &nv12), "nv12");
            let f = &from_raw[..out_frame];
            // The perspective view's default size: 2R = 225 square.
            let (ly, cn) = (225 * 225, 113 * 113);
            assert_eq!(f.len(), ly + 2 * cn);
            let (oy, ouv) = f.split_at(ly);
            let want: Vec<u8> = [oy.to_vec(), (0..cn).flat_map(|i| [ouv[i], ouv[cn + i]]).collect()].concat();
            assert!(out == want, "nv12 differs from yuv420p interleaved");
        }
    }
}

/// 8-bit 4:4:4 on a CPU adapter goes to the GPU as one plane of (Y, U, V, 0) words, with
/// alpha (Y, U, V, A) (`stream::Y4mPlanes` says so): each frame's planes are byte for byte the
/// planes remapped one by one as 8-bit gray planes, with bilinear and bicubic. The circle is larger than the frame, so that
/// the ends of rows are sampled, and the width no multiple of the packing's sixteen pixels.
#[test]
fn packed_444_equals_planes_one_by_one() {
    use defish::gpu::{PlaneFormat, PlaneSpec, Routing};
    let (w, h) = (W + 3, H);
    let c = Circle::new(163.0, 119.25, 190.0);
    let m = Mapping::new(c, 190.0, None).unwrap();
    let luma: Vec<u8> = synth::fisheye(w, h, &c, 190.0).pixels().map(|p| p[1]).collect();
    let plane = |k: u32| -> Vec<u8> { (0..w * h).map(|i| ((i % w) * (3 + k) + (i / w) * 5 + k * 40) as u8).collect() };
    // With alpha (C444alpha), a fourth plane of other detail, transparent where there is no
    // source.
    let all = [luma, plane(1), plane(2), plane(3).iter().map(|v| v.wrapping_mul(7)).collect()];
    let (ow, oh) = (m.view.width, m.view.height);
    let n = (ow * oh) as usize;
    let cpu = defish::Remapper::new(&defish::Context::new(defish::AdapterPreference::Cpu).unwrap()).unwrap();
    for (tag, count) in [("444", 3), ("444alpha", 4)] {
        let planes = &all[..count];
        let mut y4m = format!("YUV4MPEG2 W{w} H{h} F25:1 C{tag}\n").into_bytes();
        for _ in 0..2 {
            y4m.extend_from_slice(b"FRAME\n");
            y4m.extend_from_slice(&planes.concat());
        }
        // The stream below packs (on a CPU adapter, as it runs): one plane of RGBA words.
        let specs = defish::stream::Y4mPlanes::new(&cpu, tag, (w, h), &m).unwrap().specs;
        assert!(specs.len() == 1 && specs[0].format == PlaneFormat::Rgba8, "C{tag} packed on a CPU adapter: {specs:?}");
        for interp in ["bilinear", "bicubic"] {
            let args = ["stream", "--adapter", "cpu", "--format", "y4m", "--fov", "190", "--circle", "163,119.25,190", "--interp", interp];
            let out = ok(run(BIN, &args, &y4m), "y4m 4:4:4");
            let body = &out[out.iter().position(|&b| b == b'\n').unwrap() + 1..];
            assert_eq!(body.len(), 2 * (6 + count * n), "C{tag} {interp}: two frames of {count} planes");
            let kernel = if interp == "bilinear" { Interp::Bilinear } else { Interp::Bicubic };
            for (p, (src, fill)) in planes.iter().zip([16.0, 128.0, 128.0, 0.0]).enumerate() {
                let spec = PlaneSpec { fill: [fill; 4], ..PlaneSpec::full(PlaneFormat::Gray8, w, h, &m) };
                let plan = common::gpu().plan(&m, kernel, &[spec], Routing::Stream).unwrap();
                let mut want = vec![0u8; n];
                common::gpu().run(&plan, &[src], &mut [&mut want]).unwrap();
                for (f, frame) in body.chunks(6 + count * n).enumerate() {
                    let got = &frame[6 + p * n..6 + (p + 1) * n];
                    let same = got.iter().zip(&want).filter(|(a, b)| a == b).count();
                    assert!(got == want.as_slice(), "C{tag} {interp} frame {f} plane {p}: {same} of {n} samples the same");
                }
            }
        }
    }
}

/// `--view-path`: a virtual camera over six frames (key frames at 1 and 4, held before and
/// after): each frame of the stream is byte for byte `defish correct` of the same picture with
/// that frame's interpolated view, on both of the stream's plans.
#[test]
fn view_path_moves_the_view_frame_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("fish.png");
    let img = synth::fisheye(W, H, &circle(), 190.0);
    img.save(&png).unwrap();
    let csv = dir.path().join("path.csv");
    std::fs::write(&csv, "frame,yaw,pitch,roll,hfov\n1,-30,10,0,80\n4,30,-15,12,110\n").unwrap();
    let common = ["--fov", "190", "--circle", CIRCLE, "--projection", "perspective"];
    let frames: Vec<u8> = (0..6).flat_map(|_| img.as_raw().clone()).collect();
    let size = format!("{W}x{H}");
    let out = ok(
        run(BIN, &[&["stream", "--size", &size, "--pix-fmt", "rgb24", "--out-size", "160x120", "--view-path", csv.to_str().unwrap()][..], &common].concat(), &frames),
        "stream with a view path",
    );
    let frame = 160 * 120 * 3;
    assert_eq!(out.len(), 6 * frame);
    let views = [(-30.0, 10.0, 0.0, 80.0), (-30.0, 10.0, 0.0, 80.0), (-10.0, 1.666_666_666_666_667, 4.0, 90.0), (10.0, -6.666_666_666_666_667, 8.0, 100.0), (30.0, -15.0, 12.0, 110.0), (30.0, -15.0, 12.0, 110.0)];
    for (k, (y, p, r, h)) in views.into_iter().enumerate() {
        let still = dir.path().join(format!("still{k}.png"));
        let (y, p, r, h) = (format!("{y}"), format!("{p}"), format!("{r}"), format!("{h}"));
        let args = [&["correct", png.to_str().unwrap(), "-o", still.to_str().unwrap(), "--size", "160x120", "--yaw", &y, "--pitch", &p, "--roll", &r, "--hfov", &h][..], &common].concat();
        ok(run(BIN, &args, b""), "correct");
        let want = image::open(&still).unwrap().to_rgb8().into_raw();
        assert!(out[k * frame..(k + 1) * frame] == want[..], "frame {k} differs from the still with its view");
    }
    // A key frame the projection cannot take, the first or a later one, is an error naming
    // the file and its line, before any frame is written.
    for (text, line) in [("frame,yaw,pitch,roll,hfov\n0,0,0,0,90\n3,0,0,0,200\n", "line 3 (frame 3)"), ("frame,yaw,pitch,roll,hfov\n0,0,0,0,180\n", "line 2 (frame 0)")] {
        std::fs::write(&csv, text).unwrap();
        let o = run(BIN, &[&["stream", "--size", &size, "--pix-fmt", "rgb24", "--view-path", csv.to_str().unwrap()][..], &common].concat(), &frames);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        let named = format!("error: view path {}: {line}: --hfov", csv.display());
        assert!(err.starts_with(&named) && o.stdout.is_empty(), "{err}");
    }
}

/// 10-, 12- and 16-bit YUV4MPEG2 (`C420p10`, `C422p10`, `C444p12`, `C444p16`, `Cmono16`, as
/// ffmpeg writes them: little-endian 16-bit samples) stays at its depth through the GPU: every plane of a frame
/// within one level (at its depth) of the f64 reference of its geometry on all but 0.1 % of the
/// samples, the header kept; raw `yuv420p10le` and `p010le` give the same planes as `C420p10`.
#[test]
fn deep_yuv_stays_deep() {
    let (w, h) = (W, H);
    let luma: Vec<u16> = synth::fisheye(w, h, &circle(), 190.0).pixels().map(|p| u16::from(p[1]) * 4 + (u16::from(p[0]) & 3)).collect();
    let m = Mapping::new(circle(), 190.0, None).unwrap();
    let out_size = (m.view.width, m.view.height);
    for (tag, sub, offset, bits) in [
        ("C420p10", (2u32, 2u32), (0.0, 0.0), 10u32),
        ("C422p10", (2, 1), (-0.5, 0.0), 10),
        ("C444p12", (1, 1), (0.0, 0.0), 12),
        ("C444p16", (1, 1), (0.0, 0.0), 16),
        ("Cmono16", (1, 1), (0.0, 0.0), 16),
    ] {
        let count = if tag.starts_with("Cmono") { 1 } else { 3 };
        let (cw, ch) = (w.div_ceil(sub.0), h.div_ceil(sub.1));
        let max = (1u32 << bits) - 1;
        let chroma = |k: u32| -> Vec<u16> { (0..cw * ch).map(|i| (((i % cw) * 7 + (i / cw) * 11 + k * 300) % max) as u16).collect() };
        let scale_luma: Vec<u16> = luma.iter().map(|&v| (u32::from(v) << (bits - 10)) as u16).collect();
        let planes = &[scale_luma, chroma(1), chroma(2)][..count];
        let bytes: Vec<u8> = planes.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        let mut y4m = format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 {tag} XCOLORRANGE=LIMITED\nFRAME\n").into_bytes();
        y4m.extend_from_slice(&bytes);
        let out = ok(run(BIN, &["stream", "--format", "y4m", "--fov", "190", "--circle", CIRCLE], &y4m), tag);
        let nl = out.iter().position(|&b| b == b'\n').unwrap();
        assert_eq!(String::from_utf8_lossy(&out[..nl]), format!("YUV4MPEG2 W{} H{} F25:1 Ip A1:1 {tag} XCOLORRANGE=LIMITED", out_size.0, out_size.1));
        let body = &out[nl + 1 + 6..];
        let (ocw, och) = (out_size.0.div_ceil(sub.0), out_size.1.div_ceil(sub.1));
        let sizes = &[(out_size.0, out_size.1), (ocw, och), (ocw, och)][..count];
        assert_eq!(body.len(), sizes.iter().map(|(a, b)| (a * b * 2) as usize).sum::<usize>(), "{tag}: frame size");
        let mut at = 0;
        for (p, ((ow, oh), src)) in sizes.iter().zip(planes).enumerate() {
            let n = (ow * oh) as usize;
            let got: Vec<u16> = body[at..at + 2 * n].chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])).collect();
            at += 2 * n;
            let (sw, sh) = if p == 0 { (w, h) } else { (cw, ch) };
            let (scale, off) = if p == 0 { (DVec2::ONE, DVec2::ZERO) } else {
                (DVec2::new(f64::from(sub.0), f64::from(sub.1)), DVec2::new(if sub.0 > 1 { offset.0 } else { 0.0 }, if sub.1 > 1 { offset.1 } else { 0.0 }))
            };
            let fill = if p == 0 { 16u16 << (bits - 8) } else { 128u16 << (bits - 8) };
            let want = reference::render_plane(View { width: sw, height: sh, channels: 1, data: src }, &m, Interp::Bilinear, Plane::new((*ow, *oh), scale, off, fill).with_peak(u16::MAX >> (16 - bits)));
            // One level at the samples' depth; at 16 bits the GPU's float weights leave a few
            // units (measured at most 4 of 65535), so there 8.
            let level = if bits == 16 { 8 } else { 1 };
            let misses = got.iter().zip(&want).filter(|(g, e)| g.abs_diff(**e) > level).count();
            let same = got.iter().zip(&want).filter(|(g, e)| g.abs_diff(**e) <= level / 2).count() as f64 / n as f64;
            let worst = got.iter().zip(&want).map(|(g, e)| g.abs_diff(*e)).max().unwrap_or(0);
            eprintln!("{tag} plane {p}: within half a level {same:.4}, {misses} of {n} more than one level off, worst {worst}");
            // Measured 99.5-99.9 %; rounding by truncation measures about half.
            assert!(same >= 0.99, "{tag} plane {p}: identical on {same:.4}");
            assert!(got.iter().all(|&v| u32::from(v) <= max), "{tag} plane {p}: samples past {bits} bits");
            assert!(misses * 1000 <= n, "{tag} plane {p}: {misses} of {n} samples more than one level off");
        }
        if tag == "C420p10" {
            let raw = ok(run(BIN, &["stream", "--size", &format!("{w}x{h}"), "--pix-fmt", "yuv420p10le", "--fov", "190", "--circle", CIRCLE], &bytes), "raw 10-bit");
            assert!(raw[..] == body[..], "raw yuv420p10le differs from the y4m path");
            // p010le: the same planes as nv12 does them (U and V interleaved), the samples at
            // the top of 16 bits.
            let p010 = |planar: &[u8], luma_len: usize| -> Vec<u8> {
                let v: Vec<u16> = planar.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]]) << 6).collect();
                let (y, c) = v.split_at(luma_len);
                let (u, vv) = c.split_at(c.len() / 2);
                let inter = u.iter().zip(vv).flat_map(|(a, b)| [*a, *b]);
                y.iter().copied().chain(inter).flat_map(u16::to_le_bytes).collect()
            };
            let input = p010(&bytes, (w * h) as usize);
            let out = ok(run(BIN, &["stream", "--size", &format!("{w}x{h}"), "--pix-fmt", "p010le", "--fov", "190", "--circle", CIRCLE], &input), "p010le");
            assert!(out == p010(body, (out_size.0 * out_size.1) as usize), "raw p010le differs from the y4m path");
        }
    }
}

/// A stream that starts black (a video's leader, a fade from black) finds its circle on the
/// first frame that shows a picture: the frames before it are held back, then written in
/// order, black, and the rest are the frames of the same stream without the leader; one that
/// never shows a picture is refused naming how many frames it waited.
#[test]
fn black_leader_frames_wait_for_the_picture() {
    let (w, h) = (W, H);
    let luma: Vec<u8> = synth::fisheye(w, h, &circle(), 190.0).pixels().map(|p| p[1]).collect();
    let chroma = (w.div_ceil(2) * h.div_ceil(2)) as usize;
    let frame = |y: &[u8]| [b"FRAME\n".as_slice(), y, &vec![128u8; 2 * chroma]].concat();
    let header = format!("YUV4MPEG2 W{w} H{h} F25:1 C420jpeg\n").into_bytes();
    let black = vec![16u8; (w * h) as usize];
    let leader = 4;
    let pictures: Vec<u8> = (0..3).flat_map(|_| frame(&luma)).collect();
    let with_leader = [header.clone(), (0..leader).flat_map(|_| frame(&black)).collect(), pictures.clone()].concat();
    let without = [header.clone(), pictures].concat();
    let run_v = |input: &[u8]| {
        let o = run(BIN, &["-v", "stream", "--format", "y4m", "--fov", "190"], input);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o
    };
    let (a, b) = (run_v(&with_leader), run_v(&without));
    let err = String::from_utf8_lossy(&a.stderr);
    assert!(err.contains(&format!("detected on frame {}", leader + 1)), "{err}");
    let body = |out: &[u8]| out[out.iter().position(|&c| c == b'\n').unwrap() + 1..].to_vec();
    let field = |out: &[u8], key: char| -> usize {
        let line = String::from_utf8_lossy(&out[..out.iter().position(|&c| c == b'\n').unwrap()]).into_owned();
        line.split(' ').find_map(|f| f.strip_prefix(key)).unwrap().parse().unwrap()
    };
    let out_luma = field(&a.stdout, 'W') * field(&a.stdout, 'H');
    let (a, b) = (body(&a.stdout), body(&b.stdout));
    assert_eq!(a.len() * 3, b.len() * (3 + leader), "frame count");
    let n = b.len() / 3;
    let (held, rest) = a.split_at(leader * n);
    assert_eq!(rest, b.as_slice(), "the frames after the leader");
    for f in held.chunks_exact(n) {
        assert!(f[6..6 + out_luma].iter().all(|&v| v == 16) && f[6 + out_luma..].iter().all(|&v| v == 128), "a leader frame is not video black");
    }
    let all_black = [header, (0..3).flat_map(|_| frame(&black)).collect()].concat();
    let o = run(BIN, &["stream", "--format", "y4m", "--fov", "190"], &all_black);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no image circle found on frame 3 (the 2 before it show nothing)"), "{err}");
    assert!(o.stdout.is_empty(), "frames were written");
}

/// `C444alpha`: where a pixel has no source its alpha is 0 (transparent) and Y, U, V are video
/// black, elsewhere each plane keeps its level, on both ways a frame goes to the GPU: packed
/// into (Y, U, V, A) words (progressive frames on a CPU adapter) and plane by plane (here the
/// interlaced frame's fields, on every adapter); and a dual frame's exposure gains leave alpha
/// as it was.
#[test]
fn alpha_is_transparent_where_there_is_no_source() {
    let (w, h) = (96u32, 80u32);
    let levels = [120u8, 100, 150, 200];
    let frame: Vec<u8> = levels.iter().flat_map(|&v| std::iter::repeat_n(v, (w * h) as usize)).collect();
    // A 240° x 180° view of a 180° lens: its left and right ends see nothing.
    let args = ["stream", "--format", "y4m", "--circle", "48,40,38", "--hfov", "240", "--out-size", "120x100"];
    for interlace in ["Ip", "It"] {
        let input = [format!("YUV4MPEG2 W{w} H{h} F25:1 {interlace} C444alpha\nFRAME\n").into_bytes(), frame.clone()].concat();
        let out = ok(run(BIN, &args, &input), "C444alpha");
        let body = &out[out.iter().position(|&b| b == b'\n').unwrap() + 7..];
        assert_eq!(body.len(), 4 * 120 * 100, "{interlace}: four planes");
        let planes: Vec<&[u8]> = body.chunks_exact(120 * 100).collect();
        // Outside: the columns of longitudes beyond ±90°, a quarter of the view.
        let outside = |i: usize| !(15..105).contains(&(i % 120));
        for (p, (plane, (inside, fill))) in planes.iter().zip(levels.into_iter().zip([16u8, 128, 128, 0])).enumerate() {
            let wrong = plane.iter().enumerate().filter(|&(i, &v)| v != if outside(i) { fill } else { inside }).count();
            assert_eq!(wrong, 0, "{interlace} plane {p}: {wrong} samples neither {inside} inside nor {fill} outside");
        }
        // A dual frame whose back lens is darker: --match-exposure gains its luma (and each
        // lens's chroma), never alpha, which is coverage, not light.
        let (dw, dh) = (192u32, 96u32);
        let half = |front: u8, back: u8| -> Vec<u8> { (0..dw * dh).map(|i| if i % dw < dw / 2 { front } else { back }).collect() };
        let dual = [half(140, 90), half(128, 128), half(128, 128), half(200, 200)].concat();
        let input = [format!("YUV4MPEG2 W{dw} H{dh} F25:1 {interlace} C444alpha\nFRAME\n").into_bytes(), dual].concat();
        let args = ["stream", "--format", "y4m", "--dual", "--circles", "48,48,46:144,48,46", "--match-exposure", "-v"];
        let o = run(BIN, &args, &input);
        let out = ok(o.clone(), "dual C444alpha");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("gains front 0.772,0.772,0.772, back 1.294"), "{interlace}: gains estimated: {err}");
        let body = &out[out.iter().position(|&b| b == b'\n').unwrap() + 7..];
        let alpha = &body[3 * body.len() / 4..];
        let wrong = alpha.iter().filter(|&&v| v != 200).count();
        assert_eq!(wrong, 0, "{interlace}: {wrong} of {} alpha samples of a dual frame are not 200", alpha.len());
    }
}

/// Interlaced YUV4MPEG2 (`It`): each field is its own picture, taken at its own time, so each
/// is remapped on its own: a frame whose top field (its even rows) shows one picture and whose
/// bottom field shows another comes out with the first picture's correction in the output's
/// even rows and the second's in its odd ones, luma and 4:2:0 chroma, each within 70 dB of
/// the f64 reference of the field as a plane of its own (rows twice as far apart on the frame,
/// the top field's half a row up and the bottom's half a row down; chroma sited as MPEG-2's
/// interlaced 4:2:0, the top field's a quarter of the way between its luma rows and the bottom
/// field's three quarters), and the header keeps `It`. Taken as one picture the two fields
/// blend (14 dB on luma).
#[test]
fn interlaced_frames_are_corrected_field_by_field() {
    let (w, h) = (W, H);
    let m = Mapping::new(circle(), 190.0, None).unwrap();
    let (ow, oh) = (m.view.width, m.view.height);
    let picture = |negative: bool| -> Vec<u8> {
        synth::fisheye(w, h, &circle(), 190.0).pixels().map(|p| if negative { 255 - p[1] } else { p[1] }).collect()
    };
    let (a, b) = (picture(false), picture(true));
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let chroma = |p: &[u8]| -> Vec<u8> { (0..cw * ch).map(|k| p[((2 * (k / cw)) * w + 2 * (k % cw)) as usize]).collect() };
    let (ua, ub) = (chroma(&a), chroma(&b));
    // Row r from the top field's picture where r is even, else from the bottom's.
    let weave = |top: &[u8], bottom: &[u8], width: u32| -> Vec<u8> {
        top.chunks_exact(width as usize).zip(bottom.chunks_exact(width as usize)).enumerate().flat_map(|(r, (t, b))| if r % 2 == 0 { t } else { b }).copied().collect()
    };
    let y = weave(&a, &b, w);
    let u = weave(&ua, &ub, cw);
    let input = [format!("YUV4MPEG2 W{w} H{h} F25:1 It C420jpeg\nFRAME\n").into_bytes(), y, u, vec![128; (cw * ch) as usize]].concat();
    let out = ok(run(BIN, &["stream", "--format", "y4m", "--fov", "190", "--circle", CIRCLE], &input), "defish stream interlaced");
    let nl = out.iter().position(|&c| c == b'\n').unwrap();
    assert_eq!(String::from_utf8_lossy(&out[..nl]), format!("YUV4MPEG2 W{ow} H{oh} F25:1 It C420jpeg"));
    let body = &out[nl + 1 + 6..];
    let (ocw, och) = (ow.div_ceil(2), oh.div_ceil(2));
    let (got_y, got_u) = (&body[..(ow * oh) as usize], &body[(ow * oh) as usize..(ow * oh + ocw * och) as usize]);
    let rows = |p: &[u8], width: u32, parity: usize| -> Vec<u8> { p.chunks_exact(width as usize).skip(parity).step_by(2).flatten().copied().collect() };
    for (name, src_a, src_b, got, (sw, sh), (pw, ph), sub, fill) in [
        ("luma", &a, &b, got_y, (w, h), (ow, oh), 1.0, 16),
        ("chroma", &ua, &ub, got_u, (cw, ch), (ocw, och), 2.0, 128),
    ] {
        for (parity, src) in [(0, src_a), (1, src_b)] {
            let field = rows(src, sw, parity);
            let field_rows = (sh as usize + 1 - parity) / 2;
            let out_rows = (ph + 1 - parity as u32) / 2;
            // Field row j is plane row 2j + parity: at 2 sub (j + 1/2) + sub (parity - 1/2)
            // on the frame (chroma: 4j + 1 for the top field, 4j + 3 for the bottom one).
            let (scale, offset) = (DVec2::new(sub, 2.0 * sub), DVec2::new(0.0, sub * (parity as f64 - 0.5)));
            let view = View { width: sw, height: field_rows as u32, channels: 1, data: &field[..] };
            let want = reference::render_plane(view, &m, Interp::Bilinear, Plane::new((pw, out_rows), scale, offset, fill));
            let got_field = rows(got, pw, parity);
            let score = plane_psnr(&got_field, &want, &m, (pw, out_rows), scale, offset, 1);
            eprintln!("{name} field {parity}: {score:.1} dB");
            assert!(score >= 70.0, "{name} field {parity}: {score:.1} dB");
        }
    }
}

/// A header of mixed field orders (`Im`) and one of pixels that are not square (`A10:11`):
/// each frame is corrected as one picture of square pixels, so the output's header says so
/// (`Ip`, `A1:1`) and `-v` says why and what to do first; nothing is said without `-v`, and a
/// progressive, square or unknown (`A0:0`) header draws no note, nor `It` and `Ib`, whose
/// fields are corrected apart and stay fields.
#[test]
fn interlaced_and_anamorphic_headers_are_noted() {
    let (w, h) = (40u32, 30u32);
    let frame = [b"FRAME\n".as_slice(), &vec![100u8; (w * h * 3 / 2) as usize]].concat();
    for (fields, notes, out_fields) in [
        ("It A10:11", &["not square (A10:11)"][..], "It A1:1"),
        ("Ib A1:1", &[], "Ib A1:1"),
        ("Im", &["interlaced (Im: fields in mixed order)"], "Ip"),
        ("Ip A0:0", &[], "Ip A1:1"),
        ("I? A4:3", &["not square (A4:3)"], "Ip A1:1"),
    ] {
        let input = [format!("YUV4MPEG2 W{w} H{h} F25:1 {fields} C420jpeg XYSCSS=420JPEG\n").into_bytes(), frame.clone()].concat();
        let args = ["stream", "--format", "y4m", "--circle", "20,15,15", "--out-size", "16x16"];
        let quiet = run(BIN, &args, &input);
        assert!(quiet.status.success() && quiet.stderr.is_empty(), "{fields}: {}", String::from_utf8_lossy(&quiet.stderr));
        let nl = quiet.stdout.iter().position(|&b| b == b'\n').unwrap();
        assert_eq!(String::from_utf8_lossy(&quiet.stdout[..nl]), format!("YUV4MPEG2 W16 H16 F25:1 {out_fields} C420jpeg XYSCSS=420JPEG"), "{fields}");
        let told = run(BIN, &[&["-v"][..], &args].concat(), &input);
        let err = String::from_utf8_lossy(&told.stderr);
        assert_eq!(told.stdout, quiet.stdout, "{fields}");
        assert_eq!(err.matches("note: ").count(), notes.len(), "{fields}: {err}");
        for n in notes {
            assert!(err.contains(n), "{fields}: no '{n}' in {err}");
        }
    }
}

/// The circle `-v` reports for a stream whose circle was detected.
fn detected_circle(stderr: &[u8]) -> Circle {
    let text = String::from_utf8_lossy(stderr);
    let at = text.find("circle (").unwrap_or_else(|| panic!("no circle in: {text}"));
    let rest = &text[at + 8..];
    let (centre, rest) = rest.split_once(") r ").unwrap();
    let (cx, cy) = centre.split_once(", ").unwrap();
    let r = rest.split(',').next().unwrap();
    assert!(text.contains("(circle detected on frame 1)"), "{text}");
    Circle::new(cx.parse().unwrap(), cy.parse().unwrap(), r.parse().unwrap())
}

/// A deep stream's circle is found on its luma as an 8-bit one's is: 10-bit samples are the
/// low bits of their 16 (p010le's the top ones), which the detector, reading 16-bit pictures
/// at full range, took for a black frame until they were brought to it.
#[test]
fn deep_yuv_circles_are_detected() {
    let (w, h) = (W, H);
    let luma10: Vec<u16> = synth::fisheye(w, h, &circle(), 190.0).pixels().map(|p| u16::from(p[1]) * 4 + (u16::from(p[0]) & 3)).collect();
    let chroma_len = (w.div_ceil(2) * h.div_ceil(2)) as usize;
    let planar = |luma: &[u16], shift: u32| -> Vec<u8> {
        luma.iter().map(|v| v << shift).chain(std::iter::repeat_n(512u16 << shift, 2 * chroma_len)).flat_map(u16::to_le_bytes).collect()
    };
    let mut y4m8 = format!("YUV4MPEG2 W{w} H{h} F25:1 C420jpeg\nFRAME\n").into_bytes();
    y4m8.extend(luma10.iter().map(|v| (v >> 2) as u8));
    y4m8.extend(std::iter::repeat_n(128u8, 2 * chroma_len));
    let mut y4m10 = format!("YUV4MPEG2 W{w} H{h} F25:1 C420p10\nFRAME\n").into_bytes();
    y4m10.extend(planar(&luma10, 0));
    let size = format!("{w}x{h}");
    let runs: [(&str, Vec<&str>, Vec<u8>); 4] = [
        ("8-bit y4m", vec!["--format", "y4m"], y4m8),
        ("C420p10", vec!["--format", "y4m"], y4m10),
        ("yuv420p10le", vec!["--size", &size, "--pix-fmt", "yuv420p10le"], planar(&luma10, 0)),
        // (p010le's chroma is interleaved; a constant plane is the same bytes either way.)
        ("p010le", vec!["--size", &size, "--pix-fmt", "p010le"], planar(&luma10, 6)),
    ];
    let truth = circle();
    let mut found = Vec::new();
    for (name, format, input) in &runs {
        let mut args = vec!["-v", "stream", "--fov", "190"];
        args.extend(format);
        let o = run(BIN, &args, input);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let c = detected_circle(&o.stderr);
        eprintln!("{name}: {c:?}");
        found.push(c);
    }
    // The synthetic rim is sharp: measured within 0.01 px of the truth (-v prints two
    // decimals), the same at every depth.
    let off = |a: &Circle, b: &Circle| (a.cx - b.cx).abs().max((a.cy - b.cy).abs()).max((a.radius - b.radius).abs());
    for (c, (name, ..)) in found.iter().zip(&runs) {
        assert!(off(c, &truth) < 0.05, "{name}: {c:?}, the circle is {truth:?}");
        assert!(off(c, &found[0]) < 0.03, "{name}: {c:?}, the 8-bit stream's {:?}", found[0]);
    }
}

/// Wide kernels overshoot at hard edges; a 10-bit stream's samples are clamped to 1023, its
/// depth's largest value, not to 65535: hard-edged luma at full level through bicubic and
/// Lanczos-3, every sample within range and within a level of the f64 reference clamped alike.
#[test]
fn deep_yuv_wide_kernels_stay_in_range() {
    let (w, h) = (W, H);
    let luma: Vec<u16> = (0..w * h).map(|i| if ((i % w) / 6 + (i / w) / 6) % 2 == 0 { 1023 } else { 64 }).collect();
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let mut bytes: Vec<u8> = luma.iter().flat_map(|v| v.to_le_bytes()).collect();
    bytes.extend(std::iter::repeat_n(512u16.to_le_bytes(), (2 * cw * ch) as usize).flatten());
    let m = Mapping::new(circle(), 190.0, None).unwrap();
    let (ow, oh) = (m.view.width, m.view.height);
    for (name, interp) in [("bicubic", Interp::Bicubic), ("lanczos3", Interp::Lanczos3)] {
        let mut y4m = format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 C420p10\nFRAME\n").into_bytes();
        y4m.extend_from_slice(&bytes);
        let out = ok(run(BIN, &["stream", "--format", "y4m", "--fov", "190", "--circle", CIRCLE, "--interp", name], &y4m), name);
        let nl = out.iter().position(|&b| b == b'\n').unwrap();
        let body = &out[nl + 1 + 6..];
        let got: Vec<u16> = body[..(2 * ow * oh) as usize].chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])).collect();
        let view = View { width: w, height: h, channels: 1, data: &luma };
        let plane = Plane::new((ow, oh), DVec2::ONE, DVec2::ZERO, 64u16);
        let unclamped = reference::render_plane(view, &m, interp, plane).iter().filter(|&&v| v > 1023).count();
        let want = reference::render_plane(view, &m, interp, plane.with_peak(1023));
        let off = got.iter().zip(&want).filter(|(g, e)| g.abs_diff(**e) > 1).count();
        eprintln!("{name}: {unclamped} reference samples past 1023; {off} more than a level off once clamped");
        assert!(unclamped > 100, "{name}: the pattern must overshoot for the test to mean anything");
        assert!(got.iter().all(|&v| v <= 1023), "{name}: samples past 10 bits");
        assert!(off * 1000 <= got.len(), "{name}: {off} samples more than a level off");
    }
}

/// A clip of `still` repeated at 10 frames a second for `seconds`; `args` are ffmpeg's after
/// its input (filters, encoder, the output).
fn still_clip(ff: &str, still: &Path, seconds: &str, args: &[&str]) {
    let o = run(ff, &[&["-v", "error", "-y", "-loop", "1", "-i", common::p(still), "-t", seconds, "-r", "10"][..], args].concat(), &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `defish video`: a clip with sound comes out corrected, every frame there, the sound copied;
/// a dual frame's sphere carries the spherical-video metadata players read (V2 and V1), also
/// in a fast-start file; a cubemap in V2's layout its `cbmp`;
/// its first frame is `correct`'s of the input's first frame at the default size made even
/// (238x225 to 238x224) but for the encoder's loss; two
/// clips are joined in order; clips of two sizes are refused naming both, and nothing is
/// written.
#[test]
fn video_in_one_command() {
    let Some(ff) = ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let still = d.join("in.png");
    defish::synth::fisheye(W, H, &defish::model::Circle::new(161.5, 119.25, 112.5), 190.0).save(&still).unwrap();
    let clip_at = |name: &str, size: &str, rate: &str| {
        let path = d.join(name);
        let o = run(ff, &["-v", "error", "-y", "-loop", "1", "-i", common::p(&still), "-f", "lavfi", "-i", "sine=frequency=440:duration=1", "-t", "1", "-r", rate, "-s", size, "-c:v", "libx264", "-crf", "10", "-pix_fmt", "yuv420p", "-c:a", "aac", "-shortest", common::p(&path)], &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        path
    };
    let clip = |name: &str, size: &str| clip_at(name, size, "10");
    let a = clip("a.mp4", "320x240");
    let out = d.join("out.mp4");
    // The default size, 238x225 for this circle, is made even for the 4:2:0 encoder: 238x224.
    let o = common::defish(&["video", common::p(&a), "-o", common::p(&out), "--circle", CIRCLE, "--fov", "190"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let probe = |p: &std::path::Path| {
        let o = run("ffprobe", &["-v", "error", "-count_frames", "-show_entries", "stream=codec_type,nb_read_frames,width,height", "-of", "csv=p=0", common::p(p)], &[]);
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let streams = probe(&out);
    eprintln!("video: {}", streams.replace('\n', "; "));
    assert!(streams.contains("video,") && streams.contains("audio"), "{streams}");
    assert!(streams.lines().any(|l| l.starts_with("video") && l.split(',').nth(3) == Some("10")), "10 frames: {streams}");
    // The first frame against `correct` of the input's first frame.
    let frame = |p: &std::path::Path, name: &str| {
        let png = d.join(name);
        let o = run(ff, &["-v", "error", "-y", "-i", common::p(p), "-frames:v", "1", common::p(&png)], &[]);
        assert!(o.status.success());
        png
    };
    let first_in = frame(&a, "first-in.png");
    let want = d.join("want.png");
    let o = common::defish(&["correct", common::p(&first_in), "-o", common::p(&want), "--circle", CIRCLE, "--fov", "190", "--size", "238x224"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let (x, y) = (image::open(frame(&out, "first-out.png")).unwrap().to_rgb8(), image::open(&want).unwrap().to_rgb8());
    assert_eq!(x.dimensions(), y.dimensions());
    let (xs, ys): (Vec<f64>, Vec<f64>) = x.as_raw().iter().zip(y.as_raw()).map(|(a, b)| (f64::from(*a), f64::from(*b))).unzip();
    let score = psnr(&xs, &ys, &vec![true; xs.len()], 255.0);
    eprintln!("video: first frame {score:.1} dB against correct's");
    assert!(score >= 37.0, "{score:.1} dB (39.4 measured)");
    // Two clips joined in order, at 30 fps: each frame once (the concat demuxer starts the
    // whole at the AAC priming, 23 ms before the first frame, more than half a frame at this
    // rate, and the first frame had been written twice: 61 frames).
    let (p, q) = (clip_at("p.mp4", "320x240", "30"), clip_at("q.mp4", "320x240", "30"));
    let joined = d.join("joined.mkv");
    let o = common::defish(&["video", common::p(&p), common::p(&q), "-o", common::p(&joined), "--circle", CIRCLE, "--fov", "190"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(probe(&joined).lines().any(|l| l.starts_with("video") && l.split(',').nth(3) == Some("60")), "{}", probe(&joined));
    // A dual frame into the whole sphere is marked as a spherical video: V2's boxes (ffprobe
    // reads them as side data) and V1's XML; every frame still decodes.
    let dual_still = d.join("dual.png");
    let circles = (defish::model::Circle::new(160.0, 160.0, 158.0), defish::model::Circle::new(480.0, 160.0, 158.0));
    defish::synth::render_dual(640, 320, (&circles.0, &circles.1), 190.0, glam::DMat3::IDENTITY, &defish::synth::scene, glam::DVec3::ZERO).save(&dual_still).unwrap();
    let dual_clip = d.join("dual.mp4");
    still_clip(ff, &dual_still, "1", &["-c:v", "libx264", "-crf", "10", "-pix_fmt", "yuv420p", common::p(&dual_clip)]);
    let sphere = d.join("sphere.mp4");
    let o = common::defish(&["video", common::p(&dual_clip), "-o", common::p(&sphere), "--dual", "--circles", "160,160,158:480,160,158"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let side = run("ffprobe", &["-v", "error", "-show_entries", "stream_side_data", "-of", "json", common::p(&sphere)], &[]);
    let side = String::from_utf8_lossy(&side.stdout);
    assert!(side.contains("\"Spherical Mapping\"") && side.contains("\"equirectangular\"") && side.contains("\"Stereo 3D\""), "{side}");
    let boxes = common::spherical_boxes(&sphere);
    let v1 = boxes.v1.expect("V1's box");
    let v1_of = |name: &str| v1.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str());
    assert!(v1_of("Spherical") == Some("true") && v1_of("Stitched") == Some("true") && v1_of("ProjectionType") == Some("equirectangular"), "{v1:?}");
    assert_eq!((boxes.stereo_mode, boxes.equi_bounds), (Some(0), Some([0; 4])), "V2: mono, the whole sphere");
    assert!(probe(&sphere).lines().any(|l| l.starts_with("video") && l.split(',').nth(3) == Some("10")), "{}", probe(&sphere));
    // A fast-start file (its moov box before the samples) is marked too: the samples move on,
    // and every frame and the boxes read back as before. The output has a new file's
    // permissions (as a file this test writes), not a temporary file's.
    let fast = d.join("fast.mp4");
    let o = common::defish(&["video", common::p(&dual_clip), "-o", common::p(&fast), "--dual", "--circles", "160,160,158:480,160,158", "--encoder-args", "-movflags +faststart"]);
    assert!(o.status.success() && !common::stderr(&o).contains("warning"), "{}", common::stderr(&o));
    let bytes = std::fs::read(&fast).unwrap();
    let at = |k: &[u8]| bytes.windows(4).position(|w| w == k).unwrap();
    assert!(at(b"moov") < at(b"mdat"), "a fast-start file");
    assert_eq!(common::spherical_boxes(&fast), common::spherical_boxes(&sphere));
    let md5 = |p: &std::path::Path| String::from_utf8_lossy(&run(ff, &["-v", "error", "-i", common::p(p), "-map", "0:v", "-f", "md5", "-"], &[]).stdout).into_owned();
    assert!(md5(&fast).starts_with("MD5=") && md5(&fast) == md5(&sphere), "the frames of the fast-start file");
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        std::fs::write(d.join("plain"), b"").unwrap();
        assert_eq!(mode(&fast), mode(&d.join("plain")), "a new file's permissions");
    }
    // A cubemap in V2's layout is marked as one (cbmp, layout 0).
    let cube = d.join("cube.mp4");
    let o = common::defish(&["video", common::p(&dual_clip), "-o", common::p(&cube), "--dual", "--circles", "160,160,158:480,160,158", "--projection", "cubemap", "--cube-layout", "3x2-sv3d"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let side = run("ffprobe", &["-v", "error", "-show_entries", "stream_side_data", "-of", "json", common::p(&cube)], &[]);
    let side = String::from_utf8_lossy(&side.stdout);
    assert!(side.contains("\"projection\": \"cubemap\""), "{side}");
    assert_eq!(common::spherical_boxes(&cube), common::SphericalBoxes { stereo_mode: Some(0), cbmp: Some([0, 0]), ..Default::default() });
    // An EAC frame is V2's mesh projection, as YouTube serves EAC: every vertex's texture
    // position is where the EAC frame shows its direction (ffmpeg 5.1 does not read meshes,
    // so the parser here checks it).
    let eac = d.join("eac.mp4");
    let o = common::defish(&["video", common::p(&dual_clip), "-o", common::p(&eac), "--dual", "--circles", "160,160,158:480,160,158", "--projection", "eac", "--size", "960x640"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let boxes = common::spherical_boxes(&eac);
    assert_eq!((boxes.stereo_mode, boxes.equi_bounds, boxes.cbmp, &boxes.v1), (Some(0), None, None, &None));
    let mesh = boxes.mesh.expect("a mesh");
    let view = defish::model::View { projection: defish::model::Projection::Eac, width: 960, height: 640, hfov: 2.0 * std::f64::consts::PI, vfov: None, rotation: glam::DMat3::IDENTITY, intrinsics: None };
    let mut worst = 0f64;
    for v in &mesh.vertices {
        let xyz = glam::DVec3::new(f64::from(v[0]), f64::from(v[1]), -f64::from(v[2]));
        // (An edge's vertex is at its own face's side of the edge in the frame.)
        let p = glam::DVec2::new(f64::from(v[3]) * 960.0, (1.0 - f64::from(v[4])) * 640.0);
        let at = view.direction(p).unwrap();
        worst = worst.max(at.angle_between(xyz));
    }
    // Every triangle counter-clockwise seen from the centre, and the six faces' triangles
    // covering the sphere once: their solid angles add up to 4 pi.
    let mut solid = 0f64;
    for (texture, kind, indices) in &mesh.lists {
        assert_eq!((*texture, *kind), (0, 0), "the track's frames, triangles");
        for t in indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|k| glam::DVec3::new(f64::from(mesh.vertices[k][0]), f64::from(mesh.vertices[k][1]), f64::from(mesh.vertices[k][2])));
            assert!((b - a).cross(c - a).dot(a) < 0.0, "counter-clockwise from inside");
            solid += 2.0 * a.dot(b.cross(c)).abs().atan2(1.0 + a.dot(b) + b.dot(c) + c.dot(a));
        }
    }
    eprintln!("EAC mesh: {} vertices, {} lists; texture positions within {:.2e} rad of their vertices; solid angle {solid:.6} (4 pi {:.6})", mesh.vertices.len(), mesh.lists.len(), worst, 4.0 * std::f64::consts::PI);
    assert_eq!((mesh.vertices.len(), mesh.lists.len()), (6 * 17 * 17, 6));
    assert!(worst < 1e-6, "{worst} (1.67e-7 measured)");
    assert!((solid - 4.0 * std::f64::consts::PI).abs() < 1e-6, "{solid}");
    // Not the whole sphere: not marked.
    let side = run("ffprobe", &["-v", "error", "-show_entries", "stream_side_data", "-of", "json", common::p(&out)], &[]);
    assert!(!String::from_utf8_lossy(&side.stdout).contains("Spherical"));
    assert_eq!(common::spherical_boxes(&out), common::SphericalBoxes::default());
    // Two sizes: refused, nothing written.
    let c = clip("c.mp4", "160x120");
    let bad = d.join("bad.mp4");
    let o = common::defish(&["video", common::p(&a), common::p(&c), "-o", common::p(&bad), "--circle", CIRCLE]);
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("320x240") && common::stderr(&o).contains("160x120"), "{}", common::stderr(&o));
    assert!(!bad.exists() && std::fs::read_dir(d).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with(".defish-video")));
}

/// A 10-bit HLG clip with stereo sound through `defish video` into a perspective view: the
/// sound bit for bit (ffmpeg's md5 of the audio stream), the frame count and rate, the colour
/// tags and 10 bits kept, and frame 5 `correct`'s of the input's frame 5 but for the encoder
/// (43.9 dB at 16 bits measured; bar 42).
/// `defish video` without ffmpeg or ffprobe on PATH (neither, or ffmpeg beside an ffprobe that
/// may not be run) is an error naming the one missing and what to install, and nothing is
/// written; the tools are looked up, not run.
#[test]
fn video_says_which_tool_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (empty, half) = (d.join("empty"), d.join("half"));
    std::fs::create_dir(&empty).unwrap();
    std::fs::create_dir(&half).unwrap();
    // Stand-ins that fail if run: this ffmpeg counts as there only when it is looked up on
    // PATH, not run.
    for (name, mode) in [("ffmpeg", 0o755), ("ffprobe", 0o644)] {
        let tool = half.join(name);
        std::fs::write(&tool, "#!/bin/sh\nexit 1\n").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&tool, std::fs::Permissions::from_mode(mode)).unwrap();
        }
    }
    let input = d.join("in.mp4");
    std::fs::write(&input, b"not looked at").unwrap();
    let out = d.join("out.mp4");
    for (path, missing) in [(&empty, "ffmpeg"), (&half, "ffprobe")] {
        let o = Command::new(BIN).args(["video", common::p(&input), "-o", common::p(&out), "--circle", CIRCLE]).env("PATH", path).output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.starts_with(&format!("error: `defish video` runs {missing}, which is not on PATH: install ffmpeg")), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let mut left: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
    left.sort();
    assert_eq!(left, ["empty", "half", "in.mp4"], "nothing written");
}

#[test]
fn video_keeps_ten_bit_hlg_and_its_sound() {
    let Some(ff) = ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let still = d.join("in.png");
    defish::synth::fisheye(W, H, &defish::model::Circle::new(161.5, 119.25, 112.5), 190.0).save(&still).unwrap();
    let clip = d.join("hlg.mp4");
    let o = run(ff, &["-v", "error", "-y", "-loop", "1", "-i", common::p(&still), "-f", "lavfi", "-i", "sine=frequency=440:duration=1", "-f", "lavfi", "-i", "sine=frequency=660:duration=1",
        "-filter_complex", "[1:a][2:a]amerge=inputs=2[a]", "-map", "0:v", "-map", "[a]", "-t", "1", "-r", "10", "-c:v", "libx265", "-x265-params", "log-level=error", "-pix_fmt", "yuv420p10le",
        "-color_trc", "arib-std-b67", "-color_primaries", "bt2020", "-colorspace", "bt2020nc", "-color_range", "tv", "-c:a", "aac", "-ac", "2", common::p(&clip)], &[]);
    if !o.status.success() {
        assert!(std::env::var_os("CI").is_none(), "CI's ffmpeg makes a 10-bit HEVC clip: {}", String::from_utf8_lossy(&o.stderr));
        eprintln!("skipped: this ffmpeg cannot make a 10-bit HEVC clip");
        return;
    }
    let out = d.join("out.mp4");
    let view = ["--circle", CIRCLE, "--fov", "190", "--projection", "perspective", "--hfov", "100", "--size", "240x180"];
    let o = common::defish(&[&["video", common::p(&clip), "-o", common::p(&out)][..], &view[..]].concat());
    assert!(o.status.success(), "{}", common::stderr(&o));
    let tags = |p: &std::path::Path| {
        let o = run("ffprobe", &["-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries", "stream=pix_fmt,color_transfer,color_primaries,color_space,color_range,r_frame_rate,nb_read_frames", "-of", "csv=p=0", common::p(p)], &[]);
        String::from_utf8_lossy(&o.stdout).trim().to_owned()
    };
    assert_eq!(tags(&out), tags(&clip), "depth, tags, rate, frames");
    let md5 = |p: &std::path::Path| String::from_utf8_lossy(&run(ff, &["-v", "error", "-i", common::p(p), "-map", "0:a", "-f", "md5", "-"], &[]).stdout).into_owned();
    assert_eq!(md5(&out), md5(&clip), "the sound bit for bit");
    let frame = |p: &std::path::Path, name: &str| {
        let png = d.join(name);
        let o = run(ff, &["-v", "error", "-y", "-i", common::p(p), "-vf", "select=eq(n\\,5)", "-frames:v", "1", "-pix_fmt", "rgb48be", common::p(&png)], &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        png
    };
    let want = d.join("want.png");
    let o = common::defish(&[&["correct", common::p(&frame(&clip, "in5.png")), "-o", common::p(&want)][..], &view[..]].concat());
    assert!(o.status.success(), "{}", common::stderr(&o));
    let (x, y) = (image::open(frame(&out, "out5.png")).unwrap().to_rgb16(), image::open(&want).unwrap().to_rgb16());
    let (xs, ys): (Vec<f64>, Vec<f64>) = x.as_raw().iter().zip(y.as_raw()).map(|(a, b)| (f64::from(*a), f64::from(*b))).unzip();
    let score = psnr(&xs, &ys, &vec![true; xs.len()], 65535.0);
    eprintln!("video, 10-bit HLG: frame 5 {score:.1} dB against correct's");
    assert!(score >= 42.0, "{score:.1} dB");
}

/// `defish video IN... -o FOLDER --shard I/N`: two shards side by side, given the clips in
/// other orders, write each clip once into the one folder (each shard's `-v` names its
/// clips: the two lists split the sorted inputs); without a folder `--shard` is a usage error.
#[test]
fn video_shards_share_a_batch() {
    let Some(ff) = ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let still = d.join("in.png");
    defish::synth::fisheye(96, 64, &defish::model::Circle::new(48.0, 32.0, 31.0), 180.0).save(&still).unwrap();
    let clips: Vec<std::path::PathBuf> = (0..5).map(|k| d.join(format!("clip{k}.mp4"))).collect();
    for c in &clips {
        still_clip(ff, &still, "0.3", &["-c:v", "libx264", "-pix_fmt", "yuv420p", common::p(c)]);
    }
    let out = d.join("out");
    std::fs::create_dir(&out).unwrap();
    let children: Vec<_> = (0..2)
        .map(|i| {
            let mut order: Vec<&str> = clips.iter().map(|p| common::p(p)).collect();
            order.rotate_left(i);
            let shard = format!("{i}/2");
            let mut args = vec!["-v", "video"];
            args.extend(order);
            args.extend(["-o", common::p(&out), "--circle", "48,32,31", "--shard", &shard]);
            Command::new(BIN).args(&args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
        })
        .collect();
    let mut said = Vec::new();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let log = String::from_utf8_lossy(&o.stderr).into_owned();
        said.push((0..5).filter(|k| log.contains(&format!("wrote {}", common::p(&out.join(format!("clip{k}.mp4")))))).collect::<Vec<_>>());
    }
    assert_eq!(said, vec![vec![0, 2, 4], vec![1, 3]], "every 2nd of the sorted clips, from the shard's own");
    let mut names: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, (0..5).map(|k| format!("clip{k}.mp4")).collect::<Vec<_>>());
    let o = common::defish(&["video", common::p(&clips[0]), "-o", common::p(&d.join("one.mp4")), "--circle", "48,32,31", "--shard", "0/2"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
}

/// `defish video --stereo`: a stereo pair's clip (one frame of both eyes, or each eye's own
/// file) comes out as a VR180 video: V2's `st3d` left-right and `equi` cropped to a half
/// sphere, as ffprobe reads them ("side by side", "tiled equirectangular", a quarter of the
/// whole width cropped each side) and as the boxes say (no V1, which has no stereo); the first frame is
/// `correct --stereo`'s of the input's first frame but for the encoder's loss, and the two
/// files give the clip of one frame.
#[test]
fn video_vr180_from_a_stereo_pair() {
    let Some(ff) = ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let circle = |r| defish::model::Circle::new(160.0, 160.0, r);
    let eye = |r| image::DynamicImage::from(defish::synth::render(320, 320, &circle(r), 180.0, &defish::synth::scene, glam::DVec3::ZERO)).to_rgb8();
    let mut frame = image::RgbImage::new(640, 320);
    image::imageops::replace(&mut frame, &eye(158.0), 0, 0);
    image::imageops::replace(&mut frame, &eye(150.0), 320, 0);
    let still = d.join("pair.png");
    frame.save(&still).unwrap();
    let make = |args: &[&str]| still_clip(ff, &still, "1", args);
    let (whole, left, right) = (d.join("whole.mp4"), d.join("left.mp4"), d.join("right.mp4"));
    make(&["-c:v", "libx264", "-crf", "8", "-pix_fmt", "yuv420p", common::p(&whole)]);
    make(&["-vf", "crop=320:320:0:0", "-c:v", "libx264", "-crf", "8", "-pix_fmt", "yuv420p", common::p(&left)]);
    make(&["-vf", "crop=320:320:320:0", "-c:v", "libx264", "-crf", "8", "-pix_fmt", "yuv420p", common::p(&right)]);
    let vr = d.join("vr.mp4");
    let o = common::defish(&["video", "--stereo", common::p(&whole), "-o", common::p(&vr), "--circles", "160,160,158:480,160,150", "--size", "640x320"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let side = run("ffprobe", &["-v", "error", "-show_entries", "stream_side_data", "-of", "json", common::p(&vr)], &[]);
    let side: serde_json::Value = serde_json::from_slice(&side.stdout).unwrap();
    let list = side["streams"][0]["side_data_list"].as_array().cloned().unwrap_or_default();
    let of = |t: &str| list.iter().find(|s| s["side_data_type"] == t).cloned().unwrap_or_default();
    assert_eq!(of("Stereo 3D")["type"], "side by side", "{side}");
    let map = of("Spherical Mapping");
    // A quarter of the whole width (1280) cropped each side: ffmpeg rounds it to 320 and 319.
    let near = |k: &str| map[k].as_u64().is_some_and(|b| b.abs_diff(320) <= 1);
    assert!(map["projection"] == "tiled equirectangular" && near("bound_left") && near("bound_right") && map["bound_top"] == 0 && map["bound_bottom"] == 0, "{side}");
    let boxes = common::spherical_boxes(&vr);
    let q = defish::spherical::QUARTER;
    assert_eq!(boxes, common::SphericalBoxes { stereo_mode: Some(2), equi_bounds: Some([0, 0, q, q]), cbmp: None, mesh: None, v1: None });
    let first = |p: &std::path::Path, name: &str| {
        let png = d.join(name);
        let o = run(ff, &["-v", "error", "-y", "-i", common::p(p), "-frames:v", "1", common::p(&png)], &[]);
        assert!(o.status.success());
        png
    };
    let want = d.join("want.png");
    let o = common::defish(&["correct", "--stereo", common::p(&first(&whole, "in.png")), "-o", common::p(&want), "--circles", "160,160,158:480,160,150", "--size", "640x320"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let score = |a: &std::path::Path, b: &std::path::Path| {
        let (x, y) = (image::open(a).unwrap().to_rgb8(), image::open(b).unwrap().to_rgb8());
        assert_eq!(x.dimensions(), y.dimensions());
        let (xs, ys): (Vec<f64>, Vec<f64>) = x.as_raw().iter().zip(y.as_raw()).map(|(a, b)| (f64::from(*a), f64::from(*b))).unzip();
        psnr(&xs, &ys, &vec![true; xs.len()], 255.0)
    };
    let out0 = first(&vr, "out.png");
    let against_still = score(&out0, &want);
    let vr2 = d.join("vr2.mp4");
    let o = common::defish(&["video", "--stereo", common::p(&left), common::p(&right), "-o", common::p(&vr2), "--circles", "160,160,158:160,160,150", "--size", "640x320"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let files = score(&first(&vr2, "out2.png"), &out0);
    eprintln!("video --stereo: first frame {against_still:.1} dB against correct --stereo's; two files against one frame {files:.1} dB");
    assert!(against_still >= 38.0, "{against_still:.1} dB (40.1 measured)");
    assert!(files >= 44.0, "{files:.1} dB (46.2 measured)");
}

/// `defish video --dual` from a pair the camera wrote apart: two video tracks of one file
/// (`--tracks 0,1`) and two files, each with its own circle, give the sphere of the same frames
/// side by side in one clip but for the encoders' loss (46.7 dB measured; bar 44), every frame.
#[test]
fn video_dual_from_two_tracks_and_two_files() {
    let Some(ff) = ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let circles = (defish::model::Circle::new(160.0, 160.0, 158.0), defish::model::Circle::new(480.0, 160.0, 158.0));
    let still = d.join("dual.png");
    defish::synth::render_dual(640, 320, (&circles.0, &circles.1), 190.0, glam::DMat3::IDENTITY, &defish::synth::scene, glam::DVec3::ZERO).save(&still).unwrap();
    let make = |args: &[&str]| still_clip(ff, &still, "1", args);
    let (whole, tracks, front, back) = (d.join("whole.mp4"), d.join("tracks.mp4"), d.join("front.mp4"), d.join("back.mp4"));
    make(&["-c:v", "libx264", "-crf", "8", common::p(&whole)]);
    make(&["-filter_complex", "[0:v]crop=320:320:0:0[f];[0:v]crop=320:320:320:0[b]", "-map", "[f]", "-map", "[b]", "-c:v", "libx264", "-crf", "8", common::p(&tracks)]);
    make(&["-vf", "crop=320:320:0:0", "-c:v", "libx264", "-crf", "8", common::p(&front)]);
    make(&["-vf", "crop=320:320:320:0", "-c:v", "libx264", "-crf", "8", common::p(&back)]);
    let sphere = |inputs: &[&std::path::Path], extra: &[&str], name: &str| {
        let out = d.join(name);
        let mut args: Vec<&str> = vec!["video"];
        args.extend(inputs.iter().map(|p| common::p(p)));
        args.extend(["-o", common::p(&out), "--dual"]);
        args.extend(extra);
        let o = common::defish(&args);
        assert!(o.status.success(), "{args:?}: {}", common::stderr(&o));
        let png = d.join(format!("{name}.png"));
        assert!(run(ff, &["-v", "error", "-y", "-i", common::p(&out), "-frames:v", "1", common::p(&png)], &[]).status.success());
        let frames = run("ffprobe", &["-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0", common::p(&out)], &[]);
        assert_eq!(String::from_utf8_lossy(&frames.stdout).trim().trim_end_matches(','), "10", "{name}");
        image::open(png).unwrap().to_rgb8()
    };
    let want = sphere(&[&whole], &["--circles", "160,160,158:480,160,158"], "w.mp4");
    let own = ["--circles", "160,160,158:160,160,158"];
    for (name, got) in [("tracks", sphere(&[&tracks], &[&["--tracks", "0,1"][..], &own[..]].concat(), "t.mp4")), ("files", sphere(&[&front, &back], &own, "p.mp4"))] {
        let (x, y): (Vec<f64>, Vec<f64>) = got.as_raw().iter().zip(want.as_raw()).map(|(a, b)| (f64::from(*a), f64::from(*b))).unzip();
        let score = psnr(&x, &y, &vec![true; x.len()], 255.0);
        eprintln!("video --dual from {name}: {score:.1} dB against the clip of both side by side");
        assert!(score >= 44.0, "{name}: {score:.1} dB");
    }
    let o = common::defish(&["video", common::p(&whole), "-o", common::p(&d.join("x.mp4")), "--tracks", "0,1"]);
    assert_eq!(o.status.code(), Some(2), "--tracks needs --dual");
}
