//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod nairn;
pub mod skip;

use mmpm::cpu::CpuSolver;
use mmpm::sim::{run, NoProgress, RunOptions, RunOutcome};
use mmpm::{Model, Scene};
use std::path::PathBuf;

/// The scene's rect covering `x` along and `y` across a frame turned by `deg`
/// about `centre`.
pub fn turned_rect(deg: f64, centre: [f64; 2], x: [f64; 2], y: [f64; 2]) -> String {
    let (s, c) = deg.to_radians().sin_cos();
    let (xc, yc) = ((x[0] + x[1]) / 2.0, (y[0] + y[1]) / 2.0);
    let (cx, cy) = (centre[0] + c * xc - s * yc, centre[1] + s * xc + c * yc);
    let (hx, hy) = ((x[1] - x[0]) / 2.0, (y[1] - y[0]) / 2.0);
    format!("rect = {{ min = [{}, {}], max = [{}, {}], angle = {deg} }}", cx - hx, cy - hy, cx + hx, cy + hy)
}

/// A small valid scene (one elastic block) that the input-error tests edit.
pub const GOOD: &str = r#"
[run]
end_time = 0.01
output_interval = 0.001

[grid]
origin = [0.0, 0.0]
size = [1.0, 0.5]
cell = 0.05

[[material]]
name = "steel"
kind = "elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[body]]
material = "steel"
shape = { rect = { min = [0.1, 0.1], max = [0.4, 0.3] } }
"#;

/// Standard gravity, m/s².
pub const G: f64 = 9.80665;

/// Least-squares slope of y(t).
pub fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (tm, ym) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    t.iter().zip(y).map(|(a, b)| (a - tm) * (b - ym)).sum::<f64>() / t.iter().map(|a| (a - tm) * (a - tm)).sum::<f64>()
}

/// Free-sliding speed down a `deg` incline at time t under gravity ramped in
/// as (1 − cos(πt/T))/2 over T = `ramp` (past the ramp).
pub fn free_speed(deg: f64, t: f64, ramp: f64) -> f64 {
    G * deg.to_radians().sin() * (t - ramp / 2.0)
}

pub fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name)
}

pub fn load(name: &str) -> Scene {
    Scene::load(&scene_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

pub fn parse(text: &str) -> Scene {
    Scene::parse(text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// A bundled scene with text replacements (material parameters, resolution).
pub fn variant(name: &str, edits: &[(&str, &str)]) -> Model {
    let mut text = std::fs::read_to_string(scene_path(name)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{name} has no '{from}'");
        text = text.replace(from, to);
    }
    model(&parse(&text))
}

pub fn model(scene: &Scene) -> Model {
    Model::build(scene).unwrap_or_else(|e| panic!("{e}"))
}

/// Run on the CPU path to the scene's end time, in memory.
pub fn run_cpu(model: &Model) -> (RunOutcome, CpuSolver) {
    let mut solver = CpuSolver::new(model);
    let opts = RunOptions {
        out_dir: None,
        snapshots: false,
        vtk: false,
        max_steps: None,
    };
    let out = run(model, &mut solver, &opts, &NoProgress).expect("no outputs written");
    if let Some(f) = &out.failure {
        panic!("run failed: {f}");
    }
    (out, solver)
}

/// The two solver paths a verification test runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    Cpu,
    Gpu,
}

/// Run to the end time on one path; `None` when the GPU test is skipped (no
/// adapter on a developer machine, said by `skip::skip`; in CI it fails instead).
pub fn run_on(path: Path, model: &Model) -> Option<RunOutcome> {
    run_on_full(path, model).map(|(out, _)| out)
}

/// `run_on`, stopping after `steps` steps.
pub fn run_on_steps(path: Path, model: &Model, steps: u64) -> Option<RunOutcome> {
    run_with(path, model, Some(steps)).map(|(out, _)| out)
}

/// `run_on_steps`, also returning the final particles.
pub fn run_on_steps_full(path: Path, model: &Model, steps: u64) -> Option<(RunOutcome, Vec<mmpm::model::Particle>)> {
    run_with(path, model, Some(steps))
}

/// `run_on`, also returning the final particles.
pub fn run_on_full(path: Path, model: &Model) -> Option<(RunOutcome, Vec<mmpm::model::Particle>)> {
    run_with(path, model, None)
}

/// The run and its final particles, to the end time or `max_steps`; a
/// failure of the solver fails the test.
fn run_with(path: Path, model: &Model, max_steps: Option<u64>) -> Option<(RunOutcome, Vec<mmpm::model::Particle>)> {
    run_with_plastic(path, model, max_steps).map(|(out, ps, _)| (out, ps))
}

/// `run_with`, also returning the final plastic states (none without a
/// plastic material).
pub fn run_with_plastic(path: Path, model: &Model, max_steps: Option<u64>) -> Option<(RunOutcome, Vec<mmpm::model::Particle>, Vec<mmpm::model::PlasticState>)> {
    let mut solver = solver_on(path, model)?;
    let opts = RunOptions {
        out_dir: None,
        snapshots: false,
        vtk: false,
        max_steps,
    };
    let out = run(model, solver.as_mut(), &opts, &NoProgress).expect("no outputs written");
    if let Some(f) = &out.failure {
        panic!("{path:?} run failed: {f}");
    }
    let particles = solver.particles().unwrap();
    let plastic = solver.plastic().unwrap();
    Some((out, particles, plastic))
}

/// Times where `y(t)` crosses zero, by linear interpolation.
pub fn zero_crossings(t: &[f64], y: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..t.len() {
        if (y[i - 1] < 0.0) != (y[i] < 0.0) {
            out.push(t[i - 1] + (t[i] - t[i - 1]) * y[i - 1] / (y[i - 1] - y[i]));
        }
    }
    out
}

/// A fresh solver on one path, for tests that drive the stages themselves or
/// expect the run to fail; `None` where the GPU test is skipped (`skip::skip`).
pub fn solver_on(path: Path, model: &Model) -> Option<Box<dyn mmpm::Solver>> {
    Some(match path {
        Path::Cpu => Box::new(CpuSolver::new(model)),
        Path::Gpu => {
            let ctx = skip::gpu_or_skip(&mmpm::gpu::GpuOptions::from_env().expect("MMPM_* options"))?;
            Box::new(mmpm::gpu::GpuSolver::with_context(ctx, model).unwrap_or_else(|e| panic!("{e}")))
        }
    })
}

/// Run the model to its end stage by stage, calling `f(before, after)` with
/// the node buffer around every contact pass.
pub fn each_contact_pass(s: &mut dyn mmpm::Solver, m: &Model, mut f: impl FnMut(&[f32], &[f32])) {
    use mmpm::step::{stages, Stage};
    for k in 0..m.n_steps {
        s.set_time(k as f64 * m.dt);
        for stage in stages(&m.config) {
            let contact = matches!(stage, Stage::ContactCorrect(_));
            let before = if contact { s.nodes().unwrap() } else { Vec::new() };
            s.run_stage(stage).expect("stage");
            if contact {
                f(&before, &s.nodes().unwrap());
            }
        }
    }
}
