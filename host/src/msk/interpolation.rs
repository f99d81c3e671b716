//! Points and directions attached to a segment: their natural coordinates `n` and the
//! interpolation matrices that map `Q` to their global position or direction.
//!
//! - A **point** (marker, joint centre, muscle attachment, centre of mass, contact point) at
//!   `r = r_P + n1 u + n2 v + n3 w = N(n) Q`, with `N(n) = [n1 E₃, (1 + n2) E₃, −n2 E₃, n3 E₃]`.
//! - A **direction** (joint axis, plane normal) `d = n1 u + n2 v + n3 w = N_dir(n) Q`, with
//!   `N_dir(n) = [n1 E₃, n2 E₃, −n2 E₃, n3 E₃]`.
//!
//! `n` comes either from a global position (oblique projection on `u, v, w` by mixed products,
//! [`natural_point`]) or from SCS coordinates (`n = B⁻¹ r_s`, [`natural_point_from_scs`]). Both
//! matrices are linear in `n` and constant in `Q`, so `N(n)` is also the Jacobian `∂r/∂Q`.

use nalgebra::{SMatrix, Vector3};

use super::segment::{Q, SegmentParameters};
use super::{MskError, row_kron_e3};

/// `N(n)` (3×12): `N(n) Q = r_P + n1 u + n2 v + n3 w`.
pub fn point_matrix(n: &Vector3<f64>) -> SMatrix<f64, 3, 12> {
    row_kron_e3([n[0], 1.0 + n[1], -n[1], n[2]])
}

/// `N_dir(n)` (3×12): `N_dir(n) Q = n1 u + n2 v + n3 w`.
pub fn direction_matrix(n: &Vector3<f64>) -> SMatrix<f64, 3, 12> {
    row_kron_e3([n[0], n[1], -n[1], n[2]])
}

/// The global position (m) of the point with natural coordinates `n`, `r_P + n1 u + n2 v + n3 w`.
pub fn point_m(q: &Q, n: &Vector3<f64>) -> Vector3<f64> {
    q.r_p_m() + n[0] * q.u() + n[1] * q.v_m() + n[2] * q.w()
}

/// The natural coordinates of the global point `r_m`: the oblique components of `r_m − r_P` on
/// `(u, v, w)`, by mixed products (`n1 = (v × w)·x / ((u × v)·w)` and cyclically).
pub fn natural_point(q: &Q, r_m: &Vector3<f64>) -> Result<Vector3<f64>, MskError> {
    natural_direction(q, &(r_m - q.r_p_m()))
}

/// The natural components of the global direction `d` on `(u, v, w)` (mixed products), so
/// that `N_dir(n) Q = d`. Fails when `Q` is not finite or `u, v, w` are coplanar.
pub fn natural_direction(q: &Q, d: &Vector3<f64>) -> Result<Vector3<f64>, MskError> {
    if !q.is_finite() || !d.iter().all(|x| x.is_finite()) {
        return Err(MskError::DegenerateQ {
            reason: "coordinates are not finite",
        });
    }
    let (u, v, w) = (q.u(), q.v_m(), q.w());
    let volume = u.cross(&v).dot(&w);
    // Relative test: the triple product is |u||v||w| times the sine-like volume factor.
    if volume.abs() <= 1e-12 * u.norm() * v.norm() * w.norm() {
        return Err(MskError::DegenerateQ {
            reason: "u, v and w are coplanar",
        });
    }
    Ok(Vector3::new(v.cross(&w).dot(d), w.cross(&u).dot(d), u.cross(&v).dot(d)) / volume)
}

/// The mean natural coordinates of a point tracked over frames (e.g. a marker): the mean of
/// [`natural_point`] over the frames where both `Q` and the point are finite. `frames` and
/// `points_m` are frame by frame; a finite but degenerate frame is an error naming the frame.
pub fn mean_natural_point(
    frames: &[Q],
    points_m: &[Vector3<f64>],
) -> Result<Vector3<f64>, MskError> {
    if frames.len() != points_m.len() {
        return Err(MskError::LengthMismatch {
            what: "point positions",
            found: points_m.len(),
            expected: frames.len(),
        });
    }
    let mut sum = Vector3::zeros();
    let mut count = 0usize;
    for (frame, (q, r)) in frames.iter().zip(points_m).enumerate() {
        if !q.is_finite() || !r.iter().all(|x| x.is_finite()) {
            continue;
        }
        sum += natural_point(q, r).map_err(|e| MskError::AtFrame {
            frame,
            source: Box::new(e),
        })?;
        count += 1;
    }
    if count == 0 {
        return Err(MskError::NoFiniteFrame {
            frames: frames.len(),
        });
    }
    Ok(sum / count as f64)
}

