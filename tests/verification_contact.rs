//! Multimaterial contact verification (docs/verification.md V1, V2, V3, V8)
//! on both paths: each test checks the analytic answer on the CPU reference path
//! and on the GPU (lavapipe in CI), and that the two agree. Coarse grids keep CI
//! short; the study (`mmpm study`) refines.
//!
//! CPU/GPU agreement: the paths differ only in the order atomics add in f32, a
//! few ulp per step (tests/cpu_vs_gpu.rs); over thousands of steps of frictional
//! contact those differences can flip a node's stick/slip decision, so measured
//! accelerations are compared to 0.5% of their value and first-contact times to
//! one output interval.

mod common;
use common::*;
use mmpm::model::Model;
use mmpm::output::history::HistoryRow;

const G: f64 = 9.80665;

/// Least-squares slope of y(t).
fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (tm, ym) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    t.iter().zip(y).map(|(a, b)| (a - tm) * (b - ym)).sum::<f64>() / t.iter().map(|a| (a - tm) * (a - tm)).sum::<f64>()
}

/// Velocity of material 0 along `dir` after `t0`, as (t, v).
fn along(rows: &[&HistoryRow], dir: [f64; 2], t0: f64) -> (Vec<f64>, Vec<f64>) {
    rows.iter()
        .filter(|r| r.time >= t0)
        .map(|r| (r.time, r.v[0] * dir[0] + r.v[1] * dir[1]))
        .unzip()
}

/// Acceleration along the slope after the gravity ramp and its transient, and
/// the final speed along the slope, on each path that runs (CPU first).
fn slide(m: &Model, dir: [f64; 2]) -> Vec<(f64, f64)> {
    [Path::Cpu, Path::Gpu]
        .into_iter()
        .filter_map(|p| run_on(p, m))
        .map(|out| {
            let (t, v) = along(&out.material_rows(0), dir, 0.015);
            (slope(&t, &v), v[v.len() - 1])
        })
        .collect()
}

/// The GPU's value (if it ran) is within `rel` of the CPU's.
fn agree(what: &str, values: &[f64], rel: f64, scale: f64) {
    if let [cpu, gpu] = values {
        eprintln!("{what}: CPU {cpu:.5}, GPU {gpu:.5}");
        assert!(
            (cpu - gpu).abs() <= rel * scale,
            "{what}: CPU {cpu} and GPU {gpu} differ by more than {rel} of {scale}"
        );
    }
}

/// Free-sliding speed at time t under gravity ramped in as (1 − cos(πt/T))/2.
fn free_speed(t: f64, ramp: f64) -> f64 {
    G * 30f64.to_radians().sin() * (t - ramp / 2.0)
}

fn flat(mu: &str) -> Model {
    variant(
        "slide_flat.toml",
        &[("cell = 0.001", "cell = 0.002"), ("friction = 0.3", &format!("friction = {mu}"))],
    )
}

fn ramp(mu: &str) -> Model {
    variant(
        "slide_ramp.toml",
        &[("cell = 0.001", "cell = 0.002"), ("friction = 0.3", &format!("friction = {mu}"))],
    )
}

const DOWN_RAMP: [f64; 2] = [-0.8660254037844386, -0.5];

/// V1 sliding, both poses: a = g (sin θ − μ cos θ) within 3%, and the two
/// poses within 1% of each other. 2 mm cells (10 × 10 cells in the block).
#[test]
fn v1_sliding_block_both_poses() {
    let th = 30f64.to_radians();
    let exact = G * (th.sin() - 0.3 * th.cos());
    let flat_runs = slide(&flat("0.3"), [1.0, 0.0]);
    let ramp_runs = slide(&ramp("0.3"), DOWN_RAMP);
    for ((a_flat, _), (a_ramp, _)) in flat_runs.iter().zip(&ramp_runs) {
        let (e_flat, e_ramp) = ((a_flat - exact) / exact, (a_ramp - exact) / exact);
        eprintln!(
            "V1 sliding mu=0.3: exact {exact:.4}, flat {a_flat:.4} ({:+.2}%), drawn ramp {a_ramp:.4} ({:+.2}%)",
            100.0 * e_flat,
            100.0 * e_ramp
        );
        assert!(e_flat.abs() < 0.03 && e_ramp.abs() < 0.03);
        assert!(((a_flat - a_ramp) / exact).abs() < 0.01);
    }
    agree("V1 flat a", &flat_runs.iter().map(|r| r.0).collect::<Vec<_>>(), 0.005, exact);
    agree("V1 ramp a", &ramp_runs.iter().map(|r| r.0).collect::<Vec<_>>(), 0.005, exact);
    let free = slide(&flat("0.0"), [1.0, 0.0]);
    for (a0, _) in &free {
        eprintln!("V1 frictionless flat: {a0:.4} vs {:.4}", G * th.sin());
        assert!(((a0 - G * th.sin()) / (G * th.sin())).abs() < 0.01);
    }
}

