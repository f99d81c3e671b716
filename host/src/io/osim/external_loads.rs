//! OpenSim external loads (`ExternalLoads` XML, e.g. `subject01_walk1_grf.xml`): which body each
//! force acts on, the column identifiers of its force, point and torque in the data table
//! (`.mot`), and the frames they are expressed in; and the mapping of a table's rows to
//! [`Wrench`]es on that body.
//!
//! # What is read
//! `<ExternalLoads>` at the root or under `<OpenSimDocument>`: its `<datafile>` (optional, relative
//! to the XML's folder) and, under `<objects>`, each `<ExternalForce name="…">` with
//! - `<applied_to_body>` (required);
//! - `<force_expressed_in_body>`, `<point_expressed_in_body>` (default `ground`);
//! - `<force_identifier>` (required), `<point_identifier>`, `<torque_identifier>` (optional): column
//!   prefixes, the table's columns being the prefix followed by `x`, `y`, `z`
//!   (`ground_force_v` → `ground_force_vx`, `ground_force_vy`, `ground_force_vz`);
//! - `<isDisabled>` (default `false`).
//!
//! Errors name the file and the line of the element ([`OsimError::Invalid`]).
//!
//! # Mapping to wrenches ([`ExternalForce::wrenches`])
//! Row by row, the force of the ground on the body (N) at the point (m) with the torque (N·m) as
//! the pure moment, all in the ground frame. Only ground-expressed forces and points are mapped
//! (what force plates give; a body-expressed load would need the body's pose): another frame is
//! an error naming the force and its line, as are a missing column or a missing point identifier.
//!
//! # Filtering like the markers ([`filtered_wrenches`])
//! The centre of pressure jumps at heel strike and toe off, the force and its moment about a
//! fixed point do not: those are low-passed (the same zero-lag Butterworth as the coordinates,
//! [`crate::io::trial::filtered_ground_reaction`]), and the centre of pressure and free
//! moment are recomputed from them in the plate surface, the plane through the mean loaded
//! point perpendicular to `up` (force-plate points lie in it: `ground_force_py = −0.0075 m`
//! throughout `subject01_walk1_grf.mot`).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::OsimError;
use super::fields::Ctx;
use super::xml::Element;
use crate::io::sto::Table;
use crate::io::trial::PlateSample;
use crate::io::trial::{GroundReactionError, Wrench, filtered_ground_reaction};

/// One `<ExternalForce>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalForce {
    /// Its name attribute (e.g. `ExternalForce_1`).
    pub name: String,
    /// The body it acts on (e.g. `calcn_r`).
    pub applied_to_body: String,
    /// The frame the force (and torque) columns are expressed in.
    pub force_expressed_in_body: String,
    /// The frame the point columns are expressed in.
    pub point_expressed_in_body: String,
    /// Column prefix of the force (e.g. `ground_force_v`).
    pub force_identifier: String,
    /// Column prefix of the point of application, if given.
    pub point_identifier: Option<String>,
    /// Column prefix of the torque, if given.
    pub torque_identifier: Option<String>,
    /// `<isDisabled>`.
    pub disabled: bool,
    /// Line of the `<ExternalForce>` element.
    pub line: usize,
}

/// An `<ExternalLoads>` document.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalLoads {
    /// Its name attribute.
    pub name: String,
    /// The file it was read from.
    pub source: PathBuf,
    /// `<datafile>` as written, if any.
    pub datafile: Option<String>,
    /// The forces in file order.
    pub forces: Vec<ExternalForce>,
}

/// Why a table's rows could not be mapped to an external force's wrenches.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExternalLoadsError {
    /// A load expressed in a body frame (genu maps ground-expressed loads only).
    #[error(
        "{}: line {line}: external force '{force}': {what} expressed in '{frame}'; only loads \
         expressed in the ground are mapped",
        loads.display()
    )]
    NotInGround {
        /// The ExternalLoads file.
        loads: PathBuf,
        /// Line of the force.
        line: usize,
        /// The force's name.
        force: String,
        /// "force" or "point".
        what: &'static str,
        /// The frame named.
        frame: String,
    },
    /// A force without a point of application.
    #[error(
        "{}: line {line}: external force '{force}' has no <point_identifier>",
        loads.display()
    )]
    NoPoint {
        /// The ExternalLoads file.
        loads: PathBuf,
        /// Line of the force.
        line: usize,
        /// The force's name.
        force: String,
    },
    /// The table lacks a column an identifier names.
    #[error("{}: no column '{column}' (external force '{force}' of {})", table.display(), loads.display())]
    MissingColumn {
        /// The data table.
        table: PathBuf,
        /// The ExternalLoads file.
        loads: PathBuf,
        /// The force's name.
        force: String,
        /// The missing label.
        column: String,
    },
    /// The table's time column gives no sampling rate.
    #[error("{}: fewer than two rows or a time column that does not increase", table.display())]
    NoRate {
        /// The data table.
        table: PathBuf,
    },
    /// Filtering failed.
    #[error("{}: external force '{force}': {source}", table.display())]
    Filter {
        /// The data table.
        table: PathBuf,
        /// The force's name.
        force: String,
        /// Why.
        source: GroundReactionError,
    },
}

