//! `genu._genu`: the extension module under genu's Python package (`python/genu`).
//!
//! A thin layer over genu-host's library: each function reads its inputs through the same
//! library functions as the `genu` subcommand of the same name, runs the same job and hands back
//! plain values (tables as `(names, columns, text column)`, summaries as the JSON text of the
//! CLI's `--json`). The `genu` package turns those into numpy arrays and dicts and carries the
//! docstrings users read. Every library error becomes `genu.GenuError` with the message the
//! CLI prints after `genu: error: `. Long jobs release the GIL.

use std::path::{Path, PathBuf};

use genu_core::estimator::DEFAULT_GROUPS;
use genu_host::Side;
use genu_host::contact_points::contact::{
    self as knee_contact, ContactConfig, ContactError, ContactModel, table,
};
use genu_host::contact_points::trajectory;
use genu_host::device::config::{self as device_config, ConfigToml};
use genu_host::io::mesh::LengthUnit;
use genu_host::io::trial::Trial;
use genu_host::msk::body_mass::{body_mass_kg, is_default_trial};
use genu_host::msk::forces::contact::{ForcesRun, run_with};
use genu_host::msk::forces::inverse_dynamics::InverseDynamicsOptions;
use genu_host::msk::knee_choice::KneeChoice;
use genu_host::msk::marker_set::MarkerSet;
use genu_host::msk::segment_inertia::Sex;
use genu_host::msk::static_opt::StaticOptConfig;
use pyo3::create_exception;
use pyo3::prelude::*;

create_exception!(
    _genu,
    GenuError,
    pyo3::exceptions::PyException,
    "An error of genu's: bad input, an unreadable file, a run with no result. Its message is \
     the one the `genu` command line prints."
);

/// A table handed to Python: column names, numeric columns, and an optional last column of
/// words (`(name, words)`).
type PyTable = (Vec<String>, Vec<Vec<f64>>, Option<(String, Vec<String>)>);

/// A pose whose contact failed: its index, label and why.
type FailedPose = (usize, String, String);

