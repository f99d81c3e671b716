//! Multibody kinematic optimisation (MKO; Duprey, Chèze & Dumas 2010): per frame, the model
//! coordinates closest to the markers that satisfy every joint and rigid-body constraint.
//!
//! # Problem and Newton step (methods.md §3.4)
//! `min_Q ½ Φ_mᵀWΦ_m` subject to `Φ(Q) = 0`, with `Φ_m = N_M Q − r_M` over the visible markers
//! and `W` their weights ([`ModelMarker::weight`](super::model::ModelMarker::weight), 3 rows
//! each). The Lagrangian `ℒ = ½ Φ_mᵀWΦ_m + λᵀΦ` is stationary where
//! `F(Q, λ) = [K_mᵀWΦ_m + Kᵀλ ; Φ] = 0`; Newton on `F`:
//! ```text
//! | K_mᵀWK_m + ∂(Kᵀλ)/∂Q   Kᵀ | |ΔQ|     | K_mᵀWΦ_m + Kᵀλ |
//! | K                      0  | |Δλ| = − | Φ              |
//! ```
//! `Φ_m` is linear, so this is Newton's method on the KKT system (the Gauss–Newton matrix of the
//! markers is exact). A frame has converged when `max |Φ| ≤` [`MkoOptions::constraint_tolerance`]
//! and `max |K_mᵀWΦ_m + Kᵀλ| ≤` [`MkoOptions::stationarity_tolerance`] (so with weights the
//! stationarity tolerance is in weighted units).
//!
//! Each Newton step first tries the last factorisation of the KKT matrix (a chord step, also
//! across the contact points' outer iterations below) and keeps it while it cuts `|F|²` a
//! hundredfold; otherwise the matrix is rebuilt and factorised at the current point (safeguarded
//! step). The factorisation is most of the cost; on JW og3 this cut the trial's MKO
//! from 279 to 192 ms (bench `kinematics`).
//!
//! # Frames, warm start and contact points
//! Each frame starts from the previous frame's solution (`Q` and `λ`); the first frame, and any
//! frame after one that was not solved, starts from the rigid fits of each segment's markers
//! ([`Model::initial_segment_q`]) with `λ = 0`. For the contact-point knee the points depend on
//! flexion: they are evaluated at the flexion of the starting `Q`, held fixed during the Newton
//! iterations (no `∂c/∂θ` terms), then re-evaluated at the solution's flexion and the frame
//! re-solved, until the flexion changes by less than [`MkoOptions::flexion_tolerance_rad`]. The
//! reported constraint residual is evaluated with the points at the final flexion.
//!
//! # Missing markers
//! A frame with missing markers is solved with the others when the markers and the constraints
//! still determine every coordinate (`[K_m; K]` has full column rank at the starting `Q`);
//! otherwise it is [`FrameStatus::Underdetermined`] and its outputs are `NaN`. A model marker that
//! the trial does not have, or never sees, is an error naming the markers.

use nalgebra::{DMatrix, DVector, Dyn, LU, Vector3};

use super::model::{ConstraintSet, Model, ModelError};
use super::segment;
use crate::io::trial::Markers;

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MkoOptions {
    /// Largest constraint residual accepted (m for positions; dimensionless rows are of the
    /// same order for unit vectors).
    pub constraint_tolerance: f64,
    /// Largest KKT stationarity residual `|K_mᵀΦ_m + Kᵀλ|∞` accepted (m).
    pub stationarity_tolerance: f64,
    /// Newton iterations per solve.
    pub max_iterations: usize,
    /// The contact points' outer iteration stops when the flexion changes by less (rad).
    pub flexion_tolerance_rad: f64,
    /// Outer iterations on the contact points per frame.
    pub max_flexion_iterations: usize,
    /// Safeguard Newton's steps with a backtracking line search on `|F|²` ([`solve_frame`]);
    /// `false` takes plain Newton steps (for comparison: they can diverge from poor warm
    /// starts).
    pub line_search: bool,
}

impl Default for MkoOptions {
    /// `1e-10`, `1e-9` m, 30 Newton iterations, `1e-11` rad, 30 outer iterations, line search.
    fn default() -> Self {
        Self {
            constraint_tolerance: 1e-10,
            stationarity_tolerance: 1e-9,
            max_iterations: 30,
            flexion_tolerance_rad: 1e-11,
            max_flexion_iterations: 30,
            line_search: true,
        }
    }
}

