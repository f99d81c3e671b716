//! Calibrating the device's reduced model on a set of trials, and judging it on trials it was
//! not fitted to (leave one trial out).
//!
//! # Tour
//! - [`CalibrationTrial`]: one trial as the calibration needs it: the subject's leg from its
//!   markers, the full model's static optimisation ([`crate::msk::forces::contact`]) and the
//!   device's input stream (stance samples of the same inverse dynamics).
//! - [`calibrate`]: every fitted part of the reduced model on all the given trials at once
//!   ([`crate::device::reduce`]): lines of action pooled by the members' mean stance force over
//!   every trial and averaged over the trials' legs, the group-force prior fitted on every
//!   trial's frames (ridge on standardised features), the activation bound and the calibration
//!   range of the prior's features from all of them.
//! - [`score`]: the device estimator (f32, as on the device) on a trial's stream against the
//!   full model on the same frames: RMSE per compartment in body weights.
//! - [`evaluate`]: for each trial, fit on all the others and score on it (leave one trial
//!   out), and the in-sample scores of the fit on all trials beside them.
//!
//! Nothing here reads measured implant forces: the reduced model is fitted to and judged
//! against the full model only.

use genu_core::config::DeviceConfig;
use genu_core::contact::Trajectory;
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator};

use crate::Side;
use crate::device::reduce::{
    self, GroupSpec, PriorData, PriorFit, PriorTerms, ReduceError, Reduction, Weighting,
};
use crate::device::stream::StreamSample;
use crate::msk::forces::contact::ContactForces;
use crate::msk::leg::Leg;

/// One calibration trial.
#[derive(Debug, Clone)]
pub struct CalibrationTrial {
    /// A name for reports and the configuration record (the file name).
    pub name: String,
    /// What the subject did (a label: `gait`, `squat`, `stair-ascent`, …).
    pub activity: String,
    /// The leg of the device on this trial.
    pub side: Side,
    /// The subject's body weight (N).
    pub body_weight_n: f32,
    /// The subject's leg from this trial's markers.
    pub leg: Leg,
    /// The full model's static optimisation on the trial.
    pub full: ContactForces,
    /// The device's input: the trial's stance samples.
    pub stream: Vec<StreamSample>,
}

/// How members' lines are pooled into a group's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pooling {
    /// By the members' mean stance force in the full model over the calibration trials.
    Force,
    /// By the members' max isometric force.
    MaxIsometricForce,
}

/// The choices of a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSettings {
    /// Line pooling.
    pub pooling: Pooling,
    /// Prior terms.
    pub terms: PriorTerms,
    /// Ridge weight of the prior fit ([`Reduction::fit_prior_over`]).
    pub ridge: f64,
}

impl Default for CalibrationSettings {
    /// Force pooling, the load prior, [`reduce::DEFAULT_RIDGE`].
    fn default() -> Self {
        Self {
            pooling: Pooling::Force,
            terms: PriorTerms::Load,
            ridge: reduce::DEFAULT_RIDGE,
        }
    }
}

/// The result of [`calibrate`].
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The fitted model.
    pub reduction: Reduction,
    /// The prior's fit (`None` with [`PriorTerms::None`]).
    pub prior: Option<PriorFit>,
    /// The pooling weights used.
    pub weighting: Weighting,
    /// The calibration trials' names, in order.
    pub trials: Vec<String>,
    /// The configuration's body weight: the first trial's (N).
    pub body_weight_n: f32,
}

impl Calibrated {
    /// The device configuration, naming its calibration trials.
    pub fn config(
        &self,
        trajectory: &Trajectory,
    ) -> Result<DeviceConfig<DEFAULT_GROUPS>, ReduceError> {
        let names: Vec<&str> = self.trials.iter().map(String::as_str).collect();
        self.reduction
            .config_named(trajectory, self.body_weight_n, &names)
    }
}

/// Largest relative difference of the calibration trials' body weights: one subject.
pub const BODY_WEIGHT_TOLERANCE: f32 = 0.01;

/// Fits every fitted part of the reduced model on all of `trials` (module docs).
pub fn calibrate(
    trials: &[&CalibrationTrial],
    trajectory: &Trajectory,
    specs: &[GroupSpec],
    settings: &CalibrationSettings,
) -> Result<Calibrated, ReduceError> {
    let Some(first) = trials.first() else {
        return Err(ReduceError::Prior("no calibration trial".into()));
    };
    for t in trials {
        if (t.body_weight_n - first.body_weight_n).abs()
            > BODY_WEIGHT_TOLERANCE * first.body_weight_n
        {
            return Err(ReduceError::Prior(format!(
                "{}: body weight {:.1} N differs from {}'s {:.1} N: calibrate one subject at a time",
                t.name, t.body_weight_n, first.name, first.body_weight_n
            )));
        }
    }
    let weighting = match settings.pooling {
        Pooling::MaxIsometricForce => Weighting::MaxIsometricForce,
        Pooling::Force => {
            let forces: Vec<(&ContactForces, Side)> =
                trials.iter().map(|t| (&t.full, t.side)).collect();
            Weighting::mean_stance_forces_over(&forces).ok_or_else(|| {
                ReduceError::Prior("no stance frame of the full model solved".into())
            })?
        }
    };
    let legs: Vec<&Leg> = trials.iter().map(|t| &t.leg).collect();
    let mut reduction = reduce::reduce_over(&legs, trajectory, specs, &weighting)?;
    let data: Vec<PriorData<'_>> = trials
        .iter()
        .map(|t| PriorData {
            full: &t.full,
            stream: &t.stream,
            body_weight_n: t.body_weight_n,
        })
        .collect();
    let prior = match settings.terms {
        PriorTerms::None => None,
        terms => Some(reduction.fit_prior_over(&data, terms, settings.ridge, |_| true)?),
    };
    Ok(Calibrated {
        reduction,
        prior,
        weighting,
        trials: trials.iter().map(|t| t.name.clone()).collect(),
        body_weight_n: first.body_weight_n,
    })
}

