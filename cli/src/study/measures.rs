//! What a run measures against its analytic answer, the run itself (in memory,
//! watched for interpenetration), and the convergence orders fitted to the
//! measures over cell sizes.

use super::problems::{
    Problem, G, THETA_DEG, V1_FIT_FROM, V1_MU, V2_FIT_FROM, V2_RADIUS, V3_RADIUS, V4_DN, V4_ELONGATION, V4_L, V5_DT, V5_H, V5_U, V9_FIT_FROM, V9_MU, V9_RAMP,
    V9_RAMP_CENTRE,
};
use mmpm::backend::Device;
use mmpm::model::{Model, Particle};
use mmpm::output::history::HistoryRow;
use mmpm::scene::MaterialKind;
use mmpm::sim::{self, NoProgress, RunOptions, RunOutcome};
use mmpm::SolverError;

/// A finished (or stopped) run with what the study watches beyond the history.
#[derive(Debug)]
pub struct Watched {
    pub outcome: RunOutcome,
    /// Largest interpenetration of the bodies' particle domains seen at any
    /// output, m (see [`geometric_penetration`]).
    pub penetration: f64,
    /// The particles at the last output.
    pub particles: Vec<Particle>,
}

/// Run a model to its end time in memory, as [`mmpm::sim::run`] does (steps,
/// readback only at output times, the same history rows), and also look at the
/// particles at every output for interpenetration. A solver that stops
/// unstable is an outcome (`failure`), not an error; an error is a GPU that
/// cannot take the model.
pub fn solve(problem: Problem, model: &Model, device: &Device) -> Result<Watched, SolverError> {
    let mut solver = device.solver(model)?;
    let mut penetration = 0.0f64;
    let mut last_particles = Vec::new();
    let opts = RunOptions {
        out_dir: None,
        snapshots: false,
        vtk: false,
        max_steps: None,
    };
    let out = sim::run_watched(model, solver.as_mut(), &opts, &NoProgress, &mut |particles| {
        penetration = penetration.max(geometric_penetration(problem, particles));
        last_particles = particles.to_vec();
    })
    .expect("in-memory runs write no files");
    Ok(Watched {
        outcome: out,
        penetration,
        particles: last_particles,
    })
}

/// How far the particle domains of the two bodies overlap along the contact
/// normal, m (0 when they do not). V1: the block's particles (centre plus
/// half-width) below the support's surface plane (the support is rigid and does
/// not move); V3: the overlap of the two disks' extents along the line of
/// centres, which the head-on impact keeps as the contact normal. A single
/// field cannot interpenetrate; V2 is not watched (0).
pub fn geometric_penetration(problem: Problem, particles: &[Particle]) -> f64 {
    let half = |p: &Particle| p.half[0].max(p.half[1]) as f64;
    let proj = |p: &Particle, n: [f64; 2]| {
        let x = p.position();
        x[0] as f64 * n[0] + x[1] as f64 * n[1]
    };
    match problem {
        Problem::V1Flat | Problem::V1Ramp | Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => {
            let (_, n) = slope_frame(problem);
            // A point of the support's surface (the study geometry).
            let s0 = match problem.ramp_deg() {
                _ if problem == Problem::V1Flat => [0.0, 0.004],
                None => [0.03 - 0.004 * 0.5, 0.018 + 0.004 * 0.8660254037844386],
                Some(_) => [V9_RAMP_CENTRE[0] - n[0] * V9_RAMP[1] / 2.0, V9_RAMP_CENTRE[1] - n[1] * V9_RAMP[1] / 2.0],
            };
            let c = s0[0] * n[0] + s0[1] * n[1];
            particles
                .iter()
                .filter(|p| p.material == 0)
                .map(|p| proj(p, n) - c + half(p))
                .fold(0.0, f64::max)
        }
        Problem::V3Contact => {
            let n = [std::f64::consts::FRAC_1_SQRT_2, std::f64::consts::FRAC_1_SQRT_2];
            let a = particles
                .iter()
                .filter(|p| p.material == 0)
                .map(|p| proj(p, n) + half(p))
                .fold(f64::NEG_INFINITY, f64::max);
            let b = particles
                .iter()
                .filter(|p| p.material == 1)
                .map(|p| proj(p, n) - half(p))
                .fold(f64::INFINITY, f64::min);
            (a - b).max(0.0)
        }
        _ => 0.0,
    }
}

