//! The device configuration: the contact-point trajectory, the reduced model and the limits, in
//! one versioned, CRC-protected record that the host writes and the device validates before use.
//!
//! # Layout
//! [`DeviceConfig::<K>::ENCODED_LEN`](DeviceConfig::ENCODED_LEN) = `439 + 128 K` bytes (1719 for
//! the default 10 groups), little-endian, `f32` as IEEE-754 bits:
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 4 | magic `b"GENU"` |
//! | 4 | 2 | format version `u16`, [`CONFIG_FORMAT_VERSION`] |
//! | 6 | 2 | group count K `u16` |
//! | 8 | 2 | `config_version` `u16` (the value reported in `Message::Version`) |
//! | 10 | 201 | trajectory record ([`crate::contact`]'s byte encoding, its own version byte first) |
//! | 211 | 4 + 4 + 4 | model: `body_weight_n`, `contact_weight`, `activation_max` |
//! | 223 | 24 + 24 | model: `load_min[0..6]`, `load_max[0..6]` (`f32`, the calibration range) |
//! | 271 | 128 K | per group: `f_max_n`, direction x `c0..c3`, y, z, tibial point x `c0..c3`, y, z, prior `c0..c6` (32 `f32`) |
//! | 271 + 128 K | 28 | limits: `flexion_min_rad`, `flexion_max_rad`, `force_max_n`, `moment_max_nm`, `jump_flexion_rad`, `jump_force_n`, `jump_moment_nm` (`f32`) |
//! | 299 + 128 K | 2 + 2 | `max_iterations`, `warm_max_iterations` (`u16`) |
//! | 303 + 128 K | 4 | `staleness_us` (`u32`) |
//! | 307 + 128 K | 128 | calibration trials ([`CalibrationTrials`]: UTF-8, names separated by `;`, NUL-padded) |
//! | 435 + 128 K | 4 | CRC-32 ([`crate::wire::CRC`], CRC-32/ISO-HDLC) of bytes `0 .. 435 + 128 K` |
//!
//! Version 2 added `activation_max` and the group-force prior ([`crate::reduced`]'s objective);
//! version 3 the calibration range of the prior's load features and the names of the
//! calibration trials. Older versions are refused ([`ConfigError::UnsupportedVersion`]): a
//! version-2 record has no calibration range, so its prior would extrapolate unclamped.
//!
//! # Decoding
//! [`DeviceConfig::from_bytes`] checks, in order and each with its own [`ConfigError`]: the
//! length of the header, the magic, the format version, the group count, the total length, the
//! CRC; then it decodes and runs [`DeviceConfig::validate`] (trajectory, model against
//! trajectory, limits). Nothing is accepted half-way.

use core::fmt;

use crate::contact::{self, BytesError, ContactError, Cubic, PointPath, Trajectory};
use crate::qp::Settings;
use crate::reduced::{
    LOAD_FEATURES, ModelError, MuscleGroup, PRIOR_TERMS, ReducedModel, UNCALIBRATED_MAX,
    UNCALIBRATED_MIN,
};
use crate::wire::CRC;

/// Version of the layout above, written by [`DeviceConfig::to_bytes`] and the only one
/// [`DeviceConfig::from_bytes`] reads.
pub const CONFIG_FORMAT_VERSION: u16 = 3;

/// The first four bytes of every configuration.
pub const MAGIC: [u8; 4] = *b"GENU";

/// Bytes before the trajectory record.
const HEADER_LEN: usize = 10;
/// Bytes of one group (25 + [`PRIOR_TERMS`] `f32`).
const GROUP_LEN: usize = 4 * (25 + PRIOR_TERMS);
/// Bytes of the limits.
const LIMITS_LEN: usize = 7 * 4 + 2 * 2 + 4;

/// Bytes of the calibration range (`load_min`, `load_max`).
const RANGE_LEN: usize = 2 * 4 * LOAD_FEATURES;

/// Bytes of [`CalibrationTrials`].
pub const CALIBRATION_TRIALS_LEN: usize = 128;

/// Encoded length of a configuration with `groups` muscle groups.
pub const fn encoded_len(groups: usize) -> usize {
    HEADER_LEN
        + contact::ENCODED_LEN
        + 12
        + RANGE_LEN
        + GROUP_LEN * groups
        + LIMITS_LEN
        + CALIBRATION_TRIALS_LEN
        + 4
}

