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
    /// Accept a `--mass-kg` outside the plausible 10–300 kg.
    #[arg(long)]
    allow_implausible_mass: bool,
}

/// The largest file `genu inspect` reads (bytes): 4 GiB, far above any trial or mesh genu
/// reads (a 10-minute 2 kHz C3D of 64 analog channels is some 300 MB), below what would exhaust
/// a workstation's memory.
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// Refuses what is not a regular file (a device such as `/dev/zero`, a pipe: endless
/// streams) or is larger than [`MAX_FILE_BYTES`], before anything is read.
fn check_readable(file: &std::path::Path) -> Result<()> {
    let Ok(meta) = std::fs::metadata(file) else {
        return Ok(()); // the reader says why it cannot be opened
    };
    if !meta.is_file() {
        anyhow::bail!(
            "{}: not a regular file (a device, pipe or directory); genu reads files",
            file.display()
        );
    }
    if meta.len() > MAX_FILE_BYTES {
        anyhow::bail!(
            "{}: {} bytes, more than the {} bytes genu reads",
            file.display(),
            meta.len(),
            MAX_FILE_BYTES
        );
    }
    Ok(())
}

/// Runs `genu inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let file = args
        .file
        .clone()
        .unwrap_or_else(|| genu_host::io::data::data_dir().join(inspect::DEFAULT_TRIAL));
    if let Some(mass) = args.mass_kg {
        crate::mass::check_mass_kg(mass, args.allow_implausible_mass)?;
    }
    check_readable(&file)?;
    let summary = inspect::inspect(&file, args.mass_kg)
        .with_context(|| format!("cannot inspect {}", file.display()))?;
    if args.json {
        output::print_json(&summary)
    } else {
        out!("{summary}");
        Ok(())
    }
}
