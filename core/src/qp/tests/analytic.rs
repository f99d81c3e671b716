//! Closed-form cases, infeasibility, the iteration cap, settings, status text and size.

use super::kkt;
use crate::qp::{
    KNEE_SOLVER_F32_BYTES, Problem, Real, Settings, SettingsError, Side, Solver, Start, Status,
};

fn solver<T: Real, const N: usize, const M: usize>() -> Solver<T, N, M> {
    Solver::new(Settings::default()).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn unconstrained_minimum_is_minus_h_inverse_f() {
    // H = [[2, .5], [.5, 1]], f = (1, −1): H⁻¹ = [[1, −.5], [−.5, 2]] / 1.75.
    let p = Problem::<f64, 2, 1>::new([[2.0, 0.5], [0.5, 1.0]], [1.0, -1.0]);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.iterations, 0);
    assert!(close(s.x[0], -(1.0 + 0.5) / 1.75, 1e-15), "{:?}", s.x);
    assert!(close(s.x[1], -(-0.5 - 2.0) / 1.75, 1e-15), "{:?}", s.x);
    assert!(s.active.is_empty());
}

#[test]
fn one_active_bound() {
    // min ½‖x‖² − 2x₀ + ½x₁ with x₀ ≤ 1: x = (1, −½), z₀ = −(x₀ − 2) = 1 ≥ 0 at the upper side.
    let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [-2.0, 0.5]);
    p.set_bounds(0, -5.0, 1.0);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.iterations, 1);
    assert_eq!(s.x, [1.0, -0.5]);
    assert!(close(s.z[0], 1.0, 1e-15) && s.z[1] == 0.0, "{:?}", s.z);
    assert_eq!(s.active.bounds, [Side::Upper, Side::Inactive]);
    kkt(&p, &s).assert_within(1e-15, 0.0, 0.0, 0.0);
}

#[test]
fn one_active_lower_row_has_non_positive_multiplier() {
    // min ½‖x‖² s.t. x₀ + x₁ ≥ 2: x = (1, 1), y = −1 (lower side).
    let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_row(0, [1.0, 1.0], 2.0, 1e30);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert!(
        close(s.x[0], 1.0, 1e-15) && close(s.x[1], 1.0, 1e-15),
        "{:?}",
        s.x
    );
    assert!(close(s.y[0], -1.0, 1e-15), "{:?}", s.y);
    assert_eq!(s.active.rows, [Side::Lower]);
}

#[test]
fn equality_constrained_closed_form() {
    // x = x0 + H⁻¹a (b − a·x0) / (aᵀH⁻¹a), y = −(b − a·x0) / (aᵀH⁻¹a).
    let h = [2.0, 4.0, 8.0];
    let f = [1.0, 0.0, -1.0];
    let a = [1.0, 2.0, 2.0];
    let b = 3.0;
    let mut p =
        Problem::<f64, 3, 1>::new([[h[0], 0.0, 0.0], [0.0, h[1], 0.0], [0.0, 0.0, h[2]]], f);
    p.set_equality(0, a, b);
    let x0: Vec<f64> = (0..3).map(|i| -f[i] / h[i]).collect();
    let ax0: f64 = (0..3).map(|i| a[i] * x0[i]).sum();
    let aha: f64 = (0..3).map(|i| a[i] * a[i] / h[i]).sum();
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(
        s.iterations, 0,
        "equalities are in the working set from the start"
    );
    for i in 0..3 {
        let want = x0[i] + a[i] / h[i] * (b - ax0) / aha;
        assert!(
            close(s.x[i], want, 1e-14),
            "x[{i}] = {} want {want}",
            s.x[i]
        );
    }
    assert!(close(s.y[0], -(b - ax0) / aha, 1e-14), "{:?}", s.y);
    assert_eq!(s.active.rows, [Side::Fixed]);
}

