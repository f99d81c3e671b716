//! `genu compare`: two conditions of one knee, posture by posture
//! ([`genu_host::contact_points::compare`]).

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::contact_points::compare;

use crate::output::Outputs;

/// The arguments of `genu compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Condition A (e.g. without the orthosis).
    a: PathBuf,
    /// Condition B (e.g. with the orthosis).
    b: PathBuf,
    /// Also write the table as CSV.
    #[arg(long, value_name = "CSV")]
    out: Option<PathBuf>,
}

/// Runs `genu compare`.
pub fn run(args: &CompareArgs) -> Result<()> {
    let mut outputs = Outputs::new([&args.a, &args.b]);
    if let Some(out) = &args.out {
        outputs.file(out)?;
    }
    let comparison = compare::compare_files(&args.a, &args.b).context("cannot compare")?;
    out!("{comparison}");
    if let Some(out) = &args.out {
        outputs.write(out, |w| comparison.write_csv(w))?;
    }
    outputs.commit()
}
