//! Peer comparison (issue 5): subject01 walk1's right knee flexion and hip moments by genu's
//! inverse dynamics against OpenSim's (`opensim_reference_subject01_walk1_id.sto`), in N·m/kg.
//!
//! # Pipeline
//! 1. Kinematics, path (b), as `kinematics_osim.rs` and `genu forces … --scale-setup`
//!    ([`genu_host::msk::osim_leg::OsimLeg::scaled`]): gait2392 scaled to subject01, markers
//!    placed on the static trial, multibody kinematic optimisation of the walk (SPP knee).
//! 2. Consistent `Q̇`, `Q̈` at 6 Hz ([`genu_host::msk::derivatives`]), OpenSim's tutorial
//!    cutoff for the coordinates in its ID.
//! 3. Ground reaction: `subject01_walk1_grf.xml` says which columns of the `.mot` act on
//!    `calcn_r` (in the ground); low-passed at the same 6 Hz, CoP and free moment recomputed
//!    ([`genu_host::io::osim::external_loads`]); applied at the frames where the raw vertical force
//!    exceeds 20 N (the right stance, 0.618–1.410 s).
//! 4. Newton–Euler foot → shank → thigh ([`genu_host::msk::newton_euler::chain_wrenches`]),
//!    gravity of the model (−9.80665 m/s² along Y), segment inertia of Dumas, Chèze & Verriest
//!    2007 (male table) scaled to 72.6 kg and the model's segment lengths, or gait2392's own
//!    scaled bodies (femur, tibia, and talus + calcaneus + toes as the rigid foot).
//! 5. The knee and hip loads as gait2392's generalised forces
//!    ([`genu_host::io::osim::generalised_forces`]): the body frames follow the segments
//!    (`R_body = R_scs R_scs,refᵀ R_body,ref`, the reference being the model's default pose
//!    from which path (b) built the segments), the coordinates come from the relative
//!    orientation of the joint frames, and the knee includes the work of the knee force along
//!    the spline-driven tibial translation.
#![cfg(test)]

use std::path::PathBuf;

use genu_host::Side;
use genu_host::io::data::require;
use genu_host::io::osim::external_loads::{filtered_wrenches, read_external_loads, table_rate_hz};
use genu_host::io::osim::generalised_forces::{
    child_frame_in_ground, coordinate_values, generalised_forces, parent_frame_in_ground,
};
use genu_host::io::osim::kinematics::default_pose;
use genu_host::io::osim::scale::read_scale_setup;
use genu_host::io::trc::read_trc;
use genu_host::io::trial::Wrench;
use genu_host::msk::InertialParameters;
use genu_host::msk::MskError;
use genu_host::msk::derivatives::{DerivativeConfig, consistent_derivatives};
use genu_host::msk::mko::{MkoOptions, solve_trial};
use genu_host::msk::model::{KneeModel, Model};
use genu_host::msk::newton_euler::{SegmentMotion, chain_wrenches};
use genu_host::msk::osim_leg::OsimLeg;
use genu_host::msk::reference::SegmentKind;
use genu_host::msk::segment::Q;
use genu_host::msk::segment_inertia::{Sex, composite, dumas2007, in_scs};
use nalgebra::{DVector, Matrix3, Rotation3, Vector3};

const CUTOFF_HZ: f64 = 6.0;
const THRESHOLD_N: f64 = 20.0;
const MOMENTS: [&str; 4] = [
    "knee_angle_r_moment",
    "hip_flexion_r_moment",
    "hip_adduction_r_moment",
    "hip_rotation_r_moment",
];

/// An OpenSim body's inertia matrix from `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`.
fn inertia_matrix(i: [f64; 6]) -> Matrix3<f64> {
    Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2])
}

/// RMS and mean of `a − b`.
fn rms_bias(pairs: &[(f64, f64)]) -> (f64, f64) {
    let n = pairs.len() as f64;
    let rms = (pairs.iter().map(|(a, b)| (a - b).powi(2)).sum::<f64>() / n).sqrt();
    let bias = pairs.iter().map(|(a, b)| a - b).sum::<f64>() / n;
    (rms, bias)
}

/// Per moment ([`MOMENTS`]): (genu, OpenSim) pairs in N·m/kg, and whether the frame is in stance.
type Series = Vec<([f64; 4], [f64; 4], bool)>;

