//! The GPU path: wgpu (Vulkan or GL, headless) running one WGSL kernel per
//! stage of [`crate::step::stages`], the same stages and the same f32
//! arithmetic as the CPU path.
//!
//! A step writes its [`crate::model::StepParams`], encodes every stage into one
//! command encoder and submits it; it never waits. Only [`Solver::particles`],
//! [`Solver::nodes`], [`Solver::take_tally`] (and [`GpuSolver::stage_timings`])
//! read back, and `particles()` is where a particle fault found by `g2p`
//! surfaces.
//!
//! Contact correction follows the contact surface, not the grid: where the
//! adapter has indirect dispatch, the `ContactCorrect` stage first lists the
//! nodes with two or more fields present (`contact_nodes`, `contact_args`, on
//! the device) and then corrects only those (`contact_correct` dispatched
//! indirectly). A list is built by the first contact pass after a P2G (or
//! reset) and reused by the next ones: the post-update pass reuses the
//! post-extrapolation pass's list (masses do not change in between), the
//! re-extrapolation pass after the second P2G builds a new one. The stages and
//! their order are still those of [`crate::step::stages`].
//!
//! The node kernels follow the particles, not the grid box, likewise: where
//! the adapter has indirect dispatch, the scatters grow a box of the nodes they
//! touch (`note_touched`, a few words on the device), `region_args` freezes it
//! and writes the dispatches over it, and `reset_grid`, `update_momenta`,
//! `grid_bc` and `contact_nodes` run over that box only (as the CPU path's
//! `cpu::grid::Region`). The reset clears the box of every scatter since the
//! previous reset; everything outside it stays zero, so [`Solver::nodes`]
//! reads the whole grid as before. Without indirect dispatch they run over the
//! whole grid.
//!
//! In the sparse node layout (`StepConfig::sparse`) a node holds `n_slots`
//! slots tagged with their fields (model::NodeSlots): `claim_slots` tags them
//! after each reset, every particle–node access goes through `field_slot`, and
//! the tags live in the node list buffer (gpu::buffers::tags_start), so the
//! kernels bind no more storage buffers than in the dense layout.

pub mod buffers;
pub mod context;
pub mod kernels;
pub mod prelude;

pub use context::{format_adapters, list_adapters, AdapterSummary, AtomicsMode, BackendChoice, GpuContext, GpuOptions};

pub use crate::error::GpuError;
use crate::error::SolverError;
use crate::model::{Model, Particle, PlasticState, MAX_FIELDS};
use crate::physics::ContactTally;
use crate::solver::Solver;
use crate::step::{stages, ContactPass, Stage};
use buffers::{
    read_buffer, read_buffers, GpuBuffers, DISPATCH_CONTACT, FTALLY_AREA_NOW, FTALLY_FRICTION_WORK, FTALLY_INTERFACE_ENERGY, FTALLY_TALLY_WORDS, LIST_LEN,
    LIST_NODES, NO_FAULT, STATUS_WORDS, TALLY_CONTACT, TALLY_INTERFACE_FALLBACK, TALLY_INTERFACE_MAX_SCALE, TALLY_INTERFACE_THIN, TALLY_LOW_MASS,
    TALLY_MAX_PENETRATION, TALLY_NO_NORMAL, TALLY_REACTION, TALLY_SLOT_OVERFLOW, TALLY_WORDS,
};
use kernels::{compaction_kernels, dispatch_size, full_grid, over_region, region_slot, stage_kernel, KernelSpec, Threads};
use std::sync::Arc;

/// How `contact_correct` is dispatched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactDispatch {
    /// Over the list of contact nodes built on the device, by an indirect
    /// dispatch whose size the device wrote.
    Compacted,
    /// Over every grid node, as the CPU loops (adapters without indirect
    /// dispatch; also on request, for comparisons): of the box the scatters
    /// touched where the node kernels run over it (see the module doc).
    FullGrid,
}

