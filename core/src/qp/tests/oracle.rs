//! Brute-force oracle: enumerate every working set, solve its KKT system densely, keep the one
//! that is primal and dual feasible. H is positive definite, so the minimiser is unique and a
//! feasible problem always has an optimal set of at most N independent constraints: the
//! enumeration finds the optimum exactly when the problem is feasible. Equalities that depend
//! on earlier ones are not forced into the sets (their KKT systems would all be singular);
//! like every constraint they are checked for feasibility, which settles their consistency.
//!
//! Tolerances scale with the conditioning of the optimal KKT system: for a well-posed problem
//! they are the fixed bounds (1e-9 on x in f64), and only near-degenerate problems (nearly
//! parallel active rows, multipliers of 1e4 and more) get the larger, first-order bound.

use proptest::prelude::*;

use super::random::{Spec, build, spec};
use super::{h_sym, kkt, max_abs_diff, round_to_f32};
use crate::qp::{Problem, Settings, Solver, Status};

/// Feasibility and sign tolerance of the oracle (f64, unit-scale data).
const ORACLE_TOL: f64 = 1e-9;

/// A constraint as the oracle sees it: dense row, sides, equality flag.
struct Con {
    a: Vec<f64>,
    lo: f64,
    hi: f64,
    /// Equality independent of the earlier ones: forced into every working set.
    eq: bool,
    /// Equality (possibly dependent): its multiplier is free.
    fixed: bool,
}

fn constraints<const N: usize, const M: usize>(p: &Problem<f64, N, M>) -> Vec<Con> {
    let unit = |i: usize| (0..N).map(|j| if i == j { 1.0 } else { 0.0 }).collect();
    let bounds = (0..N).map(|i| (unit(i), p.x_lower[i], p.x_upper[i]));
    let rows = (0..M).map(|k| (p.A[k].to_vec(), p.b_lower[k], p.b_upper[k]));
    let mut basis: Vec<Vec<f64>> = Vec::new(); // orthonormal span of the forced equalities
    bounds
        .chain(rows)
        .map(|(a, lo, hi)| {
            let fixed = lo.to_bits() == hi.to_bits() && hi.abs() < 1e30;
            let mut eq = false;
            if fixed {
                let mut r = a.clone();
                for q in &basis {
                    let d: f64 = q.iter().zip(&r).map(|(q, r)| q * r).sum();
                    r.iter_mut().zip(q).for_each(|(r, q)| *r -= d * q);
                }
                let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                let scale = a.iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm > 1e-9 * scale {
                    basis.push(r.iter().map(|v| v / norm).collect());
                    eq = true;
                }
            }
            Con {
                a,
                lo,
                hi,
                eq,
                fixed,
            }
        })
        .collect()
}

/// Solves `K v = r` by Gaussian elimination with partial pivoting; `None` if (near) singular.
fn dense_solve(mut k: Vec<Vec<f64>>, mut r: Vec<f64>) -> Option<Vec<f64>> {
    let n = r.len();
    let scale = k
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1.0);
    for col in 0..n {
        let piv = (col..n).max_by(|&a, &b| k[a][col].abs().total_cmp(&k[b][col].abs()))?;
        if k[piv][col].abs() <= 1e-11 * scale {
            return None;
        }
        k.swap(col, piv);
        r.swap(col, piv);
        for row in col + 1..n {
            let m = k[row][col] / k[col][col];
            for c in col..n {
                k[row][c] -= m * k[col][c];
            }
            r[row] -= m * r[col];
        }
    }
    let mut v = vec![0.0; n];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|c| k[row][c] * v[c]).sum();
        v[row] = (r[row] - s) / k[row][row];
    }
    Some(v)
}

