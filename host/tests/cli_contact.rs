//! `genu contact`, `genu fit` and `genu compare` as a user runs them, on the DM fluoroscopic cycle:
//! the CSV header, the stable JSON keys and their values, the trajectory file, and errors that
//! name the frame or the file.
#![cfg(test)]

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{fails, genu, succeeded};

struct Dm {
    femur: PathBuf,
    tibia: PathBuf,
    poses: PathBuf,
}

fn dm() -> Option<Dm> {
    Some(Dm {
        femur: genu_host::io::data::require("cli_contact", "gc6-dm/Femoral_Component_contact.stl")?,
        tibia: genu_host::io::data::require("cli_contact", "gc6-dm/Tibial_Insert_contact.stl")?,
        poses: genu_host::io::data::require("cli_contact", "gc6-dm/Fluoroscopic_Gait_Data.sto")?,
    })
}

fn contact(dm: &Dm, poses: &Path, out: &Path, extra: &[&str]) -> Output {
    common::contact(&dm.femur, &dm.tibia, poses, out, extra)
}

const HEADER: &str = "frame,flexion_deg,\
    medial_x_mm,medial_y_mm,medial_z_mm,medial_femur_x_mm,medial_femur_y_mm,medial_femur_z_mm,\
    medial_min_distance_mm,medial_area_mm2,\
    lateral_x_mm,lateral_y_mm,lateral_z_mm,lateral_femur_x_mm,lateral_femur_y_mm,lateral_femur_z_mm,\
    lateral_min_distance_mm,lateral_area_mm2";

#[test]
fn contact_on_the_dm_cycle_writes_the_csv_and_the_stable_json_then_fit_and_compare_read_it() {
    let Some(dm) = dm() else { return };
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("dm-contact.csv");
    let svg = dir.path().join("dm-contact.svg");
    let out = contact(
        &dm,
        &dm.poses,
        &csv,
        &["--json", "--plot", svg.to_str().unwrap()],
    );
    succeeded(&out);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for side in ["medial", "lateral"] {
        let s = &json[side];
        for key in [
            "min_distance_mm_min",
            "min_distance_mm_max",
            "z_mm_min",
            "z_mm_max",
            "ap_excursion_mm",
            "frames",
        ] {
            assert!(
                s.get(key).is_some_and(|v| v.is_number()),
                "{side}.{key} in {json}"
            );
        }
        assert_eq!(s["frames"], 101);
        let (lo, hi) = (
            s["z_mm_min"].as_f64().unwrap(),
            s["z_mm_max"].as_f64().unwrap(),
        );
        let (dlo, dhi) = (
            s["min_distance_mm_min"].as_f64().unwrap(),
            s["min_distance_mm_max"].as_f64().unwrap(),
        );
        // DM: medial 17–29 mm on the −z side, lateral on the +z side; |min distance| ≤ 1.5 mm.
        let (zlo, zhi) = if side == "medial" {
            (-29.0, -17.0)
        } else {
            (17.0, 29.0)
        };
        assert!(lo >= zlo && hi <= zhi, "{side} z {lo}..{hi} mm");
        assert!(
            dlo >= -1.5 && dhi <= 1.5 && dlo <= dhi,
            "{side} d {dlo}..{dhi} mm"
        );
        let ap = s["ap_excursion_mm"].as_f64().unwrap();
        assert!(ap > 0.0 && ap < 30.0, "{side} AP excursion {ap} mm");
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), HEADER);
    assert_eq!(lines.count(), 101);

    // genu fit: the trajectory file and its report.
    let toml = dir.path().join("trajectory.toml");
    let out = genu()
        .arg("fit")
        .arg(&csv)
        .arg("--out")
        .arg(&toml)
        .arg("--json")
        .output()
        .unwrap();
    succeeded(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["frames"], 101);
    for site in [
        "medial_tibia",
        "medial_femur",
        "lateral_tibia",
        "lateral_femur",
    ] {
        for axis in ["x", "y", "z"] {
            let r = &report[site][axis];
            let rms = r["rms_mm"].as_f64().unwrap();
            assert!((0.0..=3.0).contains(&rms), "{site}.{axis} RMS {rms} mm");
            assert!(r["max_residual_mm"].as_f64().unwrap() >= rms);
            assert!(r["r_squared"].as_f64().unwrap() <= 1.0);
        }
    }
    let file = genu_host::contact_points::trajectory::read_toml(&toml).unwrap();
    assert_eq!(file.frames, 101);
    file.trajectory().unwrap();

    // genu compare: a run against itself shifts nothing.
    let table = dir.path().join("same.csv");
    let out = genu()
        .arg("compare")
        .arg(&csv)
        .arg(&csv)
        .arg("--out")
        .arg(&table)
        .output()
        .unwrap();
    succeeded(&out);
    let rows = std::fs::read_to_string(&table).unwrap();
    assert_eq!(rows.lines().count(), 102);
    for line in rows.lines().skip(1) {
        let values: Vec<f64> = line
            .split(',')
            .skip(3)
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(values.len(), 10);
        for (k, v) in values.iter().enumerate() {
            // Columns dx, dz, d_a, d_b, change per compartment: the shifts and changes are 0.
            if ![2, 3, 7, 8].contains(&k) {
                assert!(v.abs() < 1e-9, "{line}");
            }
        }
    }
}

#[test]
fn a_bad_frame_is_reported_by_number_and_the_run_exits_non_zero_after_the_others() {
    let Some(dm) = dm() else { return };
    let dir = tempfile::tempdir().unwrap();
    // A copy of the real poses with frame 4 (row 4 after the header, 0-based time 3) pulled 5 cm
    // apart: that pose has no vertex within reach, every other frame is fine.
    let text = std::fs::read_to_string(&dm.poses).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let header = lines.iter().position(|l| l.starts_with("time")).unwrap();
    let row = header + 4;
    let mut fields: Vec<String> = lines[row].split('\t').map(str::to_owned).collect();
    let y: f64 = fields[2].parse().unwrap();
    fields[2] = format!("{}", y + 0.05);
    lines[row] = fields.join("\t");
    let poses = dir.path().join("apart.sto");
    std::fs::write(&poses, lines.join("\n") + "\n").unwrap();

    let csv = dir.path().join("c.csv");
    let out = contact(&dm, &poses, &csv, &[]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("pose 4 of 101"), "{stderr}");
    assert!(stderr.contains("1 of 101 frames failed"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 101);
}

#[test]
fn unreadable_inputs_are_errors_naming_the_file() {
    let Some(dm) = dm() else { return };
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("c.csv");
    let missing = dir.path().join("no-such-poses.sto");
    let out = contact(&dm, &missing, &csv, &[]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-poses.sto"));

    let config = dir.path().join("contact.toml");
    std::fs::write(&config, "weighting = \"inverse\"\nthreshold = 0.004\n").unwrap();
    let out = contact(
        &dm,
        &dm.poses,
        &csv,
        &["--config", config.to_str().unwrap()],
    );
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("contact.toml") && stderr.contains("threshold"),
        "{stderr}"
    );

    let not_csv = dir.path().join("x.csv");
    std::fs::write(&not_csv, "a,b\n1,2\n").unwrap();
    assert!(
        fails(
            genu()
                .arg("fit")
                .arg(&not_csv)
                .arg("--out")
                .arg(dir.path().join("t.toml"))
        )
        .contains("x.csv")
    );
}
