//! `genu forces`: the medial and lateral knee contact forces of a gait trial over stance by
//! static optimisation (`genu_host::msk::forces::contact`: kinematics path (a), consistent
//! derivatives, the stance plate's filtered ground reaction, Dumas 2007 inertia, gait2392
//! muscles, clarabel), as `<stem>_forces.csv` / `.sto` (stable names and columns) and the
//! muscle forces as `<stem>_muscle_forces.sto`; the knee loads of the inverse dynamics
//! (`<stem>_knee_loads.csv` / `.sto`) and the device estimator's input stream (`--stream`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use genu_host::Side;
use genu_host::io::implant::body_weight_n;
use genu_host::io::trial::Trial;
use genu_host::msk::forces::contact::{self, FORCES_COLUMNS, ForcesRun};
use genu_host::msk::forces::inverse_dynamics::InverseDynamicsOptions;
use genu_host::msk::gait::StanceCurve;
use genu_host::msk::marker_set::MarkerSet;
use genu_host::msk::newton_euler::KneeLoads;
use genu_host::msk::orthosis::Orthosis;
use genu_host::msk::segment_inertia::Sex;
use genu_host::msk::static_opt::{Solver, StaticOptConfig};
use serde::Serialize;

use crate::exit::{Exit, fail};
use crate::kinematics::knee_model;
use crate::output::{self, Columns, Outputs, Time};
use genu_host::msk::knee_choice::KneeChoice;

/// The trial run when none is given (in the data directory).
pub const DEFAULT_TRIAL: &str = "gc4-jw/jw_ngait_og3.c3d";

/// The muscle model used when none is given (in the data directory).
pub const DEFAULT_OSIM: &str = "gait2392/gait2392_thelen2003muscle.osim";

/// The model and solver arguments shared by `genu forces` and `genu validate`.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Body mass (kg). Default: the file's (C3D PROCESSING:Bodymass); JW's 66.7 kg (data
    /// README) for the default trial; required for any other file without one.
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    pub mass_kg: Option<f64>,
    /// Accept a body mass outside the plausible 10–300 kg.
    #[arg(long)]
    pub allow_implausible_mass: bool,
    /// Which table of segment inertial parameters (Dumas, Chèze & Verriest 2007).
    #[arg(long, value_enum, default_value = "male")]
    pub sex: Sex,
    /// The marker set: a built-in name (grand-challenge, cgm2, plug-in-gait) or a
    /// markers.toml. Default: the first built-in set the trial's labels fit.
    #[arg(long, value_name = "NAME|TOML")]
    pub marker_set: Option<PathBuf>,
    /// trajectory.toml for `--knee pcp`.
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    /// The leg.
    #[arg(long, value_enum, default_value = "right")]
    pub side: Side,
    /// The OpenSim model of the muscles (gait2392). Default: the data directory's.
    #[arg(long, value_name = "OSIM")]
    pub osim: Option<PathBuf>,
    /// Static-optimisation settings (TOML: objective, upper-bound, [weights]). Default:
    /// Moissenet et al. 2014, condition 2.
    #[arg(long, value_name = "TOML")]
    pub static_opt: Option<PathBuf>,
    /// The static-optimisation solver: genu's own (dual Newton, a frame it cannot certify goes
    /// to clarabel) or clarabel on every frame (the reference). Overrides the TOML's `solver`.
    /// Default: genu.
    #[arg(long, value_enum)]
    pub solver: Option<Solver>,
}

impl ModelArgs {
    /// The inverse-dynamics options for `trial` (JW's processing, with the subject's mass, sex
    /// and leg): the mass from `--mass-kg`, else the file's, else JW's for the default trial
    /// (`default_trial`), else an error; a mass outside the plausible range is refused unless
    /// `--allow-implausible-mass`.
    pub fn options(&self, trial: &Trial, default_trial: bool) -> Result<InverseDynamicsOptions> {
        let mass_kg = body_mass_kg(
            self.mass_kg,
            self.allow_implausible_mass,
            trial,
            default_trial,
        )?;
        Ok(InverseDynamicsOptions {
            body_mass_kg: mass_kg,
            side: self.side,
            sex: self.sex,
            ..InverseDynamicsOptions::jw()
        })
    }

