//! Medial and lateral knee contact forces over stance: the static optimisation
//! ([`crate::msk::static_opt`]) of every stance frame of a [`TrialRun`], with the gait2392 muscles
//! ([`MuscleSet`]) on the subject's segments.
//!
//! # Equations of one frame (Moissenet, Chèze & Dumas 2014; methods.md §3.5–3.6)
//! The pelvis is driven by its markers; the **dynamic** segments are the thigh, shank and foot
//! (`Q_d ∈ R³⁶`, the model's coordinates 12..48). Their equations of motion are
//!
//! `G Q̈ + Kᵀ λ = P + R + L F`
//!
//! restricted to `Q_d`: `G` the Dumas, Chèze & Verriest 2007 generalised mass of the three
//! segments ([`crate::msk::segment_inertia`], scaled to the body mass and the model's segment
//! lengths), `P` their weight, `R` the stance plate's filtered ground reaction on the foot (the
//! same wrench as the inverse dynamics) and an orthosis's strap and pad forces on the thigh and
//! shank ([`crate::msk::orthosis`], when one is worn), `L` the rows `Q_d` of the units' generalised lever arms
//! (pieces that end on the pelvis pull on the thigh side only), and `K` the rows of the
//! constraints that involve a dynamic segment, columns `Q_d`: hip (3), knee (5), ankle (4) and
//! the rigid-body rows of the three segments (18), 30 in all ([`DYNAMIC_ROWS`]). `Q̈` is the
//! consistent acceleration of [`crate::msk::derivatives`]. Degrees of freedom: 36 − 30 = 6
//! (hip 3, knee 1, ankle 2); the muscles must supply the generalised forces along them.
//!
//! # Multipliers and signs ([`multiplier_rows`])
//! A constraint row `Φ_i` acts on the segments with `−K_iᵀ λ_i`. The physical force is
//! `s_i λ_i` with (methods.md §3.6) contact forces positive as the reaction on the
//! **proximal** segment:
//! - contact-point knee, rows `dᵀ(r_femur − r_tibia)` along the tibial axes `d`: the force on
//!   the femur is `−λ d`, so `s = −1`; the Y rows (medial and lateral) are the normal
//!   components (bounded `≥ 0`: compression), X and Z tangential;
//! - sphere-on-plane knee, rows `n·(C − P) − R`: the force on the femoral sphere is `−λ n`,
//!   `s = −1`, normal; ligament rows `|A_F − A_T|² − ℓ²`: the force on the femoral attachment is
//!   `−2λ (A_F − A_T)`, a tension `T = 2ℓλ`, so `s = 2ℓ`; ACL and PCL bounded `≥ 0`, the MCL
//!   free ([`Role::FreeLigament`], its lower bound is −∞ in the group's code, methods.md §3.6);
//! - hip and ankle centres, `r_proximal − r_distal`: `s = −1` (free);
//! - bone axial rows `v·v − L²` (`v = r_P − r_D`) of the thigh and shank: the force on `r_P` is
//!   `−2λ v`, a compression `C = −2Lλ`, so `s = −2L` (methods.md writes `−1/(2L)` for its own
//!   scaling of the row); the foot's and the other rigid rows, and the ankle's angle row, are
//!   [`Role::Other`] (weight 0, free).
//!
//! # Outputs
//! Medial and lateral contact forces are the components along the tibial proximo-distal axis
//! (Y of the shank SCS), compression positive, and their full vectors on the tibia axes (X
//! anterior, Y proximal, Z right); for the sphere-on-plane knee the force is along the plane's
//! normal, whose tibial components give the vector. Total = medial + lateral, MR = medial /
//! total.
//!
//! # Failed frames
//! A frame whose static optimisation fails keeps its `Err` (with the frame number), nothing is
//! filled in, and the next frames are solved.
//!
//! # Physically impossible solutions
//! A solution is refused as `implausible` (not `solved`) when a compartment's contact force
//! exceeds [`CONTACT_FORCE_MAX_BW`] body weights or a muscle's force exceeds
//! [`MUSCLE_FORCE_MAX_RATIO`] times its max isometric force: limits far above anything
//! measured or physiological, so that only a broken model or input reaches them (e.g. a model
//! without its quadriceps, whose knee extension the contact rows then carry). The limits
//! come from the literature, not from any trial's measured forces.