/// The list-building kernels of a compacted contact pass.
struct Compaction {
    nodes: wgpu::ComputePipeline,
    nodes_groups: (u32, u32),
    /// `contact_nodes` over the swept box: the byte offset of its indirect dispatch.
    nodes_indirect: Option<u64>,
    args: wgpu::ComputePipeline,
}

/// One stage of the step list, ready to dispatch.
struct Planned {
    stage: Stage,
    pipeline: wgpu::ComputePipeline,
    groups: (u32, u32),
    /// A compacted contact pass: dispatched indirectly after (maybe) building its list.
    compaction: Option<Compaction>,
    /// A node kernel over the swept box: the byte offset of its indirect
    /// dispatch in `dispatch_args`.
    indirect: Option<u64>,
}

/// What a stage's pass runs before its kernel.
#[derive(Debug, Clone, Copy, Default)]
struct Prep {
    /// Build the contact list (`contact_nodes`, `contact_args`).
    list: bool,
    /// Run `region_args`: 0 freezes the touched box, 1 (before the reset) also empties it.
    region: Option<usize>,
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
    timestamps: Option<Timestamps>,
    contact_dispatch: ContactDispatch,
    /// Most workgroups per row of the compacted contact dispatch.
    contact_rows: u32,
    /// The contact list describes the nodes as they are now (no reset or P2G
    /// encoded since it was built).
    list_valid: bool,
    /// Contact lists built so far.
    lists_built: u64,
    /// `region_args` as [freeze, reset] where the node kernels run over the
    /// box the scatters touched (adapters with indirect dispatch).
    region: Option<[wgpu::ComputePipeline; 2]>,
    /// The swept box and its dispatches hold every node written since the
    /// last reset (no scatter encoded since `region_args` last ran).
    region_valid: bool,
}

impl GpuSolver {
    /// Open a device as `opts` asks and upload the model.
    pub fn new(model: &Model, opts: &GpuOptions) -> Result<GpuSolver, GpuError> {
        let ctx = Arc::new(GpuContext::new(opts)?);
        GpuSolver::with_context(ctx, model)
    }

    /// A solver on an open device; pipelines built for earlier solvers on it
    /// are reused. Contact is compacted where the adapter can dispatch
    /// indirectly.
    pub fn with_context(ctx: Arc<GpuContext>, model: &Model) -> Result<GpuSolver, GpuError> {
        GpuSolver::with_contact_dispatch(ctx, model, ContactDispatch::Compacted)
    }

    /// As [`GpuSolver::with_context`], with the contact pass dispatched as
    /// `dispatch` asks (`Compacted` falls back to `FullGrid` on an adapter
    /// without indirect dispatch: see [`GpuSolver::contact_dispatch`]).
    pub fn with_contact_dispatch(ctx: Arc<GpuContext>, model: &Model, dispatch: ContactDispatch) -> Result<GpuSolver, GpuError> {
        let rows = ctx.device.limits().max_compute_workgroups_per_dimension;
        GpuSolver::with_contact_rows(ctx, model, dispatch, rows)
    }

