//! The reduced knee model: K muscle groups and the two tibiofemoral contact forces balance the
//! measured knee load, as one small QP per sample.
//!
//! # Inputs (per sample)
//! - Knee flexion `θ` (rad, positive in flexion; [`crate::contact`] conventions).
//! - The intersegmental load on the shank at the knee, in the tibia frame (X anterior,
//!   Y proximal, Z lateral for a right knee): the force `F` exerted on the shank by the thigh
//!   side and its moment `M` about the tibia-frame origin (inverse dynamics on the host, the
//!   orthosis's sensors on a device). In stance `F_y < 0` (the thigh pushes the shank down);
//!   `M_z > 0` extends the knee, `M_x > 0` adducts the tibia (its distal end moves medially).
//!
//! # Unknowns
//! - `f_j ∈ [0, f_max,j]`, the force of muscle group j, acting on the tibia at the point
//!   `r_j(θ)` along the unit direction `d_j(θ)` (towards the femur). Both are cubics of θ
//!   ([`PointPath`]); the direction is normalised on evaluation, so the fitted cubic needs only
//!   to point the right way.
//! - `N_m, N_l ≥ 0`, the medial and lateral normal contact forces, compressive positive. The
//!   femur pushes the tibia along `−Y` (the tibial proximo-distal axis) at the tibial contact
//!   points `c_m(θ)`, `c_l(θ)` of the [`Trajectory`].
//!
//! # Equalities
//! What the thigh side exerts on the shank is the muscles plus the contacts, so
//! ```text
//! axial force      Σ f_j d_j,y                 − N_m          − N_l          = F_y
//! adduction moment Σ f_j (r_j × d_j)_x         + N_m c_m,z    + N_l c_l,z    = M_x
//! flexion moment   Σ f_j (r_j × d_j)_z         − N_m c_m,x    − N_l c_l,x    = M_z
//! ```
//! (the moment of `−N e_y` at `c` is `(N c_z, 0, −N c_x)`). **Shear (`F_x`, `F_z`) and axial
//! rotation (`M_y`) are left to the passive structures** (ligaments, menisci, capsule): they are
//! not balanced, and the estimator does not use them except to validate the sample.
//!
//! # Objective
//! ```text
//! minimise ½ Σ ((f_j − f̂_j) / f_max,j)² + ½ w ((N_m / W)² + (N_l / W)²)
//! ```
//! with `W` the body weight and `w` = [`DEFAULT_CONTACT_WEIGHT`] = 1e-3 unless configured: the
//! contact-force weight of the real-time QP study in the project's notes (realtime-qp.md §3.1,
//! `Σ a_i² + 1e-3 (c_M² + c_L²)` in body weights). It only makes the problem strictly convex:
//! with three equalities and two contact unknowns the contacts are nearly determined by the
//! muscles, and the stress term picks the muscles.
//!
//! `f̂_j` is the **group-force prior**: with it zero (no prior) the stress term is
//! ½Σ(f/f_max)² (Crowninshield & Brand 1981 with power 2, as OpenSim's static optimisation).
//! With a prior the QP picks the group forces closest to `f̂` that balance the knee.
//!
//! ## The group-force prior
//! ```text
//! f̂_j = clamp(c_j · φ, 0, a_max f_max,j),   φ = [1, F/W, M/W]   (PRIOR_TERMS = 7)
//! ```
//! (`F/W` the sample's three force components in body weights, `M/W` its three moments in
//! BW·m, tibia frame; [`prior_features`]). Flexion terms (θ, θ², θ³) were tried and left out:
//! on JW og3 they fit the full model a little closer in-sample but extrapolate to unseen stance
//! phases far worse (about 2 BW lateral), and their 120 B per configuration copy broke the
//! device's RAM budget.
//! Why: in the full model the biarticular groups (TFL/ITB above all, also the hamstrings,
//! rectus femoris and gastrocnemii) carry force that the hip or the ankle needs, e.g. the hip
//! abduction moment drives TFL, which loads the lateral compartment. A knee-only objective cannot
//! see that demand. Quasi-statically the hip and ankle loads are the knee load transported
//! along the thigh or the foot (`M_hip ≈ M_knee + r × F`, `r` a function of flexion), so a
//! linear map of (load, flexion) carries that demand; the QP still enforces the knee
//! equilibrium exactly, and the bounds. The host fits `c_j` by least squares to the **full
//! model's** group forces (`genu reduce`; never to measured forces). The clamp keeps a prior
//! extrapolated beyond its fitted inputs within the group's bounds.
//!
//! ## Out of the calibrated range
//! The prior is a fit over the calibration set's samples; beyond them a linear map has no
//! support and extrapolates without limit. So each load feature is **clamped to the range it
//! took over the calibration set** ([`ReducedModel::load_min`], [`ReducedModel::load_max`])
//! before the prior is evaluated ([`ReducedModel::calibrated_features`]), and the estimate says
//! when a sample left that range (wire flag `OUT_OF_CALIBRATION`). Only the prior is clamped:
//! the balance equations see the sample's own load, so the estimate still balances the knee,
//! with a prior no larger than the calibration set's; the contacts stay within
//! `Σ_j a_max f_max,j + |F_y|` in axial sum. A model without a calibration set has the range
//! ±[`LOAD_FEATURE_LIMIT`], which no accepted sample leaves.
//!
//! The upper bound of each group is `a_max f_max,j` ([`ReducedModel::activation_max`]): 1 is
//! the classic `f ≤ f_max`; a model fitted to a static optimisation without upper bounds (the
//! full model's default) needs more, or it cannot carry the force the full model gives a group
//! beyond its `f_max` (TFL on JW og3: up to 2.8 `f_max`). **A model with every prior
//! coefficient zero and `a_max = 1` is exactly the objective and bounds of format version 1.**
//!
//! # The QP
//! Variables are scaled to O(1), as the solver's absolute tolerances assume: activations
//! `a_j = f_j / f_max,j ∈ [0, 1]` first, then `n_m = N_m / W`, `n_l = N_l / W ≥ 0` (no upper
//! bound). Dividing each equation by `W` and then by the norm of its row gives three unit-norm
//! rows. So [`ReducedModel::problem`] builds a [`Problem<f32, N, 3>`](Problem) with
//! `N = K + 2`, `H = diag(1, …, 1, w, w)`, `f = (−f̂_1/f_max,1, …, −f̂_K/f_max,K, 0, 0)` (the
//! expansion of the prior's square, its constant dropped) and `0 ≤ a_j ≤ a_max`; with no prior
//! `f = 0`. The f64 twin for host comparisons is
//! `Problem::cast`. (`N` is a second const parameter because stable Rust cannot write `K + 2`
//! in a generic type; a compile-time assertion ties them.)
//!
//! # Validation
//! [`ReducedModel::validate`] is the gate the device configuration loader calls: finite
//! parameters in range, each direction of length 0.5–1.5 and each tibial point within
//! ±[`POINT_LIMIT_M`] over the trajectory's range, and the lateral contact point at least
//! [`MIN_CONTACT_SPACING_M`] lateral of the medial one (otherwise the adduction row degenerates).
//!
//! [`STAND_IN`](stand_in) holds a literature stand-in model for tests and benchmarks until the
//! host fits one from the full model.

