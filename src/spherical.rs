//! Spherical video metadata in an MP4 or MOV file, so that players show a 360° or VR180
//! output as such: Google's Spherical Video V2 (`st3d`, the stereo mode, and `sv3d` with
//! `proj` / `equi` or `cbmp`, in the video track's sample entry) and, for a mono equirectangular video,
//! V1 (a `uuid` box of `GSpherical` XML in the video track). The boxes go into the `moov` box;
//! where samples follow it (a fast-start file), they move on, and the chunk offsets with them.

use std::fs::OpenOptions;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// V1's box type: `uuid` with this user type.
pub const V1_UUID: [u8; 16] = [0xff, 0xcc, 0x82, 0x63, 0xf8, 0x55, 0x4a, 0x93, 0x88, 0x14, 0x58, 0x7a, 0x02, 0x52, 0x1f, 0xdd];

/// V1's XML for a monoscopic equirectangular video.
const V1_XML: &str = "<?xml version=\"1.0\"?><rdf:SphericalVideo xmlns:rdf=\"http://www.w3.org/1999/02/22-rdf-syntax-ns#\" xmlns:GSpherical=\"http://ns.google.com/videos/1.0/spherical/\"><GSpherical:Spherical>true</GSpherical:Spherical><GSpherical:Stitched>true</GSpherical:Stitched><GSpherical:StitchingSoftware>defish</GSpherical:StitchingSoftware><GSpherical:ProjectionType>equirectangular</GSpherical:ProjectionType></rdf:SphericalVideo>";

/// What a video shows, as the metadata says it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spherical {
    /// A mono equirectangular picture of the whole sphere (V2 and V1).
    Sphere,
    /// A VR180 frame: two equirectangular eyes side by side, the left one on the left, each
    /// 180° × 180° (V2: `st3d` left-right, `equi` with a quarter of the longitudes cropped
    /// each side; V1 has no stereo, so none).
    Vr180,
    /// A mono cubemap in V2's layout 0 (`cbmp`, no padding: right, left, up above; down,
    /// front, back below; the up face's top towards the front, the down face's towards the
    /// back). V1 has no cubemap.
    Cubemap,
    /// A mono equi-angular cubemap of this size, as v360's `eac` lays it out: V2 has no box
    /// of its own for it, so it is V2's mesh projection (`mshp`), as YouTube serves EAC: each
    /// face a grid of [`EAC_GRID`]² cells, every vertex's texture position the EAC frame's.
    Eac(u32, u32),
}

/// The cells across each face of an EAC mesh.
pub const EAC_GRID: usize = 16;

/// Bits written most significant first, as V2's mesh box packs its indices.
struct Bits {
    bytes: Vec<u8>,
    used: u32,
}

impl Bits {
    fn new() -> Self {
        Self { bytes: Vec::new(), used: 0 }
    }

    /// The low `n` bits of `v`.
    fn put(&mut self, v: u64, n: u32) {
        for i in (0..n).rev() {
            if self.used % 8 == 0 {
                self.bytes.push(0);
            }
            let bit = ((v >> i) & 1) as u8;
            let last = self.bytes.last_mut().expect("a byte");
            *last |= bit << (7 - self.used % 8);
            self.used += 1;
        }
    }

    /// Pads to the next byte.
    fn align(&mut self) {
        self.used = self.used.div_ceil(8) * 8;
    }

    fn u32(&mut self, v: u32) {
        self.align();
        self.put(u64::from(v), 32);
    }
}

/// V2's zig-zag code of a delta.
fn zigzag(d: i64) -> u64 {
    if d >= 0 { (d as u64) * 2 } else { (-d as u64) * 2 - 1 }
}

/// Bits for values below `2 count`: `ceil(log2(count * 2))`.
fn bits_for(count: usize) -> u32 {
    let n = (count * 2).max(1) as u64;
    64 - (n - 1).leading_zeros()
}

