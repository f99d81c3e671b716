//! `genu bench-qp`: the device estimator's QP solved side by side by the core (f32, f64) and
//! clarabel on one sample stream, so that anyone can size hardware.
//!
//! # What is timed
//! The stream's samples go through [`Estimator::diagonal_problem`](genu_core::estimator::Estimator::diagonal_problem) (validation, clamping, the reduced
//! QP); rejected samples are left out. Then, per QP, in one run:
//! - **core f32**: [`Estimator::step`](genu_core::estimator::Estimator::step), the device's whole per-sample path (validation, contact
//!   points, QP build, the warm-started solve with its cold fallbacks); its iterations give
//!   `max_iterations_warm`;
//! - **core f64**: the device's solver (`DualNewton<f64>`) on the widened QP, warm-started from
//!   the previous sample's multipliers when that sample solved;
//! - **clarabel**: [`ReferenceSolver`] on the widened QP, updated in place (its fastest use,
//!   no rebuild), at the reference tolerances;
//! - untimed, a cold `DualNewton<f32>` solve of each QP gives `max_iterations_cold`.
//!
//! Each solver runs `repetitions` passes over the sequence; the first pass is a warm-up and is
//! not timed. Times are wall clock per call (`Instant`), so the core f32 time includes the QP
//! build that the others are spared: the ratio is conservative. `max_contact_force_error_n` is
//! the largest |core f32 − clarabel| medial or lateral force over the QPs both solved.

use std::path::Path;
use std::time::Instant;

use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DEFAULT_VARIABLES, DefaultEstimator};
use genu_core::qp::{DiagonalProblem, DualNewton, Problem, Settings};
use genu_core::reduced::ROWS;
use serde::Serialize;

use crate::device::qp_reference::{ReferenceError, ReferenceSolver};
use crate::device::stream::StreamSample;

/// The default number of passes (the first is not timed).
pub const DEFAULT_REPETITIONS: usize = 5;

/// The QP of the default model.
pub type DeviceProblem = Problem<f32, DEFAULT_VARIABLES, ROWS>;

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The configuration cannot be used by the estimator.
    #[error("the device configuration is refused: {0}")]
    Config(genu_core::config::ConfigError),
    /// Every sample of the stream was rejected (or the stream is empty).
    #[error("no sample of the stream gives a QP ({rejected} rejected)")]
    NoProblems {
        /// Samples rejected.
        rejected: usize,
    },
    /// clarabel could not be set up on a QP.
    #[error("QP {index}: {source}")]
    Reference {
        /// Index of the QP in the sequence.
        index: usize,
        /// clarabel's error.
        #[source]
        source: ReferenceError,
    },
    /// Fewer than two passes (the first is not timed).
    #[error("repetitions must be at least 2 (the first pass is not timed), got {0}")]
    Repetitions(usize),
    /// The stream file could not be read.
    #[error(transparent)]
    Stream(#[from] crate::device::stream::StreamError),
    /// The configuration file could not be read.
    #[error(transparent)]
    ConfigFile(#[from] crate::device::config::DeviceConfigError),
}

/// The stream's QP sequence.
#[derive(Debug, Clone)]
pub struct Sequence {
    /// The samples that gave a QP, in order.
    pub samples: Vec<StreamSample>,
    /// Their QPs, as the device solves them (diagonal `H`).
    pub diagonal: Vec<DiagonalProblem<f32, DEFAULT_VARIABLES, ROWS>>,
    /// The same QPs in the dense form (the general solver, clarabel).
    pub problems: Vec<DeviceProblem>,
    /// Samples the estimator rejected (left out).
    pub rejected: usize,
}

/// Builds the QP of every sample the estimator accepts.
pub fn sequence(
    config: &DeviceConfig<DEFAULT_GROUPS>,
    stream: &[StreamSample],
) -> Result<Sequence, BenchError> {
    let estimator = DefaultEstimator::new(config).map_err(BenchError::Config)?;
    let mut seq = Sequence {
        samples: Vec::with_capacity(stream.len()),
        diagonal: Vec::with_capacity(stream.len()),
        problems: Vec::with_capacity(stream.len()),
        rejected: 0,
    };
    for s in stream {
        match estimator.diagonal_problem(&s.sample) {
            Ok((p, _)) => {
                seq.samples.push(*s);
                seq.problems.push(p.to_dense());
                seq.diagonal.push(p);
            }
            Err(_) => seq.rejected += 1,
        }
    }
    if seq.problems.is_empty() {
        return Err(BenchError::NoProblems {
            rejected: seq.rejected,
        });
    }
    Ok(seq)
}

/// The `--json` summary (stable key names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// QPs in the sequence.
    pub samples: usize,
    /// Median time of a core f32 estimator step (µs).
    pub core_f32_median_us: f64,
    /// Largest time of a core f32 estimator step (µs).
    pub core_f32_max_us: f64,
    /// Median time of a core f64 solve (µs).
    pub core_f64_median_us: f64,
    /// Median time of a clarabel solve (µs).
    pub clarabel_median_us: f64,
    /// `clarabel_median_us / core_f32_median_us`.
    pub ratio_clarabel_over_core_f32: f64,
    /// Largest |core f32 − clarabel| contact force (N).
    pub max_contact_force_error_n: f64,
    /// Most iterations of a core f32 step (warm-started as on the device).
    pub max_iterations_warm: u32,
    /// Most iterations of a cold core f32 solve.
    pub max_iterations_cold: u32,
}

