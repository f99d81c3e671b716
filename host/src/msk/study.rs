//! The outcome table across trials and the thesis's group regression (`genu study
//! trials.toml`): a list of trials, each run through the contact-force pipeline
//! ([`crate::msk::forces::contact`], as `genu forces` runs it), one row per trial and
//! compartment, and the multiple linear regression of the medial ratio and of the medial and
//! lateral peaks on KAM, KFM and the contact points' locations ([`crate::msk::regression`]),
//! per activity.
//!
//! # The file (`trials.toml`)
//! ```toml
//! # Optional, for every trial (a trial's own key wins):
//! knee = "lcp"            # lcp, spp, spp-mechanism, pcp (default lcp)
//! osim = "gait2392.osim"  # the muscle model (default: the data directory's gait2392)
//! static-opt = "so.toml"  # static-optimisation settings (default: Moissenet 2014)
//! solver = "genu"         # genu or clarabel
//!
//! [subjects.JW]           # optional: a subject's mass and inertia table
//! mass-kg = 66.7
//! sex = "male"            # male (default) or female
//!
//! [[trial]]
//! path = "jw_ngait_og3.c3d"   # the C3D (relative paths: from this file's directory)
//! id = "og3"                  # optional: the row's name (default: the file's stem; unique)
//! subject = "JW"
//! activity = "gait"           # the regression is fitted per activity
//! condition = "no-brace"
//! side = "right"              # optional, default right
//! mass-kg = 66.7              # optional: else the subject's, else the file's
//! orthosis = "brace.toml"     # optional: a brace worn (crate::msk::orthosis)
//! knee = "pcp"                # optional, with
//! trajectory = "jw.toml"      # the personalised trajectory of `pcp`
//! marker-set = "cgm2"         # optional: a built-in name or a markers.toml
//! ```
//! Unknown keys, a missing key, a duplicated `id`, a file that does not exist, an implausible
//! mass or a bad orthosis file are errors that name the file and the trial (`trial N (id)`,
//! 1-based) before anything runs ([`StudyError`]). A trial whose run fails (no body mass
//! anywhere, a marker set that does not fit, no stance frame solved) is not an error of the
//! study: its rows say `failed` and why.
//!
//! # One trial's outcomes ([`TrialOutcome::of`])
//! From the solved stance frames of the run, as `genu forces` computes its peaks
//! ([`crate::msk::forces::ContactForces::stance_curves`], failed frames bridged; 0–100 % of
//! stance, [`StanceCurve::peaks`]: pk1 the largest value over 0–50 %, pk2 over 50–100 %):
//! - per compartment (medial, lateral, total): pk1 and pk2 (N, BW = `m g`, % stance), the
//!   impulse over stance (N·s and BW·s);
//! - the medial ratio `MR = F_medial / F_total` at the compartment's own pk1 and pk2 (the
//!   stance samples of the peaks);
//! - KAM and KFM (external adduction and flexion moments, [`crate::msk::newton_euler`]; the
//!   inverse dynamics' every stance frame): pk1, pk2 (N·m, the same halves) and impulses
//!   (N·m·s); the same in every row of the trial;
//! - the tibial contact points at the compartment's pk1 and pk2: the knee's contact-point
//!   trajectory evaluated at the knee flexion of that stance sample, medial and lateral, AP
//!   (`x`, anterior positive) and ML (`z`, lateral positive on either leg: the trajectory's
//!   conventions, [`genu_core::contact`]), mm in the tibia frame. The `spp-mechanism` knee has
//!   no trajectory of its own; its points are those of the `spp` knee, the cubic fit of the
//!   same mechanism's contact points.
//!
//! A trial is `ok` when every stance frame solved, `partial` when some failed (the peaks are
//! over the solved frames, the others bridged) and `failed` when it gave no curve.
//!
//! # The regression ([`regressions`])
//! Per activity, and over all activities pooled, on the `ok` trials only (a partial trial's
//! peaks are bridged), each trial gives two observations, its pk1 and its pk2. Three models
//! (the thesis's peak-wise analysis; methods.md §5.1, Zeighami et al. 2021):
//! - `mr`: MR at the total force's peak on that peak's KAM and KFM and the medial contact
//!   point's ML and AP location there;
//! - `medial`: the medial peak (BW) on KAM, KFM and the medial contact point's ML and AP;
//! - `lateral`: the lateral peak (BW) on KAM, KFM and the lateral contact point's ML and AP.
//!
//! A predictor with the same value in every observation (e.g. the ML location of the
//! generic `lcp` knee, which does not move) is left out and named; a model with fewer
//! observations than coefficients plus one, or a rank-deficient design, is skipped with the
//! reason.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use genu_core::contact::Trajectory;
use serde::{Deserialize, Serialize};

