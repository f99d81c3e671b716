//! Tests of the wire protocol, with the shared message strategies and a bit-exact comparison.
// Exact comparisons are intended: decoded values are copies, never computed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

mod accumulator;
mod config;
mod fixed_frames;
mod frame;
mod stuffing;

use super::*;
use crate::reduced::Sample;
use proptest::prelude::*;

/// Every f32 bit pattern (NaNs with any payload, subnormals, ±0, ±∞), plus the specials often.
fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => any::<u32>().prop_map(f32::from_bits),
        1 => Just(f32::NAN),
        1 => Just(-f32::NAN),
        1 => Just(f32::from_bits(0x7f80_0001)), // signalling NaN
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(-0.0f32),
        1 => Just(f32::from_bits(1)), // smallest subnormal
    ]
}

fn any_f32x3() -> impl Strategy<Value = [f32; 3]> {
    [any_f32(), any_f32(), any_f32()]
}

fn any_chunk() -> impl Strategy<Value = heapless::Vec<u8, CONFIG_CHUNK_LEN>> {
    proptest::collection::vec(any::<u8>(), 0..=CONFIG_CHUNK_LEN)
        .prop_map(|v| heapless::Vec::from_slice(&v).unwrap())
}

fn any_fault_code() -> impl Strategy<Value = FaultCode> {
    proptest::sample::select(FaultCode::ALL.to_vec())
}

/// Any message with any field values.
fn any_message() -> impl Strategy<Value = Message> {
    prop_oneof![
        any::<u16>().prop_map(|protocol_version| Message::Hello { protocol_version }),
        (any::<u16>(), any::<[u8; 3]>(), any::<u16>()).prop_map(
            |(protocol_version, firmware_version, config_version)| Message::Version {
                protocol_version,
                firmware_version,
                config_version,
            }
        ),
        (any::<u32>(), any::<u32>(), any::<u16>()).prop_map(
            |(total_len, crc32, config_version)| Message::ConfigBegin {
                total_len,
                crc32,
                config_version,
            }
        ),
        (any::<u32>(), any_chunk())
            .prop_map(|(offset, data)| Message::ConfigChunk { offset, data }),
        Just(Message::ConfigCommit),
        (
            any::<u32>(),
            any::<u64>(),
            any_f32(),
            any_f32x3(),
            any_f32x3()
        )
            .prop_map(
                |(seq, time_us, flexion_rad, force_n, moment_nm)| Message::Sample {
                    seq,
                    time_us,
                    sample: Sample {
                        flexion_rad,
                        force_n,
                        moment_nm,
                    },
                }
            ),
        (
            any::<u32>(),
            any_f32x3(),
            any::<u8>(),
            any::<u16>(),
            any::<u32>(),
            any::<u8>()
        )
            .prop_map(
                |(seq, [medial_n, lateral_n, total_n], status, iterations, solve_cycles, flags)| {
                    Message::Estimate(EstimateReport {
                        seq,
                        medial_n,
                        lateral_n,
                        total_n,
                        status,
                        iterations,
                        solve_cycles,
                        flags,
                    })
                }
            ),
        any::<[u32; 6]>().prop_map(
            |[
                crc_errors,
                decode_errors,
                dropped,
                late,
                deadline_misses,
                stale_samples,
            ]| {
                Message::Stats {
                    crc_errors,
                    decode_errors,
                    dropped,
                    late,
                    deadline_misses,
                    stale_samples,
                }
            }
        ),
        (any_fault_code(), any::<u32>()).prop_map(|(code, detail)| Message::Fault { code, detail }),
    ]
}

/// Field-by-field equality with floats compared by their bits (`PartialEq` says NaN ≠ NaN).
fn same_bits(a: &Message, b: &Message) -> bool {
    fn bits<const K: usize>(v: [f32; K]) -> [u32; K] {
        v.map(f32::to_bits)
    }
    use Message::*;
    match (a, b) {
        (
            Sample {
                seq,
                time_us,
                sample: s,
            },
            Sample {
                seq: seq2,
                time_us: time_us2,
                sample: s2,
            },
        ) => {
            (seq, time_us) == (seq2, time_us2)
                && s.flexion_rad.to_bits() == s2.flexion_rad.to_bits()
                && bits(s.force_n) == bits(s2.force_n)
                && bits(s.moment_nm) == bits(s2.moment_nm)
        }
        (Estimate(e), Estimate(e2)) => {
            (e.seq, e.status, e.iterations, e.solve_cycles, e.flags)
                == (e2.seq, e2.status, e2.iterations, e2.solve_cycles, e2.flags)
                && bits([e.medial_n, e.lateral_n, e.total_n])
                    == bits([e2.medial_n, e2.lateral_n, e2.total_n])
        }
        // No floats elsewhere: plain equality is bit equality.
        _ => a == b,
    }
}

