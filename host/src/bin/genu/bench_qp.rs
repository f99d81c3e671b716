//! `genu bench-qp`: the device estimator's QPs of a stream solved by the core (f32, f64) and
//! by clarabel side by side ([`genu_host::device::bench_qp`]); the summary on stdout, notes on
//! stderr.

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::device::bench_qp;

use crate::output;

/// The arguments of `genu bench-qp`.
#[derive(Debug, clap::Args)]
pub struct BenchQpArgs {
    /// Sample stream CSV (time_s, flexion_rad, force_{x,y,z}_n, moment_{x,y,z}_nm; tibia
    /// frame).
    #[arg(long, value_name = "STREAM.csv")]
    input: PathBuf,
    /// Device configuration: the binary record, or its TOML view (`.toml`).
    #[arg(long, value_name = "CONFIG")]
    config: PathBuf,
    /// Passes over the sequence per solver; the first is a warm-up, not timed.
    #[arg(long, default_value_t = bench_qp::DEFAULT_REPETITIONS)]
    repetitions: usize,
    /// Print one JSON object (stable keys) instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `genu bench-qp`, a progress bar while it runs.
pub fn run(args: &BenchQpArgs) -> Result<()> {
    let input = &args.input;
    let bar = output::progress_bar(
        3 * args.repetitions as u64,
        "bench-qp {bar:40} {pos}/{len} passes {msg}",
    );
    let (summary, notes, seq) =
        bench_qp::run_files(input, &args.config, args.repetitions, |label| {
            bar.set_message(label.to_owned());
            bar.inc(1);
        })
        .with_context(|| format!("bench-qp on {}", input.display()))?;
    bar.finish_and_clear();
    if seq.rejected > 0 {
        errln!(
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
            errln!(
                "genu: {who} did not solve {count} of {} QPs",
                summary.samples
            );
        }
    }
    if args.json {
        output::print_json(&summary)
    } else {
        outln!("{summary}");
        Ok(())
    }
}
