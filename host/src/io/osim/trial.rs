//! An OpenSim-format trial as genu's [`Trial`]: markers from a `.trc`, ground reactions from a
//! `.sto`/`.mot` table, and which body each force acts on from an ExternalLoads file, checked
//! against the subject's model.
//!
//! # Frames
//! OpenSim's ground is Y up; genu's lab is the C3D's, Z up. Markers, forces and points are
//! turned by [`LAB_FROM_GROUND`] (`X_lab = X_ground`, `Y_lab = −Z_ground`, `Z_lab =
//! Y_ground`), the inverse of [`crate::msk::opensim_coordinates::GROUND_FROM_LAB`], so that a
//! `.mot` genu writes from the trial is in the model's ground again. The model's gravity must
//! point along its ground's −Y (every OpenSim gait model does); another direction is an error.
//!
//! # Force plates
//! Each enabled `<ExternalForce>` becomes one plate of the trial ([`OpensimTrial::plate_bodies`]
//! names the body it acts on, in the same order): a level plate of TYPE 2 whose six analog
//! channels are the force of the ground on the body and its moment about the plate's centre
//! (`M_c = (p − c) × F + T`, with `p` the point and `T` the torque columns), in N and N·m. The
//! centre `c` is the mean point of application over the samples loaded above
//! [`DEFAULT_COP_THRESHOLD_N`] (the plate surface: the points of a force plate lie in it), so
//! that the plate's centre of pressure and free moment are the table's. The table is resampled
//! linearly onto the analog clock of the trial: `k = round(table rate / marker rate)` samples per
//! marker frame (at least 1), sample `j` of frame `f` at `t_f + j / (k · rate)`; outside the
//! table's time span the force is zero (with a note).
//!
//! # Time
//! Frame `f` of the `.trc` is at its `Time` column; genu's trial numbers frames so that
//! `t = (first_frame + i − 1) / rate` ([`Trial`]), with `first_frame = round(t_0 · rate) + 1`.
//!
//! # Errors
//! Each error names the file (and the force and its line where there is one): a table that is
//! not a ground-reaction table of the ExternalLoads file (missing columns), a force applied to a
//! body the model lacks, loads expressed in a body frame, no enabled force.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use super::Model;
use super::external_loads::{ExternalLoads, ExternalLoadsError, read_external_loads};
use crate::io::sto::{StoError, read_sto};
use crate::io::trc::{TrcError, read_trc};
use crate::io::trial::{
    Analog, DEFAULT_COP_THRESHOLD_N, ForcePlate, Markers, Subject, Trial, Wrench,
};

/// The rotation of OpenSim's ground (Y up) into genu's lab (Z up), rows = lab axes.
pub const LAB_FROM_GROUND: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]];

/// Half the side of the square plates made from a table (m): larger than any foot's excursion
/// from the mean centre of pressure, so the plate's outline never matters.
const PLATE_HALF_SIDE_M: f64 = 1.0;

/// Why an OpenSim-format trial could not be read.
#[derive(Debug, thiserror::Error)]
pub enum OpensimTrialError {
    /// The markers could not be read.
    #[error(transparent)]
    Trc(#[from] TrcError),
    /// The ground-reaction table could not be read.
    #[error(transparent)]
    Sto(#[from] StoError),
    /// The ExternalLoads file could not be read.
    #[error(transparent)]
    Osim(#[from] super::OsimError),
    /// The table's rows cannot be mapped to the ExternalLoads' forces.
    #[error(transparent)]
    Loads(#[from] ExternalLoadsError),
    /// A force acts on a body the model does not have.
    #[error(transparent)]
    UnknownBody(Box<UnknownBody>),
    /// The ExternalLoads file has no enabled force.
    #[error("{}: no enabled <ExternalForce>: no ground reaction to apply", loads.display())]
    NoForce {
        /// The ExternalLoads file.
        loads: PathBuf,
    },
    /// The model's gravity is not along its ground's −Y.
    #[error(
        "{}: gravity {gravity:?} m/s² is not along the ground's −Y axis (OpenSim's Y-up ground \
         is assumed)",
        model.display()
    )]
    Gravity {
        /// The model.
        model: PathBuf,
        /// Its gravity.
        gravity: [f64; 3],
    },
    /// The marker file's rate or time column is unusable.
    #[error("{}: {why}", trc.display())]
    Time {
        /// The marker file.
        trc: PathBuf,
        /// Why.
        why: String,
    },
}

/// An external force applied to a body the model does not have.
#[derive(Debug, thiserror::Error)]
#[error(
    "{}: line {line}: external force '{force}' is applied to body '{body}', which {} does not \
     have (its bodies: {bodies})",
    loads.display(), model.display()
)]
pub struct UnknownBody {
    /// The ExternalLoads file.
    pub loads: PathBuf,
    /// Line of the force.
    pub line: usize,
    /// The force.
    pub force: String,
    /// The body named.
    pub body: String,
    /// The model.
    pub model: PathBuf,
    /// The model's bodies, comma-separated.
    pub bodies: String,
}

