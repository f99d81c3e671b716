//! [`DualNewton`]: a semi-smooth Newton method on the equality multipliers of a
//! [`DiagonalProblem`], with the simple bounds projected in closed form and an exact line
//! search on the dual.
//!
//! # The dual
//! With `c(y) = f + Aᵀy`, the Lagrangian `½ xᵀ diag(h) x + fᵀx + yᵀ(Ax − b)` is minimised
//! over the box by each variable on its own:
//! ```text
//! x_i(y) = clamp(v_i(y), x_lower,i, x_upper,i),   v_i(y) = −c_i(y) / h_i
//! ```
//! so the dual function `g(y) = Σ_i min_{x_i in box} (½ h_i x_i² + c_i x_i) − bᵀy` is concave,
//! continuously differentiable and piecewise quadratic in the M multipliers, with gradient
//! `∇g(y) = r(y) = A x(y) − b` (the equality residual) and, on each piece, Hessian `−G(y)`,
//! `G = Σ_{i free} a_i a_iᵀ / h_i` (a_i column i of A, *free* when `v_i` is strictly inside its
//! bounds). The QP's solution is `x(y*)` at the maximiser `y*`: there `r = 0`, and the bound
//! multipliers `z_i = −(h_i x_i + c_i)` have the right signs by construction. The dual has no
//! constraints, so any `y` is a valid start.
//!
//! # Iteration
//! From `y` (zero cold; the previous sample's `y` warm), until `r` is within the rounding of
//! computing it (8 ε of its terms; `Solved`):
//! 1. **Direction.** `P G Pᵀ = L D Lᵀ` with diagonal pivoting. If every pivot is above the
//!    rounding of G (64 ε of its largest diagonal entry), the Newton step `Δ = G⁻¹ r`. Otherwise
//!    G's rank and null space are decided on the free scaled columns `a_i/√h_i` themselves
//!    (modified Gram–Schmidt with pivoting, a column counting when its remainder exceeds 64 ε of
//!    its own norm squared: the conditioning of the columns, not of G, which squares it): if
//!    `r` has a component beyond `primal_tol` in the null space, the dual is linear there and
//!    the step is that component (*ascent*: a clamped variable must enter, and no free one
//!    moves); else the Newton step within the span, `Q (QᵀGQ)⁻¹ Qᵀ r`.
//! 2. **Exact line search.** `φ(t) = g(y + tΔ)` is concave and piecewise quadratic; `φ'` is
//!    piecewise linear with a breakpoint where some `v_i` crosses a bound. Walk the pieces from
//!    `t = 0` to the root of `φ'` (at most 2N + 1 pieces). A Newton step that meets no
//!    breakpoint before `t = 1` lands on the maximiser of its piece, `y*`: it is taken exactly
//!    (*exact step*). If `φ'` stays above `primal_tol · ‖Δ‖₁` beyond the last breakpoint, every
//!    `x` in the box has `‖Ax − b‖∞` above `primal_tol`: `Infeasible` (so is a step that would
//!    take a multiplier beyond 1/ε, where `f + Aᵀy` keeps no digit of `f`).
//! 3. **Acceptance.** An exact step ends the solve when its residual shows the linear algebra
//!    was accurate (cut to √ε of the one before) or can give no more (not even halved);
//!    between the two, one more step from the new point refines it. Any other step is taken
//!    unless the dual falls by more than its rounding, which only rounding can cause; then the
//!    solve ends where it is. Wherever a solve ends short of the rounding floor, its rows must
//!    hold to `√primal_tol` relative (`1 + |b| + Σ|a_k x_k|`), else `NumericalError`.
//!
//! A step is one *iteration* (`Solution::iterations`, capped by `Settings::max_iterations`).
//! On the reduced knee model a warm start takes one exact step, plus one for each time the
//! free set changes on the way (a muscle reaching or leaving zero): a Newton step changes as
//! many bounds as it meets at once, where an active-set method changes one per iteration.
//! JW's og3, og1 and squat streams need at most 3, 3 and 4.
//!
//! # Budget and resumption
//! Each step depends on `y` alone, so the iterate of a solve stopped by its cap
//! (`MaxIterations`, returned in `Solution::y`) is a warm start that continues exactly where it
//! stopped: identical input resumed from it follows the same iterates, and a solve spread over
//! several calls ends bit for bit where one uncapped call would. This is the device's per-tick
//! budget (`genu_core::estimator`).
//!
//! # Accuracy
//! `x` satisfies its bounds exactly and `z` has the right signs; only `Ax = b` is approximate.
//! Where a variable's `h_i` is small (the knee's contact weight, 1e-3) `x_i = −c_i/h_i` carries
//! the rounding of `c_i`'s terms over `h_i`; the active-set solver's `x = R⁻¹u + x0` carries
//! the same. On JW's og3 stream the f32 contact forces are within 0.5 mN of the f64 solve
//! (the active-set solver's: 2.2 mN).
//!
//! # Invariants
//! - Identical inputs give bit-identical outputs; the solver has no state besides its settings.
//! - No allocation, no reachable panic; divisions only in `1/h_i`, the pivots, the breakpoints
//!   and roots of the line search.
//! - `dual_tol` and `pivot_tol` are not used: the bound multipliers cannot have the wrong
//!   sign, and the rank tests are at the rounding level of this precision.

