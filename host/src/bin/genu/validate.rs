//! `genu validate`: the contact forces of a trial for several knee models (LCP, SPP, and PCP with
//! `--trajectory`) against the instrumented implant's measured forces over stance: RMSE (N, BW),
//! R², peak errors per compartment (`genu_host::msk::validate`), the model-to-model peak
//! differences, a PNG and an SVG plot per model, and every output as CSV and `.sto`. `--json`
//! prints one object per knee model (stable keys).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use genu_host::io::implant::{body_weight_n, read_implant_csv};
use genu_host::msk::gait::StanceCurve;
use genu_host::msk::validate::{
    Agreement, COMPARTMENTS, CompartmentAgreement, agreement, compartments, implant_curves,
};
use genu_host::plot::{self, LATERAL_COLOUR, MEDIAL_COLOUR, Peaks, Series, TOTAL_COLOUR};
use serde::Serialize;

use crate::exit::{Exit, WithExit, fail};
use crate::forces::{
    CompartmentPeaks, ContactSummary, DEFAULT_TRIAL, ModelArgs, plan_forces, run_pipeline,
    write_forces,
};
use crate::kinematics::{KneeChoice, knee_model};
use crate::output::{self, Columns, Outputs, Time};

/// The implant forces of the default trial (in the data directory).
pub const DEFAULT_IMPLANT: &str = "gc4-jw/jw_ngait_og3_knee_forces.csv";

/// The arguments of `genu validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// The C3D trial (Grand Challenge marker set). Default: JW's og3 in the data directory.
    trial: Option<PathBuf>,
    /// The implant's measured forces of the same trial (GC4 CSV). Default: JW og3's, when the
    /// trial is the default one.
    #[arg(long, value_name = "CSV")]
    implant_forces: Option<PathBuf>,
    /// Knee models to run (comma-separated). Default: lcp,spp, and pcp with `--trajectory`.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "MODELS")]
    knee: Vec<KneeChoice>,
    #[command(flatten)]
    model: ModelArgs,
    /// Output directory (created if needed). Default: the current directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print the JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

/// The agreement of one compartment, as `--json` writes it (keys in alphabetical order).
#[derive(Debug, Clone, Copy, Serialize)]
struct AgreementJson {
    determination: f64,
    pk1_error_n: f64,
    pk1_error_pct: f64,
    pk2_error_n: f64,
    pk2_error_pct: f64,
    r2: f64,
    rmse_bw: f64,
    rmse_n: f64,
}

impl From<&Agreement> for AgreementJson {
    fn from(a: &Agreement) -> Self {
        Self {
            determination: a.determination,
            pk1_error_n: a.pk1_error_n,
            pk1_error_pct: a.pk1_error_pct,
            pk2_error_n: a.pk2_error_n,
            pk2_error_pct: a.pk2_error_pct,
            r2: a.r2,
            rmse_bw: a.rmse_bw,
            rmse_n: a.rmse_n,
        }
    }
}

/// One knee model in `--json`: its agreement per compartment (`null` when the stance did not
/// solve) and its run's frames, residual and peaks.
#[derive(Debug, Clone, Serialize)]
struct ModelJson {
    frames: usize,
    /// Points the agreement was computed on (the 101 points of the stance curve, or the solved
    /// frames); `null` without an agreement.
    frames_scored: Option<usize>,
    frames_solved: usize,
    lateral: Option<AgreementJson>,
    max_equilibrium_residual: f64,
    medial: Option<AgreementJson>,
    peaks: Option<CompartmentPeaks>,
    /// `stance_curve` or `solved_frames`; `null` without an agreement.
    scored_on: Option<&'static str>,
    total: Option<AgreementJson>,
}

impl ModelJson {
    fn new(c: &ContactSummary, a: Option<&CompartmentAgreement>) -> Self {
        Self {
            frames: c.frames,
            frames_scored: None,
            frames_solved: c.frames_solved,
            lateral: a.map(|a| (&a.lateral).into()),
            max_equilibrium_residual: c.max_equilibrium_residual,
            medial: a.map(|a| (&a.medial).into()),
            peaks: a.and(c.peaks),
            scored_on: None,
            total: a.map(|a| (&a.total).into()),
        }
    }

    fn scored(self, points: usize, on: &'static str) -> Self {
        Self {
            frames_scored: Some(points),
            scored_on: Some(on),
            ..self
        }
    }
}

