//! The numerical building blocks against dense references: the LDLᵀ append/remove and the
//! least-distance transform.

use proptest::prelude::*;

use crate::qp::Problem;
use crate::qp::ldl::Ldl;
use crate::qp::ldp::{Cref, Ldp};

const N: usize = 6;

/// Checks that the factor inverts the dense Gram matrix: `G · solve(e_j) = e_j` for every j.
fn check_inverse(ldl: &Ldl<f64, N>, g: &[Vec<f64>]) {
    let n = g.len();
    assert_eq!(ldl.len(), n);
    for j in 0..n {
        let mut e = [0.0; N];
        e[j] = 1.0;
        ldl.solve(&mut e);
        for (i, gi) in g.iter().enumerate() {
            let v: f64 = (0..n).map(|k| gi[k] * e[k]).sum();
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((v - want).abs() < 1e-9, "(G G⁻¹)[{i}][{j}] = {v}");
        }
    }
}

fn gram(rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    rows.iter()
        .map(|a| {
            rows.iter()
                .map(|b| a.iter().zip(b).map(|(x, y)| x * y).sum())
                .collect()
        })
        .collect()
}

/// The factor's candidate row `l` and pivot for `new` against the held `rows`, and `‖new‖²`.
fn candidate_of(ldl: &Ldl<f64, N>, rows: &[Vec<f64>], new: &[f64]) -> ([f64; N], f64, f64) {
    let mut g = [0.0; N];
    for (gk, r) in g.iter_mut().zip(rows) {
        *gk = r.iter().zip(new).map(|(x, y)| x * y).sum();
    }
    let diag: f64 = new.iter().map(|v| v * v).sum();
    let (l, delta) = ldl.candidate(&g, diag);
    (l, delta, diag)
}

fn append(ldl: &mut Ldl<f64, N>, rows: &[Vec<f64>], new: &[f64]) {
    let (l, delta, diag) = candidate_of(ldl, rows, new);
    assert!(delta > 1e-9 * diag, "random rows are independent");
    assert!(ldl.push(&l, delta));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    /// Append `orthogonal` scaled unit rows (the diagonal block, as warm bounds enter) and then
    /// random rows up to k, remove random positions one by one: after every step the factor
    /// inverts the Gram matrix of the rows it should hold, and a combination of the held rows
    /// is found dependent with its coefficients.
    #[test]
    fn ldl_append_and_remove_match_dense(
        vals in prop::collection::vec(-1.0f64..1.0, N * N),
        scales in prop::collection::vec(0.5f64..2.0, N),
        k in 1usize..=N,
        orthogonal in 0usize..=N,
        removals in prop::collection::vec(0usize..N, 0..N),
    ) {
        let orthogonal = orthogonal.min(k);
        let mut rows: Vec<Vec<f64>> = vals.chunks(N).take(k).map(|c| c.to_vec()).collect();
        // Diagonal dominance keeps them independent.
        for (i, r) in rows.iter_mut().enumerate() {
            if i < orthogonal {
                *r = vec![0.0; N];
                r[i] = scales[i];
            } else {
                r[i] += 3.0;
            }
        }
        let mut ldl = Ldl::<f64, N>::new();
        let mut held: Vec<Vec<f64>> = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            if i < orthogonal {
                prop_assert!(ldl.push_orthogonal(r[i] * r[i]));
            } else {
                append(&mut ldl, &held, r);
            }
            held.push(r.clone());
            check_inverse(&ldl, &gram(&held));
        }
        for &pos in &removals {
            if held.is_empty() {
                break;
            }
            let pos = pos % held.len();
            ldl.remove(pos);
            held.remove(pos);
            check_inverse(&ldl, &gram(&held));
        }
        if !held.is_empty() {
            // U_j = Σ (i + 1) U_i: pivot zero, coefficients i + 1.
            let mut dependent = vec![0.0; N];
            for (i, r) in held.iter().enumerate() {
                for (d, v) in dependent.iter_mut().zip(r) {
                    *d += (i + 1) as f64 * v;
                }
            }
            let (l, delta, diag) = candidate_of(&ldl, &held, &dependent);
            prop_assert!(delta.abs() < 1e-9 * diag, "pivot {delta} of {diag}");
            let mut coef = l;
            ldl.solve_lt(&mut coef);
            for (i, c) in coef.iter().take(held.len()).enumerate() {
                prop_assert!((c - (i + 1) as f64).abs() < 1e-7, "coefficient {i}: {c}");
            }
        }
        // Appending after removals keeps working (the factor stays consistent).
        if held.len() < N {
            let mut extra = vec![0.5; N];
            extra[N - 1] += 2.0;
            append(&mut ldl, &held, &extra);
            held.push(extra);
            check_inverse(&ldl, &gram(&held));
        }
    }
}

