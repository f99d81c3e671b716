#![allow(clippy::float_cmp)]
//! Scaling gait2392 to subject01 (skipped without the data), and small synthetic cases.

use super::*;
use crate::data_or_skip;
use crate::io::osim::markers::read_marker_set;
use crate::io::trc::read_trc;

const SETUP: &str = "gait2392/subject01_Setup_Scale.xml";
const MODEL: &str = "gait2392/gait2392_thelen2003muscle.osim";
const MARKERS: &str = "gait2392/gait2392_Scale_MarkerSet.xml";
const STATIC: &str = "gait2392/subject01_static.trc";

struct Subject01 {
    setup: ScaleSetup,
    model: Model,
    markers: MarkerSet,
    trial: MarkerTable,
}

fn subject01() -> Option<Subject01> {
    let [setup, model, markers, trial] =
        [SETUP, MODEL, MARKERS, STATIC].map(|f| crate::io::data::require("osim::scale::tests", f));
    Some(Subject01 {
        setup: read_scale_setup(setup?).unwrap(),
        model: crate::io::osim::read(model?).unwrap(),
        markers: read_marker_set(markers?).unwrap(),
        trial: read_trc(trial?).unwrap(),
    })
}

#[test]
fn subject01_setup_is_read() {
    let path = data_or_skip!(SETUP);
    let s = read_scale_setup(&path).unwrap();
    assert_eq!(s.name, "subject01");
    assert_eq!(s.mass_kg, 72.6);
    assert_eq!(s.model_file.as_deref(), Some("gait2392_simbody.osim"));
    assert_eq!(
        s.marker_set_file.as_deref(),
        Some("gait2392_Scale_MarkerSet.xml")
    );
    assert_eq!(
        s.scaling_order,
        [ScalingStep::Measurements, ScalingStep::ManualScale]
    );
    let names: Vec<&str> = s.measurements.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["torso", "pelvis", "thigh", "shank", "foot"]);
    let thigh = &s.measurements[2];
    assert_eq!(
        thigh.marker_pairs,
        [
            ["R.ASIS".to_string(), "R.Knee.Lat".to_string()],
            ["L.ASIS".to_string(), "L.Knee.Lat".to_string()]
        ]
    );
    let bodies: Vec<&str> = thigh.bodies.iter().map(|(b, _)| b.as_str()).collect();
    assert_eq!(bodies, ["femur_r", "femur_l", "patella_r", "patella_l"]);
    assert!(thigh.bodies.iter().all(|(_, a)| *a == [true; 3]));
    assert_eq!(s.manual_scales.len(), 4);
    assert_eq!(s.manual_scales[0].body, "femur_r");
    assert_eq!(s.manual_scales[0].scales, [1.14724; 3]);
    assert_eq!(s.manual_scales[2].scales, [0.988523; 3]);
    assert_eq!(s.time_range_s, Some([1.0, 2.0]));
    assert!(s.preserve_mass_distribution);
    assert_eq!(s.marker_file.as_deref(), Some("subject01_static.trc"));
    assert!(s.resolve("subject01_static.trc").exists());
    let w = |n: &str| s.marker_weights.iter().find(|(m, _)| m == n).unwrap().1;
    assert_eq!((w("R.ASIS"), w("Sternum")), (1000.0, 1.0));
}

/// The mean over the time range of each frame's pair distance: an oracle computed differently
/// from [`measure`] (which averages positions first); for a static trial the two agree to a
/// fraction of a millimetre.
fn mean_frame_distance_m(trial: &MarkerTable, a: &str, b: &str, range_s: [f64; 2]) -> f64 {
    let (ia, ib) = (
        trial.marker_index(a).unwrap(),
        trial.marker_index(b).unwrap(),
    );
    let mut sum = 0.0;
    let mut n = 0;
    for f in 0..trial.n_frames() {
        let t = trial.time_s[f];
        if t < range_s[0] - 1e-9 || t > range_s[1] + 1e-9 {
            continue;
        }
        let (pa, pb) = (
            trial.position(f, ia).unwrap(),
            trial.position(f, ib).unwrap(),
        );
        let d: f64 = (0..3).map(|k| (pa[k] - pb[k]).powi(2)).sum::<f64>().sqrt();
        if d.is_finite() {
            sum += d / 1000.0;
            n += 1;
        }
    }
    assert!(n > 50, "{n} frames");
    sum / n as f64
}

