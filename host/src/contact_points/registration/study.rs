//! The registration error study (`genu register-study`): how 2D/3D registration error on EOS
//! views becomes pose error and contact-point error, the accuracy table of the thesis.
//!
//! # Design
//! For each subject ([`super::subjects`]), posture (default 0–90° every 15°), condition and trial:
//! 1. the femur and tibia are placed in the scanner at the posture ([`super::subjects::scanner_poses`])
//!    and drawn into both views of the default EOS installation ([`super::synthetic::render_mask`]);
//! 2. the condition perturbs what the registration gets ([`Perturbation`]): the segmentation
//!    (pixel noise, dilation or erosion, gaps in the contour) or the model (smooth shape error);
//! 3. each bone is registered ([`super::fit::register`], default settings) from the true pose
//!    moved by exactly [`StudySettings::start_translation_mm`] in a random direction and turned
//!    by [`StudySettings::start_rotation_deg`] about a random axis (about the model's centroid);
//! 4. errors: the estimated pose against the true one at the knee centre, in the bone's own
//!    axes (X AP, Y PD, Z ML): translation (mm) and rotation vector (deg); the contact points
//!    (tibia frame, mm, per axis and compartment) and minimum distances of the estimated poses
//!    ([`crate::contact_points::contact`], default `contact.toml`, on the model the registration
//!    used) against those of the true poses and true meshes.
//!
//! RMSEs pool the trials and postures of a (subject, condition); `by_flexion` keeps the postures
//! apart. Everything is seeded ([`StudySettings::seed`]): a run repeats exactly.
//!
//! # What it shows, and why
//! The fits' weakest direction is the tibia's rotation about its long axis (Y): both EOS views
//! look horizontally, so a bone whose long axis is near the scan direction shows that rotation
//! only through its outline's asymmetry. It is worst near extension (0–30°), where the tibia
//! stands upright in the squat, and fades as it tilts (DM, 2 px dilation: 1.8° at 0°, 0.05° at
//! 60°, almost all about Y). Turning the tibia about its axis carries the two compartments'
//! contact points forwards and backwards, so under segmentation error the contact points err
//! most in AP, the lateral compartment most, and least in ML, as the thesis reports. Shape
//! error changes the articular surfaces themselves: the proximity patch then slides across the
//! flat plateau and ML errors grow larger than AP ones.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use super::RegistrationError;
use super::contour::Segment;
use super::eos::EosGeometry;
use super::fit::{FitSettings, Model, View, perturbed, register};
use super::projector::{Camera, Projector};
use super::raster::Window;
use super::subjects::{self, Posture, Subject};
use super::synthetic;
use super::target::Target;
use crate::contact_points::contact::{Compartment, ContactConfig, ContactModel, FrameContact};
use crate::io::mesh::TriMesh;
use crate::test_rng::Rng;

/// Margin of the rendered masks and of the far field around them (px, ≈ 27 mm).
pub const MARGIN_PX: i64 = 150;

/// What a condition does to the registration's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Perturbation {
    /// The exact silhouettes.
    None,
    /// A segmentation of a noisy radiograph ([`synthetic::noisy_segmentation`]).
    PixelNoise {
        /// Point-spread σ (px).
        blur_px: f64,
        /// Noise σ (bone–background contrast 1).
        noise_sd: f64,
    },
    /// The masks dilated (`radius_px > 0`) or eroded (`< 0`) by a disc.
    Morphology {
        /// Signed radius (px).
        radius_px: f64,
    },
    /// Pieces of the contour missing ([`synthetic::contour_with_gaps`]).
    Gaps {
        /// Number of gaps per view.
        gaps: usize,
        /// Fraction of the contour missing.
        fraction: f64,
    },
    /// The registered models differ from the bones by a smooth shape error
    /// ([`synthetic::perturb_shape`]).
    Shape {
        /// RMS normal displacement over the surface (mm).
        rms_mm: f64,
        /// Wavelength of the error (mm).
        wavelength_mm: f64,
    },
}

/// A named condition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// Its key in the table (`noise-free`, `dilate-1px`, …).
    pub name: String,
    /// What it does.
    pub perturbation: Perturbation,
}

