//! `--lens-profile`: a lens of Gyroflow's database or lensfun's, by its ID or (`auto`) from a
//! still's EXIF, made into the calibration `--calib` would give.

use std::sync::OnceLock;

use defish::calib::Calibration;
use defish::profiles::{auto::Shot, lensfun, Database};

use super::*;

/// lensfun's installed database, read once (none where it is not installed).
pub(crate) fn lensfun_db() -> anyhow::Result<Option<&'static lensfun::Database>> {
    static DB: OnceLock<Result<Option<lensfun::Database>, defish::Error>> = OnceLock::new();
    match DB.get_or_init(lensfun::Database::installed) {
        Ok(db) => Ok(db.as_ref()),
        Err(e) => Err(anyhow::anyhow!("{e}")),
    }
}

/// Gyroflow's database (the shipped one, or `--lens-db`'s, the same for the whole run), read
/// once: a batch with `--lens-profile auto` looks in it for every picture.
pub(crate) fn gyroflow_db(dir: Option<&std::path::Path>) -> anyhow::Result<&'static Database> {
    static DB: OnceLock<Result<Database, defish::Error>> = OnceLock::new();
    match DB.get_or_init(|| Database::open(dir)) {
        Ok(db) => Ok(db),
        Err(e) => Err(anyhow::anyhow!("{e}")),
    }
}

/// Where to look for lensfun's database, for messages.
pub(crate) fn lensfun_where() -> String {
    let dirs: Vec<String> = lensfun::folders().iter().map(|d| d.display().to_string()).collect();
    format!("lensfun's database (looked for in {}; install liblensfun-data-v1 or set LENSFUN_DB)", dirs.join(", "))
}

impl ChainArgs {
    /// The calibration of profile `id`: a Gyroflow profile's, else the lensfun lens of that
    /// name at --focal (or the EXIF's, or a prime's own) for a camera of --crop-factor (or the
    /// EXIF camera's, or the calibration's own sensor where it has one).
    pub(crate) fn profile(&self, id: &str, shot: Option<&Shot>) -> anyhow::Result<Calibration> {
        let gyroflow = gyroflow_db(self.lens_db.as_deref())?;
        if let Ok(p) = gyroflow.get(id) {
            if self.focal.is_some() || self.crop_factor.is_some() {
                return Err(usage(&format!("--focal and --crop-factor are for lensfun's lenses; '{id}' is a Gyroflow profile, calibrated at its own size")));
            }
            return Ok(p.calibration_in(Some(gyroflow))?);
        }
        let lf = lensfun_db()?;
        let named = lf.map(|db| db.named(id)).unwrap_or_default();
        if named.is_empty() {
            let lf_text = lf.map_or_else(lensfun_where, |db| db.source.clone());
            anyhow::bail!("no lens profile '{id}' in {} nor in {lf_text}; `defish lens search WORD...` lists the profiles and their IDs", gyroflow.source);
        }
        let db = lf.expect("a lens was found in it");
        let (crop, crop_why) = match (self.crop_factor, shot.and_then(|s| s.crop(db))) {
            (Some(c), _) => (Some(c), "--crop-factor".to_owned()),
            (None, Some((c, why))) => (Some(c), why),
            (None, None) => (None, String::new()),
        };
        let lens = lensfun::pick(&named, crop)?;
        let (crop, crop_why) = match crop {
            Some(c) => (c, crop_why),
            None => (lens.crop, "the calibration's own sensor".to_owned()),
        };
        let focals = lens.focals();
        let focal = match (self.focal, shot.and_then(|s| s.focal), &focals[..]) {
            (Some(f), _, _) => f,
            (None, Some(f), _) => f,
            (None, None, [one]) => *one,
            (None, None, _) => {
                let list: Vec<String> = focals.iter().map(|f| format!("{f}")).collect();
                return Err(usage(&format!("lensfun lens '{id}' is calibrated at {} mm: give the focal length the picture was taken at with --focal MM", list.join(", "))));
            }
        };
        let (w, h) = ((1000.0 * lens.aspect).round() as u32, 1000);
        let model = lens.model(focal, crop, w, h)?;
        let path = format!("lensfun lens '{id}' ({}, {} calibrated at crop factor {}) at {focal} mm, crop factor {crop} ({crop_why})", lens.file, lens.kind, lens.crop);
        Ok(Calibration { origin: defish::calib::Origin::Named(path), format: "lensfun lens", model: model.into(), size: Some((w, h)), others: Vec::new() })
    }

