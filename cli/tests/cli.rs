//! The `mmpm` binary end to end: outputs of `run`, `check`, and clean failures.

use std::path::Path;
use std::process::Command;

fn mmpm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mmpm"))
}

fn scene(name: &str) -> String {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes")).join(name).display().to_string()
}

#[test]
fn run_on_cpu_writes_history_summary_and_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bar");
    let o = mmpm()
        .args(["run", &scene("identity_stick.toml"), "--backend", "cpu", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let hist = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let header = hist.lines().next().unwrap();
    assert!(
        header.starts_with("step,time,material,mass,x,y,vx,vy,omega,kinetic_energy,strain_energy"),
        "{header}"
    );
    for col in ["px", "py", "fx", "fy"] {
        assert!(header.split(',').any(|c| c == col), "no column {col}");
    }
    // 11 output times (0, 1.5 ms, ..., 15 ms) × 2 materials.
    assert_eq!(hist.lines().count(), 1 + 11 * 2, "{hist}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "ok");
    assert!(summary["backend"].as_str().unwrap().starts_with("cpu"));
    for key in ["particles", "nodes", "fields", "steps", "dt", "wall_seconds", "particle_steps_per_second"] {
        assert!(summary[key].is_number(), "summary.json lacks {key}: {summary}");
    }
    assert_eq!(summary["fields"], 2);
    let snaps = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().starts_with("snap_"))
        .count();
    assert_eq!(snaps, 11);
    assert!(out.join("snap_00000.png").exists() && out.join("snap_00010.png").exists());
    assert!(!std::fs::read_dir(&out)
        .unwrap()
        .any(|e| e.unwrap().file_name().to_string_lossy().contains("partial")));
}

#[test]
fn check_prints_the_model() {
    let o = mmpm().args(["check", &scene("bar_vibration.toml")]).output().unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    for w in ["particles  640", "fields     1", "wave speed", "dt", "memory"] {
        assert!(s.contains(w), "'{w}' missing from:\n{s}");
    }
}

#[test]
fn bad_scene_fails_cleanly_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(scene("bar_vibration.toml")).unwrap().replace("nu = 0.3", "nu = 0.5");
    std::fs::write(&bad, text).unwrap();
    let out = dir.path().join("out");
    let o = mmpm().arg("run").arg(&bad).arg("--out").arg(&out).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml") && err.contains("material[0].nu") && err.contains("fix:"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "an output folder was left behind");
}

#[test]
fn missing_scene_file_is_a_clear_error() {
    let o = mmpm().args(["run", "no/such/scene.toml"]).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no/such/scene.toml") && err.contains("cannot read"), "{err}");
}

#[test]
fn gpu_backend_without_a_matching_adapter_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = mmpm()
        .args([
            "run",
            &scene("bar_vibration.toml"),
            "--backend",
            "gpu",
            "--adapter",
            "no-such-adapter-xyz",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no-such-adapter-xyz") && err.contains("adapter"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "an output folder was left behind");
}

#[test]
fn run_with_vtk_and_gif_then_animate_to_apng() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = mmpm()
        .args(["run", &scene("identity_stick.toml"), "--backend", "cpu", "--vtk", "--gif", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 11 output times: 11 snapshots, 11 .vtp files per series, 11 GIF frames.
    let gif = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(std::fs::File::open(out.join("animation.gif")).unwrap())).unwrap();
    assert_eq!(image::AnimationDecoder::into_frames(gif).count(), 11);
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 11, "{pvd}");
    assert!(pvd.contains("<!-- mmpm: material: 0 = "), "{pvd}");
    assert_eq!(std::fs::read_dir(out.join("vtk")).unwrap().count(), 22, "particles and contact nodes");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["vtk"], serde_json::json!(["particles.pvd", "contact_nodes.pvd"]));
    // `animate` on the same folder, as APNG at 5 fps.
    let apng = dir.path().join("run.png");
    let o = mmpm().arg("animate").arg(&out).arg("-o").arg(&apng).args(["--fps", "5"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&apng).unwrap()))
        .read_info()
        .unwrap();
    assert_eq!(dec.info().animation_control().map(|a| a.num_frames), Some(11));
    // A folder without snapshots, an unknown format and --gif with --no-snapshots are refused.
    let o = mmpm().arg("animate").arg(dir.path()).output().unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no snapshots"));
    let o = mmpm().arg("animate").arg(&out).args(["-o", "x.mp4"]).output().unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains(".gif"));
    let o = mmpm().args(["run", &scene("identity_stick.toml"), "--gif", "--no-snapshots"]).output().unwrap();
    assert!(!o.status.success());
}
