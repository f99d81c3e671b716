//! Per-frame inverse dynamics of a gait trial up to the knee: knee flexion and the
//! intersegmental knee load in the tibia frame.
//!
//! # Pipeline ([`run_trial`])
//! 1. **Kinematics**, path (a): the leg's reference pose from the trial's markers
//!    ([`crate::msk::from_markers`]), the model ([`Model`]) and the multibody kinematic
//!    optimisation of every frame ([`crate::msk::mko`]). Every frame must be solved (the
//!    derivatives are filtered over the whole trial): the first that is not is an error.
//! 2. **Consistent `Q̇`, `Q̈`** ([`crate::msk::derivatives`]): zero-lag Butterworth at
//!    `cutoff_hz` (6 Hz by default), central differences, projection on the null space of the
//!    model's constraint Jacobian `K(Q)` (evaluated with the knee points at each `Q`'s flexion).
//! 3. **Ground reaction**: the plate the leg stands on ([`crate::msk::stance::detect_stance`], 20 N)
//!    low-passed with the **same** cutoff as the coordinates, CoP and free moment recomputed
//!    ([`crate::io::trial::filtered_ground_reaction`]). It is applied to the foot at the
//!    stance frames only (the filter spreads the heel-strike step a few frames outside stance,
//!    where the foot is in the air); the other plates are not the leg's.
//! 4. **Segment inertia**: Dumas, Chèze & Verriest 2007 (J Biomech 40:543) for the shank and
//!    the foot, scaled by the body mass and the model's segment lengths (shank: knee to ankle
//!    centre; foot: ankle centre to the mid-point of the toe markers, close to the paper's
//!    mid-metatarsal heads) ([`crate::msk::segment_inertia`]).
//! 5. **Newton–Euler** from the foot up to the knee ([`crate::msk::newton_euler::knee_loads`]),
//!    gravity `(0, 0, −9.81)` m/s² (C3D lab, Z up).
//!
//! # Outside stance
//! In swing there is no ground reaction: the knee load is the shank and foot's weight and
//! inertial load. It is well defined, so every frame of the trial is computed; the frames carry
//! [`KneeFrame::in_stance`].
//!
//! # The knee load, as the device sees it
//! [`KneeLoads`] gives the force **of the thigh on the shank** at the knee centre (shank SCS
//! origin) and the external moment about that point, on the tibia SCS axes (X anterior,
//! Y proximal, Z to the subject's right, lateral for a right knee): the device estimator's input
//! (the conventions of [`genu_core::reduced`]) once the moment is made internal,
//! `M = −M_ext`, so that `M_z = KFM` (extending) and, on the right leg, `M_x = −KAM`.

use std::path::PathBuf;

use nalgebra::{DMatrix, DVector, Vector3};

use crate::Side;
use crate::io::c3d::{C3dError, read_c3d};
use crate::io::osim::trial::OpensimTrial;
use crate::io::trial::{DEFAULT_COP_THRESHOLD_N, Trial};
use crate::io::trial::{GroundReactionError, Wrench, filtered_ground_reaction};
use crate::msk::MskError;
use crate::msk::angles::leg_angles;
use crate::msk::derivatives::{
    DEFAULT_CUTOFF_HZ, DerivativeConfig, DerivativeError, Derivatives, consistent_derivatives,
};
use crate::msk::from_markers::{FromMarkersError, MarkerLabels, reference_from_markers};
use crate::msk::inertia::InertialParameters;
use crate::msk::marker_set::MarkerSet;
use crate::msk::mko::{FrameStatus, Kinematics, MkoError, MkoOptions, solve_trial};
use crate::msk::model::{KneeModel, Model, ModelError};
use crate::msk::newton_euler::{KneeLoads, SegmentMotion, knee_loads_with};
use crate::msk::orthosis::{BraceLoads, Orthosis, OrthosisError};
use crate::msk::osim_leg::{LegTrial, OsimLeg};
use crate::msk::reference::SegmentKind;
use crate::msk::segment::Q;
use crate::msk::segment_inertia::{Sex, dumas2007};
use crate::msk::stance::{Stance, detect_stance};

