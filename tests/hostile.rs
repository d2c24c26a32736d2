//! Hostile and careless input: absurd headers refused from the header within a
//! memory bound, pictures cut short refused, signals that stop cleanly, no command writing onto
//! its input, long names, standard input and pipes, y4m header errors that name their field,
//! options range-checked at parse time; and fuzzing of the picture, y4m header and calibration
//! file readers.

mod common;

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use defish::decode::{self, Budget};
use defish::model::Circle;
use defish::model::Projection;
use defish::setup::{LensChoice, ViewChoice};
use defish::synth;
use image::DynamicImage;
use proptest::prelude::*;

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

use common::{bin, defish, defish_in, p};

/// Exit status `code`, one `error:` line first that contains every needle, no panic.
fn refused(name: &str, o: &Output, code: i32, needles: &[&str]) {
    let e = err(o);
    assert_eq!(o.status.code(), Some(code), "{name}: exit status; stderr: {e}");
    assert!(e.starts_with("error:"), "{name}: stderr must start with 'error:': {e}");
    assert!(!e.contains("panicked") && !e.contains("memory allocation"), "{name}: {e}");
    for n in needles {
        assert!(e.contains(n), "{name}: message should name '{n}': {e}");
    }
}

/// A 160 x 120 picture of a 180° lens, circle (80, 60) r 55, as `in.png` in `dir`.
fn small_fisheye(dir: &Path) -> PathBuf {
    let input = dir.join("in.png");
    DynamicImage::from(synth::fisheye(160, 120, &Circle::new(80.0, 60.0, 55.0), 180.0)).save(&input).unwrap();
    input
}

/// Three frames of `picture` as `clip.mp4` in `dir` (H.264, 4:2:0), by `ffmpeg`.
fn small_clip(ffmpeg: &str, dir: &Path, picture: &Path) -> PathBuf {
    let clip = dir.join("clip.mp4");
    let o = Command::new(ffmpeg).args(["-v", "error", "-y", "-loop", "1", "-i", p(picture), "-frames:v", "3", "-c:v", "libx264", "-pix_fmt", "yuv420p", p(&clip)]).output().unwrap();
    assert!(o.status.success(), "{}", err(&o));
    clip
}

fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

fn png_chunk(out: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
    out.extend((data.len() as u32).to_be_bytes());
    let mut body = kind.to_vec();
    body.extend_from_slice(data);
    out.extend(&body);
    out.extend(crc32fast::hash(&body).to_be_bytes());
}

/// A PNG whose header claims `w × h` RGB pixels, with one short IDAT chunk: a few dozen bytes.
fn png_bomb(w: u32, h: u32) -> Vec<u8> {
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    png_chunk(&mut png, b"IHDR", &ihdr);
    // A stored (uncompressed) deflate block of ten zero bytes in a zlib wrapper.
    let idat = [0x78, 0x01, 0x01, 0x0A, 0x00, 0xF5, 0xFF, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x0A, 0x00, 0x01];
    png_chunk(&mut png, b"IDAT", &idat);
    png_chunk(&mut png, b"IEND", b"");
    png
}

fn small_jpeg() -> Vec<u8> {
    let img = synth::fisheye(160, 120, &Circle::new(80.0, 60.0, 55.0), 180.0);
    let mut out = Vec::new();
    DynamicImage::from(img).write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Jpeg).unwrap();
    out
}

/// A real JPEG with its frame header (SOF0) patched to claim `w × h`.
fn jpeg_bomb(w: u16, h: u16) -> Vec<u8> {
    let mut b = small_jpeg();
    let sof = b.windows(2).position(|x| x == [0xFF, 0xC0]).expect("baseline JPEG");
    b[sof + 5..sof + 7].copy_from_slice(&h.to_be_bytes());
    b[sof + 7..sof + 9].copy_from_slice(&w.to_be_bytes());
    b
}

/// Runs defish to its end and returns its output with its peak resident memory (KiB), as the
/// kernel counted it for this one child.
#[cfg(target_os = "linux")]
// The child is reaped by wait4 below, which also gives its resource usage.
#[allow(clippy::zombie_processes)]
fn run_measured(args: &[&str]) -> (Output, u64) {
    let mut child = Command::new(bin()).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let (mut out, mut errs) = (Vec::new(), Vec::new());
    child.stdout.take().unwrap().read_to_end(&mut out).unwrap();
    child.stderr.take().unwrap().read_to_end(&mut errs).unwrap();
    let mut status = 0;
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: the child is ours and not yet waited for; both pointers are to live locals.
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32, "wait4");
    use std::os::unix::process::ExitStatusExt;
    let status = std::process::ExitStatus::from_raw(status);
    (Output { status, stdout: out, stderr: errs }, usage.ru_maxrss as u64)
}

