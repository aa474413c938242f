//! NairnMPM XML inputs through the `mmpm` binary: the three files of
//! tests/data/nairnmpm run unchanged through `mmpm run` on the CPU path, with the
//! block's acceleration within 3% of NairnMPM's own figures, and `mmpm convert`
//! gives the same model (the rest is in the root package's tests/nairnmpm.rs).

#[path = "../../tests/common/nairn.rs"]
mod nairn;

use mmpm::{Model, Scene};
use nairn::{check, edit, nairn, CASES};
use std::process::Command;

#[test]
fn nairnmpm_inputs_through_mmpm_run_on_the_cpu() {
    let dir = tempfile::tempdir().unwrap();
    for (name, nairn_a) in CASES {
        let out = dir.path().join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_mmpm"))
            .args(["run", "--backend", "cpu", "--no-snapshots", "--out"])
            .arg(&out)
            .arg(nairn(name))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{name}: {err}");
        // What the importer could not carry over is said, with the line.
        assert!(err.contains(&format!("{name}:27: <ArchiveRoot>")), "{err}");
        // No Normals is NairnMPM's logistic regression, which mmpm runs as is: nothing to say.
        assert!(!err.contains("Normals"), "{err}");
        let hist = std::fs::read_to_string(out.join("history.csv")).unwrap();
        let rows: Vec<(f64, f64)> = hist
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|c| c[2] == "Block")
            .map(|c| (c[1].parse().unwrap(), c[6].parse().unwrap()))
            .collect();
        // GlobalArchiveTime 1 ms over MaxTime 100 ms.
        assert_eq!(rows.len(), 101, "{name}");
        check(name, nairn_a, &rows, "cpu");
    }
}

#[test]
fn convert_writes_a_toml_scene_with_the_same_model() {
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("slide.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_mmpm"))
        .arg("convert")
        .arg(nairn("slide_ramp_mu070.xml"))
        .arg("-o")
        .arg(&toml)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&toml).unwrap();
    assert!(text.starts_with("# Converted by `mmpm convert`"), "{text}");
    assert!(text.contains("friction = 0.7"), "{text}");
    let from_xml = Model::build(&Scene::load(&nairn("slide_ramp_mu070.xml")).unwrap()).unwrap();
    let from_toml = Model::build(&Scene::load(&toml).unwrap()).unwrap();
    assert_eq!(from_xml.particles, from_toml.particles);
    assert_eq!((from_xml.dt, from_xml.n_steps), (from_toml.dt, from_toml.n_steps));
    assert_eq!(from_xml.laws, from_toml.laws);
    assert_eq!(from_xml.params, from_toml.params);
    // A bad input leaves no file behind.
    let bad = dir.path().join("bad.xml");
    std::fs::write(&bad, edit("slide_ramp_mu030.xml", "<nu>0.3</nu>", "<nu>0.5</nu>")).unwrap();
    let out = dir.path().join("bad.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_mmpm"))
        .arg("convert")
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(!out.exists() && !dir.path().join("bad.toml.partial").exists());
}
