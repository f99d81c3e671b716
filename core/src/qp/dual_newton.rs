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
//! From `y` (warm: the previous sample's `y`; cold: the multipliers of the QP with its bounds
//! dropped, when their 3×3 system is well conditioned, else zero), until `r` is within the rounding of
//! computing it (8 ε of its terms; `Solved`):
//! 1. **Direction.** `P G Pᵀ = L D Lᵀ` with diagonal pivoting. If every pivot is above the
//!    rounding of G (64 ε of its largest diagonal entry), the Newton step `Δ = G⁻¹ r`. Otherwise
//!    G's rank and null space are decided on the free scaled columns `a_i/√h_i` themselves
//!    (modified Gram–Schmidt with pivoting, a column counting when its remainder exceeds 64 ε of
//!    its own norm squared: the conditioning of the columns, not of G, which squares it): if
//!    `r` has a component beyond `primal_tol` in the null space, the dual is linear there and
//!    the step is that component (*ascent*: a clamped variable must enter, and no free one
//!    moves); else the Newton step within the span, `Q (QᵀGQ)⁻¹ Qᵀ r`.
//! 2. **Full step first.** A Newton step is evaluated at `y + Δ` first (one pass over the
//!    variables). If no variable changed state there, it landed on the maximiser of its piece
//!    (*exact step*). Otherwise it is taken (*full step*: semi-smooth Newton, which changes
//!    every bound the step crosses at once) when it raised the dual: `φ'(1) = Δᵀ r(y + Δ)`
//!    is positive beyond its rounding (φ is concave, so `φ(1) ≥ φ(0) + φ'(1)`), or the dual
//!    rose by more than its rounding (8 ε of its terms), or it did not fall by more than that
//!    and the residual at least halved. A full step that lowered the dual (it overshot a
//!    breakpoint where the curvature grows; the line search then walks only the breakpoints of
//!    the variables whose state differs at its two ends) and any ascent direction go to the
//!    line search.
//!    A full step taken on a rise of the dual lands on the maximiser of the quadratic of the
//!    piece it left, so such steps never return to a piece; the iteration cap bounds the rest.
//! 3. **Exact line search.** `φ(t) = g(y + tΔ)` is concave and piecewise quadratic; `φ'` is
//!    piecewise linear with a breakpoint where some `v_i` crosses a bound. Walk the pieces from
//!    `t = 0` to the root of `φ'` (at most 2N + 1 pieces). If `φ'` stays above
//!    `primal_tol · ‖Δ‖₁` beyond the last breakpoint, every `x` in the box has `‖Ax − b‖∞`
//!    above `primal_tol`: `Infeasible` (so is a step that would take a multiplier beyond 1/ε,
//!    where `f + Aᵀy` keeps no digit of `f`).
//! 4. **Acceptance.** An exact step ends the solve when its residual shows the linear algebra
//!    was accurate (cut to √ε of the one before) or can give no more (not even halved, or at
//!    the rounding `x(y)` itself carries); between the two, one more step from the new point
//!    refines it. A full step ends it when its residual is both cut to √ε and at that
//!    rounding. A line-search step is taken unless the dual falls by more than its rounding,
//!    which only rounding can cause; then the solve ends where it is. Wherever a solve ends
//!    short of the rounding floor, its rows must hold to `√primal_tol` relative
//!    (`1 + |b| + Σ|a_k x_k|`), else `NumericalError`.
//!
//! A step is one *iteration* (`Solution::iterations`, capped by `Settings::max_iterations`).
//! On the reduced knee model a warm start takes one exact step, plus one for each time the
//! free set changes on the way (a muscle reaching or leaving zero): a Newton step changes as
//! many bounds as it meets at once, where an active-set method changes one per iteration.
//! JW's og3 and squat streams (calibrated configuration) need at most 3, og1 and stair 4.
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
use super::{
    ActiveSet, DiagonalProblem, Real, Settings, SettingsError, Side, Solution, Start, Status,
};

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
    /// The dual value and the magnitude of its terms, once [`dual`](Self::dual) computed them
    /// at this point (`None` after [`evaluate`](Self::evaluate)).
    dual: Option<(T, T)>,
}

