//! The subject's body mass: which one a run believes (given, from the file, or JW's for the
//! default trial), checked the same way by every job that takes one (the CLI's subcommands and
//! the Python bindings).
//!
//! The plausible range is [`MASS_MIN_KG`]–[`MASS_MAX_KG`]: from a small child who walks in a
//! gait laboratory (about 10 kg at 1–2 years, WHO Child Growth Standards 2006) to the heaviest
//! subjects the musculoskeletal models are used on (300 kg, above every adult weight-for-height
//! centile). A value outside is far likelier a wrong unit (grams, pounds ×1000, the body weight
//! in newtons) than a subject, and would put every result in body weights off by that factor,
//! so it is refused unless the caller says it is meant (`--allow-implausible-mass`).

use std::path::{Path, PathBuf};

use crate::io::trial::Trial;
use crate::msk::forces::inverse_dynamics::JW_BODY_MASS_KG;

/// The lightest body mass accepted without `--allow-implausible-mass` (kg).
pub const MASS_MIN_KG: f64 = 10.0;
/// The heaviest body mass accepted without `--allow-implausible-mass` (kg).
pub const MASS_MAX_KG: f64 = 300.0;

/// Why a body mass is not believed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MassError {
    /// Zero, negative or not a number.
    #[error("--mass-kg must be a positive number, got {0}")]
    NotPositive(f64),
    /// Outside [`MASS_MIN_KG`]–[`MASS_MAX_KG`] and not allowed.
    #[error(
        "--mass-kg {0} is outside the plausible {MASS_MIN_KG}–{MASS_MAX_KG} kg of a human \
         subject (a unit mistake?); pass --allow-implausible-mass if it is meant"
    )]
    Implausible(f64),
    /// None given and the file has none (and it is not the default trial).
    #[error(
        "{}: the file gives no body mass (no PROCESSING:Bodymass): pass --mass-kg KG \
         (66.7 kg is JW's, the default only for the default trial)",
        .0.display()
    )]
    Missing(PathBuf),
}

impl MassError {
    /// Whether the error is about the value given (a usage error) rather than the file.
    pub fn is_usage(&self) -> bool {
        !matches!(self, Self::Missing(_))
    }
}

/// Checks a body mass (see the [module docs](self)): positive and finite always, within the
/// plausible range unless `allow_implausible`.
///
/// # Errors
/// [`MassError::NotPositive`] or [`MassError::Implausible`], naming the value.
pub fn check_mass_kg(mass_kg: f64, allow_implausible: bool) -> Result<(), MassError> {
    if !(mass_kg.is_finite() && mass_kg > 0.0) {
        return Err(MassError::NotPositive(mass_kg));
    }
    if !allow_implausible && !(MASS_MIN_KG..=MASS_MAX_KG).contains(&mass_kg) {
        return Err(MassError::Implausible(mass_kg));
    }
    Ok(())
}

/// The body mass a run uses, and what the caller should say about where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyMass {
    /// The mass (kg).
    pub kg: f64,
    /// A note for the user (the file's mass was used, or overridden), if any.
    pub note: Option<String>,
}

/// The body mass of `trial`: `given` if any (a note when the file says otherwise), else the
/// file's (C3D PROCESSING:Bodymass, with a note), else JW's for the default trial
/// (`default_trial`, see [`is_default_trial`]); a given or read mass must pass
/// [`check_mass_kg`].
///
/// # Errors
/// The mass fails [`check_mass_kg`], or there is none ([`MassError::Missing`]).
pub fn body_mass_kg(
    given: Option<f64>,
    allow_implausible: bool,
    trial: &Trial,
    default_trial: bool,
) -> Result<BodyMass, MassError> {
    let file = trial.subject.body_mass_kg;
    let source = trial.source.display();
    match (given, file) {
        (Some(m), _) => {
            check_mass_kg(m, allow_implausible)?;
            let note = file
                .filter(|f| (f - m).abs() > 1e-9)
                .map(|f| format!("{source}: --mass-kg {m} kg instead of the file's {f} kg"));
            Ok(BodyMass { kg: m, note })
        }
        (None, Some(f)) => {
            check_mass_kg(f, allow_implausible)?;
            let note = format!("{source}: body mass {f} kg from the file (PROCESSING:Bodymass)");
            Ok(BodyMass {
                kg: f,
                note: Some(note),
            })
        }
        (None, None) if default_trial => Ok(BodyMass {
            kg: JW_BODY_MASS_KG,
            note: None,
        }),
        (None, None) => Err(MassError::Missing(trial.source.clone())),
    }
}

/// Whether `given` is the default trial (none given, or JW og3 of the data directory,
/// [`crate::io::inspect::DEFAULT_TRIAL`], by any path): the one trial whose subject's mass genu
/// may assume.
pub fn is_default_trial(given: Option<&Path>) -> bool {
    given.is_none_or(|p| {
        let default = crate::io::data::data_dir().join(crate::io::inspect::DEFAULT_TRIAL);
        match (p.canonicalize(), default.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_range_and_the_sign_are_checked() {
        assert_eq!(check_mass_kg(66.7, false), Ok(()));
        assert_eq!(check_mass_kg(0.0, true), Err(MassError::NotPositive(0.0)));
        assert!(matches!(
            check_mass_kg(f64::NAN, true),
            Err(MassError::NotPositive(_))
        ));
        assert_eq!(
            check_mass_kg(66_700.0, false),
            Err(MassError::Implausible(66_700.0))
        );
        assert_eq!(check_mass_kg(66_700.0, true), Ok(()));
        assert_eq!(check_mass_kg(MASS_MIN_KG, false), Ok(()));
        assert_eq!(check_mass_kg(MASS_MAX_KG, false), Ok(()));
    }
}
