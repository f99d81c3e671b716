//! Where each OpenSim body of a leg sits in genu's segments, and the default scaling.
//!
//! # The map of a body
//! A [`BodyMap`] places a point `p` given in an OpenSim body frame (m) in the SCS of one segment:
//!
//! `p_s = a_s + R (s ⊙ (p − a_b))`
//!
//! with an anchor `a_b` (body frame) that lands on `a_s` (SCS), a rotation `R` from the body
//! axes to the SCS axes and per-axis scale factors `s` (on the body axes). The natural
//! coordinates follow as `n = B⁻¹ p_s` ([`crate::msk::interpolation::natural_point_from_scs`]).
//!
//! # Default for gait2392 ([`BodyMaps::gait2392_default`])
//! gait2392's body frames are X anterior, Y up, Z to the right on both legs, like genu's SCS, so
//! `R = E₃` for every body (the subject's SCS axes are assumed to match the model's body axes in
//! the reference pose). Each segment is scaled by one factor on all three axes (a homothety),
//! the subject's segment length over the generic one measured in the model at its default pose
//! (all coordinates 0), centred on the segment's proximal joint centre:
//!
//! | segment | bodies | anchor (body → SCS) | generic length |
//! | --- | --- | --- | --- |
//! | pelvis | `pelvis` | this side's hip centre → its place in the pelvis SCS ([`PelvisAnchor`]) | distance between the two hip centres |
//! | thigh | `femur` | body origin (hip centre) → `r_P` | hip centre to the tibia origin (knee) |
//! | shank | `tibia` | body origin (knee) → `r_P` | knee to the ankle centre (0.43 m) |
//! | foot | `talus`, `calcn`, `toes` | talus origin (ankle centre) → `r_P`; calcaneus and toes through the subtalar and MTP joints at 0 | ankle centre to the MTP centre |
//!
//! The tibia origin of gait2392 moves a few millimetres with the knee angle (its knee has
//! translations as splines of the angle); genu's knee joint replaces that motion, and the
//! tibia's points ride with the shank from the knee centre `r_P`.

use nalgebra::{Matrix3, Vector3};

use super::{MuscleError, SEGMENTS};
use crate::Side;
use crate::io::osim::Model;
use crate::io::osim::kinematics::joint_parent_from_child;

/// A body's place in a segment's SCS (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMap {
    /// The segment: 0 pelvis, 1 thigh, 2 shank, 3 foot.
    pub segment: usize,
    /// `R`: body axes → SCS axes.
    pub rotation: Matrix3<f64>,
    /// `a_b`: the anchor in the body frame (m).
    pub body_anchor_m: Vector3<f64>,
    /// `a_s`: where the anchor is in the SCS (m, from `r_P`).
    pub scs_anchor_m: Vector3<f64>,
    /// `s`: scale factors along the body axes.
    pub scale: Vector3<f64>,
}

impl BodyMap {
    /// A map that scales by `scale` about the body origin, placed at the SCS origin.
    pub fn homothety(segment: usize, scale: f64) -> Self {
        Self {
            segment,
            rotation: Matrix3::identity(),
            body_anchor_m: Vector3::zeros(),
            scs_anchor_m: Vector3::zeros(),
            scale: Vector3::repeat(scale),
        }
    }

    /// A point of the body in the SCS (m): `a_s + R (s ⊙ (p − a_b))`.
    pub fn point_to_scs_m(&self, p_body_m: &Vector3<f64>) -> Vector3<f64> {
        self.scs_anchor_m + self.direction_to_scs(&(p_body_m - self.body_anchor_m))
    }

    /// A displacement of the body in the SCS: `R (s ⊙ d)` (the derivative of a moving point).
    pub fn direction_to_scs(&self, d_body: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * self.scale.component_mul(d_body)
    }

    fn check(&self, body: &str) -> Result<(), MuscleError> {
        let bad = |reason: &str| MuscleError::BadScaling {
            body: body.to_string(),
            reason: reason.to_string(),
        };
        if self.segment >= SEGMENTS {
            return Err(bad("segment index is not 0–3"));
        }
        if !self.scale.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(bad("scale factors must be positive and finite"));
        }
        let finite = self
            .rotation
            .iter()
            .chain(self.body_anchor_m.iter())
            .chain(self.scs_anchor_m.iter())
            .all(|x| x.is_finite());
        if !finite {
            return Err(bad("rotation or anchors are not finite"));
        }
        Ok(())
    }
}

/// The subject's segment lengths (m), `L` of [`crate::msk::SegmentParameters`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentLengths {
    /// Hip centre to knee centre.
    pub thigh_m: f64,
    /// Knee centre to ankle centre.
    pub shank_m: f64,
    /// Ankle centre to the metatarsal (MTP) point.
    pub foot_m: f64,
}

/// How the pelvis body lands in the pelvis SCS: this side's hip centre in the pelvis SCS, and
/// the subject's distance between the two hip centres (the pelvis scale reference).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PelvisAnchor {
    /// This side's hip centre in the pelvis SCS (m, from the pelvis `r_P`).
    pub hip_centre_scs_m: Vector3<f64>,
    /// Distance between the subject's hip centres (m).
    pub inter_hip_m: f64,
}