#[test]
fn ldl_rejects_a_dependent_row_and_gives_its_coefficients() {
    let a = vec![1.0, 2.0, 0.0, 0.0, 0.0, 1.0];
    let b = vec![0.0, 1.0, -1.0, 3.0, 0.0, 0.0];
    let c: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 2.0 * x - 0.5 * y).collect();
    let mut ldl = Ldl::<f64, N>::new();
    append(&mut ldl, &[], &a);
    append(&mut ldl, std::slice::from_ref(&a), &b);
    let (l, delta, diag) = candidate_of(&ldl, &[a, b], &c);
    assert!(delta.abs() < 1e-12 * diag, "pivot {delta}");
    let mut coef = l;
    ldl.solve_lt(&mut coef);
    assert!(
        (coef[0] - 2.0).abs() < 1e-12 && (coef[1] + 0.5).abs() < 1e-12,
        "{coef:?}"
    );
}

#[test]
fn ldp_transform_whitens_h_and_finds_the_unconstrained_minimum() {
    let h = [
        [4.0, 1.0, 0.5, 0.0],
        [1.0, 3.0, 0.0, 0.2],
        [0.5, 0.0, 2.0, 0.1],
        [0.0, 0.2, 0.1, 1.0],
    ];
    let f = [1.0, -2.0, 0.5, 3.0];
    let mut p = Problem::<f64, 4, 1>::new(h, f);
    p.set_row(0, [1.0, -1.0, 2.0, 0.5], -1.0, 1.0);
    let mut ldp = Ldp::<f64, 4, 1>::new();
    ldp.setup(&p, 1e-12).unwrap();
    // Gram of bound rows = (R⁻¹ R⁻ᵀ) = H⁻¹: check H · H⁻¹ = I through `gram`.
    for i in 0..4 {
        for j in 0..4 {
            let v: f64 = (0..4)
                .map(|k| h[i][k] * ldp.gram(Cref::Bound(k as u16), Cref::Bound(j as u16)))
                .sum();
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((v - want).abs() < 1e-14, "(H H⁻¹)[{i}][{j}] = {v}");
        }
    }
    // H x0 + f = 0.
    for i in 0..4 {
        let r: f64 = (0..4).map(|k| h[i][k] * ldp.x0[k]).sum::<f64>() + f[i];
        assert!(r.abs() < 1e-14, "residual {r}");
    }
    // Row Gram = aᵀ H⁻¹ a; row-bound Gram = (H⁻¹ a)_i.
    let mut hinv_a = [0.0; 4];
    for (i, v) in hinv_a.iter_mut().enumerate() {
        *v = ldp.gram(Cref::Bound(i as u16), Cref::Row(0));
    }
    for i in 0..4 {
        let back: f64 = (0..4).map(|k| h[i][k] * hinv_a[k]).sum();
        assert!((back - p.A[0][i]).abs() < 1e-14, "H (H⁻¹a) = a at {i}");
    }
    let aha: f64 = (0..4).map(|k| p.A[0][k] * hinv_a[k]).sum();
    assert!((ldp.gram(Cref::Row(0), Cref::Row(0)) - aha).abs() < 1e-14);
}
