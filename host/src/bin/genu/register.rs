//! `genu register` (bone models onto the views of each posture → the pose CSV `genu contact`
//! reads, optionally contact and fit) and `genu register-study` (the error study).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use genu_host::registration::{squat, study};

/// The arguments of `genu register`.
#[derive(Debug, clap::Args)]
pub struct RegisterArgs {
    /// The registration's configuration (`squat.toml`: geometry, meshes, outputs and per posture
    /// the masks or contours of each bone in each view).
    #[arg(long, value_name = "TOML")]
    pub config: PathBuf,
    /// Print the report (every fit: cost, iterations, conditioning, poses) as JSON instead of
    /// the table.
    #[arg(long)]
    pub json: bool,
}

fn bar(total: usize, what: &str) -> indicatif::ProgressBar {
    indicatif::ProgressBar::new(total as u64).with_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{pos}}/{{len}} {{eta}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    )
}

/// `genu register`.
pub fn run(args: &RegisterArgs) -> anyhow::Result<()> {
    let config = squat::RegisterConfig::read(&args.config)?;
    let progress = bar(config.postures.len(), "register");
    let run = squat::run(&args.config, &|n, _| progress.set_position(n as u64))
        .with_context(|| format!("genu register --config {}", args.config.display()))?;
    progress.finish_and_clear();
    let report = serde_json::to_string_pretty(&run)?;
    if let Some(path) = &config.output.report {
        std::fs::write(path, &report)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if args.json {
        println!("{report}");
    } else {
        println!(
            "{:<12} {:>8} | {:>22} | {:>22}",
            "posture", "flex °", "femur rms px (mm) it", "tibia rms px (mm) it"
        );
        for p in &run.postures {
            let bone = |b: &squat::BoneResult| {
                let flag = if b.fit.conditioning.weak.is_empty() {
                    ""
                } else {
                    " weak"
                };
                format!(
                    "{:.2} ({:.3}) {:>3}{flag}",
                    b.fit.rms_px,
                    b.fit.views.iter().map(|v| v.rms_mm).fold(0.0, f64::max),
                    b.fit.iterations
                )
            };
            println!(
                "{:<12} {:>8.1} | {:>22} | {:>22}",
                p.label,
                p.flexion_deg,
                bone(&p.femur),
                bone(&p.tibia)
            );
            for (name, b) in [("femur", &p.femur), ("tibia", &p.tibia)] {
                for w in &b.fit.conditioning.weak {
                    println!("    {name}: poorly constrained: {}", w.description);
                }
            }
        }
        for path in &run.written {
            println!("-> {}", path.display());
        }
        if let Some(path) = &config.output.report {
            println!("-> {}", path.display());
        }
    }
    for f in &run.failures {
        eprintln!("genu: {f}");
    }
    anyhow::ensure!(
        run.failures.is_empty(),
        "{} posture(s) or step(s) failed and were left out",
        run.failures.len()
    );
    Ok(())
}

/// The arguments of `genu register-study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Print the table (rows of RMSEs per subject and condition) as JSON.
    #[arg(long)]
    pub json: bool,
    /// Output directory: register-study.json, register-study.png, register-study-trials.csv.
    #[arg(long, value_name = "DIR", default_value = "genu-register-study")]
    pub out: PathBuf,
    /// Subjects (lenhart2015, dm, dm-implant).
    #[arg(long, value_delimiter = ',', default_value = "lenhart2015,dm")]
    pub subjects: Vec<String>,
    /// Postures (deg flexion).
    #[arg(long, value_delimiter = ',', default_values_t = genu_host::registration::subjects::STUDY_FLEXION_DEG)]
    pub flexion_deg: Vec<f64>,
    /// Only these conditions (default: all; see the docs of genu_host::registration::study).
    #[arg(long, value_delimiter = ',')]
    pub conditions: Vec<String>,
    /// Trials per subject, posture and condition.
    #[arg(long, default_value_t = 1)]
    pub trials: usize,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 17)]
    pub seed: u64,
    /// Instead of the study, write a worked `genu register` example (lenhart2015 masks at the
    /// squat postures and its squat.toml) into DIR.
    #[arg(long, value_name = "DIR")]
    pub example: Option<PathBuf>,
}

/// `genu register-study`.
pub fn run_study(args: &StudyArgs) -> anyhow::Result<()> {
    let data = genu_host::data::data_dir();
    if let Some(dir) = &args.example {
        let config = genu_host::registration::example::write_example(
            &data,
            dir,
            &genu_host::registration::example::EXAMPLE_FLEXION_DEG,
        )
        .with_context(|| format!("cannot write the example into {}", dir.display()))?;
        println!(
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
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let total = settings.subjects.len()
        * settings.flexion_deg.len()
        * settings.conditions.len()
        * settings.trials;
    let progress = bar(total, "register-study");
    let result = study::run(&data, &settings, &|n, _| progress.set_position(n as u64))
        .with_context(|| format!("the registration study on {}", data.display()))?;
    progress.finish_and_clear();
    let json = serde_json::to_string_pretty(&result)?;
    let table = args.out.join("register-study.json");
    std::fs::write(&table, &json).with_context(|| format!("cannot write {}", table.display()))?;
    let trials = args.out.join("register-study-trials.csv");
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&trials)
            .with_context(|| format!("cannot create {}", trials.display()))?,
    );
    result
        .write_trials_csv(&mut w)
        .and_then(|()| std::io::Write::flush(&mut w))
        .with_context(|| format!("cannot write {}", trials.display()))?;
    let plot = args.out.join("register-study.png");
    result
        .plot(&plot)
        .with_context(|| format!("cannot draw {}", plot.display()))?;
    if args.json {
        println!("{json}");
    } else {
        print!("{result}");
        for path in [&table, &plot, &trials] {
            println!("-> {}", display(path));
        }
    }
    for f in &result.failures {
        eprintln!("genu: {f}");
    }
    Ok(())
}

fn display(path: &Path) -> String {
    path.display().to_string()
}
