//! The device wire protocol: the messages exchanged between the host and the orthosis
//! controller, and how they are framed on a byte stream (UART, USB CDC, a pty in tests).
//!
//! # Tour
//! - [`Message`]: every message, one enum. `Sample` carries [`crate::reduced::Sample`] and
//!   `Estimate` an [`EstimateReport`], the types the estimator and the firmware loop use;
//!   [`FaultCode`], [`estimate_status`] and [`estimate_flags`] give meaning to its small integer
//!   fields.
//! - [`encode`] / [`decode`]: one message ⇄ one frame, into and out of caller buffers (COBS in
//!   the private `stuffing` module, checked against the `cobs` crate in the tests).
//! - [`FrameAccumulator`]: splits an arbitrary chunked byte stream into frames and decodes them,
//!   resynchronising after garbage.
//! - [`ConfigAssembler`]: reassembles a `ConfigBegin` / `ConfigChunk`* / `ConfigCommit` upload and
//!   swaps it in only when it is complete, contiguous and intact.
//!
//! # Frame
//! ```text
//! COBS( postcard(Message) ‖ CRC-32(postcard(Message)) as 4 bytes little-endian ) ‖ 0x00
//! ```
//! - The payload is postcard 1.x (varint integers, `f32` as 4 little-endian bytes, the enum tag
//!   as a varint of the variant index: **variants are never reordered, only appended**).
//! - The CRC is [`CRC`] (CRC-32/ISO-HDLC, the zlib/Ethernet CRC-32: check value `0xCBF43926`),
//!   computed over the payload only and COBS-encoded together with it, so a frame holds no
//!   `0x00` but its delimiter. A CRC-32 detects every 1- and 2-bit error and every burst of up
//!   to 32 bits in the payload and CRC; anything else passes with probability 2⁻³².
//! - A frame is at most [`MAX_FRAME_LEN`] bytes including the delimiter. Because payload + CRC
//!   stay below 254 bytes, COBS adds exactly one byte, so a frame is `payload + 6` bytes.
//!
//! | message | max payload | max frame |
//! | --- | ---: | ---: |
//! | `Hello` | 4 | 10 |
//! | `Version` | 10 | 16 |
//! | `ConfigBegin` | 14 | 20 |
//! | `ConfigChunk` (64 data bytes) | 71 | 77 |
//! | `ConfigCommit` | 1 | 7 |
//! | `Sample` | 44 | 50 |
//! | `Estimate` | 28 | 34 |
//! | `Stats` | 31 | 37 |
//! | `Fault` | 7 | 13 |
//!
//! A `Sample` frame is at most 42 bytes while `seq < 2²¹` and `time_us < 2²⁸` (4.5 min): at
//! 1 kHz that is 42 kB/s, which a 921 600 baud UART (92 kB/s) carries with the estimates.
//!
//! # Conversation
//! The host opens with `Hello`; the device answers `Version`, or `Fault { BadVersion }` when the
//! protocol versions differ. A configuration goes up as `ConfigBegin`, `ConfigChunk`s in order,
//! `ConfigCommit`; the device answers a fault or, on success, `Version` with the new
//! `config_version`. Each `Sample` the device processes yields one `Estimate` with the same
//! `seq`; `Stats` is sent periodically. A device answers a frame it cannot use with a `Fault`
//! and counts it in `Stats`; it never stops on bad input.
//!
//! # Errors and panics
//! Every failure is a [`WireError`] (framing) or a [`FaultCode`] (protocol); nothing allocates.
//! No panic is reachable: a thumbv7em firmware build of `encode`, `decode`, the accumulator and
//! the assembler whose panic handler calls an undefined symbol links at opt-level 3 and 2. (At
//! "s" and "z" postcard's varint writers keep bounds checks on their fixed 3/5/10-byte buffers,
//! which the group count cannot exceed.) COBS is written here, in `stuffing`, because the `cobs`
//! crate's decoder and postcard's COBS flavor keep such checks at every level.

mod accumulator;
mod config;
mod frame;
mod message;
mod stuffing;

pub use accumulator::{Feed, FrameAccumulator};
pub use config::ConfigAssembler;
pub use frame::{CRC, WireError, decode, encode};
pub use message::{
    EstimateReport, FaultCode, Message, UnknownFaultCode, estimate_flags, estimate_status,
};

use postcard::experimental::max_size::MaxSize;

/// Version of this protocol, sent in `Hello` and `Version`. Bumped on any change of the wire
/// format that an older reader would misread (a new variant, a changed field).
pub const PROTOCOL_VERSION: u16 = 1;

/// Capacity of one `ConfigChunk` in data bytes. Small enough that the largest frame stays under
/// 80 bytes (a small receive buffer on the device); a 4 KiB configuration takes 64 chunks.
pub const CONFIG_CHUNK_LEN: usize = 64;

/// Bytes of CRC after the payload.
pub const CRC_LEN: usize = 4;

/// The longest postcard payload of any [`Message`], from postcard's `MaxSize` derive.
pub const MAX_PAYLOAD_LEN: usize = Message::POSTCARD_MAX_SIZE;

/// The longest frame, delimiter included: the size of a transmit buffer, and (less one, the
/// delimiter is not stored) the capacity a [`FrameAccumulator`] needs.
pub const MAX_FRAME_LEN: usize = max_frame_len(MAX_PAYLOAD_LEN);

/// A [`FrameAccumulator`] that holds any valid frame.
pub type MessageAccumulator = FrameAccumulator<{ MAX_FRAME_LEN - 1 }>;

/// The longest frame for a payload of at most `payload_len` bytes: payload + CRC, plus the COBS
/// overhead (one code byte per started 254-byte block: zeros are replaced, not added), plus the
/// `0x00` delimiter.
pub const fn max_frame_len(payload_len: usize) -> usize {
    let stuffed = payload_len + CRC_LEN;
    stuffed + stuffed.div_ceil(254) + 1
}

#[cfg(test)]
mod tests;
