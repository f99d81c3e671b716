//! Scaling a generic model to a subject, as OpenSim's ScaleTool does from a setup file
//! (`subject01_Setup_Scale.xml`) and a static trial.
//!
//! # Scale factors
//! - **Measurements** (`<MeasurementSet>`): for each marker pair the experimental distance
//!   `d_e` (between the pair's positions averaged over the frames of `<time_range>`, OpenSim's
//!   `MarkerData::averageFrames`) and the model distance `d_m` (model markers in the generic
//!   model's default pose). The measurement's factor is the mean of `d_e / d_m` over its pairs,
//!   applied to each listed body along the listed axes (`X Y Z`: all three).
//! - **Manual scales** (`<ScaleSet>`): the factors written in the file, per body.
//! - `<scaling_order>` (e.g. `measurements manualScale`) applies the two in order; a later step
//!   replaces a body's factors set by an earlier one (OpenSim's behaviour). Bodies not named keep
//!   factor 1.
//!
//! # Applying them ([`scale_model`])
//! With `s_b` the factors of body `b` (component-wise products, `∘`):
//! - frames fixed to a body, the parent and child offsets of joints, and muscle path points move
//!   with their body: `t ← s_b ∘ t`;
//! - markers: `location ← s_b ∘ location`;
//! - a CustomJoint translation driven by a rotation (gait2392's knee splines) or constant is
//!   multiplied by `Σ a_k² s_parent,k` for its unit axis `a` (OpenSim multiplies the function by
//!   the parent's factor along the axis; the sum is exact for the coordinate axes every model
//!   genu reads uses). A translation driven by a translational coordinate (the pelvis in the
//!   ground) is left alone: it is a coordinate, not a length of the model.
//! - mass: with `preserve_mass_distribution`, every body mass is multiplied by
//!   `subject mass / model mass`; otherwise by `s_x s_y s_z`. Centres of mass scale like points.
//!   Inertias are multiplied by the mass ratio and the square of the mean length factor: a
//!   simplification of OpenSim's axis-by-axis rule, exact for uniform factors (all of
//!   subject01's).
//!
//! Not done: marker placement (the `<MarkerPlacer>` step, which moves the model markers to the
//! static trial's positions after an inverse kinematics of it); moving path points keep their
//! functions of the coordinates unscaled.

use std::path::{Path, PathBuf};

use super::fields::Ctx;
use super::kinematics::{KinematicsError, default_pose};
use super::markers::MarkerSet;
use super::xml::Element;
use super::{Function, Model, MotionType, OsimError};
use crate::io::trc::MarkerTable;

/// Why a model could not be scaled.
#[derive(Debug, thiserror::Error)]
pub enum ScaleError {
    /// The setup file could not be read or is malformed.
    #[error(transparent)]
    Osim(#[from] OsimError),
    /// The generic model's bodies could not be placed.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// A marker of a measurement is missing from the model's marker set.
    #[error("measurement '{measurement}': marker '{marker}' is not in the marker set {}", markers.display())]
    ModelMarker {
        /// The measurement.
        measurement: String,
        /// The marker.
        marker: String,
        /// The marker set's file.
        markers: PathBuf,
    },
    /// A marker of a measurement has no sample in the trial's time range.
    #[error(
        "measurement '{measurement}': marker '{marker}' has no sample in {trial} between {from_s} and {to_s} s"
    )]
    TrialMarker {
        /// The measurement.
        measurement: String,
        /// The marker.
        marker: String,
        /// The trial's name.
        trial: String,
        /// Start of the range (s).
        from_s: f64,
        /// End of the range (s).
        to_s: f64,
    },
    /// The trial's units are not a length unit genu knows.
    #[error("trial {trial}: unknown units '{units}'")]
    Units {
        /// The trial's name.
        trial: String,
        /// The units.
        units: String,
    },
    /// A marker pair has zero model distance, or a measurement no pair.
    #[error("measurement '{measurement}': {why}")]
    Degenerate {
        /// The measurement.
        measurement: String,
        /// What was wrong.
        why: String,
    },
    /// A scale names a body the model does not have.
    #[error("{}: scale for body '{body}', which {} does not have", setup.display(), model.display())]
    UnknownBody {
        /// The setup file.
        setup: PathBuf,
        /// The body.
        body: String,
        /// The model's file.
        model: PathBuf,
    },
}

/// One `<Measurement>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Its name (e.g. `thigh`).
    pub name: String,
    /// Whether it is used.
    pub apply: bool,
    /// The marker pairs whose distances are compared.
    pub marker_pairs: Vec<[String; 2]>,
    /// The bodies it scales, with the axes (x, y, z) it scales them along.
    pub bodies: Vec<(String, [bool; 3])>,
}

