//! What both paths offer the driver.

use crate::error::SolverError;
use crate::model::{Particle, PlasticState};
use crate::physics::ContactTally;
use crate::step::Stage;

/// One solver state on one backend. The host owns the order of stages.
pub trait Solver {
    /// "cpu (N threads)" or the adapter's name and atomics mode.
    fn backend(&self) -> String;
    /// The GPU adapter's name; `None` on the CPU path.
    fn adapter(&self) -> Option<String> {
        None
    }
    /// Per-step constants (gravity ramp, rigid velocities) at time t.
    fn set_time(&mut self, time: f64);
    /// Run one stage alone (for stage-by-stage comparisons).
    fn run_stage(&mut self, stage: Stage) -> Result<(), SolverError>;
    /// One whole step. A backend may notice a fault only at the next readback.
    fn step(&mut self) -> Result<(), SolverError>;
    fn steps_done(&self) -> u64;
    /// Current particles (a readback on the GPU); checks for faults.
    fn particles(&mut self) -> Result<Vec<Particle>, SolverError>;
    /// The particles' plastic states (a readback on the GPU), one per particle
    /// in scenes with a plastic material, else none.
    fn plastic(&mut self) -> Result<Vec<PlasticState>, SolverError>;
    /// Node quantities, node-major (node, slot, quantity).
    fn nodes(&mut self) -> Result<Vec<f32>, SolverError>;
    /// The sparse layout's slot tags (model::NodeSlots), as `nodes` left
    /// them; empty in the dense layout.
    fn node_tags(&mut self) -> Result<Vec<u32>, SolverError>;
    /// Contact counts and rigid reaction since the last call (summed over steps).
    fn take_tally(&mut self) -> Result<ContactTally, SolverError>;
    /// Seconds spent in each stage of the step list since the last call (CPU
    /// timers, or GPU timestamp queries), when the solver was asked to time.
    fn stage_timings(&mut self) -> Result<Option<Vec<(&'static str, f64)>>, SolverError> {
        Ok(None)
    }
}
