#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Path (a) end to end on JW's `jw_ngait_og3.c3d`, right leg, contact-point (LCP) knee: every
//! frame solved with constraint residual ≤ 1e-9, marker RMS per segment reported (≤ 10 mm
//! expected), knee flexion against the implant's goniometer (`GON`): r ≥ 0.95 and the peak swing
//! flexion within ±8° (skipped without the data). Run in release: `cargo test --release`.

use genu_core::contact::LCP;
use genu_host::c3d::read_c3d;
use genu_host::implant::read_implant_csv;
use genu_host::msk::angles::leg_angles;
use genu_host::msk::from_markers::{MarkerLabels, reference_from_markers};
use genu_host::msk::joint_centre::Side;
use genu_host::msk::mko::{FrameStatus, MkoOptions, solve_trial};
use genu_host::msk::model::{KneeModel, Model};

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
