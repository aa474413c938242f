//! J2 plasticity at large strain (docs/verification.md V10, V11) on both
//! paths: plane-strain compression between frictionless platens (plateau,
//! hardening slope, energy) and equal channel angular pressing (Segal's
//! strain), and the CPU and GPU paths against each other.

use crate::common::*;
use mmpm::model::{Model, KIND_PLASTIC};
use mmpm::scene::{MaterialKind, RigidVelocity};

const YIELD: f64 = 2.0e5;
const E: f64 = 2.0e8;
const NU: f64 = 0.3;
/// Block height and width, m.
const H0: f64 = 0.01;
/// The FLIP share of every compression test (see `compression`).
const FLIP: f64 = 0.99;

/// A 10 × 10 mm plastic block (E = 200 MPa, ν = 0.3, σ_y = 0.2 MPa) on the
/// grid's slip wall, pressed by a frictionless rigid platen that reaches 1 m/s
/// (0.2% of the P-wave speed) over 0.2 ms, to log strain `strain`. The tests
/// take a 1% PIC blend (`flip = 0.99`): it damps some of the elastic ringing
/// that lowers the mean flow stress (at 0.5 mm cells the plateau is −1.23%
/// with pure FLIP, −1.04% with 1%, +0.78% with 10%) while it takes only
/// 0.2% of the platen's work (1.3% with 5%), which the energy balance
/// does not count.
fn compression(cell: f64, hardening: Option<f64>, strain: f64) -> Model {
    let (v, ramp) = (1.0, 2.0e-4);
    let end = ramp / 2.0 + H0 * (1.0 - (-strain).exp()) / v;
    let hardening = hardening.map_or(String::new(), |h| format!("hardening = {h:e}"));
    model(&parse(&format!(
        r#"
[run]
end_time = {end:e}
output_interval = {:e}
cfl = 0.25
flip = {FLIP}

[grid]
origin = [0.0, 0.0]
size = [0.016, 0.012]
cell = {cell}
bc = {{ bottom = "slip" }}

[[material]]
name = "block"
kind = "plastic"
E = {E:e}
nu = {NU}
rho = 1000.0
yield_stress = {YIELD:e}
{hardening}

[[material]]
name = "platen"
kind = "rigid"
velocity = {{ table = [[0.0, 0.0, 0.0], [{ramp:e}, 0.0, -{v}], [1.0, 0.0, -{v}]] }}

[[body]]
material = "block"
shape = {{ rect = {{ min = [0.003, 0.0], max = [0.013, {H0}] }} }}

[[body]]
material = "platen"
shape = {{ rect = {{ min = [0.001, {H0}], max = [0.015, 0.011] }} }}

[multimaterial]

[[contact]]
law = "frictionless"
"#,
        end / 20.0
    )))
}

/// One sample of a compression run: log strain ln(h0/h) from the platen's
/// prescribed motion, the block's volume-weighted mean −σ_yy (Cauchy) and
/// mean equivalent plastic strain.
#[derive(Debug, Clone, Copy)]
struct Sample {
    strain: f64,
    stress: f64,
    ep: f64,
}

/// `n` samples at equal step intervals over the run (the first after one interval).
fn samples(path: Path, m: &Model, n: u64) -> Option<Vec<Sample>> {
    let mut solver = solver_on(path, m)?;
    let MaterialKind::Rigid { velocity } = &m.scene.materials[1].kind else {
        panic!("platen")
    };
    let velocity: RigidVelocity = velocity.clone();
    let mut out = Vec::new();
    for k in 1..=n {
        while solver.steps_done() < k * m.n_steps / n {
            solver.step().unwrap_or_else(|e| panic!("{path:?}: {e}"));
        }
        let t = solver.steps_done() as f64 * m.dt;
        let ps = solver.particles().unwrap();
        let plastic = solver.plastic().unwrap();
        let (mut vol, mut s, mut ep, mut count) = (0.0, 0.0, 0.0, 0.0);
        for (p, st) in ps.iter().zip(&plastic).filter(|(p, _)| p.material == 0) {
            let v = p.vol0 as f64 * mmpm::physics::materials::jacobian(p.disp_grad) as f64;
            vol += v;
            s -= v * p.stress[1] as f64;
            ep += st[3] as f64;
            count += 1.0;
        }
        let h = H0 + velocity.displacement(t)[1];
        out.push(Sample {
            strain: (H0 / h).ln(),
            stress: s / vol,
            ep: ep / count,
        });
    }
    Some(out)
}

