//! OpenSim coordinate tables evaluated through a CustomJoint of a model.
//!
//! # The table
//! Columns are coordinates of the model, by name (`knee_flex_r`) or by OpenSim 4 state path
//! (`/jointset/knee_r/knee_flex_r/value`). A column that is no coordinate of the model is an
//! error. Rotational coordinates are converted from degrees when the header says
//! `inDegrees=yes`; translational ones are metres. A table without `inDegrees` is refused when the
//! joint has a rotational coordinate.
//!
//! # The joint
//! The joint whose coordinates appear most often among the columns (ties are an error; name it
//! with [`read_opensim_poses`]). Every coordinate it uses must have a column.
//!
//! # The transform
//! The joint's `X_parent←child` at the row's coordinates maps child-body points into the parent
//! body ([`joint_parent_from_child`], OpenSim's CustomJoint). The parent of a knee joint is
//! normally the femur, so `femur_to_tibia = X_parent←child⁻¹`; when the child body is named like
//! a femur (`femur` in its name, any case) and the parent like a tibia, it is `X_parent←child`
//! itself.

use std::path::Path;

use nalgebra::Isometry3;

use super::{PoseError, PoseFormat, PoseFrame, PoseSequence};
use crate::io::osim::kinematics::joint_parent_from_child;
use crate::io::osim::{Joint, Model, MotionType};
use crate::io::sto::Table;

/// Whether `femur_to_tibia` is `X_parent←child` itself (femur child, tibia parent).
fn parent_is_tibia(joint: &Joint) -> bool {
    let has = |body: &str, what: &str| body.to_ascii_lowercase().contains(what);
    has(&joint.child.body, "femur") && has(&joint.parent.body, "tibia")
}

/// `femur_to_tibia` from `X_parent←child` (module docs).
pub fn femur_to_tibia(joint: &Joint, parent_from_child: &Isometry3<f64>) -> Isometry3<f64> {
    if parent_is_tibia(joint) {
        *parent_from_child
    } else {
        parent_from_child.inverse()
    }
}

/// A coordinate table resolved against a model: the joint and each of its coordinates' values
/// per row, in SI units.
#[derive(Debug, Clone)]
pub(crate) struct Resolved<'m> {
    pub joint: &'m Joint,
    /// (coordinate, values per row) for every coordinate of the table that the joint has.
    pub columns: Vec<(String, Vec<f64>)>,
    pub time: Vec<f64>,
}

impl Resolved<'_> {
    /// The coordinate values of row `i`.
    pub fn row(&self, i: usize) -> Vec<(String, f64)> {
        self.columns
            .iter()
            .map(|(name, values)| (name.clone(), values[i]))
            .collect()
    }
}

/// The coordinate a column label names: the label, or `c` of `/jointset/<j>/<c>/value`.
fn coordinate_name(label: &str) -> &str {
    match label.split('/').collect::<Vec<_>>().as_slice() {
        ["", "jointset", _, c, "value"] => c,
        _ => label,
    }
}