/// Items 1-3: header bombs and huge sizes are refused from the header, naming the size and the
/// limit, within 300 MiB; before this, the PNG aborted with a 30 GB allocation and the JPEG ran
/// for minutes at 9-12 GB.
#[cfg(target_os = "linux")]
#[test]
fn absurd_headers_are_refused_within_a_memory_bound() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let max = common::gpu().context().max_side();
    let files = [
        ("png 100000", "bomb.png", png_bomb(100_000, 100_000), "100000x100000"),
        ("jpeg 65500", "bomb.jpg", jpeg_bomb(65500, 65500), "65500x65500"),
    ];
    for (name, file, bytes, size) in &files {
        let input = d.join(file);
        std::fs::write(&input, bytes).unwrap();
        let out = d.join("out.png");
        // Stills larger than a texture are done in tiles: correct reads what detect reads.
        let limit = Budget::CPU.max_side.to_string();
        for cmd in ["correct", "detect"] {
            let args: Vec<&str> = if cmd == "correct" { vec![cmd, p(&input), "-o", p(&out)] } else { vec![cmd, p(&input)] };
            let (o, kib) = run_measured(&args);
            refused(&format!("{cmd} {name}"), &o, 1, &[size, &limit, file]);
            assert!(kib < 300 * 1024, "{cmd} {name}: peak memory {kib} KiB");
            eprintln!("{cmd} {name}: refused, peak {} MiB", kib / 1024);
        }
        assert!(!out.exists());
    }
    // A real picture past the limit (40000 px wide) names the limit, not a missing circle.
    let wide = d.join("wide.png");
    DynamicImage::ImageLuma8(image::ImageBuffer::new(40_000, 4)).save(&wide).unwrap();
    for args in [vec!["correct", p(&wide), "-o", p(&d.join("o.png"))], vec!["detect", p(&wide)]] {
        refused("40000 px", &defish(&args), 1, &["40000x4", "at most"]);
    }
    // Huge benchmark frames are refused before any is made; a huge synth canvas at parse time.
    refused("bench 100000", &defish(&["bench", "--sizes", "64,100000"]), 1, &["100000x100000", &max.to_string()]);
    for canvas in ["100000x100000", "65535x65535"] {
        let o = defish(&["synth", p(&d.join("s.png")), "--canvas", canvas]);
        refused(&format!("synth {canvas}"), &o, 2, &[canvas, "16384"]);
    }
    assert_eq!(listing(d), vec![d.join("bomb.jpg"), d.join("bomb.png"), wide]);
}

/// A large STMap is written with one copy of its floats in memory: encoded straight into its
/// file, not into memory first and then written.
#[cfg(target_os = "linux")]
#[test]
fn large_maps_are_written_from_one_copy() {
    let dir = tempfile::tempdir().unwrap();
    // 4000 x 4000 x 3 floats: 183 MiB.
    for file in ["m.tif", "m.exr"] {
        let out = dir.path().join(file);
        let (o, kib) = run_measured(&["map", "-o", p(&out), "--source-size", "64x48", "--circle", "32,24,20", "--size", "4000x4000"]);
        assert!(o.status.success(), "{}", err(&o));
        // Measured 356 MiB (the GPU driver's own included); 472 (EXR) and 500 (TIFF) with the
        // encoded file held in memory as well.
        assert!(kib < 400 * 1024, "{file}: peak memory {} MiB", kib / 1024);
        eprintln!("{file}: peak {} MiB", kib / 1024);
    }
}

/// A JPEG cut in half (and PNG and TIFF files cut short) is an error naming the file,
/// for `correct` and `detect`, not a picture with a grey lower half.
#[test]
fn pictures_cut_short_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let img: DynamicImage = synth::fisheye(300, 200, &Circle::new(150.0, 100.0, 95.0), 180.0).into();
    for ext in ["jpg", "png", "tif"] {
        let whole = d.join(format!("whole.{ext}"));
        img.save(&whole).unwrap();
        let bytes = std::fs::read(&whole).unwrap();
        let half = d.join(format!("half.{ext}"));
        std::fs::write(&half, &bytes[..bytes.len() / 2]).unwrap();
        let out = d.join("out.png");
        let o = defish(&["correct", p(&half), "-o", p(&out), "--circle", "150,100,95"]);
        refused(&format!("correct half.{ext}"), &o, 1, &[&format!("half.{ext}: image data ends early")]);
        refused(&format!("detect half.{ext}"), &defish(&["detect", p(&half)]), 1, &["image data ends early"]);
        assert!(!out.exists());
        // The whole file still goes through.
        let o = defish(&["correct", p(&whole), "-o", p(&out), "--circle", "150,100,95"]);
        assert!(o.status.success(), "whole.{ext}: {}", err(&o));
        std::fs::remove_file(&out).unwrap();
    }
}

