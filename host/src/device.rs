//! The device, the fourth wing: from the full model to what the orthosis controller runs, and
//! the tools that talk to it. [`reduce`] fits the reduced knee model (muscle groups, lines of
//! action, the group-force prior) from the musculoskeletal model on a subject; [`calibrate`]
//! fits it on a set of trials and judges it leaving one trial out; [`config`]
//! reads and writes the device configuration (genu-core's binary record, or its TOML view);
//! [`stream`] reads and writes sample streams (flexion and knee load per sample, from the
//! inverse dynamics or a recording); [`qp_reference`] solves the device's QP with clarabel and
//! [`bench_qp`] times both; [`link`] drives the firmware loop (a process, a pty or a serial
//! port) through the wire protocol; [`fault_injector`] corrupts frames on the way; `demo`
//! (feature `serial`) is the device in the loop on genu's own fixtures. What crosses to the
//! device is genu-core's: a `DeviceConfig`, `Sample`s in, `EstimateReport`s back.

pub mod bench_qp;
pub mod calibrate;
pub mod config;
#[cfg(feature = "serial")]
pub mod demo;
pub mod fault_injector;
pub mod link;
pub mod qp_reference;
pub mod reduce;
pub mod stream;
