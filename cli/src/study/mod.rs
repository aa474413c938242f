//! `mmpm study`: accuracy against the analytic answers of the verification
//! problems (`docs/verification.md` V1, V2, V3, the imperfect interfaces V4,
//! V5, and V9's blocks on ramps drawn at 15°–45°) over cell sizes, shape functions, normal methods,
//! detection options and both backends, and a stability map (V1, V3) over the
//! time-step factor. Results and their discussion: `docs/accuracy.md`.
//!
//! Every run starts from a bundled scene (`scenes/*.toml`, embedded at compile
//! time) with a few edits of the parsed scene (cell size, normal method, shape
//! function, detection, lattice), validated as a file is, so what is measured
//! is what `mmpm run` would run on the same file. The edits that change the
//! geometry (V1: a floor and ramp at least one coarse cell thick and corners on
//! every level's lattice; V4, V5: grids the coarsest cells divide) are listed
//! in [`Problem::describe`].
//!
//! - [`problems`]: the problems, the variants compared, the scene edits;
//! - [`measures`]: the in-memory run, what it measures, fitted orders;
//! - [`stability`]: the stability map and its classes;
//! - [`report`]: CSV, charts and the printed report.
//!
//! Outputs (in the study's folder): `study_runs.csv` (one row per run and
//! measure), `study_orders.csv` (fitted convergence orders),
//! `study_stability.csv` (one row per stability-map run) and the charts
//! `study_*_time.png` (error against wall time), `study_*_h.png` (error against
//! cell size, with the fitted order in the legend) and `study_stability_*.png`
//! (the map as a grid). The library never prints: progress goes to the `log`
//! callback of [`run_study`].

pub mod measures;
pub mod problems;
pub mod report;
pub mod stability;

pub use measures::{fit_order, fit_orders, geometric_penetration, measure, slope, solve, ConvergenceRow, Measure, OrderFit, Watched};
pub use problems::{
    build_model, raw_scene, time_step_factor, with_time_step_factor, Detection, NormalChoice, Problem, Variant, G, V1_FIT_FROM, V1_MU, V2_FIT_FROM,
};
pub use report::{orders_csv, runs_csv, stability_csv, stability_grid, FigureLabel, ORDERS_HEADER, RUNS_HEADER, STABILITY_HEADER};
pub use stability::{
    classify, map_rows, stability_run, Class, MapRowSpec, StabilityRow, BOUND_ENERGY_GROWTH, BOUND_V1_ACCEL, BOUND_V3_CELLS, BOUND_V3_ENERGY_LOSS, FACTORS,
};

use crate::common::{create_dir, Backends, OutputError};
use mmpm::backend::Device;
use mmpm::gpu::{GpuContext, GpuOptions};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("study scene {problem} ({variant}): {message}")]
    Scene { problem: String, variant: String, message: String },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("--backend {0} asked for the GPU, but no GPU adapter could be opened: {1}")]
    NoGpu(String, String),
}

/// What to run and where the files go.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// The coarse subset the tests run (seconds) instead of the full study (minutes).
    pub quick: bool,
    /// Which paths run the convergence series (the stability map always runs
    /// on the CPU path); `Both` runs the CPU series alone, with a note, when no
    /// GPU adapter opens.
    pub backends: Backends,
    pub gpu: GpuOptions,
    pub out_dir: PathBuf,
    /// The command line printed on every figure.
    pub command: String,
}

/// One convergence series: a problem and a method, on the levels given.
#[derive(Debug, Clone)]
pub struct SeriesSpec {
    pub problem: Problem,
    pub variant: Variant,
    pub levels: Vec<f64>,
}

fn series(problem: Problem, variants: &[Variant], levels: &[f64]) -> Vec<SeriesSpec> {
    variants
        .iter()
        .map(|v| SeriesSpec {
            problem,
            variant: *v,
            levels: levels.to_vec(),
        })
        .collect()
}

