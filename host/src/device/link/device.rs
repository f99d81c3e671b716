//! The firmware side of a host link: [`HostClock`], [`DeviceOptions`], [`ChannelLink`] (the
//! loop's link over any blocking byte source and sink) with [`run_stdio_device`] (the loop on
//! this process's stdin/stdout) and [`spawn_local_device`] (the loop in a thread, on two
//! pipes). The loop on a serial port or a pty is `super::port`'s.

use std::collections::VecDeque;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use genu_firmware_sim::{Clock, Counters, Firmware, LoopConfig, LoopConfigError, Model};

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

/// A firmware link over a blocking byte source and sink: a thread reads the source into a
/// channel, so `read_ready` never blocks; frames go to the sink, flushed per frame.
/// [`StdioLink`] is this process's stdin/stdout; [`spawn_local_device`] runs one on a pair of
/// pipes.
#[derive(Debug)]
pub struct ChannelLink<W> {
    rx: mpsc::Receiver<Vec<u8>>,
    pending: VecDeque<u8>,
    closed: bool,
    out: W,
}

/// The firmware's link on this process's stdin and stdout (`genu device`).
pub type StdioLink = ChannelLink<io::Stdout>;

impl<W> ChannelLink<W> {
    /// Starts the reader thread on `source`; frames are written to `out`.
    pub fn new<R: io::Read + Send + 'static>(mut source: R, out: W) -> Self {
        let (tx, rx) = mpsc::channel();
        thread::spawn(move || {
            let mut buf = [0u8; 512];
            loop {
                match source.read(&mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => {
                        if tx.send(buf[..n].to_vec()).is_err() {
                            return;
                        }
                    }
                }
            }
        });
        Self {
            rx,
            pending: VecDeque::new(),
            closed: false,
            out,
        }
    }

    /// Whether the source has ended and every byte of it was read.
    pub fn is_closed(&self) -> bool {
        self.closed && self.pending.is_empty()
    }

    fn fill(&mut self) {
        loop {
            match self.rx.try_recv() {
                Ok(chunk) => self.pending.extend(chunk),
                Err(mpsc::TryRecvError::Empty) => return,
                Err(mpsc::TryRecvError::Disconnected) => {
                    self.closed = true;
                    return;
                }
            }
        }
    }
}

impl StdioLink {
    /// The link on this process's stdin and stdout.
    pub fn stdio() -> Self {
        Self::new(io::stdin(), io::stdout())
    }
}

impl<W> embedded_io::ErrorType for ChannelLink<W> {
    type Error = io::Error;
}

impl<W> embedded_io::Read for ChannelLink<W> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, io::Error> {
        self.fill();
        let n = buf.len().min(self.pending.len());
        for (slot, byte) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

impl<W> embedded_io::ReadReady for ChannelLink<W> {
    fn read_ready(&mut self) -> Result<bool, io::Error> {
        self.fill();
        Ok(!self.pending.is_empty())
    }
}

impl<W: io::Write> embedded_io::Write for ChannelLink<W> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, io::Error> {
        self.out.write(buf)
    }

    fn flush(&mut self) -> Result<(), io::Error> {
        self.out.flush()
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

/// Runs `firmware` in a new thread until [`DeviceHandle::stop`].
pub(super) fn spawn_firmware<L, M>(
    firmware: Firmware<L, HostClock, M>,
    realtime: bool,
) -> DeviceHandle
where
    L: embedded_io::Read + embedded_io::ReadReady + embedded_io::Write + Send + 'static,
    M: Model + Send + 'static,
{
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let thread =
        thread::spawn(move || run(firmware, realtime, |_: &mut L| flag.load(Ordering::Relaxed)));
    DeviceHandle { stop, thread }
}

/// The clock `options` asks for.
pub(super) fn clock(options: DeviceOptions) -> HostClock {
    if options.realtime {
        HostClock::real()
    } else {
        HostClock::simulated()
    }
}

/// The host's ends of a firmware loop run in this process ([`spawn_local_device`] on pipes,
/// `spawn_pty_device` on a pseudo-terminal where there is one): frames written to `tx` reach
/// the loop; the loop's frames are read from `rx`.
#[derive(Debug)]
pub struct LocalDevice<T = io::PipeWriter, R = io::PipeReader> {
    /// Towards the device.
    pub tx: T,
    /// From the device.
    pub rx: R,
    /// The loop's thread.
    pub handle: DeviceHandle,
}

impl super::FrameSink for io::PipeWriter {}

/// Runs the firmware loop for model `M` in a thread of this process, linked to the host by two
/// pipes: where there are no pseudo-terminals, `genu stream --port pty` and `genu demo`.
/// Portable (`std::io::pipe`); no serial port involved.
///
/// # Errors
/// [`LinkError::Io`](super::LinkError::Io) when a pipe cannot be made, or the loop
/// configuration's range error as [`LinkError::Loop`](super::LinkError::Loop).
pub fn spawn_local_device<M: Model + Send + 'static>(
    options: DeviceOptions,
) -> Result<LocalDevice, super::LinkError> {
    let (device_rx, tx) = io::pipe()?;
    let (rx, device_tx) = io::pipe()?;
    let link = ChannelLink::new(device_rx, device_tx);
    let firmware: Firmware<ChannelLink<io::PipeWriter>, HostClock, M> =
        Firmware::new(link, clock(options), options.loop_config).map_err(super::LinkError::Loop)?;
    Ok(LocalDevice {
        tx,
        rx,
        handle: spawn_firmware(firmware, options.realtime),
    })
}

/// Runs the firmware loop for model `M` on stdin/stdout until stdin ends (what `genu device`
/// does, for `genu stream --port stdio:COMMAND`); returns the final counters.
///
/// # Errors
/// The loop configuration's range error.
pub fn run_stdio_device<M: Model>(options: DeviceOptions) -> Result<Counters, LoopConfigError> {
    let firmware: Firmware<StdioLink, HostClock, M> =
        Firmware::new(StdioLink::stdio(), clock(options), options.loop_config)?;
    Ok(run(firmware, options.realtime, |link: &mut StdioLink| {
        link.is_closed()
    }))
}

/// The loop of a host device: poll, and tick on the real clock or once per queued sample in
/// simulated time, until `done` says the link is finished (and the queue is empty).
pub(super) fn run<L, M>(
    mut fw: Firmware<L, HostClock, M>,
    realtime: bool,
    mut done: impl FnMut(&mut L) -> bool,
) -> Counters
where
    L: embedded_io::Read + embedded_io::ReadReady + embedded_io::Write,
    M: Model,
{
    let period_us = fw.loop_config().period_us();
    let idle = Duration::from_micros(20);
    let mut next_tick_us = 0u64;
    while !(done(fw.link_mut()) && fw.queued() == 0) {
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
