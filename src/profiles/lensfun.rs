//! lensfun's database of photo lenses and cameras (CC BY-SA 3.0: read where it is installed,
//! never copied into defish): each lens's projection `<type>`, its `<distortion>` at each
//! calibrated focal length, the sensor it was calibrated on, and the cameras' crop factors to
//! match a picture's EXIF against. [`Lens::model`] makes the lens of one picture the way
//! lensfun's own modifier (its 0.3 releases) does: the same interpolation between focal
//! lengths, the same real focal length, the same normalisation of the picture to the
//! calibration's sensor (geometry.md §8).

use std::path::{Path, PathBuf};

use crate::model::{Lensfun, LensfunProjection};

/// A distortion model of lensfun's, with its terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distortion {
    /// PanoTools' `ptlens`: `rd = ru (a ru³ + b ru² + c ru + 1 - a - b - c)`.
    Ptlens([f64; 3]),
    /// `poly3`: `rd = ru (1 - k1 + k1 ru²)`.
    Poly3(f64),
    /// `poly5`: `rd = ru (1 + k1 ru² + k2 ru⁴)`.
    Poly5([f64; 2]),
}

impl Distortion {
    fn name(self) -> &'static str {
        match self {
            Self::Ptlens(_) => "ptlens",
            Self::Poly3(_) => "poly3",
            Self::Poly5(_) => "poly5",
        }
    }

    fn terms(self) -> Vec<f64> {
        match self {
            Self::Ptlens(t) => t.to_vec(),
            Self::Poly3(k) => vec![k],
            Self::Poly5(t) => t.to_vec(),
        }
    }

    fn with_terms(self, t: &[f64]) -> Self {
        match self {
            Self::Ptlens(_) => Self::Ptlens([t[0], t[1], t[2]]),
            Self::Poly3(_) => Self::Poly3(t[0]),
            Self::Poly5(_) => Self::Poly5([t[0], t[1]]),
        }
    }

    /// The coefficients of `rd / ru` in powers of `ru` (see [`Lensfun::poly`]).
    pub fn poly(self) -> [f64; 5] {
        match self {
            Self::Ptlens([a, b, c]) => [1.0 - a - b - c, c, b, a, 0.0],
            Self::Poly3(k1) => [1.0 - k1, 0.0, k1, 0.0, 0.0],
            Self::Poly5([k1, k2]) => [1.0, 0.0, k1, 0.0, k2],
        }
    }
}

/// One lens of the database (a lens calibrated on several sensors is one a sensor).
#[derive(Debug, Clone, PartialEq)]
pub struct Lens {
    /// `<maker>`.
    pub maker: String,
    /// `<model>`: the first is what `--lens-profile` takes; the others are its names in other
    /// languages.
    pub models: Vec<String>,
    /// `<type>`, as written (none: rectilinear).
    pub kind: String,
    /// `<cropfactor>` of the sensor it was calibrated on.
    pub crop: f64,
    /// `<aspect-ratio>` of that sensor, at least 1 (default 3:2).
    pub aspect: f64,
    /// `<mount>`s it fits (a fixed-lens camera's own mount for its lens).
    pub mounts: Vec<String>,
    /// `<center>` in normalised units.
    pub centre: [f64; 2],
    /// `<distortion>` a focal length (mm), in the file's order.
    pub distortion: Vec<(f64, Distortion)>,
    /// `<real-focal-length>` (and `real-focal` of a `<distortion>`): focal length, real focal
    /// length (mm).
    pub real_focal: Vec<(f64, f64)>,
    /// The file it came from.
    pub file: String,
}

/// One camera of the database.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// `<maker>`, every language's.
    pub makers: Vec<String>,
    /// `<model>`, every language's.
    pub models: Vec<String>,
    /// `<cropfactor>`.
    pub crop: f64,
    /// `<mount>`: a fixed-lens camera's is its own, which its lens alone fits.
    pub mount: Option<String>,
}

/// lensfun's lenses and cameras and where they came from.
#[derive(Debug, Clone, Default)]
pub struct Database {
    /// Every lens.
    pub lenses: Vec<Lens>,
    /// Every camera.
    pub cameras: Vec<Camera>,
    /// The mounts the database declares (`<mount>`): each one's `<name>` and the mounts whose
    /// lenses fit it too (`<compat>`: an adapter's, and `Generic` for any interchangeable mount).
    pub mounts: Vec<(String, Vec<String>)>,
    /// Where it came from, for messages and `-v`.
    pub source: String,
}

