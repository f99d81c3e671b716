//! The device's reduced model against the full gait2392 model on JW og3 stance (LCP knee), and
//! both against the instrumented implant (which judges, nothing is tuned to it).
//!
//! The full model is the static optimisation of [`contact::run`]; the reduced one is the f32
//! estimator (`genu_core::estimator`, as on the device) on the fitted configuration, stepping
//! the stance samples of the same run's inverse-dynamics stream. Variants (all fitted without
//! the implant):
//! - **A** lines pooled by max isometric force, the device objective `½Σ(f/f_max)²`;
//! - **B** lines pooled by the full model's mean stance forces (`genu reduce`'s default), the
//!   device objective;
//! - **C** as B, with the reduced QP's objective made the full SO's (Moissenet 2014: 1 per N²
//!   on muscles, 2 per N² on the knee normal contacts), solved by clarabel: what the objective
//!   difference accounts for;
//! - **D** diagnostic, no optimisation: the group forces are the full model's (sum of its
//!   members' forces), and `N_m`, `N_l` solve the reduced model's three equations in the
//!   least-squares sense: what the equations, lines of action and knee load account for once
//!   the force sharing is the full model's.
//! - **E** as B with the group-force prior fitted to the full model's group forces
//!   (`genu reduce`'s default, `--prior load`: constant + knee load; activation bound from the
//!   full model), the device objective `½Σ((f − f̂)/f_max)²`, the f32 estimator. (Flexion
//!   terms in the prior were tried: in-sample 0.048 / 0.109 BW, but about 2 BW lateral on
//!   the quarter split, so the prior has none; see `genu_core::reduced`.)
//!
//! **E is fitted and evaluated on the same trial (JW has only og3): in-sample.** Two
//! leave-out checks within og3 refit E's prior on part of the stance frames and compare on the
//! others only: even frames → odd frames (interpolation), and first + third quarters → second +
//! fourth (extrapolation to phases not seen).
//!
//! That the committed `fixtures/jw-og3-device-config.bin` is what `genu reduce` makes today
//! (calibrated on several trials) is checked in `calibration_jw.rs`. Skipped without the data.
#![cfg(test)]

use genu_core::contact::LCP;
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator};
use genu_host::Side;
use genu_host::device::qp_reference::solve_reference;
use genu_host::device::reduce::{self, PriorTerms, Reduction, Weighting};
use genu_host::io::implant::{body_weight_n, read_implant_csv};
use genu_host::msk::forces::contact::{self, ContactForces, ForcesRun};
use genu_host::msk::forces::{InverseDynamicsOptions, TrialRun};
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::StaticOptConfig;
use genu_host::msk::validate::{CompartmentAgreement, compartments, implant_curves, stance_curves};

/// Per stance frame: time (s), medial and lateral (N).
type Series = Vec<(f64, f64, f64)>;

/// The reduced model over the run's stance stream with the device estimator (f32), and each
/// group's mean force over stance (N).
fn device(run: &TrialRun, reduction: &Reduction, bw_n: f64) -> (Series, Vec<f64>) {
    let config = reduction
        .config::<DEFAULT_GROUPS>(&LCP, bw_n as f32)
        .unwrap();
    let mut est = DefaultEstimator::new(&config).unwrap();
    let stream = genu_host::device::stream::from_inverse_dynamics(&run.dynamics, true);
    let mut means = vec![0.0; DEFAULT_GROUPS];
    let series = stream
        .iter()
        .map(|s| {
            let e = est.step(&s.sample);
            assert!(e.is_solved(), "t = {} s: {:?}", s.time_s, e.status);
            for (m, f) in means.iter_mut().zip(e.group_force_n) {
                *m += f64::from(f) / stream.len() as f64;
            }
            (s.time_s, f64::from(e.medial_n), f64::from(e.lateral_n))
        })
        .collect();
    (series, means)
}

/// Each group's mean force over the solved stance frames of the full model (N): the sum of its
/// members' forces.
fn full_group_means(reduction: &Reduction, full: &ContactForces) -> Vec<f64> {
    let n = full.frames_solved() as f64;
    reduction
        .groups
        .iter()
        .map(|g| {
            full.solved()
                .map(|(_, s)| {
                    g.members
                        .iter()
                        .map(|m| {
                            let k = full.muscles.iter().position(|x| x == m).unwrap();
                            s.muscle_forces_n[k]
                        })
                        .sum::<f64>()
                })
                .sum::<f64>()
                / n
        })
        .collect()
}