use nalgebra::{DMatrix, DVector, Vector3};

use super::inverse_dynamics::{
    ForcesError, GRAVITY_LAB_M_S2, InverseDynamicsOptions, TrialRun, run_trial_with,
};
use crate::msk::external::generalised_force;
use crate::msk::gait::{GaitError, StanceCurve};
use crate::msk::joint::Constraint;
use crate::msk::leg::Leg;
use crate::msk::model::KneeModel;
use crate::msk::model::{ANKLE_ROWS, CONSTRAINT_ROWS, HIP_ROWS, KNEE_ROWS, Model};
use crate::msk::muscle::{MuscleSet, SEGMENTS};
use crate::msk::reference::SegmentKind;
use crate::msk::segment::Q;
use crate::msk::segment_inertia::dumas2007;
use crate::msk::stance::Stance;
use crate::msk::static_opt::{
    FrameError, FrameFailure, FrameInput, MultiplierRow, Role, StaticOptConfig, StaticOptError,
    StaticOptimisation,
};
use crate::msk::{MskError, inertia};

/// The largest plausible compressive or tensile contact force of one compartment, in body
/// weights. In-vivo instrumented knee implants measure about 2.5–3.5 BW total in walking and
/// stairs and up to 4–5 BW in jogging (Kutzner et al. 2010, J Biomech 43:2164; Bergmann et
/// al. 2014, PLoS ONE 9:e86035); 10 BW on one compartment is twice the largest of them.
pub const CONTACT_FORCE_MAX_BW: f64 = 10.0;

/// The largest plausible muscle force as a multiple of the model's max isometric force `F₀`:
/// the eccentric plateau of the force–velocity relation, about 1.8 F₀ (Katz 1939, J Physiol
/// 96:45), times the spread of the specific tension that the models' `F₀` come from (PCSA ×
/// 25–61 N/cm² across studies, about 2×; Buchanan 1995, J Biomech 28:1077; Zajac 1989), rounded
/// up: 4. The static optimisation bounds no muscle by default (Moissenet 2014), so a frame may
/// use a muscle beyond `F₀`; beyond 4 F₀ no muscle can pull.
pub const MUSCLE_FORCE_MAX_RATIO: f64 = 4.0;

/// The dynamic segments (thigh, shank, foot): model segments 1..4.
pub const DYNAMIC_SEGMENTS: std::ops::Range<usize> = 1..4;

/// Generalised coordinates of the dynamic segments.
pub const DYNAMIC_COORDINATES: usize = 36;

/// First row of the dynamic segments' rigid-body constraints in the model's `Φ` (the pelvis's
/// six rows 12..18 are left out).
const RIGID_ROWS_START: usize = 18;

/// The rows of the model's `Φ` kept in the equations of motion: the joints, then the rigid-body
/// rows of the thigh, shank and foot (30).
pub fn dynamic_rows() -> impl Iterator<Item = usize> {
    (HIP_ROWS.start..ANKLE_ROWS.end).chain(RIGID_ROWS_START..CONSTRAINT_ROWS)
}

/// Number of [`dynamic_rows`].
pub const DYNAMIC_ROWS: usize = 30;

/// Index in [`dynamic_rows`] of the bone axial row (`v·v − L²`, the 4th of 6) of a segment.
fn axial_row(dynamic_segment: usize) -> usize {
    ANKLE_ROWS.end + 6 * dynamic_segment + 3
}

