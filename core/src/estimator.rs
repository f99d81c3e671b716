//! The real-time estimator: one [`Sample`] in, one [`Estimate`] out, every sample, never
//! panicking.
//!
//! # One step
//! 1. **Validate the sample.** NaN/±∞ flexion or load, flexion outside the configured
//!    plausible range ([`Limits::flexion_min_rad`]..=[`Limits::flexion_max_rad`]), or a force or
//!    moment component beyond [`Limits::force_max_n`] / [`Limits::moment_max_nm`] reject it
//!    ([`EstimateStatus::Rejected`], wire status `SAMPLE_REJECTED`); nothing is solved.
//! 2. **Contact points** at the flexion, clamped to the trajectory's fitted range (flag
//!    `FLEXION_CLAMPED`); the muscle groups are evaluated at the same clamped angle.
//! 3. **Build the reduced QP** ([`ReducedModel::diagonal_problem`]), in place: the rows (lines
//!    of action, contact points, row norms) only when the clamped flexion differs bit-wise from
//!    the last sample's, the load terms (prior, right-hand sides) always, so the kept QP is bit
//!    for bit the one [`Estimator::diagonal_problem`] builds afresh.
//! 4. **Solve** with [`DualNewton`] (the QP's diagonal H, 3 equality rows and simple bounds),
//!    warm-started from the previous sample's multipliers, unless there are none (first sample,
//!    or the previous solve failed) or the input jumped since that sample by more than
//!    [`Limits::jump_flexion_rad`], [`Limits::jump_force_n`] or [`Limits::jump_moment_nm`] on
//!    any component: then cold. The solver falls back to a cold start when the warm start
//!    fails (flag `COLD_START` whenever the result did not come from the warm start).
//! 5. **The per-tick budget.** A solve stops at [`Limits::max_iterations`] steps
//!    ([`Limits::warm_max_iterations`] for the warm attempt): then the estimate carries the last
//!    good forces with status `MaxIterations` and flag `BUDGET_EXCEEDED`, and the next sample's
//!    solve resumes from the multipliers where this one stopped (a dual iterate is a valid start
//!    for any QP; on the same QP the resumed steps are the uncapped solve's, bit for bit).
//! 6. **On any other failure** the estimate carries the last good forces (zero before the
//!    first success), `held = true`, and the failing status; the next sample starts cold.
//!
//! # Determinism
//! The state is the kept QP, the last solved (or budget-stopped) input, its multipliers and the
//! last good estimate, all plain data: two estimators built from the same configuration and fed
//! the same samples give bit-identical estimates.
//!
//! # Worst case (measured)
//! - Stand-in model, grid of flexion 0–120° × axial force 0.5–4 BW × adduction moment −60..+10 N·m × flexion
//!   moment −60..+100 N·m (test `worst_case_iterations_over_a_grid`): 3750 of 3750 points solve;
//!   at most **5 steps cold** and **4 warm** (sweeping flexion in 1° steps), cap 100.
//! - JW on the emulated Cortex-M4F (`.ci/run`, the configuration calibrated on og3, stair and
//!   squat): og3 291 samples, og1 327, the two-leg squat 1637 and the stair ascent 312, at most
//!   3, 4, 3 and 4 steps; per step on average 4 190, 4 091, 3 937 and 4 224 instructions and at
//!   worst 9 680, 8 360, 7 080 and 10 360 (gates 10 000, 11 000 on the stair).
//! - Time on the host against clarabel and the active-set solver: `host/benches/estimator.rs`.
//!
//! # Size
//! `size_of::<DefaultEstimator>()` = **2064 bytes** on every target (checked at compile time
//! by [`DEFAULT_ESTIMATOR_BYTES`]), the kept QP (≈ 0.3 kB) among them; the solver holds only
//! its settings. A step puts the solver's two dual points and its line-search arrays (≈ 0.6
//! kB) on the stack.

use crate::config::{ConfigError, DeviceConfig, Limits};
use crate::contact::{ContactError, Trajectory};
use crate::qp::{DiagonalProblem, DualNewton, Problem, Start, Status};
use crate::reduced::{ModelError, ROWS, ReducedModel};
use crate::wire::{EstimateReport, estimate_flags, estimate_status};

