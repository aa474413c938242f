//! `mmpm study`: accuracy against the analytic answers of the verification
//! problems (`docs/verification.md` V1, V2, V3 and the imperfect
//! interfaces V4, V5) over cell sizes, shape functions, normal methods,
//! detection options and both backends, and a stability map (V1, V3) over the
//! time-step factor. Results and their discussion: `docs/accuracy.md`.
//!
//! Every run starts from a bundled scene (`scenes/*.toml`, embedded here at
//! compile time) with a few textual edits (cell size, normal method, shape
//! function, detection, lattice), so what is measured is what `mmpm run` would
//! run on the same file. The edits that change the geometry (V1: a floor and
//! ramp at least one coarse cell thick and corners on every level's lattice;
//! V4, V5: grids the coarsest cells divide) are listed in [`Problem::describe`].
//!
//! Outputs (in the study's folder): `study_runs.csv` (one row per run and
//! measure), `study_orders.csv` (fitted convergence orders),
//! `study_stability.csv` (one row per stability-map run) and the charts
//! `study_*_time.png` (error against wall time), `study_*_h.png` (error against
//! cell size, with the fitted order in the legend) and `study_stability_*.png`
//! (the map as a grid). The library never prints: progress goes to the `log`
//! callback of [`run_study`].

use crate::cpu::CpuSolver;
use crate::error::SolverError;
use crate::gpu::{GpuContext, GpuOptions, GpuSolver};
use crate::model::Model;
use crate::model::Particle;
use crate::output::history::HistoryRow;
use crate::output::write_atomic;
use crate::scene::{MaterialKind, Scene};
use crate::sim::RunOutcome;
use crate::solver::Solver;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

const SLIDE_FLAT: &str = include_str!("../scenes/slide_flat.toml");
const SLIDE_RAMP: &str = include_str!("../scenes/slide_ramp.toml");
const ROLL_FLAT: &str = include_str!("../scenes/roll_flat.toml");
const DISKS_CONTACT: &str = include_str!("../scenes/disks_contact.toml");
const DISKS_SINGLE: &str = include_str!("../scenes/disks_single_field.toml");
const INTERFACE_TENSION: &str = include_str!("../scenes/interface_tension.toml");
const INTERFACE_SHEAR: &str = include_str!("../scenes/interface_shear.toml");

/// V4: interface normal stiffness, block lengths, height and the grip's travel (interface_tension.toml).
const V4_DN: f64 = 5.0e6;
const V4_L: f64 = 0.02;
const V4_ELONGATION: f64 = 2.0e-6;
/// V5: interface tangential stiffness, layer heights and the grip's travel (interface_shear.toml).
const V5_DT: f64 = 1.0e7;
const V5_H: f64 = 0.005;
const V5_U: f64 = 2.0e-6;

/// Standard gravity, m/s² (the scenes' |g|).
pub const G: f64 = 9.80665;
const THETA_DEG: f64 = 30.0;
/// V1 Coulomb friction.
pub const V1_MU: f64 = 0.3;
/// V1: the acceleration is fitted from this time on (after the 10 ms gravity ramp).
pub const V1_FIT_FROM: f64 = 0.015;
/// V2: fitted from this time on (after the 5 ms gravity ramp).
pub const V2_FIT_FROM: f64 = 0.01;
const V2_RADIUS: f64 = 0.01;
/// V3: disk radius, initial speed of each disk along (1, 1)/√2 ·√2 = (0.1, 0.1).
const V3_RADIUS: f64 = 0.2;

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

#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("study scene {problem} ({variant}): {message}")]
    Scene { problem: String, variant: String, message: String },
    #[error("{path}: cannot write: {message}\n  fix: check that the folder exists and is writable, or pass another --out")]
    Output { path: String, message: String },
    #[error("--backend {0} asked for the GPU, but no GPU adapter could be opened: {1}")]
    NoGpu(String, String),
}

/// One verification problem as the study poses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Problem {
    /// V1, flat floor with gravity tilted 30°, μ = 0.3 (slide_flat.toml).
    V1Flat,
    /// V1, ramp drawn at 30° (slide_ramp.toml).
    V1Ramp,
    /// V2, disk rolling (μ = 0.5) on a floor with gravity tilted 30° (roll_flat.toml).
    V2Roll,
    /// V2, disk slipping (μ = 0.1).
    V2Slip,
    /// V3, two disks, multimaterial frictionless contact (disks_contact.toml).
    V3Contact,
    /// V3, two disks in one velocity field (disks_single_field.toml).
    V3Single,
    /// V4, two blocks in series joined by a soft normal interface, pulled
    /// quasi-statically (interface_tension.toml).
    V4Tension,
    /// V5, a bilayer in simple shear joined by a tangential interface (interface_shear.toml).
    V5Shear,
}

