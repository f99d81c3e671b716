//! The core's dual active-set QP solver against clarabel (interior point) on 10 000 random
//! feasible knee-sized problems, with the KKT conditions checked on every core solve.
//!
//! Instances: N = 12 variables (10 "muscles" + 2 "contact forces", the last two), M = 3
//! equality rows like the knee's balance equations, every variable in `[0, u_j]` with finite
//! `u_j`. Feasibility by construction: `x0` is drawn inside the box and `b = A x0`. Rows of A
//! are scaled to unit norm and nearly dependent row triples (Gram determinant below 1e-3) are
//! rejected, since the balance equations of a knee are independent.
//!
//! Scaling of the f32 instances (the device's problem): muscles as activations in `[0, 1]`,
//! contact forces in body weights in `[0, u]` with `u ∈ [2, 6]` BW (up to 4.2 kN at the 700 N
//! body weight used to convert), cost weights 0.5–2 on activations and 0.05–1 on forces, so
//! that variables are O(1), rows unit-norm and cond(H) ≤ 40, the regime the core's absolute
//! tolerances assume. With forces in newtons the solver's absolute tolerances (1e-5) would sit
//! below the f32 spacing of a 4 kN value (2.4e-4 N), and the force columns of A would be ~700×
//! smaller than the activation columns.
#![cfg(test)]
// Index loops mirror the matrix formulas (H[i][j], A[k][i]) more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

use genu_core::qp::{Problem, Settings, Solution, Solver, Status};
use genu_host::device::qp_reference::{ReferenceSolver, solve_reference};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

mod common;
use common::kkt::{KKT_F32, KKT_F64, Worst, inf_norm, kkt};

const N: usize = 12;
const M: usize = 3;
/// Body weight that converts the f32 instances' forces (in BW) to newtons.
const BODY_WEIGHT_N: f64 = 700.0;

type P64 = Problem<f64, N, M>;

/// Raw draws: Hessian factor or diagonal, cost, rows, upper bounds, position of x0 in the box.
#[derive(Debug, Clone)]
struct Draw {
    l: Vec<f64>,
    diag: Vec<f64>,
    f: Vec<f64>,
    a: Vec<f64>,
    upper: Vec<f64>,
    t: Vec<f64>,
}

fn draws(diag: std::ops::Range<f64>) -> impl Strategy<Value = Draw> {
    use prop::collection::vec;
    (
        vec(-1.0..1.0f64, N * N),
        vec(diag, N),
        vec(-1.0..1.0f64, N),
        vec(-1.0..1.0f64, N * M),
        vec(0.0..1.0f64, N),
        vec(0.0..1.0f64, N),
    )
        .prop_map(|(l, diag, f, a, upper, t)| Draw {
            l,
            diag,
            f,
            a,
            upper,
            t,
        })
}

/// Determinant of the Gram matrix of three unit rows (1 = orthogonal, 0 = dependent).
fn gram_det(a: &[[f64; N]; M]) -> f64 {
    let g = |i: usize, j: usize| -> f64 { a[i].iter().zip(&a[j]).map(|(x, y)| x * y).sum() };
    let (g01, g02, g12) = (g(0, 1), g(0, 2), g(1, 2));
    1.0 - g01 * g01 - g02 * g02 - g12 * g12 + 2.0 * g01 * g02 * g12
}

/// Builds the instance: `H = diag + spd_weight · LLᵀ/N`, cost `f_scale · f`, unit rows,
/// bounds `[0, upper_lo + (upper_hi − upper_lo)·u]` (the last two use the force range).
struct Shape {
    spd_weight: f64,
    f_scale: f64,
    muscle_upper: (f64, f64),
    force_upper: (f64, f64),
    /// Diagonal range used for the two forces (muscles use the strategy's range).
    force_diag: Option<(f64, f64)>,
}

fn build(d: &Draw, s: &Shape) -> Option<P64> {
    let mut h = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..N {
            let llt: f64 = (0..N).map(|k| d.l[i * N + k] * d.l[j * N + k]).sum();
            h[i][j] = s.spd_weight * llt / N as f64;
        }
        h[i][i] += match (s.force_diag, i >= N - 2) {
            (Some((lo, hi)), true) => lo + (hi - lo) * (d.diag[i] - 0.5) / 1.5,
            _ => d.diag[i],
        };
    }
    let f: [f64; N] = std::array::from_fn(|i| s.f_scale * d.f[i]);
    let mut p = P64::new(h, f);
    for j in 0..N {
        let (lo, hi) = if j >= N - 2 {
            s.force_upper
        } else {
            s.muscle_upper
        };
        p.set_bounds(j, 0.0, lo + (hi - lo) * d.upper[j]);
    }
    let x0: [f64; N] = std::array::from_fn(|j| p.x_upper[j] * d.t[j]);
    for i in 0..M {
        let mut row: [f64; N] = std::array::from_fn(|j| d.a[i * N + j]);
        let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm < 1e-3 {
            return None;
        }
        row.iter_mut().for_each(|v| *v /= norm);
        let b = row.iter().zip(&x0).map(|(a, x)| a * x).sum();
        p.set_equality(i, row, b);
    }
    (gram_det(&p.A) > 1e-3).then_some(p)
}

