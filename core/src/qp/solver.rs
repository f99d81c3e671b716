//! The dual active-set iteration (DAQP style) on the least-distance form.
//!
//! The dual of `min ½‖u‖² s.t. U u ≤ d` is `min ½ λᵀ G λ + dᵀ λ, λ ≥ 0` with `G = U Uᵀ` and
//! `u = −Uᵀ λ`. The iteration keeps a working set W whose multipliers are dual feasible and
//! moves them towards the minimiser of the dual restricted to W, whose LDLᵀ factor is updated
//! recursively. Multipliers are stored *signed* (`y = s λ`, s = +1 at an upper side, −1 at a
//! lower one), so the factor does not depend on which side is held and `y` is directly the
//! reported multiplier.

use super::ldl::Ldl;
use super::ldp::{Cref, Ldp, dot};
use super::real::all_finite;
use super::{ActiveSet, Problem, Real, Settings, SettingsError, Side, Solution, Start, Status};

/// A working-set entry: which constraint, held at which side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Entry {
    c: Cref,
    side: Side,
}

/// How one attempt (warm or cold) ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Halt {
    /// A final status for this attempt.
    Done(Status),
    /// The warm working set was linearly dependent.
    WarmSetSingular,
}

/// Fixed-size workspace of the dual active-set QP solver (no allocation, no hidden state).
///
/// Everything a solve reads is written by that solve, so identical inputs (problem, warm set,
/// settings) give bit-identical outputs whatever was solved before.
/// `size_of::<Solver<f32, 12, 3>>()` is 1760 bytes on every target (fixed-width fields).
#[derive(Debug, Clone)]
pub struct Solver<T, const N: usize, const M: usize> {
    settings: Settings<T>,
    ldp: Ldp<T, N, M>,
    ldl: Ldl<T, N>,
    /// Working set in factor order (first `ldl.len()` entries).
    W: [Entry; N],
    /// `‖U_c‖²` of each working-set entry (scales the dependence test of the singular step).
    gdiag: [T; N],
    /// Current (dual feasible) multipliers of the working set.
    y: [T; N],
    /// Minimiser of the dual restricted to the working set.
    ystar: [T; N],
    /// Latest primal iterate.
    x: [T; N],
    /// Side of every constraint; `Fixed` for equalities, in the factor or redundant.
    sides: ActiveSet<N, M>,
}

impl<T: Real, const N: usize, const M: usize> Solver<T, N, M> {
    /// A solver with validated settings.
    pub fn new(settings: Settings<T>) -> Result<Self, SettingsError> {
        settings.validate()?;
        Ok(Self::with_valid_settings(settings))
    }

    /// [`new`](Self::new) for settings already validated: infallible, so a caller building the
    /// solver inside a larger value gets it written in place (no `Result` temporary).
    pub(crate) fn with_valid_settings(settings: Settings<T>) -> Self {
        const {
            assert!(
                N <= u16::MAX as usize && M <= u16::MAX as usize,
                "indices are u16"
            )
        };
        let blank = Entry {
            c: Cref::Bound(0),
            side: Side::Inactive,
        };
        Self {
            settings,
            ldp: Ldp::new(),
            ldl: Ldl::new(),
            W: [blank; N],
            gdiag: [T::ZERO; N],
            y: [T::ZERO; N],
            ystar: [T::ZERO; N],
            x: [T::ZERO; N],
            sides: ActiveSet::default(),
        }
    }

    /// Replaces the settings (validated first; on error the old ones stay). The workspace needs
    /// no reset: a solve reads only what it wrote.
    pub fn set_settings(&mut self, settings: Settings<T>) -> Result<(), SettingsError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// The settings in use.
    pub fn settings(&self) -> &Settings<T> {
        &self.settings
    }