impl Condition {
    fn new(name: &str, perturbation: Perturbation) -> Self {
        Self {
            name: name.to_owned(),
            perturbation,
        }
    }

    /// The default conditions: noise-free; pixel noise (1 px blur, σ 0.25); dilation and
    /// erosion by 1 and 2 px; three gaps removing 20 % of each contour; shape error 0.5 and
    /// 1 mm RMS (40 mm wavelength).
    pub fn defaults() -> Vec<Condition> {
        use Perturbation::*;
        vec![
            Condition::new("noise-free", None),
            Condition::new(
                "pixel-noise",
                PixelNoise {
                    blur_px: 1.0,
                    noise_sd: 0.25,
                },
            ),
            Condition::new("dilate-1px", Morphology { radius_px: 1.0 }),
            Condition::new("dilate-2px", Morphology { radius_px: 2.0 }),
            Condition::new("erode-1px", Morphology { radius_px: -1.0 }),
            Condition::new("erode-2px", Morphology { radius_px: -2.0 }),
            Condition::new(
                "gaps-20pct",
                Gaps {
                    gaps: 3,
                    fraction: 0.2,
                },
            ),
            Condition::new(
                "shape-0.5mm",
                Shape {
                    rms_mm: 0.5,
                    wavelength_mm: 40.0,
                },
            ),
            Condition::new(
                "shape-1mm",
                Shape {
                    rms_mm: 1.0,
                    wavelength_mm: 40.0,
                },
            ),
        ]
    }
}

/// The study's grid and settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudySettings {
    /// `lenhart2015`, `dm`, `dm-implant`.
    pub subjects: Vec<String>,
    /// Postures (deg).
    pub flexion_deg: Vec<f64>,
    /// Conditions.
    pub conditions: Vec<Condition>,
    /// Trials per (subject, posture, condition).
    pub trials: usize,
    /// Seed of every random draw.
    pub seed: u64,
    /// Start translation error (mm).
    pub start_translation_mm: f64,
    /// Start rotation error (deg).
    pub start_rotation_deg: f64,
    /// The registration's settings.
    #[serde(skip)]
    pub fit: FitSettings,
}

impl Default for StudySettings {
    fn default() -> Self {
        Self {
            subjects: vec!["lenhart2015".into(), "dm".into()],
            flexion_deg: subjects::STUDY_FLEXION_DEG.to_vec(),
            conditions: Condition::defaults(),
            trials: 1,
            seed: 17,
            start_translation_mm: 5.0,
            start_rotation_deg: 5.0,
            // The starts are within the capture range; restarts would only cost time when a
            // systematic segmentation error raises the contour RMS.
            fit: FitSettings {
                restarts: 0,
                ..FitSettings::default()
            },
        }
    }
}

/// One bone's pose error in one trial, in the bone's axes at the knee centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseError {
    /// Translation error (mm): X AP, Y PD, Z ML.
    pub translation_mm: [f64; 3],
    /// Rotation error vector (deg) about X, Y, Z.
    pub rotation_deg: [f64; 3],
}

impl PoseError {
    fn between(estimate: &Isometry3<f64>, truth: &Isometry3<f64>, knee_m: &Vector3<f64>) -> Self {
        let e = truth.inverse() * estimate;
        let k = Point3::from(*knee_m);
        let t = (e * k - k) * 1e3;
        let r = e.rotation.scaled_axis() * (180.0 / std::f64::consts::PI);
        Self {
            translation_mm: t.into(),
            rotation_deg: r.into(),
        }
    }

    /// |translation| (mm).
    pub fn translation_norm_mm(&self) -> f64 {
        Vector3::from(self.translation_mm).norm()
    }

    /// |rotation| (deg).
    pub fn rotation_norm_deg(&self) -> f64 {
        Vector3::from(self.rotation_deg).norm()
    }
}

/// One compartment's contact error in one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContactError {
    /// Contact point error in the tibia frame (mm): X AP, Y PD, Z ML.
    pub point_mm: [f64; 3],
    /// Minimum-distance error (mm).
    pub min_distance_mm: f64,
}

