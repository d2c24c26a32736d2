//! The `defish` command line: a thin layer over the library (geometry.md §6).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use defish::decode::{self, Budget};
use defish::setup::{self, LensChoice, ViewChoice};
use defish::error::{check_circle, check_size};
use defish::geometry::{Circle, Mapping};
use defish::{say, still, AdapterPreference, Context, Error, Interp, Remapper};

/// Fisheye correction on the GPU (Vulkan, or lavapipe without a GPU): any lens, ideal or
/// calibrated, to a latitude-longitude, perspective, cylindrical, stereographic or fisheye view.
#[derive(Parser)]
#[command(version, about, propagate_version = true)]
struct Cli {
    /// Print what is being done (adapter, circle, sizes, timings) on stderr.
    #[arg(short, long, global = true)]
    verbose: bool,
    /// Which GPU adapter to use: the best one (auto) or a software one (cpu).
    #[arg(long, global = true, value_enum, default_value_t = AdapterArg::Auto)]
    adapter: AdapterArg,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Correct a fisheye still image into a latitude-longitude, perspective or other view.
    Correct(CorrectArgs),
    /// Write the correction as an STMap (32-bit float TIFF or OpenEXR) for Nuke, Resolve or
    /// After Effects: each output pixel's source position, and where it has one.
    ///
    /// With --dual (the circles given with --circles, or --calib twice) each pixel's source is
    /// the lens that sees it nearer its own axis: a hard seam in the middle of the overlap, as
    /// an STMap holds one source a pixel (a --blend above 0, --align and --match-exposure are for
    /// correct and stream).
    Map(MapArgs),
    /// Find the image circle of a fisheye picture and print it.
    Detect(DetectArgs),
    /// Correct video frame by frame: raw frames or YUV4MPEG2 from stdin to stdout.
    Stream(StreamArgs),
    /// Measure correction speed on generated frames (and ffmpeg's v360 with --compare).
    Bench(BenchArgs),
    /// Render a synthetic fisheye picture of a procedural scene with a known circle (demo and
    /// test input).
    Synth(SynthArgs),
}

#[derive(clap::Args)]
#[command(after_help = "The map's channels (geometry.md §12): red x / W_src, green 1 - y / H_src (the STMap convention, \
origin bottom-left, (x, y) the source position with pixel centres at +0.5), blue 1 where the output \
pixel has a source and 0 where it gets the fill.\n\nExample:\n  \
defish map -o stmap.exr --source-size 4000x3000 --circle 2000,1500,1480 --projection perspective --hfov 100")]
struct MapArgs {
    /// Where to write the map: .tif/.tiff (32-bit float RGB) or .exr.
    #[arg(short, long)]
    output: PathBuf,
    /// The size of the fisheye pictures the map is for.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    source_size: (u32, u32),
    /// Output size; default as for `correct --size`.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    size: Option<(u32, u32)>,
    #[command(flatten)]
    chain: ChainArgs,
    #[command(flatten)]
    dual: DualArgs,
}

