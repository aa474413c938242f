//! The skip mechanism itself (tests/common/skip.rs): a test that cannot run
//! says so past the runner's capture and in a closing count, and under CI the
//! same test fails. Each case runs this binary's ignored `skipping_test` in a
//! child process.

mod common;

use std::process::Command;

/// Skips for a reason no machine has; only ever run by the tests below.
#[test]
#[ignore = "run by skips_are_counted_and_fail_under_ci in a child process"]
fn skipping_test() {
    common::skip::skip("a resource this test invents (for the skip self-test)");
}

fn child(ci: bool) -> (bool, String) {
    let mut cmd = Command::new(std::env::current_exe().expect("test binary"));
    cmd.args(["--ignored", "--exact", "skipping_test", "--test-threads", "1"]);
    cmd.env_remove("CI").env_remove("MMPM_NO_SKIP");
    if ci {
        cmd.env("CI", "true");
    }
    let o = cmd.output().expect("run the test binary");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr),
    )
}

#[test]
fn skips_are_counted_and_fail_under_ci() {
    let (ok, out) = child(false);
    assert!(ok, "a skip outside CI passes:\n{out}");
    assert!(
        out.contains("*** SKIPPED skipping_test: a resource this test invents"),
        "the skip is shown though the test passed:\n{out}"
    );
    assert!(out.contains("mmpm skips: 1 test(s) of skips skipped"), "closing count:\n{out}");
    let (ok, out) = child(true);
    assert!(!ok, "under CI a skip is a failure:\n{out}");
    assert!(out.contains("CI or MMPM_NO_SKIP is set"), "{out}");
}
