//! The byte encoding of a [`Trajectory`] in the device configuration.
//!
//! Layout, [`ENCODED_LEN`] = 201 bytes, every number an IEEE-754 `f32` in little-endian order:
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 1 | format version, [`FORMAT_VERSION`] = 1 |
//! | 1 | 48 | medial tibia: x `c0 c1 c2 c3`, then y, then z |
//! | 49 | 48 | medial femur, same order |
//! | 97 | 48 | lateral tibia |
//! | 145 | 48 | lateral femur |
//! | 193 | 4 | `flexion_min_rad` |
//! | 197 | 4 | `flexion_max_rad` |
//!
//! The floats are copied bit for bit (NaN payloads included), so decoding what was encoded gives
//! the identical trajectory. Decoding checks only the version and the length: the configuration
//! loader calls [`Trajectory::validate`] on the result. Integrity (a CRC) belongs to the
//! configuration container, not to this record.

use super::{Cubic, PointPath, Site, Trajectory};
use core::fmt;

/// The version byte written by [`Trajectory::to_bytes`] and the only one accepted by
/// [`Trajectory::from_bytes`].
pub const FORMAT_VERSION: u8 = 1;

/// Number of `f32` values in the record: 4 points × 3 coordinates × 4 coefficients + 2 range ends.
const FLOAT_COUNT: usize = 4 * 3 * 4 + 2;

/// Length in bytes of an encoded trajectory (version byte + 50 `f32`).
pub const ENCODED_LEN: usize = 1 + 4 * FLOAT_COUNT;

/// Why a trajectory could not be encoded or decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BytesError {
    /// The output buffer of [`Trajectory::to_bytes`] is too short.
    BufferTooSmall {
        /// Bytes needed ([`ENCODED_LEN`]).
        needed: usize,
        /// Bytes available.
        got: usize,
    },
    /// The input of [`Trajectory::from_bytes`] has the wrong length for its version.
    WrongLength {
        /// Length of this version's record.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The version byte is not one this build can read.
    UnsupportedVersion {
        /// The version byte found.
        found: u8,
        /// The version this build reads.
        supported: u8,
    },
}

impl fmt::Display for BytesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BytesError::BufferTooSmall { needed, got } => write!(
                f,
                "contact trajectory needs a {needed}-byte buffer, got {got} bytes"
            ),
            BytesError::WrongLength { expected, got } => write!(
                f,
                "contact trajectory record must be {expected} bytes, got {got}"
            ),
            BytesError::UnsupportedVersion { found, supported } => write!(
                f,
                "contact trajectory format version {found} is not supported (this build reads {supported})"
            ),
        }
    }
}

impl core::error::Error for BytesError {}

impl Trajectory {
    /// Writes the [`ENCODED_LEN`]-byte record at the start of `out` and returns its length.
    /// Bytes of `out` past the record are left untouched.
    pub fn to_bytes(&self, out: &mut [u8]) -> Result<usize, BytesError> {
        let Some((version, body)) = out
            .get_mut(..ENCODED_LEN)
            .and_then(|record| record.split_first_mut())
        else {
            return Err(BytesError::BufferTooSmall {
                needed: ENCODED_LEN,
                got: out.len(),
            });
        };
        *version = FORMAT_VERSION;
        for (chunk, value) in body.chunks_exact_mut(4).zip(self.floats()) {
            for (dst, src) in chunk.iter_mut().zip(value.to_le_bytes()) {
                *dst = src;
            }
        }
        Ok(ENCODED_LEN)
    }