/// The role and sign of each of the [`DYNAMIC_ROWS`] multipliers (module docs), for `model`'s
/// knee.
pub fn multiplier_rows(model: &Model) -> Vec<MultiplierRow> {
    let row = |role, sign| MultiplierRow { role, sign };
    let mut rows = vec![row(Role::Other, 1.0); DYNAMIC_ROWS];
    // Hip and ankle centres; the ankle's angle row (the last) stays `Other`.
    let centres = HIP_ROWS.chain(ANKLE_ROWS.start..ANKLE_ROWS.end - 1);
    for r in centres {
        rows[r] = row(Role::Joint, -1.0);
    }
    // The knee's five rows, from the joint's own constraints.
    let knee = model.knee_joint(0.0);
    let contact_points = model.knee_depends_on_flexion();
    let mut r = KNEE_ROWS.start;
    for c in &knee.constraints {
        let n = c.rows();
        for k in 0..n {
            rows[r + k] = match c {
                Constraint::Projected { .. } if contact_points => {
                    // Medial X, Y, Z then lateral X, Y: Y (local index 1) is the normal.
                    let local = r + k - KNEE_ROWS.start;
                    if local == 1 || local == 4 {
                        row(Role::KneeNormal, -1.0)
                    } else {
                        row(Role::KneeTangential, -1.0)
                    }
                }
                Constraint::Projected { .. } => row(Role::KneeNormal, -1.0),
                // ACL and PCL in tension; the MCL (the last) free, as in the group's code.
                Constraint::Distance { length_m, .. } if r + k + 1 < KNEE_ROWS.end => {
                    row(Role::Ligament, 2.0 * length_m)
                }
                Constraint::Distance { length_m, .. } => row(Role::FreeLigament, 2.0 * length_m),
                Constraint::Coincident { .. } | Constraint::Angle { .. } => row(Role::Other, 1.0),
            };
        }
        r += n;
    }
    // Thigh and shank axial forces (compression positive); the foot's stays `Other`.
    let params = model.parameters();
    for (d, segment) in [(0, 1), (1, 2)] {
        rows[axial_row(d)] = row(Role::BoneAxial, -2.0 * params[segment].length_m());
    }
    rows
}

/// One stance frame's knee contact forces (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSolution {
    /// Medial contact force along the tibial proximo-distal axis (N, compression positive).
    pub medial_n: f64,
    /// Lateral contact force along the tibial proximo-distal axis (N, compression positive).
    pub lateral_n: f64,
    /// The medial force on the femur, tibia axes (N).
    pub medial_vector_n: Vector3<f64>,
    /// The lateral force on the femur, tibia axes (N; no Z for the contact-point knee).
    pub lateral_vector_n: Vector3<f64>,
    /// Muscle forces (N), in the [`MuscleSet`]'s order.
    pub muscle_forces_n: DVector<f64>,
    /// Physical forces of all [`DYNAMIC_ROWS`] multipliers (`s λ`, N).
    pub multiplier_forces_n: DVector<f64>,
    /// `max |L F − Kᵀ λ − b|` (N, generalised forces).
    pub equilibrium_residual: f64,
    /// Iterations of the static optimisation's solver.
    pub iterations: u32,
}

impl ContactSolution {
    /// Medial + lateral (N).
    pub fn total_n(&self) -> f64 {
        self.medial_n + self.lateral_n
    }

    /// Medial ratio, medial / total (NaN when the total is 0).
    pub fn mr(&self) -> f64 {
        let t = self.total_n();
        if t > 0.0 { self.medial_n / t } else { f64::NAN }
    }
}

/// One stance frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactFrame {
    /// 0-based frame of the trial.
    pub frame: usize,
    /// Its time (s).
    pub time_s: f64,
    /// Its place in stance (0–100 %).
    pub stance_pct: f64,
    /// Knee flexion (rad, positive in flexion).
    pub flexion_rad: f64,
    /// The solution, or why the frame failed (the error names the frame).
    pub outcome: Result<ContactSolution, StaticOptError>,
}

/// The contact forces of a trial's stance.
#[derive(Debug, Clone)]
pub struct ContactForces {
    /// The stance frames, in order.
    pub frames: Vec<ContactFrame>,
    /// The units' names, in the order of [`ContactSolution::muscle_forces_n`].
    pub muscles: Vec<String>,
}

impl ContactForces {
    /// Frames solved.
    pub fn frames_solved(&self) -> usize {
        self.frames.iter().filter(|f| f.outcome.is_ok()).count()
    }

