//! One message ⇄ one frame: [`encode`], [`decode`] and their [`WireError`].

use core::fmt;

use crc::{CRC_32_ISO_HDLC, Crc};
use postcard::ser_flavors::crc::CrcModifier;

use super::stuffing::{Stuffer, unstuff_in_place};
use super::{CRC_LEN, Message};

/// The frame CRC, also used for whole configurations: CRC-32/ISO-HDLC (polynomial
/// `0x04C11DB7` reflected, init and final XOR `0xFFFFFFFF`), the zlib/Ethernet CRC-32. Its
/// table is built at compile time and lives in flash.
pub const CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// Why a frame could not be produced or accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WireError {
    /// The output buffer of [`encode`] is shorter than the frame
    /// ([`MAX_FRAME_LEN`](super::MAX_FRAME_LEN) always suffices).
    BufferTooSmall,
    /// Serialization failed for another reason (not expected for these message types).
    Encode,
    /// The frame is not valid COBS (a length code runs past the end, or a `0x00` inside).
    Cobs,
    /// After COBS decoding, fewer bytes than the CRC remain: a truncated or empty frame.
    Truncated,
    /// The CRC-32 does not match the payload: the frame was corrupted.
    Crc,
    /// The CRC matched but the payload is not a [`Message`] of this protocol version
    /// (unknown tag, bad varint, a chunk over capacity, or trailing bytes).
    Decode,
    /// A [`FrameAccumulator`](super::FrameAccumulator) received more bytes than it holds before a
    /// delimiter; it skips to the next `0x00`.
    Overflow,
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BufferTooSmall => "frame buffer too small",
            Self::Encode => "message could not be serialized",
            Self::Cobs => "invalid COBS encoding",
            Self::Truncated => "frame shorter than its CRC",
            Self::Crc => "CRC mismatch",
            Self::Decode => "payload is not a valid message",
            Self::Overflow => "frame longer than the receive buffer",
        })
    }
}

impl core::error::Error for WireError {}

/// Writes `message` as one frame (delimiter included) at the start of `buf` and returns it.
///
/// # Errors
/// [`WireError::BufferTooSmall`] when `buf` cannot hold the frame; `buf` is then partly
/// overwritten.
pub fn encode<'a>(message: &Message, buf: &'a mut [u8]) -> Result<&'a [u8], WireError> {
    let stuffer = Stuffer::new(buf).map_err(encode_error)?;
    // The CRC flavor sees the payload first and appends its CRC (LE) on finalize; COBS wraps
    // both, then writes the delimiter.
    let flavor = CrcModifier::new(stuffer, CRC.digest());
    postcard::serialize_with_flavor(message, flavor)
        .map(|frame| &*frame)
        .map_err(encode_error)
}

fn encode_error(e: postcard::Error) -> WireError {
    match e {
        postcard::Error::SerializeBufferFull => WireError::BufferTooSmall,
        _ => WireError::Encode,
    }
}

/// Decodes one frame, with or without its trailing `0x00`. COBS is undone in place, so `frame`
/// is overwritten.
///
/// The checks run in order: COBS, length, CRC, then postcard (which must consume the whole
/// payload), so a corrupted frame reports [`WireError::Crc`] rather than a decoding error.
///
/// # Errors
/// [`WireError::Cobs`], [`WireError::Truncated`], [`WireError::Crc`] or [`WireError::Decode`].
pub fn decode(frame: &mut [u8]) -> Result<Message, WireError> {
    let body = match frame.split_last_mut() {
        Some((0, body)) => body,
        _ => frame,
    };
    let len = unstuff_in_place(body).map_err(|_| WireError::Cobs)?;
    let decoded = body.get(..len).ok_or(WireError::Cobs)?;
    let payload_len = len.checked_sub(CRC_LEN).ok_or(WireError::Truncated)?;
    let (payload, crc_bytes) = decoded
        .split_at_checked(payload_len)
        .ok_or(WireError::Truncated)?;
    let sent = <[u8; CRC_LEN]>::try_from(crc_bytes).map_err(|_| WireError::Truncated)?;
    if CRC.checksum(payload) != u32::from_le_bytes(sent) {
        return Err(WireError::Crc);
    }
    match postcard::take_from_bytes::<Message>(payload) {
        Ok((message, [])) => Ok(message),
        _ => Err(WireError::Decode),
    }
}
