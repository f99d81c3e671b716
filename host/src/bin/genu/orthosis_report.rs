//! `genu orthosis-report`: one trial with and without an unloader brace through `genu forces`'
//! pipeline ([`crate::forces::run_pipeline`], one piece of code), into one folder: `report.md`
//! with the peak changes (N and BW), the medial ratio and KAM; the figures `forces.png/.svg`
//! (medial, lateral and total over stance, with and without) and `kam.png/.svg`; both runs'
//! forces files (`without/`, `with/`); and, given the contact tables of the two pose sets, the
//! contact-point shifts and minimum-distance changes of `genu compare`
//! ([`genu_host::contact_points::compare`]) as `contact_shift.csv` and in the report.
//!
//! The outcomes are those of `genu study` ([`genu_host::msk::study::TrialOutcome`]): peaks over
//! 0–50 % and 50–100 % of stance, MR at the total force's peaks, KAM/KFM peaks over the same
//! halves. Force bands (the uncertainty of the forces) are not available: genu has no
//! uncertainty analysis yet, and the report says so.
//!
//! Exit codes: as `genu forces` (5 when a condition has failed frames, everything written; 6
//! when a condition solved nothing, nothing written).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use genu_host::contact_points::compare::{self, Comparison};
use genu_host::contact_points::contact::Compartment;
use genu_host::msk::forces::contact::ForcesRun;
use genu_host::msk::gait::{STANCE_POINTS, StanceCurve};
use genu_host::msk::knee_choice::KneeChoice;
use genu_host::msk::orthosis::{AbductionMoment, Orthosis};
use genu_host::msk::study::{self, COMPARTMENTS, TrialOutcome};
use genu_host::plot::{self, LATERAL_COLOUR, MEDIAL_COLOUR, Peaks, Series, TOTAL_COLOUR};
use serde::Serialize;

use crate::forces::{self, ModelArgs};
use crate::output::{self, Outputs};

/// The arguments of `genu orthosis-report`.
#[derive(Debug, clap::Args)]
pub struct OrthosisReportArgs {
    /// The C3D trial. Default: JW's `gc4-jw/jw_ngait_og3.c3d` in the data directory.
    #[arg(long, value_name = "C3D")]
    trial: Option<PathBuf>,
    /// The brace (brace.toml, as `genu forces --orthosis`).
    #[arg(long, value_name = "TOML")]
    orthosis: PathBuf,
    /// The knee joint.
    #[arg(long, value_enum, default_value = "lcp")]
    knee: KneeChoice,
    #[command(flatten)]
    model: ModelArgs,
    /// The contact table (`genu contact --out`) of the pose set without the brace; with
    /// `--contact-with`, the report adds the contact-point shifts and minimum-distance changes.
    #[arg(long, value_name = "CSV", requires = "contact_with")]
    contact_without: Option<PathBuf>,
    /// The contact table of the pose set with the brace (same posture labels).
    #[arg(long, value_name = "CSV", requires = "contact_without")]
    contact_with: Option<PathBuf>,
    /// Output directory (created if needed). Default: the current directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print the outcomes of both conditions and their changes as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// A change from without to with the brace (with − without).
#[derive(Debug, Clone, Copy, Serialize)]
struct PeakChange {
    impulse_bw_s: f64,
    impulse_n_s: f64,
    pk1_bw: f64,
    pk1_n: f64,
    pk2_bw: f64,
    pk2_n: f64,
}

/// A compartment's mean contact-point shift over the postures (with − without, mm).
#[derive(Debug, Clone, Copy, Serialize)]
struct ShiftJson {
    dx_mm: f64,
    dz_mm: f64,
    min_distance_change_mm: f64,
}

/// The `--json` summary (keys in alphabetical order).
#[derive(Debug, Serialize)]
struct ReportJson<'a> {
    abduction_nm_max: f64,
    changes: std::collections::BTreeMap<&'static str, PeakChange>,
    contact_shift: Option<std::collections::BTreeMap<&'static str, ShiftJson>>,
    dir: String,
    orthosis: String,
    trial: String,
    with: &'a TrialOutcome,
    without: &'a TrialOutcome,
}