#[derive(clap::Args)]
struct DetectArgs {
    /// The fisheye image (PNG, JPEG or TIFF); `-` reads standard input.
    input: PathBuf,
    /// Print one JSON object: cx, cy, radius, confidence, residual, rim_visible, width, height,
    /// and housing (a lit ring or halo outside the picture) or ellipse where seen.
    #[arg(long)]
    json: bool,
    /// Also write a picture of what was found: the circle and its centre (green), a housing
    /// ring's outer edge (dashed orange), the rim points used (cyan) and rejected (red).
    #[arg(long, value_name = "OUT.png")]
    overlay: Option<PathBuf>,
    /// A dual-fisheye frame: find the circle in each half (front lens left, back lens right)
    /// and print both, as --circles takes them.
    #[arg(long)]
    dual: bool,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
  ffmpeg -i in.mp4 -f rawvideo -pix_fmt rgb24 - | defish stream --size 1920x1920 --pix-fmt rgb24 \\\n    \
  | ffmpeg -f rawvideo -pix_fmt rgb24 -s 1920x1920 -i - out.mp4\n  \
  ffmpeg -i in.mp4 -f yuv4mpegpipe - | defish stream --format y4m | ffmpeg -f yuv4mpegpipe -i - out.mp4")]
struct StreamArgs {
    /// The input container: raw frames (give --size and --pix-fmt) or YUV4MPEG2 (its header
    /// gives the size and format; interlaced frames, It or Ib, are corrected field by field).
    #[arg(long, value_enum, default_value_t = FormatArg::Raw)]
    format: FormatArg,
    /// Raw input frame size (the output's is --out-size).
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    size: Option<(u32, u32)>,
    /// Raw pixel format, as ffmpeg names it.
    #[arg(long, value_enum)]
    pix_fmt: Option<PixFmtArg>,
    /// Output frame size; default as for `correct --size`.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    out_size: Option<(u32, u32)>,
    /// A virtual camera: a CSV of key frames `frame,yaw,pitch,roll,hfov` (frames from 0),
    /// interpolated linearly between them and held before the first and after the last.
    #[arg(long, value_name = "FILE.csv")]
    view_path: Option<PathBuf>,
    #[command(flatten)]
    chain: ChainArgs,
    #[command(flatten)]
    sampling: SamplingArgs,
    #[command(flatten)]
    dual: DualArgs,
}

/// The lens and the view: the options `correct`, `map` and `stream` share (geometry.md §7-§9).
#[derive(clap::Args)]
struct ChainArgs {
    /// The model of an ideal lens.
    #[arg(long, value_enum, default_value_t = LensArg::Equidistant, help_heading = "Lens")]
    lens: LensArg,
    /// Lens field of view in degrees, in (0, 360] (orthographic (0, 180], stereographic
    /// (0, 360)); default 180. With --calib: a further limit on what is sampled.
    #[arg(long, value_parser = parse_fov, allow_negative_numbers = true, help_heading = "Lens")]
    fov: Option<f64>,
    /// The image circle as CX,CY,R in pixels (origin at the top-left corner); without it, it
    /// is detected (on a stream's first frame with a picture, and kept).
    #[arg(long, value_parser = parse_circle, value_name = "CX,CY,R", allow_hyphen_values = true, help_heading = "Lens")]
    circle: Option<Circle>,
    /// A calibration file instead of --lens and --circle: OpenCV fisheye YAML or XML, kalibr
    /// camchain YAML (pinhole-equidistant, ds, eucm or omni), OCamCalib calib_results.txt (or its numbers
    /// in YAML). With --dual, twice: the front lens's, then the back lens's, each calibrated on
    /// its half of the frame (or once: a kalibr camchain with --camera twice).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["lens", "circle"], help_heading = "Lens")]
    calib: Vec<PathBuf>,
    /// The camera of a kalibr camchain (default cam0); with --dual, twice: front, then back.
    #[arg(long, value_name = "NAME", requires = "calib", help_heading = "Lens")]
    camera: Vec<String>,
    /// The output projection.
    #[arg(long, value_enum, default_value_t = ProjectionArg::Latlong, help_heading = "View")]
    projection: ProjectionArg,
    /// Horizontal field of view of the output in degrees; default: the lens's (latlong,
    /// cylindrical), 90 (perspective), 180 (stereographic, fisheye).
    #[arg(long, value_parser = parse_angle, allow_negative_numbers = true, help_heading = "View")]
    hfov: Option<f64>,
    /// Vertical field of view in degrees (latlong: default 180; cylindrical).
    #[arg(long, value_parser = parse_angle, allow_negative_numbers = true, help_heading = "View")]
    vfov: Option<f64>,
    /// Turn the view right by this many degrees.
    #[arg(long, value_parser = parse_angle, default_value_t = 0.0, allow_negative_numbers = true, help_heading = "View")]
    yaw: f64,
    /// Turn the view up by this many degrees.
    #[arg(long, value_parser = parse_angle, default_value_t = 0.0, allow_negative_numbers = true, help_heading = "View")]
    pitch: f64,
    /// Turn the view counter-clockwise by this many degrees.
    #[arg(long, value_parser = parse_angle, default_value_t = 0.0, allow_negative_numbers = true, help_heading = "View")]
    roll: f64,
}

/// How the fisheye picture is sampled (geometry.md §10): the options `correct` and `stream` share
/// besides the chain.
#[derive(clap::Args)]
struct SamplingArgs {
    /// How the fisheye picture is sampled.
    #[arg(long, value_enum, default_value_t = InterpArg::Bilinear)]
    interp: InterpArg,
    /// Where the output shrinks the source, average the kernel over each output pixel's
    /// footprint (the chain's Jacobian there), so that detail finer than the output does not
    /// alias; not with --interp nearest.
    #[arg(long)]
    antialias: bool,
}

impl SamplingArgs {
    /// The sampler, checked: antialiasing spreads a kernel, which nearest is not.
    fn sampling(&self) -> anyhow::Result<defish::Sampling> {
        if self.antialias && matches!(self.interp, InterpArg::Nearest) {
            return Err(usage("--antialias spreads a kernel over the footprint; use it with bilinear, bicubic or lanczos3, not nearest"));
        }
        Ok(defish::Sampling { interp: self.interp.into(), antialias: self.antialias })
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum LensArg {
    Equidistant,
    Equisolid,
    Stereographic,
    Orthographic,
}

#[derive(Clone, Copy, ValueEnum)]
enum ProjectionArg {
    Latlong,
    Perspective,
    Cylindrical,
    Stereographic,
    Fisheye,
}

impl ChainArgs {
    /// The lens and view choices, range-checked (usage errors) and with the calibration file
    /// read (its errors are not usage errors).
    fn choices(&self, size: Option<(u32, u32)>) -> anyhow::Result<(LensChoice, ViewChoice)> {
        if self.calib.len() > 1 || self.camera.len() > 1 {
            return Err(usage("--calib and --camera are given once for one lens (twice with --dual: the front lens, then the back one)"));
        }
        let view = self.view_choice(size)?;
        Ok((self.lens_choice(180.0)?, view))
    }

    /// A dual frame's calibrated lenses (geometry.md §11): `--calib FRONT --calib BACK` (with no
    /// --camera or two), or one kalibr camchain with `--camera FRONT --camera BACK`; `None`
    /// for ideal lenses. --fov (default 190) limits each.
    fn dual_calibrations(&self) -> anyhow::Result<Option<(LensChoice, LensChoice)>> {
        let load = |path: &PathBuf, camera: Option<&String>| -> anyhow::Result<LensChoice> {
            let calib = defish::calib::load(path, camera.map(String::as_str))?;
            Ok(LensChoice::Calibrated { calib, fov_deg: Some(self.fov.unwrap_or(DUAL_FOV)) })
        };
        let (c, k) = (&self.calib, &self.camera);
        Ok(match (c.len(), k.len()) {
            (0, _) => None,
            (2, 0) => Some((load(&c[0], None)?, load(&c[1], None)?)),
            (2, 2) => Some((load(&c[0], Some(&k[0]))?, load(&c[1], Some(&k[1]))?)),
            (1, 2) => Some((load(&c[0], Some(&k[0]))?, load(&c[0], Some(&k[1]))?)),
            _ => {
                return Err(usage(
                    "with --dual, --calib gives both lenses: --calib FRONT --calib BACK, or one kalibr camchain with --camera FRONT --camera BACK",
                ))
            }
        })
    }

    /// The view, range-checked (usage errors).
    fn view_choice(&self, size: Option<(u32, u32)>) -> anyhow::Result<ViewChoice> {
        use defish::model::Projection;
        let projection = match self.projection {
            ProjectionArg::Latlong => Projection::Latlong,
            ProjectionArg::Perspective => Projection::Perspective,
            ProjectionArg::Cylindrical => Projection::Cylindrical,
            ProjectionArg::Stereographic => Projection::Stereographic,
            ProjectionArg::Fisheye => Projection::Fisheye,
        };
        let view = ViewChoice {
            projection,
            hfov_deg: self.hfov,
            vfov_deg: self.vfov,
            yaw_pitch_roll: [self.yaw, self.pitch, self.roll],
            size,
        };
        view.check().map_err(|e| usage(&e.to_string()))?;
        Ok(view)
    }

    /// The lens: ideal (range-checked, `default_fov` without --fov: 190 for --dual) or the
    /// first --calib.
    fn lens_choice(&self, default_fov: f64) -> anyhow::Result<LensChoice> {
        use defish::model::Ideal;
        Ok(match self.calib.first() {
            None => {
                let kind = match self.lens {
                    LensArg::Equidistant => Ideal::Equidistant,
                    LensArg::Equisolid => Ideal::Equisolid,
                    LensArg::Stereographic => Ideal::Stereographic,
                    LensArg::Orthographic => Ideal::Orthographic,
                };
                let lens = LensChoice::Ideal { kind, fov_deg: self.fov.unwrap_or(default_fov) };
                lens.check().map_err(|e| usage(&e.to_string()))?;
                lens
            }
            Some(path) => LensChoice::Calibrated {
                calib: defish::calib::load(path, self.camera.first().map(String::as_str))?,
                fov_deg: self.fov,
            },
        })
    }
}

/// A dual-fisheye frame (geometry.md §11): the options `correct` and `stream` share.
#[derive(clap::Args)]
struct DualArgs {
    /// The frame holds two lenses side by side, back to back (a 360° camera): the left half
    /// looks forward, the right half back. --fov defaults to 190, the output to the whole
    /// sphere (latlong 360x180°).
    #[arg(long, conflicts_with = "circle", help_heading = "Dual fisheye")]
    dual: bool,
    /// The two image circles, front (left) then back (right), in frame coordinates; without
    /// it (and without --calib), each is detected in its half.
    #[arg(long, value_parser = parse_circles, value_name = "CX,CY,R:CX,CY,R", requires = "dual", conflicts_with = "calib", allow_hyphen_values = true, help_heading = "Dual fisheye")]
    circles: Option<(Circle, Circle)>,
    /// How the back lens is turned from exactly back to back: yaw, pitch, roll in degrees (as
    /// --yaw, --pitch, --roll).
    #[arg(long, value_parser = parse_rotation, value_name = "YAW,PITCH,ROLL", requires = "dual", allow_hyphen_values = true, help_heading = "Dual fisheye")]
    back_rotation: Option<[f64; 3]>,
    /// The width of the seam's blend in degrees, at most the overlap (--fov minus 180); 0 is a
    /// hard seam. Default: the whole overlap.
    #[arg(long, value_parser = parse_angle, value_name = "DEG", requires = "dual", allow_negative_numbers = true, help_heading = "Dual fisheye")]
    blend: Option<f64>,
    /// Estimate the back lens's rotation by making the two lenses agree in the overlap
    /// (starting from --back-rotation; a stream's first frame with a picture, kept); -v prints it for reuse
    /// as --back-rotation.
    #[arg(long, requires = "dual", help_heading = "Dual fisheye")]
    align: bool,
    /// Match the two lenses' exposure: a gain a lens and colour channel that makes their mean
    /// levels agree in the overlap (after --align; a stream's first frame with a picture, kept); -v prints
    /// the gains.
    #[arg(long, requires = "dual", help_heading = "Dual fisheye")]
    match_exposure: bool,
}

/// The dual options of a command, when --dual is given: their choice and how the lenses are
/// given (the command's lens is the front one).
type Dual = Option<(setup::DualChoice, setup::DualLenses)>;

impl DualArgs {
    /// The lens, view and sampler of `chain` and `sampling` (output `size`) with these dual
    /// options, checked: with --dual, --fov defaults to 190.
    fn with(&self, chain: &ChainArgs, sampling: &SamplingArgs, size: Option<(u32, u32)>) -> anyhow::Result<(LensChoice, ViewChoice, defish::Sampling, Dual)> {
        let sampling = sampling.sampling()?;
        let (lens, view, dual) = self.chain(chain, size)?;
        Ok((lens, view, sampling, dual))
    }

    /// [`DualArgs::with`] without the sampler.
    fn chain(&self, chain: &ChainArgs, size: Option<(u32, u32)>) -> anyhow::Result<(LensChoice, ViewChoice, Dual)> {
        if !self.dual {
            let (lens, view) = chain.choices(size)?;
            return Ok((lens, view, None));
        }
        let view = chain.view_choice(size)?;
        let (lens, lenses) = match chain.dual_calibrations()? {
            Some((front, back)) => (front, setup::DualLenses::Calibrated(back)),
            None => (chain.lens_choice(DUAL_FOV)?, setup::DualLenses::Ideal(self.circles)),
        };
        // Out of range is a usage error (geometry.md §9): the overlap is the smaller lens's field of
        // view past 180°, given by --fov or by the pair's calibration files.
        let alpha = lens.fov().min(lenses.back(&lens).fov());
        setup::blend_width(self.blend, alpha).map_err(|e| usage(&e.to_string()))?;
        let choice = setup::DualChoice {
            back_rotation_deg: self.back_rotation.unwrap_or([0.0; 3]),
            blend_deg: self.blend,
            align: self.align,
            match_exposure: self.match_exposure,
        };
        Ok((lens, view, Some((choice, lenses))))
    }
}

fn parse_circles(s: &str) -> Result<(Circle, Circle), String> {
    let (a, b) = s.split_once(':').ok_or_else(|| format!("'{s}' is not CX,CY,R:CX,CY,R (front, then back)"))?;
    Ok((parse_circle(a)?, parse_circle(b)?))
}

fn parse_exposure(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(|t| t.trim().parse::<f64>().map_err(|_| format!("'{t}' is not a number"))).collect::<Result<_, _>>()?;
    match v[..] {
        [r, g, b] if [r, g, b].iter().all(|f| (0.0..=4.0).contains(f)) => Ok([r, g, b]),
        [_, _, _] => Err("the back exposure's factors are between 0 and 4".into()),
        _ => Err(format!("'{s}' is not R,G,B (three factors)")),
    }
}

fn parse_rotation(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(parse_angle).collect::<Result<_, _>>()?;
    let [y, p, r] = v[..] else { return Err(format!("'{s}' is not YAW,PITCH,ROLL (three angles in degrees)")) };
    if [y, p, r].iter().any(|a| a.abs() > 3600.0) {
        return Err("the back rotation's angles are degrees within ±3600".into());
    }
    Ok([y, p, r])
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Also write the cases as a JSON list here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Also draw throughput against size as SVG here.
    #[arg(long, value_name = "FILE.svg", value_parser = parse_svg_path)]
    plot: Option<PathBuf>,
    /// Run ffmpeg's v360 filter on the same frames (when ffmpeg is on PATH) and add the ratio.
    #[arg(long)]
    compare: bool,
    /// Square frame sides to measure.
    #[arg(long, value_delimiter = ',', default_value = "1024,2048,4096,8192", value_parser = parse_bench_side)]
    sizes: Vec<u32>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FormatArg {
    Raw,
    Y4m,
}

#[derive(Clone, Copy, ValueEnum)]
enum PixFmtArg {
    Rgb24,
    Rgba,
    Gray,
    Gray16le,
    Rgb48le,
    Yuv420p,
    Yuv422p,
    Yuv444p,
    Yuva444p,
    Nv12,
    Yuv420p10le,
    Yuv422p10le,
    Yuv444p10le,
    P010le,
}

#[derive(clap::Args)]
struct SynthArgs {
    /// Where to write it (.png, .jpg, .tif).
    output: PathBuf,
    /// Canvas size.
    #[arg(long, value_parser = parse_size, value_name = "WxH", default_value = "1600x1200")]
    canvas: (u32, u32),
    /// The image circle as CX,CY,R; default: centred, touching the shorter side.
    #[arg(long, value_parser = parse_circle, value_name = "CX,CY,R")]
    circle: Option<Circle>,
    /// Lens field of view in degrees.
    #[arg(long, default_value_t = 180.0, value_parser = parse_fov, allow_negative_numbers = true)]
    fov: f64,
    /// Paint the floor black up to the rim (dark content touching the rim).
    #[arg(long)]
    dark_floor: bool,
    /// Vignetting: the rim at (1 - K) of the centre's brightness, K in [0, 1].
    #[arg(long, value_name = "K", default_value_t = 0.0, value_parser = parse_unit, allow_negative_numbers = true)]
    vignette: f64,
    /// Gaussian sensor noise, standard deviation in 8-bit levels, in [0, 255].
    #[arg(long, value_name = "SIGMA", default_value_t = 0.0, value_parser = parse_noise, allow_negative_numbers = true)]
    noise: f64,
    /// Gray level (0-255) of the canvas around the circle.
    #[arg(long, value_name = "LEVEL", default_value_t = 0)]
    surround: u8,
    /// A dual-fisheye frame (geometry.md §11): two lenses of --fov back to back, side by side, each
    /// circle centred in its half and touching its shorter side.
    #[arg(long, conflicts_with_all = ["circle", "dark_floor", "vignette", "noise"])]
    dual: bool,
    /// With --dual: how the back lens is turned from back to back (yaw, pitch, roll, degrees).
    #[arg(long, value_parser = parse_rotation, value_name = "YAW,PITCH,ROLL", requires = "dual", allow_hyphen_values = true)]
    back_rotation: Option<[f64; 3]>,
    /// With --dual: the back lens's exposure against the front's, a factor for red, green and
    /// blue (a pair whose lenses meter on their own).
    #[arg(long, value_parser = parse_exposure, value_name = "R,G,B", requires = "dual")]
    back_exposure: Option<[f64; 3]>,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
  defish correct fisheye.jpg -o latlong.jpg\n  \
  defish correct shoot/*.jpg -o corrected/ --same-circle     (a folder of one lens's photos)\n  \
  defish correct in.png -o view.png --projection perspective --hfov 100 --yaw 30")]
struct CorrectArgs {
    /// The fisheye images (PNG, JPEG or TIFF; 8 or 16 bits a channel); `-` reads standard
    /// input. With several, -o names an existing folder.
    #[arg(required = true, num_args = 1.., value_name = "INPUT")]
    inputs: Vec<PathBuf>,
    /// Where to write the result; the extension names the format (.png, .jpg, .tif); `-` writes
    /// standard output (give --format). An existing folder: each input is written into it under
    /// its own name and format.
    #[arg(short, long)]
    output: PathBuf,
    /// In a batch, detect the circle on the first picture and use it for all (one lens, one
    /// camera).
    #[arg(long, conflicts_with_all = ["circle", "calib", "dual"])]
    same_circle: bool,
    /// The output's format, for `-o -` (else the extension's).
    #[arg(long, value_enum)]
    format: Option<ImageFormatArg>,
    /// JPEG quality of a .jpg output, 1-100.
    #[arg(long, default_value_t = 92, value_parser = clap::value_parser!(u8).range(1..=100))]
    jpeg_quality: u8,
    /// Output size; default: latlong and cylindrical height 2R·vfov/180°, width height·hfov/vfov;
    /// the others 2R square (with --calib, R is from the principal point to the nearest edge).
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    size: Option<(u32, u32)>,
    #[command(flatten)]
    chain: ChainArgs,
    #[command(flatten)]
    sampling: SamplingArgs,
    #[command(flatten)]
    dual: DualArgs,
}

#[derive(Clone, Copy, ValueEnum)]
enum ImageFormatArg {
    Png,
    #[value(alias = "jpeg")]
    Jpg,
    #[value(alias = "tiff")]
    Tif,
}

impl ImageFormatArg {
    fn format(self) -> image::ImageFormat {
        match self {
            ImageFormatArg::Png => image::ImageFormat::Png,
            ImageFormatArg::Jpg => image::ImageFormat::Jpeg,
            ImageFormatArg::Tif => image::ImageFormat::Tiff,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum InterpArg {
    Nearest,
    Bilinear,
    Bicubic,
    Lanczos3,
}

impl From<InterpArg> for Interp {
    fn from(a: InterpArg) -> Self {
        match a {
            InterpArg::Nearest => Interp::Nearest,
            InterpArg::Bilinear => Interp::Bilinear,
            InterpArg::Bicubic => Interp::Bicubic,
            InterpArg::Lanczos3 => Interp::Lanczos3,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum AdapterArg {
    Auto,
    Cpu,
}

/// An angle in degrees (ranges that depend on other options are checked with them).
fn parse_angle(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number of degrees"))?;
    if v.is_finite() { Ok(v) } else { Err(format!("{v} is not a finite angle")) }
}

fn parse_fov(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number of degrees"))?;
    if v > 0.0 && v <= 360.0 {
        Ok(v)
    } else {
        Err(format!("{v}° is outside (0, 360]"))
    }
}

/// A number within `[lo, hi]` (NaN and infinities are not).
fn parse_within(s: &str, lo: f64, hi: f64) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(format!("{v} is outside [{lo}, {hi}]"))
    }
}

fn parse_unit(s: &str) -> Result<f64, String> {
    parse_within(s, 0.0, 1.0)
}

fn parse_noise(s: &str) -> Result<f64, String> {
    parse_within(s, 0.0, 255.0)
}

/// Benchmark frame sides: 16 px at least (the device's limit is checked once it is open).
fn parse_bench_side(s: &str) -> Result<u32, String> {
    let v: u32 = s.trim().parse().map_err(|_| format!("'{s}' is not a whole number of pixels"))?;
    if v < 16 {
        return Err(format!("frame side {v} is too small to measure (16 px at least)"));
    }
    Ok(v)
}

fn parse_svg_path(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match p.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Ok(p),
        _ => Err(format!("the plot is drawn as SVG: name a .svg file, not '{s}'")),
    }
}

/// The largest circle centre offset and radius taken, in pixels: far beyond any picture (the
/// device's limit applies to the sizes that follow from them), small enough that sizes derived
/// from them stay exact.
const MAX_CIRCLE_PX: f64 = 1e6;

fn parse_circle(s: &str) -> Result<Circle, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}' is not CX,CY,R (three numbers)"))?;
    let [cx, cy, r] = v[..] else { return Err(format!("'{s}' is not CX,CY,R (three numbers)")) };
    if !(cx.is_finite() && cy.is_finite()) {
        return Err(format!("centre ({cx}, {cy}) is not finite"));
    }
    if !(r > 0.0 && r.is_finite()) {
        return Err(format!("radius {r} must be a positive number of pixels"));
    }
    if cx.abs().max(cy.abs()).max(r) > MAX_CIRCLE_PX {
        return Err(format!("'{s}' is beyond {MAX_CIRCLE_PX:e} px"));
    }
    Ok(Circle::new(cx, cy, r))
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{s}' is not WxH (for example 2048x2048)");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(format!("{w}x{h} has a zero side"));
    }
    Ok((w, h))
}

/// A usage error found after parsing (options that do not go together): exit status 2, in
/// clap's words and format.
fn usage(msg: &str) -> anyhow::Error {
    use clap::CommandFactory;
    Cli::command().error(clap::error::ErrorKind::ArgumentConflict, msg).into()
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    static WARNINGS: defish::diag::WarningLines = defish::diag::WarningLines;
    if log::set_logger(&WARNINGS).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
    if let Err(e) = defish::interrupt::install() {
        say!("error: cannot watch for Ctrl-C: {e}");
        return ExitCode::FAILURE;
    }
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<clap::Error>() => e.downcast::<clap::Error>().expect("checked").exit(),
        Err(e) => {
            say!("error: {}", error_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes on one line.
fn error_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        // Some errors (the image crate's) repeat their source in their own message.
        let cause = cause.to_string();
        if !line.contains(&cause) {
            line.push_str(&format!(": {cause}"));
        }
    }
    line
}

struct Log {
    on: bool,
    start: Instant,
}

impl Log {
    fn say(&self, msg: impl FnOnce() -> String) {
        if self.on {
            say!("[{:7.1} ms] {}", self.start.elapsed().as_secs_f64() * 1e3, msg());
        }
    }
}

fn open_gpu(cli: &Cli, log: &Log) -> anyhow::Result<Remapper> {
    let pref = match cli.adapter {
        AdapterArg::Auto => AdapterPreference::Auto,
        AdapterArg::Cpu => AdapterPreference::Cpu,
    };
    let ctx = Context::new(pref)?;
    log.say(|| format!("adapter: {}", ctx.describe()));
    Ok(Remapper::new(&ctx)?)
}

fn run(cli: &Cli) -> anyhow::Result<()> {
    let log = Log { on: cli.verbose, start: Instant::now() };
    match &cli.command {
        Command::Correct(a) => correct(cli, a, &log),
        Command::Map(a) => map(cli, a, &log),
        Command::Detect(a) => detect(a, &log),
        Command::Stream(a) => stream(cli, a, &log),
        Command::Bench(a) => bench(cli, a, &log),
        Command::Synth(a) => synth(a, &log),
    }
}

fn correct(cli: &Cli, a: &CorrectArgs, log: &Log) -> anyhow::Result<()> {
    // Cheap checks first: the output's format, then the input's header against the device's
    // limit; decoding comes last.
    let folder = a.inputs.len() > 1 || a.output.is_dir();
    if !folder && a.same_circle {
        return Err(usage("--same-circle is for a batch: several inputs, or -o naming a folder"));
    }
    if folder && decode::is_stdin(&a.output) {
        return Err(usage("several inputs are written into a folder: -o FOLDER, not standard output"));
    }
    if folder && a.format.is_some() {
        return Err(usage("in a folder each output keeps its input's format; --format is for -o -"));
    }
    if a.inputs.len() > 1 && !a.output.is_dir() {
        return Err(usage(&format!("several inputs are written into a folder, and {} is not one (make it first)", a.output.display())));
    }
    let format = if folder { None } else { Some(output_format(&a.output, a.format)?) };
    let (lens, view, sampling, dual) = a.dual.with(&a.chain, &a.sampling, a.size)?;
    let remapper = open_gpu(cli, log)?;
    let job = Correction {
        dual,
        lens,
        view,
        sampling,
        circle: a.chain.circle,
        jpeg_quality: a.jpeg_quality,
        same_circle: a.same_circle.then(Default::default),
        log,
    };
    if !folder {
        let input = &a.inputs[0];
        let read = job.read(input, &a.output, format.expect("one output file has a format"))?;
        let done = job.render(&remapper, read)?;
        return job.write(done);
    }
    batch(&job, &remapper, &a.inputs, &a.output)
}

/// A dual-fisheye lens's default field of view (geometry.md §11).
const DUAL_FOV: f64 = 190.0;

/// The largest still output side: pictures larger than one texture are done in tiles, so the
/// limit is what defish reads.
const MAX_STILL_SIDE: u32 = Budget::CPU.max_side;

/// What every file of a `correct` command shares: the lens, view and sampler, and the limits.
struct Correction<'a> {
    /// With --dual: its options, and the circles when given.
    dual: Dual,
    lens: LensChoice,
    view: ViewChoice,
    sampling: defish::Sampling,
    circle: Option<Circle>,
    jpeg_quality: u8,
    /// With --same-circle: the circle found on the first picture that had one.
    same_circle: Option<std::sync::Mutex<Option<Circle>>>,
    log: &'a Log,
}

/// A picture read, with its mapping: the first stage of `correct`.
struct ReadPicture {
    img: image::DynamicImage,
    metadata: decode::Metadata,
    mapping: Mapping,
    output: PathBuf,
    format: image::ImageFormat,
}

/// A corrected picture, ready to be written.
struct Corrected {
    img: image::DynamicImage,
    encoding: still::Encoding,
    output: PathBuf,
    format: image::ImageFormat,
}

impl Correction<'_> {
    /// Reads `input` (header first, checked against the device and the output's format), decodes
    /// it and finds its mapping (detecting the circle where it is not given).
    fn read(&self, input: &std::path::Path, output: &std::path::Path, format: image::ImageFormat) -> anyhow::Result<ReadPicture> {
        let log = self.log;
        let encoded = decode::read(input, Budget::CPU)?;
        let (w, h) = (encoded.header.width, encoded.header.height);
        still::check_output(input, output, format, encoded.header.color)?;
        let pixel_bytes = u64::from(encoded.header.color.bytes_per_pixel());
        if let Some((choice, lenses)) = &self.dual {
            let mapping_for = |c: Option<(Circle, Circle)>| -> anyhow::Result<Mapping> {
                for circle in c.iter().flat_map(|c| [c.0, c.1]) {
                    check_circle(&circle, w, h)?;
                }
                let mapping = setup::dual_mapping((&self.lens, lenses.back(&self.lens)), &self.view, choice, c, w, h)?;
                check_size("output", mapping.view.width, mapping.view.height, MAX_STILL_SIDE)?;
                still::check_fits(output, format, mapping.view.width, mapping.view.height, pixel_bytes, ".png")?;
                Ok(mapping)
            };
            let given = match lenses {
                setup::DualLenses::Ideal(None) => None,
                setup::DualLenses::Ideal(Some(c)) => Some(mapping_for(Some(*c))?),
                setup::DualLenses::Calibrated(_) => Some(mapping_for(None)?),
            };
            let (img, metadata) = encoded.decode_with_metadata()?;
            log.say(|| format!("read {} ({w}x{h}, {:?})", encoded.name, img.color()));
            let mut mapping = match given {
                Some(m) => m,
                None => mapping_for(Some(find_circles(&img, &encoded.name, log)?))?,
            };
            if choice.align {
                let a = defish::align::estimate(&img, &mapping).map_err(|e| anyhow::anyhow!("cannot align {}: {e}", encoded.name))?;
                log.say(|| aligned(&a));
                mapping = defish::align::apply(&mapping, &a);
            }
            if choice.match_exposure {
                let e = defish::align::exposure(&img, &mapping, (0.0, 1.0)).map_err(|e| anyhow::anyhow!("cannot match the exposure of {}: {e}", encoded.name))?;
                log.say(|| matched(&e));
                mapping = defish::align::with_gains(&mapping, e.gains);
            }
            log.say(|| mapping.describe());
            return Ok(ReadPicture { img, metadata, mapping, output: output.to_owned(), format });
        }
        let mapping_for = |circle: Option<Circle>| -> anyhow::Result<Mapping> {
            if let Some(c) = &circle {
                check_circle(c, w, h)?;
            }
            let mapping = setup::mapping(&self.lens, &self.view, circle, w, h)?;
            check_size("output", mapping.view.width, mapping.view.height, MAX_STILL_SIDE)?;
            still::check_fits(output, format, mapping.view.width, mapping.view.height, pixel_bytes, ".png")?;
            Ok(mapping)
        };
        // With --circle or --calib everything is checked before the decode; detection needs the
        // pixels.
        let needs_circle = matches!(self.lens, LensChoice::Ideal { .. }) && self.circle.is_none();
        let given = if needs_circle { None } else { Some(mapping_for(self.circle)?) };
        let (img, metadata) = encoded.decode_with_metadata()?;
        log.say(|| format!("read {} ({w}x{h}, {:?})", encoded.name, img.color()));
        let mapping = match given {
            Some(m) => m,
            None => {
                let known = self.same_circle.as_ref().and_then(|c| *c.lock().expect("not poisoned"));
                let circle = match known {
                    Some(c) => c,
                    None => find_circle(&img, &encoded.name, log)?,
                };
                if let Some(same) = &self.same_circle {
                    *same.lock().expect("not poisoned") = Some(circle);
                }
                mapping_for(Some(circle))?
            }
        };
        log.say(|| mapping.describe());
        Ok(ReadPicture { img, metadata, mapping, output: output.to_owned(), format })
    }

    /// Corrects a picture read on the GPU.
    fn render(&self, remapper: &Remapper, p: ReadPicture) -> anyhow::Result<Corrected> {
        let out = still::correct(remapper, &p.img, &p.mapping, self.sampling)?;
        self.log.say(|| "corrected on the GPU".into());
        // Latlong outputs carry Photo Sphere XMP, so that panorama viewers open them as such.
        let v = &p.mapping.view;
        let xmp = (v.projection == defish::model::Projection::Latlong)
            .then(|| still::photo_sphere_xmp(v.width, v.height, v.hfov, v.vfov.unwrap_or(std::f64::consts::PI)));
        let encoding = still::Encoding { metadata: p.metadata, jpeg_quality: self.jpeg_quality, xmp };
        Ok(Corrected { img: out, encoding, output: p.output, format: p.format })
    }

    /// Writes a corrected picture (by way of a temporary file: all or nothing).
    fn write(&self, c: Corrected) -> anyhow::Result<()> {
        still::save_with(&c.img, &c.output, c.format, &c.encoding)?;
        self.log.say(|| format!("wrote {}", c.output.display()));
        Ok(())
    }
}

/// Corrects each of `inputs` into `folder`, reading, correcting and writing different files at
/// once; a file that fails gets its `error:` line and the others go on (exit status 1 at the
/// end). A progress bar on a terminal.
fn batch(job: &Correction, remapper: &Remapper, inputs: &[PathBuf], folder: &std::path::Path) -> anyhow::Result<()> {
    use std::io::IsTerminal;
    let jobs = defish::batch::jobs(inputs, folder);
    let bar = if std::io::stderr().is_terminal() && !job.log.on {
        let bar = indicatif::ProgressBar::new(inputs.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} files, {per_sec}, {eta} left")
                .expect("a valid template"),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut failed = 0usize;
    defish::batch::pipeline(
        &jobs,
        |j| {
            let j = j.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
            let format = still::output_format(&j.output)?;
            job.read(&j.input, &j.output, format)
        },
        |_, read| job.render(remapper, read),
        |_, done| job.write(done),
        |i, result| {
            bar.inc(1);
            if let Err(e) = result {
                failed += 1;
                // Most messages name their file already; the others get its name in front.
                let (name, line) = (inputs[i].display().to_string(), error_line(&e));
                let line = if line.contains(&name) { line } else { format!("{name}: {line}") };
                bar.suspend(|| say!("error: {line}"));
            }
        },
    );
    bar.finish_and_clear();
    if failed > 0 {
        // The failed files' lines are printed; this one last.
        anyhow::bail!("{failed} of {} inputs failed", inputs.len());
    }
    Ok(())
}

/// `defish map`: the source positions of the chain, computed on the GPU as `correct` computes
/// them, written as an STMap in bands of rows (memory: the map and one band).
fn map(cli: &Cli, a: &MapArgs, log: &Log) -> anyhow::Result<()> {
    let format = match a.output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("tif" | "tiff") => image::ImageFormat::Tiff,
        Some("exr") => image::ImageFormat::OpenExr,
        _ => return Err(usage(&format!("the map is written as .tif, .tiff or .exr, not {}", a.output.display()))),
    };
    let (lens, view, dual) = a.dual.chain(&a.chain, a.size)?;
    let (w, h) = a.source_size;
    let mapping = match &dual {
        None => {
            if matches!(lens, LensChoice::Ideal { .. }) && a.chain.circle.is_none() {
                return Err(usage("a map has no picture to detect the circle in: give --circle CX,CY,R (or --calib)"));
            }
            check_writable(&a.output)?;
            if let Some(c) = &a.chain.circle {
                check_circle(c, w, h)?;
            }
            setup::mapping(&lens, &view, a.chain.circle, w, h)?
        }
        Some((choice, lenses)) => {
            if choice.align || choice.match_exposure || choice.blend_deg.is_some_and(|b| b != 0.0) {
                return Err(usage(
                    "an STMap holds one source a pixel, made without a picture: its seam is hard, so --blend, --align and --match-exposure are for correct and stream (give map the rotation --align prints, as --back-rotation)",
                ));
            }
            // One source a pixel: the blend's middle, where the lenses' polar angles are equal.
            let choice = setup::DualChoice { blend_deg: Some(0.0), ..*choice };
            let circles = match lenses {
                setup::DualLenses::Ideal(None) => {
                    return Err(usage("a map has no picture to detect the circles in: give --circles CX,CY,R:CX,CY,R (or --calib twice)"))
                }
                setup::DualLenses::Ideal(c) => *c,
                setup::DualLenses::Calibrated(_) => None,
            };
            check_writable(&a.output)?;
            for circle in circles.iter().flat_map(|c| [c.0, c.1]) {
                check_circle(&circle, w, h)?;
            }
            setup::dual_mapping((&lens, lenses.back(&lens)), &view, &choice, circles, w, h)?
        }
    };
    check_size("map", mapping.view.width, mapping.view.height, MAX_STILL_SIDE)?;
    // Three 32-bit floats a pixel.
    still::check_fits(&a.output, format, mapping.view.width, mapping.view.height, 12, ".exr")?;
    let remapper = open_gpu(cli, log)?;
    log.say(|| mapping.describe());
    let (ow, oh) = (mapping.view.width, mapping.view.height);
    let mut stmap = image::Rgb32FImage::new(ow, oh);
    let spec = defish::gpu::PlaneSpec::full(defish::gpu::PlaneFormat::Rgba8, w, h, &mapping);
    let band = (4u32 << 20).div_ceil(ow.max(1)).clamp(1, oh);
    let (sw, sh) = (f64::from(w), f64::from(h));
    for first in (0..oh).step_by(band as usize) {
        let rows = band.min(oh - first);
        let window = defish::gpu::Window { src_origin: [0, 0], src_plane: [w, h], out_origin: [0, first] };
        let spec = defish::gpu::PlaneSpec { out_height: rows, window: Some(window), ..spec };
        let positions = remapper.source_positions(&mapping, &spec)?;
        let pixels = stmap.as_mut().chunks_exact_mut(3).skip(first as usize * ow as usize);
        for (px, p) in pixels.zip(positions) {
            if let Some([x, y]) = p {
                px.copy_from_slice(&[(f64::from(x) / sw) as f32, (1.0 - f64::from(y) / sh) as f32, 1.0]);
            }
        }
    }
    log.say(|| format!("computed {ow}x{oh} source positions on the GPU"));
    still::save_as(&stmap.into(), &a.output, format)?;
    log.say(|| format!("wrote {}", a.output.display()));
    Ok(())
}

/// The format an output is written in: `--format` for standard output (`-`), else the
/// extension's (and `--format`, if given, must agree with it).
fn output_format(path: &std::path::Path, given: Option<ImageFormatArg>) -> anyhow::Result<image::ImageFormat> {
    let given = given.map(ImageFormatArg::format);
    if decode::is_stdin(path) {
        return given.ok_or_else(|| usage("writing to standard output (-o -) needs --format png|jpg|tif"));
    }
    let format = still::output_format(path)?;
    if given.is_some_and(|g| g != format) {
        return Err(usage(&format!("--format does not match the extension of {}", path.display())));
    }
    Ok(format)
}

/// The largest canvas `synth` renders (on the CPU, in f64): lavapipe's texture limit.
const SYNTH_MAX_SIDE: u32 = 16384;

fn synth(a: &SynthArgs, log: &Log) -> anyhow::Result<()> {
    let (w, h) = a.canvas;
    if w.max(h) > SYNTH_MAX_SIDE {
        return Err(usage(&format!("--canvas {w}x{h} is beyond synth's {SYNTH_MAX_SIDE} px a side")));
    }
    let circle = a.circle.unwrap_or_else(|| {
        Circle::new(f64::from(w) / 2.0, f64::from(h) / 2.0, f64::from(w.min(h)) / 2.0)
    });
    let format = still::output_format(&a.output)?;
    if a.dual {
        let half = w / 2;
        let r = f64::from(half.min(h)) / 2.0;
        let front = Circle::new(f64::from(half) / 2.0, f64::from(h) / 2.0, r);
        let back = Circle::new(f64::from(half) + f64::from(w - half) / 2.0, f64::from(h) / 2.0, r);
        let [y, p, rr] = a.back_rotation.unwrap_or([0.0; 3]).map(f64::to_radians);
        let surround = glam::DVec3::splat(f64::from(a.surround) / 255.0);
        let mut img = defish::synth::render_dual(w, h, (&front, &back), a.fov, defish::model::rotation(y, p, rr), &defish::synth::scene, surround);
        if let Some(g) = a.back_exposure {
            defish::synth::expose(&mut img, half, g);
        }
        still::save_as(&img.into(), &a.output, format)?;
        log.say(|| format!("wrote {} ({w}x{h}, dual, circles {},{},{}:{},{},{}, fov {}°)", a.output.display(), front.cx, front.cy, r, back.cx, back.cy, r, a.fov));
        return Ok(());
    }
    let scene: &(dyn Fn(glam::DVec3) -> glam::DVec3 + Sync) =
        if a.dark_floor { &defish::synth::dark_floor_scene } else { &defish::synth::scene };
    let surround = glam::DVec3::splat(f64::from(a.surround) / 255.0);
    let mut img = defish::synth::render(w, h, &circle, a.fov, scene, surround);
    if a.vignette > 0.0 {
        defish::synth::vignette(&mut img, &circle, a.vignette);
    }
    if a.noise > 0.0 {
        defish::synth::add_noise(&mut img, a.noise / 255.0, 1);
    }
    still::save_as(&img.into(), &a.output, format)?;
    log.say(|| {
        format!(
            "wrote {} ({w}x{h}, circle {},{},{}, fov {}°)",
            a.output.display(),
            circle.cx,
            circle.cy,
            circle.radius,
            a.fov
        )
    });
    Ok(())
}

/// Detects the circle for a command that was not given one, saying what it found under `-v`.
fn find_circle(img: &image::DynamicImage, name: &str, log: &Log) -> anyhow::Result<Circle> {
    let t = Instant::now();
    let d = defish::detect::detect(img).map_err(|e| no_circle(name, e))?;
    log.say(|| {
        format!(
            "detected circle ({:.2}, {:.2}) r {:.2}, confidence {:.2}, in {:.1} ms",
            d.circle.cx,
            d.circle.cy,
            d.circle.radius,
            d.confidence,
            t.elapsed().as_secs_f64() * 1e3
        )
    });
    Ok(d.circle)
}

/// What `--match-exposure` found, for `-v`.
fn matched(e: &defish::align::Exposure) -> String {
    format!(
        "exposure matched on {} directions of the overlap: gains {} (mean luma difference {:.2} -> {:.2} levels)",
        e.samples,
        e.gains.describe(),
        e.difference_before,
        e.difference_after
    )
}

/// What `--align` found, for `-v`.
fn aligned(a: &defish::align::Alignment) -> String {
    let [y, p, r] = a.yaw_pitch_roll_deg;
    format!(
        "aligned on {} directions of the overlap: --back-rotation {y:.3},{p:.3},{r:.3} (luma difference {:.2} -> {:.2} levels rms)",
        a.samples, a.rms_before, a.rms_after
    )
}

/// Both circles' detections of dual-fisheye frame `name`, or an error naming the half that has
/// none.
fn detect_both(img: &image::DynamicImage, name: &str) -> anyhow::Result<(defish::detect::Detection, defish::detect::Detection)> {
    defish::detect::detect_dual(img).map_err(|(back, e)| {
        let half = if back { "the right half (back lens)" } else { "the left half (front lens)" };
        anyhow::anyhow!("no image circle found in {half} of {name}: {e}; pass both with --circles CX,CY,R:CX,CY,R")
    })
}

/// Detects both circles of a dual-fisheye frame, saying what it found under `-v`.
fn find_circles(img: &image::DynamicImage, name: &str, log: &Log) -> anyhow::Result<(Circle, Circle)> {
    let (f, b) = detect_both(img, name)?;
    for (which, d) in [("front", &f), ("back", &b)] {
        log.say(|| format!("detected {which} circle ({:.2}, {:.2}) r {:.2}, confidence {:.2}", d.circle.cx, d.circle.cy, d.circle.radius, d.confidence));
    }
    Ok((f.circle, b.circle))
}

fn no_circle(name: &str, e: defish::detect::NoCircle) -> anyhow::Error {
    anyhow::anyhow!("no image circle found in {name}: {e}; pass it with --circle CX,CY,R")
}

fn detect(a: &DetectArgs, log: &Log) -> anyhow::Result<()> {
    let overlay_format = a.overlay.as_deref().map(still::output_format).transpose()?;
    if let Some(path) = &a.overlay {
        still::check_not_input(&a.input, path)?;
    }
    let input = decode::read(&a.input, Budget::CPU)?;
    let img = input.decode()?;
    log.say(|| format!("read {} ({}x{})", input.name, img.width(), img.height()));
    if a.dual {
        return detect_dual(a, &img, &input.name, overlay_format, log);
    }
    let t = Instant::now();
    let d = defish::detect::detect(&img).map_err(|e| no_circle(&input.name, e))?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    log.say(|| format!("detected in {ms:.1} ms; seed from the tangents {:?}", d.seed));
    let c = d.circle;
    if a.json {
        let mut obj = detection_json(&d);
        obj["width"] = img.width().into();
        obj["height"] = img.height().into();
        print_out(&format!("{obj}\n"))?;
    } else {
        print_out(&format!(
            "centre ({:.2}, {:.2}) radius {:.2}; {:.0} % of the rim in the frame supports it (within {:.2} px rms), {:.0} % of the circle is in the frame\n{}{}use: --circle {:.2},{:.2},{:.2}\n",
            c.cx, c.cy, c.radius, d.confidence * 100.0, d.residual, d.rim_visible * 100.0, ellipse_line(&d), housing_line(&d), c.cx, c.cy, c.radius
        ))?;
    }
    if let (Some(path), Some(format)) = (&a.overlay, overlay_format) {
        let pic = defish::detect::overlay(&img, &d);
        still::save_as(&pic.into(), path, format)?;
        log.say(|| format!("wrote {}", path.display()));
    }
    Ok(())
}

/// A detection as `detect --json` prints it: the circle, how far to trust it (confidence, the
/// rim fit's rms residual in px, how much of the rim is in the frame) and, where the rim is
/// measurably elliptical, the ellipse.
fn detection_json(d: &defish::detect::Detection) -> serde_json::Value {
    let round = |v: f64| (v * 1000.0).round() / 1000.0;
    let mut obj = serde_json::json!({
        "cx": round(d.circle.cx),
        "cy": round(d.circle.cy),
        "radius": round(d.circle.radius),
        "confidence": round(d.confidence),
        "residual": round(d.residual),
        "rim_visible": round(d.rim_visible),
    });
    if let Some(e) = d.ellipse {
        obj["ellipse"] = serde_json::json!({
            "cx": round(e.cx),
            "cy": round(e.cy),
            "major": round(e.major),
            "minor": round(e.minor),
            "angle": round(e.angle_deg),
            "note": "the rim is elliptical (semi-axes in px, major axis in degrees from the x axis towards +y); --circle takes the circle (cx, cy, radius): their mean",
        });
    }
    if let Some(h) = d.housing {
        obj["housing"] = serde_json::json!({
            "cx": round(h.cx),
            "cy": round(h.cy),
            "radius": round(h.radius),
            "note": "a lit housing ring or a halo outside the picture's edge; the circle is the edge",
        });
    }
    obj
}

/// The text line for an elliptical rim (empty when it is round).
fn ellipse_line(d: &defish::detect::Detection) -> String {
    d.ellipse.map_or_else(String::new, |e| {
        format!(
            "the rim is {:.2} % elliptical: semi-axes {:.2} and {:.2}, the major at {:.1}° from the x axis; --circle takes the circle\n",
            (e.major / e.minor - 1.0) * 100.0,
            e.major,
            e.minor,
            e.angle_deg
        )
    })
}

/// The text line for a housing ring or halo seen outside the circle (empty where none is).
fn housing_line(d: &defish::detect::Detection) -> String {
    d.housing.map_or_else(String::new, |h| {
        format!("a lit housing ring or a halo reaches radius {:.2} outside the picture's edge; the circle is the edge\n", h.radius)
    })
}

/// `detect --dual`: both circles of a dual-fisheye frame.
fn detect_dual(a: &DetectArgs, img: &image::DynamicImage, name: &str, overlay_format: Option<image::ImageFormat>, log: &Log) -> anyhow::Result<()> {
    let (f, b) = detect_both(img, name)?;
    let circles = format!(
        "{:.2},{:.2},{:.2}:{:.2},{:.2},{:.2}",
        f.circle.cx, f.circle.cy, f.circle.radius, b.circle.cx, b.circle.cy, b.circle.radius
    );
    if a.json {
        let obj = serde_json::json!({ "front": detection_json(&f), "back": detection_json(&b), "width": img.width(), "height": img.height() });
        print_out(&format!("{obj}\n"))?;
    } else {
        let line = |which: &str, d: &defish::detect::Detection| {
            format!(
                "{which}: centre ({:.2}, {:.2}) radius {:.2}; {:.0} % of the rim in its half supports it\n",
                d.circle.cx,
                d.circle.cy,
                d.circle.radius,
                d.confidence * 100.0
            )
        };
        print_out(&format!("{}{}use: --dual --circles {circles}\n", line("front (left)", &f), line("back (right)", &b)))?;
    }
    if let (Some(path), Some(format)) = (&a.overlay, overlay_format) {
        let pic = defish::detect::overlay(&defish::detect::overlay(img, &f).into(), &b);
        still::save_as(&pic.into(), path, format)?;
        log.say(|| format!("wrote {}", path.display()));
    }
    Ok(())
}

fn stream(cli: &Cli, a: &StreamArgs, log: &Log) -> anyhow::Result<()> {
    use defish::stream::{self, Input, Options, RawFormat, StreamError};
    use std::io::IsTerminal;
    let input = match a.format {
        FormatArg::Y4m if a.size.is_some() || a.pix_fmt.is_some() => {
            return Err(usage("--size and --pix-fmt are for raw frames; a y4m stream's header gives the size and format (the output's size is --out-size)"));
        }
        FormatArg::Y4m => Input::Y4m,
        FormatArg::Raw => {
            let (Some((width, height)), Some(pix_fmt)) = (a.size, a.pix_fmt) else {
                use clap::CommandFactory;
                Cli::command()
                    .error(
                        clap::error::ErrorKind::MissingRequiredArgument,
                        "raw frames need --size WxH and --pix-fmt (or use --format y4m)",
                    )
                    .exit()
            };
            let format = match pix_fmt {
                PixFmtArg::Rgb24 => RawFormat::Rgb24,
                PixFmtArg::Rgba => RawFormat::Rgba,
                PixFmtArg::Gray => RawFormat::Gray,
                PixFmtArg::Gray16le => RawFormat::Gray16le,
                PixFmtArg::Rgb48le => RawFormat::Rgb48le,
                PixFmtArg::Yuv420p => RawFormat::Yuv420p,
                PixFmtArg::Yuv422p => RawFormat::Yuv422p,
                PixFmtArg::Yuv444p => RawFormat::Yuv444p,
                PixFmtArg::Yuva444p => RawFormat::Yuva444p,
                PixFmtArg::Nv12 => RawFormat::Nv12,
                PixFmtArg::Yuv420p10le => RawFormat::Yuv420p10le,
                PixFmtArg::Yuv422p10le => RawFormat::Yuv422p10le,
                PixFmtArg::Yuv444p10le => RawFormat::Yuv444p10le,
                PixFmtArg::P010le => RawFormat::P010le,
            };
            Input::Raw { width, height, format }
        }
    };
    let (lens, view, sampling, dual) = a.dual.with(&a.chain, &a.sampling, a.out_size)?;
    let view_path = a.view_path.as_deref().map(defish::view_path::ViewPath::load).transpose().map_err(anyhow::Error::msg)?;
    let opts = Options { lens, view, circle: a.chain.circle, interp: sampling, view_path, dual };
    let remapper = open_gpu(cli, log)?;
    let tty = std::io::stderr().is_terminal();
    let mut last = 0.0;
    let show = |frames: u64, secs: f64| defish::diag::stderr(format_args!("\r{frames} frames, {:.1} frames/s ", frames as f64 / secs.max(1e-9)));
    let result = stream::run(&remapper, input, &opts, std::io::stdin(), raw_stdout(), |frames, secs| {
        if tty && secs - last >= 0.25 {
            last = secs;
            show(frames, secs);
        }
    });
    match result {
        Ok(r) => {
            if tty && r.frames > 0 {
                show(r.frames, r.seconds);
                say!();
            }
            for note in &r.notes {
                log.say(|| format!("note: {note}"));
            }
            log.say(|| {
                // The chain names the circles; say where they were found, if they were.
                let circles = if opts.dual.is_some() { "circles" } else { "circle" };
                let found = r.detected.map_or(String::new(), |f| format!(" ({circles} detected on frame {})", f + 1));
                format!(
                    "{} frame{} {}x{} -> {}x{}{found}: {}, {:.2} s, {:.1} frames/s",
                    r.frames,
                    if r.frames == 1 { "" } else { "s" },
                    r.in_size.0,
                    r.in_size.1,
                    r.out_size.0,
                    r.out_size.1,
                    r.chain.as_deref().unwrap_or("no lens (no frames)"),
                    r.seconds,
                    r.frames as f64 / r.seconds.max(1e-9)
                )
            });
            Ok(())
        }
        // The reader of our output went away (`| head`): stop quietly, as other filters do.
        Err(StreamError::Closed) => Ok(()),
        Err(e) => {
            if tty {
                say!();
            }
            Err(e.into())
        }
    }
}

/// Standard output as a plain file where the platform allows: `Stdout` is line buffered, and
/// looking for the last newline in every frame written through it is a pass over the frame.
fn raw_stdout() -> Box<dyn std::io::Write + Send> {
    #[cfg(unix)]
    {
        use std::os::fd::AsFd;
        if let Ok(fd) = std::io::stdout().as_fd().try_clone_to_owned() {
            return Box::new(std::fs::File::from(fd));
        }
    }
    Box::new(std::io::stdout())
}

fn bench(cli: &Cli, a: &BenchArgs, log: &Log) -> anyhow::Result<()> {
    use defish::bench;
    // Where the results go is checked before the work, not after it.
    for path in a.json.iter().chain(&a.plot) {
        check_writable(path)?;
    }
    let remapper = open_gpu(cli, log)?;
    let max = remapper.context().max_side();
    if let Some(&bad) = a.sizes.iter().find(|&&s| s > max) {
        return Err(Error::TooLarge { what: "a benchmark frame", width: bad, height: bad, max }.into());
    }
    let adapter = remapper.context().describe();
    if a.compare && !bench::has_ffmpeg() {
        say!("note: ffmpeg is not on PATH; measuring defish alone");
    }
    let settings = bench::Settings { sizes: a.sizes.clone(), compare: a.compare };
    let cases = bench::run(&remapper, &settings, |c| {
        log.say(|| format!("{} {}x{}: {:.1} ms", c.name, c.width, c.height, c.ms[0]));
    })?;
    print_out(&bench::table(&adapter, &cases))?;
    if let Some(path) = &a.json {
        let list: Vec<serde_json::Value> = cases.iter().map(|c| c.to_json(&adapter)).collect();
        let text = serde_json::to_string_pretty(&list)? + "\n";
        write_text(path, &text)?;
    }
    if let Some(path) = &a.plot {
        let svg = bench::plot(&adapter, &cases).map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))?;
        write_text(path, &svg)?;
    }
    Ok(())
}

/// Fails unless a file can be written at `path`: its folder exists and it is not a folder.
fn check_writable(path: &std::path::Path) -> anyhow::Result<()> {
    if path.is_dir() {
        anyhow::bail!("cannot write {}: it is a folder", path.display());
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    if !parent.is_dir() {
        anyhow::bail!("cannot write {}: folder {} does not exist", path.display(), parent.display());
    }
    Ok(())
}

/// Writes a text file by way of a temporary name beside it, so that a failure leaves nothing.
fn write_text(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    still::write_atomic(path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|source| Error::Io { what: "cannot write", path: path.to_owned(), source })
    })?;
    Ok(())
}

/// Writes `text` to stdout; a reader that went away (`| head`) is not an error.
fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(anyhow::anyhow!("cannot write to stdout: {e}")),
        _ => Ok(()),
    }
}
