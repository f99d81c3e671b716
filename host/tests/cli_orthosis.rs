//! `genu forces --orthosis` on JW og3 (skipped without the data): a brace of 0 N·m gives the
//! outputs of a run without one byte for byte; 5 and 10 N·m lower the medial pk1 and raise the
//! lateral pk1 monotonically and lower the stance KAM by exactly the brace's moment (the strap
//! pairs are a pure couple on the shank); bad brace files are clear errors naming file and key.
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
