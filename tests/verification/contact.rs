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

use crate::common::*;
use mmpm::model::Model;
use mmpm::output::history::HistoryRow;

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
    slide_on(&[Path::Cpu, Path::Gpu], m, dir)
}

/// `slide` on the given paths only.
fn slide_on(paths: &[Path], m: &Model, dir: [f64; 2]) -> Vec<(f64, f64)> {
    paths
        .iter()
        .copied()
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

/// V1 sliding, both poses: a = g (sin θ − μ cos θ), the two poses agreeing,
/// and frictionless a = g sin θ. 2 mm cells (10 × 10 cells in the block).
/// Bounds: measured errors (printed) with a margin of about 5×; at 1 mm the
/// block rocks and a is 1.5% low (docs/accuracy.md), so a finer scene here
/// would need its own bound.
#[test]
fn v1_sliding_block_both_poses() {
    let th = 30f64.to_radians();
    let exact = G * (th.sin() - 0.3 * th.cos());
    // The GPU runs the drawn ramp, the pose off the grid axes; the flat pose
    // and the frictionless run are on the CPU (their arithmetic is the same).
    let flat_runs = slide_on(&[Path::Cpu], &flat("0.3"), [1.0, 0.0]);
    let ramp_runs = slide(&ramp("0.3"), DOWN_RAMP);
    for ((a_flat, _), (a_ramp, _)) in flat_runs.iter().zip(&ramp_runs) {
        let (e_flat, e_ramp) = ((a_flat - exact) / exact, (a_ramp - exact) / exact);
        eprintln!(
            "V1 sliding mu=0.3: exact {exact:.5}, flat {a_flat:.5} ({:+.4}%), drawn ramp {a_ramp:.5} ({:+.4}%)",
            100.0 * e_flat,
            100.0 * e_ramp
        );
        // Measured +0.0069% (flat) and +0.0039% (ramp) on both paths; bound
        // 0.03% ≈ 4× (was 3%: friction 2% low, +2.2% in a, passed).
        assert!(e_flat.abs() < 3e-4 && e_ramp.abs() < 3e-4, "sliding acceleration off the answer");
        // Measured 0.003%; bound 0.015% = 5× (was 1%).
        assert!(((a_flat - a_ramp) / exact).abs() < 1.5e-4, "the two poses disagree");
    }
    agree("V1 ramp a", &ramp_runs.iter().map(|r| r.0).collect::<Vec<_>>(), 0.005, exact);
    if let [_, (a_gpu, _)] = ramp_runs[..] {
        let e = (a_gpu - exact) / exact;
        assert!(e.abs() < 3e-4, "GPU ramp acceleration off the answer by {:+.4}%", 100.0 * e);
    }
    let free = slide_on(&[Path::Cpu], &flat("0.0"), [1.0, 0.0]);
    for (a0, _) in &free {
        let e0 = (a0 - G * th.sin()) / (G * th.sin());
        eprintln!("V1 frictionless flat: {a0:.5} vs {:.5} ({:+.4}%)", G * th.sin(), 100.0 * e0);
        // μ = 0 Coulomb: measured under 0.001% on both paths; bound 0.01% (was
        // 1%).
        assert!(e0.abs() < 1e-4, "frictionless acceleration off g sin θ");
    }
}

/// V1 sticking (μ = 0.7 > tan 30°), both poses: the speed along the slope stays
/// under 0.2% of what free sliding reaches in the same time (measured 0.045%
/// flat and 0.018% ramp on both paths, so ≈ 4× the larger; was 2%). No
/// injected bug was found that passes 2% and fails 0.2%: a stick keeping only
/// 98% of the tangential change slows the creep instead.
#[test]
fn v1_sticking_block_both_poses() {
    // The GPU runs the drawn ramp (the pose off the grid axes) only.
    let (cpu, both): (&[Path], &[Path]) = (&[Path::Cpu], &[Path::Cpu, Path::Gpu]);
    for (name, m, dir, paths) in [("flat", flat("0.7"), [1.0, 0.0], cpu), ("ramp", ramp("0.7"), DOWN_RAMP, both)] {
        let end = m.n_steps as f64 * m.dt;
        let free = free_speed(30.0, end, m.scene.run.gravity_ramp);
        for (_, v) in slide_on(paths, &m, dir) {
            eprintln!(
                "V1 sticking ({name}): v = {v:.3e} m/s after {end:.3} s, free sliding {free:.3} m/s ({:.3}%)",
                100.0 * v.abs() / free
            );
            assert!(v.abs() < 2e-3 * free, "a block that should stick creeps");
        }
    }
}

/// V2 (R = 20 cells): rolling (μ = 0.5 ≥ tan θ / 3): a = (2/3) g sin θ and
/// dω/dt = −a/R (the spin keeps up with the roll); slipping (μ = 0.1):
/// a = g (sin θ − μ cos θ) and dω/dt = −2μ g cos θ / R.
///
/// Two of these are short at this resolution for known reasons, and their
/// bounds say so: they are the measured shortfall ± a margin, not a loose
/// bound that hides it. With the floor's exact gap (rigid_normals =
/// "geometry", the default) rolling a is 1.48% low and the slipping spin-up
/// 4.04% short; with the rigid particles' gap they were 3.74% and 10.6% (the
/// first converging at about first order in the cell, +22%, −7.8%, −3.7% at
/// R = 5, 10, 20 cells, docs/accuracy.md; the spin-up short because nodes just
/// ahead of the contact point still carry normal force, whose off-centre
/// moment opposes the friction torque). Measured the same on both paths.
#[test]
fn v2_disk_rolls_or_slips() {
    let th = 30f64.to_radians();
    let r = 0.01;
    for (mu, rolls) in [(0.5, true), (0.1, false)] {
        let m = variant("roll_flat.toml", &[("friction = 0.5", &format!("friction = {mu}"))]);
        let mut accel = Vec::new();
        // The GPU runs the rolling disk (stick at the contact point) only.
        let paths: &[Path] = if rolls { &[Path::Cpu, Path::Gpu] } else { &[Path::Cpu] };
        for out in paths.iter().filter_map(|&p| run_on(p, &m)) {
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
                "V2 mu={mu}: a {a:.4} (theory {a_th:.4}, {:+.3}%), dω/dt {alpha:.1} (theory {alpha_th:.1}, {:+.3}%), dω/dt·R + a = {:+.3}% of a, final v {vl:.4}, -ωR {:.4}",
                100.0 * (a - a_th) / a_th,
                100.0 * (alpha - alpha_th) / alpha_th,
                100.0 * (alpha * r + a) / a,
                -wl * r
            );
            let (e_a, e_alpha) = ((a - a_th) / a_th, (alpha - alpha_th) / alpha_th);
            if rolls {
                // a: measured −1.48% with the floor's exact gap (−3.74% with
                // the particles'); bound −1.48% ± 1%.
                assert!(
                    (e_a + 0.0148).abs() < 0.01,
                    "rolling acceleration error {:+.2}%, expected −1.48 ± 1%",
                    100.0 * e_a
                );
                // Spin against roll: measured −1.53%; bound −1.53% ± 1% (was 5%).
                let keep_up = (alpha * r + a) / a;
                assert!(
                    (keep_up + 0.0153).abs() < 0.01,
                    "spin does not keep up with rolling: dω/dt·R = {}, a = {a} ({:+.2}%)",
                    alpha * r,
                    100.0 * keep_up
                );
            } else {
                // a: measured +0.30% (+0.09% with the particles' gap); bound 0.6%.
                assert!(e_a.abs() < 6e-3, "slipping acceleration error {:+.3}%", 100.0 * e_a);
                // dω/dt: measured −4.04% with the floor's exact gap (−10.6% with
                // the particles'); bound −4.04% ± 1.5%.
                assert!(
                    (e_alpha + 0.0404).abs() < 0.015,
                    "slipping spin-up error {:+.2}%, expected −4.04 ± 1.5%",
                    100.0 * e_alpha
                );
                assert!(-wl * r < 0.9 * vl, "a slipping disk spins slower than it would roll");
            }
            accel.push(a);
        }
        agree(&format!("V2 mu={mu} a"), &accel, 0.005, G * th.sin());
    }
}