/// One `<Scale>` of the `<ScaleSet>`: factors written in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct ManualScale {
    /// The body (`<segment>`).
    pub body: String,
    /// Factors along x, y, z.
    pub scales: [f64; 3],
    /// Whether it is used.
    pub apply: bool,
}

/// A step of `<scaling_order>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScalingStep {
    /// `measurements`.
    Measurements,
    /// `manualScale`.
    ManualScale,
}

/// What genu reads of a ScaleTool setup file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleSetup {
    /// The file.
    pub source: PathBuf,
    /// The tool's name (e.g. `subject01`).
    pub name: String,
    /// Subject mass (kg).
    pub mass_kg: f64,
    /// `<GenericModelMaker><model_file>`, as written.
    pub model_file: Option<String>,
    /// `<GenericModelMaker><marker_set_file>`, as written.
    pub marker_set_file: Option<String>,
    /// Whether the model scaler runs.
    pub apply: bool,
    /// The scaling steps in order.
    pub scaling_order: Vec<ScalingStep>,
    /// The measurements.
    pub measurements: Vec<Measurement>,
    /// The manual scales.
    pub manual_scales: Vec<ManualScale>,
    /// `<ModelScaler><marker_file>`: the static trial, as written.
    pub marker_file: Option<String>,
    /// `<ModelScaler><time_range>` (s); all frames when absent.
    pub time_range_s: Option<[f64; 2]>,
    /// `<preserve_mass_distribution>`.
    pub preserve_mass_distribution: bool,
    /// The marker placer's marker weights (`<IKMarkerTask>` with `apply` true).
    pub marker_weights: Vec<(String, f64)>,
}

impl ScaleSetup {
    /// A file the setup names, relative to the setup file's folder.
    pub fn resolve(&self, file: &str) -> PathBuf {
        let file = Path::new(file.trim());
        match self.source.parent() {
            Some(dir) if file.is_relative() => dir.join(file),
            _ => file.to_path_buf(),
        }
    }
}

/// Reads a ScaleTool setup file.
pub fn read_scale_setup(path: impl AsRef<Path>) -> Result<ScaleSetup, OsimError> {
    let path = path.as_ref();
    let text = super::read_text(path)?;
    parse_scale_setup(&text, path)
}

fn objects<'e>(el: &'e Element, set: &str) -> &'e [Element] {
    el.child(set)
        .and_then(|s| s.child("objects"))
        .map_or(&[], |o| o.children.as_slice())
}

fn text_of(el: &Element, tag: &str) -> Option<String> {
    el.child(tag)
        .map(|c| c.trimmed().to_string())
        .filter(|s| !s.is_empty())
}