impl SegmentLengths {
    /// The lengths of the thigh, shank and foot parameters (pelvis, thigh, shank, foot order).
    pub fn from_params(params: &[crate::msk::SegmentParameters; SEGMENTS]) -> Self {
        Self {
            thigh_m: params[1].length_m(),
            shank_m: params[2].length_m(),
            foot_m: params[3].length_m(),
        }
    }
}

impl PelvisAnchor {
    /// From the pelvis coordinates and the two hip centres (lab frame, m) in the same
    /// configuration: `hip_m` (this side) expressed in the pelvis SCS, and `|hip − other|`.
    pub fn from_pelvis(
        pelvis: &crate::msk::Q,
        hip_m: &Vector3<f64>,
        other_hip_m: &Vector3<f64>,
    ) -> Result<Self, MuscleError> {
        let frame = pelvis.frame()?;
        Ok(Self {
            hip_centre_scs_m: frame.inverse_transform_point(&(*hip_m).into()).coords,
            inter_hip_m: (hip_m - other_hip_m).norm(),
        })
    }
}

/// Body name → map, for one leg and the pelvis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BodyMaps {
    maps: Vec<(String, BodyMap)>,
}

impl BodyMaps {
    /// No maps.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds or replaces the map of `body`, after checking it.
    pub fn insert(&mut self, body: impl Into<String>, map: BodyMap) -> Result<(), MuscleError> {
        let body = body.into();
        map.check(&body)?;
        self.maps.retain(|(b, _)| *b != body);
        self.maps.push((body, map));
        Ok(())
    }

    /// The map of `body`.
    pub fn get(&self, body: &str) -> Option<&BodyMap> {
        self.maps.iter().find(|(b, _)| b == body).map(|(_, m)| m)
    }

    /// The documented default for gait2392-like models (module docs).
    pub fn gait2392_default(
        model: &Model,
        side: Side,
        lengths: &SegmentLengths,
        pelvis: &PelvisAnchor,
    ) -> Result<Self, MuscleError> {
        let sfx = side.osim_suffix();
        let zero = |_: &str| Some(0.0);
        let joint_x = |name: &str| {
            let j = model
                .joints
                .iter()
                .find(|j| j.name == name)
                .ok_or_else(|| MuscleError::MissingModelPart {
                    what: "joint",
                    name: name.to_string(),
                })?;
            joint_parent_from_child(j, &zero).map_err(|e| MuscleError::BadScaling {
                body: j.child.body.clone(),
                reason: e.to_string(),
            })
        };
        let hip = joint_x(&format!("hip{sfx}"))?.translation.vector;
        let other = joint_x(&format!("hip{}", side.opposite().osim_suffix()))?
            .translation
            .vector;
        let knee = joint_x(&format!("knee{sfx}"))?.translation.vector;
        let ankle = joint_x(&format!("ankle{sfx}"))?.translation.vector;
        let talus_calcn = joint_x(&format!("subtalar{sfx}"))?;
        let talus_toes = talus_calcn * joint_x(&format!("mtp{sfx}"))?;
        let ratio = |subject: f64, generic: f64, body: &str| {
            let r = subject / generic;
            if r.is_finite() && r > 0.0 {
                Ok(r)
            } else {
                Err(MuscleError::BadScaling {
                    body: body.to_string(),
                    reason: format!("subject length {subject} m over generic {generic} m"),
                })
            }
        };
        let mut maps = Self::new();
        let s_pelvis = ratio(pelvis.inter_hip_m, (hip - other).norm(), "pelvis")?;
        maps.insert(
            "pelvis",
            BodyMap {
                segment: 0,
                rotation: Matrix3::identity(),
                body_anchor_m: hip,
                scs_anchor_m: pelvis.hip_centre_scs_m,
                scale: Vector3::repeat(s_pelvis),
            },
        )?;
        let femur = format!("femur{sfx}");
        maps.insert(
            &femur,
            BodyMap::homothety(1, ratio(lengths.thigh_m, knee.norm(), &femur)?),
        )?;
        let tibia = format!("tibia{sfx}");
        maps.insert(
            &tibia,
            BodyMap::homothety(2, ratio(lengths.shank_m, ankle.norm(), &tibia)?),
        )?;
        let talus = format!("talus{sfx}");
        let s_foot = ratio(lengths.foot_m, talus_toes.translation.vector.norm(), &talus)?;
        maps.insert(&talus, BodyMap::homothety(3, s_foot))?;
        for (body, x) in [("calcn", talus_calcn), ("toes", talus_toes)] {
            maps.insert(
                format!("{body}{sfx}"),
                BodyMap {
                    segment: 3,
                    rotation: *x.rotation.to_rotation_matrix().matrix(),
                    body_anchor_m: Vector3::zeros(),
                    scs_anchor_m: x.translation.vector * s_foot,
                    scale: Vector3::repeat(s_foot),
                },
            )?;
        }
        Ok(maps)
    }
}

/// The leg's bodies in gait2392 (a muscle with a point on one of them belongs to the leg).
pub fn leg_bodies(side: Side) -> [String; 5] {
    let sfx = side.osim_suffix();
    ["femur", "tibia", "talus", "calcn", "toes"].map(|b| format!("{b}{sfx}"))
}
