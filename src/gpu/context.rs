//! Instance, adapter choice and device: Vulkan and GL backends, hardware GPUs
//! before software ones, an optional name filter, the adapter's own limits, and
//! float atomics when the adapter has them.

use super::kernels::KernelCache;
use super::GpuError;
use std::fmt;
use std::sync::{Arc, Mutex};

/// Storage buffers the kernels bind per shader stage (see gpu::buffers).
pub const STORAGE_BUFFERS_NEEDED: u32 = 11;

/// How the scatters add into the node buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AtomicsMode {
    /// Native f32 atomics where the adapter has SHADER_FLOAT32_ATOMIC, else CAS.
    #[default]
    Auto,
    /// `atomicAdd` on `atomic<f32>`; an error where the adapter lacks it.
    Native,
    /// Compare-exchange loops on `atomic<u32>` (works everywhere).
    Cas,
}

impl AtomicsMode {
    pub fn name(self) -> &'static str {
        match self {
            AtomicsMode::Auto => "auto",
            AtomicsMode::Native => "native",
            AtomicsMode::Cas => "cas",
        }
    }
}

impl std::str::FromStr for AtomicsMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(AtomicsMode::Auto),
            "native" => Ok(AtomicsMode::Native),
            "cas" => Ok(AtomicsMode::Cas),
            other => Err(format!("unknown atomics mode '{other}': use auto, native or cas")),
        }
    }
}

/// Which graphics APIs to look for adapters on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// Vulkan and GL (Vulkan preferred for the same kind of device).
    #[default]
    Any,
    Vulkan,
    Gl,
}

impl BackendChoice {
    pub fn backends(self) -> wgpu::Backends {
        match self {
            BackendChoice::Any => wgpu::Backends::VULKAN | wgpu::Backends::GL,
            BackendChoice::Vulkan => wgpu::Backends::VULKAN,
            BackendChoice::Gl => wgpu::Backends::GL,
        }
    }
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "any" | "auto" => Ok(BackendChoice::Any),
            "vulkan" | "vk" => Ok(BackendChoice::Vulkan),
            "gl" | "gles" | "opengl" => Ok(BackendChoice::Gl),
            other => Err(format!("unknown backend '{other}': use any, vulkan or gl")),
        }
    }
}

/// How to pick and set up the device.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// Keep only adapters whose name contains this (case-insensitive).
    pub adapter: Option<String>,
    pub backend: BackendChoice,
    pub atomics: AtomicsMode,
    /// Per-stage GPU timings through timestamp queries, where the adapter has them.
    pub timestamps: bool,
}

impl GpuOptions {
    /// Defaults overridden by `MMPM_ADAPTER` (name substring), `MMPM_BACKEND`
    /// (any, vulkan, gl) and `MMPM_ATOMICS` (auto, native, cas).
    pub fn from_env() -> Result<GpuOptions, GpuError> {
        let mut o = GpuOptions::default();
        if let Ok(a) = std::env::var("MMPM_ADAPTER") {
            if !a.is_empty() {
                o.adapter = Some(a);
            }
        }
        if let Ok(b) = std::env::var("MMPM_BACKEND") {
            o.backend = b.parse().map_err(GpuError::Options)?;
        }
        if let Ok(m) = std::env::var("MMPM_ATOMICS") {
            o.atomics = m.parse().map_err(GpuError::Options)?;
        }
        Ok(o)
    }
}

/// One adapter as `mmpm adapters` lists it.
#[derive(Debug, Clone)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub compute: bool,
    pub float32_atomics: bool,
    pub int64_atomics: bool,
    pub subgroups: bool,
    pub timestamp_queries: bool,
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let yes = |b: bool| if b { "yes" } else { "no" };
        write!(
            f,
            "{} ({}, {}{}): compute {}, float32 atomics {}, int64 atomics {}, subgroups {}, timestamp queries {}",
            self.name,
            self.backend,
            self.device_type,
            if self.driver.is_empty() {
                String::new()
            } else {
                format!(", driver {}", self.driver)
            },
            yes(self.compute),
            yes(self.float32_atomics),
            yes(self.int64_atomics),
            yes(self.subgroups),
            yes(self.timestamp_queries),
        )
    }
}

fn backend_name(b: wgpu::Backend) -> &'static str {
    match b {
        wgpu::Backend::Vulkan => "Vulkan",
        wgpu::Backend::Gl => "GL",
        wgpu::Backend::Metal => "Metal",
        wgpu::Backend::Dx12 => "DX12",
        wgpu::Backend::BrowserWebGpu => "WebGPU",
        wgpu::Backend::Noop => "noop",
    }
}

fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete GPU",
        wgpu::DeviceType::IntegratedGpu => "integrated GPU",
        wgpu::DeviceType::VirtualGpu => "virtual GPU",
        wgpu::DeviceType::Cpu => "CPU (software)",
        wgpu::DeviceType::Other => "other",
    }
}

fn summarize(a: &wgpu::Adapter) -> AdapterSummary {
    let info = a.get_info();
    let f = a.features();
    AdapterSummary {
        name: info.name.clone(),
        backend: backend_name(info.backend).to_string(),
        device_type: device_type_name(info.device_type).to_string(),
        driver: [info.driver.as_str(), info.driver_info.as_str()]
            .iter()
            .filter(|s| !s.is_empty())
            .cloned()
            .collect::<Vec<_>>()
            .join(" "),
        compute: has_compute(a),
        float32_atomics: f.contains(wgpu::Features::SHADER_FLOAT32_ATOMIC),
        int64_atomics: f.intersects(wgpu::Features::SHADER_INT64_ATOMIC_MIN_MAX | wgpu::Features::SHADER_INT64_ATOMIC_ALL_OPS),
        subgroups: f.contains(wgpu::Features::SUBGROUP),
        timestamp_queries: f.contains(wgpu::Features::TIMESTAMP_QUERY),
    }
}

fn has_compute(a: &wgpu::Adapter) -> bool {
    a.get_downlevel_capabilities().flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
}

fn new_instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends;
    // No validation layers or debug labels unless WGPU_DEBUG/WGPU_VALIDATION ask.
    desc.flags = wgpu::InstanceFlags::empty().with_env();
    wgpu::Instance::new(desc)
}

fn enumerate(backend: BackendChoice) -> (wgpu::Instance, Vec<wgpu::Adapter>) {
    let instance = new_instance(backend.backends());
    let adapters = pollster::block_on(instance.enumerate_adapters(backend.backends()));
    (instance, adapters)
}

/// Every adapter on Vulkan and GL, for `mmpm adapters`.
pub fn list_adapters() -> Vec<AdapterSummary> {
    let (_instance, adapters) = enumerate(BackendChoice::Any);
    adapters.iter().map(summarize).collect()
}

/// The adapter list as `mmpm adapters` prints it, one per line.
pub fn format_adapters() -> String {
    let list = list_adapters();
    if list.is_empty() {
        return "no Vulkan or GL adapter found (install a driver, or Mesa's lavapipe/llvmpipe for a software one)\n".into();
    }
    list.iter().enumerate().map(|(i, a)| format!("[{i}] {a}\n")).collect()
}

/// Lower is better: hardware first, then software; Vulkan before GL.
fn rank(a: &wgpu::Adapter) -> (u32, u32) {
    let info = a.get_info();
    let t = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    let b = match info.backend {
        wgpu::Backend::Vulkan => 0,
        _ => 1,
    };
    (t, b)
}

/// Errors the device reports outside an error scope, kept for the next check
/// instead of wgpu's default handler, which panics.
#[derive(Clone, Default)]
pub(crate) struct ErrorSink(Arc<Mutex<Vec<String>>>);

impl ErrorSink {
    pub(crate) fn take(&self) -> Vec<String> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
    fn push(&self, s: String) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(s);
    }
}

/// A device and queue on the chosen adapter, with the atomics mode resolved.
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// `Native` or `Cas`, never `Auto`.
    pub atomics: AtomicsMode,
    pub timestamps: bool,
    pub(crate) errors: ErrorSink,
    /// Modules and pipelines built on this device, shared by its solvers.
    pub(crate) kernels: Mutex<KernelCache>,
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.info.name)
            .field("backend", &self.info.backend)
            .field("atomics", &self.atomics)
            .finish()
    }
}

impl GpuContext {
    /// The best adapter `opts` allows: hardware first, then a software one.
    pub fn new(opts: &GpuOptions) -> Result<GpuContext, GpuError> {
        GpuContext::open(opts, false)
    }

    /// As [`GpuContext::new`], but never a software adapter (lavapipe,
    /// llvmpipe, any `DeviceType::Cpu`): `--backend auto`'s choice.
    pub fn new_hardware(opts: &GpuOptions) -> Result<GpuContext, GpuError> {
        GpuContext::open(opts, true)
    }

