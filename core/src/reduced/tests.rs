//! Tests of the reduced model: analytic load sharing, the balance equations recomputed
//! independently in f64, the QP's shape, and every validation error.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use super::*;
use crate::contact::{LCP, Site};
use crate::qp::{Settings, Solver, Status};
use proptest::prelude::*;

/// A trajectory with fixed contact points: medial at z = −20 mm, lateral at z = +30 mm, both
/// at `x_m` anterior, on the plateau 35 mm below the origin.
fn fixed_trajectory(x_m: f32) -> Trajectory {
    let mut t = LCP;
    t.medial_tibia = PointPath::fixed([x_m, -0.035, -0.020]);
    t.lateral_tibia = PointPath::fixed([x_m, -0.035, 0.030]);
    t
}

/// One group pulling straight up at the origin (adds compression, no moment).
fn one_group_model() -> ReducedModel<1> {
    ReducedModel {
        groups: [MuscleGroup {
            f_max_n: 1000.0,
            direction: PointPath::fixed([0.0, 1.0, 0.0]),
            tibial_point_m: PointPath::fixed([0.0, 0.0, 0.0]),
            prior_n: [0.0; PRIOR_TERMS],
        }],
        body_weight_n: 700.0,
        contact_weight: DEFAULT_CONTACT_WEIGHT,
        activation_max: 1.0,
        load_min: UNCALIBRATED_MIN,
        load_max: UNCALIBRATED_MAX,
    }
}

fn load(force_y_n: f32, moment_x_nm: f32, moment_z_nm: f32) -> Sample {
    Sample {
        flexion_rad: 0.3,
        force_n: [0.0, force_y_n, 0.0],
        moment_nm: [moment_x_nm, 0.0, moment_z_nm],
    }
}

/// Solves in f32 and f64 (same data); returns (medial, lateral, groups) of each.
fn solve<const K: usize, const N: usize>(
    model: &ReducedModel<K>,
    trajectory: &Trajectory,
    sample: &Sample,
) -> [(f32, f32, [f32; K]); 2] {
    let contact = trajectory.evaluate(sample.flexion_rad).unwrap();
    let p = model.problem::<N>(&contact, sample).unwrap();
    let s32 = Solver::<f32, N, ROWS>::new(Settings::default())
        .unwrap()
        .solve(&p, None);
    assert_eq!(s32.status, Status::Solved);
    let s64 = Solver::<f64, N, ROWS>::new(Settings::default())
        .unwrap()
        .solve(&p.cast::<f64>(), None);
    assert_eq!(s64.status, Status::Solved);
    [model.forces(&s32.x), model.forces(&s64.x)]
}

/// The f32 agreement tolerance, max(0.05 N, 1e-4 relative).
fn f32_tol(expected_n: f32) -> f32 {
    0.05f32.max(1e-4 * expected_n.abs())
}

/// The f64 tolerance, 1e-6 relative (floored at 1e-6 N for zero forces). The f64
/// solves here use the f32 problem data, whose rounding (~6e-8 relative) stays well inside it.
fn f64_tol(expected_n: f32) -> f32 {
    1e-6 * expected_n.abs().max(1.0)
}

/// Pure axial compression P with no moment about the origin and contacts under it: the
/// contacts share P by the lever-arm rule, `N_m = P z_l / (z_l − z_m)` = 600 N of 1000 N, and
/// the group stays off (it would only add compression).
#[test]
fn pure_axial_load_splits_by_the_lever_arms() {
    let t = fixed_trajectory(0.0);
    let [f32_forces, f64_forces] = solve::<1, 3>(&one_group_model(), &t, &load(-1000.0, 0.0, 0.0));
    for ((m, l, g), tol) in [(f32_forces, f32_tol(600.0)), (f64_forces, f64_tol(600.0))] {
        assert!((m - 600.0).abs() <= tol, "medial {m}");
        assert!((l - 400.0).abs() <= tol, "lateral {l}");
        assert!(g[0].abs() <= tol, "group {}", g[0]);
    }
}

