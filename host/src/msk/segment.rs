//! One segment in natural coordinates: [`Q`], its [`SegmentParameters`], the matrix `B`, the
//! segment coordinate system (SCS), and the rigid-body constraints `Φ_r` with Jacobian `K_r`.
//!
//! # The matrix B
//! `B` holds the SCS components of the natural basis in its columns, `[u v w] = [X Y Z] B`:
//! ```text
//!     | 1   L cos γ   cos β                                |
//! B = | 0   L sin γ   (cos α − cos β cos γ) / sin γ        |
//!     | 0   0         sqrt(1 − cos²β − ((cos α − cos β cos γ) / sin γ)²) |
//! ```
//! with `L = |v|`, `α = ∠(v, w)`, `β = ∠(u, w)`, `γ = ∠(u, v)`. So a point with SCS coordinates
//! `r_s` (relative to `r_P`) has natural coordinates `n = B⁻¹ r_s`, and `[X Y Z] = [u v w] B⁻¹`.
//!
//! # Rigid-body constraints
//! `Φ_r = [u·u − 1, u·v − L cos γ, u·w − cos β, v·v − L², v·w − L cos α, w·w − 1] = 0`
//! (this row order everywhere). They are quadratic in `Q`, so `K_r = ∂Φ_r/∂Q` is linear in `Q`
//! and the second derivatives are constant ([`Q::rigid_hessian_sum`]).

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix4, Rotation3, SMatrix, SVector, Translation3,
    UnitQuaternion, Vector3, Vector6,
};

use super::{MskError, kron_e3};

/// A segment's natural coordinates `(u, r_P, r_D, w)` in the lab frame: `u`, `w` unit vectors,
/// `r_P`, `r_D` in metres (rows 0–2, 3–5, 6–8, 9–11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Q(pub SVector<f64, 12>);

impl Q {
    /// Stacks `u`, `r_P`, `r_D` and `w`.
    pub fn new(u: Vector3<f64>, r_p_m: Vector3<f64>, r_d_m: Vector3<f64>, w: Vector3<f64>) -> Self {
        let mut q = SVector::<f64, 12>::zeros();
        q.fixed_rows_mut::<3>(0).copy_from(&u);
        q.fixed_rows_mut::<3>(3).copy_from(&r_p_m);
        q.fixed_rows_mut::<3>(6).copy_from(&r_d_m);
        q.fixed_rows_mut::<3>(9).copy_from(&w);
        Self(q)
    }

    /// The first vector, `u` (roughly anterior; the SCS X axis).
    pub fn u(&self) -> Vector3<f64> {
        self.0.fixed_rows::<3>(0).into_owned()
    }

    /// The proximal endpoint `r_P` (m).
    pub fn r_p_m(&self) -> Vector3<f64> {
        self.0.fixed_rows::<3>(3).into_owned()
    }

    /// The distal endpoint `r_D` (m).
    pub fn r_d_m(&self) -> Vector3<f64> {
        self.0.fixed_rows::<3>(6).into_owned()
    }

    /// The last vector, `w` (roughly medio-lateral).
    pub fn w(&self) -> Vector3<f64> {
        self.0.fixed_rows::<3>(9).into_owned()
    }

    /// `v = r_P − r_D` (m), from the distal to the proximal endpoint.
    pub fn v_m(&self) -> Vector3<f64> {
        self.r_p_m() - self.r_d_m()
    }

