//! A five-posture squat set (0, 15, 30, 45, 70° flexion) derived from the Lenhart 2015 model.
//!
//! There is no squat imaging in the data, so the postures come from the model's walking cycle
//! (`lenhart2015/input_coordinate_values.sto`, simulated kinematics) through its `knee_r` joint
//! (`visualize_kinematics.osim`). [`squat_set`] does exactly this:
//! 1. Every row of the table is evaluated through the joint (see [`super::opensim`]) and its
//!    flexion taken with [`super::flexion_deg`] (for Lenhart it equals `knee_flex_r`).
//! 2. Flexion is many-valued over a gait cycle, so one branch is used: the **flexing branch**,
//!    the rows from the last flexion minimum before the cycle's peak flexion up to the peak
//!    (Lenhart: t = 1.70–2.04 s, −5.4° → 66.2°, terminal stance through initial swing). It is the
//!    only monotonic stretch that covers 0–45° (loading response reaches only 16°), and a squat
//!    descent is a flexing motion. Caveat: it is mostly swing, i.e. unloaded, so its secondary
//!    motions (adduction, rotation, translations) are not those of a loaded squat.
//! 3. A target inside the branch: every coordinate of the joint is interpolated linearly in
//!    flexion between the two bracketing rows (time too).
//! 4. A target beyond the peak (70° for Lenhart): the other coordinates are held at their values
//!    at the peak row (the nearest covered flexion) and the joint's own functions are evaluated
//!    with the flexion coordinate moved to the target.
//! 5. In both cases the flexion coordinate — the one driving the rotation axis closest to the
//!    parent frame's Z — is finally adjusted (secant iterations) until the pose's flexion equals
//!    the target within [`FLEXION_TOLERANCE_DEG`] (for Lenhart the interpolation already hits it).
//!
//! A target below the branch is an error. The committed fixture
//! `fixtures/squat-lenhart2015-poses.csv` is this set written by [`super::write_pose_csv`] with
//! [`SquatSet::comments`].

use std::path::{Path, PathBuf};

use super::opensim::{Resolved, pose_at, resolve};
use super::{PoseError, PoseFormat, PoseFrame, PoseSequence, flexion_deg};

/// The squat postures' flexion angles (deg), as imaged by Zeighami et al. 2017.
pub const SQUAT_FLEXION_DEG: [f64; 5] = [0.0, 15.0, 30.0, 45.0, 70.0];

/// How closely each posture's flexion matches its target (deg).
pub const FLEXION_TOLERANCE_DEG: f64 = 1e-10;

/// The coordinate table the fixture is made from, relative to the data directory.
pub const LENHART_COORDINATES: &str = "lenhart2015/input_coordinate_values.sto";
/// The model the fixture is made from, relative to the data directory.
pub const LENHART_MODEL: &str = "lenhart2015/visualize_kinematics.osim";
/// The committed fixture, relative to the workspace root.
pub const SQUAT_FIXTURE: &str = "fixtures/squat-lenhart2015-poses.csv";
/// The command that regenerates the fixture.
pub const REGENERATE_COMMAND: &str =
    "cargo test -p genu-host --lib pose::tests::regenerate_squat_fixture -- --ignored";

/// The squat postures and how they were made.
#[derive(Debug, Clone, PartialEq)]
pub struct SquatSet {
    /// One posture per target ([`SQUAT_FLEXION_DEG`] for [`squat_set`]), labelled `squat00` …
    /// `squat70`.
    pub poses: PoseSequence,
    /// The model file.
    pub model: PathBuf,
    /// First and last time of the flexing branch (table time unit).
    pub branch_time: (f64, f64),
    /// Flexion at those times (deg).
    pub branch_flexion_deg: (f64, f64),
    /// The flexion coordinate that was moved.
    pub flexion_coordinate: String,
    /// Labels of the postures beyond the branch (extrapolated with the joint's functions).
    pub extrapolated: Vec<String>,
}

