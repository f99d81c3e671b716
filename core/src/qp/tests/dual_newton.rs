//! The dual Newton solver of diagonal QPs: closed forms, the brute-force oracle and the
//! active-set solver on random problems (f64 and f32), warm starts, the iteration cap and
//! resumption from a capped iterate, and robustness against arbitrary input.
//!
//! Random problems: `h_i ∈ [0.2, 2]`, one variable in five at `h_i ∈ [5e-4, 1.5e-3]` (the
//! reduced knee model's contact weight 1e-3, which makes the dual ill-conditioned); unit-norm
//! rows, some of them zero or repeating an earlier row; bounds of every kind (both sides, one,
//! none, fixed). In *feasible* mode `b = A x_f` for a point `x_f` inside the box; in *free*
//! mode `b` is drawn, so some problems are infeasible (the oracle tells which).

use proptest::prelude::*;

use super::oracle::{F32_ILL_POSED, F32_X_BASE, STAGES, brute_force};
use super::{bits, kkt, max_abs_diff};
use crate::qp::{
    DiagonalProblem, DualNewton, Real, Settings, Side, Solution, Solver, Start, Status,
};

const UNB: f64 = 1e30;

fn solver<T: Real, const N: usize, const M: usize>() -> DualNewton<T, N, M> {
    DualNewton::new(Settings::default()).unwrap()
}

/// Numbers from which one diagonal problem is built.
#[derive(Debug, Clone)]
struct Spec {
    vals: Vec<f64>,
    weight_kinds: Vec<u8>,
    row_kinds: Vec<u8>,
    bound_kinds: Vec<u8>,
    feasible: bool,
}

/// Values drawn per problem: h, f, A, x_f, b, two slacks per bound.
fn n_vals(n: usize, m: usize) -> usize {
    n + n + m * n + n + m + 2 * n
}

fn spec(n: usize, m: usize, feasible: Option<bool>) -> impl Strategy<Value = Spec> {
    let mode = match feasible {
        Some(b) => Just(b).boxed(),
        None => any::<bool>().boxed(),
    };
    (
        prop::collection::vec(-1.0f64..1.0, n_vals(n, m)),
        prop::collection::vec(0u8..5, n),
        prop::collection::vec(0u8..8, m),
        prop::collection::vec(0u8..8, n),
        mode,
    )
        .prop_map(
            |(vals, weight_kinds, row_kinds, bound_kinds, feasible)| Spec {
                vals,
                weight_kinds,
                row_kinds,
                bound_kinds,
                feasible,
            },
        )
}

fn build<const N: usize, const M: usize>(s: &Spec) -> DiagonalProblem<f64, N, M> {
    let mut it = s.vals.iter().copied();
    let mut next = move || it.next().unwrap_or(0.0);
    let h: [f64; N] = core::array::from_fn(|i| {
        let u = next().abs();
        if s.weight_kinds.get(i) == Some(&0) {
            5e-4 + 1e-3 * u
        } else {
            0.2 + 1.8 * u
        }
    });
    let f: [f64; N] = core::array::from_fn(|i| 2.0 * next() * h[i].sqrt());
    let mut p = DiagonalProblem::<f64, N, M>::new(h, f);
    let mut a = [[0.0; N]; M];
    for row in &mut a {
        for v in row.iter_mut() {
            *v = next();
        }
    }
    let xf: [f64; N] = core::array::from_fn(|_| next());
    for (k, &kind) in s.row_kinds.iter().enumerate().take(M) {
        match kind {
            // A zero row.
            6 => a[k] = [0.0; N],
            // A copy of the previous row, negated (dependent equalities).
            7 if k > 0 => a[k] = a[k - 1].map(|v| -v),
            _ => {}
        }
        let norm = a[k].iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 {
            a[k].iter_mut().for_each(|v| *v /= norm);
        }
    }
    for (k, row) in a.iter().enumerate() {
        let drawn = next();
        let b = if s.feasible {
            row.iter().zip(&xf).map(|(a, x)| a * x).sum()
        } else {
            drawn
        };
        p.set_equality(k, *row, b);
    }
    for (j, &kind) in s.bound_kinds.iter().enumerate().take(N) {
        let (s1, s2) = (next().abs(), next().abs());
        let (lo, hi) = (xf[j] - 0.5 * s1, xf[j] + 0.5 * s2);
        let (lo, hi) = match kind {
            1 => (-UNB, hi),
            2 => (lo, UNB),
            3 => (-UNB, UNB),
            4 => (xf[j], xf[j]),
            _ => (lo, hi),
        };
        p.set_bounds(j, lo, hi);
    }
    p
}

