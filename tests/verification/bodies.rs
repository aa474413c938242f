//! Many bodies of one material, each in its own velocity field
//! (`[multimaterial] fields = "body"`, docs/verification.md V12) on both paths.

use crate::common::*;
use mmpm::model::Particle;

/// Mass-weighted centre and velocity of the particles `pick` selects.
fn centre(ps: &[Particle], pick: impl Fn(&Particle) -> bool) -> ([f64; 2], [f64; 2], f64) {
    let (mut m, mut x, mut v) = (0.0, [0.0; 2], [0.0; 2]);
    for p in ps.iter().filter(|p| pick(p)) {
        let w = p.mass as f64;
        let pos = p.position();
        m += w;
        for k in 0..2 {
            x[k] += w * pos[k] as f64;
            v[k] += w * p.v[k] as f64;
        }
    }
    ([x[0] / m, x[1] / m], [v[0] / m, v[1] / m], m)
}

/// The CPU path is deterministic: equal to the last bit. The GPU path's float
/// atomics add in no fixed order, so two runs differ by rounding (measured on
/// lavapipe: 2e-8 m, 2e-7 m/s at the end of V3): within 1e-6 m and 1e-5 m/s.
fn same_particles(path: Path, a: &[Particle], b: &[Particle], what: &str) {
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(b) {
        assert_eq!(p.field, q.field, "{what}");
        if path == Path::Cpu {
            assert_eq!((p.u, p.v), (q.u, q.v), "{path:?}: {what}");
        } else {
            let d = (0..2).map(|k| ((p.u[k] - q.u[k]).abs(), (p.v[k] - q.v[k]).abs()));
            assert!(
                d.clone().all(|(du, dv)| du < 1e-6 && dv < 1e-5),
                "{path:?}: {what}: {:?} {:?} against {:?} {:?}",
                p.u,
                p.v,
                q.u,
                q.v
            );
        }
    }
}

/// V3's two disks made of one material. With `fields = "body"` each disk has
/// its own field and the run is V3's two-material run again: the same
/// fields in the same order, so the same numbers (measured: identical to the
/// last bit on the CPU path, to rounding on the GPU's). With the default `fields = "material"` the two
/// share one field: single-field MPM, V3's single-field run to the last bit
/// (they interact a cell early and rebound through the shared nodes, with no
/// contact law).
#[test]
fn same_material_disks_bounce_only_with_body_fields() {
    let one_material = [
        ("material = \"disk_b\"", "material = \"disk_a\""),
        ("[[material]]\nname = \"disk_b\"\nkind = \"elastic\"\nE = 1000.0\nnu = 0.3\nrho = 1000.0\n", ""),
    ];
    let body_mode = [one_material[0], one_material[1], ("[multimaterial]\n", "[multimaterial]\nfields = \"body\"\n")];
    for path in [Path::Cpu, Path::Gpu] {
        let Some((two, two_ps)) = run_on_full(path, &variant("disks_contact.toml", &[])) else {
            continue;
        };
        let (body, body_ps) = run_on_full(path, &variant("disks_contact.toml", &body_mode)).unwrap();
        let (_, shared_ps) = run_on_full(path, &variant("disks_contact.toml", &one_material)).unwrap();
        let a = |p: &Particle| p.x0[0] < 0.5;
        let b = |p: &Particle| p.x0[0] > 0.5;
        let (_, va, _) = centre(&body_ps, a);
        let (_, vb, _) = centre(&body_ps, b);
        let (_, va2, _) = centre(&two_ps, a);
        println!("{path:?}: body fields: disk velocities {va:?} {vb:?}; two materials {va2:?}");
        assert!(
            va[0] < -0.05 && va[1] < -0.05 && vb[0] > 0.05 && vb[1] > 0.05,
            "{path:?}: the disks did not bounce apart"
        );
        same_particles(path, &body_ps, &two_ps, "body fields against V3's two-material run");
        let (e_body, e_two) = (
            body.material_rows(0).last().unwrap().kinetic_energy,
            two.material_rows(0).last().unwrap().kinetic_energy,
        );
        let e_two_total = e_two + two.material_rows(1).last().unwrap().kinetic_energy;
        assert!(
            (e_body / e_two_total - 1.0).abs() < 1e-5,
            "{path:?}: kinetic energy {e_body} against {e_two_total}"
        );
        // One field: single-field MPM, V3's single-field run to the last bit
        // (no contact law acts; the disks meet as one body, from a cell early).
        let (_, single_ps) = run_on_full(path, &variant("disks_single_field.toml", &[])).unwrap();
        same_particles(path, &shared_ps, &single_ps, "one material in one field against V3's single-field run");
        let (_, sa, _) = centre(&shared_ps, a);
        println!("{path:?}: one field: disk a ends at {sa:?} (single-field MPM, as V3)");
    }
}

