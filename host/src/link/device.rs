//! The firmware side of a host link: [`PortLink`], [`HostClock`] and [`spawn_device`].

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use genu_firmware_sim::{Clock, Counters, Firmware, LoopConfig, LoopConfigError, Model};
use serialport::SerialPort;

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

/// Cycles per microsecond of [`HostClock::cycles`]: it counts nanoseconds.
pub const HOST_CYCLES_PER_US: u32 = 1000;

/// The firmware's clock on the host. `cycles` counts real nanoseconds (so solve costs and
/// deadlines are real); `now_us` is real time, or, in simulated time, whatever the runner set
/// ([`advance_us`](Self::advance_us)).
#[derive(Debug, Clone, Copy)]
pub struct HostClock {
    start: Instant,
    simulated_us: Option<u64>,
}

impl HostClock {
    /// Real time from now.
    pub fn real() -> Self {
        Self {
            start: Instant::now(),
            simulated_us: None,
        }
    }

    /// Simulated time from 0.
    pub fn simulated() -> Self {
        Self {
            start: Instant::now(),
            simulated_us: Some(0),
        }
    }

    /// Moves simulated time forward (no effect in real time).
    pub fn advance_us(&mut self, dt_us: u64) {
        if let Some(t) = self.simulated_us.as_mut() {
            *t = t.saturating_add(dt_us);
        }
    }
}

impl Clock for HostClock {
    fn now_us(&mut self) -> u64 {
        self.simulated_us
            .unwrap_or_else(|| self.start.elapsed().as_micros() as u64)
    }

    fn cycles(&mut self) -> u32 {
        // Wrapping by design: only differences are used.
        self.start.elapsed().as_nanos() as u32
    }
}

/// How a device thread runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceOptions {
    /// The loop's schedule. Its `deadline_cycles` are nanoseconds ([`HOST_CYCLES_PER_US`]).
    pub loop_config: LoopConfig,
    /// `true`: tick on the real clock at `tick_hz`. `false`: simulated time, one tick (one
    /// period) per queued sample, as fast as samples arrive.
    pub realtime: bool,
}

impl DeviceOptions {
    /// `tick_hz` in simulated time, deadline one period of real time.
    pub fn simulated(tick_hz: u32) -> Self {
        Self {
            loop_config: LoopConfig::new(tick_hz, HOST_CYCLES_PER_US),
            realtime: false,
        }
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
    let thread = thread::spawn(move || run(firmware, &flag, options.realtime));
    Ok(DeviceHandle { stop, thread })
}

fn run<P: SerialPort, M: Model>(
    mut fw: Firmware<PortLink<P>, HostClock, M>,
    stop: &AtomicBool,
    realtime: bool,
) -> Counters {
    let period_us = fw.loop_config().period_us();
    let idle = Duration::from_micros(20);
    let mut next_tick_us = 0u64;
    while !stop.load(Ordering::Relaxed) {
        fw.poll();
        if realtime {
            let now = fw.clock_mut().now_us();
            if now >= next_tick_us {
                fw.tick();
                next_tick_us = next_tick_us.max(now.saturating_sub(period_us)) + period_us;
            } else {
                thread::sleep(idle.min(Duration::from_micros(next_tick_us - now)));
            }
        } else if fw.queued() > 0 {
            fw.tick();
            fw.clock_mut().advance_us(period_us);
        } else {
            thread::sleep(idle);
        }
    }
    *fw.counters()
}