/// Sends `sig` to a running child.
fn kill(pid: u32, sig: &str) {
    let s = Command::new("kill").args([&format!("-{sig}"), &pid.to_string()]).status().unwrap();
    assert!(s.success());
}

/// SIGINT, SIGTERM, SIGHUP (a closed terminal) or SIGUSR1 while `correct` writes its
/// output: exit 128 + the signal's number with one `error:` line, and neither the output nor
/// the hidden temporary file is left (SIGHUP and SIGUSR1 left the temporary file before).
#[test]
fn signals_during_correct_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("in.png");
    DynamicImage::from(synth::fisheye(200, 200, &Circle::new(100.0, 100.0, 98.0), 180.0)).save(&input).unwrap();
    for (sig, code) in [("INT", 130), ("TERM", 143), ("HUP", 129), ("USR1", 138)] {
        let out = d.join("big.tif");
        // A large output, so that the temporary file exists for a while as it is written
        // (a 6000x6000 TIFF: about 0.6 s on lavapipe, after 0.7 s of correcting).
        let mut child = Command::new(bin())
            .args(["correct", p(&input), "-o", p(&out), "--circle", "100,100,98", "--size", "6000x6000"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let tmp = loop {
            if let Some(t) = listing(d).into_iter().find(|f| f.to_string_lossy().ends_with(".tmp")) {
                break t;
            }
            assert!(child.try_wait().unwrap().is_none(), "finished before the temporary file was seen");
            assert!(start.elapsed() < Duration::from_secs(120), "no temporary file appeared");
            std::thread::sleep(Duration::from_millis(2));
        };
        kill(child.id(), sig);
        let o = child.wait_with_output().unwrap();
        let e = err(&o);
        assert_eq!(o.status.code(), Some(code), "SIG{sig}: {e}");
        assert_eq!(e.lines().count(), 1, "one line: {e}");
        assert!(e.starts_with(&format!("error: interrupted by SIG{sig}")), "{e}");
        assert!(!tmp.exists(), "SIG{sig} left {}", tmp.display());
        assert!(!out.exists(), "SIG{sig} left a partial output");
        assert_eq!(listing(d), vec![input.clone()]);
    }
}

/// SIGINT while a stream is flowing: exit 130, and the output is whole frames only
/// (before, 8 of 35 tries ended inside a frame). Repeated at different moments.
#[test]
fn sigint_during_a_stream_keeps_whole_frames() {
    let (w, h, ow, oh) = (256usize, 256usize, 1024usize, 1024usize);
    let frame_out = ow * oh * 3;
    for attempt in 0..6 {
        let mut child = Command::new(bin())
            .args(["stream", "--size", "256x256", "--pix-fmt", "rgb24", "--circle", "128,128,127", "--out-size", "1024x1024"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let feeder = std::thread::spawn(move || {
            let frame: Vec<u8> = (0..w * h * 3).map(|i| (i % 253) as u8).collect();
            for _ in 0..2000 {
                if stdin.write_all(&frame).is_err() {
                    break;
                }
            }
        });
        let mut stdout = child.stdout.take().unwrap();
        let mut got = Vec::new();
        let mut buf = vec![0u8; 1 << 16];
        // Read a few frames and a little more, then interrupt while frames are being written.
        let stop_at = frame_out * (2 + attempt) + 1000 * attempt;
        while got.len() < stop_at {
            let n = stdout.read(&mut buf).unwrap();
            assert!(n > 0, "stream ended early: {}", err(&child.wait_with_output().unwrap()));
            got.extend_from_slice(&buf[..n]);
        }
        kill(child.id(), "INT");
        stdout.read_to_end(&mut got).unwrap();
        let o = child.wait_with_output().unwrap();
        feeder.join().unwrap();
        let e = err(&o);
        assert_eq!(o.status.code(), Some(130), "attempt {attempt}: {e}");
        assert!(e.starts_with("error: interrupted by SIGINT"), "{e}");
        assert_eq!(got.len() % frame_out, 0, "attempt {attempt}: {} bytes is not whole frames of {frame_out}", got.len());
    }
}

/// No command writes onto one of its inputs, however the output path names it (the
/// same path, through a symbolic link, through `..`, a hard link); the input is unchanged.
#[test]
fn no_command_writes_onto_its_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("sub")).unwrap();
    let input = small_fisheye(d);
    let before = std::fs::read(&input).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&input, d.join("link.png")).unwrap();
    std::fs::hard_link(&input, d.join("hard.png")).unwrap();
    let names = [p(&input).to_owned(), p(&d.join("sub/../in.png")).to_owned(), p(&d.join("link.png")).to_owned(), p(&d.join("hard.png")).to_owned()];
    for out in &names {
        let o = defish(&["detect", p(&input), "--overlay", out]);
        refused(&format!("detect --overlay {out}"), &o, 1, &["is the input"]);
        let o = defish(&["correct", p(&input), "-o", out, "--circle", "80,60,55"]);
        refused(&format!("correct -o {out}"), &o, 1, &["is the input"]);
        assert_eq!(std::fs::read(&input).unwrap(), before, "{out}: the input changed");
    }
    // The input read through the link, written to a new name, works.
    let o = defish(&["detect", p(&d.join("link.png")), "--overlay", p(&d.join("ov.png"))]);
    assert!(o.status.success(), "{}", err(&o));
}