/// The folders lensfun's database is looked for in: `$LENSFUN_DB` alone where set; else the
/// updates `lensfun-update-data` writes (the user's, then the system's), the user's own
/// folder, then the installed package's.
pub fn folders() -> Vec<PathBuf> {
    if let Some(dir) = std::env::var_os("LENSFUN_DB") {
        return vec![PathBuf::from(dir)];
    }
    let data = std::env::var_os("XDG_DATA_HOME").map(PathBuf::from).or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")));
    let mut out = Vec::new();
    if let Some(d) = &data {
        out.push(d.join("lensfun/updates/version_1"));
    }
    out.push(PathBuf::from("/var/lib/lensfun-updates/version_1"));
    if let Some(d) = &data {
        out.push(d.join("lensfun/version_1"));
        out.push(d.join("lensfun"));
    }
    out.push(PathBuf::from("/usr/local/share/lensfun/version_1"));
    out.push(PathBuf::from("/usr/share/lensfun/version_1"));
    out
}

impl Database {
    /// The first of [`folders`] that holds lensfun's XML files, or `None` where lensfun's
    /// database is not installed.
    pub fn installed() -> Result<Option<Self>, crate::Error> {
        for dir in folders() {
            let has_xml = std::fs::read_dir(&dir).map(|rd| rd.flatten().any(|e| e.path().extension().is_some_and(|x| x == "xml"))).unwrap_or(false);
            if has_xml {
                return Self::from_dir(&dir).map(Some);
            }
        }
        Ok(None)
    }

    /// The lenses and cameras of every `.xml` file in `dir`.
    pub fn from_dir(dir: &Path) -> Result<Self, crate::Error> {
        (|| -> Result<Self, String> {
            let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
                .map_err(|e| format!("cannot read lensfun database {}: {e}", dir.display()))?
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "xml"))
                .collect();
            files.sort();
            let mut db = Database { source: format!("lensfun's database in {}", dir.display()), ..Default::default() };
            // A file that cannot be read is passed over with a warning, as lensfun does.
            for path in &files {
                let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let read = crate::read_text(path).map_err(|e| e.to_string()).and_then(|text| db.read(&text, &name).map_err(|e| e.to_string()));
                if let Err(e) = read {
                    log::warn!("lensfun database file {} is passed over: {e}", path.display());
                }
            }
            Ok(db)
        })()
        .map_err(crate::Error::Profile)
    }

    /// Adds the lenses and cameras of one file's text (none where it is not lensfun's XML).
    pub fn read(&mut self, text: &str, file: &str) -> Result<(), crate::Error> {
        (|| -> Result<(), String> {
            let root = parse(text)?;
            for el in &root.children {
                match el.name.as_str() {
                    "lens" => {
                        if let Some(lens) = lens(el, file) {
                            self.lenses.push(lens);
                        }
                    }
                    "camera" => {
                        let crop = el.child("cropfactor").and_then(|c| c.text.trim().parse().ok()).unwrap_or(0.0);
                        if crop > 0.0 {
                            let mount = el.child("mount").map(|m| m.text.trim().to_owned()).filter(|m| !m.is_empty());
                            self.cameras.push(Camera { makers: el.texts("maker"), models: el.texts("model"), crop, mount });
                        }
                    }
                    "mount" => {
                        if let Some(name) = el.child("name").map(|n| n.text.trim().to_owned()).filter(|n| !n.is_empty()) {
                            self.mounts.push((name, el.texts("compat")));
                        }
                    }
                    _ => {}
                }
            }
            Ok(())
        })()
        .map_err(crate::Error::Profile)
    }

    /// The lenses whose maker, names, type or file hold every one of `words` (as
    /// [`super::Database::search`] compares them).
    pub fn search(&self, words: &[String]) -> Vec<&Lens> {
        let words: Vec<Vec<String>> = words.iter().map(|w| super::runs(w)).filter(|w| !w.is_empty()).collect();
        self.lenses
            .iter()
            .filter(|l| {
                let hay = super::runs(&format!("{} {} {} {}", l.maker, l.models.join(" "), l.kind, l.file));
                words.iter().all(|w| super::holds(&hay, w))
            })
            .collect()
    }

    /// The lenses called `id` (its first `<model>`), one a sensor calibrated on.
    pub fn named(&self, id: &str) -> Vec<&Lens> {
        self.lenses.iter().filter(|l| l.models[0] == id).collect()
    }

    /// The lens of a fixed-lens camera, as lensfun finds a compact's lens where the picture
    /// names none: the lenses that fit the camera (on its mount or one of the mount's
    /// `<compat>`, calibrated on a sensor [`pick`] takes), where they are of one
    /// name; none where several fit (an interchangeable-lens mount, which `Generic` lenses fit
    /// too) or none does.
    pub fn fixed_lens(&self, camera: &Camera) -> Option<&Lens> {
        let mount = camera.mount.as_deref()?;
        let compat: &[String] = self.mounts.iter().find(|(name, _)| name == mount).map_or(&[], |(_, c)| c);
        let mut fits = self
            .lenses
            .iter()
            .filter(|l| l.mounts.iter().any(|m| m == mount || compat.contains(m)))
            .filter(|l| camera.crop / l.crop >= SMALLEST_SENSOR);
        let first = fits.next()?;
        fits.all(|l| l.models[0] == first.models[0]).then_some(first)
    }

    /// The camera of an EXIF `Make` and `Model`, compared without case and spacing.
    pub fn camera(&self, make: &str, model: &str) -> Option<&Camera> {
        let same = |a: &str, b: &str| squash(a) == squash(b);
        self.cameras.iter().find(|c| c.makers.iter().any(|m| same(m, make)) && c.models.iter().any(|m| same(m, model)))
    }
}

