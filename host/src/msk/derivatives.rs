//! Consistent velocities and accelerations of the natural coordinates over a trial
//! (Moissenet 2012, Multibody Syst Dyn 28:125: projection on the null space of the constraint
//! Jacobian).
//!
//! # Steps
//! 1. Each coordinate's time series is low-passed by the zero-lag Butterworth of
//!    [`crate::filter`] (2nd order forward and backward, "4th-order zero-lag", 6 Hz by default,
//!    configurable or off), then differentiated by central differences
//!    ([`crate::filter::derivative`], [`crate::filter::second_derivative`]): `Q̇_raw`, `Q̈_raw`.
//! 2. At every frame, with the constraint Jacobian `K = ∂Φ/∂Q` evaluated at the frame's `Q`
//!    (the caller's closure) and the projector on its null space `P = I − K⁺K`:
//!    - `Q̇ = P Q̇_raw`, so that `Φ̇ = K Q̇ = 0`;
//!    - `Q̈ = P Q̈_raw − K⁺ (K̇ Q̇)`, so that `Φ̈ = K Q̈ + K̇ Q̇ = 0` (`K K⁺ = I` when `K` has full
//!      row rank, the case of a well-posed model).
//!
//! # `K̇ Q̇`
//! `K̇ Q̇ = (∂K/∂Q · Q̇) Q̇`, the second directional derivative of `Φ` along `Q̇`. It is computed
//! from the Jacobian closure alone by a central directional difference,
//! `K̇ Q̇ ≈ (K(Q + h Q̇) − K(Q − h Q̇)) Q̇ / (2h)`. For the quadratic constraints of the model
//! (rigid body, spherical and universal joints, distances, sphere on plane) `K` is affine in
//! `Q`, so the central difference is **exact** (up to rounding) for any `h`; for constraints that
//! are not quadratic (flexion-dependent contact points) its error is `O(h²)`. `h` is chosen so
//! that the step `h |Q̇|` is 1e-4 (m or unit-vector components), small against the segments'
//! size yet far above rounding.
//!
//! The `Q` returned are the caller's (they satisfy `Φ = 0` from the kinematic optimisation); the
//! filtered ones are only used to differentiate.

use nalgebra::{DMatrix, DVector};

use super::MskError;
use crate::filter::{FilterError, derivative, low_pass, second_derivative};

/// Default cutoff of the zero-lag low-pass on the coordinates (Hz).
pub const DEFAULT_CUTOFF_HZ: f64 = 6.0;

/// Size of the directional step `h |Q̇|` for `K̇ Q̇` (module docs).
const DIRECTIONAL_STEP: f64 = 1e-4;

/// Singular values below this fraction of the largest are treated as zero in `K⁺`.
const PINV_RELATIVE_TOL: f64 = 1e-10;

/// Errors computing the derivatives.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DerivativeError {
    /// Frames have different numbers of coordinates.
    #[error("frame {frame} has {found} coordinates, frame 0 has {expected}")]
    Size {
        /// 0-based frame.
        frame: usize,
        /// Its length.
        found: usize,
        /// The first frame's length.
        expected: usize,
    },
    /// Filtering or differencing a coordinate failed (non-finite sample, too few frames, bad
    /// rate or cutoff).
    #[error("coordinate {coordinate}: {source}")]
    Filter {
        /// 0-based row of `Q`.
        coordinate: usize,
        /// The filter's error (names the sample).
        source: FilterError,
    },
    /// The Jacobian closure failed, or returned a matrix with the wrong number of columns.
    #[error("frame {frame}: {source}")]
    Jacobian {
        /// 0-based frame.
        frame: usize,
        /// What went wrong.
        source: MskError,
    },
}

/// How to differentiate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct DerivativeConfig {
    /// Cutoff of the zero-lag Butterworth on the coordinates (Hz); `None` differentiates the
    /// unfiltered coordinates.
    pub cutoff_hz: Option<f64>,
}

impl Default for DerivativeConfig {
    fn default() -> Self {
        Self {
            cutoff_hz: Some(DEFAULT_CUTOFF_HZ),
        }
    }
}

/// Velocities and accelerations, frame by frame, consistent with the constraints.
#[derive(Debug, Clone, PartialEq)]
pub struct Derivatives {
    /// `Q̇` per frame (m/s and 1/s).
    pub q_dot: Vec<DVector<f64>>,
    /// `Q̈` per frame (m/s² and 1/s²).
    pub q_ddot: Vec<DVector<f64>>,
}