    /// Solves `problem`, warm-starting from `warm` (typically the previous sample's
    /// `Solution::active`) when given, with a cold restart if the warm attempt fails.
    ///
    /// Never panics. Checks, in order: non-finite data (`NonFiniteInput`), a side pair with
    /// lower > upper (`Infeasible`), the Cholesky factor of H (`NotPositiveDefinite`), then
    /// iterates. H is factorised on every call (one sample, one problem).
    pub fn solve(
        &mut self,
        problem: &Problem<T, N, M>,
        warm: Option<&ActiveSet<N, M>>,
    ) -> Solution<T, N, M> {
        if !problem.is_finite() {
            return Solution::empty(Status::NonFiniteInput);
        }
        let crossed = |lo: &[T], hi: &[T]| lo.iter().zip(hi).any(|(l, u)| l > u);
        if crossed(&problem.x_lower, &problem.x_upper)
            || crossed(&problem.b_lower, &problem.b_upper)
        {
            return Solution::empty(Status::Infeasible);
        }
        if let Err(status) = self.ldp.setup(problem, self.settings.pivot_tol) {
            return Solution::empty(status);
        }
        let total = self.settings.max_iterations;
        let (halt, iterations, start) = match warm {
            Some(set) => {
                let cap = self.settings.warm_max_iterations.min(total);
                let (halt, used) = self.attempt(problem, Some(set), cap);
                match halt {
                    Halt::Done(Status::Solved | Status::Infeasible) => (halt, used, Start::Warm),
                    _ => {
                        let (halt, more) = self.attempt(problem, None, total.saturating_sub(used));
                        (halt, used.saturating_add(more), Start::ColdAfterWarm)
                    }
                }
            }
            None => {
                let (halt, used) = self.attempt(problem, None, total);
                (halt, used, Start::Cold)
            }
        };
        let status = match halt {
            Halt::Done(status) => status,
            // Only the warm attempt reports this, and it is always followed by a cold one.
            Halt::WarmSetSingular => Status::NumericalError,
        };
        self.solution(status, iterations, start)
    }

    /// Packs the workspace into a [`Solution`].
    fn solution(&self, status: Status, iterations: u32, start: Start) -> Solution<T, N, M> {
        let mut out = Solution::empty(status);
        out.x = self.x;
        out.iterations = iterations;
        out.start = start;
        out.active = self.sides;
        for (e, &y) in self.W.iter().zip(&self.y).take(self.ldl.len()) {
            let slot = match e.c {
                Cref::Bound(i) => out.z.get_mut(usize::from(i)),
                Cref::Row(i) => out.y.get_mut(usize::from(i)),
            };
            if let Some(slot) = slot {
                *slot = y;
            }
        }
        out
    }

