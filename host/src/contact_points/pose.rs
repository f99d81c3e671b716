//! Knee poses: where the femur is relative to the tibia, posture by posture.
//!
//! # Tour
//! - [`PoseFrame`] / [`PoseSequence`]: one posture is the rigid transform `femur_to_tibia` that
//!   maps points given in the femur (or femoral component) frame into the tibia (insert) frame,
//!   `p_tibia = femur_to_tibia · p_femur`, with its label, time and flexion.
//! - [`read_poses`]: a file into a sequence; the format is detected from the content (below).
//!   - [`gc`]: the Grand Challenge fluoroscopy table (`Fluoroscopic_Gait_Data.sto`);
//!   - [`opensim`]: an OpenSim coordinate table evaluated through a CustomJoint of a model
//!     ([`crate::io::osim::kinematics::joint_parent_from_child`] is the SpatialTransform);
//!   - [`csv`]: genu's own pose CSV of 4×4 matrices, written by [`write_pose_csv`].
//! - [`flexion_deg`] and [`knee_angles_deg`]: the knee angle convention, in one place
//!   ([`femur_to_tibia_from_angles`] is its inverse).
//! - [`squat`]: the five-posture squat set derived from the Lenhart 2015 model.
//! - [`transform_mesh`]: a mesh moved by a rigid transform.
//!
//! # Angle convention (genu)
//! Frames are genu's: X anterior, Y proximal, Z lateral for a right knee (a left knee is mirrored
//! z → −z by the host). Let `Q = rotation(femur_to_tibia)ᵀ`: the orientation of the tibia relative
//! to the femur, expressed in the femur frame (its columns are the tibial axes in femoral
//! coordinates; Dumas's `R = R_thighᵀ·R_shank`). Decompose it as the mobile Z-X-Y sequence
//! (Grood & Suntay's joint coordinate system)
//!
//! ```text
//! Q = Rz(α) · Rx(β) · Ry(γ)      α = atan2(−Q01, Q11),  β = asin(Q21),  γ = atan2(−Q20, Q22)
//! ```
//!
//! (0-based row, column). Then **flexion = −α**, adduction = β, internal rotation = γ, all in
//! degrees. Flexion is positive in flexion: in flexion the tibia turns about the femoral Z axis
//! in the negative sense (its distal end swings posteriorly). So flexion = −Dumas's θ1 =
//! −OpenSim's `knee_angle_r` (gait2392) = +`knee_flex_r` of the Lenhart/OpenSim-JAM knee, whose
//! `rotation1` is `−1 · knee_flex_r` about z. For a right knee adduction (varus) and internal
//! rotation of the tibia are positive (`knee_add_r`, `knee_rot_r` of the same model). At
//! β = ±90° (gimbal lock) γ is reported as 0.
//!
//! # Frames that are not genu's
//! A file's frames need not follow the convention above: the Grand Challenge implant frames have
//! X posterior and Z medial (see [`gc`]). [`PoseSequence::to_genu`] is the rotation from the
//! file's frames into genu's; `femur_to_tibia` stays in the file's frames (it moves the meshes as
//! they are stored), while [`PoseFrame::flexion_deg`] is always the flexion in genu's convention,
//! `flexion_deg(to_genu · femur_to_tibia · to_genu⁻¹)`. [`PoseSequence::in_genu_frames`] turns a
//! sequence into genu's frames (then also move the meshes with [`transform_mesh`]`(mesh, to_genu)`).
//!
//! # Format detection ([`read_poses`])
//! 1. The first line that is neither blank nor a `#` comment starts with `label,`: a pose CSV.
//! 2. Otherwise the file must be an OpenSim table (an `endheader` line), else
//!    [`PoseError::UnknownFormat`]. Its data columns (all but `time`) are then:
//!    - **Grand Challenge fluoroscopy** when there are exactly 6 and their labels are not all
//!      coordinates of the joint model (when one is given) or of the built-in knee coordinate
//!      sets [`KNOWN_COORDINATE_SETS`] — the file's labels are known to be wrong, so only the shape
//!      is trusted;
//!    - **OpenSim coordinates** otherwise, which needs the joint model
//!      ([`PoseError::MissingJointModel`]).

