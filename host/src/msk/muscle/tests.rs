use nalgebra::{Rotation3, Vector3};

use super::*;
use crate::data_or_skip;
use crate::io::osim::read;

const GAIT2392: &str = "gait2392/gait2392_thelen2003muscle.osim";

/// Subject lengths (m) a little off gait2392's generic ones, so the scaling is exercised.
const LENGTHS: SegmentLengths = SegmentLengths {
    thigh_m: 0.42,
    shank_m: 0.41,
    foot_m: 0.145,
};

/// The right leg at hip flexion `hip_rad` and knee angle `knee_rad` (OpenSim's signs): pelvis
/// SCS = lab; the thigh turns about the pelvis Z through the hip centre, the shank about the
/// thigh Z through the knee centre; ankle at 0. Returns Q and the hip and knee centres.
fn leg(hip_rad: f64, knee_rad: f64) -> ([Q; SEGMENTS], Vector3<f64>, Vector3<f64>) {
    leg_at(0.085, hip_rad, knee_rad)
}

/// [`leg`] with the hip centre at `hip_z_m` (negative: the left leg, the mirror image; a
/// rotation about Z is its own mirror image, so the same angles describe both).
fn leg_at(
    hip_z_m: f64,
    hip_rad: f64,
    knee_rad: f64,
) -> ([Q; SEGMENTS], Vector3<f64>, Vector3<f64>) {
    let hip = Vector3::new(-0.07, -0.08, hip_z_m);
    let pelvis = Q::new(
        Vector3::x(),
        Vector3::zeros(),
        Vector3::new(0.0, -0.1, 0.0),
        Vector3::z(),
    );
    let rt = Rotation3::from_axis_angle(&Vector3::z_axis(), hip_rad);
    let rs = rt * Rotation3::from_axis_angle(&Vector3::z_axis(), knee_rad);
    let knee = hip + rt * Vector3::new(0.0, -LENGTHS.thigh_m, 0.0);
    let ankle = knee + rs * Vector3::new(0.0, -LENGTHS.shank_m, 0.0);
    let toe = ankle + rs * Vector3::new(0.13, -0.044, 0.0).normalize() * LENGTHS.foot_m;
    let seg = |r: &Rotation3<f64>, p: Vector3<f64>, d: Vector3<f64>| {
        Q::new(r * Vector3::x(), p, d, r * Vector3::z())
    };
    (
        [
            pelvis,
            seg(&rt, hip, knee),
            seg(&rs, knee, ankle),
            seg(&rs, ankle, toe),
        ],
        hip,
        knee,
    )
}

fn params() -> [SegmentParameters; SEGMENTS] {
    let (q, _, _) = leg(0.0, 0.0);
    q.map(|s| SegmentParameters::from_q(&s).unwrap())
}

fn right_leg_muscles(model: &Model) -> MuscleSet {
    // The pelvis SCS is the lab frame in `leg`, so the hip centres are their own SCS coordinates.
    let (q, hip, _) = leg(0.0, 0.0);
    let pelvis =
        PelvisAnchor::from_pelvis(&q[0], &hip, &Vector3::new(hip.x, hip.y, -hip.z)).unwrap();
    assert!(
        (pelvis.hip_centre_scs_m - hip).norm() < 1e-15 && (pelvis.inter_hip_m - 0.17).abs() < 1e-15
    );
    let from = SegmentLengths::from_params(&params());
    assert!(
        (from.shank_m - LENGTHS.shank_m).abs() < 1e-12
            && (from.foot_m - LENGTHS.foot_m).abs() < 1e-12
    );
    let maps = BodyMaps::gait2392_default(model, Side::Right, &LENGTHS, &pelvis).unwrap();
    MuscleSet::from_osim(model, Side::Right, &maps, &params()).unwrap()
}

/// `dQ/dθ` of a rotation about the unit axis `a` through `c` of the segments `from..`.
fn rotation_rate(
    q: &[Q; SEGMENTS],
    from: usize,
    a: Vector3<f64>,
    c: Vector3<f64>,
) -> nalgebra::SVector<f64, COORDINATES> {
    let mut d = nalgebra::SVector::<f64, COORDINATES>::zeros();
    for (i, s) in q.iter().enumerate().skip(from) {
        let rate = Q::new(
            a.cross(&s.u()),
            a.cross(&(s.r_p_m() - c)),
            a.cross(&(s.r_d_m() - c)),
            a.cross(&s.w()),
        );
        d.fixed_rows_mut::<12>(12 * i).copy_from(&rate.0);
    }
    d
}

