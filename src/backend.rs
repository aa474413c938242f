//! Which path runs a model, and the one place a solver is opened: the CLI, the
//! benchmarks and the study all go through [`open_solver`] or [`Device::solver`].

use crate::cpu::CpuSolver;
use crate::gpu::{AtomicsMode, GpuContext, GpuError, GpuOptions, GpuSolver};
use crate::model::Model;
use crate::solver::Solver;
use std::sync::Arc;

/// The path a run asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// A hardware GPU, else the CPU path (a software adapter only with `Gpu`).
    #[default]
    Auto,
    Gpu,
    Cpu,
}

/// A backend and how to pick the GPU adapter (name filter, atomics mode).
#[derive(Debug, Clone, Default)]
pub struct BackendOptions {
    pub backend: Backend,
    pub gpu: GpuOptions,
}

/// An opened path that solvers are made on: the CPU path, or a GPU device whose
/// pipelines are shared by every solver opened on it.
#[derive(Debug, Clone)]
pub enum Device {
    /// The CPU reference path on rayon's global pool; `stage_timers` turns on
    /// its per-stage wall-clock timers (two `Instant::now()` per stage).
    Cpu {
        stage_timers: bool,
    },
    Gpu(Arc<GpuContext>),
}

impl Device {
    pub const CPU: Device = Device::Cpu { stage_timers: false };

    /// A GPU device as `opts` picks it.
    pub fn gpu(opts: &GpuOptions) -> Result<Device, GpuError> {
        Ok(Device::Gpu(Arc::new(GpuContext::new(opts)?)))
    }

    /// "cpu" or "gpu", for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Device::Cpu { .. } => "cpu",
            Device::Gpu(_) => "gpu",
        }
    }

    /// A solver for `model` on this device.
    pub fn solver(&self, model: &Model) -> Result<Box<dyn Solver>, GpuError> {
        match self {
            Device::Cpu { stage_timers } => {
                let mut s = CpuSolver::new(model);
                if *stage_timers {
                    s.enable_timings();
                }
                Ok(Box::new(s))
            }
            Device::Gpu(ctx) => Ok(Box::new(GpuSolver::with_context(ctx.clone(), model)?)),
        }
    }
}

/// What [`open_solver`] took, and for `auto` why (a line for the user).
#[derive(Debug, Clone)]
pub struct Opened {
    pub device: Device,
    pub note: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error("--backend gpu: {0}")]
    Gpu(GpuError),
    /// `auto` falls back to the CPU path only when nothing about the GPU was asked for.
    #[error("--backend auto with --adapter/--atomics: {0}")]
    AutoWithGpuOptions(GpuError),
}

/// The solver `opts` asks for. `auto` takes a hardware GPU, else the CPU path
/// (faster here than a software adapter such as lavapipe or llvmpipe, which only
/// `gpu` takes), and says which it took and why; with an adapter or atomics mode
/// named it asks for a GPU, software adapters included, and does not fall back.
pub fn open_solver(model: &Model, opts: &BackendOptions) -> Result<(Box<dyn Solver>, Opened), OpenError> {
    let on_gpu = |hardware_only: bool| -> Result<(Box<dyn Solver>, Device), GpuError> {
        let ctx = if hardware_only {
            GpuContext::new_hardware(&opts.gpu)?
        } else {
            GpuContext::new(&opts.gpu)?
        };
        let device = Device::Gpu(Arc::new(ctx));
        Ok((device.solver(model)?, device))
    };
    let opened = |solver, device, note| Ok((solver, Opened { device, note }));
    let took = |device: &Device, why: &str| {
        let Device::Gpu(ctx) = device else {
            unreachable!("on_gpu opens a GPU device")
        };
        let kind = if ctx.is_software() { "software adapter" } else { "hardware GPU" };
        format!("backend auto: took the {kind} {}{why}", ctx.describe())
    };
    let gpu_named = opts.gpu.adapter.is_some() || opts.gpu.atomics != AtomicsMode::Auto;
    match opts.backend {
        Backend::Cpu => opened(Device::CPU.solver(model).expect("the CPU path takes every model"), Device::CPU, None),
        Backend::Gpu => {
            let (solver, device) = on_gpu(false).map_err(OpenError::Gpu)?;
            opened(solver, device, None)
        }
        Backend::Auto if gpu_named => {
            let (solver, device) = on_gpu(false).map_err(OpenError::AutoWithGpuOptions)?;
            let note = took(&device, " (--adapter/--atomics ask for a GPU)");
            opened(solver, device, Some(note))
        }
        Backend::Auto => match on_gpu(true) {
            Ok((solver, device)) => {
                let note = took(&device, "");
                opened(solver, device, Some(note))
            }
            Err(e) => {
                let why = match &e {
                    GpuError::NoAdapter { available, .. } if available.is_empty() => "no GPU adapter found".to_string(),
                    GpuError::NoAdapter { available, .. } => {
                        let mut names: Vec<&str> = available.iter().map(|a| a.split(" (").next().unwrap_or_default()).collect();
                        names.dedup();
                        format!(
                            "no hardware GPU among the adapters found ({}); a software adapter is slower than the CPU path (--backend gpu takes one)",
                            names.join(", ")
                        )
                    }
                    e => format!("the hardware GPU could not be used ({e})"),
                };
                let note = format!("backend auto: took the CPU path: {why}");
                opened(Device::CPU.solver(model).expect("the CPU path takes every model"), Device::CPU, Some(note))
            }
        },
    }
}
