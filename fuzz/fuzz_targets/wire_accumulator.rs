//! The device's frame receiver: any byte stream, cut into any chunks, gives messages or errors and
//! never panics; whatever it accepts re-encodes to a frame that decodes to the same bits.
#![no_main]
use genu_core::wire::{MAX_FRAME_LEN, Message, MessageAccumulator, decode, encode};
use libfuzzer_sys::fuzz_target;

/// The message's frame: equal frames mean equal messages, NaN bits included.
fn frame(message: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    encode(message, &mut buf)
        .expect("MAX_FRAME_LEN holds any frame")
        .to_vec()
}

fn check(message: &Message) {
    let first = frame(message);
    let again = decode(&mut first.clone()).expect("a fresh frame decodes");
    assert_eq!(frame(&again), first);
}

fuzz_target!(|data: &[u8]| {
    // The first byte sets the chunk length (1..=256), the rest is the stream.
    let Some((&cut, stream)) = data.split_first() else {
        return;
    };
    let mut accumulator = MessageAccumulator::new();
    for chunk in stream.chunks(usize::from(cut) + 1) {
        for message in accumulator.feed(chunk).flatten() {
            check(&message);
        }
    }
    if let Ok(message) = decode(&mut stream.to_vec()) {
        check(&message);
    }
});
