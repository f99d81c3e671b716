//! Serial ports and pseudo-terminals (the `serial` feature): [`open_pty`] makes a pty pair,
//! [`PortLink`] turns a serial port or one end of a pty into the firmware loop's `embedded-io`
//! link, and [`spawn_device`] runs the loop on it in a thread ([`DeviceHandle`]); a session
//! writes to a [`TTYPort`] as to any [`FrameSink`].

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::{self, JoinHandle};

use genu_firmware_sim::{Counters, Firmware, LoopConfigError, Model};
use serialport::{SerialPort, TTYPort};

use super::device::{DeviceOptions, HostClock, run};
use super::{FrameSink, LinkError};

/// The two ends of a new pseudo-terminal: `(host, device)`.
///
/// # Errors
/// [`LinkError::Pty`].
pub fn open_pty() -> Result<(TTYPort, TTYPort), LinkError> {
    TTYPort::pair().map_err(LinkError::Pty)
}

impl FrameSink for TTYPort {}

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

/// A firmware loop running in a thread; [`stop`](Self::stop) ends it and returns its counters.
#[derive(Debug)]
pub struct DeviceHandle {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Counters>,
}

impl DeviceHandle {
    /// Stops the loop and returns its final counters (`None` if the thread panicked).
    pub fn stop(self) -> Option<Counters> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().ok()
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
    let clock = if options.realtime {
        HostClock::real()
    } else {
        HostClock::simulated()
    };
    let firmware: Firmware<PortLink<P>, HostClock, M> =
        Firmware::new(PortLink::new(port), clock, options.loop_config)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let thread = thread::spawn(move || {
        run(firmware, options.realtime, |_: &mut PortLink<P>| {
            flag.load(Ordering::Relaxed)
        })
    });
    Ok(DeviceHandle { stop, thread })
}