/// The convergence series on the CPU path.
pub fn cpu_series(quick: bool) -> Vec<SeriesSpec> {
    let b = Variant::BUNDLED;
    let n = Variant::normals;
    if quick {
        let mut s = series(Problem::V3Contact, &[b], &Problem::V3Contact.levels());
        s.extend(series(Problem::V3Single, &[b], &Problem::V3Single.levels()));
        s.extend(series(Problem::V1Flat, &[b], &Problem::V1Flat.levels()[..2]));
        s.extend(series(Problem::V9Ramp45, &[b], &Problem::V9Ramp45.levels()[..1]));
        return s;
    }
    let mut s = Vec::new();
    let flat = [
        b,
        b.linear(),
        n("avggrad", 1.0),
        n("avggrad", 2.0),
        n("maxgrad", 1.0),
        n("maxgrad", 2.0),
        n("maxvol", 1.0),
        n("maxvol", 2.0),
    ];
    s.extend(series(Problem::V1Flat, &flat, &Problem::V1Flat.levels()));
    let ramp = [b, b.grid_lattice(), n("avggrad", 1.0), n("avggrad", 2.0), n("maxgrad", 2.0), n("maxvol", 2.0)];
    s.extend(series(Problem::V1Ramp, &ramp, &Problem::V1Ramp.levels()));
    for p in [Problem::V2Roll, Problem::V2Slip] {
        s.extend(series(p, &[b, b.grid_lattice(), b.detection(Detection::Approach)], &p.levels()));
    }
    let disks = [
        b,
        b.linear(),
        n("maxgrad", 1.0),
        n("maxvol", 1.0),
        b.detection(Detection::Approach),
        b.detection(Detection::Displacement),
    ];
    s.extend(series(Problem::V3Contact, &disks, &Problem::V3Contact.levels()));
    s.extend(series(Problem::V3Contact, &[n("logistic", 1.0)], &Problem::V3Contact.levels()));
    s.extend(series(Problem::V3Single, &[b, b.linear()], &Problem::V3Single.levels()));
    for p in [Problem::V4Tension, Problem::V5Shear] {
        s.extend(series(p, &[b, b.linear()], &p.levels()));
    }
    // The defaults, then the same on grid-aligned lattices, then the defaults
    // before logistic normals (avggrad, no gap check; the ramp's exact normal),
    // then avggrad with the ramp's normal from its particles.
    let ramps = [
        b,
        b.grid_lattice(),
        Variant::geometry("avggrad").detection(Detection::Approach),
        n("avggrad", 1.0).detection(Detection::Approach),
    ];
    for p in Problem::V9 {
        s.extend(series(p, &ramps, &p.levels()));
    }
    s
}

/// The convergence series on the GPU: the bundled methods, on the two coarser
/// levels where the adapter is a software one (lavapipe is slow), else on all.
pub fn gpu_series(quick: bool, software: bool) -> Vec<SeriesSpec> {
    let b = Variant::BUNDLED;
    let take = |p: Problem| -> Vec<f64> {
        let l = p.levels();
        if quick {
            l[..1].to_vec()
        } else if software {
            l[..2].to_vec()
        } else {
            l.to_vec()
        }
    };
    let problems: &[Problem] = if quick {
        &[Problem::V3Contact]
    } else {
        &[
            Problem::V1Flat,
            Problem::V1Ramp,
            Problem::V2Roll,
            Problem::V2Slip,
            Problem::V3Contact,
            Problem::V3Single,
            Problem::V4Tension,
            Problem::V5Shear,
            Problem::V9Ramp25,
            Problem::V9Ramp45,
        ]
    };
    problems.iter().flat_map(|&p| series(p, &[b], &take(p))).collect()
}

/// The stability map's rows.
#[derive(Debug, Clone)]
pub struct StudyReport {
    pub runs: Vec<ConvergenceRow>,
    pub orders: Vec<OrderFit>,
    pub stability: Vec<StabilityRow>,
    pub label: FigureLabel,
    /// Files written, in order.
    pub files: Vec<PathBuf>,
    /// Why series were left out (no adapter, a GPU that cannot take a model).
    pub notes: Vec<String>,
    pub wall_seconds: f64,
}