/// JW's body mass (kg), from the data README (Fregly et al. 2012: 66.7 kg, male).
pub const JW_BODY_MASS_KG: f64 = 66.7;

/// Gravity in the C3D lab frame (Z up), m/s² ([`crate::io::implant::GRAVITY_M_S2`]).
pub const GRAVITY_LAB_M_S2: [f64; 3] = [0.0, 0.0, -crate::io::implant::GRAVITY_M_S2];

/// The subject and the processing choices.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseDynamicsOptions {
    /// Body mass (kg).
    pub body_mass_kg: f64,
    /// Which Dumas 2007 table.
    pub sex: Sex,
    /// The leg.
    pub side: Side,
    /// Low-pass cutoff of the coordinates and of the ground reaction (Hz); `None`: unfiltered.
    pub cutoff_hz: Option<f64>,
    /// Plate normal force above which the foot is loaded (N).
    pub threshold_n: f64,
    /// An unloader orthosis worn on the leg ([`crate::msk::orthosis`]): its straps load the
    /// thigh and the shank at every frame. `None`: no brace.
    pub orthosis: Option<Orthosis>,
}

impl InverseDynamicsOptions {
    /// JW of the Grand Challenge: 66.7 kg, male, right leg, 6 Hz, 20 N.
    pub fn jw() -> Self {
        Self {
            body_mass_kg: JW_BODY_MASS_KG,
            sex: Sex::Male,
            side: Side::Right,
            cutoff_hz: Some(DEFAULT_CUTOFF_HZ),
            threshold_n: DEFAULT_COP_THRESHOLD_N,
            orthosis: None,
        }
    }
}

/// Why the inverse dynamics of a trial failed.
#[derive(Debug, thiserror::Error)]
pub enum ForcesError {
    /// The C3D file cannot be read.
    #[error(transparent)]
    C3d(#[from] C3dError),
    /// No reference pose from the markers (the reason follows as the error's source).
    #[error("{}: no reference pose", path.display())]
    Reference {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: FromMarkersError,
    },
    /// The model cannot be built.
    #[error("{}: model: {source}", path.display())]
    Model {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: ModelError,
    },
    /// The kinematic optimisation failed as a whole.
    #[error("{}: kinematics: {source}", path.display())]
    Kinematics {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: MkoError,
    },
    /// A frame's kinematics is not solved, so the trial cannot be differentiated.
    #[error("{}: frame {frame}: kinematics {}", path.display(), status.as_str())]
    Unsolved {
        /// The trial.
        path: PathBuf,
        /// 0-based frame.
        frame: usize,
        /// Its status.
        status: FrameStatus,
    },
    /// No force plate is loaded under the leg's foot.
    #[error("{}: no force-plate contact for the {side} leg (normal force > {threshold_n} N near its foot markers)", path.display())]
    NoStance {
        /// The trial.
        path: PathBuf,
        /// "right" or "left".
        side: &'static str,
        /// The threshold used (N).
        threshold_n: f64,
    },
    /// No external force of an OpenSim-format trial acts on the leg's foot.
    #[error(
        "{}: no external force acts on the {side} foot (the ExternalLoads apply forces to {bodies}); \
         check the ExternalLoads file or --side",
        path.display()
    )]
    NoFootForce {
        /// The trial.
        path: PathBuf,
        /// "right" or "left".
        side: &'static str,
        /// The bodies the forces act on.
        bodies: String,
    },
    /// The stance plate has no usable geometry.
    #[error("{}: force plate {plate} has degenerate corners", path.display())]
    Plate {
        /// The trial.
        path: PathBuf,
        /// 1-based plate number.
        plate: usize,
    },
    /// Differentiating the coordinates failed.
    #[error("{}: derivatives: {source}", path.display())]
    Derivatives {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: DerivativeError,
    },
    /// Filtering the ground reaction failed.
    #[error("{}: {source}", path.display())]
    GroundReaction {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: GroundReactionError,
    },
    /// Bad subject data (body mass) or degenerate segment geometry.
    #[error("{}: segment inertia: {source}", path.display())]
    Inertia {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: MskError,
    },
    /// A muscle path cannot be evaluated at a frame.
    #[error("{}: frame {frame}: muscles: {source}", path.display())]
    Muscle {
        /// The trial.
        path: PathBuf,
        /// 0-based frame.
        frame: usize,
        /// Why (names the muscle).
        source: crate::msk::muscle::MuscleError,
    },
    /// The muscle model cannot be placed on the leg.
    #[error("{}: muscle model: {source}", path.display())]
    MuscleModel {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: Box<crate::msk::leg::LegError>,
    },
    /// The static optimisation cannot be set up (configuration, strengths).
    #[error("{}: static optimisation: {source}", path.display())]
    StaticOpt {
        /// The trial.
        path: PathBuf,
        /// Why.
        source: crate::msk::static_opt::StaticOptError,
    },
    /// The orthosis does not fit the leg (a strap beyond its segment).
    #[error(transparent)]
    Orthosis(#[from] OrthosisError),
    /// Newton–Euler failed at a frame (degenerate coordinates).
    #[error("{}: frame {frame}: inverse dynamics: {source}", path.display())]
    Frame {
        /// The trial.
        path: PathBuf,
        /// 0-based frame.
        frame: usize,
        /// Why.
        source: MskError,
    },
}