    /// The marker set given, if any.
    pub fn marker_set(&self) -> Result<Option<MarkerSet>> {
        self.marker_set
            .as_deref()
            .map(MarkerSet::named_or_read)
            .transpose()
            .context("--marker-set")
    }

    /// The static-optimisation settings.
    pub fn static_opt(&self) -> Result<StaticOptConfig> {
        let mut config = match &self.static_opt {
            Some(p) => StaticOptConfig::read(p)?,
            None => StaticOptConfig::default(),
        };
        if let Some(solver) = self.solver {
            config.solver = solver;
        }
        Ok(config)
    }

    /// The muscle model's path.
    pub fn osim_path(&self) -> PathBuf {
        self.osim
            .clone()
            .unwrap_or_else(|| genu_host::io::data::data_dir().join(DEFAULT_OSIM))
    }

    /// The files these arguments read (never outputs).
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut inputs = vec![self.osim_path()];
        inputs.extend(self.trajectory.iter().cloned());
        inputs.extend(self.static_opt.iter().cloned());
        inputs
    }

    /// The muscle model.
    pub fn osim(&self) -> Result<genu_host::io::osim::Model> {
        let path = self.osim_path();
        genu_host::io::osim::read(&path)
            .with_context(|| format!("cannot read the muscle model {}", path.display()))
    }
}

/// The body mass (kg) of [`genu_host::msk::body_mass::body_mass_kg`], its note on stderr; a
/// wrong value given or read is a command-line error (exit 2).
pub fn body_mass_kg(
    given: Option<f64>,
    allow_implausible: bool,
    trial: &Trial,
    default_trial: bool,
) -> Result<f64> {
    let mass =
        genu_host::msk::body_mass::body_mass_kg(given, allow_implausible, trial, default_trial)
            .map_err(crate::mass::mass_error)?;
    if let Some(note) = &mass.note {
        errln!("note: {note}");
    }
    Ok(mass.kg)
}

pub use genu_host::msk::body_mass::is_default_trial;

/// Reads a C3D trial, with the file named in the error.
pub fn read_trial(path: &Path) -> Result<Trial> {
    genu_host::io::c3d::read_c3d(path).with_context(|| format!("cannot read {}", path.display()))
}

/// Runs the whole pipeline for one knee with a progress bar (hidden off a terminal); what the
/// marker set's resolution did, the muscles left out and the failed frames are reported on
/// stderr.
pub fn run_pipeline(
    trial: &Trial,
    knee: KneeChoice,
    model: &ModelArgs,
    osim: &genu_host::io::osim::Model,
    options: &InverseDynamicsOptions,
) -> Result<ForcesRun> {
    let bar = output::progress_bar(0, "{msg} {bar:40} {pos}/{len} frames {eta}");
    let run = run_pipeline_on(trial, knee, model, osim, options, &bar, "");
    bar.finish_and_clear();
    run
}

/// [`run_pipeline`] on `bar` (its message `label` then the stage, its length and position the
/// frames of the stage), which it leaves running; the reports go to stderr around it.
pub fn run_pipeline_on(
    trial: &Trial,
    knee: KneeChoice,
    model: &ModelArgs,
    osim: &genu_host::io::osim::Model,
    options: &InverseDynamicsOptions,
    bar: &indicatif::ProgressBar,
    label: &str,
) -> Result<ForcesRun> {
    let knee_model = knee_model(knee, model.trajectory.as_deref())?;
    let set = model.marker_set()?;
    let config = model.static_opt()?;
    let name = knee.name();
    bar.set_length(0);
    bar.set_position(0);
    bar.set_message(format!("{label}{name} kinematics"));
    let mut stage = 0;
    let path = trial.source.clone();
    let run = contact::run_with(
        trial.clone(),
        set.as_ref(),
        knee_model,
        osim,
        options,
        config,
        |s, done| {
            if s != stage {
                stage = s;
                bar.set_message(format!("{label}{name} static optimisation"));
                bar.set_length(0);
            }
            bar.set_length(bar.length().unwrap_or(0).max(done as u64));
            bar.set_position(done as u64);
        },
    )
    .with_context(|| format!("{name} knee"))?;
    bar.suspend(|| {
        crate::kinematics::warn_outliers(&path, &run.trial.trial, &run.trial.kinematics);
        for note in &run.trial.labels.notes {
            errln!("note: {}: {note}", path.display());
        }
        for m in &run.leg.skipped {
            errln!("warning: {name}: left out of the model: {m}");
        }
        for f in &run.contact.frames {
            if let Err(e) = &f.outcome {
                errln!("warning: {name}: {}: {e}", path.display());
            }
        }
    });
    Ok(run)
}

