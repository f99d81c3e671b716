// Exact float comparisons check that values come through parsing unchanged; literals are
// the files' own values (some happen to be close to π fractions).
#![allow(clippy::float_cmp, clippy::approx_constant)]
//! Model reader tests: the three real models (skipped without the data) and small synthetic
//! documents for the cases those files do not contain.

use super::*;
use crate::data_or_skip;

const GAIT2392: &str = "gait2392/gait2392_thelen2003muscle.osim";
const LENHART: &str = "lenhart2015/visualize_kinematics.osim";
const DM: &str = "gc6-dm/DM.osim";

/// Sum of the `<mass>` values inside `<BodySet>`, by plain text search: an oracle independent of
/// the XML tree.
fn masses_by_text(text: &str) -> f64 {
    let start = text.find("<BodySet").unwrap();
    let end = text.find("</BodySet>").unwrap();
    text[start..end]
        .split("<mass>")
        .skip(1)
        .map(|s| {
            s[..s.find("</mass>").unwrap()]
                .trim()
                .parse::<f64>()
                .unwrap()
        })
        .sum()
}

fn right_leg_body(b: &str) -> bool {
    [
        "femur_r",
        "tibia_r",
        "patella_r",
        "talus_r",
        "calcn_r",
        "toes_r",
    ]
    .contains(&b)
}

#[test]
fn gait2392_muscles() {
    let path = data_or_skip!(GAIT2392);
    let model = read(&path).unwrap();
    assert_eq!(model.name, "3DGaitModel2392");
    assert_eq!(model.document_version, 40000);
    assert_eq!(model.muscles.len(), 92);
    assert!(model.muscles.iter().all(|m| m.kind == "Thelen2003Muscle"));
    // 46 names end in _r: 43 leg muscles plus the right erector spinae and obliques, which join
    // the pelvis to the torso and touch no leg body.
    let right: Vec<&Muscle> = model
        .muscles
        .iter()
        .filter(|m| m.name.ends_with("_r"))
        .collect();
    assert_eq!(right.len(), 46);
    let leg: Vec<&&Muscle> = right
        .iter()
        .filter(|m| m.bodies().iter().any(|b| right_leg_body(b)))
        .collect();
    assert_eq!(leg.len(), 43);
    let trunk: Vec<&str> = right
        .iter()
        .filter(|m| !m.bodies().iter().any(|b| right_leg_body(b)))
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(trunk, ["ercspn_r", "intobl_r", "extobl_r"]);
    for name in ["vas_lat_r", "rect_fem_r", "bifemlh_r", "med_gas_r"] {
        let m = model.muscle(name).unwrap();
        assert!(m.path.len() >= 2, "{name}: {} points", m.path.len());
        assert!(m.max_isometric_force_n > 100.0 && m.optimal_fiber_length_m > 0.01);
    }
    // Values as written in the file for rect_fem_r.
    let rf = model.muscle("rect_fem_r").unwrap();
    assert_eq!(rf.max_isometric_force_n, 1169.0);
    assert_eq!(rf.optimal_fiber_length_m, 0.114);
    assert_eq!(rf.tendon_slack_length_m, 0.31);
    assert_eq!(rf.pennation_angle_at_optimal_rad, 0.08726646);
    assert_eq!(rf.bodies(), ["pelvis", "femur_r", "tibia_r"]);
    let points: usize = model.muscles.iter().map(|m| m.path.len()).sum();
    assert_eq!(points, 288 + 26 + 8); // PathPoint + ConditionalPathPoint + MovingPathPoint tags

    let e = model.muscle("xyz").unwrap_err().to_string();
    assert!(
        e.starts_with("unknown muscle 'xyz' in ") && e.ends_with("gait2392_thelen2003muscle.osim"),
        "{e}"
    );
}

