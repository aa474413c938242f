//! Benchmarks (`mmpm bench`): generated or bundled scenes timed on the CPU path
//! and on each GPU adapter, with per-stage breakdowns, and scaling sweeps
//! written as CSV and PNG charts.
//!
//! - [`cases`]: the generated scenes;
//! - [`timing`]: one measurement, and the paths it runs on;
//! - [`sweeps`]: the scaling mode;
//! - [`report`]: tables, CSV and charts.

pub mod cases;
pub mod report;
pub mod sweeps;
pub mod timing;

pub use cases::{case_model, case_scene, parse_method, scene_model, Case, CaseSpec};
pub use report::{fmt_rate, format_table, grid_chart, scaling_chart, scaling_csv, BenchReport};
pub use sweeps::{scaling, ScalingOptions, SweepPoint};
pub use timing::{
    bench, bench_solver, gpu_buffer_bytes, gpu_stage_times, open_targets, BenchOptions, BenchResult, StageSource, StageTimes, Target, STAGE_NAMES,
};

use crate::common::{cpu_model, create_dir, today_utc, write_file, Backends, OutputError};
use mmpm::gpu::{AtomicsMode, BackendChoice, GpuError};
use mmpm::model::Model;
use mmpm::output::chart::ChartError;
use mmpm::scene::{Method, SceneError};
use mmpm::SolverError;
use std::path::PathBuf;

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
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{0}")]
    Options(String),
}

/// What `mmpm bench` was asked for.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Generated case(s) to bench (ignored with `scene`).
    pub cases: Vec<Case>,
    /// Bench this scene file instead of a generated case.
    pub scene: Option<PathBuf>,
    /// Particles of the generated case (about; the block is whole cells).
    /// Default 262144; in the scaling mode, the grid sweep's (default 65536).
    pub particles: Option<usize>,
    /// Timed steps per round (default 40). Scaling mode: the most steps per
    /// point (default 400; each point runs about 1e7 particle-steps).
    pub steps: Option<u64>,
    /// Untimed steps before timing.
    pub warmup: u64,
    /// Timed rounds; the fastest is reported.
    pub repeat: usize,
    /// Update method of the generated cases.
    pub method: Method,
    pub backends: Backends,
    /// Only GPU adapters whose name contains this text.
    pub adapter: Option<String>,
    /// Only GPU adapters on this graphics API.
    pub gpu_api: BackendChoice,
    /// How the GPU path adds into node buffers.
    pub atomics: AtomicsMode,
    /// Sweep the particle count and the empty grid around a fixed block
    /// instead of timing one size.
    pub scaling: bool,
    /// Particle counts of the scaling sweep (empty: the default sizes).
    pub sizes: Vec<usize>,
    /// Grid scales (per direction) of the grid sweep (empty: the default scales).
    pub grid_scales: Vec<f64>,
    /// Output folder of the scaling mode.
    pub out: PathBuf,
    /// Also write the results to this file as CSV, in `bench_scaling.csv`'s
    /// columns (sweep `none` outside the scaling mode), for scripts.
    pub csv: Option<PathBuf>,
    /// The command line printed on every figure.
    pub command: String,
}

/// `mmpm bench`: the table for the asked cases and targets, or with
/// `scaling` both sweeps with their CSV and charts in `args.out`. `log`
/// hears progress lines (the library prints nothing itself).
pub fn run(args: &BenchConfig, log: &mut dyn FnMut(&str)) -> Result<BenchReport, BenchError> {
    let method = args.method;
    if args.steps == Some(0) || args.particles == Some(0) {
        return Err(BenchError::Options("--steps and --particles must be at least 1".into()));
    }
    let (targets, mut notes) = open_targets(args.backends, args.adapter.as_deref(), args.gpu_api, args.atomics, true)?;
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
        let points = scaling(&args.cases, method, &targets, &opts, log)?;
        create_dir(&args.out)?;
        let adapters: Vec<String> = targets
            .iter()
            .filter_map(|b| if let Target::Gpu { ctx, .. } = b { Some(ctx.info.name.clone()) } else { None })
            .collect();
        let sub = format!(
            "CPU: {} ({} threads); adapters: {}; method {}\n{}, {}",
            cpu_model(),
            rayon::current_num_threads(),
            if adapters.is_empty() { "none".to_string() } else { adapters.join(", ") },
            method.name(),
            today_utc(),
            args.command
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
                args.cases
                    .iter()
                    .map(|&c| {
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
            for b in &targets {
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
    if let Some(path) = &args.csv {
        let points: Vec<SweepPoint> = if args.scaling {
            report.sweep.clone()
        } else {
            report
                .results
                .iter()
                .map(|r| SweepPoint {
                    sweep: "none",
                    grid_scale: 1.0,
                    result: r.clone(),
                })
                .collect()
        };
        write_file(path, scaling_csv(&points).as_bytes())?;
        notes.push(format!("wrote {}", path.display()));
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
