//! The loop over an in-memory link and a simulated clock, with a small exact model.

use std::vec::Vec;

use genu_core::reduced::Sample;
use genu_core::wire::{
    self, CONFIG_CHUNK_LEN, CRC, EstimateReport, FaultCode, MAX_FRAME_LEN, Message,
    MessageAccumulator, PROTOCOL_VERSION, estimate_flags, estimate_status,
};

use super::*;
use crate::{MemLink, MemLinkError, SimClock};

/// A model whose output is an exact function of the input and its configuration, so that every
/// estimate can be predicted: `medial = gain·(−F_y)/2 + M_x`, `lateral = gain·(−F_y)/2 − M_x`.
/// Configuration: `gain` as 4 bytes LE, then `pad` bytes of zero (to make multi-chunk uploads).
/// A non-finite or non-positive gain is refused with detail 7.
#[derive(Debug)]
struct Linear {
    gain: f32,
}

impl Model for Linear {
    fn from_config(bytes: &[u8]) -> Result<Self, u32> {
        let gain = f32::from_le_bytes(bytes.get(..4).ok_or(6u32)?.try_into().unwrap());
        if gain.is_finite() && gain > 0.0 {
            Ok(Self { gain })
        } else {
            Err(7)
        }
    }

    fn step(&mut self, input: &Sample) -> EstimateReport {
        predict(self.gain, input)
    }
}

fn predict(gain: f32, input: &Sample) -> EstimateReport {
    let half = gain * -input.force_n[1] * 0.5;
    let medial_n = half + input.moment_nm[0];
    let lateral_n = half - input.moment_nm[0];
    let finite = [input.flexion_rad, input.force_n[1], input.moment_nm[0]]
        .iter()
        .all(|v| v.is_finite());
    EstimateReport {
        medial_n,
        lateral_n,
        total_n: medial_n + lateral_n,
        status: if finite {
            estimate_status::SOLVED
        } else {
            estimate_status::SAMPLE_REJECTED
        },
        iterations: 1,
        ..EstimateReport::default()
    }
}

const PERIOD_US: u64 = 1000;

type Rig = Firmware<MemLink<4096>, SimClock, Linear>;

fn rig() -> Rig {
    rig_with(LoopConfig {
        stats_every_ticks: 0,
        ..LoopConfig::new(1000, 1)
    })
}

fn rig_with(config: LoopConfig) -> Rig {
    Firmware::new(MemLink::new(), SimClock::new(10), config).unwrap()
}

fn frame(message: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    wire::encode(message, &mut buf).unwrap().to_vec()
}

fn send(fw: &mut Rig, message: &Message) {
    let bytes = frame(message);
    assert_eq!(fw.link_mut().host_write(&bytes), bytes.len());
    fw.poll();
}

fn received(fw: &mut Rig) -> Vec<Message> {
    let mut out = Vec::new();
    let mut acc = MessageAccumulator::new();
    let mut buf = [0u8; 256];
    loop {
        let n = fw.link_mut().host_read(&mut buf);
        if n == 0 {
            break;
        }
        out.extend(
            acc.feed(&buf[..n])
                .map(|r| r.expect("device frames are valid")),
        );
    }
    out
}

fn config_bytes(gain: f32, pad: usize) -> Vec<u8> {
    let mut bytes = gain.to_le_bytes().to_vec();
    bytes.resize(4 + pad, 0);
    bytes
}

/// Uploads `bytes` as configuration `version` in chunks; returns the device's answers.
fn upload(fw: &mut Rig, bytes: &[u8], crc32: u32, version: u16) -> Vec<Message> {
    send(
        fw,
        &Message::ConfigBegin {
            total_len: bytes.len() as u32,
            crc32,
            config_version: version,
        },
    );
    for (i, chunk) in bytes.chunks(CONFIG_CHUNK_LEN).enumerate() {
        send(
            fw,
            &Message::ConfigChunk {
                offset: (i * CONFIG_CHUNK_LEN) as u32,
                data: heapless::Vec::from_slice(chunk).unwrap(),
            },
        );
    }
    send(fw, &Message::ConfigCommit);
    received(fw)
}

