//! The multibody model of one leg: pelvis, thigh, shank, foot in natural coordinates, with the
//! hip, knee and ankle joints and the markers, built from a [`ReferencePose`].
//!
//! # Coordinates and constraints
//! `Q = (Q_pelvis, Q_thigh, Q_shank, Q_foot) ∈ R⁴⁸` (segment `i` at rows `12 i..12 i + 12`, the
//! order of [`SegmentKind`] in [`super::reference`]). The constraints stack as
//! `Φ = [Φ_k; Φ_r]` with
//! - rows 0–2: hip ([`super::joint::spherical`]): the hip centre fixed in the pelvis coincides
//!   with the thigh's `r_P`;
//! - rows 3–7 ([`Model::knee_rows`]): the knee, either
//!   - [`KneeModel::ContactPoints`]: the medial femoral and tibial contact points coincide along
//!     the tibial X, Y, Z axes (rows 3–5), the lateral pair along X and Y (rows 6–7). The points
//!     come from the [`Trajectory`] at the frame's flexion, tibial points in the shank SCS from
//!     the knee centre (shank `r_P`), femoral points in the thigh SCS from the knee centre (thigh
//!     `r_D`); for a left leg the trajectory is [`Trajectory::mirrored`] since genu's SCS keeps Z
//!     to the subject's right; or
//!   - [`KneeModel::Spp`]: the Feikes et al. 2003 sphere-on-plane mechanism (two plane rows, then
//!     ACL, PCL, MCL), its points in the same SCSs with the knee centre as origin (Feikes's origin
//!     is the mid-point of the condyle centres), radii and lengths at full extension;
//! - rows 8–11: ankle ([`super::joint::universal`]): the ankle centre fixed in the shank coincides
//!   with the one fixed in the foot, and the angle between Delp's 1990 talocrural axis
//!   `(−0.105, −0.174, 0.979)` (shank SCS) and subtalar axis `(0.781, 0.600, −0.120)` (foot SCS)
//!   stays at its reference value (methods.md §3.3; z negated for a left leg);
//! - rows 12–35: the rigid-body constraints, 6 per segment in segment order.
//!
//! 48 coordinates − 36 independent constraints = 12 degrees of freedom: 6 (pelvis) + 3 (hip)
//! + 1 (knee) + 2 (ankle).
//!
//! # Markers
//! `Φ_m = N_M Q − r_M` for every marker of every segment, `n_M` its natural coordinates in the
//! reference pose ([`natural_point`]); `K_m = N_M` is constant. Each marker has a weight `w`
//! (1 unless [`Model::set_marker_weights`] says otherwise) in the kinematic optimisation's
//! objective `½ Σ w |Φ_m|²`: set-up files weigh bony landmarks far above cluster markers.

use std::ops::Range;

use genu_core::contact::{Cubic, PointPath, Trajectory};
use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};

use super::MskError;
use super::interpolation::{natural_point, natural_point_from_scs, natural_point_from_scs_distal};
use super::joint::{self, Attached, Joint, SphereOnPlane};
use super::joint_centre::rigid_fit;
use super::reference::{ReferencePose, SegmentKind};
use super::segment::{self, Q, SegmentParameters};
use crate::Side;
use crate::contact_points::spp::{SppError, SppGeometry, SppModel};

/// The segments of a one-leg model, in coordinate order.
pub const SEGMENTS: [SegmentKind; 4] = [
    SegmentKind::Pelvis,
    SegmentKind::Thigh,
    SegmentKind::Shank,
    SegmentKind::Foot,
];

/// Delp et al. 1990 talocrural (ankle) axis in the shank SCS (right leg; normalised on use).
pub const DELP_ANKLE_AXIS: [f64; 3] = [-0.105, -0.174, 0.979];
/// Delp et al. 1990 subtalar axis in the foot SCS (right leg; normalised on use).
pub const DELP_SUBTALAR_AXIS: [f64; 3] = [0.781, 0.600, -0.120];
/// Largest distance (m) accepted between two segments' copies of a shared joint centre in the
/// reference pose (thigh `r_D` and shank `r_P`, shank `r_D` and foot `r_P`).
pub const JOINT_CENTRE_TOLERANCE_M: f64 = 1e-3;

