//! `genu forces` on JW og3 (skipped without the data): the knee-loads CSV and .sto, the JSON
//! summary, and a stream that `genu_host::device::stream` reads back and that equals the committed
//! fixture `fixtures/jw-og3-stream.csv` row for row (same pipeline, same bits); a file that is
//! not a C3D is a clear error.
#![cfg(test)]

mod common;
use common::{fails, genu, json};

#[test]
fn jw_og3_forces_outputs_and_stream() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let dir = tempfile::tempdir().unwrap();
    let stream = dir.path().join("s.csv");
    let json = json(
        genu()
            .arg("forces")
            .arg(&c3d)
            .arg("--stream")
            .arg(&stream)
            .arg("--json")
            .arg("--out")
            .arg(dir.path()),
    );
    assert_eq!(json["stance_plate"], 2);
    assert_eq!(json["frames"], 291);
    let csv = std::fs::read_to_string(dir.path().join("jw_ngait_og3_knee_loads.csv")).unwrap();
    assert!(csv.starts_with(
        "time_s,stance_pct,knee_flexion_deg,force_x_n,force_y_n,force_z_n,kam_nm,kfm_nm,rotation_nm\n"
    ));
    assert_eq!(csv.lines().count(), 292);
    let sto = genu_host::io::sto::read_sto(dir.path().join("jw_ngait_og3_knee_loads.sto")).unwrap();
    assert_eq!(sto.labels[0], "time");
    // The contact forces over stance: the columns, one row per stance frame, all solved.
    let forces = std::fs::read_to_string(dir.path().join("jw_ngait_og3_forces.csv")).unwrap();
    let mut lines = forces.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,stance_pct,medial_n,lateral_n,total_n,medial_bw,lateral_bw,total_bw,mr,kam_nm,kfm_nm,status"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 87);
    assert!(rows.iter().all(|r| r.len() == 12 && r[11] == "solved"));
    let bw = 66.7 * 9.81;
    for r in &rows {
        let v: Vec<f64> = r[..11].iter().map(|c| c.parse().unwrap()).collect();
        assert!(
            (v[2] + v[3] - v[4]).abs() < 1e-5,
            "total = medial + lateral"
        );
        assert!((v[4] / bw - v[7]).abs() < 1e-5, "total in BW");
        assert!((v[8] - v[2] / v[4]).abs() < 1e-5, "MR");
    }
    assert_eq!(json["contact"]["frames_solved"], 87);
    assert!(
        json["contact"]["max_equilibrium_residual"]
            .as_f64()
            .unwrap()
            <= 1e-6
    );
    let sto = genu_host::io::sto::read_sto(dir.path().join("jw_ngait_og3_forces.sto")).unwrap();
    assert_eq!(sto.labels[0], "time");
    let muscles =
        genu_host::io::sto::read_sto(dir.path().join("jw_ngait_og3_muscle_forces.sto")).unwrap();
    assert_eq!(muscles.labels.len(), 44, "time and the 43 units");
    // Activations as OpenSim's static optimisation writes them: the same columns, F / F_max
    // (rect_fem_r: 1169 N in gait2392), inDegrees=no in both headers.
    let path = dir.path().join("jw_ngait_og3_activations.sto");
    let activations = genu_host::io::sto::read_sto(&path).unwrap();
    assert_eq!(activations.labels, muscles.labels);
    for file in [&path, &dir.path().join("jw_ngait_og3_muscle_forces.sto")] {
        let text = std::fs::read_to_string(file).unwrap();
        assert!(text.contains("\ninDegrees=no\n"), "{}", file.display());
    }
    let rf = muscles
        .labels
        .iter()
        .position(|l| l == "rect_fem_r")
        .unwrap();
    for (a, f) in activations.columns[rf].iter().zip(&muscles.columns[rf]) {
        assert!(
            (a * 1169.0 - f).abs() <= 1e-9 * f.abs().max(1.0),
            "{a} × 1169 vs {f}"
        );
    }
    assert!(
        activations.columns[1..].iter().flatten().all(|&a| a >= 0.0),
        "muscles only pull"
    );
    let rows = genu_host::device::stream::read(&stream).unwrap();
    assert_eq!(rows.len(), 291);
    let fixture =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/jw-og3-stream.csv");
    let committed = genu_host::device::stream::read(&fixture).unwrap();
    assert_eq!(rows, committed);
}

#[test]
fn not_a_c3d_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.c3d");
    std::fs::write(&bad, b"not a c3d file").unwrap();
    let err = fails(genu().arg("forces").arg(&bad).arg("--out").arg(dir.path()));
    assert!(err.contains("bad.c3d"), "{err}");
}

