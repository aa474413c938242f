//! The scaling mode's two sweeps: the particle count, and the empty grid
//! around a fixed block.

use super::cases::{case_model, Case, CaseSpec};
use super::report::fmt_rate;
use super::timing::{bench, BenchOptions, BenchResult, Target};
use super::BenchError;
use mmpm::error::SolverError;
use mmpm::gpu::GpuError;
use mmpm::scene::Method;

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

/// Run both sweeps for every case and target. `log` hears one line per point.
pub fn scaling(cases: &[Case], method: Method, targets: &[Target], opts: &ScalingOptions, log: &mut dyn FnMut(&str)) -> Result<Vec<SweepPoint>, BenchError> {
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
        for b in targets {
            let r = match bench(&model, b, spec.case.name(), &bo) {
                Ok(r) => r,
                // An adapter that cannot hold this size (a storage-buffer
                // limit) leaves the point out; the sweep goes on.
                Err(BenchError::Gpu(GpuError::Unsupported(why)))
                | Err(BenchError::Solver {
                    source: SolverError::Gpu(GpuError::Unsupported(why)),
                    ..
                }) => {
                    log(&format!(
                        "{sweep} sweep: {} on {}: {} particles left out: {why}",
                        spec.case.name(),
                        b.label(),
                        model.particles.len()
                    ));
                    continue;
                }
                Err(e) => return Err(e),
            };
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
