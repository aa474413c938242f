//! The GPU path: wgpu (Vulkan or GL, headless) running one WGSL kernel per
//! stage of [`crate::step::stages`], the same stages and the same f32
//! arithmetic as [`crate::cpu::CpuSolver`].
//!
//! A step writes its [`crate::model::StepParams`], encodes every stage into one
//! command encoder and submits it; it never waits. Only [`Solver::particles`],
//! [`Solver::nodes`], [`Solver::take_tally`] (and [`GpuSolver::stage_timings`])
//! read back, and `particles()` is where a particle fault found by `g2p`
//! surfaces.

pub mod buffers;
pub mod context;
pub mod kernels;

pub use context::{format_adapters, list_adapters, AdapterSummary, AtomicsMode, BackendChoice, GpuContext, GpuOptions};

use crate::cpu::ContactTally;
use crate::model::{Model, Particle, MAX_FIELDS};
use crate::solver::{Solver, SolverError};
use crate::step::{stages, Stage};
use buffers::{read_buffer, read_buffers, GpuBuffers, NO_FAULT, STATUS_WORDS, TALLY_WORDS};
use kernels::{dispatch_size, stage_kernel, KernelSpec, Threads};
use std::sync::Arc;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found: wanted {wanted}; available: {}", if available.is_empty() { "none (no Vulkan or GL driver answered; install a driver, or Mesa's lavapipe / llvmpipe for a software adapter)".to_string() } else { format!("\n  {}", available.join("\n  ")) })]
    NoAdapter { wanted: String, available: Vec<String> },
    #[error("adapter {adapter} lacks {feature}: {hint}")]
    MissingFeature { adapter: String, feature: String, hint: String },
    #[error("GPU device error: {0}")]
    Device(String),
    #[error("kernel {kernel} failed to build: {message}")]
    Shader { kernel: String, message: String },
    #[error("not supported on the GPU path: {0}")]
    Unsupported(String),
    #[error("bad GPU option: {0}")]
    Options(String),
}

impl From<GpuError> for SolverError {
    fn from(e: GpuError) -> SolverError {
        SolverError::Gpu(e.to_string())
    }
}

/// One stage of the step list, ready to dispatch.
struct Planned {
    stage: Stage,
    pipeline: wgpu::ComputePipeline,
    groups: (u32, u32),
}

struct Timestamps {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    /// Stage names of the last step that wrote queries.
    names: Vec<&'static str>,
    period_ns: f32,
}

pub struct GpuSolver {
    ctx: Arc<GpuContext>,
    model: Model,
    buffers: GpuBuffers,
    /// The step's stages in order, then any extra stage `run_stage` was asked for.
    plan: Vec<Planned>,
    n_step: usize,
    step: u64,
    /// Steps done at the last fault check that found none.
    checked: u64,
    /// An error from `run_stage`, which cannot return one; reported next.
    pending: Option<GpuError>,
    timestamps: Option<Timestamps>,
}

impl GpuSolver {
    /// Open a device as `opts` asks and upload the model.
    pub fn new(model: &Model, opts: &GpuOptions) -> Result<GpuSolver, GpuError> {
        let ctx = Arc::new(GpuContext::new(opts)?);
        GpuSolver::with_context(ctx, model)
    }

    /// A solver on an open device; pipelines built for earlier solvers on it
    /// are reused.
    pub fn with_context(ctx: Arc<GpuContext>, model: &Model) -> Result<GpuSolver, GpuError> {
        let limits = ctx.device.limits();
        let layout = ctx.kernels.lock().unwrap_or_else(|e| e.into_inner()).layout.clone();
        let buffers = GpuBuffers::new(&ctx.device, &limits, &layout, model)?;
        let mut s = GpuSolver { ctx, model: model.clone(), buffers, plan: Vec::new(), n_step: 0, step: 0, checked: 0, pending: None, timestamps: None };
        for stage in stages(&model.config) {
            if let Some(p) = s.plan_stage(stage)? {
                s.plan.push(p);
            }
        }
        s.n_step = s.plan.len();
        if s.ctx.timestamps {
            let count = (2 * s.plan.len()).max(2) as u32;
            let queries = s.ctx.device.create_query_set(&wgpu::QuerySetDescriptor { label: Some("stage timestamps"), ty: wgpu::QueryType::Timestamp, count });
            let resolve = s.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamp resolve"),
                size: count as u64 * 8,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            s.timestamps = Some(Timestamps { queries, resolve, names: Vec::new(), period_ns: s.ctx.queue.get_timestamp_period() });
        }
        s.ctx.check()?;
        Ok(s)
    }

    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    fn threads(&self, t: Threads) -> u32 {
        let p = &self.model.params;
        match t {
            Threads::Particles => p.n_particles,
            Threads::Nodes => p.n_nodes,
            Threads::NodeFields => p.n_nodes * p.n_fields,
            Threads::NodeWords => self.buffers.node_words as u32,
        }
    }

