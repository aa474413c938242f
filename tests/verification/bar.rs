//! Core verification on both paths: V7 (bar vibration, and its energy over
//! about 100 periods for every update method) and V8 identity (two identical
//! materials that stick equal one material).

use crate::common::*;
use mmpm::scene::MaterialKind;

/// The bar's period (from the zero crossings of its mean velocity) and the
/// largest drift of kinetic + strain energy from the start, as a fraction.
fn period_and_drift(out: &mmpm::sim::RunOutcome) -> (f64, f64) {
    let rows = out.material_rows(0);
    let t: Vec<f64> = rows.iter().map(|r| r.time).collect();
    let vx: Vec<f64> = rows.iter().map(|r| r.v[0]).collect();
    let crossings = zero_crossings(&t, &vx);
    assert!(crossings.len() >= 8, "too few zero crossings: {crossings:?}");
    // Crossings come every half period.
    let period = 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let energy: Vec<f64> = rows.iter().map(|r| r.kinetic_energy + r.strain_energy).collect();
    let drift = energy.iter().map(|e| (e - energy[0]).abs()).fold(0.0, f64::max) / energy[0];
    (period, drift)
}

/// 4L/c for the bar of `scene` (L = 1 m, c from the constrained modulus).
fn bar_period(scene: &mmpm::Scene) -> f64 {
    let MaterialKind::LinearElastic { e, nu, rho } = scene.materials[0].kind else {
        panic!()
    };
    let modulus = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
    4.0 * 1.0 / (modulus / rho).sqrt()
}

/// V7: fixed–free bar in uniaxial strain (uGIMP, USAVG+, L/40, ≈ 5.8 periods),
/// on both paths, which agree.
#[test]
fn v7_bar_period_and_energy() {
    let scene = load("bar_vibration.toml");
    let m = model(&scene);
    let exact = bar_period(&scene);
    let mut periods = Vec::new();
    for path in [Path::Cpu, Path::Gpu] {
        let Some(out) = run_on(path, &m) else { continue };
        let (period, drift) = period_and_drift(&out);
        let err = (period - exact) / exact;
        eprintln!(
            "V7 {path:?}: period {period:.6} s, exact {exact:.6} s, error {:+.4}%, largest energy drift {:.4}%",
            100.0 * err,
            100.0 * drift
        );
        // Period: the spatial error of the first mode at L/40 is O((kh)²) ≈
        // (π/80)²/24 = 6e-5 and the zero crossings are interpolated linearly
        // between outputs 1/69 of a period apart; measured +0.020% on both paths.
        // Bound 0.1% = 5× that (was 2%: a modulus 2% off, 1% in the period, passed).
        assert!(err.abs() < 1e-3, "period error {:.4}%", 100.0 * err);
        // Energy: measured 0.013% largest drift on both paths; bound 0.05% ≈ 4×
        // (was 1%: a velocity damped by 2e-6 a step, 0.39% over the run, passed).
        assert!(drift < 5e-4, "energy drift {:.4}%", 100.0 * drift);
        periods.push(period);
    }
    if let [cpu, gpu] = periods[..] {
        // f32 atomics order only: measured identical to 1e-6 s.
        assert!((cpu - gpu).abs() < 1e-5 * exact, "CPU period {cpu} and GPU period {gpu} differ");
    }
}

