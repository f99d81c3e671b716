//! The `genu` command line: one subcommand per job. Library errors get their context here.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};

#[path = "genu/demo.rs"]
mod demo;
#[path = "genu/forces.rs"]
mod forces;
#[path = "genu/kinematics.rs"]
mod kinematics;
#[path = "genu/reduce.rs"]
mod reduce;
#[path = "genu/register.rs"]
mod register;
#[path = "genu/validate.rs"]
mod validate;

use genu_host::contact::{self, ContactConfig, ContactModel, table};
use genu_host::mesh::LengthUnit;
use genu_host::{compare, inspect, plot, pose, stl, trajectory};

/// genu: knee contact mechanics, from images to an orthosis controller.
#[derive(Debug, Parser)]
#[command(name = "genu", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The device in the loop on genu's own fixtures over a pseudo-terminal (nothing from the
    /// data directory): peak forces in body weights, link counters, a CSV and a PNG.
    Demo(demo::DemoArgs),
    /// Print a one-screen summary of a file genu reads (C3D, TRC, STO/MOT, implant CSV, STL, OSIM).
    Inspect {
        /// The file. Default: the JW gait trial `gc4-jw/jw_ngait_og3.c3d` in the data directory.
        file: Option<PathBuf>,
        /// Print one JSON object (keys carry their units) instead of text.
        #[arg(long)]
        json: bool,
        /// Body mass in kilograms, to give implant forces in body weights.
        #[arg(long, value_name = "KG", allow_negative_numbers = true)]
        mass_kg: Option<f64>,
    },
    /// Medial and lateral contact points of posed femur and tibia surfaces, frame by frame
    /// (weighted centre of proximity), into a CSV.
    Contact(ContactArgs),
    /// Fit cubics of flexion to a contact CSV and write the trajectory file.
    Fit {
        /// Contact CSV written by `genu contact`.
        csv: PathBuf,
        /// The trajectory.toml to write.
        #[arg(long, value_name = "TOML")]
        out: PathBuf,
        /// Print the fit's residuals and range as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Solve the device estimator's QPs of a sample stream with the core (f32 and f64) and
    /// clarabel side by side: times per solve, contact-force error, iterations.
    BenchQp {
        /// Sample stream CSV (time_s, flexion_rad, force_{x,y,z}_n, moment_{x,y,z}_nm; tibia
        /// frame).
        #[arg(long, value_name = "STREAM.csv")]
        input: PathBuf,
        /// Device configuration: the binary record, or its TOML view (`.toml`).
        #[arg(long, value_name = "CONFIG")]
        config: PathBuf,
        /// Passes over the sequence per solver; the first is a warm-up, not timed.
        #[arg(long, default_value_t = genu_host::bench_qp::DEFAULT_REPETITIONS)]
        repetitions: usize,
        /// Print one JSON object (stable keys) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Replay a sample stream to a device (a serial port, or the firmware loop on a
    /// pseudo-terminal), collect its estimates and compare them with the estimator run
    /// in-process.
    Stream(StreamArgs),
    /// Run genu's firmware loop (the default estimator) on stdin/stdout in simulated time, one
    /// tick per sample, until stdin ends: a device for `genu stream --port 'stdio:genu device'`.
    Device {
        /// Tick rate (100–1000 Hz).
        #[arg(long, default_value_t = 1000)]
        tick_hz: u32,
    },
    /// Compare two conditions of the same knee (two contact CSVs, B against A), posture by
    /// posture: contact-point shifts and change of minimum distance.
    Compare {
        /// Condition A (e.g. without the orthosis).
        a: PathBuf,
        /// Condition B (e.g. with the orthosis).
        b: PathBuf,
        /// Also write the table as CSV.
        #[arg(long, value_name = "CSV")]
        out: Option<PathBuf>,
    },
    /// Multibody kinematic optimisation of a C3D trial's leg (markers alone, path (a)): joint
    /// angles, residuals and segment poses as CSV and .mot.
    Kinematics(kinematics::KinematicsArgs),
    /// Fit the device's reduced knee model from gait2392 on a trial's subject and write the
    /// device configuration (trajectory, reduced model, limits).
    Reduce(reduce::ReduceArgs),
    /// Medial and lateral knee contact forces of a gait trial over stance (default: JW og3) by
    /// static optimisation: CSV and .sto, the inverse-dynamics knee loads and the device
    /// estimator's input stream (`--stream`).
    Forces(forces::ForcesArgs),
    /// Contact forces of a trial for several knee models against the instrumented implant's
    /// measured forces: RMSE, R², peak errors, plots, CSV and .sto (`--json`: one object per
    /// model).
    Validate(validate::ValidateArgs),
    /// Register femur and tibia models onto biplane (EOS) or fluoroscopy views of each posture
    /// (masks or contours) and write the pose CSV `genu contact` reads; optionally the contact
    /// points and their fit too (`squat.toml`).
    Register(register::RegisterArgs),
    /// The registration error study on synthetic EOS views of the shared meshes: pose and
    /// contact-point RMSE per condition (table, plot, every trial).
    RegisterStudy(register::StudyArgs),
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("genu: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Inspect {
            file,
            json,
            mass_kg,
        } => {
            let file =
                file.unwrap_or_else(|| genu_host::data::data_dir().join(inspect::DEFAULT_TRIAL));
            if let Some(mass) = mass_kg {
                anyhow::ensure!(
                    mass.is_finite() && mass > 0.0,
                    "--mass-kg must be a positive number, got {mass}"
                );
            }
            let summary = inspect::inspect(&file, mass_kg)
                .with_context(|| format!("cannot inspect {}", file.display()))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                print!("{summary}");
            }
            Ok(())
        }
        Command::Contact(args) => run_contact(&args),
        Command::Kinematics(args) => kinematics::run(&args),
        Command::Reduce(args) => reduce::run(&args),
        Command::Forces(args) => forces::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Register(args) => register::run(&args),
        Command::RegisterStudy(args) => register::run_study(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Fit { csv, out, json } => run_fit(&csv, &out, json),
        Command::BenchQp {
            input,
            config,
            repetitions,
            json,
        } => run_bench_qp(&input, &config, repetitions, json),
        Command::Stream(args) => run_stream(&args),
        Command::Device { tick_hz } => {
            let options = genu_host::link::DeviceOptions::simulated(tick_hz);
            genu_host::link::run_stdio_device::<genu_core::estimator::DefaultEstimator>(options)
                .context("cannot start the firmware loop")?;
            Ok(())
        }
        Command::Compare { a, b, out } => {
            let comparison = compare::compare_files(&a, &b).context("cannot compare")?;
            print!("{comparison}");
            if let Some(out) = out {
                let file = std::fs::File::create(&out)
                    .with_context(|| format!("cannot create {}", out.display()))?;
                let mut w = std::io::BufWriter::new(file);
                comparison
                    .write_csv(&mut w)
                    .and_then(|()| std::io::Write::flush(&mut w))
                    .with_context(|| format!("cannot write {}", out.display()))?;
            }
            Ok(())
        }
    }
}

