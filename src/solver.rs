//! What both paths offer the driver, and how a run fails.

use crate::cpu::ContactTally;
use crate::model::{Model, Particle};
use crate::step::Stage;

#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("the run became unstable between steps {from} and {to}: particle {particle} (material '{material}') {what}\n  likely cause: {cause}")]
    Unstable {
        from: u64,
        to: u64,
        particle: u32,
        material: String,
        what: String,
        cause: String,
    },
    #[error("GPU error: {0}")]
    Gpu(String),
}

impl SolverError {
    /// Name what went wrong with the first bad particle and the likely cause.
    pub fn fault(model: &Model, from: u64, to: u64, index: u32, p: &Particle) -> SolverError {
        let material = model.scene.materials.get(p.material as usize).map_or("?".into(), |m| m.name.clone());
        let j = crate::cpu::materials::jacobian(p.disp_grad);
        let x = p.position();
        let finite = x.iter().chain(&p.v).chain(&p.stress).all(|v| v.is_finite());
        let (what, cause) = if !finite {
            (
                format!("has non-finite values (x = {:?}, v = {:?}, stress = {:?})", x, p.v, p.stress),
                "a time step too large for the material (lower run.cfl), or a stiff contact or interface".to_string(),
            )
        } else if !(j > 0.0) {
            (
                format!("is inverted (det F = {j:e})"),
                "an excessive deformation in one step: lower run.cfl or refine the grid".to_string(),
            )
        } else {
            (
                format!("left the grid at ({}, {}) with velocity ({}, {})", x[0], x[1], p.v[0], p.v[1]),
                "the body moved out of [grid]: enlarge the grid, add a wall (grid.bc), or shorten end_time".to_string(),
            )
        };
        SolverError::Unstable {
            from,
            to,
            particle: index,
            material,
            what,
            cause,
        }
    }
}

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
    fn run_stage(&mut self, stage: Stage);
    /// One whole step. A backend may notice a fault only at the next readback.
    fn step(&mut self) -> Result<(), SolverError>;
    fn steps_done(&self) -> u64;
    /// Current particles (a readback on the GPU); checks for faults.
    fn particles(&mut self) -> Result<Vec<Particle>, SolverError>;
    /// Node quantities, node-major (node, field, quantity).
    fn nodes(&mut self) -> Result<Vec<f32>, SolverError>;
    /// Contact counts and rigid reaction since the last call (summed over steps).
    fn take_tally(&mut self) -> Result<ContactTally, SolverError>;
    /// Seconds spent in each stage of the step list since the last call (CPU
    /// timers, or GPU timestamp queries), when the solver was asked to time.
    fn stage_timings(&mut self) -> Result<Option<Vec<(&'static str, f64)>>, SolverError> {
        Ok(None)
    }
}
