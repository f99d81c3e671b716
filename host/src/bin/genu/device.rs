//! `genu device`: genu's firmware loop on this process's stdin/stdout
//! ([`genu_host::device::link::run_stdio_device`]), the device of `genu stream --port stdio:…`.

use anyhow::{Context, Result};
use genu_host::device::link;

/// The arguments of `genu device`.
#[derive(Debug, clap::Args)]
pub struct DeviceArgs {
    /// Tick rate (100–1000 Hz).
    #[arg(long, default_value_t = 1000)]
    tick_hz: u32,
}

/// Runs `genu device` until stdin ends.
pub fn run(args: &DeviceArgs) -> Result<()> {
    let options = link::DeviceOptions::simulated(args.tick_hz);
    link::run_stdio_device::<genu_core::estimator::DefaultEstimator>(options)
        .context("cannot start the firmware loop")?;
    Ok(())
}