impl SquatSet {
    /// The comment lines of the fixture: `source: …; made by: …`, then what was done.
    pub fn comments(&self) -> Vec<String> {
        let name = |p: &Path| {
            p.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        };
        let (t0, t1) = self.branch_time;
        let (f0, f1) = self.branch_flexion_deg;
        let joint = match &self.poses.format {
            PoseFormat::OpenSimCoordinates { joint } => joint.as_str(),
            _ => "?",
        };
        vec![
            format!(
                "source: lenhart2015 {} + {} (joint {joint}; Lenhart et al. 2015, clnsmith/opensim-jam, \
                 Apache-2.0), genu_host::contact_points::pose::squat_set; made by: {REGENERATE_COMMAND}",
                name(&self.poses.source),
                name(&self.model),
            ),
            format!(
                "flexing branch of the walking cycle t = {t0}..{t1} s ({f0:.4}..{f1:.4} deg), \
                 coordinates interpolated linearly in flexion; beyond it ({}): {} moved, the \
                 other coordinates held at t = {t1} s",
                if self.extrapolated.is_empty() {
                    "none".to_string()
                } else {
                    self.extrapolated.join(", ")
                },
                self.flexion_coordinate
            ),
            "femur_to_tibia maps femur_distal_r body points into the tibia_proximal_r body \
             frame; translations in metres; simulated (not measured) kinematics"
                .to_string(),
        ]
    }
}

/// The squat postures of [`squat_set`].
pub fn squat_poses(coordinates: &Path, model: &Path) -> Result<PoseSequence, PoseError> {
    Ok(squat_set(coordinates, model)?.poses)
}

/// Derives the squat set from a coordinate table and its model (module docs).
pub fn squat_set(coordinates: &Path, model_path: &Path) -> Result<SquatSet, PoseError> {
    squat_set_at(coordinates, model_path, &SQUAT_FLEXION_DEG)
}

/// The same construction at other flexion angles (deg), labelled `squat<angle>` (e.g. the
/// registration error study's 0–90° grid).
pub fn squat_set_at(
    coordinates: &Path,
    model_path: &Path,
    targets_deg: &[f64],
) -> Result<SquatSet, PoseError> {
    let table = crate::io::sto::read_sto(coordinates)?;
    let model = crate::io::osim::read(model_path)?;
    let resolved = resolve(&table, coordinates, &model, model_path, None)?;
    let squat_error = |message: String| PoseError::Squat {
        path: coordinates.to_path_buf(),
        message,
    };
    let n = resolved.time.len();
    let mut flexion = Vec::with_capacity(n);
    for i in 0..n {
        let pose = pose_at(resolved.joint, &resolved.row(i), coordinates, model_path)?;
        flexion.push(flexion_deg(&pose));
    }
    let peak = (0..n)
        .max_by(|&a, &b| flexion[a].total_cmp(&flexion[b]))
        .ok_or_else(|| squat_error("the table has no rows".into()))?;
    let mut start = peak;
    while start > 0 && flexion[start - 1] < flexion[start] {
        start -= 1;
    }
    if start == peak {
        return Err(squat_error(
            "the peak flexion is the first row: no flexing branch".into(),
        ));
    }
    let coordinate = flexion_coordinate(&resolved)
        .ok_or_else(|| squat_error("the joint has no rotation driven by a coordinate".into()))?;
    let mut frames = Vec::new();
    let mut extrapolated = Vec::new();
    for &target in targets_deg {
        let label = format!("squat{target:02.0}");
        let (mut values, time) = if target > flexion[peak] {
            extrapolated.push(label.clone());
            (resolved.row(peak), resolved.time[peak])
        } else if target >= flexion[start] {
            let j = (start..peak)
                .find(|&j| flexion[j + 1] >= target)
                .unwrap_or(peak - 1);
            let w = (target - flexion[j]) / (flexion[j + 1] - flexion[j]);
            let lerp = |a: f64, b: f64| a + w * (b - a);
            let (a, b) = (resolved.row(j), resolved.row(j + 1));
            let values = a
                .iter()
                .zip(&b)
                .map(|((name, va), (_, vb))| (name.clone(), lerp(*va, *vb)))
                .collect();
            (values, lerp(resolved.time[j], resolved.time[j + 1]))
        } else {
            return Err(squat_error(format!(
                "{target}° is below the flexing branch ({:.3}°..{:.3}°)",
                flexion[start], flexion[peak]
            )));
        };
        let femur_to_tibia = solve_flexion(
            &resolved,
            &mut values,
            &coordinate,
            target,
            coordinates,
            model_path,
        )?;
        frames.push(PoseFrame {
            label,
            time,
            femur_to_tibia,
            flexion_deg: flexion_deg(&femur_to_tibia),
        });
    }
    Ok(SquatSet {
        poses: PoseSequence {
            source: coordinates.to_path_buf(),
            format: PoseFormat::OpenSimCoordinates {
                joint: resolved.joint.name.clone(),
            },
            to_genu: nalgebra::Isometry3::identity(),
            frames,
        },
        model: model_path.to_path_buf(),
        branch_time: (resolved.time[start], resolved.time[peak]),
        branch_flexion_deg: (flexion[start], flexion[peak]),
        flexion_coordinate: coordinate,
        extrapolated,
    })
}

