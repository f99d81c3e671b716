//! Solver settings and their validation.

use core::fmt;

use super::Real;

/// Iteration caps and tolerances of the dual active-set solver.
///
/// An *iteration* is one change of the working set (a constraint added or removed); the final
/// pass that only confirms optimality is not counted. All tolerances are absolute and assume a
/// unit-scaled problem (unit-norm rows, variables of order one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings<T> {
    /// Cap on working-set changes per `solve` call, warm attempt and cold fallback together.
    /// This is what bounds the worst-case execution time.
    pub max_iterations: u32,
    /// Cap on the warm-started attempt; when it is reached the solver restarts cold with the
    /// budget left. A poor warm start can cost more than a cold one (realtime-qp notes, §3.2).
    pub warm_max_iterations: u32,
    /// A constraint counts as violated when it is off by more than this (constraint units).
    pub primal_tol: T,
    /// A multiplier counts as having the wrong sign when it is below `-dual_tol`.
    pub dual_tol: T,
    /// Relative pivot threshold: a new working-set row whose LDLᵀ pivot is at most
    /// `pivot_tol` times its squared norm is treated as linearly dependent; the same ratio
    /// rejects a Cholesky pivot of H as not positive definite.
    pub pivot_tol: T,
}

impl<T: Real> Default for Settings<T> {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            warm_max_iterations: 50,
            primal_tol: T::DEFAULT_PRIMAL_TOL,
            dual_tol: T::DEFAULT_DUAL_TOL,
            pivot_tol: T::DEFAULT_PIVOT_TOL,
        }
    }
}

impl<T: Real> Settings<T> {
    /// Checks that the caps are usable and every tolerance is finite and in range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if self.max_iterations == 0 {
            return Err(SettingsError::ZeroIterations);
        }
        if self.warm_max_iterations > self.max_iterations {
            return Err(SettingsError::WarmCapExceedsTotal {
                warm: self.warm_max_iterations,
                total: self.max_iterations,
            });
        }
        for (name, value) in [
            ("primal_tol", self.primal_tol),
            ("dual_tol", self.dual_tol),
            ("pivot_tol", self.pivot_tol),
        ] {
            if !(value.is_finite() && value > T::ZERO) {
                return Err(SettingsError::BadTolerance { name });
            }
        }
        if self.pivot_tol >= T::ONE {
            return Err(SettingsError::BadTolerance { name: "pivot_tol" });
        }
        Ok(())
    }
}

/// Why a [`Settings`] value was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SettingsError {
    /// `max_iterations` is zero: no working-set change could ever be made.
    ZeroIterations,
    /// `warm_max_iterations` is larger than the total cap.
    WarmCapExceedsTotal {
        /// The warm cap given.
        warm: u32,
        /// The total cap given.
        total: u32,
    },
    /// A tolerance is NaN, infinite, not positive, or (for `pivot_tol`) not below one.
    BadTolerance {
        /// Name of the offending field.
        name: &'static str,
    },
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroIterations => write!(f, "qp settings: max_iterations must be at least 1"),
            Self::WarmCapExceedsTotal { warm, total } => write!(
                f,
                "qp settings: warm_max_iterations ({warm}) exceeds max_iterations ({total})"
            ),
            Self::BadTolerance { name } => write!(
                f,
                "qp settings: {name} must be finite and positive (pivot_tol also below 1)"
            ),
        }
    }
}

impl core::error::Error for SettingsError {}
