//! Muscles: the Hill-type parameters genu uses and the geometry path's points (fixed,
//! conditional on a coordinate range, or moving with a coordinate).

use super::OsimError;
use super::fields::{Ctx, last_segment};
use super::frame::{FrameOffset, FrameResolver};
use super::function::Function;
use super::xml::Element;

/// A musculotendon unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    /// Muscle name (e.g. `vas_lat_r`).
    pub name: String,
    /// The OpenSim class (`Thelen2003Muscle`, `Millard2012EquilibriumMuscle`, …).
    pub kind: String,
    /// Maximum isometric force (N).
    pub max_isometric_force_n: f64,
    /// Optimal fibre length (m).
    pub optimal_fiber_length_m: f64,
    /// Tendon slack length (m).
    pub tendon_slack_length_m: f64,
    /// Pennation angle at optimal fibre length (rad).
    pub pennation_angle_at_optimal_rad: f64,
    /// Path points from origin to insertion, in file order.
    pub path: Vec<PathPoint>,
    /// Line of the muscle element.
    pub line: usize,
}

/// A point of a muscle's geometry path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPoint {
    /// Point name (e.g. `rect_fem_r-P3`).
    pub name: String,
    /// The frame the location is given in: a body, usually its own frame.
    pub frame: FrameOffset,
    /// Fixed, conditional or moving.
    pub kind: PathPointKind,
}

/// How a path point's location is defined.
#[derive(Debug, Clone, PartialEq)]
pub enum PathPointKind {
    /// `PathPoint`: a fixed location.
    Fixed {
        /// Location in the frame (m).
        location_m: [f64; 3],
    },
    /// `ConditionalPathPoint`: a fixed location, part of the path only while `coordinate` is
    /// within `range` (inclusive).
    Conditional {
        /// Location in the frame (m).
        location_m: [f64; 3],
        /// The coordinate's name.
        coordinate: String,
        /// `[min, max]` in the coordinate's unit (rad for angles).
        range: [f64; 2],
    },
    /// `MovingPathPoint`: each location component is a function of a coordinate.
    Moving {
        /// x, y, z: the coordinate's name and the location (m) as its function (boxed: the
        /// three functions are large next to the other variants).
        components: Box<[(String, Function); 3]>,
    },
}

impl PathPoint {
    /// The body the point moves with.
    pub fn body(&self) -> &str {
        &self.frame.body
    }

    /// Whether the point is part of the path for the coordinate values `q` (by name; `None`
    /// when a needed coordinate is missing). Only conditional points can be inactive.
    pub fn is_active(&self, q: &dyn Fn(&str) -> Option<f64>) -> Option<bool> {
        match &self.kind {
            PathPointKind::Conditional {
                coordinate, range, ..
            } => q(coordinate).map(|v| range[0] <= v && v <= range[1]),
            _ => Some(true),
        }
    }

    /// The location in the body frame (m) for the coordinate values `q` (`None` when a needed
    /// coordinate is missing).
    pub fn location_m(&self, q: &dyn Fn(&str) -> Option<f64>) -> Option<[f64; 3]> {
        let local = match &self.kind {
            PathPointKind::Fixed { location_m } | PathPointKind::Conditional { location_m, .. } => {
                *location_m
            }
            PathPointKind::Moving { components } => {
                let mut p = [0.0; 3];
                for (k, (coordinate, f)) in components.iter().enumerate() {
                    p[k] = f.value(q(coordinate)?);
                }
                p
            }
        };
        Some(if self.frame.is_body_frame() {
            local
        } else {
            self.frame.to_body_m(local)
        })
    }
}

impl Muscle {
    /// The names of the bodies its path points attach to, in path order, without repeats.
    pub fn bodies(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for p in &self.path {
            if !out.contains(&p.body()) {
                out.push(p.body());
            }
        }
        out
    }

    /// The active path for coordinate values `q`: (body, location in the body frame, m) of every
    /// point that is part of the path. `None` when a needed coordinate is missing.
    pub fn active_path(&self, q: &dyn Fn(&str) -> Option<f64>) -> Option<Vec<(&str, [f64; 3])>> {
        let mut out = Vec::with_capacity(self.path.len());
        for p in &self.path {
            if p.is_active(q)? {
                out.push((p.body(), p.location_m(q)?));
            }
        }
        Some(out)
    }
}

/// The muscle properties genu reads, in the order of `values` below (N, m, m, rad).
const PROPERTIES: [&str; 4] = [
    "max_isometric_force",
    "optimal_fiber_length",
    "tendon_slack_length",
    "pennation_angle_at_optimal",
];

