use std::path::Path;

use genu_core::contact::Site;

use super::*;
use crate::contact_points::contact::{CompartmentContact, FrameContact};

/// Known cubics, `[site][axis]`, ascending powers of θ (rad), metres: plausible contact paths
/// (posterior roll-back of the tibial points, constant-ish heights, ±20 mm ML).
const TRUE: [[[f64; 4]; 3]; 4] = [
    [
        [0.004, -0.010, 0.002, 0.001],
        [0.010, 0.0005, -0.0002, 0.0],
        [-0.021, 0.001, 0.0005, -0.0002],
    ],
    [
        [-0.002, 0.030, -0.010, 0.002],
        [-0.030, 0.004, 0.006, -0.001],
        [-0.022, 0.0, 0.001, 0.0],
    ],
    [
        [0.003, -0.006, -0.001, 0.0015],
        [0.011, -0.0005, 0.0, 0.0001],
        [0.019, 0.002, -0.001, 0.0003],
    ],
    [
        [-0.001, 0.025, -0.008, 0.0005],
        [-0.031, 0.003, 0.005, -0.0008],
        [0.020, -0.001, 0.0, 0.0],
    ],
];

fn cubic(c: [f64; 4], t: f64) -> f64 {
    c[0] + c[1] * t + c[2] * t * t + c[3] * t * t * t
}

/// Frames at `flexion_deg`, coordinates from [`TRUE`] plus `noise(frame, site, axis)`.
fn frames(flexion_deg: &[f64], noise: impl Fn(usize, usize, usize) -> f64) -> Vec<FrameContact> {
    flexion_deg
        .iter()
        .enumerate()
        .map(|(i, &deg)| {
            let t = deg.to_radians();
            let p = |s: usize| [0, 1, 2].map(|a| cubic(TRUE[s][a], t) + noise(i, s, a));
            let k = |tib: usize, fem: usize| CompartmentContact {
                tibia_m: p(tib),
                femur_m: p(fem),
                min_distance_m: 0.001,
                penetration: false,
                area_m2: 1e-4,
                vertices: 10,
            };
            FrameContact {
                label: format!("{deg}"),
                flexion_deg: deg,
                medial: k(0, 1),
                lateral: k(2, 3),
            }
        })
        .collect()
}

#[test]
fn exact_cubics_are_recovered_from_five_squat_postures_and_from_a_gait_cycle() {
    let squat = [0.0, 15.0, 30.0, 45.0, 70.0];
    let gait: Vec<f64> = (0..101)
        .map(|i| 5.0 + 24.0 * (1.0 - (f64::from(i) * 0.0628).cos()))
        .collect();
    for angles in [&squat[..], &gait[..]] {
        let fit = fit(&frames(angles, |_, _, _| 0.0)).unwrap();
        for (s, site) in TRUE.iter().enumerate() {
            for (a, axis) in site.iter().enumerate() {
                for (k, want) in axis.iter().enumerate() {
                    let got = fit.coefficients_f64[s][a][k];
                    assert!(
                        (got - want).abs() < 1e-9,
                        "site {s} axis {a} c{k}: {got} vs {want}"
                    );
                }
                assert!(fit.rms_m[s][a] < 1e-12);
            }
        }
        let lo = angles.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = angles.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!((fit.flexion_range_deg.0 - lo).abs() < 1e-12);
        assert!((fit.flexion_range_deg.1 - hi).abs() < 1e-12);
        assert_eq!(fit.frames, angles.len());
    }
}

