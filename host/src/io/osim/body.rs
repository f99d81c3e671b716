//! Bodies: mass properties and the offset frames fixed to them (e.g. DM's implant frames).

use super::OsimError;
use super::fields::Ctx;
use super::xml::Element;

/// A rigid body of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Body name (e.g. `femur_r`).
    pub name: String,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in the body frame (m).
    pub mass_center_m: [f64; 3],
    /// Inertia about the centre of mass, in the body frame, as OpenSim orders it:
    /// `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` (kg·m²).
    pub inertia_kg_m2: [f64; 6],
    /// Offset frames declared inside the body (`<components>`), relative to the body frame.
    pub frames: Vec<BodyFrame>,
    /// Line of the `<Body>` element.
    pub line: usize,
}

/// A `PhysicalOffsetFrame` fixed to a body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyFrame {
    /// Frame name (e.g. `femur_implant`).
    pub name: String,
    /// Origin in the body frame (m).
    pub translation_m: [f64; 3],
    /// Body-fixed x-y-z angles relative to the body (rad).
    pub orientation_xyz_rad: [f64; 3],
}

impl Body {
    /// The frame called `name`, if the body declares one.
    pub fn frame(&self, name: &str) -> Option<&BodyFrame> {
        self.frames.iter().find(|f| f.name == name)
    }
}

pub(crate) fn parse(ctx: Ctx<'_>, el: &Element) -> Result<Body, OsimError> {
    let name = el.name_attr().to_string();
    let owner = format!("body '{name}'");
    let mass_kg = ctx.number_of(el, "mass", &owner)?;
    if mass_kg < 0.0 {
        return Err(ctx.invalid(el.line, format!("{owner} has negative mass {mass_kg} kg")));
    }
    let mass_center_m = ctx.fixed(ctx.required(el, "mass_center", &owner)?, &owner)?;
    let inertia_kg_m2 = ctx.fixed(ctx.required(el, "inertia", &owner)?, &owner)?;
    let mut frames = Vec::new();
    if let Some(components) = el.child("components") {
        for f in components
            .children
            .iter()
            .filter(|c| c.name == "PhysicalOffsetFrame")
        {
            let frame_owner = format!("frame '{}' of {owner}", f.name_attr());
            let parent = f.child("socket_parent").map_or("..", |p| p.trimmed());
            let own = (
                ctx.fixed_or(f, "translation", &frame_owner, [0.0; 3])?,
                ctx.fixed_or(f, "orientation", &frame_owner, [0.0; 3])?,
            );
            let on_body = parent == ".." || parent == format!("/bodyset/{name}");
            if !on_body {
                return Err(ctx.invalid(
                    f.line,
                    format!("{frame_owner}: socket_parent '{parent}' is not the body itself"),
                ));
            }
            frames.push(BodyFrame {
                name: f.name_attr().to_string(),
                translation_m: own.0,
                orientation_xyz_rad: own.1,
            });
        }
    }
    Ok(Body {
        name,
        mass_kg,
        mass_center_m,
        inertia_kg_m2,
        frames,
        line: el.line,
    })
}