/// The changes per compartment.
fn changes(with: &TrialOutcome, without: &TrialOutcome) -> [PeakChange; 3] {
    let bw = with.body_weight_n;
    std::array::from_fn(|k| {
        let (a, b) = (
            &without.compartments[k].force_n,
            &with.compartments[k].force_n,
        );
        PeakChange {
            impulse_bw_s: (b.impulse - a.impulse) / bw,
            impulse_n_s: b.impulse - a.impulse,
            pk1_bw: (b.pk1 - a.pk1) / bw,
            pk1_n: b.pk1 - a.pk1,
            pk2_bw: (b.pk2 - a.pk2) / bw,
            pk2_n: b.pk2 - a.pk2,
        }
    })
}

/// The 0–100 % grid.
fn percent() -> Vec<f64> {
    (0..STANCE_POINTS).map(|i| i as f64).collect()
}

/// Runs `genu orthosis-report`.
pub fn run(args: &OrthosisReportArgs) -> Result<()> {
    let trial_path = args
        .trial
        .clone()
        .unwrap_or_else(|| genu_host::io::data::data_dir().join(forces::DEFAULT_TRIAL));
    let brace = forces::read_orthosis(&args.orthosis)?;
    let mut outputs = Outputs::new(args.model.inputs());
    outputs.input(&trial_path);
    outputs.input(&args.orthosis);
    for p in args.contact_with.iter().chain(&args.contact_without) {
        outputs.input(p);
    }
    let dir = outputs.dir(args.out.as_deref())?;
    let stem = output::stem(&trial_path);
    let md_path = outputs.file(dir.join("report.md"))?;
    let figures = [
        outputs.file(dir.join("forces.png"))?,
        outputs.file(dir.join("forces.svg"))?,
        outputs.file(dir.join("kam.png"))?,
        outputs.file(dir.join("kam.svg"))?,
    ];
    let without_paths = forces::plan_forces(&mut outputs, &dir.join("without"), &stem)?;
    let with_paths = forces::plan_forces(&mut outputs, &dir.join("with"), &stem)?;
    let shift_path = match &args.contact_with {
        Some(_) => Some(outputs.file(dir.join("contact_shift.csv"))?),
        None => None,
    };
    let comparison = match (&args.contact_without, &args.contact_with) {
        (Some(a), Some(b)) => {
            Some(compare::compare_files(a, b).context("cannot compare the contact tables")?)
        }
        _ => None,
    };

    let trial = forces::read_trial(&trial_path)?;
    let mut options = args
        .model
        .options(&trial, forces::is_default_trial(args.trial.as_deref()))?;
    let osim = args.model.osim()?;
    let mass_kg = options.body_mass_kg;
    let without = forces::run_pipeline(&trial, args.knee, &args.model, &osim, &options)
        .context("without the brace")?;
    forces::no_result(&without).context("without the brace")?;
    options.orthosis = Some(brace.clone());
    let with = forces::run_pipeline(&trial, args.knee, &args.model, &osim, &options)
        .context("with the brace")?;
    forces::no_result(&with).context("with the brace")?;
    let points = study::location_trajectory(args.knee, args.model.trajectory.as_deref())?;
    let outcome = |run: &ForcesRun| TrialOutcome::of(run, mass_kg, points.as_ref());
    let (o_without, o_with) = (outcome(&without)?, outcome(&with)?);
    let abduction_nm_max = with
        .trial
        .dynamics
        .stance_frames()
        .map(|f| f.brace.map_or(0.0, |b| b.abduction_nm))
        .fold(0.0, f64::max);

    forces::write_forces(&mut outputs, &without_paths, &stem, &without, mass_kg)?;
    forces::write_forces(&mut outputs, &with_paths, &stem, &with, mass_kg)?;
    let title = format!(
        "{stem}: without and with {}",
        output::file_name(&args.orthosis)
    );
    for path in &figures[..2] {
        outputs.stage(path, |tmp| {
            plot_forces(tmp, &title, &without, &with, mass_kg)
        })?;
    }
    for path in &figures[2..] {
        outputs.stage(path, |tmp| plot_kam(tmp, &title, &without, &with))?;
    }
    if let (Some(path), Some(c)) = (&shift_path, &comparison) {
        outputs.write(path, |w| c.write_csv(w))?;
    }
    let md = markdown(&Report {
        trial: &trial_path,
        brace: &brace,
        mass_kg,
        knee: args.knee,
        without: &o_without,
        with: &o_with,
        abduction_nm_max,
        comparison: comparison.as_ref(),
        stem: &stem,
    });
    outputs.write(&md_path, |w| std::io::Write::write_all(w, md.as_bytes()))?;
    outputs.commit()?;

    let change = changes(&o_with, &o_without);
    if args.json {
        output::print_json(&ReportJson {
            abduction_nm_max,
            changes: COMPARTMENTS.into_iter().zip(change).collect(),
            contact_shift: comparison.as_ref().map(|c| {
                Compartment::ALL
                    .into_iter()
                    .map(|k| {
                        let m = c.mean(k);
                        (
                            compartment_name(k),
                            ShiftJson {
                                dx_mm: m.dx_mm,
                                dz_mm: m.dz_mm,
                                min_distance_change_mm: m.min_distance_change_mm,
                            },
                        )
                    })
                    .collect()
            }),
            dir: dir.display().to_string(),
            orthosis: args.orthosis.display().to_string(),
            trial: trial_path.display().to_string(),
            with: &o_with,
            without: &o_without,
        })?;
    } else {
        for (k, name) in COMPARTMENTS.iter().enumerate() {
            let c = &change[k];
            outln!(
                "{name:>7}: pk1 {:+.1} N ({:+.3} BW), pk2 {:+.1} N ({:+.3} BW) with the brace",
                c.pk1_n, c.pk1_bw, c.pk2_n, c.pk2_bw
            );
        }
        outln!("-> {}", md_path.display());
    }
    forces::partial(&without).context("without the brace")?;
    forces::partial(&with).context("with the brace")
}