pub mod stand_in;

use core::fmt;

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use crate::contact::{ContactPoints, PointPath, Trajectory};
use crate::qp::{DiagonalProblem, Problem, Real};

/// Number of equality rows of the reduced QP (axial force, adduction and flexion moments).
pub const ROWS: usize = 3;

/// Default weight `w` of the contact forces in the objective (body-weight units; see the module
/// docs for its source).
pub const DEFAULT_CONTACT_WEIGHT: f32 = 1e-3;

/// Tibial points must stay within ±0.3 m of the tibia-frame origin on every axis (a muscle's
/// crossing piece is near the knee; farther is a unit or frame mistake).
pub const POINT_LIMIT_M: f32 = 0.3;

/// The lateral tibial contact point must be at least 10 mm lateral of the medial one (real
/// knees: 35–50 mm; Winby et al. 2009 use 40 mm).
pub const MIN_CONTACT_SPACING_M: f32 = 0.010;

/// Accepted body weights: 100–5000 N (about 10–510 kg).
pub const BODY_WEIGHT_RANGE_N: (f32, f32) = (100.0, 5000.0);

/// Largest accepted group strength, 20 kN (gait2392's vasti pool 4.5 kN).
pub const F_MAX_LIMIT_N: f32 = 20_000.0;

/// Number of terms of a group's force prior (the features of [`prior_features`]).
pub const PRIOR_TERMS: usize = 7;

