//! [`ConfigAssembler`]: complete uploads are accepted, every faulty one leaves the last good
//! configuration untouched.

use super::*;

const CAP: usize = 512;

/// A configuration whose bytes all differ from those of another with a different `seed`.
fn config_bytes(len: usize, seed: u8) -> std::vec::Vec<u8> {
    (0..len)
        .map(|i| (i as u8).wrapping_mul(31).wrapping_add(seed))
        .collect()
}

/// Uploads `bytes` in chunks of `chunk_len` and commits with `validate`.
fn upload<const C: usize>(
    assembler: &mut ConfigAssembler<C>,
    bytes: &[u8],
    version: u16,
    chunk_len: usize,
    validate: impl FnOnce(&[u8]) -> Result<(), FaultCode>,
) -> Result<std::vec::Vec<u8>, FaultCode> {
    assembler.begin(bytes.len() as u32, CRC.checksum(bytes), version)?;
    for (k, chunk) in bytes.chunks(chunk_len.max(1)).enumerate() {
        assembler.chunk((k * chunk_len) as u32, chunk)?;
    }
    assembler.commit_with(validate).map(<[u8]>::to_vec)
}

proptest! {
    #[test]
    fn any_complete_upload_is_accepted_as_sent(
        bytes in proptest::collection::vec(any::<u8>(), 0..=CAP),
        chunk_len in 1usize..=CONFIG_CHUNK_LEN,
        version in any::<u16>(),
    ) {
        let mut assembler = ConfigAssembler::<CAP>::new();
        let accepted = upload(&mut assembler, &bytes, version, chunk_len, |_| Ok(()));
        prop_assert_eq!(accepted.as_deref(), Ok(&bytes[..]));
        prop_assert_eq!(assembler.accepted(), Some(&bytes[..]));
        prop_assert_eq!(assembler.accepted_version(), Some(version));
        prop_assert_eq!(assembler.received_len(), None);
    }
}

#[test]
fn the_validator_sees_exactly_the_uploaded_bytes() {
    let bytes = config_bytes(300, 1);
    let mut assembler = ConfigAssembler::<CAP>::new();
    let mut seen = std::vec::Vec::new();
    upload(&mut assembler, &bytes, 3, CONFIG_CHUNK_LEN, |b| {
        seen = b.to_vec();
        Ok(())
    })
    .unwrap();
    assert_eq!(seen, bytes);
}

/// Every way an upload can fail, each applied after a good configuration was accepted.
#[test]
fn a_rejected_upload_leaves_the_accepted_bytes_untouched() {
    let good = config_bytes(300, 1);
    let next = config_bytes(200, 2);
    let crc = CRC.checksum(&next);
    let len = next.len() as u32;
    type Step = fn(&mut ConfigAssembler<CAP>, &[u8], u32, u32) -> Result<(), FaultCode>;
    let cases: [(&str, Step, FaultCode); 10] = [
        (
            "wrong CRC",
            |a, b, n, c| {
                a.begin(n, c ^ 0x8000_0000, 9)?;
                a.chunk(0, b)?;
                a.commit().map(drop)
            },
            FaultCode::ConfigCrc,
        ),
        (
            "a gap",
            |a, b, n, c| {
                a.begin(n, c, 9)?;
                a.chunk(0, &b[..64])?;
                a.chunk(128, &b[128..])
            },
            FaultCode::ConfigOffset,
        ),
        (
            "a repeated chunk",
            |a, b, n, c| {
                a.begin(n, c, 9)?;
                a.chunk(0, &b[..64])?;
                a.chunk(0, &b[..64])
            },
            FaultCode::ConfigOffset,
        ),
        (
            "past total_len",
            |a, b, n, c| {
                a.begin(n - 1, c, 9)?;
                a.chunk(0, b)
            },
            FaultCode::ConfigLength,
        ),
        (
            "commit before the end",
            |a, b, n, c| {
                a.begin(n, c, 9)?;
                a.chunk(0, &b[..199])?;
                a.commit().map(drop)
            },
            FaultCode::ConfigLength,
        ),
        (
            "larger than the capacity",
            |a, _, _, c| a.begin(CAP as u32 + 1, c, 9),
            FaultCode::ConfigTooLarge,
        ),
        (
            "u32::MAX bytes",
            |a, _, _, c| a.begin(u32::MAX, c, 9),
            FaultCode::ConfigTooLarge,
        ),
        (
            "a chunk with no begin",
            |a, b, _, _| a.chunk(0, b),
            FaultCode::BadSequence,
        ),
        (
            "a commit with no begin",
            |a, _, _, _| a.commit().map(drop),
            FaultCode::BadSequence,
        ),
        (
            "the validator's no",
            |a, b, n, c| {
                a.begin(n, c, 9)?;
                a.chunk(0, b)?;
                a.commit_with(|_| Err(FaultCode::ConfigInvalid)).map(drop)
            },
            FaultCode::ConfigInvalid,
        ),
    ];
    // Twice: once with the good configuration in the first slot, once in the second.
    for round in 0..2 {
        let mut assembler = ConfigAssembler::<CAP>::new();
        if round == 1 {
            upload(&mut assembler, &next, 1, 50, |_| Ok(())).unwrap();
        }
        upload(&mut assembler, &good, 7, CONFIG_CHUNK_LEN, |_| Ok(())).unwrap();
        for (name, step, fault) in cases {
            assert_eq!(step(&mut assembler, &next, len, crc), Err(fault), "{name}");
            assert_eq!(assembler.accepted(), Some(&good[..]), "{name}");
            assert_eq!(assembler.accepted_version(), Some(7), "{name}");
            // The upload is over: continuing it is out of sequence.
            assert_eq!(assembler.received_len(), None, "{name}");
            assert_eq!(assembler.commit(), Err(FaultCode::BadSequence), "{name}");
        }
        // And a good upload still goes through afterwards.
        assert_eq!(
            upload(&mut assembler, &next, 8, 33, |_| Ok(())),
            Ok(next.clone())
        );
        assert_eq!(assembler.accepted_version(), Some(8));
    }
}

