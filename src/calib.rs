//! Calibration files (geometry.md §8): OpenCV FileStorage YAML and XML (`cv::fisheye`), kalibr
//! camchain YAML (`pinhole` + `equidistant`, and `ds`), and OCamCalib's `calib_results.txt`
//! (and its numbers in YAML, as the Fisheye Calibration Adapter writes them), read into a
//! [`Model`] with the image size it was made for.
//!
//! YAML is parsed with `yaml-rust2` (OpenCV's `%YAML:1.0` first line is not YAML 1.2 syntax and
//! is dropped first; its `!!opencv-matrix` tag marks a mapping with `rows`, `cols`, `dt` and
//! `data`, read as such), XML with `quick-xml`.

use std::path::{Path, PathBuf};

use yaml_rust2::{Yaml, YamlLoader};

use crate::model::{DoubleSphere, Eucm, KannalaBrandt, Model, Ocam};
use crate::Error;

/// Where a calibration came from, as messages name it.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// A calibration file: "calibration file PATH".
    File(PathBuf),
    /// A lens profile or a lensfun lens, by the name messages give it (`lens profile 'ID'`).
    Named(String),
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Origin::File(path) => write!(f, "calibration file {}", path.display()),
            Origin::Named(name) => f.write_str(name),
        }
    }
}

/// A lens read from a calibration file, a lens profile or a lensfun lens.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Where it came from.
    pub origin: Origin,
    /// Which format it was.
    pub format: &'static str,
    /// The model, at the calibrated size.
    pub model: Model,
    /// The image size it was calibrated at, where the file says.
    pub size: Option<(u32, u32)>,
    /// The same camera calibrated at other sizes (a lens profile's siblings): a picture of
    /// another aspect ratio takes the nearest of its own.
    pub others: Vec<((u32, u32), Model)>,
}

/// Reads calibration file `path`; `camera` picks a camera of a kalibr camchain (default
/// `cam0`).
pub fn load(path: &Path, camera: Option<&str>) -> Result<Calibration, Error> {
    let text = crate::read_text(path).map_err(|source| Error::CalibrationIo { path: path.to_owned(), source })?;
    parse(&text, camera, path)
}

/// Parses a calibration file's text (`path` is the file it came from, which the calibration
/// and any error name): its format, model and calibrated size.
pub fn parse(text: &str, camera: Option<&str>, path: &Path) -> Result<Calibration, Error> {
    let (format, model, size) = read(text, camera).map_err(|what| Error::Calibration { origin: Origin::File(path.to_owned()), what })?;
    Ok(Calibration { origin: Origin::File(path.to_owned()), format, model, size, others: Vec::new() })
}