/// The names of the trials a configuration was calibrated on (file names, as the host gave
/// them): UTF-8, separated by `;`, padded with NUL bytes to [`CALIBRATION_TRIALS_LEN`]. The
/// device does not use them; they travel with the record so that a configuration says what it
/// was fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CalibrationTrials(pub [u8; CALIBRATION_TRIALS_LEN]);

impl CalibrationTrials {
    /// No calibration trials (all NUL).
    pub const NONE: Self = Self([0; CALIBRATION_TRIALS_LEN]);

    /// The names `names` joined by `;`; `None` if they do not fit or a name is empty or holds
    /// `;` or NUL.
    pub fn from_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Option<Self> {
        let mut out = [0u8; CALIBRATION_TRIALS_LEN];
        let mut pos = 0usize;
        for (i, name) in names.into_iter().enumerate() {
            if name.is_empty() || name.bytes().any(|b| b == b';' || b == 0) {
                return None;
            }
            if i > 0 {
                *out.get_mut(pos)? = b';';
                pos += 1;
            }
            out.get_mut(pos..pos + name.len())?
                .copy_from_slice(name.as_bytes());
            pos += name.len();
        }
        Some(Self(out))
    }

    /// The text before the padding; `None` if it is not UTF-8 or a NUL is followed by
    /// anything but NULs.
    pub fn as_str(&self) -> Option<&str> {
        let end = self.0.iter().position(|&b| b == 0).unwrap_or(self.0.len());
        let (text, pad) = self.0.split_at(end);
        if pad.iter().any(|&b| b != 0) {
            return None;
        }
        core::str::from_utf8(text).ok()
    }

    /// The names, in order (none for [`NONE`](Self::NONE) or an invalid field).
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.as_str()
            .unwrap_or("")
            .split(';')
            .filter(|n| !n.is_empty())
    }
}

/// Per-sample validation limits and solver caps of the estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lowest plausible flexion (rad): below it a sample is rejected. Between it and the
    /// trajectory's range the flexion is clamped to the range and flagged.
    pub flexion_min_rad: f32,
    /// Highest plausible flexion (rad), as above.
    pub flexion_max_rad: f32,
    /// Largest accepted `|force_n[i]|` of a sample (N).
    pub force_max_n: f32,
    /// Largest accepted `|moment_nm[i]|` of a sample (N·m).
    pub moment_max_nm: f32,
    /// A flexion change larger than this since the last solved sample forces a cold start (rad).
    pub jump_flexion_rad: f32,
    /// A force component change larger than this forces a cold start (N).
    pub jump_force_n: f32,
    /// A moment component change larger than this forces a cold start (N·m).
    pub jump_moment_nm: f32,
    /// Cap on solver iterations per sample, warm attempt and cold fallback together.
    pub max_iterations: u16,
    /// Cap on the warm attempt before the cold fallback.
    pub warm_max_iterations: u16,
    /// A sample older than this on arrival is stale (flagged by the firmware loop), µs.
    pub staleness_us: u32,
}

impl Default for Limits {
    /// [`Limits::DEFAULT`].
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Limits {
    /// −30°..150° flexion (the trajectory span of [`crate::contact`]), ±10 kN, ±1 kN·m,
    /// cold start on 10° / 500 N / 50 N·m jumps, 100 iterations (50 warm), 10 ms staleness.
    pub const DEFAULT: Self = Self {
        flexion_min_rad: contact::FLEXION_SPAN_MIN_RAD,
        flexion_max_rad: contact::FLEXION_SPAN_MAX_RAD,
        force_max_n: 10_000.0,
        moment_max_nm: 1_000.0,
        jump_flexion_rad: 10.0 * (core::f32::consts::PI / 180.0),
        jump_force_n: 500.0,
        jump_moment_nm: 50.0,
        max_iterations: 100,
        warm_max_iterations: 50,
        staleness_us: 10_000,
    };
}

/// What is wrong with a [`Limits`] value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LimitsError {
    /// The flexion range is not finite, not increasing, or leaves −180°..180°.
    FlexionRange,
    /// `force_max_n` outside `(0, 1e5]`.
    ForceMax,
    /// `moment_max_nm` outside `(0, 1e4]`.
    MomentMax,
    /// A jump threshold is not finite and positive.
    Jump,
    /// `max_iterations` outside `1..=1000`.
    Iterations,
    /// `warm_max_iterations` exceeds `max_iterations`.
    WarmIterations,
    /// `staleness_us` is zero.
    Staleness,
}

