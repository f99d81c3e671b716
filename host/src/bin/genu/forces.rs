//! `genu forces`: the knee loads of a gait trial by inverse dynamics (kinematics path (a),
//! consistent derivatives, the stance plate's filtered ground reaction, Dumas 2007 inertia,
//! Newton–Euler), as a CSV and `.sto`, and the device estimator's input stream (`--stream`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::forces::inverse_dynamics::{InverseDynamicsOptions, JW_BODY_MASS_KG};
use genu_host::forces::run_trial;
use genu_host::msk::joint_centre::Side;
use genu_host::sto::{Table, write_sto};

use crate::kinematics::{KneeChoice, SideChoice, knee_model};

/// The trial run when none is given (in the data directory).
pub const DEFAULT_TRIAL: &str = "gc4-jw/jw_ngait_og3.c3d";

/// The arguments of `genu forces`.
#[derive(Debug, clap::Args)]
pub struct ForcesArgs {
    /// The C3D trial (Grand Challenge marker set). Default: JW's `gc4-jw/jw_ngait_og3.c3d` in
    /// the data directory.
    trial: Option<PathBuf>,
    /// Body mass (kg). Default: JW's 66.7 kg (data README).
    #[arg(long, value_name = "KG", default_value_t = JW_BODY_MASS_KG, allow_negative_numbers = true)]
    mass_kg: f64,
    /// The knee joint of the kinematics.
    #[arg(long, value_enum, default_value = "lcp")]
    knee: KneeChoice,
    /// trajectory.toml for `--knee pcp`.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
    /// The leg.
    #[arg(long, value_enum, default_value = "right")]
    side: SideChoice,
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
    anyhow::ensure!(
        args.mass_kg.is_finite() && args.mass_kg > 0.0,
        "--mass-kg must be a positive number, got {}",
        args.mass_kg
    );
    let side = match args.side {
        SideChoice::Right => Side::Right,
        SideChoice::Left => Side::Left,
    };
    let knee = knee_model(args.knee, args.trajectory.as_deref())?;
    let trial_path = args
        .trial
        .clone()
        .unwrap_or_else(|| genu_host::data::data_dir().join(DEFAULT_TRIAL));
    let options = InverseDynamicsOptions {
        body_mass_kg: args.mass_kg,
        side,
        ..InverseDynamicsOptions::jw()
    };
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(0).with_style(
            indicatif::ProgressStyle::with_template("forces {bar:40} {pos}/{len} frames {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        )
    } else {
        indicatif::ProgressBar::hidden()
    };
    let run = run_trial(&trial_path, knee, &options, |done| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let d = &run.dynamics;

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

    let csv_path = dir.join(format!("{stem}_knee_loads.csv"));
    let file = std::fs::File::create(&csv_path)
        .with_context(|| format!("cannot create {}", csv_path.display()))?;
    let mut w = std::io::BufWriter::new(file);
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
        let rows = d.stream(args.stream_stance_only);
        let window = if args.stream_stance_only {
            "stance frames only"
        } else {
            "every frame of the trial (swing: no ground reaction)"
        };
        // The data directory's files are named relative to it (machine independent).
        let data_dir = genu_host::data::data_dir();
        let shown = trial_path.strip_prefix(&data_dir).map_or_else(
            |_| trial_path.display().to_string(),
            |p| format!("<data>/{}", p.display()),
        );
        let source = format!(
            "source: {shown}, {} leg, {} kg, {window}",
            match side {
                Side::Right => "right",
                Side::Left => "left",
            },
            args.mass_kg
        );
        let command = format!(
            "made by: {}",
            std::env::args().collect::<Vec<_>>().join(" ")
        );
        let conventions = "knee load of the thigh on the shank at the knee centre, tibia frame (X anterior, Y proximal, Z right), moment internal (genu_core::reduced)";
        genu_host::stream::write(stream_path, &rows, &[&source, &command, conventions])?;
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
        println!("-> {}", csv_path.display());
        println!("-> {}", sto_path.display());
        if let Some(s) = &args.stream {
            println!("-> {}", s.display());
        }
    }
    Ok(())
}
