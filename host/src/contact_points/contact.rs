//! Tibiofemoral contact points from posed surfaces: the weighted centre of proximity per
//! compartment (methods.md §1.3, after Anderst & Tashman 2003).
//!
//! # Tour
//! - [`ContactModel::new`] checks both meshes ([`TriMesh::validate`]), builds one BVH per bone
//!   (once) and selects the tibial articular vertices with their areas and compartments.
//! - [`ContactModel::frame`] takes one [`PoseFrame`] and returns a [`FrameContact`]: per
//!   compartment, the contact point in both bone frames, the signed minimum distance, the
//!   proximity area and vertex count; [`ContactModel::frame_warm`] does the same for a sequence,
//!   each frame's searches starting from the last frame's answers ([`WarmStart`]), and
//!   [`ContactModel::frame_with`] with another closest-point method (the brute-force oracle).
//! - [`read_posed_knee`] reads the surfaces and poses from files into genu's frames (and a left
//!   knee into a right knee's): what [`ContactModel`] takes.
//! - [`ContactConfig`] (from `contact.toml`, see [`config`]) holds the choices: articular region,
//!   eminence band, proximity bound, weights.
//! - [`table`]: the contact CSV that `genu contact` writes and `genu fit` / `genu compare` read,
//!   and the per-compartment summary of a run.
//!
//! # Method, per frame and compartment
//! 1. Each articular tibial vertex `p_T` (tibia frame) is moved into the femur frame,
//!    `p_F = femur_to_tibia⁻¹ · p_T` (only the query points move; the BVHs never change), and its
//!    signed distance `d` to the femur is found: positive in a gap, negative in penetration (the
//!    femur's normals point out of the bone, towards the tibia).
//! 2. Vertices with `d > max-distance-m` (a gap) are out of range; penetration is never out of
//!    range, however deep (searched without the bound once it is deeper than half of it). `d_min` is the
//!    smallest `d` in range, the true signed minimum distance; `penetration` is `d_min < 0`.
//! 3. The proximity region is `d ≤ τ`, with `τ = d_min + relative-m` or `τ = threshold-m`.
//! 4. Its weighted centroid `Σ wᵢ pᵢ / Σ wᵢ`, `wᵢ = Aᵢ φ(dᵢ)` (`Aᵢ` one third of the adjacent
//!    triangle areas, `φ` per [`Weighting`]), is projected onto the tibial surface (closest
//!    point): that one physical point is reported in the tibia frame and, through the pose, in
//!    the femur frame.
//!
//! # Conventions
//! Tibia frame X anterior, Y proximal, Z lateral for a right knee (a left knee is mirrored,
//! `z → −z`, before it gets here): medial is `z < 0`, lateral `z > 0`, split by the sagittal plane
//! `z = 0` of the tibia mesh's frame. Files in other frames (the Grand Challenge implants: X
//! posterior, Z medial) are turned into these first with [`in_genu_frames`]. The meshes are given in their own bone (or implant) frames;
//! the pose maps femur coordinates into tibia coordinates. Flexion is positive in flexion
//! ([`crate::contact_points::pose::flexion_deg`]).

pub mod config;
pub mod table;

use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3};

use crate::contact_points::distance::{Bvh, DistanceError, MeshDistance};
use crate::contact_points::pose::{PoseFrame, PoseSequence, transform_mesh};
use crate::io::mesh::{MeshError, TriMesh};

pub use config::{ContactConfig, Proximity, Weighting};

/// One of the two tibiofemoral compartments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Compartment {
    /// `z < 0` (right knee).
    Medial,
    /// `z > 0` (right knee).
    Lateral,
}

impl Compartment {
    /// Both, medial first (the order of the CSV columns).
    pub const ALL: [Compartment; 2] = [Compartment::Medial, Compartment::Lateral];

    /// `"medial"` or `"lateral"`: the CSV column prefix and JSON key.
    pub fn name(self) -> &'static str {
        match self {
            Compartment::Medial => "medial",
            Compartment::Lateral => "lateral",
        }
    }
}

impl fmt::Display for Compartment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which bone a mesh problem is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bone {
    /// The femur (or femoral component).
    Femur,
    /// The tibia (or tibial insert).
    Tibia,
}

impl fmt::Display for Bone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Bone::Femur => "femur",
            Bone::Tibia => "tibia",
        })
    }
}

