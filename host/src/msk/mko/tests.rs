use super::*;
use crate::Side;
use crate::msk::model::KneeModel;
use crate::msk::model::tests::project;
use crate::msk::segment::Q;
use crate::msk::test_support::synthetic_reference;
use genu_core::contact::LCP;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

/// `pose` applied to a segment's coordinates.
fn moved(q: &Q, pose: &Isometry3<f64>) -> Q {
    Q::new(
        pose.rotation * q.u(),
        (pose * Point3::from(q.r_p_m())).coords,
        (pose * Point3::from(q.r_d_m())).coords,
        pose.rotation * q.w(),
    )
}

/// A rotation by `angle_rad` about the lab Z axis through `centre`.
fn about(centre: Vector3<f64>, angle_rad: f64) -> Isometry3<f64> {
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle_rad);
    Translation3::from(centre)
        * Isometry3::from_parts(Translation3::identity(), r)
        * Translation3::from(-centre)
}

/// A walking-like motion of the model (pelvis translating and turning, hip, knee 0–60° and
/// ankle flexing), projected onto the constraints: `frames` coordinates.
pub(crate) fn synthetic_motion(model: &Model, frames: usize) -> Vec<DVector<f64>> {
    hinge_motion(model, frames)
        .iter()
        .map(|q| project(model, q))
        .collect()
}

/// The same motion before projection: rigid rotations about the lab Z axis through the
/// reference hip, knee and ankle centres (hinges), which the contact-point knee does not quite
/// satisfy.
pub(crate) fn hinge_motion(model: &Model, frames: usize) -> Vec<DVector<f64>> {
    let q_ref = model.reference_q();
    let seg = |i| Q::of_model(&q_ref, i).unwrap();
    let (hip, knee, ankle) = (seg(1).r_p_m(), seg(2).r_p_m(), seg(3).r_p_m());
    let mut out: Vec<DVector<f64>> = Vec::new();
    for f in 0..frames {
        let t = f as f64 / frames as f64;
        let phase = 2.0 * std::f64::consts::PI * t;
        let pelvis = Isometry3::from_parts(
            Translation3::new(1.2 * t, 0.02 * phase.sin(), 0.01 * phase.cos()),
            UnitQuaternion::from_euler_angles(0.05 * phase.sin(), 0.08 * phase.cos(), 0.03),
        );
        let thigh = pelvis * about(hip, 0.4 * phase.sin());
        let shank = thigh * about(knee, -0.5 * (1.0 - phase.cos()));
        let foot = shank * about(ankle, 0.2 * phase.sin());
        let q = segment::stack(&[
            moved(&seg(0), &pelvis),
            moved(&seg(1), &thigh),
            moved(&seg(2), &shank),
            moved(&seg(3), &foot),
        ]);
        out.push(q);
    }
    out
}

/// Trial markers generated from coordinates.
pub(crate) fn markers_of(model: &Model, motion: &[DVector<f64>]) -> Markers {
    let labels: Vec<String> = model.marker_names().iter().map(|s| s.to_string()).collect();
    let mut positions_m = Vec::new();
    for q in motion {
        for m in model.markers() {
            let a = crate::msk::joint::Attached::new(m.segment, m.n);
            let p = a.point_m(q);
            positions_m.push([p.x, p.y, p.z]);
        }
    }
    Markers {
        labels,
        rate_hz: 100.0,
        frame_count: motion.len(),
        positions_m,
    }
}

/// The largest coordinate error (m for the endpoints, rad-sized for the unit vectors).
fn max_error(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax()
}

/// Markers generated from a known motion of the model are recovered to 1e-6 (m and rad), with
/// every frame converged below 1e-10, for both knees and both legs.
#[test]
fn synthetic_round_trip_recovers_the_motion() {
    for side in [Side::Right, Side::Left] {
        for knee in [KneeModel::ContactPoints(LCP), KneeModel::Spp] {
            let model = Model::from_reference(&synthetic_reference(side), knee).unwrap();
            let motion = synthetic_motion(&model, 40);
            let markers = markers_of(&model, &motion);
            let k = solve_trial(&model, &markers, &MkoOptions::default(), |_| {}).unwrap();
            for (f, (frame, truth)) in k.frames.iter().zip(&motion).enumerate() {
                assert_eq!(frame.status, FrameStatus::Converged, "frame {f}");
                assert!(frame.constraint_residual <= 1e-10, "frame {f}");
                let e = max_error(&frame.q, truth);
                assert!(e <= 1e-6, "{side:?} frame {f}: error {e:e}");
                let flex_err =
                    (frame.knee_flexion_rad - model.knee_flexion_rad(truth).unwrap()).abs();
                assert!(flex_err <= 1e-6, "frame {f}: flexion error {flex_err:e}");
            }
            assert!(k.marker_rms_over(|_| true) < 1e-7);
        }
    }
}

