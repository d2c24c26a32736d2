//! The device profile: what defish does differently on a CPU adapter (lavapipe, llvmpipe)
//! from a GPU, decided once from the adapter when its device is opened ([`Context`]) and read
//! from here by the routes, the stream's packing and the timers. The general path is written
//! for GPUs; the CPU adapter's own kernels are the cached route's (`routes/cached.rs`,
//! `shaders/routes/cached.wgsl`).

use super::*;

/// What the adapter a [`Context`] runs on takes, and how defish uses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Profile {
    /// A software adapter: all of its memory is host memory, so the shader's output buffer is
    /// mapped itself where the adapter can (no staging buffer, no copy into one).
    pub software: bool,
    /// Streams take the cached route: the chain computed once into a map of footprints, each
    /// frame sampling alone (on a GPU the chain costs less than the map's fetches: it takes the
    /// route only when told to, as the tests do).
    pub cached_streams: bool,
    /// 8-bit 4:4:4 frames go to the GPU as one plane of (Y, U, V, A) words: on a CPU adapter an
    /// 8-bit sample of a plane of its own costs about 0.7 of an RGBA pixel (benches/NOTES.md,
    /// steps 53 and 57).
    pub packs_444: bool,
    /// GPU timestamps bracket the work between them, so that `defish bench` can report stage
    /// times from them: lavapipe has timestamps, but the same 16 MB texture copy read 2.5-3 ms
    /// on one plan and 0.1 ms on another (benches/NOTES.md, step 19); there the host's timers
    /// are the measure.
    pub timestamps: bool,
}

impl Profile {
    /// The profile of an adapter.
    pub fn of(info: &wgpu::AdapterInfo) -> Self {
        let software = info.device_type == wgpu::DeviceType::Cpu;
        Self { software, cached_streams: software, packs_444: software, timestamps: !software }
    }

    /// The device features to ask `adapter` for: mappable primary buffers on a software
    /// adapter, timestamps wherever there are any.
    pub fn features(&self, adapter: &wgpu::Adapter) -> wgpu::Features {
        let mut wanted = TIMESTAMPS;
        if self.software {
            wanted |= wgpu::Features::MAPPABLE_PRIMARY_BUFFERS;
        }
        adapter.features() & wanted
    }
}