/// An OpenSim-format trial read into genu's [`Trial`].
#[derive(Debug, Clone)]
pub struct OpensimTrial {
    /// Markers (m) and one TYPE 2 plate per enabled external force, lab frame (Z up).
    pub trial: Trial,
    /// The body each plate's force acts on (`plate_bodies[i]` for `trial.plates[i]`).
    pub plate_bodies: Vec<String>,
    /// What reading did that a user should know, one sentence each.
    pub notes: Vec<String>,
}

fn lab_from_ground() -> Matrix3<f64> {
    let r = LAB_FROM_GROUND;
    Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    )
}

/// A vector of OpenSim's ground in genu's lab.
pub fn ground_to_lab(v: [f64; 3]) -> [f64; 3] {
    (lab_from_ground() * Vector3::from(v)).into()
}

/// Linear interpolation of `values` sampled at increasing `times` at `t`, held at the ends
/// for up to `hold_s`; `None` farther outside.
fn interpolate(times: &[f64], values: &[Wrench], t: f64, hold_s: f64) -> Option<Wrench> {
    let (first, last) = (*times.first()?, *times.last()?);
    let eps = 1e-9 + hold_s;
    if t < first - eps || t > last + eps {
        return None;
    }
    let j = times
        .partition_point(|&x| x <= t)
        .clamp(1, times.len().max(2) - 1);
    if times.len() == 1 {
        return Some(values[0]);
    }
    let (t0, t1) = (times[j - 1], times[j]);
    let a = if t1 > t0 {
        ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (w0, w1) = (&values[j - 1], &values[j]);
    Some(Wrench {
        force_n: w0.force_n * (1.0 - a) + w1.force_n * a,
        point_m: w0.point_m * (1.0 - a) + w1.point_m * a,
        moment_nm: w0.moment_nm * (1.0 - a) + w1.moment_nm * a,
    })
}

/// Reads the markers `trc`, the ground reactions `grf` and which body they act on, `loads`,
/// for the subject's `model` (module docs).
pub fn read_opensim_trial(
    trc: &Path,
    grf: &Path,
    loads: &Path,
    model: &Model,
) -> Result<OpensimTrial, OpensimTrialError> {
    let table = read_trc(trc)?;
    let external = read_external_loads(loads)?;
    let grf_table = read_sto(grf)?;
    from_parts(trc, &table, grf, &grf_table, &external, model)
}

/// The markers of `trc` alone (no plates), in the lab frame (module docs): for the
/// kinematics of a trial without ground reactions.
pub fn read_markers_only(trc: &Path) -> Result<OpensimTrial, OpensimTrialError> {
    let table = read_trc(trc)?;
    let (markers, first_frame) = lab_markers(trc, &table)?;
    Ok(OpensimTrial {
        trial: Trial {
            source: trc.to_path_buf(),
            analog: Analog {
                labels: Vec::new(),
                units: Vec::new(),
                rate_hz: markers.rate_hz,
                samples_per_frame: 1,
                samples: Vec::new(),
            },
            markers,
            plates: Vec::new(),
            events: Vec::new(),
            first_frame,
            warnings: Vec::new(),
            subject: Subject::default(),
        },
        plate_bodies: Vec::new(),
        notes: Vec::new(),
    })
}

/// The markers of `table` in the lab (m), and the number of its first frame.
fn lab_markers(
    trc: &Path,
    table: &crate::io::trc::MarkerTable,
) -> Result<(Markers, usize), OpensimTrialError> {
    let rate_hz = table.rate_hz;
    let time_error = |why: String| OpensimTrialError::Time {
        trc: trc.to_path_buf(),
        why,
    };
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(time_error(format!("DataRate {rate_hz} is not a rate")));
    }
    let t0 = *table
        .time_s
        .first()
        .ok_or_else(|| time_error("no frames".into()))?;
    if !(t0.is_finite() && t0 >= 0.0) {
        return Err(time_error(format!("first time {t0} s is not a time")));
    }
    let first_frame = (t0 * rate_hz).round() as usize + 1;
    let ground = table.markers()?;
    let r = lab_from_ground();
    let markers = Markers {
        positions_m: ground
            .positions_m
            .iter()
            .map(|p| (r * Vector3::from(*p)).into())
            .collect(),
        ..ground
    };
    Ok((markers, first_frame))
}