use super::forces::contact::ForcesRun;
use super::gait::{GaitError, StanceCurve};
use super::knee_choice::KneeChoice;
use super::orthosis::Orthosis;
use super::regression::{Fit, ols};
use super::segment_inertia::Sex;
use super::static_opt::Solver;
use crate::Side;
use crate::io::implant::body_weight_n;

/// What is wrong with a study file: the file, where (`line N`, `trial N (id)`, or a top-level
/// key) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {place}: {reason}", path.display())]
pub struct StudyError {
    /// The study file.
    pub path: PathBuf,
    /// Where: `line N` for a syntax error or an unknown or missing key, `trial N (id): key`
    /// for a trial's value, `subjects.NAME: key`, or `(file)` when it cannot be read.
    pub place: String,
    /// Why.
    pub reason: String,
}

/// The file form of a subject.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct SubjectFile {
    mass_kg: Option<f64>,
    sex: Option<Sex>,
}

/// The file form of a trial.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct TrialFile {
    path: PathBuf,
    id: Option<String>,
    subject: String,
    activity: String,
    condition: String,
    side: Option<String>,
    mass_kg: Option<f64>,
    sex: Option<Sex>,
    orthosis: Option<PathBuf>,
    knee: Option<String>,
    trajectory: Option<PathBuf>,
    marker_set: Option<String>,
}

/// The file form of a study.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct StudyFile {
    knee: Option<String>,
    osim: Option<PathBuf>,
    static_opt: Option<PathBuf>,
    solver: Option<Solver>,
    #[serde(default)]
    subjects: BTreeMap<String, SubjectFile>,
    #[serde(default)]
    trial: Vec<TrialFile>,
}

/// One trial of a study (module docs), its paths resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyTrial {
    /// Its row name (unique in the study).
    pub id: String,
    /// 1-based place in the file.
    pub index: usize,
    /// The C3D.
    pub path: PathBuf,
    /// The subject.
    pub subject: String,
    /// The activity (the regression's groups).
    pub activity: String,
    /// The condition (free text: `brace`, `no-brace`, …).
    pub condition: String,
    /// The leg.
    pub side: Side,
    /// The body mass given (the trial's, else its subject's); `None`: the file's, if any.
    pub mass_kg: Option<f64>,
    /// The inertia table.
    pub sex: Sex,
    /// The brace worn, read and checked.
    pub orthosis: Option<Orthosis>,
    /// The knee.
    pub knee: KneeChoice,
    /// The trajectory of a `pcp` knee.
    pub trajectory: Option<PathBuf>,
    /// The marker set: a built-in name or a markers.toml (resolved from the study's directory
    /// when it names an existing file).
    pub marker_set: Option<PathBuf>,
}

impl StudyTrial {
    /// `trial N (id)`, as errors and messages name it.
    pub fn place(&self) -> String {
        format!("trial {} ({})", self.index, self.id)
    }
}

/// A study: its trials and the settings they share.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The file.
    pub source: PathBuf,
    /// The muscle model (`None`: the data directory's gait2392).
    pub osim: Option<PathBuf>,
    /// Static-optimisation settings (`None`: the defaults).
    pub static_opt: Option<PathBuf>,
    /// The solver (`None`: the settings').
    pub solver: Option<Solver>,
    /// The trials, in the file's order.
    pub trials: Vec<StudyTrial>,
}