impl<T: Real, const N: usize, const M: usize> Point<T, N, M> {
    fn new() -> Self {
        Self {
            v: [T::ZERO; N],
            x: [T::ZERO; N],
            free: [false; N],
            r: [T::ZERO; M],
            mag: [T::ZERO; M],
            dual: None,
        }
    }

    /// Whether every residual is within the rounding of computing it (8 ε of `mag`): `y` is
    /// optimal as far as this precision can tell.
    fn converged(&self) -> bool {
        let eight = T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE;
        let ulp = eight * T::EPSILON;
        self.r
            .iter()
            .zip(&self.mag)
            .all(|(&r, &m)| r.abs() <= ulp * m)
    }

    /// Whether every residual is within the rounding `x(y)` itself carries at `y`: 8 ε of the
    /// row's terms, plus each free variable's `|A_ki|` times the rounding of
    /// `x_i = −(f_i + Σ_m A_mi y_m) / h_i` (8 ε of that sum's terms over `h_i`). Where `h_i` is
    /// small this is well above [`converged`](Self::converged)'s floor; it judges the result of
    /// an exact Newton step, which no further step could improve.
    fn at_noise_floor(&self, p: &DiagonalProblem<T, N, M>, hinv: &[T; N], y: &[T; M]) -> bool {
        let eight = T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE;
        let ulp = eight * T::EPSILON;
        let mut floor = self.mag.map(|m| ulp * m);
        for i in 0..N {
            if !self.free[i] {
                continue;
            }
            let mut terms = p.f[i].abs();
            for k in 0..M {
                terms += (p.A[k][i] * y[k]).abs();
            }
            let noise = ulp * terms * hinv[i];
            for k in 0..M {
                floor[k] += p.A[k][i].abs() * noise;
            }
        }
        self.r.iter().zip(&floor).all(|(&r, &f)| r.abs() <= f)
    }

    /// Whether nothing overflowed: `x` is clamped to finite bounds, so it is NaN only where
    /// `v` is, and a NaN in `x` reaches every residual.
    fn is_finite(&self) -> bool {
        all_finite(&self.r)
    }

    /// The dual function `g(y) = Σ_i h_i x_i (½ x_i − v_i) − bᵀy` here, and the sum of its
    /// terms' magnitudes (its rounding is a few ε of that); computed once per point.
    fn dual(&mut self, p: &DiagonalProblem<T, N, M>, y: &[T; M]) -> (T, T) {
        if let Some(known) = self.dual {
            return known;
        }
        let half = T::ONE / (T::ONE + T::ONE);
        let (mut g, mut mag) = (T::ZERO, T::ZERO);
        for i in 0..N {
            let term = p.h[i] * self.x[i] * (half * self.x[i] - self.v[i]);
            g += term;
            mag += term.abs();
        }
        for k in 0..M {
            let by = p.b[k] * y[k];
            g -= by;
            mag += by.abs();
        }
        self.dual = Some((g, mag));
        (g, mag)
    }

    /// Whether every variable is in the same state here as at `other`: free at both, or held
    /// at the same bound (`x` is the bound itself there, so equal bits).
    fn same_states(&self, other: &Self) -> bool {
        for i in 0..N {
            #[allow(clippy::float_cmp)] // exact: a held x is its bound
            if self.free[i] != other.free[i] || (!self.free[i] && self.x[i] != other.x[i]) {
                return false;
            }
        }
        true
    }

    /// Whether `φ'(1) = Δᵀ r(y + Δ)` here, at the end of a full step `Δ`, is positive beyond its
    /// rounding: the dual φ is concave along the step, so `φ(1) ≥ φ(0) + φ'(1)`, and the step
    /// rose (without evaluating the dual at either end).
    fn slope_along(&self, dir: &[T; M]) -> bool {
        let (mut slope, mut mag) = (T::ZERO, T::ZERO);
        for (&d, &r) in dir.iter().zip(&self.r) {
            slope += d * r;
            mag += (d * r).abs();
        }
        let eight = T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE;
        slope > eight * T::EPSILON * mag
    }