/// Parses a ScaleTool setup held in memory; `path` names it in errors.
pub fn parse_scale_setup(text: &str, path: &Path) -> Result<ScaleSetup, OsimError> {
    let ctx = Ctx { path };
    let root = super::parse_xml(text, path)?;
    let tool = if root.name == "ScaleTool" {
        &root
    } else {
        root.child("ScaleTool")
            .ok_or_else(|| ctx.invalid(root.line, "no <ScaleTool>"))?
    };
    let owner = format!("ScaleTool '{}'", tool.name_attr());
    let mass_kg = ctx.number_of(tool, "mass", &owner)?;
    if mass_kg <= 0.0 {
        return Err(ctx.invalid(tool.line, format!("{owner}: mass {mass_kg} kg")));
    }
    let maker = tool.child("GenericModelMaker");
    let scaler = ctx.required(tool, "ModelScaler", &owner)?;
    let scaler_owner = "the ModelScaler";
    let scaling_order = match scaler.child("scaling_order") {
        Some(o) => o
            .trimmed()
            .split_whitespace()
            .map(|w| match w {
                "measurements" => Ok(ScalingStep::Measurements),
                "manualScale" => Ok(ScalingStep::ManualScale),
                other => Err(ctx.invalid(
                    o.line,
                    format!("<scaling_order>: unknown step '{other}' (measurements, manualScale)"),
                )),
            })
            .collect::<Result<Vec<_>, _>>()?,
        None => vec![ScalingStep::Measurements],
    };
    let mut measurements = Vec::new();
    for m in objects(scaler, "MeasurementSet")
        .iter()
        .filter(|e| e.name == "Measurement")
    {
        let m_owner = format!("measurement '{}'", m.name_attr());
        let mut marker_pairs = Vec::new();
        for p in objects(m, "MarkerPairSet")
            .iter()
            .filter(|e| e.name == "MarkerPair")
        {
            let markers_el = ctx.required(p, "markers", &m_owner)?;
            let names: Vec<String> = markers_el
                .trimmed()
                .split_whitespace()
                .map(String::from)
                .collect();
            match <[String; 2]>::try_from(names) {
                Ok(pair) => marker_pairs.push(pair),
                Err(n) => {
                    return Err(ctx.invalid(
                        markers_el.line,
                        format!("{m_owner}: a marker pair of {} names", n.len()),
                    ));
                }
            }
        }
        let mut bodies = Vec::new();
        for b in objects(m, "BodyScaleSet")
            .iter()
            .filter(|e| e.name == "BodyScale")
        {
            let axes_el = ctx.required(b, "axes", &m_owner)?;
            let mut axes = [false; 3];
            for w in axes_el.trimmed().split_whitespace() {
                match w {
                    "X" | "x" => axes[0] = true,
                    "Y" | "y" => axes[1] = true,
                    "Z" | "z" => axes[2] = true,
                    other => {
                        return Err(ctx.invalid(
                            axes_el.line,
                            format!("{m_owner}: unknown axis '{other}' (X, Y, Z)"),
                        ));
                    }
                }
            }
            bodies.push((b.name_attr().to_string(), axes));
        }
        measurements.push(Measurement {
            name: m.name_attr().to_string(),
            apply: ctx.bool_or(m, "apply", &m_owner, true)?,
            marker_pairs,
            bodies,
        });
    }
    let mut manual_scales = Vec::new();
    for s in objects(scaler, "ScaleSet")
        .iter()
        .filter(|e| e.name == "Scale")
    {
        let body = text_of(s, "segment")
            .ok_or_else(|| ctx.invalid(s.line, "a <Scale> without <segment>"))?;
        let s_owner = format!("the scale of '{body}'");
        manual_scales.push(ManualScale {
            scales: ctx.fixed(ctx.required(s, "scales", &s_owner)?, &s_owner)?,
            apply: ctx.bool_or(s, "apply", &s_owner, true)?,
            body,
        });
    }
    let time_range_s = match scaler.child("time_range") {
        Some(t) => Some(ctx.fixed::<2>(t, scaler_owner)?),
        None => None,
    };
    let marker_weights = tool
        .child("MarkerPlacer")
        .map(|p| objects(p, "IKTaskSet"))
        .unwrap_or_default()
        .iter()
        .filter(|e| e.name == "IKMarkerTask")
        .map(|t| {
            let t_owner = format!("marker task '{}'", t.name_attr());
            Ok((
                t.name_attr().to_string(),
                ctx.bool_or(t, "apply", &t_owner, true)?,
                match t.child("weight") {
                    Some(w) => ctx.number(w, &t_owner)?,
                    None => 1.0,
                },
            ))
        })
        .collect::<Result<Vec<_>, OsimError>>()?
        .into_iter()
        .filter(|(_, apply, _)| *apply)
        .map(|(n, _, w)| (n, w))
        .collect();
    Ok(ScaleSetup {
        source: path.to_path_buf(),
        name: tool.name_attr().to_string(),
        mass_kg,
        model_file: maker.and_then(|m| text_of(m, "model_file")),
        marker_set_file: maker.and_then(|m| text_of(m, "marker_set_file")),
        apply: ctx.bool_or(scaler, "apply", scaler_owner, true)?,
        scaling_order,
        measurements,
        manual_scales,
        marker_file: text_of(scaler, "marker_file"),
        time_range_s,
        preserve_mass_distribution: ctx.bool_or(
            scaler,
            "preserve_mass_distribution",
            scaler_owner,
            false,
        )?,
        marker_weights,
    })
}

/// A marker pair's distances.
#[derive(Debug, Clone, PartialEq)]
pub struct PairDistance {
    /// The two markers.
    pub markers: [String; 2],
    /// Distance in the generic model's default pose (m).
    pub model_m: f64,
    /// Distance between the trial's averaged positions (m).
    pub experimental_m: f64,
}

/// A measurement's result.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementFactor {
    /// The measurement.
    pub name: String,
    /// Mean of `experimental / model` over its pairs.
    pub factor: f64,
    /// The pairs.
    pub pairs: Vec<PairDistance>,
}

