//! `genu forces`: the medial and lateral knee contact forces of a gait trial over stance by
//! static optimisation (`genu_host::msk::forces::contact`: kinematics path (a), consistent
//! derivatives, the stance plate's filtered ground reaction, Dumas 2007 inertia, gait2392
//! muscles, clarabel), as `<stem>_forces.csv` / `.sto` (names fixed by issue 5) and the muscle
//! forces as `<stem>_muscle_forces.sto`; the knee loads of the inverse dynamics
//! (`<stem>_knee_loads.csv` / `.sto`) and the device estimator's input stream (`--stream`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::Side;
use genu_host::io::implant::body_weight_n;
use genu_host::io::sto::{Table, write_sto};
use genu_host::msk::forces::contact::{self, ForcesRun};
use genu_host::msk::forces::inverse_dynamics::{InverseDynamicsOptions, JW_BODY_MASS_KG};
use genu_host::msk::static_opt::StaticOptConfig;

use crate::kinematics::{KneeChoice, knee_model};

/// The trial run when none is given (in the data directory).
pub const DEFAULT_TRIAL: &str = "gc4-jw/jw_ngait_og3.c3d";

/// The muscle model used when none is given (in the data directory).
pub const DEFAULT_OSIM: &str = "gait2392/gait2392_thelen2003muscle.osim";

/// The columns of `<stem>_forces.csv` (issue 5; keep them stable).
pub const FORCES_COLUMNS: [&str; 12] = [
    "time_s",
    "stance_pct",
    "medial_n",
    "lateral_n",
    "total_n",
    "medial_bw",
    "lateral_bw",
    "total_bw",
    "mr",
    "kam_nm",
    "kfm_nm",
    "status",
];

/// The model and solver arguments shared by `genu forces` and `genu validate`.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Body mass (kg). Default: JW's 66.7 kg (data README).
    #[arg(long, value_name = "KG", default_value_t = JW_BODY_MASS_KG, allow_negative_numbers = true)]
    pub mass_kg: f64,
    /// trajectory.toml for `--knee pcp`.
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    /// The leg.
    #[arg(long, value_enum, default_value = "right")]
    pub side: Side,
    /// The OpenSim model of the muscles (gait2392). Default: the data directory's.
    #[arg(long, value_name = "OSIM")]
    pub osim: Option<PathBuf>,
    /// Static-optimisation settings (TOML: objective, upper-bound, [weights]). Default:
    /// Moissenet et al. 2014, condition 2.
    #[arg(long, value_name = "TOML")]
    pub static_opt: Option<PathBuf>,
}

impl ModelArgs {
    /// The leg.
    pub fn side(&self) -> Side {
        self.side
    }

    /// The inverse-dynamics options (JW's, with this mass and leg).
    pub fn options(&self) -> Result<InverseDynamicsOptions> {
        anyhow::ensure!(
            self.mass_kg.is_finite() && self.mass_kg > 0.0,
            "--mass-kg must be a positive number, got {}",
            self.mass_kg
        );
        Ok(InverseDynamicsOptions {
            body_mass_kg: self.mass_kg,
            side: self.side(),
            ..InverseDynamicsOptions::jw()
        })
    }

    /// The static-optimisation settings.
    pub fn static_opt(&self) -> Result<StaticOptConfig> {
        match &self.static_opt {
            Some(p) => Ok(StaticOptConfig::read(p)?),
            None => Ok(StaticOptConfig::default()),
        }
    }

    /// The muscle model.
    pub fn osim(&self) -> Result<genu_host::io::osim::Model> {
        let path = self
            .osim
            .clone()
            .unwrap_or_else(|| genu_host::io::data::data_dir().join(DEFAULT_OSIM));
        genu_host::io::osim::read(&path)
            .with_context(|| format!("cannot read the muscle model {}", path.display()))
    }
}