/// V2 frictionless: the disk slides down the incline at a = g sin θ and does
/// not spin (no tangential force, so no torque about its centre). R = 10
/// cells (1 mm cells, coarser than the bundled 0.5 mm: neither claim needs the
/// friction torque resolved), both paths.
#[test]
fn v2_frictionless_disk_slides_without_spin() {
    let th = 30f64.to_radians();
    let (r, a_th) = (0.01, G * th.sin());
    let m = variant(
        "roll_flat.toml",
        &[
            ("cell = 0.0005", "cell = 0.001"),
            ("law = \"coulomb\"\nfriction = 0.5", "law = \"frictionless\""),
        ],
    );
    let mut accel = Vec::new();
    for path in [Path::Cpu, Path::Gpu] {
        let Some(out) = run_on(path, &m) else { continue };
        let rows: Vec<_> = out.material_rows(0).into_iter().filter(|r| r.time >= 0.01).collect();
        let t: Vec<f64> = rows.iter().map(|r| r.time).collect();
        let v: Vec<f64> = rows.iter().map(|r| r.v[0]).collect();
        let a = slope(&t, &v);
        // Spin against rolling: |ω| R / v, the largest over the run (rolling is 1).
        let spin = rows.iter().map(|row| (row.omega * r).abs() / row.v[0].abs().max(1e-9)).fold(0.0, f64::max);
        let err = (a - a_th) / a_th;
        eprintln!(
            "V2 frictionless {path:?}: a {a:.5} (g sin θ {a_th:.5}, {:+.4}%), largest |ω| R / v {spin:.2e}",
            100.0 * err
        );
        // a: measured under 0.001% on both paths; bound 0.05% (a frictionless
        // law keeping 0.1% of the tangential stick change gives −0.32%).
        assert!(err.abs() < 5e-4, "frictionless acceleration off by {:.4}%", 100.0 * err);
        // Spin: measured 0.021 of rolling on both paths (the elastic disk's own
        // vibration moves its particles about the centre); bound 0.1 ≈ 5×.
        assert!(spin < 0.1, "a frictionless disk should not spin: |ω| R / v reached {spin}");
        accel.push(a);
    }
    agree("V2 frictionless a", &accel, 0.005, a_th);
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
/// corrected as a pair (+Δp, −Δp), so a contact pass changes the total nodal
/// momentum only by the rounding of the two sums p_a + Δp and p_b − Δp: at most
/// half an ulp of each result, 2⁻²⁴ Σ|p| over the multi-field nodes. The
/// measure is the change in units of that ulp scale, per component and pass,
/// the largest over the run; a pair method must stay within 2 of them by
/// construction, and owngrad (each field corrected with its own normal, no
/// conservation) must be far above. Measured on the disk impact with friction,
/// on both paths.
#[test]
fn v8_contact_momentum_by_normal_method() {
    use mmpm::model::node;
    for path in [Path::Cpu, Path::Gpu] {
        let mut errors = Vec::new();
        for normals in ["maxgrad", "maxvol", "avggrad", "owngrad", "logistic"] {
            let m = variant(
                "disks_contact.toml",
                &[
                    ("normals = \"avggrad\"", &format!("normals = \"{normals}\"")),
                    ("law = \"frictionless\"", "law = \"coulomb\"\nfriction = 0.3"),
                ],
            );
            let Some(mut s) = solver_on(path, &m) else { break };
            let (stride, nf) = (m.config.node_stride(), m.params.n_slots as usize);
            // A pass's change of the total momentum (f64 sums of the f32
            // values, per component) and its ulp scale: 2⁻²⁴ Σ|p| over the
            // fields of the nodes the pass changed.
            let change = |before: &[f32], after: &[f32]| {
                let (mut d, mut ulp) = ([0.0f64; 2], [0.0f64; 2]);
                for (nb, na) in before.chunks(stride * nf).zip(after.chunks(stride * nf)) {
                    if nb == na {
                        continue;
                    }
                    for (qb, qa) in nb.chunks(stride).zip(na.chunks(stride)) {
                        for (k, i) in [node::PX, node::PY].into_iter().enumerate() {
                            d[k] += qa[i] as f64 - qb[i] as f64;
                            ulp[k] += (qa[i] as f64).abs() * 2f64.powi(-24);
                        }
                    }
                }
                (d, ulp)
            };
            let mut worst = 0.0f64;
            each_contact_pass(s.as_mut(), &m, |before, after| {
                let (d, ulp) = change(before, after);
                for c in 0..2 {
                    if ulp[c] > 0.0 {
                        worst = worst.max(d[c].abs() / ulp[c]);
                    }
                }
            });
            eprintln!(
                "V8 momentum {path:?}, {normals}: largest change of the total nodal momentum in a contact pass = {worst:.3} of its ulp scale (2⁻²⁴ Σ|p| over the nodes it changed)"
            );
            errors.push(worst);
        }
        let [maxgrad, maxvol, avggrad, owngrad, logistic] = errors[..] else {
            continue;
        };
        // logistic: one regression per pair of fields, applied ± like the others.
        for (name, e) in [("maxgrad", maxgrad), ("maxvol", maxvol), ("avggrad", avggrad), ("logistic", logistic)] {
            // By construction ≤ 1: each changed field's sum p + Δp rounds by at
            // most half an ulp, 2⁻²⁴ |p|, and the f64 sums of the f32 values add
            // nothing that counts (measured 0.40–0.81 on both paths, logistic 0.42–0.49). Was < 1e-6
            // of one disk's momentum: 1,400× above these methods' change and 77×
            // above owngrad's, so a pair method that lost conservation (its
            // partner's change off by 1e-6 of itself: 2.4e-7 of a disk's
            // momentum, 2e7 of the ulp scale) passed it.
            assert!(
                e <= 1.0,
                "{name} on {path:?} changed the nodal momentum by {e} ulp-scale: not conserved as a pair"
            );
        }
        // owngrad's change depends on how far the two own normals are from
        // equal and opposite: measured 852 (CPU) and 45–627 (GPU, run to run:
        // the order of the atomic sums moves the run, and the largest pass is
        // a rare one) of the ulp scale; it must clear the pair methods' bound
        // (1) by far.
        assert!(owngrad > 10.0, "owngrad on {path:?} should not conserve momentum: {errors:?}");
    }
}

/// V8 detection: with approach alone (or the displacement check, which cannot
/// tell bodies that start apart) the disks start to push each other across a
/// visible gap of more than a cell; the position check closes it to under half
/// a cell. Gap = distance between the centres minus the two radii, at the first
/// interaction.
#[test]
fn v8_gap_at_first_contact() {
    let h = 0.05;
    for path in [Path::Cpu, Path::Gpu] {
        let gap = |edits: &[(&str, &str)]| {
            let out = run_on(path, &variant("disks_contact.toml", edits))?;
            let (a, b) = (out.material_rows(0), out.material_rows(1));
            let t = first_interaction(&a);
            let i = a.iter().position(|r| r.time == t).unwrap();
            let d = ((a[i].x[0] - b[i].x[0]).powi(2) + (a[i].x[1] - b[i].x[1]).powi(2)).sqrt();
            Some((d - 0.4) / h)
        };
        let Some(position) = gap(&[]) else { continue };
        let approach = gap(&[("dcheck = true\ncontact_position = 0.8\n", "")]).unwrap();
        let displacement = gap(&[("contact_position = 0.8\n", "")]).unwrap();
        eprintln!("V8 gap at first contact {path:?} (cells): approach only {approach:.2}, displacement check {displacement:.2}, position check {position:.2}");
        // Structural, not a tolerance: the claim is "more than a cell" against
        // "under half a cell" (measured 1.75 and 0.29 on both paths).
        assert!(
            approach > 1.0 && displacement > 1.0,
            "approach-only and displacement checks should touch across a gap"
        );
        assert!(position.abs() < 0.5, "the position check should close the gap");
    }
}

/// The energy balance of a sliding block after the gravity ramp: kinetic +
/// strain + gravitational energy + friction work stays constant, the friction
/// work closing the balance (without it the total falls by the work itself).
#[test]
fn v1_friction_work_closes_the_energy_balance() {
    let m = flat("0.3");
    for path in [Path::Cpu, Path::Gpu] {
        let Some(out) = run_on(path, &m) else { continue };
        let rows: Vec<_> = out.material_rows(0).into_iter().filter(|r| r.time >= 0.015).collect();
        let total = |r: &HistoryRow| r.kinetic_energy + r.strain_energy + r.gravity_energy + r.contact.friction_work;
        let (first, last) = (rows[0], rows[rows.len() - 1]);
        let work = last.contact.friction_work - first.contact.friction_work;
        let drift = total(last) - total(first);
        let without = drift - work;
        eprintln!(
            "V1 energy after the ramp {path:?}: friction work {work:.4e} J, balance drift with it {drift:.3e} J ({:.3}% of the work), without it {without:.3e} J",
            100.0 * drift / work
        );
        assert!(work > 0.0);
        // Measured 0.27% of the friction work on both paths; bound 1% ≈ 4× (was
        // 5%: friction work tallied 2% short passed it).
        assert!(
            drift.abs() < 0.01 * work,
            "the balance drifts by {drift:e} J against {work:e} J of friction work"
        );
    }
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
