//! A `Sample` and an `Estimate` frame byte for byte, as genu wrote them when the messages still
//! listed their fields one by one: the layout must not change when the types that carry it do.
//!
//! The bytes were printed by `wire::encode` (and `postcard::to_slice` for the payloads) of
//! the messages below on main at 69e045e, in a scratch test; they are not recomputed here.

use super::*;

/// `Sample { seq 0x01020304, time_us 1 234 567 890 123, flexion 0.5 rad, force [12.5, −702.25,
/// −3] N, moment [−18.5, 1.25, −6] N·m }`.
fn sample() -> Message {
    Message::Sample {
        seq: 0x0102_0304,
        time_us: 1_234_567_890_123,
        sample: crate::reduced::Sample {
            flexion_rad: 0.5,
            force_n: [12.5, -702.25, -3.0],
            moment_nm: [-18.5, 1.25, -6.0],
        },
    }
}

/// Its postcard payload: tag 5, varint seq, varint time, then seven f32 little-endian.
const SAMPLE_PAYLOAD: [u8; 39] = [
    5, 132, 134, 136, 8, 203, 137, 236, 143, 247, 35, 0, 0, 0, 63, 0, 0, 72, 65, 0, 144, 47, 196,
    0, 0, 64, 192, 0, 0, 148, 193, 0, 0, 160, 63, 0, 0, 192, 192,
];

/// Its frame: COBS(payload ‖ CRC-32 LE) ‖ 0x00.
const SAMPLE_FRAME: [u8; 45] = [
    12, 5, 132, 134, 136, 8, 203, 137, 236, 143, 247, 35, 1, 1, 2, 63, 1, 3, 72, 65, 4, 144, 47,
    196, 1, 3, 64, 192, 1, 3, 148, 193, 1, 3, 160, 63, 1, 7, 192, 192, 147, 18, 155, 58, 0,
];

/// `Estimate { seq 291, medial 1080.2007 N, lateral 127.94137 N, total 1208.1421 N, SOLVED,
/// 3 iterations, 18 080 cycles, FLEXION_CLAMPED | COLD_START }`.
fn estimate() -> Message {
    Message::Estimate(EstimateReport {
        seq: 291,
        medial_n: 1080.2007,
        lateral_n: 127.94137,
        total_n: 1208.1421,
        status: estimate_status::SOLVED,
        iterations: 3,
        solve_cycles: 18_080,
        flags: estimate_flags::FLEXION_CLAMPED | estimate_flags::COLD_START,
    })
}

/// Its postcard payload: tag 6, varint seq, three f32, status, varint iterations, varint
/// cycles, flags.
const ESTIMATE_PAYLOAD: [u8; 21] = [
    6, 163, 2, 108, 6, 135, 68, 251, 225, 255, 66, 140, 4, 151, 68, 0, 3, 160, 141, 1, 10,
];

/// Its frame.
const ESTIMATE_FRAME: [u8; 27] = [
    16, 6, 163, 2, 108, 6, 135, 68, 251, 225, 255, 66, 140, 4, 151, 68, 10, 3, 160, 141, 1, 10, 9,
    97, 134, 99, 0,
];

#[test]
fn sample_and_estimate_payloads_are_the_fixed_bytes() {
    for (message, payload) in [
        (sample(), &SAMPLE_PAYLOAD[..]),
        (estimate(), &ESTIMATE_PAYLOAD[..]),
    ] {
        let mut buf = [0u8; MAX_PAYLOAD_LEN];
        let written = postcard::to_slice(&message, &mut buf).unwrap();
        assert_eq!(&*written, payload, "{message:?}");
        // And the payload is what the spec's framing wraps (CRC, COBS) into the fixed frame.
        assert_eq!(frame_by_hand(payload), frame_of(&message));
    }
}

#[test]
fn sample_and_estimate_frames_are_the_fixed_bytes() {
    for (message, frame) in [
        (sample(), &SAMPLE_FRAME[..]),
        (estimate(), &ESTIMATE_FRAME[..]),
    ] {
        assert_eq!(frame_of(&message), frame, "{message:?}");
        // The fixed bytes decode to the message, bit for bit.
        let mut bytes = frame.to_vec();
        let decoded = decode(&mut bytes).unwrap();
        assert!(same_bits(&decoded, &message), "{decoded:?}");
    }
}
