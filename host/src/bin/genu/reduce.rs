//! `genu reduce`: the device configuration (contact trajectory, reduced knee model, limits)
//! fitted from gait2392 on a trial's subject ([`genu_host::device::reduce`]).
//!
//! By default the groups' lines of action are pooled by the full model's forces: the trial's
//! kinematics, inverse dynamics and static optimisation ([`genu_host::msk::forces::contact`], the
//! knee on the same trajectory, Moissenet 2014 objective) give each unit's mean force over
//! stance, its weight ([`Weighting::mean_stance_forces`]). `--weighting max-isometric-force`
//! pools by strength instead. The group strength is the pooled `f_max` either way.
//!
//! By default (`--prior load`) the configuration also carries the group-force prior fitted to
//! the same static optimisation's group forces ([`Reduction::fit_prior_over`], ridge
//! `--ridge`), the activation bound it needs and the calibration range of its features;
//! `--prior none` gives the format-1 objective `½Σ(f/f_max)²` with `f ≤ f_max`.
//!
//! The calibration set is one trial (`--trial`, og3 by default), several (`--trials`), or a
//! `calibration.toml` (`--calibration`); every fitted part uses all of them
//! ([`genu_host::device::calibrate`]) and the record names them. `--evaluate` also fits on all
//! trials but one and scores device vs full model on the one left out, for each.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use genu_core::contact::{LCP, Trajectory};
use genu_core::reduced::LOAD_FEATURES;
use genu_host::Side;
use genu_host::device::calibrate::{
    self, CalibrationSettings, CalibrationTrial, Pooling as CalibrationPooling, TrialScore,
};
use genu_host::device::reduce::{self, DEFAULT_GROUPS as GROUP_SPECS, PriorTerms};
use genu_host::msk::forces::InverseDynamicsOptions;
use genu_host::msk::forces::contact::{self, ForcesRun};
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::{Solver, StaticOptConfig};
use serde::{Deserialize, Serialize};

use crate::output::{self, Outputs};

/// Standard gravity (m/s²).
const G_M_PER_S2: f64 = 9.81;

/// The `--json` summary of `genu reduce` (keys in alphabetical order).
#[derive(Debug, Clone, Serialize)]
struct ReduceJson {
    activation_max: f64,
    body_weight_n: f64,
    calibration_trials: Vec<TrialJson>,
    evaluation: Option<EvaluationJson>,
    flexion_max_deg: f64,
    full_model_frames_solved: Option<usize>,
    full_model_stance_frames: Option<usize>,
    groups: Vec<GroupJson>,
    load_max: [f64; LOAD_FEATURES],
    load_min: [f64; LOAD_FEATURES],
    prior: &'static str,
    prior_frames: Option<usize>,
    ridge: f64,
    samples: usize,
    weighting: &'static str,
}

/// A calibration trial in `--json`.
#[derive(Debug, Clone, Serialize)]
struct TrialJson {
    activity: String,
    body_weight_n: f64,
    full_model_frames_solved: usize,
    full_model_stance_frames: usize,
    name: String,
    path: String,
    side: &'static str,
}

/// `--evaluate` in `--json`: leave one trial out, and in-sample beside it.
#[derive(Debug, Clone, Serialize)]
struct EvaluationJson {
    in_sample: Vec<ScoreJson>,
    per_trial: Vec<ScoreJson>,
    worst: Option<ScoreJson>,
}

/// One trial's score in `--json`.
#[derive(Debug, Clone, Serialize)]
struct ScoreJson {
    activity: String,
    frames: usize,
    lateral_rmse_bw: f64,
    medial_rmse_bw: f64,
    out_of_calibration_frames: usize,
    trial: String,
    unsolved_frames: usize,
}

impl From<&TrialScore> for ScoreJson {
    fn from(s: &TrialScore) -> Self {
        Self {
            activity: s.activity.clone(),
            frames: s.frames,
            lateral_rmse_bw: s.lateral_rmse_bw,
            medial_rmse_bw: s.medial_rmse_bw,
            out_of_calibration_frames: s.out_of_calibration,
            trial: s.trial.clone(),
            unsolved_frames: s.unsolved,
        }
    }
}