/// Each marker's position averaged over the frames in `range_s` (m), or `None` when it has no
/// sample there.
fn averaged_m(
    trial: &MarkerTable,
    label: &str,
    range_s: Option<[f64; 2]>,
    per_m: f64,
) -> Option<[f64; 3]> {
    let k = trial.marker_index(label)?;
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for (f, &t) in trial.time_s.iter().enumerate() {
        if let Some([a, b]) = range_s
            && !(t >= a - 1e-9 && t <= b + 1e-9)
        {
            continue;
        }
        let Some(p) = trial.position(f, k) else {
            continue;
        };
        if p.iter().all(|x| x.is_finite()) {
            for i in 0..3 {
                sum[i] += p[i];
            }
            n += 1;
        }
    }
    (n > 0).then(|| sum.map(|s| s / n as f64 / per_m))
}

/// The measurement factors of `setup` (module docs) for `model` with `markers`, against the
/// static `trial`. Measurements with `apply` false are left out.
pub fn measure(
    setup: &ScaleSetup,
    model: &Model,
    markers: &MarkerSet,
    trial: &MarkerTable,
) -> Result<Vec<MeasurementFactor>, ScaleError> {
    let poses = default_pose(model)?;
    let trial_name = if trial.source_name.is_empty() {
        "the trial".to_string()
    } else {
        trial.source_name.clone()
    };
    let per_m = trial.units_per_metre().ok_or_else(|| ScaleError::Units {
        trial: trial_name.clone(),
        units: trial.units.clone(),
    })?;
    let [from_s, to_s] = setup
        .time_range_s
        .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
    let mut out = Vec::new();
    for m in setup.measurements.iter().filter(|m| m.apply) {
        let model_point = |name: &str| {
            markers
                .marker(name)
                .and_then(|mk| poses.point_m(&mk.body, mk.location_m))
                .ok_or_else(|| ScaleError::ModelMarker {
                    measurement: m.name.clone(),
                    marker: name.to_string(),
                    markers: markers.source.clone(),
                })
        };
        let trial_point = |name: &str| {
            averaged_m(trial, name, setup.time_range_s, per_m)
                .map(nalgebra::Vector3::from)
                .ok_or_else(|| ScaleError::TrialMarker {
                    measurement: m.name.clone(),
                    marker: name.to_string(),
                    trial: trial_name.clone(),
                    from_s,
                    to_s,
                })
        };
        let mut pairs = Vec::new();
        for [a, b] in &m.marker_pairs {
            let model_m = (model_point(a)? - model_point(b)?).norm();
            let experimental_m = (trial_point(a)? - trial_point(b)?).norm();
            if model_m <= 1e-9 {
                return Err(ScaleError::Degenerate {
                    measurement: m.name.clone(),
                    why: format!("markers {a} and {b} coincide on the model"),
                });
            }
            pairs.push(PairDistance {
                markers: [a.clone(), b.clone()],
                model_m,
                experimental_m,
            });
        }
        if pairs.is_empty() {
            return Err(ScaleError::Degenerate {
                measurement: m.name.clone(),
                why: "no marker pair".into(),
            });
        }
        let factor = pairs
            .iter()
            .map(|p| p.experimental_m / p.model_m)
            .sum::<f64>()
            / pairs.len() as f64;
        out.push(MeasurementFactor {
            name: m.name.clone(),
            factor,
            pairs,
        });
    }
    Ok(out)
}

/// Per-body factors `(body, [s_x, s_y, s_z])` following `setup.scaling_order` (module docs), in
/// the order bodies were first named.
pub fn body_factors(setup: &ScaleSetup, measured: &[MeasurementFactor]) -> Vec<(String, [f64; 3])> {
    let mut out: Vec<(String, [f64; 3])> = Vec::new();
    let mut set = |body: &str, s: [f64; 3]| match out.iter_mut().find(|(b, _)| b == body) {
        Some((_, f)) => *f = s,
        None => out.push((body.to_string(), s)),
    };
    for step in &setup.scaling_order {
        match step {
            ScalingStep::Measurements => {
                for m in measured {
                    let Some(def) = setup.measurements.iter().find(|d| d.name == m.name) else {
                        continue;
                    };
                    for (body, axes) in &def.bodies {
                        set(body, axes.map(|on| if on { m.factor } else { 1.0 }));
                    }
                }
            }
            ScalingStep::ManualScale => {
                for s in setup.manual_scales.iter().filter(|s| s.apply) {
                    set(&s.body, s.scales);
                }
            }
        }
    }
    out
}

fn mul(a: [f64; 3], s: [f64; 3]) -> [f64; 3] {
    [a[0] * s[0], a[1] * s[1], a[2] * s[2]]
}