/// The optimum found by enumeration.
#[derive(Debug, Clone)]
pub(super) struct Optimum<const N: usize> {
    pub(super) x: [f64; N],
    /// Forward-error scale of the optimal KKT system `K v = r` per unit roundoff:
    /// `κ∞(K) · (‖v‖∞ + ‖r‖∞ / ‖K‖∞)`; times ε it is the first-order error bound of one
    /// backward-stable solve in that precision.
    error_scale: f64,
}

impl<const N: usize> Optimum<N> {
    /// The first-order error bound in a precision with unit roundoff `eps`.
    pub(super) fn bound(&self, eps: f64) -> f64 {
        self.error_scale * eps
    }
}

/// The optimum of `p` by enumeration, or `None` if no working set is optimal (infeasible).
pub(super) fn brute_force<const N: usize, const M: usize>(
    p: &Problem<f64, N, M>,
) -> Option<Optimum<N>> {
    let cons = constraints(p);
    let n_eq = cons.iter().filter(|c| c.eq).count();
    // Side choice per constraint: 0 inactive, 1 lower, 2 upper (equalities forced to 2).
    let mut choice = vec![0u8; cons.len()];
    let mut best = None;
    enumerate(p, &cons, &mut choice, 0, n_eq, &mut best);
    best
}

fn enumerate<const N: usize, const M: usize>(
    p: &Problem<f64, N, M>,
    cons: &[Con],
    choice: &mut Vec<u8>,
    at: usize,
    active: usize,
    best: &mut Option<Optimum<N>>,
) {
    if best.is_some() || active > N {
        return;
    }
    if at == cons.len() {
        *best = check_set(p, cons, choice);
        return;
    }
    let c = &cons[at];
    if c.eq {
        choice[at] = 2;
        enumerate(p, cons, choice, at + 1, active, best);
        return;
    }
    if c.fixed {
        // Dependent equality: implied by the forced ones, or the problem is infeasible.
        choice[at] = 0;
        enumerate(p, cons, choice, at + 1, active, best);
        return;
    }
    choice[at] = 0;
    enumerate(p, cons, choice, at + 1, active, best);
    if c.lo > -1e30 {
        choice[at] = 1;
        enumerate(p, cons, choice, at + 1, active + 1, best);
    }
    if c.hi < 1e30 {
        choice[at] = 2;
        enumerate(p, cons, choice, at + 1, active + 1, best);
    }
    choice[at] = 0;
}

/// KKT solve for one working set; the optimum if it is optimal.
fn check_set<const N: usize, const M: usize>(
    p: &Problem<f64, N, M>,
    cons: &[Con],
    choice: &[u8],
) -> Option<Optimum<N>> {
    let held: Vec<(usize, f64)> = choice
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != 0)
        .map(|(i, &c)| (i, if c == 1 { cons[i].lo } else { cons[i].hi }))
        .collect();
    let dim = N + held.len();
    let mut k = vec![vec![0.0; dim]; dim];
    let mut r = vec![0.0; dim];
    for i in 0..N {
        for j in 0..N {
            k[i][j] = h_sym(p, i, j);
        }
        r[i] = -p.f[i];
    }
    for (row, &(ci, b)) in held.iter().enumerate() {
        for j in 0..N {
            k[N + row][j] = cons[ci].a[j];
            k[j][N + row] = cons[ci].a[j];
        }
        r[N + row] = b;
    }
    let v = dense_solve(k.clone(), r.clone())?;
    let x: [f64; N] = core::array::from_fn(|i| v[i]);
    // Worst side violation and worst wrong-signed multiplier of this candidate.
    let mut worst = 0.0f64;
    for c in cons {
        let ax: f64 = c.a.iter().zip(&x).map(|(a, x)| a * x).sum();
        if c.hi < 1e30 {
            worst = worst.max(ax - c.hi);
        }
        if c.lo > -1e30 {
            worst = worst.max(c.lo - ax);
        }
    }
    for (row, &(ci, _)) in held.iter().enumerate() {
        let y = v[N + row];
        if !cons[ci].fixed {
            worst = worst.max(if choice[ci] == 1 { y } else { -y });
        }
    }
    if worst > 1e-3 {
        return None; // clearly not optimal: skip the conditioning estimate
    }
    let error_scale = error_scale(&k, &r, &v)?;
    // Strictly within ORACLE_TOL, or within the rounding this KKT solve itself carries.
    let allowed = ORACLE_TOL + STAGES * error_scale * f64::EPSILON;
    (worst <= allowed).then_some(Optimum { x, error_scale })
}