/// An output name of 245 (and 255) bytes works: the temporary name is shortened.
#[test]
fn long_output_names_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = small_fisheye(d);
    for len in [245, 255] {
        let out = d.join(format!("{}.png", "n".repeat(len - 4)));
        let o = defish(&["correct", p(&input), "-o", p(&out), "--circle", "80,60,55"]);
        assert!(o.status.success(), "{len}: {}", err(&o));
        assert!(image::open(&out).is_ok());
        let o = defish(&["detect", p(&input), "--overlay", p(&out)]);
        assert!(o.status.success(), "overlay {len}: {}", err(&o));
    }
}

/// `-` reads standard input and, with --format, writes standard output; pipes are read
/// as streams; `/dev/zero` is refused as what it is.
#[test]
fn standard_input_and_pipes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("in.png");
    let img: DynamicImage = synth::fisheye(200, 150, &Circle::new(100.0, 75.0, 70.0), 180.0).into();
    img.save(&input).unwrap();
    let bytes = std::fs::read(&input).unwrap();
    let file_out = d.join("file.png");
    let o = defish(&["correct", p(&input), "-o", p(&file_out), "--circle", "100,75,70"]);
    assert!(o.status.success(), "{}", err(&o));
    let want = image::open(&file_out).unwrap().to_rgb8();

    // stdin to a file, and stdin to stdout, give the same picture as the file did.
    let out = d.join("stdin.png");
    let o = defish_in(&["correct", "-", "-o", p(&out), "--circle", "100,75,70"], &bytes);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(image::open(&out).unwrap().to_rgb8(), want);
    let o = defish_in(&["correct", "-", "-o", "-", "--format", "png", "--circle", "100,75,70"], &bytes);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(image::load_from_memory(&o.stdout).unwrap().to_rgb8(), want);
    // A pipe named by a path (what `<(cat in.png)` hands over), and detection from stdin.
    #[cfg(target_os = "linux")]
    {
        let o = defish_in(&["correct", "/dev/stdin", "-o", p(&d.join("pipe.png")), "--circle", "100,75,70"], &bytes);
        assert!(o.status.success(), "{}", err(&o));
        assert_eq!(image::open(d.join("pipe.png")).unwrap().to_rgb8(), want);
        let o = defish(&["detect", "/dev/zero"]);
        refused("/dev/zero", &o, 1, &["/dev/zero", "not an image"]);
    }
    let o = defish_in(&["detect", "-", "--json"], &bytes);
    assert!(o.status.success(), "{}", err(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("\"radius\""));
    let o = defish_in(&["detect", "-"], b"");
    refused("empty stdin", &o, 1, &["standard input is empty"]);
    let o = defish(&["correct", p(&input), "-o", "-", "--circle", "100,75,70"]);
    refused("-o - without --format", &o, 2, &["--format"]);
}

/// Every y4m header error names the field and its value; an invalid interlace tag is
/// refused instead of copied into the output.
#[test]
fn y4m_header_errors_name_the_field() {
    let frame = [16u8; 64 * 48 * 3 / 2];
    for (header, needles) in [
        ("YUV4MPEG2 W0 H48 F25:1", &["W", "'0'"][..]),
        ("YUV4MPEG2 W64 F25:1", &["no H"]),
        ("YUV4MPEG2 W64 H48 F25:1 C420jpeg\r", &["CR LF"]),
        ("YUV4MPEG2 W64 H48 F25:1 Iq", &["I", "'q'"]),
        ("YUV4MPEG2 W64 H48 F25:x", &["F", "'25:x'"]),
    ] {
        let mut input = format!("{header}\nFRAME\n").into_bytes();
        input.extend_from_slice(&frame);
        let o = defish_in(&["stream", "--format", "y4m", "--circle", "32,24,22"], &input);
        refused(header, &o, 1, needles);
        assert!(o.stdout.is_empty(), "{header}: wrote output");
    }
}

