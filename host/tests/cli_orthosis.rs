//! `genu forces --orthosis` on JW og3 (skipped without the data): a brace of 0 N·m gives the
//! outputs of a run without one byte for byte; 5 and 10 N·m lower the medial pk1 and raise the
//! lateral pk1 monotonically and lower the stance KAM by exactly the brace's moment (the strap
//! pairs are a pure couple on the shank); bad brace files are clear errors naming file and key;
//! `genu orthosis-report` builds from one command and its numbers are the forces runs'.
#![cfg(test)]

mod common;
use common::{fails, genu, json};

use std::path::Path;

fn brace(dir: &Path, name: &str, thigh_m: f64, moment: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(
        &path,
        format!("thigh-strap-m = {thigh_m}\nshank-strap-m = 0.16\n\n[moment]\n{moment}\n"),
    )
    .unwrap();
    path
}

fn constant(nm: f64) -> String {
    format!("kind = \"constant\"\nabduction-nm = {nm:?}")
}

#[test]
fn a_brace_unloads_the_medial_compartment_and_zero_is_no_brace() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, orthosis: Option<&Path>| {
        let out = dir.path().join(name);
        let mut cmd = genu();
        cmd.arg("forces")
            .arg(&c3d)
            .arg("--json")
            .arg("--out")
            .arg(&out);
        if let Some(o) = orthosis {
            cmd.arg("--orthosis").arg(o);
        }
        (json(&mut cmd), out)
    };
    let (none, none_dir) = run("none", None);
    let zero = brace(dir.path(), "zero.toml", 0.18, &constant(0.0));
    let (z, zero_dir) = run("zero", Some(&zero));
    for f in [
        "jw_ngait_og3_forces.csv",
        "jw_ngait_og3_forces.sto",
        "jw_ngait_og3_muscle_forces.sto",
    ] {
        let a = std::fs::read(none_dir.join(f)).unwrap();
        let b = std::fs::read(zero_dir.join(f)).unwrap();
        assert!(a == b, "{f} differs with a 0 N·m brace");
    }
    assert_eq!(none["contact"], z["contact"]);
    assert_eq!(none["kam_nm_max"], z["kam_nm_max"]);

    let pk1 = |j: &serde_json::Value, c: &str| j["contact"]["peaks"][c]["pk1_n"].as_f64().unwrap();
    let mut previous = none.clone();
    for nm in [5.0, 10.0] {
        let path = brace(dir.path(), &format!("b{nm}.toml"), 0.18, &constant(nm));
        let (j, _) = run(&format!("b{nm}"), Some(&path));
        assert_eq!(j["contact"]["frames_solved"], 87);
        assert!(pk1(&j, "medial") < pk1(&previous, "medial"), "{nm} N·m");
        assert!(pk1(&j, "lateral") > pk1(&previous, "lateral"), "{nm} N·m");
        // The KAM maximum over stance is the same frame's, lower by the brace's moment.
        let kam = none["kam_nm_max"].as_f64().unwrap() - j["kam_nm_max"].as_f64().unwrap();
        assert!(
            (kam - nm).abs() < 1e-9,
            "KAM falls by {kam} N·m for {nm} N·m"
        );
        assert_eq!(j["orthosis"]["abduction_nm_max"], nm);
        previous = j;
    }
}

#[test]
fn bad_brace_files_name_the_file_and_the_key() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let dir = tempfile::tempdir().unwrap();
    let forces = |orthosis: &Path| {
        fails(
            genu()
                .arg("forces")
                .arg(&c3d)
                .arg("--orthosis")
                .arg(orthosis)
                .arg("--out")
                .arg(dir.path().join("out")),
        )
    };
    let unknown = brace(
        dir.path(),
        "unknown.toml",
        0.18,
        "kind = \"constant\"\nabduction-nm = 5.0\npadding = 2",
    );
    let err = forces(&unknown);
    assert!(
        err.contains("unknown.toml") && err.contains("padding"),
        "{err}"
    );
    let nan = brace(
        dir.path(),
        "nan.toml",
        0.18,
        "kind = \"constant\"\nabduction-nm = nan",
    );
    let err = forces(&nan);
    assert!(
        err.contains("nan.toml") && err.contains("moment.abduction-nm") && err.contains("NaN"),
        "{err}"
    );
    let outside = brace(dir.path(), "outside.toml", 0.9, &constant(5.0));
    let err = forces(&outside);
    assert!(
        err.contains("outside.toml")
            && err.contains("thigh-strap-m")
            && err.contains("outside the thigh"),
        "{err}"
    );
    assert!(
        !dir.path()
            .join("out")
            .join("jw_ngait_og3_forces.csv")
            .exists(),
        "nothing written"
    );
}

