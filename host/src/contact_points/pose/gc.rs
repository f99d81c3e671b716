//! The Grand Challenge fluoroscopy table (`gc6-dm/Fluoroscopic_Gait_Data.sto`).
//!
//! # The format
//! An OpenSim table with `time` (0–100 % of the gait cycle) and six data columns whose labels are
//! wrong: whatever they say, the columns are, in order, the Grand Challenge `xtrans ytrans ztrans`
//! (m) and `xrot yrot zrot` (rad) of the femoral component relative to the tibial insert:
//!
//! ```text
//! p_insert = R · p_femoral + t,   R = Rx(xrot) · Ry(yrot) · Rz(zrot)   (intrinsic X-Y-Z)
//! ```
//!
//! so `femur_to_tibia` is `(R, t)` itself, in the implant frames the STL meshes are stored in.
//!
//! # The implant frames are not genu's
//! Both implant frames have Y proximal but **X posterior and Z medial** (for DM's right knee):
//! - in `DM.osim` the `femur_implant` and `tibia_implant` frames sit in the `femur_r` / `tibia_r`
//!   bodies (X anterior, Y up, Z right) with body-fixed x-y-z orientations
//!   (−3.1241, 0.0000, −3.0596) and (−3.0894, 0.0036, −3.0719) rad: a half turn about Y, up to
//!   4.7° off;
//! - the femoral component's two separate posterior condyles lie at +x (the notch is the gap
//!   at |z| < 5 mm there), its one-piece anterior flange at −x;
//! - zrot runs from −0.093 to −0.928 rad over the cycle, which is flexion only if Z is medial.
//!
//! Hence [`implant_to_genu`] = Ry(180°) (x → −x, z → −z) is the sequence's
//! [`PoseSequence::to_genu`], and [`PoseFrame::flexion_deg`] is measured after it (≈ −zrot).

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::{KNOWN_COORDINATE_SETS, PoseError, PoseFormat, PoseFrame, PoseSequence};
use crate::io::osim::{Model, rotation_xyz};
use crate::io::sto::Table;

/// The true meaning of the six data columns, in order.
pub const COLUMNS: [&str; 6] = ["xtrans", "ytrans", "ztrans", "xrot", "yrot", "zrot"];

/// Largest |translation| (m) read as plausible: the two components are centimetres apart.
pub const MAX_TRANSLATION_M: f64 = 0.5;

/// The rotation from the Grand Challenge implant frames (X posterior, Y proximal, Z medial for a
/// right knee) into genu's (X anterior, Y proximal, Z lateral): a half turn about Y, exactly.
pub fn implant_to_genu() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::new_unchecked(Quaternion::new(0.0, 0.0, 1.0, 0.0)),
    )
}

/// Whether a table has the Grand Challenge shape: exactly six data columns whose labels are not
/// all coordinates of `model` (when given) nor all in one of [`KNOWN_COORDINATE_SETS`].
pub fn is_gc_shaped(table: &Table, model: Option<&Model>) -> bool {
    let data = table.labels.get(1..).unwrap_or(&[]);
    if data.len() != 6 {
        return false;
    }
    let in_model = model.is_some_and(|m| data.iter().all(|l| m.coordinate(l).is_ok()));
    let in_known = KNOWN_COORDINATE_SETS
        .iter()
        .any(|set| data.iter().all(|l| set.contains(&l.as_str())));
    !(in_model || in_known)
}

/// The postures of a Grand Challenge table (checked by [`is_gc_shaped`]). Label `"<time> %"`.
pub fn from_table(table: &Table, path: &Path) -> Result<PoseSequence, PoseError> {
    if table.n_columns() != 7 {
        return Err(PoseError::UnknownFormat {
            path: path.to_path_buf(),
            reason: format!(
                "a Grand Challenge table has 7 columns (time and {}), this one {}",
                COLUMNS.join(" "),
                table.n_columns()
            ),
        });
    }
    if table.n_rows() == 0 {
        return Err(PoseError::Empty {
            path: path.to_path_buf(),
        });
    }
    let to_genu = implant_to_genu();
    let mut frames = Vec::with_capacity(table.n_rows());
    for i in 0..table.n_rows() {
        let time = table.columns[0][i];
        let row = format!("row {} (time {time})", i + 1);
        let mut v = [0.0; 6];
        for (k, value) in v.iter_mut().enumerate() {
            *value = table.columns[k + 1][i];
            let column = format!("{} (labelled `{}`)", COLUMNS[k], table.labels[k + 1]);
            if !value.is_finite() {
                return Err(PoseError::NonFinite {
                    path: path.to_path_buf(),
                    row,
                    column,
                    value: *value,
                });
            }
            let (limit, unit) = if k < 3 {
                (MAX_TRANSLATION_M, "m")
            } else {
                (std::f64::consts::PI, "rad")
            };
            if value.abs() > limit {
                return Err(PoseError::Implausible {
                    path: path.to_path_buf(),
                    row,
                    column,
                    message: format!(
                        "{value} is beyond ±{limit} {unit}; is this really Grand Challenge \
                         fluoroscopy (an OpenSim coordinate table needs its joint model)?"
                    ),
                });
            }
        }
        if !time.is_finite() {
            return Err(PoseError::NonFinite {
                path: path.to_path_buf(),
                row,
                column: "time".into(),
                value: time,
            });
        }
        let r = crate::io::osim::rows_to_matrix(&rotation_xyz([v[3], v[4], v[5]]));
        let femur_to_tibia = crate::io::osim::isometry(r, Vector3::new(v[0], v[1], v[2]));
        frames.push(PoseFrame {
            label: format!("{time} %"),
            time,
            femur_to_tibia,
            flexion_deg: super::genu_flexion_deg(&femur_to_tibia, &to_genu),
        });
    }
    Ok(PoseSequence {
        source: path.to_path_buf(),
        format: PoseFormat::GcFluoroscopy,
        to_genu,
        frames,
    })
}
