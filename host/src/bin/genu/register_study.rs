//! `genu register-study`: the registration error study on synthetic EOS views of the shared
//! meshes ([`genu_host::contact_points::registration::study`]), or with `--example` a worked
//! `genu register` example.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::contact_points::registration::{example, study, subjects};

use crate::output::{self, Outputs};

/// The arguments of `genu register-study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Print the table (rows of RMSEs per subject and condition) as JSON.
    #[arg(long)]
    json: bool,
    /// Output directory: register-study.json, register-study.png, register-study-trials.csv.
    #[arg(long, value_name = "DIR", default_value = "genu-register-study")]
    out: PathBuf,
    /// Subjects (lenhart2015, dm, dm-implant).
    #[arg(long, value_delimiter = ',', default_value = "lenhart2015,dm")]
    subjects: Vec<String>,
    /// Postures (deg flexion).
    #[arg(long, value_delimiter = ',', default_values_t = subjects::STUDY_FLEXION_DEG)]
    flexion_deg: Vec<f64>,
    /// Only these conditions (default: all; see the docs of
    /// genu_host::contact_points::registration::study).
    #[arg(long, value_delimiter = ',')]
    conditions: Vec<String>,
    /// Trials per subject, posture and condition.
    #[arg(long, default_value_t = 1)]
    trials: usize,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 17)]
    seed: u64,
    /// Instead of the study, write a worked `genu register` example (lenhart2015 masks at the
    /// squat postures and its squat.toml) into DIR.
    #[arg(long, value_name = "DIR")]
    example: Option<PathBuf>,
}

/// Runs `genu register-study`.
pub fn run(args: &StudyArgs) -> Result<()> {
    let data = genu_host::io::data::data_dir();
    if let Some(dir) = &args.example {
        let config = example::write_example(&data, dir, &example::EXAMPLE_FLEXION_DEG)
            .with_context(|| format!("cannot write the example into {}", dir.display()))?;
        outln!(
            "-> {}\nrun: genu register --config {}",
            config.display(),
            config.display()
        );
        return Ok(());
    }
    let mut settings = study::StudySettings {
        subjects: args.subjects.clone(),
        flexion_deg: args.flexion_deg.clone(),
        trials: args.trials,
        seed: args.seed,
        ..study::StudySettings::default()
    };
    if !args.conditions.is_empty() {
        let known: Vec<String> = settings.conditions.iter().map(|c| c.name.clone()).collect();
        for c in &args.conditions {
            anyhow::ensure!(
                known.contains(c),
                "unknown condition {c:?} (known: {})",
                known.join(", ")
            );
        }
        settings
            .conditions
            .retain(|c| args.conditions.contains(&c.name));
    }
    anyhow::ensure!(settings.trials > 0, "--trials must be at least 1");
    let mut outputs = Outputs::new(Vec::<PathBuf>::new());
    let dir = outputs.dir(Some(&args.out))?;
    let table = outputs.file(dir.join("register-study.json"))?;
    let trials = outputs.file(dir.join("register-study-trials.csv"))?;
    let plot = outputs.file(dir.join("register-study.png"))?;
    let total = settings.subjects.len()
        * settings.flexion_deg.len()
        * settings.conditions.len()
        * settings.trials;
    let progress = output::progress_bar(
        total as u64,
        "register-study {bar:40} {pos}/{len} trials {eta}",
    );
    let result = study::run(&data, &settings, &|n, _| progress.set_position(n as u64))
        .with_context(|| format!("the registration study on {}", data.display()))?;
    progress.finish_and_clear();

    outputs.write(&table, |w| {
        serde_json::to_writer_pretty(&mut *w, &result)
            .map_err(std::io::Error::from)
            .and_then(|()| writeln!(w))
    })?;
    outputs.write(&trials, |w| result.write_trials_csv(w))?;
    outputs.stage(&plot, |tmp| {
        Ok(genu_host::plot::registration_study(&result, tmp)?)
    })?;
    outputs.commit()?;
    if args.json {
        output::print_json(&result)?;
    } else {
        out!("{result}");
        for path in [&table, &plot, &trials] {
            outln!("-> {}", path.display());
        }
    }
    for f in &result.failures {
        errln!("genu: {f}");
    }
    Ok(())
}
