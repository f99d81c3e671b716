//! `genu register --config squat.toml`: femur and tibia registered onto the views of several
//! postures, written as the pose CSV that `genu contact` reads, and optionally the contact
//! points and their cubic fit (`genu contact`, `genu fit`) in the same run.
//!
//! # `squat.toml`
//! Paths are relative to the file. Every key is checked (`deny_unknown_fields`).
//!
//! ```toml
//! geometry = "eos.toml"          # optional: default the documented installation
//!
//! [femur]
//! mesh = "femur.stl"             # in the femur frame: X anterior, Y proximal, Z lateral
//! unit = "m"                     # "m" (default) or "mm"
//! landmarks = "femur-marks.csv"  # optional: name,x,y,z in the mesh frame and unit
//!
//! [tibia]
//! mesh = "tibia.stl"
//!
//! [output]
//! poses = "squat-poses.csv"      # the pose CSV genu contact reads (femur → tibia, metres)
//! report = "squat-report.json"   # optional: every fit (cost, iterations, conditioning, poses);
//!                                # written by the CLI from [`RegisterRun`]
//! overlays = "overlays"          # optional: a PNG per posture, bone and view
//! contact = "squat-contact.csv"  # optional: genu contact on the registered poses
//! contact-config = "contact.toml"  # optional
//! trajectory = "squat-trajectory.toml"  # optional: genu fit (needs contact)
//!
//! [fit]                          # optional: fit::FitSettings
//! restarts = 6
//!
//! [[posture]]
//! label = "squat00"
//! flexion-deg = 0.0              # optional: the nominal angle (the CSV's flexion_deg)
//! femur = { frontal = "p00/femur-frontal.png", lateral = "p00/femur-lateral.png" }
//! tibia = { frontal = "p00/tibia-frontal.png", lateral = "p00/tibia-lateral.csv" }
//! radiographs = { frontal = "p00/frontal.png", lateral = "p00/lateral.png" }  # optional
//! femur-initial = "auto"         # optional, see below
//! ```
//!
//! Views are named as in the geometry (`frontal`, `lateral`, or the cameras' names); each
//! bone needs at least two. An observation is a mask PNG or a contour CSV ([`super::image_io`]).
//!
//! # Initial poses (`femur-initial`, `tibia-initial`)
//! - `"auto"` (the default): the bone stands as a squatting leg does at the posture's nominal
//!   flexion (the tibia leaning forward by half of it, the femur back by half; upright without
//!   `flexion-deg`), and its silhouettes' centroids are brought onto the masks' centroids
//!   ([`super::landmarks::from_masks`]);
//! - `"previous"`: the previous posture's orientation of that bone, placed the same way;
//! - `{ landmarks = { frontal = "marks-f.csv", lateral = "marks-l.csv" } }`: landmarks clicked
//!   in the views (`name,u_px,v_px`), matched by name with the bone's `landmarks`;
//! - `{ translation-mm = [x, y, z], rotation-deg = [rx, ry, rz] }`: mesh → scanner, the rotation
//!   as a rotation vector in degrees.
//!
//! Whatever the start, the fit restarts around it when the result is poor
//! ([`super::fit::FitSettings::restarts`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::RegistrationError;
use super::fit::{Fit2d3d, FitSettings, Model, View, register};
use super::geometry::read_geometry;
use super::image_io::{
    overlay_path, read_landmarks_2d, read_landmarks_3d, read_target, write_overlay,
};
use super::landmarks::{from_landmarks, from_masks};
use super::projector::{Camera, Projector};
use super::target::Target;
use crate::contact_points::pose::{PoseFormat, PoseFrame, PoseSequence};
use crate::io::mesh::{LengthUnit, TriMesh};

/// The far field's margin around each observed contour (px, ≈ 27 mm at the EOS pitch).
pub const MARGIN_PX: i64 = 150;

/// The unit of a mesh file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
pub enum Unit {
    /// Metres.
    #[default]
    #[serde(rename = "m")]
    Metre,
    /// Millimetres.
    #[serde(rename = "mm")]
    Millimetre,
}

