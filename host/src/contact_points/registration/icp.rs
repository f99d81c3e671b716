//! Point-to-plane ICP with trimmed correspondences (Chen & Medioni 1992; trimming as in
//! libpointmatcher's default chain): a mesh (an implant CAD, a bone model) onto a target surface
//! (a bone model, a CT or MRI segmentation).
//!
//! # Method
//! Each iteration moves the source points (the centroids of the source mesh's triangles,
//! weighted by their areas, so that the surface is sampled evenly) by the current pose,
//! finds each one's closest point `q` on the target ([`crate::contact_points::distance::Bvh`], within
//! [`IcpSettings::max_distance_m`]) and that triangle's normal `n`, keeps the
//! [`IcpSettings::trim_fraction`] of pairs with the smallest distances, and solves the linearised
//! `min Σ (n · (p + ω × (p − c) + τ − q))²` (6 × 6 normal equations, rotation about the
//! points' centroid `c`). It stops when a step moves the points by less than
//! [`IcpSettings::tolerance_m`].
//!
//! The [`Conditioning`] of the last normal matrix says which motions the surfaces cannot fix:
//! a sphere leaves three rotations, a cylinder its spin, a plane three motions. Then the
//! result is flagged ([`Icp::degenerate`]) rather than reported as a confident pose.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use serde::Serialize;

use super::RegistrationError;
use super::conditioning::Conditioning;
use crate::contact_points::distance::{Bvh, MeshDistance};
use crate::io::mesh::TriMesh;

/// A source point paired with the target: distance (m), point, closest point, normal, weight.
type Pair = (f64, Vector3<f64>, Vector3<f64>, Vector3<f64>, f64);

/// Settings of [`icp`].
#[derive(Debug, Clone, PartialEq)]
pub struct IcpSettings {
    /// Largest number of iterations.
    pub max_iterations: usize,
    /// Fraction of the pairs kept, the nearest (libpointmatcher's default: 0.85).
    pub trim_fraction: f64,
    /// Pairs farther apart are not pairs (m).
    pub max_distance_m: f64,
    /// Stop when a step moves the points by less than this (m).
    pub tolerance_m: f64,
}

impl Default for IcpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 60,
            trim_fraction: 0.85,
            max_distance_m: 0.010,
            tolerance_m: 1e-9,
        }
    }
}

/// The result of [`icp`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Icp {
    /// Source → target.
    #[serde(skip)]
    pub pose: Isometry3<f64>,
    /// RMS point-to-plane distance of the kept pairs (mm).
    pub rms_mm: f64,
    /// RMS point-to-point distance of the kept pairs (mm).
    pub rms_point_mm: f64,
    /// Pairs kept at the last iteration.
    pub pairs: usize,
    /// Source points (triangle centroids).
    pub points: usize,
    /// Iterations run.
    pub iterations: usize,
    /// Whether the step tolerance was reached.
    pub converged: bool,
    /// The motions the surfaces constrain poorly.
    pub conditioning: Conditioning,
    /// Whether some motion is unconstrained (a rotationally symmetric or flat shape).
    pub degenerate: bool,
}

/// A target surface: the mesh's BVH and triangle normals.
#[derive(Debug)]
pub struct IcpTarget {
    bvh: Bvh,
    normals: Vec<[f64; 3]>,
}

impl IcpTarget {
    /// Indexes `mesh` (metres). `what` names it in errors.
    pub fn new(mesh: &TriMesh, what: &str) -> Result<Self, RegistrationError> {
        let bvh = Bvh::new(mesh).map_err(|e| RegistrationError::Degenerate {
            what: what.to_owned(),
            message: e.to_string(),
        })?;
        Ok(Self {
            bvh,
            normals: mesh.triangle_normals(),
        })
    }
}

