//! `genu study` over JW's shared trials (og1, og3, the squat and the stair; skipped without
//! the data): one row per trial and compartment, og3's peaks exactly `genu forces`' own, its
//! forces file byte for byte `genu forces`' CSV, consistent units, a trial without a body mass
//! a `failed` row (not the end of the study), the regression `ols` on the table's own numbers;
//! a bad study file is an error naming the file, the trial and the key, and writes nothing.
#![cfg(test)]

mod common;
use common::{fails, genu, json};

use std::path::{Path, PathBuf};

/// JW's mass (data README), given once for the subject.
const JW_MASS_KG: f64 = 66.7;

fn trial(path: &Path, id: &str, subject: &str, activity: &str) -> String {
    format!(
        "[[trial]]\npath = {:?}\nid = \"{id}\"\nsubject = \"{subject}\"\nactivity = \"{activity}\"\n\
         condition = \"no-brace\"\n\n",
        path.display().to_string()
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A CSV without quoted cells (the study's messages here have no commas… but split on the
/// header's count).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            let mut cells: Vec<String> = l.splitn(header.len(), ',').map(str::to_string).collect();
            cells.resize(header.len(), String::new());
            cells
        })
        .collect();
    (header, rows)
}

#[test]
fn study_over_jw_trials_writes_the_table() {
    let og1 = genu_host::data_or_skip!("gc4-jw/jw_ngait_og1.c3d");
    let og3 = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let squat = genu_host::data_or_skip!("gc4-jw/jw_2legsquat1.c3d");
    let stair = genu_host::data_or_skip!("gc4-jw/jw_stairupf1.c3d");
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "[subjects.JW]\nmass-kg = {JW_MASS_KG}\n\n{}{}{}{}{}",
        trial(&og1, "og1", "JW", "gait"),
        trial(&og3, "og3", "JW", "gait"),
        trial(&squat, "squat", "JW", "squat"),
        trial(&stair, "stair", "JW", "stair"),
        trial(&og3, "og3-no-mass", "unknown", "gait"),
    );
    let study = write(dir.path(), "trials.toml", &text);
    let out = dir.path().join("out");
    let run = genu()
        .arg("study")
        .arg(&study)
        .arg("--json")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    // The squat is partial and one trial failed: exit 5, everything written.
    assert_eq!(run.status.code(), Some(5), "{stderr}");
    assert!(
        stderr.contains("trial 5 (og3-no-mass): failed: no body mass"),
        "{stderr}"
    );
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let trials = j["trials"].as_array().unwrap();
    let status: Vec<&str> = trials
        .iter()
        .map(|t| t["status"].as_str().unwrap())
        .collect();
    assert_eq!(status, ["ok", "ok", "partial", "ok", "failed"]);
    assert!(
        trials[4]["message"]
            .as_str()
            .unwrap()
            .contains("give `mass-kg` to the trial or to its subject ([subjects.unknown])"),
        "{}",
        trials[4]
    );

    // og3's peaks are exactly those of `genu forces` on the same trial and mass.
    let forces_dir = dir.path().join("forces");
    let forces = json(
        genu()
            .arg("forces")
            .arg(&og3)
            .args(["--mass-kg", &JW_MASS_KG.to_string(), "--json", "--out"])
            .arg(&forces_dir),
    );
    let ours = &trials[1]["outcome"];
    for (k, c) in ["medial", "lateral", "total"].iter().enumerate() {
        let theirs = &forces["contact"]["peaks"][c];
        let mine = &ours["compartments"][k]["force_n"];
        for (a, b) in [
            ("pk1", "pk1_n"),
            ("pk2", "pk2_n"),
            ("pk1_pct", "pk1_pct"),
            ("pk2_pct", "pk2_pct"),
            ("impulse", "impulse_n_s"),
        ] {
            assert_eq!(mine[a], theirs[b], "{c} {a}");
        }
    }
    // The trial's forces file is `genu forces`' own, byte for byte.
    let a = std::fs::read(out.join("forces/og3_forces.csv")).unwrap();
    let b = std::fs::read(forces_dir.join("jw_ngait_og3_forces.csv")).unwrap();
    assert!(a == b, "the study's og3 forces differ from genu forces'");
    assert!(
        !out.join("forces/og3-no-mass_forces.csv").exists(),
        "no forces for a failed trial"
    );

    // The table: a row per trial and compartment; its numbers are the JSON's in full
    // precision; BW columns are the N columns over m g.
    let (header, rows) = csv(&out.join("study.csv"));
    assert_eq!(header.len(), genu_host::msk::study::STUDY_COLUMNS.len());
    assert_eq!(rows.len(), 5 * 3);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let num = |row: &[String], name: &str| row[col(name)].parse::<f64>().unwrap();
    let bw = JW_MASS_KG * 9.81;
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[col("trial")], trials[k / 3]["id"].as_str().unwrap());
        assert_eq!(
            row[col("compartment")],
            ["medial", "lateral", "total"][k % 3]
        );
        if row[col("status")] == "failed" {
            assert!(num(row, "pk1_n").is_nan());
            assert!(row[col("message")].contains("no body mass"), "{row:?}");
            continue;
        }
        assert!((num(row, "body_weight_n") - bw).abs() < 1e-9);
        for (n, b) in [
            ("pk1_n", "pk1_bw"),
            ("pk2_n", "pk2_bw"),
            ("impulse_n_s", "impulse_bw_s"),
        ] {
            let ratio = num(row, n) / num(row, b);
            assert!((ratio - bw).abs() < 1e-9 * bw, "{n}/{b} = {ratio}");
        }
        for pct in ["pk1_pct", "pk2_pct"] {
            assert!((0.0..=100.0).contains(&num(row, pct)));
        }
        for mr in ["mr_pk1", "mr_pk2"] {
            let v = num(row, mr);
            assert!((0.0..=1.0 + 1e-12).contains(&v), "{mr} {v}");
        }
        // The generic knee's contact points: ±20 mm from the plateau centre, medial negative.
        assert!((num(row, "medial_cp_ml_pk1_mm") + 20.0).abs() < 1e-3);
        assert!((num(row, "lateral_cp_ml_pk2_mm") - 20.0).abs() < 1e-3);
    }
    let og3_medial = &rows[3];
    // Full precision: the CSV reads back to the JSON's very bits.
    assert_eq!(
        num(og3_medial, "pk1_n").to_bits(),
        ours["compartments"][0]["force_n"]["pk1"]
            .as_f64()
            .unwrap()
            .to_bits()
    );
    assert_eq!(
        num(og3_medial, "kam_pk1_nm").to_bits(),
        ours["kam_nm"]["pk1"].as_f64().unwrap().to_bits()
    );

    // The regression: per activity too few observations (named), pooled over the three `ok`
    // trials it is `ols` on the table's own numbers, the constant ML location left out.
    let regressions = j["regressions"].as_array().unwrap();
    assert_eq!(regressions.len(), 4 * 3, "gait, squat, stair, all");
    for r in regressions.iter().filter(|r| r["activity"] != "all") {
        assert!(r["fit"].is_null());
        assert!(
            r["skipped"]
                .as_str()
                .unwrap()
                .contains("need at least one more"),
            "{r}"
        );
    }
    let pooled = regressions
        .iter()
        .find(|r| r["activity"] == "all" && r["response"] == "medial")
        .unwrap();
    assert_eq!(pooled["left_out"][0], "medial_cp_ml_mm");
    let ok: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[col("status")] == "ok" && r[col("compartment")] == "medial")
        .collect();
    let mut y = Vec::new();
    let (mut kam, mut kfm, mut ap) = (Vec::new(), Vec::new(), Vec::new());
    for r in &ok {
        for pk in ["pk1", "pk2"] {
            y.push(num(r, &format!("{pk}_bw")));
            kam.push(num(r, &format!("kam_{pk}_nm")));
            kfm.push(num(r, &format!("kfm_{pk}_nm")));
            ap.push(num(r, &format!("medial_cp_ap_{pk}_mm")));
        }
    }
    let direct = genu_host::msk::regression::ols(
        &y,
        &[("kam_nm", &kam), ("kfm_nm", &kfm), ("medial_cp_ap_mm", &ap)],
    )
    .unwrap();
    let fit = &pooled["fit"];
    assert_eq!(fit["observations"], 6);
    for (c, d) in fit["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .zip(&direct.coefficients)
    {
        assert_eq!(c["name"], d.name.as_str());
        let e = c["estimate"].as_f64().unwrap();
        assert!(
            (e - d.estimate).abs() <= 1e-12 * d.estimate.abs().max(1.0),
            "{c}"
        );
    }
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(md.contains("### all: medial"), "{md}");
    assert!(md.contains("og3-no-mass"), "{md}");
    let (reg_header, reg_rows) = csv(&out.join("study_regression.csv"));
    assert_eq!(reg_header[0], "activity");
    assert_eq!(
        reg_rows.len(),
        9 + 3 * 4,
        "9 skipped models, 3 fitted with 4 terms"
    );
}

