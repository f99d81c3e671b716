use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::squat::{LENHART_COORDINATES, LENHART_MODEL, SQUAT_FIXTURE};
use super::*;
use crate::data_or_skip;
use crate::io::mesh::LengthUnit;
use crate::io::osim::{
    Coordinate, FrameOffset, Function, Joint, JointKind, MotionType, SpatialTransform,
    TransformAxis,
};

const DM_POSES: &str = "gc6-dm/Fluoroscopic_Gait_Data.sto";
const DM_FEMUR: &str = "gc6-dm/Femoral_Component_contact.stl";
const DM_INSERT: &str = "gc6-dm/Tibial_Insert_contact.stl";
const LENHART_FEMUR: &str = "lenhart2015/lenhart2015-R-femur-subchondral-bone.stl";
const LENHART_TIBIA: &str = "lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl";

use crate::test_rng::Rng;

/// Grid cells: (vertex, unit normal) by cell index.
type Cells = HashMap<[i64; 3], Vec<(Vector3<f64>, Vector3<f64>)>>;

/// Nearest-vertex queries through uniform grids of growing cells, exact within the largest.
struct Grid {
    /// (cell size, cells of (vertex, unit normal)).
    levels: Vec<(f64, Cells)>,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

/// How close two surfaces come, from vertices.
#[derive(Debug, Clone, Copy)]
struct Proximity {
    /// Smallest vertex-to-vertex distance (m).
    closest_m: f64,
    /// Smallest `(q − p)·n` over the queries q within 2.5 mm of their nearest vertex p (normal
    /// n): negative when q lies behind the surface, i.e. penetration (m); infinite when none is.
    /// Only meaningful away from the rim of an open surface.
    deepest_m: f64,
}

impl Grid {
    const CELLS_M: [f64; 4] = [1e-3, 2.5e-3, 5e-3, 10e-3];

    /// `normals` are made to face `outward` on the whole.
    fn new(mesh: &TriMesh, outward: Vector3<f64>) -> Self {
        let mut normals: Vec<Vector3<f64>> = mesh
            .vertex_normals()
            .into_iter()
            .map(Vector3::from)
            .collect();
        if normals.iter().map(|n| n.dot(&outward)).sum::<f64>() < 0.0 {
            normals.iter_mut().for_each(|n| *n = -*n);
        }
        let points = vertices(mesh);
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in &points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let levels = Self::CELLS_M
            .iter()
            .map(|&cell| {
                let mut cells: Cells = HashMap::new();
                for (p, n) in points.iter().zip(&normals) {
                    cells.entry(Self::key(p, cell)).or_default().push((*p, *n));
                }
                (cell, cells)
            })
            .collect();
        Self { levels, lo, hi }
    }

    fn key(p: &Vector3<f64>, cell_m: f64) -> [i64; 3] {
        [0, 1, 2].map(|k| (p[k] / cell_m).floor() as i64)
    }

    /// Nearest vertex to `q` at level `l` if within that level's cell: (distance, signed).
    fn nearest(&self, l: usize, q: &Vector3<f64>) -> Option<(f64, f64)> {
        let (cell, cells) = &self.levels[l];
        let k = Self::key(q, *cell);
        let mut best: Option<(f64, f64)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for (p, n) in cells
                        .get(&[k[0] + dx, k[1] + dy, k[2] + dz])
                        .into_iter()
                        .flatten()
                    {
                        let d = (q - p).norm();
                        if best.is_none_or(|(b, _)| d < b) {
                            best = Some((d, (q - p).dot(n)));
                        }
                    }
                }
            }
        }
        best.filter(|(d, _)| d <= cell)
    }

    /// How close the points `queries` come to this surface, `None` beyond 10 mm.
    fn proximity(&self, queries: &[Vector3<f64>]) -> Option<Proximity> {
        let far = *Self::CELLS_M.last().unwrap_or(&0.0);
        let near: Vec<&Vector3<f64>> = queries
            .iter()
            .filter(|q| (0..3).all(|k| q[k] >= self.lo[k] - far && q[k] <= self.hi[k] + far))
            .collect();
        // The smallest cell that finds any pair finds the closest pair.
        let closest_m = (0..self.levels.len()).find_map(|l| {
            near.iter()
                .filter_map(|q| self.nearest(l, q).map(|(d, _)| d))
                .min_by(f64::total_cmp)
        })?;
        let deepest_m = near
            .iter()
            .filter_map(|q| self.nearest(1, q).map(|(_, s)| s))
            .min_by(f64::total_cmp)
            .unwrap_or(f64::INFINITY);
        Some(Proximity {
            closest_m,
            deepest_m,
        })
    }
}

