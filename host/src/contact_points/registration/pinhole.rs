//! A pinhole camera (a calibrated fluoroscope, single- or biplane): intrinsics and a pose.
//!
//! The camera frame is OpenCV's: x to the right of the image, y down, z along the optical axis.
//! A scanner point `p` (m) is at `p_c = R·p + t` in the camera and projects to
//!
//! ```text
//! u = (fx·x_c + skew·y_c) / z_c + cx,    v = fy·y_c / z_c + cy
//! ```
//!
//! with `(cx, cy)` in genu's pixel convention (centres at `i + ½`, [`super::projector`]). A
//! calibration from OpenCV, XMALab or MayaCam has its centres at integers; say so with
//! `pixel-centre = "integer"` and genu adds ½ to the principal point. Lens distortion is not
//! modelled: undistort the images first (as Autoscoper requires).
//!
//! A `cameras.toml` lists the cameras:
//!
//! ```toml
//! [[camera]]
//! name = "camera 1"
//! columns = 1024
//! rows = 1024
//! fx-px = 4000.0
//! fy-px = 4000.0
//! cx-px = 512.0
//! cy-px = 512.0
//! skew = 0.0                      # optional
//! pixel-centre = "half"           # "half" (genu) or "integer" (OpenCV, XMALab, MayaCam)
//! # scanner → camera: rotation row-major, translation in millimetres
//! rotation = [1, 0, 0, 0, 1, 0, 0, 0, 1]
//! translation-mm = [0, 0, 1200]
//! ```

use nalgebra::{Isometry3, Matrix2x3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::RegistrationError;
use super::projector::{ImagePoint, Projector};

/// Where a calibration puts pixel centres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PixelCentre {
    /// At `i + ½` (genu).
    #[default]
    Half,
    /// At `i` (OpenCV, XMALab, MayaCam): genu adds ½ to the principal point.
    Integer,
}

/// A pinhole camera. Lengths in metres, intrinsics in pixels (genu's convention).
#[derive(Debug, Clone, PartialEq)]
pub struct Pinhole {
    /// Name for messages.
    pub name: String,
    /// Number of columns.
    pub columns: u32,
    /// Number of rows.
    pub rows: u32,
    /// Focal length along u (px).
    pub fx_px: f64,
    /// Focal length along v (px).
    pub fy_px: f64,
    /// Principal point u (px, centres at `i + ½`).
    pub cx_px: f64,
    /// Principal point v (px).
    pub cy_px: f64,
    /// Skew (px).
    pub skew_px: f64,
    /// Scanner → camera.
    pub scanner_to_camera: Isometry3<f64>,
}

impl Pinhole {
    /// The camera centre in the scanner frame (m).
    pub fn centre_m(&self) -> Vector3<f64> {
        self.scanner_to_camera.inverse().translation.vector
    }

    fn intrinsics(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx_px,
            self.skew_px,
            self.cx_px,
            0.0,
            self.fy_px,
            self.cy_px,
            0.0,
            0.0,
            1.0,
        )
    }
}

impl Projector for Pinhole {
    fn name(&self) -> &str {
        &self.name
    }

    fn size(&self) -> (u32, u32) {
        (self.columns, self.rows)
    }

    fn project_with_jacobian(&self, p_m: &Vector3<f64>) -> Option<(ImagePoint, Matrix2x3<f64>)> {
        let pc = self.scanner_to_camera.transform_vector(p_m)
            + self.scanner_to_camera.translation.vector;
        if pc.z.is_nan() || pc.z <= 0.0 {
            return None;
        }
        let (x, y, z) = (pc.x, pc.y, pc.z);
        let u = (self.fx_px * x + self.skew_px * y) / z + self.cx_px;
        let v = self.fy_px * y / z + self.cy_px;
        let z2 = z * z;
        let dc = Matrix2x3::new(
            self.fx_px / z,
            self.skew_px / z,
            -(self.fx_px * x + self.skew_px * y) / z2,
            0.0,
            self.fy_px / z,
            -self.fy_px * y / z2,
        );
        let r = self
            .scanner_to_camera
            .rotation
            .to_rotation_matrix()
            .into_inner();
        Some(([u, v], dc * r))
    }

