use super::*;
use crate::contact_points::trajectory::FitError;
use genu_core::contact::Site;

fn model() -> SppModel {
    SppModel::new(SppGeometry::feikes2003()).unwrap()
}

fn solved() -> SppTrajectory {
    feikes2003_trajectory().unwrap()
}

/// A site's solved point (Site::ALL order).
fn point(pose: &SppPose, site: usize) -> [f64; 3] {
    [
        pose.medial.tibia_m,
        pose.medial.femur_m,
        pose.lateral.tibia_m,
        pose.lateral.femur_m,
    ][site]
}

fn to_tibia(pose: &SppPose, p_femur_m: [f64; 3]) -> Vector3<f64> {
    pose.femur_to_tibia
        .transform_point(&Point3::from(v3(p_femur_m)))
        .coords
}

/// Flexion (deg) of a femur→tibia transform, ZXY of `R = R_femurᵀ R_tibia`, written out here
/// independently of the solver's parametrisation.
fn zxy_flexion_deg(femur_to_tibia: &Isometry3<f64>) -> f64 {
    let r = femur_to_tibia
        .rotation
        .to_rotation_matrix()
        .matrix()
        .transpose();
    -(-r[(0, 1)]).atan2(r[(1, 1)]).to_degrees()
}

#[test]
fn reference_radii_and_lengths_are_the_full_extension_distances() {
    let m = model();
    // Feikes 2003: medial 0.6 + 20.2 mm, lateral −0.6 + 20.2 mm.
    assert!((m.radii_m()[0] - 0.0208).abs() < 1e-15);
    assert!((m.radii_m()[1] - 0.0196).abs() < 1e-15);
    // ACL from (−27.8, 12.7, 5.0) to (0, −15.2, 0) mm, by hand.
    let acl = (27.8f64.powi(2) + 27.9f64.powi(2) + 5.0f64.powi(2)).sqrt() * 1e-3;
    assert!((m.ligament_lengths_m()[0] - acl).abs() < 1e-15);
    eprintln!(
        "SPP reference: radii {:.1} / {:.1} mm; ACL {:.2}, PCL {:.2}, MCL {:.2} mm",
        m.radii_m()[0] * 1e3,
        m.radii_m()[1] * 1e3,
        m.ligament_lengths_m()[0] * 1e3,
        m.ligament_lengths_m()[1] * 1e3,
        m.ligament_lengths_m()[2] * 1e3
    );
}

#[test]
fn full_extension_is_the_identity_pose() {
    let m = model();
    assert!(
        m.residuals_m(&Isometry3::identity())
            .iter()
            .all(|r| r.abs() < 1e-17)
    );
    let pose = &m.solve_path(&[0.0]).unwrap()[0];
    assert_eq!(pose.iterations, 0);
    assert!(pose.femur_to_tibia.translation.vector.norm() < 1e-18);
    assert!(pose.femur_to_tibia.rotation.angle() < 1e-15);
}

#[test]
fn jacobian_matches_central_differences() {
    let m = model();
    let h = 1e-6;
    for (flexion_deg, q) in [
        (0.0, Unknowns::zeros()),
        (40.0, Unknowns::new(0.05, -0.2, 0.003, -0.002, 0.001)),
        (95.0, Unknowns::new(-0.03, 0.3, -0.01, 0.004, -0.002)),
    ] {
        let f = f64::to_radians(flexion_deg);
        let (_, jac) = m.residuals_and_jacobian(f, &q);
        for j in 0..5 {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let d = (m.residuals_and_jacobian(f, &qp).0 - m.residuals_and_jacobian(f, &qm).0)
                / (2.0 * h);
            for i in 0..5 {
                // Central differences err by O(h²·|∂³Φ|) ≈ 1e-12·0.1 m; 1e-8 leaves room.
                assert!(
                    (jac[(i, j)] - d[i]).abs() < 1e-8,
                    "∂Φ{i}/∂q{j} at {flexion_deg}°: {} vs {}",
                    jac[(i, j)],
                    d[i]
                );
            }
        }
    }
}

#[test]
fn constraints_hold_to_1e_10_at_every_solved_flexion() {
    let m = model();
    let t = solved();
    assert_eq!(t.poses.len(), 101);
    let mut worst = 0.0f64;
    for pose in &t.poses {
        // Recomputed from the published transform, not from the solver's unknowns.
        let r = m.residuals_m(&pose.femur_to_tibia);
        let w = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(w <= 1e-10, "{}°: residuals {r:?}", pose.flexion_deg);
        worst = worst.max(w);
    }
    eprintln!("SPP: largest constraint residual over 0–100° = {worst:.2e} m");
}

#[test]
fn ligaments_keep_their_reference_lengths() {
    // The reference is recomputed from the raw Feikes attachments (identity pose at extension).
    let g = SppGeometry::feikes2003();
    let t = solved();
    for pose in &t.poses {
        for (name, l) in [("ACL", g.acl), ("PCL", g.pcl), ("MCL", g.mcl)] {
            let reference = (v3(l.femur_m) - v3(l.tibia_m)).norm();
            let now = (to_tibia(pose, l.femur_m) - v3(l.tibia_m)).norm();
            assert!(
                (now - reference).abs() <= 1e-10,
                "{name} at {}°: {now} vs {reference}",
                pose.flexion_deg
            );
        }
    }
}

