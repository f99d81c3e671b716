//! The reference QP solver: the core's [`Problem`] solved by clarabel (an interior-point
//! solver), for agreement tests and the benchmark of `genu_core::qp`.
//!
//! # Translation
//! clarabel solves `min ½xᵀPx + qᵀx` s.t. `Ax + s = b`, `s ∈ K`, with `Px + q + Aᵀz = 0`.
//! The core's problem maps to it row by row, equalities first:
//! - `P` = the upper triangle of `H` (dense, zeros kept), `q = f`;
//! - an equality (`b_lower == b_upper`, general row or bound) is one row of the ZeroCone;
//! - each present side of an inequality is one NonnegativeCone row: `a·x ≤ b_upper` as `a`,
//!   `a·x ≥ b_lower` as `−a` with `−b_lower`; sides at [`Real::UNBOUNDED`] are skipped.
//!
//! The core's multiplier of a constraint (`H x + f + Aᵀ y + z = 0`, `y ≥ 0` at an upper side,
//! `≤ 0` at a lower side) is then the clarabel dual of its upper (or equality) row minus that
//! of its lower row.
//!
//! # Settings
//! `verbose = false`, gap and feasibility tolerances 1e-12 (clarabel's defaults are 1e-8; at
//! 1e-10 its x was still up to 7e-6 off the optimum on nearly degenerate random instances),
//! presolve off and structural zeros kept so that [`ReferenceSolver`] can update data in place.
//!
//! [`Real::UNBOUNDED`]: genu_core::qp::Real::UNBOUNDED

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DataUpdateError, DefaultSettings, DefaultSolver, IPSolver, SolverError, SolverStatus,
    SupportedConeT,
};
use genu_core::qp::{Problem, Real, Status};

/// Gap (absolute and relative) and feasibility tolerance given to clarabel.
pub const REFERENCE_TOL: f64 = 1e-12;

/// Why a problem could not be handed to clarabel.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// NaN or ±∞ in a field of the problem.
    #[error("qp reference: non-finite value in {field}")]
    NonFinite {
        /// The field (`H`, `f`, `A`, `b_lower`, `b_upper`, `x_lower`, `x_upper`).
        field: &'static str,
    },
    /// A lower side above its upper side.
    #[error("qp reference: {what} {index} has lower side {lower} above upper side {upper}")]
    CrossedSides {
        /// `"row"` (general row) or `"bound"` (simple bound).
        what: &'static str,
        /// Index of the row or variable.
        index: usize,
        /// The lower side.
        lower: f64,
        /// The upper side.
        upper: f64,
    },
    /// clarabel rejected the data or settings when building its solver.
    #[error("qp reference: clarabel setup failed: {0}")]
    Setup(#[from] SolverError),
    /// clarabel rejected an in-place data update.
    #[error("qp reference: clarabel data update failed: {0}")]
    Update(#[from] DataUpdateError),
}

/// The reference solution in the core's conventions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSolution<const N: usize, const M: usize> {
    /// clarabel's status mapped to the core's: `Solved` → `Solved`, (almost) primal
    /// infeasible → `Infeasible`, iteration or time cap → `MaxIterations`, (almost) dual
    /// infeasible (unbounded, so H not positive definite) → `NotPositiveDefinite`, anything
    /// else (including `AlmostSolved`) → `NumericalError`.
    pub status: Status,
    /// clarabel's own status, for messages.
    pub clarabel_status: SolverStatus,
    /// Primal solution.
    pub x: [f64; N],
    /// Multipliers of the general rows (core sign convention).
    pub y: [f64; M],
    /// Multipliers of the simple bounds (core sign convention).
    pub z: [f64; N],
    /// Interior-point iterations.
    pub iterations: u32,
}

/// Solves `p` with a fresh clarabel solver.
pub fn solve_reference<const N: usize, const M: usize>(
    p: &Problem<f64, N, M>,
) -> Result<ReferenceSolution<N, M>, ReferenceError> {
    ReferenceSolver::new().solve(p)
}

/// The settings described in the module docs.
pub fn reference_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        tol_gap_abs: REFERENCE_TOL,
        tol_gap_rel: REFERENCE_TOL,
        tol_feas: REFERENCE_TOL,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        ..DefaultSettings::default()
    }
}

/// Which constraint a clarabel row comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    /// General row `i`.
    Row(usize),
    /// Simple bound on `x_j`.
    Bound(usize),
}

/// One clarabel row: its source, its sign (`+1` upper or equality, `−1` lower) and whether it
/// is an equality. The list of these is the sparsity and cone structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RowSpec {
    source: Source,
    lower: bool,
    equality: bool,
}

