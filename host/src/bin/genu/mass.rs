//! `--mass-kg`: a body mass genu believes, checked the same way by every subcommand that takes
//! one.
//!
//! The plausible range is [`MASS_MIN_KG`]–[`MASS_MAX_KG`]: from a small child who walks in a
//! gait laboratory (about 10 kg at 1–2 years, WHO Child Growth Standards 2006) to the heaviest
//! subjects the musculoskeletal models are used on (300 kg, above every adult weight-for-height
//! centile). A value outside is far likelier a wrong unit (grams, pounds ×1000, the body weight
//! in newtons) than a subject, and would put every result in body weights off by that factor,
//! so it is refused unless `--allow-implausible-mass` says it is meant.

use anyhow::Result;

use crate::exit::{Exit, fail};

/// The lightest body mass accepted without `--allow-implausible-mass` (kg).
pub const MASS_MIN_KG: f64 = 10.0;
/// The heaviest body mass accepted without `--allow-implausible-mass` (kg).
pub const MASS_MAX_KG: f64 = 300.0;

/// Checks `--mass-kg` (see the [module docs](self)): positive and finite always, within the
/// plausible range unless `allow_implausible`.
///
/// # Errors
/// A command-line error (exit 2) naming the value and the range.
pub fn check_mass_kg(mass_kg: f64, allow_implausible: bool) -> Result<()> {
    if !(mass_kg.is_finite() && mass_kg > 0.0) {
        return Err(fail(
            Exit::Usage,
            format_args!("--mass-kg must be a positive number, got {mass_kg}"),
        ));
    }
    if !allow_implausible && !(MASS_MIN_KG..=MASS_MAX_KG).contains(&mass_kg) {
        return Err(fail(
            Exit::Usage,
            format_args!(
                "--mass-kg {mass_kg} is outside the plausible {MASS_MIN_KG}–{MASS_MAX_KG} kg of \
                 a human subject (a unit mistake?); pass --allow-implausible-mass if it is meant"
            ),
        ));
    }
    Ok(())
}