fn vertices(mesh: &TriMesh) -> Vec<Vector3<f64>> {
    mesh.vertices_m.iter().map(|&v| Vector3::from(v)).collect()
}

/// How close the femoral vertices moved by `femur_to_tibia` come to the tibial surface.
fn bone_proximity(
    femur: &[Vector3<f64>],
    tibia: &Grid,
    femur_to_tibia: &Isometry3<f64>,
) -> Option<Proximity> {
    let moved: Vec<Vector3<f64>> = femur
        .iter()
        .map(|p| (femur_to_tibia * Point3::from(*p)).coords)
        .collect();
    tibia.proximity(&moved)
}

fn assert_mentions(e: &PoseError, what: &[&str]) {
    let text = e.to_string();
    for w in what {
        assert!(text.contains(w), "`{text}` does not mention `{w}`");
    }
}

/// A copy of a data file, edited, in a temporary directory.
fn edited_copy(
    src: &Path,
    name: &str,
    edit: impl Fn(&str) -> String,
) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    let text = std::fs::read_to_string(src).unwrap();
    std::fs::write(&path, edit(&text)).unwrap();
    (dir, path)
}

// --- The angle convention -----------------------------------------------------------------

#[test]
fn zxy_decomposition_round_trips_random_angles() {
    let mut rng = Rng(7);
    for _ in 0..2000 {
        let angles = KneeAngles {
            flexion_deg: rng.uniform(-179.0, 179.0),
            adduction_deg: rng.uniform(-89.0, 89.0),
            rotation_deg: rng.uniform(-179.0, 179.0),
        };
        let pose = Isometry3::from_parts(
            Translation3::new(0.01, -0.4, 0.003),
            femur_to_tibia_from_angles(&angles),
        );
        let back = knee_angles_deg(&pose);
        assert!(
            (back.flexion_deg - angles.flexion_deg).abs() < 1e-9,
            "{angles:?} → {back:?}"
        );
        assert!(
            (back.adduction_deg - angles.adduction_deg).abs() < 1e-9,
            "{angles:?} → {back:?}"
        );
        assert!(
            (back.rotation_deg - angles.rotation_deg).abs() < 1e-9,
            "{angles:?} → {back:?}"
        );
        assert!((flexion_deg(&pose) - angles.flexion_deg).abs() < 1e-9);
    }
}

#[test]
fn positive_flexion_swings_the_tibia_posteriorly_and_adduction_medially() {
    // The tibia's distal direction (−Y of the tibia) seen in the femur frame.
    let distal_tibia_in_femur = |angles: KneeAngles| {
        let pose = Isometry3::from_parts(
            Translation3::identity(),
            femur_to_tibia_from_angles(&angles),
        );
        pose.inverse() * Vector3::new(0.0, -1.0, 0.0)
    };
    let flexed = distal_tibia_in_femur(KneeAngles {
        flexion_deg: 30.0,
        adduction_deg: 0.0,
        rotation_deg: 0.0,
    });
    assert!(
        (flexed.x + 0.5).abs() < 1e-12,
        "posterior (x = −sin 30°): {flexed:?}"
    );
    let varus = distal_tibia_in_femur(KneeAngles {
        flexion_deg: 0.0,
        adduction_deg: 10.0,
        rotation_deg: 0.0,
    });
    assert!(
        varus.z < -0.17,
        "the distal tibia moves medially (−z, right knee): {varus:?}"
    );
    // Internal rotation: the tibia's anterior direction turns medially.
    let pose = Isometry3::from_parts(
        Translation3::identity(),
        femur_to_tibia_from_angles(&KneeAngles {
            flexion_deg: 0.0,
            adduction_deg: 0.0,
            rotation_deg: 10.0,
        }),
    );
    let anterior = pose.inverse() * Vector3::x();
    assert!(anterior.z < -0.17, "{anterior:?}");
}

// --- OpenSim joints -------------------------------------------------------------------------

fn axis(name: &str, coordinate: &str, direction: [f64; 3], slope: f64) -> TransformAxis {
    TransformAxis {
        name: name.into(),
        coordinate: Some(coordinate.into()),
        axis: direction,
        function: Function::Linear {
            slope,
            intercept: 0.0,
        },
    }
}

fn coordinate(name: &str, motion: MotionType) -> Coordinate {
    Coordinate {
        name: name.into(),
        default_value: 0.0,
        range: [-10.0, 10.0],
        clamped: false,
        locked: false,
        motion,
    }
}

