//! Joints: the two frames they connect, their coordinates, and for a CustomJoint the six
//! transform axes that map coordinates to the child's motion.

use super::OsimError;
use super::fields::Ctx;
use super::frame::{FrameOffset, FrameResolver, LocalFrame};
use super::function::Function;
use super::xml::Element;

/// The OpenSim joint class.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JointKind {
    /// `CustomJoint`: motion given by a [`SpatialTransform`].
    Custom,
    /// `PinJoint`: one rotation about the frames' common z axis.
    Pin,
    /// `WeldJoint`: no motion.
    Weld,
    /// `SliderJoint`: one translation along x.
    Slider,
    /// `BallJoint`: three rotations.
    Ball,
    /// `FreeJoint`: three rotations, three translations.
    Free,
    /// `UniversalJoint`: two rotations.
    Universal,
    /// `GimbalJoint`: three rotations, x-y-z.
    Gimbal,
    /// `PlanarJoint`: rotation about z, translations along x and y.
    Planar,
    /// Any other joint class, by its tag.
    Other(String),
}

impl JointKind {
    fn from_tag(tag: &str) -> Self {
        match tag {
            "CustomJoint" => JointKind::Custom,
            "PinJoint" => JointKind::Pin,
            "WeldJoint" => JointKind::Weld,
            "SliderJoint" => JointKind::Slider,
            "BallJoint" => JointKind::Ball,
            "FreeJoint" => JointKind::Free,
            "UniversalJoint" => JointKind::Universal,
            "GimbalJoint" => JointKind::Gimbal,
            "PlanarJoint" => JointKind::Planar,
            other => JointKind::Other(other.to_string()),
        }
    }
}

/// Whether a coordinate is an angle or a length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionType {
    /// An angle: values and range in radians.
    Rotational,
    /// A length: values and range in metres.
    Translational,
    /// Not known from the joint type.
    Unknown,
}

/// A generalised coordinate of a joint. Values are in radians for [`MotionType::Rotational`]
/// and metres for [`MotionType::Translational`] (OpenSim 4 files store SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    /// Coordinate name (unique in the model, e.g. `knee_angle_r`).
    pub name: String,
    /// Default value (rad or m, see `motion`).
    pub default_value: f64,
    /// Allowed range `[min, max]` (rad or m); unbounded when the file gives none.
    pub range: [f64; 2],
    /// Whether OpenSim clamps the value to `range` (false when absent).
    pub clamped: bool,
    /// Whether the coordinate is locked at its value (false when absent).
    pub locked: bool,
    /// Angle or length, from the joint type or, for a CustomJoint, from the transform axes
    /// that use it: rotational when it drives a rotation, translational when only translations.
    pub motion: MotionType,
}

/// One of a CustomJoint's six transform axes: rotation or translation about/along `axis` by
/// `function(coordinate)`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformAxis {
    /// `rotation1` … `translation3`.
    pub name: String,
    /// The coordinate driving it (none for a constant axis).
    pub coordinate: Option<String>,
    /// Axis direction in the parent frame, as written (OpenSim normalises it).
    pub axis: [f64; 3],
    /// Angle (rad) or displacement (m) as a function of the coordinate.
    pub function: Function,
}

/// A CustomJoint's motion: `rotations` applied in order (each about its axis as rotated by the
/// previous ones, OpenSim's convention), then `translations` along their axes in the parent frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialTransform {
    /// `rotation1`, `rotation2`, `rotation3`.
    pub rotations: [TransformAxis; 3],
    /// `translation1`, `translation2`, `translation3`.
    pub translations: [TransformAxis; 3],
}

/// A joint between a parent and a child frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name (e.g. `knee_r`).
    pub name: String,
    /// The OpenSim joint class.
    pub kind: JointKind,
    /// The parent frame: body and offset.
    pub parent: FrameOffset,
    /// The child frame: body and offset.
    pub child: FrameOffset,
    /// The joint's coordinates in file order.
    pub coordinates: Vec<Coordinate>,
    /// The transform axes of a CustomJoint.
    pub spatial_transform: Option<SpatialTransform>,
    /// Line of the joint element.
    pub line: usize,
}