/// Counts that do not go into the JSON summary but deserve a word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Notes {
    /// QPs the core f32 estimator did not solve.
    pub core_f32_unsolved: usize,
    /// QPs the core f64 solver did not solve.
    pub core_f64_unsolved: usize,
    /// QPs clarabel did not solve.
    pub clarabel_unsolved: usize,
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => values[n / 2],
        _ => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

fn micros(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e6
}

/// Runs the comparison (see the [module docs](self)); `progress` is called once per pass of
/// each solver with a label.
pub fn run(
    config: &DeviceConfig<DEFAULT_GROUPS>,
    seq: &Sequence,
    repetitions: usize,
    mut progress: impl FnMut(&str),
) -> Result<(Summary, Notes), BenchError> {
    if repetitions < 2 {
        return Err(BenchError::Repetitions(repetitions));
    }
    let n = seq.problems.len();
    let body_weight_n = f64::from(config.model.body_weight_n);
    let mut notes = Notes::default();

    // Core f32: the estimator's step.
    let mut f32_times = Vec::with_capacity(n * (repetitions - 1));
    let mut f32_forces = vec![None; n];
    let mut max_iterations_warm = 0u32;
    for pass in 0..repetitions {
        progress("core f32");
        let mut estimator = DefaultEstimator::new(config).map_err(BenchError::Config)?;
        for (i, s) in seq.samples.iter().enumerate() {
            let start = Instant::now();
            let e = std::hint::black_box(estimator.step(std::hint::black_box(&s.sample)));
            let t = micros(start);
            if pass == 0 {
                max_iterations_warm = max_iterations_warm.max(u32::from(e.iterations));
                if e.is_solved() {
                    f32_forces[i] = Some([f64::from(e.medial_n), f64::from(e.lateral_n)]);
                } else {
                    notes.core_f32_unsolved += 1;
                }
            } else {
                f32_times.push(t);
            }
        }
    }

    // Core f64, warm from the previous solved sample.
    let mut f64_times = Vec::with_capacity(n * (repetitions - 1));
    let wide: Vec<Problem<f64, DEFAULT_VARIABLES, ROWS>> =
        seq.problems.iter().map(Problem::cast).collect();
    let wide_diagonal: Vec<DiagonalProblem<f64, DEFAULT_VARIABLES, ROWS>> =
        seq.diagonal.iter().map(DiagonalProblem::cast).collect();
    for pass in 0..repetitions {
        progress("core f64");
        let solver = DualNewton::<f64, DEFAULT_VARIABLES, ROWS>::new(Settings::default())
            .map_err(|_| BenchError::Repetitions(repetitions))?;
        let mut warm: Option<[f64; ROWS]> = None;
        for p in &wide_diagonal {
            let start = Instant::now();
            let s = std::hint::black_box(solver.solve(std::hint::black_box(p), warm.as_ref()));
            let t = micros(start);
            warm = s.status.is_solved().then_some(s.y);
            if pass == 0 {
                notes.core_f64_unsolved += usize::from(!s.status.is_solved());
            } else {
                f64_times.push(t);
            }
        }
    }

    // clarabel, updated in place.
    let mut clarabel_times = Vec::with_capacity(n * (repetitions - 1));
    let mut max_error_n: f64 = 0.0;
    for pass in 0..repetitions {
        progress("clarabel");
        let mut reference = ReferenceSolver::new();
        for (i, p) in wide.iter().enumerate() {
            let start = Instant::now();
            let r = reference
                .solve(p)
                .map_err(|source| BenchError::Reference { index: i, source })?;
            let t = micros(start);
            if pass == 0 {
                if r.status.is_solved() {
                    if let Some(core) = f32_forces[i] {
                        for (c, x) in core.iter().zip(&r.x[DEFAULT_GROUPS..]) {
                            max_error_n = max_error_n.max((c - x * body_weight_n).abs());
                        }
                    }
                } else {
                    notes.clarabel_unsolved += 1;
                }
            } else {
                clarabel_times.push(t);
            }
        }
    }

    // Cold iterations (untimed).
    let cold = DualNewton::<f32, DEFAULT_VARIABLES, ROWS>::new(config.limits.settings())
        .map_err(|_| BenchError::Repetitions(repetitions))?;
    let max_iterations_cold = seq
        .diagonal
        .iter()
        .map(|p| cold.solve(p, None).iterations)
        .max()
        .unwrap_or(0);

    let core_f32_max_us = f32_times.iter().copied().fold(0.0, f64::max);
    let core_f32_median_us = median(&mut f32_times);
    let clarabel_median_us = median(&mut clarabel_times);
    Ok((
        Summary {
            samples: n,
            core_f32_median_us,
            core_f32_max_us,
            core_f64_median_us: median(&mut f64_times),
            clarabel_median_us,
            ratio_clarabel_over_core_f32: clarabel_median_us / core_f32_median_us,
            max_contact_force_error_n: max_error_n,
            max_iterations_warm,
            max_iterations_cold,
        },
        notes,
    ))
}

