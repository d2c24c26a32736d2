//! Helpers shared by the integration tests: one GPU device for all tests, random inputs,
//! image comparison and failure artefacts.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use defish::{AdapterPreference, Context, Remapper};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The binary under test: `DEFISH_BIN` where set (to run a test against another build, as when
/// checking that a new test fails on the build before), else the one cargo built.
pub fn bin() -> String {
    std::env::var("DEFISH_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_defish").to_owned())
}

/// Runs `defish ARGS` and returns what it did.
pub fn defish(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("run defish")
}

/// Runs `defish ARGS` with `input` on its standard input.
pub fn defish_in(args: &[&str], input: &[u8]) -> Output {
    run(&bin(), args, input)
}

/// A command's standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A path as a command-line argument.
pub fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// The folder of real photographs `../shared/fixtures/NAME` (`real`, `real-more`), where it is
/// present: absent, the test is skipped with the reason printed, and fails in CI, which has it.
pub fn fixtures(name: &str) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures").join(name);
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(std::env::var_os("CI").is_none(), "CI has the fixtures, but {} is absent", dir.display());
    eprintln!("skipped: {} is absent (the real photographs are not in the repository)", dir.display());
    None
}

/// The remapper on the adapter the tests run on (lavapipe in CI), made once.
pub fn gpu() -> &'static Remapper {
    static GPU: OnceLock<Remapper> = OnceLock::new();
    GPU.get_or_init(|| {
        let ctx = Context::new(AdapterPreference::Auto).expect("a GPU adapter (make test installs lavapipe)");
        Remapper::new(&ctx).expect("remap pipeline")
    })
}

/// Runs `cmd` with `input` on its standard input (fed from a thread, so that a large input
/// cannot deadlock against a full output pipe) and returns its output.
pub fn run(cmd: &str, args: &[&str], input: &[u8]) -> std::process::Output {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new(cmd)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{cmd}: {e}"));
    let mut stdin = child.stdin.take().unwrap();
    let data = input.to_vec();
    let feeder = std::thread::spawn(move || {
        let _ = stdin.write_all(&data);
    });
    let out = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    out
}

