//! Fitting the device's reduced knee model ([`genu_core::reduced`]) from the full gait2392
//! muscle model on a subject's segments.
//!
//! # Tour
//! - The leg ([`Leg`], [`crate::msk::leg`]): gait2392's units on the subject's segments, posed
//!   at each sampled flexion ([`Leg::pose_at`]).
//! - [`crossing_line`]: the piece of a unit's path that crosses the knee, in the tibia frame.
//! - [`reduce`]: the groups ([`DEFAULT_GROUPS`]), pooled strengths and lines of action sampled
//!   over [`FLEXION_MAX_DEG`] and fitted with cubics; [`Reduction::config`] turns it into the
//!   device configuration.
//!
//! # Frames and signs
//! The tibia frame is the shank SCS ([`crate::msk::reference`]): origin at the knee centre
//! (shank `r_P`), X anterior, Y proximal, Z to the subject's right, which is lateral for a right
//! knee; the contact trajectory is expressed in the same frame ([`crate::msk::model`]). For a
//! left leg every z is negated, so the result is in the right-knee convention of
//! [`genu_core::contact`]. Metres; flexion `θ` in radians, positive in flexion.
//!
//! # Lines of action
//! For each member unit at each sampled θ, the crossing piece is the first piece of the active
//! path from a pelvis or thigh point `p_f` to a shank or foot point `p_t`. Its direction is
//! `d = (p_f − p_t)/|p_f − p_t|` (towards the femur, as [`genu_core::reduced::MuscleGroup`]
//! wants) and its tibial point is `p_t` when that point is on the shank; for the gastrocnemii
//! (femur → calcaneus) it is where the line crosses the plane `y = 0` of the tibia frame (the
//! moment `r × d` is the same at any point of the line).
//!
//! # Pooling and fit
//! Group `g` pools its members `i` with weights `w_i`: `d_g = normalise(Σ w_i d_i)`,
//! `r_g = Σ w_i r_i / Σ w_i`, at every θ. [`Weighting::Given`] takes per-unit weights:
//! `genu reduce` uses each unit's mean force over stance from the full model's static
//! optimisation ([`Weighting::mean_stance_forces`], which says why);
//! [`Weighting::MaxIsometricForce`] pools by the members' maximum isometric forces. Each of the six coordinates is fitted with a least-squares cubic of θ over
//! [`SAMPLES`] evenly spaced flexions on `0..=FLEXION_MAX_DEG`; the fit is then evaluated in
//! `f32` as the device does and its residuals reported ([`GroupFit`]). The group strength is
//! the sum of the members' `max_isometric_force` (Delp et al. 1990 as in gait2392).
//!
//! # Group-force prior ([`Reduction::fit_prior`])
//! The device's objective pulls each group towards a prior `f̂_j = c_j · φ` (the features
//! [`genu_core::reduced::prior_features`] of the sample: 1 and the knee load in BW and BW·m;
//! why, in [`genu_core::reduced`]). The coefficients are the least-squares fit (SVD) of the
//! **full model's** group forces (the sum of the members' `muscle_forces_n` of the static
//! optimisation) on the stance samples of the same trial, frame by frame; nothing is fitted to
//! measured forces. [`PriorTerms::Load`] fits the constant and the six load terms. The activation bound `a_max` becomes
//! the full model's largest group activation on the trial rounded up to an integer (the full
//! static optimisation has no upper bound, so the reduced one must allow what it used). On JW
//! og3 the fit and the comparison in `host/tests/reduced_vs_full.rs` use the same trial: the
//! numbers there are in-sample, with a leave-out check within the trial beside them.
//!
//! # Several trials ([`reduce_over`], [`Reduction::fit_prior_over`])
//! A calibration set of several trials of one subject fits every part on all of them: the
//! lines are sampled on each trial's leg and averaged, the pooling weights are the mean
//! stance forces over every trial, the prior's rows are every trial's frames, and the
//! activation bound and the calibration range ([`Reduction::load_min`], what the device clamps
//! the prior's features to) come from all of them. [`crate::device::calibrate`] drives it and
//! judges it leaving one trial out.
//!
//! # Ridge
//! The load features are correlated over a task (axial force and flexion moment rise
//! together in stance) and some barely vary (the axial moment `M_y`, a few 0.001 BW·m): least
//! squares then gives them coefficients of tens of kN per BW·m that extrapolate wildly to a
//! trial whose loads differ (og3 alone: −58 kN per BW·m of `M_y` for the vasti). So the prior
//! is fitted as a ridge regression on the features standardised over the fitted rows,
//! `min Σ (f − c·φ)² + ridge · n · Σ_k (c_k σ_k)²`, the constant unpenalised:
//! [`DEFAULT_RIDGE`] = 0.1 shrinks each standardised direction whose share of the rows'
//! variance is below a tenth of one feature's, and was chosen on that ground before any
//! left-out comparison (variants are reported, not picked by score).

