//! The static optimisation of `genu forces` on JW's `jw_ngait_og3.c3d` (right leg), for the LCP
//! and SPP knees: every stance frame solves with the equilibrium to 1e-6 N, no negative muscle
//! or normal contact force, and the agreement with the instrumented implant (which judges the
//! model: nothing is tuned to it) meets the targets. Skipped without the data.
#![cfg(test)]

use genu_core::contact::LCP;
use genu_host::Side;
use genu_host::io::implant::{body_weight_n, read_implant_csv};
use genu_host::msk::forces::contact::{ContactForces, contact_forces};
use genu_host::msk::forces::{InverseDynamicsOptions, TrialRun, run_trial};
use genu_host::msk::leg::Leg;
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::StaticOptConfig;
use genu_host::msk::validate::{CompartmentAgreement, compartments, implant_curves};

/// The default static optimisation of JW's stance with `muscles`.
fn static_optimisation(
    run: &TrialRun,
    muscles: &genu_host::msk::muscle::MuscleSet,
) -> ContactForces {
    let options = InverseDynamicsOptions::jw();
    contact_forces(run, muscles, &options, StaticOptConfig::default(), |_| {}).unwrap()
}

fn solve(knee: KneeModel) -> Option<(TrialRun, ContactForces, CompartmentAgreement)> {
    let c3d = genu_host::io::data::require(module_path!(), "gc4-jw/jw_ngait_og3.c3d")?;
    let csv = genu_host::io::data::require(module_path!(), "gc4-jw/jw_ngait_og3_knee_forces.csv")?;
    let osim =
        genu_host::io::data::require(module_path!(), "gait2392/gait2392_thelen2003muscle.osim")?;
    let options = InverseDynamicsOptions::jw();
    let run = run_trial(&c3d, knee, &options, |_| {}).unwrap();
    let model = genu_host::io::osim::read(&osim).unwrap();
    let leg = Leg::from_markers(&model, &run.trial.markers, Side::Right).unwrap();
    assert!(leg.skipped.is_empty(), "{:?}", leg.skipped);
    assert_eq!(leg.muscles.units.len(), 43, "gait2392's right leg");
    let forces = static_optimisation(&run, &leg.muscles);
    let implant = read_implant_csv(&csv).unwrap();
    let stance = &run.dynamics.stance;
    let measured =
        implant_curves(&implant, run.trial.rate_hz(), stance.start_s, stance.end_s).unwrap();
    for f in &forces.frames {
        if let Err(e) = &f.outcome {
            eprintln!("{e}");
        }
    }
    let predicted = forces.stance_curves(stance).unwrap();
    let agreement = compartments(&predicted, &measured, options.body_mass_kg).unwrap();
    Some((run, forces, agreement))
}

/// Every frame solved, equilibrium, signs; returns the peaks (N) of medial, lateral, total.
fn check(name: &str, run: &TrialRun, forces: &ContactForces, a: &CompartmentAgreement) {
    let stance = run.dynamics.stance_frames().count();
    assert_eq!(
        forces.frames.len(),
        stance,
        "{name}: one frame per stance frame"
    );
    for f in &forces.frames {
        let s = f.outcome.as_ref().unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(s.equilibrium_residual <= 1e-6, "{name} frame {}", f.frame);
        // Interior-point solutions approach the bounds from inside: the bounds hold to the
        // solver's tolerance (1e-10 of the 1000 N scale).
        assert!(s.muscle_forces_n.iter().all(|&x| x >= 0.0));
        assert!(
            s.medial_n >= -1e-6 && s.lateral_n >= -1e-6,
            "{name} frame {}: {} {}",
            f.frame,
            s.medial_n,
            s.lateral_n
        );
        assert!((s.total_n() - s.medial_n - s.lateral_n).abs() < 1e-9);
    }
    eprintln!(
        "{name}: {} stance frames solved, max equilibrium residual {:.2e} N",
        forces.frames_solved(),
        forces.max_equilibrium_residual()
    );
    for (c, x) in a.named() {
        eprintln!("{name} {c}: {x}");
    }
}

