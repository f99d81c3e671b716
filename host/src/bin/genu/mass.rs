//! `--mass-kg`: a body mass genu believes, checked the same way by every subcommand that takes
//! one ([`genu_host::msk::body_mass`], where the plausible range is argued).

use anyhow::Result;
use genu_host::msk::body_mass::MassError;

use crate::exit::{Exit, fail};

/// A mass error with its exit code: the value given or read is a command-line error (exit 2);
/// a file without one, bad input.
pub fn mass_error(error: MassError) -> anyhow::Error {
    if error.is_usage() {
        fail(Exit::Usage, error)
    } else {
        anyhow::Error::new(error)
    }
}

/// Checks `--mass-kg` ([`genu_host::msk::body_mass::check_mass_kg`]).
///
/// # Errors
/// A command-line error (exit 2) naming the value and the range.
pub fn check_mass_kg(mass_kg: f64, allow_implausible: bool) -> Result<()> {
    genu_host::msk::body_mass::check_mass_kg(mass_kg, allow_implausible).map_err(mass_error)
}