fn to_f64(p: &Problem<f32, N, M>) -> P64 {
    let c = |v: f32| v as f64;
    Problem {
        H: p.H.map(|r| r.map(c)),
        f: p.f.map(c),
        A: p.A.map(|r| r.map(c)),
        b_lower: p.b_lower.map(c),
        b_upper: p.b_upper.map(c),
        x_lower: p.x_lower.map(c),
        x_upper: p.x_upper.map(c),
    }
}

fn run(
    name: &str,
    cases: u32,
    strategy: impl Strategy<Value = Draw>,
    shape: &Shape,
    check: impl Fn(&P64, &Worst) -> Result<(), TestCaseError>,
) {
    let config = Config {
        cases,
        max_global_rejects: cases,
        failure_persistence: None,
        ..Config::default()
    };
    // A fixed seed: the same 10 000 instances on every run, so a failure is reproducible and
    // the suite is not flaky; change the seed to explore further.
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let worst = Worst::default();
    let result = runner.run(&strategy, |d| {
        let Some(p) = build(&d, shape) else {
            return Err(TestCaseError::reject("nearly dependent rows"));
        };
        check(&p, &worst)
    });
    worst.report(name);
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

fn check_f64(p: &P64, worst: &Worst) -> Result<(), TestCaseError> {
    let mut solver = Solver::<f64, N, M>::new(Settings::default()).unwrap();
    let cold: Solution<f64, N, M> = solver.solve(p, None);
    prop_assert_eq!(cold.status, Status::Solved);
    kkt(
        p,
        &cold.x,
        &cold.y,
        &cold.z,
        &cold.active.bounds,
        &KKT_F64,
        worst,
    )?;

    let reference = solve_reference(p).unwrap();
    prop_assert_eq!(
        reference.status,
        Status::Solved,
        "{:?}",
        reference.clarabel_status
    );
    let scale = 1.0f64.max(inf_norm(&reference.x));
    let diff = inf_norm(&std::array::from_fn::<f64, N, _>(|j| {
        cold.x[j] - reference.x[j]
    }));
    Worst::note(&worst.agreement, diff / (1e-6 * scale));
    prop_assert!(
        diff <= 1e-6 * scale,
        "core {:?} vs clarabel {:?}",
        cold.x,
        reference.x
    );

    // Warm-started from its own optimal working set, the solver must land on the same point.
    let warm = solver.solve(p, Some(&cold.active));
    prop_assert_eq!(warm.status, Status::Solved);
    let diff = inf_norm(&std::array::from_fn::<f64, N, _>(|j| cold.x[j] - warm.x[j]));
    prop_assert!(
        diff <= 1e-9 * scale,
        "warm {:?} vs cold {:?}",
        warm.x,
        cold.x
    );
    Ok(())
}

#[test]
fn f64_diagonal_hessian_matches_clarabel() {
    let shape = Shape {
        spd_weight: 0.0,
        f_scale: 5.0,
        muscle_upper: (0.5, 5.0),
        force_upper: (0.5, 5.0),
        force_diag: None,
    };
    run("f64 diagonal", 3000, draws(0.1..10.0), &shape, check_f64);
}

#[test]
fn f64_dense_spd_hessian_matches_clarabel() {
    let shape = Shape {
        spd_weight: 1.0,
        f_scale: 5.0,
        muscle_upper: (0.5, 5.0),
        force_upper: (0.5, 5.0),
        force_diag: None,
    };
    run("f64 dense SPD", 3000, draws(0.1..2.0), &shape, check_f64);
}

fn check_f32(p64: &P64, worst: &Worst) -> Result<(), TestCaseError> {
    let p32 = p64.cast::<f32>();
    // The reference solves exactly the data the f32 solver saw.
    let p = to_f64(&p32);
    let mut solver = Solver::<f32, N, M>::new(Settings::default()).unwrap();
    let s = solver.solve(&p32, None);
    prop_assert_eq!(s.status, Status::Solved);
    let (x, y, z) = (s.x.map(f64::from), s.y.map(f64::from), s.z.map(f64::from));
    kkt(&p, &x, &y, &z, &s.active.bounds, &KKT_F32, worst)?;

    let reference = ReferenceSolver::new().solve(&p).unwrap();
    prop_assert_eq!(
        reference.status,
        Status::Solved,
        "{:?}",
        reference.clarabel_status
    );
    for j in N - 2..N {
        let core_n = x[j] * BODY_WEIGHT_N;
        let ref_n = reference.x[j] * BODY_WEIGHT_N;
        let tol_n = 0.05f64.max(1e-4 * ref_n.abs());
        Worst::note(&worst.agreement, (core_n - ref_n).abs() / tol_n);
        prop_assert!(
            (core_n - ref_n).abs() <= tol_n,
            "force {j}: core {core_n} N vs clarabel {ref_n} N"
        );
    }
    Ok(())
}

#[test]
fn f32_contact_forces_match_clarabel() {
    let shape = Shape {
        spd_weight: 0.0,
        f_scale: 1.0,
        muscle_upper: (1.0, 1.0),
        force_upper: (2.0, 6.0),
        force_diag: Some((0.05, 1.0)),
    };
    run("f32 diagonal", 2500, draws(0.5..2.0), &shape, check_f32);
}

#[test]
fn f32_dense_hessian_contact_forces_match_clarabel() {
    let shape = Shape {
        spd_weight: 0.3,
        f_scale: 1.0,
        muscle_upper: (1.0, 1.0),
        force_upper: (2.0, 6.0),
        force_diag: Some((0.05, 1.0)),
    };
    run("f32 dense", 1500, draws(0.5..2.0), &shape, check_f32);
}
