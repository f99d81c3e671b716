//! `genu kinematics`: path (a) reference pose, multibody kinematic optimisation, joint angles,
//! stance detection; CSV, .mot and JSON outputs (stable names and keys).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use genu_host::Side;
use genu_host::io::c3d::read_c3d;
use genu_host::io::implant::read_implant_csv;
use genu_host::io::trial::DEFAULT_COP_THRESHOLD_N;
use genu_host::msk::angles::leg_angles;
use genu_host::msk::from_markers::{FromMarkersError, reference_from_markers};
use genu_host::msk::marker_set::MarkerSet;
use genu_host::msk::mko::{MkoOptions, solve_trial};
use genu_host::msk::model::{KneeModel, Model};
use genu_host::msk::opensim_coordinates;
use genu_host::msk::stance::detect_stance;
use serde::Serialize;

use crate::exit::{Exit, WithExit};
use crate::output::{self, Columns, Outputs, Time};

pub use genu_host::msk::knee_choice::KneeChoice;

/// The `--json` summary of `genu kinematics` (keys in alphabetical order; the goniometer's
/// only with `--implant-forces`).
#[derive(Debug, Clone, Serialize)]
struct KinematicsSummary {
    frames: usize,
    frames_solved: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    goniometer_r: Option<f64>,
    marker_outliers: usize,
    marker_rms_mm_mean: f64,
    max_constraint_residual: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    peak_flexion_error_deg: Option<f64>,
    stance_end_s: Option<f64>,
    stance_start_s: Option<f64>,
}

/// The arguments of `genu kinematics`.
#[derive(Debug, clap::Args)]
pub struct KinematicsArgs {
    /// The C3D trial (Grand Challenge marker set).
    trial: PathBuf,
    /// The implant CSV of the same trial: compare knee flexion with its goniometer (`GON`).
    #[arg(long, value_name = "CSV")]
    implant_forces: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
    /// Output directory (created if needed). Default: the current directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The knee joint.
    #[arg(long, value_enum, default_value = "lcp")]
    knee: KneeChoice,
    /// trajectory.toml for `--knee pcp`.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
    /// The leg.
    #[arg(long, value_enum, default_value = "right")]
    side: Side,
    /// The marker set: a built-in name (grand-challenge, cgm2, plug-in-gait) or a
    /// markers.toml. Default: the first built-in set the trial's labels fit.
    #[arg(long, value_name = "NAME|TOML")]
    marker_set: Option<PathBuf>,
    /// The OpenSim model `<stem>_ik.mot` is written for: only its coordinates among gait2392's
    /// names are written (a note names the others). Default: gait2392's names, all of them.
    #[arg(long, value_name = "OSIM")]
    osim: Option<PathBuf>,
}

/// A goniometer whose reading spans less than this over a trial is taken as absent or stuck:
/// knee flexion moves by some 60° in a gait cycle and by more in a squat, and a working
/// goniometer's noise alone exceeds 0.1°.
const GONIOMETER_MIN_SPAN_DEG: f64 = 0.1;

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// Says on stderr which markers were left out of which frames as outliers (the velocity test
/// of `genu_host::msk::mko`), at most ten of them by name.
pub fn warn_outliers(
    path: &Path,
    trial: &genu_host::io::trial::Trial,
    k: &genu_host::msk::mko::Kinematics,
) {
    let n = k.marker_outliers.len();
    if n == 0 {
        return;
    }
    let shown: Vec<String> = k
        .marker_outliers
        .iter()
        .take(10)
        .map(|&(f, m)| {
            format!(
                "{} at {:.3} s",
                k.marker_names.get(m).map_or("?", String::as_str),
                trial.frame_time_s(f)
            )
        })
        .collect();
    errln!(
        "warning: {}: {n} marker position(s) jumped faster than {} m/s and were left out of \
         their frames: {}{}",
        path.display(),
        genu_host::msk::mko::MARKER_SPEED_MAX_M_S,
        shown.join(", "),
        if n > 10 { ", …" } else { "" }
    );
}

/// The model's knee for a `--knee` choice (`--trajectory` only with `pcp`).
pub fn knee_model(choice: KneeChoice, trajectory: Option<&Path>) -> Result<KneeModel> {
    Ok(choice.knee_model(trajectory)?)
}

