use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::sphere::fit_sphere_algebraic;
use super::*;
use crate::Side;
use crate::contact_points::pose::gc::implant_to_genu;
use crate::data_or_skip;
use crate::io::mesh::{LengthUnit, TriMesh};

use crate::test_rng::Rng;

impl Rng {
    fn unit(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(self.gaussian(), self.gaussian(), self.gaussian());
            if v.norm() > 1e-6 {
                return v.normalize();
            }
        }
    }
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (Vector3::from(a) - Vector3::from(b)).norm() <= tol
}

// --- Spheres --------------------------------------------------------------------------------

#[test]
fn exact_sphere_points_give_the_sphere() {
    let mut rng = Rng(1);
    let centre = Vector3::new(0.012, -0.4, 0.025);
    for (radius, cap) in [(0.02, -1.0), (0.021, 0.0), (0.5, 0.8)] {
        // Points on the cap z/r ≥ cap: a full sphere, a hemisphere, a thin 37° cap.
        let points: Vec<[f64; 3]> = std::iter::repeat_with(|| rng.unit())
            .filter(|u| u.z >= cap)
            .take(300)
            .map(|u| (centre + u * radius).into())
            .collect();
        let s = fit_sphere(&points).unwrap();
        assert!(
            close(s.centre_m, centre.into(), 1e-12 * radius / 0.02),
            "{s:?}"
        );
        assert!((s.radius_m - radius).abs() < 1e-12 * radius / 0.02, "{s:?}");
        assert!(s.rms_m < 1e-13, "{s:?}");
    }
}

#[test]
fn noisy_points_give_the_sphere_within_the_noise() {
    let mut rng = Rng(2);
    let centre = Vector3::new(-0.01, 0.02, 0.03);
    let (radius, sigma) = (0.02, 0.2e-3);
    // A posterior-condyle-like patch: a quarter sphere, 2000 points, 0.2 mm radial noise.
    let mut points: Vec<[f64; 3]> = Vec::new();
    while points.len() < 2000 {
        let u = rng.unit();
        if u.x <= 0.0 && u.y <= 0.0 {
            points.push((centre + u * (radius + sigma * rng.gaussian())).into());
        }
    }
    let s = fit_sphere(&points).unwrap();
    // Standard error of the centre ~ σ·√(3/n)·(a few for a quarter sphere) ≈ 0.02 mm.
    assert!(close(s.centre_m, centre.into(), 0.1e-3), "{s:?}");
    assert!((s.radius_m - radius).abs() < 0.1e-3, "{s:?}");
    assert!(
        (s.rms_m / sigma - 1.0).abs() < 0.1,
        "rms {} vs σ {sigma}",
        s.rms_m
    );
    // Gauss-Newton does not do worse than the algebraic start on the geometric residual.
    let a = fit_sphere_algebraic(&points).unwrap();
    assert!(s.rms_m <= a.rms_m, "{} > {}", s.rms_m, a.rms_m);
}

#[test]
fn degenerate_point_sets_are_refused() {
    // A circle: coplanar points fit a family of spheres.
    let circle: Vec<[f64; 3]> = (0..50)
        .map(|i| {
            let a = i as f64 * 0.3;
            [0.02 * a.cos(), 0.02 * a.sin(), 0.1]
        })
        .collect();
    let e = fit_sphere(&circle).unwrap_err();
    assert!(matches!(e, AnatomyError::Degenerate { .. }), "{e}");
    // A plane patch, a line, coincident points, too few, a NaN.
    let plane: Vec<[f64; 3]> = (0..100)
        .map(|i| [(i % 10) as f64 * 1e-3, (i / 10) as f64 * 1e-3, 0.0])
        .collect();
    assert!(matches!(
        fit_sphere(&plane),
        Err(AnatomyError::Degenerate { .. })
    ));
    let line: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 2.0 * i as f64, 0.0]).collect();
    assert!(matches!(
        fit_sphere(&line),
        Err(AnatomyError::Degenerate { .. })
    ));
    assert!(matches!(
        fit_sphere(&[[1.0; 3]; 10]),
        Err(AnatomyError::Degenerate { .. })
    ));
    assert!(matches!(
        fit_sphere(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
        Err(AnatomyError::TooFewPoints {
            found: 3,
            needed: 4,
            ..
        })
    ));
    let mut nan = circle.clone();
    nan[7][1] = f64::NAN;
    assert!(matches!(
        fit_sphere(&nan),
        Err(AnatomyError::NonFinite { index: 7, .. })
    ));
}