pub use crate::reduced::Sample;

/// Number of muscle groups of the default model (the group set).
pub const DEFAULT_GROUPS: usize = crate::reduced::stand_in::GROUPS;

/// QP variables of the default model (`DEFAULT_GROUPS + 2`).
pub const DEFAULT_VARIABLES: usize = DEFAULT_GROUPS + 2;

/// The estimator of the default model.
pub type DefaultEstimator = Estimator<DEFAULT_GROUPS, DEFAULT_VARIABLES>;

/// The estimate of the default model.
pub type DefaultEstimate = Estimate<DEFAULT_GROUPS>;

/// Why a sample was rejected before the solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Flexion is NaN or infinite.
    NonFiniteFlexion,
    /// Flexion is outside the configured plausible range.
    FlexionOutOfRange,
    /// A force or moment component is NaN or infinite.
    NonFiniteLoad,
    /// A force component exceeds `force_max_n`.
    ForceOutOfRange,
    /// A moment component exceeds `moment_max_nm`.
    MomentOutOfRange,
}

/// Outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstimateStatus {
    /// The QP was built and solved with this status (`Solved` or a failure). A model that
    /// cannot build its QP (degenerate row) reports `NumericalError`.
    Qp(Status),
    /// The sample was rejected; nothing was solved.
    Rejected(Rejection),
}

/// The estimator's output for one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate<const K: usize> {
    /// Medial tibiofemoral contact force, compressive positive (N).
    pub medial_n: f32,
    /// Lateral tibiofemoral contact force, compressive positive (N).
    pub lateral_n: f32,
    /// `medial_n + lateral_n` (N).
    pub total_n: f32,
    /// Muscle group forces (N), in the model's group order.
    pub group_force_n: [f32; K],
    /// Outcome of this step.
    pub status: EstimateStatus,
    /// Solver iterations spent on this sample (0 when rejected).
    pub iterations: u16,
    /// How the solver started (`Cold` when nothing was solved).
    pub start: Start,
    /// The flexion was outside the trajectory's range and was clamped to it.
    pub flexion_clamped: bool,
    /// The forces are the last good estimate's, not this sample's (any status but `Solved`).
    pub held: bool,
    /// A load feature of the sample was outside the calibration range of the model's prior
    /// and was clamped to it ([`ReducedModel::calibrated_features`]); false when rejected.
    pub out_of_calibration: bool,
}

impl<const K: usize> Estimate<K> {
    /// All-zero forces, held, with `status` (the state before the first success).
    const fn initial(status: EstimateStatus) -> Self {
        Self {
            medial_n: 0.0,
            lateral_n: 0.0,
            total_n: 0.0,
            group_force_n: [0.0; K],
            status,
            iterations: 0,
            start: Start::Cold,
            flexion_clamped: false,
            held: true,
            out_of_calibration: false,
        }
    }

    /// Whether this sample's QP solved (the forces are this sample's).
    pub fn is_solved(&self) -> bool {
        self.status == EstimateStatus::Qp(Status::Solved)
    }

    /// The wire code of the status ([`estimate_status`]).
    pub fn status_code(&self) -> u8 {
        match self.status {
            EstimateStatus::Qp(s) => estimate_status::from_qp(s),
            EstimateStatus::Rejected(_) => estimate_status::SAMPLE_REJECTED,
        }
    }

    /// This estimate as the device reports it: forces, status code, iterations and flags.
    /// `seq` and `solve_cycles` are 0, for the firmware loop to fill in.
    pub fn report(&self) -> EstimateReport {
        EstimateReport {
            seq: 0,
            medial_n: self.medial_n,
            lateral_n: self.lateral_n,
            total_n: self.total_n,
            status: self.status_code(),
            iterations: self.iterations,
            solve_cycles: 0,
            flags: self.flags(),
        }
    }