fn test_joint() -> Joint {
    Joint {
        name: "knee".into(),
        kind: JointKind::Custom,
        parent: FrameOffset::body_frame("femur").then([0.01, -0.4, 0.002], [0.1, -0.2, 0.3]),
        child: FrameOffset::body_frame("tibia").then([0.0, 0.02, -0.01], [-0.05, 0.02, 0.1]),
        coordinates: vec![
            coordinate("a", MotionType::Rotational),
            coordinate("b", MotionType::Rotational),
            coordinate("t", MotionType::Translational),
        ],
        spatial_transform: Some(SpatialTransform {
            rotations: [
                axis("rotation1", "a", [0.0, 0.0, 2.0], -1.0),
                axis("rotation2", "b", [1.0, 0.0, 0.0], 1.0),
                TransformAxis {
                    name: "rotation3".into(),
                    coordinate: None,
                    axis: [0.0, 1.0, 0.0],
                    function: Function::Constant { value: 0.0 },
                },
            ],
            translations: [
                axis("translation1", "t", [1.0, 0.0, 0.0], 1.0),
                axis("translation2", "t", [0.0, 3.0, 0.0], 0.5),
                TransformAxis {
                    name: "translation3".into(),
                    coordinate: None,
                    axis: [0.0, 0.0, 1.0],
                    function: Function::Constant { value: 0.004 },
                },
            ],
        }),
        line: 1,
    }
}

#[test]
fn custom_joint_is_body_fixed_rotations_then_parent_frame_translations_between_offsets() {
    let joint = test_joint();
    let (a, b, t) = (0.7, -0.2, 0.003);
    let value_of = |n: &str| match n {
        "a" => Some(a),
        "b" => Some(b),
        "t" => Some(t),
        _ => None,
    };
    let x = crate::io::osim::kinematics::joint_parent_from_child(&joint, &value_of).unwrap();
    // By hand: Rz(−a) then, about the rotated x, Rx(b); translation (t, t/2, 0.004) in P.
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), -a)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), b);
    let joint_part = Isometry3::from_parts(
        Translation3::new(t, 0.5 * t, 0.004),
        UnitQuaternion::from_rotation_matrix(&r),
    );
    let offset = |f: &FrameOffset| {
        let o = f.orientation_xyz_rad;
        let r = Rotation3::from_axis_angle(&Vector3::x_axis(), o[0])
            * Rotation3::from_axis_angle(&Vector3::y_axis(), o[1])
            * Rotation3::from_axis_angle(&Vector3::z_axis(), o[2]);
        Isometry3::from_parts(
            Translation3::from(Vector3::from(f.translation_m)),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    };
    let expected = offset(&joint.parent) * joint_part * offset(&joint.child).inverse();
    let diff = (x.to_homogeneous() - expected.to_homogeneous()).abs().max();
    assert!(diff < 1e-14, "{diff}");
    // femur_to_tibia is the inverse for a femur parent.
    let f2t = opensim::femur_to_tibia(&joint, &x);
    assert!(
        ((f2t * x).to_homogeneous() - nalgebra::Matrix4::identity())
            .abs()
            .max()
            < 1e-14
    );
    // A missing coordinate is an error naming it.
    let e = crate::io::osim::kinematics::joint_parent_from_child(&joint, &|n: &str| {
        (n != "t").then_some(0.1)
    });
    assert!(e.unwrap_err().to_string().contains("`t`"));
}

// --- Grand Challenge fluoroscopy ------------------------------------------------------------

#[test]
fn dm_fluoroscopy_gives_101_frames_flexing_5_to_53_deg() {
    let path = data_or_skip!(DM_POSES);
    let poses = read_poses(&path, None).unwrap();
    assert_eq!(poses.format, PoseFormat::GcFluoroscopy);
    assert_eq!(poses.frames.len(), 101);
    let table = crate::io::sto::read_sto(&path).unwrap();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, frame) in poses.frames.iter().enumerate() {
        let row = table.row(i).unwrap();
        assert_eq!(frame.time.to_bits(), row[0].to_bits());
        // Independent of `osim::rotation_xyz`: intrinsic X-Y-Z from nalgebra.
        let r = Rotation3::from_axis_angle(&Vector3::x_axis(), row[4])
            * Rotation3::from_axis_angle(&Vector3::y_axis(), row[5])
            * Rotation3::from_axis_angle(&Vector3::z_axis(), row[6]);
        let p = Vector3::new(0.02, -0.03, 0.01);
        let expected = r * p + Vector3::new(row[1], row[2], row[3]);
        let got = (frame.femur_to_tibia * Point3::from(p)).coords;
        assert!((got - expected).norm() < 1e-15, "frame {i}");
        // Flexion is −zrot up to the small out-of-plane rotations (|xrot|, |yrot| < 0.08 rad).
        let zrot_deg = row[6].to_degrees();
        assert!(
            (frame.flexion_deg + zrot_deg).abs() < 0.5,
            "frame {i}: {} vs {zrot_deg}",
            frame.flexion_deg
        );
        assert_eq!(
            frame.flexion_deg.to_bits(),
            genu_flexion_deg(&frame.femur_to_tibia, &poses.to_genu).to_bits()
        );
        lo = lo.min(frame.flexion_deg);
        hi = hi.max(frame.flexion_deg);
    }
    eprintln!("DM fluoroscopy: flexion {lo:.3}..{hi:.3} deg");
    assert!(
        (4.5..6.0).contains(&lo) && (52.0..54.0).contains(&hi),
        "{lo} {hi}"
    );
    // In genu's frames the same poses give the same flexion from `flexion_deg` directly.
    let genu = poses.in_genu_frames();
    for (a, b) in genu.frames.iter().zip(&poses.frames) {
        assert!((flexion_deg(&a.femur_to_tibia) - b.flexion_deg).abs() < 1e-9);
    }
}

