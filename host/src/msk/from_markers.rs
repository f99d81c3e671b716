//! Path (a): a leg's [`ReferencePose`] from the markers of a movement trial alone, for subjects
//! without a static trial (JW of the Grand Challenge: no epicondyle or malleolus markers).
//!
//! # Method
//! 1. **Cluster poses** ([`cluster_frames`]): pelvis (both ASIS, both PSIS, sacrum), thigh,
//!    shank and foot clusters in every frame.
//! 2. **Reference frame**: the first frame in which every marker used is visible.
//! 3. **Hip centre**: the Harrington et al. 2007 regression ([`hip_centre_regression`]) from the
//!    pelvic width and depth. A functional (SCoRE) centre needs hip motion about several axes;
//!    in level gait the hip moves mostly in flexion, so the regression is the better-determined
//!    choice (Harrington et al. found it the most accurate of the regressions).
//! 4. **Knee axis**: SARA ([`sara`]) between the thigh and shank clusters over the trial (gait
//!    flexes the knee 0–65°, a well-excited hinge). **Knee centre**: the point of that axis
//!    nearest to the hip centre, i.e. where the femoral mechanical axis meets the flexion axis
//!    at right angles (no epicondyle markers to locate it along the axis).
//! 5. **Ankle axis**: SARA between the shank and foot clusters. **Ankle centre**: the point of
//!    that axis nearest to the knee centre (the tibial mechanical axis meets it at right angles;
//!    no malleolus markers).
//! 6. **Toe point**: the mid-point of the medial and lateral toe markers (about the metatarsal
//!    heads).
//!
//! # Segments (reference frame, lab coordinates)
//! - pelvis: `r_D` = hip centre, `r_P` = the point at the height of the ASIS mid-point above the
//!   hip centre along the pelvis's superior axis (so that `v` is that axis), `u` = pelvis X
//!   (anterior), `w` = pelvis Z (to the right) of the ISB frame ([`pelvis_frame`]);
//! - thigh: hip → knee centre, `w` = knee axis pointing to the subject's right, `u = v × w`
//!   normalised (anterior, perpendicular to the long axis);
//! - shank: knee → ankle centre, same `w`, `u = v × w` normalised;
//! - foot: ankle centre → toe point, `w` = ankle axis to the right, `u` = the heel → toe
//!   direction made perpendicular to `w` (anterior).
//!
//! The patella marker is not used by the thigh (it moves on the femur).

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use super::joint_centre::{
    JointCentreError, PelvisMarkers, cluster_frames, hip_centre_regression, paired_frames,
    pelvis_frame, sara,
};
use super::reference::{ReferencePose, SegmentGeometry, SegmentKind};
use crate::Side;
use crate::io::trial::Markers;

pub use super::marker_set::MarkerLabels;

