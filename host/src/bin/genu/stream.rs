//! `genu stream`: a stream replayed to a device (a serial port, genu's firmware loop on a
//! pty, or a process on stdin/stdout such as `genu device` or the QEMU firmware), its answers
//! compared with the estimator in-process ([`genu_host::device::link::replay`]).

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DEFAULT_VARIABLES, DefaultEstimator};
use genu_host::device::link::{
    self, DeviceOptions, FrameSink, Session, StreamOptions, StreamRecord, replay,
};
use genu_host::device::stream::StreamSample;

use crate::exit::{Exit, fail};
use crate::output::{self, Outputs};

/// The arguments of `genu stream`.
#[derive(Debug, clap::Args)]
pub struct StreamArgs {
    /// The device: a serial port path; `pty` to run genu's firmware loop (the estimator of
    /// the configuration) on a pseudo-terminal (a pair of pipes where there is none); or
    /// `stdio:COMMAND`, a process (run by `sh -c` on Unix, without a shell elsewhere) that speaks the protocol on its stdin/stdout, e.g. `stdio:genu device` or the QEMU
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
    /// The run fails (exit 5, outputs written) when more than this share of the samples sent
    /// were not solved: lost on the link, rejected by the device (NaN, infinite or out of
    /// range), unsolved or stale. 1 % by default: a clean link loses none.
    #[arg(long, value_name = "PERCENT", default_value_t = 1.0)]
    max_failed_percent: f64,
}

/// Runs `genu stream`: upload, replay, compare; a progress bar while it runs.
pub fn run(args: &StreamArgs) -> Result<()> {
    let max = args.max_failed_percent;
    if !(0.0..=100.0).contains(&max) {
        return Err(fail(
            Exit::Usage,
            format_args!("--max-failed-percent must be within 0–100, got {max}"),
        ));
    }
    let mut outputs = Outputs::new([&args.input, &args.config]);
    if let Some(out) = &args.out {
        outputs.file(out)?;
    }
    let samples = genu_host::device::stream::read(&args.input)?;
    let config = genu_host::device::config::read::<DEFAULT_GROUPS>(&args.config)?;
    let rate_hz = replay::stream_rate_hz(&samples)
        .with_context(|| format!("cannot stream {}", args.input.display()))?;
    let bar = output::progress_bar(
        samples.len() as u64,
        "stream {bar:40} {pos}/{len} samples {eta}",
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
            // A device that failed (no answer in time, refused) is not waited for: killed now.
            let grace = if record.is_ok() { 10 } else { 0 };
            let status = process.finish(std::time::Duration::from_secs(grace))?;
            let crc = session.counters().crc_errors;
            drop(session);
            let record = record?;
            if !status.success() {
                return Err(fail(
                    Exit::Device,
                    format_args!("device command `{command}` ended with {status}"),
                ));
            }
            (record, crc)
        } else {
            stream_serial(&job, rate_hz)?
        };
    bar.finish_and_clear();
    let diff = replay::max_abs_diff_vs_in_process::<DEFAULT_GROUPS, DEFAULT_VARIABLES>(
        &config, &samples, &record,
    )?;
    let summary = replay::summarize::<DEFAULT_GROUPS, DEFAULT_VARIABLES>(
        &config,
        &samples,
        &record,
        host_crc_errors,
        diff,
    )?;
    if let Some(out) = &args.out {
        outputs.stage(out, |tmp| Ok(replay::write_csv(tmp, &samples, &record)?))?;
    }
    outputs.commit()?;
    if args.json {
        output::print_json(&summary)?;
    } else {
        outln!("{summary}");
        if let Some(out) = &args.out {
            outln!("-> {}", out.display());
        }
    }
    let failed = summary.not_solved();
    let share = 100.0 * failed as f64 / summary.samples_sent.max(1) as f64;
    if share > args.max_failed_percent {
        return Err(fail(
            Exit::Partial,
            format_args!(
                "{failed} of {} samples were not solved ({share:.1} % > --max-failed-percent \
                 {}): {} no answer, {} rejected{}, {} unsolved, {} stale",
                summary.samples_sent,
                args.max_failed_percent,
                summary.dropped,
                summary.rejected,
                if summary.rejected > 0 {
                    format!(" ({})", summary.rejected_reasons.words())
                } else {
                    String::new()
                },
                summary.unsolved,
                summary.stale
            ),
        ));
    }
    Ok(())
}

/// What `genu stream` replays, over whichever session.
struct StreamJob<'a> {
    args: &'a StreamArgs,
    config: &'a DeviceConfig<DEFAULT_GROUPS>,
    samples: &'a [StreamSample],
    options: &'a StreamOptions,
    bar: &'a indicatif::ProgressBar,
}

impl StreamJob<'_> {
    fn run<W: FrameSink>(&self, session: &mut Session<W>) -> Result<StreamRecord> {
        let (args, bar) = (self.args, self.bar);
        replay::replay(session, self.config, self.samples, self.options, &mut |n| {
            bar.set_position(n)
        })
        .with_context(|| format!("streaming {} to {}", args.input.display(), args.port))
    }
}

/// `genu stream` on a serial port or a pty (the firmware loop in a thread).
fn stream_serial(job: &StreamJob<'_>, rate_hz: u32) -> Result<(StreamRecord, u64)> {
    let args = job.args;
    if args.port == "pty" {
        let options = DeviceOptions {
            loop_config: genu_firmware_sim::LoopConfig::new(
                rate_hz,
                link::device::HOST_CYCLES_PER_US,
            ),
            realtime: args.realtime,
        };
        let device = link::spawn_pty_device::<DefaultEstimator>(options)?;
        let mut session = Session::new(device.tx, device.rx);
        let record = job.run(&mut session)?;
        let crc = session.counters().crc_errors;
        drop(session);
        device.handle.stop();
        return Ok((record, crc));
    }
    let open_error = |source| link::LinkError::Open {
        path: PathBuf::from(&args.port),
        source,
    };
    let port = serialport::new(&args.port, args.baud)
        .timeout(std::time::Duration::from_millis(100))
        .open()
        .map_err(open_error)?;
    let tx = port.try_clone().map_err(open_error)?;
    let mut session = Session::new(tx, port);
    let record = job.run(&mut session)?;
    let crc = session.counters().crc_errors;
    Ok((record, crc))
}
