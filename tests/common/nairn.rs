//! The NairnMPM inputs and NairnMPM's own figures, for the tests of both
//! packages (tests/nairnmpm.rs here, cli/tests/nairnmpm.rs through `mmpm`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// One of the NairnMPM inputs in tests/data/nairnmpm, by an absolute path (from
/// the manifest), so a test binary may run from any directory.
pub fn nairn(name: &str) -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    // The root package is the repository; mmpm-cli is its cli/ folder.
    let repo = if manifest.ends_with("cli") {
        manifest.parent().expect("cli/ has a parent")
    } else {
        manifest
    };
    repo.join("tests/data/nairnmpm").join(name)
}

/// NairnMPM 19's accelerations (m/s², slope of the block's vx for t ≥ 15 ms,
/// tests/data/nairnmpm/README.md); μ = 0.7 sticks.
pub const CASES: [(&str, Option<f64>); 3] = [
    ("slide_ramp_mu000.xml", Some(4.8945)),
    ("slide_ramp_mu030.xml", Some(2.3662)),
    ("slide_ramp_mu070.xml", None),
];

/// Least-squares slope of vx over t ≥ 15 ms, and the largest |vx| there.
pub fn slope(rows: &[(f64, f64)]) -> (f64, f64) {
    let pts: Vec<_> = rows.iter().filter(|(t, _)| *t >= 0.015 - 1e-9).collect();
    let n = pts.len() as f64;
    let (mt, mv) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let a = pts.iter().map(|p| (p.0 - mt) * (p.1 - mv)).sum::<f64>() / pts.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    (a, pts.iter().map(|p| p.1.abs()).fold(0.0, f64::max))
}

pub fn check(name: &str, nairn_a: Option<f64>, rows: &[(f64, f64)], path: &str) {
    let (a, vmax) = slope(rows);
    match nairn_a {
        Some(na) => {
            let err = (a - na) / na;
            eprintln!("{name} ({path}): a = {a:.5} m/s², NairnMPM {na}, {:+.2}%", 100.0 * err);
            assert!(err.abs() < 0.03, "{name} on {path}: a = {a} vs NairnMPM {na} ({:+.2}%)", 100.0 * err);
        }
        None => {
            // NairnMPM: |v| < 0.003 mm/s. Free sliding would reach 4.9 m/s² × 85 ms.
            eprintln!("{name} ({path}): a = {a:.3e} m/s², |vx| ≤ {vmax:.3e} m/s for t ≥ 15 ms");
            assert!(vmax < 1e-5, "{name} on {path}: the block should stick, |vx| reaches {vmax} m/s");
        }
    }
}

pub fn edit(name: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(nairn(name)).unwrap();
    assert!(text.contains(from), "{name} has no '{from}'");
    text.replacen(from, to, 1)
}
