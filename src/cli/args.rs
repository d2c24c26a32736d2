//! The command line's arguments: every command's options, parsed and range-checked by clap.

use super::*;

/// Fisheye correction on the GPU (Vulkan, or lavapipe without a GPU): any lens, ideal or
/// calibrated, to a latitude-longitude, perspective, cylindrical, stereographic or fisheye view.
#[derive(Parser)]
#[command(version, about, propagate_version = true)]
pub(crate) struct Cli {
    /// Print what is being done (adapter, circle, sizes, timings) on stderr.
    #[arg(short, long, global = true)]
    pub(crate) verbose: bool,
    /// Which GPU adapter to use: the best one (auto) or a software one (cpu).
    #[arg(long, global = true, value_enum, default_value_t = AdapterPreference::Auto)]
    pub(crate) adapter: AdapterPreference,
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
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
    /// Correct a video clip in one command: ffmpeg decodes, defish corrects, ffmpeg encodes, the
    /// sound and subtitles copied.
    Video(VideoArgs),
    /// Measure correction speed on generated frames (and ffmpeg's v360 with --compare).
    Bench(BenchArgs),
    /// Render a synthetic fisheye picture of a procedural scene with a known circle (demo and
    /// test input).
    Synth(SynthArgs),
    /// Lens profiles: `defish lens search WORD...` lists the cameras whose profile matches.
    #[command(subcommand)]
    Lens(LensCommand),
}

#[derive(Subcommand)]
pub(crate) enum LensCommand {
    /// List the lens profiles whose brand, model, lens, setting, note, digital lens or ID hold
    /// every word (case-insensitively), one a line: the ID --lens-profile takes, the camera and
    /// lens, the calibrated size, the frame rate, the source file, and a setting's digital lens
    /// (GoPro SuperView, HyperView) and stabilisation crop where it has them.
    #[command(after_help = "Example:\n  defish lens search hero 11 linear\n  defish lens search hero10 superview 1920x1080\n  defish correct clip-frame.png -o out.png --lens-profile ID --projection perspective --hfov 100")]
    Search(LensSearchArgs),
}

#[derive(clap::Args)]
pub(crate) struct LensSearchArgs {
    /// The words to match (after `--` for one that begins with '-', as some IDs do).
    #[arg(required = true)]
    pub(crate) words: Vec<String>,
    /// Print one JSON array of the profiles instead.
    #[arg(long)]
    pub(crate) json: bool,
    /// A checkout of Gyroflow's lens_profiles folder to search instead of the shipped profiles.
    #[arg(long, value_name = "DIR")]
    pub(crate) lens_db: Option<PathBuf>,
}

#[derive(clap::Args)]
#[command(after_help = "The map's channels (geometry.md §12): red x / W_src, green 1 - y / H_src (the STMap convention, \
origin bottom-left, (x, y) the source position with pixel centres at +0.5), blue 1 where the output \
pixel has a source and 0 where it gets the fill.\n\nExample:\n  \
defish map -o stmap.exr --source-size 4000x3000 --circle 2000,1500,1480 --projection perspective --hfov 100")]
pub(crate) struct MapArgs {
    /// Where to write the map: .tif/.tiff (32-bit float RGB) or .exr.
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// The size of the fisheye pictures the map is for.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) source_size: (u32, u32),
    /// Output size; default as for `correct --size`.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) size: Option<(u32, u32)>,
    #[command(flatten)]
    pub(crate) chain: ChainArgs,
    #[command(flatten)]
    pub(crate) dual: DualArgs,
}