/// The mesh of a `width × height` equi-angular cubemap (v360's `eac`): each cube face a grid
/// of `EAC_GRID` cells a side, even in angle (as EAC is), each vertex on the unit sphere in
/// V2's frame (x right, y up, -z forward) and at its position in the EAC frame (texture
/// coordinates from the bottom-left corner), each cell two triangles counter-clockwise as
/// seen from the centre. Returns the vertices (x, y, z, u, v) and the triangles a face.
pub fn eac_mesh(width: u32, height: u32) -> (Vec<[f32; 5]>, Vec<Vec<[usize; 3]>>) {
    use glam::DVec3;
    let view = crate::model::View { projection: crate::model::Projection::Eac, width, height, hfov: 2.0 * std::f64::consts::PI, vfov: None, rotation: glam::DMat3::IDENTITY, intrinsics: None };
    // Each face: its axis and two tangents (our frame).
    let faces = [(DVec3::X, DVec3::Z), (DVec3::NEG_X, DVec3::Z), (DVec3::Y, DVec3::X), (DVec3::NEG_Y, DVec3::X), (DVec3::Z, DVec3::X), (DVec3::NEG_Z, DVec3::X)];
    let n = EAC_GRID;
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    for (axis, a) in faces {
        let b = axis.cross(a);
        let first = vertices.len();
        for j in 0..=n {
            for i in 0..=n {
                let angle = |k: usize| (k as f64 / n as f64 - 0.5) * std::f64::consts::FRAC_PI_2;
                let (s, t) = (angle(i).tan(), angle(j).tan());
                let d = (axis + a * s + b * t).normalize();
                // The texture position of this face's own picture: from a hair inside it, so
                // that an edge shared with another face takes this face's side.
                let inside = (axis + (a * s + b * t) * (1.0 - 1e-9)).normalize();
                let p = view.position(inside).expect("every direction is on the cubemap");
                vertices.push([d.x as f32, d.y as f32, -d.z as f32, (p.x / f64::from(width)) as f32, (1.0 - p.y / f64::from(height)) as f32]);
            }
        }
        let at = |i: usize, j: usize| first + j * (n + 1) + i;
        let mut face = Vec::new();
        for j in 0..n {
            for i in 0..n {
                for mut tri in [[at(i, j), at(i + 1, j), at(i + 1, j + 1)], [at(i, j), at(i + 1, j + 1), at(i, j + 1)]] {
                    // Counter-clockwise seen from the centre: the normal points at it.
                    let p = |k: usize| DVec3::new(f64::from(vertices[k][0]), f64::from(vertices[k][1]), f64::from(vertices[k][2]));
                    let normal = (p(tri[1]) - p(tri[0])).cross(p(tri[2]) - p(tri[0]));
                    if normal.dot(p(tri[0])) > 0.0 {
                        tri.swap(1, 2);
                    }
                    face.push(tri);
                }
            }
        }
        triangles.push(face);
    }
    (vertices, triangles)
}

/// V2's `mshp` box of a mesh: its CRC, `raw ` (no compression), one `mesh` box (the
/// coordinates each vertex's five, the vertices' indices into them and each face's triangle
/// list, as zig-zag deltas in the fewest bits V2 allows).
fn mshp(vertices: &[[f32; 5]], triangles: &[Vec<[usize; 3]>]) -> Vec<u8> {
    let coords: Vec<f32> = vertices.iter().flatten().copied().collect();
    let mut m = Bits::new();
    m.u32(coords.len() as u32);
    for c in &coords {
        m.put(u64::from(c.to_bits()), 32);
    }
    m.u32(vertices.len() as u32);
    let ccsb = bits_for(coords.len());
    let mut last = [0i64; 5];
    for k in 0..vertices.len() {
        for (c, prev) in last.iter_mut().enumerate() {
            let index = (5 * k + c) as i64;
            m.put(zigzag(index - *prev), ccsb);
            *prev = index;
        }
    }
    m.u32(triangles.len() as u32);
    let vcsb = bits_for(vertices.len());
    let mut prev = 0i64;
    for list in triangles {
        m.align();
        m.put(0, 8); // texture 0: this track's frames
        m.put(0, 8); // triangles
        m.put((list.len() * 3) as u64, 32);
        for &k in list.iter().flatten() {
            m.put(zigzag(k as i64 - prev), vcsb);
            prev = k as i64;
        }
    }
    m.align();
    let mesh = boxed(b"mesh", &m.bytes);
    let body = [&b"raw "[..], &mesh].concat();
    full(b"mshp", &[&crc32fast::hash(&body).to_be_bytes()[..], &body].concat())
}

