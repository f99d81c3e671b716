//! Path (b) for a trial: the leg of a subject's OpenSim model, with the model's markers matched
//! to the trial's labels, ready for the kinematics and the inverse dynamics of
//! [`crate::msk::forces`] (`genu forces TRIAL.trc --osim MODEL.osim …`).
//!
//! # Two ways in
//! - [`OsimLeg::new`]: a model already made for the subject (DM's `DM.osim`, an OpenSim
//!   ScaleTool output) and its marker set: the reference pose of [`from_osim`] in the model's
//!   default pose, with the markers the trial sees ([`MarkerSet::matched_to`]).
//! - [`OsimLeg::scaled`]: a generic model and a ScaleTool set-up (`subject01_Setup_Scale.xml`):
//!   the model scaled to the set-up's static trial ([`scale_subject`]), its markers placed on
//!   the static trial's time range with the set-up's marker weights ([`place_markers`], the
//!   SPP knee during placement, as `host/tests/kinematics_osim.rs` validates against OpenSim),
//!   then kept if the trial sees them. The set-up's mass is the subject's.
//!
//! Either way, the other leg's hip centre (the other femur's origin in the default pose) sets
//! the pelvis scale of the muscles ([`crate::msk::leg::Leg::from_reference`]), and the bodies
//! of the foot segment ([`segment_of`]: talus, calcaneus, toes) say which external forces act
//! on the leg.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::Side;
use crate::contact_points::contact::FrameContact;
use crate::contact_points::pose::gc::implant_to_genu;
use crate::io::osim::FrameOffset;
use crate::io::osim::kinematics::{default_pose, offset_isometry};
use crate::io::osim::markers::MarkerSet;
use crate::io::osim::scale::{ScaleError, ScaleSetup, scale_subject};
use crate::io::osim::{Model, OsimError};
use crate::io::trc::{MarkerTable, TrcError, read_trc};
use crate::msk::from_osim::{FromOsimError, LegBodies, from_osim, leg_landmarks, segment_of};
use crate::msk::marker_placement::{PlacementError, place_markers, retain_markers};
use crate::msk::model::KneeModel;
use crate::msk::reference::{ReferencePose, SegmentKind};
use crate::msk::segment::Q;

/// Why a model gave no leg for a trial.
#[derive(Debug, thiserror::Error)]
pub enum OsimLegError {
    /// The reference pose could not be built.
    #[error(transparent)]
    FromOsim(#[from] FromOsimError),
    /// The model has no other hip (the pelvis scale needs both hip centres).
    #[error("{}: no hip joint between the pelvis and the other leg's femur", model.display())]
    NoOtherHip {
        /// The model.
        model: PathBuf,
    },
    /// A segment of the leg has fewer than three of the trial's markers.
    #[error(
        "{}: the {segment} has {count} of the trial's markers ({markers}); the kinematics need \
         three (the model's markers are matched to the trial's labels by name, '.' and '_' \
         alike)",
        model.display()
    )]
    TooFewMarkers {
        /// The model.
        model: PathBuf,
        /// The segment.
        segment: &'static str,
        /// How many.
        count: usize,
        /// Their labels.
        markers: String,
    },
    /// Scaling failed.
    #[error("{}: scaling: {source}", setup.display())]
    Scale {
        /// The set-up.
        setup: PathBuf,
        /// Why.
        source: ScaleError,
    },
    /// The set-up names no static trial.
    #[error("{}: no <marker_file> (the static trial) in its MarkerPlacer", setup.display())]
    NoStaticTrial {
        /// The set-up.
        setup: PathBuf,
    },
    /// The static trial cannot be read.
    #[error(transparent)]
    Static(#[from] TrcError),
    /// The static trial's markers could not be placed.
    #[error("{}: marker placement: {source}", setup.display())]
    Placement {
        /// The set-up.
        setup: PathBuf,
        /// Why.
        source: PlacementError,
    },
    /// The model does not place an implant component in the bone.
    #[error(
        "{}: body '{body}' has no frame '{frame}' (the implant component's placement in the bone)",
        model.display()
    )]
    NoImplantFrame {
        /// The model.
        model: PathBuf,
        /// The body.
        body: String,
        /// The frame looked for.
        frame: String,
    },
    /// A segment of the reference pose is degenerate.
    #[error("{}: the {segment} segment is degenerate", model.display())]
    Degenerate {
        /// The model.
        model: PathBuf,
        /// Which.
        segment: &'static str,
    },
    /// A file of the set-up could not be read.
    #[error(transparent)]
    Osim(#[from] OsimError),
}

