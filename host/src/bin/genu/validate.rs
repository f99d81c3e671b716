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
    Agreement, COMPARTMENTS, CompartmentAgreement, compartments, implant_curves,
};
use genu_host::plot::{self, LATERAL_COLOUR, MEDIAL_COLOUR, Peaks, Series, TOTAL_COLOUR};
use serde::Serialize;

use crate::forces::{
    CompartmentPeaks, ContactSummary, DEFAULT_TRIAL, ModelArgs, run_pipeline, write_forces,
};
use crate::kinematics::KneeChoice;
use crate::output::{self, Columns, Time};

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
    frames_solved: usize,
    lateral: Option<AgreementJson>,
    max_equilibrium_residual: f64,
    medial: Option<AgreementJson>,
    peaks: Option<CompartmentPeaks>,
    total: Option<AgreementJson>,
}

impl ModelJson {
    fn new(c: &ContactSummary, a: Option<&CompartmentAgreement>) -> Self {
        Self {
            frames: c.frames,
            frames_solved: c.frames_solved,
            lateral: a.map(|a| (&a.lateral).into()),
            max_equilibrium_residual: c.max_equilibrium_residual,
            medial: a.map(|a| (&a.medial).into()),
            peaks: a.and(c.peaks),
            total: a.map(|a| (&a.total).into()),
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
    plot::force_curves(&series, "stance (%)", "contact force (BW)", title, path)
        .with_context(|| format!("cannot draw {}", path.display()))
}

/// Writes the stance curves of one model with the measured ones: `<stem>_<model>_stance.csv`
/// and `.sto` (the `.sto` time column is the time within stance, s).
fn write_curves(
    dir: &Path,
    stem: &str,
    predicted: &[StanceCurve; 3],
    measured: &[StanceCurve; 3],
    mass_kg: f64,
) -> Result<[PathBuf; 2]> {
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
    let csv = dir.join(format!("{stem}_stance.csv"));
    table.write_csv(&csv, None)?;
    let duration = predicted[0].duration_s;
    let time: Vec<f64> = percent().iter().map(|p| p / 100.0 * duration).collect();
    let sto = dir.join(format!("{stem}_stance.sto"));
    let title = format!("{stem} contact forces over stance (genu validate)");
    table.write_sto(&sto, &title, Time::Given(&time), None)?;
    Ok([csv, sto])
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
    let mut knees = args.knee.clone();
    if knees.is_empty() {
        knees = vec![KneeChoice::Lcp, KneeChoice::Spp];
        if args.model.trajectory.is_some() {
            knees.push(KneeChoice::Pcp);
        }
    }
    let trial_data = crate::forces::read_trial(&trial)?;
    let options = args.model.options(
        &trial_data,
        crate::forces::is_default_trial(args.trial.as_deref()),
    )?;
    let mass_kg = options.body_mass_kg;
    let osim = args.model.osim()?;
    let dir = output::out_dir(args.out.as_deref())?;
    let stem = output::stem(&trial);
    let bw = body_weight_n(mass_kg);

    let mut summary: BTreeMap<String, Entry> = BTreeMap::new();
    let mut peaks: Vec<(&'static str, [genu_host::msk::gait::Peaks; 3])> = Vec::new();
    let mut table_rows = Vec::new();
    let mut written = Vec::new();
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
        written.extend(write_forces(&dir, &model_stem, &forces, mass_kg)?);
        let c = ContactSummary::of(&forces, mass_kg);
        // Failed frames are never filled in: without solved frames over the whole stance there
        // is no curve to compare, and the model is reported without an agreement.
        let predicted = match forces.contact.stance_curves(stance) {
            Ok(p) => p,
            Err(e) => {
                eprintln!(
                    "warning: {name}: no agreement: {}/{} stance frames solved ({e})",
                    forces.contact.frames_solved(),
                    forces.contact.frames.len()
                );
                summary.insert(
                    name.to_owned(),
                    Entry::Model(Box::new(ModelJson::new(&c, None))),
                );
                continue;
            }
        };
        let a: CompartmentAgreement = compartments(&predicted, &measured, mass_kg)?;
        written.extend(write_curves(
            &dir,
            &model_stem,
            &predicted,
            &measured,
            mass_kg,
        )?);
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{model_stem}_validation.{ext}"));
            plot_model(
                &path,
                &format!("{stem}: {name} knee vs implant"),
                &predicted,
                &measured,
                mass_kg,
            )?;
            written.push(path);
        }
        summary.insert(
            name.to_owned(),
            Entry::Model(Box::new(ModelJson::new(&c, Some(&a)))),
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
    let csv = dir.join(format!("{stem}_validation.csv"));
    let mut w = output::create(&csv)?;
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
    w.flush()
        .with_context(|| format!("cannot write {}", csv.display()))?;
    written.push(csv);

    if args.json {
        return output::print_json(&summary);
    }
    println!(
        "{}: {} kg ({bw:.1} N); RMSE and peak errors over stance against {}",
        trial.display(),
        mass_kg,
        implant_path.display()
    );
    for (model, compartment, x) in &table_rows {
        println!(
            "{model:>14} {compartment:>7}: RMSE {:6.1} N = {:.3} BW, R² {:.3}, pk1 {:+6.1} %, pk2 {:+6.1} %",
            x.rmse_n, x.rmse_bw, x.r2, x.pk1_error_pct, x.pk2_error_pct
        );
    }
    for p in &written {
        println!("-> {}", p.display());
    }
    Ok(())
}