impl Study {
    /// Reads and checks `trials.toml` (module docs).
    ///
    /// # Errors
    /// [`StudyError`], naming the file and the trial.
    pub fn read(path: &Path) -> Result<Self, StudyError> {
        let text = crate::io::text::read_text(path).map_err(|e| StudyError {
            path: path.to_path_buf(),
            place: "(file)".into(),
            reason: e.to_string(),
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and checks the TOML text of the file at `source` (relative paths are from its
    /// directory).
    ///
    /// # Errors
    /// [`StudyError`].
    pub fn from_toml(text: &str, source: &Path) -> Result<Self, StudyError> {
        let err = |place: String, reason: String| StudyError {
            path: source.to_path_buf(),
            place,
            reason,
        };
        let file: StudyFile = toml::from_str(text).map_err(|e| {
            let line = crate::io::text::toml_error_line(text, &e);
            err(format!("line {line}"), e.message().to_string())
        })?;
        let base = source
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let resolve = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            }
        };
        let existing = |place: String, p: &Path| {
            let p = resolve(p);
            if p.is_file() {
                Ok(p)
            } else {
                Err(err(
                    place,
                    format!("{} does not exist (or is not a file)", p.display()),
                ))
            }
        };
        if file.trial.is_empty() {
            return Err(err(
                "trial".into(),
                "no [[trial]]: the study has nothing to run".into(),
            ));
        }
        let knee_of = |place: String, name: &str| {
            KneeChoice::from_name(name).map_err(|e| err(place, e.to_string()))
        };
        let default_knee = match &file.knee {
            Some(k) => knee_of("knee".into(), k)?,
            None => KneeChoice::Lcp,
        };
        for (name, s) in &file.subjects {
            if let Some(m) = s.mass_kg {
                crate::msk::body_mass::check_mass_kg(m, false)
                    .map_err(|e| err(format!("subjects.{name}: mass-kg"), e.to_string()))?;
            }
        }
        let osim = file
            .osim
            .as_deref()
            .map(|p| existing("osim".into(), p))
            .transpose()?;
        let static_opt = file
            .static_opt
            .as_deref()
            .map(|p| existing("static-opt".into(), p))
            .transpose()?;
        let mut ids = BTreeSet::new();
        let mut trials = Vec::with_capacity(file.trial.len());
        for (k, t) in file.trial.into_iter().enumerate() {
            let index = k + 1;
            let id = t.id.clone().unwrap_or_else(|| {
                t.path
                    .file_stem()
                    .map_or_else(|| format!("trial{index}"), |s| s.to_string_lossy().into())
            });
            let place = |key: &str| format!("trial {index} ({id}): {key}");
            if id.is_empty() || id.contains(['/', '\\', ',', '"']) {
                return Err(err(
                    place("id"),
                    format!("`{id}` cannot name a row and its files (no /, \\, comma or quote)"),
                ));
            }
            if !ids.insert(id.clone()) {
                return Err(err(
                    place("id"),
                    format!("`{id}` names two trials: give each an `id`"),
                ));
            }
            for (key, value) in [
                ("subject", &t.subject),
                ("activity", &t.activity),
                ("condition", &t.condition),
            ] {
                if value.trim().is_empty() {
                    return Err(err(place(key), "is empty".into()));
                }
            }
            let path = existing(place("path"), &t.path)?;
            let subject = file.subjects.get(&t.subject);
            let mass_kg = t.mass_kg.or_else(|| subject.and_then(|s| s.mass_kg));
            if let Some(m) = t.mass_kg {
                crate::msk::body_mass::check_mass_kg(m, false)
                    .map_err(|e| err(place("mass-kg"), e.to_string()))?;
            }
            let side = match t.side.as_deref() {
                None | Some("right") => Side::Right,
                Some("left") => Side::Left,
                Some(other) => {
                    return Err(err(
                        place("side"),
                        format!("`{other}`: expected right or left"),
                    ));
                }
            };
            let orthosis = t
                .orthosis
                .as_deref()
                .map(|p| {
                    let p = existing(place("orthosis"), p)?;
                    Orthosis::read(&p).map_err(|e| err(place("orthosis"), e.to_string()))
                })
                .transpose()?;
            let knee = match &t.knee {
                Some(name) => knee_of(place("knee"), name)?,
                None => default_knee,
            };
            let trajectory = t
                .trajectory
                .as_deref()
                .map(|p| existing(place("trajectory"), p))
                .transpose()?;
            match (knee, &trajectory) {
                (KneeChoice::Pcp, None) => {
                    return Err(err(
                        place("trajectory"),
                        "knee pcp needs a trajectory file".into(),
                    ));
                }
                (k, Some(_)) if k != KneeChoice::Pcp => {
                    return Err(err(
                        place("trajectory"),
                        format!(
                            "only used with knee = \"pcp\" (this trial's is {})",
                            k.name()
                        ),
                    ));
                }
                _ => {}
            }
            let marker_set = t.marker_set.map(|m| {
                let p = resolve(Path::new(&m));
                if p.is_file() { p } else { PathBuf::from(m) }
            });
            trials.push(StudyTrial {
                id,
                index,
                path,
                subject: t.subject,
                activity: t.activity,
                condition: t.condition,
                side,
                mass_kg,
                sex: t
                    .sex
                    .or_else(|| subject.and_then(|s| s.sex))
                    .unwrap_or(Sex::Male),
                orthosis,
                knee,
                trajectory,
                marker_set,
            });
        }
        Ok(Self {
            source: source.to_path_buf(),
            osim,
            static_opt,
            solver: file.solver,
            trials,
        })
    }
}

/// The compartments of a trial's rows, in order.
pub const COMPARTMENTS: [&str; 3] = ["medial", "lateral", "total"];

/// pk1, pk2 and impulse of a curve over stance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurveOutcome {
    /// Impulse over stance (curve unit × s).
    pub impulse: f64,
    /// First peak.
    pub pk1: f64,
    /// Where (% stance).
    pub pk1_pct: f64,
    /// Second peak.
    pub pk2: f64,
    /// Where (% stance).
    pub pk2_pct: f64,
}

impl CurveOutcome {
    fn of(curve: &StanceCurve) -> Self {
        let p = curve.peaks();
        Self {
            impulse: curve.impulse(),
            pk1: p.pk1,
            pk1_pct: p.pk1_pct,
            pk2: p.pk2,
            pk2_pct: p.pk2_pct,
        }
    }
}

/// A tibial contact point's location (mm, tibia frame, module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PointLocation {
    /// Antero-posterior, `x` (anterior positive).
    pub ap_mm: f64,
    /// Medio-lateral, `z` (lateral positive).
    pub ml_mm: f64,
}