/// One trial's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trial {
    /// Subject.
    pub subject: String,
    /// Condition.
    pub condition: String,
    /// Posture label.
    pub posture: String,
    /// Its flexion (deg).
    pub flexion_deg: f64,
    /// Trial number.
    pub trial: usize,
    /// Femur pose error.
    pub femur: PoseError,
    /// Tibia pose error.
    pub tibia: PoseError,
    /// Medial contact error (`None` if the contact could not be computed).
    pub medial: Option<ContactError>,
    /// Lateral contact error.
    pub lateral: Option<ContactError>,
    /// Contour RMS of the femur and tibia fits (px).
    pub rms_px: [f64; 2],
    /// Weak directions flagged by the femur and tibia fits.
    pub weak: [usize; 2],
    /// Contour extractions of both fits.
    pub extractions: usize,
}

/// RMSEs of one bone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoneSummary {
    /// RMS of |translation error| (mm).
    pub translation_rmse_mm: f64,
    /// RMS per axis (X AP, Y PD, Z ML) (mm).
    pub translation_rmse_mm_xyz: [f64; 3],
    /// Largest |translation error| (mm).
    pub translation_max_mm: f64,
    /// RMS of |rotation error| (deg).
    pub rotation_rmse_deg: f64,
    /// RMS per axis (deg).
    pub rotation_rmse_deg_xyz: [f64; 3],
    /// Largest |rotation error| (deg).
    pub rotation_max_deg: f64,
}

/// RMSEs of one compartment's contact.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompartmentSummary {
    /// RMS of the contact point error per axis (X AP, Y PD, Z ML) (mm).
    pub rmse_mm_xyz: [f64; 3],
    /// RMS of |contact point error| (mm).
    pub rmse_mm: f64,
    /// RMS of the minimum-distance error (mm).
    pub min_distance_rmse_mm: f64,
    /// Trials whose contact could be computed.
    pub trials: usize,
}

/// The contact RMSEs at one flexion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlexionSummary {
    /// Flexion (deg).
    pub flexion_deg: f64,
    /// Medial.
    pub medial: CompartmentSummary,
    /// Lateral.
    pub lateral: CompartmentSummary,
    /// Femur pose RMSE.
    pub femur: BoneSummary,
    /// Tibia pose RMSE.
    pub tibia: BoneSummary,
}

/// One (subject, condition) row of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Subject.
    pub subject: String,
    /// Condition.
    pub condition: String,
    /// Trials pooled.
    pub trials: usize,
    /// Femur.
    pub femur: BoneSummary,
    /// Tibia.
    pub tibia: BoneSummary,
    /// Medial contact.
    pub medial: CompartmentSummary,
    /// Lateral contact.
    pub lateral: CompartmentSummary,
    /// The same per posture.
    pub by_flexion: Vec<FlexionSummary>,
}

/// The study's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Study {
    /// The grid.
    pub settings: StudySettings,
    /// One row per (subject, condition).
    pub rows: Vec<Row>,
    /// Every trial.
    #[serde(skip)]
    pub trials: Vec<Trial>,
    /// Trials whose registration failed (with why).
    pub failures: Vec<String>,
    /// Wall time (s).
    pub wall_time_s: f64,
}

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

fn bone_summary<'a>(errors: impl Iterator<Item = &'a PoseError> + Clone) -> BoneSummary {
    let axis = |f: fn(&PoseError) -> [f64; 3], k: usize| rms(errors.clone().map(move |e| f(e)[k]));
    let t = |e: &PoseError| e.translation_mm;
    let r = |e: &PoseError| e.rotation_deg;
    BoneSummary {
        translation_rmse_mm: rms(errors.clone().map(PoseError::translation_norm_mm)),
        translation_rmse_mm_xyz: [axis(t, 0), axis(t, 1), axis(t, 2)],
        translation_max_mm: errors
            .clone()
            .map(PoseError::translation_norm_mm)
            .fold(0.0, f64::max),
        rotation_rmse_deg: rms(errors.clone().map(PoseError::rotation_norm_deg)),
        rotation_rmse_deg_xyz: [axis(r, 0), axis(r, 1), axis(r, 2)],
        rotation_max_deg: errors.map(PoseError::rotation_norm_deg).fold(0.0, f64::max),
    }
}

