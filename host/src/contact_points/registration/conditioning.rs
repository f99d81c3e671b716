//! How well a registration constrains each rigid motion: the eigen-analysis of the 6 × 6
//! Gauss–Newton matrix `JᵀWJ` at the solution (Gelfand et al. 2003, "Geometrically stable
//! sampling for the ICP algorithm", for the 3D–3D case).
//!
//! # Parameters
//! A small motion is `(ρ, τ)`: a rotation vector `ω` about the model's centroid, scaled by the
//! model's RMS radius `L` (`ρ = L·ω`, the arc it moves a typical point through), and a
//! translation `τ`, both in millimetres, in the scanner (or target) frame. With that scaling the
//! eigenvalues of rotations and translations compare, and an eigenvector mixes them fairly.
//!
//! # Report
//! - `eigenvalues` (ascending) of `JᵀWJ / N`: residual² per mm² per point (px²/mm² for the
//!   2D/3D fit, dimensionless for ICP);
//! - `condition_number` = largest / smallest eigenvalue;
//! - `weak`: every eigen-direction whose eigenvalue is below [`WEAK_RELATIVE`] of the largest,
//!   described as the rotation axis and translation it mostly is — the motions the data barely
//!   see (a sphere's three rotations, a cylinder's spin and slide);
//! - `sd_translation_mm` / `sd_rotation_deg`: the standard errors of the six parameters from
//!   `σ²·(JᵀWJ)⁻¹`, `σ²` the residual variance. Neighbouring contour points are not independent,
//!   so these are lower bounds: use them to compare directions, not as error bars.

use nalgebra::{Matrix6, SymmetricEigen, Vector3};
use serde::Serialize;

/// Relative eigenvalue below which a direction is reported as weak.
pub const WEAK_RELATIVE: f64 = 1e-3;

/// One poorly constrained direction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeakDirection {
    /// Its eigenvalue over the largest.
    pub relative_eigenvalue: f64,
    /// The rotation part (unit axis times its share of the eigenvector, scanner frame).
    pub rotation: [f64; 3],
    /// The translation part.
    pub translation: [f64; 3],
    /// In words: "rotation about (0.00, 1.00, 0.00)" or "translation along (…)".
    pub description: String,
}

/// The conditioning report (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Conditioning {
    /// Eigenvalues of `JᵀWJ / N`, ascending.
    pub eigenvalues: [f64; 6],
    /// Largest over smallest eigenvalue (infinite when the smallest is 0).
    pub condition_number: f64,
    /// The length that scales rotations (mm).
    pub radius_mm: f64,
    /// Directions whose eigenvalue is below [`WEAK_RELATIVE`] of the largest.
    pub weak: Vec<WeakDirection>,
    /// Standard errors of the translation (mm, scanner axes).
    pub sd_translation_mm: [f64; 3],
    /// Standard errors of the rotation (deg, about the scanner axes).
    pub sd_rotation_deg: [f64; 3],
}

impl Conditioning {
    /// Whether some direction is weak.
    pub fn is_degenerate(&self) -> bool {
        !self.weak.is_empty()
    }

    /// The analysis of `h = Σ w JᵀJ` over `n` residuals whose weighted squared sum is `rss`, with
    /// parameters ordered `(ρ, τ)` in metres and the rotation scale `radius_m` (module docs).
    pub fn from_normal_matrix(h: &Matrix6<f64>, n: usize, rss: f64, radius_m: f64) -> Self {
        // From metres to millimetres: H scales by 1e-6.
        let hn = h * (1e-6 / n.max(1) as f64);
        let eig = SymmetricEigen::new(hn);
        let mut order: Vec<usize> = (0..6).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let mut eigenvalues = [0.0; 6];
        for (e, &k) in eigenvalues.iter_mut().zip(&order) {
            *e = eig.eigenvalues[k].max(0.0);
        }
        let largest = eigenvalues[5];
        let condition_number = if eigenvalues[0] > 0.0 {
            largest / eigenvalues[0]
        } else {
            f64::INFINITY
        };
        let mut weak = Vec::new();
        for &k in &order {
            let rel = eig.eigenvalues[k].max(0.0) / largest.max(f64::MIN_POSITIVE);
            if rel >= WEAK_RELATIVE {
                continue;
            }
            let v = eig.eigenvectors.column(k);
            let rot = Vector3::new(v[0], v[1], v[2]);
            let tr = Vector3::new(v[3], v[4], v[5]);
            let describe = |what: &str, a: &Vector3<f64>| {
                let u = a.normalize();
                format!("{what} ({:.2}, {:.2}, {:.2})", u.x, u.y, u.z)
            };
            let description = if rot.norm() >= tr.norm() {
                let mut d = describe("rotation about", &rot);
                if tr.norm() > 0.1 {
                    d.push_str(&format!(" with {}", describe("translation along", &tr)));
                }
                d
            } else {
                let mut d = describe("translation along", &tr);
                if rot.norm() > 0.1 {
                    d.push_str(&format!(" with {}", describe("rotation about", &rot)));
                }
                d
            };
            weak.push(WeakDirection {
                relative_eigenvalue: rel,
                rotation: rot.into(),
                translation: tr.into(),
                description,
            });
        }
        // Standard errors: σ² (Σ w JᵀJ)⁻¹ in mm (H in metres → mm²: ×1e-6).
        let dof = n.saturating_sub(6).max(1) as f64;
        let sigma2 = rss / dof;
        let hmm = h * 1e-6;
        let inv = pseudo_inverse(&hmm);
        let sd = |k: usize| (sigma2 * inv[(k, k)]).max(0.0).sqrt();
        let radius_mm = radius_m * 1e3;
        let rot_deg = |k: usize| {
            if radius_mm > 0.0 {
                (sd(k) / radius_mm).to_degrees()
            } else {
                f64::INFINITY
            }
        };
        Self {
            eigenvalues,
            condition_number,
            radius_mm,
            weak,
            sd_translation_mm: [sd(3), sd(4), sd(5)],
            sd_rotation_deg: [rot_deg(0), rot_deg(1), rot_deg(2)],
        }
    }
}

/// The Moore–Penrose inverse of a symmetric 6 × 6 matrix (eigenvalues below 1e-12 of the
/// largest count as 0, and their directions get an infinite variance).
fn pseudo_inverse(h: &Matrix6<f64>) -> Matrix6<f64> {
    let eig = SymmetricEigen::new(*h);
    let largest = eig.eigenvalues.iter().fold(0.0_f64, |m, &e| m.max(e));
    let mut out = Matrix6::zeros();
    for k in 0..6 {
        let e = eig.eigenvalues[k];
        let v = eig.eigenvectors.column(k);
        let inv = if e > 1e-12 * largest {
            1.0 / e
        } else {
            f64::INFINITY
        };
        if inv.is_infinite() {
            for i in 0..6 {
                if v[i].abs() > 1e-6 {
                    out[(i, i)] = f64::INFINITY;
                }
            }
            continue;
        }
        out += v * v.transpose() * inv;
    }
    out
}
