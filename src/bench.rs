//! Benchmarks (`mmpm bench`): generated or bundled scenes timed on the CPU path
//! and on each GPU adapter, with per-stage breakdowns, and scaling sweeps
//! written as CSV and PNG charts.
//!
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
//!    stage timers ([`CpuSolver::enable_timings`]) run during the timed rounds
//!    (two `Instant::now()` per stage); on the GPU, where the context has
//!    timestamp queries, a few extra steps each followed by
//!    [`Solver::stage_timings`] (which waits), averaged. Timestamp writes are
//!    encoded in the timed steps too (the solver writes them into every step).
//!
//! Generated cases ([`Case`]) are TOML text that goes through
//! [`Scene::parse`] and [`Model::build`], so they are validated like any scene:
//! - `single`: one neo-Hookean block (E = 1 MPa, ν = 0.3, ρ = 1000 kg/m³) resting
//!   on the grid's fixed bottom wall under gravity, single-field MPM, USL−,
//!   uGIMP, 2 × 2 particles per cell, 1 mm cells, CFL 0.5;
//! - `contact`: V1-like (`scenes/slide_flat.toml`): the same block on a rigid
//!   floor body three cells thick, gravity tilted 30°, multimaterial mode with
//!   Coulomb friction μ = 0.3 and the floor's normal specified, USL−, uGIMP,
//!   2 × 2 particles per cell, CFL 0.25. Two fields.
//!
//! The block is sized so that the scene holds about the requested number of
//! particles (floor included); the grid is the block's box plus two cells on
//! the left, right and top, times `grid_scale` in each direction (the grid
//! sweep grows the empty grid around a fixed block).

use crate::cpu::CpuSolver;
use crate::error::SolverError;
use crate::gpu::{list_adapters, AtomicsMode, BackendChoice, GpuContext, GpuError, GpuOptions, GpuSolver};
use crate::model::Model;
use crate::output::chart::{ChartError, LineChart, Series};
use crate::scene::{Method, Scene, SceneError};
use crate::solver::Solver;
use std::fmt::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("{what}: {source}")]
    Solver { what: String, source: SolverError },
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Chart(#[from] ChartError),
    #[error("{path}: cannot write: {source}\n  fix: check that the folder exists and is writable, or pass another --out")]
    Io { path: String, source: std::io::Error },
    #[error("{0}")]
    Options(String),
}

/// The generated benchmark scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Case {
    /// One elastic block on a fixed floor, single-field MPM.
    Single,
    /// An elastic block on a rigid floor, Coulomb contact (two fields).
    Contact,
}

impl Case {
    pub fn name(self) -> &'static str {
        match self {
            Case::Single => "single",
            Case::Contact => "contact",
        }
    }
}

/// A generated scene: which case, about how many particles, how much grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseSpec {
    pub case: Case,
    /// Wanted particle count (the scene holds the nearest a block of whole
    /// cells gives).
    pub particles: usize,
    /// Grid extent over the tight box around the bodies, per direction (≥ 1).
    pub grid_scale: f64,
    pub method: Method,
}

impl CaseSpec {
    pub fn new(case: Case, particles: usize) -> CaseSpec {
        CaseSpec {
            case,
            particles,
            grid_scale: 1.0,
            method: Method::UslMinus,
        }
    }
}

/// Cell size of the generated cases, m.
const CELL: f64 = 0.001;
/// Particles per cell and direction of the generated cases.
const PPC: usize = 2;
/// Floor thickness of the contact case, cells.
const FLOOR_CELLS: usize = 3;
/// Empty cells beside and above the block in the tight grid.
const MARGIN: usize = 2;

/// Block size in cells (nx, ny) for about `particles` particles.
fn block_cells(spec: &CaseSpec) -> (usize, usize) {
    let per_cell = PPC * PPC;
    let cells = (spec.particles / per_cell).max(1) as f64;
    let nx = cells.sqrt().round().max(1.0) as usize;
    let floor = match spec.case {
        Case::Single => 0.0,
        Case::Contact => ((nx + 2 * MARGIN) * FLOOR_CELLS) as f64,
    };
    let ny = ((cells - floor) / nx as f64).round().max(1.0) as usize;
    (nx, ny)
}

