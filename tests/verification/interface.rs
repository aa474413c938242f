//! Imperfect interfaces (Nairn 2013; docs/verification.md V4, V5, V6) on
//! both paths: each test checks the analytic answer on the CPU and, where an
//! adapter exists, on the GPU, and that the two agree.

use crate::common::*;
use mmpm::model::{Model, Particle};
use mmpm::scene::MaterialKind;

fn moduli(m: &Model, i: usize) -> (f64, f64, f64) {
    let MaterialKind::LinearElastic { e, nu, .. } = m.scene.materials[i].kind else {
        panic!("linear elastic expected")
    };
    let constrained = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
    (e, constrained, e / (2.0 * (1.0 + nu)))
}

/// Least-squares line through (x, y): (slope, intercept).
fn fit(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (xm, ym) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let s = points.iter().map(|p| (p.0 - xm) * (p.1 - ym)).sum::<f64>() / points.iter().map(|p| (p.0 - xm).powi(2)).sum::<f64>();
    (s, ym - s * xm)
}

/// The displacement component `k` of material `mat`'s particles, fitted as a
/// line in coordinate `along` over the particles selected by `keep`, and
/// evaluated at `at`.
fn displacement_at(ps: &[Particle], mat: u32, k: usize, along: usize, at: f64, keep: impl Fn(&Particle) -> bool) -> f64 {
    let pts: Vec<(f64, f64)> = ps
        .iter()
        .filter(|p| p.material == mat && keep(p))
        .map(|p| (p.x0[along] as f64, p.u[k] as f64))
        .collect();
    let (s, c) = fit(&pts);
    s * at + c
}

