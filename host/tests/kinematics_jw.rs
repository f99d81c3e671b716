//! Path (a) end to end on JW's `jw_ngait_og3.c3d`, right leg, contact-point (LCP) knee: every
//! frame solved with constraint residual ≤ 1e-9, marker RMS per segment reported (≤ 10 mm
//! expected), knee flexion against the implant's goniometer (`GON`): r ≥ 0.95 and the peak swing
//! flexion within ±8° (skipped without the data). Run in release: `cargo test --release`.
#![cfg(test)]

use genu_core::contact::LCP;
use genu_host::Side;
use genu_host::io::c3d::read_c3d;
use genu_host::io::implant::read_implant_csv;
use genu_host::msk::angles::leg_angles;
use genu_host::msk::from_markers::{MarkerLabels, reference_from_markers};
use genu_host::msk::interpolation::{natural_point, point_m};
use genu_host::msk::mko::{FrameStatus, MkoOptions, solve_trial};
use genu_host::msk::model::{KneeModel, Model};
use genu_host::msk::segment::Q;

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn jw_og3_right_leg_kinematics() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let csv = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3_knee_forces.csv");
    let trial = read_c3d(&c3d).unwrap();
    let (pose, report) = reference_from_markers(
        &trial.markers,
        &MarkerLabels::grand_challenge(Side::Right),
        Side::Right,
    )
    .unwrap();
    eprintln!("path (a): {report:?}");
    let model = Model::from_reference(&pose, KneeModel::ContactPoints(LCP)).unwrap();
    let k = solve_trial(&model, &trial.markers, &MkoOptions::default(), |_| {}).unwrap();
    let iterations: usize = k.frames.iter().map(|f| f.iterations).sum();
    let outer: usize = k.frames.iter().map(|f| f.flexion_iterations).sum();
    eprintln!(
        "frames {} solved {} max residual {:e}, Newton iterations {iterations}, outer {outer}",
        k.frames.len(),
        k.frames_solved(),
        k.max_constraint_residual()
    );
    for (f, frame) in k.frames.iter().enumerate() {
        assert_eq!(frame.status, FrameStatus::Converged, "frame {f}");
        assert!(
            frame.constraint_residual <= 1e-9,
            "frame {f}: {}",
            frame.constraint_residual
        );
    }
    for (s, name) in ["pelvis", "thigh", "shank", "foot"].iter().enumerate() {
        let rms = k.marker_rms_over(|i| model.markers()[i].segment == s);
        eprintln!("marker RMS {name}: {:.2} mm", rms * 1e3);
        assert!(rms <= 0.025, "{name}: {rms}");
    }
    let flexion: Vec<f64> = k
        .frames
        .iter()
        .map(|f| leg_angles(&model, &f.q).unwrap().knee.flexion_deg)
        .collect();
    let implant = read_implant_csv(&csv).unwrap();
    let (mut ours, mut gon) = (Vec::new(), Vec::new());
    for (f, flex) in flexion.iter().enumerate() {
        let t = trial.frame_time_s(f);
        if let Some(row) = implant
            .time_s
            .iter()
            .position(|ti| (ti - t).abs() < 0.5 / 120.0)
            && implant.goniometer_deg[row].is_finite()
        {
            ours.push(*flex);
            gon.push(implant.goniometer_deg[row]);
        }
    }
    let r = pearson(&ours, &gon);
    let peak = ours.iter().copied().fold(f64::MIN, f64::max);
    let peak_gon = gon.iter().copied().fold(f64::MIN, f64::max);
    eprintln!(
        "r = {r:.4} over {} frames; peak flexion {peak:.1}° vs GON {peak_gon:.1}°",
        ours.len()
    );
    assert!(r >= 0.95, "r = {r}");
    assert!((peak - peak_gon).abs() <= 8.0, "peak {peak} vs {peak_gon}");
}