    fn plan_stage(&self, stage: Stage) -> Result<Option<Planned>, GpuError> {
        let Some(spec): Option<KernelSpec> = stage_kernel(stage, &self.model.config) else { return Ok(None) };
        let pipeline = self.ctx.kernels.lock().unwrap_or_else(|e| e.into_inner()).pipeline(&self.ctx.device, self.ctx.atomics, &spec)?;
        let max_dim = self.ctx.device.limits().max_compute_workgroups_per_dimension;
        let groups = dispatch_size(self.threads(spec.threads), max_dim)?;
        Ok(Some(Planned { stage, pipeline, groups }))
    }

    fn encode(&self, encoder: &mut wgpu::CommandEncoder, planned: &[&Planned], timed: bool) {
        for (i, p) in planned.iter().enumerate() {
            if p.groups.0 == 0 {
                continue;
            }
            let timestamp_writes = match (&self.timestamps, timed) {
                (Some(t), true) => Some(wgpu::ComputePassTimestampWrites {
                    query_set: &t.queries,
                    beginning_of_pass_write_index: Some(2 * i as u32),
                    end_of_pass_write_index: Some(2 * i as u32 + 1),
                }),
                _ => None,
            };
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(p.stage.name()), timestamp_writes });
            pass.set_pipeline(&p.pipeline);
            pass.set_bind_group(0, &self.buffers.bind_group, &[]);
            pass.dispatch_workgroups(p.groups.0, p.groups.1, 1);
        }
    }

    fn check(&mut self) -> Result<(), SolverError> {
        if let Some(e) = self.pending.take() {
            return Err(e.into());
        }
        self.ctx.check().map_err(SolverError::from)
    }

    /// GPU time of each stage of the last whole step, in seconds, where the
    /// adapter has timestamp queries and `GpuOptions::timestamps` asked for
    /// them (`None` otherwise). Waits for the GPU.
    pub fn stage_timings(&mut self) -> Result<Option<Vec<(&'static str, f64)>>, SolverError> {
        let Some(t) = &self.timestamps else { return Ok(None) };
        if t.names.is_empty() {
            return Ok(Some(Vec::new()));
        }
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &t.resolve, t.names.len() as u64 * 16)?;
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        let out = t.names.iter().enumerate().map(|(i, n)| (*n, ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * t.period_ns as f64 * 1e-9)).collect();
        Ok(Some(out))
    }

    /// Wait until the GPU has finished everything submitted so far.
    pub fn finish(&mut self) -> Result<(), SolverError> {
        self.ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| SolverError::Gpu(format!("waiting for the GPU: {e}")))?;
        self.check()
    }
}

impl Solver for GpuSolver {
    fn adapter(&self) -> Option<String> {
        Some(self.ctx.info.name.clone())
    }

    fn backend(&self) -> String {
        self.ctx.describe()
    }

    fn set_time(&mut self, time: f64) {
        self.buffers.write_step(&self.ctx.queue, &self.model.step_params(time));
    }

