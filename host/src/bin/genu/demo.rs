//! `genu demo`: the device in the loop on the fixture stream over a pty (nothing from the data
//! directory); the summary, the estimates CSV and a PNG of the forces.

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::device::demo::{self, DemoInputs, DemoOptions};
use genu_host::plot::{self, LATERAL_COLOUR, MEDIAL_COLOUR, Peaks, Series, TOTAL_COLOUR};

use crate::exit::{Exit, fail};
use crate::output::{self, Outputs};

/// The arguments of `genu demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Output directory for `demo-estimates.csv` and `demo-forces.png` (created if needed).
    #[arg(long, value_name = "DIR", default_value = "genu-demo")]
    out: PathBuf,
    /// Directory of the stream and configuration fixtures (`jw-og3-stream.csv`,
    /// `jw-og3-device-config.bin`). Default: the copies built into genu.
    #[arg(long, value_name = "DIR", env = demo::FIXTURES_ENV)]
    fixtures: Option<PathBuf>,
    /// Percentage of the sample frames corrupted on the way to the device (dropped,
    /// bit-flipped, truncated, duplicated or delayed, evenly).
    #[arg(long, value_name = "PERCENT", default_value_t = 1.0)]
    corruption_percent: f64,
    /// Seed of the fault injector.
    #[arg(long, default_value_t = DemoOptions::default().seed)]
    seed: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The `--json` summary: the link counters of `genu stream`, the peaks, the faults injected.
#[derive(serde::Serialize)]
struct Json<'a> {
    #[serde(flatten)]
    summary: genu_host::device::link::replay::ReplaySummary,
    #[serde(flatten)]
    peaks: demo::PeaksBw,
    body_weight_n: f32,
    samples_solved: u64,
    frames_corrupted: u64,
    corruption_percent: f64,
    wall_time_s: f64,
    stream: &'a demo::Source,
    config: &'a demo::Source,
    csv: &'a std::path::Path,
    plot: &'a std::path::Path,
}

/// Runs `genu demo`.
pub fn run(args: &DemoArgs) -> Result<()> {
    let percent = args.corruption_percent;
    if !(0.0..=100.0).contains(&percent) {
        return Err(fail(
            Exit::Usage,
            format_args!("--corruption-percent must be within 0–100, got {percent}"),
        ));
    }
    let inputs = DemoInputs::load(args.fixtures.as_deref())?;
    let mut outputs =
        Outputs::new(args.fixtures.iter().flat_map(|dir| {
            [demo::STREAM_FIXTURE, demo::CONFIG_FIXTURE].map(|name| dir.join(name))
        }));
    let dir = outputs.dir(Some(&args.out))?;
    let csv = outputs.file(dir.join(demo::CSV_NAME))?;
    let png = outputs.file(dir.join(demo::PLOT_NAME))?;
    let options = DemoOptions {
        corruption: args.corruption_percent / 100.0,
        seed: args.seed,
    };
    let bar = output::progress_bar(
        inputs.samples.len() as u64,
        "demo {bar:40} {pos}/{len} samples {eta}",
    );
    let report = demo::run(&inputs, &options, &mut |n| bar.set_position(n))
        .with_context(|| format!("device in the loop on {}", inputs.stream_source))?;
    bar.finish_and_clear();
    outputs.stage(&csv, |tmp| {
        Ok(genu_host::device::link::replay::write_csv(
            tmp,
            &inputs.samples,
            &report.record,
        )?)
    })?;
    let (time_s, [medial, lateral, total]) = demo::forces_bw(&inputs, &report);
    let series = [
        Series::new("medial", time_s.clone(), medial, MEDIAL_COLOUR).with_peaks(Peaks::Global),
        Series::new("lateral", time_s.clone(), lateral, LATERAL_COLOUR).with_peaks(Peaks::Global),
        Series::new("total", time_s, total, TOTAL_COLOUR).with_peaks(Peaks::Global),
    ];
    let title = demo::plot_title(&inputs);
    outputs.stage(&png, |tmp| {
        Ok(plot::force_curves(
            &series,
            "time (s)",
            "contact force (BW)",
            &title,
            tmp,
        )?)
    })?;
    outputs.commit()?;
    let faults = &report.faults;
    if args.json {
        let json = Json {
            summary: report.summary,
            peaks: report.peaks,
            body_weight_n: report.body_weight_n,
            samples_solved: report.solved,
            frames_corrupted: faults.destroyed() + faults.duplicated + faults.delayed,
            corruption_percent: args.corruption_percent,
            wall_time_s: report.wall.as_secs_f64(),
            stream: &inputs.stream_source,
            config: &inputs.config_source,
            csv: &csv,
            plot: &png,
        };
        return output::print_json(&json);
    }
    let p = &report.peaks;
    outln!("stream: {}", inputs.stream_source);
    outln!("config: {}", inputs.config_source);
    outln!(
        "device in the loop over a pty, {:.1} % of the sample frames corrupted: {} dropped, \
         {} bit-flipped, {} truncated, {} duplicated, {} delayed ({:.2} s)",
        args.corruption_percent,
        faults.dropped,
        faults.bit_flipped,
        faults.truncated,
        faults.duplicated,
        faults.delayed,
        report.wall.as_secs_f64()
    );
    outln!("{}", report.summary);
    outln!(
        "peak contact force ({} samples solved, body weight {:.1} N): medial {:.2} BW, \
         lateral {:.2} BW, total {:.2} BW",
        report.solved,
        report.body_weight_n,
        p.peak_medial_bw,
        p.peak_lateral_bw,
        p.peak_total_bw
    );
    outln!("-> {}\n-> {}", csv.display(), png.display());
    Ok(())
}
