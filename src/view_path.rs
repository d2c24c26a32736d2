//! A virtual camera for streams (`--view-path FILE.csv`, geometry.md §12): key frames of the view's
//! yaw, pitch, roll and horizontal field of view, interpolated linearly between them and held
//! before the first and after the last.

use std::path::Path;

use crate::Error;

/// One key frame: frame index (from 0) and the view there (degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// The frame it is at.
    pub frame: u64,
    /// Yaw, pitch, roll.
    pub yaw_pitch_roll: [f64; 3],
    /// Horizontal field of view.
    pub hfov: f64,
}

/// The key frames of a view path, in frame order.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewPath {
    keys: Vec<Key>,
    /// The file's line of each key frame (from 1).
    lines: Vec<usize>,
    /// Where it was read from, for errors (empty when parsed from text).
    source: String,
}

impl ViewPath {
    /// Reads a view path file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = crate::read_text(path).map_err(|e| Error::ViewPath(format!("cannot read view path {}: {e}", path.display())))?;
        let source = path.display().to_string();
        let parsed = Self::parse_text(&text).map_err(|e| Error::ViewPath(format!("view path {source}: {e}")))?;
        Ok(Self { source, ..parsed })
    }

    /// Runs `check` on every key frame; the first that fails is an error naming the file, the
    /// key frame's line and its frame.
    pub fn check_each<E: std::fmt::Display>(&self, mut check: impl FnMut(&Key) -> Result<(), E>) -> Result<(), Error> {
        for (k, line) in self.keys.iter().zip(&self.lines) {
            check(k).map_err(|e| {
                let file = if self.source.is_empty() { String::new() } else { format!(" {}", self.source) };
                Error::ViewPath(format!("view path{file}: line {line} (frame {}): {e}", k.frame))
            })?;
        }
        Ok(())
    }

    /// Parses the CSV: the header `frame,yaw,pitch,roll,hfov`, then one key frame a line, frames
    /// rising (blank lines skipped; a spreadsheet's UTF-8 byte order mark too).
    pub fn parse(text: &str) -> Result<Self, Error> {
        Self::parse_text(text).map_err(Error::ViewPath)
    }

    fn parse_text(text: &str) -> Result<Self, String> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let (h, header) = lines.next().ok_or("the file is empty")?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        if names != ["frame", "yaw", "pitch", "roll", "hfov"] {
            return Err(format!("line {} is '{}'; the header is frame,yaw,pitch,roll,hfov", h + 1, header.trim()));
        }
        let (mut keys, mut key_lines): (Vec<Key>, Vec<usize>) = (Vec::new(), Vec::new());
        for (i, line) in lines {
            let n = i + 1;
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() != 5 {
                return Err(format!("line {n} has {} values where the header has 5", cells.len()));
            }
            let frame: u64 = cells[0].parse().map_err(|_| format!("line {n}: frame '{}' is not a whole number", cells[0]))?;
            let num = |k: usize| -> Result<f64, String> {
                let v: f64 = cells[k].parse().map_err(|_| format!("line {n}: {} '{}' is not a number", names[k], cells[k]))?;
                if v.is_finite() { Ok(v) } else { Err(format!("line {n}: {} '{}' is not finite", names[k], cells[k])) }
            };
            let key = Key { frame, yaw_pitch_roll: [num(1)?, num(2)?, num(3)?], hfov: num(4)? };
            if let Some(last) = keys.last() {
                if frame <= last.frame {
                    return Err(format!("line {n}: frame {frame} does not come after frame {}", last.frame));
                }
            }
            keys.push(key);
            key_lines.push(n);
        }
        if keys.is_empty() {
            return Err("no key frames after the header".into());
        }
        Ok(Self { keys, lines: key_lines, source: String::new() })
    }

    /// The view at `frame`: linear between the key frames around it, held outside them.
    pub fn at(&self, frame: u64) -> Key {
        let (first, last) = (self.keys[0], self.keys[self.keys.len() - 1]);
        if frame <= first.frame {
            return Key { frame, ..first };
        }
        if frame >= last.frame {
            return Key { frame, ..last };
        }
        let i = self.keys.partition_point(|k| k.frame <= frame);
        let (a, b) = (self.keys[i - 1], self.keys[i]);
        let t = (frame - a.frame) as f64 / (b.frame - a.frame) as f64;
        let lerp = |x: f64, y: f64| x + (y - x) * t;
        Key {
            frame,
            yaw_pitch_roll: [0, 1, 2].map(|k| lerp(a.yaw_pitch_roll[k], b.yaw_pitch_roll[k])),
            hfov: lerp(a.hfov, b.hfov),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds() {
        let p = ViewPath::parse("frame,yaw,pitch,roll,hfov\n2,0,0,0,90\n6,40,-20,8,110\n").unwrap();
        assert_eq!(p.at(0).yaw_pitch_roll, [0.0; 3]);
        assert_eq!(p.at(4), Key { frame: 4, yaw_pitch_roll: [20.0, -10.0, 4.0], hfov: 100.0 });
        assert_eq!(p.at(9).hfov, 110.0);
        // As a spreadsheet saves it: a byte order mark, CRLF line ends, spaces after commas.
        let sheet = ViewPath::parse("\u{feff}frame, yaw, pitch, roll, hfov\r\n2, 0, 0, 0, 90\r\n6, 40, -20, 8, 110\r\n").unwrap();
        assert_eq!(sheet.keys, p.keys);
    }

    #[test]
    fn checks_name_the_key_frames_line() {
        let p = ViewPath::parse("frame,yaw,pitch,roll,hfov\n\n0,0,0,0,90\n7,0,0,0,200\n").unwrap();
        let e = p.check_each(|k| if k.hfov < 180.0 { Ok(()) } else { Err("too wide") }).unwrap_err();
        assert_eq!(e.to_string(), "view path: line 4 (frame 7): too wide");
        assert!(p.check_each(|_| Ok::<(), &str>(())).is_ok());
    }

    #[test]
    fn errors_name_the_line() {
        for (text, needle) in [
            ("", "empty"),
            ("frame,yaw,pitch\n", "header"),
            ("\n\nyaw,frame,pitch,roll,hfov\n", "line 3 is 'yaw,frame"),
            ("frame,yaw,pitch,roll,hfov\n", "no key frames"),
            ("frame,yaw,pitch,roll,hfov\n0,0,0,0,90\n0,1,0,0,90\n", "line 3"),
            ("frame,yaw,pitch,roll,hfov\n0,x,0,0,90\n", "yaw 'x'"),
            ("frame,yaw,pitch,roll,hfov\n0,0,0,0\n", "line 2 has 4"),
            ("frame,yaw,pitch,roll,hfov\n-1,0,0,0,90\n", "frame '-1'"),
        ] {
            let e = ViewPath::parse(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