impl ExternalLoads {
    /// The enabled force applied to `body`, if any (the first, in file order).
    pub fn on_body(&self, body: &str) -> Option<&ExternalForce> {
        self.forces
            .iter()
            .find(|f| !f.disabled && f.applied_to_body == body)
    }

    /// The data file's path, relative to the XML's folder, if the document names one.
    pub fn datafile_path(&self) -> Option<PathBuf> {
        let file = self.datafile.as_deref()?;
        let dir = self.source.parent().unwrap_or_else(|| Path::new(""));
        Some(dir.join(file))
    }
}

impl ExternalForce {
    fn not_ground(
        &self,
        loads: &Path,
        what: &'static str,
        frame: &str,
    ) -> Result<(), ExternalLoadsError> {
        if frame == "ground" {
            return Ok(());
        }
        Err(ExternalLoadsError::NotInGround {
            loads: loads.to_path_buf(),
            line: self.line,
            force: self.name.clone(),
            what,
            frame: frame.to_string(),
        })
    }

    /// The wrench on the body at every row of `table` (module docs); `loads` names the
    /// ExternalLoads file in errors, `table_path` the data file.
    pub fn wrenches(
        &self,
        table: &Table,
        loads: &Path,
        table_path: &Path,
    ) -> Result<Vec<Wrench>, ExternalLoadsError> {
        self.not_ground(loads, "force", &self.force_expressed_in_body)?;
        self.not_ground(loads, "point", &self.point_expressed_in_body)?;
        let point =
            self.point_identifier
                .as_deref()
                .ok_or_else(|| ExternalLoadsError::NoPoint {
                    loads: loads.to_path_buf(),
                    line: self.line,
                    force: self.name.clone(),
                })?;
        let columns = |prefix: &str| -> Result<[&[f64]; 3], ExternalLoadsError> {
            let one = |axis: &str| {
                let label = format!("{prefix}{axis}");
                table
                    .column(&label)
                    .ok_or_else(|| ExternalLoadsError::MissingColumn {
                        table: table_path.to_path_buf(),
                        loads: loads.to_path_buf(),
                        force: self.name.clone(),
                        column: label,
                    })
            };
            Ok([one("x")?, one("y")?, one("z")?])
        };
        let force = columns(&self.force_identifier)?;
        let point = columns(point)?;
        let torque = self.torque_identifier.as_deref().map(columns).transpose()?;
        let at = |c: &[&[f64]; 3], i: usize| Vector3::new(c[0][i], c[1][i], c[2][i]);
        Ok((0..table.n_rows())
            .map(|i| Wrench {
                force_n: at(&force, i),
                point_m: at(&point, i),
                moment_nm: torque.as_ref().map_or_else(Vector3::zeros, |t| at(t, i)),
            })
            .collect())
    }
}

/// The wrenches low-passed at `cutoff_hz` (`None`: unfiltered) with the centre of pressure and
/// the free moment recomputed in the plate surface (module docs): `None` where the filtered
/// force along `up` (unit, against gravity) is at or below `min_normal_force_n`. `raw` are
/// [`ExternalForce::wrenches`] sampled at `rate_hz`; `table_path` and `force` name them in errors.
pub fn filtered_wrenches(
    raw: &[Wrench],
    up: Vector3<f64>,
    rate_hz: f64,
    cutoff_hz: Option<f64>,
    min_normal_force_n: f64,
    table_path: &Path,
    force: &str,
) -> Result<Vec<Option<Wrench>>, ExternalLoadsError> {
    let loaded: Vec<&Wrench> = raw
        .iter()
        .filter(|w| {
            w.force_n.dot(&up) > min_normal_force_n && w.point_m.iter().all(|x| x.is_finite())
        })
        .collect();
    let centre = if loaded.is_empty() {
        Vector3::zeros()
    } else {
        loaded.iter().map(|w| w.point_m).sum::<Vector3<f64>>() / loaded.len() as f64
    };
    let up_a: [f64; 3] = up.into();
    let samples: Vec<PlateSample> = raw
        .iter()
        .map(|w| {
            let moment = (w.point_m - centre).cross(&w.force_n) + w.moment_nm;
            PlateSample::from_wrench(
                w.force_n.into(),
                moment.into(),
                centre.into(),
                up_a,
                min_normal_force_n,
            )
        })
        .collect();
    filtered_ground_reaction(
        &samples,
        up_a,
        centre.into(),
        rate_hz,
        cutoff_hz,
        min_normal_force_n,
    )
    .map_err(|source| ExternalLoadsError::Filter {
        table: table_path.to_path_buf(),
        force: force.to_string(),
        source,
    })
}

