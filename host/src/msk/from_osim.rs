//! Path (b) of the personalisation: a leg's [`ReferencePose`] from an OpenSim model and its
//! marker set, in the model's default pose.
//!
//! The body frames are placed in the ground at the coordinates' default values
//! ([`crate::io::osim::kinematics::default_pose`]); the model markers follow their bodies. In
//! OpenSim's frames (X anterior, Y up, Z to the right in the default pose of gait2392 and DM) the
//! segments are ([`SegmentGeometry`], `v = r_P − r_D`):
//!
//! | segment | `r_P` | `r_D` | `w` | `u` |
//! | --- | --- | --- | --- | --- |
//! | pelvis | lumbar joint centre | midpoint of the hip centres | left → right hip centre | `v × w` |
//! | thigh | hip centre | knee centre | knee flexion axis | `v × w` |
//! | shank | knee centre | ankle centre | knee flexion axis | `v × w` |
//! | foot | ankle centre | toe point | ankle axis | talus X ⟂ `w` |
//!
//! - A **joint centre** is the origin of the joint's child frame in the ground: the hip centre is
//!   the femur's hip frame (femur origin in gait2392 and DM), the knee centre the tibia's knee
//!   frame (tibia origin), the ankle centre the talus's ankle frame (talus origin), the toe point
//!   the toes' MTP frame (toes origin, between the metatarsal heads). The child frame is taken
//!   rather than the parent one because a knee's translations (gait2392's splines of the knee
//!   angle, DM's six degrees of freedom) put the tibia away from the femoral frame origin.
//! - The **lumbar joint centre** is the child-frame origin of the joint between the pelvis and
//!   the other body on it that is not a femur (gait2392 `back`, DM `pelvis_torso`); without one,
//!   the pelvis origin.
//! - An **axis** is the first rotation of the joint's SpatialTransform that a coordinate drives:
//!   in OpenSim's CustomJoint it is fixed in the parent offset frame (knee: gait2392
//!   `knee_angle_r`, DM `knee_flex_r`, both about the femoral z; ankle: Delp's talocrural axis of
//!   `ankle_angle_r`, in the tibia). Axes (and the pelvis `w`) are made to point to the subject's
//!   right (positive along the pelvis body's Z axis): lateral for a right leg, medial for a left
//!   one, as [`super::reference`] asks.
//! - `u`: perpendicular to `v` and `w` (Dumas & Chèze 2007) for the pelvis, thigh and shank,
//!   anterior since `v` is proximal and `w` to the right. For the foot, whose `v` runs along the
//!   foot, `u = v × w` would point upwards; its `u` is instead the talus body's X axis (anterior)
//!   made perpendicular to the ankle axis.
//! - **Markers** of a segment: those on its main body (pelvis, femur, tibia, talus) and on the
//!   bodies fixed to it (joints without free coordinates) that are not on the next segment; the
//!   foot also takes the bodies that move on the talus (calcaneus, toes), since genu's foot is one
//!   rigid body. The patella, which moves on the femur with the knee (DM's `pf_r`), is left out,
//!   as are the pelvis's other bodies and the markers on the ground, the trunk, the arms and
//!   the other leg. Their labels are the marker
//!   names: rename them to the trial's first ([`crate::io::osim::markers::MarkerSet::matched_to`]).

use nalgebra::Vector3;

use super::reference::{ReferencePose, SegmentGeometry, SegmentKind};
use crate::Side;
use crate::io::osim::kinematics::{BodyPoses, KinematicsError, default_pose};
use crate::io::osim::markers::MarkerSet;
use crate::io::osim::{Function, Joint, Model};