#[test]
fn each_posture_has_the_requested_flexion() {
    for pose in &solved().poses {
        let got = zxy_flexion_deg(&pose.femur_to_tibia);
        // The project's convention in one place agrees on all three angles.
        let angles = crate::contact_points::pose::knee_angles_deg(&pose.femur_to_tibia);
        assert!((angles.flexion_deg - pose.flexion_deg).abs() < 1e-9);
        assert!((angles.adduction_deg - pose.adduction_deg).abs() < 1e-9);
        assert!((angles.rotation_deg - pose.internal_rotation_deg).abs() < 1e-9);
        assert!(
            (got - pose.flexion_deg).abs() < 1e-10,
            "{got} vs {}",
            pose.flexion_deg
        );
    }
}

#[test]
fn solved_path_is_continuous() {
    let m = model();
    let coarse: Vec<f64> = (0..=100).map(f64::from).collect();
    let fine: Vec<f64> = (0..=400).map(|k| f64::from(k) * 0.25).collect();
    let a = m.solve_path(&coarse).unwrap();
    let b = m.solve_path(&fine).unwrap();
    // Same branch whatever the step: the two continuations agree at the common angles.
    for (pa, pb) in a.iter().zip(b.iter().step_by(4)) {
        assert!((pa.flexion_deg - pb.flexion_deg).abs() < 1e-12);
        let dt =
            (pa.femur_to_tibia.translation.vector - pb.femur_to_tibia.translation.vector).norm();
        let dr = pa
            .femur_to_tibia
            .rotation
            .angle_to(&pb.femur_to_tibia.rotation);
        assert!(
            dt < 1e-10 && dr < 1e-10,
            "{}°: {dt} m, {dr} rad",
            pa.flexion_deg
        );
    }
    // No jumps: on the 0.25° path the pose changes little per step, and smoothly: the second
    // differences are a small fraction of the first (a smooth path has Δ²q ≈ q″h² against
    // Δq ≈ q′h; a jump of size J gives both ≈ J).
    let q = |p: &SppPose| {
        let t = p.femur_to_tibia.translation.vector * 1e3;
        [t.x, t.y, t.z, p.adduction_deg, p.internal_rotation_deg]
    };
    let qs: Vec<[f64; 5]> = b.iter().map(q).collect();
    let diff = |a: &[f64; 5], b: &[f64; 5]| -> [f64; 5] { std::array::from_fn(|i| b[i] - a[i]) };
    let d1: Vec<[f64; 5]> = qs.windows(2).map(|w| diff(&w[0], &w[1])).collect();
    let d2: Vec<[f64; 5]> = d1.windows(2).map(|w| diff(&w[0], &w[1])).collect();
    let max_abs = |v: &[[f64; 5]], i: usize| v.iter().map(|d| d[i].abs()).fold(0.0, f64::max);
    for (i, name) in ["tx mm", "ty mm", "tz mm", "adduction °", "rotation °"]
        .iter()
        .enumerate()
    {
        let (m1, m2) = (max_abs(&d1, i), max_abs(&d2, i));
        eprintln!("SPP 0.25° steps, {name}: max |Δ| {m1:.5}, max |Δ²| {m2:.6}");
        assert!(m1 < 0.5, "{name}: step {m1}");
        assert!(m2 < 0.1 * m1.max(1e-6), "{name}: Δ² {m2} vs Δ {m1}");
    }
}

#[test]
fn contact_points_lie_on_their_planes_and_spheres() {
    let m = model();
    let g = m.geometry();
    for pose in &solved().poses {
        for ((c, contact), r) in [(&g.medial, &pose.medial), (&g.lateral, &pose.lateral)]
            .into_iter()
            .zip(m.radii_m())
        {
            let n = v3(c.plane_normal_tibia);
            let p_t = v3(contact.tibia_m);
            assert!((p_t - v3(c.plane_point_tibia_m)).dot(&n).abs() < 1e-12);
            // The femoral point is on the sphere, and is the same physical point.
            assert!(((v3(contact.femur_m) - v3(c.sphere_centre_femur_m)).norm() - r).abs() < 1e-12);
            assert!((to_tibia(pose, contact.femur_m) - p_t).norm() < 1e-12);
            // Foot of the perpendicular: centre − R n.
            assert!((to_tibia(pose, c.sphere_centre_femur_m) - n * r - p_t).norm() < 1e-12);
        }
    }
}

#[test]
fn medial_points_are_medial_and_lateral_points_lateral() {
    for pose in &solved().poses {
        for p in [pose.medial.tibia_m, pose.medial.femur_m] {
            assert!(p[2] < 0.0, "medial z at {}°: {p:?}", pose.flexion_deg);
        }
        for p in [pose.lateral.tibia_m, pose.lateral.femur_m] {
            assert!(p[2] > 0.0, "lateral z at {}°: {p:?}", pose.flexion_deg);
        }
    }
}

