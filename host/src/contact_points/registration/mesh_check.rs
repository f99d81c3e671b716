//! Bone and implant meshes read for registration: the unit a file is in, checked by its size.
//!
//! A knee bone or implant spans between [`MIN_EXTENT_M`] and [`MAX_EXTENT_M`] (its bounding
//! box's longest edge). A mesh in millimetres read as metres spans hundreds of "metres", one in
//! metres read as millimetres a few hundredths of a millimetre: both are refused with the unit to
//! use, naming the file.

use std::path::Path;

use super::RegistrationError;
use crate::io::mesh::{LengthUnit, TriMesh};

/// Smallest plausible extent (m): a 10 mm implant patch.
pub const MIN_EXTENT_M: f64 = 0.010;
/// Largest plausible extent (m): a whole femur is about half a metre.
pub const MAX_EXTENT_M: f64 = 1.0;

fn unit_name(unit: LengthUnit) -> &'static str {
    match unit {
        LengthUnit::Metre => "m",
        LengthUnit::Millimetre => "mm",
    }
}

/// Checks that `mesh` (converted to metres from `unit`) has a plausible size.
pub fn check_unit(path: &Path, mesh: &TriMesh, unit: LengthUnit) -> Result<(), RegistrationError> {
    let Some(bb) = mesh.bounding_box() else {
        return Err(RegistrationError::Mesh {
            path: path.to_path_buf(),
            message: "no vertices".into(),
        });
    };
    let extent_m = bb.extent_m().iter().fold(0.0_f64, |m, &e| m.max(e));
    if (MIN_EXTENT_M..=MAX_EXTENT_M).contains(&extent_m) {
        return Ok(());
    }
    let declared = unit_name(unit);
    let extent = extent_m / unit.metres_per_unit();
    let hint = match unit {
        LengthUnit::Metre if (MIN_EXTENT_M..=MAX_EXTENT_M).contains(&(extent_m * 1e-3)) => {
            "far too large for a bone in metres: the file looks like millimetres (unit = \"mm\")"
                .to_owned()
        }
        LengthUnit::Millimetre if (MIN_EXTENT_M..=MAX_EXTENT_M).contains(&(extent_m * 1e3)) => {
            "far too small for a bone in millimetres: the file looks like metres (unit = \"m\")"
                .to_owned()
        }
        _ => format!(
            "a knee bone or implant spans {:.0}–{:.0} mm",
            MIN_EXTENT_M * 1e3,
            MAX_EXTENT_M * 1e3
        ),
    };
    Err(RegistrationError::MeshUnit {
        path: path.to_path_buf(),
        extent,
        declared,
        hint,
    })
}

/// Reads an STL mesh in `unit`, checks it as a surface ([`TriMesh::validate`]) and its size.
pub fn read_bone_mesh(path: &Path, unit: LengthUnit) -> Result<TriMesh, RegistrationError> {
    let mesh = crate::io::stl::read_mesh(path, unit).map_err(|e| RegistrationError::Mesh {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    mesh.validate().map_err(|e| RegistrationError::Mesh {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    check_unit(path, &mesh, unit)?;
    Ok(mesh)
}