/// Least-squares slope of y over x.
fn fit_slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let (xm, ym) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    pts.iter().map(|p| (p.0 - xm) * (p.1 - ym)).sum::<f64>() / pts.iter().map(|p| (p.0 - xm).powi(2)).sum::<f64>()
}

/// Elastic–perfectly plastic block, 0.5 mm cells (20 across): the axial stress
/// over log strains 2–5% (fully plastic, before the shear bands that grow from
/// the corners take over) against 2σ_y/√3. Measured: −1.04% CPU, −1.05% GPU
/// (they differ by 0.005%); bound 2% (the issue's).
#[test]
fn v10_plane_strain_compression_plateau() {
    let m = compression(0.0005, None, 0.05);
    let plateau = 2.0 * YIELD / 3f64.sqrt();
    let mut got = Vec::new();
    for path in [Path::Cpu, Path::Gpu] {
        let Some(s) = samples(path, &m, 20) else { continue };
        let window: Vec<&Sample> = s.iter().filter(|s| (0.02..=0.05).contains(&s.strain)).collect();
        assert!(window.len() >= 8, "{} samples in the window", window.len());
        let mean = window.iter().map(|s| s.stress).sum::<f64>() / window.len() as f64;
        let err = mean / plateau - 1.0;
        let ep = s.last().unwrap().ep;
        println!("{path:?}: plateau {mean:.5e} Pa, {:+.2}% of 2σ_y/√3; mean ε̄ at the end {ep:.4}", 100.0 * err);
        assert!(err.abs() < 0.02, "{path:?}: plateau {:+.2}% of 2σ_y/√3 (bound 2%)", 100.0 * err);
        // Plastic flow is isochoric: ε̄ = (2/√3) ln(h0/h) less the elastic part.
        assert!((ep / (2.0 / 3f64.sqrt() * 0.05) - 1.0).abs() < 0.1, "{path:?}: mean ε̄ {ep}");
        got.push((mean, ep));
    }
    if let [c, g] = got[..] {
        let (ds, de) = (g.0 / c.0 - 1.0, g.1 / c.1 - 1.0);
        println!("GPU − CPU: plateau {:+.3}%, ε̄ {:+.3}%", 100.0 * ds, 100.0 * de);
        assert!(ds.abs() < 0.01 && de.abs() < 0.01, "CPU and GPU differ: plateau {ds:+.2e}, ε̄ {de:+.2e}");
    }
}

