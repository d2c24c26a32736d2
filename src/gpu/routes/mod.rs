//! The routes a plane can take through the GPU (see [`Route`](crate::gpu::Route)): the texture
//! route (texture in, storage texture out: any device, 16-bit samples), the buffer route
//! (texture in, storage buffer out: 8-bit stills) and the cached route (a stream's chain
//! computed once into a map: CPU adapters).

pub mod buffer;
pub mod cached;
pub mod texture;
