//! Regression of every bundled scene, at its own resolution, on the CPU path,
//! against the `history.csv` stored in `tests/data/regression/` (provenance and
//! how to regenerate them in its README.md).
//!
//! Each scene runs without snapshots and its history is compared column by
//! column with the stored one: the first row and column outside the tolerance
//! fails the test with both values. The tolerance is the CPU path's thread-count
//! round-off (see `tests/determinism.rs`, [`SPREAD`] and [`tolerance`]), since the stored files
//! were made with 2 rayon threads and the machine running the test may have
//! another count.
//!
//! Run length: the six long scenes (interface_shear, interface_tension, punch,
//! roll_flat, slide_flat, slide_ramp) cost ~100 s of the ~110 s that full runs
//! of all twelve take on the 2-core test machine. By default each scene runs at
//! most [`BUDGET`] particle-steps, so those six compare a prefix of their run
//! (up to the last output step inside the budget; the test prints which);
//! `MMPM_REGRESSION_FULL=1` compares every scene to its end time.
//! `MMPM_BLESS=1` rewrites the stored files from full runs instead of comparing.

mod common;

use mmpm::output::history;
use mmpm::sim::{run, NoProgress, RunOptions};
use mmpm::Model;
use std::path::PathBuf;

/// Particle-steps per scene in a default run (~4 s of the 2-core machine at
/// ~1.1e6 particle-steps/s with 2 threads). Scenes above it compare a prefix.
const BUDGET: u64 = 4_000_000;

/// The thread-count spread of each scene: the largest difference, relative to
/// its column's scale (see [`scales`]), between full runs with 1 or 4 threads
/// and the stored 2-thread histories (measured with `cargo test --release
/// --test regression -- --ignored thread_spread --nocapture` on the 2-core
/// machine; the comment names the column where it was largest). Other thread
/// counts sum the particles' grid contributions in another order, which
/// changes f32 results by round-off (~1e-7 per sum) that the dynamics carry and
/// amplify: little in elastic bodies, much more where a node's contact
/// decision can flip (stick/slip on a rigid floor: slide_flat, slide_ramp).
const SPREAD: [(&str, f64); 16] = [
    ("bar_vibration", 2.0e-7),       // omega
    ("block_on_ramp", 9.9e-3),       // contact_nodes (the gap check takes a node in or out; omega 1.1e-3, vy 1.6e-4)
    ("disks_contact", 2.6e-5),       // penetration
    ("disks_single_field", 2.7e-6),  // omega
    ("ecap", 8.6e-1), // penetration (the billet's flow at the die's corners amplifies round-off to order one in penetration, vx and omega; strain energy 3.2e-2, plastic work 9.6e-4): a weak check here, tests/verification/plastic.rs checks the physics
    ("grains", 1.05), // penetration (granular flow: order one in velocities and ω too over the full run); the default test compares a prefix, PREFIX_SPREAD
    ("granular", 3.8e-1), // penetration (granular flow again; fy 9.1e-2, omega 1.5e-1); the default test compares a prefix, PREFIX_SPREAD
    ("identity_single", 4.2e-8), // omega
    ("identity_stick", 4.9e-8), // omega
    ("interface_shear", 3.5e-6), // omega
    ("interface_tension", 5.7e-6), // px
    ("interface_vibration", 8.5e-7), // interface_energy
    ("punch", 3.5e-5), // px
    ("roll_flat", 5.6e-6), // fx
    ("slide_flat", 1.5e-3), // fy (the reaction force; contact_nodes 6.5e-4)
    ("slide_ramp", 9.0e-4), // contact_nodes
];

/// The tolerance of a scene: 5× its measured spread, at least 1e-6 (5× the
/// ~2e-7 the smoothest scenes show). The stored files come from 2 threads, and
/// this machine's default is 2 (results are then bit-identical); the margin
/// covers other thread counts. It stays below what a physics change does: a
/// wrong sign, a dropped factor or a changed default moves a history by 1e-3
/// to 1 of its scale; only the stick–slip scenes (5e-3, 1e-2) and block_on_ramp
/// (5e-2, its particle gap check) are as loose as the low end of that, and
/// the other ten catch it by 5× or more.
fn tolerance(scene: &str) -> f64 {
    let spread = SPREAD
        .iter()
        .find(|(s, _)| *s == scene)
        .unwrap_or_else(|| panic!("{scene} has no measured spread"))
        .1;
    (5.0 * spread).max(1e-6)
}

