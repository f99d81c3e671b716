//! 3D–3D: point-to-plane ICP on analytic shapes (degeneracy) and on DM's implant.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::meshes::{box_mesh, cylinder, icosphere};
use crate::contact_points::registration::icp::{IcpSettings, IcpTarget, icp};
use crate::io::mesh::TriMesh;

fn moved(mesh: &TriMesh, pose: &Isometry3<f64>) -> TriMesh {
    crate::contact_points::pose::transform_mesh(mesh, pose)
}

/// A 5 mm / 5° offset about the mesh's centroid.
fn offset(mesh: &TriMesh) -> Isometry3<f64> {
    let n = mesh.vertices_m.len() as f64;
    let c = mesh
        .vertices_m
        .iter()
        .fold(Vector3::zeros(), |s, v| s + Vector3::from(*v))
        / n;
    Translation3::from(c + Vector3::new(0.003, -0.004, 0.0))
        * UnitQuaternion::from_scaled_axis(
            Vector3::new(1.0, 1.0, -1.0).normalize() * 5f64.to_radians(),
        )
        * Translation3::from(-c)
}

#[test]
fn icp_flags_the_motions_a_symmetric_shape_leaves_free() {
    // Sphere: three rotations; capped cylinder: the spin about its axis; box: none.
    for (name, mesh, weak) in [
        ("sphere", icosphere(4, 0.02), 3),
        ("cylinder", cylinder(0.015, 0.06, 256), 1),
        (
            "box",
            box_mesh([-0.02, -0.03, -0.01], [0.02, 0.03, 0.025]),
            0,
        ),
    ] {
        let target = IcpTarget::new(&mesh, name).unwrap();
        let start = offset(&mesh).inverse();
        let result = icp(
            &mesh,
            &target,
            &start,
            &IcpSettings {
                trim_fraction: 1.0,
                ..IcpSettings::default()
            },
            name,
        )
        .unwrap();
        assert_eq!(
            result.conditioning.weak.len(),
            weak,
            "{name}: {:?}",
            result.conditioning
        );
        assert_eq!(result.degenerate, weak > 0, "{name}");
        // A turned icosphere's vertices sit above the target's facets by up to the sagitta of
        // an edge (radius × (1 − cos(edge angle / 2)) ≈ 0.014 mm at 4 subdivisions); the
        // cylinder's 256 sides and the box leave ≤ 1 µm.
        let tolerance_mm = if name == "sphere" { 0.02 } else { 1e-3 };
        assert!(result.rms_mm < tolerance_mm, "{name}: {} mm", result.rms_mm);
        if name == "cylinder" {
            let w = &result.conditioning.weak[0];
            assert!(
                w.description.starts_with("rotation about"),
                "{}",
                w.description
            );
            assert!(w.rotation[2].abs() > 0.99, "{:?}", w.rotation);
        }
        if name == "box" {
            // Only the box's pose is determined: it must be recovered.
            let err = result.pose;
            assert!(
                err.translation.vector.norm() < 1e-9 && err.rotation.angle() < 1e-9,
                "{err:?} after {} iterations",
                result.iterations
            );
        }
    }
}

/// DM.osim's `femur_implant` (in `femur_r`) and `tibia_implant` (in `tibia_r`) as the file
/// writes them: translation (m) and body-fixed x-y-z orientation (rad), nine significant digits.
const DM_OSIM_PLACEMENTS: [(&str, [f64; 3], [f64; 3]); 2] = [
    (
        "femur_implant",
        [0.00800132, -0.418005, -0.0039984],
        [-3.12413977, -9.88335384e-06, -3.05956442],
    ),
    (
        "tibia_implant",
        [0.010001, -0.0400074, 0.00399948],
        [-3.08936249, 0.003626, -3.07187223],
    ),
];

#[test]
fn icp_recovers_a_known_pose_of_dm_implant_on_its_bone() {
    // Each component placed on its bone by DM.osim, the two merged as a post-operative CT would
    // show them; the component started 5 mm / 5° off. The recovered pose, written back as the
    // file writes it (translation and body-fixed x-y-z angles), reproduces DM.osim's numbers to
    // their nine significant digits.
    //
    // DM's bone surfaces alone do not carry the placement: DM.osim puts the femoral
    // component's articular surface 3–11 mm (10th–100th percentile) from Femur.stl and the
    // insert's 14–23 mm from Tibia.stl (they are not the resected surfaces), so ICP onto the
    // bone alone has no surface to find.
    let osim = crate::data_or_skip!("gc6-dm/DM.osim");
    let frames = crate::contact_points::registration::subjects::implant_frames(&osim).unwrap();
    for ((bone, component, placement), (frame, translation_m, orientation_rad)) in [
        (
            "gc6-dm/Femur.stl",
            "gc6-dm/Femoral_Component_contact.stl",
            frames.femur,
        ),
        (
            "gc6-dm/Tibia.stl",
            "gc6-dm/Tibial_Insert_contact.stl",
            frames.tibia,
        ),
    ]
    .into_iter()
    .zip(DM_OSIM_PLACEMENTS)
    {
        let bone_path = crate::data_or_skip!(bone);
        let implant_path = crate::data_or_skip!(component);
        let bone_mesh =
            crate::io::stl::read_mesh(&bone_path, crate::io::mesh::LengthUnit::Metre).unwrap();
        let implant =
            crate::io::stl::read_mesh(&implant_path, crate::io::mesh::LengthUnit::Metre).unwrap();
        let placed = moved(&implant, &placement);
        let mut composite = bone_mesh.clone();
        let base = composite.vertices_m.len() as u32;
        composite.vertices_m.extend(&placed.vertices_m);
        composite
            .triangles
            .extend(placed.triangles.iter().map(|t| t.map(|i| i + base)));
        let target = IcpTarget::new(&composite, "bone + component").unwrap();
        let start = offset(&placed) * placement;
        let result = icp(
            &implant,
            &target,
            &start,
            &IcpSettings::default(),
            component,
        )
        .unwrap();
        let err = result.pose * placement.inverse();
        let c = Point3::from(
            placed
                .vertices_m
                .iter()
                .fold(Vector3::zeros(), |s, v| s + Vector3::from(*v))
                / placed.vertices_m.len() as f64,
        );
        let t_mm = (err * c - c).norm() * 1e3;
        let r_deg = err.rotation.angle().to_degrees();
        eprintln!(
            "DM {component}: {t_mm:.2e} mm {r_deg:.2e}° in {} iterations, rms {:.2e} mm, \
             conditioning {:?}",
            result.iterations, result.rms_mm, result.conditioning
        );
        assert!(
            t_mm <= 0.05 && r_deg <= 0.05,
            "{component}: {t_mm} mm {r_deg}°"
        );
        assert!(!result.degenerate, "{:?}", result.conditioning);
        assert!(result.converged);

        let m = result.pose.rotation.to_rotation_matrix();
        let r: crate::io::osim::Rotation =
            std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
        let angles = crate::io::osim::xyz_angles(&r);
        let t = result.pose.translation.vector;
        for k in 0..3 {
            // Half a unit in the ninth significant digit of the largest value (π, 0.418 m).
            assert!(
                (t[k] - translation_m[k]).abs() <= 5e-9,
                "{frame} translation {k}: {} against the file's {}",
                t[k],
                translation_m[k]
            );
            assert!(
                (angles[k] - orientation_rad[k]).abs() <= 5e-9,
                "{frame} orientation {k}: {} against the file's {}",
                angles[k],
                orientation_rad[k]
            );
        }
    }
}