/// Options are range-checked at parse time (exit 2), and where a benchmark writes is
/// checked before it runs.
#[test]
fn options_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = small_fisheye(d);
    let s = p(&d.join("s.png")).to_owned();
    let o = p(&d.join("o.png")).to_owned();
    for (name, args, needle) in [
        ("vignette nan", vec!["synth", &s, "--vignette", "nan"], "vignette"),
        ("vignette 2", vec!["synth", &s, "--vignette", "2"], "vignette"),
        ("noise -1", vec!["synth", &s, "--noise", "-1"], "noise"),
        ("noise inf", vec!["synth", &s, "--noise", "inf"], "noise"),
        ("plot png", vec!["bench", "--sizes", "64", "--plot", "x.png"], "svg"),
        ("bench side 8", vec!["bench", "--sizes", "8"], "16 px"),
        ("y4m with --size", vec!["stream", "--format", "y4m", "--size", "64x48"], "--size"),
        ("huge radius", vec!["correct", p(&input), "-o", &o, "--circle", "200,150,1e308"], "circle"),
        ("huge centre", vec!["correct", p(&input), "-o", &o, "--circle", "1e300,150,10"], "circle"),
        ("format against extension", vec!["correct", p(&input), "-o", &o, "--format", "jpg", "--circle", "80,60,55"], "--format"),
    ] {
        refused(name, &defish(&args), 2, &[needle]);
    }
    // A JSON path that is a folder, or in a folder that does not exist, fails at once: nothing
    // is measured (the table would be on stdout).
    for path in [p(d).to_owned(), p(&d.join("no/such/b.json")).to_owned()] {
        let o = defish(&["bench", "--sizes", "64", "--json", &path]);
        refused("bench --json", &o, 1, &[&path]);
        assert!(o.stdout.is_empty(), "measured before checking {path}");
    }
    assert_eq!(listing(d), vec![input]);
}

/// An output that cannot be written is said before any work, naming the path the user gave
/// (not a temporary file's): a folder that does not exist, for `correct`, `detect --overlay`
/// and `video`; a clip with no extension or a folder named that is not there; and where ffmpeg
/// itself refuses the output (an extension it has no container for, an encoder it lacks),
/// ffmpeg's reason, not the broken pipe it leaves behind. Nothing is written.
#[test]
fn outputs_that_cannot_be_written_are_said_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = small_fisheye(d);
    let missing = p(&d.join("no/o.png")).to_owned();
    let o = defish(&["correct", p(&input), "-o", &missing, "--circle", "80,60,55"]);
    refused("correct into a missing folder", &o, 1, &[&missing, "does not exist"]);
    let o = defish(&["detect", p(&input), "--overlay", &missing]);
    refused("an overlay into a missing folder", &o, 1, &[&missing, "does not exist"]);
    let mut want = vec![input.clone()];
    if let Some(ff) = common::ffmpeg() {
        let clip = small_clip(ff, d, &input);
        want.insert(0, clip.clone());
        let video = |out: &str, more: &[&str]| {
            let mut args = vec!["video", p(&clip), "-o", out, "--circle", "80,60,55"];
            args.extend_from_slice(more);
            defish(&args)
        };
        let mp4 = p(&d.join("no/o.mp4")).to_owned();
        refused("a clip into a missing folder", &video(&mp4, &[]), 1, &[&mp4, "does not exist"]);
        let bare = p(&d.join("o")).to_owned();
        refused("a clip with no extension", &video(&bare, &[]), 2, &[&bare, "no extension"]);
        let folder = format!("{}/", d.join("clips").display());
        refused("a folder that is not there", &video(&folder, &[]), 2, &[&folder, "make it first"]);
        let xyz = p(&d.join("o.xyz")).to_owned();
        let o = video(&xyz, &[]);
        refused("a container ffmpeg lacks", &o, 1, &["ffmpeg's encoder stopped", &xyz]);
        assert!(!err(&o).contains(".defish-video-") && !err(&o).contains("Broken pipe"), "{}", err(&o));
        let o = video(p(&d.join("o.mp4")), &["--encoder", "no-such-encoder"]);
        refused("an encoder ffmpeg lacks", &o, 1, &["ffmpeg's encoder stopped", "no-such-encoder"]);
        assert!(!err(&o).contains("Broken pipe"), "{}", err(&o));
    }
    assert_eq!(listing(d), want, "nothing written");
}