    /// Whether a full step from `other` (at `other_y`) to here (at `y`) is taken: the dual
    /// rose by more than the rounding of the two (8 ε of their terms), or it did not fall by
    /// more than that and the residual at least halved (the last step to a maximiser the
    /// rounding of the dual cannot tell from its start).
    fn improves_on(
        &mut self,
        y: &[T; M],
        other: &mut Self,
        other_y: &[T; M],
        p: &DiagonalProblem<T, N, M>,
    ) -> bool {
        let (g, g_other, noise) = self.duals_and_rounding(y, other, other_y, p);
        let half = T::ONE / (T::ONE + T::ONE);
        g - g_other > noise
            || (g >= g_other - noise && self.largest_residual() <= half * other.largest_residual())
    }

    /// The dual here (at `y`), `other`'s (at `other_y`), and the rounding of the two (8 ε of
    /// their terms): what [`Self::improves_on`] and [`Self::no_worse_than`] compare.
    fn duals_and_rounding(
        &mut self,
        y: &[T; M],
        other: &mut Self,
        other_y: &[T; M],
        p: &DiagonalProblem<T, N, M>,
    ) -> (T, T, T) {
        let (g, mag) = self.dual(p, y);
        let (g_other, mag_other) = other.dual(p, other_y);
        let eight = T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE + T::ONE;
        (g, g_other, eight * T::EPSILON * (mag + mag_other))
    }

    /// `‖A x − b‖∞`.
    fn largest_residual(&self) -> T {
        self.r.iter().fold(T::ZERO, |m, v| max(m, v.abs()))
    }

    /// Whether the dual here (at `y`) is not below `other`'s (at `other_y`) by more than the
    /// rounding of the two (8 ε of their terms): a step the line search made rise in exact
    /// arithmetic.
    fn no_worse_than(
        &mut self,
        y: &[T; M],
        other: &mut Self,
        other_y: &[T; M],
        p: &DiagonalProblem<T, N, M>,
    ) -> bool {
        let (g, g_other, noise) = self.duals_and_rounding(y, other, other_y, p);
        g >= g_other - noise
    }
}

/// `y + t Δ`.
fn add<T: Real, const M: usize>(y: &[T; M], t: T, dir: &[T; M]) -> [T; M] {
    let mut out = *y;
    for (o, &d) in out.iter_mut().zip(dir) {
        *o += t * d;
    }
    out
}

/// Whether a multiplier is beyond 1/ε (or NaN): on a unit-scaled problem `f + Aᵀy` then keeps
/// no digit of `f`, and the dual grows without bound as far as this precision can tell: the
/// problem is infeasible (or too close to it to solve).
fn beyond_any_digit<T: Real, const M: usize>(y: &[T; M]) -> bool {
    let far = T::ONE / T::EPSILON;
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN is beyond too
    y.iter().any(|v| !(v.abs() < far))
}

/// Which step [`DualNewton::direction`] took (module docs, step 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Direction {
    /// `G⁺ r`: lands on the maximiser of the dual's piece.
    Newton,
    /// The residual's component in G's null space, where the dual is linear: a clamped
    /// variable must enter.
    Ascent,
}

/// Which step an iteration took.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Step<T> {
    /// The Newton step changes no variable's state: `y + Δ` is the maximiser.
    Exact,
    /// The full Newton step changes some states and raises the dual: `y + Δ`.
    Full,
    /// The maximiser along the direction is at `t`.
    To(T),
    /// `φ'` stays positive beyond the last breakpoint: the problem is infeasible.
    Unbounded,
    /// `φ'(0) ≤ 0`: no ascent left (the residual is at rounding level).
    Stalled,
}

