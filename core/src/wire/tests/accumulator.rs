//! [`FrameAccumulator`]: chunking, resynchronisation, overflow, and no panics.

use super::*;

type Results = std::vec::Vec<Result<Message, WireError>>;

/// Feeds `stream` split at `cuts` (sorted or not, out-of-range ones ignored).
fn feed_chunked<const N: usize>(
    acc: &mut FrameAccumulator<N>,
    stream: &[u8],
    cuts: &[usize],
) -> Results {
    let mut cuts: std::vec::Vec<usize> = cuts
        .iter()
        .copied()
        .filter(|&c| c <= stream.len())
        .collect();
    cuts.push(0);
    cuts.push(stream.len());
    cuts.sort_unstable();
    let mut out = Results::new();
    for pair in cuts.windows(2) {
        out.extend(acc.feed(&stream[pair[0]..pair[1]]));
    }
    out
}

fn stream_of(messages: &[Message]) -> std::vec::Vec<u8> {
    messages.iter().flat_map(frame_of).collect()
}

fn oks(results: &Results) -> std::vec::Vec<&Message> {
    results.iter().filter_map(|r| r.as_ref().ok()).collect()
}

fn all_same_bits(got: &[&Message], want: &[Message]) -> bool {
    got.len() == want.len() && got.iter().zip(want).all(|(g, w)| same_bits(g, w))
}

proptest! {
    #[test]
    fn arbitrarily_chunked_frames_all_come_out_in_order(
        messages in proptest::collection::vec(any_message(), 0..12),
        cuts in proptest::collection::vec(0usize..1000, 0..40),
    ) {
        let stream = stream_of(&messages);
        let mut acc = MessageAccumulator::new();
        let results = feed_chunked(&mut acc, &stream, &cuts);
        prop_assert_eq!(results.len(), messages.len());
        prop_assert!(all_same_bits(&oks(&results), &messages), "{:?}", results);
        prop_assert_eq!(acc.pending_len(), 0);
    }

    #[test]
    fn resynchronises_after_garbage(
        garbage in proptest::collection::vec(any::<u8>(), 0..300),
        messages in proptest::collection::vec(any_message(), 1..6),
        cuts in proptest::collection::vec(0usize..1000, 0..20),
    ) {
        // The garbage after its last zero merges with the first frame and takes it down; every
        // later frame is intact. (Random garbage forms a valid frame with probability 2⁻³².)
        let first_lost = garbage.last().is_some_and(|&b| b != 0);
        let mut stream = garbage.clone();
        stream.extend(stream_of(&messages));
        let mut acc = MessageAccumulator::new();
        let results = feed_chunked(&mut acc, &stream, &cuts);
        let expected = if first_lost { &messages[1..] } else { &messages[..] };
        prop_assert!(all_same_bits(&oks(&results), expected), "{:?}", results);
        prop_assert_eq!(acc.pending_len(), 0);
    }

    #[test]
    fn arbitrary_bytes_never_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..2000),
        cuts in proptest::collection::vec(0usize..2000, 0..30),
    ) {
        // Three capacities: none, smaller than most frames, and the real one.
        let results = feed_chunked(&mut FrameAccumulator::<0>::new(), &bytes, &cuts);
        prop_assert!(results.iter().all(|r| *r == Err(WireError::Overflow)));
        feed_chunked(&mut FrameAccumulator::<8>::new(), &bytes, &cuts);
        let results = feed_chunked(&mut MessageAccumulator::new(), &bytes, &cuts);
        // Whatever is accepted is a real message: it re-encodes within the bounds.
        for message in oks(&results) {
            prop_assert!(frame_of(message).len() <= MAX_FRAME_LEN);
        }
        // One result at most per stretch between delimiters (an error or a message, not both).
        let zeros = bytes.iter().filter(|&&b| b == 0).count();
        prop_assert!(results.len() <= zeros + 1);
        let _ = decode(&mut bytes.clone());
    }
}

