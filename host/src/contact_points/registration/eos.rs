//! The EOS slot-scanning geometry: two orthogonal views, each a fan beam in the horizontal plane
//! and a parallel projection along the scan direction (registration.md §2).
//!
//! - [`EosView`]: one view and its projection (see `eos.toml` for the equations);
//! - [`EosGeometry`]: the two views of an installation, read from an `eos.toml`
//!   ([`EosGeometry::read`]) or the documented default installation
//!   ([`EosGeometry::default_installation`], the file `registration/eos.toml` compiled in).
//!
//! Straight mesh edges do not project onto straight lines (the horizontal magnification depends
//! on the depth), but over a 2 mm edge the deviation is below 1e-4 mm, so triangles are drawn
//! between their projected corners.

use std::path::Path;

use nalgebra::{Matrix2x3, Vector3};
use serde::Deserialize;

use super::RegistrationError;
use super::projector::{ImagePoint, Projector};

/// The documented installation (`host/src/registration/eos.toml`).
pub const DEFAULT_EOS_TOML: &str = include_str!("eos.toml");

/// A horizontal axis of the scanner frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum Axis {
    /// +X.
    #[serde(rename = "+x")]
    PlusX,
    /// −X.
    #[serde(rename = "-x")]
    MinusX,
    /// +Z.
    #[serde(rename = "+z")]
    PlusZ,
    /// −Z.
    #[serde(rename = "-z")]
    MinusZ,
}

impl Axis {
    /// The unit vector.
    pub fn vector(self) -> Vector3<f64> {
        match self {
            Axis::PlusX => Vector3::x(),
            Axis::MinusX => -Vector3::x(),
            Axis::PlusZ => Vector3::z(),
            Axis::MinusZ => -Vector3::z(),
        }
    }
}

/// One EOS view. Lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct EosView {
    /// `frontal` or `lateral`.
    pub name: String,
    /// Source to isocentre, along the beam (m).
    pub source_to_isocentre_m: f64,
    /// Source to detector (m); only the detector pitch depends on it.
    pub source_to_detector_m: f64,
    /// Horizontal pixel size at the isocentre plane (m).
    pub column_pitch_m: f64,
    /// Vertical pixel size (m); the vertical projection is 1:1.
    pub row_pitch_m: f64,
    /// Number of columns.
    pub columns: u32,
    /// Number of rows.
    pub rows: u32,
    /// `u` of the central ray (px, genu's convention: pixel centres at `i + ½`).
    pub isocentre_column: f64,
    /// `v` of the height `y = 0` (px).
    pub isocentre_row: f64,
    /// From the source towards the detector.
    pub beam: Axis,
    /// The direction in which the column index increases.
    pub columns_along: Axis,
}

impl EosView {
    /// The physical detector pitch, `column_pitch · SDD / SID` (m).
    pub fn detector_pitch_m(&self) -> f64 {
        self.column_pitch_m * self.source_to_detector_m / self.source_to_isocentre_m
    }

    /// The horizontal magnification of a point at depth `d_m` (towards the detector) relative to
    /// the isocentre plane: `SID / (SID + d)`.
    pub fn magnification(&self, depth_m: f64) -> f64 {
        self.source_to_isocentre_m / (self.source_to_isocentre_m + depth_m)
    }

    fn check(&self, path: &str) -> Result<(), RegistrationError> {
        let invalid = |field: &'static str, message: String| RegistrationError::InvalidConfig {
            path: path.to_owned(),
            field: format!("{}.{field}", self.name),
            message,
        };
        for (field, v) in [
            ("source-to-isocentre-mm", self.source_to_isocentre_m),
            ("source-to-detector-mm", self.source_to_detector_m),
            ("column-pitch-mm", self.column_pitch_m),
            ("row-pitch-mm", self.row_pitch_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, format!("must be positive, got {}", v * 1e3)));
            }
        }
        if self.source_to_detector_m <= self.source_to_isocentre_m {
            return Err(invalid(
                "source-to-detector-mm",
                format!(
                    "{} mm must exceed source-to-isocentre-mm {} mm",
                    self.source_to_detector_m * 1e3,
                    self.source_to_isocentre_m * 1e3
                ),
            ));
        }
        if self.columns == 0 || self.rows == 0 {
            return Err(invalid("columns", "the image must have pixels".into()));
        }
        if self.beam.vector().dot(&self.columns_along.vector()).abs() > 0.5 {
            return Err(invalid(
                "columns-along",
                "must be perpendicular to beam (one of ±x, ±z, the other axis)".into(),
            ));
        }
        for (field, v) in [
            ("isocentre-column", self.isocentre_column),
            ("isocentre-row", self.isocentre_row),
        ] {
            if !v.is_finite() {
                return Err(invalid(field, format!("must be finite, got {v}")));
            }
        }
        Ok(())
    }
}

impl Projector for EosView {
    fn name(&self) -> &str {
        &self.name
    }

    fn size(&self) -> (u32, u32) {
        (self.columns, self.rows)
    }