    /// One attempt from the equalities plus `warm`, with at most `cap` working-set changes.
    fn attempt(
        &mut self,
        p: &Problem<T, N, M>,
        warm: Option<&ActiveSet<N, M>>,
        cap: u32,
    ) -> (Halt, u32) {
        self.ldl.clear();
        self.sides = ActiveSet::default();
        self.x = self.ldp.x0;
        // With a diagonal H distinct bounds are orthogonal in the transformed space, so warm
        // bounds put first form a diagonal block of the factor (row l = 0, pivot ‖U_c‖², what
        // `push_independent` would compute) and cost no solve; the equalities and warm rows
        // follow. The reduced knee model's warm start is then a factorisation of the 3 rows
        // against the fixed variables, not of the whole working set.
        let bounds_first = warm.filter(|_| self.ldp.is_diagonal());
        if let Some(set) = bounds_first {
            for (i, &side) in set.bounds.iter().enumerate() {
                let c = bound(i);
                let (lo, hi) = sides_of(p, c);
                if !self.wanted(p, c, side) || is_equality(lo, hi) {
                    continue;
                }
                let Cref::Bound(ix) = c else { continue };
                let d = self.ldp.bound_norm2(ix);
                if !self.push_factored(Entry { c, side }, None, d, d, T::ZERO) {
                    return (Halt::WarmSetSingular, 0);
                }
            }
        }
        if let Err(halt) = self.add_equalities(p, bounds_first.is_some()) {
            return (halt, 0);
        }
        if let Some(set) = warm {
            let skip_bounds = if bounds_first.is_some() { N } else { 0 };
            let bounds = set.bounds.iter().enumerate().map(|(i, &s)| (bound(i), s));
            let rows = set.rows.iter().enumerate().map(|(i, &s)| (row(i), s));
            for (c, side) in bounds.skip(skip_bounds).chain(rows) {
                if self.wanted(p, c, side) && !self.push_independent(Entry { c, side }) {
                    return (Halt::WarmSetSingular, 0);
                }
            }
        }
        let mut iterations = 0;
        loop {
            self.solve_restricted_dual(p);
            let n = self.ldl.len();
            // Entries from n on are stale (earlier solves): never read them.
            if !self.ystar.iter().take(n).all(|v| v.is_finite()) {
                return (Halt::Done(Status::NumericalError), iterations);
            }
            if let Some((k, alpha)) = self.blocking() {
                // Step 3 (dual infeasible minimiser): go as far towards it as dual
                // feasibility allows and drop the constraint whose multiplier reaches zero.
                if iterations >= cap {
                    return (Halt::Done(Status::MaxIterations), iterations);
                }
                iterations += 1;
                for (y, &ys) in self.y.iter_mut().zip(&self.ystar).take(n) {
                    *y += alpha * (ys - *y);
                }
                self.remove(k);
                continue;
            }
            // Step 2 (dual feasible minimiser): accept it and look at the primal.
            for (y, &ys) in self.y.iter_mut().zip(&self.ystar).take(n) {
                *y = ys;
            }
            let mut u = [T::ZERO; N];
            for (e, &y) in self.W.iter().zip(&self.y).take(self.ldl.len()) {
                self.ldp.sub_scaled(&mut u, y, e.c);
            }
            self.x = self.ldp.primal(&u);
            if !all_finite(&self.x) {
                return (Halt::Done(Status::NumericalError), iterations);
            }
            let Some(entry) = self.most_violated(p) else {
                if !self.held_constraints_hold(p) {
                    return (Halt::Done(Status::NumericalError), iterations);
                }
                return (Halt::Done(Status::Solved), iterations);
            };
            if iterations >= cap {
                return (Halt::Done(Status::MaxIterations), iterations);
            }
            iterations += 1;
            if let Err(status) = self.add(entry) {
                return (Halt::Done(status), iterations);
            }
        }
    }

    /// Whether a warm-set entry `side` of `c` goes into the working set: a held side that the
    /// problem has, of a constraint not already in it.
    fn wanted(&self, p: &Problem<T, N, M>, c: Cref, side: Side) -> bool {
        matches!(side, Side::Lower | Side::Upper)
            && has_side(p, c, side)
            && self.side_of(c) == Side::Inactive
    }

    /// Puts every equality into the factor; a dependent one is kept out if consistent
    /// (redundant, multiplier 0) and makes the problem infeasible otherwise. After warm bounds
    /// (`after_warm`) a dependent equality only says the warm set is wrong: `WarmSetSingular`.
    fn add_equalities(&mut self, p: &Problem<T, N, M>, after_warm: bool) -> Result<(), Halt> {
        let bounds = (0..N).map(bound);
        let rows = (0..M).map(row);
        for c in bounds.chain(rows) {
            let (lo, hi) = sides_of(p, c);
            if !is_equality(lo, hi) {
                continue;
            }
            let entry = Entry {
                c,
                side: Side::Fixed,
            };
            if !self.push_independent(entry) {
                if after_warm {
                    return Err(Halt::WarmSetSingular);
                }
                // Equalities so far span this row: on their affine set its value is fixed.
                self.solve_restricted_dual(p);
                let mut u = [T::ZERO; N];
                for (e, &y) in self.W.iter().zip(&self.ystar).take(self.ldl.len()) {
                    self.ldp.sub_scaled(&mut u, y, e.c);
                }
                let x = self.ldp.primal(&u);
                let residual = value(p, c, &x) - hi;
                #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as inconsistent
                if !(residual.abs() <= self.settings.primal_tol) {
                    return Err(Halt::Done(Status::Infeasible));
                }
                self.set_side(c, Side::Fixed);
            }
        }
        Ok(())
    }

