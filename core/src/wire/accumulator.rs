//! [`FrameAccumulator`]: frames out of a chunked byte stream.

use super::{Message, WireError, decode};

/// Collects bytes up to each `0x00` delimiter and decodes the frame they form.
///
/// `N` is the longest frame it holds, delimiter excluded: `MAX_FRAME_LEN - 1` for every message
/// ([`MessageAccumulator`](super::MessageAccumulator)).
///
/// Resynchronisation: every error ends at a delimiter. Garbage before a frame is reported as one
/// error at the next `0x00` (if no `0x00` separates garbage and frame, that frame is lost with
/// it); a run of more than `N` non-zero bytes reports [`WireError::Overflow`] once, the moment it
/// overflows, and everything up to the next `0x00` is dropped. Empty frames (consecutive
/// delimiters) are ignored, so a sender may lead with a `0x00` to bound such losses.
#[derive(Debug, Clone)]
pub struct FrameAccumulator<const N: usize> {
    buf: [u8; N],
    len: usize,
    /// Overflowed: drop bytes until the next delimiter.
    skipping: bool,
}

impl<const N: usize> FrameAccumulator<N> {
    /// An empty accumulator.
    pub const fn new() -> Self {
        Self {
            buf: [0; N],
            len: 0,
            skipping: false,
        }
    }

    /// Takes one byte; returns a decoded message or an error when it completes (or overflows)
    /// a frame, `None` otherwise.
    pub fn push(&mut self, byte: u8) -> Option<Result<Message, WireError>> {
        if byte == 0 {
            let len = core::mem::replace(&mut self.len, 0);
            if core::mem::replace(&mut self.skipping, false) || len == 0 {
                return None;
            }
            return Some(match self.buf.get_mut(..len) {
                Some(frame) => decode(frame),
                None => Err(WireError::Overflow),
            });
        }
        if self.skipping {
            return None;
        }
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = byte;
                self.len += 1;
                None
            }
            None => {
                self.len = 0;
                self.skipping = true;
                Some(Err(WireError::Overflow))
            }
        }
    }

    /// Feeds a chunk; the iterator yields each message or error it completes, in order.
    ///
    /// Bytes are consumed as the iterator advances: if it is dropped early, the bytes it has
    /// not reached ([`Feed::remaining`]) are not taken.
    pub fn feed<'a, 'b>(&'a mut self, bytes: &'b [u8]) -> Feed<'a, 'b, N> {
        Feed {
            accumulator: self,
            bytes,
        }
    }

    /// Bytes of the frame in progress (0 while skipping after an overflow).
    pub fn pending_len(&self) -> usize {
        self.len
    }

    /// Drops the frame in progress, e.g. after a link reset.
    pub fn reset(&mut self) {
        self.len = 0;
        self.skipping = false;
    }
}

impl<const N: usize> Default for FrameAccumulator<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// Iterator returned by [`FrameAccumulator::feed`].
#[derive(Debug)]
pub struct Feed<'a, 'b, const N: usize> {
    accumulator: &'a mut FrameAccumulator<N>,
    bytes: &'b [u8],
}

impl<'b, const N: usize> Feed<'_, 'b, N> {
    /// The bytes of the chunk not consumed yet.
    pub fn remaining(&self) -> &'b [u8] {
        self.bytes
    }
}

impl<const N: usize> Iterator for Feed<'_, '_, N> {
    type Item = Result<Message, WireError>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some((&byte, rest)) = self.bytes.split_first() {
            self.bytes = rest;
            if let Some(item) = self.accumulator.push(byte) {
                return Some(item);
            }
        }
        None
    }
}