// Loops over variables and rows index several arrays at once and read like the maths; every
// bound is N or M, so each index is provably in range and the optimiser drops the checks (no
// panic path in the thumbv7em build).
#![allow(clippy::needless_range_loop)]

use super::real::all_finite;
use super::{DiagonalProblem, Real, Settings, SettingsError, Side, Solution, Start, Status};

/// Semi-smooth Newton solver for a [`DiagonalProblem`] (module docs): settings only, no
/// workspace, so a solve reads nothing but its arguments.
#[derive(Debug, Clone)]
pub struct DualNewton<T, const N: usize, const M: usize> {
    settings: Settings<T>,
}

/// `x(y)` and what the iteration needs of it.
#[derive(Debug, Clone, Copy)]
struct Point<T, const N: usize, const M: usize> {
    /// Unconstrained minimisers `v_i = −(f + Aᵀy)_i / h_i`.
    v: [T; N],
    /// `v` clamped to the bounds.
    x: [T; N],
    /// `v_i` strictly inside its bounds.
    free: [bool; N],
    /// `A x − b`.
    r: [T; M],
    /// `|b| + Σ_i |A_ki x_i|` per row: the magnitudes that round into `r`.
    mag: [T; M],
    /// Per row, the rounding of computing `r` from `x`: 8 ε of `mag`.
    floor: [T; M],
    /// The dual function `g(y) = Σ_i h_i x_i (½ x_i − v_i) − bᵀy`.
    dual: T,
    /// The sum of the magnitudes of `dual`'s terms (its rounding is a few ε of this).
    dual_mag: T,
}

impl<T: Real, const N: usize, const M: usize> Point<T, N, M> {
    /// Whether every residual is within its rounding floor: `y` is optimal as far as this
    /// precision can tell.
    fn converged(&self) -> bool {
        self.r.iter().zip(&self.floor).all(|(&r, &f)| r.abs() <= f)
    }

    /// Whether the dual here is not below `other`'s by more than the rounding of the two
    /// (8 ε of their terms): a step the line search made rise in exact arithmetic.
    fn no_worse_than(&self, other: &Self) -> bool {
        let eight = T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE;
        let noise = eight * T::EPSILON * (self.dual_mag + other.dual_mag);
        self.dual >= other.dual - noise
    }
}

/// Which step [`DualNewton::direction`] took (module docs, step 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Direction {
    /// `G⁺ r`: lands on the maximiser of the dual's piece.
    Newton,
    /// The residual's component in G's null space, where the dual is linear: a clamped
    /// variable must enter.
    Ascent,
}

