//! Recursive LDLᵀ factor of the working set's Gram matrix `G_WW = U_W U_Wᵀ`.
//!
//! Rows are appended in working-set order (one forward solve, O(n²)) and removed with a
//! positive rank-one update of the trailing block (O(n²)), so the factor is never rebuilt
//! between iterations. Invariants: `n ≤ N`; `L` is unit lower triangular (its diagonal and
//! upper part are not stored or read); every `D[i] > 0` and `Dinv[i] = 1 / D[i]`. Only entries
//! of rows `< n` written since the last `clear` are ever read, so no state leaks between solves.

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
}

impl<T: Real, const N: usize> Ldl<T, N> {
    /// An empty factor.
    pub(crate) fn new() -> Self {
        Self {
            L: [[T::ZERO; N]; N],
            D: [T::ONE; N],
            Dinv: [T::ONE; N],
            n: 0,
        }
    }

    /// Number of rows (never above `N`; clamped so that indexing below it is provably in range).
    pub(crate) fn len(&self) -> usize {
        usize::from(self.n).min(N)
    }

    /// Empties the factor.
    pub(crate) fn clear(&mut self) {
        self.n = 0;
    }

    /// For a candidate row with Gram column `g` (against the current rows, first `n` entries)
    /// and squared norm `diag`: returns `l = D⁻¹ L⁻¹ g` (its new factor row) and the pivot
    /// `delta = diag − lᵀ D l`. A pivot near zero means the row depends on the current ones,
    /// with `Lᵀ⁻¹ l` its coefficients.
    pub(crate) fn candidate(&self, g: &[T; N], diag: T) -> ([T; N], T) {
        let n = self.len();
        let mut z = [T::ZERO; N];
        let mut delta = diag;
        for i in 0..n {
            let mut s = g[i];
            for j in 0..i {
                s -= self.L[i][j] * z[j];
            }
            z[i] = s;
        }
        let mut l = [T::ZERO; N];
        for i in 0..n {
            l[i] = z[i] * self.Dinv[i];
            delta -= z[i] * l[i];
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

    /// Solves `Lᵀ x = b` in place (first `n` entries).
    pub(crate) fn solve_lt(&self, b: &mut [T; N]) {
        let n = self.len();
        for i in (0..n).rev() {
            let mut s = b[i];
            for r in i + 1..n {
                s -= self.L[r][i] * b[r];
            }
            b[i] = s;
        }
    }

    /// Solves `L D Lᵀ x = b` in place (first `n` entries).
    pub(crate) fn solve(&self, b: &mut [T; N]) {
        let n = self.len();
        for i in 0..n {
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
        // Column k below the diagonal, indexed by the rows' positions after the shift.
        let mut w = [T::ZERO; N];
        for r in k + 1..n {
            w[r - 1] = self.L[r][k];
        }
        let mut alpha = self.D[k];
        // Shift rows k+1.. up by one and drop column k.
        for r in k + 1..n {
            for c in 0..k {
                self.L[r - 1][c] = self.L[r][c];
            }
            for c in k + 1..r {
                self.L[r - 1][c - 1] = self.L[r][c];
            }
            self.D[r - 1] = self.D[r];
            self.Dinv[r - 1] = self.Dinv[r];
        }
        let n = n - 1;
        self.n = self.n.saturating_sub(1);
        for j in k..n {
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