impl Problem {
    pub fn id(self) -> &'static str {
        match self {
            Problem::V1Flat => "V1 flat",
            Problem::V1Ramp => "V1 ramp",
            Problem::V2Roll => "V2 roll",
            Problem::V2Slip => "V2 slip",
            Problem::V3Contact => "V3 contact",
            Problem::V3Single => "V3 single field",
            Problem::V4Tension => "V4 tension",
            Problem::V5Shear => "V5 shear",
        }
    }
    pub fn file(self) -> &'static str {
        match self {
            Problem::V1Flat => "scenes/slide_flat.toml",
            Problem::V1Ramp => "scenes/slide_ramp.toml",
            Problem::V2Roll | Problem::V2Slip => "scenes/roll_flat.toml",
            Problem::V3Contact => "scenes/disks_contact.toml",
            Problem::V3Single => "scenes/disks_single_field.toml",
            Problem::V4Tension => "scenes/interface_tension.toml",
            Problem::V5Shear => "scenes/interface_shear.toml",
        }
    }
    /// What the study changes in the bundled scene besides the variant's options.
    pub fn describe(self) -> &'static str {
        match self {
            Problem::V1Flat => "grid 48 × 28 mm, floor 4 mm thick (0..48 × 0..4 mm), block 20 × 20 mm at (4, 4) mm, end_time 45 ms",
            Problem::V1Ramp => {
                "grid 60 × 52 mm, ramp 56 × 8 mm centred at (30, 18) mm, block 20 × 20 mm on it 12 mm up-slope of the ramp centre, end_time 45 ms"
            }
            Problem::V2Roll => "as bundled (μ = 0.5)",
            Problem::V2Slip => "friction 0.1",
            Problem::V3Contact | Problem::V3Single => "output every 0.4·h s, 0.11 cells of relative travel",
            Problem::V4Tension => "grid 48 × 4 mm instead of 50 × 4 mm, so that 4 mm cells fit",
            Problem::V5Shear => "grid 60 × 15 mm and grip 10–12.5 mm instead of 60 × 13 and 10–12 mm, so that 5 mm cells fit",
        }
    }
    fn is_v3(self) -> bool {
        matches!(self, Problem::V3Contact | Problem::V3Single)
    }
    /// Cell sizes of the convergence study, coarse to fine (halving).
    pub fn levels(self) -> [f64; 3] {
        match self {
            Problem::V1Flat | Problem::V1Ramp => [0.004, 0.002, 0.001],
            Problem::V2Roll | Problem::V2Slip => [0.002, 0.001, 0.0005],
            Problem::V3Contact | Problem::V3Single => [1.0 / 20.0, 1.0 / 40.0, 1.0 / 80.0],
            Problem::V4Tension => [0.004, 0.002, 0.001],
            Problem::V5Shear => [0.005, 0.0025, 0.00125],
        }
    }
    /// The scene's characteristic length in cells at cell size h (block side,
    /// disk radius, V4 block length, V5 layer height).
    pub fn cells_across(self, h: f64) -> f64 {
        match self {
            Problem::V1Flat | Problem::V1Ramp => 0.02 / h,
            Problem::V2Roll | Problem::V2Slip => V2_RADIUS / h,
            Problem::V3Contact | Problem::V3Single => V3_RADIUS / h,
            Problem::V4Tension => V4_L / h,
            Problem::V5Shear => V5_H / h,
        }
    }
}

/// Which surface normal the contact uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormalChoice {
    /// As bundled: the pair's `normal` (V1, V2) or the default avggrad (V3).
    Bundled,
    /// A gradient method (`maxgrad`, `maxvol`, `avggrad`, `owngrad`) and rigid_bias;
    /// the pair's `normal` row key is removed.
    Method(&'static str, f64),
}

/// Contact detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Detection {
    /// As bundled (approach only for V1; position check for V2 and V3 contact).
    Bundled,
    /// Approach only (`dcheck = false`).
    Approach,
    /// Approach and the displacement check (`dcheck = true`, no contact_position).
    Displacement,
    /// Approach and the position check (`dcheck = true`, `contact_position = 0.8`).
    Position,
}

/// One method: the options that change between series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    pub normals: NormalChoice,
    /// `true`: linear shape functions instead of uGIMP.
    pub linear: bool,
    pub detection: Detection,
    /// Particles on the grid-aligned lattice instead of the bundled body/polar lattice.
    pub grid_lattice: bool,
}

impl Variant {
    pub const BUNDLED: Variant = Variant {
        normals: NormalChoice::Bundled,
        linear: false,
        detection: Detection::Bundled,
        grid_lattice: false,
    };

    pub fn normals(normals: &'static str, rigid_bias: f64) -> Variant {
        Variant {
            normals: NormalChoice::Method(normals, rigid_bias),
            ..Variant::BUNDLED
        }
    }
    pub fn linear(self) -> Variant {
        Variant { linear: true, ..self }
    }
    pub fn detection(self, detection: Detection) -> Variant {
        Variant { detection, ..self }
    }
    pub fn grid_lattice(self) -> Variant {
        Variant { grid_lattice: true, ..self }
    }

    /// A short name for legends and tables, e.g. "avggrad rb2, linear" (uGIMP
    /// shape functions unless it says linear).
    pub fn label(&self, problem: Problem) -> String {
        let mut s = match self.normals {
            NormalChoice::Bundled if problem == Problem::V3Single => "single field".to_string(),
            NormalChoice::Bundled if problem.is_v3() => "avggrad".to_string(),
            NormalChoice::Bundled if matches!(problem, Problem::V4Tension | Problem::V5Shear) => "interface".to_string(),
            NormalChoice::Bundled => "specified".to_string(),
            NormalChoice::Method(m, rb) if problem.is_v3() => {
                let _ = rb;
                m.to_string()
            }
            NormalChoice::Method(m, rb) => format!("{m} rb{rb}"),
        };
        if self.grid_lattice {
            s += ", grid lattice";
        }
        match self.detection {
            Detection::Bundled => {}
            Detection::Approach => s += ", approach",
            Detection::Displacement => s += ", displacement",
            Detection::Position => s += ", position",
        }
        if self.linear {
            s += ", linear";
        }
        s
    }
}

fn replace(text: &mut String, from: &str, to: &str, problem: Problem, variant: &Variant) -> Result<(), StudyError> {
    if !text.contains(from) {
        return Err(StudyError::Scene {
            problem: problem.id().into(),
            variant: variant.label(problem),
            message: format!("{} has no '{from}' (the bundled scene changed; update src/study.rs)", problem.file()),
        });
    }
    *text = text.replace(from, to);
    Ok(())
}