/// `Q̇`, `Q̈` of the frames `q` sampled at `rate_hz` (module docs), with the constraint Jacobian
/// `jacobian(Q)` (rows: constraints, columns: the coordinates).
pub fn consistent_derivatives(
    q: &[DVector<f64>],
    rate_hz: f64,
    config: &DerivativeConfig,
    jacobian: impl Fn(&DVector<f64>) -> Result<DMatrix<f64>, MskError>,
) -> Result<Derivatives, DerivativeError> {
    let dim = q.first().map_or(0, |f| f.len());
    if let Some((frame, f)) = q.iter().enumerate().find(|(_, f)| f.len() != dim) {
        return Err(DerivativeError::Size {
            frame,
            found: f.len(),
            expected: dim,
        });
    }
    let mut q_dot = vec![DVector::zeros(dim); q.len()];
    let mut q_ddot = vec![DVector::zeros(dim); q.len()];
    for c in 0..dim {
        let filter = |source| DerivativeError::Filter {
            coordinate: c,
            source,
        };
        let series: Vec<f64> = q.iter().map(|f| f[c]).collect();
        let smooth = match config.cutoff_hz {
            Some(cutoff_hz) => low_pass(&series, cutoff_hz, rate_hz).map_err(filter)?,
            None => series,
        };
        let d1 = derivative(&smooth, rate_hz).map_err(filter)?;
        let d2 = second_derivative(&smooth, rate_hz).map_err(filter)?;
        for (i, (a, b)) in d1.into_iter().zip(d2).enumerate() {
            q_dot[i][c] = a;
            q_ddot[i][c] = b;
        }
    }
    for (frame, qf) in q.iter().enumerate() {
        let at = |source| DerivativeError::Jacobian { frame, source };
        let (v, a) = project(qf, &q_dot[frame], &q_ddot[frame], &jacobian).map_err(at)?;
        q_dot[frame] = v;
        q_ddot[frame] = a;
    }
    Ok(Derivatives { q_dot, q_ddot })
}

/// One frame's projection: `(P Q̇_raw, P Q̈_raw − K⁺ K̇ Q̇)` with `K` at `q` (module docs).
pub fn project(
    q: &DVector<f64>,
    q_dot_raw: &DVector<f64>,
    q_ddot_raw: &DVector<f64>,
    jacobian: impl Fn(&DVector<f64>) -> Result<DMatrix<f64>, MskError>,
) -> Result<(DVector<f64>, DVector<f64>), MskError> {
    let k = checked_jacobian(&jacobian, q)?;
    let k_pinv = pseudo_inverse(&k)?;
    let q_dot = q_dot_raw - &k_pinv * (&k * q_dot_raw);
    let kdot_qdot = kdot_qdot(q, &q_dot, &jacobian)?;
    let q_ddot = q_ddot_raw - &k_pinv * (&k * q_ddot_raw + kdot_qdot);
    Ok((q_dot, q_ddot))
}

/// `K̇ Q̇` by the central directional difference of the module docs.
pub fn kdot_qdot(
    q: &DVector<f64>,
    q_dot: &DVector<f64>,
    jacobian: impl Fn(&DVector<f64>) -> Result<DMatrix<f64>, MskError>,
) -> Result<DVector<f64>, MskError> {
    let speed = q_dot.amax();
    let k0 = checked_jacobian(&jacobian, q)?;
    if speed == 0.0 {
        return Ok(DVector::zeros(k0.nrows()));
    }
    let h = DIRECTIONAL_STEP / speed;
    let plus = checked_jacobian(&jacobian, &(q + q_dot * h))?;
    let minus = checked_jacobian(&jacobian, &(q - q_dot * h))?;
    Ok((plus - minus) * q_dot / (2.0 * h))
}

fn checked_jacobian(
    jacobian: &impl Fn(&DVector<f64>) -> Result<DMatrix<f64>, MskError>,
    q: &DVector<f64>,
) -> Result<DMatrix<f64>, MskError> {
    let k = jacobian(q)?;
    if k.ncols() != q.len() {
        return Err(MskError::LengthMismatch {
            what: "constraint Jacobian columns",
            found: k.ncols(),
            expected: q.len(),
        });
    }
    if !k.iter().all(|x| x.is_finite()) {
        return Err(MskError::DegenerateQ {
            reason: "constraint Jacobian is not finite",
        });
    }
    Ok(k)
}

