//! A joint load as OpenSim's generalised forces: what inverse dynamics reports per coordinate
//! (`hip_flexion_r_moment`, `knee_angle_r_moment`, …), from the net joint force and moment
//! genu's Newton–Euler computes ([`crate::msk::newton_euler::chain_wrenches`]).
//!
//! # The projection
//! A CustomJoint moves its child offset frame `CF` in its parent offset frame `PF` by
//! `R = R(a₁, θ₁) R(a₂, θ₂) R(a₃, θ₃)` (each axis as rotated by the previous rotations) and the
//! translation `p = Σ f_k t_k` along its translation axes `t_k`, fixed in `PF`; `θ_k = f_k(q)` are
//! functions of the coordinates ([`super::SpatialTransform`]). With `R_g` the orientation of `PF`
//! in the ground, the child's angular velocity and the velocity of the `CF` origin relative to
//! the parent are
//!
//! `ω = Σ_k e_k f_k'(q) q̇`, `e_k = R_g R(a₁, θ₁) ⋯ R(a_{k−1}, θ_{k−1}) a_k` (the k-th axis as it
//! is at this frame), and `v = Σ_k R_g t_k f_k'(q) q̇`.
//!
//! A force `F` and a moment `M` about the `CF` origin, applied by the parent on the child (the
//! net joint load: muscles, ligaments and contact together), do power `F·v + M·ω`, so the
//! generalised force of coordinate `q_j` is
//!
//! `τ_j = Σ_{rotations k driven by q_j} f_k'(q_j) M·e_k + Σ_{translations k driven by q_j} f_k'(q_j) F·(R_g t_k)`.
//!
//! For gait2392's hip (`f_k` identity, no translation) `τ = (M·e₁, M·e₂, M·e₃)`: the hip moment on
//! the flexion axis fixed in the pelvis, the floating adduction axis and the rotation axis fixed
//! in the femur, a projection on non-orthogonal axes, **not** the components on a basis. For its
//! knee, `τ = M·e₁ + F·R_g (t₁ f₁' + t₂ f₂')`: the moment about the flexion axis plus the work of
//! the knee force along the tibia's spline-driven translation. The sign is OpenSim's: the
//! coordinate's positive direction (gait2392's `knee_angle_r` is negative in flexion, so its
//! positive moment extends the knee). Checked against a finite-difference virtual work of the
//! joint's own transform in the tests.
//!
//! # Coordinate values from a relative rotation ([`rotation_angles`])
//! When the three rotation axes are orthonormal, `A = [a₁ a₂ s a₃]` (`s = det[a₁ a₂ a₃] = ±1`) is
//! a rotation and `Aᵀ R A = Rx(θ₁) Ry(θ₂) Rz(s θ₃)`, a body-fixed x-y-z sequence
//! ([`super::xyz_angles`]): the angles of any relative orientation, e.g. genu's segments'. A
//! coordinate that drives its rotation by the identity (`LinearFunction 1 0`, as every gait2392
//! rotation) takes that angle ([`coordinate_values`]).

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::{Function, Joint, frame::xyz_angles};
use crate::io::osim::kinematics::offset_isometry;

/// Why a joint's generalised forces or coordinates could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeneralisedForceError {
    /// The joint has no SpatialTransform.
    #[error("joint '{joint}' is not a CustomJoint (no SpatialTransform)")]
    NotCustom {
        /// The joint.
        joint: String,
    },
    /// A coordinate the joint needs has no value.
    #[error("joint '{joint}' needs coordinate '{coordinate}', which has no value")]
    MissingCoordinate {
        /// The joint.
        joint: String,
        /// The coordinate.
        coordinate: String,
    },
    /// A transform axis of zero or non-finite length.
    #[error("joint '{joint}': {axis} has no direction ({direction:?})")]
    BadAxis {
        /// The joint.
        joint: String,
        /// `rotation1` … `translation3`.
        axis: String,
        /// As written.
        direction: [f64; 3],
    },
    /// The rotation axes are not orthonormal, so the angles are not a Cardan sequence.
    #[error("joint '{joint}': rotation axes are not orthonormal")]
    NotOrthonormal {
        /// The joint.
        joint: String,
    },
    /// A coordinate's value cannot be read off its rotation angle.
    #[error(
        "joint '{joint}': coordinate '{coordinate}' does not drive a rotation by the identity function"
    )]
    NotIdentity {
        /// The joint.
        joint: String,
        /// The coordinate.
        coordinate: String,
    },
}