/// What ffmpeg cannot read is said as ffmpeg's reason: `--tracks` naming a video track the
/// file does not have is refused before anything runs, and a decoder that stops (a stand-in
/// ffmpeg that fails as a decoder and encodes as the real one) is named with its words, not
/// as the empty stream it leaves. Where defish stops the job (no circle on the first frame), its
/// reason alone, not the broken pipes that leaves the two ffmpeg. Nothing is written.
#[test]
fn video_says_why_ffmpeg_cannot_read_an_input() {
    let Some(ff) = common::ffmpeg() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = small_fisheye(d);
    let clip = small_clip(ff, d, &input);
    let out = p(&d.join("out.mp4")).to_owned();
    let o = defish(&["video", p(&clip), "-o", &out, "--dual", "--tracks", "0,1"]);
    refused("a track the clip lacks", &o, 2, &["--tracks 0,1", "has 1 video track"]);
    let full = d.join("full.mp4");
    let o = Command::new(ff).args(["-v", "error", "-y", "-f", "lavfi", "-i", "testsrc=size=160x120:rate=10", "-t", "0.5", "-c:v", "libx264", "-pix_fmt", "yuv420p", p(&full)]).output().unwrap();
    assert!(o.status.success(), "{}", err(&o));
    let o = defish(&["video", p(&full), "-o", &out, "--fov", "190"]);
    refused("no circle on the first frame", &o, 1, &["no image circle found on the first frame"]);
    assert!(!err(&o).contains("Broken pipe") && !err(&o).contains("decoder said"), "{}", err(&o));
    std::fs::remove_file(&full).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let path = std::env::var_os("PATH").unwrap();
        let real = |name: &str| std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file()).unwrap();
        let tools = d.join("tools");
        std::fs::create_dir(&tools).unwrap();
        let fake = tools.join("ffmpeg");
        let script = format!("#!/bin/sh\ncase \" $* \" in *\" -i - \"*) exec '{}' \"$@\";; esac\necho 'clip.mp4: a damaged frame at 0.2 s' >&2\nexit 1\n", real("ffmpeg").display());
        std::fs::write(&fake, script).unwrap();
        std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
        std::os::unix::fs::symlink(real("ffprobe"), tools.join("ffprobe")).unwrap();
        let o = Command::new(bin()).args(["video", p(&clip), "-o", &out, "--circle", "80,60,55"]).env("PATH", &tools).output().unwrap();
        refused("a decoder that stops", &o, 1, &["ffmpeg's decoder stopped: clip.mp4: a damaged frame at 0.2 s"]);
        assert_eq!(err(&o).lines().count(), 1, "{}", err(&o));
        std::fs::remove_dir_all(&tools).unwrap();
    }
    assert_eq!(listing(d), vec![clip, input], "nothing written");
}

/// Mutates bytes of a small encoded picture.
fn mutate(mut bytes: Vec<u8>, edits: &[(usize, u8)], cut: Option<usize>) -> Vec<u8> {
    for &(at, v) in edits {
        let n = bytes.len();
        bytes[at % n] = v;
    }
    if let Some(c) = cut {
        bytes.truncate(c % (bytes.len() + 1));
    }
    bytes
}

fn seeds() -> &'static [Vec<u8>; 3] {
    static SEEDS: std::sync::OnceLock<[Vec<u8>; 3]> = std::sync::OnceLock::new();
    SEEDS.get_or_init(|| {
        let img: DynamicImage = synth::fisheye(48, 32, &Circle::new(24.0, 16.0, 15.0), 180.0).into();
        let enc = |f| {
            let mut out = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut out), f).unwrap();
            out
        };
        [enc(image::ImageFormat::Png), enc(image::ImageFormat::Jpeg), enc(image::ImageFormat::Tiff)]
    })
}

/// Calibration files of each format `--calib` reads (made-up lenses of a 640x480 camera).
const CALIBRATIONS: [&str; 6] = [
    "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 262.5, 0.4, 318.2, 0., 262.1, 241.7, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ 0.021, -0.0043, 0.0012, -0.0002 ]\n",
    "<?xml version=\"1.0\"?>\n<opencv_storage>\n<image_width>640</image_width>\n<image_height>480</image_height>\n<camera_matrix type_id=\"opencv-matrix\">\n  <rows>3</rows>\n  <cols>3</cols>\n  <dt>d</dt>\n  <data>\n    262.5 0. 318.2 0. 262.1 241.7 0. 0. 1.</data></camera_matrix>\n<distortion_coefficients type_id=\"opencv-matrix\">\n  <rows>4</rows>\n  <cols>1</cols>\n  <dt>d</dt>\n  <data>\n    0.021 -0.0043 0.0012 -0.0002</data></distortion_coefficients>\n</opencv_storage>\n",
    "cam0:\n  camera_model: pinhole\n  distortion_model: equidistant\n  distortion_coeffs: [0.021, -0.0043, 0.0012, -0.0002]\n  intrinsics: [262.5, 262.1, 318.2, 241.7]\n  resolution: [640, 480]\n",
    "cam0:\n  camera_model: ds\n  distortion_model: none\n  intrinsics: [-0.18, 0.61, 171.3, 171.0, 318.2, 241.7]\n  resolution: [640, 480]\n",
    "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world\n\n4 -170.2 0.000000e+00 1.31e-03 -2.2e-07 \n\n#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam\n\n5 255.1 160.3 -8.7 12.2 3.1 \n\n#center: \"row\" and \"column\", starting from 0 (C convention)\n\n241.7 318.2\n\n#affine parameters \"c\", \"d\", \"e\"\n\n1.000 0.000 0.000\n\n#image size: \"height\" and \"width\"\n\n480 640\n",
    "image:\n  width: 640\n  height: 480\nparameter:\n  c: 1.0\n  d: 0.0\n  e: 0.0\n  cx: 318.2\n  cy: 241.7\n  coefficients:\n    projection: [255.1, 160.3, -8.7, 12.2, 3.1]\n    unprojection: [-170.2, 0.0, 1.31e-03, -2.2e-07]\n",
];