fn compartment_summary<'a>(
    errors: impl Iterator<Item = &'a ContactError> + Clone,
) -> CompartmentSummary {
    let axis = |k: usize| rms(errors.clone().map(move |e| e.point_mm[k]));
    CompartmentSummary {
        rmse_mm_xyz: [axis(0), axis(1), axis(2)],
        rmse_mm: rms(errors.clone().map(|e| Vector3::from(e.point_mm).norm())),
        min_distance_rmse_mm: rms(errors.clone().map(|e| e.min_distance_mm)),
        trials: errors.count(),
    }
}

fn summarise(subject: &str, condition: &str, trials: &[&Trial]) -> Row {
    let femur = bone_summary(trials.iter().map(|t| &t.femur));
    let tibia = bone_summary(trials.iter().map(|t| &t.tibia));
    let medial = compartment_summary(trials.iter().filter_map(|t| t.medial.as_ref()));
    let lateral = compartment_summary(trials.iter().filter_map(|t| t.lateral.as_ref()));
    let mut flexions: Vec<f64> = trials.iter().map(|t| t.flexion_deg).collect();
    flexions.sort_by(f64::total_cmp);
    flexions.dedup();
    let by_flexion = flexions
        .iter()
        .map(|&f| {
            let at: Vec<&&Trial> = trials
                .iter()
                .filter(|t| t.flexion_deg.to_bits() == f.to_bits())
                .collect();
            FlexionSummary {
                flexion_deg: f,
                medial: compartment_summary(at.iter().filter_map(|t| t.medial.as_ref())),
                lateral: compartment_summary(at.iter().filter_map(|t| t.lateral.as_ref())),
                femur: bone_summary(at.iter().map(|t| &t.femur)),
                tibia: bone_summary(at.iter().map(|t| &t.tibia)),
            }
        })
        .collect();
    Row {
        subject: subject.to_owned(),
        condition: condition.to_owned(),
        trials: trials.len(),
        femur,
        tibia,
        medial,
        lateral,
        by_flexion,
    }
}

/// A subject with what its trials share: models and the true contact per posture.
struct Prepared {
    subject: Subject,
    femur_model: Model,
    tibia_model: Model,
    contact: ContactModel,
    truth: Vec<Option<FrameContact>>,
}

/// Reads a subject from the data directory.
pub fn load_subject(
    data: &Path,
    name: &str,
    flexion_deg: &[f64],
) -> Result<Subject, RegistrationError> {
    match name {
        "lenhart2015" => subjects::lenhart2015(data, flexion_deg),
        "dm" => subjects::dm(data, flexion_deg, false),
        "dm-implant" => subjects::dm(data, flexion_deg, true),
        other => Err(RegistrationError::InvalidConfig {
            path: "register-study".into(),
            field: "subjects".into(),
            message: format!("unknown subject {other:?} (lenhart2015, dm, dm-implant)"),
        }),
    }
}

/// The two EOS views the study images with.
fn cameras() -> Vec<Camera> {
    let g = EosGeometry::default_installation();
    vec![Camera::Eos(g.frontal), Camera::Eos(g.lateral)]
}

/// A seed for one draw, from the study seed and the draw's coordinates.
fn seed_of(parts: &[u64]) -> u64 {
    let mut rng = Rng(0x5EED_0017);
    let mut s = 0u64;
    for &p in parts {
        rng.0 ^= p.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        s = rng.next_u64();
    }
    s
}