impl Unit {
    fn length_unit(self) -> LengthUnit {
        match self {
            Unit::Metre => LengthUnit::Metre,
            Unit::Millimetre => LengthUnit::Millimetre,
        }
    }
}

/// `[femur]` / `[tibia]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct BoneConfig {
    /// The STL.
    pub mesh: PathBuf,
    /// Its unit.
    #[serde(default)]
    pub unit: Unit,
    /// Landmarks on the mesh (`name,x,y,z`).
    pub landmarks: Option<PathBuf>,
}

/// `[output]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct OutputConfig {
    /// The pose CSV.
    pub poses: PathBuf,
    /// The JSON report.
    pub report: Option<PathBuf>,
    /// The overlay directory.
    pub overlays: Option<PathBuf>,
    /// The contact CSV.
    pub contact: Option<PathBuf>,
    /// `contact.toml`.
    pub contact_config: Option<PathBuf>,
    /// The trajectory TOML.
    pub trajectory: Option<PathBuf>,
}

/// How a bone's initial pose is found.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Initial {
    /// `"auto"` or `"previous"`.
    Named(InitialKind),
    /// Landmarks clicked in the views.
    Landmarks(LandmarkFiles),
    /// An explicit pose.
    Pose(ExplicitPose),
}

/// The named initial poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialKind {
    /// From the nominal flexion and the masks.
    Auto,
    /// The previous posture's orientation, placed on the masks.
    Previous,
}

/// `{ landmarks = { view = "file.csv", … } }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkFiles {
    /// Per view, the clicked landmarks.
    pub landmarks: BTreeMap<String, PathBuf>,
}

/// `{ translation-mm = [..], rotation-deg = [..] }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ExplicitPose {
    /// Translation (mm).
    pub translation_mm: [f64; 3],
    /// Rotation vector (deg).
    pub rotation_deg: [f64; 3],
}

/// One `[[posture]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct PostureConfig {
    /// Label (the pose CSV's `label`).
    pub label: String,
    /// Nominal flexion (deg).
    pub flexion_deg: Option<f64>,
    /// Femur observation per view.
    pub femur: BTreeMap<String, PathBuf>,
    /// Tibia observation per view.
    pub tibia: BTreeMap<String, PathBuf>,
    /// Radiographs per view, for the overlays.
    pub radiographs: Option<BTreeMap<String, PathBuf>>,
    /// Femur start.
    pub femur_initial: Option<Initial>,
    /// Tibia start.
    pub tibia_initial: Option<Initial>,
}

/// `squat.toml` (module docs).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RegisterConfig {
    /// The geometry file.
    pub geometry: Option<PathBuf>,
    /// The femur.
    pub femur: BoneConfig,
    /// The tibia.
    pub tibia: BoneConfig,
    /// The outputs.
    pub output: OutputConfig,
    /// The fit's settings.
    #[serde(default)]
    pub fit: FitSettings,
    /// The postures.
    #[serde(rename = "posture")]
    pub postures: Vec<PostureConfig>,
}