#[test]
fn gait2392_bodies_and_joints() {
    let path = data_or_skip!(GAIT2392);
    let text = std::fs::read_to_string(&path).unwrap();
    let model = parse_str(&text, &path).unwrap();
    assert_eq!(model.bodies.len(), 12);
    let total = model.total_mass_kg();
    eprintln!("gait2392 total body mass {total} kg");
    assert!((total - masses_by_text(&text)).abs() < 1e-12);
    assert!((74.0..77.0).contains(&total), "{total}");
    let pelvis = model.body("pelvis").unwrap();
    assert_eq!(pelvis.mass_kg, 11.777);
    assert_eq!(pelvis.mass_center_m, [-0.0707, 0.0, 0.0]);
    assert_eq!(
        pelvis.inertia_kg_m2,
        [0.1028, 0.0871, 0.0579, 0.0, 0.0, 0.0]
    );
    assert_eq!(model.gravity_m_s2, [0.0, -9.80665, 0.0]);

    assert_eq!(model.joints.len(), 12);
    assert!(model.joints.iter().all(|j| j.kind == JointKind::Custom));
    let dofs: usize = model.joints.iter().map(|j| j.coordinates.len()).sum();
    assert_eq!(dofs, 23); // "3D, 23 DOF gait model"
    let knee = model.joint("knee_r").unwrap();
    assert_eq!(knee.parent, FrameOffset::body_frame("femur_r"));
    assert_eq!(knee.child, FrameOffset::body_frame("tibia_r"));
    let (j, q) = model.coordinate("knee_angle_r").unwrap();
    assert_eq!(j.name, "knee_r");
    assert_eq!(q.range, [-2.0943951, 0.17453293]);
    assert_eq!(q.motion, MotionType::Rotational);
    assert!(!q.clamped && !q.locked);
    let st = knee.spatial_transform.as_ref().unwrap();
    assert_eq!(st.rotations[0].axis, [0.0, 0.0, 1.0]);
    assert_eq!(st.rotations[0].coordinate.as_deref(), Some("knee_angle_r"));
    assert_eq!(
        st.rotations[0].function,
        Function::Linear {
            slope: 1.0,
            intercept: 0.0
        }
    );
    assert_eq!(st.rotations[1].function, Function::Constant { value: 0.0 });
    // translation2: tibia y of the knee, a SimmSpline of the angle; knots are reproduced.
    let ty = &st.translations[1];
    assert_eq!(ty.coordinate.as_deref(), Some("knee_angle_r"));
    let Function::Spline(s) = &ty.function else {
        panic!("{:?}", ty.function)
    };
    assert_eq!(s.kind(), SplineKind::Simm);
    assert_eq!(s.knots_x().len(), 7);
    assert!((ty.function.value(-0.523599) - -0.399).abs() < 1e-15);
    assert!((ty.function.value(0.0) - -0.3958).abs() < 2e-4); // between knots, near full extension
    // The ankle sits 0.43 m below the knee in the tibia.
    let ankle = model.joint("ankle_r").unwrap();
    assert_eq!(ankle.parent.body, "tibia_r");
    assert_eq!(ankle.parent.translation_m, [0.0, -0.43, 0.0]);
    assert_eq!(
        model.coordinate("pelvis_tx").unwrap().1.motion,
        MotionType::Translational
    );
    assert_eq!(model.joint("ground_pelvis").unwrap().parent.body, "ground");
}

#[test]
fn gait2392_quadriceps_move_with_the_knee_angle() {
    let path = data_or_skip!(GAIT2392);
    let model = read(&path).unwrap();
    for name in ["rect_fem_r", "vas_med_r", "vas_int_r", "vas_lat_r"] {
        let m = model.muscle(name).unwrap();
        let moving: Vec<&PathPoint> = m
            .path
            .iter()
            .filter(|p| matches!(p.kind, PathPointKind::Moving { .. }))
            .collect();
        assert_eq!(moving.len(), 1, "{name}");
        let PathPointKind::Moving { components } = &moving[0].kind else {
            unreachable!()
        };
        assert!(
            components.iter().all(|(c, _)| c == "knee_angle_r"),
            "{name}"
        );
        assert_eq!(moving[0].body(), "tibia_r");
    }
    // rect_fem_r-P3 at the knots knee_angle_r = 0 and −1.0472 (file values).
    let p3 = &model.muscle("rect_fem_r").unwrap().path[2];
    assert_eq!(p3.name, "rect_fem_r-P3");
    let at = |q: f64| {
        p3.location_m(&|c: &str| (c == "knee_angle_r").then_some(q))
            .unwrap()
    };
    let p = at(0.0);
    assert!((p[0] - 0.0617576).abs() < 1e-15 && (p[1] - 0.020984).abs() < 1e-15);
    assert!((p[2] - 0.0014).abs() < 1e-15);
    let p = at(-1.0472);
    assert!((p[0] - 0.0365695).abs() < 1e-15 && (p[1] - 0.0249184).abs() < 1e-15);
    // A missing coordinate value is reported, not guessed.
    assert_eq!(p3.location_m(&|_| None), None);
}