type Parsed = (&'static str, Model, Option<(u32, u32)>);

/// The format's name, the model and the calibrated size, or what is wrong, naming the field.
fn read(text: &str, camera: Option<&str>) -> Result<Parsed, String> {
    let head = text.trim_start();
    let parsed = if head.starts_with("<?xml") || head.starts_with("<opencv_storage") {
        opencv_xml(text)?
    } else if head.starts_with('#') && text.contains("polynomial") {
        ocam_txt(text)?
    } else {
        yaml(text, camera)?
    };
    if camera.is_some() && parsed.0 != "kalibr camchain" {
        return Err(format!("--camera picks a camera of a kalibr camchain; this is an {} file", parsed.0));
    }
    check_finite(&parsed.1)?;
    check_degenerate(parsed.0, &parsed.1)?;
    Ok(parsed)
}

/// The checks every calibration's model passes: finite numbers that fit in f32, the model's
/// own constraints, and a radial function that images some field of view.
pub(crate) fn check_model(m: &Model) -> Result<(), String> {
    check_finite(m)?;
    check_degenerate("", m)
}

/// Refuses a model that images no field of view (all-zero polynomials, a radial function that
/// does not increase from the axis), naming the field in the format's own words.
fn check_degenerate(format: &str, m: &Model) -> Result<(), String> {
    let yaml = format == "OCamCalib YAML";
    let (direct, inverse) = if yaml {
        ("'coefficients.unprojection' (the direct polynomial ss)", "'coefficients.projection' (the inverse polynomial invpol)")
    } else {
        ("'ss' (the direct polynomial)", "'invpol' (the inverse polynomial)")
    };
    if let Model::Ocam(Ocam { ss, invpol, .. }) = m {
        if ss.iter().all(|&a| a == 0.0) {
            return Err(format!("field {direct} is all zeros"));
        }
        if ss[0] == 0.0 {
            return Err(format!("field {direct} has a zero constant term: the optical axis would lie in the image plane"));
        }
        if invpol.iter().all(|&a| a == 0.0) {
            return Err(format!("field {inverse} is all zeros: it images every direction at the centre"));
        }
    }
    // The radial function must increase from the optical axis over some field.
    let fold = m.theta_max();
    if fold < 1f64.to_radians() {
        let field = if matches!(m, Model::Ocam(_)) { inverse.to_owned() } else { m.shape_fields().to_owned() };
        return Err(format!("{field}: the model's image radius stops growing {:.3}° from the optical axis, so it images no field of view", fold.to_degrees()));
    }
    Ok(())
}

fn check_finite(m: &Model) -> Result<(), String> {
    let nums = m.numbers();
    if nums.iter().any(|v| !v.is_finite()) {
        return Err("a value is not a finite number".into());
    }
    // The GPU takes the model in 32-bit floats; past their range a coefficient would be
    // infinite there (and its terms overflow the f64 chain too).
    if nums.iter().any(|v| v.abs() > f64::from(f32::MAX)) {
        return Err(format!("a value is beyond {:e}, more than the GPU's 32-bit floats hold", f32::MAX));
    }
    m.check()
}

fn size_of(w: Option<f64>, h: Option<f64>, field: &str) -> Result<Option<(u32, u32)>, String> {
    match (w, h) {
        (Some(w), Some(h)) if w >= 1.0 && h >= 1.0 && w.fract() == 0.0 && h.fract() == 0.0 && w <= 1e6 && h <= 1e6 => {
            Ok(Some((w as u32, h as u32)))
        }
        (None, None) => Ok(None),
        _ => Err(format!("{field} is not a pair of positive whole numbers")),
    }
}

/// A number of a YAML node (OpenCV writes `0.` and `1`, both numbers).
fn num(y: &Yaml) -> Option<f64> {
    y.as_f64().or_else(|| y.as_i64().map(|v| v as f64))
}

fn numbers(y: &Yaml, field: &str) -> Result<Vec<f64>, String> {
    let list = y.as_vec().ok_or_else(|| format!("field '{field}' is not a list of numbers"))?;
    list.iter().map(|v| num(v).ok_or_else(|| format!("field '{field}' holds something that is not a number"))).collect()
}

/// An OpenCV matrix node: `rows`, `cols`, `data` (a `!!opencv-matrix` mapping), or a plain list.
fn matrix(y: &Yaml, field: &str, rows: usize, cols: usize) -> Result<Vec<f64>, String> {
    let data = match y {
        Yaml::BadValue => return Err(format!("field '{field}' is missing")),
        Yaml::Hash(_) => {
            let data = numbers(&y["data"], &format!("{field}.data"))?;
            if let (Some(r), Some(c)) = (num(&y["rows"]), num(&y["cols"])) {
                if r * c != data.len() as f64 {
                    return Err(format!("field '{field}' says {r}x{c} but holds {} numbers", data.len()));
                }
            }
            data
        }
        other => numbers(other, field)?,
    };
    if data.len() != rows * cols {
        return Err(format!("field '{field}' has {} numbers where {rows}x{cols} = {} are needed", data.len(), rows * cols));
    }
    Ok(data)
}

fn kannala_brandt(k: &[f64], d: &[f64]) -> Result<Model, String> {
    if k[3].abs() > 1e-9 || k[6].abs() > 1e-9 || k[7].abs() > 1e-9 || (k[8] - 1.0).abs() > 1e-9 {
        return Err("field 'camera_matrix' is not a camera matrix (its last row must be 0 0 1)".into());
    }
    Ok(Model::KannalaBrandt(KannalaBrandt { fx: k[0], fy: k[4], skew: k[1], cx: k[2], cy: k[5], k: [d[0], d[1], d[2], d[3]] }))
}

fn yaml(text: &str, camera: Option<&str>) -> Result<Parsed, String> {
    // OpenCV writes "%YAML:1.0" (not a YAML 1.2 directive); the document follows "---".
    let cleaned: String = text.lines().filter(|l| !l.starts_with("%YAML")).map(|l| format!("{l}\n")).collect();
    check_yaml_size(&cleaned)?;
    let docs = YamlLoader::load_from_str(&cleaned).map_err(|e| format!("not valid YAML: {e}"))?;
    let doc = docs.first().ok_or("the file is empty")?;
    // kalibr names its cameras cam0, cam1, ... (OpenCV's camera_matrix starts with "cam" too).
    let is_camera = |s: &str| camera == Some(s) || s.strip_prefix("cam").is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
    let is_kalibr = doc.as_hash().is_some_and(|h| h.keys().any(|k| k.as_str().is_some_and(is_camera)))
        && !matches!(doc["camera_matrix"], Yaml::Hash(_) | Yaml::Array(_));
    if is_kalibr {
        return kalibr(doc, camera.unwrap_or("cam0"));
    }
    let coefficients = |y: &Yaml| matches!(y["projection"], Yaml::Array(_)) || matches!(y["unprojection"], Yaml::Array(_));
    if coefficients(&doc["parameter"]["coefficients"]) || coefficients(&doc["coefficients"]) {
        return ocam_yaml(doc);
    }
    let field = |names: &[&'static str]| -> (&'static str, &Yaml) {
        names.iter().map(|n| (*n, &doc[*n])).find(|(_, y)| !y.is_badvalue()).unwrap_or((names[0], &Yaml::BadValue))
    };
    let (kname, k) = field(&["camera_matrix", "K"]);
    let (dname, d) = field(&["distortion_coefficients", "D"]);
    let k = matrix(k, kname, 3, 3)?;
    let d = match matrix(d, dname, 4, 1) {
        Ok(d) => d,
        Err(e) if matches!(doc[dname], Yaml::BadValue) => return Err(e),
        Err(_) => matrix(&doc[dname], dname, 1, 4)?,
    };
    let size = size_of(num(&doc["image_width"]), num(&doc["image_height"]), "image_width, image_height")?;
    Ok(("OpenCV YAML", kannala_brandt(&k, &d)?, size))
}

/// A stereo pair's calibration: OpenCV `cv::fisheye::stereoCalibrate`'s file, `K1 D1` (left
/// camera), `K2 D2` (right) and `R` (the right camera's frame from the left's: a point `X1`
/// of the left camera is `R X1 + T` in the right's); or a kalibr camchain, `cam0` the left
/// camera and `cam1` the right, whose `T_cn_cnm1` holds the same `R` and `T`.
#[derive(Debug, Clone, PartialEq)]
pub struct Stereo {
    /// The left camera.
    pub left: Calibration,
    /// The right camera.
    pub right: Calibration,
    /// `R` in our frame (y up): the right camera's direction of the left camera's direction
    /// `d` is `rotation · d`.
    pub rotation: glam::DMat3,
}

/// Reads a stereo calibration ([`Stereo`]); a missing field is named.
pub fn load_stereo(path: &Path) -> Result<Stereo, Error> {
    let content = |what: String| Error::Calibration { origin: Origin::File(path.to_owned()), what };
    let text = crate::read_text(path).map_err(|source| Error::CalibrationIo { path: path.to_owned(), source })?;
    let cleaned: String = text.lines().filter(|l| !l.starts_with("%YAML")).map(|l| format!("{l}\n")).collect();
    check_yaml_size(&cleaned).map_err(content)?;
    let docs = YamlLoader::load_from_str(&cleaned).map_err(|e| content(format!("not valid YAML: {e}")))?;
    let doc = docs.first().ok_or_else(|| content("the file is empty".into()))?;
    let f = glam::DMat3::from_diagonal(glam::DVec3::new(1.0, -1.0, 1.0));
    // A rotation read row by row, turned from the y-down frame into ours: F R F, F = diag(1, -1, 1).
    let ours = |field: &str, r: &[f64]| -> Result<glam::DMat3, Error> {
        let cv = glam::DMat3::from_cols_array(&[r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]]);
        let rotation = f * cv * f;
        let off = (rotation * rotation.transpose() - glam::DMat3::IDENTITY).to_cols_array().iter().fold(0f64, |m, v| m.max(v.abs()));
        if !(off < 1e-3 && (rotation.determinant() - 1.0).abs() < 1e-3) {
            return Err(content(format!("field '{field}' is not a rotation")));
        }
        Ok(rotation)
    };
    if !doc["cam0"].is_badvalue() {
        // kalibr: cam1's T_cn_cnm1 takes cam0's points into cam1's frame, rows [R | T].
        let rows = doc["cam1"]["T_cn_cnm1"].as_vec().ok_or_else(|| content("a kalibr camchain as a stereo pair needs cam1 with field 'cam1.T_cn_cnm1' (the pair's R and T)".into()))?;
        let mut r = Vec::new();
        for row in rows.iter().take(3) {
            match numbers(row, "cam1.T_cn_cnm1").map_err(content)?[..] {
                [a, b, c, _] => r.extend([a, b, c]),
                _ => return Err(content("field 'cam1.T_cn_cnm1' is not a 4 x 4 matrix".into())),
            }
        }
        if rows.len() != 4 || r.len() != 9 {
            return Err(content("field 'cam1.T_cn_cnm1' is not a 4 x 4 matrix".into()));
        }
        return Ok(Stereo { left: load(path, Some("cam0"))?, right: load(path, Some("cam1"))?, rotation: ours("cam1.T_cn_cnm1", &r)? });
    }
    let size = size_of(num(&doc["image_width"]), num(&doc["image_height"]), "image_width, image_height").map_err(content)?;
    let camera = |k: &str, d: &str| -> Result<Calibration, Error> {
        let model = kannala_brandt(&matrix(&doc[k], k, 3, 3).map_err(content)?, &matrix(&doc[d], d, 4, 1).map_err(content)?).map_err(content)?;
        check_model(&model).map_err(|e| content(format!("{k}, {d}: {e}")))?;
        Ok(Calibration { origin: Origin::File(path.to_owned()), format: "OpenCV stereo YAML", model, size, others: Vec::new() })
    };
    let r = matrix(&doc["R"], "R", 3, 3).map_err(content)?;
    Ok(Stereo { left: camera("K1", "D1")?, right: camera("K2", "D2")?, rotation: ours("R", &r)? })
}

