//! The TRC path (issue 14: a gait trial in ≤ 1 s, release, one thread): DM og1 from its files
//! (`.trc`, ground-reaction `.sto`, ExternalLoads, `DM.osim` and `DM_markers.xml`) through path
//! (b), the kinematics of its 381 frames, the inverse dynamics and the static optimisation of its
//! 86 stance frames with the LCP knee (`genu_host::io::osim::trial`,
//! `genu_host::msk::osim_leg`, `genu_host::msk::forces::contact::run_osim`), the same work as
//! `genu forces DM_ngait_og1_new.trc …`; and, in the same run, JW og3's C3D pipeline (path (a))
//! as the reference, reported as the ratio of the two. Needs the data (`GENU_DATA`); prints a
//! line and does nothing without it.
//!
//! One thread: the path uses no thread pool (rayon serves the registration only). Run with
//! `cargo bench -p genu-host --bench opensim_trial -- --warm-up-time 1 --measurement-time 10`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use genu_core::contact::LCP;
use genu_host::Side;
use genu_host::msk::forces::InverseDynamicsOptions;
use genu_host::msk::forces::contact::{run, run_osim};
use genu_host::msk::model::KneeModel;
use genu_host::msk::osim_leg::OsimLeg;
use genu_host::msk::static_opt::StaticOptConfig;

fn bench(c: &mut Criterion) {
    let data = genu_host::io::data::data_dir();
    let d = data.join("gc6-dm");
    let files = [
        d.join("DM_ngait_og1_new.trc"),
        d.join("DM_ngait_og1_grf.sto"),
        d.join("DM_ngait_og1_external_loads.xml"),
        d.join("DM.osim"),
        d.join("DM_markers.xml"),
        data.join("gait2392/gait2392_thelen2003muscle.osim"),
        data.join("gc4-jw/jw_ngait_og3.c3d"),
    ];
    if let Some(missing) = files.iter().find(|f| !f.exists()) {
        eprintln!(
            "opensim_trial bench: {} not found, nothing measured",
            missing.display()
        );
        return;
    }
    let muscles = genu_host::io::osim::read(&files[5]).unwrap();
    let options = InverseDynamicsOptions {
        body_mass_kg: 70.0,
        ..InverseDynamicsOptions::jw()
    };
    let dm = || {
        let model = genu_host::io::osim::read(&files[3]).unwrap();
        let markers = genu_host::io::osim::markers::read_marker_set(&files[4]).unwrap();
        let trial =
            genu_host::io::osim::trial::read_opensim_trial(&files[0], &files[1], &files[2], &model)
                .unwrap();
        let seen = trial.trial.markers.seen_labels();
        let leg = OsimLeg::new(model, &markers, &seen, Side::Right).unwrap();
        let r = run_osim(
            trial,
            &leg,
            KneeModel::ContactPoints(LCP),
            &muscles,
            &options,
            StaticOptConfig::default(),
            |_, _| {},
        )
        .unwrap();
        black_box(r.contact.frames_solved())
    };
    let og3 = || {
        let r = run(
            &files[6],
            KneeModel::ContactPoints(LCP),
            &muscles,
            &InverseDynamicsOptions::jw(),
            StaticOptConfig::default(),
            |_, _| {},
        )
        .unwrap();
        black_box(r.contact.frames_solved())
    };
    let mut group = c.benchmark_group("opensim_trial");
    group.sample_size(10);
    group.bench_function(
        "DM og1 TRC path (files, path (b), kinematics, ID, SO)",
        |b| b.iter(dm),
    );
    group.bench_function("JW og3 C3D path (the reference)", |b| b.iter(og3));
    group.finish();
    // The ratio, from the medians of a few runs of each in this process.
    let median = |f: &dyn Fn() -> usize| {
        let mut t: Vec<f64> = (0..5)
            .map(|_| {
                let start = Instant::now();
                f();
                start.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[2]
    };
    let (a, b) = (median(&dm), median(&og3));
    eprintln!(
        "opensim_trial: DM og1 TRC path {a:.3} s (target ≤ 1 s), JW og3 C3D path {b:.3} s, ratio {:.2}",
        a / b
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
