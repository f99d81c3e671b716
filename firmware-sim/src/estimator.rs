//! genu-core's estimator as the loop's [`Model`].

use genu_core::config::{ConfigError, DeviceConfig};
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator, Estimator, Sample};
use genu_core::wire::EstimateReport;

use crate::{CONFIG_CAPACITY, Model};

/// The `detail` of `Fault { ConfigInvalid }` for each [`ConfigError`]: 1 wrong length, 2 bad
/// magic, 3 unsupported format version, 4 group count, 5 record CRC, 6 trajectory record,
/// 7 trajectory, 8 model, 9 limits, 10 buffer, 0 anything newer.
pub fn config_error_detail(error: &ConfigError) -> u32 {
    match error {
        ConfigError::WrongLength { .. } => 1,
        ConfigError::BadMagic => 2,
        ConfigError::UnsupportedVersion { .. } => 3,
        ConfigError::GroupCount { .. } => 4,
        ConfigError::Crc { .. } => 5,
        ConfigError::TrajectoryRecord(_) => 6,
        ConfigError::Trajectory(_) => 7,
        ConfigError::Model(_) => 8,
        ConfigError::Limits(_) => 9,
        ConfigError::BufferTooSmall { .. } => 10,
        _ => 0,
    }
}

/// The default model: the firmware's. Not generic, so that its step is
/// [`DefaultEstimator::step_default`], compiled in genu-core at full speed even when the
/// firmware's own crates are optimised for size (`firmware-sim/qemu`).
impl Model for DefaultEstimator {
    fn from_config(bytes: &[u8]) -> Result<Self, u32> {
        let mut slot = None;
        Self::configure(&mut slot, bytes)?;
        slot.ok_or(0)
    }

    /// In place ([`Estimator::configure_in`]): only the decoded configuration (1.3 kB for the
    /// default model) is on the stack besides the loop.
    fn configure(slot: &mut Option<Self>, bytes: &[u8]) -> Result<(), u32> {
        const {
            assert!(
                DeviceConfig::<DEFAULT_GROUPS>::ENCODED_LEN <= CONFIG_CAPACITY,
                "the device configuration does not fit the upload buffer"
            );
        };
        let mut config = DeviceConfig::<DEFAULT_GROUPS>::blank();
        DeviceConfig::read_into(bytes, &mut config).map_err(|e| config_error_detail(&e))?;
        Estimator::configure_in(slot, &config)
            .map(|_| ())
            .map_err(|e| config_error_detail(&e))
    }

    fn step(&mut self, sample: &Sample) -> EstimateReport {
        self.step_default(sample).report()
    }

    fn staleness_us(&self) -> Option<u64> {
        Some(u64::from(self.limits().staleness_us))
    }
}