/// Drop every line that starts with `prefix` (after indentation).
fn drop_lines(text: &mut String, prefix: &str) {
    *text = text.lines().filter(|l| !l.trim_start().starts_with(prefix)).map(|l| format!("{l}\n")).collect();
}

/// The scene text of one run: the bundled file with the study's edits.
pub fn scene_text(problem: Problem, variant: &Variant, h: f64) -> Result<String, StudyError> {
    let mut t = match problem {
        Problem::V1Flat => SLIDE_FLAT,
        Problem::V1Ramp => SLIDE_RAMP,
        Problem::V2Roll | Problem::V2Slip => ROLL_FLAT,
        Problem::V3Contact => DISKS_CONTACT,
        Problem::V3Single => DISKS_SINGLE,
        Problem::V4Tension => INTERFACE_TENSION,
        Problem::V5Shear => INTERFACE_SHEAR,
    }
    .to_string();
    let r = |t: &mut String, a: &str, b: &str| replace(t, a, b, problem, variant);
    match problem {
        Problem::V1Flat => {
            r(&mut t, "size = [0.05, 0.026]", "size = [0.048, 0.028]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            r(&mut t, "min = [0.0, 0.0], max = [0.05, 0.003]", "min = [0.0, 0.0], max = [0.048, 0.004]")?;
            r(
                &mut t,
                "min = [0.005, 0.003], max = [0.025, 0.023]",
                "min = [0.004, 0.004], max = [0.024, 0.024]",
            )?;
            r(&mut t, "end_time = 0.06", "end_time = 0.045")?;
        }
        Problem::V1Ramp => {
            r(&mut t, "size = [0.06, 0.05]", "size = [0.06, 0.052]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            r(
                &mut t,
                "min = [0.0, 0.0155], max = [0.06, 0.0185]",
                "min = [0.002, 0.014], max = [0.058, 0.022]",
            )?;
            r(
                &mut t,
                "min = [0.024642304845, 0.022959292144], max = [0.044642304845, 0.042959292144]",
                "min = [0.023392304845, 0.026124355653], max = [0.043392304845, 0.046124355653]",
            )?;
            r(&mut t, "end_time = 0.06", "end_time = 0.045")?;
        }
        Problem::V2Roll | Problem::V2Slip => {
            r(&mut t, "cell = 0.0005", &format!("cell = {h}"))?;
            if problem == Problem::V2Slip {
                r(&mut t, "friction = 0.5", "friction = 0.1")?;
            }
        }
        Problem::V3Contact | Problem::V3Single => {
            let n = (1.0 / h).round() as u32;
            r(&mut t, "cells = [20, 20]", &format!("cells = [{n}, {n}]"))?;
            drop_lines(&mut t, "output_interval");
            r(&mut t, "[run]\n", &format!("[run]\noutput_interval = {}\n", 0.4 * h))?;
        }
        Problem::V4Tension => {
            r(&mut t, "size = [0.05, 0.004]", "size = [0.048, 0.004]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            // The constants the measures use (a presence check).
            r(
                &mut t,
                "dn_tension = 5.0e6\ndn_compression = 5.0e6",
                "dn_tension = 5.0e6\ndn_compression = 5.0e6",
            )?;
        }
        Problem::V5Shear => {
            r(&mut t, "size = [0.06, 0.013]", "size = [0.06, 0.015]")?;
            r(&mut t, "cell = 0.001", &format!("cell = {h}"))?;
            r(&mut t, "min = [0.0, 0.01], max = [0.06, 0.012]", "min = [0.0, 0.01], max = [0.06, 0.0125]")?;
            r(&mut t, "dt = 1.0e7", "dt = 1.0e7")?;
        }
    }
    if let NormalChoice::Method(m, rb) = variant.normals {
        if problem == Problem::V3Single {
            return Err(StudyError::Scene {
                problem: problem.id().into(),
                variant: variant.label(problem),
                message: "a single field has no contact normals".into(),
            });
        }
        drop_lines(&mut t, "normal =");
        r(&mut t, "[multimaterial]\n", &format!("[multimaterial]\nnormals = \"{m}\"\nrigid_bias = {rb}\n"))?;
    }
    if variant.linear {
        if t.contains("shape = \"uGIMP\"") {
            r(&mut t, "shape = \"uGIMP\"", "shape = \"linear\"")?;
        } else {
            r(&mut t, "[run]\n", "[run]\nshape = \"linear\"\n")?;
        }
    }
    if variant.detection != Detection::Bundled {
        if problem == Problem::V3Single {
            return Err(StudyError::Scene {
                problem: problem.id().into(),
                variant: variant.label(problem),
                message: "a single field has no contact detection".into(),
            });
        }
        drop_lines(&mut t, "dcheck");
        drop_lines(&mut t, "contact_position");
        let add = match variant.detection {
            Detection::Approach | Detection::Bundled => "",
            Detection::Displacement => "dcheck = true\n",
            Detection::Position => "dcheck = true\ncontact_position = 0.8\n",
        };
        r(&mut t, "[multimaterial]\n", &format!("[multimaterial]\n{add}"))?;
    }
    if variant.grid_lattice {
        match problem {
            Problem::V1Ramp => r(&mut t, "lattice = \"body\"", "lattice = \"grid\"")?,
            Problem::V2Roll | Problem::V2Slip => r(&mut t, "lattice = \"polar\"", "lattice = \"grid\"")?,
            _ => {} // already on the grid lattice
        }
    }
    Ok(t)
}

/// The model of one run at the bundled time-step factor.
pub fn build_model(problem: Problem, variant: &Variant, h: f64) -> Result<Model, StudyError> {
    let text = scene_text(problem, variant, h)?;
    let err = |e: &dyn std::fmt::Display| StudyError::Scene {
        problem: problem.id().into(),
        variant: variant.label(problem),
        message: e.to_string(),
    };
    let file = format!("{} (study: h = {h:.4e} m, {})", problem.file(), variant.label(problem));
    let scene = Scene::parse(&text, &file).map_err(|e| err(&e))?;
    Model::build(&scene).map_err(|e| err(&e))
}

/// The model with Δt = factor · h/c (the stable limit of the scene validation),
/// also past it: the study's way beyond validation. The number of steps follows
/// so that the end time stays.
pub fn with_time_step_factor(model: &Model, factor: f64) -> Model {
    let mut m = model.clone();
    m.dt = factor * m.scene.stable_dt();
    m.n_steps = (m.scene.run.end_time / m.dt).ceil() as u64;
    m
}

/// The time-step factor a model runs at.
pub fn time_step_factor(model: &Model) -> f64 {
    model.dt / model.scene.stable_dt()
}

/// Which backend runs a series.
#[derive(Clone)]
pub enum Backend {
    Cpu,
    Gpu(Arc<GpuContext>),
}

impl Backend {
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Gpu(_) => "gpu",
        }
    }
}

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

