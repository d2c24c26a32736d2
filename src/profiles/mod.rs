//! Lens profiles: Gyroflow's database of calibrated cameras (action cameras, drones, phones,
//! cinema cameras; CC0 1.0), shipped inside defish as the table `assets/lens-profiles/`
//! packs, or read from a checkout of it (`--lens-db DIR`). Every profile is the OpenCV fisheye
//! (Kannala-Brandt) model at the size it was calibrated at; [`Profile::calibration`] makes it
//! the lens `--calib` would read from the same numbers.

pub mod auto;
pub mod lensfun;

use std::path::Path;

use crate::calib::{Calibration, Origin};
use crate::model::{Digital, KannalaBrandt, Model, Stretch};

/// The packed table (see `assets/lens-profiles/README.md`).
const SHIPPED: &[u8] = include_bytes!("../../assets/lens-profiles/gyroflow.tsv.gz");

/// One camera's calibration, as Gyroflow's database has it.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// What `--lens-profile` takes: the profile's `identifier` where it has a unique one, else
    /// its file's path in the database without `.json`.
    pub id: String,
    /// `camera_brand`.
    pub brand: String,
    /// `camera_model`.
    pub model: String,
    /// `lens_model`.
    pub lens: String,
    /// `camera_setting`.
    pub setting: String,
    /// `note`.
    pub note: String,
    /// The size of the pictures it is for: `calib_dimension`, or a compatible setting's
    /// `width` and `height`.
    pub size: (u32, u32),
    /// `calib_dimension`: the size its numbers were calibrated at (a compatible setting's are
    /// its profile's, scaled to [`Profile::size`] as any calibration is).
    pub calibrated: (u32, u32),
    /// `fps`.
    pub fps: f64,
    /// The camera matrix: fx, skew, cx, fy, cy (px, integer-centred as OpenCV's).
    pub k: [f64; 5],
    /// k1..k4.
    pub d: [f64; 4],
    /// `input_horizontal_stretch`, `input_vertical_stretch`.
    pub stretch: (f64, f64),
    /// `digital_lens`: a further stretch the camera applied (GoPro SuperView, HyperView), or
    /// empty.
    pub digital_lens: String,
    /// `crop`: the stabilisation's crop of a compatible setting (the picture is the middle
    /// `crop` of the calibrated one's width and height, scaled up to the frame), 1 where none.
    pub crop: f64,
    /// `asymmetrical`: the calibration's principal point is its own (Gyroflow places every
    /// other profile's at the frame's centre).
    pub asymmetrical: bool,
    /// `official`.
    pub official: bool,
    /// `RMS_error` of the calibration, px.
    pub rms: f64,
    /// The file in the database.
    pub file: String,
}

/// A database of profiles and where it came from.
#[derive(Debug, Clone)]
pub struct Database {
    /// Every profile.
    pub profiles: Vec<Profile>,
    /// Where it came from, for messages and `-v`.
    pub source: String,
}

impl Database {
    /// The database shipped inside defish.
    pub fn shipped() -> Result<Self, crate::Error> {
        (|| -> Result<Self, String> {
            use std::io::Read;
            let mut text = String::new();
            flate2::read::GzDecoder::new(SHIPPED).read_to_string(&mut text).map_err(|e| format!("the shipped lens profiles cannot be read: {e}"))?;
            let mut source = "Gyroflow's lens profiles (shipped)".to_owned();
            let mut profiles = Vec::new();
            for (n, line) in text.lines().enumerate() {
                if let Some(head) = line.strip_prefix("# ") {
                    source = head.to_owned();
                    continue;
                }
                profiles.push(row(line).ok_or_else(|| format!("the shipped lens profiles: line {} is not a profile", n + 1))?);
            }
            profiles.iter_mut().for_each(Profile::widen);
            profiles.retain(Profile::a_resize);
            Ok(Self { profiles, source })
        })()
        .map_err(crate::Error::Profile)
    }

    /// The profiles of a checkout of Gyroflow's database (`lens_profiles`, its JSON files in
    /// folders by brand), newer than the shipped one. Files that are not OpenCV fisheye
    /// profiles are passed over.
    pub fn from_dir(dir: &Path) -> Result<Self, crate::Error> {
        (|| -> Result<Self, String> {
            let mut files = Vec::new();
            let mut dirs = vec![dir.to_owned()];
            while let Some(d) = dirs.pop() {
                let entries = std::fs::read_dir(&d).map_err(|e| format!("cannot read lens database {}: {e}", d.display()))?;
                for entry in entries {
                    let path = entry.map_err(|e| format!("cannot read lens database {}: {e}", d.display()))?.path();
                    if path.is_dir() {
                        dirs.push(path);
                    } else if path.extension().is_some_and(|e| e == "json") {
                        files.push(path);
                    }
                }
            }
            files.sort();
            let mut parsed: Vec<(String, serde_json::Value)> = Vec::new();
            for path in &files {
                let text = crate::read_text(path).map_err(|e| format!("cannot read lens profile {}: {e}", path.display()))?;
                let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { continue };
                let rel = path.strip_prefix(dir).unwrap_or(path).to_string_lossy().into_owned();
                parsed.push((rel, v));
            }
            // As assets/lens-profiles/pack.py packs them: a profile's identifier is its ID where
            // no other profile has it; a compatible setting is kept where no profile and no other
            // setting has its identifier.
            let base: Vec<(Profile, &serde_json::Value)> = parsed.iter().filter_map(|(rel, v)| Some((json_profile(rel, v)?, v))).collect();
            let mut count: std::collections::HashMap<&str, (usize, usize)> = std::collections::HashMap::new();
            for (_, v) in &base {
                count.entry(v["identifier"].as_str().unwrap_or("")).or_default().0 += 1;
                for (id, _) in settings(v) {
                    count.entry(id).or_default().1 += 1;
                }
            }
            let mut profiles = Vec::new();
            for (mut p, v) in base {
                let ident = v["identifier"].as_str().unwrap_or("");
                if !ident.is_empty() && count[ident].0 == 1 {
                    p.id = ident.to_owned();
                }
                let kept: Vec<Profile> = settings(v).filter(|(id, _)| count[id] == (0, 1)).map(|(id, c)| p.setting(id, c)).collect();
                profiles.push(p);
                profiles.extend(kept);
            }
            profiles.iter_mut().for_each(Profile::widen);
            profiles.retain(Profile::a_resize);
            if profiles.is_empty() {
                return Err(format!("lens database {} holds no OpenCV fisheye profiles (Gyroflow's JSON files)", dir.display()));
            }
            let source = format!("lens database {} ({} profiles)", dir.display(), profiles.len());
            Ok(Self { profiles, source })
        })()
        .map_err(crate::Error::Profile)
    }