/// The observation of `mesh` at `pose` in `view` under `perturbation` (not the shape error,
/// which is the model's).
fn observe(
    mesh: &TriMesh,
    pose: &Isometry3<f64>,
    view: &Camera,
    perturbation: &Perturbation,
    seed: u64,
    source: &str,
) -> Result<Target, RegistrationError> {
    let size = view.size();
    let mask = synthetic::render_mask(mesh, pose, view, MARGIN_PX).ok_or_else(|| {
        RegistrationError::NotInView {
            view: view.name().to_owned(),
            path: source.to_owned(),
        }
    })?;
    let mask = match *perturbation {
        Perturbation::PixelNoise { blur_px, noise_sd } => {
            synthetic::noisy_segmentation(&mask, blur_px, noise_sd, seed)
        }
        Perturbation::Morphology { radius_px } if radius_px > 0.0 => mask.dilate(radius_px),
        Perturbation::Morphology { radius_px } if radius_px < 0.0 => mask.erode(-radius_px),
        Perturbation::Gaps { gaps, fraction } => {
            let image = Window::image(size);
            let segments: Vec<Segment> =
                synthetic::contour_with_gaps(&mask, image, gaps, fraction, seed);
            let window = mask.window();
            return Target::from_segments(segments, size, window, source);
        }
        _ => mask,
    };
    Target::from_mask(&mask, size, MARGIN_PX, source)
}

impl Prepared {
    fn new(subject: Subject, fit: &FitSettings) -> Result<Self, RegistrationError> {
        let pixel_m = 0.179363e-3;
        let femur_model = Model::new(&subject.femur, fit, pixel_m);
        let tibia_model = Model::new(&subject.tibia, fit, pixel_m);
        let contact = subject.contact_model()?;
        let truth = subject
            .postures
            .iter()
            .map(|p| subject.contact(&contact, &p.label, &p.femur_to_tibia).ok())
            .collect();
        Ok(Self {
            subject,
            femur_model,
            tibia_model,
            contact,
            truth,
        })
    }