/// Lower-case letters and digits only.
fn squash(s: &str) -> String {
    s.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect()
}

/// The least ratio of a camera's crop factor to a lens calibration's that the calibration
/// serves: its sensor at most 4 % smaller than the camera's (lensfun's own bound).
const SMALLEST_SENSOR: f64 = 0.96;

/// Of the lenses of one name (one a sensor), the one for a camera of crop factor `crop`: the
/// calibration's sensor the nearest at or below the camera's in size (crop factor at most the
/// camera's), else one larger by at most 4 % (lensfun's own bound); with no crop factor, the only one.
pub fn pick<'a>(lenses: &[&'a Lens], crop: Option<f64>) -> Result<&'a Lens, crate::Error> {
    (|| -> Result<&'a Lens, String> {
        let crops = || lenses.iter().map(|l| format!("{}", l.crop)).collect::<Vec<_>>().join(", ");
        let name = lenses.first().map(|l| l.models[0].as_str()).unwrap_or("");
        let Some(crop) = crop else {
            return match lenses {
                [one] => Ok(one),
                _ => Err(format!("lensfun lens '{name}' is calibrated on sensors of crop factor {}: give the camera's with --crop-factor", crops())),
            };
        };
        let rank = |l: &Lens| {
            let r = crop / l.crop;
            (r < 1.0, (r.ln().abs() * 1e6) as u64)
        };
        lenses.iter().copied().filter(|l| crop / l.crop >= SMALLEST_SENSOR).min_by_key(|l| rank(l)).ok_or_else(|| {
            format!("lensfun lens '{name}' is calibrated on sensors of crop factor {}, larger than the camera's {crop}: its calibration does not reach the corners", crops())
        })
    })()
    .map_err(crate::Error::Profile)
}

/// lensfun's spline through four values (the outer two may be missing), at `t` in [0, 1]
/// between the middle two: Hermite, with tangents half the difference of the neighbours.
fn spline(y1: Option<f64>, y2: f64, y3: f64, y4: Option<f64>, t: f64) -> f64 {
    let tg2 = y1.map_or(y3 - y2, |y1| (y3 - y1) * 0.5);
    let tg3 = y4.map_or(y3 - y2, |y4| (y4 - y2) * 0.5);
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y2 + (t3 - 2.0 * t2 + t) * tg2 + (-2.0 * t3 + 3.0 * t2) * y3 + (t3 - t2) * tg3
}

