//! Per-instruction profile of the device estimator from a QEMU instruction log, per sample:
//! `firmware-sim/qemu/profile.sh` makes the log and runs this.
//!
//! ```text
//! cargo run --release -p genu-host --example qemu_profile -- ELF TRACE.log [TOP]
//! ```
//! - `ELF`: `genu-firmware-profile` (with debug info, as its release profile builds it);
//! - `TRACE.log`: QEMU's `-singlestep -d exec,nochain` log, one `Trace` line per executed
//!   instruction, whose second bracketed field is the program counter;
//! - the log is cut at each call of the ELF's `mark` (one per sample), and every address is
//!   mapped to its innermost genu function and source line with `llvm-addr2line` (LLVM's, on
//!   the `PATH`).
//!
//! Prints the mean and worst instructions per step, the worst samples, and where the
//! instructions go (the `TOP` functions and lines, default 25) over all samples and in the
//! worst one.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::process::Command;

/// The inlined frames of an address, innermost first: (function, file:line).
type Frames = Vec<(String, String)>;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(elf), Some(trace)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: qemu_profile ELF TRACE.log [TOP]");
        std::process::exit(2);
    };
    let top: usize = args
        .get(3)
        .map_or(25, |t| t.parse().expect("TOP is a count"));
    let mark = symbol(elf, "mark");
    let samples = per_sample(trace, mark);
    assert!(
        !samples.is_empty(),
        "{trace}: no call of `mark` at {mark:#x}"
    );
    let totals: Vec<u64> = samples.iter().map(|s| s.values().sum()).collect();
    let mean = totals.iter().sum::<u64>() as f64 / totals.len() as f64;
    let mut order: Vec<usize> = (0..totals.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(totals[i]));
    println!(
        "{} samples: mean {mean:.0}, worst {} instructions per step",
        totals.len(),
        totals[order[0]]
    );
    let worst: Vec<String> = order
        .iter()
        .take(8)
        .map(|&i| format!("#{i} {}", totals[i]))
        .collect();
    println!("worst samples: {}", worst.join(", "));

    let mut all: HashMap<u32, u64> = HashMap::new();
    for s in &samples {
        for (&pc, &n) in s {
            *all.entry(pc).or_default() += n;
        }
    }
    let frames = symbolise(elf, all.keys().copied());
    let scale = 1.0 / samples.len() as f64;
    report("mean per step", &all, &frames, scale, top);
    report(
        &format!("worst step (#{})", order[0]),
        &samples[order[0]],
        &frames,
        1.0,
        top,
    );
}

/// The address of `name` in `elf` (`llvm-nm`), without the Thumb bit.
fn symbol(elf: &str, name: &str) -> u32 {
    let out = Command::new("llvm-nm")
        .arg(elf)
        .output()
        .expect("llvm-nm runs");
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| {
            let mut f = l.split_whitespace();
            let (addr, _, sym) = (f.next()?, f.next()?, f.next()?);
            (sym == name).then(|| u32::from_str_radix(addr, 16).ok())?
        })
        .unwrap_or_else(|| panic!("{elf} has no symbol `{name}`"))
        & !1
}

/// Instruction counts per address between consecutive executions of `mark`.
fn per_sample(trace: &str, mark: u32) -> Vec<HashMap<u32, u64>> {
    // Line by line: the log is about half a gigabyte.
    let file = std::fs::File::open(trace).expect("the trace log opens");
    let lines = BufReader::new(file)
        .lines()
        .map(|l| l.expect("the trace log reads"));
    let mut samples = Vec::new();
    let mut current: Option<HashMap<u32, u64>> = None;
    for line in lines.filter(|l| l.starts_with("Trace")) {
        // "Trace 0: 0x… [flags/PC/…] symbol"
        let Some(pc) = line
            .split_once('/')
            .and_then(|(_, rest)| rest.get(..8))
            .and_then(|h| u32::from_str_radix(h, 16).ok())
        else {
            continue;
        };
        if pc == mark {
            samples.extend(current.replace(HashMap::new()));
        } else if let Some(counts) = current.as_mut() {
            *counts.entry(pc).or_default() += 1;
        }
    }
    samples
}

/// Inlined frames of every address (`llvm-addr2line -f -C -i -a`).
fn symbolise(elf: &str, pcs: impl Iterator<Item = u32>) -> HashMap<u32, Frames> {
    let args: Vec<String> = pcs.map(|pc| format!("{pc:#x}")).collect();
    let out = Command::new("llvm-addr2line")
        .args(["-e", elf, "-f", "-C", "-i", "-a"])
        .args(&args)
        .output()
        .expect("llvm-addr2line runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let mut frames = HashMap::new();
    let mut lines = text.lines().peekable();
    while let Some(addr) = lines.next() {
        let Some(pc) = addr
            .strip_prefix("0x")
            .and_then(|h| u32::from_str_radix(h, 16).ok())
        else {
            continue;
        };
        let mut chain = Vec::new();
        while lines.peek().is_some_and(|l| !l.starts_with("0x")) {
            let function = lines.next().unwrap_or_default().to_owned();
            let place = lines.next().unwrap_or_default();
            let place = place.rsplit('/').next().unwrap_or(place);
            let place = place.split(' ').next().unwrap_or(place).to_owned();
            chain.push((function, place));
        }
        frames.insert(pc, chain);
    }
    frames
}

/// The innermost frame in genu's own code (else the innermost frame).
fn own_frame(chain: &Frames) -> (String, String) {
    chain
        .iter()
        .find(|(f, _)| f.starts_with("genu_") || f.contains(" as genu_"))
        .or(chain.first())
        .cloned()
        .unwrap_or_else(|| ("?".into(), "?".into()))
}

fn report(
    title: &str,
    counts: &HashMap<u32, u64>,
    frames: &HashMap<u32, Frames>,
    scale: f64,
    top: usize,
) {
    let total = counts.values().sum::<u64>() as f64 * scale;
    let (mut by_function, mut by_line): (HashMap<String, f64>, HashMap<String, f64>) =
        Default::default();
    for (pc, &n) in counts {
        let (function, line) = frames.get(pc).map(own_frame).unwrap_or_default();
        let function = function.split("::h").next().unwrap_or(&function).to_owned();
        *by_function.entry(function.clone()).or_default() += n as f64 * scale;
        *by_line.entry(format!("{line}  {function}")).or_default() += n as f64 * scale;
    }
    for (what, table) in [("function", by_function), ("line", by_line)] {
        println!("\n{title}: {total:.0} instructions, by {what}");
        let mut rows: Vec<(String, f64)> = table.into_iter().collect();
        rows.sort_by(|a, b| b.1.total_cmp(&a.1));
        for (name, n) in rows.into_iter().take(top) {
            println!("{n:8.0} {:5.1}%  {name}", 100.0 * n / total);
        }
    }
}