fn boxed(kind: &[u8; 4], payload: &[u8]) -> Vec<u8> {
    let mut b = ((payload.len() + 8) as u32).to_be_bytes().to_vec();
    b.extend(kind);
    b.extend(payload);
    b
}

/// A full box (version 0, flags 0).
fn full(kind: &[u8; 4], payload: &[u8]) -> Vec<u8> {
    boxed(kind, &[&[0u8; 4][..], payload].concat())
}

/// A quarter in V2's 0.32 fixed point (the proportion of the projection cropped from an edge),
/// as VR180 files carry it: `0x3FFFFFFF`, a quarter of `0xFFFFFFFF`, just under 2^30. ffmpeg's
/// reader, rounding to whole pixels, takes it as a crop within a pixel of a quarter of the
/// whole width on each side (2^30 itself it rounds a pixel further off).
pub const QUARTER: u32 = 0x3FFF_FFFF;

/// V2's boxes for the sample entry: `st3d` (its stereo mode: 0 mono, 2 left-right) and `sv3d`
/// (`svhd`, `proj` with `prhd` no pose and `equi` with its bounds, top, bottom, left, right,
/// or `cbmp` with its layout and padding).
fn v2_boxes(what: Spherical) -> Vec<u8> {
    let words = |w: &[u32]| w.iter().flat_map(|b| b.to_be_bytes()).collect::<Vec<u8>>();
    let (mode, data) = match what {
        Spherical::Sphere => (0u8, full(b"equi", &words(&[0; 4]))),
        Spherical::Vr180 => (2, full(b"equi", &words(&[0, 0, QUARTER, QUARTER]))),
        // Layout 0, padding 0.
        Spherical::Cubemap => (0, full(b"cbmp", &words(&[0, 0]))),
        Spherical::Eac(w, h) => {
            let (vertices, triangles) = eac_mesh(w, h);
            (0, mshp(&vertices, &triangles))
        }
    };
    let st3d = full(b"st3d", &[mode]);
    let svhd = full(b"svhd", b"defish\0");
    let prhd = full(b"prhd", &[0u8; 12]);
    let proj = boxed(b"proj", &[prhd, data].concat());
    let sv3d = boxed(b"sv3d", &[svhd, proj].concat());
    [st3d, sv3d].concat()
}

/// The boxes of `buf[start..end]`: type, start, size.
fn children(buf: &[u8], start: usize, end: usize) -> Result<Vec<([u8; 4], usize, usize)>, String> {
    let mut out = Vec::new();
    let mut at = start;
    while at + 8 <= end {
        let size = u32::from_be_bytes(buf[at..at + 4].try_into().expect("four bytes")) as usize;
        let kind: [u8; 4] = buf[at + 4..at + 8].try_into().expect("four bytes");
        if size < 8 || at + size > end {
            return Err(format!("a box '{}' runs past its parent", String::from_utf8_lossy(&kind)));
        }
        out.push((kind, at, size));
        at += size;
    }
    Ok(out)
}

fn child(buf: &[u8], parent: (usize, usize), kind: &[u8; 4]) -> Result<(usize, usize), String> {
    children(buf, parent.0 + 8, parent.0 + parent.1)?
        .into_iter()
        .find(|c| &c.0 == kind)
        .map(|c| (c.1, c.2))
        .ok_or_else(|| format!("no '{}' box", String::from_utf8_lossy(kind)))
}