    /// For tests: the compacted contact dispatch folded into rows of at most
    /// `max_groups` workgroups (the device's limit otherwise), so that a small
    /// scene exercises the 2D indirect dispatch a huge contact surface needs.
    #[doc(hidden)]
    pub fn with_contact_rows(ctx: Arc<GpuContext>, model: &Model, dispatch: ContactDispatch, max_groups: u32) -> Result<GpuSolver, GpuError> {
        let limits = ctx.device.limits();
        if max_groups == 0 || max_groups > limits.max_compute_workgroups_per_dimension {
            return Err(GpuError::Options(format!(
                "contact rows of {max_groups} workgroups: use 1 to {}",
                limits.max_compute_workgroups_per_dimension
            )));
        }
        let (layout, args_layout) = {
            let k = ctx.kernels.lock().unwrap_or_else(|e| e.into_inner());
            (k.layout.clone(), k.args_layout.clone())
        };
        let buffers = GpuBuffers::new(&ctx.device, &limits, &layout, &args_layout, model)?;
        let indirect = ctx
            .adapter
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::INDIRECT_EXECUTION);
        let contact_dispatch = if indirect { dispatch } else { ContactDispatch::FullGrid };
        let mut s = GpuSolver {
            ctx,
            model: model.without_particles(),
            buffers,
            plan: Vec::new(),
            n_step: 0,
            step: 0,
            checked: 0,
            timestamps: None,
            contact_dispatch,
            contact_rows: max_groups,
            list_valid: false,
            lists_built: 0,
            region: None,
            region_valid: false,
        };
        if indirect {
            let [freeze, reset] = kernels::region_kernels(&model.config, max_groups);
            let mut k = s.ctx.kernels.lock().unwrap_or_else(|e| e.into_inner());
            s.region = Some([k.pipeline(&s.ctx.device, &freeze)?, k.pipeline(&s.ctx.device, &reset)?]);
        }
        for stage in stages(&model.config) {
            if let Some(p) = s.plan_stage(stage)? {
                s.plan.push(p);
            }
        }
        s.n_step = s.plan.len();
        if s.ctx.timestamps {
            let count = (2 * s.plan.len()).max(2) as u32;
            let queries = s.ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("stage timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count,
            });
            let resolve = s.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamp resolve"),
                size: count as u64 * 8,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            s.timestamps = Some(Timestamps {
                queries,
                resolve,
                names: Vec::new(),
                period_ns: s.ctx.queue.get_timestamp_period(),
            });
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

    /// How this solver dispatches the contact correction.
    pub fn contact_dispatch(&self) -> ContactDispatch {
        self.contact_dispatch
    }

    /// Whether the node kernels run over the box of nodes the scatters touched
    /// (adapters with indirect dispatch) rather than the whole grid.
    pub fn sweeps_region(&self) -> bool {
        self.region.is_some()
    }

    /// Contact node lists built (encoded) so far: one per P2G that a contact
    /// pass follows, 0 without compaction.
    pub fn contact_lists_built(&self) -> u64 {
        self.lists_built
    }

