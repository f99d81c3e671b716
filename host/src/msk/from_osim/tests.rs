//! Path (b) on gait2392 and DM (skipped without the data) and on modified copies of them.

use super::*;
use crate::data_or_skip;
use crate::io::osim;
use crate::io::osim::markers::read_marker_set;
use nalgebra::{Isometry3, Point3};

const GAIT2392: &str = "gait2392/gait2392_thelen2003muscle.osim";
const GAIT2392_MARKERS: &str = "gait2392/gait2392_Scale_MarkerSet.xml";
const DM: &str = "gc6-dm/DM.osim";
const DM_MARKERS: &str = "gc6-dm/DM_markers.xml";

/// Properties every reference pose from a model must have (module docs).
fn check_geometry(pose: &ReferencePose) {
    let kinds: Vec<SegmentKind> = pose.segments.iter().map(|s| s.kind).collect();
    assert_eq!(
        kinds,
        [
            SegmentKind::Pelvis,
            SegmentKind::Thigh,
            SegmentKind::Shank,
            SegmentKind::Foot
        ]
    );
    let [pelvis, thigh, shank, foot] = [0, 1, 2, 3].map(|i| &pose.segments[i]);
    // Joint centres are shared exactly between parent and child segments.
    assert_eq!(thigh.distal_m, shank.proximal_m);
    assert_eq!(shank.distal_m, foot.proximal_m);
    assert_eq!(thigh.w, shank.w, "thigh and shank share the knee axis");
    for s in &pose.segments {
        let v = s.proximal_m - s.distal_m;
        assert!((s.u.norm() - 1.0).abs() < 1e-12 && (s.w.norm() - 1.0).abs() < 1e-12);
        assert!(s.u.dot(&s.w).abs() < 1e-12, "{:?}: u ⟂ w", s.kind);
        if s.kind != SegmentKind::Foot {
            assert!(s.u.dot(&v).abs() < 1e-12, "{:?}: u ⟂ v", s.kind);
        }
        // OpenSim's ground: X anterior, Y up, Z right; the default poses stand upright.
        assert!(s.u.x > 0.8, "{:?}: u {:?} is anterior", s.kind, s.u);
        assert!(s.w.z > 0.8, "{:?}: w {:?} points right", s.kind, s.w);
        if s.kind != SegmentKind::Foot {
            assert!(v.y > 0.9 * v.norm(), "{:?}: v {:?} is proximal", s.kind, v);
        }
    }
    // The pelvis hangs from the lumbar joint down to the hips.
    assert!(pelvis.proximal_m.y > thigh.proximal_m.y);
}

#[test]
fn gait2392_right_leg_is_the_sum_of_its_body_offsets() {
    let path = data_or_skip!(GAIT2392);
    let model = osim::read(&path).unwrap();
    let markers = read_marker_set(data_or_skip!(GAIT2392_MARKERS)).unwrap();
    let pose = from_osim(&model, &markers, Side::Right).unwrap();
    check_geometry(&pose);

    // gait2392's default pose has every coordinate at 0 and no frame orientations, so every body
    // frame is parallel to the ground and positions add up: an oracle built from the offsets.
    let t = |j: &str| {
        let j = model.joint(j).unwrap();
        Vector3::from(j.parent.translation_m) - Vector3::from(j.child.translation_m)
    };
    let knee_translation = {
        let st = model
            .joint("knee_r")
            .unwrap()
            .spatial_transform
            .clone()
            .unwrap();
        Vector3::from_iterator(st.translations.iter().map(|a| a.function.value(0.0)))
    };
    let pelvis_origin = Vector3::new(0.0, 0.95, 0.0); // pelvis_ty default
    let hip = pelvis_origin + t("hip_r");
    let knee = hip + t("knee_r") + knee_translation;
    let ankle = knee + t("ankle_r");
    let toe = ankle + t("subtalar_r") + t("mtp_r");
    let [pelvis, thigh, shank, foot] = [0, 1, 2, 3].map(|i| &pose.segments[i]);
    for (got, want) in [
        (thigh.proximal_m, hip),
        (thigh.distal_m, knee),
        (shank.distal_m, ankle),
        (foot.distal_m, toe),
        (pelvis.proximal_m, pelvis_origin + t("back")),
    ] {
        assert!((got - want).norm() < 1e-12, "{got:?} vs {want:?}");
    }
    // The file's own numbers: hip (-0.0707, -0.0661, 0.0835) below the pelvis, the ankle 0.43 m
    // below the tibia origin, the knee between the spline knots around 0 rad.
    assert!((hip - Vector3::new(-0.0707, 0.95 - 0.0661, 0.0835)).norm() < 1e-12);
    let thigh_length_m = (hip - knee).norm();
    assert!(
        (0.395264..=0.3966).contains(&(knee - hip).y.abs()),
        "{thigh_length_m}"
    );
    assert!(((knee - ankle).norm() - 0.43).abs() < 1e-12);
    // The pelvis spans both hips.
    assert!((pelvis.distal_m - Vector3::new(-0.0707, 0.95 - 0.0661, 0.0)).norm() < 1e-12);
    // Knee axis = femoral z; ankle axis = Delp's talocrural axis as written in ankle_r.
    assert!((thigh.w - Vector3::z()).norm() < 1e-12);
    let delp = Vector3::new(-0.10501355, -0.17402245, 0.97912632);
    assert!((foot.w - delp.normalize()).norm() < 1e-8, "{:?}", foot.w);

    // Markers: pelvis 3 (R.ASIS, L.ASIS, V.Sacral), femur 5, tibia 5, calcaneus 6, all right.
    let names = |s: &SegmentGeometry| s.markers.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(pelvis), ["R.ASIS", "L.ASIS", "V.Sacral"]);
    for (s, n) in [(thigh, 5), (shank, 5), (foot, 6)] {
        assert_eq!(s.markers.len(), n, "{:?}", s.kind);
        assert!(
            s.markers.iter().all(|(l, _)| l.starts_with("R.")),
            "{:?}",
            names(s)
        );
    }
    // A marker sits at its body's origin plus its location (frames parallel to the ground).
    let knee_lat = markers.marker("R.Knee.Lat").unwrap();
    let (_, p) = thigh
        .markers
        .iter()
        .find(|(n, _)| n == "R.Knee.Lat")
        .unwrap();
    assert!((p - (hip + Vector3::from(knee_lat.location_m))).norm() < 1e-12);
}

