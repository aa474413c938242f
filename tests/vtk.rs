//! ParaView output read back by VTK's own XML readers (tests/vtk/read_series.py,
//! Python `vtk`), not by our writer: a contact scene's particle and contact-node
//! series on both paths, with the point counts, times and fields checked against
//! the run.

mod common;

use common::Path as SolverPath;
use mmpm::cpu::CpuSolver;
use mmpm::sim::{run, NoProgress, RunOptions};
use mmpm::Solver;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// The reader's JSON, or `None` (skip) where Python's `vtk` is missing on a
/// developer machine; in CI (.ci/run installs it) a missing reader fails.
fn read_series(pvds: &[&Path]) -> Option<Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/vtk/read_series.py");
    let out = Command::new("python3").arg(&script).args(pvds).output();
    let missing = |why: String| {
        let last = why.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim().to_string();
        common::skip::skip(&format!("no independent VTK reader (python3 -m pip install vtk): {last}"));
        None
    };
    match out {
        Err(e) => missing(format!("python3: {e}")),
        Ok(o) if !o.status.success() => {
            let err = String::from_utf8_lossy(&o.stderr).to_string();
            if err.contains("No module named 'vtkmodules'") || err.contains("No module named 'vtk") {
                missing(err)
            } else {
                panic!("the VTK reader failed on our files:\n{err}")
            }
        }
        Ok(o) => Some(serde_json::from_slice(&o.stdout).expect("reader prints JSON")),
    }
}

fn check_series(path: SolverPath) {
    let model = common::variant("disks_contact.toml", &[("output_interval = 0.02", "output_interval = 0.1")]);
    let dir = tempfile::tempdir().unwrap();
    let mut solver: Box<dyn Solver> = match path {
        SolverPath::Cpu => Box::new(CpuSolver::new(&model)),
        SolverPath::Gpu => {
            let Some(ctx) = common::skip::gpu_or_skip(&mmpm::gpu::GpuOptions::from_env().expect("MMPM_* options")) else {
                return;
            };
            Box::new(mmpm::gpu::GpuSolver::with_context(ctx, &model).unwrap())
        }
    };
    let opts = RunOptions {
        out_dir: Some(dir.path()),
        snapshots: false,
        vtk: true,
        max_steps: None,
    };
    let outcome = run(&model, solver.as_mut(), &opts, &NoProgress).unwrap();
    assert!(outcome.failure.is_none());
    let last = solver.particles().unwrap();
    let (parts, nodes) = (dir.path().join("particles.pvd"), dir.path().join("contact_nodes.pvd"));
    assert_eq!(outcome.vtk, vec![parts.clone(), nodes.clone()]);
    let Some(json) = read_series(&[&parts, &nodes]) else {
        return;
    };
    let pframes = json[parts.to_str().unwrap()].as_array().unwrap();
    let nframes = json[nodes.to_str().unwrap()].as_array().unwrap();
    // One file per output time, in time order, with the history's times.
    let times: Vec<f64> = outcome.history.iter().filter(|r| r.material == 0).map(|r| r.time).collect();
    assert_eq!(pframes.len(), times.len());
    assert_eq!(nframes.len(), times.len());
    let n = model.particles.len() as u64;
    let total_mass: f64 = model.particles.iter().map(|p| p.mass as f64).sum();
    let mut contact_frames = 0;
    for (k, (pf, nf)) in pframes.iter().zip(nframes).enumerate() {
        for f in [pf, nf] {
            let t = f["timestep"].as_f64().unwrap();
            assert!((t - times[k]).abs() <= 1e-12 * times[k].max(1.0), "frame {k}: pvd time {t} vs {}", times[k]);
            assert!((f["time_value"].as_f64().unwrap() - t).abs() <= 1e-12 * t.max(1.0), "TimeValue in the file");
        }
        assert_eq!(pf["points"].as_u64(), Some(n), "frame {k}: one point per particle");
        assert_eq!(pf["verts"].as_u64(), Some(n), "frame {k}: one vertex cell per particle");
        let arrays = pf["arrays"].as_object().unwrap();
        for (name, comps) in [
            ("material", 1),
            ("field", 1),
            ("mass", 1),
            ("volume", 1),
            ("velocity", 3),
            ("displacement", 3),
            ("stress", 6),
            ("strain", 6),
            ("contact_nodes", 1),
            ("contact_normal", 3),
        ] {
            let a = &arrays.get(name).unwrap_or_else(|| panic!("frame {k}: no point array {name}"));
            assert_eq!(a["components"].as_u64(), Some(comps), "{name}");
            assert_eq!(a["tuples"].as_u64(), Some(n), "{name}");
        }
        let mass = arrays["mass"]["sum"].as_f64().unwrap();
        assert!((mass - total_mass).abs() < 1e-5 * total_mass, "frame {k}: mass {mass} vs {total_mass}");
        // Two disks, two materials and two fields: indices 0 and 1, half each.
        assert_eq!(arrays["material"]["sum"].as_f64(), Some((n / 2) as f64));
        assert_eq!(arrays["field"]["sum"].as_f64(), Some((n / 2) as f64));
        let node_points = nf["points"].as_u64().unwrap();
        let narrays = nf["arrays"].as_object().unwrap();
        for (name, comps) in [("fields", 1), ("field_mass", 2), ("normal_field", 1), ("normal", 3), ("gap", 1)] {
            let a = &narrays.get(name).unwrap_or_else(|| panic!("frame {k}: no node array {name}"));
            assert_eq!(a["components"].as_u64(), Some(comps), "{name}");
            assert_eq!(a["tuples"].as_u64(), Some(node_points), "{name}");
        }
        let near = arrays["contact_nodes"]["sum"].as_f64().unwrap();
        if node_points > 0 {
            contact_frames += 1;
            assert_eq!(narrays["fields"]["max_abs"].as_f64(), Some(2.0));
            assert!((narrays["normal"]["max_abs"].as_f64().unwrap() - 1.0).abs() < 0.5, "unit normals");
            assert!(near > 0.0, "frame {k}: contact nodes but no particle near one");
        } else {
            assert_eq!(near, 0.0, "frame {k}: no contact node, yet particles count some");
        }
    }
    // The disks meet at t ≈ 1.09 s and part before t = 3 s.
    assert!(
        contact_frames >= 3 && contact_frames < pframes.len() - 5,
        "{contact_frames} frames with contact nodes"
    );
    // The last frame is the final state, to f32 round-off.
    let lastf = pframes.last().unwrap();
    let x_sum: f64 = last.iter().map(|p| p.x0[0] as f64 + p.u[0] as f64).sum();
    assert!((lastf["x_sum"].as_f64().unwrap() - x_sum).abs() < 1e-9 * n as f64, "positions");
    let first = &lastf["first_point"];
    assert!((first[0].as_f64().unwrap() - (last[0].x0[0] as f64 + last[0].u[0] as f64)).abs() < 1e-12);
    let v0 = &lastf["arrays"]["velocity"]["first"];
    assert_eq!(v0[0].as_f64().unwrap() as f32, last[0].v[0]);
    assert_eq!(v0[2].as_f64(), Some(0.0));
    let s0 = &lastf["arrays"]["stress"]["first"];
    // VTK order xx, yy, zz, xy; ours xx, yy, xy, zz.
    assert_eq!(s0[2].as_f64().unwrap() as f32, last[0].stress[3]);
    assert_eq!(s0[3].as_f64().unwrap() as f32, last[0].stress[2]);
}

