//! Multibody kinematic optimisation of JW og3 (291 frames, right leg, LCP contact-point knee),
//! single thread: the whole `solve_trial` (aim ≤ 0.3 s). Skipped without the data.

use criterion::{Criterion, criterion_group, criterion_main};
use genu_core::contact::LCP;
use genu_host::Side;
use genu_host::msk::from_markers::{MarkerLabels, reference_from_markers};
use genu_host::msk::mko::{MkoOptions, solve_trial};
use genu_host::msk::model::{KneeModel, Model};

fn bench(c: &mut Criterion) {
    let Some(path) = genu_host::io::data::require("benches::kinematics", "gc4-jw/jw_ngait_og3.c3d")
    else {
        return;
    };
    let Ok(trial) = genu_host::io::c3d::read_c3d(&path) else {
        return;
    };
    let labels = MarkerLabels::grand_challenge(Side::Right);
    let Ok((pose, _)) = reference_from_markers(&trial.markers, &labels, Side::Right) else {
        return;
    };
    let Ok(model) = Model::from_reference(&pose, KneeModel::ContactPoints(LCP)) else {
        return;
    };
    let options = MkoOptions::default();
    let mut group = c.benchmark_group("kinematics");
    group.sample_size(10);
    group.bench_function("mko_jw_og3_291_frames", |b| {
        b.iter(|| solve_trial(&model, &trial.markers, &options, |_| {}))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
