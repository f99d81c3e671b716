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
// Index loops mirror the matrix formulas (H[i][j], A[k][i]) more plainly than zipped iterators.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::needless_range_loop,
    missing_docs
)]

use std::cell::Cell;

use genu_core::qp::{Problem, Settings, Side, Solution, Solver, Status};
use genu_host::qp_reference::{ReferenceSolver, solve_reference};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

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

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Tolerances of the KKT check, each relative to the scale stated in `kkt`.
struct KktTol {
    primal: f64,
    dual: f64,
    complementarity: f64,
    stationarity: f64,
}

/// Worst KKT residuals over a run, as fractions of their tolerances.
#[derive(Default)]
struct Worst {
    primal: Cell<f64>,
    dual: Cell<f64>,
    complementarity: Cell<f64>,
    stationarity: Cell<f64>,
    agreement: Cell<f64>,
}

impl Worst {
    fn note(cell: &Cell<f64>, value: f64) {
        cell.set(cell.get().max(value));
    }
    fn report(&self, name: &str) {
        eprintln!(
            "{name}: worst residual / tolerance: primal {:.2e}, dual sign {:.2e}, \
             complementarity {:.2e}, stationarity {:.2e}, agreement with clarabel {:.2e}",
            self.primal.get(),
            self.dual.get(),
            self.complementarity.get(),
            self.stationarity.get(),
            self.agreement.get()
        );
    }
}

/// Checks the KKT conditions of a core solution (already in f64) on the f64 problem `p`:
/// - primal: `|A x − b|` and bound violations ≤ `primal`·(1 + |b|∞, |u|∞);
/// - dual sign: the working set's sides agree with the multipliers (`z_j ≥ −dual` at an upper
///   bound, `≤ dual` at a lower one, exactly zero when inactive);
/// - complementarity: `z_j⁺ (u_j − x_j)` and `z_j⁻ (x_j − l_j)` ≤ `complementarity`;
/// - stationarity: `‖Hx + f + Aᵀy + z‖∞ ≤ stationarity · (1 + ‖H‖·‖x‖ + ‖f‖ + ‖y‖ + ‖z‖)`.
fn kkt(
    p: &P64,
    x: &[f64; N],
    y: &[f64; M],
    z: &[f64; N],
    bounds: &[Side; N],
    tol: &KktTol,
    worst: &Worst,
) -> Result<(), TestCaseError> {
    let b_scale = 1.0 + inf_norm(&p.b_upper);
    for i in 0..M {
        let ax: f64 = p.A[i].iter().zip(x).map(|(a, x)| a * x).sum();
        let err = (ax - p.b_upper[i]).abs() / (tol.primal * b_scale);
        Worst::note(&worst.primal, err);
        prop_assert!(err <= 1.0, "row {i}: A x = {ax}, b = {}", p.b_upper[i]);
    }
    let u_scale = 1.0 + inf_norm(&p.x_upper);
    for j in 0..N {
        let viol = (p.x_lower[j] - x[j]).max(x[j] - p.x_upper[j]).max(0.0);
        Worst::note(&worst.primal, viol / (tol.primal * u_scale));
        prop_assert!(
            viol <= tol.primal * u_scale,
            "x[{j}] = {} outside bounds",
            x[j]
        );
        let sign_err = match bounds[j] {
            Side::Upper => (-z[j]).max(0.0),
            Side::Lower => z[j].max(0.0),
            Side::Inactive => z[j].abs() * 1e300,
            Side::Fixed => 0.0,
        };
        Worst::note(&worst.dual, sign_err / tol.dual);
        prop_assert!(sign_err <= tol.dual, "z[{j}] = {} at {:?}", z[j], bounds[j]);
        let comp = z[j].max(0.0) * (p.x_upper[j] - x[j]) + (-z[j]).max(0.0) * (x[j] - p.x_lower[j]);
        Worst::note(&worst.complementarity, comp.abs() / tol.complementarity);
        prop_assert!(
            comp.abs() <= tol.complementarity,
            "bound {j}: z = {}, x = {}",
            z[j],
            x[j]
        );
    }
    let h_norm = p.H.iter().map(|r| inf_norm(r)).fold(0.0, f64::max) * N as f64;
    let scale = 1.0 + h_norm * inf_norm(x) + inf_norm(&p.f) + inf_norm(y) + inf_norm(z);
    let mut worst_r: f64 = 0.0;
    for i in 0..N {
        let mut r = p.f[i] + z[i];
        for j in 0..N {
            // The solver reads the upper triangle; the instances are symmetric anyway.
            let hij = if i <= j { p.H[i][j] } else { p.H[j][i] };
            r += hij * x[j];
        }
        for k in 0..M {
            r += p.A[k][i] * y[k];
        }
        worst_r = worst_r.max(r.abs());
    }
    Worst::note(&worst.stationarity, worst_r / (tol.stationarity * scale));
    prop_assert!(
        worst_r <= tol.stationarity * scale,
        "stationarity residual {worst_r:e} (scale {scale})"
    );
    Ok(())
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

/// f64 tolerances. Held constraints are satisfied up to rounding (~N·ε·scale ≈ 3e-15·scale),
/// so primal 1e-12; complementarity is |multiplier| · distance, where inactive sides are off
/// by at most `primal_tol` = 1e-10 and multipliers are O(1–10): 1e-10; the multipliers solve
/// the stationarity equations through one LDLᵀ factor, leaving rounding of ~1e-15·scale: 1e-13.
/// Observed worst cases are 50–1000× below these (printed by each test).
const KKT_F64: KktTol = KktTol {
    primal: 1e-12,
    dual: 1e-10,
    complementarity: 1e-10,
    stationarity: 1e-13,
};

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

/// f32 tolerances (ε = 1.2e-7). Primal: the core's `primal_tol` is 1e-5 for inactive sides and
/// held ones are exact up to rounding, so 1e-5 of the O(1) scale. Dual sign: `dual_tol` = 1e-5.
/// Complementarity: O(1–10) multipliers times ≤ 1e-5 slack: 1e-4. Stationarity: f32 rounding
/// through the factor and the dual solve, ~N·ε·cond ≈ 1e-7 of the scale: 1e-6. Observed worst
/// cases are 4–50× below these (printed by each test).
const KKT_F32: KktTol = KktTol {
    primal: 1e-5,
    dual: 1e-5,
    complementarity: 1e-4,
    stationarity: 1e-6,
};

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