    /// The shipped database, or the one in `dir`.
    pub fn open(dir: Option<&Path>) -> Result<Self, crate::Error> {
        match dir {
            Some(d) => Self::from_dir(d),
            None => Self::shipped(),
        }
    }

    /// The profiles whose brand, model, lens, setting, note, size, digital lens or ID hold every
    /// one of `words`, case-insensitively, in the database's order. Words and texts are compared as
    /// runs of letters and of digits: a number matches a whole number (`11` finds `HERO11`,
    /// not `119.88 fps`), letters the start of a word (`lin` finds `Linear`).
    pub fn search(&self, words: &[String]) -> Vec<&Profile> {
        use std::fmt::Write;
        let words: Vec<Vec<String>> = words.iter().map(|w| runs(w)).filter(|w| !w.is_empty()).collect();
        let (mut text, mut lower) = (String::new(), String::new());
        self.profiles
            .iter()
            .filter(|p| {
                text.clear();
                let _ = write!(text, "{} {} {} {} {} {} {}x{} {}", p.id, p.brand, p.model, p.lens, p.setting, p.note, p.size.0, p.size.1, p.digital_lens);
                // Each run of a word is part of the lower-cased text where the profile matches:
                // the runs are made only where that holds (a few profiles of thousands).
                lower.clear();
                if text.is_ascii() {
                    lower.push_str(&text);
                    lower.make_ascii_lowercase();
                } else {
                    lower.extend(text.chars().flat_map(char::to_lowercase));
                }
                words.iter().all(|w| w.iter().all(|r| lower.contains(r.as_str()))) && {
                    let hay = runs(&text);
                    words.iter().all(|w| holds(&hay, w))
                }
            })
            .collect()
    }

    /// The profile `id`, or an error that says how to find one.
    pub fn get(&self, id: &str) -> Result<&Profile, crate::Error> {
        self.profiles.iter().find(|p| p.id == id).ok_or_else(|| {
            crate::Error::Profile(format!("no lens profile '{id}' in {}; `defish lens search WORD...` lists the profiles and their IDs", self.source))
        })
    }
}

/// The runs of letters and of digits of `text`, lower-cased.
pub(crate) fn runs(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut kind = 0u8;
    for c in text.chars() {
        let k = if c.is_ascii_digit() { 1 } else if c.is_alphanumeric() { 2 } else { 0 };
        if k == 0 {
            kind = 0;
            continue;
        }
        if k != kind {
            out.push(String::new());
            kind = k;
        }
        out.last_mut().expect("pushed").extend(c.to_lowercase());
    }
    out
}

/// Whether the runs `hay` hold the word `w` (its runs in a row: all but the last equal, the
/// last equal if a number, the start of one if letters).
pub(crate) fn holds(hay: &[String], w: &[String]) -> bool {
    let n = w.len();
    hay.windows(n).any(|h| {
        h[..n - 1] == w[..n - 1] && {
            let (a, b) = (&h[n - 1], &w[n - 1]);
            if b.starts_with(|c: char| c.is_ascii_digit()) { a == b } else { a.starts_with(b.as_str()) }
        }
    })
}

/// One line of the packed table (see `assets/lens-profiles/pack.py` for its columns).
fn row(line: &str) -> Option<Profile> {
    let f: Vec<&str> = line.split('\t').collect();
    if f.len() != 28 {
        return None;
    }
    let n = |i: usize| f[i].parse::<f64>().ok();
    let file = f[24].to_owned();
    let id = if f[0].is_empty() { file.strip_suffix(".json").unwrap_or(&file).to_owned() } else { f[0].to_owned() };
    Some(Profile {
        id,
        brand: f[1].to_owned(),
        model: f[2].to_owned(),
        lens: f[3].to_owned(),
        setting: f[4].to_owned(),
        note: f[5].to_owned(),
        size: (f[6].parse().ok()?, f[7].parse().ok()?),
        calibrated: (f[25].parse().ok()?, f[26].parse().ok()?),
        fps: n(8)?,
        k: [n(9)?, n(10)?, n(11)?, n(12)?, n(13)?],
        d: [n(14)?, n(15)?, n(16)?, n(17)?],
        stretch: (n(18)?, n(19)?),
        digital_lens: f[21].to_owned(),
        crop: n(27)?,
        asymmetrical: f[20] == "1",
        official: f[22] == "1",
        rms: n(23)?,
        file,
    })
}