/// One measured quantity of a run against its analytic answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Measure {
    /// `a` (acceleration along the slope), `alpha` (dω/dt), `first_contact`
    /// (time of first interaction), `energy` (the total kinetic + strain energy
    /// over the initial where it is furthest from 1: a loss below 1, a gain above),
    /// `restitution` (rebound over impact speed; no analytic value).
    pub name: &'static str,
    pub value: f64,
    pub exact: f64,
    /// (value − exact)/|exact| (`energy`: value − 1), NaN where there is no answer.
    pub error: f64,
    /// The error in cells of relative travel (`first_contact` only), else NaN.
    pub cells: f64,
}

/// Least-squares slope of y(x).
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    if x.len() < 2 {
        return f64::NAN;
    }
    let (xm, ym) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    x.iter().zip(y).map(|(a, b)| (a - xm) * (b - ym)).sum::<f64>() / x.iter().map(|a| (a - xm) * (a - xm)).sum::<f64>()
}

/// Convergence order p of |error| ≈ C h^p: least squares of ln|e| on ln h over
/// the finite, non-zero errors (NaN with fewer than two).
pub fn fit_order(h: &[f64], error: &[f64]) -> f64 {
    let (x, y): (Vec<f64>, Vec<f64>) = h
        .iter()
        .zip(error)
        .filter(|(h, e)| e.is_finite() && **e != 0.0 && **h > 0.0)
        .map(|(h, e)| (h.ln(), e.abs().ln()))
        .unzip();
    slope(&x, &y)
}

fn rows(out: &RunOutcome, material: usize) -> Vec<&HistoryRow> {
    out.material_rows(material)
}

/// Unit vector down the slope, and the pair normal (from the body into the support).
fn slope_frame(problem: Problem) -> ([f64; 2], [f64; 2]) {
    let th = problem.ramp_deg().unwrap_or(THETA_DEG).to_radians();
    match problem {
        Problem::V1Flat => ([1.0, 0.0], [0.0, -1.0]),
        Problem::V1Ramp | Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => ([-th.cos(), -th.sin()], [th.sin(), -th.cos()]),
        _ => ([1.0, 0.0], [0.0, -1.0]),
    }
}

/// V3: relative approach speed and geometric contact time.
fn v3_contact() -> (f64, f64) {
    let v_rel = 2.0 * 0.1 * 2f64.sqrt();
    (v_rel, (0.5 * 2f64.sqrt() - 2.0 * V3_RADIUS) / v_rel)
}

/// First time material 0's centre-of-mass velocity departs from its start (by
/// 0.1% of the speed).
fn first_interaction(rows: &[&HistoryRow]) -> f64 {
    let v0 = rows[0].v;
    let tol = 1e-3 * v0[0].hypot(v0[1]);
    rows.iter().find(|r| (r.v[0] - v0[0]).hypot(r.v[1] - v0[1]) > tol).map_or(f64::NAN, |r| r.time)
}