/// Runs the whole pipeline for one knee with a progress bar (hidden off a terminal); the
/// muscles left out and the failed frames are reported on stderr.
pub fn run_pipeline(
    trial: &std::path::Path,
    knee: KneeChoice,
    model: &ModelArgs,
    osim: &genu_host::io::osim::Model,
) -> Result<ForcesRun> {
    let knee_model = knee_model(knee, model.trajectory.as_deref())?;
    let options = model.options()?;
    let config = model.static_opt()?;
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(0).with_style(
            indicatif::ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} frames {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        )
    } else {
        indicatif::ProgressBar::hidden()
    };
    let name = knee.name();
    bar.set_message(format!("{name} kinematics"));
    let mut stage = 0;
    let run = contact::run(trial, knee_model, osim, &options, config, |s, done| {
        if s != stage {
            stage = s;
            bar.set_message(format!("{name} static optimisation"));
            bar.set_length(0);
        }
        bar.set_length(bar.length().unwrap_or(0).max(done as u64));
        bar.set_position(done as u64);
    })
    .with_context(|| format!("{name} knee"))?;
    bar.finish_and_clear();
    for m in &run.leg.skipped {
        eprintln!("warning: {name}: left out of the model: {m}");
    }
    for f in &run.contact.frames {
        if let Err(e) = &f.outcome {
            eprintln!("warning: {name}: {}: {e}", trial.display());
        }
    }
    Ok(run)
}

