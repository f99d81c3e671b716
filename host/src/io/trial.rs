//! genu's own motion-capture trial: markers, analog channels, force plates and events, as plain
//! data in SI units, independent of any file format (the C3D reader in [`crate::io::c3d`] fills it).
//!
//! # Tour
//! - [`Trial`]: everything recorded in one trial, with its time span.
//! - [`Markers`]: marker positions in metres, frame-major, `NaN` where a marker was not seen.
//! - [`Analog`]: analog channels (force-plate signals, EMG, …) with the file's scale and offset
//!   already applied, in the units the file states.
//! - [`ForcePlate`] and [`PlateSample`] (in `plate`): plate geometry, and the ground reaction
//!   (force, moment, centre of pressure, free moment) computed from the analog channels.
//! - [`Wrench`] and [`filtered_ground_reaction`] (in `ground_reaction`): the reaction as a force
//!   at the centre of pressure plus the free moment, low-passed like the markers.
//! - [`Event`]: labelled instants (foot strike, …) if the file has any.
//!
//! # Conventions
//! - **Lab frame**: the frame the file's points are expressed in; genu does not rotate it. For the
//!   Grand Challenge JW trial it is Vicon's, Z up (the file stores millimetres; genu stores metres).
//! - **Time**: point frames are numbered as in the file, starting at [`Trial::first_frame`]; frame
//!   number `f` is at `t = (f − 1) / rate_hz`, so frame 1 is at t = 0 (the convention of the
//!   Grand Challenge load files and of OpenSim exports).
//! - Missing samples are `NaN` (never zeros), and accessors return `None` for them.

mod ground_reaction;
mod plate;

pub use ground_reaction::{GroundReactionError, Wrench, filtered_ground_reaction};
pub use plate::{DEFAULT_COP_THRESHOLD_N, ForcePlate, PlateSample};

use std::path::PathBuf;

/// One motion-capture trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The file the trial was read from (for messages).
    pub source: PathBuf,
    /// Marker trajectories.
    pub markers: Markers,
    /// Analog channels, synchronous with the markers.
    pub analog: Analog,
    /// Force plates, in the file's order (plate 1 is `plates[0]`).
    pub plates: Vec<ForcePlate>,
    /// Events, sorted by time.
    pub events: Vec<Event>,
    /// File number of the first point frame (1-based, as in the file).
    pub first_frame: usize,
    /// Things the reader noticed and worked around (e.g. an ORIGIN stored with the opposite sign),
    /// one sentence each.
    pub warnings: Vec<String>,
    /// Who was recorded, as far as the file says.
    pub subject: Subject,
}

/// The subject of a trial as the file describes it (C3D: the SUBJECTS and PROCESSING groups
/// that Vicon Nexus writes); every field is empty or `None` when the file does not say.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Subject {
    /// Subject names (C3D `SUBJECTS:NAMES`).
    pub names: Vec<String>,
    /// Marker-label prefixes of the subjects (`SUBJECTS:LABEL_PREFIXES`, e.g. `JW:`), used when
    /// `SUBJECTS:USES_PREFIXES` is set.
    pub label_prefixes: Vec<String>,
    /// Body mass (kg): C3D `PROCESSING:Bodymass` (Vicon's subject parameter), when positive
    /// and finite.
    pub body_mass_kg: Option<f64>,
    /// Height (m): C3D `PROCESSING:Height` (mm in the file), when positive and finite.
    pub height_m: Option<f64>,
}

impl Trial {
    /// Number of point frames.
    pub fn frame_count(&self) -> usize {
        self.markers.frame_count
    }

    /// Point (marker) frame rate.
    pub fn rate_hz(&self) -> f64 {
        self.markers.rate_hz
    }

    /// Time of the point frame at `index` (0-based within the trial): `(first_frame + index − 1) / rate`.
    pub fn frame_time_s(&self, index: usize) -> f64 {
        (self.first_frame as f64 + index as f64 - 1.0) / self.markers.rate_hz
    }

    /// Time of the first point frame.
    pub fn start_time_s(&self) -> f64 {
        self.frame_time_s(0)
    }

    /// Time of the last point frame (equal to the start for an empty trial).
    pub fn end_time_s(&self) -> f64 {
        self.frame_time_s(self.frame_count().saturating_sub(1))
    }

    /// Time from the first to the last point frame.
    pub fn duration_s(&self) -> f64 {
        self.end_time_s() - self.start_time_s()
    }

    /// The largest vertical (plate-normal) ground reaction over all plates and analog samples,
    /// as `(plate index, force)`; `None` without plates or analog samples.
    pub fn max_vertical_force_n(&self) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (index, plate) in self.plates.iter().enumerate() {
            for sample in plate.samples(&self.analog, f64::INFINITY) {
                let force_n = sample.normal_force_n;
                if force_n.is_finite() && best.is_none_or(|(_, b)| force_n > b) {
                    best = Some((index, force_n));
                }
            }
        }
        best
    }
}

