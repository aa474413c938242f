//! The CPU reference path: the same stages as the WGSL kernels, in f32, with
//! rayon across particles and nodes (deterministic for a given thread count).

mod contact;
mod g2p;
mod grid;
mod p2g;
mod stress;

use crate::error::SolverError;
use crate::model::{Model, Particle, PlasticState, StepParams};
use crate::physics::regression::ParticleBins;
use crate::physics::shape::with_stencil_size;
use crate::physics::ContactTally;
use crate::solver::Solver;
use crate::step::{stages, Stage};

pub struct CpuSolver {
    pub(crate) model: Model,
    pub(crate) particles: Vec<Particle>,
    /// One per particle in scenes with a plastic material, else empty.
    pub(crate) plastic: Vec<PlasticState>,
    /// The mean-dilatation sums, `model::cell::STRIDE` per (node, group), in
    /// scenes with a plastic material; else empty.
    pub(crate) cells: Vec<f32>,
    /// (node × slot × quantity), node-major: all slots of a node are adjacent.
    pub(crate) nodes: Vec<f32>,
    /// The sparse layout's slot tags and overflow word per node
    /// (model::NodeSlots); empty in the dense layout.
    pub(crate) tags: Vec<u32>,
    /// The sparse layout's slot of each particle's field at each node of its
    /// stencil (N² a particle, [`grid::NO_SLOT`] where the node overflowed
    /// without it), found by P2G (`find_slots`) and read by the gathers of
    /// the same step, before the particles move (`slots_found` says so);
    /// empty in the dense layout.
    pub(crate) particle_slots: Vec<u8>,
    pub(crate) slots_found: bool,
    /// The sparse layout's record of each particle's stencil: its first node
    /// and its field's slot tag ([`grid::OUTSIDE`] outside the grid), which
    /// claim_slots and find_slots read instead of the particles; empty in the
    /// dense layout. The gathers write it as they move the particles;
    /// claim_slots works it out from the particles where no gather has yet
    /// (`stencils_recorded`).
    pub(crate) particle_stencils: Vec<[u32; 2]>,
    pub(crate) stencils_recorded: bool,
    /// USL+ and USAVG+: each particle's displacement kept by
    /// `keep_positions` and swapped in and out by `swap_positions`; else empty.
    pub(crate) kept_positions: Vec<[f32; 2]>,
    /// One grid-sized buffer per thread: copy t > 0 takes thread t's
    /// scatters (the first thread adds into `nodes`) and is all zeros
    /// between them, copy 0 the gathers' packed node rates (`node_rates`).
    pub(crate) scratch: Vec<Vec<f32>>,
    /// The nodes touched since the last reset (everything outside is zero).
    pub(crate) active: grid::Region,
    pub(crate) step_params: StepParams,
    pub(crate) tally: ContactTally,
    /// The particles by nearest node, for regression normals (empty otherwise).
    pub(crate) bins: ParticleBins,
    /// First particle found outside the grid, non-finite or inverted.
    pub(crate) fault: Option<u32>,
    /// Per pair of groups (a·ng + b): the interface area its nodes saw in this
    /// step's first contact pass (A_c and gradient area, interleaved), the
    /// area at bonding, and the scale from them
    /// (physics::contact::interface_area_scale). `interface_bond` is
    /// empty where no pair is an interface; the scale is then 1.
    pub(crate) interface_now: Vec<f32>,
    pub(crate) interface_bond: Vec<f32>,
    pub(crate) interface_scale: Vec<f32>,
    stages: Vec<Stage>,
    step: u64,
    /// Wall seconds per stage of the step list, summed over steps, when timing.
    timings: Option<Vec<f64>>,
}