/// Largest accepted `|c|` of a prior coefficient (N per feature unit): beyond it a fit is
/// broken (gait2392 groups pool at most 4.5 kN, features are O(1)).
pub const PRIOR_COEFFICIENT_LIMIT_N: f32 = 1e6;

/// Number of load features of [`prior_features`] (all but the constant): the ones clamped to
/// the calibration range ([`ReducedModel::load_min`], [`ReducedModel::load_max`]).
pub const LOAD_FEATURES: usize = PRIOR_TERMS - 1;

/// Largest accepted `|bound|` of the calibration range (BW, BW·m), and the range of a model
/// that was not calibrated ([`UNCALIBRATED_MIN`], [`UNCALIBRATED_MAX`]): no accepted sample
/// reaches it (a force of 1e5 N, [`crate::config::Limits`]' largest, on the lightest body
/// weight, 100 N, is 1000 BW).
pub const LOAD_FEATURE_LIMIT: f32 = 1000.0;

/// Lower calibration bounds of a model without a calibration set.
pub const UNCALIBRATED_MIN: [f32; LOAD_FEATURES] = [-LOAD_FEATURE_LIMIT; LOAD_FEATURES];

/// Upper calibration bounds of a model without a calibration set.
pub const UNCALIBRATED_MAX: [f32; LOAD_FEATURES] = [LOAD_FEATURE_LIMIT; LOAD_FEATURES];

/// Accepted range of [`ReducedModel::activation_max`].
pub const ACTIVATION_MAX_RANGE: (f32, f32) = (1.0, 100.0);

/// Flexion samples (evenly spaced over the range, ends included) at which direction lengths and
/// the contact spacing are checked.
const CHECK_POINTS: usize = 33;

/// One input sample of the reduced model (conventions in the [module docs](self)): what the
/// host's stream files hold, what `Message::Sample` carries ([`crate::wire`]) and what the
/// estimator steps on.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, MaxSize)]
pub struct Sample {
    /// Knee flexion (rad, positive in flexion).
    pub flexion_rad: f32,
    /// Force on the shank at the knee exerted by the thigh side, tibia frame (N).
    pub force_n: [f32; 3],
    /// Moment of that load about the tibia-frame origin, tibia frame (N·m).
    pub moment_nm: [f32; 3],
}

/// One muscle group of the reduced model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MuscleGroup {
    /// Strength: the pooled maximum isometric force of the member muscles (N).
    pub f_max_n: f32,
    /// Line of action on the tibia, towards the femur (dimensionless cubics of flexion,
    /// normalised on evaluation), tibia frame.
    pub direction: PointPath,
    /// Point of the tibia where the group acts (m, cubics of flexion), tibia frame.
    pub tibial_point_m: PointPath,
    /// Coefficients of the group-force prior (N per unit of each [`prior_features`] term);
    /// all zero: no prior (module docs).
    pub prior_n: [f32; PRIOR_TERMS],
}

/// The reduced knee model: K muscle groups, the subject's body weight, the contact weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedModel<const K: usize> {
    /// The muscle groups; group j is QP variable j.
    pub groups: [MuscleGroup; K],
    /// Body weight `W` (N): the force scale of the QP (contact variables in body weights).
    pub body_weight_n: f32,
    /// Weight `w` of the contact forces in the objective (dimensionless, body weights).
    pub contact_weight: f32,
    /// Upper bound of every group's activation `f_j / f_max,j` (1: `f ≤ f_max`; module docs).
    pub activation_max: f32,
    /// Lowest value of each load feature (`prior_features[1..]`: `F/W` in BW, `M/W` in BW·m)
    /// over the calibration set; [`UNCALIBRATED_MIN`] without one (module docs, *Out of the
    /// calibrated range*).
    pub load_min: [f32; LOAD_FEATURES],
    /// Highest value of each load feature over the calibration set; [`UNCALIBRATED_MAX`]
    /// without one.
    pub load_max: [f32; LOAD_FEATURES],
}

