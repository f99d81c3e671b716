//! Tests of the device configuration encoding and validation.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use super::*;
use crate::reduced::stand_in;

#[test]
fn stand_in_round_trips() {
    let config = stand_in::config(700.0);
    let mut out = [0u8; encoded_len(10)];
    assert_eq!(
        config.to_bytes(&mut out),
        Ok(DeviceConfig::<10>::ENCODED_LEN)
    );
    assert_eq!(DeviceConfig::<10>::from_bytes(&out), Ok(config));
}