#[test]
fn fitted_trajectory_follows_the_solved_points() {
    let t = solved();
    t.fit.trajectory.validate().unwrap();
    assert!((t.fit.trajectory.flexion_max_rad - 100f32.to_radians()).abs() < 1e-7);
    for pose in &t.poses {
        let e = t
            .fit
            .trajectory
            .evaluate(pose.flexion_deg.to_radians() as f32)
            .unwrap();
        for (s, site) in Site::ALL.into_iter().enumerate() {
            let want = point(pose, s);
            for (axis, want_m) in want.iter().enumerate() {
                let got = f64::from(e.get(site).position_m[axis]);
                // The f64 fit's own largest residual, plus f32 rounding: relative 6e-8 of the
                // terms |c_k θ^k|, which sum to well under 0.2 m here, so < 1.2e-8 m; 1e-7 m.
                let tol = t.fit.residuals[s][axis].max_m + 1e-7;
                assert!(
                    (got - want_m).abs() <= tol,
                    "{site} {axis} at {}°",
                    pose.flexion_deg
                );
            }
        }
    }
    let first = &t.poses[0];
    let last = &t.poses[t.poses.len() - 1];
    let ap = |f: fn(&SppPose) -> [f64; 3]| (f(last)[0] - f(first)[0]) * 1e3;
    let ap70 = |f: fn(&SppPose) -> [f64; 3]| (f(&t.poses[70])[0] - f(first)[0]) * 1e3;
    eprintln!(
        "SPP tibial AP excursion 0→100°: medial {:+.2} mm, lateral {:+.2} mm (0→70°: {:+.2} / {:+.2} mm); \
         at 100°: adduction {:+.2}°, internal rotation {:+.2}°",
        ap(|p| p.medial.tibia_m),
        ap(|p| p.lateral.tibia_m),
        ap70(|p| p.medial.tibia_m),
        ap70(|p| p.lateral.tibia_m),
        last.adduction_deg,
        last.internal_rotation_deg
    );
    for (s, site) in Site::ALL.into_iter().enumerate() {
        eprintln!(
            "SPP fit {site}: rms x {:.3} y {:.3} z {:.3} mm; max x {:.3} y {:.3} z {:.3} mm",
            t.fit.rms_m[s][0] * 1e3,
            t.fit.rms_m[s][1] * 1e3,
            t.fit.rms_m[s][2] * 1e3,
            t.fit.residuals[s][0].max_m * 1e3,
            t.fit.residuals[s][1].max_m * 1e3,
            t.fit.residuals[s][2].max_m * 1e3
        );
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let m = model();
    assert!(matches!(
        m.solve_path(&[0.0, f64::NAN]),
        Err(SppError::NonFiniteFlexion { index: 1, .. })
    ));
    for (lo, hi, step) in [
        (10.0, 10.0, 1.0),
        (0.0, 100.0, 0.0),
        (0.0, f64::INFINITY, 1.0),
        (50.0, 0.0, 1.0),
    ] {
        assert!(matches!(
            trajectory(&m, lo, hi, step),
            Err(SppError::BadRange { .. })
        ));
    }
    // Three postures cannot make a cubic.
    assert!(matches!(
        trajectory(&m, 0.0, 2.0, 1.0),
        Err(SppError::Fit(FitError::TooFewFrames { frames: 3 }))
    ));

    let mut g = SppGeometry::feikes2003();
    g.lateral.plane_normal_tibia = [0.0; 3];
    let e = SppModel::new(g).unwrap_err();
    assert!(matches!(e, SppError::ZeroNormal { side: "lateral" }));
    assert!(e.to_string().contains("lateral plateau normal"));

    let mut g = SppGeometry::feikes2003();
    g.medial.plane_normal_tibia = [0.0, -1.0, 0.0];
    assert!(matches!(
        SppModel::new(g),
        Err(SppError::NonPositiveRadius { side: "medial", .. })
    ));

    let mut g = SppGeometry::feikes2003();
    g.pcl.tibia_m = g.pcl.femur_m;
    assert!(matches!(
        SppModel::new(g),
        Err(SppError::ZeroLengthLigament { ligament: "PCL" })
    ));

    let mut g = SppGeometry::feikes2003();
    g.mcl.femur_m[1] = f64::NAN;
    assert!(matches!(
        SppModel::new(g),
        Err(SppError::NonFiniteGeometry { .. })
    ));
}

#[test]
fn spp_poses_give_the_shared_frame_contacts() {
    let t = solved();
    let frames: Vec<_> = t.poses.iter().map(SppPose::frame_contact).collect();
    assert_eq!(
        frames[40].medial.tibia_m.map(f64::to_bits),
        t.poses[40].medial.tibia_m.map(f64::to_bits)
    );
    assert!((frames[40].flexion_deg - 40.0).abs() < 1e-12);
}
