//! The stability map: runs over the time-step factor past the validated
//! limit, each classified stable, inaccurate or failed by stated bounds.

use super::measures::{measure, solve, Watched};
use super::problems::{build_model, with_time_step_factor, Detection, Problem, Variant, G, THETA_DEG, V1_MU};
use super::StudyError;
use mmpm::backend::Device;
use mmpm::model::Model;
use mmpm::output::history::HistoryRow;
use mmpm::sim::RunOutcome;
use mmpm::SolverError;

/// Stability-map bounds ("inaccurate" above them).
pub const BOUND_V1_ACCEL: f64 = 0.03;
pub const BOUND_V3_CELLS: f64 = 0.5;
pub const BOUND_V3_ENERGY_LOSS: f64 = 0.15;
/// "Failed" when the total energy grows by more than this fraction of its scale.
pub const BOUND_ENERGY_GROWTH: f64 = 0.10;

/// The time-step factors of the stability map: Δt = factor · h / c (c the
/// P-wave speed), i.e. the `cfl` number; above 1 the study sets Δt past the
/// scene validation's limit.
pub const FACTORS: [f64; 8] = [0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    Stable,
    /// The error is over the stated bound.
    Inaccurate,
    /// Non-finite, inverted or escaped particles (the solver's fault check),
    /// energy growth, or interpenetration.
    Failed,
}

impl Class {
    pub fn name(self) -> &'static str {
        match self {
            Class::Stable => "stable",
            Class::Inaccurate => "inaccurate",
            Class::Failed => "failed",
        }
    }
}

/// One run of the stability map.
#[derive(Debug, Clone)]
pub struct StabilityRow {
    pub problem: Problem,
    pub method: String,
    pub h: f64,
    pub factor: f64,
    pub steps: u64,
    pub class: Class,
    /// What decided the class.
    pub reason: String,
    /// The primary error (V1: relative acceleration error; V3: first contact in cells).
    pub error: f64,
    /// Largest energy growth, as a fraction of the energy scale.
    pub energy_growth: f64,
    /// Largest interpenetration of the particle domains, in cells.
    pub penetration_cells: f64,
    /// The contact pass's largest penetration estimate, in cells (not used to classify).
    pub solver_penetration_cells: f64,
    pub wall_seconds: f64,
}

/// Largest growth of the total energy over its start, as a fraction of the
/// energy in play. V1: kinetic + strain + gravity + friction work after the
/// gravity ramp, over the potential energy the exact motion releases by the end
/// (m g sin θ · ½ a t², t from the middle of the ramp); V3: kinetic + strain of
/// both disks over the initial.
fn energy_growth(problem: Problem, model: &Model, out: &RunOutcome) -> f64 {
    let n = model.materials.len();
    let steps = out.history.len() / n;
    if steps == 0 {
        return f64::NAN;
    }
    let at = |k: usize| &out.history[k * n..(k + 1) * n];
    let total = |rs: &[HistoryRow]| rs.iter().map(|r| r.kinetic_energy + r.strain_energy + r.gravity_energy).sum::<f64>() + rs[0].contact.friction_work;
    if problem.is_v3() {
        let e0 = total(at(0));
        return (0..steps).map(|k| total(at(k)) / e0 - 1.0).fold(f64::NEG_INFINITY, f64::max);
    }
    let ramp = model.scene.run.gravity_ramp;
    let Some(k0) = (0..steps).find(|&k| at(k)[0].time >= ramp) else { return 0.0 };
    let e0 = total(at(k0));
    let th = THETA_DEG.to_radians();
    let t = model.scene.run.end_time - ramp / 2.0;
    let mass = at(0)[0].mass;
    let scale = mass * G * th.sin() * 0.5 * G * (th.sin() - V1_MU * th.cos()) * t * t;
    (k0..steps).map(|k| (total(at(k)) - e0) / scale).fold(f64::NEG_INFINITY, f64::max)
}

/// Largest interpenetration in cells: the overlap of the particle domains
/// ([`geometric_penetration`]), an upper bound of the depth. (The contact pass's
/// own diagnostic, the largest negative gap estimate δ_n at a contact node, is
/// reported beside it but not used: it is a nodal estimate calibrated near
/// zero, and it reads over two cells on V3 runs at 40 and 80 cells whose
/// particle domains overlap by 0.6 cells.)
fn penetration_cells(model: &Model, run: &Watched) -> f64 {
    run.penetration / model.scene.grid.cell[0].min(model.scene.grid.cell[1])
}

/// The contact pass's largest penetration estimate (dcheck only), in cells.
fn solver_penetration_cells(model: &Model, run: &Watched) -> f64 {
    let h = model.scene.grid.cell[0].min(model.scene.grid.cell[1]);
    run.outcome.history.iter().map(|r| r.contact.penetration).fold(0.0, f64::max) / h
}

fn finite_history(out: &RunOutcome) -> bool {
    out.history
        .iter()
        .all(|r| r.x.iter().chain(&r.v).all(|v| v.is_finite()) && r.kinetic_energy.is_finite() && r.strain_energy.is_finite())
}