/// Why contact points cannot be computed.
#[derive(Debug, thiserror::Error)]
pub enum ContactError {
    /// A mesh is empty, non-manifold, degenerate or not finite.
    #[error("{bone} mesh: {source}")]
    Mesh {
        /// Which mesh.
        bone: Bone,
        /// What [`TriMesh::validate`] found.
        #[source]
        source: MeshError,
    },
    /// The distance structure of a mesh could not be built.
    #[error("{bone} mesh: {source}")]
    Distance {
        /// Which mesh.
        bone: Bone,
        /// What the BVH reported.
        #[source]
        source: DistanceError,
    },
    /// No tibial vertex passes the articular test in a compartment.
    #[error(
        "tibia mesh: no articular vertex in the {compartment} compartment (normal within \
         {tilt_deg}° of +Y, within {depth_m} m of the top, |z| ≥ {band_m} m); is the mesh in \
         the tibia frame (Y proximal, Z lateral)?"
    )]
    NoArticularVertices {
        /// The empty compartment.
        compartment: Compartment,
        /// `articular-max-tilt-deg` in use.
        tilt_deg: f64,
        /// `articular-depth-m` in use.
        depth_m: f64,
        /// `eminence-band-m` in use.
        band_m: f64,
    },
    /// In this frame no articular vertex of a compartment is within `max-distance-m` of the femur.
    #[error(
        "frame {frame}: no tibial vertex of the {compartment} compartment within {max_distance_m} m \
         of the femur (the closest is {}); are the bones apart or the pose wrong?",
        closest_m.map_or("unknown".to_owned(), |d| format!("{d:.4} m away"))
    )]
    EmptyCompartment {
        /// The frame's label.
        frame: String,
        /// The empty compartment.
        compartment: Compartment,
        /// `max-distance-m` in use.
        max_distance_m: f64,
        /// The smallest `|signed distance|` of the compartment's vertices, if any.
        closest_m: Option<f64>,
    },
    /// The pose has a NaN or infinite entry.
    #[error("frame {frame}: the femur-to-tibia pose is not finite")]
    NonFinitePose {
        /// The frame's label.
        frame: String,
    },
    /// `contact.toml` could not be read.
    #[error("cannot read {}: {source}", path.display())]
    ConfigRead {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// `contact.toml` is not valid TOML or has an unknown key or a wrong type.
    #[error("{}: {message}", path.display())]
    ConfigParse {
        /// The file.
        path: PathBuf,
        /// The parser's message (line, column and key).
        message: String,
    },
    /// A `contact.toml` value is out of range.
    #[error("{path}: {field} {message}")]
    InvalidConfig {
        /// The file (or `"configuration"` for one built in code).
        path: String,
        /// The kebab-case key.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
}

/// The contact of one compartment in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompartmentContact {
    /// The contact point on the tibial surface, tibia frame (m).
    pub tibia_m: [f64; 3],
    /// The same physical point in the femur frame (m).
    pub femur_m: [f64; 3],
    /// Smallest signed tibia-to-femur distance of the compartment (m); negative in penetration.
    pub min_distance_m: f64,
    /// Whether `min_distance_m < 0`.
    pub penetration: bool,
    /// Tibial area of the proximity region, `Σ Aᵢ` (m²).
    pub area_m2: f64,
    /// Number of tibial vertices in the proximity region.
    pub vertices: usize,
}

/// Both compartments' contact in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameContact {
    /// The pose's label (time, % cycle or posture name).
    pub label: String,
    /// Knee flexion (degrees, positive in flexion).
    pub flexion_deg: f64,
    /// Medial compartment (`z < 0`).
    pub medial: CompartmentContact,
    /// Lateral compartment (`z > 0`).
    pub lateral: CompartmentContact,
}

impl FrameContact {
    /// The contact of one compartment.
    pub fn compartment(&self, c: Compartment) -> &CompartmentContact {
        match c {
            Compartment::Medial => &self.medial,
            Compartment::Lateral => &self.lateral,
        }
    }
}

/// A tibial articular vertex: position in the tibia frame and its area.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    p_m: Point3<f64>,
    area_m2: f64,
}

