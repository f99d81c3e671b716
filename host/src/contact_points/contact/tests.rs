use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::*;
use crate::contact_points::distance::{BruteForce, MeshDistance};
use crate::contact_points::pose::PoseFrame;
use crate::io::mesh::{LengthUnit, MeshError, TriMesh};

/// Flips every triangle whose right-hand normal does not point along `outward(centroid)`.
fn orient(mesh: &mut TriMesh, outward: impl Fn([f64; 3]) -> [f64; 3]) {
    let normals = mesh.triangle_normals();
    for (t, tri) in mesh.triangles.iter_mut().enumerate() {
        let [a, b, c] = tri.map(|i| mesh.vertices_m[i as usize]);
        let centroid = [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0);
        let o = outward(centroid);
        let dot: f64 = (0..3).map(|k| normals[t][k] * o[k]).sum();
        if dot < 0.0 {
            tri.swap(1, 2);
        }
    }
}

/// A closed UV sphere with its poles on the Y axis through `centre_m` (a vertex exactly at the
/// bottom), `n_lon` meridians and `n_lat` bands, normals out.
fn sphere(centre_m: [f64; 3], radius_m: f64, n_lon: u32, n_lat: u32) -> TriMesh {
    let [cx, cy, cz] = centre_m;
    let mut v = vec![[cx, cy - radius_m, cz]];
    for i in 1..n_lat {
        let phi = PI * f64::from(i) / f64::from(n_lat);
        let (rho, y) = (radius_m * phi.sin(), cy - radius_m * phi.cos());
        for j in 0..n_lon {
            let lambda = 2.0 * PI * f64::from(j) / f64::from(n_lon);
            v.push([cx + rho * lambda.cos(), y, cz + rho * lambda.sin()]);
        }
    }
    v.push([cx, cy + radius_m, cz]);
    let top = v.len() as u32 - 1;
    let ring = |i: u32, j: u32| 1 + (i - 1) * n_lon + j % n_lon;
    let mut t = Vec::new();
    for j in 0..n_lon {
        t.push([0, ring(1, j), ring(1, j + 1)]);
        t.push([top, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
        for i in 1..n_lat - 1 {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j + 1),
                ring(i + 1, j),
            );
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    let mut mesh = TriMesh::new(v, t);
    orient(&mut mesh, |p| [p[0] - cx, p[1] - cy, p[2] - cz]);
    mesh
}

/// A flat square grid at height `y_m`, centred on `(x_m, z_m)`, half-width `half_m`, spacing
/// `step_m` (a vertex at the centre), normals +Y.
fn grid(x_m: f64, y_m: f64, z_m: f64, half_m: f64, step_m: f64) -> TriMesh {
    let n = (half_m / step_m).round() as i64;
    let side = (2 * n + 1) as u32;
    let mut v = Vec::new();
    for i in -n..=n {
        for k in -n..=n {
            v.push([x_m + i as f64 * step_m, y_m, z_m + k as f64 * step_m]);
        }
    }
    let mut t = Vec::new();
    for i in 0..side - 1 {
        for k in 0..side - 1 {
            let a = i * side + k;
            t.push([a, a + 1, a + side + 1]);
            t.push([a, a + side + 1, a + side]);
        }
    }
    let mut mesh = TriMesh::new(v, t);
    orient(&mut mesh, |_| [0.0, 1.0, 0.0]);
    mesh
}

fn union(a: &TriMesh, b: &TriMesh) -> TriMesh {
    let offset = a.vertices_m.len() as u32;
    let mut m = a.clone();
    m.vertices_m.extend_from_slice(&b.vertices_m);
    m.triangles
        .extend(b.triangles.iter().map(|t| t.map(|i| i + offset)));
    m
}

/// The error of a result expected to fail (without `unwrap_err`, which would print a whole
/// model's BVH on success).
fn error<T>(result: Result<T, ContactError>) -> ContactError {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn pose(label: &str, femur_to_tibia: Isometry3<f64>) -> PoseFrame {
    PoseFrame {
        label: label.to_owned(),
        time: 0.0,
        femur_to_tibia,
        flexion_deg: 0.0,
    }
}

const R: f64 = 0.020;
const STEP: f64 = 0.0005;

/// Two spheres (femoral condyles) over two plane patches (plateaus) at y = 0 (medial, centred on
/// z = −20 mm) and y = 1 mm (lateral, z = +20 mm); each sphere's lowest point is given.
fn two_condyles(medial: [f64; 3], lateral: [f64; 3]) -> (TriMesh, TriMesh) {
    let femur = union(
        &sphere([medial[0], R + medial[1], medial[2]], R, 96, 64),
        &sphere([lateral[0], R + lateral[1], lateral[2]], R, 96, 64),
    );
    let tibia = union(
        &grid(0.0, 0.0, -0.020, 0.015, STEP),
        &grid(0.0, 0.001, 0.020, 0.015, STEP),
    );
    (femur, tibia)
}

fn mm(v: [f64; 3]) -> [f64; 3] {
    v.map(|x| x * 1e3)
}

#[test]
fn two_spheres_over_two_planes_give_each_contact_under_its_sphere_and_the_exact_gap() {
    // Medial sphere exactly above a grid vertex (gap 2 mm), lateral one 0.37 mm off the grid in
    // x and 0.21 mm in z (gap 3 mm above its plane at y = 1 mm).
    let (femur, tibia) = two_condyles([0.0, 0.002, -0.020], [0.00037, 0.004, 0.02021]);
    for weighting in [
        Weighting::Inverse,
        Weighting::InverseSquare,
        Weighting::Linear,
    ] {
        for proximity in [Proximity::Relative, Proximity::Threshold] {
            let config = ContactConfig {
                weighting,
                proximity,
                ..ContactConfig::default()
            };
            let model = ContactModel::new(&femur, &tibia, &config).unwrap();
            let c = model.frame(&pose("rest", Isometry3::identity())).unwrap();
            let (m, l) = (&c.medial, &c.lateral);
            // The sphere's pole is a mesh vertex right above a grid vertex: exact distance.
            assert!(
                (m.min_distance_m - 0.002).abs() < 1e-12,
                "{weighting:?} {proximity:?}: medial min {} mm",
                m.min_distance_m * 1e3
            );
            // Off-grid: the nearest grid vertex is ≤ 0.25 mm (x) and 0.21 mm (z) off the pole,
            // where sphere and its facets (sag R(1 − cos(π/64)) ≈ 0.024 mm) rise < 0.03 mm.
            assert!(
                (l.min_distance_m - 0.003).abs() < 3e-5,
                "lateral min {} mm",
                l.min_distance_m * 1e3
            );
            assert!(!m.penetration && !l.penetration);
            let expected = [([0.0, 0.0, -0.020], m), ([0.00037, 0.001, 0.02021], l)];
            for (want, got) in expected {
                for k in 0..3 {
                    assert!(
                        (got.tibia_m[k] - want[k]).abs() < 5e-5,
                        "{weighting:?} {proximity:?}: contact {:?} mm, expected {:?} mm",
                        mm(got.tibia_m),
                        mm(want)
                    );
                }
                // Identity pose: the femoral point is the same point.
                let moved = (Vector3::from(got.femur_m) - Vector3::from(got.tibia_m)).norm();
                assert!(moved < 1e-15, "{moved}");
                assert!(got.vertices > 10 && got.area_m2 > 0.0);
            }
        }
    }
}

#[test]
fn proximity_area_matches_the_disc_the_relative_bound_cuts() {
    // Gap g, bound g + δ: the plane points within d ≤ g + δ of the sphere form a disc of radius
    // ρ with sqrt(ρ² + (R + g)²) − R = g + δ.
    let (femur, tibia) = two_condyles([0.0, 0.002, -0.020], [0.0, 0.002, 0.020]);
    let config = ContactConfig::default();
    let model = ContactModel::new(&femur, &tibia, &config).unwrap();
    let c = model.frame(&pose("rest", Isometry3::identity())).unwrap();
    let (g, delta) = (0.002, config.relative_m);
    let rho2 = (R + g + delta).powi(2) - (R + g).powi(2);
    let disc_m2 = PI * rho2;
    // The region's vertex areas approximate the disc to about one grid step around its rim.
    let rim_m2 = 2.0 * PI * rho2.sqrt() * STEP;
    for k in [c.medial, c.lateral] {
        assert!(
            (k.area_m2 - disc_m2).abs() < rim_m2,
            "area {} mm², disc {} mm²",
            k.area_m2 * 1e6,
            disc_m2 * 1e6
        );
    }
}

#[test]
fn penetration_is_flagged_with_finite_weights_and_a_centred_contact() {
    // The medial sphere dips 0.5 mm into its plane (y = 0), the lateral one 1 mm into its own
    // (y = 1 mm).
    let (femur, tibia) = two_condyles([0.0, -0.0005, -0.020], [0.0, 0.0, 0.020]);
    for weighting in [
        Weighting::Inverse,
        Weighting::InverseSquare,
        Weighting::Linear,
    ] {
        let config = ContactConfig {
            weighting,
            ..ContactConfig::default()
        };
        let model = ContactModel::new(&femur, &tibia, &config).unwrap();
        let c = model.frame(&pose("deep", Isometry3::identity())).unwrap();
        assert!(c.medial.penetration && c.lateral.penetration);
        // Inside, the nearest facets are the pole's fan, tilted by α with tan α =
        // tan(π/128)/cos(π/96) (half a band, towards a ring edge's midpoint): a depth h reads
        // h·cos α, 0.03 % short.
        let alpha = ((PI / 128.0).tan() / (PI / 96.0).cos()).atan();
        let short = 1.0 - alpha.cos();
        for (d, h) in [
            (c.medial.min_distance_m, 0.0005),
            (c.lateral.min_distance_m, 0.001),
        ] {
            assert!(
                d < 0.0 && (-d - h).abs() <= h * short + 1e-12,
                "{d} vs −{h}"
            );
        }
        for (k, z) in [(c.medial, -0.020), (c.lateral, 0.020)] {
            assert!(k.tibia_m.iter().all(|v| v.is_finite()));
            assert!(k.tibia_m[0].abs() < 5e-5 && (k.tibia_m[2] - z).abs() < 5e-5);
        }
    }
}

/// Issue 18 item 3: penetration deeper than `max-distance-m` (10 mm) is reported at its true
/// depth, 15 mm here, not clamped to −10 mm.
#[test]
fn penetration_deeper_than_the_search_bound_is_reported_at_its_depth() {
    let (femur, tibia) = two_condyles([0.0, -0.015, -0.020], [0.0, 0.0, 0.020]);
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let c = model.frame(&pose("deep", Isometry3::identity())).unwrap();
    let d = c.medial.min_distance_m;
    assert!(c.medial.penetration);
    // Within the sphere's faceting (sag R(1 − cos(π/96)) ≈ 0.011 mm).
    assert!((d + 0.015).abs() < 5e-5, "{d} m, not −0.015 m");
    assert!(c.medial.tibia_m[0].abs() < 5e-5 && (c.medial.tibia_m[2] + 0.020).abs() < 5e-5);
}

#[test]
fn rigidly_moving_the_femur_and_its_pose_together_changes_nothing() {
    let (femur, tibia) = two_condyles([0.0003, 0.0015, -0.0198], [-0.0004, 0.0025, 0.0203]);
    let config = ContactConfig::default();
    let base = ContactModel::new(&femur, &tibia, &config).unwrap();
    let pose_a = Isometry3::from_parts(
        Translation3::new(0.0002, -0.0001, 0.0003),
        UnitQuaternion::from_euler_angles(0.01, -0.02, 0.03),
    );
    let a = base.frame(&pose("a", pose_a)).unwrap();
    // Express the femur in another frame G (p' = G p): the pose becomes pose_a · G⁻¹.
    let g = Isometry3::from_parts(
        Translation3::new(0.1, -0.05, 0.02),
        UnitQuaternion::from_euler_angles(0.4, 1.1, -0.7),
    );
    let mut moved = femur.clone();
    for v in &mut moved.vertices_m {
        let p = g * nalgebra::Point3::from(*v);
        *v = [p.x, p.y, p.z];
    }
    let model = ContactModel::new(&moved, &tibia, &config).unwrap();
    let b = model.frame(&pose("b", pose_a * g.inverse())).unwrap();
    for (ka, kb) in [(a.medial, b.medial), (a.lateral, b.lateral)] {
        let femur_in_g = g * nalgebra::Point3::from(ka.femur_m);
        for k in 0..3 {
            assert!((ka.tibia_m[k] - kb.tibia_m[k]).abs() < 1e-9);
            assert!((femur_in_g[k] - kb.femur_m[k]).abs() < 1e-9);
        }
        assert!((ka.min_distance_m - kb.min_distance_m).abs() < 1e-9);
        assert_eq!(ka.vertices, kb.vertices);
    }
}

#[test]
fn femoral_point_is_the_tibial_point_seen_through_the_pose() {
    let (femur, tibia) = two_condyles([0.0, 0.002, -0.020], [0.0, 0.003, 0.020]);
    // Lift the femur 1 mm and slide it 2 mm anteriorly: contact follows in the tibia frame, and
    // the femoral point stays under each sphere's centre in the femur frame.
    let shift = Isometry3::translation(0.002, 0.001, 0.0);
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let c = model.frame(&pose("shifted", shift)).unwrap();
    for (k, z) in [(c.medial, -0.020), (c.lateral, 0.020)] {
        assert!((k.tibia_m[0] - 0.002).abs() < 5e-5 && (k.tibia_m[2] - z).abs() < 5e-5);
        let back = shift * nalgebra::Point3::from(k.femur_m);
        assert!((back.coords - Vector3::from(k.tibia_m)).norm() < 1e-12);
        assert!(k.femur_m[0].abs() < 5e-5);
    }
    assert!((c.medial.min_distance_m - 0.003).abs() < 1e-12);
}

#[test]
fn minimum_distance_agrees_with_a_brute_force_search() {
    let (femur, tibia) = two_condyles([0.00021, 0.0017, -0.0199], [-0.00013, 0.0031, 0.0202]);
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let c = model.frame(&pose("rest", Isometry3::identity())).unwrap();
    let oracle = BruteForce::new(&femur);
    for (k, side) in [(c.medial, -1.0), (c.lateral, 1.0)] {
        let best = tibia
            .vertices_m
            .iter()
            .filter(|p| {
                p[2] * side > 0.0 && p[0].abs() < 0.004 && (p[2].abs() - 0.02).abs() < 0.004
            })
            .map(|p| oracle.closest(*p).unwrap().signed_distance_m)
            .fold(f64::INFINITY, f64::min);
        assert!(
            (best - k.min_distance_m).abs() < 1e-12,
            "brute force {best}, model {}",
            k.min_distance_m
        );
    }
}

/// Issue 21: the BVH with its hints (a vertex's neighbour in the frame, its own answer in the
/// last frame) gives exactly, to the last bit, what the brute-force oracle gives: gap, contact,
/// penetration and penetration deeper than the search bound, with poses that move between
/// frames so the hints are stale.
#[test]
fn the_bvh_with_hints_reproduces_the_brute_force_frames_exactly() {
    for (medial, lateral) in [
        ([0.00021, 0.0017, -0.0199], [-0.00013, 0.0031, 0.0202]),
        ([0.0, -0.0005, -0.020], [0.0, 0.0, 0.020]),
        ([0.0, -0.015, -0.020], [0.0, 0.0, 0.020]),
    ] {
        let (femur, tibia) = two_condyles(medial, lateral);
        let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
        let oracle = BruteForce::new(&femur);
        let mut warm = WarmStart::default();
        for i in 0..6 {
            let t = f64::from(i);
            let femur_to_tibia = Isometry3::from_parts(
                Translation3::new(0.0004 * t, -0.0003 * t, 0.0002 * t),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.01, 0.03, -0.02) * t),
            );
            let p = pose(&format!("{i}"), femur_to_tibia);
            let exact = model
                .frame_with(&p, &oracle, &mut WarmStart::default())
                .ok();
            assert!(exact.is_some() || i > 0, "the rest pose has contact");
            assert_eq!(model.frame(&p).ok(), exact, "frame {i}, cold");
            assert_eq!(
                model.frame_warm(&p, &mut warm).ok(),
                exact,
                "frame {i}, warm"
            );
        }
    }
}

#[test]
fn a_compartment_out_of_reach_is_an_error_naming_frame_and_side() {
    // One condyle only, over the medial plateau: the lateral plateau is > 13 mm from it.
    let femur = sphere([0.0, R + 0.002, -0.020], R, 48, 32);
    let tibia = union(
        &grid(0.0, 0.0, -0.020, 0.015, 0.001),
        &grid(0.0, 0.0, 0.020, 0.015, 0.001),
    );
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let err = error(model.frame(&pose("posture 3", Isometry3::identity())));
    assert!(
        matches!(
            &err,
            ContactError::EmptyCompartment { frame, compartment: Compartment::Lateral, closest_m: Some(d), .. }
                if frame == "posture 3" && *d > 0.013
        ),
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.contains("posture 3") && text.contains("lateral"),
        "{text}"
    );
    // Moving the femur away empties the medial side first.
    let err = error(model.frame(&pose("apart", Isometry3::translation(0.0, 0.05, 0.0))));
    assert!(matches!(
        err,
        ContactError::EmptyCompartment {
            compartment: Compartment::Medial,
            ..
        }
    ));
}

#[test]
fn a_nan_pose_is_an_error_not_nan_contact_points() {
    let (femur, tibia) = two_condyles([0.0, 0.002, -0.020], [0.0, 0.002, 0.020]);
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let bad = Isometry3::translation(f64::NAN, 0.0, 0.0);
    let err = error(model.frame(&pose("17", bad)));
    assert!(matches!(&err, ContactError::NonFinitePose { frame } if frame == "17"));
    let mut nan_flexion = pose("18", Isometry3::identity());
    nan_flexion.flexion_deg = f64::NAN;
    assert!(matches!(
        model.frame(&nan_flexion),
        Err(ContactError::NonFinitePose { .. })
    ));
}

#[test]
fn empty_and_non_manifold_meshes_are_rejected_naming_the_bone() {
    let (femur, tibia) = two_condyles([0.0, 0.002, -0.020], [0.0, 0.002, 0.020]);
    let config = ContactConfig::default();
    let err = error(ContactModel::new(&TriMesh::default(), &tibia, &config));
    assert!(matches!(
        err,
        ContactError::Mesh {
            bone: Bone::Femur,
            source: MeshError::Empty { .. }
        }
    ));
    // A third triangle on the diagonal that the grid's first two triangles share makes it
    // non-manifold.
    let mut bad = tibia.clone();
    let (t0, t1) = (bad.triangles[0], bad.triangles[1]);
    let shared: Vec<u32> = t0.into_iter().filter(|i| t1.contains(i)).collect();
    assert_eq!(shared.len(), 2);
    bad.vertices_m.push([0.0, -0.01, -0.02]);
    bad.triangles
        .push([shared[0], shared[1], bad.vertices_m.len() as u32 - 1]);
    let err = error(ContactModel::new(&femur, &bad, &config));
    assert!(
        matches!(
            err,
            ContactError::Mesh {
                bone: Bone::Tibia,
                source: MeshError::NonManifold { .. }
            }
        ),
        "{err}"
    );
    assert!(err.to_string().starts_with("tibia mesh:"), "{err}");
}

#[test]
fn a_tibia_without_upward_faces_has_no_articular_region() {
    let (femur, tibia) = two_condyles([0.0, 0.002, -0.020], [0.0, 0.002, 0.020]);
    let mut upside_down = tibia;
    for t in &mut upside_down.triangles {
        t.swap(1, 2);
    }
    let err = error(ContactModel::new(
        &femur,
        &upside_down,
        &ContactConfig::default(),
    ));
    assert!(
        matches!(err, ContactError::NoArticularVertices { .. }),
        "{err}"
    );
}

#[test]
fn eminence_band_removes_the_vertices_near_the_midline() {
    let (femur, _) = two_condyles([0.0, 0.002, -0.020], [0.0, 0.002, 0.020]);
    let tibia = grid(0.0, 0.0, 0.0, 0.030, 0.001);
    let all = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let banded = ContactConfig {
        eminence_band_m: 0.0045,
        ..ContactConfig::default()
    };
    let some = ContactModel::new(&femur, &tibia, &banded).unwrap();
    // 61 rows of x; z = −30..−1 mm is medial (30 columns), the band drops z = −4..−1 mm (4).
    assert_eq!(all.articular_vertices(Compartment::Medial), 61 * 30);
    assert_eq!(some.articular_vertices(Compartment::Medial), 61 * 26);
    assert_eq!(some.articular_vertices(Compartment::Lateral), 61 * 26);
}

#[test]
fn the_documented_example_config_parses_to_the_defaults() {
    let doc = include_str!("config.rs");
    let example: String = doc
        .lines()
        .skip_while(|l| !l.starts_with("//! ```toml"))
        .skip(1)
        .take_while(|l| !l.starts_with("//! ```"))
        .map(|l| l.trim_start_matches("//!").trim_start())
        .collect::<Vec<_>>()
        .join("\n");
    assert!(example.contains("weighting"), "{example}");
    let parsed = ContactConfig::from_toml_str(&example, Path::new("doc.toml")).unwrap();
    assert_eq!(parsed, ContactConfig::default());
    let empty = ContactConfig::from_toml_str("", Path::new("empty.toml")).unwrap();
    assert_eq!(empty, ContactConfig::default());
}

use std::path::Path;

#[test]
fn config_errors_name_the_file_and_the_key() {
    let err =
        ContactConfig::from_toml_str("treshold-m = 0.004\n", Path::new("c.toml")).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("c.toml") && text.contains("treshold-m"),
        "{text}"
    );
    let err =
        ContactConfig::from_toml_str("relative-m = -0.001\n", Path::new("c.toml")).unwrap_err();
    assert!(
        matches!(
            &err,
            ContactError::InvalidConfig {
                field: "relative-m",
                ..
            }
        ),
        "{err}"
    );
    let err = ContactConfig::from_toml_str(
        "proximity = \"threshold\"\nthreshold-m = 0.02\n",
        Path::new("c.toml"),
    )
    .unwrap_err();
    assert!(
        matches!(
            &err,
            ContactError::InvalidConfig {
                field: "threshold-m",
                ..
            }
        ),
        "{err}"
    );
    let err = ContactConfig::from_toml_str("weighting = \"gaussian\"\n", Path::new("c.toml"))
        .unwrap_err();
    assert!(err.to_string().contains("gaussian"), "{err}");
    let err = ContactConfig::read(Path::new("/nonexistent/contact.toml")).unwrap_err();
    assert!(
        err.to_string().contains("/nonexistent/contact.toml"),
        "{err}"
    );
}

