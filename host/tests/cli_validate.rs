//! `genu validate` on JW og3 against its implant (skipped without the data): the JSON object
//! per knee model with the keys, the model differences, plots and tables; a given trial
//! without `--implant-forces` is a clear error.
#![cfg(test)]

mod common;
use common::{genu, json};

#[test]
fn jw_og3_validate_json_plots_and_tables() {
    let _ = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let _ = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3_knee_forces.csv");
    let dir = tempfile::tempdir().unwrap();
    let json = json(genu().args(["validate", "--json", "--out"]).arg(dir.path()));
    for model in ["lcp", "spp"] {
        let m = &json[model];
        for c in ["medial", "lateral", "total"] {
            for key in ["rmse_n", "rmse_bw", "r2", "pk1_error_pct", "pk2_error_pct"] {
                assert!(m[c][key].as_f64().unwrap().is_finite(), "{model}.{c}.{key}");
            }
            let (n, bw) = (
                m[c]["rmse_n"].as_f64().unwrap(),
                m[c]["rmse_bw"].as_f64().unwrap(),
            );
            assert!((n / bw - 66.7 * 9.81).abs() < 1e-6, "BW = m g");
        }
        assert_eq!(m["frames"], 87);
        assert_eq!(m["frames_solved"], 87);
        assert!(m["max_equilibrium_residual"].as_f64().unwrap() <= 1e-6);
        for ext in ["png", "svg"] {
            let plot = dir
                .path()
                .join(format!("jw_ngait_og3_{model}_validation.{ext}"));
            assert!(
                std::fs::metadata(&plot).unwrap().len() > 1000,
                "{}",
                plot.display()
            );
        }
        let sto = genu_host::io::sto::read_sto(
            dir.path().join(format!("jw_ngait_og3_{model}_stance.sto")),
        )
        .unwrap();
        assert_eq!(sto.labels[0], "time");
    }
    let d = &json["model_differences"]["spp_minus_lcp"];
    let lcp_pk = json["lcp"]["peaks"]["medial"]["pk1_bw"].as_f64().unwrap();
    let spp_pk = json["spp"]["peaks"]["medial"]["pk1_bw"].as_f64().unwrap();
    assert!((d["medial_pk1_bw"].as_f64().unwrap() - (spp_pk - lcp_pk)).abs() < 1e-9);
    let table = std::fs::read_to_string(dir.path().join("jw_ngait_og3_validation.csv")).unwrap();
    assert_eq!(
        table.lines().count(),
        1 + 6,
        "header and 2 models × 3 compartments"
    );
}

#[test]
fn a_given_trial_needs_its_implant_forces() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let out = genu().arg("validate").arg(&c3d).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--implant-forces"), "{err}");
}
