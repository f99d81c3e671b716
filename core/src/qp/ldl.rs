//! Recursive LDLᵀ factor of the working set's Gram matrix `G_WW = U_W U_Wᵀ`.
//!
//! Rows are appended in working-set order (one forward solve, O(n²)) and removed with a
//! positive rank-one update of the trailing block (O(n²)), so the factor is never rebuilt
//! between iterations. Invariants: `n ≤ N`; `L` is unit lower triangular (its diagonal and
//! upper part are not stored or read); every `D[i] > 0` and `Dinv[i] = 1 / D[i]`; the first
//! `p ≤ n` rows are orthogonal to each other (their strictly lower part is zero: a diagonal
//! block, which the solves and the append skip). Only entries of rows `< n` written since the
//! last `clear` are ever read, so no state leaks between solves.

// Triangular loops index several arrays at once and read like the maths; every bound is at
// most N (lengths are clamped), so each index is provably in range and the optimiser drops the
// checks (no panic path in the thumbv7em build).
#![allow(clippy::needless_range_loop)]

use super::Real;

/// `G_WW = L D Lᵀ` for a working set of `n ≤ N` rows.
#[derive(Debug, Clone)]
pub(crate) struct Ldl<T, const N: usize> {
    /// Strictly lower part of the unit lower-triangular factor (`L[i][j]`, `j < i < n`).
    L: [[T; N]; N],
    /// Pivots, all positive.
    D: [T; N],
    /// Reciprocal pivots (multiplications instead of divisions in the solves).
    Dinv: [T; N],
    /// Number of rows in the factor.
    n: u16,
    /// Length of the leading diagonal block (`p ≤ n`).
    p: u16,
}

impl<T: Real, const N: usize> Ldl<T, N> {
    /// An empty factor.
    pub(crate) fn new() -> Self {
        Self {
            L: [[T::ZERO; N]; N],
            D: [T::ONE; N],
            Dinv: [T::ONE; N],
            n: 0,
            p: 0,
        }
    }

    /// Number of rows (never above `N`; clamped so that indexing below it is provably in range).
    pub(crate) fn len(&self) -> usize {
        usize::from(self.n).min(N)
    }

    /// Length of the leading diagonal block, clamped like [`len`](Self::len).
    fn prefix(&self) -> usize {
        usize::from(self.p).min(self.len())
    }

    /// Empties the factor.
    pub(crate) fn clear(&mut self) {
        self.n = 0;
        self.p = 0;
    }

    /// For a candidate row with Gram column `g` (against the current rows, first `n` entries)
    /// and squared norm `diag`: returns `l = D⁻¹ L⁻¹ g` (its new factor row) and the pivot
    /// `delta = diag − lᵀ D l`. A pivot near zero means the row depends on the current ones,
    /// with `Lᵀ⁻¹ l` its coefficients.
    pub(crate) fn candidate(&self, g: &[T; N], diag: T) -> ([T; N], T) {
        let n = self.len();
        // In place: `l` holds `z = L⁻¹ g` after the forward pass, then `D⁻¹ z`.
        let mut l = *g;
        // Rows of the diagonal block have no strictly lower part: `z_i = g_i` there.
        for i in self.prefix()..n {
            let mut s = l[i];
            for j in 0..i {
                s -= self.L[i][j] * l[j];
            }
            l[i] = s;
        }
        let mut delta = diag;
        for i in 0..n {
            let z = l[i];
            l[i] = z * self.Dinv[i];
            delta -= z * l[i];
        }
        (l, delta)
    }

    /// Appends a row computed by [`candidate`](Self::candidate); `false` if full or the pivot
    /// is not positive (the caller has already judged it independent).
    pub(crate) fn push(&mut self, l: &[T; N], delta: T) -> bool {
        let n = self.len();
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take the rejecting branch
        if n >= N || !(delta > T::ZERO) {
            return false;
        }
        for (dst, &src) in self.L[n].iter_mut().zip(l).take(n) {
            *dst = src;
        }
        self.D[n] = delta;
        self.Dinv[n] = T::ONE / delta;
        self.n += 1;
        true
    }

    /// Appends a row orthogonal to every current one (zero Gram column, so its factor row is
    /// zero and its pivot its squared norm `d`) and extends the diagonal block while nothing
    /// else was appended before it; `false` if full or `d` is not positive.
    pub(crate) fn push_orthogonal(&mut self, d: T) -> bool {
        let at_prefix = self.prefix() == self.len();
        if !self.push(&[T::ZERO; N], d) {
            return false;
        }
        if at_prefix {
            self.p += 1;
        }
        true
    }

    /// Solves `Lᵀ x = b` in place (first `n` entries).
    pub(crate) fn solve_lt(&self, b: &mut [T; N]) {
        let n = self.len();
        let p = self.prefix();
        for i in (0..n).rev() {
            let mut s = b[i];
            // Rows of the diagonal block have zeros below their diagonal.
            for r in p.max(i + 1)..n {
                s -= self.L[r][i] * b[r];
            }
            b[i] = s;
        }
    }

    /// Solves `L D Lᵀ x = b` in place (first `n` entries).
    pub(crate) fn solve(&self, b: &mut [T; N]) {
        let n = self.len();
        for i in self.prefix()..n {
            let mut s = b[i];
            for j in 0..i {
                s -= self.L[i][j] * b[j];
            }
            b[i] = s;
        }
        for i in 0..n {
            b[i] *= self.Dinv[i];
        }
        self.solve_lt(b);
    }

    /// Removes row and column `k` (no-op if `k ≥ n`).
    ///
    /// Deleting row/column k leaves `L₃₃ D₃ L₃₃ᵀ + d_k l l ᵀ` as the trailing block, where `l`
    /// is column k below the diagonal; that positive rank-one update is applied column by
    /// column (Gill, Golub, Murray & Saunders 1974, method C1), keeping every pivot positive.
    pub(crate) fn remove(&mut self, k: usize) {
        let n = self.len();
        if k >= n {
            return;
        }
        // Rows of the diagonal block have zero L rows, so they are neither copied nor updated:
        // their column-k entries are zero and each of their update steps would change nothing
        // (only the running `alpha` by rounding: d·α/d).
        let p = self.prefix();
        let dense = p.max(k + 1);
        // Column k below the diagonal, indexed by the rows' positions after the shift.
        let mut w = [T::ZERO; N];
        for r in dense..n {
            w[r - 1] = self.L[r][k];
        }
        let mut alpha = self.D[k];
        // Shift rows k+1.. up by one and drop column k.
        for r in k + 1..n {
            self.D[r - 1] = self.D[r];
            self.Dinv[r - 1] = self.Dinv[r];
        }
        for r in dense..n {
            for c in 0..k {
                self.L[r - 1][c] = self.L[r][c];
            }
            for c in k + 1..r {
                self.L[r - 1][c - 1] = self.L[r][c];
            }
        }
        let n = n - 1;
        self.n = self.n.saturating_sub(1);
        // Deleting a row and column of the diagonal block leaves a diagonal block.
        let p = if k < p {
            self.p -= 1;
            p - 1
        } else {
            p
        };
        for j in p.max(k)..n {
            let p = w[j];
            let d_old = self.D[j];
            let d_new = d_old + alpha * p * p;
            let beta = p * alpha / d_new;
            alpha = d_old * alpha / d_new;
            self.D[j] = d_new;
            self.Dinv[j] = T::ONE / d_new;
            for r in j + 1..n {
                w[r] -= p * self.L[r][j];
                self.L[r][j] += beta * w[r];
            }
        }
    }
}
