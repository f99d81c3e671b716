use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::contour::{ContourField, mask_contour};
use super::eos::EosGeometry;
use super::projector::{Camera, Projector, triangulate};
use super::raster::{Mask, Window, silhouette};
use super::*;
use crate::io::mesh::TriMesh;
use crate::test_rng::Rng;

mod fit_tests;
mod icp_tests;
pub(crate) mod meshes;
mod register_tests;

use meshes::{box_mesh, icosphere};

fn eos() -> EosGeometry {
    EosGeometry::default_installation()
}

#[test]
fn the_documented_installation_is_the_one_in_the_notes() {
    let g = eos();
    let (f, l) = (&g.frontal, &g.lateral);
    assert_eq!(
        (f.columns, f.rows, l.columns, l.rows),
        (1897, 3000, 1764, 3000)
    );
    for (v, sid) in [(f, 0.987), (l, 0.918)] {
        assert!((v.source_to_isocentre_m - sid).abs() < 1e-12);
        assert!((v.source_to_detector_m - 1.3).abs() < 1e-12);
        assert!((v.column_pitch_m - 0.179363e-3).abs() < 1e-15);
        assert!((v.row_pitch_m - 0.179363e-3).abs() < 1e-15);
        // The detector is 450 mm wide (registration.md §0): columns × physical pitch.
        let width_mm = f64::from(v.columns) * v.detector_pitch_m() * 1e3;
        assert!((width_mm - 448.1).abs() < 0.5, "{width_mm}");
        // The isocentre is on the centre of the middle column and row.
        let uv = v.project(&Vector3::zeros()).unwrap();
        assert!(
            (uv[0] - f64::from(v.columns) / 2.0).abs() < 1e-12 && (uv[1] - 1500.0).abs() < 1e-12
        );
    }
}

#[test]
fn eos_projection_is_a_fan_horizontally_and_parallel_vertically() {
    let g = eos();
    let f = &g.frontal;
    // Frontal: depth x, across z. u − u0 = z·SID/(λ(SID + x)), v − v0 = −y/λ.
    let p = Vector3::new(0.05, 0.12, -0.03);
    let uv = f.project(&p).unwrap();
    let expected_u = f.isocentre_column + p.z * 0.987 / (0.179363e-3 * (0.987 + p.x));
    assert!((uv[0] - expected_u).abs() < 1e-9);
    assert!((uv[1] - (1500.0 - 0.12 / 0.179363e-3)).abs() < 1e-9);
    // v does not depend on depth or across position; u does not depend on height.
    let q = Vector3::new(-0.08, 0.12, 0.04);
    assert!((f.project(&q).unwrap()[1] - uv[1]).abs() < 1e-12);
    let r = Vector3::new(0.05, -0.2, -0.03);
    assert!((f.project(&r).unwrap()[0] - uv[0]).abs() < 1e-12);
    // Magnification SID/(SID + d).
    assert!((f.magnification(0.1) - 0.987 / 1.087).abs() < 1e-15);
    // Lateral: depth z, columns along −x.
    let l = &g.lateral;
    let uv = l.project(&p).unwrap();
    let expected_u = l.isocentre_column - p.x * 0.918 / (0.179363e-3 * (0.918 + p.z));
    assert!((uv[0] - expected_u).abs() < 1e-9);
    // Behind the source: no image.
    assert!(f.project(&Vector3::new(-1.0, 0.0, 0.0)).is_none());
}

fn check_jacobian(view: &dyn Projector, p: Vector3<f64>) {
    let (_, jac) = view.project_with_jacobian(&p).unwrap();
    let h = 1e-7;
    for k in 0..3 {
        let mut dp = Vector3::zeros();
        dp[k] = h;
        let a = view.project(&(p + dp)).unwrap();
        let b = view.project(&(p - dp)).unwrap();
        for r in 0..2 {
            let fd = (a[r] - b[r]) / (2.0 * h);
            assert!(
                (fd - jac[(r, k)]).abs() <= 1e-6 * fd.abs().max(1.0),
                "{}: ∂{}/∂p{k}: analytic {} vs central difference {fd}",
                view.name(),
                ["u", "v"][r],
                jac[(r, k)]
            );
        }
    }
}

