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
//! the same static optimisation's group forces ([`Reduction::fit_prior`]), and the activation
//! bound it needs; `--prior none` gives the format-1 objective `½Σ(f/f_max)²` with `f ≤ f_max`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use genu_core::contact::{LCP, Trajectory};
use genu_core::estimator::DEFAULT_GROUPS;
use genu_host::Side;
use genu_host::device::reduce::{
    self, DEFAULT_GROUPS as GROUP_SPECS, PriorTerms, Reduction, Weighting,
};
use genu_host::msk::forces::InverseDynamicsOptions;
use genu_host::msk::forces::contact::{self, ForcesRun};
use genu_host::msk::leg::Leg;
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::{Solver, StaticOptConfig};
use serde::Serialize;

use crate::output::{self, Outputs};

/// Standard gravity (m/s²).
const G_M_PER_S2: f64 = 9.81;

/// The `--json` summary of `genu reduce` (keys in alphabetical order).
#[derive(Debug, Clone, Serialize)]
struct ReduceJson {
    activation_max: f64,
    body_weight_n: f64,
    flexion_max_deg: f64,
    full_model_frames_solved: Option<usize>,
    full_model_stance_frames: Option<usize>,
    groups: Vec<GroupJson>,
    prior: &'static str,
    prior_frames: Option<usize>,
    samples: usize,
    weighting: &'static str,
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
    #[arg(long, value_name = "C3D")]
    trial: Option<PathBuf>,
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

impl Prior {
    fn terms(self) -> PriorTerms {
        match self {
            Self::None => PriorTerms::None,
            Self::Load => PriorTerms::Load,
        }
    }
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
    let model_path = or_data(
        args.model.as_ref(),
        "gait2392/gait2392_thelen2003muscle.osim",
    );
    let trial_path = or_data(args.trial.as_ref(), "gc4-jw/jw_ngait_og3.c3d");
    let mut outputs = Outputs::new([&model_path, &trial_path]);
    if let Some(input) = &args.trajectory {
        outputs.input(input);
    }
    outputs.file(&args.out)?;
    let toml_view = args.out.with_extension("toml");
    if args.toml {
        outputs.file(&toml_view)?;
    }
    let trial = crate::forces::read_trial(&trial_path)?;
    let mass_kg = crate::forces::body_mass_kg(
        args.mass_kg,
        args.allow_implausible_mass,
        &trial,
        crate::forces::is_default_trial(args.trial.as_deref()),
    )?;
    let side = args.side;
    let model = genu_host::io::osim::read(&model_path)?;
    let trajectory = trajectory(args.trajectory.as_deref())?;
    let body_weight_n = (mass_kg * G_M_PER_S2) as f32;
    let needs_full = args.weighting == Pooling::Force || args.prior != Prior::None;
    let (leg, weighting, full) = if needs_full {
        let options = InverseDynamicsOptions {
            body_mass_kg: mass_kg,
            side,
            sex: args.sex,
            ..InverseDynamicsOptions::jw()
        };
        let knee = KneeModel::ContactPoints(trajectory);
        let ForcesRun {
            trial: run,
            leg,
            contact: full,
        } = contact::run_with(
            trial,
            None,
            knee,
            &model,
            &options,
            StaticOptConfig {
                solver: args.solver,
                ..StaticOptConfig::default()
            },
            |_, _| {},
        )?;
        let weighting = match args.weighting {
            Pooling::MaxIsometricForce => Weighting::MaxIsometricForce,
            Pooling::Force => Weighting::mean_stance_forces(&full, side).with_context(|| {
                format!(
                    "{}: no stance frame of the static optimisation solved",
                    trial_path.display()
                )
            })?,
        };
        let stream = genu_host::device::stream::from_inverse_dynamics(&run.dynamics, true);
        (leg, weighting, Some((full, stream)))
    } else {
        let leg = Leg::from_markers(&model, &trial.markers, side)
            .with_context(|| format!("{}: subject's segments", trial_path.display()))?;
        (leg, Weighting::MaxIsometricForce, None)
    };
    let mut reduction: Reduction = reduce::reduce(&leg, &trajectory, &GROUP_SPECS, &weighting)
        .with_context(|| format!("{}: reduction", model_path.display()))?;
    let prior = match &full {
        Some((full, stream)) if args.prior != Prior::None => Some(
            reduction
                .fit_prior(full, stream, body_weight_n, args.prior.terms(), |_| true)
                .with_context(|| format!("{}: group-force prior", trial_path.display()))?,
        ),
        _ => None,
    };
    let full_frames = full
        .as_ref()
        .map(|(f, _)| (f.frames_solved(), f.frames.len()));
    let config = reduction.config::<DEFAULT_GROUPS>(&trajectory, body_weight_n)?;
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
                let fit = prior.as_ref().and_then(|p| p.groups.get(j));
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
        output::print_json(&ReduceJson {
            activation_max: reduction.activation_max,
            body_weight_n: f64::from(body_weight_n),
            flexion_max_deg: reduce::FLEXION_MAX_DEG,
            full_model_frames_solved: full_frames.map(|f| f.0),
            full_model_stance_frames: full_frames.map(|f| f.1),
            groups,
            prior: args.prior.terms().label(),
            prior_frames: prior.as_ref().map(|p| p.frames),
            samples: reduce::SAMPLES,
            weighting: weighting.label(),
        })?;
    } else {
        println!(
            "reduced model of {} on {} ({} groups, 0–{}° in {} samples)",
            model_path.display(),
            trial_path.display(),
            reduction.groups.len(),
            reduce::FLEXION_MAX_DEG,
            reduce::SAMPLES
        );
        match full_frames.filter(|_| args.weighting == Pooling::Force) {
            Some((solved, total)) => println!(
                "pooling: members weighted by their mean stance force in the full model \
                 ({solved}/{total} stance frames solved); strength: pooled f_max"
            ),
            None => {
                println!("pooling: members weighted by max isometric force; strength: pooled f_max")
            }
        }
        println!(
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
            println!(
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
        match &prior {
            Some(p) => {
                println!(
                    "group-force prior ({} terms) fitted to the full model's group forces on {} \
                     stance frames (in-sample); activations bounded by {}",
                    p.terms.label(),
                    p.frames,
                    p.activation_max
                );
                println!("group                   full mean (N)  prior rms (N)  prior R²");
                for f in &p.groups {
                    println!(
                        "{:22} {:13.1}  {:13.1}  {:8.3}",
                        f.name, f.mean_n, f.rms_n, f.r_squared
                    );
                }
            }
            None => println!("no group-force prior: objective ½Σ(f/f_max)², activations ≤ 1"),
        }
        println!("wrote {}", args.out.display());
    }
    Ok(())
}
