//! Registration: bone and implant models posed from biplane radiographs (EOS) or fluoroscopy,
//! and onto other 3D data; the postures that `genu contact` reads; the error study.
//!
//! # Tour
//! - Imaging geometry:
//!   - [`projector`]: the [`Projector`] trait, genu's pixel convention (pixel `(i, j)` has its
//!     centre at `(i + ½, j + ½)`), [`Camera`] and ray [`projector::triangulate`];
//!   - [`eos`]: the EOS slot-scanning views (fan horizontally, parallel vertically) and the
//!     documented installation `contact_points/registration/eos.toml`;
//!   - [`pinhole`]: a calibrated pinhole camera (single- or biplane fluoroscopy);
//!   - [`geometry`]: the geometry file of `genu register` (an `eos.toml` or a `cameras.toml`).
//! - Images and contours:
//!   - [`raster`]: binary masks, projected triangles, mesh silhouettes, morphology;
//!   - [`edt`]: the exact Euclidean distance transform;
//!   - [`contour`]: observed contours (marching squares of a mask, or polylines) and their
//!     distance field;
//!   - [`target`]: what one view shows of one bone;
//!   - [`image_io`]: mask PNGs (8/16-bit grey), contour CSVs, overlays (the projected contour
//!     over the image) as PNG.
//! - 2D/3D: [`silhouette`] (the outer occluding contour of a posed mesh) and [`fit`] (robust
//!   contour distance, Levenberg–Marquardt coarse to fine with restarts, [`conditioning`]).
//! - 3D–3D: [`rigid`] (Kabsch / Umeyama from corresponding points, with optional scale) and
//!   [`icp`] (point-to-plane ICP with trimmed correspondences); both report
//!   [`conditioning::Conditioning`], which flags rotationally symmetric shapes.
//! - [`landmarks`]: initial poses from landmarks clicked in two views, or from the masks'
//!   centroids.
//! - [`squat`]: `genu register --config squat.toml`: femur and tibia registered per posture
//!   into the pose CSV `genu contact` reads, optionally contact and fit in the same run, so
//!   that register → contact → fit is one pipeline; [`example`] writes a worked example from
//!   the shared data (`genu register-study --example DIR`).
//! - [`mesh_check`]: mesh units (millimetres where metres are expected).
//! - The error study: [`synthetic`] (views of real meshes at known poses, and their
//!   perturbations: pixel noise, dilation/erosion, gaps, shape error), [`subjects`]
//!   (lenhart2015 and DM from the shared data, DM's implant placement from `DM.osim`) and
//!   [`study`] (`genu register-study`: Monte Carlo, RMSE tables; the figure is
//!   `plot::registration_study`).
//!
//! # Conventions
//! - Frames: the **scanner frame** has its origin at the isocentre, Y up (the scan direction),
//!   X and Z horizontal; with the subject facing +X, right side at +Z, it is genu's X anterior,
//!   Y proximal, Z lateral (right knee). Meshes are in their own bone frames (genu's: X anterior,
//!   Y proximal, Z lateral); a pose maps mesh points into the scanner frame.
//! - Units: metres inside (meshes, poses), pixels in images. Files say their unit in their keys:
//!   `eos.toml` and `squat.toml` lengths in millimetres (`-mm`), meshes in metres unless
//!   `unit = "mm"`, pose CSVs in metres ([`crate::contact_points::pose::csv`]). Reports give mm
//!   and degrees.
//! - A pose relative to another bone is `femur_to_tibia = tibia⁻¹ · femur` (mesh → scanner
//!   poses): it maps femur points into the tibia frame, as [`crate::contact_points::pose`] has it.
//! - Images: `u` along the columns, `v` down the rows, pixel centres at `i + ½`
//!   ([`projector`]); a mask pixel is inside a projected shape when its centre is ([`raster`]).
//!
//! # What a fit can and cannot see
//! EOS (and any biplane system with horizontal rays) sees a long bone's rotation about its own
//! axis only through the bone's asymmetry: that is the fits' weakest direction
//! ([`conditioning::Conditioning`] reports it), and a surface patch such as a tibial plateau,
//! seen edge-on by both views, is its extreme case.

pub mod conditioning;
pub mod contour;
pub mod edt;
pub mod eos;
pub mod example;
pub mod fit;
pub mod geometry;
pub mod icp;
pub mod image_io;
pub mod landmarks;
pub mod mesh_check;
pub mod pinhole;
pub mod projector;
pub mod raster;
pub mod rigid;
pub mod silhouette;
pub mod squat;
pub mod study;
pub mod subjects;
pub mod synthetic;
pub mod target;

use std::path::PathBuf;

pub use eos::{EosGeometry, EosView};
pub use fit::{Fit2d3d, FitSettings, Loss, Model, View, register};
pub use pinhole::Pinhole;
pub use projector::{Camera, Projector};
pub use silhouette::SilhouetteMesh;
pub use target::Target;

/// Why a registration input or step failed. Every variant names the file (or what stands for it).
#[derive(Debug, thiserror::Error)]
pub enum RegistrationError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A TOML file does not parse (unknown key, wrong type, syntax).
    #[error("{path}: {message}")]
    Config {
        /// The file.
        path: String,
        /// The parser's message (with line and key).
        message: String,
    },
    /// A value is out of range.
    #[error("{path}: {field}: {message}")]
    InvalidConfig {
        /// The file (or what stands for it).
        path: String,
        /// The key.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// An image could not be decoded, or is not a grey mask.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A mask does not have the size of its view's image.
    #[error(
        "{}: the mask is {}×{} pixels but the {view} view's images are {}×{} (columns × rows); \
         is it the right view, or was the image resampled?",
        path.display(), found.0, found.1, expected.0, expected.1
    )]
    MaskSize {
        /// The file.
        path: PathBuf,
        /// The view.
        view: String,
        /// Its size.
        found: (u32, u32),
        /// The view's size.
        expected: (u32, u32),
    },
    /// A mask (or contour) has no contour inside the image.
    #[error("{path}: empty mask: no bone contour inside the image ({pixels} pixels set)")]
    EmptyMask {
        /// The file.
        path: String,
        /// Pixels set.
        pixels: usize,
    },
    /// At the initial pose no vertex of the model projects into a view.
    #[error(
        "{path}: the {view} view does not see the bone at the initial pose (no vertex projects \
         into the image); check the initial pose, the geometry and the mesh's unit"
    )]
    NotInView {
        /// The view.
        view: String,
        /// The view's observation (mask or contour file).
        path: String,
    },
    /// A pose has a NaN or infinite entry.
    #[error("{path}: pose is not finite: {what}")]
    NonFinitePose {
        /// The file (or what stands for it).
        path: String,
        /// Which pose or field.
        what: String,
    },
    /// A mesh's size says it is in another unit than declared.
    #[error(
        "{}: the mesh spans {extent:.4} {declared} — {hint}",
        path.display()
    )]
    MeshUnit {
        /// The file.
        path: PathBuf,
        /// Its largest bounding-box edge, in the declared unit.
        extent: f64,
        /// The declared unit (`m` or `mm`).
        declared: &'static str,
        /// What to do.
        hint: String,
    },
    /// A mesh cannot be read or is not a usable surface.
    #[error("{}: {message}", path.display())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A CSV (contour, landmarks) is malformed.
    #[error("{}: line {line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A 3D–3D registration has too little to work with.
    #[error("{what}: {message}")]
    Degenerate {
        /// Which registration.
        what: String,
        /// Why.
        message: String,
    },
}

#[cfg(test)]
mod tests;
