//! genu-core: the part of genu that runs on the orthosis controller.
//!
//! `#![no_std]`, no allocation, `f32`, fixed sizes. Every call on the per-sample path returns a
//! status instead of panicking. The host (`genu-host`) and the firmware loop (`genu-firmware-sim`)
//! depend on this crate, never the reverse.
//!
//! # Tour
//! From the solver up to the estimator the device runs:
//! - [`qp`]: the real-time QP solver (dense, fixed sizes, dual active set on a least-distance
//!   problem, warm starts, a [`qp::Status`] on every outcome), generic over `f32` and `f64`.
//! - [`contact`]: contact-point trajectories, cubics of flexion ([`contact::Trajectory`]), and
//!   their byte record; the generic LCP trajectory ([`contact::LCP`]).
//! - [`reduced`]: the reduced knee model (K muscle groups, two contact forces, three balance
//!   equations), its input [`reduced::Sample`] and the QP it builds per sample; a literature
//!   stand-in model.
//! - [`wire`]: the host ⇄ device protocol: [`wire::Message`] (a `Sample` carries a
//!   [`reduced::Sample`], an `Estimate` a [`wire::EstimateReport`]), frames, the stream
//!   accumulator, the configuration upload.
//! - [`config`]: the versioned, CRC-protected device configuration (trajectory, model, limits)
//!   and its validation.
//! - [`estimator`]: sample in, estimate out: validation, clamping, warm/cold starts, held
//!   estimates on failure ([`estimator::DefaultEstimator`]); [`estimator::Estimate::report`]
//!   is what the device sends.
//!
//! It must compile for `thumbv7em-none-eabihf` with no `std` feature, which CI checks on its
//! own because workspace feature unification would hide a `std` leak.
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