/// The clarabel data of one problem.
struct Data {
    specs: Vec<RowSpec>,
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

fn check<const N: usize, const M: usize>(p: &Problem<f64, N, M>) -> Result<(), ReferenceError> {
    let finite = |s: &[f64]| s.iter().all(|v| v.is_finite());
    let fields: [(&'static str, bool); 7] = [
        ("H", p.H.iter().all(|r| finite(r))),
        ("f", finite(&p.f)),
        ("A", p.A.iter().all(|r| finite(r))),
        ("b_lower", finite(&p.b_lower)),
        ("b_upper", finite(&p.b_upper)),
        ("x_lower", finite(&p.x_lower)),
        ("x_upper", finite(&p.x_upper)),
    ];
    if let Some((field, _)) = fields.iter().find(|(_, ok)| !ok) {
        return Err(ReferenceError::NonFinite { field });
    }
    for (what, lo, hi) in [
        ("row", &p.b_lower[..], &p.b_upper[..]),
        ("bound", &p.x_lower[..], &p.x_upper[..]),
    ] {
        for (index, (&lower, &upper)) in lo.iter().zip(hi).enumerate() {
            if lower > upper {
                return Err(ReferenceError::CrossedSides {
                    what,
                    index,
                    lower,
                    upper,
                });
            }
        }
    }
    Ok(())
}

/// The row structure: equalities first, then the present inequality sides.
fn row_specs<const N: usize, const M: usize>(p: &Problem<f64, N, M>) -> Vec<RowSpec> {
    let sides = (0..M)
        .map(|i| (Source::Row(i), p.b_lower[i], p.b_upper[i]))
        .chain((0..N).map(|j| (Source::Bound(j), p.x_lower[j], p.x_upper[j])));
    let mut equalities = Vec::new();
    let mut inequalities = Vec::new();
    for (source, lower, upper) in sides {
        #[allow(clippy::float_cmp)] // equal sides are the core's definition of an equality
        if lower == upper {
            equalities.push(RowSpec {
                source,
                lower: false,
                equality: true,
            });
            continue;
        }
        if upper < f64::UNBOUNDED {
            inequalities.push(RowSpec {
                source,
                lower: false,
                equality: false,
            });
        }
        if lower > -f64::UNBOUNDED {
            inequalities.push(RowSpec {
                source,
                lower: true,
                equality: false,
            });
        }
    }
    equalities.extend(inequalities);
    equalities
}

impl Data {
    fn new<const N: usize, const M: usize>(p: &Problem<f64, N, M>) -> Self {
        let specs = row_specs(p);
        // P: upper triangle, column by column, every entry kept (even zeros) so that the
        // sparsity pattern is the same for every problem of this size.
        let mut colptr = vec![0];
        let mut rowval = Vec::with_capacity(N * (N + 1) / 2);
        let mut nzval = Vec::with_capacity(N * (N + 1) / 2);
        for j in 0..N {
            for (i, row) in p.H.iter().enumerate().take(j + 1) {
                rowval.push(i);
                nzval.push(row[j]);
            }
            colptr.push(rowval.len());
        }
        let pm = CscMatrix::new(N, N, colptr, rowval, nzval);

        // A: general rows dense, bound rows one entry.
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for j in 0..N {
            for (r, spec) in specs.iter().enumerate() {
                let sign = if spec.lower { -1.0 } else { 1.0 };
                let value = match spec.source {
                    Source::Row(i) => p.A[i][j],
                    Source::Bound(k) if k == j => 1.0,
                    Source::Bound(_) => continue,
                };
                rowval.push(r);
                nzval.push(sign * value);
            }
            colptr.push(rowval.len());
        }
        let am = CscMatrix::new(specs.len(), N, colptr, rowval, nzval);

        let b = specs
            .iter()
            .map(|spec| {
                let (lower, upper) = match spec.source {
                    Source::Row(i) => (p.b_lower[i], p.b_upper[i]),
                    Source::Bound(j) => (p.x_lower[j], p.x_upper[j]),
                };
                if spec.lower { -lower } else { upper }
            })
            .collect();
        let n_eq = specs.iter().filter(|s| s.equality).count();
        let n_ineq = specs.len() - n_eq;
        let mut cones = Vec::new();
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if n_ineq > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_ineq));
        }
        Self {
            specs,
            p: pm,
            q: p.f.to_vec(),
            a: am,
            b,
            cones,
        }
    }
}

/// A clarabel solver kept across a sequence of problems of one size.
///
/// When a problem has the same row structure as the previous one (the same equalities and the
/// same present sides, as in a gait sequence), the solver's data are overwritten in place with
/// `update_P`, `update_q`, `update_A` and `update_b` (the patterns are dense, so only the values
/// change); clarabel then reuses its symbolic factorisation and equilibration from the first
/// problem. A different structure rebuilds the solver.
pub struct ReferenceSolver {
    solver: Option<(Vec<RowSpec>, DefaultSolver<f64>)>,
    rebuilds: usize,
}

impl std::fmt::Debug for ReferenceSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReferenceSolver")
            .field("rows", &self.solver.as_ref().map(|(s, _)| s.len()))
            .field("rebuilds", &self.rebuilds)
            .finish()
    }
}

impl Default for ReferenceSolver {
    fn default() -> Self {
        Self::new()
    }
}

impl ReferenceSolver {
    /// A solver with nothing built yet.
    pub fn new() -> Self {
        Self {
            solver: None,
            rebuilds: 0,
        }
    }

