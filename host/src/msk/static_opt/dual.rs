//! genu's solver of the static-optimisation QP ([`Solver::Genu`](super::Solver::Genu)): the
//! zero-weight multipliers eliminated, then genu-core's semi-smooth Newton method on the dual
//! ([`DualNewton`], the device's solver) in f64, warm-started from the previous frame.
//!
//! # The QP (scaled, module docs of [`super`])
//! `min ½ x̃ᵀ diag(w) x̃` s.t. `A x̃ = b` (one row per generalised coordinate) and simple
//! bounds. Variables with `w = 0` (the rigid-body rows' multipliers) are free: split
//! `x̃ = (y, z)` into weighted `y` and zero-weight `z`, and `A = [A_y A_z]`.
//!
//! # Elimination of `z`
//! `A_z = Q [R; 0]` (Householder QR, `Q = [Q₁ Q₂]`). The rows `Q₂ᵀ` do not see `z`:
//! `Q₂ᵀ A_y y = Q₂ᵀ b` are the equalities of a strictly convex QP in `y` alone, with a diagonal
//! Hessian and simple bounds: genu-core's [`DiagonalProblem`]. The rows `Q₁ᵀ` then give
//! `z = R⁻¹ Q₁ᵀ (b − A_y y)`, unique when `A_z` has full column rank (`K` of full row rank). This
//! is the null-space projection of Moissenet 2014, done per frame on the full form.
//!
//! # Warm start
//! The equality multipliers of the full form, `μ = Q₂ ν` (`ν` those of the reduced QP), do not
//! depend on the basis `Q` that the frame's factorisation picks; the next frame starts from
//! `ν₀ = Q₂ᵀ μ`.
//!
//! # Capacity
//! [`DualNewton`] has fixed sizes; the smallest of [`CAPACITIES`] (weighted variables, rows)
//! that holds the trial is used (its cost grows with both). A trial with fewer rows pads each
//! missing row with `1 · p = 0` on a padding variable of weight 1 (well conditioned, `p = 0`,
//! multiplier 0); unused variables are fixed at 0 with a zero column. A structure that does
//! not fit (a zero-weight variable with a bound, too many variables or rows) has no such
//! solver: [`DualSolver::new`] returns `None`.
//!
//! # Certification
//! A frame is returned only when [`DualNewton`] says `Solved` **and** the full equalities
//! hold to [`RESIDUAL_TOL`] in scaled units (1e-6 N unscaled) with every bound exact; anything
//! else (infeasible, not converged, a rank-deficient `A_z`) returns `None`, and the caller
//! hands the frame to clarabel, whose status then stands.

use genu_core::qp::{DiagonalProblem, DualNewton, Real, Settings, Status};
use nalgebra::{DMatrix, DVector};

/// The sizes (weighted variables with the row padding, rows) genu's solver comes in: the leg
/// of gait2392 with the default weights (56 weighted variables, 19 rows), and up to 36 rows
/// (every multiplier weighted) and 128 variables.
pub const CAPACITIES: [(usize, usize); 2] = [(64, 20), (128, 36)];

/// Largest `‖A x̃ − b‖∞` (scaled: 1e-9 of [`super::FORCE_SCALE_N`], i.e. 1e-6 N) of a result.
pub const RESIDUAL_TOL: f64 = 1e-9;

/// Relative size of the smallest pivot of `R` (to the largest) for `A_z` to count as having
/// full column rank.
const RANK_TOL: f64 = 1e-10;

/// One trial's solver (module docs).
pub struct DualSolver {
    /// Zero-weight (eliminated) variables.
    zero: Vec<usize>,
    /// Weighted variables, in the reduced problem's order.
    kept: Vec<usize>,
    /// Rows of the full equalities.
    rows: usize,
    /// The reduced QP and its solver, at the smallest capacity that holds it.
    reduced: Box<dyn Reduced + Send>,
    /// Full-form equality multipliers of the last solved frame.
    warm: Option<DVector<f64>>,
}

/// A certified solution of one frame.
#[derive(Debug, Clone)]
pub struct DualSolution {
    /// The scaled variables `x̃`.
    pub x: DVector<f64>,
    /// [`DualNewton`] iterations.
    pub iterations: u32,
}

