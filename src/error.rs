//! The library's error type.

use std::path::PathBuf;

use crate::detect::NoCircle;
use crate::model::{Circle, ParamError};

/// Everything that can go wrong while correcting a picture or a stream, one kind a variant.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No Vulkan or OpenGL adapter that can run compute shaders.
    #[error(
        "no GPU adapter found (Vulkan or OpenGL with compute shaders); on headless Linux install \
         a software driver: apt-get install mesa-vulkan-drivers"
    )]
    NoAdapter,
    /// The adapter refused to open a device.
    #[error("could not open the GPU device")]
    RequestDevice(#[from] wgpu::RequestDeviceError),
    /// A GPU operation failed.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// An image side is beyond what the device takes.
    #[error("{what} is {width}x{height}; this GPU adapter handles at most {max} px a side")]
    TooLarge {
        /// Which image: the input or the output.
        what: &'static str,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The device's `max_texture_dimension_2d`.
        max: u32,
    },
    /// A picture's header claims more pixels than the command takes; nothing was decoded.
    #[error("{name} is {width}x{height}; {by} at most {max} px a side")]
    PictureTooLarge {
        /// The file's path, or "standard input".
        name: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The limit.
        max: u32,
        /// Who sets it ("this GPU adapter handles").
        by: &'static str,
    },
    /// A picture's data ends before the picture does (a file cut short).
    #[error("{name}: image data ends early")]
    Truncated {
        /// The file's path, or "standard input".
        name: String,
    },
    /// The correction parameters are out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The image circle does not meet the image at all.
    #[error("the circle centre ({cx}, {cy}) radius {radius} lies entirely outside the {width}x{height} image")]
    CircleOutside {
        /// Circle centre x.
        cx: f64,
        /// Circle centre y.
        cy: f64,
        /// Circle radius.
        radius: f64,
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// An image file could not be read or decoded.
    #[error("cannot read image {name}")]
    Decode {
        /// The file's path, or "standard input".
        name: String,
        /// Why.
        #[source]
        source: image::ImageError,
    },
    /// An image could not be encoded or written.
    #[error("cannot write image {}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: image::ImageError,
    },
    /// A file operation failed.
    #[error("{what} {}", path.display())]
    Io {
        /// What was being done ("cannot open", ...).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The input or output cannot be handled as asked.
    #[error("{0}")]
    Unsupported(String),
    /// `--align` found no turn of a dual pair's back lens on the picture.
    #[error("cannot align the pair: {0}")]
    Align(crate::align::AlignError),
    /// `--match-exposure` found no gains on the picture.
    #[error("cannot match the exposure of the pair: {0}")]
    Exposure(crate::align::AlignError),
    /// A lens profile could not be found, read or made into a calibration (Gyroflow's
    /// database or lensfun's): the message names the profile and what to do.
    #[error("{0}")]
    Profile(String),
    /// A view path file (`--view-path`) could not be read, or one of its key frames is no view
    /// the projection takes: the message names the file, the line and the field.
    #[error("{0}")]
    ViewPath(String),
    /// A video file's spherical metadata could not be written: the message names the file
    /// and what in it stopped the writer.
    #[error("{0}")]
    Metadata(String),
    /// A calibration file could not be read.
    #[error("cannot read calibration file {}: {source}", path.display())]
    CalibrationIo {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A calibration's content is wrong: the message names the field.
    #[error("{origin}: {what}")]
    Calibration {
        /// The file, lens profile or lensfun lens.
        origin: crate::calib::Origin,
        /// What is wrong, naming the field.
        what: String,
    },
    /// A stream's input ended part way through a frame; every frame before it was written.
    #[error("input ended inside frame {frame} (got {got} of {expected} bytes)")]
    FrameCut {
        /// The frame's number, counting from 1.
        frame: u64,
        /// Bytes of it that arrived.
        got: usize,
        /// Bytes a frame has.
        expected: usize,
    },
    /// A YUV4MPEG2 header is malformed or asks for something defish does not do.
    #[error("bad YUV4MPEG2 stream: {0}")]
    StreamHeader(String),
    /// What a stream was set up with cannot be done: a view path's key frame that the
    /// projection cannot take, a first frame that cannot be aligned.
    #[error("{0}")]
    Setup(String),
    /// The reader of a stream's output went away (`| head`): not an error for the user.
    #[error("the output was closed")]
    Closed,
    /// Reading a stream's input failed.
    #[error("cannot read the input stream")]
    StreamRead(#[source] std::io::Error),
    /// Writing a stream's output failed.
    #[error("cannot write the output stream")]
    StreamWrite(#[source] std::io::Error),
    /// No circle on a stream's first frame with a picture (after `held` frames that showed
    /// nothing).
    #[error("no image circle found on {}: {reason}; pass it with --circle CX,CY,R{}", first_frames(*held), crate::detect::said_of_two(*two))]
    NoCircle {
        /// The frames before it that showed nothing.
        held: u64,
        /// Why.
        reason: NoCircle,
        /// The two circles side by side that the frame holds, where it holds two
        /// ([`crate::detect::two_circles`]).
        two: Option<(crate::model::Circle, crate::model::Circle)>,
    },
    /// No circle in one half of a dual-fisheye stream's first frame with a picture.
    #[error("no image circle found in the {half} half of {}: {reason}; pass both with --circles CX,CY,R:CX,CY,R", first_frames(*held))]
    NoCircles {
        /// Which half ("left" or "right").
        half: &'static str,
        /// The frames before it that showed nothing.
        held: u64,
        /// Why.
        reason: NoCircle,
    },
}

/// The frame a circle was looked for on, after `held` frames that showed nothing.
pub(crate) fn first_frames(held: u64) -> String {
    match held {
        0 => "the first frame".into(),
        n => format!("frame {} (the {n} before it show nothing)", n + 1),
    }
}

/// [`Error::TooLarge`] unless a `width × height` image is within `max` px a side.
pub fn check_size(what: &'static str, width: u32, height: u32, max: u32) -> Result<(), Error> {
    if width > max || height > max {
        return Err(Error::TooLarge { what, width, height, max });
    }
    Ok(())
}

/// [`Error::CircleOutside`] unless some of `circle` lies inside a `width × height` image.
pub fn check_circle(circle: &Circle, width: u32, height: u32) -> Result<(), Error> {
    if !circle.meets_image(width, height) {
        let Circle { cx, cy, radius } = *circle;
        return Err(Error::CircleOutside { cx, cy, radius, width, height });
    }
    Ok(())
}

