//! `genu bench-qp` as a user runs it: the exact JSON keys on a gait-like stream, and errors
//! that name the file.
#![cfg(test)]

mod common;
use common::genu;
use genu_core::reduced::stand_in;
use genu_host::device::stream::{self, StreamSample};

/// Two strides of the firmware loop's synthetic gait signal at 100 Hz (not recorded data).
fn synthetic_stream() -> Vec<StreamSample> {
    stream::synthetic_gait(220, 100, 700.0)
}

#[test]
fn bench_qp_json_has_exactly_the_stable_keys() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("stream.csv");
    let config = dir.path().join("device.toml");
    stream::write(&input, &synthetic_stream(), &["synthetic gait, cli test"]).unwrap();
    genu_host::device::config::write(
        &config,
        &stand_in::config(700.0),
        Some(&stand_in::GROUP_NAMES),
    )
    .unwrap();
    let out = genu()
        .args(["bench-qp", "--json", "--repetitions", "2", "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let keys = [
        "samples",
        "core_f32_median_us",
        "core_f32_max_us",
        "core_f64_median_us",
        "clarabel_median_us",
        "ratio_clarabel_over_core_f32",
        "max_contact_force_error_n",
        "max_iterations_warm",
        "max_iterations_cold",
    ];
    let object = json.as_object().unwrap();
    assert_eq!(object.len(), keys.len(), "{json}");
    for key in keys {
        assert!(
            object.get(key).is_some_and(|v| v.is_number()),
            "missing {key} in {json}"
        );
    }
    assert_eq!(json["samples"], 220);
    // The f32 tolerance at this stream's peak contact force (< 3 kN): 0.3 N.
    assert!(
        json["max_contact_force_error_n"].as_f64().unwrap() <= 0.3,
        "{json}"
    );
}

#[test]
fn bench_qp_names_the_bad_file() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("stream.csv");
    std::fs::write(&input, "time_s,flexion\n").unwrap();
    let config = dir.path().join("device.cfg");
    genu_host::device::config::write(&config, &stand_in::config(700.0), None).unwrap();
    let out = genu()
        .args(["bench-qp", "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("stream.csv: line 1: header must be"), "{err}");

    stream::write(&input, &synthetic_stream(), &[]).unwrap();
    std::fs::write(&config, b"GENU not a config").unwrap();
    let out = genu()
        .args(["bench-qp", "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("device.cfg: device config"), "{err}");
}