#[test]
fn gait2392_conditional_points_are_in_radians() {
    let path = data_or_skip!(GAIT2392);
    let model = read(&path).unwrap();
    let rf = model.muscle("rect_fem_r").unwrap();
    let p2 = &rf.path[1];
    let PathPointKind::Conditional {
        location_m,
        coordinate,
        range,
    } = &p2.kind
    else {
        panic!("{:?}", p2.kind)
    };
    assert_eq!(coordinate, "knee_angle_r");
    // −150° … −83.65°: radians as written, not degrees.
    assert_eq!(*range, [-2.61799, -1.45997]);
    assert_eq!(*location_m, [0.0334, -0.403, 0.0019]);
    let q = |v: f64| move |c: &str| (c == "knee_angle_r").then_some(v);
    assert_eq!(p2.is_active(&q(-(100f64).to_radians())), Some(true));
    assert_eq!(p2.is_active(&q(-(30f64).to_radians())), Some(false));
    assert_eq!(rf.active_path(&q(-(30f64).to_radians())).unwrap().len(), 2);
    assert_eq!(rf.active_path(&q(-(100f64).to_radians())).unwrap().len(), 3);
    // Every conditional range lies within ±π and overlaps its coordinate's range.
    let mut n = 0;
    for m in &model.muscles {
        for p in &m.path {
            if let PathPointKind::Conditional {
                coordinate, range, ..
            } = &p.kind
            {
                n += 1;
                assert!(
                    range[0] >= -std::f64::consts::PI && range[1] <= std::f64::consts::PI,
                    "{}",
                    p.name
                );
                let (_, c) = model.coordinate(coordinate).unwrap();
                assert!(
                    range[0] <= c.range[1] && c.range[0] <= range[1],
                    "{}",
                    p.name
                );
            }
        }
    }
    assert_eq!(n, 26);
}

#[test]
fn lenhart_and_dm_models_read() {
    let lenhart = data_or_skip!(LENHART);
    let m = read(&lenhart).unwrap();
    let names: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["femur_distal_r", "tibia_proximal_r"]);
    assert!(
        m.muscles.is_empty(),
        "ligaments and contact forces are not muscles"
    );
    let knee = m.joint("knee_r").unwrap();
    assert_eq!(knee.parent.body, "femur_distal_r");
    assert_eq!(knee.child.body, "tibia_proximal_r");
    let st = knee.spatial_transform.as_ref().unwrap();
    let driven: Vec<(&str, [f64; 3])> = st
        .rotations
        .iter()
        .map(|a| (a.coordinate.as_deref().unwrap(), a.axis))
        .collect();
    assert_eq!(
        driven,
        [
            ("knee_flex_r", [0.0, 0.0, 1.0]),
            ("knee_add_r", [1.0, 0.0, 0.0]),
            ("knee_rot_r", [0.0, 1.0, 0.0])
        ]
    );
    for t in ["knee_tx_r", "knee_ty_r", "knee_tz_r"] {
        assert_eq!(m.coordinate(t).unwrap().1.motion, MotionType::Translational);
    }

    let dm = data_or_skip!(DM);
    let text = std::fs::read_to_string(&dm).unwrap();
    let m = parse_str(&text, &dm).unwrap();
    assert_eq!(m.muscles.len(), 44);
    assert!(
        m.muscles
            .iter()
            .all(|x| x.kind == "Millard2012EquilibriumMuscle")
    );
    assert_eq!(m.joints.len(), 23);
    let total = m.total_mass_kg();
    eprintln!("DM total body mass {total} kg, {} bodies", m.bodies.len());
    assert!((total - masses_by_text(&text)).abs() < 1e-12);
    assert!((65.0..75.0).contains(&total), "{total}"); // README: about 70 kg
    let implant = m.body("femur_r").unwrap().frame("femur_implant").unwrap();
    assert_eq!(implant.translation_m, [0.00800132, -0.418005, -0.0039984]);
    assert_eq!(implant.orientation_xyz_rad[0], -3.12413977);
    let knee = m.joint("knee_r").unwrap();
    assert_eq!(knee.parent.body, "femur_r");
    assert_eq!(knee.parent.translation_m, [-0.00633, -0.426668, -0.001335]);
    let flex = &knee.spatial_transform.as_ref().unwrap().rotations[0];
    assert_eq!(
        flex.function,
        Function::Linear {
            slope: -1.0,
            intercept: 0.0
        }
    );
    let (_, q) = m.coordinate("knee_flex_r").unwrap();
    assert!(q.clamped);
}

