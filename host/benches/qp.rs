//! The core QP solver against clarabel on a fixed sequence of 1000 knee-sized QPs (N = 12,
//! M = 3 equalities, every variable boxed) varying smoothly over one gait-like cycle.
//!
//! Variants: core f32 cold, core f32 warm (from the previous sample's active set), core f64
//! cold and warm, and clarabel through `genu_host::device::qp_reference::ReferenceSolver` (data
//! updated in place, one build per sequence). Criterion times whole sequences (per-solve time
//! = reported time / 1000); a summary then prints the median of individually timed solves
//! and the ratio clarabel / core f32 warm.
//!
//! Run with `cargo bench -p genu-host --bench qp -- --warm-up-time 1 --measurement-time 3`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use genu_core::qp::{ActiveSet, Problem, Settings, Solver, Start};
use genu_host::device::qp_reference::ReferenceSolver;

const N: usize = 12;
const M: usize = 3;
const SAMPLES: usize = 1000;

/// Deterministic pseudo-random numbers in [-1, 1) (64-bit LCG, top bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The sequence, scaled like the device's problem: 10 activations in [0, 1], 2 contact forces
/// in body weights in [0, 6]; unit-norm balance rows whose coefficients (moment arms) drift
/// with the phase; the right-hand side follows a feasible `x0(phase)`, so every QP is
/// feasible, and the cost pulls activations towards a phase-dependent target, so bounds
/// enter and leave the active set along the cycle.
fn sequence() -> Vec<Problem<f64, N, M>> {
    let mut rng = Lcg(0x6e75);
    let weights: [f64; N] = std::array::from_fn(|j| {
        if j < 10 {
            1.25 + 0.75 * rng.next()
        } else {
            0.1
        }
    });
    let base: [[f64; N]; M] = std::array::from_fn(|_| std::array::from_fn(|_| rng.next()));
    let shift: [[f64; N]; M] = std::array::from_fn(|_| std::array::from_fn(|_| 3.0 * rng.next()));
    (0..SAMPLES)
        .map(|k| {
            let phase = std::f64::consts::TAU * k as f64 / SAMPLES as f64;
            let mut h = [[0.0; N]; N];
            for (j, row) in h.iter_mut().enumerate() {
                row[j] = weights[j];
            }
            let f: [f64; N] = std::array::from_fn(|j| {
                if j < 10 {
                    0.6 * (phase + 1.3 * j as f64).sin()
                } else {
                    0.0
                }
            });
            let mut p = Problem::new(h, f);
            for j in 0..N {
                p.set_bounds(j, 0.0, if j < 10 { 1.0 } else { 6.0 });
            }
            let x0: [f64; N] = std::array::from_fn(|j| {
                if j < 10 {
                    0.5 + 0.45 * (phase + 0.7 * j as f64).sin()
                } else {
                    3.0 + 2.5 * (2.0 * phase + j as f64).sin()
                }
            });
            for i in 0..M {
                let mut row: [f64; N] =
                    std::array::from_fn(|j| base[i][j] + 0.3 * (phase + shift[i][j]).sin());
                let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
                row.iter_mut().for_each(|v| *v /= norm);
                let b = row.iter().zip(&x0).map(|(a, x)| a * x).sum();
                p.set_equality(i, row, b);
            }
            p
        })
        .collect()
}

/// Solves the whole sequence with the core solver, warm-started from the previous sample when
/// `warm`; calls `each` around every solve (for individual timing). Returns the warm count.
fn run_core<T: genu_core::qp::Real>(
    seq: &[Problem<T, N, M>],
    warm: bool,
    mut each: impl FnMut(&mut dyn FnMut()),
) -> usize {
    let mut solver = Solver::<T, N, M>::new(Settings::default()).unwrap();
    let mut previous: Option<ActiveSet<N, M>> = None;
    let mut warm_starts = 0;
    for p in seq {
        each(&mut || {
            let s = solver.solve(black_box(p), previous.as_ref().filter(|_| warm));
            assert!(s.status.is_solved(), "{}", s.status);
            warm_starts += usize::from(s.start == Start::Warm);
            previous = Some(black_box(s).active);
        });
    }
    warm_starts
}

fn run_clarabel(seq: &[Problem<f64, N, M>], mut each: impl FnMut(&mut dyn FnMut())) {
    let mut solver = ReferenceSolver::new();
    for p in seq {
        each(&mut || {
            let s = solver.solve(black_box(p)).unwrap();
            assert!(s.status.is_solved(), "{:?}", s.clarabel_status);
            black_box(s);
        });
    }
}

fn plain(f: &mut dyn FnMut()) {
    f();
}

fn sequences(c: &mut Criterion) {
    let seq64 = sequence();
    let seq32: Vec<_> = seq64.iter().map(Problem::cast::<f32>).collect();
    let mut g = c.benchmark_group("qp: 1000 knee QPs");
    g.sample_size(10);
    g.bench_function("core f32 cold", |b| {
        b.iter(|| run_core(&seq32, false, plain))
    });
    g.bench_function("core f32 warm", |b| {
        b.iter(|| run_core(&seq32, true, plain))
    });
    g.bench_function("core f64 cold", |b| {
        b.iter(|| run_core(&seq64, false, plain))
    });
    g.bench_function("core f64 warm", |b| {
        b.iter(|| run_core(&seq64, true, plain))
    });
    g.bench_function("clarabel", |b| b.iter(|| run_clarabel(&seq64, plain)));
    g.finish();
}

/// Median of individually timed solves over `passes` passes of the sequence.
fn median_per_solve(
    passes: usize,
    mut pass: impl FnMut(&mut dyn FnMut(&mut dyn FnMut())),
) -> Duration {
    let mut times = Vec::with_capacity(passes * SAMPLES);
    for _ in 0..passes {
        pass(&mut |f| {
            let start = Instant::now();
            f();
            times.push(start.elapsed());
        });
    }
    times.sort_unstable();
    times[times.len() / 2]
}

fn summary(_: &mut Criterion) {
    let seq64 = sequence();
    let seq32: Vec<_> = seq64.iter().map(Problem::cast::<f32>).collect();
    let passes = 5;
    let mut warm32 = 0;
    let f32_cold = median_per_solve(passes, |t| {
        run_core(&seq32, false, t);
    });
    let f32_warm = median_per_solve(passes, |t| warm32 = run_core(&seq32, true, t));
    let f64_cold = median_per_solve(passes, |t| {
        run_core(&seq64, false, t);
    });
    let f64_warm = median_per_solve(passes, |t| {
        run_core(&seq64, true, t);
    });
    let clarabel = median_per_solve(2, |t| run_clarabel(&seq64, t));
    println!("\nqp summary: median per solve over {SAMPLES} knee QPs");
    for (name, t) in [
        ("core f32 cold", f32_cold),
        ("core f32 warm", f32_warm),
        ("core f64 cold", f64_cold),
        ("core f64 warm", f64_warm),
        ("clarabel", clarabel),
    ] {
        println!("  {name:<14} {:>9.2} µs", t.as_secs_f64() * 1e6);
    }
    println!(
        "  f32 warm starts kept: {warm32} / {SAMPLES}; clarabel / core f32 warm = {:.0}×",
        clarabel.as_secs_f64() / f32_warm.as_secs_f64()
    );
}

criterion_group!(benches, sequences, summary);
criterion_main!(benches);
