//! The device model calibrated on several of JW's trials and judged on trials it was not
//! fitted to (issue 16), against the full gait2392 model only (nothing here reads the implant).
//!
//! - The committed `fixtures/jw-og3-device-config.bin` is what `genu reduce --trials` makes
//!   from og3, the stair ascent and the two-leg squat (og1 left out), and its record names
//!   those trials.
//! - Leave one trial out over the four trials, for the default prior (load, ridge
//!   [`reduce::DEFAULT_RIDGE`], chosen before these numbers) and the variants (ordinary least
//!   squares, no prior), printed; what is asserted are properties, not the 0.15 BW
//!   target (which these numbers miss, see the printout): every in-sample frame is inside the
//!   calibration range (the range is the fitted frames' own), a left-out gait trial leaves it,
//!   and on the left-out gait trial og1 the prior does better than no prior.
//!
//! Skipped without the data.
#![cfg(test)]

use genu_core::contact::LCP;
use genu_core::estimator::DEFAULT_GROUPS;
use genu_host::Side;
use genu_host::device::calibrate::{
    self, CalibrationSettings, CalibrationTrial, Evaluation, Pooling,
};
use genu_host::device::reduce::{self, PriorTerms};
use genu_host::msk::forces::InverseDynamicsOptions;
use genu_host::msk::forces::contact::{self, ForcesRun};
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::StaticOptConfig;

/// JW's mass from the data README (66.7 kg), as `genu reduce --mass-kg 66.7` uses it.
const MASS_KG: f64 = 66.7;

fn trial(
    path: &std::path::Path,
    activity: &str,
    osim: &genu_host::io::osim::Model,
) -> CalibrationTrial {
    let options = InverseDynamicsOptions {
        body_mass_kg: MASS_KG,
        ..InverseDynamicsOptions::jw()
    };
    let c3d = genu_host::io::c3d::read_c3d(path).unwrap();
    let ForcesRun {
        trial: run,
        leg,
        contact: full,
    } = contact::run_with(
        c3d,
        None,
        KneeModel::ContactPoints(LCP),
        osim,
        &options,
        StaticOptConfig::default(),
        |_, _| {},
    )
    .unwrap();
    CalibrationTrial {
        name: path.file_name().unwrap().to_string_lossy().into_owned(),
        activity: activity.into(),
        side: Side::Right,
        body_weight_n: (MASS_KG * 9.81) as f32,
        leg,
        full,
        stream: genu_host::device::stream::from_inverse_dynamics(&run.dynamics, true),
    }
}

fn print(name: &str, e: &Evaluation) {
    for (kind, scores) in [("left out", &e.left_out), ("in-sample", &e.in_sample)] {
        for s in scores {
            eprintln!(
                "{name} {kind} {:20} {:4} frames: medial {:.3} BW, lateral {:.3} BW, {} outside calibration, {} unsolved",
                s.trial,
                s.frames,
                s.medial_rmse_bw,
                s.lateral_rmse_bw,
                s.out_of_calibration,
                s.unsolved
            );
        }
    }
    if let Some(w) = e.worst() {
        eprintln!("{name} worst left out: {}", w.trial);
    }
}

#[test]
fn calibration_on_several_trials_and_leave_one_trial_out() {
    let osim = genu_host::data_or_skip!("gait2392/gait2392_thelen2003muscle.osim");
    let og3 = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let og1 = genu_host::data_or_skip!("gc4-jw/jw_ngait_og1.c3d");
    let stair = genu_host::data_or_skip!("gc4-jw/jw_stairupf1.c3d");
    let squat = genu_host::data_or_skip!("gc4-jw/jw_2legsquat1.c3d");
    let osim = genu_host::io::osim::read(&osim).unwrap();
    let trials = [
        trial(&og3, "gait", &osim),
        trial(&stair, "stair-ascent", &osim),
        trial(&squat, "squat", &osim),
        trial(&og1, "gait", &osim),
    ];
    let fixture_set: Vec<&CalibrationTrial> = trials[..3].iter().collect();
    let settings = CalibrationSettings::default();
    let fit = calibrate::calibrate(&fixture_set, &LCP, &reduce::DEFAULT_GROUPS, &settings).unwrap();
    let config = fit.config(&LCP).unwrap();
    let committed = genu_host::device::config::read::<DEFAULT_GROUPS>(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../fixtures/jw-og3-device-config.bin"),
    )
    .unwrap();
    assert_eq!(
        committed.calibration.names().collect::<Vec<_>>(),
        ["jw_ngait_og3.c3d", "jw_stairupf1.c3d", "jw_2legsquat1.c3d"]
    );
    assert!(
        config == committed,
        "regenerate the fixture (fixtures/README.md)"
    );
    // og1, left out of the fixture: scored on the committed configuration.
    let og1_score = calibrate::score(&committed, &trials[3]).unwrap();
    eprintln!("fixture on og1 (not fitted to it): {og1_score:?}");

    let all: Vec<&CalibrationTrial> = trials.iter().collect();
    let variants = [
        ("load prior, ridge 0.1 (default)", settings),
        (
            "load prior, least squares",
            CalibrationSettings {
                ridge: 0.0,
                ..settings
            },
        ),
        (
            "no prior",
            CalibrationSettings {
                pooling: Pooling::Force,
                terms: PriorTerms::None,
                ridge: 0.0,
            },
        ),
    ];
    let mut results = Vec::new();
    for (name, s) in variants {
        let e = calibrate::evaluate(&all, &LCP, &reduce::DEFAULT_GROUPS, &s, |_, _| {}).unwrap();
        print(name, &e);
        results.push(e);
    }
    let default = &results[0];
    // The calibration range is the fitted frames' own: nothing in-sample is outside it.
    assert!(
        default.in_sample.iter().all(|s| s.out_of_calibration == 0),
        "{:?}",
        default.in_sample
    );
    assert!(default.in_sample.iter().all(|s| s.unsolved == 0));
    // A gait trial left out leaves the range somewhere (its loads are not the others').
    assert!(default.left_out[3].out_of_calibration > 0);
    // Leaving og1 out of the four is fitting on the fixture's three, in the same order: the
    // committed configuration's score on og1 is that left-out score.
    assert_eq!(og1_score, default.left_out[3]);
    // On the left-out gait trial og1, the prior carries the hip and ankle demand that no prior
    // cannot see: better than none in both compartments.
    let (with, none) = (&default.left_out[3], &results[2].left_out[3]);
    assert!(
        with.medial_rmse_bw < none.medial_rmse_bw && with.lateral_rmse_bw < none.lateral_rmse_bw,
        "{with:?} vs {none:?}"
    );
}