/// [`read_opensim_trial`] on files already read.
pub fn from_parts(
    trc: &Path,
    table: &crate::io::trc::MarkerTable,
    grf: &Path,
    grf_table: &crate::io::sto::Table,
    external: &ExternalLoads,
    model: &Model,
) -> Result<OpensimTrial, OpensimTrialError> {
    let g = Vector3::from(model.gravity_m_s2);
    if !(g.norm() > 0.0 && g.normalize().dot(&-Vector3::y()) > 1.0 - 1e-6) {
        return Err(OpensimTrialError::Gravity {
            model: model.source.clone(),
            gravity: model.gravity_m_s2,
        });
    }
    let mut notes = Vec::new();
    let (markers, first_frame) = lab_markers(trc, table)?;
    let rate_hz = markers.rate_hz;
    let r = lab_from_ground();
    let n_frames = markers.frame_count;

    let forces: Vec<_> = external.forces.iter().filter(|f| !f.disabled).collect();
    if forces.is_empty() {
        return Err(OpensimTrialError::NoForce {
            loads: external.source.clone(),
        });
    }
    for f in &forces {
        if model.body(&f.applied_to_body).is_err() {
            return Err(OpensimTrialError::UnknownBody(Box::new(UnknownBody {
                loads: external.source.clone(),
                line: f.line,
                force: f.name.clone(),
                body: f.applied_to_body.clone(),
                model: model.source.clone(),
                bodies: model
                    .bodies
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })));
        }
    }
    if let Some(named) = external.datafile_path()
        && named.file_name() != grf.file_name()
    {
        notes.push(format!(
            "{} names the data file {}; the ground reactions are read from {}",
            external.source.display(),
            named.display(),
            grf.display()
        ));
    }
    let grf_rate = super::external_loads::table_rate_hz(grf_table, grf)?;
    let per_frame = ((grf_rate / rate_hz).round() as usize).max(1);
    let analog_rate = per_frame as f64 * rate_hz;
    let times = grf_table.time();
    let sample_time = |s: usize| {
        let (f, j) = (s / per_frame, s % per_frame);
        (first_frame + f - 1) as f64 / rate_hz + j as f64 / analog_rate
    };
    let n_samples = n_frames * per_frame;
    if let (Some(&a), Some(&b)) = (times.first(), times.last())
        && n_samples > 0
        && (sample_time(0) < a - 1.0 / grf_rate || sample_time(n_samples - 1) > b + 1.0 / grf_rate)
    {
        notes.push(format!(
            "{} spans {a:.4}-{b:.4} s, the markers {:.4}-{:.4} s: no ground reaction outside \
             the table",
            grf.display(),
            sample_time(0),
            sample_time(n_samples - 1)
        ));
    }

    let mut plates = Vec::with_capacity(forces.len());
    let mut samples: Vec<Vec<f64>> = Vec::with_capacity(6 * forces.len());
    let mut labels = Vec::new();
    let mut units = Vec::new();
    let mut plate_bodies = Vec::new();
    let up = Vector3::z();
    for f in &forces {
        let raw: Vec<Wrench> = f
            .wrenches(grf_table, &external.source, grf)?
            .iter()
            .map(|w| Wrench {
                force_n: r * w.force_n,
                point_m: r * w.point_m,
                moment_nm: r * w.moment_nm,
            })
            .collect();
        let resampled: Vec<Option<Wrench>> = (0..n_samples)
            .map(|s| interpolate(times, &raw, sample_time(s), 1.0 / grf_rate))
            .collect();
        let loaded: Vec<&Wrench> = resampled
            .iter()
            .flatten()
            .filter(|w| {
                w.force_n.dot(&up) > DEFAULT_COP_THRESHOLD_N
                    && w.point_m.iter().all(|x| x.is_finite())
            })
            .collect();
        let centre = if loaded.is_empty() {
            Vector3::zeros()
        } else {
            loaded.iter().map(|w| w.point_m).sum::<Vector3<f64>>() / loaded.len() as f64
        };
        // Plate axes: x = lab X, y = −lab Y, z = −lab Z (down), corners by quadrant.
        let h = PLATE_HALF_SIDE_M;
        let corner = |x: f64, y: f64| [centre.x + x, centre.y + y, centre.z];
        plates.push(ForcePlate {
            plate_type: 2,
            corners_m: [corner(h, -h), corner(-h, -h), corner(-h, h), corner(h, h)],
            origin_m: [0.0; 3],
            channels: (samples.len()..samples.len() + 6).collect(),
            channel_to_si: vec![1.0; 6],
            cal_matrix: None,
        });
        let mut channels: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(n_samples)).collect();
        for w in &resampled {
            let (force, moment) = match w {
                Some(w) if w.force_n.iter().chain(&w.point_m).all(|x| x.is_finite()) => {
                    let m = (w.point_m - centre).cross(&w.force_n) + w.moment_nm;
                    (w.force_n, m)
                }
                Some(_) => (Vector3::repeat(f64::NAN), Vector3::repeat(f64::NAN)),
                None => (Vector3::zeros(), Vector3::zeros()),
            };
            let values = [force.x, -force.y, -force.z, moment.x, -moment.y, -moment.z];
            for (c, v) in channels.iter_mut().zip(values) {
                c.push(v);
            }
        }
        samples.extend(channels);
        for axis in ["Fx", "Fy", "Fz", "Mx", "My", "Mz"] {
            labels.push(format!("{}.{axis}", f.name));
            units.push(if axis.starts_with('F') { "N" } else { "Nm" }.to_string());
        }
        plate_bodies.push(f.applied_to_body.clone());
    }
    let trial = Trial {
        source: trc.to_path_buf(),
        markers,
        analog: Analog {
            labels,
            units,
            rate_hz: analog_rate,
            samples_per_frame: per_frame,
            samples,
        },
        plates,
        events: Vec::new(),
        first_frame,
        warnings: Vec::new(),
        subject: Subject::default(),
    };
    Ok(OpensimTrial {
        trial,
        plate_bodies,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close3(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn ground_to_lab_is_the_inverse_of_ground_from_lab() {
        // genu's GROUND_FROM_LAB (msk::opensim_coordinates), written out: io is below msk.
        let g = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]];
        for v in [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.3, -2.0, 5.0],
        ] {
            let lab = ground_to_lab(v);
            let back: Vec<f64> = (0..3)
                .map(|i| (0..3).map(|j| g[i][j] * lab[j]).sum())
                .collect();
            for k in 0..3 {
                assert!((back[k] - v[k]).abs() < 1e-15);
            }
        }
        // Y up in the ground is Z up in the lab.
        assert!(close3(ground_to_lab([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]));
    }

    #[test]
    fn interpolation_is_linear_and_none_outside() {
        let w = |x: f64| Wrench {
            force_n: Vector3::new(x, 2.0 * x, 0.0),
            point_m: Vector3::zeros(),
            moment_nm: Vector3::zeros(),
        };
        let times = [0.0, 0.1, 0.2];
        let values = [w(0.0), w(1.0), w(3.0)];
        let at = |t| interpolate(&times, &values, t, 0.0).map(|w| w.force_n.x);
        assert!((at(0.05).unwrap() - 0.5).abs() < 1e-12);
        assert!((at(0.15).unwrap() - 2.0).abs() < 1e-12);
        assert!((at(0.2).unwrap() - 3.0).abs() < 1e-12);
        assert!(at(0.21).is_none());
        assert!(at(-0.01).is_none());
        // Held at the ends for up to one sample.
        let held = interpolate(&times, &values, 0.25, 0.1).map(|w| w.force_n.x);
        assert!((held.unwrap() - 3.0).abs() < 1e-12);
    }

    /// A table's wrench comes back from its plate: force, centre of pressure and free moment.
    #[test]
    fn a_plate_made_from_a_wrench_gives_it_back() {
        use crate::io::sto::Table;
        let rows = 3;
        let time: Vec<f64> = (0..rows).map(|i| i as f64 / 100.0).collect();
        // Ground (Y up): 700 N up and 50 N forward at (0.4, 0, 0.2) m, free torque 3 N·m about Y.
        let col = |v: f64| vec![v; rows];
        let labels = [
            "time", "f_vx", "f_vy", "f_vz", "f_px", "f_py", "f_pz", "t_x", "t_y", "t_z",
        ];
        let columns = vec![
            time,
            col(50.0),
            col(700.0),
            col(0.0),
            col(0.4),
            col(0.0),
            col(0.2),
            col(0.0),
            col(3.0),
            col(0.0),
        ];
        let table = Table::new(
            "grf",
            labels.iter().map(|s| s.to_string()).collect(),
            columns,
        )
        .unwrap();
        let loads = super::super::external_loads::parse_external_loads(
            r#"<ExternalLoads><objects><ExternalForce name="FP1">
            <applied_to_body>calcn_r</applied_to_body>
            <force_identifier>f_v</force_identifier><point_identifier>f_p</point_identifier>
            <torque_identifier>t_</torque_identifier></ExternalForce></objects></ExternalLoads>"#,
            Path::new("loads.xml"),
        )
        .unwrap();
        let model = crate::io::osim::parse_str(
            r#"<OpenSimDocument Version="40600"><Model name="m"><Ground name="ground"/>
            <gravity>0 -9.81 0</gravity><length_units>meters</length_units>
            <BodySet name="bodyset"><objects><Body name="calcn_r"><mass>1</mass>
            <mass_center>0 0 0</mass_center><inertia>0.001 0.001 0.001 0 0 0</inertia></Body>
            </objects></BodySet><JointSet name="jointset"><objects>
            <WeldJoint name="w"><socket_parent_frame>/ground</socket_parent_frame>
            <socket_child_frame>/bodyset/calcn_r</socket_child_frame></WeldJoint>
            </objects></JointSet></Model></OpenSimDocument>"#,
            Path::new("m.osim"),
        )
        .unwrap();
        let markers = crate::io::trc::MarkerTable {
            source_name: String::new(),
            labels: vec!["M".into()],
            rate_hz: 100.0,
            camera_rate_hz: 100.0,
            units: "m".into(),
            orig_rate_hz: 100.0,
            orig_start_frame: 1,
            orig_num_frames: 3,
            frame_numbers: vec![1, 2, 3],
            time_s: vec![0.0, 0.01, 0.02],
            positions: vec![[0.0, 1.0, 0.0]; 3],
        };
        let t = from_parts(
            Path::new("t.trc"),
            &markers,
            Path::new("grf.sto"),
            &table,
            &loads,
            &model,
        )
        .unwrap();
        assert_eq!(t.plate_bodies, ["calcn_r"]);
        // The marker at ground Y = 1 m is at lab Z = 1 m.
        assert!(close3(t.trial.markers.get(0, 0).unwrap(), [0.0, 0.0, 1.0]));
        let plate = &t.trial.plates[0];
        assert!(close3(plate.up().unwrap(), [0.0, 0.0, 1.0]));
        for s in plate.frames(&t.trial.analog, DEFAULT_COP_THRESHOLD_N) {
            let lab = |v: [f64; 3]| ground_to_lab(v);
            for (a, b) in s.force_n.iter().zip(lab([50.0, 700.0, 0.0])) {
                assert!((a - b).abs() < 1e-9, "{:?}", s.force_n);
            }
            let cop = s.cop_m.unwrap();
            for (a, b) in cop.iter().zip(lab([0.4, 0.0, 0.2])) {
                assert!((a - b).abs() < 1e-9, "{cop:?}");
            }
            assert!((s.free_moment_nm - 3.0).abs() < 1e-9);
        }
    }
}