/// A fresh seed, printed so that a failure can be replayed with `DEFISH_SEED`.
pub fn rng(test: &str) -> ChaCha8Rng {
    let seed = std::env::var("DEFISH_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| rand::rng().random::<u64>());
    eprintln!("{test}: seed {seed} (replay with DEFISH_SEED={seed})");
    ChaCha8Rng::seed_from_u64(seed)
}

/// Random content: smooth gradients with per-pixel noise on top, every channel independent.
pub fn random_image<T: Copy>(
    rng: &mut impl Rng,
    w: u32,
    h: u32,
    channels: usize,
    max: f64,
    cast: impl Fn(f64) -> T,
) -> Vec<T> {
    let freq: Vec<(f64, f64, f64)> = (0..channels)
        .map(|_| (rng.random_range(0.01..0.2), rng.random_range(0.01..0.2), rng.random_range(0.0..6.3)))
        .collect();
    let mut out = Vec::with_capacity(w as usize * h as usize * channels);
    for j in 0..h {
        for i in 0..w {
            for &(fx, fy, ph) in freq.iter() {
                let smooth = 0.5 + 0.35 * (f64::from(i) * fx + f64::from(j) * fy + ph).sin();
                let noise: f64 = rng.random_range(-0.15..0.15);
                out.push(cast(((smooth + noise).clamp(0.0, 1.0) * max).round()));
            }
        }
    }
    out
}

/// How two images of the same shape differ, sample by sample.
#[derive(Debug)]
pub struct Diff {
    /// Pixels (all channels) that are identical, as a fraction.
    pub identical: f64,
    /// Pixels whose every channel is within `tol`, as a fraction.
    pub within: f64,
    /// The largest difference of any sample.
    pub max: f64,
}

pub fn diff<T: Copy + Into<f64>>(a: &[T], b: &[T], channels: usize, tol: f64) -> Diff {
    assert_eq!(a.len(), b.len());
    let (mut same, mut within, mut max) = (0usize, 0usize, 0f64);
    let n = a.len() / channels;
    for (pa, pb) in a.chunks_exact(channels).zip(b.chunks_exact(channels)) {
        let d = pa
            .iter()
            .zip(pb)
            .map(|(&x, &y)| (x.into() - y.into()).abs())
            .fold(0.0, f64::max);
        same += usize::from(d == 0.0);
        within += usize::from(d <= tol);
        max = max.max(d);
    }
    Diff { identical: same as f64 / n as f64, within: within as f64 / n as f64, max }
}

/// Peak signal-to-noise ratio of `a` against `b` over the samples where `mask` holds.
pub fn psnr(a: &[f64], b: &[f64], mask: &[bool], peak: f64) -> f64 {
    let (mut se, mut n) = (0.0, 0usize);
    for ((x, y), &m) in a.iter().zip(b).zip(mask) {
        if m {
            se += (x - y) * (x - y);
            n += 1;
        }
    }
    assert!(n > 0, "empty mask");
    let mse = se / n as f64;
    if mse == 0.0 { f64::INFINITY } else { 10.0 * (peak * peak / mse).log10() }
}

/// A folder for a test's artefacts (written only on failure), under target/.
pub fn artefacts(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(test);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes the actual, expected and difference images (8-bit RGBA) next to each other.
pub fn dump_rgba8(test: &str, w: u32, h: u32, actual: &[u8], expected: &[u8]) -> PathBuf {
    let dir = artefacts(test);
    let diff: Vec<u8> = actual
        .iter()
        .zip(expected)
        .enumerate()
        .map(|(i, (&a, &e))| if i % 4 == 3 { 255 } else { (a.abs_diff(e)).saturating_mul(32) })
        .collect();
    for (name, data) in [("actual", actual), ("expected", expected), ("diff", &diff[..])] {
        image::RgbaImage::from_raw(w, h, data.to_vec())
            .unwrap()
            .save(dir.join(format!("{name}.png")))
            .unwrap();
    }
    dir
}

/// lensfun's database where it is installed (Debian's liblensfun-data-v1): absent, the test is
/// skipped with the reason printed, and fails in CI, which installs it.
pub fn lensfun_installed() -> bool {
    if Path::new("/usr/share/lensfun/version_1").is_dir() || std::env::var_os("LENSFUN_DB").is_some() {
        return true;
    }
    assert!(std::env::var_os("CI").is_none(), "CI installs liblensfun-data-v1, but /usr/share/lensfun/version_1 is absent");
    eprintln!("skipped: lensfun's database is not installed (apt-get install liblensfun-data-v1)");
    false
}

/// An EXIF block (little-endian TIFF) with `Make`, `Model` and, in its EXIF IFD,
/// `FocalLength` (mm) and `LensModel`.
pub fn exif_block(make: &str, model: &str, lens: &str, focal: f64) -> Vec<u8> {
    // IFD0 at 8: 3 entries; the EXIF IFD after it: 2 entries; then the values.
    let (ifd0, exif_ifd): (u32, u32) = (8, 8 + 2 + 3 * 12 + 4);
    let mut data_at = exif_ifd + 2 + 2 * 12 + 4;
    let mut data: Vec<u8> = Vec::new();
    let mut entry = |tag: u16, kind: u16, count: u32, value: &[u8]| -> Vec<u8> {
        let mut e = Vec::new();
        e.extend(tag.to_le_bytes());
        e.extend(kind.to_le_bytes());
        e.extend(count.to_le_bytes());
        if value.len() <= 4 {
            let mut v = value.to_vec();
            v.resize(4, 0);
            e.extend(v);
        } else {
            e.extend(data_at.to_le_bytes());
            data.extend(value);
            data_at += value.len() as u32;
        }
        e
    };
    let ascii = |s: &str| [s.as_bytes(), &[0]].concat();
    let mut out = b"II*\0".to_vec();
    out.extend(ifd0.to_le_bytes());
    let e0 = [
        entry(0x010F, 2, make.len() as u32 + 1, &ascii(make)),
        entry(0x0110, 2, model.len() as u32 + 1, &ascii(model)),
        entry(0x8769, 4, 1, &exif_ifd.to_le_bytes()),
    ];
    let rational = [((focal * 1000.0).round() as u32).to_le_bytes(), 1000u32.to_le_bytes()].concat();
    let e1 = [entry(0x920A, 5, 1, &rational), entry(0xA434, 2, lens.len() as u32 + 1, &ascii(lens))];
    out.extend(3u16.to_le_bytes());
    e0.iter().for_each(|e| out.extend(e));
    out.extend(0u32.to_le_bytes());
    out.extend(2u16.to_le_bytes());
    e1.iter().for_each(|e| out.extend(e));
    out.extend(0u32.to_le_bytes());
    out.extend(data);
    out
}

/// ffmpeg, or `None` (the test is skipped) where it is absent outside CI; CI installs it, and
/// there its absence fails the test.
pub fn ffmpeg() -> Option<&'static str> {
    static OK: OnceLock<bool> = OnceLock::new();
    let ok = *OK.get_or_init(|| Command::new("ffmpeg").arg("-version").stdout(std::process::Stdio::null()).status().is_ok_and(|s| s.success()));
    if !ok {
        assert!(std::env::var_os("CI").is_none(), "ffmpeg is missing in CI");
        eprintln!("skipped: no ffmpeg on PATH");
        return None;
    }
    Some("ffmpeg")
}

/// The spherical-video metadata of an MP4 or MOV file's video track, read box by box (an
/// ISO BMFF parser of its own, apart from the writer in src/spherical.rs).
#[derive(Debug, Default, PartialEq)]
pub struct SphericalBoxes {
    /// V2's `st3d` stereo mode (0 mono, 1 top-bottom, 2 left-right).
    pub stereo_mode: Option<u8>,
    /// V2's `sv3d` / `proj` / `equi` bounds: top, bottom, left, right (0.32 fixed point).
    pub equi_bounds: Option<[u32; 4]>,
    /// V2's `sv3d` / `proj` / `cbmp`: layout, padding.
    pub cbmp: Option<[u32; 2]>,
    /// V2's `sv3d` / `proj` / `mshp`, its CRC checked and its one `mesh` box decoded.
    pub mesh: Option<Mesh>,
    /// V1's `uuid` box's XML elements (`GSpherical:NAME` -> text), in order.
    pub v1: Option<Vec<(String, String)>>,
}

/// The boxes of `buf`: type and payload.
fn mp4_children(buf: &[u8]) -> Vec<([u8; 4], &[u8])> {
    let mut out = Vec::new();
    let mut at = 0;
    while at + 8 <= buf.len() {
        let size = u32::from_be_bytes(buf[at..at + 4].try_into().unwrap()) as usize;
        let (size, head) = match size {
            1 => (u64::from_be_bytes(buf[at + 8..at + 16].try_into().unwrap()) as usize, 16),
            0 => (buf.len() - at, 8),
            s => (s, 8),
        };
        assert!(size >= head && at + size <= buf.len(), "a box runs past its parent");
        out.push((buf[at + 4..at + 8].try_into().unwrap(), &buf[at + head..at + size]));
        at += size;
    }
    out
}

fn mp4_child<'a>(buf: &'a [u8], kind: &[u8; 4]) -> Option<&'a [u8]> {
    mp4_children(buf).into_iter().find(|c| &c.0 == kind).map(|c| c.1)
}

