//! OpenSim-format trials through the CLI (issue 14 items 3 and 4; skipped without the data):
//! `genu forces|kinematics TRIAL.trc --grf … --external-loads … --osim …`.
//!
//! - DM og1 (`DM.osim`, `DM_markers.xml`, 70 kg) with the LCP and SPP knees: ≥ 95 % of the
//!   stance frames solved.
//! - subject01 walk1 (gait2392 scaled by `subject01_Setup_Scale.xml`): the CLI's knee flexion
//!   moment agrees with OpenSim's inverse dynamics within the bounds that
//!   `inverse_dynamics_osim.rs` asserts for the library.
//! - DM end to end with its own contact points: `genu contact` on its implant and
//!   fluoroscopy, `genu fit --osim DM.osim` (the trajectory in DM.osim's thigh and shank),
//!   `genu forces … --knee pcp --trajectory`.
//! - Each refusal of bad input, with its message and exit code.
#![cfg(test)]

mod common;
use std::path::{Path, PathBuf};

use common::{fails, genu, json};

const DM: [&str; 5] = [
    "gc6-dm/DM_ngait_og1_new.trc",
    "gc6-dm/DM_ngait_og1_grf.sto",
    "gc6-dm/DM_ngait_og1_external_loads.xml",
    "gc6-dm/DM.osim",
    "gc6-dm/DM_markers.xml",
];

fn dm_files() -> Option<Vec<PathBuf>> {
    DM.iter()
        .map(|f| genu_host::io::data::require("cli_opensim_trial", f))
        .collect()
}

/// `genu forces` on DM og1 with `extra` arguments.
fn dm_forces(p: &[PathBuf], out: &Path, extra: &[&str]) -> std::process::Command {
    dm("forces", p, out, extra)
}

/// `genu SUBCOMMAND` on DM og1 (its markers, ground reactions, loads, model and marker set)
/// with `extra` arguments.
fn dm(subcommand: &str, p: &[PathBuf], out: &Path, extra: &[&str]) -> std::process::Command {
    let mut cmd = genu();
    cmd.arg(subcommand)
        .arg(&p[0])
        .arg("--grf")
        .arg(&p[1])
        .arg("--external-loads")
        .arg(&p[2])
        .arg("--osim")
        .arg(&p[3])
        .arg("--marker-set")
        .arg(&p[4])
        .arg("--out")
        .arg(out)
        .args(extra);
    cmd
}

fn peaks(j: &serde_json::Value) -> String {
    let p = &j["contact"]["peaks"];
    format!(
        "medial pk1/pk2 {:.2}/{:.2} BW, lateral {:.2}/{:.2} BW, total {:.2}/{:.2} BW; KAM max {:.1} N·m, KFM max {:.1} N·m",
        p["medial"]["pk1_bw"].as_f64().unwrap_or(f64::NAN),
        p["medial"]["pk2_bw"].as_f64().unwrap_or(f64::NAN),
        p["lateral"]["pk1_bw"].as_f64().unwrap_or(f64::NAN),
        p["lateral"]["pk2_bw"].as_f64().unwrap_or(f64::NAN),
        p["total"]["pk1_bw"].as_f64().unwrap_or(f64::NAN),
        p["total"]["pk2_bw"].as_f64().unwrap_or(f64::NAN),
        j["kam_nm_max"].as_f64().unwrap_or(f64::NAN),
        j["kfm_nm_max"].as_f64().unwrap_or(f64::NAN),
    )
}

/// ≥ 95 % of the stance frames solved (the acceptance), an equilibrium to the solver's
/// precision, and a stance of one step on DM's right plate (FP1, on `calcn_r`).
fn assert_dm_run(j: &serde_json::Value) {
    let c = &j["contact"];
    let (solved, frames) = (
        c["frames_solved"].as_u64().unwrap(),
        c["frames"].as_u64().unwrap(),
    );
    assert!(
        frames > 0 && solved * 100 >= 95 * frames,
        "{solved}/{frames}"
    );
    assert!(c["max_equilibrium_residual"].as_f64().unwrap() <= 1e-6);
    assert_eq!(j["frames"], 381);
    assert_eq!(j["stance_plate"], 1);
    let span = j["stance_end_s"].as_f64().unwrap() - j["stance_start_s"].as_f64().unwrap();
    // One stance of walking: 0.5–1 s.
    assert!((0.5..1.0).contains(&span), "stance {span} s");
}