/// What the line search found.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Step<T> {
    /// The Newton step meets no breakpoint before `t = 1`: `y + Δ` is the maximiser.
    Exact,
    /// The maximiser along the direction is at `t`.
    To(T),
    /// `φ'` stays positive beyond the last breakpoint: the problem is infeasible.
    Unbounded,
    /// `φ'(0) ≤ 0`: no ascent left (the residual is at rounding level).
    Stalled,
}

/// How one attempt (warm or cold) ended.
struct Outcome<T, const N: usize, const M: usize> {
    status: Status,
    iterations: u32,
    y: [T; M],
    point: Point<T, N, M>,
}

impl<T: Real, const N: usize, const M: usize> DualNewton<T, N, M> {
    /// A solver with validated settings.
    pub fn new(settings: Settings<T>) -> Result<Self, SettingsError> {
        settings.validate()?;
        Ok(Self::with_valid_settings(settings))
    }

    /// [`new`](Self::new) for settings already validated.
    pub(crate) fn with_valid_settings(settings: Settings<T>) -> Self {
        Self { settings }
    }

    /// Replaces the settings (validated first; on error the old ones stay).
    pub fn set_settings(&mut self, settings: Settings<T>) -> Result<(), SettingsError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// The settings in use.
    pub fn settings(&self) -> &Settings<T> {
        &self.settings
    }

    /// Solves `problem` from the multipliers `warm` (the previous solve's `Solution::y`, also
    /// when it stopped at its cap) or from zero, with a cold restart if a warm attempt hits
    /// `warm_max_iterations` or a numerical error while budget is left.
    ///
    /// Never panics. Checks, in order: non-finite data (`NonFiniteInput`), a bound pair with
    /// lower > upper (`Infeasible`), a diagonal entry that is not positive
    /// (`NotPositiveDefinite`), then iterates. A non-finite `warm` is ignored (cold start).
    pub fn solve(
        &self,
        problem: &DiagonalProblem<T, N, M>,
        warm: Option<&[T; M]>,
    ) -> Solution<T, N, M> {
        let p = problem;
        if !p.is_finite() {
            return Solution::empty(Status::NonFiniteInput);
        }
        if p.x_lower.iter().zip(&p.x_upper).any(|(l, u)| l > u) {
            return Solution::empty(Status::Infeasible);
        }
        let mut hinv = [T::ZERO; N];
        for (inv, &h) in hinv.iter_mut().zip(&p.h) {
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take the rejecting branch
            if !(h > T::ZERO) {
                return Solution::empty(Status::NotPositiveDefinite);
            }
            *inv = T::ONE / h;
        }
        if !all_finite(&hinv) {
            return Solution::empty(Status::NumericalError);
        }
        let total = self.settings.max_iterations;
        let (outcome, start) = match warm.filter(|y| all_finite(y)) {
            Some(y0) => {
                let cap = self.settings.warm_max_iterations.min(total);
                let warm = self.attempt(p, &hinv, *y0, cap);
                let left = total.saturating_sub(warm.iterations);
                match warm.status {
                    Status::Solved | Status::Infeasible => (warm, Start::Warm),
                    // No budget left for a cold attempt: the warm one's end stands (a capped
                    // iterate is where the next call resumes).
                    _ if left == 0 => (warm, Start::Warm),
                    _ => {
                        let mut cold = self.attempt(p, &hinv, [T::ZERO; M], left);
                        cold.iterations = cold.iterations.saturating_add(warm.iterations);
                        (cold, Start::ColdAfterWarm)
                    }
                }
            }
            None => (self.attempt(p, &hinv, [T::ZERO; M], total), Start::Cold),
        };
        solution(p, &outcome, start)
    }

