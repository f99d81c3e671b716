//! Soak: one hour of simulated time at 1 kHz (3.6 M samples) through the firmware loop with
//! genu-core's estimator, over the in-memory link, as fast as the host runs it.
//!
//! Ignored by default (about a minute in release); `.ci/run` runs it with
//! `cargo test --release -p genu-tests --test soak -- --ignored --nocapture` and prints the
//! wall time. Time is simulated: one 1 ms tick per sample, and the solve cost is the CPU time
//! the solving thread spent (`CLOCK_THREAD_CPUTIME_ID`, in ns), which a shared machine's
//! preemption does not inflate; a deadline miss is a solve that cost more than the 1 ms tick.
#![cfg(test)]

use std::time::Instant;

use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator};
use genu_core::reduced::stand_in;
use genu_core::wire::{self, CONFIG_CHUNK_LEN, CRC, MAX_FRAME_LEN, Message, MessageAccumulator};
use genu_firmware_sim::{Clock, Firmware, MemLink, gait};
use genu_host::device::link::DeviceOptions;
use nix::time::{ClockId, clock_gettime};

const BODY_WEIGHT_N: f32 = 700.0;
const RATE_HZ: u32 = 1000;
const SAMPLES: u32 = 3_600_000;

/// Simulated schedule, CPU-time cost (ns).
#[derive(Debug, Default)]
struct SoakClock {
    now_us: u64,
}

impl Clock for SoakClock {
    fn now_us(&mut self) -> u64 {
        self.now_us
    }

    fn cycles(&mut self) -> u32 {
        let t = clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID).unwrap();
        // Wrapping by design: the loop takes differences.
        (t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64) as u32
    }
}

type Rig = Firmware<MemLink<4096>, SoakClock, DefaultEstimator>;

fn send(fw: &mut Rig, message: &Message) {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let frame = wire::encode(message, &mut buf).unwrap();
    assert_eq!(fw.link_mut().host_write(frame), frame.len());
    fw.poll();
}

fn drain(fw: &mut Rig, acc: &mut MessageAccumulator, out: &mut Vec<Message>) {
    let mut buf = [0u8; 256];
    loop {
        let n = fw.link_mut().host_read(&mut buf);
        if n == 0 {
            return;
        }
        out.extend(acc.feed(&buf[..n]).map(Result::unwrap));
    }
}

/// A host's thread CPU time also carries what the kernel does in the thread's name (page faults,
/// interrupts): a rare solve can read 2 ms where the mean is 3 µs. A real deadline miss comes
/// from the solve itself and repeats on an identical run (the run is deterministic: same
/// samples, same bits); a miss that does not repeat is the host's noise, reported.
#[test]
#[ignore = "one hour of simulated time: run by .ci/run in release"]
fn one_hour_at_1_khz() {
    let (misses, max_solve_ns) = soak();
    if misses == 0 {
        return;
    }
    println!(
        "soak: {misses} solves over 1 ms of thread CPU time (max {max_solve_ns} ns); running the identical hour again"
    );
    let (misses, max_solve_ns) = soak();
    assert_eq!(
        misses, 0,
        "solves over 1 ms of CPU time in two identical runs (max {max_solve_ns} ns)"
    );
}

/// One soak hour: checks the counters and returns the deadline misses and the largest solve
/// cost (ns of thread CPU time).
fn soak() -> (u32, u32) {
    let options = DeviceOptions::simulated(RATE_HZ);
    let mut fw: Rig =
        Firmware::new(MemLink::new(), SoakClock::default(), options.loop_config).unwrap();
    let mut acc = MessageAccumulator::new();
    let mut out = Vec::new();

    let mut bytes = vec![0u8; DeviceConfig::<DEFAULT_GROUPS>::ENCODED_LEN];
    stand_in::config(BODY_WEIGHT_N)
        .to_bytes(&mut bytes)
        .unwrap();
    send(
        &mut fw,
        &Message::ConfigBegin {
            total_len: bytes.len() as u32,
            crc32: CRC.checksum(&bytes),
            config_version: 1,
        },
    );
    for (i, chunk) in bytes.chunks(CONFIG_CHUNK_LEN).enumerate() {
        let data = heapless::Vec::from_slice(chunk).unwrap();
        send(
            &mut fw,
            &Message::ConfigChunk {
                offset: (i * CONFIG_CHUNK_LEN) as u32,
                data,
            },
        );
    }
    send(&mut fw, &Message::ConfigCommit);
    drain(&mut fw, &mut acc, &mut out);
    assert!(matches!(
        out.as_slice(),
        [Message::Version {
            config_version: 1,
            ..
        }]
    ));
    out.clear();

    let period_us = options.loop_config.period_us();
    let started = Instant::now();
    let (mut estimates, mut stats_messages, mut solved_ok) = (0u64, 0u64, 0u64);
    let mut max_solve_ns = 0u32;
    for seq in 0..SAMPLES {
        let input = gait::sample(seq, RATE_HZ as f32, BODY_WEIGHT_N);
        send(
            &mut fw,
            &Message::Sample {
                seq,
                time_us: u64::from(seq) * period_us,
                sample: input,
            },
        );
        fw.tick();
        fw.clock_mut().now_us += period_us;
        drain(&mut fw, &mut acc, &mut out);
        for message in out.drain(..) {
            match message {
                // Each sample is answered in the tick it arrived in.
                Message::Estimate(wire::EstimateReport {
                    seq: s,
                    status,
                    solve_cycles,
                    ..
                }) => {
                    assert_eq!(s, seq);
                    estimates += 1;
                    solved_ok += u64::from(status == wire::estimate_status::SOLVED);
                    max_solve_ns = max_solve_ns.max(solve_cycles);
                }
                Message::Stats { .. } => stats_messages += 1,
                other => panic!("unexpected {other:?}"),
            }
        }
    }
    let wall_s = started.elapsed().as_secs_f64();

    let c = *fw.counters();
    println!(
        "soak: {SAMPLES} samples ({} s simulated) in {wall_s:.1} s wall ({:.2} µs/sample); \
         max solve {max_solve_ns} ns CPU; {c:?}",
        u64::from(SAMPLES) * period_us / 1_000_000,
        wall_s * 1e6 / f64::from(SAMPLES),
    );
    // Counters consistent: every sample received, solved and answered, none late, stale or
    // dropped, no link error; one Stats per second of simulated time.
    assert_eq!(estimates, u64::from(SAMPLES));
    assert_eq!(solved_ok, u64::from(SAMPLES));
    assert_eq!(
        (c.samples_received, c.samples_solved, c.estimates_sent),
        (SAMPLES, SAMPLES, SAMPLES)
    );
    assert_eq!((c.late, c.stale_samples, c.dropped), (0, 0, 0));
    assert_eq!(
        (c.crc_errors, c.decode_errors, c.tx_errors, c.rx_errors),
        (0, 0, 0, 0)
    );
    assert_eq!(c.ticks, SAMPLES);
    assert_eq!(stats_messages, u64::from(SAMPLES / RATE_HZ));
    (c.deadline_misses, max_solve_ns)
}
