//! The loop with genu-core's estimator over an in-memory link: configuration upload and
//! refusal, bit-identity with the estimator run directly, non-finite samples.
#![cfg(test)]

use genu_core::config::{CONFIG_FORMAT_VERSION, DeviceConfig};
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator, Sample};
use genu_core::reduced::stand_in;
use genu_core::wire::{
    self, CONFIG_CHUNK_LEN, CRC, EstimateReport, FaultCode, MAX_FRAME_LEN, Message,
    MessageAccumulator, estimate_flags, estimate_status,
};
use genu_firmware_sim::{Firmware, LoopConfig, MemLink, Model, SimClock, gait};

const BODY_WEIGHT_N: f32 = 700.0;
const RATE_HZ: f32 = 1000.0;

type Rig = Firmware<MemLink<8192>, SimClock, DefaultEstimator>;

fn rig() -> Rig {
    let config = LoopConfig {
        stats_every_ticks: 0,
        ..LoopConfig::new(1000, 1)
    };
    Firmware::new(MemLink::new(), SimClock::new(100), config).unwrap()
}

fn send(fw: &mut Rig, message: &Message) {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let frame = wire::encode(message, &mut buf).unwrap();
    assert_eq!(fw.link_mut().host_write(frame), frame.len());
    fw.poll();
}

fn received(fw: &mut Rig) -> Vec<Message> {
    let mut acc = MessageAccumulator::new();
    let mut buf = [0u8; 1024];
    let mut out = Vec::new();
    loop {
        let n = fw.link_mut().host_read(&mut buf);
        if n == 0 {
            return out;
        }
        out.extend(acc.feed(&buf[..n]).map(Result::unwrap));
    }
}

fn encoded(config: &DeviceConfig<DEFAULT_GROUPS>) -> Vec<u8> {
    let mut bytes = vec![0u8; DeviceConfig::<DEFAULT_GROUPS>::ENCODED_LEN];
    config.to_bytes(&mut bytes).unwrap();
    bytes
}

fn upload(fw: &mut Rig, bytes: &[u8], crc32: u32, config_version: u16) -> Vec<Message> {
    send(
        fw,
        &Message::ConfigBegin {
            total_len: bytes.len() as u32,
            crc32,
            config_version,
        },
    );
    for (i, chunk) in bytes.chunks(CONFIG_CHUNK_LEN).enumerate() {
        let data = heapless::Vec::from_slice(chunk).unwrap();
        send(
            fw,
            &Message::ConfigChunk {
                offset: (i * CONFIG_CHUNK_LEN) as u32,
                data,
            },
        );
    }
    send(fw, &Message::ConfigCommit);
    received(fw)
}

fn stream_one(fw: &mut Rig, seq: u32, input: &Sample) -> EstimateReport {
    send(
        fw,
        &Message::Sample {
            seq,
            time_us: u64::from(seq) * 1000,
            sample: *input,
        },
    );
    fw.tick();
    fw.clock_mut().advance_us(1000);
    let answers = received(fw);
    let [Message::Estimate(estimate)] = answers.as_slice() else {
        panic!("one estimate expected, got {answers:?}");
    };
    *estimate
}

fn configured() -> Rig {
    let mut fw = rig();
    let bytes = encoded(&stand_in::config(BODY_WEIGHT_N));
    let answers = upload(&mut fw, &bytes, CRC.checksum(&bytes), 1);
    assert!(matches!(
        answers.as_slice(),
        [Message::Version {
            config_version: 1,
            ..
        }]
    ));
    fw
}

#[test]
fn the_loop_gives_the_estimators_own_estimates_bit_for_bit() {
    let mut fw = configured();
    let mut direct = DefaultEstimator::new(&stand_in::config(BODY_WEIGHT_N)).unwrap();
    let n = 3000; // about 2.7 strides
    let mut solved = 0;
    for seq in 0..n {
        let input = gait::sample(seq, RATE_HZ, BODY_WEIGHT_N);
        let e = direct.step(&input);
        let EstimateReport {
            seq: s,
            medial_n,
            lateral_n,
            total_n,
            status,
            iterations,
            flags,
            ..
        } = stream_one(&mut fw, seq, &input);
        assert_eq!(s, seq);
        assert_eq!(
            (medial_n.to_bits(), lateral_n.to_bits(), total_n.to_bits()),
            (
                e.medial_n.to_bits(),
                e.lateral_n.to_bits(),
                e.total_n.to_bits()
            ),
            "seq {seq}"
        );
        assert_eq!(
            (status, iterations, flags),
            (e.status_code(), e.iterations, e.flags())
        );
        solved += usize::from(status == estimate_status::SOLVED);
    }
    // The synthetic stream is meant to be solvable: every sample solves.
    assert_eq!(solved, n as usize);
    assert_eq!(fw.counters().samples_solved, n);
}

