//! The messages: [`Message`], [`FaultCode`] and the codes of `Estimate`'s `status` and `flags`.
//!
//! Conventions: SI units named in every field; forces and moments are in the tibia frame of
//! [`crate::contact`] (X anterior, Y proximal, Z lateral; a left knee mirrored so that Z is
//! lateral); counters are since boot and wrap at `u32::MAX`.

use core::fmt;

use heapless::Vec;
use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use super::CONFIG_CHUNK_LEN;
use crate::reduced::Sample;

/// One message of the protocol. The variant order is the wire tag: append, never reorder.
///
/// Direction: `Hello`, `Config*` and `Sample` go host → device; `Version`, `Estimate`,
/// `Stats` and `Fault` go device → host.
#[derive(Serialize, Deserialize, MaxSize, Debug, Clone, PartialEq)]
pub enum Message {
    /// Opens a session; the device answers [`Message::Version`] (or a `BadVersion` fault).
    Hello {
        /// The sender's [`PROTOCOL_VERSION`](super::PROTOCOL_VERSION).
        protocol_version: u16,
    },
    /// The device's identity, in answer to `Hello` and after each accepted configuration.
    Version {
        /// The device's [`PROTOCOL_VERSION`](super::PROTOCOL_VERSION).
        protocol_version: u16,
        /// Firmware version, `[major, minor, patch]`.
        firmware_version: [u8; 3],
        /// `config_version` of the active configuration; 0 when none has been accepted.
        config_version: u16,
    },
    /// Starts a configuration upload, replacing any upload in progress.
    ConfigBegin {
        /// Length of the whole configuration in bytes.
        total_len: u32,
        /// [`CRC`](super::CRC) (CRC-32/ISO-HDLC) of the whole configuration.
        crc32: u32,
        /// Version the configuration reports once accepted (non-zero by convention).
        config_version: u16,
    },
    /// The configuration bytes `offset .. offset + data.len()`; chunks come in order.
    ConfigChunk {
        /// Position of `data[0]` in the configuration, in bytes.
        offset: u32,
        /// Up to [`CONFIG_CHUNK_LEN`] bytes of the configuration.
        data: Vec<u8, CONFIG_CHUNK_LEN>,
    },
    /// Ends the upload: the device checks length and CRC, validates, and swaps it in.
    ConfigCommit,
    /// One input sample: knee flexion and the intersegmental knee load.
    Sample {
        /// Sample counter, incremented by one per sample (wrapping).
        seq: u32,
        /// Acquisition time in microseconds on the sender's clock.
        time_us: u64,
        /// Flexion, force and moment: on the wire, the seven `f32` in field order.
        sample: Sample,
    },
    /// The device's estimate for the sample with the same `seq`.
    Estimate(EstimateReport),
    /// Health counters since boot (each wraps at `u32::MAX`).
    Stats {
        /// Frames rejected by their CRC ([`WireError::Crc`](super::WireError::Crc)).
        crc_errors: u32,
        /// Frames rejected otherwise: COBS, truncated, undecodable or over-long.
        decode_errors: u32,
        /// Samples received but discarded without an estimate (queue full).
        dropped: u32,
        /// Samples that arrived after the slot they were due in.
        late: u32,
        /// Solves that overran their cycle budget.
        deadline_misses: u32,
        /// Estimates made from a stale sample ([`estimate_flags::STALE`]).
        stale_samples: u32,
    },
    /// Something the device could not accept or do.
    Fault {
        /// What went wrong.
        code: FaultCode,
        /// Context that depends on `code` (see [`FaultCode`]); 0 when none.
        detail: u32,
    },
}

/// One sample's estimate as the device reports it ([`Message::Estimate`]): what the estimator
/// fills (`genu_core::estimator::Estimate::report`) and the firmware loop completes (`seq`,
/// `solve_cycles`, its own flags), what the host receives and writes.
#[derive(Serialize, Deserialize, MaxSize, Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimateReport {
    /// `seq` of the sample this estimate was computed from.
    pub seq: u32,
    /// Medial tibiofemoral contact force (compressive positive).
    pub medial_n: f32,
    /// Lateral tibiofemoral contact force (compressive positive).
    pub lateral_n: f32,
    /// Total tibiofemoral contact force, `medial_n + lateral_n`.
    pub total_n: f32,
    /// Outcome, one of [`estimate_status`]; the forces are meaningful only for `SOLVED`.
    pub status: u8,
    /// Solver iterations (working-set changes) spent.
    pub iterations: u16,
    /// Cycles the solve took on the device's cycle counter.
    pub solve_cycles: u32,
    /// Bit set of [`estimate_flags`].
    pub flags: u8,
}

/// Why the device rejected something, sent in [`Message::Fault`] as one byte. The suggested
/// `detail` is given per code. Codes are never renumbered; a reader that meets a code it does
/// not know rejects the frame as undecodable.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[serde(into = "u8", try_from = "u8")]
#[repr(u8)]
pub enum FaultCode {
    /// A frame failed its CRC (detail: `crc_errors` so far).
    BadCrc = 1,
    /// `Hello` carried another protocol version (detail: the device's version).
    BadVersion = 2,
    /// A field was outside its documented range, e.g. a non-finite sample (detail: field index).
    OutOfRange = 3,
    /// A message out of order: a chunk or commit with no upload begun, a sample `seq` gap
    /// (detail: the expected `seq` or offset).
    BadSequence = 4,
    /// `ConfigBegin.total_len` exceeds the device's capacity (detail: the capacity in bytes).
    ConfigTooLarge = 5,
    /// A chunk did not start where the previous one ended (detail: the expected offset).
    ConfigOffset = 6,
    /// The chunks overran `total_len`, or the commit came before all of it (detail: bytes
    /// received).
    ConfigLength = 7,
    /// The reassembled configuration failed its CRC-32 (detail: the CRC computed).
    ConfigCrc = 8,
    /// The configuration is intact but its content was rejected by the validator (detail:
    /// validator-specific).
    ConfigInvalid = 9,
    /// A frame passed its CRC but is not a message of this protocol version.
    Undecodable = 10,
    /// No configuration has been accepted, so samples cannot be processed.
    NotConfigured = 11,
}