    /// The nodes of the last contact list the device built, in the order it
    /// listed them (arbitrary); `None` where the contact pass is not compacted.
    /// Waits for the GPU.
    pub fn contact_list(&mut self) -> Result<Option<Vec<u32>>, SolverError> {
        if self.contact_dispatch != ContactDispatch::Compacted || self.model.config.contact.is_none() {
            return Ok(None);
        }
        self.check()?;
        let words = LIST_NODES + self.model.n_nodes();
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &self.buffers.contact_list, (words * 4) as u64)?;
        let list: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes);
        self.check()?;
        let len = (list[LIST_LEN] as usize).min(self.model.n_nodes());
        Ok(Some(list[LIST_NODES..LIST_NODES + len].to_vec()))
    }

    fn threads(&self, t: Threads) -> u32 {
        let p = &self.model.params;
        match t {
            Threads::Particles => p.n_particles,
            Threads::Nodes => p.n_nodes,
            Threads::NodeSlots => p.n_nodes * p.n_slots,
            Threads::NodeWords => (self.buffers.node_words as u32).div_ceil(kernels::RESET_WORDS),
            // The direct dispatch of a contact pass over the whole grid.
            Threads::ContactList => p.n_nodes,
            Threads::One => 1,
        }
    }

    fn plan_stage(&self, stage: Stage) -> Result<Option<Planned>, GpuError> {
        let Some(spec): Option<KernelSpec> = stage_kernel(stage, &self.model.config) else {
            return Ok(None);
        };
        let compact = spec.threads == Threads::ContactList && self.contact_dispatch == ContactDispatch::Compacted;
        let spec = if compact { spec } else { full_grid(spec) };
        // A node kernel over the swept box, where the adapter dispatches indirectly.
        let region = |spec: KernelSpec| -> (KernelSpec, Option<u64>) {
            match region_slot(spec.threads) {
                Some(slot) if self.region.is_some() => (over_region(spec), Some(4 * slot as u64)),
                _ => (spec, None),
            }
        };
        let (spec, indirect) = region(spec);
        let max_dim = self.ctx.device.limits().max_compute_workgroups_per_dimension;
        let mut kernels = self.ctx.kernels.lock().unwrap_or_else(|e| e.into_inner());
        let pipeline = kernels.pipeline(&self.ctx.device, &spec)?;
        let groups = dispatch_size(self.threads(spec.threads), max_dim)?;
        let compaction = match compaction_kernels(&self.model.config, self.contact_rows) {
            Some([nodes, args]) if compact => {
                let nodes_groups = dispatch_size(self.threads(nodes.threads), max_dim)?;
                let (nodes, nodes_indirect) = region(nodes);
                Some(Compaction {
                    nodes: kernels.pipeline(&self.ctx.device, &nodes)?,
                    nodes_groups,
                    nodes_indirect,
                    args: kernels.pipeline(&self.ctx.device, &args)?,
                })
            }
            _ => None,
        };
        Ok(Some(Planned {
            stage,
            pipeline,
            groups,
            compaction,
            indirect,
        }))
    }

    /// For each planned stage about to be encoded, what its pass runs first.
    /// The first contact pass after a reset or P2G builds a new list, the next
    /// ones reuse it (the masses it tests do not change in between). Over the
    /// swept box, the reset runs `region_args` (reset), and the first other node
    /// kernel after a scatter runs it too (freeze); the next ones reuse its box
    /// (the node kernels write no node outside it).
    fn prepare(&mut self, planned: &[usize]) -> Vec<Prep> {
        planned
            .iter()
            .map(|&i| {
                let p = &self.plan[i];
                let mut prep = Prep::default();
                match p.stage {
                    Stage::ResetGrid | Stage::P2g { .. } => self.list_valid = false,
                    Stage::ContactCorrect(_) if p.compaction.is_some() => {
                        prep.list = !self.list_valid;
                        self.list_valid = true;
                        self.lists_built += prep.list as u64;
                    }
                    _ => {}
                }
                if self.region.is_some() {
                    let sweeps = p.indirect.is_some() || (prep.list && p.compaction.as_ref().is_some_and(|c| c.nodes_indirect.is_some()));
                    match p.stage {
                        Stage::ResetGrid => {
                            prep.region = Some(1);
                            self.region_valid = true;
                        }
                        Stage::P2g { .. } | Stage::GridForces => self.region_valid = false,
                        _ if sweeps && !self.region_valid => {
                            prep.region = Some(0);
                            self.region_valid = true;
                        }
                        _ => {}
                    }
                }
                prep
            })
            .collect()
    }

    fn encode(&self, encoder: &mut wgpu::CommandEncoder, planned: &[&Planned], preps: &[Prep], timed: bool) {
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
            if p.stage == Stage::ContactCorrect(ContactPass::PostExtrapolation) && self.model.has_interfaces() {
                // This step's interface areas, summed by the first contact pass.
                let words = 2 * MAX_FIELDS * MAX_FIELDS;
                encoder.clear_buffer(&self.buffers.ftally, (4 * FTALLY_AREA_NOW) as u64, Some((4 * words) as u64));
            }
            if p.stage == Stage::ResetGrid && self.model.config.plastic {
                // The mean-dilatation sums start over with the grid.
                encoder.clear_buffer(&self.buffers.cells, 0, None);
            }
            if p.stage == Stage::BinParticles {
                // Empty every node's list; bin_particles refills them.
                let n = self.model.n_nodes() as u64;
                let head = buffers::bins_head(n as usize, self.buffers.tag_words);
                encoder.clear_buffer(&self.buffers.contact_list, 4 * head as u64, Some(4 * n));
            }
            if let Stage::ContactCorrect(pass) = p.stage {
                self.buffers.set_contact_pass(encoder, pass);
            }
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(p.stage.name()),
                timestamp_writes,
            });
            pass.set_bind_group(0, &self.buffers.bind_group, &[]);
            // All in the stage's one pass (one timestamp pair); wgpu orders the
            // dispatches with barriers where they share buffers. The kernels
            // dispatched indirectly have a layout of group 0 only: the
            // arguments are not bound as storage in their dispatches.
            let args = &self.buffers.dispatch_args;
            if let (Some(r), Some(k)) = (preps[i].region, &self.region) {
                pass.set_pipeline(&k[r]);
                pass.set_bind_group(1, &self.buffers.args_bind_group, &[]);
                pass.dispatch_workgroups(1, 1, 1);
            }
            match &p.compaction {
                Some(c) => {
                    if preps[i].list {
                        pass.set_pipeline(&c.nodes);
                        match c.nodes_indirect {
                            Some(offset) => pass.dispatch_workgroups_indirect(args, offset),
                            None => pass.dispatch_workgroups(c.nodes_groups.0, c.nodes_groups.1, 1),
                        }
                        pass.set_pipeline(&c.args);
                        pass.set_bind_group(1, &self.buffers.args_bind_group, &[]);
                        pass.dispatch_workgroups(1, 1, 1);
                    }
                    pass.set_pipeline(&p.pipeline);
                    pass.dispatch_workgroups_indirect(args, (4 * DISPATCH_CONTACT) as u64);
                }
                None => {
                    pass.set_pipeline(&p.pipeline);
                    match p.indirect {
                        Some(offset) => pass.dispatch_workgroups_indirect(args, offset),
                        None => pass.dispatch_workgroups(p.groups.0, p.groups.1, 1),
                    }
                }
            }
        }
    }

    fn check(&mut self) -> Result<(), SolverError> {
        self.ctx.check().map_err(SolverError::from)
    }

    /// GPU time of each stage of the last whole step, in seconds, where the
    /// adapter has timestamp queries and `GpuOptions::timestamps` asked for
    /// them (`None` otherwise). Waits for the GPU.
    pub fn stage_timings(&mut self) -> Result<Option<Vec<(&'static str, f64)>>, SolverError> {
        let Some(t) = &self.timestamps else {
            return Ok(None);
        };
        if t.names.is_empty() {
            return Ok(Some(Vec::new()));
        }
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &t.resolve, t.names.len() as u64 * 16)?;
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        let out = t
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| (*n, ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * t.period_ns as f64 * 1e-9))
            .collect();
        Ok(Some(out))
    }

    /// Wait until the GPU has finished everything submitted so far.
    pub fn finish(&mut self) -> Result<(), SolverError> {
        self.ctx
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Device(format!("waiting for the GPU: {e}")))?;
        self.check()
    }
}