#[test]
fn dm_og1_through_the_trc_path_with_lcp_and_spp() {
    let Some(p) = dm_files() else { return };
    let dir = tempfile::tempdir().unwrap();
    for knee in ["lcp", "spp"] {
        let j = json(&mut dm_forces(
            &p,
            dir.path(),
            &["--mass-kg", "70", "--knee", knee, "--json"],
        ));
        eprintln!(
            "DM og1 {knee}: {}/{} stance frames solved, stance {:.3}-{:.3} s; {}",
            j["contact"]["frames_solved"],
            j["contact"]["frames"],
            j["stance_start_s"].as_f64().unwrap(),
            j["stance_end_s"].as_f64().unwrap(),
            peaks(&j)
        );
        assert_dm_run(&j);
    }
    // The kinematics alone, the same way.
    let j = json(&mut dm("kinematics", &p, dir.path(), &["--json"]));
    assert_eq!(j["frames"], 381);
    assert_eq!(j["frames_solved"], 381);
    assert!(j["max_constraint_residual"].as_f64().unwrap() <= 1e-9);
    assert!(j["stance_start_s"].as_f64().is_some());
    // Its .mot in DM.osim's own coordinates (DM names them hip_flex_r, knee_flex_r, …), a gait
    // cycle's knee: near extension at heel strike, about 60° in swing.
    let ik = genu_host::io::sto::read_sto(dir.path().join("DM_ngait_og1_new_ik.mot")).unwrap();
    for c in [
        "pelvis_tx",
        "pelvis_rot",
        "hip_flex_r",
        "knee_flex_r",
        "ankle_flex_r",
    ] {
        assert!(ik.column(c).is_some(), "{c} in {:?}", ik.labels);
    }
    let knee = ik.column("knee_flex_r").unwrap();
    let (lo, hi) = knee
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(
        lo < 10.0 && (50.0..75.0).contains(&hi),
        "knee_flex_r {lo}..{hi}°"
    );
}

/// Reads a `.sto`'s `column` with its times.
fn sto_column(path: &Path, column: &str) -> Vec<(f64, f64)> {
    let t = genu_host::io::sto::read_sto(path).unwrap();
    let c = t.column(column).unwrap();
    t.time().iter().copied().zip(c.iter().copied()).collect()
}