/// The sampling rate of `table` (Hz) for [`filtered_wrenches`].
pub fn table_rate_hz(table: &Table, table_path: &Path) -> Result<f64, ExternalLoadsError> {
    table.rate_hz().ok_or_else(|| ExternalLoadsError::NoRate {
        table: table_path.to_path_buf(),
    })
}

/// Reads an ExternalLoads file.
pub fn read_external_loads(path: impl AsRef<Path>) -> Result<ExternalLoads, OsimError> {
    let path = path.as_ref();
    let text = super::read_text(path)?;
    parse_external_loads(&text, path)
}

/// Parses ExternalLoads XML held in memory; `path` names the source in errors.
pub fn parse_external_loads(text: &str, path: &Path) -> Result<ExternalLoads, OsimError> {
    let ctx = Ctx { path };
    let root = super::parse_xml(text, path)?;
    let loads = if root.name == "ExternalLoads" {
        Some(&root)
    } else {
        root.child("ExternalLoads")
    }
    .ok_or_else(|| {
        ctx.invalid(
            root.line,
            format!("no <ExternalLoads> (root element <{}>)", root.name),
        )
    })?;
    let objects = loads.child("objects").map_or(&[][..], |o| &o.children[..]);
    let mut forces: Vec<ExternalForce> = Vec::new();
    for el in objects.iter().filter(|e| e.name == "ExternalForce") {
        let f = parse_force(ctx, el)?;
        if forces.iter().any(|o| o.name == f.name) {
            return Err(ctx.invalid(
                el.line,
                format!("a second external force named '{}'", f.name),
            ));
        }
        forces.push(f);
    }
    let datafile = loads
        .child("datafile")
        .map(|d| d.trimmed().to_string())
        .filter(|d| !d.is_empty());
    Ok(ExternalLoads {
        name: loads.name_attr().to_string(),
        source: path.to_path_buf(),
        datafile,
        forces,
    })
}

fn parse_force(ctx: Ctx<'_>, el: &Element) -> Result<ExternalForce, OsimError> {
    let name = el.name_attr().to_string();
    let owner = format!("external force '{name}'");
    let text = |tag: &str| {
        el.child(tag)
            .map(|c| c.trimmed().to_string())
            .filter(|t| !t.is_empty())
    };
    let required = |tag: &str| {
        text(tag).ok_or_else(|| ctx.invalid(el.line, format!("{owner} has no <{tag}>")))
    };
    let disabled = match text("isDisabled").as_deref() {
        None | Some("false") => false,
        Some("true") => true,
        Some(other) => {
            return Err(ctx.invalid(
                el.child("isDisabled").map_or(el.line, |c| c.line),
                format!("<isDisabled> of {owner}: expected true or false, found '{other}'"),
            ));
        }
    };
    Ok(ExternalForce {
        applied_to_body: required("applied_to_body")?,
        force_expressed_in_body: text("force_expressed_in_body")
            .unwrap_or_else(|| "ground".to_string()),
        point_expressed_in_body: text("point_expressed_in_body")
            .unwrap_or_else(|| "ground".to_string()),
        force_identifier: required("force_identifier")?,
        point_identifier: text("point_identifier"),
        torque_identifier: text("torque_identifier"),
        disabled,
        line: el.line,
        name,
    })
}

#[cfg(test)]
mod tests {

    use super::*;

    const DOC: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<OpenSimDocument Version="20302">
  <ExternalLoads name="Ex2">
    <objects>
      <ExternalForce name="right">
        <applied_to_body> calcn_r </applied_to_body>
        <force_expressed_in_body> ground </force_expressed_in_body>
        <force_identifier> f_ </force_identifier>
        <point_identifier> p_ </point_identifier>
        <torque_identifier> t_ </torque_identifier>
      </ExternalForce>
      <ExternalForce name="left">
        <isDisabled> true </isDisabled>
        <applied_to_body> calcn_l </applied_to_body>
        <force_expressed_in_body> calcn_l </force_expressed_in_body>
        <force_identifier> 1_f_ </force_identifier>
      </ExternalForce>
    </objects>
    <datafile> trial_grf.mot </datafile>
  </ExternalLoads>
</OpenSimDocument>
"#;