/// Variant C: the same QPs with the full SO's objective (1 per N² on group forces, the knee
/// normal weight per N² on the contacts), clarabel in f64.
fn full_objective(run: &TrialRun, reduction: &Reduction, bw_n: f64) -> Series {
    let config = reduction
        .config::<DEFAULT_GROUPS>(&LCP, bw_n as f32)
        .unwrap();
    let est = DefaultEstimator::new(&config).unwrap();
    let w = StaticOptConfig::default().weights;
    let n = DEFAULT_GROUPS;
    genu_host::device::stream::from_inverse_dynamics(&run.dynamics, true)
        .iter()
        .map(|s| {
            let (p, _) = est.problem(&s.sample).unwrap();
            let mut p = p.cast::<f64>();
            // Variables: a_j = f_j / f_max,j, n = N / W. ½ w f² = ½ w (f_max a)², divided by W².
            for (j, g) in reduction.groups.iter().enumerate() {
                p.H[j][j] = w.muscle * (g.f_max_n / bw_n).powi(2);
            }
            p.H[n][n] = w.knee_normal;
            p.H[n + 1][n + 1] = w.knee_normal;
            let r = solve_reference(&p).unwrap();
            assert_eq!(r.status, genu_core::qp::Status::Solved, "t = {}", s.time_s);
            (s.time_s, r.x[n] * bw_n, r.x[n + 1] * bw_n)
        })
        .collect()
}

/// Variant D (module docs).
fn full_group_forces(
    run: &TrialRun,
    reduction: &Reduction,
    full: &ContactForces,
    bw_n: f64,
) -> Series {
    let config = reduction
        .config::<DEFAULT_GROUPS>(&LCP, bw_n as f32)
        .unwrap();
    let est = DefaultEstimator::new(&config).unwrap();
    let n = DEFAULT_GROUPS;
    let members: Vec<Vec<usize>> = reduction
        .groups
        .iter()
        .map(|g| {
            g.members
                .iter()
                .map(|m| full.muscles.iter().position(|x| x == m).unwrap())
                .collect()
        })
        .collect();
    let stream = genu_host::device::stream::from_inverse_dynamics(&run.dynamics, true);
    full.solved()
        .map(|(f, sol)| {
            let s = stream
                .iter()
                .find(|s| (s.time_s - f.time_s).abs() < 1e-9)
                .unwrap();
            let (p, _) = est.problem(&s.sample).unwrap();
            let p = p.cast::<f64>();
            // Rows: Σ_j A_ij a_j + A_im n_m + A_il n_l = b_i, a_j = F_group,j / f_max,j.
            let (mut ata, mut atr) = ([[0.0; 2]; 2], [0.0; 2]);
            for (row, b) in p.A.iter().zip(&p.b_lower) {
                let mut r = *b;
                for (j, idx) in members.iter().enumerate() {
                    let force: f64 = idx.iter().map(|&k| sol.muscle_forces_n[k]).sum();
                    r -= row[j] * force / reduction.groups[j].f_max_n;
                }
                let c = [row[n], row[n + 1]];
                for a in 0..2 {
                    atr[a] += c[a] * r;
                    for b in 0..2 {
                        ata[a][b] += c[a] * c[b];
                    }
                }
            }
            let det = ata[0][0] * ata[1][1] - ata[0][1] * ata[1][0];
            let nm = (ata[1][1] * atr[0] - ata[0][1] * atr[1]) / det;
            let nl = (ata[0][0] * atr[1] - ata[1][0] * atr[0]) / det;
            (f.time_s, nm * bw_n, nl * bw_n)
        })
        .collect()
}

/// RMSE (N) of `a` against the full model, per compartment, frame by frame (matched by time).
fn rmse_vs_full(a: &Series, full: &ContactForces) -> (f64, f64, usize) {
    rmse_vs_full_on(a, full, |_| true)
}

