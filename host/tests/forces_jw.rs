//! The inverse-dynamics half of `genu forces` on JW's `jw_ngait_og3.c3d` (right leg, LCP knee):
//! every frame computed, stance on plate 2, and the knee load checked against physics it must
//! obey — the knee force in stance carries the ground reaction (within the shank and foot's
//! weight and inertial load), the external flexion and adduction moments of level gait, and the
//! stream round trip. Skipped without the data; run in release.
#![cfg(test)]

use genu_core::contact::LCP;
use genu_host::msk::forces::{InverseDynamicsOptions, run_trial};
use genu_host::msk::model::KneeModel;

#[test]
fn jw_og3_knee_loads() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let options = InverseDynamicsOptions::jw();
    let run = run_trial(&c3d, KneeModel::ContactPoints(LCP), &options, |_| {}).unwrap();
    let d = &run.dynamics;
    assert_eq!(d.frames.len(), run.trial.frame_count());
    assert_eq!(d.stance.plate, 1, "right foot on plate 2 (data README)");
    let bw = options.body_mass_kg * 9.81;
    let stance: Vec<_> = d.stance_frames().collect();
    eprintln!(
        "stance frames {}..={} ({} frames, {:.3}-{:.3} s)",
        d.stance.start_frame,
        d.stance.end_frame,
        stance.len(),
        d.stance.start_s,
        d.stance.end_s
    );
    let (mut kam_max, mut kfm_max, mut kfm_min, mut fy_min) =
        (f64::MIN, f64::MIN, f64::MAX, 0.0f64);
    for f in &stance {
        let l = &f.loads;
        assert!(
            l.force_tibia_n.iter().all(|x| x.is_finite()),
            "frame {}",
            f.frame
        );
        let g = f.ground.expect("stance frames have a ground reaction");
        // Shank + foot weigh 5.9 % of the body (Dumas 2007 male: 4.33 % + 1.37 %); the net
        // inertial load of the two stays well under 1 BW in walking, so the knee force's norm
        // is the ground reaction's within 1 BW.
        let diff = (l.force_tibia_n.norm() - g.force_n.norm()).abs();
        assert!(diff < bw, "frame {}: |F_knee| − |GRF| = {diff}", f.frame);
        kam_max = kam_max.max(l.kam_nm);
        kfm_max = kfm_max.max(l.kfm_nm);
        kfm_min = kfm_min.min(l.kfm_nm);
        fy_min = fy_min.min(l.force_tibia_n.y);
    }
    eprintln!(
        "stance: KAM max {kam_max:.1} N·m ({:.2} % BW·m), KFM {kfm_min:.1}..{kfm_max:.1} N·m, min F_y {fy_min:.0} N ({:.2} BW)",
        kam_max / bw * 100.0,
        fy_min / bw
    );
    // Level gait: a positive external adduction moment (medial GRF) of a few % BW·height, an
    // external flexion moment in loading response, axial compression about one BW.
    assert!(kam_max > 5.0 && kam_max < 80.0, "KAM max {kam_max}");
    assert!(kfm_max > 5.0, "KFM max {kfm_max}");
    assert!(fy_min < -0.8 * bw && fy_min > -1.6 * bw, "F_y {fy_min}");
    // Swing: no ground reaction, the load is the shank and foot's own (well under 0.5 BW).
    for f in d.frames.iter().filter(|f| !f.in_stance) {
        assert!(f.ground.is_none());
        assert!(
            f.loads.force_tibia_n.norm() < 0.5 * bw,
            "frame {}: {}",
            f.frame,
            f.loads.force_tibia_n.norm()
        );
    }
    // The stream is the loads in the estimator's conventions and survives a write/read.
    let rows = genu_host::device::stream::from_inverse_dynamics(d, false);
    assert_eq!(rows.len(), d.frames.len());
    let text = genu_host::device::stream::to_csv(&rows, &["test"]);
    let back = genu_host::device::stream::parse(&text, std::path::Path::new("t.csv")).unwrap();
    assert_eq!(back, rows);
    for (r, f) in rows.iter().zip(&d.frames) {
        let kfm = f.loads.kfm_nm as f32;
        assert!((r.sample.moment_nm[2] - kfm).abs() <= 1e-4 * kfm.abs().max(1.0));
        let kam = f.loads.kam_nm as f32;
        assert!((r.sample.moment_nm[0] + kam).abs() <= 1e-4 * kam.abs().max(1.0));
    }
}

/// Bad input: the trial with its plates' channels zeroed (in memory: no file is copied) has no
/// plate contact for the right leg; the error names the file and the leg.
#[test]
fn jw_og3_without_plate_contact_is_a_clear_error() {
    use genu_host::Side;
    use genu_host::msk::forces::{ForcesError, knee_inverse_dynamics};
    use genu_host::msk::from_markers::{MarkerLabels, reference_from_markers};
    use genu_host::msk::mko::{MkoOptions, solve_trial};
    use genu_host::msk::model::Model;

    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let mut trial = genu_host::io::c3d::read_c3d(&c3d).unwrap();
    let labels = MarkerLabels::grand_challenge(Side::Right);
    let (pose, _) = reference_from_markers(&trial.markers, &labels, Side::Right).unwrap();
    let model = Model::from_reference(&pose, KneeModel::ContactPoints(LCP)).unwrap();
    let k = solve_trial(&model, &trial.markers, &MkoOptions::default(), |_| {}).unwrap();
    let channels: Vec<usize> = trial
        .plates
        .iter()
        .flat_map(|p| p.channels.clone())
        .collect();
    for c in channels {
        trial.analog.samples[c].iter_mut().for_each(|x| *x = 0.0);
    }
    let foot: Vec<&str> = labels.foot.iter().map(String::as_str).collect();
    let err = knee_inverse_dynamics(&trial, &model, &k, &foot, &InverseDynamicsOptions::jw())
        .unwrap_err();
    assert!(matches!(err, ForcesError::NoStance { .. }), "{err:?}");
    let text = err.to_string();
    assert!(
        text.contains("jw_ngait_og3.c3d")
            && text.contains("no force-plate contact for the right leg"),
        "{text}"
    );
}