impl FaultCode {
    /// Every code, in wire order.
    pub const ALL: [Self; 11] = [
        Self::BadCrc,
        Self::BadVersion,
        Self::OutOfRange,
        Self::BadSequence,
        Self::ConfigTooLarge,
        Self::ConfigOffset,
        Self::ConfigLength,
        Self::ConfigCrc,
        Self::ConfigInvalid,
        Self::Undecodable,
        Self::NotConfigured,
    ];
}

impl From<FaultCode> for u8 {
    fn from(code: FaultCode) -> Self {
        code as u8
    }
}

impl TryFrom<u8> for FaultCode {
    type Error = UnknownFaultCode;

    fn try_from(byte: u8) -> Result<Self, Self::Error> {
        Self::ALL
            .into_iter()
            .find(|code| *code as u8 == byte)
            .ok_or(UnknownFaultCode(byte))
    }
}

// Serialized through `u8`, which postcard writes as one raw byte.
impl MaxSize for FaultCode {
    const POSTCARD_MAX_SIZE: usize = u8::POSTCARD_MAX_SIZE;
}

impl fmt::Display for FaultCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BadCrc => "frame failed its CRC",
            Self::BadVersion => "protocol version mismatch",
            Self::OutOfRange => "field out of range",
            Self::BadSequence => "message out of sequence",
            Self::ConfigTooLarge => "configuration larger than the device's capacity",
            Self::ConfigOffset => "configuration chunk not contiguous",
            Self::ConfigLength => "configuration length does not match",
            Self::ConfigCrc => "configuration failed its CRC-32",
            Self::ConfigInvalid => "configuration content rejected",
            Self::Undecodable => "frame is not a known message",
            Self::NotConfigured => "no configuration accepted",
        })
    }
}

/// A `Fault` byte that names no [`FaultCode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownFaultCode(pub u8);

impl fmt::Display for UnknownFaultCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown fault code {}", self.0)
    }
}

impl core::error::Error for UnknownFaultCode {}

/// Values of `Estimate.status`. 0–5 mirror [`qp::Status`](crate::qp::Status); 16 and up are the
/// estimator's own outcomes before or around the solve.
pub mod estimate_status {
    use crate::qp::Status;

    /// The QP solved; the forces are valid.
    pub const SOLVED: u8 = 0;
    /// The solver hit its iteration cap.
    pub const MAX_ITERATIONS: u8 = 1;
    /// The constraints were infeasible.
    pub const INFEASIBLE: u8 = 2;
    /// NaN or infinity in the problem data.
    pub const NON_FINITE_INPUT: u8 = 3;
    /// The Hessian was not positive definite.
    pub const NOT_POSITIVE_DEFINITE: u8 = 4;
    /// Overflow or NaN during the solve, or a failed accuracy check.
    pub const NUMERICAL_ERROR: u8 = 5;
    /// No configuration has been accepted; nothing was solved.
    pub const NOT_CONFIGURED: u8 = 16;
    /// The sample was rejected before the solve (a non-finite or out-of-range field).
    pub const SAMPLE_REJECTED: u8 = 17;

    /// The status code of a solver outcome.
    pub const fn from_qp(status: Status) -> u8 {
        match status {
            Status::Solved => SOLVED,
            Status::MaxIterations => MAX_ITERATIONS,
            Status::Infeasible => INFEASIBLE,
            Status::NonFiniteInput => NON_FINITE_INPUT,
            Status::NotPositiveDefinite => NOT_POSITIVE_DEFINITE,
            Status::NumericalError => NUMERICAL_ERROR,
        }
    }
}

/// Bits of `Estimate.flags`. Bits 6–7 are reserved: sent as 0, ignored by readers.
pub mod estimate_flags {
    /// The sample was older than the estimator's staleness limit, or repeated a `seq`.
    pub const STALE: u8 = 1 << 0;
    /// Flexion was outside the configured range and was clamped to it.
    pub const FLEXION_CLAMPED: u8 = 1 << 1;
    /// The solve overran its cycle budget.
    pub const DEADLINE_MISSED: u8 = 1 << 2;
    /// The solver started cold (no warm start, or the warm start failed).
    pub const COLD_START: u8 = 1 << 3;
    /// The solve reached its per-sample iteration cap (status `MAX_ITERATIONS`): the forces are
    /// the last good estimate's, and the next sample's solve resumes from where this one
    /// stopped (`genu_core::estimator`).
    pub const BUDGET_EXCEEDED: u8 = 1 << 4;
    /// A load feature of the sample was outside the range of the configuration's calibration
    /// set: the group-force prior saw it clamped to that range (`genu_core::reduced`, *Out of
    /// the calibrated range*), so the estimate is an extrapolation of the reduced model.
    pub const OUT_OF_CALIBRATION: u8 = 1 << 5;
}