/// What happened at one of a compartment's peaks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AtPeak {
    /// Knee flexion there (degrees).
    pub flexion_deg: f64,
    /// The lateral tibial contact point.
    pub lateral: PointLocation,
    /// The medial tibial contact point.
    pub medial: PointLocation,
    /// Medial ratio there.
    pub mr: f64,
}

/// One compartment of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompartmentOutcome {
    /// Its force (N) over stance.
    pub force_n: CurveOutcome,
    /// At pk1.
    pub pk1: AtPeak,
    /// At pk2.
    pub pk2: AtPeak,
}

/// A trial's outcomes (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialOutcome {
    /// Body weight (N).
    pub body_weight_n: f64,
    /// Medial, lateral, total ([`COMPARTMENTS`]).
    pub compartments: [CompartmentOutcome; 3],
    /// Stance frames.
    pub frames: usize,
    /// Stance frames solved.
    pub frames_solved: usize,
    /// External adduction moment (N·m; impulse N·m·s).
    pub kam_nm: CurveOutcome,
    /// External flexion moment (N·m; impulse N·m·s).
    pub kfm_nm: CurveOutcome,
}

impl TrialOutcome {
    /// The outcomes of `run` for a subject of `mass_kg`, the contact points from
    /// `trajectory` (module docs; `None`: no locations, NaN).
    ///
    /// # Errors
    /// No curve over stance (no solved frame, or the stance outside the frames).
    pub fn of(
        run: &ForcesRun,
        mass_kg: f64,
        trajectory: Option<&Trajectory>,
    ) -> Result<Self, GaitError> {
        let curves = run.contact.stance_curves(&run.trial.dynamics.stance)?;
        let [kam, kfm, flexion] = knee_curves(run)?;
        let at = |i: f64| {
            let i = i as usize;
            let flexion_rad = flexion.values[i];
            let points = trajectory.and_then(|tr| tr.evaluate(flexion_rad as f32).ok());
            let location = |p: Option<[f32; 3]>| PointLocation {
                ap_mm: p.map_or(f64::NAN, |p| f64::from(p[0]) * 1000.0),
                ml_mm: p.map_or(f64::NAN, |p| f64::from(p[2]) * 1000.0),
            };
            let total = curves[2].values[i];
            AtPeak {
                flexion_deg: flexion_rad.to_degrees(),
                lateral: location(points.map(|p| p.lateral_tibia.position_m)),
                medial: location(points.map(|p| p.medial_tibia.position_m)),
                mr: if total > 0.0 {
                    curves[0].values[i] / total
                } else {
                    f64::NAN
                },
            }
        };
        let compartments = curves.clone().map(|c| {
            let force_n = CurveOutcome::of(&c);
            CompartmentOutcome {
                force_n,
                pk1: at(force_n.pk1_pct),
                pk2: at(force_n.pk2_pct),
            }
        });
        Ok(Self {
            body_weight_n: body_weight_n(mass_kg),
            compartments,
            frames: run.contact.frames.len(),
            frames_solved: run.contact.frames_solved(),
            kam_nm: CurveOutcome::of(&kam),
            kfm_nm: CurveOutcome::of(&kfm),
        })
    }
}

/// KAM (N·m), KFM (N·m) and knee flexion (rad) of a run over 0–100 % of stance, from every
/// stance frame of its inverse dynamics.
///
/// # Errors
/// The stance is outside the frames.
pub fn knee_curves(run: &ForcesRun) -> Result<[StanceCurve; 3], GaitError> {
    let d = &run.trial.dynamics;
    let (mut t, mut kam, mut kfm, mut flexion) = (vec![], vec![], vec![], vec![]);
    for f in d.stance_frames() {
        t.push(f.time_s);
        kam.push(f.loads.kam_nm);
        kfm.push(f.loads.kfm_nm);
        flexion.push(f.flexion_rad);
    }
    let curve = |v: &[f64]| StanceCurve::new(&t, v, d.stance.start_s, d.stance.end_s);
    Ok([curve(&kam)?, curve(&kfm)?, curve(&flexion)?])
}

/// The contact-point trajectory a knee's locations come from (module docs): the knee's own,
/// or for the `spp-mechanism` knee the `spp` fit of the same mechanism (`None` for a knee
/// without contact points).
///
/// # Errors
/// The knee cannot be built (see [`KneeChoice::knee_model`]).
pub fn location_trajectory(
    knee: KneeChoice,
    trajectory: Option<&Path>,
) -> Result<Option<Trajectory>, super::knee_choice::KneeChoiceError> {
    let model = match knee {
        KneeChoice::SppMechanism => KneeChoice::Spp.knee_model(None)?,
        k => k.knee_model(trajectory)?,
    };
    Ok(match model {
        super::model::KneeModel::ContactPoints(t) => Some(t),
        super::model::KneeModel::Spp => None,
    })
}

