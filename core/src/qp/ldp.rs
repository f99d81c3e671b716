//! The least-distance form of the QP, on which the dual active-set method works.
//!
//! With `H = RᵀR` (R upper triangular) and `u = R x + R⁻ᵀ f`, the cost becomes `½‖u‖²` up to a
//! constant and every constraint row `a·x ≤ b` becomes `U_c·u ≤ b − a·x0`, where
//! `U_c = a R⁻¹` and `x0 = −H⁻¹ f` is the unconstrained minimiser; back: `x = R⁻¹ u + x0`.
//! A simple bound on `x_i` has `U_c = e_iᵀ R⁻¹`, row i of the stored R⁻¹, so bound rows are never
//! stored as dense rows, and (R⁻¹ being upper triangular) their products start at column i.

// Triangular loops index several arrays at once and read like the maths; every bound is at
// most N (lengths are clamped), so each index is provably in range and the optimiser drops the
// checks (no panic path in the thumbv7em build).
#![allow(clippy::needless_range_loop)]

use super::real::all_finite;
use super::{Problem, Real, Status};

/// A constraint: simple bound on `x_i` or general row `i`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cref {
    /// Simple bound on variable i.
    Bound(u16),
    /// General row i.
    Row(u16),
}

/// R⁻¹, U = A R⁻¹, x0 and A x0 for the current problem.
#[derive(Debug, Clone)]
pub(crate) struct Ldp<T, const N: usize, const M: usize> {
    /// Inverse Cholesky factor (upper triangular; the strictly lower part stays zero).
    Rinv: [[T; N]; N],
    /// General rows in the transformed space.
    U: [[T; N]; M],
    /// Unconstrained minimiser `−H⁻¹ f`.
    pub(crate) x0: [T; N],
    /// `A x0`.
    Ax0: [T; M],
    /// H, hence R⁻¹, is diagonal: a bound's transformed row is one entry.
    diagonal: bool,
}

impl<T: Real, const N: usize, const M: usize> Ldp<T, N, M> {
    /// Zeroed storage.
    pub(crate) fn new() -> Self {
        Self {
            Rinv: [[T::ZERO; N]; N],
            U: [[T::ZERO; N]; M],
            x0: [T::ZERO; N],
            Ax0: [T::ZERO; M],
            diagonal: false,
        }
    }

    /// Factorises H and transforms the rows: about N³/3 + M·N²/2 multiply-adds, N square roots
    /// and N divisions. Errors: `NotPositiveDefinite` if a Cholesky pivot is at most
    /// `pivot_tol · H_jj`, `NumericalError` if anything overflows.
    pub(crate) fn setup(&mut self, p: &Problem<T, N, M>, pivot_tol: T) -> Result<(), Status> {
        let H = &p.H;
        self.diagonal = is_diagonal(H);
        if self.diagonal {
            return self.setup_diagonal(p);
        }
        // Cholesky H = RᵀR, row j of R from the upper triangle of H.
        let mut R = [[T::ZERO; N]; N];
        let mut rdiag_inv = [T::ZERO; N];
        for j in 0..N {
            let mut s = H[j][j];
            for k in 0..j {
                s -= R[k][j] * R[k][j];
            }
            if !(s > T::ZERO && s > pivot_tol * H[j][j]) {
                return Err(Status::NotPositiveDefinite);
            }
            let rjj = s.sqrt();
            let inv = T::ONE / rjj;
            R[j][j] = rjj;
            rdiag_inv[j] = inv;
            for i in j + 1..N {
                let mut t = H[j][i];
                for k in 0..j {
                    t -= R[k][j] * R[k][i];
                }
                R[j][i] = t * inv;
            }
        }
        // R⁻¹ column by column: X_jj = 1/R_jj, X_ij = −(Σ_{i<k≤j} R_ik X_kj) / R_ii.
        self.Rinv = [[T::ZERO; N]; N];
        for j in 0..N {
            self.Rinv[j][j] = rdiag_inv[j];
            for i in (0..j).rev() {
                let mut s = T::ZERO;
                for k in i + 1..j + 1 {
                    s += R[i][k] * self.Rinv[k][j];
                }
                self.Rinv[i][j] = -(s * rdiag_inv[i]);
            }
        }
        // x0 = −R⁻¹ (R⁻ᵀ f).
        let mut v = [T::ZERO; N];
        for c in 0..N {
            let mut s = T::ZERO;
            for k in 0..c + 1 {
                s += self.Rinv[k][c] * p.f[k];
            }
            v[c] = s;
        }
        for i in 0..N {
            let mut s = T::ZERO;
            for c in i..N {
                s += self.Rinv[i][c] * v[c];
            }
            self.x0[i] = -s;
        }
        // U_j = a_j R⁻¹ and a_j·x0.
        for ((urow, arow), ax0) in self.U.iter_mut().zip(&p.A).zip(self.Ax0.iter_mut()) {
            for c in 0..N {
                let mut s = T::ZERO;
                for k in 0..c + 1 {
                    s += arow[k] * self.Rinv[k][c];
                }
                urow[c] = s;
            }
            *ax0 = dot(arow, &self.x0);
        }
        self.check_finite()
    }