/// V1 sticking (μ = 0.7 > tan 30°), both poses: the speed along the slope stays
/// under 2% of what free sliding reaches in the same time.
#[test]
fn v1_sticking_block_both_poses() {
    for (name, m, dir) in [("flat", flat("0.7"), [1.0, 0.0]), ("ramp", ramp("0.7"), DOWN_RAMP)] {
        let end = m.n_steps as f64 * m.dt;
        let free = free_speed(end, m.scene.run.gravity_ramp);
        for (_, v) in slide(&m, dir) {
            eprintln!(
                "V1 sticking ({name}): v = {v:.3e} m/s after {end:.3} s, free sliding {free:.3} m/s ({:.3}%)",
                100.0 * v.abs() / free
            );
            assert!(v.abs() < 0.02 * free);
        }
    }
}

/// V2 (R = 20 cells): rolling (μ = 0.5 ≥ tan θ / 3): a = (2/3) g sin θ within 5%
/// and dω/dt = −a/R within 5% (the spin keeps up with the roll); slipping
/// (μ = 0.1): a = g (sin θ − μ cos θ) within 5% and dω/dt = −2μ g cos θ / R
/// within 15% (the measured 11% shortfall comes from normal force that nodes
/// just ahead of the contact point still carry at this resolution; it shrinks
/// with the cell size: 39% at R = 10 cells).
#[test]
fn v2_disk_rolls_or_slips() {
    let th = 30f64.to_radians();
    let r = 0.01;
    for (mu, rolls) in [(0.5, true), (0.1, false)] {
        let m = variant("roll_flat.toml", &[("friction = 0.5", &format!("friction = {mu}"))]);
        let mut accel = Vec::new();
        for out in [Path::Cpu, Path::Gpu].into_iter().filter_map(|p| run_on(p, &m)) {
            let rows: Vec<_> = out.material_rows(0).into_iter().filter(|r| r.time >= 0.01).collect();
            let t: Vec<f64> = rows.iter().map(|r| r.time).collect();
            let v: Vec<f64> = rows.iter().map(|r| r.v[0]).collect();
            let w: Vec<f64> = rows.iter().map(|r| r.omega).collect();
            let (a, alpha) = (slope(&t, &v), slope(&t, &w));
            let (a_th, alpha_th) = if rolls {
                (2.0 / 3.0 * G * th.sin(), -2.0 / 3.0 * G * th.sin() / r)
            } else {
                (G * (th.sin() - mu * th.cos()), -2.0 * mu * G * th.cos() / r)
            };
            let (vl, wl) = (v[v.len() - 1], w[w.len() - 1]);
            eprintln!(
                "V2 mu={mu}: a {a:.4} (theory {a_th:.4}, {:+.2}%), dω/dt {alpha:.1} (theory {alpha_th:.1}, {:+.2}%), final v {vl:.4}, -ωR {:.4}",
                100.0 * (a - a_th) / a_th,
                100.0 * (alpha - alpha_th) / alpha_th.abs(),
                -wl * r
            );
            assert!(((a - a_th) / a_th).abs() < 0.05, "acceleration off by more than 5%");
            if rolls {
                assert!(
                    ((alpha * r + a) / a).abs() < 0.05,
                    "spin does not keep up with rolling: dω/dt·R = {}, a = {a}",
                    alpha * r
                );
            } else {
                assert!(((alpha - alpha_th) / alpha_th).abs() < 0.15, "slipping spin-up off by more than 15%");
                assert!(-wl * r < 0.9 * vl, "a slipping disk spins slower than it would roll");
            }
            accel.push(a);
        }
        agree(&format!("V2 mu={mu} a"), &accel, 0.005, G * th.sin());
    }
}

/// First time material 0's centre-of-mass velocity departs from its start.
fn first_interaction(rows: &[&HistoryRow]) -> f64 {
    let v0 = rows[0].v;
    rows.iter()
        .find(|r| ((r.v[0] - v0[0]).powi(2) + (r.v[1] - v0[1]).powi(2)).sqrt() > 1e-3 * (v0[0].hypot(v0[1])))
        .map_or(f64::NAN, |r| r.time)
}

