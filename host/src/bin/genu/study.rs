//! `genu study trials.toml`: a list of trials through the contact-force pipeline of `genu
//! forces` ([`crate::forces::run_pipeline_on`], one piece of code), the outcome table and the
//! thesis's regression per activity ([`genu_host::msk::study`]).
//!
//! # Outputs (in `--out DIR`)
//! - `study.csv`: one row per trial and compartment ([`STUDY_COLUMNS`]; numbers in full
//!   precision, NaN where a trial failed; the last column the trial's message);
//! - `study_regression.csv`: one row per model and coefficient (a skipped model: one row with
//!   its reason);
//! - `study.md`: the table, the trials' messages and the regressions, for reading;
//! - `forces/<id>_forces.csv`, `.sto` and `<id>_muscle_forces.sto`: each trial's forces over
//!   stance, the files `genu forces` writes (only for the trials with a result).
//!
//! # Exit codes
//! 0 every trial `ok`; 5 some trial `partial` or `failed` (everything written, the rows say
//! which and why); 6 no trial gave a result (nothing written; each trial's reason on stderr);
//! 3 the study file is wrong (nothing run, nothing written: the error names the trial and the
//! key); 4 an output cannot be written.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use genu_host::msk::study::{
    self, STUDY_COLUMNS, STUDY_TEXT_COLUMNS, Study, StudyRegression, StudyRow, StudyTrial,
    TrialOutcome, TrialResult, TrialStatus,
};
use serde::Serialize;

use crate::exit::{Exit, fail};
use crate::forces::{self, ModelArgs};
use crate::output::{self, Outputs};

/// The arguments of `genu study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// The study: trials.toml (its format: `genu_host::msk::study`; paths relative to it).
    trials: PathBuf,
    /// Output directory (created if needed). Default: the current directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print the trials' outcomes and the regressions as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// A trial in `--json` (keys in alphabetical order).
#[derive(Debug, Serialize)]
struct TrialJson<'a> {
    activity: &'a str,
    condition: &'a str,
    id: &'a str,
    knee: &'static str,
    mass_kg: Option<f64>,
    message: &'a str,
    orthosis: Option<String>,
    outcome: Option<&'a TrialOutcome>,
    path: String,
    side: &'static str,
    status: TrialStatus,
    subject: &'a str,
}

/// The `--json` summary (keys in alphabetical order).
#[derive(Debug, Serialize)]
struct StudyJson<'a> {
    regressions: &'a [StudyRegression],
    study: String,
    trials: Vec<TrialJson<'a>>,
}

/// The model arguments `genu forces` would take for `trial`.
fn model_args(study: &Study, trial: &StudyTrial) -> ModelArgs {
    ModelArgs {
        mass_kg: trial.mass_kg,
        allow_implausible_mass: false,
        sex: trial.sex,
        marker_set: trial.marker_set.clone(),
        trajectory: trial.trajectory.clone(),
        side: trial.side,
        osim: study.osim.clone(),
        static_opt: study.static_opt.clone(),
        solver: study.solver,
    }
}

/// Runs one trial: its result, and its run when there is one.
fn run_trial(
    study: &Study,
    trial: &StudyTrial,
    osim: &genu_host::io::osim::Model,
    bar: &indicatif::ProgressBar,
    label: &str,
) -> (
    TrialResult,
    Option<genu_host::msk::forces::contact::ForcesRun>,
) {
    let model = model_args(study, trial);
    let mut mass_kg = f64::NAN;
    let mut attempt = || -> Result<(TrialOutcome, genu_host::msk::forces::contact::ForcesRun)> {
        let c3d = forces::read_trial(&trial.path)?;
        anyhow::ensure!(
            trial.mass_kg.is_some() || c3d.subject.body_mass_kg.is_some(),
            "no body mass: give `mass-kg` to the trial or to its subject ([subjects.{}]); {} has \
             none (no PROCESSING:Bodymass)",
            trial.subject,
            trial.path.display()
        );
        let mut options = bar.suspend(|| model.options(&c3d, false))?;
        mass_kg = options.body_mass_kg;
        options.orthosis = trial.orthosis.clone();
        let run = forces::run_pipeline_on(&c3d, trial.knee, &model, osim, &options, bar, label)?;
        forces::no_result(&run)?;
        let points = study::location_trajectory(trial.knee, trial.trajectory.as_deref())?;
        let outcome = TrialOutcome::of(&run, mass_kg, points.as_ref())?;
        Ok((outcome, run))
    };
    match attempt() {
        Ok((outcome, run)) => (
            TrialResult::new(trial.clone(), mass_kg, Ok(outcome)),
            Some(run),
        ),
        Err(e) => (
            TrialResult::new(trial.clone(), mass_kg, Err(crate::exit::message(&e))),
            None,
        ),
    }
}