#[test]
fn subject01_measurements_are_sane_deterministic_and_match_the_trial() {
    let Some(s) = subject01() else { return };
    let m = measure(&s.setup, &s.model, &s.markers, &s.trial).unwrap();
    assert_eq!(
        m,
        measure(&s.setup, &s.model, &s.markers, &s.trial).unwrap()
    );
    let names: Vec<&str> = m.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["torso", "pelvis", "thigh", "shank", "foot"]);
    for f in &m {
        // A 1.80 m, 72.6 kg subject against the 1.80 m, 75 kg generic model: within ±15 %.
        assert!((0.85..1.15).contains(&f.factor), "{}: {}", f.name, f.factor);
        let mean: f64 = f
            .pairs
            .iter()
            .map(|p| p.experimental_m / p.model_m)
            .sum::<f64>()
            / f.pairs.len() as f64;
        assert_eq!(f.factor, mean);
        for p in &f.pairs {
            let d = mean_frame_distance_m(&s.trial, &p.markers[0], &p.markers[1], [1.0, 2.0]);
            assert!((d - p.experimental_m).abs() < 5e-4, "{:?}: {d}", p.markers);
        }
    }
    // The model's ASIS markers are 2 × 0.128 m apart in the marker set file.
    assert!((m[1].pairs[0].model_m - 0.256).abs() < 1e-12);
    // The generic model is symmetric: both legs' pairs have the same model distance.
    for f in &m[2..] {
        assert!(
            (f.pairs[0].model_m - f.pairs[1].model_m).abs() < 1e-12,
            "{}",
            f.name
        );
    }
}

#[test]
fn subject01_scaled_model_follows_the_setup() {
    let Some(s) = subject01() else { return };
    let scaled = scale_subject(&s.setup, &s.model, &s.markers, &s.trial).unwrap();
    let factor = |b: &str| scaled.factors.iter().find(|(n, _)| n == b).unwrap().1;
    let measured = |n: &str| {
        scaled
            .measurements
            .iter()
            .find(|f| f.name == n)
            .unwrap()
            .factor
    };
    // scaling_order "measurements manualScale": the file's manual factors replace the thigh
    // and shank measurements for the femurs and tibias; the other bodies keep the measurements.
    assert_eq!(factor("femur_r"), [1.14724; 3]);
    assert_eq!(factor("tibia_l"), [0.988523; 3]);
    // gait2392 has no patella: the thigh measurement's patella scales are left out.
    assert_eq!(scaled.ignored_bodies, ["patella_r", "patella_l"]);
    assert_eq!(factor("talus_r"), [measured("shank"); 3]);
    assert_eq!(factor("calcn_r"), [measured("foot"); 3]);
    assert_eq!(factor("pelvis"), [measured("pelvis"); 3]);
    assert_eq!(factor("torso"), [measured("torso"); 3]);
    assert!((scaled.model.total_mass_kg() - 72.6).abs() < 1e-9);

    // Scaled lengths: the pelvis's ASIS distance becomes the subject's; the thigh (knee splines
    // in the femur) and the shank (ankle offset in the tibia) scale by their bodies' factors.
    let before = crate::io::osim::kinematics::default_pose(&s.model).unwrap();
    let after = crate::io::osim::kinematics::default_pose(&scaled.model).unwrap();
    let dist = |p: &crate::io::osim::kinematics::BodyPoses, set: &MarkerSet, a: &str, b: &str| {
        let point = |n: &str| {
            let m = set.marker(n).unwrap();
            p.point_m(&m.body, m.location_m).unwrap()
        };
        (point(a) - point(b)).norm()
    };
    let asis = dist(&after, &scaled.markers, "R.ASIS", "L.ASIS");
    assert!((asis - scaled.measurements[1].pairs[0].experimental_m).abs() < 1e-12);
    let origin = |p: &crate::io::osim::kinematics::BodyPoses, b: &str| {
        p.ground_from_body(b).unwrap().translation.vector
    };
    let length = |p: &crate::io::osim::kinematics::BodyPoses, a: &str, b: &str| {
        (origin(p, a) - origin(p, b)).norm()
    };
    let thigh = length(&after, "femur_r", "tibia_r") / length(&before, "femur_r", "tibia_r");
    let shank = length(&after, "tibia_r", "talus_r") / length(&before, "tibia_r", "talus_r");
    assert!((thigh - 1.14724).abs() < 1e-12, "{thigh}");
    assert!((shank - 0.988523).abs() < 1e-12, "{shank}");
    // Markers move with their bodies: a femur marker's location scales by the femur's factors.
    let (a, b) = (
        s.markers.marker("R.Thigh.Front").unwrap(),
        scaled.markers.marker("R.Thigh.Front").unwrap(),
    );
    for k in 0..3 {
        assert!((b.location_m[k] - 1.14724 * a.location_m[k]).abs() < 1e-15);
    }
}

