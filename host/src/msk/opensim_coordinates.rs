//! A solved leg as OpenSim coordinates: the pelvis in the ground and the hip, knee and ankle
//! angles under gait2392's names, units and signs, so that a `.mot` of them drives gait2392
//! (or any model that names its coordinates as gait2392 and Rajagopal 2016 do) in the OpenSim
//! GUI and its tools.
//!
//! # Frames
//! The C3D lab is Z up; OpenSim's ground is Y up. The ground is the lab turned by
//! [`GROUND_FROM_LAB`]: `X_ground = X_lab`, `Y_ground = Z_lab`, `Z_ground = −Y_lab`.
//! genu's segment coordinate systems (X anterior, Y proximal, Z to the subject's right) are
//! parallel to gait2392's body frames in its default pose, so a segment's SCS orientation in
//! the ground is taken as its body's.
//!
//! # Coordinates (degrees, metres)
//! - `pelvis_tilt`, `pelvis_list`, `pelvis_rotation`: gait2392's ground–pelvis joint turns the
//!   pelvis about ground Z, then the new X, then the new Y: the Z-X-Y angles of the pelvis SCS in
//!   the ground. `pelvis_tx`, `pelvis_ty`, `pelvis_tz`: the pelvis SCS origin in the ground (m).
//!   genu's pelvis SCS is built from the subject's markers; gait2392's pelvis frame is a
//!   generic one, so a constant offset of a few degrees and centimetres between the two is
//!   expected.
//! - `hip_flexion_<s>`, `hip_adduction_<s>`, `hip_rotation_<s>`: genu's hip angles
//!   ([`crate::msk::angles`], Z-X-Y, flexion, adduction and internal rotation positive on both
//!   legs), which are gait2392's (its left hip's adduction and rotation axes are reversed so
//!   that both legs read anatomically).
//! - `knee_angle_<s>`: **minus** genu's knee flexion (gait2392's knee is negative in flexion).
//! - `ankle_angle_<s>`: genu's ankle flexion, dorsiflexion positive as in gait2392 (genu's
//!   axis is the shank's Z axis, gait2392's an oblique talocrural axis: a few degrees apart).
//!
//! The subtalar, metatarsophalangeal and lumbar coordinates and the other leg are not
//! estimated by genu's one-leg model and are not written (OpenSim's tools keep a coordinate
//! missing from the file at its default value).

use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};

use crate::Side;
use crate::msk::angles::LegAngles;

/// The rotation of the lab (C3D, Z up) into OpenSim's ground (Y up), rows = ground axes.
pub const GROUND_FROM_LAB: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]];

/// How many coordinates [`coordinates`] gives.
pub const COORDINATES: usize = 11;

/// The gait2392 names of [`coordinates`]' values, in order, for `side`.
pub fn coordinate_names(side: Side) -> [String; COORDINATES] {
    let s = side.osim_suffix();
    [
        "pelvis_tilt".to_owned(),
        "pelvis_list".to_owned(),
        "pelvis_rotation".to_owned(),
        "pelvis_tx".to_owned(),
        "pelvis_ty".to_owned(),
        "pelvis_tz".to_owned(),
        format!("hip_flexion{s}"),
        format!("hip_adduction{s}"),
        format!("hip_rotation{s}"),
        format!("knee_angle{s}"),
        format!("ankle_angle{s}"),
    ]
}

fn ground_from_lab() -> Rotation3<f64> {
    let g = GROUND_FROM_LAB;
    Rotation3::from_matrix_unchecked(Matrix3::new(
        g[0][0], g[0][1], g[0][2], g[1][0], g[1][1], g[1][2], g[2][0], g[2][1], g[2][2],
    ))
}

/// The Z-X-Y angles `(a, b, c)` of `r = R_z(a) R_x(b) R_y(c)` (radians).
pub fn zxy_angles(r: &Matrix3<f64>) -> [f64; 3] {
    let b = r[(2, 1)].clamp(-1.0, 1.0).asin();
    let a = (-r[(0, 1)]).atan2(r[(1, 1)]);
    let c = (-r[(2, 0)]).atan2(r[(2, 2)]);
    [a, b, c]
}

/// The coordinates of one frame (see the [module docs](self); names from
/// [`coordinate_names`]): the pelvis SCS in the lab and the leg's angles. Degrees, but metres
/// for `pelvis_t*`.
pub fn coordinates(pelvis_lab: &Isometry3<f64>, angles: &LegAngles) -> [f64; COORDINATES] {
    let g = ground_from_lab();
    let r = g.matrix() * pelvis_lab.rotation.to_rotation_matrix().matrix();
    let [tilt, list, rotation] = zxy_angles(&r).map(f64::to_degrees);
    let t: Vector3<f64> = g * pelvis_lab.translation.vector;
    [
        tilt,
        list,
        rotation,
        t.x,
        t.y,
        t.z,
        angles.hip.flexion_deg,
        angles.hip.adduction_deg,
        angles.hip.rotation_deg,
        -angles.knee.flexion_deg,
        angles.ankle.flexion_deg,
    ]
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;
    use crate::msk::angles::JointAngles;

    fn rz(a: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), a)
    }
    fn rx(a: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::x_axis(), a)
    }
    fn ry(a: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::y_axis(), a)
    }

    #[test]
    fn zxy_angles_invert_the_product() {
        for (a, b, c) in [(0.3, -0.2, 1.1), (-2.5, 0.7, -0.4), (3.0, -1.2, 2.9)] {
            let r = rz(a) * rx(b) * ry(c);
            let [x, y, z] = zxy_angles(r.matrix());
            assert!((x - a).abs() < 1e-12 && (y - b).abs() < 1e-12 && (z - c).abs() < 1e-12);
        }
    }

    #[test]
    fn a_pelvis_tilted_in_the_lab_reads_as_gait2392_tilts_it() {
        // The lab's pelvis SCS: Y_scs up (lab Z), Z_scs right (lab −Y), X_scs forward (lab X),
        // then tilted by 10° about its own right-pointing Z axis, 1 m up.
        let upright = Rotation3::from_matrix_unchecked(Matrix3::new(
            1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0,
        ));
        let pose = Isometry3::from_parts(
            Translation3::new(0.5, 0.2, 1.0),
            UnitQuaternion::from_rotation_matrix(&(upright * rz(10f64.to_radians()))),
        );
        let joint = |f| JointAngles {
            flexion_deg: f,
            adduction_deg: 2.0,
            rotation_deg: -3.0,
        };
        let angles = LegAngles {
            hip: joint(30.0),
            knee: joint(60.0),
            ankle: joint(-10.0),
        };
        let c = coordinates(&pose, &angles);
        let expected = [
            10.0, 0.0, 0.0, 0.5, 1.0, -0.2, 30.0, 2.0, -3.0, -60.0, -10.0,
        ];
        for (k, (x, e)) in c.iter().zip(expected).enumerate() {
            assert!(
                (x - e).abs() < 1e-9,
                "{}: {x} vs {e}",
                coordinate_names(Side::Right)[k]
            );
        }
        assert_eq!(coordinate_names(Side::Left)[9], "knee_angle_l");
    }
}
