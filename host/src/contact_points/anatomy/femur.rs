//! The femoral frame from two spheres fitted to the posterior condyles.
//!
//! Construction ([`femur_construction`]), in the hint frame mirrored to a right knee:
//! 1. posterior-condyle vertices: those whose outward normal is within 60° of posterior
//!    (`n_x ≤ −0.5`), points at least 5° distally (`n_y ≤ −sin 5°`) and is not mostly
//!    medial-lateral (`|n_z| ≤ 0.5`). This keeps the posterior arc of each condyle and leaves out
//!    the distal weight-bearing part (a larger radius), the trochlea, the notch walls and the
//!    sides; the 5° margin keeps out surfaces parallel to the long axis such as a shaft;
//! 2. split at the middle of their z range: medial z below it, lateral above; at least
//!    [`MIN_CONDYLE_VERTICES`] each;
//! 3. a sphere ([`fit_sphere`]) through each half; radii must be 5–60 mm and the centres at
//!    least 10 mm apart;
//! 4. origin = midpoint of the two centres; Z = medial → lateral centre; Y = the hint's Y made
//!    perpendicular to Z (the femoral head is not on a distal-femur mesh, so the hint supplies
//!    the long axis); X = Y × Z (anterior).

use nalgebra::{Isometry3, Vector3};

use super::local::Local;
use super::{AnatomyError, Frame, Sphere, fit_sphere};
use crate::Side;
use crate::io::mesh::TriMesh;

/// Fewest vertices per condyle.
pub const MIN_CONDYLE_VERTICES: usize = 20;
/// Plausible condyle sphere radii (m).
pub const CONDYLE_RADIUS_RANGE_M: (f64, f64) = (0.005, 0.06);

/// The landmarks behind a femoral frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FemurLandmarks {
    /// Sphere of the medial posterior condyle (mesh coordinates).
    pub medial: Sphere,
    /// Sphere of the lateral posterior condyle.
    pub lateral: Sphere,
    /// Vertices used for the medial and the lateral sphere.
    pub vertices: (usize, usize),
}

/// genu's femoral frame of a distal femur (or femoral component) mesh (module docs).
pub fn femur_frame(
    mesh: &TriMesh,
    side: Side,
    hint: &Isometry3<f64>,
) -> Result<Frame, AnatomyError> {
    Ok(femur_construction(mesh, side, hint)?.0)
}

/// The femoral frame and its landmarks.
pub fn femur_construction(
    mesh: &TriMesh,
    side: Side,
    hint: &Isometry3<f64>,
) -> Result<(Frame, FemurLandmarks), AnatomyError> {
    let local = Local::new(mesh, side, hint, -Vector3::y())?;
    let margin = 5f64.to_radians().sin();
    let candidates: Vec<usize> = (0..local.points.len())
        .filter(|&i| {
            let n = local.normals[i];
            n.x <= -0.5 && n.y <= -margin && n.z.abs() <= 0.5 && local.areas[i] > 0.0
        })
        .collect();
    let (lo, hi) = candidates
        .iter()
        .map(|&i| local.points[i].z)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(z), hi.max(z))
        });
    let mid = 0.5 * (lo + hi);
    let half = |medial: bool| -> Vec<[f64; 3]> {
        candidates
            .iter()
            .map(|&i| local.points[i])
            .filter(|p| if medial { p.z < mid } else { p.z > mid })
            .map(Into::into)
            .collect()
    };
    let fit = |points: Vec<[f64; 3]>, what: &str| -> Result<(Sphere, usize), AnatomyError> {
        if points.len() < MIN_CONDYLE_VERTICES {
            return Err(AnatomyError::TooFewPoints {
                what: format!("{what} posterior-condyle vertices"),
                found: points.len(),
                needed: MIN_CONDYLE_VERTICES,
            });
        }
        let sphere = fit_sphere(&points)?;
        let (min, max) = CONDYLE_RADIUS_RANGE_M;
        if !(min..=max).contains(&sphere.radius_m) {
            return Err(AnatomyError::Implausible {
                what: format!(
                    "{what} condyle sphere radius {:.1} mm (expected {:.0}–{:.0} mm)",
                    sphere.radius_m * 1e3,
                    min * 1e3,
                    max * 1e3
                ),
            });
        }
        Ok((sphere, points.len()))
    };
    let (medial, n_medial) = fit(half(true), "medial")?;
    let (lateral, n_lateral) = fit(half(false), "lateral")?;
    let cm = Vector3::from(medial.centre_m);
    let cl = Vector3::from(lateral.centre_m);
    let across = cl - cm;
    if across.norm() < 0.01 {
        return Err(AnatomyError::Implausible {
            what: format!(
                "condyle sphere centres {:.1} mm apart (at least 10 mm expected)",
                across.norm() * 1e3
            ),
        });
    }
    let z = across.normalize();
    let y = (Vector3::y() - z * z.y).normalize();
    let x = y.cross(&z);
    let frame = local.to_mesh(0.5 * (cm + cl), x, y);
    // The spheres back in mesh coordinates.
    let to_mesh = |s: &Sphere| {
        let c = local.to_mesh(Vector3::from(s.centre_m), x, y).origin_m;
        Sphere { centre_m: c, ..*s }
    };
    let landmarks = FemurLandmarks {
        medial: to_mesh(&medial),
        lateral: to_mesh(&lateral),
        vertices: (n_medial, n_lateral),
    };
    Ok((frame, landmarks))
}
