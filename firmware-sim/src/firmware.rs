//! [`Firmware`]: the fixed-tick loop (link → queue → model → link).

use core::fmt;

use embedded_io::{Read, ReadReady, Write};
use heapless::Deque;

use genu_core::reduced::Sample;
use genu_core::wire::{
    self, ConfigAssembler, EstimateReport, FaultCode, MAX_FRAME_LEN, Message, MessageAccumulator,
    PROTOCOL_VERSION, WireError, estimate_flags, estimate_status,
};

use crate::{Clock, FIRMWARE_VERSION, Model};

/// Samples the input queue holds. At 1 kHz that is 8 ms of slack for a bursty link.
pub const QUEUE_LEN: usize = 8;

/// The largest configuration the device accepts, in bytes (two buffers of this size are kept:
/// the active configuration and the upload in progress). The default estimator's record is
/// 1719 bytes (`genu_core::config::encoded_len(10)`).
pub const CONFIG_CAPACITY: usize = 1720;

/// Bytes read from the link per [`Firmware::poll`] at most, so that a flooding link cannot
/// starve the tick: four of the longest frames.
const POLL_BUDGET: usize = 4 * MAX_FRAME_LEN;

/// Scheduling parameters of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoopConfig {
    /// Tick rate, 100 Hz to 1 kHz; one queued sample is processed per tick.
    pub tick_hz: u32,
    /// A solve that takes more cycles is a deadline miss.
    pub deadline_cycles: u32,
    /// A sample processed more than this many ticks after it was due is stale, unless the model
    /// sets its own limit ([`Model::staleness_us`]).
    pub stale_after_ticks: u32,
    /// A `Stats` message goes out every this many ticks (0: only in answer to `Hello`).
    pub stats_every_ticks: u32,
}

/// Why a [`LoopConfig`] was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopConfigError {
    /// `tick_hz` outside 100–1000.
    TickRate(u32),
    /// `deadline_cycles` is 0.
    ZeroDeadline,
}

impl fmt::Display for LoopConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TickRate(hz) => write!(f, "tick rate {hz} Hz outside 100–1000 Hz"),
            Self::ZeroDeadline => f.write_str("deadline of 0 cycles"),
        }
    }
}

impl core::error::Error for LoopConfigError {}

impl LoopConfig {
    /// `tick_hz` with a deadline of one tick at `cycles_per_us` cycles per microsecond, stale
    /// after 4 ticks, `Stats` every second.
    pub const fn new(tick_hz: u32, cycles_per_us: u32) -> Self {
        let period_us = 1_000_000 / if tick_hz == 0 { 1 } else { tick_hz };
        Self {
            tick_hz,
            deadline_cycles: period_us.saturating_mul(cycles_per_us),
            stale_after_ticks: 4,
            stats_every_ticks: tick_hz,
        }
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`LoopConfigError`] naming the bad field.
    pub fn validate(&self) -> Result<(), LoopConfigError> {
        if !(100..=1000).contains(&self.tick_hz) {
            return Err(LoopConfigError::TickRate(self.tick_hz));
        }
        if self.deadline_cycles == 0 {
            return Err(LoopConfigError::ZeroDeadline);
        }
        Ok(())
    }

    /// The tick period in microseconds.
    pub const fn period_us(&self) -> u64 {
        1_000_000 / if self.tick_hz == 0 { 1 } else { self.tick_hz } as u64
    }
}

/// The loop's counters since boot (each wraps). The first six go out in `Stats`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Frames rejected by their CRC.
    pub crc_errors: u32,
    /// Frames rejected otherwise (COBS, truncated, undecodable, over-long, or a device → host
    /// message sent to the device).
    pub decode_errors: u32,
    /// Samples discarded because the queue was full.
    pub dropped: u32,
    /// Samples that arrived more than one tick after they were due.
    pub late: u32,
    /// Solves over `deadline_cycles`.
    pub deadline_misses: u32,
    /// Samples answered with the held estimate (waited too long, or `seq` did not advance).
    pub stale_samples: u32,
    /// Samples taken into the queue.
    pub samples_received: u32,
    /// Samples solved by the model.
    pub samples_solved: u32,
    /// Estimates written to the link.
    pub estimates_sent: u32,
    /// Frames that could not be written (link error); they are dropped.
    pub tx_errors: u32,
    /// Read errors of the link; the accumulator was reset after each.
    pub rx_errors: u32,
    /// Ticks run.
    pub ticks: u32,
    /// `Hello`s answered (a host opening or closing a session; a test harness watches it).
    pub hellos: u32,
}