/// Marker trajectories in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Markers {
    /// Marker labels, one per marker.
    pub labels: Vec<String>,
    /// Frame rate.
    pub rate_hz: f64,
    /// Number of frames.
    pub frame_count: usize,
    /// Positions in the lab frame, frame-major: marker `m` of frame `f` is
    /// `positions_m[f * labels.len() + m]`. All three coordinates are `NaN` when the marker is
    /// missing in that frame.
    pub positions_m: Vec<[f64; 3]>,
}

impl Markers {
    /// Number of markers.
    pub fn marker_count(&self) -> usize {
        self.labels.len()
    }

    /// Index of the marker called `label` (exact match).
    pub fn index_of(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// Position of `marker` in `frame` (0-based), `None` when missing or out of range.
    pub fn get(&self, frame: usize, marker: usize) -> Option<[f64; 3]> {
        if marker >= self.labels.len() {
            return None;
        }
        let p = *self.positions_m.get(frame * self.labels.len() + marker)?;
        p.iter().all(|c| c.is_finite()).then_some(p)
    }

    /// The labels of the markers seen in at least one frame, in order.
    pub fn seen_labels(&self) -> Vec<String> {
        (0..self.labels.len())
            .filter(|&m| (0..self.frame_count).any(|f| self.get(f, m).is_some()))
            .map(|m| self.labels[m].clone())
            .collect()
    }

    /// All frames of one marker (`None` where missing).
    pub fn trajectory(&self, marker: usize) -> Vec<Option<[f64; 3]>> {
        (0..self.frame_count).map(|f| self.get(f, marker)).collect()
    }
}

/// Analog channels, sampled at an integer multiple of the point rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Analog {
    /// Channel labels.
    pub labels: Vec<String>,
    /// Channel units as the file states them (`N`, `Nmm`, `V`, …).
    pub units: Vec<String>,
    /// Sampling rate of every channel.
    pub rate_hz: f64,
    /// Analog samples per point frame (`rate_hz / point rate`).
    pub samples_per_frame: usize,
    /// Channel-major samples: `samples[channel][sample]`, every channel `frame_count *
    /// samples_per_frame` long, with the file's ANALOG:OFFSET, SCALE and GEN_SCALE applied
    /// (`value = (raw − offset) · scale · gen_scale`).
    pub samples: Vec<Vec<f64>>,
}

impl Analog {
    /// Number of channels.
    pub fn channel_count(&self) -> usize {
        self.samples.len()
    }

    /// Number of samples per channel.
    pub fn sample_count(&self) -> usize {
        self.samples.first().map_or(0, Vec::len)
    }

    /// Index of the channel called `label` (exact match).
    pub fn index_of(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// The samples of one channel.
    pub fn channel(&self, index: usize) -> Option<&[f64]> {
        self.samples.get(index).map(Vec::as_slice)
    }
}

/// A labelled instant of the trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// What happened (e.g. `Foot Strike`).
    pub label: String,
    /// Where (e.g. `Left`, `Right`, `General`).
    pub context: String,
    /// When, on the trial's time axis (see the module conventions).
    pub time_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(first_frame: usize, frame_count: usize) -> Trial {
        let labels = vec!["A".to_string(), "B".to_string()];
        let mut positions_m = vec![[1.0, 2.0, 3.0]; frame_count * 2];
        if let Some(p) = positions_m.get_mut(1) {
            *p = [f64::NAN; 3];
        }
        Trial {
            source: PathBuf::from("synthetic"),
            markers: Markers {
                labels,
                rate_hz: 120.0,
                frame_count,
                positions_m,
            },
            analog: Analog {
                labels: vec![],
                units: vec![],
                rate_hz: 0.0,
                samples_per_frame: 0,
                samples: vec![],
            },
            plates: vec![],
            events: vec![],
            first_frame,
            warnings: vec![],
            subject: Subject::default(),
        }
    }

    #[test]
    fn time_span_uses_frame_minus_one_over_rate() {
        let t = trial(218, 291);
        assert!((t.start_time_s() - 217.0 / 120.0).abs() < 1e-12);
        assert!((t.end_time_s() - 507.0 / 120.0).abs() < 1e-12);
        assert!((t.duration_s() - 290.0 / 120.0).abs() < 1e-12);
        let empty = trial(1, 0);
        assert!(empty.duration_s().abs() < 1e-12);
    }

    #[test]
    fn missing_markers_are_none_and_lookups_are_bounded() {
        let t = trial(1, 3);
        assert_eq!(t.markers.get(0, 0), Some([1.0, 2.0, 3.0]));
        assert_eq!(t.markers.get(0, 1), None);
        assert_eq!(t.markers.get(0, 2), None);
        assert_eq!(t.markers.get(3, 0), None);
        assert_eq!(t.markers.index_of("B"), Some(1));
        assert_eq!(
            t.markers
                .trajectory(1)
                .iter()
                .filter(|p| p.is_none())
                .count(),
            1
        );
        assert_eq!(t.max_vertical_force_n(), None);
    }
}
