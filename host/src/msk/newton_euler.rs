//! Classical (Newton–Euler) inverse dynamics from the ground up, on segments described by
//! their natural coordinates: the joint wrench at each segment's proximal endpoint, and the
//! knee's external moments in the tibia frame (KAM, KFM, rotation moment).
//!
//! # Kinematics of a segment from `Q`, `Q̇`, `Q̈` (rigid, consistent motion)
//! - centre of mass `r_C = N(n_C) Q`, its acceleration `a_C = N(n_C) Q̈`;
//! - angular velocity `ω = ½ Σ aⁱ × ȧ_i` over `(a₁, a₂, a₃) = (u, v, w)` and the reciprocal
//!   basis `aⁱ` ([`super::external`]);
//! - angular acceleration, the time derivative of that sum: the reciprocal vectors of a rigid
//!   motion rotate with it (`ȧⁱ = ω × aⁱ`), so `α = ½ Σ ((ω × aⁱ) × ȧ_i + aⁱ × ä_i)`;
//! - inertia about the centre of mass in the lab, `R I_C Rᵀ` with `R` the SCS rotation.
//!
//! # Newton–Euler
//! With the loads on the segment from its distal side (wrenches at points) and gravity, the
//! load from the proximal segment, reduced to `r_P`, is
//! `F_P = m (a_C − g) − Σ F_d` and
//! `M_P = I α + ω × I ω − Σ [M_d + (r_d − r_C) × F_d] − (r_P − r_C) × F_P`.
//! The next segment up receives `(−F_P, −M_P)` at the same point.
//!
//! # Knee outputs ([`KneeLoads`])
//! The shank's `(F_P, M_P)` is the load of the thigh on the shank at the knee centre (shank
//! `r_P`): the net internal joint force and moment. The **external** moment is its opposite,
//! `M_ext = −M_P`, the moment of the ground reaction and the foot and shank inertial and
//! gravity loads about the knee. Its components on the tibia SCS axes (X anterior, Y proximal,
//! Z to the right) are reported with the clinical signs:
//! - `kam_nm`, external **adduction** moment: `+M_ext·X` on the right leg, `−M_ext·X` on the
//!   left (a medially passing ground reaction gives a positive KAM);
//! - `kfm_nm`, external **flexion** moment: `−M_ext·Z` on both legs (knee flexion is a rotation
//!   of the shank about −Z);
//! - `rotation_nm`, external **internal-rotation** moment: `+M_ext·Y` on the right, `−M_ext·Y`
//!   on the left.
//!
//! The knee force is `F_P` (thigh on shank) on the tibia axes.
//!
//! # Up the chain ([`chain_wrenches`])
//! The same step, repeated from the ground up: foot (loaded by the ground reaction), shank
//! (loaded by the opposite of the ankle wrench), thigh (by the opposite of the knee wrench). The
//! thigh's `(F_P, M_P)` is the load of the pelvis on the thigh at the hip centre: the net
//! internal hip force and moment. [`knee_loads`] is the two-segment chain.

use nalgebra::{Matrix3, Vector3};

use super::MskError;
use super::external::angular_velocity;
use super::inertia::InertialParameters;
use super::interpolation::point_matrix;
use super::segment::{Q, SegmentParameters};
use crate::Side;
use crate::io::trial::Wrench;

/// A segment's motion at one instant and its inertial parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentMotion<'a> {
    /// `Q`.
    pub q: &'a Q,
    /// `Q̇` (rigid: `K_r Q̇ = 0`).
    pub q_dot: &'a Q,
    /// `Q̈` (consistent).
    pub q_ddot: &'a Q,
    /// Segment parameters (for `n_C`).
    pub params: &'a SegmentParameters,
    /// Mass, centre of mass, inertia.
    pub inertia: &'a InertialParameters,
}