/// An OpenSim-format trial cut down to one leg ([`OsimLeg::leg_trial`]).
#[derive(Debug, Clone)]
pub struct LegTrial {
    /// The trial with the plates on the leg's foot only.
    pub trial: crate::io::trial::Trial,
    /// What reading and matching did.
    pub notes: Vec<String>,
    /// How many external forces act on the foot.
    pub forces_on_foot: usize,
    /// The bodies every external force of the file acts on.
    pub bodies: Vec<String>,
}

/// A subject's leg from an OpenSim model (module docs).
#[derive(Debug, Clone)]
pub struct OsimLeg {
    /// The subject's model (scaled, for [`OsimLeg::scaled`]).
    pub model: Model,
    /// The leg's reference pose, markers under the trial's labels.
    pub pose: ReferencePose,
    /// The other leg's hip centre in the pose's frame (m).
    pub other_hip_m: Vector3<f64>,
    /// The subject's body mass from a ScaleTool set-up (kg).
    pub body_mass_kg: Option<f64>,
    /// What was done, one sentence each (markers left out, scaling, placement).
    pub notes: Vec<String>,
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    )
}

impl OsimLeg {
    /// The `side` leg of a subject's `model` with its `markers`, for a trial that sees the
    /// labels `seen` (module docs).
    pub fn new(
        model: Model,
        markers: &MarkerSet,
        seen: &[String],
        side: Side,
    ) -> Result<Self, OsimLegError> {
        let (matched, left_out) = markers.matched_to(seen);
        let pose = from_osim(&model, &matched, side)?;
        let mut notes = Vec::new();
        if !left_out.is_empty() {
            notes.push(format!(
                "{} model markers the trial does not see are left out: {}",
                left_out.len(),
                left_out.join(", ")
            ));
        }
        Self::finish(model, pose, side, None, notes)
    }

    /// The `side` leg of `generic` scaled and its `generic_markers` placed by the ScaleTool
    /// `setup` (module docs), for a trial that sees the labels `seen`.
    pub fn scaled(
        setup: &ScaleSetup,
        generic: &Model,
        generic_markers: &MarkerSet,
        seen: &[String],
        side: Side,
    ) -> Result<Self, OsimLegError> {
        let static_file =
            setup
                .marker_file
                .as_deref()
                .ok_or_else(|| OsimLegError::NoStaticTrial {
                    setup: setup.source.clone(),
                })?;
        let static_path = setup.resolve(static_file);
        let static_trial: MarkerTable = read_trc(&static_path)?;
        let scaled =
            scale_subject(setup, generic, generic_markers, &static_trial).map_err(|source| {
                OsimLegError::Scale {
                    setup: setup.source.clone(),
                    source,
                }
            })?;
        let (matched, _) = scaled.markers.matched_to(&static_trial.seen_labels());
        let reference = from_osim(&scaled.model, &matched, side)?;
        let [from, to] = setup
            .time_range_s
            .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
        let frames: Vec<usize> = (0..static_trial.n_frames())
            .filter(|&f| (from - 1e-9..=to + 1e-9).contains(&static_trial.time_s[f]))
            .collect();
        let range = match (frames.first(), frames.last()) {
            (Some(&a), Some(&b)) => a..b + 1,
            _ => 0..0,
        };
        let static_markers = static_trial.markers()?;
        let placed = place_markers(
            &reference,
            KneeModel::Spp,
            &setup.marker_weights,
            &static_markers,
            &file_name(&static_path),
            range,
            &|l| scaled.markers.marker(l).is_some_and(|m| m.fixed),
        )
        .map_err(|source| OsimLegError::Placement {
            setup: setup.source.clone(),
            source,
        })?;
        let mut pose = placed.reference;
        retain_markers(&mut pose, |l| seen.iter().any(|w| w == l));
        let notes = vec![format!(
            "{} scaled by {} to {} kg on {}, markers placed (static RMS {:.1} mm before)",
            file_name(&generic.source),
            file_name(&setup.source),
            setup.mass_kg,
            file_name(&static_path),
            1000.0 * placed.static_rms_m
        )];
        Self::finish(scaled.model, pose, side, Some(setup.mass_kg), notes)
    }

