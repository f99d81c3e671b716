//! The device estimator and its QP solver against clarabel on the device's own QPs: the JW og3
//! stream and device configuration of `fixtures/` (291 samples, genu's inverse dynamics of
//! `gc4-jw/jw_ngait_og3.c3d`; the fixtures README says how they were made), then one stride
//! (1.1 s) of the firmware loop's synthetic gait at 1 kHz through the stand-in model.
//!
//! Variants per stream: `Estimator::step` (f32, the device's whole per-sample path,
//! warm-started), the device solver `DualNewton` f32 warm (from the previous sample's
//! multipliers) and cold on the same QPs, the general active-set `Solver` f32 warm (from the
//! previous active set; the device's solver before `DualNewton`), and clarabel through
//! `genu_host::device::qp_reference::ReferenceSolver` (f64, data updated in place). Criterion
//! times whole sequences; a summary then prints the median of individually timed solves and
//! the ratios against clarabel and the active-set solver, measured in the same run, and
//! `genu bench-qp`'s summary of the og3 sequence.
//!
//! Run with `cargo bench -p genu-host --bench estimator -- --warm-up-time 1 --measurement-time 3`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DEFAULT_VARIABLES, DefaultEstimator};
use genu_core::qp::{ActiveSet, DualNewton, Problem, Solver};
use genu_core::reduced::stand_in;
use genu_host::device::bench_qp::{self, Sequence};
use genu_host::device::qp_reference::ReferenceSolver;

const N: usize = DEFAULT_VARIABLES;

/// The og3 fixtures, and the synthetic stride through the stand-in model.
fn streams() -> Vec<(&'static str, DeviceConfig<DEFAULT_GROUPS>, Sequence)> {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures");
    let og3 = genu_host::device::stream::read(&fixtures.join("jw-og3-stream.csv")).unwrap();
    let og3_config = genu_host::device::config::read::<DEFAULT_GROUPS>(
        &fixtures.join("jw-og3-device-config.bin"),
    )
    .unwrap();
    let og3_seq = bench_qp::sequence(&og3_config, &og3).unwrap();
    let stand_in_config = stand_in::config(700.0);
    let gait = genu_host::device::stream::synthetic_gait(1100, 1000, 700.0);
    let gait_seq = bench_qp::sequence(&stand_in_config, &gait).unwrap();
    vec![
        ("og3", og3_config, og3_seq),
        ("synthetic gait", stand_in_config, gait_seq),
    ]
}

/// The solver variants, each over a whole sequence, calling `each` around every solve.
#[derive(Clone, Copy)]
enum Variant {
    Step,
    DualNewtonWarm,
    DualNewtonCold,
    ActiveSetWarm,
    Clarabel,
}

impl Variant {
    const ALL: [Self; 5] = [
        Self::Step,
        Self::DualNewtonWarm,
        Self::DualNewtonCold,
        Self::ActiveSetWarm,
        Self::Clarabel,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Step => "estimator step f32 warm",
            Self::DualNewtonWarm => "DualNewton f32 warm",
            Self::DualNewtonCold => "DualNewton f32 cold",
            Self::ActiveSetWarm => "active set f32 warm",
            Self::Clarabel => "clarabel f64",
        }
    }

    fn run(
        self,
        config: &DeviceConfig<DEFAULT_GROUPS>,
        seq: &Sequence,
        wide: &[Problem<f64, N, 3>],
        mut each: impl FnMut(&mut dyn FnMut()),
    ) {
        match self {
            Self::Step => {
                let mut e = DefaultEstimator::new(config).unwrap();
                for s in &seq.samples {
                    each(&mut || {
                        black_box(e.step(black_box(&s.sample)));
                    });
                }
            }
            Self::DualNewtonWarm | Self::DualNewtonCold => {
                let solver = DualNewton::<f32, N, 3>::new(config.limits.settings()).unwrap();
                let warm = matches!(self, Self::DualNewtonWarm);
                let mut y: Option<[f32; 3]> = None;
                for p in &seq.diagonal {
                    each(&mut || {
                        let s = solver.solve(black_box(p), y.as_ref().filter(|_| warm));
                        y = s.status.is_solved().then_some(s.y);
                        black_box(s);
                    });
                }
            }
            Self::ActiveSetWarm => {
                let mut solver = Solver::<f32, N, 3>::new(config.limits.settings()).unwrap();
                let mut active: Option<ActiveSet<N, 3>> = None;
                for p in &seq.problems {
                    each(&mut || {
                        let s = solver.solve(black_box(p), active.as_ref());
                        active = s.status.is_solved().then_some(s.active);
                        black_box(s);
                    });
                }
            }
            Self::Clarabel => {
                let mut reference = ReferenceSolver::new();
                for p in wide {
                    each(&mut || {
                        black_box(reference.solve(black_box(p)).unwrap());
                    });
                }
            }
        }
    }
}