/// Each message with every integer at its maximum (the longest varints) and a full chunk,
/// with the frame length derived by hand from postcard's varints (u16 ≤ 3 bytes, u32 ≤ 5,
/// u64 ≤ 10, tag 1, u8 and f32 fixed) plus 4 CRC bytes, 1 COBS byte and the delimiter.
fn worst_cases() -> [(Message, usize); 9] {
    let max = f32::MAX;
    [
        (
            Message::Hello {
                protocol_version: u16::MAX,
            },
            1 + 3 + 6,
        ),
        (
            Message::Version {
                protocol_version: u16::MAX,
                firmware_version: [u8::MAX; 3],
                config_version: u16::MAX,
            },
            1 + 3 + 3 + 3 + 6,
        ),
        (
            Message::ConfigBegin {
                total_len: u32::MAX,
                crc32: u32::MAX,
                config_version: u16::MAX,
            },
            1 + 5 + 5 + 3 + 6,
        ),
        (
            Message::ConfigChunk {
                offset: u32::MAX,
                data: heapless::Vec::from_slice(&[0xFF; CONFIG_CHUNK_LEN]).unwrap(),
            },
            1 + 5 + 1 + CONFIG_CHUNK_LEN + 6,
        ),
        (Message::ConfigCommit, 1 + 6),
        (
            Message::Sample {
                seq: u32::MAX,
                time_us: u64::MAX,
                sample: Sample {
                    flexion_rad: max,
                    force_n: [max; 3],
                    moment_nm: [max; 3],
                },
            },
            1 + 5 + 10 + 4 + 12 + 12 + 6,
        ),
        (
            Message::Estimate(EstimateReport {
                seq: u32::MAX,
                medial_n: max,
                lateral_n: max,
                total_n: max,
                status: u8::MAX,
                iterations: u16::MAX,
                solve_cycles: u32::MAX,
                flags: u8::MAX,
            }),
            1 + 5 + 12 + 1 + 3 + 5 + 1 + 6,
        ),
        (
            Message::Stats {
                crc_errors: u32::MAX,
                decode_errors: u32::MAX,
                dropped: u32::MAX,
                late: u32::MAX,
                deadline_misses: u32::MAX,
                stale_samples: u32::MAX,
            },
            1 + 6 * 5 + 6,
        ),
        (
            Message::Fault {
                code: FaultCode::NotConfigured,
                detail: u32::MAX,
            },
            1 + 1 + 5 + 6,
        ),
    ]
}

/// A few realistic messages of each size class, for the exhaustive corruption tests.
fn typical() -> [Message; 6] {
    [
        Message::Hello {
            protocol_version: PROTOCOL_VERSION,
        },
        Message::ConfigCommit,
        Message::Sample {
            seq: 12_345,
            time_us: 61_728_000,
            sample: Sample {
                flexion_rad: 0.3491,
                force_n: [-152.5, -2480.0, 61.25],
                moment_nm: [18.5, -3.75, 42.0],
            },
        },
        Message::Estimate(EstimateReport {
            seq: 12_345,
            medial_n: 1510.5,
            lateral_n: 970.25,
            total_n: 2480.75,
            status: estimate_status::SOLVED,
            iterations: 7,
            solve_cycles: 48_213,
            flags: estimate_flags::COLD_START,
        }),
        Message::ConfigChunk {
            offset: 192,
            data: heapless::Vec::from_slice(&core::array::from_fn::<u8, 64, _>(|i| i as u8 * 4))
                .unwrap(),
        },
        Message::Fault {
            code: FaultCode::ConfigCrc,
            detail: 0xDEAD_BEEF,
        },
    ]
}

/// The frame of `message`, as a vector.
fn frame_of(message: &Message) -> std::vec::Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    encode(message, &mut buf).unwrap().to_vec()
}

/// Wraps raw payload bytes into a frame the way the spec says, independently of `encode`:
/// payload ‖ CRC-32 LE, COBS-encoded by the `cobs` crate, then the delimiter.
fn frame_by_hand(payload: &[u8]) -> std::vec::Vec<u8> {
    frame_with_crc(payload, CRC.checksum(payload))
}

/// As [`frame_by_hand`] with the given CRC value.
fn frame_with_crc(payload: &[u8], crc: u32) -> std::vec::Vec<u8> {
    let mut stuffed = payload.to_vec();
    stuffed.extend_from_slice(&crc.to_le_bytes());
    let mut out = vec![0u8; cobs::max_encoding_length(stuffed.len())];
    let n = cobs::encode(&stuffed, &mut out);
    out.truncate(n);
    out.push(0);
    out
}