/// Reads the spherical metadata of `path`'s first video track.
pub fn spherical_boxes(path: &Path) -> SphericalBoxes {
    let file = std::fs::read(path).unwrap();
    let moov = mp4_child(&file, b"moov").expect("a moov box");
    let mut found = SphericalBoxes::default();
    for (_, trak) in mp4_children(moov).into_iter().filter(|c| &c.0 == b"trak") {
        let mdia = mp4_child(trak, b"mdia").unwrap();
        // hdlr: version and flags, pre-defined, then the handler type.
        if mp4_child(mdia, b"hdlr").map(|h| &h[8..12]) != Some(b"vide") {
            continue;
        }
        let stsd = mp4_child(mp4_child(mp4_child(mdia, b"minf").unwrap(), b"stbl").unwrap(), b"stsd").unwrap();
        // stsd: version and flags, the entry count, then the first entry, whose visual sample
        // entry fields (78 bytes) come before its boxes.
        let entry = mp4_children(&stsd[8..]).into_iter().next().unwrap().1;
        let boxes = &entry[78..];
        found.stereo_mode = mp4_child(boxes, b"st3d").map(|b| b[4]);
        let proj = mp4_child(boxes, b"sv3d").and_then(|b| mp4_child(b, b"proj"));
        // Each a full box: version and flags, then its words.
        let word = |b: &[u8], i: usize| u32::from_be_bytes(b[4 + 4 * i..8 + 4 * i].try_into().unwrap());
        found.equi_bounds = proj.and_then(|b| mp4_child(b, b"equi")).map(|e| [0, 1, 2, 3].map(|i| word(e, i)));
        found.cbmp = proj.and_then(|b| mp4_child(b, b"cbmp")).map(|e| [0, 1].map(|i| word(e, i)));
        found.mesh = proj.and_then(|b| mp4_child(b, b"mshp")).map(read_mesh);
        const V1: [u8; 16] = [0xff, 0xcc, 0x82, 0x63, 0xf8, 0x55, 0x4a, 0x93, 0x88, 0x14, 0x58, 0x7a, 0x02, 0x52, 0x1f, 0xdd];
        found.v1 = mp4_children(trak).into_iter().find(|c| &c.0 == b"uuid" && c.1.starts_with(&V1)).map(|(_, b)| {
            let xml = std::str::from_utf8(&b[16..]).expect("V1's XML is UTF-8");
            let mut elements = Vec::new();
            let mut rest = xml;
            while let Some(open) = rest.find("<GSpherical:") {
                let tail = &rest[open + 12..];
                let name_end = tail.find('>').unwrap();
                let name = &tail[..name_end];
                let close = format!("</GSpherical:{name}>");
                let value_end = tail.find(&close).expect("each element closed");
                elements.push((name.to_owned(), tail[name_end + 1..value_end].trim().to_owned()));
                rest = &tail[value_end + close.len()..];
            }
            elements
        });
        return found;
    }
    panic!("{}: no video track", path.display())
}

