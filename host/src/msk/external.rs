//! External loads on a segment as generalised forces on its natural coordinates: the ground
//! reaction on the foot (force at the centre of pressure plus the free moment).
//!
//! # Force
//! A force `F` applied at a body point `r = N(n) Q` does virtual power `F·ṙ = (N(n)ᵀ F)·Q̇`, so
//! its generalised force is `N(n)ᵀ F` (12 entries), with `n` the natural coordinates of the
//! point in the segment at the frame ([`super::interpolation::natural_point`]).
//!
//! # Moment
//! For a rigid motion, every vector `a` fixed in the segment moves as `ȧ = ω × a`. With the
//! basis `(a₁, a₂, a₃) = (u, v, w)` and its reciprocal basis `aⁱ` (`aⁱ·a_j = δ_ij`:
//! `a¹ = (v × w)/V`, `a² = (w × u)/V`, `a³ = (u × v)/V`, `V = u·(v × w)`),
//! `Σ aⁱ × ȧ_i = Σ aⁱ × (ω × a_i) = Σ [ω (aⁱ·a_i) − a_i (aⁱ·ω)] = 3ω − ω = 2ω`, so
//!
//! `ω = ½ (a¹ × u̇ + a² × v̇ + a³ × ẇ)`, with `v̇ = ṙ_P − ṙ_D`,
//!
//! which is linear in `Q̇`. A moment `M` then does virtual power
//! `M·ω = ½ Σ M·(aⁱ × ȧ_i) = ½ Σ (M × aⁱ)·ȧ_i`, hence the generalised force
//!
//! `R_M = ½ (M × a¹ ; M × a² ; −M × a² ; M × a³)` on `(u, r_P, r_D, w)`.
//!
//! The toolbox of Dumas writes the same map as `M_N (B*)⁻¹ M`; on rigid velocities (`K Q̇ = 0`)
//! every such map gives the same power, and on the rest (the row space of the rigid-body
//! Jacobian) the difference is taken up by the rigid-body multipliers, so the equations of
//! motion are unchanged.

use nalgebra::{SVector, Vector3};

use super::MskError;
use super::interpolation::{natural_point, point_matrix};
use super::segment::Q;
use crate::io::trial::Wrench;

/// The generalised force of `wrench` on the segment at `q` (12 entries): `N(n)ᵀ F + R_M(M)`
/// (module docs). Fails when `q` is degenerate.
pub fn generalised_force(wrench: &Wrench, q: &Q) -> Result<SVector<f64, 12>, MskError> {
    let n = natural_point(q, &wrench.point_m)?;
    Ok(point_matrix(&n).transpose() * wrench.force_n
        + moment_generalised_force(q, &wrench.moment_nm)?)
}

/// The generalised force `R_M` of a pure moment `moment_nm` on a segment at `q` (module docs):
/// its dot product with any rigid `Q̇` is `M·ω`.
pub fn moment_generalised_force(
    q: &Q,
    moment_nm: &Vector3<f64>,
) -> Result<SVector<f64, 12>, MskError> {
    let [a1, a2, a3] = reciprocal_basis(q)?;
    let mut r = SVector::<f64, 12>::zeros();
    let m = moment_nm * 0.5;
    r.fixed_rows_mut::<3>(0).copy_from(&m.cross(&a1));
    r.fixed_rows_mut::<3>(3).copy_from(&m.cross(&a2));
    r.fixed_rows_mut::<3>(6).copy_from(&-m.cross(&a2));
    r.fixed_rows_mut::<3>(9).copy_from(&m.cross(&a3));
    Ok(r)
}

/// The angular velocity of a rigid motion `q_dot` of the segment at `q`:
/// `ω = ½ (a¹ × u̇ + a² × v̇ + a³ × ẇ)` (module docs).
pub fn angular_velocity(q: &Q, q_dot: &Q) -> Result<Vector3<f64>, MskError> {
    let [a1, a2, a3] = reciprocal_basis(q)?;
    Ok((a1.cross(&q_dot.u()) + a2.cross(&q_dot.v_m()) + a3.cross(&q_dot.w())) * 0.5)
}