const HAMSTRINGS: [&str; 4] = ["semimem_r", "semiten_r", "bifemlh_r", "bifemsh_r"];
const QUADRICEPS: [&str; 4] = ["rect_fem_r", "vas_med_r", "vas_int_r", "vas_lat_r"];
/// Knee angles (rad) away from every conditional point's switch (−0.33, −0.44, −0.56, −0.79,
/// −1.21, −1.42, −1.46, −1.78, −1.92).
const KNEE_ANGLES: [f64; 6] = [0.0, -0.2, -0.65, -1.0, -1.35, -1.6];

#[test]
fn gait2392_right_leg_has_43_units() {
    let path = data_or_skip!(GAIT2392);
    let set = right_leg_muscles(&read(&path).unwrap());
    assert_eq!(set.units.len(), 43);
    for name in HAMSTRINGS.iter().chain(&QUADRICEPS) {
        assert!(set.index_of(name).is_some(), "{name}");
    }
}

#[test]
fn knee_moment_arms_match_finite_differences_of_length() {
    let path = data_or_skip!(GAIT2392);
    let set = right_leg_muscles(&read(&path).unwrap());
    let mut worst: f64 = 0.0;
    for &knee in &KNEE_ANGLES {
        let (q, _, centre) = leg(0.3, knee);
        let l = set.lever_arms(&q).unwrap();
        let axis = q[1].w().normalize();
        let rate = rotation_rate(&q, 2, axis, centre);
        // Step 1e-6 rad: the splines of the moving points curve fast near full extension (the
        // difference error is 2e-7 m at 1e-5 rad, 2e-9 m at 1e-6); rounding is 3e-11 m.
        let h = 1e-6;
        let lp = set.lengths_m(&leg(0.3, knee + h).0).unwrap();
        let lm = set.lengths_m(&leg(0.3, knee - h).0).unwrap();
        for name in HAMSTRINGS
            .iter()
            .chain(&QUADRICEPS)
            .chain(&["med_gas_r", "lat_gas_r"])
        {
            let j = set.index_of(name).unwrap();
            let from_l = l.column(j).dot(&rate);
            let from_fd = -(lp[j] - lm[j]) / (2.0 * h);
            worst = worst.max((from_l - from_fd).abs());
            assert!(
                (from_l - from_fd).abs() < 1e-6,
                "{name} at {knee}: {from_l} vs {from_fd}"
            );
        }
    }
    eprintln!("knee moment arms: largest |L·dQ/dθ + dℓ/dθ| = {worst:.3e} m");
}

#[test]
fn hip_flexion_moment_arms_match_finite_differences_of_length() {
    let path = data_or_skip!(GAIT2392);
    let set = right_leg_muscles(&read(&path).unwrap());
    let mut worst: f64 = 0.0;
    for &hip in &[-0.2, 0.0, 0.4, 1.0] {
        let (q, centre, _) = leg(hip, -0.5);
        let l = set.lever_arms(&q).unwrap();
        let rate = rotation_rate(&q, 1, Vector3::z(), centre);
        let h = 1e-5;
        let lp = set.lengths_m(&leg(hip + h, -0.5).0).unwrap();
        let lm = set.lengths_m(&leg(hip - h, -0.5).0).unwrap();
        for j in 0..set.units.len() {
            let from_l = l.column(j).dot(&rate);
            let from_fd = -(lp[j] - lm[j]) / (2.0 * h);
            worst = worst.max((from_l - from_fd).abs());
            assert!(
                (from_l - from_fd).abs() < 1e-6,
                "{} at {hip}: {from_l} vs {from_fd}",
                set.units[j].name
            );
        }
    }
    eprintln!("hip moment arms, all 43 units: largest error {worst:.3e} m");
}

#[test]
fn knee_moment_arms_are_in_the_range_of_delp_1990() {
    // Delp 1990 / gait2392 knee moment arms: quadriceps 1–7 cm (extensors: positive with
    // OpenSim's knee angle; they fall to 1.5–2.5 cm near 80° of flexion in this model without a
    // patella), hamstrings 0.5–7 cm in flexion (negative), over 0–80° of flexion.
    let path = data_or_skip!(GAIT2392);
    let set = right_leg_muscles(&read(&path).unwrap());
    for &knee in &[0.0, -0.65, -1.35] {
        let (q, _, centre) = leg(0.0, knee);
        let l = set.lever_arms(&q).unwrap();
        let rate = rotation_rate(&q, 2, q[1].w().normalize(), centre);
        for name in QUADRICEPS {
            let r = l.column(set.index_of(name).unwrap()).dot(&rate);
            eprintln!(
                "knee {:5.1}°: {name:10} {:6.1} mm",
                knee.to_degrees(),
                r * 1e3
            );
            assert!((0.01..0.07).contains(&r), "{name} at {knee}: {r}");
        }
        for name in HAMSTRINGS {
            let r = l.column(set.index_of(name).unwrap()).dot(&rate);
            eprintln!(
                "knee {:5.1}°: {name:10} {:6.1} mm",
                knee.to_degrees(),
                r * 1e3
            );
            assert!((-0.07..-0.005).contains(&r), "{name} at {knee}: {r}");
        }
    }
}