/// Run a model to its end time in memory, as [`crate::sim::run`] does (steps,
/// readback only at output times, the same history rows), and also look at the
/// particles at every output for interpenetration. A solver that stops
/// unstable is an outcome (`failure`), not an error; an error is a GPU that
/// cannot take the model.
pub fn solve(problem: Problem, model: &Model, backend: &Backend) -> Result<Watched, SolverError> {
    let mut solver: Box<dyn Solver> = match backend {
        Backend::Cpu => Box::new(CpuSolver::new(model)),
        Backend::Gpu(ctx) => Box::new(GpuSolver::with_context(ctx.clone(), model)?),
    };
    let mut penetration = 0.0f64;
    let mut last_particles = Vec::new();
    let opts = crate::sim::RunOptions {
        out_dir: None,
        snapshots: false,
        vtk: false,
        max_steps: None,
    };
    let out = crate::sim::run_watched(model, solver.as_mut(), &opts, &crate::sim::NoProgress, &mut |particles| {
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
        Problem::V1Flat | Problem::V1Ramp => {
            let (_, n) = slope_frame(problem);
            // A point of the support's surface (the study geometry).
            let s0 = if problem == Problem::V1Flat {
                [0.0, 0.004]
            } else {
                [0.03 - 0.004 * 0.5, 0.018 + 0.004 * 0.8660254037844386]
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
    let th = THETA_DEG.to_radians();
    match problem {
        Problem::V1Ramp => ([-th.cos(), -th.sin()], [th.sin(), -th.cos()]),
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
        Problem::V1Flat | Problem::V1Ramp => {
            let (dir, _) = slope_frame(problem);
            let (t, v): (Vec<f64>, Vec<f64>) = rows(out, 0)
                .iter()
                .filter(|r| r.time >= V1_FIT_FROM)
                .map(|r| (r.time, r.v[0] * dir[0] + r.v[1] * dir[1]))
                .unzip();
            let exact = G * (th.sin() - V1_MU * th.cos());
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
            // As tests/verification_interface.rs: σ the bar's mean σ_xx at the end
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
        MaterialKind::LinearElastic { e, nu, .. } | MaterialKind::Elastic { e, nu, .. } => (e, nu),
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

/// Stability-map classes.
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
    let run = solve(problem, &model, &Backend::Cpu).expect("the CPU path always takes a model");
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

// ---------------------------------------------------------------------------
// The study: series, runs, fits, files.

/// Which backends run the convergence series (the stability map always runs on
/// the CPU path).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StudyBackend {
    Cpu,
    Gpu,
    /// The CPU path and a GPU adapter (CPU only, with a note, when none opens).
    Both,
}

/// `mmpm study` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct StudyArgs {
    /// The coarse subset the tests run (seconds) instead of the full study (minutes).
    #[arg(long)]
    pub quick: bool,
    /// Which backends run the convergence series.
    #[arg(long, value_enum, default_value = "both")]
    pub backend: StudyBackend,
    /// Take the GPU adapter whose name contains this text (see `mmpm adapters`).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Output folder for the CSV files and charts (default: out/study).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// What to run and where the files go.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub quick: bool,
    pub backend: StudyBackend,
    pub gpu: GpuOptions,
    pub out_dir: PathBuf,
    /// The command line printed on every figure.
    pub command: String,
}

impl StudyOptions {
    pub fn from_args(args: &StudyArgs, command: String) -> StudyOptions {
        StudyOptions {
            quick: args.quick,
            backend: args.backend,
            gpu: GpuOptions {
                adapter: args.adapter.clone(),
                ..Default::default()
            },
            out_dir: args.out.clone().unwrap_or_else(|| PathBuf::from("out").join("study")),
            command,
        }
    }
}

/// One convergence series: a problem and a method, on the levels given.
#[derive(Debug, Clone)]
pub struct SeriesSpec {
    pub problem: Problem,
    pub variant: Variant,
    pub levels: Vec<f64>,
}

/// One row of the stability map: a problem and a method at one cell size, over [`FACTORS`].
#[derive(Debug, Clone)]
pub struct MapRowSpec {
    pub problem: Problem,
    pub variant: Variant,
    pub h: f64,
    pub factors: Vec<f64>,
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
    s.extend(series(Problem::V3Single, &[b, b.linear()], &Problem::V3Single.levels()));
    for p in [Problem::V4Tension, Problem::V5Shear] {
        s.extend(series(p, &[b, b.linear()], &p.levels()));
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
        ]
    };
    problems.iter().flat_map(|&p| series(p, &[b], &take(p))).collect()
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

/// Adapter, CPU, date and command: the label every figure and table carries.
#[derive(Debug, Clone)]
pub struct FigureLabel {
    /// The GPU adapter's description, or "none".
    pub adapter: String,
    pub cpu: String,
    /// UTC, YYYY-MM-DD.
    pub date: String,
    pub command: String,
}

impl FigureLabel {
    pub fn lines(&self) -> String {
        format!("GPU: {}\nCPU: {}; {}\n{}", self.adapter, self.cpu, self.date, self.command)
    }
}

/// "Intel(R) Xeon(R) Processor, 2 threads" from /proc/cpuinfo where there is one.
pub fn cpu_name() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split(':').nth(1))
            .map(|s| s.trim().to_string())
    });
    format!(
        "{}, {} threads",
        model.unwrap_or_else(|| std::env::consts::ARCH.to_string()),
        rayon::current_num_threads()
    )
}

/// Today's date (UTC) as YYYY-MM-DD, from the system clock.
pub fn today() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (y, m, d) = civil_from_days(secs.div_euclid(86_400));
    format!("{y:04}-{m:02}-{d:02}")
}

