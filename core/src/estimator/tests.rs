//! Tests of the estimator: agreement with a direct solve, held estimates and statuses,
//! warm/cold decisions, robustness against arbitrary input, determinism, and the worst-case
//! iteration counts over a grid of flexion × load.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use super::*;
use crate::contact::LCP;
use crate::qp::{DualNewton, Settings, Solver};
use crate::reduced::stand_in;
use proptest::prelude::*;

const BODY_WEIGHT_N: f32 = 700.0;

fn estimator() -> DefaultEstimator {
    DefaultEstimator::new(&stand_in::config(BODY_WEIGHT_N)).unwrap()
}

fn sample(flexion_deg: f32, force_y_n: f32, moment_x_nm: f32, moment_z_nm: f32) -> Sample {
    Sample {
        flexion_rad: flexion_deg.to_radians(),
        force_n: [30.0, force_y_n, -10.0],
        moment_nm: [moment_x_nm, 2.0, moment_z_nm],
    }
}

/// Every float of an estimate as bits (NaN-safe, −0.0-distinguishing identity).
fn bits<const K: usize>(e: &Estimate<K>) -> ([u32; 3], [u32; K]) {
    (
        [e.medial_n, e.lateral_n, e.total_n].map(f32::to_bits),
        e.group_force_n.map(f32::to_bits),
    )
}

#[test]
fn a_step_is_the_reduced_qp_solved_cold() {
    let s = sample(25.0, -900.0, -25.0, 30.0);
    let e = estimator().step(&s);
    assert!(e.is_solved() && !e.held && !e.flexion_clamped, "{e:?}");
    assert_eq!(e.start, Start::Cold);
    assert_eq!(e.flags(), estimate_flags::COLD_START);
    assert_eq!(e.status_code(), estimate_status::SOLVED);

    let model = stand_in::model(BODY_WEIGHT_N);
    let p = model
        .diagonal_problem::<12>(&LCP.evaluate(s.flexion_rad).unwrap(), &s)
        .unwrap();
    let direct = DualNewton::<f32, 12, 3>::new(Settings::default())
        .unwrap()
        .solve(&p, None);
    // The active-set solver on the dense form agrees within the f32 tolerance of the clarabel
    // comparisons (max(0.05 N, 1e-4 relative)).
    let active = Solver::<f32, 12, 3>::new(Settings::default())
        .unwrap()
        .solve(&p.to_dense(), None);
    let w = f64::from(BODY_WEIGHT_N);
    for k in 10..12 {
        let (a, b) = (f64::from(direct.x[k]) * w, f64::from(active.x[k]) * w);
        assert!(
            (a - b).abs() <= 0.05f64.max(1e-4 * b.abs()),
            "{a} N vs {b} N"
        );
    }
    let (m, l, g) = model.forces(&direct.x);
    assert_eq!(
        bits(&e),
        bits(&Estimate {
            medial_n: m,
            lateral_n: l,
            total_n: m + l,
            group_force_n: g,
            ..e
        })
    );
    assert_eq!(e.total_n, e.medial_n + e.lateral_n);
    assert!(
        e.medial_n > e.lateral_n,
        "abduction moment loads the medial side"
    );
}

/// A slowly varying sequence warm-starts after the first sample; a flexion jump beyond
/// `jump_flexion_rad` (10°) or a load jump beyond `jump_force_n` (500 N) starts cold.
#[test]
fn warm_on_smooth_input_cold_on_jumps() {
    let mut e = estimator();
    assert_eq!(
        e.step(&sample(20.0, -800.0, -20.0, 20.0)).start,
        Start::Cold
    );
    let next = e.step(&sample(20.5, -810.0, -20.5, 21.0));
    assert!(next.is_solved());
    assert_eq!(next.start, Start::Warm);
    assert_eq!(next.flags() & estimate_flags::COLD_START, 0);
    assert_eq!(
        e.step(&sample(32.0, -810.0, -20.5, 21.0)).start,
        Start::Cold
    );
    assert_eq!(
        e.step(&sample(32.0, -1400.0, -20.5, 21.0)).start,
        Start::Cold
    );
    assert_eq!(
        e.step(&sample(32.0, -1400.0, -20.5, 21.0)).start,
        Start::Warm
    );
}