fn input(i: u32) -> Sample {
    Sample {
        flexion_rad: 0.01 * i as f32,
        force_n: [3.0, -700.0 - i as f32, 1.0],
        moment_nm: [0.1 * i as f32, 0.0, -2.0],
    }
}

fn sample(seq: u32, time_us: u64, input: &Sample) -> Message {
    Message::Sample {
        seq,
        time_us,
        sample: *input,
    }
}

fn version(config_version: u16) -> Message {
    Message::Version {
        protocol_version: PROTOCOL_VERSION,
        firmware_version: crate::FIRMWARE_VERSION,
        config_version,
    }
}

/// One sample sent at its due time, one tick, the estimate read back.
fn run_sample(fw: &mut Rig, seq: u32) -> Vec<Message> {
    send(fw, &sample(seq, u64::from(seq) * PERIOD_US, &input(seq)));
    fw.tick();
    fw.clock_mut().advance_us(PERIOD_US);
    received(fw)
}

fn estimate_of(seq: u32, output: &EstimateReport, solve_cycles: u32) -> Message {
    Message::Estimate(EstimateReport {
        seq,
        solve_cycles,
        ..*output
    })
}

fn configured(gain: f32) -> Rig {
    let mut fw = rig();
    let bytes = config_bytes(gain, 0);
    assert_eq!(
        upload(&mut fw, &bytes, CRC.checksum(&bytes), 3),
        [version(3)]
    );
    fw
}

#[test]
fn hello_is_answered_with_version_then_stats() {
    let mut fw = rig();
    send(
        &mut fw,
        &Message::Hello {
            protocol_version: PROTOCOL_VERSION,
        },
    );
    assert_eq!(
        received(&mut fw),
        [version(0), Counters::default().to_message()]
    );
}

#[test]
fn hello_with_another_protocol_version_is_a_fault() {
    let mut fw = rig();
    send(
        &mut fw,
        &Message::Hello {
            protocol_version: PROTOCOL_VERSION + 1,
        },
    );
    assert_eq!(
        received(&mut fw),
        [Message::Fault {
            code: FaultCode::BadVersion,
            detail: u32::from(PROTOCOL_VERSION)
        }]
    );
}

#[test]
fn samples_before_any_configuration_are_answered_not_configured() {
    let mut fw = rig();
    let answers = run_sample(&mut fw, 0);
    assert!(matches!(
        answers.as_slice(),
        [Message::Estimate(EstimateReport {
            seq: 0,
            status: estimate_status::NOT_CONFIGURED,
            ..
        })]
    ));
}

#[test]
fn each_sample_gets_the_models_estimate_bit_for_bit() {
    let mut fw = configured(1.5);
    for seq in 0..50 {
        let answers = run_sample(&mut fw, seq);
        assert_eq!(
            answers,
            [estimate_of(seq, &predict(1.5, &input(seq)), 10)],
            "seq {seq}"
        );
    }
    let c = fw.counters();
    assert_eq!(
        (c.samples_received, c.samples_solved, c.estimates_sent),
        (50, 50, 50)
    );
    assert_eq!(
        (c.late, c.stale_samples, c.dropped, c.deadline_misses),
        (0, 0, 0, 0)
    );
}

#[test]
fn a_multi_chunk_configuration_is_accepted() {
    let mut fw = rig();
    let bytes = config_bytes(2.0, 3 * CONFIG_CHUNK_LEN + 5);
    assert_eq!(
        upload(&mut fw, &bytes, CRC.checksum(&bytes), 9),
        [version(9)]
    );
    assert_eq!(
        run_sample(&mut fw, 0),
        [estimate_of(0, &predict(2.0, &input(0)), 10)]
    );
}