/// One group in `--json`: its members, strength, the fit of its line of action and of its
/// prior (keys in alphabetical order).
#[derive(Debug, Clone, Serialize)]
struct GroupJson {
    direction_max_deg: f64,
    direction_rms_deg: f64,
    f_max_n: f64,
    full_model_mean_force_n: Option<f64>,
    member_weights: Vec<f64>,
    members: Vec<String>,
    moment_arm_max_mm: f64,
    moment_arm_rms_mm: f64,
    name: String,
    point_max_mm: f64,
    point_rms_mm: f64,
    prior_n: [f64; genu_core::reduced::PRIOR_TERMS],
    prior_r_squared: Option<f64>,
    prior_rms_n: Option<f64>,
}

/// The arguments of `genu reduce`.
#[derive(Debug, clap::Args)]
pub struct ReduceArgs {
    /// The full model (gait2392). Default: `gait2392/gait2392_thelen2003muscle.osim` in the
    /// data directory.
    #[arg(long, value_name = "OSIM")]
    model: Option<PathBuf>,
    /// The C3D trial whose markers give the subject's segments (path (a), Grand Challenge marker
    /// set). Default: `gc4-jw/jw_ngait_og3.c3d` in the data directory.
    #[arg(long, value_name = "C3D", conflicts_with_all = ["trials", "calibration"])]
    trial: Option<PathBuf>,
    /// Calibrate on several C3D trials of one subject (same `--side`, `--mass-kg` or each
    /// file's mass).
    #[arg(long, value_name = "C3D", num_args = 1.., conflicts_with = "calibration")]
    trials: Vec<PathBuf>,
    /// Calibrate on the trials a TOML file lists: `[[trial]]` tables with `path` (relative to
    /// the file), `activity`, `side` and `mass-kg` (the last three optional).
    #[arg(long, value_name = "TOML")]
    calibration: Option<PathBuf>,
    /// Also leave one trial out: fit on all calibration trials but one and score device vs
    /// full model on the one left out, for each (needs two trials or more).
    #[arg(long)]
    evaluate: bool,
    /// Ridge weight of the prior fit on standardised features, relative to the number of
    /// frames (0: ordinary least squares).
    #[arg(long, value_name = "WEIGHT", default_value_t = reduce::DEFAULT_RIDGE)]
    ridge: f64,
    /// Contact-point trajectory (`genu fit` output). Default: the generic LCP trajectory.
    #[arg(long, value_name = "TOML")]
    trajectory: Option<PathBuf>,
    /// Body mass (kg): the configuration's body weight. Default: the file's (C3D
    /// PROCESSING:Bodymass); JW's 66.7 kg for the default trial; required for any other file
    /// without one.
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    mass_kg: Option<f64>,
    /// Accept a body mass outside the plausible 10–300 kg.
    #[arg(long)]
    allow_implausible_mass: bool,
    /// The leg (and knee) of the device.
    #[arg(long, value_enum, default_value = "right")]
    side: Side,
    /// Which table of segment inertial parameters (Dumas, Chèze & Verriest 2007).
    #[arg(long, value_enum, default_value = "male")]
    sex: genu_host::msk::segment_inertia::Sex,
    /// The device configuration to write: the binary record, or its TOML view for `.toml`.
    #[arg(long, value_name = "CONFIG")]
    out: PathBuf,
    /// Also write the TOML view beside `--out` (same name, `.toml`).
    #[arg(long)]
    toml: bool,
    /// How the members' lines are pooled into a group's: by the full model's mean stance
    /// forces on the trial (static optimisation, the default) or by max isometric force.
    #[arg(long, value_enum, default_value_t = Pooling::Force)]
    weighting: Pooling,
    /// The full model's static-optimisation solver: genu's own (a frame it cannot certify goes
    /// to clarabel) or clarabel on every frame (the reference).
    #[arg(long, value_enum, default_value = "genu")]
    solver: Solver,
    /// The group-force prior of the device objective, fitted to the full model's group forces
    /// on the trial: the constant and the knee load (default), or none
    /// (the objective ½Σ(f/f_max)², activations ≤ 1).
    #[arg(long, value_enum, default_value_t = Prior::Load)]
    prior: Prior,
    /// Print the groups and fit residuals as JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// `--weighting`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Pooling {
    /// Each member's mean force over the trial's stance in the full model.
    Force,
    /// Each member's max isometric force.
    MaxIsometricForce,
}

