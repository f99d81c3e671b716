//! Zero-lag Butterworth low-pass filtering and finite differences of uniformly sampled signals
//! (marker trajectories, natural coordinates, joint angles).
//!
//! # What "4th-order zero-lag Butterworth" means here
//! The biomechanics meaning (Winter 2009, §3.4.4.3): a **2nd-order** Butterworth low-pass
//! ([`Butterworth2`]) run forward and then backward over the signal. The backward pass cancels
//! the phase of the forward one (no lag) and squares the magnitude, so the roll-off is that of
//! a 4th-order filter (−24 dB/octave). A 4th-order design run both ways would be an 8th-order
//! response; genu does not call that "4th order".
//!
//! Squaring the magnitude moves the −3 dB point: one pass is −3 dB at its design cutoff, two
//! passes are −6 dB there. [`low_pass`] and [`Butterworth2::zero_lag`] therefore design the
//! single pass for a higher cutoff, so that the **combined** response is −3 dB
//! (`|H|² = 1/√2`) at the requested cutoff. With the prewarped analogue frequency
//! `Ω = tan(π f / f_s)` the two-pass magnitude is `1 / (1 + (Ω/Ω_d)⁴)`, which is `1/√2` at
//! `Ω_c = C Ω_d` with `C = (√2 − 1)^{1/4} ≈ 0.802`: the design uses `Ω_d = Ω_c / C`
//! (Winter's correction, applied to the prewarped frequency so it is exact for the digital
//! filter; 6 Hz at 120 Hz becomes a 7.445 Hz single-pass design). To reproduce code that runs
//! `filtfilt(butter(2, fc / (fs/2)))` without the correction, use [`Butterworth2::design`].
//!
//! # Design and edges
//! Coefficients come from the analogue prototype `Ω²/(s² + √2 Ω s + Ω²)` by the bilinear
//! transform with prewarping, so the digital filter is exactly −3 dB at its design cutoff.
//! [`Butterworth2::filtfilt`] handles the ends as SciPy's `scipy.signal.filtfilt` does by
//! default: odd reflection padding of `3 · max(len(a), len(b)) = 9` samples at each end (about
//! `2 x[0] − x[k]`), each pass started from the filter's steady state for the first padded
//! sample, and the padding cut off. Its output matches SciPy to rounding (tests).
//!
//! # Finite differences
//! [`derivative`] and [`second_derivative`]: central differences inside, second-order one-sided
//! differences at the two ends, so the result has the input's length and time base.

use std::f64::consts::{PI, SQRT_2};

/// Winter's two-pass cutoff correction `C = (√2 − 1)^{1/4}`.
const TWO_PASS_CORRECTION: f64 = 0.802_243_262_923_150_2;

/// Padding at each end, SciPy's default `3 · max(len(a), len(b))` for a biquad.
const PAD_LEN: usize = 9;

/// Errors of filtering and differentiation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// A sample is NaN or infinite (missing data must be filled or cut first).
    #[error("sample {index} is {value}: the signal must be finite (fill or cut gaps first)")]
    NonFinite {
        /// 0-based sample index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The signal is too short for the operation.
    #[error("the signal has {len} samples; {what} needs at least {needed}")]
    TooShort {
        /// Samples given.
        len: usize,
        /// Samples needed.
        needed: usize,
        /// The operation.
        what: &'static str,
    },
    /// The sampling rate is not a positive finite number.
    #[error("sampling rate {rate_hz} Hz is not a positive finite number")]
    BadRate {
        /// The offending rate.
        rate_hz: f64,
    },
    /// The cutoff is not strictly between 0 and the Nyquist frequency.
    #[error("cutoff {cutoff_hz} Hz is not in (0, {} Hz), the Nyquist range at {rate_hz} Hz", rate_hz / 2.0)]
    BadCutoff {
        /// The offending cutoff.
        cutoff_hz: f64,
        /// The sampling rate.
        rate_hz: f64,
    },
}

/// A 2nd-order Butterworth low-pass section: `H(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth2 {
    b: [f64; 3],
    a: [f64; 3],
    rate_hz: f64,
    design_cutoff_hz: f64,
}

impl Butterworth2 {
    /// A single-pass design, −3 dB at `cutoff_hz` (SciPy `butter(2, cutoff_hz / (rate_hz / 2))`).
    pub fn design(cutoff_hz: f64, rate_hz: f64) -> Result<Self, FilterError> {
        check_cutoff(cutoff_hz, rate_hz)?;
        let omega = (PI * cutoff_hz / rate_hz).tan();
        Ok(Self::from_prewarped(omega, rate_hz))
    }

