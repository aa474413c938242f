//! CPU determinism: the CPU path scatters each thread's fixed slice of the
//! particles into its own grid copy and sums the copies in thread order, so a
//! run is bit-identical for a given thread count, and differs between thread
//! counts only by the order of f32 sums (round-off).
//!
//! `CpuSolver::new` takes its thread count from `rayon::current_num_threads()`,
//! so each run here constructs and steps the solver inside a local pool of the
//! wanted size.

mod common;

use mmpm::model::Particle;
use mmpm::output::history::HistoryRow;
use mmpm::Model;

/// A full run of `model` in a pool of `threads` threads: its history and final particles.
fn run_with_threads(model: &Model, threads: usize) -> (Vec<HistoryRow>, Vec<Particle>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let (out, mut solver) = common::run_cpu(model);
        assert_eq!(mmpm::Solver::backend(&solver), format!("cpu ({threads} threads)"));
        assert_eq!(out.steps, model.n_steps);
        let particles = mmpm::Solver::particles(&mut solver).unwrap();
        (out.history, particles)
    })
}

/// Largest differences between two final particle states: positions in cells,
/// velocities and stresses relative to the largest magnitude in `a`.
fn spread(model: &Model, a: &[Particle], b: &[Particle]) -> [f64; 3] {
    let h = model.scene.grid.cell[0].min(model.scene.grid.cell[1]);
    let vmax = a.iter().flat_map(|p| p.v).fold(0.0f64, |m, v| m.max((v as f64).abs())).max(1e-30);
    let smax = a.iter().flat_map(|p| p.stress).fold(0.0f64, |m, v| m.max((v as f64).abs())).max(1e-30);
    let mut d = [0.0f64; 3];
    for (p, q) in a.iter().zip(b) {
        let (xp, xq) = (p.position(), q.position());
        for k in 0..2 {
            d[0] = d[0].max((xp[k] as f64 - xq[k] as f64).abs() / h);
            d[1] = d[1].max((p.v[k] as f64 - q.v[k] as f64).abs() / vmax);
        }
        for k in 0..4 {
            d[2] = d[2].max((p.stress[k] as f64 - q.stress[k] as f64).abs() / smax);
        }
    }
    d
}

fn bits(p: &[Particle]) -> &[u8] {
    bytemuck::cast_slice(p)
}

/// Two runs with the same thread count agree bit for bit: history (f64
/// measures, exact comparison) and every byte of the final particles.
fn bit_identical(scene: &str, threads: usize) {
    let model = common::model(&common::load(scene));
    let (h1, p1) = run_with_threads(&model, threads);
    let (h2, p2) = run_with_threads(&model, threads);
    assert_eq!(h1.len(), h2.len());
    for (a, b) in h1.iter().zip(&h2) {
        assert_eq!(a, b, "{scene}, {threads} threads: history differs at step {}", a.step);
    }
    assert!(bits(&p1) == bits(&p2), "{scene}, {threads} threads: final particles differ");
}

/// Bound on the spread between 1, 2 and 4 threads, relative (see `spread`).
/// Only the order of the f32 sums over particles at a node changes with the
/// thread count (each thread's partial grid, then the partials in thread
/// order): ~1e-7 relative per sum (f32 ε = 1.2e-7) in one step, which the
/// dynamics carry forward over the run. Measured over the full runs (175
/// steps), the largest of position (in cells), velocity and stress:
/// disks_single_field 7.6e-6 (stress; positions 2.4e-6 cells, two f32 ulps of
/// a coordinate near 0.5 m), disks_contact 7.2e-6 (stress, 1 vs 4 threads; 1
/// vs 2 threads are bit-identical there, as each disk lies in one thread's
/// slice and in its own field, so no node sums across threads). 3e-5 is ~4×
/// the largest, far below any change of the physics (1e-3 or more), and far
/// above the 0 of runs with one thread count.
const THREAD_RTOL: f64 = 3e-5;

fn threads_agree(scene: &str) -> [f64; 3] {
    let model = common::model(&common::load(scene));
    let (h1, p1) = run_with_threads(&model, 1);
    let mut worst = [0.0f64; 3];
    for n in [2, 4] {
        let (hn, pn) = run_with_threads(&model, n);
        assert_eq!(h1.len(), hn.len(), "{scene}: {n} threads wrote another number of rows");
        let d = spread(&model, &p1, &pn);
        eprintln!(
            "{scene}: 1 vs {n} threads: position {:.2e} cells, velocity {:.2e}, stress {:.2e}",
            d[0], d[1], d[2]
        );
        for (k, what) in ["position (cells)", "velocity", "stress"].iter().enumerate() {
            assert!(
                d[k] <= THREAD_RTOL,
                "{scene}: 1 vs {n} threads: {what} differs by {:.2e} > {THREAD_RTOL:.0e}",
                d[k]
            );
            worst[k] = worst[k].max(d[k]);
        }
    }
    worst
}

#[test]
fn contact_scene_is_bit_identical_for_a_thread_count() {
    for threads in [1, 2, 4] {
        bit_identical("disks_contact.toml", threads);
    }
}

#[test]
fn single_field_scene_is_bit_identical_for_a_thread_count() {
    for threads in [1, 2, 4] {
        bit_identical("disks_single_field.toml", threads);
    }
}

#[test]
fn contact_scene_agrees_across_thread_counts() {
    threads_agree("disks_contact.toml");
}

#[test]
fn single_field_scene_agrees_across_thread_counts() {
    threads_agree("disks_single_field.toml");
}
