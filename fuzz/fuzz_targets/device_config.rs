//! The device configuration decoder must never panic; what it accepts must re-encode exactly and
//! run the estimator without panicking. Inputs shorter than a record are also tried after a
//! valid header and CRC are forced on, so that the content checks are reached.
#![no_main]
use genu_core::config::{CONFIG_FORMAT_VERSION, DeviceConfig, MAGIC};
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator, Sample};
use genu_core::wire::CRC;
use libfuzzer_sys::fuzz_target;

type Config = DeviceConfig<DEFAULT_GROUPS>;

fn exercise(bytes: &[u8]) {
    if let Ok(config) = Config::from_bytes(bytes) {
        let mut out = [0u8; Config::ENCODED_LEN];
        let n = config.to_bytes(&mut out).expect("buffer is ENCODED_LEN");
        assert_eq!(&out[..n], bytes);
        let mut estimator = DefaultEstimator::new(&config).expect("accepted config is valid");
        let _ = estimator.step(&Sample {
            flexion_rad: 0.5,
            force_n: [0.0, -700.0, 0.0],
            moment_nm: [-20.0, 0.0, 10.0],
        });
    }
}

fuzz_target!(|data: &[u8]| {
    exercise(data);
    // Sealed variant: header forced valid, payload from the input, CRC recomputed.
    let mut sealed = [0u8; Config::ENCODED_LEN];
    sealed[..4].copy_from_slice(&MAGIC);
    sealed[4..6].copy_from_slice(&CONFIG_FORMAT_VERSION.to_le_bytes());
    sealed[6..8].copy_from_slice(&(DEFAULT_GROUPS as u16).to_le_bytes());
    let body = Config::ENCODED_LEN - 4;
    for (dst, src) in sealed[8..body].iter_mut().zip(data) {
        *dst = *src;
    }
    let crc = CRC.checksum(&sealed[..body]);
    sealed[body..].copy_from_slice(&crc.to_le_bytes());
    exercise(&sealed);
});
