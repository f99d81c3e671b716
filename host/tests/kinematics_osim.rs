//! Path (b) end to end: an OpenSim model and its marker set → reference pose → multibody model →
//! multibody kinematic optimisation of a whole trial (skipped without the data).
//!
//! - DM: `DM_ngait_og1_new.trc` through `DM.osim` + `DM_markers.xml`.
//! - subject01: gait2392 scaled with `subject01_Setup_Scale.xml` and the static trial, markers
//!   placed with the set-up's weights, then `subject01_walk1.trc`, compared with OpenSim's own
//!   inverse kinematics of the same trial (the issue's ≤ 5° RMS on hip, knee, ankle flexion).
//!
//! # Angles compared with OpenSim
//! OpenSim reports its model's coordinates. To compare like with like, each segment's body frame
//! is followed through the trial: gait2392's body frames are parallel to the ground in its default
//! pose, the reference pose, so a segment's body orientation at a frame is
//! `R_body = R_scs · R_scs,refᵀ` (its SCS rotation relative to the reference). Then
//! - `hip_flexion_r` = the first (Z) angle of the Z-X-Y decomposition of `R_pelvisᵀ R_thigh`
//!   (gait2392's hip: rotations about z, x, y);
//! - `knee_angle_r` = the first angle of `R_thighᵀ R_shank` about z: OpenSim's sign, **negative
//!   in flexion**, i.e. `knee_angle_r = −knee flexion` of genu ([`genu_host::contact_points::pose`]);
//! - `ankle_angle_r` = the rotation about gait2392's talocrural axis `a` (in the tibia) of
//!   `R = R_shankᵀ R_foot`: a universal joint is `R = R_a(θ_a) R_s(θ_s)` with the subtalar axis
//!   `s` fixed in the foot, so `R s = R_a(θ_a) s` and `θ_a` is the angle about `a` from `s` to
//!   `R s`; positive in dorsiflexion, as in OpenSim.
#![cfg(test)]

use std::path::PathBuf;

use genu_host::Side;
use genu_host::contact_points::pose::knee_angles_deg;
use genu_host::io::data::require;
use genu_host::io::osim::markers::{MarkerSet, read_marker_set};
use genu_host::io::osim::scale::{read_scale_setup, scale_subject};
use genu_host::io::trc::{MarkerTable, read_trc};
use genu_host::msk::from_osim::from_osim;
use genu_host::msk::marker_placement::{place_markers, retain_markers};
use genu_host::msk::mko::{FrameStatus, Kinematics, MkoOptions, solve_trial};
use genu_host::msk::model::{KneeModel, Model};
use genu_host::msk::reference::{ReferencePose, SegmentKind};
use nalgebra::{DVector, Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

fn data(files: &[&str]) -> Option<Vec<PathBuf>> {
    files
        .iter()
        .map(|f| require("kinematics_osim", f))
        .collect()
}

/// The model markers the trial sees (in at least one frame), renamed to its labels, and the
/// reference pose of the leg. DM's static-only markers (knee and ankle) are never seen in gait.
fn reference(
    model: &genu_host::io::osim::Model,
    set: &MarkerSet,
    trial: &MarkerTable,
) -> ReferencePose {
    let (matched, _left_out) = set.matched_to(&trial.seen_labels());
    from_osim(model, &matched, Side::Right).unwrap()
}

/// Per segment: RMS marker residual over all frames (mm) and the number of markers.
fn segment_rms_mm(model: &Model, kin: &Kinematics) -> Vec<(SegmentKind, f64, usize)> {
    let kinds = [
        SegmentKind::Pelvis,
        SegmentKind::Thigh,
        SegmentKind::Shank,
        SegmentKind::Foot,
    ];
    kinds
        .iter()
        .enumerate()
        .map(|(i, k)| {
            let on = |m: usize| model.markers()[m].segment == i;
            let n = (0..model.markers().len()).filter(|&m| on(m)).count();
            (*k, 1000.0 * kin.marker_rms_over(on), n)
        })
        .collect()
}

fn solve(model: &Model, trial: &MarkerTable) -> Kinematics {
    solve_trial(
        model,
        &trial.markers().unwrap(),
        &MkoOptions::default(),
        |_| {},
    )
    .unwrap()
}

#[test]
fn dm_gait_trial_solves_every_frame_through_path_b() {
    let Some(paths) = data(&[
        "gc6-dm/DM.osim",
        "gc6-dm/DM_markers.xml",
        "gc6-dm/DM_ngait_og1_new.trc",
    ]) else {
        return;
    };
    let model = genu_host::io::osim::read(&paths[0]).unwrap();
    let set = read_marker_set(&paths[1]).unwrap();
    let trial = read_trc(&paths[2]).unwrap();
    let pose = reference(&model, &set, &trial);
    let msk = Model::from_reference(&pose, KneeModel::Spp).unwrap();
    let kin = solve(&msk, &trial);
    let per_segment = segment_rms_mm(&msk, &kin);
    let mean_rms_mm = 1000.0 * kin.marker_rms_m().iter().sum::<f64>() / kin.frames.len() as f64;
    eprintln!(
        "DM og1: {} of {} frames solved, max constraint residual {:.2e}, marker RMS mean {mean_rms_mm:.2} mm, per segment {per_segment:?}",
        kin.frames_solved(),
        kin.frames.len(),
        kin.max_constraint_residual()
    );
    assert_eq!(kin.frames.len(), 381);
    assert_eq!(kin.frames_solved(), kin.frames.len(), "every frame solves");
    assert!(kin.max_constraint_residual() <= 1e-9);
    // The SPP knee is generic (Feikes 2003), not DM's: residuals of about a centimetre.
    for (kind, rms_mm, n) in &per_segment {
        assert!(*n >= 3 && rms_mm.is_finite(), "{kind:?}");
        if *kind != SegmentKind::Thigh {
            assert!(*rms_mm < 15.0, "{kind:?}: {rms_mm} mm");
        }
    }
    // The thigh's 4 cm come from the marker set, not the solver: DM_markers.xml puts
    // R.Thigh.Lateral 0.194 m from R.Thigh.Superior, the trial 0.124 m (a marker moved, or
    // misnamed, between the model's static session and this trial). No rigid thigh fits both.
    let thigh_marker = |n: &str| {
        let m = set.marker(n).unwrap();
        Vector3::from(m.location_m)
    };
    let model_m = (thigh_marker("R.Thigh.Lateral") - thigh_marker("R.Thigh.Superior")).norm();
    let first = |n: &str| Vector3::from(trial.position(0, trial.marker_index(n).unwrap()).unwrap());
    let trial_m = (first("R_Thigh_Lateral") - first("R_Thigh_Superior")).norm() / 1000.0;
    assert!(model_m - trial_m > 0.05, "{model_m} vs {trial_m}");
    assert!(per_segment[1].1 < 45.0, "thigh: {} mm", per_segment[1].1);
}

/// gait2392's body orientation of each segment (module docs) at `q`.
fn body_rotations(model: &Model, q: &DVector<f64>) -> [Rotation3<f64>; 4] {
    let reference = model.reference_q();
    [0, 1, 2, 3].map(|i| {
        let now = model.segment_frame(q, i).unwrap().rotation;
        let rest = model.segment_frame(&reference, i).unwrap().rotation;
        (now * rest.inverse()).to_rotation_matrix()
    })
}

/// The Z angle (deg) of the Z-X-Y decomposition of `r` (proximal → distal).
fn z_angle_deg(r: &Rotation3<f64>) -> f64 {
    // knee_angles_deg takes femur_to_tibia = (R_prox^T R_dist)^-1 and returns −α as flexion.
    let femur_to_tibia = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_rotation_matrix(&r.inverse()),
    );
    -knee_angles_deg(&femur_to_tibia).flexion_deg
}

