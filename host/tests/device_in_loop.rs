//! Device in the loop over a pseudo-terminal (and over the portable pipe link): the firmware
//! loop with genu-core's estimator runs in a thread on one end of a pty, the host streams a gait-like signal through a fault
//! injector (1 % of frames dropped, bit-flipped, truncated, duplicated or delayed) on the other.
#![cfg(test)]

use std::time::Duration;

use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator};
use genu_core::reduced::stand_in;
use genu_core::wire::{Message, estimate_flags};
use genu_firmware_sim::gait;
use genu_host::device::fault_injector::{FaultInjector, FaultRates};
use genu_host::device::link::{
    DeviceHandle, DeviceOptions, Session, StreamOptions, TimedSample, spawn_local_device,
};
#[cfg(unix)]
use genu_host::device::link::{open_pty, spawn_device};

const BODY_WEIGHT_N: f32 = 700.0;
const RATE_HZ: u32 = 1000;
const TIMEOUT: Duration = Duration::from_secs(5);

fn stream(n: u32) -> Vec<TimedSample> {
    (0..n)
        .map(|i| TimedSample {
            time_us: u64::from(i) * 1_000_000 / u64::from(RATE_HZ),
            sample: gait::sample(i, RATE_HZ as f32, BODY_WEIGHT_N),
        })
        .collect()
}

fn config_bytes() -> Vec<u8> {
    let mut bytes = vec![0u8; DeviceConfig::<DEFAULT_GROUPS>::ENCODED_LEN];
    stand_in::config(BODY_WEIGHT_N)
        .to_bytes(&mut bytes)
        .unwrap();
    bytes
}

#[cfg(unix)]
#[test]
fn one_percent_corruption_every_sample_answered_or_lost_and_estimates_bit_identical() {
    let (host, device) = open_pty().unwrap();
    let handle =
        spawn_device::<DefaultEstimator, _>(device, DeviceOptions::simulated(RATE_HZ)).unwrap();
    corrupted_stream(host.try_clone_native().unwrap(), host, handle);
}

/// The same on the portable link (two pipes, no serial port): what `--port pty` and `genu demo`
/// use where there are no pseudo-terminals.
#[test]
fn the_same_holds_on_the_pipe_link() {
    let device = spawn_local_device::<DefaultEstimator>(DeviceOptions::simulated(RATE_HZ)).unwrap();
    corrupted_stream(device.tx, device.rx, device.handle);
}

fn corrupted_stream<W, R>(tx: W, rx: R, handle: DeviceHandle)
where
    W: std::io::Write,
    R: std::io::Read + Send + 'static,
{
    let tx = FaultInjector::new(tx, FaultRates::default(), 2026);
    let mut session = Session::new(tx, rx);

    session.upload_config(&config_bytes(), 1, TIMEOUT).unwrap();
    let samples = stream(6000);
    session.tx_mut().set_rates(FaultRates::uniform(0.01));
    // Generous: a loaded machine may starve the device thread; a quiet link this long ends the
    // stream's drain, and only then are unanswered samples counted lost.
    let options = StreamOptions {
        answer_timeout: Duration::from_secs(1),
        ..StreamOptions::default()
    };
    let record = session.stream(&samples, &options, &mut |_| {}).unwrap();
    session.tx_mut().set_rates(FaultRates::default());
    let (_, stats) = session.hello(TIMEOUT).unwrap();
    let faults = session.tx_mut().counts();
    let counters = handle.stop().unwrap();

    // Every sample answered or lost, and the losses are exactly the frames the injector
    // destroyed plus the samples the device dropped.
    let lost = record.answers.iter().filter(|a| a.is_empty()).count() as u64;
    assert_eq!(record.samples_sent, samples.len() as u64);
    assert_eq!(record.answered() as u64 + lost, record.samples_sent);
    assert_eq!(
        lost,
        faults.destroyed() + u64::from(counters.dropped),
        "{faults:?} {counters:?}"
    );
    assert!(
        faults.destroyed() > 0 && faults.duplicated > 0 && faults.delayed > 0,
        "{faults:?}"
    );

    // The device saw the corruption: each flipped or truncated frame is one or two rejected
    // frames (a flip that makes a 0x00 splits a frame in two; a cut after the leading 0x00
    // alone leaves nothing to reject).
    let rejected = u64::from(counters.crc_errors + counters.decode_errors);
    assert!(rejected >= faults.bit_flipped, "{rejected} {faults:?}");
    assert!(
        rejected <= faults.truncated + 2 * faults.bit_flipped,
        "{rejected} {faults:?}"
    );
    assert_eq!(
        stats,
        Message::Stats {
            crc_errors: counters.crc_errors,
            decode_errors: counters.decode_errors,
            dropped: counters.dropped,
            late: counters.late,
            deadline_misses: counters.deadline_misses,
            stale_samples: counters.stale_samples,
        }
    );

    // No corrupt frame accepted, estimates bit-identical: the fresh answers, in seq order, are
    // exactly what the estimator gives in-process on those samples in that order; every extra
    // answer (duplicate, reordering) is the held estimate, flagged stale.
    let mut direct = DefaultEstimator::new(&stand_in::config(BODY_WEIGHT_N)).unwrap();
    let mut fresh = 0u32;
    let mut held: Option<(u32, u32, u32)> = None;
    let mut stale = 0u32;
    for (seq, answers) in record.answers.iter().enumerate() {
        for a in answers {
            assert_eq!(a.seq as usize, seq);
            let bits = (
                a.medial_n.to_bits(),
                a.lateral_n.to_bits(),
                a.total_n.to_bits(),
            );
            if a.flags & estimate_flags::STALE != 0 {
                stale += 1;
                continue;
            }
            fresh += 1;
            let e = direct.step(&samples[seq].sample);
            assert_eq!(
                bits,
                (
                    e.medial_n.to_bits(),
                    e.lateral_n.to_bits(),
                    e.total_n.to_bits()
                ),
                "seq {seq}"
            );
            assert_eq!(
                (a.status, a.iterations),
                (e.status_code(), e.iterations),
                "seq {seq}"
            );
            assert_eq!(
                a.flags & !estimate_flags::DEADLINE_MISSED,
                e.flags(),
                "seq {seq}"
            );
            held = Some(bits);
        }
    }
    assert!(held.is_some());
    assert_eq!(fresh, counters.samples_solved);
    assert_eq!(stale, counters.stale_samples);
    assert_eq!(record.estimates_received() as u32, counters.estimates_sent);
    // Duplicates and reorderings are what make stale answers; each gives at most one.
    assert!(
        u64::from(stale) <= faults.duplicated + faults.delayed,
        "{stale} {faults:?}"
    );
    println!(
        "{faults:?}\n{counters:?}\nlost {lost} stale {stale} timeouts {}",
        record.timeouts
    );
}