    /// The design whose forward-backward use ([`Self::filtfilt`]) is −3 dB at `cutoff_hz`: the
    /// single pass is designed for the prewarped cutoff divided by `C = (√2 − 1)^{1/4}`.
    pub fn zero_lag(cutoff_hz: f64, rate_hz: f64) -> Result<Self, FilterError> {
        check_cutoff(cutoff_hz, rate_hz)?;
        let omega = (PI * cutoff_hz / rate_hz).tan() / TWO_PASS_CORRECTION;
        Ok(Self::from_prewarped(omega, rate_hz))
    }

    /// Bilinear transform `s = (1 − z⁻¹)/(1 + z⁻¹)` of `Ω²/(s² + √2 Ω s + Ω²)`.
    fn from_prewarped(omega: f64, rate_hz: f64) -> Self {
        let o2 = omega * omega;
        let d = 1.0 + SQRT_2 * omega + o2;
        let k = o2 / d;
        Self {
            b: [k, 2.0 * k, k],
            a: [1.0, 2.0 * (o2 - 1.0) / d, (1.0 - SQRT_2 * omega + o2) / d],
            rate_hz,
            design_cutoff_hz: omega.atan() * rate_hz / PI,
        }
    }

    /// Numerator coefficients `(b0, b1, b2)`.
    pub fn b(&self) -> [f64; 3] {
        self.b
    }

    /// Denominator coefficients `(1, a1, a2)`.
    pub fn a(&self) -> [f64; 3] {
        self.a
    }

    /// Sampling rate the filter was designed for.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The −3 dB frequency of a single pass.
    pub fn design_cutoff_hz(&self) -> f64 {
        self.design_cutoff_hz
    }

    /// Single-pass magnitude `|H(e^{jω})|` at `f_hz`, from the coefficients.
    pub fn gain(&self, f_hz: f64) -> f64 {
        let w = 2.0 * PI * f_hz / self.rate_hz;
        let at = |c: &[f64; 3]| {
            let re = c[0] + c[1] * w.cos() + c[2] * (2.0 * w).cos();
            let im = c[1] * w.sin() + c[2] * (2.0 * w).sin();
            re.hypot(im)
        };
        at(&self.b) / at(&self.a)
    }

    /// Magnitude of the forward-backward filter, `|H|²` (its phase is zero).
    pub fn zero_lag_gain(&self, f_hz: f64) -> f64 {
        self.gain(f_hz).powi(2)
    }

    /// Forward-backward filtering with SciPy's default edge handling (module docs). Needs more
    /// than 9 samples, all finite.
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>, FilterError> {
        check_finite(x)?;
        if x.len() <= PAD_LEN {
            return Err(FilterError::TooShort {
                len: x.len(),
                needed: PAD_LEN + 1,
                what: "zero-lag filtering (9 samples of padding at each end)",
            });
        }
        let (first, last) = (x[0], x[x.len() - 1]);
        let mut ext = Vec::with_capacity(x.len() + 2 * PAD_LEN);
        ext.extend((1..=PAD_LEN).rev().map(|k| 2.0 * first - x[k]));
        ext.extend_from_slice(x);
        ext.extend((1..=PAD_LEN).map(|k| 2.0 * last - x[x.len() - 1 - k]));
        self.run(&mut ext);
        ext.reverse();
        self.run(&mut ext);
        ext.reverse();
        Ok(ext[PAD_LEN..PAD_LEN + x.len()].to_vec())
    }

    /// One pass in place (transposed direct form II), started from the steady state for a
    /// constant input equal to the first sample (SciPy's `lfilter_zi` scaled by it).
    pub(crate) fn run(&self, y: &mut [f64]) {
        let ([b0, b1, b2], [_, a1, a2]) = (self.b, self.a);
        let dc = (b0 + b1 + b2) / (1.0 + a1 + a2);
        let x0 = y.first().copied().unwrap_or(0.0);
        let mut z1 = (b2 - a2 * dc) * x0;
        let mut z0 = (b1 + b2 - (a1 + a2) * dc) * x0;
        for s in y.iter_mut() {
            let x = *s;
            let out = b0 * x + z0;
            z0 = b1 * x - a1 * out + z1;
            z1 = b2 * x - a2 * out;
            *s = out;
        }
    }
}

/// Zero-lag low-pass: [`Butterworth2::zero_lag`] run forward and backward, −3 dB at `cutoff_hz`.
pub fn low_pass(x: &[f64], cutoff_hz: f64, rate_hz: f64) -> Result<Vec<f64>, FilterError> {
    Butterworth2::zero_lag(cutoff_hz, rate_hz)?.filtfilt(x)
}