/// The angle (deg) about `a` from `s` to `r s`.
fn angle_about_deg(r: &Rotation3<f64>, a: &Vector3<f64>, s: &Vector3<f64>) -> f64 {
    let a = a.normalize();
    let p = |v: Vector3<f64>| v - a * a.dot(&v);
    let (from, to) = (p(*s), p(r * s));
    from.cross(&to).dot(&a).atan2(from.dot(&to)).to_degrees()
}

#[test]
fn subject01_walk1_angles_agree_with_opensim_inverse_kinematics() {
    let Some(paths) = data(&[
        "gait2392/subject01_Setup_Scale.xml",
        "gait2392/gait2392_thelen2003muscle.osim",
        "gait2392/gait2392_Scale_MarkerSet.xml",
        "gait2392/subject01_static.trc",
        "gait2392/subject01_walk1.trc",
        "gait2392/opensim_reference_subject01_walk1_ik.mot",
    ]) else {
        return;
    };
    let setup = read_scale_setup(&paths[0]).unwrap();
    let generic = genu_host::io::osim::read(&paths[1]).unwrap();
    let generic_markers = read_marker_set(&paths[2]).unwrap();
    let static_trial = read_trc(&paths[3]).unwrap();
    let scaled = scale_subject(&setup, &generic, &generic_markers, &static_trial).unwrap();
    // Marker placement on the static trial's 1–2 s (the setup's MarkerPlacer time range), with
    // every marker the static trial sees (knee and ankle markers too), then the walk's markers.
    let static_reference = reference(&scaled.model, &scaled.markers, &static_trial);
    let frames: Vec<usize> = (0..static_trial.n_frames())
        .filter(|&f| (1.0 - 1e-9..=2.0 + 1e-9).contains(&static_trial.time_s[f]))
        .collect();
    let placed = place_markers(
        &static_reference,
        KneeModel::Spp,
        &setup.marker_weights,
        &static_trial.markers().unwrap(),
        "subject01_static.trc",
        frames[0]..frames[frames.len() - 1] + 1,
        &|l| scaled.markers.marker(l).is_some_and(|m| m.fixed),
    )
    .unwrap();
    let walk = read_trc(&paths[4]).unwrap();
    let mut pose = placed.reference.clone();
    let walk_seen = walk.seen_labels();
    retain_markers(&mut pose, |l| walk_seen.iter().any(|w| w == l));
    let ik = genu_host::io::sto::read_sto(&paths[5]).unwrap();
    let axis = |joint: &str| {
        let j = scaled.model.joint(joint).unwrap();
        Vector3::from(j.spatial_transform.as_ref().unwrap().rotations[0].axis)
    };
    let (a, s) = (axis("ankle_r"), axis("subtalar_r"));
    eprintln!(
        "subject01 static: RMS before placement {:.1} mm, largest move {:.1} mm",
        1000.0 * placed.static_rms_m,
        1000.0 * placed.moved_m.iter().fold(0.0f64, |m, (_, d)| m.max(*d))
    );
    // The walk's IK with the set-up's weights (OpenSim's IK of this trial weighs landmarks above
    // clusters too; its own IK set-up is not in the data), and unweighted for comparison.
    // Measured (hip, knee, ankle flexion; plain RMS): weighted 3.35°, 4.85°, 3.51°; unweighted
    // 4.19°, 3.56°, 3.08°. Before the weights (unweighted placement and IK): 12.24°, 8.24°,
    // 4.59°, nearly all a constant offset (−11.9°, +8.1°, −4.3°) from the static pose.
    for (label, weights) in [
        ("set-up weights", setup.marker_weights.clone()),
        ("unweighted", Vec::new()),
    ] {
        let mut msk = Model::from_reference(&pose, KneeModel::Spp).unwrap();
        msk.set_marker_weights(&weights).unwrap();
        let kin = solve(&msk, &walk);
        assert_eq!(kin.frames_solved(), walk.n_frames());
        assert!(
            kin.frames
                .iter()
                .all(|f| f.status == FrameStatus::Converged)
        );
        assert!(kin.max_constraint_residual() <= 1e-9);
        let (rms, bias, centred) = against_opensim(&msk, &kin, &walk, &ik, &a, &s);
        let per_segment = segment_rms_mm(&msk, &kin);
        eprintln!(
            "subject01 walk1 IK {label}: RMS vs OpenSim IK (hip flexion, knee, ankle): {rms:.2?}°, mean offsets {bias:.2?}°, RMS about the offsets {centred:.2?}°; marker RMS per segment {per_segment:?}"
        );
        for (k, name) in ["hip", "knee", "ankle"].iter().enumerate() {
            // The bound.
            assert!(rms[k] <= 5.0, "{label}, {name}: {}°", rms[k]);
        }
    }
}