#[test]
fn gait2392_left_leg_mirrors_the_right_with_w_to_the_right() {
    let path = data_or_skip!(GAIT2392);
    let model = osim::read(&path).unwrap();
    let markers = read_marker_set(data_or_skip!(GAIT2392_MARKERS)).unwrap();
    let right = from_osim(&model, &markers, Side::Right).unwrap();
    let left = from_osim(&model, &markers, Side::Left).unwrap();
    check_geometry(&left);
    assert_eq!(left.side, Side::Left);
    let mirror = |v: Vector3<f64>| Vector3::new(v.x, v.y, -v.z);
    for (r, l) in right.segments.iter().zip(&left.segments).skip(1) {
        // The model is left-right symmetric: points mirror; w still points right, so the
        // mirrored w is −w.
        assert!(
            (mirror(r.proximal_m) - l.proximal_m).norm() < 1e-9,
            "{:?}",
            r.kind
        );
        assert!(
            (mirror(r.distal_m) - l.distal_m).norm() < 1e-9,
            "{:?}",
            r.kind
        );
        assert!((mirror(r.w) + l.w).norm() < 1e-8, "{:?}", r.kind);
        assert!(l.markers.iter().all(|(n, _)| n.starts_with("L.")));
        assert_eq!(r.markers.len(), l.markers.len());
    }
}

/// Moving the whole model (pelvis coordinates away from their defaults) moves the reference
/// pose rigidly: the construction depends on the model, not on where it stands.
#[test]
fn a_moved_pelvis_moves_the_reference_pose_rigidly() {
    let path = data_or_skip!(GAIT2392);
    let model = osim::read(&path).unwrap();
    let markers = read_marker_set(data_or_skip!(GAIT2392_MARKERS)).unwrap();
    let rest = from_osim(&model, &markers, Side::Right).unwrap();
    let mut moved_model = model.clone();
    let values = [
        ("pelvis_tilt", 0.3),
        ("pelvis_list", -0.2),
        ("pelvis_rotation", 0.7),
        ("pelvis_tx", 1.5),
        ("pelvis_tz", -0.4),
    ];
    for j in &mut moved_model.joints {
        for c in &mut j.coordinates {
            if let Some((_, v)) = values.iter().find(|(n, _)| *n == c.name) {
                c.default_value = *v;
            }
        }
    }
    let moved = from_osim(&moved_model, &markers, Side::Right).unwrap();
    let x: Isometry3<f64> = {
        let a = osim::kinematics::default_pose(&model).unwrap();
        let b = osim::kinematics::default_pose(&moved_model).unwrap();
        b.ground_from_body("pelvis").unwrap() * a.ground_from_body("pelvis").unwrap().inverse()
    };
    assert!(x.rotation.angle() > 0.5);
    let p = |v: Vector3<f64>| (x * Point3::from(v)).coords;
    for (a, b) in rest.segments.iter().zip(&moved.segments) {
        assert!((p(a.proximal_m) - b.proximal_m).norm() < 1e-12);
        assert!((p(a.distal_m) - b.distal_m).norm() < 1e-12);
        assert!((x.rotation * a.u - b.u).norm() < 1e-12);
        assert!((x.rotation * a.w - b.w).norm() < 1e-12);
        for ((na, pa), (nb, pb)) in a.markers.iter().zip(&b.markers) {
            assert_eq!(na, nb);
            assert!((p(*pa) - pb).norm() < 1e-12);
        }
    }
}