#[test]
fn damaged_copies_give_errors_with_file_and_line() {
    let path = data_or_skip!(GAIT2392);
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();

    // Truncated in the middle of the ForceSet.
    let cut = text.find("<Thelen2003Muscle name=\"vas_med_r\"").unwrap() + 200;
    let truncated = dir.path().join("truncated.osim");
    std::fs::write(&truncated, &text[..cut]).unwrap();
    let e = read(&truncated).unwrap_err();
    let last_line = text[..cut].lines().count();
    let OsimError::Xml { line, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(*line, last_line);
    let m = e.to_string();
    assert!(
        m.contains("truncated.osim") && m.contains(&format!("line {last_line}")),
        "{m}"
    );
    assert!(m.contains("truncated"), "{m}");

    // Cut inside a tag.
    let cut = text.find("<max_isometric_force>1169").unwrap() + 5;
    let p = dir.path().join("in_tag.osim");
    std::fs::write(&p, &text[..cut]).unwrap();
    let m = read(&p).unwrap_err().to_string();
    assert!(
        m.contains("in_tag.osim: line ") && m.contains("bad XML"),
        "{m}"
    );

    // A garbled number: the error points at its line.
    let at = text
        .find("<max_isometric_force>1169</max_isometric_force>")
        .unwrap();
    let line = text[..at].lines().count();
    let garbled = text.replacen(
        "<max_isometric_force>1169<",
        "<max_isometric_force>11x69<",
        1,
    );
    let p = dir.path().join("garbled.osim");
    std::fs::write(&p, garbled).unwrap();
    let m = read(&p).unwrap_err().to_string();
    assert!(m.contains(&format!("garbled.osim: line {line}: ")), "{m}");
    assert!(
        m.contains("muscle 'rect_fem_r'") && m.contains("'11x69'"),
        "{m}"
    );

    // A mismatched end tag.
    let p = dir.path().join("mismatch.osim");
    std::fs::write(&p, text.replacen("</mass>", "</masss>", 1)).unwrap();
    let m = read(&p).unwrap_err().to_string();
    assert!(
        m.contains("mismatch.osim: line ") && m.contains("masss"),
        "{m}"
    );

    // Not a file at all.
    let m = read(dir.path().join("absent.osim"))
        .unwrap_err()
        .to_string();
    assert!(m.contains("absent.osim: cannot read"), "{m}");
}

/// A small OpenSim 4 document with what the real files lack: other joint types, a
/// MultiplierFunction and a NaturalCubicSpline, frames on bodies and joints, defaults.
fn synthetic(muscle_extra: &str, point_extra: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40600">
  <Model name="tiny">
    <defaults>
      <Thelen2003Muscle name="default"><tendon_slack_length>0.25</tendon_slack_length></Thelen2003Muscle>
    </defaults>
    <Ground name="ground"/>
    <length_units>meters</length_units>
    <BodySet name="bodyset"><objects>
      <Body name="thigh">
        <components>
          <PhysicalOffsetFrame name="pad">
            <socket_parent>..</socket_parent>
            <translation>0 -0.4 0</translation>
            <orientation>0 0 1.5707963267948966</orientation>
          </PhysicalOffsetFrame>
        </components>
        <mass>8</mass><mass_center>0 -0.2 0</mass_center><inertia>0.1 0.02 0.1 0 0 0</inertia>
      </Body>
      <Body name="shank"><mass>3.5</mass><mass_center>0 -0.2 0</mass_center><inertia>0.04 0.004 0.04 0 0 0</inertia></Body>
      <Body name="foot"><mass>1</mass><mass_center>0.1 0 0</mass_center><inertia>0.001 0.004 0.004 0 0 0</inertia></Body>
    </objects></BodySet>
    <JointSet name="jointset"><objects>
      <WeldJoint name="hip"><socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/bodyset/thigh</socket_child_frame></WeldJoint>
      <PinJoint name="knee">
        <socket_parent_frame>thigh_knee</socket_parent_frame>
        <socket_child_frame>/bodyset/shank</socket_child_frame>
        <coordinates><Coordinate name="flex"><default_value>-0.1</default_value><range>-2 0.2</range><clamped>true</clamped></Coordinate></coordinates>
        <frames>
          <PhysicalOffsetFrame name="thigh_knee"><socket_parent>/bodyset/thigh</socket_parent><translation>0 -0.42 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
        </frames>
      </PinJoint>
      <CustomJoint name="ankle">
        <socket_parent_frame>/bodyset/shank</socket_parent_frame>
        <socket_child_frame>/bodyset/foot</socket_child_frame>
        <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
        <SpatialTransform>
          <TransformAxis name="rotation1"><coordinates>ankle_angle</coordinates><axis>0 0 1</axis>
            <MultiplierFunction name="function"><function><LinearFunction><coefficients>1 0</coefficients></LinearFunction></function><scale>0.5</scale></MultiplierFunction>
          </TransformAxis>
          <TransformAxis name="translation2"><coordinates>ankle_angle</coordinates><axis>0 1 0</axis>
            <NaturalCubicSpline name="function"><x>-1 0 1</x><y>0 1 0</y></NaturalCubicSpline>
          </TransformAxis>
        </SpatialTransform>
      </CustomJoint>
      <MysteryJoint name="odd"><socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/ground</socket_child_frame></MysteryJoint>
    </objects></JointSet>
    <ForceSet name="forceset"><objects>
      <Blankevoort1991Ligament name="lig"><GeometryPath/></Blankevoort1991Ligament>
      <Thelen2003Muscle name="quad">
        <GeometryPath name="path"><PathPointSet><objects>
          <PathPoint name="o"><socket_parent_frame>/bodyset/thigh/pad</socket_parent_frame><location>0.01 0 0</location></PathPoint>
          <PathPoint name="via"><socket_parent_frame>/jointset/knee/thigh_knee</socket_parent_frame><location>0 0 0</location></PathPoint>
          <SomeFuturePoint name="skipped"/>
          <MovingPathPoint name="i">
            <socket_parent_frame>/bodyset/shank</socket_parent_frame>
            <socket_x_coordinate>/jointset/knee/flex</socket_x_coordinate>
            <socket_y_coordinate>/jointset/knee/flex</socket_y_coordinate>
            <socket_z_coordinate>/jointset/knee/flex</socket_z_coordinate>
            <x_location><MultiplierFunction><SimmSpline><x>-2 0</x><y>0 0.04</y></SimmSpline><scale>-1</scale></MultiplierFunction></x_location>
            <y_location><Constant><value>-0.05</value></Constant></y_location>
            <z_location><LinearFunction><coefficients>0 0.002</coefficients></LinearFunction></z_location>
          </MovingPathPoint>
          {point_extra}
        </objects></PathPointSet></GeometryPath>
        <max_isometric_force>1000</max_isometric_force>
        <optimal_fiber_length>0.1</optimal_fiber_length>
        <pennation_angle_at_optimal>0.05</pennation_angle_at_optimal>
        {muscle_extra}
      </Thelen2003Muscle>
    </objects></ForceSet>
  </Model>
</OpenSimDocument>
"#
    )
}