#[test]
fn subject01_walk1_cli_knee_moment_agrees_with_opensim_inverse_dynamics() {
    let files = [
        "gait2392/subject01_walk1.trc",
        "gait2392/subject01_walk1_grf.mot",
        "gait2392/subject01_walk1_grf.xml",
        "gait2392/gait2392_thelen2003muscle.osim",
        "gait2392/gait2392_Scale_MarkerSet.xml",
        "gait2392/subject01_Setup_Scale.xml",
        "gait2392/subject01_static.trc",
        "gait2392/opensim_reference_subject01_walk1_id.sto",
    ];
    let Some(p) = files
        .iter()
        .map(|f| genu_host::io::data::require("cli_opensim_trial", f))
        .collect::<Option<Vec<PathBuf>>>()
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let j = json(
        genu()
            .arg("forces")
            .arg(&p[0])
            .arg("--grf")
            .arg(&p[1])
            .arg("--external-loads")
            .arg(&p[2])
            .arg("--osim")
            .arg(&p[3])
            .arg("--marker-set")
            .arg(&p[4])
            .arg("--scale-setup")
            .arg(&p[5])
            .arg("--knee")
            .arg("spp")
            .arg("--out")
            .arg(dir.path())
            .arg("--json"),
    );
    assert_eq!(j["frames"], 151);
    // The CLI's knee flexion moment (external, tibia frame: kfm_nm) against OpenSim's
    // knee_angle_r_moment (internal extension moment, the same sign) over the right stance, in
    // N·m/kg of the set-up's 72.6 kg, at OpenSim's table rows.
    let mass_kg = 72.6;
    let loads = std::fs::read_to_string(dir.path().join("subject01_walk1_knee_loads.csv")).unwrap();
    let rows: Vec<[f64; 3]> = loads
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            [v[0], v[1], v[7]]
        })
        .collect();
    let reference = sto_column(&p[7], "knee_angle_r_moment");
    let mut pairs = Vec::new();
    for (t, theirs) in reference {
        let Some(r) = rows.iter().find(|r| (r[0] - t).abs() < 2e-3) else {
            continue;
        };
        if r[1].is_finite() {
            pairs.push((r[2] / mass_kg, theirs / mass_kg));
        }
    }
    let n = pairs.len() as f64;
    let rms = (pairs.iter().map(|(a, b)| (a - b).powi(2)).sum::<f64>() / n).sqrt();
    let bias = pairs.iter().map(|(a, b)| a - b).sum::<f64>() / n;
    let (ma, mb) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let cov: f64 = pairs.iter().map(|(a, b)| (a - ma) * (b - mb)).sum();
    let va: f64 = pairs.iter().map(|(a, _)| (a - ma).powi(2)).sum();
    let vb: f64 = pairs.iter().map(|(_, b)| (b - mb).powi(2)).sum();
    let r = cov / (va * vb).sqrt();
    eprintln!(
        "subject01 walk1 through the CLI: knee moment vs OpenSim ID over {} stance rows: RMS \
         {rms:.3} N·m/kg (mean {bias:+.3}), r {r:.3}; {}",
        pairs.len(),
        peaks(&j)
    );
    assert!(pairs.len() >= 45, "{} stance rows", pairs.len());
    // inverse_dynamics_osim.rs's knee bounds over stance: RMS ≤ 0.2 N·m/kg, r ≥ 0.9.
    assert!(rms <= 0.2 && r >= 0.9, "RMS {rms}, r {r}");
}

#[test]
fn dm_end_to_end_with_its_own_contact_points() {
    let Some(p) = dm_files() else { return };
    let femur = genu_host::data_or_skip!("gc6-dm/Femoral_Component_contact.stl");
    let tibia = genu_host::data_or_skip!("gc6-dm/Tibial_Insert_contact.stl");
    let fluoro = genu_host::data_or_skip!("gc6-dm/Fluoroscopic_Gait_Data.sto");
    let dir = tempfile::tempdir().unwrap();
    let contact = dir.path().join("dm-contact.csv");
    common::succeeded(&common::contact(&femur, &tibia, &fluoro, &contact, &[]));
    let trajectory = dir.path().join("dm-trajectory.toml");
    json(
        genu()
            .arg("fit")
            .arg(&contact)
            .arg("--osim")
            .arg(&p[3])
            .arg("--out")
            .arg(&trajectory)
            .arg("--json"),
    );
    // In DM.osim's segments the tibial points sit below the knee centre (the shank SCS origin)
    // on the tibial plateau, medial at z < 0 and lateral at z > 0 (a right knee, Z to the
    // right): the implant is where the model puts it.
    let file = genu_host::contact_points::trajectory::read_toml(&trajectory).unwrap();
    let at = file.evaluate_m(0.2);
    let [mt, mf, lt, lf] = at.points_m;
    eprintln!(
        "DM trajectory at 0.2 rad in DM.osim's segments: medial tibia {mt:.4?} femur {mf:.4?}, \
         lateral tibia {lt:.4?} femur {lf:.4?} m"
    );
    assert!(mt[2] < -0.01 && lt[2] > 0.01, "{mt:?} {lt:?}");
    for q in [mt, lt, mf, lf] {
        assert!(q.iter().all(|c| c.abs() < 0.08), "{q:?} is not at the knee");
    }
    let j = json(&mut dm_forces(
        &p,
        dir.path(),
        &[
            "--mass-kg",
            "70",
            "--knee",
            "pcp",
            "--trajectory",
            trajectory.to_str().unwrap(),
            "--json",
        ],
    ));
    eprintln!(
        "DM og1 pcp (its own contact points): {}/{} stance frames solved; {}",
        j["contact"]["frames_solved"],
        j["contact"]["frames"],
        peaks(&j)
    );
    assert_dm_run(&j);
}

