use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::*;
use crate::contact_points::contact::{
    CompartmentContact, ContactConfig, ContactModel, FrameContact, table,
};
use crate::contact_points::pose::PoseFrame;
use crate::io::mesh::LengthUnit;

fn point(x_mm: f64, z_mm: f64, d_mm: f64) -> CompartmentContact {
    CompartmentContact {
        tibia_m: [x_mm * 1e-3, 0.0, z_mm * 1e-3],
        femur_m: [0.0; 3],
        min_distance_m: d_mm * 1e-3,
        penetration: d_mm < 0.0,
        area_m2: 1e-4,
        vertices: 5,
    }
}

fn frame(label: &str, x_mm: f64, dz_mm: f64, d_mm: f64) -> FrameContact {
    FrameContact {
        label: label.to_owned(),
        flexion_deg: 10.0,
        medial: point(x_mm, -20.0 + dz_mm, d_mm),
        lateral: point(x_mm, 20.0 + dz_mm, -d_mm),
    }
}

#[test]
fn shifts_are_b_minus_a_matched_by_label_whatever_the_order() {
    let a = vec![
        frame("squat00", 1.0, 0.0, 1.0),
        frame("squat30", -2.0, 0.0, 2.0),
    ];
    // B lists the postures the other way round.
    let b = vec![
        frame("squat30", -3.0, 0.5, 2.5),
        frame("squat00", 1.5, -0.25, 0.5),
    ];
    let c = compare(&a, &b, "free", "brace").unwrap();
    assert_eq!(c.postures.len(), 2);
    let p0 = &c.postures[0];
    assert_eq!(p0.label, "squat00");
    assert!((p0.medial.dx_mm - 0.5).abs() < 1e-9);
    assert!((p0.medial.dz_mm + 0.25).abs() < 1e-9);
    assert!((p0.medial.min_distance_change_mm + 0.5).abs() < 1e-9);
    assert!((p0.lateral.min_distance_change_mm - 0.5).abs() < 1e-9);
    let p1 = &c.postures[1];
    assert!((p1.lateral.dx_mm + 1.0).abs() < 1e-9 && (p1.lateral.dz_mm - 0.5).abs() < 1e-9);
    let mean = c.mean(Compartment::Medial);
    assert!((mean.dz_mm - 0.125).abs() < 1e-9);

    let mut csv = Vec::new();
    c.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), CSV_HEADER.join(","));
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("squat00,10.000000,10.000000,0.500000,-0.250000,")
    );
    let shown = c.to_string();
    assert!(shown.contains("B = brace") && shown.contains("squat30") && shown.contains("mean"));
}

#[test]
fn unmatched_duplicated_or_empty_conditions_are_errors_naming_the_condition() {
    let a = vec![frame("p1", 0.0, 0.0, 1.0), frame("p2", 0.0, 0.0, 1.0)];
    let b = vec![frame("p1", 0.0, 0.0, 1.0)];
    let err = compare(&a, &b, "a.csv", "b.csv").unwrap_err();
    assert!(
        matches!(&err, CompareError::Missing { label, missing_in, .. } if label == "p2" && missing_in == "b.csv"),
        "{err}"
    );
    let err = compare(&b, &a, "a.csv", "b.csv").unwrap_err();
    assert!(
        matches!(&err, CompareError::Missing { missing_in, .. } if missing_in == "a.csv"),
        "{err}"
    );
    let twice = vec![frame("p1", 0.0, 0.0, 1.0), frame("p1", 1.0, 0.0, 1.0)];
    let err = compare(&twice, &b, "a.csv", "b.csv").unwrap_err();
    assert!(matches!(err, CompareError::Duplicate { .. }), "{err}");
    let err = compare(&[], &b, "a.csv", "b.csv").unwrap_err();
    assert!(err.to_string().contains("a.csv"), "{err}");
}

#[test]
fn a_file_that_is_not_a_contact_csv_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.csv");
    table::write_csv_file(&good, &[frame("p1", 0.0, 0.0, 1.0)]).unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time,x\n0,1\n").unwrap();
    let err = compare_files(&good, &bad).unwrap_err();
    assert!(err.to_string().contains("bad.csv"), "{err}");
    // The round trip through the CSV keeps the numbers (6 decimals of mm).
    let c = compare_files(&good, &good).unwrap();
    assert!(c.postures[0].medial.dx_mm.abs() < 1e-12);
}

