//! The headless wgpu context: instance, adapter choice, device and queue.
//!
//! Headless on purpose: no window or display is ever needed, so the GPU backend runs on
//! servers and in CI on Mesa's lavapipe (a Vulkan software rasteriser). Runtime bounds
//! checks in shaders stay on (the default `create_shader_module`), and every GPU object
//! the crate creates carries a label, so a validation error names what failed.

use std::fmt;

/// What can stop the GPU backend.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter usable for compute was found.
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The adapter refused the device (features or limits).
    #[error("cannot open the GPU device: {0}")]
    Device(String),
    /// The model uses something the GPU backend does not implement.
    #[error("not supported on the GPU backend: {0}")]
    Unsupported(String),
    /// A shader, pipeline or command failed validation.
    #[error("GPU validation error in {what}: {message}")]
    Validation {
        /// What was being created or run.
        what: String,
        /// wgpu's message.
        message: String,
    },
    /// Reading a buffer back failed.
    #[error("GPU read-back failed: {0}")]
    Readback(String),
}

/// Storage buffers the largest kernel binds in one stage (reduce_slots).
pub const NEEDED_STORAGE_BUFFERS: u32 = 14;

/// One adapter as `hoopsim info` reports it.
#[derive(Clone, Debug)]
pub struct AdapterReport {
    /// Adapter name.
    pub name: String,
    /// Backend API (Vulkan, GL, ...).
    pub backend: String,
    /// Device type (discrete, integrated, CPU, ...).
    pub device_type: String,
    /// Driver and driver info.
    pub driver: String,
    /// Whether SHADER_F64 is available.
    pub f64: bool,
    /// Storage buffers per shader stage.
    pub max_storage_buffers: u32,
    /// Largest storage binding [bytes].
    pub max_storage_binding: u64,
    /// Largest buffer [bytes].
    pub max_buffer: u64,
    /// Invocations per workgroup.
    pub max_invocations: u32,
    /// Workgroups per dispatch dimension.
    pub max_workgroups_per_dim: u32,
    /// Why the backend cannot use it, if so.
    pub unusable: Option<String>,
}

impl fmt::Display for AdapterReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} [{} / {}] driver: {}",
            self.name, self.backend, self.device_type, self.driver
        )?;
        writeln!(
            f,
            "    f64 (SHADER_F64): {}; storage buffers/stage {}; storage binding {} MiB; buffer {} MiB; invocations/workgroup {}; workgroups/dim {}",
            if self.f64 { "yes" } else { "no" },
            self.max_storage_buffers,
            self.max_storage_binding >> 20,
            self.max_buffer >> 20,
            self.max_invocations,
            self.max_workgroups_per_dim
        )?;
        if let Some(why) = &self.unusable {
            writeln!(f, "    not usable by hoopsim: {why}")?;
        }
        Ok(())
    }
}

/// A new headless instance over `backends`, or over WGPU_BACKEND when it is set (e.g.
/// `WGPU_BACKEND=vulkan`; `WGPU_BACKEND=metal` hides every adapter on Linux, which is how
/// tests check the no-adapter paths).
pub fn instance(backends: wgpu::Backends) -> wgpu::Instance {
    super::quiet::quiet_wayland_probe();
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: backends.with_env(),
        ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
    })
}

fn why_unusable(adapter: &wgpu::Adapter) -> Option<String> {
    let l = adapter.limits();
    let d = wgpu::DownlevelFlags::COMPUTE_SHADERS;
    if !adapter.get_downlevel_capabilities().flags.contains(d) {
        return Some("no compute shaders".into());
    }
    if l.max_storage_buffers_per_shader_stage < NEEDED_STORAGE_BUFFERS {
        return Some(format!(
            "{} storage buffers per stage, {} needed",
            l.max_storage_buffers_per_shader_stage, NEEDED_STORAGE_BUFFERS
        ));
    }
    if l.max_compute_invocations_per_workgroup < super::layout::RWG
        || l.max_compute_workgroup_size_x < super::layout::RWG
    {
        return Some(format!(
            "workgroups of {} invocations needed",
            super::layout::RWG
        ));
    }
    None
}

fn report(adapter: &wgpu::Adapter) -> AdapterReport {
    let info = adapter.get_info();
    let l = adapter.limits();
    AdapterReport {
        name: info.name.clone(),
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        driver: format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_string(),
        f64: adapter.features().contains(wgpu::Features::SHADER_F64),
        max_storage_buffers: l.max_storage_buffers_per_shader_stage,
        max_storage_binding: l.max_storage_buffer_binding_size,
        max_buffer: l.max_buffer_size,
        max_invocations: l.max_compute_invocations_per_workgroup,
        max_workgroups_per_dim: l.max_compute_workgroups_per_dimension,
        unusable: why_unusable(adapter),
    }
}

