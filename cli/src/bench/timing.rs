//! One measurement ([`bench_solver`]):
//! 1. `warmup` steps, then a readback (`particles()`) so that nothing queued
//!    before the clock starts is timed;
//! 2. `repeats` rounds of `steps` steps, each round ended by one readback
//!    (`particles()`, which on the GPU waits for the queue); the clock runs
//!    from the first `step()` to the end of that readback, and the best
//!    round is reported. Nothing in between waits on the GPU: `step()` only
//!    encodes and submits;
//! 3. outside the clock: the node buffer once (active nodes: nodes with
//!    mass > 0 in any field), and the per-stage breakdown. On the CPU path the
//!    stage timers (`Device::Cpu { stage_timers: true }`) run during the timed
//!    rounds (two `Instant::now()` per stage); on the GPU, where the context has
//!    timestamp queries, a few extra steps each followed by
//!    [`Solver::stage_timings`] (which waits), averaged. Timestamp writes are
//!    encoded in the timed steps too (the solver writes them into every step).

use super::BenchError;
use crate::common::Backends;
use mmpm::backend::Device;
use mmpm::gpu::{list_adapters, AtomicsMode, BackendChoice, GpuContext, GpuOptions};
use mmpm::model::Model;
use mmpm::solver::Solver;
use mmpm::SolverError;
use std::sync::Arc;
use std::time::Instant;

/// Where a benchmark runs.
#[derive(Clone)]
pub enum Target {
    /// The CPU reference path on rayon's global pool.
    Cpu,
    /// GPU solvers on a device context (pipelines shared between sizes): the
    /// timed steps on `ctx`, the per-stage breakdown on `stage_ctx`, a second
    /// context on the same adapter with timestamp queries on (where it has
    /// them), so that the timed steps write no timestamps.
    Gpu { ctx: Arc<GpuContext>, stage_ctx: Option<Arc<GpuContext>> },
}

impl Target {
    /// A GPU target timed on `ctx`; the breakdown too when `ctx` has timestamps.
    pub fn gpu(ctx: Arc<GpuContext>) -> Target {
        let stage_ctx = ctx.timestamps.then(|| ctx.clone());
        Target::Gpu { ctx, stage_ctx }
    }

    /// A short name for tables and chart legends: "cpu (2 threads)", "llvmpipe Vulkan".
    pub fn label(&self) -> String {
        match self {
            Target::Cpu => format!("cpu ({} threads)", rayon::current_num_threads()),
            Target::Gpu { ctx: c, .. } => {
                let name = c.info.name.split(" (").next().unwrap_or(&c.info.name);
                format!("{name} {:?}", c.info.backend)
            }
        }
    }
}

/// The CPU path and/or each GPU adapter on `api` (per adapter and graphics
/// API: Vulkan and GL drivers for one device are separate adapters), whose
/// name contains `adapter` (case-insensitive): a context for the
/// timed steps and, with `timestamps` and where the adapter has timestamp
/// queries, a second one for the per-stage breakdown. Adapters that cannot run
/// the kernels are left out with a note in the second list.
pub fn open_targets(
    select: Backends,
    adapter: Option<&str>,
    api: BackendChoice,
    atomics: AtomicsMode,
    timestamps: bool,
) -> Result<(Vec<Target>, Vec<String>), BenchError> {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    if select.cpu() {
        out.push(Target::Cpu);
    }
    if !select.gpu() {
        return Ok((out, notes));
    }
    let filter = adapter.map(|s| s.to_lowercase());
    let mut seen = Vec::new();
    for a in list_adapters() {
        if !a.compute || filter.as_ref().is_some_and(|f| !a.name.to_lowercase().contains(f)) {
            continue;
        }
        let backend = match a.backend.as_str() {
            "Vulkan" => BackendChoice::Vulkan,
            "GL" => BackendChoice::Gl,
            _ => continue,
        };
        if api != BackendChoice::Any && api != backend {
            continue;
        }
        if seen.contains(&(a.name.clone(), a.backend.clone())) {
            continue;
        }
        seen.push((a.name.clone(), a.backend.clone()));
        let opts = GpuOptions {
            adapter: Some(a.name.clone()),
            backend,
            atomics,
            timestamps: false,
        };
        match GpuContext::new(&opts) {
            Ok(c) => {
                let stage_ctx = if timestamps && a.timestamp_queries {
                    match GpuContext::new(&GpuOptions { timestamps: true, ..opts }) {
                        Ok(t) => Some(Arc::new(t)),
                        Err(e) => {
                            notes.push(format!("{} ({}): no per-stage breakdown: {e}", a.name, a.backend));
                            None
                        }
                    }
                } else {
                    None
                };
                out.push(Target::Gpu { ctx: Arc::new(c), stage_ctx })
            }
            Err(e) => notes.push(format!("left out {} ({}): {e}", a.name, a.backend)),
        }
    }
    if !select.cpu() && out.is_empty() {
        let wanted = adapter.map_or("any GPU adapter".to_string(), |n| format!("an adapter whose name contains '{n}'"));
        let why = if notes.is_empty() {
            "none found (mmpm adapters lists them)".to_string()
        } else {
            notes.join("; ")
        };
        return Err(BenchError::Options(format!("--backend gpu: wanted {wanted}: {why}")));
    }
    Ok((out, notes))
}

