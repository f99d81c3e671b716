use super::*;
use crate::msk::test_support::{Rng, synthetic_reference};
use genu_core::contact::LCP;

pub(crate) fn models() -> Vec<Model> {
    let mut out = Vec::new();
    for side in [Side::Right, Side::Left] {
        let r = synthetic_reference(side);
        out.push(Model::from_reference(&r, KneeModel::ContactPoints(LCP)).unwrap());
        out.push(Model::from_reference(&r, KneeModel::Spp).unwrap());
    }
    out
}

/// Moves `q` onto `Φ = 0` by minimum-norm Gauss–Newton steps, re-evaluating the contact points
/// at the current flexion each step, until `|Φ|∞ ≤ 1e-13` and the flexion is stable.
pub(crate) fn project(model: &Model, q: &DVector<f64>) -> DVector<f64> {
    let mut q = q.clone();
    for _ in 0..100 {
        let theta = model.knee_flexion_rad(&q).unwrap();
        let cs = model.constraints(theta);
        let phi = cs.phi(&q).unwrap();
        if phi.amax() <= 1e-13 && (model.knee_flexion_rad(&q).unwrap() - theta).abs() < 1e-15 {
            return q;
        }
        let k = cs.jacobian(&q).unwrap();
        let y = (&k * k.transpose()).lu().solve(&phi).unwrap();
        q -= k.transpose() * y;
    }
    let theta = model.knee_flexion_rad(&q).unwrap();
    assert!(
        model.phi(&q, theta).unwrap().amax() <= 1e-12,
        "projection failed"
    );
    q
}

fn fd(q: &DVector<f64>, f: impl Fn(&DVector<f64>) -> DVector<f64>) -> DMatrix<f64> {
    let h = 1e-6;
    let m = f(q).len();
    let mut out = DMatrix::zeros(m, q.len());
    for j in 0..q.len() {
        let (mut p, mut n) = (q.clone(), q.clone());
        p[j] += h;
        n[j] -= h;
        out.set_column(j, &((f(&p) - f(&n)) / (2.0 * h)));
    }
    out
}

fn assert_rel(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
    let err = (a - b).amax();
    assert!(
        err <= tol * b.amax(),
        "error {err:e} vs scale {:e}",
        b.amax()
    );
}

/// The reference pose satisfies the rigid-body, hip and ankle constraints exactly; markers
/// reproduce their positions.
#[test]
fn reference_pose_satisfies_its_constraints() {
    for model in models() {
        let q = model.reference_q();
        let phi = model.phi(&q, 0.1).unwrap();
        for r in HIP_ROWS.chain(ANKLE_ROWS).chain(12..36) {
            assert!(phi[r].abs() < 1e-14, "row {r}: {}", phi[r]);
        }
        let reference = synthetic_reference(model.side());
        let positions: Vec<_> = reference
            .segments
            .iter()
            .flat_map(|s| s.markers.iter().map(|(_, p)| Some(*p)))
            .collect();
        let (phi_m, _) = model.marker_phi(&q, &positions).unwrap();
        assert!(phi_m.amax() < 1e-14);
    }
}

/// `K` and `∂(Kᵀλ)/∂Q` of the whole model against central differences at perturbed
/// coordinates, both knees, both legs; `K_m` too.
#[test]
fn model_jacobian_and_hessian_match_finite_differences() {
    let mut rng = Rng::new(5);
    for model in models() {
        let q0 = model.reference_q();
        let q = q0.map(|x| x + rng.uniform(-0.05, 0.05));
        let cs = model.constraints(0.3);
        let k = cs.jacobian(&q).unwrap();
        assert_rel(&k, &fd(&q, |x| cs.phi(x).unwrap()), 1e-7);
        let lambda = DVector::from_fn(CONSTRAINT_ROWS, |_, _| rng.uniform(-1.0, 1.0));
        let h = cs.hessian_sum(&lambda).unwrap();
        assert_rel(
            &h,
            &fd(&q, |x| cs.jacobian(x).unwrap().transpose() * &lambda),
            1e-7,
        );
        let positions = vec![Some(Vector3::new(0.1, 0.2, 0.3)); model.markers().len()];
        let (_, k_m) = model.marker_phi(&q, &positions).unwrap();
        assert_rel(
            &k_m,
            &fd(&q, |x| model.marker_phi(x, &positions).unwrap().0),
            1e-7,
        );
    }
}

/// 48 coordinates, 36 independent constraints at a feasible configuration: 12 degrees of
/// freedom (6 pelvis + 3 hip + 1 knee + 2 ankle).
#[test]
fn dof_count_is_twelve() {
    for model in models() {
        let q = project(&model, &model.reference_q());
        let theta = model.knee_flexion_rad(&q).unwrap();
        let k = model.jacobian(&q, theta).unwrap();
        let sv = k.clone().svd(false, false).singular_values;
        let rank = sv.iter().filter(|s| **s > 1e-8 * sv.max()).count();
        assert_eq!(k.ncols() - rank, 12, "singular values {sv}");
    }
}

/// The SPP knee of the model reproduces the mechanism of `crate::contact_points::spp`: at a feasible
/// configuration the thigh→shank pose satisfies the Feikes constraints (distance form).
#[test]
fn spp_knee_agrees_with_the_mechanism() {
    {
        let side = Side::Right;
        let model = Model::from_reference(&synthetic_reference(side), KneeModel::Spp).unwrap();
        let q = project(&model, &model.reference_q());
        let thigh = model.segment_frame(&q, 1).unwrap();
        let shank = model.segment_frame(&q, 2).unwrap();
        // Both frames with the knee centre as origin: thigh r_D, shank r_P.
        let knee_thigh = Isometry3::from_parts(
            nalgebra::Translation3::from(Q::of_model(&q, 1).unwrap().r_d_m()),
            thigh.rotation,
        );
        let femur_to_tibia = shank.inverse() * knee_thigh;
        let spp = SppModel::new(SppGeometry::feikes2003()).unwrap();
        let r = spp.residuals_m(&femur_to_tibia);
        assert!(r.iter().all(|x| x.abs() < 1e-9), "{r:?}");
    }
}

#[test]
fn bad_reference_poses_are_errors() {
    let mut r = synthetic_reference(Side::Right);
    r.segments.swap(1, 2);
    let e = Model::from_reference(&r, KneeModel::Spp).unwrap_err();
    assert!(e.to_string().contains("thigh"), "{e}");
    let mut r = synthetic_reference(Side::Right);
    r.segments[2].markers.truncate(2);
    let e = Model::from_reference(&r, KneeModel::Spp).unwrap_err();
    assert!(e.to_string().contains("shank has 2 markers"), "{e}");
    let mut r = synthetic_reference(Side::Right);
    r.segments[2].proximal_m.x += 0.01;
    let e = Model::from_reference(&r, KneeModel::Spp).unwrap_err();
    assert!(e.to_string().contains("knee centre differs"), "{e}");
    let mut r = synthetic_reference(Side::Right);
    let dup = r.segments[1].markers[0].clone();
    r.segments[2].markers.push(dup);
    let e = Model::from_reference(&r, KneeModel::Spp).unwrap_err();
    assert!(e.to_string().contains("RThighSuperior"), "{e}");
}