/// The TOML text of a generated case. `end_time` and the output interval are
/// set to `steps` time steps of `dt` (pass any positive value to learn dt).
pub fn case_toml(spec: &CaseSpec, end_time: f64) -> String {
    let (nx, ny) = block_cells(spec);
    let floor = if spec.case == Case::Contact { FLOOR_CELLS } else { 0 };
    let tight = [nx + 2 * MARGIN, floor + ny + MARGIN];
    let scale = if spec.grid_scale.is_finite() { spec.grid_scale.max(1.0) } else { 1.0 };
    let cells = tight.map(|c| (c as f64 * scale).ceil() as usize);
    let size = cells.map(|c| c as f64 * CELL);
    let x0 = MARGIN as f64 * CELL;
    let (x1, y0, y1) = (x0 + nx as f64 * CELL, floor as f64 * CELL, (floor + ny) as f64 * CELL);
    let method = spec.method.name();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# mmpm bench case '{}': {} x {} cells of block, grid {} x {} cells",
        spec.case.name(),
        nx,
        ny,
        cells[0],
        cells[1]
    );
    // The contact case adds a rigid floor (spanning the tight box only, so the
    // grid sweep keeps the particles), tilted gravity and a Coulomb pair.
    let (cfl, gravity, bc, floor_material, floor_body, contact) = match spec.case {
        Case::Single => (
            "0.5",
            "[0.0, -9.80665]",
            "bc = { bottom = \"fixed\" }\n",
            String::new(),
            String::new(),
            String::new(),
        ),
        Case::Contact => (
            "0.25",
            "[4.903325, -8.492806]",
            "",
            "\n[[material]]\nname = \"floor\"\nkind = \"rigid\"\n".to_string(),
            format!(
                "[[body]]\nmaterial = \"floor\"\nshape = {{ rect = {{ min = [0.0, 0.0], max = [{:e}, {y0:e}] }} }}\nparticles_per_cell = {PPC}\n\n",
                tight[0] as f64 * CELL
            ),
            "[multimaterial]\n\n[[contact]]\nmaterials = [\"block\", \"floor\"]\nlaw = \"coulomb\"\nfriction = 0.3\nnormal = [0.0, -1.0]\n\n".to_string(),
        ),
    };
    let _ = write!(
        t,
        r#"[run]
end_time = {end_time:e}
output_interval = {end_time:e}
cfl = {cfl}
method = "{method}"
shape = "uGIMP"
gravity = {gravity}

[grid]
origin = [0.0, 0.0]
size = [{sx:e}, {sy:e}]
cells = [{cx}, {cy}]
{bc}
[[material]]
name = "block"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0
{floor_material}
{floor_body}[[body]]
material = "block"
shape = {{ rect = {{ min = [{x0:e}, {y0:e}], max = [{x1:e}, {y1:e}] }} }}
particles_per_cell = {PPC}

{contact}[output]
snapshots = false
"#,
        sx = size[0],
        sy = size[1],
        cx = cells[0],
        cy = cells[1],
    );
    t
}

/// The model of a generated case, its end time set to `steps` time steps.
pub fn case_model(spec: &CaseSpec, steps: u64) -> Result<Model, BenchError> {
    let file = format!("bench-{}-{}.toml", spec.case.name(), spec.particles);
    let probe = Scene::parse(&case_toml(spec, 1.0), &file)?;
    let end = probe.dt() * steps.max(1) as f64;
    let scene = Scene::parse(&case_toml(spec, end), &file)?;
    Ok(Model::build(&scene)?)
}

/// A bundled scene file as a model.
pub fn scene_model(path: &Path) -> Result<Model, BenchError> {
    let scene = Scene::load(path)?;
    Ok(Model::build(&scene)?)
}

/// Parse a method name as scene files spell it (case-insensitive).
pub fn parse_method(s: &str) -> Result<Method, BenchError> {
    Method::ALL
        .into_iter()
        .find(|m| m.name().eq_ignore_ascii_case(s))
        .ok_or_else(|| BenchError::Options(format!("unknown method '{s}': use USF, USL-, USL+ or USAVG+")))
}

