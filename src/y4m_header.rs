//! The YUV4MPEG2 stream header, read and checked field by field before any frame buffer is made,
//! so that every mistake is named with its field and value (`W0`, a missing `H`, a CR LF line
//! end, an interlace tag `Iq`) and nothing invalid is copied into the output's header.
//!
//! The line is `YUV4MPEG2` then fields separated by single spaces, each a letter and a value:
//! `W` width and `H` height (required, positive), `F` frame rate and `A` pixel aspect (`n:d`;
//! `A0:0` is unknown), `I` interlacing (`p`, `t`, `b`, `m`, or `?` for unknown), `C` colour
//! format, `X` comments (anything). ffmpeg writes and reads exactly these.

use std::io::Read;

use crate::Error;

/// A header's mistake, named.
fn header(what: impl Into<String>) -> Error {
    Error::StreamHeader(what.into())
}

/// The longest header line read (and FRAME line).
pub const MAX_LINE: usize = 1024;

/// The colour formats a YUV4MPEG2 header can name (`C` values), as ffmpeg writes them.
pub const COLOURS: [&str; 29] = [
    "420jpeg", "420paldv", "420mpeg2", "420", "411", "422", "444", "444alpha", "mono", "mono9",
    "mono10", "mono12", "mono14", "mono16", "420p9", "420p10", "420p12", "420p14", "420p16",
    "422p9", "422p10", "422p12", "422p14", "422p16", "444p9", "444p10", "444p12", "444p14",
    "444p16",
];

/// The fields of a header that passed every check.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// `W`.
    pub width: u32,
    /// `H`.
    pub height: u32,
    /// `C` without the letter; `420jpeg` (the format's default) when absent.
    pub colour: String,
    /// `I`'s value (`p`, `t`, `b`, `m`, `?`); `?` when absent.
    pub interlace: char,
}

impl Header {
    /// Whether the frames are interlaced in one field order throughout (`It` or `Ib`): two
    /// fields a frame, the top one the even rows.
    pub fn interlaced(&self) -> bool {
        matches!(self.interlace, 't' | 'b')
    }
}

/// A line of a YUV4MPEG2 stream as [`line()`] read it.
pub enum Line {
    /// Its bytes, without the `\n`.
    Whole(Vec<u8>),
    /// The input ended before a `\n`: the bytes read (none at a clean end).
    Ended(Vec<u8>),
    /// Longer than [`MAX_LINE`] without a `\n`: the bytes read.
    Long(Vec<u8>),
}

