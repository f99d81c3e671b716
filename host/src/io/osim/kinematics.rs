//! Forward kinematics of a model: where every body frame is in the ground for given coordinate
//! values (or the coordinates' default values).
//!
//! Starting from the ground (identity), each joint places its child body from its parent body:
//! `X_ground←child = X_ground←parent · X_parent←child`, with `X_parent←child = P · [R | p] · C⁻¹`
//! (parent offset `P`, the joint's own motion `[R | p]`, child offset `C`). A `WeldJoint` has no
//! motion (`P · C⁻¹`). Other joint classes are refused: the models genu reads (gait2392, DM,
//! Lenhart) use only these two.
//!
//! # A CustomJoint ([`joint_parent_from_child`])
//! OpenSim's CustomJoint (Simbody's function-based mobilizer) moves the child offset frame C
//! relative to the parent offset frame P by its SpatialTransform:
//! - the three rotations, in order, each by `function(coordinate)` rad about its unit axis as
//!   rotated by the previous ones (a body-fixed sequence): `R = R1 · R2 · R3`;
//! - then the translations `p = Σ function_i(coordinate_i) · axis_i`, along axes fixed in P.
//!
//! With the offsets (P in the parent body, C in the child body), `X_parent←child = P · [R | p] ·
//! C⁻¹` maps child-body points into the parent body ([`offset_isometry`] gives P and C).
//!
//! Joints are applied in whatever order makes their parent known first, so the file order does not
//! matter. A body that is the child of two joints (a closed loop) is an error; a body no joint
//! connects to the ground has no pose ([`BodyPoses::ground_from_body`] returns `None`).

use nalgebra::{Isometry3, Point3, Rotation3, Unit, UnitQuaternion, Vector3};

use super::frame::{isometry, rows_to_matrix};
use super::{FrameOffset, Joint, JointKind, Model, TransformAxis};

/// Why a joint could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointError {
    /// The joint has no SpatialTransform (it is not a CustomJoint).
    #[error("joint `{joint}` is not a CustomJoint (no SpatialTransform)")]
    NotCustom {
        /// The joint.
        joint: String,
    },
    /// A transform axis needs a coordinate without a value.
    #[error("joint `{joint}` needs coordinate `{coordinate}`, which has no value")]
    MissingCoordinate {
        /// The joint.
        joint: String,
        /// The coordinate.
        coordinate: String,
    },
    /// A transform axis that moves has a zero or non-finite direction.
    #[error("joint `{joint}`: {axis} has no direction ({direction:?})")]
    BadAxis {
        /// The joint.
        joint: String,
        /// `rotation1` … `translation3`.
        axis: String,
        /// The axis as written.
        direction: [f64; 3],
    },
}

/// The rigid transform of an offset frame: frame coordinates → body coordinates.
pub fn offset_isometry(offset: &FrameOffset) -> Isometry3<f64> {
    isometry(
        rows_to_matrix(&offset.rotation()),
        Vector3::from(offset.translation_m),
    )
}

/// `X_parent←child` of a CustomJoint (module docs) at the coordinate values `value_of(name)`
/// (SI: rad, m).
pub fn joint_parent_from_child(
    joint: &Joint,
    value_of: &dyn Fn(&str) -> Option<f64>,
) -> Result<Isometry3<f64>, JointError> {
    let st = joint
        .spatial_transform
        .as_ref()
        .ok_or_else(|| JointError::NotCustom {
            joint: joint.name.clone(),
        })?;
    let mut rotation = Rotation3::identity();
    for axis in &st.rotations {
        if let Some((direction, angle)) = axis_motion(joint, axis, value_of)? {
            rotation *= Rotation3::from_axis_angle(&direction, angle);
        }
    }
    let mut p = Vector3::zeros();
    for axis in &st.translations {
        if let Some((direction, length)) = axis_motion(joint, axis, value_of)? {
            p += direction.into_inner() * length;
        }
    }
    let x_joint = Isometry3::from_parts(p.into(), UnitQuaternion::from_rotation_matrix(&rotation));
    Ok(offset_isometry(&joint.parent) * x_joint * offset_isometry(&joint.child).inverse())
}