/// An entry of the `--json` object: a knee model, or `model_differences`.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
enum Entry {
    Model(Box<ModelJson>),
    /// `<model>_minus_<first>` → `<compartment>_pk{1,2}_bw` → difference (BW).
    Differences(BTreeMap<String, BTreeMap<String, f64>>),
}

/// The 0–100 % grid of a stance curve.
fn percent() -> Vec<f64> {
    (0..genu_host::msk::gait::STANCE_POINTS)
        .map(|i| i as f64)
        .collect()
}

/// One model's plot: predicted (solid) and measured (dashed) medial, lateral and total in BW
/// over % stance, pk1 and pk2 marked.
fn plot_model(
    path: &Path,
    title: &str,
    predicted: &[StanceCurve; 3],
    measured: &[StanceCurve; 3],
    mass_kg: f64,
) -> Result<()> {
    let colours = [MEDIAL_COLOUR, LATERAL_COLOUR, TOTAL_COLOUR];
    let mut series = Vec::new();
    for (i, name) in COMPARTMENTS.iter().enumerate() {
        let p = predicted[i].in_bw(mass_kg).values;
        let m = measured[i].in_bw(mass_kg).values;
        series.push(Series::new(*name, percent(), p, colours[i]).with_peaks(Peaks::Halves));
        series.push(Series::new(format!("{name} (implant)"), percent(), m, colours[i]).dashed());
    }
    Ok(plot::force_curves(
        &series,
        "stance (%)",
        "contact force (BW)",
        title,
        path,
    )?)
}

/// Writes the stance curves of one model with the measured ones: `<stem>_<model>_stance.csv`
/// and `.sto` (the `.sto` time column is the time within stance, s).
fn write_curves(
    outputs: &mut Outputs,
    [csv, sto]: &[PathBuf; 2],
    stem: &str,
    predicted: &[StanceCurve; 3],
    measured: &[StanceCurve; 3],
    mass_kg: f64,
) -> Result<()> {
    let bw = body_weight_n(mass_kg);
    let mut table = Columns::new([("stance_pct", percent())]);
    for (i, name) in COMPARTMENTS.iter().enumerate() {
        for (kind, c) in [("predicted", &predicted[i]), ("measured", &measured[i])] {
            table.push(format!("{name}_{kind}_n"), c.values.clone());
            table.push(
                format!("{name}_{kind}_bw"),
                c.values.iter().map(|v| v / bw).collect(),
            );
        }
    }
    outputs.stage(csv, |tmp| table.write_csv(tmp, None))?;
    let duration = predicted[0].duration_s;
    let time: Vec<f64> = percent().iter().map(|p| p / 100.0 * duration).collect();
    let title = format!("{stem} contact forces over stance (genu validate)");
    outputs.stage(sto, |tmp| {
        table.write_sto(tmp, &title, Time::Given(&time), None)
    })
}