#[test]
fn fixed_variable_is_an_equality_with_free_multiplier() {
    // x₁ fixed at 2 (x_lower = x_upper); min ½‖x‖²: z₁ = −2 (negative is fine: it is free).
    let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_bounds(1, 2.0, 2.0);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.x, [0.0, 2.0]);
    assert_eq!(s.z[1], -2.0);
    assert_eq!(s.active.bounds[1], Side::Fixed);
}

#[test]
fn redundant_consistent_equality_is_accepted() {
    // x₀ + x₁ = 1 twice (second scaled): redundant, its multiplier is 0.
    let mut p = Problem::<f64, 2, 2>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_equality(0, [1.0, 1.0], 1.0)
        .set_equality(1, [2.0, 2.0], 2.0);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert!(
        close(s.x[0], 0.5, 1e-15) && close(s.x[1], 0.5, 1e-15),
        "{:?}",
        s.x
    );
    assert!(close(s.y[0], -0.5, 1e-15) && s.y[1] == 0.0, "{:?}", s.y);
    kkt(&p, &s).assert_within(1e-15, 1e-15, 0.0, 0.0);
}

#[test]
fn contradicting_bounds_are_infeasible() {
    let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_bounds(1, 1.0, 0.5);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Infeasible);
    assert_eq!(s.iterations, 0);
}

#[test]
fn contradicting_equalities_are_infeasible() {
    let mut p = Problem::<f64, 2, 2>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_equality(0, [1.0, 1.0], 1.0)
        .set_equality(1, [2.0, 2.0], 3.0);
    assert_eq!(solver().solve(&p, None).status, Status::Infeasible);
}

#[test]
fn equality_outside_the_box_is_infeasible() {
    // x₀ + x₁ = 3 with 0 ≤ x ≤ 1: detected by the dual ray (no multiplier can block).
    let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_equality(0, [1.0, 1.0], 3.0)
        .set_bounds(0, 0.0, 1.0)
        .set_bounds(1, 0.0, 1.0);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Infeasible);
    assert!(s.iterations >= 1);
}

#[test]
fn parallel_rows_with_disjoint_sides_are_infeasible() {
    // a·x ≤ 0 and a·x ≥ 1 through two rows (the daqp#82 duplicate-row shape).
    let mut p = Problem::<f32, 2, 2>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_row(0, [1.0, -1.0], -1e30, 0.0)
        .set_row(1, [1.0, -1.0], 1.0, 1e30);
    assert_eq!(solver().solve(&p, None).status, Status::Infeasible);
}

#[test]
fn zero_rows_are_inert_or_infeasible() {
    let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [1.0, 1.0]);
    p.set_row(0, [0.0, 0.0], -1.0, 1.0); // 0 ∈ [−1, 1]: satisfied whatever x is
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.x, [-1.0, -1.0]);
    p.set_row(0, [0.0, 0.0], 1.0, 2.0); // 0 ∈ [1, 2]: never
    assert_eq!(solver().solve(&p, None).status, Status::Infeasible);
}

#[test]
fn duplicated_opposite_rows_solve() {
    // a·x ≤ 1 and −a·x ≤ −1 pin a·x = 1 through two inequalities.
    let mut p = Problem::<f64, 2, 2>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
    p.set_row(0, [1.0, 1.0], -1e30, 1.0)
        .set_row(1, [-1.0, -1.0], -1e30, -1.0);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert!(close(s.x[0] + s.x[1], 1.0, 1e-15), "{:?}", s.x);
    kkt(&p, &s).assert_within(1e-15, 1e-15, 0.0, 1e-15);
}

/// min ½‖x − c‖² over the box [0, 1]⁴ with c outside on every axis: 4 additions cold.
fn four_bounds_problem() -> Problem<f64, 4, 1> {
    let mut h = [[0.0; 4]; 4];
    for (i, row) in h.iter_mut().enumerate() {
        row[i] = 1.0 + i as f64;
    }
    let mut p = Problem::new(h, [-3.0, 2.0, -9.0, 5.0]);
    for j in 0..4 {
        p.set_bounds(j, 0.0, 1.0);
    }
    p
}