/// Mean of a history column of `material` over the hold after `t0`.
fn hold_mean(out: &mmpm::sim::RunOutcome, material: usize, t0: f64, f: impl Fn(&mmpm::output::history::HistoryRow) -> f64) -> f64 {
    let v: Vec<f64> = out.material_rows(material).into_iter().filter(|r| r.time >= t0).map(f).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Mean of stress component `k` over the particles `keep` selects.
fn mean_stress(ps: &[Particle], k: usize, keep: impl Fn(&Particle) -> bool) -> f64 {
    let v: Vec<f64> = ps.iter().filter(|p| keep(p)).map(|p| p.stress[k] as f64).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// V4 for a soft (D_n = 5e6, 1/D_n = 9× the blocks' compliance) and a stiff
/// (D_n = 5e7, 1/D_n about equal to it) interface: the jump against σ/D_n and
/// the elongation against σ (L1/M1 + L2/M2 + 1/D_n); σ is the bar's mean σ_xx
/// at the end of the hold (the grip's reaction, which history.csv reports, is
/// printed too).
///
/// Error model (interface_tension.toml, docs/accuracy.md): the opening is
/// measured between nodal fields about 0.375 h inside each block, so it
/// includes their stretch: the true jump is short by δ = 0.375 h D_n (1/M1 +
/// 1/M2) of σ/D_n (0.21% soft, 2.1% stiff at h = 1 mm), and the interface
/// acts as if its compliance were 1/D_n − 0.375 h (1/M1 + 1/M2). The bounds are
/// on what is left after that first-order term: measured +0.26% and +0.15%
/// (jump), −0.23% and −0.06% (elongation), the same on both paths (the undamped
/// pull's remaining vibration, docs/accuracy.md); bound 0.75% ≈ 3× the largest
/// (was 3% on the raw errors).
#[test]
fn v4_interface_in_uniaxial_tension() {
    for d_n in [5.0e6, 5.0e7] {
        let m = variant(
            "interface_tension.toml",
            &[(
                "dn_tension = 5.0e6\ndn_compression = 5.0e6",
                &format!("dn_tension = {d_n:e}\ndn_compression = {d_n:e}"),
            )],
        );
        let (_, m1, _) = moduli(&m, 0);
        let (_, m2, _) = moduli(&m, 1);
        let (l1, l2, height, elongation) = (0.02, 0.02, 0.004, 2.0e-6);
        // The GPU runs the stiff interface only (the soft one's arithmetic is
        // the same; interface_bar_matches_cpu and interface_pull_gpu_matches_cpu
        // compare the paths closely).
        let paths: &[Path] = if d_n > 1e7 { &[Path::Cpu, Path::Gpu] } else { &[Path::Cpu] };
        for &path in paths {
            let Some((out, ps)) = run_on_full(path, &m) else { continue };
            let reaction = -hold_mean(&out, 2, 0.105, |r| r.f[0]) / (height * m.scene.grid.thickness);
            let sigma = mean_stress(&ps, 0, |p| p.material < 2);
            let expected_elongation = sigma * (l1 / m1 + l2 / m2 + 1.0 / d_n);
            // Jump: the two sides' displacement lines at the interface x = 0.02.
            let u_left = displacement_at(&ps, 0, 0, 0, l1, |p| p.x0[0] > 0.004);
            let u_right = displacement_at(&ps, 1, 0, 0, l1, |p| p.x0[0] < 0.036);
            let jump = u_right - u_left;
            let (e_jump, e_elong) = ((jump - sigma / d_n) / (sigma / d_n), (expected_elongation - elongation) / elongation);
            let shift = 0.375 * m.scene.grid.cell[0] * (1.0 / m1 + 1.0 / m2);
            let r_jump = (jump - sigma / d_n * (1.0 - shift * d_n)) / (sigma / d_n);
            let r_elong = (expected_elongation - sigma * shift - elongation) / elongation;
            eprintln!(
                "V4 {path:?} D_n = {d_n:e}: σ = {sigma:.2} Pa (grip reaction {reaction:.2} Pa/area), jump {jump:.4e} vs σ/D {:.4e} ({:+.2}%), elongation {elongation:.3e} vs σ(L/M + 1/D) {expected_elongation:.4e} ({:+.2}%)",
                sigma / d_n,
                100.0 * e_jump,
                100.0 * e_elong
            );
            eprintln!(
                "V4 {path:?} D_n = {d_n:e}: after the 0.375 h term ({:.2}% of the jump): jump {:+.3}%, elongation {:+.3}%",
                100.0 * shift * d_n,
                100.0 * r_jump,
                100.0 * r_elong
            );
            assert!(r_jump.abs() < 7.5e-3, "jump off the error model by {:+.3}%", 100.0 * r_jump);
            assert!(r_elong.abs() < 7.5e-3, "elongation off the error model by {:+.3}%", 100.0 * r_elong);
        }
    }
}

/// V5: the strip's mean shear stress τ at mid-length against
/// u/(h1/G1 + h2/G2 + 1/D_t), and the jump there against τ/D_t.
///
/// Error model (interface_shear.toml, docs/accuracy.md: first order, p ≈ 0.95):
/// the opening is measured between nodal fields 0.375 h inside each layer, so
/// the jump between the layers' displacement lines comes out short by
/// δ = 0.375 h D_t (1/G1 + 1/G2) of τ/D_t (1.46% at h = 1 mm) and the strip
/// is that much stiffer: τ = u/(h1/G1 + h2/G2 + 1/D_t − 0.375 h (1/G1 + 1/G2)),
/// +1.24% on the plain formula. What is left after that term is bounded:
/// measured +0.15% (τ) and −0.18% (jump) on both paths; bound 0.5% ≈ 3× (the
/// jump was within 3% of τ/D_t, which an interface 1% too stiff passed; τ was
/// not asserted at all).
#[test]
fn v5_interface_in_simple_shear() {
    let m = variant("interface_shear.toml", &[]);
    let (_, _, g1) = moduli(&m, 0);
    let (_, _, g2) = moduli(&m, 1);
    let (h1, h2, d_t, u) = (0.005, 0.005, 1.0e7, 2.0e-6);
    let tau_theory = u / (h1 / g1 + h2 / g2 + 1.0 / d_t);
    let shift = 0.375 * m.scene.grid.cell[0] * (1.0 / g1 + 1.0 / g2);
    let tau_model = u / (h1 / g1 + h2 / g2 + 1.0 / d_t - shift);
    let mut taus = Vec::new();
    for path in [Path::Cpu, Path::Gpu] {
        let Some((_, ps)) = run_on_full(path, &m) else { continue };
        let mid = |p: &Particle| (p.x0[0] as f64 - 0.03).abs() < 0.004;
        let tau = mean_stress(&ps, 2, |p| p.material < 2 && mid(p));
        let (e_tau, r_tau) = ((tau - tau_theory) / tau_theory, (tau - tau_model) / tau_model);
        eprintln!(
            "V5 {path:?}: mean shear stress at mid-length {tau:.3} Pa, u/(h1/G1 + h2/G2 + 1/D_t) = {tau_theory:.3} Pa ({:+.3}%), with the 0.375 h term {tau_model:.3} Pa ({:+.3}%)",
            100.0 * e_tau,
            100.0 * r_tau
        );
        taus.push(tau);
        let below = displacement_at(&ps, 0, 0, 1, h1, mid);
        let above = displacement_at(&ps, 1, 0, 1, h1, mid);
        let jump = above - below;
        let err = (jump - tau / d_t) / (tau / d_t);
        let r_jump = err + shift * d_t;
        eprintln!(
            "V5 {path:?}: τ = {tau:.3} Pa, jump {jump:.4e} vs τ/D_t {:.4e} ({:+.3}%; {:+.3}% after the 0.375 h term, {:.2}%)",
            tau / d_t,
            100.0 * err,
            100.0 * r_jump,
            100.0 * shift * d_t
        );
        assert!(r_tau.abs() < 5e-3, "shear stress off the error model by {:+.3}%", 100.0 * r_tau);
        assert!(r_jump.abs() < 5e-3, "jump off the error model by {:+.3}%", 100.0 * r_jump);
    }
    if let [cpu, gpu] = taus[..] {
        // f32 atomics order only: measured equal to the digits printed.
        assert!((cpu - gpu).abs() < 1e-3 * tau_theory, "CPU τ {cpu} and GPU τ {gpu} differ");
    }
}

/// V6: the blocks vibrate against the soft interface at ω² = D_n (1/(ρ1 L1) +
/// 1/(ρ2 L2)) within 3%; pushed past the stability limit (D_n = 1e14) the
/// interface falls back to perfect and the run reports it (and stays finite).
#[test]
fn v6_soft_interface_vibration_and_fallback() {
    let m = variant("interface_vibration.toml", &[]);
    let omega = (1.0e9f64 * (2.0 / (1000.0 * 0.01))).sqrt();
    for path in [Path::Cpu, Path::Gpu] {
        let Some(out) = run_on(path, &m) else { continue };
        let rows = out.material_rows(0);
        let t: Vec<f64> = rows.iter().map(|r| r.time).collect();
        let v: Vec<f64> = rows.iter().map(|r| r.v[0]).collect();
        let c = zero_crossings(&t, &v);
        assert!(c.len() >= 4, "too few crossings: {c:?}");
        let period = 2.0 * (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
        let measured = 2.0 * std::f64::consts::PI / period;
        let err = (measured - omega) / omega;
        let soft_fraction = out.contact.interface_fallback_nodes as f64 / out.contact.contact_nodes as f64;
        // Energy balance: kinetic + strain + the interface's spring energy.
        let energy: Vec<f64> = (0..rows.len())
            .map(|i| {
                out.material_rows(0)[i].kinetic_energy
                    + out.material_rows(1)[i].kinetic_energy
                    + rows[i].strain_energy
                    + out.material_rows(1)[i].strain_energy
                    + rows[i].contact.interface_energy
            })
            .collect();
        let e0 = energy[0];
        let (lo, hi) = energy.iter().fold((f64::MAX, f64::MIN), |(a, b), e| (a.min(*e), b.max(*e)));
        let spring_max = rows.iter().map(|r| r.contact.interface_energy).fold(0.0, f64::max);
        eprintln!(
            "V6 {path:?}: total energy with the interface's within [{:.3}, {:.3}] of the start; the spring stores up to {:.2} of it",
            lo / e0,
            hi / e0,
            spring_max / e0
        );
        // Measured within [0.964, 1.037] on both paths; 10% ≈ 3× (unchanged).
        assert!(
            lo > 0.9 * e0 && hi < 1.1 * e0 && spring_max > 0.5 * e0,
            "the interface energy must close the balance"
        );
        eprintln!(
            "V6 {path:?}: ω = {measured:.1} rad/s vs {omega:.1} ({:+.3}%), fallback in {:.1}% of interface node-steps",
            100.0 * err,
            100.0 * soft_fraction
        );
        // Measured −0.19% on both paths: about the two-mass model's neglect of
        // the blocks' own compliance (D_n L / M = 0.007, a few tenths of a
        // percent in ω). Bound 0.6% ≈ 3× (was 3%: an interface area 3% too
        // large, +1.5% in ω, passed).
        assert!(err.abs() < 6e-3, "ω off by {:+.3}%", 100.0 * err);
        let stiff = variant(
            "interface_vibration.toml",
            &[("dn_tension = 1.0e9\ndn_compression = 1.0e9", "dn_tension = 1.0e14\ndn_compression = 1.0e14")],
        );
        let out = run_on(path, &stiff).unwrap();
        let stiff_fraction = out.contact.interface_fallback_nodes as f64 / out.contact.contact_nodes as f64;
        eprintln!("V6 {path:?} D_n = 1e14: fallback in {:.1}% of interface node-steps", 100.0 * stiff_fraction);
        assert!(
            stiff_fraction > 0.9 && stiff_fraction > 2.0 * soft_fraction,
            "a too-stiff interface must fall back (and be counted)"
        );
    }
}

/// Largest difference between two runs' histories: positions and velocities of
/// every material at every output, relative to `scale_x` and `scale_v`.
fn history_difference(a: &mmpm::sim::RunOutcome, b: &mmpm::sim::RunOutcome, scale_x: f64, scale_v: f64) -> f64 {
    assert_eq!(a.history.len(), b.history.len());
    a.history
        .iter()
        .zip(&b.history)
        .map(|(r, s)| ((r.x[0] - s.x[0]).abs().max((r.x[1] - s.x[1]).abs()) / scale_x).max((r.v[0] - s.v[0]).abs().max((r.v[1] - s.v[1]).abs()) / scale_v))
        .fold(0.0, f64::max)
}

/// The limits of the law: D = −1 in every direction is one bonded body (the
/// `single` law), and D_nt = D_t = 0 with D_nc = −1 is frictionless contact;
/// the same histories to round-off, on both paths (measured identical on
/// the CPU: the limits take the same arithmetic as the laws they equal). The first runs the pull of V4,
/// the second the frictionless block of V1 on its rigid floor.
#[test]
fn interface_limits_equal_bonded_and_frictionless() {
    let bonded = variant(
        "interface_tension.toml",
        &[(
            "dt = -1.0\ndn_tension = 5.0e6\ndn_compression = 5.0e6",
            "dt = -1.0\ndn_tension = -1.0\ndn_compression = -1.0",
        )],
    );
    let single = variant(
        "interface_tension.toml",
        &[("law = \"interface\"\ndt = -1.0\ndn_tension = 5.0e6\ndn_compression = 5.0e6", "law = \"single\"")],
    );
    let slide = |law: &str| {
        let text = std::fs::read_to_string(scene_path("slide_flat.toml"))
            .unwrap()
            .replace("cell = 0.001", "cell = 0.002")
            .replace("law = \"coulomb\"\nfriction = 0.3", law);
        model(&parse(&text))
    };
    let (open, frictionless) = (
        slide("law = \"interface\"\ndt = 0.0\ndn_tension = 0.0\ndn_compression = -1.0"),
        slide("law = \"frictionless\""),
    );
    for path in [Path::Cpu, Path::Gpu] {
        // The first quarter of the pull (its load ramp) and the first half of
        // the slide (the gravity ramp and sliding after it): an identity holds
        // or breaks from the first step, and the full runs cost a minute more.
        let Some(a) = run_on_steps(path, &bonded, bonded.n_steps / 4) else { continue };
        let b = run_on_steps(path, &single, single.n_steps / 4).unwrap();
        // Scales: the grip's 2 µm travel and its peak speed 4e-5 m/s.
        let d = history_difference(&a, &b, 2e-6, 4e-5);
        eprintln!("interface D = -1 vs single {path:?}: largest history difference {d:.2e} (of the pull's travel / peak speed)");
        assert!(d < 1e-3, "bonded interface differs from one body by {d:e}");
        if path == Path::Gpu {
            // The open-interface identity is law arithmetic shared with the
            // CPU (physics::contact); the CPU checks it.
            continue;
        }
        let (a, b) = (
            run_on_steps(path, &open, open.n_steps / 2).unwrap(),
            run_on_steps(path, &frictionless, frictionless.n_steps / 2).unwrap(),
        );
        let d = history_difference(&a, &b, 0.002, 0.3);
        eprintln!("interface (0, 0, -1) vs frictionless {path:?}: largest history difference {d:.2e} (of a cell / the final speed)");
        assert!(d < 1e-6, "open interface differs from frictionless contact by {d:e}");
    }
}

/// Issue 14's pull test: two blocks (E = 1 and 2 MPa, ν = 0, 20 mm long,
/// 10 mm thick, 1 mm cells) joined by an interface of D_n = `dn` (D_t
/// perfect), between rigid grips bonded with `single`: the left one fixed, the
/// right one pulled along the bar at `v` (reached over 5 ms), the whole drawn
/// at `deg` to the grid, default normals.
fn pull_scene(deg: f64, dn: f64, v: f64, cell: f64, end: f64) -> String {
    let (s, c) = deg.to_radians().sin_cos();
    let (grip, len, thick, centre) = (0.004, 0.02, 0.01, [0.035, 0.025]);
    let rect = |x0: f64, x1: f64| turned_rect(deg, centre, [x0, x1], [-thick / 2.0, thick / 2.0]);
    format!(
        r#"
[run]
end_time = {end}
output_interval = 0.001
cfl = 0.5

[grid]
origin = [0.0, 0.0]
size = [0.07, 0.05]
cell = {cell}

[[material]]
name = "left"
kind = "linear_elastic"
E = 1.0e6
nu = 0.0
rho = 1000.0

[[material]]
name = "right"
kind = "linear_elastic"
E = 2.0e6
nu = 0.0
rho = 1000.0

[[material]]
name = "fixed_grip"
kind = "rigid"
velocity = [0.0, 0.0]

[[material]]
name = "pulled_grip"
kind = "rigid"
velocity = {{ table = [[0.0, 0.0, 0.0], [0.005, {}, {}], [1.0, {}, {}]] }}

[[body]]
material = "fixed_grip"
shape = {{ {} }}

[[body]]
material = "left"
shape = {{ {} }}

[[body]]
material = "right"
shape = {{ {} }}

[[body]]
material = "pulled_grip"
shape = {{ {} }}

[multimaterial]

[[contact]]
materials = ["left", "right"]
law = "interface"
dt = -1.0
dn_tension = {dn}
dn_compression = {dn}

[[contact]]
law = "single"
"#,
        v * c,
        v * s,
        v * c,
        v * s,
        rect(-len - grip, -len),
        rect(-len, 0.0),
        rect(0.0, len),
        rect(len, len + grip),
    )
}

/// The pulled grip's force along the bar, N per metre of thickness, against time.
fn grip_force(out: &mmpm::sim::RunOutcome, deg: f64) -> Vec<(f64, f64)> {
    let (s, c) = deg.to_radians().sin_cos();
    out.material_rows(3).iter().map(|r| (r.time, -(r.f[0] * c + r.f[1] * s))).collect()
}

/// The series stiffness of the pull: grip force rate v·H / (L1/E1 + L2/E2 + 1/D_n).
fn pull_rate(dn: f64, v: f64) -> f64 {
    v * 0.01 / (0.02 / 1.0e6 + 0.02 / 2.0e6 + 1.0 / dn)
}

/// Issue 14: the interface stays a linear spring until its opening passes
/// half a cell, along the grid and at 30° and 45° to it. D_n = 5 MPa/m makes
/// the interface 87% of the pull's compliance; pulled at 10 mm/s the opening
/// reaches 0.52 cells by 60 ms. Grip force slopes over 10–35 ms and 35–60 ms
/// within 5% of the series stiffness (measured +0.62%/−0.27%, +1.57%/+0.26%,
/// +2.15%/+1.49%, with the grips' bond ending at their surface; before that
/// +0.62%/+1.09%, +1.97%/+0.81%, +3.0%/+1.6%, and at 5 mm/s to 120 ms
/// +0.35%/+0.77%, +2.0%/+1.1%, +2.8%/+1.8%; before the bonded-area scale, at
/// 5 mm/s: −33%/−80% along the grid), and no
/// node counted past the method's range.
#[test]
fn interface_pull_stays_linear_past_half_a_cell_cpu() {
    let (dn, v) = (5.0e6, 0.01);
    let exact = pull_rate(dn, v);
    for deg in [0.0, 30.0, 45.0] {
        let out = run_on(Path::Cpu, &model(&parse(&pull_scene(deg, dn, v, 0.001, 0.06)))).unwrap();
        let f = grip_force(&out, deg);
        let half = |lo: f64, hi: f64| fit(&f.iter().copied().filter(|p| p.0 >= lo && p.0 <= hi).collect::<Vec<_>>()).0;
        let (first, second) = (half(0.01, 0.035), half(0.035, 0.06));
        eprintln!(
            "pull at {deg}°: slopes {first:.1}, {second:.1} N/(s·m), series {exact:.1} ({:+.2}%, {:+.2}%); largest area scale {:.2}",
            100.0 * (first / exact - 1.0),
            100.0 * (second / exact - 1.0),
            out.contact.interface_max_scale
        );
        for s in [first, second] {
            assert!((s / exact - 1.0).abs() < 0.05, "{deg}°: slope {s}, series stiffness {exact}");
        }
        assert_eq!(out.contact.interface_thin_nodes, 0, "{deg}°: {:?}", out.warnings);
        assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    }
}

/// The same on the GPU, along the grid, at 30° and at 45°, over the first
/// 20 ms (the full runs take minutes on a software adapter): the grip force
/// within 1% of the CPU's at every output from 10 ms on (measured 1.3e-6,
/// 2.1e-5 and 4.7e-6 of the force; by hand over the whole 60 ms, to 0.52
/// cells of opening: 1.5e-6, 2.9e-3, 4.0e-6).
#[test]
fn interface_pull_gpu_matches_cpu() {
    for deg in [0.0, 30.0, 45.0] {
        let m = model(&parse(&pull_scene(deg, 5.0e6, 0.01, 0.001, 0.02)));
        let Some(gpu) = run_on(Path::Gpu, &m) else { return };
        let cpu = run_on(Path::Cpu, &m).unwrap();
        let (c, g) = (grip_force(&cpu, deg), grip_force(&gpu, deg));
        let scale = c.last().unwrap().1.abs();
        let worst = c
            .iter()
            .zip(&g)
            .filter(|(a, _)| a.0 >= 0.01)
            .map(|(a, b)| (a.1 - b.1).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "pull at {deg}°: grip force CPU {:.4}, GPU {:.4} at 20 ms; largest difference {:.2e} of it",
            c.last().unwrap().1,
            g.last().unwrap().1,
            worst / scale
        );
        assert!(worst < 0.01 * scale, "{deg}°: CPU {c:?}\nGPU {g:?}");
        assert!((cpu.contact.interface_max_scale - gpu.contact.interface_max_scale).abs() < 0.01);
    }
}

/// Past its range the run says so: pulled on until the opening passes about
/// 0.6 cells (2 mm cells, 20 mm/s), the interface's nodes see under a third
/// of the bonded area, a warning names the step and the likely cause, and
/// summary.json's count is not zero.
#[test]
fn interface_opened_past_its_range_warns() {
    let m = model(&parse(&pull_scene(0.0, 5.0e6, 0.02, 0.002, 0.1)));
    let out = run_on(Path::Cpu, &m).unwrap();
    eprintln!("{:?}", out.warnings);
    assert!(out.contact.interface_thin_nodes > 0);
    assert_eq!(out.warnings.len(), 1, "{:?}", out.warnings);
    for w in ["by step", "interface nodes", "area at bonding", "half a cell", "refine the grid"] {
        assert!(out.warnings[0].contains(w), "'{w}' missing from {}", out.warnings[0]);
    }
}

/// V5's bilayer drawn at `deg` to the grid: the bottom held by a fixed rigid
/// grip, the top one moved 2 µm along the layers (V5's sine-squared velocity
/// over 40 ms, then held), both bonded with `single`; default normals.
fn shear_scene(deg: f64, d_t: f64) -> String {
    let (s, c) = deg.to_radians().sin_cos();
    let centre = shear_centre(deg);
    let rect = |y0: f64, y1: f64| turned_rect(deg, centre, [-0.03, 0.03], [y0, y1]);
    let table: Vec<String> = (0..=20)
        .map(|i| {
            let t = 0.002 * i as f64;
            let v = 1.0e-4 * (std::f64::consts::PI * t / 0.04).sin().powi(2);
            format!("[{t}, {}, {}]", v * c, v * s)
        })
        .collect();
    format!(
        r#"
[run]
end_time = 0.05
output_interval = 0.0005
cfl = 0.5

[grid]
origin = [0.0, 0.0]
size = [0.08, {}]
cell = 0.001

[[material]]
name = "lower"
kind = "linear_elastic"
E = 1.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "upper"
kind = "linear_elastic"
E = 2.0e6
nu = 0.3
rho = 1000.0

[[material]]
name = "base"
kind = "rigid"
velocity = [0.0, 0.0]

[[material]]
name = "grip"
kind = "rigid"
velocity = {{ table = [{}] }}

[[body]]
material = "base"
shape = {{ {} }}

[[body]]
material = "lower"
shape = {{ {} }}

[[body]]
material = "upper"
shape = {{ {} }}

[[body]]
material = "grip"
shape = {{ {} }}

[multimaterial]

[[contact]]
materials = ["lower", "upper"]
law = "interface"
dt = {d_t}
dn_tension = -1.0
dn_compression = -1.0

[[contact]]
law = "single"
"#,
        2.0 * centre[1] + 0.002,
        table.join(", "),
        rect(-0.0025, 0.0),
        rect(0.0, 0.005),
        rect(0.005, 0.01),
        rect(0.01, 0.0125),
    )
}

/// Where the bilayer of `shear_scene` is turned about: its 60 mm length
/// drawn at 45° needs a taller grid.
fn shear_centre(deg: f64) -> [f64; 2] {
    [0.04, if deg > 30.0 { 0.035 } else { 0.024 }]
}

/// τ of `shear_scene`: the layers' mean shear stress in the layers' frame,
/// over their particles within 4 mm of mid-length (away from the free ends).
fn shear_tau(deg: f64, ps: &[Particle]) -> f64 {
    let (s, c) = deg.to_radians().sin_cos();
    let o = shear_centre(deg);
    let along = |p: &Particle| (p.x0[0] as f64 - o[0]) * c + (p.x0[1] as f64 - o[1]) * s;
    let v: Vec<f64> = ps
        .iter()
        .filter(|p| p.material < 2 && along(p).abs() < 0.004)
        .map(|p| {
            let [xx, yy, xy, _] = p.stress.map(|x| x as f64);
            (yy - xx) * s * c + xy * (c * c - s * s)
        })
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// V5 drawn at 30° and 45° to the grid, CPU: τ within 5% of u / (h1/G1 +
/// h2/G2 + 1/D_t) (issue 14). Measured +0.64% at 30° and +2.41% at 45°
/// (+1.31% at 15°, +1.40% along the grid, by hand), and −1.17% at 30° with
/// a perfect interface. Before a `single` bond to a rigid grip held only the
/// nodes within half a spacing of its surface (`rigid_bond_holds`), 30° gave
/// −12.4%: every node the grips' particles reached took their velocity, up
/// to a cell into the layers, whose particles there lost their strain
/// (docs/verification.md V5).
#[test]
fn v5_interface_in_simple_shear_at_an_angle_cpu() {
    let d_t = 1.0e7;
    let run = |deg: f64| {
        let m = model(&parse(&shear_scene(deg, d_t)));
        let (_, _, g1) = moduli(&m, 0);
        let (_, _, g2) = moduli(&m, 1);
        let theory = 2.0e-6 / (0.005 / g1 + 0.005 / g2 + 1.0 / d_t);
        let (_, ps) = run_on_full(Path::Cpu, &m).unwrap();
        (shear_tau(deg, &ps), theory)
    };
    let (a, b) = rayon::join(|| run(30.0), || run(45.0));
    for (deg, (tau, theory)) in [(30, a), (45, b)] {
        let e = tau / theory - 1.0;
        eprintln!("V5 at {deg}°: τ = {tau:.3} Pa, theory {theory:.3} Pa ({:+.2}%)", 100.0 * e);
        assert!(e.abs() < 0.05, "{deg}°: τ {tau}, theory {theory}");
    }
}

/// The same at 30° on the GPU, to 15 ms (the full run takes minutes on a
/// software adapter), with the grip still moving: τ within 1% of the CPU's
/// (measured by hand over the full run: +0.50% against +0.64% of theory).
#[test]
fn v5_at_30_degrees_gpu_matches_cpu() {
    let m = model(&parse(&shear_scene(30.0, 1.0e7)));
    let steps = (0.015 / m.dt).ceil() as u64;
    let Some((_, gpu)) = run_on_steps_full(Path::Gpu, &m, steps) else { return };
    let (_, cpu) = run_on_steps_full(Path::Cpu, &m, steps).unwrap();
    let (c, g) = (shear_tau(30.0, &cpu), shear_tau(30.0, &gpu));
    eprintln!("V5 at 30°, 15 ms: τ CPU {c:.4} Pa, GPU {g:.4} Pa ({:+.2e})", g / c - 1.0);
    assert!((g / c - 1.0).abs() < 0.01, "CPU {c}, GPU {g}");
}