/// The prior's features of a sample: `[1, F_x/W, F_y/W, F_z/W, M_x/W, M_y/W, M_z/W]` (BW,
/// BW·m). The host fits with the same function, so device and fit see the same numbers.
pub fn prior_features(sample: &Sample, body_weight_n: f32) -> [f32; PRIOR_TERMS] {
    let inv_w = 1.0 / body_weight_n;
    let [fx, fy, fz] = sample.force_n.map(|v| v * inv_w);
    let [mx, my, mz] = sample.moment_nm.map(|v| v * inv_w);
    [1.0, fx, fy, fz, mx, my, mz]
}

/// Why a reduced model was rejected or could not be evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelError {
    /// `N` is not `K + 2` (only reachable by calling [`ReducedModel::problem`] wrongly at run
    /// time through a generic caller; concrete callers fail to compile).
    WrongSize,
    /// Body weight NaN or outside [`BODY_WEIGHT_RANGE_N`].
    BodyWeight,
    /// Contact weight NaN or outside `1e-6..=1`.
    ContactWeight,
    /// Activation bound NaN or outside [`ACTIVATION_MAX_RANGE`].
    ActivationMax,
    /// A calibration bound is NaN, beyond ±[`LOAD_FEATURE_LIMIT`], or a lower bound exceeds
    /// its upper one.
    CalibrationRange {
        /// Load feature index (0–5: `F_x/W` … `M_z/W`).
        feature: u8,
    },
    /// A prior coefficient of a group is NaN, infinite or beyond
    /// ±[`PRIOR_COEFFICIENT_LIMIT_N`].
    Prior {
        /// Group index.
        group: u8,
    },
    /// A group's `f_max_n` is not in `(0, F_MAX_LIMIT_N]`.
    Strength {
        /// Group index.
        group: u8,
    },
    /// A coefficient of a group's direction or point is NaN or infinite.
    NonFiniteCoefficient {
        /// Group index.
        group: u8,
    },
    /// A group's direction is shorter than 0.5 or longer than 1.5 somewhere in the range (or
    /// degenerate at evaluation).
    DirectionLength {
        /// Group index.
        group: u8,
    },
    /// A group's tibial point leaves ±[`POINT_LIMIT_M`] somewhere in the range.
    PointOutsideBox {
        /// Group index.
        group: u8,
    },
    /// The lateral contact point is less than [`MIN_CONTACT_SPACING_M`] lateral of the medial
    /// one somewhere in the range.
    ContactSpacing,
    /// A row of the QP came out NaN or infinite (non-finite loads, or a model that
    /// [`ReducedModel::validate`] rejects).
    DegenerateRow,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::WrongSize => f.write_str("reduced model: QP size is not K + 2"),
            Self::BodyWeight => f.write_str("reduced model: body weight outside 100–5000 N"),
            Self::ContactWeight => f.write_str("reduced model: contact weight outside 1e-6..1"),
            Self::ActivationMax => f.write_str("reduced model: activation bound outside 1..100"),
            Self::CalibrationRange { feature } => write!(
                f,
                "reduced model: calibration range of load feature {feature} is NaN, beyond ±1000, or empty"
            ),
            Self::Prior { group } => write!(
                f,
                "reduced model: group {group} has a prior coefficient that is NaN, infinite or beyond ±1e6 N"
            ),
            Self::Strength { group } => {
                write!(f, "reduced model: group {group} f_max outside (0, 20 kN]")
            }
            Self::NonFiniteCoefficient { group } => {
                write!(
                    f,
                    "reduced model: group {group} has a NaN or infinite coefficient"
                )
            }
            Self::DirectionLength { group } => write!(
                f,
                "reduced model: group {group} direction length outside 0.5–1.5 in the range"
            ),
            Self::PointOutsideBox { group } => write!(
                f,
                "reduced model: group {group} tibial point beyond ±0.3 m in the range"
            ),
            Self::ContactSpacing => f.write_str(
                "reduced model: lateral contact point less than 10 mm lateral of the medial one",
            ),
            Self::DegenerateRow => f.write_str("reduced model: a QP row is NaN or infinite"),
        }
    }
}

impl core::error::Error for ModelError {}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(v: [f32; 3]) -> f32 {
    crate::qp::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
}

#[allow(clippy::cast_possible_truncation)] // K ≤ 255 is asserted where groups are indexed
fn group_index(j: usize) -> u8 {
    j as u8
}

