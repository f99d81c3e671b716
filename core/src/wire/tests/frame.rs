//! [`encode`] and [`decode`]: layout, sizes, round trips and corruption.

use super::*;

#[test]
fn crc_is_the_zlib_crc32() {
    // The catalogue check value of CRC-32/ISO-HDLC, and zlib.crc32(b"\x00\x01").
    assert_eq!(CRC.checksum(b"123456789"), 0xCBF4_3926);
    assert_eq!(CRC.checksum(&[0x00, 0x01]), 0x36DE_2269);
}

#[test]
fn reference_frames_byte_for_byte() {
    // Hello { 1 }: payload [tag 0, varint 1], CRC 0x36DE2269 (zlib) LE; COBS turns the leading
    // zero into code 1, then a 5-byte run with code 6.
    let hello = [0x01, 0x06, 0x01, 0x69, 0x22, 0xDE, 0x36, 0x00];
    assert_eq!(
        frame_of(&Message::Hello {
            protocol_version: 1
        }),
        hello
    );
    // ConfigCommit: payload [tag 4], CRC 0xD56F2B94 (zlib) LE, no zero to stuff.
    let commit = [0x06, 0x04, 0x94, 0x2B, 0x6F, 0xD5, 0x00];
    assert_eq!(frame_of(&Message::ConfigCommit), commit);
    assert_eq!(
        decode(&mut hello.clone()),
        Ok(Message::Hello {
            protocol_version: 1
        })
    );
    assert_eq!(decode(&mut commit.clone()), Ok(Message::ConfigCommit));
}

#[test]
fn frames_match_an_independent_encoding() {
    for (message, _) in worst_cases() {
        let mut payload = [0u8; MAX_PAYLOAD_LEN];
        let payload = postcard::to_slice(&message, &mut payload).unwrap();
        assert_eq!(frame_of(&message), frame_by_hand(payload), "{message:?}");
    }
}

#[test]
fn worst_case_frames_have_the_derived_sizes_and_fit() {
    let mut longest = 0;
    for (message, expected_len) in worst_cases() {
        let frame = frame_of(&message);
        assert_eq!(frame.len(), expected_len, "{message:?}");
        assert!(frame.len() <= MAX_FRAME_LEN);
        longest = longest.max(frame.len());
    }
    // The MaxSize derive and the hand count agree on the largest message (ConfigChunk).
    assert_eq!(longest, MAX_FRAME_LEN);
    assert_eq!(MAX_PAYLOAD_LEN, 1 + 5 + 1 + CONFIG_CHUNK_LEN);
    assert_eq!(MAX_FRAME_LEN, 77);
    // Beyond one COBS block the bound keeps growing with the code bytes.
    assert_eq!(max_frame_len(251), 251 + 4 + 2 + 1);
}

#[test]
fn short_buffers_are_an_error_not_a_panic() {
    for (message, len) in worst_cases() {
        for short in 0..len {
            let mut buf = vec![0u8; short];
            assert_eq!(encode(&message, &mut buf), Err(WireError::BufferTooSmall));
        }
        let mut buf = vec![0u8; len];
        assert_eq!(encode(&message, &mut buf).map(<[u8]>::len), Ok(len));
    }
}

proptest! {
    #[test]
    fn every_message_round_trips_bit_exactly(message in any_message()) {
        let frame = frame_of(&message);
        prop_assert!(frame.len() <= MAX_FRAME_LEN);
        // Only the delimiter is zero.
        prop_assert_eq!(frame.iter().position(|&b| b == 0), Some(frame.len() - 1));
        let decoded = decode(&mut frame.clone()).unwrap();
        prop_assert!(same_bits(&message, &decoded), "{:?} became {:?}", message, decoded);
        // Without its delimiter too.
        let decoded = decode(&mut frame[..frame.len() - 1].to_vec()).unwrap();
        prop_assert!(same_bits(&message, &decoded));
    }
}

#[test]
fn every_flipped_bit_is_rejected() {
    // CRC-32 catches every 1-bit error of payload + CRC. A flip in a COBS code byte reshapes
    // the decoded bytes instead (caught with probability 1 − 2⁻³²); for these frames all are.
    let mut flips = 0;
    for message in typical().iter().chain(worst_cases().iter().map(|(m, _)| m)) {
        let frame = frame_of(message);
        for bit in 0..frame.len() * 8 {
            let mut bad = frame.clone();
            bad[bit / 8] ^= 1 << (bit % 8);
            let result = decode(&mut bad.clone());
            assert!(
                result.is_err(),
                "bit {bit} of {message:?} accepted: {result:?}"
            );
            flips += 1;
        }
    }
    assert!(flips > 3000, "{flips}");
}