/// Why a model and marker set gave no reference pose.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FromOsimError {
    /// The body frames could not be placed.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// A body the leg needs is not in the model, or not connected to the ground.
    #[error("{model}: no body '{body}' connected to the ground ({why})")]
    MissingBody {
        /// The model's file.
        model: String,
        /// The body.
        body: String,
        /// What it was needed for.
        why: String,
    },
    /// No joint has the body as its child.
    #[error("{model}: no joint has body '{body}' as its child (the {what})")]
    MissingJoint {
        /// The model's file.
        model: String,
        /// The child body.
        body: String,
        /// Which joint was looked for ("hip", "knee", …).
        what: &'static str,
    },
    /// A joint has no rotation driven by a coordinate.
    #[error("{model}: joint '{joint}' has no rotation driven by a coordinate (the {what} axis)")]
    NoAxis {
        /// The model's file.
        model: String,
        /// The joint.
        joint: String,
        /// "knee" or "ankle".
        what: &'static str,
    },
    /// Two points that must differ coincide, or an axis is parallel to the segment.
    #[error("{model}: degenerate {segment:?} segment: {why}")]
    Degenerate {
        /// The model's file.
        model: String,
        /// The segment.
        segment: SegmentKind,
        /// What coincided.
        why: String,
    },
    /// A marker is fixed to a body the model does not have.
    #[error("{markers}: marker '{marker}' is on body '{body}', which {model} does not have")]
    MarkerBody {
        /// The marker set's file.
        markers: String,
        /// The marker.
        marker: String,
        /// Its body.
        body: String,
        /// The model's file.
        model: String,
    },
}

/// The body names of one leg in a model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LegBodies {
    /// The leg.
    pub side: Side,
    /// The pelvis.
    pub pelvis: String,
    /// The thigh's main body.
    pub femur: String,
    /// The shank's main body.
    pub tibia: String,
    /// The foot's main body (its ankle joint's child).
    pub talus: String,
    /// The body whose joint gives the toe point.
    pub toes: String,
}

impl LegBodies {
    /// OpenSim's usual names (gait2392, DM, Rajagopal): `pelvis`, `femur_r`, `tibia_r`,
    /// `talus_r`, `toes_r` (`_l` on the left).
    pub fn opensim(side: Side) -> Self {
        let s = side.osim_suffix();
        Self {
            side,
            pelvis: "pelvis".into(),
            femur: format!("femur{s}"),
            tibia: format!("tibia{s}"),
            talus: format!("talus{s}"),
            toes: format!("toes{s}"),
        }
    }
}

/// The joint centres and axes of a leg in the ground (m; axes unit, to the subject's right).
#[derive(Debug, Clone, PartialEq)]
pub struct LegLandmarks {
    /// Lumbar joint centre (or the pelvis origin, module docs).
    pub lumbar_m: Vector3<f64>,
    /// This leg's hip centre.
    pub hip_m: Vector3<f64>,
    /// The other leg's hip centre, when the model has one.
    pub other_hip_m: Option<Vector3<f64>>,
    /// Knee centre.
    pub knee_m: Vector3<f64>,
    /// Ankle centre.
    pub ankle_m: Vector3<f64>,
    /// Toe point (MTP joint centre).
    pub toe_m: Vector3<f64>,
    /// Knee flexion axis.
    pub knee_axis: Vector3<f64>,
    /// Ankle (talocrural) axis.
    pub ankle_axis: Vector3<f64>,
    /// The subject's right: the pelvis body's Z axis in the ground.
    pub right: Vector3<f64>,
    /// The foot's anterior direction: the talus body's X axis in the ground.
    pub foot_anterior: Vector3<f64>,
}

fn model_name(model: &Model) -> String {
    model.source.display().to_string()
}

/// The joint whose child is `body`.
fn joint_to<'m>(
    model: &'m Model,
    body: &str,
    what: &'static str,
) -> Result<&'m Joint, FromOsimError> {
    model
        .joints
        .iter()
        .find(|j| j.child.body == body)
        .ok_or_else(|| FromOsimError::MissingJoint {
            model: model_name(model),
            body: body.to_string(),
            what,
        })
}

/// Origin of the joint's child frame in the ground.
fn child_origin(
    model: &Model,
    poses: &BodyPoses,
    joint: &Joint,
    why: &str,
) -> Result<Vector3<f64>, FromOsimError> {
    poses
        .ground_from_frame(&joint.child)
        .map(|x| x.translation.vector)
        .ok_or_else(|| FromOsimError::MissingBody {
            model: model_name(model),
            body: joint.child.body.clone(),
            why: why.to_string(),
        })
}