/// Scenes whose full-length spread is of order one (granular flow carries
/// round-off into every contact between grains), with the spread over the
/// prefix the default test compares (`BUDGET`), measured the same way: there
/// the check still has teeth.
const PREFIX_SPREAD: [(&str, f64); 2] = [
    ("grains", 4.2e-4),   // low_mass_nodes, over steps 0..=812 of 8122 (omega 1.1e-7 with 1 thread)
    ("granular", 3.2e-5), // low_mass_nodes, over steps 0..=104 of 2076 (omega 5.5e-11 with 4 threads)
];

/// The tolerance for a comparison over steps 0..=`steps`.
fn tolerance_for(model: &Model, scene: &str, steps: u64) -> f64 {
    match PREFIX_SPREAD.iter().find(|(s, _)| *s == scene) {
        Some((_, spread)) if steps < model.n_steps => (5.0 * spread).max(1e-6),
        _ => tolerance(scene),
    }
}

fn stored_path(scene: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/regression")
        .join(format!("{scene}.csv"))
}

fn env_set(name: &str) -> bool {
    std::env::var_os(name).is_some_and(|v| !v.is_empty() && v != "0")
}

/// The last output step of the full run within `budget` particle-steps (the
/// end step when the whole run fits, and at least the first output after 0).
fn prefix_steps(model: &Model, budget: u64) -> u64 {
    let fit = budget / (model.particles.len() as u64).max(1);
    if fit >= model.n_steps {
        return model.n_steps;
    }
    (1..=fit.max(1)).rev().find(|&s| model.is_output_step(s, model.n_steps)).unwrap_or_else(|| {
        (1..=model.n_steps)
            .find(|&s| model.is_output_step(s, model.n_steps))
            .expect("the last step is an output")
    })
}

/// The history.csv of a CPU run of `scene` (in the current rayon pool) for
/// `steps` steps, and the model.
fn history_csv(model: &Model, steps: u64) -> String {
    let mut solver = mmpm::cpu::CpuSolver::new(model);
    let opts = RunOptions {
        out_dir: None,
        snapshots: false,
        vtk: false,
        max_steps: Some(steps),
    };
    let out = run(model, &mut solver, &opts, &NoProgress).expect("no outputs written");
    if let Some(f) = &out.failure {
        panic!("{}: run failed: {f}", model.scene.file);
    }
    history::to_csv(model, &out.history)
}

struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

fn table(text: &str) -> Table {
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default().split(',').map(str::to_string).collect();
    let rows = lines.filter(|l| !l.is_empty()).map(|l| l.split(',').map(str::to_string).collect()).collect();
    Table { header, rows }
}

/// Columns that share a scale: a velocity component that stays near zero is
/// judged against the body's speed, not its own noise.
fn group(column: &str) -> &str {
    match column {
        "x" | "y" => "position",
        "vx" | "vy" => "velocity",
        "px" | "py" => "momentum",
        "fx" | "fy" => "force",
        "kinetic_energy" | "strain_energy" | "gravity_energy" | "friction_work" | "interface_energy" => "energy",
        "contact_nodes" | "no_normal_nodes" | "low_mass_nodes" | "interface_fallback_nodes" => "nodes",
        other => other,
    }
}

/// Scale of each column: the largest magnitude in its group over the stored
/// rows (1e-30 for an all-zero group, so any change there is reported). The
/// angular velocity of a body that does not turn is round-off (1e-8 rad/s), so
/// its scale is at least the velocity scale over `length` (the grid's size).
fn scales(t: &Table, length: f64) -> Vec<f64> {
    let mut by_group: Vec<(String, f64)> = Vec::new();
    for (c, name) in t.header.iter().enumerate() {
        let m = t.rows.iter().filter_map(|r| r.get(c)?.parse::<f64>().ok()).fold(0.0f64, |a, v| a.max(v.abs()));
        match by_group.iter_mut().find(|(g, _)| g == group(name)) {
            Some((_, s)) => *s = s.max(m),
            None => by_group.push((group(name).to_string(), m)),
        }
    }
    let of = |g: &str| by_group.iter().find(|(n, _)| n == g).map_or(0.0, |(_, s)| *s);
    t.header
        .iter()
        .map(|name| {
            let s = of(group(name));
            let s = if name == "omega" { s.max(of("velocity") / length) } else { s };
            s.max(1e-30)
        })
        .collect()
}

/// Where a column differs most: (relative difference, CSV line, stored, new).
type Worst = (f64, usize, String, String);

/// The comparison of the first `rows` rows of two histories.
struct Spread {
    /// The largest difference of each column, relative to its scale.
    columns: Vec<(String, Worst)>,
    /// (CSV line, column, stored, new, relative) of the first difference above the tolerance.
    first_above: Option<(usize, String, String, String, f64)>,
}