    /// One trial (module docs).
    fn trial(
        &self,
        settings: &StudySettings,
        views: &[Camera],
        index: (usize, usize, usize, usize),
    ) -> Result<Trial, String> {
        let (si, pi, ci, trial) = index;
        let s = &self.subject;
        let posture: &Posture = &s.postures[pi];
        let condition = &settings.conditions[ci];
        let label = format!(
            "{} {} {} trial {trial}",
            s.name, posture.label, condition.name
        );
        let seed = |what: u64| {
            seed_of(&[
                settings.seed,
                si as u64,
                pi as u64,
                ci as u64,
                trial as u64,
                what,
            ])
        };
        let (tf, tt) = subjects::scanner_poses(s, posture);
        // The models the registration uses (shape error: a perturbed copy).
        let shaped = |mesh: &TriMesh, what: u64| match condition.perturbation {
            Perturbation::Shape {
                rms_mm,
                wavelength_mm,
            } => Some(synthetic::perturb_shape(
                mesh,
                rms_mm * 1e-3,
                wavelength_mm * 1e-3,
                12,
                seed(what),
            )),
            _ => None,
        };
        let femur_shape = shaped(&s.femur, 1);
        let tibia_shape = shaped(&s.tibia, 2);
        let pixel_m = 0.179363e-3;
        let femur_model_owned = femur_shape
            .as_ref()
            .map(|m| Model::new(m, &settings.fit, pixel_m));
        let tibia_model_owned = tibia_shape
            .as_ref()
            .map(|m| Model::new(m, &settings.fit, pixel_m));
        let femur_model = femur_model_owned.as_ref().unwrap_or(&self.femur_model);
        let tibia_model = tibia_model_owned.as_ref().unwrap_or(&self.tibia_model);
        let mut estimates = Vec::new();
        let mut rms_px = [0.0; 2];
        let mut weak = [0; 2];
        let mut extractions = 0;
        for (b, (mesh, model, truth)) in
            [(&s.femur, femur_model, &tf), (&s.tibia, tibia_model, &tt)]
                .into_iter()
                .enumerate()
        {
            let targets = views
                .iter()
                .enumerate()
                .map(|(v, view)| {
                    observe(
                        mesh,
                        truth,
                        view,
                        &condition.perturbation,
                        seed(10 + 2 * b as u64 + v as u64),
                        &label,
                    )
                })
                .collect::<Result<Vec<Target>, _>>()
                .map_err(|e| format!("{label}: {e}"))?;
            let fit_views: Vec<View<'_>> = views
                .iter()
                .zip(&targets)
                .map(|(camera, target)| View { camera, target })
                .collect();
            let mut rng = Rng(seed(20 + b as u64));
            let axis = rng.random_direction();
            let dir = rng.random_direction();
            let start = perturbed(
                truth,
                model.full().centroid_m(),
                &(axis * settings.start_rotation_deg.to_radians()),
                &(dir * settings.start_translation_mm * 1e-3),
            );
            let fit = register(model, &fit_views, &start, &settings.fit)
                .map_err(|e| format!("{label}: {e}"))?;
            rms_px[b] = fit.rms_px;
            weak[b] = fit.conditioning.weak.len();
            extractions += fit.extractions;
            estimates.push(fit.pose);
        }
        let femur = PoseError::between(&estimates[0], &tf, &s.knee_in_femur_m);
        let tibia = PoseError::between(&estimates[1], &tt, &s.knee_in_tibia_m);
        // Contact of the estimate, on the surfaces the user would have.
        let f2t = estimates[1].inverse() * estimates[0];
        let shaped_contact;
        let contact_model =
            if s.contact_on_model && (femur_shape.is_some() || tibia_shape.is_some()) {
                let f = femur_shape.as_ref().unwrap_or(&s.contact_femur);
                let t = tibia_shape.as_ref().unwrap_or(&s.contact_tibia);
                shaped_contact = ContactModel::new(f, t, &ContactConfig::default())
                    .map_err(|e| format!("{label}: {e}"))?;
                &shaped_contact
            } else {
                &self.contact
            };
        let estimate = s.contact(contact_model, &posture.label, &f2t).ok();
        let compare = |c: Compartment| -> Option<ContactError> {
            let (e, t) = (estimate.as_ref()?, self.truth[pi].as_ref()?);
            let (e, t) = (e.compartment(c), t.compartment(c));
            Some(ContactError {
                point_mm: [0, 1, 2].map(|k| (e.tibia_m[k] - t.tibia_m[k]) * 1e3),
                min_distance_mm: (e.min_distance_m - t.min_distance_m) * 1e3,
            })
        };
        Ok(Trial {
            subject: s.name.clone(),
            condition: condition.name.clone(),
            posture: posture.label.clone(),
            flexion_deg: posture.flexion_deg,
            trial,
            femur,
            tibia,
            medial: compare(Compartment::Medial),
            lateral: compare(Compartment::Lateral),
            rms_px,
            weak,
            extractions,
        })
    }
}

