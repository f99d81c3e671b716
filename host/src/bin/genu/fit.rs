//! `genu fit`: least-squares cubics of flexion fitted to a contact CSV, written as the
//! versioned trajectory file the device reads ([`genu_host::contact_points::trajectory`]).

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::contact_points::contact::table;
use genu_host::contact_points::trajectory;

use crate::output::{self, Outputs};

/// The arguments of `genu fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Contact CSV written by `genu contact`.
    csv: PathBuf,
    /// The trajectory.toml to write.
    #[arg(long, value_name = "TOML")]
    out: PathBuf,
    /// Print the fit's residuals and range as JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `genu fit`.
pub fn run(args: &FitArgs) -> Result<()> {
    let (csv, out) = (&args.csv, &args.out);
    let mut outputs = Outputs::new([csv]);
    outputs.file(out)?;
    let frames = table::read_csv(csv)?;
    let fit = trajectory::fit(&frames).with_context(|| format!("cannot fit {}", csv.display()))?;
    let file = trajectory::TrajectoryFile::from_fit(&fit, &csv.display().to_string());
    outputs.stage(out, |tmp| Ok(trajectory::write_toml(tmp, &file)?))?;
    outputs.commit()?;
    let report = fit.report();
    if args.json {
        output::print_json(&report)
    } else {
        out!("{report}");
        outln!("-> {}", out.display());
        Ok(())
    }
}