/// An error and its causes in one line, as the CLI prints them ([`genu_host::error_line`]),
/// after `context` (the words the CLI puts before it), if any.
fn line(context: Option<String>, error: &(dyn std::error::Error + 'static)) -> String {
    let mut causes: Vec<String> = context.into_iter().collect();
    let mut cause = Some(error);
    while let Some(e) = cause {
        causes.push(e.to_string());
        cause = e.source();
    }
    genu_host::error_line(causes)
}

fn message(error: &(dyn std::error::Error + 'static)) -> String {
    line(None, error)
}

/// `error` as a `GenuError`, after `context` (see [`line`]).
fn fail(context: Option<String>, error: &(dyn std::error::Error + 'static)) -> PyErr {
    GenuError::new_err(line(context, error))
}

fn genu_error(text: impl Into<String>) -> PyErr {
    GenuError::new_err(text.into())
}

fn side(name: &str) -> PyResult<Side> {
    Side::BOTH
        .into_iter()
        .find(|s| s.name() == name)
        .ok_or_else(|| genu_error(format!("unknown side `{name}`: expected right or left")))
}

fn sex(name: &str) -> PyResult<Sex> {
    match name {
        "male" => Ok(Sex::Male),
        "female" => Ok(Sex::Female),
        _ => Err(genu_error(format!(
            "unknown sex `{name}`: expected male or female"
        ))),
    }
}

fn to_json<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| fail(None, &e))
}

/// The data directory (`GENU_DATA`, else the build tree's `../shared/data`).
#[pyfunction]
fn data_dir() -> PathBuf {
    genu_host::io::data::data_dir()
}

/// `genu inspect --json`: the summary of any file genu reads, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, mass_kg=None, allow_implausible_mass=false))]
fn inspect(
    py: Python<'_>,
    path: PathBuf,
    mass_kg: Option<f64>,
    allow_implausible_mass: bool,
) -> PyResult<String> {
    if let Some(m) = mass_kg {
        genu_host::msk::body_mass::check_mass_kg(m, allow_implausible_mass)
            .map_err(|e| fail(None, &e))?;
    }
    let summary = py
        .detach(|| genu_host::io::inspect::inspect(&path, mass_kg))
        .map_err(|e| fail(Some(format!("cannot inspect {}", path.display())), &e))?;
    to_json(&summary)
}

/// The contact columns of `frames`, as `genu contact`'s CSV has them (labels as words).
fn contact_table(frames: &[knee_contact::FrameContact]) -> PyTable {
    let (labels, numbers) = table::columns(frames);
    let names = numbers.iter().map(|(n, _)| (*n).to_owned()).collect();
    let columns = numbers.into_iter().map(|(_, v)| v).collect();
    (
        names,
        columns,
        Some((table::CSV_HEADER[0].to_owned(), labels)),
    )
}

/// `genu contact`: the contact points of every pose; `config_json` is a contact.toml's keys as a
/// JSON object. Returns the table and the failed poses (`(index, label, why)`).
#[pyfunction]
#[pyo3(signature = (femur, tibia, poses, joint_model=None, side_name="right", length_unit="auto", config_json=None))]
#[allow(clippy::too_many_arguments)]
fn contact(
    py: Python<'_>,
    femur: PathBuf,
    tibia: PathBuf,
    poses: PathBuf,
    joint_model: Option<PathBuf>,
    side_name: &str,
    length_unit: &str,
    config_json: Option<String>,
) -> PyResult<(PyTable, Vec<FailedPose>, Vec<String>)> {
    let side = side(side_name)?;
    let unit = match length_unit {
        "m" => Some(LengthUnit::Metre),
        "mm" => Some(LengthUnit::Millimetre),
        "auto" => None,
        _ => {
            return Err(genu_error(format!(
                "unknown length unit `{length_unit}`: expected m, mm or auto"
            )));
        }
    };
    let config = match config_json {
        None => ContactConfig::default(),
        Some(text) => {
            let config: ContactConfig = serde_json::from_str(&text).map_err(|e| {
                fail(
                    None,
                    &ContactError::ConfigParse {
                        path: PathBuf::from("contact config (keyword arguments)"),
                        message: e.to_string(),
                    },
                )
            })?;
            config.validate().map_err(|(field, message)| {
                fail(
                    None,
                    &ContactError::InvalidConfig {
                        path: "contact config (keyword arguments)".to_owned(),
                        field,
                        message,
                    },
                )
            })?;
            config
        }
    };
    py.detach(|| {
        let knee = knee_contact::read_posed_knee(
            &femur,
            &tibia,
            &poses,
            joint_model.as_deref(),
            side,
            unit,
        )
        .map_err(|e| fail(None, &e))?;
        let model = ContactModel::new(&knee.femur, &knee.tibia, &config).map_err(|e| {
            fail(
                Some(format!(
                    "femur {}, tibia {}",
                    femur.display(),
                    tibia.display()
                )),
                &e,
            )
        })?;
        let mut frames = Vec::with_capacity(knee.poses.frames.len());
        let mut failed = Vec::new();
        for (i, p) in knee.poses.frames.iter().enumerate() {
            match model.frame(p) {
                Ok(f) => frames.push(f),
                Err(e) => failed.push((i, p.label.clone(), message(&e))),
            }
        }
        if frames.is_empty() {
            return Err(genu_error(format!(
                "all {} frames failed: no contact point",
                knee.poses.frames.len()
            )));
        }
        Ok((contact_table(&frames), failed, knee.notes))
    })
}

/// `genu fit --json`: the fit report and the trajectory file of a contact CSV, both as JSON
/// text; `out`, if given, is the trajectory.toml written.
#[pyfunction]
#[pyo3(signature = (contact_csv, out=None))]
fn fit(contact_csv: PathBuf, out: Option<PathBuf>) -> PyResult<(String, String)> {
    let frames = table::read_csv(&contact_csv).map_err(|e| fail(None, &e))?;
    let fit = trajectory::fit(&frames)
        .map_err(|e| fail(Some(format!("cannot fit {}", contact_csv.display())), &e))?;
    let file = trajectory::TrajectoryFile::from_fit(&fit, &contact_csv.display().to_string());
    if let Some(out) = &out {
        write_atomically(out, |tmp| trajectory::write_toml(tmp, &file))?;
    }
    Ok((to_json(&fit.report())?, to_json(&file)?))
}

/// Writes `path` through `write` on a temporary beside it, renamed onto it once written: an
/// existing file is kept whole if the write fails.
fn write_atomically<E: std::error::Error + 'static>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> PyResult<()> {
    let name = path
        .file_name()
        .ok_or_else(|| genu_error(format!("output {} is not a file", path.display())))?;
    let tmp = path.with_file_name(format!(
        ".{}.genu-{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let tmp = match path.extension() {
        Some(e) => tmp.with_extension(format!("tmp.{}", e.to_string_lossy())),
        None => tmp,
    };
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        let text = message(&e).replace(&tmp.display().to_string(), &path.display().to_string());
        return Err(genu_error(text));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(Some(format!("cannot write {}", path.display())), &e)
    })
}

