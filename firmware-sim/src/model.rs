//! [`Model`]: what the loop runs on each sample.

/// One sample's inputs, as they came off the wire (`Message::Sample`, genu_core::wire
/// conventions: tibia frame, X anterior, Y proximal, Z lateral).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input {
    /// Knee flexion, positive in flexion.
    pub flexion_rad: f32,
    /// Force on the shank at the knee, exerted by the thigh side.
    pub force_n: [f32; 3],
    /// Moment on the shank about the tibia-frame origin.
    pub moment_nm: [f32; 3],
}

/// One sample's estimate: the fields of `Message::Estimate` the model fills (the loop adds
/// `seq`, `solve_cycles` and its own flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Medial contact force, compressive positive.
    pub medial_n: f32,
    /// Lateral contact force, compressive positive.
    pub lateral_n: f32,
    /// Total contact force.
    pub total_n: f32,
    /// One of `genu_core::wire::estimate_status`.
    pub status: u8,
    /// Solver iterations spent.
    pub iterations: u16,
    /// Bits of `genu_core::wire::estimate_flags`.
    pub flags: u8,
}

/// A per-sample estimator built from an uploaded configuration.
///
/// `from_config` sees bytes whose length and CRC-32 already passed the upload checks; it
/// validates their content. `step` must not panic and must return an [`Output`] for any
/// input, non-finite values included (flagged through `status`).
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

    /// Estimates the contact forces for one sample.
    fn step(&mut self, input: &Input) -> Output;

    /// How long after its due time a sample may be processed before it is stale, in µs;
    /// `None` leaves it to [`LoopConfig::stale_after_ticks`](crate::LoopConfig::stale_after_ticks).
    fn staleness_us(&self) -> Option<u64> {
        None
    }
}
