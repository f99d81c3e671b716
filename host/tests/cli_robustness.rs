//! Issue 18 through the binary: nothing silently wrong, nothing lost, nothing hangs. Each test
//! is a defect found by trying genu with broken inputs; the exit codes are the README's table
//! (2 command line, 3 bad input, 4 output, 5 partial, 6 no result, 7 device/link).
#![cfg(test)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod common;
use common::genu;
use genu_core::reduced::stand_in;
use genu_host::device::stream;

const BODY_WEIGHT_N: f32 = 700.0;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

/// A synthetic stream of `n` samples at 500 Hz, with every `nan_every`-th sample's vertical
/// force NaN (0: none), and the stand-in configuration: their paths.
fn stream_inputs(dir: &Path, n: u32, nan_every: usize) -> (PathBuf, PathBuf) {
    let input = dir.join("gait.csv");
    let config = dir.join("device.bin");
    let mut rows = stream::synthetic_gait(n, 500, BODY_WEIGHT_N);
    if nan_every > 0 {
        for row in rows.iter_mut().step_by(nan_every) {
            row.sample.force_n[1] = f32::NAN;
        }
    }
    stream::write(&input, &rows, &["synthetic gait, test input"]).unwrap();
    genu_host::device::config::write(&config, &stand_in::config(BODY_WEIGHT_N), None).unwrap();
    (input, config)
}

