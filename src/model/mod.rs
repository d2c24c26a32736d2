//! The f64 model of geometry.md §7-§9 beyond the paper's: lens models (ideal and calibrated) and
//! output projections with the view's rotation. [`crate::geometry`] keeps the paper's own
//! equations; the WGSL twins of everything here are in `shaders/lens.wgsl` and `shaders/projection.wgsl`.

pub mod lens;
pub mod view;

pub use lens::{Calibrated, DoubleSphere, Eucm, Ideal, KannalaBrandt, Lens, Lensfun, LensfunProjection, Model, Ocam};
pub use view::{angles, rotation, Intrinsics, Projection, View};