fn unit_axis(
    joint: &Joint,
    name: &str,
    axis: [f64; 3],
) -> Result<Vector3<f64>, GeneralisedForceError> {
    let v = Vector3::from(axis);
    let n = v.norm();
    if n > 0.0 && n.is_finite() {
        Ok(v / n)
    } else {
        Err(GeneralisedForceError::BadAxis {
            joint: joint.name.clone(),
            axis: name.to_string(),
            direction: axis,
        })
    }
}

fn transform(joint: &Joint) -> Result<&super::SpatialTransform, GeneralisedForceError> {
    joint
        .spatial_transform
        .as_ref()
        .ok_or_else(|| GeneralisedForceError::NotCustom {
            joint: joint.name.clone(),
        })
}

/// The orientation of the joint's parent offset frame in the ground, from its parent body's.
pub fn parent_frame_in_ground(
    joint: &Joint,
    ground_from_parent_body: &Rotation3<f64>,
) -> Rotation3<f64> {
    ground_from_parent_body * offset_isometry(&joint.parent).rotation.to_rotation_matrix()
}

/// The orientation of the joint's child offset frame in the ground, from its child body's.
pub fn child_frame_in_ground(
    joint: &Joint,
    ground_from_child_body: &Rotation3<f64>,
) -> Rotation3<f64> {
    ground_from_child_body * offset_isometry(&joint.child).rotation.to_rotation_matrix()
}

/// The generalised forces of the joint's coordinates, in `joint.coordinates` order (module
/// docs): `force_n` and `moment_nm` are the load of the parent on the child at the child offset
/// frame's origin, in the ground; `parent_frame` the parent offset frame's orientation in the
/// ground ([`parent_frame_in_ground`]); `value_of` gives the coordinates' values (rad, m).
pub fn generalised_forces(
    joint: &Joint,
    parent_frame: &Rotation3<f64>,
    value_of: &dyn Fn(&str) -> Option<f64>,
    force_n: &Vector3<f64>,
    moment_nm: &Vector3<f64>,
) -> Result<Vec<f64>, GeneralisedForceError> {
    let st = transform(joint)?;
    let mut tau = vec![0.0; joint.coordinates.len()];
    let value = |c: &str| {
        value_of(c).ok_or_else(|| GeneralisedForceError::MissingCoordinate {
            joint: joint.name.clone(),
            coordinate: c.to_string(),
        })
    };
    let index = |c: &str| joint.coordinates.iter().position(|k| k.name == c);
    let mut r = *parent_frame;
    for axis in &st.rotations {
        let x = match &axis.coordinate {
            Some(c) => value(c)?,
            None => 0.0,
        };
        let angle = axis.function.value(x);
        let driven = axis.coordinate.as_deref().and_then(index);
        if driven.is_none() && angle == 0.0 {
            continue;
        }
        let a = unit_axis(joint, &axis.name, axis.axis)?;
        if let Some(j) = driven {
            tau[j] += axis.function.derivative(x) * moment_nm.dot(&(r * a));
        }
        if angle != 0.0 {
            r *= Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(a), angle);
        }
    }
    for axis in &st.translations {
        let Some(c) = &axis.coordinate else { continue };
        let Some(j) = index(c) else { continue };
        let t = unit_axis(joint, &axis.name, axis.axis)?;
        tau[j] += axis.function.derivative(value(c)?) * force_n.dot(&(parent_frame * t));
    }
    Ok(tau)
}

