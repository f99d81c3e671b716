//! Segment inertial parameters into natural coordinates: the generalised mass matrix `G` and the
//! generalised weight `P` (Dumas & Chèze 2007).
//!
//! # Derivation
//! A body point with natural coordinates `n` is at `r = N(n) Q`, so the kinetic energy is
//! `T = ½ ∫ |N(n) Q̇|² dm = ½ Q̇ᵀ G Q̇` with `G = ∫ N(n)ᵀ N(n) dm`. `N(n) = aᵀ ⊗ E₃` with
//! `a = (n1, 1 + n2, −n2, n3) = A (1, n)`, hence `G = (A S Aᵀ) ⊗ E₃` where
//! `S = ∫ (1, n)(1, n)ᵀ dm = [[m, m n_Cᵀ], [m n_C, J]]` needs only the mass `m`, the natural
//! coordinates of the centre of mass `n_C = B⁻¹ r_C` and the natural pseudo-inertia
//! `J = ∫ n nᵀ dm = B⁻¹ J_P B⁻ᵀ`. The SCS pseudo-inertia about `r_P` is
//! `J_P = ∫ r_s r_sᵀ dm = tr(I_C)/2 E₃ − I_C + m r_C r_Cᵀ`, because the inertia tensor at the
//! centre of mass is `I_C = ∫ (|ρ|² E₃ − ρ ρᵀ) dm` with `ρ = r_s − r_C`.
//!
//! (`J_P` is not the inertia tensor at `r_P`, `I_C + m (|r_C|² E₃ − r_C r_Cᵀ)`: using that
//! one in `G` gives the wrong kinetic energy; the tests check `T` against `½ m |v_C|² + ½ ωᵀ I ω`.)
//!
//! The weight `m g` applied at the centre of mass does virtual work `m gᵀ N(n_C) δQ`, so its
//! generalised force is `P = N(n_C)ᵀ m g`.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, SMatrix, SVector, SymmetricEigen, Vector3};

use super::interpolation::point_matrix;
use super::segment::SegmentParameters;
use super::{MskError, kron_e3};

/// A segment's mass, centre of mass and inertia tensor, in its SCS (origin `r_P`, axes X, Y, Z
/// of [`super::segment`]). Always physical: positive mass, finite values, symmetric inertia that
/// satisfies the triangle inequality (so the mass distribution `∫ ρ ρᵀ dm` is positive
/// semi-definite; a point mass has zero inertia).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialParameters {
    mass_kg: f64,
    com_scs_m: Vector3<f64>,
    inertia_com_kg_m2: Matrix3<f64>,
}