/// Linear hardening H = 2 MPa (σ_y = σ_y0 + H ε̄): the slope of the axial
/// stress over log strains 2–6% against plane-strain theory with elastic
/// compressibility, dσ/dε = 1/((1 − ν/2)/E + 3/(4H)) (σ_zz = σ_yy/2 in the
/// plastic flow; rigid-plastic it is 4H/3). Measured at 0.5 mm cells: −3.38%
/// CPU, −3.64% GPU (1 mm cells, CPU: −0.76%); bound 5% (the issue's).
#[test]
fn v10_plane_strain_compression_hardening_slope() {
    let h = 2.0e6;
    let m = compression(0.0005, Some(h), 0.06);
    let theory = 1.0 / ((1.0 - NU / 2.0) / E + 3.0 / (4.0 * h));
    let mut got = Vec::new();
    for path in [Path::Cpu, Path::Gpu] {
        let Some(s) = samples(path, &m, 20) else { continue };
        let pts: Vec<(f64, f64)> = s.iter().filter(|s| (0.02..=0.06).contains(&s.strain)).map(|s| (s.strain, s.stress)).collect();
        let slope = fit_slope(&pts);
        let err = slope / theory - 1.0;
        println!("{path:?}: slope {slope:.4e} Pa against {theory:.4e} ({:+.2}%)", 100.0 * err);
        assert!(err.abs() < 0.05, "{path:?}: hardening slope {:+.2}% of theory (bound 5%)", 100.0 * err);
        got.push((slope, s.last().unwrap().stress));
    }
    if let [c, g] = got[..] {
        let ds = g.1 / c.1 - 1.0;
        println!("GPU − CPU: final stress {:+.3}%, slope {:+.3}%", 100.0 * ds, 100.0 * (g.0 / c.0 - 1.0));
        assert!(ds.abs() < 0.01, "CPU and GPU final stresses differ by {ds:+.2e}");
    }
}

/// Work of the platen (its reaction force from history.csv times its
/// prescribed displacement) against the block's strain energy, plastic work
/// and kinetic energy, in the perfectly plastic compression to 5%, on both
/// paths. Measured (CPU): 99.62% with the tests' 1% PIC blend, 99.84% with
/// pure FLIP; the blend's damping is the part not counted (with 5% PIC the
/// block held 98.57%). Bound 1% (the issue's).
#[test]
fn v10_compression_energy_balance() {
    let m = compression(0.0005, None, 0.05);
    let mut got = Vec::new();
    for path in [Path::Cpu, Path::Gpu] {
        let Some(out) = run_on(path, &m) else { continue };
        let platen = out.material_rows(1);
        let block = out.material_rows(0);
        let mut work = 0.0;
        for w in platen.windows(2) {
            // fy is the mean reaction over the interval ending at the row.
            work += w[1].f[1] * (w[0].x[1] - w[1].x[1]);
        }
        let last = block.last().unwrap();
        let held = last.strain_energy + last.plastic_work + last.kinetic_energy;
        println!(
            "{path:?}: platen work {work:.5e} J; strain {:.4e} + plastic {:.4e} + kinetic {:.4e} = {held:.5e} J ({:.2}%)",
            last.strain_energy,
            last.plastic_work,
            last.kinetic_energy,
            100.0 * held / work
        );
        assert!(last.plastic_work > 0.9 * held, "{path:?}: the block should have yielded throughout");
        assert!(
            (held / work - 1.0).abs() < 0.01,
            "{path:?}: energy balance off by {:+.2}%",
            100.0 * (held / work - 1.0)
        );
        got.push(held / work);
    }
    if let [c, g] = got[..] {
        println!("GPU − CPU: {:+.3}% of the work", 100.0 * (g - c));
        assert!((g - c).abs() < 0.01, "CPU and GPU balances differ by {:+.2e}", g - c);
    }
}

/// Equivalent plastic strain in the middle of the pressed billet: its
/// particles in the steady part of the exit channel, from half a width W past
/// the corner (x = W) to a width short of the billet's end (the head, which
/// deformed while it filled the channel), a quarter of W away from each wall;
/// and the mean punch force over the second half of the push.
fn ecap_measures(m: &Model, ps: &[mmpm::model::Particle], plastic: &[[f32; 4]], out: &mmpm::sim::RunOutcome) -> (f64, f64) {
    let w = 0.008;
    let billet = ps.iter().zip(plastic).filter(|(p, _)| m.materials[p.material as usize].kind == KIND_PLASTIC);
    let x_end = billet.clone().map(|(p, _)| p.position()[0] as f64).fold(f64::MIN, f64::max);
    let (a, b) = (1.5 * w, x_end - w);
    let mid: Vec<f64> = billet
        .filter(|(p, _)| {
            let x = p.position();
            (a..=b).contains(&(x[0] as f64)) && (0.25 * w..=0.75 * w).contains(&(x[1] as f64))
        })
        .map(|(_, s)| s[3] as f64)
        .collect();
    assert!(mid.len() > 20, "{} particles in the middle of the pressed billet", mid.len());
    let punch = out.material_rows(2);
    let half: Vec<f64> = punch.iter().filter(|r| r.time > 0.5 * m.scene.run.end_time).map(|r| r.f[1]).collect();
    (mid.iter().sum::<f64>() / mid.len() as f64, half.iter().sum::<f64>() / half.len() as f64)
}

