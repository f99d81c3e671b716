//! Least-squares spheres.
//!
//! [`fit_sphere`]:
//! 1. centre the points on their mean and scale them by their RMS distance to it (conditioning);
//! 2. algebraic fit: `|u|² = 2 u·c + d` is linear in `(c, d)`; solved by SVD, refused when the
//!    smallest singular value is below [`RANK_TOLERANCE`] of the largest (coincident, collinear
//!    or coplanar points: no unique sphere);
//! 3. Gauss-Newton on the geometric residuals `|u − c| − r` from there, at most
//!    [`MAX_ITERATIONS`] steps, until a step is below 1e-13 (scaled units);
//! 4. refused when the radius exceeds [`MAX_RADIUS_RATIO`] times the points' spread (points so
//!    nearly coplanar that the sphere means nothing).

use nalgebra::{DMatrix, DVector, Matrix4, Vector3, Vector4};

use super::AnatomyError;

/// Relative singular value below which the algebraic system counts as rank-deficient.
pub const RANK_TOLERANCE: f64 = 1e-9;
/// Gauss-Newton iterations at most.
pub const MAX_ITERATIONS: usize = 50;
/// Largest radius accepted, in units of the points' RMS distance to their mean.
pub const MAX_RADIUS_RATIO: f64 = 1e4;

/// A fitted sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre (m).
    pub centre_m: [f64; 3],
    /// Radius (m).
    pub radius_m: f64,
    /// RMS of the points' geometric distances to the sphere (m).
    pub rms_m: f64,
}

/// Points centred and scaled, and how to undo it.
struct Scaled {
    points: Vec<Vector3<f64>>,
    mean: Vector3<f64>,
    scale: f64,
}

fn scaled(points_m: &[[f64; 3]]) -> Result<Scaled, AnatomyError> {
    if points_m.len() < 4 {
        return Err(AnatomyError::TooFewPoints {
            what: "sphere fit".into(),
            found: points_m.len(),
            needed: 4,
        });
    }
    if let Some(index) = points_m
        .iter()
        .position(|p| p.iter().any(|v| !v.is_finite()))
    {
        return Err(AnatomyError::NonFinite {
            what: "point",
            index,
        });
    }
    let n = points_m.len() as f64;
    let mean = points_m
        .iter()
        .fold(Vector3::zeros(), |s, p| s + Vector3::from(*p))
        / n;
    let scale = (points_m
        .iter()
        .map(|p| (Vector3::from(*p) - mean).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    if scale <= 0.0 || !scale.is_finite() {
        return Err(AnatomyError::Degenerate {
            reason: "all points coincide".into(),
        });
    }
    Ok(Scaled {
        points: points_m
            .iter()
            .map(|p| (Vector3::from(*p) - mean) / scale)
            .collect(),
        mean,
        scale,
    })
}

/// The algebraic fit in scaled units: (centre, radius).
fn algebraic(points: &[Vector3<f64>]) -> Result<(Vector3<f64>, f64), AnatomyError> {
    let n = points.len();
    let a = DMatrix::from_fn(n, 4, |i, j| if j < 3 { 2.0 * points[i][j] } else { 1.0 });
    let b = DVector::from_fn(n, |i, _| points[i].norm_squared());
    let svd = a.svd(true, true);
    let max = svd.singular_values.max();
    let min = svd.singular_values.min();
    if min <= RANK_TOLERANCE * max || min.is_nan() {
        return Err(AnatomyError::Degenerate {
            reason: format!(
                "the points are coplanar, collinear or too few distinct (singular values \
                 {min:.3e} / {max:.3e})"
            ),
        });
    }
    let x = svd.solve(&b, 0.0).map_err(|e| AnatomyError::Degenerate {
        reason: format!("least squares failed: {e}"),
    })?;
    let c = Vector3::new(x[0], x[1], x[2]);
    let r2 = x[3] + c.norm_squared();
    if r2 <= 0.0 || !r2.is_finite() {
        return Err(AnatomyError::Degenerate {
            reason: "the algebraic fit has no real radius".into(),
        });
    }
    Ok((c, r2.sqrt()))
}

fn rms(points: &[Vector3<f64>], c: &Vector3<f64>, r: f64) -> f64 {
    let sum: f64 = points.iter().map(|p| ((p - c).norm() - r).powi(2)).sum();
    (sum / points.len() as f64).sqrt()
}

/// Gauss-Newton on the geometric distance from `(c, r)`.
fn refine(points: &[Vector3<f64>], mut c: Vector3<f64>, mut r: f64) -> (Vector3<f64>, f64) {
    for _ in 0..MAX_ITERATIONS {
        let mut jtj = Matrix4::zeros();
        let mut jtr = Vector4::zeros();
        for p in points {
            let d = p - c;
            let dist = d.norm();
            if dist == 0.0 {
                continue;
            }
            let j = Vector4::new(-d.x / dist, -d.y / dist, -d.z / dist, -1.0);
            jtj += j * j.transpose();
            jtr += j * (dist - r);
        }
        let Some(step) = jtj.cholesky().map(|ch| ch.solve(&(-jtr))) else {
            break;
        };
        let before = rms(points, &c, r);
        let (c_new, r_new) = (c + step.xyz(), r + step[3]);
        let after = rms(points, &c_new, r_new);
        if after > before || after.is_nan() {
            break; // No further progress at rounding level.
        }
        (c, r) = (c_new, r_new);
        if step.norm() < 1e-13 {
            break;
        }
    }
    (c, r)
}

/// The algebraic fit only, in metres (for comparison with [`fit_sphere`]).
pub fn fit_sphere_algebraic(points_m: &[[f64; 3]]) -> Result<Sphere, AnatomyError> {
    let s = scaled(points_m)?;
    let (c, r) = algebraic(&s.points)?;
    finish(&s, c, r)
}

/// The least-squares sphere through `points_m` (module docs).
pub fn fit_sphere(points_m: &[[f64; 3]]) -> Result<Sphere, AnatomyError> {
    let s = scaled(points_m)?;
    let (c, r) = algebraic(&s.points)?;
    let (c, r) = refine(&s.points, c, r);
    finish(&s, c, r)
}

fn finish(s: &Scaled, c: Vector3<f64>, r: f64) -> Result<Sphere, AnatomyError> {
    if !(r.is_finite() && r > 0.0 && r <= MAX_RADIUS_RATIO) {
        return Err(AnatomyError::Degenerate {
            reason: format!(
                "radius {:.3e} m for points spread over {:.3e} m: nearly coplanar",
                r * s.scale,
                s.scale
            ),
        });
    }
    Ok(Sphere {
        centre_m: (s.mean + c * s.scale).into(),
        radius_m: r * s.scale,
        rms_m: rms(&s.points, &c, r) * s.scale,
    })
}