#[test]
fn iteration_cap_is_respected() {
    let p = four_bounds_problem();
    let full = solver().solve(&p, None);
    assert_eq!(full.status, Status::Solved);
    assert_eq!(full.iterations, 4);
    for cap in 1..4 {
        let settings = Settings {
            max_iterations: cap,
            warm_max_iterations: cap,
            ..Settings::default()
        };
        let s = Solver::<f64, 4, 1>::new(settings).unwrap().solve(&p, None);
        assert_eq!(s.status, Status::MaxIterations, "cap {cap}");
        assert_eq!(s.iterations, cap);
        // Warm from nothing useful, with the warm budget smaller than the total.
        let settings = Settings {
            max_iterations: cap,
            warm_max_iterations: cap / 2,
            ..Settings::default()
        };
        let warm = full.active.rows.map(|_| Side::Inactive);
        let mut set = full.active;
        set.rows = warm;
        set.bounds = [Side::Lower; 4]; // wrong on every axis
        let s = Solver::<f64, 4, 1>::new(settings)
            .unwrap()
            .solve(&p, Some(&set));
        assert!(
            s.iterations <= cap,
            "cap {cap}: {} iterations",
            s.iterations
        );
    }
}

#[test]
fn settings_validation() {
    let ok = Settings::<f32>::default();
    assert_eq!(ok.validate(), Ok(()));
    let zero = Settings {
        max_iterations: 0,
        warm_max_iterations: 0,
        ..ok
    };
    assert_eq!(zero.validate(), Err(SettingsError::ZeroIterations));
    let warm = Settings {
        warm_max_iterations: ok.max_iterations + 1,
        ..ok
    };
    assert_eq!(
        warm.validate(),
        Err(SettingsError::WarmCapExceedsTotal {
            warm: 101,
            total: 100
        })
    );
    for bad in [f32::NAN, f32::INFINITY, 0.0, -1e-6] {
        let s = Settings {
            primal_tol: bad,
            ..ok
        };
        assert_eq!(
            s.validate(),
            Err(SettingsError::BadTolerance { name: "primal_tol" })
        );
        let s = Settings {
            dual_tol: bad,
            ..ok
        };
        assert_eq!(
            s.validate(),
            Err(SettingsError::BadTolerance { name: "dual_tol" })
        );
    }
    let s = Settings {
        pivot_tol: 1.0,
        ..ok
    };
    assert_eq!(
        s.validate(),
        Err(SettingsError::BadTolerance { name: "pivot_tol" })
    );
    assert!(Solver::<f32, 2, 1>::new(zero).is_err());
    let text = warm.validate().unwrap_err().to_string();
    assert!(text.contains("warm_max_iterations (101)"), "{text}");
}

#[test]
fn not_positive_definite_hessian() {
    for h in [
        [[1.0, 2.0], [2.0, 1.0]],
        [[0.0, 0.0], [0.0, 1.0]],
        [[-1.0, 0.0], [0.0, 1.0]],
    ] {
        let p = Problem::<f64, 2, 1>::new(h, [0.0, 0.0]);
        let s = solver().solve(&p, None);
        assert_eq!(s.status, Status::NotPositiveDefinite, "{h:?}");
        assert_eq!(s.iterations, 0);
    }
}

#[test]
fn non_finite_input_anywhere_is_rejected_without_iterating() {
    let base = four_bounds_problem();
    let mut cases = Vec::new();
    for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for k in 0..7 {
            let mut p = base;
            match k {
                0 => p.H[3][0] = v, // lower triangle: not read, still checked
                1 => p.f[2] = v,
                2 => p.A[0][1] = v,
                3 => p.b_lower[0] = v,
                4 => p.b_upper[0] = v,
                5 => p.x_lower[3] = v,
                _ => p.x_upper[0] = v,
            }
            cases.push(p);
        }
    }
    for p in &cases {
        let s = solver().solve(p, None);
        assert_eq!(s.status, Status::NonFiniteInput);
        assert_eq!((s.iterations, s.start), (0, Start::Cold));
    }
}