/// The posed-surface contact model of one knee: both meshes' BVHs and the tibial articular
/// vertices per compartment, built once; [`ContactModel::frame`] evaluates one pose.
#[derive(Debug)]
pub struct ContactModel {
    femur: Bvh,
    tibia: Bvh,
    config: ContactConfig,
    medial: Vec<Vertex>,
    lateral: Vec<Vertex>,
}

/// What one frame of a sequence leaves for the next ([`ContactModel::frame_warm`]): per
/// compartment and articular vertex, the femoral triangle closest to it. Empty at first (then
/// each vertex starts from its neighbour's answer); any content gives the same answers.
#[derive(Debug, Clone, Default)]
pub struct WarmStart {
    medial: Vec<u32>,
    lateral: Vec<u32>,
}

/// No triangle known for a vertex yet.
const NO_HINT: u32 = u32::MAX;

/// A vertex in range in one frame: its tibial position, area and signed distance.
#[derive(Debug, Clone, Copy)]
struct Near {
    p_m: Point3<f64>,
    area_m2: f64,
    d_m: f64,
}

impl ContactModel {
    /// Checks both meshes, builds their BVHs and selects the tibial articular vertices.
    ///
    /// Errors: [`ContactError::InvalidConfig`], [`ContactError::Mesh`] (empty, non-manifold, ...),
    /// [`ContactError::Distance`], [`ContactError::NoArticularVertices`].
    pub fn new(
        femur: &TriMesh,
        tibia: &TriMesh,
        config: &ContactConfig,
    ) -> Result<Self, ContactError> {
        config
            .validate()
            .map_err(|(field, message)| ContactError::InvalidConfig {
                path: "configuration".to_owned(),
                field,
                message,
            })?;
        for (bone, mesh) in [(Bone::Femur, femur), (Bone::Tibia, tibia)] {
            mesh.validate()
                .map_err(|source| ContactError::Mesh { bone, source })?;
        }
        let femur_bvh = Bvh::new(femur).map_err(|source| ContactError::Distance {
            bone: Bone::Femur,
            source,
        })?;
        let tibia_bvh = Bvh::new(tibia).map_err(|source| ContactError::Distance {
            bone: Bone::Tibia,
            source,
        })?;
        let (medial, lateral) = articular_vertices(tibia, config);
        for (compartment, list) in [
            (Compartment::Medial, &medial),
            (Compartment::Lateral, &lateral),
        ] {
            if list.is_empty() {
                return Err(ContactError::NoArticularVertices {
                    compartment,
                    tilt_deg: config.articular_max_tilt_deg,
                    depth_m: config.articular_depth_m,
                    band_m: config.eminence_band_m,
                });
            }
        }
        Ok(Self {
            femur: femur_bvh,
            tibia: tibia_bvh,
            config: config.clone(),
            medial,
            lateral,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &ContactConfig {
        &self.config
    }

    /// Number of tibial articular vertices in a compartment.
    pub fn articular_vertices(&self, c: Compartment) -> usize {
        self.vertices(c).len()
    }

    fn vertices(&self, c: Compartment) -> &[Vertex] {
        match c {
            Compartment::Medial => &self.medial,
            Compartment::Lateral => &self.lateral,
        }
    }

    /// Both compartments' contact for one pose.
    ///
    /// Errors: [`ContactError::NonFinitePose`], [`ContactError::EmptyCompartment`].
    pub fn frame(&self, pose: &PoseFrame) -> Result<FrameContact, ContactError> {
        self.frame_warm(pose, &mut WarmStart::default())
    }

    /// As [`ContactModel::frame`], starting each vertex's search from the femoral triangle that
    /// was closest to it in the previous frame given the same `warm` (the answer is the same,
    /// only faster when consecutive poses are close): for a sequence of poses, one
    /// [`WarmStart`] carried from frame to frame.
    ///
    /// Errors: as [`ContactModel::frame`].
    pub fn frame_warm(
        &self,
        pose: &PoseFrame,
        warm: &mut WarmStart,
    ) -> Result<FrameContact, ContactError> {
        self.frame_with(pose, &self.femur, warm)
    }

    /// As [`ContactModel::frame_warm`] with another closest-point method on the same femur
    /// (the one the model was built with, in the same frame): the brute-force oracle
    /// ([`crate::contact_points::distance::BruteForce`]) the model's BVH is tested and
    /// benchmarked against.
    ///
    /// Errors: as [`ContactModel::frame`].
    pub fn frame_with<D: MeshDistance + Sync>(
        &self,
        pose: &PoseFrame,
        femur: &D,
        warm: &mut WarmStart,
    ) -> Result<FrameContact, ContactError> {
        let iso = &pose.femur_to_tibia;
        let finite = iso.translation.vector.iter().all(|v| v.is_finite())
            && iso.rotation.coords.iter().all(|v| v.is_finite())
            && pose.flexion_deg.is_finite();
        if !finite {
            return Err(ContactError::NonFinitePose {
                frame: pose.label.clone(),
            });
        }
        let tibia_to_femur = iso.inverse();
        let WarmStart { medial, lateral } = warm;
        // The compartments are independent: one on each core.
        let (medial, lateral) = rayon::join(
            || {
                self.compartment(
                    Compartment::Medial,
                    &pose.label,
                    &tibia_to_femur,
                    femur,
                    medial,
                )
            },
            || {
                self.compartment(
                    Compartment::Lateral,
                    &pose.label,
                    &tibia_to_femur,
                    femur,
                    lateral,
                )
            },
        );
        Ok(FrameContact {
            label: pose.label.clone(),
            flexion_deg: pose.flexion_deg,
            medial: medial?,
            lateral: lateral?,
        })
    }

    fn compartment<D: MeshDistance>(
        &self,
        c: Compartment,
        label: &str,
        tibia_to_femur: &Isometry3<f64>,
        femur: &D,
        hints: &mut Vec<u32>,
    ) -> Result<CompartmentContact, ContactError> {
        let cfg = &self.config;
        let vertices = self.vertices(c);
        hints.resize(vertices.len(), NO_HINT);
        // Each vertex starts from its own last answer, else from its predecessor's (the
        // vertices are in mesh order, neighbours mostly next to each other).
        let mut previous = None;
        let mut query = |v: &Vertex, hint: &mut u32, max_m: f64| {
            let q = tibia_to_femur * v.p_m;
            let guess = if *hint == NO_HINT {
                previous
            } else {
                Some(*hint)
            };
            let hit = femur.closest_within_hinted([q.x, q.y, q.z], max_m, guess)?;
            *hint = hit.triangle;
            previous = Some(hit.triangle);
            Some(Near {
                p_m: v.p_m,
                area_m2: v.area_m2,
                d_m: hit.signed_distance_m,
            })
        };
        let mut near = Vec::with_capacity(vertices.len());
        for (v, hint) in vertices.iter().zip(hints.iter_mut()) {
            near.extend(query(v, hint, cfg.max_distance_m));
        }
        let empty = || {
            // Only on this error path: how far the compartment actually is.
            let closest_m = vertices
                .iter()
                .filter_map(|v| {
                    let q = tibia_to_femur * v.p_m;
                    femur.closest([q.x, q.y, q.z]).map(|h| h.distance_m)
                })
                .reduce(f64::min);
            ContactError::EmptyCompartment {
                frame: label.to_owned(),
                compartment: c,
                max_distance_m: cfg.max_distance_m,
                closest_m,
            }
        };
        let mut d_min = near.iter().map(|n| n.d_m).fold(f64::INFINITY, f64::min);
        if d_min < -0.5 * cfg.max_distance_m {
            // Penetration reaches towards the search bound, so deeper vertices may have been
            // cut off by it (the depth varies continuously over the surface: a region deeper
            // than the bound is ringed by vertices between half the bound and the bound). Only
            // gaps are out of range: search without the bound (such gross frames only).
            near.clear();
            for (v, hint) in vertices.iter().zip(hints.iter_mut()) {
                near.extend(query(v, hint, f64::INFINITY).filter(|n| n.d_m <= cfg.max_distance_m));
            }
            d_min = near.iter().map(|n| n.d_m).fold(f64::INFINITY, f64::min);
        }
        if !d_min.is_finite() {
            return Err(empty());
        }
        let bound_m = match cfg.proximity {
            Proximity::Relative => d_min + cfg.relative_m,
            Proximity::Threshold => cfg.threshold_m,
        };
        let shift_m = (cfg.epsilon_m - d_min).max(0.0);
        let weight = |n: &Near| -> f64 {
            let phi = match cfg.weighting {
                Weighting::Inverse => 1.0 / (n.d_m + shift_m),
                Weighting::InverseSquare => (n.d_m + shift_m).powi(-2),
                Weighting::Linear => (bound_m - n.d_m).max(0.0),
            };
            n.area_m2 * phi
        };
        let region: Vec<&Near> = near.iter().filter(|n| n.d_m <= bound_m).collect();
        if region.is_empty() {
            // Only with a fixed threshold below every vertex in range.
            return Err(empty());
        }
        let mut sum_w = 0.0;
        let mut sum_wp = nalgebra::Vector3::zeros();
        let mut area_m2 = 0.0;
        for n in &region {
            let w = weight(n);
            sum_w += w;
            sum_wp += w * n.p_m.coords;
            area_m2 += n.area_m2;
        }
        if !(sum_w > 0.0 && sum_w.is_finite()) {
            // Every weight is zero: a linear ramp whose region sits exactly on its bound. The
            // region's area centroid is the only sensible centre then.
            sum_w = area_m2;
            sum_wp = region.iter().fold(nalgebra::Vector3::zeros(), |acc, n| {
                acc + n.area_m2 * n.p_m.coords
            });
        }
        let centroid = sum_wp / sum_w;
        let on_tibia = self
            .tibia
            .closest([centroid.x, centroid.y, centroid.z])
            .map_or(Point3::from(centroid), |hit| Point3::from(hit.point_m));
        let on_femur = tibia_to_femur * on_tibia;
        Ok(CompartmentContact {
            tibia_m: [on_tibia.x, on_tibia.y, on_tibia.z],
            femur_m: [on_femur.x, on_femur.y, on_femur.z],
            min_distance_m: d_min,
            penetration: d_min < 0.0,
            area_m2,
            vertices: region.len(),
        })
    }
}

/// Meshes and poses turned into genu's frames (X anterior, Y proximal, Z lateral), which the
/// compartment split and the articular test assume: both meshes are moved by the sequence's
/// [`PoseSequence::to_genu`] and the poses conjugated ([`PoseSequence::in_genu_frames`]).
/// For files already in genu's frames (OpenSim bodies, pose CSVs) this copies them unchanged.
pub fn in_genu_frames(
    femur: &TriMesh,
    tibia: &TriMesh,
    poses: &PoseSequence,
) -> (TriMesh, TriMesh, PoseSequence) {
    let g = &poses.to_genu;
    (
        transform_mesh(femur, g),
        transform_mesh(tibia, g),
        poses.in_genu_frames(),
    )
}

/// A left knee's meshes and poses (in genu's frames, Z to the subject's right, so medial is
/// `z > 0`) mirrored through the sagittal plane (`z → −z`) into a right knee's frames, where
/// the compartment split assumes medial at `z < 0`; trajectory files keep that right-knee
/// frame and the musculoskeletal model mirrors them back for a left leg. Triangles keep
/// their outward normals (the winding is reversed); a pose `T` becomes `M T M`,
/// `M = diag(1, 1, −1)`, which keeps flexion and changes the sign of adduction and rotation.
pub fn mirrored(
    femur: &TriMesh,
    tibia: &TriMesh,
    poses: &PoseSequence,
) -> (TriMesh, TriMesh, PoseSequence) {
    let mesh = |m: &TriMesh| {
        TriMesh::new(
            m.vertices_m.iter().map(|&[x, y, z]| [x, y, -z]).collect(),
            m.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect(),
        )
    };
    let flip = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -1.0));
    let pose = |t: &Isometry3<f64>| {
        let r = flip * t.rotation.to_rotation_matrix().matrix() * flip;
        Isometry3::from_parts(
            nalgebra::Translation3::from(flip * t.translation.vector),
            nalgebra::UnitQuaternion::from_rotation_matrix(
                &nalgebra::Rotation3::from_matrix_unchecked(r),
            ),
        )
    };
    let poses = PoseSequence {
        to_genu: pose(&poses.to_genu),
        frames: poses
            .frames
            .iter()
            .map(|f| PoseFrame {
                femur_to_tibia: pose(&f.femur_to_tibia),
                ..f.clone()
            })
            .collect(),
        ..poses.clone()
    };
    (mesh(femur), mesh(tibia), poses)
}

/// The tibial articular vertices (normal within the tilt of +Y, within the depth of the highest
/// such vertex, outside the eminence band), split into medial (`z < 0`) and lateral (`z > 0`).
fn articular_vertices(tibia: &TriMesh, config: &ContactConfig) -> (Vec<Vertex>, Vec<Vertex>) {
    let normals = tibia.vertex_normals();
    let areas = tibia.vertex_areas_m2();
    let min_cos = config.articular_max_tilt_deg.to_radians().cos();
    let facing_up: Vec<usize> = (0..tibia.vertices_m.len())
        .filter(|&i| areas[i] > 0.0 && normals[i][1] >= min_cos)
        .collect();
    let top_m = facing_up
        .iter()
        .map(|&i| tibia.vertices_m[i][1])
        .fold(f64::NEG_INFINITY, f64::max);
    let (mut medial, mut lateral) = (Vec::new(), Vec::new());
    for i in facing_up {
        let p = tibia.vertices_m[i];
        if p[1] < top_m - config.articular_depth_m || p[2].abs() < config.eminence_band_m {
            continue;
        }
        let v = Vertex {
            p_m: Point3::from(p),
            area_m2: areas[i],
        };
        if p[2] < 0.0 {
            medial.push(v);
        } else if p[2] > 0.0 {
            lateral.push(v);
        }
    }
    (medial, lateral)
}

#[cfg(test)]
pub(crate) mod tests;

/// Femur and tibia surfaces and their poses, in genu's frames and a right knee's: what
/// [`ContactModel::new`] and [`ContactModel::frame`] take ([`read_posed_knee`]).
#[derive(Debug, Clone)]
pub struct PosedKnee {
    /// The femur (or femoral component), in its own frame.
    pub femur: TriMesh,
    /// The tibia (or tibial insert), in its own frame.
    pub tibia: TriMesh,
    /// The femur-to-tibia pose of every frame.
    pub poses: PoseSequence,
    /// What the caller should tell the user (a length unit guessed, for one).
    pub notes: Vec<String>,
}

/// Why [`read_posed_knee`] read nothing.
#[derive(Debug, thiserror::Error)]
pub enum ReadKneeError {
    /// A surface cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Mesh {
        /// The STL.
        path: PathBuf,
        /// Why.
        #[source]
        source: crate::io::stl::StlError,
    },
    /// The poses cannot be read.
    #[error("cannot read poses from {}: {source}", path.display())]
    Poses {
        /// The pose file.
        path: PathBuf,
        /// Why.
        #[source]
        source: Box<crate::contact_points::pose::PoseError>,
    },
}