#[test]
fn contact_series_read_back_by_vtk_cpu() {
    check_series(SolverPath::Cpu);
}

#[test]
fn contact_series_read_back_by_vtk_gpu() {
    check_series(SolverPath::Gpu);
}

#[test]
fn green_strain_of_a_stretch_and_a_rotation() {
    // Uniaxial stretch λ = 1.1: E_xx = (λ² − 1)/2.
    let e = mmpm::output::vtk::green_strain([0.1, 0.0, 0.0, 0.0]);
    assert!((e[0] - 0.105).abs() < 1e-6 && e[1] == 0.0 && e[3] == 0.0);
    // A rigid rotation strains nothing.
    let (c, s) = (0.6f32.cos(), 0.6f32.sin());
    let e = mmpm::output::vtk::green_strain([c - 1.0, -s, s, c - 1.0]);
    assert!(e.iter().all(|v| v.abs() < 1e-6), "{e:?}");
}

#[test]
fn single_field_scene_writes_particles_only() {
    let model = common::model(&common::load("bar_vibration.toml"));
    let dir = tempfile::tempdir().unwrap();
    let mut solver = CpuSolver::new(&model);
    let opts = RunOptions {
        out_dir: Some(dir.path()),
        snapshots: false,
        vtk: true,
        max_steps: Some(40),
    };
    let outcome = run(&model, &mut solver, &opts, &NoProgress).unwrap();
    let parts = dir.path().join("particles.pvd");
    assert_eq!(outcome.vtk, vec![parts.clone()]);
    assert!(!dir.path().join("contact_nodes.pvd").exists());
    let Some(json) = read_series(&[&parts]) else {
        return;
    };
    let frames = json[parts.to_str().unwrap()].as_array().unwrap();
    assert_eq!(frames.len(), outcome.history.len());
    let arrays = frames.last().unwrap()["arrays"].as_object().unwrap();
    assert_eq!(arrays["stress"]["tuples"].as_u64(), Some(model.particles.len() as u64));
    assert!(!arrays.contains_key("contact_nodes") && !arrays.contains_key("contact_normal"));
    // The bar vibrates: it has velocities and strains by then.
    assert!(arrays["velocity"]["max_abs"].as_f64().unwrap() > 0.0);
    assert!(arrays["strain"]["max_abs"].as_f64().unwrap() > 0.0);
}

/// A scene with a plastic material writes each particle's equivalent plastic
/// strain (`plastic_strain`, 0 for the other materials); other scenes do not.
#[test]
fn plastic_strain_is_written_with_a_plastic_material() {
    let elastic = common::model(&common::parse(common::GOOD));
    let plastic = common::model(&common::parse(
        &common::GOOD.replace("kind = \"elastic\"", "kind = \"plastic\"\nyield_stress = 1.0e4"),
    ));
    let states: Vec<[f32; 4]> = plastic.particles.iter().map(|_| [0.0, 0.0, 0.0, 0.25]).collect();
    let with = mmpm::output::vtk::particles_vtp(&plastic, &plastic.particles, &states, None, 0.0);
    let without = mmpm::output::vtk::particles_vtp(&elastic, &elastic.particles, &[], None, 0.0);
    let has = |b: &[u8]| String::from_utf8_lossy(b).contains("Name=\"plastic_strain\"");
    assert!(has(&with) && !has(&without));
    // The values: 0.25 as f32 in the appended data.
    assert!(with.windows(4).any(|w| w == 0.25f32.to_le_bytes()), "ε̄ = 0.25 not in the file");
}