/// The f32 problem and the same f32 values widened back (for the f64 oracle).
fn narrow<const N: usize, const M: usize>(
    p: &DiagonalProblem<f64, N, M>,
) -> (DiagonalProblem<f32, N, M>, DiagonalProblem<f64, N, M>) {
    let p32 = p.cast::<f32>();
    (p32, p32.cast::<f64>())
}

#[test]
fn box_only_is_the_clamped_minimiser() {
    // No rows: x = clamp(−f/h) in one evaluation, no step.
    let mut p = DiagonalProblem::<f64, 3, 0>::new([1.0, 2.0, 4.0], [-3.0, 1.0, -2.0]);
    p.set_bounds(0, -1.0, 1.0).set_bounds(1, 0.0, 5.0);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.iterations, 0);
    assert_eq!(s.x, [1.0, 0.0, 0.5]);
    // z = −(h x + f): 2 at x₀'s upper side, −1 at x₁'s lower side.
    assert_eq!(s.z, [2.0, -1.0, 0.0]);
    assert_eq!(s.active.bounds, [Side::Upper, Side::Lower, Side::Inactive]);
}

/// One equality `Σ x_i = b` over a box with `h = 1`, `f = 0` (projection onto a capped simplex):
/// `x_i = clamp(−y, 0, 1)`; for b = 2.5 over four variables, x = (0.625, …) when free, and with
/// x₀ capped at 0.5, the rest share 2: 2/3 each.
#[test]
fn capped_simplex_projection_closed_form() {
    let mut p = DiagonalProblem::<f64, 4, 1>::new([1.0; 4], [0.0; 4]);
    p.set_equality(0, [1.0; 4], 2.5);
    for j in 0..4 {
        p.set_bounds(j, 0.0, 1.0);
    }
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.x, [0.625; 4]);
    assert_eq!(s.y, [-0.625]);
    p.set_bounds(0, 0.0, 0.5);
    let s = solver().solve(&p, None);
    assert_eq!(s.status, Status::Solved);
    assert_eq!(s.x[0], 0.5);
    for &x in &s.x[1..] {
        assert!((x - 2.0 / 3.0).abs() <= 1e-15, "{:?}", s.x);
    }
    assert!((s.z[0] - (2.0 / 3.0 - 0.5)).abs() <= 1e-15, "{:?}", s.z);
    assert_eq!(s.active.bounds[0], Side::Upper);
    kkt(&p.to_dense(), &s).assert_within(1e-15, 1e-15, 0.0, 1e-15);
}

#[test]
fn infeasible_problems_are_reported() {
    // x₀ + x₁ = 3 with both in [0, 1].
    let mut p = DiagonalProblem::<f64, 2, 1>::new([1.0; 2], [0.0; 2]);
    p.set_equality(0, [1.0, 1.0], 3.0);
    p.set_bounds(0, 0.0, 1.0).set_bounds(1, 0.0, 1.0);
    assert_eq!(solver().solve(&p, None).status, Status::Infeasible);
    // A zero row with b ≠ 0.
    let mut q = DiagonalProblem::<f64, 2, 2>::new([1.0; 2], [0.0; 2]);
    q.set_equality(0, [1.0, 0.0], 0.5)
        .set_equality(1, [0.0, 0.0], 1.0);
    assert_eq!(solver().solve(&q, None).status, Status::Infeasible);
    // Crossed bounds are caught before any step.
    let mut r = DiagonalProblem::<f64, 2, 1>::new([1.0; 2], [0.0; 2]);
    r.set_bounds(1, 1.0, 0.0);
    let s = solver().solve(&r, None);
    assert_eq!((s.status, s.iterations), (Status::Infeasible, 0));
}

