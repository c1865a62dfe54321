//! Adapter and device acquisition on any backend, software ones included.

use std::fmt;

/// The device and everything it came from.
pub struct Gpu {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
}

/// GPU objects alive on a device, and the memory of its buffers and
/// textures, bytes. (wgpu's Vulkan backend does not count the textures it
/// makes, only those it frees, so textures are counted by their bytes.)
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuObjects {
    pub buffers: isize,
    pub texture_views: isize,
    pub bind_groups: isize,
    pub buffer_bytes: isize,
    pub texture_bytes: isize,
}

/// Why no device could be had.
#[derive(Debug)]
pub enum GpuError {
    /// No adapter on any of the backends tried.
    NoAdapter { backends: wgpu::Backends },
    /// The chosen adapter refused to open a device.
    Device {
        adapter: String,
        source: wgpu::RequestDeviceError,
    },
}

impl fmt::Display for GpuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoAdapter { backends } => write!(
                f,
                "no graphics adapter on the backends tried ({backends:?}): Orrery needs a \
                 Vulkan, Metal, DirectX 12 or OpenGL ES 3 driver; on Linux, \
                 `apt-get install mesa-vulkan-drivers` gives a software Vulkan (lavapipe)"
            ),
            Self::Device { adapter, source } => {
                write!(f, "the adapter {adapter} could not open a device: {source}")
            }
        }
    }
}

impl std::error::Error for GpuError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::NoAdapter { .. } => None,
            Self::Device { source, .. } => Some(source),
        }
    }
}

/// An instance on every backend, or on those `WGPU_BACKEND` names (for
/// example `WGPU_BACKEND=gl`).
pub fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// How much an adapter is preferred; lower is better.
fn rank(device_type: wgpu::DeviceType, backend: wgpu::Backend) -> (u8, u8) {
    let kind = match device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    // wgpu's GL backend remaps depth to [-1, 1], which loses reversed-Z's
    // precision far away, so any other backend on the same kind of device
    // is better.
    (kind, u8::from(backend == wgpu::Backend::Gl))
}

impl Gpu {
    /// Opens the best adapter: a hardware GPU before a software one, and
    /// not GL where another backend offers the same kind of device. With a
    /// surface, only adapters that can present to it are considered.
    pub fn new(
        instance: wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self, GpuError> {
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let adapter = adapters
            .into_iter()
            .filter(|adapter| surface.is_none_or(|surface| adapter.is_surface_supported(surface)))
            .min_by_key(|adapter| {
                let info = adapter.get_info();
                rank(info.device_type, info.backend)
            })
            .ok_or(GpuError::NoAdapter { backends })?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("orrery"),
            required_features: wgpu::Features::empty(),
            // The adapter's own limits: a large window or screenshot needs
            // big textures, and the renderer needs nothing unusual.
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|source| GpuError::Device {
            adapter: format!("{} ({:?})", info.name, info.backend),
            source,
        })?;
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// The GPU objects alive on the device, for finding leaks; zero where
    /// the backend does not count them (GL counts no memory).
    pub fn objects(&self) -> GpuObjects {
        let hal = self.device.get_internal_counters().hal;
        GpuObjects {
            buffers: hal.buffers.read(),
            texture_views: hal.texture_views.read(),
            bind_groups: hal.bind_groups.read(),
            buffer_bytes: hal.buffer_memory.read(),
            texture_bytes: hal.texture_memory.read(),
        }
    }

    /// The adapter's name and backend, for messages and reports.
    pub fn describe(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_adapter_says_what_to_install() {
        let message = GpuError::NoAdapter {
            backends: wgpu::Backends::VULKAN,
        }
        .to_string();
        assert!(message.contains("VULKAN"), "{message}");
        assert!(
            message.contains("apt-get install mesa-vulkan-drivers"),
            "{message}"
        );
    }

    #[test]
    fn hardware_and_non_gl_adapters_come_first() {
        let lavapipe = rank(wgpu::DeviceType::Cpu, wgpu::Backend::Vulkan);
        let llvmpipe = rank(wgpu::DeviceType::Cpu, wgpu::Backend::Gl);
        let discrete = rank(wgpu::DeviceType::DiscreteGpu, wgpu::Backend::Gl);
        assert!(discrete < lavapipe && lavapipe < llvmpipe);
    }
}