/// The femur rotated by `angle_rad` about the tibial X (anterior) axis through `pivot_m`
/// (tibia frame), applied after the pose: `V · femur_to_tibia`.
fn tilted(pose: &PoseFrame, pivot_m: [f64; 3], angle_rad: f64) -> PoseFrame {
    let pivot = Vector3::from(pivot_m);
    let v = Translation3::from(pivot)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle_rad)
        * Translation3::from(-pivot);
    let femur_to_tibia: Isometry3<f64> = v * pose.femur_to_tibia;
    PoseFrame {
        femur_to_tibia,
        flexion_deg: crate::contact_points::pose::flexion_deg(&femur_to_tibia),
        ..pose.clone()
    }
}

fn fixture(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(relative)
}

#[test]
fn a_synthetic_valgus_brace_opens_the_medial_compartment_and_closes_the_lateral_one() {
    let femur = crate::data_or_skip!("lenhart2015/lenhart2015-R-femur-subchondral-bone.stl");
    let tibia = crate::data_or_skip!("lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl");
    let femur = crate::io::stl::read_mesh(&femur, LengthUnit::Metre).unwrap();
    let tibia = crate::io::stl::read_mesh(&tibia, LengthUnit::Metre).unwrap();
    // genu's own squat set (OpenSim body frames: genu's convention already).
    let squat = crate::contact_points::pose::read_poses(
        &fixture(crate::contact_points::pose::squat::SQUAT_FIXTURE),
        None,
    )
    .unwrap();
    assert_eq!(squat.frames.len(), 5);
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let free: Vec<FrameContact> = squat
        .frames
        .iter()
        .map(|p| model.frame(p).unwrap())
        .collect();
    // The brace: 2° of valgus, the femur turned about the tibial AP axis through the midpoint of
    // the two contact points (so the knee pivots between its compartments): the medial condyle
    // lifts by about 20 mm × 2° ≈ 0.7 mm, the lateral one sinks as much.
    let angle = 2f64.to_radians();
    let braced: Vec<FrameContact> = squat
        .frames
        .iter()
        .zip(&free)
        .map(|(p, f)| {
            let mid = (Point3::from(f.medial.tibia_m).coords
                + Point3::from(f.lateral.tibia_m).coords)
                / 2.0;
            model.frame(&tilted(p, mid.into(), angle)).unwrap()
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("free.csv"), dir.path().join("brace.csv"));
    table::write_csv_file(&a, &free).unwrap();
    table::write_csv_file(&b, &braced).unwrap();
    let c = compare_files(&a, &b).unwrap();
    eprintln!("{c}");
    // Each condyle sits about 20 mm from the pivot: its gap changes by up to 20 mm × 2° ≈ 0.7 mm
    // (less where its closest point is nearer the pivot), medial opening, lateral closing. The
    // femur turns about an axis below the condyles' centres of curvature, which therefore move
    // laterally: both contact points shift laterally (dz > 0), as a valgus correction should.
    for p in &c.postures {
        let (m, l) = (p.medial, p.lateral);
        assert!(
            m.min_distance_change_mm > 0.0 && m.min_distance_change_mm < 1.5,
            "{}: medial gap change {} mm",
            p.label,
            m.min_distance_change_mm
        );
        assert!(
            l.min_distance_change_mm < 0.0 && l.min_distance_change_mm > -1.5,
            "{}: lateral gap change {} mm",
            p.label,
            l.min_distance_change_mm
        );
        assert!(
            m.dz_mm > 0.0 && l.dz_mm > 0.0,
            "{}: dz {} / {} mm",
            p.label,
            m.dz_mm,
            l.dz_mm
        );
        // The tilt is about the tibial AP axis, not the femoral flexion axis: the Z-X-Y flexion
        // moves by a fraction of the tilt only (0.1–0.3° here).
        assert!((p.flexion_a_deg - p.flexion_b_deg).abs() < 0.5);
    }
}