#[test]
fn dm_right_leg_with_its_knee_translations_without_the_patella_marker() {
    let path = data_or_skip!(DM);
    let model = osim::read(&path).unwrap();
    let markers = read_marker_set(data_or_skip!(DM_MARKERS)).unwrap();
    let pose = from_osim(&model, &markers, Side::Right).unwrap();
    check_geometry(&pose);
    let [_, thigh, shank, foot] = [0, 1, 2, 3].map(|i| &pose.segments[i]);
    // Thigh markers: femur_r's 6, not patella_r's (the patella moves on the femur, pf_r).
    assert_eq!(thigh.markers.len(), 6);
    assert!(!thigh.markers.iter().any(|(n, _)| n == "R.Patella"));
    assert_eq!(shank.markers.len(), 5);
    assert_eq!(foot.markers.len(), 8);
    // The knee centre is the tibia origin: femoral knee frame + the knee's default translations
    // (knee_tx/ty/tz_r = −4.3, 8.0, −9.6 mm, rotated by the knee's default angles).
    let poses = osim::kinematics::default_pose(&model).unwrap();
    let knee = model.joint("knee_r").unwrap();
    let femoral = poses.ground_from_frame(&knee.parent).unwrap();
    let d = femoral.inverse() * Point3::from(thigh.distal_m);
    let want = Vector3::new(-0.004326, 0.007976, -0.009608);
    assert!((d.coords - want).norm() < 1e-12, "{d:?}");
    // The knee axis is the femoral knee frame's z, in the ground.
    assert!((thigh.w - femoral.rotation * Vector3::z()).norm() < 1e-12);
    // DM's knee frame sits 0.4267 m below the femur origin.
    let femur_length_m = (thigh.proximal_m - femoral.translation.vector).norm();
    assert!((femur_length_m - 0.426_69).abs() < 1e-3, "{femur_length_m}");
}

#[test]
fn bad_models_and_marker_sets_are_errors_naming_what_is_wrong() {
    let path = data_or_skip!(GAIT2392);
    let model = osim::read(&path).unwrap();
    let markers = read_marker_set(data_or_skip!(GAIT2392_MARKERS)).unwrap();

    let mut stray = markers.clone();
    stray.markers[3].body = "humerus_r".into();
    let e = from_osim(&model, &stray, Side::Right)
        .unwrap_err()
        .to_string();
    assert!(e.contains("Top.Head") && e.contains("humerus_r"), "{e}");

    let mut no_toes = model.clone();
    no_toes.joints.retain(|j| j.name != "mtp_r");
    let e = from_osim(&no_toes, &markers, Side::Right)
        .unwrap_err()
        .to_string();
    assert!(e.contains("toes_r") && e.contains("toe joint"), "{e}");

    let mut locked = model.clone();
    let knee = locked
        .joints
        .iter_mut()
        .find(|j| j.name == "knee_r")
        .unwrap();
    for a in &mut knee.spatial_transform.as_mut().unwrap().rotations {
        a.coordinate = None;
    }
    let e = from_osim(&locked, &markers, Side::Right)
        .unwrap_err()
        .to_string();
    assert!(e.contains("knee_r") && e.contains("knee axis"), "{e}");

    let mut collapsed = model.clone();
    // gait2392's knee frame is at the femur origin: without the knee's translations the thigh
    // has no length.
    let knee = collapsed
        .joints
        .iter_mut()
        .find(|j| j.name == "knee_r")
        .unwrap();
    for a in &mut knee.spatial_transform.as_mut().unwrap().translations {
        a.function = Function::Constant { value: 0.0 };
    }
    let e = from_osim(&collapsed, &markers, Side::Right)
        .unwrap_err()
        .to_string();
    assert!(e.contains("Thigh") && e.contains("coincide"), "{e}");
}