    /// One attempt from `y` with at most `cap` steps.
    ///
    /// A step is taken only if the dual does not fall by more than rounding: one after which it
    /// does, which only rounding can cause (a problem this precision cannot resolve), ends the
    /// attempt at the current point, judged by [`checked`](Self::checked). Each step depends
    /// on `y` alone, so an attempt resumed from a capped one's `y` continues exactly as the
    /// uncapped attempt would.
    fn attempt(
        &self,
        p: &DiagonalProblem<T, N, M>,
        hinv: &[T; N],
        mut y: [T; M],
        cap: u32,
    ) -> Outcome<T, N, M> {
        let mut iterations = 0;
        let mut exact = false;
        let mut point = evaluate(p, hinv, &y);
        loop {
            let status = if !(all_finite(&point.x) && all_finite(&point.r)) {
                Some(Status::NumericalError)
            } else if exact || point.converged() {
                Some(self.checked(&point))
            } else if iterations >= cap {
                Some(Status::MaxIterations)
            } else {
                None
            };
            if let Some(status) = status {
                return Outcome {
                    status,
                    iterations,
                    y,
                    point,
                };
            }
            let (dir, kind) = self.direction(p, hinv, &point);
            iterations += 1;
            let step = line_search(p, hinv, &point, &dir, kind, self.settings.primal_tol);
            let t = match step {
                Step::Exact => Ok(T::ONE),
                Step::To(t) => Ok(t),
                Step::Unbounded => Err(Status::Infeasible),
                Step::Stalled => Err(self.checked(&point)),
            };
            let mut next = y;
            if let Ok(t) = t {
                for (yk, &dk) in next.iter_mut().zip(&dir) {
                    *yk += t * dk;
                }
            }
            // Multipliers beyond 1/ε of a unit-scaled problem carry no digit of the problem
            // (f + Aᵀy loses f entirely): the dual grows without bound as far as this precision
            // can tell, the problem is infeasible (or too close to it to solve).
            let far = T::ONE / T::EPSILON;
            let t = t.and_then(|t| {
                #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN is beyond too
                let beyond = next.iter().any(|v| !(v.abs() < far));
                if beyond {
                    Err(Status::Infeasible)
                } else {
                    Ok(t)
                }
            });
            let candidate = evaluate(p, hinv, &next);
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN is no increase
            let status = match t {
                Err(status) => Some(status),
                Ok(_) if step != Step::Exact && !candidate.no_worse_than(&point) => {
                    Some(self.checked(&point))
                }
                Ok(_) => None,
            };
            if let Some(status) = status {
                return Outcome {
                    status,
                    iterations,
                    y,
                    point,
                };
            }
            // An exact step ends the solve when its residual shows the linear algebra was
            // accurate (reduced to √ε of the residual before it) or that nothing more can be
            // gained (not even halved: the rounding floor). In between, G's conditioning cost
            // digits, and another step from the new point refines it.
            exact = step == Step::Exact && {
                let before = point.r.iter().fold(T::ZERO, |m, v| max(m, v.abs()));
                let after = candidate.r.iter().fold(T::ZERO, |m, v| max(m, v.abs()));
                let half = T::ONE / (T::ONE + T::ONE);
                after <= T::EPSILON.sqrt() * before || after >= half * before
            };
            y = next;
            point = candidate;
        }
    }

    /// `Solved` if every row holds to `√primal_tol` relative to the magnitudes involved
    /// (`1 + |b| + Σ|a_k x_k|`, as the active-set solver checks its held rows), else
    /// `NumericalError`.
    fn checked(&self, point: &Point<T, N, M>) -> Status {
        let tol = self.settings.primal_tol.sqrt();
        let holds = point
            .r
            .iter()
            .zip(&point.mag)
            .all(|(&r, &mag)| r.abs() <= tol * (T::ONE + mag));
        if holds {
            Status::Solved
        } else {
            Status::NumericalError
        }
    }