/// The fuzzing's seeds are whole lenses: each is read as its format, looks ahead through its
/// principal point and sees a good part of its latlong view.
#[test]
fn calibration_seeds_are_read() {
    let formats = ["OpenCV YAML", "OpenCV XML", "kalibr camchain", "kalibr camchain", "OCamCalib", "OCamCalib YAML"];
    for (text, format) in CALIBRATIONS.iter().zip(formats) {
        let calib = defish::calib::parse(text, None, "seed".as_ref()).unwrap();
        assert_eq!((calib.format, calib.size), (format, Some((640, 480))));
        let lens = LensChoice::Calibrated { calib, fov_deg: None };
        let view = ViewChoice { projection: Projection::Latlong, hfov_deg: None, vfov_deg: None, yaw_pitch_roll: [0.0; 3], size: Some((24, 12)), fit: None };
        let m = defish::setup::mapping(&lens, &view, None, 640, 480).unwrap();
        let seen = (0..12).flat_map(|k| (0..24).map(move |c| (c, k))).filter(|&(c, k)| m.source_in(glam::DVec2::new(f64::from(c) + 0.5, f64::from(k) + 0.5), 640, 480).is_some()).count();
        // 76 (Kannala-Brandt, whose latlong spans 360°) to 172 of the 288 pixels.
        assert!(seen >= 60, "{format}: {seen} of 288 output pixels see the picture");
        // Straight ahead is the principal point, (318.2, 241.7) as the files give it.
        let ahead = m.source_in(glam::DVec2::new(12.0, 6.0), 640, 480).unwrap();
        assert!((ahead - glam::DVec2::new(318.7, 242.2)).length() < 1e-6, "{format}: {ahead}");
    }
}

/// What a careless or hostile file puts where a number should be.
const NOT_NUMBERS: [&str; 16] =
    ["nan", ".nan", "inf", "-.inf", "1e308", "-1e308", "0", "-0", "1e-320", "18446744073709551617", "x", "", "[]", "{", "*a", "&a 1"];

