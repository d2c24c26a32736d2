//! The f64 model of the whole chain, one home for the geometry the shader is tested against:
//! the paper's own equations (`paper.rs`: the image circle, the equidistant fisheye of
//! equations 2-4, the latitude-longitude output of equation 5), the lens models beyond it
//! (`lens/`: ideal and calibrated), the output projections with the view's rotation (`view/`,
//! one file a projection), and the mapping that joins them from an output pixel back to a
//! source position (`mapping.rs`, with dual pairs). The WGSL twins are in `shaders/lens.wgsl`,
//! `shaders/lenses/`, `shaders/projection.wgsl` and `shaders/projections/`; turning a
//! command's options into a mapping is [`crate::setup`]'s.

pub mod lens;
pub mod mapping;
pub mod paper;
pub mod view;

pub use lens::{Calibrated, Digital, DoubleSphere, Eucm, Ideal, KannalaBrandt, Lens, Lensfun, LensfunProjection, Model, Ocam, Stretch};
pub use mapping::{gained, Back, DualSource, Eyes, Gains, Mapping, ParamError, BLEND_STEPS};
pub use paper::{direction_to_fisheye, fisheye_polar, fisheye_to_direction, phi_branch_form, Circle, LatLong};
pub use view::{angles, rotation, Intrinsics, Projection, View};
