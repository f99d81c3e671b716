//! The device: the reduced model fitted for the orthosis controller, its configuration, sample
//! streams, the link to the firmware and the device in the loop.

pub mod bench_qp;
pub mod config;
#[cfg(feature = "serial")]
pub mod demo;
pub mod fault_injector;
pub mod link;
pub mod qp_reference;
pub mod reduce;
pub mod stream;
