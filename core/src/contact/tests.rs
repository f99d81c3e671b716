//! Tests of [`Trajectory::evaluate`], [`Trajectory::validate`] and [`Trajectory::mirrored`].
// Exact float comparisons are intended: the values compared are copied, not computed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use super::*;
use proptest::prelude::*;

/// Unit roundoff of f32 and the degree-3 Horner error bound γ_6 (Higham), applied to
/// Σ |c_i| |θ|^i.
const U: f64 = f32::EPSILON as f64 / 2.0;
const GAMMA_6: f64 = 6.0 * U / (1.0 - 6.0 * U);

/// A trajectory whose 12 cubics all differ, within the box over [−10°, 110°].
fn distinct() -> Trajectory {
    let mut t = Trajectory {
        flexion_min_rad: (-10.0f32).to_radians(),
        flexion_max_rad: 110.0f32.to_radians(),
        ..Trajectory::default()
    };
    for (i, site) in Site::ALL.into_iter().enumerate() {
        let path = t.path_mut(site);
        for (j, cubic) in [&mut path.x, &mut path.y, &mut path.z]
            .into_iter()
            .enumerate()
        {
            let k = (3 * i + j) as f32;
            *cubic = Cubic::new(
                0.001 * k - 0.006,
                0.004 - 0.0005 * k,
                0.002,
                -0.001 + 1e-4 * k,
            );
        }
    }
    t
}

fn bits(p: &ContactPoints) -> Vec<u32> {
    Site::ALL
        .iter()
        .flat_map(|&s| {
            let q = p.get(s);
            q.position_m.into_iter().chain(q.derivative_m_per_rad)
        })
        .map(f32::to_bits)
        .collect()
}

#[test]
fn distinct_fixture_is_valid() {
    assert_eq!(distinct().validate(), Ok(()));
}

#[test]
fn evaluate_inside_the_range_is_the_cubics() {
    let t = distinct();
    let theta = 0.7f32;
    let p = t.evaluate(theta).unwrap();
    assert!(!p.clamped);
    assert_eq!(p.flexion_rad.to_bits(), theta.to_bits());
    for site in Site::ALL {
        let path = t.path(site);
        let s = p.get(site);
        for (k, cubic) in path.cubics().into_iter().enumerate() {
            assert_eq!(s.position_m[k].to_bits(), cubic.value(theta).to_bits());
            assert_eq!(
                s.derivative_m_per_rad[k].to_bits(),
                cubic.derivative(theta).to_bits()
            );
        }
    }
}

#[test]
fn derivatives_match_central_differences_of_evaluate() {
    // Differences of evaluate's own f32 output: the central difference of a cubic is exact up to
    // c3·h² (truncation), and each f32 position carries at most γ_6 Σ|c_i||θ|^i of rounding,
    // which the division by 2h amplifies by 1/h. h = 0.01 rad keeps both well under 1e-5 m/rad
    // while the derivatives here are of order 1e-2 m/rad.
    for t in [distinct(), LCP] {
        let lo = t.flexion_min_rad + 0.02;
        let hi = t.flexion_max_rad - 0.02;
        for k in 0..=50 {
            let theta = lo + (hi - lo) * k as f32 / 50.0;
            let (plus, minus) = (theta + 0.01, theta - 0.01);
            let step = f64::from(plus) - f64::from(minus);
            let (p, a, b) = (
                t.evaluate(theta).unwrap(),
                t.evaluate(plus).unwrap(),
                t.evaluate(minus).unwrap(),
            );
            for site in Site::ALL {
                for (axis, cubic) in t.path(site).cubics().into_iter().enumerate() {
                    let c = cubic.coefficients.map(|v| f64::from(v).abs());
                    let r = f64::from(plus).abs();
                    let scale = c[0] + c[1] * r + c[2] * r * r + c[3] * r * r * r;
                    let tolerance = c[3] * step * step + 2.0 * GAMMA_6 * scale / step + 1e-9;
                    let fd = (f64::from(a.get(site).position_m[axis])
                        - f64::from(b.get(site).position_m[axis]))
                        / step;
                    let d = f64::from(p.get(site).derivative_m_per_rad[axis]);
                    assert!(
                        (d - fd).abs() <= tolerance,
                        "{site} {axis} at {theta}: {d} vs {fd} (tol {tolerance})"
                    );
                }
            }
        }
    }
}

#[test]
fn below_the_range_clamps_to_the_minimum() {
    let t = distinct();
    let end = t.evaluate(t.flexion_min_rad).unwrap();
    assert!(!end.clamped, "the range end itself is not clamped");
    for below in [t.flexion_min_rad - 1e-6, -0.5, -3.0, f32::MIN] {
        let p = t.evaluate(below).unwrap();
        assert!(p.clamped, "{below}");
        assert_eq!(p.flexion_rad.to_bits(), t.flexion_min_rad.to_bits());
        for site in Site::ALL {
            let (s, e) = (p.get(site), end.get(site));
            assert_eq!(
                s.position_m.map(f32::to_bits),
                e.position_m.map(f32::to_bits)
            );
            assert_eq!(s.derivative_m_per_rad, [0.0; 3]);
        }
    }
}