#[test]
fn synthetic_model_covers_joint_types_functions_frames_and_defaults() {
    let m = parse_str(&synthetic("", ""), Path::new("tiny.osim")).unwrap();
    assert_eq!(m.total_mass_kg(), 12.5);
    let kinds: Vec<&JointKind> = m.joints.iter().map(|j| &j.kind).collect();
    assert_eq!(
        kinds,
        [
            &JointKind::Weld,
            &JointKind::Pin,
            &JointKind::Custom,
            &JointKind::Other("MysteryJoint".into())
        ]
    );
    let knee = m.joint("knee").unwrap();
    assert_eq!(knee.parent.body, "thigh");
    assert_eq!(knee.parent.translation_m, [0.0, -0.42, 0.0]);
    let flex = knee.coordinate("flex").unwrap();
    assert_eq!(
        (flex.default_value, flex.range, flex.clamped),
        (-0.1, [-2.0, 0.2], true)
    );
    assert_eq!(flex.motion, MotionType::Rotational);

    let st = m.joint("ankle").unwrap().spatial_transform.clone().unwrap();
    assert!((st.rotations[0].function.value(0.8) - 0.4).abs() < 1e-15);
    // Missing axes get OpenSim's defaults and a zero constant.
    assert_eq!(st.rotations[1].axis, [0.0, 1.0, 0.0]);
    assert_eq!(
        st.translations[2].function,
        Function::Constant { value: 0.0 }
    );
    let Function::Spline(s) = &st.translations[1].function else {
        panic!()
    };
    assert_eq!(s.kind(), SplineKind::Natural);
    assert!((s.value(0.5) - 0.6875).abs() < 1e-15);

    let quad = m.muscle("quad").unwrap();
    assert_eq!(quad.tendon_slack_length_m, 0.25, "from <defaults>");
    assert_eq!(quad.path.len(), 3, "the unknown point type is skipped");
    // Origin on the thigh's pad frame: 0.01 m along the pad's x, which is the thigh's y.
    let q = |c: &str| (c == "flex").then_some(-1.0);
    let o = quad.path[0].location_m(&q).unwrap();
    assert!(
        (o[0]).abs() < 1e-15 && (o[1] - (-0.4 + 0.01)).abs() < 1e-15,
        "{o:?}"
    );
    let via = quad.path[1].location_m(&q).unwrap();
    assert_eq!((quad.path[1].body(), via), ("thigh", [0.0, -0.42, 0.0]));
    let ins = quad.path[2].location_m(&q).unwrap();
    assert!(
        (ins[0] - -0.02).abs() < 1e-15 && ins[1] == -0.05 && ins[2] == 0.002,
        "{ins:?}"
    );
    assert_eq!(quad.bodies(), ["thigh", "shank"]);
}

