//! The scalar the solver runs on: `f32` on the device, `f64` for host comparisons.
//!
//! A small trait of our own instead of `num-traits` or `std`: the solver needs only field arithmetic,
//! `sqrt`, `abs`, a finiteness test and a few constants. `sqrt` and `abs` are correctly rounded
//! (IEEE 754), so the host and the device compute the same bits: `libm` on the host, and for f32
//! on a hard-float Arm target ([`sqrtf`]) the FPU's `vsqrt.f32`, since `libm::sqrtf` is a software
//! loop there (≈ 10× the instructions of the hardware square root on the Cortex-M4F).

use core::fmt::{Debug, Display};
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A floating-point scalar usable by the QP solver (implemented for `f32` and `f64`).
pub trait Real:
    Copy
    + Debug
    + Display
    + PartialOrd
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + 'static
{
    /// Additive identity.
    const ZERO: Self;
    /// Multiplicative identity.
    const ONE: Self;
    /// Magnitude from which a bound counts as absent: `upper >= UNBOUNDED` or
    /// `lower <= -UNBOUNDED` (1e30, like DAQP's `DAQP_INF`). Infinities are rejected as input.
    const UNBOUNDED: Self;
    /// Default absolute tolerance on constraint violation (see `Settings::primal_tol`).
    const DEFAULT_PRIMAL_TOL: Self;
    /// Default absolute tolerance on multiplier sign (see `Settings::dual_tol`).
    const DEFAULT_DUAL_TOL: Self;
    /// Default relative pivot threshold (see `Settings::pivot_tol`).
    const DEFAULT_PIVOT_TOL: Self;
    /// Machine epsilon (the gap between 1 and the next value): the scale of one rounding.
    const EPSILON: Self;

    /// Square root (`libm`).
    fn sqrt(self) -> Self;
    /// Absolute value (`libm`).
    fn abs(self) -> Self;
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// Widening (or identity) conversion, for reporting and host comparisons.
    fn to_f64(self) -> f64;
    /// Rounding (or identity) conversion from `f64`.
    fn from_f64(value: f64) -> Self;
}

/// Whether every entry of `s` is finite, as one multiply-add per entry: `v · 0` is ±0 for a
/// finite `v` and NaN for NaN or ±∞, and NaN survives the sum (no fast-math: the compiler may
/// not fold `v · 0`). About half the instructions of a per-entry exponent test on the
/// Cortex-M4F, where it is the set-up's largest cost after the problem's own arithmetic.
pub(crate) fn all_finite<T: Real, const L: usize>(s: &[T; L]) -> bool {
    // Fixed length: the loop unrolls to a load and a multiply-add per entry.
    let mut acc = T::ZERO;
    for &v in s {
        acc += v * T::ZERO;
    }
    #[allow(clippy::float_cmp)] // exact: the sum is ±0 or NaN
    let finite = acc == T::ZERO;
    finite
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const UNBOUNDED: Self = 1e30;
    // About 100 ulp at unit scale: rounding in x = R⁻¹u + x0 stays well below it for
    // unit-scaled problems, and 1e-5 of a body weight is ~8 mN.
    const DEFAULT_PRIMAL_TOL: Self = 1e-5;
    const DEFAULT_DUAL_TOL: Self = 1e-5;
    // A pivot below 1e-5 of its diagonal (an angle below ~3 mrad to the span of the working
    // set) is not resolvable in f32 once the Gram entries carry ~1e-7 relative error.
    const DEFAULT_PIVOT_TOL: Self = 1e-5;
    const EPSILON: Self = f32::EPSILON;

    fn sqrt(self) -> Self {
        sqrtf(self)
    }
    fn abs(self) -> Self {
        libm::fabsf(self)
    }
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[allow(clippy::cast_possible_truncation)]
    fn from_f64(value: f64) -> Self {
        value as f32
    }
}

/// Correctly rounded f32 square root: `vsqrt.f32` on hard-float Arm (every `eabihf` Arm target
/// has a VFP unit: Cortex-M4F/M7/M33 `thumbv7em`/`thumbv8m` and A-profile `armv7`), `libm`
/// elsewhere. Both round correctly, so both give the same bits.
#[inline]
#[allow(unsafe_code)] // one FPU instruction; the crate's only unsafe block
pub fn sqrtf(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let root: u32;
        // The value goes through a core register and a clobbered s15: stable Rust does not
        // enable the `sreg` operand class for this target (its FPU is an LLVM-only feature).
        // SAFETY: FPU register moves and `vsqrt.f32` only; s15 is declared clobbered; no
        // memory, stack or flags.
        unsafe {
            core::arch::asm!(
                "vmov s15, {x}",
                "vsqrt.f32 s15, s15",
                "vmov {root}, s15",
                x = in(reg) x.to_bits(),
                root = lateout(reg) root,
                out("s15") _,
                options(pure, nomem, nostack, preserves_flags)
            );
        }
        f32::from_bits(root)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const UNBOUNDED: Self = 1e30;
    const DEFAULT_PRIMAL_TOL: Self = 1e-10;
    const DEFAULT_DUAL_TOL: Self = 1e-10;
    const DEFAULT_PIVOT_TOL: Self = 1e-10;
    const EPSILON: Self = f64::EPSILON;

    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    fn abs(self) -> Self {
        libm::fabs(self)
    }
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn from_f64(value: f64) -> Self {
        value
    }
}