/// How a trial's run went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TrialStatus {
    /// Every stance frame solved.
    Ok,
    /// Some stance frames failed (the peaks bridge them).
    Partial,
    /// No outcome.
    Failed,
}

impl TrialStatus {
    /// `ok`, `partial` or `failed`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Partial => "partial",
            Self::Failed => "failed",
        }
    }
}

/// A trial's result in a study: its outcomes, or why it has none.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The trial.
    pub trial: StudyTrial,
    /// The body mass used (kg; NaN when none was found).
    pub mass_kg: f64,
    /// Its status.
    pub status: TrialStatus,
    /// What to know: why it failed, or how many frames failed.
    pub message: String,
    /// The outcomes (`None` when failed).
    pub outcome: Option<TrialOutcome>,
}

impl TrialResult {
    /// The result of a run that gave `outcome` (or the reason it gave none).
    pub fn new(trial: StudyTrial, mass_kg: f64, outcome: Result<TrialOutcome, String>) -> Self {
        match outcome {
            Ok(o) if o.frames_solved == o.frames => Self {
                trial,
                mass_kg,
                status: TrialStatus::Ok,
                message: String::new(),
                outcome: Some(o),
            },
            Ok(o) => Self {
                trial,
                mass_kg,
                status: TrialStatus::Partial,
                message: format!(
                    "{} of {} stance frames failed: bridged in the peaks",
                    o.frames - o.frames_solved,
                    o.frames
                ),
                outcome: Some(o),
            },
            Err(message) => Self {
                trial,
                mass_kg,
                status: TrialStatus::Failed,
                message,
                outcome: None,
            },
        }
    }
}

/// The columns of the outcome table (`study.csv`; stable, one row per trial and compartment):
/// the words first, then the numbers (NaN where a trial failed), then the message.
pub const STUDY_COLUMNS: [&str; 40] = [
    "trial",
    "subject",
    "activity",
    "condition",
    "side",
    "knee",
    "orthosis",
    "compartment",
    "status",
    "mass_kg",
    "frames",
    "frames_solved",
    "pk1_n",
    "pk1_bw",
    "pk1_pct",
    "pk2_n",
    "pk2_bw",
    "pk2_pct",
    "impulse_n_s",
    "impulse_bw_s",
    "mr_pk1",
    "mr_pk2",
    "flexion_pk1_deg",
    "flexion_pk2_deg",
    "kam_pk1_nm",
    "kam_pk2_nm",
    "kam_impulse_nm_s",
    "kfm_pk1_nm",
    "kfm_pk2_nm",
    "kfm_impulse_nm_s",
    "medial_cp_ap_pk1_mm",
    "medial_cp_ml_pk1_mm",
    "medial_cp_ap_pk2_mm",
    "medial_cp_ml_pk2_mm",
    "lateral_cp_ap_pk1_mm",
    "lateral_cp_ml_pk1_mm",
    "lateral_cp_ap_pk2_mm",
    "lateral_cp_ml_pk2_mm",
    "body_weight_n",
    "message",
];

/// Number of text columns at the start of [`STUDY_COLUMNS`].
pub const STUDY_TEXT_COLUMNS: usize = 9;

/// One row of the outcome table: a trial's compartment.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// The [`STUDY_COLUMNS`] text cells (trial … status).
    pub text: [String; STUDY_TEXT_COLUMNS],
    /// The number cells, in [`STUDY_COLUMNS`]' order after the text.
    pub numbers: Vec<f64>,
    /// The message.
    pub message: String,
}

