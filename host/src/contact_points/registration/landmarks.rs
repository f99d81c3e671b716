//! Initial poses: from landmarks clicked in two or more views, or from where the masks are.
//!
//! - [`from_landmarks`]: each named landmark seen in at least two views is triangulated
//!   ([`super::projector::triangulate`]) and the mesh's landmarks of the same names are fitted
//!   onto those points ([`super::rigid::fit_points`], Kabsch): at least three, not on a line.
//! - [`from_masks`]: the mesh turned by a given rotation, its centroid moved until the centroids
//!   of its silhouettes match those of the observed masks (triangulated), three passes so that a
//!   bone running out of the field of view is matched on its visible part.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::RegistrationError;
use super::projector::{Projector, triangulate};
use super::raster::Mask;
use super::synthetic::render_mask;
use crate::io::mesh::TriMesh;

/// A view and the landmarks clicked in it (`name`, image point).
pub type ClickedView<'a> = (&'a dyn Projector, &'a [(String, [f64; 2])]);

/// The mesh → scanner pose that puts the mesh's landmarks (`model`, mesh frame, m) on the
/// triangulation of the same names clicked in the views (`views`: the projector and its
/// landmarks). `what` names the source in errors.
pub fn from_landmarks(
    model: &[(String, Vector3<f64>)],
    views: &[ClickedView<'_>],
    what: &str,
) -> Result<Isometry3<f64>, RegistrationError> {
    let mut source = Vec::new();
    let mut target = Vec::new();
    for (name, p) in model {
        let rays: Vec<_> = views
            .iter()
            .filter_map(|(view, marks)| {
                marks
                    .iter()
                    .find(|(n, _)| n == name)
                    .map(|(_, uv)| view.ray(*uv))
            })
            .collect();
        if rays.len() < 2 {
            continue;
        }
        if let Some(q) = triangulate(&rays) {
            source.push(*p);
            target.push(q);
        }
    }
    let fit = super::rigid::fit_points(&source, &target, None, false, what)?;
    Ok(fit.transform.isometry())
}

/// The mesh → scanner pose with orientation `rotation` whose silhouettes' centroids match the
/// masks' (module docs). `views` pairs each projector with its mask. Errors:
/// [`RegistrationError::Degenerate`] when the centroids cannot be triangulated (fewer than two
/// views) or a view does not see the placed mesh.
pub fn from_masks(
    mesh: &TriMesh,
    rotation: UnitQuaternion<f64>,
    views: &[(&dyn Projector, &Mask)],
    what: &str,
) -> Result<Isometry3<f64>, RegistrationError> {
    let fail = |message: String| RegistrationError::Degenerate {
        what: what.to_owned(),
        message,
    };
    let n = mesh.vertices_m.len().max(1) as f64;
    let centroid = mesh
        .vertices_m
        .iter()
        .fold(Vector3::zeros(), |s, v| s + Vector3::from(*v))
        / n;
    let observed: Vec<[f64; 2]> = views
        .iter()
        .map(|(v, m)| {
            m.centroid()
                .ok_or_else(|| fail(format!("the {} mask is empty", v.name())))
        })
        .collect::<Result<_, _>>()?;
    let rays: Vec<_> = views
        .iter()
        .zip(&observed)
        .map(|((v, _), c)| v.ray(*c))
        .collect();
    let mut at = triangulate(&rays).ok_or_else(|| {
        fail("the masks' centroids cannot be triangulated (two views needed)".into())
    })?;
    let pose_at =
        |p: &Vector3<f64>| Translation3::from(*p) * rotation * Translation3::from(-centroid);
    for _ in 0..3 {
        let pose = pose_at(&at);
        // Per view, aim the placed centroid's image by the silhouette centroid's error.
        let mut aims = Vec::new();
        for ((view, _), obs) in views.iter().zip(&observed) {
            let Some(c) = render_mask(mesh, &pose, *view, 0)
                .filter(|m| m.count() > 0)
                .and_then(|m| m.centroid())
            else {
                return Err(fail(format!(
                    "the {} view does not see the mesh placed at the masks' centroids",
                    view.name()
                )));
            };
            let Some(p) = view.project(&at) else {
                return Err(fail(format!(
                    "the {} view cannot image the placed centroid",
                    view.name()
                )));
            };
            aims.push(view.ray([p[0] + obs[0] - c[0], p[1] + obs[1] - c[1]]));
        }
        match triangulate(&aims) {
            Some(next) => at = next,
            None => break,
        }
    }
    Ok(pose_at(&at))
}