/// An internal abduction moment `M_x = −10 N·m` (from an external adduction moment) moves load
/// medially: `N_m = (P z_l − M_x)/(z_l − z_m)` = (30 + 10)/0.05 = 800 N, `N_l` = 200 N. At
/// `M_x = −30 N·m` the split would need `N_l < 0`: the lateral side unloads and the group
/// (pure compression at the origin) adds what balances the moment, `N_m = M_x / z_m` = 1500 N,
/// f = 500 N. Past `M_x = −40 N·m` the group would need more than its 1000 N: infeasible.
#[test]
fn adduction_moment_shifts_load_medially() {
    let t = fixed_trajectory(0.0);
    let model = one_group_model();
    for (moment_x, medial, lateral, group) in
        [(-10.0, 800.0, 200.0, 0.0), (-30.0, 1500.0, 0.0, 500.0)]
    {
        let [f32_forces, f64_forces] = solve::<1, 3>(&model, &t, &load(-1000.0, moment_x, 0.0));
        for ((m, l, g), tol) in [(f32_forces, f32_tol(medial)), (f64_forces, f64_tol(medial))] {
            assert!((m - medial).abs() <= tol, "M_x {moment_x}: medial {m}");
            assert!((l - lateral).abs() <= tol, "M_x {moment_x}: lateral {l}");
            // Activations are resolved less finely than the contacts (f32: 1.6e-4 observed
            // here), so the group is checked to 5e-4 of its 1000 N strength.
            assert!(
                (g[0] - group).abs() <= tol.max(0.5),
                "M_x {moment_x}: group {}",
                g[0]
            );
        }
    }
    let contact = t.evaluate(0.3).unwrap();
    let p = model
        .problem::<3>(&contact, &load(-1000.0, -50.0, 0.0))
        .unwrap();
    let s = Solver::<f64, 3, ROWS>::new(Settings::default())
        .unwrap()
        .solve(&p.cast(), None);
    assert_eq!(s.status, Status::Infeasible);
}

/// Net extension moments are carried by the extensors, flexion moments by the flexors, on the
/// stand-in model at 20° and 60°. The other side stays silent to 0.5% of the moment: the only
/// reason to co-contract here is the contact term, weighted 1e-3.
#[test]
fn flexion_moments_go_to_extensors_or_flexors() {
    let model = stand_in::model(700.0);
    for flexion_deg in [20.0f32, 60.0] {
        for moment_z_nm in [40.0f32, -30.0] {
            let mut s = load(-700.0, 0.0, moment_z_nm);
            s.flexion_rad = flexion_deg.to_radians();
            let [(_, _, g), _] = solve::<10, 12>(&model, &LCP, &s);
            let contact = LCP.evaluate(s.flexion_rad).unwrap();
            let moment_of = |j: usize| {
                let grp = &model.groups[j];
                let d = grp.direction.sample(contact.flexion_rad).position_m;
                let d = d.map(|v| v / norm(d));
                cross(grp.tibial_point_m.sample(contact.flexion_rad).position_m, d)[2] * g[j]
            };
            let ext: f32 = stand_in::EXTENSORS.iter().map(|&j| moment_of(j)).sum();
            let flex: f32 = stand_in::FLEXORS.iter().map(|&j| moment_of(j)).sum();
            let (active, silent) = if moment_z_nm > 0.0 {
                (ext, flex)
            } else {
                (flex, ext)
            };
            assert!(
                active * moment_z_nm > 0.0 && active.abs() >= moment_z_nm.abs() * 0.5,
                "{flexion_deg}° M_z {moment_z_nm}: active side gives {active} N·m"
            );
            assert!(
                silent.abs() <= 0.005 * moment_z_nm.abs(),
                "{flexion_deg}° M_z {moment_z_nm}: other side gives {silent} N·m"
            );
        }
    }
}

/// The QP is what the docs say: N = K + 2, unit rows, H = diag(1…1, w, w), activations in
/// [0, 1], contacts ≥ 0 with no upper side; a wrong N is refused.
#[test]
fn problem_shape() {
    let model = stand_in::model(700.0);
    let contact = LCP.evaluate(0.5).unwrap();
    let p = model
        .problem::<12>(&contact, &load(-700.0, -20.0, 10.0))
        .unwrap();
    for row in &p.A {
        let n: f32 = row.iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-6, "row norm² {n}");
    }
    for i in 0..12 {
        for j in 0..12 {
            let want = match (i == j, i < 10) {
                (false, _) => 0.0,
                (true, true) => 1.0,
                (true, false) => DEFAULT_CONTACT_WEIGHT,
            };
            assert_eq!(p.H[i][j], want);
        }
        assert_eq!(p.x_lower[i], 0.0);
        assert_eq!(p.x_upper[i], if i < 10 { 1.0 } else { f32::UNBOUNDED });
    }
    assert_eq!(p.b_lower, p.b_upper);
    assert_eq!(
        model.problem::<11>(&contact, &load(0.0, 0.0, 0.0)),
        Err(ModelError::WrongSize)
    );
    assert_eq!(
        model.problem::<12>(&contact, &load(f32::NAN, 0.0, 0.0)),
        Err(ModelError::DegenerateRow)
    );
}