    /// Decodes a record written by [`Trajectory::to_bytes`]. The slice must be exactly one
    /// record. The result is not validated (see [`Trajectory::validate`]).
    pub fn from_bytes(bytes: &[u8]) -> Result<Trajectory, BytesError> {
        let Some((&version, body)) = bytes.split_first() else {
            return Err(BytesError::WrongLength {
                expected: ENCODED_LEN,
                got: 0,
            });
        };
        if version != FORMAT_VERSION {
            return Err(BytesError::UnsupportedVersion {
                found: version,
                supported: FORMAT_VERSION,
            });
        }
        if bytes.len() != ENCODED_LEN {
            return Err(BytesError::WrongLength {
                expected: ENCODED_LEN,
                got: bytes.len(),
            });
        }
        let mut floats = [0.0f32; FLOAT_COUNT];
        for (value, chunk) in floats.iter_mut().zip(body.chunks_exact(4)) {
            let mut le = [0u8; 4];
            for (dst, src) in le.iter_mut().zip(chunk) {
                *dst = *src;
            }
            *value = f32::from_le_bytes(le);
        }
        Ok(Trajectory::from_floats(&floats))
    }

    /// The record's floats in encoding order.
    fn floats(&self) -> [f32; FLOAT_COUNT] {
        let mut floats = [0.0f32; FLOAT_COUNT];
        let coefficients = Site::ALL
            .iter()
            .flat_map(|&site| self.path(site).cubics())
            .flat_map(|cubic| cubic.coefficients);
        let range = [self.flexion_min_rad, self.flexion_max_rad];
        for (dst, src) in floats.iter_mut().zip(coefficients.chain(range)) {
            *dst = src;
        }
        floats
    }

    fn from_floats(floats: &[f32; FLOAT_COUNT]) -> Trajectory {
        let mut trajectory = Trajectory::default();
        let mut values = floats.iter().copied();
        let mut next = || values.next().unwrap_or(f32::NAN);
        for site in Site::ALL {
            let mut cubic = || Cubic::new(next(), next(), next(), next());
            *trajectory.path_mut(site) = PointPath {
                x: cubic(),
                y: cubic(),
                z: cubic(),
            };
        }
        trajectory.flexion_min_rad = next();
        trajectory.flexion_max_rad = next();
        trajectory
    }
}