/// Moore–Penrose pseudo-inverse by SVD, singular values below `1e-10 σ_max` dropped.
fn pseudo_inverse(k: &DMatrix<f64>) -> Result<DMatrix<f64>, MskError> {
    if k.nrows() == 0 {
        return Ok(DMatrix::zeros(k.ncols(), 0));
    }
    let svd = k.clone().svd(true, true);
    let tol = PINV_RELATIVE_TOL * svd.singular_values.amax();
    svd.pseudo_inverse(tol).map_err(|_| MskError::DegenerateQ {
        reason: "constraint Jacobian has no pseudo-inverse",
    })
}

#[cfg(test)]
mod tests {

    use std::f64::consts::PI;

    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    use super::*;
    use crate::msk::segment::{Q, SegmentParameters};
    use crate::msk::test_support::Rng;

    /// A segment rotating about the lab Z axis through its proximal end (a pendulum) with
    /// angle `a(t) = 0.6 sin(2π 0.8 t)`, plus a slow drift of the pivot: an analytic rigid motion.
    fn pendulum(params: &SegmentParameters, t: f64) -> Q {
        let a = 0.6 * (2.0 * PI * 0.8 * t).sin();
        let pivot = Vector3::new(0.1 * t, 1.0, 0.05 * t * t);
        let pose = Isometry3::from_parts(
            Translation3::from(pivot),
            UnitQuaternion::from_scaled_axis(Vector3::z() * a),
        );
        Q::from_frame(&pose, params)
    }

    fn rigid_jacobian(q: &DVector<f64>) -> Result<DMatrix<f64>, MskError> {
        let s = Q::of_model(q, 0)?;
        Ok(DMatrix::from_column_slice(6, 12, s.k_r().as_slice()))
    }

    #[test]
    fn projected_derivatives_satisfy_the_constraints() {
        let params = SegmentParameters::new(0.4, 1.5, 1.6, 1.45).unwrap();
        let rate_hz = 100.0;
        let frames: Vec<DVector<f64>> = (0..200)
            .map(|i| {
                let q = pendulum(&params, i as f64 / rate_hz);
                DVector::from_column_slice(q.0.as_slice())
            })
            .collect();
        let d = consistent_derivatives(
            &frames,
            rate_hz,
            &DerivativeConfig::default(),
            rigid_jacobian,
        )
        .unwrap();
        let mut worst_v: f64 = 0.0;
        let mut worst_a: f64 = 0.0;
        for (i, q) in frames.iter().enumerate() {
            let k = rigid_jacobian(q).unwrap();
            worst_v = worst_v.max((&k * &d.q_dot[i]).amax());
            let kd = kdot_qdot(q, &d.q_dot[i], rigid_jacobian).unwrap();
            worst_a = worst_a.max((&k * &d.q_ddot[i] + kd).amax());
        }
        // Projection residuals are rounding of a 12×12 SVD on O(1) values.
        assert!(worst_v < 1e-12, "K Q̇ = {worst_v}");
        assert!(worst_a < 1e-10, "K Q̈ + K̇ Q̇ = {worst_a}");
    }

    #[test]
    fn kdot_qdot_is_exact_for_the_quadratic_rigid_constraints() {
        // Φ_r = (u·u, u·v, u·w, v·v, v·w, w·w) − constants: the second derivative along Q̇ is
        // K̇ Q̇ = 2 (u̇·u̇, u̇·v̇, u̇·ẇ, v̇·v̇, v̇·ẇ, ẇ·ẇ), for any Q (not only rigid ones).
        let mut rng = Rng::new(7);
        for _ in 0..20 {
            let q = DVector::from_column_slice(rng.vector12(1.0).as_slice());
            let qd = DVector::from_column_slice(rng.vector12(2.0).as_slice());
            let s = Q::of_model(&qd, 0).unwrap();
            let (ud, vd, wd) = (s.u(), s.v_m(), s.w());
            let expected = DVector::from_vec(vec![
                2.0 * ud.dot(&ud),
                2.0 * ud.dot(&vd),
                2.0 * ud.dot(&wd),
                2.0 * vd.dot(&vd),
                2.0 * vd.dot(&wd),
                2.0 * wd.dot(&wd),
            ]);
            let got = kdot_qdot(&q, &qd, rigid_jacobian).unwrap();
            assert!((got - &expected).amax() < 1e-9 * expected.amax().max(1.0));
        }
    }