proptest! {
    /// For gait-like loads on the stand-in, the solved forces satisfy the three balance
    /// equations of the module docs recomputed from scratch in f64 (physical units, no
    /// scaling), to 0.05 N (force) and 0.05 N × 0.1 m (moments) plus 1e-4 relative.
    #[test]
    fn solved_forces_balance_the_load(
        flexion_deg in 0.0f32..120.0,
        force_y in -3000.0f32..-200.0,
        moment_x in -60.0f32..10.0,
        moment_z in -60.0f32..80.0,
    ) {
        let model = stand_in::model(700.0);
        let s = Sample {
            flexion_rad: flexion_deg.to_radians(),
            force_n: [0.0, force_y, 0.0],
            moment_nm: [moment_x, 0.0, moment_z],
        };
        let contact = LCP.evaluate(s.flexion_rad).unwrap();
        let p = model.problem::<12>(&contact, &s).unwrap();
        let sol = Solver::<f64, 12, ROWS>::new(Settings::default()).unwrap().solve(&p.cast(), None);
        prop_assume!(sol.status == Status::Solved);
        let w = f64::from(model.body_weight_n);
        let theta = contact.flexion_rad;
        let mut axial = -(sol.x[10] + sol.x[11]) * w;
        let cm = contact.get(Site::MedialTibia).position_m.map(f64::from);
        let cl = contact.get(Site::LateralTibia).position_m.map(f64::from);
        let mut m_x = sol.x[10] * w * cm[2] + sol.x[11] * w * cl[2];
        let mut m_z = -sol.x[10] * w * cm[0] - sol.x[11] * w * cl[0];
        for (j, g) in model.groups.iter().enumerate() {
            let d = g.direction.sample(theta).position_m.map(f64::from);
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let d = d.map(|v| v / len);
            let r = g.tibial_point_m.sample(theta).position_m.map(f64::from);
            let f = sol.x[j] * f64::from(g.f_max_n);
            axial += f * d[1];
            m_x += f * (r[1] * d[2] - r[2] * d[1]);
            m_z += f * (r[0] * d[1] - r[1] * d[0]);
        }
        let tol = |v: f32, abs: f64| abs + 1e-4 * f64::from(v).abs();
        prop_assert!((axial - f64::from(force_y)).abs() <= tol(force_y, 0.05), "axial {axial} vs {force_y}");
        prop_assert!((m_x - f64::from(moment_x)).abs() <= tol(moment_x, 0.005), "M_x {m_x} vs {moment_x}");
        prop_assert!((m_z - f64::from(moment_z)).abs() <= tol(moment_z, 0.005), "M_z {m_z} vs {moment_z}");
    }
}

#[test]
fn stand_in_validates() {
    stand_in::model(700.0).validate(&LCP).unwrap();
}

/// Each kind of bad model gives its own error.
#[test]
fn validation_names_what_is_wrong() {
    let good = stand_in::model(700.0);
    let check = |m: ReducedModel<10>, t: &Trajectory| m.validate(t);
    let mut m = good;
    m.body_weight_n = 50.0;
    assert_eq!(check(m, &LCP), Err(ModelError::BodyWeight));
    m.body_weight_n = f32::NAN;
    assert_eq!(check(m, &LCP), Err(ModelError::BodyWeight));
    let mut m = good;
    m.contact_weight = 0.0;
    assert_eq!(check(m, &LCP), Err(ModelError::ContactWeight));
    let mut m = good;
    m.groups[3].f_max_n = -1.0;
    assert_eq!(check(m, &LCP), Err(ModelError::Strength { group: 3 }));
    let mut m = good;
    m.groups[4].direction.y.coefficients[2] = f32::INFINITY;
    assert_eq!(
        check(m, &LCP),
        Err(ModelError::NonFiniteCoefficient { group: 4 })
    );
    let mut m = good;
    m.groups[5].direction = PointPath::fixed([0.0, 0.2, 0.0]);
    assert_eq!(
        check(m, &LCP),
        Err(ModelError::DirectionLength { group: 5 })
    );
    let mut m = good;
    // 0.25 m at 0°, growing past 0.3 m before 120° (0.25 + 0.03·2.09 = 0.31).
    m.groups[6].tibial_point_m.y = crate::contact::Cubic::new(0.25, 0.03, 0.0, 0.0);
    assert_eq!(
        check(m, &LCP),
        Err(ModelError::PointOutsideBox { group: 6 })
    );
    let mut t = LCP;
    t.lateral_tibia.z = crate::contact::Cubic::constant(-0.015);
    assert_eq!(check(good, &t), Err(ModelError::ContactSpacing));
    for bad in [0.5, 101.0, f32::NAN, f32::INFINITY] {
        let mut m = good;
        m.activation_max = bad;
        assert_eq!(check(m, &LCP), Err(ModelError::ActivationMax), "{bad}");
    }
    for bad in [f32::NAN, f32::NEG_INFINITY, 2e6] {
        let mut m = good;
        m.groups[8].prior_n[4] = bad;
        assert_eq!(check(m, &LCP), Err(ModelError::Prior { group: 8 }), "{bad}");
    }
    let mut m = good;
    m.groups[8].prior_n = [PRIOR_COEFFICIENT_LIMIT_N; PRIOR_TERMS];
    m.activation_max = 100.0;
    assert_eq!(check(m, &LCP), Ok(()));
}

