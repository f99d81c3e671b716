//! Gait curves over stance: the stance window from the plate force, curves resampled on
//! 0–100 % of stance, the two peaks (pk1 in the first half, pk2 in the second) and impulses, in
//! newtons and body weights.
//!
//! # Conventions
//! - Stance is the longest run of consecutive samples whose plate normal force is **above** the
//!   threshold (20 N by default, [`STANCE_THRESHOLD_N`]); it runs from the first to the last
//!   sample of that run.
//! - A stance curve is sampled at `0, 1, …, 100 %` (101 points) by linear interpolation in time
//!   between the stance start and end times.
//! - pk1 is the maximum over `[0, 50] %`, pk2 over `[50, 100] %` (the 50 % sample belongs to both).
//! - Impulse: trapezoidal integral of the force over the stance time (N·s; in BW·s divided by
//!   the body weight `m g`, [`crate::io::implant::body_weight_n`]).

use crate::io::implant::body_weight_n;

/// Plate force threshold of stance (N), as in the issue.
pub const STANCE_THRESHOLD_N: f64 = 20.0;

/// Samples of a stance curve (0, 1, …, 100 %).
pub const STANCE_POINTS: usize = 101;

/// Errors of the gait analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaitError {
    /// Two series that must be sampled together differ in length.
    #[error("{what}: {found} samples, expected {expected}")]
    LengthMismatch {
        /// Which series.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The expected length.
        expected: usize,
    },
    /// No sample above the threshold: the leg never touches the plate.
    #[error("no plate contact: the normal force never exceeds {threshold_n} N")]
    NoContact {
        /// The threshold.
        threshold_n: f64,
    },
    /// The stance window is not inside the curve's time span, or is empty.
    #[error("stance {start_s}–{end_s} s is not within the curve's {first_s}–{last_s} s")]
    OutOfRange {
        /// Stance start.
        start_s: f64,
        /// Stance end.
        end_s: f64,
        /// First time of the curve.
        first_s: f64,
        /// Last time of the curve.
        last_s: f64,
    },
    /// A value or time is not finite, or times do not increase.
    #[error("sample {index}: {reason}")]
    BadSample {
        /// 0-based sample.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
}

/// The stance window: first and last sample index (inclusive) of the longest run above
/// `threshold_n`.
pub fn stance_window(
    normal_force_n: &[f64],
    threshold_n: f64,
) -> Result<(usize, usize), GaitError> {
    let mut best: Option<(usize, usize)> = None;
    let mut start = None;
    for (i, &f) in normal_force_n
        .iter()
        .chain(std::iter::once(&f64::NAN))
        .enumerate()
    {
        if f > threshold_n {
            start.get_or_insert(i);
        } else if let Some(s) = start.take() {
            let run = (s, i - 1);
            if best.is_none_or(|(a, b)| run.1 - run.0 > b - a) {
                best = Some(run);
            }
        }
    }
    best.ok_or(GaitError::NoContact { threshold_n })
}

/// A curve over stance: values at 0, 1, …, 100 %.
#[derive(Debug, Clone, PartialEq)]
pub struct StanceCurve {
    /// Values (N, or whatever `values` were in).
    pub values: Vec<f64>,
    /// Stance duration (s), for impulses.
    pub duration_s: f64,
}

/// The two peaks of a stance curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peaks {
    /// Maximum over the first half (same unit as the curve).
    pub pk1: f64,
    /// Where it is (% stance).
    pub pk1_pct: f64,
    /// Maximum over the second half.
    pub pk2: f64,
    /// Where it is (% stance).
    pub pk2_pct: f64,
}