    /// The wire flags the estimator knows about ([`estimate_flags`]): `FLEXION_CLAMPED`,
    /// `COLD_START` (set when a solve ran and did not finish from the warm start),
    /// `BUDGET_EXCEEDED` (the solve stopped at its iteration cap; it resumes next sample) and
    /// `OUT_OF_CALIBRATION` (the sample's load left the calibration range). `STALE` and
    /// `DEADLINE_MISSED` belong to the firmware loop, which ORs them in.
    pub fn flags(&self) -> u8 {
        let mut flags = 0;
        if self.flexion_clamped {
            flags |= estimate_flags::FLEXION_CLAMPED;
        }
        if matches!(self.status, EstimateStatus::Qp(_)) && self.start != Start::Warm {
            flags |= estimate_flags::COLD_START;
        }
        if self.status == EstimateStatus::Qp(Status::MaxIterations) {
            flags |= estimate_flags::BUDGET_EXCEEDED;
        }
        if self.out_of_calibration {
            flags |= estimate_flags::OUT_OF_CALIBRATION;
        }
        flags
    }
}

/// The estimator's whole state (a plain struct; size in the [module docs](self)).
///
/// `K` groups and `N = K + 2` QP variables (stable Rust cannot write `K + 2` in a type; a
/// compile-time assertion in [`Estimator::new`] ties them). Use [`DefaultEstimator`].
#[derive(Debug, Clone)]
pub struct Estimator<const K: usize, const N: usize> {
    model: ReducedModel<K>,
    trajectory: Trajectory,
    limits: Limits,
    solver: DualNewton<f32, N, ROWS>,
    /// The last sample's QP. Its rows are those of `rows_flexion_rad` (NaN: none yet).
    qp: DiagonalProblem<f32, N, ROWS>,
    /// The row scales `1/‖row‖` of those rows.
    row_scale: [f32; ROWS],
    /// The (clamped) flexion the rows were built at.
    rows_flexion_rad: f32,
    /// Multipliers of the last sample solved or stopped at the budget, and that sample.
    warm: Option<([f32; ROWS], Sample)>,
    /// The last estimate whose status was `Solved` (zeros before the first).
    last_good: Estimate<K>,
}

impl<const K: usize, const N: usize> Estimator<K, N> {
    /// An estimator for a configuration, which is validated first.
    pub fn new(config: &DeviceConfig<K>) -> Result<Self, ConfigError> {
        Self::check_config(config)?;
        Ok(Self::from_valid(config))
    }