/// The coordinate of the rotation axis closest to the parent frame's Z.
fn flexion_coordinate(resolved: &Resolved<'_>) -> Option<String> {
    let st = resolved.joint.spatial_transform.as_ref()?;
    st.rotations
        .iter()
        .filter_map(|a| {
            let norm = a.axis.iter().map(|v| v * v).sum::<f64>().sqrt();
            let c = a.coordinate.as_ref()?;
            (norm > 0.0).then(|| (c.clone(), a.axis[2].abs() / norm))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(c, _)| c)
}

/// Moves `coordinate` in `values` until the pose's flexion is `target` (secant iterations) and
/// returns the pose.
fn solve_flexion(
    resolved: &Resolved<'_>,
    values: &mut [(String, f64)],
    coordinate: &str,
    target: f64,
    path: &Path,
    model_path: &Path,
) -> Result<nalgebra::Isometry3<f64>, PoseError> {
    let k = values
        .iter()
        .position(|(n, _)| n == coordinate)
        .ok_or_else(|| PoseError::Squat {
            path: path.to_path_buf(),
            message: format!("no value for the flexion coordinate `{coordinate}`"),
        })?;
    let eval = |q: f64, values: &mut [(String, f64)]| {
        values[k].1 = q;
        pose_at(resolved.joint, values, path, model_path).map(|p| (flexion_deg(&p) - target, p))
    };
    let mut q0 = values[k].1;
    let (mut e0, mut pose) = eval(q0, values)?;
    if e0.abs() <= FLEXION_TOLERANCE_DEG {
        return Ok(pose);
    }
    // A first step of the error as if flexion moved one-for-one with the coordinate (rad).
    let mut q1 = q0 - e0.to_radians();
    for _ in 0..60 {
        let (e1, p1) = eval(q1, values)?;
        pose = p1;
        if e1.abs() <= FLEXION_TOLERANCE_DEG {
            return Ok(pose);
        }
        let slope = (e1 - e0) / (q1 - q0);
        if !(slope.is_finite() && slope != 0.0) {
            break;
        }
        (q0, e0) = (q1, e1);
        q1 -= e1 / slope;
    }
    Err(PoseError::Squat {
        path: path.to_path_buf(),
        message: format!(
            "moving `{coordinate}` does not reach {target}° of flexion (last pose at {:.6}°)",
            flexion_deg(&pose)
        ),
    })
}