    /// Gram column of `c` against the working set, and `‖U_c‖²`.
    fn gram_column(&self, c: Cref) -> ([T; N], T) {
        let mut g = [T::ZERO; N];
        for (gk, e) in g.iter_mut().zip(&self.W).take(self.ldl.len()) {
            *gk = self.ldp.gram(e.c, c);
        }
        (g, self.ldp.gram(c, c))
    }

    /// Appends `entry` (multiplier 0) if it is independent of the working set.
    fn push_independent(&mut self, entry: Entry) -> bool {
        let (g, diag) = self.gram_column(entry.c);
        let (l, delta) = self.ldl.candidate(&g, diag);
        self.push_factored(entry, Some(&l), delta, diag, T::ZERO)
    }

    /// Appends a row whose candidate factor row is `l` (`None`: orthogonal to the working
    /// set, a zero row), pivot `delta`, if the pivot passes.
    fn push_factored(&mut self, entry: Entry, l: Option<&[T; N]>, delta: T, diag: T, y: T) -> bool {
        let n = self.ldl.len();
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as dependent
        if !(delta > self.settings.pivot_tol * diag) {
            return false;
        }
        let pushed = match l {
            Some(l) => self.ldl.push(l, delta),
            None => self.ldl.push_orthogonal(delta),
        };
        if !pushed {
            return false;
        }
        if let (Some(w), Some(g), Some(yk)) =
            (self.W.get_mut(n), self.gdiag.get_mut(n), self.y.get_mut(n))
        {
            *w = entry;
            *g = diag;
            *yk = y;
        }
        self.set_side(entry.c, entry.side);
        true
    }

    /// Step 2b: adds the most violated constraint. If it depends on the working set, the dual
    /// objective decreases without bound along `q` (`q_j = s_j`, `q_W = −s_j c` with
    /// `U_j = Σ c_k U_k`) unless some multiplier reaches zero on the way: step to the first one,
    /// drop it and retry; with no such multiplier the problem is infeasible.
    fn add(&mut self, entry: Entry) -> Result<(), Status> {
        let Some(sj) = sign(entry.side) else {
            return Err(Status::NumericalError);
        };
        let tol = self.settings.pivot_tol;
        let mut y_new = T::ZERO;
        // Each retry removes one entry, so this ends within N + 1 rounds.
        for _ in 0..=N {
            let (g, diag) = self.gram_column(entry.c);
            let (l, delta) = self.ldl.candidate(&g, diag);
            if self.push_factored(entry, Some(&l), delta, diag, y_new) {
                return Ok(());
            }
            let mut coef = l;
            self.ldl.solve_lt(&mut coef);
            // Blocking: an inequality whose λ = s_k y_k decreases along q, by a
            // non-negligible share of the row (|c_k|·‖U_k‖ > tol·‖U_j‖).
            let mut best: Option<(usize, T)> = None;
            for (k, ((e, &y), (&c, &gk))) in self
                .W
                .iter()
                .zip(&self.y)
                .zip(coef.iter().zip(&self.gdiag))
                .take(self.ldl.len())
                .enumerate()
            {
                let Some(sk) = sign(e.side) else { continue };
                let rate = sj * sk * c; // −dλ_k/dt
                if rate > T::ZERO && rate * rate * gk > tol * tol * diag {
                    let lam = max(sk * y, T::ZERO);
                    let t = lam / rate;
                    if best.is_none_or(|(_, b)| t < b) {
                        best = Some((k, t));
                    }
                }
            }
            let Some((k, t)) = best else {
                return Err(Status::Infeasible);
            };
            for (y, &c) in self.y.iter_mut().zip(&coef).take(self.ldl.len()) {
                *y -= t * sj * c;
            }
            y_new += t * sj;
            self.remove(k);
        }
        Err(Status::NumericalError)
    }