/// How long to measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchOptions {
    /// Steps per timed round.
    pub steps: u64,
    /// Untimed steps first (pipelines, caches, page faults).
    pub warmup: u64,
    /// Timed rounds; the fastest is reported (others may load the machine).
    pub repeats: usize,
    /// GPU: extra steps, each followed by a timestamp readback, for the
    /// per-stage breakdown (0: none).
    pub profile_steps: u64,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            steps: 40,
            warmup: 5,
            repeats: 1,
            profile_steps: 5,
        }
    }
}

/// Seconds per step of each stage, in step order.
pub type StageTimes = Vec<(&'static str, f64)>;

/// Where a per-stage breakdown came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageSource {
    /// Wall-clock timers around each stage on the CPU path.
    CpuTimers,
    /// GPU timestamp queries at the start and end of each stage's pass.
    GpuTimestamps,
    /// Not available (a GPU adapter without timestamp queries).
    None,
}

impl StageSource {
    pub fn name(self) -> &'static str {
        match self {
            StageSource::CpuTimers => "CPU timers",
            StageSource::GpuTimestamps => "GPU timestamps",
            StageSource::None => "none",
        }
    }
}

/// The stage names in step order, as [`mmpm::step::Stage::name`] spells them.
pub const STAGE_NAMES: [&str; 15] = [
    "reset_grid",
    "claim_slots",
    "cell_stress",
    "p2g",
    "bin_particles",
    "contact_correct",
    "cell_dilatation",
    "update_stress",
    "grid_forces",
    "update_momenta",
    "grid_bc",
    "keep_positions",
    "g2p",
    "swap_positions",
    "stress_g2p",
];

/// One measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// "single", "contact" or the scene file.
    pub case: String,
    /// The target's short label ([`Target::label`]).
    pub label: String,
    /// `Solver::backend()`: threads, or adapter, API and atomics mode.
    pub backend: String,
    /// The GPU adapter's name; `None` on the CPU path.
    pub adapter: Option<String>,
    pub method: String,
    pub particles: usize,
    /// Nodes of the whole grid (ghost layer included).
    pub grid_nodes: usize,
    /// Nodes with mass in some field after the timed steps.
    pub active_nodes: usize,
    pub fields: usize,
    /// Field slots per node (the fields in the dense layout).
    pub slots: usize,
    /// Steps in the reported (fastest) round, and warm-up steps before.
    pub steps: u64,
    pub warmup: u64,
    pub repeats: usize,
    /// Wall seconds of the fastest round, its final readback included.
    pub wall_seconds: f64,
    /// Wall seconds of every round.
    pub rounds: Vec<f64>,
    pub particle_steps_per_second: f64,
    pub bytes_per_particle: usize,
    /// Per node and field slot (a field in the dense layout; its tag
    /// included in the sparse one).
    pub bytes_per_node_field: usize,
    /// Device bytes of the particle and node buffers (`Model::device_bytes`).
    pub device_bytes: usize,
    /// Bytes the GPU path allocates that scale with the problem: particles,
    /// nodes, and the contact node list (one u32 per node in contact mode).
    pub gpu_buffer_bytes: usize,
    /// Seconds per step of each stage (summed over a stage's passes), in step order.
    pub stages: StageTimes,
    pub stage_source: StageSource,
}