    fn finish(
        model: Model,
        pose: ReferencePose,
        side: Side,
        body_mass_kg: Option<f64>,
        notes: Vec<String>,
    ) -> Result<Self, OsimLegError> {
        for s in &pose.segments {
            if s.markers.len() < 3 {
                return Err(OsimLegError::TooFewMarkers {
                    model: model.source.clone(),
                    segment: match s.kind {
                        SegmentKind::Pelvis => "pelvis",
                        SegmentKind::Thigh => "thigh",
                        SegmentKind::Shank => "shank",
                        SegmentKind::Foot => "foot",
                    },
                    count: s.markers.len(),
                    markers: s
                        .markers
                        .iter()
                        .map(|(l, _)| l.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        let poses = default_pose(&model).map_err(FromOsimError::from)?;
        let other_hip_m = leg_landmarks(&model, &poses, &LegBodies::opensim(side))?
            .other_hip_m
            .ok_or_else(|| OsimLegError::NoOtherHip {
                model: model.source.clone(),
            })?;
        Ok(Self {
            model,
            pose,
            other_hip_m,
            body_mass_kg,
            notes,
        })
    }

    /// The leg.
    pub fn side(&self) -> Side {
        self.pose.side
    }

    /// Whether a load applied to `body` acts on the leg's foot.
    pub fn on_foot(&self, body: &str) -> bool {
        segment_of(&self.model, &LegBodies::opensim(self.side()), body) == Some(SegmentKind::Foot)
    }

    /// `trial` with only the plates whose force acts on this leg's foot ([`OsimLeg::on_foot`]);
    /// its notes, the leg's and one naming the forces left out.
    pub fn leg_trial(&self, trial: crate::io::osim::trial::OpensimTrial) -> LegTrial {
        let crate::io::osim::trial::OpensimTrial {
            mut trial,
            plate_bodies,
            notes: mut trial_notes,
        } = trial;
        let (mine, others): (Vec<_>, Vec<_>) = trial
            .plates
            .iter()
            .cloned()
            .zip(&plate_bodies)
            .partition(|(_, body)| self.on_foot(body));
        trial_notes.extend(self.notes.iter().cloned());
        if !others.is_empty() && !mine.is_empty() {
            let mut bodies: Vec<&str> = others.iter().map(|(_, b)| b.as_str()).collect();
            bodies.dedup();
            trial_notes.push(format!(
                "{} external force(s) on {} are not on the {} foot: left out",
                others.len(),
                bodies.join(", "),
                self.side().name()
            ));
        }
        let on_foot = mine.len();
        trial.plates = mine.into_iter().map(|(p, _)| p).collect();
        LegTrial {
            trial,
            notes: trial_notes,
            forces_on_foot: on_foot,
            bodies: plate_bodies,
        }
    }

    /// The labels of the foot segment's markers.
    pub fn foot_markers(&self) -> Vec<String> {
        self.pose
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Foot)
            .flat_map(|s| s.markers.iter().map(|(l, _)| l.clone()))
            .collect()
    }
}

/// The frames in which a subject's model places its knee implant: a frame fixed in the femur
/// body holding the femoral component, one in the tibia body holding the tibial insert (their
/// STL coordinates: the Grand Challenge implant frames, X posterior, Y proximal, Z medial for a
/// right knee).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImplantFrameNames {
    /// The femoral component's frame (DM.osim: `femur_implant` in `femur_r`).
    pub femur: String,
    /// The tibial insert's frame (DM.osim: `tibia_implant` in `tibia_r`).
    pub tibia: String,
}

impl Default for ImplantFrameNames {
    fn default() -> Self {
        Self {
            femur: "femur_implant".into(),
            tibia: "tibia_implant".into(),
        }
    }
}

impl OsimLeg {
    /// [`implant_in_segments`] of this leg.
    pub fn implant_in_segments(
        &self,
        names: &ImplantFrameNames,
    ) -> Result<[Isometry3<f64>; 2], OsimLegError> {
        implant_in_segments(&self.model, &self.pose, names)
    }
}

/// The reference pose of the `side` leg of `model` without markers (the segments alone: path
/// (b)'s segment geometry does not depend on the markers).
pub fn segments_of(model: &Model, side: Side) -> Result<ReferencePose, OsimLegError> {
    let none = MarkerSet {
        name: String::new(),
        source: model.source.clone(),
        markers: Vec::new(),
    };
    Ok(from_osim(model, &none, side)?)
}

/// The rigid maps `[femur, tibia]` from genu's implant frames (the contact CSV's: the implant
/// frames turned by [`implant_to_genu`], X anterior, Y proximal, Z lateral) into the frames of
/// the knee model's contact points ([`crate::msk::model`]) of the leg `pose` of `model`: the
/// thigh SCS with its origin at the knee centre (`r_D`) and the shank SCS (origin `r_P`, the
/// knee centre), in the model's default pose. `p_segment = S⁻¹ · B · F · G⁻¹ · p_implant` with
/// `G` = [`implant_to_genu`], `F` the implant frame in its body (`names`), `B` the body in the
/// ground and `S` the segment's frame in the ground. Each point is rigid in its bone, so the
/// maps hold at every flexion.
pub fn implant_in_segments(
    model: &Model,
    pose: &ReferencePose,
    names: &ImplantFrameNames,
) -> Result<[Isometry3<f64>; 2], OsimLegError> {
    let poses = default_pose(model).map_err(FromOsimError::from)?;
    let bodies = LegBodies::opensim(pose.side);
    let genu_to_implant = implant_to_genu().inverse();
    let placed = |body: &str, frame: &str| -> Result<Isometry3<f64>, OsimLegError> {
        let missing = || OsimLegError::NoImplantFrame {
            model: model.source.clone(),
            body: body.to_string(),
            frame: frame.to_string(),
        };
        let b = model.body(body).map_err(|_| missing())?;
        let f = b.frame(frame).ok_or_else(missing)?;
        let in_body = offset_isometry(&FrameOffset {
            body: body.to_owned(),
            translation_m: f.translation_m,
            orientation_xyz_rad: f.orientation_xyz_rad,
        });
        let ground = poses.ground_from_body(body).ok_or_else(missing)?;
        Ok(ground * in_body * genu_to_implant)
    };
    let segment = |kind: SegmentKind, name: &'static str| {
        let g = pose
            .segments
            .iter()
            .find(|s| s.kind == kind)
            .ok_or(OsimLegError::Degenerate {
                model: model.source.clone(),
                segment: name,
            })?;
        let frame = Q::new(g.u, g.proximal_m, g.distal_m, g.w)
            .frame()
            .map_err(|_| OsimLegError::Degenerate {
                model: model.source.clone(),
                segment: name,
            })?;
        Ok::<_, OsimLegError>((frame, g.distal_m))
    };
    let (thigh, knee_m) = segment(SegmentKind::Thigh, "thigh")?;
    let (shank, _) = segment(SegmentKind::Shank, "shank")?;
    let thigh_at_knee = Isometry3::from_parts(Translation3::from(knee_m), thigh.rotation);
    Ok([
        thigh_at_knee.inverse() * placed(&bodies.femur, &names.femur)?,
        shank.inverse() * placed(&bodies.tibia, &names.tibia)?,
    ])
}

/// `frames` (contact points in genu's implant frames) with the femoral points mapped by
/// `femur` and the tibial ones by `tibia` ([`OsimLeg::implant_in_segments`]).
pub fn contact_in_segments(
    frames: &[FrameContact],
    [femur, tibia]: &[Isometry3<f64>; 2],
) -> Vec<FrameContact> {
    let map = |t: &Isometry3<f64>, p: [f64; 3]| -> [f64; 3] {
        (t * nalgebra::Point3::from(Vector3::from(p))).coords.into()
    };
    frames
        .iter()
        .map(|f| {
            let mut f = f.clone();
            for c in [&mut f.medial, &mut f.lateral] {
                c.femur_m = map(femur, c.femur_m);
                c.tibia_m = map(tibia, c.tibia_m);
            }
            f
        })
        .collect()
}

/// One coordinate of the model at a frame ([`CoordinateMap::at`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateValue {
    /// The model's name (`knee_angle_r`).
    pub name: String,
    /// Radians for a rotational coordinate, metres for a translational one.
    pub value: f64,
    /// Whether it is rotational.
    pub rotational: bool,
}

/// The leg's joints of a subject's model and the reference frames that turn genu's solved
/// segments into the model's own coordinates (path (b); `host/tests/inverse_dynamics_osim.rs`
/// validates the same construction): a body's orientation follows its segment,
/// `R_body = R_scs R_scs,refᵀ R_body,ref`, the reference being the model's default pose from
/// which path (b) built the segments, and each joint's coordinates come from the relative
/// orientation of its joint frames ([`coordinate_values`] of
/// [`crate::io::osim::generalised_forces`]; the twist about the axis for a joint whose axes are
/// not orthonormal, such as a one-axis ankle). The ground–pelvis joint's translations are the
/// pelvis joint frame's origin in the ground. A coordinate drives its axis by a linear function
/// (DM's `knee_flex_r` by −1); other coordinates (a knee's translations, which genu's knee
/// models do not estimate as coordinates) are left out.
#[derive(Debug, Clone)]
pub struct CoordinateMap {
    joints: Vec<(crate::io::osim::Joint, usize, Option<usize>)>,
    scs_ref: [Isometry3<f64>; 4],
    body_ref: [Isometry3<f64>; 4],
}

impl CoordinateMap {
    /// The map of `leg` on the kinematics `model` built from its pose.
    pub fn new(leg: &OsimLeg, model: &crate::msk::model::Model) -> Result<Self, OsimLegError> {
        let poses = default_pose(&leg.model).map_err(FromOsimError::from)?;
        let b = LegBodies::opensim(leg.side());
        let bodies = [&b.pelvis, &b.femur, &b.tibia, &b.talus];
        let reference_q = model.reference_q();
        let degenerate = |segment: &'static str| OsimLegError::Degenerate {
            model: leg.model.source.clone(),
            segment,
        };
        let names = ["pelvis", "thigh", "shank", "foot"];
        let mut scs_ref = [Isometry3::identity(); 4];
        let mut body_ref = [Isometry3::identity(); 4];
        for i in 0..4 {
            scs_ref[i] = model
                .segment_frame(&reference_q, i)
                .map_err(|_| degenerate(names[i]))?;
            body_ref[i] = poses
                .ground_from_body(bodies[i])
                .ok_or_else(|| degenerate(names[i]))?;
        }
        let mut joints = Vec::new();
        for (i, body) in bodies.iter().enumerate() {
            if let Some(j) = leg.model.joints.iter().find(|j| &j.child.body == *body) {
                let parent = (i > 0).then(|| i - 1);
                if i == 0 && j.parent.body != leg.model.ground {
                    continue;
                }
                joints.push((j.clone(), i, parent));
            }
        }
        Ok(Self {
            joints,
            scs_ref,
            body_ref,
        })
    }

