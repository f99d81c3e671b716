//! The stance phase of a leg and the force plate it stands on, found from the centre of pressure
//! (CoP) and the foot markers.
//!
//! For every plate, the loaded frames are those whose normal force exceeds the threshold
//! ([`crate::io::trial::DEFAULT_COP_THRESHOLD_N`], 20 N); the longest run of consecutive loaded
//! frames is that plate's contact. The plate belongs to the leg whose foot markers are nearest
//! the CoP over the run (mean horizontal distance from the CoP to the centroid of the visible
//! foot markers, lab X and Y, Z up as in the C3D files genu reads), provided it is within
//! [`MAX_COP_DISTANCE_M`]. The leg's stance is the contact of its nearest plate.

use crate::io::trial::Trial;

/// Largest mean horizontal distance (m) between the CoP and the foot-marker centroid for a plate
/// contact to count as that foot's: half a foot length.
pub const MAX_COP_DISTANCE_M: f64 = 0.15;

/// One leg's stance on one plate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stance {
    /// Plate index (0-based: plate 1 of the file is 0).
    pub plate: usize,
    /// First loaded frame (0-based).
    pub start_frame: usize,
    /// Last loaded frame (0-based, inclusive).
    pub end_frame: usize,
    /// Time of the first loaded frame (s).
    pub start_s: f64,
    /// Time of the last loaded frame (s).
    pub end_s: f64,
    /// Mean horizontal CoP to foot-marker distance over the contact (m).
    pub cop_distance_m: f64,
}

/// The longest run of `true` as `(first, last)`.
fn longest_run(loaded: &[bool]) -> Option<(usize, usize)> {
    let mut best: Option<(usize, usize)> = None;
    let mut start = None;
    for (i, &l) in loaded.iter().chain(std::iter::once(&false)).enumerate() {
        match (l, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if best.is_none_or(|(a, b)| i - s > b - a + 1) {
                    best = Some((s, i - 1));
                }
                start = None;
            }
            _ => {}
        }
    }
    best
}

/// The stance of the leg whose foot markers are `foot_markers` (labels; missing labels or
/// frames are skipped): its first plate contact in time, or `None` when no contact is near that
/// foot.
pub fn detect_stance(trial: &Trial, foot_markers: &[&str], threshold_n: f64) -> Option<Stance> {
    let markers: Vec<usize> = foot_markers
        .iter()
        .filter_map(|l| trial.markers.index_of(l))
        .collect();
    let mut best: Option<Stance> = None;
    for (plate_index, plate) in trial.plates.iter().enumerate() {
        let samples = plate.frames(&trial.analog, threshold_n);
        let loaded: Vec<bool> = samples
            .iter()
            .map(|s| s.normal_force_n > threshold_n && s.cop_m.is_some())
            .collect();
        let Some((start, end)) = longest_run(&loaded) else {
            continue;
        };
        let (mut sum, mut count) = (0.0, 0usize);
        for (f, sample) in samples.iter().enumerate().take(end + 1).skip(start) {
            let Some(cop) = sample.cop_m else { continue };
            let visible: Vec<[f64; 3]> = markers
                .iter()
                .filter_map(|&m| trial.markers.get(f, m))
                .collect();
            if visible.is_empty() {
                continue;
            }
            let n = visible.len() as f64;
            let cx = visible.iter().map(|p| p[0]).sum::<f64>() / n;
            let cy = visible.iter().map(|p| p[1]).sum::<f64>() / n;
            sum += ((cop[0] - cx).powi(2) + (cop[1] - cy).powi(2)).sqrt();
            count += 1;
        }
        if count == 0 {
            continue;
        }
        let distance = sum / count as f64;
        if distance <= MAX_COP_DISTANCE_M && best.is_none_or(|b| start < b.start_frame) {
            best = Some(Stance {
                plate: plate_index,
                start_frame: start,
                end_frame: end,
                start_s: trial.frame_time_s(start),
                end_s: trial.frame_time_s(end),
                cop_distance_m: distance,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::io::trial::DEFAULT_COP_THRESHOLD_N;

    #[test]
    fn longest_run_picks_the_longest() {
        assert_eq!(
            longest_run(&[false, true, true, false, true, true, true]),
            Some((4, 6))
        );
        assert_eq!(longest_run(&[true, false]), Some((0, 0)));
        assert_eq!(longest_run(&[false, false]), None);
    }

    /// JW og3: the right foot's first contact is found on plate 2 and the left's on plate 1
    /// (data README), each window being that plate's loading above 20 N.
    #[test]
    fn jw_right_foot_on_plate_2_left_on_plate_1() {
        let path = crate::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
        let trial = crate::io::c3d::read_c3d(&path).unwrap();
        let foot = |s: &str| {
            [
                "Heel",
                "Toe",
                "MidfootMedial",
                "MidfootLateral",
                "ToeMedial",
                "ToeLateral",
            ]
            .map(|n| format!("{s}{n}"))
        };
        let right = foot("R");
        let right: Vec<&str> = right.iter().map(String::as_str).collect();
        let stance = detect_stance(&trial, &right, DEFAULT_COP_THRESHOLD_N).unwrap();
        assert_eq!(stance.plate, 1, "{stance:?}");
        let samples = trial.plates[1].frames(&trial.analog, DEFAULT_COP_THRESHOLD_N);
        for (f, s) in samples.iter().enumerate() {
            let inside = (stance.start_frame..=stance.end_frame).contains(&f);
            if inside {
                assert!(s.normal_force_n > DEFAULT_COP_THRESHOLD_N, "frame {f}");
            }
        }
        assert!(
            samples[stance.start_frame.saturating_sub(1)].normal_force_n <= 20.0
                || stance.start_frame == 0
        );
        assert!(
            stance.end_frame + 1 >= samples.len()
                || samples[stance.end_frame + 1].normal_force_n <= 20.0
        );
        assert!(stance.end_s - stance.start_s > 0.4 && stance.end_s - stance.start_s < 1.0);
        let left = foot("L");
        let left: Vec<&str> = left.iter().map(String::as_str).collect();
        assert_eq!(
            detect_stance(&trial, &left, DEFAULT_COP_THRESHOLD_N)
                .unwrap()
                .plate,
            0
        );
    }
}
