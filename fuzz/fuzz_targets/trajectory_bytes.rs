//! The device-side trajectory decoder must never panic, and what it accepts must re-encode exactly.
#![no_main]
use genu_core::contact::{ENCODED_LEN, Trajectory};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(trajectory) = Trajectory::from_bytes(data) {
        let mut out = [0u8; ENCODED_LEN];
        let n = trajectory.to_bytes(&mut out).expect("buffer is ENCODED_LEN");
        assert_eq!(&out[..n], data);
        let _ = trajectory.validate();
    }
});