#[test]
fn subject01_walk1_moments_agree_with_opensim_inverse_dynamics() {
    let files = [
        "gait2392/subject01_Setup_Scale.xml",
        "gait2392/gait2392_thelen2003muscle.osim",
        "gait2392/gait2392_Scale_MarkerSet.xml",
        "gait2392/subject01_static.trc",
        "gait2392/subject01_walk1.trc",
        "gait2392/subject01_walk1_grf.xml",
        "gait2392/opensim_reference_subject01_walk1_id.sto",
    ];
    let Some(paths) = files
        .iter()
        .map(|f| require("inverse_dynamics_osim", f))
        .collect::<Option<Vec<PathBuf>>>()
    else {
        return;
    };
    let setup = read_scale_setup(&paths[0]).unwrap();
    let generic = genu_host::io::osim::read(&paths[1]).unwrap();
    let generic_markers = genu_host::io::osim::markers::read_marker_set(&paths[2]).unwrap();
    let walk = read_trc(&paths[4]).unwrap();
    // The walk's leg as `genu forces subject01_walk1.trc --scale-setup …` builds it: gait2392
    // scaled to the static trial (paths[3], named by the set-up), markers placed on its 1–2 s
    // with the set-up's weights, then those the walk sees.
    let leg = OsimLeg::scaled(
        &setup,
        &generic,
        &generic_markers,
        &walk.seen_labels(),
        Side::Right,
    )
    .unwrap();
    let osim = &leg.model;
    let body_mass_kg = leg.body_mass_kg.unwrap();
    assert!((body_mass_kg - 72.6).abs() < 1e-9);
    let msk = Model::from_reference(&leg.pose, KneeModel::Spp).unwrap();
    let kin = solve_trial(
        &msk,
        &walk.markers().unwrap(),
        &MkoOptions::default(),
        |_| {},
    )
    .unwrap();
    assert_eq!(kin.frames_solved(), walk.n_frames());
    let q: Vec<DVector<f64>> = kin.frames.iter().map(|f| f.q.clone()).collect();
    let derivatives = consistent_derivatives(
        &q,
        walk.rate_hz,
        &DerivativeConfig {
            cutoff_hz: Some(CUTOFF_HZ),
        },
        |x| {
            let flexion = msk.knee_flexion_rad(x).map_err(|_| MskError::DegenerateQ {
                reason: "knee flexion undefined",
            })?;
            msk.constraints(flexion).jacobian(x)
        },
    )
    .unwrap();

    // The right foot's ground reaction, in the ground, filtered like the coordinates.
    let loads = read_external_loads(&paths[5]).unwrap();
    let right = loads.on_body("calcn_r").unwrap();
    let grf_path = loads.datafile_path().unwrap();
    let grf = genu_host::io::sto::read_sto(&grf_path).unwrap();
    let raw = right.wrenches(&grf, &paths[5], &grf_path).unwrap();
    let grf_rate_hz = table_rate_hz(&grf, &grf_path).unwrap();
    let gravity = Vector3::from(osim.gravity_m_s2);
    let up = -gravity.normalize();
    let filtered = filtered_wrenches(
        &raw,
        up,
        grf_rate_hz,
        Some(CUTOFF_HZ),
        THRESHOLD_N,
        &grf_path,
        &right.name,
    )
    .unwrap();
    let grf_row = |t: f64| {
        let row = (t * grf_rate_hz).round() as usize;
        assert!((grf.time()[row] - t).abs() < 1e-3, "GRF row for {t} s");
        row
    };

    // Reference orientations: path (b) built the segments in the model's default pose.
    let default = default_pose(osim).unwrap();
    let reference_q = msk.reference_q();
    let [pelvis_i, thigh_i, shank_i, foot_i] = [
        SegmentKind::Pelvis,
        SegmentKind::Thigh,
        SegmentKind::Shank,
        SegmentKind::Foot,
    ]
    .map(|k| msk.segment_index(k));
    let scs_ref = |i: usize| msk.segment_frame(&reference_q, i).unwrap();
    let body_ref = |b: &str| default.ground_from_body(b).unwrap();
    // The hip and knee centres are the femur and tibia origins (the joints' child frames).
    assert!(
        (scs_ref(thigh_i).translation.vector - body_ref("femur_r").translation.vector).norm()
            < 1e-9
    );
    assert!(
        (scs_ref(shank_i).translation.vector - body_ref("tibia_r").translation.vector).norm()
            < 1e-9
    );
    let body_rotation = |qf: &DVector<f64>, i: usize, b: &str| -> Rotation3<f64> {
        let now = msk.segment_frame(qf, i).unwrap().rotation;
        (now * scs_ref(i).rotation.inverse() * body_ref(b).rotation).to_rotation_matrix()
    };

    // Inertias: Dumas 2007, or gait2392's scaled bodies in the segments' SCS.
    let params = msk.parameters();
    let dumas = [
        (foot_i, SegmentKind::Foot),
        (shank_i, SegmentKind::Shank),
        (thigh_i, SegmentKind::Thigh),
    ]
    .map(|(i, k)| {
        dumas2007(
            k,
            Sex::Male,
            Side::Right,
            body_mass_kg,
            params[i].length_m(),
        )
        .unwrap()
    });
    let osim_body = |i: usize, b: &str| {
        let body = osim.body(b).unwrap();
        let scs_from_body = scs_ref(i).inverse() * body_ref(b);
        in_scs(
            body.mass_kg,
            &Vector3::from(body.mass_center_m),
            &inertia_matrix(body.inertia_kg_m2),
            &scs_from_body,
        )
        .unwrap()
    };
    let opensim = [
        composite(&["talus_r", "calcn_r", "toes_r"].map(|b| osim_body(foot_i, b))).unwrap(),
        osim_body(shank_i, "tibia_r"),
        osim_body(thigh_i, "femur_r"),
    ];
    for (name, set) in [("Dumas 2007", &dumas), ("gait2392", &opensim)] {
        eprintln!(
            "{name}: foot, shank, thigh masses {:.2?} kg, CoM (SCS) {:.3?} m",
            set.map(|p| p.mass_kg()),
            set.map(|p| <[f64; 3]>::from(p.com_scs_m()))
        );
    }

    let hip = osim.joint("hip_r").unwrap();
    let knee = osim.joint("knee_r").unwrap();
    let id = genu_host::io::sto::read_sto(&paths[6]).unwrap();
    let reference: Vec<&[f64]> = MOMENTS.iter().map(|m| id.column(m).unwrap()).collect();
    // OpenSim's tutorial applies the plate data unfiltered: a third run separates that choice.
    let unfiltered = filtered_wrenches(
        &raw,
        up,
        grf_rate_hz,
        None,
        THRESHOLD_N,
        &grf_path,
        &right.name,
    )
    .unwrap();
    let mut runs: Vec<(&str, Series)> = Vec::new();
    for (name, inertia, ground_reaction) in [
        ("Dumas 2007", &dumas, &filtered),
        ("gait2392 bodies", &opensim, &filtered),
        ("Dumas, raw GRF", &dumas, &unfiltered),
    ] {
        let mut series: Series = Vec::new();
        for (row, &t) in id.time().iter().enumerate() {
            let frame = (t * walk.rate_hz).round() as usize;
            assert!((walk.time_s[frame] - t).abs() < 2e-3, "{t} s");
            let qf = &q[frame];
            let seg = |v: &DVector<f64>, i: usize| Q::of_model(v, i).unwrap();
            let (dq, ddq) = (&derivatives.q_dot[frame], &derivatives.q_ddot[frame]);
            let qs: Vec<[Q; 3]> = [foot_i, shank_i, thigh_i]
                .iter()
                .map(|&i| [seg(qf, i), seg(dq, i), seg(ddq, i)])
                .collect();
            let chain: Vec<SegmentMotion<'_>> = qs
                .iter()
                .zip([foot_i, shank_i, thigh_i])
                .zip(inertia.iter())
                .map(
                    |((s, i), inertia): ((&[Q; 3], usize), &InertialParameters)| SegmentMotion {
                        q: &s[0],
                        q_dot: &s[1],
                        q_ddot: &s[2],
                        params: &params[i],
                        inertia,
                    },
                )
                .collect();
            let g_row = grf_row(t);
            let in_stance = raw[g_row].force_n.dot(&up) > THRESHOLD_N;
            let ground: Option<Wrench> = if in_stance {
                ground_reaction[g_row]
            } else {
                None
            };
            let w = chain_wrenches(&chain, ground.as_slice(), &gravity).unwrap();
            let (knee_w, hip_w) = (w[1], w[2]);

            let r_pelvis = body_rotation(qf, pelvis_i, "pelvis");
            let r_femur = body_rotation(qf, thigh_i, "femur_r");
            let r_tibia = body_rotation(qf, shank_i, "tibia_r");
            let tau = |joint: &genu_host::io::osim::Joint,
                       parent: &Rotation3<f64>,
                       child: &Rotation3<f64>,
                       wrench: &Wrench| {
                let pf = parent_frame_in_ground(joint, parent);
                let cf = child_frame_in_ground(joint, child);
                let (values, _) = coordinate_values(joint, &(pf.inverse() * cf)).unwrap();
                let value_of = |c: &str| {
                    joint
                        .coordinates
                        .iter()
                        .position(|k| k.name == c)
                        .map(|j| values[j])
                };
                generalised_forces(joint, &pf, &value_of, &wrench.force_n, &wrench.moment_nm)
                    .unwrap()
            };
            let k = tau(knee, &r_femur, &r_tibia, &knee_w);
            let h = tau(hip, &r_pelvis, &r_femur, &hip_w);
            let ours = [k[0], h[0], h[1], h[2]].map(|x| x / body_mass_kg);
            let theirs = [0, 1, 2, 3].map(|m| reference[m][row] / body_mass_kg);
            series.push((ours, theirs, in_stance));
        }
        runs.push((name, series));
    }

    // Per run and moment: RMS over the stance and over the whole 0.4–1.6 s, Pearson r over the
    // stance, and the RMS over 0.5–1.6 s (the span of OpenSim's own IK of this trial).
    let mut table = Vec::new();
    for (name, series) in &runs {
        for (m, moment) in MOMENTS.iter().enumerate() {
            let pairs = |keep: &dyn Fn(usize, bool) -> bool| -> Vec<(f64, f64)> {
                series
                    .iter()
                    .enumerate()
                    .filter(|(i, s)| keep(*i, s.2))
                    .map(|(_, s)| (s.0[m], s.1[m]))
                    .collect()
            };
            let stance_pairs = pairs(&|_, stance| stance);
            let (stance, stance_bias) = rms_bias(&stance_pairs);
            let (whole, whole_bias) = rms_bias(&pairs(&|_, _| true));
            let (late, _) = rms_bias(&pairs(&|i, _| id.time()[i] >= 0.5 - 1e-3));
            let r = pearson(&stance_pairs);
            eprintln!(
                "{name:>16} {moment:>23}: RMS stance {stance:.3} N·m/kg (mean {stance_bias:+.3}, r {r:.3}), \
                 0.4–1.6 s {whole:.3} (mean {whole_bias:+.3}), 0.5–1.6 s {late:.3}"
            );
            table.push((*name, *moment, stance, whole, r));
        }
    }
    let stance_frames = runs[0].1.iter().filter(|s| s.2).count();
    eprintln!(
        "{} frames of OpenSim's table, {stance_frames} in the right stance",
        runs[0].1.len()
    );
    assert_eq!((runs[0].1.len(), stance_frames), (73, 47));
    // Bounds (N·m/kg), for genu's own choices (Dumas 2007, filtered GRF) and with gait2392's
    // inertias. Stance: peer models differ by about 0.1–0.2 N·m/kg in knee and hip flexion
    // (measured 0.137 and 0.135 with Dumas, 0.125 and 0.164 with gait2392's bodies); the
    // frontal and transverse moments are smaller, so are their differences (0.08, 0.03).
    // Whole window: the hip flexion difference (0.25) comes from OpenSim's first 0.1 s, late
    // swing, where its table has a hip flexor moment of up to 0.73 N·m/kg and a knee extensor
    // one of 0.34 while the swing leg is being decelerated (genu: about −0.1 for both): the
    // start of its filtered range, before its own IK of the trial begins (0.5 s). Over
    // 0.5–1.6 s the hip flexion RMS is 0.136.
    // The rest, a knee moment 0.12 N·m/kg more flexing than OpenSim's through stance (r 0.99),
    // is kinematic: genu's SPP knee and marker placement put the knee 8° straighter and the hip
    // 12° less flexed than OpenSim's IK (`kinematics_osim.rs`), which moves the knee centre
    // relative to the ground reaction (0.12 N·m/kg is 12 mm at body weight). The inertias
    // (gait2392's foot is 1.51 kg, Dumas's 0.87 kg) and filtering the plate data change the
    // stance RMS by 0.03 N·m/kg at most.
    for (name, moment, stance, whole, r) in table {
        if name == "Dumas, raw GRF" {
            continue;
        }
        let (stance_max, whole_max, r_min) = match moment {
            "knee_angle_r_moment" => (0.2, 0.2, 0.9),
            "hip_flexion_r_moment" => (0.2, 0.3, 0.9),
            "hip_adduction_r_moment" => (0.12, 0.15, 0.9),
            _ => (0.06, 0.06, 0.8),
        };
        assert!(
            stance <= stance_max && whole <= whole_max && r >= r_min,
            "{name} {moment}: stance {stance}, whole {whole}, r {r}"
        );
    }
}

/// Pearson's correlation of the pairs.
fn pearson(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (ma, mb) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let cov: f64 = pairs.iter().map(|(a, b)| (a - ma) * (b - mb)).sum();
    let va: f64 = pairs.iter().map(|(a, _)| (a - ma).powi(2)).sum();
    let vb: f64 = pairs.iter().map(|(_, b)| (b - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}
