//! The crate's own COBS against the `cobs` crate, and its edge cases.

use super::*;
use crate::wire::stuffing::{BadCobs, Stuffer, unstuff_in_place};
use postcard::ser_flavors::Flavor;

/// Stuffs `data` into a buffer of `capacity` bytes.
fn stuff(data: &[u8], capacity: usize) -> postcard::Result<std::vec::Vec<u8>> {
    let mut buf = vec![0u8; capacity];
    let mut stuffer = Stuffer::new(&mut buf)?;
    for &byte in data {
        stuffer.try_push(byte)?;
    }
    Ok(stuffer.finalize()?.to_vec())
}

/// The `cobs` crate's encoding plus the delimiter.
fn reference(data: &[u8]) -> std::vec::Vec<u8> {
    let mut out = vec![0u8; cobs::max_encoding_length(data.len())];
    let n = cobs::encode(data, &mut out);
    out.truncate(n);
    out.push(0);
    out
}

/// Data with long zero-free runs as well as zeros, so that 254-byte blocks occur. Never empty:
/// frames always hold a CRC, and the `cobs` crate encodes empty data as nothing at all.
fn data() -> impl Strategy<Value = std::vec::Vec<u8>> {
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 1..700),
        proptest::collection::vec(1u8..=255, 1..700),
        (0usize..4, 1usize..4).prop_map(|(zeros, blocks)| {
            let mut v = vec![0x42u8; 254 * blocks];
            v.extend(std::iter::repeat_n(0, zeros));
            v
        }),
    ]
}

proptest! {
    #[test]
    fn stuffing_matches_the_cobs_crate_and_round_trips(data in data()) {
        let encoded = stuff(&data, max_frame_len(data.len())).unwrap();
        prop_assert_eq!(&encoded, &reference(&data));
        let mut body = encoded[..encoded.len() - 1].to_vec();
        let n = unstuff_in_place(&mut body).unwrap();
        prop_assert_eq!(&body[..n], &data[..]);
    }

    #[test]
    fn unstuffing_agrees_with_the_cobs_crate_on_any_input(
        mut bytes in proptest::collection::vec(any::<u8>(), 0..600)
    ) {
        // The cobs crate stops at the first zero where ours rejects it: compare zero-free input.
        // (Empty input is an error there and zero bytes here; `decode` calls it `Truncated`.)
        bytes.retain(|&b| b != 0);
        prop_assume!(!bytes.is_empty());
        let mut ours = bytes.clone();
        let mut theirs = bytes.clone();
        match (unstuff_in_place(&mut ours), cobs::decode_in_place(&mut theirs)) {
            (Ok(n), Ok(m)) => prop_assert_eq!(&ours[..n], &theirs[..m]),
            (Err(BadCobs), Err(_)) => {}
            (a, b) => prop_assert!(false, "ours {:?}, cobs {:?}", a, b),
        }
    }

    #[test]
    fn short_buffers_fail_cleanly(data in data(), cut in 0usize..800) {
        let full = max_frame_len(data.len());
        let result = stuff(&data, cut.min(full));
        if cut < reference(&data).len() {
            prop_assert_eq!(result, Err(postcard::Error::SerializeBufferFull));
        } else {
            prop_assert_eq!(result, Ok(reference(&data)));
        }
    }
}

#[test]
fn edge_cases() {
    assert_eq!(stuff(&[], 8), Ok(vec![1, 0]));
    assert_eq!(stuff(&[0], 8), Ok(vec![1, 1, 0]));
    assert_eq!(stuff(&[0x11, 0, 0x22], 8), Ok(vec![2, 0x11, 2, 0x22, 0]));
    // 254 non-zero bytes fill a block, and nothing follows it; one more byte opens another.
    let run = [7u8; 254];
    let mut expected = vec![0xFF];
    expected.extend(run);
    expected.push(0);
    assert_eq!(stuff(&run, 300), Ok(expected.clone()));
    expected.pop();
    expected.extend([2, 7, 0]);
    assert_eq!(stuff(&[7u8; 255], 300), Ok(expected));
    assert_eq!(max_frame_len(254 - CRC_LEN), 254 + 1 + 1);
    assert_eq!(max_frame_len(255 - CRC_LEN), 255 + 2 + 1);
    // A zero inside, a zero code and a code past the end are all rejected.
    assert_eq!(unstuff_in_place(&mut [3, 1, 0]), Err(BadCobs));
    assert_eq!(unstuff_in_place(&mut [0, 1]), Err(BadCobs));
    assert_eq!(unstuff_in_place(&mut [4, 1, 2]), Err(BadCobs));
    assert_eq!(unstuff_in_place(&mut []), Ok(0));
}
