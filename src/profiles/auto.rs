//! `--lens-profile auto`: the lens of a picture from its EXIF, the way photo tools pick a
//! lensfun profile (the camera's maker and model for its crop factor, the lens's name, the
//! focal length), and a Gyroflow profile where the camera and the picture's size name one.

use super::lensfun;

/// What a picture's EXIF says of how it was taken.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Shot {
    /// `Make`.
    pub make: String,
    /// `Model`.
    pub model: String,
    /// `LensMake`.
    pub lens_make: String,
    /// `LensModel`.
    pub lens_model: String,
    /// `FocalLength`, mm.
    pub focal: Option<f64>,
    /// `FocalLengthIn35mmFilm`, mm.
    pub focal_35mm: Option<f64>,
}

impl Shot {
    /// The fields of an EXIF block (its TIFF structure, as a JPEG's APP1 or a TIFF holds it).
    pub fn read(tiff: &[u8]) -> Result<Self, crate::Error> {
        (|| -> Result<Self, String> {
            use exif::{In, Tag, Value};
            let data = exif::Reader::new().read_raw(tiff.to_vec()).map_err(|e| format!("its EXIF cannot be read: {e}"))?;
            let text = |tag: Tag| {
                data.get_field(tag, In::PRIMARY)
                    .and_then(|f| match &f.value {
                        Value::Ascii(v) => v.first().map(|s| String::from_utf8_lossy(s).trim_end_matches('\0').trim().to_owned()),
                        _ => None,
                    })
                    .unwrap_or_default()
            };
            let number = |tag: Tag| {
                data.get_field(tag, In::PRIMARY).and_then(|f| match &f.value {
                    Value::Rational(v) => v.first().map(|r| r.to_f64()),
                    Value::Short(v) => v.first().map(|&s| f64::from(s)),
                    _ => None,
                })
            };
            Ok(Self {
                make: text(Tag::Make),
                model: text(Tag::Model),
                lens_make: text(Tag::LensMake),
                lens_model: text(Tag::LensModel),
                focal: number(Tag::FocalLength).filter(|f| *f > 0.0 && f.is_finite()),
                focal_35mm: number(Tag::FocalLengthIn35mmFilm).filter(|f| *f > 0.0),
            })
        })()
        .map_err(crate::Error::Profile)
    }

    /// What was read, for messages.
    pub fn describe(&self) -> String {
        let f = |v: Option<f64>| v.map_or("none".to_owned(), |v| format!("{v} mm"));
        format!(
            "Make '{}', Model '{}', LensModel '{}', FocalLength {}, FocalLengthIn35mmFilm {}",
            self.make,
            self.model,
            self.lens_model,
            f(self.focal),
            f(self.focal_35mm)
        )
    }

    /// The camera's crop factor: lensfun's for the camera, else the 35 mm equivalent's ratio.
    pub fn crop(&self, db: &lensfun::Database) -> Option<(f64, String)> {
        if let Some(c) = db.camera(&self.make, &self.model) {
            return Some((c.crop, format!("camera {} {} of {}", self.make, self.model, db.source)));
        }
        match (self.focal, self.focal_35mm) {
            (Some(f), Some(f35)) => Some((f35 / f, "EXIF FocalLengthIn35mmFilm over FocalLength".to_owned())),
            _ => None,
        }
    }