#[derive(clap::Args)]
pub(crate) struct DetectArgs {
    /// The fisheye image (PNG, JPEG or TIFF); `-` reads standard input.
    pub(crate) input: PathBuf,
    /// Print one JSON object: cx, cy, radius, confidence, residual, rim_visible, width, height,
    /// and housing (a lit ring or halo outside the picture) or ellipse where seen.
    #[arg(long)]
    pub(crate) json: bool,
    /// Also write a picture of what was found: the circle and its centre (green), a housing
    /// ring's outer edge (dashed orange), the rim points used (cyan) and rejected (red).
    #[arg(long, value_name = "OUT.png")]
    pub(crate) overlay: Option<PathBuf>,
    /// A dual-fisheye frame: find the circle in each half (front lens left, back lens right)
    /// and print both, as --circles takes them.
    #[arg(long)]
    pub(crate) dual: bool,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
  ffmpeg -i in.mp4 -f rawvideo -pix_fmt rgb24 - | defish stream --size 1920x1920 --pix-fmt rgb24 \\\n    \
  | ffmpeg -f rawvideo -pix_fmt rgb24 -s 1920x1920 -i - out.mp4\n  \
  ffmpeg -i in.mp4 -f yuv4mpegpipe - | defish stream --format y4m | ffmpeg -f yuv4mpegpipe -i - out.mp4")]
pub(crate) struct StreamArgs {
    /// The input container: raw frames (give --size and --pix-fmt) or YUV4MPEG2 (its header
    /// gives the size and format; interlaced frames, It or Ib, are corrected field by field).
    #[arg(long, value_enum, default_value_t = FormatArg::Raw)]
    pub(crate) format: FormatArg,
    /// Raw input frame size (the output's is --out-size).
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) size: Option<(u32, u32)>,
    /// Raw pixel format, as ffmpeg names it.
    #[arg(long, value_enum)]
    pub(crate) pix_fmt: Option<defish::stream::RawFormat>,
    /// Output frame size; default as for `correct --size`.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) out_size: Option<(u32, u32)>,
    /// A virtual camera: a CSV of key frames `frame,yaw,pitch,roll,hfov` (frames from 0),
    /// interpolated linearly between them and held before the first and after the last.
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) view_path: Option<PathBuf>,
    /// With --dual or --stereo: the pair's second lens's frames (the right half's), a file or
    /// a named pipe of the same size and format as standard input's, read in step: each two
    /// frames are corrected as one frame of both side by side (--circles gives each stream's
    /// own circle).
    #[arg(long, value_name = "PATH")]
    pub(crate) second_input: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) chain: ChainArgs,
    #[command(flatten)]
    pub(crate) sampling: SamplingArgs,
    #[command(flatten)]
    pub(crate) dual: DualArgs,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
  defish video clip.mp4 -o latlong.mp4 --fov 190\n  \
  defish video GH010123.MP4 GH020123.MP4 -o straight.mp4 --lens-profile ID --projection perspective\n  \
  defish video dual.mp4 -o sphere.mp4 --dual --align\n  \
  defish video clips/*.mp4 -o corrected/ --shard $JOB_COMPLETION_INDEX/8")]
pub(crate) struct VideoArgs {
    /// The clips, joined in order (a camera's chapters); one size and frame rate. With -o
    /// naming a folder, each its own clip there.
    #[arg(required = true, num_args = 1.., value_name = "INPUT")]
    pub(crate) inputs: Vec<PathBuf>,
    /// The output clip; its extension names the container (.mp4, .mov, .mkv). A folder: each
    /// input is corrected into it under its own name.
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// With -o naming a folder: do only shard I of N of the inputs (every N-th of the list
    /// sorted by path, from the I-th, I from 0), so that N machines share a batch
    /// (a Kubernetes Indexed Job's JOB_COMPLETION_INDEX, an AWS Batch array job's
    /// AWS_BATCH_JOB_ARRAY_INDEX).
    #[arg(long, value_parser = parse_shard, value_name = "I/N")]
    pub(crate) shard: Option<(usize, usize)>,
    /// Output frame size; default as for `correct --size`.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) size: Option<(u32, u32)>,
    /// The ffmpeg video encoder (default libx264 for 8-bit sources, libx265 for deeper ones).
    #[arg(long, value_name = "NAME")]
    pub(crate) encoder: Option<String>,
    /// The encoder's constant rate factor (lower is better and larger).
    #[arg(long, default_value_t = 18, value_parser = clap::value_parser!(u8).range(0..=51))]
    pub(crate) crf: u8,
    /// With --dual or --stereo: the two video tracks of the one input that hold the two lenses
    /// (front and back, or left and right; as Insta360's X-series records them), side by side
    /// as one frame; --circles gives each track's own circle. (With --dual or --stereo and two
    /// inputs, they are the two lenses' files.)
    #[arg(long, value_parser = parse_tracks, value_name = "A,B")]
    pub(crate) tracks: Option<[u32; 2]>,
    /// More encoder options, as ffmpeg takes them (`--encoder-args "-preset slow"`).
    #[arg(long, value_name = "ARGS", allow_hyphen_values = true)]
    pub(crate) encoder_args: Option<String>,
    #[command(flatten)]
    pub(crate) chain: ChainArgs,
    #[command(flatten)]
    pub(crate) sampling: SamplingArgs,
    #[command(flatten)]
    pub(crate) dual: DualArgs,
}

/// The lens and the view: the options `correct`, `map` and `stream` share (geometry.md §7-§9).
#[derive(clap::Args, Clone)]
pub(crate) struct ChainArgs {
    /// The model of an ideal lens.
    #[arg(long, value_enum, default_value_t = defish::model::Ideal::Equidistant, help_heading = "Lens")]
    pub(crate) lens: defish::model::Ideal,
    /// Lens field of view in degrees, in (0, 360] (orthographic (0, 180], stereographic
    /// (0, 360)); default 180. With --calib: a further limit on what is sampled.
    #[arg(long, value_parser = parse_fov, allow_negative_numbers = true, help_heading = "Lens")]
    pub(crate) fov: Option<f64>,
    /// The image circle as CX,CY,R in pixels (origin at the top-left corner); without it, it
    /// is detected (on a stream's first frame with a picture, and kept).
    #[arg(long, value_parser = parse_circle, value_name = "CX,CY,R", allow_hyphen_values = true, help_heading = "Lens")]
    pub(crate) circle: Option<Circle>,
    /// A calibration file instead of --lens and --circle: OpenCV fisheye YAML or XML, kalibr
    /// camchain YAML (pinhole-equidistant, ds, eucm or omni), OCamCalib calib_results.txt (or its numbers
    /// in YAML). With --dual, twice: the front lens's, then the back lens's, each calibrated on
    /// its half of the frame (or once: a kalibr camchain with --camera twice).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["lens", "circle"], help_heading = "Lens")]
    pub(crate) calib: Vec<PathBuf>,
    /// The camera of a kalibr camchain (default cam0); with --dual, twice: front, then back.
    #[arg(long, value_name = "NAME", requires = "calib", help_heading = "Lens")]
    pub(crate) camera: Vec<String>,
    /// A lens profile instead of --lens and --circle, by the ID `defish lens search` prints: a
    /// camera of Gyroflow's database (action cameras, drones, phones, cinema cameras; GoPro's
    /// SuperView and HyperView modes and stabilisation crops are profiles of their own; a
    /// picture of another size than the profile's, at its aspect ratio, scales it) or a lens of
    /// lensfun's (photo lenses; with --focal and --crop-factor). `auto` (correct): the one the
    /// picture's EXIF names (Make, Model, LensModel, FocalLength; a fixed-lens camera's own lens
    /// where it names none).
    #[arg(long, value_name = "ID", conflicts_with_all = ["lens", "circle", "calib", "dual"], allow_hyphen_values = true, help_heading = "Lens")]
    pub(crate) lens_profile: Option<String>,
    /// With --lens-profile: a checkout of Gyroflow's lens_profiles folder to read instead of the
    /// profiles defish ships.
    #[arg(long, value_name = "DIR", requires = "lens_profile", help_heading = "Lens")]
    pub(crate) lens_db: Option<PathBuf>,
    /// With a lensfun lens: the focal length the picture was taken at, mm (default: the
    /// EXIF's with auto, a prime's own); a zoom's calibrations are interpolated as lensfun does.
    #[arg(long, value_name = "MM", value_parser = parse_positive, requires = "lens_profile", help_heading = "Lens")]
    pub(crate) focal: Option<f64>,
    /// With a lensfun lens: the camera's crop factor (default: its camera's in lensfun with
    /// auto, else the sensor the lens was calibrated on).
    #[arg(long, value_name = "F", value_parser = parse_positive, requires = "lens_profile", help_heading = "Lens")]
    pub(crate) crop_factor: Option<f64>,
    /// The output projection.
    #[arg(long, value_enum, default_value_t = defish::model::Projection::Latlong, help_heading = "View")]
    pub(crate) projection: defish::model::Projection,
    /// How a cubemap's six faces are laid out (ffmpeg v360's c3x2, c6x1, c1x6; faces in the
    /// order right, left, up, down, front, back; 3x2-sv3d: Spherical Video V2's 3x2).
    #[arg(long, value_enum, value_name = "3x2|6x1|1x6|3x2-sv3d", help_heading = "View")]
    pub(crate) cube_layout: Option<CubeLayout>,
    /// Horizontal field of view of the output in degrees; default: the lens's (latlong,
    /// cylindrical), 90 (perspective), 180 (stereographic, fisheye).
    #[arg(long, value_parser = parse_angle, allow_negative_numbers = true, help_heading = "View")]
    pub(crate) hfov: Option<f64>,
    /// Vertical field of view in degrees (latlong: default 180; cylindrical).
    #[arg(long, value_parser = parse_angle, allow_negative_numbers = true, help_heading = "View")]
    pub(crate) vfov: Option<f64>,
    /// A perspective view (without --hfov) fitted to the picture instead of keeping the lens's
    /// focal length: `valid`, the largest view holding only pictured pixels (no fill); `all`, the
    /// smallest holding the whole picture (OpenCV's balance 0 and 1). The output's size is the
    /// picture's unless --size gives it.
    #[arg(long, value_enum, value_name = "valid|all", conflicts_with = "hfov", help_heading = "View")]
    pub(crate) fit: Option<defish::setup::Fit>,
    /// Turn the view right by this many degrees.
    #[arg(long, value_parser = parse_angle, default_value_t = 0.0, allow_negative_numbers = true, help_heading = "View")]
    pub(crate) yaw: f64,
    /// Turn the view up by this many degrees.
    #[arg(long, value_parser = parse_angle, default_value_t = 0.0, allow_negative_numbers = true, help_heading = "View")]
    pub(crate) pitch: f64,
    /// Turn the view counter-clockwise by this many degrees.
    #[arg(long, value_parser = parse_angle, default_value_t = 0.0, allow_negative_numbers = true, help_heading = "View")]
    pub(crate) roll: f64,
}

/// How the fisheye picture is sampled (geometry.md §10): the options `correct` and `stream` share
/// besides the chain.
#[derive(clap::Args)]
pub(crate) struct SamplingArgs {
    /// How the fisheye picture is sampled.
    #[arg(long, value_enum, default_value_t = Interp::Bilinear)]
    pub(crate) interp: Interp,
    /// Where the output shrinks the source, average the kernel over each output pixel's
    /// footprint (the chain's Jacobian there), so that detail finer than the output does not
    /// alias; not with --interp nearest.
    #[arg(long)]
    pub(crate) antialias: bool,
}

impl SamplingArgs {
    /// The sampler, checked: antialiasing spreads a kernel, which nearest is not.
    pub(crate) fn sampling(&self) -> anyhow::Result<defish::Sampling> {
        if self.antialias && matches!(self.interp, Interp::Nearest) {
            return Err(usage("--antialias spreads a kernel over the footprint; use it with bilinear, bicubic or lanczos3, not nearest"));
        }
        Ok(defish::Sampling { interp: self.interp, antialias: self.antialias })
    }
}

impl ChainArgs {
    /// The lens and view choices, range-checked (usage errors) and with the calibration file
    /// read (its errors are not usage errors).
    pub(crate) fn choices(&self, size: Option<(u32, u32)>) -> anyhow::Result<(LensChoice, ViewChoice)> {
        if self.calib.len() > 1 || self.camera.len() > 1 {
            return Err(usage("--calib and --camera are given once for one lens (twice with --dual: the front lens, then the back one)"));
        }
        let view = self.view_choice(size)?;
        Ok((self.lens_choice(180.0)?, view))
    }

    /// A dual frame's calibrated lenses (geometry.md §11): `--calib FRONT --calib BACK` (with no
    /// --camera or two), or one kalibr camchain with `--camera FRONT --camera BACK`; `None`
    /// for ideal lenses. --fov (default 190) limits each.
    pub(crate) fn dual_calibrations(&self) -> anyhow::Result<Option<(LensChoice, LensChoice)>> {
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
    pub(crate) fn view_choice(&self, size: Option<(u32, u32)>) -> anyhow::Result<ViewChoice> {
        use defish::model::Projection;
        let projection = match (self.projection, self.cube_layout) {
            (p, None) => p,
            (Projection::Cubemap, Some(CubeLayout::C3x2)) => Projection::Cubemap,
            (Projection::Cubemap, Some(CubeLayout::C6x1)) => Projection::Cubemap6x1,
            (Projection::Cubemap, Some(CubeLayout::C1x6)) => Projection::Cubemap1x6,
            (Projection::Cubemap, Some(CubeLayout::Sv3d)) => Projection::CubemapSv3d,
            (p, Some(_)) => return Err(usage(&format!("--cube-layout is for --projection cubemap, not {}", p.name()))),
        };
        let view = ViewChoice {
            projection,
            hfov_deg: self.hfov,
            vfov_deg: self.vfov,
            yaw_pitch_roll: [self.yaw, self.pitch, self.roll],
            size,
            fit: self.fit,
        };
        view.check().map_err(|e| usage(&e.to_string()))?;
        Ok(view)
    }

    /// The lens: ideal (range-checked, `default_fov` without --fov: 190 for --dual) or the
    /// first --calib.
    pub(crate) fn lens_choice(&self, default_fov: f64) -> anyhow::Result<LensChoice> {
        if let Some(id) = &self.lens_profile {
            if id == "auto" {
                return Err(usage("--lens-profile auto reads the camera and lens from a still's EXIF: it is for `defish correct`; name the profile here (`defish lens search`)"));
            }
            return Ok(LensChoice::Calibrated { calib: self.profile(id, None)?, fov_deg: self.fov });
        }
        Ok(match self.calib.first() {
            None => {
                let kind = self.lens;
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
pub(crate) struct DualArgs {
    /// The frame holds two lenses side by side, back to back (a 360° camera): the left half
    /// looks forward, the right half back. --fov defaults to 190, the output to the whole
    /// sphere (latlong 360x180°).
    #[arg(long, conflicts_with = "circle", help_heading = "Dual fisheye")]
    pub(crate) dual: bool,
    /// A VR180 frame: two lenses side by side looking the same way, the left eye's on the left
    /// (or two files, left then right), out to the two eyes' 180° x 180° latlongs side by side.
    /// --calib once takes OpenCV's fisheye stereoCalibrate file (K1 D1 K2 D2 R T) or a kalibr
    /// camchain (cam0 left, cam1 right with T_cn_cnm1), whose R turns the right eye to look
    /// the same way as the left; --circles (or detection) gives ideal lenses' circles (--fov,
    /// default 180).
    #[arg(long, conflicts_with_all = ["circle", "dual"], help_heading = "Dual fisheye")]
    pub(crate) stereo: bool,
    /// With --stereo: the frame holds the right eye's picture on the left (Canon's dual fisheye).
    #[arg(long, requires = "stereo", help_heading = "Dual fisheye")]
    pub(crate) swap_eyes: bool,
    /// The two image circles, front (left) then back (right), in frame coordinates (with two
    /// files, each in its own file's); or a fusion2sphere parameter file (CENTER and RADIUS of
    /// each lens's own picture, for a pair of files). Without it (and without --calib), each is
    /// detected in its half.
    #[arg(long, value_parser = parse_circles, value_name = "CX,CY,R:CX,CY,R|FILE", conflicts_with = "calib", allow_hyphen_values = true, help_heading = "Dual fisheye")]
    pub(crate) circles: Option<(Circle, Circle)>,
    /// How the back lens is turned from exactly back to back: yaw, pitch, roll in degrees (as
    /// --yaw, --pitch, --roll).
    #[arg(long, value_parser = parse_rotation, value_name = "YAW,PITCH,ROLL", requires = "dual", allow_hyphen_values = true, help_heading = "Dual fisheye")]
    pub(crate) back_rotation: Option<[f64; 3]>,
    /// The width of the seam's blend in degrees, at most the overlap (--fov minus 180); 0 is a
    /// hard seam. Default: the whole overlap.
    #[arg(long, value_parser = parse_angle, value_name = "DEG", requires = "dual", allow_negative_numbers = true, help_heading = "Dual fisheye")]
    pub(crate) blend: Option<f64>,
    /// How each lens's picture lies turned in the frame: FRONT,BACK in degrees
    /// counter-clockwise, multiples of 90 (a camera that writes each circle turned a quarter
    /// turn, the scene's up sideways); the output comes out upright. Without it --align tries
    /// each turn of the back lens's picture and keeps the one whose overlap agrees, and turns
    /// the pair a quarter where the scene lies layered (sky, horizon, ground) across the
    /// frame's up (a note says so; -v prints the turns).
    #[arg(long, value_parser = parse_turns, value_name = "FRONT,BACK", requires = "dual", allow_hyphen_values = true, help_heading = "Dual fisheye")]
    pub(crate) dual_turns: Option<[f64; 2]>,
    /// A camera's layout of the two pictures in its frame, as --dual-turns: side-by-side
    /// (both upright, as the Insta360 Air writes them), theta-s (Ricoh Theta S raw dual-fisheye
    /// video: the front picture turned a quarter counter-clockwise, the back one a quarter
    /// clockwise, 90,-90).
    #[arg(long, value_enum, value_name = "NAME", requires = "dual", conflicts_with = "dual_turns", help_heading = "Dual fisheye")]
    pub(crate) dual_layout: Option<DualLayout>,
    /// Estimate the back lens's rotation by making the two lenses agree in the overlap
    /// (starting from --back-rotation; a stream's first frame with a picture, kept); -v prints it for reuse
    /// as --back-rotation.
    #[arg(long, requires = "dual", help_heading = "Dual fisheye")]
    pub(crate) align: bool,
    /// Match the two lenses' exposure: a gain a lens and colour channel that makes their mean
    /// levels agree in the overlap (after --align; a stream's first frame with a picture, kept); -v prints
    /// the gains.
    #[arg(long, requires = "dual", help_heading = "Dual fisheye")]
    pub(crate) match_exposure: bool,
}

/// The dual options of a command, when --dual is given: their choice and how the lenses are
/// given (the command's lens is the front one).
pub(crate) type Dual = Option<(setup::DualChoice, setup::DualLenses)>;

impl DualArgs {
    /// The lens, view and sampler of `chain` and `sampling` (output `size`) with these dual
    /// options, checked: with --dual, --fov defaults to 190.
    pub(crate) fn with(&self, chain: &ChainArgs, sampling: &SamplingArgs, size: Option<(u32, u32)>) -> anyhow::Result<(LensChoice, ViewChoice, defish::Sampling, Dual)> {
        let sampling = sampling.sampling()?;
        let (lens, view, dual) = self.chain(chain, size)?;
        Ok((lens, view, sampling, dual))
    }

    /// [`DualArgs::with`] without the sampler.
    pub(crate) fn chain(&self, chain: &ChainArgs, size: Option<(u32, u32)>) -> anyhow::Result<(LensChoice, ViewChoice, Dual)> {
        if self.stereo {
            return self.stereo_chain(chain, size).map(|(lens, view, dual)| (lens, view, Some(dual)));
        }
        if !self.dual {
            if self.circles.is_some() && !self.stereo {
                return Err(usage("--circles gives a pair's two circles: with --dual or --stereo (one lens takes --circle)"));
            }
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
            turns_deg: self.dual_turns.or(self.dual_layout.map(DualLayout::turns)),
            stereo: None,
        };
        Ok((lens, view, Some((choice, lenses))))
    }

    /// `--stereo`'s lenses (the frame's left half's first: the left eye's, or with --swap-eyes
    /// the right eye's) and view: a stereo calibration's two cameras, or ideal lenses (--fov,
    /// default 180) with --circles or detected.
    fn stereo_chain(&self, chain: &ChainArgs, size: Option<(u32, u32)>) -> anyhow::Result<(LensChoice, ViewChoice, (setup::DualChoice, setup::DualLenses))> {
        let view = chain.view_choice(size)?;
        if view.projection != defish::model::Projection::Latlong || view.hfov_deg.is_some() || view.vfov_deg.is_some() {
            return Err(usage("--stereo writes each eye as a 180° x 180° latlong (VR180): no --projection, --hfov or --vfov"));
        }
        if let Some((w, h)) = size.filter(|(w, _)| w % 2 != 0) {
            return Err(usage(&format!("--size {w}x{h}: a VR180 frame is two eyes side by side, so its width is even")));
        }
        if chain.lens_profile.is_some() {
            return Err(usage("--stereo takes its lenses from --calib (a stereo calibration) or --circles"));
        }
        // The back-to-back pair's options have nothing to act on in a stereo pair.
        let back_to_back = [
            ("--align", self.align),
            ("--match-exposure", self.match_exposure),
            ("--dual-turns", self.dual_turns.is_some()),
            ("--dual-layout", self.dual_layout.is_some()),
            ("--back-rotation", self.back_rotation.is_some()),
            ("--blend", self.blend.is_some()),
        ];
        if let Some((name, _)) = back_to_back.iter().find(|(_, given)| *given) {
            return Err(usage(&format!("{name} is for a back-to-back pair (--dual); --stereo's two eyes look the same way, and the right one is turned to the left by the stereo calibration's R (--calib)")));
        }
        let (lens, lenses, turn) = match &chain.calib[..] {
            [] => {
                let lens = LensChoice::Ideal { kind: chain.lens, fov_deg: chain.fov.unwrap_or(180.0) };
                lens.check().map_err(|e| usage(&e.to_string()))?;
                (lens, setup::DualLenses::Ideal(self.circles), glam::DMat3::IDENTITY)
            }
            [path] => {
                // K1 is the left camera's, whichever side of the frame its picture is on.
                let s = defish::calib::load_stereo(path)?;
                let (left, right) = (LensChoice::Calibrated { calib: s.left, fov_deg: chain.fov }, LensChoice::Calibrated { calib: s.right, fov_deg: chain.fov });
                let (first, second) = if self.swap_eyes { (right, left) } else { (left, right) };
                (first, setup::DualLenses::Calibrated(second), s.rotation)
            }
            _ => return Err(usage("--stereo takes one --calib: the pair's stereo calibration (K1 D1 K2 D2 R T)")),
        };
        let choice = setup::DualChoice { stereo: Some(setup::Stereo { turn, swapped: self.swap_eyes }), ..Default::default() };
        Ok((lens, view, (choice, lenses)))
    }
}

pub(crate) fn parse_circles(s: &str) -> Result<(Circle, Circle), String> {
    if std::path::Path::new(s).is_file() {
        return fusion2sphere_circles(std::path::Path::new(s));
    }
    let (a, b) = s.split_once(':').ok_or_else(|| format!("'{s}' is not CX,CY,R:CX,CY,R (front, then back), nor a file"))?;
    Ok((parse_circle(a)?, parse_circle(b)?))
}

/// The two circles of a fusion2sphere parameter file (`CENTER: X Y` and `RADIUS: R` for the
/// front lens's picture, then the back one's, each in its own picture's pixels).
fn fusion2sphere_circles(path: &std::path::Path) -> Result<(Circle, Circle), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let (mut centres, mut radii) = (Vec::new(), Vec::new());
    for line in text.lines().map(str::trim) {
        let nums = |rest: &str| rest.split_whitespace().map(str::parse::<f64>).collect::<Result<Vec<_>, _>>();
        let bad = || format!("{}: '{line}' is not a number", path.display());
        if let Some(rest) = line.strip_prefix("CENTER:") {
            match nums(rest).map_err(|_| bad())?[..] {
                [x, y] => centres.push((x, y)),
                _ => return Err(format!("{}: CENTER takes two numbers, X Y: '{line}'", path.display())),
            }
        } else if let Some(rest) = line.strip_prefix("RADIUS:") {
            match nums(rest).map_err(|_| bad())?[..] {
                [r] => radii.push(r),
                _ => return Err(format!("{}: RADIUS takes one number: '{line}'", path.display())),
            }
        }
    }
    match (&centres[..], &radii[..]) {
        ([f, b], [rf, rb]) => Ok((Circle::new(f.0, f.1, *rf), Circle::new(b.0, b.1, *rb))),
        _ => Err(format!("{} is not a fusion2sphere parameter file: it needs CENTER and RADIUS for each of the two lenses (found {} and {})", path.display(), centres.len(), radii.len())),
    }
}

pub(crate) fn parse_exposure(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(|t| t.trim().parse::<f64>().map_err(|_| format!("'{t}' is not a number"))).collect::<Result<_, _>>()?;
    match v[..] {
        [r, g, b] if [r, g, b].iter().all(|f| (0.0..=4.0).contains(f)) => Ok([r, g, b]),
        [_, _, _] => Err("the back exposure's factors are between 0 and 4".into()),
        _ => Err(format!("'{s}' is not R,G,B (three factors)")),
    }
}

pub(crate) fn parse_turns(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s.split(',').map(parse_angle).collect::<Result<_, _>>()?;
    let [f, b] = v[..] else { return Err(format!("'{s}' is not FRONT,BACK (two turns in degrees)")) };
    if [f, b].iter().any(|t| t.rem_euclid(90.0) != 0.0) {
        return Err(format!("'{s}': each lens's picture turns by a multiple of 90 degrees"));
    }
    Ok([f.rem_euclid(360.0), b.rem_euclid(360.0)])
}

pub(crate) fn parse_rotation(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(parse_angle).collect::<Result<_, _>>()?;
    let [y, p, r] = v[..] else { return Err(format!("'{s}' is not YAW,PITCH,ROLL (three angles in degrees)")) };
    if [y, p, r].iter().any(|a| a.abs() > 3600.0) {
        return Err("the back rotation's angles are degrees within ±3600".into());
    }
    Ok([y, p, r])
}

#[derive(clap::Args)]
pub(crate) struct BenchArgs {
    /// Also write the cases as a JSON list here.
    #[arg(long, value_name = "FILE")]
    pub(crate) json: Option<PathBuf>,
    /// Also draw throughput against size as SVG here.
    #[arg(long, value_name = "FILE.svg", value_parser = parse_svg_path)]
    pub(crate) plot: Option<PathBuf>,
    /// Run ffmpeg's v360 filter on the same frames (when ffmpeg is on PATH) and add the ratio.
    #[arg(long)]
    pub(crate) compare: bool,
    /// Square frame sides to measure.
    #[arg(long, value_delimiter = ',', default_value = "1024,2048,4096,8192", value_parser = parse_bench_side)]
    pub(crate) sizes: Vec<u32>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum FormatArg {
    Raw,
    Y4m,
}

#[derive(clap::Args)]
pub(crate) struct SynthArgs {
    /// Where to write it (.png, .jpg, .tif).
    pub(crate) output: PathBuf,
    /// Canvas size.
    #[arg(long, value_parser = parse_size, value_name = "WxH", default_value = "1600x1200")]
    pub(crate) canvas: (u32, u32),
    /// The image circle as CX,CY,R; default: centred, touching the shorter side.
    #[arg(long, value_parser = parse_circle, value_name = "CX,CY,R")]
    pub(crate) circle: Option<Circle>,
    /// Lens field of view in degrees.
    #[arg(long, default_value_t = 180.0, value_parser = parse_fov, allow_negative_numbers = true)]
    pub(crate) fov: f64,
    /// Paint the floor black up to the rim (dark content touching the rim).
    #[arg(long)]
    pub(crate) dark_floor: bool,
    /// Vignetting: the rim at (1 - K) of the centre's brightness, K in [0, 1].
    #[arg(long, value_name = "K", default_value_t = 0.0, value_parser = parse_unit, allow_negative_numbers = true)]
    pub(crate) vignette: f64,
    /// Gaussian sensor noise, standard deviation in 8-bit levels, in [0, 255].
    #[arg(long, value_name = "SIGMA", default_value_t = 0.0, value_parser = parse_noise, allow_negative_numbers = true)]
    pub(crate) noise: f64,
    /// Gray level (0-255) of the canvas around the circle.
    #[arg(long, value_name = "LEVEL", default_value_t = 0)]
    pub(crate) surround: u8,
    /// A dual-fisheye frame (geometry.md §11): two lenses of --fov back to back, side by side, each
    /// circle centred in its half and touching its shorter side.
    #[arg(long, conflicts_with_all = ["circle", "dark_floor", "vignette", "noise"])]
    pub(crate) dual: bool,
    /// With --dual: how the back lens is turned from back to back (yaw, pitch, roll, degrees).
    #[arg(long, value_parser = parse_rotation, value_name = "YAW,PITCH,ROLL", requires = "dual", allow_hyphen_values = true)]
    pub(crate) back_rotation: Option<[f64; 3]>,
    /// With --dual: the back lens's exposure against the front's, a factor for red, green and
    /// blue (a pair whose lenses meter on their own).
    #[arg(long, value_parser = parse_exposure, value_name = "R,G,B", requires = "dual")]
    pub(crate) back_exposure: Option<[f64; 3]>,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
  defish correct fisheye.jpg -o latlong.jpg\n  \
  defish correct shoot/*.jpg -o corrected/ --same-circle     (a folder of one lens's photos)\n  \
  defish correct in.png -o view.png --projection perspective --hfov 100 --yaw 30")]
pub(crate) struct CorrectArgs {
    /// The fisheye images (PNG, JPEG or TIFF; 8 or 16 bits a channel); `-` reads standard
    /// input. With several, -o names an existing folder; with --dual, two (FRONT BACK) are a
    /// 360° camera's two lenses written to their own files (a GoPro Fusion pair), read side by
    /// side as one frame.
    #[arg(required = true, num_args = 1.., value_name = "INPUT")]
    pub(crate) inputs: Vec<PathBuf>,
    /// Where to write the result; the extension names the format (.png, .jpg, .tif); `-` writes
    /// standard output (give --format). An existing folder: each input is written into it under
    /// its own name and format.
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// In a batch, detect the circle on the first picture and use it for all (one lens, one
    /// camera).
    #[arg(long, conflicts_with_all = ["circle", "calib", "dual"])]
    pub(crate) same_circle: bool,
    /// In a batch, only this machine's share of the inputs: I/N takes every N-th input of the
    /// sorted list from the I-th (I from 0 to N-1), so that N machines (a Kubernetes Indexed
    /// Job's JOB_COMPLETION_INDEX, an AWS Batch array job's AWS_BATCH_JOB_ARRAY_INDEX) share a
    /// folder of pictures, each doing its own.
    #[arg(long, value_parser = parse_shard, value_name = "I/N")]
    pub(crate) shard: Option<(usize, usize)>,
    /// The output's format, for `-o -` (else the extension's).
    #[arg(long, value_enum)]
    pub(crate) format: Option<ImageFormatArg>,
    /// JPEG quality of a .jpg output, 1-100.
    #[arg(long, default_value_t = 92, value_parser = clap::value_parser!(u8).range(1..=100))]
    pub(crate) jpeg_quality: u8,
    /// Output size; default: latlong and cylindrical height 2R·vfov/180°, width height·hfov/vfov;
    /// the others 2R square (with --calib, R is from the principal point to the nearest edge).
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) size: Option<(u32, u32)>,
    #[command(flatten)]
    pub(crate) chain: ChainArgs,
    #[command(flatten)]
    pub(crate) sampling: SamplingArgs,
    #[command(flatten)]
    pub(crate) dual: DualArgs,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum ImageFormatArg {
    Png,
    #[value(alias = "jpeg")]
    Jpg,
    #[value(alias = "tiff")]
    Tif,
}

impl ImageFormatArg {
    pub(crate) fn format(self) -> image::ImageFormat {
        match self {
            ImageFormatArg::Png => image::ImageFormat::Png,
            ImageFormatArg::Jpg => image::ImageFormat::Jpeg,
            ImageFormatArg::Tif => image::ImageFormat::Tiff,
        }
    }
}

/// An angle in degrees (ranges that depend on other options are checked with them).
pub(crate) fn parse_angle(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number of degrees"))?;
    if v.is_finite() { Ok(v) } else { Err(format!("{v} is not a finite angle")) }
}

/// `--dual-layout`: how a camera lays its two pictures in the frame.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum DualLayout {
    /// Both pictures upright, the front one on the left.
    SideBySide,
    /// The Ricoh Theta S's raw dual-fisheye video: the front (left) picture turned a quarter
    /// turn counter-clockwise, the back one a quarter turn clockwise.
    ThetaS,
}

impl DualLayout {
    /// The layout's `--dual-turns` (front, back; degrees counter-clockwise, in [0, 360)).
    pub(crate) fn turns(self) -> [f64; 2] {
        match self {
            DualLayout::SideBySide => [0.0, 0.0],
            DualLayout::ThetaS => [90.0, 270.0],
        }
    }
}

/// `--cube-layout`.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum CubeLayout {
    /// Three faces across, two down.
    #[value(name = "3x2")]
    C3x2,
    /// Six across.
    #[value(name = "6x1")]
    C6x1,
    /// Six down.
    #[value(name = "1x6")]
    C1x6,
    /// Three across, two down, as Spherical Video V2's cubemap (the up face's top towards the
    /// front, the down face's towards the back): `defish video` marks it so.
    #[value(name = "3x2-sv3d")]
    Sv3d,
}

/// `--tracks A,B`: two video track numbers.
pub(crate) fn parse_tracks(s: &str) -> Result<[u32; 2], String> {
    let v: Vec<u32> = s.split(',').map(|t| t.trim().parse::<u32>().map_err(|_| format!("'{t}' is not a track number"))).collect::<Result<_, _>>()?;
    match v[..] {
        [a, b] if a != b => Ok([a, b]),
        [_, _] => Err("the front and back tracks are two different tracks".into()),
        _ => Err(format!("'{s}' is not A,B (the front track, then the back one)")),
    }
}

/// `--shard I/N`: I in 0..N.
pub(crate) fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("'{s}' is not I/N (this shard of N, from 0)"))?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| format!("'{i}' is not a shard number"))?, n.trim().parse().map_err(|_| format!("'{n}' is not a number of shards"))?);
    if n == 0 || i >= n {
        return Err(format!("shard {i} of {n}: I runs from 0 to N-1"));
    }
    Ok((i, n))
}

/// A positive finite number.
pub(crate) fn parse_positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v > 0.0 && v.is_finite() { Ok(v) } else { Err(format!("{v} is not a positive number")) }
}

pub(crate) fn parse_fov(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number of degrees"))?;
    if v > 0.0 && v <= 360.0 {
        Ok(v)
    } else {
        Err(format!("{v}° is outside (0, 360]"))
    }
}

/// A number within `[lo, hi]` (NaN and infinities are not).
pub(crate) fn parse_within(s: &str, lo: f64, hi: f64) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(format!("{v} is outside [{lo}, {hi}]"))
    }
}

pub(crate) fn parse_unit(s: &str) -> Result<f64, String> {
    parse_within(s, 0.0, 1.0)
}

pub(crate) fn parse_noise(s: &str) -> Result<f64, String> {
    parse_within(s, 0.0, 255.0)
}

/// Benchmark frame sides: 16 px at least (the device's limit is checked once it is open).
pub(crate) fn parse_bench_side(s: &str) -> Result<u32, String> {
    let v: u32 = s.trim().parse().map_err(|_| format!("'{s}' is not a whole number of pixels"))?;
    if v < 16 {
        return Err(format!("frame side {v} is too small to measure (16 px at least)"));
    }
    Ok(v)
}

pub(crate) fn parse_svg_path(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match p.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Ok(p),
        _ => Err(format!("the plot is drawn as SVG: name a .svg file, not '{s}'")),
    }
}

/// The largest circle centre offset and radius taken, in pixels: far beyond any picture (the
/// device's limit applies to the sizes that follow from them), small enough that sizes derived
/// from them stay exact.
pub(crate) const MAX_CIRCLE_PX: f64 = 1e6;

pub(crate) fn parse_circle(s: &str) -> Result<Circle, String> {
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

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{s}' is not WxH (for example 2048x2048)");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(format!("{w}x{h} has a zero side"));
    }
    Ok((w, h))
}