#[test]
fn bad_study_files_name_the_file_the_trial_and_the_key() {
    let og3 = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let study = |name: &str, text: &str| {
        let path = write(dir.path(), name, text);
        let run = genu()
            .arg("study")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(3), "bad input");
        let err = fails(genu().arg("study").arg(&path).arg("--out").arg(&out));
        assert!(err.contains(name), "{err}");
        err
    };
    let good = trial(&og3, "og3", "JW", "gait");
    let err = study("unknown.toml", &format!("{good}speed-m-s = 1.2\n"));
    assert!(err.contains("line") && err.contains("speed-m-s"), "{err}");
    let missing = trial(Path::new("no-such-trial.c3d"), "lost", "JW", "gait");
    let err = study("missing.toml", &format!("{good}{missing}"));
    assert!(
        err.contains("trial 2 (lost): path") && err.contains("no-such-trial.c3d does not exist"),
        "{err}"
    );
    let brace = write(
        dir.path(),
        "nan.toml",
        "thigh-strap-m = 0.18\nshank-strap-m = 0.16\n[moment]\nkind = \"constant\"\nabduction-nm = nan\n",
    );
    let err = study(
        "braced.toml",
        &format!("{good}orthosis = {:?}\n", brace.display().to_string()),
    );
    assert!(
        err.contains("trial 1 (og3): orthosis") && err.contains("moment.abduction-nm"),
        "{err}"
    );
    assert!(!out.join("study.csv").exists(), "nothing written");
}
