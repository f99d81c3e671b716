//! 2D/3D registration of the shared meshes on synthetic EOS views (the issue's acceptance), and
//! a biplane fluoroscopy (pinhole) case.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::meshes::box_mesh;
use crate::contact_points::registration::fit::{FitSettings, Model, View, perturbed, register};
use crate::contact_points::registration::projector::{Camera, Projector};
use crate::contact_points::registration::subjects::{self, Subject, scanner_poses};
use crate::contact_points::registration::{geometry, synthetic};
use crate::test_rng::Rng;

fn cameras() -> Vec<Camera> {
    let g = crate::contact_points::registration::EosGeometry::default_installation();
    vec![Camera::Eos(g.frontal), Camera::Eos(g.lateral)]
}

/// Registers `model` onto the views of `mesh` at `truth` from a start exactly 5 mm and 5° off
/// (random direction and axis from `seed`); the error at `knee_m` (mm) and the rotation (deg).
fn recover(
    mesh: &crate::io::mesh::TriMesh,
    model: &Model,
    truth: &Isometry3<f64>,
    knee_m: &Vector3<f64>,
    seed: u64,
) -> (f64, f64) {
    let views = cameras();
    let targets = synthetic::render_targets(mesh, truth, &views, 150).unwrap();
    let fit_views: Vec<View<'_>> = views
        .iter()
        .zip(&targets)
        .map(|(camera, target)| View { camera, target })
        .collect();
    let mut rng = Rng(seed);
    let start = perturbed(
        truth,
        model.full().centroid_m(),
        &(rng.random_direction() * 5f64.to_radians()),
        &(rng.random_direction() * 0.005),
    );
    let fit = register(model, &fit_views, &start, &FitSettings::default()).unwrap();
    let k = Point3::from(*knee_m);
    (
        (fit.pose * k - truth * k).norm() * 1e3,
        fit.pose.rotation.angle_to(&truth.rotation).to_degrees(),
    )
}

/// The subject at 0°, 45° and 90°, read once for all tests (DM's postures take a second).
fn subject(name: &str) -> Option<&'static Subject> {
    use std::sync::OnceLock;
    static LENHART: OnceLock<Option<Subject>> = OnceLock::new();
    static DM: OnceLock<Option<Subject>> = OnceLock::new();
    let (cell, needed) = match name {
        "lenhart2015" => (
            &LENHART,
            "lenhart2015/lenhart2015-R-femur-subchondral-bone.stl",
        ),
        _ => (&DM, "gc6-dm/Femur.stl"),
    };
    cell.get_or_init(|| {
        crate::io::data::require("registration::tests::fit_tests", needed)?;
        let data = crate::io::data::data_dir();
        Some(
            crate::contact_points::registration::study::load_subject(
                &data,
                name,
                &[0.0, 45.0, 90.0],
            )
            .unwrap(),
        )
    })
    .as_ref()
}

#[test]
fn noise_free_views_give_the_pose_to_five_hundredths_of_a_millimetre_and_a_tenth_of_a_degree() {
    // The issue's acceptance: femur and tibia of lenhart2015 and DM, start within 5 mm / 5°,
    // at the squat's two ends (0° and 90°), error at the knee centre.
    let settings = FitSettings::default();
    for name in ["lenhart2015", "dm"] {
        let Some(s) = subject(name) else {
            return;
        };
        let femur = Model::new(&s.femur, &settings, 0.179363e-3);
        let tibia = Model::new(&s.tibia, &settings, 0.179363e-3);
        for (i, posture) in s.postures.iter().enumerate().filter(|(i, _)| *i != 1) {
            let (tf, tt) = scanner_poses(s, posture);
            for (bone, mesh, model, truth, knee) in [
                ("femur", &s.femur, &femur, tf, s.knee_in_femur_m),
                ("tibia", &s.tibia, &tibia, tt, s.knee_in_tibia_m),
            ] {
                let (t_mm, r_deg) = recover(mesh, model, &truth, &knee, 100 + i as u64);
                eprintln!("{name} {bone} {}: {t_mm:.4} mm {r_deg:.4}°", posture.label);
                assert!(
                    t_mm <= 0.05 && r_deg <= 0.1,
                    "{name} {bone} {}: {t_mm} mm {r_deg}°",
                    posture.label
                );
            }
        }
    }
}