#[test]
fn residuals_measure_what_the_cubic_cannot_follow() {
    // A ±1 mm alternating perturbation of the medial tibial x over 40 evenly spread angles is
    // nearly orthogonal to every cubic: RMS ≈ 1 mm; the cubic absorbs a little of it at the
    // range ends, where the largest residual rises somewhat above 1 mm; the R² of that
    // coordinate drops while untouched ones stay at 1.
    let angles: Vec<f64> = (0..40).map(|i| f64::from(i) * 1.5).collect();
    let noisy = frames(&angles, |i, s, a| {
        if (s, a) == (0, 0) {
            if i % 2 == 0 { 0.001 } else { -0.001 }
        } else {
            0.0
        }
    });
    let fit = fit(&noisy).unwrap();
    let r = fit.residuals[0][0];
    assert!((r.rms_m - 0.001).abs() < 2e-5, "rms {}", r.rms_m);
    assert!(r.max_m >= r.rms_m && r.max_m < 0.0013, "max {}", r.max_m);
    assert!(r.r_squared < 0.9, "R² {}", r.r_squared);
    assert!(fit.residuals[1][0].r_squared > 1.0 - 1e-12);
    // The least-squares cubic stays within the perturbation of the true one.
    let t = 0.5;
    let got = fit.evaluate_m(t).points_m[0][0];
    assert!((got - cubic(TRUE[0][0], t)).abs() < 2e-4);
}

#[test]
fn too_few_postures_and_non_finite_points_are_errors() {
    let err = fit(&frames(&[0.0, 15.0, 30.0], |_, _, _| 0.0)).unwrap_err();
    assert!(matches!(err, FitError::TooFewFrames { frames: 3 }), "{err}");
    let err = fit(&frames(&[0.0, 15.0, 15.0, 30.0, 0.0], |_, _, _| 0.0)).unwrap_err();
    assert!(
        matches!(
            err,
            FitError::TooFewPostures {
                distinct: 3,
                frames: 5
            }
        ),
        "{err}"
    );
    let mut bad = frames(&[0.0, 15.0, 30.0, 45.0, 70.0], |_, _, _| 0.0);
    bad[3].lateral.femur_m[1] = f64::NAN;
    let err = fit(&bad).unwrap_err();
    assert!(
        matches!(&err, FitError::NonFinite { label } if label == "45"),
        "{err}"
    );
}

#[test]
fn a_fit_the_device_would_reject_is_an_error() {
    // Coordinates of 0.5 m (a unit mistake: millimetres read as metres) exceed the core's box.
    let far = frames(&[0.0, 15.0, 30.0, 45.0, 70.0], |_, s, a| {
        if (s, a) == (2, 2) { 0.5 } else { 0.0 }
    });
    let err = fit(&far).unwrap_err();
    assert!(matches!(err, FitError::Rejected(_)), "{err}");
    assert!(err.to_string().contains("lateral tibial point z"), "{err}");
}

#[test]
fn trajectory_file_round_trips_and_the_device_matches_the_host_within_10_um() {
    let angles: Vec<f64> = (0..30).map(|i| 3.0 + f64::from(i) * 2.1).collect();
    let fitted = fit(&frames(&angles, |i, s, a| {
        1e-4 * ((i * 7 + s * 3 + a) % 5) as f64
    }))
    .unwrap();
    let file = TrajectoryFile::from_fit(&fitted, "synthetic");
    let text = file.to_toml_string().unwrap();
    assert!(
        text.starts_with("format = \"genu-trajectory\"\nversion = 1\n"),
        "{text}"
    );
    let back = TrajectoryFile::from_toml_str(&text, Path::new("t.toml")).unwrap();
    assert_eq!(back, file);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trajectory.toml");
    write_toml(&path, &file).unwrap();
    let read = read_toml(&path).unwrap();
    assert_eq!(read, file);

    let device = read.trajectory().unwrap();
    assert_eq!(device, fitted.trajectory);
    let (lo, hi) = (read.flexion_range.min_rad, read.flexion_range.max_rad);
    let mut worst = 0.0f64;
    // Inside the range, and 0.3 rad beyond both ends.
    for i in 0..=200 {
        let theta = lo - 0.3 + (hi - lo + 0.6) * f64::from(i) / 200.0;
        let host = read.evaluate_m(theta);
        let core = device.evaluate(theta as f32).unwrap();
        // f32 rounding of a range end may move the clamp by an ulp; skip the ends' neighbourhood.
        let near_end = (theta - lo).abs() < 1e-6 || (theta - hi).abs() < 1e-6;
        if !near_end {
            assert_eq!(host.clamped, core.clamped, "θ = {theta}");
            assert_eq!(host.clamped, theta < lo || theta > hi);
        }
        for (s, site) in Site::ALL.into_iter().enumerate() {
            let c = core.get(site).position_m;
            for (h, d) in host.points_m[s].iter().zip(c) {
                worst = worst.max((h - f64::from(d)).abs());
            }
        }
        if host.clamped {
            let end = if theta < lo { lo } else { hi };
            // Clamped means evaluated at the end itself, exactly.
            assert!(host.flexion_rad.to_bits() == end.to_bits());
            assert!(host.points_m == read.evaluate_m(end).points_m);
        }
    }
    assert!(worst < 1e-5, "device vs host: {worst} m");
}

