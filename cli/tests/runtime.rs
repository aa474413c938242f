//! `mmpm run` as a long job (issue 11): history.csv written as the run goes,
//! SIGINT/SIGTERM, the output-folder policy, the writability probe before the
//! first step, `convert` that never replaces its input, and `--backend auto`.

#[path = "../../tests/common/skip.rs"]
#[allow(dead_code)]
mod skip;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

fn mmpm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mmpm"))
}

fn scene(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes")).join(name)
}

/// `identity_stick.toml` (two materials, 11 output times in 15 ms) run for
/// `end_time` instead, written to `dir`.
fn long_stick(dir: &Path, end_time: &str) -> PathBuf {
    let text = std::fs::read_to_string(scene("identity_stick.toml")).unwrap();
    assert!(text.contains("end_time = 0.015"));
    let path = dir.join("long_stick.toml");
    std::fs::write(&path, text.replace("end_time = 0.015", &format!("end_time = {end_time}"))).unwrap();
    path
}

/// `mmpm run SCENE` on the CPU path into `out`, without snapshots, in the background.
fn spawn_run(scene: &Path, out: &Path, stderr: Stdio) -> Child {
    mmpm()
        .arg("run")
        .arg(scene)
        .args(["--backend", "cpu", "--no-snapshots", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The child's exit status within `limit`, or kill it and fail.
fn wait_for(child: &mut Child, limit: Duration, what: &str) -> ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Once this run's summary.json says "running" (not an earlier run's), wait
/// until `dir/history.csv` has at least `n` whole data rows.
fn wait_for_rows(child: &mut Child, dir: &Path, n: usize) {
    let t0 = Instant::now();
    let mut running = false;
    loop {
        running = running
            || std::fs::read_to_string(dir.join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .is_some_and(|s| s["status"] == "running");
        let text = if running {
            std::fs::read_to_string(dir.join("history.csv")).unwrap_or_default()
        } else {
            String::new()
        };
        if text.lines().count() > n && text.ends_with('\n') {
            return;
        }
        if let Some(s) = child.try_wait().unwrap() {
            panic!("the run ended ({s}) before history.csv had {n} rows:\n{text}");
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "history.csv has no {n} rows after 120 s:\n{text}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// history.csv parsed and checked whole: a header, then for each output time one
/// row per material, in material order, every line complete; returns the steps.
fn check_history(text: &str, materials: &[&str]) -> Vec<u64> {
    assert!(text.ends_with('\n'), "a partial last line: {:?}", text.lines().last());
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let ncol = header.split(',').count();
    assert!(header.starts_with("step,time,material,"), "{header}");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(
        !rows.is_empty() && rows.len().is_multiple_of(materials.len()),
        "{} rows for {} materials",
        rows.len(),
        materials.len()
    );
    let mut steps = Vec::new();
    let mut last_time = vec![f64::NEG_INFINITY; materials.len()];
    for (k, group) in rows.chunks(materials.len()).enumerate() {
        for (m, row) in group.iter().enumerate() {
            assert_eq!(row.len(), ncol, "output time {k}: {row:?}");
            assert_eq!(row[0], group[0][0], "output time {k}: rows of different steps");
            assert_eq!(row[2], materials[m], "output time {k}");
            for v in row.iter().enumerate().filter(|(i, _)| *i != 2) {
                assert!(v.1.parse::<f64>().is_ok_and(f64::is_finite), "output time {k}: column {} = {:?}", v.0, v.1);
            }
            let t: f64 = row[1].parse().unwrap();
            assert!(t > last_time[m], "material {m}: time {t} after {}", last_time[m]);
            last_time[m] = t;
        }
        steps.push(group[0][0].parse().unwrap());
    }
    steps
}

/// A long run into a folder that holds a finished run, stopped by `signal`
/// once history.csv has two output times: the finished run's outputs are gone,
/// summary.json said "running" meanwhile and "interrupted" after, history.csv
/// holds every output time to the stop, and the exit status is 128 + signal.
#[cfg(unix)]
fn interrupted_by(signal: libc::c_int) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // A finished run first: 11 snapshots and an "ok" summary.
    let o = mmpm()
        .arg("run")
        .arg(scene("identity_stick.toml"))
        .args(["--backend", "cpu", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&out)["status"], "ok");
    assert!(out.join("snap_00010.png").exists());
    // 1.5e5 output times: it is mid-run for minutes unless stopped.
    let long = long_stick(dir.path(), "225.0");
    let mut child = spawn_run(&long, &out, Stdio::piped());
    wait_for_rows(&mut child, &out, 2 * 2);
    assert_eq!(summary(&out)["status"], "running", "summary.json while running");
    assert!(
        !out.join("snap_00000.png").exists(),
        "the finished run's snapshots are still there: {:?}",
        files(&out)
    );
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, signal) }, 0);
    let status = wait_for(&mut child, Duration::from_secs(60), "after the signal");
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(128 + signal), "{status}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let name = if signal == libc::SIGINT { "SIGINT" } else { "SIGTERM" };
    assert!(
        err.contains(&format!("mmpm: {name}: stopped after step")) && err.contains("interrupted"),
        "{err}"
    );
    assert!(err.contains("removed") && err.contains("output files of an earlier run"), "{err}");
    let steps = check_history(&std::fs::read_to_string(out.join("history.csv")).unwrap(), &["lower", "upper"]);
    assert!(steps.len() >= 2, "{steps:?}");
    let s = summary(&out);
    assert_eq!(s["status"], "interrupted", "{s}");
    let done = s["steps"].as_u64().unwrap();
    assert!(done >= *steps.last().unwrap(), "{done} steps, history to step {}", steps.last().unwrap());
    assert!(done < 1_000_000, "{s}");
    assert_eq!(s["snapshots"], 0);
    assert!(files(&out).iter().all(|f| f == "history.csv" || f == "summary.json"), "{:?}", files(&out));
}

#[cfg(unix)]
#[test]
fn sigint_stops_at_a_step_boundary_and_keeps_history() {
    interrupted_by(libc::SIGINT);
}

#[cfg(unix)]
#[test]
fn sigterm_stops_at_a_step_boundary_and_keeps_history() {
    interrupted_by(libc::SIGTERM);
}

/// A second signal exits at once (143 for the SIGTERM after a SIGINT), without
/// waiting for the step boundary: summary.json still says "running".
#[cfg(unix)]
#[test]
fn a_second_signal_exits_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let long = long_stick(dir.path(), "225.0");
    // Two signals sent back to back can still land after the first one's
    // orderly stop has finished; a few tries make that vanishingly unlikely.
    for attempt in 0..4 {
        let out = dir.path().join(format!("out{attempt}"));
        let mut child = spawn_run(&long, &out, Stdio::null());
        wait_for_rows(&mut child, &out, 2);
        let pid = child.id() as libc::pid_t;
        // SAFETY: kill(2) on our own child's pid.
        unsafe {
            libc::kill(pid, libc::SIGINT);
            libc::kill(pid, libc::SIGTERM);
        }
        let status = wait_for(&mut child, Duration::from_secs(60), "after two signals");
        // The two may be handled in either order (by any of the run's threads), so
        // the code is 128 + either signal; the summary tells which path ended it:
        // "running" if the second signal cut the orderly stop short.
        assert!(matches!(status.code(), Some(130) | Some(143)), "{status}");
        match summary(&out)["status"].as_str() {
            Some("running") => return,
            Some("interrupted") => continue,
            other => panic!("summary status {other:?} after two signals"),
        }
    }
    panic!("the second signal never cut the orderly stop short");
}

/// A second run into a folder removes what the first wrote (snapshots, VTK
/// files, .pvd, the animation) and nothing else.
#[test]
fn a_second_run_into_the_same_folder_leaves_none_of_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = mmpm()
        .arg("run")
        .arg(scene("identity_stick.toml"))
        .args(["--backend", "cpu", "--vtk", "--gif", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_dir(out.join("vtk")).unwrap().count(), 22);
    // The user's own files, beside and among the outputs.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("snap_final.png"), "mine").unwrap();
    std::fs::write(out.join("vtk").join("mesh.vtp"), "mine").unwrap();
    // Half as long: 6 output times, no VTK, no GIF.
    let short = long_stick(dir.path(), "0.0075");
    let o = mmpm().arg("run").arg(&short).args(["--backend", "cpu", "--out"]).arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("removed 38 output files of an earlier run"), "{err}");
    let snaps: Vec<String> = files(&out).into_iter().filter(|f| f.starts_with("snap_0")).collect();
    assert_eq!(snaps.len(), 6, "{snaps:?}");
    assert_eq!(summary(&out)["snapshots"], 6);
    for gone in ["particles.pvd", "contact_nodes.pvd", "animation.gif"] {
        assert!(!out.join(gone).exists(), "{gone} of the first run is still there");
    }
    assert_eq!(files(&out.join("vtk")), ["mesh.vtp"]);
    for kept in ["notes.txt", "snap_final.png"] {
        assert_eq!(std::fs::read_to_string(out.join(kept)).unwrap(), "mine");
    }
    assert_eq!(
        check_history(&std::fs::read_to_string(out.join("history.csv")).unwrap(), &["lower", "upper"]).len(),
        6
    );
    // `animate` now sees only the second run's frames.
    let o = mmpm().arg("animate").arg(&out).output().unwrap();
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("(6 frames"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// An output folder that cannot be written is found before the first step,
/// with --no-snapshots too: history.csv in the way as a folder, and a folder
/// under a regular file (root ignores permission bits, so neither uses them).
#[test]
fn an_unwritable_output_folder_is_found_before_the_first_step() {
    let dir = tempfile::tempdir().unwrap();
    // Minutes of steps: the error must come before them.
    let long = long_stick(dir.path(), "225.0");
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("history.csv")).unwrap();
    let mut child = spawn_run(&long, &out, Stdio::piped());
    let status = wait_for(&mut child, Duration::from_secs(60), "a run into an unwritable folder");
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(!status.success());
    assert!(
        err.contains(&out.display().to_string()) && err.contains("history.csv") && err.contains("no step was run"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");

    let file = dir.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let bad = file.join("out");
    let o = mmpm()
        .arg("run")
        .arg(scene("bar_vibration.toml"))
        .args(["--backend", "cpu", "--no-snapshots", "--out"])
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains(&bad.display().to_string()) && err.contains("cannot be written") && err.contains("fix:"),
        "{err}"
    );
}

/// `convert` never writes over its input, nor over another file without --force.
#[test]
fn convert_refuses_its_input_and_existing_files() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("a.xml");
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/nairnmpm/slide_ramp_mu030.xml"));
    std::fs::copy(src, &xml).unwrap();
    let original = std::fs::read(&xml).unwrap();
    // The same file, also spelt another way.
    let other_spelling = dir.path().join(".").join("a.xml");
    for target in [&xml, &other_spelling] {
        for force in [false, true] {
            let mut c = mmpm();
            c.arg("convert").arg(&xml).arg("-o").arg(target);
            if force {
                c.arg("--force");
            }
            let o = c.output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(!o.status.success(), "{err}");
            assert!(err.contains("is the input") && err.contains("fix:"), "{err}");
            assert_eq!(std::fs::read(&xml).unwrap(), original, "the input was changed");
        }
    }
    let toml = dir.path().join("a.toml");
    std::fs::write(&toml, "mine").unwrap();
    let o = mmpm().arg("convert").arg(&xml).arg("-o").arg(&toml).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("already exists") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&toml).unwrap(), "mine");
    let o = mmpm().arg("convert").arg(&xml).arg("-o").arg(&toml).arg("--force").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&toml).unwrap().contains("[run]"));
    // A new file needs no --force.
    let fresh = dir.path().join("b.toml");
    let o = mmpm().arg("convert").arg(&xml).arg("-o").arg(&fresh).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Whether this machine has a hardware GPU adapter, and any adapter at all.