impl StanceCurve {
    /// Resamples `values(time_s)` on 0–100 % of the stance `[start_s, end_s]` (linear
    /// interpolation; times strictly increasing).
    pub fn new(
        time_s: &[f64],
        values: &[f64],
        start_s: f64,
        end_s: f64,
    ) -> Result<Self, GaitError> {
        if time_s.len() != values.len() {
            return Err(GaitError::LengthMismatch {
                what: "values",
                found: values.len(),
                expected: time_s.len(),
            });
        }
        for (i, (t, v)) in time_s.iter().zip(values).enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(GaitError::BadSample {
                    index: i,
                    reason: "time or value is not finite",
                });
            }
            if i > 0 && *t <= time_s[i - 1] {
                return Err(GaitError::BadSample {
                    index: i,
                    reason: "times do not increase",
                });
            }
        }
        let (first_s, last_s) = match (time_s.first(), time_s.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (f64::NAN, f64::NAN),
        };
        // Allow rounding of the window ends against the sample times.
        let slack = 1e-9 * (last_s - first_s).abs().max(1.0);
        if !(start_s < end_s && start_s >= first_s - slack && end_s <= last_s + slack) {
            return Err(GaitError::OutOfRange {
                start_s,
                end_s,
                first_s,
                last_s,
            });
        }
        let mut k = 0;
        let values = (0..STANCE_POINTS)
            .map(|p| {
                let t = (start_s + (end_s - start_s) * p as f64 / 100.0).clamp(first_s, last_s);
                while k + 2 < time_s.len() && time_s[k + 1] < t {
                    k += 1;
                }
                let (t0, t1) = (time_s[k], time_s[(k + 1).min(time_s.len() - 1)]);
                let (v0, v1) = (values[k], values[(k + 1).min(values.len() - 1)]);
                if t1 > t0 {
                    v0 + (v1 - v0) * (t - t0) / (t1 - t0)
                } else {
                    v0
                }
            })
            .collect();
        Ok(Self {
            values,
            duration_s: end_s - start_s,
        })
    }

    /// pk1 over `[0, 50] %`, pk2 over `[50, 100] %`.
    pub fn peaks(&self) -> Peaks {
        let max_in = |lo: usize, hi: usize| {
            (lo..=hi)
                .map(|i| (i, self.values[i]))
                .fold(
                    (lo, f64::NEG_INFINITY),
                    |a, b| if b.1 > a.1 { b } else { a },
                )
        };
        let (i1, pk1) = max_in(0, 50);
        let (i2, pk2) = max_in(50, 100);
        Peaks {
            pk1,
            pk1_pct: i1 as f64,
            pk2,
            pk2_pct: i2 as f64,
        }
    }

    /// Trapezoidal impulse over stance (curve unit × s).
    pub fn impulse(&self) -> f64 {
        let dt = self.duration_s / (STANCE_POINTS - 1) as f64;
        self.values
            .windows(2)
            .map(|w| (w[0] + w[1]) * 0.5 * dt)
            .sum()
    }

    /// The curve in body weights (a curve in N divided by `m g`).
    pub fn in_bw(&self, mass_kg: f64) -> Self {
        let bw = body_weight_n(mass_kg);
        Self {
            values: self.values.iter().map(|v| v / bw).collect(),
            duration_s: self.duration_s,
        }
    }
}

#[cfg(test)]
mod tests {

    use std::f64::consts::PI;

    use super::*;

    #[test]
    fn stance_is_the_longest_run_above_threshold() {
        let f = [0.0, 25.0, 0.0, 10.0, 30.0, 500.0, 700.0, 21.0, 19.0, 40.0];
        assert_eq!(stance_window(&f, STANCE_THRESHOLD_N).unwrap(), (4, 7));
        let e = stance_window(&[0.0, 5.0, 20.0], STANCE_THRESHOLD_N).unwrap_err();
        assert_eq!(
            e.to_string(),
            "no plate contact: the normal force never exceeds 20 N"
        );
    }