impl CpuSolver {
    pub fn new(model: &Model) -> CpuSolver {
        let slots = model.config.n_slots as usize;
        let len = model.n_nodes() * slots * model.config.node_stride();
        let threads = rayon::current_num_threads().max(1);
        let keys = model.groups.len() * model.groups.len();
        CpuSolver {
            model: model.without_particles(),
            particles: model.particles.clone(),
            plastic: model.initial_plastic(),
            cells: vec![0.0; model.cell_words()],
            nodes: vec![0.0; len],
            tags: if model.config.sparse {
                vec![0; model.n_nodes() * crate::model::NodeSlots::words(slots)]
            } else {
                Vec::new()
            },
            particle_slots: if model.config.sparse {
                vec![grid::NO_SLOT; model.particles.len() * with_stencil_size!(model.config.shape, N => N * N)]
            } else {
                Vec::new()
            },
            slots_found: false,
            stencils_recorded: false,
            kept_positions: if model.config.keeps_positions() {
                vec![[0.0; 2]; model.particles.len()]
            } else {
                Vec::new()
            },
            particle_stencils: if model.config.sparse {
                vec![grid::OUTSIDE; model.particles.len()]
            } else {
                Vec::new()
            },
            scratch: (0..threads).map(|_| vec![0.0; len]).collect(),
            active: grid::Region::EMPTY,
            step_params: model.step_params(0.0),
            tally: ContactTally::default(),
            bins: ParticleBins::default(),
            fault: None,
            interface_now: vec![0.0; 2 * keys],
            interface_bond: if model.has_interfaces() { vec![0.0; keys] } else { Vec::new() },
            interface_scale: vec![1.0; keys],
            stages: stages(&model.config),
            step: 0,
            timings: None,
        }
    }

    /// Time every stage from now on (a benchmark's per-stage breakdown).
    pub fn enable_timings(&mut self) {
        self.timings = Some(vec![0.0; self.stages.len()]);
    }
}

impl Solver for CpuSolver {
    fn backend(&self) -> String {
        format!("cpu ({} threads)", self.scratch.len())
    }

    fn set_time(&mut self, time: f64) {
        self.step_params = self.model.step_params(time);
    }

    fn run_stage(&mut self, stage: Stage) -> Result<(), SolverError> {
        match stage {
            Stage::ResetGrid => self.reset_grid(),
            Stage::ClaimSlots => self.claim_slots(),
            Stage::P2g { forces } => self.p2g(forces),
            Stage::BinParticles => self.bins.build(&self.model.params, &self.particles),
            Stage::ContactCorrect(pass) => self.contact_correct(pass),
            Stage::CellDilatation => self.cell_dilatation(),
            Stage::UpdateStress { fraction } => self.update_stress(fraction),
            Stage::CellStress => self.cell_stress(),
            Stage::GridForces => self.grid_forces(),
            Stage::UpdateMomenta => self.update_momenta(),
            Stage::GridBc => self.grid_bc(),
            Stage::G2p => self.g2p(),
            Stage::StressG2p => self.stress_g2p(),
            Stage::KeepPositions => self.keep_positions(),
            Stage::SwapPositions => self.swap_positions(),
        }
        Ok(())
    }

    fn step(&mut self) -> Result<(), SolverError> {
        self.set_time(self.step as f64 * self.model.dt);
        for i in 0..self.stages.len() {
            let start = self.timings.is_some().then(std::time::Instant::now);
            self.run_stage(self.stages[i])?;
            if let (Some(t), Some(s)) = (self.timings.as_mut(), start) {
                t[i] += s.elapsed().as_secs_f64();
            }
        }
        self.step += 1;
        if let Some(p) = self.fault {
            return Err(SolverError::fault(&self.model, self.step, self.step, p, &self.particles[p as usize]));
        }
        Ok(())
    }

    fn steps_done(&self) -> u64 {
        self.step
    }

    fn particles(&mut self) -> Result<Vec<Particle>, SolverError> {
        Ok(self.particles.clone())
    }

    fn plastic(&mut self) -> Result<Vec<PlasticState>, SolverError> {
        Ok(self.plastic.clone())
    }

    fn nodes(&mut self) -> Result<Vec<f32>, SolverError> {
        Ok(self.nodes.clone())
    }

    fn node_tags(&mut self) -> Result<Vec<u32>, SolverError> {
        Ok(self.tags.clone())
    }

    fn take_tally(&mut self) -> Result<ContactTally, SolverError> {
        Ok(std::mem::take(&mut self.tally))
    }

    fn stage_timings(&mut self) -> Result<Option<Vec<(&'static str, f64)>>, SolverError> {
        Ok(self.timings.as_mut().map(|t| {
            let out = self.stages.iter().zip(t.iter()).map(|(s, secs)| (s.name(), *secs)).collect();
            t.iter_mut().for_each(|x| *x = 0.0);
            out
        }))
    }
}
