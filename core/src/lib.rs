//! genu-core: the part of genu that runs on the orthosis controller.
//!
//! `#![no_std]`, no allocation, `f32`, fixed sizes. Every call on the per-sample path returns a
//! status instead of panicking. The host (`genu-host`) and the firmware loop (`genu-firmware-sim`)
//! depend on this crate, never the reverse.
//!
//! # Tour
//! The layers arrive with the issues that need them: contact-point trajectories (`contact`), the
//! reduced knee model and its real-time QP (`qp`), the wire protocol (`wire`) and the device
//! configuration format (`config`). Until then this crate only pins the build: it must compile for
//! `thumbv7em-none-eabihf` with no `std` feature, which CI checks on its own because workspace
//! feature unification would hide a `std` leak.
//! - [`wire`]: the host ⇄ device protocol (frames, stream accumulator, configuration upload).
//! - [`reduced`]: the reduced knee model (K muscle groups, two contact forces, three balance
//!   equations) and the QP it builds per sample; a literature stand-in model.
//! - [`estimator`]: sample in, estimate out: validation, clamping, warm/cold starts, held
//!   estimates on failure ([`estimator::DefaultEstimator`]).
//! - [`config`]: the versioned, CRC-protected device configuration (trajectory, model, limits)
//!   and its validation.
//!
//! # Conventions
//! - SI units, with the unit in every name (`flexion_rad`, `force_n`, `cop_m`).
//! - Maths through `libm` so that host runs reproduce the device's numerics (f32 square roots
//!   through [`qp::sqrtf`]: the FPU's, on hard-float Arm, with the same correctly rounded bits).
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![deny(unsafe_code)]

pub mod config;
pub mod contact;
pub mod estimator;
pub mod qp;
pub mod reduced;
pub mod wire;