/// Classify a finished stability run.
pub fn classify(problem: Problem, model: &Model, run: &Watched) -> (Class, String, f64, f64, f64) {
    let out = &run.outcome;
    let growth = energy_growth(problem, model, out);
    let pen = penetration_cells(model, run);
    let ms = measure(problem, model, run);
    let error = if problem.is_v3() { ms[0].cells } else { ms[0].error };
    if let Some(f) = &out.failure {
        let what = match f {
            SolverError::Unstable { what, .. } => what.clone(),
            e => e.to_string(),
        };
        return (Class::Failed, format!("solver stopped at step {}: {what}", out.steps), error, growth, pen);
    }
    if !finite_history(out) {
        return (Class::Failed, "non-finite history".into(), error, growth, pen);
    }
    if growth > BOUND_ENERGY_GROWTH {
        let what = if problem.is_v3() {
            "kinetic + strain energy"
        } else {
            "energy balance (kinetic + strain + gravity + friction work)"
        };
        return (Class::Failed, format!("{what} grew by {:.0}%", 100.0 * growth), error, growth, pen);
    }
    if pen > 1.0 {
        return (Class::Failed, format!("interpenetration of {pen:.1} cells"), error, growth, pen);
    }
    if problem.is_v3() {
        let loss = -ms[1].error;
        if !(error.abs() <= BOUND_V3_CELLS) {
            return (
                Class::Inaccurate,
                format!("first contact {error:+.2} cells from geometric contact"),
                error,
                growth,
                pen,
            );
        }
        if !(loss <= BOUND_V3_ENERGY_LOSS) {
            return (Class::Inaccurate, format!("lost {:.0}% of the energy", 100.0 * loss), error, growth, pen);
        }
    } else if !(error.abs() <= BOUND_V1_ACCEL) {
        return (Class::Inaccurate, format!("acceleration {:+.1}% off", 100.0 * error), error, growth, pen);
    }
    (Class::Stable, "within bounds".into(), error, growth, pen)
}

/// One stability-map run on the CPU path.
pub fn stability_run(problem: Problem, variant: &Variant, h: f64, factor: f64) -> Result<StabilityRow, StudyError> {
    let model = with_time_step_factor(&build_model(problem, variant, h)?, factor);
    let run = solve(problem, &model, &Device::CPU).expect("the CPU path always takes a model");
    let (class, reason, error, energy_growth, penetration_cells) = classify(problem, &model, &run);
    let out = &run.outcome;
    Ok(StabilityRow {
        problem,
        method: variant.label(problem),
        h,
        factor,
        steps: out.steps,
        class,
        reason,
        error,
        energy_growth,
        penetration_cells,
        solver_penetration_cells: solver_penetration_cells(&model, &run),
        wall_seconds: out.wall_seconds,
    })
}

#[derive(Debug, Clone)]
pub struct MapRowSpec {
    pub problem: Problem,
    pub variant: Variant,
    pub h: f64,
    pub factors: Vec<f64>,
}

/// The stability map's rows.
pub fn map_rows(quick: bool) -> Vec<MapRowSpec> {
    let b = Variant::BUNDLED;
    let n = Variant::normals;
    let row = |problem, variant, h, factors: &[f64]| MapRowSpec {
        problem,
        variant,
        h,
        factors: factors.to_vec(),
    };
    if quick {
        return vec![
            row(Problem::V3Contact, b, 0.05, &[0.25, 1.0, 2.0]),
            row(Problem::V1Flat, b, 0.004, &[0.25, 2.0]),
        ];
    }
    let mut rows = Vec::new();
    let h1 = 0.002;
    for v in [b, n("avggrad", 1.0), n("avggrad", 2.0), n("maxgrad", 2.0), n("maxvol", 2.0)] {
        rows.push(row(Problem::V1Flat, v, h1, &FACTORS));
        rows.push(row(Problem::V1Flat, v.linear(), h1, &FACTORS));
    }
    rows.push(row(Problem::V1Flat, b.detection(Detection::Position), h1, &FACTORS));
    rows.push(row(Problem::V1Flat, n("avggrad", 2.0).detection(Detection::Position), h1, &FACTORS));
    rows.push(row(Problem::V1Ramp, b, h1, &FACTORS));
    rows.push(row(Problem::V1Ramp, b.linear(), h1, &FACTORS));
    for normals in ["avggrad", "maxgrad", "maxvol", "owngrad"] {
        for d in [Detection::Approach, Detection::Displacement, Detection::Position] {
            let v = n(normals, 1.0).detection(d);
            rows.push(row(Problem::V3Contact, v, 0.05, &FACTORS));
            rows.push(row(Problem::V3Contact, v.linear(), 0.05, &FACTORS));
        }
    }
    rows.push(row(Problem::V3Single, b, 0.05, &FACTORS));
    rows.push(row(Problem::V3Single, b.linear(), 0.05, &FACTORS));
    rows
}