#[test]
fn above_the_range_clamps_to_the_maximum() {
    let t = distinct();
    let end = t.evaluate(t.flexion_max_rad).unwrap();
    assert!(!end.clamped);
    for above in [t.flexion_max_rad + 1e-6, 2.5, 10.0, f32::MAX] {
        let p = t.evaluate(above).unwrap();
        assert!(p.clamped, "{above}");
        assert_eq!(p.flexion_rad.to_bits(), t.flexion_max_rad.to_bits());
        for site in Site::ALL {
            let (s, e) = (p.get(site), end.get(site));
            assert_eq!(
                s.position_m.map(f32::to_bits),
                e.position_m.map(f32::to_bits)
            );
            assert_eq!(s.derivative_m_per_rad, [0.0; 3]);
        }
    }
}

#[test]
fn non_finite_flexion_is_an_error_not_nan() {
    for bad in [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert_eq!(
            distinct().evaluate(bad),
            Err(ContactError::NonFiniteFlexion),
            "{bad}"
        );
        assert_eq!(LCP.evaluate(bad), Err(ContactError::NonFiniteFlexion));
    }
}

#[test]
fn unvalidated_garbage_reports_non_finite_results() {
    let mut t = distinct();
    t.lateral_femur.y.coefficients[2] = f32::INFINITY;
    assert_eq!(t.evaluate(0.5), Err(ContactError::NonFiniteResult));
    let mut t = distinct();
    t.flexion_min_rad = f32::NAN;
    t.flexion_max_rad = f32::NAN;
    // NaN range ends compare false: nothing is clamped and the input is used as is.
    let p = t.evaluate(0.5).unwrap();
    assert!(!p.clamped);
}

#[test]
fn validate_names_each_non_finite_coefficient() {
    for site in Site::ALL {
        for (a, axis) in Axis::ALL.into_iter().enumerate() {
            for power in 0..4u8 {
                for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                    let mut t = distinct();
                    let path = t.path_mut(site);
                    let cubic = [&mut path.x, &mut path.y, &mut path.z]
                        .into_iter()
                        .nth(a)
                        .unwrap();
                    cubic.coefficients[usize::from(power)] = bad;
                    assert_eq!(
                        t.validate(),
                        Err(ContactError::NonFiniteCoefficient { site, axis, power })
                    );
                }
            }
        }
    }
}

#[test]
fn validate_rejects_bad_ranges() {
    let with_range = |lo: f32, hi: f32| Trajectory {
        flexion_min_rad: lo,
        flexion_max_rad: hi,
        ..distinct()
    };
    let deg = |d: f32| d.to_radians();
    let cases = [
        (f32::NAN, 1.0, ContactError::NonFiniteRange),
        (0.0, f32::NAN, ContactError::NonFiniteRange),
        (f32::NEG_INFINITY, 1.0, ContactError::NonFiniteRange),
        (0.0, f32::INFINITY, ContactError::NonFiniteRange),
        (1.0, 1.0, ContactError::EmptyRange),
        (1.2, 0.2, ContactError::EmptyRange),
        (deg(-31.0), deg(60.0), ContactError::RangeOutsideSpan),
        (deg(0.0), deg(151.0), ContactError::RangeOutsideSpan),
        (deg(40.0), deg(40.5), ContactError::RangeTooNarrow),
    ];
    for (lo, hi, error) in cases {
        assert_eq!(with_range(lo, hi).validate(), Err(error), "[{lo}, {hi}]");
    }
    // The span limits themselves and a range of exactly the minimum width are accepted.
    let fixed = Trajectory {
        flexion_min_rad: FLEXION_SPAN_MIN_RAD,
        flexion_max_rad: FLEXION_SPAN_MAX_RAD,
        ..LCP
    };
    assert_eq!(
        Trajectory {
            medial_tibia: PointPath::fixed([0.01, -0.03, -0.02]),
            medial_femur: PointPath::fixed([0.01, -0.03, -0.02]),
            lateral_tibia: PointPath::fixed([0.01, -0.03, 0.02]),
            lateral_femur: PointPath::fixed([0.01, -0.03, 0.02]),
            ..fixed
        }
        .validate(),
        Ok(())
    );
    assert_eq!(
        with_range(0.5, 0.5 + FLEXION_RANGE_MIN_WIDTH_RAD).validate(),
        Ok(())
    );
}