impl Spread {
    fn worst(&self) -> (&str, &Worst) {
        let (name, w) = self
            .columns
            .iter()
            .fold(None::<&(String, Worst)>, |a, c| match a {
                Some(a) if a.1 .0 >= c.1 .0 => Some(a),
                _ => Some(c),
            })
            .expect("at least one column");
        (name, w)
    }
}

/// Compare column by column; `Err` for a structural mismatch (other columns, too few rows).
fn compare(stored: &Table, new: &Table, rows: usize, length: f64, rtol: f64) -> Result<Spread, String> {
    if stored.header != new.header {
        return Err(format!(
            "the columns differ:\n  stored {}\n  new    {}",
            stored.header.join(","),
            new.header.join(",")
        ));
    }
    if new.rows.len() < rows || stored.rows.len() < rows {
        return Err(format!("{} rows stored and {} produced, {rows} compared", stored.rows.len(), new.rows.len()));
    }
    let scale = scales(stored, length);
    let mut s = Spread {
        columns: stored.header.iter().map(|h| (h.clone(), (0.0, 0, String::new(), String::new()))).collect(),
        first_above: None,
    };
    for (i, (a, b)) in stored.rows.iter().zip(&new.rows).take(rows).enumerate() {
        for (c, name) in stored.header.iter().enumerate() {
            let (x, y) = (&a[c], &b[c]);
            let rel = match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(p), Ok(q)) => (p - q).abs() / scale[c],
                // Material names: any difference is a mismatch.
                _ if x == y => 0.0,
                _ => f64::INFINITY,
            };
            // CSV line i + 2: line 1 is the header.
            if rel > s.columns[c].1 .0 {
                s.columns[c].1 = (rel, i + 2, x.clone(), y.clone());
            }
            if rel > rtol && s.first_above.is_none() {
                s.first_above = Some((i + 2, name.clone(), x.clone(), y.clone(), rel));
            }
        }
    }
    Ok(s)
}

/// The grid's larger extent: the length scale of the angular velocity.
fn length(model: &Model) -> f64 {
    let g = &model.scene.grid;
    (g.cell[0] * g.cells[0] as f64).max(g.cell[1] * g.cells[1] as f64)
}

/// Rows of `text` up to and including `step`.
fn rows_through(t: &Table, step: u64) -> usize {
    t.rows.iter().take_while(|r| r[0].parse::<u64>().is_ok_and(|s| s <= step)).count()
}

fn regress(scene: &str) {
    let model = common::model(&common::load(&format!("{scene}.toml")));
    let path = stored_path(scene);
    if env_set("MMPM_BLESS") {
        let csv = history_csv(&model, model.n_steps);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &csv).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        eprintln!(
            "blessed {} ({} rows, {} threads)",
            path.display(),
            csv.lines().count() - 1,
            rayon::current_num_threads()
        );
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}\n  fix: regenerate the stored histories with MMPM_BLESS=1 (tests/data/regression/README.md)",
            path.display()
        )
    });
    let stored = table(&text);
    let steps = if env_set("MMPM_REGRESSION_FULL") {
        model.n_steps
    } else {
        prefix_steps(&model, BUDGET)
    };
    let new = table(&history_csv(&model, steps));
    let rows = rows_through(&stored, steps);
    if steps < model.n_steps {
        eprintln!(
            "{scene}: compared a prefix, steps 0..={steps} of {} ({rows} of {} rows; MMPM_REGRESSION_FULL=1 for all)",
            model.n_steps,
            stored.rows.len()
        );
    } else {
        assert_eq!(new.rows.len(), stored.rows.len(), "{scene}: row count");
    }
    let rtol = tolerance_for(&model, scene, steps);
    let s = compare(&stored, &new, rows, length(&model), rtol).unwrap_or_else(|e| panic!("{scene}: {e}"));
    if let Some((line, col, a, b, rel)) = &s.first_above {
        let (wc, (w, wl, wa, wb)) = s.worst();
        panic!(
            "{scene}: history differs from {} first at CSV line {line}, column {col}: stored {a}, now {b} \
             ({rel:.2e} of the column's scale, tolerance {rtol:.0e}); largest: {w:.2e} at line {wl}, {wc}: {wa} vs {wb}\n  \
             if the change is intended, regenerate with MMPM_BLESS=1 (tests/data/regression/README.md)",
            path.display()
        );
    }
}

macro_rules! regression_tests {
    ($($name:ident),*) => {
        $(
            #[test]
            fn $name() {
                regress(stringify!($name));
            }
        )*
    };
}