/// Plans `<stem>_forces.csv`, `<stem>_forces.sto` and `<stem>_muscle_forces.sto` in `dir`.
///
/// # Errors
/// As [`Outputs::file`].
pub fn plan_forces(outputs: &mut Outputs, dir: &Path, stem: &str) -> Result<[PathBuf; 3]> {
    Ok([
        outputs.file(dir.join(format!("{stem}_forces.csv")))?,
        outputs.file(dir.join(format!("{stem}_forces.sto")))?,
        outputs.file(dir.join(format!("{stem}_muscle_forces.sto")))?,
    ])
}

/// Writes the files of [`plan_forces`]: `<stem>_forces.csv` and `.sto` (one row per stance
/// frame, failed frames with NaN forces and their status) and `<stem>_muscle_forces.sto`.
pub fn write_forces(
    outputs: &mut Outputs,
    [csv_path, sto_path, muscles_path]: &[PathBuf; 3],
    stem: &str,
    run: &ForcesRun,
    mass_kg: f64,
) -> Result<()> {
    let frames = &run.contact.frames;
    let nan = f64::NAN;
    let forces = run.forces_table(mass_kg);
    let status = forces.status;
    let mut table = Columns::new(forces.numbers);
    outputs.stage(csv_path, |tmp| {
        table.write_csv(
            tmp,
            Some((FORCES_COLUMNS[FORCES_COLUMNS.len() - 1], &status)),
        )
    })?;

    // The .sto: numbers only, so the status is a code (1 solved, 0 failed).
    let solved = frames
        .iter()
        .map(|f| if f.outcome.is_ok() { 1.0 } else { 0.0 })
        .collect();
    table.push("solved", solved);
    let title = format!("{stem} knee contact forces (genu forces)");
    outputs.stage(sto_path, |tmp| {
        table.write_sto(tmp, &title, Time::First, None)
    })?;

    let mut muscles = Columns::new([("time", frames.iter().map(|f| f.time_s).collect())]);
    for (j, name) in run.contact.muscles.iter().enumerate() {
        let forces = frames
            .iter()
            .map(|f| f.outcome.as_ref().map_or(nan, |s| s.muscle_forces_n[j]))
            .collect();
        muscles.push(name.clone(), forces);
    }
    let title = format!("{stem} muscle forces, N (genu forces)");
    outputs.stage(muscles_path, |tmp| {
        muscles.write_sto(tmp, &title, Time::First, None)
    })
}

/// The `--json` summary of a run's contact forces (keys in alphabetical order, as printed).
#[derive(Debug, Clone, Serialize)]
pub struct ContactSummary {
    /// The stance frames that failed: frame, status and why.
    pub failed_frames: Vec<FailedFrame>,
    /// Stance frames.
    pub frames: usize,
    /// Stance frames solved.
    pub frames_solved: usize,
    /// Largest equilibrium residual of a solved frame (N).
    pub max_equilibrium_residual: f64,
    /// Musculotendon units in the model.
    pub muscles: usize,
    /// pk1, pk2 and impulse of each curve over stance; `null` without a solved stance.
    pub peaks: Option<CompartmentPeaks>,
    /// The units left out of the model, and why.
    pub skipped_muscles: Vec<String>,
}

/// A stance frame the static optimisation did not solve.
#[derive(Debug, Clone, Serialize)]
pub struct FailedFrame {
    /// Why, in words.
    pub error: String,
    /// The trial frame (0-based).
    pub frame: usize,
    /// The failure's status word.
    pub status: &'static str,
}

/// The peaks of the medial, lateral and total curves.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CompartmentPeaks {
    /// Lateral.
    pub lateral: CurvePeaks,
    /// Medial.
    pub medial: CurvePeaks,
    /// Total.
    pub total: CurvePeaks,
}