fn run_ecap(m: &Model, path: Path, max_steps: Option<u64>) -> Option<(mmpm::sim::RunOutcome, Vec<mmpm::model::Particle>, Vec<[f32; 4]>)> {
    run_with_plastic(path, m, max_steps)
}

/// V11, ECAP through a 90° die with sharp corners (scenes/ecap.toml, 8 cells
/// across the channel), CPU: frictionless, the strain in the middle of the
/// pressed billet against Segal's 2 cot(45°)/√3 = 1.155 (measured 1.181,
/// +2.3%; bound 10%, the issue's) and the punch pressure against (2/√3) σ_y
/// (measured −2.6%: printed, the issue asks for none); with Coulomb friction
/// 0.1 on the die the punch force rises (measured +65%; bound: more than
/// +10%) and the strain, printed, falls to 1.083.
#[test]
fn v11_ecap_strain_and_punch_force_cpu() {
    let segal = 2.0 / 3f64.sqrt();
    let frictionless = model(&load("ecap.toml"));
    let friction = variant("ecap.toml", &[("friction = 0.0", "friction = 0.1")]);
    let (r0, r1) = rayon::join(
        || run_ecap(&frictionless, Path::Cpu, None).unwrap(),
        || run_ecap(&friction, Path::Cpu, None).unwrap(),
    );
    let (ep0, f0) = ecap_measures(&frictionless, &r0.1, &r0.2, &r0.0);
    let (ep1, f1) = ecap_measures(&friction, &r1.1, &r1.2, &r1.0);
    let MaterialKind::Plastic { yield_stress, .. } = frictionless.scene.materials[0].kind else {
        panic!("plastic billet")
    };
    let pressure = f0 / 0.008 / (2.0 / 3f64.sqrt() * yield_stress);
    println!(
        "frictionless: ε̄ {ep0:.4} ({:+.2}% of Segal's {segal:.4}); punch force {f0:.4e} N/m, pressure {:+.2}% of 2σ_y/√3",
        100.0 * (ep0 / segal - 1.0),
        100.0 * (pressure - 1.0)
    );
    println!(
        "μ = 0.1: ε̄ {ep1:.4} ({:+.2}%); punch force {f1:.4e} N/m ({:+.1}%)",
        100.0 * (ep1 / segal - 1.0),
        100.0 * (f1 / f0 - 1.0)
    );
    assert!((ep0 / segal - 1.0).abs() < 0.10, "frictionless ECAP strain {ep0} against Segal's {segal}");
    assert!(f1 > 1.1 * f0, "friction should raise the punch force: {f1:.4e} against {f0:.4e}");
}

