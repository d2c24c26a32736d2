//! Stills as photographers use them (SPEC §12): the colour profile and EXIF kept, the EXIF
//! orientation applied on reading and reset to 1, the JPEG quality chosen.

use std::io::Cursor;
use std::path::Path;
use std::process::Command;

use defish::geometry::Circle;
use image::{DynamicImage, ImageDecoder, ImageEncoder};

fn defish(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_defish")).args(args).output().unwrap()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A made-up ICC profile: the bytes are carried, not interpreted.
fn icc() -> Vec<u8> {
    (0..600u32).map(|i| (i * 7 % 251) as u8).collect()
}

/// An EXIF block (little-endian TIFF) whose IFD0 holds one entry: the orientation.
fn exif(orientation: u16) -> Vec<u8> {
    let mut b = b"II*\x00\x08\x00\x00\x00".to_vec();
    b.extend(1u16.to_le_bytes());
    b.extend(0x0112u16.to_le_bytes());
    b.extend(3u16.to_le_bytes());
    b.extend(1u32.to_le_bytes());
    b.extend(orientation.to_le_bytes());
    b.extend([0, 0]);
    b.extend(0u32.to_le_bytes());
    b
}

fn write_png(img: &DynamicImage, path: &Path, icc: Option<Vec<u8>>, exif: Option<Vec<u8>>) {
    let mut bytes = Vec::new();
    let mut e = image::codecs::png::PngEncoder::new(Cursor::new(&mut bytes));
    if let Some(i) = icc {
        e.set_icc_profile(i).unwrap();
    }
    if let Some(x) = exif {
        e.set_exif_metadata(x).unwrap();
    }
    img.write_with_encoder(e).unwrap();
    std::fs::write(path, bytes).unwrap();
}

fn metadata(path: &Path) -> (Option<Vec<u8>>, Option<Vec<u8>>, image::metadata::Orientation) {
    let mut d = image::ImageReader::open(path).unwrap().with_guessed_format().unwrap().into_decoder().unwrap();
    (d.icc_profile().unwrap(), d.exif_metadata().unwrap(), d.orientation().unwrap())
}

/// The input's ICC profile reaches PNG, JPEG and TIFF outputs, and its EXIF PNG and JPEG ones.
#[test]
fn colour_profile_and_exif_are_kept() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let img: DynamicImage = defish::synth::fisheye(240, 180, &Circle::new(120.0, 90.0, 85.0), 180.0).into();
    write_png(&img, &input, Some(icc()), Some(exif(1)));
    for ext in ["png", "jpg", "tif"] {
        let out = dir.path().join(format!("out.{ext}"));
        let o = defish(&["correct", p(&input), "-o", p(&out), "--circle", "120,90,85"]);
        assert!(o.status.success(), "{ext}: {}", String::from_utf8_lossy(&o.stderr));
        let (i, x, _) = metadata(&out);
        assert_eq!(i.as_deref(), Some(&icc()[..]), "{ext}: the ICC profile");
        if ext != "tif" {
            assert_eq!(x.as_deref(), Some(&exif(1)[..]), "{ext}: the EXIF block");
        }
    }
}