/// The two values below `focal` and the two above (nearest first), as lensfun's interpolation
/// takes them; `Err` holds an exact match.
#[allow(clippy::type_complexity)]
fn neighbours<T: Copy>(at: &[(f64, T)], focal: f64) -> Result<[Option<(f64, T)>; 4], T> {
    let mut s: [Option<(f64, T)>; 4] = [None; 4];
    for &(f, v) in at {
        if f == focal {
            return Err(v);
        }
        let below = |i: usize, s: &[Option<(f64, T)>; 4]| s[i].is_none_or(|(g, _)| f > g);
        let above = |i: usize, s: &[Option<(f64, T)>; 4]| s[i].is_none_or(|(g, _)| f < g);
        if f < focal {
            if below(1, &s) {
                s[0] = s[1];
                s[1] = Some((f, v));
            } else if below(0, &s) {
                s[0] = Some((f, v));
            }
        } else if above(2, &s) {
            s[3] = s[2];
            s[2] = Some((f, v));
        } else if above(3, &s) {
            s[3] = Some((f, v));
        }
    }
    Ok(s)
}

impl Lens {
    /// The projection, or the reason there is none defish models.
    pub fn projection(&self) -> Result<LensfunProjection, crate::Error> {
        LensfunProjection::from_name(&self.kind).ok_or_else(|| {
            crate::Error::Profile(format!("lensfun lens '{}' is of type '{}', which is no lens projection defish models", self.models[0], self.kind))
        })
    }

    /// The focal lengths it was calibrated at, ascending.
    pub fn focals(&self) -> Vec<f64> {
        let mut f: Vec<f64> = self.distortion.iter().map(|d| d.0).collect();
        f.sort_by(f64::total_cmp);
        f.dedup();
        f
    }

    /// The distortion at `focal` as lensfun interpolates it: the first model the file names,
    /// its terms times their focal length through lensfun's spline and divided by `focal` (the
    /// nearest calibration's outside their range); `None` where it has none.
    pub fn distortion_at(&self, focal: f64) -> Option<Distortion> {
        let first = self.distortion.first()?.1;
        let same: Vec<(f64, Distortion)> = self.distortion.iter().copied().filter(|(_, d)| d.name() == first.name()).collect();
        let s = match neighbours(&same, focal) {
            Err(exact) => return Some(exact),
            Ok(s) => s,
        };
        let (Some(lo), Some(hi)) = (s[1], s[2]) else { return s[1].or(s[2]).map(|x| x.1) };
        let t = (focal - lo.0) / (hi.0 - lo.0);
        let n = first.terms().len();
        let terms: Vec<f64> = (0..n)
            .map(|i| {
                let y = |x: Option<(f64, Distortion)>| x.map(|(f, d)| d.terms()[i] * f);
                spline(y(s[0]), lo.1.terms()[i] * lo.0, hi.1.terms()[i] * hi.0, y(s[3]), t) / focal
            })
            .collect();
        Some(first.with_terms(&terms))
    }

    /// The real focal length at `focal` where the database measured one, interpolated as the
    /// distortion is (without the focal-length weighting).
    pub fn real_focal_at(&self, focal: f64) -> Option<f64> {
        let s = match neighbours(&self.real_focal, focal) {
            Err(exact) => return Some(exact),
            Ok(s) => s,
        };
        let (Some(lo), Some(hi)) = (s[1], s[2]) else { return s[1].or(s[2]).map(|x| x.1) };
        Some(spline(s[0].map(|x| x.1), lo.1, hi.1, s[3].map(|x| x.1), (focal - lo.0) / (hi.0 - lo.0)))
    }

    /// The lens of a `width × height` picture taken at `focal` mm with a camera of crop factor
    /// `crop`.
    pub fn model(&self, focal: f64, crop: f64, width: u32, height: u32) -> Result<Lensfun, crate::Error> {
        (|| -> Result<Lensfun, String> {
            let projection = self.projection().map_err(|e| e.to_string())?;
            let poly = self.distortion_at(focal).map_or([1.0, 0.0, 0.0, 0.0, 0.0], Distortion::poly);
            // lensfun's modifier takes a measured real focal length over the polynomial's
            // magnification at the centre, which its PanoTools form does not keep at 1.
            let focal_used = self.real_focal_at(focal).map_or(focal, |r| r / poly[0]);
            let m = Lensfun {
                projection,
                poly,
                focal: focal_used,
                lens_crop: self.crop,
                aspect: self.aspect,
                centre: self.centre,
                crop,
                size: [f64::from(width), f64::from(height)],
                dx: 0.0,
            };
            crate::model::Calibrated::check(&m).map_err(|e| format!("lensfun lens '{}' at {focal} mm: {e}", self.models[0]))?;
            Ok(m)
        })()
        .map_err(crate::Error::Profile)
    }