    fn open(opts: &GpuOptions, hardware_only: bool) -> Result<GpuContext, GpuError> {
        let (instance, adapters) = enumerate(opts.backend);
        let available: Vec<String> = adapters.iter().map(|a| summarize(a).to_string()).collect();
        let wanted = || {
            let mut w = match opts.backend {
                BackendChoice::Any => "a Vulkan or GL adapter with compute shaders".to_string(),
                BackendChoice::Vulkan => "a Vulkan adapter".to_string(),
                BackendChoice::Gl => "a GL adapter with compute shaders".to_string(),
            };
            if let Some(n) = &opts.adapter {
                w += &format!(" whose name contains '{n}'");
            }
            if hardware_only {
                w += " on a hardware GPU (not a software rasteriser)";
            }
            w
        };
        let filter = opts.adapter.as_ref().map(|s| s.to_lowercase());
        let mut candidates: Vec<wgpu::Adapter> = adapters
            .into_iter()
            .filter(has_compute)
            .filter(|a| filter.as_ref().is_none_or(|f| a.get_info().name.to_lowercase().contains(f)))
            .filter(|a| !hardware_only || a.get_info().device_type != wgpu::DeviceType::Cpu)
            .collect();
        if opts.atomics == AtomicsMode::Native && candidates.iter().any(|a| a.features().contains(wgpu::Features::SHADER_FLOAT32_ATOMIC)) {
            candidates.retain(|a| a.features().contains(wgpu::Features::SHADER_FLOAT32_ATOMIC));
        }
        candidates.sort_by_key(rank);
        let Some(adapter) = candidates.into_iter().next() else {
            return Err(GpuError::NoAdapter { wanted: wanted(), available });
        };
        let info = adapter.get_info();
        let features = adapter.features();
        let float_atomics = features.contains(wgpu::Features::SHADER_FLOAT32_ATOMIC);
        let atomics = match opts.atomics {
            AtomicsMode::Auto => {
                if float_atomics {
                    AtomicsMode::Native
                } else {
                    AtomicsMode::Cas
                }
            }
            AtomicsMode::Native if !float_atomics => {
                return Err(GpuError::MissingFeature {
                    adapter: format!("{} ({})", info.name, backend_name(info.backend)),
                    feature: "SHADER_FLOAT32_ATOMIC".into(),
                    hint: "use the CAS fallback (atomics = cas / MMPM_ATOMICS=cas) or auto".into(),
                });
            }
            m => m,
        };
        let timestamps = opts.timestamps && features.contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut required_features = wgpu::Features::empty();
        if atomics == AtomicsMode::Native {
            required_features |= wgpu::Features::SHADER_FLOAT32_ATOMIC;
        }
        if timestamps {
            required_features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        // Group 0 binds ten storage buffers (3–11, 13), `contact_args` and `region_args` an eleventh (gpu::buffers).
        let storage = adapter.limits().max_storage_buffers_per_shader_stage;
        if storage < STORAGE_BUFFERS_NEEDED {
            return Err(GpuError::Unsupported(format!(
                "{} ({}) binds {storage} storage buffers per shader stage; the kernels need {STORAGE_BUFFERS_NEEDED}",
                info.name,
                backend_name(info.backend)
            )));
        }
        let desc = wgpu::DeviceDescriptor {
            label: Some("mmpm"),
            required_features,
            required_limits: adapter.limits(),
            memory_hints: wgpu::MemoryHints::Performance,
            ..Default::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&desc))
            .map_err(|e| GpuError::Device(format!("cannot open a device on {} ({}): {e}", info.name, backend_name(info.backend))))?;
        let errors = ErrorSink::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| sink.push(e.to_string())));
        let lost = errors.clone();
        device.set_device_lost_callback(move |reason, msg| lost.push(format!("device lost ({reason:?}): {msg}")));
        let kernels = Mutex::new(KernelCache::new(&device, atomics));
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            info,
            atomics,
            timestamps,
            errors,
            kernels,
        })
    }

    /// "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, CPU (software)), native f32 atomics"
    pub fn describe(&self) -> String {
        let mode = match self.atomics {
            AtomicsMode::Native => "native f32 atomics",
            _ => "CAS atomics",
        };
        format!(
            "{} ({}, {}), {mode}",
            self.info.name,
            backend_name(self.info.backend),
            device_type_name(self.info.device_type)
        )
    }

    /// Pipelines built on this device so far (one per distinct kernel and constants).
    pub fn pipelines_built(&self) -> usize {
        self.kernels.lock().unwrap_or_else(|e| e.into_inner()).n_pipelines()
    }

    /// A software rasteriser (lavapipe, llvmpipe, SwiftShader) rather than a GPU.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    pub fn is_gl(&self) -> bool {
        self.info.backend == wgpu::Backend::Gl
    }

    /// Device errors since the last call, as one message.
    pub(crate) fn check(&self) -> Result<(), GpuError> {
        let errs = self.errors.take();
        if errs.is_empty() {
            Ok(())
        } else {
            Err(GpuError::Device(errs.join("\n")))
        }
    }
}