/// The first coordinate-driven rotation axis of `joint`, in the ground, pointing along `right`.
fn joint_axis(
    model: &Model,
    poses: &BodyPoses,
    joint: &Joint,
    right: &Vector3<f64>,
    what: &'static str,
) -> Result<Vector3<f64>, FromOsimError> {
    let no_axis = || FromOsimError::NoAxis {
        model: model_name(model),
        joint: joint.name.clone(),
        what,
    };
    let st = joint.spatial_transform.as_ref().ok_or_else(no_axis)?;
    let axis = st
        .rotations
        .iter()
        .find(|a| a.coordinate.is_some() && !matches!(a.function, Function::Constant { .. }))
        .ok_or_else(no_axis)?;
    let parent =
        poses
            .ground_from_frame(&joint.parent)
            .ok_or_else(|| FromOsimError::MissingBody {
                model: model_name(model),
                body: joint.parent.body.clone(),
                why: format!("parent of joint '{}'", joint.name),
            })?;
    let a = parent.rotation * Vector3::from(axis.axis);
    let a = a.try_normalize(1e-12).ok_or_else(no_axis)?;
    Ok(if a.dot(right) < 0.0 { -a } else { a })
}

/// The joint centres and axes of `leg` in `poses` (module docs).
pub fn leg_landmarks(
    model: &Model,
    poses: &BodyPoses,
    leg: &LegBodies,
) -> Result<LegLandmarks, FromOsimError> {
    let body_pose = |body: &str, why: &str| {
        poses
            .ground_from_body(body)
            .ok_or_else(|| FromOsimError::MissingBody {
                model: model_name(model),
                body: body.to_string(),
                why: why.to_string(),
            })
    };
    let pelvis = body_pose(&leg.pelvis, "the pelvis")?;
    let right = pelvis.rotation * Vector3::z();
    let talus = body_pose(&leg.talus, "the foot")?;
    let foot_anterior = talus.rotation * Vector3::x();

    let hip = joint_to(model, &leg.femur, "hip")?;
    let knee = joint_to(model, &leg.tibia, "knee")?;
    let ankle = joint_to(model, &leg.talus, "ankle")?;
    let mtp = joint_to(model, &leg.toes, "toe joint")?;
    let other_femur = LegBodies::opensim(leg.side.opposite()).femur;
    let other_hip = model
        .joints
        .iter()
        .find(|j| j.parent.body == leg.pelvis && j.child.body == other_femur);
    let other_hip_m = match other_hip {
        Some(j) => Some(child_origin(model, poses, j, "the other hip")?),
        None => None,
    };
    let lumbar = model.joints.iter().find(|j| {
        j.parent.body == leg.pelvis
            && j.child.body != leg.femur
            && j.child.body != other_femur
            && !j.child.body.to_ascii_lowercase().contains("femur")
    });
    let lumbar_m = match lumbar {
        Some(j) => child_origin(model, poses, j, "the lumbar joint")?,
        None => pelvis.translation.vector,
    };
    Ok(LegLandmarks {
        lumbar_m,
        hip_m: child_origin(model, poses, hip, "the hip")?,
        other_hip_m,
        knee_m: child_origin(model, poses, knee, "the knee")?,
        ankle_m: child_origin(model, poses, ankle, "the ankle")?,
        toe_m: child_origin(model, poses, mtp, "the toe point")?,
        knee_axis: joint_axis(model, poses, knee, &right, "knee")?,
        ankle_axis: joint_axis(model, poses, ankle, &right, "ankle")?,
        right,
        foot_anterior,
    })
}

/// Which segment's markers a body carries (module docs), if any: also which segment a load
/// applied to the body acts on (an ExternalLoads force on `calcn_r` acts on the right foot).
pub fn segment_of(model: &Model, leg: &LegBodies, body: &str) -> Option<SegmentKind> {
    if body == leg.pelvis {
        return Some(SegmentKind::Pelvis);
    }
    let mains = [
        (leg.femur.as_str(), SegmentKind::Thigh),
        (leg.tibia.as_str(), SegmentKind::Shank),
        (leg.talus.as_str(), SegmentKind::Foot),
    ];
    let mut b = body.to_string();
    // Whether a joint on the way up has a free coordinate (the body moves on the segment).
    let mut moves = false;
    // At most one step per joint: a chain longer than that is a loop.
    for _ in 0..=model.joints.len() {
        if let Some((_, kind)) = mains.iter().find(|(m, _)| *m == b) {
            // The foot is rigid in genu's model: calcaneus and toes belong to it anyway.
            return (!moves || *kind == SegmentKind::Foot).then_some(*kind);
        }
        if b == leg.pelvis {
            return None;
        }
        let joint = model.joints.iter().find(|j| j.child.body == b)?;
        moves |= joint.coordinates.iter().any(|c| !c.locked);
        b = joint.parent.body.clone();
    }
    None
}

