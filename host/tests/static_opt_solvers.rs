//! genu's static-optimisation solver against clarabel on JW's recorded trials (og3, og1, the
//! stair ascent and the two-leg squat, right leg, LCP knee): on every stance frame the two
//! give the same muscle forces and multipliers within 1e-6 of the frame's largest (clarabel
//! as the reference at [`REFERENCE_TOL`]), genu's solver certifies the frame itself, and a
//! frame clarabel does not solve is not solved by genu's either. Skipped without the data.
#![cfg(test)]

use genu_core::contact::LCP;
use genu_host::Side;
use genu_host::msk::forces::contact::{DYNAMIC_COORDINATES, frame_inputs, multiplier_rows};
use genu_host::msk::forces::{InverseDynamicsOptions, run_trial};
use genu_host::msk::leg::Leg;
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::{Solver, StaticOptConfig, StaticOptimisation};

/// Relative tolerance of the agreement (issue 21).
const AGREEMENT: f64 = 1e-6;

/// clarabel's tolerances for the reference. At its default (1e-10) a muscle near zero force
/// stays inside its bound by up to 0.015 N of a 15 kN frame (the squat's frame 1556: 1.02e-6
/// relative, with genu's objective the lower and its residual 1e-12 N against 7e-10 N); at
/// 1e-13 the two agree to about 1e-8.
const REFERENCE_TOL: f64 = 1e-13;

fn compare(trial: &str) {
    let Some(c3d) = genu_host::io::data::require(module_path!(), trial) else {
        return;
    };
    let Some(osim) =
        genu_host::io::data::require(module_path!(), "gait2392/gait2392_thelen2003muscle.osim")
    else {
        return;
    };
    let options = InverseDynamicsOptions::jw();
    let run = run_trial(&c3d, KneeModel::ContactPoints(LCP), &options, |_| {}).unwrap();
    let model = genu_host::io::osim::read(&osim).unwrap();
    let leg = Leg::from_markers(&model, &run.trial.markers, Side::Right).unwrap();
    let inputs = frame_inputs(&run, &leg.muscles, &options).unwrap();
    let rows = multiplier_rows(&run.model);
    let strengths: Vec<f64> = leg
        .muscles
        .units
        .iter()
        .map(|u| u.max_isometric_force_n)
        .collect();
    let so = |solver| {
        let config = StaticOptConfig {
            solver,
            ..StaticOptConfig::default()
        };
        StaticOptimisation::new(config, &strengths, &rows, DYNAMIC_COORDINATES).unwrap()
    };
    let (mut genu, mut clarabel) = (so(Solver::Genu), so(Solver::Clarabel));
    clarabel.set_clarabel_tolerance(REFERENCE_TOL).unwrap();
    let (mut worst, mut solved, mut iterations) = (0.0_f64, 0, [0_u32; 2]);
    for (frame, input) in &inputs {
        let g = genu.solve_frame(*frame, input);
        let c = clarabel.solve_frame(*frame, input);
        let (g, c) = match (g, c) {
            (Ok(g), Ok(c)) => (g, c),
            (Err(g), Err(c)) => {
                assert_eq!(g.status(), c.status(), "{trial} frame {frame}");
                continue;
            }
            (g, c) => panic!("{trial} frame {frame}: genu {g:?}, clarabel {c:?}"),
        };
        assert_eq!(
            g.solver,
            Solver::Genu,
            "{trial} frame {frame}: handed to clarabel"
        );
        assert!(g.equilibrium_residual <= 1e-6, "{trial} frame {frame}");
        let scale = c.forces_n.amax().max(c.multipliers.amax());
        let rel = (&g.forces_n - &c.forces_n)
            .amax()
            .max((&g.multipliers - &c.multipliers).amax())
            / scale;
        assert!(
            rel <= AGREEMENT,
            "{trial} frame {frame}: genu − clarabel {rel:.2e} relative"
        );
        worst = worst.max(rel);
        solved += 1;
        iterations[0] = iterations[0].max(g.iterations);
        iterations[1] = iterations[1].max(c.iterations);
    }
    assert!(solved > 0, "{trial}: no frame solved");
    eprintln!(
        "{trial}: {solved} of {} stance frames, genu − clarabel ≤ {worst:.2e} relative; at most \
         {} dual Newton steps, {} clarabel iterations",
        inputs.len(),
        iterations[0],
        iterations[1]
    );
}

#[test]
fn og3_genu_matches_clarabel() {
    compare("gc4-jw/jw_ngait_og3.c3d");
}

#[test]
fn og1_genu_matches_clarabel() {
    compare("gc4-jw/jw_ngait_og1.c3d");
}

#[test]
fn stair_genu_matches_clarabel() {
    compare("gc4-jw/jw_stairupf1.c3d");
}

#[test]
fn squat_genu_matches_clarabel() {
    compare("gc4-jw/jw_2legsquat1.c3d");
}