#[test]
fn bad_input_is_rejected_before_any_step() {
    let mut p = DiagonalProblem::<f32, 2, 1>::new([1.0, 0.0], [0.0; 2]);
    assert_eq!(solver().solve(&p, None).status, Status::NotPositiveDefinite);
    p.h[1] = f32::NAN;
    assert_eq!(solver().solve(&p, None).status, Status::NonFiniteInput);
    p.h[1] = 1.0;
    p.b[0] = f32::INFINITY;
    assert_eq!(solver().solve(&p, None).status, Status::NonFiniteInput);
    // A subnormal weight has no finite inverse.
    p.b[0] = 0.0;
    p.h[1] = f32::MIN_POSITIVE / 1024.0;
    assert_eq!(solver().solve(&p, None).status, Status::NumericalError);
}

/// `to_dense` and `from_dense` are inverse on diagonal problems; a dense problem with an
/// off-diagonal entry or an inequality row has no diagonal form.
#[test]
fn dense_round_trip() {
    let mut p = DiagonalProblem::<f64, 3, 2>::new([1.0, 2.0, 3.0], [0.5, -1.0, 0.0]);
    p.set_equality(0, [1.0, 0.0, 1.0], 0.5)
        .set_equality(1, [0.0, 1.0, -1.0], 0.25)
        .set_bounds(2, 0.0, 1.0);
    let dense = p.to_dense();
    assert_eq!(DiagonalProblem::from_dense(&dense), Some(p));
    let x = [0.3, -0.2, 0.9];
    assert!((dense.objective(&x) - p.objective(&x)).abs() <= 1e-15);
    let mut coupled = dense;
    coupled.H[0][2] = 0.1;
    assert_eq!(DiagonalProblem::from_dense(&coupled), None);
    let mut inequality = dense;
    inequality.b_upper[1] = 1.0;
    assert_eq!(DiagonalProblem::from_dense(&inequality), None);
}

/// f64 against the oracle on the dense form: same status, x within `1e-9 + STAGES · bound(ε64)`,
/// KKT conditions; and against the active-set solver.
fn agree_f64<const N: usize, const M: usize>(s: &Spec) -> Result<(), TestCaseError> {
    let p = build::<N, M>(s);
    let sol = solver::<f64, N, M>().solve(&p, None);
    let dense = p.to_dense();
    match brute_force(&dense) {
        Some(opt) => {
            prop_assert_eq!(sol.status, Status::Solved, "oracle found an optimum");
            let d = max_abs_diff(&sol.x, &opt.x);
            let extra = STAGES * opt.bound(f64::EPSILON);
            prop_assert!(d <= 1e-9 + extra, "|x - x_oracle| = {d:e} ({opt:?})");
            kkt(&dense, &sol).assert_within(1e-12, 1e-10 + extra, 0.0, 1e-10 + extra);
            // The active-set solver, where it solves (about 1 in 10⁴ of these problems, with
            // nearly dependent rows, it reports Infeasible where the oracle finds an optimum).
            let active = Solver::<f64, N, M>::new(Settings::default())
                .unwrap()
                .solve(&dense, None);
            if active.status == Status::Solved {
                let d = max_abs_diff(&sol.x, &active.x);
                prop_assert!(d <= 2e-9 + 2.0 * extra, "|x - x_active_set| = {d:e}");
            }
        }
        None => prop_assert_eq!(sol.status, Status::Infeasible, "oracle found no optimum"),
    }
    Ok(())
}

/// The rounding of `x_i = −(f_i + Σ_k A_ki y_k) / h_i` in f32 at the multipliers `y`, 8 ulp of
/// the sum's terms divided by `h_i`, the largest over i: how far an exact f32 `y` leaves `x` from
/// the optimum. It dominates when a small `h_i` (the knee's contact weight) meets large
/// multipliers, whose terms cancel to give an O(1) `x_i`; the active-set solver's
/// `x = R⁻¹u + x0` carries the same cancellation.
fn evaluation_bound<const N: usize, const M: usize>(
    p: &DiagonalProblem<f64, N, M>,
    y: &[f32; M],
) -> f64 {
    (0..N)
        .map(|i| {
            let terms: f64 = (0..M).map(|k| (p.A[k][i] * f64::from(y[k])).abs()).sum();
            8.0 * f64::from(f32::EPSILON) * (p.f[i].abs() + terms) / p.h[i]
        })
        .fold(0.0, f64::max)
}

