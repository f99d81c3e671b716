//! OpenSim `.osim` models (OpenSim 4 format): bodies, joints and muscles with their paths.
//!
//! # Tour
//! - [`read`] / [`parse_str`]: a model file into a [`Model`].
//! - [`Body`] (mass, centre of mass, inertia, frames fixed to it), [`Joint`] (kind, parent and
//!   child [`FrameOffset`], [`Coordinate`]s, a CustomJoint's [`SpatialTransform`]), [`Muscle`]
//!   (max isometric force, optimal fibre length, tendon slack length, pennation, [`PathPoint`]s).
//! - [`Function`] and [`Spline`]: the functions of coordinates that transform axes and moving
//!   path points use, with OpenSim's spline evaluation.
//! - [`external_loads`]: ExternalLoads documents (which body a force-plate column set acts on)
//!   and their rows as wrenches; [`generalised_forces`]: a joint load as OpenSim's generalised
//!   forces of the joint's coordinates.
//! - [`markers`]: marker sets (model markers in body frames); [`kinematics`]: body frames in
//!   the ground at given (or default) coordinate values; [`scale`]: ScaleTool-style scaling to a
//!   subject; [`trial`]: an OpenSim-format trial (`.trc`, ground-reaction `.sto`/`.mot`,
//!   ExternalLoads) as genu's `Trial`, in its Z-up lab.
//! - [`OsimError`]: every failure names the file, and the line where there is one.
//!
//! # What is read
//! `<Model>` → `<BodySet>`, `<JointSet>`, `<ForceSet>` (the `*Muscle*` objects; ligaments, contact
//! and other forces are skipped), and `<defaults>` for muscle properties a muscle leaves out.
//! Unknown elements and object types are skipped, not errors; a property genu needs that is
//! missing or malformed is an error naming the object and the line.
//!
//! Socket paths are resolved to a body plus offset: `/ground`, `/bodyset/<body>`,
//! `/bodyset/<body>/<frame>` (a `PhysicalOffsetFrame` in the body's `<components>`),
//! `/jointset/<joint>/<frame>`, or, inside a joint, the name of one of its `<frames>`.
//!
//! # Units
//! OpenSim 4 files are in SI: metres, kilograms, newtons, radians (angles in `range` and
//! `orientation` too). A model whose `<length_units>` is not metres is refused. Files older than
//! OpenSim 4 (document version < 40000: joints inside bodies) are refused with a clear error.

mod body;
pub mod external_loads;
mod fields;
mod frame;
mod function;
pub mod generalised_forces;
mod joint;
pub mod kinematics;
pub mod markers;
mod muscle;
pub mod scale;
pub mod trial;
mod xml;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub use body::{Body, BodyFrame};
pub use frame::{FrameOffset, Rotation, rotation_xyz, xyz_angles};
pub(crate) use frame::{isometry, rows_to_matrix};
pub use function::{Function, Spline, SplineError, SplineKind};
pub use joint::{Coordinate, Joint, JointKind, MotionType, SpatialTransform, TransformAxis};
pub use muscle::{Muscle, PathPoint, PathPointKind};

use fields::Ctx;
use xml::Element;

/// The first OpenSim document version with the 4.0 layout (joints in a `<JointSet>`, sockets).
pub const MIN_DOCUMENT_VERSION: u32 = 40000;

/// Why a model could not be read, or a name looked up.
#[derive(Debug, thiserror::Error)]
pub enum OsimError {
    /// The file could not be read.
    #[error("{}: cannot read OpenSim model: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file is not well-formed XML (or not UTF-8).
    #[error("{}: line {line}, column {column}: bad XML: {message}", path.display())]
    Xml {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (bytes).
        column: usize,
        /// The parser's description.
        message: String,
    },
    /// Well-formed XML, but not a model genu can use.
    #[error("{}: line {line}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line of the element concerned.
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// A document older than OpenSim 4.
    #[error(
        "{}: OpenSim document version {version} is older than 4.0 ({MIN_DOCUMENT_VERSION}); \
         genu reads the OpenSim 4 layout (open and save the model in OpenSim 4 to convert it)",
        path.display()
    )]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// The `Version` attribute.
        version: u32,
    },
    /// A lookup by name found nothing.
    #[error("unknown {what} '{name}' in {}", path.display())]
    Unknown {
        /// "muscle", "body", "joint" or "coordinate".
        what: &'static str,
        /// The name asked for.
        name: String,
        /// The model's file.
        path: PathBuf,
    },
}