#[test]
fn dm_poses_bring_the_implant_surfaces_together() {
    let poses = data_or_skip!(DM_POSES);
    let femur = crate::io::stl::read_mesh(data_or_skip!(DM_FEMUR), LengthUnit::Metre).unwrap();
    let insert = crate::io::stl::read_mesh(data_or_skip!(DM_INSERT), LengthUnit::Metre).unwrap();
    let poses = read_poses(&poses, None).unwrap();
    // The insert's articular surface faces proximally (+y in the implant frame too).
    let grid = Grid::new(&insert, Vector3::y());
    let femur_v = vertices(&femur);
    let (mut closest, mut deepest) = (0f64, 0f64);
    for frame in poses.frames.iter().step_by(10) {
        let near = bone_proximity(&femur_v, &grid, &frame.femur_to_tibia).unwrap();
        // The surfaces touch: vertices meet, and the component sinks into the insert by no
        // more than the poses' measurement error (about 1 mm, data README).
        assert!(near.closest_m < 0.5e-3, "{}: {near:?}", frame.label);
        assert!(near.deepest_m > -1.5e-3, "{}: {near:?}", frame.label);
        closest = closest.max(near.closest_m);
        deepest = deepest.min(near.deepest_m);
        // The other reading, p_femoral = R·p_insert + t, puts the surfaces centimetres apart.
        let wrong = bone_proximity(&femur_v, &grid, &frame.femur_to_tibia.inverse());
        assert!(
            wrong.is_none(),
            "{}: inverse reading {wrong:?}",
            frame.label
        );
    }
    eprintln!(
        "DM (every 10th frame): closest vertices ≤ {:.3} mm, deepest penetration {:.2} mm",
        closest * 1e3,
        -deepest * 1e3
    );
}

#[test]
fn gc_implant_frames_turn_into_genu_frames_by_a_half_turn_about_y() {
    let g = gc::implant_to_genu();
    let m = g.to_homogeneous();
    let expected = nalgebra::Matrix4::new(
        -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    );
    assert!((m - expected).abs().max() == 0.0, "{m}");
    // A pure Rz(zrot) implant pose with zrot < 0 is flexion of −zrot.
    let pose = Isometry3::from_parts(
        Translation3::new(-0.007, 0.042, -0.001),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -0.5),
    );
    assert!((genu_flexion_deg(&pose, &g) - 0.5f64.to_degrees()).abs() < 1e-12);
}

// --- OpenSim coordinates (Lenhart 2015) -----------------------------------------------------

#[test]
fn lenhart_gives_112_frames_with_the_files_knee_angles() {
    let table_path = data_or_skip!(LENHART_COORDINATES);
    let model = data_or_skip!(LENHART_MODEL);
    let poses = read_poses(&table_path, Some(&model)).unwrap();
    assert_eq!(
        poses.format,
        PoseFormat::OpenSimCoordinates {
            joint: "knee_r".into()
        }
    );
    assert_eq!(poses.frames.len(), 112);
    let table = crate::io::sto::read_sto(&table_path).unwrap();
    let column = |name: &str| table.column(name).unwrap().to_vec();
    let (flex, add, rot) = (
        column("knee_flex_r"),
        column("knee_add_r"),
        column("knee_rot_r"),
    );
    let mut worst: f64 = 0.0;
    for (i, frame) in poses.frames.iter().enumerate() {
        let a = knee_angles_deg(&frame.femur_to_tibia);
        // knee_r is exactly Z(−knee_flex) X(knee_add) Y(knee_rot), body-fixed: genu's sequence.
        for (got, file) in [
            (a.flexion_deg, flex[i]),
            (a.adduction_deg, add[i]),
            (a.rotation_deg, rot[i]),
        ] {
            worst = worst.max((got - file).abs());
        }
        assert_eq!(frame.flexion_deg.to_bits(), a.flexion_deg.to_bits());
    }
    eprintln!("Lenhart: knee angles reproduced within {worst:.2e} deg");
    assert!(worst < 1e-9, "{worst}");
}