/// `--prior`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Prior {
    /// No prior.
    None,
    /// Constant and the six knee-load components.
    Load,
}

impl Pooling {
    fn calibration(self) -> CalibrationPooling {
        match self {
            Self::Force => CalibrationPooling::Force,
            Self::MaxIsometricForce => CalibrationPooling::MaxIsometricForce,
        }
    }
}

impl Prior {
    fn terms(self) -> PriorTerms {
        match self {
            Self::None => PriorTerms::None,
            Self::Load => PriorTerms::Load,
        }
    }
}

/// A `calibration.toml`: the trials of one subject the device model is fitted on.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    trial: Vec<CalibrationEntry>,
}

/// One `[[trial]]` of a `calibration.toml`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct CalibrationEntry {
    /// C3D file, relative to the calibration file's directory unless absolute.
    path: PathBuf,
    /// What the subject did (a label for the reports).
    #[serde(default)]
    activity: Option<String>,
    /// The leg (default: `--side`).
    #[serde(default)]
    side: Option<SideToml>,
    /// Body mass (kg; default: `--mass-kg`, else the file's).
    #[serde(default)]
    mass_kg: Option<f64>,
}

/// `side` in a `calibration.toml`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
enum SideToml {
    Left,
    Right,
}

/// One trial to calibrate on, before it is run.
struct TrialSpec {
    path: PathBuf,
    activity: String,
    side: Side,
    mass_kg: Option<f64>,
    is_default: bool,
}

fn read_calibration(path: &Path, args: &ReduceArgs) -> Result<Vec<TrialSpec>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let file: CalibrationFile = toml::from_str(&text)
        .with_context(|| format!("{}: not a calibration file", path.display()))?;
    anyhow::ensure!(
        !file.trial.is_empty(),
        "{}: no [[trial]] listed",
        path.display()
    );
    let dir = path.parent().unwrap_or(Path::new(""));
    Ok(file
        .trial
        .into_iter()
        .map(|e| TrialSpec {
            path: if e.path.is_absolute() {
                e.path
            } else {
                dir.join(e.path)
            },
            activity: e.activity.unwrap_or_else(|| "unspecified".into()),
            side: match e.side {
                Some(SideToml::Left) => Side::Left,
                Some(SideToml::Right) => Side::Right,
                None => args.side,
            },
            mass_kg: e.mass_kg.or(args.mass_kg),
            is_default: false,
        })
        .collect())
}