#[test]
fn a_rejected_configuration_is_a_fault_and_the_old_one_stays_active() {
    let mut fw = configured(1.5);
    // Bad CRC.
    let bytes = config_bytes(4.0, 0);
    let answers = upload(&mut fw, &bytes, CRC.checksum(&bytes) ^ 1, 4);
    assert_eq!(
        answers,
        [Message::Fault {
            code: FaultCode::ConfigCrc,
            detail: 0
        }]
    );
    // Intact but out of range (the validator's detail comes back).
    let bytes = config_bytes(-1.0, 0);
    let answers = upload(&mut fw, &bytes, CRC.checksum(&bytes), 5);
    assert_eq!(
        answers,
        [Message::Fault {
            code: FaultCode::ConfigInvalid,
            detail: 7
        }]
    );
    // Too large for the device.
    send(
        &mut fw,
        &Message::ConfigBegin {
            total_len: CONFIG_CAPACITY as u32 + 1,
            crc32: 0,
            config_version: 6,
        },
    );
    assert_eq!(
        received(&mut fw),
        [Message::Fault {
            code: FaultCode::ConfigTooLarge,
            detail: CONFIG_CAPACITY as u32
        }]
    );
    // A chunk out of order.
    send(
        &mut fw,
        &Message::ConfigBegin {
            total_len: 8,
            crc32: 0,
            config_version: 7,
        },
    );
    send(
        &mut fw,
        &Message::ConfigChunk {
            offset: 4,
            data: heapless::Vec::from_slice(&[1; 4]).unwrap(),
        },
    );
    assert_eq!(
        received(&mut fw),
        [Message::Fault {
            code: FaultCode::ConfigOffset,
            detail: 0
        }]
    );
    // A commit with no upload.
    send(&mut fw, &Message::ConfigCommit);
    assert_eq!(
        received(&mut fw),
        [Message::Fault {
            code: FaultCode::BadSequence,
            detail: 0
        }]
    );

    assert_eq!(fw.config_version(), Some(3));
    assert_eq!(
        run_sample(&mut fw, 0),
        [estimate_of(0, &predict(1.5, &input(0)), 10)]
    );
}

#[test]
fn a_corrupted_frame_is_counted_and_the_stream_recovers() {
    let mut fw = configured(1.0);
    let mut bad = frame(&sample(0, 0, &input(0)));
    bad[7] ^= 0x10;
    fw.link_mut().host_write(&bad);
    fw.poll();
    fw.tick();
    assert_eq!(
        received(&mut fw),
        [Message::Fault {
            code: FaultCode::BadCrc,
            detail: 1
        }]
    );
    // Garbage with no delimiter before the next frame costs that frame (the accumulator's
    // rule); a leading 0x00 bounds it.
    fw.link_mut().host_write(&[0x13, 0x37, 0x00]);
    fw.poll();
    assert_eq!(
        received(&mut fw),
        [Message::Fault {
            code: FaultCode::Undecodable,
            detail: 0
        }]
    );
    fw.clock_mut().advance_us(PERIOD_US);
    assert_eq!(
        run_sample(&mut fw, 1),
        [estimate_of(1, &predict(1.0, &input(1)), 10)]
    );
    let c = fw.counters();
    assert_eq!((c.crc_errors, c.decode_errors, c.samples_solved), (1, 1, 1));
}

#[test]
fn a_full_queue_drops_and_counts_every_sample_it_cannot_hold() {
    let mut fw = configured(1.0);
    let n = QUEUE_LEN as u32 + 5;
    for seq in 0..n {
        let bytes = frame(&sample(seq, 0, &input(seq)));
        fw.link_mut().host_write(&bytes);
    }
    // More than one poll's budget may be needed.
    for _ in 0..4 {
        fw.poll();
    }
    assert_eq!(fw.queued(), QUEUE_LEN);
    for _ in 0..n {
        fw.tick();
    }
    let answers = received(&mut fw);
    let seqs: Vec<u32> = answers
        .iter()
        .map(|m| match m {
            Message::Estimate(EstimateReport { seq, flags: 0, .. }) => *seq,
            other => panic!("unexpected {other:?}"),
        })
        .collect();
    assert_eq!(seqs, (0..QUEUE_LEN as u32).collect::<Vec<_>>());
    let c = fw.counters();
    assert_eq!(c.dropped, n - QUEUE_LEN as u32);
    assert_eq!(c.samples_received, n);
    assert_eq!(c.estimates_sent + c.dropped, n);
}