    fn project_with_jacobian(&self, p_m: &Vector3<f64>) -> Option<(ImagePoint, Matrix2x3<f64>)> {
        let b = self.beam.vector();
        let a = self.columns_along.vector();
        let sid = self.source_to_isocentre_m;
        let depth = sid + b.dot(p_m);
        if depth.is_nan() || depth <= 0.0 {
            return None;
        }
        let h = a.dot(p_m);
        let k = sid / self.column_pitch_m;
        let u = self.isocentre_column + k * h / depth;
        let v = self.isocentre_row - p_m.y / self.row_pitch_m;
        let du = (a / depth - b * (h / (depth * depth))) * k;
        let jac = Matrix2x3::new(du.x, du.y, du.z, 0.0, -1.0 / self.row_pitch_m, 0.0);
        Some(([u, v], jac))
    }

    fn project(&self, p_m: &Vector3<f64>) -> Option<ImagePoint> {
        let sid = self.source_to_isocentre_m;
        let depth = sid + self.beam.vector().dot(p_m);
        if depth.is_nan() || depth <= 0.0 {
            return None;
        }
        let h = self.columns_along.vector().dot(p_m);
        Some([
            self.isocentre_column + sid * h / (self.column_pitch_m * depth),
            self.isocentre_row - p_m.y / self.row_pitch_m,
        ])
    }

    fn source_for(&self, p_m: &Vector3<f64>) -> Vector3<f64> {
        -self.beam.vector() * self.source_to_isocentre_m + Vector3::y() * p_m.y
    }

    fn ray(&self, uv: ImagePoint) -> (Vector3<f64>, Vector3<f64>) {
        let y = (self.isocentre_row - uv[1]) * self.row_pitch_m;
        let h = (uv[0] - self.isocentre_column) * self.column_pitch_m;
        let origin = -self.beam.vector() * self.source_to_isocentre_m + Vector3::y() * y;
        let dir = self.beam.vector() * self.source_to_isocentre_m + self.columns_along.vector() * h;
        (origin, dir.normalize())
    }

    fn nominal_pixel_m(&self) -> f64 {
        self.column_pitch_m
    }
}

/// The two views of an EOS installation.
#[derive(Debug, Clone, PartialEq)]
pub struct EosGeometry {
    /// The frontal (coronal) view.
    pub frontal: EosView,
    /// The lateral (sagittal) view.
    pub lateral: EosView,
}

/// One `[frontal]` or `[lateral]` table of an `eos.toml` (millimetres).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(crate) struct EosViewToml {
    source_to_isocentre_mm: f64,
    source_to_detector_mm: f64,
    column_pitch_mm: f64,
    row_pitch_mm: f64,
    columns: u32,
    rows: u32,
    beam: Axis,
    columns_along: Axis,
    isocentre_column: Option<f64>,
    isocentre_row: Option<f64>,
}

impl EosViewToml {
    pub(crate) fn into_view(self, name: &str, path: &str) -> Result<EosView, RegistrationError> {
        let view = EosView {
            name: name.to_owned(),
            source_to_isocentre_m: self.source_to_isocentre_mm * 1e-3,
            source_to_detector_m: self.source_to_detector_mm * 1e-3,
            column_pitch_m: self.column_pitch_mm * 1e-3,
            row_pitch_m: self.row_pitch_mm * 1e-3,
            columns: self.columns,
            rows: self.rows,
            isocentre_column: self
                .isocentre_column
                .unwrap_or(f64::from(self.columns) / 2.0),
            isocentre_row: self.isocentre_row.unwrap_or(f64::from(self.rows) / 2.0),
            beam: self.beam,
            columns_along: self.columns_along,
        };
        view.check(path)?;
        Ok(view)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EosToml {
    frontal: EosViewToml,
    lateral: EosViewToml,
}

impl EosGeometry {
    /// Parses an `eos.toml` text; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self, RegistrationError> {
        let file: EosToml = toml::from_str(text).map_err(|e| RegistrationError::Config {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        Ok(Self {
            frontal: file.frontal.into_view("frontal", path)?,
            lateral: file.lateral.into_view("lateral", path)?,
        })
    }

    /// Reads an `eos.toml`.
    pub fn read(path: &Path) -> Result<Self, RegistrationError> {
        let text = std::fs::read_to_string(path).map_err(|source| RegistrationError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The installation documented in `registration/eos.toml` (SDD 1300 mm, SID 987/918 mm,
    /// pitch 0.179363 mm, 3000 rows, 1897/1764 columns).
    pub fn default_installation() -> Self {
        match Self::parse(DEFAULT_EOS_TOML, "registration/eos.toml") {
            Ok(g) => g,
            // The compiled-in file is tested; this cannot happen in a released build.
            Err(e) => unreachable!("the built-in eos.toml is invalid: {e}"),
        }
    }

    /// Both views, frontal first.
    pub fn views(&self) -> [&EosView; 2] {
        [&self.frontal, &self.lateral]
    }
}