/// Rows of the hip joint in `Φ`.
pub const HIP_ROWS: Range<usize> = 0..3;
/// Rows of the knee joint in `Φ`.
pub const KNEE_ROWS: Range<usize> = 3..8;
/// Rows of the ankle joint in `Φ`.
pub const ANKLE_ROWS: Range<usize> = 8..12;
/// Number of constraint rows (joints then rigid bodies).
pub const CONSTRAINT_ROWS: usize = 36;

/// Why a model could not be built or evaluated.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The reference pose does not have pelvis, thigh, shank, foot in that order.
    #[error(
        "reference pose ({source_name}): expected segments pelvis, thigh, shank, foot; found {found}"
    )]
    WrongSegments {
        /// The pose's `source`.
        source_name: String,
        /// The kinds found, for the message.
        found: String,
    },
    /// Two segments disagree on a shared joint centre.
    #[error(
        "reference pose ({source_name}): the {joint} centre differs by {distance_m} m between the {a} and the {b}"
    )]
    JointCentreMismatch {
        /// The pose's `source`.
        source_name: String,
        /// "knee" or "ankle".
        joint: &'static str,
        /// First segment.
        a: &'static str,
        /// Second segment.
        b: &'static str,
        /// The distance (m).
        distance_m: f64,
    },
    /// A segment's geometry is degenerate.
    #[error("reference pose ({source_name}), {segment}: {error}")]
    Segment {
        /// The pose's `source`.
        source_name: String,
        /// The segment.
        segment: &'static str,
        /// What was wrong.
        error: MskError,
    },
    /// The same marker label on two segments, or twice on one.
    #[error("reference pose ({source_name}): marker {label} appears more than once")]
    DuplicateMarker {
        /// The pose's `source`.
        source_name: String,
        /// The label.
        label: String,
    },
    /// A segment has fewer than 3 markers, so its pose cannot be initialised from them.
    #[error(
        "reference pose ({source_name}): the {segment} has {count} markers, at least 3 are needed"
    )]
    TooFewMarkers {
        /// The pose's `source`.
        source_name: String,
        /// The segment.
        segment: &'static str,
        /// How many it has.
        count: usize,
    },
    /// The contact-point trajectory is not valid.
    #[error("knee contact-point trajectory rejected: {0:?}")]
    Trajectory(genu_core::contact::ContactError),
    /// A marker weight that is not a finite positive number.
    #[error("marker {label}: weight {weight} is not a finite number > 0")]
    BadMarkerWeight {
        /// The marker's label.
        label: String,
        /// The weight given.
        weight: f64,
    },
    /// The sphere-on-plane knee could not be built.
    #[error("sphere-on-plane knee: {0}")]
    Spp(#[from] SppError),
    /// Coordinates of the wrong length, or degenerate.
    #[error("model coordinates: {0}")]
    Coordinates(#[from] MskError),
}

/// Which knee joint the model uses.
#[derive(Debug, Clone, PartialEq)]
pub enum KneeModel {
    /// Contact-point superimposition with a flexion-dependent trajectory (PCP from imaging, or
    /// generic LCP / SPP trajectories), right-knee conventions of [`genu_core::contact`].
    ContactPoints(Trajectory),
    /// The Feikes et al. 2003 sphere-on-plane parallel mechanism
    /// ([`SppGeometry::feikes2003`]).
    Spp,
}

/// A marker of the model: its label, segment, natural coordinates and weight.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelMarker {
    /// Label (the trial's).
    pub label: String,
    /// Segment index.
    pub segment: usize,
    /// Natural coordinates in the segment.
    pub n: Vector3<f64>,
    /// Weight in the kinematic optimisation's objective (finite, > 0; module docs).
    pub weight: f64,
}