/// A column of ten disks (R = 10 mm, 5 cells, E = 0.25 MPa) of one material
/// on a rigid floor between the grid's slip walls (which keep the frictionless
/// stack from toppling), gravity ramped in over 0.1 s, every other setting at
/// its default but `fields = "body"`: eleven fields, in four tagged slots a
/// node (the default).
fn disk_column() -> mmpm::Model {
    disk_column_with("")
}

/// `disk_column` with more `[multimaterial]` keys.
fn disk_column_with(multimaterial: &str) -> mmpm::Model {
    let mut text = String::from(
        r#"
[run]
end_time = 0.25
output_interval = 0.005
gravity = [0.0, -9.80665]
gravity_ramp = 0.1

[grid]
origin = [0.0, 0.0]
size = [0.02, 0.23]
cell = 0.002
bc = { left = "slip", right = "slip" }

[[material]]
name = "grain"
kind = "elastic"
E = 2.5e5
nu = 0.3
rho = 1000.0

[[material]]
name = "floor"
kind = "rigid"

[[body]]
material = "floor"
shape = { rect = { min = [0.0, 0.0], max = [0.02, 0.01] } }

[multimaterial]
fields = "body"
"#,
    );
    text.push_str(multimaterial);
    text.push_str("\n[[contact]]\nlaw = \"frictionless\"\n");
    for k in 0..10 {
        text.push_str(&format!(
            "\n[[body]]\nmaterial = \"grain\"\nshape = {{ disk = {{ center = [0.01, {:.3}], radius = 0.01 }} }}\n",
            0.02 + 0.02 * k as f64
        ));
    }
    model(&parse(&text))
}

/// The column's vertical momentum balance from `t1` on (gravity at full
/// strength): its momentum change against the impulse of the floor (the
/// reaction in history.csv, a per-step mean over each output interval) and of
/// gravity, as a fraction of the gravity impulse.
fn momentum_closure(out: &mmpm::sim::RunOutcome, t1: f64) -> f64 {
    let (grain, floor) = (out.material_rows(0), out.material_rows(1));
    let weight = grain[0].mass * G;
    let k1 = grain.iter().position(|r| r.time >= t1 - 1e-9).unwrap();
    let (mut impulse, mut span) = (0.0, 0.0);
    for k in k1 + 1..grain.len() {
        let dt = grain[k].time - grain[k - 1].time;
        impulse -= floor[k].f[1] * dt;
        span += dt;
    }
    let dp = grain.last().unwrap().p[1] - grain[k1].p[1];
    (dp - (impulse - weight * span)) / (weight * span)
}