/// A musculoskeletal model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The model's name attribute.
    pub name: String,
    /// The file it was read from (names it in lookup errors).
    pub source: PathBuf,
    /// The OpenSim document version (e.g. 40000).
    pub document_version: u32,
    /// Gravity in the ground frame (m/s²).
    pub gravity_m_s2: [f64; 3],
    /// Name of the ground frame (bodies and frames on the ground use it as their body).
    pub ground: String,
    /// Bodies in file order (the ground is not among them).
    pub bodies: Vec<Body>,
    /// Joints in file order.
    pub joints: Vec<Joint>,
    /// Muscles in file order.
    pub muscles: Vec<Muscle>,
}

impl Model {
    fn unknown(&self, what: &'static str, name: &str) -> OsimError {
        OsimError::Unknown {
            what,
            name: name.to_string(),
            path: self.source.clone(),
        }
    }

    /// The muscle called `name`, or [`OsimError::Unknown`]: `unknown muscle 'name' in <file>`.
    pub fn muscle(&self, name: &str) -> Result<&Muscle, OsimError> {
        self.muscles
            .iter()
            .find(|m| m.name == name)
            .ok_or_else(|| self.unknown("muscle", name))
    }

    /// The body called `name`.
    pub fn body(&self, name: &str) -> Result<&Body, OsimError> {
        self.bodies
            .iter()
            .find(|b| b.name == name)
            .ok_or_else(|| self.unknown("body", name))
    }

    /// The joint called `name`.
    pub fn joint(&self, name: &str) -> Result<&Joint, OsimError> {
        self.joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(|| self.unknown("joint", name))
    }

    /// The coordinate called `name` and the joint that owns it.
    pub fn coordinate(&self, name: &str) -> Result<(&Joint, &Coordinate), OsimError> {
        self.joints
            .iter()
            .find_map(|j| j.coordinate(name).map(|c| (j, c)))
            .ok_or_else(|| self.unknown("coordinate", name))
    }

    /// Sum of the body masses (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass_kg).sum()
    }
}

/// Reads an `.osim` file.
pub fn read(path: impl AsRef<Path>) -> Result<Model, OsimError> {
    let path = path.as_ref();
    parse_str(&read_text(path)?, path)
}

/// The text of an OpenSim XML file; not UTF-8 is an error with its line and column.
pub(crate) fn read_text(path: &Path) -> Result<String, OsimError> {
    let bytes = std::fs::read(path).map_err(|source| OsimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let before = &bytes[..e.utf8_error().valid_up_to()];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
        OsimError::Xml {
            path: path.to_path_buf(),
            line,
            column,
            message: "the file is not valid UTF-8".to_string(),
        }
    })
}

/// The XML tree of `text`; a syntax error names `path`, its line and column.
pub(crate) fn parse_xml(text: &str, path: &Path) -> Result<Element, OsimError> {
    xml::parse(text).map_err(|e| OsimError::Xml {
        path: path.to_path_buf(),
        line: e.line,
        column: e.column,
        message: e.message,
    })
}

/// Parses model XML held in memory; `path` names the source in errors and lookups.
pub fn parse_str(text: &str, path: &Path) -> Result<Model, OsimError> {
    let ctx = Ctx { path };
    let root = parse_xml(text, path)?;
    if root.name != "OpenSimDocument" {
        return Err(ctx.invalid(
            root.line,
            format!("the root element is <{}>, not <OpenSimDocument>", root.name),
        ));
    }
    let document_version = match root.attr("Version") {
        Some(v) => v.trim().parse::<u32>().map_err(|_| {
            ctx.invalid(
                root.line,
                format!("<OpenSimDocument Version=\"{v}\">: not a number"),
            )
        })?,
        None => return Err(ctx.invalid(root.line, "<OpenSimDocument> has no Version")),
    };
    if document_version < MIN_DOCUMENT_VERSION {
        return Err(OsimError::UnsupportedVersion {
            path: path.to_path_buf(),
            version: document_version,
        });
    }
    let model = ctx.required(&root, "Model", "the document")?;
    model_from(ctx, model, document_version)
}