/// The angles `(θ₁, θ₂, θ₃)` of the joint's three rotations whose product is `r`, the child
/// offset frame's orientation in the parent offset frame (module docs); the rotation axes must
/// be orthonormal.
pub fn rotation_angles(
    joint: &Joint,
    r: &Rotation3<f64>,
) -> Result<[f64; 3], GeneralisedForceError> {
    let st = transform(joint)?;
    let mut a = [Vector3::zeros(); 3];
    for (k, axis) in st.rotations.iter().enumerate() {
        a[k] = unit_axis(joint, &axis.name, axis.axis)?;
    }
    let m = Matrix3::from_columns(&a);
    if (m.transpose() * m - Matrix3::identity()).amax() > 1e-9 {
        return Err(GeneralisedForceError::NotOrthonormal {
            joint: joint.name.clone(),
        });
    }
    let s = m.determinant().signum();
    let basis = Matrix3::from_columns(&[a[0], a[1], a[2] * s]);
    let local = basis.transpose() * r.matrix() * basis;
    let rows = [0, 1, 2].map(|i| [0, 1, 2].map(|j| local[(i, j)]));
    let [t1, t2, t3] = xyz_angles(&rows);
    Ok([t1, t2, s * t3])
}

/// The values of the joint's coordinates (in `joint.coordinates` order) at the relative
/// orientation `r` (as in [`rotation_angles`]): each coordinate must drive a rotation by the
/// identity function. Also returns the three angles: a constant rotation's angle is what the
/// joint cannot follow (zero when `r` is one of the joint's own orientations).
pub fn coordinate_values(
    joint: &Joint,
    r: &Rotation3<f64>,
) -> Result<(Vec<f64>, [f64; 3]), GeneralisedForceError> {
    let angles = rotation_angles(joint, r)?;
    let st = transform(joint)?;
    let values = joint
        .coordinates
        .iter()
        .map(|c| {
            st.rotations
                .iter()
                .zip(angles)
                .find(|(axis, _)| {
                    axis.coordinate.as_deref() == Some(c.name.as_str())
                        && matches!(axis.function, Function::Linear { slope, intercept }
                            if (slope - 1.0).abs() < 1e-12 && intercept == 0.0)
                })
                .map(|(_, angle)| angle)
                .ok_or_else(|| GeneralisedForceError::NotIdentity {
                    joint: joint.name.clone(),
                    coordinate: c.name.clone(),
                })
        })
        .collect::<Result<Vec<f64>, _>>()?;
    Ok((values, angles))
}

#[cfg(test)]
mod tests {
    // gait2392's spline knots happen to be close to π fractions.
    #![allow(clippy::approx_constant)]

    use nalgebra::Isometry3;

    use super::*;
    use crate::io::osim::kinematics::joint_parent_from_child;
    use crate::io::osim::{
        Coordinate, FrameOffset, JointKind, MotionType, SpatialTransform, Spline, TransformAxis,
    };
    use crate::test_rng::Rng;

    fn axis(
        name: &str,
        coordinate: Option<&str>,
        a: [f64; 3],
        function: Function,
    ) -> TransformAxis {
        TransformAxis {
            name: name.into(),
            coordinate: coordinate.map(String::from),
            axis: a,
            function,
        }
    }

    const IDENTITY: Function = Function::Linear {
        slope: 1.0,
        intercept: 0.0,
    };
    const ZERO: Function = Function::Constant { value: 0.0 };

    fn coordinate(name: &str) -> Coordinate {
        Coordinate {
            name: name.into(),
            default_value: 0.0,
            range: [-2.0, 2.0],
            clamped: false,
            locked: false,
            motion: MotionType::Rotational,
        }
    }

    fn offset(body: &str, t: [f64; 3], o: [f64; 3]) -> FrameOffset {
        FrameOffset {
            body: body.into(),
            translation_m: t,
            orientation_xyz_rad: o,
        }
    }

