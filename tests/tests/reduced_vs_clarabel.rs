//! The reduced knee model's QPs solved by the core (f32 and f64) against clarabel on 10 000
//! random feasible instances, with the KKT conditions checked on every core solve.
//!
//! Instances: the stand-in model (`genu_core::reduced::stand_in`) perturbed per instance (body
//! weight 500–1100 N, each strength ×0.7–1.3, tibial points ±5 mm, direction cubics ±0.05 in
//! their constant and linear terms), the generic LCP trajectory, flexion 0–120°. Feasibility by
//! construction: activations `a*` (half of them zero, the rest up to 0.4) and contact forces
//! `N* ∈ [0, 4] BW` are drawn, and the load is what they produce, computed here in f64 from the
//! balance equations of `genu_core::reduced` (independently of the QP builder). Shear and
//! axial-rotation components are random: the model must ignore them.
//!
//! Tolerances, on the contact forces in newtons: f32 within max(0.05 N, 1e-4 relative), the
//! issue's; f64 within 1e-6 relative to the larger of the force and the body weight (a floor
//! for forces near zero). clarabel solves exactly the data the f32 solver saw (the f32 problem
//! widened), so the comparison measures the solvers, not the rounding of the data.
#![cfg(test)]

use genu_core::contact::{LCP, Site};
use genu_core::qp::{Problem, Settings, Solver, Status};
use genu_core::reduced::{ReducedModel, Sample, stand_in};
use genu_host::device::qp_reference::ReferenceSolver;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

mod common;
use common::kkt::{KKT_F32, KKT_F64, KktTol, Worst, kkt};

/// f32 KKT tolerances for the reduced QP: those of the random instances except primal, 1e-4.
/// H = diag(1, …, 1, w, w) with w = 1e-3 has condition 1000 (the random instances ≤ 40), and
/// the rounding of the held rows in x = R⁻¹u + x0 grows with R⁻¹ = 1/√w ≈ 32: 3.6e-5 was
/// observed, i.e. ≈ 0.03 N on the balance equations in newtons. The solver's own check of held
/// rows is √primal_tol ≈ 3e-3 relative.
const KKT_F32_REDUCED: KktTol = KktTol {
    primal: 1e-4,
    ..KKT_F32
};

const K: usize = stand_in::GROUPS;
const N: usize = K + 2;

#[derive(Debug, Clone)]
struct Draw {
    body_weight_n: f64,
    strength: Vec<f64>,
    point_mm: Vec<f64>,
    direction: Vec<f64>,
    flexion_deg: f64,
    active: Vec<bool>,
    activation: Vec<f64>,
    contact_bw: (f64, f64),
    passive: [f64; 3],
}

fn draws() -> impl Strategy<Value = Draw> {
    use prop::collection::vec;
    (
        (
            500.0..1100.0f64,
            vec(0.7..1.3f64, K),
            vec(-5.0..5.0f64, 3 * K),
        ),
        (vec(-0.05..0.05f64, 6 * K), 0.0..120.0f64),
        (vec(any::<bool>(), K), vec(0.0..0.4f64, K)),
        (
            (0.0..4.0f64, 0.0..4.0f64),
            prop::array::uniform3(-200.0..200.0f64),
        ),
    )
        .prop_map(
            |(
                (body_weight_n, strength, point_mm),
                (direction, flexion_deg),
                (active, activation),
                (contact_bw, passive),
            )| Draw {
                body_weight_n,
                strength,
                point_mm,
                direction,
                flexion_deg,
                active,
                activation,
                contact_bw,
                passive,
            },
        )
}

fn narrow(v: f64) -> f32 {
    v as f32
}