/// As [`rmse_vs_full`] over the solved frames whose index satisfies `on`.
fn rmse_vs_full_on(
    a: &Series,
    full: &ContactForces,
    on: impl Fn(usize) -> bool,
) -> (f64, f64, usize) {
    let (mut m2, mut l2, mut n) = (0.0, 0.0, 0usize);
    for (_, (f, s)) in full.solved().enumerate().filter(|(i, _)| on(*i)) {
        let (_, m, l) = a
            .iter()
            .find(|(t, _, _)| (t - f.time_s).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no reduced sample at frame {}", f.frame));
        m2 += (m - s.medial_n).powi(2);
        l2 += (l - s.lateral_n).powi(2);
        n += 1;
    }
    ((m2 / n as f64).sqrt(), (l2 / n as f64).sqrt(), n)
}

fn vs_implant(
    a: &Series,
    run: &TrialRun,
    measured: &[genu_host::msk::gait::StanceCurve; 3],
    mass_kg: f64,
) -> CompartmentAgreement {
    let t: Vec<f64> = a.iter().map(|x| x.0).collect();
    let m: Vec<f64> = a.iter().map(|x| x.1).collect();
    let l: Vec<f64> = a.iter().map(|x| x.2).collect();
    let tot: Vec<f64> = a.iter().map(|x| x.1 + x.2).collect();
    let st = &run.dynamics.stance;
    let p = stance_curves(&t, [&m, &l, &tot], st.start_s, st.end_s).unwrap();
    compartments(&p, measured, mass_kg).unwrap()
}

fn print_implant(name: &str, a: &CompartmentAgreement) {
    for (c, x) in a.named() {
        eprintln!("{name} vs implant {c}: {x}");
    }
}

#[test]
fn reduced_against_full_and_implant_on_jw_og3() {
    let c3d = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
    let csv = genu_host::data_or_skip!("gc4-jw/jw_ngait_og3_knee_forces.csv");
    let osim = genu_host::data_or_skip!("gait2392/gait2392_thelen2003muscle.osim");
    let options = InverseDynamicsOptions::jw();
    let bw = body_weight_n(options.body_mass_kg);
    let model = genu_host::io::osim::read(&osim).unwrap();
    let ForcesRun {
        trial: run,
        leg,
        contact: full,
    } = contact::run(
        &c3d,
        KneeModel::ContactPoints(LCP),
        &model,
        &options,
        StaticOptConfig::default(),
        |_, _| {},
    )
    .unwrap();
    assert_eq!(full.frames_solved(), full.frames.len());
    let implant = read_implant_csv(&csv).unwrap();
    let st = &run.dynamics.stance;
    let measured = implant_curves(&implant, run.trial.rate_hz(), st.start_s, st.end_s).unwrap();
    let full_a = compartments(
        &full.stance_curves(st).unwrap(),
        &measured,
        options.body_mass_kg,
    )
    .unwrap();
    print_implant("full", &full_a);

    let by_force = Weighting::mean_stance_forces(&full, Side::Right).unwrap();
    let fit = |w: &Weighting| reduce::reduce(&leg, &LCP, &reduce::DEFAULT_GROUPS, w).unwrap();
    let (fit_a, fit_b) = (fit(&Weighting::MaxIsometricForce), fit(&by_force));
    let ((series_a, _), (series_b, means_b)) = (device(&run, &fit_a, bw), device(&run, &fit_b, bw));
    // Where the force sharing differs: mean group forces over stance.
    for ((g, f), r) in fit_b
        .groups
        .iter()
        .zip(full_group_means(&fit_b, &full))
        .zip(&means_b)
    {
        eprintln!(
            "mean stance force {:22}: full {f:7.1} N, reduced (B) {r:7.1} N",
            g.name
        );
    }
    // The device's body weight, as `genu reduce` computes it.
    let bw_device = (66.7f64 * 9.81) as f32;
    let stream = genu_host::device::stream::from_inverse_dynamics(&run.dynamics, true);
    let with_prior = |terms: PriorTerms, fit_on: &dyn Fn(usize) -> bool| {
        let mut r = fit_b.clone();
        let p = r
            .fit_prior(&full, &stream, bw_device, terms, fit_on)
            .unwrap();
        (r, p)
    };
    let (fit_e, prior_e) = with_prior(PriorTerms::Load, &|_| true);
    for p in [&prior_e] {
        eprintln!(
            "prior {} ({} frames, activation bound {}):",
            p.terms.label(),
            p.frames,
            p.activation_max
        );
        for g in &p.groups {
            eprintln!(
                "  {:22} full mean {:7.1} N, prior RMS {:6.1} N, R² {:.3}",
                g.name, g.mean_n, g.rms_n, g.r_squared
            );
        }
    }
    let (series_e, means_e) = device(&run, &fit_e, bw);
    for (g, r) in fit_e.groups.iter().zip(&means_e) {
        eprintln!("mean stance force {:22}: reduced (E) {r:7.1} N", g.name);
    }
    let variants = [
        ("A f_max pooling", series_a),
        ("B force pooling", series_b),
        (
            "C force pooling, full SO objective",
            full_objective(&run, &fit_b, bw),
        ),
        (
            "D force pooling, full model's group forces",
            full_group_forces(&run, &fit_b, &full, bw),
        ),
        ("E force pooling, load prior (in-sample)", series_e),
    ];
    let mut results = Vec::new();
    for (name, series) in &variants {
        let (m, l, n) = rmse_vs_full(series, &full);
        eprintln!(
            "{name} vs full ({n} frames): medial RMSE {m:.1} N = {:.3} BW, lateral {l:.1} N = {:.3} BW",
            m / bw,
            l / bw
        );
        print_implant(
            name,
            &vs_implant(series, &run, &measured, options.body_mass_kg),
        );
        results.push((m / bw, l / bw));
    }
    // Leave-out checks of E's prior within og3: refit on part of the frames, compare on the rest.
    let quarter = |i: usize| i * 4 / full.frames_solved();
    let splits: [(&str, &dyn Fn(usize) -> bool); 2] = [
        ("even → odd frames", &|i| i % 2 == 0),
        ("quarters 1 + 3 → 2 + 4", &|i| quarter(i) % 2 == 0),
    ];
    let mut leave_out = Vec::new();
    for (name, fit_on) in splits {
        let (fit, p) = with_prior(PriorTerms::Load, fit_on);
        let (series, _) = device(&run, &fit, bw);
        let (m, l, n) = rmse_vs_full_on(&series, &full, |i| !fit_on(i));
        eprintln!(
            "E leave-out {name} (fit {} frames, evaluated on {n}): medial RMSE {m:.1} N = {:.3} BW, lateral {l:.1} N = {:.3} BW",
            p.frames,
            m / bw,
            l / bw
        );
        leave_out.push((m / bw, l / bw));
    }
    // Measured on JW og3 (LCP knee): A 0.331 / 0.667 BW,
    // B 0.271 / 0.660, C 0.107 / 0.551, D 0.043 / 0.045. B misses the 0.15 BW: with the
    // full model's force sharing (D) the reduced equations, lines of action and
    // inverse-dynamics load reproduce the full model to 0.05 BW, so what is left is the sharing
    // itself, which in the full model is also set by the hip and ankle equilibrium of the
    // biarticular units, and a knee-only objective cannot see. Mostly TFL/ITB: mean over stance
    // 300 N in the full model (the hip abduction moment; its SO has no upper bound, TFL's f_max
    // is 233 N, it reaches 2.8 f_max), 2 N in B, and it loads the lateral compartment. E's
    // prior carries that demand (and lifts the activation bound to 3): see the table printed
    // above for its numbers.
    let [a, b, _c, d, e] = results[..] else {
        unreachable!()
    };
    // The reduced equations with the full model's group forces: 0.06 BW allows the cubic fits'
    // moment-arm errors (`genu reduce`: rms ≤ 1.0 mm, max 4.5 mm, vs ~40 mm arms) on ~2 BW peaks.
    assert!(d.0 <= 0.06 && d.1 <= 0.06, "D {d:?}");
    // Force pooling moves the lines towards the full model's: no worse than f_max pooling.
    assert!(b.0 <= a.0 && b.1 <= a.1, "A {a:?} B {b:?}");
    // The acceptance line, in-sample (fit and evaluation on og3).
    assert!(e.0 <= 0.15 && e.1 <= 0.15, "E {e:?}");
    // Interpolation within the trial holds the target too.
    let even_odd = leave_out[0];
    assert!(
        even_odd.0 <= 0.15 && even_odd.1 <= 0.15,
        "even/odd {even_odd:?}"
    );
}