impl Joint {
    /// The coordinate called `name`, if this joint has it.
    pub fn coordinate(&self, name: &str) -> Option<&Coordinate> {
        self.coordinates.iter().find(|c| c.name == name)
    }
}

/// The six axis names and OpenSim's defaults for an axis the file leaves out.
const AXES: [(&str, [f64; 3]); 6] = [
    ("rotation1", [1.0, 0.0, 0.0]),
    ("rotation2", [0.0, 1.0, 0.0]),
    ("rotation3", [0.0, 0.0, 1.0]),
    ("translation1", [1.0, 0.0, 0.0]),
    ("translation2", [0.0, 1.0, 0.0]),
    ("translation3", [0.0, 0.0, 1.0]),
];

fn transform_axes(ctx: Ctx<'_>, st: &Element, owner: &str) -> Result<SpatialTransform, OsimError> {
    let mut axes = Vec::with_capacity(6);
    for (name, default_axis) in AXES {
        let Some(el) = st
            .children
            .iter()
            .find(|c| c.name == "TransformAxis" && c.name_attr() == name)
        else {
            axes.push(TransformAxis {
                name: name.to_string(),
                coordinate: None,
                axis: default_axis,
                function: Function::Constant { value: 0.0 },
            });
            continue;
        };
        let axis_owner = format!("{name} of {owner}");
        let coords: Vec<String> = el
            .child("coordinates")
            .map(|c| c.trimmed().split_whitespace().map(String::from).collect())
            .unwrap_or_default();
        if coords.len() > 1 {
            return Err(ctx.invalid(
                el.line,
                format!(
                    "{axis_owner} depends on {} coordinates; genu reads one",
                    coords.len()
                ),
            ));
        }
        let axis = ctx.fixed_or(el, "axis", &axis_owner, default_axis)?;
        let function = match ctx.find_function(el, &axis_owner)? {
            Some(f) => f,
            None if coords.is_empty() => Function::Constant { value: 0.0 },
            None => {
                return Err(ctx.invalid(
                    el.line,
                    format!(
                        "{axis_owner} names coordinate '{}' but has no function",
                        coords[0]
                    ),
                ));
            }
        };
        axes.push(TransformAxis {
            name: name.to_string(),
            coordinate: coords.into_iter().next(),
            axis,
            function,
        });
    }
    let mut it = axes.into_iter();
    let mut next = || {
        it.next()
            .ok_or_else(|| ctx.invalid(st.line, format!("{owner}: missing transform axis")))
    };
    Ok(SpatialTransform {
        rotations: [next()?, next()?, next()?],
        translations: [next()?, next()?, next()?],
    })
}

/// The motion type of `coordinate` (index `i` in the joint) from the joint kind and axes.
fn motion_type(
    kind: &JointKind,
    st: Option<&SpatialTransform>,
    name: &str,
    i: usize,
) -> MotionType {
    match kind {
        JointKind::Custom => {
            let Some(st) = st else {
                return MotionType::Unknown;
            };
            let uses = |axes: &[TransformAxis; 3]| {
                axes.iter().any(|a| {
                    a.coordinate.as_deref() == Some(name)
                        && !matches!(a.function, Function::Constant { .. })
                })
            };
            // Driving a rotation makes the value an angle, even when translations follow it
            // too (gait2392's knee_angle_r moves the tibia along splines of the angle).
            match (uses(&st.rotations), uses(&st.translations)) {
                (true, _) => MotionType::Rotational,
                (false, true) => MotionType::Translational,
                (false, false) => MotionType::Unknown,
            }
        }
        JointKind::Pin | JointKind::Ball | JointKind::Universal | JointKind::Gimbal => {
            MotionType::Rotational
        }
        JointKind::Slider => MotionType::Translational,
        JointKind::Free => {
            if i < 3 {
                MotionType::Rotational
            } else {
                MotionType::Translational
            }
        }
        JointKind::Planar => {
            if i == 0 {
                MotionType::Rotational
            } else {
                MotionType::Translational
            }
        }
        JointKind::Weld | JointKind::Other(_) => MotionType::Unknown,
    }
}