/// Each refusal: the exit code and what the message must say.
#[test]
fn bad_opensim_inputs_are_refused_with_clear_messages() {
    let Some(p) = dm_files() else { return };
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let dir = tempfile::tempdir().unwrap();
    let refused = |cmd: &mut std::process::Command, code: i32, words: &[&str]| {
        let err = fails(cmd);
        let out = cmd.output().unwrap();
        assert_eq!(out.status.code(), Some(code), "{err}");
        for w in words {
            assert!(err.contains(w), "'{w}' not in: {err}");
        }
    };
    let forces = |args: &[&dyn AsRef<std::ffi::OsStr>]| {
        let mut cmd = genu();
        cmd.arg("forces").arg("--out").arg(dir.path());
        for a in args {
            cmd.arg(a);
        }
        cmd
    };
    let (trc, grf, loads, osim, markers) = (&p[0], &p[1], &p[2], &p[3], &p[4]);
    // No --grf.
    refused(
        &mut forces(&[
            trc,
            &"--external-loads",
            loads,
            &"--osim",
            osim,
            &"--mass-kg",
            &"70",
        ]),
        2,
        &["needs --grf"],
    );
    // No --external-loads.
    refused(
        &mut forces(&[trc, &"--grf", grf, &"--osim", osim, &"--mass-kg", &"70"]),
        2,
        &["needs --external-loads"],
    );
    // No model.
    refused(
        &mut forces(&[
            trc,
            &"--grf",
            grf,
            &"--external-loads",
            loads,
            &"--mass-kg",
            &"70",
        ]),
        2,
        &["needs --osim"],
    );
    // No mass anywhere.
    refused(
        &mut forces(&[
            trc,
            &"--grf",
            grf,
            &"--external-loads",
            loads,
            &"--osim",
            osim,
            &"--marker-set",
            markers,
        ]),
        2,
        &["carries no body mass", "--mass-kg"],
    );
    // OpenSim arguments with a C3D trial.
    refused(
        &mut forces(&[&c3d, &"--grf", grf]),
        2,
        &["--grf is for an OpenSim-format trial"],
    );
    // A path-(a) marker set for a .trc.
    refused(
        &mut forces(&[
            trc,
            &"--grf",
            grf,
            &"--external-loads",
            loads,
            &"--osim",
            osim,
            &"--marker-set",
            &"grand-challenge",
            &"--mass-kg",
            &"70",
        ]),
        2,
        &["OpenSim marker set"],
    );
    // An ExternalLoads file naming a body the model lacks.
    let text = std::fs::read_to_string(loads).unwrap();
    let unknown = dir.path().join("unknown_body.xml");
    std::fs::write(&unknown, text.replacen("calcn_r", "calcaneus_r", 1)).unwrap();
    refused(
        &mut forces(&[
            trc,
            &"--grf",
            grf,
            &"--external-loads",
            &unknown,
            &"--osim",
            osim,
            &"--marker-set",
            markers,
            &"--mass-kg",
            &"70",
        ]),
        3,
        &[
            "unknown_body.xml",
            "'FP1'",
            "'calcaneus_r'",
            "DM.osim",
            "calcn_r",
        ],
    );
    // No force on the leg's foot.
    let left = dir.path().join("left_only.xml");
    std::fs::write(&left, text.replace("calcn_r", "calcn_l")).unwrap();
    refused(
        &mut forces(&[
            trc,
            &"--grf",
            grf,
            &"--external-loads",
            &left,
            &"--osim",
            osim,
            &"--marker-set",
            markers,
            &"--mass-kg",
            &"70",
        ]),
        3,
        &["no external force acts on the right foot", "calcn_l"],
    );
    // A table without the columns the ExternalLoads name.
    let fluoro = genu_host::data_or_skip!("gc6-dm/Fluoroscopic_Gait_Data.sto");
    refused(
        &mut forces(&[
            trc,
            &"--grf",
            &fluoro,
            &"--external-loads",
            loads,
            &"--osim",
            osim,
            &"--marker-set",
            markers,
            &"--mass-kg",
            &"70",
        ]),
        3,
        &[
            "Fluoroscopic_Gait_Data.sto",
            "no column 'ground_force_1_vx'",
        ],
    );
    // Nothing was written by any refused run.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}
