//! The host side of a device link: [`Session`].

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use genu_core::reduced::Sample;
use genu_core::wire::{
    self, CONFIG_CHUNK_LEN, CRC, EstimateReport, MAX_FRAME_LEN, Message, MessageAccumulator,
    PROTOCOL_VERSION, WireError,
};

use super::LinkError;
use crate::device::fault_injector::FaultInjector;

/// Where a session writes its frames. `finish` pushes out anything held back (a
/// [`FaultInjector`]'s delayed frame) at the end of a stream.
pub trait FrameSink: Write {
    /// Sends whatever is still held.
    ///
    /// # Errors
    /// The writer's error.
    fn finish(&mut self) -> io::Result<()> {
        self.flush()
    }
}

impl<W: Write> FrameSink for FaultInjector<W> {
    fn finish(&mut self) -> io::Result<()> {
        self.release()
    }
}

/// One sample of a stream as it is sent: its time and the sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedSample {
    /// Acquisition time in microseconds.
    pub time_us: u64,
    /// Flexion and knee load.
    pub sample: Sample,
}

/// How [`Session::stream`] paces the samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamOptions {
    /// Samples sent but not answered at most (keep it at or below the device's
    /// `stale_after_ticks`, so that queued samples do not go stale).
    pub window: usize,
    /// Send each sample at its own time (`time_us` from the first), not as fast as answered.
    pub realtime: bool,
    /// With no answer for this long, the samples in flight are given up for lost.
    pub answer_timeout: Duration,
}

impl Default for StreamOptions {
    fn default() -> Self {
        Self {
            window: 4,
            realtime: false,
            answer_timeout: Duration::from_millis(200),
        }
    }
}

/// Everything a stream brought back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StreamRecord {
    /// Per sample (index = `seq`), every estimate received for it, in arrival order: none if
    /// it was lost, two or more if the link duplicated or reordered it (the extra ones are
    /// flagged `STALE`).
    pub answers: Vec<Vec<EstimateReport>>,
    /// Samples written.
    pub samples_sent: u64,
    /// The last `Stats` the device sent.
    pub device_stats: Option<Message>,
    /// `Fault`s the device sent.
    pub faults: Vec<Message>,
    /// Times the window was given up after [`StreamOptions::answer_timeout`].
    pub timeouts: u64,
}

impl StreamRecord {
    /// Samples with at least one answer.
    pub fn answered(&self) -> usize {
        self.answers.iter().filter(|a| !a.is_empty()).count()
    }

    /// Estimates received in all.
    pub fn estimates_received(&self) -> usize {
        self.answers.iter().map(Vec::len).sum()
    }
}

/// Frames received by the host that it could not use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HostCounters {
    /// Frames that failed their CRC.
    pub crc_errors: u64,
    /// Frames rejected otherwise.
    pub decode_errors: u64,
}

/// The host end of a device link: frames out through `W`, frames in from a reader thread.
#[derive(Debug)]
pub struct Session<W> {
    tx: W,
    rx: Receiver<Result<Message, WireError>>,
    stop: Arc<AtomicBool>,
    reader: Option<JoinHandle<()>>,
    counters: HostCounters,
}

impl<W: FrameSink> Session<W> {
    /// A session writing to `tx` and reading `port` (in a thread).
    pub fn new<R: Read + Send + 'static>(tx: W, port: R) -> Self {
        let (sender, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let reader = thread::spawn(move || {
            let mut port = port;
            let mut acc = MessageAccumulator::new();
            let mut buf = [0u8; 512];
            while !flag.load(Ordering::Relaxed) {
                let n = match port.read(&mut buf) {
                    Ok(0) => continue,
                    Ok(n) => n,
                    Err(e) if e.kind() == io::ErrorKind::TimedOut => continue,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                    Err(_) => break,
                };
                for item in acc.feed(&buf[..n]) {
                    if sender.send(item).is_err() {
                        return;
                    }
                }
            }
        });
        Self {
            tx,
            rx,
            stop,
            reader: Some(reader),
            counters: HostCounters::default(),
        }
    }

