//! One coordinate of a contact point as a cubic polynomial of knee flexion.
//!
//! Evaluation is plain Horner in `f32`: no `fmaf`, because `libm::fmaf` is a software FMA on
//! the Cortex-M4F and would be slower than the two roundings it saves.

/// A cubic `c0 + c1 θ + c2 θ² + c3 θ³` of knee flexion `θ` in radians.
///
/// The coordinate is in metres, so the coefficients are in m, m/rad, m/rad² and m/rad³.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cubic {
    /// `[c0, c1, c2, c3]`, in ascending powers of flexion.
    pub coefficients: [f32; 4],
}

impl Cubic {
    /// The cubic `c0 + c1 θ + c2 θ² + c3 θ³`.
    pub const fn new(c0: f32, c1: f32, c2: f32, c3: f32) -> Self {
        Self {
            coefficients: [c0, c1, c2, c3],
        }
    }

    /// A coordinate that does not move with flexion.
    pub const fn constant(value_m: f32) -> Self {
        Self::new(value_m, 0.0, 0.0, 0.0)
    }

    /// The same cubic with every coefficient negated (a reflection of the coordinate).
    pub const fn negated(&self) -> Self {
        let [c0, c1, c2, c3] = self.coefficients;
        Self::new(-c0, -c1, -c2, -c3)
    }

    /// The coordinate at `flexion_rad`, in metres: `((c3 θ + c2) θ + c1) θ + c0`.
    pub fn value(&self, flexion_rad: f32) -> f32 {
        let [c0, c1, c2, c3] = self.coefficients;
        let t = flexion_rad;
        ((c3 * t + c2) * t + c1) * t + c0
    }

    /// The derivative with respect to flexion at `flexion_rad`, in m/rad: `(3 c3 θ + 2 c2) θ + c1`.
    pub fn derivative(&self, flexion_rad: f32) -> f32 {
        let [_, c1, c2, c3] = self.coefficients;
        let t = flexion_rad;
        (3.0 * c3 * t + 2.0 * c2) * t + c1
    }

    /// Whether all four coefficients are finite.
    pub fn is_finite(&self) -> bool {
        self.coefficients.iter().all(|c| c.is_finite())
    }

    /// The largest `|value|` over `[lo_rad, hi_rad]`, in metres.
    ///
    /// Exact up to `f32` rounding: the maximum of a cubic's modulus on an interval is at an end or
    /// at a stationary point, so those (at most four) candidates are all that is evaluated. The
    /// result is NaN if an input is not finite or an intermediate overflows, which callers must
    /// treat as out of bounds.
    pub fn max_abs_on(&self, lo_rad: f32, hi_rad: f32) -> f32 {
        let interior = self
            .stationary_points()
            .into_iter()
            .flatten()
            .filter(|&root| root > lo_rad && root < hi_rad);
        let mut max = 0.0f32;
        for t in [lo_rad, hi_rad].into_iter().chain(interior) {
            let v = self.value(t).abs();
            // f32::max would ignore a NaN operand; keep it visible to the caller instead.
            if v.is_nan() {
                return f32::NAN;
            }
            max = max.max(v);
        }
        max
    }

    /// Real roots of the derivative `3 c3 θ² + 2 c2 θ + c1`, if any.
    fn stationary_points(&self) -> [Option<f32>; 2] {
        let [_, c1, c2, c3] = self.coefficients;
        let (a, b, c) = (3.0 * c3, 2.0 * c2, c1);
        if a == 0.0 {
            // Linear derivative: one root, or none for a straight line.
            return [(b != 0.0).then(|| -c / b), None];
        }
        let discriminant = b * b - 4.0 * a * c;
        if discriminant.is_nan() || discriminant < 0.0 {
            return [None, None];
        }
        // The cancellation-free form of the quadratic formula.
        let q = -0.5 * (b + libm::copysignf(crate::qp::sqrtf(discriminant), b));
        if q == 0.0 {
            // b = 0 and c = 0: a double root at 0.
            return [Some(0.0), None];
        }
        [Some(q / a), Some(c / q)]
    }
}