fn trial_specs(args: &ReduceArgs) -> Result<Vec<TrialSpec>> {
    if let Some(path) = &args.calibration {
        return read_calibration(path, args);
    }
    let spec = |path: PathBuf, is_default: bool| TrialSpec {
        path,
        activity: "unspecified".into(),
        side: args.side,
        mass_kg: args.mass_kg,
        is_default,
    };
    if !args.trials.is_empty() {
        return Ok(args
            .trials
            .iter()
            .map(|p| spec(p.clone(), crate::forces::is_default_trial(Some(p))))
            .collect());
    }
    let path = or_data(args.trial.as_ref(), "gc4-jw/jw_ngait_og3.c3d");
    Ok(vec![spec(
        path,
        crate::forces::is_default_trial(args.trial.as_deref()),
    )])
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

fn or_data(path: Option<&PathBuf>, relative: &str) -> PathBuf {
    path.cloned()
        .unwrap_or_else(|| genu_host::io::data::data_dir().join(relative))
}

fn trajectory(path: Option<&Path>) -> Result<Trajectory> {
    match path {
        None => Ok(LCP),
        Some(p) => Ok(genu_host::contact_points::trajectory::read_toml(p)?
            .trajectory()
            .with_context(|| format!("{}: trajectory rejected", p.display()))?),
    }
}

/// Runs `genu reduce`.
pub fn run(args: &ReduceArgs) -> Result<()> {
    if let Some(m) = args.mass_kg {
        crate::mass::check_mass_kg(m, args.allow_implausible_mass)?;
    }
    anyhow::ensure!(
        args.ridge.is_finite() && args.ridge >= 0.0,
        "--ridge {}: must be finite and ≥ 0",
        args.ridge
    );
    let model_path = or_data(
        args.model.as_ref(),
        "gait2392/gait2392_thelen2003muscle.osim",
    );
    let specs = trial_specs(args)?;
    anyhow::ensure!(
        !args.evaluate || specs.len() >= 2,
        "--evaluate leaves one trial out: give two calibration trials or more (--trials or --calibration)"
    );
    let mut outputs =
        Outputs::new(std::iter::once(&model_path).chain(specs.iter().map(|s| &s.path)));
    if let Some(input) = &args.trajectory {
        outputs.input(input);
    }
    if let Some(input) = &args.calibration {
        outputs.input(input);
    }
    outputs.file(&args.out)?;
    let toml_view = args.out.with_extension("toml");
    if args.toml {
        outputs.file(&toml_view)?;
    }
    let model = genu_host::io::osim::read(&model_path)?;
    let trajectory = trajectory(args.trajectory.as_deref())?;
    let fits = if args.evaluate { specs.len() + 1 } else { 1 };
    let bar = output::progress_bar(0, "{msg} {bar:40} {pos}/{len} {eta}");
    let mut trials = Vec::with_capacity(specs.len());
    for (i, spec) in specs.iter().enumerate() {
        let name = file_name(&spec.path);
        let trial = crate::forces::read_trial(&spec.path)?;
        let mass_kg = crate::forces::body_mass_kg(
            spec.mass_kg,
            args.allow_implausible_mass,
            &trial,
            spec.is_default,
        )
        .with_context(|| format!("{}: body mass", spec.path.display()))?;
        let options = InverseDynamicsOptions {
            body_mass_kg: mass_kg,
            side: spec.side,
            sex: args.sex,
            ..InverseDynamicsOptions::jw()
        };
        let mut stage = usize::MAX;
        let ForcesRun {
            trial: run,
            leg,
            contact: full,
        } = contact::run_with(
            trial,
            None,
            KneeModel::ContactPoints(trajectory),
            &model,
            &options,
            StaticOptConfig {
                solver: args.solver,
                ..StaticOptConfig::default()
            },
            |s, done| {
                if s != stage {
                    stage = s;
                    let what = if s == 0 {
                        "kinematics"
                    } else {
                        "static optimisation"
                    };
                    bar.set_message(format!("trial {}/{} {name}: {what}", i + 1, specs.len()));
                    bar.set_length(0);
                }
                bar.set_length(bar.length().unwrap_or(0).max(done as u64));
                bar.set_position(done as u64);
            },
        )
        .with_context(|| format!("{}: full model", spec.path.display()))?;
        let stream = genu_host::device::stream::from_inverse_dynamics(&run.dynamics, true);
        trials.push(CalibrationTrial {
            name,
            activity: spec.activity.clone(),
            side: spec.side,
            body_weight_n: (mass_kg * G_M_PER_S2) as f32,
            leg,
            full,
            stream,
        });
    }
    let settings = CalibrationSettings {
        pooling: args.weighting.calibration(),
        terms: args.prior.terms(),
        ridge: args.ridge,
    };
    let refs: Vec<&CalibrationTrial> = trials.iter().collect();
    bar.set_message(format!("fitting the reduced model ({fits} fits)"));
    bar.set_length(fits as u64);
    bar.set_position(0);
    let calibrated = calibrate::calibrate(&refs, &trajectory, &GROUP_SPECS, &settings)
        .with_context(|| format!("{}: reduction", model_path.display()))?;
    bar.set_position(1);
    let evaluation = if args.evaluate {
        Some(
            calibrate::evaluate(&refs, &trajectory, &GROUP_SPECS, &settings, |done, _| {
                bar.set_position(1 + done as u64);
            })
            .context("leave one trial out")?,
        )
    } else {
        None
    };
    bar.finish_and_clear();
    let reduction = &calibrated.reduction;
    let prior = calibrated.prior.as_ref();
    let body_weight_n = calibrated.body_weight_n;
    let config = calibrated.config(&trajectory)?;
    let names = genu_core::reduced::stand_in::GROUP_NAMES;
    let write = |tmp: &Path| {
        Ok(genu_host::device::config::write(
            tmp,
            &config,
            Some(&names),
        )?)
    };
    outputs.stage(&args.out, write)?;
    if args.toml {
        outputs.stage(&toml_view, write)?;
    }
    outputs.commit()?;
    if args.json {
        let groups = reduction
            .groups
            .iter()
            .enumerate()
            .map(|(j, g)| {
                let fit = prior.and_then(|p| p.groups.get(j));
                GroupJson {
                    direction_max_deg: g.direction_max_deg,
                    direction_rms_deg: g.direction_rms_deg,
                    f_max_n: g.f_max_n,
                    full_model_mean_force_n: fit.map(|f| f.mean_n),
                    member_weights: g.weights.clone(),
                    members: g.members.clone(),
                    moment_arm_max_mm: g.moment_arm_max_m * 1e3,
                    moment_arm_rms_mm: g.moment_arm_rms_m * 1e3,
                    name: g.name.clone(),
                    point_max_mm: g.point_max_m * 1e3,
                    point_rms_mm: g.point_rms_m * 1e3,
                    prior_n: g.group.prior_n.map(f64::from),
                    prior_r_squared: fit.map(|f| f.r_squared),
                    prior_rms_n: fit.map(|f| f.rms_n),
                }
            })
            .collect();
        let solved: usize = trials.iter().map(|t| t.full.frames_solved()).sum();
        let stance: usize = trials.iter().map(|t| t.full.frames.len()).sum();
        output::print_json(&ReduceJson {
            activation_max: reduction.activation_max,
            body_weight_n: f64::from(body_weight_n),
            calibration_trials: trials
                .iter()
                .zip(&specs)
                .map(|(t, s)| TrialJson {
                    activity: t.activity.clone(),
                    body_weight_n: f64::from(t.body_weight_n),
                    full_model_frames_solved: t.full.frames_solved(),
                    full_model_stance_frames: t.full.frames.len(),
                    name: t.name.clone(),
                    path: s.path.display().to_string(),
                    side: side_name(t.side),
                })
                .collect(),
            evaluation: evaluation.as_ref().map(|e| EvaluationJson {
                in_sample: e.in_sample.iter().map(ScoreJson::from).collect(),
                per_trial: e.left_out.iter().map(ScoreJson::from).collect(),
                worst: e.worst().map(ScoreJson::from),
            }),
            flexion_max_deg: reduce::FLEXION_MAX_DEG,
            full_model_frames_solved: Some(solved),
            full_model_stance_frames: Some(stance),
            groups,
            load_max: reduction.load_max.map(f64::from),
            load_min: reduction.load_min.map(f64::from),
            prior: args.prior.terms().label(),
            prior_frames: prior.map(|p| p.frames),
            ridge: args.ridge,
            samples: reduce::SAMPLES,
            weighting: calibrated.weighting.label(),
        })?;
    } else {
        print_text(args, &model_path, &trials, &calibrated, evaluation.as_ref());
    }
    Ok(())
}

fn side_name(side: Side) -> &'static str {
    match side {
        Side::Left => "left",
        Side::Right => "right",
    }
}