/// Why path (a) failed.
#[derive(Debug, thiserror::Error)]
pub enum FromMarkersError {
    /// Labels the trial does not have.
    #[error("path (a): the trial has no marker(s) {}", .0.join(", "))]
    MissingMarkers(Vec<String>),
    /// The marker set's roles the trial cannot fill (the message is the whole story: not a
    /// `source`, so that error chains do not print it twice).
    #[error("path (a): {0}")]
    MarkerSet(super::marker_set::MissingMarkers),
    /// No frame shows every marker used.
    #[error("path (a): no frame shows all of {}", .0.join(", "))]
    NoCompleteFrame(Vec<String>),
    /// A cluster could not be posed in the reference frame.
    #[error("path (a): the {0} cluster has no pose in the reference frame")]
    NoClusterPose(&'static str),
    /// A joint-centre method failed.
    #[error("path (a), {joint}: {source}")]
    JointCentre {
        /// "hip", "knee" or "ankle".
        joint: &'static str,
        /// What failed.
        source: JointCentreError,
    },
    /// The geometry is degenerate (e.g. a hip centre on the knee axis).
    #[error("path (a): {0}")]
    Degenerate(&'static str),
}

impl From<super::marker_set::MissingMarkers> for FromMarkersError {
    fn from(e: super::marker_set::MissingMarkers) -> Self {
        Self::MarkerSet(e)
    }
}

/// What path (a) found besides the pose, for reports.
#[derive(Debug, Clone, PartialEq)]
pub struct FromMarkersReport {
    /// The reference frame (0-based).
    pub reference_frame: usize,
    /// SARA `σ₆/σ₅` of the knee (near 0: a clean hinge).
    pub knee_hinge_ratio: f64,
    /// SARA `σ₆/σ₅` of the ankle.
    pub ankle_hinge_ratio: f64,
    /// SARA residual RMS of the knee (m).
    pub knee_residual_m: f64,
    /// SARA residual RMS of the ankle (m).
    pub ankle_residual_m: f64,
}

fn track(markers: &Markers, labels: &[String]) -> Vec<Vec<Option<[f64; 3]>>> {
    let idx: Vec<Option<usize>> = labels.iter().map(|l| markers.index_of(l)).collect();
    (0..markers.frame_count)
        .map(|f| {
            idx.iter()
                .map(|i| i.and_then(|i| markers.get(f, i)))
                .collect()
        })
        .collect()
}

/// The point of the line `(p, d)` nearest to `x`.
fn foot_of_perpendicular(
    p: &Point3<f64>,
    d: &Unit<Vector3<f64>>,
    x: &Vector3<f64>,
) -> Vector3<f64> {
    p.coords + d.as_ref() * d.dot(&(x - p.coords))
}

/// Builds the reference pose of `side` from `markers` (module docs).
pub fn reference_from_markers(
    markers: &Markers,
    labels: &MarkerLabels,
    side: Side,
) -> Result<(ReferencePose, FromMarkersReport), FromMarkersError> {
    // Each label once (a sacrum may stand for both PSIS, a toe marker for both toes).
    let unique = |labels: Vec<&String>| {
        let mut out: Vec<String> = Vec::with_capacity(labels.len());
        for l in labels {
            if !out.contains(l) {
                out.push(l.clone());
            }
        }
        out
    };
    let pelvis_labels = unique(
        labels
            .pelvis_landmarks
            .iter()
            .chain(&labels.pelvis_extra)
            .collect(),
    );
    let all = unique(
        pelvis_labels
            .iter()
            .chain(&labels.thigh)
            .chain(&labels.shank)
            .chain(&labels.foot)
            .chain(std::iter::once(&labels.heel))
            .chain(&labels.toes)
            .collect(),
    );
    let missing: Vec<String> = all
        .iter()
        .filter(|l| markers.index_of(l).is_none())
        .cloned()
        .collect();
    if !missing.is_empty() {
        return Err(FromMarkersError::MissingMarkers(missing));
    }
    let complete = track(markers, &all);
    let f = complete
        .iter()
        .position(|frame| frame.iter().all(Option::is_some))
        .ok_or_else(|| FromMarkersError::NoCompleteFrame(all.clone()))?;
    let at = |label: &String| -> Vector3<f64> {
        // Present and visible in frame f (checked above).
        markers
            .index_of(label)
            .and_then(|i| markers.get(f, i))
            .map(Vector3::from)
            .unwrap_or_else(|| Vector3::repeat(f64::NAN))
    };
    let p = |label: &String| Point3::from(at(label));
    let landmarks = PelvisMarkers {
        r_asis_m: p(&labels.pelvis_landmarks[0]),
        l_asis_m: p(&labels.pelvis_landmarks[1]),
        r_psis_m: p(&labels.pelvis_landmarks[2]),
        l_psis_m: p(&labels.pelvis_landmarks[3]),
    };
    let hip_err = |source| FromMarkersError::JointCentre {
        joint: "hip",
        source,
    };
    let pelvis = pelvis_frame(&landmarks).map_err(hip_err)?;
    let hip = hip_centre_regression(&landmarks, side)
        .map_err(hip_err)?
        .centre_global_m
        .coords;
    let right = pelvis.rotation * Vector3::z();
    let up = pelvis.rotation * Vector3::y();

    let thigh_frames = cluster_frames(&track(markers, &labels.thigh));
    let shank_frames = cluster_frames(&track(markers, &labels.shank));
    let foot_frames = cluster_frames(&track(markers, &labels.foot));
    let pose = |frames: &[Option<Isometry3<f64>>], name| {
        frames
            .get(f)
            .copied()
            .flatten()
            .ok_or(FromMarkersError::NoClusterPose(name))
    };
    let (thigh_f, shank_f) = (pose(&thigh_frames, "thigh")?, pose(&shank_frames, "shank")?);
    pose(&foot_frames, "foot")?;
    let hinge = |a: &[Option<Isometry3<f64>>],
                 b: &[Option<Isometry3<f64>>],
                 joint,
                 frame_a: &Isometry3<f64>| {
        let pairs = paired_frames(a, b);
        let s = sara(&pairs.a, &pairs.b)
            .map_err(|source| FromMarkersError::JointCentre { joint, source })?;
        let (point, dir) = s.axis_global(frame_a);
        let dir = if dir.dot(&right) < 0.0 { -dir } else { dir };
        Ok::<_, FromMarkersError>((point, dir, s.hinge_ratio, s.residual_rms_m))
    };
    let (knee_p, knee_axis, knee_ratio, knee_res) =
        hinge(&thigh_frames, &shank_frames, "knee", &thigh_f)?;
    let knee = foot_of_perpendicular(&knee_p, &knee_axis, &hip);
    let (ankle_p, ankle_axis, ankle_ratio, ankle_res) =
        hinge(&shank_frames, &foot_frames, "ankle", &shank_f)?;
    let ankle = foot_of_perpendicular(&ankle_p, &ankle_axis, &knee);
    let toe = 0.5 * (at(&labels.toes[0]) + at(&labels.toes[1]));
    let heel = at(&labels.heel);

    let unit = |v: Vector3<f64>, what| {
        Unit::try_new(v, 1e-9)
            .map(Unit::into_inner)
            .ok_or(FromMarkersError::Degenerate(what))
    };
    let pelvis_top = hip + up * up.dot(&(pelvis.translation.vector - hip));
    let thigh_u = unit(
        (hip - knee).cross(&knee_axis),
        "the knee axis is along the thigh",
    )?;
    let shank_u = unit(
        (knee - ankle).cross(&knee_axis),
        "the knee axis is along the shank",
    )?;
    let heel_toe = toe - heel;
    let foot_u = unit(
        heel_toe - ankle_axis.as_ref() * ankle_axis.dot(&heel_toe),
        "the heel–toe line is along the ankle axis",
    )?;
    let cluster = |names: &[String]| names.iter().map(|n| (n.clone(), at(n))).collect::<Vec<_>>();
    let segment = |kind, proximal_m, distal_m, u, w, markers| SegmentGeometry {
        kind,
        proximal_m,
        distal_m,
        u,
        w,
        markers,
    };
    let pose = ReferencePose {
        side,
        segments: vec![
            segment(
                SegmentKind::Pelvis,
                pelvis_top,
                hip,
                pelvis.rotation * Vector3::x(),
                right,
                cluster(&pelvis_labels),
            ),
            segment(
                SegmentKind::Thigh,
                hip,
                knee,
                thigh_u,
                knee_axis.into_inner(),
                cluster(&labels.thigh),
            ),
            segment(
                SegmentKind::Shank,
                knee,
                ankle,
                shank_u,
                knee_axis.into_inner(),
                cluster(&labels.shank),
            ),
            segment(
                SegmentKind::Foot,
                ankle,
                toe,
                foot_u,
                ankle_axis.into_inner(),
                cluster(&labels.foot),
            ),
        ],
        source: format!(
            "markers at frame {f} (Harrington hip, SARA knee and ankle axes, centres at the \
             mechanical axes)"
        ),
    };
    Ok((
        pose,
        FromMarkersReport {
            reference_frame: f,
            knee_hinge_ratio: knee_ratio,
            ankle_hinge_ratio: ankle_ratio,
            knee_residual_m: knee_res,
            ankle_residual_m: ankle_res,
        },
    ))
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::mko::tests::{hinge_motion, markers_of, synthetic_motion};
    use crate::msk::model::{KneeModel, Model};
    use crate::msk::test_support::synthetic_reference;

    /// Markers of a leg whose knee and ankle are hinges about the lab Z axis through known
    /// centres: path (a) recovers both axes (through the true centres, to 1e-6 m) and puts the
    /// knee centre where the hip's perpendicular meets the axis.
    #[test]
    fn recovers_the_knee_axis_of_a_synthetic_leg() {
        let model =
            Model::from_reference(&synthetic_reference(Side::Right), KneeModel::Spp).unwrap();
        let motion = hinge_motion(&model, 40);
        let mut markers = markers_of(&model, &motion);
        // Path (a) needs toe markers and a heel: reuse foot markers under the JW names.
        let rename = |m: &mut Markers, from: &str, to: &str| {
            let i = m.index_of(from).unwrap();
            m.labels[i] = to.into();
        };
        rename(&mut markers, "RMidfootMedial", "RToeMedial");
        rename(&mut markers, "RMidfootLateral", "RToeLateral");
        let labels = MarkerLabels {
            pelvis_landmarks: ["RAsis", "LAsis", "RPsis", "LPsis"].map(String::from),
            pelvis_extra: vec!["Sacral".into()],
            thigh: vec![
                "RThighSuperior".into(),
                "RThighInferior".into(),
                "RThighLateral".into(),
            ],
            shank: vec![
                "RShankSuperior".into(),
                "RShankInferior".into(),
                "RShankLateral".into(),
            ],
            foot: vec![
                "RHeel".into(),
                "RToe".into(),
                "RToeMedial".into(),
                "RToeLateral".into(),
            ],
            heel: "RHeel".into(),
            toes: ["RToeMedial".into(), "RToeLateral".into()],
            ..MarkerLabels::default()
        };
        let (pose, report) = reference_from_markers(&markers, &labels, Side::Right).unwrap();
        assert_eq!(report.reference_frame, 0);
        // The model's knee centre in frame 0 lies on the recovered knee axis.
        let q = &motion[0];
        let knee_true = crate::msk::segment::Q::of_model(q, 2).unwrap().r_p_m();
        let thigh = &pose.segments[1];
        let d = thigh.w;
        let off = (knee_true - thigh.distal_m) - d * d.dot(&(knee_true - thigh.distal_m));
        assert!(
            off.norm() < 1e-6,
            "knee centre {:e} m off the axis",
            off.norm()
        );
        // The hinge is the lab Z axis of the reference pose, carried by the thigh: its w.
        let w_true = crate::msk::segment::Q::of_model(q, 1).unwrap().w();
        assert!((d - w_true).norm() < 1e-6, "knee axis {d}");
        let hip = thigh.proximal_m;
        assert!(d.dot(&(hip - thigh.distal_m)).abs() < 1e-9);
        let ankle_true = crate::msk::segment::Q::of_model(q, 3).unwrap().r_p_m();
        let foot = &pose.segments[3];
        let off =
            (ankle_true - foot.proximal_m) - foot.w * foot.w.dot(&(ankle_true - foot.proximal_m));
        assert!(
            off.norm() < 1e-6,
            "ankle centre {:e} m off the axis",
            off.norm()
        );
        assert!(
            report.knee_hinge_ratio < 1e-6 && report.knee_residual_m < 1e-9,
            "{report:?}"
        );
        // The recovered pose builds a model.
        Model::from_reference(&pose, KneeModel::Spp).unwrap();
    }

    #[test]
    fn missing_labels_are_named() {
        let model =
            Model::from_reference(&synthetic_reference(Side::Right), KneeModel::Spp).unwrap();
        let markers = markers_of(&model, &synthetic_motion(&model, 3));
        let e = reference_from_markers(
            &markers,
            &MarkerLabels::grand_challenge(Side::Right),
            Side::Right,
        )
        .unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("RToeMedial") && text.contains("RHindfoot"),
            "{text}"
        );
    }
}
