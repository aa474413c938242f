//! Inputs past what MPM resolves end in a clear error on both paths, never a
//! panic or a run that finishes with nonsense:
//!
//! - a body thrown faster than a cell per step, and an impact that flings
//!   particles that fast: the run stops with `SolverError::Unstable` naming the
//!   step range, the particle and the cause (the fault check in g2p, CPU and
//!   WGSL alike). Before that check, the thrown disks flew apart and left the
//!   grid ten steps later with "enlarge the grid" as the likely cause.
//! - a time step above the stable one cannot be asked for: `run.dt` above h/c
//!   and `run.cfl` above 1 are refused when the scene loads.
//! - a body thinner than the particle spacing is refused when the model is
//!   built (it would hold one row of full-spacing particles, 2.5× its mass in
//!   the case here, or none); on its own lattice the same rect is exact.

mod common;

use common::Path;
use mmpm::error::SolverError;
use mmpm::sim::{run, NoProgress, RunOptions, RunOutcome};
use mmpm::Model;

/// `disks_contact.toml` (or another two-disk scene) with the disks thrown at
/// each other at `speed` m/s per component.
fn thrown(scene: &str, speed: f64) -> Model {
    let text = std::fs::read_to_string(common::scene_path(scene))
        .unwrap()
        .replace("velocity = [0.1, 0.1]", &format!("velocity = [{speed}, {speed}]"))
        .replace("velocity = [-0.1, -0.1]", &format!("velocity = [-{speed}, -{speed}]"));
    common::model(&common::parse(&text))
}

/// A run on `path` that may fail; `None` when the GPU test is skipped.
fn outcome(path: Path, model: &Model) -> Option<RunOutcome> {
    let mut solver = common::solver_on(path, model)?;
    let opts = RunOptions {
        out_dir: None,
        snapshots: false,
        vtk: false,
        max_steps: None,
    };
    Some(run(model, solver.as_mut(), &opts, &NoProgress).expect("no outputs written"))
}

/// The run stopped as unstable within `steps`, at a particle of `material`,
/// with the too-fast message; returns (from, to).
fn too_fast(path: Path, model: &Model, material: &str, steps: std::ops::RangeInclusive<u64>) -> Option<(u64, u64)> {
    let out = outcome(path, model)?;
    let err = out
        .failure
        .unwrap_or_else(|| panic!("{path:?}: the run finished ({} steps) instead of stopping", out.steps));
    let msg = err.to_string();
    eprintln!("{path:?}: {msg}");
    let SolverError::Unstable {
        from,
        to,
        particle,
        material: m,
        what,
        cause,
    } = err
    else {
        panic!("{path:?}: not an instability: {msg}");
    };
    assert!(
        steps.contains(&to) && from <= to,
        "{path:?}: stopped between steps {from} and {to}, expected within {steps:?}"
    );
    assert!((particle as usize) < model.particles.len());
    assert_eq!(m, material, "{path:?}: {msg}");
    assert!(what.contains("m per step") && what.contains("more than a cell"), "{path:?}: {what}");
    assert!(cause.contains("run.cfl") && cause.contains("|v|·dt"), "{path:?}: {cause}");
    assert!(
        msg.contains(&format!("between steps {from} and {to}")) && msg.contains(&format!("particle {particle}")),
        "{msg}"
    );
    assert_eq!(out.steps, to, "{path:?}: outputs kept up to the stop");
    Some((from, to))
}

#[test]
fn a_body_thrown_faster_than_a_cell_per_step_stops_at_once() {
    // h = 0.05 m, dt = 0.4 h / c = 0.0172 s (c = 1.16 m/s): 3.5 m/s moves
    // 0.060 m per step, 1.2 cells. The first step's fault check stops it (the
    // GPU reads its status at the next output, 3 steps later at most here).
    for scene in ["disks_contact.toml", "disks_single_field.toml"] {
        let model = thrown(scene, 3.5);
        for path in [Path::Cpu, Path::Gpu] {
            if let Some((from, _)) = too_fast(path, &model, "disk_a", 1..=3) {
                assert_eq!(from, 1, "{scene} {path:?}");
            }
        }
    }
}

