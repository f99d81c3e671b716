//! The device link on the host: the firmware loop on a pseudo-terminal, and the host side that
//! drives it.
//!
//! # Tour
//! - [`device`]: the firmware side: [`HostClock`] is the loop's clock, in real time or as fast
//!   as the samples come; [`run_stdio_device`] runs the [`genu_firmware_sim::Firmware`] loop on
//!   this process's stdin/stdout ([`StdioLink`]).
//! - `port` (the `serial` feature): `PortLink` turns a serial port (a real one, or one end of
//!   an `open_pty` pseudo-terminal) into the loop's `embedded-io` link, and `spawn_device` runs
//!   the loop on it in a thread.
//! - [`process`]: a device that is another process on stdin/stdout (`stdio:COMMAND`: a host
//!   loop run by `genu device`, or the Cortex-M4F firmware under QEMU).
//! - [`session`]: the host side. [`Session`] writes frames (each led by a `0x00`, so that a
//!   corrupted predecessor costs only itself), reads and decodes the device's frames in a
//!   thread, uploads a configuration, streams samples with a window of samples in flight, and
//!   collects every answer per sample ([`StreamRecord`]).
//! - [`replay`]: `genu stream`: a stream file replayed, compared with the estimator in-process,
//!   summarised ([`replay::ReplaySummary`]) and written as CSV.
//!
//! The link itself is genu_core::wire's: COBS(postcard ‖ CRC-32) ‖ 0x00.

pub mod device;
#[cfg(feature = "serial")]
pub mod port;
pub mod process;
pub mod replay;
pub mod session;

pub use device::{
    ChannelLink, DeviceHandle, DeviceOptions, HostClock, LocalDevice, StdioLink, run_stdio_device,
    spawn_local_device,
};
#[cfg(all(feature = "serial", unix))]
pub use port::open_pty;
#[cfg(feature = "serial")]
pub use port::{PortLink, PtyRx, PtyTx, spawn_device, spawn_pty_device};
pub use process::{DeviceProcess, ProcessInput, STDIO_PREFIX};
pub use session::{FrameSink, Session, StreamOptions, StreamRecord, TimedSample};

use std::path::PathBuf;

use genu_core::wire::FaultCode;

/// What went wrong on the link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A serial port could not be opened.
    #[cfg(feature = "serial")]
    #[error("{}: cannot open the serial port: {source}", path.display())]
    Open {
        /// The port.
        path: PathBuf,
        /// Why.
        source: serialport::Error,
    },
    /// A pseudo-terminal pair could not be made.
    #[cfg(all(feature = "serial", unix))]
    #[error("cannot create a pseudo-terminal pair: {0}")]
    Pty(serialport::Error),
    /// Reading or writing the port failed.
    #[error("link I/O: {0}")]
    Io(#[from] std::io::Error),
    /// The device did not answer in time.
    #[error("no answer from the device to {what} within {timeout_ms} ms")]
    Timeout {
        /// The request.
        what: &'static str,
        /// How long we waited.
        timeout_ms: u64,
    },
    /// The device refused a request.
    #[error("the device refused {what}: {code} (detail {detail})")]
    Refused {
        /// The request.
        what: &'static str,
        /// The device's fault code.
        code: FaultCode,
        /// The fault's detail.
        detail: u32,
    },
    /// The device speaks another protocol version.
    #[error("the device speaks protocol version {device}, genu speaks {host}")]
    Version {
        /// The device's version.
        device: u16,
        /// Ours.
        host: u16,
    },
    /// The stream's sample rate is outside the firmware's 100–1000 Hz.
    #[error(
        "the stream's sample rate ({rate_hz} Hz, from its median interval) is outside 100–1000 Hz"
    )]
    StreamRate {
        /// The rate found.
        rate_hz: f64,
    },
    /// The configuration could not be encoded.
    #[error("cannot encode the device configuration: {0}")]
    ConfigEncode(String),
    /// The estimates CSV could not be written.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The firmware loop's schedule is out of range.
    #[error("cannot start the firmware loop: {0}")]
    Loop(genu_firmware_sim::LoopConfigError),
    /// The device process could not be started or waited for.
    #[error("device command `{command}`: {source}")]
    Spawn {
        /// The command.
        command: String,
        /// Why.
        source: std::io::Error,
    },
    /// A configuration longer than the protocol can describe.
    #[error("configuration of {0} bytes is too long for the wire")]
    ConfigTooLong(usize),
}