#[cfg(test)]
mod tests {
    // Exact float comparisons are intended: the values compared are copied, not computed.
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]
    use super::*;
    use proptest::prelude::*;

    /// Compares every float bit for bit (PartialEq would call NaN ≠ NaN and 0.0 = −0.0).
    fn bits(t: &Trajectory) -> [u32; FLOAT_COUNT] {
        t.floats().map(f32::to_bits)
    }

    fn numbered() -> Trajectory {
        // Coefficient k (in encoding order) is k + 1, so every slot is distinguishable.
        let mut floats = [0.0f32; FLOAT_COUNT];
        for (k, f) in floats.iter_mut().enumerate() {
            *f = (k + 1) as f32;
        }
        Trajectory::from_floats(&floats)
    }

    #[test]
    fn layout_matches_the_documented_table() {
        let t = numbered();
        // The struct side of the order: medial femur y c2 is the 19th float (12 of the medial
        // tibia, 4 of the femoral x, then y c0, c1, c2), lateral femur z c3 the 48th.
        assert_eq!(t.medial_tibia.x.coefficients, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(t.medial_femur.y.coefficients[2], 19.0);
        assert_eq!(t.lateral_femur.z.coefficients[3], 48.0);
        assert_eq!(t.flexion_min_rad, 49.0);
        assert_eq!(t.flexion_max_rad, 50.0);

        let mut out = [0xAAu8; ENCODED_LEN + 3];
        assert_eq!(t.to_bytes(&mut out), Ok(ENCODED_LEN));
        assert_eq!(out[0], 1);
        // 1.0f32 = 0x3F800000, little-endian at offset 1.
        assert_eq!(out[1..5], [0x00, 0x00, 0x80, 0x3F]);
        // medial femur starts at offset 49 with 13.0 = 0x41500000.
        assert_eq!(out[49..53], [0x00, 0x00, 0x50, 0x41]);
        // flexion_max_rad at offset 197: 50.0 = 0x42480000.
        assert_eq!(out[197..201], [0x00, 0x00, 0x48, 0x42]);
        // Bytes past the record are untouched.
        assert_eq!(out[ENCODED_LEN..], [0xAA; 3]);
    }

    #[test]
    fn round_trip_of_the_generic_trajectory_is_bit_exact() {
        let mut out = [0u8; ENCODED_LEN];
        super::super::LCP.to_bytes(&mut out).unwrap();
        let back = Trajectory::from_bytes(&out).unwrap();
        assert_eq!(bits(&back), bits(&super::super::LCP));
    }

    #[test]
    fn short_buffer_is_rejected_without_writing() {
        let mut out = [0x55u8; ENCODED_LEN - 1];
        assert_eq!(
            numbered().to_bytes(&mut out),
            Err(BytesError::BufferTooSmall {
                needed: ENCODED_LEN,
                got: ENCODED_LEN - 1
            })
        );
        assert!(out.iter().all(|&b| b == 0x55));
    }

    #[test]
    fn bad_records_name_what_is_wrong() {
        let mut good = [0u8; ENCODED_LEN];
        numbered().to_bytes(&mut good).unwrap();
        assert_eq!(
            Trajectory::from_bytes(&[]),
            Err(BytesError::WrongLength {
                expected: ENCODED_LEN,
                got: 0
            })
        );
        assert_eq!(
            Trajectory::from_bytes(&good[..ENCODED_LEN - 1]),
            Err(BytesError::WrongLength {
                expected: ENCODED_LEN,
                got: ENCODED_LEN - 1
            })
        );
        let mut longer = [0u8; ENCODED_LEN + 1];
        longer[..ENCODED_LEN].copy_from_slice(&good);
        assert_eq!(
            Trajectory::from_bytes(&longer),
            Err(BytesError::WrongLength {
                expected: ENCODED_LEN,
                got: ENCODED_LEN + 1
            })
        );
        let mut future = good;
        future[0] = 2;
        assert_eq!(
            Trajectory::from_bytes(&future),
            Err(BytesError::UnsupportedVersion {
                found: 2,
                supported: 1
            })
        );
    }

    proptest! {
        /// Any 50 float bit patterns (NaNs with payloads, infinities, subnormals, −0.0) survive
        /// encode → decode unchanged.
        #[test]
        fn round_trip_is_bit_exact(words in proptest::array::uniform32(any::<u32>()),
                                   more in proptest::array::uniform18(any::<u32>())) {
            let mut floats = [0.0f32; FLOAT_COUNT];
            for (f, w) in floats.iter_mut().zip(words.iter().chain(&more)) {
                *f = f32::from_bits(*w);
            }
            let t = Trajectory::from_floats(&floats);
            let mut out = [0u8; ENCODED_LEN];
            prop_assert_eq!(t.to_bytes(&mut out), Ok(ENCODED_LEN));
            let back = Trajectory::from_bytes(&out).unwrap();
            prop_assert_eq!(bits(&back), bits(&t));
        }

        /// Arbitrary input never panics; a well-formed record decodes and re-encodes to the same
        /// bytes.
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            match Trajectory::from_bytes(&bytes) {
                Ok(t) => {
                    prop_assert_eq!(bytes.len(), ENCODED_LEN);
                    let mut out = [0u8; ENCODED_LEN];
                    t.to_bytes(&mut out).unwrap();
                    prop_assert_eq!(&out[..], &bytes[..]);
                }
                Err(BytesError::UnsupportedVersion { found, .. }) => {
                    prop_assert_ne!(found, FORMAT_VERSION);
                }
                Err(BytesError::WrongLength { got, .. }) => prop_assert_ne!(got, ENCODED_LEN),
                Err(e) => prop_assert!(false, "unexpected {e}"),
            }
        }

        /// Well-formed records with arbitrary payloads (the case random bytes rarely hit).
        #[test]
        fn arbitrary_payloads_decode(payload in proptest::collection::vec(any::<u8>(), ENCODED_LEN - 1)) {
            let mut bytes = [0u8; ENCODED_LEN];
            bytes[0] = FORMAT_VERSION;
            bytes[1..].copy_from_slice(&payload);
            let t = Trajectory::from_bytes(&bytes).unwrap();
            let mut out = [0u8; ENCODED_LEN];
            t.to_bytes(&mut out).unwrap();
            prop_assert_eq!(out, bytes);
        }
    }
}
