//! 2D/3D registration on synthetic EOS views, one thread: one bone, one posture (45°), from a
//! start 5 mm and 5° off (lenhart2015 and DM femur and tibia). Target ≤ 1 s per bone and posture.
//! The reference in the same run is one cost evaluation with correspondences (a contour
//! extraction in both views at full resolution and the residuals): a fit costs about that
//! many of them.
//!
//! Then the study on one posture (45°, every condition, lenhart2015 and DM) on two threads;
//! the whole default grid (seven postures) costs about seven times that.
//!
//! Run with `cargo bench -p genu-host --bench registration`; without the data it prints why and
//! stops.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};

use genu_host::contact_points::registration::fit::{FitSettings, Model, View, perturbed, register};
use genu_host::contact_points::registration::projector::Camera;
use genu_host::contact_points::registration::silhouette::{Sampling, Scratch};
use genu_host::contact_points::registration::study::{self, StudySettings};
use genu_host::contact_points::registration::subjects::scanner_poses;
use genu_host::contact_points::registration::{EosGeometry, synthetic};

fn fits(c: &mut Criterion) {
    let [Some(_), Some(_)] = [
        "lenhart2015/lenhart2015-R-femur-subchondral-bone.stl",
        "gc6-dm/Femur.stl",
    ]
    .map(|p| genu_host::io::data::require("bench registration", p)) else {
        return;
    };
    let data = genu_host::io::data::data_dir();
    let g = EosGeometry::default_installation();
    let views = [Camera::Eos(g.frontal), Camera::Eos(g.lateral)];
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let settings = FitSettings::default();
    for name in ["lenhart2015", "dm"] {
        let subject = study::load_subject(&data, name, &[45.0]).unwrap();
        let (tf, tt) = scanner_poses(&subject, &subject.postures[0]);
        for (bone, mesh, truth) in [("femur", &subject.femur, tf), ("tibia", &subject.tibia, tt)] {
            let model = Model::new(mesh, &settings, 0.179363e-3);
            let targets = synthetic::render_targets(mesh, &truth, &views, 150).unwrap();
            let fit_views: Vec<View<'_>> = views
                .iter()
                .zip(&targets)
                .map(|(camera, target)| View { camera, target })
                .collect();
            let start = perturbed(
                &truth,
                model.full().centroid_m(),
                &(nalgebra::Vector3::new(1.0, -0.5, 0.3).normalize() * 5f64.to_radians()),
                &(nalgebra::Vector3::new(-0.3, 0.7, 0.2).normalize() * 0.005),
            );
            c.bench_function(
                &format!("register: {name} {bone}, 45°, from 5 mm / 5°, one thread"),
                |b| {
                    b.iter(|| {
                        one.install(|| register(&model, &fit_views, &start, &settings).unwrap())
                    });
                },
            );
            let sampling = Sampling {
                scale: 1.0,
                spacing_px: 1.0,
                margin_px: 2.0,
            };
            let mut scratch = Scratch::default();
            c.bench_function(
                &format!(
                    "register: {name} {bone}, one full-resolution contour extraction, both views"
                ),
                |b| {
                    b.iter(|| {
                        let mut n = 0;
                        for (v, t) in views.iter().zip(&targets) {
                            for p in model
                                .full()
                                .outer_contour(&truth, v, &sampling, &mut scratch)
                            {
                                n += usize::from(t.field.distance(p.uv).0 < 1.0);
                            }
                        }
                        n
                    });
                },
            );
        }
    }
}

fn study_one_posture(c: &mut Criterion) {
    let Some(_) = genu_host::io::data::require("bench registration", "gc6-dm/Femur.stl") else {
        return;
    };
    let data = genu_host::io::data::data_dir();
    let settings = StudySettings {
        flexion_deg: vec![45.0],
        ..StudySettings::default()
    };
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("register-study");
    group.sample_size(10);
    group.bench_function(
        "one posture (45°), 9 conditions, lenhart2015 + dm, two threads",
        |b| {
            b.iter(|| two.install(|| study::run(&data, &settings, &|_, _| {}).unwrap()));
        },
    );
    group.finish();
}

criterion_group!(benches, fits, study_one_posture);
criterion_main!(benches);