impl fmt::Display for LimitsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::FlexionRange => "flexion range not finite, empty, or beyond ±180°",
            Self::ForceMax => "force_max_n outside (0, 1e5] N",
            Self::MomentMax => "moment_max_nm outside (0, 1e4] N·m",
            Self::Jump => "a cold-start jump threshold is not finite and positive",
            Self::Iterations => "max_iterations outside 1..=1000",
            Self::WarmIterations => "warm_max_iterations exceeds max_iterations",
            Self::Staleness => "staleness_us is zero",
        })
    }
}

impl Limits {
    /// Checks every field (see [`LimitsError`]).
    pub fn validate(&self) -> Result<(), LimitsError> {
        let pi = core::f32::consts::PI;
        let (lo, hi) = (self.flexion_min_rad, self.flexion_max_rad);
        if !(lo >= -pi && hi <= pi && lo < hi) {
            return Err(LimitsError::FlexionRange);
        }
        if !(self.force_max_n > 0.0 && self.force_max_n <= 1e5) {
            return Err(LimitsError::ForceMax);
        }
        if !(self.moment_max_nm > 0.0 && self.moment_max_nm <= 1e4) {
            return Err(LimitsError::MomentMax);
        }
        let jumps = [
            self.jump_flexion_rad,
            self.jump_force_n,
            self.jump_moment_nm,
        ];
        if !jumps.iter().all(|j| j.is_finite() && *j > 0.0) {
            return Err(LimitsError::Jump);
        }
        if !(1..=1000).contains(&self.max_iterations) {
            return Err(LimitsError::Iterations);
        }
        if self.warm_max_iterations > self.max_iterations {
            return Err(LimitsError::WarmIterations);
        }
        if self.staleness_us == 0 {
            return Err(LimitsError::Staleness);
        }
        Ok(())
    }

    /// The solver settings these limits give (default tolerances).
    pub fn settings(&self) -> Settings<f32> {
        Settings {
            max_iterations: u32::from(self.max_iterations),
            warm_max_iterations: u32::from(self.warm_max_iterations),
            ..Settings::default()
        }
    }
}

/// Why a configuration could not be encoded, decoded or accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigError {
    /// The output buffer of [`DeviceConfig::to_bytes`] is too short.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        got: usize,
    },
    /// The input is not exactly one configuration long (or shorter than the header).
    WrongLength {
        /// Length expected.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The first four bytes are not [`MAGIC`].
    BadMagic,
    /// The format version is not [`CONFIG_FORMAT_VERSION`].
    UnsupportedVersion {
        /// The version found.
        found: u16,
        /// The version this build reads.
        supported: u16,
    },
    /// The configuration has another number of muscle groups than this build's K.
    GroupCount {
        /// Groups in the record.
        found: u16,
        /// Groups this build expects.
        expected: u16,
    },
    /// The stored CRC-32 does not match the bytes.
    Crc {
        /// CRC stored in the record.
        stored: u32,
        /// CRC computed over the record.
        computed: u32,
    },
    /// The embedded trajectory record could not be decoded (its own version byte).
    TrajectoryRecord(BytesError),
    /// The trajectory failed [`Trajectory::validate`].
    Trajectory(ContactError),
    /// The reduced model failed [`ReducedModel::validate`].
    Model(ModelError),
    /// The limits failed [`Limits::validate`].
    Limits(LimitsError),
    /// The calibration-trials field is not NUL-padded UTF-8.
    CalibrationTrials,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferTooSmall { needed, got } => {
                write!(f, "device config needs a {needed}-byte buffer, got {got}")
            }
            Self::WrongLength { expected, got } => {
                write!(f, "device config must be {expected} bytes, got {got}")
            }
            Self::BadMagic => f.write_str("device config does not start with \"GENU\""),
            Self::UnsupportedVersion { found, supported } => write!(
                f,
                "device config format version {found} is not supported (this build reads {supported}; make a new one with `genu reduce`)"
            ),
            Self::GroupCount { found, expected } => write!(
                f,
                "device config has {found} muscle groups, this build expects {expected}"
            ),
            Self::Crc { stored, computed } => write!(
                f,
                "device config CRC-32 mismatch: stored {stored:#010x}, computed {computed:#010x}"
            ),
            Self::TrajectoryRecord(e) => write!(f, "device config: {e}"),
            Self::Trajectory(e) => write!(f, "device config trajectory: {e}"),
            Self::Model(e) => write!(f, "device config: {e}"),
            Self::Limits(e) => write!(f, "device config limits: {e}"),
            Self::CalibrationTrials => {
                f.write_str("device config: the calibration trials are not NUL-padded UTF-8")
            }
        }
    }
}

impl core::error::Error for ConfigError {}