/// The outcome of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameStatus {
    /// Constraints and stationarity within tolerance, flexion converged.
    Converged,
    /// Newton reached its iteration cap (the last iterate is kept).
    NotConverged,
    /// The contact-point flexion iteration reached its cap (the last solution is kept).
    FlexionNotConverged,
    /// Too few markers visible to determine the coordinates: not solved.
    Underdetermined,
    /// The KKT matrix could not be factorised: not solved.
    Singular,
}

impl FrameStatus {
    /// Whether the frame has coordinates (everything but underdetermined and singular).
    pub fn is_solved(&self) -> bool {
        matches!(
            self,
            FrameStatus::Converged | FrameStatus::NotConverged | FrameStatus::FlexionNotConverged
        )
    }

    /// The status word used in the CSV outputs.
    pub fn as_str(&self) -> &'static str {
        match self {
            FrameStatus::Converged => "converged",
            FrameStatus::NotConverged => "not_converged",
            FrameStatus::FlexionNotConverged => "flexion_not_converged",
            FrameStatus::Underdetermined => "underdetermined",
            FrameStatus::Singular => "singular",
        }
    }
}

/// Why a trial could not be solved at all.
#[derive(Debug, thiserror::Error)]
pub enum MkoError {
    /// Model markers the trial does not have.
    #[error("the trial has no marker(s) {}; it has {}", missing.join(", "), available.join(", "))]
    MissingMarkers {
        /// The model's labels absent from the trial.
        missing: Vec<String>,
        /// The trial's labels.
        available: Vec<String>,
    },
    /// Model markers that are never visible in the trial.
    #[error("marker(s) {} are missing in every frame of the trial", .0.join(", "))]
    NeverSeen(Vec<String>),
    /// The model could not be evaluated.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// One solved frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSolution {
    /// Coordinates (`NaN` when not solved).
    pub q: DVector<f64>,
    /// Constraint multipliers, rows of [`Model::phi`] (`NaN` when not solved).
    pub lambda: DVector<f64>,
    /// Outcome.
    pub status: FrameStatus,
    /// `max |Φ|` with the contact points at the final flexion.
    pub constraint_residual: f64,
    /// Newton iterations, summed over the outer iterations.
    pub iterations: usize,
    /// Outer (contact-point) iterations.
    pub flexion_iterations: usize,
    /// Knee flexion of the solution (rad, positive in flexion).
    pub knee_flexion_rad: f64,
}

/// The MKO of a whole trial, frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// The model's marker labels, the column order of `marker_residual_m`.
    pub marker_names: Vec<String>,
    /// Per frame.
    pub frames: Vec<FrameSolution>,
    /// Per frame and marker, `|N_M Q − r_M|` (m); `NaN` when missing or not solved.
    pub marker_residual_m: Vec<Vec<f64>>,
}

impl Kinematics {
    /// Number of frames solved ([`FrameStatus::is_solved`]).
    pub fn frames_solved(&self) -> usize {
        self.frames.iter().filter(|f| f.status.is_solved()).count()
    }

    /// Largest constraint residual over solved frames.
    pub fn max_constraint_residual(&self) -> f64 {
        self.frames
            .iter()
            .filter(|f| f.status.is_solved())
            .fold(0.0, |m, f| m.max(f.constraint_residual))
    }

    /// The RMS marker residual of each frame over its visible markers (m; `NaN` if none).
    pub fn marker_rms_m(&self) -> Vec<f64> {
        self.marker_residual_m
            .iter()
            .map(|r| rms(r.iter().copied()))
            .collect()
    }

    /// The RMS marker residual over all frames of the markers whose index passes `select` (m).
    pub fn marker_rms_over(&self, select: impl Fn(usize) -> bool) -> f64 {
        rms(self.marker_residual_m.iter().flat_map(|r| {
            r.iter()
                .enumerate()
                .filter(|(i, _)| select(*i))
                .map(|(_, e)| *e)
        }))
    }
}

/// RMS of the finite values (`NaN` when there are none).
fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values
        .filter(|e| e.is_finite())
        .fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// The model's markers in the trial: for each model marker, its index among the trial's labels.