/// Writes `<stem><suffix>_forces.csv` and `.sto` (one row per stance frame, failed frames with
/// NaN forces and their status) and `<stem><suffix>_muscle_forces.sto`; returns the paths.
pub fn write_forces(
    dir: &std::path::Path,
    stem: &str,
    run: &ForcesRun,
    mass_kg: f64,
) -> Result<[PathBuf; 3]> {
    let bw = body_weight_n(mass_kg);
    let frames = &run.contact.frames;
    let mut columns: Vec<Vec<f64>> =
        vec![Vec::with_capacity(frames.len()); FORCES_COLUMNS.len() - 1];
    let mut status = Vec::with_capacity(frames.len());
    let nan = f64::NAN;
    for f in frames {
        let loads = &run.trial.dynamics.frames[f.frame].loads;
        let (m, l, t, mr, st) = match &f.outcome {
            Ok(s) => (s.medial_n, s.lateral_n, s.total_n(), s.mr(), "solved"),
            Err(e) => (nan, nan, nan, nan, e.status()),
        };
        let row = [
            f.time_s,
            f.stance_pct,
            m,
            l,
            t,
            m / bw,
            l / bw,
            t / bw,
            mr,
            loads.kam_nm,
            loads.kfm_nm,
        ];
        for (c, v) in columns.iter_mut().zip(row) {
            c.push(v);
        }
        status.push(st);
    }
    let csv_path = dir.join(format!("{stem}_forces.csv"));
    let mut w = create(&csv_path)?;
    writeln!(w, "{}", FORCES_COLUMNS.join(","))?;
    for (i, st) in status.iter().enumerate() {
        let cells: Vec<String> = columns.iter().map(|c| format!("{:.6}", c[i])).collect();
        writeln!(w, "{},{st}", cells.join(","))?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", csv_path.display()))?;

    // The .sto: numbers only, so the status is a code (1 solved, 0 failed).
    let sto_path = dir.join(format!("{stem}_forces.sto"));
    let mut labels: Vec<String> = std::iter::once("time".to_owned())
        .chain(
            FORCES_COLUMNS[1..FORCES_COLUMNS.len() - 1]
                .iter()
                .map(|s| (*s).to_owned()),
        )
        .collect();
    labels.push("solved".to_owned());
    let mut sto_columns = columns.clone();
    sto_columns.push(
        frames
            .iter()
            .map(|f| if f.outcome.is_ok() { 1.0 } else { 0.0 })
            .collect(),
    );
    let table = Table::new(
        format!("{stem} knee contact forces (genu forces)"),
        labels,
        sto_columns,
    )?;
    write_sto(&sto_path, &table).with_context(|| format!("cannot write {}", sto_path.display()))?;

    let muscles_path = dir.join(format!("{stem}_muscle_forces.sto"));
    let mut labels = vec!["time".to_owned()];
    labels.extend(run.contact.muscles.iter().cloned());
    let mut m_columns = vec![columns[0].clone()];
    for j in 0..run.contact.muscles.len() {
        m_columns.push(
            frames
                .iter()
                .map(|f| f.outcome.as_ref().map_or(nan, |s| s.muscle_forces_n[j]))
                .collect(),
        );
    }
    let table = Table::new(
        format!("{stem} muscle forces, N (genu forces)"),
        labels,
        m_columns,
    )?;
    write_sto(&muscles_path, &table)
        .with_context(|| format!("cannot write {}", muscles_path.display()))?;
    Ok([csv_path, sto_path, muscles_path])
}

/// The JSON summary of a run's contact forces: frames, solved, residual, peaks (N and BW).
pub fn contact_summary(run: &ForcesRun, mass_kg: f64) -> serde_json::Value {
    let c = &run.contact;
    let bw = body_weight_n(mass_kg);
    let peaks = c
        .stance_curves(&run.trial.dynamics.stance)
        .ok()
        .map(|curves| {
            let mut o = serde_json::Map::new();
            for (name, curve) in ["medial", "lateral", "total"].iter().zip(&curves) {
                let p = curve.peaks();
                o.insert(
                    (*name).to_owned(),
                    serde_json::json!({
                        "pk1_n": p.pk1, "pk1_bw": p.pk1 / bw, "pk1_pct": p.pk1_pct,
                        "pk2_n": p.pk2, "pk2_bw": p.pk2 / bw, "pk2_pct": p.pk2_pct,
                        "impulse_n_s": curve.impulse(),
                    }),
                );
            }
            serde_json::Value::Object(o)
        });
    serde_json::json!({
        "frames": c.frames.len(),
        "frames_solved": c.frames_solved(),
        "max_equilibrium_residual": c.max_equilibrium_residual(),
        "peaks": peaks,
        "muscles": c.muscles.len(),
        "skipped_muscles": run.leg.skipped.iter().map(ToString::to_string).collect::<Vec<_>>(),
        "failed_frames": c.frames.iter().filter_map(|f| f.outcome.as_ref().err().map(|e| serde_json::json!({"frame": f.frame, "status": e.status(), "error": e.to_string()}))).collect::<Vec<_>>(),
    })
}

/// The arguments of `genu forces`.
#[derive(Debug, clap::Args)]
pub struct ForcesArgs {
    /// The C3D trial (Grand Challenge marker set). Default: JW's `gc4-jw/jw_ngait_og3.c3d` in
    /// the data directory.
    trial: Option<PathBuf>,
    /// The knee joint.
    #[arg(long, value_enum, default_value = "lcp")]
    knee: KneeChoice,
    #[command(flatten)]
    model: ModelArgs,
    /// Also write the estimator's input stream (time, flexion, knee load in the tibia frame).
    #[arg(long, value_name = "STREAM.csv")]
    stream: Option<PathBuf>,
    /// Only the stance frames in the stream (default: the whole trial; in swing the load is
    /// the shank and foot's weight and inertia).
    #[arg(long)]
    stream_stance_only: bool,
    /// Output directory (created if needed). Default: the current directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

/// Runs `genu forces`.
pub fn run(args: &ForcesArgs) -> Result<()> {
    let side = args.model.side();
    let trial_path = args
        .trial
        .clone()
        .unwrap_or_else(|| genu_host::io::data::data_dir().join(DEFAULT_TRIAL));
    let osim = args.model.osim()?;
    let forces = run_pipeline(&trial_path, args.knee, &args.model, &osim)?;
    let run = &forces.trial;
    let d = &run.dynamics;
    let mass_kg = args.model.mass_kg;

    let dir = args.out.clone().unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stem = trial_path
        .file_stem()
        .map_or("trial".into(), |s| s.to_string_lossy().into_owned());
    let span = (d.stance.end_s - d.stance.start_s).max(f64::MIN_POSITIVE);
    let stance_pct = |t: f64, in_stance: bool| {
        if in_stance {
            (t - d.stance.start_s) / span * 100.0
        } else {
            f64::NAN
        }
    };

    let forces_paths = write_forces(&dir, &stem, &forces, mass_kg)?;
    let csv_path = dir.join(format!("{stem}_knee_loads.csv"));
    let mut w = create(&csv_path)?;
    writeln!(
        w,
        "time_s,stance_pct,knee_flexion_deg,force_x_n,force_y_n,force_z_n,kam_nm,kfm_nm,rotation_nm"
    )?;
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); 9];
    for f in &d.frames {
        let l = &f.loads;
        let row = [
            f.time_s,
            stance_pct(f.time_s, f.in_stance),
            f.flexion_rad.to_degrees(),
            l.force_tibia_n.x,
            l.force_tibia_n.y,
            l.force_tibia_n.z,
            l.kam_nm,
            l.kfm_nm,
            l.rotation_nm,
        ];
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.6}")).collect();
        writeln!(w, "{}", cells.join(","))?;
        for (c, v) in columns.iter_mut().zip(row) {
            c.push(v);
        }
    }
    w.flush()
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
    let sto_path = dir.join(format!("{stem}_knee_loads.sto"));
    let labels = [
        "time",
        "stance_pct",
        "knee_flexion_deg",
        "force_x_n",
        "force_y_n",
        "force_z_n",
        "kam_nm",
        "kfm_nm",
        "rotation_nm",
    ];
    let mut table = Table::new(
        format!("{stem} knee loads (genu forces)"),
        labels.iter().map(|s| (*s).to_owned()).collect(),
        columns,
    )?;
    table.set_in_degrees(true);
    write_sto(&sto_path, &table).with_context(|| format!("cannot write {}", sto_path.display()))?;

    if let Some(stream_path) = &args.stream {
        let rows = genu_host::device::stream::from_inverse_dynamics(d, args.stream_stance_only);
        let window = if args.stream_stance_only {
            "stance frames only"
        } else {
            "every frame of the trial (swing: no ground reaction)"
        };
        // The data directory's files are named relative to it (machine independent).
        let data_dir = genu_host::io::data::data_dir();
        let shown = trial_path.strip_prefix(&data_dir).map_or_else(
            |_| trial_path.display().to_string(),
            |p| format!("<data>/{}", p.display()),
        );
        let source = format!(
            "source: {shown}, {} leg, {} kg, {window}",
            side.name(),
            mass_kg
        );
        let command = format!(
            "made by: {}",
            std::env::args().collect::<Vec<_>>().join(" ")
        );
        let conventions = "knee load of the thigh on the shank at the knee centre, tibia frame (X anterior, Y proximal, Z right), moment internal (genu_core::reduced)";
        genu_host::device::stream::write(stream_path, &rows, &[&source, &command, conventions])?;
    }

    let max = |f: fn(&genu_host::msk::newton_euler::KneeLoads) -> f64| {
        d.stance_frames()
            .map(|k| f(&k.loads))
            .fold(f64::NAN, f64::max)
    };
    let summary = serde_json::json!({
        "frames": d.frames.len(),
        "stance_frames": d.stance_frames().count(),
        "stance_start_s": d.stance.start_s,
        "stance_end_s": d.stance.end_s,
        "stance_plate": d.stance.plate + 1,
        "kam_nm_max": max(|l| l.kam_nm),
        "kfm_nm_max": max(|l| l.kfm_nm),
        "axial_force_n_max": max(|l| -l.force_tibia_n.y),
        "knee": args.knee.name(),
        "contact": contact_summary(&forces, mass_kg),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{} frames, stance {:.3}-{:.3} s on plate {} ({} frames)",
            d.frames.len(),
            d.stance.start_s,
            d.stance.end_s,
            d.stance.plate + 1,
            d.stance_frames().count()
        );
        println!(
            "stance maxima: KAM {:.1} N·m, KFM {:.1} N·m, axial force {:.0} N",
            summary["kam_nm_max"].as_f64().unwrap_or(f64::NAN),
            summary["kfm_nm_max"].as_f64().unwrap_or(f64::NAN),
            summary["axial_force_n_max"].as_f64().unwrap_or(f64::NAN)
        );
        let c = &summary["contact"];
        println!(
            "{} knee: {}/{} stance frames solved, max equilibrium residual {:.1e} N",
            args.knee.name(),
            c["frames_solved"],
            c["frames"],
            c["max_equilibrium_residual"].as_f64().unwrap_or(f64::NAN)
        );
        for name in ["medial", "lateral", "total"] {
            let p = &c["peaks"][name];
            println!(
                "{name:>7}: pk1 {:.2} BW at {}%, pk2 {:.2} BW at {}%",
                p["pk1_bw"].as_f64().unwrap_or(f64::NAN),
                p["pk1_pct"],
                p["pk2_bw"].as_f64().unwrap_or(f64::NAN),
                p["pk2_pct"]
            );
        }
        for p in &forces_paths {
            println!("-> {}", p.display());
        }
        println!("-> {}", csv_path.display());
        println!("-> {}", sto_path.display());
        if let Some(s) = &args.stream {
            println!("-> {}", s.display());
        }
    }
    Ok(())
}

fn create(path: &std::path::Path) -> Result<std::io::BufWriter<std::fs::File>> {
    Ok(std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?,
    ))
}