    /// The largest equilibrium residual over the solved frames (N; 0 when none).
    pub fn max_equilibrium_residual(&self) -> f64 {
        self.solved()
            .map(|(_, s)| s.equilibrium_residual)
            .fold(0.0, f64::max)
    }

    /// Medial, lateral and total curves over `stance` (0–100 %) from the solved frames (failed
    /// frames are bridged linearly; [`ContactForces::frames_solved`] tells how many).
    pub fn stance_curves(&self, stance: &Stance) -> Result<[StanceCurve; 3], GaitError> {
        let (mut t, mut m, mut l, mut tot) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (f, s) in self.solved() {
            t.push(f.time_s);
            m.push(s.medial_n);
            l.push(s.lateral_n);
            tot.push(s.total_n());
        }
        crate::msk::validate::stance_curves(&t, [&m, &l, &tot], stance.start_s, stance.end_s)
    }

    /// The solved frames with their solutions.
    pub fn solved(&self) -> impl Iterator<Item = (&ContactFrame, &ContactSolution)> {
        self.frames
            .iter()
            .filter_map(|f| f.outcome.as_ref().ok().map(|s| (f, s)))
    }
}

/// The static-optimisation data of every stance frame of `run` (module docs), in order, with
/// the frame numbers. `L` comes from `muscles` (on the same segments as `run.model`).
pub fn frame_inputs(
    run: &TrialRun,
    muscles: &MuscleSet,
    options: &InverseDynamicsOptions,
) -> Result<Vec<(usize, FrameInput)>, ForcesError> {
    let model = &run.model;
    let path = || run.trial.source.clone();
    let params = model.parameters();
    let kinds = [SegmentKind::Thigh, SegmentKind::Shank, SegmentKind::Foot];
    let mut inertias = Vec::with_capacity(3);
    for (kind, segment) in kinds.into_iter().zip(DYNAMIC_SEGMENTS) {
        inertias.push(
            dumas2007(
                kind,
                options.sex,
                options.side,
                options.body_mass_kg,
                params[segment].length_m(),
            )
            .map_err(|source| ForcesError::Inertia {
                path: path(),
                source,
            })?,
        );
    }
    let dyn_params = &params[DYNAMIC_SEGMENTS];
    let at = |frame: usize| {
        move |source: MskError| ForcesError::Frame {
            path: run.trial.source.clone(),
            frame,
            source,
        }
    };
    let g = inertia::mass_matrix(&inertias, dyn_params).map_err(at(0))?;
    let p = inertia::weight_vector(&inertias, dyn_params, &Vector3::from(GRAVITY_LAB_M_S2))
        .map_err(at(0))?;
    let columns = 12 * DYNAMIC_SEGMENTS.start;
    let rows: Vec<usize> = dynamic_rows().collect();
    let mut out = Vec::new();
    for f in run.dynamics.stance_frames() {
        let q = &run.kinematics.frames[f.frame].q;
        let segments: Vec<Q> = (0..SEGMENTS)
            .map(|i| Q::of_model(q, i))
            .collect::<Result<_, _>>()
            .map_err(at(f.frame))?;
        let segments: [Q; SEGMENTS] = segments
            .try_into()
            .map_err(|_| at(f.frame)(MskError::DegenerateQ { reason: "segments" }))?;
        let q_ddot = run.dynamics.derivatives.q_ddot[f.frame]
            .rows(columns, DYNAMIC_COORDINATES)
            .into_owned();
        let mut external = DVector::zeros(DYNAMIC_COORDINATES);
        if let Some(w) = &f.ground {
            let foot = SEGMENTS - 1;
            let r = generalised_force(w, &segments[foot]).map_err(at(f.frame))?;
            external
                .rows_mut(12 * (foot - DYNAMIC_SEGMENTS.start), 12)
                .copy_from(&r);
        }
        if let Some(brace) = &f.brace {
            let thigh = run.model.segment_index(SegmentKind::Thigh);
            let shank = run.model.segment_index(SegmentKind::Shank);
            for (segment, pair) in [(thigh, &brace.thigh), (shank, &brace.shank)] {
                let rows = 12 * (segment - DYNAMIC_SEGMENTS.start);
                for w in pair {
                    let r = generalised_force(w, &segments[segment]).map_err(at(f.frame))?;
                    let mut block = external.rows_mut(rows, 12);
                    block += r;
                }
            }
        }
        let b = FrameInput::rhs(&g, &q_ddot, &p, &external);
        let lever_arms = muscles
            .lever_arms(&segments)
            .map_err(|source| ForcesError::Muscle {
                path: path(),
                frame: f.frame,
                source,
            })?
            .rows(columns, DYNAMIC_COORDINATES)
            .into_owned();
        let k = model
            .jacobian(q, f.flexion_rad)
            .map_err(|source| ForcesError::Model {
                path: path(),
                source,
            })?;
        let jacobian = DMatrix::from_fn(DYNAMIC_ROWS, DYNAMIC_COORDINATES, |i, j| {
            k[(rows[i], columns + j)]
        });
        out.push((
            f.frame,
            FrameInput {
                b,
                lever_arms,
                jacobian,
            },
        ));
    }
    Ok(out)
}