pub fn marker_map(model: &Model, markers: &Markers) -> Result<Vec<usize>, MkoError> {
    let mut map = Vec::new();
    let mut missing = Vec::new();
    for name in model.marker_names() {
        match markers.index_of(name) {
            Some(i) => map.push(i),
            None => missing.push(name.to_string()),
        }
    }
    if !missing.is_empty() {
        return Err(MkoError::MissingMarkers {
            missing,
            available: markers.labels.clone(),
        });
    }
    let never: Vec<String> = model
        .marker_names()
        .iter()
        .zip(&map)
        .filter(|(_, i)| (0..markers.frame_count).all(|f| markers.get(f, **i).is_none()))
        .map(|(n, _)| n.to_string())
        .collect();
    if !never.is_empty() {
        return Err(MkoError::NeverSeen(never));
    }
    Ok(map)
}

/// Solves every frame of `markers` (module docs). Errors only for a marker set that does not
/// fit the model; per-frame problems are in each frame's status. `progress` is called after
/// each frame with the number of frames done.
pub fn solve_trial(
    model: &Model,
    markers: &Markers,
    options: &MkoOptions,
    mut progress: impl FnMut(usize),
) -> Result<Kinematics, MkoError> {
    let map = marker_map(model, markers)?;
    let mut frames = Vec::with_capacity(markers.frame_count);
    let mut residuals = Vec::with_capacity(markers.frame_count);
    let mut previous: Option<(DVector<f64>, DVector<f64>)> = None;
    for f in 0..markers.frame_count {
        let positions: Vec<Option<Vector3<f64>>> = map
            .iter()
            .map(|&i| markers.get(f, i).map(Vector3::from))
            .collect();
        let solution = solve_frame(model, &positions, previous.as_ref(), options)?;
        residuals.push(marker_residuals(model, &solution, &positions)?);
        previous = solution
            .status
            .is_solved()
            .then(|| (solution.q.clone(), solution.lambda.clone()));
        frames.push(solution);
        progress(f + 1);
    }
    Ok(Kinematics {
        marker_names: model.marker_names().iter().map(|s| s.to_string()).collect(),
        frames,
        marker_residual_m: residuals,
    })
}

fn marker_residuals(
    model: &Model,
    solution: &FrameSolution,
    positions: &[Option<Vector3<f64>>],
) -> Result<Vec<f64>, MkoError> {
    if !solution.status.is_solved() {
        return Ok(vec![f64::NAN; positions.len()]);
    }
    let (phi_m, _) = model.marker_phi(&solution.q, positions)?;
    Ok(positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if p.is_some() {
                phi_m.fixed_rows::<3>(3 * i).norm()
            } else {
                f64::NAN
            }
        })
        .collect())
}