fn code(out: &std::process::Output) -> Option<i32> {
    out.status.code()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Item 1: a device that never answers ends the run within the answer timeout (5 s), exit 7,
/// and the device's processes are killed: here the shell's child `sleep`, which holds the
/// pipe (on main the run never returned).
#[cfg(unix)]
#[test]
fn a_device_that_never_answers_ends_the_run_and_is_killed() {
    let dir = tempfile::tempdir().unwrap();
    let (input, config) = stream_inputs(dir.path(), 50, 0);
    let pid_file = dir.path().join("pid");
    let port = format!("stdio:sleep 1000 & echo $! > {}; wait", pid_file.display());
    let start = Instant::now();
    let mut child = genu()
        .args(["stream", "--port", &port, "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("genu stream still running after 30 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(7));
    let pid = std::fs::read_to_string(&pid_file).unwrap();
    let proc_dir = PathBuf::from(format!("/proc/{}", pid.trim()));
    let deadline = Instant::now() + Duration::from_secs(5);
    while proc_dir.exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        !proc_dir.exists(),
        "the device's sleep {pid} is still alive"
    );
}

/// Item 4: samples the device rejects are counted (`rejected`, per reason) and a run that
/// solves less than `--max-failed-percent` of them exits 5 (on main: exit 0, no count).
#[test]
fn a_stream_of_rejected_samples_is_counted_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let (input, config) = stream_inputs(dir.path(), 200, 1);
    let out = genu()
        .args(["stream", "--port", "pty", "--json", "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert_eq!(code(&out), Some(5), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["samples_sent"], 200);
    assert_eq!(json["rejected"], 200, "{json}");
    assert_eq!(json["rejected_reasons"]["non_finite_load"], 200, "{json}");
    assert_eq!(json["solved"], 0);
    assert!(stderr(&out).contains("200 rejected"), "{}", stderr(&out));

    // One NaN in 100 (1 %) is within the default share; every other sample solves.
    let (input, config) = stream_inputs(dir.path(), 200, 100);
    let out = genu()
        .args(["stream", "--port", "pty", "--json", "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["rejected"], 2);
    assert_eq!(json["solved"], 198);
}

/// Item 18: counted by sequence number, every sample sent is answered or dropped, every
/// answered one solved, rejected, unsolved or stale, and every estimate a first answer or a
/// duplicate, at 0, 1, 5, 20, 50 and 100 % corruption (on main the counts overlapped:
/// `estimates_received + dropped > samples_sent`).
#[test]
fn demo_link_counters_add_up_at_every_corruption_rate() {
    let dir = tempfile::tempdir().unwrap();
    for percent in [0.0, 1.0, 5.0, 20.0, 50.0, 100.0] {
        let out = genu()
            .args([
                "demo",
                "--json",
                "--corruption-percent",
                &percent.to_string(),
            ])
            .arg("--out")
            .arg(dir.path().join(format!("demo-{percent}")))
            .env("GENU_FIXTURES", fixtures())
            .output()
            .unwrap();
        assert_eq!(code(&out), Some(0), "{percent} %: {}", stderr(&out));
        let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let n = |k: &str| j[k].as_u64().unwrap_or_else(|| panic!("{k} in {j}"));
        assert_eq!(
            n("samples_sent"),
            n("answered") + n("dropped"),
            "{percent} %: {j}"
        );
        assert_eq!(
            n("answered"),
            n("solved") + n("rejected") + n("unsolved") + n("stale"),
            "{percent} %: {j}"
        );
        assert_eq!(
            n("estimates_received"),
            n("answered") + n("duplicates"),
            "{percent} %: {j}"
        );
        assert_eq!(n("samples_solved"), n("solved"), "{percent} %: {j}");
        assert!(n("late_answers") <= n("answered"));
        if percent == 0.0 {
            assert_eq!(n("solved"), n("samples_sent"), "{j}");
            assert_eq!(n("duplicates") + n("dropped") + n("late_answers"), 0, "{j}");
        } else {
            assert!(n("dropped") > 0, "{percent} %: {j}");
        }
    }
}

/// Item 17: `--corruption-percent` is checked against its own 0–100 range, in its own units
/// (on main: "got 10000000" against 0..=1).
#[test]
fn demo_refuses_a_corruption_percent_outside_0_to_100_in_percent() {
    let dir = tempfile::tempdir().unwrap();
    let out = genu()
        .args(["demo", "--corruption-percent", "1e9", "--out"])
        .arg(dir.path().join("demo"))
        .output()
        .unwrap();
    assert_eq!(code(&out), Some(2));
    let err = stderr(&out);
    assert!(err.contains("0–100") && err.contains("1000000000"), "{err}");
    assert!(!dir.path().join("demo").exists(), "nothing written");
}

/// Item 9: a body mass outside 10–300 kg is refused (exit 2) by every subcommand that takes one,
/// unless `--allow-implausible-mass` (on main: 0.5 kg gave pk1 3.4e8 BW).
#[test]
fn implausible_body_masses_are_refused_everywhere() {
    for args in [
        &["forces", "--mass-kg", "0.5"][..],
        &["forces", "--mass-kg", "1e-9"],
        &["forces", "--mass-kg", "1e9"],
        &["validate", "--mass-kg", "0.5"],
        &["reduce", "--mass-kg", "5000", "--out", "never.bin"],
        &["inspect", "--mass-kg", "0.5"],
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = genu().args(args).current_dir(dir.path()).output().unwrap();
        assert_eq!(code(&out), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains("plausible 10–300 kg"), "{args:?}");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{args:?} wrote"
        );
    }
}

/// Item 12: an output that is one of the inputs (by any spelling or link) is refused, exit 4,
/// and the input is unchanged (on main each overwrote its input).
#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let (input, config) = stream_inputs(dir.path(), 50, 0);
    let before = std::fs::read(&input).unwrap();
    let dotted = dir.path().join(".").join("gait.csv");
    let linked = dir.path().join("link.csv");
    std::fs::hard_link(&input, &linked).unwrap();
    for out in [&input, &dotted, &linked] {
        let run = genu()
            .args(["stream", "--port", "pty", "--input"])
            .arg(&input)
            .arg("--config")
            .arg(&config)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert_eq!(code(&run), Some(4), "{}: {}", out.display(), stderr(&run));
        assert!(
            stderr(&run).contains("refusing to overwrite"),
            "{}",
            stderr(&run)
        );
        assert_eq!(std::fs::read(&input).unwrap(), before);
    }
    for args in [
        vec!["fit".into(), input.clone(), "--out".into(), input.clone()],
        vec![
            "compare".into(),
            input.clone(),
            input.clone(),
            "--out".into(),
            input.clone(),
        ],
    ] {
        let run = genu().args(&args).output().unwrap();
        assert_eq!(code(&run), Some(4), "{args:?}: {}", stderr(&run));
        assert_eq!(std::fs::read(&input).unwrap(), before);
    }
}

/// Item 16: `--out` into a missing directory is created (one rule for all), before the
/// computation; on main `stream`, `fit`, `contact` and `reduce` failed at the end.
#[test]
fn an_out_file_in_a_missing_directory_is_created() {
    let dir = tempfile::tempdir().unwrap();
    let (input, config) = stream_inputs(dir.path(), 50, 0);
    let out = dir.path().join("new").join("deeper").join("estimates.csv");
    let run = genu()
        .args(["stream", "--port", "pty", "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(0), "{}", stderr(&run));
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .starts_with("time_s,seq,")
    );
    // Nothing else is left beside it (no temporary).
    assert_eq!(std::fs::read_dir(out.parent().unwrap()).unwrap().count(), 1);
}

/// Item 16: no message repeats itself (`X: X`) or shows Rust's Debug form.
#[test]
fn error_messages_say_each_thing_once_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.c3d");
    let out = genu().arg("inspect").arg(&missing).output().unwrap();
    assert_eq!(code(&out), Some(3));
    let err = stderr(&out);
    assert_eq!(err.matches("missing.c3d").count(), 1, "{err}");
    for debug in ["Some(", "Os {", "IoError(", "kind:"] {
        assert!(!err.contains(debug), "{err}");
    }
}

/// The DM implant data, or `None` (skipped loudly) without the data directory.
fn dm() -> Option<[PathBuf; 3]> {
    Some([
        genu_host::io::data::require("cli_robustness", "gc6-dm/Femoral_Component_contact.stl")?,
        genu_host::io::data::require("cli_robustness", "gc6-dm/Tibial_Insert_contact.stl")?,
        genu_host::io::data::require("cli_robustness", "gc6-dm/Fluoroscopic_Gait_Data.sto")?,
    ])
}

fn contact(dm: &[PathBuf; 3], poses: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    common::contact(&dm[0], &dm[1], poses, out, extra)
}

/// Item 11: when every frame fails, the existing `--out` stays as it was (exit 6); on main it
/// was replaced by a header-only CSV.
#[test]
fn contact_with_every_frame_failing_keeps_the_old_output() {
    let Some(dm) = dm() else { return };
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("apart.csv");
    let header = "label,m00,m01,m02,m03,m10,m11,m12,m13,m20,m21,m22,m23,m30,m31,m32,m33";
    // The femur a metre away from the tibia: no frame has a contact.
    let apart = "1,0,0,1,0,1,0,0,0,0,1,0,0,0,0,1";
    std::fs::write(&poses, format!("{header}\na,{apart}\nb,{apart}\n")).unwrap();
    let out = dir.path().join("contact.csv");
    std::fs::write(&out, "the previous result\n").unwrap();
    let run = contact(&dm, &poses, &out, &[]);
    assert_eq!(code(&run), Some(6), "{}", stderr(&run));
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "the previous result\n"
    );
    assert!(
        stderr(&run).contains("all 2 frames failed"),
        "{}",
        stderr(&run)
    );
}

/// Item 13: a bad `--plot` is found before anything is written (exit 2); on main the CSV was
/// written, then the plot failed.
#[test]
fn contact_checks_the_plot_before_writing_the_csv() {
    let Some(dm) = dm() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("contact.csv");
    let plot = dir.path().join("paths.jpg");
    let run = contact(&dm, &dm[2], &out, &["--plot", plot.to_str().unwrap()]);
    assert_eq!(code(&run), Some(2), "{}", stderr(&run));
    assert!(stderr(&run).contains(".png or .svg"), "{}", stderr(&run));
    assert!(!out.exists() && !plot.exists());
}

/// Item 13: an unwritable `--stream` fails `forces` before its other files are written
/// (exit 4); on main five files were written first.
#[test]
fn forces_checks_every_output_before_the_first_write() {
    if genu_host::io::data::require("cli_robustness", "gc4-jw/jw_ngait_og3.c3d").is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = genu()
        .args([
            "forces",
            "--stream",
            "/proc/genu-cannot-write-here.csv",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(4), "{}", stderr(&run));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// Item 13: `validate --knee lcp,pcp` without `--trajectory` fails before the lcp files are
/// written (exit 2).
#[test]
fn validate_checks_every_knee_before_the_first_model_runs() {
    if genu_host::io::data::require("cli_robustness", "gc4-jw/jw_ngait_og3.c3d").is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = genu()
        .args(["validate", "--knee", "lcp,pcp", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(2), "{}", stderr(&run));
    assert!(stderr(&run).contains("--trajectory"), "{}", stderr(&run));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// JW og3 and the gait2392 model, or `None` (skipped loudly) without the data directory.
fn jw() -> Option<(PathBuf, PathBuf, PathBuf)> {
    Some((
        genu_host::io::data::require("cli_robustness", "gc4-jw/jw_ngait_og3.c3d")?,
        genu_host::io::data::require("cli_robustness", "gc4-jw/jw_ngait_og3_knee_forces.csv")?,
        genu_host::io::data::require("cli_robustness", "gait2392/gait2392_thelen2003muscle.osim")?,
    ))
}

/// Item 5: a run that solves no frame says why and exits 6, writing nothing (on main: exit 0
/// and `pk1 NaN BW at null%`).
#[test]
fn forces_with_no_solved_frame_says_why_and_fails() {
    if jw().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = genu()
        .args([
            "forces",
            "--mass-kg",
            "1e9",
            "--allow-implausible-mass",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(6), "{}", stderr(&run));
    // Every one of the 87 stance frames is refused, each for a reason (with genu's solver
    // most are solved with forces far beyond any muscle and refused as implausible, the rest
    // infeasible; clarabel calls all of them infeasible): counted, none reported as solved.
    let err = stderr(&run);
    assert!(err.contains("no stance frame solved (87 frames: "), "{err}");
    let counts = err
        .split("no stance frame solved (87 frames: ")
        .nth(1)
        .and_then(|rest| rest.split(')').next())
        .unwrap_or_default();
    let total: u32 = counts
        .split(", ")
        .filter_map(|part| part.split(' ').next()?.parse::<u32>().ok())
        .sum();
    assert_eq!(total, 87, "{err}");
    assert!(!String::from_utf8_lossy(&run.stdout).contains("NaN"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// Item 5: `validate --knee spp-mechanism` solves part of the stance: it is scored on the
/// solved frames with their count, and the run exits 5 (on main: no metric, a header-only
/// CSV, exit 0).
#[test]
fn validate_scores_a_partial_run_on_its_solved_frames() {
    if jw().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = genu()
        .args(["validate", "--knee", "spp-mechanism", "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(5), "{}", stderr(&run));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let m = &json["spp-mechanism"];
    let solved = m["frames_solved"].as_u64().unwrap();
    assert!(solved > 2 && solved < 87, "{m}");
    assert_eq!(m["frames_scored"], solved);
    assert_eq!(m["scored_on"], "solved_frames");
    for c in ["medial", "lateral", "total"] {
        assert!(m[c]["rmse_n"].as_f64().is_some_and(f64::is_finite), "{m}");
        assert!(m[c]["pk1_error_n"].is_null(), "{m}");
    }
    let csv = std::fs::read_to_string(dir.path().join("jw_ngait_og3_validation.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
}

/// Item 7: without the four quadriceps the contact rows carry the knee extension; those
/// frames are refused as `implausible`, never `solved` at hundreds of body weights (on main:
/// 890 kN = 1360 BW marked solved).
#[test]
fn forces_without_the_quadriceps_are_flagged_not_solved() {
    let Some((_, _, osim)) = jw() else { return };
    let dir = tempfile::tempdir().unwrap();
    let mut text = std::fs::read_to_string(&osim).unwrap();
    for name in ["rect_fem_r", "vas_med_r", "vas_int_r", "vas_lat_r"] {
        let open = format!("<Thelen2003Muscle name=\"{name}\">");
        let start = text.find(&open).unwrap();
        let end = start + text[start..].find("</Thelen2003Muscle>").unwrap();
        text.replace_range(start..end + "</Thelen2003Muscle>".len(), "");
    }
    let cut = dir.path().join("no-quadriceps.osim");
    std::fs::write(&cut, text).unwrap();
    let out = dir.path().join("out");
    let run = genu()
        .args(["forces", "--json", "--osim"])
        .arg(&cut)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(matches!(code(&run), Some(5 | 6)), "{}", stderr(&run));
    let csv = std::fs::read_to_string(out.join("jw_ngait_og3_forces.csv")).unwrap_or_default();
    let mut implausible = 0;
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let status = cells[11];
        implausible += usize::from(status == "implausible");
        if status == "solved" {
            for bw in &cells[5..7] {
                let bw: f64 = bw.parse().unwrap();
                assert!(bw.abs() <= 10.0, "solved at {bw} BW: {line}");
            }
        }
    }
    assert!(implausible > 0 || code(&run) == Some(6), "{}", stderr(&run));
    assert!(
        stderr(&run).contains("physically impossible"),
        "{}",
        stderr(&run)
    );
}

/// Item 8: an all-zero goniometer is said to be absent and not compared (on main:
/// `peak_flexion_error_deg` 69.6 without a word).
#[test]
fn kinematics_says_when_the_goniometer_is_constant() {
    let Some((trial, implant, _)) = jw() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(&implant).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let gon = header.split(',').position(|c| c == "GON").unwrap();
    let mut zeroed = format!("{header}\n");
    for line in lines {
        let mut cells: Vec<&str> = line.split(',').collect();
        if cells.len() > gon {
            cells[gon] = "0.000000";
        }
        zeroed.push_str(&cells.join(","));
        zeroed.push('\n');
    }
    let copy = dir.path().join("no-goniometer.csv");
    std::fs::write(&copy, zeroed).unwrap();
    let run = genu()
        .args(["kinematics", "--json", "--implant-forces"])
        .arg(&copy)
        .arg(&trial)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(0), "{}", stderr(&run));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!(json.get("peak_flexion_error_deg").is_none(), "{json}");
    assert!(json.get("goniometer_r").is_none(), "{json}");
    assert!(
        stderr(&run).contains("goniometer (GON) is constant"),
        "{}",
        stderr(&run)
    );
}

/// Item 6: a 5 m glitch of one marker in one frame (after stance) is caught by the velocity
/// test, left out of that frame and counted (`marker_outliers`); every frame still solves
/// (on main: a `not_converged` frame at 1095 mm RMS counted as solved).
#[test]
fn a_marker_glitch_is_left_out_of_its_frame_and_counted() {
    let Some((trial, _, _)) = jw() else { return };
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(&trial).unwrap();
    let parsed = genu_host::io::c3d::parse_c3d(&trial, &bytes).unwrap();
    let points = usize::from(u16::from_le_bytes([bytes[2], bytes[3]]));
    let analog = usize::from(u16::from_le_bytes([bytes[4], bytes[5]]));
    let scale = f32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]);
    assert!(scale < 0.0, "float data");
    let data = 512 * (usize::from(u16::from_le_bytes([bytes[16], bytes[17]])) - 1);
    let marker = parsed
        .markers
        .labels
        .iter()
        .position(|l| l == "RShankLateral")
        .unwrap();
    let frame = 250;
    let at = data + frame * 4 * (4 * points + analog) + 16 * marker;
    let x = f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    bytes[at..at + 4].copy_from_slice(&(x + 5000.0).to_le_bytes());
    let glitched = dir.path().join("glitch.c3d");
    std::fs::write(&glitched, &bytes).unwrap();
    let run = genu()
        .args(["kinematics", "--json"])
        .arg(&glitched)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(0), "{}", stderr(&run));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(json["marker_outliers"], 1, "{json}");
    assert_eq!(json["frames_solved"], json["frames"], "{json}");
    assert!(stderr(&run).contains("RShankLateral"), "{}", stderr(&run));
}

/// Item 10: `validate --side left` against an implant CSV (which does not say which knee it
/// instruments; JW's is a right knee) is said, not accepted without a word.
#[test]
fn a_left_leg_against_an_implant_csv_is_warned_about() {
    let Some(_) = jw() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = genu()
        .args(["validate", "--knee", "lcp", "--side", "left", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        stderr(&run).contains("warning: --side left") && stderr(&run).contains("right knees"),
        "{}",
        stderr(&run)
    );
}

/// Item 12: `contact --poses p.csv --out p.csv` is refused (exit 4) and the poses file kept.
#[test]
fn contact_refuses_to_write_over_its_poses() {
    let (Some(femur), Some(tibia)) = (
        genu_host::io::data::require("cli_robustness", "gc6-dm/Femur.stl"),
        genu_host::io::data::require("cli_robustness", "gc6-dm/Tibia.stl"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("p.csv");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/squat-lenhart2015-poses.csv"),
        &poses,
    )
    .unwrap();
    let before = std::fs::read(&poses).unwrap();
    let run = common::contact(&femur, &tibia, &poses, &poses, &[]);
    assert_eq!(code(&run), Some(4), "{}", stderr(&run));
    assert_eq!(std::fs::read(&poses).unwrap(), before);
}

/// `genu … | head -c 10`: a stdout whose reader is gone before genu prints (a pipe with its
/// read end closed, so every write is EPIPE) is not a panic (on main: exit 101 and a
/// backtrace). The job runs to its end, its files written, and exits with the job's code.
#[test]
fn a_closed_stdout_ends_quietly_and_the_job_still_writes() {
    fn closed_stdout(cmd: &mut std::process::Command) -> std::process::Output {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        cmd.stdout(writer).output().unwrap()
    }
    let help = closed_stdout(genu().arg("--help"));
    assert_eq!(code(&help), Some(0), "{}", stderr(&help));
    assert_eq!(stderr(&help), "");
    let Some(c3d) = genu_host::io::data::require("cli_robustness", "gc4-jw/jw_ngait_og3.c3d")
    else {
        return;
    };
    for args in [&["inspect", "--json"][..], &["inspect"][..]] {
        let run = closed_stdout(genu().args(args).arg(&c3d));
        assert_eq!(code(&run), Some(0), "{args:?}: {}", stderr(&run));
        assert_eq!(stderr(&run), "", "{args:?}");
    }
    let dir = tempfile::tempdir().unwrap();
    let run = closed_stdout(genu().arg("forces").arg(&c3d).arg("--out").arg(dir.path()));
    assert_eq!(code(&run), Some(0), "{}", stderr(&run));
    assert!(!stderr(&run).contains("panicked"), "{}", stderr(&run));
    let forces = std::fs::read_to_string(dir.path().join("jw_ngait_og3_forces.csv")).unwrap();
    assert_eq!(
        forces.lines().count(),
        88,
        "87 stance frames and the header"
    );
}

/// A stdout that cannot be written for another reason (a full disk) fails a run that
/// otherwise succeeded: exit 4 and the reason, not a panic.
#[cfg(target_os = "linux")]
#[test]
fn a_stdout_that_cannot_be_written_is_exit_4() {
    let Some(c3d) = genu_host::io::data::require("cli_robustness", "gc4-jw/jw_ngait_og3.c3d")
    else {
        return;
    };
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let run = genu()
        .arg("inspect")
        .arg(&c3d)
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(code(&run), Some(4), "{}", stderr(&run));
    assert_eq!(
        stderr(&run),
        "genu: error: cannot write to standard output: No space left on device (os error 28)\n"
    );
}