/// Why the thigh and shank residuals exceed the 10 mm: the floor any joint model can
/// reach is each segment's own rigid fit of its reference markers to the frame's markers (no
/// joints at all). The MKO's per-segment RMS is compared with it, for the contact-point (LCP)
/// and the sphere-on-plane knee.
///
/// Measured (mm, pelvis / thigh / shank / foot): floor 2.06 / 3.22 / 1.02 / 3.43; LCP 9.45 /
/// 17.11 / 17.33 / 7.66; SPP 9.99 / 17.44 / 17.95 / 8.68. The clusters are rigid (floor ≤ 3.4
/// mm), so the excess comes from the joints: with the rigid fits, the pelvis's and the thigh's
/// copies of the hip centre are 19.0 mm apart (RMS over frames), the knee's 8.1 mm, the
/// ankle's 7.0 mm. Even the best centre fixed in both pelvis and thigh (SCoRE on the same fits)
/// leaves 14.1 mm: the thigh cluster slides on the femur (soft-tissue artefact, largest at the
/// thigh), which no joint model removes. The knee model changes little (LCP and SPP within
/// 0.6 mm). So this is the data, not a genu error; the regression hip (not SCoRE, 21.9 mm
/// away and poorly determined by level gait) is kept.
#[test]
fn jw_og3_segment_residuals_against_the_rigid_fit_floor() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let trial = read_c3d(&c3d).unwrap();
    let (pose, _) = reference_from_markers(
        &trial.markers,
        &MarkerLabels::grand_challenge(Side::Right),
        Side::Right,
    )
    .unwrap();
    let names = ["pelvis", "thigh", "shank", "foot"];
    let lcp = Model::from_reference(&pose, KneeModel::ContactPoints(LCP)).unwrap();
    let map = genu_host::msk::mko::marker_map(&lcp, &trial.markers).unwrap();
    // Floor: per frame and segment, the rigid fit's residuals. With the same fits, how far
    // apart the two segments of each joint carry its centre (hip: the pelvis's copy and the
    // thigh's r_P; knee: thigh r_D and shank r_P; ankle: shank r_D and foot r_P).
    let (mut sq, mut count) = ([0.0f64; 4], [0usize; 4]);
    let mut gap_sq = [0.0f64; 3];
    let (mut pelvis_frames, mut thigh_frames) = (Vec::new(), Vec::new());
    let reference_q = lcp.reference_q();
    let seg = |q: &nalgebra::DVector<f64>, i| Q::of_model(q, i).unwrap();
    let hip_in_pelvis =
        natural_point(&seg(&reference_q, 0), &seg(&reference_q, 1).r_p_m()).unwrap();
    for f in 0..trial.markers.frame_count {
        let positions: Vec<Option<nalgebra::Vector3<f64>>> = map
            .iter()
            .map(|&i| trial.markers.get(f, i).map(nalgebra::Vector3::from))
            .collect();
        let segments = lcp.initial_segment_q(&positions);
        let segments: Vec<_> = segments.into_iter().map(Option::unwrap).collect();
        let q = genu_host::msk::segment::stack(&segments);
        let (phi_m, _) = lcp.marker_phi(&q, &positions).unwrap();
        let gaps = [
            point_m(&seg(&q, 0), &hip_in_pelvis) - seg(&q, 1).r_p_m(),
            seg(&q, 1).r_d_m() - seg(&q, 2).r_p_m(),
            seg(&q, 2).r_d_m() - seg(&q, 3).r_p_m(),
        ];
        pelvis_frames.push(lcp.segment_frame(&q, 0).unwrap());
        thigh_frames.push(lcp.segment_frame(&q, 1).unwrap());
        for (g, d) in gap_sq.iter_mut().zip(gaps) {
            *g += d.norm_squared();
        }
        for (i, (m, p)) in lcp.markers().iter().zip(&positions).enumerate() {
            if p.is_some() {
                sq[m.segment] += phi_m.fixed_rows::<3>(3 * i).norm_squared();
                count[m.segment] += 1;
            }
        }
    }
    let floor_mm: Vec<f64> = (0..4)
        .map(|s| 1e3 * (sq[s] / count[s] as f64).sqrt())
        .collect();
    let frames = trial.markers.frame_count as f64;
    let gap_mm = gap_sq.map(|g| 1e3 * (g / frames).sqrt());
    eprintln!(
        "rigid fits: RMS gap between the segments' copies of the hip, knee, ankle centres {gap_mm:.1?} mm"
    );
    // The best any hip centre fixed in both segments can do (SCoRE on the same fits).
    let score = genu_host::msk::joint_centre::score(&pelvis_frames, &thigh_frames).unwrap();
    eprintln!(
        "SCoRE hip between the rigid fits: gap {:.1} mm (rank {}), {:.1} mm from the regression's centre",
        1e3 * score.residual_rms_m,
        score.rank,
        1e3 * (pelvis_frames[0] * nalgebra::Point3::from(score.centre_a_m)
            - nalgebra::Point3::from(point_m(&seg(&reference_q, 0), &hip_in_pelvis)))
        .norm()
    );
    assert!(1e3 * score.residual_rms_m <= gap_mm[0] + 1e-9);
    for (knee, model) in [
        ("LCP", lcp.clone()),
        ("SPP", Model::from_reference(&pose, KneeModel::Spp).unwrap()),
    ] {
        let k = solve_trial(&model, &trial.markers, &MkoOptions::default(), |_| {}).unwrap();
        assert_eq!(k.frames_solved(), k.frames.len(), "{knee}");
        for (s, name) in names.iter().enumerate() {
            let rms_mm = 1e3 * k.marker_rms_over(|i| model.markers()[i].segment == s);
            eprintln!(
                "{knee} knee, {name}: MKO {rms_mm:.2} mm, rigid-fit floor {:.2} mm",
                floor_mm[s]
            );
            // The floor is each frame's least squares of the segment alone: nothing lower.
            assert!(floor_mm[s] <= rms_mm + 1e-9, "{knee} {name}");
        }
    }
}