/// V3: two disks, frictionless contact with the position check. They first
/// interact within half a cell's travel of geometric contact (single field: more
/// than a cell early), bounce apart, conserve momentum to f32 round-off, and lose
/// at most 15% of the energy (the contact stops the approaching nodes' normal
/// motion inelastically; single field loses none but sticks).
#[test]
fn v3_disks_bounce_apart() {
    let h = 0.05;
    let v_rel = 2.0 * 0.1 * 2f64.sqrt();
    let t_contact = (0.5 * 2f64.sqrt() - 0.4) / v_rel;
    for path in [Path::Cpu, Path::Gpu] {
        let run = |name: &str| run_on(path, &variant(name, &[]));
        let (Some(contact), Some(single)) = (run("disks_contact.toml"), run("disks_single_field.toml")) else {
            continue;
        };
        let early = |o: &mmpm::sim::RunOutcome| (t_contact - first_interaction(&o.material_rows(0))) * v_rel / h;
        let (e_c, e_s) = (early(&contact), early(&single));
        eprintln!("V3 on {path:?}:");
        eprintln!("V3 first interaction, in cells of relative travel before geometric contact: contact {e_c:.2}, single field {e_s:.2}");
        assert!(e_c.abs() <= 0.5, "contact starts {e_c} cells early");
        assert!(e_s > 1.0, "single field should interact more than a cell early, got {e_s}");
        let (a, b) = (contact.material_rows(0), contact.material_rows(1));
        let (la, lb) = (a[a.len() - 1], b[b.len() - 1]);
        assert!(
            la.v[0] < 0.0 && la.v[1] < 0.0 && lb.v[0] > 0.0 && lb.v[1] > 0.0,
            "disks did not separate: {:?} {:?}",
            la.v,
            lb.v
        );
        let p_scale = la.mass * 0.1;
        let mut e_lo = f64::MAX;
        let e0 = a[0].kinetic_energy + b[0].kinetic_energy;
        for (ra, rb) in a.iter().zip(&b) {
            let p = [(ra.p[0] + rb.p[0]) / p_scale, (ra.p[1] + rb.p[1]) / p_scale];
            assert!(p[0].abs() < 1e-5 && p[1].abs() < 1e-5, "momentum drift {p:?} at t = {}", ra.time);
            let e = ra.kinetic_energy + ra.strain_energy + rb.kinetic_energy + rb.strain_energy;
            assert!(e <= e0 * 1.001, "energy grew to {} of the initial", e / e0);
            e_lo = e_lo.min(e);
        }
        eprintln!("V3 restitution {:.3}, lowest total energy {:.3} of the initial", -la.v[0] / 0.1, e_lo / e0);
        assert!(e_lo > 0.85 * e0);
    }
}

/// V8 momentum: with maxgrad, maxvol and avggrad the two fields at a node are
/// corrected as a pair (+Δp, −Δp), so the nodal momentum is unchanged by every
/// contact pass to f32 round-off; owngrad corrects each field with its own
/// normal and does not conserve it. Measured on the disk impact with friction.
#[test]
fn v8_contact_momentum_by_normal_method() {
    use mmpm::step::{stages, Stage};
    use mmpm::Solver;
    let mut errors = Vec::new();
    for normals in ["maxgrad", "maxvol", "avggrad", "owngrad"] {
        let m = variant(
            "disks_contact.toml",
            &[
                ("[multimaterial]", &format!("[multimaterial]\nnormals = \"{normals}\"")),
                ("law = \"frictionless\"", "law = \"coulomb\"\nfriction = 0.3"),
            ],
        );
        let mut s = mmpm::cpu::CpuSolver::new(&m);
        let stride = m.config.node_stride();
        let total = |n: &[f32]| n.chunks(stride).fold([0.0f64; 2], |a, q| [a[0] + q[1] as f64, a[1] + q[2] as f64]);
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for k in 0..m.n_steps {
            s.set_time(k as f64 * m.dt);
            for stage in stages(&m.config) {
                let before = total(&s.nodes().unwrap());
                s.run_stage(stage).expect("stage");
                if matches!(stage, Stage::ContactCorrect(_)) {
                    let after = total(&s.nodes().unwrap());
                    worst = worst.max((after[0] - before[0]).abs().max((after[1] - before[1]).abs()));
                }
            }
            // The scale: one disk's momentum.
            scale = scale.max(
                s.particles()
                    .unwrap()
                    .iter()
                    .filter(|p| p.material == 0)
                    .map(|p| p.mass as f64 * p.v[0].abs() as f64)
                    .sum::<f64>(),
            );
        }
        eprintln!(
            "V8 momentum, {normals}: largest change of total nodal momentum in a contact pass = {:.2e} of one disk's momentum",
            worst / scale
        );
        errors.push(worst / scale);
    }
    for (k, e) in errors[..3].iter().enumerate() {
        assert!(*e < 1e-6, "method {k} changed the nodal momentum by {e:e}");
    }
    // owngrad's error depends on how far the two own normals are from equal
    // and opposite; on this head-on impact it is about 20× the round-off of the
    // pair methods (1.3e-8 against 4–7e-10).
    assert!(
        errors[3] > 10.0 * errors[..3].iter().cloned().fold(0.0, f64::max),
        "owngrad should not conserve momentum: {errors:?}"
    );
}