#[test]
fn an_impact_that_flings_particles_faster_than_a_cell_per_step_stops() {
    // 1.5 m/s moves 0.026 m (0.52 cells) per step, but the disks meet at 1.8×
    // the wave speed and the impact flings rim particles to ~3 m/s: stopped at
    // step 13 on both paths (before this check: 'left the grid' at step 22).
    let model = thrown("disks_contact.toml", 1.5);
    for path in [Path::Cpu, Path::Gpu] {
        too_fast(path, &model, "disk_a", 8..=18);
    }
    // The bundled speed (0.1 m/s) runs to the end on both paths: the check does
    // not fire on a resolved impact.
    let model = thrown("disks_contact.toml", 0.1);
    for path in [Path::Cpu, Path::Gpu] {
        if let Some(out) = common::run_on(path, &model) {
            assert_eq!(out.steps, model.n_steps);
        }
    }
}

#[test]
fn a_time_step_above_the_stable_one_cannot_be_asked_for() {
    let base = std::fs::read_to_string(common::scene_path("disks_contact.toml")).unwrap();
    let model = thrown("disks_contact.toml", 0.1);
    let limit = model.scene.stable_dt();
    for (edit, key) in [(format!("dt = {:e}", 2.0 * limit), "run.dt"), ("cfl = 2.0".to_string(), "run.cfl")] {
        let text = base.replace("cfl = 0.4", &edit);
        let err = mmpm::Scene::parse(&text, "fast.toml").expect_err("accepted");
        let msg = err.to_string();
        assert_eq!(err.key(), Some(key), "{msg}");
        assert!(msg.contains("fix:"), "{msg}");
    }
}

/// `disks_single_field.toml` with disk_b replaced by a plate 0.01 m thick
/// (0.4 of the 0.025 m particle spacing) with `extra` keys in its body table.
fn thin_plate(extra: &str) -> String {
    let text = std::fs::read_to_string(common::scene_path("disks_single_field.toml")).unwrap();
    // The plate's lattice is `extra`'s to set, not the disk's.
    text.replace("velocity = [-0.1, -0.1]\nlattice = \"grid\"", "velocity = [-0.1, -0.1]").replace(
        "shape = { disk = { center = [0.75, 0.75], radius = 0.2 } }",
        &format!("shape = {{ rect = {{ min = [0.55, 0.505], max = [0.95, 0.515] }} }}{extra}"),
    )
}

#[test]
fn a_body_thinner_than_the_particle_spacing_is_refused() {
    let scene = common::parse(&thin_plate(""));
    let err = Model::build(&scene).expect_err("a plate 0.4 spacings thick was accepted");
    let msg = err.to_string();
    eprintln!("{msg}");
    assert_eq!(err.key(), Some("body[1].shape"), "{msg}");
    for w in [
        "thinner than the particle spacing",
        "1.000e-2 m",
        "2.500e-2 m",
        "2.50× its mass",
        "particles_per_cell",
        "lattice = \"body\"",
    ] {
        assert!(msg.contains(w), "'{w}' missing from: {msg}");
    }
    // Rotated and as other shapes: the thinnest direction, not the bounding box.
    // On the grid lattice: the default for a turned rect, its own lattice, fits any thickness.
    let rotated = thin_plate("\nlattice = \"grid\"").replace("max = [0.95, 0.515] }", "max = [0.95, 0.515], angle = 30.0 }");
    let e = Model::build(&common::parse(&rotated)).map(|_| ()).expect_err("rotated plate accepted");
    assert_eq!(e.key(), Some("body[1].shape"), "{e}");
    let ellipse = std::fs::read_to_string(common::scene_path("disks_single_field.toml")).unwrap().replace(
        "disk = { center = [0.75, 0.75], radius = 0.2 }",
        "ellipse = { center = [0.75, 0.7625], radii = [0.2, 0.008] }",
    );
    let e = Model::build(&common::parse(&ellipse)).map(|_| ()).expect_err("thin ellipse accepted");
    assert_eq!(e.key(), Some("body[1].shape"), "{e}");
    // Both fixes the message gives are accepted; on its own lattice the plate
    // is one row of particles 0.01 m tall and its mass is exact.
    let true_mass = 0.4 * 0.01 * 1000.0;
    for fix in ["\nlattice = \"body\"", "\nparticles_per_cell = 8"] {
        let model = common::model(&common::parse(&thin_plate(fix)));
        if fix.contains("body") {
            let mass: f64 = model.particles.iter().filter(|p| p.material == 1).map(|p| p.mass as f64).sum();
            assert!((mass / true_mass - 1.0).abs() < 1e-6, "mass {mass}, true {true_mass}");
        }
        // And it runs on both paths (the disk reaches the plate after ~0.5 s).
        for path in [Path::Cpu, Path::Gpu] {
            if let Some(out) = common::run_on_steps(path, &model, 40) {
                assert_eq!(out.steps, 40, "{fix} {path:?}");
            }
        }
    }
}