pub mod csv;
pub mod gc;
pub mod opensim;
pub mod squat;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};

use crate::io::mesh::TriMesh;
use crate::io::osim::OsimError;
use crate::io::sto::StoError;

pub use csv::{pose_csv_text, read_pose_csv, write_pose_csv};
pub use opensim::read_opensim_poses;
pub use squat::{SQUAT_FLEXION_DEG, squat_poses};

/// Built-in OpenSim knee coordinate sets: a 6-column table whose labels are all in one of these
/// is an OpenSim coordinate table, not Grand Challenge fluoroscopy (OpenSim-JAM / Lenhart 2015 knee,
/// right and left; `DM.osim` uses the same names).
pub const KNOWN_COORDINATE_SETS: [[&str; 6]; 2] = [
    [
        "knee_flex_r",
        "knee_add_r",
        "knee_rot_r",
        "knee_tx_r",
        "knee_ty_r",
        "knee_tz_r",
    ],
    [
        "knee_flex_l",
        "knee_add_l",
        "knee_rot_l",
        "knee_tx_l",
        "knee_ty_l",
        "knee_tz_l",
    ],
];

/// Largest entry of `|RᵀR − I|` accepted for a rotation read from a file (and `det R > 0`).
/// Six printed decimals of a rotation matrix stay within it; a shear or scale does not.
pub const ORTHONORMAL_TOLERANCE: f64 = 1e-6;

/// Why poses could not be read or written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The OpenSim table is malformed (the error names the file and line).
    #[error(transparent)]
    Sto(#[from] StoError),
    /// The joint model could not be read (the error names the file and line).
    #[error(transparent)]
    Osim(#[from] OsimError),
    /// Neither a pose CSV nor an OpenSim table.
    #[error("{}: unknown pose format: {reason}", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// What was looked for.
        reason: String,
    },
    /// An OpenSim coordinate table was given without the model that defines its coordinates.
    #[error(
        "{}: an OpenSim coordinate table (columns {columns}) needs the joint model (.osim) that \
         defines these coordinates",
        path.display()
    )]
    MissingJointModel {
        /// The table.
        path: PathBuf,
        /// Its data column labels, comma-separated.
        columns: String,
    },
    /// A column of a coordinate table is not a coordinate of the model.
    #[error(
        "{}: column {column} `{label}` is not a coordinate of the joint model {}",
        path.display(), model.display()
    )]
    UnknownCoordinate {
        /// The table.
        path: PathBuf,
        /// 1-based column (time is column 1).
        column: usize,
        /// The label.
        label: String,
        /// The model.
        model: PathBuf,
    },
    /// A coordinate the joint needs has no column in the table.
    #[error(
        "{}: joint `{joint}` of {} needs coordinate `{coordinate}`, which the table lacks",
        path.display(), model.display()
    )]
    MissingCoordinate {
        /// The table.
        path: PathBuf,
        /// The model.
        model: PathBuf,
        /// The joint.
        joint: String,
        /// The coordinate.
        coordinate: String,
    },
    /// No joint, or more than one equally good joint, of the model uses the table's coordinates.
    #[error("{}: {message} (model {})", path.display(), model.display())]
    Joint {
        /// The table.
        path: PathBuf,
        /// The model.
        model: PathBuf,
        /// What was wrong with the joint.
        message: String,
    },
    /// The table does not say whether its angles are degrees.
    #[error(
        "{}: no `inDegrees=yes|no` header, so the angle unit of the coordinates is unknown",
        path.display()
    )]
    AngleUnit {
        /// The table.
        path: PathBuf,
    },
    /// A value of a pose is NaN or infinite.
    #[error("{}: {row}, column `{column}`: value {value} is not finite", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Where: `line 7` (CSV) or `row 3 (time 2)` (tables).
        row: String,
        /// The column label.
        column: String,
        /// The value.
        value: f64,
    },
    /// A rotation is not orthonormal (or is a reflection).
    #[error(
        "{}: {row}: the rotation is not orthonormal: max |RᵀR − I| = {deviation:.3e} (tolerance \
         {ORTHONORMAL_TOLERANCE:e}), det R = {determinant:.6}",
        path.display()
    )]
    NonOrthonormal {
        /// The file.
        path: PathBuf,
        /// Where: `line 7`.
        row: String,
        /// Max deviation from orthonormality.
        deviation: f64,
        /// The determinant.
        determinant: f64,
    },
    /// A value is outside what the format can mean (e.g. a Grand Challenge angle beyond ±π rad).
    #[error("{}: {row}, column `{column}`: {message}", path.display())]
    Implausible {
        /// The file.
        path: PathBuf,
        /// Where.
        row: String,
        /// The column label.
        column: String,
        /// Why.
        message: String,
    },
    /// A pose CSV line is malformed.
    #[error("{}: line {line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// The file holds no posture.
    #[error("{}: no poses in the file", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The squat set cannot be derived from the given data.
    #[error("{}: squat postures: {message}", path.display())]
    Squat {
        /// The coordinate table.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// One posture.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseFrame {
    /// Time (`"12.5 s"`), % of the cycle (`"37 %"`) or posture name (`"squat30"`).
    pub label: String,
    /// Time in the file's unit: seconds (OpenSim), % of the gait cycle (Grand Challenge); for a
    /// CSV without a `time` column the 0-based row number.
    pub time: f64,
    /// Maps points in the femur (femoral component) frame into the tibia (insert) frame.
    pub femur_to_tibia: Isometry3<f64>,
    /// Knee flexion (deg), positive in flexion, in genu's convention (see the module docs).
    pub flexion_deg: f64,
}

