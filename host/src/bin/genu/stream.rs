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

use crate::output;

/// The arguments of `genu stream`.
#[derive(Debug, clap::Args)]
pub struct StreamArgs {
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

/// Runs `genu stream`: upload, replay, compare; a progress bar while it runs.
pub fn run(args: &StreamArgs) -> Result<()> {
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
        output::print_json(&summary)?;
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
