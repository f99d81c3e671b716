//! Anatomical frames of the distal femur and proximal tibia from their surface meshes.
//!
//! # Tour
//! - [`fit_sphere`] ([`sphere`]): least-squares sphere (algebraic fit, then Gauss-Newton on the
//!   geometric distance).
//! - [`Frame`]: an origin and three unit axes in mesh coordinates; [`Frame::to_isometry`] maps
//!   frame coordinates into mesh coordinates.
//! - [`femur_frame`] ([`femur`]) and [`tibia_frame`] ([`tibia`]): genu's knee frames, built
//!   from a mesh and a rough `hint` frame; [`femur_construction`] / [`tibia_construction`]
//!   return the landmarks as well.
//! - [`frame_difference`]: how far apart two frames are (mm and degrees).
//!
//! # Conventions
//! genu's frames: X anterior, Y proximal, Z lateral for a right knee. A `hint` is a rough frame
//! of the same kind as a frame → mesh isometry (the OpenSim body frame, X anterior, Y up, Z to
//! the subject's right; for the Grand Challenge implants the implant frame turned by
//! [`crate::contact_points::pose::gc::implant_to_genu`]`⁻¹`). It is only used to pick vertices and to supply the
//! long axis (Y), which a distal femur or proximal tibia patch cannot give.
//!
//! [`Side::Left`](crate::Side::Left) is handled by mirroring: the mesh is mirrored z → −z in the hint frame, the
//! right-knee construction applied, and the result mirrored back. Z then points to the subject's
//! right for both sides (lateral of a right knee, medial of a left one), the frame stays
//! right-handed, and the host's z → −z mirroring of left-knee results gives right-knee
//! coordinates.
//!
//! Normals: the mesh's vertex normals (area-weighted). Their orientation is checked: a closed
//! mesh is flipped if it encloses a negative volume; an open one (an articular patch) if the
//! area-weighted sum of its normals points proximally in the hint frame for the femur (the
//! articular surface faces distally overall) or distally for the tibia.

pub mod femur;
mod local;
pub mod sphere;
pub mod tibia;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

pub use femur::{FemurLandmarks, femur_construction, femur_frame};
pub use sphere::{Sphere, fit_sphere};
pub use tibia::{TibiaLandmarks, tibia_construction, tibia_frame};

/// Why a sphere or a frame could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnatomyError {
    /// Not enough points (or vertices) for the fit.
    #[error("{what}: {found} points, at least {needed} needed")]
    TooFewPoints {
        /// Which points.
        what: String,
        /// How many there are.
        found: usize,
        /// How many are needed.
        needed: usize,
    },
    /// A point or vertex is NaN or infinite.
    #[error("{what} {index} is not finite")]
    NonFinite {
        /// "point" or "vertex".
        what: &'static str,
        /// Its index.
        index: usize,
    },
    /// The points do not determine a sphere (coincident, collinear or coplanar).
    #[error("degenerate sphere fit: {reason}")]
    Degenerate {
        /// Why.
        reason: String,
    },
    /// The landmarks found are not plausible for a knee (e.g. a 1 m condyle).
    #[error("implausible {what}")]
    Implausible {
        /// What, with the values.
        what: String,
    },
}

/// An anatomical frame: origin (m) and unit axes, all in mesh coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Origin (m).
    pub origin_m: [f64; 3],
    /// X axis (anterior).
    pub x: [f64; 3],
    /// Y axis (proximal).
    pub y: [f64; 3],
    /// Z axis (to the subject's right).
    pub z: [f64; 3],
}

impl Frame {
    /// The isometry mapping frame coordinates into mesh coordinates (columns x, y, z).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let r = Matrix3::from_columns(&[
            Vector3::from(self.x),
            Vector3::from(self.y),
            Vector3::from(self.z),
        ]);
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.origin_m)),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    }

    /// The frame of an isometry (frame → mesh coordinates).
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        let r = iso.rotation.to_rotation_matrix().into_inner();
        let column = |k: usize| [r[(0, k)], r[(1, k)], r[(2, k)]];
        Frame {
            origin_m: iso.translation.vector.into(),
            x: column(0),
            y: column(1),
            z: column(2),
        }
    }
}

/// How far apart two frames (frame → mesh isometries) are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameDifference {
    /// Distance between the origins (m).
    pub offset_m: f64,
    /// Angle of the rotation between them (deg).
    pub angle_deg: f64,
    /// Angle between their X axes, Y axes, Z axes (deg).
    pub axis_angles_deg: [f64; 3],
}

/// The difference between frames `a` and `b`.
pub fn frame_difference(a: &Isometry3<f64>, b: &Isometry3<f64>) -> FrameDifference {
    let ra = a.rotation.to_rotation_matrix().into_inner();
    let rb = b.rotation.to_rotation_matrix().into_inner();
    let axis_angle = |k: usize| {
        let c = ra.column(k).dot(&rb.column(k)).clamp(-1.0, 1.0);
        c.acos().to_degrees()
    };
    FrameDifference {
        offset_m: (a.translation.vector - b.translation.vector).norm(),
        angle_deg: a.rotation.angle_to(&b.rotation).to_degrees(),
        axis_angles_deg: [axis_angle(0), axis_angle(1), axis_angle(2)],
    }
}

#[cfg(test)]
mod tests;