/// Reads the stream and the configuration and runs the comparison.
///
/// # Errors
/// [`BenchError`]: the files' own errors, or the run's.
pub fn run_files(
    input: &Path,
    config: &Path,
    repetitions: usize,
    progress: impl FnMut(&str),
) -> Result<(Summary, Notes, Sequence), BenchError> {
    let stream = crate::device::stream::read(input)?;
    let config = crate::device::config::read::<DEFAULT_GROUPS>(config)?;
    let seq = sequence(&config, &stream)?;
    let (summary, notes) = run(&config, &seq, repetitions, progress)?;
    Ok((summary, notes, seq))
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "QPs                         {}", self.samples)?;
        writeln!(
            f,
            "core f32 step, median / max {:.2} / {:.2} µs",
            self.core_f32_median_us, self.core_f32_max_us
        )?;
        writeln!(
            f,
            "core f64 solve, median      {:.2} µs",
            self.core_f64_median_us
        )?;
        writeln!(
            f,
            "clarabel solve, median      {:.2} µs",
            self.clarabel_median_us
        )?;
        writeln!(
            f,
            "clarabel / core f32         {:.1}×",
            self.ratio_clarabel_over_core_f32
        )?;
        writeln!(
            f,
            "max contact force error     {:.4} N (core f32 vs clarabel)",
            self.max_contact_force_error_n
        )?;
        write!(
            f,
            "max iterations warm / cold  {} / {}",
            self.max_iterations_warm, self.max_iterations_cold
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use genu_core::reduced::stand_in;

    fn gait(n: u32) -> Vec<StreamSample> {
        crate::device::stream::synthetic_gait(n, 100, 700.0)
    }

    #[test]
    fn a_short_gait_stream_agrees_with_clarabel() {
        let config = stand_in::config(700.0);
        let mut stream = gait(120);
        stream[5].sample.flexion_rad = f32::NAN;
        let seq = sequence(&config, &stream).unwrap();
        assert_eq!((seq.problems.len(), seq.rejected), (119, 1));
        let mut passes = 0;
        let (summary, notes) = run(&config, &seq, 2, |_| passes += 1).unwrap();
        assert_eq!(passes, 6);
        assert_eq!(notes, Notes::default());
        assert_eq!(summary.samples, 119);
        // The f32 tolerance at the largest contact force of this stream (< 3 kN).
        assert!(summary.max_contact_force_error_n <= 0.3, "{summary:?}");
        assert!(summary.max_iterations_warm < 100 && summary.max_iterations_cold < 100);
        assert!(summary.core_f32_median_us > 0.0 && summary.clarabel_median_us > 0.0);
        assert!(matches!(
            run(&config, &seq, 1, |_| ()),
            Err(BenchError::Repetitions(1))
        ));
    }
}