impl<const K: usize> ReducedModel<K> {
    /// Index of `n_m` (medial contact, body weights) in the QP variables.
    pub const MEDIAL: usize = K;
    /// Index of `n_l` (lateral contact, body weights) in the QP variables.
    pub const LATERAL: usize = K + 1;

    /// The QP of one sample as the dense `Problem<f32, N, 3>` with `N = K + 2` (the
    /// [`diagonal_problem`](Self::diagonal_problem) with `H = diag(h)` and equal row sides),
    /// for the general solver and host comparisons.
    pub fn problem<const N: usize>(
        &self,
        contact: &ContactPoints,
        sample: &Sample,
    ) -> Result<Problem<f32, N, ROWS>, ModelError> {
        Ok(self.diagonal_problem(contact, sample)?.to_dense())
    }

    /// The QP of one sample, `DiagonalProblem<f32, N, 3>` with `N = K + 2` (see the module
    /// docs): [`blank_problem`](Self::blank_problem), then [`write_rows`](Self::write_rows) at
    /// the contact points' flexion and [`write_load`](Self::write_load).
    ///
    /// `contact` are the trajectory's points at the (clamped) flexion; the groups are evaluated
    /// at `contact.flexion_rad` too, so the whole model sees one angle. The sample's flexion is
    /// not read. Never panics; [`ModelError::DegenerateRow`] for NaN/∞ loads or a model that
    /// [`validate`](Self::validate) would reject.
    pub fn diagonal_problem<const N: usize>(
        &self,
        contact: &ContactPoints,
        sample: &Sample,
    ) -> Result<DiagonalProblem<f32, N, ROWS>, ModelError> {
        let mut p = self.blank_problem()?;
        let scale = self.write_rows(
            &mut p,
            contact.flexion_rad,
            &contact.medial_tibia.position_m,
            &contact.lateral_tibia.position_m,
        )?;
        self.write_load(&mut p, &scale, sample)?;
        Ok(p)
    }

    /// The part of the QP that depends on the model alone: `h = (1, …, 1, w, w)`, the bounds
    /// `0 ≤ a_j ≤ a_max` and `n_m, n_l ≥ 0`; rows, `f` and `b` zero.
    pub fn blank_problem<const N: usize>(
        &self,
    ) -> Result<DiagonalProblem<f32, N, ROWS>, ModelError> {
        if N != K + 2 {
            return Err(ModelError::WrongSize);
        }
        let h: [f32; N] = core::array::from_fn(|i| if i < K { 1.0 } else { self.contact_weight });
        let mut p = DiagonalProblem::new(h, [0.0; N]);
        for j in 0..N {
            let upper = if j < K {
                self.activation_max
            } else {
                f32::UNBOUNDED
            };
            p.set_bounds(j, 0.0, upper);
        }
        Ok(p)
    }

    /// The part of the QP that depends on flexion alone: the three equality rows at
    /// `flexion_rad` (the groups' lines of action, and the tibial contact points `medial_m` and
    /// `lateral_m` there), each divided by its norm, written into `p.A`. Returns the row scales
    /// `1/‖row‖` that [`write_load`](Self::write_load) applies to the right-hand sides.
    #[allow(non_snake_case)]
    pub fn write_rows<const N: usize>(
        &self,
        p: &mut DiagonalProblem<f32, N, ROWS>,
        flexion_rad: f32,
        medial_m: &[f32; 3],
        lateral_m: &[f32; 3],
    ) -> Result<[f32; ROWS], ModelError> {
        if N != K + 2 {
            return Err(ModelError::WrongSize);
        }
        let theta = flexion_rad;
        let inv_w = 1.0 / self.body_weight_n;
        for (j, group) in self.groups.iter().enumerate() {
            let d_raw = group.direction.sample(theta).position_m;
            let len = norm(d_raw);
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as degenerate
            if !(len > 1e-3) {
                return Err(ModelError::DirectionLength {
                    group: group_index(j),
                });
            }
            let d = d_raw.map(|v| v / len);
            let r = group.tibial_point_m.sample(theta).position_m;
            let m = cross(r, d);
            let scale = group.f_max_n * inv_w;
            let column = [d[1] * scale, m[0] * scale, m[2] * scale];
            for (row, value) in p.A.iter_mut().zip(column) {
                if let Some(slot) = row.get_mut(j) {
                    *slot = value;
                }
            }
        }
        let (cm, cl) = (medial_m, lateral_m);
        let contact_columns = [[-1.0, -1.0], [cm[2], cl[2]], [-cm[0], -cl[0]]];
        let mut scales = [1.0f32; ROWS];
        for ((row, [med, lat]), scale) in p.A.iter_mut().zip(contact_columns).zip(&mut scales) {
            if let Some(slot) = row.get_mut(K) {
                *slot = med;
            }
            if let Some(slot) = row.get_mut(K + 1) {
                *slot = lat;
            }
            let len = crate::qp::sqrtf(row.iter().map(|v| v * v).sum());
            if !len.is_finite() {
                return Err(ModelError::DegenerateRow);
            }
            // A zero row (nothing acts about that axis) stays as it is: the solver keeps a
            // consistent one out (b = 0) and reports an inconsistent one as infeasible.
            let s = if len > 0.0 { 1.0 / len } else { 1.0 };
            for v in row.iter_mut() {
                *v *= s;
            }
            *scale = s;
        }
        Ok(scales)
    }