// ---- real data -------------------------------------------------------------------------------

fn read(path: &Path) -> TriMesh {
    crate::io::stl::read_mesh(path, LengthUnit::Metre).unwrap()
}

/// Runs the DM fluoroscopic cycle (all 101 frames).
pub(crate) fn dm_frames(config: &ContactConfig) -> Option<Vec<FrameContact>> {
    let femur = crate::io::data::require("contact", "gc6-dm/Femoral_Component_contact.stl")?;
    let tibia = crate::io::data::require("contact", "gc6-dm/Tibial_Insert_contact.stl")?;
    let poses = crate::io::data::require("contact", "gc6-dm/Fluoroscopic_Gait_Data.sto")?;
    let seq = crate::contact_points::pose::read_poses(&poses, None).unwrap();
    assert_eq!(seq.frames.len(), 101);
    // The implant frames have X posterior and Z medial: turn everything into genu's.
    let (femur, tibia, seq) = in_genu_frames(&read(&femur), &read(&tibia), &seq);
    let model = ContactModel::new(&femur, &tibia, config).unwrap();
    Some(seq.frames.iter().map(|p| model.frame(p).unwrap()).collect())
}

#[test]
fn dm_fluoroscopic_gait_contacts_sit_in_their_compartments_and_touch() {
    let Some(frames) = dm_frames(&ContactConfig::default()) else {
        return;
    };
    let summary = table::summarise(&frames).unwrap();
    eprintln!("DM, default config: {summary:#?}");
    for f in &frames {
        let (m, l) = (&f.medial, &f.lateral);
        // Published for this implant and pose set: medial 21–29 mm, lateral 17–28 mm from the
        // midline; the poses carry up to about 1 mm of apparent gap or penetration.
        assert!(
            (-0.029..=-0.017).contains(&m.tibia_m[2]),
            "frame {}: medial z {} mm",
            f.label,
            m.tibia_m[2] * 1e3
        );
        assert!(
            (0.017..=0.029).contains(&l.tibia_m[2]),
            "frame {}: lateral z {} mm",
            f.label,
            l.tibia_m[2] * 1e3
        );
        for k in [m, l] {
            assert!(
                k.min_distance_m.abs() <= 0.0015,
                "frame {}: min distance {} mm",
                f.label,
                k.min_distance_m * 1e3
            );
        }
    }
}