/// Which reader produced a sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PoseFormat {
    /// The Grand Challenge fluoroscopy table ([`gc`]).
    GcFluoroscopy,
    /// An OpenSim coordinate table evaluated through this joint of the model ([`opensim`]).
    OpenSimCoordinates {
        /// The joint's name (e.g. `knee_r`).
        joint: String,
    },
    /// genu's pose CSV ([`csv`]).
    Csv,
}

/// Postures read from one file.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSequence {
    /// The file.
    pub source: PathBuf,
    /// The reader that produced it.
    pub format: PoseFormat,
    /// Rotation from the file's femur and tibia frames into genu's convention (identity for
    /// OpenSim bodies and genu CSVs; [`gc::implant_to_genu`] for Grand Challenge implants).
    pub to_genu: Isometry3<f64>,
    /// The postures in file order.
    pub frames: Vec<PoseFrame>,
}

impl PoseSequence {
    /// The same postures with the femur and tibia frames turned into genu's convention:
    /// `to_genu · femur_to_tibia · to_genu⁻¹`; `to_genu` becomes the identity. Meshes stored in the
    /// file's frames must be moved with [`transform_mesh`]`(mesh, &self.to_genu)` to match.
    pub fn in_genu_frames(&self) -> PoseSequence {
        let g = self.to_genu;
        PoseSequence {
            source: self.source.clone(),
            format: self.format.clone(),
            to_genu: Isometry3::identity(),
            frames: self
                .frames
                .iter()
                .map(|f| PoseFrame {
                    femur_to_tibia: g * f.femur_to_tibia * g.inverse(),
                    ..f.clone()
                })
                .collect(),
        }
    }
}

/// Knee angles (deg) of a femur→tibia transform, genu's Z-X-Y convention (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KneeAngles {
    /// Flexion about the femoral Z axis, positive in flexion.
    pub flexion_deg: f64,
    /// Adduction (varus of a right knee) about the floating X axis.
    pub adduction_deg: f64,
    /// Internal rotation of the tibia about its Y axis (right knee).
    pub rotation_deg: f64,
}