    /// The step direction at `point` and its kind (module docs, step 3).
    fn direction(
        &self,
        p: &DiagonalProblem<T, N, M>,
        hinv: &[T; N],
        point: &Point<T, N, M>,
    ) -> ([T; M], Direction) {
        // G = Σ_free a_i a_iᵀ / h_i.
        let mut g = [[T::ZERO; M]; M];
        for i in 0..N {
            if !point.free[i] {
                continue;
            }
            for j in 0..M {
                let aj = p.A[j][i] * hinv[i];
                for k in j..M {
                    g[j][k] += aj * p.A[k][i];
                }
            }
        }
        for j in 0..M {
            for k in 0..j {
                g[j][k] = g[k][j];
            }
        }
        let factor = Factor::new(&g, rounding());
        if factor.rank == M {
            return (factor.solve(&point.r), Direction::Newton);
        }
        // G looks singular at its rounding level. Its rank and null space are decided on the
        // free columns themselves (the square root of G's condition), and the Newton step is
        // taken in their span.
        let span = Span::new(p, hinv, point);
        let mut r_null = point.r;
        span.remove_from(&mut r_null);
        let scale = point.r.iter().fold(T::ZERO, |m, v| max(m, v.abs()));
        let floor = max(self.settings.primal_tol, rounding::<T>() * scale);
        if r_null.iter().any(|v| v.abs() > floor) {
            return (r_null, Direction::Ascent);
        }
        (span.newton(p, hinv, point), Direction::Newton)
    }
}

/// 64 ε: the relative size of a quantity that is rounding, not data (a pivot of G against its
/// largest diagonal entry, a column's remainder against the largest column, both squared).
fn rounding<T: Real>() -> T {
    let four = T::ONE + T::ONE + T::ONE + T::ONE;
    four * four * four * T::EPSILON
}

/// `P G Pᵀ = L D Lᵀ` of a symmetric positive semi-definite M × M matrix with diagonal pivoting
/// (the largest remaining pivot first), stopped once the largest remaining pivot is at most
/// `drop` times G's largest diagonal entry: `rank` pivots kept, the rest of G treated as zero.
#[derive(Debug, Clone, Copy)]
struct Factor<T, const M: usize> {
    l: [[T; M]; M],
    dinv: [T; M],
    perm: [usize; M],
    rank: usize,
}

impl<T: Real, const M: usize> Factor<T, M> {
    fn new(g: &[[T; M]; M], drop: T) -> Self {
        let mut sym = *g;
        let largest = (0..M).fold(T::ZERO, |m, j| max(m, g[j][j]));
        let mut f = Self {
            l: [[T::ZERO; M]; M],
            dinv: [T::ZERO; M],
            perm: core::array::from_fn(|j| j),
            rank: 0,
        };
        for j in 0..M {
            let mut pick = j;
            for k in j + 1..M {
                if sym[k][k] > sym[pick][pick] {
                    pick = k;
                }
            }
            let pivot = sym[pick][pick];
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN is no pivot
            if !(pivot > T::ZERO && pivot > drop * largest) {
                break;
            }
            sym.swap(j, pick);
            for row in sym.iter_mut() {
                row.swap(j, pick);
            }
            f.l.swap(j, pick);
            f.perm.swap(j, pick);
            let inv = T::ONE / pivot;
            f.dinv[j] = inv;
            f.rank = j + 1;
            for i in j + 1..M {
                let lij = sym[i][j] * inv;
                f.l[i][j] = lij;
                for k in j + 1..=i {
                    sym[i][k] -= lij * sym[k][j];
                    sym[k][i] = sym[i][k];
                }
            }
        }
        f
    }

    /// `Pᵀ L⁻ᵀ D⁺ L⁻¹ P r` (the dropped pivots' components zero).
    fn solve(&self, r: &[T; M]) -> [T; M] {
        let mut w: [T; M] = core::array::from_fn(|j| r[self.perm[j]]);
        for i in 0..M {
            for k in 0..i {
                w[i] -= self.l[i][k] * w[k];
            }
        }
        for j in 0..M {
            w[j] = if j < self.rank {
                w[j] * self.dinv[j]
            } else {
                T::ZERO
            };
        }
        for i in (0..M).rev() {
            for k in i + 1..M {
                w[i] -= self.l[k][i] * w[k];
            }
        }
        let mut out = [T::ZERO; M];
        for j in 0..M {
            out[self.perm[j]] = w[j];
        }
        out
    }
}