/// V8 detection: with approach alone (or the displacement check, which cannot
/// tell bodies that start apart) the disks start to push each other across a
/// visible gap of more than a cell; the position check closes it to under half
/// a cell. Gap = distance between the centres minus the two radii, at the first
/// interaction.
#[test]
fn v8_gap_at_first_contact() {
    let h = 0.05;
    let gap = |edits: &[(&str, &str)]| {
        let (out, _) = run_cpu(&variant("disks_contact.toml", edits));
        let (a, b) = (out.material_rows(0), out.material_rows(1));
        let t = first_interaction(&a);
        let i = a.iter().position(|r| r.time == t).unwrap();
        let d = ((a[i].x[0] - b[i].x[0]).powi(2) + (a[i].x[1] - b[i].x[1]).powi(2)).sqrt();
        (d - 0.4) / h
    };
    let position = gap(&[]);
    let approach = gap(&[("dcheck = true\ncontact_position = 0.8\n", "")]);
    let displacement = gap(&[("contact_position = 0.8\n", "")]);
    eprintln!("V8 gap at first contact (cells): approach only {approach:.2}, displacement check {displacement:.2}, position check {position:.2}");
    assert!(
        approach > 1.0 && displacement > 1.0,
        "approach-only and displacement checks should touch across a gap"
    );
    assert!(position.abs() < 0.5, "the position check should close the gap");
}

/// The energy balance of a sliding block after the gravity ramp: kinetic +
/// strain + gravitational energy + friction work stays constant, the friction
/// work closing the balance (without it the total falls by the work itself).
#[test]
fn v1_friction_work_closes_the_energy_balance() {
    let (out, _) = run_cpu(&flat("0.3"));
    let rows: Vec<_> = out.material_rows(0).into_iter().filter(|r| r.time >= 0.015).collect();
    let total = |r: &HistoryRow| r.kinetic_energy + r.strain_energy + r.gravity_energy + r.contact.friction_work;
    let (first, last) = (rows[0], rows[rows.len() - 1]);
    let work = last.contact.friction_work - first.contact.friction_work;
    let drift = total(last) - total(first);
    let without = drift - work;
    eprintln!("V1 energy after the ramp: friction work {work:.4e} J, balance drift with it {drift:.3e} J, without it {without:.3e} J");
    assert!(work > 0.0);
    assert!(
        drift.abs() < 0.05 * work,
        "the balance drifts by {drift:e} J against {work:e} J of friction work"
    );
}

/// A rigid punch pressed into an elastic block: the block pushes back on the
/// punch (reaction fy > 0), more as the punch goes deeper, steadily while it
/// holds, and with no net sideways force (the problem is symmetric).
#[test]
fn rigid_punch_reaction_force() {
    let m = variant("punch.toml", &[("cell = 0.001", "cell = 0.002")]);
    let mut holds = Vec::new();
    for out in [Path::Cpu, Path::Gpu].into_iter().filter_map(|p| run_on(p, &m)) {
        let rows = out.material_rows(1);
        let at = |t: f64| rows.iter().min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs())).unwrap();
        let (f1, f2, hold) = (
            at(0.012).f[1],
            at(0.022).f[1],
            rows.iter().filter(|r| r.time > 0.035).map(|r| r.f[1]).collect::<Vec<_>>(),
        );
        let hold_mean = hold.iter().sum::<f64>() / hold.len() as f64;
        eprintln!(
            "punch reaction fy: {f1:.3} N at 12 ms, {f2:.3} N at 22 ms, {hold_mean:.3} N mean while holding; fx at 22 ms {:.3e} N",
            at(0.022).f[0]
        );
        assert!(f1 > 0.0 && f2 > 1.5 * f1, "the reaction should grow with the indentation");
        assert!(hold_mean > 0.5 * f2, "the block still pushes while the punch holds");
        assert!(at(0.022).f[0].abs() < 0.05 * f2, "sideways force on a symmetric punch");
        holds.push(hold_mean);
    }
    agree("punch holding force", &holds, 0.005, holds[0]);
}
