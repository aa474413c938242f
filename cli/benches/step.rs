//! Criterion benchmarks: whole steps per backend at three sizes, and the main
//! stages alone, on the generated `single` and `contact` cases of
//! `mmpm_cli::bench` (USL−, uGIMP, 2 × 2 particles per cell).
//!
//! ```sh
//! cargo bench --bench step                 # everything (a few minutes)
//! cargo bench --bench step -- step/cpu     # whole steps on the CPU path only
//! cargo bench --bench step -- stage/       # stages alone
//! MMPM_ADAPTER=llvmpipe cargo bench --bench step -- gpu
//! ```
//!
//! Throughput is reported in elements = particles, so criterion's
//! "elem/s" is particle-steps per second. On the GPU a measured batch of
//! steps ends with one readback (`particles()`, or `finish()` for the stages
//! alone), which waits for the queue: nothing else in the loop waits. The GPU
//! benchmarks take the adapter `GpuOptions::from_env()` picks (`MMPM_ADAPTER`,
//! `MMPM_BACKEND`, `MMPM_ATOMICS`) and are left out with a message where there
//! is none.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput};
use mmpm::cpu::CpuSolver;
use mmpm::gpu::{GpuContext, GpuOptions, GpuSolver};
use mmpm::step::{stages, Stage};
use mmpm::{Model, Solver};
use mmpm_cli::bench::{case_model, Case, CaseSpec};
use std::sync::Arc;
use std::time::{Duration, Instant};

const SIZES: [usize; 3] = [4_096, 65_536, 262_144];
/// Size of the stage-alone benchmarks.
const STAGE_SIZE: usize = 65_536;
/// Full steps before measuring, so that the grid and stresses are realistic.
const SETTLE: u64 = 3;

fn model(case: Case, particles: usize) -> Model {
    // A long end time: criterion decides how many steps it runs.
    case_model(&CaseSpec::new(case, particles), 1_000_000).unwrap_or_else(|e| panic!("{e}"))
}

fn gpu() -> Option<Arc<GpuContext>> {
    let opts = GpuOptions::from_env().unwrap_or_else(|e| panic!("{e}"));
    match GpuContext::new(&opts) {
        Ok(c) => Some(Arc::new(c)),
        Err(e) => {
            eprintln!("mmpm benches: no GPU adapter, GPU benchmarks left out: {e}");
            None
        }
    }
}

/// Time `iters` whole steps and the readback that waits for them.
fn time_steps(s: &mut dyn Solver, iters: u64) -> Duration {
    let start = Instant::now();
    for _ in 0..iters {
        s.step().unwrap_or_else(|e| panic!("{e}"));
    }
    s.particles().unwrap_or_else(|e| panic!("{e}"));
    start.elapsed()
}

fn settle(s: &mut dyn Solver) {
    time_steps(s, SETTLE);
}

/// Whole steps of one case at every size on one backend (`make` builds its solver).
fn steps_group(c: &mut Criterion, backend: &str, case: Case, make: &dyn Fn(&Model) -> Box<dyn Solver>) {
    let mut g = c.benchmark_group(format!("step/{backend}/{}", case.name()));
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sampling_mode(SamplingMode::Flat);
    for n in SIZES {
        let m = model(case, n);
        g.throughput(Throughput::Elements(m.particles.len() as u64));
        let mut s = make(&m);
        settle(s.as_mut());
        g.bench_function(BenchmarkId::from_parameter(m.particles.len()), |b| {
            b.iter_custom(|iters| time_steps(s.as_mut(), iters))
        });
    }
    g.finish();
}

fn full_steps(c: &mut Criterion) {
    let ctx = gpu();
    for case in [Case::Single, Case::Contact] {
        steps_group(c, "cpu", case, &|m| Box::new(CpuSolver::new(m)));
        if let Some(ctx) = &ctx {
            steps_group(c, "gpu", case, &|m| {
                Box::new(GpuSolver::with_context(ctx.clone(), m).unwrap_or_else(|e| panic!("{e}")))
            });
        }
    }
}

/// The distinct stages of the case's step, each benchmarked alone.
fn main_stages(m: &Model) -> Vec<Stage> {
    let mut out: Vec<Stage> = Vec::new();
    for s in stages(&m.config) {
        if !out.iter().any(|o| o.name() == s.name()) {
            out.push(s);
        }
    }
    out
}

fn stages_alone(c: &mut Criterion) {
    let ctx = gpu();
    for case in [Case::Single, Case::Contact] {
        let m = model(case, STAGE_SIZE);
        let mut cpu = CpuSolver::new(&m);
        settle(&mut cpu);
        let mut gpu = ctx.as_ref().map(|c| {
            let mut s = GpuSolver::with_context(c.clone(), &m).unwrap_or_else(|e| panic!("{e}"));
            settle(&mut s);
            s
        });
        for stage in main_stages(&m) {
            let mut g = c.benchmark_group(format!("stage/{}/{}", case.name(), stage.name()));
            g.sample_size(10)
                .warm_up_time(Duration::from_millis(500))
                .measurement_time(Duration::from_secs(2))
                .sampling_mode(SamplingMode::Flat);
            g.throughput(Throughput::Elements(m.particles.len() as u64));
            g.bench_function("cpu", |b| {
                b.iter_custom(|iters| {
                    let start = Instant::now();
                    for _ in 0..iters {
                        cpu.run_stage(stage).expect("stage");
                    }
                    start.elapsed()
                })
            });
            if let Some(s) = gpu.as_mut() {
                g.bench_function("gpu", |b| {
                    b.iter_custom(|iters| {
                        let start = Instant::now();
                        for _ in 0..iters {
                            s.run_stage(stage).expect("stage");
                        }
                        s.finish().unwrap_or_else(|e| panic!("{e}"));
                        start.elapsed()
                    })
                });
            }
            g.finish();
        }
    }
}

criterion_group!(benches, full_steps, stages_alone);
criterion_main!(benches);