/// Runs `genu study`.
pub fn run(args: &StudyArgs) -> Result<()> {
    let study = Study::read(&args.trials)?;
    let mut outputs = Outputs::new([&args.trials]);
    for t in &study.trials {
        outputs.input(&t.path);
        for p in t
            .trajectory
            .iter()
            .chain(t.orthosis.iter().map(|o| &o.source))
        {
            outputs.input(p);
        }
    }
    for p in study.osim.iter().chain(&study.static_opt) {
        outputs.input(p);
    }
    let dir = outputs.dir(args.out.as_deref())?;
    let csv_path = outputs.file(dir.join("study.csv"))?;
    let regression_path = outputs.file(dir.join("study_regression.csv"))?;
    let md_path = outputs.file(dir.join("study.md"))?;
    let mut forces_paths = Vec::with_capacity(study.trials.len());
    for t in &study.trials {
        forces_paths.push(forces::plan_forces(
            &mut outputs,
            &dir.join("forces"),
            &t.id,
        )?);
    }
    // One muscle model for every trial.
    let osim = model_args(&study, &study.trials[0]).osim()?;

    let bar = output::progress_bar(0, "{msg} {bar:40} {pos}/{len} frames {eta}");
    let n = study.trials.len();
    let mut results = Vec::with_capacity(n);
    for (k, (trial, paths)) in study.trials.iter().zip(&forces_paths).enumerate() {
        let label = format!("[{}/{n} {}] ", k + 1, trial.id);
        let (result, run) = run_trial(&study, trial, &osim, &bar, &label);
        if let Some(run) = run {
            forces::write_forces(&mut outputs, paths, &trial.id, &run, result.mass_kg)?;
        }
        if result.status != TrialStatus::Ok {
            bar.suspend(|| {
                errln!(
                    "warning: {}: {}: {}: {}",
                    study.source.display(),
                    trial.place(),
                    result.status.name(),
                    result.message
                );
            });
        }
        results.push(result);
    }
    bar.finish_and_clear();
    if results.iter().all(|r| r.status == TrialStatus::Failed) {
        // Exit 6 writes nothing (the reasons are on stderr, one per trial).
        return exit_status(&results);
    }

    let regressions = study::regressions(&results);
    let rows: Vec<StudyRow> = results.iter().flat_map(TrialResult::rows).collect();
    outputs.write(&csv_path, |w| write_table(w, &rows))?;
    outputs.write(&regression_path, |w| write_regressions(w, &regressions))?;
    let md = markdown(&study, &results, &rows, &regressions);
    outputs.write(&md_path, |w| std::io::Write::write_all(w, md.as_bytes()))?;
    outputs.commit()?;

    if args.json {
        let trials = results
            .iter()
            .map(|r| TrialJson {
                activity: &r.trial.activity,
                condition: &r.trial.condition,
                id: &r.trial.id,
                knee: r.trial.knee.name(),
                mass_kg: r.mass_kg.is_finite().then_some(r.mass_kg),
                message: &r.message,
                orthosis: r
                    .trial
                    .orthosis
                    .as_ref()
                    .map(|o| o.source.display().to_string()),
                outcome: r.outcome.as_ref(),
                path: r.trial.path.display().to_string(),
                side: r.trial.side.name(),
                status: r.status,
                subject: &r.trial.subject,
            })
            .collect();
        output::print_json(&StudyJson {
            regressions: &regressions,
            study: study.source.display().to_string(),
            trials,
        })?;
    } else {
        for r in &results {
            let pk = |k: usize| {
                r.outcome.as_ref().map_or(String::new(), |o| {
                    let c = &o.compartments[k].force_n;
                    format!(
                        "pk1 {:.2} BW, pk2 {:.2} BW",
                        c.pk1 / o.body_weight_n,
                        c.pk2 / o.body_weight_n
                    )
                })
            };
            let mut line = format!("{:>12} {:>8}:", r.trial.id, r.status.name());
            if r.outcome.is_some() {
                let _ = write!(line, " medial {}; lateral {}", pk(0), pk(1));
            }
            if !r.message.is_empty() {
                let _ = write!(line, " ({})", r.message);
            }
            outln!("{line}");
        }
        let fitted = regressions.iter().filter(|r| r.fit.is_some()).count();
        outln!(
            "regression: {fitted} of {} models fitted (study.md says why the others were skipped)",
            regressions.len()
        );
        for p in [&csv_path, &regression_path, &md_path] {
            outln!("-> {}", p.display());
        }
        outln!("-> {}", dir.join("forces").display());
    }
    exit_status(&results)
}