#[test]
fn a_foreign_or_future_or_inconsistent_file_is_refused_with_the_key() {
    let angles = [0.0, 15.0, 30.0, 45.0, 70.0];
    let file = TrajectoryFile::from_fit(&fit(&frames(&angles, |_, _, _| 0.0)).unwrap(), "s");
    let good = file.to_toml_string().unwrap();
    let p = Path::new("t.toml");
    let cases = [
        (good.replace("genu-trajectory", "other-format"), "format"),
        (good.replace("version = 1", "version = 2"), "version"),
        (
            good.replacen("min-deg = 0.0", "min-deg = 1.0", 1),
            "flexion-range.min-deg",
        ),
        (
            good.replacen("frames = 5", "frames = 5\nextra = 1", 1),
            "extra",
        ),
        ("not = [toml".to_owned(), "t.toml"),
    ];
    for (text, key) in cases {
        assert_ne!(text, good);
        let err = TrajectoryFile::from_toml_str(&text, p).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("t.toml") && msg.contains(key), "{key}: {msg}");
    }
    // A coefficient turned NaN (TOML writes `nan`).
    let mut broken = file.clone();
    broken.medial_tibia.x.coefficients[2] = f64::NAN;
    let text = broken.to_toml_string().unwrap();
    let err = TrajectoryFile::from_toml_str(&text, p).unwrap_err();
    assert!(
        err.to_string().contains("medial-tibia.x.coefficients"),
        "{err}"
    );
    assert!(read_toml(Path::new("/nonexistent/t.toml")).is_err());
}

#[test]
fn dm_gait_contact_paths_fit_cubics_of_flexion_within_3_mm() {
    let Some(frames) = crate::contact_points::contact::tests::dm_frames(
        &crate::contact_points::contact::ContactConfig::default(),
    ) else {
        return;
    };
    let fit = fit(&frames).unwrap();
    let names = [
        "medial tibia",
        "medial femur",
        "lateral tibia",
        "lateral femur",
    ];
    for (s, name) in names.iter().enumerate() {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            let r = fit.residuals[s][a];
            eprintln!(
                "DM {name} {axis}: RMS {:.2} mm, max {:.2} mm, R² {:.3}",
                r.rms_m * 1e3,
                r.max_m * 1e3,
                r.r_squared
            );
            assert!(r.rms_m <= 0.003, "{name} {axis}: RMS {} mm", r.rms_m * 1e3);
        }
    }
    eprintln!(
        "DM flexion range {:.1}..{:.1}°",
        fit.flexion_range_deg.0, fit.flexion_range_deg.1
    );
    // The range is the fluoroscopic cycle's (zrot −0.093…−0.928 rad, flexion positive; the
    // ZXY flexion differs from the X-Y-Z zrot by second-order terms of the small ab/adduction
    // and rotation).
    assert!((fit.flexion_range_deg.0 - 0.093f64.to_degrees()).abs() < 1.0);
    assert!((fit.flexion_range_deg.1 - 0.928f64.to_degrees()).abs() < 1.0);
}