/// The problem's measures from a finished run (NaN where the run stopped too early).
pub fn measure(problem: Problem, model: &Model, run: &Watched) -> Vec<Measure> {
    let out = &run.outcome;
    let th = THETA_DEG.to_radians();
    let rel = |name, value: f64, exact: f64| Measure {
        name,
        value,
        exact,
        error: (value - exact) / exact.abs(),
        cells: f64::NAN,
    };
    let h = model.scene.grid.cell[0];
    match problem {
        Problem::V1Flat | Problem::V1Ramp | Problem::V9Ramp15 | Problem::V9Ramp25 | Problem::V9Ramp35 | Problem::V9Ramp45 => {
            let (dir, _) = slope_frame(problem);
            // V9 turns the ramp and has its own friction; V1 is 30° at μ = 0.3.
            let (th, mu, from) = match problem.ramp_deg() {
                Some(deg) => (deg.to_radians(), V9_MU, V9_FIT_FROM),
                None => (th, V1_MU, V1_FIT_FROM),
            };
            let (t, v): (Vec<f64>, Vec<f64>) = rows(out, 0)
                .iter()
                .filter(|r| r.time >= from)
                .map(|r| (r.time, r.v[0] * dir[0] + r.v[1] * dir[1]))
                .unzip();
            let exact = G * (th.sin() - mu * th.cos());
            vec![rel("a", if t.len() >= 3 { slope(&t, &v) } else { f64::NAN }, exact)]
        }
        Problem::V2Roll | Problem::V2Slip => {
            let mu = if problem == Problem::V2Roll { 0.5 } else { 0.1 };
            let rs: Vec<&HistoryRow> = rows(out, 0).into_iter().filter(|r| r.time >= V2_FIT_FROM).collect();
            let t: Vec<f64> = rs.iter().map(|r| r.time).collect();
            let v: Vec<f64> = rs.iter().map(|r| r.v[0]).collect();
            let w: Vec<f64> = rs.iter().map(|r| r.omega).collect();
            let ok = t.len() >= 3;
            let (a, alpha) = if ok { (slope(&t, &v), slope(&t, &w)) } else { (f64::NAN, f64::NAN) };
            let (a_th, alpha_th) = if problem == Problem::V2Roll {
                (2.0 / 3.0 * G * th.sin(), -2.0 / 3.0 * G * th.sin() / V2_RADIUS)
            } else {
                (G * (th.sin() - mu * th.cos()), -2.0 * mu * G * th.cos() / V2_RADIUS)
            };
            vec![rel("a", a, a_th), rel("alpha", alpha, alpha_th)]
        }
        Problem::V3Contact | Problem::V3Single => {
            let (v_rel, t_c) = v3_contact();
            let (a, b) = (rows(out, 0), rows(out, 1));
            let t1 = if a.is_empty() { f64::NAN } else { first_interaction(&a) };
            let ended = out.failure.is_none() && out.steps >= model.n_steps;
            let mut first = rel("first_contact", t1, t_c);
            first.cells = (t1 - t_c) * v_rel / h;
            // The total energy where it is furthest from the initial (lost or gained).
            let e0 = a.first().map_or(f64::NAN, |r| r.kinetic_energy + r.strain_energy) + b.first().map_or(f64::NAN, |r| r.kinetic_energy + r.strain_energy);
            let e_far = a
                .iter()
                .zip(&b)
                .map(|(p, q)| (p.kinetic_energy + p.strain_energy + q.kinetic_energy + q.strain_energy) / e0)
                .fold(1.0, |m: f64, e| if (e - 1.0).abs() > (m - 1.0).abs() { e } else { m });
            let energy = if ended { e_far } else { f64::NAN };
            let d = [1.0 / 2f64.sqrt(), 1.0 / 2f64.sqrt()];
            let rest = match (a.first(), a.last()) {
                (Some(f), Some(l)) if ended => -(l.v[0] * d[0] + l.v[1] * d[1]) / (f.v[0] * d[0] + f.v[1] * d[1]),
                _ => f64::NAN,
            };
            vec![
                first,
                Measure {
                    name: "energy",
                    value: energy,
                    exact: 1.0,
                    error: energy - 1.0,
                    cells: f64::NAN,
                },
                Measure {
                    name: "restitution",
                    value: rest,
                    exact: f64::NAN,
                    error: f64::NAN,
                    cells: f64::NAN,
                },
            ]
        }
        Problem::V4Tension | Problem::V5Shear if run.particles.is_empty() || out.failure.is_some() => {
            let nan = |name| Measure {
                name,
                value: f64::NAN,
                exact: f64::NAN,
                error: f64::NAN,
                cells: f64::NAN,
            };
            if problem == Problem::V4Tension {
                vec![nan("jump"), nan("elongation")]
            } else {
                vec![nan("jump"), nan("tau")]
            }
        }
        Problem::V4Tension => {
            // As tests/verification/interface.rs: σ the bar's mean σ_xx at the end
            // of the hold; the jump from the two sides' displacement lines at the
            // interface; the elongation the stress implies against the imposed one.
            let ps = &run.particles;
            let (m1, m2) = (constrained_modulus(model, 0), constrained_modulus(model, 1));
            let sigma = mean(ps.iter().filter(|p| p.material < 2).map(|p| p.stress[0] as f64));
            let u_left = line_at(ps, 0, 0, 0, V4_L, |p| p.x0[0] > 0.004);
            let u_right = line_at(ps, 1, 0, 0, V4_L, |p| p.x0[0] < 0.036);
            let implied = sigma * (V4_L / m1 + V4_L / m2 + 1.0 / V4_DN);
            vec![rel("jump", u_right - u_left, sigma / V4_DN), rel("elongation", implied, V4_ELONGATION)]
        }
        Problem::V5Shear => {
            // τ the mean shear stress at mid-length (away from the free ends), the
            // jump from the layers' displacement lines at the interface.
            let ps = &run.particles;
            let (g1, g2) = (shear_modulus(model, 0), shear_modulus(model, 1));
            let mid = |p: &Particle| (p.x0[0] as f64 - 0.03).abs() < 0.004;
            let tau = mean(ps.iter().filter(|p| p.material < 2 && mid(p)).map(|p| p.stress[2] as f64));
            let below = line_at(ps, 0, 0, 1, V5_H, mid);
            let above = line_at(ps, 1, 0, 1, V5_H, mid);
            let tau_theory = V5_U / (V5_H / g1 + V5_H / g2 + 1.0 / V5_DT);
            vec![rel("jump", above - below, tau / V5_DT), rel("tau", tau, tau_theory)]
        }
    }
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

fn elastic_constants(model: &Model, material: usize) -> (f64, f64) {
    match model.scene.materials[material].kind {
        MaterialKind::LinearElastic { e, nu, .. } | MaterialKind::Elastic { e, nu, .. } | MaterialKind::Plastic { e, nu, .. } => (e, nu),
        MaterialKind::Rigid { .. } => (f64::NAN, f64::NAN),
    }
}

/// M = E(1−ν)/((1+ν)(1−2ν)).
fn constrained_modulus(model: &Model, material: usize) -> f64 {
    let (e, nu) = elastic_constants(model, material);
    e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
}

fn shear_modulus(model: &Model, material: usize) -> f64 {
    let (e, nu) = elastic_constants(model, material);
    e / (2.0 * (1.0 + nu))
}

/// Displacement component `k` of `material`'s particles (those `keep` selects),
/// fitted as a line in the initial coordinate `along` and evaluated at `at`.
fn line_at(ps: &[Particle], material: u32, k: usize, along: usize, at: f64, keep: impl Fn(&Particle) -> bool) -> f64 {
    let (x, y): (Vec<f64>, Vec<f64>) = ps
        .iter()
        .filter(|p| p.material == material && keep(p))
        .map(|p| (p.x0[along] as f64, p.u[k] as f64))
        .unzip();
    let s = slope(&x, &y);
    let n = x.len() as f64;
    let (xm, ym) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    ym + s * (at - xm)
}

/// One convergence run and one of its measures.
#[derive(Debug, Clone)]

pub struct ConvergenceRow {
    pub problem: Problem,
    pub method: String,
    pub backend: &'static str,
    pub h: f64,
    pub cells_across: f64,
    pub particles: usize,
    pub steps: u64,
    pub dt_factor: f64,
    pub measure: Measure,
    pub wall_seconds: f64,
    /// "ok", or why the run stopped.
    pub status: String,
}

/// A fitted convergence order for one series (problem, measure, method, backend).
#[derive(Debug, Clone)]
pub struct OrderFit {
    pub problem: Problem,
    pub measure: &'static str,
    pub method: String,
    pub backend: &'static str,
    pub levels: usize,
    pub order: f64,
}

/// Fit an order to every series with at least three levels.
pub fn fit_orders(runs: &[ConvergenceRow]) -> Vec<OrderFit> {
    let mut keys: Vec<(Problem, &'static str, String, &'static str)> = Vec::new();
    for r in runs {
        let k = (r.problem, r.measure.name, r.method.clone(), r.backend);
        if r.measure.exact.is_finite() && !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .filter_map(|(problem, measure, method, backend)| {
            let pts: Vec<&ConvergenceRow> = runs
                .iter()
                .filter(|r| r.problem == problem && r.measure.name == measure && r.method == method && r.backend == backend)
                .collect();
            if pts.len() < 3 {
                return None;
            }
            let h: Vec<f64> = pts.iter().map(|r| r.h).collect();
            let e: Vec<f64> = pts.iter().map(|r| r.measure.error).collect();
            Some(OrderFit {
                problem,
                measure,
                method,
                backend,
                levels: pts.len(),
                order: fit_order(&h, &e),
            })
        })
        .collect()
}