/// `(a¹, a², a³)`, the reciprocal basis of `(u, v, w)`.
fn reciprocal_basis(q: &Q) -> Result<[Vector3<f64>; 3], MskError> {
    if !q.is_finite() {
        return Err(MskError::DegenerateQ {
            reason: "coordinates are not finite",
        });
    }
    let (u, v, w) = (q.u(), q.v_m(), q.w());
    let volume = u.dot(&v.cross(&w));
    if volume.abs() <= 1e-12 * u.norm() * v.norm() * w.norm() {
        return Err(MskError::DegenerateQ {
            reason: "u, v and w are coplanar",
        });
    }
    Ok([
        v.cross(&w) / volume,
        w.cross(&u) / volume,
        u.cross(&v) / volume,
    ])
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::test_support::Rng;

    /// A random segment pose, a random rigid velocity (v_P, ω) and the matching `Q̇`
    /// (`u̇ = ω × u`, `ṙ_P = v_P`, `ṙ_D = v_P + ω × (r_D − r_P)`, `ẇ = ω × w`).
    fn rigid_motion(rng: &mut Rng) -> (Q, Q, Vector3<f64>, Vector3<f64>) {
        let params = rng.params();
        let q = Q::from_frame(&rng.pose(), &params);
        let (v_p, omega) = (rng.vector(2.0), rng.vector(5.0));
        let q_dot = Q::new(
            omega.cross(&q.u()),
            v_p,
            v_p + omega.cross(&(q.r_d_m() - q.r_p_m())),
            omega.cross(&q.w()),
        );
        (q, q_dot, v_p, omega)
    }

    #[test]
    fn virtual_power_of_the_ground_reaction_is_f_dot_v_plus_m_dot_omega() {
        let mut rng = Rng::new(11);
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let (q, q_dot, v_p, omega) = rigid_motion(&mut rng);
            let wrench = Wrench {
                force_n: rng.vector(800.0),
                point_m: q.r_p_m() + rng.vector(0.2),
                moment_nm: rng.vector(20.0),
            };
            let v_point = v_p + omega.cross(&(wrench.point_m - q.r_p_m()));
            let expected = wrench.force_n.dot(&v_point) + wrench.moment_nm.dot(&omega);
            let got = generalised_force(&wrench, &q).unwrap().dot(&q_dot.0);
            // Rounding on sums of products of ~1e3 N × ~1 m/s terms.
            worst = worst.max((got - expected).abs() / expected.abs().max(1.0));
        }
        assert!(worst < 1e-11, "relative power error {worst}");
    }

    #[test]
    fn angular_velocity_is_recovered_from_q_dot() {
        let mut rng = Rng::new(12);
        for _ in 0..100 {
            let (q, q_dot, _, omega) = rigid_motion(&mut rng);
            let got = angular_velocity(&q, &q_dot).unwrap();
            assert!((got - omega).norm() < 1e-12 * omega.norm().max(1.0));
        }
    }

    #[test]
    fn plate_sample_without_cop_gives_no_wrench_and_degenerate_q_is_an_error() {
        assert!(Wrench::from_plate([0.0; 3], None, f64::NAN, [0.0, 0.0, 1.0]).is_none());
        let w = Wrench::from_plate(
            [1.0, 2.0, 700.0],
            Some([0.1, 0.2, 0.0]),
            3.0,
            [0.0, 0.0, 1.0],
        )
        .unwrap();
        assert_eq!(w.moment_nm, Vector3::new(0.0, 0.0, 3.0));
        let flat = Q::new(Vector3::x(), Vector3::y(), Vector3::zeros(), Vector3::x());
        assert!(generalised_force(&w, &flat).is_err());
    }
}