/// The tibial components of the knee's two normal directions at `q` (contact-point knee: the
/// tibial Y axis; sphere-on-plane: the planes' normals).
fn normals_tibia(model: &Model, q: &DVector<f64>) -> Result<[Vector3<f64>; 2], MskError> {
    if model.knee_depends_on_flexion() {
        return Ok([Vector3::y(), Vector3::y()]);
    }
    let shank = Q::of_model(q, model.segment_index(SegmentKind::Shank))?.frame()?;
    let knee = model.knee_joint(0.0);
    let mut normals = [Vector3::y(); 2];
    for (slot, c) in normals.iter_mut().zip(&knee.constraints) {
        if let Constraint::Projected { direction, .. } = c {
            *slot = shank.rotation.inverse() * direction.direction(q).normalize();
        }
    }
    Ok(normals)
}

/// `Err(why)` when a solution is physically impossible (module docs).
fn plausible(s: &ContactSolution, muscles: &MuscleSet, body_weight_n: f64) -> Result<(), String> {
    let limit_n = CONTACT_FORCE_MAX_BW * body_weight_n;
    for (name, f) in [("medial", s.medial_n), ("lateral", s.lateral_n)] {
        if f.abs() > limit_n {
            return Err(format!(
                "gives a {name} contact force of {:.0} N = {:.0} BW, beyond the plausible \
                 {CONTACT_FORCE_MAX_BW} BW: physically impossible (a muscle missing from the model?)",
                f,
                f / body_weight_n
            ));
        }
    }
    for (&f, unit) in s.muscle_forces_n.iter().zip(&muscles.units) {
        let f_max = unit.max_isometric_force_n;
        if f > MUSCLE_FORCE_MAX_RATIO * f_max {
            return Err(format!(
                "gives {} a force of {f:.0} N, {:.1} times its max isometric force {f_max:.0} N \
                 (plausible: up to {MUSCLE_FORCE_MAX_RATIO}): physically impossible",
                unit.name,
                f / f_max
            ));
        }
    }
    Ok(())
}