#[cfg(test)]
mod tests {
    // Exact float comparisons are intended: the values compared are copied, not computed.
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]
    use super::*;
    use proptest::prelude::*;

    /// Unit roundoff of f32.
    const U: f64 = f32::EPSILON as f64 / 2.0;
    /// Higham's γ_6 = 6u / (1 − 6u): the relative error bound of degree-3 Horner (3 multiplies and
    /// 3 adds in sequence), applied to Σ |c_i| |θ|^i.
    const GAMMA_6: f64 = 6.0 * U / (1.0 - 6.0 * U);

    fn exact(c: &Cubic, t: f32) -> f64 {
        let t = f64::from(t);
        c.coefficients
            .iter()
            .rev()
            .fold(0.0, |acc, &ci| acc * t + f64::from(ci))
    }

    /// Σ |c_i| |θ|^i, the scale of the rounding error of any degree-3 evaluation.
    fn abs_sum(c: &Cubic, t: f32) -> f64 {
        let t = f64::from(t).abs();
        c.coefficients
            .iter()
            .enumerate()
            .map(|(i, &ci)| f64::from(ci).abs() * t.powi(i as i32))
            .sum()
    }

    fn naive_power_sum(c: &Cubic, t: f32) -> f32 {
        let [c0, c1, c2, c3] = c.coefficients;
        c0 + c1 * t + c2 * t * t + c3 * t * t * t
    }

    #[test]
    fn value_and_derivative_of_a_literal_cubic() {
        // p = 1 − 2θ + 3θ² − 4θ³: p(0.5) = 1 − 1 + 0.75 − 0.5 = 0.25, p'(θ) = −2 + 6θ − 12θ²,
        // p'(0.5) = −2 + 3 − 3 = −2. All values are exact in binary floating point.
        let c = Cubic::new(1.0, -2.0, 3.0, -4.0);
        assert_eq!(c.value(0.5).to_bits(), 0.25f32.to_bits());
        assert_eq!(c.derivative(0.5).to_bits(), (-2.0f32).to_bits());
        assert_eq!(c.negated().value(0.5).to_bits(), (-0.25f32).to_bits());
    }

    #[test]
    fn max_abs_finds_an_interior_maximum() {
        // p = θ(2 − θ) · 0.25 has p(0) = p(2) = 0 and its maximum 0.25 at θ = 1 (exactly).
        let c = Cubic::new(0.0, 0.5, -0.25, 0.0);
        assert_eq!(c.max_abs_on(0.0, 2.0).to_bits(), 0.25f32.to_bits());
        // A proper cubic: θ³ − θ has stationary points ±1/√3 with |p| = 2/(3√3) ≈ 0.3849.
        let c = Cubic::new(0.0, -1.0, 0.0, 1.0);
        let expected = 2.0 / (3.0 * 3.0f64.sqrt());
        assert!((f64::from(c.max_abs_on(-0.9, 0.9)) - expected).abs() < 1e-6);
        // Without a stationary point inside, the maximum is at an end: |0.8³ − 0.8| = 0.288.
        assert!((c.max_abs_on(0.8, 0.9) - 0.288).abs() < 1e-6);
    }

    #[test]
    fn max_abs_propagates_nan() {
        assert!(
            Cubic::new(f32::NAN, 0.0, 0.0, 0.0)
                .max_abs_on(0.0, 1.0)
                .is_nan()
        );
        assert!(
            Cubic::new(0.0, 0.0, f32::INFINITY, 0.0)
                .max_abs_on(0.0, 1.0)
                .is_nan()
        );
    }

    fn coefficient() -> impl Strategy<Value = f32> {
        -10.0f32..10.0
    }

    fn cubic() -> impl Strategy<Value = Cubic> {
        [coefficient(), coefficient(), coefficient(), coefficient()]
            .prop_map(|coefficients| Cubic { coefficients })
    }

    proptest! {
        /// Horner and the naive power sum both stay within γ_6 Σ|c_i||θ|^i of the exact value, so
        /// they agree within twice that (the naive sum also uses at most 6 dependent roundings per
        /// term: θ·θ·θ·c3 is 3, the sum adds 3).
        #[test]
        fn horner_agrees_with_the_naive_power_sum(c in cubic(), t in -0.6f32..2.7) {
            let bound = GAMMA_6 * abs_sum(&c, t);
            let horner = f64::from(c.value(t));
            let naive = f64::from(naive_power_sum(&c, t));
            let exact = exact(&c, t);
            prop_assert!((horner - exact).abs() <= bound, "horner {horner} exact {exact}");
            prop_assert!((naive - exact).abs() <= bound, "naive {naive} exact {exact}");
            prop_assert!((horner - naive).abs() <= 2.0 * bound);
        }

        /// The derivative matches a central difference of the exact (f64) cubic. For a cubic the
        /// central difference is exact up to c3 h² (its truncation term), so the tolerance is that
        /// plus the f32 Horner bound of the derivative and the f64 rounding of the difference.
        #[test]
        fn derivative_matches_central_differences(c in cubic(), t in -0.6f32..2.7) {
            let h = 1e-3f64;
            let td = f64::from(t);
            let p = |x: f64| {
                c.coefficients.iter().rev().fold(0.0, |acc, &ci| acc * x + f64::from(ci))
            };
            let fd = (p(td + h) - p(td - h)) / (2.0 * h);
            let [_, c1, c2, c3] = c.coefficients.map(f64::from);
            let derivative_scale = c1.abs() + 2.0 * c2.abs() * td.abs() + 3.0 * c3.abs() * td * td;
            let tolerance = c3.abs() * h * h
                + GAMMA_6 * derivative_scale
                + 4.0 * f64::EPSILON * abs_sum(&c, t) / h;
            let d = f64::from(c.derivative(t));
            prop_assert!((d - fd).abs() <= tolerance, "d {d} fd {fd} tol {tolerance}");
        }

        /// `max_abs_on` against a brute-force oracle: dense sampling can only find values at or
        /// below the true maximum (up to rounding), and comes within slope × half-spacing of it.
        #[test]
        fn max_abs_matches_dense_sampling(c in cubic(), lo in -0.6f32..1.0, width in 0.02f32..1.7) {
            let hi = lo + width;
            let m = f64::from(c.max_abs_on(lo, hi));
            let n = 4000;
            let (lo64, hi64) = (f64::from(lo), f64::from(hi));
            let step = (hi64 - lo64) / f64::from(n);
            let sampled = (0..=n)
                .map(|i| exact(&c, (lo64 + step * f64::from(i)) as f32).abs())
                .fold(0.0, f64::max);
            let [_, c1, c2, c3] = c.coefficients.map(f64::from);
            let t_max = lo64.abs().max(hi64.abs());
            let slope_max = c1.abs() + 2.0 * c2.abs() * t_max + 3.0 * c3.abs() * t_max * t_max;
            let rounding = 2.0 * GAMMA_6 * abs_sum(&c, t_max as f32) + 1e-6 * t_max * slope_max;
            prop_assert!(sampled <= m + rounding, "sampled {sampled} > max {m}");
            prop_assert!(m <= sampled + slope_max * step + rounding, "max {m} sampled {sampled}");
        }
    }
}