impl BenchResult {
    /// GPU bytes per node and field slot, the contact list shared out over the slots.
    pub fn gpu_bytes_per_node_field(&self) -> f64 {
        let particles = self.particles * self.bytes_per_particle;
        (self.gpu_buffer_bytes - particles) as f64 / (self.grid_nodes * self.slots).max(1) as f64
    }
    /// Seconds per step of one stage (0 where the step has none).
    pub fn stage(&self, name: &str) -> f64 {
        self.stages.iter().find(|s| s.0 == name).map_or(0.0, |s| s.1)
    }
}

/// Bytes the GPU path allocates for the model's particles, nodes and contact list.
pub fn gpu_buffer_bytes(model: &Model) -> usize {
    let list = if model.config.contact.is_some() { model.n_nodes() * 4 } else { 0 };
    model.device_bytes() + list
}

/// Time `solver` on `model` as the module documentation describes.
pub fn bench_solver(model: &Model, solver: &mut dyn Solver, case: &str, label: &str, opts: &BenchOptions) -> Result<BenchResult, BenchError> {
    let backend = short_backend(&solver.backend(), solver.adapter().as_deref());
    let fail = |what: &str| {
        let what = format!("{case} on {backend}: {what}");
        move |source| BenchError::Solver { what, source }
    };
    if opts.steps == 0 {
        return Err(BenchError::Options("--steps must be at least 1".into()));
    }
    for _ in 0..opts.warmup {
        solver.step().map_err(fail("warm-up step"))?;
    }
    solver.particles().map_err(fail("readback after the warm-up"))?;
    // Discard the warm-up's stage times.
    let _ = solver.stage_timings().map_err(fail("stage timings"))?;
    let cpu = solver.adapter().is_none();
    let mut rounds = Vec::new();
    for _ in 0..opts.repeats.max(1) {
        let start = Instant::now();
        for _ in 0..opts.steps {
            solver.step().map_err(fail("step"))?;
        }
        solver.particles().map_err(fail("readback"))?;
        rounds.push(start.elapsed().as_secs_f64());
    }
    let timed_steps = opts.steps * rounds.len() as u64;
    // Outside the clock: active nodes and the per-stage breakdown.
    let nodes = solver.nodes().map_err(fail("node readback"))?;
    let stride = model.config.node_stride();
    let nf = model.fields.len();
    let slots = model.params.n_slots as usize;
    let active_nodes = nodes
        .chunks(stride * slots)
        .filter(|n| n.chunks(stride).any(|q| q[mmpm::model::node::MASS] > 0.0))
        .count();
    let (stages, stage_source) = if cpu {
        match solver.stage_timings().map_err(fail("stage timings"))? {
            Some(t) => (aggregate(&t, timed_steps as f64), StageSource::CpuTimers),
            None => (Vec::new(), StageSource::None),
        }
    } else {
        gpu_stage_times(solver, opts.profile_steps).map_err(fail("profile step"))?
    };
    let wall = rounds.iter().cloned().fold(f64::INFINITY, f64::min);
    Ok(BenchResult {
        case: case.to_string(),
        label: label.to_string(),
        backend,
        adapter: solver.adapter(),
        method: model.config.method.name().to_string(),
        particles: model.particles.len(),
        grid_nodes: model.n_nodes(),
        active_nodes,
        fields: nf,
        slots,
        steps: opts.steps,
        warmup: opts.warmup,
        repeats: rounds.len(),
        wall_seconds: wall,
        rounds,
        particle_steps_per_second: model.particles.len() as f64 * opts.steps as f64 / wall.max(1e-12),
        bytes_per_particle: model.bytes_per_particle(),
        bytes_per_node_field: model.bytes_per_node_slot(),
        device_bytes: model.device_bytes(),
        gpu_buffer_bytes: gpu_buffer_bytes(model),
        stages,
        stage_source,
    })
}