/// The study's exit (module docs).
fn exit_status(results: &[TrialResult]) -> Result<()> {
    let count = |s: TrialStatus| results.iter().filter(|r| r.status == s).count();
    let (partial, failed) = (count(TrialStatus::Partial), count(TrialStatus::Failed));
    if failed == results.len() {
        return Err(fail(
            Exit::NoResult,
            format_args!(
                "no trial of the {} gave a result (study.csv says why)",
                failed
            ),
        ));
    }
    if partial + failed > 0 {
        return Err(fail(
            Exit::Partial,
            format_args!(
                "{partial} trial(s) partial and {failed} failed of {} (their rows say why)",
                results.len()
            ),
        ));
    }
    Ok(())
}

/// A CSV cell: quoted when it holds a comma, a quote or a line break.
fn cell(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// A number in full precision (the shortest text that reads back to the same `f64`).
fn number(v: f64) -> String {
    format!("{v}")
}

/// `study.csv`.
fn write_table(w: &mut impl std::io::Write, rows: &[StudyRow]) -> std::io::Result<()> {
    writeln!(w, "{}", STUDY_COLUMNS.join(","))?;
    for r in rows {
        let mut cells: Vec<String> = r.text.iter().map(|t| cell(t)).collect();
        cells.extend(r.numbers.iter().map(|&v| number(v)));
        cells.push(cell(&r.message));
        debug_assert_eq!(cells.len(), STUDY_COLUMNS.len());
        writeln!(w, "{}", cells.join(","))?;
    }
    Ok(())
}

/// The columns of `study_regression.csv`.
const REGRESSION_COLUMNS: [&str; 14] = [
    "activity",
    "response",
    "term",
    "estimate",
    "std_error",
    "t",
    "p",
    "vif",
    "observations",
    "df_residual",
    "r_squared",
    "r_squared_adjusted",
    "left_out",
    "skipped",
];

/// `study_regression.csv`.
fn write_regressions(
    w: &mut impl std::io::Write,
    regressions: &[StudyRegression],
) -> std::io::Result<()> {
    writeln!(w, "{}", REGRESSION_COLUMNS.join(","))?;
    for r in regressions {
        let head = format!("{},{}", cell(&r.activity), r.response.name());
        let left_out = cell(&r.left_out.join(" "));
        match &r.fit {
            Some(fit) => {
                for c in &fit.coefficients {
                    writeln!(
                        w,
                        "{head},{},{},{},{},{},{},{},{},{},{},{left_out},",
                        c.name,
                        number(c.estimate),
                        number(c.std_error),
                        number(c.t),
                        number(c.p),
                        c.vif.map_or_else(String::new, number),
                        fit.observations,
                        fit.df_residual,
                        number(fit.r_squared),
                        number(fit.r_squared_adjusted),
                    )?;
                }
            }
            None => writeln!(
                w,
                "{head},,,,,,,{},,,,{left_out},{}",
                r.observations,
                cell(r.skipped.as_deref().unwrap_or(""))
            )?,
        }
    }
    Ok(())
}

/// A number for reading (`–` for NaN).
fn shown(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "–".to_string()
    }
}