proptest! {
    // A case takes tens of microseconds; most mutations break a file early, so many cases.
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    /// The calibration reader on mutated files of every format (numbers replaced by absurd or
    /// broken values, lines dropped or repeated, files cut anywhere), and the lens it gives
    /// taken through the f64 chain: never a panic, and a lens it takes gives finite source
    /// positions or none (never NaN where the fill belongs).
    #[test]
    fn calibration_reader_survives_mutations(
        which in 0usize..6,
        edits in prop::collection::vec((any::<usize>(), 0usize..NOT_NUMBERS.len()), 1..5),
        lines in prop::collection::vec((any::<usize>(), any::<bool>()), 0..2),
        cut in prop::option::weighted(0.1, any::<usize>()),
    ) {
        let mut text = CALIBRATIONS[which].to_string();
        for (at, v) in edits {
            // The numbers: runs of digits, '.', 'e', '-' and '+' that hold a digit.
            let part = |c: char| c.is_ascii_digit() || matches!(c, '.' | 'e' | '-' | '+');
            let numbers: Vec<(usize, usize)> = text
                .char_indices()
                .filter(|&(i, c)| part(c) && !text[..i].ends_with(part))
                .map(|(i, _)| (i, text[i..].find(|c: char| !part(c)).map_or(text.len(), |e| i + e)))
                .filter(|&(i, end)| text[i..end].contains(|c: char| c.is_ascii_digit()))
                .collect();
            if numbers.is_empty() {
                break;
            }
            let (i, end) = numbers[at % numbers.len()];
            text.replace_range(i..end, NOT_NUMBERS[v]);
        }
        for (at, repeat) in lines {
            let mut l: Vec<&str> = text.lines().collect();
            let k = at % l.len().max(1);
            if l.is_empty() {
                break;
            }
            if repeat { l.insert(k, l[k]); } else { l.remove(k); }
            text = l.join("\n");
        }
        if let Some(c) = cut {
            let c = c % (text.len() + 1);
            text.truncate((0..=c).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0));
        }
        match defish::calib::parse(&text, None, "fuzz".as_ref()) {
            Err(e) => prop_assert!(matches!(e, defish::Error::Calibration { ref what, .. } if !what.is_empty()), "{e}"),
            Ok(calib) => {
                let format = calib.format;
                let lens = LensChoice::Calibrated { calib, fov_deg: None };
                let view = ViewChoice { projection: Projection::Latlong, hfov_deg: None, vfov_deg: None, yaw_pitch_roll: [0.0; 3], size: Some((24, 12)), fit: None };
                if let Ok(m) = defish::setup::mapping(&lens, &view, None, 640, 480) {
                    for (c, k) in [(0.5, 0.5), (12.0, 6.0), (23.5, 11.5), (3.2, 9.7)] {
                        if let Some(p) = m.source_position(glam::DVec2::new(c, k)) {
                            prop_assert!(p.is_finite(), "{format}: {p} at ({c}, {k})");
                        }
                    }
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// The picture reader on mutated PNG, JPEG and TIFF files (bytes of the header region
    /// changed, sizes made absurd, files cut anywhere): never a panic, and whatever decodes is
    /// within the budget and the size its header claimed.
    #[test]
    fn picture_reader_survives_mutations(
        which in 0usize..3,
        edits in prop::collection::vec((0usize..200, any::<u8>()), 1..6),
        cut in prop::option::of(any::<usize>()),
    ) {
        let bytes = mutate(seeds()[which].clone(), &edits, cut);
        let budget = Budget::gpu(4096);
        if let Ok(enc) = decode::read_from("fuzz".into(), &mut &bytes[..], budget) {
            prop_assert!(enc.header.width <= 4096 && enc.header.height <= 4096);
            if let Ok(img) = enc.decode() {
                prop_assert_eq!((img.width(), img.height()), (enc.header.width, enc.header.height));
            }
        }
    }

    /// The y4m header reader on random lines made of header-like pieces: never a panic; a
    /// header it takes has positive sizes, and an error names something.
    #[test]
    fn y4m_header_reader_survives_mutations(
        fields in prop::collection::vec(
            prop_oneof![
                Just("W64".to_string()), Just("H48".to_string()), Just("C420jpeg".to_string()),
                "[WHFAICX][0-9:a-z\\-\\r]{0,8}", "[ -~]{0,6}",
            ],
            0..8,
        ),
    ) {
        let line = format!("YUV4MPEG2 {}", fields.join(" "));
        match defish::y4m_header::parse(line.as_bytes()) {
            Ok(h) => prop_assert!(h.width > 0 && h.height > 0),
            Err(e) => prop_assert!(matches!(e, defish::Error::StreamHeader(ref what) if !what.is_empty()), "{e}"),
        }
        let mut input = format!("{line}\n").into_bytes();
        let _ = defish::y4m_header::read_line(&mut &input[..]);
        input.truncate(input.len() / 2);
        let _ = defish::y4m_header::read_line(&mut &input[..]);
    }
}

/// SIGINT halfway through `defish video`: exit 130 with one `error:` line, no output and no
/// temporary file left beside it, and neither ffmpeg child still running a moment later.
#[test]
fn sigint_during_a_video_leaves_nothing() {
    if common::ffmpeg().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let still = d.join("in.png");
    synth::fisheye(640, 640, &Circle::new(320.0, 320.0, 318.0), 190.0).save(&still).unwrap();
    let clip = d.join("clip.mp4");
    let o = Command::new("ffmpeg").args(["-v", "error", "-y", "-loop", "1", "-i", p(&still), "-t", "20", "-r", "25", "-c:v", "libx264", "-preset", "ultrafast", "-pix_fmt", "yuv420p", p(&clip)]).output().unwrap();
    assert!(o.status.success(), "{}", err(&o));
    let out_dir = d.join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let out = out_dir.join("out.mp4");
    let child = Command::new(bin()).args(["video", p(&clip), "-o", p(&out), "--circle", "320,320,318", "--fov", "190"]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    // Halfway: the temporary output exists and grows.
    let start = Instant::now();
    while std::fs::read_dir(&out_dir).unwrap().next().is_none() && start.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(800));
    kill(child.id(), "INT");
    let o = child.wait_with_output().unwrap();
    let e = err(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(e.starts_with("error: interrupted by SIGINT"), "{e}");
    std::thread::sleep(Duration::from_millis(1500));
    let left: Vec<String> = std::fs::read_dir(&out_dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    // No ffmpeg still reading this clip.
    let survivors: Vec<String> = std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| std::fs::read(e.ok()?.path().join("cmdline")).ok())
        .map(|c| String::from_utf8_lossy(&c).replace('\0', " "))
        .filter(|c| c.starts_with("ffmpeg") && c.contains(p(&clip)))
        .collect();
    assert!(survivors.is_empty(), "still running: {survivors:?}");
}