/// Angular acceleration `α` of a rigid motion (module docs).
pub fn angular_acceleration(q: &Q, q_dot: &Q, q_ddot: &Q) -> Result<Vector3<f64>, MskError> {
    let omega = angular_velocity(q, q_dot)?;
    let (u, v, w) = (q.u(), q.v_m(), q.w());
    let volume = u.dot(&v.cross(&w));
    let recip = [
        v.cross(&w) / volume,
        w.cross(&u) / volume,
        u.cross(&v) / volume,
    ];
    let rates = [q_dot.u(), q_dot.v_m(), q_dot.w()];
    let accels = [q_ddot.u(), q_ddot.v_m(), q_ddot.w()];
    let mut alpha = Vector3::zeros();
    for k in 0..3 {
        alpha += omega.cross(&recip[k]).cross(&rates[k]) + recip[k].cross(&accels[k]);
    }
    Ok(alpha * 0.5)
}

/// The load of the proximal segment on this one, reduced to its `r_P` (module docs): a
/// [`Wrench`] with `point_m = r_P`.
pub fn proximal_wrench(
    motion: &SegmentMotion<'_>,
    distal: &[Wrench],
    gravity_m_s2: &Vector3<f64>,
) -> Result<Wrench, MskError> {
    let q = motion.q;
    let n_c = motion.inertia.com_natural(motion.params);
    let nc = point_matrix(&n_c);
    let r_c = nc * q.0;
    let a_c = nc * motion.q_ddot.0;
    let m = motion.inertia.mass_kg();
    let rot: Matrix3<f64> = *q.frame()?.rotation.to_rotation_matrix().matrix();
    let i_lab = rot * motion.inertia.inertia_com_kg_m2() * rot.transpose();
    let omega = angular_velocity(q, motion.q_dot)?;
    let alpha = angular_acceleration(q, motion.q_dot, motion.q_ddot)?;
    let r_p = q.r_p_m();
    let mut force = m * (a_c - gravity_m_s2);
    let mut moment = i_lab * alpha + omega.cross(&(i_lab * omega));
    for d in distal {
        force -= d.force_n;
        moment -= d.moment_nm + (d.point_m - r_c).cross(&d.force_n);
    }
    moment -= (r_p - r_c).cross(&force);
    Ok(Wrench {
        force_n: force,
        point_m: r_p,
        moment_nm: moment,
    })
}

/// Knee force and external moments in the tibia frame (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KneeLoads {
    /// Force of the thigh on the shank at the knee centre, tibia SCS axes (N).
    pub force_tibia_n: Vector3<f64>,
    /// External moment about the knee centre, tibia SCS axes (N·m).
    pub external_moment_tibia_nm: Vector3<f64>,
    /// External adduction moment (N·m).
    pub kam_nm: f64,
    /// External flexion moment (N·m).
    pub kfm_nm: f64,
    /// External internal-rotation moment (N·m).
    pub rotation_nm: f64,
}