/// `study.md`.
fn markdown(
    study: &Study,
    results: &[TrialResult],
    rows: &[StudyRow],
    regressions: &[StudyRegression],
) -> String {
    let mut md = String::new();
    let name = output::file_name(&study.source);
    let _ = writeln!(md, "# Study {name}\n");
    let _ = writeln!(
        md,
        "{} trials through `genu forces`' pipeline (genu {}). Peaks over 0–50 % (pk1) and \
         50–100 % (pk2) of stance; BW = m g; MR = medial / total at the row's peak; KAM, KFM: \
         external adduction and flexion moments (pk1, pk2 over the same halves); contact points: \
         tibia frame, AP anterior and ML lateral positive, mm (medial point shown). Full \
         precision and every column: `study.csv`.\n",
        results.len(),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        md,
        "| trial | activity | condition | compartment | status | pk1 (N) | pk1 (BW) | pk1 (%) \
         | pk2 (N) | pk2 (BW) | pk2 (%) | impulse (BW·s) | MR pk1 | MR pk2 | KAM pk1 (N·m) \
         | KAM pk2 (N·m) | KFM pk1 (N·m) | KFM pk2 (N·m) | medial CP ML pk1 (mm) \
         | medial CP AP pk1 (mm) |"
    );
    let _ = writeln!(md, "|{}", "---|".repeat(20));
    let col = |name: &str| {
        STUDY_COLUMNS
            .iter()
            .position(|c| *c == name)
            .map_or(usize::MAX, |k| k - STUDY_TEXT_COLUMNS)
    };
    for r in rows {
        let v =
            |name: &str, d: usize| shown(r.numbers.get(col(name)).copied().unwrap_or(f64::NAN), d);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.text[0],
            r.text[2],
            r.text[3],
            r.text[7],
            r.text[8],
            v("pk1_n", 0),
            v("pk1_bw", 2),
            v("pk1_pct", 0),
            v("pk2_n", 0),
            v("pk2_bw", 2),
            v("pk2_pct", 0),
            v("impulse_bw_s", 3),
            v("mr_pk1", 3),
            v("mr_pk2", 3),
            v("kam_pk1_nm", 1),
            v("kam_pk2_nm", 1),
            v("kfm_pk1_nm", 1),
            v("kfm_pk2_nm", 1),
            v("medial_cp_ml_pk1_mm", 1),
            v("medial_cp_ap_pk1_mm", 1),
        );
    }
    let notes: Vec<&TrialResult> = results.iter().filter(|r| !r.message.is_empty()).collect();
    if !notes.is_empty() {
        let _ = writeln!(md, "\n## Trials not `ok`\n");
        for r in notes {
            let _ = writeln!(
                md,
                "- {} ({}): **{}**: {}",
                r.trial.id,
                r.trial.path.display(),
                r.status.name(),
                r.message
            );
        }
    }
    let _ = writeln!(md, "\n## Regression\n");
    let _ = writeln!(
        md,
        "Ordinary least squares with an intercept, per activity and pooled (`all`), on the `ok` \
         trials, two observations each (pk1 and pk2): `mr` (MR at the total force's peaks), \
         `medial` and `lateral` (the peaks in BW) on that peak's KAM and KFM (N·m) and the \
         compartment's contact point ML and AP (mm; `mr`: the medial point). Predictors that are \
         the same in every observation are left out.\n"
    );
    for r in regressions {
        let _ = write!(md, "### {}: {}\n\n", r.activity, r.response.name());
        if !r.left_out.is_empty() {
            let _ = writeln!(md, "Left out (constant): {}.\n", r.left_out.join(", "));
        }
        match (&r.fit, &r.skipped) {
            (Some(fit), _) => {
                let _ = writeln!(
                    md,
                    "{} observations ({}), {} residual degrees of freedom, R² {:.4}, adjusted R² \
                     {:.4}, residual standard error {:.4}.\n",
                    fit.observations,
                    r.trials.join(", "),
                    fit.df_residual,
                    fit.r_squared,
                    fit.r_squared_adjusted,
                    fit.residual_std_error
                );
                let _ = writeln!(md, "| term | estimate | std. error | t | p | VIF |");
                let _ = writeln!(md, "|---|---|---|---|---|---|");
                for c in &fit.coefficients {
                    let _ = writeln!(
                        md,
                        "| {} | {:.6} | {:.6} | {:.3} | {:.4} | {} |",
                        c.name,
                        c.estimate,
                        c.std_error,
                        c.t,
                        c.p,
                        c.vif.map_or_else(|| "–".to_string(), |v| format!("{v:.2}"))
                    );
                }
                let _ = writeln!(md);
            }
            (None, skipped) => {
                let _ = writeln!(
                    md,
                    "Skipped: {} ({} observations).\n",
                    skipped.as_deref().unwrap_or("not fitted"),
                    r.observations
                );
            }
        }
    }
    md
}