    /// Removes working-set position `k` from the factor and the bookkeeping.
    fn remove(&mut self, k: usize) {
        let n = self.ldl.len();
        if k >= n {
            return;
        }
        if let Some(e) = self.W.get(k) {
            let c = e.c;
            self.set_side(c, Side::Inactive);
        }
        self.ldl.remove(k);
        // Plain loops rather than `copy_within`, whose range checks survive at opt-level "s".
        for i in k + 1..n {
            self.y[i - 1] = self.y[i];
            self.gdiag[i - 1] = self.gdiag[i];
            self.W[i - 1] = self.W[i];
        }
    }

    /// `ystar` = minimiser of the dual restricted to the working set: `G_WW y = −d_W`.
    fn solve_restricted_dual(&mut self, p: &Problem<T, N, M>) {
        let n = self.ldl.len();
        for (ys, e) in self.ystar.iter_mut().zip(&self.W).take(n) {
            let (lo, hi) = sides_of(p, e.c);
            let b = if e.side == Side::Lower { lo } else { hi };
            *ys = self.ldp.offset(e.c) - b;
        }
        self.ldl.solve(&mut self.ystar);
    }

    /// The working-set position to drop when `ystar` is not dual feasible, and the step
    /// `alpha ∈ [0, 1)` from `y` towards `ystar` at which its multiplier reaches zero.
    fn blocking(&self) -> Option<(usize, T)> {
        let mut best: Option<(usize, T)> = None;
        let pairs = self.y.iter().zip(&self.ystar);
        for (k, (e, (&y, &ys))) in self.W.iter().zip(pairs).take(self.ldl.len()).enumerate() {
            let Some(s) = sign::<T>(e.side) else { continue };
            let lam_star = s * ys;
            if lam_star < -self.settings.dual_tol {
                let lam = max(s * y, T::ZERO);
                let alpha = lam / (lam - lam_star);
                if best.is_none_or(|(_, a)| alpha < a) {
                    best = Some((k, alpha));
                }
            }
        }
        best
    }

    /// Safety net before reporting `Solved`: every held side must be met to `√primal_tol`
    /// relative to the magnitudes involved (`1 + |b| + Σ|a_k x_k|`).
    ///
    /// Held sides are met by construction, up to rounding that grows with the multipliers
    /// (x = R⁻¹u + x0 cancels terms of size Σ|y_k|): f32 random problems with nearly dependent
    /// active rows (|y| ~ 5e4) reach 3e-4 relative. The square root leaves that alone and still
    /// catches factors that lost all accuracy (extreme scaling), reported as `NumericalError`
    /// instead of a wrong `Solved`.
    fn held_constraints_hold(&self, p: &Problem<T, N, M>) -> bool {
        let tol = self.settings.primal_tol.sqrt();
        self.W.iter().take(self.ldl.len()).all(|e| {
            let (lo, hi) = sides_of(p, e.c);
            let b = if e.side == Side::Lower { lo } else { hi };
            let (v, mag) = match e.c {
                Cref::Bound(i) => {
                    let v = self.x.get(usize::from(i)).copied().unwrap_or(T::ZERO);
                    (v, v.abs())
                }
                Cref::Row(i) => p.A.get(usize::from(i)).map_or((T::ZERO, T::ZERO), |a| {
                    a.iter()
                        .zip(&self.x)
                        .fold((T::ZERO, T::ZERO), |(s, m), (&ak, &xk)| {
                            (s + ak * xk, m + (ak * xk).abs())
                        })
                }),
            };
            (v - b).abs() <= tol * (T::ONE + mag + b.abs())
        })
    }

