//! [`Leg`]: gait2392's musculotendon units of one leg ([`MuscleSet`]) on a subject's segments
//! in their reference pose, built from a reference pose ([`Leg::from_reference`]) or, as for JW,
//! from a trial's markers by path (a) ([`Leg::from_markers`]); and [`Leg::pose_at`], the leg with
//! the knee at a given flexion on a contact-point trajectory. The static optimisation of the full
//! model and the fit of the device's reduced model both start from it.
//!
//! # The knee at flexion θ ([`Leg::pose_at`])
//! Pelvis and thigh stay as in the reference pose (so the hip flexion of the reference frame is
//! kept: it sets the pelvis-to-tibia pieces of the biarticular units). The femur frame of the
//! trajectory is the thigh SCS moved to the knee centre (thigh `r_D`). The tibia is rotated by
//! `R_femur→tibia = R_z(−θ)` (pure flexion, OpenSim's `knee_angle = −θ`) and translated so that
//! the femoral contact points of the trajectory at θ land on the tibial ones in the
//! least-squares sense of the contact-point knee's five rows (medial x, y, z; lateral x, y):
//! with `o` the femur origin in the tibia frame and `c` the contact points,
//! `o_x = mean_{m,l}(c_t − R c_f)_x`, `o_y` alike, `o_z = (c_mt − R c_mf)_z`. Abduction and
//! axial rotation are left at zero. The foot follows the shank rigidly.
//! Coordinates are in the lab frame of the reference pose; a left leg's trajectory is mirrored
//! (`z → −z`) into its own tibia frame first ([`genu_core::contact::Trajectory::mirrored`]).

use genu_core::contact::Trajectory;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::Side;
use crate::io::trial::Markers;
use crate::msk::from_markers::{FromMarkersError, MarkerLabels, reference_from_markers};
use crate::msk::joint_centre::{JointCentreError, PelvisMarkers, hip_centre_regression};
use crate::msk::muscle::{
    BodyMaps, MuscleError, MuscleSet, PelvisAnchor, SEGMENTS, SegmentLengths,
};
use crate::msk::reference::ReferencePose;
use crate::msk::{MskError, Q, SegmentParameters};