fn adapters() -> (bool, bool) {
    let list = mmpm::gpu::list_adapters();
    let usable: Vec<_> = list.iter().filter(|a| a.compute).collect();
    (usable.iter().any(|a| !a.device_type.contains("software")), !usable.is_empty())
}

/// `--backend auto` takes a hardware GPU, else the CPU path (never a software
/// adapter) and says why, on stderr and in summary.json; `--backend gpu` still
/// takes a software adapter; no probe prints the XDG_RUNTIME_DIR complaint.
#[test]
fn backend_auto_takes_a_hardware_gpu_or_the_cpu_path() {
    let (hardware, any) = adapters();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("auto");
    let o = mmpm()
        .env_remove("XDG_RUNTIME_DIR")
        .arg("run")
        .arg(scene("bar_vibration.toml"))
        .args(["--no-snapshots", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    let s = summary(&out);
    let choice = s["backend_choice"].as_str().unwrap_or_default().to_string();
    assert!(err.contains(&format!("mmpm: {choice}")), "{err}");
    if hardware {
        assert!(choice.starts_with("backend auto: took the hardware GPU"), "{choice}");
        assert!(!s["backend"].as_str().unwrap().starts_with("cpu"), "{s}");
    } else {
        assert!(choice.starts_with("backend auto: took the CPU path: no"), "{choice}");
        assert!(
            !any || choice.contains("no hardware GPU among the adapters found") && choice.contains("--backend gpu"),
            "{choice}"
        );
        assert!(s["backend"].as_str().unwrap().starts_with("cpu"), "{s}");
    }
    if !any {
        skip::skip("no GPU adapter: `--backend gpu` not tried");
        return;
    }
    let out = dir.path().join("gpu");
    let o = mmpm()
        .env_remove("XDG_RUNTIME_DIR")
        .arg("run")
        .arg(scene("bar_vibration.toml"))
        .args(["--backend", "gpu", "--no-snapshots", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    let s = summary(&out);
    assert!(!s["backend"].as_str().unwrap().starts_with("cpu"), "{s}");
    assert!(s["backend_choice"].is_null(), "{s}");
    let o = mmpm().env_remove("XDG_RUNTIME_DIR").arg("adapters").output().unwrap();
    assert!(!String::from_utf8_lossy(&o.stderr).contains("XDG_RUNTIME_DIR"));
}

/// `check` estimates the run's wall time (from a few steps timed on the CPU path).
#[test]
fn check_estimates_the_wall_time() {
    let o = mmpm().arg("check").arg(scene("bar_vibration.toml")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with("wall time  about "))
        .unwrap_or_else(|| panic!("no wall time in:\n{s}"));
    assert!(line.contains(" s on the CPU path here") && line.contains("particle-steps/s over"), "{line}");
}