/// The knee, either fixed constraints or a trajectory evaluated per flexion.
#[derive(Debug, Clone, PartialEq)]
enum Knee {
    ContactPoints {
        /// Already mirrored for a left leg (boxed: much larger than the other variant).
        trajectory: Box<Trajectory>,
        /// Tibial X, Y, Z axes as shank directions.
        axes: [Attached; 3],
    },
    Fixed(Joint),
}

/// The one-leg multibody model (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    side: Side,
    source: String,
    params: Vec<SegmentParameters>,
    reference_q: Vec<Q>,
    markers: Vec<ModelMarker>,
    hip: Joint,
    knee: Knee,
    ankle: Joint,
}

fn segment_name(kind: SegmentKind) -> &'static str {
    match kind {
        SegmentKind::Pelvis => "pelvis",
        SegmentKind::Thigh => "thigh",
        SegmentKind::Shank => "shank",
        SegmentKind::Foot => "foot",
    }
}

/// `[x, y, −z]` for a left leg (genu's SCS keeps Z to the subject's right).
fn sided(p: [f64; 3], side: Side) -> Vector3<f64> {
    match side {
        Side::Right => Vector3::new(p[0], p[1], p[2]),
        Side::Left => Vector3::new(p[0], p[1], -p[2]),
    }
}

/// A cubic evaluated in `f64` from its `f32` coefficients (ascending powers).
fn cubic_f64(c: &Cubic, theta: f64) -> f64 {
    let [c0, c1, c2, c3] = c.coefficients.map(f64::from);
    ((c3 * theta + c2) * theta + c1) * theta + c0
}

fn path_f64(p: &PointPath, theta: f64) -> Vector3<f64> {
    Vector3::new(
        cubic_f64(&p.x, theta),
        cubic_f64(&p.y, theta),
        cubic_f64(&p.z, theta),
    )
}