fn compartment_name(c: Compartment) -> &'static str {
    match c {
        Compartment::Medial => "medial",
        Compartment::Lateral => "lateral",
    }
}

/// The forces figure: medial, lateral and total (BW) over stance, with the brace solid,
/// without dashed, the medial peaks marked.
fn plot_forces(
    path: &Path,
    title: &str,
    without: &ForcesRun,
    with: &ForcesRun,
    mass_kg: f64,
) -> Result<()> {
    let curves = |run: &ForcesRun| -> Result<[StanceCurve; 3]> {
        Ok(run.contact.stance_curves(&run.trial.dynamics.stance)?)
    };
    let (a, b) = (curves(without)?, curves(with)?);
    let colours = [MEDIAL_COLOUR, LATERAL_COLOUR, TOTAL_COLOUR];
    let mut series = Vec::new();
    for (k, name) in COMPARTMENTS.iter().enumerate() {
        let peaks = if k == 0 { Peaks::Halves } else { Peaks::None };
        series.push(
            Series::new(
                format!("{name}, brace"),
                percent(),
                b[k].in_bw(mass_kg).values,
                colours[k],
            )
            .with_peaks(peaks),
        );
        series.push(
            Series::new(
                format!("{name}, no brace"),
                percent(),
                a[k].in_bw(mass_kg).values,
                colours[k],
            )
            .dashed()
            .with_peaks(peaks),
        );
    }
    Ok(plot::force_curves(
        &series,
        "stance (%)",
        "contact force (BW)",
        title,
        path,
    )?)
}

/// The KAM figure (N·m over stance), with the brace solid, without dashed.
fn plot_kam(path: &Path, title: &str, without: &ForcesRun, with: &ForcesRun) -> Result<()> {
    let kam = |run: &ForcesRun| -> Result<Vec<f64>> {
        let [kam, _, _] = study::knee_curves(run)?;
        Ok(kam.values)
    };
    let series = [
        Series::new("KAM, brace", percent(), kam(with)?, MEDIAL_COLOUR).with_peaks(Peaks::Halves),
        Series::new("KAM, no brace", percent(), kam(without)?, MEDIAL_COLOUR)
            .dashed()
            .with_peaks(Peaks::Halves),
    ];
    Ok(plot::force_curves(
        &series,
        "stance (%)",
        "external knee adduction moment (N·m)",
        title,
        path,
    )?)
}

