//! Contact points of the DM fluoroscopic gait cycle (both compartments per frame, ~7 700 tibial
//! articular vertices against the 24 960 triangles of the femoral component), what `genu contact`
//! spends per frame once the BVHs are built (issue 21: ≤ 5 ms per frame):
//! - the whole cycle (101 frames, in order), each frame started from the last one's answers as
//!   `genu contact` does ([`ContactModel::frame_warm`]), and each frame on its own
//!   ([`ContactModel::frame`]): per-frame time = reported time / 101;
//! - one mid-stance frame (50 % of the cycle) with the BVH and with the brute-force oracle
//!   ([`BruteForce`], every triangle for every vertex: the same answers), then the ratio of the
//!   two measured in this run (median of a few passes each);
//! - the model build.
//!
//! The two compartments run on two threads (rayon); `RAYON_NUM_THREADS=1` measures one.
//!
//! Run with `cargo bench -p genu-host --bench contact`; without the data it prints why and stops.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};

use genu_host::contact_points::contact::{self, ContactConfig, ContactModel, WarmStart};
use genu_host::contact_points::distance::BruteForce;
use genu_host::io::mesh::LengthUnit;

fn one_frame(c: &mut Criterion) {
    let paths = [
        "gc6-dm/Femoral_Component_contact.stl",
        "gc6-dm/Tibial_Insert_contact.stl",
        "gc6-dm/Fluoroscopic_Gait_Data.sto",
    ]
    .map(|p| genu_host::io::data::require("bench contact", p));
    let [Some(femur), Some(tibia), Some(poses)] = paths else {
        return;
    };
    let femur = genu_host::io::stl::read_mesh(&femur, LengthUnit::Metre).unwrap();
    let tibia = genu_host::io::stl::read_mesh(&tibia, LengthUnit::Metre).unwrap();
    let poses = genu_host::contact_points::pose::read_poses(&poses, None).unwrap();
    let (femur, tibia, poses) = contact::in_genu_frames(&femur, &tibia, &poses);
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let pose = &poses.frames[50];
    let mut group = c.benchmark_group("contact");
    group.sample_size(20);
    let n = poses.frames.len();
    group.bench_function(format!("DM gait cycle, {n} frames, warm"), |b| {
        b.iter(|| {
            let mut warm = WarmStart::default();
            for p in &poses.frames {
                black_box(model.frame_warm(black_box(p), &mut warm).unwrap());
            }
        });
    });
    group.bench_function(format!("DM gait cycle, {n} frames, each alone"), |b| {
        b.iter(|| {
            for p in &poses.frames {
                black_box(model.frame(black_box(p)).unwrap());
            }
        });
    });
    group.bench_function("one DM frame (50 %), both compartments", |b| {
        b.iter(|| model.frame(black_box(pose)).unwrap());
    });
    let brute = BruteForce::new(&femur);
    let oracle = |p| {
        model
            .frame_with(p, &brute, &mut WarmStart::default())
            .unwrap()
    };
    assert_eq!(
        oracle(pose),
        model.frame(pose).unwrap(),
        "BVH and oracle differ"
    );
    group.sample_size(10);
    group.bench_function("one DM frame (50 %), brute force", |b| {
        b.iter(|| oracle(black_box(pose)));
    });
    group.bench_function("model build (validate, 2 BVHs, articular region)", |b| {
        b.iter(|| ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap());
    });
    group.finish();
    // The ratio, both measured here: medians of 5 passes of the oracle, 50 of the BVH.
    let median = |passes: usize, f: &dyn Fn()| {
        let mut t: Vec<f64> = (0..passes)
            .map(|_| {
                let start = Instant::now();
                f();
                start.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_unstable_by(f64::total_cmp);
        t[t.len() / 2]
    };
    let bvh = median(50, &|| {
        black_box(model.frame(black_box(pose)).unwrap());
    });
    let cycle = median(5, &|| {
        let mut warm = WarmStart::default();
        for p in &poses.frames {
            black_box(model.frame_warm(black_box(p), &mut warm).unwrap());
        }
    }) / n as f64;
    let brute_force = median(5, &|| {
        black_box(oracle(black_box(pose)));
    });
    println!(
        "\ncontact per DM frame: cycle (warm) {:.2} ms, frame 50 {:.2} ms; brute force {:.0} ms; \
         brute force / BVH = {:.0}×",
        cycle * 1e3,
        bvh * 1e3,
        brute_force * 1e3,
        brute_force / bvh
    );
}

criterion_group!(benches, one_frame);
criterion_main!(benches);
