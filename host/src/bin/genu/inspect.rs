//! `genu inspect`: a one-screen summary of any file genu reads ([`genu_host::io::inspect`]).

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::io::inspect;

use crate::output;

/// The arguments of `genu inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// The file. Default: the JW gait trial `gc4-jw/jw_ngait_og3.c3d` in the data directory.
    file: Option<PathBuf>,
    /// Print one JSON object (keys carry their units) instead of text.
    #[arg(long)]
    json: bool,
    /// Body mass in kilograms, to give implant forces in body weights.
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    mass_kg: Option<f64>,
}

/// Runs `genu inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let file = args
        .file
        .clone()
        .unwrap_or_else(|| genu_host::io::data::data_dir().join(inspect::DEFAULT_TRIAL));
    if let Some(mass) = args.mass_kg {
        anyhow::ensure!(
            mass.is_finite() && mass > 0.0,
            "--mass-kg must be a positive number, got {mass}"
        );
    }
    let summary = inspect::inspect(&file, args.mass_kg)
        .with_context(|| format!("cannot inspect {}", file.display()))?;
    if args.json {
        output::print_json(&summary)
    } else {
        print!("{summary}");
        Ok(())
    }
}