impl Counters {
    /// The `Stats` message of these counters.
    pub fn to_message(&self) -> Message {
        Message::Stats {
            crc_errors: self.crc_errors,
            decode_errors: self.decode_errors,
            dropped: self.dropped,
            late: self.late,
            deadline_misses: self.deadline_misses,
            stale_samples: self.stale_samples,
        }
    }
}

/// A sample waiting in the queue.
#[derive(Debug, Clone, Copy)]
struct Queued {
    seq: u32,
    sample: Sample,
    /// Device time at which the stream's schedule says it was due.
    due_us: u64,
}

/// The schedule of the stream: the device time at which a sample's `time_us` falls due.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    device_us: u64,
    sample_us: u64,
}

/// The firmware loop over a link `L` and a clock `C`, running model `M`.
///
/// Call [`poll`](Self::poll) whenever the link may have bytes (or from the receive interrupt's
/// bottom half) and [`tick`](Self::tick) once per period. Neither blocks nor panics; link
/// errors are counted and the frame in progress is dropped, so the stream resynchronises on the
/// next `0x00`.
#[derive(Debug)]
pub struct Firmware<L, C, M> {
    link: L,
    clock: C,
    config: LoopConfig,
    rx: MessageAccumulator,
    queue: Deque<Queued, QUEUE_LEN>,
    upload: ConfigAssembler<CONFIG_CAPACITY>,
    model: Option<M>,
    held: Option<EstimateReport>,
    last_seq: Option<u32>,
    anchor: Option<Anchor>,
    counters: Counters,
}