/// A profile of a database checkout's JSON file `rel`, where it is one of the OpenCV fisheye
/// model (`distortion_model` null, `fisheye_params` with a camera matrix and four
/// coefficients), its ID the file's path without `.json`.
fn json_profile(rel: &str, v: &serde_json::Value) -> Option<Profile> {
    if !v["distortion_model"].is_null() {
        return None;
    }
    let fp = &v["fisheye_params"];
    let k = fp["camera_matrix"].as_array()?;
    let m = |r: usize, c: usize| k.get(r)?.as_array()?.get(c)?.as_f64();
    let d: Vec<f64> = fp["distortion_coeffs"].as_array()?.iter().filter_map(serde_json::Value::as_f64).collect();
    let [k1, k2, k3, k4] = d[..] else { return None };
    let text = |key: &str| v[key].as_str().map(|s| s.split_whitespace().collect::<Vec<_>>().join(" ")).unwrap_or_default();
    let dim = &v["calib_dimension"];
    let size = (u32::try_from(dim["w"].as_u64()?).ok()?, u32::try_from(dim["h"].as_u64()?).ok()?);
    Some(Profile {
        id: rel.strip_suffix(".json").unwrap_or(rel).to_owned(),
        brand: text("camera_brand"),
        model: text("camera_model"),
        lens: text("lens_model"),
        setting: text("camera_setting"),
        note: text("note"),
        size,
        calibrated: size,
        fps: v["fps"].as_f64().unwrap_or(0.0),
        k: [m(0, 0)?, m(0, 1)?, m(0, 2)?, m(1, 1)?, m(1, 2)?],
        d: [k1, k2, k3, k4],
        stretch: (v["input_horizontal_stretch"].as_f64().unwrap_or(1.0), v["input_vertical_stretch"].as_f64().unwrap_or(1.0)),
        digital_lens: match &v["digital_lens"] {
            serde_json::Value::Null => String::new(),
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        },
        crop: v["crop"].as_f64().unwrap_or(1.0),
        asymmetrical: v["asymmetrical"].as_bool().unwrap_or(false),
        official: v["official"].as_bool().unwrap_or(false),
        rms: fp["RMS_error"].as_f64().unwrap_or(0.0),
        file: rel.to_owned(),
    })
}

/// The keys a compatible setting may have and be its profile's calibration at another size,
/// frame rate, stabilisation crop or digital lens.
const PLAIN_SETTING: [&str; 8] = ["identifier", "width", "height", "fps", "frame_readout_time", "lens_model", "crop", "digital_lens"];

/// A profile's `compatible_settings` that are its calibration at another size and frame rate,
/// through a stabilisation crop or a digital lens (nothing else), with their identifiers.
fn settings(v: &serde_json::Value) -> impl Iterator<Item = (&str, &serde_json::Value)> {
    v["compatible_settings"].as_array().into_iter().flatten().filter_map(|c| {
        let o = c.as_object()?;
        let id = o.get("identifier")?.as_str().filter(|id| !id.is_empty())?;
        let positive = |k: &str| o.get(k).and_then(serde_json::Value::as_u64).is_some_and(|n| n > 0 && n <= u64::from(u32::MAX));
        let kinds = matches!(o.get("digital_lens"), None | Some(serde_json::Value::Null | serde_json::Value::String(_)))
            && matches!(o.get("crop"), None | Some(serde_json::Value::Null | serde_json::Value::Number(_)));
        (o.keys().all(|k| PLAIN_SETTING.contains(&k.as_str())) && positive("width") && positive("height") && kinds).then_some((id, c))
    })
}

impl Profile {
    /// The compatible setting `c` of this profile, as a profile of its own: its identifier,
    /// size, frame rate, lens name, digital lens and crop, this profile's numbers.
    fn setting(&self, id: &str, c: &serde_json::Value) -> Profile {
        let dim = |k: &str| c[k].as_u64().and_then(|n| u32::try_from(n).ok()).unwrap_or(0);
        let lens = c["lens_model"].as_str().map(|s| s.split_whitespace().collect::<Vec<_>>().join(" ")).filter(|s| !s.is_empty());
        Profile {
            id: id.to_owned(),
            size: (dim("width"), dim("height")),
            fps: c["fps"].as_f64().filter(|f| *f != 0.0).unwrap_or(self.fps),
            lens: lens.unwrap_or_else(|| self.lens.clone()),
            digital_lens: match c.get("digital_lens") {
                Some(v) => v.as_str().map(|s| s.split_whitespace().collect::<Vec<_>>().join(" ")).unwrap_or_default(),
                None => self.digital_lens.clone(),
            },
            crop: match c.get("crop") {
                Some(v) => v.as_f64().filter(|c| *c != 0.0).unwrap_or(1.0),
                None => self.crop,
            },
            ..self.clone()
        }
    }

    /// Whether `other` is the same calibration (a setting of it at another frame rate, or the
    /// profile itself): the same numbers at the same calibrated size.
    pub fn same_calibration(&self, other: &Profile) -> bool {
        (self.k, self.d, self.calibrated, self.stretch, &self.digital_lens, self.crop) == (other.k, other.d, other.calibrated, other.stretch, &other.digital_lens, other.crop)
    }

    /// Whether its size is its calibration's, or a resize of it, the calibration widened by its
    /// digital lens (a compatible setting at another aspect ratio, or of a stretched profile, is
    /// not kept). A digital lens defish does not know is kept, to be refused by name when used.
    fn a_resize(&self) -> bool {
        if !self.digital_lens.is_empty() {
            return Stretch::from_gyroflow(&self.digital_lens).is_none() || self.digital_scales().is_some();
        }
        self.size == self.calibrated || (self.stretch == (1.0, 1.0) && crate::calib::resize_scales(self.file_size(), self.size).is_some())
    }