/// Reads a line (the header's, or a frame's `FRAME` line) one byte at a time, so that nothing
/// after its `\n` is consumed.
pub fn line(r: &mut impl Read) -> std::io::Result<Line> {
    let mut line = Vec::new();
    let mut b = [0u8];
    loop {
        match r.read(&mut b) {
            Ok(0) => return Ok(Line::Ended(line)),
            Ok(_) if b[0] == b'\n' => return Ok(Line::Whole(line)),
            Ok(_) => line.push(b[0]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        }
        if line.len() > MAX_LINE {
            return Ok(Line::Long(line));
        }
    }
}

/// Reads the header line (up to and without its `\n`).
pub fn read_line(r: &mut impl Read) -> Result<Vec<u8>, Error> {
    match line(r).map_err(|e| header(format!("cannot read the header: {e}")))? {
        Line::Whole(line) => Ok(line),
        Line::Ended(line) if line.is_empty() => Err(header("the input is empty")),
        Line::Ended(_) => Err(header("the input ends inside the header line")),
        Line::Long(line) if line.starts_with(b"YUV4MPEG2") => Err(header(format!("the header line is longer than {MAX_LINE} bytes"))),
        Line::Long(_) => Err(header("the input does not start with 'YUV4MPEG2'")),
    }
}

/// Checks a header line (without its `\n`).
pub fn parse(line: &[u8]) -> Result<Header, Error> {
    let Some(rest) = line.strip_prefix(b"YUV4MPEG2") else {
        return Err(header("the input does not start with 'YUV4MPEG2'"));
    };
    if line.last() == Some(&b'\r') {
        return Err(header("the header line ends in CR LF; YUV4MPEG2 lines end in LF alone"));
    }
    if !rest.is_empty() && rest[0] != b' ' {
        return Err(header("'YUV4MPEG2' must be followed by a space and the fields"));
    }
    let (mut width, mut height, mut colour, mut interlace) = (None, None, None, '?');
    let mut seen = Vec::new();
    for field in rest.split(|&b| b == b' ').skip(1) {
        let text = String::from_utf8_lossy(field);
        let Some((&tag, value)) = field.split_first() else {
            return Err(header("the header has two spaces in a row (an empty field)"));
        };
        let value = String::from_utf8_lossy(value);
        if tag != b'X' {
            if seen.contains(&tag) {
                return Err(header(format!("header field {} appears twice", char::from(tag))));
            }
            seen.push(tag);
        }
        let bad = |what: &str| header(format!("header field {} has value '{value}': {what}", char::from(tag)));
        match tag {
            b'W' | b'H' => {
                let v: u32 = value.parse().ok().filter(|&v| v > 0).ok_or_else(|| bad("not a positive number of pixels"))?;
                if tag == b'W' { width = Some(v) } else { height = Some(v) }
            }
            b'F' | b'A' => {
                let (n, d) = value.split_once(':').ok_or_else(|| bad("not a ratio N:D"))?;
                let (n, d): (u32, u32) = match (n.parse(), d.parse()) {
                    (Ok(n), Ok(d)) => (n, d),
                    _ => return Err(bad("not a ratio N:D of whole numbers")),
                };
                let ok = if tag == b'F' { n > 0 && d > 0 } else { (n == 0) == (d == 0) };
                if !ok {
                    return Err(bad(if tag == b'F' { "a frame rate needs N and D above 0" } else { "an aspect is N:D above 0, or 0:0 for unknown" }));
                }
            }
            b'I' => {
                if !matches!(&*value, "p" | "t" | "b" | "m" | "?") {
                    return Err(bad("interlacing is p, t, b, m or ?"));
                }
                interlace = value.chars().next().expect("one of the above");
            }
            b'C' => {
                if !COLOURS.contains(&&*value) {
                    return Err(bad(&format!("not a colour format ({})", COLOURS.join(", "))));
                }
                colour = Some(value.into_owned());
            }
            b'X' => {}
            _ => return Err(header(format!("header field '{text}' is not a YUV4MPEG2 field (W H F I A C X)"))),
        }
    }
    let width = width.ok_or_else(|| header("the header has no W field (the frame width)"))?;
    let height = height.ok_or_else(|| header("the header has no H field (the frame height)"))?;
    Ok(Header { width, height, colour: colour.unwrap_or_else(|| "420jpeg".into()), interlace })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(line: &str) -> String {
        parse(line.as_bytes()).unwrap_err().to_string()
    }

    #[test]
    fn good_headers() {
        let h = parse(b"YUV4MPEG2 W1920 H1080 F30000:1001 Ip A1:1 C420mpeg2 XYSCSS=420MPEG2").unwrap();
        assert_eq!((h.width, h.height, h.colour.as_str(), h.interlace, h.interlaced()), (1920, 1080, "420mpeg2", 'p', false));
        assert_eq!(parse(b"YUV4MPEG2 W2 H2 A0:0 I?").unwrap().colour, "420jpeg");
        for (i, interlaced) in [("It", true), ("Ib", true), ("Im", false), ("I?", false), ("", false)] {
            assert_eq!(parse(format!("YUV4MPEG2 W2 H2 {i}").trim_end().as_bytes()).unwrap().interlaced(), interlaced, "{i}");
        }
    }

    #[test]
    fn each_error_names_its_field_and_value() {
        for (line, needles) in [
            ("YUV4MPEG2 W0 H10", &["W", "'0'"][..]),
            ("YUV4MPEG2 W-3 H10", &["W", "'-3'"]),
            ("YUV4MPEG2 W10", &["no H"]),
            ("YUV4MPEG2 H10", &["no W"]),
            ("YUV4MPEG2 W10 H10 C420jpeg\r", &["CR LF"]),
            ("YUV4MPEG2 W10 H10 Iq", &["I", "'q'"]),
            ("YUV4MPEG2 W10 H10 C999", &["C", "'999'"]),
            ("YUV4MPEG2 W10 H10 F0:1", &["F", "'0:1'"]),
            ("YUV4MPEG2 W10 H10 F25", &["F", "'25'"]),
            ("YUV4MPEG2 W10 H10 A1:0", &["A", "'1:0'"]),
            ("YUV4MPEG2 W10 H10 W20", &["W", "twice"]),
            ("YUV4MPEG2 W10 H10 Q7", &["'Q7'"]),
            ("YUV4MPEG2 W10  H10", &["empty field"]),
            ("YUV4MPEG2W10 H10", &["space"]),
            ("YUV4MPEG W10 H10", &["YUV4MPEG2"]),
        ] {
            let e = err(line);
            for n in needles {
                assert!(e.contains(n), "{line:?}: '{e}' should name {n}");
            }
        }
    }

    #[test]
    fn reading_stops_at_the_newline_and_at_the_limit() {
        let mut r = &b"YUV4MPEG2 W4 H4\nFRAME\n"[..];
        assert_eq!(read_line(&mut r).unwrap(), b"YUV4MPEG2 W4 H4");
        assert_eq!(r, b"FRAME\n");
        let long = format!("YUV4MPEG2 X{}", "a".repeat(2000));
        assert!(read_line(&mut long.as_bytes()).unwrap_err().to_string().contains("longer"));
        assert!(read_line(&mut &b""[..]).unwrap_err().to_string().contains("empty"));
        assert!(read_line(&mut &b"YUV4MPEG2 W4"[..]).unwrap_err().to_string().contains("ends inside"));
    }
}