fn print_scores(title: &str, scores: &[TrialScore]) {
    outln!("{title}");
    outln!(
        "trial                    activity       frames  medial RMSE (BW)  lateral RMSE (BW)  outside calibration"
    );
    for s in scores {
        outln!(
            "{:24} {:13} {:7}  {:16.3}  {:17.3}  {:19}",
            s.trial,
            s.activity,
            s.frames,
            s.medial_rmse_bw,
            s.lateral_rmse_bw,
            s.out_of_calibration
        );
    }
}

fn print_text(
    args: &ReduceArgs,
    model_path: &Path,
    trials: &[CalibrationTrial],
    calibrated: &calibrate::Calibrated,
    evaluation: Option<&calibrate::Evaluation>,
) {
    let reduction = &calibrated.reduction;
    let names: Vec<&str> = trials.iter().map(|t| t.name.as_str()).collect();
    outln!(
        "reduced model of {} on {} ({} groups, 0–{}° in {} samples)",
        model_path.display(),
        names.join(", "),
        reduction.groups.len(),
        reduce::FLEXION_MAX_DEG,
        reduce::SAMPLES
    );
    let solved: usize = trials.iter().map(|t| t.full.frames_solved()).sum();
    let total: usize = trials.iter().map(|t| t.full.frames.len()).sum();
    if args.weighting == Pooling::Force {
        outln!(
            "pooling: members weighted by their mean stance force in the full model \
             ({solved}/{total} stance frames solved); strength: pooled f_max"
        );
    } else {
        outln!("pooling: members weighted by max isometric force; strength: pooled f_max");
    }
    outln!(
        "group                   f_max (N)  point rms/max (mm)  direction rms/max (°)  \
         moment arm rms/max (mm)  member weights"
    );
    for g in &reduction.groups {
        let weights: Vec<String> = g
            .members
            .iter()
            .zip(&g.weights)
            .map(|(m, w)| format!("{m} {w:.0}"))
            .collect();
        outln!(
            "{:22} {:9.0}  {:7.2} {:7.2}      {:7.2} {:7.2}        {:7.2} {:7.2}      {}",
            g.name,
            g.f_max_n,
            g.point_rms_m * 1e3,
            g.point_max_m * 1e3,
            g.direction_rms_deg,
            g.direction_max_deg,
            g.moment_arm_rms_m * 1e3,
            g.moment_arm_max_m * 1e3,
            weights.join(", ")
        );
    }
    match &calibrated.prior {
        Some(p) => {
            outln!(
                "group-force prior ({} terms, ridge {}) fitted to the full model's group forces on {} \
                 stance frames (in-sample); activations bounded by {}",
                p.terms.label(),
                args.ridge,
                p.frames,
                p.activation_max
            );
            outln!("group                   full mean (N)  prior rms (N)  prior R²");
            for f in &p.groups {
                outln!(
                    "{:22} {:13.1}  {:13.1}  {:8.3}",
                    f.name,
                    f.mean_n,
                    f.rms_n,
                    f.r_squared
                );
            }
            let fmt = |v: &[f32; LOAD_FEATURES]| {
                v.iter()
                    .map(|x| format!("{x:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            outln!(
                "calibration range of the load features (F/W in BW, M/W in BW·m, x y z): \
                 min [{}], max [{}]",
                fmt(&reduction.load_min),
                fmt(&reduction.load_max)
            );
        }
        None => outln!("no group-force prior: objective ½Σ(f/f_max)², activations ≤ 1"),
    }
    if let Some(e) = evaluation {
        print_scores(
            "leave one trial out (fitted on the others, device vs full model on the one left out):",
            &e.left_out,
        );
        if let Some(w) = e.worst() {
            outln!(
                "worst left out: {} (medial {:.3} BW, lateral {:.3} BW)",
                w.trial,
                w.medial_rmse_bw,
                w.lateral_rmse_bw
            );
        }
        print_scores("in-sample (fitted on all trials):", &e.in_sample);
    }
    outln!("wrote {}", args.out.display());
}