    /// The camera's lens mode: the lens, setting and note, as words, and the digital lens and
    /// stabilisation crop where it has them.
    pub fn mode(&self) -> String {
        let mut words = self.named_mode();
        for extra in self.extras() {
            if !words.is_empty() {
                words.push_str(", ");
            }
            words.push_str(&extra);
        }
        words
    }

    /// The lens, setting and note, as words.
    fn named_mode(&self) -> String {
        [&self.lens, &self.setting, &self.note].iter().filter(|s| !s.is_empty()).map(|s| s.as_str()).collect::<Vec<_>>().join(" ")
    }

    /// `digital_lens NAME` and `crop C` where it has them.
    fn extras(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.digital_lens.is_empty() {
            out.push(format!("digital_lens {}", self.digital_lens));
        }
        if self.crop != 1.0 {
            out.push(format!("crop {}", self.crop));
        }
        out
    }

    /// One line for `lens search`: the ID, the camera and lens, the size, the source file, and
    /// a setting's digital lens and stabilisation crop where it has them.
    pub fn line(&self) -> String {
        let what = [self.brand.clone(), self.model.clone(), self.named_mode()].into_iter().filter(|s| !s.is_empty()).collect::<Vec<_>>().join(" ");
        let extra: String = self.extras().iter().map(|e| format!("\t{e}")).collect();
        format!("{}\t{what}\t{}x{}\t{:.2} fps\t{}{extra}", self.id, self.size.0, self.size.1, self.fps, self.file)
    }

    /// The profile as `lens search --json` prints it (`digital_lens` and `crop` where it has
    /// them).
    pub fn json(&self) -> serde_json::Value {
        let mut v = serde_json::json!({
            "id": self.id, "brand": self.brand, "model": self.model, "lens": self.lens, "setting": self.setting,
            "note": self.note, "width": self.size.0, "height": self.size.1, "fps": self.fps, "file": self.file,
            "source": "gyroflow",
        });
        if !self.digital_lens.is_empty() {
            v["digital_lens"] = self.digital_lens.clone().into();
        }
        if self.crop != 1.0 {
            v["crop"] = self.crop.into();
        }
        v
    }

    /// The lens as a calibration at the profile's size (the same as `--calib` of the profile's
    /// numbers in an OpenCV file; a picture of another size scales it as `--calib` does). A
    /// profile calibrated on a stretched picture (`input_horizontal_stretch`,
    /// `input_vertical_stretch`: an anamorphic lens's footage desqueezed) is made the lens of the
    /// file's own picture, the calibrated one shrunk by the stretches (as Gyroflow divides the
    /// model's positions by them); a `digital_lens` profile (a non-linear stretch the camera
    /// applied) is refused naming the field.
    pub fn calibration(&self) -> Result<Calibration, crate::Error> {
        self.calibration_in(None)
    }

    /// [`Profile::calibration`], with the same camera's profiles at other sizes in `db` (the
    /// same brand, model, lens, setting and note) as its siblings: a picture of another aspect
    /// ratio takes the nearest of its own ([`Calibration::choose`]).
    pub fn calibration_in(&self, db: Option<&Database>) -> Result<Calibration, crate::Error> {
        (|| -> Result<Calibration, String> {
            let (hs, vs) = self.stretch;
            if !(hs > 0.01 && vs > 0.01 && hs.is_finite() && vs.is_finite()) {
                return Err(format!("lens profile '{}' has input_horizontal_stretch {hs} and input_vertical_stretch {vs}, which are not stretches", self.id));
            }
            if !(self.crop > 0.01 && self.crop <= 1.0) {
                return Err(format!("lens profile '{}' has crop {}, which is not a part of the picture (0 < crop <= 1)", self.id, self.crop));
            }
            if !self.digital_lens.is_empty() {
                let known: Vec<&str> = Stretch::ALL.iter().map(|s| s.gyroflow_name()).collect();
                if Stretch::from_gyroflow(&self.digital_lens).is_none() {
                    return Err(format!("lens profile '{}' has digital_lens '{}', which defish does not know (it applies {})", self.id, self.digital_lens, known.join(", ")));
                }
                if self.stretch != (1.0, 1.0) {
                    return Err(format!("lens profile '{}' has digital_lens '{}' and input stretches {hs}, {vs}; defish applies the one or the others", self.id, self.digital_lens));
                }
            }
            if self.stray_centre() {
                let (w, h) = self.calibrated;
                log::warn!(
                    "lens profile '{}' puts the principal point at ({:.1}, {:.1}), outside the middle half of its {w}x{h} frame, where no lens has it; taken at the frame's centre, as Gyroflow takes it",
                    self.id,
                    self.k[2],
                    self.k[4]
                );
            }
            let model = self.model();
            crate::calib::check_model(&model).map_err(|e| format!("lens profile '{}': {e}", self.id))?;
            let same = |p: &Profile| (&p.brand, &p.model, &p.lens, &p.setting, &p.note) == (&self.brand, &self.model, &self.lens, &self.setting, &self.note);
            // Each calibration once: a sibling's settings at other frame rates are the sibling.
            let mut siblings: Vec<&Profile> = Vec::new();
            for p in db.into_iter().flat_map(|db| &db.profiles) {
                let known = p.digital_lens.is_empty() || Stretch::from_gyroflow(&p.digital_lens).is_some();
                let kind = (&p.digital_lens, p.crop) == (&self.digital_lens, self.crop);
                if same(p) && known && kind && p.file_size() != self.file_size() && p.stretch.0 > 0.01 && p.stretch.1 > 0.01 && !siblings.iter().any(|q| q.same_calibration(p)) {
                    siblings.push(p);
                }
            }
            let others = siblings.iter().filter(|p| crate::calib::check_model(&p.model()).is_ok()).map(|p| (p.file_size(), p.model())).collect();
            Ok(Calibration { origin: Origin::Named(format!("lens profile '{}'", self.id)), format: "Gyroflow lens profile", model, size: Some(self.file_size()), others })
        })()
        .map_err(crate::Error::Profile)
    }