/// What the report shows.
struct Report<'a> {
    trial: &'a Path,
    brace: &'a Orthosis,
    mass_kg: f64,
    knee: KneeChoice,
    without: &'a TrialOutcome,
    with: &'a TrialOutcome,
    abduction_nm_max: f64,
    comparison: Option<&'a Comparison>,
    stem: &'a str,
}

/// The brace's moment law in words.
fn moment_law(m: &AbductionMoment) -> String {
    match m {
        AbductionMoment::Constant { abduction_nm } => format!("constant {abduction_nm} N·m"),
        AbductionMoment::FlexionTable {
            flexion_deg,
            abduction_nm,
        } => format!(
            "by flexion: {}",
            flexion_deg
                .iter()
                .zip(abduction_nm)
                .map(|(f, m)| format!("{m} N·m at {f}°"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        AbductionMoment::Stiffness {
            stiffness_nm_per_deg,
            slack_adduction_deg,
        } => format!(
            "strap stiffness {stiffness_nm_per_deg} N·m/° beyond {slack_adduction_deg}° of adduction"
        ),
    }
}

/// `report.md`.
fn markdown(r: &Report<'_>) -> String {
    let mut md = String::new();
    let bw = r.with.body_weight_n;
    let _ = writeln!(
        md,
        "# Orthosis report: {} with and without {}\n",
        r.stem,
        output::file_name(&r.brace.source)
    );
    let _ = writeln!(
        md,
        "- Trial: `{}` ({} knee, {} kg, BW = {bw:.1} N; {}/{} stance frames solved without, \
         {}/{} with the brace)",
        r.trial.display(),
        r.knee.name(),
        r.mass_kg,
        r.without.frames_solved,
        r.without.frames,
        r.with.frames_solved,
        r.with.frames
    );
    let _ = writeln!(
        md,
        "- Brace: `{}`: thigh strap {} m above and shank strap {} m below the knee centre; \
         abduction moment {}, at most {:.2} N·m over stance",
        r.brace.source.display(),
        r.brace.thigh_strap_m,
        r.brace.shank_strap_m,
        moment_law(&r.brace.moment),
        r.abduction_nm_max
    );
    let _ = writeln!(
        md,
        "- Peaks over 0–50 % (pk1) and 50–100 % (pk2) of stance; changes are with − without.\n"
    );
    let _ = writeln!(md, "![contact forces](forces.svg)\n");
    let _ = writeln!(md, "## Contact forces\n");
    let _ = writeln!(
        md,
        "| compartment | peak | without (N) | with (N) | change (N) | without (BW) | with (BW) \
         | change (BW) | change (%) | at, without (% stance) | at, with (% stance) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for (k, name) in COMPARTMENTS.iter().enumerate() {
        let (a, b) = (
            &r.without.compartments[k].force_n,
            &r.with.compartments[k].force_n,
        );
        for (peak, va, vb, pa, pb) in [
            ("pk1", a.pk1, b.pk1, a.pk1_pct, b.pk1_pct),
            ("pk2", a.pk2, b.pk2, a.pk2_pct, b.pk2_pct),
        ] {
            let _ = writeln!(
                md,
                "| {name} | {peak} | {va:.1} | {vb:.1} | {:+.1} | {:.3} | {:.3} | {:+.3} | \
                 {:+.1} | {pa:.0} | {pb:.0} |",
                vb - va,
                va / bw,
                vb / bw,
                (vb - va) / bw,
                (vb - va) / va * 100.0
            );
        }
        let _ = writeln!(
            md,
            "| {name} | impulse (N·s) | {:.1} | {:.1} | {:+.1} | {:.3} | {:.3} | {:+.3} | {:+.1} \
             | | |",
            a.impulse,
            b.impulse,
            b.impulse - a.impulse,
            a.impulse / bw,
            b.impulse / bw,
            (b.impulse - a.impulse) / bw,
            (b.impulse - a.impulse) / a.impulse * 100.0
        );
    }
    let _ = writeln!(md, "\n## Medial ratio and knee moments\n");
    let _ = writeln!(md, "| quantity | without | with | change |");
    let _ = writeln!(md, "|---|---|---|---|");
    let (ta, tb) = (&r.without.compartments[2], &r.with.compartments[2]);
    for (name, a, b) in [
        ("MR at the total's pk1", ta.pk1.mr, tb.pk1.mr),
        ("MR at the total's pk2", ta.pk2.mr, tb.pk2.mr),
    ] {
        let _ = writeln!(md, "| {name} | {a:.3} | {b:.3} | {:+.3} |", b - a);
    }
    for (name, a, b) in [
        ("KAM pk1 (N·m)", r.without.kam_nm.pk1, r.with.kam_nm.pk1),
        ("KAM pk2 (N·m)", r.without.kam_nm.pk2, r.with.kam_nm.pk2),
        (
            "KAM impulse (N·m·s)",
            r.without.kam_nm.impulse,
            r.with.kam_nm.impulse,
        ),
        ("KFM pk1 (N·m)", r.without.kfm_nm.pk1, r.with.kfm_nm.pk1),
        ("KFM pk2 (N·m)", r.without.kfm_nm.pk2, r.with.kfm_nm.pk2),
    ] {
        let _ = writeln!(md, "| {name} | {a:.2} | {b:.2} | {:+.2} |", b - a);
    }
    let _ = writeln!(
        md,
        "\nKAM and KFM are the net external moments the knee's own structures carry (the brace's \
         moment taken off, `genu_host::msk::orthosis`).\n"
    );
    let _ = writeln!(md, "![knee adduction moment](kam.svg)\n");
    let _ = writeln!(md, "## Contact points\n");
    match r.comparison {
        Some(c) => {
            let _ = writeln!(
                md,
                "Posture by posture (`genu compare`, with − without; mm; tibia frame: dx > 0 \
                 anterior, dz > 0 lateral; a minimum-distance change > 0 opens the compartment). \
                 Without: `{}`; with: `{}`.\n",
                c.a, c.b
            );
            let _ = writeln!(
                md,
                "| posture | flexion without (°) | flexion with (°) | medial dx | medial dz | \
                 medial min-distance change | lateral dx | lateral dz | lateral min-distance change |"
            );
            let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
            let row = |md: &mut String,
                       label: &str,
                       fa: String,
                       fb: String,
                       m: compare::CompartmentShift,
                       l: compare::CompartmentShift| {
                let _ = writeln!(
                    md,
                    "| {label} | {fa} | {fb} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:+.2} | {:+.2} |",
                    m.dx_mm,
                    m.dz_mm,
                    m.min_distance_change_mm,
                    l.dx_mm,
                    l.dz_mm,
                    l.min_distance_change_mm
                );
            };
            for p in &c.postures {
                row(
                    &mut md,
                    &p.label,
                    format!("{:.1}", p.flexion_a_deg),
                    format!("{:.1}", p.flexion_b_deg),
                    p.medial,
                    p.lateral,
                );
            }
            row(
                &mut md,
                "**mean**",
                String::new(),
                String::new(),
                c.mean(Compartment::Medial),
                c.mean(Compartment::Lateral),
            );
            let _ = writeln!(md, "\nThe table as CSV: `contact_shift.csv`.\n");
        }
        None => {
            let _ = writeln!(
                md,
                "No pose sets given (`--contact-without`, `--contact-with`: the contact tables \
                 of the postures without and with the brace): no contact-point shifts.\n"
            );
        }
    }
    let _ = writeln!(md, "## Force bands\n");
    let _ = writeln!(
        md,
        "Not available: genu has no uncertainty analysis of the contact forces yet (issue 15), so \
         the curves and peaks above are single estimates without bands.\n"
    );
    let _ = writeln!(md, "## Files\n");
    let _ = writeln!(
        md,
        "`forces.png`/`.svg`, `kam.png`/`.svg`; `without/{0}_forces.csv` and `with/{0}_forces.csv` \
         (and `.sto`, `_muscle_forces.sto`): each run's forces over stance, as `genu forces` \
         writes them.",
        r.stem
    );
    md
}