/// With noisy markers the solution still satisfies the constraints to 1e-10 and the
/// stationarity condition (a projected-gradient check: moving along the constraint null space
/// does not decrease the marker cost to first order).
#[test]
fn noisy_markers_give_a_constrained_least_squares_solution() {
    let model = Model::from_reference(
        &synthetic_reference(Side::Right),
        KneeModel::ContactPoints(LCP),
    )
    .unwrap();
    let motion = synthetic_motion(&model, 10);
    let mut markers = markers_of(&model, &motion);
    let mut rng = crate::msk::test_support::Rng::new(3);
    for p in &mut markers.positions_m {
        for c in p.iter_mut() {
            *c += rng.uniform(-0.005, 0.005);
        }
    }
    let k = solve_trial(&model, &markers, &MkoOptions::default(), |_| {}).unwrap();
    for (f, frame) in k.frames.iter().enumerate() {
        assert_eq!(frame.status, FrameStatus::Converged, "frame {f}");
        let positions: Vec<_> = (0..model.markers().len())
            .map(|i| markers.get(f, i).map(Vector3::from))
            .collect();
        let (phi_m, k_m) = model.marker_phi(&frame.q, &positions).unwrap();
        let jac = model.jacobian(&frame.q, frame.knee_flexion_rad).unwrap();
        // Null-space basis of K from the full SVD of Kᵀ K.
        let eig = (jac.transpose() * &jac).symmetric_eigen();
        let g = k_m.transpose() * phi_m;
        let scale = eig.eigenvalues.max();
        for (j, ev) in eig.eigenvalues.iter().enumerate() {
            if *ev < 1e-10 * scale {
                let z = eig.eigenvectors.column(j);
                assert!(z.dot(&g).abs() < 1e-8, "frame {f}: {}", z.dot(&g));
            }
        }
    }
}

/// A marker missing in some frames: frames still determined are solved from the others (and
/// recover the motion), a frame without any foot marker is flagged underdetermined, and the
/// solver restarts after it.
#[test]
fn missing_markers_are_handled_per_frame() {
    let model = Model::from_reference(
        &synthetic_reference(Side::Right),
        KneeModel::ContactPoints(LCP),
    )
    .unwrap();
    let motion = synthetic_motion(&model, 12);
    let mut markers = markers_of(&model, &motion);
    let count = markers.labels.len();
    let thigh_marker = markers.index_of("RThighLateral").unwrap();
    for f in 2..5 {
        markers.positions_m[f * count + thigh_marker] = [f64::NAN; 3];
    }
    let foot: Vec<usize> = model
        .markers()
        .iter()
        .enumerate()
        .filter(|(_, m)| m.segment == 3)
        .map(|(i, _)| i)
        .collect();
    for &i in &foot {
        markers.positions_m[7 * count + i] = [f64::NAN; 3];
    }
    let k = solve_trial(&model, &markers, &MkoOptions::default(), |_| {}).unwrap();
    for (f, frame) in k.frames.iter().enumerate() {
        if f == 7 {
            assert_eq!(frame.status, FrameStatus::Underdetermined);
            assert!(frame.q.iter().all(|x| x.is_nan()));
            assert!(k.marker_residual_m[f].iter().all(|x| x.is_nan()));
        } else {
            assert_eq!(frame.status, FrameStatus::Converged, "frame {f}");
            assert!(max_error(&frame.q, &motion[f]) < 1e-6, "frame {f}");
        }
    }
    assert!(k.marker_residual_m[3][thigh_marker].is_nan());
    assert_eq!(k.frames_solved(), 11);
}

/// A marker the trial lacks, or never sees, is an error naming it.
#[test]
fn absent_markers_are_errors_naming_them() {
    let model = Model::from_reference(&synthetic_reference(Side::Right), KneeModel::Spp).unwrap();
    let motion = synthetic_motion(&model, 3);
    let mut markers = markers_of(&model, &motion);
    markers.labels[1] = "Something".into();
    markers.labels[4] = "Else".into();
    let e = solve_trial(&model, &markers, &MkoOptions::default(), |_| {}).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("RPsis") && text.contains("LPsis"), "{text}");
    let mut markers = markers_of(&model, &motion);
    let count = markers.labels.len();
    for f in 0..3 {
        markers.positions_m[f * count + 6] = [f64::NAN; 3];
    }
    let e = solve_trial(&model, &markers, &MkoOptions::default(), |_| {}).unwrap_err();
    assert!(e.to_string().contains(&markers.labels[6]), "{e}");
}