/// The reduced QP at one capacity.
trait Reduced {
    /// Sets the reduced rows `Q₂ᵀ A_y y = Q₂ᵀ b` (rows `c0..` of `qa`, `qb`) and solves from the
    /// reduced multipliers `warm`; the weighted variables, the multipliers and the iterations,
    /// `None` unless solved with every bound exact.
    fn solve(
        &mut self,
        qa: &DMatrix<f64>,
        qb: &DVector<f64>,
        c0: usize,
        warm: Option<&[f64]>,
    ) -> Option<(DVector<f64>, Vec<f64>, u32)>;
}

struct Sized<const N: usize, const M: usize> {
    /// Weighted variables (the first of the problem's).
    kept: usize,
    /// Real rows (the first of the problem's; the others are padding).
    rows: usize,
    newton: DualNewton<f64, N, M>,
    problem: Box<DiagonalProblem<f64, N, M>>,
}

impl<const N: usize, const M: usize> Sized<N, M> {
    /// The reduced QP with the diagonal `h` and bounds of its variables and `rows` real rows;
    /// `None` if it does not fit.
    fn new(h: &[f64], lower: &[f64], upper: &[f64], rows: usize) -> Option<Self> {
        let kept = h.len();
        let padding = M.checked_sub(rows)?;
        if kept + padding > N {
            return None;
        }
        let mut diagonal = [1.0; N];
        diagonal[..kept].copy_from_slice(h);
        let mut problem = Box::new(DiagonalProblem::new(diagonal, [0.0; N]));
        let side = |v: f64| v.clamp(-f64::UNBOUNDED, f64::UNBOUNDED);
        for k in 0..kept {
            problem.set_bounds(k, side(lower[k]), side(upper[k]));
        }
        for p in 0..padding {
            problem.A[rows + p][kept + p] = 1.0;
        }
        for v in kept + padding..N {
            problem.set_bounds(v, 0.0, 0.0);
        }
        Some(Self {
            kept,
            rows,
            newton: DualNewton::new(Settings::default()).ok()?,
            problem,
        })
    }

    /// One step of primal iterative refinement on the real rows: the correction `δ` of least
    /// `Σ h_k δ_k²` over the free variables with `A δ = −r`. The dual iterate gives
    /// `y_k = −(Aᵀν)_k / h_k`, whose rounding is that of `Aᵀν` over `h_k`: about 1e-9 where a
    /// weight is 1e-7 of the largest (the tangential and axial multipliers of the forces
    /// objective). The correction is residual-sized, so its own rounding is not. Skipped when
    /// the free columns do not give a positive definite `A H⁻¹ Aᵀ`.
    fn refine(&self, y: &mut DVector<f64>) {
        let (p, m) = (&self.problem, self.rows);
        let free: Vec<usize> = (0..self.kept)
            .filter(|&k| p.x_lower[k] < y[k] && y[k] < p.x_upper[k])
            .collect();
        let r = DVector::from_fn(m, |row, _| {
            (0..self.kept).map(|k| p.A[row][k] * y[k]).sum::<f64>() - p.b[row]
        });
        let mut g = DMatrix::zeros(m, m);
        for &k in &free {
            let hinv = 1.0 / p.h[k];
            for i in 0..m {
                let aik = p.A[i][k] * hinv;
                if aik != 0.0 {
                    for j in 0..m {
                        g[(i, j)] += aik * p.A[j][k];
                    }
                }
            }
        }
        let Some(chol) = g.cholesky() else {
            return;
        };
        let nu = chol.solve(&r);
        for &k in &free {
            let step = -(0..m).map(|i| p.A[i][k] * nu[i]).sum::<f64>() / p.h[k];
            y[k] = (y[k] + step).clamp(p.x_lower[k], p.x_upper[k]);
        }
    }
}

impl<const N: usize, const M: usize> Reduced for Sized<N, M> {
    fn solve(
        &mut self,
        qa: &DMatrix<f64>,
        qb: &DVector<f64>,
        c0: usize,
        warm: Option<&[f64]>,
    ) -> Option<(DVector<f64>, Vec<f64>, u32)> {
        for row in 0..self.rows {
            let dst = &mut self.problem.A[row];
            for k in 0..self.kept {
                dst[k] = qa[(c0 + row, k)];
            }
            self.problem.b[row] = qb[c0 + row];
        }
        let warm = warm.map(|nu| {
            let mut y = [0.0; M];
            y[..self.rows].copy_from_slice(&nu[..self.rows]);
            y
        });
        let sol = self.newton.solve(&self.problem, warm.as_ref());
        if sol.status != Status::Solved {
            return None;
        }
        let mut y = DVector::from_fn(self.kept, |k, _| sol.x[k]);
        self.refine(&mut y);
        let p = &self.problem;
        let bounds_hold = (0..self.kept).all(|k| {
            let (v, l, u) = (y[k], p.x_lower[k], p.x_upper[k]);
            v.is_finite() && (l <= -f64::UNBOUNDED || v >= l) && (u >= f64::UNBOUNDED || v <= u)
        });
        bounds_hold.then(|| (y, sol.y[..self.rows].to_vec(), sol.iterations))
    }
}