    /// Frames the host rejected.
    pub fn counters(&self) -> HostCounters {
        self.counters
    }

    /// The writer (e.g. a [`FaultInjector`] to read its counts).
    pub fn tx_mut(&mut self) -> &mut W {
        &mut self.tx
    }

    /// Writes one message as `0x00 ‖ frame`, in one `write` call.
    ///
    /// # Errors
    /// [`LinkError::Io`].
    pub fn send(&mut self, message: &Message) -> Result<(), LinkError> {
        let mut buf = [0u8; MAX_FRAME_LEN + 1];
        let (lead, rest) = buf.split_at_mut(1);
        lead[0] = 0;
        let len = wire::encode(message, rest)
            .map_err(|e| io::Error::other(e.to_string()))?
            .len();
        self.tx.write_all(&buf[..=len])?;
        Ok(())
    }

    /// The next message within `timeout`; frames that fail to decode are counted and skipped.
    pub fn recv(&mut self, timeout: Duration) -> Option<Message> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(Ok(message)) => return Some(message),
                Ok(Err(WireError::Crc)) => self.counters.crc_errors += 1,
                Ok(Err(_)) => self.counters.decode_errors += 1,
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return None,
            }
        }
    }

    /// `Hello`: returns the device's `Version` and the `Stats` that follows it. Messages that
    /// arrive before them (estimates still in flight) are skipped.
    ///
    /// # Errors
    /// [`LinkError::Version`], [`LinkError::Timeout`], [`LinkError::Io`].
    pub fn hello(&mut self, timeout: Duration) -> Result<(Message, Message), LinkError> {
        self.send(&Message::Hello {
            protocol_version: PROTOCOL_VERSION,
        })?;
        let deadline = Instant::now() + timeout;
        let mut version = None;
        while let Some(message) = self.recv(deadline.saturating_duration_since(Instant::now())) {
            match message {
                Message::Version {
                    protocol_version, ..
                } if protocol_version != PROTOCOL_VERSION => {
                    return Err(LinkError::Version {
                        device: protocol_version,
                        host: PROTOCOL_VERSION,
                    });
                }
                Message::Fault {
                    code: wire::FaultCode::BadVersion,
                    detail,
                } => {
                    return Err(LinkError::Version {
                        device: detail as u16,
                        host: PROTOCOL_VERSION,
                    });
                }
                Message::Version { .. } => version = Some(message),
                Message::Stats { .. } if version.is_some() => {
                    if let Some(version) = version.take() {
                        return Ok((version, message));
                    }
                }
                _ => {}
            }
        }
        Err(LinkError::Timeout {
            what: "Hello",
            timeout_ms: timeout.as_millis() as u64,
        })
    }

    /// Uploads a configuration (`ConfigBegin`, chunks, `ConfigCommit`) and waits for the
    /// device's `Version` carrying `config_version`.
    ///
    /// # Errors
    /// [`LinkError::Refused`] with the device's fault, [`LinkError::Timeout`],
    /// [`LinkError::ConfigTooLong`], [`LinkError::Io`].
    pub fn upload_config(
        &mut self,
        bytes: &[u8],
        config_version: u16,
        timeout: Duration,
    ) -> Result<(), LinkError> {
        let total_len =
            u32::try_from(bytes.len()).map_err(|_| LinkError::ConfigTooLong(bytes.len()))?;
        self.send(&Message::ConfigBegin {
            total_len,
            crc32: CRC.checksum(bytes),
            config_version,
        })?;
        for (i, chunk) in bytes.chunks(CONFIG_CHUNK_LEN).enumerate() {
            let data = heapless::Vec::from_slice(chunk)
                .map_err(|_| LinkError::ConfigTooLong(bytes.len()))?;
            self.send(&Message::ConfigChunk {
                offset: (i * CONFIG_CHUNK_LEN) as u32,
                data,
            })?;
        }
        self.send(&Message::ConfigCommit)?;
        self.tx.finish()?;
        let deadline = Instant::now() + timeout;
        while let Some(message) = self.recv(deadline.saturating_duration_since(Instant::now())) {
            match message {
                Message::Version {
                    config_version: v, ..
                } if v == config_version => return Ok(()),
                Message::Fault { code, detail } => {
                    return Err(LinkError::Refused {
                        what: "the configuration",
                        code,
                        detail,
                    });
                }
                _ => {}
            }
        }
        Err(LinkError::Timeout {
            what: "the configuration upload",
            timeout_ms: timeout.as_millis() as u64,
        })
    }

    /// Streams `samples` (`seq` = index) and collects the answers; `progress` gets the number
    /// of samples sent so far.
    ///
    /// # Errors
    /// [`LinkError::Io`]; lost samples are not errors (they have no answer in the record).
    pub fn stream(
        &mut self,
        samples: &[TimedSample],
        options: &StreamOptions,
        progress: &mut dyn FnMut(u64),
    ) -> Result<StreamRecord, LinkError> {
        let mut record = StreamRecord {
            answers: vec![Vec::new(); samples.len()],
            ..StreamRecord::default()
        };
        let mut in_flight: VecDeque<u32> = VecDeque::new();
        let start = Instant::now();
        let t0_us = samples.first().map_or(0, |s| s.time_us);
        let window = options.window.max(1);
        for (i, sample) in samples.iter().enumerate() {
            let seq = i as u32;
            if options.realtime {
                let due = start + Duration::from_micros(sample.time_us.saturating_sub(t0_us));
                while Instant::now() < due {
                    self.take_answers(&mut record, &mut in_flight, Duration::ZERO);
                    thread::sleep(
                        due.saturating_duration_since(Instant::now())
                            .min(Duration::from_micros(200)),
                    );
                }
            }
            while in_flight.len() >= window {
                if !self.take_answers(&mut record, &mut in_flight, options.answer_timeout) {
                    record.timeouts += 1;
                    in_flight.clear();
                }
            }
            self.send(&Message::Sample {
                seq,
                time_us: sample.time_us,
                sample: sample.sample,
            })?;
            record.samples_sent += 1;
            in_flight.push_back(seq);
            self.take_answers(&mut record, &mut in_flight, Duration::ZERO);
            progress(record.samples_sent);
        }
        self.tx.finish()?;
        // Drain: wait for the last answers until the link is quiet.
        while self.take_answers(&mut record, &mut in_flight, options.answer_timeout) {}
        Ok(record)
    }

    /// Receives for up to `timeout` (at least one message, then whatever is already there);
    /// returns whether anything arrived.
    fn take_answers(
        &mut self,
        record: &mut StreamRecord,
        in_flight: &mut VecDeque<u32>,
        timeout: Duration,
    ) -> bool {
        let mut any = false;
        let mut wait = timeout;
        while let Some(message) = self.recv(wait) {
            any = true;
            wait = Duration::ZERO;
            match message {
                Message::Estimate(estimate) => {
                    // The device answers in order: everything up to `seq` is settled.
                    while in_flight.front().is_some_and(|&s| s <= estimate.seq) {
                        in_flight.pop_front();
                    }
                    if let Some(answers) = record.answers.get_mut(estimate.seq as usize) {
                        answers.push(estimate);
                    }
                }
                Message::Stats { .. } => record.device_stats = Some(message),
                Message::Fault { .. } => record.faults.push(message),
                _ => {}
            }
        }
        any
    }
}

impl<W> Drop for Session<W> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(reader) = self.reader.take() {
            // The reader wakes within its port timeout.
            let _ = reader.join();
        }
    }
}