#[test]
fn lenhart_bones_are_half_to_five_mm_apart() {
    let table = data_or_skip!(LENHART_COORDINATES);
    let model = data_or_skip!(LENHART_MODEL);
    let femur = crate::io::stl::read_mesh(data_or_skip!(LENHART_FEMUR), LengthUnit::Metre).unwrap();
    let tibia = crate::io::stl::read_mesh(data_or_skip!(LENHART_TIBIA), LengthUnit::Metre).unwrap();
    let poses = read_poses(&table, Some(&model)).unwrap();
    let grid = Grid::new(&tibia, Vector3::y());
    let femur_v = vertices(&femur);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut flexed = 0;
    for frame in &poses.frames {
        let d = bone_proximity(&femur_v, &grid, &frame.femur_to_tibia)
            .map_or(f64::INFINITY, |p| p.closest_m);
        // Cartilage space: 1–4 mm (data README), measured vertex to vertex.
        assert!(
            (0.5e-3..5e-3).contains(&d),
            "{}: {:.2} mm",
            frame.label,
            d * 1e3
        );
        lo = lo.min(d);
        hi = hi.max(d);
        // Not inverting X_parent←child would drive the femur into the tibia once flexed.
        if frame.flexion_deg > 25.0 {
            flexed += 1;
            let wrong = bone_proximity(&femur_v, &grid, &frame.femur_to_tibia.inverse())
                .map_or(f64::INFINITY, |p| p.closest_m);
            assert!(
                wrong < 0.5e-3,
                "{}: inverse {:.2} mm",
                frame.label,
                wrong * 1e3
            );
        }
    }
    assert!(flexed > 10);
    eprintln!(
        "Lenhart: closest bone vertices {:.2}..{:.2} mm over 112 frames",
        lo * 1e3,
        hi * 1e3
    );
}

// --- Pose CSV -------------------------------------------------------------------------------

fn random_sequence(rng: &mut Rng, n: usize) -> PoseSequence {
    let frames = (0..n)
        .map(|i| {
            let q = UnitQuaternion::from_euler_angles(
                rng.uniform(-3.0, 3.0),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-3.0, 3.0),
            );
            let t = Translation3::new(
                rng.uniform(-0.05, 0.05),
                rng.uniform(-0.5, 0.5),
                rng.uniform(-1e-3, 1e-3),
            );
            PoseFrame {
                label: format!("p{i} at {:.3}", rng.uniform(0.0, 1.0)),
                time: rng.uniform(-10.0, 10.0),
                femur_to_tibia: Isometry3::from_parts(t, q),
                flexion_deg: rng.uniform(-10.0, 120.0),
            }
        })
        .collect();
    PoseSequence {
        source: PathBuf::from("random.csv"),
        format: PoseFormat::Csv,
        to_genu: gc::implant_to_genu(),
        frames,
    }
}

#[test]
fn csv_write_then_read_round_trips() {
    let mut rng = Rng(11);
    let dir = tempfile::tempdir().unwrap();
    for case in 0..20 {
        let mut seq = random_sequence(&mut rng, 1 + case);
        if case % 2 == 0 {
            seq.to_genu = Isometry3::identity();
        }
        let path = dir.path().join(format!("poses{case}.csv"));
        write_pose_csv(
            &path,
            &seq,
            &["source: random; made by: a test", "second line"],
        )
        .unwrap();
        let back = read_poses(&path, None).unwrap();
        assert_eq!(back.format, PoseFormat::Csv);
        assert_eq!(back.frames.len(), seq.frames.len());
        let same = |a: &Isometry3<f64>, b: &Isometry3<f64>| {
            assert_eq!(
                a.translation.vector, b.translation.vector,
                "translation bit for bit"
            );
            let d = (a.to_homogeneous() - b.to_homogeneous()).abs().max();
            assert!(d <= 1e-15, "rotation within one rounding: {d:e}");
        };
        same(&back.to_genu, &seq.to_genu);
        for (a, b) in back.frames.iter().zip(&seq.frames) {
            assert_eq!(a.label, b.label);
            assert_eq!(a.time.to_bits(), b.time.to_bits());
            assert_eq!(a.flexion_deg.to_bits(), b.flexion_deg.to_bits());
            same(&a.femur_to_tibia, &b.femur_to_tibia);
        }
        // Writing what was read gives the same text: the format is a fixed point.
        let again =
            pose_csv_text(&back, &["source: random; made by: a test", "second line"]).unwrap();
        let first = std::fs::read_to_string(&path).unwrap();
        let changed = first
            .lines()
            .zip(again.lines())
            .filter(|(a, b)| a != b)
            .count();
        assert!(
            changed <= seq.frames.len() + 1,
            "only last-digit rotation changes"
        );
    }
}