/// One frame's knee outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KneeFrame {
    /// 0-based point frame of the trial.
    pub frame: usize,
    /// Its time (s, the C3D's clock).
    pub time_s: f64,
    /// Knee flexion (rad, positive in flexion; [`Model::knee_flexion_rad`]).
    pub flexion_rad: f64,
    /// Whether the frame is in the leg's stance (the ground reaction is applied).
    pub in_stance: bool,
    /// The filtered ground reaction on the foot (lab), at stance frames.
    pub ground: Option<Wrench>,
    /// Knee force and external moments (tibia SCS), the orthosis's loads included.
    pub loads: KneeLoads,
    /// The orthosis's loads on the thigh and the shank; `None` without a brace or where its
    /// moment is 0.
    pub brace: Option<BraceLoads>,
}

/// The inverse dynamics of a trial.
#[derive(Debug, Clone, PartialEq)]
pub struct KneeInverseDynamics {
    /// The leg's stance on its plate (0-based plate index, frames inclusive).
    pub stance: Stance,
    /// Every frame of the trial, in order.
    pub frames: Vec<KneeFrame>,
    /// Consistent `Q̇`, `Q̈` of every frame (the model's 48 coordinates).
    pub derivatives: Derivatives,
    /// Shank and foot inertial parameters used.
    pub inertia: [InertialParameters; 2],
}

impl KneeInverseDynamics {
    /// The stance frames, in order.
    pub fn stance_frames(&self) -> impl Iterator<Item = &KneeFrame> {
        self.frames.iter().filter(|f| f.in_stance)
    }
}

/// The model's constraint Jacobian at `q`, the knee points at `q`'s own flexion.
fn jacobian(model: &Model, q: &DVector<f64>) -> Result<DMatrix<f64>, MskError> {
    let flexion = model.knee_flexion_rad(q).map_err(|e| match e {
        ModelError::Coordinates(m) => m,
        _ => MskError::DegenerateQ {
            reason: "knee flexion undefined",
        },
    })?;
    model.constraints(flexion).jacobian(q)
}