regression_tests!(
    bar_vibration,
    block_on_ramp,
    disks_contact,
    disks_single_field,
    ecap,
    grains,
    granular,
    identity_single,
    identity_stick,
    interface_shear,
    interface_tension,
    interface_vibration,
    punch,
    roll_flat,
    slide_flat,
    slide_ramp
);

#[test]
fn every_bundled_scene_is_covered() {
    let mut bundled: Vec<String> = std::fs::read_dir(common::scene_path(""))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.strip_suffix(".toml").map(str::to_string))
        .collect();
    bundled.sort();
    let known: Vec<&str> = SPREAD.iter().map(|(s, _)| *s).collect();
    assert_eq!(
        bundled, known,
        "add the new scene to SPREAD (measured with thread_spread), regression_tests! and tests/data/regression/ (MMPM_BLESS=1)"
    );
}

#[test]
fn a_changed_history_is_reported_with_both_values() {
    // The comparison itself: a change of 1e-4 of the velocity scale in one cell is
    // found, at its line and column; the same table against itself is clean.
    let text = std::fs::read_to_string(stored_path("disks_contact")).expect("stored history");
    let stored = table(&text);
    let mut bad = table(&text);
    let col = stored.header.iter().position(|h| h == "vy").unwrap();
    let v: f64 = bad.rows[40][col].parse().unwrap();
    let scale = scales(&stored, 1.0)[col];
    bad.rows[40][col] = format!("{:.9e}", v + 1e-4 * scale);
    let s = compare(&stored, &bad, stored.rows.len(), 1.0, 1e-5).unwrap();
    let (line, name, _, _, rel) = s.first_above.expect("the change is found");
    assert_eq!((line, name.as_str()), (42, "vy"));
    assert!((rel - 1e-4).abs() < 1e-6, "{rel}");
    let same = compare(&stored, &stored, stored.rows.len(), 1.0, 1e-5).unwrap();
    assert_eq!(same.worst().1 .0, 0.0);
}

/// The study behind [`SPREAD`]: every scene, full length, with 1 and 4 threads
/// against the stored 2-thread histories; prints the largest difference per
/// scene. Slow (~5 min on 2 cores): run on demand with `-- --ignored`.
#[test]
#[ignore]
fn thread_spread() {
    let mut over = Vec::new();
    // MMPM_SPREAD_ONLY=scene measures one scene (a new one) instead of all.
    let only = std::env::var("MMPM_SPREAD_ONLY").ok();
    for (scene, _) in SPREAD.iter().filter(|(s, _)| only.as_deref().is_none_or(|o| o == *s)) {
        let model = common::model(&common::load(&format!("{scene}.toml")));
        let stored = table(&std::fs::read_to_string(stored_path(scene)).expect("stored history"));
        for n in [1, 4] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
            let new = table(&pool.install(|| history_csv(&model, model.n_steps)));
            let s = compare(&stored, &new, stored.rows.len(), length(&model), f64::INFINITY).unwrap_or_else(|e| panic!("{scene}: {e}"));
            let (wc, w) = s.worst();
            let cols: Vec<String> = s.columns.iter().filter(|c| c.1 .0 > 0.0).map(|(c, w)| format!("{c} {:.1e}", w.0)).collect();
            eprintln!(
                "{scene}: {n} threads vs stored 2: worst {:.3e} in {wc} at line {} ({} vs {}); {}",
                w.0,
                w.1,
                w.2,
                w.3,
                cols.join(", ")
            );
            if w.0 > tolerance(scene) {
                over.push(format!("{scene} ({n} threads): {:.2e} > {:.0e}", w.0, tolerance(scene)));
            }
            if PREFIX_SPREAD.iter().any(|(s, _)| s == scene) {
                let steps = prefix_steps(&model, BUDGET);
                let p = compare(&stored, &new, rows_through(&stored, steps), length(&model), f64::INFINITY).unwrap_or_else(|e| panic!("{scene}: {e}"));
                let (pc, pw) = p.worst();
                eprintln!("{scene}: {n} threads, prefix to step {steps}: worst {:.3e} in {pc} at line {}", pw.0, pw.1);
                if pw.0 > tolerance_for(&model, scene, steps) {
                    over.push(format!(
                        "{scene} ({n} threads, prefix): {:.2e} > {:.0e}",
                        pw.0,
                        tolerance_for(&model, scene, steps)
                    ));
                }
            }
        }
    }
    assert!(over.is_empty(), "spread above the tolerance (update SPREAD):\n  {}", over.join("\n  "));
}
