//! COBS (Cheshire & Baker, IEEE/ACM ToN 7(2), 1999), written for this crate so that a firmware
//! build keeps no panic path: every access is checked and fails as an error.
//!
//! The encoding: the data is cut at each `0x00` (and after 254 non-zero bytes); each piece is
//! sent as a code byte `1 + piece length` followed by the piece, the zero itself being implied
//! by a code below `0xFF`; the implied zero after the last piece is dropped. The output has no
//! `0x00`. This is the same encoding as the `cobs` crate (the tests check it against it).

use postcard::ser_flavors::Flavor;

/// A postcard flavor that COBS-encodes into a slice as bytes arrive, then adds the delimiter.
#[derive(Debug)]
pub(super) struct Stuffer<'a> {
    buf: &'a mut [u8],
    /// Where the code byte of the open block goes.
    code_at: usize,
    /// Next free position.
    pos: usize,
    /// A block is open. After a full block the next opens only if more data comes, so a run
    /// of 254 non-zero bytes at the end costs no empty trailing block.
    open: bool,
}

impl<'a> Stuffer<'a> {
    /// Starts a frame in `buf`, reserving the first code byte.
    pub(super) fn new(buf: &'a mut [u8]) -> postcard::Result<Self> {
        let mut stuffer = Self {
            buf,
            code_at: 0,
            pos: 0,
            open: true,
        };
        stuffer.reserve()?;
        Ok(stuffer)
    }

    fn put(&mut self, byte: u8) -> postcard::Result<()> {
        *self
            .buf
            .get_mut(self.pos)
            .ok_or(postcard::Error::SerializeBufferFull)? = byte;
        self.pos += 1;
        Ok(())
    }

    /// Opens a block: its code byte is written when it closes.
    fn reserve(&mut self) -> postcard::Result<()> {
        self.code_at = self.pos;
        self.put(0)
    }

    /// Writes the open block's code byte (1 + its length, at most `0xFF`).
    fn close(&mut self) -> postcard::Result<()> {
        let code = u8::try_from(self.pos - self.code_at)
            .map_err(|_| postcard::Error::SerializeBufferFull)?;
        *self
            .buf
            .get_mut(self.code_at)
            .ok_or(postcard::Error::SerializeBufferFull)? = code;
        Ok(())
    }
}

impl<'a> Flavor for Stuffer<'a> {
    type Output = &'a mut [u8];

    fn try_push(&mut self, byte: u8) -> postcard::Result<()> {
        if !self.open {
            self.reserve()?;
            self.open = true;
        }
        if byte == 0 {
            self.close()?;
            return self.reserve();
        }
        self.put(byte)?;
        if self.pos - self.code_at == 0xFF {
            // 254 data bytes: a full block with no implied zero.
            self.close()?;
            self.open = false;
        }
        Ok(())
    }

    fn finalize(mut self) -> postcard::Result<&'a mut [u8]> {
        if self.open {
            self.close()?;
        }
        self.put(0)?;
        let len = self.pos;
        self.buf
            .get_mut(..len)
            .ok_or(postcard::Error::SerializeBufferFull)
    }
}

/// Why [`unstuff_in_place`] failed: a `0x00` in the data, or a code running past the end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct BadCobs;

/// Decodes COBS data (no delimiter) in place; returns the decoded length. The output never
/// overtakes the input, which is what makes in-place decoding sound.
pub(super) fn unstuff_in_place(frame: &mut [u8]) -> Result<usize, BadCobs> {
    let mut read = 0;
    let mut write = 0;
    while let Some(&code) = frame.get(read) {
        if code == 0 {
            return Err(BadCobs);
        }
        let end = read + usize::from(code);
        if end > frame.len() {
            return Err(BadCobs);
        }
        for from in read + 1..end {
            let byte = *frame.get(from).ok_or(BadCobs)?;
            if byte == 0 {
                return Err(BadCobs);
            }
            *frame.get_mut(write).ok_or(BadCobs)? = byte;
            write += 1;
        }
        read = end;
        if code != 0xFF && read < frame.len() {
            *frame.get_mut(write).ok_or(BadCobs)? = 0;
            write += 1;
        }
    }
    Ok(write)
}
