//! The device estimator's step against clarabel on one QP sequence: one stride (1.1 s) of the
//! firmware loop's synthetic gait signal at 1 kHz (`genu_firmware_sim::gait`, not recorded
//! data; the og3 stream replaces it once it exists) through the stand-in reduced model
//! (`genu_core::reduced::stand_in`, 700 N body weight).
//!
//! Variants: `Estimator::step` (f32, the device's whole per-sample path, warm-started), the
//! core solver f32 cold and f64 warm on the same QPs, and clarabel through
//! `genu_host::device::qp_reference::ReferenceSolver` (data updated in place). Criterion times whole
//! sequences (per-sample time = reported time / 1100); then `genu_host::device::bench_qp::run` prints
//! the `genu bench-qp` summary of the same sequence.
//!
//! Run with `cargo bench -p genu-host --bench estimator -- --warm-up-time 1 --measurement-time 3`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use genu_core::estimator::{DEFAULT_VARIABLES, DefaultEstimator};
use genu_core::qp::{ActiveSet, Problem, Settings, Solver};
use genu_core::reduced::stand_in;
use genu_host::device::bench_qp::{self, Sequence};
use genu_host::device::qp_reference::ReferenceSolver;
use genu_host::device::stream::StreamSample;

const RATE_HZ: u32 = 1000;
const SAMPLES: u32 = 1100;
const BODY_WEIGHT_N: f32 = 700.0;

fn stream() -> Vec<StreamSample> {
    genu_host::device::stream::synthetic_gait(SAMPLES, RATE_HZ, BODY_WEIGHT_N)
}

fn bench(c: &mut Criterion) {
    let config = stand_in::config(BODY_WEIGHT_N);
    let seq: Sequence = bench_qp::sequence(&config, &stream()).unwrap();
    let n = seq.problems.len();
    let wide: Vec<Problem<f64, DEFAULT_VARIABLES, 3>> =
        seq.problems.iter().map(Problem::cast).collect();
    let base = DefaultEstimator::new(&config).unwrap();

    let mut group = c.benchmark_group("estimator");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("step_f32_warm", |b| {
        b.iter(|| {
            let mut e = base.clone();
            for s in &seq.samples {
                black_box(e.step(black_box(&s.sample)));
            }
        })
    });
    group.bench_function("solve_f32_cold", |b| {
        let mut solver = Solver::<f32, DEFAULT_VARIABLES, 3>::new(Settings::default()).unwrap();
        b.iter(|| {
            for p in &seq.problems {
                black_box(solver.solve(black_box(p), None));
            }
        })
    });
    group.bench_function("solve_f64_warm", |b| {
        let mut solver = Solver::<f64, DEFAULT_VARIABLES, 3>::new(Settings::default()).unwrap();
        b.iter(|| {
            let mut warm: Option<ActiveSet<DEFAULT_VARIABLES, 3>> = None;
            for p in &wide {
                let s = solver.solve(black_box(p), warm.as_ref());
                warm = s.status.is_solved().then_some(s.active);
                black_box(s);
            }
        })
    });
    group.sample_size(10);
    group.bench_function("clarabel", |b| {
        let mut reference = ReferenceSolver::new();
        b.iter(|| {
            for p in &wide {
                black_box(reference.solve(black_box(p)).unwrap());
            }
        })
    });
    group.finish();

    let (summary, notes) = bench_qp::run(&config, &seq, 5, |_| ()).unwrap();
    eprintln!("\ngenu bench-qp summary of the same sequence ({notes:?}):\n{summary}");
}

criterion_group!(benches, bench);
criterion_main!(benches);