fn run_series(spec: &SeriesSpec, device: &Device, rows: &mut Vec<ConvergenceRow>, log: &mut dyn FnMut(&str)) -> Result<(), StudyError> {
    for &h in &spec.levels {
        let model = build_model(spec.problem, &spec.variant, h)?;
        let method = spec.variant.label(spec.problem);
        let started = Instant::now();
        let (ms, steps, wall, status) = match solve(spec.problem, &model, device) {
            Ok(w) => {
                let ms = measure(spec.problem, &model, &w);
                let status = match &w.outcome.failure {
                    None => "ok".to_string(),
                    Some(f) => format!("failed: {}", f.to_string().lines().next().unwrap_or_default()),
                };
                (ms, w.outcome.steps, w.outcome.wall_seconds, status)
            }
            Err(e) => (Vec::new(), 0, started.elapsed().as_secs_f64(), format!("not run: {e}")),
        };
        let summary: Vec<String> = ms
            .iter()
            .filter(|m| m.error.is_finite())
            .map(|m| format!("{} {:+.3e}", m.name, m.error))
            .collect();
        log(&format!(
            "{} | {method} | {} | h = {h:.4e} m: {} in {wall:.2} s ({status})",
            spec.problem.id(),
            device.name(),
            summary.join(", ")
        ));
        let base = ConvergenceRow {
            problem: spec.problem,
            method: method.clone(),
            backend: device.name(),
            h,
            cells_across: spec.problem.cells_across(h),
            particles: model.particles.len(),
            steps,
            dt_factor: time_step_factor(&model),
            measure: Measure {
                name: "none",
                value: f64::NAN,
                exact: f64::NAN,
                error: f64::NAN,
                cells: f64::NAN,
            },
            wall_seconds: wall,
            status: status.clone(),
        };
        if ms.is_empty() {
            rows.push(base.clone());
        }
        for m in ms {
            rows.push(ConvergenceRow { measure: m, ..base.clone() });
        }
    }
    Ok(())
}

/// map on the CPU path, then the CSV files and charts in `opts.out_dir`.
pub fn run_study(opts: &StudyOptions, log: &mut dyn FnMut(&str)) -> Result<StudyReport, StudyError> {
    let started = Instant::now();
    let mut notes = Vec::new();
    let gpu = if !opts.backends.gpu() {
        None
    } else {
        match GpuContext::new(&opts.gpu) {
            Ok(ctx) => Some(Arc::new(ctx)),
            Err(e) if !opts.backends.cpu() => return Err(StudyError::NoGpu("gpu".into(), e.to_string())),
            Err(e) => {
                let note = format!("GPU series left out: no adapter opened ({e})");
                log(&note);
                notes.push(note);
                None
            }
        }
    };
    let adapter = gpu.as_ref().map_or("none (CPU path only)".to_string(), |c| c.describe());
    let label = FigureLabel::new(adapter, opts.command.clone());
    create_dir(&opts.out_dir)?;
    let mut runs = Vec::new();
    if opts.backends.cpu() {
        for s in cpu_series(opts.quick) {
            run_series(&s, &Device::CPU, &mut runs, log)?;
        }
    }
    if let Some(ctx) = &gpu {
        if ctx.is_software() && !opts.quick {
            notes.push(format!(
                "GPU series on the software adapter {} run the two coarser levels only (it is slow)",
                ctx.info.name
            ));
        }
        let device = Device::Gpu(ctx.clone());
        for s in gpu_series(opts.quick, ctx.is_software()) {
            run_series(&s, &device, &mut runs, log)?;
        }
    }
    let orders = fit_orders(&runs);
    for o in &orders {
        log(&format!(
            "order {} {} | {} | {}: p = {:.2}",
            o.problem.id(),
            o.measure,
            o.method,
            o.backend,
            o.order
        ));
    }
    let mut stability = Vec::new();
    for row in map_rows(opts.quick) {
        for &f in &row.factors {
            let r = stability_run(row.problem, &row.variant, row.h, f)?;
            log(&format!(
                "map {} | {} | factor {f}: {} ({}) in {:.2} s",
                r.problem.id(),
                r.method,
                r.class.name(),
                r.reason,
                r.wall_seconds
            ));
            stability.push(r);
        }
    }
    let mut report = StudyReport {
        runs,
        orders,
        stability,
        label,
        files: Vec::new(),
        notes,
        wall_seconds: 0.0,
    };
    report::write_files(&mut report, &opts.out_dir)?;
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}