/// `κ∞(K) · (‖v‖∞ + ‖r‖∞ / ‖K‖∞)` for the solution v of `K v = r`, with K⁻¹ column by column.
fn error_scale(k: &[Vec<f64>], r: &[f64], v: &[f64]) -> Option<f64> {
    let dim = r.len();
    let norm = |m: &[Vec<f64>]| {
        m.iter()
            .map(|row| row.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let mut inv = vec![vec![0.0; dim]; dim];
    for j in 0..dim {
        let e: Vec<f64> = (0..dim).map(|i| if i == j { 1.0 } else { 0.0 }).collect();
        let col = dense_solve(k.to_vec(), e)?;
        for i in 0..dim {
            inv[i][j] = col[i];
        }
    }
    let amax = |a: &[f64]| a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let k_norm = norm(k);
    Some(k_norm * norm(&inv) * (amax(v) + amax(r) / k_norm))
}

/// Rounding allowance for f64 results on `p`: zero for a well-posed problem's purposes
/// (≪ 1e-10), larger only when the optimal KKT system is ill-conditioned; 0 if infeasible.
pub(super) fn f64_allowance<const N: usize, const M: usize>(p: &Problem<f64, N, M>) -> f64 {
    brute_force(p).map_or(0.0, |o| STAGES * o.bound(f64::EPSILON))
}

/// The factor on the first-order bound: the solver chains several backward-stable stages
/// (Cholesky, R⁻¹, U, LDLᵀ, back-substitution). Measured worst ratio: see
/// `oracle_f32_error_budget`.
pub(super) const STAGES: f64 = 10.0;

/// f64 solver against the oracle: same status, x within `1e-9 + STAGES · bound(ε64)` (1e-9
/// for a well-posed problem), KKT conditions to matching tolerances.
fn agree_f64<const N: usize, const M: usize>(s: &Spec) -> Result<(), TestCaseError> {
    let p = build::<N, M>(s);
    let sol = Solver::<f64, N, M>::new(Settings::default())
        .unwrap()
        .solve(&p, None);
    match brute_force(&p) {
        Some(opt) => {
            prop_assert_eq!(sol.status, Status::Solved, "oracle found an optimum");
            let d = max_abs_diff(&sol.x, &opt.x);
            let extra = STAGES * opt.bound(f64::EPSILON);
            prop_assert!(d <= 1e-9 + extra, "|x - x_oracle| = {d:e} ({opt:?})");
            kkt(&p, &sol).assert_within(1e-12, 1e-10 + extra, 1e-10, 1e-10 + extra);
        }
        None => prop_assert_eq!(sol.status, Status::Infeasible, "oracle found no optimum"),
    }
    Ok(())
}

/// f32 solver against the oracle run on the same (rounded) data; returns the error and the
/// error relative to the oracle's f32 error scale.
///
/// Tolerance on x: `F32_X_BASE + STAGES · bound(ε32)` (see [`Optimum`] and [`STAGES`]).
/// `F32_X_BASE` covers the primal_tol = 1e-5 slack an inactive side may keep, which moves x by
/// at most about cond(H) · 1e-5 ≤ 35 · 1e-5 here. Feasibility and complementarity get the same
/// allowance. When the bound itself exceeds `F32_ILL_POSED`, f32 cannot resolve the problem:
/// `NumericalError` or `Infeasible` are then acceptable answers, and a `Solved` one must still
/// meet the bound. The measured worst cases are printed by `oracle_f32_error_budget`.
fn agree_f32<const N: usize, const M: usize>(s: &Spec) -> Result<(f64, f64), TestCaseError> {
    let (p32, p) = round_to_f32(&build::<N, M>(s));
    let sol = Solver::<f32, N, M>::new(Settings::default())
        .unwrap()
        .solve(&p32, None);
    match brute_force(&p) {
        Some(opt) => {
            let extra = STAGES * opt.bound(f64::from(f32::EPSILON));
            if extra > F32_ILL_POSED && sol.status != Status::Solved {
                prop_assert!(
                    matches!(sol.status, Status::NumericalError | Status::Infeasible),
                    "status {:?}",
                    sol.status
                );
                return Ok((0.0, 0.0));
            }
            prop_assert_eq!(sol.status, Status::Solved, "oracle found an optimum");
            let x32: Vec<f64> = sol.x.iter().map(|&v| f64::from(v)).collect();
            let d = max_abs_diff(&x32, &opt.x);
            let tol = F32_X_BASE + extra;
            prop_assert!(d <= tol, "|x32 - x_oracle| = {d:e} > {tol:e} ({opt:?})");
            let feas = 2e-5 + extra;
            kkt(&p32, &sol).assert_within(1e-5, feas, 1e-5, feas);
            Ok((d, d / opt.bound(f64::from(f32::EPSILON))))
        }
        None => {
            // Near-infeasible problems may flip in f32; only a clear verdict is required.
            prop_assert!(
                matches!(sol.status, Status::Infeasible | Status::Solved),
                "status {:?}",
                sol.status
            );
            Ok((0.0, 0.0))
        }
    }
}

/// See [`agree_f32`].
pub(super) const F32_X_BASE: f64 = 4e-4;
/// See [`agree_f32`].
pub(super) const F32_ILL_POSED: f64 = 1e-2;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn oracle_f64_n2_m1(s in spec(2, 1, None)) { agree_f64::<2, 1>(&s)?; }
    #[test]
    fn oracle_f64_n3_m2(s in spec(3, 2, None)) { agree_f64::<3, 2>(&s)?; }
    #[test]
    fn oracle_f64_n4_m2(s in spec(4, 2, None)) { agree_f64::<4, 2>(&s)?; }
    #[test]
    fn oracle_f32_n3_m2(s in spec(3, 2, None)) { agree_f32::<3, 2>(&s)?; }
    #[test]
    fn oracle_f32_n4_m2(s in spec(4, 2, None)) { agree_f32::<4, 2>(&s)?; }
}

proptest! {
    // 3⁹ working sets per case at N = 6, M = 3: fewer cases.
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn oracle_f64_n6_m3(s in spec(6, 3, None)) { agree_f64::<6, 3>(&s)?; }
    #[test]
    fn oracle_f32_n6_m3(s in spec(6, 3, Some(true))) { agree_f32::<6, 3>(&s)?; }
}

/// Prints the largest f32-vs-oracle difference over a fixed set of feasible cases, so the
/// tolerance above can be re-justified when the solver changes.
#[test]
fn oracle_f32_error_budget() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = spec(5, 2, Some(true));
    let (mut worst, mut worst_ratio, mut errors) = (0.0f64, 0.0f64, Vec::new());
    for _ in 0..200 {
        let s = strategy.new_tree(&mut runner).unwrap().current();
        let (d, ratio) = agree_f32::<5, 2>(&s).unwrap();
        worst = worst.max(d);
        worst_ratio = worst_ratio.max(ratio);
        errors.push(d);
    }
    errors.sort_by(f64::total_cmp);
    eprintln!(
        "qp oracle f32, 200 feasible N=5 M=2 cases: |x_f32 - x_oracle| median {:.2e}, max \
         {worst:.2e}; max error / f32 error scale = {worst_ratio:.2}",
        errors[100]
    );
}