fn plain(f: &mut dyn FnMut()) {
    f();
}

fn bench(c: &mut Criterion) {
    for (name, config, seq) in streams() {
        let wide: Vec<Problem<f64, N, 3>> = seq.problems.iter().map(Problem::cast).collect();
        let mut group = c.benchmark_group(format!("device QPs: {name}"));
        group.throughput(Throughput::Elements(seq.problems.len() as u64));
        group.sample_size(10);
        for variant in Variant::ALL {
            group.bench_function(variant.name(), |b| {
                b.iter(|| variant.run(&config, &seq, &wide, plain))
            });
        }
        group.finish();
    }
}

/// Median of individually timed solves over `passes` passes of the sequence (the first pass
/// is a warm-up, not timed).
fn median_per_solve(
    passes: usize,
    mut pass: impl FnMut(&mut dyn FnMut(&mut dyn FnMut())),
) -> Duration {
    let mut times = Vec::new();
    for k in 0..passes {
        pass(&mut |f| {
            let start = Instant::now();
            f();
            if k > 0 {
                times.push(start.elapsed());
            }
        });
    }
    times.sort_unstable();
    times[times.len() / 2]
}

fn summary(_: &mut Criterion) {
    for (name, config, seq) in streams() {
        let wide: Vec<Problem<f64, N, 3>> = seq.problems.iter().map(Problem::cast).collect();
        let medians: Vec<(Variant, Duration)> = Variant::ALL
            .iter()
            .map(|&v| (v, median_per_solve(6, |t| v.run(&config, &seq, &wide, t))))
            .collect();
        let of = |v: fn(&Variant) -> bool| {
            medians
                .iter()
                .find(|(x, _)| v(x))
                .map(|(_, t)| t.as_secs_f64())
                .unwrap()
        };
        let dual = of(|v| matches!(v, Variant::DualNewtonWarm));
        let step = of(|v| matches!(v, Variant::Step));
        let active = of(|v| matches!(v, Variant::ActiveSetWarm));
        let clarabel = of(|v| matches!(v, Variant::Clarabel));
        println!(
            "\ndevice QPs, {name}: median per solve over {} QPs",
            seq.problems.len()
        );
        for (v, t) in &medians {
            println!("  {:<24} {:>9.3} µs", v.name(), t.as_secs_f64() * 1e6);
        }
        println!(
            "  clarabel / DualNewton warm = {:.0}×, clarabel / estimator step = {:.0}×, \
             active set / DualNewton warm = {:.2}×",
            clarabel / dual,
            clarabel / step,
            active / dual
        );
        if name == "og3" {
            let (s, notes) = bench_qp::run(&config, &seq, 5, |_| ()).unwrap();
            println!("\ngenu bench-qp summary of the og3 sequence ({notes:?}):\n{s}");
        }
    }
}

criterion_group!(benches, bench, summary);
criterion_main!(benches);