/// Solves one frame from `start` (a previous solution's `Q` and `λ`), or from the markers' rigid
/// fits when `start` is `None` (module docs). `positions_m` are in model marker order.
pub fn solve_frame(
    model: &Model,
    positions_m: &[Option<Vector3<f64>>],
    start: Option<&(DVector<f64>, DVector<f64>)>,
    options: &MkoOptions,
) -> Result<FrameSolution, MkoError> {
    let n = model.coordinate_count();
    let rows = super::model::CONSTRAINT_ROWS;
    let unsolved = |status| FrameSolution {
        q: DVector::from_element(n, f64::NAN),
        lambda: DVector::from_element(rows, f64::NAN),
        status,
        constraint_residual: f64::NAN,
        iterations: 0,
        flexion_iterations: 0,
        knee_flexion_rad: f64::NAN,
    };
    let (mut q, mut lambda) = match start {
        Some((q, l)) => (q.clone(), l.clone()),
        None => {
            let segments = model.initial_segment_q(positions_m);
            if segments.iter().any(Option::is_none) {
                return Ok(unsolved(FrameStatus::Underdetermined));
            }
            (
                segment::stack(&segments.into_iter().flatten().collect::<Vec<_>>()),
                DVector::zeros(rows),
            )
        }
    };
    let (_, k_m) = model.marker_phi(&q, positions_m)?;
    if positions_m.iter().any(Option::is_none) && !determined(model, &q, &k_m)? {
        return Ok(unsolved(FrameStatus::Underdetermined));
    }
    let w_k_m = weighted(model, k_m.clone());
    let k_m_t_k_m = k_m.transpose() * &w_k_m;
    let mut theta = model.knee_flexion_rad(&q)?;
    if start.is_none() {
        // Far from the constraints Newton on the KKT system can diverge; the minimum-norm
        // Gauss–Newton projection onto Φ = 0 is robust and gives it a feasible start.
        project(&model.constraints(theta), &mut q, options)?;
        theta = model.knee_flexion_rad(&q)?;
    }
    let mut iterations = 0;
    let outer_cap = if model.knee_depends_on_flexion() {
        options.max_flexion_iterations.max(1)
    } else {
        1
    };
    let mut factorization = None;
    for outer in 1..=outer_cap {
        let cs = model.constraints(theta);
        let newton = newton(
            &cs,
            model,
            positions_m,
            &w_k_m,
            &k_m_t_k_m,
            &mut q,
            &mut lambda,
            &mut factorization,
            options,
        )?;
        iterations += newton.iterations;
        if newton.singular {
            return Ok(FrameSolution {
                iterations,
                ..unsolved(FrameStatus::Singular)
            });
        }
        let new_theta = model.knee_flexion_rad(&q)?;
        let stable = (new_theta - theta).abs() <= options.flexion_tolerance_rad
            || !model.knee_depends_on_flexion();
        theta = new_theta;
        if stable || outer == outer_cap {
            let residual = model.phi(&q, theta)?.amax();
            let status = if !newton.converged {
                FrameStatus::NotConverged
            } else if !stable {
                FrameStatus::FlexionNotConverged
            } else {
                FrameStatus::Converged
            };
            return Ok(FrameSolution {
                q,
                lambda,
                status,
                constraint_residual: residual,
                iterations,
                flexion_iterations: outer,
                knee_flexion_rad: theta,
            });
        }
    }
    // The loop always returns at outer == outer_cap (≥ 1).
    Ok(unsolved(FrameStatus::NotConverged))
}

/// `W K_m`: each marker's three rows scaled by its weight.
fn weighted(model: &Model, mut k_m: DMatrix<f64>) -> DMatrix<f64> {
    for (i, m) in model.markers().iter().enumerate() {
        k_m.rows_mut(3 * i, 3).scale_mut(m.weight);
    }
    k_m
}

/// Whether the visible markers and the constraints determine every coordinate: `[K_m; K]` has
/// full column rank (columns scaled to unit norm so units do not matter).
fn determined(model: &Model, q: &DVector<f64>, k_m: &DMatrix<f64>) -> Result<bool, MkoError> {
    let theta = model.knee_flexion_rad(q)?;
    let k = model.jacobian(q, theta)?;
    let mut a = DMatrix::zeros(k_m.nrows() + k.nrows(), q.len());
    a.rows_mut(0, k_m.nrows()).copy_from(k_m);
    a.rows_mut(k_m.nrows(), k.nrows()).copy_from(&k);
    for mut c in a.column_iter_mut() {
        let norm = c.norm();
        if norm > 0.0 {
            c /= norm;
        }
    }
    let sv = a.singular_values();
    Ok(sv.min() > 1e-8 * sv.max())
}

/// Minimum-norm Gauss–Newton steps `ΔQ = −Kᵀ(KKᵀ)⁻¹Φ` towards `Φ(Q) = 0` (at most
/// `max_iterations`; stops early at the constraint tolerance or a singular `KKᵀ`).
fn project(
    cs: &ConstraintSet<'_>,
    q: &mut DVector<f64>,
    options: &MkoOptions,
) -> Result<(), MkoError> {
    for _ in 0..options.max_iterations {
        let phi = cs.phi(q).map_err(ModelError::from)?;
        if phi.amax() <= options.constraint_tolerance {
            break;
        }
        let k = cs.jacobian(q).map_err(ModelError::from)?;
        let Some(y) = (&k * k.transpose()).lu().solve(&phi) else {
            break;
        };
        *q -= k.transpose() * y;
    }
    Ok(())
}

struct Newton {
    iterations: usize,
    converged: bool,
    singular: bool,
}