/// Reads the femur and tibia STLs (in `unit`; `None`: metres, or millimetres for a mesh wider
/// than 1 m, with a note) and the poses (any file [`crate::contact_points::pose::read_poses`]
/// reads, `joint_model` for OpenSim coordinates), turned into genu's frames
/// ([`in_genu_frames`]) and, for a left knee, into a right knee's ([`mirrored`]).
///
/// # Errors
/// A file cannot be read, named in the error.
pub fn read_posed_knee(
    femur: &Path,
    tibia: &Path,
    poses: &Path,
    joint_model: Option<&Path>,
    side: crate::Side,
    unit: Option<crate::io::mesh::LengthUnit>,
) -> Result<PosedKnee, ReadKneeError> {
    let mut notes = Vec::new();
    let mut read_mesh = |path: &Path| {
        let mesh = match unit {
            Some(unit) => crate::io::stl::read_mesh(path, unit),
            None => crate::io::stl::read_mesh_auto(path).map(|(mesh, note)| {
                notes.extend(note);
                mesh
            }),
        };
        mesh.map_err(|source| ReadKneeError::Mesh {
            path: path.to_path_buf(),
            source,
        })
    };
    let femur = read_mesh(femur)?;
    let tibia = read_mesh(tibia)?;
    let sequence =
        crate::contact_points::pose::read_poses(poses, joint_model).map_err(|source| {
            ReadKneeError::Poses {
                path: poses.to_path_buf(),
                source: Box::new(source),
            }
        })?;
    let (femur, tibia, sequence) = in_genu_frames(&femur, &tibia, &sequence);
    let (femur, tibia, poses) = match side {
        crate::Side::Right => (femur, tibia, sequence),
        crate::Side::Left => mirrored(&femur, &tibia, &sequence),
    };
    Ok(PosedKnee {
        femur,
        tibia,
        poses,
        notes,
    })
}
