//! [`ContactConfig`]: the choices of the weighted centre of proximity, read from `contact.toml`.
//!
//! Every key is optional; a missing key takes the default documented on its field. Keys are
//! kebab-case with the unit in the name; an unknown key is an error (a typo must not silently fall
//! back to a default). An example with every default:
//!
//! ```toml
//! # Tibial articular region: vertices whose normal is within this angle of +Y (proximal) ...
//! articular-max-tilt-deg = 60.0
//! # ... and at most this far below the highest such vertex.
//! articular-depth-m = 0.015
//! # Exclude |z| < band around the intercondylar eminence (0 = keep everything).
//! eminence-band-m = 0.0
//! # Tibial vertices farther than this from the femur (|signed distance|) are out of range.
//! max-distance-m = 0.010
//! # Proximity region: "relative" (d <= d_min + relative-m) or "threshold" (d <= threshold-m).
//! proximity = "relative"
//! relative-m = 0.002
//! threshold-m = 0.005
//! # Weight of a vertex in the centre: "inverse" (1/d), "inverse-square" (1/d²) or "linear" (τ − d).
//! weighting = "inverse"
//! # Softening of 1/d when the closest vertex touches or penetrates (see Weighting).
//! epsilon-m = 0.0001
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ContactError;

/// How the proximity region of a compartment is bounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Proximity {
    /// `d ≤ d_min + relative-m`: the region keeps a comparable size whatever the gap (for
    /// penetrating implant poses and narrow OA joint spaces alike).
    #[default]
    Relative,
    /// `d ≤ threshold-m` (Anderst & Tashman): a fixed cartilage-scale threshold.
    Threshold,
}

/// The weight `φ(d)` of a tibial vertex at signed distance `d` from the femur; the centre uses
/// `w = A·φ(d)` with `A` the vertex area.
///
/// A pure `1/d` is undefined for touching or penetrating vertices (`d ≤ 0`), so the inverse
/// weights use `d' = d + max(0, ε − d_min)`: unchanged while the compartment's minimum distance
/// `d_min` is at least `ε`, and shifted so that the closest vertex has `d' = ε` otherwise. The
/// shift is continuous in the pose (no jump when a frame starts to penetrate) and keeps the
/// deepest vertices the heaviest, which clamping `d` to `ε` would not (every penetrating vertex
/// would weigh the same, however deep).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Weighting {
    /// `1/d'` (Anderst-like inverse distance).
    #[default]
    Inverse,
    /// `1/d'²`: the closest zone dominates.
    InverseSquare,
    /// `τ − d`, with `τ` the region's bound: continuous at the edge of the region, defined for
    /// any sign of `d`.
    Linear,
}

/// The choices of the weighted centre of proximity; see the [module docs](self) for the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct ContactConfig {
    /// A tibial vertex is articular when its normal is within this angle of +Y (degrees, in
    /// `[0, 90]`). Default 60° (`n·Y ≥ 0.5`).
    pub articular_max_tilt_deg: f64,
    /// ... and lies at most this far below the highest vertex passing the normal test (m, > 0).
    /// Default 0.015 m.
    pub articular_depth_m: f64,
    /// Articular vertices with `|z|` below this are left out (the tibial spines against the
    /// intercondylar notch), m, ≥ 0. Default 0 (nothing excluded).
    pub eminence_band_m: f64,
    /// Vertices whose `|signed distance|` to the femur exceeds this are out of range (m, > 0).
    /// A compartment with no vertex in range is an error. Default 0.010 m.
    pub max_distance_m: f64,
    /// Which bound the proximity region uses. Default [`Proximity::Relative`].
    pub proximity: Proximity,
    /// `δ` of the relative region `d ≤ d_min + δ` (m, > 0). Default 0.002 m.
    pub relative_m: f64,
    /// `τ` of the fixed region `d ≤ τ` (m, > 0, ≤ `max-distance-m`). Default 0.005 m.
    pub threshold_m: f64,
    /// The weight function. Default [`Weighting::Inverse`].
    pub weighting: Weighting,
    /// `ε` of the inverse weights (m, > 0). Default 1e-4 m.
    pub epsilon_m: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            articular_max_tilt_deg: 60.0,
            articular_depth_m: 0.015,
            eminence_band_m: 0.0,
            max_distance_m: 0.010,
            proximity: Proximity::Relative,
            relative_m: 0.002,
            threshold_m: 0.005,
            weighting: Weighting::Inverse,
            epsilon_m: 1e-4,
        }
    }
}

impl ContactConfig {
    /// Parses `contact.toml` text and validates it; `path` only names the source in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ContactError> {
        let config: Self = toml::from_str(text).map_err(|e| ContactError::ConfigParse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        config
            .validate()
            .map_err(|(field, message)| ContactError::InvalidConfig {
                path: path.display().to_string(),
                field,
                message,
            })?;
        Ok(config)
    }

    /// Reads and validates a `contact.toml` file.
    pub fn read(path: &Path) -> Result<Self, ContactError> {
        let text = crate::io::text::read_text(path).map_err(|source| ContactError::ConfigRead {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Checks every field's range; the error is the kebab-case key and what is wrong with it.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let positive = |key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((key, format!("must be a positive number of metres, got {v}")))
            }
        };
        let tilt = self.articular_max_tilt_deg;
        if !(tilt.is_finite() && (0.0..=90.0).contains(&tilt)) {
            return Err((
                "articular-max-tilt-deg",
                format!("must be between 0 and 90 degrees, got {tilt}"),
            ));
        }
        positive("articular-depth-m", self.articular_depth_m)?;
        let band = self.eminence_band_m;
        if !(band.is_finite() && band >= 0.0) {
            return Err((
                "eminence-band-m",
                format!("must be zero or a positive number of metres, got {band}"),
            ));
        }
        positive("max-distance-m", self.max_distance_m)?;
        positive("relative-m", self.relative_m)?;
        positive("threshold-m", self.threshold_m)?;
        positive("epsilon-m", self.epsilon_m)?;
        if self.proximity == Proximity::Threshold && self.threshold_m > self.max_distance_m {
            return Err((
                "threshold-m",
                format!(
                    "{} m exceeds max-distance-m {} m: vertices beyond max-distance-m are never \
                     in range",
                    self.threshold_m, self.max_distance_m
                ),
            ));
        }
        Ok(())
    }
}
