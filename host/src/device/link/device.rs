//! The firmware side of a host link: [`HostClock`], [`DeviceOptions`], and [`StdioLink`] with
//! [`run_stdio_device`] (the loop on this process's stdin/stdout). The loop on a serial port
//! or a pty is `super::port`'s.

use std::collections::VecDeque;
use std::io::{self, Read as _, Write as _};
use std::sync::mpsc;
use std::thread;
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

/// The firmware's link on this process's stdin and stdout: a thread reads stdin (which blocks)
/// into a channel, so `read_ready` never blocks; frames go to stdout, flushed per frame.
#[derive(Debug)]
pub struct StdioLink {
    rx: mpsc::Receiver<Vec<u8>>,
    pending: VecDeque<u8>,
    closed: bool,
    out: io::Stdout,
}

impl StdioLink {
    /// Starts the stdin reader.
    pub fn new() -> Self {
        let (tx, rx) = mpsc::channel();
        thread::spawn(move || {
            let mut stdin = io::stdin().lock();
            let mut buf = [0u8; 512];
            loop {
                match stdin.read(&mut buf) {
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
            out: io::stdout(),
        }
    }

    /// Whether stdin has ended and every byte of it was read.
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

impl Default for StdioLink {
    fn default() -> Self {
        Self::new()
    }
}

impl embedded_io::ErrorType for StdioLink {
    type Error = io::Error;
}

impl embedded_io::Read for StdioLink {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, io::Error> {
        self.fill();
        let n = buf.len().min(self.pending.len());
        for (slot, byte) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

impl embedded_io::ReadReady for StdioLink {
    fn read_ready(&mut self) -> Result<bool, io::Error> {
        self.fill();
        Ok(!self.pending.is_empty())
    }
}

impl embedded_io::Write for StdioLink {
    fn write(&mut self, buf: &[u8]) -> Result<usize, io::Error> {
        self.out.write(buf)
    }

    fn flush(&mut self) -> Result<(), io::Error> {
        self.out.flush()
    }
}

/// Runs the firmware loop for model `M` on stdin/stdout until stdin ends (what `genu device`
/// does, for `genu stream --port stdio:COMMAND`); returns the final counters.
///
/// # Errors
/// The loop configuration's range error.
pub fn run_stdio_device<M: Model>(options: DeviceOptions) -> Result<Counters, LoopConfigError> {
    let clock = if options.realtime {
        HostClock::real()
    } else {
        HostClock::simulated()
    };
    let firmware: Firmware<StdioLink, HostClock, M> =
        Firmware::new(StdioLink::new(), clock, options.loop_config)?;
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