/// The most nodes a calibration file's YAML may hold with its aliases expanded (a camchain
/// of several cameras holds a few hundred).
const MAX_YAML_NODES: u64 = 100_000;

/// Refuses YAML whose aliases would expand past [`MAX_YAML_NODES`] (`YamlLoader` copies an
/// anchored node for each alias, so a few lines of nested aliases would take all memory).
fn check_yaml_size(text: &str) -> Result<(), String> {
    use yaml_rust2::parser::{Event, MarkedEventReceiver, Parser};
    use yaml_rust2::scanner::Marker;
    /// Nodes counted so far: each open collection's anchor and count (itself and its children
    /// so far), each finished anchored node's count, and the documents' total.
    #[derive(Default)]
    struct Count {
        open: Vec<(usize, u64)>,
        anchored: std::collections::HashMap<usize, u64>,
        total: u64,
    }
    impl Count {
        fn node(&mut self, anchor: usize, size: u64) {
            if anchor > 0 {
                self.anchored.insert(anchor, size);
            }
            match self.open.last_mut() {
                Some((_, n)) => *n = n.saturating_add(size),
                None => self.total = self.total.saturating_add(size),
            }
        }
    }
    impl MarkedEventReceiver for Count {
        fn on_event(&mut self, ev: Event, _: Marker) {
            match ev {
                Event::Scalar(_, _, anchor, _) => self.node(anchor, 1),
                Event::Alias(id) => {
                    let size = self.anchored.get(&id).copied().unwrap_or(1);
                    self.node(0, size);
                }
                Event::SequenceStart(anchor, _) | Event::MappingStart(anchor, _) => self.open.push((anchor, 1)),
                Event::SequenceEnd | Event::MappingEnd => {
                    if let Some((anchor, n)) = self.open.pop() {
                        self.node(anchor, n);
                    }
                }
                _ => {}
            }
        }
    }
    let mut count = Count::default();
    Parser::new_from_str(text).load(&mut count, true).map_err(|e| format!("not valid YAML: {e}"))?;
    if count.total > MAX_YAML_NODES {
        return Err(format!("its YAML holds more than {MAX_YAML_NODES} values once its aliases are expanded; a calibration holds a few hundred"));
    }
    Ok(())
}