/// A transform axis's unit direction and displacement (rad or m).
type AxisMotion = Option<(Unit<Vector3<f64>>, f64)>;

/// The unit axis and displacement of one transform axis, or `None` when it stays at zero.
fn axis_motion(
    joint: &Joint,
    axis: &TransformAxis,
    value_of: &dyn Fn(&str) -> Option<f64>,
) -> Result<AxisMotion, JointError> {
    let x = match &axis.coordinate {
        Some(c) => value_of(c).ok_or_else(|| JointError::MissingCoordinate {
            joint: joint.name.clone(),
            coordinate: c.clone(),
        })?,
        None => 0.0,
    };
    let amount = axis.function.value(x);
    if amount == 0.0 {
        return Ok(None);
    }
    let v = Vector3::from(axis.axis);
    let norm = v.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(JointError::BadAxis {
            joint: joint.name.clone(),
            axis: axis.name.clone(),
            direction: axis.axis,
        });
    }
    Ok(Some((Unit::new_unchecked(v / norm), amount)))
}

/// Why the body poses could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// A joint could not be evaluated.
    #[error("{model}: joint '{joint}': {message}")]
    Joint {
        /// The model's file.
        model: String,
        /// The joint.
        joint: String,
        /// Why.
        message: String,
    },
    /// A body is the child of two joints.
    #[error(
        "{model}: body '{body}' is the child of joints '{first}' and '{second}' (a closed loop)"
    )]
    Loop {
        /// The model's file.
        model: String,
        /// The body.
        body: String,
        /// The first joint.
        first: String,
        /// The second joint.
        second: String,
    },
}

/// Every body frame reachable from the ground, as the rigid transform body → ground.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPoses {
    /// Name of the ground frame.
    pub ground: String,
    /// (body, `X_ground←body`), ground first, then in the order the joints placed them.
    pub poses: Vec<(String, Isometry3<f64>)>,
}

impl BodyPoses {
    /// `X_ground←body` (maps body-frame points into the ground), or `None` when `body` is not
    /// connected to the ground.
    pub fn ground_from_body(&self, body: &str) -> Option<Isometry3<f64>> {
        self.poses.iter().find(|(b, _)| b == body).map(|(_, x)| *x)
    }

    /// A point given in `body`'s frame (m), in the ground (m).
    pub fn point_m(&self, body: &str, p_body_m: [f64; 3]) -> Option<Vector3<f64>> {
        self.ground_from_body(body)
            .map(|x| (x * Point3::from(p_body_m)).coords)
    }

    /// `X_ground←frame` of an offset frame fixed to a body.
    pub fn ground_from_frame(&self, frame: &FrameOffset) -> Option<Isometry3<f64>> {
        self.ground_from_body(&frame.body)
            .map(|x| x * offset_isometry(frame))
    }
}

/// Body poses with the coordinates at `value_of(name)` (SI: rad, m); a coordinate for which it
/// returns `None` takes its default value.
pub fn body_poses(
    model: &Model,
    value_of: &dyn Fn(&str) -> Option<f64>,
) -> Result<BodyPoses, KinematicsError> {
    let model_name = model.source.display().to_string();
    let joint_error = |joint: &str, message: String| KinematicsError::Joint {
        model: model_name.clone(),
        joint: joint.to_string(),
        message,
    };
    // Duplicate children first: they would make the result depend on the joint order.
    for (i, j) in model.joints.iter().enumerate() {
        if let Some(other) = model.joints[..i]
            .iter()
            .find(|o| o.child.body == j.child.body)
        {
            return Err(KinematicsError::Loop {
                model: model_name.clone(),
                body: j.child.body.clone(),
                first: other.name.clone(),
                second: j.name.clone(),
            });
        }
    }
    let value = |name: &str| {
        value_of(name).or_else(|| model.coordinate(name).ok().map(|(_, c)| c.default_value))
    };
    let mut poses: Vec<(String, Isometry3<f64>)> =
        vec![(model.ground.clone(), Isometry3::identity())];
    let mut placed = vec![false; model.joints.len()];
    loop {
        let mut progress = false;
        for (k, joint) in model.joints.iter().enumerate() {
            if placed[k] {
                continue;
            }
            let Some(parent) = poses
                .iter()
                .find(|(b, _)| *b == joint.parent.body)
                .map(|(_, x)| *x)
            else {
                continue;
            };
            let parent_from_child = match &joint.kind {
                JointKind::Custom => joint_parent_from_child(joint, &value)
                    .map_err(|e| joint_error(&joint.name, e.to_string()))?,
                JointKind::Weld => {
                    offset_isometry(&joint.parent) * offset_isometry(&joint.child).inverse()
                }
                other => {
                    return Err(joint_error(
                        &joint.name,
                        format!(
                            "{other:?} joints are not supported (genu places CustomJoint and \
                             WeldJoint bodies)"
                        ),
                    ));
                }
            };
            poses.push((joint.child.body.clone(), parent * parent_from_child));
            placed[k] = true;
            progress = true;
        }
        if !progress {
            break;
        }
    }
    Ok(BodyPoses {
        ground: model.ground.clone(),
        poses,
    })
}