/// A picture stored on its side with EXIF orientation 6 (turn 90° clockwise) is corrected as
/// the upright picture is, `--circle` in the upright picture's coordinates, byte for byte, and
/// the output's EXIF orientation is 1.
#[test]
fn exif_orientation_is_applied_and_reset() {
    let dir = tempfile::tempdir().unwrap();
    let upright: DynamicImage = defish::synth::fisheye(200, 300, &Circle::new(100.0, 150.0, 95.0), 180.0).into();
    let a = dir.path().join("upright.png");
    write_png(&upright, &a, None, None);
    let b = dir.path().join("sideways.png");
    write_png(&upright.rotate270(), &b, None, Some(exif(6)));
    let (oa, ob) = (dir.path().join("a.png"), dir.path().join("b.png"));
    for (i, o) in [(&a, &oa), (&b, &ob)] {
        let r = defish(&["correct", p(i), "-o", p(o), "--circle", "100,150,95"]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    assert_eq!(image::open(&oa).unwrap().to_rgb8(), image::open(&ob).unwrap().to_rgb8());
    assert_eq!(metadata(&ob).2, image::metadata::Orientation::NoTransforms);
    assert!(metadata(&ob).1.is_some(), "the EXIF block is kept");
    // Detection sees the upright picture too.
    let r = defish(&["detect", p(&b), "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!((json["width"].as_u64(), json["height"].as_u64()), (Some(200), Some(300)));
}

/// `--jpeg-quality`: a lower quality makes a smaller file; out of 1-100 is a usage error.
#[test]
fn jpeg_quality_is_chosen() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    defish::synth::fisheye(320, 240, &Circle::new(160.0, 120.0, 115.0), 180.0).save(&input).unwrap();
    let size = |q: &str| {
        let out = dir.path().join(format!("q{q}.jpg"));
        let o = defish(&["correct", p(&input), "-o", p(&out), "--circle", "160,120,115", "--jpeg-quality", q]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::metadata(&out).unwrap().len()
    };
    let (low, high) = (size("30"), size("95"));
    assert!(low * 2 < high, "quality 30: {low} bytes, 95: {high} bytes");
    for q in ["0", "101"] {
        let o = defish(&["correct", p(&input), "-o", p(&dir.path().join("x.jpg")), "--circle", "160,120,115", "--jpeg-quality", q]);
        assert_eq!(o.status.code(), Some(2), "{q}");
    }
}

/// The XMP packet of a PNG (iTXt `XML:com.adobe.xmp`) or JPEG (APP1), found by its marker.
fn xmp_of(bytes: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(bytes);
    let start = text.find("<x:xmpmeta")?;
    let end = text[start..].find("</x:xmpmeta>")? + start;
    Some(text[start..end].to_string())
}

fn gpano(xmp: &str, field: &str) -> Option<u64> {
    let key = format!("GPano:{field}=\"");
    let at = xmp.find(&key)? + key.len();
    xmp[at..].split('"').next()?.parse().ok()
}

/// Latlong outputs carry SPEC §12's Photo Sphere XMP, in PNG and JPEG, and still decode; a
/// 180° lens into 360 x 180 px: the full panorama 720 x 180, the crop centred at 180, 0; a
/// 120° x 90° latlong: 1080 x 360 with the crop at 360, 135. Perspective outputs carry none.
#[test]
fn latlong_outputs_are_photo_spheres() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    defish::synth::fisheye(400, 300, &Circle::new(200.0, 150.0, 140.0), 180.0).save(&input).unwrap();
    for (ext, extra, want) in [
        ("png", vec!["--size", "360x180"], Some([720, 180, 360, 180, 180, 0])),
        ("jpg", vec!["--size", "360x180"], Some([720, 180, 360, 180, 180, 0])),
        ("png", vec!["--size", "360x270", "--hfov", "120", "--vfov", "90"], Some([1080, 540, 360, 270, 360, 135])),
        ("png", vec!["--projection", "perspective"], None),
    ] {
        let out = dir.path().join(format!("out.{ext}"));
        let o = defish(&[&["correct", p(&input), "-o", p(&out), "--circle", "200,150,140"][..], &extra].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        image::load_from_memory(&bytes).expect("the output still decodes");
        let xmp = xmp_of(&bytes);
        match want {
            None => assert!(xmp.is_none(), "a perspective view is no panorama"),
            Some(w) => {
                let x = xmp.expect("XMP in a latlong output");
                assert!(x.contains("GPano:ProjectionType=\"equirectangular\""), "{x}");
                let fields = ["FullPanoWidthPixels", "FullPanoHeightPixels", "CroppedAreaImageWidthPixels", "CroppedAreaImageHeightPixels", "CroppedAreaLeftPixels", "CroppedAreaTopPixels"];
                let got: Vec<u64> = fields.iter().map(|f| gpano(&x, f).unwrap_or_else(|| panic!("{f} in {x}"))).collect();
                assert_eq!(got, w, "{ext} {extra:?}");
            }
        }
    }
}
