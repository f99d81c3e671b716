//! `trajectory.toml`: a fitted contact-point trajectory as a versioned, self-describing file.
//!
//! ```toml
//! format = "genu-trajectory"
//! version = 1
//! flexion-convention = "theta = knee flexion in radians, positive in flexion: ..."
//! source = "dm-contact.csv"
//! frames = 101
//!
//! [flexion-range]
//! min-deg = 5.33
//! max-deg = 53.17
//! min-rad = 0.093
//! max-rad = 0.928
//!
//! [medial-tibia.x]
//! coefficients = [0.004, -0.01, 0.02, -0.01]   # c0..c3, m, theta in rad
//! rms-m = 0.0011
//! max-residual-m = 0.0025
//! r-squared = 0.62
//! # ... medial-tibia.y, .z, then medial-femur, lateral-tibia, lateral-femur
//! ```
//!
//! The radian range and the coefficients are what is used; the degrees are for the reader and must
//! agree with the radians (within 1e-6 rad). Residuals are the fit's, for the record.

use std::path::{Path, PathBuf};

use genu_core::contact::Trajectory;
use serde::{Deserialize, Serialize};

use super::{
    FLEXION_CONVENTION, FitError, HostPoints, Residuals, TrajectoryFit, device_trajectory, evaluate,
};

/// The `format` value.
pub const FORMAT: &str = "genu-trajectory";
/// The `version` this build writes and reads.
pub const VERSION: u32 = 1;

/// How far the degree and radian ends of the range may disagree (rad).
const RANGE_AGREEMENT_RAD: f64 = 1e-6;

/// `[flexion-range]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct FlexionRange {
    /// Lowest fitted flexion (degrees).
    pub min_deg: f64,
    /// Highest fitted flexion (degrees).
    pub max_deg: f64,
    /// Lowest fitted flexion (rad): the clamp used in evaluation.
    pub min_rad: f64,
    /// Highest fitted flexion (rad).
    pub max_rad: f64,
}

/// One coordinate's cubic and fit residuals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct AxisCubic {
    /// `[c0, c1, c2, c3]`, ascending powers of flexion in radians (m, m/rad, m/rad², m/rad³).
    pub coefficients: [f64; 4],
    /// RMS residual of the fit (m).
    pub rms_m: f64,
    /// Largest residual of the fit (m).
    pub max_residual_m: f64,
    /// R² of the fit.
    pub r_squared: f64,
}

/// One site's three cubics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteCubics {
    /// Anterior coordinate.
    pub x: AxisCubic,
    /// Proximal coordinate.
    pub y: AxisCubic,
    /// Lateral coordinate.
    pub z: AxisCubic,
}

impl SiteCubics {
    fn axes(&self) -> [&AxisCubic; 3] {
        [&self.x, &self.y, &self.z]
    }
}

/// The contents of `trajectory.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct TrajectoryFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// The flexion and frame conventions, in words ([`FLEXION_CONVENTION`]).
    pub flexion_convention: String,
    /// Where the contact points came from (a path or a description).
    pub source: String,
    /// Number of frames fitted.
    pub frames: usize,
    /// The fitted flexion range.
    pub flexion_range: FlexionRange,
    /// Medial point, tibia frame.
    pub medial_tibia: SiteCubics,
    /// Medial point, femur frame.
    pub medial_femur: SiteCubics,
    /// Lateral point, tibia frame.
    pub lateral_tibia: SiteCubics,
    /// Lateral point, femur frame.
    pub lateral_femur: SiteCubics,
}

const SITE_KEYS: [&str; 4] = [
    "medial-tibia",
    "medial-femur",
    "lateral-tibia",
    "lateral-femur",
];

impl TrajectoryFile {
    /// The file for a fit; `source` says where the contact points came from.
    pub fn from_fit(fit: &TrajectoryFit, source: &str) -> Self {
        let site = |s: usize| {
            let axis = |a: usize| {
                let Residuals {
                    rms_m,
                    max_m,
                    r_squared,
                } = fit.residuals[s][a];
                AxisCubic {
                    coefficients: fit.coefficients_f64[s][a],
                    rms_m,
                    max_residual_m: max_m,
                    r_squared,
                }
            };
            SiteCubics {
                x: axis(0),
                y: axis(1),
                z: axis(2),
            }
        };
        let (lo, hi) = fit.flexion_range_deg;
        Self {
            format: FORMAT.to_owned(),
            version: VERSION,
            flexion_convention: FLEXION_CONVENTION.to_owned(),
            source: source.to_owned(),
            frames: fit.frames,
            flexion_range: FlexionRange {
                min_deg: lo,
                max_deg: hi,
                min_rad: lo.to_radians(),
                max_rad: hi.to_radians(),
            },
            medial_tibia: site(0),
            medial_femur: site(1),
            lateral_tibia: site(2),
            lateral_femur: site(3),
        }
    }