// --- Synthetic bones ------------------------------------------------------------------------

/// Appends a UV sphere (outward normals) to a mesh under construction; `open` leaves out the
/// rings above latitude `open · 180°` from the top (0: closed).
fn add_sphere(v: &mut Vec<[f64; 3]>, t: &mut Vec<[u32; 3]>, c: Vector3<f64>, r: f64, open: f64) {
    let (n_lat, n_lon) = (24usize, 48usize);
    let first = ((open * n_lat as f64) as usize).max(1);
    let base = v.len() as u32;
    v.push((c + Vector3::new(0.0, r, 0.0)).into()); // top (+y), unused when open
    for i in 1..n_lat {
        let th = std::f64::consts::PI * i as f64 / n_lat as f64;
        for j in 0..n_lon {
            let ph = std::f64::consts::TAU * j as f64 / n_lon as f64;
            let u = Vector3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
            v.push((c + u * r).into());
        }
    }
    v.push((c - Vector3::new(0.0, r, 0.0)).into()); // bottom
    let ring = |i: usize, j: usize| base + 1 + ((i - 1) * n_lon + j % n_lon) as u32;
    let bottom = base + 1 + ((n_lat - 1) * n_lon) as u32;
    for j in 0..n_lon {
        if first == 1 && open == 0.0 {
            t.push([base, ring(1, j + 1), ring(1, j)]);
        }
        t.push([bottom, ring(n_lat - 1, j), ring(n_lat - 1, j + 1)]);
    }
    for i in first..n_lat - 1 {
        for j in 0..n_lon {
            t.push([ring(i, j), ring(i, j + 1), ring(i + 1, j)]);
            t.push([ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
}

/// Appends an open cylinder along y (outward normals).
fn add_cylinder(v: &mut Vec<[f64; 3]>, t: &mut Vec<[u32; 3]>, c: Vector3<f64>, r: f64, h: f64) {
    let n = 48usize;
    let base = v.len() as u32;
    for k in 0..2 {
        for j in 0..n {
            let ph = std::f64::consts::TAU * j as f64 / n as f64;
            v.push((c + Vector3::new(r * ph.cos(), k as f64 * h, r * ph.sin())).into());
        }
    }
    let at = |k: usize, j: usize| base + (k * n + j % n) as u32;
    for j in 0..n {
        t.push([at(0, j), at(1, j), at(0, j + 1)]);
        t.push([at(0, j + 1), at(1, j), at(1, j + 1)]);
    }
}

/// Two condyles (the distal two thirds of spheres of 20 and 21 mm, 44 mm apart, medial at −z)
/// and a shaft, in the true frame: an open surface like a distal femur.
fn synthetic_femur() -> (TriMesh, Vector3<f64>, Vector3<f64>) {
    let (mut v, mut t) = (Vec::new(), Vec::new());
    let medial = Vector3::new(0.0, 0.0, -0.022);
    let lateral = Vector3::new(0.0, 0.0, 0.022);
    add_sphere(&mut v, &mut t, medial, 0.02, 1.0 / 3.0);
    add_sphere(&mut v, &mut t, lateral, 0.021, 1.0 / 3.0);
    add_cylinder(&mut v, &mut t, Vector3::new(0.005, 0.01, 0.0), 0.015, 0.15);
    (TriMesh::new(v, t), medial, lateral)
}

fn moved(mesh: &TriMesh, iso: &Isometry3<f64>) -> TriMesh {
    crate::contact_points::pose::transform_mesh(mesh, iso)
}

fn some_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.03, -0.38, 0.011),
        UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1),
    )
}

