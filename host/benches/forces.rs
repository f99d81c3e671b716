//! The whole contact-force pipeline on JW og3 (issue 5: aim ≤ 2 s; issue 21: ≤ 0.25 s; release,
//! one thread: nothing in it runs in parallel):
//! C3D read, path (a) kinematics of the 291 frames, consistent derivatives, inverse dynamics,
//! gait2392 on the leg and the static optimisation of the 87 stance frames
//! (`genu_host::msk::forces::contact::run`); and the static optimisation alone on og3's own stance
//! frames (per-frame time = reported time / 87) with genu's solver and with clarabel, then the
//! ratio clarabel / genu of the two measured in this run. Needs the data (`GENU_DATA`); prints a
//! line and does nothing without it.
//!
//! Run with `cargo bench -p genu-host --bench forces -- --warm-up-time 1 --measurement-time 10`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use genu_core::contact::LCP;
use genu_host::Side;
use genu_host::msk::forces::contact::{DYNAMIC_COORDINATES, frame_inputs, multiplier_rows, run};
use genu_host::msk::forces::{InverseDynamicsOptions, run_trial};
use genu_host::msk::leg::Leg;
use genu_host::msk::model::KneeModel;
use genu_host::msk::static_opt::{Solver, StaticOptConfig, StaticOptimisation};

fn bench(c: &mut Criterion) {
    let data = genu_host::io::data::data_dir();
    let (c3d, osim) = (
        data.join("gc4-jw/jw_ngait_og3.c3d"),
        data.join("gait2392/gait2392_thelen2003muscle.osim"),
    );
    if !(c3d.exists() && osim.exists()) {
        eprintln!(
            "forces bench: {} not found, nothing measured",
            c3d.display()
        );
        return;
    }
    let osim = genu_host::io::osim::read(&osim).unwrap();
    let options = InverseDynamicsOptions::jw();
    let mut group = c.benchmark_group("forces");
    group.sample_size(10);
    group.bench_function("og3 pipeline (kinematics, inverse dynamics, SO)", |b| {
        b.iter(|| {
            let r = run(
                &c3d,
                KneeModel::ContactPoints(LCP),
                &osim,
                &options,
                StaticOptConfig::default(),
                |_, _| {},
            )
            .unwrap();
            black_box(r.contact.frames_solved())
        });
    });
    let trial = run_trial(&c3d, KneeModel::ContactPoints(LCP), &options, |_| {}).unwrap();
    let leg = Leg::from_markers(&osim, &trial.trial.markers, Side::Right).unwrap();
    let inputs = frame_inputs(&trial, &leg.muscles, &options).unwrap();
    let rows = multiplier_rows(&trial.model);
    let strengths: Vec<f64> = leg
        .muscles
        .units
        .iter()
        .map(|u| u.max_isometric_force_n)
        .collect();
    let solve_all = |solver: Solver| {
        let config = StaticOptConfig {
            solver,
            ..StaticOptConfig::default()
        };
        let mut so =
            StaticOptimisation::new(config, &strengths, &rows, DYNAMIC_COORDINATES).unwrap();
        for (frame, input) in &inputs {
            black_box(so.solve_frame(*frame, input).unwrap());
        }
    };
    for solver in [Solver::Genu, Solver::Clarabel] {
        group.bench_function(
            format!(
                "static optimisation of the {} stance frames, {}",
                inputs.len(),
                solver.as_str()
            ),
            |b| b.iter(|| solve_all(solver)),
        );
    }
    // The ratio, both measured here: the median of 15 passes over the stance frames each.
    let median = |solver| {
        let mut t: Vec<Duration> = (0..15)
            .map(|_| {
                let start = Instant::now();
                solve_all(solver);
                start.elapsed()
            })
            .collect();
        t.sort_unstable();
        t[t.len() / 2].as_secs_f64() / inputs.len() as f64
    };
    let (genu, clarabel) = (median(Solver::Genu), median(Solver::Clarabel));
    println!(
        "\nstatic optimisation per og3 stance frame: genu {:.1} µs, clarabel {:.1} µs, \
         clarabel / genu = {:.1}×",
        genu * 1e6,
        clarabel * 1e6,
        clarabel / genu
    );
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