#[test]
fn begin_restarts_an_upload_and_abort_drops_it() {
    let bytes = config_bytes(100, 5);
    let mut assembler = ConfigAssembler::<CAP>::new();
    assembler.begin(100, 0, 1).unwrap();
    assembler.chunk(0, &[0xEE; 40]).unwrap();
    assert_eq!(assembler.received_len(), Some(40));
    assert_eq!(
        upload(&mut assembler, &bytes, 2, 64, |_| Ok(())),
        Ok(bytes.clone())
    );
    assembler.begin(100, 0, 3).unwrap();
    assembler.abort();
    assert_eq!(assembler.chunk(0, &bytes), Err(FaultCode::BadSequence));
    assert_eq!(assembler.accepted(), Some(&bytes[..]));
    // Exactly the capacity fits; an empty configuration is the validator's business.
    let full = config_bytes(CAP, 6);
    assert_eq!(
        upload(&mut assembler, &full, 4, 64, |_| Ok(())),
        Ok(full.clone())
    );
    assert_eq!(upload(&mut assembler, &[], 5, 64, |_| Ok(())), Ok(vec![]));
}

#[test]
fn an_upload_through_the_wire() {
    // Host side: the messages, framed, concatenated and cut at awkward places.
    let bytes = config_bytes(450, 9);
    let mut messages = vec![Message::ConfigBegin {
        total_len: bytes.len() as u32,
        crc32: CRC.checksum(&bytes),
        config_version: 12,
    }];
    for (k, chunk) in bytes.chunks(CONFIG_CHUNK_LEN).enumerate() {
        messages.push(Message::ConfigChunk {
            offset: (k * CONFIG_CHUNK_LEN) as u32,
            data: heapless::Vec::from_slice(chunk).unwrap(),
        });
    }
    messages.push(Message::ConfigCommit);
    let stream: std::vec::Vec<u8> = messages.iter().flat_map(frame_of).collect();

    // Device side: accumulator → assembler.
    let mut acc = MessageAccumulator::new();
    let mut assembler = ConfigAssembler::<CAP>::new();
    let mut commits = 0;
    for piece in stream.chunks(13) {
        for message in acc.feed(piece) {
            match message.unwrap() {
                Message::ConfigBegin {
                    total_len,
                    crc32,
                    config_version,
                } => assembler.begin(total_len, crc32, config_version).unwrap(),
                Message::ConfigChunk { offset, data } => assembler.chunk(offset, &data).unwrap(),
                Message::ConfigCommit => {
                    assert_eq!(assembler.commit(), Ok(&bytes[..]));
                    commits += 1;
                }
                other => panic!("unexpected {other:?}"),
            }
        }
    }
    assert_eq!(commits, 1);
    assert_eq!(assembler.accepted_version(), Some(12));
}