/// Days since 1970-01-01 → (year, month, day), proleptic Gregorian (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// Everything the study measured.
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

fn run_series(spec: &SeriesSpec, backend: &Backend, rows: &mut Vec<ConvergenceRow>, log: &mut dyn FnMut(&str)) -> Result<(), StudyError> {
    for &h in &spec.levels {
        let model = build_model(spec.problem, &spec.variant, h)?;
        let method = spec.variant.label(spec.problem);
        let started = Instant::now();
        let (ms, steps, wall, status) = match solve(spec.problem, &model, backend) {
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
            backend.name(),
            summary.join(", ")
        ));
        let base = ConvergenceRow {
            problem: spec.problem,
            method: method.clone(),
            backend: backend.name(),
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

fn io_err(path: &Path, e: impl std::fmt::Display) -> StudyError {
    StudyError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn csv_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else {
        String::new()
    }
}

/// Quote a CSV field that holds a comma or quote.
fn csv_text(s: &str) -> String {
    if s.contains(',') || s.contains('"') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub const RUNS_HEADER: &str = "problem,measure,method,backend,h,cells_across,particles,steps,dt_factor,value,exact,error,error_cells,wall_s,status";
pub const ORDERS_HEADER: &str = "problem,measure,method,backend,levels,order";
pub const STABILITY_HEADER: &str = "problem,method,h,dt_factor,steps,class,reason,error,energy_growth,penetration_cells,solver_penetration_cells,wall_s";

pub fn runs_csv(runs: &[ConvergenceRow]) -> String {
    let mut s = format!("{RUNS_HEADER}\n");
    for r in runs {
        let m = &r.measure;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.3},{},{},{:.4},{},{},{},{},{:.4},{}",
            csv_text(r.problem.id()),
            m.name,
            csv_text(&r.method),
            r.backend,
            csv_num(r.h),
            r.cells_across,
            r.particles,
            r.steps,
            r.dt_factor,
            csv_num(m.value),
            csv_num(m.exact),
            csv_num(m.error),
            csv_num(m.cells),
            r.wall_seconds,
            csv_text(&r.status)
        );
    }
    s
}

pub fn orders_csv(orders: &[OrderFit]) -> String {
    let mut s = format!("{ORDERS_HEADER}\n");
    for o in orders {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            csv_text(o.problem.id()),
            o.measure,
            csv_text(&o.method),
            o.backend,
            o.levels,
            csv_num(o.order)
        );
    }
    s
}

pub fn stability_csv(rows: &[StabilityRow]) -> String {
    let mut s = format!("{STABILITY_HEADER}\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{:.4}",
            csv_text(r.problem.id()),
            csv_text(&r.method),
            csv_num(r.h),
            r.factor,
            r.steps,
            r.class.name(),
            csv_text(&r.reason),
            csv_num(r.error),
            csv_num(r.energy_growth),
            csv_num(r.penetration_cells),
            csv_num(r.solver_penetration_cells),
            r.wall_seconds
        );
    }
    s
}