    fn sites(&self) -> [&SiteCubics; 4] {
        [
            &self.medial_tibia,
            &self.medial_femur,
            &self.lateral_tibia,
            &self.lateral_femur,
        ]
    }

    /// `[site][axis][power]` in [`genu_core::contact::Site::ALL`] order.
    pub fn coefficients_f64(&self) -> [[[f64; 4]; 3]; 4] {
        self.sites().map(|s| s.axes().map(|a| a.coefficients))
    }

    /// The cubics at `flexion_rad` in `f64`, clamped to the range (and flagged when clamped).
    pub fn evaluate_m(&self, flexion_rad: f64) -> HostPoints {
        let r = &self.flexion_range;
        evaluate(&self.coefficients_f64(), r.min_rad, r.max_rad, flexion_rad)
    }

    /// The device's `f32` trajectory, validated.
    pub fn trajectory(&self) -> Result<Trajectory, FitError> {
        let r = &self.flexion_range;
        device_trajectory(&self.coefficients_f64(), r.min_rad, r.max_rad)
    }

    /// The TOML text.
    pub fn to_toml_string(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self)
    }

    /// Parses and checks `trajectory.toml` text; `path` names the source in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, FitError> {
        let invalid = |field: &str, message: String| FitError::Invalid {
            path: path.to_path_buf(),
            field: field.to_owned(),
            message,
        };
        // The format and version first, so that another file (or a future version) gets a
        // clear message rather than a missing-key one.
        let head: toml::Table = toml::from_str(text).map_err(|e| FitError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        match head.get("format").and_then(|v| v.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(invalid(
                    "format",
                    format!("expected \"{FORMAT}\", found {other:?}"),
                ));
            }
        }
        match head.get("version").and_then(|v| v.as_integer()) {
            Some(v) if v == i64::from(VERSION) => {}
            other => {
                return Err(invalid(
                    "version",
                    format!("this genu reads version {VERSION}, found {other:?}"),
                ));
            }
        }
        let file: Self = toml::from_str(text).map_err(|e| FitError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let r = &file.flexion_range;
        for (key, v) in [
            ("flexion-range.min-deg", r.min_deg),
            ("flexion-range.max-deg", r.max_deg),
            ("flexion-range.min-rad", r.min_rad),
            ("flexion-range.max-rad", r.max_rad),
        ] {
            if !v.is_finite() {
                return Err(invalid(key, format!("{v} is not finite")));
            }
        }
        for (key, deg, rad) in [
            ("flexion-range.min-deg", r.min_deg, r.min_rad),
            ("flexion-range.max-deg", r.max_deg, r.max_rad),
        ] {
            if (deg.to_radians() - rad).abs() > RANGE_AGREEMENT_RAD {
                return Err(invalid(
                    key,
                    format!("{deg}° disagrees with the radian value {rad} rad"),
                ));
            }
        }
        if r.min_rad >= r.max_rad {
            return Err(invalid(
                "flexion-range",
                format!("min-rad {} is not below max-rad {}", r.min_rad, r.max_rad),
            ));
        }
        for (s, site) in file.sites().into_iter().enumerate() {
            for (axis, cubic) in ["x", "y", "z"].into_iter().zip(site.axes()) {
                if let Some(k) = cubic.coefficients.iter().position(|c| !c.is_finite()) {
                    return Err(invalid(
                        &format!("{}.{axis}.coefficients", SITE_KEYS[s]),
                        format!("coefficient c{k} is not finite"),
                    ));
                }
            }
        }
        Ok(file)
    }
}

/// Writes `trajectory.toml`.
pub fn write_toml(path: &Path, file: &TrajectoryFile) -> Result<(), FitError> {
    let text = file.to_toml_string().map_err(|e| FitError::Invalid {
        path: path.to_path_buf(),
        field: "(file)".to_owned(),
        message: format!("cannot serialise: {e}"),
    })?;
    std::fs::write(path, text).map_err(|source| FitError::Io {
        path: PathBuf::from(path),
        source,
    })
}

/// Reads and checks `trajectory.toml` (format, version, finite coefficients, a consistent range).
/// [`TrajectoryFile::trajectory`] then applies the device's own check.
pub fn read_toml(path: &Path) -> Result<TrajectoryFile, FitError> {
    let text = crate::io::text::read_text(path).map_err(|source| FitError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    TrajectoryFile::from_toml_str(&text, path)
}