    /// The inactive constraint side violated most (by more than `primal_tol`) at `x`; ties go
    /// to the first in the order bounds, rows and, within one, upper before lower.
    fn most_violated(&self, p: &Problem<T, N, M>) -> Option<Entry> {
        let mut best: Option<Entry> = None;
        let mut worst = self.settings.primal_tol;
        // Direct loops over the side arrays: this runs once per iteration on every constraint.
        let mut consider = |c: Cref, v: T, lo: T, hi: T| {
            if v - hi > worst && hi < T::UNBOUNDED {
                worst = v - hi;
                best = Some(Entry {
                    c,
                    side: Side::Upper,
                });
            }
            if lo - v > worst && lo > -T::UNBOUNDED {
                worst = lo - v;
                best = Some(Entry {
                    c,
                    side: Side::Lower,
                });
            }
        };
        let bounds = self.x.iter().zip(&p.x_lower).zip(&p.x_upper);
        for (i, ((&v, &lo), &hi)) in bounds.enumerate() {
            if self.sides.bounds.get(i) == Some(&Side::Inactive) {
                consider(bound(i), v, lo, hi);
            }
        }
        let rows = p.A.iter().zip(&p.b_lower).zip(&p.b_upper);
        for (i, ((a, &lo), &hi)) in rows.enumerate() {
            if self.sides.rows.get(i) == Some(&Side::Inactive) {
                consider(row(i), dot(a, &self.x), lo, hi);
            }
        }
        best
    }

    fn side_of(&self, c: Cref) -> Side {
        match c {
            Cref::Bound(i) => self.sides.bounds.get(usize::from(i)),
            Cref::Row(i) => self.sides.rows.get(usize::from(i)),
        }
        .copied()
        .unwrap_or(Side::Inactive)
    }

    fn set_side(&mut self, c: Cref, side: Side) {
        let slot = match c {
            Cref::Bound(i) => self.sides.bounds.get_mut(usize::from(i)),
            Cref::Row(i) => self.sides.rows.get_mut(usize::from(i)),
        };
        if let Some(slot) = slot {
            *slot = side;
        }
    }
}

/// Sign s of the multiplier λ = s·y at a held side; `None` for a free (equality) multiplier.
fn sign<T: Real>(side: Side) -> Option<T> {
    match side {
        Side::Upper => Some(T::ONE),
        Side::Lower => Some(-T::ONE),
        Side::Fixed | Side::Inactive => None,
    }
}

/// Equal finite sides make an equality (exact comparison: that is the definition).
#[allow(clippy::float_cmp)]
fn is_equality<T: Real>(lo: T, hi: T) -> bool {
    lo == hi && hi.abs() < T::UNBOUNDED
}

fn max<T: Real>(a: T, b: T) -> T {
    if a > b { a } else { b }
}

#[allow(clippy::cast_possible_truncation)] // i < N ≤ u16::MAX (asserted in `Solver::with_valid_settings`)
fn bound(i: usize) -> Cref {
    Cref::Bound(i as u16)
}

#[allow(clippy::cast_possible_truncation)] // i < M ≤ u16::MAX (asserted in `Solver::with_valid_settings`)
fn row(i: usize) -> Cref {
    Cref::Row(i as u16)
}

/// `(lower, upper)` of constraint `c`.
fn sides_of<T: Real, const N: usize, const M: usize>(p: &Problem<T, N, M>, c: Cref) -> (T, T) {
    let (lo, hi) = match c {
        Cref::Bound(i) => (p.x_lower.get(usize::from(i)), p.x_upper.get(usize::from(i))),
        Cref::Row(i) => (p.b_lower.get(usize::from(i)), p.b_upper.get(usize::from(i))),
    };
    (
        lo.copied().unwrap_or(-T::UNBOUNDED),
        hi.copied().unwrap_or(T::UNBOUNDED),
    )
}

/// Whether `side` of `c` is present (not beyond `UNBOUNDED`).
fn has_side<T: Real, const N: usize, const M: usize>(
    p: &Problem<T, N, M>,
    c: Cref,
    side: Side,
) -> bool {
    let (lo, hi) = sides_of(p, c);
    match side {
        Side::Upper => hi < T::UNBOUNDED,
        Side::Lower => lo > -T::UNBOUNDED,
        Side::Fixed | Side::Inactive => false,
    }
}

/// Constraint value `x_i` or `a_i·x`.
fn value<T: Real, const N: usize, const M: usize>(p: &Problem<T, N, M>, c: Cref, x: &[T; N]) -> T {
    match c {
        Cref::Bound(i) => x.get(usize::from(i)).copied().unwrap_or(T::ZERO),
        Cref::Row(i) => p.A.get(usize::from(i)).map_or(T::ZERO, |a| dot(a, x)),
    }
}