    /// gait2392's hip (Z, X, Y about the pelvis offset) with tilted offsets; `left` flips the
    /// adduction and rotation axes as gait2392's left hip does (a left-handed axis set).
    fn hip(left: bool) -> Joint {
        let s = if left { -1.0 } else { 1.0 };
        Joint {
            name: "hip".into(),
            kind: JointKind::Custom,
            parent: offset("pelvis", [-0.07, -0.066, 0.083], [0.1, -0.2, 0.05]),
            child: offset("femur", [0.0, 0.0, 0.0], [0.0, 0.15, 0.0]),
            coordinates: vec![coordinate("flex"), coordinate("add"), coordinate("rot")],
            spatial_transform: Some(SpatialTransform {
                rotations: [
                    axis("rotation1", Some("flex"), [0.0, 0.0, 1.0], IDENTITY),
                    axis("rotation2", Some("add"), [s, 0.0, 0.0], IDENTITY),
                    axis("rotation3", Some("rot"), [0.0, s, 0.0], IDENTITY),
                ],
                translations: [
                    axis("translation1", None, [1.0, 0.0, 0.0], ZERO),
                    axis("translation2", None, [0.0, 1.0, 0.0], ZERO),
                    axis("translation3", None, [0.0, 0.0, 1.0], ZERO),
                ],
            }),
            line: 1,
        }
    }