use genu_core::config::{CalibrationTrials, DeviceConfig, Limits};
use genu_core::contact::{Cubic, PointPath, Trajectory};
use genu_core::reduced::{
    ACTIVATION_MAX_RANGE, DEFAULT_CONTACT_WEIGHT, LOAD_FEATURES, MuscleGroup, PRIOR_TERMS,
    ReducedModel, UNCALIBRATED_MAX, UNCALIBRATED_MIN, prior_features,
};
use nalgebra::{DMatrix, DVector, Point3, Vector3};

use crate::Side;
use crate::msk::forces::contact::ContactForces;
use crate::msk::leg::{Leg, LegError};
use crate::msk::muscle::angles::JointAngles;
use crate::msk::muscle::{MuscleError, MusculotendonUnit, SEGMENTS};
use crate::msk::{MskError, Q};

/// Highest sampled flexion (degrees); the lowest is 0.
pub const FLEXION_MAX_DEG: f64 = 100.0;

/// Number of sampled flexions (every degree).
pub const SAMPLES: usize = 101;

/// Number of groups of [`DEFAULT_GROUPS`].
pub const GROUPS: usize = genu_core::reduced::stand_in::GROUPS;

/// A muscle group: its name and its member units (gait2392 names without the `_r`/`_l` suffix).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GroupSpec {
    /// The group's name.
    pub name: &'static str,
    /// Member units.
    pub members: &'static [&'static str],
}

/// The default groups, in the variable order and with the names of
/// [`genu_core::reduced::stand_in::GROUP_NAMES`]: every one of gait2392's 13 knee-crossing
/// units belongs to exactly one group (the medial hamstrings are split into semimembranosus
/// and semitendinosus, as in the stand-in, to make the ten groups of the device build).
pub const DEFAULT_GROUPS: [GroupSpec; GROUPS] = [
    GroupSpec {
        name: "vasti",
        members: &["vas_med", "vas_int", "vas_lat"],
    },
    GroupSpec {
        name: "rectus_femoris",
        members: &["rect_fem"],
    },
    GroupSpec {
        name: "semimembranosus",
        members: &["semimem"],
    },
    GroupSpec {
        name: "semitendinosus",
        members: &["semiten"],
    },
    GroupSpec {
        name: "biceps_femoris_long",
        members: &["bifemlh"],
    },
    GroupSpec {
        name: "biceps_femoris_short",
        members: &["bifemsh"],
    },
    GroupSpec {
        name: "gastrocnemius_medial",
        members: &["med_gas"],
    },
    GroupSpec {
        name: "gastrocnemius_lateral",
        members: &["lat_gas"],
    },
    GroupSpec {
        name: "tfl_itb",
        members: &["tfl"],
    },
    GroupSpec {
        name: "sartorius_gracilis",
        members: &["sar", "grac"],
    },
];