/// The children of `<set><objects>` of `model`, or none.
fn objects<'e>(model: &'e Element, set: &str) -> &'e [Element] {
    model
        .child(set)
        .and_then(|s| s.child("objects"))
        .map_or(&[], |o| o.children.as_slice())
}

fn model_from(ctx: Ctx<'_>, model: &Element, document_version: u32) -> Result<Model, OsimError> {
    if let Some(units) = model.child("length_units") {
        let u = units.trimmed().to_ascii_lowercase();
        if !matches!(u.as_str(), "m" | "meter" | "meters" | "metre" | "metres") {
            return Err(ctx.invalid(
                units.line,
                format!(
                    "<length_units> is '{}'; genu reads models in metres",
                    units.trimmed()
                ),
            ));
        }
    }
    let gravity_m_s2 = ctx.fixed_or(model, "gravity", "the model", [0.0, -9.80665, 0.0])?;
    let ground = model
        .child("Ground")
        .map(|g| g.name_attr())
        .filter(|n| !n.is_empty())
        .unwrap_or("ground")
        .to_string();

    let mut bodies = Vec::new();
    for el in objects(model, "BodySet")
        .iter()
        .filter(|e| e.name == "Body")
    {
        bodies.push(body::parse(ctx, el)?);
    }
    if let Some(dup) = first_duplicate(bodies.iter().map(|b| (b.name.as_str(), b.line))) {
        return Err(ctx.invalid(dup.1, format!("a second body named '{}'", dup.0)));
    }

    let mut frames = frame::FrameResolver::new(&ground, &bodies);
    let mut joints = Vec::new();
    for el in objects(model, "JointSet")
        .iter()
        .filter(|e| e.name.ends_with("Joint"))
    {
        joints.push(joint::parse(ctx, el, &mut frames)?);
    }
    let coordinates: Vec<(&str, usize)> = joints
        .iter()
        .flat_map(|j| j.coordinates.iter().map(move |c| (c.name.as_str(), j.line)))
        .collect();
    if let Some(dup) = first_duplicate(coordinates.iter().copied()) {
        return Err(ctx.invalid(dup.1, format!("a second coordinate named '{}'", dup.0)));
    }
    let coordinate_exists = |name: &str| coordinates.iter().any(|(c, _)| *c == name);

    let defaults: HashMap<&str, &Element> = model
        .child("defaults")
        .map(|d| d.children.iter().map(|e| (e.name.as_str(), e)).collect())
        .unwrap_or_default();
    let mut muscles = Vec::new();
    for el in objects(model, "ForceSet")
        .iter()
        .filter(|e| e.name.contains("Muscle"))
    {
        let defaults = defaults.get(el.name.as_str()).copied();
        muscles.push(muscle::parse(
            ctx,
            el,
            defaults,
            &frames,
            &coordinate_exists,
        )?);
    }
    if let Some(dup) = first_duplicate(muscles.iter().map(|m| (m.name.as_str(), m.line))) {
        return Err(ctx.invalid(dup.1, format!("a second muscle named '{}'", dup.0)));
    }

    Ok(Model {
        name: model.name_attr().to_string(),
        source: ctx.path.to_path_buf(),
        document_version,
        gravity_m_s2,
        ground,
        bodies,
        joints,
        muscles,
    })
}

/// The first (name, line) whose name was seen before.
fn first_duplicate<'a>(items: impl Iterator<Item = (&'a str, usize)>) -> Option<(&'a str, usize)> {
    let mut seen = std::collections::HashSet::new();
    items.into_iter().find(|(n, _)| !seen.insert(*n))
}

#[cfg(test)]
mod tests;
