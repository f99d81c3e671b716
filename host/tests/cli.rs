//! The `genu` binary as a user runs it: exit codes, the stable JSON keys, and errors that name the file.
#![cfg(test)]

mod common;
use common::{fails, genu, json, ok};

#[test]
fn inspect_json_has_the_stable_keys_for_the_jw_trial() {
    let path = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let json = json(genu().args(["inspect", "--json"]).arg(&path));
    for key in [
        "point_count",
        "point_rate_hz",
        "analog_rate_hz",
        "plate_count",
        "frame_count",
        "duration_s",
        "max_vertical_force_n",
    ] {
        assert!(
            json.get(key).is_some_and(|v| v.is_number()),
            "missing {key} in {json}"
        );
    }
    assert_eq!(json["point_count"], 56);
    assert_eq!(json["plate_count"], 3);
    let duration = json["duration_s"].as_f64().unwrap();
    assert!(
        (duration - 290.0 / 120.0).abs() < 1e-9,
        "duration {duration} s"
    );
}

#[test]
fn inspect_implant_csv_reports_peaks_in_n_and_bw() {
    let path = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3_knee_forces.csv");
    let out = ok(genu().arg("inspect").arg(&path).args(["--mass-kg", "66.7"]));
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in ["peak medial", "peak lateral", "peak total", " BW"] {
        assert!(text.contains(needle), "no '{needle}' in:\n{text}");
    }
    let out = genu()
        .args(["inspect", "--json"])
        .arg(&path)
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["peak_medial_n", "peak_lateral_n", "peak_total_n"] {
        assert!(json[key].is_number(), "missing {key}");
    }
}

#[test]
fn a_corrupt_file_fails_with_its_name_and_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.c3d");
    std::fs::write(&path, [0x02u8, 0x50, 0x00, 0x01, 0x02]).unwrap();
    let out = genu().arg("inspect").arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken.c3d") && err.starts_with("genu: error:"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_bad_mass_is_refused() {
    assert!(fails(genu().args(["inspect", "x.csv", "--mass-kg=-3"])).contains("--mass-kg"));
}
