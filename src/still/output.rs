//! The output file: its format by extension, the checks made before any work (not the input,
//! a format that holds the picture), and the write through a temporary file renamed into place.

use std::fs;
use std::io::BufWriter;
use std::path::Path;

use image::ImageFormat;

use crate::decode;
use crate::interrupt;
use crate::Error;

/// The output formats, chosen by file extension.
pub const OUTPUT_EXTENSIONS: &str = ".png, .jpg, .jpeg, .tif or .tiff";

/// The image format an output path's extension names.
pub fn output_format(path: &Path) -> Result<ImageFormat, Error> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(ImageFormat::Png),
        Some("jpg" | "jpeg") => Ok(ImageFormat::Jpeg),
        Some("tif" | "tiff") => Ok(ImageFormat::Tiff),
        Some(e) => Err(Error::Unsupported(format!(
            "unknown output extension '.{e}' in {} (use {OUTPUT_EXTENSIONS})",
            path.display()
        ))),
        None => Err(Error::Unsupported(format!(
            "output {} has no extension to name its format (use {OUTPUT_EXTENSIONS})",
            path.display()
        ))),
    }
}

/// Whether `a` and `b` are the same file, through symbolic links, `..` and hard links. A path
/// that does not exist is no file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if decode::is_stdin(a) || decode::is_stdin(b) {
        return false;
    }
    match (fs::metadata(a), fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(x), Ok(y)) => {
            use std::os::unix::fs::MetadataExt;
            (x.dev(), x.ino()) == (y.dev(), y.ino())
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => matches!((fs::canonicalize(a), fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y),
        _ => false,
    }
}

/// [`Error::Unsupported`] if `output` is the file `input`: no command writes onto its input.
pub fn check_not_input(input: &Path, output: &Path) -> Result<(), Error> {
    if same_file(input, output) {
        return Err(Error::Unsupported(format!(
            "output {} is the input file; write the result to another file",
            output.display()
        )));
    }
    Ok(())
}

/// Checks before any work that `output`, written as `format`, can hold an image of colour type
/// `color` (JPEG holds neither alpha nor 16 bits) and that it is not the input file.
pub fn check_output(input: &Path, output: &Path, format: ImageFormat, color: image::ColorType) -> Result<(), Error> {
    check_not_input(input, output)?;
    if matches!(color, image::ColorType::Rgb32F | image::ColorType::Rgba32F) {
        return Err(Error::Unsupported(format!(
            "cannot correct {}: it holds 32-bit float samples ({color:?}, as OpenEXR does), and defish corrects pictures of 8 or 16 bits a channel; convert it first (to a 16-bit PNG or TIFF)",
            input.display()
        )));
    }
    let sixteen_bit = color.bytes_per_pixel() > color.channel_count();
    if format == ImageFormat::Jpeg && (color.has_alpha() || sixteen_bit) {
        let what = if sixteen_bit { "16 bits a channel" } else { "an alpha channel" };
        return Err(Error::Unsupported(format!(
            "the input has {what}, which JPEG cannot hold; write {} as .png or .tif instead",
            output.display()
        )));
    }
    if format == ImageFormat::Tiff && color.channel_count() == 2 {
        return Err(Error::Unsupported(format!(
            "the input is gray with alpha, which defish cannot write as TIFF; write {} as .png",
            output.display()
        )));
    }
    Ok(())
}

/// The most pixel bytes a TIFF file holds here: its offsets are 32-bit (defish writes classic
/// TIFF, not BigTIFF), and the tags, the strips' tables (8 bytes a strip of about 1 MB), the
/// ICC profile and the EXIF follow the pixels (4 MiB left for them: an 18900² float map, 4.29
/// GB, is written).
pub const TIFF_MAX_PIXEL_BYTES: u64 = u32::MAX as u64 - (4 << 20);

/// Checks before any work that a `width × height` picture of `bytes_per_pixel` fits the file
/// format `format` (`instead`: the format to suggest where it does not): a TIFF file holds at
/// most 4 GiB.
pub fn check_fits(output: &Path, format: ImageFormat, width: u32, height: u32, bytes_per_pixel: u64, instead: &str) -> Result<(), Error> {
    let bytes = u64::from(width) * u64::from(height) * bytes_per_pixel;
    if format == ImageFormat::Tiff && bytes > TIFF_MAX_PIXEL_BYTES {
        return Err(Error::Unsupported(format!(
            "a {width}x{height} output of {bytes_per_pixel} bytes a pixel is {bytes} bytes ({:.2} GB), more than the {TIFF_MAX_PIXEL_BYTES} bytes of pixels a TIFF file can hold (its offsets are 32-bit); write {} as {instead}, or make it smaller with --size",
            bytes as f64 * 1e-9,
            output.display()
        )));
    }
    Ok(())
}

