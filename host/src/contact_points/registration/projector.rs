//! The projection of scanner points onto an image, and genu's pixel convention.
//!
//! # Image coordinates
//! `(u, v)` in pixels, `u` along the columns (to the right), `v` along the rows (down). **Pixel
//! `(i, j)` — column `i`, row `j`, both from 0 — covers `[i, i + 1) × [j, j + 1)`, so its centre
//! is at `(i + ½, j + ½)`.** A mask pixel is inside a projected shape when its centre is
//! ([`super::raster`]). OpenCV, XMALab and MayaCam put pixel centres at integer coordinates: a
//! principal point from them is half a pixel off genu's ([`super::pinhole::PixelCentre`]).
//! Getting this wrong shifts every contour by half a pixel, about 0.09 mm at the EOS pitch, which
//! biases poses by roughly 0.16 mm / 0.3° (registration.md §0).

use nalgebra::{Matrix2x3, Vector3};

use super::eos::EosView;
use super::pinhole::Pinhole;

/// An image point `[u, v]` in pixels (module docs for the convention).
pub type ImagePoint = [f64; 2];

/// A projection from the scanner frame (metres) onto one image.
pub trait Projector: std::fmt::Debug + Send + Sync {
    /// A short name for messages (`frontal`, `lateral`, `camera 1`).
    fn name(&self) -> &str;

    /// Image size `(columns, rows)` in pixels.
    fn size(&self) -> (u32, u32);

    /// The image point of a scanner point (m), with `∂(u, v)/∂p` (px/m); `None` when the point
    /// is at or behind the source.
    fn project_with_jacobian(&self, p_m: &Vector3<f64>) -> Option<(ImagePoint, Matrix2x3<f64>)>;

    /// The image point of a scanner point (m); `None` when it is at or behind the source.
    fn project(&self, p_m: &Vector3<f64>) -> Option<ImagePoint> {
        self.project_with_jacobian(p_m).map(|(uv, _)| uv)
    }

    /// The position of the source that images `p_m` (m). A slot-scanning view's source moves
    /// with the row, so it depends on the point; a pinhole camera's does not.
    fn source_for(&self, p_m: &Vector3<f64>) -> Vector3<f64>;

    /// The ray through an image point: its origin (the source, m) and unit direction.
    fn ray(&self, uv: ImagePoint) -> (Vector3<f64>, Vector3<f64>);

    /// The size of a pixel at the isocentre (or at the camera's working distance), metres: the
    /// scale that turns a pixel residual into a length for reports.
    fn nominal_pixel_m(&self) -> f64;

    /// Whether `uv` is inside the image, at least `margin_px` from its border.
    fn in_image(&self, uv: ImagePoint, margin_px: f64) -> bool {
        let (w, h) = self.size();
        uv[0] >= margin_px
            && uv[1] >= margin_px
            && uv[0] <= f64::from(w) - margin_px
            && uv[1] <= f64::from(h) - margin_px
    }
}

/// One imaging view: an EOS slot-scanning view or a pinhole camera.
#[derive(Debug, Clone, PartialEq)]
pub enum Camera {
    /// An EOS view ([`EosView`]).
    Eos(EosView),
    /// A pinhole (fluoroscope) camera ([`Pinhole`]).
    Pinhole(Pinhole),
}

impl Camera {
    fn inner(&self) -> &dyn Projector {
        match self {
            Camera::Eos(v) => v,
            Camera::Pinhole(c) => c,
        }
    }
}

impl Projector for Camera {
    fn name(&self) -> &str {
        self.inner().name()
    }
    fn size(&self) -> (u32, u32) {
        self.inner().size()
    }
    fn project_with_jacobian(&self, p_m: &Vector3<f64>) -> Option<(ImagePoint, Matrix2x3<f64>)> {
        self.inner().project_with_jacobian(p_m)
    }
    fn project(&self, p_m: &Vector3<f64>) -> Option<ImagePoint> {
        self.inner().project(p_m)
    }
    fn source_for(&self, p_m: &Vector3<f64>) -> Vector3<f64> {
        self.inner().source_for(p_m)
    }
    fn ray(&self, uv: ImagePoint) -> (Vector3<f64>, Vector3<f64>) {
        self.inner().ray(uv)
    }
    fn nominal_pixel_m(&self) -> f64 {
        self.inner().nominal_pixel_m()
    }
}

/// The point closest to a set of rays in the least-squares sense (m), or `None` when the rays
/// are (nearly) parallel: the triangulation of one landmark seen in two or more views.
pub fn triangulate(rays: &[(Vector3<f64>, Vector3<f64>)]) -> Option<Vector3<f64>> {
    // Σ (I − d dᵀ) x = Σ (I − d dᵀ) o
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = Vector3::<f64>::zeros();
    for (o, d) in rays {
        let p = nalgebra::Matrix3::identity() - d * d.transpose();
        a += p;
        b += p * o;
    }
    let eig = a.symmetric_eigen();
    let (lo, hi) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &e| {
            (lo.min(e), hi.max(e))
        });
    if rays.len() < 2 || lo.is_nan() || lo <= 1e-6 * hi {
        return None;
    }
    a.cholesky().map(|c| c.solve(&b))
}