/// Where a benchmark runs.
#[derive(Clone)]
pub enum Backend {
    /// The CPU reference path on rayon's global pool.
    Cpu,
    /// GPU solvers on a device context (pipelines shared between sizes): the
    /// timed steps on `ctx`, the per-stage breakdown on `stage_ctx`, a second
    /// context on the same adapter with timestamp queries on (where it has
    /// them), so that the timed steps write no timestamps.
    Gpu { ctx: Arc<GpuContext>, stage_ctx: Option<Arc<GpuContext>> },
}

impl Backend {
    /// A GPU backend timed on `ctx`; the breakdown too when `ctx` has timestamps.
    pub fn gpu(ctx: Arc<GpuContext>) -> Backend {
        let stage_ctx = ctx.timestamps.then(|| ctx.clone());
        Backend::Gpu { ctx, stage_ctx }
    }

    /// A short name for tables and chart legends: "cpu (2 threads)", "llvmpipe Vulkan".
    pub fn label(&self) -> String {
        match self {
            Backend::Cpu => format!("cpu ({} threads)", rayon::current_num_threads()),
            Backend::Gpu { ctx: c, .. } => {
                let name = c.info.name.split(" (").next().unwrap_or(&c.info.name);
                format!("{name} {:?}", c.info.backend)
            }
        }
    }
}

/// Which backends `open_backends` opens.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendSelect {
    /// The CPU path and every GPU adapter.
    All,
    Cpu,
    /// Every GPU adapter (or the one `--adapter` names).
    Gpu,
}

/// The CPU path and/or each GPU adapter on `api` (per adapter and graphics
/// API: Vulkan and GL drivers for one device are separate adapters), whose
/// name contains `adapter` (case-insensitive): a context for the
/// timed steps and, with `timestamps` and where the adapter has timestamp
/// queries, a second one for the per-stage breakdown. Adapters that cannot run
/// the kernels are left out with a note in the second list.
pub fn open_backends(
    select: BackendSelect,
    adapter: Option<&str>,
    api: BackendChoice,
    atomics: AtomicsMode,
    timestamps: bool,
) -> Result<(Vec<Backend>, Vec<String>), BenchError> {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    if select != BackendSelect::Gpu {
        out.push(Backend::Cpu);
    }
    if select == BackendSelect::Cpu {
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
                out.push(Backend::Gpu { ctx: Arc::new(c), stage_ctx })
            }
            Err(e) => notes.push(format!("left out {} ({}): {e}", a.name, a.backend)),
        }
    }
    if select == BackendSelect::Gpu && out.is_empty() {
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

/// The stage names in step order, as [`crate::step::Stage::name`] spells them.
pub const STAGE_NAMES: [&str; 8] = [
    "reset_grid",
    "p2g",
    "contact_correct",
    "update_stress",
    "grid_forces",
    "update_momenta",
    "grid_bc",
    "g2p",
];

/// One measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// "single", "contact" or the scene file.
    pub case: String,
    /// The backend's short label ([`Backend::label`]).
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
    pub bytes_per_node_field: usize,
    /// Device bytes of the particle and node buffers (`Model::device_bytes`).
    pub device_bytes: usize,
    /// Bytes the GPU path allocates that scale with the problem: particles,
    /// nodes, and the contact node list (one u32 per node in contact mode).
    pub gpu_buffer_bytes: usize,
    /// Seconds per step of each stage (summed over a stage's passes), in step order.
    pub stages: Vec<(&'static str, f64)>,
    pub stage_source: StageSource,
}

impl BenchResult {
    /// GPU bytes per node and field, the contact list shared out over the fields.
    pub fn gpu_bytes_per_node_field(&self) -> f64 {
        let particles = self.particles * self.bytes_per_particle;
        (self.gpu_buffer_bytes - particles) as f64 / (self.grid_nodes * self.fields).max(1) as f64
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
    let active_nodes = nodes
        .chunks(stride * nf)
        .filter(|n| n.chunks(stride).any(|q| q[crate::model::node::MASS] > 0.0))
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
        steps: opts.steps,
        warmup: opts.warmup,
        repeats: rounds.len(),
        wall_seconds: wall,
        rounds,
        particle_steps_per_second: model.particles.len() as f64 * opts.steps as f64 / wall.max(1e-12),
        bytes_per_particle: Model::bytes_per_particle(),
        bytes_per_node_field: model.bytes_per_node_field(),
        device_bytes: model.device_bytes(),
        gpu_buffer_bytes: gpu_buffer_bytes(model),
        stages,
        stage_source,
    })
}

