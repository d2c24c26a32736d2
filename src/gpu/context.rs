//! Choosing an adapter and opening its device: Vulkan first, OpenGL where there is no Vulkan
//! adapter, hardware before software (or a software adapter when asked).

use super::*;

/// Which kind of adapter to prefer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum AdapterPreference {
    /// A hardware GPU when there is one, else a software (CPU) adapter such as lavapipe.
    #[default]
    Auto,
    /// A software adapter (lavapipe, llvmpipe) even when a GPU is present.
    Cpu,
}

/// An open GPU device with the adapter it came from and its [`Profile`].
#[derive(Debug, Clone)]
pub struct Context {
    /// The adapter in use.
    pub adapter: wgpu::Adapter,
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    profile: Profile,
}

impl Context {
    /// Opens a device on the best adapter for `pref`: Vulkan first, OpenGL when there is no
    /// Vulkan adapter, and hardware before software.
    pub fn new(pref: AdapterPreference) -> Result<Self, Error> {
        pollster::block_on(Self::new_async(pref))
    }

    async fn new_async(pref: AdapterPreference) -> Result<Self, Error> {
        let adapter = pick_adapter(pref).await.ok_or(Error::NoAdapter)?;
        Self::on(adapter).await
    }

    async fn on(adapter: wgpu::Adapter) -> Result<Self, Error> {
        let profile = Profile::of(&adapter.get_info());
        let required_features = profile.features(&adapter);
        // Ask for the adapter's own limits: the defaults cap textures at 8192 px a side, while
        // lavapipe and most GPUs take 16384.
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("defish"),
                required_features,
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await?;
        // Errors are caught in error scopes around each operation; anything that escapes them
        // must not panic inside wgpu's callback.
        device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
            log_uncaptured(&e);
        }));
        Ok(Self { adapter, device, queue, profile })
    }

    /// A context on a device the caller opened on `adapter`, with the adapter's profile.
    pub fn with_device(adapter: wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Self {
        let profile = Profile::of(&adapter.get_info());
        Self { adapter, device, queue, profile }
    }

    /// One line naming the adapter: name, kind and backend.
    pub fn describe(&self) -> String {
        let i = self.adapter.get_info();
        format!("{} ({:?}, {:?})", i.name, i.device_type, i.backend)
    }

    /// What defish does on this adapter: the one place a CPU adapter is told from a GPU.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// The largest image side the device takes, in pixels.
    pub fn max_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}

pub(super) fn log_uncaptured(e: &wgpu::Error) {
    if std::env::var_os("DEFISH_DEBUG").is_some() {
        crate::say!("defish: uncaptured GPU error: {e}");
    }
}

/// Ranks adapters: hardware before software, Vulkan before GL; `None` for adapters that cannot
/// run compute shaders.
pub(super) fn rank(adapter: &wgpu::Adapter, pref: AdapterPreference) -> Option<(u8, u8)> {
    let caps = adapter.get_downlevel_capabilities();
    if !caps.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
        return None;
    }
    let info = adapter.get_info();
    let kind = match (pref, info.device_type) {
        (AdapterPreference::Cpu, wgpu::DeviceType::Cpu) => 0,
        (AdapterPreference::Cpu, _) => return None,
        (_, wgpu::DeviceType::DiscreteGpu) => 0,
        (_, wgpu::DeviceType::IntegratedGpu) => 1,
        (_, wgpu::DeviceType::VirtualGpu) => 2,
        (_, wgpu::DeviceType::Other) => 3,
        (_, wgpu::DeviceType::Cpu) => 4,
    };
    let backend = if info.backend == wgpu::Backend::Vulkan { 0 } else { 1 };
    Some((kind, backend))
}

pub(super) async fn pick_adapter(pref: AdapterPreference) -> Option<wgpu::Adapter> {
    // Vulkan alone first: probing the GL backend opens an EGL display, which on a headless
    // machine makes the driver print warnings (XDG_RUNTIME_DIR) that users should not see.
    quiet::silence_wayland_log();
    for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let best = instance
            .enumerate_adapters(backends)
            .await
            .into_iter()
            .filter_map(|a| rank(&a, pref).map(|r| (r, a)))
            .min_by_key(|(r, _)| *r);
        if let Some((_, a)) = best {
            return Some(a);
        }
    }
    None
}