    /// Whether all 12 coordinates are finite (missing markers give `NaN`).
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|x| x.is_finite())
    }

    /// Segment `index` of a model's concatenated coordinates (rows `12 index .. 12 index + 12`).
    pub fn of_model(q: &DVector<f64>, index: usize) -> Result<Self, MskError> {
        if !q.len().is_multiple_of(12) {
            return Err(MskError::LengthMismatch {
                what: "model coordinates",
                found: q.len(),
                expected: q.len().next_multiple_of(12),
            });
        }
        if index >= q.len() / 12 {
            return Err(MskError::NoSuchSegment {
                index,
                segments: q.len() / 12,
            });
        }
        Ok(Self(q.fixed_rows::<12>(12 * index).into_owned()))
    }

    /// The natural coordinates of a segment at pose `frame` (SCS to lab) with `params`:
    /// `[u v w] = R B`, `r_P` = the frame origin, `r_D = r_P − v`. The result satisfies the
    /// rigid-body constraints exactly (up to rounding).
    pub fn from_frame(frame: &Isometry3<f64>, params: &SegmentParameters) -> Self {
        let rotation = frame.rotation.to_rotation_matrix();
        let uvw = rotation.matrix() * params.b();
        let r_p = frame.translation.vector;
        let v = uvw.column(1).into_owned();
        Self::new(
            uvw.column(0).into_owned(),
            r_p,
            r_p - v,
            uvw.column(2).into_owned(),
        )
    }

    /// The SCS as a pose (SCS to lab): origin `r_P`, `X = u/|u|`, `Z = (u × v)/|u × v|`,
    /// `Y = Z × X`. `w` is not used. Fails when `u` is zero or parallel to `v`, or `Q` is not
    /// finite.
    pub fn frame(&self) -> Result<Isometry3<f64>, MskError> {
        if !self.is_finite() {
            return Err(MskError::DegenerateQ {
                reason: "coordinates are not finite",
            });
        }
        let (u, v) = (self.u(), self.v_m());
        let cross = u.cross(&v);
        // Relative test: |u × v| = |u||v| sin γ; below 1e-12 the plane of u and v is noise.
        if u.norm() == 0.0 || cross.norm() <= 1e-12 * u.norm() * v.norm() {
            return Err(MskError::DegenerateQ {
                reason: "u is zero or parallel to v",
            });
        }
        let x = u.normalize();
        let z = cross.normalize();
        let y = z.cross(&x);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Ok(Isometry3::from_parts(
            Translation3::from(self.r_p_m()),
            UnitQuaternion::from_rotation_matrix(&rotation),
        ))
    }

    /// The rigid-body constraints `Φ_r(Q)` for `params` (row order in the module docs).
    pub fn phi_r(&self, params: &SegmentParameters) -> Vector6<f64> {
        let (u, v, w) = (self.u(), self.v_m(), self.w());
        let l = params.length_m;
        Vector6::new(
            u.dot(&u) - 1.0,
            u.dot(&v) - l * params.gamma_rad.cos(),
            u.dot(&w) - params.beta_rad.cos(),
            v.dot(&v) - l * l,
            v.dot(&w) - l * params.alpha_rad.cos(),
            w.dot(&w) - 1.0,
        )
    }

    /// The Jacobian `K_r = ∂Φ_r/∂Q` (6×12). It does not depend on the parameters; the `r_D`
    /// block is the negative of the `r_P` block because `v = r_P − r_D`.
    pub fn k_r(&self) -> SMatrix<f64, 6, 12> {
        let (u, v, w) = (self.u(), self.v_m(), self.w());
        let zero = Vector3::zeros();
        // Per row: derivatives with respect to u, v and w; r_P gets +∂/∂v and r_D gets −∂/∂v.
        let rows: [[Vector3<f64>; 3]; 6] = [
            [2.0 * u, zero, zero],
            [v, u, zero],
            [w, zero, u],
            [zero, 2.0 * v, zero],
            [zero, w, v],
            [zero, zero, 2.0 * w],
        ];
        let mut k = SMatrix::<f64, 6, 12>::zeros();
        for (i, [du, dv, dw]) in rows.iter().enumerate() {
            k.fixed_view_mut::<1, 3>(i, 0).copy_from(&du.transpose());
            k.fixed_view_mut::<1, 3>(i, 3).copy_from(&dv.transpose());
            k.fixed_view_mut::<1, 3>(i, 6).copy_from(&(-dv).transpose());
            k.fixed_view_mut::<1, 3>(i, 9).copy_from(&dw.transpose());
        }
        k
    }

    /// `Σ_j λ_j ∂²Φ_r,j/∂Q²` (12×12, constant in `Q`): the derivative of `K_rᵀ λ` with respect to
    /// `Q`, the term a Newton step on the KKT system of a constrained least-squares problem needs.
    pub fn rigid_hessian_sum(lambda: &Vector6<f64>) -> SMatrix<f64, 12, 12> {
        let l = lambda;
        // Rows and columns: u, r_P, r_D, w; from u·u, u·v, u·w, v·v, v·w, w·w with v = r_P − r_D.
        #[rustfmt::skip]
        let h = Matrix4::new(
            2.0 * l[0],  l[1],        -l[1],       l[2],
            l[1],        2.0 * l[3],  -2.0 * l[3], l[4],
            -l[1],       -2.0 * l[3], 2.0 * l[3],  -l[4],
            l[2],        l[4],        -l[4],       2.0 * l[5],
        );
        kron_e3(&h)
    }
}