    /// [`setup`](Self::setup) for a diagonal H (the reduced knee model's): R⁻¹ is the diagonal
    /// of `1/√h_jj`, about 4N + M·N operations instead of N³/3. Every entry the general path
    /// would compute as a sum is the same single product here (the other terms are exact
    /// zeros), so both paths give the same values, up to the sign of zero entries.
    ///
    /// Only the diagonal of `Rinv` is written and read in this mode (every span of [`row`]
    /// and [`primal`] is the diagonal entry), so the rest is not cleared.
    ///
    /// [`row`]: Self::row
    /// [`primal`]: Self::primal
    fn setup_diagonal(&mut self, p: &Problem<T, N, M>) -> Result<(), Status> {
        for j in 0..N {
            let h = p.H[j][j];
            // Only the sign test: `pivot_tol · h < h` for any pivot_tol < 1.
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take the rejecting branch
            if !(h > T::ZERO) {
                return Err(Status::NotPositiveDefinite);
            }
            let inv = T::ONE / h.sqrt();
            self.Rinv[j][j] = inv;
            self.x0[j] = -(inv * (inv * p.f[j]));
        }
        for ((urow, arow), ax0) in self.U.iter_mut().zip(&p.A).zip(self.Ax0.iter_mut()) {
            for c in 0..N {
                urow[c] = arow[c] * self.Rinv[c][c];
            }
            *ax0 = dot(arow, &self.x0);
        }
        self.check_finite()
    }

    fn check_finite(&self) -> Result<(), Status> {
        let rinv_finite = if self.diagonal {
            self.Rinv
                .iter()
                .enumerate()
                .all(|(i, r)| r.get(i).is_some_and(|v| v.is_finite()))
        } else {
            self.Rinv.iter().all(|r| all_finite(r))
        };
        if rinv_finite
            && self.U.iter().all(|r| all_finite(r))
            && all_finite(&self.x0)
            && all_finite(&self.Ax0)
        {
            Ok(())
        } else {
            Err(Status::NumericalError)
        }
    }

    /// The transformed row of `c` and the span `start..end` of its possibly non-zero columns
    /// (a bound's row of R⁻¹ starts at its diagonal, and is only that entry when R⁻¹ is
    /// diagonal). Products over the rest would only add exact zeros.
    /// (Out-of-range indices, which the solver never builds, read as an empty row.)
    fn row(&self, c: Cref) -> (&[T; N], usize, usize) {
        match c {
            Cref::Bound(i) => {
                let i = usize::from(i);
                match self.Rinv.get(i) {
                    Some(r) => (r, i, if self.diagonal { i + 1 } else { N }),
                    None => (&self.x0, N, N),
                }
            }
            Cref::Row(i) => match self.U.get(usize::from(i)) {
                Some(r) => (r, 0, N),
                None => (&self.x0, N, N),
            },
        }
    }

    /// Gram entry `U_a · U_b`. With a diagonal R⁻¹ the bound cases are one product or an
    /// exact zero (the one-term spans of the general path, without walking them).
    pub(crate) fn gram(&self, a: Cref, b: Cref) -> T {
        if self.diagonal {
            match (a, b) {
                (Cref::Bound(i), Cref::Bound(j)) => {
                    return if i == j { self.bound_norm2(i) } else { T::ZERO };
                }
                (Cref::Bound(i), Cref::Row(r)) | (Cref::Row(r), Cref::Bound(i)) => {
                    let (i, r) = (usize::from(i), usize::from(r));
                    return match (self.Rinv.get(i).and_then(|v| v.get(i)), self.U.get(r)) {
                        (Some(&d), Some(u)) => u.get(i).map_or(T::ZERO, |&ui| d * ui),
                        _ => T::ZERO,
                    };
                }
                (Cref::Row(_), Cref::Row(_)) => {}
            }
        }
        if let (Cref::Row(r), Cref::Row(q)) = (a, b)
            && let (Some(ur), Some(uq)) = (self.U.get(usize::from(r)), self.U.get(usize::from(q)))
        {
            return dot(ur, uq);
        }
        let (ra, sa, ea) = self.row(a);
        let (rb, sb, eb) = self.row(b);
        dot_span(ra, rb, sa.max(sb), ea.min(eb))
    }