/// A sample the model cannot balance (a 900 N·m extension moment is beyond the extensors'
/// ≈ 250 N·m) is Infeasible: the estimate holds the last good forces, says so, and the next
/// sample starts cold. Rejected samples hold too and solve nothing.
#[test]
fn failures_hold_the_last_good_estimate() {
    let mut e = estimator();
    let good = e.step(&sample(30.0, -900.0, -20.0, 30.0));
    assert!(good.is_solved());
    let bad = e.step(&sample(30.0, -900.0, -20.0, 900.0));
    assert_eq!(bad.status, EstimateStatus::Qp(Status::Infeasible));
    assert_eq!(bad.status_code(), estimate_status::INFEASIBLE);
    assert!(bad.held);
    assert_eq!(bits(&bad), bits(&good));
    let after = e.step(&sample(30.0, -900.0, -20.0, 30.0));
    assert!(after.is_solved() && after.start == Start::Cold);

    let rejected = e.step(&sample(f32::NAN, -900.0, -20.0, 30.0));
    assert_eq!(
        rejected.status,
        EstimateStatus::Rejected(Rejection::NonFiniteFlexion)
    );
    assert_eq!(rejected.status_code(), estimate_status::SAMPLE_REJECTED);
    assert!(rejected.held && rejected.iterations == 0 && rejected.flags() == 0);
    assert_eq!(bits(&rejected), bits(&after));
}

/// Before any success the held forces are zero.
#[test]
fn held_before_the_first_success_is_zero() {
    let e = estimator().step(&sample(30.0, -900.0, -20.0, 900.0));
    assert!(e.held && e.medial_n == 0.0 && e.total_n == 0.0);
    assert!(e.group_force_n.iter().all(|&f| f == 0.0));
}

/// Flexion beyond the trajectory's 0–120° but within the plausible −30°..150° is clamped and
/// flagged (the estimate equals the one at the range end); beyond that it is rejected.
#[test]
fn flexion_is_clamped_or_rejected() {
    let at_end = estimator().step(&sample(120.0, -700.0, -10.0, 20.0));
    let beyond = estimator().step(&sample(135.0, -700.0, -10.0, 20.0));
    assert!(beyond.is_solved() && beyond.flexion_clamped && !at_end.flexion_clamped);
    assert_eq!(
        beyond.flags() & estimate_flags::FLEXION_CLAMPED,
        estimate_flags::FLEXION_CLAMPED
    );
    assert_eq!(bits(&beyond), bits(&at_end));
    let below = estimator().step(&sample(-5.0, -700.0, -10.0, 20.0));
    assert!(below.is_solved() && below.flexion_clamped);
    for deg in [-40.0, 160.0, 1e30] {
        let e = estimator().step(&sample(deg, -700.0, -10.0, 20.0));
        assert_eq!(
            e.status,
            EstimateStatus::Rejected(Rejection::FlexionOutOfRange),
            "{deg}"
        );
    }
}

#[test]
fn invalid_configurations_are_refused() {
    let mut config = stand_in::config(BODY_WEIGHT_N);
    config.limits.max_iterations = 0;
    assert!(matches!(
        DefaultEstimator::new(&config),
        Err(ConfigError::Limits(_))
    ));
}

/// The status every input deserves, from the input alone.
fn expected_rejection(s: &Sample, l: &Limits) -> Option<Rejection> {
    if !s.flexion_rad.is_finite() {
        Some(Rejection::NonFiniteFlexion)
    } else if s.flexion_rad < l.flexion_min_rad || s.flexion_rad > l.flexion_max_rad {
        Some(Rejection::FlexionOutOfRange)
    } else if !s.force_n.iter().chain(&s.moment_nm).all(|v| v.is_finite()) {
        Some(Rejection::NonFiniteLoad)
    } else if s.force_n.iter().any(|v| v.abs() > l.force_max_n) {
        Some(Rejection::ForceOutOfRange)
    } else if s.moment_nm.iter().any(|v| v.abs() > l.moment_max_nm) {
        Some(Rejection::MomentOutOfRange)
    } else {
        None
    }
}

/// Any f32 (NaN, ±∞, subnormal, huge) half of the time, a plausible value otherwise.
fn value(plausible: std::ops::Range<f32>) -> impl Strategy<Value = f32> {
    prop_oneof![any::<f32>(), plausible, Just(f32::NAN), Just(f32::INFINITY)]
}