/// Errors of the reduction. Each names the group or unit concerned.
#[derive(Debug, thiserror::Error)]
pub enum ReduceError {
    /// A segment is degenerate.
    #[error(transparent)]
    Msk(#[from] MskError),
    /// The muscle paths could not be built or evaluated.
    #[error(transparent)]
    Muscle(#[from] MuscleError),
    /// A member of a group is not a unit of the model.
    #[error("group {group}: the model has no unit {unit}")]
    MissingMember {
        /// The group.
        group: String,
        /// The unit's full name.
        unit: String,
    },
    /// A member does not cross the knee.
    #[error("group {group}: unit {unit} does not cross the knee at {flexion_deg}° flexion")]
    NotCrossing {
        /// The group.
        group: String,
        /// The unit.
        unit: String,
        /// Where.
        flexion_deg: f64,
    },
    /// A knee-crossing unit belongs to no group.
    #[error("unit {0} crosses the knee but belongs to no group")]
    Unassigned(String),
    /// A group has no member, or weights that do not sum to a positive number.
    #[error("group {0}: no member with a positive weight")]
    NoWeight(String),
    /// The line fit is singular or not finite.
    #[error("group {0}: the cubic fit is singular or not finite")]
    Fit(String),
    /// The prior cannot be fitted: too few solved stance frames with a stream sample, or a
    /// singular or non-finite least-squares problem.
    #[error("group-force prior: {0}")]
    Prior(String),
    /// The leg could not be built or posed.
    #[error(transparent)]
    Leg(#[from] LegError),
    /// The number of groups differs from the configuration's.
    #[error("{found} groups, the device configuration has {expected}")]
    GroupCount {
        /// Groups fitted.
        found: usize,
        /// Groups of the configuration type.
        expected: usize,
    },
}

/// One sample of a line of action: flexion (rad), tibial point (m) and unit direction towards
/// the femur, tibia frame (right-knee convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineSample {
    /// Knee flexion (rad).
    pub flexion_rad: f64,
    /// Tibial point (m).
    pub point_m: Vector3<f64>,
    /// Unit direction.
    pub direction: Vector3<f64>,
}

/// A line of action: tibial point (m) and unit direction towards the femur, tibia frame.
pub type Line = (Vector3<f64>, Vector3<f64>);

/// Whether a unit has points on both sides of the knee (pelvis/thigh and shank/foot).
pub fn crosses_knee(unit: &MusculotendonUnit) -> bool {
    unit.points.iter().any(|p| p.segment <= 1) && unit.points.iter().any(|p| p.segment >= 2)
}

/// The knee-crossing piece of `unit` at pose `q` (module docs), in the tibia frame (shank SCS,
/// z negated for a left leg). `None` when the active path does not cross the knee.
pub fn crossing_line(
    unit: &MusculotendonUnit,
    q: &[Q; SEGMENTS],
    side: Side,
) -> Result<Option<Line>, ReduceError> {
    let angles = JointAngles::new(q, false)?;
    let segments: Vec<usize> = unit
        .points
        .iter()
        .filter(|p| {
            p.active_when
                .is_none_or(|(a, [lo, hi])| (lo..=hi).contains(&angles.value_rad(a)))
        })
        .map(|p| p.segment)
        .collect();
    let path = unit.path_m(q, &angles)?;
    let Some(k) = segments.windows(2).position(|s| s[0] <= 1 && s[1] >= 2) else {
        return Ok(None);
    };
    let tibia = q[2].frame()?;
    let local = |p: &Vector3<f64>| {
        let mut l = tibia.inverse_transform_point(&Point3::from(*p)).coords;
        if side == Side::Left {
            l.z = -l.z;
        }
        l
    };
    let (p_f, p_t) = (local(&path[k]), local(&path[k + 1]));
    let d = (p_f - p_t).normalize();
    let point = if segments[k + 1] == 2 || d.y.abs() < 0.2 {
        p_t
    } else {
        p_t - d * (p_t.y / d.y)
    };
    Ok(Some((point, d)))
}

/// How members are weighted when a group's lines are pooled.
#[derive(Debug, Clone, PartialEq)]
pub enum Weighting {
    /// By `max_isometric_force`.
    MaxIsometricForce,
    /// Given weights by unit base name (no side suffix), e.g. each unit's mean force over
    /// stance from the full model's static optimisation ([`Weighting::mean_stance_forces`],
    /// what `genu reduce` uses by default); a member without a weight gets 0.
    Given(Vec<(String, f64)>),
}

impl Weighting {
    /// Force weighting from the full model: each unit's mean force (N) over the solved stance
    /// frames of its static optimisation ([`crate::msk::forces::contact::contact_forces`]), by base
    /// name (`side`'s suffix removed).
    ///
    /// Why: a group's line of action should be where its members' force actually acts in
    /// the task, so that the group's moment arms reproduce the moments the full model's
    /// members produce. Pooling by strength lets a strong member the full model barely uses
    /// (e.g. the vastus intermedius against the lateralis, or gracilis against sartorius) pull
    /// the group's line. Zeighami et al. 2018 and Moissenet et al. 2014 do not publish how
    /// they pool; this is genu's choice. `None` when no frame solved.
    pub fn mean_stance_forces(
        forces: &crate::msk::forces::contact::ContactForces,
        side: Side,
    ) -> Option<Self> {
        Self::mean_stance_forces_over(&[(forces, side)])
    }

    /// [`mean_stance_forces`](Self::mean_stance_forces) pooled over several trials: each
    /// unit's mean force over every solved stance frame of all of them (so a longer trial
    /// weighs more), by base name (each trial's side suffix removed). `None` when no frame
    /// solved.
    pub fn mean_stance_forces_over(
        trials: &[(&crate::msk::forces::contact::ContactForces, Side)],
    ) -> Option<Self> {
        let mut sums: Vec<(String, f64)> = Vec::new();
        let mut n = 0usize;
        for (forces, side) in trials {
            let sfx = side.osim_suffix();
            let bases: Vec<&str> = forces
                .muscles
                .iter()
                .map(|name| name.strip_suffix(sfx).unwrap_or(name))
                .collect();
            for base in &bases {
                if !sums.iter().any(|(b, _)| b == base) {
                    sums.push(((*base).to_string(), 0.0));
                }
            }
            for (_, s) in forces.solved() {
                for (base, f) in bases.iter().zip(s.muscle_forces_n.iter()) {
                    if let Some((_, acc)) = sums.iter_mut().find(|(b, _)| b == base) {
                        *acc += f;
                    }
                }
                n += 1;
            }
        }
        (n > 0).then(|| {
            Self::Given(
                sums.into_iter()
                    .map(|(b, total)| (b, total / n as f64))
                    .collect(),
            )
        })
    }

    /// A short name for reports: `force` or `max_isometric_force`.
    pub fn label(&self) -> &'static str {
        match self {
            Self::MaxIsometricForce => "max_isometric_force",
            Self::Given(_) => "force",
        }
    }
}

/// One fitted group: the core's [`MuscleGroup`] and how well its cubics reproduce the pooled
/// samples (evaluated in `f32`, as on the device).
#[derive(Debug, Clone, PartialEq)]
pub struct GroupFit {
    /// The group's name.
    pub name: String,
    /// Member units (full names).
    pub members: Vec<String>,
    /// The members' pooling weights (N: max isometric or mean stance force), in `members`
    /// order.
    pub weights: Vec<f64>,
    /// Sum of the members' maximum isometric forces (N).
    pub f_max_n: f64,
    /// The fitted group.
    pub group: MuscleGroup,
    /// The pooled samples that were fitted.
    pub samples: Vec<LineSample>,
    /// RMS distance between fitted and sampled tibial points (m).
    pub point_rms_m: f64,
    /// Largest such distance (m).
    pub point_max_m: f64,
    /// RMS angle between fitted (normalised) and sampled directions (degrees).
    pub direction_rms_deg: f64,
    /// Largest such angle (degrees).
    pub direction_max_deg: f64,
    /// RMS of `|r × d|` fitted minus sampled: the error of the moment per newton about the
    /// tibia origin (m), what the QP sees (a point error along the line does not count).
    pub moment_arm_rms_m: f64,
    /// Largest such error (m).
    pub moment_arm_max_m: f64,
}

/// The result of [`reduce`].
#[derive(Debug, Clone, PartialEq)]
pub struct Reduction {
    /// The groups, in variable order (their `group.prior_n` set by [`Reduction::fit_prior`]).
    pub groups: Vec<GroupFit>,
    /// Upper bound of the group activations ([`ReducedModel::activation_max`]): 1 unless a
    /// prior was fitted.
    pub activation_max: f64,
    /// Calibration range of the prior's load features ([`ReducedModel::load_min`]): the
    /// fitted frames' smallest values, [`UNCALIBRATED_MIN`] unless a prior was fitted.
    pub load_min: [f32; LOAD_FEATURES],
    /// The fitted frames' largest values, [`UNCALIBRATED_MAX`] unless a prior was fitted.
    pub load_max: [f32; LOAD_FEATURES],
}

/// Which features of [`prior_features`] the group-force prior uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PriorTerms {
    /// No prior: the format-1 objective `½Σ(f/f_max)²`, activations bounded by 1.
    None,
    /// The constant and the six load components (BW, BW·m); `genu reduce`'s default: on JW og3
    /// it extrapolates best to frames it was not fitted on.
    Load,
}