/// Solves the static optimisation of every stance frame of `run` (module docs);
/// `progress(done)` after each frame.
pub fn contact_forces(
    run: &TrialRun,
    muscles: &MuscleSet,
    options: &InverseDynamicsOptions,
    config: StaticOptConfig,
    mut progress: impl FnMut(usize),
) -> Result<ContactForces, ForcesError> {
    let rows = multiplier_rows(&run.model);
    let strengths: Vec<f64> = muscles
        .units
        .iter()
        .map(|u| u.max_isometric_force_n)
        .collect();
    let mut so = StaticOptimisation::new(config, &strengths, &rows, DYNAMIC_COORDINATES).map_err(
        |source| ForcesError::StaticOpt {
            path: run.trial.source.clone(),
            source,
        },
    )?;
    let inputs = frame_inputs(run, muscles, options)?;
    let stance = &run.dynamics.stance;
    let span = (stance.end_s - stance.start_s).max(f64::MIN_POSITIVE);
    let knee = KNEE_ROWS.start;
    let mut frames = Vec::with_capacity(inputs.len());
    for (done, (frame, input)) in inputs.iter().enumerate() {
        let q = &run.kinematics.frames[*frame].q;
        let normals = normals_tibia(&run.model, q).map_err(|source| ForcesError::Frame {
            path: run.trial.source.clone(),
            frame: *frame,
            source,
        })?;
        let outcome = so.solve_frame(*frame, input).map(|s| {
            let forces = DVector::from_fn(DYNAMIC_ROWS, |i, _| rows[i].sign * s.multipliers[i]);
            let (medial_vector_n, lateral_vector_n) = if run.model.knee_depends_on_flexion() {
                (
                    Vector3::new(forces[knee], forces[knee + 1], forces[knee + 2]),
                    Vector3::new(forces[knee + 3], forces[knee + 4], 0.0),
                )
            } else {
                (normals[0] * forces[knee], normals[1] * forces[knee + 1])
            };
            ContactSolution {
                medial_n: medial_vector_n.y,
                lateral_n: lateral_vector_n.y,
                medial_vector_n,
                lateral_vector_n,
                muscle_forces_n: s.forces_n,
                multiplier_forces_n: forces,
                equilibrium_residual: s.equilibrium_residual,
                iterations: s.iterations,
            }
        });
        let outcome = outcome.and_then(|s| {
            plausible(
                &s,
                muscles,
                crate::io::implant::body_weight_n(options.body_mass_kg),
            )
            .map(|()| s)
            .map_err(|reason| {
                StaticOptError::Frame(FrameError {
                    frame: *frame,
                    kind: FrameFailure::Implausible,
                    reason,
                })
            })
        });
        let time_s = run.trial.frame_time_s(*frame);
        frames.push(ContactFrame {
            frame: *frame,
            time_s,
            stance_pct: (time_s - stance.start_s) / span * 100.0,
            flexion_rad: run.kinematics.frames[*frame].knee_flexion_rad,
            outcome,
        });
        progress(done + 1);
    }
    Ok(ContactForces {
        frames,
        muscles: muscles.units.iter().map(|u| u.name.clone()).collect(),
    })
}

/// Everything [`run`] computed.
#[derive(Debug, Clone)]
pub struct ForcesRun {
    /// Kinematics and inverse dynamics.
    pub trial: TrialRun,
    /// The leg's muscles on the subject's segments; `leg.skipped` are the units that could not
    /// be built and were left out (each names the muscle and why).
    pub leg: Leg,
    /// The contact forces of every stance frame.
    pub contact: ContactForces,
}

/// The columns of a run's forces table ([`ForcesRun::forces_table`]; `genu forces`'
/// `<stem>_forces.csv`, stable: users' scripts read them by name): every one a number but the
/// last, `status`, a word.
pub const FORCES_COLUMNS: [&str; 12] = [
    "time_s",
    "stance_pct",
    "medial_n",
    "lateral_n",
    "total_n",
    "medial_bw",
    "lateral_bw",
    "total_bw",
    "mr",
    "kam_nm",
    "kfm_nm",
    "status",
];

/// A run's forces, one row per stance frame: a column of numbers per [`FORCES_COLUMNS`] but
/// the last, and the frames' status words (`solved`, or the failure's). A failed frame has NaN
/// forces and ratio; its knee moments are the inverse dynamics' all the same.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcesTable {
    /// `(name, values)` in the order of [`FORCES_COLUMNS`].
    pub numbers: Vec<(&'static str, Vec<f64>)>,
    /// The last column, `status`.
    pub status: Vec<&'static str>,
}

