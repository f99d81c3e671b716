//! The `genu` command line: one subcommand per job. Library errors get their context here.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};

use genu_host::inspect;

/// genu: knee contact mechanics, from images to an orthosis controller.
#[derive(Debug, Parser)]
#[command(name = "genu", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print a one-screen summary of a file genu reads (C3D, TRC, STO/MOT, implant CSV, STL, OSIM).
    Inspect {
        /// The file. Default: the JW gait trial `gc4-jw/jw_ngait_og3.c3d` in the data directory.
        file: Option<PathBuf>,
        /// Print one JSON object (keys carry their units) instead of text.
        #[arg(long)]
        json: bool,
        /// Body mass in kilograms, to give implant forces in body weights.
        #[arg(long, value_name = "KG", allow_negative_numbers = true)]
        mass_kg: Option<f64>,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("genu: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Inspect {
            file,
            json,
            mass_kg,
        } => {
            let file =
                file.unwrap_or_else(|| genu_host::data::data_dir().join(inspect::DEFAULT_TRIAL));
            if let Some(mass) = mass_kg {
                anyhow::ensure!(
                    mass.is_finite() && mass > 0.0,
                    "--mass-kg must be a positive number, got {mass}"
                );
            }
            let summary = inspect::inspect(&file, mass_kg)
                .with_context(|| format!("cannot inspect {}", file.display()))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                print!("{summary}");
            }
            Ok(())
        }
    }
}
