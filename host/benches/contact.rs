//! One DM fluoroscopic frame (mid-stance, 50 % of the cycle), both compartments, single thread:
//! what `genu contact` spends per frame once the BVHs are built. Target ≤ 20 ms.
//!
//! Run with `cargo bench -p genu-host --bench contact`; without the data it prints why and stops.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};

use genu_host::contact_points::contact::{self, ContactConfig, ContactModel};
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
    c.bench_function("contact: one DM frame, both compartments", |b| {
        b.iter(|| model.frame(std::hint::black_box(pose)).unwrap());
    });
    c.bench_function(
        "contact: model build (validate, 2 BVHs, articular region)",
        |b| {
            b.iter(|| ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap());
        },
    );
}

criterion_group!(benches, one_frame);
criterion_main!(benches);