#[test]
fn jw_og3_contact_forces_against_the_implant() {
    let Some((lcp_run, lcp, lcp_a)) = solve(KneeModel::ContactPoints(LCP)) else {
        return;
    };
    let spp_trajectory = genu_host::contact_points::spp::feikes2003_trajectory()
        .unwrap()
        .fit
        .trajectory;
    let Some((spp_run, spp, spp_a)) = solve(KneeModel::ContactPoints(spp_trajectory)) else {
        return;
    };
    check("LCP", &lcp_run, &lcp, &lcp_a);
    check("SPP", &spp_run, &spp, &spp_a);
    let bw = body_weight_n(InverseDynamicsOptions::jw().body_mass_kg);
    let stance = &lcp_run.dynamics.stance;
    let (pl, ps) = (
        lcp.stance_curves(stance).unwrap(),
        spp.stance_curves(&spp_run.dynamics.stance).unwrap(),
    );
    for (c, (l, s)) in ["medial", "lateral", "total"]
        .iter()
        .zip(pl.iter().zip(&ps))
    {
        let (a, b) = (l.peaks(), s.peaks());
        eprintln!(
            "SPP − LCP {c}: pk1 {:+.3} BW, pk2 {:+.3} BW",
            (b.pk1 - a.pk1) / bw,
            (b.pk2 - a.pk2) / bw
        );
    }
    // The targets (about the Grand Challenge winners' 229 N / 238 N).
    for (name, a) in [("LCP", lcp_a), ("SPP", spp_a)] {
        assert!(
            a.medial.rmse_bw <= 0.35,
            "{name} medial {}",
            a.medial.rmse_bw
        );
        assert!(
            a.lateral.rmse_bw <= 0.36,
            "{name} lateral {}",
            a.lateral.rmse_bw
        );
        assert!(
            a.total.pk1_error_pct.abs() <= 20.0 && a.total.pk2_error_pct.abs() <= 20.0,
            "{name} total peaks {} {}",
            a.total.pk1_error_pct,
            a.total.pk2_error_pct
        );
    }
}

/// Bad input: a muscle whose points cannot be scaled is left out with a message naming it (the
/// trial is still computed), and a muscle set that cannot balance some frames (no knee flexor)
/// flags exactly those frames, each error naming its frame, while the others solve.
#[test]
fn jw_og3_unscalable_muscle_and_infeasible_frames() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let osim = genu_host::data_or_skip!("gait2392/gait2392_thelen2003muscle.osim");
    let options = InverseDynamicsOptions::jw();
    let run = run_trial(&c3d, KneeModel::ContactPoints(LCP), &options, |_| {}).unwrap();
    let mut model = genu_host::io::osim::read(&osim).unwrap();

    // semimem_r's origin moved to the torso, which no segment map covers.
    let semimem = model
        .muscles
        .iter_mut()
        .find(|m| m.name == "semimem_r")
        .unwrap();
    semimem.path[0].frame.body = "torso".to_owned();
    let leg = Leg::from_markers(&model, &run.trial.markers, Side::Right).unwrap();
    assert_eq!(leg.skipped.len(), 1);
    let text = leg.skipped[0].to_string();
    assert!(
        text.contains("semimem_r") && text.contains("torso") && text.contains("cannot be scaled"),
        "{text}"
    );
    assert_eq!(leg.muscles.units.len(), 42);
    let forces = static_optimisation(&run, &leg.muscles);
    assert_eq!(
        forces.frames_solved(),
        forces.frames.len(),
        "the others carry the trial"
    );

    // Without any knee flexor, the frames whose knee needs an internal flexion moment cannot
    // balance: only the muscles act along the knee's one degree of freedom.
    let flexors = [
        "semimem_r",
        "semiten_r",
        "bifemlh_r",
        "bifemsh_r",
        "grac_r",
        "sar_r",
        "med_gas_r",
        "lat_gas_r",
    ];
    let mut muscles = Leg::from_markers(
        &genu_host::io::osim::read(&osim).unwrap(),
        &run.trial.markers,
        Side::Right,
    )
    .unwrap()
    .muscles;
    muscles
        .units
        .retain(|u| !flexors.contains(&u.name.as_str()));
    assert_eq!(muscles.units.len(), 35);
    let forces = static_optimisation(&run, &muscles);
    let failed: Vec<_> = forces
        .frames
        .iter()
        .filter_map(|f| f.outcome.as_ref().err().map(|e| (f.frame, e)))
        .collect();
    eprintln!(
        "without knee flexors: {} of {} stance frames fail, e.g. {}",
        failed.len(),
        forces.frames.len(),
        failed
            .first()
            .map(|(_, e)| e.to_string())
            .unwrap_or_default()
    );
    assert!(!failed.is_empty() && forces.frames_solved() > 0);
    for (frame, e) in &failed {
        let text = e.to_string();
        assert!(text.contains(&format!("frame {frame}:")), "{text}");
        assert!(
            matches!(e.status(), "infeasible" | "not_converged" | "implausible"),
            "{}",
            e.status()
        );
    }
    assert!(forces.max_equilibrium_residual() <= 1e-6);
}