/// First time derivative (units of `x` per second): `(x[i+1] − x[i−1]) / 2h` inside,
/// `(∓3 x[e] ± 4 x[e±1] ∓ x[e±2]) / 2h` at the ends (exact for quadratics). Needs 3 samples.
pub fn derivative(x: &[f64], rate_hz: f64) -> Result<Vec<f64>, FilterError> {
    check_rate(rate_hz)?;
    check_finite(x)?;
    let n = check_len(x, 3, "the first derivative")?;
    let half = rate_hz / 2.0;
    let mut d = Vec::with_capacity(n);
    d.push((-3.0 * x[0] + 4.0 * x[1] - x[2]) * half);
    d.extend(x.windows(3).map(|w| (w[2] - w[0]) * half));
    d.push((3.0 * x[n - 1] - 4.0 * x[n - 2] + x[n - 3]) * half);
    Ok(d)
}

/// Second time derivative (units of `x` per second²): `(x[i+1] − 2 x[i] + x[i−1]) / h²` inside,
/// `(2 x[e] − 5 x[e±1] + 4 x[e±2] − x[e±3]) / h²` at the ends (exact for cubics). Needs 4
/// samples.
pub fn second_derivative(x: &[f64], rate_hz: f64) -> Result<Vec<f64>, FilterError> {
    check_rate(rate_hz)?;
    check_finite(x)?;
    let n = check_len(x, 4, "the second derivative")?;
    let r2 = rate_hz * rate_hz;
    let end = |a: f64, b: f64, c: f64, d: f64| (2.0 * a - 5.0 * b + 4.0 * c - d) * r2;
    let mut d = Vec::with_capacity(n);
    d.push(end(x[0], x[1], x[2], x[3]));
    d.extend(x.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]) * r2));
    d.push(end(x[n - 1], x[n - 2], x[n - 3], x[n - 4]));
    Ok(d)
}

fn check_rate(rate_hz: f64) -> Result<(), FilterError> {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        Ok(())
    } else {
        Err(FilterError::BadRate { rate_hz })
    }
}

fn check_cutoff(cutoff_hz: f64, rate_hz: f64) -> Result<(), FilterError> {
    check_rate(rate_hz)?;
    if cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < rate_hz / 2.0 {
        Ok(())
    } else {
        Err(FilterError::BadCutoff { cutoff_hz, rate_hz })
    }
}