/// Run the study: convergence series on the backends asked for, the stability
/// map on the CPU path, then the CSV files and charts in `opts.out_dir`.
pub fn run_study(opts: &StudyOptions, log: &mut dyn FnMut(&str)) -> Result<StudyReport, StudyError> {
    let started = Instant::now();
    let mut notes = Vec::new();
    let gpu = if opts.backend == StudyBackend::Cpu {
        None
    } else {
        match GpuContext::new(&opts.gpu) {
            Ok(ctx) => Some(Arc::new(ctx)),
            Err(e) if opts.backend == StudyBackend::Gpu => return Err(StudyError::NoGpu("gpu".into(), e.to_string())),
            Err(e) => {
                let note = format!("GPU series left out: no adapter opened ({e})");
                log(&note);
                notes.push(note);
                None
            }
        }
    };
    let label = FigureLabel {
        adapter: gpu.as_ref().map_or("none (CPU path only)".to_string(), |c| c.describe()),
        cpu: cpu_name(),
        date: today(),
        command: opts.command.clone(),
    };
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| io_err(&opts.out_dir, e))?;
    let mut runs = Vec::new();
    if opts.backend != StudyBackend::Gpu {
        for s in cpu_series(opts.quick) {
            run_series(&s, &Backend::Cpu, &mut runs, log)?;
        }
    }
    if let Some(ctx) = &gpu {
        if ctx.is_software() && !opts.quick {
            notes.push(format!(
                "GPU series on the software adapter {} run the two coarser levels only (it is slow)",
                ctx.info.name
            ));
        }
        let backend = Backend::Gpu(ctx.clone());
        for s in gpu_series(opts.quick, ctx.is_software()) {
            run_series(&s, &backend, &mut runs, log)?;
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
    write_files(&mut report, &opts.out_dir)?;
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

// ---------------------------------------------------------------------------
// Files: CSV, charts, the stability grid.

/// One chart group: the problems and the measures it plots.
struct ChartGroup {
    file: &'static str,
    title: &'static str,
    measures: &'static [&'static str],
    problems: &'static [Problem],
}

const CHARTS: [ChartGroup; 7] = [
    ChartGroup {
        file: "v1_a",
        title: "V1 sliding block (mu = 0.3, 30 deg): |relative error in a|",
        measures: &["a"],
        problems: &[Problem::V1Flat, Problem::V1Ramp],
    },
    ChartGroup {
        file: "v2_a",
        title: "V2 disk on a 30 deg slope: |relative error in a|",
        measures: &["a"],
        problems: &[Problem::V2Roll, Problem::V2Slip],
    },
    ChartGroup {
        file: "v2_alpha",
        title: "V2 disk on a 30 deg slope: |relative error in d(omega)/dt|",
        measures: &["alpha"],
        problems: &[Problem::V2Roll, Problem::V2Slip],
    },
    ChartGroup {
        file: "v3_first_contact",
        title: "V3 disk impact: |first interaction - geometric contact| / contact time",
        measures: &["first_contact"],
        problems: &[Problem::V3Contact, Problem::V3Single],
    },
    ChartGroup {
        file: "v3_energy",
        title: "V3 disk impact: largest |E/E0 - 1| of the total energy",
        measures: &["energy"],
        problems: &[Problem::V3Contact, Problem::V3Single],
    },
    ChartGroup {
        file: "v4_v5_jump",
        title: "V4 / V5 imperfect interface: |relative error in the jump| against stress / D",
        measures: &["jump"],
        problems: &[Problem::V4Tension, Problem::V5Shear],
    },
    ChartGroup {
        file: "v4_v5_load",
        title: "V4 elongation implied by the stress, V5 shear stress: |relative error|",
        measures: &["elongation", "tau"],
        problems: &[Problem::V4Tension, Problem::V5Shear],
    },
];

/// One line of a chart.
struct ChartLine {
    name: String,
    problem: Problem,
    measure: &'static str,
    method: String,
    backend: &'static str,
    /// (h, wall seconds, |error|).
    points: Vec<(f64, f64, f64)>,
}

fn chart_series(runs: &[ConvergenceRow], g: &ChartGroup) -> Vec<ChartLine> {
    let mut out: Vec<ChartLine> = Vec::new();
    for r in runs.iter().filter(|r| g.measures.contains(&r.measure.name) && g.problems.contains(&r.problem)) {
        let short = match r.problem {
            Problem::V1Flat => "flat",
            Problem::V1Ramp => "ramp",
            Problem::V2Roll => "roll",
            Problem::V2Slip => "slip",
            Problem::V3Contact | Problem::V3Single => "",
            Problem::V4Tension => "V4",
            Problem::V5Shear => "V5",
        };
        let what = if g.measures.len() > 1 {
            format!("{} ", r.measure.name)
        } else {
            String::new()
        };
        let name = format!(
            "{}{}{what}{}",
            if r.backend == "gpu" { "GPU: " } else { "" },
            if short.is_empty() { String::new() } else { format!("{short} ") },
            r.method
        );
        let p = (r.h, r.wall_seconds, r.measure.error.abs());
        match out.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push(p),
            None => out.push(ChartLine {
                name,
                problem: r.problem,
                measure: r.measure.name,
                method: r.method.clone(),
                backend: r.backend,
                points: vec![p],
            }),
        }
    }
    out
}

fn write_charts(report: &StudyReport, dir: &Path, files: &mut Vec<PathBuf>) -> Result<(), StudyError> {
    use crate::output::chart::{LineChart, Series};
    for g in &CHARTS {
        let ss = chart_series(&report.runs, g);
        if ss.is_empty() {
            continue;
        }
        let order = |l: &ChartLine| {
            report
                .orders
                .iter()
                .find(|o| o.problem == l.problem && o.measure == l.measure && o.method == l.method && o.backend == l.backend)
                .map(|o| o.order)
        };
        let time = LineChart {
            title: format!("{}\nagainst wall time (uGIMP unless marked linear)\n{}", g.title, report.label.lines()),
            x_label: "wall time per run (s)".into(),
            y_label: "|error|".into(),
            x_log: true,
            y_log: true,
            series: ss
                .iter()
                .map(|s| Series::new(s.name.clone(), s.points.iter().map(|p| (p.1, p.2)).collect()))
                .collect(),
            ..Default::default()
        };
        let cell = LineChart {
            title: format!(
                "{}\nagainst cell size (p: fitted order; uGIMP unless marked linear)\n{}",
                g.title,
                report.label.lines()
            ),
            x_label: "cell size h (m)".into(),
            y_label: "|error|".into(),
            x_log: true,
            y_log: true,
            series: ss
                .iter()
                .map(|s| {
                    let name = match order(s) {
                        Some(p) if p.is_finite() => format!("{} (p = {p:.2})", s.name),
                        _ => s.name.clone(),
                    };
                    Series::new(name, s.points.iter().map(|p| (p.0, p.2)).collect())
                })
                .collect(),
            ..Default::default()
        };
        for (chart, suffix) in [(time, "time"), (cell, "h")] {
            let path = dir.join(format!("study_{}_{suffix}.png", g.file));
            chart.save(&path, 1600, 800).map_err(|e| io_err(&path, e))?;
            files.push(path);
        }
    }
    for (file, problems) in [("v1", [Problem::V1Flat, Problem::V1Ramp]), ("v3", [Problem::V3Contact, Problem::V3Single])] {
        let rows: Vec<&StabilityRow> = report.stability.iter().filter(|r| problems.contains(&r.problem)).collect();
        if rows.is_empty() {
            continue;
        }
        let img = stability_grid(&rows, &report.label);
        let path = dir.join(format!("study_stability_{file}.png"));
        let bytes = crate::output::chart::encode_png(&img).map_err(|e| io_err(&path, e))?;
        write_atomic(&path, &bytes).map_err(|e| io_err(&path, e))?;
        files.push(path);
    }
    Ok(())
}