#[test]
fn femur_frame_of_two_spheres_and_a_shaft() {
    let (mesh, medial, lateral) = synthetic_femur();
    // Placed anywhere; the hint is the true frame turned 8° about z and shifted 4 mm.
    let pose = some_pose();
    let placed = moved(&mesh, &pose);
    let hint = pose
        * Isometry3::from_parts(
            Translation3::new(0.004, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 8f64.to_radians()),
        );
    let (frame, marks) = femur_construction(&placed, Side::Right, &hint).unwrap();
    let p = |v: Vector3<f64>| -> [f64; 3] { (pose * Point3::from(v)).coords.into() };
    assert!(close(marks.medial.centre_m, p(medial), 1e-9), "{marks:?}");
    assert!(close(marks.lateral.centre_m, p(lateral), 1e-9), "{marks:?}");
    assert!(
        (marks.medial.radius_m - 0.02).abs() < 1e-9
            && (marks.lateral.radius_m - 0.021).abs() < 1e-9
    );
    assert!(
        close(frame.origin_m, p(Vector3::zeros()), 1e-9),
        "{frame:?}"
    );
    // Z is exact (the centres); Y is the hint's Y made perpendicular to Z, i.e. turned by 8°.
    let z = pose.rotation * Vector3::z();
    assert!(close(frame.z, z.into(), 1e-9), "{frame:?}");
    let y = hint.rotation * Vector3::y();
    assert!(close(frame.y, y.into(), 1e-9), "{frame:?}");
    let iso = frame.to_isometry();
    let back = Frame::from_isometry(&iso);
    assert!(close(back.x, frame.x, 1e-12) && close(back.origin_m, frame.origin_m, 1e-15));
    // With the true frame as hint the frame is the true frame.
    let exact = femur_frame(&placed, Side::Right, &pose)
        .unwrap()
        .to_isometry();
    let d = frame_difference(&exact, &pose);
    assert!(d.offset_m < 1e-9 && d.angle_deg < 1e-7, "{d:?}");
}

/// z → −z of every vertex, triangles flipped to keep the outward orientation.
fn mirrored(mesh: &TriMesh) -> TriMesh {
    TriMesh::new(
        mesh.vertices_m
            .iter()
            .map(|&[x, y, z]| [x, y, -z])
            .collect(),
        mesh.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect(),
    )
}

#[test]
fn a_left_femur_is_the_mirrored_right_one() {
    let (mesh, medial, lateral) = synthetic_femur();
    let left = mirrored(&mesh);
    let (frame, marks) = femur_construction(&left, Side::Left, &Isometry3::identity()).unwrap();
    // Medial of the left knee is at +z (the subject's right); Z still points right.
    let flip = |v: Vector3<f64>| [v.x, v.y, -v.z];
    assert!(
        close(marks.medial.centre_m, flip(medial), 1e-9),
        "{marks:?}"
    );
    assert!(
        close(marks.lateral.centre_m, flip(lateral), 1e-9),
        "{marks:?}"
    );
    assert!(close(frame.z, [0.0, 0.0, 1.0], 1e-9) && close(frame.x, [1.0, 0.0, 0.0], 1e-9));
    assert!(close(frame.y, [0.0, 1.0, 0.0], 1e-9), "{frame:?}");
    // Read as a right knee the frame is the same (Z to the right) but the condyles swap names.
    let (as_right, marks) = femur_construction(&left, Side::Right, &Isometry3::identity()).unwrap();
    assert!(close(as_right.z, frame.z, 1e-12) && close(as_right.origin_m, frame.origin_m, 1e-12));
    assert!((marks.medial.radius_m - 0.021).abs() < 1e-9, "{marks:?}");
}