    /// The size of the pictures the profile's numbers are for: `calib_dimension` over the
    /// stretches; a digital lens's model is made at the profile's own size.
    pub fn file_size(&self) -> (u32, u32) {
        if Stretch::from_gyroflow(&self.digital_lens).is_some() {
            return self.size;
        }
        let (hs, vs) = self.stretch;
        ((f64::from(self.calibrated.0) / hs).round() as u32, (f64::from(self.calibrated.1) / vs).round() as u32)
    }

    /// A digital lens's frame of a calibration at `(w, h)`: widened where it is the sensor's
    /// picture (as Gyroflow's models do: a 4:3 calibration by 4/3 for SuperView, an 8:7 one by
    /// 14/9 for HyperView, to the 16:9 frame; `(100 w / h) as int` tells them), rounded, and by
    /// how much it widened.
    fn widened((w, h): (u32, u32), stretch: Stretch) -> ((u32, u32), f64) {
        let (aspect, widening) = stretch.widening();
        if (f64::from(w) / f64::from(h) * 100.0) as u32 == aspect {
            (((f64::from(w) * widening).round() as u32, h), widening)
        } else {
            ((w, h), 1.0)
        }
    }

    /// Whether the camera matrix puts the principal point outside the middle half of the
    /// calibrated frame (more than a quarter of its width or height from the centre), where no
    /// lens has it, in a profile that does not say it is `asymmetrical`: such a calibration's
    /// principal point is its fit's failure (229 profiles, mostly long lenses of cinema
    /// cameras, some with it outside the frame), and is taken at the centre, as Gyroflow takes
    /// every profile's that is not `asymmetrical`.
    fn stray_centre(&self) -> bool {
        let (w, h) = (f64::from(self.calibrated.0), f64::from(self.calibrated.1));
        let (dx, dy) = ((self.k[2] - (w - 1.0) / 2.0).abs(), (self.k[4] - (h - 1.0) / 2.0).abs());
        !self.asymmetrical && Stretch::from_gyroflow(&self.digital_lens).is_none() && (dx > w / 4.0 || dy > h / 4.0)
    }

    /// A profile calibrated on the sensor's picture and seen through a digital lens is for
    /// the frame the lens widens it to.
    fn widen(&mut self) {
        if let Some(stretch) = Stretch::from_gyroflow(&self.digital_lens).filter(|_| self.size == self.calibrated) {
            self.size = Self::widened(self.calibrated, stretch).0;
        }
    }

    /// How a digital lens's calibration scales to its frame, as Gyroflow scales a compatible
    /// setting's: the profile's own frame as calibrated; a setting's where its width over the
    /// widened calibration's (unrounded) and its height over the calibration's agree to 0.001
    /// (a resize), else `None`. As Gyroflow does, the calibration scaled by them is rounded to
    /// even pixels and widened, and the camera matrix scaled from that size to the frame's
    /// (5312 of 5311 for HyperView's 5312x2988 of an 8:7 5312x4648; 1 for most).
    fn digital_scales(&self) -> Option<(f64, f64)> {
        let stretch = Stretch::from_gyroflow(&self.digital_lens)?;
        let (frame, widening) = Self::widened(self.calibrated, stretch);
        if self.size == frame {
            return Some((1.0, 1.0));
        }
        let (w, h) = (f64::from(self.calibrated.0), f64::from(self.calibrated.1));
        let (sx, sy) = (f64::from(self.size.0) / (w * widening), f64::from(self.size.1) / h);
        if (sx - sy).abs() >= 1e-3 {
            return None;
        }
        let even = |v: f64| {
            let r = v.round();
            r - r % 2.0
        };
        let (gw, gh) = Self::widened((even(w * sx) as u32, even(h * sy) as u32), stretch).0;
        Some((sx * f64::from(self.size.0) / f64::from(gw), sy * f64::from(self.size.1) / f64::from(gh)))
    }