    /// One line for `lens search`: the ID, maker and type, the crop factor, the focal lengths,
    /// the source.
    pub fn line(&self) -> String {
        let focals: Vec<String> = self.focals().iter().map(|f| format!("{f}")).collect();
        let focals = if focals.is_empty() { "no distortion calibrated".to_owned() } else { format!("{} mm", focals.join(", ")) };
        format!("{}\t{} {}, crop {}\t{focals}\tlensfun {}", self.models[0], self.maker, self.kind, self.crop, self.file)
    }

    /// The lens as `lens search --json` prints it.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "id": self.models[0], "maker": self.maker, "model": self.models[0], "type": self.kind,
            "crop_factor": self.crop, "aspect_ratio": self.aspect, "focal_lengths": self.focals(),
            "file": self.file, "source": "lensfun",
        })
    }
}

/// A lens element, or `None` where lensfun would pass it over (no model or crop factor).
fn lens(el: &Element, file: &str) -> Option<Lens> {
    let models = el.texts("model");
    let crop: f64 = el.child("cropfactor")?.text.trim().parse().ok().filter(|c: &f64| *c > 0.0)?;
    if models.is_empty() {
        return None;
    }
    let aspect = el.child("aspect-ratio").and_then(|a| {
        let t = a.text.trim();
        let v = match t.split_once(':') {
            Some((p, q)) => p.trim().parse::<f64>().ok()? / q.trim().parse::<f64>().ok()?,
            None => t.parse().ok()?,
        };
        (v > 0.0).then(|| v.max(1.0 / v))
    });
    let num = |e: &Element, k: &str| e.attr(k).and_then(|v| v.trim().parse::<f64>().ok());
    let centre = el.child("center").map_or([0.0, 0.0], |c| [num(c, "x").unwrap_or(0.0), num(c, "y").unwrap_or(0.0)]);
    let mut distortion = Vec::new();
    let mut real_focal = Vec::new();
    for cal in el.children.iter().filter(|c| c.name == "calibration") {
        for d in &cal.children {
            let Some(focal) = num(d, "focal") else { continue };
            let z = |k: &str| num(d, k).unwrap_or(0.0);
            match (d.name.as_str(), d.attr("model")) {
                ("distortion", Some(m)) => {
                    let model = match m {
                        "ptlens" => Distortion::Ptlens([z("a"), z("b"), z("c")]),
                        "poly3" => Distortion::Poly3(z("k1")),
                        "poly5" => Distortion::Poly5([z("k1"), z("k2")]),
                        _ => continue,
                    };
                    distortion.push((focal, model));
                    if let Some(r) = num(d, "real-focal") {
                        real_focal.push((focal, r));
                    }
                }
                ("real-focal-length", _) => {
                    if let Some(r) = num(d, "real-focal") {
                        real_focal.push((focal, r));
                    }
                }
                _ => {}
            }
        }
    }
    Some(Lens {
        maker: el.texts("maker").into_iter().next().unwrap_or_default(),
        models,
        kind: el.child("type").map_or_else(|| "rectilinear".to_owned(), |t| t.text.trim().to_owned()),
        crop,
        aspect: aspect.unwrap_or(1.5),
        mounts: el.texts("mount"),
        centre,
        distortion,
        real_focal,
        file: file.to_owned(),
    })
}

/// An XML element: its name, attributes, text and children.
#[derive(Debug, Default)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    children: Vec<Element>,
}