impl ForcesRun {
    /// The forces table of this run for a subject of `mass_kg` (the body weights).
    pub fn forces_table(&self, mass_kg: f64) -> ForcesTable {
        let bw = crate::io::implant::body_weight_n(mass_kg);
        let frames = &self.contact.frames;
        let nan = f64::NAN;
        let mut rows: Vec<[f64; 11]> = Vec::with_capacity(frames.len());
        let mut status = Vec::with_capacity(frames.len());
        for f in frames {
            let loads = &self.trial.dynamics.frames[f.frame].loads;
            let (m, l, t, mr, st) = match &f.outcome {
                Ok(s) => (s.medial_n, s.lateral_n, s.total_n(), s.mr(), "solved"),
                Err(e) => (nan, nan, nan, nan, e.status()),
            };
            rows.push([
                f.time_s,
                f.stance_pct,
                m,
                l,
                t,
                m / bw,
                l / bw,
                t / bw,
                mr,
                loads.kam_nm,
                loads.kfm_nm,
            ]);
            status.push(st);
        }
        let numbers = FORCES_COLUMNS[..FORCES_COLUMNS.len() - 1]
            .iter()
            .enumerate()
            .map(|(k, name)| (*name, rows.iter().map(|r| r[k]).collect()))
            .collect();
        ForcesTable { numbers, status }
    }
}

/// The whole pipeline on the C3D at `path` ([`run_trial`], then the muscles of `osim` on the
/// leg's reference pose, [`Leg::from_markers`], then [`contact_forces`]). A unit that cannot be
/// built is left out and reported; `progress(stage, done)` with stage 0 for the kinematics
/// frames and 1 for the static-optimisation frames.
pub fn run(
    path: &std::path::Path,
    knee: KneeModel,
    osim: &crate::io::osim::Model,
    options: &InverseDynamicsOptions,
    config: StaticOptConfig,
    progress: impl FnMut(usize, usize),
) -> Result<ForcesRun, ForcesError> {
    let trial = crate::io::c3d::read_c3d(path)?;
    run_with(trial, None, knee, osim, options, config, progress)
}

/// [`run`] on a trial already read, with the marker set `set` (`None`: the first built-in
/// set that fits, [`crate::msk::marker_set::resolve`]).
pub fn run_with(
    trial: crate::io::trial::Trial,
    set: Option<&crate::msk::marker_set::MarkerSet>,
    knee: KneeModel,
    osim: &crate::io::osim::Model,
    options: &InverseDynamicsOptions,
    config: StaticOptConfig,
    mut progress: impl FnMut(usize, usize),
) -> Result<ForcesRun, ForcesError> {
    let trial = run_trial_with(trial, set, knee, options, |done| progress(0, done))?;
    finish(trial, osim, options, config, progress)
}

/// [`run_with`] on an OpenSim-format trial with the leg of the subject's OpenSim model
/// ([`super::inverse_dynamics::run_trial_osim`]); the muscles of `muscles` (gait2392) on the
/// model's reference pose ([`Leg::from_reference`]).
pub fn run_osim(
    trial: crate::io::osim::trial::OpensimTrial,
    leg: &crate::msk::osim_leg::OsimLeg,
    knee: KneeModel,
    muscles: &crate::io::osim::Model,
    options: &InverseDynamicsOptions,
    config: StaticOptConfig,
    mut progress: impl FnMut(usize, usize),
) -> Result<ForcesRun, ForcesError> {
    let trial = super::inverse_dynamics::run_trial_osim(trial, leg, knee, options, |done| {
        progress(0, done)
    })?;
    finish(trial, muscles, options, config, progress)
}

/// The muscles on the leg of `trial` and the contact forces of its stance.
fn finish(
    trial: TrialRun,
    osim: &crate::io::osim::Model,
    options: &InverseDynamicsOptions,
    config: StaticOptConfig,
    mut progress: impl FnMut(usize, usize),
) -> Result<ForcesRun, ForcesError> {
    let path = trial.trial.source.clone();
    let leg = match &trial.osim_leg {
        Some(l) => Leg::from_reference(osim, &l.pose, &l.other_hip_m),
        None => Leg::from_labels(osim, &trial.trial.markers, &trial.labels, options.side),
    }
    .map_err(|source| ForcesError::MuscleModel {
        path: path.clone(),
        source: Box::new(source),
    })?;
    let contact = contact_forces(&trial, &leg.muscles, options, config, |done| {
        progress(1, done)
    })?;
    Ok(ForcesRun {
        trial,
        leg,
        contact,
    })
}