/// An orthonormal basis of the span of the free scaled columns `a_i / √h_i`, by modified
/// Gram–Schmidt with column pivoting: the column with the largest remainder joins the basis,
/// among those whose squared remainder is more than rounding (64 ε) of their own squared norm
/// (a column many times shorter than another is still a direction of its own).
#[derive(Debug, Clone, Copy)]
struct Span<T, const M: usize> {
    basis: [[T; M]; M],
    rank: usize,
}

impl<T: Real, const M: usize> Span<T, M> {
    fn new<const N: usize>(
        p: &DiagonalProblem<T, N, M>,
        hinv: &[T; N],
        point: &Point<T, N, M>,
    ) -> Self {
        let mut span = Self {
            basis: [[T::ZERO; M]; M],
            rank: 0,
        };
        for _ in 0..M {
            let mut best = T::ZERO;
            let mut pick = [T::ZERO; M];
            for i in (0..N).filter(|&i| point.free[i]) {
                let mut c = scaled_column(p, hinv, i);
                let own = dot_m(&c, &c);
                span.remove_from(&mut c);
                let n2 = dot_m(&c, &c);
                if n2 > rounding::<T>() * own && n2 > best {
                    best = n2;
                    pick = c;
                }
            }
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN adds nothing
            if !(best > T::ZERO) {
                break;
            }
            let inv = T::ONE / best.sqrt();
            span.basis[span.rank] = pick.map(|v| v * inv);
            span.rank += 1;
        }
        span
    }

    /// `v` minus its projection on the span, twice (orthogonal to rounding).
    fn remove_from(&self, v: &mut [T; M]) {
        for _ in 0..2 {
            for q in self.basis.iter().take(self.rank) {
                let d = dot_m(q, v);
                for (vk, &qk) in v.iter_mut().zip(q) {
                    *vk -= d * qk;
                }
            }
        }
    }

    /// The Newton step within the span: `Q Ĝ⁻¹ Qᵀ r` with `Ĝ = Qᵀ G Q` (k × k, padded).
    fn newton<const N: usize>(
        &self,
        p: &DiagonalProblem<T, N, M>,
        hinv: &[T; N],
        point: &Point<T, N, M>,
    ) -> [T; M] {
        let k = self.rank;
        let mut gh = [[T::ZERO; M]; M];
        for i in (0..N).filter(|&i| point.free[i]) {
            let c = scaled_column(p, hinv, i);
            let proj: [T; M] = core::array::from_fn(|j| {
                if j < k {
                    dot_m(&self.basis[j], &c)
                } else {
                    T::ZERO
                }
            });
            for j in 0..k {
                for m in 0..k {
                    gh[j][m] += proj[j] * proj[m];
                }
            }
        }
        let rhs: [T; M] = core::array::from_fn(|j| {
            if j < k {
                dot_m(&self.basis[j], &point.r)
            } else {
                T::ZERO
            }
        });
        let u = Factor::new(&gh, T::ZERO).solve(&rhs);
        let mut dir = [T::ZERO; M];
        for j in 0..k {
            for m in 0..M {
                dir[m] += u[j] * self.basis[j][m];
            }
        }
        dir
    }
}

/// Column `i` of A scaled by `1/√h_i`.
fn scaled_column<T: Real, const N: usize, const M: usize>(
    p: &DiagonalProblem<T, N, M>,
    hinv: &[T; N],
    i: usize,
) -> [T; M] {
    let scale = hinv[i].sqrt();
    core::array::from_fn(|k| p.A[k][i] * scale)
}

fn dot_m<T: Real, const M: usize>(a: &[T; M], b: &[T; M]) -> T {
    let mut s = T::ZERO;
    for (&x, &y) in a.iter().zip(b) {
        s += x * y;
    }
    s
}