/// A contact table of two postures (`genu contact`'s columns), the medial point at
/// `medial_z_mm` and the medial minimum distance `gap_mm`.
fn contact_table(dir: &Path, name: &str, medial_z_mm: f64, gap_mm: f64) -> std::path::PathBuf {
    let mut text = genu_host::contact_points::contact::table::CSV_HEADER.join(",");
    text.push('\n');
    for (label, flexion) in [("p0", 0.0), ("p30", 30.0)] {
        text.push_str(&format!(
            "{label},{flexion},1,0,{medial_z_mm},1,0,{medial_z_mm},{gap_mm},10,2,0,20,2,0,20,0.4,12\n"
        ));
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `genu orthosis-report` on og3 with a 10 N·m brace from one command: both runs' forces are
/// `genu forces`' own files byte for byte, the report's peaks are those runs' peaks, KAM falls
/// by the brace's moment, the figures carry their axes and legend, and the contact tables of
/// two pose sets give their shifts.
#[test]
fn the_report_of_a_brace_on_og3_is_the_forces_runs() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let dir = tempfile::tempdir().unwrap();
    let brace10 = brace(dir.path(), "brace10.toml", 0.18, &constant(10.0));
    let without = contact_table(dir.path(), "without.csv", -20.0, 0.5);
    let with = contact_table(dir.path(), "with.csv", -18.0, 0.8);
    let out = dir.path().join("report");
    let report = json(
        genu()
            .arg("orthosis-report")
            .arg("--trial")
            .arg(&c3d)
            .arg("--orthosis")
            .arg(&brace10)
            .arg("--contact-without")
            .arg(&without)
            .arg("--contact-with")
            .arg(&with)
            .arg("--json")
            .arg("--out")
            .arg(&out),
    );
    let forces = |name: &str, orthosis: Option<&Path>| {
        let o = dir.path().join(name);
        let mut cmd = genu();
        cmd.arg("forces")
            .arg(&c3d)
            .arg("--json")
            .arg("--out")
            .arg(&o);
        if let Some(b) = orthosis {
            cmd.arg("--orthosis").arg(b);
        }
        (json(&mut cmd), o)
    };
    let (plain, plain_dir) = forces("plain", None);
    let (braced, braced_dir) = forces("braced", Some(&brace10));
    for (sub, d) in [("without", &plain_dir), ("with", &braced_dir)] {
        for f in ["jw_ngait_og3_forces.csv", "jw_ngait_og3_muscle_forces.sto"] {
            let a = std::fs::read(out.join(sub).join(f)).unwrap();
            let b = std::fs::read(d.join(f)).unwrap();
            assert!(a == b, "{sub}/{f} differs from genu forces'");
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for (k, c) in ["medial", "lateral", "total"].iter().enumerate() {
        for pk in ["pk1", "pk2"] {
            let a = plain["contact"]["peaks"][c][format!("{pk}_n")]
                .as_f64()
                .unwrap();
            let b = braced["contact"]["peaks"][c][format!("{pk}_n")]
                .as_f64()
                .unwrap();
            let row = format!(
                "| {c} | {pk} | {a:.1} | {b:.1} | {:+.1} | {:.3} | {:.3} |",
                b - a,
                a / (66.7 * 9.81),
                b / (66.7 * 9.81)
            );
            assert!(md.contains(&row), "{row} not in\n{md}");
            let change = report["changes"][c][format!("{pk}_n")].as_f64().unwrap();
            assert!((change - (b - a)).abs() < 1e-9, "{c} {pk}");
            let mine = report["with"]["compartments"][k]["force_n"][pk]
                .as_f64()
                .unwrap();
            assert!((mine - b).abs() < 1e-9 * b, "{c} {pk}");
        }
    }
    assert!(report["changes"]["medial"]["pk1_n"].as_f64().unwrap() < 0.0);
    assert!(report["changes"]["lateral"]["pk1_n"].as_f64().unwrap() > 0.0);
    assert!(
        md.contains("| KAM pk1 (N·m) |") && md.contains("| -10.00 |"),
        "{md}"
    );
    assert!(
        md.contains("Not available") && md.contains("issue 15"),
        "{md}"
    );
    // Contact shifts: 2 mm lateral and 0.3 mm opening medially in every posture.
    let shift = &report["contact_shift"]["medial"];
    assert!(
        (shift["dz_mm"].as_f64().unwrap() - 2.0).abs() < 1e-9,
        "{shift}"
    );
    assert!(
        (shift["min_distance_change_mm"].as_f64().unwrap() - 0.3).abs() < 1e-9,
        "{shift}"
    );
    assert!(
        md.contains("| **mean** |  |  | +0.00 | +2.00 | +0.30 |"),
        "{md}"
    );
    assert!(out.join("contact_shift.csv").exists());
    for f in ["forces.svg", "kam.svg"] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(svg.contains("stance (%)"), "{f}");
        assert!(svg.contains(", brace") && svg.contains(", no brace"), "{f}");
    }
    let svg = std::fs::read_to_string(out.join("forces.svg")).unwrap();
    assert!(svg.contains("contact force (BW)") && svg.contains("medial, no brace"));
    for f in ["forces.png", "kam.png"] {
        assert!(
            std::fs::metadata(out.join(f)).unwrap().len() > 10_000,
            "{f}"
        );
    }
}
