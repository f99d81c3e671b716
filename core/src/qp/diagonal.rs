//! [`DiagonalProblem`]: a QP whose Hessian is diagonal, with equality rows and simple bounds
//! only (the reduced knee model's shape), solved by [`DualNewton`](super::DualNewton).

use super::real::all_finite;
use super::{Problem, Real};

/// A QP with a diagonal Hessian, `M` equality rows and simple bounds:
///
/// ```text
/// minimise   ½ Σ h_i x_i² + fᵀ x           h_i > 0
/// subject to A x = b                        (M equality rows)
///            x_lower ≤ x ≤ x_upper          (N simple bounds; x_lower[j] == x_upper[j] fixes x_j)
/// ```
///
/// - Only the diagonal `h` of H is stored: `N` scalars instead of `N²`, and nothing to check
///   or factorise.
/// - A side at or beyond [`Real::UNBOUNDED`] is absent; NaN and ±∞ anywhere are rejected
///   (`Status::NonFiniteInput`).
/// - A zero row with `b = 0` is a consistent equality that constrains nothing; a zero row with
///   `b ≠ 0` makes the problem infeasible.
/// - [`to_dense`](Self::to_dense) gives the same QP as a [`Problem`] (the general solver, the
///   brute-force oracle and clarabel read that), and [`from_dense`](Self::from_dense) takes one
///   of that shape back.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagonalProblem<T, const N: usize, const M: usize> {
    /// Diagonal of the Hessian (every entry positive).
    pub h: [T; N],
    /// Linear cost term.
    pub f: [T; N],
    /// Equality rows, one per constraint.
    pub A: [[T; N]; M],
    /// Right-hand sides of the equality rows.
    pub b: [T; M],
    /// Lower simple bounds on x.
    pub x_lower: [T; N],
    /// Upper simple bounds on x.
    pub x_upper: [T; N],
}

#[allow(non_snake_case)]
impl<T: Real, const N: usize, const M: usize> DiagonalProblem<T, N, M> {
    /// The problem `min ½ Σ h_i x_i² + fᵀx` with every row zero (`0 = 0`) and every bound absent.
    pub fn new(h: [T; N], f: [T; N]) -> Self {
        Self {
            h,
            f,
            A: [[T::ZERO; N]; M],
            b: [T::ZERO; M],
            x_lower: [-T::UNBOUNDED; N],
            x_upper: [T::UNBOUNDED; N],
        }
    }

    /// Sets row `i` to the equality `a·x = b` (ignored if `i ≥ M`).
    pub fn set_equality(&mut self, i: usize, a: [T; N], b: T) -> &mut Self {
        if let (Some(row), Some(side)) = (self.A.get_mut(i), self.b.get_mut(i)) {
            *row = a;
            *side = b;
        }
        self
    }

    /// Sets the bounds `lower ≤ x_j ≤ upper` (ignored if `j ≥ N`).
    pub fn set_bounds(&mut self, j: usize, lower: T, upper: T) -> &mut Self {
        if let (Some(l), Some(u)) = (self.x_lower.get_mut(j), self.x_upper.get_mut(j)) {
            *l = lower;
            *u = upper;
        }
        self
    }

    /// The same problem in another precision, rounding each entry through `f64`.
    pub fn cast<U: Real>(&self) -> DiagonalProblem<U, N, M> {
        let c = |v: T| U::from_f64(v.to_f64());
        DiagonalProblem {
            h: self.h.map(c),
            f: self.f.map(c),
            A: self.A.map(|row| row.map(c)),
            b: self.b.map(c),
            x_lower: self.x_lower.map(c),
            x_upper: self.x_upper.map(c),
        }
    }

    /// The same QP as a dense [`Problem`]: `H = diag(h)`, each row an equality (equal sides).
    pub fn to_dense(&self) -> Problem<T, N, M> {
        let mut H = [[T::ZERO; N]; N];
        for (i, (row, &h)) in H.iter_mut().zip(&self.h).enumerate() {
            if let Some(slot) = row.get_mut(i) {
                *slot = h;
            }
        }
        Problem {
            H,
            f: self.f,
            A: self.A,
            b_lower: self.b,
            b_upper: self.b,
            x_lower: self.x_lower,
            x_upper: self.x_upper,
        }
    }

    /// The dense problem `p` as a diagonal one, if it has this shape: H zero off the diagonal
    /// (upper triangle, as the solvers read it) and every row an equality (equal finite sides).
    #[allow(clippy::float_cmp)] // exact: that is the shape
    pub fn from_dense(p: &Problem<T, N, M>) -> Option<Self> {
        let off_diagonal_zero =
            p.H.iter()
                .enumerate()
                .all(|(i, row)| row.iter().skip(i + 1).all(|&v| v == T::ZERO));
        let equalities = p
            .b_lower
            .iter()
            .zip(&p.b_upper)
            .all(|(&lo, &hi)| lo == hi && hi.abs() < T::UNBOUNDED);
        if !(off_diagonal_zero && equalities) {
            return None;
        }
        let mut h = [T::ZERO; N];
        for (i, (slot, row)) in h.iter_mut().zip(&p.H).enumerate() {
            *slot = row.get(i).copied().unwrap_or(T::ZERO);
        }
        Some(Self {
            h,
            f: p.f,
            A: p.A,
            b: p.b_lower,
            x_lower: p.x_lower,
            x_upper: p.x_upper,
        })
    }

    /// The cost `½ Σ h_i x_i² + fᵀ x`.
    pub fn objective(&self, x: &[T; N]) -> T {
        let half = T::ONE / (T::ONE + T::ONE);
        let mut total = T::ZERO;
        for ((&h, &f), &xi) in self.h.iter().zip(&self.f).zip(x) {
            total += (half * h * xi + f) * xi;
        }
        total
    }

    /// Whether every entry of every array is finite (the solver's first check).
    pub fn is_finite(&self) -> bool {
        all_finite(&self.h)
            && all_finite(&self.f)
            && self.A.iter().all(|r| all_finite(r))
            && all_finite(&self.b)
            && all_finite(&self.x_lower)
            && all_finite(&self.x_upper)
    }
}