/// Body poses with every coordinate at its default value.
pub fn default_pose(model: &Model) -> Result<BodyPoses, KinematicsError> {
    body_poses(model, &|_| None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data_or_skip;
    use crate::io::osim::read;

    /// Chains of translations only: a point's ground position is the sum of the offsets.
    #[test]
    fn gait2392_default_pose_places_every_body_and_joint_centres_coincide() {
        let path = data_or_skip!("gait2392/gait2392_thelen2003muscle.osim");
        let model = read(&path).unwrap();
        let poses = default_pose(&model).unwrap();
        assert_eq!(poses.poses.len(), model.bodies.len() + 1);
        for j in &model.joints {
            // At any coordinate values the parent and child frames of a joint differ only by the
            // joint's own motion; with rotations only (hip), their origins coincide.
            let p = poses.ground_from_frame(&j.parent).unwrap();
            let c = poses.ground_from_frame(&j.child).unwrap();
            let st = j.spatial_transform.as_ref().unwrap();
            let translates = st
                .translations
                .iter()
                .any(|a| a.function.value(0.0) != 0.0 || a.coordinate.is_some());
            if !translates {
                let d = (p.translation.vector - c.translation.vector).norm();
                assert!(d < 1e-12, "{}: {d}", j.name);
            }
        }
    }

    #[test]
    fn coordinates_move_the_bodies_downstream_only() {
        let path = data_or_skip!("gait2392/gait2392_thelen2003muscle.osim");
        let model = read(&path).unwrap();
        let rest = default_pose(&model).unwrap();
        let flexed = body_poses(&model, &|c| (c == "knee_angle_r").then_some(-1.0)).unwrap();
        for body in ["pelvis", "femur_r", "femur_l", "tibia_l", "torso"] {
            assert_eq!(
                rest.ground_from_body(body),
                flexed.ground_from_body(body),
                "{body}"
            );
        }
        let (a, b) = (
            rest.ground_from_body("tibia_r").unwrap(),
            flexed.ground_from_body("tibia_r").unwrap(),
        );
        let angle = (a.rotation.inverse() * b.rotation).angle();
        assert!((angle - 1.0).abs() < 1e-9, "{angle}");
    }

    #[test]
    fn loops_and_unsupported_joints_are_errors() {
        let path = data_or_skip!("gait2392/gait2392_thelen2003muscle.osim");
        let model = read(&path).unwrap();
        let mut looped = model.clone();
        let mut extra = looped.joint("knee_r").unwrap().clone();
        extra.name = "second_knee".into();
        looped.joints.push(extra);
        let e = default_pose(&looped).unwrap_err().to_string();
        assert!(
            e.contains("tibia_r") && e.contains("knee_r") && e.contains("second_knee"),
            "{e}"
        );
        let mut ball = model.clone();
        ball.joints[1].kind = JointKind::Ball;
        let e = default_pose(&ball).unwrap_err().to_string();
        assert!(e.contains("hip_r") && e.contains("Ball"), "{e}");
    }
}