#[test]
fn whole_bones_with_half_a_millimetre_of_shape_error_stay_within_half_a_millimetre_and_a_degree() {
    // DM's whole femur and tibia, 0.5 mm RMS smooth shape error (no rigid part, 40 mm
    // wavelength), three seeds at 45°: RMS over the seeds ≤ 0.5 mm and ≤ 1.2° (the issue's
    // target). lenhart2015's plateau-only tibia does not meet it (its rotation about the long
    // axis is barely seen by horizontal rays): the study reports it.
    let Some(s) = subject("dm") else {
        return;
    };
    let settings = FitSettings::default();
    let posture = &s.postures[1];
    let (tf, tt) = scanner_poses(s, posture);
    for (bone, mesh, truth, knee) in [
        ("femur", &s.femur, tf, s.knee_in_femur_m),
        ("tibia", &s.tibia, tt, s.knee_in_tibia_m),
    ] {
        let (mut st, mut sr) = (0.0, 0.0);
        let seeds = [1u64, 2, 3];
        for &seed in &seeds {
            let shaped = synthetic::perturb_shape(mesh, 0.0005, 0.040, 12, seed);
            let model = Model::new(&shaped, &settings, 0.179363e-3);
            let (t, r) = recover(mesh, &model, &truth, &knee, 200 + seed);
            st += t * t;
            sr += r * r;
        }
        let (t, r) = (
            (st / seeds.len() as f64).sqrt(),
            (sr / seeds.len() as f64).sqrt(),
        );
        eprintln!("dm {bone}, 0.5 mm shape error: RMS {t:.3} mm {r:.3}°");
        assert!(t <= 0.5 && r <= 1.2, "dm {bone}: {t} mm {r}°");
    }
}

#[test]
fn shape_error_has_the_asked_rms_and_no_rigid_part() {
    let mesh = super::meshes::icosphere(4, 0.03);
    let shaped = synthetic::perturb_shape(&mesh, 0.0005, 0.040, 12, 9);
    let areas = mesh.vertex_areas_m2();
    let total: f64 = areas.iter().sum();
    let disp: Vec<Vector3<f64>> = mesh
        .vertices_m
        .iter()
        .zip(&shaped.vertices_m)
        .map(|(a, b)| Vector3::from(*b) - Vector3::from(*a))
        .collect();
    let rms = (disp
        .iter()
        .zip(&areas)
        .map(|(d, a)| d.norm_squared() * a)
        .sum::<f64>()
        / total)
        .sqrt();
    assert!((rms - 0.0005).abs() < 1e-9, "{rms}");
    // The best rigid fit of the perturbed vertices onto the originals is (almost) the identity.
    let src: Vec<Vector3<f64>> = shaped
        .vertices_m
        .iter()
        .map(|v| Vector3::from(*v))
        .collect();
    let dst: Vec<Vector3<f64>> = mesh.vertices_m.iter().map(|v| Vector3::from(*v)).collect();
    let fit = crate::contact_points::registration::rigid::fit_points(
        &src,
        &dst,
        Some(&areas),
        false,
        "t",
    )
    .unwrap();
    assert!(
        fit.transform.translation_m.norm() < 2e-6,
        "{:?}",
        fit.transform.translation_m
    );
    assert!(fit.transform.rotation.angle() < 1e-4);
}

#[test]
fn a_box_is_found_by_biplane_fluoroscopy() {
    // Two pinhole cameras 60° apart, 1.2 m away, 0.3 mm pixels at the object: the same fit.
    let text = r#"
[[camera]]
name = "A"
columns = 1024
rows = 1024
fx-px = 4000.0
fy-px = 4000.0
cx-px = 512.0
cy-px = 512.0
rotation = [0.8660254037844387, 0.0, -0.5, 0.0, 1.0, 0.0, 0.5, 0.0, 0.8660254037844387]
translation-mm = [0.0, 0.0, 1200.0]

[[camera]]
name = "B"
columns = 1024
rows = 1024
fx-px = 4000.0
fy-px = 4000.0
cx-px = 512.0
cy-px = 512.0
rotation = [0.8660254037844387, 0.0, 0.5, 0.0, 1.0, 0.0, -0.5, 0.0, 0.8660254037844387]
translation-mm = [0.0, 0.0, 1200.0]
"#;
    let views = geometry::parse_geometry(text, "cameras.toml").unwrap();
    let mesh = box_mesh([-0.03, -0.05, -0.02], [0.02, 0.04, 0.035]);
    let truth = Translation3::new(0.004, -0.01, 0.006)
        * UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.4, 0.1));
    let targets = synthetic::render_targets(&mesh, &truth, &views, 100).unwrap();
    let fit_views: Vec<View<'_>> = views
        .iter()
        .zip(&targets)
        .map(|(camera, target)| View { camera, target })
        .collect();
    let settings = FitSettings::default();
    let pixel = views[0].nominal_pixel_m();
    assert!((pixel - 0.0003).abs() < 1e-9, "{pixel}");
    let model = Model::new(&mesh, &settings, pixel);
    let start = perturbed(
        &truth,
        model.full().centroid_m(),
        &(Vector3::new(0.0, 1.0, 1.0).normalize() * 5f64.to_radians()),
        &(Vector3::new(1.0, 0.0, -1.0).normalize() * 0.005),
    );
    let fit = register(&model, &fit_views, &start, &settings).unwrap();
    let c = Point3::from(model.full().centroid_m());
    let t_mm = (fit.pose * c - truth * c).norm() * 1e3;
    let r_deg = fit.pose.rotation.angle_to(&truth.rotation).to_degrees();
    // A quarter of a 0.3 mm pixel (the box's rounded corners, as in the EOS case).
    assert!(t_mm < 0.075 && r_deg < 0.05, "{t_mm} mm {r_deg}°");
    assert!(fit.conditioning.weak.is_empty());
    let _ = subjects::STUDY_FLEXION_DEG;
}