#[test]
fn lever_arm_pieces_are_equal_and_opposite() {
    // A unit's pull has no net force on the whole leg when all its points are on the leg: the
    // sum over segments of the r_P and r_D rows (a rigid translation of everything) is −dℓ
    // along that translation, 0.
    let path = data_or_skip!(GAIT2392);
    let set = right_leg_muscles(&read(&path).unwrap());
    let (q, _, _) = leg(0.2, -0.7);
    let l = set.lever_arms(&q).unwrap();
    for x in [0, 1, 2] {
        let mut t = nalgebra::SVector::<f64, COORDINATES>::zeros();
        for s in 0..SEGMENTS {
            t[12 * s + 3 + x] = 1.0;
            t[12 * s + 6 + x] = 1.0;
        }
        for j in 0..set.units.len() {
            assert!(l.column(j).dot(&t).abs() < 1e-12, "{}", set.units[j].name);
        }
    }
}

#[test]
fn a_body_without_a_map_names_muscle_point_and_body() {
    let path = data_or_skip!(GAIT2392);
    let model = read(&path).unwrap();
    let pelvis = PelvisAnchor {
        hip_centre_scs_m: Vector3::new(-0.07, -0.08, 0.085),
        inter_hip_m: 0.17,
    };
    let full = BodyMaps::gait2392_default(&model, Side::Right, &LENGTHS, &pelvis).unwrap();
    let mut maps = BodyMaps::new();
    for b in ["pelvis", "femur_r", "talus_r", "calcn_r", "toes_r"] {
        maps.insert(b, *full.get(b).unwrap()).unwrap();
    }
    let e = MuscleSet::from_osim(&model, Side::Right, &maps, &params())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tibia_r") && e.contains("cannot be scaled") && e.contains("muscle "),
        "{e}"
    );
    let bad = BodyMaps::gait2392_default(
        &model,
        Side::Right,
        &SegmentLengths {
            thigh_m: -0.4,
            ..LENGTHS
        },
        &pelvis,
    )
    .unwrap_err()
    .to_string();
    assert!(bad.contains("femur_r"), "{bad}");
}

/// The leg's constraint Jacobian on (thigh, shank, foot) with the pelvis driven: rigid bodies
/// (18), hip centre fixed in the pelvis (3), knee spherical + hinge (5), ankle spherical + one
/// angle (4): 30 rows on 36 coordinates, 6 degrees of freedom.
fn leg_jacobian(q: &[Q; SEGMENTS]) -> nalgebra::DMatrix<f64> {
    use nalgebra::DMatrix;
    let mut k = DMatrix::zeros(30, 36);
    let e3 = nalgebra::Matrix3::<f64>::identity();
    for s in 0..3 {
        k.view_mut((6 * s, 12 * s), (6, 12))
            .copy_from(&q[s + 1].k_r());
    }
    let (t, sh, f) = (&q[1], &q[2], &q[3]);
    // Hip: thigh r_P fixed.
    k.view_mut((18, 3), (3, 3)).copy_from(&e3);
    // Knee: thigh r_D − shank r_P = 0; w_t·u_s = 0; w_t·v_s = 0.
    k.view_mut((21, 6), (3, 3)).copy_from(&e3);
    k.view_mut((21, 15), (3, 3)).copy_from(&(-e3));
    k.view_mut((24, 9), (1, 3)).copy_from(&sh.u().transpose());
    k.view_mut((24, 12), (1, 3)).copy_from(&t.w().transpose());
    k.view_mut((25, 9), (1, 3)).copy_from(&sh.v_m().transpose());
    k.view_mut((25, 15), (1, 3)).copy_from(&t.w().transpose());
    k.view_mut((25, 18), (1, 3))
        .copy_from(&(-t.w().transpose()));
    // Ankle: shank r_D − foot r_P = 0; w_s·w_f − const = 0.
    k.view_mut((26, 18), (3, 3)).copy_from(&e3);
    k.view_mut((26, 27), (3, 3)).copy_from(&(-e3));
    k.view_mut((29, 21), (1, 3)).copy_from(&f.w().transpose());
    k.view_mut((29, 33), (1, 3)).copy_from(&sh.w().transpose());
    k
}