/// The arguments of `genu stream`.
#[derive(Debug, clap::Args)]
struct StreamArgs {
    /// The device: a serial port path; `pty` to run genu's firmware loop (the estimator of
    /// the configuration) on a pseudo-terminal; or `stdio:COMMAND`, a process (run by `sh -c`)
    /// that speaks the protocol on its stdin/stdout, e.g. `stdio:genu device` or the QEMU
    /// firmware (`stdio:firmware-sim/qemu/qemu.sh ELF`).
    #[arg(long, value_name = "PATH|pty|stdio:COMMAND")]
    port: String,
    /// Baud rate of a serial port (ignored for `pty`).
    #[arg(long, default_value_t = 921_600)]
    baud: u32,
    /// Send each sample at its time, and run the pty device on the real clock; without it the
    /// stream goes as fast as the device answers, in simulated time.
    #[arg(long)]
    realtime: bool,
    /// Sample stream CSV (time_s, flexion_rad, force_{x,y,z}_n, moment_{x,y,z}_nm; tibia frame),
    /// 100–1000 Hz.
    #[arg(long, value_name = "STREAM.csv")]
    input: PathBuf,
    /// Device configuration: the binary record, or its TOML view (`.toml`).
    #[arg(long, value_name = "CONFIG")]
    config: PathBuf,
    /// Write the estimates (one row per estimate received) to this CSV.
    #[arg(long, value_name = "CSV")]
    out: Option<PathBuf>,
    /// Print one JSON object (stable keys) instead of text.
    #[arg(long)]
    json: bool,
}