/// A V2 mesh: each vertex's x, y, z, u, v, and each vertex list's texture, type and indices.
#[derive(Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f32; 5]>,
    pub lists: Vec<(u8, u8, Vec<usize>)>,
}

/// Bits read most significant first.
struct BitReader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl BitReader<'_> {
    fn get(&mut self, n: u32) -> u64 {
        let mut v = 0u64;
        for _ in 0..n {
            let bit = (self.bytes[self.at / 8] >> (7 - self.at % 8)) & 1;
            v = (v << 1) | u64::from(bit);
            self.at += 1;
        }
        v
    }

    fn align(&mut self) {
        self.at = self.at.div_ceil(8) * 8;
    }
}

/// The `mshp` box's payload (after its version and flags): CRC, `raw `, one `mesh` box, read
/// as the V2 text defines it.
fn read_mesh(b: &[u8]) -> Mesh {
    let crc = u32::from_be_bytes(b[4..8].try_into().unwrap());
    assert_eq!(crc, crc32fast::hash(&b[8..]), "the mesh's CRC");
    assert_eq!(&b[8..12], b"raw ", "an uncompressed mesh");
    let mesh = mp4_child(&b[12..], b"mesh").expect("a mesh box");
    let mut r = BitReader { bytes: mesh, at: 0 };
    let unzig = |v: u64| if v % 2 == 0 { (v / 2) as i64 } else { -(v.div_ceil(2) as i64) };
    let bits = |count: usize| 64 - ((count * 2) as u64 - 1).leading_zeros();
    let coords = r.get(32) as usize;
    let c: Vec<f32> = (0..coords).map(|_| f32::from_bits(r.get(32) as u32)).collect();
    let count = r.get(32) as usize;
    let ccsb = bits(coords);
    let mut last = [0i64; 5];
    let mut vertices = Vec::new();
    for _ in 0..count {
        let mut v = [0f32; 5];
        for k in 0..5 {
            last[k] += unzig(r.get(ccsb));
            v[k] = c[last[k] as usize];
        }
        vertices.push(v);
    }
    r.align();
    let lists = r.get(32) as usize;
    let vcsb = bits(count);
    let mut prev = 0i64;
    let mut out = Vec::new();
    for _ in 0..lists {
        r.align();
        let (texture, kind) = (r.get(8) as u8, r.get(8) as u8);
        let n = r.get(32) as usize;
        let indices = (0..n).map(|_| {
            prev += unzig(r.get(vcsb));
            prev as usize
        }).collect();
        out.push((texture, kind, indices));
    }
    Mesh { vertices, lists: out }
}