/// Runs `genu kinematics`.
pub fn run(args: &KinematicsArgs) -> Result<()> {
    let side = args.side;
    let knee = knee_model(args.knee, args.trajectory.as_deref()).exit(Exit::Usage)?;
    let mut outputs = Outputs::new([&args.trial]);
    for input in args
        .implant_forces
        .iter()
        .chain(&args.trajectory)
        .chain(&args.osim)
    {
        outputs.input(input);
    }
    let dir = outputs.dir(args.out.as_deref())?;
    let stem = output::stem(&args.trial);
    let csv_path = outputs.file(dir.join(format!("{stem}_kinematics.csv")))?;
    let mot_path = outputs.file(dir.join(format!("{stem}_kinematics.mot")))?;
    let ik_path = outputs.file(dir.join(format!("{stem}_ik.mot")))?;
    let osim_model = match &args.osim {
        Some(path) => Some(
            genu_host::io::osim::read(path)
                .with_context(|| format!("cannot read {}", path.display()))?,
        ),
        None => None,
    };
    let segments_path = outputs.file(dir.join(format!("{stem}_segments.csv")))?;
    let residuals_path = outputs.file(dir.join(format!("{stem}_marker_residuals.csv")))?;
    let trial =
        read_c3d(&args.trial).with_context(|| format!("cannot read {}", args.trial.display()))?;
    let set = args
        .marker_set
        .as_deref()
        .map(MarkerSet::named_or_read)
        .transpose()
        .context("--marker-set")?;
    let labels = genu_host::msk::marker_set::resolve(&trial.markers, set.as_ref(), side)
        .map_err(FromMarkersError::from)
        .with_context(|| format!("{}: no reference pose", args.trial.display()))?;
    for note in &labels.notes {
        errln!("note: {}: {note}", args.trial.display());
    }
    let (pose, _) = reference_from_markers(&trial.markers, &labels, side)
        .with_context(|| format!("{}: no reference pose", args.trial.display()))?;
    let model = Model::from_reference(&pose, knee).context("cannot build the model")?;

    let total = trial.frame_count();
    let bar = output::progress_bar(total as u64, "kinematics {bar:40} {pos}/{len} frames {eta}");
    let k = solve_trial(&model, &trial.markers, &MkoOptions::default(), |done| {
        bar.set_position(done as u64)
    })
    .with_context(|| format!("{}: kinematics failed", args.trial.display()))?;
    bar.finish_and_clear();
    warn_outliers(&args.trial, &trial, &k);

    let nan3 = [f64::NAN; 3];
    let angles: Vec<[[f64; 3]; 3]> =
        k.frames
            .iter()
            .map(|f| match leg_angles(&model, &f.q) {
                Ok(a) if f.status.is_solved() => [a.hip, a.knee, a.ankle]
                    .map(|j| [j.flexion_deg, j.adduction_deg, j.rotation_deg]),
                _ => [nan3; 3],
            })
            .collect();
    let rms = k.marker_rms_m();

    outputs.write(&csv_path, |w| {
    writeln!(
        w,
        "time_s,knee_flexion_deg,knee_adduction_deg,knee_rotation_deg,hip_flexion_deg,ankle_flexion_deg,constraint_residual,marker_rms_mm,status"
    )?;
    for (f, frame) in k.frames.iter().enumerate() {
        let [hip, knee, ankle] = angles[f];
        writeln!(
            w,
            "{:.6},{:.4},{:.4},{:.4},{:.4},{:.4},{:e},{:.3},{}",
            trial.frame_time_s(f),
            knee[0],
            knee[1],
            knee[2],
            hip[0],
            ankle[0],
            frame.constraint_residual,
            rms[f] * 1e3,
            frame.status.as_str()
        )?;
    }
    Ok(())
    })?;

    // The .mot: OpenSim-style coordinates in degrees.
    let names = [
        "hip_flexion",
        "hip_adduction",
        "hip_rotation",
        "knee_flexion",
        "knee_adduction",
        "knee_rotation",
        "ankle_flexion",
        "ankle_adduction",
        "ankle_rotation",
    ];
    let mut mot = Columns::new([("time", (0..total).map(|f| trial.frame_time_s(f)).collect())]);
    for (k, name) in names.iter().enumerate() {
        let (j, a) = (k / 3, k % 3);
        mot.push(
            format!("{name}{}", side.osim_suffix()),
            angles.iter().map(|x| x[j][a]).collect(),
        );
    }
    let title = format!("{stem} genu kinematics");
    outputs.stage(&mot_path, |tmp| {
        mot.write_sto(tmp, &title, Time::First, Some(true))
    })?;

    // The same leg as OpenSim coordinates (gait2392's names, units and signs), for its tools.
    let names = opensim_coordinates::coordinate_names(side);
    let ik: Vec<[f64; opensim_coordinates::COORDINATES]> = k
        .frames
        .iter()
        .map(|f| {
            let pelvis = model.segment_frame(&f.q, 0);
            match (pelvis, leg_angles(&model, &f.q)) {
                (Ok(p), Ok(a)) if f.status.is_solved() => opensim_coordinates::coordinates(&p, &a),
                _ => [f64::NAN; opensim_coordinates::COORDINATES],
            }
        })
        .collect();
    let mut ik_table =
        Columns::new([("time", (0..total).map(|f| trial.frame_time_s(f)).collect())]);
    let mut missing = Vec::new();
    for (c, name) in names.iter().enumerate() {
        if let Some(osim) = &osim_model
            && osim.coordinate(name).is_err()
        {
            missing.push(name.as_str());
            continue;
        }
        ik_table.push(name.clone(), ik.iter().map(|x| x[c]).collect());
    }
    if let (Some(path), false) = (&args.osim, missing.is_empty()) {
        errln!(
            "note: {}: no coordinate {}: left out of {}",
            path.display(),
            missing.join(", "),
            ik_path.display()
        );
    }
    let title = format!("{stem} genu kinematics as OpenSim coordinates");
    outputs.stage(&ik_path, |tmp| {
        ik_table.write_sto(tmp, &title, Time::First, Some(true))
    })?;

    // Segment poses (SCS origin and quaternion, lab frame) and per-marker residuals.
    outputs.write(&segments_path, |w| {
        writeln!(w, "time_s,segment,x_m,y_m,z_m,qw,qx,qy,qz")?;
        for (f, frame) in k.frames.iter().enumerate() {
            for (s, name) in ["pelvis", "thigh", "shank", "foot"].iter().enumerate() {
                if let Ok(p) = model.segment_frame(&frame.q, s) {
                    let (t, r) = (p.translation.vector, p.rotation);
                    writeln!(
                        w,
                        "{:.6},{name},{:.6},{:.6},{:.6},{:.8},{:.8},{:.8},{:.8}",
                        trial.frame_time_s(f),
                        t.x,
                        t.y,
                        t.z,
                        r.w,
                        r.i,
                        r.j,
                        r.k
                    )?;
                }
            }
        }
        Ok(())
    })?;
    outputs.write(&residuals_path, |w| {
        writeln!(
            w,
            "time_s,{}",
            k.marker_names
                .iter()
                .map(|n| format!("{n}_mm"))
                .collect::<Vec<_>>()
                .join(",")
        )?;
        for (f, r) in k.marker_residual_m.iter().enumerate() {
            let cells: Vec<String> = r.iter().map(|e| format!("{:.3}", e * 1e3)).collect();
            writeln!(w, "{:.6},{}", trial.frame_time_s(f), cells.join(","))?;
        }
        Ok(())
    })?;

    let foot: Vec<String> = labels.foot.clone();
    let foot: Vec<&str> = foot.iter().map(String::as_str).collect();
    let stance = detect_stance(&trial, &foot, DEFAULT_COP_THRESHOLD_N);
    let finite: Vec<f64> = rms.iter().copied().filter(|x| x.is_finite()).collect();
    let mut summary = KinematicsSummary {
        frames: total,
        frames_solved: k.frames_solved(),
        goniometer_r: None,
        marker_outliers: k.marker_outliers.len(),
        marker_rms_mm_mean: finite.iter().sum::<f64>() / finite.len().max(1) as f64 * 1e3,
        max_constraint_residual: k.max_constraint_residual(),
        peak_flexion_error_deg: None,
        stance_end_s: stance.map(|s| s.end_s),
        stance_start_s: stance.map(|s| s.start_s),
    };
    if let Some(path) = &args.implant_forces {
        let implant =
            read_implant_csv(path).with_context(|| format!("cannot read {}", path.display()))?;
        let (mut ours, mut gon) = (Vec::new(), Vec::new());
        for (f, a) in angles.iter().enumerate() {
            let t = trial.frame_time_s(f);
            let row = implant
                .time_s
                .iter()
                .position(|ti| (ti - t).abs() < 0.5 / trial.rate_hz());
            if let Some(row) = row
                && a[1][0].is_finite()
                && implant.goniometer_deg[row].is_finite()
            {
                ours.push(a[1][0]);
                gon.push(implant.goniometer_deg[row]);
            }
        }
        if ours.len() < 2 {
            bail!("{}: no rows at the trial's frame times", path.display());
        }
        let peak = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max);
        let low = |v: &[f64]| v.iter().copied().fold(f64::MAX, f64::min);
        let span_deg = peak(&gon) - low(&gon);
        if span_deg < GONIOMETER_MIN_SPAN_DEG {
            // An absent (all-zero) or stuck goniometer: nothing to compare with.
            errln!(
                "warning: {}: the goniometer (GON) is constant over the trial ({:.3}° span over \
                 {} rows, at {:.3}°): absent or stuck; no flexion comparison",
                path.display(),
                span_deg,
                gon.len(),
                gon[0]
            );
        } else {
            summary.goniometer_r = Some(pearson(&ours, &gon));
            summary.peak_flexion_error_deg = Some(peak(&ours) - peak(&gon));
        }
    }
    outputs.commit()?;
    if args.json {
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        errln!(
            "genu: wrote {} and the .mot, segment poses and marker residuals",
            csv_path.display()
        );
        errln!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}