#[test]
fn resynchronises_after_an_overlong_run() {
    let good = typical()[2].clone();
    let capacity = MAX_FRAME_LEN - 1;
    for run in [capacity + 1, capacity + 2, 3 * capacity, 10_000] {
        let mut stream = vec![0x5A; run];
        stream.push(0);
        stream.extend(frame_of(&good));
        let mut acc = MessageAccumulator::new();
        let results: Results = acc.feed(&stream).collect();
        assert_eq!(
            results,
            [Err(WireError::Overflow), Ok(good.clone())],
            "run {run}"
        );
    }
    // A run of exactly the capacity is a (bad) frame, not an overflow.
    let mut stream = vec![0x5A; capacity];
    stream.push(0);
    let results: Results = MessageAccumulator::new().feed(&stream).collect();
    assert_eq!(results.len(), 1);
    assert_ne!(results[0], Err(WireError::Overflow));
}

#[test]
fn capacity_boundary_is_the_frame_length_less_its_delimiter() {
    let message = worst_cases()[3].0.clone(); // the longest frame
    let frame = frame_of(&message);
    assert_eq!(frame.len(), MAX_FRAME_LEN);
    let fits: Results = MessageAccumulator::new().feed(&frame).collect();
    assert_eq!(fits, [Ok(message)]);
    let short: Results = FrameAccumulator::<{ MAX_FRAME_LEN - 2 }>::new()
        .feed(&frame)
        .collect();
    assert_eq!(short, [Err(WireError::Overflow)]);
}

#[test]
fn empty_frames_are_ignored_and_errors_name_their_cause() {
    let good = Message::ConfigCommit;
    let payload = [6, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]; // Estimate, seq 1, zeros
    let corrupted = frame_with_crc(&payload, CRC.checksum(&payload) ^ 1);
    let mut stream = vec![0, 0, 0];
    stream.extend(&corrupted);
    stream.extend([0, 0]);
    stream.extend([9, 1, 0]); // length code past the end
    stream.extend([2, 7, 0]); // one byte: shorter than a CRC
    stream.extend(frame_of(&good));
    let results: Results = MessageAccumulator::new().feed(&stream).collect();
    assert_eq!(
        results,
        [
            Err(WireError::Crc),
            Err(WireError::Cobs),
            Err(WireError::Truncated),
            Ok(good)
        ]
    );
}

#[test]
fn a_flipped_bit_never_yields_a_different_message() {
    // Through the stream: a flip to 0x00 splits the frame, a flipped delimiter merges it with
    // the next; either way only the follow-up frames may come out, never an altered message.
    let follow = [Message::ConfigCommit, typical()[0].clone()];
    for message in typical() {
        let frame = frame_of(&message);
        for bit in 0..frame.len() * 8 {
            let mut stream = frame.clone();
            stream[bit / 8] ^= 1 << (bit % 8);
            stream.extend(stream_of(&follow));
            let results: Results = MessageAccumulator::new().feed(&stream).collect();
            let got = oks(&results);
            let delimiter = bit / 8 == frame.len() - 1;
            let expected = if delimiter { &follow[1..] } else { &follow[..] };
            assert!(
                all_same_bits(&got, expected),
                "bit {bit} of {message:?}: {results:?}"
            );
            assert!(results.iter().any(Result::is_err));
        }
    }
}

#[test]
fn byte_by_byte_push_matches_feed() {
    let stream = stream_of(&typical());
    let mut acc = MessageAccumulator::new();
    let pushed: Results = stream.iter().filter_map(|&b| acc.push(b)).collect();
    let fed: Results = MessageAccumulator::new().feed(&stream).collect();
    assert_eq!(pushed.len(), typical().len());
    assert_eq!(pushed, fed);
}

#[test]
fn a_dropped_feed_leaves_the_rest_untouched() {
    let first = frame_of(&Message::ConfigCommit);
    let second = frame_of(&typical()[0]);
    let stream = [first.clone(), second].concat();
    let mut acc = MessageAccumulator::new();
    let rest = {
        let mut feed = acc.feed(&stream);
        assert_eq!(feed.next(), Some(Ok(Message::ConfigCommit)));
        feed.remaining()
    };
    assert_eq!(rest.len(), stream.len() - first.len());
    // The rest, fed later, decodes; a reset in the middle of a frame drops only that frame.
    assert_eq!(acc.feed(&rest[..3]).count(), 0);
    assert_eq!(acc.pending_len(), 3);
    acc.reset();
    assert_eq!(
        acc.feed(rest).collect::<Results>(),
        [Ok(typical()[0].clone())]
    );
}