/// The concatenation of segment coordinates into a model's `Q ∈ R^{12 s}`.
pub fn stack(segments: &[Q]) -> DVector<f64> {
    DVector::from_iterator(
        12 * segments.len(),
        segments.iter().flat_map(|q| q.0.iter().copied()),
    )
}

/// The model's rigid-body constraints and their Jacobian: `Φ_r ∈ R^{6 s}` and the block-diagonal
/// `K_r` (6 s × 12 s), segment by segment in the order of `params`.
pub fn rigid_constraints(
    q: &DVector<f64>,
    params: &[SegmentParameters],
) -> Result<(DVector<f64>, DMatrix<f64>), MskError> {
    check_model_len(q.len(), params.len())?;
    let s = params.len();
    let mut phi = DVector::zeros(6 * s);
    let mut k = DMatrix::zeros(6 * s, 12 * s);
    for (i, p) in params.iter().enumerate() {
        let qi = Q(q.fixed_rows::<12>(12 * i).into_owned());
        phi.fixed_rows_mut::<6>(6 * i).copy_from(&qi.phi_r(p));
        k.fixed_view_mut::<6, 12>(6 * i, 12 * i)
            .copy_from(&qi.k_r());
    }
    Ok((phi, k))
}

/// The model's `Σ_j λ_j ∂²Φ_r,j/∂Q²` (block diagonal, 12 s × 12 s) for multipliers
/// `lambda ∈ R^{6 s}` ordered as the rows of [`rigid_constraints`].
pub fn rigid_hessian_sum(lambda: &DVector<f64>) -> Result<DMatrix<f64>, MskError> {
    if !lambda.len().is_multiple_of(6) {
        return Err(MskError::LengthMismatch {
            what: "rigid-body multipliers",
            found: lambda.len(),
            expected: lambda.len().next_multiple_of(6),
        });
    }
    let s = lambda.len() / 6;
    let mut h = DMatrix::zeros(12 * s, 12 * s);
    for i in 0..s {
        let li = lambda.fixed_rows::<6>(6 * i).into_owned();
        h.fixed_view_mut::<12, 12>(12 * i, 12 * i)
            .copy_from(&Q::rigid_hessian_sum(&li));
    }
    Ok(h)
}

/// `q_len == 12 · segments`, or a [`MskError::LengthMismatch`].
pub(crate) fn check_model_len(q_len: usize, segments: usize) -> Result<(), MskError> {
    if q_len == 12 * segments {
        Ok(())
    } else {
        Err(MskError::LengthMismatch {
            what: "model coordinates",
            found: q_len,
            expected: 12 * segments,
        })
    }
}

/// A segment's constant geometry: `L = |v|` and the angles `α = ∠(v, w)`, `β = ∠(u, w)`,
/// `γ = ∠(u, v)`. Always valid: positive length, angles in (0, π), and non-coplanar `u, v, w`,
/// so `B` is invertible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentParameters {
    length_m: f64,
    alpha_rad: f64,
    beta_rad: f64,
    gamma_rad: f64,
}

impl SegmentParameters {
    /// Checks and stores the parameters (e.g. set from imaging or a generic model).
    pub fn new(
        length_m: f64,
        alpha_rad: f64,
        beta_rad: f64,
        gamma_rad: f64,
    ) -> Result<Self, MskError> {
        if !(length_m.is_finite() && length_m > 0.0) {
            return Err(MskError::BadLength { length_m });
        }
        for (name, value_rad) in [
            ("alpha", alpha_rad),
            ("beta", beta_rad),
            ("gamma", gamma_rad),
        ] {
            if !(value_rad.is_finite() && value_rad > 0.0 && value_rad < std::f64::consts::PI) {
                return Err(MskError::BadAngle { name, value_rad });
            }
        }
        let params = Self {
            length_m,
            alpha_rad,
            beta_rad,
            gamma_rad,
        };
        if params.b33_squared() <= 0.0 {
            return Err(MskError::CoplanarAngles {
                alpha_rad,
                beta_rad,
                gamma_rad,
            });
        }
        Ok(params)
    }