    /// The name of the lensfun lens the EXIF names, and why it is that one: the one whose maker
    /// and name, as runs of letters and digits, all appear in the EXIF's lens maker, lens model
    /// and camera maker (the longest such name, so that a lens's variant wins over its shorter
    /// relative), an exact match of a name first; where the EXIF names no lens of the
    /// database, a fixed-lens camera's own lens ([`lensfun::Database::fixed_lens`]).
    pub fn lensfun_lens<'a>(&self, db: &'a lensfun::Database) -> Option<(&'a str, String)> {
        let named = self.named_lens(db).map(|name| (name, format!("EXIF LensModel '{}'", self.lens_model)));
        named.or_else(|| {
            let camera = db.camera(&self.make, &self.model)?;
            let lens = db.fixed_lens(camera)?;
            let mount = camera.mount.as_deref().unwrap_or_default();
            Some((lens.models[0].as_str(), format!("the only lens on the mount '{mount}' of camera {} {} (EXIF names no lens of the database)", self.make, self.model)))
        })
    }

    /// The lensfun lens the EXIF's `LensModel` names (see [`Shot::lensfun_lens`]).
    fn named_lens<'a>(&self, db: &'a lensfun::Database) -> Option<&'a str> {
        if self.lens_model.is_empty() {
            return None;
        }
        let squash = |s: &str| super::runs(s).concat();
        let own = squash(&self.lens_model);
        if let Some(l) = db.lenses.iter().find(|l| l.models.iter().any(|m| squash(m) == own)) {
            return Some(&l.models[0]);
        }
        let hay = super::runs(&format!("{} {} {}", self.lens_make, self.make, self.lens_model));
        let within = |name: &[String]| {
            let mut left = hay.clone();
            name.iter().all(|w| left.iter().position(|h| h == w).map(|i| left.swap_remove(i)).is_some())
        };
        db.lenses
            .iter()
            .filter_map(|l| {
                l.models.iter().map(|m| super::runs(m)).filter(|m| within(m)).map(|m| m.len()).max().map(|n| (n, &l.models[0]))
            })
            .max_by_key(|(n, _)| *n)
            .map(|(_, name)| name.as_str())
    }

    /// The Gyroflow profiles of the EXIF's camera (maker and model) at the picture's size.
    pub fn gyroflow<'a>(&self, db: &'a super::Database, width: u32, height: u32) -> Vec<&'a super::Profile> {
        self.gyroflow_camera(db).into_iter().filter(|p| p.size == (width, height) || p.size == (height, width)).collect()
    }

    /// The Gyroflow profiles of the EXIF's camera (maker and model), at any size; not the
    /// video modes seen through a stabilisation crop or a digital lens (SuperView, HyperView),
    /// which a still is not taken in.
    pub fn gyroflow_camera<'a>(&self, db: &'a super::Database) -> Vec<&'a super::Profile> {
        let squash = |s: &str| super::runs(s).concat();
        let (make, model) = (squash(&self.make), squash(&self.model));
        if make.is_empty() || model.is_empty() {
            return Vec::new();
        }
        db.profiles
            .iter()
            .filter(|p| squash(&p.brand) == make && (squash(&p.model) == model || squash(&format!("{} {}", p.brand, p.model)) == model))
            .filter(|p| p.crop == 1.0 && p.digital_lens.is_empty())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn db() -> lensfun::Database {
        let text = r#"<lensdatabase>
            <camera><maker>Canon</maker><model>Canon EOS 5D Mark III</model><cropfactor>1</cropfactor></camera>
            <lens><maker>Canon</maker><model>Canon EF 8-15mm f/4L Fisheye USM</model><type>equisolid</type><cropfactor>1</cropfactor></lens>
            <lens><maker>Canon</maker><model>Canon EF 15mm f/2.8 Fisheye</model><type>fisheye</type><cropfactor>1</cropfactor></lens>
            <lens><maker>Sigma</maker><model>Sigma 8mm f/3.5 EX DG Circular</model><model lang="en">Sigma 8mm f/3.5 EX DG circular fisheye</model><type>equisolid</type><cropfactor>1</cropfactor></lens>
            </lensdatabase>"#;
        let mut db = lensfun::Database::default();
        db.read(text, "t.xml").unwrap();
        db
    }

    /// A lens named by the camera as lensfun's users see it: the maker left out, the spacing
    /// other, the words of another language's name.
    #[test]
    fn the_exif_lens_name_finds_lensfuns() {
        let db = db();
        let shot = |make: &str, lens: &str| Shot { make: make.into(), model: "Canon EOS 5D Mark III".into(), lens_model: lens.into(), ..Default::default() };
        assert_eq!(shot("Canon", "EF8-15mm f/4L FISHEYE USM").lensfun_lens(&db).map(|l| l.0), Some("Canon EF 8-15mm f/4L Fisheye USM"));
        assert_eq!(shot("Canon", "EF15mm f/2.8 Fisheye").lensfun_lens(&db).map(|l| l.0), Some("Canon EF 15mm f/2.8 Fisheye"));
        assert_eq!(shot("Canon", "Sigma 8mm f/3.5 EX DG circular fisheye").lensfun_lens(&db).map(|l| l.0), Some("Sigma 8mm f/3.5 EX DG Circular"));
        assert_eq!(shot("Canon", "EF 50mm f/1.8").lensfun_lens(&db).map(|l| l.0), None);
        assert_eq!(shot("Canon", "").crop(&db).map(|c| c.0), Some(1.0));
    }
}
