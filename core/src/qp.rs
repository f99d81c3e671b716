//! Real-time QP solver: a dense dual active-set method with recursive LDLᵀ updates, in the
//! style of DAQP (Arnström, Bemporad & Axehill, IEEE TAC 67(8), 2022), written from the
//! published algorithm.
//!
//! # Problem
//! ```text
//! minimise   ½ xᵀ H x + fᵀ x                        H symmetric positive definite (N × N)
//! subject to b_lower ≤ A x ≤ b_upper                M general rows; equal sides = equality
//!            x_lower ≤ x   ≤ x_upper                N simple bounds, never stored as rows
//! ```
//! Sizes are const generics ([`Problem<T, N, M>`](Problem), [`Solver<T, N, M>`](Solver)); the
//! scalar is generic over [`Real`] (`f32` on the device, `f64` for host comparisons). The knee
//! problem is N = 12 (10 muscle groups + 2 contact forces), 3 equality rows, bounds on all.
//!
//! # Algorithm
//! 1. **Setup** (every call): check finiteness and side order, Cholesky `H = RᵀR`, form R⁻¹,
//!    `U = A R⁻¹` and `x0 = −H⁻¹f`. The QP becomes the least-distance problem
//!    `min ½‖u‖²` s.t. `U_c u ≤ b_c − a_c·x0` with `x = R⁻¹u + x0`; a bound on `x_i` has
//!    `U_c` = row i of R⁻¹, so bounds cost no storage (module `ldp`). A diagonal H (the
//!    reduced knee model's) skips the factorisation: R⁻¹ = diag(1/√h_ii), the same values the
//!    general path computes. Square roots are the FPU's on hard-float Arm ([`sqrtf`]).
//! 2. **Start**: the working set W holds every equality, plus the given warm set; all
//!    multipliers start at zero, which is dual feasible. With a diagonal H the warm bounds go
//!    into the factor first: distinct bounds are orthogonal in the transformed space, so their
//!    block of the LDLᵀ factor is diagonal (no solve), and only the rows are factorised
//!    against them (a dependent equality then sends the solve to its cold attempt). The factor
//!    keeps that diagonal block's length, and its solves, appends and downdates
//!    skip the block's zero rows.
//! 3. **Iterate** on the dual, `min ½ yᵀ G y + dᵀ y` over W with `G = U_W U_Wᵀ`:
//!    - solve `G_WW y* = −d_W` with the LDLᵀ factor of `G_WW`;
//!    - if some inequality multiplier of `y*` has the wrong sign, step from y towards y* until
//!      the first one reaches zero and remove that constraint (rank-one downdate);
//!    - otherwise take `y = y*`, form `x`, and stop if no constraint is violated by more than
//!      `primal_tol`; else add the most violated one (one forward solve). If it is linearly
//!      dependent on W, move along the dual ray that keeps `Gy` fixed until a multiplier
//!      reaches zero and remove that constraint first; no such multiplier proves infeasibility.
//! 4. **Warm-start fallback**: a warm set that is linearly dependent, or a warm attempt that
//!    hits `warm_max_iterations` or a numerical error, is followed by a cold attempt with the
//!    iterations left. `max_iterations` caps the whole call.
//!
//! # Invariants
//! - The working set is linearly independent (`|W| ≤ N`) and always contains the equalities.
//! - Multipliers of held inequalities are dual feasible (`λ ≥ 0`) at every iterate, so the
//!   primal iterate is infeasible until the end: stopping early gives no usable x.
//! - Identical inputs give bit-identical outputs; the only state carried between calls is the
//!   warm set the caller passes in (workspace entries beyond the working set are never read).
//! - No allocation and no reachable panic: a thumbv7em firmware build of
//!   `Solver<f32, 12, 3>::solve` whose panic handler calls an undefined symbol links at
//!   opt-level 3, 2, "s" and "z". Divisions only where unavoidable: N in the Cholesky factor,
//!   one per LDLᵀ append and per downdated column, one per candidate step length; the solves
//!   multiply by stored reciprocals.
//!
//! # Cost on the device
//! Profiled per instruction under QEMU (`firmware-sim/qemu/profile.sh`) on the og3 stream and
//! cut with the same results bit for bit: bound Gram entries and bound rows of `u` are one
//! product with a diagonal H (no span walked), whole rows are fixed-length loops, finiteness is
//! one multiply-add per entry (`real::all_finite`), the most violated side is found by direct
//! loops over the side arrays, and the factor skips its diagonal block. About 9 500 Cortex-M4
//! instructions of fixed cost plus 1 700–2 700 per working-set change on the knee QP; the
//! device solves that QP with [`DualNewton`] (about half the instructions, at most 3 steps on
//! JW's streams).
//!
//! # Accuracy contract of `Solved`
//! Inactive sides hold to `primal_tol` (absolute); held sides hold by construction up to
//! rounding, checked to `√primal_tol` relative (else `NumericalError`); multipliers of held
//! inequalities have the right sign to `dual_tol`. Tolerances are absolute, so scale the
//! problem to unit-norm rows and O(1) variables (activations, body weights).
//!
//! # Signs
//! `H x + f + Aᵀ y + z = 0` at the solution; `y_i ≥ 0` at an upper side, `≤ 0` at a lower
//! side, free for equalities (see [`Solution`]).
//!
//! # Size
//! `size_of::<Solver<f32, 12, 3>>()` = **1760 bytes** on every target (u16 indices, no
//! `usize` fields); a compile-time assertion keeps it so (`Solver<f64, 12, 3>`: 3424 bytes).
//! A solve also puts about N² scalars on the stack (the Cholesky factor during setup).
//!
//! # Modules
//! [`Real`] (scalar trait), [`Settings`], [`Problem`] and [`ActiveSet`], [`Status`] and
//! [`Solution`], [`Solver`]; internally `ldp` (the transform) and `ldl` (the factor).
#![allow(non_snake_case)]

mod diagonal;
mod dual_newton;
mod ldl;
mod ldp;
mod problem;
mod real;
mod settings;
mod solver;
mod status;

pub use diagonal::DiagonalProblem;
pub use dual_newton::DualNewton;
pub use problem::{ActiveSet, Problem, Side};
pub use real::{Real, sqrtf};
pub use settings::{Settings, SettingsError};
pub use solver::Solver;
pub use status::{Solution, Start, Status};

/// Bytes of the knee-sized f32 solver (`Solver<f32, 12, 3>`), the RAM budget on the device.
pub const KNEE_SOLVER_F32_BYTES: usize = core::mem::size_of::<Solver<f32, 12, 3>>();

const _: () = assert!(
    KNEE_SOLVER_F32_BYTES == 1760,
    "Solver<f32, 12, 3> changed size: update the docs"
);

#[cfg(test)]
mod tests;