impl TrialResult {
    /// The trial's three rows (medial, lateral, total).
    pub fn rows(&self) -> Vec<StudyRow> {
        let t = &self.trial;
        let nan = f64::NAN;
        COMPARTMENTS
            .iter()
            .enumerate()
            .map(|(k, compartment)| {
                let text = [
                    t.id.clone(),
                    t.subject.clone(),
                    t.activity.clone(),
                    t.condition.clone(),
                    t.side.name().to_string(),
                    t.knee.name().to_string(),
                    t.orthosis.as_ref().map_or_else(String::new, |o| {
                        o.source.file_name().map_or_else(
                            || o.source.display().to_string(),
                            |n| n.to_string_lossy().into_owned(),
                        )
                    }),
                    (*compartment).to_string(),
                    self.status.name().to_string(),
                ];
                let numbers = match &self.outcome {
                    Some(o) => {
                        let c = &o.compartments[k];
                        let f = &c.force_n;
                        let bw = o.body_weight_n;
                        vec![
                            self.mass_kg,
                            o.frames as f64,
                            o.frames_solved as f64,
                            f.pk1,
                            f.pk1 / bw,
                            f.pk1_pct,
                            f.pk2,
                            f.pk2 / bw,
                            f.pk2_pct,
                            f.impulse,
                            f.impulse / bw,
                            c.pk1.mr,
                            c.pk2.mr,
                            c.pk1.flexion_deg,
                            c.pk2.flexion_deg,
                            o.kam_nm.pk1,
                            o.kam_nm.pk2,
                            o.kam_nm.impulse,
                            o.kfm_nm.pk1,
                            o.kfm_nm.pk2,
                            o.kfm_nm.impulse,
                            c.pk1.medial.ap_mm,
                            c.pk1.medial.ml_mm,
                            c.pk2.medial.ap_mm,
                            c.pk2.medial.ml_mm,
                            c.pk1.lateral.ap_mm,
                            c.pk1.lateral.ml_mm,
                            c.pk2.lateral.ap_mm,
                            c.pk2.lateral.ml_mm,
                            bw,
                        ]
                    }
                    None => {
                        let mut v = vec![nan; STUDY_COLUMNS.len() - STUDY_TEXT_COLUMNS - 1];
                        v[0] = self.mass_kg;
                        v
                    }
                };
                StudyRow {
                    text,
                    numbers,
                    message: self.message.clone(),
                }
            })
            .collect()
    }
}

/// The response of one of the study's regression models (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Response {
    /// MR at the total force's peaks.
    Mr,
    /// The medial peaks (BW).
    Medial,
    /// The lateral peaks (BW).
    Lateral,
}

impl Response {
    /// The three, in order.
    pub const ALL: [Self; 3] = [Self::Mr, Self::Medial, Self::Lateral];

    /// `mr`, `medial` or `lateral`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Mr => "mr",
            Self::Medial => "medial",
            Self::Lateral => "lateral",
        }
    }

    /// The response and the predictors' values of a trial's two observations (pk1, pk2).
    fn observations(self, o: &TrialOutcome) -> [(f64, [f64; 4]); 2] {
        let medial: fn(&AtPeak) -> PointLocation = |a| a.medial;
        let lateral: fn(&AtPeak) -> PointLocation = |a| a.lateral;
        let (compartment, point) = match self {
            Self::Mr => (&o.compartments[2], medial),
            Self::Medial => (&o.compartments[0], medial),
            Self::Lateral => (&o.compartments[1], lateral),
        };
        let bw = o.body_weight_n;
        let y = |peak_n: f64, at: &AtPeak| match self {
            Self::Mr => at.mr,
            _ => peak_n / bw,
        };
        let x = |kam: f64, kfm: f64, at: &AtPeak| {
            let p = point(at);
            [kam, kfm, p.ml_mm, p.ap_mm]
        };
        let c = compartment;
        [
            (
                y(c.force_n.pk1, &c.pk1),
                x(o.kam_nm.pk1, o.kfm_nm.pk1, &c.pk1),
            ),
            (
                y(c.force_n.pk2, &c.pk2),
                x(o.kam_nm.pk2, o.kfm_nm.pk2, &c.pk2),
            ),
        ]
    }

    /// The predictors' names.
    pub fn predictors(self) -> [&'static str; 4] {
        match self {
            Self::Mr | Self::Medial => ["kam_nm", "kfm_nm", "medial_cp_ml_mm", "medial_cp_ap_mm"],
            Self::Lateral => ["kam_nm", "kfm_nm", "lateral_cp_ml_mm", "lateral_cp_ap_mm"],
        }
    }
}

/// One regression model of a study (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyRegression {
    /// The activity, or `all` (pooled).
    pub activity: String,
    /// The fit; `null` when skipped.
    pub fit: Option<Fit>,
    /// Predictors left out because they are the same in every observation.
    pub left_out: Vec<String>,
    /// Observations (two per `ok` trial).
    pub observations: usize,
    /// The response.
    pub response: Response,
    /// Why the model was not fitted; `null` when it was.
    pub skipped: Option<String>,
    /// The trials it uses (ids).
    pub trials: Vec<String>,
}

/// The regression label of the pooled models.
pub const ALL_ACTIVITIES: &str = "all";