/// `x(y)`, its free set, residual, rounding floor and dual value.
fn evaluate<T: Real, const N: usize, const M: usize>(
    p: &DiagonalProblem<T, N, M>,
    hinv: &[T; N],
    y: &[T; M],
) -> Point<T, N, M> {
    let mut point = Point {
        v: [T::ZERO; N],
        x: [T::ZERO; N],
        free: [false; N],
        r: [T::ZERO; M],
        mag: [T::ZERO; M],
        floor: [T::ZERO; M],
        dual: T::ZERO,
        dual_mag: T::ZERO,
    };
    let half = T::ONE / (T::ONE + T::ONE);
    let eight = T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE;
    let ulp = eight * T::EPSILON;
    for i in 0..N {
        let mut c = p.f[i];
        for (row, &yk) in p.A.iter().zip(y) {
            c += row[i] * yk;
        }
        let v = -(c * hinv[i]);
        let (lo, hi) = (p.x_lower[i], p.x_upper[i]);
        point.v[i] = v;
        point.x[i] = if v <= lo {
            lo
        } else if v >= hi {
            hi
        } else {
            v
        };
        point.free[i] = lo < v && v < hi;
        let term = p.h[i] * point.x[i] * (half * point.x[i] - v);
        point.dual += term;
        point.dual_mag += term.abs();
    }
    for (&b, &yk) in p.b.iter().zip(y) {
        point.dual -= b * yk;
        point.dual_mag += (b * yk).abs();
    }
    for k in 0..M {
        let (mut s, mut m) = (T::ZERO, p.b[k].abs());
        for i in 0..N {
            let a = p.A[k][i];
            s += a * point.x[i];
            m += (a * point.x[i]).abs();
        }
        point.r[k] = s - p.b[k];
        point.mag[k] = m;
        point.floor[k] = ulp * m;
    }
    point
}