impl Element {
    fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    /// The trimmed texts of every child `name`, the one without `lang` first.
    fn texts(&self, name: &str) -> Vec<String> {
        let mut v: Vec<&Element> = self.children.iter().filter(|c| c.name == name).collect();
        v.sort_by_key(|c| c.attr("lang").is_some());
        v.iter().map(|c| c.text.split_whitespace().collect::<Vec<_>>().join(" ")).filter(|s| !s.is_empty()).collect()
    }

    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// The file's root element with everything under it.
fn parse(text: &str) -> Result<Element, String> {
    use quick_xml::events::{BytesStart, Event};
    let bad = |e: &dyn std::fmt::Display| format!("not valid XML: {e}");
    // Only these elements' attributes are read (the vignetting and TCA calibrations, most of
    // the database, are passed over).
    const READ: [&[u8]; 3] = [b"distortion", b"real-focal-length", b"center"];
    let start = |e: &BytesStart| -> Result<Element, String> {
        let mut el = Element { name: String::from_utf8_lossy(e.name().as_ref()).into_owned(), ..Default::default() };
        if !READ.contains(&e.name().as_ref()) {
            return Ok(el);
        }
        for a in e.attributes() {
            let a = a.map_err(|e| bad(&e))?;
            let v = a.normalized_value(quick_xml::XmlVersion::Implicit1_0).map_err(|e| bad(&e))?.into_owned();
            el.attrs.push((String::from_utf8_lossy(a.key.as_ref()).into_owned(), v));
        }
        Ok(el)
    };
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack: Vec<Element> = vec![Element::default()];
    loop {
        match reader.read_event().map_err(|e| bad(&e))? {
            Event::Start(e) => stack.push(start(&e)?),
            Event::Empty(e) => {
                let el = start(&e)?;
                stack.last_mut().expect("the document").children.push(el);
            }
            Event::End(_) => {
                let el = stack.pop().expect("the reader checks nesting");
                stack.last_mut().ok_or_else(|| bad(&"unbalanced end tag"))?.children.push(el);
            }
            Event::Text(t) => stack.last_mut().expect("the document").text.push_str(&t.xml10_content().map_err(|e| bad(&e))?),
            Event::GeneralRef(r) => {
                let name = r.decode().map_err(|e| bad(&e))?.into_owned();
                let predefined = [("lt", '<'), ("gt", '>'), ("amp", '&'), ("apos", '\''), ("quot", '"')];
                let c = r.resolve_char_ref().map_err(|e| bad(&e))?.or_else(|| predefined.iter().find(|(n, _)| *n == name).map(|p| p.1));
                stack.last_mut().expect("the document").text.push(c.ok_or_else(|| bad(&format!("the entity '&{name};'")))?);
            }
            Event::Eof => break,
            _ => {}
        }
    }
    let mut doc = stack.pop().filter(|_| stack.is_empty()).ok_or_else(|| bad(&"an element is not closed"))?;
    doc.children.pop().filter(|r| r.name == "lensdatabase").ok_or_else(|| "no <lensdatabase> element".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// lensfun's spline: through its middle points, linear where both outer ones are missing,
    /// and its interpolation of a lens's terms weighted by the focal length.
    #[test]
    fn interpolation_between_focal_lengths() {
        assert_eq!(spline(None, 2.0, 4.0, None, 0.25), 2.5);
        assert_eq!(spline(Some(0.0), 2.0, 4.0, Some(6.0), 0.0), 2.0);
        let text = r#"<lensdatabase><lens><maker>M</maker><model>Zoom &amp; co</model><cropfactor>1.5</cropfactor>
            <calibration><distortion model="poly3" focal="10" k1="0.02"/><distortion model="poly3" focal="20" k1="0.01"/>
            <real-focal-length focal="10" real-focal="10.4"/></calibration></lens></lensdatabase>"#;
        let mut db = Database::default();
        db.read(text, "t.xml").unwrap();
        let l = &db.lenses[0];
        assert_eq!((l.models[0].as_str(), l.aspect, l.kind.as_str()), ("Zoom & co", 1.5, "rectilinear"));
        // (0.02 * 10 + 0.01 * 20) / 2 / 15 at the middle: both ends missing, so linear.
        let Some(Distortion::Poly3(k)) = l.distortion_at(15.0) else { panic!() };
        assert!((k - 0.2 / 15.0).abs() < 1e-15, "{k}");
        assert_eq!(l.distortion_at(30.0), Some(Distortion::Poly3(0.01)), "the nearest outside the range");
        assert_eq!(l.real_focal_at(20.0), Some(10.4));
        let m = l.model(10.0, 1.5, 300, 200).unwrap();
        assert!((m.focal - 10.4 / 0.98).abs() < 1e-12, "{}", m.focal);
    }

    /// A folder with a broken file: the others' lenses are read, the broken one passed over;
    /// a lens without a crop factor (which lensfun refuses) is left out.
    #[test]
    fn a_broken_file_is_passed_over() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.xml"), "<lensdatabase><lens><maker>X</maker><model>Cut").unwrap();
        let good = "<lensdatabase><lens><maker>Y</maker><model>Good</model><cropfactor>2</cropfactor></lens><lens><maker>Y</maker><model>No crop</model></lens></lensdatabase>";
        std::fs::write(dir.path().join("b.xml"), good).unwrap();
        std::fs::write(dir.path().join("c.txt"), "not a database file").unwrap();
        let db = Database::from_dir(dir.path()).unwrap();
        let names: Vec<&str> = db.lenses.iter().map(|l| l.models[0].as_str()).collect();
        assert_eq!(names, ["Good"]);
        assert_eq!((db.lenses[0].crop, db.lenses[0].file.as_str()), (2.0, "b.xml"));
    }

    #[test]
    fn a_lens_of_several_sensors_is_picked_by_the_cameras_crop_factor() {
        let mk = |crop: f64| Lens { maker: "S".into(), models: vec!["L".into()], kind: "equisolid".into(), crop, aspect: 1.5, mounts: vec![], centre: [0.0; 2], distortion: vec![], real_focal: vec![], file: String::new() };
        let (a, b, c) = (mk(1.0), mk(1.523), mk(1.62));
        let all = [&a, &b, &c];
        assert_eq!(pick(&all, Some(1.6)).unwrap().crop, 1.523);
        assert_eq!(pick(&all, Some(1.0)).unwrap().crop, 1.0);
        assert_eq!(pick(&all, Some(1.62)).unwrap().crop, 1.62);
        assert_eq!(pick(&all, Some(1.58)).unwrap().crop, 1.523, "the nearest smaller sensor first");
        assert_eq!(pick(&[&c], Some(1.58)).unwrap().crop, 1.62, "else one larger by 4 % at most");
        assert!(pick(&all, None).unwrap_err().to_string().contains("--crop-factor"));
        assert!(pick(&[&c], Some(1.2)).unwrap_err().to_string().contains("larger than the camera's"));
    }

    /// A fixed-lens camera's lens is the one that fits its mount; a mount that `Generic` lenses
    /// fit too (an interchangeable one) has none, however few of its own lenses the database
    /// holds; nor has a camera whose mount's only lens was calibrated on a smaller sensor.
    #[test]
    fn a_fixed_lens_is_the_only_one_on_its_mount() {
        let text = r#"<lensdatabase>
            <mount><name>Sys</name><compat>Generic</compat></mount>
            <camera><maker>A</maker><model>Compact</model><mount>aCompact</mount><cropfactor>5.6</cropfactor></camera>
            <camera><maker>A</maker><model>Body</model><mount>Sys</mount><cropfactor>1.5</cropfactor></camera>
            <camera><maker>A</maker><model>Small</model><mount>aSmall</mount><cropfactor>5</cropfactor></camera>
            <lens><maker>A</maker><model>Compact lens</model><mount>aCompact</mount><cropfactor>5.6</cropfactor></lens>
            <lens><maker>A</maker><model>Sys lens</model><mount>Sys</mount><cropfactor>1.5</cropfactor></lens>
            <lens><maker>Generic</maker><model>Standard</model><mount>Generic</mount><cropfactor>1</cropfactor></lens>
            <lens><maker>A</maker><model>Small lens</model><mount>aSmall</mount><cropfactor>6</cropfactor></lens>
            </lensdatabase>"#;
        let mut db = Database::default();
        db.read(text, "t.xml").unwrap();
        let fixed = |model: &str| db.fixed_lens(db.camera("A", model).unwrap()).map(|l| l.models[0].clone());
        assert_eq!(fixed("Compact").as_deref(), Some("Compact lens"));
        assert_eq!(fixed("Body"), None, "Generic lenses fit an interchangeable mount too");
        assert_eq!(fixed("Small"), None, "calibrated on a smaller sensor");
    }
}