impl Model {
    /// Builds the model from a reference pose and a knee choice (module docs): segment
    /// parameters and reference coordinates from the geometry, marker natural coordinates, and
    /// joint attachments expressed so that the reference pose satisfies the hip and ankle
    /// constraints exactly.
    pub fn from_reference(reference: &ReferencePose, knee: KneeModel) -> Result<Model, ModelError> {
        let source_name = reference.source.clone();
        let kinds: Vec<SegmentKind> = reference.segments.iter().map(|s| s.kind).collect();
        if kinds != SEGMENTS {
            return Err(ModelError::WrongSegments {
                source_name,
                found: kinds
                    .iter()
                    .map(|k| segment_name(*k))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let side = reference.side;
        let seg_err = |kind: SegmentKind, error: MskError| ModelError::Segment {
            source_name: source_name.clone(),
            segment: segment_name(kind),
            error,
        };
        let mut params = Vec::with_capacity(4);
        let mut reference_q = Vec::with_capacity(4);
        let mut markers: Vec<ModelMarker> = Vec::new();
        for (i, g) in reference.segments.iter().enumerate() {
            let q = Q::new(g.u, g.proximal_m, g.distal_m, g.w);
            let p = SegmentParameters::from_q(&q).map_err(|e| seg_err(g.kind, e))?;
            if g.markers.len() < 3 {
                return Err(ModelError::TooFewMarkers {
                    source_name,
                    segment: segment_name(g.kind),
                    count: g.markers.len(),
                });
            }
            for (label, r) in &g.markers {
                if markers.iter().any(|m| &m.label == label) {
                    return Err(ModelError::DuplicateMarker {
                        source_name,
                        label: label.clone(),
                    });
                }
                let n = natural_point(&q, r).map_err(|e| seg_err(g.kind, e))?;
                markers.push(ModelMarker {
                    label: label.clone(),
                    segment: i,
                    n,
                    weight: 1.0,
                });
            }
            params.push(p);
            reference_q.push(q);
        }
        let [pelvis, thigh, shank, foot] = [0, 1, 2, 3];
        let segs = &reference.segments;
        for (joint, a, b) in [("knee", thigh, shank), ("ankle", shank, foot)] {
            let distance_m = (segs[a].distal_m - segs[b].proximal_m).norm();
            if distance_m.is_nan() || distance_m > JOINT_CENTRE_TOLERANCE_M {
                return Err(ModelError::JointCentreMismatch {
                    source_name,
                    joint,
                    a: segment_name(SEGMENTS[a]),
                    b: segment_name(SEGMENTS[b]),
                    distance_m,
                });
            }
        }
        // Hip: the thigh's r_P expressed in the pelvis.
        let hip_in_pelvis = natural_point(&reference_q[pelvis], &segs[thigh].proximal_m)
            .map_err(|e| seg_err(SegmentKind::Pelvis, e))?;
        let hip = joint::spherical(
            Attached::new(pelvis, hip_in_pelvis),
            Attached::new(thigh, Vector3::zeros()),
        );
        // Ankle: the shank's r_D expressed in the foot; Delp's axes from the SCSs.
        let ankle_in_foot = natural_point(&reference_q[foot], &segs[shank].distal_m)
            .map_err(|e| seg_err(SegmentKind::Foot, e))?;
        let axis_shank = Attached::new(
            shank,
            natural_point_from_scs(&params[shank], &sided(DELP_ANKLE_AXIS, side).normalize()),
        );
        let axis_foot = Attached::new(
            foot,
            natural_point_from_scs(&params[foot], &sided(DELP_SUBTALAR_AXIS, side).normalize()),
        );
        let q_ref = segment::stack(&reference_q);
        let cos = axis_shank
            .direction(&q_ref)
            .dot(&axis_foot.direction(&q_ref));
        let ankle = joint::universal(
            Attached::new(shank, -Vector3::y()),
            Attached::new(foot, ankle_in_foot),
            axis_shank,
            axis_foot,
            cos,
        );
        let knee = match knee {
            KneeModel::ContactPoints(t) => {
                t.validate().map_err(ModelError::Trajectory)?;
                let trajectory = match side {
                    Side::Right => t,
                    Side::Left => t.mirrored(),
                };
                let axes = [Vector3::x(), Vector3::y(), Vector3::z()]
                    .map(|e| Attached::new(shank, params[shank].b_inv() * e));
                Knee::ContactPoints {
                    trajectory: Box::new(trajectory),
                    axes,
                }
            }
            KneeModel::Spp => Knee::Fixed(spp_joint(&params, side)?),
        };
        Ok(Model {
            side,
            source: reference.source.clone(),
            params,
            reference_q,
            markers,
            hip,
            knee,
            ankle,
        })
    }

    /// The leg.
    pub fn side(&self) -> Side {
        self.side
    }

    /// Where the reference pose came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Number of segments (4).
    pub fn segment_count(&self) -> usize {
        self.params.len()
    }

    /// Number of coordinates (48).
    pub fn coordinate_count(&self) -> usize {
        12 * self.params.len()
    }

    /// The index of a segment in `Q`.
    pub fn segment_index(&self, kind: SegmentKind) -> usize {
        match kind {
            SegmentKind::Pelvis => 0,
            SegmentKind::Thigh => 1,
            SegmentKind::Shank => 2,
            SegmentKind::Foot => 3,
        }
    }

    /// The segment parameters, in segment order.
    pub fn parameters(&self) -> &[SegmentParameters] {
        &self.params
    }

    /// The coordinates of the reference pose (they satisfy the rigid, hip and ankle constraints;
    /// the contact-point knee only approximately).
    pub fn reference_q(&self) -> DVector<f64> {
        segment::stack(&self.reference_q)
    }

    /// The markers, in model order (segment by segment, each in the reference pose's order).
    pub fn markers(&self) -> &[ModelMarker] {
        &self.markers
    }

    /// The marker labels, in model order.
    pub fn marker_names(&self) -> Vec<&str> {
        self.markers.iter().map(|m| m.label.as_str()).collect()
    }

    /// Sets the weights of the markers named in `weights` (label, weight), e.g. a set-up file's
    /// `<IKMarkerTask>`s ([`crate::io::osim::scale::ScaleSetup::marker_weights`]). Labels the model
    /// does not have are ignored (set-ups list the whole body's markers); the others keep their
    /// weight. Every weight given must be finite and > 0, or nothing is changed and the error
    /// names the first bad one.
    pub fn set_marker_weights(&mut self, weights: &[(String, f64)]) -> Result<(), ModelError> {
        if let Some((label, weight)) = weights.iter().find(|(_, w)| !(w.is_finite() && *w > 0.0)) {
            return Err(ModelError::BadMarkerWeight {
                label: label.clone(),
                weight: *weight,
            });
        }
        for (label, weight) in weights {
            if let Some(m) = self.markers.iter_mut().find(|m| &m.label == label) {
                m.weight = *weight;
            }
        }
        Ok(())
    }

    /// The rows of the knee joint in `Φ` (their multipliers are the knee contact forces of the
    /// dynamics).
    pub fn knee_rows(&self) -> Range<usize> {
        KNEE_ROWS
    }

    /// Whether the knee's constraints depend on flexion (the contact-point knee).
    pub fn knee_depends_on_flexion(&self) -> bool {
        matches!(self.knee, Knee::ContactPoints { .. })
    }

    /// The three joints at knee flexion `flexion_rad` (positive in flexion; only the
    /// contact-point knee uses it): hip, knee, ankle.
    pub fn joints(&self, flexion_rad: f64) -> [Joint; 3] {
        [
            self.hip.clone(),
            self.knee_joint(flexion_rad),
            self.ankle.clone(),
        ]
    }

    /// The knee joint at `flexion_rad`. The trajectory is clamped to its fitted range (as on the
    /// device) and evaluated in `f64` from its coefficients.
    pub fn knee_joint(&self, flexion_rad: f64) -> Joint {
        match &self.knee {
            Knee::Fixed(j) => j.clone(),
            Knee::ContactPoints {
                trajectory: t,
                axes,
            } => {
                let lo = f64::from(t.flexion_min_rad);
                let hi = f64::from(t.flexion_max_rad);
                let theta = if flexion_rad.is_nan() {
                    0.0f64.clamp(lo, hi)
                } else {
                    flexion_rad.max(lo).min(hi)
                };
                let (thigh, shank) = (1, 2);
                let tibia = |p: &PointPath| {
                    Attached::new(
                        shank,
                        natural_point_from_scs(&self.params[shank], &path_f64(p, theta)),
                    )
                };
                let femur = |p: &PointPath| {
                    Attached::new(
                        thigh,
                        natural_point_from_scs_distal(&self.params[thigh], &path_f64(p, theta)),
                    )
                };
                joint::contact_points(
                    femur(&t.medial_femur),
                    tibia(&t.medial_tibia),
                    femur(&t.lateral_femur),
                    tibia(&t.lateral_tibia),
                    *axes,
                )
            }
        }
    }

    /// `Φ(Q) = [Φ_k; Φ_r]` (36 rows, module docs) at knee flexion `flexion_rad`.
    pub fn phi(&self, q: &DVector<f64>, flexion_rad: f64) -> Result<DVector<f64>, ModelError> {
        Ok(self.constraints(flexion_rad).phi(q)?)
    }

    /// `K(Q) = ∂Φ/∂Q` (36 × 48) at knee flexion `flexion_rad` (the contact points held fixed).
    pub fn jacobian(&self, q: &DVector<f64>, flexion_rad: f64) -> Result<DMatrix<f64>, ModelError> {
        Ok(self.constraints(flexion_rad).jacobian(q)?)
    }

    /// The constraints at one knee flexion, for repeated evaluation.
    pub fn constraints(&self, flexion_rad: f64) -> ConstraintSet<'_> {
        ConstraintSet {
            model: self,
            joints: self.joints(flexion_rad),
        }
    }

    /// The marker residuals `Φ_m = N_M Q − r_M` (3 per marker, model order) for `positions_m`
    /// given in model order; missing markers (`None`) give zero rows (in `Φ_m` and `K_m`).
    /// Returns `(Φ_m, K_m)`.
    pub fn marker_phi(
        &self,
        q: &DVector<f64>,
        positions_m: &[Option<Vector3<f64>>],
    ) -> Result<(DVector<f64>, DMatrix<f64>), ModelError> {
        segment::check_model_len(q.len(), self.params.len())?;
        let m = self.markers.len();
        let mut phi = DVector::zeros(3 * m);
        let mut k = DMatrix::zeros(3 * m, q.len());
        for (i, (marker, r)) in self.markers.iter().zip(positions_m).enumerate() {
            if let Some(r) = r {
                let a = Attached::new(marker.segment, marker.n);
                phi.fixed_rows_mut::<3>(3 * i)
                    .copy_from(&(a.point_m(q) - r));
                k.fixed_view_mut::<3, 12>(3 * i, 12 * marker.segment)
                    .copy_from(&super::interpolation::point_matrix(&marker.n));
            }
        }
        Ok((phi, k))
    }

    /// Initial coordinates from one frame's markers: per segment, the rigid fit of its
    /// reference-pose markers onto the visible ones applied to its reference coordinates.
    /// `None` for a segment with fewer than 3 visible (non-collinear) markers.
    pub fn initial_segment_q(&self, positions_m: &[Option<Vector3<f64>>]) -> Vec<Option<Q>> {
        (0..self.params.len())
            .map(|s| {
                let q_ref = &self.reference_q[s];
                let (local, global): (Vec<Point3<f64>>, Vec<Point3<f64>>) = self
                    .markers
                    .iter()
                    .zip(positions_m)
                    .filter(|(m, _)| m.segment == s)
                    .filter_map(|(m, r)| {
                        let r = (*r)?;
                        let local = super::interpolation::point_m(q_ref, &m.n);
                        Some((Point3::from(local), Point3::from(r)))
                    })
                    .unzip();
                let pose: Isometry3<f64> = rigid_fit(&local, &global)?;
                Some(Q::new(
                    pose.rotation * q_ref.u(),
                    (pose * Point3::from(q_ref.r_p_m())).coords,
                    (pose * Point3::from(q_ref.r_d_m())).coords,
                    pose.rotation * q_ref.w(),
                ))
            })
            .collect()
    }

    /// The segment coordinate system of segment `index` (SCS → lab).
    pub fn segment_frame(
        &self,
        q: &DVector<f64>,
        index: usize,
    ) -> Result<Isometry3<f64>, ModelError> {
        Ok(Q::of_model(q, index)?.frame()?)
    }

    /// Knee flexion (rad, positive in flexion): the first ZXY angle of the thigh → shank
    /// rotation of the segment frames ([`crate::contact_points::pose::knee_angles_deg`]).
    pub fn knee_flexion_rad(&self, q: &DVector<f64>) -> Result<f64, ModelError> {
        let thigh = self.segment_frame(q, 1)?;
        let shank = self.segment_frame(q, 2)?;
        let femur_to_tibia = shank.inverse() * thigh;
        Ok(
            crate::contact_points::pose::knee_angles_deg(&femur_to_tibia)
                .flexion_deg
                .to_radians(),
        )
    }
}

/// The Feikes 2003 mechanism with the knee centre as origin (module docs).
fn spp_joint(params: &[SegmentParameters], side: Side) -> Result<Joint, ModelError> {
    let geometry = SppGeometry::feikes2003();
    let spp = SppModel::new(geometry)?;
    let g = spp.geometry();
    let (thigh, shank) = (1, 2);
    let femur = |p: [f64; 3]| {
        Attached::new(
            thigh,
            natural_point_from_scs_distal(&params[thigh], &sided(p, side)),
        )
    };
    let tibia = |p: [f64; 3]| {
        Attached::new(
            shank,
            natural_point_from_scs(&params[shank], &sided(p, side)),
        )
    };
    let normal =
        |p: [f64; 3]| Attached::new(shank, params[shank].b_inv() * sided(p, side).normalize());
    let [r_med, r_lat] = spp.radii_m();
    let [l_acl, l_pcl, l_mcl] = spp.ligament_lengths_m();
    let condyle = |c: &crate::contact_points::spp::Condyle, radius_m| SphereOnPlane {
        centre: femur(c.sphere_centre_femur_m),
        plane_point: tibia(c.plane_point_tibia_m),
        normal: normal(c.plane_normal_tibia),
        radius_m,
    };
    Ok(joint::sphere_on_plane(
        condyle(&g.medial, r_med),
        condyle(&g.lateral, r_lat),
        [
            (femur(g.acl.femur_m), tibia(g.acl.tibia_m), l_acl),
            (femur(g.pcl.femur_m), tibia(g.pcl.tibia_m), l_pcl),
            (femur(g.mcl.femur_m), tibia(g.mcl.tibia_m), l_mcl),
        ],
    ))
}

/// The model's constraints at one knee flexion (the contact points evaluated once).
#[derive(Debug, Clone)]
pub struct ConstraintSet<'a> {
    model: &'a Model,
    joints: [Joint; 3],
}

impl ConstraintSet<'_> {
    /// The hip, knee and ankle joints.
    pub fn joints(&self) -> &[Joint; 3] {
        &self.joints
    }

