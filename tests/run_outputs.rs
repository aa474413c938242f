//! The run driver's output folder (issue 11): history.csv written as the run
//! goes and equal to the rows in memory, summary.json "running" before the
//! first step, a stop flag that ends the run at a step boundary, and an
//! earlier run's outputs removed (only those).

mod common;

use mmpm::cpu::CpuSolver;
use mmpm::output::history;
use mmpm::sim::{self, Progress, RunControl, RunOptions};
use std::cell::RefCell;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn opts(dir: &Path) -> RunOptions<'_> {
    RunOptions {
        out_dir: Some(dir),
        snapshots: false,
        vtk: false,
        max_steps: None,
    }
}

/// What the folder holds when the run starts, and a stop flag set after `stop_after` steps.
struct Watch<'a> {
    dir: &'a Path,
    at_start: RefCell<Option<(serde_json::Value, String)>>,
    stop: &'a AtomicBool,
    stop_after: u64,
}

impl Progress for Watch<'_> {
    fn start(&self, _total: u64) {
        *self.at_start.borrow_mut() = Some((summary(self.dir), std::fs::read_to_string(self.dir.join("history.csv")).unwrap()));
    }
    fn advance(&self, done: u64) {
        if done >= self.stop_after {
            self.stop.store(true, Ordering::Relaxed);
        }
    }
}

#[test]
fn history_on_disk_is_the_rows_in_memory_and_summary_says_running_first() {
    let model = common::model(&common::load("identity_stick.toml"));
    let dir = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let watch = Watch {
        dir: dir.path(),
        at_start: RefCell::new(None),
        stop: &stop,
        stop_after: u64::MAX,
    };
    let mut solver = CpuSolver::new(&model);
    let control = RunControl {
        stop: Some(&stop),
        backend_note: Some("backend auto: a note"),
    };
    let out = sim::run_with(&model, &mut solver, &opts(dir.path()), &control, &watch).unwrap();
    let (s0, h0) = watch.at_start.take().unwrap();
    assert_eq!(s0["status"], "running", "{s0}");
    assert_eq!(s0["steps"], 0);
    assert_eq!(h0, format!("{}\n", history::HEADER));
    // Written row by row, the file is what the rows in memory give in one go.
    assert_eq!(
        std::fs::read_to_string(dir.path().join("history.csv")).unwrap(),
        history::to_csv(&model, &out.history)
    );
    assert_eq!(out.history.len(), 11 * 2);
    let s = summary(dir.path());
    assert_eq!(s["status"], "ok");
    assert_eq!(s["backend_choice"], "backend auto: a note");
    assert!(!out.interrupted && out.cleared == 0);
}

#[test]
fn a_stop_flag_ends_the_run_at_a_step_boundary() {
    let model = common::model(&common::load("identity_stick.toml"));
    assert!(model.n_steps > 20);
    let dir = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let watch = Watch {
        dir: dir.path(),
        at_start: RefCell::new(None),
        stop: &stop,
        stop_after: 10,
    };
    let mut solver = CpuSolver::new(&model);
    let control = RunControl {
        stop: Some(&stop),
        backend_note: None,
    };
    let out = sim::run_with(&model, &mut solver, &opts(dir.path()), &control, &watch).unwrap();
    assert!(out.interrupted && out.failure.is_none());
    assert_eq!(out.steps, 10);
    assert_eq!(out.status(), "interrupted");
    let s = summary(dir.path());
    assert_eq!(s["status"], "interrupted");
    assert_eq!(s["steps"], 10);
    // Every output time to step 10, and only those.
    let expected: Vec<u64> = (0..=10).filter(|&k| model.is_output_step(k, model.n_steps)).collect();
    let steps: Vec<u64> = out.material_rows(0).iter().map(|r| r.step).collect();
    assert_eq!(steps, expected);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("history.csv")).unwrap(),
        history::to_csv(&model, &out.history)
    );
}

#[test]
fn a_run_removes_an_earlier_runs_outputs_and_nothing_else() {
    let model = common::model(&common::load("identity_stick.toml"));
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("vtk")).unwrap();
    let theirs = [
        "snap_00000.png",
        "snap_00099.png",
        "animation.gif",
        "particles.pvd",
        "contact_nodes.pvd",
        "summary.json",
        "history.csv",
    ];
    let mine = ["notes.txt", "snap_best.png", "history.csv.bak", "scene.toml"];
    for f in theirs.iter().chain(&mine) {
        std::fs::write(d.join(f), "old").unwrap();
    }
    for f in ["vtk/particles_00007.vtp", "vtk/contact_nodes_00007.vtp", "vtk/particles_00001.vtp.partial"] {
        std::fs::write(d.join(f), "old").unwrap();
    }
    let mut solver = CpuSolver::new(&model);
    let out = sim::run(&model, &mut solver, &opts(d), &sim::NoProgress).unwrap();
    assert_eq!(out.cleared, theirs.len() + 3);
    for f in mine {
        assert_eq!(std::fs::read_to_string(d.join(f)).unwrap(), "old", "{f}");
    }
    for f in ["snap_00000.png", "snap_00099.png", "animation.gif", "particles.pvd", "contact_nodes.pvd", "vtk"] {
        assert!(!d.join(f).exists(), "{f} is left from the earlier run");
    }
    assert_eq!(summary(d)["status"], "ok");
}

#[test]
fn an_output_folder_under_a_file_is_refused_before_the_first_step() {
    let model = common::model(&common::load("identity_stick.toml"));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let bad = file.join("out");
    let mut solver = CpuSolver::new(&model);
    let e = sim::run(&model, &mut solver, &opts(&bad), &sim::NoProgress).unwrap_err();
    assert!(matches!(e, sim::RunError::OutDir { .. }), "{e}");
    assert!(e.to_string().contains(&bad.display().to_string()), "{e}");
    assert_eq!(mmpm::Solver::steps_done(&solver), 0);
}