/// The prior's linear term: `f_j = −clamp(c·φ, 0, a_max f_max)/f_max`, with φ recomputed here.
#[test]
fn prior_sets_the_linear_term_and_is_clamped() {
    let sample = Sample {
        flexion_rad: 0.5,
        force_n: [70.0, -1400.0, 35.0],
        moment_nm: [14.0, 7.0, -21.0],
    };
    let phi = prior_features(&sample, 700.0);
    assert_eq!(phi, [1.0, 0.1, -2.0, 0.05, 0.02, 0.01, -0.03]);
    let mut m = stand_in::model(700.0);
    let contact = LCP.evaluate(sample.flexion_rad).unwrap();
    // No prior: f = +0 bit for bit, upper bounds 1 (the format-1 problem).
    let p0 = m.problem::<12>(&contact, &sample).unwrap();
    assert!(p0.f.iter().all(|v| v.to_bits() == 0));
    assert!(p0.x_upper[..10].iter().all(|&u| u == 1.0));
    m.activation_max = 3.0;
    // TFL (f_max 233 N): 100 N + 50 N per BW of −F_y → 200 N, a = 200/233.
    m.groups[8].prior_n[0] = 100.0;
    m.groups[8].prior_n[2] = -50.0;
    // Vasti: negative prior → clamped to 0; rectus femoris: beyond a_max → a_max.
    m.groups[0].prior_n[0] = -10.0;
    m.groups[1].prior_n[1] = 1e5;
    let p = m.problem::<12>(&contact, &sample).unwrap();
    assert!((p.f[8] + 200.0 / 233.0).abs() < 1e-6, "{}", p.f[8]);
    assert_eq!(p.f[0].to_bits(), 0);
    assert_eq!(p.f[1], -3.0);
    assert!(p.x_upper[..10].iter().all(|&u| u == 3.0));
    assert_eq!(p.H, p0.H);
    assert_eq!(p.A, p0.A);
    // A prior that balances the knee by itself is the solution, up to the pull of the contact
    // term (gradient w·n ≈ 1e-3 × 2 BW in activation units): the QP keeps it within 5e-3 f_max.
    let solved = |m: &ReducedModel<10>| {
        let p = m.problem::<12>(&contact, &sample).unwrap();
        let s = Solver::<f64, 12, ROWS>::new(Settings::default())
            .unwrap()
            .solve(&p.cast::<f64>(), None);
        assert_eq!(s.status, Status::Solved);
        m.forces(&s.x)
    };
    let (_, _, groups0) = solved(&stand_in::model(700.0));
    let mut m = stand_in::model(700.0);
    for (g, f) in m.groups.iter_mut().zip(groups0) {
        g.prior_n[0] = f;
    }
    let (_, _, groups) = solved(&m);
    for ((a, b), g) in groups.iter().zip(groups0).zip(&m.groups) {
        assert!((a - b).abs() < 5e-3 * g.f_max_n, "{a} vs {b}");
    }
    // Pulling TFL's prior up raises TFL and the lateral load (it inserts laterally).
    let (_, lat0, _) = solved(&m);
    m.groups[8].prior_n[0] += 150.0;
    let (_, lat1, g1) = solved(&m);
    assert!(g1[8] > groups0[8] + 50.0, "{} vs {}", g1[8], groups0[8]);
    assert!(lat1 > lat0, "{lat1} vs {lat0}");
}