pub(crate) fn parse(
    ctx: Ctx<'_>,
    el: &Element,
    frames: &mut FrameResolver,
) -> Result<Joint, OsimError> {
    let name = el.name_attr().to_string();
    let kind = JointKind::from_tag(&el.name);
    let owner = format!("joint '{name}'");

    let mut local = Vec::new();
    if let Some(list) = el.child("frames") {
        for f in list
            .children
            .iter()
            .filter(|c| c.name == "PhysicalOffsetFrame")
        {
            let frame_owner = format!("frame '{}' of {owner}", f.name_attr());
            local.push(LocalFrame {
                name: f.name_attr().to_string(),
                parent: ctx
                    .required(f, "socket_parent", &frame_owner)?
                    .trimmed()
                    .to_string(),
                translation_m: ctx.fixed_or(f, "translation", &frame_owner, [0.0; 3])?,
                orientation_xyz_rad: ctx.fixed_or(f, "orientation", &frame_owner, [0.0; 3])?,
            });
        }
    }
    let side = |socket: &str| -> Result<FrameOffset, OsimError> {
        let s = ctx.required(el, socket, &owner)?;
        frames
            .resolve(s.trimmed(), &local)
            .map_err(|why| ctx.invalid(s.line, format!("<{socket}> of {owner}: {why}")))
    };
    let parent = side("socket_parent_frame")?;
    let child = side("socket_child_frame")?;
    for f in &local {
        if let Ok(resolved) = frames.resolve(&f.name, &local) {
            frames.add_joint_frame(&name, &f.name, resolved);
        }
    }

    let spatial_transform = match (&kind, el.child("SpatialTransform")) {
        (JointKind::Custom, Some(st)) => Some(transform_axes(ctx, st, &owner)?),
        (JointKind::Custom, None) => {
            return Err(ctx.invalid(
                el.line,
                format!("{owner} is a CustomJoint without <SpatialTransform>"),
            ));
        }
        _ => None,
    };

    let mut coordinates = Vec::new();
    if let Some(list) = el.child("coordinates") {
        for (i, c) in list
            .children
            .iter()
            .filter(|c| c.name == "Coordinate")
            .enumerate()
        {
            let cname = c.name_attr().to_string();
            let c_owner = format!("coordinate '{cname}' of {owner}");
            let default_value = match c.child("default_value") {
                Some(v) => ctx.number(v, &c_owner)?,
                None => 0.0,
            };
            let range = match c.child("range") {
                Some(r) => {
                    let [lo, hi] = ctx.fixed(r, &c_owner)?;
                    if lo > hi {
                        return Err(ctx.invalid(r.line, format!("{c_owner}: range {lo} > {hi}")));
                    }
                    [lo, hi]
                }
                None => [f64::NEG_INFINITY, f64::INFINITY],
            };
            coordinates.push(Coordinate {
                motion: motion_type(&kind, spatial_transform.as_ref(), &cname, i),
                name: cname,
                default_value,
                range,
                clamped: ctx.bool_or(c, "clamped", &c_owner, false)?,
                locked: ctx.bool_or(c, "locked", &c_owner, false)?,
            });
        }
    }
    if let Some(st) = &spatial_transform {
        for a in st.rotations.iter().chain(&st.translations) {
            if let Some(cn) = &a.coordinate
                && !coordinates.iter().any(|c| &c.name == cn)
            {
                return Err(ctx.invalid(
                    el.line,
                    format!(
                        "{} of {owner} uses coordinate '{cn}', which the joint does not define",
                        a.name
                    ),
                ));
            }
        }
    }
    Ok(Joint {
        name,
        kind,
        parent,
        child,
        coordinates,
        spatial_transform,
        line: el.line,
    })
}