/// What `genu forces` and `genu validate` take for the model, resolved.
struct ForcesJob {
    trial_path: PathBuf,
    trial: Trial,
    knee: KneeChoice,
    trajectory: Option<PathBuf>,
    set: Option<MarkerSet>,
    osim: genu_host::io::osim::Model,
    options: InverseDynamicsOptions,
    config: StaticOptConfig,
    notes: Vec<String>,
}

/// The model arguments of `genu forces` (same names, same defaults), read and checked.
#[allow(clippy::too_many_arguments)]
fn forces_job(
    trial: Option<PathBuf>,
    knee: &str,
    mass_kg: Option<f64>,
    allow_implausible_mass: bool,
    sex_name: &str,
    marker_set: Option<PathBuf>,
    trajectory: Option<PathBuf>,
    side_name: &str,
    osim: Option<PathBuf>,
    static_opt: Option<PathBuf>,
) -> PyResult<ForcesJob> {
    let data = genu_host::io::data::data_dir();
    let default_trial = is_default_trial(trial.as_deref());
    let trial_path = trial.unwrap_or_else(|| data.join(genu_host::io::inspect::DEFAULT_TRIAL));
    let knee = KneeChoice::from_name(knee).map_err(|e| fail(None, &e))?;
    knee.knee_model(trajectory.as_deref())
        .map_err(|e| fail(None, &e))?;
    let data_trial = genu_host::io::c3d::read_c3d(&trial_path)
        .map_err(|e| fail(Some(format!("cannot read {}", trial_path.display())), &e))?;
    let mass = body_mass_kg(mass_kg, allow_implausible_mass, &data_trial, default_trial)
        .map_err(|e| fail(None, &e))?;
    let options = InverseDynamicsOptions {
        body_mass_kg: mass.kg,
        side: side(side_name)?,
        sex: sex(sex_name)?,
        ..InverseDynamicsOptions::jw()
    };
    let set = marker_set
        .as_deref()
        .map(MarkerSet::named_or_read)
        .transpose()
        .map_err(|e| fail(Some("marker_set".to_owned()), &e))?;
    let config = match &static_opt {
        Some(p) => StaticOptConfig::read(p).map_err(|e| fail(None, &e))?,
        None => StaticOptConfig::default(),
    };
    let osim_path = osim.unwrap_or_else(|| data.join("gait2392/gait2392_thelen2003muscle.osim"));
    let osim = genu_host::io::osim::read(&osim_path).map_err(|e| {
        fail(
            Some(format!(
                "cannot read the muscle model {}",
                osim_path.display()
            )),
            &e,
        )
    })?;
    Ok(ForcesJob {
        trial_path,
        trial: data_trial,
        knee,
        trajectory,
        set,
        osim,
        options,
        config,
        notes: mass.note.into_iter().collect(),
    })
}