/// The ECAP scene's first 2500 steps (the punch 1.1 mm in, the billet
/// yielding under it) on both paths: the billet's plastic work, the punch
/// force and the sum of the particles' ε̄ within 1% (measured 0.08–0.22%: the
/// flow at the corners amplifies the paths' different summation order).
#[test]
fn v11_ecap_gpu_matches_cpu() {
    let m = model(&load("ecap.toml"));
    let Some((g, _, gp)) = run_ecap(&m, Path::Gpu, Some(2500)) else { return };
    let (c, _, cp) = run_ecap(&m, Path::Cpu, Some(2500)).unwrap();
    let last = |o: &mmpm::sim::RunOutcome, k: usize| (*o.material_rows(k).last().unwrap()).clone();
    let (cw, gw) = (last(&c, 0).plastic_work, last(&g, 0).plastic_work);
    let (cf, gf) = (last(&c, 2).f[1], last(&g, 2).f[1]);
    let mean_ep = |s: &[[f32; 4]]| {
        s.iter()
            .zip(&m.particles)
            .filter(|(_, p)| p.material == 0)
            .map(|(s, _)| s[3] as f64)
            .sum::<f64>()
    };
    let (ce, ge) = (mean_ep(&cp), mean_ep(&gp));
    println!(
        "plastic work CPU {cw:.5e} GPU {gw:.5e} ({:+.3}%); punch force CPU {cf:.5e} GPU {gf:.5e} ({:+.3}%); Σε̄ {:+.3}%",
        100.0 * (gw / cw - 1.0),
        100.0 * (gf / cf - 1.0),
        100.0 * (ge / ce - 1.0)
    );
    assert!(cw > 0.0, "the billet should have yielded");
    for (what, a, b) in [("plastic work", cw, gw), ("punch force", cf, gf), ("Σε̄", ce, ge)] {
        assert!((b / a - 1.0).abs() < 0.01, "{what}: CPU {a:.5e}, GPU {b:.5e}");
    }
}

/// The return at one material point: a plane-strain shear increment far past
/// yield lands on the yield surface, |dev τ| = √(2/3) σ_y(ε̄), for linear and
/// power-law hardening (4 Newton steps), and below yield the law is the
/// neo-Hookean one exactly.
#[test]
fn return_mapping_lands_on_the_yield_surface() {
    use mmpm::physics::materials::{advance_disp_grad, stress, update_plastic, yield_stress};
    let (lambda, mu) = (1.0e8_f32, 5.0e7_f32);
    for (k, n) in [(0.0, 1.0), (50.0, 1.0), (20.0, 0.3)] {
        let m = mmpm::model::MaterialGpu {
            lambda,
            mu,
            kind: KIND_PLASTIC,
            yield_stress: 1.0e6,
            hard_k: k,
            hard_n: n,
            ..Default::default()
        };
        // Simple shear plus some compression in steps of 1e-3.
        let l = [-0.2, 1.0, 0.0, 0.1];
        let (mut h, mut state) = ([0.0f32; 4], [0.0f32; 4]);
        for step in 0..200 {
            h = advance_disp_grad(h, l, 1e-3);
            let (s, sigma) = update_plastic(&m, state, l, 1e-3, h);
            state = s;
            let j = mmpm::physics::materials::jacobian(h);
            let tau: Vec<f64> = sigma.iter().map(|x| (*x * j) as f64).collect();
            let mean = (tau[0] + tau[1] + tau[3]) / 3.0;
            let q = ((tau[0] - mean).powi(2) + (tau[1] - mean).powi(2) + (tau[3] - mean).powi(2) + 2.0 * tau[2].powi(2)).sqrt();
            let qy = (2.0f64 / 3.0).sqrt() * yield_stress(&m, state[3]) as f64;
            if state[3] == 0.0 {
                let elastic = stress(
                    &mmpm::model::MaterialGpu {
                        kind: mmpm::model::KIND_NEO_HOOKEAN,
                        ..m
                    },
                    h,
                );
                for (a, b) in sigma.iter().zip(&elastic) {
                    assert!(
                        (a - b).abs() <= 1e-4 * elastic[2].abs().max(1.0),
                        "step {step}: elastic {sigma:?} vs neo-Hookean {elastic:?}"
                    );
                }
                assert!(q <= qy * (1.0 + 1e-5), "step {step}: elastic state outside the yield surface");
            } else {
                assert!(
                    (q / qy - 1.0).abs() < 2e-4,
                    "K = {k}, n = {n}, step {step}: |dev τ| {q:.6e} vs √(2/3) σ_y {qy:.6e}"
                );
            }
        }
        assert!(state[3] > 0.05, "K = {k}, n = {n}: ε̄ = {} after 20% shear", state[3]);
    }
}
