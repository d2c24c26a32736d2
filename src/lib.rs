//! defish corrects fisheye images with a WGSL compute shader: each output pixel of a
//! latitude-longitude image is traced back through the fisheye model to the source and sampled
//! there (Yang & Cheng's latitude-longitude projection; the geometry is fixed in docs/geometry.md).
//!
//! ```no_run
//! use defish::{model::{Circle, Mapping}, still, Context, Interp, Remapper};
//!
//! let ctx = Context::new(Default::default())?;
//! let remapper = Remapper::new(&ctx)?;
//! let img = still::load("fisheye.jpg".as_ref())?;
//! let mapping = Mapping::new(Circle::new(1762.0, 1790.0, 1695.0), 180.0, None)?;
//! let out = still::correct(&remapper, &img, &mapping, Interp::Bilinear)?;
//! still::save(&out, "latlong.png".as_ref())?;
//! # Ok::<(), defish::Error>(())
//! ```
//!
//! Modules: [`model`] (the f64 model of the whole chain), [`reference`](mod@reference) (the f64 CPU renderer the
//! GPU is tested against), [`gpu`] (device, pipelines, routes), [`still`] (image files),
//! [`stream`] (video through pipes), [`batch`] (many stills at once), [`align`] (a dual-fisheye
//! pair's back-lens rotation), [`detect`] (the image circle), [`bench`](mod@bench) (the benchmark
//! harness), [`synth`] (synthetic fisheye pictures).

pub mod align;
pub mod batch;
pub mod bench;
pub mod calib;
pub mod decode;
pub mod diag;
pub mod detect;
pub mod error;
pub mod gpu;
pub mod interrupt;
pub(crate) mod lsq;
pub mod model;
pub mod profiles;
pub mod raster;
pub mod reference;
pub mod setup;
pub mod spherical;
pub mod still;
pub mod stream;
pub mod synth;
pub mod view_path;
pub mod y4m_header;

pub use error::Error;
pub use gpu::{AdapterPreference, Context, Remapper};

/// The most bytes a calibration file or a view path may hold (a view path with a key frame for
/// each frame of an hour of 60 fps video is about 7 MiB).
pub const TEXT_FILE_LIMIT: u64 = 64 << 20;

/// Reads a calibration file or a view path whole: UTF-8 text of at most [`TEXT_FILE_LIMIT`]
/// bytes (a wrong path such as `/dev/zero` would otherwise be read until memory runs out).
pub fn read_text(path: &std::path::Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?.take(TEXT_FILE_LIMIT + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > TEXT_FILE_LIMIT {
        return Err(std::io::Error::other(format!("it holds more than {} MiB, more than such a file ever does", TEXT_FILE_LIMIT >> 20)));
    }
    String::from_utf8(bytes).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, format!("it is not UTF-8 text ({e})")))
}

/// How the source is sampled: the kernel, and whether it is spread over each output pixel's
/// footprint (geometry.md §10's `--antialias`). An [`Interp`] alone is a plain sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Sampling {
    /// The kernel.
    pub interp: Interp,
    /// Antialiasing: where the output shrinks the source, the kernel is averaged over the
    /// footprint of the pixel (the Jacobian of the chain), up to 8 × 8 samples.
    pub antialias: bool,
}

impl From<Interp> for Sampling {
    fn from(interp: Interp) -> Self {
        Self { interp, antialias: false }
    }
}

impl Sampling {
    /// Whether the cached route's map of footprints can serve it: nearest, bilinear and
    /// bicubic, without antialiasing (whose footprints are grids of samples). Not Lanczos-3:
    /// on lavapipe its cached frames came out black from some pixel on, eight rows at a time,
    /// and it was no faster there (benches/NOTES.md, step 66).
    pub fn cacheable(self) -> bool {
        !self.antialias && self.interp != Interp::Lanczos3
    }
}

/// How the source is sampled at a non-integer position (geometry.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Interp {
    /// The pixel that contains the position.
    Nearest,
    /// The four pixels whose centres surround the position, weighted by distance.
    #[default]
    Bilinear,
    /// Keys cubic convolution (a = -0.5, Catmull-Rom), separable, on the 4 × 4 pixels around
    /// the position (geometry.md §10).
    Bicubic,
    /// Lanczos-3, `sinc(t) sinc(t/3)` for `|t| < 3`, separable, on 6 × 6 pixels, the weights
    /// normalised to sum 1 (geometry.md §10).
    Lanczos3,
}

impl Interp {
    /// Whether the kernel is wider than bilinear's 2 × 2 (bicubic, Lanczos-3): sampled in f32,
    /// bicubic on the cached route from source strips with margins for its taps.
    pub fn is_wide(self) -> bool {
        matches!(self, Interp::Bicubic | Interp::Lanczos3)
    }

    /// Taps a side, and the weight of a tap at distance `t` (pixels) from the position (before
    /// Lanczos-3's normalisation).
    pub fn taps(self) -> usize {
        match self {
            Interp::Nearest => 1,
            Interp::Bilinear => 2,
            Interp::Bicubic => 4,
            Interp::Lanczos3 => 6,
        }
    }

    /// The kernel's weight at distance `t` (f64, the reference's twin of the shader's).
    pub fn weight(self, t: f64) -> f64 {
        let x = t.abs();
        match self {
            Interp::Nearest => f64::from(u8::from(x < 0.5)),
            Interp::Bilinear => (1.0 - x).max(0.0),
            Interp::Bicubic => {
                let a = -0.5;
                if x < 1.0 {
                    ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
                } else if x < 2.0 {
                    ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a
                } else {
                    0.0
                }
            }
            Interp::Lanczos3 => {
                if x < 1e-12 {
                    1.0
                } else if x < 3.0 {
                    let px = std::f64::consts::PI * x;
                    3.0 * px.sin() * (px / 3.0).sin() / (px * px)
                } else {
                    0.0
                }
            }
        }
    }

    /// The shader's code of this kernel (the `INTERP` pipeline constant; the table is
    /// [`gpu::codes::INTERP`]).
    pub fn shader_code(self) -> u32 {
        use gpu::codes::{code, INTERP};
        match self {
            Interp::Nearest => const { code(&INTERP, "INTERP_NEAREST") },
            Interp::Bilinear => const { code(&INTERP, "INTERP_BILINEAR") },
            Interp::Bicubic => const { code(&INTERP, "INTERP_BICUBIC") },
            Interp::Lanczos3 => const { code(&INTERP, "INTERP_LANCZOS3") },
        }
    }
}