impl ForcesJob {
    /// Runs the pipeline (GIL released); a run with no stance frame solved is an error.
    fn run(&self, py: Python<'_>) -> PyResult<ForcesRun> {
        let name = self.knee.name();
        let knee = self
            .knee
            .knee_model(self.trajectory.as_deref())
            .map_err(|e| fail(None, &e))?;
        let run = py
            .detach(|| {
                run_with(
                    self.trial.clone(),
                    self.set.as_ref(),
                    knee,
                    &self.osim,
                    &self.options,
                    self.config,
                    |_, _| {},
                )
            })
            .map_err(|e| fail(Some(format!("{name} knee")), &e))?;
        if run.contact.frames_solved() == 0 {
            return Err(genu_error(format!(
                "{}: no stance frame solved ({} frames)",
                self.trial_path.display(),
                run.contact.frames.len()
            )));
        }
        Ok(run)
    }
}

/// `genu forces`: the forces table of a trial (`<stem>_forces.csv`'s columns) and the notes
/// the CLI prints on stderr.
#[pyfunction]
#[pyo3(signature = (trial=None, knee="lcp", mass_kg=None, allow_implausible_mass=false, sex_name="male", marker_set=None, trajectory=None, side_name="right", osim=None, static_opt=None))]
#[allow(clippy::too_many_arguments)]
fn forces(
    py: Python<'_>,
    trial: Option<PathBuf>,
    knee: &str,
    mass_kg: Option<f64>,
    allow_implausible_mass: bool,
    sex_name: &str,
    marker_set: Option<PathBuf>,
    trajectory: Option<PathBuf>,
    side_name: &str,
    osim: Option<PathBuf>,
    static_opt: Option<PathBuf>,
) -> PyResult<(PyTable, Vec<String>)> {
    let job = forces_job(
        trial,
        knee,
        mass_kg,
        allow_implausible_mass,
        sex_name,
        marker_set,
        trajectory,
        side_name,
        osim,
        static_opt,
    )?;
    let run = job.run(py)?;
    let table = run.forces_table(job.options.body_mass_kg);
    let names = table.numbers.iter().map(|(n, _)| (*n).to_owned()).collect();
    let columns = table.numbers.into_iter().map(|(_, v)| v).collect();
    let status = table.status.iter().map(|s| (*s).to_owned()).collect();
    let mut notes = job.notes.clone();
    notes.extend(
        run.leg
            .skipped
            .iter()
            .map(|m| format!("left out of the model: {m}")),
    );
    Ok(((names, columns, Some(("status".to_owned(), status))), notes))
}

