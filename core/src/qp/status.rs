//! What a solve returns: [`Status`], [`Start`] and [`Solution`].

use core::fmt;

use super::{ActiveSet, Real};

/// Outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Optimal within the tolerances: primal and dual feasible, complementary, stationary.
    Solved,
    /// The iteration cap was reached first; `x` is an infeasible intermediate iterate.
    MaxIterations,
    /// The constraints contradict each other (a side pair, dependent equalities, or a
    /// certificate from the dual: the dual objective is unbounded along a ray).
    Infeasible,
    /// NaN or ±∞ in H, f, A or a bound; rejected before any work.
    NonFiniteInput,
    /// H is not (numerically) positive definite: a Cholesky pivot fell below
    /// `pivot_tol` times its diagonal entry.
    NotPositiveDefinite,
    /// An intermediate quantity overflowed or became NaN, or the result failed the final
    /// accuracy check on the held constraints (finite but extreme input, e.g. huge scale).
    NumericalError,
}

impl Status {
    /// Whether the solve produced an optimal solution.
    pub fn is_solved(self) -> bool {
        self == Self::Solved
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Solved => "solved",
            Self::MaxIterations => "iteration cap reached",
            Self::Infeasible => "infeasible constraints",
            Self::NonFiniteInput => "non-finite input (NaN or infinity)",
            Self::NotPositiveDefinite => "Hessian not positive definite",
            Self::NumericalError => "numerical error (overflow or NaN during the solve)",
        })
    }
}

/// How the solve was started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Start {
    /// From the equalities only.
    #[default]
    Cold,
    /// From the given working set, which led to the result.
    Warm,
    /// The warm attempt failed (singular set, warm cap, numerical trouble) and a cold start
    /// produced the result.
    ColdAfterWarm,
}

/// Result of [`Solver::solve`](super::Solver::solve).
///
/// Multiplier convention (as OSQP and clarabel report them): at the solution
/// `H x + f + Aᵀ y + z = 0`, with `y_i ≥ 0` when row i holds its upper side, `y_i ≤ 0` at its
/// lower side, `y_i` free for an equality, and zero when inactive; `z` likewise for the bounds.
/// `x`, `y`, `z` are meaningful only when `status` is `Solved`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution<T, const N: usize, const M: usize> {
    /// Outcome.
    pub status: Status,
    /// Primal solution.
    pub x: [T; N],
    /// Multipliers of the general rows.
    pub y: [T; M],
    /// Multipliers of the simple bounds.
    pub z: [T; N],
    /// Working-set changes made (warm attempt plus cold fallback).
    pub iterations: u32,
    /// Which start produced the result.
    pub start: Start,
    /// Final working set; pass it to the next solve to warm-start.
    pub active: ActiveSet<N, M>,
}

impl<T: Real, const N: usize, const M: usize> Solution<T, N, M> {
    /// An all-zero result carrying `status` (used for rejected input).
    pub(crate) fn empty(status: Status) -> Self {
        Self {
            status,
            x: [T::ZERO; N],
            y: [T::ZERO; M],
            z: [T::ZERO; N],
            iterations: 0,
            start: Start::Cold,
            active: ActiveSet::default(),
        }
    }
}
