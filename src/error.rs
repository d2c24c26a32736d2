//! The library's error type.

use std::path::PathBuf;

use crate::geometry::{Circle, ParamError};

/// Everything that can go wrong while correcting an image.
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