    /// The parameters of one set of natural coordinates (which need not be rigid).
    pub fn from_q(q: &Q) -> Result<Self, MskError> {
        if !q.is_finite() {
            return Err(MskError::DegenerateQ {
                reason: "coordinates are not finite",
            });
        }
        let (u, v, w) = (q.u(), q.v_m(), q.w());
        if u.norm() == 0.0 || v.norm() == 0.0 || w.norm() == 0.0 {
            return Err(MskError::DegenerateQ {
                reason: "u, v or w is zero",
            });
        }
        Self::new(v.norm(), angle(&v, &w), angle(&u, &w), angle(&u, &v))
    }

    /// The mean parameters over frames (each parameter averaged separately, as the toolbox
    /// does for the marker-based initial `Q`). Frames with a non-finite coordinate (missing
    /// markers) are skipped; a finite but degenerate frame is an error naming the frame.
    pub fn mean(frames: &[Q]) -> Result<Self, MskError> {
        let mut sum = [0.0; 4];
        let mut count = 0usize;
        for (frame, q) in frames.iter().enumerate() {
            if !q.is_finite() {
                continue;
            }
            let p = Self::from_q(q).map_err(|e| MskError::AtFrame {
                frame,
                source: Box::new(e),
            })?;
            for (s, x) in sum
                .iter_mut()
                .zip([p.length_m, p.alpha_rad, p.beta_rad, p.gamma_rad])
            {
                *s += x;
            }
            count += 1;
        }
        if count == 0 {
            return Err(MskError::NoFiniteFrame {
                frames: frames.len(),
            });
        }
        let n = count as f64;
        Self::new(sum[0] / n, sum[1] / n, sum[2] / n, sum[3] / n)
    }

    /// `L = |v|` (m).
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// `α = ∠(v, w)` (rad).
    pub fn alpha_rad(&self) -> f64 {
        self.alpha_rad
    }

    /// `β = ∠(u, w)` (rad).
    pub fn beta_rad(&self) -> f64 {
        self.beta_rad
    }

    /// `γ = ∠(u, v)` (rad).
    pub fn gamma_rad(&self) -> f64 {
        self.gamma_rad
    }

    /// `B`: SCS components of `u`, `v`, `w` in its columns (module docs).
    pub fn b(&self) -> Matrix3<f64> {
        let (b12, b13, b22, b23, b33) = self.b_entries();
        Matrix3::new(1.0, b12, b13, 0.0, b22, b23, 0.0, 0.0, b33)
    }

    /// `B⁻¹` in closed form (`B` is upper triangular with a positive diagonal).
    pub fn b_inv(&self) -> Matrix3<f64> {
        let (b12, b13, b22, b23, b33) = self.b_entries();
        Matrix3::new(
            1.0,
            -b12 / b22,
            (b12 * b23 - b13 * b22) / (b22 * b33),
            0.0,
            1.0 / b22,
            -b23 / (b22 * b33),
            0.0,
            0.0,
            1.0 / b33,
        )
    }

    /// The non-trivial entries `(B12, B13, B22, B23, B33)`.
    fn b_entries(&self) -> (f64, f64, f64, f64, f64) {
        let l = self.length_m;
        let (ca, cb) = (self.alpha_rad.cos(), self.beta_rad.cos());
        let (sg, cg) = self.gamma_rad.sin_cos();
        let b23 = (ca - cb * cg) / sg;
        (l * cg, cb, l * sg, b23, self.b33_squared().sqrt())
    }

    /// `B33² = 1 − cos²β − B23²`: positive exactly when `u, v, w` are not coplanar.
    fn b33_squared(&self) -> f64 {
        let cb = self.beta_rad.cos();
        let b23 = (self.alpha_rad.cos() - cb * self.gamma_rad.cos()) / self.gamma_rad.sin();
        1.0 - cb * cb - b23 * b23
    }
}