/// Preference of `auto`: discrete, integrated, virtual, other, CPU (software) last.
fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// GL last among equals: its compute path is the least direct.
fn is_gl(a: &wgpu::Adapter) -> bool {
    a.get_info().backend == wgpu::Backend::Gl
}

/// Every adapter found, and the index of the one `auto` picks (None: none usable).
pub fn survey() -> (Vec<AdapterReport>, Option<usize>) {
    let inst = instance(wgpu::Backends::all());
    let adapters = pollster::block_on(inst.enumerate_adapters(wgpu::Backends::all()));
    let reports: Vec<AdapterReport> = adapters.iter().map(report).collect();
    let pick = (0..adapters.len())
        .filter(|&i| reports[i].unusable.is_none())
        .min_by_key(|&i| {
            (
                rank(adapters[i].get_info().device_type),
                is_gl(&adapters[i]),
                i,
            )
        });
    (reports, pick)
}

/// The opened device.
pub struct GpuContext {
    /// Device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description.
    pub info: wgpu::AdapterInfo,
    /// Limits granted (the adapter's own).
    pub limits: wgpu::Limits,
}

impl GpuContext {
    /// Opens the adapter `auto` picks (see [`survey`]).
    pub fn new() -> Result<GpuContext, GpuError> {
        let mut why = Vec::new();
        let mut chosen = None;
        // Vulkan / Metal / DX12 first; GL is only enumerated when none of them is usable.
        for set in [wgpu::Backends::PRIMARY, wgpu::Backends::SECONDARY] {
            let inst = instance(set);
            let adapters = pollster::block_on(inst.enumerate_adapters(set.with_env()));
            let mut best: Option<(u8, usize)> = None;
            for (i, a) in adapters.iter().enumerate() {
                match why_unusable(a) {
                    Some(w) => why.push(format!("{}: {w}", a.get_info().name)),
                    None => {
                        let r = rank(a.get_info().device_type);
                        if best.is_none_or(|(b, _)| r < b) {
                            best = Some((r, i));
                        }
                    }
                }
            }
            if let Some((_, i)) = best {
                chosen = adapters.into_iter().nth(i);
                break;
            }
        }
        let Some(adapter) = chosen else {
            return Err(GpuError::NoAdapter(if why.is_empty() {
                "wgpu found no adapter (no Vulkan/Metal/DX12/GL driver; on Debian install mesa-vulkan-drivers libvulkan1 for lavapipe)".into()
            } else {
                format!("no adapter is usable ({})", why.join("; "))
            }));
        };
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hoopsim device"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(GpuContext {
            device,
            queue,
            info: adapter.get_info(),
            limits,
        })
    }

    /// Whether the device is a software rasteriser on the host CPU (lavapipe, llvmpipe,
    /// WARP): correct but slower than the CPU backend, so `auto` does not take it.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// "name (backend)" for reports.
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.info.name, self.info.backend)
    }

    /// Runs `f` inside a validation error scope, turning a wgpu error into [`GpuError`]
    /// instead of the default panic.
    pub fn checked<R>(&self, what: &str, f: impl FnOnce() -> R) -> Result<R, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let r = f();
        match pollster::block_on(scope.pop()) {
            None => Ok(r),
            Some(e) => Err(GpuError::Validation {
                what: what.to_string(),
                message: e.to_string(),
            }),
        }
    }
}

/// The text of `hoopsim info`: every adapter and the one `auto` picks.
pub fn info_report() -> String {
    let (reports, pick) = survey();
    let mut s = String::new();
    if reports.is_empty() {
        s += "no GPU adapter found (on Debian: apt-get install mesa-vulkan-drivers libvulkan1 for lavapipe)\n";
    }
    for (i, r) in reports.iter().enumerate() {
        s += &format!("adapter {i}: {r}");
    }
    match pick {
        Some(i) if reports[i].device_type == "Cpu" => {
            s += &format!(
                "auto picks the CPU backend: the best adapter, {i}: {} ({}), is a software rasteriser, slower than the CPU backend (--backend gpu uses it)\n",
                reports[i].name, reports[i].backend
            );
        }
        Some(i) => {
            s += &format!(
                "auto picks adapter {i}: {} ({})\n",
                reports[i].name, reports[i].backend
            );
        }
        None => s += "auto picks the CPU backend (no usable adapter)\n",
    }
    s
}