fn point(
    ctx: Ctx<'_>,
    el: &Element,
    owner: &str,
    frames: &FrameResolver,
    coordinate_exists: &dyn Fn(&str) -> bool,
) -> Result<Option<PathPoint>, OsimError> {
    if !matches!(
        el.name.as_str(),
        "PathPoint" | "ConditionalPathPoint" | "MovingPathPoint"
    ) {
        return Ok(None); // other point types are skipped
    }
    let name = el.name_attr().to_string();
    let p_owner = format!("path point '{name}' of {owner}");
    let socket = ctx.required(el, "socket_parent_frame", &p_owner)?;
    let frame = frames
        .resolve(socket.trimmed(), &[])
        .map_err(|why| ctx.invalid(socket.line, format!("{p_owner}: {why}")))?;
    let coordinate = |tag: &str| -> Result<String, OsimError> {
        let c = ctx.required(el, tag, &p_owner)?;
        let cname = last_segment(c.trimmed()).to_string();
        if coordinate_exists(&cname) {
            Ok(cname)
        } else {
            Err(ctx.invalid(
                c.line,
                format!(
                    "{p_owner} refers to coordinate '{}', which no joint defines",
                    c.trimmed()
                ),
            ))
        }
    };
    let kind = match el.name.as_str() {
        "PathPoint" => PathPointKind::Fixed {
            location_m: ctx.fixed(ctx.required(el, "location", &p_owner)?, &p_owner)?,
        },
        "ConditionalPathPoint" => {
            let range_el = ctx.required(el, "range", &p_owner)?;
            let [lo, hi] = ctx.fixed(range_el, &p_owner)?;
            if lo > hi {
                return Err(ctx.invalid(range_el.line, format!("{p_owner}: range {lo} > {hi}")));
            }
            PathPointKind::Conditional {
                location_m: ctx.fixed(ctx.required(el, "location", &p_owner)?, &p_owner)?,
                coordinate: coordinate("socket_coordinate")?,
                range: [lo, hi],
            }
        }
        _ => {
            let component = |axis: &str| -> Result<(String, Function), OsimError> {
                let c = coordinate(&format!("socket_{axis}_coordinate"))?;
                let holder = ctx.required(el, &format!("{axis}_location"), &p_owner)?;
                let f = ctx.find_function(holder, &p_owner)?.ok_or_else(|| {
                    ctx.invalid(
                        holder.line,
                        format!("<{axis}_location> of {p_owner} has no function"),
                    )
                })?;
                Ok((c, f))
            };
            PathPointKind::Moving {
                components: Box::new([component("x")?, component("y")?, component("z")?]),
            }
        }
    };
    Ok(Some(PathPoint { name, frame, kind }))
}

/// Reads a muscle element. `defaults` is the model's `<defaults>` object of the same class, if
/// any: it supplies properties the muscle leaves out.
pub(crate) fn parse(
    ctx: Ctx<'_>,
    el: &Element,
    defaults: Option<&Element>,
    frames: &FrameResolver,
    coordinate_exists: &dyn Fn(&str) -> bool,
) -> Result<Muscle, OsimError> {
    let name = el.name_attr().to_string();
    let owner = format!("muscle '{name}'");
    let mut values = [0.0; 4];
    for (v, tag) in values.iter_mut().zip(PROPERTIES) {
        let source = el
            .child(tag)
            .or_else(|| defaults.and_then(|d| d.child(tag)))
            .ok_or_else(|| ctx.invalid(el.line, format!("{owner} has no <{tag}>")))?;
        *v = ctx.number(source, &owner)?;
        if *v < 0.0 {
            return Err(ctx.invalid(source.line, format!("<{tag}> of {owner} is negative: {v}")));
        }
    }
    let geometry = ctx.required(el, "GeometryPath", &owner)?;
    let mut path = Vec::new();
    if let Some(objects) = geometry
        .child("PathPointSet")
        .and_then(|s| s.child("objects"))
    {
        for p in &objects.children {
            if let Some(pp) = point(ctx, p, &owner, frames, coordinate_exists)? {
                path.push(pp);
            }
        }
    }
    if path.len() < 2 {
        return Err(ctx.invalid(
            geometry.line,
            format!(
                "{owner} has {} path point(s); a path needs at least 2",
                path.len()
            ),
        ));
    }
    Ok(Muscle {
        name,
        kind: el.name.clone(),
        max_isometric_force_n: values[0],
        optimal_fiber_length_m: values[1],
        tendon_slack_length_m: values[2],
        pennation_angle_at_optimal_rad: values[3],
        path,
        line: el.line,
    })
}