    /// The part of the QP that depends on the sample's load: the prior in `f` (of the
    /// [`calibrated_features`](Self::calibrated_features)) and the balance right-hand sides `b`
    /// (the load over `W`, unclamped, times the row scales of [`write_rows`](Self::write_rows)).
    /// Returns whether the sample left the calibrated range. [`ModelError::DegenerateRow`] for
    /// a NaN/∞ load.
    pub fn write_load<const N: usize>(
        &self,
        p: &mut DiagonalProblem<f32, N, ROWS>,
        row_scale: &[f32; ROWS],
        sample: &Sample,
    ) -> Result<bool, ModelError> {
        let inv_w = 1.0 / self.body_weight_n;
        let (features, outside) = self.calibrated_features(sample);
        for (slot, group) in p.f.iter_mut().zip(&self.groups) {
            // `0 − a`, not `−a`: no prior gives +0, bit for bit the format-1 problem.
            *slot = 0.0 - self.prior_activation(group, &features);
        }
        let b_raw = [
            sample.force_n[1] * inv_w,
            sample.moment_nm[0] * inv_w,
            sample.moment_nm[2] * inv_w,
        ];
        for ((b, raw), &s) in p.b.iter_mut().zip(b_raw).zip(row_scale) {
            if !raw.is_finite() {
                return Err(ModelError::DegenerateRow);
            }
            *b = raw * s;
        }
        Ok(outside)
    }

    /// The prior's features of `sample` ([`prior_features`]) with each load feature clamped to
    /// the calibration range [`load_min`](Self::load_min)..=[`load_max`](Self::load_max), and
    /// whether any was outside it (NaN counts as outside and becomes the lower bound).
    pub fn calibrated_features(&self, sample: &Sample) -> ([f32; PRIOR_TERMS], bool) {
        let mut features = prior_features(sample, self.body_weight_n);
        let mut outside = false;
        for ((x, &lo), &hi) in features
            .iter_mut()
            .skip(1)
            .zip(&self.load_min)
            .zip(&self.load_max)
        {
            // Comparisons rather than `clamp` (a library call on the Cortex-M4F, and it keeps NaN).
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as outside
            if *x > hi {
                *x = hi;
                outside = true;
            } else if !(*x >= lo) {
                *x = lo;
                outside = true;
            }
        }
        (features, outside)
    }

    /// The prior activation `f̂_j / f_max,j` of `group` for `features` ([`prior_features`]),
    /// clamped to `[0, activation_max]` (module docs). Zero coefficients give exactly 0; NaN
    /// features (never reached: the estimator rejects non-finite samples) give 0.
    pub fn prior_activation(&self, group: &MuscleGroup, features: &[f32; PRIOR_TERMS]) -> f32 {
        let force: f32 = group.prior_n.iter().zip(features).map(|(c, x)| c * x).sum();
        let a = force / group.f_max_n;
        // Comparisons rather than `max`/`min`, which are library calls on the Cortex-M4F; the
        // same values (NaN becomes 0, −0 stays −0).
        let a = if a >= 0.0 { a } else { 0.0 };
        if a < self.activation_max {
            a
        } else {
            self.activation_max
        }
    }

