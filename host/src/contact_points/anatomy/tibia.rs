//! The tibial frame from the centres of the two plateau compartments.
//!
//! Construction ([`tibia_construction`]), in the hint frame mirrored to a right knee:
//! 1. plateau vertices: outward normal within 35° of proximal (`n_y ≥ cos 35°`) and height
//!    within [`PLATEAU_DEPTH_M`] of the highest vertex;
//! 2. split at the middle of their z range, leaving out a band of ±[`EMINENCE_BAND`] of that
//!    range around it (the intercondylar eminence): medial below, lateral above; at least
//!    [`MIN_PLATEAU_VERTICES`] each;
//! 3. compartment centres = area-weighted centroids of each side's vertices;
//! 4. Y = the hint's Y (the long axis: a proximal patch has no malleoli); Z = medial → lateral
//!    centre made perpendicular to Y; X = Y × Z (anterior); origin = midpoint of the two centres
//!    (the plateau centre, at the mean height of the compartments, between the spines).

use nalgebra::{Isometry3, Vector3};

use super::local::Local;
use super::{AnatomyError, Frame};
use crate::Side;
use crate::io::mesh::TriMesh;

/// Fewest vertices per compartment.
pub const MIN_PLATEAU_VERTICES: usize = 20;
/// Depth below the highest vertex within which plateau vertices are taken (m).
pub const PLATEAU_DEPTH_M: f64 = 0.02;
/// Half-width of the excluded eminence band, as a fraction of the plateau's ML range.
pub const EMINENCE_BAND: f64 = 0.1;

/// The landmarks behind a tibial frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TibiaLandmarks {
    /// Centre of the medial compartment (mesh coordinates, m).
    pub medial_centre_m: [f64; 3],
    /// Centre of the lateral compartment.
    pub lateral_centre_m: [f64; 3],
    /// Vertices in the medial and the lateral compartment.
    pub vertices: (usize, usize),
    /// Medial-lateral width of the plateau vertices (m).
    pub plateau_width_m: f64,
}

/// genu's tibial frame of a proximal tibia (or tibial insert) mesh (module docs).
pub fn tibia_frame(
    mesh: &TriMesh,
    side: Side,
    hint: &Isometry3<f64>,
) -> Result<Frame, AnatomyError> {
    Ok(tibia_construction(mesh, side, hint)?.0)
}

/// The tibial frame and its landmarks.
pub fn tibia_construction(
    mesh: &TriMesh,
    side: Side,
    hint: &Isometry3<f64>,
) -> Result<(Frame, TibiaLandmarks), AnatomyError> {
    let local = Local::new(mesh, side, hint, Vector3::y())?;
    let top = local
        .points
        .iter()
        .map(|p| p.y)
        .fold(f64::NEG_INFINITY, f64::max);
    let cos = 35f64.to_radians().cos();
    let plateau: Vec<usize> = (0..local.points.len())
        .filter(|&i| {
            local.normals[i].y >= cos
                && local.points[i].y >= top - PLATEAU_DEPTH_M
                && local.areas[i] > 0.0
        })
        .collect();
    let (lo, hi) = plateau
        .iter()
        .map(|&i| local.points[i].z)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(z), hi.max(z))
        });
    let width = hi - lo;
    let mid = 0.5 * (lo + hi);
    let band = EMINENCE_BAND * width;
    let centre = |medial: bool, what: &str| -> Result<(Vector3<f64>, usize), AnatomyError> {
        let side: Vec<usize> = plateau
            .iter()
            .copied()
            .filter(|&i| {
                let z = local.points[i].z;
                if medial {
                    z < mid - band
                } else {
                    z > mid + band
                }
            })
            .collect();
        if side.len() < MIN_PLATEAU_VERTICES {
            return Err(AnatomyError::TooFewPoints {
                what: format!("{what} plateau vertices"),
                found: side.len(),
                needed: MIN_PLATEAU_VERTICES,
            });
        }
        let area: f64 = side.iter().map(|&i| local.areas[i]).sum();
        let sum = side.iter().fold(Vector3::zeros(), |s, &i| {
            s + local.points[i] * local.areas[i]
        });
        Ok((sum / area, side.len()))
    };
    let (cm, n_medial) = centre(true, "medial")?;
    let (cl, n_lateral) = centre(false, "lateral")?;
    let y = Vector3::y();
    let across = cl - cm;
    let across = across - y * across.y;
    if across.norm() < 0.01 {
        return Err(AnatomyError::Implausible {
            what: format!(
                "plateau compartment centres {:.1} mm apart (at least 10 mm expected)",
                across.norm() * 1e3
            ),
        });
    }
    let z = across.normalize();
    let x = y.cross(&z);
    let frame = local.to_mesh(0.5 * (cm + cl), x, y);
    let point = |p: Vector3<f64>| local.to_mesh(p, x, y).origin_m;
    Ok((
        frame,
        TibiaLandmarks {
            medial_centre_m: point(cm),
            lateral_centre_m: point(cl),
            vertices: (n_medial, n_lateral),
            plateau_width_m: width,
        },
    ))
}
