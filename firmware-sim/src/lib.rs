//! genu-firmware-sim: the firmware loop that wraps `genu-core` on the device.
//!
//! The loop (fixed tick, input queue, deadline check, link recovery) arrives with the device
//! protocol issue. It is generic over a link and a clock so that the same code runs on the host over
//! a pseudo-terminal and on an emulated Cortex-M4F.
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![deny(unsafe_code)]