/// Issue 21 on the real implant: the gait cycle frame by frame equals the cycle carried warm
/// (each frame from the last one's answers), exactly; and mid-stance equals the brute-force
/// oracle exactly (one frame: the oracle takes about a second).
#[test]
fn dm_frames_are_the_same_warm_cold_and_by_brute_force() {
    let (Some(f), Some(t), Some(p)) = (
        crate::io::data::require("contact", "gc6-dm/Femoral_Component_contact.stl"),
        crate::io::data::require("contact", "gc6-dm/Tibial_Insert_contact.stl"),
        crate::io::data::require("contact", "gc6-dm/Fluoroscopic_Gait_Data.sto"),
    ) else {
        return;
    };
    let seq = crate::contact_points::pose::read_poses(&p, None).unwrap();
    let (femur, tibia, seq) = in_genu_frames(&read(&f), &read(&t), &seq);
    let model = ContactModel::new(&femur, &tibia, &ContactConfig::default()).unwrap();
    let mut warm = WarmStart::default();
    for p in &seq.frames {
        assert_eq!(
            model.frame_warm(p, &mut warm).unwrap(),
            model.frame(p).unwrap(),
            "frame {}",
            p.label
        );
    }
    let oracle = BruteForce::new(&femur);
    let mid = &seq.frames[50];
    assert_eq!(
        model
            .frame_with(mid, &oracle, &mut WarmStart::default())
            .unwrap(),
        model.frame(mid).unwrap()
    );
}