    /// `--lens-profile auto`: the profile a picture's EXIF names (`exif`, its TIFF block), for a
    /// `width × height` picture named `name`.
    pub(crate) fn auto_profile(&self, exif: Option<&[u8]>, name: &str, width: u32, height: u32) -> anyhow::Result<Calibration> {
        let Some(exif) = exif else { anyhow::bail!("{name} has no EXIF for --lens-profile auto to read the camera and lens from; name the profile (`defish lens search`)") };
        let shot = Shot::read(exif).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        if let Some((id, why)) = lensfun_db()?.and_then(|db| shot.lensfun_lens(db)) {
            let mut calib = self.profile(id, Some(&shot))?;
            if let defish::calib::Origin::Named(name) = &mut calib.origin {
                name.push_str(&format!(", chosen by {why}"));
            }
            return Ok(calib);
        }
        let gyroflow = gyroflow_db(self.lens_db.as_deref())?;
        // A calibration's settings at other frame rates are the same lens: one of each.
        let mut found: Vec<&defish::profiles::Profile> = Vec::new();
        for p in shot.gyroflow(gyroflow, width, height) {
            if !found.iter().any(|q| q.same_calibration(p)) {
                found.push(p);
            }
        }
        match &found[..] {
            [one] => self.profile(&one.id, Some(&shot)),
            [] => {
                // The camera's profiles at other sizes: a still of another mode than any
                // calibrated (a photo mode) is not guessed at, but said.
                let mut sizes: Vec<(u32, u32)> = shot.gyroflow_camera(gyroflow).iter().map(|p| p.size).collect();
                sizes.sort_unstable();
                sizes.dedup();
                if !sizes.is_empty() {
                    let list: Vec<String> = sizes.iter().map(|(w, h)| format!("{w}x{h}")).collect();
                    anyhow::bail!(
                        "Gyroflow's profiles of {} {} are at {}, none at the {width}x{height} of {name}; name one with --lens-profile ID (`defish lens search {} {}`) where the picture is that mode scaled (its aspect ratio the same)",
                        shot.make,
                        shot.model,
                        list.join(", "),
                        shot.make,
                        shot.model
                    );
                }
                let lf = lensfun_db()?.map_or_else(lensfun_where, |db| db.source.clone());
                anyhow::bail!("no lens profile matches the EXIF of {name} ({}) in {lf} nor in {}; name one with --lens-profile ID (`defish lens search`)", shot.describe(), gyroflow.source)
            }
            many => {
                let modes: Vec<String> = many
                    .iter()
                    .take(8)
                    .map(|p| match p.mode() {
                        what if what.is_empty() => p.id.clone(),
                        what => format!("{} ({what})", p.id),
                    })
                    .collect();
                anyhow::bail!(
                    "{} calibrations of {} {} at {width}x{height} fit the EXIF of {name} (the camera's lens modes): name one with --lens-profile ID: {}{}",
                    many.len(),
                    shot.make,
                    shot.model,
                    modes.join(", "),
                    if many.len() > modes.len() { ", ..." } else { "" }
                )
            }
        }
    }
}

/// `-v`'s line on where a calibrated lens came from.
pub(crate) fn say_lens(log: &Log, lens: &LensChoice) {
    if let LensChoice::Calibrated { calib, .. } = lens {
        log.say(|| format!("lens: {} ({})", calib.origin, calib.format));
    }
}