fn samples() -> impl Strategy<Value = Sample> {
    (
        value(-0.7..2.7),
        proptest::array::uniform3(value(-3000.0..3000.0)),
        proptest::array::uniform3(value(-100.0..100.0)),
    )
        .prop_map(|(flexion_rad, force_n, moment_nm)| Sample {
            flexion_rad,
            force_n,
            moment_nm,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Sequences of arbitrary samples: no panic, the status the input deserves, held forces
    /// on every failure, finite forces always, flags consistent with the flexion; and a second
    /// estimator fed the same sequence gives bit-identical estimates.
    #[test]
    fn arbitrary_input_never_panics_and_is_deterministic(seq in proptest::collection::vec(samples(), 1..12)) {
        let mut a = estimator();
        let mut b = estimator();
        let limits = *a.limits();
        let mut last_good = bits(&Estimate::<DEFAULT_GROUPS>::initial(EstimateStatus::Qp(Status::Solved)));
        for s in &seq {
            let e = a.step(s);
            let twin = b.step(s);
            prop_assert_eq!(bits(&e), bits(&twin));
            prop_assert_eq!((e.status, e.iterations, e.start, e.flags()), (twin.status, twin.iterations, twin.start, twin.flags()));
            match expected_rejection(s, &limits) {
                Some(r) => {
                    prop_assert_eq!(e.status, EstimateStatus::Rejected(r));
                    prop_assert_eq!(e.status_code(), estimate_status::SAMPLE_REJECTED);
                }
                None => {
                    let outside = s.flexion_rad < LCP.flexion_min_rad || s.flexion_rad > LCP.flexion_max_rad;
                    prop_assert_eq!(e.flexion_clamped, outside);
                    prop_assert!(matches!(e.status, EstimateStatus::Qp(_)));
                }
            }
            prop_assert!(e.group_force_n.iter().chain(&[e.medial_n, e.lateral_n, e.total_n]).all(|v| v.is_finite()));
            if e.is_solved() {
                prop_assert!(!e.held);
                last_good = bits(&e);
            } else {
                prop_assert!(e.held);
                prop_assert_eq!(bits(&e), last_good);
            }
        }
    }
}

/// Worst-case iterations over a grid of flexion (0–120° every 5°) × axial force (0.5–4 BW) ×
/// adduction moment (−60..+10 N·m) × flexion moment (−60..+100 N·m), cold (a fresh estimator
/// per point) and warm (sweeping flexion in 1° steps through each load, so that each grid
/// point follows a small change). The cap (100) must never be reached; the counts are printed.
#[test]
fn worst_case_iterations_over_a_grid() {
    let axial = [-350.0f32, -700.0, -1400.0, -2100.0, -2800.0];
    let moment_x = [-60.0f32, -40.0, -20.0, 0.0, 10.0];
    let moment_z = [-60.0f32, -30.0, 0.0, 30.0, 60.0, 100.0];
    let (mut cold_max, mut warm_max, mut solved, mut total) = (0u16, 0u16, 0, 0);
    let mut warm_solves = 0;
    for &fy in &axial {
        for &mx in &moment_x {
            for &mz in &moment_z {
                let mut sweep = estimator();
                for deg in 0..=120u16 {
                    let s = sample(f32::from(deg), fy, mx, mz);
                    let warm = sweep.step(&s);
                    assert_ne!(warm.status, EstimateStatus::Qp(Status::MaxIterations));
                    if warm.start == Start::Warm {
                        warm_solves += 1;
                        warm_max = warm_max.max(warm.iterations);
                    }
                    if deg % 5 == 0 {
                        let cold = estimator().step(&s);
                        assert_ne!(cold.status, EstimateStatus::Qp(Status::MaxIterations));
                        cold_max = cold_max.max(cold.iterations);
                        total += 1;
                        solved += usize::from(cold.is_solved());
                    }
                }
            }
        }
    }
    eprintln!(
        "grid: {solved}/{total} points solved; worst iterations cold {cold_max}, warm {warm_max} \
         ({warm_solves} warm solves); cap 100"
    );
    assert!(cold_max < 100 && warm_max < 100);
    // Loads within the stand-in's strength: most of the grid must be feasible.
    assert!(solved * 10 >= total * 8, "{solved}/{total}");
}

/// `configure_in` builds in place an estimator that behaves like `new`'s, reconfigures one
/// already there (forgetting its warm start), and leaves the slot untouched on a bad config.
#[test]
fn configure_in_builds_reconfigures_and_keeps_the_old_configuration_on_error() {
    let config = stand_in::config(BODY_WEIGHT_N);
    let s = sample(25.0, -900.0, -25.0, 30.0);
    let mut slot = None;
    let reference = estimator().step(&s);
    let built = DefaultEstimator::configure_in(&mut slot, &config)
        .unwrap()
        .step(&s);
    assert_eq!(bits(&built), bits(&reference));
    assert_eq!(built.start, Start::Cold);

    let heavier = stand_in::config(2.0 * BODY_WEIGHT_N);
    let e = DefaultEstimator::configure_in(&mut slot, &heavier)
        .unwrap()
        .step(&s);
    let fresh = DefaultEstimator::new(&heavier).unwrap().step(&s);
    assert_eq!((bits(&e), e.start), (bits(&fresh), Start::Cold));

    let mut bad = config;
    bad.limits.max_iterations = 0;
    assert!(DefaultEstimator::configure_in(&mut slot, &bad).is_err());
    // Still the heavier configuration, warm from its last sample (same optimum, other
    // rounding than the cold solve: a few ulp).
    let e = slot.as_mut().unwrap().step(&s);
    assert_eq!(e.start, Start::Warm);
    for (a, b) in [(e.medial_n, fresh.medial_n), (e.lateral_n, fresh.lateral_n)] {
        assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{a} vs {b}");
    }
}

/// The per-tick budget: with an iteration cap of one step, a sample whose solve needs more is
/// answered at once with the last good forces flagged `BUDGET_EXCEEDED` (status
/// `MAX_ITERATIONS`), and the following ticks resume from where it stopped, so that after as
/// many ticks as the uncapped solve takes steps the estimate is that solve's, bit for bit.
#[test]
fn a_capped_solve_holds_flags_and_resumes_next_tick() {
    let mut config = stand_in::config(BODY_WEIGHT_N);
    config.limits.max_iterations = 1;
    config.limits.warm_max_iterations = 1;
    let mut capped = DefaultEstimator::new(&config).unwrap();
    let first = sample(20.0, -800.0, -20.0, 20.0);
    // One tick with one step each: flexion 20°, then a load the first solution does not fit.
    let mut good = None;
    for _ in 0..20 {
        let e = capped.step(&first);
        if e.is_solved() {
            good = Some(e);
            break;
        }
    }
    let good = good.expect("the first sample solves within 20 ticks");
    // A sample whose uncapped solve (cold: it jumps from the first) takes several steps.
    let (s, full) = [
        sample(20.0, -1500.0, -45.0, 60.0),
        sample(60.0, -2100.0, 5.0, 90.0),
        sample(90.0, -2800.0, -60.0, -50.0),
        sample(5.0, -350.0, 10.0, 100.0),
        sample(45.0, -1400.0, -60.0, 100.0),
        sample(110.0, -700.0, 0.0, 60.0),
    ]
    .into_iter()
    .map(|s| {
        let mut reference = estimator();
        reference.step(&first);
        (s, reference.step(&s))
    })
    .find(|(_, e)| e.is_solved() && e.iterations > 1)
    .expect("a sample that takes more than one step");
    let mut ticks = 0u16;
    let last = loop {
        let e = capped.step(&s);
        ticks += 1;
        if e.status != EstimateStatus::Qp(Status::MaxIterations) || ticks > 50 {
            break e;
        }
        assert_eq!(e.status_code(), estimate_status::MAX_ITERATIONS);
        assert_ne!(e.flags() & estimate_flags::BUDGET_EXCEEDED, 0);
        assert!(e.held && e.iterations == 1);
        assert_eq!(bits(&e), bits(&good), "held forces are the last good ones");
    };
    assert!(last.is_solved(), "{last:?}");
    assert_eq!(last.flags() & estimate_flags::BUDGET_EXCEEDED, 0);
    assert!(ticks > 1, "the cap bit");
    // The same steps, one per tick (the last tick takes its step or only confirms it).
    assert!(
        u32::from(ticks - 1) + u32::from(last.iterations) == u32::from(full.iterations),
        "{ticks} ticks, {} vs {} steps",
        last.iterations,
        full.iterations
    );
    assert_eq!(bits(&last), bits(&full));
}

/// A sample far outside the calibration set (issue 16): a model with a strong prior on the
/// axial force and the adduction moment, calibrated on gait-like loads (−3..−0.5 BW axial,
/// −0.1..0.02 BW·m adduction), gets a stair-fall-like sample of −12 BW and −0.5 BW·m. The
/// estimate is flagged `OUT_OF_CALIBRATION`, its prior is the one of the sample clamped to the
/// range (the QP's linear term equals that of the clamped sample, bit for bit), it still solves
/// and balances the knee, and every force stays within its physical bounds: groups in
/// `[0, a_max f_max]`, contacts ≥ 0 and, in axial sum, at most the pull of every group at its
/// bound plus the axial load. A sample inside the range is not flagged.
#[test]
fn a_sample_outside_the_calibration_set_is_flagged_and_bounded() {
    let mut config = stand_in::config(BODY_WEIGHT_N);
    let m = &mut config.model;
    m.activation_max = 3.0;
    m.load_min = [-0.2, -3.0, -0.2, -0.1, -0.02, -0.05];
    m.load_max = [0.2, -0.5, 0.2, 0.02, 0.02, 0.15];
    // Vasti, TFL and the gastrocnemii driven by the axial load and the adduction moment.
    for (j, c_fy, c_mx) in [(0, -400.0, 0.0), (8, -80.0, -2000.0), (6, -300.0, 500.0)] {
        m.groups[j].prior_n[0] = 50.0;
        m.groups[j].prior_n[2] = c_fy;
        m.groups[j].prior_n[4] = c_mx;
    }
    let w = BODY_WEIGHT_N;
    let inside = Sample {
        flexion_rad: 0.3,
        force_n: [0.05 * w, -2.0 * w, 0.02 * w],
        moment_nm: [-0.05 * w, 0.01 * w, 0.05 * w],
    };
    let far = Sample {
        force_n: [0.6 * w, -12.0 * w, -0.5 * w],
        moment_nm: [-0.5 * w, 0.1 * w, 0.4 * w],
        ..inside
    };
    let mut est = DefaultEstimator::new(&config).unwrap();
    let e_in = est.step(&inside);
    assert!(e_in.is_solved() && !e_in.out_of_calibration, "{e_in:?}");
    assert_eq!(e_in.flags() & estimate_flags::OUT_OF_CALIBRATION, 0);
    est.reset();
    let e = est.step(&far);
    assert!(e.is_solved() && !e.held, "{e:?}");
    assert!(e.out_of_calibration);
    assert_ne!(e.flags() & estimate_flags::OUT_OF_CALIBRATION, 0);
    // The prior saw the clamped load: the QP's f is that of the sample at the range's edge.
    let clamped = Sample {
        force_n: [0.2 * w, -3.0 * w, -0.2 * w],
        moment_nm: [-0.1 * w, 0.02 * w, 0.15 * w],
        ..inside
    };
    let (p_far, _) = est.diagonal_problem(&far).unwrap();
    let (p_edge, _) = est.diagonal_problem(&clamped).unwrap();
    assert_eq!(p_far.f.map(f32::to_bits), p_edge.f.map(f32::to_bits));
    assert_ne!(p_far.b, p_edge.b, "the balance sees the sample's own load");
    let model = &config.model;
    let mut pull_n = 0.0;
    for (g, f) in model.groups.iter().zip(e.group_force_n) {
        let upper = model.activation_max * g.f_max_n;
        assert!(
            f >= 0.0 && f <= upper * (1.0 + 1e-5),
            "group {f} N of {upper} N"
        );
        pull_n += upper;
    }
    let axial_bound = pull_n + far.force_n[1].abs();
    assert!(e.medial_n >= 0.0 && e.lateral_n >= 0.0, "{e:?}");
    assert!(
        e.total_n <= axial_bound,
        "{} N > {axial_bound} N",
        e.total_n
    );
    // Balance of the axial row, recomputed: Σ f d_y − N_m − N_l = F_y (0.05 N + 1e-4 relative).
    let contact = LCP.evaluate(far.flexion_rad).unwrap();
    let theta = contact.flexion_rad;
    let mut axial = -(f64::from(e.medial_n) + f64::from(e.lateral_n));
    for (g, f) in model.groups.iter().zip(e.group_force_n) {
        let d = g.direction.sample(theta).position_m.map(f64::from);
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        axial += f64::from(f) * d[1] / len;
    }
    let fy = f64::from(far.force_n[1]);
    assert!(
        (axial - fy).abs() <= 0.05 + 1e-4 * fy.abs(),
        "{axial} vs {fy}"
    );
}