#[test]
fn static_optimisation_on_the_43_units_balances_a_forward_built_frame() {
    use crate::msk::static_opt::{
        FrameInput, MultiplierRow, Role, StaticOptConfig, StaticOptimisation,
    };
    use nalgebra::DVector;
    let path = data_or_skip!(GAIT2392);
    let set = right_leg_muscles(&read(&path).unwrap());
    let fmax: Vec<f64> = set.units.iter().map(|u| u.max_isometric_force_n).collect();
    let rows = vec![
        MultiplierRow {
            role: Role::Other,
            sign: 1.0
        };
        30
    ];
    for config in [
        StaticOptConfig::default(),
        StaticOptConfig {
            objective: crate::msk::static_opt::Objective::Activations,
            upper_bound: true,
            weights: crate::msk::static_opt::Weights::ACTIVATIONS,
            ..StaticOptConfig::default()
        },
    ] {
        let mut so = StaticOptimisation::new(config, &fmax, &rows, 36).unwrap();
        let w = DVector::from_vec(so.weights());
        let mut rng = crate::test_rng::Rng(77);
        for (frame, knee) in [0.0, -0.3, -0.9, -1.3].into_iter().enumerate() {
            let (q, _, _) = leg(0.2, knee);
            let l = set.lever_arms(&q).unwrap().rows(12, 36).into_owned();
            let k = leg_jacobian(&q);
            // A feasible frame: 5–20 % of every unit's strength, arbitrary joint reactions.
            let f =
                DVector::from_iterator(fmax.len(), fmax.iter().map(|m| m * rng.uniform(0.05, 0.2)));
            let lambda = DVector::from_fn(30, |_, _| rng.uniform(-800.0, 800.0));
            let b = &l * &f - k.transpose() * &lambda;
            let s = so
                .solve_frame(
                    frame,
                    &FrameInput {
                        b,
                        lever_arms: l,
                        jacobian: k,
                    },
                )
                .unwrap();
            assert!(
                s.equilibrium_residual < 1e-6,
                "residual {} N",
                s.equilibrium_residual
            );
            assert!(s.forces_n.iter().all(|&x| x >= 0.0));
            if config.upper_bound {
                assert!(
                    s.forces_n
                        .iter()
                        .zip(&fmax)
                        .all(|(x, m)| *x <= m * (1.0 + 1e-9))
                );
            }
            // The known forces are feasible, so the optimum cannot cost more.
            let cost = |x: &DVector<f64>| 0.5 * x.component_mul(x).dot(&w);
            let x_true = DVector::from_iterator(73, f.iter().chain(lambda.iter()).copied());
            let x =
                DVector::from_iterator(73, s.forces_n.iter().chain(s.multipliers.iter()).copied());
            assert!(cost(&x) <= cost(&x_true) * (1.0 + 1e-9));
            eprintln!(
                "{:?} knee {knee:5.2}: residual {:.2e} N, {} iterations, cost {:.4e} ≤ {:.4e}",
                config.objective,
                s.equilibrium_residual,
                s.iterations,
                cost(&x),
                cost(&x_true)
            );
        }
    }
}

#[test]
fn left_leg_lengths_mirror_the_right() {
    // gait2392 is left–right symmetric: each _l unit on the mirrored leg has its _r length.
    let path = data_or_skip!(GAIT2392);
    let model = read(&path).unwrap();
    let right = right_leg_muscles(&model);
    let pelvis = PelvisAnchor {
        hip_centre_scs_m: Vector3::new(-0.07, -0.08, -0.085),
        inter_hip_m: 0.17,
    };
    let maps = BodyMaps::gait2392_default(&model, Side::Left, &LENGTHS, &pelvis).unwrap();
    let (q0, _, _) = leg_at(-0.085, 0.0, 0.0);
    let params = q0.map(|s| SegmentParameters::from_q(&s).unwrap());
    let left = MuscleSet::from_osim(&model, Side::Left, &maps, &params).unwrap();
    assert_eq!(left.units.len(), 43);
    let mut worst: f64 = 0.0;
    for (hip, knee) in [(0.3, -0.2), (-0.1, -1.0)] {
        let lr = right.lengths_m(&leg(hip, knee).0).unwrap();
        let ll = left.lengths_m(&leg_at(-0.085, hip, knee).0).unwrap();
        for (j, u) in right.units.iter().enumerate() {
            let base = u.name.strip_suffix(Side::Right.osim_suffix()).unwrap();
            let mirror = format!("{base}{}", Side::Left.osim_suffix());
            let k = left.index_of(&mirror).unwrap();
            worst = worst.max((lr[j] - ll[k]).abs());
        }
    }
    eprintln!("left/right length difference: {worst:.2e} m");
    assert!(worst < 1e-9, "{worst}");
}