/// Long-run energy: the V7 bar, coarse (L/10, 2 × 2 particles a cell, Courant
/// 0.5: at 0.8 USL− inverts a particle) over 100 periods, for every update method on both paths. The largest drift of
/// kinetic + strain energy from the start is bounded per method from
/// measurement with a stated margin: a method that gains or bleeds energy a
/// little each step (a stray damping, a PIC blend) shows here, where 6 periods
/// hide it.
#[test]
fn v7_long_run_energy_every_method() {
    use mmpm::scene::Method;
    let base = std::fs::read_to_string(scene_path("bar_vibration.toml")).unwrap();
    for method in Method::ALL {
        let text = base
            .replace("end_time = 0.2 ", "end_time = 3.45 ")
            .replace("output_interval = 0.0005", "output_interval = 0.005")
            .replace("size = [1.25, 0.1]", "size = [1.2, 0.1]")
            .replace("cell = 0.025", "cell = 0.1")
            .replace("method = \"USAVG+\"", &format!("method = \"{}\"", method.name()));
        let scene = parse(&text);
        let exact = bar_period(&scene);
        let m = model(&scene);
        for path in [Path::Cpu, Path::Gpu] {
            let clock = std::time::Instant::now();
            let Some(out) = run_on(path, &m) else { continue };
            let secs = clock.elapsed().as_secs_f64();
            let (period, drift) = period_and_drift(&out);
            let rows = out.material_rows(0);
            let energy = |r: &mmpm::output::history::HistoryRow| r.kinetic_energy + r.strain_energy;
            let (e0, e_end) = (energy(rows[0]), energy(rows[rows.len() - 1]));
            let e_max = rows.iter().map(|r| energy(r)).fold(0.0, f64::max);
            eprintln!(
                "  end {:+.4}%, highest {:+.4}% of the start, {secs:.1} s",
                100.0 * (e_end - e0) / e0,
                100.0 * (e_max - e0) / e0
            );
            let end = out.material_rows(0).last().unwrap().time;
            eprintln!(
                "V7 long run {} {path:?}: {:.0} periods, period error {:+.3}%, largest energy drift {:.4}%",
                method.name(),
                end / exact,
                100.0 * (period - exact) / exact,
                100.0 * drift
            );
            // The drift is each method's own numerical dissipation at this
            // coarse resolution (USL− the most), the same on both paths to
            // 1e-5 of itself: measured largest drift 9.99% (USF), 35.2% (USL−),
            // 9.98% (USL+), 6.81% (USAVG+). The bound is that value ± 10% of
            // it, a band rather than a ceiling: a stray damping of 2e-6 a step
            // (−6% over the run) and a method that starts gaining both fail.
            let measured = match method {
                Method::Usf => 0.0999,
                Method::UslMinus => 0.352,
                Method::UslPlus => 0.0998,
                Method::UsavgPlus => 0.0681,
            };
            assert!(
                (drift - measured).abs() < 0.1 * measured,
                "{} on {path:?}: largest energy drift {:.3}% over 100 periods, expected {:.2}% ± 10% of it",
                method.name(),
                100.0 * drift,
                100.0 * measured
            );
        }
    }
}

/// Largest |Δx| and |Δv| between the final particles of two runs on `path`.
fn max_particle_difference(path: Path, a: &mmpm::Model, b: &mmpm::Model) -> Option<(f64, f64)> {
    let (_, pa) = run_on_full(path, a)?;
    let (_, pb) = run_on_full(path, b)?;
    assert_eq!(pa.len(), pb.len());
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    for (p, q) in pa.iter().zip(&pb) {
        for k in 0..2 {
            dx = dx.max((p.position()[k] - q.position()[k]).abs() as f64);
            dv = dv.max((p.v[k] - q.v[k]).abs() as f64);
        }
    }
    Some((dx, dv))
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
    for path in [Path::Cpu, Path::Gpu] {
        let Some((dx, dv)) = max_particle_difference(path, &stick, &single) else {
            continue;
        };
        eprintln!("V8 identity (stick) {path:?}: max |Δx| = {dx:.3e} m, max |Δv| = {dv:.3e} m/s");
        assert!(dx < 2e-7, "positions differ by {dx:e}");
        assert!(dv < 2e-6, "velocities differ by {dv:e}");
    }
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
    let (two, one) = (cut(true), cut(false));
    for path in [Path::Cpu, Path::Gpu] {
        let Some((dx, dv)) = max_particle_difference(path, &two, &one) else {
            continue;
        };
        eprintln!("V8 identity (single law) {path:?}: max |Δx| = {dx:.3e} m, max |Δv| = {dv:.3e} m/s");
        assert!(dx < 1e-6, "positions differ by {dx:e}");
        assert!(dv < 1e-5, "velocities differ by {dv:e}");
    }
}
