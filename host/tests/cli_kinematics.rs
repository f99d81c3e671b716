//! `genu kinematics`: the exact CSV header and JSON keys of issue 4 on JW og3 (skipped without
//! the data), and a clear error for a file that is not a C3D.
#![cfg(test)]

mod common;
use common::{fails, genu, json};

#[test]
fn jw_og3_outputs_have_the_issue_names() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let csv = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3_knee_forces.csv");
    let dir = tempfile::tempdir().unwrap();
    let json = json(
        genu()
            .arg("kinematics")
            .arg(&c3d)
            .arg("--implant-forces")
            .arg(&csv)
            .arg("--json")
            .arg("--out")
            .arg(dir.path()),
    );
    let mut keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "frames",
            "frames_solved",
            "goniometer_r",
            "marker_outliers",
            "marker_rms_mm_mean",
            "max_constraint_residual",
            "peak_flexion_error_deg",
            "stance_end_s",
            "stance_start_s"
        ]
    );
    assert_eq!(json["frames"], 291);
    assert_eq!(json["frames_solved"], 291);
    assert!(json["max_constraint_residual"].as_f64().unwrap() <= 1e-9);
    assert!(json["goniometer_r"].as_f64().unwrap() >= 0.95);
    assert!(json["peak_flexion_error_deg"].as_f64().unwrap().abs() <= 8.0);
    let text = std::fs::read_to_string(dir.path().join("jw_ngait_og3_kinematics.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,knee_flexion_deg,knee_adduction_deg,knee_rotation_deg,hip_flexion_deg,\
         ankle_flexion_deg,constraint_residual,marker_rms_mm,status"
    );
    assert_eq!(lines.count(), 291);
    let mot = genu_host::io::sto::read_sto(dir.path().join("jw_ngait_og3_kinematics.mot")).unwrap();
    assert_eq!(mot.n_rows(), 291);
    assert!(mot.column("knee_flexion_r").is_some());
    assert!(dir.path().join("jw_ngait_og3_segments.csv").is_file());
    assert!(
        dir.path()
            .join("jw_ngait_og3_marker_residuals.csv")
            .is_file()
    );
}

#[test]
fn a_file_that_is_not_a_c3d_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.c3d");
    std::fs::write(&bad, b"not a c3d file").unwrap();
    let err = fails(
        genu()
            .arg("kinematics")
            .arg(&bad)
            .arg("--out")
            .arg(dir.path()),
    );
    assert!(err.contains("bad.c3d"), "{err}");
    let out = genu()
        .arg("kinematics")
        .arg(&bad)
        .arg("--knee")
        .arg("pcp")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--trajectory"));
}