/// Inserts `bytes` at `at` of `buf`, growing each box of `ancestors` (their starts) by its length.
fn insert(buf: &mut Vec<u8>, at: usize, bytes: &[u8], ancestors: &[usize]) {
    buf.splice(at..at, bytes.iter().copied());
    for &a in ancestors {
        let size = u32::from_be_bytes(buf[a..a + 4].try_into().expect("four bytes")) + bytes.len() as u32;
        buf[a..a + 4].copy_from_slice(&size.to_be_bytes());
    }
}

/// Writes the metadata of `what` into `path`'s video track (see the module's note). In a
/// fast-start file, whose `moov` box comes before the samples, the boxes after it move on by
/// the bytes added, and the chunk offsets (`stco`, `co64`) with them.
pub fn mark(path: &Path, what: Spherical) -> Result<(), crate::Error> {
    mark_boxes(path, what).map_err(crate::Error::Metadata)
}

fn mark_boxes(path: &Path, what: Spherical) -> Result<(), String> {
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut f = OpenOptions::new().read(true).write(true).open(path).map_err(err)?;
    let len = f.metadata().map_err(err)?.len();
    // The top-level boxes, by their headers.
    let (mut at, mut moov, mut fragmented) = (0u64, None, false);
    while at + 8 <= len {
        let mut head = [0u8; 16];
        f.seek(SeekFrom::Start(at)).map_err(err)?;
        f.read_exact(&mut head[..8]).map_err(err)?;
        let mut size = u64::from(u32::from_be_bytes(head[..4].try_into().expect("four bytes")));
        if size == 1 {
            f.read_exact(&mut head[8..]).map_err(err)?;
            size = u64::from_be_bytes(head[8..].try_into().expect("eight bytes"));
        } else if size == 0 {
            size = len - at;
        }
        if size < 8 || at + size > len {
            return Err(format!("{}: a top-level box of size {size} at byte {at}", path.display()));
        }
        match &head[4..8] {
            b"moov" => moov = Some((at, size)),
            b"moof" => fragmented = true,
            _ => {}
        }
        at += size;
    }
    let Some((start, size)) = moov else { return Err(format!("{}: no 'moov' box", path.display())) };
    if fragmented {
        return Err(format!("{}: a fragmented MP4 (its samples in 'moof' boxes), whose metadata is not written", path.display()));
    }
    let mut buf = vec![0u8; size as usize];
    f.seek(SeekFrom::Start(start)).map_err(err)?;
    f.read_exact(&mut buf).map_err(err)?;
    if u32::from_be_bytes(buf[..4].try_into().expect("four bytes")) == 1 {
        return Err(format!("{}: a 64-bit 'moov' box", path.display()));
    }
    let name = |e: String| format!("{}: {e}", path.display());
    add_boxes(&mut buf, what).map_err(name)?;
    let end = start + size;
    if end < len {
        // Fast start: the samples follow; every chunk offset past the moov box moves on.
        let delta = (buf.len() as u64) - size;
        shift_chunk_offsets(&mut buf, end, delta).map_err(name)?;
        // The rest of the file moves on by delta, from its end backwards.
        let mut chunk = vec![0u8; 1 << 20];
        let mut hi = len;
        while hi > end {
            let lo = hi.saturating_sub(chunk.len() as u64).max(end);
            let n = (hi - lo) as usize;
            f.seek(SeekFrom::Start(lo)).map_err(err)?;
            f.read_exact(&mut chunk[..n]).map_err(err)?;
            f.seek(SeekFrom::Start(lo + delta)).map_err(err)?;
            f.write_all(&chunk[..n]).map_err(err)?;
            hi = lo;
        }
    }
    f.seek(SeekFrom::Start(start)).map_err(err)?;
    f.write_all(&buf).map_err(err)?;
    f.sync_all().map_err(err)
}