    fn source_for(&self, _p_m: &Vector3<f64>) -> Vector3<f64> {
        self.centre_m()
    }

    fn ray(&self, uv: ImagePoint) -> (Vector3<f64>, Vector3<f64>) {
        let k_inv = self
            .intrinsics()
            .try_inverse()
            .unwrap_or_else(Matrix3::identity);
        let dc = k_inv * Vector3::new(uv[0], uv[1], 1.0);
        let d = self.scanner_to_camera.rotation.inverse() * dc;
        (self.centre_m(), d.normalize())
    }

    fn nominal_pixel_m(&self) -> f64 {
        // The pixel size at the scanner origin's depth.
        let z = self.scanner_to_camera.translation.vector.z.abs().max(1e-3);
        z / self.fx_px.abs().max(1e-9)
    }
}

/// One `[[camera]]` of a `cameras.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(crate) struct PinholeToml {
    name: Option<String>,
    columns: u32,
    rows: u32,
    fx_px: f64,
    fy_px: f64,
    cx_px: f64,
    cy_px: f64,
    #[serde(default)]
    skew: f64,
    #[serde(default)]
    pixel_centre: PixelCentre,
    rotation: [f64; 9],
    translation_mm: [f64; 3],
}

impl PinholeToml {
    pub(crate) fn into_camera(
        self,
        index: usize,
        path: &str,
    ) -> Result<Pinhole, RegistrationError> {
        let name = self.name.unwrap_or_else(|| format!("camera {}", index + 1));
        let invalid = |field: &str, message: String| RegistrationError::InvalidConfig {
            path: path.to_owned(),
            field: format!("camera[{index}].{field}"),
            message,
        };
        for (field, v) in [
            ("fx-px", self.fx_px),
            ("fy-px", self.fy_px),
            ("cx-px", self.cx_px),
            ("cy-px", self.cy_px),
            ("skew", self.skew),
        ] {
            if !v.is_finite() {
                return Err(invalid(field, format!("must be finite, got {v}")));
            }
        }
        if self.fx_px == 0.0 || self.fy_px == 0.0 {
            return Err(invalid("fx-px", "focal lengths must not be zero".into()));
        }
        if self.columns == 0 || self.rows == 0 {
            return Err(invalid("columns", "the image must have pixels".into()));
        }
        let r = Matrix3::from_row_slice(&self.rotation);
        if r.iter().any(|v| !v.is_finite()) {
            return Err(invalid("rotation", "must be finite".into()));
        }
        let deviation = (r.transpose() * r - Matrix3::identity()).abs().max();
        if deviation > 1e-6 || r.determinant() < 0.0 {
            return Err(invalid(
                "rotation",
                format!(
                    "not a rotation: max |RᵀR − I| = {deviation:.2e}, det = {:.6}",
                    r.determinant()
                ),
            ));
        }
        let t = Vector3::from(self.translation_mm) * 1e-3;
        if t.iter().any(|v| !v.is_finite()) {
            return Err(invalid("translation-mm", "must be finite".into()));
        }
        let shift = match self.pixel_centre {
            PixelCentre::Half => 0.0,
            PixelCentre::Integer => 0.5,
        };
        Ok(Pinhole {
            name,
            columns: self.columns,
            rows: self.rows,
            fx_px: self.fx_px,
            fy_px: self.fy_px,
            cx_px: self.cx_px + shift,
            cy_px: self.cy_px + shift,
            skew_px: self.skew,
            scanner_to_camera: Isometry3::from_parts(
                Translation3::from(t),
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
            ),
        })
    }
}