impl std::fmt::Debug for DualSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DualSolver")
            .field("weighted", &self.kept.len())
            .field("eliminated", &self.zero.len())
            .field("rows", &self.rows)
            .field("warm", &self.warm.is_some())
            .finish()
    }
}

impl DualSolver {
    /// A solver of `min ½ x̃ᵀ diag(w) x̃` s.t. `A x̃ = b` (`rows` rows), `lower ≤ x̃ ≤ upper`
    /// (`±∞` for an absent side); `None` when the structure does not fit (module docs).
    pub fn new(w: &[f64], lower: &[f64], upper: &[f64], rows: usize) -> Option<Self> {
        let zero: Vec<usize> = (0..w.len()).filter(|&j| w[j] == 0.0).collect();
        if zero
            .iter()
            .any(|&j| lower[j] > f64::NEG_INFINITY || upper[j] < f64::INFINITY)
        {
            return None;
        }
        let kept: Vec<usize> = (0..w.len()).filter(|&j| w[j] > 0.0).collect();
        if kept.len() + zero.len() != w.len() {
            return None;
        }
        let reduced_rows = rows.checked_sub(zero.len())?;
        let pick = |v: &[f64]| kept.iter().map(|&j| v[j]).collect::<Vec<f64>>();
        let (h, l, u) = (pick(w), pick(lower), pick(upper));
        let reduced: Box<dyn Reduced + Send> =
            if let Some(s) = Sized::<64, 20>::new(&h, &l, &u, reduced_rows) {
                Box::new(s)
            } else {
                Box::new(Sized::<128, 36>::new(&h, &l, &u, reduced_rows)?)
            };
        Some(Self {
            zero,
            kept,
            rows,
            reduced,
            warm: None,
        })
    }

    /// Solves the frame with equalities `A x̃ = b` (scaled); `None` when it cannot certify a
    /// solution (module docs).
    pub fn solve(&mut self, a: &DMatrix<f64>, b: &DVector<f64>) -> Option<DualSolution> {
        let n = self.rows;
        let c0 = self.zero.len();
        if a.nrows() != n || b.len() != n || a.ncols() != self.kept.len() + c0 {
            return None;
        }
        // Qᵀ (n × n) and R of A_z.
        let (qt, r) = if c0 > 0 {
            let qr = a.select_columns(&self.zero).qr();
            let r = qr.r();
            let top = r.diagonal().amax();
            if top.is_nan() || top <= 0.0 || r.diagonal().iter().any(|d| d.abs() <= RANK_TOL * top)
            {
                return None;
            }
            let mut qt = DMatrix::identity(n, n);
            qr.q_tr_mul(&mut qt);
            (qt, r)
        } else {
            (DMatrix::identity(n, n), DMatrix::zeros(0, 0))
        };
        let qa = &qt * a.select_columns(&self.kept);
        let qb = &qt * b;
        let warm = self.warm.as_ref().map(|mu| {
            (&qt * mu)
                .rows(c0, n - c0)
                .iter()
                .copied()
                .collect::<Vec<f64>>()
        });
        let (y, nu, iterations) = self.reduced.solve(&qa, &qb, c0, warm.as_deref())?;
        // z = R⁻¹ Q₁ᵀ (b − A_y y).
        let z = if c0 > 0 {
            let rhs = qb.rows(0, c0) - qa.rows(0, c0) * &y;
            r.solve_upper_triangular(&rhs)?
        } else {
            DVector::zeros(0)
        };
        let mut x = DVector::zeros(a.ncols());
        for (k, &j) in self.kept.iter().enumerate() {
            x[j] = y[k];
        }
        for (k, &j) in self.zero.iter().enumerate() {
            x[j] = z[k];
        }
        let residual = (a * &x - b).amax();
        if residual.is_nan() || residual > RESIDUAL_TOL {
            return None;
        }
        let mut full = DVector::zeros(n);
        full.rows_mut(c0, n - c0).copy_from_slice(&nu);
        self.warm = Some(qt.transpose() * full);
        Some(DualSolution { x, iterations })
    }
}