impl InertialParameters {
    /// Checks and stores `m`, `r_C` (SCS, from `r_P`) and `I_C` (about the centre of mass, SCS
    /// axes). The inertia must be symmetric to 1e-9 of its largest entry; it is symmetrised.
    pub fn new(
        mass_kg: f64,
        com_scs_m: Vector3<f64>,
        inertia_com_kg_m2: Matrix3<f64>,
    ) -> Result<Self, MskError> {
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(MskError::BadInertia {
                reason: "mass is not a positive finite number",
            });
        }
        if !com_scs_m
            .iter()
            .chain(inertia_com_kg_m2.iter())
            .all(|x| x.is_finite())
        {
            return Err(MskError::BadInertia {
                reason: "centre of mass or inertia tensor is not finite",
            });
        }
        let scale = inertia_com_kg_m2.amax();
        if (inertia_com_kg_m2 - inertia_com_kg_m2.transpose()).amax() > 1e-9 * scale {
            return Err(MskError::BadInertia {
                reason: "inertia tensor is not symmetric",
            });
        }
        let inertia = (inertia_com_kg_m2 + inertia_com_kg_m2.transpose()) / 2.0;
        // ∫ ρ ρᵀ dm = tr(I)/2 E − I: its eigenvalues are (I2 + I3 − I1)/2 etc. in the principal
        // axes, non-negative exactly when the principal moments satisfy the triangle inequality.
        let spread = Matrix3::identity() * (inertia.trace() / 2.0) - inertia;
        let min = SymmetricEigen::new(spread).eigenvalues.min();
        if min < -1e-9 * scale {
            return Err(MskError::BadInertia {
                reason: "inertia tensor is not positive or violates the triangle inequality",
            });
        }
        Ok(Self {
            mass_kg,
            com_scs_m,
            inertia_com_kg_m2: inertia,
        })
    }

    /// Mass `m` (kg).
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// Centre of mass `r_C` in the SCS, from `r_P` (m).
    pub fn com_scs_m(&self) -> Vector3<f64> {
        self.com_scs_m
    }

    /// Inertia tensor `I_C` at the centre of mass, SCS axes (kg·m²).
    pub fn inertia_com_kg_m2(&self) -> Matrix3<f64> {
        self.inertia_com_kg_m2
    }

    /// The SCS pseudo-inertia about `r_P`, `J_P = ∫ r_s r_sᵀ dm = tr(I_C)/2 E₃ − I_C + m r_C r_Cᵀ`
    /// (kg·m²).
    pub fn pseudo_inertia_scs_kg_m2(&self) -> Matrix3<f64> {
        let i = self.inertia_com_kg_m2;
        let c = self.com_scs_m;
        Matrix3::identity() * (i.trace() / 2.0) - i + self.mass_kg * c * c.transpose()
    }

    /// The natural pseudo-inertia `J = ∫ n nᵀ dm = B⁻¹ J_P B⁻ᵀ`.
    pub fn pseudo_inertia_natural(&self, params: &SegmentParameters) -> Matrix3<f64> {
        let b_inv = params.b_inv();
        b_inv * self.pseudo_inertia_scs_kg_m2() * b_inv.transpose()
    }

    /// The natural coordinates of the centre of mass, `n_C = B⁻¹ r_C`.
    pub fn com_natural(&self, params: &SegmentParameters) -> Vector3<f64> {
        params.b_inv() * self.com_scs_m
    }

    /// The generalised mass matrix `G` (12×12, symmetric, constant): `T = ½ Q̇ᵀ G Q̇`.
    pub fn mass_matrix(&self, params: &SegmentParameters) -> SMatrix<f64, 12, 12> {
        mass_matrix_from(
            self.mass_kg,
            &self.com_natural(params),
            &self.pseudo_inertia_natural(params),
        )
    }

    /// The generalised weight `P = N(n_C)ᵀ m g` for gravity `gravity_m_s2` in the lab frame
    /// (e.g. `(0, −9.81, 0)` with Y up, `(0, 0, −9.81)` with Z up).
    pub fn weight_vector(
        &self,
        params: &SegmentParameters,
        gravity_m_s2: &Vector3<f64>,
    ) -> SVector<f64, 12> {
        point_matrix(&self.com_natural(params)).transpose() * (self.mass_kg * gravity_m_s2)
    }
}

/// The model's generalised mass matrix: block diagonal (12 s × 12 s), segment by segment.
pub fn mass_matrix(
    inertia: &[InertialParameters],
    params: &[SegmentParameters],
) -> Result<DMatrix<f64>, MskError> {
    check_same_len(inertia, params)?;
    let s = params.len();
    let mut g = DMatrix::zeros(12 * s, 12 * s);
    for (i, (ip, p)) in inertia.iter().zip(params).enumerate() {
        g.fixed_view_mut::<12, 12>(12 * i, 12 * i)
            .copy_from(&ip.mass_matrix(p));
    }
    Ok(g)
}

/// The model's generalised weight vector (12 s), segment by segment.
pub fn weight_vector(
    inertia: &[InertialParameters],
    params: &[SegmentParameters],
    gravity_m_s2: &Vector3<f64>,
) -> Result<DVector<f64>, MskError> {
    check_same_len(inertia, params)?;
    let mut p = DVector::zeros(12 * params.len());
    for (i, (ip, sp)) in inertia.iter().zip(params).enumerate() {
        p.fixed_rows_mut::<12>(12 * i)
            .copy_from(&ip.weight_vector(sp, gravity_m_s2));
    }
    Ok(p)
}

/// `G = (A S Aᵀ) ⊗ E₃` from `m`, `n_C` and the natural pseudo-inertia `J` (module docs).
fn mass_matrix_from(m: f64, n_c: &Vector3<f64>, j: &Matrix3<f64>) -> SMatrix<f64, 12, 12> {
    let mut s = Matrix4::zeros();
    s[(0, 0)] = m;
    for k in 0..3 {
        s[(0, k + 1)] = m * n_c[k];
        s[(k + 1, 0)] = m * n_c[k];
    }
    s.fixed_view_mut::<3, 3>(1, 1).copy_from(j);
    // a = (n1, 1 + n2, −n2, n3) = A (1, n1, n2, n3).
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0, 1.0, 0.0,  0.0,
        1.0, 0.0, 1.0,  0.0,
        0.0, 0.0, -1.0, 0.0,
        0.0, 0.0, 0.0,  1.0,
    );
    let m4 = a * s * a.transpose();
    // Exactly symmetric (rounding in the product is not), as solvers may assume.
    kron_e3(&((m4 + m4.transpose()) / 2.0))
}

