//! Serial ports and pseudo-terminals (the `serial` feature): `open_pty` makes a pty pair (Unix),
//! [`PortLink`] turns a serial port or one end of a pty into the firmware loop's `embedded-io`
//! link, and [`spawn_device`] runs the loop on it in a thread ([`DeviceHandle`]); a session
//! writes to a `TTYPort` as to any `FrameSink`.

use std::io;

use genu_firmware_sim::{Firmware, LoopConfigError, Model};
use serialport::SerialPort;
#[cfg(unix)]
use serialport::TTYPort;

use super::device::{DeviceHandle, DeviceOptions, HostClock, LocalDevice, clock, spawn_firmware};
use super::{FrameSink, LinkError};

/// The two ends of a new pseudo-terminal: `(host, device)` (Unix only; elsewhere
/// [`spawn_local_device`](super::spawn_local_device) links the loop by pipes).
///
/// # Errors
/// [`LinkError::Pty`].
#[cfg(unix)]
pub fn open_pty() -> Result<(TTYPort, TTYPort), LinkError> {
    TTYPort::pair().map_err(LinkError::Pty)
}

#[cfg(unix)]
impl FrameSink for TTYPort {}

impl FrameSink for Box<dyn SerialPort> {}

/// The host's end towards [`spawn_pty_device`]'s loop: one end of a pty (Unix) or a pipe.
#[cfg(unix)]
pub type PtyTx = TTYPort;
/// The host's end from [`spawn_pty_device`]'s loop.
#[cfg(unix)]
pub type PtyRx = TTYPort;
/// The host's end towards [`spawn_pty_device`]'s loop: one end of a pty (Unix) or a pipe.
#[cfg(not(unix))]
pub type PtyTx = io::PipeWriter;
/// The host's end from [`spawn_pty_device`]'s loop.
#[cfg(not(unix))]
pub type PtyRx = io::PipeReader;

/// Runs the firmware loop for model `M` in a thread of this process: on a pseudo-terminal
/// (Unix: the bytes cross a real tty, as from a serial device), elsewhere on two pipes
/// ([`spawn_local_device`](super::spawn_local_device)). What `genu stream --port pty` and
/// `genu demo` stream to.
///
/// # Errors
/// [`LinkError::Pty`], [`LinkError::Io`] or [`LinkError::Loop`].
pub fn spawn_pty_device<M: Model + Send + 'static>(
    options: DeviceOptions,
) -> Result<LocalDevice<PtyTx, PtyRx>, LinkError> {
    #[cfg(unix)]
    {
        let (host, device_end) = open_pty()?;
        let handle = spawn_device::<M, _>(device_end, options).map_err(LinkError::Loop)?;
        let tx = host.try_clone_native().map_err(LinkError::Pty)?;
        Ok(LocalDevice {
            tx,
            rx: host,
            handle,
        })
    }
    #[cfg(not(unix))]
    {
        super::spawn_local_device::<M>(options)
    }
}

/// A serial port as the firmware's `embedded-io` link. `read_ready` asks the port how many bytes
/// are waiting, so the loop never blocks on a read.
#[derive(Debug)]
pub struct PortLink<P> {
    port: P,
}

impl<P: SerialPort> PortLink<P> {
    /// Wraps `port`.
    pub fn new(port: P) -> Self {
        Self { port }
    }
}

impl<P> embedded_io::ErrorType for PortLink<P> {
    type Error = io::Error;
}

impl<P: SerialPort> embedded_io::Read for PortLink<P> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, io::Error> {
        match self.port.read(buf) {
            Err(e) if e.kind() == io::ErrorKind::TimedOut => Ok(0),
            other => other,
        }
    }
}

impl<P: SerialPort> embedded_io::ReadReady for PortLink<P> {
    fn read_ready(&mut self) -> Result<bool, io::Error> {
        Ok(self.port.bytes_to_read().map_err(io::Error::from)? > 0)
    }
}

impl<P: SerialPort> embedded_io::Write for PortLink<P> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, io::Error> {
        self.port.write(buf)
    }

    fn flush(&mut self) -> Result<(), io::Error> {
        self.port.flush()
    }
}

/// Runs the firmware loop for model `M` on `port` in a new thread.
///
/// # Errors
/// The loop configuration's range error.
pub fn spawn_device<M, P>(port: P, options: DeviceOptions) -> Result<DeviceHandle, LoopConfigError>
where
    M: Model + Send + 'static,
    P: SerialPort + 'static,
{
    let firmware: Firmware<PortLink<P>, HostClock, M> =
        Firmware::new(PortLink::new(port), clock(options), options.loop_config)?;
    Ok(spawn_firmware(firmware, options.realtime))
}