/// f32 against the oracle on the same (rounded) data, with the active-set solver's f32
/// tolerances (`oracle::agree_f32`) plus [`evaluation_bound`].
fn agree_f32<const N: usize, const M: usize>(s: &Spec) -> Result<f64, TestCaseError> {
    let (p32, p) = narrow(&build::<N, M>(s));
    let sol = solver::<f32, N, M>().solve(&p32, None);
    match brute_force(&p.to_dense()) {
        Some(opt) => {
            let extra = STAGES * opt.bound(f64::from(f32::EPSILON)) + evaluation_bound(&p, &sol.y);
            if extra > F32_ILL_POSED && sol.status != Status::Solved {
                prop_assert!(
                    matches!(sol.status, Status::NumericalError | Status::Infeasible),
                    "status {:?}",
                    sol.status
                );
                return Ok(0.0);
            }
            prop_assert_eq!(sol.status, Status::Solved, "oracle found an optimum");
            let x32: Vec<f64> = sol.x.iter().map(|&v| f64::from(v)).collect();
            let d = max_abs_diff(&x32, &opt.x);
            let tol = F32_X_BASE + extra;
            prop_assert!(d <= tol, "|x32 - x_oracle| = {d:e} > {tol:e} ({opt:?})");
            let feas = 2e-5 + extra;
            kkt(&p32.to_dense(), &sol).assert_within(1e-5, feas, 0.0, feas);
            Ok(d)
        }
        None => {
            // Near-infeasible problems may flip in f32, or need multipliers beyond what f32
            // resolves (NumericalError); a verdict is required, not the cap.
            prop_assert!(
                matches!(
                    sol.status,
                    Status::Infeasible | Status::Solved | Status::NumericalError
                ),
                "status {:?}",
                sol.status
            );
            Ok(0.0)
        }
    }
}

/// Capped at one step per call and resumed from `Solution::y` each time, the solve ends where
/// an uncapped one does, bit for bit, after as many calls as the uncapped one takes steps.
fn resumes_bit_for_bit<const N: usize, const M: usize>(s: &Spec) -> Result<(), TestCaseError> {
    let p = build::<N, M>(s).cast::<f32>();
    let full = solver::<f32, N, M>().solve(&p, None);
    let one = DualNewton::<f32, N, M>::new(Settings {
        max_iterations: 1,
        warm_max_iterations: 1,
        ..Settings::default()
    })
    .unwrap();
    let mut y: Option<[f32; M]> = None;
    let mut calls = 0;
    let last = loop {
        let s = one.solve(&p, y.as_ref());
        calls += 1;
        if s.status != Status::MaxIterations || calls > 100 {
            break s;
        }
        prop_assert_eq!(s.iterations, 1);
        y = Some(s.y);
    };
    prop_assert_eq!(last.status, full.status);
    if full.status == Status::Solved {
        prop_assert_eq!(last.x.map(f32::to_bits), full.x.map(f32::to_bits));
        prop_assert_eq!(last.y.map(f32::to_bits), full.y.map(f32::to_bits));
        // Each call but the last takes one step; the last takes one or none.
        let steps = calls - 1 + last.iterations;
        prop_assert_eq!(steps, full.iterations);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn dual_newton_f64_n3_m1(s in spec(3, 1, None)) { agree_f64::<3, 1>(&s)?; }
    #[test]
    fn dual_newton_f64_n4_m2(s in spec(4, 2, None)) { agree_f64::<4, 2>(&s)?; }
    #[test]
    fn dual_newton_f64_n5_m3(s in spec(5, 3, None)) { agree_f64::<5, 3>(&s)?; }
    #[test]
    fn dual_newton_f32_n4_m2(s in spec(4, 2, None)) { agree_f32::<4, 2>(&s)?; }
    #[test]
    fn dual_newton_f32_n5_m3(s in spec(5, 3, None)) { agree_f32::<5, 3>(&s)?; }
    #[test]
    fn dual_newton_resumes_n6_m3(s in spec(6, 3, None)) { resumes_bit_for_bit::<6, 3>(&s)?; }

    /// From its own solution a warm start takes one step (two when the first only refines to
    /// the rounding floor) and lands on the same x.
    #[test]
    fn warm_from_the_solution_is_immediate(s in spec(6, 3, Some(true))) {
        let p = build::<6, 3>(&s);
        let cold = solver::<f64, 6, 3>().solve(&p, None);
        prop_assert_eq!(cold.status, Status::Solved);
        let warm = solver::<f64, 6, 3>().solve(&p, Some(&cold.y));
        prop_assert_eq!((warm.status, warm.start), (Status::Solved, Start::Warm));
        prop_assert!(warm.iterations <= 2, "{} steps", warm.iterations);
        let d = max_abs_diff(&warm.x, &cold.x);
        prop_assert!(d <= 1e-9, "|x_warm - x_cold| = {d:e}");
    }

    /// From any multipliers the solve reaches the cold solve's optimum (a warm start cannot
    /// mislead a dual method without dual constraints).
    #[test]
    fn warm_from_any_multipliers_converges(
        s in spec(6, 3, None),
        y0 in prop::array::uniform3(-50.0f64..50.0),
    ) {
        let p = build::<6, 3>(&s);
        let cold = solver::<f64, 6, 3>().solve(&p, None);
        let warm = solver::<f64, 6, 3>().solve(&p, Some(&y0));
        prop_assert_eq!(warm.status, cold.status);
        if cold.status == Status::Solved {
            // Both within the oracle's bound of the optimum.
            let extra = brute_force(&p.to_dense()).map_or(0.0, |o| STAGES * o.bound(f64::EPSILON));
            let d = max_abs_diff(&warm.x, &cold.x);
            prop_assert!(d <= 2.0 * (1e-9 + extra), "|x_warm - x_cold| = {d:e}");
        }
    }
}

proptest! {
    // 3⁹ working sets per case for the oracle at N = 9, M = 3 (the knee's row count).
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn dual_newton_f64_n9_m3(s in spec(9, 3, None)) { agree_f64::<9, 3>(&s)?; }
    #[test]
    fn dual_newton_f32_n9_m3(s in spec(9, 3, Some(true))) { agree_f32::<9, 3>(&s)?; }
}

/// Prints the step counts and the f32 error over a fixed set of cases, so the tolerances and
/// the device budget can be re-justified when the solver changes.
#[test]
fn dual_newton_step_budget() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = spec(9, 3, Some(true));
    let (mut worst_steps, mut worst_d) = (0u32, 0.0f64);
    let mut histogram = [0usize; 8];
    for _ in 0..200 {
        let s = strategy.new_tree(&mut runner).unwrap().current();
        let p = build::<9, 3>(&s);
        let sol = solver::<f64, 9, 3>().solve(&p, None);
        assert_eq!(sol.status, Status::Solved);
        worst_steps = worst_steps.max(sol.iterations);
        histogram[(sol.iterations as usize).min(7)] += 1;
        worst_d = worst_d.max(agree_f32::<9, 3>(&s).unwrap());
    }
    eprintln!(
        "dual Newton, 200 feasible N=9 M=3 cases: steps cold {histogram:?} (0..7+), worst \
         {worst_steps}; |x_f32 - x_oracle| max {worst_d:.2e}"
    );
}