    /// Contact forces (N) and group forces (N) from a QP solution `x` (activations and body
    /// weights): `(medial_n, lateral_n, group_force_n)`.
    pub fn forces<T: Real, const N: usize>(&self, x: &[T; N]) -> (f32, f32, [f32; K]) {
        #[allow(clippy::cast_possible_truncation)] // reporting in the device's precision
        let get = |i: usize| x.get(i).map_or(0.0, |v| v.to_f64() as f32);
        let w = self.body_weight_n;
        let mut groups = [0.0f32; K];
        for (j, (g, out)) in self.groups.iter().zip(groups.iter_mut()).enumerate() {
            *out = get(j) * g.f_max_n;
        }
        (get(K) * w, get(K + 1) * w, groups)
    }

    /// Checks the model against the trajectory it will be evaluated with (see the module
    /// docs); the first problem found is returned. The trajectory itself is checked by
    /// [`Trajectory::validate`], which should pass first.
    pub fn validate(&self, trajectory: &Trajectory) -> Result<(), ModelError> {
        const {
            assert!(K <= u8::MAX as usize, "group indices are u8");
        }
        let (lo_w, hi_w) = BODY_WEIGHT_RANGE_N;
        if !(self.body_weight_n >= lo_w && self.body_weight_n <= hi_w) {
            return Err(ModelError::BodyWeight);
        }
        if !(self.contact_weight >= 1e-6 && self.contact_weight <= 1.0) {
            return Err(ModelError::ContactWeight);
        }
        let (lo_a, hi_a) = ACTIVATION_MAX_RANGE;
        if !(self.activation_max >= lo_a && self.activation_max <= hi_a) {
            return Err(ModelError::ActivationMax);
        }
        for (k, (&lo, &hi)) in self.load_min.iter().zip(&self.load_max).enumerate() {
            let limit = LOAD_FEATURE_LIMIT;
            if !(lo >= -limit && hi <= limit && lo <= hi) {
                #[allow(clippy::cast_possible_truncation)] // k < LOAD_FEATURES = 6
                return Err(ModelError::CalibrationRange { feature: k as u8 });
            }
        }
        let (lo, hi) = (trajectory.flexion_min_rad, trajectory.flexion_max_rad);
        for (j, g) in self.groups.iter().enumerate() {
            let group = group_index(j);
            if !(g.f_max_n > 0.0 && g.f_max_n <= F_MAX_LIMIT_N) {
                return Err(ModelError::Strength { group });
            }
            let cubics = g
                .direction
                .cubics()
                .into_iter()
                .chain(g.tibial_point_m.cubics());
            if !cubics.into_iter().all(|c| c.is_finite()) {
                return Err(ModelError::NonFiniteCoefficient { group });
            }
            if !g
                .prior_n
                .iter()
                .all(|c| c.abs() <= PRIOR_COEFFICIENT_LIMIT_N)
            {
                return Err(ModelError::Prior { group });
            }
            for c in g.tibial_point_m.cubics() {
                #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN is out of the box
                if !(c.max_abs_on(lo, hi) <= POINT_LIMIT_M) {
                    return Err(ModelError::PointOutsideBox { group });
                }
            }
            for theta in check_grid(lo, hi) {
                let len = norm(g.direction.sample(theta).position_m);
                if !(0.5..=1.5).contains(&len) {
                    return Err(ModelError::DirectionLength { group });
                }
            }
        }
        for theta in check_grid(lo, hi) {
            let spacing =
                trajectory.lateral_tibia.z.value(theta) - trajectory.medial_tibia.z.value(theta);
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN fails
            if !(spacing >= MIN_CONTACT_SPACING_M) {
                return Err(ModelError::ContactSpacing);
            }
        }
        Ok(())
    }
}

/// `CHECK_POINTS` flexions from `lo` to `hi`, ends included.
fn check_grid(lo: f32, hi: f32) -> impl Iterator<Item = f32> {
    #[allow(clippy::cast_precision_loss)] // small integers
    (0..CHECK_POINTS).map(move |i| {
        let t = i as f32 / (CHECK_POINTS - 1) as f32;
        lo + (hi - lo) * t
    })
}

#[cfg(test)]
mod tests;