/// Writes a file through `write` by way of a temporary file beside it (registered with
/// [`crate::interrupt`]), renamed to `path` once `write` succeeded and the data is on
/// disk; on any failure the temporary file is removed and `path` is untouched. The file gets
/// the permissions any new file gets (0666 less the umask), not a temporary file's 0600.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<fs::File>) -> Result<(), Error>,
) -> Result<(), Error> {
    let io = |what| move |source| Error::Io { what, path: path.to_owned(), source };
    let tmp = {
        let mut c = interrupt::critical();
        let tmp = temp_file(path).map_err(io("cannot create output"))?;
        c.register(tmp.path());
        tmp
    };
    let name = tmp.path().to_owned();
    let result = (|| {
        let mut w = BufWriter::new(tmp.reopen().map_err(io("cannot write output"))?);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error()).map_err(io("cannot write output"))?;
        file.sync_all().map_err(io("cannot write output"))
    })();
    let mut c = interrupt::critical();
    // Persisted (renamed into place), or dropped, which removes it.
    let result = result.and_then(|()| tmp.persist(path).map(drop).map_err(|e| e.error).map_err(io("cannot write output")));
    c.forget(&name);
    result
}

/// The longest file name that every common file system takes (ext4, XFS, Btrfs, APFS, NTFS).
const NAME_MAX: usize = 255;

/// A new hidden temporary file beside `path` (`.NAME.XXXXXX.defish.tmp`, a random part
/// making it unique), its name no longer than the final name's limit: a long name is shortened
/// (at a character boundary) to make room.
fn temp_file(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    const SUFFIX: &str = ".defish.tmp";
    const RANDOM: usize = 8;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let room = NAME_MAX.saturating_sub(1 + 1 + RANDOM + SUFFIX.len());
    let mut keep = name.len().min(room);
    while !name.is_char_boundary(keep) {
        keep -= 1;
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let prefix = format!(".{}.", &name[..keep]);
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(SUFFIX).rand_bytes(RANDOM);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_format_by_extension() {
        assert_eq!(output_format(Path::new("a.PNG")).unwrap(), ImageFormat::Png);
        assert_eq!(output_format(Path::new("a.jpeg")).unwrap(), ImageFormat::Jpeg);
        assert_eq!(output_format(Path::new("a.tif")).unwrap(), ImageFormat::Tiff);
        assert!(output_format(Path::new("a.xyz")).is_err());
        assert!(output_format(Path::new("a")).is_err());
    }

    #[test]
    fn temporary_names_fit_where_the_name_fits() {
        let dir = tempfile::tempdir().unwrap();
        for len in [1, 100, 200, 236, 245, 255] {
            let name = format!("{}.png", "é".repeat(len / 2)); // two bytes a character
            let name = &name[..name.len().min(255)];
            let t = temp_file(&dir.path().join(name)).unwrap();
            let t = t.path().file_name().unwrap().to_str().unwrap().to_owned();
            assert!(t.len() <= 255, "{} bytes for a name of {}", t.len(), name.len());
            assert!(t.starts_with('.') && t.ends_with(".tmp"), "{t}");
        }
        let (a, b) = (temp_file(&dir.path().join("x.png")).unwrap(), temp_file(&dir.path().join("x.png")).unwrap());
        assert_ne!(a.path(), b.path(), "two temporary names in one process");
    }

    /// A written file has a new file's permissions (0666 less the umask, as `open` gives),
    /// not a temporary file's 0600.
    #[cfg(unix)]
    #[test]
    fn written_files_get_the_umask_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        fs::File::create(&plain).unwrap();
        let atomic = dir.path().join("atomic");
        write_atomic(&atomic, |w| std::io::Write::write_all(w, b"x").map_err(|e| Error::Io { what: "write", path: atomic.clone(), source: e })).unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
        assert_eq!(fs::read(&atomic).unwrap(), b"x");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 2, "no temporary file left");
    }
}