fn kalibr(doc: &Yaml, camera: &str) -> Result<Parsed, String> {
    let cam = &doc[camera];
    if cam.is_badvalue() {
        let names: Vec<&str> = doc.as_hash().into_iter().flat_map(|h| h.keys()).filter_map(|k| k.as_str()).collect();
        return Err(format!("no camera '{camera}' (the file has {})", names.join(", ")));
    }
    let text = |k: &str| cam[k].as_str().ok_or_else(|| format!("field '{camera}.{k}' is missing"));
    let model = text("camera_model")?;
    let intr = numbers(&cam["intrinsics"], &format!("{camera}.intrinsics"))
        .map_err(|e| if cam["intrinsics"].is_badvalue() { format!("field '{camera}.intrinsics' is missing") } else { e })?;
    let res = numbers(&cam["resolution"], &format!("{camera}.resolution")).ok();
    let size = match res.as_deref() {
        Some([w, h]) => size_of(Some(*w), Some(*h), &format!("{camera}.resolution"))?,
        Some(_) => return Err(format!("field '{camera}.resolution' is not [width, height]")),
        None => None,
    };
    let dist = cam["distortion_model"].as_str().unwrap_or("none");
    let m = match (model, dist) {
        ("pinhole", "equidistant") => {
            let [fu, fv, pu, pv] = intr[..] else {
                return Err(format!("field '{camera}.intrinsics' needs [fu, fv, pu, pv]"));
            };
            let k = numbers(&cam["distortion_coeffs"], &format!("{camera}.distortion_coeffs")).map_err(|e| {
                if cam["distortion_coeffs"].is_badvalue() { format!("field '{camera}.distortion_coeffs' is missing") } else { e }
            })?;
            let [k1, k2, k3, k4] = k[..] else {
                return Err(format!("field '{camera}.distortion_coeffs' needs four values k1..k4"));
            };
            Model::KannalaBrandt(KannalaBrandt { fx: fu, fy: fv, skew: 0.0, cx: pu, cy: pv, k: [k1, k2, k3, k4] })
        }
        ("ds", "none") => {
            let [xi, alpha, fu, fv, pu, pv] = intr[..] else {
                return Err(format!("field '{camera}.intrinsics' needs [xi, alpha, fu, fv, pu, pv] for camera_model ds"));
            };
            Model::DoubleSphere(DoubleSphere { xi, alpha, fu, fv, pu, pv })
        }
        ("eucm", "none") => {
            let [alpha, beta, fu, fv, pu, pv] = intr[..] else {
                return Err(format!("field '{camera}.intrinsics' needs [alpha, beta, fu, fv, pu, pv] for camera_model eucm"));
            };
            Model::Eucm(Eucm { alpha, beta, fu, fv, pu, pv })
        }
        // The unified model: kalibr's omni camera without a distortion model on top.
        ("omni", "none") => {
            let [xi, fu, fv, pu, pv] = intr[..] else {
                return Err(format!("field '{camera}.intrinsics' needs [xi, fu, fv, pu, pv] for camera_model omni"));
            };
            if !xi.is_finite() || xi <= -1.0 {
                return Err(format!("field '{camera}.intrinsics': the unified model's xi must be above -1"));
            }
            Model::Eucm(Eucm::unified(xi, fu, fv, pu, pv))
        }
        (m, d) => {
            return Err(format!(
                "{camera}: camera_model '{m}' with distortion_model '{d}' is not one defish reads (pinhole + equidistant, ds, eucm or omni + none)"
            ))
        }
    };
    Ok(("kalibr camchain", m, size))
}

/// OpenCV FileStorage XML: top-level elements under `<opencv_storage>`; a matrix element holds
/// `<rows>`, `<cols>`, `<dt>` and `<data>`.
fn opencv_xml(text: &str) -> Result<Parsed, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    let mut path: Vec<String> = Vec::new();
    // (top-level element, child element or "") -> text.
    let mut values: Vec<((String, String), String)> = Vec::new();
    loop {
        match reader.read_event().map_err(|e| format!("not valid XML: {e}"))? {
            Event::Start(e) => path.push(String::from_utf8_lossy(e.name().as_ref()).into_owned()),
            Event::End(_) => {
                path.pop();
            }
            Event::Text(t) if path.len() >= 2 => {
                let s = t.xml10_content().map_err(|e| format!("not valid XML: {e}"))?;
                xml_append(&mut values, &path, &s);
            }
            Event::GeneralRef(r) if path.len() >= 2 => xml_append(&mut values, &path, &xml_entity(&r, &path[1])?),
            Event::Eof => break,
            _ => {}
        }
    }
    if path.is_empty() && values.is_empty() {
        return Err("no <opencv_storage> content".into());
    }
    let get = |top: &str, child: &str| values.iter().find(|((t, c), _)| t == top && c == child).map(|(_, v)| v.as_str());
    let nums = |s: &str, field: &str| -> Result<Vec<f64>, String> {
        s.split_whitespace().map(|v| v.parse::<f64>().map_err(|_| format!("field '{field}' holds '{v}', not a number"))).collect()
    };
    let mat = |names: &[&str], n: usize| -> Result<Vec<f64>, String> {
        let name = names.iter().find(|n| get(n, "data").is_some()).unwrap_or(&names[0]);
        let data = get(name, "data").ok_or_else(|| format!("field '{name}' (with <data>) is missing"))?;
        let v = nums(data, name)?;
        if v.len() != n {
            return Err(format!("field '{name}' has {} numbers where {n} are needed", v.len()));
        }
        Ok(v)
    };
    let k = mat(&["camera_matrix", "K"], 9)?;
    let d = mat(&["distortion_coefficients", "D"], 4)?;
    let scalar = |n: &str| -> Result<Option<f64>, String> {
        get(n, "").map(|s| s.trim().parse::<f64>().map_err(|_| format!("field '{n}' is not a number"))).transpose()
    };
    let size = size_of(scalar("image_width")?, scalar("image_height")?, "image_width, image_height")?;
    Ok(("OpenCV XML", kannala_brandt(&k, &d)?, size))
}

/// Adds text to the value of the element at `path` (top-level element, child element or "").
fn xml_append(values: &mut Vec<((String, String), String)>, path: &[String], s: &str) {
    let key = (path[1].clone(), path.get(2).cloned().unwrap_or_default());
    match values.iter_mut().find(|(k, _)| *k == key) {
        Some((_, v)) => v.push_str(s),
        None => values.push((key, s.to_owned())),
    }
}

/// The character an XML reference stands for (`&#51;`, `&lt;`); a file's own entities are not
/// expanded (field `field`'s, for the message).
fn xml_entity(r: &quick_xml::events::BytesRef, field: &str) -> Result<String, String> {
    let bad = |e: &dyn std::fmt::Display| format!("not valid XML: {e}");
    let name = r.decode().map_err(|e| bad(&e))?.into_owned();
    let predefined = [("lt", '<'), ("gt", '>'), ("amp", '&'), ("apos", '\''), ("quot", '"')];
    let c = r.resolve_char_ref().map_err(|e| bad(&e))?.or_else(|| predefined.iter().find(|(n, _)| *n == name).map(|p| p.1));
    c.map(String::from).ok_or_else(|| format!("field '{field}' holds the entity '&{name};', which defish does not expand"))
}