/// The perturbed model, the sample whose load the drawn forces produce, and those forces.
fn instance(d: &Draw) -> (ReducedModel<K>, Sample) {
    let mut model = stand_in::model(narrow(d.body_weight_n));
    for (j, g) in model.groups.iter_mut().enumerate() {
        g.f_max_n *= narrow(d.strength[j]);
        for (axis, c) in [
            &mut g.tibial_point_m.x,
            &mut g.tibial_point_m.y,
            &mut g.tibial_point_m.z,
        ]
        .into_iter()
        .enumerate()
        {
            c.coefficients[0] += narrow(d.point_mm[3 * j + axis] * 1e-3);
        }
        for (axis, c) in [&mut g.direction.x, &mut g.direction.y, &mut g.direction.z]
            .into_iter()
            .enumerate()
        {
            c.coefficients[0] += narrow(d.direction[6 * j + 2 * axis]);
            c.coefficients[1] += narrow(d.direction[6 * j + 2 * axis + 1]);
        }
    }
    model.validate(&LCP).unwrap();
    let flexion_rad = narrow(d.flexion_deg.to_radians());
    let contact = LCP.evaluate(flexion_rad).unwrap();
    let theta = contact.flexion_rad;
    let w = f64::from(model.body_weight_n);
    let (n_m, n_l) = (d.contact_bw.0 * w, d.contact_bw.1 * w);
    let cm = contact.get(Site::MedialTibia).position_m.map(f64::from);
    let cl = contact.get(Site::LateralTibia).position_m.map(f64::from);
    let mut force_y = -(n_m + n_l);
    let mut m_x = n_m * cm[2] + n_l * cl[2];
    let mut m_z = -n_m * cm[0] - n_l * cl[0];
    for (j, g) in model.groups.iter().enumerate() {
        if !d.active[j] {
            continue;
        }
        let dir = g.direction.sample(theta).position_m.map(f64::from);
        let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        let dir = dir.map(|v| v / len);
        let r = g.tibial_point_m.sample(theta).position_m.map(f64::from);
        let f = d.activation[j] * f64::from(g.f_max_n);
        force_y += f * dir[1];
        m_x += f * (r[1] * dir[2] - r[2] * dir[1]);
        m_z += f * (r[0] * dir[1] - r[1] * dir[0]);
    }
    let sample = Sample {
        flexion_rad,
        force_n: [narrow(d.passive[0]), narrow(force_y), narrow(d.passive[1])],
        moment_nm: [narrow(m_x), narrow(d.passive[2] * 0.1), narrow(m_z)],
    };
    (model, sample)
}

fn check(d: &Draw, worst32: &Worst, worst64: &Worst) -> Result<(), TestCaseError> {
    let (model, sample) = instance(d);
    let contact = LCP.evaluate(sample.flexion_rad).unwrap();
    let p32: Problem<f32, N, 3> = model.problem(&contact, &sample).unwrap();
    let p = p32.cast::<f64>();
    let reference = ReferenceSolver::new().solve(&p).unwrap();
    prop_assert_eq!(
        reference.status,
        Status::Solved,
        "{:?}",
        reference.clarabel_status
    );
    let w = f64::from(model.body_weight_n);
    let ref_n = [reference.x[K] * w, reference.x[K + 1] * w];

    let s32 = Solver::<f32, N, 3>::new(Settings::default())
        .unwrap()
        .solve(&p32, None);
    prop_assert_eq!(s32.status, Status::Solved);
    let (x, y, z) = (
        s32.x.map(f64::from),
        s32.y.map(f64::from),
        s32.z.map(f64::from),
    );
    kkt(
        &p,
        &x,
        &y,
        &z,
        &s32.active.bounds,
        &KKT_F32_REDUCED,
        worst32,
    )?;
    for (i, &r) in ref_n.iter().enumerate() {
        let core = x[K + i] * w;
        let tol = 0.05f64.max(1e-4 * r.abs());
        Worst::note(&worst32.agreement, (core - r).abs() / tol);
        prop_assert!(
            (core - r).abs() <= tol,
            "f32 contact {i}: core {core} N, clarabel {r} N"
        );
    }

    let s64 = Solver::<f64, N, 3>::new(Settings::default())
        .unwrap()
        .solve(&p, None);
    prop_assert_eq!(s64.status, Status::Solved);
    kkt(
        &p,
        &s64.x,
        &s64.y,
        &s64.z,
        &s64.active.bounds,
        &KKT_F64,
        worst64,
    )?;
    for (i, &r) in ref_n.iter().enumerate() {
        let core = s64.x[K + i] * w;
        let tol = 1e-6 * r.abs().max(w);
        Worst::note(&worst64.agreement, (core - r).abs() / tol);
        prop_assert!(
            (core - r).abs() <= tol,
            "f64 contact {i}: core {core} N, clarabel {r} N"
        );
    }
    Ok(())
}

#[test]
fn reduced_model_qps_match_clarabel() {
    let config = Config {
        cases: 10_000,
        failure_persistence: None,
        ..Config::default()
    };
    // A fixed seed: the same 10 000 instances on every run (reproducible, not flaky).
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let (worst32, worst64) = (Worst::default(), Worst::default());
    let result = runner.run(&draws(), |d| check(&d, &worst32, &worst64));
    worst32.report("reduced f32");
    worst64.report("reduced f64");
    if let Err(e) = result {
        panic!("{e}");
    }
}
