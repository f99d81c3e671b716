//! [`MemLink`]: an in-memory duplex link for tests and soaks.

use core::fmt;

use heapless::Deque;

/// A duplex byte pipe of fixed capacity `N` per direction. The firmware side is the
/// `embedded-io` implementation (reads what the host wrote, writes what the host reads); the host
/// side is [`host_write`](Self::host_write) / [`host_read`](Self::host_read).
///
/// A firmware write into a full pipe fails with [`MemLinkError::Full`] (the loop counts it and
/// drops the frame); a host write into a full pipe writes what fits and returns the count.
#[derive(Debug, Clone, Default)]
pub struct MemLink<const N: usize> {
    to_device: Deque<u8, N>,
    to_host: Deque<u8, N>,
}

/// The one way a [`MemLink`] fails: no room for the firmware's bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemLinkError {
    /// The device → host pipe is full.
    Full,
}

impl fmt::Display for MemLinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("in-memory link full")
    }
}

impl core::error::Error for MemLinkError {}

impl embedded_io::Error for MemLinkError {
    fn kind(&self) -> embedded_io::ErrorKind {
        embedded_io::ErrorKind::OutOfMemory
    }
}

impl<const N: usize> MemLink<N> {
    /// Two empty pipes.
    pub const fn new() -> Self {
        Self {
            to_device: Deque::new(),
            to_host: Deque::new(),
        }
    }

    /// Host side: queues bytes for the firmware; returns how many fitted.
    pub fn host_write(&mut self, bytes: &[u8]) -> usize {
        bytes
            .iter()
            .take_while(|&&b| self.to_device.push_back(b).is_ok())
            .count()
    }

    /// Host side: takes up to `buf.len()` bytes the firmware wrote; returns the count.
    pub fn host_read(&mut self, buf: &mut [u8]) -> usize {
        let mut n = 0;
        for slot in buf.iter_mut() {
            match self.to_host.pop_front() {
                Some(b) => *slot = b,
                None => break,
            }
            n += 1;
        }
        n
    }

    /// Bytes waiting for the firmware.
    pub fn pending_to_device(&self) -> usize {
        self.to_device.len()
    }

    /// Bytes waiting for the host.
    pub fn pending_to_host(&self) -> usize {
        self.to_host.len()
    }
}

impl<const N: usize> embedded_io::ErrorType for MemLink<N> {
    type Error = MemLinkError;
}

impl<const N: usize> embedded_io::Read for MemLink<N> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let mut n = 0;
        for slot in buf.iter_mut() {
            match self.to_device.pop_front() {
                Some(b) => *slot = b,
                None => break,
            }
            n += 1;
        }
        Ok(n)
    }
}

impl<const N: usize> embedded_io::ReadReady for MemLink<N> {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(!self.to_device.is_empty())
    }
}

impl<const N: usize> embedded_io::Write for MemLink<N> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        if buf.len() > N.saturating_sub(self.to_host.len()) {
            return Err(MemLinkError::Full);
        }
        for &b in buf {
            self.to_host.push_back(b).map_err(|_| MemLinkError::Full)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}