#[test]
fn refused_configurations_leave_the_old_one_active() {
    let mut fw = configured();
    let good = stand_in::config(BODY_WEIGHT_N);
    let fault = |answers: Vec<Message>| match answers.as_slice() {
        [Message::Fault { code, detail }] => (*code, *detail),
        other => panic!("{other:?}"),
    };
    // Bad upload CRC.
    let bytes = encoded(&DeviceConfig {
        config_version: 2,
        ..good
    });
    assert_eq!(
        fault(upload(&mut fw, &bytes, CRC.checksum(&bytes) ^ 4, 2)).0,
        FaultCode::ConfigCrc
    );
    // Wrong format version (the record re-sealed with a correct CRC, so only the version is
    // wrong).
    let mut bytes = encoded(&DeviceConfig {
        config_version: 3,
        ..good
    });
    bytes[4..6].copy_from_slice(&(CONFIG_FORMAT_VERSION + 1).to_le_bytes());
    let body = bytes.len() - 4;
    let crc = CRC.checksum(&bytes[..body]);
    bytes[body..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        fault(upload(&mut fw, &bytes, CRC.checksum(&bytes), 3)),
        (FaultCode::ConfigInvalid, 3)
    );
    // Out-of-range values: a negative body weight, and limits with no staleness.
    let mut bad = DeviceConfig {
        config_version: 4,
        ..good
    };
    bad.model.body_weight_n = -1.0;
    let bytes = encoded(&bad);
    assert_eq!(
        fault(upload(&mut fw, &bytes, CRC.checksum(&bytes), 4)),
        (FaultCode::ConfigInvalid, 8)
    );
    let mut bad = DeviceConfig {
        config_version: 5,
        ..good
    };
    bad.limits.staleness_us = 0;
    let bytes = encoded(&bad);
    assert_eq!(
        fault(upload(&mut fw, &bytes, CRC.checksum(&bytes), 5)),
        (FaultCode::ConfigInvalid, 9)
    );
    assert_eq!(fw.config_version(), Some(1));
    // The old model still runs: same estimate as a fresh estimator on the first sample.
    let input = gait::sample(0, RATE_HZ, BODY_WEIGHT_N);
    let mut direct = DefaultEstimator::new(&good).unwrap();
    let e = <DefaultEstimator as Model>::step(&mut direct, &input);
    let EstimateReport {
        medial_n, status, ..
    } = stream_one(&mut fw, 0, &input);
    assert_eq!(
        (medial_n.to_bits(), status),
        (e.medial_n.to_bits(), estimate_status::SOLVED)
    );
}

#[test]
fn non_finite_sensor_values_give_a_flagged_estimate_and_the_stream_goes_on() {
    let mut fw = configured();
    let good = gait::sample(0, RATE_HZ, BODY_WEIGHT_N);
    let EstimateReport { medial_n: m0, .. } = stream_one(&mut fw, 0, &good);
    for (k, bad_value) in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY]
        .into_iter()
        .enumerate()
    {
        let mut bad = good;
        bad.force_n[1] = bad_value;
        let seq = 1 + k as u32;
        let EstimateReport {
            status,
            medial_n,
            flags,
            ..
        } = stream_one(&mut fw, seq, &bad);
        assert_eq!(status, estimate_status::SAMPLE_REJECTED, "{bad_value}");
        // The estimator holds its last good forces.
        assert_eq!(medial_n.to_bits(), m0.to_bits());
        assert_eq!(flags & estimate_flags::STALE, 0);
    }
    let EstimateReport { status, .. } = stream_one(&mut fw, 4, &good);
    assert_eq!(status, estimate_status::SOLVED);
}
