//! `genu demo`: the device in the loop on the fixtures, through the CLI.
#![cfg(test)]
#![allow(clippy::float_cmp)]

mod common;
use common::genu;
use std::path::Path;

use genu_core::wire::{estimate_flags, estimate_status};

fn demo_json(out: &Path, extra: &[&str]) -> serde_json::Value {
    let run = genu()
        .args(["demo", "--json", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_slice(&run.stdout).unwrap()
}

/// Per CSV row: (seq, medial, lateral, total, status, flags).
fn csv_rows(path: &Path) -> Vec<(u64, f64, f64, f64, u8, u8)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("time_s,seq,medial_n,lateral_n,total_n,status,iterations,solve_cycles,flags")
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[1].parse().unwrap(),
                f64::from(f[2].parse::<f32>().unwrap()),
                f64::from(f[3].parse::<f32>().unwrap()),
                f64::from(f[4].parse::<f32>().unwrap()),
                f[5].parse().unwrap(),
                f[8].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn demo_with_corruption_accounts_for_every_sample_and_matches_the_in_process_estimator() {
    let dir = tempfile::tempdir().unwrap();
    let json = demo_json(dir.path(), &["--corruption-percent", "2"]);
    let n = |k: &str| json[k].as_u64().unwrap_or_else(|| panic!("{k} in {json}"));

    // Every sample answered or lost; the corruption was seen and none of it was accepted.
    let sent = n("samples_sent");
    assert!(sent >= 100, "{json}");
    let rows = csv_rows(&dir.path().join("demo-estimates.csv"));
    assert_eq!(rows.len() as u64, n("estimates_received"));
    let mut answered: Vec<u64> = rows.iter().map(|r| r.0).collect();
    answered.dedup();
    assert_eq!(answered.len() as u64 + n("dropped"), sent);
    assert!(n("frames_corrupted") > 0 && n("dropped") > 0, "{json}");
    assert_eq!(json["max_abs_diff_vs_inprocess_n"].as_f64(), Some(0.0));
    assert_eq!(n("deadline_misses"), 0);

    // The peaks are the CSV's largest solved, fresh forces over the body weight.
    // An f32 on the device, printed in its shortest form.
    let w = f64::from(json["body_weight_n"].as_f64().unwrap() as f32);
    let fresh: Vec<_> = rows
        .iter()
        .filter(|r| r.4 == estimate_status::SOLVED && r.5 & estimate_flags::STALE == 0)
        .collect();
    assert_eq!(fresh.len() as u64, n("samples_solved"));
    for (key, pick) in [
        ("peak_medial_bw", 1usize),
        ("peak_lateral_bw", 2),
        ("peak_total_bw", 3),
    ] {
        let max = fresh
            .iter()
            .map(|r| [r.1, r.2, r.3][pick - 1])
            .fold(f64::NEG_INFINITY, f64::max);
        let got = json[key].as_f64().unwrap();
        // The CSV holds f32 values in shortest round-trip form, read back as f32: exact.
        assert_eq!(got, max / w, "{key}");
    }
    // A walking knee carries more than one body weight at its peak, medial more than lateral
    // (an adduction moment in stance).
    let total = json["peak_total_bw"].as_f64().unwrap();
    assert!(total > 1.0 && total < 6.0, "{json}");
    assert!(json["peak_medial_bw"].as_f64() > json["peak_lateral_bw"].as_f64());

    let png = std::fs::read(dir.path().join("demo-forces.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn demo_on_a_clean_link_answers_everything_and_refuses_a_bad_rate() {
    let dir = tempfile::tempdir().unwrap();
    let json = demo_json(dir.path(), &["--corruption-percent", "0"]);
    assert_eq!(json["samples_sent"], json["estimates_received"]);
    assert_eq!(
        (json["dropped"].clone(), json["crc_errors"].clone()),
        (0.into(), 0.into())
    );
    assert_eq!(json["frames_corrupted"], 0);

    let run = genu()
        .args(["demo", "--corruption-percent", "150", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("corruption") && stderr.contains("1.5"),
        "{stderr}"
    );
}

#[test]
fn demo_names_a_broken_fixture() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join(genu_host::device::demo::STREAM_FIXTURE),
        "time_s,flexion_rad\n",
    )
    .unwrap();
    let run = genu()
        .args(["demo", "--fixtures"])
        .arg(dir.path())
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains(genu_host::device::demo::STREAM_FIXTURE) && stderr.contains("line 1"),
        "{stderr}"
    );
}
