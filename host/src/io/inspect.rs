//! The one-screen summary behind `genu inspect`: counts, rates, units, plates and time span of any
//! file genu reads.
//!
//! [`inspect`] picks the reader from the file name (`.c3d`, `.trc`, `.sto`/`.mot`, `.csv` for the
//! instrumented-implant load cells, `.stl`, `.osim`) and returns a [`Summary`]. The summary prints
//! as text (`Display`) or serialises to one JSON object whose keys carry their units. The keys are
//! stable: scripts rely on them.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::io::mesh::LengthUnit;
use crate::io::{c3d, implant, osim, stl, sto, trc};

/// The trial `genu inspect` summarises when given no file, relative to the data directory.
pub const DEFAULT_TRIAL: &str = "gc4-jw/jw_ngait_og3.c3d";

/// Why a file could not be summarised. Each reader's error already names the file.
#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    /// The file name does not say which reader to use.
    #[error(
        "{path}: unknown file type (expected .c3d, .trc, .sto, .mot, .csv (implant load cells), .stl or .osim)"
    )]
    UnknownKind {
        /// The file.
        path: PathBuf,
    },
    /// C3D reader.
    #[error(transparent)]
    C3d(#[from] c3d::C3dError),
    /// TRC reader.
    #[error(transparent)]
    Trc(#[from] trc::TrcError),
    /// STO/MOT reader.
    #[error(transparent)]
    Sto(#[from] sto::StoError),
    /// Implant CSV reader.
    #[error(transparent)]
    Implant(#[from] implant::ImplantError),
    /// STL reader.
    #[error(transparent)]
    Stl(#[from] stl::StlError),
    /// OSIM reader.
    #[error(transparent)]
    Osim(#[from] osim::OsimError),
}

/// Summary of one force plate of a C3D trial.
#[derive(Debug, Clone, Serialize)]
pub struct PlateSummary {
    /// 1-based plate number, as in the file.
    pub plate: usize,
    /// C3D FORCE_PLATFORM:TYPE.
    pub plate_type: u16,
    /// Plate outline in the lab frame: minimum corner (x, y, z), metres.
    pub min_corner_m: [f64; 3],
    /// Plate outline in the lab frame: maximum corner (x, y, z), metres.
    pub max_corner_m: [f64; 3],
    /// Largest force normal to the plate surface over the trial, newtons.
    pub max_vertical_force_n: f64,
}

/// What `genu inspect` reports. Fields that do not apply to a file type are absent from the JSON.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Summary {
    /// The file.
    pub file: PathBuf,
    /// `c3d`, `trc`, `sto`, `implant`, `stl` or `osim`.
    pub kind: &'static str,
    /// Number of markers (points).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point_count: Option<usize>,
    /// Marker frame rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point_rate_hz: Option<f64>,
    /// Units of the marker coordinates in the file (genu converts to metres).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point_units: Option<String>,
    /// Number of analog channels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub analog_count: Option<usize>,
    /// Analog sample rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub analog_rate_hz: Option<f64>,
    /// Number of force plates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plate_count: Option<usize>,
    /// The force plates.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub plates: Vec<PlateSummary>,
    /// Number of events.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub event_count: Option<usize>,
    /// Number of frames (rows of a table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame_count: Option<usize>,
    /// Number of columns of a table, `time` included.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub column_count: Option<usize>,
    /// Sample rate of a uniformly sampled table.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Time of the first frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_time_s: Option<f64>,
    /// Time of the last frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_time_s: Option<f64>,
    /// Time from the first to the last frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Largest force normal to a plate surface over all plates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_vertical_force_n: Option<f64>,
    /// Implant CSV: peak medial compartment force.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_medial_n: Option<f64>,
    /// Implant CSV: peak lateral compartment force.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_lateral_n: Option<f64>,
    /// Implant CSV: peak total force.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_total_n: Option<f64>,
    /// Implant CSV with `--mass-kg`: peak medial force in body weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_medial_bw: Option<f64>,
    /// Implant CSV with `--mass-kg`: peak lateral force in body weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_lateral_bw: Option<f64>,
    /// Implant CSV with `--mass-kg`: peak total force in body weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_total_bw: Option<f64>,
    /// The body mass used for body weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// Mesh: triangles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub triangle_count: Option<usize>,
    /// Mesh: vertices after welding.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vertex_count: Option<usize>,
    /// Mesh: bounding-box extent, metres (STL coordinates taken as metres).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extent_m: Option<[f64; 3]>,
    /// Mesh: surface area, square metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_m2: Option<f64>,
    /// Model: bodies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub body_count: Option<usize>,
    /// Model: joints.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_count: Option<usize>,
    /// Model: musculotendon units.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub muscle_count: Option<usize>,
    /// Model: sum of the body masses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_mass_kg: Option<f64>,
    /// Things the reader noticed and worked around.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// Reads `path` with the reader its name calls for and summarises it. `mass_kg` turns implant
/// forces into body weights (g = [`implant::GRAVITY_M_S2`]).
pub fn inspect(path: &Path, mass_kg: Option<f64>) -> Result<Summary, InspectError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let mut summary = match extension.as_str() {
        "c3d" => summarise_c3d(path)?,
        "trc" => summarise_trc(path)?,
        "sto" | "mot" => summarise_sto(path)?,
        "csv" => summarise_implant(path, mass_kg)?,
        "stl" => summarise_stl(path)?,
        "osim" => summarise_osim(path)?,
        _ => {
            return Err(InspectError::UnknownKind {
                path: path.to_path_buf(),
            });
        }
    };
    summary.file = path.to_path_buf();
    Ok(summary)
}

fn summarise_c3d(path: &Path) -> Result<Summary, InspectError> {
    let trial = c3d::read_c3d(path)?;
    let frames = trial.frame_count();
    let plates = trial
        .plates
        .iter()
        .enumerate()
        .map(|(index, plate)| {
            let (min_corner_m, max_corner_m) = corner_box(&plate.corners_m);
            let max_vertical_force_n = plate
                .samples(&trial.analog, f64::INFINITY)
                .iter()
                .map(|s| s.normal_force_n)
                .filter(|f| f.is_finite())
                .fold(f64::NEG_INFINITY, f64::max);
            PlateSummary {
                plate: index + 1,
                plate_type: plate.plate_type,
                min_corner_m,
                max_corner_m,
                max_vertical_force_n,
            }
        })
        .collect::<Vec<_>>();
    Ok(Summary {
        kind: "c3d",
        point_count: Some(trial.markers.marker_count()),
        point_rate_hz: Some(trial.rate_hz()),
        point_units: Some("m".into()),
        analog_count: Some(trial.analog.channel_count()),
        analog_rate_hz: Some(trial.analog.rate_hz),
        plate_count: Some(trial.plates.len()),
        plates,
        event_count: Some(trial.events.len()),
        frame_count: Some(frames),
        start_time_s: Some(trial.start_time_s()),
        end_time_s: Some(trial.end_time_s()),
        duration_s: Some(trial.duration_s()),
        max_vertical_force_n: trial.max_vertical_force_n().map(|(_, f)| f),
        warnings: trial.warnings.clone(),
        ..Summary::default()
    })
}

fn summarise_trc(path: &Path) -> Result<Summary, InspectError> {
    let table = trc::read_trc(path)?;
    let (start, end) = span(&table.time_s);
    Ok(Summary {
        kind: "trc",
        point_count: Some(table.n_markers()),
        point_rate_hz: Some(table.rate_hz),
        point_units: Some(table.units.clone()),
        frame_count: Some(table.n_frames()),
        start_time_s: start,
        end_time_s: end,
        duration_s: start.zip(end).map(|(s, e)| e - s),
        ..Summary::default()
    })
}

fn summarise_sto(path: &Path) -> Result<Summary, InspectError> {
    let table = sto::read_sto(path)?;
    let (start, end) = span(table.time());
    Ok(Summary {
        kind: "sto",
        frame_count: Some(table.n_rows()),
        column_count: Some(table.n_columns()),
        rate_hz: table.rate_hz(),
        start_time_s: start,
        end_time_s: end,
        duration_s: start.zip(end).map(|(s, e)| e - s),
        ..Summary::default()
    })
}

fn summarise_implant(path: &Path, mass_kg: Option<f64>) -> Result<Summary, InspectError> {
    let forces = implant::read_implant_csv(path)?;
    let (start, end) = span(&forces.time_s);
    let peaks = forces.peaks();
    let bw = |force_n: f64| mass_kg.map(|m| force_n / implant::body_weight_n(m));
    Ok(Summary {
        kind: "implant",
        frame_count: Some(forces.len()),
        rate_hz: forces.rate_hz(),
        start_time_s: start,
        end_time_s: end,
        duration_s: start.zip(end).map(|(s, e)| e - s),
        peak_medial_n: peaks.as_ref().map(|p| p.medial_n),
        peak_lateral_n: peaks.as_ref().map(|p| p.lateral_n),
        peak_total_n: peaks.as_ref().map(|p| p.total_n),
        peak_medial_bw: peaks.as_ref().and_then(|p| bw(p.medial_n)),
        peak_lateral_bw: peaks.as_ref().and_then(|p| bw(p.lateral_n)),
        peak_total_bw: peaks.as_ref().and_then(|p| bw(p.total_n)),
        mass_kg,
        ..Summary::default()
    })
}

fn summarise_stl(path: &Path) -> Result<Summary, InspectError> {
    let file = stl::read(path, LengthUnit::Metre)?;
    let mesh = &file.mesh;
    Ok(Summary {
        kind: "stl",
        triangle_count: Some(mesh.triangle_count()),
        vertex_count: Some(mesh.vertex_count()),
        extent_m: mesh.bounding_box().map(|b| b.extent_m()),
        area_m2: Some(mesh.area_m2()),
        ..Summary::default()
    })
}

fn summarise_osim(path: &Path) -> Result<Summary, InspectError> {
    let model = osim::read(path)?;
    Ok(Summary {
        kind: "osim",
        body_count: Some(model.bodies.len()),
        joint_count: Some(model.joints.len()),
        muscle_count: Some(model.muscles.len()),
        total_mass_kg: Some(model.total_mass_kg()),
        ..Summary::default()
    })
}

/// First and last value of a time column.
fn span(time_s: &[f64]) -> (Option<f64>, Option<f64>) {
    (time_s.first().copied(), time_s.last().copied())
}

/// Metres to millimetres for display, with values that round to zero shown as 0 rather than -0.
fn millimetres(value_m: f64) -> f64 {
    let mm = value_m * 1e3;
    if mm.abs() < 0.05 { 0.0 } else { mm }
}

fn corner_box(corners_m: &[[f64; 3]; 4]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for corner in corners_m {
        for axis in 0..3 {
            lo[axis] = lo[axis].min(corner[axis]);
            hi[axis] = hi[axis].max(corner[axis]);
        }
    }
    (lo, hi)
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} ({})", self.file.display(), self.kind)?;
        let line = |f: &mut fmt::Formatter<'_>, key: &str, value: String| {
            writeln!(f, "  {key:<26} {value}")
        };
        if let Some(n) = self.point_count {
            let units = self.point_units.as_deref().unwrap_or("?");
            let rate = self
                .point_rate_hz
                .map_or_else(String::new, |r| format!(" at {r} Hz"));
            line(f, "markers", format!("{n}{rate} ({units})"))?;
        }
        if let Some(n) = self.analog_count {
            let rate = self
                .analog_rate_hz
                .map_or_else(String::new, |r| format!(" at {r} Hz"));
            line(f, "analog channels", format!("{n}{rate}"))?;
        }
        if let Some(n) = self.frame_count {
            let columns = self
                .column_count
                .map_or_else(String::new, |c| format!(" × {c} columns"));
            let rate = self
                .rate_hz
                .map_or_else(String::new, |r| format!(" at {r:.6} Hz"));
            line(f, "frames", format!("{n}{columns}{rate}"))?;
        }
        if let (Some(s), Some(e), Some(d)) = (self.start_time_s, self.end_time_s, self.duration_s) {
            line(f, "time span", format!("{s:.4} – {e:.4} s ({d:.4} s)"))?;
        }
        if let Some(n) = self.event_count {
            line(f, "events", n.to_string())?;
        }
        if let Some(n) = self.plate_count {
            line(f, "force plates", n.to_string())?;
        }
        for plate in &self.plates {
            let [x0, y0, z0] = plate.min_corner_m.map(millimetres);
            let [x1, y1, _] = plate.max_corner_m.map(millimetres);
            line(
                f,
                &format!("  plate {} (type {})", plate.plate, plate.plate_type),
                format!(
                    "x {x0:.0}…{x1:.0} mm, y {y0:.0}…{y1:.0} mm, surface z {z0:.1} mm, max Fz {:.1} N",
                    plate.max_vertical_force_n
                ),
            )?;
        }
        if let Some(v) = self.max_vertical_force_n {
            line(f, "max vertical force", format!("{v:.1} N"))?;
        }
        let peaks = [
            ("peak medial", self.peak_medial_n, self.peak_medial_bw),
            ("peak lateral", self.peak_lateral_n, self.peak_lateral_bw),
            ("peak total", self.peak_total_n, self.peak_total_bw),
        ];
        for (name, newtons, bw) in peaks {
            if let Some(n) = newtons {
                let bw = bw.map_or_else(String::new, |b| format!(" = {b:.3} BW"));
                line(f, name, format!("{n:.1} N{bw}"))?;
            }
        }
        if let Some(m) = self.mass_kg {
            line(f, "body mass", format!("{m} kg"))?;
        }
        if let (Some(t), Some(v)) = (self.triangle_count, self.vertex_count) {
            line(f, "triangles / vertices", format!("{t} / {v} (welded)"))?;
        }
        if let Some([x, y, z]) = self.extent_m {
            line(
                f,
                "extent",
                format!("{:.1} × {:.1} × {:.1} mm", x * 1e3, y * 1e3, z * 1e3),
            )?;
        }
        if let Some(a) = self.area_m2 {
            line(f, "area", format!("{:.1} mm²", a * 1e6))?;
        }
        if let (Some(b), Some(j), Some(m)) = (self.body_count, self.joint_count, self.muscle_count)
        {
            line(f, "bodies / joints / muscles", format!("{b} / {j} / {m}"))?;
        }
        if let Some(m) = self.total_mass_kg {
            line(f, "total mass", format!("{m:.3} kg"))?;
        }
        for warning in &self.warnings {
            line(f, "warning", warning.clone())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_extension_names_the_file() {
        let err = inspect(Path::new("/tmp/knee.xyz"), None).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("/tmp/knee.xyz") && text.contains("unknown file type"),
            "{text}"
        );
    }

    #[test]
    fn jw_trial_summary() {
        let path = crate::data_or_skip!(DEFAULT_TRIAL);
        let s = inspect(&path, None).unwrap();
        assert_eq!(s.point_count, Some(56));
        assert_eq!(s.point_rate_hz, Some(120.0));
        assert_eq!(s.analog_rate_hz, Some(1200.0));
        assert_eq!(s.plate_count, Some(3));
        assert_eq!(s.frame_count, Some(291), "frames 218..=508");
        let max = s.max_vertical_force_n.unwrap();
        assert!((740.0..820.0).contains(&max), "max vertical force {max} N");
        let text = s.to_string();
        assert!(
            text.contains("force plates") && text.contains("plate 2 (type 2)"),
            "{text}"
        );
    }

    #[test]
    fn implant_summary_in_body_weights() {
        let path = crate::data_or_skip!("gc4-jw/jw_ngait_og3_knee_forces.csv");
        let s = inspect(&path, Some(66.7)).unwrap();
        let total = s.peak_total_n.unwrap();
        assert!((1500.0..1700.0).contains(&total), "peak total {total} N");
        let bw = s.peak_total_bw.unwrap();
        assert!((bw - total / (66.7 * implant::GRAVITY_M_S2)).abs() < 1e-12);
        assert!(s.peak_medial_n.unwrap() + s.peak_lateral_n.unwrap() >= total - 1e-9);
    }

    #[test]
    fn every_other_kind_summarises() {
        for (relative, kind) in [
            ("gc6-dm/DM_ngait_og1_new.trc", "trc"),
            ("gc6-dm/Fluoroscopic_Gait_Data.sto", "sto"),
            ("gc6-dm/Tibial_Insert_contact.stl", "stl"),
            ("gait2392/gait2392_thelen2003muscle.osim", "osim"),
        ] {
            let path = crate::data_or_skip!(relative);
            let s = inspect(&path, None).unwrap();
            assert_eq!(s.kind, kind);
            match kind {
                "trc" => assert_eq!(s.point_rate_hz, Some(120.0)),
                "sto" => assert_eq!(s.frame_count, Some(101)),
                "stl" => assert_eq!(s.triangle_count, Some(15_042)),
                _ => assert_eq!(s.muscle_count, Some(92)),
            }
        }
    }
}