/// Any trial but the default needs a body mass: from the file (PROCESSING:Bodymass) or
/// `--mass-kg`; JW's 66.7 kg is never assumed for it.
#[test]
fn another_trial_without_a_mass_is_a_clear_error() {
    let og1 = genu_host::data_or_skip!("gc4-jw/jw_ngait_og1.c3d");
    let dir = tempfile::tempdir().unwrap();
    let err = fails(genu().arg("forces").arg(&og1).arg("--out").arg(dir.path()));
    assert!(
        err.contains(&format!(
            "{}: the file gives no body mass (no PROCESSING:Bodymass): pass --mass-kg KG",
            og1.display()
        )),
        "{err}"
    );
    // Nothing was written.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    let err = fails(
        genu()
            .arg("validate")
            .arg(&og1)
            .arg("--implant-forces")
            .arg(genu_host::data_or_skip!(
                "gc4-jw/jw_ngait_og3_knee_forces.csv"
            ))
            .arg("--out")
            .arg(dir.path()),
    );
    assert!(err.contains("the file gives no body mass"), "{err}");
}

/// A Plug-in Gait trial on path (a): each role it cannot fill is named once, with the labels
/// it has, and the way out; the message does not repeat itself.
#[test]
fn missing_roles_are_named_once() {
    let pig = genu_host::data_or_skip!("c3d-org/gait-pig.c3d");
    let dir = tempfile::tempdir().unwrap();
    let err = fails(
        genu()
            .arg("forces")
            .arg(&pig)
            .arg("--mass-kg")
            .arg("70")
            .arg("--out")
            .arg(dir.path()),
    );
    assert!(
        err.contains(
            "the trial lacks 4 role(s) of the plug-in-gait marker set (labels prefixed `A22:`)"
        ),
        "{err}"
    );
    assert!(
        err.contains("right thigh cluster: 2 of the 3 markers needed (`A22:RTHI`, `A22:RKNE`)"),
        "{err}"
    );
    assert!(err.contains("right heel: no `A22:RHEE`"), "{err}");
    assert!(err.contains("--marker-set FILE"), "{err}");
    assert_eq!(err.matches("right thigh cluster").count(), 1, "{err}");
    let err = fails(
        genu()
            .arg("forces")
            .arg(&pig)
            .arg("--mass-kg")
            .arg("70")
            .arg("--marker-set")
            .arg("no-such-set")
            .arg("--out")
            .arg(dir.path()),
    );
    assert!(
        err.contains("no built-in marker set `no-such-set`"),
        "{err}"
    );
}

/// Stair ascent (JW, subject prefix, fewer markers): the leg leaves the capture volume, so the
/// trial is cut to its longest run of solved frames (with a note) and every stance frame of
/// it solves; the two-leg squat solves throughout, its deepest frames refused as implausible.
#[test]
fn stair_and_squat_run_with_their_stance_solved() {
    let stair = genu_host::data_or_skip!("gc4-jw/jw_stairupf1.c3d");
    let squat = genu_host::data_or_skip!("gc4-jw/jw_2legsquat1.c3d");
    let dir = tempfile::tempdir().unwrap();
    let out = common::ok(
        genu()
            .arg("forces")
            .arg(&stair)
            .args(["--mass-kg", "66.7", "--json", "--out"])
            .arg(dir.path()),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("subject prefix `JW:`"), "{err}");
    assert!(
        err.contains("the trial is cut to its longest run of solved frames"),
        "{err}"
    );
    let j = json(
        genu()
            .arg("forces")
            .arg(&stair)
            .args(["--mass-kg", "66.7", "--json", "--out"])
            .arg(dir.path()),
    );
    let c = &j["contact"];
    let (solved, total) = (
        c["frames_solved"].as_f64().unwrap(),
        c["frames"].as_f64().unwrap(),
    );
    assert!(total > 100.0 && solved >= 0.95 * total, "{j}");
    assert!(
        c["max_equilibrium_residual"].as_f64().unwrap() < 1e-6,
        "{j}"
    );
    // The squat: static optimisation solves every one of its 1637 stance frames, but in the
    // deepest flexion some ask a muscle (peroneus tertius) for more than the plausible 4 F0,
    // and those are refused as implausible (issue 18): a partial result, exit 5, every failed
    // frame failed for that reason and no other.
    let out = genu()
        .arg("forces")
        .arg(&squat)
        .args(["--mass-kg", "66.7", "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(matches!(out.status.code(), Some(0 | 5)), "{j}");
    assert_eq!(j["stance_frames"], 1637, "{j}");
    let c = &j["contact"];
    let failed = c["failed_frames"].as_array().unwrap();
    assert!(failed.iter().all(|f| f["status"] == "implausible"), "{j}");
    assert_eq!(
        c["frames_solved"].as_u64().unwrap() + failed.len() as u64,
        c["frames"].as_u64().unwrap(),
        "{j}"
    );
    assert!(
        c["max_equilibrium_residual"].as_f64().unwrap() < 1e-6,
        "{j}"
    );
}