    /// How many times a clarabel solver was built (1 for a sequence of one structure).
    pub fn rebuilds(&self) -> usize {
        self.rebuilds
    }

    /// Solves `p`, updating the kept clarabel solver in place when the structure allows.
    pub fn solve<const N: usize, const M: usize>(
        &mut self,
        p: &Problem<f64, N, M>,
    ) -> Result<ReferenceSolution<N, M>, ReferenceError> {
        check(p)?;
        let data = Data::new(p);
        let solver = match self.solver.take() {
            Some((specs, mut solver)) if specs == data.specs && solver.solution.x.len() == N => {
                solver.update_P(&data.p.nzval)?;
                solver.update_q(&data.q)?;
                solver.update_A(&data.a.nzval)?;
                solver.update_b(&data.b)?;
                self.solver.insert((specs, solver))
            }
            _ => {
                let solver = DefaultSolver::new(
                    &data.p,
                    &data.q,
                    &data.a,
                    &data.b,
                    &data.cones,
                    reference_settings(),
                )?;
                self.rebuilds += 1;
                self.solver.insert((data.specs.clone(), solver))
            }
        };
        let (specs, solver) = (&solver.0, &mut solver.1);
        solver.solve();
        let sol = &solver.solution;
        let mut x = [0.0; N];
        for (xi, &v) in x.iter_mut().zip(&sol.x) {
            *xi = v;
        }
        let mut y = [0.0; M];
        let mut z = [0.0; N];
        for (spec, &dual) in specs.iter().zip(&sol.z) {
            let signed = if spec.lower { -dual } else { dual };
            let slot = match spec.source {
                Source::Row(i) => y.get_mut(i),
                Source::Bound(j) => z.get_mut(j),
            };
            if let Some(slot) = slot {
                *slot += signed;
            }
        }
        Ok(ReferenceSolution {
            status: map_status(sol.status),
            clarabel_status: sol.status,
            x,
            y,
            z,
            iterations: sol.iterations,
        })
    }
}

fn map_status(status: SolverStatus) -> Status {
    match status {
        SolverStatus::Solved => Status::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Status::Infeasible,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => Status::MaxIterations,
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            Status::NotPositiveDefinite
        }
        _ => Status::NumericalError,
    }
}

#[cfg(test)]
mod tests {

    use super::*;

    /// `min ½(x₀² + x₁²) − x₀ − x₁` s.t. `x₀ + x₁ = 1`, `x₀ ≤ 0.2`: the bound holds, so
    /// x = (0.2, 0.8); stationarity gives y = 0.2 (equality) and z₀ = 0.6 (upper side, ≥ 0).
    #[test]
    fn analytic_case_and_signs() {
        let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [-1.0, -1.0]);
        p.set_equality(0, [1.0, 1.0], 1.0);
        p.set_bounds(0, -1e30, 0.2);
        let s = solve_reference(&p).unwrap();
        assert_eq!(s.status, Status::Solved);
        let expect = |got: f64, want: f64| assert!((got - want).abs() < 1e-8, "{got} vs {want}");
        expect(s.x[0], 0.2);
        expect(s.x[1], 0.8);
        expect(s.y[0], 0.2);
        expect(s.z[0], 0.6);
        expect(s.z[1], 0.0);

        // A lower side held: x₁ ≥ 0.9 makes x = (0.1, 0.9), y = 0.9, z₁ = −0.8 (≤ 0).
        p.set_bounds(0, -1e30, 1e30).set_bounds(1, 0.9, 1e30);
        let mut solver = ReferenceSolver::new();
        let s = solver.solve(&p).unwrap();
        expect(s.x[0], 0.1);
        expect(s.y[0], 0.9);
        expect(s.z[1], -0.8);
        // Same structure, new values: updated in place, not rebuilt. With f = (−2, −1) the
        // bound still holds: x = (0.1, 0.9), y = 2 − 0.1 = 1.9, z₁ = 1 − 0.9 − 1.9 = −1.8.
        p.f = [-2.0, -1.0];
        let s = solver.solve(&p).unwrap();
        assert_eq!(solver.rebuilds(), 1);
        expect(s.x[0], 0.1);
        expect(s.y[0], 1.9);
        expect(s.z[1], -1.8);
    }

    #[test]
    fn bad_input_is_named() {
        let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, f64::NAN]);
        let e = solve_reference(&p).unwrap_err();
        assert!(e.to_string().contains("non-finite value in f"), "{e}");
        p.f = [0.0; 2];
        p.set_bounds(1, 2.0, 1.0);
        let e = solve_reference(&p).unwrap_err();
        assert!(e.to_string().contains("bound 1 has lower side 2"), "{e}");
    }

    #[test]
    fn infeasible_maps_to_infeasible() {
        let mut p = Problem::<f64, 2, 1>::new([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
        p.set_equality(0, [1.0, 1.0], 5.0);
        p.set_bounds(0, 0.0, 1.0).set_bounds(1, 0.0, 1.0);
        let s = solve_reference(&p).unwrap();
        assert_eq!(s.status, Status::Infeasible, "{:?}", s.clarabel_status);
    }
}