/// Registers `source` onto `target` from `initial` (source → target) (module docs). `what`
/// names the pair in errors.
///
/// Errors: [`RegistrationError::NonFinitePose`] for a non-finite initial pose,
/// [`RegistrationError::Degenerate`] when fewer than 6 pairs are within reach.
pub fn icp(
    source: &TriMesh,
    target: &IcpTarget,
    initial: &Isometry3<f64>,
    settings: &IcpSettings,
    what: &str,
) -> Result<Icp, RegistrationError> {
    if !(initial.translation.vector.iter().all(|v| v.is_finite())
        && initial.rotation.coords.iter().all(|v| v.is_finite()))
    {
        return Err(RegistrationError::NonFinitePose {
            path: what.to_owned(),
            what: "initial pose".into(),
        });
    }
    let mut points = Vec::with_capacity(source.triangles.len());
    let mut weights = Vec::with_capacity(source.triangles.len());
    for t in 0..source.triangles.len() {
        if let Some([a, b, c]) = source.triangle_corners_m(t) {
            let area = source.triangle_area_m2(t);
            if area > 0.0 {
                points.push((Vector3::from(a) + Vector3::from(b) + Vector3::from(c)) / 3.0);
                weights.push(area);
            }
        }
    }
    let mean_area = weights.iter().sum::<f64>() / weights.len().max(1) as f64;
    for w in &mut weights {
        *w /= mean_area;
    }
    let centroid = points.iter().fold(Vector3::zeros(), |s, p| s + p) / points.len().max(1) as f64;
    let radius_m = (points
        .iter()
        .map(|p| (p - centroid).norm_squared())
        .sum::<f64>()
        / points.len().max(1) as f64)
        .sqrt()
        .max(1e-9);
    let mut pose = *initial;
    let mut iterations = 0;
    let mut converged = false;
    let mut last = None;
    while iterations < settings.max_iterations {
        iterations += 1;
        let c = (pose * Point3::from(centroid)).coords;
        let mut pairs: Vec<Pair> = points
            .iter()
            .zip(&weights)
            .filter_map(|(x, &w)| {
                let p = (pose * Point3::from(*x)).coords;
                let hit = target
                    .bvh
                    .closest_within([p.x, p.y, p.z], settings.max_distance_m)?;
                let n = Vector3::from(*target.normals.get(hit.triangle as usize)?);
                Some((hit.distance_m, p, Vector3::from(hit.point_m), n, w))
            })
            .collect();
        if pairs.len() < 6 {
            return Err(RegistrationError::Degenerate {
                what: what.to_owned(),
                message: format!(
                    "{} of {} source points within {} mm of the target: is the initial pose \
                     near the answer, and are both meshes in metres?",
                    pairs.len(),
                    points.len(),
                    settings.max_distance_m * 1e3
                ),
            });
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let keep =
            ((pairs.len() as f64 * settings.trim_fraction).ceil() as usize).clamp(6, pairs.len());
        pairs.truncate(keep);
        // Residuals in mm, parameters (ρ = Lω, τ) in m (Conditioning's convention).
        let mut h = Matrix6::zeros();
        let mut g = Vector6::zeros();
        let (mut rss, mut rss_point) = (0.0, 0.0);
        for (d, p, q, n, w) in &pairs {
            let r = 1e3 * n.dot(&(p - q));
            let a = n * 1e3;
            let rot = (p - c).cross(&a) / radius_m;
            let row = Vector6::new(rot.x, rot.y, rot.z, a.x, a.y, a.z);
            h += row * row.transpose() * *w;
            g += row * (w * r);
            rss += w * r * r;
            rss_point += w * (d * 1e3).powi(2);
        }
        let mut damped = h;
        let mu = 1e-12 * h.trace().max(f64::MIN_POSITIVE);
        for k in 0..6 {
            damped[(k, k)] += mu;
        }
        let Some(step) = damped.cholesky().map(|c| c.solve(&(-g))) else {
            break;
        };
        let omega = Vector3::new(step[0], step[1], step[2]) / radius_m;
        let tau = Vector3::new(step[3], step[4], step[5]);
        pose = Translation3::from(c + tau)
            * UnitQuaternion::from_scaled_axis(omega)
            * Translation3::from(-c)
            * pose;
        last = Some((h, pairs.len(), rss, rss_point));
        if omega.norm() * radius_m + tau.norm() < settings.tolerance_m {
            converged = true;
            break;
        }
    }
    let Some((h, n, rss, rss_point)) = last else {
        return Err(RegistrationError::Degenerate {
            what: what.to_owned(),
            message: "no iteration ran".into(),
        });
    };
    let conditioning = Conditioning::from_normal_matrix(&h, n, rss, radius_m);
    Ok(Icp {
        pose,
        rms_mm: (rss / n as f64).sqrt(),
        rms_point_mm: (rss_point / n as f64).sqrt(),
        pairs: n,
        points: points.len(),
        iterations,
        converged,
        degenerate: conditioning.is_degenerate(),
        conditioning,
    })
}