/// Two flat compartments at y = 0 (centres z = ∓21 mm, radius 12 mm), an eminence ridge between and a shaft
/// below, in the true frame.
fn synthetic_tibia() -> TriMesh {
    let (mut v, mut t) = (Vec::<[f64; 3]>::new(), Vec::<[u32; 3]>::new());
    let mut disc = |c: Vector3<f64>, r: f64| {
        let base = v.len() as u32;
        v.push(c.into());
        let n = 64usize;
        for ring in 1..=8 {
            for j in 0..n {
                let ph = std::f64::consts::TAU * j as f64 / n as f64;
                let rr = r * ring as f64 / 8.0;
                v.push((c + Vector3::new(rr * ph.cos(), 0.0, rr * ph.sin())).into());
            }
        }
        let at = |ring: usize, j: usize| base + 1 + ((ring - 1) * n + j % n) as u32;
        for j in 0..n {
            t.push([base, at(1, j + 1), at(1, j)]);
        }
        for ring in 1..8 {
            for j in 0..n {
                t.push([at(ring, j), at(ring, j + 1), at(ring + 1, j)]);
                t.push([at(ring, j + 1), at(ring + 1, j + 1), at(ring + 1, j)]);
            }
        }
    };
    disc(Vector3::new(0.0, 0.0, -0.021), 0.012);
    disc(Vector3::new(0.0, 0.0, 0.021), 0.012);
    // The eminence: a steep tent along x at |z| < 4 mm (normals far from proximal).
    let base = v.len() as u32;
    for x in [-0.01, 0.01] {
        v.push([x, 0.0, -0.004]);
        v.push([x, 0.008, 0.0]);
        v.push([x, 0.0, 0.004]);
    }
    t.extend([[base, base + 1, base + 3], [base + 1, base + 4, base + 3]]);
    t.extend([
        [base + 1, base + 2, base + 4],
        [base + 2, base + 5, base + 4],
    ]);
    add_cylinder(&mut v, &mut t, Vector3::new(0.0, -0.12, 0.0), 0.02, 0.1);
    TriMesh::new(v, t)
}

#[test]
fn tibia_frame_of_two_plateaus_an_eminence_and_a_shaft() {
    let mesh = synthetic_tibia();
    let pose = some_pose();
    let placed = moved(&mesh, &pose);
    let (frame, marks) = tibia_construction(&placed, Side::Right, &pose).unwrap();
    let d = frame_difference(&frame.to_isometry(), &pose);
    assert!(d.offset_m < 1e-9 && d.angle_deg < 1e-7, "{d:?} {marks:?}");
    let p = |v: [f64; 3]| -> [f64; 3] { (pose * Point3::from(Vector3::from(v))).coords.into() };
    assert!(
        close(marks.medial_centre_m, p([0.0, 0.0, -0.021]), 1e-9),
        "{marks:?}"
    );
    assert!((marks.plateau_width_m - 0.066).abs() < 1e-9, "{marks:?}");
    // A hint tilted 10° about x (the ML direction of the plateau is then not perpendicular to
    // the hint's Y): Y follows the hint, Z is the centres' direction made perpendicular to it.
    let tilt = pose * Isometry3::rotation(Vector3::x() * 10f64.to_radians());
    let tilted = tibia_frame(&placed, Side::Right, &tilt).unwrap();
    let y = tilt.rotation * Vector3::y();
    assert!(close(tilted.y, y.into(), 1e-12), "{tilted:?}");
    let across = pose.rotation * Vector3::z();
    let expected_z = (across - y * across.dot(&y)).normalize();
    assert!(close(tilted.z, expected_z.into(), 1e-9), "{tilted:?}");
    // Left: mirrored mesh, mirrored answer.
    let left = tibia_frame(&mirrored(&mesh), Side::Left, &Isometry3::identity()).unwrap();
    let d = frame_difference(&left.to_isometry(), &Isometry3::identity());
    assert!(d.offset_m < 1e-9 && d.angle_deg < 1e-7, "{d:?}");
}

#[test]
fn meshes_without_landmarks_are_refused() {
    // A lone sphere: one condyle only, the halves are halves of one sphere (centres coincide).
    let (mut v, mut t) = (Vec::new(), Vec::new());
    add_sphere(&mut v, &mut t, Vector3::zeros(), 0.02, 0.0);
    let e = femur_frame(&TriMesh::new(v, t), Side::Right, &Isometry3::identity()).unwrap_err();
    assert!(matches!(e, AnatomyError::Implausible { .. }), "{e}");
    // A shaft only: no posterior-distal vertices, no plateau.
    let (mut v, mut t) = (Vec::new(), Vec::new());
    add_cylinder(&mut v, &mut t, Vector3::zeros(), 0.02, 0.1);
    let shaft = TriMesh::new(v, t);
    let e = femur_frame(&shaft, Side::Right, &Isometry3::identity()).unwrap_err();
    assert!(matches!(e, AnatomyError::TooFewPoints { .. }), "{e}");
    assert!(
        e.to_string().contains("medial posterior-condyle vertices"),
        "{e}"
    );
    let e = tibia_frame(&shaft, Side::Right, &Isometry3::identity()).unwrap_err();
    assert!(e.to_string().contains("plateau vertices"), "{e}");
    let mut bad = shaft.clone();
    bad.vertices_m[3][0] = f64::INFINITY;
    let e = tibia_frame(&bad, Side::Right, &Isometry3::identity()).unwrap_err();
    assert_eq!(
        e,
        AnatomyError::NonFinite {
            what: "vertex",
            index: 3
        }
    );
}