    /// The model's coordinates at the solved `q` of `model` (the lab of genu's trial, Z up,
    /// turned into OpenSim's ground, Y up, by `ground_from_lab`).
    pub fn at(
        &self,
        model: &crate::msk::model::Model,
        q: &nalgebra::DVector<f64>,
        ground_from_lab: &nalgebra::Rotation3<f64>,
    ) -> Option<Vec<CoordinateValue>> {
        use crate::io::osim::Function;
        use crate::io::osim::generalised_forces::{
            child_frame_in_ground, parent_frame_in_ground, rotation_angles,
        };
        let g = Isometry3::from_parts(
            Translation3::identity(),
            nalgebra::UnitQuaternion::from_rotation_matrix(ground_from_lab),
        );
        let body = |i: usize| -> Option<Isometry3<f64>> {
            let now = model.segment_frame(q, i).ok()?;
            Some(g * now * self.scs_ref[i].inverse() * self.body_ref[i])
        };
        // A linear function of one coordinate, inverted: value = (angle − intercept) / slope.
        let inverse = |f: &Function, x: f64| match f {
            Function::Linear { slope, intercept } if slope.abs() > 1e-12 => {
                Some((x - intercept) / slope)
            }
            _ => None,
        };
        let mut out = Vec::new();
        for (joint, child, parent) in &self.joints {
            let Some(st) = joint.spatial_transform.as_ref() else {
                continue;
            };
            let child_pose = body(*child)?;
            let parent_rot = match parent {
                Some(p) => body(*p)?.rotation.to_rotation_matrix(),
                None => nalgebra::Rotation3::identity(),
            };
            let pf = parent_frame_in_ground(joint, &parent_rot);
            let cf = child_frame_in_ground(joint, &child_pose.rotation.to_rotation_matrix());
            let relative = pf.inverse() * cf;
            // Three orthonormal axes: the exact decomposition; otherwise (a one-axis joint
            // such as gait2392's ankle about Delp's talocrural axis, its other axes constant)
            // the twist of the relative rotation about each driven axis.
            let exact = rotation_angles(joint, &relative).ok();
            let twist = |axis: [f64; 3]| -> Option<f64> {
                let a = Vector3::from(axis).try_normalize(1e-12)?;
                let q = nalgebra::UnitQuaternion::from_rotation_matrix(&relative);
                Some(2.0 * q.imag().dot(&a).atan2(q.w))
            };
            let angles: Vec<Option<f64>> = (0..3)
                .map(|k| match exact {
                    Some(a) => Some(a[k]),
                    None => twist(st.rotations[k].axis),
                })
                .collect();
            // The child frame's origin relative to the parent frame's (ground joint only).
            let offset = if parent.is_none() {
                let child_origin = child_pose * nalgebra::Point3::from(joint.child.translation_m);
                let parent_origin = Vector3::from(joint.parent.translation_m);
                Some(pf.inverse() * (child_origin.coords - parent_origin))
            } else {
                None
            };
            for c in &joint.coordinates {
                let name = Some(c.name.as_str());
                if let Some(value) = st
                    .rotations
                    .iter()
                    .zip(angles.iter().copied())
                    .find(|(a, _)| a.coordinate.as_deref() == name)
                    .and_then(|(a, angle)| inverse(&a.function, angle?))
                {
                    out.push(CoordinateValue {
                        name: c.name.clone(),
                        value,
                        rotational: true,
                    });
                } else if let (Some(p), Some(t)) = (
                    offset,
                    st.translations
                        .iter()
                        .find(|a| a.coordinate.as_deref() == name),
                ) {
                    let Some(axis) = Vector3::from(t.axis).try_normalize(1e-12) else {
                        continue;
                    };
                    let Some(value) = inverse(&t.function, axis.dot(&p)) else {
                        continue;
                    };
                    out.push(CoordinateValue {
                        name: c.name.clone(),
                        value,
                        rotational: false,
                    });
                }
            }
        }
        Some(out)
    }
}