fn check_finite(x: &[f64]) -> Result<(), FilterError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(FilterError::NonFinite {
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

fn check_len(x: &[f64], needed: usize, what: &'static str) -> Result<usize, FilterError> {
    if x.len() >= needed {
        Ok(x.len())
    } else {
        Err(FilterError::TooShort {
            len: x.len(),
            needed,
            what,
        })
    }
}

#[cfg(test)]
mod tests {

    use super::*;

    /// The reference input: `x[k] = sin(2π·2k/120) + 0.5 cos(2π·15k/120) + 0.01 k`.
    fn reference_input(n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| {
                let k = k as f64;
                (2.0 * PI * 2.0 * k / 120.0).sin()
                    + 0.5 * (2.0 * PI * 15.0 * k / 120.0).cos()
                    + 0.01 * k
            })
            .collect()
    }

    #[track_caller]
    fn assert_all_close(a: &[f64], b: &[f64], tol: f64) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol, "sample {i}: {x} vs {y}");
        }
    }

    #[test]
    fn coefficients_match_scipy() {
        // SciPy 1.17.1: scipy.signal.butter(2, 6/(120/2)).
        let f = Butterworth2::design(6.0, 120.0).unwrap();
        assert_all_close(
            &f.b(),
            &[
                0.020083365564211232,
                0.040166731128422464,
                0.020083365564211232,
            ],
            1e-15,
        );
        assert_all_close(
            &f.a(),
            &[1.0, -1.5610180758007182, 0.6413515380575631],
            1e-15,
        );
        // SciPy 1.17.1: C = (sqrt(2)-1)**0.25; wn = 2/pi*arctan(tan(pi*6/120)/C);
        // scipy.signal.butter(2, wn).
        let f = Butterworth2::zero_lag(6.0, 120.0).unwrap();
        assert_all_close(
            &f.b(),
            &[
                0.02956907471621274,
                0.05913814943242548,
                0.02956907471621274,
            ],
            1e-15,
        );
        assert_all_close(
            &f.a(),
            &[1.0, -1.4581038604613412, 0.5763801593261921],
            1e-15,
        );
        assert!((f.design_cutoff_hz() - 7.445405235658131).abs() < 1e-12);
        assert!((TWO_PASS_CORRECTION - (SQRT_2 - 1.0).powf(0.25)).abs() < 1e-16);
    }

    #[test]
    fn filtfilt_matches_scipy() {
        let x = reference_input(24);
        // SciPy 1.17.1, x as in reference_input(24):
        // b, a = scipy.signal.butter(2, 6/(120/2)); scipy.signal.filtfilt(b, a, x)
        let plain = [
            0.505259117661637,
            0.49793525762794694,
            0.49684297076241324,
            0.5092921325044496,
            0.5398069799069692,
            0.5884986207034296,
            0.6507623645383025,
            0.7189184601332127,
            0.7851951986780188,
            0.8445887436937428,
            0.8961362992043835,
            0.9420095526272229,
            0.9850643121380966,
            1.0263488463174453,
            1.0640677981533866,
            1.0946211184754149,
            1.115098993767013,
            1.12573636314153,
            1.1308250719012225,
            1.137448415980449,
            1.1526319465968735,
            1.1803748482630196,
            1.2200285276684315,
            1.2666244333242935,
        ];
        let y = Butterworth2::design(6.0, 120.0)
            .unwrap()
            .filtfilt(&x)
            .unwrap();
        assert_all_close(&y, &plain, 1e-9);
        // SciPy 1.17.1: C = (sqrt(2)-1)**0.25; wn = 2/pi*arctan(tan(pi*6/120)/C);
        // b, a = scipy.signal.butter(2, wn); scipy.signal.filtfilt(b, a, x)
        let corrected = [
            0.5107123930773686,
            0.4656157724762568,
            0.43428443378253845,
            0.4301500250952185,
            0.46127768277153036,
            0.5267999403743352,
            0.6161836729065344,
            0.712851116489572,
            0.8008250716320643,
            0.8710345886689882,
            0.9239086810147746,
            0.9669102435400888,
            1.008529203001453,
            1.052273789059732,
            1.094176419527173,
            1.125266331978116,
            1.1375511543544599,
            1.1299860231651004,
            1.110888144185011,
            1.095277369234396,
            1.0984944596067066,
            1.1294793009081492,
            1.187090427641779,
            1.2608230429200151,
        ];
        assert_all_close(&low_pass(&x, 6.0, 120.0).unwrap(), &corrected, 1e-9);
        // Shortest accepted length (padlen + 1 = 10): the padding reaches the far end.
        // SciPy 1.17.1: scipy.signal.filtfilt(*scipy.signal.butter(2, 6/(120/2)), x[:10])
        let short = [
            0.4703270228975233,
            0.4676977492589005,
            0.47771274086649285,
            0.5098766383254331,
            0.5710576324096337,
            0.6636498049700477,
            0.7849504025307092,
            0.9283492646535674,
            1.0857125001209833,
            1.2494870244547986,
        ];
        let y = Butterworth2::design(6.0, 120.0)
            .unwrap()
            .filtfilt(&x[..10])
            .unwrap();
        assert_all_close(&y, &short, 1e-9);
    }

    #[test]
    fn gain_follows_the_prewarped_butterworth_magnitude() {
        let f = Butterworth2::zero_lag(6.0, 120.0).unwrap();
        let omega_d = (PI * f.design_cutoff_hz() / 120.0).tan();
        for f_hz in [0.0, 0.5, 3.0, 6.0, 7.445, 15.0, 30.0, 59.0] {
            let ratio = (PI * f_hz / 120.0).tan() / omega_d;
            let analytic = 1.0 / (1.0 + ratio.powi(4)).sqrt();
            assert!((f.gain(f_hz) - analytic).abs() < 1e-12, "{f_hz} Hz");
        }
        // The combined response is −3 dB exactly at the requested cutoff; one pass at the design.
        assert!((f.zero_lag_gain(6.0) - SQRT_2.recip()).abs() < 1e-12);
        assert!((f.gain(f.design_cutoff_hz()) - SQRT_2.recip()).abs() < 1e-12);
    }

    #[test]
    fn constant_signal_passes_unchanged() {
        let y = low_pass(&[3.25; 50], 6.0, 120.0).unwrap();
        assert_all_close(&y, &[3.25; 50], 1e-12);
    }

    /// Amplitudes of the sine and cosine components at `f_hz` of `y`, over samples
    /// `from..from + n` (`n` must cover whole periods).
    fn sin_cos_amplitudes(y: &[f64], f_hz: f64, rate_hz: f64, from: usize, n: usize) -> (f64, f64) {
        let (mut s, mut c) = (0.0, 0.0);
        for (k, v) in y.iter().enumerate().skip(from).take(n) {
            let phase = 2.0 * PI * f_hz * k as f64 / rate_hz;
            s += v * phase.sin();
            c += v * phase.cos();
        }
        (2.0 * s / n as f64, 2.0 * c / n as f64)
    }

    #[test]
    fn sinusoids_keep_phase_and_follow_the_analytic_magnitude() {
        let rate_hz = 120.0;
        let f = Butterworth2::zero_lag(6.0, rate_hz).unwrap();
        for (f_hz, expected) in [(1.0, None), (20.0, Some(0.0135))] {
            let x: Vec<f64> = (0..1200)
                .map(|k| (2.0 * PI * f_hz * k as f64 / rate_hz).sin())
                .collect();
            let y = f.filtfilt(&x).unwrap();
            // Interior 6 s (whole periods), 2 s away from the ends: the edge transient decays as
            // |pole|^k = 0.76^k, below 1e-28 after 240 samples.
            let (sin_amp, cos_amp) = sin_cos_amplitudes(&y, f_hz, rate_hz, 240, 720);
            let analytic = f.zero_lag_gain(f_hz);
            assert!(
                (sin_amp - analytic).abs() < 1e-9,
                "{f_hz} Hz: {sin_amp} vs {analytic}"
            );
            // No phase lag: no quadrature component.
            assert!(cos_amp.abs() < 1e-9, "{f_hz} Hz: quadrature {cos_amp}");
            match expected {
                None => {
                    assert!((1.0 - sin_amp).abs() < 0.01);
                    let worst = (240..960).map(|k| (y[k] - x[k]).abs()).fold(0.0, f64::max);
                    assert!(worst < 0.01, "{worst}");
                }
                Some(a) => assert!((sin_amp - a).abs() < 1e-4, "{sin_amp}"),
            }
        }
    }

    #[test]
    fn derivatives_are_exact_for_low_order_polynomials() {
        let rate_hz = 100.0;
        let t: Vec<f64> = (0..20).map(|k| k as f64 / rate_hz).collect();
        let quadratic: Vec<f64> = t.iter().map(|t| 1.0 - 2.0 * t + 3.0 * t * t).collect();
        let d = derivative(&quadratic, rate_hz).unwrap();
        assert_all_close(
            &d,
            &t.iter().map(|t| -2.0 + 6.0 * t).collect::<Vec<_>>(),
            1e-10,
        );
        let cubic: Vec<f64> = t
            .iter()
            .map(|t| 0.5 + t - 4.0 * t * t + 5.0 * t.powi(3))
            .collect();
        let dd = second_derivative(&cubic, rate_hz).unwrap();
        assert_all_close(
            &dd,
            &t.iter().map(|t| -8.0 + 30.0 * t).collect::<Vec<_>>(),
            1e-8,
        );
        // Central first differences are also exact for the cubic inside.
        let d = derivative(&cubic, rate_hz).unwrap();
        let h = 1.0 / rate_hz;
        for (k, t) in t.iter().enumerate().skip(1).take(18) {
            // (x(t+h) − x(t−h))/2h = x'(t) + h² x'''/6 for a cubic, x''' = 30.
            let expected = 1.0 - 8.0 * t + 15.0 * t * t + h * h * 30.0 / 6.0;
            assert!((d[k] - expected).abs() < 1e-10, "{k}");
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut x = reference_input(30);
        x[17] = f64::NAN;
        let err = low_pass(&x, 6.0, 120.0).unwrap_err();
        assert!(matches!(err, FilterError::NonFinite { index: 17, value } if value.is_nan()));
        assert!(err.to_string().contains("sample 17"), "{err}");
        assert!(matches!(
            derivative(&x, 120.0),
            Err(FilterError::NonFinite { index: 17, .. })
        ));
        assert!(matches!(
            low_pass(&x[..9], 6.0, 120.0),
            Err(FilterError::TooShort {
                len: 9,
                needed: 10,
                ..
            })
        ));
        assert!(matches!(
            low_pass(&x[..20], 60.0, 120.0),
            Err(FilterError::BadCutoff { .. })
        ));
        assert!(matches!(
            low_pass(&x[..20], 0.0, 120.0),
            Err(FilterError::BadCutoff { .. })
        ));
        assert!(matches!(
            Butterworth2::design(6.0, -1.0),
            Err(FilterError::BadRate { .. })
        ));
        assert!(matches!(
            second_derivative(&[1.0, 2.0, 3.0], 10.0),
            Err(FilterError::TooShort { .. })
        ));
    }
}