/// Reads postures from `path`, detecting the format (module docs). `joint_model` is the `.osim`
/// file an OpenSim coordinate table needs; the other formats ignore it.
pub fn read_poses(path: &Path, joint_model: Option<&Path>) -> Result<PoseSequence, PoseError> {
    let bytes = std::fs::read(path).map_err(|source| PoseError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if csv::looks_like_pose_csv(&bytes) {
        return csv::parse_pose_csv(&bytes, path);
    }
    let table = match crate::io::sto::parse_sto(&bytes, path) {
        Ok(table) => table,
        Err(StoError::MissingEndheader { .. }) => {
            return Err(PoseError::UnknownFormat {
                path: path.to_path_buf(),
                reason: "neither a pose CSV (first line `label,…`) nor an OpenSim table (no \
                         `endheader` line)"
                    .into(),
            });
        }
        Err(StoError::NotText { line, .. }) => {
            return Err(PoseError::UnknownFormat {
                path: path.to_path_buf(),
                reason: format!("not a text file (line {line} is not UTF-8)"),
            });
        }
        Err(e) => return Err(e.into()),
    };
    let model = joint_model.map(crate::io::osim::read).transpose()?;
    if gc::is_gc_shaped(&table, model.as_ref()) {
        return gc::from_table(&table, path);
    }
    match (model, joint_model) {
        (Some(model), Some(model_path)) => {
            opensim::from_table(&table, path, &model, model_path, None)
        }
        _ => Err(PoseError::MissingJointModel {
            path: path.to_path_buf(),
            columns: table.labels[1..].join(", "),
        }),
    }
}

/// Knee flexion (deg, positive in flexion) of a femur→tibia transform in genu's frames.
pub fn flexion_deg(femur_to_tibia: &Isometry3<f64>) -> f64 {
    knee_angles_deg(femur_to_tibia).flexion_deg
}

/// The Z-X-Y knee angles (deg) of a femur→tibia transform in genu's frames (module docs).
pub fn knee_angles_deg(femur_to_tibia: &Isometry3<f64>) -> KneeAngles {
    // Q: the tibia's orientation in the femur frame.
    let q = femur_to_tibia
        .rotation
        .to_rotation_matrix()
        .into_inner()
        .transpose();
    let beta = q[(2, 1)].clamp(-1.0, 1.0).asin();
    let (alpha, gamma) = if q[(2, 1)].abs() < 1.0 - 1e-12 {
        ((-q[(0, 1)]).atan2(q[(1, 1)]), (-q[(2, 0)]).atan2(q[(2, 2)]))
    } else {
        // Gimbal lock: only α ± γ is defined; put it all in α.
        (q[(1, 0)].atan2(q[(0, 0)]), 0.0)
    };
    KneeAngles {
        flexion_deg: -alpha.to_degrees(),
        adduction_deg: beta.to_degrees(),
        rotation_deg: gamma.to_degrees(),
    }
}

/// The rotation part of a femur→tibia transform with these knee angles: the inverse of
/// [`knee_angles_deg`], `(Rz(−flexion)·Rx(adduction)·Ry(rotation))ᵀ`.
pub fn femur_to_tibia_from_angles(angles: &KneeAngles) -> UnitQuaternion<f64> {
    let q = Rotation3::from_axis_angle(&Vector3::z_axis(), -angles.flexion_deg.to_radians())
        * Rotation3::from_axis_angle(&Vector3::x_axis(), angles.adduction_deg.to_radians())
        * Rotation3::from_axis_angle(&Vector3::y_axis(), angles.rotation_deg.to_radians());
    UnitQuaternion::from_rotation_matrix(&q.inverse())
}

/// The flexion of a pose given in frames that `to_genu` turns into genu's.
pub(crate) fn genu_flexion_deg(femur_to_tibia: &Isometry3<f64>, to_genu: &Isometry3<f64>) -> f64 {
    flexion_deg(&(to_genu * femur_to_tibia * to_genu.inverse()))
}

/// A copy of `mesh` with every vertex moved by `transform` (triangles unchanged; a rotation keeps
/// their orientation).
pub fn transform_mesh(mesh: &TriMesh, transform: &Isometry3<f64>) -> TriMesh {
    let vertices_m = mesh
        .vertices_m
        .iter()
        .map(|&[x, y, z]| {
            let p = transform * Point3::new(x, y, z);
            [p.x, p.y, p.z]
        })
        .collect();
    TriMesh::new(vertices_m, mesh.triangles.clone())
}

/// `max |RᵀR − I|` and `det R`.
pub(crate) fn orthonormality(r: &Matrix3<f64>) -> (f64, f64) {
    let deviation = (r.transpose() * r - Matrix3::identity()).abs().max();
    (deviation, r.determinant())
}

#[cfg(test)]
mod tests;