#[test]
fn dm_contact_is_robust_to_the_proximity_choices() {
    let Some(base) = dm_frames(&ContactConfig::default()) else {
        return;
    };
    let threshold = ContactConfig {
        proximity: Proximity::Threshold,
        ..ContactConfig::default()
    };
    let Some(other) = dm_frames(&threshold) else {
        return;
    };
    // The minimum distance does not depend on the region; the centre moves with it (report).
    let mut worst = [0.0f64; 2];
    for (a, b) in base.iter().zip(&other) {
        for (s, c) in Compartment::ALL.into_iter().enumerate() {
            let (ka, kb) = (a.compartment(c), b.compartment(c));
            assert!((ka.min_distance_m - kb.min_distance_m).abs() < 1e-12);
            let shift = (Vector3::from(ka.tibia_m) - Vector3::from(kb.tibia_m)).norm();
            worst[s] = worst[s].max(shift);
        }
    }
    eprintln!(
        "DM: relative 2 mm vs threshold 5 mm: largest contact-point shift medial {:.2} mm, lateral {:.2} mm",
        worst[0] * 1e3,
        worst[1] * 1e3
    );
    assert!(worst[0] < 0.005 && worst[1] < 0.005, "{worst:?}");
}

#[test]
fn lenhart2015_walking_keeps_a_cartilage_gap_in_both_compartments() {
    let Some(femur) = crate::io::data::require(
        "contact",
        "lenhart2015/lenhart2015-R-femur-subchondral-bone.stl",
    ) else {
        return;
    };
    let Some(tibia) = crate::io::data::require(
        "contact",
        "lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl",
    ) else {
        return;
    };
    let Some(poses) =
        crate::io::data::require("contact", "lenhart2015/input_coordinate_values.sto")
    else {
        return;
    };
    let Some(osim) = crate::io::data::require("contact", "lenhart2015/visualize_kinematics.osim")
    else {
        return;
    };
    let seq = crate::contact_points::pose::read_poses(&poses, Some(&osim)).unwrap();
    assert_eq!(seq.frames.len(), 112);
    // OpenSim body frames femur_distal_r and tibia_proximal_r: already X anterior, Y proximal,
    // Z lateral (to_genu is the identity).
    assert_eq!(seq.to_genu, Isometry3::identity());
    let model = ContactModel::new(&read(&femur), &read(&tibia), &ContactConfig::default()).unwrap();
    let frames: Vec<FrameContact> = seq.frames.iter().map(|p| model.frame(p).unwrap()).collect();
    let summary = table::summarise(&frames).unwrap();
    eprintln!("lenhart2015: {summary:#?}");
    for f in &frames {
        for (c, k) in [("medial", &f.medial), ("lateral", &f.lateral)] {
            assert!(
                (0.0005..=0.005).contains(&k.min_distance_m),
                "frame {}: {c} min gap {} mm",
                f.label,
                k.min_distance_m * 1e3
            );
        }
        assert!(f.medial.tibia_m[2] < 0.0 && f.lateral.tibia_m[2] > 0.0);
    }
}