#[test]
fn synthetic_model_errors_name_the_problem() {
    let p = Path::new("tiny.osim");
    let err = |doc: String| parse_str(&doc, p).unwrap_err().to_string();
    let m = err(synthetic("", "").replace("<optimal_fiber_length>0.1</optimal_fiber_length>", ""));
    assert!(
        m.contains("muscle 'quad' has no <optimal_fiber_length>"),
        "{m}"
    );
    let m = err(synthetic("", "").replace(
        "/jointset/knee/flex</socket_x",
        "/jointset/knee/nope</socket_x",
    ));
    assert!(
        m.contains("refers to coordinate '/jointset/knee/nope', which no joint defines"),
        "{m}"
    );
    let m = err(synthetic("", "").replace("/bodyset/thigh/pad", "/bodyset/thigh/nopad"));
    assert!(m.contains("no body or frame '/bodyset/thigh/nopad'"), "{m}");
    let m = err(synthetic("", "").replace("<mass>8</mass>", "<mass>-8</mass>"));
    assert!(m.contains("body 'thigh' has negative mass"), "{m}");
    let m = err(synthetic("", "").replace("<range>-2 0.2</range>", "<range>-2</range>"));
    assert!(m.contains("expected 2 numbers, found 1"), "{m}");
    let m = err(synthetic("", "")
        .replace(
            "<NaturalCubicSpline name=\"function\"><x>-1 0 1</x>",
            "<GCVSpline name=\"function\"><x>-1 0 1</x>",
        )
        .replace("</NaturalCubicSpline>", "</GCVSpline>"));
    assert!(m.contains("unsupported function type <GCVSpline>"), "{m}");
    let m = err(synthetic("", "").replace("Version=\"40600\"", "Version=\"30000\""));
    assert!(m.contains("version 30000 is older than 4.0"), "{m}");
    let m = err(synthetic("", "").replace("<length_units>meters", "<length_units>mm"));
    assert!(m.contains("genu reads models in metres"), "{m}");
    let m = err(synthetic("", "").replace("<Body name=\"foot\">", "<Body name=\"shank\">"));
    assert!(m.contains("a second body named 'shank'"), "{m}");
    let m = err(synthetic("", "").replace("<range>-1 1</range>", "<range>1 -1</range>"));
    assert!(m.contains("range 1 > -1"), "{m}");
    // Line numbers point at the element: the <mass> of thigh is on line 18 of the document.
    let doc = synthetic("", "").replace("<mass>8</mass>", "<mass>eight</mass>");
    let line = doc.lines().position(|l| l.contains("<mass>eight")).unwrap() + 1;
    assert!(err(doc).starts_with(&format!("tiny.osim: line {line}: <mass> of body 'thigh'")));
}
