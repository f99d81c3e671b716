//! Marker placement (OpenSim's MarkerPlacer): model markers moved to where a static trial shows
//! them on the subject.
//!
//! A model's markers sit where the generic model's author put them; on a subject they are
//! elsewhere by a centimetre or more, which turns into joint-angle offsets. With a static trial:
//! 1. each marker's position is averaged over the chosen frames (missing samples left out);
//! 2. the multibody kinematic optimisation ([`super::mko`]) of that one averaged frame, with the
//!    given marker weights, gives the segments' poses `F_i` (SCS → lab) with the markers as they
//!    are;
//! 3. every marker that is not fixed is moved to its averaged position carried back into the
//!    reference configuration by its segment: `r ← F_i,ref · F_i⁻¹ · r_static`.
//!
//! The weights decide the static pose: OpenSim's set-up files
//! ([`crate::io::osim::scale::ScaleSetup::marker_weights`]) weigh bony landmarks 1000 times more
//! than cluster markers, so the pose follows the landmarks, where the model's author placed
//! the joints relative to them, and the clusters are moved to fit it. With equal weights the
//! pose is a least-squares compromise over all markers. Segment geometry and joint centres are
//! not changed.

use std::ops::Range;

use nalgebra::{Point3, Vector3};

use super::mko::{MkoError, MkoOptions, solve_trial};
use super::model::{KneeModel, Model, ModelError};
use super::reference::ReferencePose;
use crate::io::trial::Markers;

/// Why markers could not be placed.
#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    /// The model could not be built from the reference pose.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The static frame could not be solved at all.
    #[error(transparent)]
    Mko(#[from] MkoError),
    /// The static frame was solved without converging, or not at all.
    #[error("the static frame ({frames:?} of {trial}) was not solved: {status}")]
    NotSolved {
        /// The trial's name.
        trial: String,
        /// The frames averaged.
        frames: Range<usize>,
        /// The solver's status.
        status: &'static str,
    },
    /// The frame range is empty or past the trial's end.
    #[error("frames {frames:?} are not in {trial} ({count} frames)")]
    Frames {
        /// The trial's name.
        trial: String,
        /// The frames asked for.
        frames: Range<usize>,
        /// The trial's frame count.
        count: usize,
    },
}

/// What placement did.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// The reference pose with the markers moved.
    pub reference: ReferencePose,
    /// Per moved marker: label and how far it moved (m).
    pub moved_m: Vec<(String, f64)>,
    /// RMS marker residual of the static frame before placement (m).
    pub static_rms_m: f64,
}

/// Each label's position averaged over `frames` (m), `None` when never seen there.
fn averaged(markers: &Markers, frames: Range<usize>) -> Vec<Option<[f64; 3]>> {
    (0..markers.marker_count())
        .map(|m| {
            let mut sum = [0.0; 3];
            let mut n = 0usize;
            for f in frames.clone() {
                if let Some(p) = markers.get(f, m) {
                    for k in 0..3 {
                        sum[k] += p[k];
                    }
                    n += 1;
                }
            }
            (n > 0).then(|| sum.map(|s| s / n as f64))
        })
        .collect()
}