fn pinhole() -> Pinhole {
    let text = r#"
[[camera]]
name = "fluoro"
columns = 1024
rows = 768
fx-px = 4100.0
fy-px = 4000.0
cx-px = 511.0
cy-px = 383.0
skew = 2.0
pixel-centre = "integer"
rotation = [0.8, 0.0, -0.6, 0.0, 1.0, 0.0, 0.6, 0.0, 0.8]
translation-mm = [10.0, -20.0, 1100.0]
"#;
    match geometry::parse_geometry(text, "test").unwrap().remove(0) {
        Camera::Pinhole(c) => c,
        Camera::Eos(_) => unreachable!(),
    }
}

#[test]
fn projector_jacobians_match_central_differences() {
    let g = eos();
    let cam = pinhole();
    for p in [
        Vector3::new(0.01, 0.02, 0.03),
        Vector3::new(-0.07, -0.2, 0.05),
        Vector3::new(0.12, 0.1, -0.09),
    ] {
        check_jacobian(&g.frontal, p);
        check_jacobian(&g.lateral, p);
        check_jacobian(&cam, p);
    }
}

#[test]
fn rays_pass_through_the_points_they_image_and_triangulate_back() {
    let g = eos();
    let cam = pinhole();
    let mut rng = Rng(3);
    for _ in 0..50 {
        let p = Vector3::new(
            rng.uniform(-0.1, 0.1),
            rng.uniform(-0.25, 0.25),
            rng.uniform(-0.1, 0.1),
        );
        let mut rays = Vec::new();
        for view in [&g.frontal as &dyn Projector, &g.lateral, &cam] {
            let uv = view.project(&p).unwrap();
            let (o, d) = view.ray(uv);
            // Distance from p to the ray, and the ray starts at the source of p.
            let off = (p - o) - d * d.dot(&(p - o));
            assert!(off.norm() < 1e-12, "{}: {}", view.name(), off.norm());
            assert!((o - view.source_for(&p)).norm() < 1e-12);
            rays.push((o, d));
        }
        // Frontal + lateral triangulation round trip (registration.md §6.3-1: < 1e-9 mm).
        let q = triangulate(&rays[..2]).unwrap();
        assert!((q - p).norm() < 1e-12, "{}", (q - p).norm());
    }
    assert!(triangulate(&[(Vector3::zeros(), Vector3::x())]).is_none());
}

#[test]
fn an_opencv_principal_point_is_half_a_pixel_off_genus() {
    let cam = pinhole();
    assert_eq!((cam.cx_px, cam.cy_px), (511.5, 383.5));
    // The camera centre projects nowhere; the principal axis hits the principal point.
    let c = cam.centre_m();
    let axis = cam.scanner_to_camera.rotation.inverse() * Vector3::z();
    let uv = cam.project(&(c + axis * 0.9)).unwrap();
    assert!((uv[0] - 511.5).abs() < 1e-9 && (uv[1] - 383.5).abs() < 1e-9);
}