/// The video track of `moov` (a whole `moov` box in `buf`): the starts and sizes of its
/// `trak`, `mdia`, `minf` and `stbl` boxes.
fn video_track(buf: &[u8]) -> Result<[(usize, usize); 4], String> {
    for (_, t, ts) in children(buf, 8, buf.len())?.into_iter().filter(|c| &c.0 == b"trak") {
        let mdia = child(buf, (t, ts), b"mdia")?;
        let hdlr = child(buf, mdia, b"hdlr")?;
        if buf.get(hdlr.0 + 16..hdlr.0 + 20) == Some(b"vide") {
            let minf = child(buf, mdia, b"minf")?;
            return Ok([(t, ts), mdia, minf, child(buf, minf, b"stbl")?]);
        }
    }
    Err("no video track".into())
}

/// Puts the boxes of `what` into the `moov` box in `buf`: V2's at the end of the video
/// track's sample entry (before any `clap` or `pasp` box, as the V2 text asks), V1's at the
/// end of the track.
fn add_boxes(buf: &mut Vec<u8>, what: Spherical) -> Result<(), String> {
    let [trak, mdia, minf, stbl] = video_track(buf)?;
    let stsd = child(buf, stbl, b"stsd")?;
    // stsd: a full box with an entry count, then the sample entries.
    let entry = children(buf, stsd.0 + 16, stsd.0 + stsd.1)?.into_iter().next().ok_or("no sample entry")?;
    // A visual sample entry's boxes follow its 8-byte header and 78 bytes of fields.
    let boxes_at = entry.1 + 8 + 78;
    let at = children(buf, boxes_at.min(entry.1 + entry.2), entry.1 + entry.2)?
        .into_iter()
        .find(|c| &c.0 == b"clap" || &c.0 == b"pasp")
        .map_or(entry.1 + entry.2, |c| c.1);
    insert(buf, at, &v2_boxes(what), &[0, trak.0, mdia.0, minf.0, stbl.0, stsd.0, entry.1]);
    if what == Spherical::Sphere {
        let trak_end = trak.0 + u32::from_be_bytes(buf[trak.0..trak.0 + 4].try_into().expect("four bytes")) as usize;
        let v1 = boxed(b"uuid", &[&V1_UUID[..], V1_XML.as_bytes()].concat());
        insert(buf, trak_end, &v1, &[0, trak.0]);
    }
    Ok(())
}

/// Adds `delta` to every chunk offset at or past `from` in each track of the `moov` box in
/// `buf` (`stco`'s 32-bit offsets, `co64`'s 64-bit ones).
fn shift_chunk_offsets(buf: &mut [u8], from: u64, delta: u64) -> Result<(), String> {
    let traks: Vec<_> = children(buf, 8, buf.len())?.into_iter().filter(|c| &c.0 == b"trak").collect();
    for (_, t, ts) in traks {
        let mdia = child(buf, (t, ts), b"mdia")?;
        let stbl = child(buf, child(buf, mdia, b"minf")?, b"stbl")?;
        for (kind, at, size) in children(buf, stbl.0 + 8, stbl.0 + stbl.1)? {
            let wide = match &kind {
                b"stco" => false,
                b"co64" => true,
                _ => continue,
            };
            let count = u32::from_be_bytes(buf[at + 12..at + 16].try_into().expect("four bytes")) as usize;
            let step = if wide { 8 } else { 4 };
            if 16 + count * step > size {
                return Err(format!("a '{}' box shorter than its {count} entries", String::from_utf8_lossy(&kind)));
            }
            for i in 0..count {
                let e = at + 16 + i * step;
                if wide {
                    let v = u64::from_be_bytes(buf[e..e + 8].try_into().expect("eight bytes"));
                    if v >= from {
                        buf[e..e + 8].copy_from_slice(&(v + delta).to_be_bytes());
                    }
                } else {
                    let v = u64::from(u32::from_be_bytes(buf[e..e + 4].try_into().expect("four bytes")));
                    if v >= from {
                        let moved = u32::try_from(v + delta).map_err(|_| "a chunk offset past 4 GiB in a 32-bit 'stco' box".to_owned())?;
                        buf[e..e + 4].copy_from_slice(&moved.to_be_bytes());
                    }
                }
            }
        }
    }
    Ok(())
}