/// OCamCalib's `calib_results.txt`: five blocks of numbers after `#` comment lines.
fn ocam_txt(text: &str) -> Result<Parsed, String> {
    let blocks: Vec<Vec<f64>> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|v| v.parse::<f64>().map_err(|_| format!("'{v}' is not a number"))).collect())
        .collect::<Result<_, _>>()?;
    let names = ["ss (the direct polynomial)", "invpol (the inverse polynomial)", "the centre (row, column)", "the affine terms c d e", "the image size (height width)"];
    if blocks.len() < 5 {
        return Err(format!("block '{}' is missing (an OCamCalib calib_results.txt has five)", names[blocks.len()]));
    }
    let poly = |i: usize| -> Result<Vec<f64>, String> {
        let b = &blocks[i];
        let n = b.first().copied().unwrap_or(0.0);
        if n < 1.0 || n.fract() != 0.0 || (b.len() - 1) as f64 != n {
            return Err(format!("block '{}' does not hold its count and that many coefficients", names[i]));
        }
        Ok(b[1..].to_vec())
    };
    let (ss, invpol) = (poly(0)?, poly(1)?);
    if invpol.len() > crate::gpu::uniforms::MAX_INVPOL {
        return Err(format!("invpol has {} terms; defish takes at most {}", invpol.len(), crate::gpu::uniforms::MAX_INVPOL));
    }
    let pair = |i: usize, n: usize| -> Result<&[f64], String> {
        if blocks[i].len() != n {
            return Err(format!("block '{}' needs {n} numbers", names[i]));
        }
        Ok(&blocks[i])
    };
    let (centre, affine, hw) = (pair(2, 2)?, pair(3, 3)?, pair(4, 2)?);
    let size = size_of(Some(hw[1]), Some(hw[0]), "the image size (height width)")?;
    let model = Model::Ocam(Ocam { ss, invpol, xc: centre[0], yc: centre[1], c: affine[0], d: affine[1], e: affine[2] });
    Ok(("OCamCalib", model, size))
}

/// An OCamCalib model in YAML, as the Fisheye Calibration Adapter lays it out: `image: {width,
/// height}`, `parameter: {c, d, e, cx, cy, coefficients: {projection, unprojection}}` (or
/// `coefficients` at the top, `affine: [c, d, e]`). The numbers are OCamCalib's, with the
/// centre named by the picture's axes (`cx` its column, `cy` its row, from 0) and the affine
/// terms as OCamCalib has them (`c` on rows); `projection` is `invpol`, `unprojection` is `ss`.
/// Either polynomial may be written for the optical axis along +z instead of OCamCalib's -z
/// (`ss` with a positive constant; `invpol` zero at +pi/2, not -pi/2): both are turned into
/// OCamCalib's own.
fn ocam_yaml(doc: &Yaml) -> Result<Parsed, String> {
    let p = &doc["parameter"];
    let (coef, at) = if p["coefficients"].is_badvalue() { (&doc["coefficients"], "coefficients") } else { (&p["coefficients"], "parameter.coefficients") };
    let list = |name: &str| -> Result<Vec<f64>, String> {
        let field = format!("{at}.{name}");
        match &coef[name] {
            Yaml::BadValue => Err(format!("field '{field}' is missing")),
            y => numbers(y, &field).and_then(|v| if v.is_empty() { Err(format!("field '{field}' is empty")) } else { Ok(v) }),
        }
    };
    let (mut invpol, mut ss) = (list("projection")?, list("unprojection")?);
    if invpol.len() > crate::gpu::uniforms::MAX_INVPOL {
        return Err(format!("{at}.projection has {} terms; defish takes at most {}", invpol.len(), crate::gpu::uniforms::MAX_INVPOL));
    }
    let scalar = |name: &str| num(&p[name]).ok_or_else(|| format!("field 'parameter.{name}' is missing or not a number"));
    let affine = match &p["affine"] {
        Yaml::BadValue => [scalar("c")?, scalar("d")?, scalar("e")?],
        y => {
            let v = numbers(y, "parameter.affine")?;
            <[f64; 3]>::try_from(v).map_err(|v| format!("field 'parameter.affine' has {} numbers where 3 (c, d, e) are needed", v.len()))?
        }
    };
    let (cx, cy) = (scalar("cx")?, scalar("cy")?);
    // OCamCalib's z points away from the scene: z = ss(0) < 0 on the axis.
    if ss[0] > 0.0 {
        ss.iter_mut().for_each(|a| *a = -*a);
    }
    // OCamCalib's invpol takes atan(z / |(x, y)|), -pi/2 on the axis, where the radius is 0.
    let at_axis = |t: f64| invpol.iter().rev().fold(0.0, |acc, a| acc * t + a);
    if at_axis(std::f64::consts::FRAC_PI_2).abs() < at_axis(-std::f64::consts::FRAC_PI_2).abs() {
        invpol.iter_mut().skip(1).step_by(2).for_each(|a| *a = -*a);
    }
    let size = size_of(num(&doc["image"]["width"]), num(&doc["image"]["height"]), "image.width, image.height")?;
    let [c, d, e] = affine;
    Ok(("OCamCalib YAML", Model::Ocam(Ocam { ss, invpol, xc: cy, yc: cx, c, d, e }), size))
}

/// The scales of each axis where a picture of size `to` is a resize of one of size `from` to
/// the same aspect ratio: a resize rounds each side to whole pixels, so the two scales agree to
/// a pixel (one pixel included: 3840x2160 to 2704x1520, whose height 1521 rounds to a size the
/// encoder takes, is a resize).
pub(crate) fn resize_scales((cw, ch): (u32, u32), (width, height): (u32, u32)) -> Option<(f64, f64)> {
    let (sx, sy) = (f64::from(width) / f64::from(cw), f64::from(height) / f64::from(ch));
    let tolerance = (1.0 + 1e-9) / f64::from(cw.min(ch)) * sx.max(sy).max(1.0);
    ((sx - sy).abs() <= tolerance).then_some((sx, sy))
}

impl Calibration {
    /// The model for a `width × height` picture: as calibrated, or scaled where the picture is
    /// a resize of the calibrated size to the same aspect ratio (to within a pixel of rounding),
    /// each axis by its own factor as the resize moved it; another aspect ratio is an error. A
    /// model normalised to its picture (lensfun's, [`Model::any_picture`]) is made for any size.
    ///
    /// Where the calibration has siblings at other sizes ([`Calibration::others`]), the one of
    /// the picture's own size is taken, else the nearest in size of the picture's aspect ratio;
    /// with none of that ratio the error names every size there is.
    pub fn for_picture(&self, width: u32, height: u32) -> Result<Model, Error> {
        Ok(self.choose(width, height)?.1)
    }

