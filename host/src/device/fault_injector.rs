//! A seeded fault injector for a framed byte link: drop, bit flip, truncate, duplicate, delay.
//!
//! [`FaultInjector`] wraps a [`std::io::Write`] and treats **each `write` call as one frame**
//! (the way genu's host session and the firmware loop write: one call per frame). With
//! probability [`FaultRates::total`] a frame gets exactly one fault, picked in proportion to the
//! rates:
//! - **drop**: nothing is sent;
//! - **bit flip**: one uniformly chosen bit of the frame is inverted;
//! - **truncate**: only the first `k` bytes go out, `k` uniform in `1..=len − 2`: the end
//!   delimiter and at least one byte before it are lost (cutting the delimiter alone would
//!   not damage a frame whose successor starts with `0x00`); the receiver resynchronises at
//!   the next `0x00`;
//! - **duplicate**: the frame is sent twice;
//! - **delay**: the frame is held and sent after the next frame (a reordering by one).
//!
//! The generator is SplitMix64 (the crate's `test_rng`), so a seed reproduces a run exactly.
//! [`FaultCounts`] records what was done, so a test can account for every frame.

use std::io::{self, Write};

use crate::test_rng::Rng;

/// Per-frame probabilities of each fault; their sum must be at most 1.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FaultRates {
    /// Probability that a frame is dropped.
    pub drop: f64,
    /// Probability that one bit of a frame is flipped.
    pub bit_flip: f64,
    /// Probability that a frame is cut short.
    pub truncate: f64,
    /// Probability that a frame is sent twice.
    pub duplicate: f64,
    /// Probability that a frame is held back behind the next one.
    pub delay: f64,
}

impl FaultRates {
    /// `total` spread evenly over the five faults.
    pub fn uniform(total: f64) -> Self {
        let each = total / 5.0;
        Self {
            drop: each,
            bit_flip: each,
            truncate: each,
            duplicate: each,
            delay: each,
        }
    }

    /// The probability that a frame gets a fault.
    pub fn total(&self) -> f64 {
        self.drop + self.bit_flip + self.truncate + self.duplicate + self.delay
    }
}

/// What the injector did, per fault (frames affected).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultCounts {
    /// Frames seen (every `write` call).
    pub frames: u64,
    /// Frames dropped.
    pub dropped: u64,
    /// Frames with one bit flipped.
    pub bit_flipped: u64,
    /// Frames cut short.
    pub truncated: u64,
    /// Frames sent twice.
    pub duplicated: u64,
    /// Frames held behind the next one.
    pub delayed: u64,
}

impl FaultCounts {
    /// Frames that did not reach the receiver intact: dropped, flipped or truncated.
    pub fn destroyed(&self) -> u64 {
        self.dropped + self.bit_flipped + self.truncated
    }
}

/// The fault applied to one frame, as [`FaultInjector::last_fault`] reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Sent intact.
    None,
    /// Not sent.
    Drop,
    /// Sent with bit `bit` (counted from the first byte's least significant bit) inverted.
    BitFlip {
        /// Index of the flipped bit.
        bit: usize,
    },
    /// Only the first `len` bytes were sent.
    Truncate {
        /// Bytes sent.
        len: usize,
    },
    /// Sent twice.
    Duplicate,
    /// Held; it goes out after the next frame.
    Delay,
}

/// A writer that injects faults into the frames passing through it (see the module doc).
#[derive(Debug)]
pub struct FaultInjector<W> {
    inner: W,
    rates: FaultRates,
    rng: Rng,
    held: Option<Vec<u8>>,
    counts: FaultCounts,
    last: Fault,
}

impl<W: Write> FaultInjector<W> {
    /// Wraps `inner`; `seed` fixes the sequence of faults.
    pub fn new(inner: W, rates: FaultRates, seed: u64) -> Self {
        Self {
            inner,
            rates,
            rng: Rng(seed),
            held: None,
            counts: FaultCounts::default(),
            last: Fault::None,
        }
    }

    /// Changes the rates from the next frame on (e.g. a clean configuration upload, then a
    /// faulty stream).
    pub fn set_rates(&mut self, rates: FaultRates) {
        self.rates = rates;
    }

    /// What has been done so far.
    pub fn counts(&self) -> FaultCounts {
        self.counts
    }

    /// The fault applied to the last frame.
    pub fn last_fault(&self) -> Fault {
        self.last
    }

    /// Sends a held (delayed) frame now, e.g. at the end of a stream.
    ///
    /// # Errors
    /// The inner writer's error.
    pub fn release(&mut self) -> io::Result<()> {
        if let Some(held) = self.held.take() {
            self.inner.write_all(&held)?;
        }
        self.inner.flush()
    }

    /// The wrapped writer.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.inner
    }

    fn pick(&mut self, len: usize) -> Fault {
        let r = self.rng.uniform(0.0, 1.0);
        let FaultRates {
            drop,
            bit_flip,
            truncate,
            duplicate,
            delay,
        } = self.rates;
        let mut edge = drop;
        if r < edge {
            return Fault::Drop;
        }
        edge += bit_flip;
        if r < edge {
            return Fault::BitFlip {
                bit: (self.rng.next_u64() % (8 * len as u64)) as usize,
            };
        }
        edge += truncate;
        if r < edge && len > 2 {
            return Fault::Truncate {
                len: 1 + (self.rng.next_u64() % (len as u64 - 2)) as usize,
            };
        }
        edge += duplicate;
        if r < edge {
            return Fault::Duplicate;
        }
        edge += delay;
        if r < edge {
            return Fault::Delay;
        }
        Fault::None
    }
}