#[test]
fn bad_setups_and_trials_are_errors_naming_what_is_wrong() {
    let Some(s) = subject01() else { return };
    let mut trial = s.trial.clone();
    let k = trial.marker_index("R.Knee.Lat").unwrap();
    trial.labels[k] = "R.Knee.Lateral".into();
    let e = measure(&s.setup, &s.model, &s.markers, &trial)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("thigh") && e.contains("R.Knee.Lat") && e.contains("1 and 2 s"),
        "{e}"
    );

    let mut markers = s.markers.clone();
    markers.markers.retain(|m| m.name != "Top.Head");
    let e = measure(&s.setup, &s.model, &markers, &s.trial)
        .unwrap_err()
        .to_string();
    assert!(e.contains("torso") && e.contains("Top.Head"), "{e}");

    // A body the model lacks: scale_model refuses it, scale_subject lists it (OpenSim warns).
    let e = scale_model(
        &s.model,
        &s.markers,
        &[("femur_x".to_string(), [1.1; 3])],
        None,
        &s.setup.source,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("femur_x") && e.contains("subject01_Setup_Scale.xml"),
        "{e}"
    );
    let mut setup = s.setup.clone();
    setup.manual_scales[0].body = "femur_x".into();
    let scaled = scale_subject(&setup, &s.model, &s.markers, &s.trial).unwrap();
    assert_eq!(scaled.ignored_bodies, ["patella_r", "patella_l", "femur_x"]);

    let text = std::fs::read_to_string(&s.setup.source).unwrap();
    for (from, to, what) in [
        (
            "<scaling_order> measurements manualScale",
            "<scaling_order> measurements byHand",
            "unknown step 'byHand'",
        ),
        (
            "<markers> V.Sacral Top.Head </markers>",
            "<markers> V.Sacral </markers>",
            "a marker pair of 1 names",
        ),
        (
            "<axes> X Y Z </axes>",
            "<axes> X W Z </axes>",
            "unknown axis 'W'",
        ),
        (
            "<mass>      72.60000000 </mass>",
            "<mass> heavy </mass>",
            "found 'heavy'",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let bad = text.replacen(from, to, 1);
        let e = parse_scale_setup(&bad, Path::new("bad_setup.xml"))
            .unwrap_err()
            .to_string();
        let line = bad[..bad.find(to).unwrap()].lines().count();
        assert!(
            e.contains("bad_setup.xml") && e.contains(&format!("line {line}")) && e.contains(what),
            "{e} (expected line {line})"
        );
    }
}
