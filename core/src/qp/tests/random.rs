//! Random small QPs for the property tests, built from proptest-drawn numbers.
//!
//! H = BᵀB + μI with |B_ij| ≤ 1 and μ ∈ [0.2, 1], so eigenvalues lie in [μ, N + 1] and
//! cond(H) ≤ 35 at N = 6. Rows are random directions scaled to unit norm. In *feasible* mode every side is placed
//! at a slack ≥ 0 from a point x_f ∈ [−1, 1]ᴺ, so x_f is feasible; in *free* mode sides are drawn
//! independently, so some problems are infeasible (the oracle tells which). f ∈ [−3, 3]ᴺ pushes
//! the unconstrained minimum out, so several constraints are active at the optimum.

use proptest::prelude::*;

use crate::qp::Problem;

/// Numbers from which one problem is built.
#[derive(Debug, Clone)]
pub(super) struct Spec {
    vals: Vec<f64>,
    row_kinds: Vec<u8>,
    bound_kinds: Vec<u8>,
    mu: f64,
    feasible: bool,
}

/// Values drawn per problem: B, f, A, x_f, two slacks per row and per bound.
fn n_vals(n: usize, m: usize) -> usize {
    n * n + n + m * n + n + 2 * m + 2 * n
}

pub(super) fn spec(n: usize, m: usize, feasible: Option<bool>) -> impl Strategy<Value = Spec> {
    let mode = match feasible {
        Some(b) => Just(b).boxed(),
        None => any::<bool>().boxed(),
    };
    (
        prop::collection::vec(-1.0f64..1.0, n_vals(n, m)),
        prop::collection::vec(0u8..6, m),
        prop::collection::vec(0u8..7, n),
        0.2f64..1.0,
        mode,
    )
        .prop_map(|(vals, row_kinds, bound_kinds, mu, feasible)| Spec {
            vals,
            row_kinds,
            bound_kinds,
            mu,
            feasible,
        })
}

pub(super) fn build<const N: usize, const M: usize>(s: &Spec) -> Problem<f64, N, M> {
    const UNB: f64 = 1e30;
    let mut it = s.vals.iter().copied();
    let mut next = move || it.next().unwrap_or(0.0);
    let mut b = [[0.0; N]; N];
    for row in &mut b {
        for v in row.iter_mut() {
            *v = next();
        }
    }
    let mut h = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..N {
            h[i][j] =
                (0..N).map(|k| b[k][i] * b[k][j]).sum::<f64>() + if i == j { s.mu } else { 0.0 };
        }
    }
    let f = core::array::from_fn(|_| 3.0 * next());
    let mut p = Problem::<f64, N, M>::new(h, f);
    // Unit-norm rows, the scaling the solver's tolerances assume (zero rows stay zero).
    let mut a = [[0.0; N]; M];
    for row in &mut a {
        for v in row.iter_mut() {
            *v = next();
        }
        let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 {
            row.iter_mut().for_each(|v| *v /= norm);
        }
    }
    let xf: [f64; N] = core::array::from_fn(|_| next());
    // Equalities (rows and fixed variables) stay below N so they are independent w.p. 1.
    let mut equalities = 0usize;
    let mut eq_ok = || {
        let ok = equalities + 1 < N;
        if ok {
            equalities += 1;
        }
        ok
    };
    for (k, (arow, &kind)) in a.iter().zip(&s.row_kinds).enumerate() {
        let ax: f64 = arow.iter().zip(&xf).map(|(a, x)| a * x).sum();
        let (s1, s2) = (next(), next());
        let (lo, hi) = if s.feasible {
            (ax - 0.5 * s1.abs(), ax + 0.5 * s2.abs())
        } else {
            (s1, s1 + 0.6 * s2.abs())
        };
        let (lo, hi) = match kind {
            0 if eq_ok() => (
                if s.feasible { ax } else { s1 },
                if s.feasible { ax } else { s1 },
            ),
            2 => (-UNB, hi),
            3 => (lo, UNB),
            5 => (-UNB, UNB),
            _ => (lo, hi),
        };
        p.set_row(k, *arow, lo, hi);
    }
    for (j, &kind) in s.bound_kinds.iter().enumerate().take(N) {
        let (s1, s2) = (next(), next());
        let (lo, hi) = if s.feasible {
            (xf[j] - 0.5 * s1.abs(), xf[j] + 0.5 * s2.abs())
        } else {
            (s1, s1 + 0.6 * s2.abs())
        };
        let (lo, hi) = match kind {
            1 => (-UNB, hi),
            2 => (lo, UNB),
            3 => (-UNB, UNB),
            6 if eq_ok() => {
                let v = if s.feasible { xf[j] } else { s1 };
                (v, v)
            }
            _ => (lo, hi),
        };
        p.set_bounds(j, lo, hi);
    }
    p
}