/// A left knee is the right knee's mirror image (genu's frames keep Z to the right): its
/// medial condyle is at z > 0. [`mirrored`] turns it into a right knee's frame, where the
/// contact points come out with the compartments named as the right knee's (to rounding of
/// the pose's rotation), and mirroring twice gives the meshes back.
#[test]
fn a_left_knee_mirrored_names_its_compartments_like_the_right() {
    // Right knee: medial condyle 2 mm above its plateau at z = −20 mm, lateral 3 mm at +20 mm.
    let (femur, tibia) = two_condyles([0.0, 0.002, -0.020], [0.0, 0.004, 0.020]);
    let poses = PoseSequence {
        source: "synthetic".into(),
        format: crate::contact_points::pose::PoseFormat::Csv,
        to_genu: Isometry3::identity(),
        frames: vec![pose(
            "0",
            Isometry3::from_parts(
                Translation3::new(0.001, 0.0, 0.0005),
                UnitQuaternion::from_euler_angles(0.01, 0.02, 0.0),
            ),
        )],
    };
    let config = ContactConfig::default();
    let right = ContactModel::new(&femur, &tibia, &config)
        .unwrap()
        .frame(&poses.frames[0])
        .unwrap();
    // The left knee, in genu's frames: everything mirrored through z = 0.
    let (lf, lt, lp) = mirrored(&femur, &tibia, &poses);
    assert!(
        lt.vertices_m
            .iter()
            .zip(&tibia.vertices_m)
            .all(|(a, b)| a[2].to_bits() == (-b[2]).to_bits())
    );
    let (rf, rt, rp) = mirrored(&lf, &lt, &lp);
    assert_eq!((&rf, &rt), (&femur, &tibia));
    let left = ContactModel::new(&rf, &rt, &config)
        .unwrap()
        .frame(&rp.frames[0])
        .unwrap();
    for (l, r) in [
        (&left.medial, &right.medial),
        (&left.lateral, &right.lateral),
    ] {
        for k in 0..3 {
            assert!((l.tibia_m[k] - r.tibia_m[k]).abs() < 1e-9, "{l:?} vs {r:?}");
        }
        assert!((l.min_distance_m - r.min_distance_m).abs() < 1e-12);
        assert_eq!(l.vertices, r.vertices);
    }
    assert!(right.medial.tibia_m[2] < 0.0 && right.lateral.tibia_m[2] > 0.0);
    // Flexion is kept.
    assert!((lp.frames[0].flexion_deg - poses.frames[0].flexion_deg).abs() < 1e-15);
}