/// The model and marker set scaled by `factors` (module docs). `mass` is the subject's mass and
/// whether to preserve the mass distribution; `None` leaves the masses alone. A factor for a body
/// the model does not have is an error naming `setup_path`.
pub fn scale_model(
    model: &Model,
    markers: &MarkerSet,
    factors: &[(String, [f64; 3])],
    mass: Option<(f64, bool)>,
    setup_path: &Path,
) -> Result<(Model, MarkerSet), ScaleError> {
    for (body, _) in factors {
        if model.body(body).is_err() {
            return Err(ScaleError::UnknownBody {
                setup: setup_path.to_path_buf(),
                body: body.clone(),
                model: model.source.clone(),
            });
        }
    }
    let of = |body: &str| {
        factors
            .iter()
            .find(|(b, _)| b == body)
            .map_or([1.0; 3], |(_, s)| *s)
    };
    let mut scaled = model.clone();
    let model_mass_kg = model.total_mass_kg();
    for b in &mut scaled.bodies {
        let s = of(&b.name);
        for f in &mut b.frames {
            f.translation_m = mul(f.translation_m, s);
        }
        b.mass_center_m = mul(b.mass_center_m, s);
        let ratio = match mass {
            Some((subject_kg, true)) if model_mass_kg > 0.0 => subject_kg / model_mass_kg,
            Some((_, false)) => s[0] * s[1] * s[2],
            _ => 1.0,
        };
        let mean = (s[0] + s[1] + s[2]) / 3.0;
        b.mass_kg *= ratio;
        b.inertia_kg_m2 = b.inertia_kg_m2.map(|i| i * ratio * mean * mean);
    }
    for j in &mut scaled.joints {
        j.parent.translation_m = mul(j.parent.translation_m, of(&j.parent.body));
        j.child.translation_m = mul(j.child.translation_m, of(&j.child.body));
        let parent_s = of(&j.parent.body);
        let parent_scaled = factors.iter().any(|(b, _)| *b == j.parent.body);
        let coordinates = j.coordinates.clone();
        if let Some(st) = &mut j.spatial_transform {
            for a in &mut st.translations {
                let translational = a.coordinate.as_ref().is_some_and(|c| {
                    coordinates
                        .iter()
                        .any(|k| &k.name == c && k.motion == MotionType::Translational)
                });
                let n2: f64 = a.axis.iter().map(|x| x * x).sum();
                if translational || n2 == 0.0 {
                    continue;
                }
                let factor: f64 = (0..3)
                    .map(|k| a.axis[k] * a.axis[k] * parent_s[k])
                    .sum::<f64>()
                    / n2;
                if parent_scaled {
                    let f = std::mem::replace(&mut a.function, Function::Constant { value: 0.0 });
                    a.function = Function::Multiplier {
                        scale: factor,
                        function: Box::new(f),
                    };
                }
            }
        }
    }
    for m in &mut scaled.muscles {
        for p in &mut m.path {
            p.frame.translation_m = mul(p.frame.translation_m, of(&p.frame.body));
        }
    }
    let mut scaled_markers = markers.clone();
    for m in &mut scaled_markers.markers {
        m.location_m = mul(m.location_m, of(&m.body));
    }
    Ok((scaled, scaled_markers))
}

/// A subject's scaled model: the factors and the result.
#[derive(Debug, Clone)]
pub struct ScaledModel {
    /// The measurements.
    pub measurements: Vec<MeasurementFactor>,
    /// The factors applied per body.
    pub factors: Vec<(String, [f64; 3])>,
    /// Bodies the setup scales that the model does not have (gait2392 has no patella), left
    /// out as OpenSim does (it warns).
    pub ignored_bodies: Vec<String>,
    /// The scaled model.
    pub model: Model,
    /// Its markers, moved with their bodies.
    pub markers: MarkerSet,
}

/// Runs the model scaler of `setup` on `model` and `markers` with the static `trial`; factors
/// for bodies the model lacks are left out and listed in [`ScaledModel::ignored_bodies`].
pub fn scale_subject(
    setup: &ScaleSetup,
    model: &Model,
    markers: &MarkerSet,
    trial: &MarkerTable,
) -> Result<ScaledModel, ScaleError> {
    let measurements = if setup.apply {
        measure(setup, model, markers, trial)?
    } else {
        Vec::new()
    };
    let (factors, ignored): (Vec<_>, Vec<_>) = if setup.apply {
        body_factors(setup, &measurements)
    } else {
        Vec::new()
    }
    .into_iter()
    .partition(|(b, _)| model.body(b).is_ok());
    let (model, markers) = scale_model(
        model,
        markers,
        &factors,
        Some((setup.mass_kg, setup.preserve_mass_distribution)),
        &setup.source,
    )?;
    Ok(ScaledModel {
        measurements,
        factors,
        ignored_bodies: ignored.into_iter().map(|(b, _)| b).collect(),
        model,
        markers,
    })
}

#[cfg(test)]
mod tests;
