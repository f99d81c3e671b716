//! The closed-form fit of corresponding points: Kabsch (rotation and translation) and Umeyama
//! (with a uniform scale), weighted, with the reflection fix.
//!
//! For source points `sᵢ`, target points `tᵢ` and weights `wᵢ` (means `μs`, `μt` over `W = Σ wᵢ`),
//! `Σ = (1/W) Σ wᵢ (tᵢ − μt)(sᵢ − μs)ᵀ = U D Vᵀ`, `S = diag(1, 1, det U · det V)`:
//!
//! ```text
//! R = U S Vᵀ,   c = tr(D S) / σs²  (σs² = (1/W) Σ wᵢ |sᵢ − μs|²; c = 1 without scale),   t = μt − c R μs
//! ```
//!
//! minimises `Σ wᵢ |c R sᵢ + t − tᵢ|²` (Umeyama 1991, IEEE PAMI 13:376). Points on one line leave
//! the rotation about that line free: that is [`RegistrationError::Degenerate`], not a pose.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::RegistrationError;

/// A similarity `p ↦ scale · R p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// The rotation.
    pub rotation: UnitQuaternion<f64>,
    /// The translation (m).
    pub translation_m: Vector3<f64>,
    /// The uniform scale (1 for a rigid fit).
    pub scale: f64,
}

impl Similarity {
    /// The image of `p`.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p * self.scale + self.translation_m
    }

    /// The rigid part (rotation and translation, the scale dropped).
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.translation_m), self.rotation)
    }
}

/// A fit of corresponding points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointFit {
    /// Source → target.
    pub transform: Similarity,
    /// Weighted RMS distance after the fit (m).
    pub rms_m: f64,
    /// Largest distance after the fit (m).
    pub max_m: f64,
    /// Singular values of the centred source points' spread (m, descending): the second one
    /// near 0 means collinear points.
    pub spread_m: [f64; 3],
}

/// Fits `source` onto `target` (same length, corresponding by index), with optional weights
/// and optional scale (module docs). `what` names the fit in errors.
///
/// Errors: [`RegistrationError::Degenerate`] for fewer than 3 pairs, different lengths, a
/// non-finite point or weight, weights that do not sum to a positive number, or collinear
/// source or target points (second spread singular value below 1e-9 of the first).
pub fn fit_points(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    weights: Option<&[f64]>,
    with_scale: bool,
    what: &str,
) -> Result<PointFit, RegistrationError> {
    let fail = |message: String| RegistrationError::Degenerate {
        what: what.to_owned(),
        message,
    };
    if source.len() != target.len() {
        return Err(fail(format!(
            "{} source points but {} target points",
            source.len(),
            target.len()
        )));
    }
    if source.len() < 3 {
        return Err(fail(format!(
            "{} point pairs; at least 3 not on one line are needed",
            source.len()
        )));
    }
    if let Some(w) = weights
        && w.len() != source.len()
    {
        return Err(fail(format!(
            "{} weights for {} points",
            w.len(),
            source.len()
        )));
    }
    let weight = |i: usize| weights.map_or(1.0, |w| w[i]);
    for i in 0..source.len() {
        if !(source[i]
            .iter()
            .chain(target[i].iter())
            .all(|v| v.is_finite())
            && weight(i).is_finite()
            && weight(i) >= 0.0)
        {
            return Err(fail(format!(
                "pair {i} has a non-finite point or a bad weight"
            )));
        }
    }
    let total: f64 = (0..source.len()).map(weight).sum();
    if total.is_nan() || total <= 0.0 {
        return Err(fail("the weights sum to zero".into()));
    }
    let mean = |pts: &[Vector3<f64>]| {
        pts.iter()
            .enumerate()
            .fold(Vector3::zeros(), |s, (i, p)| s + p * weight(i))
            / total
    };
    let (ms, mt) = (mean(source), mean(target));
    let mut cov = Matrix3::zeros();
    let mut ss = Matrix3::zeros();
    let mut st = Matrix3::zeros();
    let mut var_s = 0.0;
    for i in 0..source.len() {
        let (ds, dt) = (source[i] - ms, target[i] - mt);
        let w = weight(i) / total;
        cov += dt * ds.transpose() * w;
        ss += ds * ds.transpose() * w;
        st += dt * dt.transpose() * w;
        var_s += ds.norm_squared() * w;
    }
    let spread = |m: &Matrix3<f64>| {
        let mut e: Vec<f64> = m
            .symmetric_eigenvalues()
            .iter()
            .map(|v| v.max(0.0).sqrt())
            .collect();
        e.sort_by(|a, b| b.total_cmp(a));
        [e[0], e[1], e[2]]
    };
    let spread_m = spread(&ss);
    for (name, s) in [("source", spread_m), ("target", spread(&st))] {
        if s[1] <= 1e-9 * s[0].max(f64::MIN_POSITIVE) {
            return Err(fail(format!(
                "the {name} points lie on one line (spread {:.3e}, {:.3e}, {:.3e} m): the rotation \
                 about it is undetermined",
                s[0], s[1], s[2]
            )));
        }
    }
    let svd = cov.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(fail("the SVD of the cross-covariance failed".into()));
    };
    let d = if u.determinant() * v_t.determinant() < 0.0 {
        -1.0
    } else {
        1.0
    };
    let s = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d));
    let r = u * s * v_t;
    let scale = if with_scale {
        let sv = svd.singular_values;
        (sv[0] + sv[1] + d * sv[2]) / var_s
    } else {
        1.0
    };
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let translation_m = mt - rotation * ms * scale;
    let transform = Similarity {
        rotation,
        translation_m,
        scale,
    };
    let (mut sum, mut max_m) = (0.0, 0.0_f64);
    for i in 0..source.len() {
        let e = (transform.apply(&source[i]) - target[i]).norm();
        sum += weight(i) * e * e;
        max_m = max_m.max(e);
    }
    Ok(PointFit {
        transform,
        rms_m: (sum / total).sqrt(),
        max_m,
        spread_m,
    })
}

/// The rigid transform of named landmarks: `source` and `target` are `(name, point)` lists
/// matched by name (order free, names unique); unmatched names are ignored.
pub fn fit_named(
    source: &[(String, Vector3<f64>)],
    target: &[(String, Vector3<f64>)],
    what: &str,
) -> Result<(PointFit, Vec<String>), RegistrationError> {
    let mut names = Vec::new();
    let (mut s, mut t) = (Vec::new(), Vec::new());
    for (name, p) in source {
        if let Some((_, q)) = target.iter().find(|(n, _)| n == name) {
            names.push(name.clone());
            s.push(*p);
            t.push(*q);
        }
    }
    let fit = fit_points(&s, &t, None, false, what)?;
    Ok((fit, names))
}