impl PriorTerms {
    /// Indices into [`prior_features`] that are fitted (the others stay zero).
    pub fn indices(self) -> &'static [usize] {
        match self {
            Self::None => &[],
            Self::Load => &[0, 1, 2, 3, 4, 5, 6],
        }
    }

    /// A short name for reports: `none` or `load`.
    pub fn label(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Load => "load",
        }
    }
}

/// How well one group's prior reproduces the full model's group force over the fitted frames
/// (the prior as the device evaluates it: `f32` coefficients, clamped).
#[derive(Debug, Clone, PartialEq)]
pub struct PriorGroupFit {
    /// The group's name.
    pub name: String,
    /// The full model's mean group force over the fitted frames (N).
    pub mean_n: f64,
    /// RMS of prior minus full-model group force (N).
    pub rms_n: f64,
    /// Coefficient of determination of the prior against the full-model group force.
    pub r_squared: f64,
}

/// The result of [`Reduction::fit_prior`].
#[derive(Debug, Clone, PartialEq)]
pub struct PriorFit {
    /// The terms fitted.
    pub terms: PriorTerms,
    /// Frames fitted.
    pub frames: usize,
    /// The activation bound set ([`Reduction::activation_max`]).
    pub activation_max: f64,
    /// Per group, in variable order.
    pub groups: Vec<PriorGroupFit>,
}

/// One calibration trial's data for the prior: the full model's static optimisation, the
/// trial's stance stream (the device's input, same frames) and the body weight its features
/// are scaled by.
#[derive(Debug, Clone, Copy)]
pub struct PriorData<'a> {
    /// The full model on the trial.
    pub full: &'a ContactForces,
    /// The trial's stream samples (matched to `full`'s frames by time).
    pub stream: &'a [crate::device::stream::StreamSample],
    /// Body weight of the trial (N).
    pub body_weight_n: f32,
}

/// Ridge weight of `genu reduce`'s prior fit ([`Reduction::fit_prior_over`]), chosen before
/// any comparison with the full model on left-out trials (module docs, *Ridge*).
pub const DEFAULT_RIDGE: f64 = 0.1;