impl RegisterConfig {
    /// Reads `squat.toml` and resolves its paths against its directory.
    pub fn read(path: &Path) -> Result<Self, RegistrationError> {
        let text = std::fs::read_to_string(path).map_err(|source| RegistrationError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut c: RegisterConfig =
            toml::from_str(&text).map_err(|e| RegistrationError::Config {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let at = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        };
        if let Some(g) = &mut c.geometry {
            at(g);
        }
        for b in [&mut c.femur, &mut c.tibia] {
            at(&mut b.mesh);
            if let Some(l) = &mut b.landmarks {
                at(l);
            }
        }
        let o = &mut c.output;
        at(&mut o.poses);
        for p in [
            &mut o.report,
            &mut o.overlays,
            &mut o.contact,
            &mut o.contact_config,
            &mut o.trajectory,
        ]
        .into_iter()
        .flatten()
        {
            at(p);
        }
        for p in &mut c.postures {
            for f in p.femur.values_mut().chain(p.tibia.values_mut()) {
                at(f);
            }
            if let Some(r) = &mut p.radiographs {
                r.values_mut().for_each(&at);
            }
            for i in [&mut p.femur_initial, &mut p.tibia_initial]
                .into_iter()
                .flatten()
            {
                if let Initial::Landmarks(l) = i {
                    l.landmarks.values_mut().for_each(&at);
                }
            }
        }
        c.validate(&path.display().to_string())?;
        Ok(c)
    }

    fn validate(&self, path: &str) -> Result<(), RegistrationError> {
        let invalid = |field: String, message: String| RegistrationError::InvalidConfig {
            path: path.to_owned(),
            field,
            message,
        };
        self.fit.validate(path)?;
        if self.postures.is_empty() {
            return Err(invalid("posture".into(), "no [[posture]]".into()));
        }
        if self.output.trajectory.is_some() && self.output.contact.is_none() {
            return Err(invalid(
                "output.trajectory".into(),
                "the fit needs the contact points: give output.contact too".into(),
            ));
        }
        let mut labels: Vec<&str> = self.postures.iter().map(|p| p.label.as_str()).collect();
        labels.sort_unstable();
        if let Some(w) = labels.windows(2).find(|w| w[0] == w[1]) {
            return Err(invalid("posture.label".into(), format!("{:?} twice", w[0])));
        }
        for p in &self.postures {
            if let Some(f) = p.flexion_deg
                && !f.is_finite()
            {
                return Err(invalid(
                    format!("posture {}: flexion-deg", p.label),
                    format!("{f} is not finite"),
                ));
            }
            for i in [&p.femur_initial, &p.tibia_initial].into_iter().flatten() {
                if let Initial::Pose(e) = i
                    && e.translation_mm
                        .iter()
                        .chain(&e.rotation_deg)
                        .any(|v| !v.is_finite())
                {
                    return Err(RegistrationError::NonFinitePose {
                        path: path.to_owned(),
                        what: format!("posture {}: the initial pose {e:?}", p.label),
                    });
                }
            }
        }
        Ok(())
    }
}

/// One bone's registration in one posture.
#[derive(Debug, Clone, Serialize)]
pub struct BoneResult {
    /// How the start was found (`auto`, `previous`, `landmarks`, `explicit`).
    pub initial: String,
    /// Mesh → scanner at the start, row-major 4 × 4 (m).
    pub initial_pose: [[f64; 4]; 4],
    /// Mesh → scanner at the result.
    pub pose: [[f64; 4]; 4],
    /// The fit.
    pub fit: Fit2d3d,
}

/// One posture's result.
#[derive(Debug, Clone, Serialize)]
pub struct PostureResult {
    /// Label.
    pub label: String,
    /// Flexion of the result in genu's convention (deg).
    pub flexion_deg: f64,
    /// The femur.
    pub femur: BoneResult,
    /// The tibia.
    pub tibia: BoneResult,
}

/// A whole run.
#[derive(Debug, Clone, Serialize)]
pub struct RegisterRun {
    /// The postures registered.
    pub postures: Vec<PostureResult>,
    /// Postures that failed, with why.
    pub failures: Vec<String>,
    /// The written files.
    pub written: Vec<PathBuf>,
}

fn matrix(iso: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = iso.to_homogeneous();
    let mut out = [[0.0; 4]; 4];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

/// A bone ready to register: mesh, model, landmarks.
struct Bone {
    name: &'static str,
    mesh: TriMesh,
    model: Model,
    landmarks: Option<Vec<(String, Vector3<f64>)>>,
}

impl Bone {
    fn new(
        name: &'static str,
        c: &BoneConfig,
        fit: &FitSettings,
        pixel_m: f64,
    ) -> Result<Self, RegistrationError> {
        let unit = c.unit.length_unit();
        let mesh = super::mesh_check::read_bone_mesh(&c.mesh, unit)?;
        let model = Model::new(&mesh, fit, pixel_m);
        let landmarks = c
            .landmarks
            .as_ref()
            .map(|p| read_landmarks_3d(p, unit.metres_per_unit()))
            .transpose()?;
        Ok(Self {
            name,
            mesh,
            model,
            landmarks,
        })
    }
}

/// The squat orientation at a nominal flexion: tibia leaning forward by half of it, femur back
/// by half (rotations about the scanner's Z).
fn squat_rotation(bone: &str, flexion_deg: Option<f64>) -> UnitQuaternion<f64> {
    let half = 0.5 * flexion_deg.unwrap_or(0.0).to_radians();
    let angle = if bone == "tibia" { -half } else { half };
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

/// Runs the registration of every posture (module docs) and writes the outputs. `progress`
/// is called with (postures done, total).
pub fn run(
    config_path: &Path,
    progress: &dyn Fn(usize, usize),
) -> Result<RegisterRun, RegistrationError> {
    let config = RegisterConfig::read(config_path)?;
    let cameras: Vec<Camera> = match &config.geometry {
        Some(g) => read_geometry(g)?,
        None => {
            let g = super::eos::EosGeometry::default_installation();
            vec![Camera::Eos(g.frontal), Camera::Eos(g.lateral)]
        }
    };
    let pixel_m = cameras
        .iter()
        .map(|c| c.nominal_pixel_m())
        .fold(f64::INFINITY, f64::min);
    let femur = Bone::new("femur", &config.femur, &config.fit, pixel_m)?;
    let tibia = Bone::new("tibia", &config.tibia, &config.fit, pixel_m)?;
    let camera = |name: &str, posture: &str| -> Result<&Camera, RegistrationError> {
        cameras
            .iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| RegistrationError::InvalidConfig {
                path: config_path.display().to_string(),
                field: format!("posture {posture}"),
                message: format!(
                    "no view {name:?} in the geometry (views: {})",
                    cameras
                        .iter()
                        .map(|c| c.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    };
    let mut results = Vec::new();
    let mut failures = Vec::new();
    let mut previous: [Option<UnitQuaternion<f64>>; 2] = [None, None];
    let total = config.postures.len();
    for (n, posture) in config.postures.iter().enumerate() {
        let outcome = (|| -> Result<PostureResult, RegistrationError> {
            let mut bones = Vec::new();
            for (b, (bone, files, initial)) in [
                (&femur, &posture.femur, &posture.femur_initial),
                (&tibia, &posture.tibia, &posture.tibia_initial),
            ]
            .into_iter()
            .enumerate()
            {
                if files.len() < 2 {
                    return Err(RegistrationError::InvalidConfig {
                        path: config_path.display().to_string(),
                        field: format!("posture {}: {}", posture.label, bone.name),
                        message: format!("{} view(s); a 3D pose needs at least two", files.len()),
                    });
                }
                let mut views: Vec<(&Camera, Target)> = Vec::new();
                for (view, file) in files {
                    let cam = camera(view, &posture.label)?;
                    views.push((cam, read_target(file, cam, MARGIN_PX)?));
                }
                let (start, how) = initial_pose(
                    bone,
                    initial.as_ref(),
                    previous[b],
                    posture,
                    &views,
                    &camera,
                )?;
                let fit_views: Vec<View<'_>> = views
                    .iter()
                    .map(|(c, t)| View {
                        camera: *c,
                        target: t,
                    })
                    .collect();
                let fit = register(&bone.model, &fit_views, &start, &config.fit)?;
                if let Some(dir) = &config.output.overlays {
                    std::fs::create_dir_all(dir).map_err(|source| RegistrationError::Io {
                        path: dir.clone(),
                        source,
                    })?;
                    for (cam, target) in &views {
                        let radiograph =
                            posture.radiographs.as_ref().and_then(|r| r.get(cam.name()));
                        let out = overlay_path(dir, &posture.label, bone.name, cam.name());
                        write_overlay(
                            &out,
                            target,
                            *cam,
                            bone.model.full(),
                            &fit.pose,
                            radiograph.map(PathBuf::as_path),
                        )?;
                    }
                }
                bones.push(BoneResult {
                    initial: how,
                    initial_pose: matrix(&start),
                    pose: matrix(&fit.pose),
                    fit,
                });
            }
            let (Some(t), Some(f)) = (bones.pop(), bones.pop()) else {
                return Err(RegistrationError::InvalidConfig {
                    path: config_path.display().to_string(),
                    field: format!("posture {}", posture.label),
                    message: "a bone was not registered".into(),
                });
            };
            let f2t = t.fit.pose.inverse() * f.fit.pose;
            Ok(PostureResult {
                label: posture.label.clone(),
                flexion_deg: crate::contact_points::pose::flexion_deg(&f2t),
                femur: f,
                tibia: t,
            })
        })();
        match outcome {
            Ok(r) => {
                previous = [
                    Some(r.femur.fit.pose.rotation),
                    Some(r.tibia.fit.pose.rotation),
                ];
                results.push(r);
            }
            Err(e) => failures.push(format!("posture {}: {e}", posture.label)),
        }
        progress(n + 1, total);
    }
    let mut run = RegisterRun {
        postures: results,
        failures,
        written: Vec::new(),
    };
    write_outputs(&config, config_path, &femur.mesh, &tibia.mesh, &mut run)?;
    Ok(run)
}

/// The start of one bone in one posture (module docs), and how it was found.
fn initial_pose<'c>(
    bone: &Bone,
    initial: Option<&Initial>,
    previous: Option<UnitQuaternion<f64>>,
    posture: &PostureConfig,
    views: &[(&'c Camera, Target)],
    camera: &dyn Fn(&str, &str) -> Result<&'c Camera, RegistrationError>,
) -> Result<(Isometry3<f64>, String), RegistrationError> {
    let what = format!("posture {}, {}", posture.label, bone.name);
    let masks = |rotation: UnitQuaternion<f64>| -> Result<Isometry3<f64>, RegistrationError> {
        let pairs: Vec<(&dyn Projector, &super::raster::Mask)> = views
            .iter()
            .filter_map(|(c, t)| t.mask.as_ref().map(|m| (*c as &dyn Projector, m)))
            .collect();
        if pairs.len() < 2 {
            // Contour CSVs: centre on the contours' points instead.
            return centre_on_contours(bone, rotation, views, &what);
        }
        from_masks(&bone.mesh, rotation, &pairs, &what)
    };
    let auto = || masks(squat_rotation(bone.name, posture.flexion_deg));
    match initial {
        None | Some(Initial::Named(InitialKind::Auto)) => Ok((auto()?, "auto".into())),
        Some(Initial::Named(InitialKind::Previous)) => match previous {
            Some(r) => Ok((masks(r)?, "previous".into())),
            None => Ok((auto()?, "auto (no previous posture)".into())),
        },
        Some(Initial::Pose(e)) => {
            let pose = Isometry3::from_parts(
                Translation3::from(Vector3::from(e.translation_mm) * 1e-3),
                UnitQuaternion::from_scaled_axis(
                    Vector3::from(e.rotation_deg).map(f64::to_radians),
                ),
            );
            Ok((pose, "explicit".into()))
        }
        Some(Initial::Landmarks(files)) => {
            let Some(model) = &bone.landmarks else {
                return Err(RegistrationError::InvalidConfig {
                    path: what.clone(),
                    field: format!("{}-initial", bone.name),
                    message: format!(
                        "landmarks clicked in the views need the {} mesh's landmarks \
                         ([{}] landmarks = …)",
                        bone.name, bone.name
                    ),
                });
            };
            let mut clicked = Vec::new();
            for (view, file) in &files.landmarks {
                clicked.push((camera(view, &posture.label)?, read_landmarks_2d(file)?));
            }
            let refs: Vec<super::landmarks::ClickedView<'_>> = clicked
                .iter()
                .map(|(c, l)| (*c as &dyn Projector, l.as_slice()))
                .collect();
            Ok((from_landmarks(model, &refs, &what)?, "landmarks".into()))
        }
    }
}

/// For contour observations: the mesh's centroid put on the triangulated centroids of the
/// contours' points.
fn centre_on_contours(
    bone: &Bone,
    rotation: UnitQuaternion<f64>,
    views: &[(&Camera, Target)],
    what: &str,
) -> Result<Isometry3<f64>, RegistrationError> {
    let rays: Vec<_> = views
        .iter()
        .filter(|(_, t)| !t.points.is_empty())
        .map(|(c, t)| {
            let n = t.points.len() as f64;
            let (su, sv) = t
                .points
                .iter()
                .fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
            c.ray([su / n, sv / n])
        })
        .collect();
    let at = super::projector::triangulate(&rays).ok_or_else(|| RegistrationError::Degenerate {
        what: what.to_owned(),
        message: "the contours' centroids cannot be triangulated".into(),
    })?;
    let c = bone.model.full().centroid_m();
    Ok(Translation3::from(at) * rotation * Translation3::from(-c))
}

/// Writes the pose CSV, and the contact and fit when asked (the report is the caller's: it is
/// [`RegisterRun`] as JSON).
fn write_outputs(
    config: &RegisterConfig,
    config_path: &Path,
    femur: &TriMesh,
    tibia: &TriMesh,
    run: &mut RegisterRun,
) -> Result<(), RegistrationError> {
    let out = &config.output;
    let frames: Vec<PoseFrame> = run
        .postures
        .iter()
        .zip(0..)
        .map(|(p, i)| {
            let f2t = p.tibia.fit.pose.inverse() * p.femur.fit.pose;
            let nominal = config
                .postures
                .iter()
                .find(|c| c.label == p.label)
                .and_then(|c| c.flexion_deg);
            PoseFrame {
                label: p.label.clone(),
                time: f64::from(i),
                femur_to_tibia: f2t,
                flexion_deg: nominal.unwrap_or(p.flexion_deg),
            }
        })
        .collect();
    let sequence = PoseSequence {
        source: out.poses.clone(),
        format: PoseFormat::Csv,
        to_genu: Isometry3::identity(),
        frames,
    };
    if !sequence.frames.is_empty() {
        let comment = format!(
            "source: genu register --config {}; femur_to_tibia maps {} points into the {} frame \
             (metres)",
            config_path.display(),
            config.femur.mesh.display(),
            config.tibia.mesh.display()
        );
        crate::contact_points::pose::write_pose_csv(&out.poses, &sequence, &[&comment]).map_err(
            |e| RegistrationError::Mesh {
                path: out.poses.clone(),
                message: e.to_string(),
            },
        )?;
        run.written.push(out.poses.clone());
    }
    if let Some(contact_csv) = &out.contact
        && !sequence.frames.is_empty()
    {
        let contact_config = match &out.contact_config {
            Some(p) => crate::contact_points::contact::ContactConfig::read(p).map_err(|e| {
                RegistrationError::Mesh {
                    path: p.clone(),
                    message: e.to_string(),
                }
            })?,
            None => crate::contact_points::contact::ContactConfig::default(),
        };
        let model =
            crate::contact_points::contact::ContactModel::new(femur, tibia, &contact_config)
                .map_err(|e| RegistrationError::Mesh {
                    path: config.tibia.mesh.clone(),
                    message: e.to_string(),
                })?;
        let mut frames = Vec::new();
        for f in &sequence.frames {
            match model.frame(f) {
                Ok(c) => frames.push(c),
                Err(e) => run
                    .failures
                    .push(format!("posture {}: contact: {e}", f.label)),
            }
        }
        crate::contact_points::contact::table::write_csv_file(contact_csv, &frames).map_err(
            |e| RegistrationError::Mesh {
                path: contact_csv.clone(),
                message: e.to_string(),
            },
        )?;
        run.written.push(contact_csv.clone());
        if let Some(traj) = &out.trajectory {
            // A fit that cannot be made (too few postures) is reported, not fatal: the poses
            // and contact points are written.
            match crate::contact_points::trajectory::fit(&frames) {
                Ok(fit) => {
                    let file = crate::contact_points::trajectory::TrajectoryFile::from_fit(
                        &fit,
                        &contact_csv.display().to_string(),
                    );
                    crate::contact_points::trajectory::write_toml(traj, &file).map_err(|e| {
                        RegistrationError::Mesh {
                            path: traj.clone(),
                            message: e.to_string(),
                        }
                    })?;
                    run.written.push(traj.clone());
                }
                Err(e) => run
                    .failures
                    .push(format!("{}: not written: {e}", traj.display())),
            }
        }
    }
    Ok(())
}