/// Uneven weights (every third marker 1000, the others 1), 5 mm of noise, and warm starts from
/// frames 10–20 frames away (knee flexion 35–57° apart): plain Newton lands on another
/// stationary point of the Lagrangian or does not converge, the safeguarded one converges to the
/// cold start's solution.
#[test]
fn line_search_recovers_from_poor_warm_starts_with_uneven_weights() {
    let cases = [
        (KneeModel::ContactPoints(LCP), [(0, 20), (5, 20), (10, 25)]),
        (KneeModel::Spp, [(5, 20), (10, 20), (10, 25)]),
    ];
    for (knee, pairs) in cases {
        let mut model = Model::from_reference(&synthetic_reference(Side::Right), knee).unwrap();
        let weights: Vec<(String, f64)> = model
            .marker_names()
            .iter()
            .enumerate()
            .map(|(i, n)| (n.to_string(), if i % 3 == 0 { 1000.0 } else { 1.0 }))
            .collect();
        model.set_marker_weights(&weights).unwrap();
        let motion = synthetic_motion(&model, 40);
        let mut markers = markers_of(&model, &motion);
        let mut rng = crate::msk::test_support::Rng::new(5);
        for p in &mut markers.positions_m {
            for c in p.iter_mut() {
                *c += rng.uniform(-0.005, 0.005);
            }
        }
        let positions = |f: usize| -> Vec<Option<Vector3<f64>>> {
            (0..model.markers().len())
                .map(|i| markers.get(f, i).map(Vector3::from))
                .collect()
        };
        let safe = MkoOptions::default();
        let plain = MkoOptions {
            line_search: false,
            ..safe
        };
        for (from, to) in pairs {
            let previous = solve_frame(&model, &positions(from), None, &safe).unwrap();
            let start = (previous.q, previous.lambda);
            let cold = solve_frame(&model, &positions(to), None, &safe).unwrap();
            assert_eq!(cold.status, FrameStatus::Converged);
            let warm = solve_frame(&model, &positions(to), Some(&start), &safe).unwrap();
            assert_eq!(warm.status, FrameStatus::Converged, "{from} → {to}");
            let e = max_error(&warm.q, &cold.q);
            assert!(e <= 1e-9, "{from} → {to}: {e:e}");
            let naive = solve_frame(&model, &positions(to), Some(&start), &plain).unwrap();
            assert!(
                naive.status != FrameStatus::Converged || max_error(&naive.q, &cold.q) > 0.1,
                "{from} → {to}: plain Newton found the minimum too"
            );
        }
    }
}

/// Weights enter the objective: a heavy marker pulls the solution towards itself (its residual
/// drops) and scaling every weight by the same factor changes nothing; a bad weight is an error
/// naming the marker.
#[test]
fn marker_weights_shape_the_objective() {
    let mut model =
        Model::from_reference(&synthetic_reference(Side::Right), KneeModel::Spp).unwrap();
    let motion = synthetic_motion(&model, 4);
    let mut markers = markers_of(&model, &motion);
    let mut rng = crate::msk::test_support::Rng::new(11);
    for p in &mut markers.positions_m {
        for c in p.iter_mut() {
            *c += rng.uniform(-0.005, 0.005);
        }
    }
    let solve =
        |model: &Model| solve_trial(model, &markers, &MkoOptions::default(), |_| {}).unwrap();
    let even = solve(&model);
    let heavy = "RThighLateral";
    let idx = markers.index_of(heavy).unwrap();
    let all: Vec<(String, f64)> = model
        .marker_names()
        .iter()
        .map(|n| (n.to_string(), 7.0))
        .collect();
    let mut scaled = model.clone();
    scaled.set_marker_weights(&all).unwrap();
    let same = solve(&scaled);
    model
        .set_marker_weights(&[(heavy.to_string(), 1000.0), ("NotInTheModel".into(), 2.0)])
        .unwrap();
    let weighted = solve(&model);
    for f in 0..4 {
        assert_eq!(weighted.frames[f].status, FrameStatus::Converged);
        assert!(
            max_error(&same.frames[f].q, &even.frames[f].q) <= 1e-9,
            "frame {f}"
        );
        let (before, after) = (
            even.marker_residual_m[f][idx],
            weighted.marker_residual_m[f][idx],
        );
        assert!(after < 0.1 * before, "frame {f}: {after} vs {before}");
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = model
            .set_marker_weights(&[("RShankLateral".into(), bad)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("RShankLateral"), "{e}");
    }
    // Nothing changed by the rejected calls.
    assert_eq!(model.markers()[idx].weight.to_bits(), 1000.0f64.to_bits());
}