/// Runs the study on the data in `data`; `progress(done, total)` after each trial.
pub fn run(
    data: &Path,
    settings: &StudySettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Study, RegistrationError> {
    let start = std::time::Instant::now();
    settings.fit.validate("register-study")?;
    let prepared: Vec<Prepared> = settings
        .subjects
        .par_iter()
        .map(|name| {
            Prepared::new(
                load_subject(data, name, &settings.flexion_deg)?,
                &settings.fit,
            )
        })
        .collect::<Result<_, _>>()?;
    let views = cameras();
    let mut jobs = Vec::new();
    for (si, p) in prepared.iter().enumerate() {
        for pi in 0..p.subject.postures.len() {
            for ci in 0..settings.conditions.len() {
                for t in 0..settings.trials {
                    jobs.push((si, pi, ci, t));
                }
            }
        }
    }
    let total = jobs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let outcomes: Vec<Result<Trial, String>> = jobs
        .par_iter()
        .map(|&job| {
            let r = prepared[job.0].trial(settings, &views, job);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total);
            r
        })
        .collect();
    let mut trials = Vec::new();
    let mut failures = Vec::new();
    for o in outcomes {
        match o {
            Ok(t) => trials.push(t),
            Err(e) => failures.push(e),
        }
    }
    let mut rows = Vec::new();
    for p in &prepared {
        for c in &settings.conditions {
            let these: Vec<&Trial> = trials
                .iter()
                .filter(|t| t.subject == p.subject.name && t.condition == c.name)
                .collect();
            if !these.is_empty() {
                rows.push(summarise(&p.subject.name, &c.name, &these));
            }
        }
    }
    Ok(Study {
        settings: settings.clone(),
        rows,
        trials,
        failures,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

impl Study {
    /// The row of a (subject, condition).
    pub fn row(&self, subject: &str, condition: &str) -> Option<&Row> {
        self.rows
            .iter()
            .find(|r| r.subject == subject && r.condition == condition)
    }

    /// Every trial as CSV (stable columns).
    pub fn write_trials_csv(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        writeln!(
            out,
            "subject,condition,posture,flexion_deg,trial,\
             femur_dx_mm,femur_dy_mm,femur_dz_mm,femur_rx_deg,femur_ry_deg,femur_rz_deg,\
             tibia_dx_mm,tibia_dy_mm,tibia_dz_mm,tibia_rx_deg,tibia_ry_deg,tibia_rz_deg,\
             medial_dx_mm,medial_dy_mm,medial_dz_mm,medial_min_distance_mm,\
             lateral_dx_mm,lateral_dy_mm,lateral_dz_mm,lateral_min_distance_mm,\
             femur_rms_px,tibia_rms_px"
        )?;
        for t in &self.trials {
            let mut line = format!(
                "{},{},{},{},{}",
                t.subject, t.condition, t.posture, t.flexion_deg, t.trial
            );
            for e in [&t.femur, &t.tibia] {
                for v in e.translation_mm.iter().chain(&e.rotation_deg) {
                    line.push_str(&format!(",{v:.6}"));
                }
            }
            for c in [&t.medial, &t.lateral] {
                match c {
                    Some(c) => {
                        for v in c.point_mm.iter().chain(std::iter::once(&c.min_distance_mm)) {
                            line.push_str(&format!(",{v:.6}"));
                        }
                    }
                    None => line.push_str(",,,,"),
                }
            }
            line.push_str(&format!(",{:.4},{:.4}", t.rms_px[0], t.rms_px[1]));
            writeln!(out, "{line}")?;
        }
        Ok(())
    }
}

impl Study {
    /// The contact-point RMSE per flexion of one subject, pooled over every condition but
    /// `noise-free`.
    pub fn pooled_by_flexion(&self, subject: &str) -> Vec<FlexionSummary> {
        let these: Vec<&Trial> = self
            .trials
            .iter()
            .filter(|t| t.subject == subject && t.condition != "noise-free")
            .collect();
        summarise(subject, "pooled", &these).by_flexion
    }
}

impl std::fmt::Display for Study {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{:<12} {:<12} {:>3} | {:>14} {:>14} | {:>20} {:>20} | {:>9}",
            "subject",
            "condition",
            "n",
            "femur mm / °",
            "tibia mm / °",
            "medial CP AP/PD/ML",
            "lateral CP AP/PD/ML",
            "dmin m/l"
        )?;
        for r in &self.rows {
            let cp = |c: &CompartmentSummary| {
                format!(
                    "{:.2}/{:.2}/{:.2}",
                    c.rmse_mm_xyz[0], c.rmse_mm_xyz[1], c.rmse_mm_xyz[2]
                )
            };
            writeln!(
                f,
                "{:<12} {:<12} {:>3} | {:>6.3} / {:>5.3} {:>6.3} / {:>5.3} | {:>20} {:>20} | {:.2}/{:.2}",
                r.subject,
                r.condition,
                r.trials,
                r.femur.translation_rmse_mm,
                r.femur.rotation_rmse_deg,
                r.tibia.translation_rmse_mm,
                r.tibia.rotation_rmse_deg,
                cp(&r.medial),
                cp(&r.lateral),
                r.medial.min_distance_rmse_mm,
                r.lateral.min_distance_rmse_mm
            )?;
        }
        writeln!(
            f,
            "RMSE over postures and trials; pose errors at the knee centre in the bone's axes, \
             contact points in the tibia frame (mm); {} trial(s) failed; {:.1} s",
            self.failures.len(),
            self.wall_time_s
        )
    }
}