/// The angle between two non-zero vectors, accurate near 0 and π (atan2 of sine and cosine).
fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::test_support::{Rng, assert_close, fd_jacobian};
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn b_is_diagonal_for_an_orthogonal_segment() {
        let p = SegmentParameters::new(0.4, FRAC_PI_2, FRAC_PI_2, FRAC_PI_2).unwrap();
        assert_close(
            &p.b(),
            &Matrix3::from_diagonal(&Vector3::new(1.0, 0.4, 1.0)),
            1e-15,
        );
    }

    #[test]
    fn b_inv_inverts_b() {
        let mut rng = Rng::new(1);
        for _ in 0..100 {
            let p = rng.params();
            assert_close(&(p.b() * p.b_inv()), &Matrix3::identity(), 1e-13);
            assert_close(&(p.b_inv() * p.b()), &Matrix3::identity(), 1e-13);
        }
    }

    #[test]
    fn rigid_constraints_hold_for_a_random_rigid_motion() {
        let mut rng = Rng::new(2);
        for _ in 0..200 {
            let p = rng.params();
            let q = Q::from_frame(&rng.pose(), &p);
            let phi = q.phi_r(&p);
            assert!(phi.amax() <= 1e-12, "Φ_r = {phi}");
        }
    }

    #[test]
    fn parameters_and_frame_round_trip_through_q() {
        let mut rng = Rng::new(3);
        for _ in 0..100 {
            let p = rng.params();
            let pose = rng.pose();
            let q = Q::from_frame(&pose, &p);
            let back = SegmentParameters::from_q(&q).unwrap();
            for (a, b) in [
                (back.length_m, p.length_m),
                (back.alpha_rad, p.alpha_rad),
                (back.beta_rad, p.beta_rad),
                (back.gamma_rad, p.gamma_rad),
            ] {
                assert!((a - b).abs() <= 1e-12, "{a} vs {b}");
            }
            let frame = q.frame().unwrap();
            assert_close(&frame.to_homogeneous(), &pose.to_homogeneous(), 1e-12);
        }
    }

    #[test]
    fn frame_axes_and_b_reproduce_u_v_w() {
        // Independent of from_frame: any Q with unit u and w and right-handed (u, v, w) is rigid
        // for its own parameters, and its frame and B must give back [u v w] = [X Y Z] B.
        let mut rng = Rng::new(4);
        for _ in 0..100 {
            let u = rng.unit_vector();
            let v = rng.unit_vector() * rng.uniform(0.2, 0.5);
            let w = rng.unit_vector();
            let r_p = rng.vector(1.0);
            let q = Q::new(u, r_p, r_p - v, w);
            if u.cross(&v).norm() < 0.1 || u.cross(&v).dot(&w) < 0.1 {
                continue;
            }
            let p = SegmentParameters::from_q(&q).unwrap();
            let r = q.frame().unwrap().rotation.to_rotation_matrix();
            let uvw = r.matrix() * p.b();
            assert_close(&uvw.column(0).into_owned(), &u, 1e-12);
            assert_close(&uvw.column(1).into_owned(), &v, 1e-12);
            // The frame does not use w: B rebuilds it from its angles and the sign of (u × v)·w.
            assert_close(&uvw.column(2).into_owned(), &w, 1e-12);
        }
    }

    #[test]
    fn mean_parameters_average_frames_and_skip_missing_ones() {
        let mut rng = Rng::new(5);
        let pose = rng.pose();
        let p1 = SegmentParameters::new(0.40, 1.50, 1.60, 1.55).unwrap();
        let p2 = SegmentParameters::new(0.42, 1.54, 1.58, 1.61).unwrap();
        let mut missing = Q::from_frame(&pose, &p1);
        missing.0[4] = f64::NAN;
        let frames = [
            Q::from_frame(&pose, &p1),
            missing,
            Q::from_frame(&rng.pose(), &p2),
        ];
        let mean = SegmentParameters::mean(&frames).unwrap();
        assert!((mean.length_m() - 0.41).abs() < 1e-12);
        assert!((mean.alpha_rad() - 1.52).abs() < 1e-12);
        assert!((mean.beta_rad() - 1.59).abs() < 1e-12);
        assert!((mean.gamma_rad() - 1.58).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_and_degenerate_q_are_errors() {
        assert!(matches!(
            SegmentParameters::new(0.0, 1.5, 1.5, 1.5),
            Err(MskError::BadLength { .. })
        ));
        assert!(matches!(
            SegmentParameters::new(0.4, f64::NAN, 1.5, 1.5),
            Err(MskError::BadAngle { name: "alpha", .. })
        ));
        // β + γ = α: w in the plane of u and v.
        assert!(matches!(
            SegmentParameters::new(0.4, 1.2, 0.5, 0.7),
            Err(MskError::CoplanarAngles { .. })
        ));
        let e = Vector3::x();
        let degenerate = Q::new(e, Vector3::zeros(), -0.4 * e, Vector3::z());
        assert!(matches!(
            degenerate.frame(),
            Err(MskError::DegenerateQ { .. })
        ));
        let mut frames = vec![Q::new(e, Vector3::y(), Vector3::zeros(), Vector3::z()); 3];
        frames[2] = degenerate;
        let err = SegmentParameters::mean(&frames).unwrap_err();
        assert!(err.to_string().starts_with("frame 2:"), "{err}");
        frames.iter_mut().for_each(|q| q.0[0] = f64::NAN);
        assert_eq!(
            SegmentParameters::mean(&frames),
            Err(MskError::NoFiniteFrame { frames: 3 })
        );
    }

    #[test]
    fn k_r_matches_central_differences() {
        let mut rng = Rng::new(6);
        for _ in 0..50 {
            let p = rng.params();
            // Any Q, not only rigid ones: the Jacobian is a formula in Q.
            let q = Q(rng.vector12(1.0));
            let fd = fd_jacobian(&q.0, |x| Q(*x).phi_r(&p));
            assert_close(&q.k_r(), &fd, 1e-7);
        }
    }

    #[test]
    fn rigid_hessian_sum_matches_central_differences_of_kr_t_lambda() {
        let mut rng = Rng::new(7);
        for _ in 0..50 {
            let q = Q(rng.vector12(1.0));
            let lambda = Vector6::from_fn(|_, _| rng.uniform(-2.0, 2.0));
            let fd = fd_jacobian(&q.0, |x| Q(*x).k_r().transpose() * lambda);
            assert_close(&Q::rigid_hessian_sum(&lambda), &fd, 1e-7);
        }
    }

    #[test]
    fn model_constraints_stack_segments_and_their_jacobian_matches_differences() {
        let mut rng = Rng::new(8);
        let params: Vec<_> = (0..3).map(|_| rng.params()).collect();
        let segments: Vec<_> = params
            .iter()
            .map(|p| Q::from_frame(&rng.pose(), p))
            .collect();
        let mut q = stack(&segments);
        let (phi, _) = rigid_constraints(&q, &params).unwrap();
        assert!(phi.amax() <= 1e-12);
        // Off the constraint manifold, so that every row of the Jacobian matters.
        q += DVector::from_fn(36, |_, _| rng.uniform(-0.1, 0.1));
        let (phi, k) = rigid_constraints(&q, &params).unwrap();
        for (i, p) in params.iter().enumerate() {
            let qi = Q::of_model(&q, i).unwrap();
            let expected = DVector::from_column_slice(qi.phi_r(p).as_slice());
            assert_close(&phi.rows(6 * i, 6).into_owned(), &expected, 0.0);
        }
        let h = 1e-6;
        let mut fd = DMatrix::zeros(18, 36);
        for j in 0..36 {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[j] += h;
            minus[j] -= h;
            let d = (rigid_constraints(&plus, &params).unwrap().0
                - rigid_constraints(&minus, &params).unwrap().0)
                / (2.0 * h);
            fd.set_column(j, &d);
        }
        assert_close(&k, &fd, 1e-7);
        let lambda = DVector::from_fn(18, |_, _| rng.uniform(-1.0, 1.0));
        let hs = rigid_hessian_sum(&lambda).unwrap();
        assert_close(
            &hs.view((12, 12), (12, 12)).into_owned(),
            &DMatrix::from_column_slice(
                12,
                12,
                Q::rigid_hessian_sum(&lambda.fixed_rows::<6>(6).into_owned()).as_slice(),
            ),
            0.0,
        );
        assert_close(
            &hs.view((0, 12), (12, 12)).into_owned(),
            &DMatrix::zeros(12, 12),
            0.0,
        );
        assert!(matches!(
            rigid_constraints(&q.rows(0, 30).into_owned(), &params),
            Err(MskError::LengthMismatch {
                found: 30,
                expected: 36,
                ..
            })
        ));
        assert!(rigid_hessian_sum(&DVector::zeros(7)).is_err());
        assert_eq!(
            Q::of_model(&q, 3),
            Err(MskError::NoSuchSegment {
                index: 3,
                segments: 3
            })
        );
    }
}