/// The natural coordinates of the point at SCS coordinates `r_scs_m` (relative to `r_P`, along
/// the SCS axes): `n = B⁻¹ r_s`.
pub fn natural_point_from_scs(params: &SegmentParameters, r_scs_m: &Vector3<f64>) -> Vector3<f64> {
    params.b_inv() * r_scs_m
}

/// The same for coordinates relative to the distal endpoint `r_D` (SCS axes, origin moved to
/// `r_D`): `n = (0, −1, 0) + B⁻¹ r_s`, since `r_D = r_P − v`.
pub fn natural_point_from_scs_distal(
    params: &SegmentParameters,
    r_scs_m: &Vector3<f64>,
) -> Vector3<f64> {
    natural_point_from_scs(params, r_scs_m) - Vector3::y()
}

/// The natural components of the direction with SCS components `d_scs`: `n = B⁻¹ d_s`.
pub fn natural_direction_from_scs(
    params: &SegmentParameters,
    d_scs: &Vector3<f64>,
) -> Vector3<f64> {
    params.b_inv() * d_scs
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::test_support::{Rng, assert_close};

    #[test]
    fn n_times_q_is_the_interpolated_point_and_direction() {
        let mut rng = Rng::new(11);
        for _ in 0..100 {
            // Any Q: the interpolation is linear algebra, not rigidity.
            let q = Q(rng.vector12(1.0));
            let n = rng.vector(1.0);
            let (u, v, w) = (q.u(), q.v_m(), q.w());
            let point = q.r_p_m() + n[0] * u + n[1] * v + n[2] * w;
            assert_close(&(point_matrix(&n) * q.0), &point, 1e-14);
            assert_close(&point_m(&q, &n), &point, 1e-14);
            let direction = n[0] * u + n[1] * v + n[2] * w;
            assert_close(&(direction_matrix(&n) * q.0), &direction, 1e-14);
        }
    }

    #[test]
    fn point_matrix_is_the_jacobian_of_the_point() {
        let mut rng = Rng::new(12);
        let n = rng.vector(1.0);
        let q = Q(rng.vector12(1.0));
        let fd = crate::msk::test_support::fd_jacobian(&q.0, |x| point_m(&Q(*x), &n));
        assert_close(&point_matrix(&n), &fd, 1e-7);
    }

    #[test]
    fn global_point_round_trips_through_natural_coordinates() {
        let mut rng = Rng::new(13);
        for _ in 0..100 {
            let q = Q::from_frame(&rng.pose(), &rng.params());
            let r = rng.vector(1.0);
            let n = natural_point(&q, &r).unwrap();
            assert_close(&point_m(&q, &n), &r, 1e-12);
            let d = rng.vector(1.0);
            let nd = natural_direction(&q, &d).unwrap();
            assert_close(&(direction_matrix(&nd) * q.0), &d, 1e-12);
        }
    }

    #[test]
    fn scs_coordinates_map_to_the_same_global_point() {
        let mut rng = Rng::new(14);
        for _ in 0..100 {
            let params = rng.params();
            let pose = rng.pose();
            let q = Q::from_frame(&pose, &params);
            let r_s = rng.vector(0.3);
            // From the proximal origin: the frame maps r_s to the lab.
            let n = natural_point_from_scs(&params, &r_s);
            assert_close(
                &point_m(&q, &n),
                &(pose * nalgebra::Point3::from(r_s)).coords,
                1e-12,
            );
            // Same agreement with the mixed-product route.
            assert_close(&natural_point(&q, &point_m(&q, &n)).unwrap(), &n, 1e-10);
            // From the distal endpoint: same axes, origin r_D.
            let n_d = natural_point_from_scs_distal(&params, &r_s);
            let expected = q.r_d_m() + pose.rotation * r_s;
            assert_close(&point_m(&q, &n_d), &expected, 1e-12);
            // Directions: rotation only.
            let nd = natural_direction_from_scs(&params, &r_s);
            assert_close(
                &(direction_matrix(&nd) * q.0),
                &(pose.rotation * r_s),
                1e-12,
            );
        }
    }

    #[test]
    fn mean_natural_point_of_a_rigidly_carried_marker_is_its_constant_n() {
        let mut rng = Rng::new(15);
        let params = rng.params();
        let n = Vector3::new(0.03, -0.4, 0.05);
        let mut frames = Vec::new();
        let mut points = Vec::new();
        for _ in 0..20 {
            let q = Q::from_frame(&rng.pose(), &params);
            // Marker noise uniform in ±1 mm per axis.
            points.push(point_m(&q, &n) + rng.vector(1e-3));
            frames.push(q);
        }
        points[3] = Vector3::repeat(f64::NAN);
        let mean = mean_natural_point(&frames, &points).unwrap();
        // On a rigid segment the error of the mean n, in metres, is the mean of 19 noise vectors
        // (each rotated into the SCS): about 0.13 mm per axis (σ = 0.58 mm / √19), far below 1 mm.
        let error_m = (point_m(&frames[0], &mean) - point_m(&frames[0], &n)).norm();
        assert!(error_m < 1e-3, "{error_m}");
        assert!(matches!(
            mean_natural_point(&frames, &points[..5]),
            Err(MskError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn coplanar_or_non_finite_segments_are_errors() {
        let e = Vector3::x();
        let flat = Q::new(e, Vector3::y(), Vector3::zeros(), Vector3::y());
        assert!(matches!(
            natural_point(&flat, &Vector3::zeros()),
            Err(MskError::DegenerateQ { .. })
        ));
        let mut nan = Q::new(e, Vector3::y(), Vector3::zeros(), Vector3::z());
        nan.0[0] = f64::NAN;
        assert!(natural_direction(&nan, &e).is_err());
        let frames = [
            Q::new(e, Vector3::y(), Vector3::zeros(), Vector3::z()),
            flat,
        ];
        let err = mean_natural_point(&frames, &[Vector3::zeros(); 2]).unwrap_err();
        assert!(err.to_string().starts_with("frame 1:"), "{err}");
    }

    /// The right foot of the Grand Challenge JW gait trial as a marker-based segment, frame by
    /// frame: `r_P` = heel, `r_D` = toe, `w` = medial-to-lateral toe markers, `u = v × w` (so
    /// β = γ = π/2), and the trajectory of the mid-foot superior marker.
    fn jw_right_foot() -> Option<(Vec<Q>, Vec<Vector3<f64>>)> {
        let path = crate::io::data::require(module_path!(), "gc4-jw/jw_ngait_og3.c3d")?;
        let trial = crate::io::c3d::read_c3d(&path).unwrap();
        let markers = &trial.markers;
        let at = |label: &str, f: usize| {
            let p = markers.get(f, markers.index_of(label).unwrap());
            p.map_or(Vector3::repeat(f64::NAN), Vector3::from)
        };
        let frames = (0..trial.frame_count())
            .map(|f| {
                let (heel, toe) = (at("RHeel", f), at("RToe", f));
                let w = (at("RToeLateral", f) - at("RToeMedial", f)).normalize();
                let u = (heel - toe).cross(&w).normalize();
                Q::new(u, heel, toe, w)
            })
            .collect();
        let points = (0..trial.frame_count())
            .map(|f| at("RMidfootSuperior", f))
            .collect();
        Some((frames, points))
    }

    #[test]
    fn real_foot_markers_round_trip_and_keep_their_natural_coordinates() {
        let Some((frames, points)) = jw_right_foot() else {
            return;
        };
        // Exact identity on every real frame: global → n → global.
        for (f, (q, r)) in frames.iter().zip(&points).enumerate() {
            let n = natural_point(q, r).unwrap();
            assert_close(&point_m(q, &n), r, 1e-12);
            assert!(q.is_finite(), "frame {f}");
        }
        let params = SegmentParameters::mean(&frames).unwrap();
        let n = mean_natural_point(&frames, &points).unwrap();
        // Rigid version of each frame (its SCS with the mean parameters) and the marker carried
        // by it: the reconstruction error is the foot's own deformation plus skin motion.
        let mut worst_phi = 0.0f64;
        let mut sq = 0.0;
        let mut worst_m = 0.0f64;
        for (q, r) in frames.iter().zip(&points) {
            let rigid = Q::from_frame(&q.frame().unwrap(), &params);
            worst_phi = worst_phi.max(rigid.phi_r(&params).amax());
            let e = (point_m(&rigid, &n) - r).norm();
            sq += e * e;
            worst_m = worst_m.max(e);
        }
        let rms_m = (sq / frames.len() as f64).sqrt();
        eprintln!(
            "JW right foot: L = {:.4} m, alpha = {:.4} rad, n = {n:?}, midfoot marker \
             reconstruction RMS {:.2} mm, max {:.2} mm, rigid |Φ_r| ≤ {worst_phi:e}",
            params.length_m(),
            params.alpha_rad(),
            rms_m * 1e3,
            worst_m * 1e3
        );
        assert!(worst_phi <= 1e-12);
        // By construction u ⟂ v and u ⟂ w.
        assert!((params.beta_rad() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((params.gamma_rad() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Skin markers on a foot in gait move a few millimetres relative to each other (here
        // heel–toe distance and the toe-marker axis both vary): 1 cm bounds a sound model.
        assert!(rms_m < 0.01, "{rms_m}");
    }
}