    /// Builds the estimator for `config` in `slot`, or reconfigures the one already there, in
    /// place: on a device with 16 KiB of RAM a second estimator (a temporary moved into
    /// place) is RAM the loop does not have to spare. The configuration is validated first; if
    /// it is rejected `slot` is left exactly as it was (the old configuration stays active).
    /// Either way the result starts like [`new`](Self::new) (cold, no last good estimate).
    pub fn configure_in<'a>(
        slot: &'a mut Option<Self>,
        config: &DeviceConfig<K>,
    ) -> Result<&'a mut Self, ConfigError> {
        Self::check_config(config)?;
        Ok(match slot {
            Some(estimator) => {
                estimator.model = config.model;
                estimator.trajectory = config.trajectory;
                estimator.limits = config.limits;
                // Checked by `check_config`: cannot fail here.
                let _ = estimator.solver.set_settings(config.limits.settings());
                estimator.qp = blank(&config.model);
                estimator.rows_flexion_rad = f32::NAN;
                estimator.reset();
                estimator
            }
            None => slot.insert(Self::from_valid(config)),
        })
    }

    fn check_config(config: &DeviceConfig<K>) -> Result<(), ConfigError> {
        const { assert!(N == K + 2, "Estimator<K, N> needs N = K + 2") };
        config.validate()?;
        config
            .limits
            .settings()
            .validate()
            .map_err(|_| ConfigError::Limits(crate::config::LimitsError::Iterations))
    }

    /// The estimator of a configuration that passed [`check_config`](Self::check_config);
    /// infallible, so that it is written straight into its destination.
    fn from_valid(config: &DeviceConfig<K>) -> Self {
        Self {
            model: config.model,
            trajectory: config.trajectory,
            limits: config.limits,
            solver: DualNewton::with_valid_settings(config.limits.settings()),
            qp: blank(&config.model),
            row_scale: [1.0; ROWS],
            rows_flexion_rad: f32::NAN,
            warm: None,
            last_good: Estimate::initial(EstimateStatus::Qp(Status::Solved)),
        }
    }

    /// The limits in use.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Forgets the warm start and the last good estimate (as after [`new`](Self::new)).
    pub fn reset(&mut self) {
        self.warm = None;
        self.last_good = Estimate::initial(EstimateStatus::Qp(Status::Solved));
    }

    /// Steps 1–3 of the [module docs](self): the reduced QP of `sample` and whether its flexion
    /// was clamped, or why there is none (a rejection, or `Qp(NumericalError)` for a model that
    /// cannot build its QP). This is the QP [`step`](Self::step) solves (built afresh here,
    /// bit for bit what the step's kept rows give); benchmarks and host comparisons use it to
    /// solve the same sequence with other solvers.
    pub fn diagonal_problem(
        &self,
        sample: &Sample,
    ) -> Result<(DiagonalProblem<f32, N, ROWS>, bool), EstimateStatus> {
        self.check(sample).map_err(EstimateStatus::Rejected)?;
        let contact = self
            .trajectory
            .evaluate(sample.flexion_rad)
            .map_err(|e| match e {
                ContactError::NonFiniteFlexion => {
                    EstimateStatus::Rejected(Rejection::NonFiniteFlexion)
                }
                _ => EstimateStatus::Qp(Status::NumericalError),
            })?;
        let problem = self
            .model
            .diagonal_problem::<N>(&contact, sample)
            .map_err(|_| EstimateStatus::Qp(Status::NumericalError))?;
        Ok((problem, contact.clamped))
    }

    /// [`diagonal_problem`](Self::diagonal_problem) as a dense [`Problem`] (for the general
    /// solver and clarabel).
    pub fn problem(
        &self,
        sample: &Sample,
    ) -> Result<(Problem<f32, N, ROWS>, bool), EstimateStatus> {
        self.diagonal_problem(sample)
            .map(|(p, clamped)| (p.to_dense(), clamped))
    }

    /// One sample in, one estimate out (the steps of the [module docs](self)). Never panics.
    pub fn step(&mut self, sample: &Sample) -> Estimate<K> {
        if let Err(rejection) = self.check(sample) {
            return self.held(EstimateStatus::Rejected(rejection), 0, Start::Cold, false);
        }
        let (theta, clamped) = self.trajectory.clamp_flexion(sample.flexion_rad);
        let Ok(outside) = self.prepare(theta, sample) else {
            self.warm = None;
            let status = EstimateStatus::Qp(Status::NumericalError);
            return self.held(status, 0, Start::Cold, clamped);
        };
        let warm = match &self.warm {
            Some((y, previous)) if !self.jumped(previous, sample) => Some(y),
            _ => None,
        };
        let solution = self.solver.solve(&self.qp, warm);
        let iterations = u16::try_from(solution.iterations).unwrap_or(u16::MAX);
        match solution.status {
            Status::Solved => {}
            // The budget: hold, and resume from the iterate on the next sample.
            Status::MaxIterations => {
                self.warm = Some((solution.y, *sample));
                let s = EstimateStatus::Qp(Status::MaxIterations);
                return Estimate {
                    out_of_calibration: outside,
                    ..self.held(s, iterations, solution.start, clamped)
                };
            }
            status => {
                self.warm = None;
                return Estimate {
                    out_of_calibration: outside,
                    ..self.held(
                        EstimateStatus::Qp(status),
                        iterations,
                        solution.start,
                        clamped,
                    )
                };
            }
        }
        self.warm = Some((solution.y, *sample));
        let (medial_n, lateral_n, group_force_n) = self.model.forces(&solution.x);
        let estimate = Estimate {
            medial_n,
            lateral_n,
            total_n: medial_n + lateral_n,
            group_force_n,
            status: EstimateStatus::Qp(Status::Solved),
            iterations,
            start: solution.start,
            flexion_clamped: clamped,
            held: false,
            out_of_calibration: outside,
        };
        self.last_good = estimate;
        estimate
    }

    /// Writes `sample`'s QP into `self.qp` at the clamped flexion `theta`: the rows only when
    /// `theta` differs from the one they were built at (bit for bit: kept rows are the ones a
    /// rebuild would give), the load terms always. Returns whether the sample's load left the
    /// calibration range.
    fn prepare(&mut self, theta: f32, sample: &Sample) -> Result<bool, ModelError> {
        if theta.to_bits() != self.rows_flexion_rad.to_bits() {
            // Invalid until written whole.
            self.rows_flexion_rad = f32::NAN;
            let medial = self.trajectory.medial_tibia.sample(theta).position_m;
            let lateral = self.trajectory.lateral_tibia.sample(theta).position_m;
            self.row_scale = self
                .model
                .write_rows(&mut self.qp, theta, &medial, &lateral)?;
            self.rows_flexion_rad = theta;
        }
        self.model.write_load(&mut self.qp, &self.row_scale, sample)
    }

    /// The last good forces with this step's outcome.
    fn held(
        &self,
        status: EstimateStatus,
        iterations: u16,
        start: Start,
        flexion_clamped: bool,
    ) -> Estimate<K> {
        Estimate {
            status,
            iterations,
            start,
            flexion_clamped,
            held: true,
            out_of_calibration: false,
            ..self.last_good
        }
    }

    fn check(&self, s: &Sample) -> Result<(), Rejection> {
        let l = &self.limits;
        if !s.flexion_rad.is_finite() {
            return Err(Rejection::NonFiniteFlexion);
        }
        if !(s.flexion_rad >= l.flexion_min_rad && s.flexion_rad <= l.flexion_max_rad) {
            return Err(Rejection::FlexionOutOfRange);
        }
        if !s.force_n.iter().chain(&s.moment_nm).all(|v| v.is_finite()) {
            return Err(Rejection::NonFiniteLoad);
        }
        if !s.force_n.iter().all(|v| v.abs() <= l.force_max_n) {
            return Err(Rejection::ForceOutOfRange);
        }
        if !s.moment_nm.iter().all(|v| v.abs() <= l.moment_max_nm) {
            return Err(Rejection::MomentOutOfRange);
        }
        Ok(())
    }

    /// Whether the input moved more than a jump threshold since `previous`.
    fn jumped(&self, previous: &Sample, s: &Sample) -> bool {
        let l = &self.limits;
        let far = |a: &[f32; 3], b: &[f32; 3], limit: f32| {
            a.iter().zip(b).any(|(x, y)| (x - y).abs() > limit)
        };
        (s.flexion_rad - previous.flexion_rad).abs() > l.jump_flexion_rad
            || far(&s.force_n, &previous.force_n, l.jump_force_n)
            || far(&s.moment_nm, &previous.moment_nm, l.jump_moment_nm)
    }
}

/// The model's QP with no rows yet ([`ReducedModel::blank_problem`]; `N = K + 2` is checked at
/// compile time by [`Estimator::new`], so the fallback is never taken).
fn blank<const K: usize, const N: usize>(model: &ReducedModel<K>) -> DiagonalProblem<f32, N, ROWS> {
    model
        .blank_problem()
        .unwrap_or_else(|_| DiagonalProblem::new([1.0; N], [0.0; N]))
}

impl DefaultEstimator {
    /// [`step`](Estimator::step) of the default model as a non-generic function, so that it is
    /// compiled here, with genu-core's optimisation level: a firmware whose own crates are
    /// optimised for size (generic code is compiled in the crate that instantiates it) calls
    /// this and keeps the fast solver.
    #[inline(never)]
    pub fn step_default(&mut self, sample: &Sample) -> DefaultEstimate {
        self.step(sample)
    }
}

/// Bytes of the default estimator's state.
pub const DEFAULT_ESTIMATOR_BYTES: usize = core::mem::size_of::<DefaultEstimator>();

const _: () = assert!(
    DEFAULT_ESTIMATOR_BYTES == 2064,
    "DefaultEstimator changed size: update the docs"
);

#[cfg(test)]
mod tests;