/// One fitting frame: features and the full model's group forces (N).
type PriorRow = ([f64; PRIOR_TERMS], Vec<f64>);

/// Features and full-model group forces of every solved stance frame of `full` that has a
/// sample in `stream` (matched by time to 1 µs), in frame order.
fn prior_rows(
    groups: &[GroupFit],
    full: &ContactForces,
    stream: &[crate::device::stream::StreamSample],
    body_weight_n: f32,
) -> Result<Vec<PriorRow>, ReduceError> {
    let members = groups
        .iter()
        .map(|g| {
            g.members
                .iter()
                .map(|m| {
                    full.muscles.iter().position(|x| x == m).ok_or_else(|| {
                        ReduceError::Prior(format!(
                            "group {}: the full model has no unit {m}",
                            g.name
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut rows = Vec::new();
    for (frame, sol) in full.solved() {
        let Some(s) = stream
            .iter()
            .find(|s| (s.time_s - frame.time_s).abs() < 1e-6)
        else {
            continue;
        };
        let phi = prior_features(&s.sample, body_weight_n).map(f64::from);
        let forces = members
            .iter()
            .map(|idx| idx.iter().map(|&k| sol.muscle_forces_n[k]).sum())
            .collect();
        rows.push((phi, forces));
    }
    Ok(rows)
}

/// Least-squares cubic `c0 + c1 θ + c2 θ² + c3 θ³` through `(theta, values)` (SVD).
fn fit_cubic(theta: &[f64], values: &[f64]) -> Option<[f64; 4]> {
    let a = DMatrix::from_fn(theta.len(), 4, |i, j| theta[i].powi(j as i32));
    let b = DVector::from_column_slice(values);
    let x = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let c = [x[0], x[1], x[2], x[3]];
    c.iter().all(|v| v.is_finite()).then_some(c)
}

fn cubic(c: [f64; 4]) -> Cubic {
    Cubic::new(c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32)
}

fn fit_path(theta: &[f64], values: &[Vector3<f64>]) -> Option<PointPath> {
    let axis = |k: usize| {
        let v: Vec<f64> = values.iter().map(|p| p[k]).collect();
        fit_cubic(theta, &v).map(cubic)
    };
    Some(PointPath {
        x: axis(0)?,
        y: axis(1)?,
        z: axis(2)?,
    })
}

/// `PointPath` evaluated in `f32` (as the device does), widened.
pub fn eval_path(p: &PointPath, flexion_rad: f64) -> Vector3<f64> {
    Vector3::from(p.sample(flexion_rad as f32).position_m.map(f64::from))
}

/// The sampled flexions: [`SAMPLES`] evenly spaced on `0..=FLEXION_MAX_DEG` (rad).
pub fn sample_flexions_rad() -> Vec<f64> {
    (0..SAMPLES)
        .map(|i| (FLEXION_MAX_DEG * i as f64 / (SAMPLES - 1) as f64).to_radians())
        .collect()
}

/// Fits `specs` from `leg` with the knee driven by `trajectory` (module docs).
pub fn reduce(
    leg: &Leg,
    trajectory: &Trajectory,
    specs: &[GroupSpec],
    weighting: &Weighting,
) -> Result<Reduction, ReduceError> {
    reduce_over(&[leg], trajectory, specs, weighting)
}

/// A group's members in one leg, with their pooling weights.
fn members_of<'a>(
    leg: &'a Leg,
    spec: &GroupSpec,
    weighting: &Weighting,
) -> Result<Vec<(&'a MusculotendonUnit, f64)>, ReduceError> {
    let sfx = leg.muscles.side.osim_suffix();
    let mut members = Vec::new();
    for m in spec.members {
        let name = format!("{m}{sfx}");
        let unit = leg
            .muscles
            .index_of(&name)
            .and_then(|i| leg.muscles.units.get(i))
            .ok_or_else(|| ReduceError::MissingMember {
                group: spec.name.to_string(),
                unit: name.clone(),
            })?;
        let w = match weighting {
            Weighting::MaxIsometricForce => unit.max_isometric_force_n,
            Weighting::Given(list) => list.iter().find(|(n, _)| n == m).map_or(0.0, |(_, w)| *w),
        };
        members.push((unit, w));
    }
    let total_w: f64 = members.iter().map(|(_, w)| w).sum();
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN has no weight
    if !(total_w > 0.0) {
        return Err(ReduceError::NoWeight(spec.name.to_string()));
    }
    Ok(members)
}

/// [`reduce`] over the legs of several calibration trials (the same subject's segments as
/// each trial's markers give them): at every sampled flexion a group's tibial point and
/// direction are the means over the legs of each leg's pooled line (the directions
/// renormalised), then fitted as for one leg. Strengths and members are the first leg's
/// (gait2392's, the same in every leg).
pub fn reduce_over(
    legs: &[&Leg],
    trajectory: &Trajectory,
    specs: &[GroupSpec],
    weighting: &Weighting,
) -> Result<Reduction, ReduceError> {
    let Some(first) = legs.first() else {
        return Err(ReduceError::Prior("no calibration trial".into()));
    };
    let flexions = sample_flexions_rad();
    let mut all_poses = Vec::with_capacity(legs.len());
    for leg in legs {
        if let Some(e) = leg.skipped.first() {
            return Err(e.clone().into());
        }
        let sfx = leg.muscles.side.osim_suffix();
        // Every knee-crossing unit must be in a group.
        for u in leg.muscles.units.iter().filter(|u| crosses_knee(u)) {
            let in_group = specs
                .iter()
                .any(|s| s.members.iter().any(|m| format!("{m}{sfx}") == u.name));
            if !in_group {
                return Err(ReduceError::Unassigned(u.name.clone()));
            }
        }
        all_poses.push(
            flexions
                .iter()
                .map(|&t| leg.pose_at(trajectory, t))
                .collect::<Result<Vec<_>, _>>()?,
        );
    }
    let mut groups = Vec::with_capacity(specs.len());
    for spec in specs {
        let members = members_of(first, spec, weighting)?;
        let mut sums = vec![(Vector3::zeros(), Vector3::zeros()); flexions.len()];
        for (leg, poses) in legs.iter().zip(&all_poses) {
            let side = leg.muscles.side;
            let leg_members = members_of(leg, spec, weighting)?;
            let total_w: f64 = leg_members.iter().map(|(_, w)| w).sum();
            for ((q, &theta), sum) in poses.iter().zip(&flexions).zip(sums.iter_mut()) {
                let (mut r, mut d) = (Vector3::zeros(), Vector3::zeros());
                for (unit, w) in &leg_members {
                    let (ri, di) =
                        crossing_line(unit, q, side)?.ok_or_else(|| ReduceError::NotCrossing {
                            group: spec.name.to_string(),
                            unit: unit.name.clone(),
                            flexion_deg: theta.to_degrees(),
                        })?;
                    r += ri * (*w / total_w);
                    d += di * (*w / total_w);
                }
                sum.0 += r;
                sum.1 += d.normalize();
            }
        }
        let n_legs = legs.len() as f64;
        let samples: Vec<LineSample> = sums
            .iter()
            .zip(&flexions)
            .map(|((r, d), &theta)| LineSample {
                flexion_rad: theta,
                point_m: r / n_legs,
                direction: d.normalize(),
            })
            .collect();
        let fit_err = || ReduceError::Fit(spec.name.to_string());
        let points: Vec<Vector3<f64>> = samples.iter().map(|s| s.point_m).collect();
        let dirs: Vec<Vector3<f64>> = samples.iter().map(|s| s.direction).collect();
        let group = MuscleGroup {
            f_max_n: members
                .iter()
                .map(|(u, _)| u.max_isometric_force_n)
                .sum::<f64>() as f32,
            direction: fit_path(&flexions, &dirs).ok_or_else(fit_err)?,
            tibial_point_m: fit_path(&flexions, &points).ok_or_else(fit_err)?,
            prior_n: [0.0; PRIOR_TERMS],
        };
        let (mut p2, mut pmax, mut a2, mut amax) = (0.0, 0.0f64, 0.0, 0.0f64);
        let (mut m2, mut mmax) = (0.0, 0.0f64);
        for s in &samples {
            let rf = eval_path(&group.tibial_point_m, s.flexion_rad);
            let e = (rf - s.point_m).norm();
            let fd = eval_path(&group.direction, s.flexion_rad).normalize();
            let em = (rf.cross(&fd) - s.point_m.cross(&s.direction)).norm();
            m2 += em * em;
            mmax = mmax.max(em);
            let a = fd.dot(&s.direction).clamp(-1.0, 1.0).acos().to_degrees();
            p2 += e * e;
            a2 += a * a;
            pmax = pmax.max(e);
            amax = amax.max(a);
        }
        let n = samples.len() as f64;
        groups.push(GroupFit {
            name: spec.name.to_string(),
            members: members.iter().map(|(u, _)| u.name.clone()).collect(),
            weights: members.iter().map(|(_, w)| *w).collect(),
            f_max_n: members.iter().map(|(u, _)| u.max_isometric_force_n).sum(),
            group,
            samples,
            point_rms_m: (p2 / n).sqrt(),
            point_max_m: pmax,
            direction_rms_deg: (a2 / n).sqrt(),
            direction_max_deg: amax,
            moment_arm_rms_m: (m2 / n).sqrt(),
            moment_arm_max_m: mmax,
        });
    }
    Ok(Reduction {
        groups,
        activation_max: 1.0,
        load_min: UNCALIBRATED_MIN,
        load_max: UNCALIBRATED_MAX,
    })
}

impl Reduction {
    /// The reduced model for a subject of `body_weight_n` (contact weight
    /// [`DEFAULT_CONTACT_WEIGHT`]).
    pub fn model<const K: usize>(
        &self,
        body_weight_n: f32,
    ) -> Result<ReducedModel<K>, ReduceError> {
        let groups: [MuscleGroup; K] = self
            .groups
            .iter()
            .map(|g| g.group)
            .collect::<Vec<_>>()
            .try_into()
            .map_err(|_| ReduceError::GroupCount {
                found: self.groups.len(),
                expected: K,
            })?;
        Ok(ReducedModel {
            groups,
            body_weight_n,
            contact_weight: DEFAULT_CONTACT_WEIGHT,
            activation_max: self.activation_max as f32,
            load_min: self.load_min,
            load_max: self.load_max,
        })
    }

    /// Fits the group-force prior (module docs) to the full model `full` on the stance
    /// samples `stream` of the same trial, using the frames whose index among the matched
    /// solved frames satisfies `fit_on` (all of them for the device; a subset for leave-out
    /// checks), by ordinary least squares: [`fit_prior_over`](Self::fit_prior_over) of one
    /// trial with no ridge.
    pub fn fit_prior(
        &mut self,
        full: &ContactForces,
        stream: &[crate::device::stream::StreamSample],
        body_weight_n: f32,
        terms: PriorTerms,
        fit_on: impl Fn(usize) -> bool,
    ) -> Result<PriorFit, ReduceError> {
        let data = PriorData {
            full,
            stream,
            body_weight_n,
        };
        self.fit_prior_over(&[data], terms, 0.0, fit_on)
    }

    /// Fits the group-force prior on several calibration trials at once: the rows (features,
    /// full-model group forces) of every trial's matched solved stance frames, in trial then
    /// frame order, those whose index satisfies `fit_on`. Sets the groups' `prior_n`,
    /// [`Reduction::activation_max`] (the largest full-model group activation over the rows,
    /// rounded up) and the calibration range [`Reduction::load_min`]..[`Reduction::load_max`]
    /// (each load feature's extremes over the rows). [`PriorTerms::None`] clears them all.
    ///
    /// `ridge` is the ridge weight on the load features standardised over the rows (z-scores),
    /// relative to the number of rows: it minimises `Σ (f − c·φ)² + ridge · n · Σ_k β_k²` with
    /// `β_k = c_k σ_k` and the constant unpenalised (module docs, *Ridge*). 0 is ordinary least
    /// squares.
    pub fn fit_prior_over(
        &mut self,
        trials: &[PriorData<'_>],
        terms: PriorTerms,
        ridge: f64,
        fit_on: impl Fn(usize) -> bool,
    ) -> Result<PriorFit, ReduceError> {
        for g in &mut self.groups {
            g.group.prior_n = [0.0; PRIOR_TERMS];
        }
        self.activation_max = 1.0;
        self.load_min = UNCALIBRATED_MIN;
        self.load_max = UNCALIBRATED_MAX;
        if terms == PriorTerms::None {
            return Ok(PriorFit {
                terms,
                frames: 0,
                activation_max: 1.0,
                groups: Vec::new(),
            });
        }
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN is refused
        if !(ridge >= 0.0 && ridge.is_finite()) {
            return Err(ReduceError::Prior(format!(
                "ridge weight {ridge} is not finite and ≥ 0"
            )));
        }
        let mut rows: Vec<PriorRow> = Vec::new();
        for t in trials {
            rows.extend(prior_rows(&self.groups, t.full, t.stream, t.body_weight_n)?);
        }
        let rows: Vec<PriorRow> = rows
            .into_iter()
            .enumerate()
            .filter(|(i, _)| fit_on(*i))
            .map(|(_, r)| r)
            .collect();
        let idx = terms.indices();
        if rows.len() < 2 * idx.len() {
            return Err(ReduceError::Prior(format!(
                "{} frames for {} terms",
                rows.len(),
                idx.len()
            )));
        }
        let n = rows.len() as f64;
        // Load features (all of `idx` but the constant 0), standardised.
        let load: Vec<usize> = idx.iter().copied().filter(|&i| i > 0).collect();
        let mean: Vec<f64> = load
            .iter()
            .map(|&i| rows.iter().map(|r| r.0[i]).sum::<f64>() / n)
            .collect();
        let sd: Vec<f64> = load
            .iter()
            .zip(&mean)
            .map(|(&i, m)| (rows.iter().map(|r| (r.0[i] - m).powi(2)).sum::<f64>() / n).sqrt())
            .collect();
        for &i in &load {
            let (lo, hi) = rows
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                    (lo.min(r.0[i]), hi.max(r.0[i]))
                });
            // Rounded outwards to f32, so that every fitted frame is inside the device's range.
            let (lo32, hi32) = (lo as f32, hi as f32);
            self.load_min[i - 1] = if f64::from(lo32) > lo {
                lo32.next_down()
            } else {
                lo32
            };
            self.load_max[i - 1] = if f64::from(hi32) < hi {
                hi32.next_up()
            } else {
                hi32
            };
        }
        // Design: centred, standardised load columns (a constant column contributes nothing),
        // and √(ridge n) I below them.
        let p = load.len();
        let lambda = (ridge * n).sqrt();
        let extra = if ridge > 0.0 { p } else { 0 };
        let z = DMatrix::from_fn(rows.len() + extra, p, |r, k| {
            if r < rows.len() {
                if sd[k] > 0.0 {
                    (rows[r].0[load[k]] - mean[k]) / sd[k]
                } else {
                    0.0
                }
            } else if r - rows.len() == k {
                lambda
            } else {
                0.0
            }
        });
        let svd = z.svd(true, true);
        // Largest full-model activation, rounded up: the reduced bound must allow it.
        let mut peak = 1.0f64;
        for (j, g) in self.groups.iter().enumerate() {
            for (_, f) in &rows {
                peak = peak.max(f[j] / g.f_max_n);
            }
        }
        let (lo, hi) = ACTIVATION_MAX_RANGE;
        self.activation_max = peak.ceil().clamp(f64::from(lo), f64::from(hi));
        let mut fits = Vec::with_capacity(self.groups.len());
        for (j, g) in self.groups.iter_mut().enumerate() {
            let y_mean = rows.iter().map(|(_, f)| f[j]).sum::<f64>() / n;
            let b = DVector::from_fn(rows.len() + extra, |r, _| {
                if r < rows.len() {
                    rows[r].1[j] - y_mean
                } else {
                    0.0
                }
            });
            let beta = svd
                .solve(&b, 1e-12)
                .map_err(|e| ReduceError::Prior(format!("group {}: {e}", g.name)))?;
            let mut c = [0.0f64; PRIOR_TERMS];
            c[0] = y_mean;
            for (k, &i) in load.iter().enumerate() {
                if sd[k] > 0.0 {
                    c[i] = beta[k] / sd[k];
                    c[0] -= c[i] * mean[k];
                }
            }
            if !c.iter().all(|v| v.is_finite()) {
                return Err(ReduceError::Prior(format!(
                    "group {}: non-finite coefficient",
                    g.name
                )));
            }
            for (slot, v) in g.group.prior_n.iter_mut().zip(c) {
                *slot = v as f32;
            }
            let upper = self.activation_max * g.f_max_n;
            let (mut ss_res, mut ss_tot) = (0.0, 0.0);
            for (phi, f) in &rows {
                let prior: f64 = g
                    .group
                    .prior_n
                    .iter()
                    .zip(phi)
                    .map(|(c, v)| f64::from(*c) * v)
                    .sum();
                ss_res += (prior.clamp(0.0, upper) - f[j]).powi(2);
                ss_tot += (f[j] - y_mean).powi(2);
            }
            fits.push(PriorGroupFit {
                name: g.name.clone(),
                mean_n: y_mean,
                rms_n: (ss_res / n).sqrt(),
                r_squared: if ss_tot > 0.0 {
                    1.0 - ss_res / ss_tot
                } else {
                    0.0
                },
            });
        }
        Ok(PriorFit {
            terms,
            frames: rows.len(),
            activation_max: self.activation_max,
            groups: fits,
        })
    }

    /// The device configuration: `trajectory`, this model and [`Limits::DEFAULT`],
    /// `config_version` 1, no calibration trials named ([`Reduction::config_named`] names
    /// them). Not validated here ([`crate::device::config::write`] does).
    pub fn config<const K: usize>(
        &self,
        trajectory: &Trajectory,
        body_weight_n: f32,
    ) -> Result<DeviceConfig<K>, ReduceError> {
        self.config_named(trajectory, body_weight_n, &[])
    }

    /// [`Reduction::config`] naming the calibration trials `trials` (file names) in the record.
    pub fn config_named<const K: usize>(
        &self,
        trajectory: &Trajectory,
        body_weight_n: f32,
        trials: &[&str],
    ) -> Result<DeviceConfig<K>, ReduceError> {
        let calibration = CalibrationTrials::from_names(trials.iter().copied()).ok_or_else(|| {
            ReduceError::Prior(format!(
                "the calibration trials' names ({}) do not fit the record's {} bytes or hold ';'",
                trials.join(", "),
                genu_core::config::CALIBRATION_TRIALS_LEN
            ))
        })?;
        Ok(DeviceConfig {
            config_version: 1,
            trajectory: *trajectory,
            model: self.model(body_weight_n)?,
            limits: Limits::DEFAULT,
            calibration,
        })
    }
}

#[cfg(test)]
mod tests;