/// Everything the device needs to estimate contact forces (layout in the [module docs](self)).
///
/// Fields are public so that the host can build one; a value is only trusted after
/// [`validate`](Self::validate) ([`from_bytes`](Self::from_bytes) and the estimator call it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeviceConfig<const K: usize> {
    /// Version reported to the host once accepted (non-zero by convention).
    pub config_version: u16,
    /// Contact-point trajectory.
    pub trajectory: Trajectory,
    /// Reduced knee model.
    pub model: ReducedModel<K>,
    /// Validation limits and solver caps.
    pub limits: Limits,
    /// The trials the model was calibrated on.
    pub calibration: CalibrationTrials,
}

/// Little-endian writer over a slice known to be long enough.
struct Writer<'a> {
    out: &'a mut [u8],
    pos: usize,
}

impl Writer<'_> {
    fn bytes(&mut self, src: &[u8]) {
        if let Some(dst) = self.out.get_mut(self.pos..self.pos + src.len()) {
            dst.copy_from_slice(src);
        }
        self.pos += src.len();
    }
    fn f32(&mut self, v: f32) {
        self.bytes(&v.to_le_bytes());
    }
    fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn path(&mut self, p: &PointPath) {
        for c in p.cubics() {
            for v in c.coefficients {
                self.f32(v);
            }
        }
    }
}

/// Little-endian reader; reads past the end give zeros (the length is checked before).
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const L: usize>(&mut self) -> [u8; L] {
        let mut out = [0u8; L];
        if let Some(src) = self.bytes.get(self.pos..self.pos + L) {
            out.copy_from_slice(src);
        }
        self.pos += L;
        out
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn path(&mut self) -> PointPath {
        let mut cubic = || Cubic::new(self.f32(), self.f32(), self.f32(), self.f32());
        PointPath {
            x: cubic(),
            y: cubic(),
            z: cubic(),
        }
    }
}

#[allow(clippy::cast_possible_truncation)] // K ≤ u16::MAX asserted in ENCODED_LEN
const fn group_count<const K: usize>() -> u16 {
    K as u16
}

impl<const K: usize> DeviceConfig<K> {
    /// Bytes of the encoded configuration (`439 + 128 K`).
    pub const ENCODED_LEN: usize = {
        assert!(K >= 1 && K <= 64, "1 to 64 muscle groups");
        encoded_len(K)
    };

