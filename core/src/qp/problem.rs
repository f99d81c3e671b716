//! The QP data ([`Problem`]) and the working-set description ([`ActiveSet`]).

use super::Real;
use super::real::all_finite;

/// A dense QP with `N` variables and `M` general rows:
///
/// ```text
/// minimise   ½ xᵀ H x + fᵀ x
/// subject to b_lower ≤ A x ≤ b_upper      (M general rows; b_lower[i] == b_upper[i] is an equality)
///            x_lower ≤ x   ≤ x_upper      (N simple bounds; x_lower[j] == x_upper[j] fixes x_j)
/// ```
///
/// - `H` must be symmetric positive definite; only its upper triangle (`H[i][j]`, `i ≤ j`) is
///   read, but every entry must be finite.
/// - A side at or beyond [`Real::UNBOUNDED`] (`b_upper ≥ 1e30`, `b_lower ≤ -1e30`) is absent.
///   NaN and ±∞ anywhere are rejected (`Status::NonFiniteInput`): on the device they mean an
///   upstream bug, so the solver refuses rather than guesses.
/// - Equalities are rows (or bounds) whose two sides are equal and finite; they are always in
///   the working set. Unused rows can be left zero with absent sides: they never activate.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Problem<T, const N: usize, const M: usize> {
    /// Hessian (symmetric positive definite; upper triangle read).
    pub H: [[T; N]; N],
    /// Linear cost term.
    pub f: [T; N],
    /// General constraint rows, one row per constraint.
    pub A: [[T; N]; M],
    /// Lower sides of the general rows.
    pub b_lower: [T; M],
    /// Upper sides of the general rows.
    pub b_upper: [T; M],
    /// Lower simple bounds on x.
    pub x_lower: [T; N],
    /// Upper simple bounds on x.
    pub x_upper: [T; N],
}

#[allow(non_snake_case)]
impl<T: Real, const N: usize, const M: usize> Problem<T, N, M> {
    /// The same problem in another precision (e.g. the f32 device problem from an f64 host one),
    /// rounding each entry through `f64`.
    pub fn cast<U: Real>(&self) -> Problem<U, N, M> {
        let c = |v: T| U::from_f64(v.to_f64());
        Problem {
            H: self.H.map(|row| row.map(c)),
            f: self.f.map(c),
            A: self.A.map(|row| row.map(c)),
            b_lower: self.b_lower.map(c),
            b_upper: self.b_upper.map(c),
            x_lower: self.x_lower.map(c),
            x_upper: self.x_upper.map(c),
        }
    }

    /// The problem `min ½xᵀHx + fᵀx` with every row zero and every side absent.
    pub fn new(H: [[T; N]; N], f: [T; N]) -> Self {
        Self {
            H,
            f,
            A: [[T::ZERO; N]; M],
            b_lower: [-T::UNBOUNDED; M],
            b_upper: [T::UNBOUNDED; M],
            x_lower: [-T::UNBOUNDED; N],
            x_upper: [T::UNBOUNDED; N],
        }
    }

    /// Sets general row `i` to `lower ≤ a·x ≤ upper` (ignored if `i ≥ M`).
    pub fn set_row(&mut self, i: usize, a: [T; N], lower: T, upper: T) -> &mut Self {
        if let (Some(row), Some(l), Some(u)) = (
            self.A.get_mut(i),
            self.b_lower.get_mut(i),
            self.b_upper.get_mut(i),
        ) {
            *row = a;
            *l = lower;
            *u = upper;
        }
        self
    }

    /// Sets general row `i` to the equality `a·x = b` (ignored if `i ≥ M`).
    pub fn set_equality(&mut self, i: usize, a: [T; N], b: T) -> &mut Self {
        self.set_row(i, a, b, b)
    }

    /// Sets the bounds `lower ≤ x_j ≤ upper` (ignored if `j ≥ N`).
    pub fn set_bounds(&mut self, j: usize, lower: T, upper: T) -> &mut Self {
        if let (Some(l), Some(u)) = (self.x_lower.get_mut(j), self.x_upper.get_mut(j)) {
            *l = lower;
            *u = upper;
        }
        self
    }

    /// The cost `½ xᵀ H x + fᵀ x`, reading H's upper triangle like the solver does.
    pub fn objective(&self, x: &[T; N]) -> T {
        let half = T::ONE / (T::ONE + T::ONE);
        let mut total = T::ZERO;
        for (i, (row, &xi)) in self.H.iter().zip(x).enumerate() {
            // Diagonal once at weight ½, each off-diagonal pair once from the upper triangle.
            let mut acc = half * row.get(i).copied().unwrap_or(T::ZERO) * xi;
            for (&h, &xj) in row.iter().zip(x).skip(i + 1) {
                acc += h * xj;
            }
            total += xi * acc;
        }
        for (&fi, &xi) in self.f.iter().zip(x) {
            total += fi * xi;
        }
        total
    }

    /// Whether every entry of every array is finite (the solver's first check).
    pub fn is_finite(&self) -> bool {
        self.H.iter().all(|r| all_finite(r))
            && all_finite(&self.f)
            && self.A.iter().all(|r| all_finite(r))
            && all_finite(&self.b_lower)
            && all_finite(&self.b_upper)
            && all_finite(&self.x_lower)
            && all_finite(&self.x_upper)
    }
}

/// Which side of a constraint is in the working set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Side {
    /// Not in the working set (multiplier zero).
    #[default]
    Inactive,
    /// Held at its lower side (multiplier ≤ 0).
    Lower,
    /// Held at its upper side (multiplier ≥ 0).
    Upper,
    /// An equality (equal sides): always in the working set, multiplier free.
    Fixed,
}

/// A working set: one [`Side`] per simple bound and per general row.
///
/// The solver returns the final one with every solution; passing it back to the next
/// `solve` warm-starts from it. `Fixed` entries are informational: equalities are
/// recognised from the problem data, not from this set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ActiveSet<const N: usize, const M: usize> {
    /// Sides of the simple bounds `x_lower ≤ x ≤ x_upper`.
    pub bounds: [Side; N],
    /// Sides of the general rows `b_lower ≤ A x ≤ b_upper`.
    pub rows: [Side; M],
}

impl<const N: usize, const M: usize> Default for ActiveSet<N, M> {
    fn default() -> Self {
        Self {
            bounds: [Side::Inactive; N],
            rows: [Side::Inactive; M],
        }
    }
}

impl<const N: usize, const M: usize> ActiveSet<N, M> {
    /// Number of entries that are not `Inactive`.
    pub fn len(&self) -> usize {
        self.bounds
            .iter()
            .chain(&self.rows)
            .filter(|s| **s != Side::Inactive)
            .count()
    }

    /// Whether every entry is `Inactive`.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