/// Why a leg could not be built or posed.
#[derive(Debug, thiserror::Error)]
pub enum LegError {
    /// Path (a) failed on the trial.
    #[error(transparent)]
    FromMarkers(#[from] FromMarkersError),
    /// The other hip centre could not be placed.
    #[error("hip centre regression: {0}")]
    Hip(#[from] JointCentreError),
    /// A marker the pelvis needs is missing in the reference frame.
    #[error("reference frame {frame}: marker {label} is missing")]
    MissingMarker {
        /// The frame (0-based).
        frame: usize,
        /// The label.
        label: String,
    },
    /// The reference pose does not have four segments.
    #[error("reference pose ({0}): expected pelvis, thigh, shank, foot")]
    Segments(String),
    /// A segment is degenerate.
    #[error(transparent)]
    Msk(#[from] MskError),
    /// The muscle paths could not be built or evaluated.
    #[error(transparent)]
    Muscle(#[from] MuscleError),
    /// The trajectory could not be evaluated.
    #[error("contact trajectory: {0:?}")]
    Trajectory(genu_core::contact::ContactError),
}

/// gait2392's units of one leg on a subject's segments, in its reference pose.
#[derive(Debug, Clone)]
pub struct Leg {
    /// The units.
    pub muscles: MuscleSet,
    /// The units that could not be built (left out of `muscles`; the device's reduction refuses a leg with
    /// any, the static optimisation goes on without them).
    pub skipped: Vec<MuscleError>,
    /// Segment parameters (pelvis, thigh, shank, foot).
    pub params: [SegmentParameters; SEGMENTS],
    /// Reference coordinates (pelvis, thigh, shank, foot).
    pub reference: [Q; SEGMENTS],
}

/// `Q` of each segment of a reference pose (pelvis, thigh, shank, foot).
fn reference_q(pose: &ReferencePose) -> Result<[Q; SEGMENTS], LegError> {
    let q: Vec<Q> = pose
        .segments
        .iter()
        .map(|g| Q::new(g.u, g.proximal_m, g.distal_m, g.w))
        .collect();
    q.try_into()
        .map_err(|_| LegError::Segments(pose.source.clone()))
}

impl Leg {
    /// The units of `model` (gait2392) on `pose`, scaled by [`BodyMaps::gait2392_default`];
    /// `other_hip_m` is the other leg's hip centre in the pose's frame (it sets the pelvis
    /// scale).
    pub fn from_reference(
        model: &crate::io::osim::Model,
        pose: &ReferencePose,
        other_hip_m: &Vector3<f64>,
    ) -> Result<Self, LegError> {
        let reference = reference_q(pose)?;
        let mut params = Vec::with_capacity(SEGMENTS);
        for q in &reference {
            params.push(SegmentParameters::from_q(q)?);
        }
        let params: [SegmentParameters; SEGMENTS] = params
            .try_into()
            .map_err(|_| LegError::Segments(pose.source.clone()))?;
        let pelvis = PelvisAnchor::from_pelvis(&reference[0], &reference[1].r_p_m(), other_hip_m)?;
        let lengths = SegmentLengths::from_params(&params);
        let maps = BodyMaps::gait2392_default(model, pose.side, &lengths, &pelvis)?;
        let (muscles, skipped) = MuscleSet::from_osim_skipping(model, pose.side, &maps, &params);
        Ok(Self {
            muscles,
            skipped,
            params,
            reference,
        })
    }

    /// Path (a) on a trial's markers with the first built-in marker set that fits
    /// ([`crate::msk::marker_set::resolve`]; JW's is the Grand Challenge set): see
    /// [`Leg::from_labels`].
    pub fn from_markers(
        model: &crate::io::osim::Model,
        markers: &Markers,
        side: Side,
    ) -> Result<Self, LegError> {
        let labels = crate::msk::marker_set::resolve(markers, None, side)
            .map_err(|e| LegError::FromMarkers(e.into()))?;
        Self::from_labels(model, markers, &labels, side)
    }

    /// Path (a) on a trial's markers with these `labels`: the reference pose of `side` and,
    /// for the pelvis scale, the other hip centre by the same Harrington et al. 2007
    /// regression in the same frame.
    pub fn from_labels(
        model: &crate::io::osim::Model,
        markers: &Markers,
        labels: &MarkerLabels,
        side: Side,
    ) -> Result<Self, LegError> {
        let (pose, report) = reference_from_markers(markers, labels, side)?;
        let frame = report.reference_frame;
        let at = |label: &String| {
            markers
                .index_of(label)
                .and_then(|i| markers.get(frame, i))
                .map(|p| Point3::from(Vector3::from(p)))
                .ok_or_else(|| LegError::MissingMarker {
                    frame,
                    label: label.clone(),
                })
        };
        let [ra, la, rp, lp] = &labels.pelvis_landmarks;
        let landmarks = PelvisMarkers {
            r_asis_m: at(ra)?,
            l_asis_m: at(la)?,
            r_psis_m: at(rp)?,
            l_psis_m: at(lp)?,
        };
        let other_hip = hip_centre_regression(&landmarks, side.opposite())?
            .centre_global_m
            .coords;
        Self::from_reference(model, &pose, &other_hip)
    }

    /// The leg with the knee at `flexion_rad` on `trajectory` (module docs): pelvis and thigh
    /// as in the reference, shank and foot moved.
    pub fn pose_at(
        &self,
        trajectory: &Trajectory,
        flexion_rad: f64,
    ) -> Result<[Q; SEGMENTS], LegError> {
        let trajectory = match self.muscles.side {
            Side::Right => *trajectory,
            Side::Left => trajectory.mirrored(),
        };
        let c = trajectory
            .evaluate(flexion_rad as f32)
            .map_err(LegError::Trajectory)?;
        let v = |p: [f32; 3]| Vector3::from(p.map(f64::from));
        let r_tf = Rotation3::from_axis_angle(&Vector3::z_axis(), flexion_rad);
        let med = v(c.medial_tibia.position_m) - r_tf * v(c.medial_femur.position_m);
        let lat = v(c.lateral_tibia.position_m) - r_tf * v(c.lateral_femur.position_m);
        // Femur origin in the tibia frame, least squares of the five contact rows.
        let o = Vector3::new(0.5 * (med.x + lat.x), 0.5 * (med.y + lat.y), med.z);
        let tibia_in_femur = Isometry3::from_parts(
            Translation3::from(-(r_tf.inverse() * o)),
            UnitQuaternion::from_rotation_matrix(&r_tf.inverse()),
        );
        let thigh = self.reference[1].frame()?;
        let knee_in_thigh = thigh.inverse_transform_point(&Point3::from(self.reference[1].r_d_m()));
        let shank = thigh * Translation3::from(knee_in_thigh.coords) * tibia_in_femur;
        let shank_ref = self.reference[2].frame()?;
        let foot = shank * (shank_ref.inverse() * self.reference[3].frame()?);
        Ok([
            self.reference[0],
            self.reference[1],
            Q::from_frame(&shank, &self.params[2]),
            Q::from_frame(&foot, &self.params[3]),
        ])
    }
}
