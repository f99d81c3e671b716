use genu_core::contact::LCP;
use genu_core::estimator::DEFAULT_GROUPS as K;
use genu_core::reduced::stand_in;

use super::*;
use crate::data_or_skip;

const GAIT2392: &str = "gait2392/gait2392_thelen2003muscle.osim";
const OG3: &str = "gc4-jw/jw_ngait_og3.c3d";
/// JW's body weight: 66.7 kg (data README) × 9.81 m/s².
const JW_WEIGHT_N: f32 = 66.7 * 9.81;

fn jw_leg() -> Option<(crate::io::osim::Model, Leg)> {
    let model = crate::io::osim::read(crate::io::data::require("reduce", GAIT2392)?).unwrap();
    let trial = crate::io::c3d::read_c3d(&crate::io::data::require("reduce", OG3)?).unwrap();
    let leg = Leg::from_markers(&model, &trial.markers, Side::Right).unwrap();
    Some((model, leg))
}

#[test]
fn default_groups_are_the_core_groups() {
    let names: Vec<&str> = DEFAULT_GROUPS.iter().map(|g| g.name).collect();
    assert_eq!(names, stand_in::GROUP_NAMES);
    let units: usize = DEFAULT_GROUPS.iter().map(|g| g.members.len()).sum();
    assert_eq!(units, 13);
}

#[test]
fn pose_at_gives_the_flexion_and_closes_the_contacts() {
    let _ = data_or_skip!(GAIT2392);
    let _ = data_or_skip!(OG3);
    let Some((_, leg)) = jw_leg() else { return };
    for deg in [0.0f64, 30.0, 65.0, 100.0] {
        let q = leg.pose_at(&LCP, deg.to_radians()).unwrap();
        let thigh = q[1].frame().unwrap();
        let shank = q[2].frame().unwrap();
        let flexion =
            crate::contact_points::pose::knee_angles_deg(&(shank.inverse() * thigh)).flexion_deg;
        assert!((flexion - deg).abs() < 1e-9, "{deg}: {flexion}");
        // The medial contact points coincide along z exactly and in x, y to half the
        // medial-lateral disagreement of the trajectory (least squares of the five rows).
        let c = LCP.evaluate(deg.to_radians() as f32).unwrap();
        let v = |p: [f32; 3]| Vector3::from(p.map(f64::from));
        let knee = thigh
            .inverse_transform_point(&Point3::from(q[1].r_d_m()))
            .coords;
        let femur_lab = |p: Vector3<f64>| thigh * Point3::from(knee + p);
        let in_tibia = |p: Point3<f64>| shank.inverse_transform_point(&p).coords;
        let med = in_tibia(femur_lab(v(c.medial_femur.position_m))) - v(c.medial_tibia.position_m);
        let lat =
            in_tibia(femur_lab(v(c.lateral_femur.position_m))) - v(c.lateral_tibia.position_m);
        assert!(med.z.abs() < 1e-9, "{deg}: {med}");
        assert!((med.x + lat.x).abs() < 1e-9 && (med.y + lat.y).abs() < 1e-9);
        eprintln!(
            "{deg}°: contact gaps medial {:.2} mm, lateral {:.2} mm",
            med.norm() * 1e3,
            lat.xy().norm() * 1e3
        );
        assert!(
            med.norm() < 0.005 && lat.xy().norm() < 0.005,
            "{deg}: {med} {lat}"
        );
    }
}

#[test]
fn jw_reduction_strengths_fits_and_config() {
    let _ = data_or_skip!(GAIT2392);
    let _ = data_or_skip!(OG3);
    let Some((model, leg)) = jw_leg() else { return };
    let r = reduce(&leg, &LCP, &DEFAULT_GROUPS, &Weighting::MaxIsometricForce).unwrap();
    for (g, spec) in r.groups.iter().zip(&DEFAULT_GROUPS) {
        // Strengths: the members' max_isometric_force as read from the model file.
        let sum: f64 = spec
            .members
            .iter()
            .map(|m| {
                let name = format!("{m}_r");
                model
                    .muscles
                    .iter()
                    .find(|u| u.name == name)
                    .unwrap()
                    .max_isometric_force_n
            })
            .sum();
        assert!((g.f_max_n - sum).abs() < 1e-9, "{}", g.name);
        assert!((f64::from(g.group.f_max_n) - sum).abs() <= sum * 1e-7);
        eprintln!(
            "{:22} f_max {:6.0} N  point rms {:.2} max {:.2} mm  direction rms {:.2} max {:.2}°  moment arm rms {:.2} max {:.2} mm",
            g.name,
            g.f_max_n,
            g.point_rms_m * 1e3,
            g.point_max_m * 1e3,
            g.direction_rms_deg,
            g.direction_max_deg,
            g.moment_arm_rms_m * 1e3,
            g.moment_arm_max_m * 1e3
        );
    }
    for g in &r.groups {
        assert!(
            g.moment_arm_rms_m <= MOMENT_ARM_RMS_TOLERANCE_M,
            "{}: {}",
            g.name,
            g.moment_arm_rms_m
        );
        assert!(
            g.moment_arm_max_m <= MOMENT_ARM_MAX_TOLERANCE_M,
            "{}: {}",
            g.name,
            g.moment_arm_max_m
        );
    }
    let config = r.config::<K>(&LCP, JW_WEIGHT_N).unwrap();
    config.validate().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("jw.bin");
    let view = dir.path().join("jw.toml");
    crate::device::config::write(&bin, &config, None).unwrap();
    crate::device::config::write(&view, &config, Some(&stand_in::GROUP_NAMES)).unwrap();
    assert_eq!(crate::device::config::read::<K>(&bin).unwrap(), config);
    assert_eq!(crate::device::config::read::<K>(&view).unwrap(), config);
}

/// The fitted lines reproduce the sampled moment per newton `r × d` within 2 mm RMS (5 % of a
/// 4 cm moment arm) ...
const MOMENT_ARM_RMS_TOLERANCE_M: f64 = 0.002;
/// ... and 6 mm at worst: gait2392's conditional via points switch the path at fixed knee
/// angles, a kink that a cubic of flexion smooths over.
const MOMENT_ARM_MAX_TOLERANCE_M: f64 = 0.006;