    /// Checks the trajectory, the model against it, the limits and the calibration trials, in
    /// that order.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.trajectory
            .validate()
            .map_err(ConfigError::Trajectory)?;
        self.model
            .validate(&self.trajectory)
            .map_err(ConfigError::Model)?;
        self.limits.validate().map_err(ConfigError::Limits)?;
        match self.calibration.as_str() {
            Some(_) => Ok(()),
            None => Err(ConfigError::CalibrationTrials),
        }
    }

    /// Writes the record at the start of `out` and returns its length ([`Self::ENCODED_LEN`]);
    /// bytes past it are untouched. Encodes whatever the fields hold (no validation), bit for
    /// bit, so a host can also write deliberately bad records for tests.
    pub fn to_bytes(&self, out: &mut [u8]) -> Result<usize, ConfigError> {
        let len = Self::ENCODED_LEN;
        let Some(out) = out.get_mut(..len) else {
            return Err(ConfigError::BufferTooSmall {
                needed: len,
                got: out.len(),
            });
        };
        let mut w = Writer { out, pos: 0 };
        w.bytes(&MAGIC);
        w.u16(CONFIG_FORMAT_VERSION);
        w.u16(group_count::<K>());
        w.u16(self.config_version);
        let mut record = [0u8; contact::ENCODED_LEN];
        self.trajectory
            .to_bytes(&mut record)
            .map_err(ConfigError::TrajectoryRecord)?;
        w.bytes(&record);
        w.f32(self.model.body_weight_n);
        w.f32(self.model.contact_weight);
        w.f32(self.model.activation_max);
        for v in self.model.load_min.iter().chain(&self.model.load_max) {
            w.f32(*v);
        }
        for g in &self.model.groups {
            w.f32(g.f_max_n);
            w.path(&g.direction);
            w.path(&g.tibial_point_m);
            for c in g.prior_n {
                w.f32(c);
            }
        }
        let l = &self.limits;
        for v in [
            l.flexion_min_rad,
            l.flexion_max_rad,
            l.force_max_n,
            l.moment_max_nm,
            l.jump_flexion_rad,
            l.jump_force_n,
            l.jump_moment_nm,
        ] {
            w.f32(v);
        }
        w.u16(l.max_iterations);
        w.u16(l.warm_max_iterations);
        w.u32(l.staleness_us);
        w.bytes(&self.calibration.0);
        let body = len - 4;
        let crc = CRC.checksum(w.out.get(..body).unwrap_or(&[]));
        w.u32(crc);
        Ok(len)
    }

    /// Decodes and validates a record (checks in the order of the [module docs](self)).
    ///
    /// # Errors
    /// As [`read_into`](Self::read_into).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ConfigError> {
        let mut config = Self::blank();
        Self::read_into(bytes, &mut config)?;
        Ok(config)
    }

    /// A placeholder to decode into: zero groups, the LCP trajectory, default limits. It is
    /// not valid (its body weight is 0).
    #[must_use]
    pub fn blank() -> Self {
        Self {
            config_version: 0,
            trajectory: crate::contact::LCP,
            model: ReducedModel {
                groups: [MuscleGroup::default(); K],
                body_weight_n: 0.0,
                contact_weight: 0.0,
                activation_max: 1.0,
                load_min: UNCALIBRATED_MIN,
                load_max: UNCALIBRATED_MAX,
            },
            limits: Limits::default(),
            calibration: CalibrationTrials::NONE,
        }
    }

    /// Decodes and validates a record into `out`, field by field, so that a device holds one
    /// configuration on its stack rather than the copies a returned value makes (the default
    /// model's is 1.7 kB). On error `out` holds whatever was decoded so far: a staging slot,
    /// never the active configuration.
    ///
    /// # Errors
    /// The first failed check, in the order of the [module docs](self).
    pub fn read_into(bytes: &[u8], out: &mut Self) -> Result<(), ConfigError> {
        let len = Self::ENCODED_LEN;
        let wrong_length = ConfigError::WrongLength {
            expected: len,
            got: bytes.len(),
        };
        if bytes.len() < HEADER_LEN {
            return Err(wrong_length);
        }
        let mut r = Reader { bytes, pos: 0 };
        if r.take::<4>() != MAGIC {
            return Err(ConfigError::BadMagic);
        }
        let version = r.u16();
        if version != CONFIG_FORMAT_VERSION {
            return Err(ConfigError::UnsupportedVersion {
                found: version,
                supported: CONFIG_FORMAT_VERSION,
            });
        }
        let groups = r.u16();
        if groups != group_count::<K>() {
            return Err(ConfigError::GroupCount {
                found: groups,
                expected: group_count::<K>(),
            });
        }
        if bytes.len() != len {
            return Err(wrong_length);
        }
        let (body, stored) = bytes.split_at(len - 4);
        let stored = u32::from_le_bytes([
            stored.first().copied().unwrap_or(0),
            stored.get(1).copied().unwrap_or(0),
            stored.get(2).copied().unwrap_or(0),
            stored.get(3).copied().unwrap_or(0),
        ]);
        let computed = CRC.checksum(body);
        if stored != computed {
            return Err(ConfigError::Crc { stored, computed });
        }
        out.config_version = r.u16();
        let record = bytes
            .get(HEADER_LEN..HEADER_LEN + contact::ENCODED_LEN)
            .unwrap_or(&[]);
        out.trajectory = Trajectory::from_bytes(record).map_err(ConfigError::TrajectoryRecord)?;
        r.pos = HEADER_LEN + contact::ENCODED_LEN;
        let model = &mut out.model;
        model.body_weight_n = r.f32();
        model.contact_weight = r.f32();
        model.activation_max = r.f32();
        for v in model.load_min.iter_mut() {
            *v = r.f32();
        }
        for v in model.load_max.iter_mut() {
            *v = r.f32();
        }
        for g in &mut model.groups {
            g.f_max_n = r.f32();
            g.direction = r.path();
            g.tibial_point_m = r.path();
            for c in &mut g.prior_n {
                *c = r.f32();
            }
        }
        let mut float = || r.f32();
        let (flexion_min_rad, flexion_max_rad, force_max_n, moment_max_nm) =
            (float(), float(), float(), float());
        let (jump_flexion_rad, jump_force_n, jump_moment_nm) = (float(), float(), float());
        out.limits = Limits {
            flexion_min_rad,
            flexion_max_rad,
            force_max_n,
            moment_max_nm,
            jump_flexion_rad,
            jump_force_n,
            jump_moment_nm,
            max_iterations: r.u16(),
            warm_max_iterations: r.u16(),
            staleness_us: r.u32(),
        };
        out.calibration = CalibrationTrials(r.take());
        out.validate()
    }
}

#[cfg(test)]
mod tests;