/// Resolves `table` against `model` (module docs). `joint_name` picks the joint explicitly.
pub(crate) fn resolve<'m>(
    table: &Table,
    path: &Path,
    model: &'m Model,
    model_path: &Path,
    joint_name: Option<&str>,
) -> Result<Resolved<'m>, PoseError> {
    let names: Vec<&str> = table.labels[1..]
        .iter()
        .map(|l| coordinate_name(l))
        .collect();
    for (k, (name, label)) in names.iter().zip(&table.labels[1..]).enumerate() {
        if model.coordinate(name).is_err() {
            return Err(PoseError::UnknownCoordinate {
                path: path.to_path_buf(),
                column: k + 2,
                label: label.clone(),
                model: model_path.to_path_buf(),
            });
        }
    }
    let joint_error = |message: String| PoseError::Joint {
        path: path.to_path_buf(),
        model: model_path.to_path_buf(),
        message,
    };
    let joint = match joint_name {
        Some(name) => model.joint(name)?,
        None => {
            let uses = |j: &Joint| {
                j.coordinates
                    .iter()
                    .filter(|c| names.contains(&c.name.as_str()))
                    .count()
            };
            let best = model.joints.iter().map(uses).max().unwrap_or(0);
            let tied: Vec<&Joint> = model.joints.iter().filter(|j| uses(j) == best).collect();
            match tied.as_slice() {
                _ if best == 0 => {
                    return Err(joint_error(
                        "no joint of the model has a coordinate among the columns".into(),
                    ));
                }
                [one] => *one,
                several => {
                    let list: Vec<&str> = several.iter().map(|j| j.name.as_str()).collect();
                    return Err(joint_error(format!(
                        "joints {} use equally many of the columns; name the joint",
                        list.join(", ")
                    )));
                }
            }
        }
    };
    if joint.spatial_transform.is_none() {
        return Err(joint_error(format!(
            "joint `{}` is not a CustomJoint",
            joint.name
        )));
    }
    let rotational = joint
        .coordinates
        .iter()
        .any(|c| c.motion == MotionType::Rotational);
    let in_degrees = match table.in_degrees() {
        Some(d) => d,
        None if rotational => {
            return Err(PoseError::AngleUnit {
                path: path.to_path_buf(),
            });
        }
        None => false,
    };
    let mut columns = Vec::new();
    for coordinate in &joint.coordinates {
        let Some(k) = names.iter().position(|n| *n == coordinate.name) else {
            continue;
        };
        let scale = if in_degrees && coordinate.motion == MotionType::Rotational {
            1f64.to_radians()
        } else {
            1.0
        };
        let label = &table.labels[k + 1];
        let mut values = Vec::with_capacity(table.n_rows());
        for (i, &v) in table.columns[k + 1].iter().enumerate() {
            if !v.is_finite() {
                return Err(PoseError::NonFinite {
                    path: path.to_path_buf(),
                    row: format!("row {} (time {})", i + 1, table.columns[0][i]),
                    column: label.clone(),
                    value: v,
                });
            }
            values.push(v * scale);
        }
        columns.push((coordinate.name.clone(), values));
    }
    // Every coordinate a transform axis uses must have a column.
    let st_axes = joint
        .spatial_transform
        .iter()
        .flat_map(|st| st.rotations.iter().chain(&st.translations));
    for axis in st_axes {
        if let Some(c) = &axis.coordinate
            && !columns.iter().any(|(n, _)| n == c)
        {
            return Err(PoseError::MissingCoordinate {
                path: path.to_path_buf(),
                model: model_path.to_path_buf(),
                joint: joint.name.clone(),
                coordinate: c.clone(),
            });
        }
    }
    Ok(Resolved {
        joint,
        columns,
        time: table.columns[0].clone(),
    })
}

/// `femur_to_tibia` at one set of coordinate values (SI).
pub(crate) fn pose_at(
    joint: &Joint,
    values: &[(String, f64)],
    path: &Path,
    model_path: &Path,
) -> Result<Isometry3<f64>, PoseError> {
    let value_of = |name: &str| values.iter().find(|(n, _)| n == name).map(|(_, v)| *v);
    let x = joint_parent_from_child(joint, &value_of).map_err(|e| PoseError::Joint {
        path: path.to_path_buf(),
        model: model_path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(femur_to_tibia(joint, &x))
}

/// The postures of an OpenSim coordinate table through `model` (read from `model_path`).
pub(crate) fn from_table(
    table: &Table,
    path: &Path,
    model: &Model,
    model_path: &Path,
    joint_name: Option<&str>,
) -> Result<PoseSequence, PoseError> {
    let resolved = resolve(table, path, model, model_path, joint_name)?;
    if table.n_rows() == 0 {
        return Err(PoseError::Empty {
            path: path.to_path_buf(),
        });
    }
    let mut frames = Vec::with_capacity(table.n_rows());
    for (i, &time) in resolved.time.iter().enumerate() {
        let femur_to_tibia = pose_at(resolved.joint, &resolved.row(i), path, model_path)?;
        frames.push(PoseFrame {
            label: format!("{time} s"),
            time,
            femur_to_tibia,
            flexion_deg: super::flexion_deg(&femur_to_tibia),
        });
    }
    Ok(PoseSequence {
        source: path.to_path_buf(),
        format: PoseFormat::OpenSimCoordinates {
            joint: resolved.joint.name.clone(),
        },
        to_genu: Isometry3::identity(),
        frames,
    })
}

/// Reads an OpenSim coordinate table through `joint` of the model at `model_path` (`None`: the
/// joint that uses most of the columns).
pub fn read_opensim_poses(
    path: &Path,
    model_path: &Path,
    joint: Option<&str>,
) -> Result<PoseSequence, PoseError> {
    let table = crate::io::sto::read_sto(path)?;
    let model = crate::io::osim::read(model_path)?;
    from_table(&table, path, &model, model_path, joint)
}