impl Solver for GpuSolver {
    fn stage_timings(&mut self) -> Result<Option<Vec<(&'static str, f64)>>, SolverError> {
        GpuSolver::stage_timings(self)
    }

    fn adapter(&self) -> Option<String> {
        Some(self.ctx.info.name.clone())
    }

    fn backend(&self) -> String {
        self.ctx.describe()
    }

    fn set_time(&mut self, time: f64) {
        self.buffers.write_step(&self.ctx.queue, &self.model.step_params(time));
    }

    fn run_stage(&mut self, stage: Stage) -> Result<(), SolverError> {
        let planned = match self.plan.iter().position(|p| p.stage == stage) {
            Some(i) => i,
            None => match self.plan_stage(stage)? {
                Some(p) => {
                    self.plan.push(p);
                    self.plan.len() - 1
                }
                None => return Ok(()),
            },
        };
        let preps = self.prepare(&[planned]);
        let mut encoder = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(stage.name()) });
        self.encode(&mut encoder, &[&self.plan[planned]], &preps, false);
        self.ctx.queue.submit([encoder.finish()]);
        Ok(())
    }

    fn step(&mut self) -> Result<(), SolverError> {
        self.check()?;
        self.set_time(self.step as f64 * self.model.dt);
        let preps = self.prepare(&(0..self.n_step).collect::<Vec<_>>());
        let mut encoder = self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("step") });
        {
            // The step's stages are the first `n_step` entries of the plan, in order.
            let planned: Vec<&Planned> = self.plan[..self.n_step].iter().collect();
            self.encode(&mut encoder, &planned, &preps, true);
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
        let out = read_buffers(
            &self.ctx.device,
            &self.ctx.queue,
            &[(&self.buffers.particles, n), (&self.buffers.status, (STATUS_WORDS * 4) as u64)],
        )?;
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

    fn plastic(&mut self) -> Result<Vec<PlasticState>, SolverError> {
        if !self.model.has_plastic() {
            return Ok(Vec::new());
        }
        self.check()?;
        let n = self.buffers.n_particles as u64 * std::mem::size_of::<PlasticState>() as u64;
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &self.buffers.plastic, n)?;
        self.check()?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    fn nodes(&mut self) -> Result<Vec<f32>, SolverError> {
        self.check()?;
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &self.buffers.nodes, (self.buffers.node_words * 4) as u64)?;
        self.check()?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    fn node_tags(&mut self) -> Result<Vec<u32>, SolverError> {
        if self.buffers.tag_words == 0 {
            return Ok(Vec::new());
        }
        self.check()?;
        // The tags lie in the node list buffer (gpu::buffers::tags_start).
        let start = buffers::tags_start(self.model.n_nodes());
        let end = start + self.buffers.tag_words;
        let bytes = read_buffer(&self.ctx.device, &self.ctx.queue, &self.buffers.contact_list, (end * 4) as u64)?;
        self.check()?;
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(words[start..end].to_vec())
    }

    fn take_tally(&mut self) -> Result<ContactTally, SolverError> {
        self.check()?;
        let out = read_buffers(
            &self.ctx.device,
            &self.ctx.queue,
            &[
                (&self.buffers.tally, (TALLY_WORDS * 4) as u64),
                (&self.buffers.ftally, (FTALLY_TALLY_WORDS * 4) as u64),
            ],
        )?;
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(&out[0]);
        let fwords: Vec<f32> = bytemuck::pod_collect_to_vec(&out[1]);
        self.ctx.queue.write_buffer(&self.buffers.tally, 0, bytemuck::cast_slice(&[0u32; TALLY_WORDS]));
        self.ctx
            .queue
            .write_buffer(&self.buffers.ftally, 0, bytemuck::cast_slice(&[0u32; FTALLY_TALLY_WORDS]));
        let mut t = ContactTally {
            contact_nodes: words[TALLY_CONTACT] as u64,
            no_normal_nodes: words[TALLY_NO_NORMAL] as u64,
            low_mass_nodes: words[TALLY_LOW_MASS] as u64,
            max_penetration: f32::from_bits(words[TALLY_MAX_PENETRATION]),
            friction_work: fwords[FTALLY_FRICTION_WORK] as f64,
            interface_energy: fwords[FTALLY_INTERFACE_ENERGY] as f64,
            interface_fallback_nodes: words[TALLY_INTERFACE_FALLBACK] as u64,
            interface_thin_nodes: words[TALLY_INTERFACE_THIN] as u64,
            interface_max_scale: f32::from_bits(words[TALLY_INTERFACE_MAX_SCALE]),
            slot_overflow_nodes: words[TALLY_SLOT_OVERFLOW] as u64,
            ..Default::default()
        };
        for f in 0..MAX_FIELDS {
            let r = TALLY_REACTION + 2 * f;
            t.reaction[f] = [f32::from_bits(words[r]) as f64, f32::from_bits(words[r + 1]) as f64];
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