    /// [`Calibration::for_picture`], with the size of the calibration it was made from.
    pub fn choose(&self, width: u32, height: u32) -> Result<((u32, u32), Model), Error> {
        let Some(own) = self.size else { return Ok(((width, height), self.model.clone())) };
        let all: Vec<((u32, u32), &Model)> = std::iter::once((own, &self.model)).chain(self.others.iter().map(|(s, m)| (*s, m))).collect();
        if let Some((s, m)) = all.iter().find(|(s, _)| *s == (width, height)) {
            return Ok((*s, (*m).clone()));
        }
        if self.model.any_picture() {
            return Ok((own, self.model.scaled(f64::from(width) / f64::from(own.0), f64::from(height) / f64::from(own.1))));
        }
        let nearest = all
            .iter()
            .filter_map(|(s, m)| resize_scales(*s, (width, height)).map(|(sx, sy)| (sx.ln().abs(), *s, *m, sx, sy)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        match nearest {
            Some((_, s, m, sx, sy)) => Ok((s, m.scaled(sx, sy))),
            None if self.others.is_empty() => Err(Error::Calibration {
                origin: self.origin.clone(),
                what: format!("calibrated at {}x{}, which is another aspect ratio than the {width}x{height} picture", own.0, own.1),
            }),
            None => {
                let sizes: Vec<String> = all.iter().map(|((w, h), _)| format!("{w}x{h}")).collect();
                Err(Error::Calibration {
                    origin: self.origin.clone(),
                    what: format!("calibrated at {}, none of them the aspect ratio of the {width}x{height} picture", sizes.join(", ")),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // An OpenCV fisheye calibration as `cv::FileStorage` writes it (made-up numbers of the
    // size OpenCV's fits give; the fixtures' own files are read where present, not copied).
    const OPENCV_YAML: &str = "%YAML:1.0\n---\nimage_width: 1000\nimage_height: 750\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 4.4120000000000000e+02, 0., 4.9778000000000000e+02, 0.,\n       4.3960000000000000e+02, 3.7430000000000000e+02, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ 3.2700000000000000e-02, 5.1200000000000000e-02,\n       -4.3600000000000000e-02, 1.2400000000000000e-02 ]\n";

    #[test]
    fn opencv_yaml_with_its_matrix_tag() {
        let (format, m, size) = read(OPENCV_YAML, None).unwrap();
        assert_eq!(format, "OpenCV YAML");
        assert_eq!(size, Some((1000, 750)));
        let Model::KannalaBrandt(KannalaBrandt { fx, fy, skew, cx, cy, k }) = m else { panic!("{m:?}") };
        assert_eq!((fx, fy, skew, cx, cy), (441.2, 439.6, 0.0, 497.78, 374.3));
        assert_eq!(k, [0.0327, 0.0512, -0.0436, 0.0124]);
    }

    #[test]
    fn missing_fields_are_named() {
        let no_d = OPENCV_YAML.split("distortion_coefficients").next().unwrap();
        assert!(read(no_d, None).unwrap_err().contains("distortion_coefficients"));
        let short = OPENCV_YAML.replace("0., 0., 1. ]", "0., 0. ]");
        assert!(read(&short, None).unwrap_err().contains("camera_matrix"));
        let kalibr = "cam0:\n  camera_model: pinhole\n  distortion_model: equidistant\n  resolution: [512, 512]\n  intrinsics: [190.9, 190.9, 254.9, 256.8]\n";
        assert!(read(kalibr, None).unwrap_err().contains("cam0.distortion_coeffs"));
        assert!(read(kalibr, Some("cam3")).unwrap_err().contains("cam3"));
        // An OpenCV file whose matrix is no matrix is not read as a camchain.
        let scalar = OPENCV_YAML.split("camera_matrix").next().unwrap().to_owned() + "camera_matrix: 5\n";
        assert!(read(&scalar, None).unwrap_err().contains("'camera_matrix' is not a list"), "{}", read(&scalar, None).unwrap_err());
        let ocam = "#polynomial coefficients\n5 -206 0 0.002 0 0\n\n#polynomial inverse\n3 290 150 -11\n\n#center\n241 385\n";
        assert!(read(ocam, None).unwrap_err().contains("affine"));
        // Counts past any length are wrong counts (they overflowed in the arithmetic once).
        let huge_rows = OPENCV_YAML.replacen("rows: 3", "rows: 1e30", 1);
        assert!(read(&huge_rows, None).unwrap_err().contains("'camera_matrix' says 1000000000000000000000000000000x3"));
        let huge_k1 = OPENCV_YAML.replacen("3.2700000000000000e-02", "1e308", 1);
        assert!(read(&huge_k1, None).unwrap_err().contains("32-bit floats"));
        let huge_count = ocam.replacen("5 -206", "18446744073709551615 -206", 1) + "\n#affine\n1 0 0\n\n#size\n480 640\n";
        assert!(read(&huge_count, None).unwrap_err().contains("ss (the direct polynomial)"));
    }

    #[test]
    fn kalibr_double_sphere() {
        let text = "cam0:\n  camera_model: ds\n  distortion_model: none\n  intrinsics: [-0.2, 0.59, 156.0, 155.9, 254.9, 256.9]\n  resolution: [512, 512]\ncam1:\n  camera_model: omni\n  distortion_model: radtan\n  intrinsics: [1, 2, 3, 4, 5]\n";
        let (format, m, size) = read(text, None).unwrap();
        assert_eq!((format, size), ("kalibr camchain", Some((512, 512))));
        assert_eq!(m, Model::DoubleSphere(DoubleSphere { xi: -0.2, alpha: 0.59, fu: 156.0, fv: 155.9, pu: 254.9, pv: 256.9 }));
        // omni with radtan distortion on top is not read.
        assert!(read(text, Some("cam1")).unwrap_err().contains("omni"));
    }

    /// kalibr's `eucm` (alpha, beta, fu, fv, pu, pv) and `omni` without distortion (the unified
    /// model, xi, fu, fv, pu, pv, read as EUCM with alpha = xi / (1 + xi), beta 1 and the focal
    /// lengths over 1 + xi); a wrong count names the fields.
    #[test]
    fn kalibr_unified_models() {
        let text = "cam0:\n  camera_model: eucm\n  distortion_model: none\n  intrinsics: [0.63, 1.04, 190.5, 190.4, 254.9, 256.9]\n  resolution: [512, 512]\ncam1:\n  camera_model: omni\n  distortion_model: none\n  intrinsics: [1.0, 400.0, 398.0, 255.3, 256.1]\n  resolution: [512, 512]\ncam2:\n  camera_model: eucm\n  distortion_model: none\n  intrinsics: [0.6, 1.0, 190.0]\n";
        assert_eq!(read(text, None).unwrap().1, Model::Eucm(Eucm { alpha: 0.63, beta: 1.04, fu: 190.5, fv: 190.4, pu: 254.9, pv: 256.9 }));
        assert_eq!(read(text, Some("cam1")).unwrap().1, Model::Eucm(Eucm { alpha: 0.5, beta: 1.0, fu: 200.0, fv: 199.0, pu: 255.3, pv: 256.1 }));
        assert!(read(text, Some("cam2")).unwrap_err().contains("[alpha, beta, fu, fv, pu, pv]"));
    }

    #[test]
    fn xml_character_references_and_entities() {
        let xml = |k: &str| format!("<?xml version=\"1.0\"?>\n<opencv_storage>\n<camera_matrix type_id=\"opencv-matrix\"><rows>3</rows><cols>3</cols><dt>d</dt>\n<data>{k} 0. 497.78 0. 439.6 374.3 0. 0. 1.</data></camera_matrix>\n<distortion_coefficients type_id=\"opencv-matrix\"><rows>4</rows><cols>1</cols><dt>d</dt>\n<data>0.0327 0.0512 -0.0436 0.0124</data></distortion_coefficients>\n</opencv_storage>\n");
        let plain = read(&xml("441.2"), None).unwrap();
        assert_eq!(read(&xml("&#52;41.2"), None).unwrap(), plain);
        assert_eq!(read(&xml("&#x34;41.2"), None).unwrap(), plain);
        let doctype = xml("&lol;441.2").replace("<opencv_storage>", "<!DOCTYPE d [<!ENTITY lol \"1\">]>\n<opencv_storage>");
        let e = read(&doctype, None).unwrap_err();
        assert!(e.contains("'&lol;'") && e.contains("camera_matrix"), "{e}");
    }

    #[test]
    fn yaml_aliases_cannot_take_all_memory() {
        // A camchain whose second camera takes the first's numbers by an alias is read.
        let shared = "cam0:\n  camera_model: ds\n  distortion_model: none\n  intrinsics: &i [-0.2, 0.59, 156.0, 155.9, 254.9, 256.9]\n  resolution: [512, 512]\ncam1:\n  camera_model: ds\n  distortion_model: none\n  intrinsics: *i\n  resolution: [512, 512]\n";
        assert_eq!(read(shared, Some("cam1")).unwrap().1, read(shared, Some("cam0")).unwrap().1);
        // Six levels of nine aliases each expand to 9^6 values (nine levels, to tens of GiB).
        let mut bomb = String::from("a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]\n");
        for i in 1..6 {
            bomb += &format!("a{i}: &a{i} [{}]\n", vec![format!("*a{}", i - 1); 9].join(", "));
        }
        let e = read(&(bomb + shared), None).unwrap_err();
        assert!(e.contains("aliases are expanded"), "{e}");
    }

    #[test]
    fn scaled_and_other_aspect_ratios() {
        let c = Calibration { origin: Origin::File("c.yaml".into()), format: "OpenCV YAML", model: read(OPENCV_YAML, None).unwrap().1, size: Some((1000, 750)), others: Vec::new() };
        let Model::KannalaBrandt(KannalaBrandt { fx, cx, .. }) = c.for_picture(500, 375).unwrap() else { panic!() };
        assert!((fx - 441.2 / 2.0).abs() < 1e-9);
        assert!((cx - ((497.78 + 0.5) / 2.0 - 0.5)).abs() < 1e-9);
        // A quarter, rounded to 250x188: the rows scale by 188/750, not by the mean of the two.
        let Model::KannalaBrandt(KannalaBrandt { fx, fy, cx, cy, .. }) = c.for_picture(250, 188).unwrap() else { panic!() };
        assert!((fx - 441.2 / 4.0).abs() < 1e-9 && (cx - ((497.78 + 0.5) / 4.0 - 0.5)).abs() < 1e-9);
        let sy = 188.0 / 750.0;
        assert!((fy - 439.6 * sy).abs() < 1e-9 && (cy - ((374.3 + 0.5) * sy - 0.5)).abs() < 1e-9, "{fy} {cy}");
        let e = c.for_picture(1000, 1000).unwrap_err().to_string();
        assert!(e.starts_with("calibration file c.yaml: calibrated at 1000x750") && e.contains("aspect ratio"), "{e}");
        // A lens profile or a lensfun lens is named by its own name, not as a file.
        let named = Calibration { origin: Origin::Named("lensfun lens 'L'".into()), ..c };
        let e = named.for_picture(1000, 1000).unwrap_err().to_string();
        assert!(e.starts_with("lensfun lens 'L': calibrated at 1000x750"), "{e}");
    }

    /// A made-up OCamCalib calibration (an equidistant-like `invpol`, zero on the axis) as
    /// `calib_results.txt` and as the Fisheye Calibration Adapter's YAML, with OCamCalib's
    /// conventions and with +z ones (`ss` negated, `invpol`'s odd terms negated), the affine
    /// terms as `c, d, e` or `affine`, the coefficients in `parameter` or at the top: the same
    /// model; a missing field is named.
    #[test]
    fn ocam_yaml_as_the_adapter_writes_it() {
        let ss = [-1.8e+02, 0.0, 1.2e-03, -2.0e-06, 5.0e-09];
        let invpol = [282.743339, 180.0, 0.5, -0.25];
        let list = |v: &[f64]| v.iter().map(f64::to_string).collect::<Vec<_>>().join(" ");
        let txt = format!("#polynomial coefficients for the DIRECT mapping function\n\n5 {}\n\n#polynomial coefficients for the inverse mapping function\n\n4 {}\n\n#center: \"row\" and \"column\"\n\n240.5 380.25\n\n#affine parameters \"c\", \"d\", \"e\"\n\n0.999105 -0.0375 0.0412\n\n#image size: \"height\" and \"width\"\n\n480 748\n", list(&ss), list(&invpol));
        let (_, want, size) = read(&txt, None).unwrap();
        let yaml = |ss: &[f64], invpol: &[f64]| {
            let (ss, invpol) = (list(ss).replace(' ', ", "), list(invpol).replace(' ', ", "));
            let inner = format!("image:\n  width: 748\n  height: 480\nparameter:\n  c: 0.999105\n  d: -0.0375\n  e: 0.0412\n  cx: 380.25\n  cy: 240.5\n  coefficients:\n    projection: [{invpol}]\n    unprojection: [{ss}]\n");
            let top = format!("image:\n  width: 748\n  height: 480\nparameter:\n  affine: [0.999105, -0.0375, 0.0412]\n  cx: 380.25\n  cy: 240.5\ncoefficients:\n  projection: [{invpol}]\n  unprojection: [{ss}]\n");
            [inner, top]
        };
        let plus_z_ss = ss.map(|a| -a);
        let plus_z_invpol: Vec<f64> = invpol.iter().enumerate().map(|(i, a)| if i % 2 == 1 { -a } else { *a }).collect();
        let texts: Vec<String> = [yaml(&ss, &invpol), yaml(&plus_z_ss, &plus_z_invpol)].concat();
        for text in &texts {
            let (format, m, s) = read(text, None).unwrap();
            assert_eq!((format, s), ("OCamCalib YAML", size));
            assert_eq!(m, want, "{text}");
        }
        assert!(read(&texts[0].replace("  cx: 380.25\n", ""), None).unwrap_err().contains("parameter.cx"));
        let no_projection: String = texts[0].lines().filter(|l| !l.contains("projection: [282")).map(|l| format!("{l}\n")).collect();
        assert!(read(&no_projection, None).unwrap_err().contains("parameter.coefficients.projection"), "{no_projection}");
        assert!(read(&texts[1].replace("0.999105, ", ""), None).unwrap_err().contains("parameter.affine"));
    }

    /// The real files of `../shared/fixtures/real/`, where present (checked by what must hold
    /// of them, not by their digits: those stay in the fixtures).
    #[test]
    fn fixtures_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures/real");
        if !dir.exists() {
            assert!(std::env::var_os("CI").is_none(), "CI has the fixtures");
            eprintln!("skipped: no fixtures");
            return;
        }
        // The GoPro's XML, and the same numbers written as OpenCV YAML: the same model.
        let xml = load(&dir.join("kb_gopro3_out_camera_fisheye_data.xml"), None).unwrap();
        assert_eq!((xml.format, xml.size), ("OpenCV XML", Some((1000, 750))));
        let Model::KannalaBrandt(KannalaBrandt { fx, fy, skew, cx, cy, k }) = xml.model.clone() else { panic!("{:?}", xml.model) };
        assert!(fx > 300.0 && fy > 300.0 && skew == 0.0 && (cx - 500.0).abs() < 50.0 && (cy - 375.0).abs() < 50.0, "{:?}", xml.model);
        let yaml = format!("%YAML:1.0\n---\nimage_width: 1000\nimage_height: 750\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {fx:e}, 0., {cx:e}, 0., {fy:e}, {cy:e}, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ {:e}, {:e}, {:e}, {:e} ]\n", k[0], k[1], k[2], k[3]);
        assert_eq!(read(&yaml, None).unwrap().1, xml.model, "the XML and the YAML written from it agree");
        // TUM VI's camchain: two pinhole-equidistant cameras of 512 x 512, centres near the middle.
        let kb = load(&dir.join("kb_tumvi_camchain-imucam-imucalib.yaml"), None).unwrap();
        let cam1 = load(&dir.join("kb_tumvi_camchain-imucam-imucalib.yaml"), Some("cam1")).unwrap();
        assert_eq!((kb.format, kb.size, cam1.size), ("kalibr camchain", Some((512, 512)), Some((512, 512))));
        for m in [&kb.model, &cam1.model] {
            let Model::KannalaBrandt(KannalaBrandt { fx, cx, cy, k, .. }) = m else { panic!("{m:?}") };
            assert!(*fx > 100.0 && (cx - 256.0).abs() < 20.0 && (cy - 256.0).abs() < 20.0 && k.iter().all(|v| v.abs() < 0.1), "{m:?}");
        }
        assert_ne!(kb.model, cam1.model);
        // OCamCalib's calib_results.txt of a 748 x 480 camera: the centre's row, then column.
        let oc = load(&dir.join("ocam_fisheye2_calib_results.txt"), None).unwrap();
        assert_eq!((oc.format, oc.size), ("OCamCalib", Some((748, 480))));
        let Model::Ocam(Ocam { ss, invpol, xc, yc, .. }) = &oc.model else { panic!() };
        assert!(ss.len() == 5 && invpol.len() == 12 && ss[0] < 0.0 && (xc - 240.0).abs() < 30.0 && (yc - 374.0).abs() < 30.0, "{:?}", oc.model);
        // The 190° lens's OCamCalib numbers in YAML (752 x 480): centre by column cx and row
        // cy (the fixtures' README: the optical centre (359.83, 243.61)), its `ss` for +z
        // turned into OCamCalib's, and its `invpol` zero on the axis (-pi/2).
        let y = load(&dir.join("ocam190_OcamCalib.yml"), None).unwrap();
        assert_eq!((y.format, y.size), ("OCamCalib YAML", Some((752, 480))));
        let Model::Ocam(Ocam { ss, invpol, xc, yc, .. }) = &y.model else { panic!() };
        let rho_on_axis = invpol.iter().rev().fold(0.0, |acc, a| acc * -std::f64::consts::FRAC_PI_2 + a);
        assert!(ss[0] < 0.0 && rho_on_axis.abs() < 0.5 && (yc - 359.83).abs() < 0.01 && (xc - 243.61).abs() < 0.01, "{:?} (rho {rho_on_axis})", y.model);
    }
}