/// `genu stream`: upload, replay, compare; a progress bar while it runs.
fn run_stream(args: &StreamArgs) -> anyhow::Result<()> {
    use genu_core::estimator::{DEFAULT_GROUPS, DEFAULT_VARIABLES};
    use genu_host::link::{self, Session, StreamOptions, replay};

    let samples = genu_host::stream::read(&args.input)?;
    let config = genu_host::device_config::read::<DEFAULT_GROUPS>(&args.config)?;
    let rate_hz = replay::stream_rate_hz(&samples)
        .with_context(|| format!("cannot stream {}", args.input.display()))?;
    let bar = indicatif::ProgressBar::new(samples.len() as u64).with_style(
        indicatif::ProgressStyle::with_template("stream {bar:40} {pos}/{len} samples {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let options = StreamOptions {
        realtime: args.realtime,
        ..StreamOptions::default()
    };
    let job = StreamJob {
        args,
        config: &config,
        samples: &samples,
        options: &options,
        bar: &bar,
    };
    let (record, host_crc_errors) =
        if let Some(command) = args.port.strip_prefix(link::STDIO_PREFIX) {
            let (process, tx, rx) = link::DeviceProcess::spawn(command)?;
            let mut session = Session::new(tx, rx);
            let record = job.run(&mut session);
            session.tx_mut().close();
            let status = process.finish(std::time::Duration::from_secs(10))?;
            let crc = session.counters().crc_errors;
            drop(session);
            let record = record?;
            anyhow::ensure!(
                status.success(),
                "device command `{command}` ended with {status}"
            );
            (record, crc)
        } else {
            stream_serial(&job, rate_hz)?
        };
    bar.finish_and_clear();
    let diff = replay::max_abs_diff_vs_in_process::<DEFAULT_GROUPS, DEFAULT_VARIABLES>(
        &config, &samples, &record,
    )?;
    let summary = replay::summarize(&record, host_crc_errors, diff);
    if let Some(out) = &args.out {
        replay::write_csv(out, &samples, &record)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("{summary}");
        if let Some(out) = &args.out {
            println!("-> {}", out.display());
        }
    }
    Ok(())
}

/// What `genu stream` replays, over whichever session.
struct StreamJob<'a> {
    args: &'a StreamArgs,
    config: &'a genu_core::config::DeviceConfig<{ genu_core::estimator::DEFAULT_GROUPS }>,
    samples: &'a [genu_host::stream::StreamSample],
    options: &'a genu_host::link::StreamOptions,
    bar: &'a indicatif::ProgressBar,
}

impl StreamJob<'_> {
    fn run<W: genu_host::link::FrameSink>(
        &self,
        session: &mut genu_host::link::Session<W>,
    ) -> anyhow::Result<genu_host::link::StreamRecord> {
        let (args, bar) = (self.args, self.bar);
        genu_host::link::replay::replay(
            session,
            self.config,
            self.samples,
            self.options,
            &mut |n| bar.set_position(n),
        )
        .with_context(|| format!("streaming {} to {}", args.input.display(), args.port))
    }
}

/// `genu stream` on a serial port or a pty (the firmware loop in a thread).
fn stream_serial(
    job: &StreamJob<'_>,
    rate_hz: u32,
) -> anyhow::Result<(genu_host::link::StreamRecord, u64)> {
    use genu_core::estimator::DefaultEstimator;
    use genu_host::link::{self, DeviceOptions, Session};
    let args = job.args;
    let (host, device) = if args.port == "pty" {
        let (host, device_end) = link::open_pty()?;
        let options = DeviceOptions {
            loop_config: genu_firmware_sim::LoopConfig::new(
                rate_hz,
                link::device::HOST_CYCLES_PER_US,
            ),
            realtime: args.realtime,
        };
        let handle = link::spawn_device::<DefaultEstimator, _>(device_end, options)
            .context("cannot start the firmware loop")?;
        (host, Some(handle))
    } else {
        let port = serialport::new(&args.port, args.baud)
            .timeout(std::time::Duration::from_millis(100))
            .open_native()
            .map_err(|source| link::LinkError::Open {
                path: PathBuf::from(&args.port),
                source,
            })?;
        (port, None)
    };
    let tx = host.try_clone_native().map_err(link::LinkError::Pty)?;
    let mut session = Session::new(tx, host);
    let record = job.run(&mut session)?;
    let crc = session.counters().crc_errors;
    drop(session);
    if let Some(handle) = device {
        handle.stop();
    }
    Ok((record, crc))
}

/// The arguments of `genu contact`.
#[derive(Debug, clap::Args)]
struct ContactArgs {
    /// Femur (or femoral component) surface, STL in metres, in its own frame.
    #[arg(long, value_name = "STL")]
    femur: PathBuf,
    /// Tibia (or tibial insert) surface, STL in metres, in its own frame.
    #[arg(long, value_name = "STL")]
    tibia: PathBuf,
    /// Poses: Grand Challenge fluoroscopy .sto, OpenSim coordinates .sto/.mot (with
    /// --joint-model) or a genu pose CSV.
    #[arg(long, value_name = "FILE")]
    poses: PathBuf,
    /// The .osim model whose knee joint turns OpenSim coordinates into poses.
    #[arg(long, value_name = "OSIM")]
    joint_model: Option<PathBuf>,
    /// The contact CSV to write (one row per frame, mm).
    #[arg(long, value_name = "CSV")]
    out: PathBuf,
    /// contact.toml with the method's choices (default: the documented defaults).
    #[arg(long, value_name = "TOML")]
    config: Option<PathBuf>,
    /// Print one JSON object per compartment (stable keys) instead of text.
    #[arg(long)]
    json: bool,
    /// Also draw the contact paths on the plateau outline (.png or .svg).
    #[arg(long, value_name = "PNG|SVG")]
    plot: Option<PathBuf>,
}

