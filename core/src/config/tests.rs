//! Tests of the device configuration: layout, round trip, and a distinct error for each kind
//! of bad record; arbitrary bytes never panic.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use super::*;
use crate::reduced::stand_in;
use proptest::prelude::*;

type Config = DeviceConfig<{ stand_in::GROUPS }>;
const LEN: usize = Config::ENCODED_LEN;

fn encode(config: &Config) -> [u8; LEN] {
    let mut out = [0u8; LEN];
    assert_eq!(config.to_bytes(&mut out), Ok(LEN));
    out
}

/// Re-seals a record after an edit (recomputes the CRC), so that the content checks are reached.
fn reseal(bytes: &mut [u8; LEN]) {
    let crc = CRC.checksum(&bytes[..LEN - 4]);
    bytes[LEN - 4..].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn layout_matches_the_documented_table() {
    assert_eq!(LEN, 1719);
    assert_eq!(encoded_len(1), 567);
    let mut config = stand_in::config(700.0);
    config.config_version = 0x1234;
    config.model.load_min[0] = -0.25;
    config.model.load_max[5] = 0.125;
    config.calibration = CalibrationTrials::from_names(["a.c3d", "b.c3d"]).unwrap();
    let mut out = [0xAAu8; LEN + 2];
    assert_eq!(config.to_bytes(&mut out), Ok(LEN));
    assert_eq!(out[..4], *b"GENU");
    assert_eq!(out[4..6], CONFIG_FORMAT_VERSION.to_le_bytes());
    assert_eq!(out[4..6], 3u16.to_le_bytes());
    assert_eq!(out[6..8], 10u16.to_le_bytes());
    assert_eq!(out[8..10], [0x34, 0x12]);
    // The trajectory record, version byte first.
    assert_eq!(out[10], contact::FORMAT_VERSION);
    let mut record = [0u8; contact::ENCODED_LEN];
    config.trajectory.to_bytes(&mut record).unwrap();
    assert_eq!(out[10..211], record);
    assert_eq!(out[211..215], 700.0f32.to_le_bytes());
    assert_eq!(out[219..223], 1.0f32.to_le_bytes());
    // The calibration range: load_min at 223, load_max at 247.
    assert_eq!(out[223..227], (-0.25f32).to_le_bytes());
    assert_eq!(out[227..231], (-1000.0f32).to_le_bytes());
    assert_eq!(out[247 + 20..271], 0.125f32.to_le_bytes());
    // Group 1 (rectus femoris) starts at 271 + 128 with its strength, its prior 25 floats on.
    assert_eq!(out[399..403], 1169.0f32.to_le_bytes());
    config.model.groups[1].prior_n[6] = -12.5;
    config.to_bytes(&mut out).unwrap();
    assert_eq!(out[399 + 100 + 24..399 + 128], (-12.5f32).to_le_bytes());
    // Limits at 271 + 1280: flexion_min_rad first, then at +28 the iteration caps.
    assert_eq!(out[1551..1555], config.limits.flexion_min_rad.to_le_bytes());
    assert_eq!(out[1579..1581], 100u16.to_le_bytes());
    assert_eq!(out[1583..1587], 10_000u32.to_le_bytes());
    // The calibration trials, NUL-padded.
    assert_eq!(out[1587..1598], *b"a.c3d;b.c3d");
    assert!(out[1598..1715].iter().all(|&b| b == 0));
    let crc = CRC.checksum(&out[..1715]);
    assert_eq!(out[1715..1719], crc.to_le_bytes());
    assert_eq!(out[LEN..], [0xAA; 2]);
    let back = Config::from_bytes(&out[..LEN]).unwrap();
    assert_eq!(
        back.calibration.names().collect::<Vec<_>>(),
        ["a.c3d", "b.c3d"]
    );
}

/// Trial names: joined by `;`, refused when they do not fit or hold the separator; a field
/// that is not NUL-padded UTF-8 is refused by the decoder.
#[test]
fn calibration_trials_are_checked() {
    assert_eq!(CalibrationTrials::NONE.names().count(), 0);
    assert!(CalibrationTrials::from_names(["a;b"]).is_none());
    assert!(CalibrationTrials::from_names([""]).is_none());
    let long = "x".repeat(CALIBRATION_TRIALS_LEN + 1);
    assert!(CalibrationTrials::from_names([long.as_str()]).is_none());
    let exact = "x".repeat(CALIBRATION_TRIALS_LEN);
    assert!(CalibrationTrials::from_names([exact.as_str()]).is_some());
    let mut config = stand_in::config(700.0);
    config.calibration.0[5] = b'a';
    assert_eq!(config.validate(), Err(ConfigError::CalibrationTrials));
    config.calibration.0[0] = 0xFF;
    assert_eq!(config.validate(), Err(ConfigError::CalibrationTrials));
    let mut config = stand_in::config(700.0);
    config.model.load_min[2] = 1.0;
    config.model.load_max[2] = 0.5;
    assert_eq!(
        config.validate(),
        Err(ConfigError::Model(ModelError::CalibrationRange {
            feature: 2
        }))
    );
    config.model.load_min[2] = f32::NAN;
    assert_eq!(
        config.validate(),
        Err(ConfigError::Model(ModelError::CalibrationRange {
            feature: 2
        }))
    );
}

#[test]
fn round_trip_is_exact() {
    let config = stand_in::config(812.5);
    assert_eq!(Config::from_bytes(&encode(&config)), Ok(config));
}

#[test]
fn short_buffer_is_refused() {
    let mut out = [0u8; LEN - 1];
    assert_eq!(
        stand_in::config(700.0).to_bytes(&mut out),
        Err(ConfigError::BufferTooSmall {
            needed: LEN,
            got: LEN - 1
        })
    );
}

/// Each framing fault has its own error, checked before the CRC.
#[test]
fn framing_faults_are_distinct() {
    let good = encode(&stand_in::config(700.0));
    assert_eq!(
        Config::from_bytes(&good[..5]),
        Err(ConfigError::WrongLength {
            expected: LEN,
            got: 5
        })
    );
    let mut bad = good;
    bad[0] = b'X';
    assert_eq!(Config::from_bytes(&bad), Err(ConfigError::BadMagic));
    let mut bad = good;
    // Format-1 (no prior) and format-2 (no calibration range) records are refused, not
    // misread.
    for old in [1, 2] {
        bad[4] = old;
        assert_eq!(
            Config::from_bytes(&bad),
            Err(ConfigError::UnsupportedVersion {
                found: u16::from(old),
                supported: 3
            })
        );
    }
    let mut bad = good;
    bad[6] = 9;
    assert_eq!(
        Config::from_bytes(&bad),
        Err(ConfigError::GroupCount {
            found: 9,
            expected: 10
        })
    );
    assert_eq!(
        Config::from_bytes(&good[..LEN - 1]),
        Err(ConfigError::WrongLength {
            expected: LEN,
            got: LEN - 1
        })
    );
    // One flipped bit anywhere after the header is caught by the CRC.
    for byte in [10, 300, 1000, LEN - 5, LEN - 1] {
        let mut bad = good;
        bad[byte] ^= 0x08;
        assert!(
            matches!(Config::from_bytes(&bad), Err(ConfigError::Crc { .. })),
            "byte {byte}"
        );
    }
}

/// Intact records with out-of-range content: each part names itself.
#[test]
fn out_of_range_content_is_refused_by_part() {
    let check = |edit: &dyn Fn(&mut Config)| {
        let mut config = stand_in::config(700.0);
        edit(&mut config);
        Config::from_bytes(&encode(&config))
    };
    assert_eq!(
        check(&|c| c.trajectory.flexion_max_rad = c.trajectory.flexion_min_rad),
        Err(ConfigError::Trajectory(ContactError::EmptyRange))
    );
    assert_eq!(
        check(&|c| c.model.body_weight_n = 20_000.0),
        Err(ConfigError::Model(ModelError::BodyWeight))
    );
    assert_eq!(
        check(&|c| c.model.groups[7].f_max_n = f32::NAN),
        Err(ConfigError::Model(ModelError::Strength { group: 7 }))
    );
    assert_eq!(
        check(&|c| c.limits.force_max_n = -1.0),
        Err(ConfigError::Limits(LimitsError::ForceMax))
    );
    assert_eq!(
        check(&|c| c.limits.warm_max_iterations = 200),
        Err(ConfigError::Limits(LimitsError::WarmIterations))
    );
    assert_eq!(
        check(&|c| c.limits.staleness_us = 0),
        Err(ConfigError::Limits(LimitsError::Staleness))
    );
    assert_eq!(
        check(&|c| c.limits.flexion_min_rad = 4.0),
        Err(ConfigError::Limits(LimitsError::FlexionRange))
    );
    // A trajectory record with another version byte, resealed.
    let mut bytes = encode(&stand_in::config(700.0));
    bytes[10] = 7;
    reseal(&mut bytes);
    assert_eq!(
        Config::from_bytes(&bytes),
        Err(ConfigError::TrajectoryRecord(
            BytesError::UnsupportedVersion {
                found: 7,
                supported: 1
            }
        ))
    );
}

#[test]
fn errors_read_well() {
    let e = ConfigError::Crc {
        stored: 1,
        computed: 0xDEAD_BEEF,
    };
    assert_eq!(
        e.to_string(),
        "device config CRC-32 mismatch: stored 0x00000001, computed 0xdeadbeef"
    );
    assert_eq!(
        ConfigError::Model(ModelError::Strength { group: 2 }).to_string(),
        "device config: reduced model: group 2 f_max outside (0, 20 kN]"
    );
}

proptest! {
    /// Arbitrary bytes never panic and are never accepted unless they are a valid record.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1400)) {
        if let Ok(config) = Config::from_bytes(&bytes) {
            prop_assert_eq!(&encode(&config)[..], &bytes[..]);
        }
    }

    /// Intact (resealed) records with random edits to the content either decode to the same
    /// bytes or are refused by a content check, never by a framing one.
    #[test]
    fn resealed_edits_reach_the_content_checks(edits in proptest::collection::vec((10..LEN - 4, any::<u8>()), 1..8)) {
        let mut bytes = encode(&stand_in::config(700.0));
        for (i, b) in edits {
            bytes[i] = b;
        }
        reseal(&mut bytes);
        match Config::from_bytes(&bytes) {
            Ok(config) => prop_assert_eq!(encode(&config), bytes),
            Err(ConfigError::TrajectoryRecord(_) | ConfigError::Trajectory(_)
                | ConfigError::Model(_) | ConfigError::Limits(_)
                | ConfigError::CalibrationTrials) => {}
            Err(e) => prop_assert!(false, "framing error {e} after a reseal"),
        }
    }
}
