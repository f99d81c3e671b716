//! Joint angles of a solved model configuration, from the segment coordinate systems (SCS) of
//! [`Q::frame`](super::Q::frame).
//!
//! Every joint uses the Z-X-Y (Grood & Suntay / ISB) decomposition of the proximal → distal
//! rotation, the knee convention of [`crate::contact_points::pose::knee_angles_deg`]: the first angle about the
//! proximal SCS Z axis (medio-lateral), the second about the floating X axis, the third about the
//! distal Y axis (long axis). Signs, both legs:
//! - **knee** (thigh → shank): flexion positive; adduction (varus) positive; tibial internal
//!   rotation positive;
//! - **hip** (pelvis → thigh): flexion positive (knee forwards); adduction positive; internal
//!   rotation positive;
//! - **ankle** (shank → foot): dorsiflexion positive; inversion-like rotation about the floating
//!   axis (adduction of the sole) positive; internal rotation (toe in) positive.
//!
//! genu's SCS keeps Z to the subject's right on both legs, so for a left leg the second and
//! third angles change sign to keep these anatomical meanings. The angles are those of the
//! segment frames as defined by the reference pose: an offset of the frames at the neutral
//! posture (e.g. the foot's `u` along the heel–toe line) remains in the angle.

use nalgebra::{DVector, Isometry3};

use super::model::{Model, ModelError};
use crate::Side;
use crate::contact_points::pose::knee_angles_deg;

/// The three angles of one joint (degrees; signs in the module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JointAngles {
    /// About the proximal Z axis (flexion, or dorsiflexion at the ankle).
    pub flexion_deg: f64,
    /// About the floating X axis (adduction).
    pub adduction_deg: f64,
    /// About the distal Y axis (internal rotation).
    pub rotation_deg: f64,
}

/// Hip, knee and ankle angles of one configuration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LegAngles {
    /// Pelvis → thigh.
    pub hip: JointAngles,
    /// Thigh → shank.
    pub knee: JointAngles,
    /// Shank → foot.
    pub ankle: JointAngles,
}

/// The Z-X-Y angles of `proximal → distal` (SCS poses), with `flexion_sign` applied to the first
/// angle (−1 for a joint whose flexion is a positive rotation about Z) and the left-leg
/// mirroring of the other two.
fn joint(
    proximal: &Isometry3<f64>,
    distal: &Isometry3<f64>,
    flexion_sign: f64,
    side: Side,
) -> JointAngles {
    // knee_angles_deg takes the map of proximal coordinates into the distal frame.
    let a = knee_angles_deg(&(distal.inverse() * proximal));
    let mirror = side.lateral_z();
    JointAngles {
        flexion_deg: flexion_sign * a.flexion_deg,
        adduction_deg: mirror * a.adduction_deg,
        rotation_deg: mirror * a.rotation_deg,
    }
}

/// The hip, knee and ankle angles of `q` (module docs).
pub fn leg_angles(model: &Model, q: &DVector<f64>) -> Result<LegAngles, ModelError> {
    let frames: Vec<Isometry3<f64>> = (0..4)
        .map(|i| model.segment_frame(q, i))
        .collect::<Result<_, _>>()?;
    let side = model.side();
    // Knee flexion rotates the shank by a negative angle about Z (knee_angles_deg's sign); hip
    // flexion and ankle dorsiflexion are positive rotations about Z.
    Ok(LegAngles {
        hip: joint(&frames[0], &frames[1], -1.0, side),
        knee: joint(&frames[1], &frames[2], 1.0, side),
        ankle: joint(&frames[2], &frames[3], -1.0, side),
    })
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::model::KneeModel;
    use crate::msk::segment::{self, Q};
    use crate::msk::test_support::synthetic_reference;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

    fn moved(q: &Q, pose: &Isometry3<f64>) -> Q {
        Q::new(
            pose.rotation * q.u(),
            (pose * Point3::from(q.r_p_m())).coords,
            (pose * Point3::from(q.r_d_m())).coords,
            pose.rotation * q.w(),
        )
    }

    fn about(centre: Vector3<f64>, axis: Vector3<f64>, angle_rad: f64) -> Isometry3<f64> {
        let r = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle_rad);
        Translation3::from(centre)
            * Isometry3::from_parts(Translation3::identity(), r)
            * Translation3::from(-centre)
    }

    /// Known rotations of the standing synthetic leg give angles of the stated signs, on both
    /// legs: 30° hip flexion, 45° knee flexion, 10° dorsiflexion (exact), then 8° of hip
    /// adduction about the lab's anterior axis (the thigh frame is within a few degrees of the
    /// lab's, hence the 0.2° tolerance).
    #[test]
    fn signs_follow_the_anatomical_conventions() {
        for side in [Side::Right, Side::Left] {
            let model = Model::from_reference(&synthetic_reference(side), KneeModel::Spp).unwrap();
            let q0 = model.reference_q();
            let seg = |i| Q::of_model(&q0, i).unwrap();
            let base = leg_angles(&model, &q0).unwrap();
            // Rotations about the proximal segment's SCS Z axis (in the reference pose) add
            // exactly to the first Z-X-Y angle.
            let z = |i| seg(i).frame().unwrap().rotation * Vector3::z();
            let thigh = about(seg(1).r_p_m(), z(0), 30f64.to_radians());
            let shank = thigh * about(seg(2).r_p_m(), z(1), -45f64.to_radians());
            let foot = shank * about(seg(3).r_p_m(), z(2), 10f64.to_radians());
            let q = segment::stack(&[
                seg(0),
                moved(&seg(1), &thigh),
                moved(&seg(2), &shank),
                moved(&seg(3), &foot),
            ]);
            let a = leg_angles(&model, &q).unwrap();
            assert!(
                (a.hip.flexion_deg - base.hip.flexion_deg - 30.0).abs() < 1e-9,
                "{a:?}"
            );
            assert!((a.knee.flexion_deg - base.knee.flexion_deg - 45.0).abs() < 1e-9);
            assert!((a.ankle.flexion_deg - base.ankle.flexion_deg - 10.0).abs() < 1e-9);
            // Adduction of the hip moves the knee medially: towards −Z (right), +Z (left), a
            // rotation about the anterior axis by +8° (right) or −8° (left).
            let s = if side == Side::Right { 1.0 } else { -1.0 };
            let thigh = about(seg(1).r_p_m(), Vector3::x(), s * 8f64.to_radians());
            let q = segment::stack(&[seg(0), moved(&seg(1), &thigh), seg(2), seg(3)]);
            let a = leg_angles(&model, &q).unwrap();
            assert!(
                (a.hip.adduction_deg - base.hip.adduction_deg - 8.0).abs() < 0.2,
                "{a:?}"
            );
        }
    }
}