/// Moves the markers of `reference` (those for which `fixed` is false) to where the static
/// `trial` shows them, averaged over `frames`, the static pose solved with the marker `weights`
/// ([`Model::set_marker_weights`]; unlisted markers weigh 1) (module docs). `trial_name` names
/// it in errors. The reference's markers must all be seen in those frames
/// ([`super::mko::marker_map`]).
#[allow(clippy::too_many_arguments)]
pub fn place_markers(
    reference: &ReferencePose,
    knee: KneeModel,
    weights: &[(String, f64)],
    trial: &Markers,
    trial_name: &str,
    frames: Range<usize>,
    fixed: &dyn Fn(&str) -> bool,
) -> Result<Placement, PlacementError> {
    if frames.is_empty() || frames.end > trial.frame_count {
        return Err(PlacementError::Frames {
            trial: trial_name.to_string(),
            frames,
            count: trial.frame_count,
        });
    }
    let mean = averaged(trial, frames.clone());
    let one_frame = Markers {
        labels: trial.labels.clone(),
        rate_hz: trial.rate_hz,
        frame_count: 1,
        positions_m: mean.iter().map(|p| p.unwrap_or([f64::NAN; 3])).collect(),
    };
    let mut model = Model::from_reference(reference, knee)?;
    model.set_marker_weights(weights)?;
    let kin = solve_trial(&model, &one_frame, &MkoOptions::default(), |_| {})?;
    let frame = &kin.frames[0];
    if !frame.status.is_solved() {
        return Err(PlacementError::NotSolved {
            trial: trial_name.to_string(),
            frames,
            status: frame.status.as_str(),
        });
    }
    let static_rms_m = kin.marker_rms_m()[0];
    let reference_q = model.reference_q();
    let mut placed = reference.clone();
    let mut moved_m = Vec::new();
    for (i, segment) in placed.segments.iter_mut().enumerate() {
        let back =
            model.segment_frame(&reference_q, i)? * model.segment_frame(&frame.q, i)?.inverse();
        for (label, r) in &mut segment.markers {
            if fixed(label) {
                continue;
            }
            let Some(p) = one_frame.index_of(label).and_then(|k| mean[k]) else {
                continue;
            };
            let new: Vector3<f64> = (back * Point3::from(p)).coords;
            moved_m.push((label.clone(), (new - *r).norm()));
            *r = new;
        }
    }
    placed.source = format!(
        "{}, markers placed on {trial_name} frames {frames:?}",
        reference.source
    );
    Ok(Placement {
        reference: placed,
        moved_m,
        static_rms_m,
    })
}