/// `F(Q, λ)` of the KKT system (module docs) and what the step needs: `Φ`, `K`, the
/// stationarity residual `K_mᵀWΦ_m + Kᵀλ`, and the marker cost `f = ½ Φ_mᵀWΦ_m` with its
/// gradient `K_mᵀWΦ_m`.
struct Kkt {
    phi: DVector<f64>,
    k: DMatrix<f64>,
    cost_gradient: DVector<f64>,
    gradient: DVector<f64>,
    cost: f64,
}

impl Kkt {
    fn evaluate(
        cs: &ConstraintSet<'_>,
        model: &Model,
        positions_m: &[Option<Vector3<f64>>],
        w_k_m: &DMatrix<f64>,
        q: &DVector<f64>,
        lambda: &DVector<f64>,
    ) -> Result<Kkt, MkoError> {
        let phi = cs.phi(q).map_err(ModelError::from)?;
        let k = cs.jacobian(q).map_err(ModelError::from)?;
        let (phi_m, _) = model.marker_phi(q, positions_m)?;
        let cost_gradient = w_k_m.transpose() * &phi_m;
        let gradient = &cost_gradient + k.transpose() * lambda;
        let cost = 0.5
            * model
                .markers()
                .iter()
                .enumerate()
                .map(|(i, m)| m.weight * phi_m.fixed_rows::<3>(3 * i).norm_squared())
                .sum::<f64>();
        Ok(Kkt {
            phi,
            k,
            cost_gradient,
            gradient,
            cost,
        })
    }

    /// `|F|²`.
    fn merit_kkt(&self) -> f64 {
        self.gradient.norm_squared() + self.phi.norm_squared()
    }

    /// The exact-penalty merit `f + ν |Φ|₁`.
    fn merit(&self, nu: f64) -> f64 {
        self.cost + nu * self.phi.lp_norm(1)
    }

    fn converged(&self, options: &MkoOptions) -> bool {
        self.phi.amax() <= options.constraint_tolerance
            && self.gradient.amax() <= options.stationarity_tolerance
    }
}

/// A step with a kept factorization (chord step) is taken when it cuts `|F|²` to this
/// fraction or less (`|F|` by 10, a linear rate that beats refactorising: the factorisation of
/// the 84 × 84 KKT matrix is most of a Newton iteration's cost).
const CHORD_CONTRACTION: f64 = 0.01;
/// Armijo constant of the line search.
const ARMIJO: f64 = 1e-4;
/// Halvings of the step before the line search gives up (the frame then stops unconverged).
const MAX_HALVINGS: usize = 30;
/// Damping increases per iteration before giving up on positive curvature.
const MAX_DAMPINGS: usize = 20;

