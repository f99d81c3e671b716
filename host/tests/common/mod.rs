//! What the CLI tests share: the `genu` binary as a user runs it, and runs that must succeed
//! (their stderr shown if not) or fail cleanly.
// Each test crate uses its own subset.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// The `genu` binary of this build, pointed at the data directory this test process found
/// (`GENU_DATA`, else the nearest `shared/data` up from the crate), so that a run from another
/// working directory (a temporary one) reads the same data.
pub fn genu() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_genu"));
    cmd.env(
        genu_host::io::data::DATA_ENV,
        genu_host::io::data::data_dir(),
    );
    cmd
}

/// Runs `cmd`, which must succeed; its output.
pub fn ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("genu runs");
    succeeded(&out);
    out
}

/// Asserts that a run succeeded, showing its exit code, stdout and stderr if not.
pub fn succeeded(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs `cmd`, which must succeed, and parses its stdout as JSON.
pub fn json(cmd: &mut Command) -> serde_json::Value {
    let out = ok(cmd);
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Runs `cmd`, which must fail with an error, not a panic; its stderr.
pub fn fails(cmd: &mut Command) -> String {
    let out = cmd.output().expect("genu runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{cmd:?} succeeded; stderr: {err}");
    assert!(!err.contains("panicked"), "{cmd:?} panicked: {err}");
    err
}

/// Runs `genu contact --femur F --tibia T --poses P --out O EXTRA…` (it may fail).
pub fn contact(femur: &Path, tibia: &Path, poses: &Path, out: &Path, extra: &[&str]) -> Output {
    genu()
        .arg("contact")
        .arg("--femur")
        .arg(femur)
        .arg("--tibia")
        .arg(tibia)
        .arg("--poses")
        .arg(poses)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("genu runs")
}