/// The column at rest: the floor's reaction averaged over 0.1–0.25 s against
/// the weight (the stack still rings by ±7% of it), the momentum balance,
/// and the disks' interpenetration (their centres against 2R; the contact
/// flattening is part of it). The GPU path runs the first 600 steps
/// (lavapipe takes about 10 ms a step here) against the CPU's.
#[test]
fn disk_column_rests_on_the_floor() {
    let m = disk_column();
    assert_eq!(m.fields.len(), 11);
    assert!(m.config.sparse && m.params.n_slots == 4);
    let h = 0.002;
    let (out, ps) = run_on_full(Path::Cpu, &m).unwrap();
    let grain = out.material_rows(0);
    let weight = grain[0].mass * G;
    let floor: Vec<f64> = out.material_rows(1).iter().filter(|r| r.time > 0.1 + 1e-9).map(|r| r.f[1]).collect();
    let err = -floor.iter().sum::<f64>() / floor.len() as f64 / weight - 1.0;
    let closure = momentum_closure(&out, 0.1);
    let centres: Vec<[f64; 2]> = (1..=10).map(|f| centre(&ps, |p| p.field == f).0).collect();
    let overlap = centres
        .windows(2)
        .map(|w| 0.02 - (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .fold(f64::MIN, f64::max);
    let into_floor = 0.01 - (centres[0][1] - 0.01);
    println!(
        "CPU: floor reaction {:+.2}% of the weight; momentum balance closes to {:+.2e} of the gravity impulse; neighbours' centres at most {:.3} cells closer than 2R, the bottom disk's {:.3} cells closer than R to the floor",
        100.0 * err,
        closure,
        overlap / h,
        into_floor / h
    );
    assert!(err.abs() < 0.02, "floor reaction {:+.2}% of the weight (bound 2%)", 100.0 * err);
    assert!(closure.abs() < 1e-3, "momentum balance off by {closure:+.2e} of the gravity impulse");
    assert!(
        overlap < 0.5 * h && into_floor < 0.5 * h,
        "disks interpenetrate by {:.2} cells",
        overlap.max(into_floor) / h
    );
    let steps = 600;
    let Some((_, gpu)) = run_on_steps_full(Path::Gpu, &m, steps) else { return };
    let (_, cpu) = run_on_steps_full(Path::Cpu, &m, steps).unwrap();
    let d = (1..=10u32)
        .map(|f| {
            let (a, b) = (centre(&cpu, |p| p.field == f), centre(&gpu, |p| p.field == f));
            ((a.0[0] - b.0[0]).hypot(a.0[1] - b.0[1]), (a.1[0] - b.1[0]).hypot(a.1[1] - b.1[1]))
        })
        .fold((0.0f64, 0.0f64), |m, x| (m.0.max(x.0), m.1.max(x.1)));
    let fall = centre(&cpu, |p| p.field == 10).1[1];
    println!(
        "GPU − CPU after {steps} steps: disk centres within {:.2e} cells, velocities within {:.2e} m/s (top disk moving at {fall:.3e} m/s)",
        d.0 / h,
        d.1
    );
    assert!(d.0 < 0.01 * h, "CPU and GPU disk centres differ by {:.3} cells", d.0 / h);
}

/// `[[pack]]` places the same grains from the same seed, other grains from
/// another, none overlapping (the model refuses overlapping bodies), each
/// grain in its own field.
#[test]
fn pack_is_reproducible_from_its_seed() {
    let a = model(&load("grains.toml"));
    let b = model(&load("grains.toml"));
    let c = variant("grains.toml", &[("seed = 2", "seed = 3")]);
    let centres = |m: &mmpm::Model| -> Vec<[f64; 2]> {
        m.scene
            .bodies
            .iter()
            .filter_map(|b| match b.shape {
                mmpm::scene::Shape::Disk { center, .. } => Some(center),
                _ => None,
            })
            .collect()
    };
    assert_eq!(centres(&a).len(), 12);
    assert_eq!(centres(&a), centres(&b));
    assert_ne!(centres(&a), centres(&c));
    assert_eq!(a.particles.len(), b.particles.len());
    assert!(a.particles.iter().zip(&b.particles).all(|(p, q)| p.x0 == q.x0 && p.field == q.field));
    let fields: std::collections::BTreeSet<u32> = a.particles.iter().filter(|p| p.material == 0).map(|p| p.field).collect();
    assert_eq!(fields.len(), 12);
}

/// Three disks of one material (fields = "body", V3's material and grid)
/// meeting at one point from 120° apart at unequal speeds, every contact
/// setting at its default: at nodes where all three fields meet, each is
/// corrected against the lumped rest of the others, and the sum of those
/// changes is taken back from the fields by mass
/// (`physics::contact::conserve_momentum`). Measured: the largest change of
/// the total nodal momentum in one contact pass, as a fraction of one disk's
/// momentum, 3.7e-9 (CPU) and 3.8e-9 (GPU), and the drift of the disks'
/// total momentum over the run, 1.2e-7 and 8e-8. Without the correction they
/// were 7.6e-3 and 0.11. The disks rebound outwards.
#[test]
fn three_fields_at_a_node_momentum() {
    use mmpm::model::node;
    let mut text = String::from(
        r#"
[run]
end_time = 2.5
output_interval = 0.05
cfl = 0.4

[grid]
origin = [0.0, 0.0]
size = [1.0, 1.0]
cells = [20, 20]

[[material]]
name = "disk"
kind = "elastic"
E = 1000.0
nu = 0.3
rho = 1000.0

[multimaterial]
fields = "body"

[[contact]]
law = "frictionless"
"#,
    );
    let speeds = [0.1, 0.12, 0.08];
    for (k, s) in speeds.iter().enumerate() {
        let a = std::f64::consts::TAU * k as f64 / 3.0 + 0.3;
        let (c, v) = ([0.5 + 0.2 * a.cos(), 0.5 + 0.2 * a.sin()], [-s * a.cos(), -s * a.sin()]);
        text.push_str(&format!(
            "\n[[body]]\nmaterial = \"disk\"\nshape = {{ disk = {{ center = [{:.6}, {:.6}], radius = 0.15 }} }}\nvelocity = [{:.6}, {:.6}]\n",
            c[0], c[1], v[0], v[1]
        ));
    }
    let m = model(&parse(&text));
    let disk_p = m.particles.iter().filter(|p| p.field == 0).map(|p| p.mass as f64).sum::<f64>() * 0.1;
    for path in [Path::Cpu, Path::Gpu] {
        let Some(mut s) = solver_on(path, &m) else { continue };
        let (stride, nf) = (m.config.node_stride(), m.params.n_slots as usize);
        let p0 = total_momentum(&s.particles().unwrap());
        let (mut worst, mut three) = (0.0f64, 0usize);
        each_contact_pass(s.as_mut(), &m, |before, after| {
            let mut d = [0.0f64; 2];
            for (nb, na) in before.chunks(stride * nf).zip(after.chunks(stride * nf)) {
                if nb == na {
                    continue;
                }
                if nb.chunks(stride).filter(|q| q[node::MASS] > 0.0).count() >= 3 {
                    three += 1;
                }
                for (qb, qa) in nb.chunks(stride).zip(na.chunks(stride)) {
                    d[0] += qa[node::PX] as f64 - qb[node::PX] as f64;
                    d[1] += qa[node::PY] as f64 - qb[node::PY] as f64;
                }
            }
            worst = worst.max(d[0].hypot(d[1]) / disk_p);
        });
        let p1 = total_momentum(&s.particles().unwrap());
        let drift = (p1[0] - p0[0]).hypot(p1[1] - p0[1]) / disk_p;
        println!(
            "{path:?}: {three} node-passes changed a node with three fields; largest change of the total nodal momentum in one pass {worst:.2e} of a disk's momentum; total momentum drift over the run {drift:.2e}"
        );
        assert!(three > 0, "no node held the three fields");
        assert!(
            worst < 1e-6 && drift < 1e-5,
            "{path:?}: momentum error {worst:.2e} per pass, {drift:.2e} over the run"
        );
        let ps = s.particles().unwrap();
        for f in 0..3u32 {
            let (x, v, _) = centre(&ps, |p| p.field == f);
            let outward = (x[0] - 0.5) * v[0] + (x[1] - 0.5) * v[1];
            assert!(outward > 0.0, "{path:?}: disk {f} still moves inwards: centre {x:?}, velocity {v:?}");
        }
    }
}

fn total_momentum(ps: &[Particle]) -> [f64; 2] {
    ps.iter()
        .fold([0.0; 2], |a, p| [a[0] + p.mass as f64 * p.v[0] as f64, a[1] + p.mass as f64 * p.v[1] as f64])
}

/// The column in the sparse layout (four tagged slots a node, the default
/// with `fields = "body"`) and in the dense one (`slots = "all"`, every one
/// of the eleven fields at every node): a node's slots hold its fields in
/// the dense layout's order, so while no node overflows the CPU path's runs
/// are the same to the last bit, in 35% of the grid memory.
#[test]
fn sparse_slots_match_the_dense_layout() {
    let (sparse, dense) = (disk_column(), disk_column_with("slots = \"all\"\n"));
    assert!(sparse.config.sparse && !dense.config.sparse);
    assert_eq!((sparse.params.n_slots, dense.params.n_slots), (4, 11));
    let per_node = |m: &mmpm::Model| m.params.n_slots as usize * m.bytes_per_node_slot();
    println!(
        "grid memory per node: sparse {} B (4 slots of {} B), dense {} B (11 fields of {} B)",
        per_node(&sparse),
        sparse.bytes_per_node_slot(),
        per_node(&dense),
        dense.bytes_per_node_slot()
    );
    assert_eq!(per_node(&sparse), 4 * (40 + 4));
    assert_eq!(per_node(&dense), 11 * 40);
    let steps = 1500;
    let (a, pa) = run_on_steps_full(Path::Cpu, &sparse, steps).unwrap();
    let (b, pb) = run_on_steps_full(Path::Cpu, &dense, steps).unwrap();
    assert_eq!(a.contact.slot_overflow_nodes, 0, "a node of the column overflowed four slots");
    assert!(a.contact.contact_nodes > 0);
    assert_eq!(a.contact.contact_nodes, b.contact.contact_nodes);
    same_particles(Path::Cpu, &pa, &pb, "sparse slots against the dense layout");
}

/// 400 grains (R 2.5–3.5 mm, 1.25–1.75 cells; E = 20 kPa) of one material,
/// packed at random in a box of slip walls, fall onto its floor and pile up,
/// frictionless: 400 velocity fields in 8 tagged slots a node. Measured on
/// both paths: the slots never overflow; with 3 slots they do, and the run
/// says so (history, summary, a warning). Frictionless contact among the
/// grains conserves the total nodal momentum in every contact pass to the
/// bound below; the CPU and GPU paths agree on the pile's centre of mass to
/// 1% of a cell through `POUR_AGREE` (measured: 2e-4–1.1e-3 cells at 0.06 s, 1–4e-3 at 0.07 s;
/// 5–6e-2 at the end, 0.12 s, where the GPU differed from its own rerun by
/// 5e-2: chaos, not a difference of the paths).
fn pour(slots: u32) -> mmpm::Model {
    model(&parse(&format!(
        r#"
[run]
end_time = 0.12
output_interval = 0.01
gravity = [0.0, -9.80665]

[grid]
origin = [0.0, 0.0]
size = [0.16, 0.2]
cell = 0.002
bc = {{ left = "slip", right = "slip", bottom = "slip" }}

[[material]]
name = "grain"
kind = "elastic"
E = 2.0e4
nu = 0.3
rho = 1000.0

[[pack]]
material = "grain"
region = {{ rect = {{ min = [0.0, 0.0], max = [0.16, 0.19] }} }}
radius = [0.0025, 0.0035]
count = 400
seed = 7

[multimaterial]
fields = "body"
slots = {slots}

[[contact]]
law = "frictionless"
"#
    )))
}

/// The pour's time through which the CPU and GPU centres of mass must agree
/// to 1% of a cell (s).
const POUR_AGREE: f64 = 0.06;

#[test]
fn four_hundred_grains_pour() {
    let m = pour(8);
    assert_eq!(m.fields.len(), 400);
    let h = 0.002;
    let mut cpu_rows: Vec<(u64, f64, [f64; 2])> = Vec::new();
    // The GPU runs to `POUR_AGREE` only (lavapipe takes about 0.2 s a step here).
    let agree_steps = (POUR_AGREE / m.dt).round() as u64;
    for path in [Path::Cpu, Path::Gpu] {
        let run = match path {
            Path::Cpu => run_on_full(path, &m),
            Path::Gpu => run_on_steps_full(path, &m, agree_steps),
        };
        let Some((out, ps)) = run else { continue };
        let rows: Vec<(u64, f64, [f64; 2])> = out.material_rows(0).iter().map(|r| (r.step, r.time, r.x)).collect();
        if path == Path::Cpu {
            cpu_rows = rows.clone();
        } else {
            // Granular flow is chaotic: round-off (the GPU's atomic sums come
            // in no fixed order) grows about tenfold every 10 ms once the
            // grains collide, so the bound holds while the pile forms.
            let mut compared = 0;
            for (step, t, b) in &rows {
                let Some((_, _, a)) = cpu_rows.iter().find(|r| r.0 == *step) else { continue };
                compared += 1;
                let d = (a[0] - b[0]).hypot(a[1] - b[1]);
                println!("t = {t:.3} s: centre of mass GPU − CPU {:.2e} cells", d / h);
                assert!(d < 0.01 * h, "t = {t}: CPU and GPU centres of mass {:.3} cells apart", d / h);
            }
            assert!(compared >= 7, "{compared} outputs compared");
        }
        let (x, v, _) = centre(&ps, |_| true);
        println!(
            "{path:?}: {} particles, {} steps; centre of mass ({:.5}, {:.5}) m moving at ({:+.4}, {:+.4}) m/s; {} contact node-steps, {} overflowed",
            ps.len(),
            out.steps,
            x[0],
            x[1],
            v[0],
            v[1],
            out.contact.contact_nodes,
            out.contact.slot_overflow_nodes
        );
        assert_eq!(out.contact.slot_overflow_nodes, 0, "{path:?}: eight slots overflowed");
        assert!(out.warnings.is_empty(), "{path:?}: {:?}", out.warnings);
    }
    // Three slots are too few where the pile is dense: counted and reported.
    let few = pour(3);
    let (out, _) = run_on_steps_full(Path::Cpu, &few, 400).unwrap();
    println!(
        "3 slots: {} overflowed node-steps in {} steps; warning: {:?}",
        out.contact.slot_overflow_nodes, out.steps, out.warnings
    );
    assert!(out.contact.slot_overflow_nodes > 0);
    assert!(out.warnings.iter().any(|w| w.contains("raise slots")), "{:?}", out.warnings);
    assert!(out.history.iter().any(|r| r.contact.slot_overflow_nodes > 0.0));
}

/// The pour's first 150 steps stage by stage: each frictionless contact pass
/// changes the total nodal momentum of the 400 fields by at most 1e-6 of the
/// pile's momentum then (the grains' exchanges cancel to rounding).
#[test]
fn four_hundred_grains_contact_conserves_momentum() {
    use mmpm::model::node;
    let mut m = pour(8);
    m.n_steps = 150;
    for path in [Path::Cpu, Path::Gpu] {
        let Some(mut s) = solver_on(path, &m) else { continue };
        let stride = m.config.node_stride();
        let (mut worst, mut passes) = (0.0f64, 0usize);
        each_contact_pass(s.as_mut(), &m, |before, after| {
            let (mut d, mut p) = ([0.0f64; 2], [0.0f64; 2]);
            for (qb, qa) in before.chunks(stride).zip(after.chunks(stride)) {
                for k in 0..2 {
                    d[k] += qa[node::PX + k] as f64 - qb[node::PX + k] as f64;
                    p[k] += qb[node::PX + k] as f64;
                }
            }
            if before != after {
                passes += 1;
                worst = worst.max(d[0].hypot(d[1]) / p[0].hypot(p[1]).max(1e-30));
            }
        });
        println!("{path:?}: {passes} contact passes changed the grid; largest change of the total nodal momentum {worst:.2e} of the pile's");
        assert!(passes > 0);
        assert!(worst < 1e-6, "{path:?}: a contact pass changed the total momentum by {worst:.2e}");
    }
}

/// `[output] body_history = true`: body_history.csv has a row per field at
/// every output time, and the grains' rows add up to their material's row in
/// history.csv (mass, centre of mass, momentum); the floor's row is the
/// floor material's. Written row by row into the output folder, the file is
/// what the run's rows in memory give.
#[test]
fn body_history_adds_up_to_the_material_rows() {
    use mmpm::output::history;
    use mmpm::sim::{run, NoProgress, RunOptions};
    let mut text = std::fs::read_to_string(scene_path("grains.toml")).unwrap();
    text = text.replace("[output]\n", "[output]\nbody_history = true\n");
    let m = model(&parse(&text));
    assert!(m.scene.output.body_history);
    let dir = tempfile::tempdir().unwrap();
    let mut solver = mmpm::cpu::CpuSolver::new(&m);
    let opts = RunOptions {
        out_dir: Some(dir.path()),
        snapshots: false,
        vtk: false,
        max_steps: Some(400),
    };
    let out = run(&m, &mut solver, &opts, &NoProgress).unwrap();
    let times: Vec<u64> = out.material_rows(0).iter().map(|r| r.step).collect();
    assert_eq!(out.body_history.len(), times.len() * m.fields.len());
    for &step in &times {
        let rows: Vec<&history::BodyRow> = out.body_history.iter().filter(|r| r.step == step).collect();
        let grain = out.material_rows(0).into_iter().find(|r| r.step == step).unwrap();
        let grains: Vec<&&history::BodyRow> = rows.iter().filter(|r| r.material == 0).collect();
        assert_eq!(grains.len(), 12);
        let mass: f64 = grains.iter().map(|r| r.mass).sum();
        let x: Vec<f64> = (0..2).map(|k| grains.iter().map(|r| r.mass * r.x[k]).sum::<f64>() / mass).collect();
        let p: Vec<f64> = (0..2).map(|k| grains.iter().map(|r| r.p[k]).sum::<f64>()).collect();
        assert!((mass / grain.mass - 1.0).abs() < 1e-12, "mass {mass} against {}", grain.mass);
        for k in 0..2 {
            assert!((x[k] - grain.x[k]).abs() < 1e-12, "step {step}: centre {x:?} against {:?}", grain.x);
            assert!(
                (p[k] - grain.p[k]).abs() < 1e-9 * grain.mass,
                "step {step}: momentum {p:?} against {:?}",
                grain.p
            );
        }
        let platen = rows.iter().find(|r| r.material == 1).unwrap();
        let material = out.material_rows(1).into_iter().find(|r| r.step == step).unwrap();
        assert_eq!(platen.x, material.x);
    }
    let file = std::fs::read_to_string(dir.path().join("body_history.csv")).unwrap();
    assert_eq!(file, format!("{}\n{}", history::BODY_HEADER, history::body_rows_csv(&m, &out.body_history)));
    assert!(file.contains(",grain#12,grain,") && file.contains(",platen,platen,"));
}
