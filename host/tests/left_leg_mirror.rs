//! The left leg is the right leg's mirror image: JW og3 mirrored about the sagittal plane
//! (markers and force plates, labels R ↔ L) and run with `Side::Left` gives the right leg's
//! contact forces, knee moments and flexion, frame by frame. Skipped without the data.
//!
//! The mirror is the lab reflection `S = diag(1, −1, 1)` (JW walks along lab X, Z up, so lab Y
//! is medio-lateral). A TYPE 2 plate with axes `R = [x y z]` becomes one with the proper axes
//! `R' = S R D`, `D = diag(1, −1, 1)` in the plate: its corners are relabelled
//! `c1' = S c4, c2' = S c3, c3' = S c2, c4' = S c1` (C3D numbers them by plate quadrant), its
//! ORIGIN `o' = D o`, and in plate axes a force transforms with `D` and a moment (a pseudovector)
//! with `−D`: Fy, Mx and Mz change sign.
#![cfg(test)]

use genu_core::contact::LCP;
use genu_host::Side;
use genu_host::io::trial::Trial;
use genu_host::msk::forces::InverseDynamicsOptions;
use genu_host::msk::forces::contact::{ForcesRun, run_with};
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::StaticOptConfig;

/// `RThigh…` ↔ `LThigh…` (an `R` or `L` followed by a capital); other labels as they are.
fn swap_side(label: &str) -> String {
    let mut chars = label.chars();
    match (chars.next(), chars.next()) {
        (Some(first @ ('R' | 'L')), Some(second)) if second.is_ascii_uppercase() => {
            let other = if first == 'R' { 'L' } else { 'R' };
            format!("{other}{}", &label[1..])
        }
        _ => label.to_owned(),
    }
}

/// The trial mirrored about the lab's X–Z plane (module docs).
fn mirrored(trial: &Trial) -> Trial {
    let mut m = trial.clone();
    m.markers.labels = trial.markers.labels.iter().map(|l| swap_side(l)).collect();
    for p in &mut m.markers.positions_m {
        p[1] = -p[1];
    }
    let flip = |c: [f64; 3]| [c[0], -c[1], c[2]];
    for plate in &mut m.plates {
        assert_eq!(
            plate.plate_type, 2,
            "the mirror is written for TYPE 2 plates"
        );
        let [c1, c2, c3, c4] = plate.corners_m;
        plate.corners_m = [flip(c4), flip(c3), flip(c2), flip(c1)];
        plate.origin_m[1] = -plate.origin_m[1];
        for k in [1, 3, 5] {
            for v in &mut m.analog.samples[plate.channels[k]] {
                *v = -*v;
            }
        }
    }
    m
}

fn run(trial: Trial, side: Side, osim: &genu_host::io::osim::Model) -> ForcesRun {
    let options = InverseDynamicsOptions {
        side,
        ..InverseDynamicsOptions::jw()
    };
    run_with(
        trial,
        None,
        KneeModel::ContactPoints(LCP),
        osim,
        &options,
        StaticOptConfig::default(),
        |_, _| {},
    )
    .unwrap()
}

#[test]
fn og3_mirrored_with_the_left_leg_gives_the_right_legs_forces() {
    let Some(c3d) = genu_host::io::data::require(module_path!(), "gc4-jw/jw_ngait_og3.c3d") else {
        return;
    };
    let Some(osim) =
        genu_host::io::data::require(module_path!(), "gait2392/gait2392_thelen2003muscle.osim")
    else {
        return;
    };
    let osim = genu_host::io::osim::read(&osim).unwrap();
    let trial = genu_host::io::c3d::read_c3d(&c3d).unwrap();
    // The mirror of the mirror is the trial itself (compared as text: missing samples are NaN).
    assert!(
        format!("{:?}", mirrored(&mirrored(&trial))) == format!("{trial:?}"),
        "mirroring twice changed the trial"
    );
    let right = run(trial.clone(), Side::Right, &osim);
    let left = run(mirrored(&trial), Side::Left, &osim);

    let (r, l) = (&right.trial.dynamics, &left.trial.dynamics);
    assert_eq!(
        (r.stance.plate, r.stance.start_frame, r.stance.end_frame),
        (l.stance.plate, l.stance.start_frame, l.stance.end_frame)
    );
    assert_eq!(left.contact.muscles.len(), right.contact.muscles.len());
    let close = |what: &str, frame: usize, a: f64, b: f64, scale: f64| {
        let rel = (a - b).abs() / scale;
        assert!(
            rel <= 1e-6,
            "frame {frame}: {what}: right {a}, left {b} ({rel:e} relative)"
        );
        rel
    };
    let mut worst: f64 = 0.0;
    // Relative to the stance's largest value of each quantity (a curve through zero has no
    // relative error of its own there).
    let peak = |f: &dyn Fn(&genu_host::msk::forces::KneeFrame) -> f64| {
        r.frames.iter().map(|k| f(k).abs()).fold(0.0, f64::max)
    };
    let (kam, kfm) = (peak(&|k| k.loads.kam_nm), peak(&|k| k.loads.kfm_nm));
    for (a, b) in r.frames.iter().zip(&l.frames) {
        worst = worst.max(close("flexion", a.frame, a.flexion_rad, b.flexion_rad, 1.0));
        worst = worst.max(close("KAM", a.frame, a.loads.kam_nm, b.loads.kam_nm, kam));
        worst = worst.max(close("KFM", a.frame, a.loads.kfm_nm, b.loads.kfm_nm, kfm));
    }
    let solved = right.contact.frames_solved();
    assert_eq!(left.contact.frames_solved(), solved);
    assert!(solved > 0);
    let total = right
        .contact
        .solved()
        .map(|(_, s)| s.total_n())
        .fold(0.0, f64::max);
    for ((fa, a), (fb, b)) in right.contact.solved().zip(left.contact.solved()) {
        assert_eq!(fa.frame, fb.frame);
        worst = worst.max(close("medial", fa.frame, a.medial_n, b.medial_n, total));
        worst = worst.max(close("lateral", fa.frame, a.lateral_n, b.lateral_n, total));
    }
    eprintln!("left vs mirrored right: largest relative difference {worst:e}");
}