/// The inverse dynamics of `trial` with its solved `kinematics` on `model` (module docs);
/// `foot_markers` find the plate the leg stands on.
pub fn knee_inverse_dynamics(
    trial: &Trial,
    model: &Model,
    kinematics: &Kinematics,
    foot_markers: &[&str],
    options: &InverseDynamicsOptions,
) -> Result<KneeInverseDynamics, ForcesError> {
    let path = || trial.source.clone();
    if let Some((frame, f)) = kinematics
        .frames
        .iter()
        .enumerate()
        .find(|(_, f)| !f.status.is_solved())
    {
        return Err(ForcesError::Unsolved {
            path: path(),
            frame,
            status: f.status,
        });
    }
    let stance = detect_stance(trial, foot_markers, options.threshold_n).ok_or_else(|| {
        ForcesError::NoStance {
            path: path(),
            side: options.side.name(),
            threshold_n: options.threshold_n,
        }
    })?;
    let plate = &trial.plates[stance.plate];
    let up = plate.up().ok_or_else(|| ForcesError::Plate {
        path: path(),
        plate: stance.plate + 1,
    })?;
    let raw = plate.frames(&trial.analog, options.threshold_n);
    let ground = filtered_ground_reaction(
        &raw,
        up,
        plate.centre_m(),
        trial.rate_hz(),
        options.cutoff_hz,
        options.threshold_n,
    )
    .map_err(|source| ForcesError::GroundReaction {
        path: path(),
        source,
    })?;

    let q: Vec<DVector<f64>> = kinematics.frames.iter().map(|f| f.q.clone()).collect();
    let derivatives = consistent_derivatives(
        &q,
        trial.rate_hz(),
        &DerivativeConfig {
            cutoff_hz: options.cutoff_hz,
        },
        |x| jacobian(model, x),
    )
    .map_err(|source| ForcesError::Derivatives {
        path: path(),
        source,
    })?;

    let (thigh, shank, foot) = (
        model.segment_index(SegmentKind::Thigh),
        model.segment_index(SegmentKind::Shank),
        model.segment_index(SegmentKind::Foot),
    );
    let params = model.parameters();
    if let Some(o) = &options.orthosis {
        o.check_segments(params[thigh].length_m(), params[shank].length_m())?;
    }
    let inertia_of = |index: usize, kind: SegmentKind| {
        dumas2007(
            kind,
            options.sex,
            options.side,
            options.body_mass_kg,
            params[index].length_m(),
        )
        .map_err(|source| ForcesError::Inertia {
            path: path(),
            source,
        })
    };
    let shank_inertia = inertia_of(shank, SegmentKind::Shank)?;
    let foot_inertia = inertia_of(foot, SegmentKind::Foot)?;
    let gravity = Vector3::from(GRAVITY_LAB_M_S2);

    let mut frames = Vec::with_capacity(q.len());
    for (frame, qf) in q.iter().enumerate() {
        let at = |source| ForcesError::Frame {
            path: path(),
            frame,
            source,
        };
        let segment = |v: &DVector<f64>, i: usize| Q::of_model(v, i).map_err(at);
        let (q_dot, q_ddot) = (&derivatives.q_dot[frame], &derivatives.q_ddot[frame]);
        let (qs, qs_dot, qs_ddot) = (
            segment(qf, shank)?,
            segment(q_dot, shank)?,
            segment(q_ddot, shank)?,
        );
        let (qf_, qf_dot, qf_ddot) = (
            segment(qf, foot)?,
            segment(q_dot, foot)?,
            segment(q_ddot, foot)?,
        );
        let in_stance = (stance.start_frame..=stance.end_frame).contains(&frame);
        let ground = if in_stance {
            ground.get(frame).copied().flatten()
        } else {
            None
        };
        let foot_motion = SegmentMotion {
            q: &qf_,
            q_dot: &qf_dot,
            q_ddot: &qf_ddot,
            params: &params[foot],
            inertia: &foot_inertia,
        };
        let shank_motion = SegmentMotion {
            q: &qs,
            q_dot: &qs_dot,
            q_ddot: &qs_ddot,
            params: &params[shank],
            inertia: &shank_inertia,
        };
        let brace = match &options.orthosis {
            Some(o) => {
                let adduction_rad = if o.moment.needs_adduction() {
                    let angles = leg_angles(model, qf).map_err(|e| match e {
                        ModelError::Coordinates(m) => at(m),
                        other => ForcesError::Model {
                            path: path(),
                            source: other,
                        },
                    })?;
                    angles.knee.adduction_deg.to_radians()
                } else {
                    0.0
                };
                let moment = o
                    .moment
                    .at(kinematics.frames[frame].knee_flexion_rad, adduction_rad);
                o.loads(&segment(qf, thigh)?, &qs, options.side, moment)
                    .map_err(at)?
            }
            None => None,
        };
        let shank_external: &[Wrench] = match &brace {
            Some(b) => &b.shank,
            None => &[],
        };
        let loads = knee_loads_with(
            &foot_motion,
            &shank_motion,
            ground.as_slice(),
            shank_external,
            &gravity,
            options.side,
        )
        .map_err(at)?;
        frames.push(KneeFrame {
            frame,
            time_s: trial.frame_time_s(frame),
            flexion_rad: kinematics.frames[frame].knee_flexion_rad,
            in_stance,
            ground,
            loads,
            brace,
        });
    }
    Ok(KneeInverseDynamics {
        stance,
        frames,
        derivatives,
        inertia: [shank_inertia, foot_inertia],
    })
}