#[test]
fn a_sample_that_waited_too_long_gets_the_held_estimate_flagged_stale() {
    let mut fw = configured(1.0);
    let fresh = run_sample(&mut fw, 0);
    let stale_after = fw.loop_config().stale_after_ticks;
    send(&mut fw, &sample(1, PERIOD_US, &input(1)));
    fw.clock_mut()
        .advance_us(PERIOD_US * u64::from(stale_after + 1));
    fw.tick();
    let held = predict(1.0, &input(0));
    let expected = EstimateReport {
        flags: estimate_flags::STALE,
        iterations: 0,
        ..held
    };
    assert_eq!(received(&mut fw), [estimate_of(1, &expected, 0)]);
    assert_eq!(fresh, [estimate_of(0, &held, 10)]);
    assert_eq!(fw.counters().stale_samples, 1);
    // The stale sample did not move the held estimate or the sequence: the next one is solved.
    assert_eq!(
        run_sample(&mut fw, 2),
        [estimate_of(2, &predict(1.0, &input(2)), 10)]
    );
}

#[test]
fn a_repeated_or_older_seq_is_stale() {
    let mut fw = configured(1.0);
    run_sample(&mut fw, 5);
    let held = predict(1.0, &input(5));
    let expected = EstimateReport {
        flags: estimate_flags::STALE,
        iterations: 0,
        ..held
    };
    for seq in [5, 4] {
        send(&mut fw, &sample(seq, 5 * PERIOD_US, &input(seq)));
        fw.tick();
        assert_eq!(received(&mut fw), [estimate_of(seq, &expected, 0)]);
    }
    assert_eq!(fw.counters().stale_samples, 2);
}

#[test]
fn seq_ordering_wraps() {
    assert!(seq_after(0, u32::MAX));
    assert!(seq_after(1, 0));
    assert!(!seq_after(0, 0));
    assert!(!seq_after(0, 1));
}

#[test]
fn a_solve_over_budget_is_a_flagged_deadline_miss() {
    let mut fw = rig_with(LoopConfig {
        deadline_cycles: 9,
        stats_every_ticks: 0,
        ..LoopConfig::new(1000, 1)
    });
    let bytes = config_bytes(1.0, 0);
    upload(&mut fw, &bytes, CRC.checksum(&bytes), 1);
    let expected = EstimateReport {
        flags: estimate_flags::DEADLINE_MISSED,
        ..predict(1.0, &input(0))
    };
    assert_eq!(run_sample(&mut fw, 0), [estimate_of(0, &expected, 10)]);
    assert_eq!(fw.counters().deadline_misses, 1);
}

#[test]
fn a_sample_arriving_after_its_slot_is_counted_late_and_still_solved() {
    let mut fw = configured(1.0);
    run_sample(&mut fw, 0); // anchors the schedule at device time 0
    // Sample 1 is due at 1 ms; it arrives at 3 ms (two ticks later).
    fw.clock_mut().advance_us(2 * PERIOD_US);
    send(&mut fw, &sample(1, PERIOD_US, &input(1)));
    fw.tick();
    assert_eq!(
        received(&mut fw),
        [estimate_of(1, &predict(1.0, &input(1)), 10)]
    );
    assert_eq!(fw.counters().late, 1);
}

#[test]
fn stats_go_out_every_configured_number_of_ticks() {
    let mut fw = rig_with(LoopConfig {
        stats_every_ticks: 3,
        ..LoopConfig::new(1000, 1)
    });
    for _ in 0..7 {
        fw.tick();
    }
    let stats = received(&mut fw);
    assert_eq!(stats.len(), 2);
    assert!(stats.iter().all(|m| matches!(m, Message::Stats { .. })));
}