    #[test]
    fn double_hump_curve_peaks_and_impulse() {
        // f(s) = 1000 sin(π s) + 300 sin(2π s)², s = stance fraction, sampled at 1 kHz over a
        // 0.6 s stance starting at 0.2 s: peaks of 2 π s ... by brute force on a fine grid.
        let f = |s: f64| 1000.0 * (PI * s).sin() + 300.0 * (2.0 * PI * s).sin().powi(2);
        let time: Vec<f64> = (0..=1000).map(|i| i as f64 / 1000.0).collect();
        let vals: Vec<f64> = time
            .iter()
            .map(|&t| {
                if (0.2..=0.8).contains(&t) {
                    f((t - 0.2) / 0.6)
                } else {
                    0.0
                }
            })
            .collect();
        let c = StanceCurve::new(&time, &vals, 0.2, 0.8).unwrap();
        assert_eq!(c.values.len(), STANCE_POINTS);
        let p = c.peaks();
        // Symmetric about 50 %: both peaks equal, at mirrored places (on the 1 % grid).
        let fine = (0..=5000)
            .map(|i| f(i as f64 / 10000.0))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((p.pk1 - fine).abs() < 5.0, "{p:?} vs {fine}");
        assert!((p.pk1 - p.pk2).abs() < 1e-6 && (p.pk1_pct + p.pk2_pct - 100.0).abs() < 1e-9);
        // ∫ f dt = 0.6 (2000/π + 150).
        let exact = 0.6 * (2000.0 / PI + 150.0);
        assert!(
            (c.impulse() - exact).abs() < 1e-3 * exact,
            "{} vs {exact}",
            c.impulse()
        );
        let bw = c.in_bw(75.0);
        assert!((bw.values[50] * 75.0 * 9.81 - c.values[50]).abs() < 1e-9);
    }

    #[test]
    fn bad_windows_and_samples_are_errors() {
        let t = [0.0, 0.1, 0.2];
        assert!(StanceCurve::new(&t, &[1.0, 2.0, 3.0], 0.05, 0.3).is_err());
        assert!(StanceCurve::new(&t, &[1.0, 2.0], 0.0, 0.2).is_err());
        let e = StanceCurve::new(&[0.0, 0.1, 0.1], &[1.0, 2.0, 3.0], 0.0, 0.1).unwrap_err();
        assert!(e.to_string().starts_with("sample 2"), "{e}");
    }
}

#[cfg(test)]
mod jw {

    use super::*;
    use crate::data_or_skip;
    use crate::io::c3d::read_c3d;
    use crate::io::implant::read_implant_csv;

    /// JW's body mass (data README).
    const JW_MASS_KG: f64 = 66.7;

    #[test]
    fn jw_stance_on_plate_2_and_the_implant_peaks() {
        let c3d = data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
        let csv = data_or_skip!("gc4-jw/jw_ngait_og3_knee_forces.csv");
        let trial = read_c3d(&c3d).unwrap();
        let normal: Vec<f64> = trial.plates[1]
            .frames(&trial.analog, STANCE_THRESHOLD_N)
            .iter()
            .map(|s| s.normal_force_n)
            .collect();
        let (a, b) = stance_window(&normal, STANCE_THRESHOLD_N).unwrap();
        let (start_s, end_s) = (trial.frame_time_s(a), trial.frame_time_s(b));
        let implant = read_implant_csv(&csv).unwrap();
        eprintln!(
            "JW plate-2 stance: frames {a}–{b}, {start_s:.4}–{end_s:.4} s ({:.3} s)",
            end_s - start_s
        );
        // Stance of walking at ~1.2 m/s lasts ~0.6–0.8 s.
        assert!((0.5..0.9).contains(&(end_s - start_s)));
        let mut totals = None;
        for (name, values) in [
            ("medial", &implant.medial_n),
            ("lateral", &implant.lateral_n),
            ("total", &implant.total_n),
        ] {
            let c = StanceCurve::new(&implant.time_s, values, start_s, end_s).unwrap();
            let p = c.peaks();
            let bw = c.in_bw(JW_MASS_KG).peaks();
            eprintln!(
                "implant {name:7}: pk1 {:7.1} N ({:.2} BW) at {:3.0} %, pk2 {:7.1} N ({:.2} BW) at {:3.0} %, impulse {:.1} N·s",
                p.pk1,
                bw.pk1,
                p.pk1_pct,
                p.pk2,
                bw.pk2,
                p.pk2_pct,
                c.impulse()
            );
            if name == "total" {
                totals = Some(p);
            }
        }
        // README: peak total ≈ 1600 N ≈ 2.45 BW over the trial; it falls in stance.
        let t = totals.unwrap();
        let peak = t.pk1.max(t.pk2);
        assert!((1400.0..1800.0).contains(&peak), "{peak}");
    }
}