/// `u` and `w` of a segment from `v` and `w` (`u = v × w`, normalised).
fn u_perpendicular(
    model: &Model,
    kind: SegmentKind,
    proximal_m: Vector3<f64>,
    distal_m: Vector3<f64>,
    w: Vector3<f64>,
) -> Result<Vector3<f64>, FromOsimError> {
    (proximal_m - distal_m)
        .cross(&w)
        .try_normalize(1e-9)
        .ok_or_else(|| FromOsimError::Degenerate {
            model: model_name(model),
            segment: kind,
            why: "its endpoints coincide or its axis is along the segment".into(),
        })
}

/// The reference pose of the `side` leg of `model` with OpenSim's usual body names
/// ([`LegBodies::opensim`]).
pub fn from_osim(
    model: &Model,
    markers: &MarkerSet,
    side: Side,
) -> Result<ReferencePose, FromOsimError> {
    from_osim_bodies(model, markers, &LegBodies::opensim(side))
}

/// The reference pose of the leg named by `leg` (module docs).
pub fn from_osim_bodies(
    model: &Model,
    markers: &MarkerSet,
    leg: &LegBodies,
) -> Result<ReferencePose, FromOsimError> {
    let poses = default_pose(model)?;
    let lm = leg_landmarks(model, &poses, leg)?;

    let pelvis_distal = lm.other_hip_m.map_or(lm.hip_m, |o| 0.5 * (lm.hip_m + o));
    let pelvis_w = lm
        .other_hip_m
        .and_then(|o| {
            let d = match leg.side {
                Side::Right => lm.hip_m - o,
                Side::Left => o - lm.hip_m,
            };
            d.try_normalize(1e-9)
        })
        .unwrap_or(lm.right);
    let foot_u = (lm.foot_anterior - lm.foot_anterior.dot(&lm.ankle_axis) * lm.ankle_axis)
        .try_normalize(1e-9)
        .ok_or_else(|| FromOsimError::Degenerate {
            model: model_name(model),
            segment: SegmentKind::Foot,
            why: "the ankle axis is along the talus X axis".into(),
        })?;

    let ends = [
        (SegmentKind::Pelvis, lm.lumbar_m, pelvis_distal, pelvis_w),
        (SegmentKind::Thigh, lm.hip_m, lm.knee_m, lm.knee_axis),
        (SegmentKind::Shank, lm.knee_m, lm.ankle_m, lm.knee_axis),
        (SegmentKind::Foot, lm.ankle_m, lm.toe_m, lm.ankle_axis),
    ];
    let mut segments = Vec::with_capacity(4);
    for (kind, proximal_m, distal_m, w) in ends {
        if (proximal_m - distal_m).norm() < 1e-6 {
            return Err(FromOsimError::Degenerate {
                model: model_name(model),
                segment: kind,
                why: "its endpoints coincide".into(),
            });
        }
        let u = if kind == SegmentKind::Foot {
            foot_u
        } else {
            u_perpendicular(model, kind, proximal_m, distal_m, w)?
        };
        segments.push(SegmentGeometry {
            kind,
            proximal_m,
            distal_m,
            u,
            w,
            markers: Vec::new(),
        });
    }
    for m in &markers.markers {
        if m.body != model.ground && model.body(&m.body).is_err() {
            return Err(FromOsimError::MarkerBody {
                markers: markers.source.display().to_string(),
                marker: m.name.clone(),
                body: m.body.clone(),
                model: model_name(model),
            });
        }
        let Some(kind) = segment_of(model, leg, &m.body) else {
            continue;
        };
        let Some(p) = poses.point_m(&m.body, m.location_m) else {
            continue;
        };
        if let Some(s) = segments.iter_mut().find(|s| s.kind == kind) {
            s.markers.push((m.name.clone(), p));
        }
    }
    let file = |p: &std::path::Path| {
        p.file_name().map_or_else(
            || p.display().to_string(),
            |f| f.to_string_lossy().into_owned(),
        )
    };
    Ok(ReferencePose {
        side: leg.side,
        segments,
        source: format!(
            "{} default pose, markers of {}",
            file(&model.source),
            file(&markers.source)
        ),
    })
}

#[cfg(test)]
mod tests;
