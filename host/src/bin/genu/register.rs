//! `genu register`: femur and tibia models onto the views of each posture → the pose CSV
//! `genu contact` reads, and optionally the contact points and their fit in the same run
//! ([`genu_host::contact_points::registration::squat`]).

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::contact_points::registration::squat;

use crate::output::{self, Outputs};

/// The arguments of `genu register`.
#[derive(Debug, clap::Args)]
pub struct RegisterArgs {
    /// The registration's configuration (`squat.toml`: geometry, meshes, outputs and per posture
    /// the masks or contours of each bone in each view).
    #[arg(long, value_name = "TOML")]
    config: PathBuf,
    /// Print the report (every fit: cost, iterations, conditioning, poses) as JSON instead of
    /// the table.
    #[arg(long)]
    json: bool,
}

/// Runs `genu register`.
pub fn run(args: &RegisterArgs) -> Result<()> {
    let config = squat::RegisterConfig::read(&args.config)?;
    let mut outputs = Outputs::new([&args.config]);
    if let Some(path) = &config.output.report {
        outputs.file(path)?;
    }
    let progress = output::progress_bar(
        config.postures.len() as u64,
        "register {bar:40} {pos}/{len} postures {eta}",
    );
    let run = squat::run(&args.config, &|n, _| progress.set_position(n as u64))
        .with_context(|| format!("genu register --config {}", args.config.display()))?;
    progress.finish_and_clear();
    if let Some(path) = &config.output.report {
        outputs.write(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &run)
                .map_err(std::io::Error::from)
                .and_then(|()| writeln!(w))
        })?;
    }
    outputs.commit()?;
    if args.json {
        output::print_json(&run)?;
    } else {
        print_table(&run);
        for path in run.written.iter().chain(&config.output.report) {
            outln!("-> {}", path.display());
        }
    }
    for f in &run.failures {
        errln!("genu: {f}");
    }
    anyhow::ensure!(
        run.failures.is_empty(),
        "{} posture(s) or step(s) failed and were left out",
        run.failures.len()
    );
    Ok(())
}

/// Per posture and bone: the contour RMS (px, and mm in the worse view), the iterations and
/// whether a direction is poorly constrained, then those directions.
fn print_table(run: &squat::RegisterRun) {
    outln!(
        "{:<12} {:>8} | {:>22} | {:>22}",
        "posture",
        "flex °",
        "femur rms px (mm) it",
        "tibia rms px (mm) it"
    );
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
    for p in &run.postures {
        outln!(
            "{:<12} {:>8.1} | {:>22} | {:>22}",
            p.label,
            p.flexion_deg + 0.0, // -0.0 prints as 0.0
            bone(&p.femur),
            bone(&p.tibia)
        );
        for (name, b) in [("femur", &p.femur), ("tibia", &p.tibia)] {
            for w in &b.fit.conditioning.weak {
                outln!("    {name}: poorly constrained: {}", w.description);
            }
        }
    }
}
