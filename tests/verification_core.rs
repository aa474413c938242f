//! Core verification on the CPU reference path: V7 (bar vibration) and V8
//! identity (two identical materials that stick equal one material).

mod common;
use common::*;
use mmpm::scene::MaterialKind;
use mmpm::Solver;

/// V7: fixed–free bar in uniaxial strain. Period within 2% of 4L/c and total
/// energy drift under 1% over the run (≈ 5.8 periods), uGIMP, USAVG+.
#[test]
fn v7_bar_period_and_energy() {
    let scene = load("bar_vibration.toml");
    let m = model(&scene);
    let (out, _) = run_cpu(&m);
    let rows = out.material_rows(0);
    let t: Vec<f64> = rows.iter().map(|r| r.time).collect();
    let vx: Vec<f64> = rows.iter().map(|r| r.v[0]).collect();
    let crossings = zero_crossings(&t, &vx);
    assert!(crossings.len() >= 8, "too few zero crossings: {crossings:?}");
    // Crossings come every half period.
    let period = 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let MaterialKind::LinearElastic { e, nu, rho } = scene.materials[0].kind else {
        panic!()
    };
    let modulus = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let exact = 4.0 * 1.0 / (modulus / rho).sqrt();
    let err = (period - exact) / exact;
    eprintln!("V7 period {period:.6} s, exact {exact:.6} s, error {:.3}%", 100.0 * err);
    assert!(err.abs() < 0.02, "period error {:.3}%", 100.0 * err);
    let energy: Vec<f64> = rows.iter().map(|r| r.kinetic_energy + r.strain_energy).collect();
    let drift = energy.iter().map(|e| (e - energy[0]).abs()).fold(0.0, f64::max) / energy[0];
    eprintln!(
        "V7 energy: start {:.6e} J, end {:.6e} J, largest drift {:.3}%",
        energy[0],
        energy[energy.len() - 1],
        100.0 * drift
    );
    assert!(drift < 0.01, "energy drift {:.3}%", 100.0 * drift);
}

fn max_particle_difference(a: &mmpm::Model, b: &mmpm::Model) -> (f64, f64) {
    let (_, mut sa) = run_cpu(a);
    let (_, mut sb) = run_cpu(b);
    let (pa, pb) = (sa.particles().unwrap(), sb.particles().unwrap());
    assert_eq!(pa.len(), pb.len());
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    for (p, q) in pa.iter().zip(&pb) {
        for k in 0..2 {
            dx = dx.max((p.position()[k] - q.position()[k]).abs() as f64);
            dv = dv.max((p.v[k] - q.v[k]).abs() as f64);
        }
    }
    (dx, dv)
}

/// V8 identity with `stick`: the block under gravity stays in compression across
/// the cut, so two fields that stick equal one field. "Round-off" here: the two
/// runs add the same terms in a different order in f32 (per-field sums, then the
/// centre-of-mass recombination), so they agree to a few ulps of the values
/// (positions ~0.2 m: ulp 1.5e-8; velocities reach ~0.01 m/s).
#[test]
fn v8_identity_stick_equals_single_material() {
    let stick = model(&load("identity_stick.toml"));
    let single = model(&load("identity_single.toml"));
    let (dx, dv) = max_particle_difference(&stick, &single);
    eprintln!("V8 identity (stick): max |Δx| = {dx:.3e} m, max |Δv| = {dv:.3e} m/s");
    assert!(dx < 2e-7, "positions differ by {dx:e}");
    assert!(dv < 2e-6, "velocities differ by {dv:e}");
}

/// V8 identity with `single` on a vibrating bar cut in two: the cut sees tension
/// and compression, and `single` keeps the fields together in both.
#[test]
fn v8_identity_single_law_on_vibrating_bar() {
    let base = std::fs::read_to_string(scene_path("bar_vibration.toml")).unwrap();
    let base = base.replace("end_time = 0.2 ", "end_time = 0.05 ");
    let cut = |two_materials: bool| {
        let mut s = base.replace(
            "[[body]]\nmaterial = \"bar\"\nshape = { rect = { min = [0.0, 0.0], max = [1.0, 0.1] } }",
            "[[body]]\nmaterial = \"bar\"\nshape = { rect = { min = [0.0, 0.0], max = [0.5, 0.1] } }\nparticles_per_cell = 2\nvelocity_sine = { amplitude = [0.1, 0.0], direction = [1.0, 0.0], wavelength = 4.0 }\n\n[[body]]\nmaterial = \"MAT2\"\nshape = { rect = { min = [0.5, 0.0], max = [1.0, 0.1] } }",
        );
        if two_materials {
            s = s.replace("MAT2", "bar2");
            s.push_str("\n[[material]]\nname = \"bar2\"\nkind = \"linear_elastic\"\nE = 1.0e7\nnu = 0.3\nrho = 1000.0\n\n[multimaterial]\n\n[[contact]]\nlaw = \"single\"\n");
        } else {
            s = s.replace("MAT2", "bar");
        }
        model(&parse(&s))
    };
    let (dx, dv) = max_particle_difference(&cut(true), &cut(false));
    eprintln!("V8 identity (single law): max |Δx| = {dx:.3e} m, max |Δv| = {dv:.3e} m/s");
    assert!(dx < 1e-6, "positions differ by {dx:e}");
    assert!(dv < 1e-5, "velocities differ by {dv:e}");
}