    /// `Φ = [Φ_k; Φ_r]` (36 rows).
    pub fn phi(&self, q: &DVector<f64>) -> Result<DVector<f64>, MskError> {
        let (phi_r, _) = segment::rigid_constraints(q, &self.model.params)?;
        let mut out = DVector::zeros(CONSTRAINT_ROWS);
        let mut row = 0;
        for j in &self.joints {
            j.write_phi(q, &mut out.as_mut_slice()[row..row + j.rows()]);
            row += j.rows();
        }
        out.rows_mut(row, phi_r.len()).copy_from(&phi_r);
        Ok(out)
    }

    /// `K = ∂Φ/∂Q` (36 × 48).
    pub fn jacobian(&self, q: &DVector<f64>) -> Result<DMatrix<f64>, MskError> {
        let (_, k_r) = segment::rigid_constraints(q, &self.model.params)?;
        let mut k = DMatrix::zeros(CONSTRAINT_ROWS, q.len());
        let mut row = 0;
        for j in &self.joints {
            j.add_jacobian(q, &mut k, row);
            row += j.rows();
        }
        k.view_mut((row, 0), (k_r.nrows(), k_r.ncols()))
            .copy_from(&k_r);
        Ok(k)
    }

    /// `∂(Kᵀλ)/∂Q = Σ_j λ_j ∂²Φ_j/∂Q²` (48 × 48, constant in `Q`) for multipliers in row order.
    pub fn hessian_sum(&self, lambda: &DVector<f64>) -> Result<DMatrix<f64>, MskError> {
        if lambda.len() != CONSTRAINT_ROWS {
            return Err(MskError::LengthMismatch {
                what: "constraint multipliers",
                found: lambda.len(),
                expected: CONSTRAINT_ROWS,
            });
        }
        let joint_rows = ANKLE_ROWS.end;
        let mut h = segment::rigid_hessian_sum(&lambda.rows(joint_rows, 24).into_owned())?;
        let mut row = 0;
        for j in &self.joints {
            j.add_hessian_sum(&lambda.as_slice()[row..row + j.rows()], &mut h);
            row += j.rows();
        }
        Ok(h)
    }
}

#[cfg(test)]
pub(crate) mod tests;
