//! Warm starts: from the optimal set (0–1 iterations, same answer), from wrong sets (still
//! converges), from singular sets (cold fallback), and determinism across calls.

use proptest::prelude::*;

use super::oracle::f64_allowance;
use super::random::{build, spec};
use super::{bits, kkt, max_abs_diff};
use crate::qp::{ActiveSet, Problem, Settings, Side, Solver, Start, Status};

fn side(code: u8) -> Side {
    match code % 4 {
        0 => Side::Inactive,
        1 => Side::Lower,
        2 => Side::Upper,
        _ => Side::Fixed,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn warm_from_the_optimal_set_is_immediate(s in spec(5, 2, Some(true))) {
        let p = build::<5, 2>(&s);
        let mut solver = Solver::<f64, 5, 2>::new(Settings::default()).unwrap();
        let cold = solver.solve(&p, None);
        prop_assert_eq!(cold.status, Status::Solved);
        let warm = solver.solve(&p, Some(&cold.active));
        prop_assert_eq!(warm.status, Status::Solved);
        prop_assert_eq!(warm.start, Start::Warm);
        prop_assert!(warm.iterations <= 1, "{} iterations", warm.iterations);
        let extra = f64_allowance(&p);
        let d = max_abs_diff(&warm.x, &cold.x);
        prop_assert!(d <= 1e-12 + extra, "|x_warm - x_cold| = {d:e}");
        kkt(&p, &warm).assert_within(1e-12, 1e-10 + extra, 1e-10, 1e-10 + extra);
    }

    #[test]
    fn warm_from_a_wrong_set_converges(
        s in spec(5, 2, None),
        codes in prop::collection::vec(any::<u8>(), 7),
    ) {
        let p = build::<5, 2>(&s);
        let mut set = ActiveSet::<5, 2>::default();
        for (slot, &c) in set.bounds.iter_mut().chain(set.rows.iter_mut()).zip(&codes) {
            *slot = side(c);
        }
        let mut solver = Solver::<f64, 5, 2>::new(Settings::default()).unwrap();
        let cold = solver.solve(&p, None);
        let warm = solver.solve(&p, Some(&set));
        prop_assert_eq!(warm.status, cold.status);
        prop_assert!(warm.iterations <= Settings::<f64>::default().max_iterations);
        if cold.status == Status::Solved {
            let extra = f64_allowance(&p);
            let d = max_abs_diff(&warm.x, &cold.x);
            prop_assert!(d <= 1e-9 + extra, "|x_warm - x_cold| = {d:e}");
            kkt(&p, &warm).assert_within(1e-12, 1e-10 + extra, 1e-10, 1e-10 + extra);
        }
    }

    /// Same inputs, same bits: whatever the solver solved before, and whether it is fresh.
    #[test]
    fn identical_inputs_give_identical_bits(
        s1 in spec(4, 2, None),
        s2 in spec(4, 2, None),
        codes in prop::collection::vec(any::<u8>(), 6),
    ) {
        let (p1, p2) = (build::<4, 2>(&s1), build::<4, 2>(&s2));
        let mut set = ActiveSet::<4, 2>::default();
        for (slot, &c) in set.bounds.iter_mut().chain(set.rows.iter_mut()).zip(&codes) {
            *slot = side(c);
        }
        let fresh = |p: &Problem<f64, 4, 2>, w: Option<&ActiveSet<4, 2>>| {
            Solver::<f64, 4, 2>::new(Settings::default()).unwrap().solve(p, w)
        };
        let mut reused = Solver::<f64, 4, 2>::new(Settings::default()).unwrap();
        let a = reused.solve(&p1, Some(&set));
        let _ = reused.solve(&p2, None);
        let b = reused.solve(&p1, Some(&set));
        prop_assert_eq!(bits(&a), bits(&b));
        prop_assert_eq!(bits(&a), bits(&fresh(&p1, Some(&set))));
        let c = reused.solve(&p1, None);
        prop_assert_eq!(bits(&c), bits(&fresh(&p1, None)));
    }
}

#[test]
fn singular_warm_set_falls_back_to_cold() {
    // Row 0 is x₀ itself: holding both it and the bound on x₀ is a dependent working set.
    let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [-3.0, 0.0]);
    p.set_bounds(0, -1.0, 1.0).set_row(0, [1.0, 0.0], -2.0, 2.0);
    let mut set = ActiveSet::<2, 1>::default();
    set.bounds[0] = Side::Upper;
    set.rows[0] = Side::Upper;
    let s = Solver::<f64, 2, 1>::new(Settings::default())
        .unwrap()
        .solve(&p, Some(&set));
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.start, Start::ColdAfterWarm);
    assert_eq!(s.x, [1.0, 0.0]);
    assert_eq!(s.active.bounds[0], Side::Upper);
}

#[test]
fn warm_cap_hands_over_to_cold_with_the_budget_left() {
    // Box [0, 1]⁴, optimum at the upper side on every axis; warm set says lower everywhere.
    let mut p = Problem::<f64, 4, 1>::new(
        core::array::from_fn(|i| core::array::from_fn(|j| if i == j { 1.0 } else { 0.0 })),
        [-5.0; 4],
    );
    for j in 0..4 {
        p.set_bounds(j, 0.0, 1.0);
    }
    let wrong = ActiveSet::<4, 1> {
        bounds: [Side::Lower; 4],
        rows: [Side::Inactive],
    };
    let settings = Settings {
        max_iterations: 20,
        warm_max_iterations: 2,
        ..Settings::default()
    };
    let s = Solver::<f64, 4, 1>::new(settings)
        .unwrap()
        .solve(&p, Some(&wrong));
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.start, Start::ColdAfterWarm);
    // 2 warm removals, then 4 cold additions.
    assert_eq!(s.iterations, 2 + 4);
    assert_eq!(s.x, [1.0; 4]);
    // With a generous warm cap the warm attempt itself finishes: 4 removals + 4 additions.
    let settings = Settings {
        warm_max_iterations: 20,
        ..settings
    };
    let s = Solver::<f64, 4, 1>::new(settings)
        .unwrap()
        .solve(&p, Some(&wrong));
    assert_eq!(
        (s.status, s.start, s.iterations),
        (Status::Solved, Start::Warm, 8)
    );
}