/// pk1 and pk2 of a force curve over stance (N, BW, % stance) and its impulse.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CurvePeaks {
    /// Impulse over stance (N·s).
    pub impulse_n_s: f64,
    /// First peak (BW).
    pub pk1_bw: f64,
    /// First peak (N).
    pub pk1_n: f64,
    /// Where the first peak is (% stance).
    pub pk1_pct: f64,
    /// Second peak (BW).
    pub pk2_bw: f64,
    /// Second peak (N).
    pub pk2_n: f64,
    /// Where the second peak is (% stance).
    pub pk2_pct: f64,
}

impl CurvePeaks {
    fn of(curve: &StanceCurve, bw: f64) -> Self {
        let p = curve.peaks();
        Self {
            impulse_n_s: curve.impulse(),
            pk1_bw: p.pk1 / bw,
            pk1_n: p.pk1,
            pk1_pct: p.pk1_pct,
            pk2_bw: p.pk2 / bw,
            pk2_n: p.pk2,
            pk2_pct: p.pk2_pct,
        }
    }
}

impl ContactSummary {
    /// The summary of `run` for a subject of `mass_kg`.
    pub fn of(run: &ForcesRun, mass_kg: f64) -> Self {
        let c = &run.contact;
        let bw = body_weight_n(mass_kg);
        let peaks =
            c.stance_curves(&run.trial.dynamics.stance)
                .ok()
                .map(|[medial, lateral, total]| CompartmentPeaks {
                    lateral: CurvePeaks::of(&lateral, bw),
                    medial: CurvePeaks::of(&medial, bw),
                    total: CurvePeaks::of(&total, bw),
                });
        Self {
            failed_frames: c
                .frames
                .iter()
                .filter_map(|f| {
                    f.outcome.as_ref().err().map(|e| FailedFrame {
                        error: e.to_string(),
                        frame: f.frame,
                        status: e.status(),
                    })
                })
                .collect(),
            frames: c.frames.len(),
            frames_solved: c.frames_solved(),
            max_equilibrium_residual: c.max_equilibrium_residual(),
            muscles: c.muscles.len(),
            peaks,
            skipped_muscles: run.leg.skipped.iter().map(ToString::to_string).collect(),
        }
    }
}

/// The `--json` summary of `genu forces` (keys in alphabetical order).
#[derive(Debug, Clone, Serialize)]
struct ForcesSummary {
    axial_force_n_max: f64,
    contact: ContactSummary,
    frames: usize,
    kam_nm_max: f64,
    kfm_nm_max: f64,
    knee: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    orthosis: Option<OrthosisSummary>,
    stance_end_s: f64,
    stance_frames: usize,
    stance_plate: usize,
    stance_start_s: f64,
}

/// The orthosis of a `genu forces --orthosis` run.
#[derive(Debug, Clone, Serialize)]
struct OrthosisSummary {
    /// The largest abduction moment of the brace over stance (N·m).
    abduction_nm_max: f64,
    /// The brace file.
    file: String,
}