// --- Real meshes ----------------------------------------------------------------------------

fn report(what: &str, frame: &Frame, hint: &Isometry3<f64>) -> FrameDifference {
    let d = frame_difference(&frame.to_isometry(), hint);
    let o = frame.origin_m.map(|v| v * 1e3);
    eprintln!(
        "{what}: origin ({:.2}, {:.2}, {:.2}) mm, {:.2} mm and {:.2}° from the hint \
         (X {:.2}°, Y {:.2}°, Z {:.2}°)",
        o[0],
        o[1],
        o[2],
        d.offset_m * 1e3,
        d.angle_deg,
        d.axis_angles_deg[0],
        d.axis_angles_deg[1],
        d.axis_angles_deg[2]
    );
    d
}

#[test]
fn frames_of_the_real_bones_and_implants_are_near_their_hint_frames() {
    let lf = data_or_skip!("lenhart2015/lenhart2015-R-femur-subchondral-bone.stl");
    let lt = data_or_skip!("lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl");
    let df = data_or_skip!("gc6-dm/Femoral_Component_contact.stl");
    let dt = data_or_skip!("gc6-dm/Tibial_Insert_contact.stl");
    let read = |p| crate::io::stl::read_mesh(p, LengthUnit::Metre).unwrap();
    let identity = Isometry3::identity();
    // The OpenSim bodies and the implant frames (turned into genu's axes) are knee frames up to
    // a few degrees and centimetres: the frames must land near them, Z lateral, Y proximal.
    let implant = implant_to_genu().inverse();
    let cases = [
        (
            "lenhart femur (OpenSim femur_distal_r)",
            read(&lf),
            identity,
            true,
        ),
        (
            "lenhart tibia (OpenSim tibia_proximal_r)",
            read(&lt),
            identity,
            false,
        ),
        (
            "DM femoral component (implant frame)",
            read(&df),
            implant,
            true,
        ),
        (
            "DM tibial insert (implant frame)",
            read(&dt),
            implant,
            false,
        ),
    ];
    for (what, mesh, hint, is_femur) in cases {
        let frame = if is_femur {
            let (frame, marks) = femur_construction(&mesh, Side::Right, &hint).unwrap();
            eprintln!(
                "{what}: condyle spheres r = {:.1} / {:.1} mm (rms {:.2} / {:.2} mm, {} / {} \
                 vertices), centres {:.1} mm apart",
                marks.medial.radius_m * 1e3,
                marks.lateral.radius_m * 1e3,
                marks.medial.rms_m * 1e3,
                marks.lateral.rms_m * 1e3,
                marks.vertices.0,
                marks.vertices.1,
                (Vector3::from(marks.medial.centre_m) - Vector3::from(marks.lateral.centre_m))
                    .norm()
                    * 1e3
            );
            frame
        } else {
            let (frame, marks) = tibia_construction(&mesh, Side::Right, &hint).unwrap();
            eprintln!(
                "{what}: plateau width {:.1} mm, compartment centres {:.1} mm apart ({} / {} \
                 vertices)",
                marks.plateau_width_m * 1e3,
                (Vector3::from(marks.medial_centre_m) - Vector3::from(marks.lateral_centre_m))
                    .norm()
                    * 1e3,
                marks.vertices.0,
                marks.vertices.1
            );
            frame
        };
        let d = report(what, &frame, &hint);
        assert!(d.offset_m < 0.03 && d.angle_deg < 6.0, "{what}: {d:?}");
    }
}