/// Per-stage GPU seconds per step: `steps` steps, each followed by a timestamp
/// readback (which waits), averaged; `StageSource::None` where the solver
/// has no timestamps.
pub fn gpu_stage_times(solver: &mut dyn Solver, steps: u64) -> Result<(StageTimes, StageSource), SolverError> {
    let mut sum: StageTimes = Vec::new();
    let mut n = 0u64;
    for _ in 0..steps {
        solver.step()?;
        match solver.stage_timings()? {
            Some(t) if !t.is_empty() => {
                for (name, s) in aggregate(&t, 1.0) {
                    match sum.iter_mut().find(|e| e.0 == name) {
                        Some(e) => e.1 += s,
                        None => sum.push((name, s)),
                    }
                }
                n += 1;
            }
            _ => break,
        }
    }
    solver.particles()?;
    if n == 0 {
        return Ok((Vec::new(), StageSource::None));
    }
    sum.iter_mut().for_each(|e| e.1 /= n as f64);
    Ok((sum, StageSource::GpuTimestamps))
}

/// `GpuContext::describe` without the adapter's name (its own column):
/// "Vulkan, CPU (software), native f32 atomics".
fn short_backend(backend: &str, adapter: Option<&str>) -> String {
    let Some(rest) = adapter.and_then(|a| backend.strip_prefix(a)) else {
        return backend.to_string();
    };
    let rest = rest.trim();
    match (rest.strip_prefix('('), rest.rfind("), ")) {
        (Some(_), Some(i)) => format!("{}, {}", &rest[1..i], &rest[i + 3..]),
        _ => rest.to_string(),
    }
}

/// Sum the passes of each stage name (first appearance order) and divide by `steps`.
fn aggregate(t: &[(&'static str, f64)], steps: f64) -> StageTimes {
    let mut out: StageTimes = Vec::new();
    for &(name, s) in t {
        match out.iter_mut().find(|e| e.0 == name) {
            Some(e) => e.1 += s,
            None => out.push((name, s)),
        }
    }
    out.iter_mut().for_each(|e| e.1 /= steps.max(1.0));
    out
}

/// Build the solver for `target` and time it.
pub fn bench(model: &Model, target: &Target, case: &str, opts: &BenchOptions) -> Result<BenchResult, BenchError> {
    let label = target.label();
    match target {
        Target::Cpu => {
            let mut s = Device::Cpu { stage_timers: true }.solver(model)?;
            bench_solver(model, s.as_mut(), case, &label, opts)
        }
        Target::Gpu { ctx, stage_ctx } => {
            let mut s = Device::Gpu(ctx.clone()).solver(model)?;
            let same = stage_ctx.as_ref().is_some_and(|t| Arc::ptr_eq(t, ctx));
            let mut r = bench_solver(
                model,
                s.as_mut(),
                case,
                &label,
                &BenchOptions {
                    profile_steps: if same { opts.profile_steps } else { 0 },
                    ..*opts
                },
            )?;
            drop(s);
            if let (Some(t), false) = (stage_ctx, same) {
                // A fresh solver on the timestamp context: warm up, then profile.
                let mut p = Device::Gpu(t.clone()).solver(model)?;
                let what = format!("{case} on {}: per-stage profile", r.backend);
                let err = |source| BenchError::Solver { what: what.clone(), source };
                for _ in 0..opts.warmup.max(1) {
                    p.step().map_err(err)?;
                }
                p.particles().map_err(err)?;
                (r.stages, r.stage_source) = gpu_stage_times(p.as_mut(), opts.profile_steps).map_err(err)?;
            }
            Ok(r)
        }
    }
}