/// How one attempt (warm or cold) ended.
struct Outcome<T, const M: usize> {
    status: Status,
    iterations: u32,
    y: [T; M],
    /// The final point is in the attempt's `there`, not its `here`.
    in_there: bool,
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
    /// when it stopped at its cap) or from the cold start (module docs), with a cold restart
    /// if a warm attempt hits `warm_max_iterations` or a numerical error while budget is left.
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
        // Two points, evaluated in place: the current one and the candidate of a step.
        let mut a = Point::new();
        let mut b = Point::new();
        let (outcome, start) = match warm.filter(|y| all_finite(y)) {
            Some(y0) => {
                let cap = self.settings.warm_max_iterations.min(total);
                let warm = self.attempt(p, &hinv, *y0, cap, &mut a, &mut b);
                let left = total.saturating_sub(warm.iterations);
                match warm.status {
                    Status::Solved | Status::Infeasible => (warm, Start::Warm),
                    // No budget left for a cold attempt: the warm one's end stands (a capped
                    // iterate is where the next call resumes).
                    _ if left == 0 => (warm, Start::Warm),
                    _ => {
                        let mut cold =
                            self.attempt(p, &hinv, cold_start(p, &hinv), left, &mut a, &mut b);
                        cold.iterations = cold.iterations.saturating_add(warm.iterations);
                        (cold, Start::ColdAfterWarm)
                    }
                }
            }
            None => {
                let cold = self.attempt(p, &hinv, cold_start(p, &hinv), total, &mut a, &mut b);
                (cold, Start::Cold)
            }
        };
        let point = if outcome.in_there { &b } else { &a };
        solution(p, &outcome, point, start)
    }

    /// One attempt from `y` with at most `cap` steps; its final point is left in `here` or
    /// `there` (`Outcome::in_there` says which; the two swap roles at each step).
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
        here: &mut Point<T, N, M>,
        there: &mut Point<T, N, M>,
    ) -> Outcome<T, M> {
        let mut iterations = 0;
        let mut exact = false;
        // `point` and `candidate` swap roles after each step (the references, not the data).
        let (mut point, mut candidate) = (&mut *here, &mut *there);
        let mut in_here = true;
        point.evaluate(p, hinv, &y);
        let status = loop {
            let status = if !point.is_finite() {
                Some(Status::NumericalError)
            } else if exact || point.converged() {
                Some(self.checked(point))
            } else if iterations >= cap {
                Some(Status::MaxIterations)
            } else {
                None
            };
            if let Some(status) = status {
                break status;
            }
            let (dir, kind) = self.direction(p, hinv, point);
            iterations += 1;
            // A Newton step is tried in full first (module docs, step 2): it is exact when no
            // variable changes state on the way, and taken when it raises the dual.
            let mut step = None;
            // Whether `candidate` holds a full Newton step that lowered the dual.
            let mut bracket = false;
            if kind == Direction::Newton {
                let full = add(&y, T::ONE, &dir);
                if beyond_any_digit(&full) {
                    break Status::Infeasible;
                }
                candidate.evaluate(p, hinv, &full);
                if candidate.is_finite() {
                    if candidate.same_states(point) {
                        step = Some(Step::Exact);
                    } else if candidate.slope_along(&dir)
                        || candidate.improves_on(&full, point, &y, p)
                    {
                        step = Some(Step::Full);
                    } else {
                        bracket = true;
                    }
                }
            }
            let step = match step {
                Some(step) => step,
                None => match line_search(
                    p,
                    hinv,
                    point,
                    &dir,
                    kind,
                    self.settings.primal_tol,
                    bracket.then_some(&*candidate),
                ) {
                    Step::Unbounded => break Status::Infeasible,
                    Step::Stalled => break self.checked(point),
                    found => found,
                },
            };
            let next = match step {
                Step::To(t) => {
                    // (Bracketed: the root is before the full step's end.)
                    let t = if bracket && t > T::ONE { T::ONE } else { t };
                    let next = add(&y, t, &dir);
                    if beyond_any_digit(&next) {
                        break Status::Infeasible;
                    }
                    candidate.evaluate(p, hinv, &next);
                    if !candidate.no_worse_than(&next, point, &y, p) {
                        break self.checked(point);
                    }
                    next
                }
                _ => add(&y, T::ONE, &dir),
            };
            // An exact step ends the solve when its residual shows the linear algebra was
            // accurate (reduced to √ε of the residual before it) or that nothing more can be
            // gained (not even halved: the rounding floor). In between, G's conditioning cost
            // digits, and another step from the new point refines it.
            exact = {
                let before = point.largest_residual();
                let after = candidate.largest_residual();
                let half = T::ONE / (T::ONE + T::ONE);
                let cut = after <= T::EPSILON.sqrt() * before;
                match step {
                    Step::Exact => {
                        cut || after >= half * before || candidate.at_noise_floor(p, hinv, &next)
                    }
                    // A full step whose residual fell to the rounding of x(y) there: no step
                    // could do better.
                    Step::Full => cut && candidate.at_noise_floor(p, hinv, &next),
                    _ => false,
                }
            };
            y = next;
            core::mem::swap(&mut point, &mut candidate);
            in_here = !in_here;
        };
        Outcome {
            status,
            iterations,
            y,
            in_there: !in_here,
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

    /// The step direction at `point` and its kind (module docs, step 1).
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
        // Fast path: unpivoted LDLᵀ, backward stable for a positive definite G, taken when no
        // pivot falls below 2⁻¹⁰ of its diagonal entry (the knee's free sets stay above 7e-3
        // on JW's streams). Below that, a pivoted factor decides the rank.
        if let Some(dir) = newton_unpivoted(&g, &point.r) {
            return (dir, Direction::Newton);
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

/// The cold start: the maximiser of the dual with every bound dropped, i.e. the multipliers of
/// the QP without its bounds, `G_all y = −(b + A H⁻¹ f)` with `G_all = A H⁻¹ Aᵀ` over every
/// column (there the dual is one quadratic, and this is its Newton step from any point). When
/// that G is not well conditioned ([`newton_unpivoted`] refuses it) or `y` is not finite, zero.
/// On the knee QP it is a far better start than zero: at `y = 0` the contact forces sit on their
/// bound and are left out of G (JW's og3, og1 and squat streams: at most 3 steps cold from
/// here, up to 6 from zero).
fn cold_start<T: Real, const N: usize, const M: usize>(
    p: &DiagonalProblem<T, N, M>,
    hinv: &[T; N],
) -> [T; M] {
    let mut g = [[T::ZERO; M]; M];
    let mut rhs = [T::ZERO; M];
    for i in 0..N {
        let fi = p.f[i] * hinv[i];
        for j in 0..M {
            rhs[j] -= p.A[j][i] * fi;
            let aj = p.A[j][i] * hinv[i];
            for k in j..M {
                g[j][k] += aj * p.A[k][i];
            }
        }
    }
    for j in 0..M {
        rhs[j] -= p.b[j];
        for k in 0..j {
            g[j][k] = g[k][j];
        }
    }
    let far = T::ONE / T::EPSILON;
    match newton_unpivoted(&g, &rhs) {
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN is beyond too
        Some(y) if !y.iter().any(|v| !(v.abs() < far)) => y,
        _ => [T::ZERO; M],
    }
}

/// `G⁻¹ r` by unpivoted `G = L D Lᵀ`, or `None` if a pivot is at most 2⁻¹⁰ of its diagonal
/// entry (or not positive).
fn newton_unpivoted<T: Real, const M: usize>(g: &[[T; M]; M], r: &[T; M]) -> Option<[T; M]> {
    let floor = T::from_f64(1.0 / 1024.0);
    let mut l = [[T::ZERO; M]; M];
    let mut d = [T::ZERO; M];
    let mut dinv = [T::ZERO; M];
    for j in 0..M {
        let mut dj = g[j][j];
        for k in 0..j {
            dj -= l[j][k] * l[j][k] * d[k];
        }
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN fails
        if !(dj > floor * g[j][j]) {
            return None;
        }
        d[j] = dj;
        dinv[j] = T::ONE / dj;
        for i in j + 1..M {
            let mut s = g[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k] * d[k];
            }
            l[i][j] = s * dinv[j];
        }
    }
    let mut w = *r;
    for i in 0..M {
        for k in 0..i {
            w[i] -= l[i][k] * w[k];
        }
    }
    for j in 0..M {
        w[j] *= dinv[j];
    }
    for i in (0..M).rev() {
        for k in i + 1..M {
            w[i] -= l[k][i] * w[k];
        }
    }
    Some(w)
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
            if !(pivot > T::ZERO && pivot > drop * largest) || pick >= M {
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
        // (`perm` holds 0..M; `get` keeps the index check from becoming a panic path.)
        let mut w: [T; M] =
            core::array::from_fn(|j| r.get(self.perm[j]).copied().unwrap_or(T::ZERO));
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
        for (&j, &wj) in self.perm.iter().zip(&w) {
            if let Some(slot) = out.get_mut(j) {
                *slot = wj;
            }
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
            for i in 0..N {
                if !point.free[i] {
                    continue;
                }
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
            let Some(slot) = span.basis.get_mut(span.rank) else {
                break;
            };
            *slot = pick.map(|v| v * inv);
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
        for i in 0..N {
            if !point.free[i] {
                continue;
            }
            let c = scaled_column(p, hinv, i);
            let mut proj = [T::ZERO; M];
            for (pj, q) in proj.iter_mut().zip(&self.basis).take(k) {
                *pj = dot_m(q, &c);
            }
            for (row, &pj) in gh.iter_mut().zip(&proj).take(k) {
                for (g, &pm) in row.iter_mut().zip(&proj).take(k) {
                    *g += pj * pm;
                }
            }
        }
        let mut rhs = [T::ZERO; M];
        for (rj, q) in rhs.iter_mut().zip(&self.basis).take(k) {
            *rj = dot_m(q, &point.r);
        }
        let u = Factor::new(&gh, T::ZERO).solve(&rhs);
        let mut dir = [T::ZERO; M];
        for (&uj, q) in u.iter().zip(&self.basis).take(k) {
            for (d, &qm) in dir.iter_mut().zip(q) {
                *d += uj * qm;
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
    let scale = hinv.get(i).map_or(T::ZERO, |v| v.sqrt());
    let mut c = [T::ZERO; M];
    for (ck, row) in c.iter_mut().zip(&p.A) {
        *ck = row.get(i).map_or(T::ZERO, |&a| a * scale);
    }
    c
}

fn dot_m<T: Real, const M: usize>(a: &[T; M], b: &[T; M]) -> T {
    let mut s = T::ZERO;
    for (&x, &y) in a.iter().zip(b) {
        s += x * y;
    }
    s
}

impl<T: Real, const N: usize, const M: usize> Point<T, N, M> {
    /// This point set to `x(y)`, its free set and residual.
    fn evaluate(&mut self, p: &DiagonalProblem<T, N, M>, hinv: &[T; N], y: &[T; M]) {
        // One pass over the variables, the row sums accumulated as each x_i is known (the same
        // sums, in the same order, as a pass per row: `r_k = Σ_i a_ki x_i − b_k`).
        let mut r = [T::ZERO; M];
        let mut mag = p.b.map(|b| b.abs());
        for i in 0..N {
            let mut c = p.f[i];
            for k in 0..M {
                c += p.A[k][i] * y[k];
            }
            let v = -(c * hinv[i]);
            let (lo, hi) = (p.x_lower[i], p.x_upper[i]);
            let (x, free) = if v <= lo {
                (lo, false)
            } else if v >= hi {
                (hi, false)
            } else {
                // Strictly inside (a NaN lands here too, and reaches the residual: the solve
                // ends on it before `free` is read).
                (v, true)
            };
            self.v[i] = v;
            self.x[i] = x;
            self.free[i] = free;
            for k in 0..M {
                let ax = p.A[k][i] * x;
                r[k] += ax;
                mag[k] += ax.abs();
            }
        }
        for k in 0..M {
            self.r[k] = r[k] - p.b[k];
        }
        self.mag = mag;
        self.dual = None;
    }
}

/// The exact line search along `dir` from `point` (module docs, step 3). With `end`, the point
/// of a full Newton step that lowered the dual, the root is in (0, 1) and only the variables whose
/// state differs between the two ends have breakpoints to walk.
fn line_search<T: Real, const N: usize, const M: usize>(
    p: &DiagonalProblem<T, N, M>,
    hinv: &[T; N],
    point: &Point<T, N, M>,
    dir: &[T; M],
    kind: Direction,
    tol: T,
    end: Option<&Point<T, N, M>>,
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
    // s_i = a_i·Δ: v_i(y + tΔ) = v_i − t s_i / h_i.
    let mut s = [T::ZERO; N];
    for i in 0..N {
        for k in 0..M {
            s[i] += p.A[k][i] * dir[k];
        }
    }
    // Per variable, the interval [t_in, t_out) of t on which v_i is inside its bounds
    // (`Inert`: its state never changes), and the bound it leaves through.
    let mut t_out = [never; N];
    let mut exit = [T::ZERO; N];
    let mut state = [Piece::Inert; N];
    // The time of each variable's next breakpoint: t_in, then t_out, then never.
    let mut next_at = [never; N];
    // A column orthogonal to Δ up to the rounding of its dot product is orthogonal: its
    // variable does not move (else an unbounded variable "free forever" along a certificate of
    // infeasibility would give φ' a rounding-level slope, and the root a step of 1e28). An
    // ascent direction lies in G's null space, orthogonal to every free column: the free
    // variables do not move along it.
    let four = T::ONE + T::ONE + T::ONE + T::ONE;
    let noise = four * four * T::EPSILON;
    // φ'(τ) = α − β τ on the current piece, from τ = 0.
    let (mut alpha, mut beta, mut inside) = (slope0, T::ZERO, 0usize);
    for i in 0..N {
        let (lo, hi, v) = (p.x_lower[i], p.x_upper[i], point.v[i]);
        // Bracketed by a full step to `end` (t = 1) that lowered the dual: the root is in
        // (0, 1), and v_i moves linearly, so a variable in the same state at both ends keeps
        // it on the way (free: on the slope throughout; held: inert).
        #[allow(clippy::float_cmp)] // exact: a held x is its bound
        if let Some(e) = end
            && e.free[i] == point.free[i]
            && (point.free[i] || e.x[i] == point.x[i])
        {
            if point.free[i] {
                beta += s[i] * s[i] * hinv[i];
                inside += 1;
                state[i] = Piece::Inside;
            }
            continue;
        }
        // (Only a side that is absent lets a variable stay free for ever.)
        if hi >= T::UNBOUNDED || lo <= -T::UNBOUNDED {
            let mut mag = T::ZERO;
            for k in 0..M {
                mag += (p.A[k][i] * dir[k]).abs();
            }
            if s[i].abs() <= noise * mag {
                s[i] = T::ZERO;
            }
        }
        if kind == Direction::Ascent && point.free[i] {
            s[i] = T::ZERO;
        }
        let si = s[i];
        let rate = -(si * hinv[i]);
        let t_in = if rate > T::ZERO && v < hi {
            if hi < T::UNBOUNDED {
                t_out[i] = (hi - v) / rate;
            }
            exit[i] = hi;
            if v <= lo { (lo - v) / rate } else { T::ZERO }
        } else if rate < T::ZERO && v > lo {
            if lo > -T::UNBOUNDED {
                t_out[i] = (lo - v) / rate;
            }
            exit[i] = lo;
            if v >= hi { (hi - v) / rate } else { T::ZERO }
        } else {
            continue;
        };
        state[i] = if t_in > T::ZERO {
            next_at[i] = t_in;
            Piece::Before
        } else if t_out[i] > T::ZERO {
            alpha += si * (v - point.x[i]);
            beta += si * si * hinv[i];
            inside += 1;
            next_at[i] = t_out[i];
            Piece::Inside
        } else {
            alpha += si * (exit[i] - point.x[i]);
            Piece::After
        };
    }
    // Walk the breakpoints in order: at each one a variable enters its interval (φ' gains its
    // slope) or leaves it (φ' loses it, and keeps its value at the bound).
    let mut t = T::ZERO;
    for _ in 0..2 * N + 2 {
        let (mut next, mut who) = (never, N);
        for (i, &at) in next_at.iter().enumerate() {
            if at < next {
                next = at;
                who = i;
            }
        }
        // The root of α − β τ, if it comes before the next breakpoint.
        if beta > T::ZERO {
            let root = alpha / beta;
            if root <= next {
                return Step::To(max(root, t));
            }
        } else if alpha <= T::ZERO || !alpha.is_finite() {
            return Step::To(t);
        }
        if next >= never || who >= N {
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
        let (si, x0) = (s[who], point.x[who]);
        match state[who] {
            Piece::Before if t_out[who] > t => {
                alpha += si * (point.v[who] - x0);
                beta += si * si * hinv[who];
                inside += 1;
                state[who] = Piece::Inside;
                next_at[who] = t_out[who];
            }
            // Enters and leaves at once (a fixed variable crossing): only its value moves.
            Piece::Before => {
                alpha += si * (exit[who] - x0);
                state[who] = Piece::After;
                next_at[who] = never;
            }
            Piece::Inside => {
                alpha += si * (exit[who] - point.v[who]);
                beta -= si * si * hinv[who];
                inside = inside.saturating_sub(1);
                state[who] = Piece::After;
                next_at[who] = never;
            }
            Piece::After | Piece::Inert => next_at[who] = never,
        }
        // No variable inside: no slope, exactly (not the rounding its updates left).
        if inside == 0 || beta < T::ZERO {
            beta = T::ZERO;
        }
    }
    Step::To(t)
}

/// Where a variable is on the line search's ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Piece {
    /// Held at its starting value, until `t_in`.
    Before,
    /// Free, until `t_out`.
    Inside,
    /// Held at its exit bound.
    After,
    /// Its state never changes along the ray.
    Inert,
}

/// Packs an attempt's end into a [`Solution`]: `z_i = h_i (v_i − x_i)` (`= −(h_i x_i + c_i)`)
/// at a held bound, zero for a free variable; the sides of the held bounds; rows `Fixed`.
fn solution<T: Real, const N: usize, const M: usize>(
    p: &DiagonalProblem<T, N, M>,
    outcome: &Outcome<T, M>,
    point: &Point<T, N, M>,
    start: Start,
) -> Solution<T, N, M> {
    let mut bounds = [Side::Inactive; N];
    let mut z = [T::ZERO; N];
    for i in 0..N {
        let (lo, hi) = (p.x_lower[i], p.x_upper[i]);
        #[allow(clippy::float_cmp)] // equal sides: the definition of a fixed variable
        let side = if lo == hi {
            Side::Fixed
        } else if point.free[i] {
            continue;
        } else if point.v[i] <= lo {
            Side::Lower
        } else {
            Side::Upper
        };
        bounds[i] = side;
        z[i] = p.h[i] * (point.v[i] - point.x[i]);
    }
    Solution {
        status: outcome.status,
        x: point.x,
        y: outcome.y,
        z,
        iterations: outcome.iterations,
        start,
        active: ActiveSet {
            bounds,
            rows: [Side::Fixed; M],
        },
    }
}

fn max<T: Real>(a: T, b: T) -> T {
    if a > b { a } else { b }
}

/// Bytes of the knee-sized f32 solver: its settings.
const _: () = assert!(core::mem::size_of::<DualNewton<f32, 12, 3>>() <= 32);