    /// `u -= y · U_c`. A general row is a whole-length loop (no span to walk); a bound with a
    /// diagonal R⁻¹ is its one entry.
    pub(crate) fn sub_scaled(&self, u: &mut [T; N], y: T, c: Cref) {
        match c {
            Cref::Row(i) => {
                if let Some(r) = self.U.get(usize::from(i)) {
                    for (ui, &ri) in u.iter_mut().zip(r) {
                        *ui -= y * ri;
                    }
                }
            }
            Cref::Bound(i) if self.diagonal => {
                let i = usize::from(i);
                if let (Some(ui), Some(&d)) =
                    (u.get_mut(i), self.Rinv.get(i).and_then(|r| r.get(i)))
                {
                    *ui -= y * d;
                }
            }
            Cref::Bound(_) => {
                let (r, start, end) = self.row(c);
                for (ui, &ri) in u.iter_mut().zip(r).take(end).skip(start) {
                    *ui -= y * ri;
                }
            }
        }
    }

    /// `x = R⁻¹ u + x0`.
    pub(crate) fn primal(&self, u: &[T; N]) -> [T; N] {
        let mut x = self.x0;
        for (i, (xi, row)) in x.iter_mut().zip(&self.Rinv).enumerate() {
            if self.diagonal {
                if let (Some(&d), Some(&ui)) = (row.get(i), u.get(i)) {
                    *xi += d * ui;
                }
            } else {
                *xi += dot_span(row, u, i, N);
            }
        }
        x
    }

    /// Whether H, hence R⁻¹, is diagonal: then distinct bounds are orthogonal in the
    /// transformed space and bound i's squared norm is `R⁻¹_ii²` ([`bound_norm2`](Self::bound_norm2)).
    pub(crate) fn is_diagonal(&self) -> bool {
        self.diagonal
    }

    /// `‖U_c‖²` of the bound on `x_i` when R⁻¹ is diagonal: `R⁻¹_ii²`, the value [`gram`](Self::gram)
    /// computes (a one-term span).
    pub(crate) fn bound_norm2(&self, i: u16) -> T {
        let i = usize::from(i);
        let v = self
            .Rinv
            .get(i)
            .and_then(|r| r.get(i))
            .copied()
            .unwrap_or(T::ZERO);
        v * v
    }

    /// `a·x0` of constraint `c` (the offset of its transformed right-hand side).
    pub(crate) fn offset(&self, c: Cref) -> T {
        match c {
            Cref::Bound(i) => self.x0.get(usize::from(i)).copied(),
            Cref::Row(i) => self.Ax0.get(usize::from(i)).copied(),
        }
        .unwrap_or(T::ZERO)
    }
}

/// `Σ_{start ≤ k < end} a_k b_k`.
fn dot_span<T: Real>(a: &[T], b: &[T], start: usize, end: usize) -> T {
    a.iter()
        .zip(b)
        .take(end)
        .skip(start)
        .fold(T::ZERO, |s, (&x, &y)| s + x * y)
}

/// `a · b` of whole rows: a fixed-length loop, which unrolls (no span to walk).
pub(crate) fn dot<T: Real, const N: usize>(a: &[T; N], b: &[T; N]) -> T {
    let mut s = T::ZERO;
    for k in 0..N {
        s += a[k] * b[k];
    }
    s
}

/// Whether every entry above the diagonal is zero (the solver reads only the upper triangle).
/// H is finite here (the solver checks first), so the sum of magnitudes is zero exactly when
/// every term is: one add per entry, no branch.
#[allow(clippy::float_cmp)] // exact zeros are what makes the shortcut exact
fn is_diagonal<T: Real, const N: usize>(H: &[[T; N]; N]) -> bool {
    let off: T = H.iter().enumerate().fold(T::ZERO, |acc, (i, row)| {
        row.iter().skip(i + 1).fold(acc, |a, &h| a + h.abs())
    });
    off == T::ZERO
}