/// The exact line search along `dir` from `point` (module docs, step 4).
fn line_search<T: Real, const N: usize, const M: usize>(
    p: &DiagonalProblem<T, N, M>,
    hinv: &[T; N],
    point: &Point<T, N, M>,
    dir: &[T; M],
    kind: Direction,
    tol: T,
) -> Step<T> {
    let never = T::UNBOUNDED;
    let mut slope0 = T::ZERO;
    for (&d, &r) in dir.iter().zip(&point.r) {
        slope0 += d * r;
    }
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN stalls too
    if !(slope0 > T::ZERO) {
        return Step::Stalled;
    }
    // Per variable: s_i = a_i·Δ, and the interval [t_in, t_out) of t on which v_i(y + tΔ),
    // moving at −s_i/h_i, is inside its bounds (t_in = never: its state never changes), and the
    // bound it leaves through.
    let mut s = [T::ZERO; N];
    let mut t_in = [never; N];
    let mut t_out = [never; N];
    let mut exit = [T::ZERO; N];
    let mut first = never;
    // A column orthogonal to Δ up to the rounding of its dot product is orthogonal: its
    // variable does not move (else an unbounded variable "free forever" along a certificate of
    // infeasibility would give φ' a rounding-level slope, and the root a step of 1e28). An
    // ascent direction lies in G's null space (its pivot was at rounding level), orthogonal to
    // every free column: the free variables do not move along it.
    let four = T::ONE + T::ONE + T::ONE + T::ONE;
    let noise = four * four * T::EPSILON;
    for i in 0..N {
        let (mut si, mut mag) = (T::ZERO, T::ZERO);
        for (row, &d) in p.A.iter().zip(dir) {
            si += row[i] * d;
            mag += (row[i] * d).abs();
        }
        if si.abs() <= noise * mag || (kind == Direction::Ascent && point.free[i]) {
            si = T::ZERO;
        }
        s[i] = si;
        let rate = -(si * hinv[i]);
        let (lo, hi, v) = (p.x_lower[i], p.x_upper[i], point.v[i]);
        if rate > T::ZERO && v < hi {
            t_in[i] = if v <= lo { (lo - v) / rate } else { T::ZERO };
            if hi < T::UNBOUNDED {
                t_out[i] = (hi - v) / rate;
            }
            exit[i] = hi;
        } else if rate < T::ZERO && v > lo {
            t_in[i] = if v >= hi { (hi - v) / rate } else { T::ZERO };
            if lo > -T::UNBOUNDED {
                t_out[i] = (lo - v) / rate;
            }
            exit[i] = lo;
        }
        let event = if point.free[i] { t_out[i] } else { t_in[i] };
        if event < first {
            first = event;
        }
    }
    if kind == Direction::Newton && first > T::ONE {
        return Step::Exact;
    }
    // φ'(τ) = α − β τ on the piece [t, next); each round moves to the next breakpoint.
    let mut t = T::ZERO;
    for _ in 0..2 * N + 2 {
        let mut alpha = slope0;
        let mut beta = T::ZERO;
        let mut next = never;
        for i in 0..N {
            if t_in[i] >= never {
                continue;
            }
            if t < t_in[i] {
                next = min(next, t_in[i]);
            } else if t < t_out[i] {
                alpha += s[i] * (point.v[i] - point.x[i]);
                beta += s[i] * s[i] * hinv[i];
                next = min(next, t_out[i]);
            } else {
                alpha += s[i] * (exit[i] - point.x[i]);
            }
        }
        // φ'(τ) = α − β τ on this piece: its root, if it comes before the next breakpoint.
        if beta > T::ZERO {
            let root = alpha / beta;
            if root <= next {
                return Step::To(max(root, t));
            }
        } else if alpha <= T::ZERO || !alpha.is_finite() {
            return Step::To(t);
        }
        if next >= never {
            // Beyond the last breakpoint φ' stays at α: every x in the box has
            // Δᵀ(Ax − b) ≥ α, so ‖Ax − b‖∞ ≥ α / ‖Δ‖₁. Infeasible if that exceeds the
            // tolerance; otherwise the rise is rounding, and the maximiser is here.
            let norm: T = dir.iter().fold(T::ZERO, |s, d| s + d.abs());
            return if alpha > tol * norm {
                Step::Unbounded
            } else {
                Step::To(t)
            };
        }
        t = next;
    }
    Step::To(t)
}

/// Packs an attempt's end into a [`Solution`]: `z_i = h_i (v_i − x_i)` (`= −(h_i x_i + c_i)`)
/// at a held bound, zero for a free variable; the sides of the held bounds; rows `Fixed`.
fn solution<T: Real, const N: usize, const M: usize>(
    p: &DiagonalProblem<T, N, M>,
    outcome: &Outcome<T, N, M>,
    start: Start,
) -> Solution<T, N, M> {
    let point = &outcome.point;
    let mut out = Solution::empty(outcome.status);
    out.x = point.x;
    out.y = outcome.y;
    out.iterations = outcome.iterations;
    out.start = start;
    out.active.rows = [Side::Fixed; M];
    for i in 0..N {
        let (lo, hi) = (p.x_lower[i], p.x_upper[i]);
        #[allow(clippy::float_cmp)] // equal sides: the definition of a fixed variable
        let side = if lo == hi {
            Side::Fixed
        } else if point.free[i] {
            Side::Inactive
        } else if point.v[i] <= lo {
            Side::Lower
        } else {
            Side::Upper
        };
        out.active.bounds[i] = side;
        if side != Side::Inactive {
            out.z[i] = p.h[i] * (point.v[i] - point.x[i]);
        }
    }
    out
}

fn max<T: Real>(a: T, b: T) -> T {
    if a > b { a } else { b }
}

fn min<T: Real>(a: T, b: T) -> T {
    if a < b { a } else { b }
}

/// Bytes of the knee-sized f32 solver: its settings.
const _: () = assert!(core::mem::size_of::<DualNewton<f32, 12, 3>>() <= 32);