/// Robustness: arbitrary f32 (any bit pattern, NaN, ±∞, huge) never panics, gets the status the
/// input deserves, keeps x within its bounds, and repeats bit for bit.
fn wild() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::MAX),
        Just(f32::MIN_POSITIVE / 4.0),
        Just(1e30f32),
        Just(-1e30f32),
        Just(0.0f32),
        -1e20f32..1e20,
        -2.0f32..2.0,
    ]
}

const RN: usize = 4;
const RM: usize = 2;
const RLEN: usize = 5 * RN + RM * RN + RM;

fn fill(p: &mut DiagonalProblem<f32, RN, RM>, at: usize, v: f32) {
    let n = RN;
    let slot = match at {
        i if i < n => &mut p.h[i],
        i if i < 2 * n => &mut p.f[i - n],
        i if i < 2 * n + RM * n => {
            let k = i - 2 * n;
            &mut p.A[k / n][k % n]
        }
        i if i < 2 * n + RM * n + RM => &mut p.b[i - 2 * n - RM * n],
        i if i < 3 * n + RM * n + RM => &mut p.x_lower[i - 2 * n - RM * n - RM],
        i => &mut p.x_upper[(i - 3 * n - RM * n - RM) % n],
    };
    *slot = v;
}

fn check_robust(p: &DiagonalProblem<f32, RN, RM>, warm: &[f32; RM]) -> Result<(), TestCaseError> {
    let s = solver::<f32, RN, RM>();
    let first = s.solve(p, None);
    let again = s.solve(p, None);
    let warmed = s.solve(p, Some(warm));
    prop_assert_eq!(bits(&first), bits(&again));
    prop_assert_eq!(bits(&warmed), bits(&s.solve(p, Some(warm))));
    for sol in [&first, &warmed] {
        prop_assert_eq!(sol.status == Status::NonFiniteInput, !p.is_finite());
        prop_assert!(sol.iterations <= Settings::<f32>::default().max_iterations);
        if sol.status == Status::Solved {
            held_rows_hold(p, sol)?;
        }
    }
    Ok(())
}