impl<L, C, M> Firmware<L, C, M>
where
    L: Read + ReadReady + Write,
    C: Clock,
    M: Model,
{
    /// A loop with no configuration: samples are answered `NOT_CONFIGURED` until one is
    /// uploaded.
    ///
    /// # Errors
    /// [`LoopConfigError`] when `config` is out of range.
    pub fn new(link: L, clock: C, config: LoopConfig) -> Result<Self, LoopConfigError> {
        config.validate()?;
        Ok(Self {
            link,
            clock,
            config,
            rx: MessageAccumulator::new(),
            queue: Deque::new(),
            upload: ConfigAssembler::new(),
            model: None,
            held: None,
            last_seq: None,
            anchor: None,
            counters: Counters::default(),
        })
    }

    /// The counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The loop's scheduling parameters.
    pub fn loop_config(&self) -> &LoopConfig {
        &self.config
    }

    /// The link (e.g. the host side of a [`MemLink`](crate::MemLink)).
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// The clock (e.g. to advance a [`SimClock`](crate::SimClock)).
    pub fn clock_mut(&mut self) -> &mut C {
        &mut self.clock
    }

    /// `config_version` of the active configuration, if any.
    pub fn config_version(&self) -> Option<u16> {
        self.upload.accepted_version()
    }

    /// Samples waiting in the queue.
    pub fn queued(&self) -> usize {
        self.queue.len()
    }

    /// Reads what the link has (at most a few frames' worth) and handles each complete frame:
    /// samples are queued, everything else is answered at once.
    pub fn poll(&mut self) {
        let mut budget = POLL_BUDGET;
        let mut buf = [0u8; 64];
        while budget > 0 {
            match self.link.read_ready() {
                Ok(true) => {}
                Ok(false) => break,
                Err(_) => {
                    self.link_error();
                    break;
                }
            }
            let want = budget.min(buf.len());
            let Some(chunk) = buf.get_mut(..want) else {
                break;
            };
            let n = match self.link.read(chunk) {
                Ok(0) => break,
                Ok(n) => n.min(want),
                Err(_) => {
                    self.link_error();
                    break;
                }
            };
            budget = budget.saturating_sub(n);
            for &byte in buf.get(..n).unwrap_or(&[]) {
                if let Some(frame) = self.rx.push(byte) {
                    self.handle_frame(frame);
                }
            }
        }
    }

    /// One period: processes the oldest queued sample (if any) and sends `Stats` when due.
    pub fn tick(&mut self) {
        self.counters.ticks = self.counters.ticks.wrapping_add(1);
        if let Some(queued) = self.queue.pop_front() {
            self.process(queued);
        }
        let every = self.config.stats_every_ticks;
        if every > 0 && self.counters.ticks.is_multiple_of(every) {
            let stats = self.counters.to_message();
            self.send(&stats);
        }
    }

    fn link_error(&mut self) {
        self.counters.rx_errors = self.counters.rx_errors.wrapping_add(1);
        self.rx.reset();
    }

    fn handle_frame(&mut self, frame: Result<Message, WireError>) {
        let message = match frame {
            Ok(message) => message,
            Err(WireError::Crc) => {
                self.counters.crc_errors = self.counters.crc_errors.wrapping_add(1);
                self.fault(FaultCode::BadCrc, self.counters.crc_errors);
                return;
            }
            Err(_) => {
                self.counters.decode_errors = self.counters.decode_errors.wrapping_add(1);
                self.fault(FaultCode::Undecodable, 0);
                return;
            }
        };
        match message {
            Message::Hello { protocol_version } => {
                self.counters.hellos = self.counters.hellos.wrapping_add(1);
                if protocol_version == PROTOCOL_VERSION {
                    self.send_version();
                    let stats = self.counters.to_message();
                    self.send(&stats);
                } else {
                    self.fault(FaultCode::BadVersion, u32::from(PROTOCOL_VERSION));
                }
            }
            Message::ConfigBegin {
                total_len,
                crc32,
                config_version,
            } => {
                if let Err(code) = self.upload.begin(total_len, crc32, config_version) {
                    self.fault(code, CONFIG_CAPACITY as u32);
                }
            }
            Message::ConfigChunk { offset, data } => {
                let received = self.upload.received_len().unwrap_or(0) as u32;
                if let Err(code) = self.upload.chunk(offset, &data) {
                    self.fault(code, received);
                }
            }
            Message::ConfigCommit => self.commit(),
            Message::Sample {
                seq,
                time_us,
                sample,
            } => self.enqueue(seq, time_us, sample),
            Message::Version { .. }
            | Message::Estimate(_)
            | Message::Stats { .. }
            | Message::Fault { .. } => {
                self.counters.decode_errors = self.counters.decode_errors.wrapping_add(1);
                self.fault(FaultCode::Undecodable, 0);
            }
        }
    }

    // Out of line: the new configuration and model are built in this frame, which must not
    // add to the stack of every poll.
    #[inline(never)]
    fn commit(&mut self) {
        let received = self.upload.received_len().unwrap_or(0) as u32;
        let mut detail = 0u32;
        // The model is built in place (`Model::configure` leaves it untouched on error).
        let model = &mut self.model;
        let result = self
            .upload
            .commit_with(|bytes| match M::configure(model, bytes) {
                Ok(()) => Ok(()),
                Err(code) => {
                    detail = code;
                    Err(FaultCode::ConfigInvalid)
                }
            });
        match result {
            Ok(_) => {
                // A new model starts a new stream: no held estimate, no schedule, queue emptied
                // (its samples were meant for the old configuration).
                self.held = None;
                self.last_seq = None;
                self.anchor = None;
                self.queue.clear();
                self.send_version();
            }
            Err(FaultCode::ConfigInvalid) => self.fault(FaultCode::ConfigInvalid, detail),
            Err(FaultCode::ConfigCrc) => self.fault(FaultCode::ConfigCrc, 0),
            Err(code) => self.fault(code, received),
        }
    }

    fn enqueue(&mut self, seq: u32, time_us: u64, sample: Sample) {
        let now = self.clock.now_us();
        self.counters.samples_received = self.counters.samples_received.wrapping_add(1);
        let period = self.config.period_us();
        let anchor = *self.anchor.get_or_insert(Anchor {
            device_us: now,
            sample_us: time_us,
        });
        let due_us = anchor
            .device_us
            .saturating_add(time_us.saturating_sub(anchor.sample_us));
        if now > due_us.saturating_add(period) {
            self.counters.late = self.counters.late.wrapping_add(1);
        }
        let queued = Queued {
            seq,
            sample,
            due_us,
        };
        if self.queue.push_back(queued).is_err() {
            self.counters.dropped = self.counters.dropped.wrapping_add(1);
        }
    }

    fn process(&mut self, queued: Queued) {
        let now = self.clock.now_us();
        let Some(model) = self.model.as_mut() else {
            self.send_estimate(EstimateReport {
                seq: queued.seq,
                status: estimate_status::NOT_CONFIGURED,
                ..EstimateReport::default()
            });
            return;
        };
        let staleness_us = model.staleness_us().unwrap_or_else(|| {
            u64::from(self.config.stale_after_ticks).saturating_mul(self.config.period_us())
        });
        let age_us = now.saturating_sub(queued.due_us);
        let advances = self.last_seq.is_none_or(|last| seq_after(queued.seq, last));
        let fresh = advances && age_us <= staleness_us;
        let (output, cycles) = if fresh {
            let start = self.clock.cycles();
            let mut output = model.step(&queued.sample);
            let cycles = self.clock.cycles().wrapping_sub(start);
            self.counters.samples_solved = self.counters.samples_solved.wrapping_add(1);
            if cycles > self.config.deadline_cycles {
                self.counters.deadline_misses = self.counters.deadline_misses.wrapping_add(1);
                output.flags |= estimate_flags::DEADLINE_MISSED;
            }
            self.held = Some(output);
            self.last_seq = Some(queued.seq);
            (output, cycles)
        } else {
            self.counters.stale_samples = self.counters.stale_samples.wrapping_add(1);
            // Hold the last estimate; with none yet, an all-zero one that says so.
            let mut output = self.held.unwrap_or(EstimateReport {
                status: estimate_status::SAMPLE_REJECTED,
                ..EstimateReport::default()
            });
            output.flags =
                (output.flags & !estimate_flags::DEADLINE_MISSED) | estimate_flags::STALE;
            output.iterations = 0;
            (output, 0)
        };
        self.send_estimate(EstimateReport {
            seq: queued.seq,
            solve_cycles: cycles,
            ..output
        });
    }

    fn send_estimate(&mut self, estimate: EstimateReport) {
        if self.send(&Message::Estimate(estimate)) {
            self.counters.estimates_sent = self.counters.estimates_sent.wrapping_add(1);
        }
    }

    fn send_version(&mut self) {
        let version = Message::Version {
            protocol_version: PROTOCOL_VERSION,
            firmware_version: FIRMWARE_VERSION,
            config_version: self.upload.accepted_version().unwrap_or(0),
        };
        self.send(&version);
    }

    fn fault(&mut self, code: FaultCode, detail: u32) {
        self.send(&Message::Fault { code, detail });
    }

    /// Encodes and writes one frame; a failure is counted and the frame dropped.
    fn send(&mut self, message: &Message) -> bool {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let ok = match wire::encode(message, &mut buf) {
            Ok(frame) => write_frame(&mut self.link, frame),
            Err(_) => false,
        };
        if !ok {
            self.counters.tx_errors = self.counters.tx_errors.wrapping_add(1);
        }
        ok
    }
}

/// `write_all` without its panic on `Ok(0)`: a writer that takes nothing fails the frame.
fn write_frame<W: Write>(link: &mut W, mut frame: &[u8]) -> bool {
    while !frame.is_empty() {
        match link.write(frame) {
            Ok(0) | Err(_) => return false,
            Ok(n) => frame = frame.get(n..).unwrap_or(&[]),
        }
    }
    link.flush().is_ok()
}

/// Whether `seq` comes after `last` in wrapping sequence space (within half the range).
fn seq_after(seq: u32, last: u32) -> bool {
    let d = seq.wrapping_sub(last);
    d != 0 && d < (1 << 31)
}

#[cfg(test)]
mod tests;