    #[test]
    fn projection_leaves_consistent_input_unchanged() {
        // Exact velocity and acceleration of the analytic pendulum (central differences with a
        // tiny step on the closed form): they satisfy the constraints, so the projection moves
        // them by rounding only.
        let params = SegmentParameters::new(0.4, 1.5, 1.6, 1.45).unwrap();
        let at = |t: f64| DVector::from_column_slice(pendulum(&params, t).0.as_slice());
        let (t, h) = (0.37, 1e-4);
        let q = at(t);
        let v = (at(t + h) - at(t - h)) / (2.0 * h);
        let a = (at(t + h) - &q * 2.0 + at(t - h)) / (h * h);
        let (pv, pa) = project(&q, &v, &a, rigid_jacobian).unwrap();
        // Difference errors: O(h²) ≈ 1e-8 on v; O(h²) plus rounding 1e-16/h² ≈ 1e-8 on a.
        assert!((&pv - &v).amax() < 1e-7 * v.amax(), "{}", (&pv - &v).amax());
        assert!((&pa - &a).amax() < 1e-5 * a.amax(), "{}", (&pa - &a).amax());
    }

    #[test]
    fn bad_input_names_the_frame_or_coordinate() {
        let mut frames = vec![DVector::zeros(12); 30];
        frames[4] = DVector::zeros(11);
        let e =
            consistent_derivatives(&frames, 100.0, &DerivativeConfig::default(), rigid_jacobian)
                .unwrap_err();
        assert!(e.to_string().contains("frame 4"), "{e}");
        let mut frames = vec![DVector::from_element(12, 1.0); 30];
        frames[9][3] = f64::NAN;
        let e =
            consistent_derivatives(&frames, 100.0, &DerivativeConfig::default(), rigid_jacobian)
                .unwrap_err();
        assert!(e.to_string().contains("coordinate 3"), "{e}");
    }

    /// `(lag, rms)`: the shift `k` of `y` against `x` (`y[i + k]` vs `x[i]`, `|k| ≤ 6`) with the
    /// smallest RMS difference, over the samples where both exist.
    fn best_lag(x: &[f64], y: &[f64]) -> (i64, f64) {
        (-6i64..=6)
            .map(|k| {
                let pairs: Vec<f64> = (0..x.len() as i64)
                    .filter_map(|i| {
                        let j = usize::try_from(i + k).ok()?;
                        Some(y.get(j)? - x[i as usize])
                    })
                    .collect();
                let rms = (pairs.iter().map(|d| d * d).sum::<f64>() / pairs.len() as f64).sqrt();
                (k, rms)
            })
            .fold(
                (0, f64::INFINITY),
                |best, c| if c.1 < best.1 { c } else { best },
            )
    }

    #[test]
    fn real_gait_markers_are_smoothed_without_lag() {
        let path = crate::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
        let trial = crate::io::c3d::read_c3d(&path).unwrap();
        let rate_hz = trial.rate_hz();
        for (label, axis) in [
            ("RShankSuperior", 0),
            ("RShankSuperior", 2),
            ("RHeel", 2),
            ("RToe", 2),
        ] {
            let m = trial.markers.index_of(label).unwrap();
            let x: Vec<f64> = trial
                .markers
                .trajectory(m)
                .iter()
                .map(|p| p.map_or(f64::NAN, |p| p[axis]))
                .collect();
            let y = low_pass(&x, 6.0, rate_hz).unwrap();
            let (lag, rms_m) = best_lag(&x, &y);
            // A single causal pass of the same section lags by its group delay, about 4 frames.
            let mut causal = x.clone();
            crate::filter::Butterworth2::zero_lag(6.0, rate_hz)
                .unwrap()
                .run(&mut causal);
            let (causal_lag, _) = best_lag(&x, &causal);
            let acc_raw = second_derivative(&x, rate_hz).unwrap();
            let acc = second_derivative(&y, rate_hz).unwrap();
            let rms = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
            eprintln!(
                "{label}[{axis}]: residual {:.3} mm at lag {lag}, causal lag {causal_lag}, \
                 acceleration RMS {:.2} -> {:.2} m/s²",
                rms_m * 1e3,
                rms(&acc_raw),
                rms(&acc)
            );
            assert_eq!(lag, 0, "{label}");
            assert!(causal_lag >= 3, "{label}: causal lag {causal_lag}");
            // Gait marker content is mostly below 6 Hz: the filter removes noise, sub-mm to a
            // few mm at heel strike and toe off, never a displacement of the trajectory.
            assert!(rms_m < 3e-3, "{label}: residual {rms_m} m");
            // Double differentiation amplifies noise; smoothing must lower the acceleration RMS.
            assert!(rms(&acc) < rms(&acc_raw), "{label}");
        }
    }
}