/// Keeps only the markers whose label passes `keep` (e.g. those a gait trial has).
pub fn retain_markers(reference: &mut ReferencePose, keep: impl Fn(&str) -> bool) {
    for s in &mut reference.segments {
        s.markers.retain(|(label, _)| keep(label));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Side;
    use crate::io::osim::markers::read_marker_set;
    use crate::msk::from_osim::from_osim;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    /// gait2392's right leg, and a "static trial" of its own markers moved rigidly (the whole
    /// subject stands elsewhere), each marker then displaced by `offset(i)`.
    fn setup(offset: impl Fn(usize) -> Vector3<f64>) -> Option<(ReferencePose, Markers)> {
        let model =
            crate::io::osim::read(data_or_skip_opt("gait2392/gait2392_thelen2003muscle.osim")?)
                .unwrap();
        let set =
            read_marker_set(data_or_skip_opt("gait2392/gait2392_Scale_MarkerSet.xml")?).unwrap();
        let reference = from_osim(&model, &set, Side::Right).unwrap();
        let x = Isometry3::from_parts(
            Translation3::new(0.4, 0.02, -0.3),
            UnitQuaternion::from_euler_angles(0.05, 0.6, -0.1),
        );
        let all: Vec<(String, Vector3<f64>)> = reference
            .segments
            .iter()
            .flat_map(|s| s.markers.clone())
            .collect();
        let positions_m = all
            .iter()
            .enumerate()
            .map(|(i, (_, r))| ((x * Point3::from(*r)).coords + offset(i)).into())
            .collect::<Vec<[f64; 3]>>();
        let trial = Markers {
            labels: all.iter().map(|(l, _)| l.clone()).collect(),
            rate_hz: 60.0,
            frame_count: 1,
            positions_m,
        };
        Some((reference, trial))
    }

    fn data_or_skip_opt(relative: &str) -> Option<std::path::PathBuf> {
        crate::io::data::require(module_path!(), relative)
    }

    #[test]
    fn markers_already_in_place_do_not_move() {
        let Some((reference, trial)) = setup(|_| Vector3::zeros()) else {
            return;
        };
        let p = place_markers(
            &reference,
            KneeModel::Spp,
            &[],
            &trial,
            "synthetic",
            0..1,
            &|_| false,
        )
        .unwrap();
        // The reference pose satisfies every constraint but the generic (Feikes 2003) knee,
        // which it meets to a fraction of a millimetre: that, and only that, moves the markers.
        assert!(p.static_rms_m < 1e-3, "{}", p.static_rms_m);
        for (label, d) in &p.moved_m {
            assert!(*d < 2e-3, "{label}: {d}");
        }
    }

    #[test]
    fn placed_markers_fit_the_static_trial_exactly_and_fixed_ones_stay() {
        // Displacements of up to 2 cm, different for every marker.
        let offset = |i: usize| {
            let k = i as f64;
            0.02 * Vector3::new((1.3 * k).sin(), (0.7 * k + 1.0).cos(), (2.1 * k).sin())
        };
        let Some((reference, trial)) = setup(offset) else {
            return;
        };
        let fixed = |l: &str| l == "R.Heel";
        let p = place_markers(
            &reference,
            KneeModel::Spp,
            &[],
            &trial,
            "synthetic",
            0..1,
            &fixed,
        )
        .unwrap();
        assert!(p.static_rms_m > 5e-3, "{}", p.static_rms_m);
        assert!(p.moved_m.iter().all(|(l, _)| l != "R.Heel"));
        let heel = |r: &ReferencePose| {
            r.segments
                .iter()
                .flat_map(|s| &s.markers)
                .find(|(l, _)| l == "R.Heel")
                .unwrap()
                .1
        };
        assert_eq!(heel(&p.reference), heel(&reference));
        // Without the fixed marker, the placed model fits the static frame exactly: its markers
        // were put where the static pose carries them.
        let p = place_markers(
            &reference,
            KneeModel::Spp,
            &[],
            &trial,
            "synthetic",
            0..1,
            &|_| false,
        )
        .unwrap();
        let again = place_markers(
            &p.reference,
            KneeModel::Spp,
            &[],
            &trial,
            "synthetic",
            0..1,
            &|_| false,
        )
        .unwrap();
        assert!(again.static_rms_m < 1e-6, "{}", again.static_rms_m);
    }

    /// With the bony landmarks in place and the clusters displaced (2 cm), heavy landmark
    /// weights (1000, as in OpenSim's set-ups) keep the static pose on the landmarks: they barely
    /// move and the clusters take the displacement; with equal weights the pose compromises and
    /// the landmarks move too.
    #[test]
    fn heavy_landmarks_hold_the_static_pose() {
        let landmark = |l: &str| {
            ["ASIS", "Sacral", "Knee", "Ankle", "Heel", "Toe.Tip"]
                .iter()
                .any(|k| l.contains(k))
        };
        let labels = setup(|_| Vector3::zeros()).map(|(_, t)| t.labels);
        let Some(labels) = labels else {
            return;
        };
        let offset = |i: usize| {
            let k = i as f64;
            if landmark(&labels[i]) {
                Vector3::zeros()
            } else {
                0.02 * Vector3::new((1.3 * k).sin(), (0.7 * k + 1.0).cos(), (2.1 * k).sin())
            }
        };
        let Some((reference, trial)) = setup(offset) else {
            return;
        };
        let weights: Vec<(String, f64)> = labels
            .iter()
            .filter(|l| landmark(l))
            .map(|l| (l.clone(), 1000.0))
            .collect();
        let largest_landmark_move = |weights: &[(String, f64)]| {
            let p = place_markers(
                &reference,
                KneeModel::Spp,
                weights,
                &trial,
                "synthetic",
                0..1,
                &|_| false,
            )
            .unwrap();
            p.moved_m
                .iter()
                .filter(|(l, _)| landmark(l))
                .fold(0.0f64, |m, (_, d)| m.max(*d))
        };
        let (weighted, even) = (largest_landmark_move(&weights), largest_landmark_move(&[]));
        eprintln!("landmarks move {weighted} m weighted, {even} m unweighted");
        // The generic knee alone moves markers by up to 2 mm (the test above).
        assert!(weighted < 2e-3, "{weighted}");
        assert!(even > 2.0 * weighted.max(2e-3), "{even} vs {weighted}");
        assert_eq!(
            place_markers(
                &reference,
                KneeModel::Spp,
                &[("R.Heel".into(), -1.0)],
                &trial,
                "synthetic",
                0..1,
                &|_| false,
            )
            .unwrap_err()
            .to_string(),
            "marker R.Heel: weight -1 is not a finite number > 0"
        );
    }

    #[test]
    fn bad_frame_ranges_are_errors() {
        let Some((reference, trial)) = setup(|_| Vector3::zeros()) else {
            return;
        };
        for frames in [0..0, 0..2] {
            let e = place_markers(
                &reference,
                KneeModel::Spp,
                &[],
                &trial,
                "static.trc",
                frames,
                &|_| false,
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("static.trc") && e.contains("1 frames"), "{e}");
        }
    }
}