#[test]
fn device_to_host_messages_sent_to_the_device_are_refused() {
    let mut fw = rig();
    send(&mut fw, &version(1));
    assert_eq!(
        received(&mut fw),
        [Message::Fault {
            code: FaultCode::Undecodable,
            detail: 0
        }]
    );
    assert_eq!(fw.counters().decode_errors, 1);
}

/// A link whose reads fail once, after `fail_after` successful reads.
#[derive(Debug)]
struct Flaky {
    inner: MemLink<4096>,
    reads: u32,
    fail_at: u32,
}

impl embedded_io::ErrorType for Flaky {
    type Error = MemLinkError;
}

impl embedded_io::Read for Flaky {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, MemLinkError> {
        self.reads += 1;
        if self.reads == self.fail_at {
            return Err(MemLinkError::Full);
        }
        // One byte at a time, so that the failure lands inside a frame.
        self.inner.read(buf.get_mut(..1).unwrap_or(&mut []))
    }
}

impl embedded_io::ReadReady for Flaky {
    fn read_ready(&mut self) -> Result<bool, MemLinkError> {
        self.inner.read_ready()
    }
}

impl embedded_io::Write for Flaky {
    fn write(&mut self, buf: &[u8]) -> Result<usize, MemLinkError> {
        self.inner.write(buf)
    }

    fn flush(&mut self) -> Result<(), MemLinkError> {
        Ok(())
    }
}

#[test]
fn a_read_error_drops_the_frame_in_progress_and_the_next_frame_is_decoded() {
    let link = Flaky {
        inner: MemLink::new(),
        reads: 0,
        fail_at: 5,
    };
    let mut fw: Firmware<Flaky, SimClock, Linear> = Firmware::new(
        link,
        SimClock::new(1),
        LoopConfig {
            stats_every_ticks: 0,
            ..LoopConfig::new(1000, 1)
        },
    )
    .unwrap();
    let hello = frame(&Message::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    fw.link_mut().inner.host_write(&hello);
    fw.poll(); // fails on the 5th byte; the first 4 are dropped with the reset
    fw.poll(); // the tail alone is garbage up to its delimiter
    fw.link_mut().inner.host_write(&hello);
    fw.poll();
    let mut acc = MessageAccumulator::new();
    let mut buf = [0u8; 256];
    let n = fw.link_mut().inner.host_read(&mut buf);
    let answers: Vec<Message> = acc.feed(&buf[..n]).map(Result::unwrap).collect();
    assert_eq!(
        answers,
        [
            Message::Fault {
                code: FaultCode::Undecodable,
                detail: 0
            },
            version(0),
            Counters {
                rx_errors: 1,
                decode_errors: 1,
                ..Counters::default()
            }
            .to_message(),
        ]
    );
    assert_eq!(fw.counters().rx_errors, 1);
}

#[test]
fn a_full_transmit_link_counts_errors_instead_of_blocking() {
    let mut fw: Firmware<MemLink<16>, SimClock, Linear> =
        Firmware::new(MemLink::new(), SimClock::new(1), LoopConfig::new(1000, 1)).unwrap();
    let hello = frame(&Message::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    fw.link_mut().host_write(&hello);
    fw.poll();
    // Version fits, Stats does not (16 bytes are fewer than both frames).
    assert_eq!(fw.counters().tx_errors, 1);
}

#[test]
fn loop_config_ranges_are_checked() {
    assert_eq!(
        LoopConfig::new(99, 1).validate(),
        Err(LoopConfigError::TickRate(99))
    );
    assert_eq!(
        LoopConfig::new(1001, 1).validate(),
        Err(LoopConfigError::TickRate(1001))
    );
    assert_eq!(
        LoopConfig {
            deadline_cycles: 0,
            ..LoopConfig::new(100, 1)
        }
        .validate(),
        Err(LoopConfigError::ZeroDeadline)
    );
    assert_eq!(LoopConfig::new(100, 1).period_us(), 10_000);
    assert_eq!(LoopConfig::new(1000, 1).deadline_cycles, 1000);
}