/// Newton–Euler up a chain of segments given distal first (foot, shank, thigh): the first is
/// loaded by `external` (the ground reaction), each next one by the opposite of the previous
/// one's proximal wrench at the same point. Returns every segment's proximal wrench
/// ([`proximal_wrench`]: the load of its proximal neighbour on it, at its `r_P`), in chain
/// order: for foot, shank, thigh the ankle, knee and hip loads. An empty chain is an error.
pub fn chain_wrenches(
    chain: &[SegmentMotion<'_>],
    external: &[Wrench],
    gravity_m_s2: &Vector3<f64>,
) -> Result<Vec<Wrench>, MskError> {
    if chain.is_empty() {
        return Err(MskError::LengthMismatch {
            what: "segment chain",
            found: 0,
            expected: 1,
        });
    }
    let mut wrenches: Vec<Wrench> = Vec::with_capacity(chain.len());
    for segment in chain {
        let wrench = match wrenches.last() {
            None => proximal_wrench(segment, external, gravity_m_s2)?,
            Some(previous) => proximal_wrench(segment, &[previous.opposite()], gravity_m_s2)?,
        };
        wrenches.push(wrench);
    }
    Ok(wrenches)
}

/// Newton–Euler from the foot (loaded by `ground`) up to the knee (module docs): the shank's
/// wrench of [`chain_wrenches`] over (foot, shank), in the tibia frame.
pub fn knee_loads(
    foot: &SegmentMotion<'_>,
    shank: &SegmentMotion<'_>,
    ground: &[Wrench],
    gravity_m_s2: &Vector3<f64>,
    side: Side,
) -> Result<KneeLoads, MskError> {
    knee_loads_with(foot, shank, ground, &[], gravity_m_s2, side)
}

/// [`knee_loads`] with more external loads on the shank (`shank_external`, e.g. an orthosis's
/// straps, [`super::orthosis`]), applied after the ankle's: with none, the same operations in
/// the same order as [`knee_loads`].
pub fn knee_loads_with(
    foot: &SegmentMotion<'_>,
    shank: &SegmentMotion<'_>,
    ground: &[Wrench],
    shank_external: &[Wrench],
    gravity_m_s2: &Vector3<f64>,
    side: Side,
) -> Result<KneeLoads, MskError> {
    let ankle = proximal_wrench(foot, ground, gravity_m_s2)?;
    let mut distal = Vec::with_capacity(1 + shank_external.len());
    distal.push(ankle.opposite());
    distal.extend_from_slice(shank_external);
    let knee = proximal_wrench(shank, &distal, gravity_m_s2)?;
    let rot: Matrix3<f64> = *shank.q.frame()?.rotation.to_rotation_matrix().matrix();
    let force_tibia_n = rot.transpose() * knee.force_n;
    let m = rot.transpose() * -knee.moment_nm;
    let mirror = side.lateral_z();
    Ok(KneeLoads {
        force_tibia_n,
        external_moment_tibia_nm: m,
        kam_nm: mirror * m.x,
        kfm_nm: -m.z,
        rotation_nm: mirror * m.y,
    })
}

#[cfg(test)]
mod tests {

    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    use super::*;
    use crate::msk::external::generalised_force;
    use crate::msk::test_support::Rng;

    #[test]
    fn angular_acceleration_of_a_rigid_motion() {
        let mut rng = Rng::new(31);
        for _ in 0..100 {
            let params = rng.params();
            let q = Q::from_frame(&rng.pose(), &params);
            let (omega, alpha) = (rng.vector(4.0), rng.vector(20.0));
            let (vp, ap) = (rng.vector(1.0), rng.vector(5.0));
            let d = q.r_d_m() - q.r_p_m();
            let vel = |a: Vector3<f64>| omega.cross(&a);
            let acc = |a: Vector3<f64>| alpha.cross(&a) + omega.cross(&omega.cross(&a));
            let q_dot = Q::new(vel(q.u()), vp, vp + vel(d), vel(q.w()));
            let q_ddot = Q::new(acc(q.u()), ap, ap + acc(d), acc(q.w()));
            let got = angular_acceleration(&q, &q_dot, &q_ddot).unwrap();
            assert!(
                (got - alpha).norm() < 1e-11 * alpha.norm().max(1.0),
                "{got} vs {alpha}"
            );
        }
    }

    /// A standing leg: shank vertical, knee at (0, 0.5, 0.1), foot forward (lab Y up, Z right).
    fn standing() -> (Q, Q, SegmentParameters, SegmentParameters) {
        let shank_params = SegmentParameters::new(
            0.4,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
        )
        .unwrap();
        let foot_params = SegmentParameters::new(
            0.15,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            1.2,
        )
        .unwrap();
        let shank = Q::from_frame(
            &Isometry3::from_parts(Translation3::new(0.0, 0.5, 0.1), UnitQuaternion::identity()),
            &shank_params,
        );
        let foot = Q::from_frame(
            &Isometry3::from_parts(
                Translation3::from(shank.r_d_m()),
                UnitQuaternion::identity(),
            ),
            &foot_params,
        );
        (shank, foot, shank_params, foot_params)
    }

    #[test]
    fn static_case_equals_the_moment_of_the_reaction_and_weights() {
        let (shank, foot, sp, fp) = standing();
        let zero = Q(nalgebra::SVector::zeros());
        let si = crate::msk::segment_inertia::dumas2007(
            crate::msk::reference::SegmentKind::Shank,
            crate::msk::segment_inertia::Sex::Male,
            Side::Right,
            75.0,
            0.4,
        )
        .unwrap();
        let fi = crate::msk::segment_inertia::dumas2007(
            crate::msk::reference::SegmentKind::Foot,
            crate::msk::segment_inertia::Sex::Male,
            Side::Right,
            75.0,
            0.15,
        )
        .unwrap();
        let sm = SegmentMotion {
            q: &shank,
            q_dot: &zero,
            q_ddot: &zero,
            params: &sp,
            inertia: &si,
        };
        let fm = SegmentMotion {
            q: &foot,
            q_dot: &zero,
            q_ddot: &zero,
            params: &fp,
            inertia: &fi,
        };
        // Reaction 20 mm medial (−Z on the right) and 40 mm anterior of the knee, plus a free moment.
        let ground = Wrench {
            force_n: Vector3::new(30.0, 700.0, 15.0),
            point_m: Vector3::new(0.04, 0.0, 0.08),
            moment_nm: Vector3::new(0.0, 2.0, 0.0),
        };
        let knee = shank.r_p_m();
        for g in [Vector3::zeros(), Vector3::new(0.0, -9.81, 0.0)] {
            let loads = knee_loads(&fm, &sm, &[ground], &g, Side::Right).unwrap();
            let mut expected = (ground.point_m - knee).cross(&ground.force_n) + ground.moment_nm;
            for (m, q, p) in [(&si, &shank, &sp), (&fi, &foot, &fp)] {
                let c = point_matrix(&m.com_natural(p)) * q.0;
                expected += (c - knee).cross(&(m.mass_kg() * g));
            }
            // Shank SCS = lab axes here.
            assert!(
                (loads.external_moment_tibia_nm - expected).norm() < 1e-10,
                "{loads:?} vs {expected}"
            );
            // The reaction passes medial to the knee: positive KAM; anterior: extension (KFM < 0).
            assert!(loads.kam_nm > 0.0 && loads.kfm_nm < 0.0, "{loads:?}");
            let weight = (si.mass_kg() + fi.mass_kg()) * g;
            assert!((loads.force_tibia_n + ground.force_n + weight).norm() < 1e-10);
        }
    }

    #[test]
    fn static_leg_hip_loads_by_hand() {
        // Thigh (0.4 m) above the standing leg: hip (0, 0.9, 0.1), knee (0, 0.5, 0.1), ankle
        // (0, 0.1, 0.1); every SCS is parallel to the lab, so CoM offsets from the hip are the
        // SCS offsets (all r_P share the hip's x and z).
        let (shank, foot, sp, fp) = standing();
        let tp = SegmentParameters::new(
            0.4,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
        )
        .unwrap();
        let thigh = Q::from_frame(
            &Isometry3::from_parts(Translation3::new(0.0, 0.9, 0.1), UnitQuaternion::identity()),
            &tp,
        );
        assert!((thigh.r_d_m() - shank.r_p_m()).norm() < 1e-15);
        let body = |m: f64, c: [f64; 3]| {
            InertialParameters::new(m, Vector3::from(c), Matrix3::identity() * 0.05).unwrap()
        };
        let (ti, si, fi) = (
            body(8.0, [0.01, -0.17, 0.02]),
            body(3.5, [-0.02, -0.16, 0.0]),
            body(1.0, [0.06, -0.03, 0.005]),
        );
        let zero = Q(nalgebra::SVector::zeros());
        let motion = |q, p, i| SegmentMotion {
            q,
            q_dot: &zero,
            q_ddot: &zero,
            params: p,
            inertia: i,
        };
        let chain = [
            motion(&foot, &fp, &fi),
            motion(&shank, &sp, &si),
            motion(&thigh, &tp, &ti),
        ];
        let ground = Wrench {
            force_n: Vector3::new(30.0, 700.0, 15.0),
            point_m: Vector3::new(0.04, 0.0, 0.08),
            moment_nm: Vector3::new(0.0, 2.0, 0.0),
        };
        let g = Vector3::new(0.0, -9.81, 0.0);
        let w = chain_wrenches(&chain, &[ground], &g).unwrap();
        assert_eq!(w.len(), 3);
        let hip = w[2];
        assert_eq!(hip.point_m, thigh.r_p_m());
        // By hand. Ground reaction about the hip, r = (0.04, −0.9, −0.02):
        //   r × F = (−0.9·15 + 0.02·700, −0.02·30 − 0.04·15, 0.04·700 + 0.9·30) = (0.5, −1.2, 55),
        //   plus the free moment (0, 2, 0): (0.5, 0.8, 55).
        // Weights (0, −m g, 0) at offsets (dx, ·, dz): (m g dz, 0, −m g dx), summed:
        //   g (8·0.02 + 1·0.005) = 9.81·0.165 = 1.61865; −g (8·0.01 − 3.5·0.02 + 1·0.06) = −0.6867.
        // The pelvis balances them: M_hip = −(2.11865, 0.8, 54.3133),
        // F_hip = −(F + Σ m g) = −(30, 700 − 12.5·9.81, 15) = (−30, −577.375, −15).
        let expected_m = Vector3::new(-2.11865, -0.8, -54.3133);
        let expected_f = Vector3::new(-30.0, -577.375, -15.0);
        assert!((hip.moment_nm - expected_m).norm() < 1e-9, "{hip:?}");
        assert!((hip.force_n - expected_f).norm() < 1e-9, "{hip:?}");
        // The chain's knee is knee_loads' knee, bit for bit (the same operations).
        let knee = knee_loads(&chain[0], &chain[1], &[ground], &g, Side::Right).unwrap();
        let rot: Matrix3<f64> = *shank
            .frame()
            .unwrap()
            .rotation
            .to_rotation_matrix()
            .matrix();
        assert_eq!(knee.force_tibia_n, rot.transpose() * w[1].force_n);
        assert_eq!(
            knee.external_moment_tibia_nm,
            rot.transpose() * -w[1].moment_nm
        );
        assert!(chain_wrenches(&[], &[ground], &g).is_err());
    }

    #[test]
    fn left_leg_signs_mirror_the_right() {
        // The mirror image of the right-leg case (z → −z) has the same KAM, KFM and rotation.
        let (shank, foot, sp, fp) = standing();
        let zero = Q(nalgebra::SVector::zeros());
        let i = InertialParameters::new(
            1.0,
            Vector3::new(0.0, -0.1, 0.0),
            Matrix3::identity() * 0.01,
        )
        .unwrap();
        let sm = SegmentMotion {
            q: &shank,
            q_dot: &zero,
            q_ddot: &zero,
            params: &sp,
            inertia: &i,
        };
        let fm = SegmentMotion {
            q: &foot,
            q_dot: &zero,
            q_ddot: &zero,
            params: &fp,
            inertia: &i,
        };
        let g = Vector3::zeros();
        let ground = Wrench {
            force_n: Vector3::new(30.0, 700.0, 15.0),
            point_m: Vector3::new(0.04, 0.0, 0.08),
            moment_nm: Vector3::new(0.0, 2.0, 0.0),
        };
        let right = knee_loads(&fm, &sm, &[ground], &g, Side::Right).unwrap();
        // Mirror: knee at z = −0.1, reaction at z = −0.08 with force z and moment x, y flipped
        // (a moment is an axial vector: mirrored components are (−x, −y, z)).
        let mirror_q = |q: &Q| {
            let s = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
            Q::new(s * q.u(), s * q.r_p_m(), s * q.r_d_m(), -(s * q.w()))
        };
        let (ls, lf) = (mirror_q(&shank), mirror_q(&foot));
        let lsp = SegmentParameters::from_q(&ls).unwrap();
        let lfp = SegmentParameters::from_q(&lf).unwrap();
        let lsm = SegmentMotion {
            q: &ls,
            q_dot: &zero,
            q_ddot: &zero,
            params: &lsp,
            inertia: &i,
        };
        let lfm = SegmentMotion {
            q: &lf,
            q_dot: &zero,
            q_ddot: &zero,
            params: &lfp,
            inertia: &i,
        };
        let lg = Wrench {
            force_n: Vector3::new(30.0, 700.0, -15.0),
            point_m: Vector3::new(0.04, 0.0, -0.08),
            moment_nm: Vector3::new(0.0, -2.0, 0.0),
        };
        let left = knee_loads(&lfm, &lsm, &[lg], &g, Side::Left).unwrap();
        assert!(
            (left.kam_nm - right.kam_nm).abs() < 1e-9,
            "{left:?} {right:?}"
        );
        assert!((left.kfm_nm - right.kfm_nm).abs() < 1e-9);
        assert!((left.rotation_nm - right.rotation_nm).abs() < 1e-9);
    }

    #[test]
    fn newton_euler_agrees_with_the_natural_coordinate_equations_of_motion() {
        // For a random rigid motion and distal wrench, the proximal wrench closes the
        // natural-coordinate equations G Q̈ = P + R_d + R_P + K_rᵀ μ for some μ: the residual
        // has no component in the null space of K_r.
        let mut rng = Rng::new(41);
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let params = rng.params();
            let q = Q::from_frame(&rng.pose(), &params);
            let inertia = InertialParameters::new(
                rng.uniform(1.0, 10.0),
                rng.vector(0.1) + Vector3::new(0.0, -0.15, 0.0),
                Matrix3::from_diagonal(&Vector3::new(0.1, 0.02, 0.1)),
            )
            .unwrap();
            let (omega, alpha) = (rng.vector(4.0), rng.vector(20.0));
            let (vp, ap) = (rng.vector(1.0), rng.vector(5.0));
            let d = q.r_d_m() - q.r_p_m();
            let vel = |a: Vector3<f64>| omega.cross(&a);
            let acc = |a: Vector3<f64>| alpha.cross(&a) + omega.cross(&omega.cross(&a));
            let q_dot = Q::new(vel(q.u()), vp, vp + vel(d), vel(q.w()));
            let q_ddot = Q::new(acc(q.u()), ap, ap + acc(d), acc(q.w()));
            let g = Vector3::new(0.0, -9.81, 0.0);
            let distal = Wrench {
                force_n: rng.vector(500.0),
                point_m: q.r_d_m() + rng.vector(0.05),
                moment_nm: rng.vector(10.0),
            };
            let motion = SegmentMotion {
                q: &q,
                q_dot: &q_dot,
                q_ddot: &q_ddot,
                params: &params,
                inertia: &inertia,
            };
            let prox = proximal_wrench(&motion, &[distal], &g).unwrap();
            let r = inertia.mass_matrix(&params) * q_ddot.0
                - inertia.weight_vector(&params, &g)
                - generalised_force(&distal, &q).unwrap()
                - generalised_force(&prox, &q).unwrap();
            let k = q.k_r();
            let mu = (k * k.transpose()).try_inverse().unwrap() * (k * r);
            let off = r - k.transpose() * mu;
            worst = worst.max(off.amax() / r.amax().max(1.0));
        }
        assert!(worst < 1e-9, "relative residual {worst}");
    }
}