fn run_contact(args: &ContactArgs) -> anyhow::Result<()> {
    let config = match &args.config {
        Some(path) => ContactConfig::read(path)?,
        None => ContactConfig::default(),
    };
    let read_mesh = |path: &Path| {
        stl::read_mesh(path, LengthUnit::Metre)
            .with_context(|| format!("cannot read {}", path.display()))
    };
    let femur = read_mesh(&args.femur)?;
    let tibia = read_mesh(&args.tibia)?;
    let poses = pose::read_poses(&args.poses, args.joint_model.as_deref())
        .with_context(|| format!("cannot read poses from {}", args.poses.display()))?;
    // Everything in genu's frames (X anterior, Y proximal, Z lateral) from here on.
    let (femur, tibia, poses) = contact::in_genu_frames(&femur, &tibia, &poses);
    let model = ContactModel::new(&femur, &tibia, &config).with_context(|| {
        format!(
            "femur {}, tibia {}",
            args.femur.display(),
            args.tibia.display()
        )
    })?;

    let total = poses.frames.len();
    let bar = indicatif::ProgressBar::new(total as u64).with_style(
        indicatif::ProgressStyle::with_template("contact {bar:40} {pos}/{len} frames {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut frames = Vec::with_capacity(total);
    let mut failed = 0usize;
    for (i, p) in poses.frames.iter().enumerate() {
        match model.frame(p) {
            Ok(f) => frames.push(f),
            Err(err) => {
                failed += 1;
                bar.suspend(|| {
                    eprintln!(
                        "genu: pose {} of {total} (label {:?}) skipped: {err}",
                        i + 1,
                        p.label
                    );
                });
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();

    table::write_csv_file(&args.out, &frames)?;
    if let Some(path) = &args.plot {
        let outline = plot::plateau_outline(&tibia, &nalgebra::Isometry3::identity());
        let title = format!("{} on {}", file_name(&args.poses), file_name(&args.tibia));
        plot::contact_paths(&frames, &outline, &title, path)
            .with_context(|| format!("cannot draw {}", path.display()))?;
    }
    if let Some(summary) = table::summarise(&frames) {
        if args.json {
            println!("{}", serde_json::to_string_pretty(&summary)?);
        } else {
            println!("{} frames -> {}", frames.len(), args.out.display());
            for (name, s) in [("medial", summary.medial), ("lateral", summary.lateral)] {
                println!(
                    "{name:<8} min distance {:.2}..{:.2} mm, z {:.1}..{:.1} mm, AP excursion {:.1} mm",
                    s.min_distance_mm_min,
                    s.min_distance_mm_max,
                    s.z_mm_min,
                    s.z_mm_max,
                    s.ap_excursion_mm
                );
            }
        }
    }
    anyhow::ensure!(
        failed == 0,
        "{failed} of {total} frames failed and were left out of {}",
        args.out.display()
    );
    Ok(())
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

fn run_fit(csv: &Path, out: &Path, json: bool) -> anyhow::Result<()> {
    let frames = table::read_csv(csv)?;
    let fit = trajectory::fit(&frames).with_context(|| format!("cannot fit {}", csv.display()))?;
    let file = trajectory::TrajectoryFile::from_fit(&fit, &csv.display().to_string());
    trajectory::write_toml(out, &file)?;
    let report = fit.report();
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
        println!("-> {}", out.display());
    }
    Ok(())
}

/// `genu bench-qp`: the summary on stdout, notes on stderr, a spinner while it runs.
fn run_bench_qp(input: &Path, config: &Path, repetitions: usize, json: bool) -> anyhow::Result<()> {
    let bar = indicatif::ProgressBar::new(3 * repetitions as u64).with_style(
        indicatif::ProgressStyle::with_template("bench-qp {bar:40} {pos}/{len} passes {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let (summary, notes, seq) =
        genu_host::bench_qp::run_files(input, config, repetitions, |label| {
            bar.set_message(label.to_owned());
            bar.inc(1);
        })
        .with_context(|| format!("bench-qp on {}", input.display()))?;
    bar.finish_and_clear();
    if seq.rejected > 0 {
        eprintln!(
            "genu: {} sample(s) of {} rejected by the estimator and left out",
            seq.rejected,
            input.display()
        );
    }
    let unsolved = [
        ("core f32", notes.core_f32_unsolved),
        ("core f64", notes.core_f64_unsolved),
        ("clarabel", notes.clarabel_unsolved),
    ];
    for (who, count) in unsolved {
        if count > 0 {
            eprintln!(
                "genu: {who} did not solve {count} of {} QPs",
                summary.samples
            );
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("{summary}");
    }
    Ok(())
}