    fn run_stage(&mut self, stage: Stage) {
        let planned = match self.plan.iter().position(|p| p.stage == stage) {
            Some(i) => i,
            None => match self.plan_stage(stage) {
                Ok(Some(p)) => {
                    self.plan.push(p);
                    self.plan.len() - 1
                }
                Ok(None) => return,
                Err(e) => {
                    self.pending.get_or_insert(e);
                    return;
                }
            },
        };
        let mut encoder = self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(stage.name()) });
        self.encode(&mut encoder, &[&self.plan[planned]], false);
        self.ctx.queue.submit([encoder.finish()]);
    }

    fn step(&mut self) -> Result<(), SolverError> {
        self.check()?;
        self.set_time(self.step as f64 * self.model.dt);
        let mut encoder = self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("step") });
        {
            // The step's stages are the first `n_step` entries of the plan, in order.
            let planned: Vec<&Planned> = self.plan[..self.n_step].iter().collect();
            self.encode(&mut encoder, &planned, true);
            if let Some(t) = &self.timestamps {
                let n = 2 * planned.len() as u32;
                if n > 0 {
                    encoder.resolve_query_set(&t.queries, 0..n, &t.resolve, 0);
                }
            }
        }
        if let Some(t) = &mut self.timestamps {
            t.names = self.plan[..self.n_step].iter().map(|p| p.stage.name()).collect();
        }
        self.ctx.queue.submit([encoder.finish()]);
        self.step += 1;
        // Reclaim finished submissions without waiting for the rest.
        if self.step.is_multiple_of(32) {
            let _ = self.ctx.device.poll(wgpu::PollType::Poll);
        }
        self.check()
    }

    fn steps_done(&self) -> u64 {
        self.step
    }

    fn particles(&mut self) -> Result<Vec<Particle>, SolverError> {
        self.check()?;
        let n = self.buffers.n_particles as u64 * std::mem::size_of::<Particle>() as u64;
        let out = read_buffers(&self.ctx.device, &self.ctx.queue, &[(&self.buffers.particles, n), (&self.buffers.status, (STATUS_WORDS * 4) as u64)])?;
        let particles: Vec<Particle> = bytemuck::pod_collect_to_vec(&out[0]);
        let status: Vec<u32> = bytemuck::pod_collect_to_vec(&out[1]);
        self.check()?;
        let bad = status[0];
        if bad != NO_FAULT {
            let p = particles.get(bad as usize).copied().unwrap_or_default();
            return Err(SolverError::fault(&self.model, self.checked + 1, self.step, bad, &p));
        }
        self.checked = self.step;
        Ok(particles)
    }

    fn nodes(&mut self) -> Result<Vec<f32>, SolverError> {
        self.check()?;
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &self.buffers.nodes, (self.buffers.node_words * 4) as u64)?;
        self.check()?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    fn take_tally(&mut self) -> Result<ContactTally, SolverError> {
        self.check()?;
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &self.buffers.tally, (TALLY_WORDS * 4) as u64)?;
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes);
        self.ctx.queue.write_buffer(&self.buffers.tally, 0, bytemuck::cast_slice(&[0u32; TALLY_WORDS]));
        let mut t = ContactTally { contact_nodes: words[0] as u64, no_normal_nodes: words[1] as u64, ..Default::default() };
        for f in 0..MAX_FIELDS {
            t.reaction[f] = [f32::from_bits(words[2 + 2 * f]) as f64, f32::from_bits(words[3 + 2 * f]) as f64];
        }
        self.check()?;
        Ok(t)
    }
}

// The driver may move a solver to another thread.
const _: fn() = || {
    fn send<T: Send>() {}
    send::<GpuSolver>();
    send::<Arc<GpuContext>>();
};

/// For tests: a device context, or `None` to skip. In CI (`CI` set) a missing
/// adapter or an adapter that cannot do what `opts` asks is an error that fails
/// the test; on a developer machine without one the test skips, loudly.
pub fn test_adapter_or_skip(opts: &GpuOptions) -> Option<Arc<GpuContext>> {
    match GpuContext::new(opts) {
        Ok(c) => Some(Arc::new(c)),
        Err(e) => {
            if std::env::var_os("CI").is_some() {
                panic!("CI is set, so a GPU adapter is required (lavapipe: apt-get install mesa-vulkan-drivers), but: {e}");
            }
            eprintln!("\n*** SKIPPING GPU TEST: {e}\n*** (set CI=1 to make this a failure)\n");
            None
        }
    }
}
