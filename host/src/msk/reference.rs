//! A subject's lower limb in one reference configuration: what both ways of personalising the
//! model produce, and what the multibody model is built from.
//!
//! - **Path (a), markers alone** (JW, no static trial): joint centres and axes from functional
//!   methods and regressions ([`super::joint_centre`]) at a chosen frame of the trial.
//! - **Path (b), an OpenSim model with its marker set** (DM, gait2392 + subject01): body frames,
//!   joint centres and the model's markers, placed in one default pose.
//!
//! Either way the result is a [`ReferencePose`]: for each segment, its endpoints, its `u` and
//! `w` axes and its markers, all in **one common frame** (the lab frame of the reference frame,
//! or the model's ground frame in its default pose). The segment parameters (`L, α, β, γ`) and the
//! natural coordinates of every marker follow from it, so nothing downstream knows which path
//! was taken.
//!
//! # Conventions
//! Segments are ordered proximal to distal: pelvis, thigh, shank, foot (one leg). For every
//! segment `u` is the anterior axis of its SCS and `w` the lateral one for a right leg (medial
//! for a left leg, since `w = X × Y` of a right-handed SCS points to the right), `r_P` the
//! proximal and `r_D` the distal endpoint, in metres (see [`super`] for the natural
//! coordinates):
//!
//! | segment | `r_P` | `r_D` | `u` | `w` |
//! | --- | --- | --- | --- | --- |
//! | pelvis | set by the builder and documented there | | anterior | right |
//! | thigh | hip centre | knee centre | anterior | knee axis |
//! | shank | knee centre | ankle centre | anterior | knee axis |
//! | foot | ankle centre | toe (metatarsal) point | anterior | ankle axis |

use nalgebra::Vector3;

use crate::Side;

/// Which body a segment is: fixes its place in the chain and which joints it takes part in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SegmentKind {
    /// The pelvis, driven by its own markers (6 degrees of freedom).
    Pelvis,
    /// The femur.
    Thigh,
    /// The tibia and fibula.
    Shank,
    /// The foot as one rigid body (talus, calcaneus, toes).
    Foot,
}

/// One segment in the reference configuration. Positions in metres, directions unit vectors, all
/// in the reference frame of the [`ReferencePose`].
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentGeometry {
    /// Which segment.
    pub kind: SegmentKind,
    /// Proximal endpoint `r_P` (m).
    pub proximal_m: Vector3<f64>,
    /// Distal endpoint `r_D` (m).
    pub distal_m: Vector3<f64>,
    /// The `u` axis (unit).
    pub u: Vector3<f64>,
    /// The `w` axis (unit).
    pub w: Vector3<f64>,
    /// The segment's markers: label and position (m). Labels are the trial's labels.
    pub markers: Vec<(String, Vector3<f64>)>,
}

/// A leg's segments in one configuration, proximal to distal, in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferencePose {
    /// The leg.
    pub side: Side,
    /// Pelvis, thigh, shank, foot, in that order.
    pub segments: Vec<SegmentGeometry>,
    /// Where it came from, for reports: e.g. "markers (SCoRE hip, SARA knee) at frame 12" or
    /// "gait2392_simbody.osim default pose".
    pub source: String,
}