/// The study's regressions (module docs): per activity in order of first appearance, then
/// pooled, each with the three responses.
pub fn regressions(results: &[TrialResult]) -> Vec<StudyRegression> {
    let mut activities: Vec<&str> = Vec::new();
    for r in results {
        if !activities.contains(&r.trial.activity.as_str()) {
            activities.push(&r.trial.activity);
        }
    }
    let mut groups: Vec<(String, Vec<&TrialResult>)> = activities
        .iter()
        .map(|a| {
            (
                (*a).to_string(),
                results.iter().filter(|r| r.trial.activity == *a).collect(),
            )
        })
        .collect();
    if activities.len() > 1 {
        groups.push((ALL_ACTIVITIES.to_string(), results.iter().collect()));
    }
    let mut out = Vec::new();
    for (activity, members) in groups {
        let usable: Vec<(&str, &TrialOutcome)> = members
            .iter()
            .filter(|r| r.status == TrialStatus::Ok)
            .filter_map(|r| r.outcome.as_ref().map(|o| (r.trial.id.as_str(), o)))
            .collect();
        let excluded = members.len() - usable.len();
        for response in Response::ALL {
            out.push(fit_one(&activity, response, &usable, excluded));
        }
    }
    out
}

/// One model on the trials `usable` (`excluded` others of the group were not `ok`).
fn fit_one(
    activity: &str,
    response: Response,
    usable: &[(&str, &TrialOutcome)],
    excluded: usize,
) -> StudyRegression {
    let mut y = Vec::new();
    let mut x: [Vec<f64>; 4] = Default::default();
    for (_, o) in usable {
        for (yi, xi) in response.observations(o) {
            y.push(yi);
            for (column, v) in x.iter_mut().zip(xi) {
                column.push(v);
            }
        }
    }
    let names = response.predictors();
    let mut left_out = Vec::new();
    let mut kept: Vec<(&str, &[f64])> = Vec::new();
    for (name, column) in names.iter().zip(&x) {
        let (lo, hi) = column
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        // Constant up to rounding (relative 1e-9), and NaN-free: left out.
        if !column.is_empty() && hi - lo <= 1e-9 * hi.abs().max(lo.abs()).max(1e-12) {
            left_out.push((*name).to_string());
        } else {
            kept.push((name, column));
        }
    }
    let note = if excluded > 0 {
        format!(" ({excluded} trial(s) not `ok` left out)")
    } else {
        String::new()
    };
    let (fit, skipped) = if kept.is_empty() {
        (
            None,
            Some(format!(
                "every predictor is constant over the observations{note}"
            )),
        )
    } else {
        match ols(&y, &kept) {
            Ok(fit) => (Some(fit), None),
            Err(e) => (None, Some(format!("{e}{note}"))),
        }
    };
    StudyRegression {
        activity: activity.to_string(),
        fit,
        left_out,
        observations: y.len(),
        response,
        skipped,
        trials: usable.iter().map(|(id, _)| (*id).to_string()).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(text: &str) -> Result<Study, StudyError> {
        let dir = std::env::temp_dir();
        Study::from_toml(text, &dir.join("trials.toml"))
    }

    #[test]
    fn bad_study_files_name_the_file_the_trial_and_the_key() {
        let dir = tempfile::tempdir().unwrap();
        let c3d = dir.path().join("a.c3d");
        std::fs::write(&c3d, b"").unwrap();
        let trial = format!(
            "[[trial]]\npath = {:?}\nsubject = \"S\"\nactivity = \"gait\"\ncondition = \"none\"\n",
            c3d.display().to_string()
        );
        let s = study(&trial).unwrap();
        assert_eq!(s.trials[0].id, "a");
        assert_eq!(s.trials[0].knee, KneeChoice::Lcp);
        let e = study(&format!("{trial}colour = 1\n")).unwrap_err();
        assert!(
            e.to_string().contains("trials.toml: line") && e.reason.contains("colour"),
            "{e}"
        );
        let e = study(&trial.replace("a.c3d", "missing.c3d")).unwrap_err();
        assert_eq!(e.place, "trial 1 (missing): path", "{e}");
        assert!(e.reason.contains("missing.c3d does not exist"), "{e}");
        let e = study(&format!("{trial}{trial}")).unwrap_err();
        assert_eq!(e.place, "trial 2 (a): id", "{e}");
        let e = study(&format!("{trial}mass-kg = -3\n")).unwrap_err();
        assert_eq!(e.place, "trial 1 (a): mass-kg", "{e}");
        let e = study(&format!("{trial}side = \"up\"\n")).unwrap_err();
        assert_eq!(e.place, "trial 1 (a): side", "{e}");
        let e = study(&format!("{trial}knee = \"pcp\"\n")).unwrap_err();
        assert_eq!(e.place, "trial 1 (a): trajectory", "{e}");
        let e = study(&trial.replace("subject = \"S\"\n", "")).unwrap_err();
        assert!(e.reason.contains("subject"), "{e}");
        let e = study(&trial.replace("\"gait\"", "\"\"")).unwrap_err();
        assert_eq!(e.place, "trial 1 (a): activity", "{e}");
        let e = study("knee = \"lcp\"\n").unwrap_err();
        assert!(e.reason.contains("no [[trial]]"), "{e}");
        let brace = dir.path().join("brace.toml");
        std::fs::write(&brace, "thigh-strap-m = 0.2\nshank-strap-m = 0.2\n[moment]\nkind = \"constant\"\nabduction-nm = nan\n").unwrap();
        let e = study(&format!(
            "{trial}orthosis = {:?}\n",
            brace.display().to_string()
        ))
        .unwrap_err();
        assert_eq!(e.place, "trial 1 (a): orthosis", "{e}");
        assert!(e.reason.contains("moment.abduction-nm"), "{e}");
        // A subject's mass is used by its trials; the trial's own wins.
        let with = format!("[subjects.S]\nmass-kg = 70.0\nsex = \"female\"\n{trial}");
        let s = study(&with).unwrap();
        assert_eq!(s.trials[0].mass_kg, Some(70.0));
        assert_eq!(s.trials[0].sex, Sex::Female);
        let s = study(&format!("{with}mass-kg = 71.5\n")).unwrap();
        assert_eq!(s.trials[0].mass_kg, Some(71.5));
    }

    /// A synthetic outcome whose observations are known.
    fn outcome(kam: [f64; 2], kfm: [f64; 2], ap: [f64; 2], medial_n: [f64; 2]) -> TrialOutcome {
        let at = |k: usize| AtPeak {
            flexion_deg: 10.0,
            lateral: PointLocation {
                ap_mm: ap[k],
                ml_mm: 20.0,
            },
            medial: PointLocation {
                ap_mm: ap[k],
                ml_mm: -20.0,
            },
            mr: medial_n[k] / 1000.0,
        };
        let curve = |v: [f64; 2]| CurveOutcome {
            impulse: 0.0,
            pk1: v[0],
            pk1_pct: 25.0,
            pk2: v[1],
            pk2_pct: 75.0,
        };
        let c = CompartmentOutcome {
            force_n: curve(medial_n),
            pk1: at(0),
            pk2: at(1),
        };
        TrialOutcome {
            body_weight_n: 500.0,
            compartments: [c, c, c],
            frames: 10,
            frames_solved: 10,
            kam_nm: curve(kam),
            kfm_nm: curve(kfm),
        }
    }

    fn result(id: &str, activity: &str, o: TrialOutcome) -> TrialResult {
        let trial = StudyTrial {
            id: id.into(),
            index: 1,
            path: PathBuf::from(format!("{id}.c3d")),
            subject: "S".into(),
            activity: activity.into(),
            condition: "c".into(),
            side: Side::Right,
            mass_kg: Some(50.0),
            sex: Sex::Male,
            orthosis: None,
            knee: KneeChoice::Lcp,
            trajectory: None,
            marker_set: None,
        };
        TrialResult::new(trial, 50.0, Ok(o))
    }

    /// The study's regression is `ols` on the table's observations, the constant ML
    /// predictor left out; too few observations is a reason, not a fit.
    #[test]
    fn the_regression_is_ols_on_the_peaks() {
        let data = [
            ([30.0, 25.0], [10.0, -5.0], [1.0, 3.0], [1000.0, 800.0]),
            ([35.0, 20.0], [12.0, -3.0], [0.5, 2.5], [1150.0, 700.0]),
            ([28.0, 27.0], [8.0, -8.0], [1.5, 2.0], [990.0, 870.0]),
            ([40.0, 22.0], [15.0, -1.0], [0.0, 3.5], [1300.0, 760.0]),
        ];
        let results: Vec<TrialResult> = data
            .iter()
            .enumerate()
            .map(|(k, (kam, kfm, ap, m))| {
                result(&format!("t{k}"), "gait", outcome(*kam, *kfm, *ap, *m))
            })
            .collect();
        let r = regressions(&results);
        assert_eq!(r.len(), 3, "one activity: no pooled models");
        let medial = &r[1];
        assert_eq!(medial.response, Response::Medial);
        assert_eq!(medial.observations, 8);
        assert_eq!(medial.left_out, ["medial_cp_ml_mm"]);
        let y: Vec<f64> = data.iter().flat_map(|d| d.3.map(|v| v / 500.0)).collect();
        let kam: Vec<f64> = data.iter().flat_map(|d| d.0).collect();
        let kfm: Vec<f64> = data.iter().flat_map(|d| d.1).collect();
        let ap: Vec<f64> = data.iter().flat_map(|d| d.2).collect();
        let direct = ols(
            &y,
            &[("kam_nm", &kam), ("kfm_nm", &kfm), ("medial_cp_ap_mm", &ap)],
        )
        .unwrap();
        assert_eq!(medial.fit.as_ref(), Some(&direct));
        let few = regressions(&results[..2]);
        assert!(few[0].fit.is_none());
        assert!(
            few[0]
                .skipped
                .as_deref()
                .unwrap()
                .contains("4 observations for 4 coefficients"),
            "{:?}",
            few[0].skipped
        );
    }
}
