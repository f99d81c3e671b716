//! [`Model`]: what the loop runs on each sample.

use genu_core::reduced::Sample;
use genu_core::wire::EstimateReport;

/// A per-sample estimator built from an uploaded configuration.
///
/// `from_config` sees bytes whose length and CRC-32 already passed the upload checks; it
/// validates their content. `step` must not panic and must return an estimate for any sample,
/// non-finite values included (flagged through `status`).
pub trait Model: Sized {
    /// Builds the model from configuration bytes.
    ///
    /// # Errors
    /// A validator-specific detail code, sent back in `Fault { ConfigInvalid, detail }`.
    fn from_config(bytes: &[u8]) -> Result<Self, u32>;

    /// Builds the model for `bytes` into `slot` (what the loop calls on `ConfigCommit`). On
    /// error `slot` must be left as it was: the old configuration stays active. The default
    /// moves [`from_config`](Self::from_config)'s value in; a model too large to exist twice on
    /// the device's stack overrides it to build in place.
    ///
    /// # Errors
    /// As [`from_config`](Self::from_config).
    fn configure(slot: &mut Option<Self>, bytes: &[u8]) -> Result<(), u32> {
        *slot = Some(Self::from_config(bytes)?);
        Ok(())
    }

    /// Estimates the contact forces for one sample (as it came off the wire, `Message::Sample`):
    /// the forces, `status`, `iterations` and `flags` of the report; the loop sets `seq` and
    /// `solve_cycles` and adds its own flags.
    fn step(&mut self, sample: &Sample) -> EstimateReport;

    /// How long after its due time a sample may be processed before it is stale, in µs;
    /// `None` leaves it to [`LoopConfig::stale_after_ticks`](crate::LoopConfig::stale_after_ticks).
    fn staleness_us(&self) -> Option<u64> {
        None
    }
}