/// Per-stage GPU seconds per step: `steps` steps, each followed by a timestamp
/// readback (which waits), averaged; `StageSource::None` where the solver
/// has no timestamps.
pub fn gpu_stage_times(solver: &mut dyn Solver, steps: u64) -> Result<(Vec<(&'static str, f64)>, StageSource), SolverError> {
    let mut sum: Vec<(&'static str, f64)> = Vec::new();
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
fn aggregate(t: &[(&'static str, f64)], steps: f64) -> Vec<(&'static str, f64)> {
    let mut out: Vec<(&'static str, f64)> = Vec::new();
    for &(name, s) in t {
        match out.iter_mut().find(|e| e.0 == name) {
            Some(e) => e.1 += s,
            None => out.push((name, s)),
        }
    }
    out.iter_mut().for_each(|e| e.1 /= steps.max(1.0));
    out
}

/// Build the solver for `backend` and time it.
pub fn bench(model: &Model, backend: &Backend, case: &str, opts: &BenchOptions) -> Result<BenchResult, BenchError> {
    let label = backend.label();
    match backend {
        Backend::Cpu => {
            let mut s = CpuSolver::new(model);
            s.enable_timings();
            bench_solver(model, &mut s, case, &label, opts)
        }
        Backend::Gpu { ctx, stage_ctx } => {
            let mut s = GpuSolver::with_context(ctx.clone(), model)?;
            let same = stage_ctx.as_ref().is_some_and(|t| Arc::ptr_eq(t, ctx));
            let mut r = bench_solver(
                model,
                &mut s,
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
                let mut p = GpuSolver::with_context(t.clone(), model)?;
                let what = format!("{case} on {}: per-stage profile", r.backend);
                let err = |source| BenchError::Solver { what: what.clone(), source };
                for _ in 0..opts.warmup.max(1) {
                    p.step().map_err(err)?;
                }
                p.particles().map_err(err)?;
                (r.stages, r.stage_source) = gpu_stage_times(&mut p, opts.profile_steps).map_err(err)?;
            }
            Ok(r)
        }
    }
}

/// Results as Markdown tables: the measurements, then seconds per step of
/// each stage.
pub fn format_table(results: &[BenchResult]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| case | backend | adapter | method | particles | grid nodes | active nodes | fields | steps | wall s | rounds × worst s | particle-steps/s | B/particle | B/node/field | GPU B/node/field |"
    );
    let _ = writeln!(t, "|---|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|");
    for r in results {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {} × {:.3} | {} | {} | {} | {:.1} |",
            r.case,
            r.backend,
            r.adapter.as_deref().unwrap_or("—"),
            r.method,
            r.particles,
            r.grid_nodes,
            r.active_nodes,
            r.fields,
            r.steps,
            r.wall_seconds,
            r.rounds.len(),
            r.rounds.iter().cloned().fold(0.0, f64::max),
            fmt_rate(r.particle_steps_per_second),
            r.bytes_per_particle,
            r.bytes_per_node_field,
            r.gpu_bytes_per_node_field(),
        );
    }
    let _ = writeln!(t);
    let _ = writeln!(t, "Per stage, ms per step (share of the stage total):");
    let _ = writeln!(t);
    let _ = write!(t, "| case | backend | particles | grid nodes | timer |");
    for s in STAGE_NAMES {
        let _ = write!(t, " {s} |");
    }
    let _ = writeln!(t, " sum ms | wall ms/step |");
    let _ = write!(t, "|---|---|--:|--:|---|");
    for _ in 0..STAGE_NAMES.len() + 2 {
        let _ = write!(t, "--:|");
    }
    let _ = writeln!(t);
    for r in results {
        let total: f64 = r.stages.iter().map(|s| s.1).sum();
        let _ = write!(
            t,
            "| {} | {} | {} | {} | {} |",
            r.case,
            r.label,
            r.particles,
            r.grid_nodes,
            r.stage_source.name()
        );
        for s in STAGE_NAMES {
            match r.stages.iter().find(|e| e.0 == s) {
                Some(e) => {
                    let _ = write!(t, " {:.3} ({:.0}%) |", e.1 * 1e3, 100.0 * e.1 / total.max(1e-30));
                }
                None => {
                    let _ = write!(t, " — |");
                }
            }
        }
        let _ = writeln!(t, " {:.3} | {:.3} |", total * 1e3, r.wall_seconds / r.steps.max(1) as f64 * 1e3);
    }
    t
}

/// "8.12 M" style rates.
pub fn fmt_rate(v: f64) -> String {
    if v >= 1e9 {
        format!("{:.2} G", v / 1e9)
    } else if v >= 1e6 {
        format!("{:.2} M", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.1} k", v / 1e3)
    } else {
        format!("{v:.1}")
    }
}

/// One point of a scaling sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// "particles" (the particle count grows) or "grid" (the empty grid grows).
    pub sweep: &'static str,
    pub grid_scale: f64,
    pub result: BenchResult,
}

/// The two sweeps of the scaling mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalingOptions {
    /// Particle counts of the particle sweep.
    pub sizes: Vec<usize>,
    /// Particles of the grid sweep, and its grid scales (per direction).
    pub grid_particles: usize,
    pub grid_scales: Vec<f64>,
    /// Particle-steps per timed round: steps = work / particles, clamped.
    pub work: f64,
    pub min_steps: u64,
    pub max_steps: u64,
    pub warmup: u64,
    pub repeats: usize,
    pub profile_steps: u64,
}

impl Default for ScalingOptions {
    fn default() -> Self {
        ScalingOptions {
            sizes: vec![1_000, 4_096, 16_384, 65_536, 262_144, 1_048_576],
            grid_particles: 65_536,
            grid_scales: vec![1.0, 2.0, 4.0, 8.0],
            work: 1.0e7,
            min_steps: 5,
            max_steps: 400,
            warmup: 3,
            repeats: 1,
            profile_steps: 3,
        }
    }
}

impl ScalingOptions {
    pub fn steps_for(&self, particles: usize) -> u64 {
        ((self.work / particles.max(1) as f64).round() as u64).clamp(self.min_steps.max(1), self.max_steps.max(self.min_steps).max(1))
    }
}

/// Run both sweeps for every case and backend. `log` hears one line per point.
pub fn scaling(cases: &[Case], method: Method, backends: &[Backend], opts: &ScalingOptions, log: &mut dyn FnMut(&str)) -> Result<Vec<SweepPoint>, BenchError> {
    let mut out = Vec::new();
    let mut runs: Vec<(&'static str, CaseSpec)> = Vec::new();
    for &case in cases {
        for &n in &opts.sizes {
            runs.push((
                "particles",
                CaseSpec {
                    method,
                    ..CaseSpec::new(case, n)
                },
            ));
        }
        for &g in &opts.grid_scales {
            runs.push((
                "grid",
                CaseSpec {
                    grid_scale: g,
                    method,
                    ..CaseSpec::new(case, opts.grid_particles)
                },
            ));
        }
    }
    for (sweep, spec) in runs {
        let steps = opts.steps_for(spec.particles);
        let bo = BenchOptions {
            steps,
            warmup: opts.warmup,
            repeats: opts.repeats,
            profile_steps: opts.profile_steps,
        };
        let model = case_model(&spec, bo.warmup + bo.steps * bo.repeats as u64 + bo.profile_steps)?;
        for b in backends {
            let r = bench(&model, b, spec.case.name(), &bo)?;
            log(&format!(
                "{sweep} sweep: {} on {}: {} particles, {} grid nodes ({} active), {} steps: {} particle-steps/s",
                r.case,
                r.label,
                r.particles,
                r.grid_nodes,
                r.active_nodes,
                r.steps,
                fmt_rate(r.particle_steps_per_second)
            ));
            out.push(SweepPoint {
                sweep,
                grid_scale: spec.grid_scale,
                result: r,
            });
        }
    }
    Ok(out)
}

/// The sweep points as CSV: one row per point, stage seconds per step in
/// [`STAGE_NAMES`] columns (empty where the step has no such stage or no timer).
pub fn scaling_csv(points: &[SweepPoint]) -> String {
    let mut t = String::from(
        "sweep,case,backend,adapter,method,particles,grid_scale,grid_nodes,active_nodes,fields,steps,wall_seconds,rounds,worst_wall_seconds,particle_steps_per_second,bytes_per_particle,bytes_per_node_field,stage_timer",
    );
    for s in STAGE_NAMES {
        let _ = write!(t, ",{s}_s");
    }
    t.push('\n');
    let q = |s: &str| {
        if s.contains([',', '"']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    for p in points {
        let r = &p.result;
        let _ = write!(
            t,
            "{},{},{},{},{},{},{},{},{},{},{},{:.6e},{},{:.6e},{:.6e},{},{},{}",
            p.sweep,
            q(&r.case),
            q(&r.label),
            q(r.adapter.as_deref().unwrap_or("")),
            r.method,
            r.particles,
            p.grid_scale,
            r.grid_nodes,
            r.active_nodes,
            r.fields,
            r.steps,
            r.wall_seconds,
            r.rounds.len(),
            r.rounds.iter().cloned().fold(0.0, f64::max),
            r.particle_steps_per_second,
            r.bytes_per_particle,
            r.bytes_per_node_field,
            r.stage_source.name(),
        );
        for s in STAGE_NAMES {
            match r.stages.iter().find(|e| e.0 == s) {
                Some(e) => {
                    let _ = write!(t, ",{:.6e}", e.1);
                }
                None => t.push(','),
            }
        }
        t.push('\n');
    }
    t
}

/// Series "label case" of one sweep, x chosen by `x`.
fn sweep_series(points: &[SweepPoint], sweep: &str, x: impl Fn(&BenchResult) -> f64) -> Vec<Series> {
    let mut series: Vec<Series> = Vec::new();
    for p in points.iter().filter(|p| p.sweep == sweep) {
        let name = format!("{} {}", p.result.label, p.result.case);
        let pt = (x(&p.result), p.result.particle_steps_per_second);
        match series.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push(pt),
            None => series.push(Series::new(name, vec![pt])),
        }
    }
    series
}

/// At least one decade of throughput on the log axis, so that noise of a few
/// percent does not fill the chart's height and read as a trend.
fn decade_range(series: &[Series]) -> Option<(f64, f64)> {
    let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|y| *y > 0.0 && y.is_finite());
    let (lo, hi) = ys.fold((f64::INFINITY, 0.0f64), |(lo, hi), y| (lo.min(y), hi.max(y)));
    if !(lo > 0.0 && hi.is_finite()) || hi / lo >= 10.0 {
        return None;
    }
    let mid = (lo * hi).sqrt();
    Some((mid / 10f64.sqrt(), mid * 10f64.sqrt()))
}

/// Throughput against particles, one line per backend and case.
pub fn scaling_chart(points: &[SweepPoint], title: &str) -> LineChart {
    let series = sweep_series(points, "particles", |r| r.particles as f64);
    LineChart {
        title: title.to_string(),
        x_label: "particles".into(),
        y_label: "particle-steps per second".into(),
        x_log: true,
        y_log: true,
        y_range: decade_range(&series),
        series,
        ..Default::default()
    }
}

/// Throughput against grid nodes at a fixed particle count.
pub fn grid_chart(points: &[SweepPoint], title: &str) -> LineChart {
    let series = sweep_series(points, "grid", |r| r.grid_nodes as f64);
    LineChart {
        title: title.to_string(),
        x_label: "grid nodes (particles fixed)".into(),
        y_label: "particle-steps per second".into(),
        x_log: true,
        y_log: true,
        y_range: decade_range(&series),
        series,
        ..Default::default()
    }
}

/// What `mmpm bench` was asked for.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Generated case(s) to bench (ignored with --scene).
    #[arg(long, value_enum, default_value = "both")]
    pub case: CaseArg,
    /// Bench this scene file instead of a generated case.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Particles of the generated case (about; the block is whole cells).
    /// Default 262144; in the scaling mode, the grid sweep's (default 65536).
    #[arg(long)]
    pub particles: Option<usize>,
    /// Timed steps per round (default 40). Scaling mode: the most steps per
    /// point (default 400; each point runs about 1e7 particle-steps).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Untimed steps before timing.
    #[arg(long, default_value_t = 5)]
    pub warmup: u64,
    /// Timed rounds; the fastest is reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Update method of the generated cases (USF, USL-, USL+, USAVG+).
    #[arg(long, default_value = "USL-")]
    pub method: String,
    /// Which backends run: the CPU path, every GPU adapter, or both.
    #[arg(long, value_enum, default_value = "all")]
    pub backend: BackendSelect,
    /// Only GPU adapters whose name contains this text.
    #[arg(long)]
    pub adapter: Option<String>,
    /// Only GPU adapters on this graphics API: any, vulkan or gl.
    #[arg(long, default_value = "any")]
    pub gpu_api: String,
    /// How the GPU path adds into node buffers: auto, native or cas.
    #[arg(long, default_value = "auto")]
    pub atomics: String,
    /// Sweep the particle count (1e3..1e6) and the empty grid around a fixed
    /// block; write bench_scaling.csv, bench_scaling.png, bench_grid.png to --out.
    #[arg(long)]
    pub scaling: bool,
    /// Particle counts of the scaling sweep (default 1000,4096,16384,65536,262144,1048576).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<usize>,
    /// Grid scales (per direction) of the grid sweep at --particles (default 1,2,4,8).
    #[arg(long, value_delimiter = ',')]
    pub grid_scales: Vec<f64>,
    /// Output folder of the scaling mode.
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CaseArg {
    Single,
    Contact,
    Both,
}

impl CaseArg {
    pub fn cases(self) -> Vec<Case> {
        match self {
            CaseArg::Single => vec![Case::Single],
            CaseArg::Contact => vec![Case::Contact],
            CaseArg::Both => vec![Case::Single, Case::Contact],
        }
    }
}

/// What `mmpm bench` found: the table (Display prints it as Markdown).
#[derive(Debug, Clone)]
pub struct BenchReport {
    pub results: Vec<BenchResult>,
    pub sweep: Vec<SweepPoint>,
    /// Backends left out and files written.
    pub notes: Vec<String>,
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.results.is_empty() {
            write!(f, "{}", format_table(&self.results))?;
        }
        if !self.sweep.is_empty() {
            let rs: Vec<BenchResult> = self.sweep.iter().map(|p| p.result.clone()).collect();
            writeln!(f)?;
            writeln!(f, "Scaling sweeps:")?;
            writeln!(f)?;
            write!(f, "{}", format_table(&rs))?;
        }
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        Ok(())
    }
}

/// A one-line description of this machine's CPU (from /proc/cpuinfo), for labels.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// Today's date (UTC) as YYYY-MM-DD, for figure labels.
pub fn today_utc() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    format!("{y:04}-{m:02}-{d:02}")
}

/// The command this process was started with ("mmpm bench --scaling ..."), for figure labels.
fn command_line() -> String {
    let mut args = std::env::args();
    let exe = args
        .next()
        .map(|a| Path::new(&a).file_name().map_or(a.clone(), |f| f.to_string_lossy().into_owned()))
        .unwrap_or_default();
    std::iter::once(exe).chain(args).collect::<Vec<_>>().join(" ")
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), BenchError> {
    crate::output::write_atomic(path, bytes).map_err(|source| BenchError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// `mmpm bench`: the table for the asked cases and backends, or with
/// `scaling` both sweeps with their CSV and charts in `args.out`. `log`
/// hears progress lines (the library prints nothing itself).
pub fn run(args: &BenchArgs, log: &mut dyn FnMut(&str)) -> Result<BenchReport, BenchError> {
    let method = parse_method(&args.method)?;
    if args.steps == Some(0) || args.particles == Some(0) {
        return Err(BenchError::Options("--steps and --particles must be at least 1".into()));
    }
    let atomics: AtomicsMode = args.atomics.parse().map_err(BenchError::Options)?;
    let api: BackendChoice = args.gpu_api.parse().map_err(BenchError::Options)?;
    let (backends, mut notes) = open_backends(args.backend, args.adapter.as_deref(), api, atomics, true)?;
    for n in &notes {
        log(n);
    }
    let mut report = BenchReport {
        results: Vec::new(),
        sweep: Vec::new(),
        notes: Vec::new(),
    };
    if args.scaling {
        if args.scene.is_some() {
            return Err(BenchError::Options("--scaling sweeps the generated cases: leave out --scene".into()));
        }
        let mut opts = ScalingOptions {
            max_steps: args.steps.unwrap_or(400),
            warmup: args.warmup,
            repeats: args.repeat.max(1),
            ..Default::default()
        };
        if !args.sizes.is_empty() {
            opts.sizes = args.sizes.clone();
        }
        if !args.grid_scales.is_empty() {
            opts.grid_scales = args.grid_scales.clone();
        }
        if let Some(n) = args.particles {
            opts.grid_particles = n;
        }
        if opts.sizes.contains(&0) || opts.grid_scales.iter().any(|g| !(*g >= 1.0)) {
            return Err(BenchError::Options("--sizes must be positive and --grid-scales at least 1".into()));
        }
        let points = scaling(&args.case.cases(), method, &backends, &opts, log)?;
        std::fs::create_dir_all(&args.out).map_err(|source| BenchError::Io {
            path: args.out.display().to_string(),
            source,
        })?;
        let adapters: Vec<String> = backends
            .iter()
            .filter_map(|b| {
                if let Backend::Gpu { ctx, .. } = b {
                    Some(ctx.info.name.clone())
                } else {
                    None
                }
            })
            .collect();
        let sub = format!(
            "CPU: {} ({} threads); adapters: {}; method {}\n{}, {}",
            cpu_model(),
            rayon::current_num_threads(),
            if adapters.is_empty() { "none".to_string() } else { adapters.join(", ") },
            method.name(),
            today_utc(),
            command_line()
        );
        let csv = args.out.join("bench_scaling.csv");
        write_file(&csv, scaling_csv(&points).as_bytes())?;
        let png = args.out.join("bench_scaling.png");
        scaling_chart(&points, &format!("mmpm throughput against particles\n{sub}")).save(&png, 1200, 760)?;
        let grid = args.out.join("bench_grid.png");
        grid_chart(&points, &format!("mmpm throughput against grid size, {} particles\n{sub}", opts.grid_particles)).save(&grid, 1200, 760)?;
        notes.extend([csv, png, grid].iter().map(|p| format!("wrote {}", p.display())));
        report.sweep = points;
    } else {
        let steps = args.steps.unwrap_or(40);
        let models: Vec<(String, Model)> = match &args.scene {
            Some(path) => vec![(path.display().to_string(), scene_model(path)?)],
            None => {
                let opts_steps = args.warmup + steps * args.repeat.max(1) as u64 + 10;
                args.case
                    .cases()
                    .into_iter()
                    .map(|c| {
                        case_model(
                            &CaseSpec {
                                method,
                                ..CaseSpec::new(c, args.particles.unwrap_or(262_144))
                            },
                            opts_steps,
                        )
                        .map(|m| (c.name().to_string(), m))
                    })
                    .collect::<Result<_, _>>()?
            }
        };
        let opts = BenchOptions {
            steps,
            warmup: args.warmup,
            repeats: args.repeat.max(1),
            profile_steps: 5,
        };
        for (case, model) in &models {
            for b in &backends {
                log(&format!(
                    "{case} on {}: {} particles, {} steps after {} warm-up ...",
                    b.label(),
                    model.particles.len(),
                    opts.steps,
                    opts.warmup
                ));
                let r = bench(model, b, case, &opts)?;
                log(&format!(
                    "  {} particle-steps/s ({:.3} s)",
                    fmt_rate(r.particle_steps_per_second),
                    r.wall_seconds
                ));
                report.results.push(r);
            }
        }
    }
    report.notes = notes;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_hold_about_the_wanted_particles() {
        for case in [Case::Single, Case::Contact] {
            for n in [1_000usize, 262_144] {
                let m = case_model(&CaseSpec::new(case, n), 10).unwrap_or_else(|e| panic!("{e}"));
                let got = m.particles.len() as f64;
                assert!((got / n as f64 - 1.0).abs() < 0.05, "{case:?} {n}: {got}");
                assert_eq!(m.fields.len(), if case == Case::Single { 1 } else { 2 });
            }
        }
    }

    #[test]
    fn grid_scale_grows_the_grid_not_the_particles() {
        let a = case_model(&CaseSpec::new(Case::Single, 4096), 10).unwrap();
        let b = case_model(
            &CaseSpec {
                grid_scale: 4.0,
                ..CaseSpec::new(Case::Single, 4096)
            },
            10,
        )
        .unwrap();
        assert_eq!(a.particles.len(), b.particles.len());
        assert!(b.n_nodes() > 12 * a.n_nodes());
    }
}