#[test]
fn validate_rejects_points_outside_the_box() {
    // Constant just outside and just inside ±0.2 m.
    let mut t = distinct();
    t.lateral_tibia.z = Cubic::constant(0.2001);
    assert_eq!(
        t.validate(),
        Err(ContactError::PointOutsideBox {
            site: Site::LateralTibia,
            axis: Axis::Z
        })
    );
    t.lateral_tibia.z = Cubic::constant(-0.1999);
    assert_eq!(t.validate(), Ok(()));
    // Inside the box at both range ends but not in between: p = 0.25 − 0.25 (θ − 1)² on [0, 2]
    // is 0 at both ends and 0.25 m at θ = 1. An end-point-only check would accept it.
    let mut t = Trajectory {
        flexion_min_rad: 0.0,
        flexion_max_rad: 2.0,
        ..distinct()
    };
    t.medial_femur.x = Cubic::new(0.0, 0.5, -0.25, 0.0);
    assert_eq!(
        t.validate(),
        Err(ContactError::PointOutsideBox {
            site: Site::MedialFemur,
            axis: Axis::X
        })
    );
    // The same shape scaled to a 0.15 m peak is accepted.
    t.medial_femur.x = Cubic::new(0.0, 0.3, -0.15, 0.0);
    assert_eq!(t.validate(), Ok(()));
    // Finite coefficients whose values overflow are out of the box, not a NaN pass.
    t.medial_femur.x = Cubic::new(0.0, 0.0, 0.0, 3e38);
    assert!(matches!(
        t.validate(),
        Err(ContactError::PointOutsideBox { .. })
    ));
}

#[test]
fn errors_display_what_was_wrong() {
    let e = ContactError::NonFiniteCoefficient {
        site: Site::LateralFemur,
        axis: Axis::Y,
        power: 2,
    };
    assert_eq!(
        e.to_string(),
        "lateral femoral point y: coefficient of flexion^2 is NaN or infinite"
    );
}

#[test]
fn mirroring_negates_z_only_and_is_an_involution() {
    let t = distinct();
    let m = t.mirrored();
    assert_eq!(m.mirrored(), t);
    let (p, q) = (t.evaluate(0.8).unwrap(), m.evaluate(0.8).unwrap());
    for site in Site::ALL {
        let (a, b) = (p.get(site), q.get(site));
        assert_eq!(a.position_m[..2], b.position_m[..2]);
        assert_eq!(a.position_m[2].to_bits(), (-b.position_m[2]).to_bits());
        assert_eq!(
            a.derivative_m_per_rad[2].to_bits(),
            (-b.derivative_m_per_rad[2]).to_bits()
        );
    }
    // The mirrored LCP has its medial points at z = +20 mm.
    assert_eq!(
        LCP.mirrored()
            .evaluate(0.3)
            .unwrap()
            .medial_tibia
            .position_m[2],
        0.020
    );
}

fn any_trajectory() -> impl Strategy<Value = Trajectory> {
    proptest::collection::vec(any::<u32>(), 50).prop_map(|words| {
        let mut record = [0u8; ENCODED_LEN];
        record[0] = FORMAT_VERSION;
        for (chunk, w) in record[1..].chunks_exact_mut(4).zip(words) {
            chunk.copy_from_slice(&w.to_le_bytes());
        }
        Trajectory::from_bytes(&record).unwrap()
    })
}

proptest! {
    /// Any flexion bit pattern on the valid trajectories: never a panic, Ok exactly when finite,
    /// and then finite outputs within the range with `clamped` saying whether the input was in it.
    #[test]
    fn evaluate_any_flexion(bits in any::<u32>()) {
        let theta = f32::from_bits(bits);
        for t in [LCP, distinct()] {
            match t.evaluate(theta) {
                Ok(p) => {
                    prop_assert!(theta.is_finite());
                    prop_assert!(p.flexion_rad >= t.flexion_min_rad && p.flexion_rad <= t.flexion_max_rad);
                    let inside = theta >= t.flexion_min_rad && theta <= t.flexion_max_rad;
                    prop_assert_eq!(p.clamped, !inside);
                    prop_assert!(bits_are_finite(&p));
                }
                Err(e) => {
                    prop_assert!(!theta.is_finite());
                    prop_assert_eq!(e, ContactError::NonFiniteFlexion);
                }
            }
        }
    }

    /// Arbitrary (mostly invalid) trajectories and flexions: no panic, and Ok values are finite.
    #[test]
    fn evaluate_garbage_never_panics(t in any_trajectory(), theta in any::<f32>()) {
        if let Ok(p) = t.evaluate(theta) {
            prop_assert!(bits_are_finite(&p));
        }
        let _ = t.validate();
    }

    /// Whatever validate accepts evaluates to finite points for every finite flexion.
    #[test]
    fn valid_trajectories_evaluate_finite(
        coefficients in proptest::collection::vec(-0.3f32..0.3, 48),
        lo in -0.6f32..1.0,
        width in 0.0f32..2.0,
        theta in -10.0f32..10.0,
    ) {
        let mut t = Trajectory { flexion_min_rad: lo, flexion_max_rad: lo + width, ..LCP };
        let mut values = coefficients.into_iter();
        for site in Site::ALL {
            let path = t.path_mut(site);
            for cubic in [&mut path.x, &mut path.y, &mut path.z] {
                for c in &mut cubic.coefficients {
                    *c = values.next().unwrap();
                }
            }
        }
        if t.validate().is_ok() {
            prop_assert!(t.evaluate(theta).is_ok());
        }
    }
}

fn bits_are_finite(p: &ContactPoints) -> bool {
    p.flexion_rad.is_finite() && bits(p).into_iter().all(|b| f32::from_bits(b).is_finite())
}