/// The arguments of `genu forces`.
#[derive(Debug, clap::Args)]
pub struct ForcesArgs {
    /// The C3D trial (Grand Challenge marker set). Default: JW's `gc4-jw/jw_ngait_og3.c3d` in
    /// the data directory.
    trial: Option<PathBuf>,
    /// The knee joint.
    #[arg(long, value_enum, default_value = "lcp")]
    knee: KneeChoice,
    #[command(flatten)]
    model: ModelArgs,
    /// Also write the estimator's input stream (time, flexion, knee load in the tibia frame).
    #[arg(long, value_name = "STREAM.csv")]
    stream: Option<PathBuf>,
    /// Only the stance frames in the stream (default: the whole trial; in swing the load is
    /// the shank and foot's weight and inertia).
    #[arg(long)]
    stream_stance_only: bool,
    /// Output directory (created if needed). Default: the current directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// An unloader knee orthosis worn on the leg (brace.toml: strap positions and the abduction
    /// moment; genu_host::msk::orthosis): its straps load the thigh and the shank in the
    /// inverse dynamics and the static optimisation.
    #[arg(long, value_name = "TOML")]
    orthosis: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

/// Reads `--orthosis` (the error names the file and the key).
pub fn read_orthosis(path: &Path) -> Result<Orthosis> {
    Ok(Orthosis::read(path)?)
}

/// The knee-load columns of `<stem>_knee_loads.csv` (one row per trial frame).
const KNEE_LOAD_COLUMNS: [&str; 9] = [
    "time_s",
    "stance_pct",
    "knee_flexion_deg",
    "force_x_n",
    "force_y_n",
    "force_z_n",
    "kam_nm",
    "kfm_nm",
    "rotation_nm",
];

/// Runs `genu forces`.
pub fn run(args: &ForcesArgs) -> Result<()> {
    let trial_path = args
        .trial
        .clone()
        .unwrap_or_else(|| genu_host::io::data::data_dir().join(DEFAULT_TRIAL));
    let trial = read_trial(&trial_path)?;
    let mut options = args
        .model
        .options(&trial, is_default_trial(args.trial.as_deref()))?;
    options.orthosis = args.orthosis.as_deref().map(read_orthosis).transpose()?;
    let mut outputs = Outputs::new(args.model.inputs());
    outputs.input(&trial_path);
    if let Some(o) = &args.orthosis {
        outputs.input(o);
    }
    let dir = outputs.dir(args.out.as_deref())?;
    let stem = output::stem(&trial_path);
    let forces_paths = plan_forces(&mut outputs, &dir, &stem)?;
    let csv_path = outputs.file(dir.join(format!("{stem}_knee_loads.csv")))?;
    let sto_path = outputs.file(dir.join(format!("{stem}_knee_loads.sto")))?;
    if let Some(stream_path) = &args.stream {
        outputs.file(stream_path)?;
    }
    let osim = args.model.osim()?;
    let forces = run_pipeline(&trial, args.knee, &args.model, &osim, &options)?;
    let d = &forces.trial.dynamics;
    let mass_kg = options.body_mass_kg;
    no_result(&forces)?;

    let span = (d.stance.end_s - d.stance.start_s).max(f64::MIN_POSITIVE);
    let stance_pct = |t: f64, in_stance: bool| {
        if in_stance {
            (t - d.stance.start_s) / span * 100.0
        } else {
            f64::NAN
        }
    };

    write_forces(&mut outputs, &forces_paths, &stem, &forces, mass_kg)?;
    let rows: Vec<[f64; 9]> = d
        .frames
        .iter()
        .map(|f| {
            let l = &f.loads;
            [
                f.time_s,
                stance_pct(f.time_s, f.in_stance),
                f.flexion_rad.to_degrees(),
                l.force_tibia_n.x,
                l.force_tibia_n.y,
                l.force_tibia_n.z,
                l.kam_nm,
                l.kfm_nm,
                l.rotation_nm,
            ]
        })
        .collect();
    let mut loads = Columns::new(
        KNEE_LOAD_COLUMNS
            .iter()
            .enumerate()
            .map(|(k, name)| (*name, rows.iter().map(|r| r[k]).collect())),
    );
    if options.orthosis.is_some() {
        loads.push(
            "brace_abduction_nm",
            d.frames
                .iter()
                .map(|f| f.brace.map_or(0.0, |b| b.abduction_nm))
                .collect(),
        );
    }
    outputs.stage(&csv_path, |tmp| loads.write_csv(tmp, None))?;
    let title = format!("{stem} knee loads (genu forces)");
    outputs.stage(&sto_path, |tmp| {
        loads.write_sto(tmp, &title, Time::First, Some(true))
    })?;

    if let Some(stream_path) = &args.stream {
        let rows = genu_host::device::stream::from_inverse_dynamics(d, args.stream_stance_only);
        let window = if args.stream_stance_only {
            "stance frames only"
        } else {
            "every frame of the trial (swing: no ground reaction)"
        };
        // The data directory's files are named relative to it (machine independent).
        let data_dir = genu_host::io::data::data_dir();
        let shown = trial_path.strip_prefix(&data_dir).map_or_else(
            |_| trial_path.display().to_string(),
            |p| format!("<data>/{}", p.display()),
        );
        let source = format!(
            "source: {shown}, {} leg, {} kg, {window}",
            args.model.side.name(),
            mass_kg
        );
        let command = format!(
            "made by: {}",
            std::env::args().collect::<Vec<_>>().join(" ")
        );
        let conventions = "knee load of the thigh on the shank at the knee centre, tibia frame (X anterior, Y proximal, Z right), moment internal (genu_core::reduced)";
        outputs.stage(stream_path, |tmp| {
            Ok(genu_host::device::stream::write(
                tmp,
                &rows,
                &[&source, &command, conventions],
            )?)
        })?;
    }
    outputs.commit()?;

    let max = |f: fn(&KneeLoads) -> f64| {
        d.stance_frames()
            .map(|k| f(&k.loads))
            .fold(f64::NAN, f64::max)
    };
    let summary = ForcesSummary {
        axial_force_n_max: max(|l| -l.force_tibia_n.y),
        contact: ContactSummary::of(&forces, mass_kg),
        frames: d.frames.len(),
        kam_nm_max: max(|l| l.kam_nm),
        kfm_nm_max: max(|l| l.kfm_nm),
        knee: args.knee.name(),
        orthosis: options.orthosis.as_ref().map(|o| OrthosisSummary {
            abduction_nm_max: d
                .stance_frames()
                .map(|f| f.brace.map_or(0.0, |b| b.abduction_nm))
                .fold(0.0, f64::max),
            file: o.source.display().to_string(),
        }),
        stance_end_s: d.stance.end_s,
        stance_frames: d.stance_frames().count(),
        stance_plate: d.stance.plate + 1,
        stance_start_s: d.stance.start_s,
    };
    if args.json {
        output::print_json(&summary)?;
        return partial(&forces);
    }
    outln!(
        "{} frames, stance {:.3}-{:.3} s on plate {} ({} frames)",
        summary.frames,
        summary.stance_start_s,
        summary.stance_end_s,
        summary.stance_plate,
        summary.stance_frames
    );
    outln!(
        "stance maxima: KAM {:.1} N·m, KFM {:.1} N·m, axial force {:.0} N",
        summary.kam_nm_max,
        summary.kfm_nm_max,
        summary.axial_force_n_max
    );
    if let Some(o) = &summary.orthosis {
        outln!(
            "orthosis {}: abduction moment up to {:.1} N·m over stance",
            o.file,
            o.abduction_nm_max
        );
    }
    let c = &summary.contact;
    outln!(
        "{} knee: {}/{} stance frames solved, max equilibrium residual {:.1e} N",
        summary.knee,
        c.frames_solved,
        c.frames,
        c.max_equilibrium_residual
    );
    let peaks = c.peaks.map(|p| [p.medial, p.lateral, p.total]);
    for (k, name) in ["medial", "lateral", "total"].into_iter().enumerate() {
        let p = peaks.map(|p| p[k]);
        outln!(
            "{name:>7}: pk1 {:.2} BW at {}%, pk2 {:.2} BW at {}%",
            p.map_or(f64::NAN, |p| p.pk1_bw),
            output::json_number(p.map(|p| p.pk1_pct)),
            p.map_or(f64::NAN, |p| p.pk2_bw),
            output::json_number(p.map(|p| p.pk2_pct))
        );
    }
    for p in forces_paths.iter().chain([&csv_path, &sto_path]) {
        outln!("-> {}", p.display());
    }
    if let Some(s) = &args.stream {
        outln!("-> {}", s.display());
    }
    partial(&forces)
}

/// Why a run is not a result: no stance frame solved (exit 6, nothing written), with the count
/// per failure and the first failure's words.
pub fn no_result(run: &ForcesRun) -> Result<()> {
    let c = &run.contact;
    if c.frames_solved() > 0 {
        return Ok(());
    }
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for f in &c.frames {
        if let Err(e) = &f.outcome {
            *counts.entry(e.status()).or_default() += 1;
        }
    }
    let counts: Vec<String> = counts.iter().map(|(s, n)| format!("{n} {s}")).collect();
    let first = c
        .frames
        .iter()
        .find_map(|f| f.outcome.as_ref().err())
        .map_or_else(String::new, |e| format!("; the first: {e}"));
    Err(fail(
        Exit::NoResult,
        format_args!(
            "no stance frame solved ({} frames: {}){first}",
            c.frames.len(),
            counts.join(", ")
        ),
    ))
}

/// A run whose outputs were written but where some stance frames failed: exit 5, counted.
pub fn partial(run: &ForcesRun) -> Result<()> {
    let c = &run.contact;
    let failed = c.frames.len() - c.frames_solved();
    if failed == 0 {
        return Ok(());
    }
    Err(fail(
        Exit::Partial,
        format_args!(
            "{failed} of {} stance frames failed (their status is in the CSV; the peaks are \
             over the {} solved, failed frames bridged)",
            c.frames.len(),
            c.frames_solved()
        ),
    ))
}
