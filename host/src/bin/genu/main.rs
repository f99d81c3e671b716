//! The `genu` command line: one subcommand per job, one file per subcommand, and [`output`]
//! for what they all write. Library errors get their context here, and their exit code
//! ([`exit`]).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[macro_use]
mod console;

mod bench_qp;
mod compare;
mod contact;
mod demo;
mod device;
mod exit;
mod fit;
mod forces;
mod inspect;
mod kinematics;
mod mass;
mod orthosis_report;
mod output;
mod reduce;
mod register;
mod register_study;
mod stream;
mod study;
mod validate;

/// genu: knee contact mechanics, from images to an orthosis controller.
#[derive(Debug, Parser)]
#[command(name = "genu", version, about, propagate_version = true)]
struct Cli {
    /// The data directory (trials, meshes and models recorded by others). Default: the first
    /// `shared/data` in the working directory or above it (`./shared/data`, `../shared/data`, …).
    #[arg(long, global = true, value_name = "DIR", env = genu_host::io::data::DATA_ENV)]
    data: Option<std::path::PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The device in the loop on genu's own fixtures over a pseudo-terminal (nothing from the
    /// data directory): peak forces in body weights, link counters, a CSV and a PNG.
    Demo(demo::DemoArgs),
    /// Print a one-screen summary of a file genu reads (C3D, TRC, STO/MOT, implant CSV, STL, OSIM).
    Inspect(inspect::InspectArgs),
    /// Medial and lateral contact points of posed femur and tibia surfaces, frame by frame
    /// (weighted centre of proximity), into a CSV.
    Contact(contact::ContactArgs),
    /// Fit cubics of flexion to a contact CSV and write the trajectory file.
    Fit(fit::FitArgs),
    /// Solve the device estimator's QPs of a sample stream with the core (f32 and f64) and
    /// clarabel side by side: times per solve, contact-force error, iterations.
    BenchQp(bench_qp::BenchQpArgs),
    /// Replay a sample stream to a device (a serial port, or the firmware loop on a
    /// pseudo-terminal), collect its estimates and compare them with the estimator run
    /// in-process.
    Stream(stream::StreamArgs),
    /// Run genu's firmware loop (the default estimator) on stdin/stdout in simulated time, one
    /// tick per sample, until stdin ends: a device for `genu stream --port 'stdio:genu device'`.
    Device(device::DeviceArgs),
    /// Compare two conditions of the same knee (two contact CSVs, B against A), posture by
    /// posture: contact-point shifts and change of minimum distance.
    Compare(compare::CompareArgs),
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
    /// One trial with and without an unloader brace (brace.toml): report.md with the peak
    /// changes (N, BW), medial ratio and KAM, figures (PNG and SVG), both runs' forces, and the
    /// contact-point shifts of two pose sets' contact tables.
    OrthosisReport(orthosis_report::OrthosisReportArgs),
    /// Run a list of trials (trials.toml: subject, mass, side, activity, condition, brace)
    /// through the contact-force pipeline: the outcome table (peaks, impulses, medial ratio,
    /// KAM/KFM, contact points at the peaks) as CSV and Markdown, and the medial-ratio
    /// regression per activity.
    Study(study::StudyArgs),
    /// The registration error study on synthetic EOS views of the shared meshes: pose and
    /// contact-point RMSE per condition (table, plot, every trial).
    RegisterStudy(register_study::StudyArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(dir) = &cli.data {
        genu_host::io::data::set_data_dir(dir);
    }
    let result = match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Contact(args) => contact::run(&args),
        Command::Fit(args) => fit::run(&args),
        Command::BenchQp(args) => bench_qp::run(&args),
        Command::Stream(args) => stream::run(&args),
        Command::Device(args) => device::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Kinematics(args) => kinematics::run(&args),
        Command::Reduce(args) => reduce::run(&args),
        Command::Forces(args) => forces::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Register(args) => register::run(&args),
        Command::RegisterStudy(args) => register_study::run(&args),
        Command::Study(args) => study::run(&args),
        Command::OrthosisReport(args) => orthosis_report::run(&args),
    };
    // A stdout that failed (other than closed by its reader: `console`) fails a run that
    // otherwise succeeded.
    let result = match (result, console::finish()) {
        (Ok(()), Some(e)) => Err(exit::fail(
            exit::Exit::Output,
            format!("cannot write to standard output: {e}"),
        )),
        (result, _) => result,
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            errln!("genu: error: {}", exit::message(&err));
            exit::code(&err).into()
        }
    }
}