/// A trial whose kinematics leave frames unsolved (the leg leaves the capture volume, as on
/// stairs) cut to its longest run of solved frames, with a note; `None` when every frame is
/// solved or no run has the [`MIN_CUT_FRAMES`] the filter needs. The derivatives are filtered
/// over the whole trial, so every frame of it must be solved (module docs).
fn cut_to_solved(trial: &Trial, kinematics: &Kinematics) -> Option<(Trial, Kinematics, String)> {
    let solved: Vec<bool> = kinematics
        .frames
        .iter()
        .map(|f| f.status.is_solved())
        .collect();
    if solved.iter().all(|&s| s) {
        return None;
    }
    let (mut best, mut start) = ((0, 0), None);
    for (i, &s) in solved.iter().chain(std::iter::once(&false)).enumerate() {
        match (s, start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                if i - a > best.1 - best.0 {
                    best = (a, i);
                }
                start = None;
            }
            _ => {}
        }
    }
    let (a, b) = best;
    if b - a < MIN_CUT_FRAMES {
        return None;
    }
    let n = trial.markers.labels.len();
    let mut cut = trial.clone();
    cut.markers.frame_count = b - a;
    cut.markers.positions_m = trial.markers.positions_m[a * n..b * n].to_vec();
    let k = trial.analog.samples_per_frame;
    for channel in &mut cut.analog.samples {
        let (from, to) = ((a * k).min(channel.len()), (b * k).min(channel.len()));
        *channel = channel[from..to].to_vec();
    }
    cut.first_frame = trial.first_frame + a;
    let cut_kinematics = Kinematics {
        marker_names: kinematics.marker_names.clone(),
        frames: kinematics.frames[a..b].to_vec(),
        marker_residual_m: kinematics.marker_residual_m[a..b].to_vec(),
        marker_outliers: kinematics
            .marker_outliers
            .iter()
            .filter(|&&(f, _)| (a..b).contains(&f))
            .map(|&(f, m)| (f - a, m))
            .collect(),
    };
    let note = format!(
        "the kinematics solve {} of {} frames: the trial is cut to its longest run of solved \
         frames, file frames {}-{} ({:.3}-{:.3} s)",
        solved.iter().filter(|&&s| s).count(),
        solved.len(),
        cut.first_frame,
        cut.first_frame + (b - a) - 1,
        cut.start_time_s(),
        cut.end_time_s()
    );
    Some((cut, cut_kinematics, note))
}

/// Fewest solved frames [`cut_to_solved`] keeps (a quarter of a second at 120 Hz).
pub const MIN_CUT_FRAMES: usize = 30;

/// Everything [`run_trial`] computed.
#[derive(Debug, Clone)]
pub struct TrialRun {
    /// The trial read.
    pub trial: Trial,
    /// The leg's model (path (a)).
    pub model: Model,
    /// Its kinematics, every frame.
    pub kinematics: Kinematics,
    /// Inverse dynamics up to the knee.
    pub dynamics: KneeInverseDynamics,
    /// The marker labels used, and what resolving the marker set did.
    pub labels: MarkerLabels,
    /// Path (b): the OpenSim model's leg the model was built from ([`run_trial_osim`]);
    /// `None` for path (a).
    pub osim_leg: Option<OsimLeg>,
}

/// Reads the C3D at `path` and runs the whole pipeline (module docs) with the first built-in
/// marker set that fits ([`crate::msk::marker_set::resolve`]); `progress(done)` after each
/// kinematics frame.
pub fn run_trial(
    path: &std::path::Path,
    knee: KneeModel,
    options: &InverseDynamicsOptions,
    progress: impl FnMut(usize),
) -> Result<TrialRun, ForcesError> {
    run_trial_with(read_c3d(path)?, None, knee, options, progress)
}