/// x within its bounds exactly, rows to √primal_tol relative (the solver's own guarantee).
fn held_rows_hold(
    p: &DiagonalProblem<f32, RN, RM>,
    s: &Solution<f32, RN, RM>,
) -> Result<(), TestCaseError> {
    for j in 0..RN {
        prop_assert!(
            s.x[j] >= p.x_lower[j] && s.x[j] <= p.x_upper[j],
            "{:?}",
            s.x
        );
    }
    for k in 0..RM {
        let terms = (0..RN).map(|j| f64::from(p.A[k][j]) * f64::from(s.x[j]));
        let v: f64 = terms.clone().sum();
        let mag: f64 = terms.map(f64::abs).sum::<f64>() + 1.0 + f64::from(p.b[k]).abs();
        let r = (v - f64::from(p.b[k])).abs() / mag;
        prop_assert!(r <= 3.2e-3, "row {k} off by {r:e} relative");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    #[test]
    fn arbitrary_input_never_panics(
        vals in prop::collection::vec(wild(), RLEN),
        warm in prop::array::uniform2(wild()),
    ) {
        let mut p = DiagonalProblem::<f32, RN, RM>::new([1.0; RN], [0.0; RN]);
        for (i, &v) in vals.iter().enumerate() {
            fill(&mut p, i, v);
        }
        check_robust(&p, &warm)?;
    }

    #[test]
    fn valid_problem_with_wild_entries(
        s in spec(RN, RM, None),
        edits in prop::collection::vec((0usize..RLEN, wild()), 1..4),
        warm in prop::array::uniform2(wild()),
    ) {
        let mut p = build::<RN, RM>(&s).cast::<f32>();
        for &(at, v) in &edits {
            fill(&mut p, at, v);
        }
        check_robust(&p, &warm)?;
    }
}

/// The agreement and resumption properties on 50 000 cases each (4 000 at N = 9), for a change
/// of the solver: `cargo test --release -p genu-core --lib dual_newton_stress -- --ignored`.
#[test]
#[ignore = "a stress run, about a minute in release"]
fn dual_newton_stress() {
    use proptest::test_runner::{Config, TestRunner};
    type Check<'a> = &'a dyn Fn(&mut TestRunner) -> Result<(), String>;
    let run = |cases: u32, f: Check<'_>| {
        let mut runner = TestRunner::new(Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        });
        f(&mut runner)
    };
    let checks: [(&str, u32, Check<'_>); 6] = [
        ("f64 N=5 M=3", 50_000, &|r| {
            r.run(&spec(5, 3, None), |s| agree_f64::<5, 3>(&s))
                .map_err(|e| e.to_string())
        }),
        ("f32 N=5 M=3", 50_000, &|r| {
            r.run(&spec(5, 3, None), |s| agree_f32::<5, 3>(&s).map(|_| ()))
                .map_err(|e| e.to_string())
        }),
        ("f32 N=4 M=2", 50_000, &|r| {
            r.run(&spec(4, 2, None), |s| agree_f32::<4, 2>(&s).map(|_| ()))
                .map_err(|e| e.to_string())
        }),
        ("resume N=6 M=3", 50_000, &|r| {
            r.run(&spec(6, 3, None), |s| resumes_bit_for_bit::<6, 3>(&s))
                .map_err(|e| e.to_string())
        }),
        ("f64 N=9 M=3", 4_000, &|r| {
            r.run(&spec(9, 3, None), |s| agree_f64::<9, 3>(&s))
                .map_err(|e| e.to_string())
        }),
        ("f32 N=9 M=3", 4_000, &|r| {
            r.run(&spec(9, 3, None), |s| agree_f32::<9, 3>(&s).map(|_| ()))
                .map_err(|e| e.to_string())
        }),
    ];
    let failures: Vec<String> = checks
        .iter()
        .filter_map(|(name, cases, f)| run(*cases, f).err().map(|e| format!("{name}: {e}")))
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}