/// Newton on the KKT system with the constraints `cs` (module docs), updating `q` and `lambda`.
///
/// # Safeguard ([`MkoOptions::line_search`])
/// Plain Newton on `F = 0` finds any stationary point of the Lagrangian, and from a poor warm
/// start (a large motion since the previous frame, multipliers of the previous frame's scale
/// with uneven weights) it can wander to a far one, or not converge. The safeguard makes each
/// step a descent step of the exact-penalty merit `φ = f + ν|Φ|₁` (`ν` above `|λ|∞`, never
/// decreasing in a solve), as in line-search SQP (Nocedal & Wright §18.3):
/// - the step must have positive curvature `ΔQᵀ(H + μI)ΔQ > 0`; if not, Levenberg damping
///   `μ` (from `10⁻⁶ max diag H`, ×10 each time) is added to the Hessian block and the step
///   recomputed. Then `Dφ(ΔQ) ≤ −ΔQᵀ(H + μI)ΔQ − (ν − |λ + Δλ|∞)|Φ|₁ < 0`;
/// - the step is halved until `φ` decreases by the Armijo fraction of `Dφ`. The full step is
///   also taken when it halves `|F|` (near the solution, so the exact penalty's Maratos effect
///   does not slow down the quadratic convergence).
#[allow(clippy::too_many_arguments)]
fn newton(
    cs: &ConstraintSet<'_>,
    model: &Model,
    positions_m: &[Option<Vector3<f64>>],
    w_k_m: &DMatrix<f64>,
    k_m_t_k_m: &DMatrix<f64>,
    q: &mut DVector<f64>,
    lambda: &mut DVector<f64>,
    factorization: &mut Option<LU<f64, Dyn, Dyn>>,
    options: &MkoOptions,
) -> Result<Newton, MkoError> {
    let n = q.len();
    let m = lambda.len();
    let mut kkt = DMatrix::zeros(n + m, n + m);
    let mut rhs = DVector::zeros(n + m);
    let mut at = Kkt::evaluate(cs, model, positions_m, w_k_m, q, lambda)?;
    let mut nu = 0.0f64;
    let singular = |it| {
        Ok(Newton {
            iterations: it,
            converged: false,
            singular: true,
        })
    };
    for it in 0..=options.max_iterations {
        if at.converged(options) {
            return Ok(Newton {
                iterations: it,
                converged: true,
                singular: false,
            });
        }
        if it == options.max_iterations {
            break;
        }
        if let Some(lu) = factorization.as_ref() {
            rhs.rows_mut(0, n).copy_from(&(-&at.gradient));
            rhs.rows_mut(n, m).copy_from(&(-&at.phi));
            if let Some(step) = lu.solve(&rhs) {
                let q_t = &*q + step.rows(0, n);
                let l_t = &*lambda + step.rows(n, m);
                let trial = Kkt::evaluate(cs, model, positions_m, w_k_m, &q_t, &l_t)?;
                if trial.merit_kkt() <= CHORD_CONTRACTION * at.merit_kkt() {
                    *q = q_t;
                    *lambda = l_t;
                    at = trial;
                    continue;
                }
            }
            *factorization = None;
        }
        let h = k_m_t_k_m + cs.hessian_sum(lambda).map_err(ModelError::from)?;
        let mu_0 = 1e-6 * h.diagonal().amax();
        let mut mu = 0.0;
        let mut dampings = 0;
        let step = loop {
            kkt.view_mut((0, 0), (n, n)).copy_from(&h);
            for i in 0..n {
                kkt[(i, i)] += mu;
            }
            kkt.view_mut((0, n), (n, m)).copy_from(&at.k.transpose());
            kkt.view_mut((n, 0), (m, n)).copy_from(&at.k);
            kkt.view_mut((n, n), (m, m)).fill(0.0);
            rhs.rows_mut(0, n).copy_from(&(-&at.gradient));
            rhs.rows_mut(n, m).copy_from(&(-&at.phi));
            let lu = kkt.clone().lu();
            let Some(step) = lu.solve(&rhs) else {
                return singular(it);
            };
            if mu == 0.0 {
                *factorization = Some(lu);
            }
            if !step.iter().all(|x| x.is_finite()) {
                return singular(it);
            }
            if !options.line_search {
                break step;
            }
            let dq = step.rows(0, n);
            let curvature = dq.dot(&(&h * dq)) + mu * dq.norm_squared();
            if curvature > 0.0 || dampings == MAX_DAMPINGS {
                break step;
            }
            mu = if mu == 0.0 { mu_0 } else { 10.0 * mu };
            dampings += 1;
        };
        let (dq, dl) = (step.rows(0, n), step.rows(n, m));
        if !options.line_search {
            *q += dq;
            *lambda += dl;
            at = Kkt::evaluate(cs, model, positions_m, w_k_m, q, lambda)?;
            continue;
        }
        nu = nu.max(1.1 * (&*lambda + dl).amax() + 1e-12);
        let merit = at.merit(nu);
        let slope = at.cost_gradient.dot(&dq) - nu * at.phi.lp_norm(1);
        let f_norm = at.merit_kkt();
        let mut alpha = 1.0;
        let mut halvings = 0;
        loop {
            let q_t = &*q + alpha * dq;
            let l_t = &*lambda + alpha * dl;
            let trial = Kkt::evaluate(cs, model, positions_m, w_k_m, &q_t, &l_t)?;
            let accept = trial.merit(nu) <= merit + ARMIJO * alpha * slope
                || (halvings == 0 && trial.merit_kkt() <= 0.25 * f_norm);
            if accept {
                *q = q_t;
                *lambda = l_t;
                at = trial;
                break;
            }
            if halvings == MAX_HALVINGS {
                return Ok(Newton {
                    iterations: it + 1,
                    converged: false,
                    singular: false,
                });
            }
            alpha *= 0.5;
            halvings += 1;
        }
    }
    Ok(Newton {
        iterations: options.max_iterations,
        converged: false,
        singular: false,
    })
}

#[cfg(test)]
pub(crate) mod tests;