/// [`run_trial`] on a trial already read, with the marker set `set` (`None`: the first
/// built-in set that fits).
pub fn run_trial_with(
    trial: Trial,
    set: Option<&MarkerSet>,
    knee: KneeModel,
    options: &InverseDynamicsOptions,
    progress: impl FnMut(usize),
) -> Result<TrialRun, ForcesError> {
    let path = trial.source.clone();
    let path = path.as_path();
    let labels =
        crate::msk::marker_set::resolve(&trial.markers, set, options.side).map_err(|e| {
            ForcesError::Reference {
                path: path.to_path_buf(),
                source: e.into(),
            }
        })?;
    let (pose, _) =
        reference_from_markers(&trial.markers, &labels, options.side).map_err(|source| {
            ForcesError::Reference {
                path: path.to_path_buf(),
                source,
            }
        })?;
    let foot = labels.foot.clone();
    run_reference(trial, &pose, &foot, labels, None, knee, options, progress)
}

/// The whole pipeline (module docs) on an OpenSim-format trial (`.trc`, ground reactions and
/// ExternalLoads, [`crate::io::osim::trial`]) with the leg of the subject's OpenSim model
/// (path (b), [`OsimLeg`]): the plates whose force acts on the leg's foot bodies (talus,
/// calcaneus, toes) are the leg's, the others are left out; the foot's markers find its
/// stance among them. [`TrialRun::labels`] then holds only the marker set's name, the foot
/// markers and the notes (path (a)'s roles do not apply).
pub fn run_trial_osim(
    trial: OpensimTrial,
    leg: &OsimLeg,
    knee: KneeModel,
    options: &InverseDynamicsOptions,
    progress: impl FnMut(usize),
) -> Result<TrialRun, ForcesError> {
    let LegTrial {
        trial,
        notes,
        forces_on_foot,
        bodies,
    } = leg.leg_trial(trial);
    if forces_on_foot == 0 {
        return Err(ForcesError::NoFootForce {
            path: trial.source.clone(),
            side: options.side.name(),
            bodies: bodies.join(", "),
        });
    }
    let foot = leg.foot_markers();
    let labels = MarkerLabels {
        pelvis_landmarks: Default::default(),
        pelvis_extra: Vec::new(),
        thigh: Vec::new(),
        shank: Vec::new(),
        foot: foot.clone(),
        heel: String::new(),
        toes: Default::default(),
        set: leg.pose.source.clone(),
        notes,
    };
    run_reference(
        trial,
        &leg.pose,
        &foot,
        labels,
        Some(leg.clone()),
        knee,
        options,
        progress,
    )
}

/// Kinematics and inverse dynamics of `trial` on the model of `pose` (module docs), the
/// stance found with the `foot` markers.
#[allow(clippy::too_many_arguments)]
fn run_reference(
    trial: Trial,
    pose: &crate::msk::reference::ReferencePose,
    foot: &[String],
    mut labels: MarkerLabels,
    osim_leg: Option<OsimLeg>,
    knee: KneeModel,
    options: &InverseDynamicsOptions,
    progress: impl FnMut(usize),
) -> Result<TrialRun, ForcesError> {
    let path = trial.source.clone();
    let path = path.as_path();
    let model = Model::from_reference(pose, knee).map_err(|source| ForcesError::Model {
        path: path.to_path_buf(),
        source,
    })?;
    let kinematics = solve_trial(&model, &trial.markers, &MkoOptions::default(), progress)
        .map_err(|source| ForcesError::Kinematics {
            path: path.to_path_buf(),
            source,
        })?;
    let (trial, kinematics) = match cut_to_solved(&trial, &kinematics) {
        Some((cut, cut_kinematics, note)) => {
            labels.notes.push(note);
            (cut, cut_kinematics)
        }
        None => (trial, kinematics),
    };
    let foot: Vec<&str> = foot.iter().map(String::as_str).collect();
    let dynamics = knee_inverse_dynamics(&trial, &model, &kinematics, &foot, options)?;
    Ok(TrialRun {
        trial,
        model,
        kinematics,
        dynamics,
        labels,
        osim_leg,
    })
}