/// Runs `genu validate`.
pub fn run(args: &ValidateArgs) -> Result<()> {
    let data = genu_host::io::data::data_dir();
    let trial = args
        .trial
        .clone()
        .unwrap_or_else(|| data.join(DEFAULT_TRIAL));
    let implant_path = match (&args.implant_forces, &args.trial) {
        (Some(p), _) => p.clone(),
        (None, None) => data.join(DEFAULT_IMPLANT),
        (None, Some(_)) => anyhow::bail!("--implant-forces CSV is needed with a given trial"),
    };
    let implant = read_implant_csv(&implant_path)
        .with_context(|| format!("cannot read {}", implant_path.display()))?;
    if args.model.side == genu_host::Side::Left {
        // An implant CSV does not say which knee it instruments; the shared data's (JW's, DM's)
        // are right knees (data README), so a left leg against one is most likely a mistake.
        errln!(
            "warning: --side left: {} holds one instrumented knee's forces and does not say              which; the Grand Challenge implants (JW, DM) are right knees, so make sure this              one is a left knee",
            implant_path.display()
        );
    }
    let mut knees = args.knee.clone();
    if knees.is_empty() {
        knees = vec![KneeChoice::Lcp, KneeChoice::Spp];
        if args.model.trajectory.is_some() {
            knees.push(KneeChoice::Pcp);
        }
    }
    // Every option and output is checked before the first model runs.
    let trial_data = crate::forces::read_trial(&trial)?;
    let options = args.model.options(
        &trial_data,
        crate::forces::is_default_trial(args.trial.as_deref()),
    )?;
    let mass_kg = options.body_mass_kg;
    for &knee in &knees {
        knee_model(knee, args.model.trajectory.as_deref()).exit(Exit::Usage)?;
    }
    let mut outputs = Outputs::new(args.model.inputs());
    outputs.input(&trial);
    outputs.input(&implant_path);
    let dir = outputs.dir(args.out.as_deref())?;
    let stem = output::stem(&trial);
    let mut planned = BTreeMap::new();
    for &knee in &knees {
        let model_stem = format!("{stem}_{}", knee.name());
        let forces = plan_forces(&mut outputs, &dir, &model_stem)?;
        let curves = [
            outputs.file(dir.join(format!("{model_stem}_stance.csv")))?,
            outputs.file(dir.join(format!("{model_stem}_stance.sto")))?,
        ];
        let plots = [
            outputs.file(dir.join(format!("{model_stem}_validation.png")))?,
            outputs.file(dir.join(format!("{model_stem}_validation.svg")))?,
        ];
        planned.insert(knee.name(), (forces, curves, plots));
    }
    let csv = outputs.file(dir.join(format!("{stem}_validation.csv")))?;
    let osim = args.model.osim()?;
    let bw = body_weight_n(mass_kg);

    let mut summary: BTreeMap<String, Entry> = BTreeMap::new();
    let mut peaks: Vec<(&'static str, [genu_host::msk::gait::Peaks; 3])> = Vec::new();
    let mut table_rows = Vec::new();
    let mut written = Vec::new();
    let mut incomplete = Vec::new();
    for knee in knees {
        let name = knee.name();
        let forces = run_pipeline(&trial_data, knee, &args.model, &osim, &options)?;
        let stance = &forces.trial.dynamics.stance;
        let measured = implant_curves(
            &implant,
            forces.trial.trial.rate_hz(),
            stance.start_s,
            stance.end_s,
        )
        .with_context(|| format!("{}: implant over stance", implant_path.display()))?;
        let model_stem = format!("{stem}_{name}");
        let Some((forces_paths, curves_paths, plot_paths)) = planned.get(name) else {
            anyhow::bail!("internal: no outputs planned for {name}");
        };
        write_forces(&mut outputs, forces_paths, &model_stem, &forces, mass_kg)?;
        written.extend(forces_paths.iter().cloned());
        let c = ContactSummary::of(&forces, mass_kg);
        // Failed frames are never filled in: without solved frames over the whole stance there
        // is no curve to compare, and the model is reported without an agreement.
        let (solved, frames) = (forces.contact.frames_solved(), forces.contact.frames.len());
        if solved < frames {
            incomplete.push(format!("{name} {solved}/{frames}"));
        }
        let predicted = match forces.contact.stance_curves(stance) {
            Ok(p) => p,
            Err(e) => {
                // The solved frames do not span the stance: scored on those frames alone.
                let scored = on_solved_frames(&forces, &measured, mass_kg);
                let entry = match &scored {
                    Some((a, n)) => {
                        errln!(
                            "warning: {name}: {solved}/{frames} stance frames solved ({e}): \
                             RMSE and R² over the {n} solved frames only, no peaks"
                        );
                        for (compartment, x) in
                            COMPARTMENTS.iter().zip([a.medial, a.lateral, a.total])
                        {
                            table_rows.push((name, *compartment, x));
                        }
                        ModelJson::new(&c, Some(a)).scored(*n, "solved_frames")
                    }
                    None => {
                        errln!(
                            "warning: {name}: no agreement: {solved}/{frames} stance frames solved ({e})"
                        );
                        ModelJson::new(&c, None)
                    }
                };
                summary.insert(name.to_owned(), Entry::Model(Box::new(entry)));
                continue;
            }
        };
        let a: CompartmentAgreement = compartments(&predicted, &measured, mass_kg)?;
        write_curves(
            &mut outputs,
            curves_paths,
            &model_stem,
            &predicted,
            &measured,
            mass_kg,
        )?;
        written.extend(curves_paths.iter().cloned());
        for path in plot_paths {
            let title = format!("{stem}: {name} knee vs implant");
            outputs.stage(path, |tmp| {
                plot_model(tmp, &title, &predicted, &measured, mass_kg)
            })?;
            written.push(path.clone());
        }
        summary.insert(
            name.to_owned(),
            Entry::Model(Box::new(
                ModelJson::new(&c, Some(&a)).scored(percent().len(), "stance_curve"),
            )),
        );
        for (compartment, x) in COMPARTMENTS.iter().zip([a.medial, a.lateral, a.total]) {
            table_rows.push((name, *compartment, x));
        }
        peaks.push((name, predicted.clone().map(|c| c.peaks())));
    }
    // Model-to-model peak differences (BW), every pair against the first model.
    if let Some((first, base)) = peaks.first().copied() {
        let mut diffs = BTreeMap::new();
        for (name, p) in &peaks[1..] {
            let mut o = BTreeMap::new();
            for (i, compartment) in COMPARTMENTS.iter().enumerate() {
                o.insert(
                    format!("{compartment}_pk1_bw"),
                    (p[i].pk1 - base[i].pk1) / bw,
                );
                o.insert(
                    format!("{compartment}_pk2_bw"),
                    (p[i].pk2 - base[i].pk2) / bw,
                );
            }
            diffs.insert(format!("{name}_minus_{first}"), o);
        }
        summary.insert("model_differences".to_owned(), Entry::Differences(diffs));
    }
    outputs.write(&csv, |w| {
    writeln!(
        w,
        "model,compartment,rmse_n,rmse_bw,r2,determination,pk1_error_pct,pk2_error_pct,pk1_error_n,pk2_error_n"
    )?;
    for (model, compartment, x) in &table_rows {
        writeln!(
            w,
            "{model},{compartment},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            x.rmse_n,
            x.rmse_bw,
            x.r2,
            x.determination,
            x.pk1_error_pct,
            x.pk2_error_pct,
            x.pk1_error_n,
            x.pk2_error_n
        )?;
    }
    Ok(())
    })?;
    written.push(csv);
    outputs.commit()?;

    let outcome = if incomplete.is_empty() {
        Ok(())
    } else if table_rows.is_empty() {
        Err(fail(
            Exit::NoResult,
            format_args!(
                "no model could be scored (stance frames solved: {})",
                incomplete.join(", ")
            ),
        ))
    } else {
        Err(fail(
            Exit::Partial,
            format_args!(
                "stance frames failed (solved: {}); see the warnings for how each was scored",
                incomplete.join(", ")
            ),
        ))
    };
    if args.json {
        output::print_json(&summary)?;
        return outcome;
    }
    outln!(
        "{}: {} kg ({bw:.1} N); RMSE and peak errors over stance against {}",
        trial.display(),
        mass_kg,
        implant_path.display()
    );
    for (model, compartment, x) in &table_rows {
        outln!(
            "{model:>14} {compartment:>7}: RMSE {:6.1} N = {:.3} BW, R² {:.3}, pk1 {:+6.1} %, pk2 {:+6.1} %",
            x.rmse_n,
            x.rmse_bw,
            x.r2,
            x.pk1_error_pct,
            x.pk2_error_pct
        );
    }
    for p in &written {
        outln!("-> {}", p.display());
    }
    outcome
}

/// The agreement over the solved stance frames alone: each solved frame's forces against the
/// measured curve at its % stance (linear between the 1 % points); RMSE and R² only, the peak
/// errors NaN (the frames need not hold the peaks). `None` with fewer than 3 solved frames.
fn on_solved_frames(
    run: &genu_host::msk::forces::contact::ForcesRun,
    measured: &[StanceCurve; 3],
    mass_kg: f64,
) -> Option<(CompartmentAgreement, usize)> {
    let mut predicted: [Vec<f64>; 3] = Default::default();
    let mut at: [Vec<f64>; 3] = Default::default();
    for (f, s) in run.contact.solved() {
        let pct = f.stance_pct;
        if !(0.0..=100.0).contains(&pct) {
            continue;
        }
        for (i, value) in [s.medial_n, s.lateral_n, s.total_n()]
            .into_iter()
            .enumerate()
        {
            let curve = &measured[i].values;
            let k = (pct.floor() as usize).min(curve.len().saturating_sub(2));
            let frac = pct - k as f64;
            let (a, b) = (curve.get(k)?, curve.get(k + 1)?);
            predicted[i].push(value);
            at[i].push(a + frac * (b - a));
        }
    }
    let n = predicted[0].len();
    if n < 3 {
        return None;
    }
    let curve = |values: &Vec<f64>| StanceCurve {
        values: values.clone(),
        duration_s: measured[0].duration_s,
    };
    let score = |i: usize| {
        agreement(&curve(&predicted[i]), &curve(&at[i]), mass_kg)
            .ok()
            .map(|a| Agreement {
                pk1_error_pct: f64::NAN,
                pk2_error_pct: f64::NAN,
                pk1_error_n: f64::NAN,
                pk2_error_n: f64::NAN,
                ..a
            })
    };
    Some((
        CompartmentAgreement {
            medial: score(0)?,
            lateral: score(1)?,
            total: score(2)?,
        },
        n,
    ))
}