#[test]
fn csv_optional_columns_comments_and_crlf() {
    let angles = KneeAngles {
        flexion_deg: 30.0,
        adduction_deg: 2.0,
        rotation_deg: -4.0,
    };
    let pose = Isometry3::from_parts(
        Translation3::new(0.001, -0.002, 0.003),
        femur_to_tibia_from_angles(&angles),
    );
    let m = pose.to_homogeneous();
    let numbers: Vec<String> = (0..16).map(|k| m[(k / 4, k % 4)].to_string()).collect();
    let header = format!("label,{}", csv::MATRIX_COLUMNS.join(","));
    let text = format!(
        "# a comment\r\n\r\n{header}\r\n  # another\r\nflex30,{}\r\nagain,{}\r\n",
        numbers.join(","),
        numbers.join(" , ")
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bare.csv");
    std::fs::write(&path, text).unwrap();
    let seq = read_poses(&path, None).unwrap();
    assert_eq!(seq.frames.len(), 2);
    assert_eq!(seq.frames[0].label, "flex30");
    assert_eq!(
        (seq.frames[0].time, seq.frames[1].time),
        (0.0, 1.0),
        "time = row number"
    );
    assert!(
        (seq.frames[0].flexion_deg - 30.0).abs() < 1e-12,
        "flexion from the matrix"
    );
    assert_eq!(seq.to_genu, Isometry3::identity());
}

// --- Bad input ------------------------------------------------------------------------------

#[test]
fn bad_csv_rows_name_the_file_the_line_and_the_problem() {
    let m = Isometry3::<f64>::identity().to_homogeneous();
    let row = |m: &nalgebra::Matrix4<f64>| -> String {
        (0..16)
            .map(|k| m[(k / 4, k % 4)].to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let header = format!("label,flexion_deg,{}", csv::MATRIX_COLUMNS.join(","));
    let mut scaled = m;
    scaled[(0, 0)] = 1.01;
    let mut reflected = m;
    reflected[(2, 2)] = -1.0;
    let mut bottom = m;
    bottom[(3, 1)] = 0.5;
    let cases: Vec<(String, &[&str])> = vec![
        (
            format!("{header}\nok,0,{}\nsheared,0,{}\n", row(&m), row(&scaled)),
            &["line 3", "not orthonormal"],
        ),
        (
            format!("{header}\nmirror,0,{}\n", row(&reflected)),
            &["line 2", "det R = -1"],
        ),
        (
            format!("{header}\nlow,0,{}\n", row(&bottom)),
            &["line 2", "m31", "bottom row"],
        ),
        (
            format!("{header}\nnan,NaN,{}\n", row(&m)),
            &["line 2", "flexion_deg", "not finite"],
        ),
        (
            format!("{header}\nshort,0,1,2\n"),
            &["line 2", "4 fields, expected 18"],
        ),
        (
            format!("{header}\nword,zero,{}\n", row(&m)),
            &["line 2", "`zero` is not a number"],
        ),
        (
            "label,m00\nx,1\n".to_string(),
            &["line 1", "header must be"],
        ),
        (format!("{header}\n# only comments\n"), &["no poses"]),
        (
            format!("# to_genu: 1,2\n{header}\nok,0,{}\n", row(&m)),
            &["line 1", "2 numbers, expected 16"],
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (k, (text, expected)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{k}.csv"));
        std::fs::write(&path, text).unwrap();
        let e = read_poses(&path, None).unwrap_err();
        let mut what = vec![format!("bad{k}.csv")];
        what.extend(expected.iter().map(|s| s.to_string()));
        assert_mentions(&e, &what.iter().map(String::as_str).collect::<Vec<_>>());
    }
    // Labels that would not read back are refused by the writer.
    let mut seq = random_sequence(&mut Rng(3), 2);
    seq.frames[1].label = "a,b".into();
    let e = write_pose_csv(&dir.path().join("out.csv"), &seq, &[]).unwrap_err();
    assert_mentions(&e, &["out.csv", "a,b"]);
}

#[test]
fn bad_tables_give_clear_errors() {
    let lenhart = data_or_skip!(LENHART_COORDINATES);
    let model = data_or_skip!(LENHART_MODEL);
    let dm = data_or_skip!(DM_POSES);
    // An OpenSim table without its model.
    let e = read_poses(&lenhart, None).unwrap_err();
    assert!(matches!(e, PoseError::MissingJointModel { .. }), "{e}");
    assert_mentions(
        &e,
        &["input_coordinate_values.sto", "knee_flex_r", "joint model"],
    );
    // A column that is no coordinate of the model (7 data columns: not Grand Challenge-shaped).
    let (_d, extra) = edited_copy(&lenhart, "extra.sto", |t| {
        t.lines()
            .map(|l| {
                if l.starts_with("time\t") {
                    format!("{l}\tbogus_r")
                } else if l.starts_with(|c: char| c.is_ascii_digit()) {
                    format!("{l}\t0")
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    });
    let e = read_poses(&extra, Some(&model)).unwrap_err();
    assert_mentions(
        &e,
        &["extra.sto", "column 8", "bogus_r", "not a coordinate"],
    );
    // A coordinate the joint needs is missing (knee_tz_r dropped).
    let (_d, fewer) = edited_copy(&lenhart, "fewer.sto", |t| {
        t.lines()
            .map(|l| match l.rsplit_once('\t') {
                Some((head, _))
                    if l.starts_with("time\t") || l.starts_with(|c: char| c.is_ascii_digit()) =>
                {
                    head.to_string()
                }
                _ => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    });
    let e = read_poses(&fewer, Some(&model)).unwrap_err();
    assert_mentions(&e, &["fewer.sto", "knee_tz_r", "knee_r"]);
    // No angle unit.
    let (_d, unitless) = edited_copy(&lenhart, "unitless.sto", |t| {
        t.replace("inDegrees=yes\n", "")
            .replace("inDegrees=yes\r\n", "")
    });
    let e = read_poses(&unitless, Some(&model)).unwrap_err();
    assert_mentions(&e, &["unitless.sto", "inDegrees"]);
    // NaN in a Grand Challenge pose: the row, its time and the true column name.
    let (_d, nan) = edited_copy(&dm, "nan.sto", |t| t.replacen("\t-0.0929\n", "\tNaN\n", 1));
    let e = read_poses(&nan, None).unwrap_err();
    assert_mentions(&e, &["nan.sto", "row 2 (time 1)", "zrot", "not finite"]);
    // NaN in an OpenSim coordinate.
    let (_d, nan) = edited_copy(&lenhart, "nan2.sto", |t| {
        t.replacen("-3.218926438", "nan", 1)
    });
    let e = read_poses(&nan, Some(&model)).unwrap_err();
    assert_mentions(&e, &["nan2.sto", "row 1 (time 1.21)", "knee_flex_r"]);
    // Degrees in a Grand Challenge-shaped table (the lenhart columns renamed) are implausible.
    let (_d, renamed) = edited_copy(&lenhart, "renamed.sto", |t| {
        t.replace("knee_flex_r", "flexion")
    });
    let e = read_poses(&renamed, None).unwrap_err();
    assert_mentions(
        &e,
        &[
            "renamed.sto",
            "row 1",
            "xtrans (labelled `flexion`)",
            "beyond",
        ],
    );
    // Neither CSV nor OpenSim table.
    let (_d, junk) = edited_copy(&lenhart, "junk.txt", |_| "hello\nworld\n".into());
    let e = read_poses(&junk, None).unwrap_err();
    assert_mentions(&e, &["junk.txt", "unknown pose format"]);
    // A missing file.
    let e = read_poses(Path::new("/no/such/poses.csv"), None).unwrap_err();
    assert_mentions(&e, &["/no/such/poses.csv"]);
    // A missing model file.
    let e = read_poses(&lenhart, Some(Path::new("/no/such/model.osim"))).unwrap_err();
    assert_mentions(&e, &["/no/such/model.osim"]);
}

#[test]
fn corrupted_real_files_never_panic() {
    let dm = data_or_skip!(DM_POSES);
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(SQUAT_FIXTURE);
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(5);
    for src in [dm.as_path(), fixture.as_path()] {
        let Ok(bytes) = std::fs::read(src) else {
            continue;
        };
        for case in 0..150 {
            let mut copy = bytes.clone();
            let at = (rng.next_u64() as usize) % copy.len();
            copy[at] = (rng.next_u64() & 0xff) as u8;
            if case % 3 == 0 {
                let cut = at + (rng.next_u64() as usize) % (copy.len() - at);
                copy.truncate(cut.max(1));
            }
            let path = dir.path().join("flipped.dat");
            std::fs::write(&path, &copy).unwrap();
            if let Err(e) = read_poses(&path, None) {
                assert!(e.to_string().contains("flipped.dat"), "{e}");
            }
        }
    }
}

// --- The squat set --------------------------------------------------------------------------

fn fixture_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(SQUAT_FIXTURE)
}

#[test]
fn squat_set_hits_the_targets_and_keeps_the_bones_apart() {
    let table = data_or_skip!(LENHART_COORDINATES);
    let model = data_or_skip!(LENHART_MODEL);
    let femur = crate::io::stl::read_mesh(data_or_skip!(LENHART_FEMUR), LengthUnit::Metre).unwrap();
    let tibia = crate::io::stl::read_mesh(data_or_skip!(LENHART_TIBIA), LengthUnit::Metre).unwrap();
    let set = squat::squat_set(&table, &model).unwrap();
    let labels: Vec<&str> = set.poses.frames.iter().map(|f| f.label.as_str()).collect();
    assert_eq!(
        labels,
        ["squat00", "squat15", "squat30", "squat45", "squat70"]
    );
    assert_eq!(set.extrapolated, ["squat70"]);
    assert_eq!(set.flexion_coordinate, "knee_flex_r");
    assert_eq!(set.branch_time, (1.7, 2.04));
    let grid = Grid::new(&tibia, Vector3::y());
    let femur_v = vertices(&femur);
    for (frame, target) in set.poses.frames.iter().zip(SQUAT_FLEXION_DEG) {
        assert!((frame.flexion_deg - target).abs() < 1e-9, "{}", frame.label);
        let a = knee_angles_deg(&frame.femur_to_tibia);
        let d = bone_proximity(&femur_v, &grid, &frame.femur_to_tibia)
            .unwrap()
            .closest_m;
        let t = frame.femur_to_tibia.translation.vector * 1e3;
        eprintln!(
            "{}: t = {:.3} s, flexion {:.3}, adduction {:.3}, rotation {:.3} deg, translation \
             ({:.2}, {:.2}, {:.2}) mm, closest bone vertices {:.2} mm",
            frame.label,
            frame.time,
            a.flexion_deg,
            a.adduction_deg,
            a.rotation_deg,
            t.x,
            t.y,
            t.z,
            d * 1e3
        );
        assert!(
            (0.5e-3..5e-3).contains(&d),
            "{}: {:.2} mm",
            frame.label,
            d * 1e3
        );
    }
    // Interpolation in the branch: every coordinate lies between its bracketing rows, so the
    // 70° posture keeps the peak's secondary coordinates.
    let peak = set.poses.frames[4].femur_to_tibia;
    let a70 = knee_angles_deg(&peak);
    let lenhart = read_poses(&table, Some(&model)).unwrap();
    let at_peak = lenhart.frames.iter().find(|f| f.label == "2.04 s").unwrap();
    let ap = knee_angles_deg(&at_peak.femur_to_tibia);
    assert!((a70.adduction_deg - ap.adduction_deg).abs() < 1e-9);
    assert!((a70.rotation_deg - ap.rotation_deg).abs() < 1e-9);
}

#[test]
fn committed_squat_fixture_matches_what_the_code_makes() {
    let committed = read_poses(&fixture_path(), None).unwrap();
    let text = std::fs::read_to_string(fixture_path()).unwrap();
    let first = text.lines().next().unwrap();
    assert!(
        first.starts_with("# source: ") && first.contains("; made by: cargo test"),
        "{first}"
    );
    assert_eq!(committed.frames.len(), 5);
    for (frame, target) in committed.frames.iter().zip(SQUAT_FLEXION_DEG) {
        assert!((frame.flexion_deg - target).abs() < 1e-9);
        assert!((flexion_deg(&frame.femur_to_tibia) - target).abs() < 1e-9);
    }
    let table = data_or_skip!(LENHART_COORDINATES);
    let model = data_or_skip!(LENHART_MODEL);
    let made = squat::squat_set(&table, &model).unwrap();
    for (a, b) in committed.frames.iter().zip(&made.poses.frames) {
        assert_eq!(a.label, b.label);
        assert!((a.time - b.time).abs() < 1e-9);
        assert!((a.flexion_deg - b.flexion_deg).abs() < 1e-9);
        let d = (a.femur_to_tibia.to_homogeneous() - b.femur_to_tibia.to_homogeneous())
            .abs()
            .max();
        assert!(d < 1e-9, "{}: {d:e}", a.label);
    }
    let comments: Vec<String> = made.comments().iter().map(|c| format!("# {c}")).collect();
    let committed_comments: Vec<&str> = text.lines().take(comments.len()).collect();
    assert_eq!(
        committed_comments, comments,
        "the fixture's header is what the code writes"
    );
}

#[test]
#[ignore = "writes fixtures/squat-lenhart2015-poses.csv from the data"]
fn regenerate_squat_fixture() {
    let table = data_or_skip!(LENHART_COORDINATES);
    let model = data_or_skip!(LENHART_MODEL);
    let set = squat::squat_set(&table, &model).unwrap();
    let comments = set.comments();
    let refs: Vec<&str> = comments.iter().map(String::as_str).collect();
    write_pose_csv(&fixture_path(), &set.poses, &refs).unwrap();
}
