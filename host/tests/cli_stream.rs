//! `genu stream --port pty` and `--port stdio:COMMAND`: the firmware loop on a pseudo-terminal
//! and as a child process on stdin/stdout, driven by the CLI.
#![cfg(test)]

mod common;
use common::genu;
use genu_core::reduced::stand_in;
use genu_host::device::stream;

const BODY_WEIGHT_N: f32 = 700.0;

/// A synthetic gait stream at `rate_hz` (see `genu_firmware_sim::gait`), with `nan_at`
/// samples' vertical force replaced by NaN.
fn write_stream(path: &std::path::Path, n: u32, rate_hz: u32, nan_at: &[u32]) {
    let mut rows = stream::synthetic_gait(n, rate_hz, BODY_WEIGHT_N);
    for &i in nan_at {
        if let Some(row) = rows.get_mut(i as usize) {
            row.sample.force_n[1] = f32::NAN;
        }
    }
    stream::write(
        path,
        &rows,
        &["synthetic gait (genu_firmware_sim::gait), test input"],
    )
    .unwrap();
}

/// `genu stream --port PORT --json` on a 1500-sample stream at 500 Hz with a NaN at sample
/// 700: checks the summary and the CSV, returns the CSV's lines.
fn stream_answers_every_sample_identically_to_the_in_process_estimator(port: &str) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("gait.csv");
    let config = dir.path().join("device.bin");
    let out = dir.path().join("estimates.csv");
    write_stream(&input, 1500, 500, &[700]);
    genu_host::device::config::write(&config, &stand_in::config(BODY_WEIGHT_N), None).unwrap();

    let run = genu()
        .args(["stream", "--port", port, "--json", "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let keys = [
        "samples_sent",
        "estimates_received",
        "crc_errors",
        "dropped",
        "late",
        "deadline_misses",
        "max_abs_diff_vs_inprocess_n",
    ];
    let object = json.as_object().unwrap();
    assert_eq!(object.len(), keys.len(), "{json}");
    for key in keys {
        assert!(object.contains_key(key), "{key} missing in {json}");
    }
    assert_eq!(json["samples_sent"], 1500);
    assert_eq!(json["estimates_received"], 1500);
    assert_eq!(
        (json["crc_errors"].clone(), json["dropped"].clone()),
        (0.into(), 0.into())
    );
    assert_eq!(json["late"], 0);
    // Same f32 code on both ends of the link.
    assert_eq!(json["max_abs_diff_vs_inprocess_n"].as_f64(), Some(0.0));

    let csv = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<String> = csv.lines().map(str::to_owned).collect();
    assert_eq!(
        lines[0],
        "time_s,seq,medial_n,lateral_n,total_n,status,iterations,solve_cycles,flags"
    );
    assert_eq!(lines.len(), 1 + 1500);
    // The NaN sample is answered, flagged rejected (status 17), not dropped.
    let row_700: Vec<&str> = lines[1 + 700].split(',').collect();
    assert_eq!((row_700[1], row_700[5]), ("700", "17"));
    lines
}

#[test]
fn stream_over_a_pty_answers_every_sample_identically_to_the_in_process_estimator() {
    stream_answers_every_sample_identically_to_the_in_process_estimator("pty");
}

/// `stdio:COMMAND` with the firmware loop as a child process (`genu device`) on its stdin and
/// stdout: the same answers, bit for bit, as over the pty (the time, seq, forces, status and
/// iterations columns; solve cost and the deadline flag depend on the clock).
#[test]
fn stream_over_stdio_to_a_device_process_answers_like_the_pty() {
    let port = format!("stdio:'{}' device", env!("CARGO_BIN_EXE_genu"));
    let stdio = stream_answers_every_sample_identically_to_the_in_process_estimator(&port);
    let pty = stream_answers_every_sample_identically_to_the_in_process_estimator("pty");
    let numerics = |lines: &[String]| -> Vec<String> {
        lines
            .iter()
            .map(|l| l.split(',').take(7).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(numerics(&stdio), numerics(&pty));
}

/// `genu stream --port PORT` on 20 samples at `rate_hz`, which must fail: its stderr.
fn failing_stream(port: &str, file_name: &str, rate_hz: u32) -> String {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join(file_name);
    let config = dir.path().join("device.bin");
    write_stream(&input, 20, rate_hz, &[]);
    genu_host::device::config::write(&config, &stand_in::config(BODY_WEIGHT_N), None).unwrap();
    let run = genu()
        .args(["stream", "--port", port, "--input"])
        .arg(&input)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert!(!run.status.success());
    String::from_utf8_lossy(&run.stderr).into_owned()
}

/// A device process that answers nothing (here: exits at once) fails the stream, named.
#[test]
fn a_device_command_that_does_not_answer_is_an_error_naming_it() {
    let stderr = failing_stream("stdio:cat /dev/null", "gait.csv", 500);
    assert!(stderr.contains("stdio:cat /dev/null"), "{stderr}");
}

#[test]
fn stream_refuses_a_rate_outside_the_firmware_ticks_naming_the_file() {
    let stderr = failing_stream("pty", "slow.csv", 50);
    assert!(
        stderr.contains("slow.csv") && stderr.contains("50 Hz"),
        "{stderr}"
    );
}