/// Device vs full model on one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialScore {
    /// The trial's name.
    pub trial: String,
    /// Its activity label.
    pub activity: String,
    /// RMSE of the device's medial force against the full model's (body weights).
    pub medial_rmse_bw: f64,
    /// Likewise lateral.
    pub lateral_rmse_bw: f64,
    /// Frames compared: stance samples whose full-model frame solved.
    pub frames: usize,
    /// Of those, the estimates that did not solve (their held forces are compared, as the
    /// device would report them).
    pub unsolved: usize,
    /// Of those, the samples flagged outside the calibration range.
    pub out_of_calibration: usize,
}

/// Streams `trial`'s stance samples through the device estimator on `config` and compares
/// each estimate with the full model's solved frame at the same time (module docs).
pub fn score(
    config: &DeviceConfig<DEFAULT_GROUPS>,
    trial: &CalibrationTrial,
) -> Result<TrialScore, ReduceError> {
    let mut est = DefaultEstimator::new(config)
        .map_err(|e| ReduceError::Prior(format!("device configuration rejected: {e}")))?;
    let (mut m2, mut l2) = (0.0, 0.0);
    let (mut frames, mut unsolved, mut outside) = (0usize, 0usize, 0usize);
    let mut solved = trial.full.solved().peekable();
    for s in &trial.stream {
        let e = est.step(&s.sample);
        while solved
            .peek()
            .is_some_and(|(f, _)| f.time_s < s.time_s - 1e-6)
        {
            solved.next();
        }
        let Some((f, sol)) = solved.peek() else {
            continue;
        };
        if (f.time_s - s.time_s).abs() >= 1e-6 {
            continue;
        }
        m2 += (f64::from(e.medial_n) - sol.medial_n).powi(2);
        l2 += (f64::from(e.lateral_n) - sol.lateral_n).powi(2);
        frames += 1;
        unsolved += usize::from(!e.is_solved());
        outside += usize::from(e.out_of_calibration);
    }
    if frames == 0 {
        return Err(ReduceError::Prior(format!(
            "{}: no stance sample with a solved full-model frame",
            trial.name
        )));
    }
    let bw = f64::from(trial.body_weight_n);
    let n = frames as f64;
    Ok(TrialScore {
        trial: trial.name.clone(),
        activity: trial.activity.clone(),
        medial_rmse_bw: (m2 / n).sqrt() / bw,
        lateral_rmse_bw: (l2 / n).sqrt() / bw,
        frames,
        unsolved,
        out_of_calibration: outside,
    })
}

/// The result of [`evaluate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Per trial, fitted on all the others and scored on it.
    pub left_out: Vec<TrialScore>,
    /// Per trial, fitted on all trials (in-sample).
    pub in_sample: Vec<TrialScore>,
}

impl Evaluation {
    /// The left-out trial with the largest RMSE in either compartment.
    pub fn worst(&self) -> Option<&TrialScore> {
        self.left_out.iter().max_by(|a, b| {
            let key = |s: &TrialScore| s.medial_rmse_bw.max(s.lateral_rmse_bw);
            key(a).total_cmp(&key(b))
        })
    }
}

/// Leave one trial out over `trials` (at least two), and the in-sample scores of the fit on
/// all of them; `progress(done, total)` after each fit.
pub fn evaluate(
    trials: &[&CalibrationTrial],
    trajectory: &Trajectory,
    specs: &[GroupSpec],
    settings: &CalibrationSettings,
    mut progress: impl FnMut(usize, usize),
) -> Result<Evaluation, ReduceError> {
    if trials.len() < 2 {
        return Err(ReduceError::Prior(
            "leaving one trial out needs at least two calibration trials".into(),
        ));
    }
    let total = trials.len() + 1;
    let mut left_out = Vec::with_capacity(trials.len());
    for (i, t) in trials.iter().enumerate() {
        let rest: Vec<&CalibrationTrial> = trials
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != i)
            .map(|(_, t)| *t)
            .collect();
        let fit = calibrate(&rest, trajectory, specs, settings)?;
        left_out.push(score(&fit.config(trajectory)?, t)?);
        progress(i + 1, total);
    }
    let all = calibrate(trials, trajectory, specs, settings)?;
    let config = all.config(trajectory)?;
    let in_sample = trials
        .iter()
        .map(|t| score(&config, t))
        .collect::<Result<Vec<_>, _>>()?;
    progress(total, total);
    Ok(Evaluation {
        left_out,
        in_sample,
    })
}