/// The RMS difference (deg) of (hip flexion, knee, ankle) from OpenSim's IK table over the
/// trial's frames the table has, with its mean (offset) and the RMS about it.
fn against_opensim(
    msk: &Model,
    kin: &Kinematics,
    walk: &MarkerTable,
    ik: &genu_host::io::sto::Table,
    a: &Vector3<f64>,
    s: &Vector3<f64>,
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    // An old SIMM header without `inDegrees`: the angles are in degrees (knee to −70).
    let (time, hip, knee, ankle) = (
        ik.time(),
        ik.column("hip_flexion_r").unwrap(),
        ik.column("knee_angle_r").unwrap(),
        ik.column("ankle_angle_r").unwrap(),
    );
    let mut sq = [0.0f64; 3];
    let mut bias = [0.0f64; 3];
    let mut n = 0;
    for (f, frame) in kin.frames.iter().enumerate() {
        let t = walk.time_s[f];
        // OpenSim's table runs 0.5–4.0 s; its rows up to 2.5 s are this trial's frames (its
        // marker columns equal the TRC's there), later rows come from a longer recording.
        let Some(row) = time.iter().position(|x| (x - t).abs() < 1e-6) else {
            continue;
        };
        let [pelvis, thigh, shank, foot] = body_rotations(msk, &frame.q);
        let ours = [
            z_angle_deg(&(pelvis.inverse() * thigh)),
            z_angle_deg(&(thigh.inverse() * shank)),
            angle_about_deg(&(shank.inverse() * foot), a, s),
        ];
        for (k, (o, r)) in ours
            .iter()
            .zip([hip[row], knee[row], ankle[row]])
            .enumerate()
        {
            sq[k] += (o - r).powi(2);
            bias[k] += o - r;
        }
        n += 1;
    }
    assert_eq!(n, 121, "0.5–2.5 s at 60 Hz");
    let rms = sq.map(|s| (s / n as f64).sqrt());
    let bias = bias.map(|b| b / n as f64);
    let centred = [0, 1, 2].map(|k| (rms[k].powi(2) - bias[k].powi(2)).max(0.0).sqrt());
    (rms, bias, centred)
}