/// `genu validate` for one knee: the agreement of the predicted medial, lateral and total
/// curves with the implant's over stance, as JSON text (`{"medial": {...}, ...}`, the keys of
/// `genu validate --json`'s agreements).
#[pyfunction]
#[pyo3(signature = (trial=None, implant_forces=None, knee="lcp", mass_kg=None, allow_implausible_mass=false, sex_name="male", marker_set=None, trajectory=None, side_name="right", osim=None, static_opt=None))]
#[allow(clippy::too_many_arguments)]
fn validate(
    py: Python<'_>,
    trial: Option<PathBuf>,
    implant_forces: Option<PathBuf>,
    knee: &str,
    mass_kg: Option<f64>,
    allow_implausible_mass: bool,
    sex_name: &str,
    marker_set: Option<PathBuf>,
    trajectory: Option<PathBuf>,
    side_name: &str,
    osim: Option<PathBuf>,
    static_opt: Option<PathBuf>,
) -> PyResult<String> {
    let implant_path = match (&implant_forces, &trial) {
        (Some(p), _) => p.clone(),
        (None, None) => genu_host::io::data::data_dir().join("gc4-jw/jw_ngait_og3_knee_forces.csv"),
        (None, Some(_)) => {
            return Err(genu_error(
                "implant_forces (a CSV) is needed with a given trial",
            ));
        }
    };
    let implant = genu_host::io::implant::read_implant_csv(&implant_path)
        .map_err(|e| fail(Some(format!("cannot read {}", implant_path.display())), &e))?;
    let job = forces_job(
        trial,
        knee,
        mass_kg,
        allow_implausible_mass,
        sex_name,
        marker_set,
        trajectory,
        side_name,
        osim,
        static_opt,
    )?;
    let run = job.run(py)?;
    let stance = &run.trial.dynamics.stance;
    let mass_kg = job.options.body_mass_kg;
    let measured = genu_host::msk::validate::implant_curves(
        &implant,
        run.trial.trial.rate_hz(),
        stance.start_s,
        stance.end_s,
    )
    .map_err(|e| {
        fail(
            Some(format!("{}: implant over stance", implant_path.display())),
            &e,
        )
    })?;
    let predicted = run
        .contact
        .stance_curves(stance)
        .map_err(|e| fail(Some(format!("{} knee", job.knee.name())), &e))?;
    let a = genu_host::msk::validate::compartments(&predicted, &measured, mass_kg)
        .map_err(|e| fail(None, &e))?;
    let mut out = serde_json::Map::new();
    for (name, x) in a.named() {
        out.insert(
            name.to_owned(),
            serde_json::json!({
                "determination": x.determination,
                "pk1_error_n": x.pk1_error_n,
                "pk1_error_pct": x.pk1_error_pct,
                "pk2_error_n": x.pk2_error_n,
                "pk2_error_pct": x.pk2_error_pct,
                "r2": x.r2,
                "rmse_bw": x.rmse_bw,
                "rmse_n": x.rmse_n,
            }),
        );
    }
    out.insert("body_mass_kg".to_owned(), mass_kg.into());
    out.insert(
        "frames_solved".to_owned(),
        run.contact.frames_solved().into(),
    );
    out.insert("frames".to_owned(), run.contact.frames.len().into());
    to_json(&out)
}

/// The instrumented implant's forces (GC4 CSV, `genu inspect`'s reader): time, medial, lateral
/// and total force (N), goniometer (degrees).
#[pyfunction]
fn implant(path: PathBuf) -> PyResult<PyTable> {
    let i = genu_host::io::implant::read_implant_csv(&path)
        .map_err(|e| fail(Some(format!("cannot read {}", path.display())), &e))?;
    let names = [
        "time_s",
        "medial_n",
        "lateral_n",
        "total_n",
        "goniometer_deg",
    ];
    let columns = vec![
        i.time_s,
        i.medial_n,
        i.lateral_n,
        i.total_n,
        i.goniometer_deg,
    ];
    Ok((names.map(str::to_owned).to_vec(), columns, None))
}

/// A device configuration (binary record, or its TOML view for `.toml`) as the JSON text of
/// its TOML view.
#[pyfunction]
fn read_device_config(path: PathBuf) -> PyResult<String> {
    let config = device_config::read::<DEFAULT_GROUPS>(&path).map_err(|e| fail(None, &e))?;
    to_json(&ConfigToml::from_config(&config, None))
}

/// Writes a device configuration given as the JSON text of its TOML view (validated first):
/// the binary record, or the TOML view for a `.toml` path.
#[pyfunction]
fn write_device_config(path: PathBuf, config_json: &str) -> PyResult<()> {
    let view: ConfigToml = serde_json::from_str(config_json).map_err(|e| {
        genu_error(format!(
            "{}: not a device configuration: {e}",
            path.display()
        ))
    })?;
    let config = view
        .to_config::<DEFAULT_GROUPS>(&path)
        .map_err(|e| fail(None, &e))?;
    write_atomically(&path, |tmp| device_config::write(tmp, &config, None))
}

/// The extension module.
#[pymodule]
fn _genu(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GenuError", m.py().get_type::<GenuError>())?;
    m.add_function(wrap_pyfunction!(data_dir, m)?)?;
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(contact, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(forces, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(implant, m)?)?;
    m.add_function(wrap_pyfunction!(read_device_config, m)?)?;
    m.add_function(wrap_pyfunction!(write_device_config, m)?)?;
    Ok(())
}