fn check_same_len(
    inertia: &[InertialParameters],
    params: &[SegmentParameters],
) -> Result<(), MskError> {
    if inertia.len() == params.len() {
        Ok(())
    } else {
        Err(MskError::LengthMismatch {
            what: "inertial parameters",
            found: inertia.len(),
            expected: params.len(),
        })
    }
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::segment::Q;
    use crate::msk::test_support::{Rng, assert_close};

    /// A random cloud of point masses in the SCS: its exact mass, centre of mass and inertia.
    fn cloud(rng: &mut Rng) -> (Vec<(f64, Vector3<f64>)>, InertialParameters) {
        let points: Vec<_> = (0..12)
            .map(|_| (rng.uniform(0.1, 1.0), rng.vector(0.3)))
            .collect();
        let m: f64 = points.iter().map(|(mk, _)| mk).sum();
        let c = points.iter().map(|(mk, r)| *mk * r).sum::<Vector3<f64>>() / m;
        let i = points
            .iter()
            .map(|(mk, r)| {
                let d = r - c;
                *mk * (Matrix3::identity() * d.norm_squared() - d * d.transpose())
            })
            .sum::<Matrix3<f64>>();
        (points, InertialParameters::new(m, c, i).unwrap())
    }

    #[test]
    fn mass_matrix_equals_the_sum_over_point_masses() {
        // Brute-force oracle: G = Σ m_k N(n_k)ᵀ N(n_k) with n_k = B⁻¹ r_k.
        let mut rng = Rng::new(21);
        for _ in 0..20 {
            let params = rng.params();
            let (points, ip) = cloud(&mut rng);
            let mut oracle = SMatrix::<f64, 12, 12>::zeros();
            let mut j_p = Matrix3::zeros();
            for (mk, r) in &points {
                let n = params.b_inv() * r;
                oracle += *mk * point_matrix(&n).transpose() * point_matrix(&n);
                j_p += *mk * r * r.transpose();
            }
            assert_close(&ip.pseudo_inertia_scs_kg_m2(), &j_p, 1e-13);
            let g = ip.mass_matrix(&params);
            assert_close(&g, &oracle, 1e-12);
            assert_close(&g, &g.transpose(), 0.0);
        }
    }

    #[test]
    fn kinetic_energy_matches_the_rigid_body_formula() {
        let mut rng = Rng::new(22);
        for _ in 0..100 {
            let params = rng.params();
            let (_, ip) = cloud(&mut rng);
            let motion = rigid_motion(&mut rng, &params);
            let expected = rigid_body_energy(&ip, &motion);
            let q_dot = motion.q_dot;
            let t = 0.5 * q_dot.0.dot(&(ip.mass_matrix(&params) * q_dot.0));
            assert!(
                (t - expected).abs() <= 1e-12 * expected,
                "{t} vs {expected}"
            );
        }
    }

    /// An instant of a random rigid motion of a segment.
    struct Motion {
        /// Exact `Q̇`: ė = ω × e for u and w, ṙ_P = v_P, ṙ_D = v_P + ω × (r_D − r_P).
        q_dot: Q,
        /// Angular velocity ω (lab frame, rad/s).
        omega: Vector3<f64>,
        /// Velocity of r_P (m/s).
        v_p: Vector3<f64>,
        /// SCS-to-lab rotation.
        rotation: Matrix3<f64>,
    }

    fn rigid_motion(rng: &mut Rng, params: &SegmentParameters) -> Motion {
        let pose = rng.pose();
        let q = Q::from_frame(&pose, params);
        let omega = rng.vector(5.0);
        let v_p = rng.vector(2.0);
        let q_dot = Q::new(
            omega.cross(&q.u()),
            v_p,
            v_p + omega.cross(&(q.r_d_m() - q.r_p_m())),
            omega.cross(&q.w()),
        );
        Motion {
            q_dot,
            omega,
            v_p,
            rotation: *pose.rotation.to_rotation_matrix().matrix(),
        }
    }

    /// `½ m |v_C|² + ½ ωᵀ I_C ω` in the lab frame.
    fn rigid_body_energy(ip: &InertialParameters, motion: &Motion) -> f64 {
        let Motion {
            omega,
            v_p,
            rotation,
            ..
        } = motion;
        let v_c = v_p + omega.cross(&(rotation * ip.com_scs_m()));
        let i_lab = rotation * ip.inertia_com_kg_m2() * rotation.transpose();
        0.5 * ip.mass_kg() * v_c.norm_squared() + 0.5 * omega.dot(&(i_lab * omega))
    }

    #[test]
    fn the_inertia_tensor_at_r_p_in_place_of_the_pseudo_inertia_fails_the_energy_identity() {
        // Negative control: J = B⁻¹ I_P B⁻ᵀ with I_P = I_C + m (|r_C|² E − r_C r_Cᵀ), the tensor
        // at r_P, gives a visibly wrong energy, so the identity above discriminates.
        let mut rng = Rng::new(23);
        for _ in 0..20 {
            let params = rng.params();
            let (_, ip) = cloud(&mut rng);
            let c = ip.com_scs_m();
            let m = ip.mass_kg();
            let i_p = ip.inertia_com_kg_m2()
                + m * (Matrix3::identity() * c.norm_squared() - c * c.transpose());
            let b_inv = params.b_inv();
            let wrong = mass_matrix_from(
                m,
                &ip.com_natural(&params),
                &(b_inv * i_p * b_inv.transpose()),
            );
            let motion = rigid_motion(&mut rng, &params);
            let expected = rigid_body_energy(&ip, &motion);
            let q_dot = motion.q_dot;
            let t_wrong = 0.5 * q_dot.0.dot(&(wrong * q_dot.0));
            assert!(
                (t_wrong - expected).abs() > 1e-3 * expected,
                "{t_wrong} vs {expected}"
            );
        }
    }

    #[test]
    fn weight_vector_does_the_virtual_work_of_gravity() {
        let mut rng = Rng::new(24);
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        for _ in 0..50 {
            let params = rng.params();
            let (_, ip) = cloud(&mut rng);
            let Motion {
                q_dot,
                omega,
                v_p,
                rotation,
            } = rigid_motion(&mut rng, &params);
            let v_c = v_p + omega.cross(&(rotation * ip.com_scs_m()));
            let power = q_dot.0.dot(&ip.weight_vector(&params, &gravity));
            let expected = ip.mass_kg() * gravity.dot(&v_c);
            assert!((power - expected).abs() <= 1e-12 * (1.0 + expected.abs()));
        }
    }

    #[test]
    fn model_matrices_are_block_diagonal() {
        let mut rng = Rng::new(25);
        let params: Vec<_> = (0..3).map(|_| rng.params()).collect();
        let inertia: Vec<_> = (0..3).map(|_| cloud(&mut rng).1).collect();
        let g = mass_matrix(&inertia, &params).unwrap();
        let gravity = Vector3::new(0.0, -9.81, 0.0);
        let p = weight_vector(&inertia, &params, &gravity).unwrap();
        for i in 0..3 {
            let block = g.view((12 * i, 12 * i), (12, 12)).into_owned();
            let expected =
                DMatrix::from_column_slice(12, 12, inertia[i].mass_matrix(&params[i]).as_slice());
            assert_close(&block, &expected, 0.0);
            let pi = DVector::from_column_slice(
                inertia[i].weight_vector(&params[i], &gravity).as_slice(),
            );
            assert_close(&p.rows(12 * i, 12).into_owned(), &pi, 0.0);
        }
        assert_close(
            &g.view((0, 12), (12, 24)).into_owned(),
            &DMatrix::zeros(12, 24),
            0.0,
        );
        assert!(matches!(
            mass_matrix(&inertia[..2], &params),
            Err(MskError::LengthMismatch {
                found: 2,
                expected: 3,
                ..
            })
        ));
    }

    #[test]
    fn unphysical_inertial_parameters_are_errors() {
        let c = Vector3::new(0.0, -0.2, 0.0);
        let ok = Matrix3::from_diagonal(&Vector3::new(0.05, 0.01, 0.05));
        assert!(InertialParameters::new(3.5, c, ok).is_ok());
        assert!(InertialParameters::new(0.1, c, Matrix3::zeros()).is_ok());
        for (m, i) in [
            (0.0, ok),
            (f64::NAN, ok),
            (3.5, Matrix3::from_diagonal(&Vector3::new(0.05, 0.01, 0.07))),
            (3.5, -ok),
            (
                3.5,
                ok + Matrix3::new(0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            ),
        ] {
            assert!(
                matches!(
                    InertialParameters::new(m, c, i),
                    Err(MskError::BadInertia { .. })
                ),
                "{m} {i}"
            );
        }
    }
}
