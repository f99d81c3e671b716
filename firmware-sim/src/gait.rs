//! A synthetic gait-like input stream, the same on every target: the loop's test signal until
//! genu derives a recorded stream from real gait (it is **not** recorded data).
//!
//! One stride lasts [`STRIDE_S`]; stance is the first [`STANCE_FRACTION`]. With `s ∈ [0, 1)`
//! the phase within stance and `b(c, w) = exp(−((s − c)/w)²)` a bump:
//! ```text
//! F_y  = −W (0.10 + 1.05 b(0.25, 0.12) + 0.95 b(0.75, 0.12))   in stance, −0.05 W in swing
//! M_x  = 0.030 m · F_y        (adduction moment; sign as genu_core::reduced's tests)
//! M_z  = 0.012 m · F_y · (1 + 0.3 sin 2πs)
//! F_x  = 0.05 F_y · cos 2πs,  F_z = 0.02 F_y,  M_y = 0
//! θ    = 0.10 + 0.25 b(0.20, 0.15) rad in stance, up to 1.05 rad mid-swing
//! ```
//! Everything goes through `libm`, so the host and the Cortex-M4F compute bit-identical
//! samples from the index alone.

use genu_core::reduced::Sample;

/// Stride period in seconds.
pub const STRIDE_S: f32 = 1.1;

/// Fraction of the stride in stance.
pub const STANCE_FRACTION: f32 = 0.6;

fn bump(s: f32, centre: f32, width: f32) -> f32 {
    let u = (s - centre) / width;
    libm::expf(-u * u)
}

/// Sample `index` of the stream at `rate_hz`, for a body weight of `body_weight_n`.
pub fn sample(index: u32, rate_hz: f32, body_weight_n: f32) -> Sample {
    let t = index as f32 / rate_hz;
    let phase = libm::fmodf(t, STRIDE_S) / STRIDE_S;
    let tau = core::f32::consts::TAU;
    let (flexion_rad, force_y_n, s) = if phase < STANCE_FRACTION {
        let s = phase / STANCE_FRACTION;
        let fy = -body_weight_n * (0.10 + 1.05 * bump(s, 0.25, 0.12) + 0.95 * bump(s, 0.75, 0.12));
        (0.10 + 0.25 * bump(s, 0.20, 0.15), fy, s)
    } else {
        let w = (phase - STANCE_FRACTION) / (1.0 - STANCE_FRACTION);
        let flexion = 0.10 + 0.95 * libm::sinf(core::f32::consts::PI * w);
        (flexion, -0.05 * body_weight_n, w)
    };
    Sample {
        flexion_rad,
        force_n: [
            0.05 * force_y_n * libm::cosf(tau * s),
            force_y_n,
            0.02 * force_y_n,
        ],
        moment_nm: [
            0.030 * force_y_n,
            0.0,
            0.012 * force_y_n * (1.0 + 0.3 * libm::sinf(tau * s)),
        ],
    }
}