    /// The profile's lens in its file's picture: the calibrated one through the crop (its
    /// middle `crop` scaled up to the frame), then shrunk by the stretches; or seen through
    /// its digital lens, in the frame of its size (its calibration scaled as Gyroflow scales
    /// it), about whose centre the lens's principal point lies (as Gyroflow takes it, not the
    /// camera matrix's cx, cy, which for these profiles are in other frames: 1444.7 of a 3840
    /// frame for the HERO8 Black's official SuperView profile).
    fn model(&self) -> Model {
        let [fx, skew, cx, fy, cy] = self.k;
        let (w, h) = (f64::from(self.calibrated.0), f64::from(self.calibrated.1));
        let z = 1.0 / self.crop;
        // About the calibrated picture's centre (integer pixel centres).
        let (ox, oy) = ((w - 1.0) / 2.0, (h - 1.0) / 2.0);
        let (cx, cy) = if self.stray_centre() { (ox, oy) } else { (cx, cy) };
        let lens = if self.crop == 1.0 {
            KannalaBrandt { fx, fy, skew, cx, cy, k: self.d }
        } else {
            KannalaBrandt { fx: fx * z, fy: fy * z, skew: skew * z, cx: ox + (cx - ox) * z, cy: oy + (cy - oy) * z, k: self.d }
        };
        if let Some(stretch) = Stretch::from_gyroflow(&self.digital_lens) {
            let (fw, fh) = (f64::from(self.size.0), f64::from(self.size.1));
            let centre = [(fw - 1.0) / 2.0, (fh - 1.0) / 2.0];
            let (sx, sy) = self.digital_scales().unwrap_or((fw / w, fh / h));
            let lens = KannalaBrandt { fx: lens.fx * sx, fy: lens.fy * sy, skew: lens.skew * sx, cx: centre[0], cy: centre[1], k: self.d };
            return Model::Digital(Digital { lens, stretch, frame: [fw, fh], centre });
        }
        let m = Model::KannalaBrandt(lens);
        if self.stretch == (1.0, 1.0) { m } else { m.scaled(1.0 / self.stretch.0, 1.0 / self.stretch.1) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_match_as_runs_of_letters_and_digits() {
        let hay = runs("gopro-hero10black-wide-3840x2160@119880 GoPro HERO11 Black Linear");
        let w = |s: &str| runs(s);
        assert!(holds(&hay, &w("hero")) && holds(&hay, &w("11")) && holds(&hay, &w("lin")) && holds(&hay, &w("3840x2160")));
        assert!(!holds(&hay, &w("1198")) && !holds(&hay, &w("12")) && !holds(&hay, &w("inear")));
    }

    /// A search tests the lower-cased text first and the runs where it passes: a word found
    /// inside a run but not at its start is no match, and letters beyond ASCII lower-case too.
    #[test]
    fn a_search_matches_runs_after_the_quick_test() {
        let db = Database::shipped().unwrap();
        let base = db.get("-gopro-hero11blackmini-linear-3840x2160@50000-no-eis").unwrap().clone();
        let other = Profile { id: "x".into(), brand: "ÇAMERA".into(), model: "Ölinse 8".into(), lens: String::new(), ..base.clone() };
        let db = Database { profiles: vec![base, other], source: String::new() };
        let found = |words: &[&str]| db.search(&words.iter().map(|w| w.to_string()).collect::<Vec<_>>()).iter().map(|p| p.id.clone()).collect::<Vec<_>>();
        assert_eq!(found(&["hero", "11", "lin"]), ["-gopro-hero11blackmini-linear-3840x2160@50000-no-eis"]);
        assert_eq!(found(&["ölinse", "çam"]), ["x"]);
        assert!(found(&["inear"]).is_empty() && found(&["1"]).is_empty() && found(&["8"]) == ["x"]);
    }

    /// A listing says which profiles are seen through a digital lens (GoPro's SuperView and
    /// HyperView) or a stabilisation crop, and only those; a search finds them by the digital
    /// lens's name.
    #[test]
    fn digital_lenses_and_crops_are_said_in_the_listing() {
        let db = Database::shipped().unwrap();
        for p in &db.profiles {
            let line = p.line();
            let (digital, crop) = (line.contains(&format!("\tdigital_lens {}", p.digital_lens)), line.contains(&format!("\tcrop {}", p.crop)));
            assert_eq!((digital, p.json().get("digital_lens").is_some()), (!p.digital_lens.is_empty(), !p.digital_lens.is_empty()), "{}", p.id);
            assert_eq!((crop, p.json().get("crop").is_some()), (p.crop != 1.0, p.crop != 1.0), "{}", p.id);
        }
        // 16 profiles and 453 settings; 1090 settings through a crop, 228 of them with a digital
        // lens too.
        assert_eq!(db.profiles.iter().filter(|p| !p.digital_lens.is_empty()).count(), 469);
        assert_eq!(db.profiles.iter().filter(|p| p.crop != 1.0).count(), 1090);
        assert_eq!(db.profiles.iter().filter(|p| p.crop != 1.0 && !p.digital_lens.is_empty()).count(), 228);
        let found = |words: &[&str]| db.search(&words.iter().map(|w| w.to_string()).collect::<Vec<_>>()).iter().map(|p| p.digital_lens.clone()).collect::<Vec<_>>();
        let (superview, hyperview) = (found(&["hero10", "superview"]), found(&["hyperview"]));
        let hero10 = db.profiles.iter().filter(|p| p.model == "HERO10 Black" && p.digital_lens == "gopro_superview").count();
        assert!(superview.len() == hero10 && hero10 == 93 && superview.iter().all(|d| d == "gopro_superview"), "{superview:?}");
        assert!(hyperview.len() == 16 && hyperview.iter().all(|d| d == "gopro_hyperview"), "{hyperview:?}");
    }

    /// A profile calibrated on desqueezed footage (an anamorphic lens, `input_horizontal_stretch`
    /// 1.5) is the lens of the squeezed file: its size `calib_dimension` over the stretch, and
    /// every direction where the calibrated model puts it, divided by the stretch (Gyroflow's
    /// `uv.x /= input_horizontal_stretch`), to 1e-9 px.
    #[test]
    fn a_stretched_profile_is_the_squeezed_files_lens() {
        let db = Database::shipped().unwrap();
        let p = db.profiles.iter().find(|p| p.stretch == (1.5, 1.0) && p.digital_lens.is_empty()).unwrap();
        let c = p.calibration().unwrap();
        let want = ((f64::from(p.size.0) / 1.5).round() as u32, p.size.1);
        assert_eq!(c.size, Some(want), "{}", p.id);
        let [fx, skew, cx, fy, cy] = p.k;
        let stretched = Model::KannalaBrandt(KannalaBrandt { fx, fy, skew, cx, cy, k: p.d });
        for d in [glam::DVec3::new(0.1, 0.05, 1.0), glam::DVec3::new(-0.3, 0.2, 1.0), glam::DVec3::Z] {
            let (a, b) = (stretched.project_raw(d).unwrap() + 0.5, c.model.project_raw(d).unwrap() + 0.5);
            assert!((a.x / 1.5 - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9, "{a} against {b}");
        }
    }

    /// A compatible setting of a Gyroflow profile (the same calibration at another size and
    /// frame rate) is a profile of its own, the calibration of its profile scaled to its size:
    /// named at that size, its model is its profile's named there (the shipped table has 2492
    /// settings, those through a crop or digital lens of their own included, each at its
    /// profile's size or a resize of it; the 199 HERO10 Black Wide IDs are two profiles and
    /// their 197 settings); a setting at another aspect ratio is not kept.
    #[test]
    fn compatible_settings_are_their_profiles_calibration() {
        let db = Database::shipped().unwrap();
        // A profile's own line comes first, its settings after it.
        let base = |s: &Profile| db.profiles.iter().find(|p| p.file == s.file).unwrap();
        let settings: Vec<&Profile> = db.profiles.iter().filter(|s| base(s).id != s.id).collect();
        assert_eq!(settings.len(), 2492, "settings");
        assert_eq!(db.profiles.iter().filter(|p| p.id.starts_with("gopro-hero10black-wide-")).count(), 199);
        for s in settings {
            let base = base(s);
            assert_eq!((base.calibrated, base.k, base.d), (s.calibrated, s.k, s.d), "{}", s.id);
            assert!(s.a_resize(), "{}", s.id);
            if (&s.digital_lens, s.crop) != (&base.digital_lens, base.crop) || s.calibration().is_err() {
                continue;
            }
            let (w, h) = s.file_size();
            let at = |p: &Profile| p.calibration().unwrap().for_picture(w, h).unwrap();
            if s.digital_lens.is_empty() {
                assert_eq!(at(s), at(base), "{} at {:?}", s.id, s.size);
            } else if let Ok(b) = base.calibration().unwrap().for_picture(w, h) {
                // The profile's own frame is its widened calibration rounded to whole pixels
                // (3605 of 3605.3), a setting's scale Gyroflow's of the unrounded one (which
                // also takes 2704x1520 of 3605x2028, 1.1 px from a resize).
                let (a, b) = (at(s).pinhole().unwrap(), b.pinhole().unwrap());
                assert!((a[0] / b[0] - 1.0).abs() < 2e-4 && (a[1] / b[1] - 1.0).abs() < 2e-4 && a[2..] == b[2..], "{} at {:?}: {a:?} against {b:?}", s.id, s.size);
            }
        }
        let s = db.get("gopro-hero10black-wide-1920x1080@100000-no-eis").unwrap();
        assert_eq!((s.size, s.calibrated, s.fps, s.file.as_str()), ((1920, 1080), (3840, 2160), 100.0, "GoPro/GoPro_HERO10 Black_Wide_16by9.json"));
        let Model::KannalaBrandt(m) = s.calibration().unwrap().for_picture(1920, 1080).unwrap() else { panic!() };
        assert!((m.fx - 0.5 * s.k[0]).abs() < 1e-9 && (m.cx - (0.5 * (s.k[2] + 0.5) - 0.5)).abs() < 1e-9, "{m:?}");
        let square = Profile { size: (1000, 1000), ..s.clone() };
        assert!(s.a_resize() && !square.a_resize());
        // A sibling calibration at another size counts once, whatever its settings: the HERO10
        // Black Linear 16:9 has the 4:3 one (24 IDs).
        let linear = db.get("gopro-hero10black-linear-5312x2988@29970-no-eis").unwrap().calibration_in(Some(&db)).unwrap();
        assert_eq!(linear.others.iter().map(|o| o.0).collect::<Vec<_>>(), [(5120, 3840)]);
    }

    /// A stabilisation crop (`crop`, Gyroflow's `fx / crop`) is the middle of the picture
    /// scaled up: the focal lengths over the crop, the principal point's offset from the
    /// picture's centre too; the picture's own size.
    #[test]
    fn a_crop_is_the_middle_of_the_picture_scaled_up() {
        let db = Database::shipped().unwrap();
        let cropped = db.profiles.iter().find(|p| p.id.starts_with("gopro-hero10black-wide-1920x1080@29970") && p.crop != 1.0).unwrap();
        let plain = db.get("gopro-hero10black-wide-1920x1080@29970-no-eis").unwrap();
        assert!(cropped.same_calibration(&Profile { crop: cropped.crop, ..plain.clone() }) && cropped.crop < 1.0, "{}", cropped.id);
        let at = |p: &Profile| match p.calibration().unwrap().for_picture(1920, 1080).unwrap() {
            Model::KannalaBrandt(m) => m,
            other => panic!("{other:?}"),
        };
        let (c, m) = (at(cropped), at(plain));
        let z = 1.0 / cropped.crop;
        assert!((c.fx - m.fx * z).abs() < 1e-9 && (c.fy - m.fy * z).abs() < 1e-9, "{c:?} against {m:?}");
        assert!((c.cx - 959.5 - (m.cx - 959.5) * z).abs() < 1e-9 && (c.cy - 539.5 - (m.cy - 539.5) * z).abs() < 1e-9, "{c:?} against {m:?}");
        assert_eq!(c.k, m.k);
    }

    /// A calibration whose principal point lies outside the middle half of its frame (a Sony
    /// a7R III with a Tamron 28-200 mm at 3840x2160: cy 5999.8) has it at the frame's centre; one
    /// inside it keeps its own (the HERO10 Black Wide's, 30 px off the centre of 5312), and so
    /// does one that says it is asymmetrical.
    #[test]
    fn a_principal_point_outside_the_middle_half_is_the_centre() {
        let db = Database::shipped().unwrap();
        let pp = |p: &Profile| match p.calibration().unwrap().model {
            Model::KannalaBrandt(m) => (m.cx, m.cy),
            other => panic!("{other:?}"),
        };
        let stray = db.profiles.iter().find(|p| p.file.starts_with("Sony/Sony_a7rIII_tamron 28-200 28mm_100_4k")).unwrap();
        assert!((stray.k[4] - 5999.82).abs() < 0.01 && !stray.asymmetrical, "{stray:?}");
        assert_eq!(pp(stray), (1919.5, 1079.5));
        assert_eq!(pp(&Profile { asymmetrical: true, ..stray.clone() }), (stray.k[2], stray.k[4]));
        let wide = db.profiles.iter().find(|p| p.file == "GoPro/GoPro_HERO10 Black_Wide_4by3.json").unwrap();
        assert_eq!(pp(wide), (wide.k[2], wide.k[4]));
        assert_eq!(db.profiles.iter().filter(|p| p.size == p.calibrated && p.file_size() == p.calibrated && p.stray_centre()).count(), 229);
    }

    /// SuperView stretches the sensor's 4:3 wide picture into the 16:9 frame: the HERO10
    /// Black's SuperView setting is its Wide 4:3 profile (5312x3984) widened by 4/3 and resized
    /// to the frame (as Gyroflow scales it: by 0.75), its lens centred in it; and the
    /// directions the Wide profile, its lens centred, images at the 4:3 picture's edges land on
    /// the SuperView frame's edges: to 7 px of 5312 at the sides (6.7 px measured: Gyroflow's
    /// fit has S(0.5, 0) = 0.501) and 0.2 px of 2988 at the top and bottom (0.1). A HyperView
    /// setting is scaled with Gyroflow's rounding. An unknown digital lens is refused naming it.
    #[test]
    fn superview_stretches_the_wide_sensor_picture() {
        let db = Database::shipped().unwrap();
        let wide = db.profiles.iter().find(|p| p.file == "GoPro/GoPro_HERO10 Black_Wide_4by3.json").unwrap();
        let s = db.get("gopro-hero10black-super-5312x2988@29970-no-eis").unwrap();
        assert_eq!((wide.size, s.size, s.digital_lens.as_str(), s.crop), ((5312, 3984), (5312, 2988), "gopro_superview", 1.0));
        let Model::Digital(m) = s.calibration().unwrap().for_picture(5312, 2988).unwrap() else { panic!("not a digital lens") };
        assert_eq!((m.stretch, m.frame), (Stretch::SuperView, [5312.0, 2988.0]));
        let r = 2988.0 / 3984.0;
        assert!((m.lens.fx - wide.k[0] * r).abs() < 1e-9 && (m.centre[0] - 2655.5).abs() < 1e-9 && (m.lens.cx, m.lens.cy) == (m.centre[0], m.centre[1]), "{m:?}");
        let [fx, skew, _, fy, _] = wide.k;
        let centred = KannalaBrandt { fx, fy, skew, cx: 2655.5, cy: 1991.5, k: wide.d };
        use crate::model::Calibrated;
        for (edge, want) in [((-0.5, 1991.5), (-0.5, 1493.5)), ((5311.5, 1991.5), (5311.5, 1493.5)), ((2655.5, -0.5), (2655.5, -0.5)), ((2655.5, 3983.5), (2655.5, 2987.5))] {
            let d = centred.unproject_raw(glam::DVec2::from(edge)).unwrap();
            let at = m.project_raw(d).unwrap();
            let bar = if edge.1 == 1991.5 { 7.0 } else { 0.2 };
            assert!((at - glam::DVec2::from(want)).length() < bar, "the 4:3 picture's edge {edge:?} lands at {at}, not {want:?}");
        }
        // HyperView of the 8:7 5312x4648 Wide: Gyroflow's 3414x2988 (3415 rounded to even)
        // widened to 5311, its camera matrix scaled by 9/14 and then to the 5312 frame.
        let wide87 = db.profiles.iter().find(|p| p.file == "GoPro/GoPro_HERO11 Black_Wide_8by7.json").unwrap();
        let Model::Digital(h) = db.get("gopro-hero11black-hyper-5312x2988@29970-no-eis").unwrap().calibration().unwrap().model else { panic!("not a digital lens") };
        let want = wide87.k[0] * 5312.0 / (5312.0 * 14.0 / 9.0) * 5312.0 / 5311.0;
        assert!((h.lens.fx - want).abs() < 1e-9 && h.stretch == Stretch::HyperView, "{} against {want}", h.lens.fx);
        let unknown = Profile { digital_lens: "gopro_warp".into(), ..s.clone() };
        assert!(unknown.a_resize(), "kept, to say why it is refused");
        let e = unknown.calibration().unwrap_err().to_string();
        assert!(e.contains("digital_lens 'gopro_warp', which defish does not know (it applies gopro_superview, gopro6_superview, gopro_hyperview)"), "{e}");
    }

    /// The shipped table reads whole: as many profiles as its header says, each ID unique.
    #[test]
    fn the_shipped_table_reads() {
        let db = Database::shipped().unwrap();
        let said: usize = db.source.split(", ").nth(1).and_then(|s| s.split(' ').next()).and_then(|n| n.parse().ok()).unwrap();
        assert_eq!(db.profiles.len(), said, "{}", db.source);
        let mut ids: Vec<&str> = db.profiles.iter().map(|p| p.id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), db.profiles.len(), "IDs are unique");
    }
}