    /// gait2392's knee: flexion about z, the tibia's x and y translations splines of it.
    fn knee() -> Joint {
        let sx = Spline::natural(
            vec![
                -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344,
            ],
            vec![
                -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227,
            ],
        )
        .unwrap();
        let sy = Spline::natural(
            vec![
                -2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944,
            ],
            vec![
                -0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396,
            ],
        )
        .unwrap();
        Joint {
            name: "knee".into(),
            kind: JointKind::Custom,
            parent: offset("femur", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
            child: offset("tibia", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
            coordinates: vec![coordinate("knee_angle")],
            spatial_transform: Some(SpatialTransform {
                rotations: [
                    axis("rotation1", Some("knee_angle"), [0.0, 0.0, 1.0], IDENTITY),
                    axis("rotation2", None, [0.0, 1.0, 0.0], ZERO),
                    axis("rotation3", None, [1.0, 0.0, 0.0], ZERO),
                ],
                translations: [
                    axis(
                        "translation1",
                        Some("knee_angle"),
                        [1.0, 0.0, 0.0],
                        Function::Spline(sx),
                    ),
                    axis(
                        "translation2",
                        Some("knee_angle"),
                        [0.0, 1.0, 0.0],
                        Function::Spline(sy),
                    ),
                    axis("translation3", None, [0.0, 0.0, 1.0], ZERO),
                ],
            }),
            line: 1,
        }
    }

    /// The value of coordinate `c` of `joint` in `q` (joint coordinates in order).
    fn value_in(joint: &Joint, q: &[f64], c: &str) -> Option<f64> {
        joint
            .coordinates
            .iter()
            .position(|k| k.name == c)
            .map(|j| q[j])
    }

    /// The child offset frame in the ground: `X_g←parent body · P · [R | p]`.
    fn child_frame(joint: &Joint, parent_body: &Isometry3<f64>, q: &[f64]) -> Isometry3<f64> {
        let value_of = |c: &str| value_in(joint, q, c);
        parent_body
            * joint_parent_from_child(joint, &value_of).unwrap()
            * offset_isometry(&joint.child)
    }

    #[test]
    fn generalised_forces_equal_the_virtual_work_of_the_joint_transform() {
        // τ_j = F·∂o/∂q_j + M·∂θ/∂q_j of the joint's own transform by central differences (o the
        // child frame origin, δθ the rotation vector of R(q+h) R(q−h)ᵀ): O(h²) + rounding.
        let mut rng = Rng::new(5);
        let h = 1e-6;
        for joint in [hip(false), hip(true), knee()] {
            for _ in 0..30 {
                let parent_body = rng.pose();
                let q: Vec<f64> = joint
                    .coordinates
                    .iter()
                    .map(|_| rng.uniform(-1.2, 0.15))
                    .collect();
                let (f, m) = (rng.vector(800.0), rng.vector(80.0));
                let value_of = |c: &str| value_in(&joint, &q, c);
                let parent =
                    parent_frame_in_ground(&joint, &parent_body.rotation.to_rotation_matrix());
                let tau = generalised_forces(&joint, &parent, &value_of, &f, &m).unwrap();
                for j in 0..q.len() {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[j] += h;
                    qm[j] -= h;
                    let (xp, xm) = (
                        child_frame(&joint, &parent_body, &qp),
                        child_frame(&joint, &parent_body, &qm),
                    );
                    let d_o = (xp.translation.vector - xm.translation.vector) / (2.0 * h);
                    let d_theta = (xp.rotation * xm.rotation.inverse()).scaled_axis() / (2.0 * h);
                    let expected = f.dot(&d_o) + m.dot(&d_theta);
                    assert!(
                        (tau[j] - expected).abs() < 1e-6 * (f.norm() + m.norm()),
                        "{} q{j}: {} vs {expected}",
                        joint.name,
                        tau[j]
                    );
                }
            }
        }
    }

    #[test]
    fn hip_forces_are_the_moment_on_the_joint_axes() {
        // At zero angles with untilted offsets the axes are the pelvis's z, x, y: τ = (M_z, M_x, M_y).
        let mut joint = hip(false);
        joint.parent.orientation_xyz_rad = [0.0; 3];
        let m = Vector3::new(3.0, -40.0, 7.0);
        let tau = generalised_forces(
            &joint,
            &Rotation3::identity(),
            &|_| Some(0.0),
            &Vector3::new(1e3, 0.0, 0.0),
            &m,
        )
        .unwrap();
        assert_eq!(tau, vec![7.0, 3.0, -40.0]);
        let e = generalised_forces(&joint, &Rotation3::identity(), &|_| None, &m, &m).unwrap_err();
        assert_eq!(
            e.to_string(),
            "joint 'hip' needs coordinate 'flex', which has no value"
        );
    }

    #[test]
    fn coordinate_values_are_recovered_from_the_relative_rotation() {
        let mut rng = Rng::new(9);
        for joint in [hip(false), hip(true)] {
            for _ in 0..50 {
                let q = [
                    rng.uniform(-1.2, 1.2),
                    rng.uniform(-0.7, 0.7),
                    rng.uniform(-1.0, 1.0),
                ];
                let x = child_frame(&joint, &Isometry3::identity(), &q);
                let pf = offset_isometry(&joint.parent).rotation;
                let r = (pf.inverse() * x.rotation).to_rotation_matrix();
                let (values, angles) = coordinate_values(&joint, &r).unwrap();
                for j in 0..3 {
                    assert!((values[j] - q[j]).abs() < 1e-12, "{values:?} vs {q:?}");
                    assert!((angles[j] - q[j]).abs() < 1e-12);
                }
            }
        }
        // The knee follows its flexion only: the other two angles are what it cannot follow.
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), -0.8)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.05);
        let (values, angles) = coordinate_values(&knee(), &r).unwrap();
        assert!(
            (values[0] + 0.8).abs() < 1e-12 && (angles[2] - 0.05).abs() < 1e-12,
            "{angles:?}"
        );
        let mut skew = hip(false);
        if let Some(st) = skew.spatial_transform.as_mut() {
            st.rotations[1].axis = [1.0, 0.0, 0.3];
        }
        assert!(matches!(
            coordinate_values(&skew, &Rotation3::identity()),
            Err(GeneralisedForceError::NotOrthonormal { .. })
        ));
    }
}