    fn table(rows: &[[f64; 10]]) -> Table {
        let labels = [
            "time", "f_x", "f_y", "f_z", "p_x", "p_y", "p_z", "t_x", "t_y", "t_z",
        ];
        let columns = (0..10)
            .map(|j| rows.iter().map(|r| r[j]).collect())
            .collect();
        Table::new("grf", labels.map(String::from).to_vec(), columns).unwrap()
    }

    #[test]
    fn reads_forces_bodies_identifiers_and_datafile() {
        let loads = parse_external_loads(DOC, Path::new("/d/grf.xml")).unwrap();
        assert_eq!(loads.forces.len(), 2);
        let r = loads.on_body("calcn_r").unwrap();
        assert_eq!(
            (r.name.as_str(), r.line, r.point_expressed_in_body.as_str()),
            ("right", 5, "ground")
        );
        assert_eq!(r.torque_identifier.as_deref(), Some("t_"));
        // Disabled forces are not on their body.
        assert!(loads.on_body("calcn_l").is_none());
        assert_eq!(
            loads.datafile_path(),
            Some(PathBuf::from("/d/trial_grf.mot"))
        );
    }

    #[test]
    fn maps_rows_to_ground_wrenches_and_refuses_what_it_cannot_map() {
        let loads = parse_external_loads(DOC, Path::new("grf.xml")).unwrap();
        let t = table(&[[0.0, 1.0, 700.0, 3.0, 0.4, 0.0, 0.1, 0.0, 2.5, 0.0]]);
        let w = loads.forces[0]
            .wrenches(&t, Path::new("grf.xml"), Path::new("grf.mot"))
            .unwrap();
        assert_eq!(w[0].force_n, Vector3::new(1.0, 700.0, 3.0));
        assert_eq!(w[0].point_m, Vector3::new(0.4, 0.0, 0.1));
        assert_eq!(w[0].moment_nm, Vector3::new(0.0, 2.5, 0.0));
        let e = loads.forces[1]
            .wrenches(&t, Path::new("grf.xml"), Path::new("grf.mot"))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "grf.xml: line 12: external force 'left': force expressed in 'calcn_l'; only loads \
             expressed in the ground are mapped"
        );
        let mut missing = loads.forces[0].clone();
        missing.force_identifier = "g_".into();
        let e = missing
            .wrenches(&t, Path::new("grf.xml"), Path::new("grf.mot"))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "grf.mot: no column 'g_x' (external force 'right' of grf.xml)"
        );
    }

    #[test]
    fn bad_documents_name_the_file_and_line() {
        let no_body = DOC.replace("<applied_to_body> calcn_r </applied_to_body>", "");
        let e = parse_external_loads(&no_body, Path::new("grf.xml")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "grf.xml: line 5: external force 'right' has no <applied_to_body>"
        );
        let e = parse_external_loads("<Model/>", Path::new("m.xml")).unwrap_err();
        assert!(e.to_string().contains("no <ExternalLoads>"), "{e}");
        let e =
            parse_external_loads(&DOC.replace("true", "yes"), Path::new("grf.xml")).unwrap_err();
        assert!(
            e.to_string().starts_with("grf.xml: line 13: <isDisabled>"),
            "{e}"
        );
    }

    #[test]
    fn filtering_keeps_a_steady_load_and_moves_the_moment_to_the_plate_surface() {
        // A constant force at a constant point with a free moment about the vertical: the
        // filtered wrench is the same, and unloaded rows give no wrench.
        let up = Vector3::new(0.0, 1.0, 0.0);
        let loaded = Wrench {
            force_n: Vector3::new(40.0, 650.0, -20.0),
            point_m: Vector3::new(0.3, -0.0075, 0.12),
            moment_nm: Vector3::new(0.0, 3.0, 0.0),
        };
        let w = filtered_wrenches(
            &[loaded; 60],
            up,
            600.0,
            Some(6.0),
            20.0,
            Path::new("grf.mot"),
            "right",
        )
        .unwrap();
        for x in &w {
            let x = x.unwrap();
            assert!((x.force_n - loaded.force_n).norm() < 1e-9);
            assert!((x.point_m - loaded.point_m).norm() < 1e-9, "{x:?}");
            assert!((x.moment_nm - loaded.moment_nm).norm() < 1e-9);
        }
        let off = Wrench {
            force_n: Vector3::zeros(),
            point_m: Vector3::zeros(),
            moment_nm: Vector3::zeros(),
        };
        let w = filtered_wrenches(&[off; 5], up, 600.0, None, 20.0, Path::new("g"), "r").unwrap();
        assert!(w.iter().all(Option::is_none));
    }
}