const STABLE_COLOR: [u8; 3] = [0, 158, 115];
const INACCURATE_COLOR: [u8; 3] = [240, 228, 66];
const FAILED_COLOR: [u8; 3] = [213, 94, 0];

fn class_color(c: Class) -> [u8; 3] {
    match c {
        Class::Stable => STABLE_COLOR,
        Class::Inaccurate => INACCURATE_COLOR,
        Class::Failed => FAILED_COLOR,
    }
}

/// "V3 contact, h = 1/20 | avggrad, linear".
fn map_row_name(r: &StabilityRow) -> String {
    let h = if r.problem.is_v3() {
        format!("1/{}", (1.0 / r.h).round())
    } else {
        format!("{} mm", r.h * 1e3)
    };
    format!("{}, h = {h} | {}", r.problem.id(), r.method)
}

/// The stability map as a grid: one row per (problem, method), one column per
/// time-step factor, each cell coloured and lettered by its class.
pub fn stability_grid(rows: &[&StabilityRow], label: &FigureLabel) -> image::RgbImage {
    use crate::output::font::{draw_text, text_width, LINE};
    let k = 2u32;
    let line = (LINE * k) as i64;
    let mut factors: Vec<f64> = rows.iter().map(|r| r.factor).collect();
    factors.sort_by(f64::total_cmp);
    factors.dedup();
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        let n = map_row_name(r);
        if !names.contains(&n) {
            names.push(n);
        }
    }
    let title = format!(
        "Stability map: time-step factor (dt = factor * h / c) against method (uGIMP unless marked linear)\n{}",
        label.lines()
    );
    let legend = [
        (Class::Stable, "S stable".to_string()),
        (
            Class::Inaccurate,
            format!(
                "I inaccurate: V1 |error in a| > {:.0}%, V3 first contact > {} cell off or > {:.0}% energy lost",
                100.0 * BOUND_V1_ACCEL,
                BOUND_V3_CELLS,
                100.0 * BOUND_V3_ENERGY_LOSS
            ),
        ),
        (
            Class::Failed,
            format!(
                "F failed: solver stopped (non-finite, inverted, left the grid), energy grew > {:.0}%, or interpenetration > 1 cell",
                100.0 * BOUND_ENERGY_GROWTH
            ),
        ),
    ];
    let margin = 16i64;
    let name_w = names.iter().map(|n| text_width(n, k)).max().unwrap_or(0) as i64;
    let (cw, ch) = (64i64, 28i64);
    let title_lines: Vec<&str> = title.lines().collect();
    let grid_x = margin + name_w + 12;
    let grid_y = margin + line * title_lines.len() as i64 + 8 + line;
    let legend_w = legend.iter().map(|l| text_width(&l.1, k) as i64 + 28).max().unwrap_or(0);
    let title_w = title_lines.iter().map(|l| text_width(l, k) as i64).max().unwrap_or(0);
    let width = (grid_x + cw * factors.len() as i64 + margin)
        .max(margin * 2 + legend_w)
        .max(margin * 2 + title_w);
    let height = grid_y + ch * names.len() as i64 + 12 + line * legend.len() as i64 + margin;
    let mut img = image::RgbImage::from_pixel(width as u32, height as u32, image::Rgb([255, 255, 255]));
    let text = [30u8, 30, 30];
    for (i, l) in title_lines.iter().enumerate() {
        draw_text(&mut img, margin, margin + line * i as i64, l, k, text);
    }
    let fill = |img: &mut image::RgbImage, x: i64, y: i64, w: i64, h: i64, c: [u8; 3]| {
        for yy in y.max(0)..(y + h).min(img.height() as i64) {
            for xx in x.max(0)..(x + w).min(img.width() as i64) {
                img.put_pixel(xx as u32, yy as u32, image::Rgb(c));
            }
        }
    };
    for (j, f) in factors.iter().enumerate() {
        let s = format!("{f}");
        let x = grid_x + cw * j as i64 + (cw - text_width(&s, k) as i64) / 2;
        draw_text(&mut img, x, grid_y - line, &s, k, text);
    }
    for (i, n) in names.iter().enumerate() {
        let y = grid_y + ch * i as i64;
        draw_text(&mut img, margin, y + (ch - 7 * k as i64) / 2, n, k, text);
        for (j, f) in factors.iter().enumerate() {
            let x = grid_x + cw * j as i64;
            let Some(r) = rows.iter().find(|r| map_row_name(r) == *n && r.factor == *f) else {
                fill(&mut img, x + 1, y + 1, cw - 2, ch - 2, [235, 235, 235]);
                continue;
            };
            fill(&mut img, x + 1, y + 1, cw - 2, ch - 2, class_color(r.class));
            let s = &r.class.name()[..1].to_uppercase();
            let ink = if r.class == Class::Inaccurate { text } else { [255, 255, 255] };
            draw_text(&mut img, x + (cw - text_width(s, k) as i64) / 2, y + (ch - 7 * k as i64) / 2, s, k, ink);
        }
    }
    let ly = grid_y + ch * names.len() as i64 + 12;
    for (i, (c, s)) in legend.iter().enumerate() {
        let y = ly + line * i as i64;
        fill(&mut img, margin, y, 18, 7 * k as i64, class_color(*c));
        draw_text(&mut img, margin + 26, y, s, k, text);
    }
    img
}

