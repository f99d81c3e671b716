//! genu-firmware-sim: the firmware loop that wraps `genu-core` on the orthosis controller.
//!
//! The loop is a library, written once; a platform supplies the two things that differ between
//! a desktop simulator and the device (the split of mnemOS's Melpomene simulator, which swaps
//! the UART for another transport):
//! - a **link**, any `embedded-io` byte stream (`Read`, `ReadReady` and `Write` of
//!   [`embedded_io`]): a UART on the device, a pseudo-terminal or stdio on the host
//!   (`genu_host::device::link`), an in-memory pipe ([`MemLink`]) in tests and soaks;
//! - a **clock** ([`Clock`]): a microsecond time base for the schedule and a cycle counter for the
//!   solve cost (SysTick on the device, [`SimClock`] in tests, `std::time::Instant` on the host).
//!
//! # Tour
//! - [`Firmware`]: the loop. [`Firmware::poll`] drains the link into a fixed queue (decoding
//!   frames with `genu_core::wire`, answering `Hello` and configuration uploads at once);
//!   [`Firmware::tick`] runs once per fixed period and turns one queued sample into one
//!   `Estimate`. Counters ([`Counters`]) go out as `Stats`.
//! - [`Model`]: what the loop runs on each sample, built from the uploaded configuration bytes
//!   (`genu_core::reduced::Sample` → `genu_core::wire::EstimateReport`, the types
//!   `Message::Sample` and `Message::Estimate` carry). `genu_core::estimator::Estimator` implements it (configuration
//!   = a `genu_core::config::DeviceConfig` record, refused with [`config_error_detail`]);
//!   the loop's own tests use a small exact model.
//! - [`MemLink`]: a fixed-capacity in-memory duplex link.
//! - [`gait`]: a synthetic gait-like stream, bit-identical on host and target.
//!
//! # Timing policy (per sample)
//! - **Due time**: the first sample after a configuration anchors the schedule; sample `i` is
//!   due at `anchor + (time_us_i − time_us_0)` on the device's clock.
//! - **Late**: a sample that arrives more than one tick after it was due is counted `late`, and
//!   processed.
//! - **Stale**: a sample processed more than the model's staleness limit
//!   ([`Model::staleness_us`]; the configuration's `staleness_us` for the estimator, else
//!   [`LoopConfig::stale_after_ticks`]) after it was due, or whose `seq` does not advance (a
//!   duplicate or a reordering), is not solved: the last estimate is held and sent again under
//!   the sample's `seq`, flagged `STALE`, counted `stale_samples`.
//! - **Deadline**: a solve whose cycle count exceeds [`LoopConfig::deadline_cycles`] is flagged
//!   `DEADLINE_MISSED` and counted `deadline_misses`; its estimate is still sent.
//! - **Dropped**: a sample that finds the queue full is discarded, counted `dropped`.
//!
//! # Panics
//! None reachable: every slice access is checked, writes loop on `write` (not `write_all`, which
//! panics when a writer returns `Ok(0)`), counters wrap. The thumbv7em build in
//! `firmware-sim/qemu` links with a panic handler that refers to an undefined symbol, so any
//! panic path left after optimisation fails the link.
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![deny(unsafe_code)]

mod clock;
mod estimator;
mod firmware;
pub mod gait;
mod link;
mod model;

pub use clock::{Clock, SimClock};
pub use estimator::config_error_detail;
pub use firmware::{CONFIG_CAPACITY, Counters, Firmware, LoopConfig, LoopConfigError, QUEUE_LEN};
pub use link::{MemLink, MemLinkError};
pub use model::Model;

/// This firmware's version, `[major, minor, patch]`, sent in `Version`.
pub const FIRMWARE_VERSION: [u8; 3] = [0, 1, 0];