#[test]
fn geometry_files_are_checked() {
    let bad = [
        (
            "[frontal]\nsource-to-isocentre-mm = 987.0\n",
            "missing field",
        ),
        (
            &geometry_text("source-to-detector-mm = 900.0"),
            "source-to-detector-mm",
        ),
        (&geometry_text("columns-along = \"+x\""), "perpendicular"),
        (&geometry_text("pitch-mm = 0.1"), "unknown field"),
        ("", "no view"),
    ];
    for (text, needle) in bad {
        let err = geometry::parse_geometry(text, "eos-test.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("eos-test.toml"), "{err}");
        assert!(err.contains(needle), "{err} lacks {needle}");
    }
    let ok = geometry::parse_geometry(eos::DEFAULT_EOS_TOML, "eos.toml").unwrap();
    assert_eq!(ok.len(), 2);
    assert_eq!(ok[1].name(), "lateral");
}

/// The frontal view of the default file with one line changed or added.
fn geometry_text(line: &str) -> String {
    let key = line.split(" = ").next().unwrap();
    let mut out = String::from("[frontal]\n");
    let mut replaced = false;
    for l in [
        "source-to-isocentre-mm = 987.0",
        "source-to-detector-mm = 1300.0",
        "column-pitch-mm = 0.179363",
        "row-pitch-mm = 0.179363",
        "columns = 1897",
        "rows = 3000",
        "beam = \"+x\"",
        "columns-along = \"+z\"",
    ] {
        if l.starts_with(key) {
            out.push_str(line);
            replaced = true;
        } else {
            out.push_str(l);
        }
        out.push('\n');
    }
    if !replaced {
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// The columns set in row `j`, as a range `(first, last)`.
fn row_span(mask: &Mask, j: i64) -> Option<(i64, i64)> {
    let w = mask.window();
    let set: Vec<i64> = (w.x0..w.x1).filter(|&i| mask.get(i, j) != 0).collect();
    Some((*set.first()?, *set.last()?))
}

#[test]
fn a_triangle_covers_the_pixels_whose_centre_it_contains() {
    // Pins genu's pixel convention: pixel i covers [i, i+1), centre i + ½.
    for (shift, first_col) in [(0.0, 10), (0.49, 10), (0.51, 11), (-0.49, 10), (-0.51, 9)] {
        let mut m = Mask::new(Window {
            x0: 0,
            y0: 0,
            x1: 40,
            y1: 20,
        });
        let (u0, u1, v0, v1) = (10.0 + shift, 20.0 + shift, 5.0, 8.0);
        m.fill_triangle([u0, v0], [u1, v0], [u1, v1]);
        m.fill_triangle([u0, v0], [u1, v1], [u0, v1]);
        assert_eq!(m.count(), 30, "shift {shift}");
        for j in 0..20 {
            let expect = (5..8).contains(&j).then_some((first_col, first_col + 9));
            assert_eq!(row_span(&m, j), expect, "shift {shift}, row {j}");
        }
    }
    // Edges through pixel centres count (inclusive), a window clips.
    let mut m = Mask::new(Window {
        x0: 3,
        y0: 3,
        x1: 6,
        y1: 6,
    });
    m.fill_triangle([0.5, 0.5], [10.5, 0.5], [0.5, 10.5]);
    assert_eq!(m.get(3, 3), 1);
    assert_eq!(m.get(5, 5), 1); // centre (5.5, 5.5): on the hypotenuse u + v = 11
    assert_eq!(m.get(6, 4), 0); // outside the window
}

#[test]
fn the_eos_silhouette_of_a_box_is_exact() {
    // Frontal view: columns from the near (smaller depth) vertical edges, rows 1:1.
    let g = eos();
    let f = &g.frontal;
    let (x0, x1, y0, y1, z0, z1) = (-0.021, 0.033, -0.0401, 0.0523, -0.0177, 0.0291);
    let mesh = box_mesh([x0, y0, z0], [x1, y1, z1]);
    let window = Window::image(f.size());
    let mask = silhouette(&mesh, &Isometry3::identity(), f, window, 1.0);
    let k = f.source_to_isocentre_m / f.column_pitch_m;
    let u_lo = f.isocentre_column + k * z0 / (f.source_to_isocentre_m + x0);
    let u_hi = f.isocentre_column + k * z1 / (f.source_to_isocentre_m + x0);
    let v_lo = f.isocentre_row - y1 / f.row_pitch_m;
    let v_hi = f.isocentre_row - y0 / f.row_pitch_m;
    // Boundaries away from pixel centres, so that the set is exact.
    for b in [u_lo, u_hi, v_lo, v_hi] {
        assert!(((b - 0.5).fract() - 0.5).abs() < 0.49, "{b}");
    }
    let cols = ((u_lo - 0.5).ceil() as i64, (u_hi - 0.5).floor() as i64);
    let rows = ((v_lo - 0.5).ceil() as i64, (v_hi - 0.5).floor() as i64);
    let expected = (cols.1 - cols.0 + 1) * (rows.1 - rows.0 + 1);
    assert_eq!(mask.count() as i64, expected);
    for j in rows.0..=rows.1 {
        assert_eq!(row_span(&mask, j), Some(cols), "row {j}");
    }
}

#[test]
fn the_eos_silhouette_of_a_sphere_matches_its_tangent_cone_row_by_row() {
    // A sphere on the central ray at depth d: in row y the slice is a circle of radius
    // ρ = √(r² − (y − y_c)²) seen from the source at D = SID + d, whose tangents span
    // ±SID·ρ/√(D² − ρ²) on the isocentre plane. The icosphere is inscribed (sagitta ≈ 0.01 px),
    // so only rows whose analytic edge is within 0.05 px of a pixel centre may differ.
    let g = eos();
    let f = &g.frontal;
    let (r, d, yc) = (0.02, 0.04, 0.0131);
    let sphere = icosphere(6, r);
    let pose = Isometry3::translation(d, yc, 0.0);
    let mask = silhouette(&sphere, &pose, f, Window::image(f.size()), 1.0);
    let sid = f.source_to_isocentre_m;
    let mut checked = 0;
    for j in 1300..1700 {
        let y = (f.isocentre_row - (j as f64 + 0.5)) * f.row_pitch_m;
        let rho2 = r * r - (y - yc).powi(2);
        let span = row_span(&mask, j);
        if rho2 <= 0.0 {
            let edge_px = ((y - yc).abs() - r) / f.row_pitch_m;
            assert!(span.is_none() || edge_px < 0.05, "row {j}");
            continue;
        }
        let rho = rho2.sqrt();
        let half = sid * rho / ((sid + d).powi(2) - rho2).sqrt() / f.column_pitch_m;
        let (lo, hi) = (f.isocentre_column - half, f.isocentre_column + half);
        let near_centre = |b: f64| ((b - 0.5) - (b - 0.5).round()).abs() < 0.05;
        let expect = ((lo - 0.5).ceil() as i64, (hi - 0.5).floor() as i64);
        match span {
            Some(s) if s == expect => checked += 1,
            Some(s) => assert!(
                near_centre(lo) || near_centre(hi),
                "row {j}: {s:?} vs analytic {expect:?} ({lo:.3}..{hi:.3})"
            ),
            None => assert!(half < 0.6, "row {j}: empty, analytic half-width {half} px"),
        }
    }
    assert!(checked > 180, "{checked} rows matched exactly");
}

#[test]
fn the_contour_field_of_a_disc_is_its_distance_to_the_circle() {
    // A binary mask knows its edge only to within its pixel steps: where the edge runs nearly
    // along a row or column, a whole run of pixels sits on one side while the true edge moves
    // by up to a pixel. So the trace is within ½ px of the circle everywhere, RMS below 0.2 px,
    // and its mean is inside by the smoothing's curvature bias σ²/2R plus the chords' sagitta,
    // about 0.012 px at R = 32 px (bound: 0.03 px = 0.005 mm).
    let (cu, cv, radius) = (60.3, 57.8, 31.7);
    let mut m = Mask::new(Window {
        x0: 0,
        y0: 0,
        x1: 128,
        y1: 120,
    });
    for j in 0..120 {
        for i in 0..128 {
            let (u, v) = (i as f64 + 0.5, j as f64 + 0.5);
            if (u - cu).powi(2) + (v - cv).powi(2) <= radius * radius {
                m.set(i, j, 1);
            }
        }
    }
    let image = Window::image((128, 120));
    let segments = mask_contour(&m, image);
    let radial: Vec<f64> = segments
        .iter()
        .flatten()
        .map(|p| ((p[0] - cu).powi(2) + (p[1] - cv).powi(2)).sqrt() - radius)
        .collect();
    let mean = radial.iter().sum::<f64>() / radial.len() as f64;
    let rms = (radial.iter().map(|r| r * r).sum::<f64>() / radial.len() as f64).sqrt();
    let worst = radial.iter().fold(0.0_f64, |m, r| m.max(r.abs()));
    assert!(
        worst < 0.5 && mean.abs() < 0.03 && rms < 0.2,
        "{worst} {mean} {rms}"
    );
    // The field is the distance to that trace: checked against brute force over its segments,
    // on, outside and inside the circle, in the band and beyond it.
    let field = ContourField::new(segments.clone(), image).unwrap();
    let brute = |p: [f64; 2]| {
        segments
            .iter()
            .map(|[a, b]| {
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let t = (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / (ex * ex + ey * ey))
                    .clamp(0.0, 1.0);
                ((p[0] - a[0] - t * ex).powi(2) + (p[1] - a[1] - t * ey).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let n = 720;
    for k in 0..n {
        let a = k as f64 / n as f64 * std::f64::consts::TAU;
        let (c, s) = (a.cos(), a.sin());
        for off in [0.0, 1.0, -1.0, 2.5, -2.5] {
            let p = [cu + (radius + off) * c, cv + (radius + off) * s];
            let (d, grad) = field.distance(p);
            assert!((d - brute(p)).abs() < 1e-9, "{d} vs {}", brute(p));
            if off.abs() > 0.9 {
                // The gradient points away from the trace, along the radius within the trace's
                // wobble (its ½ px steps seen from 1 px away: within 37°).
                assert!(off.signum() * (grad[0] * c + grad[1] * s) > 0.8, "{grad:?}");
            }
        }
        // Beyond the band: the distance to a segment near the one the feature transform names.
        let p = [cu + (radius + 12.0) * c, cv + (radius + 12.0) * s];
        let (d, _) = field.distance(p);
        let b = brute(p);
        assert!(d >= b - 1e-9 && d - b < 0.01, "{d} vs {b}");
    }
    // Outside the window the field keeps growing.
    assert!(field.distance([-50.0, 60.0]).0 > 70.0);
}

#[test]
fn contours_stop_at_the_image_border() {
    // A mask running off the image has no contour along the border (the field of view).
    let image = Window::image((20, 20));
    let mut m = Mask::new(image);
    for j in 0..20 {
        for i in 10..20 {
            m.set(i, j, 1);
        }
    }
    let segments = mask_contour(&m, image);
    assert!(!segments.is_empty());
    assert!(
        segments
            .iter()
            .flatten()
            .all(|p| (p[0] - 10.0).abs() < 1e-12)
    );
}

#[test]
fn morphology_moves_a_disc_edge_by_its_radius() {
    let window = Window {
        x0: 0,
        y0: 0,
        x1: 100,
        y1: 100,
    };
    let mut m = Mask::new(window);
    for j in 0..100 {
        for i in 0..100 {
            if ((i as f64 - 49.5).powi(2) + (j as f64 - 49.5).powi(2)).sqrt() <= 30.0 {
                m.set(i, j, 1);
            }
        }
    }
    let area = |m: &Mask| m.count() as f64;
    let disc = |r: f64| std::f64::consts::PI * r * r;
    for (k, grown) in [(1.0, m.dilate(1.0)), (2.0, m.dilate(2.0))] {
        let rel = area(&grown) / disc(30.0 + k);
        assert!((rel - 1.0).abs() < 0.02, "dilate {k}: {rel}");
    }
    for (k, shrunk) in [(1.0, m.erode(1.0)), (2.0, m.erode(2.0))] {
        let rel = area(&shrunk) / disc(30.0 - k);
        assert!((rel - 1.0).abs() < 0.02, "erode {k}: {rel}");
    }
    // A hole is filled, a speck dropped.
    let mut n = m.clone();
    n.set(50, 50, 0);
    n.set(2, 2, 1);
    let clean = n.largest_component().fill_holes();
    assert_eq!(clean, m);
}

/// A pose whose mesh centroid is at `at`, rotated by `omega` (rotation vector).
fn placed(mesh: &TriMesh, at: Vector3<f64>, omega: Vector3<f64>) -> Isometry3<f64> {
    let c = SilhouetteMesh::new(mesh).centroid_m();
    Translation3::from(at) * UnitQuaternion::from_scaled_axis(omega) * Translation3::from(-c)
}

/// The masks of `mesh` at `pose` in both EOS views, as targets.
fn eos_targets(mesh: &TriMesh, pose: &Isometry3<f64>, views: &[Camera]) -> Vec<Target> {
    synthetic::render_targets(mesh, pose, views, 250).unwrap()
}

fn eos_cameras() -> Vec<Camera> {
    let g = eos();
    vec![Camera::Eos(g.frontal), Camera::Eos(g.lateral)]
}

/// Translation (mm, at the centroid) and rotation (deg) between two poses of a mesh.
fn pose_error(mesh: &TriMesh, a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let c = Point3::from(SilhouetteMesh::new(mesh).centroid_m());
    (
        (a * c - b * c).norm() * 1e3,
        a.rotation.angle_to(&b.rotation).to_degrees(),
    )
}

#[test]
fn a_sphere_is_found_to_a_micrometre_and_its_rotations_are_flagged() {
    let sphere = icosphere(5, 0.02);
    let views = eos_cameras();
    let truth = Isometry3::translation(0.011, -0.006, 0.004);
    let targets = eos_targets(&sphere, &truth, &views);
    let v: Vec<View<'_>> = views
        .iter()
        .zip(&targets)
        .map(|(c, t)| View {
            camera: c,
            target: t,
        })
        .collect();
    let settings = FitSettings {
        restarts: 0,
        ..FitSettings::default()
    };
    let model = Model::new(&sphere, &settings, 0.179363e-3);
    let start = Isometry3::translation(0.014, -0.009, 0.0);
    let fit = register(&model, &v, &start, &settings).unwrap();
    let (t_mm, _) = pose_error(&sphere, &fit.pose, &truth);
    assert!(t_mm < 0.005, "{t_mm} mm");
    // The three rotations of a sphere are not seen; the translations are.
    assert_eq!(fit.conditioning.weak.len(), 3, "{:?}", fit.conditioning);
    for w in &fit.conditioning.weak {
        assert!(Vector3::from(w.rotation).norm() > 0.99, "{}", w.description);
    }
    // The pixel convention matters: the same fit with the model's views half a pixel off
    // (u0 + ½, i.e. pixel centres at integers) lands about half a pixel, 0.09 mm at the
    // isocentre, off along the columns' direction (z frontal, −x lateral).
    let shifted: Vec<Camera> = views
        .iter()
        .map(|c| match c {
            Camera::Eos(e) => {
                let mut e = e.clone();
                e.isocentre_column += 0.5;
                Camera::Eos(e)
            }
            Camera::Pinhole(_) => unreachable!(),
        })
        .collect();
    let v2: Vec<View<'_>> = shifted
        .iter()
        .zip(&targets)
        .map(|(c, t)| View {
            camera: c,
            target: t,
        })
        .collect();
    let biased = register(&model, &v2, &start, &settings).unwrap();
    let shift = (biased.pose.translation.vector - truth.translation.vector) * 1e3;
    let half_px_mm = 0.5 * 0.179363;
    assert!((shift.z + half_px_mm).abs() < 0.015, "{shift:?}");
    assert!((shift.x - half_px_mm).abs() < 0.015, "{shift:?}");
    assert!(shift.y.abs() < 0.005, "{shift:?}");
}

#[test]
fn a_box_is_found_from_five_millimetres_and_five_degrees() {
    let mesh = box_mesh([-0.03, -0.05, -0.02], [0.02, 0.04, 0.035]);
    let views = eos_cameras();
    let truth = placed(
        &mesh,
        Vector3::new(0.003, 0.01, -0.002),
        Vector3::new(0.1, 0.3, -0.2),
    );
    let targets = eos_targets(&mesh, &truth, &views);
    let v: Vec<View<'_>> = views
        .iter()
        .zip(&targets)
        .map(|(c, t)| View {
            camera: c,
            target: t,
        })
        .collect();
    let settings = FitSettings::default();
    let model = Model::new(&mesh, &settings, 0.179363e-3);
    let c = SilhouetteMesh::new(&mesh).centroid_m();
    let start = fit::perturbed(
        &truth,
        c,
        &(Vector3::new(1.0, -1.0, 1.0).normalize() * 5f64.to_radians()),
        &(Vector3::new(-1.0, 2.0, 1.0).normalize() * 0.005),
    );
    let fit = register(&model, &v, &start, &settings).unwrap();
    let (t, r) = pose_error(&mesh, &fit.pose, &truth);
    // The observed silhouette's corners are rounded by the pixels (and the contour's ⅔-pixel
    // smoothing); with only six edges per view that is worth up to about ¼ pixel, 0.045 mm.
    assert!(t < 0.045 && r < 0.02, "{t} mm {r}°");
    assert!(fit.conditioning.weak.is_empty());
    assert!(fit.converged);
    // A binary mask places a slanted edge only to within its pixel steps (uniform in ±½ px:
    // RMS 0.29 px), which the contour's light smoothing does not remove along long steps.
    assert!(fit.views.iter().all(|v| v.rms_px < 0.35), "{:?}", fit.views);
}

#[test]
fn bad_fit_inputs_are_errors() {
    let sphere = icosphere(3, 0.02);
    let views = eos_cameras();
    let targets = eos_targets(&sphere, &Isometry3::identity(), &views);
    let v: Vec<View<'_>> = views
        .iter()
        .zip(&targets)
        .map(|(c, t)| View {
            camera: c,
            target: t,
        })
        .collect();
    let settings = FitSettings::default();
    let model = Model::new(&sphere, &settings, 0.179363e-3);
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    let err = register(&model, &v, &nan, &settings).unwrap_err();
    assert!(
        matches!(err, RegistrationError::NonFinitePose { .. }),
        "{err}"
    );
    // 2 m to the side: the frontal view sees nothing.
    let away = Isometry3::translation(0.0, 0.0, 2.0);
    let err = register(&model, &v, &away, &settings)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("frontal") && err.contains("does not see the bone"),
        "{err}"
    );
    let bad = FitSettings {
        levels: vec![],
        ..FitSettings::default()
    };
    let err = register(&model, &v, &Isometry3::identity(), &bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("levels"), "{err}");
    // An empty mask has no contour.
    let empty = Mask::new(Window::image((10, 10)));
    let err = Target::from_mask(&empty, (10, 10), 5, "empty.png")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("empty.png") && err.contains("empty mask"),
        "{err}"
    );
}

#[test]
fn kabsch_and_umeyama_recover_known_transforms() {
    let mut rng = Rng(11);
    let pts: Vec<Vector3<f64>> = (0..30)
        .map(|_| {
            Vector3::new(
                rng.uniform(-0.05, 0.05),
                rng.uniform(-0.05, 0.05),
                rng.uniform(-0.05, 0.05),
            )
        })
        .collect();
    let rot = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.2, 0.7));
    let t = Vector3::new(0.1, -0.02, 0.3);
    for (scale, with_scale) in [(1.0, false), (1.37, true)] {
        let target: Vec<Vector3<f64>> = pts.iter().map(|p| rot * p * scale + t).collect();
        let fit = rigid::fit_points(&pts, &target, None, with_scale, "test").unwrap();
        assert!(fit.transform.rotation.angle_to(&rot) < 1e-12);
        assert!((fit.transform.translation_m - t).norm() < 1e-12);
        assert!((fit.transform.scale - scale).abs() < 1e-12);
        assert!(fit.rms_m < 1e-12);
    }
    // A mirrored target still gives a rotation (det +1), not a reflection.
    let mirrored: Vec<Vector3<f64>> = pts.iter().map(|p| Vector3::new(-p.x, p.y, p.z)).collect();
    let fit = rigid::fit_points(&pts, &mirrored, None, false, "mirror").unwrap();
    let r = fit.transform.rotation.to_rotation_matrix().into_inner();
    assert!((r.determinant() - 1.0).abs() < 1e-12);
    assert!(fit.rms_m > 0.005);
    // Weights: a zero-weight outlier does not move the fit.
    let mut noisy: Vec<Vector3<f64>> = pts.iter().map(|p| rot * p + t).collect();
    noisy[0] += Vector3::new(0.1, 0.0, 0.0);
    let mut w = vec![1.0; pts.len()];
    w[0] = 0.0;
    let fit = rigid::fit_points(&pts, &noisy, Some(&w), false, "weights").unwrap();
    assert!(fit.transform.rotation.angle_to(&rot) < 1e-12);
    // Collinear points leave a rotation free: an error, not a pose.
    let line: Vec<Vector3<f64>> = (0..5)
        .map(|k| Vector3::new(k as f64 * 0.01, 0.0, 0.0))
        .collect();
    let err = rigid::fit_points(&line, &line, None, false, "line")
        .unwrap_err()
        .to_string();
    assert!(err.contains("one line"), "{err}");
    let err = rigid::fit_points(&pts[..2], &pts[..2], None, false, "two")
        .unwrap_err()
        .to_string();
    assert!(err.contains("at least 3"), "{err}");
    let _ = HashMap::<u8, u8>::new();
}