#[test]
fn status_display_and_predicate() {
    assert!(Status::Solved.is_solved());
    assert!(!Status::Infeasible.is_solved());
    assert_eq!(Status::MaxIterations.to_string(), "iteration cap reached");
    assert_eq!(
        Status::NonFiniteInput.to_string(),
        "non-finite input (NaN or infinity)"
    );
}

#[test]
fn knee_sized_f32_solver_size() {
    // Documented in the module docs; the RAM budget of the device.
    assert_eq!(core::mem::size_of::<Solver<f32, 12, 3>>(), 1760);
    assert_eq!(KNEE_SOLVER_F32_BYTES, 1760);
    assert_eq!(core::mem::size_of::<Solver<f64, 12, 3>>(), 3424);
}

#[test]
fn objective_matches_the_quadratic_form() {
    let mut p = Problem::<f64, 2, 1>::new([[2.0, 0.5], [-7.0, 1.0]], [1.0, -1.0]);
    p.f = [1.0, -1.0];
    // Lower triangle ignored: ½(2·1 + 2·0.5·1·2 + 1·4) + (1 − 2) = ½·8 − 1 = 3.
    assert!(close(p.objective(&[1.0, 2.0]), 3.0, 1e-15));
}

/// The shape of a property case that once failed CI (warm.rs, `warm_from_a_wrong_set_converges`):
/// three variables pinned at 0 by zero-width bounds, an equality that pins a fourth, and a
/// lower row that can only be met through a variable it nearly misses (coefficient `e`). The
/// optimum is `x₃ = b / e ≈ 4e4`, far off the unit scale, and its side residuals are
/// rounding relative to terms of that size.
#[test]
fn far_optimum_through_a_nearly_orthogonal_row() {
    let e = 2e-5;
    let (a1, b) = (0.19, 0.85);
    let h = [
        [2.0, 0.3, 0.0, 0.1, 0.0],
        [0.3, 1.5, 0.2, 0.0, 0.0],
        [0.0, 0.2, 1.0, 0.4, 0.1],
        [0.1, 0.0, 0.4, 1.2, 0.0],
        [0.0, 0.0, 0.1, 0.0, 0.9],
    ];
    let mut p = Problem::<f64, 5, 2>::new(h, [0.5, -1.0, 0.3, 0.2, -0.4]);
    let n0 = (0.36f64 + 0.25 + 0.04 + 0.49).sqrt();
    p.set_equality(0, [0.6 / n0, 0.5 / n0, -0.2 / n0, 0.0, 0.7 / n0], 0.0);
    let n1 = (a1 * a1 + e * e + 0.98f64 * 0.98).sqrt();
    p.set_row(1, [0.0, a1 / n1, 0.0, e / n1, -0.98 / n1], b / n1, 1e30);
    p.set_bounds(0, 0.0, 0.0)
        .set_bounds(1, 0.0, 0.467)
        .set_bounds(2, 0.0, 0.0)
        .set_bounds(3, 0.0, 1e30)
        .set_bounds(4, 0.0, 0.0);
    // The row meets the span of the pinned directions at a pivot ratio of about e² = 4e-10
    // (just above pivot_tol = 1e-10), so κ ≈ 2.5e9 and one f64 solve is good to κ·ε ≈ 6e-7
    // relative; 1e-5 leaves the solver's chained stages (oracle.rs `STAGES` = 10) and margin.
    let x3 = b / e;
    let cold = solver().solve(&p, None);
    let warm = solver().solve(&p, Some(&Default::default()));
    for s in [cold, warm] {
        assert_eq!(s.status, Status::Solved);
        assert!((s.x[3] - x3).abs() <= 1e-5 * x3, "x = {:?}, x3 = {x3}", s.x);
        // Absolute residuals reach 1e-6 here (terms of 4e4); relative ones are rounding.
        kkt(&p, &s).assert_within(1e-12, 1e-10, 1e-10, 1e-10);
    }
}