fn write_files(report: &mut StudyReport, dir: &Path) -> Result<(), StudyError> {
    let mut files = Vec::new();
    for (name, text) in [
        ("study_runs.csv", runs_csv(&report.runs)),
        ("study_orders.csv", orders_csv(&report.orders)),
        ("study_stability.csv", stability_csv(&report.stability)),
    ] {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes()).map_err(|e| io_err(&path, e))?;
        files.push(path);
    }
    write_charts(report, dir, &mut files)?;
    report.files = files;
    Ok(())
}

// ---------------------------------------------------------------------------
// The printed report: Markdown tables.

fn sci(v: f64) -> String {
    if v.is_finite() {
        format!("{v:+.2e}")
    } else {
        "—".into()
    }
}

impl std::fmt::Display for StudyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "# mmpm study\n")?;
        writeln!(f, "{}\n", self.label.lines().replace('\n', "  \n"))?;
        for n in &self.notes {
            writeln!(f, "- {n}")?;
        }
        writeln!(f, "\n## Convergence: relative error (wall seconds) per cell size\n")?;
        let mut groups: Vec<(Problem, &'static str)> = Vec::new();
        for r in &self.runs {
            if r.measure.name != "none" && !groups.contains(&(r.problem, r.measure.name)) {
                groups.push((r.problem, r.measure.name));
            }
        }
        for (p, m) in groups {
            let rs: Vec<&ConvergenceRow> = self.runs.iter().filter(|r| r.problem == p && r.measure.name == m).collect();
            let mut hs: Vec<f64> = rs.iter().map(|r| r.h).collect();
            hs.sort_by(|a, b| b.total_cmp(a));
            hs.dedup();
            writeln!(f, "### {} — {m} ({})\n", p.id(), p.describe())?;
            write!(f, "| method | backend |")?;
            for h in &hs {
                write!(f, " h = {:.3e} m ({:.1} cells) |", h, p.cells_across(*h))?;
            }
            writeln!(f, " order p |")?;
            writeln!(f, "|---|---|{}---|", "---|".repeat(hs.len()))?;
            let mut keys: Vec<(String, &'static str)> = Vec::new();
            for r in &rs {
                if !keys.contains(&(r.method.clone(), r.backend)) {
                    keys.push((r.method.clone(), r.backend));
                }
            }
            for (method, backend) in keys {
                write!(f, "| {method} | {backend} |")?;
                for h in &hs {
                    match rs.iter().find(|r| r.method == method && r.backend == backend && r.h == *h) {
                        Some(r) if m == "restitution" => write!(f, " {:.3} ({:.2} s) |", r.measure.value, r.wall_seconds)?,
                        Some(r) if m == "first_contact" => write!(f, " {} = {:+.2} cells ({:.2} s) |", sci(r.measure.error), r.measure.cells, r.wall_seconds)?,
                        Some(r) if r.status != "ok" => write!(f, " {} ({:.2} s, {}) |", sci(r.measure.error), r.wall_seconds, r.status)?,
                        Some(r) => write!(f, " {} ({:.2} s) |", sci(r.measure.error), r.wall_seconds)?,
                        None => write!(f, " |")?,
                    }
                }
                let o = self
                    .orders
                    .iter()
                    .find(|o| o.problem == p && o.measure == m && o.method == method && o.backend == backend);
                writeln!(f, " {} |", o.map_or("—".to_string(), |o| format!("{:.2}", o.order)))?;
            }
            writeln!(f)?;
        }
        writeln!(f, "## Stability map (S stable, I inaccurate, F failed)\n")?;
        let mut factors: Vec<f64> = self.stability.iter().map(|r| r.factor).collect();
        factors.sort_by(f64::total_cmp);
        factors.dedup();
        write!(f, "| problem | method | h (m) |")?;
        for x in &factors {
            write!(f, " {x} |")?;
        }
        writeln!(f)?;
        writeln!(f, "|---|---|---|{}", "---|".repeat(factors.len()))?;
        let mut keys: Vec<(Problem, String, f64)> = Vec::new();
        for r in &self.stability {
            if !keys.iter().any(|k| k.0 == r.problem && k.1 == r.method && k.2 == r.h) {
                keys.push((r.problem, r.method.clone(), r.h));
            }
        }
        for (p, method, h) in &keys {
            write!(f, "| {} | {method} | {h} |", p.id())?;
            for x in &factors {
                match self
                    .stability
                    .iter()
                    .find(|r| r.problem == *p && r.method == *method && r.h == *h && r.factor == *x)
                {
                    Some(r) => write!(f, " {} |", &r.class.name()[..1].to_uppercase())?,
                    None => write!(f, " |")?,
                }
            }
            writeln!(f)?;
        }
        writeln!(f, "\nWhy each run that is not stable was classified so:\n")?;
        for r in self.stability.iter().filter(|r| r.class != Class::Stable) {
            writeln!(
                f,
                "- {} | {} | factor {}: {} — {}",
                r.problem.id(),
                r.method,
                r.factor,
                r.class.name(),
                r.reason
            )?;
        }
        writeln!(f, "\nFiles:")?;
        for p in &self.files {
            writeln!(f, "- {}", p.display())?;
        }
        writeln!(f, "\nStudy wall time: {:.1} s", self.wall_seconds)
    }
}
