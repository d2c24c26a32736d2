//! defish corrects fisheye images with a WGSL compute shader: each output pixel of a
//! latitude-longitude image is traced back through the fisheye model to the source and sampled
//! there (Yang & Cheng's latitude-longitude projection; the geometry is fixed in SPEC.md).
//!
//! ```no_run
//! use defish::{geometry::{Circle, Mapping}, still, Context, Interp, Remapper};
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
//! Modules: [`geometry`] (the f64 model), [`reference`](mod@reference) (the f64 CPU renderer the
//! GPU is tested against), [`gpu`] (device, pipelines, routes), [`still`] (image files),
//! [`stream`] (video through pipes), [`detect`] (the image circle), [`bench`](mod@bench) (the benchmark
//! harness), [`synth`] (synthetic fisheye pictures).

pub mod bench;
pub mod calib;
pub mod decode;
pub mod detect;
pub mod error;
pub mod geometry;
pub mod gpu;
pub mod interrupt;
pub mod model;
pub mod raster;
pub mod reference;
pub mod setup;
pub mod still;
pub mod stream;
pub mod synth;
pub mod y4m_header;

pub use error::Error;
pub use gpu::{AdapterPreference, Context, Remapper};

/// How the source is sampled at a non-integer position (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Interp {
    /// The pixel that contains the position.
    Nearest,
    /// The four pixels whose centres surround the position, weighted by distance.
    #[default]
    Bilinear,
}

impl Interp {
    /// The code the shader reads in `Params.src.z`.
    pub fn shader_code(self) -> u32 {
        match self {
            Interp::Nearest => 0,
            Interp::Bilinear => 1,
        }
    }
}
