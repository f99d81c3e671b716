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
    // <stem>_ik.mot: every column a gait2392 coordinate, in degrees, gait2392's signs.
    let osim = genu_host::data_or_skip!("gait2392/gait2392_thelen2003muscle.osim");
    let model = genu_host::io::osim::read(&osim).unwrap();
    let ik = genu_host::io::sto::read_sto(dir.path().join("jw_ngait_og3_ik.mot")).unwrap();
    assert_eq!(ik.n_rows(), 291);
    assert_eq!(ik.labels[0], "time");
    assert!(
        ik.header
            .iter()
            .any(|(k, v)| k == "inDegrees" && v == "yes")
    );
    for name in &ik.labels[1..] {
        assert!(
            model.coordinate(name).is_ok(),
            "{name} is not a gait2392 coordinate"
        );
    }
    for name in [
        "pelvis_tilt",
        "pelvis_tx",
        "hip_flexion_r",
        "knee_angle_r",
        "ankle_angle_r",
    ] {
        assert!(ik.column(name).is_some(), "{name} missing");
    }
    // The knee is negative in flexion: over a gait cycle it reaches some 60° of flexion, and
    // equals minus the kinematics CSV's flexion.
    let knee = ik.column("knee_angle_r").unwrap();
    let flexion = mot.column("knee_flexion_r").unwrap();
    let deepest = knee.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        (-80.0..=-40.0).contains(&deepest),
        "deepest knee_angle_r {deepest}"
    );
    for (a, b) in knee.iter().zip(flexion) {
        assert!((a + b).abs() < 1e-6, "{a} vs {b}");
    }
    // The pelvis is about a metre above the ground (Y up in OpenSim's ground).
    let ty = ik.column("pelvis_ty").unwrap();
    let mean = ty.iter().sum::<f64>() / ty.len() as f64;
    assert!((0.7..=1.2).contains(&mean), "mean pelvis_ty {mean} m");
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