impl<W: Write> Write for FaultInjector<W> {
    fn write(&mut self, frame: &[u8]) -> io::Result<usize> {
        if frame.is_empty() {
            return Ok(0);
        }
        self.counts.frames += 1;
        let fault = self.pick(frame.len());
        self.last = fault;
        let held = self.held.take();
        match fault {
            Fault::None => self.inner.write_all(frame)?,
            Fault::Drop => self.counts.dropped += 1,
            Fault::BitFlip { bit } => {
                self.counts.bit_flipped += 1;
                let mut copy = frame.to_vec();
                if let Some(byte) = copy.get_mut(bit / 8) {
                    *byte ^= 1 << (bit % 8);
                }
                self.inner.write_all(&copy)?;
            }
            Fault::Truncate { len } => {
                self.counts.truncated += 1;
                self.inner.write_all(frame.get(..len).unwrap_or(frame))?;
            }
            Fault::Duplicate => {
                self.counts.duplicated += 1;
                self.inner.write_all(frame)?;
                self.inner.write_all(frame)?;
            }
            Fault::Delay => {
                self.counts.delayed += 1;
                self.held = Some(frame.to_vec());
            }
        }
        if let Some(held) = held {
            self.inner.write_all(&held)?;
        }
        Ok(frame.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {

    use super::*;

    fn run(rates: FaultRates, frames: usize, seed: u64) -> (Vec<u8>, FaultCounts) {
        let mut injector = FaultInjector::new(Vec::new(), rates, seed);
        for i in 0..frames {
            let frame = [1 + (i % 200) as u8, 2, 3, 4, 0];
            assert_eq!(injector.write(&frame).unwrap(), frame.len());
        }
        injector.release().unwrap();
        let counts = injector.counts();
        (injector.inner, counts)
    }

    #[test]
    fn no_faults_passes_every_frame_through_unchanged() {
        let (out, counts) = run(FaultRates::default(), 100, 1);
        let expected: Vec<u8> = (0..100)
            .flat_map(|i| [1 + (i % 200) as u8, 2, 3, 4, 0])
            .collect();
        assert_eq!(out, expected);
        assert_eq!(
            counts,
            FaultCounts {
                frames: 100,
                ..FaultCounts::default()
            }
        );
    }

    #[test]
    fn each_fault_does_what_it_says() {
        let only = |f: fn(&mut FaultRates)| {
            let mut rates = FaultRates::default();
            f(&mut rates);
            rates
        };
        let frame = [9u8, 8, 7, 6, 0];
        let one = |rates: FaultRates| {
            let mut inj = FaultInjector::new(Vec::new(), rates, 7);
            inj.write_all(&frame).unwrap();
            let fault = inj.last_fault();
            (inj.inner.clone(), fault, inj)
        };
        let (out, fault, _) = one(only(|r| r.drop = 1.0));
        assert!(out.is_empty() && fault == Fault::Drop);
        let (out, fault, _) = one(only(|r| r.bit_flip = 1.0));
        let Fault::BitFlip { bit } = fault else {
            panic!("{fault:?}")
        };
        let diff: u32 = out
            .iter()
            .zip(&frame)
            .map(|(a, b)| (a ^ b).count_ones())
            .sum();
        assert_eq!((out.len(), diff), (frame.len(), 1));
        assert_eq!(out[bit / 8] ^ frame[bit / 8], 1 << (bit % 8));
        let (out, fault, _) = one(only(|r| r.truncate = 1.0));
        let Fault::Truncate { len } = fault else {
            panic!("{fault:?}")
        };
        assert!((1..frame.len() - 1).contains(&len));
        assert_eq!(out, &frame[..len]);
        let (out, _, _) = one(only(|r| r.duplicate = 1.0));
        assert_eq!(out, [frame, frame].concat());
        let (out, _, mut inj) = one(only(|r| r.delay = 1.0));
        assert!(out.is_empty());
        inj.release().unwrap();
        assert_eq!(inj.inner, frame);
    }

    #[test]
    fn a_delayed_frame_goes_out_after_the_next_one() {
        let mut inj = FaultInjector::new(Vec::new(), FaultRates::default(), 3);
        inj.rates.delay = 1.0;
        inj.write_all(&[1, 0]).unwrap();
        inj.rates.delay = 0.0;
        inj.write_all(&[2, 0]).unwrap();
        assert_eq!(inj.inner, [2, 0, 1, 0]);
    }

    #[test]
    fn fault_frequencies_match_the_rates_and_the_seed_reproduces_the_run() {
        let n = 200_000;
        let rates = FaultRates::uniform(0.05);
        let (out_a, a) = run(rates, n, 42);
        let (out_b, b) = run(rates, n, 42);
        assert_eq!((out_a, a), (out_b, b));
        // Each fault has p = 0.01: binomial standard deviation √(n p (1−p)) ≈ 44.5; allow 5σ.
        for count in [
            a.dropped,
            a.bit_flipped,
            a.truncated,
            a.duplicated,
            a.delayed,
        ] {
            assert!((count as f64 - 2000.0).abs() < 5.0 * 44.5, "{a:?}");
        }
        assert_ne!(run(rates, n, 43).1, a);
    }
}