#[test]
fn every_flipped_bit_pair_in_a_sample_is_rejected() {
    // CRC-32 detects every 2-bit error of payload + CRC (Hamming distance ≥ 3 up to ~2³² bits,
    // Koopman); pairs that touch a COBS code byte are caught with probability 1 − 2⁻³².
    // Exhaustive over one frame.
    let message = &typical()[2];
    let frame = frame_of(message);
    let body = frame.len() - 1;
    for i in 0..body * 8 {
        for j in i + 1..body * 8 {
            let mut bad = frame.clone();
            bad[i / 8] ^= 1 << (i % 8);
            bad[j / 8] ^= 1 << (j % 8);
            let result = decode(&mut bad);
            assert!(result.is_err(), "bits {i}, {j} accepted: {result:?}");
        }
    }
}

#[test]
fn truncated_frames_are_rejected() {
    for message in typical() {
        let frame = frame_of(&message);
        for cut in 0..frame.len() - 1 {
            // The head of a frame, delimited or not, and the tail of one.
            let mut head = frame[..cut].to_vec();
            assert!(decode(&mut head.clone()).is_err(), "{cut} of {message:?}");
            head.push(0);
            assert!(decode(&mut head).is_err(), "{cut}+0 of {message:?}");
            let tail = &frame[cut + 1..];
            assert!(
                decode(&mut tail.to_vec()).is_err(),
                "tail {cut} of {message:?}"
            );
        }
    }
    assert_eq!(decode(&mut []), Err(WireError::Truncated));
    assert_eq!(decode(&mut [0]), Err(WireError::Truncated));
    // Code 1 alone decodes to nothing; code 4 with 3 bytes to 3 bytes: both shorter than a CRC.
    assert_eq!(decode(&mut [1]), Err(WireError::Truncated));
    assert_eq!(decode(&mut [4, 1, 2, 3, 0]), Err(WireError::Truncated));
    // A length code that runs past the end, and a zero inside.
    assert_eq!(decode(&mut [9, 1, 2, 3, 0]), Err(WireError::Cobs));
    assert_eq!(decode(&mut [3, 1, 0, 2, 0]), Err(WireError::Cobs));
}

#[test]
fn intact_frames_with_foreign_payloads_are_decode_errors() {
    let chunk_over_capacity = {
        let mut p = vec![3, 0, CONFIG_CHUNK_LEN as u8 + 1];
        p.extend(std::iter::repeat_n(7, CONFIG_CHUNK_LEN + 1));
        p
    };
    let payloads: [&[u8]; 8] = [
        &[9],                   // tag past the last variant
        &[0x80, 0x01],          // tag 128
        &[4, 0],                // ConfigCommit with a trailing byte
        &[0, 0xFF, 0xFF, 0x04], // u16 varint out of range
        &[8, 0, 0],             // fault code 0
        &[8, 12, 0],            // fault code past the last one
        &[5, 1, 2],             // Sample cut short
        &chunk_over_capacity,   // 65 bytes in a 64-byte chunk
    ];
    for payload in payloads {
        let mut frame = frame_by_hand(payload);
        assert_eq!(decode(&mut frame), Err(WireError::Decode), "{payload:?}");
    }
    // The same payload with a wrong CRC is a CRC error: the CRC is checked first.
    let mut frame = frame_by_hand(&[9]);
    frame[2] ^= 0x10;
    assert_eq!(decode(&mut frame), Err(WireError::Crc));
}

#[test]
fn fault_codes_are_stable_bytes() {
    for byte in 0..=u8::MAX {
        match FaultCode::try_from(byte) {
            Ok(code) => assert_eq!(u8::from(code), byte),
            Err(e) => assert_eq!(e, UnknownFaultCode(byte)),
        }
    }
    let codes: std::vec::Vec<u8> = FaultCode::ALL.iter().map(|&c| c.into()).collect();
    assert_eq!(codes, (1..=11).collect::<std::vec::Vec<u8>>());
    // On the wire the code is one raw byte after the tag.
    let mut payload = [0u8; 8];
    let fault = Message::Fault {
        code: FaultCode::ConfigTooLarge,
        detail: 300,
    };
    let payload = postcard::to_slice(&fault, &mut payload).unwrap();
    assert_eq!(payload, [8, 5, 0xAC, 0x02]);
}

#[test]
fn estimate_status_follows_the_solver() {
    use crate::qp::Status;
    let pairs = [
        (Status::Solved, estimate_status::SOLVED),
        (Status::MaxIterations, estimate_status::MAX_ITERATIONS),
        (Status::Infeasible, estimate_status::INFEASIBLE),
        (Status::NonFiniteInput, estimate_status::NON_FINITE_INPUT),
        (
            Status::NotPositiveDefinite,
            estimate_status::NOT_POSITIVE_DEFINITE,
        ),
        (Status::NumericalError, estimate_status::NUMERICAL_ERROR),
    ];
    let mut seen = std::vec::Vec::new();
    for (status, code) in pairs {
        assert_eq!(estimate_status::from_qp(status), code);
        assert!(!seen.contains(&code));
        seen.push(code);
    }
}
