//! OpenSim's one-variable functions: what a CustomJoint's transform axes and a MovingPathPoint's
//! coordinates are made of.
//!
//! - `Constant`, `LinearFunction` (`coefficients = [slope, intercept]`),
//! - `SimmSpline`: the cubic spline of SIMM and OpenSim, Forsythe–Malcolm–Moler's (*Computer
//!   Methods for Mathematical Computations*, 1977): it interpolates the knots with continuous
//!   second derivatives, and its end conditions match the third derivative of the cubic through
//!   the first (last) four knots, so a cubic is reproduced exactly; with three knots it is the
//!   parabola through them, with two the line;
//! - `NaturalCubicSpline`: zero second derivative at both ends;
//! - `MultiplierFunction`: `scale ×` another function.
//!
//! Both splines continue outside their knots as a straight line with the end slope, as OpenSim
//! does (so an out-of-range coordinate does not blow up the cubic).

/// A function of one generalised coordinate (rad or m in, rad or m out).
#[derive(Debug, Clone, PartialEq)]
pub enum Function {
    /// `value` everywhere.
    Constant {
        /// The value.
        value: f64,
    },
    /// `slope · x + intercept`.
    Linear {
        /// d value / dx.
        slope: f64,
        /// Value at x = 0.
        intercept: f64,
    },
    /// A cubic spline through knots.
    Spline(Spline),
    /// `scale · function(x)`.
    Multiplier {
        /// The factor.
        scale: f64,
        /// The scaled function.
        function: Box<Function>,
    },
}

impl Function {
    /// The function's value at `x`.
    pub fn value(&self, x: f64) -> f64 {
        match self {
            Function::Constant { value } => *value,
            Function::Linear { slope, intercept } => slope * x + intercept,
            Function::Spline(s) => s.value(x),
            Function::Multiplier { scale, function } => scale * function.value(x),
        }
    }

    /// The first derivative at `x` (what moment arms of moving points need).
    pub fn derivative(&self, x: f64) -> f64 {
        match self {
            Function::Constant { .. } => 0.0,
            Function::Linear { slope, .. } => *slope,
            Function::Spline(s) => s.derivative(x),
            Function::Multiplier { scale, function } => scale * function.derivative(x),
        }
    }
}

/// Which end conditions a [`Spline`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplineKind {
    /// OpenSim `SimmSpline`: end third derivatives from divided differences (reproduces cubics).
    Simm,
    /// OpenSim `NaturalCubicSpline`: zero second derivative at the first and last knot.
    Natural,
}

/// Why knots cannot make a spline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    /// No knots.
    #[error("a spline needs at least one knot")]
    Empty,
    /// `x` and `y` differ in length.
    #[error("{x} x values but {y} y values")]
    LengthMismatch {
        /// Number of x values.
        x: usize,
        /// Number of y values.
        y: usize,
    },
    /// `x` is not strictly increasing.
    #[error("x must increase strictly, but x[{index}] = {at} follows {before}")]
    NotIncreasing {
        /// Index of the offending knot.
        index: usize,
        /// Its x.
        at: f64,
        /// The x before it.
        before: f64,
    },
    /// A knot is NaN or infinite.
    #[error("knot {index} is not finite")]
    NonFinite {
        /// Index of the offending knot.
        index: usize,
    },
}

/// A cubic spline: on `[x[k], x[k+1]]`,
/// `y(t) = y[k] + b[k]·dx + c[k]·dx² + d[k]·dx³` with `dx = t − x[k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    kind: SplineKind,
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

fn check_knots(x: &[f64], y: &[f64]) -> Result<(), SplineError> {
    if x.len() != y.len() {
        return Err(SplineError::LengthMismatch {
            x: x.len(),
            y: y.len(),
        });
    }
    if x.is_empty() {
        return Err(SplineError::Empty);
    }
    if let Some(index) = x
        .iter()
        .chain(y)
        .position(|v| !v.is_finite())
        .map(|i| i % x.len())
    {
        return Err(SplineError::NonFinite { index });
    }
    if let Some(i) = (1..x.len()).find(|&i| x[i] <= x[i - 1]) {
        return Err(SplineError::NotIncreasing {
            index: i,
            at: x[i],
            before: x[i - 1],
        });
    }
    Ok(())
}

impl Spline {
    /// OpenSim's `SimmSpline` through `(x, y)`.
    pub fn simm(x: Vec<f64>, y: Vec<f64>) -> Result<Self, SplineError> {
        check_knots(&x, &y)?;
        let n = x.len();
        let (mut b, mut c, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if n == 2 {
            let slope = (y[1] - y[0]) / (x[1] - x[0]);
            b = vec![slope; 2];
        } else if n >= 3 {
            // Forsythe, Malcolm & Moler's SPLINE, 0-based. Tridiagonal system for sigma:
            // b = diagonal, d = off-diagonal, c = right-hand side.
            let nm1 = n - 1;
            d[0] = x[1] - x[0];
            c[1] = (y[1] - y[0]) / d[0];
            for i in 1..nm1 {
                d[i] = x[i + 1] - x[i];
                b[i] = 2.0 * (d[i - 1] + d[i]);
                c[i + 1] = (y[i + 1] - y[i]) / d[i];
                c[i] = c[i + 1] - c[i];
            }
            // End conditions: third derivatives from divided differences.
            b[0] = -d[0];
            b[nm1] = -d[n - 2];
            c[0] = 0.0;
            c[nm1] = 0.0;
            if n > 3 {
                c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
                c[nm1] = c[n - 2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
                c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
                c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (x[nm1] - x[n - 4]);
            }
            for i in 1..n {
                let t = d[i - 1] / b[i - 1];
                b[i] -= t * d[i - 1];
                c[i] -= t * c[i - 1];
            }
            c[nm1] /= b[nm1];
            for i in (0..nm1).rev() {
                c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
            }
            // Polynomial coefficients.
            b[nm1] = (y[nm1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1]);
            for i in 0..nm1 {
                b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
                d[i] = (c[i + 1] - c[i]) / d[i];
                c[i] *= 3.0;
            }
            c[nm1] *= 3.0;
            d[nm1] = d[n - 2];
        }
        Ok(Self {
            kind: SplineKind::Simm,
            x,
            y,
            b,
            c,
            d,
        })
    }

    /// OpenSim's `NaturalCubicSpline` through `(x, y)`: second derivative zero at both ends.
    pub fn natural(x: Vec<f64>, y: Vec<f64>) -> Result<Self, SplineError> {
        check_knots(&x, &y)?;
        let n = x.len();
        let (mut b, mut c, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if n >= 2 {
            let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
            // Second derivatives m[i]; m[0] = m[n-1] = 0; Thomas algorithm for the interior.
            let mut m = vec![0.0; n];
            if n >= 3 {
                let k = n - 2;
                let mut diag: Vec<f64> = (1..n - 1).map(|i| 2.0 * (h[i - 1] + h[i])).collect();
                let mut rhs: Vec<f64> = (1..n - 1)
                    .map(|i| 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]))
                    .collect();
                for j in 1..k {
                    let w = h[j] / diag[j - 1]; // sub-diagonal of row j is h[j]
                    diag[j] -= w * h[j];
                    rhs[j] -= w * rhs[j - 1];
                }
                m[k] = rhs[k - 1] / diag[k - 1];
                for j in (0..k - 1).rev() {
                    m[j + 1] = (rhs[j] - h[j + 1] * m[j + 2]) / diag[j];
                }
            }
            for i in 0..n - 1 {
                b[i] = (y[i + 1] - y[i]) / h[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0;
                c[i] = m[i] / 2.0;
                d[i] = (m[i + 1] - m[i]) / (6.0 * h[i]);
            }
            let last = n - 2;
            b[n - 1] = b[last] + h[last] * (2.0 * c[last] + 3.0 * d[last] * h[last]);
        }
        Ok(Self {
            kind: SplineKind::Natural,
            x,
            y,
            b,
            c,
            d,
        })
    }

    /// Simm or natural.
    pub fn kind(&self) -> SplineKind {
        self.kind
    }

    /// Knot abscissae.
    pub fn knots_x(&self) -> &[f64] {
        &self.x
    }

    /// Knot ordinates.
    pub fn knots_y(&self) -> &[f64] {
        &self.y
    }

    /// The interval `k` with `x[k] <= t <= x[k+1]`, for `t` inside the knots.
    fn interval(&self, t: f64) -> usize {
        let n = self.x.len();
        self.x
            .partition_point(|&xk| xk <= t)
            .saturating_sub(1)
            .min(n.saturating_sub(2))
    }

    /// The spline's value at `t`; a line with the end slope outside the knots.
    pub fn value(&self, t: f64) -> f64 {
        let n = self.x.len();
        if n == 1 {
            return self.y[0];
        }
        if t < self.x[0] {
            return self.y[0] + (t - self.x[0]) * self.b[0];
        }
        if t > self.x[n - 1] {
            return self.y[n - 1] + (t - self.x[n - 1]) * self.b[n - 1];
        }
        let k = self.interval(t);
        let dx = t - self.x[k];
        self.y[k] + dx * (self.b[k] + dx * (self.c[k] + dx * self.d[k]))
    }

    /// The spline's first derivative at `t`.
    pub fn derivative(&self, t: f64) -> f64 {
        let n = self.x.len();
        if n == 1 {
            return 0.0;
        }
        if t < self.x[0] {
            return self.b[0];
        }
        if t > self.x[n - 1] {
            return self.b[n - 1];
        }
        let k = self.interval(t);
        let dx = t - self.x[k];
        self.b[k] + dx * (2.0 * self.c[k] + 3.0 * dx * self.d[k])
    }

    /// The spline's second derivative at `t` (0 outside the knots).
    pub fn second_derivative(&self, t: f64) -> f64 {
        let n = self.x.len();
        if n == 1 || t < self.x[0] || t > self.x[n - 1] {
            return 0.0;
        }
        let k = self.interval(t);
        let dx = t - self.x[k];
        2.0 * self.c[k] + 6.0 * dx * self.d[k]
    }
}

#[cfg(test)]
mod tests {
    // Exact comparisons where values pass through unchanged; knots are gait2392's own values.
    #![allow(clippy::float_cmp, clippy::approx_constant)]
    use super::*;

    /// gait2392 knee_r translation1 (tibia x as a function of knee angle).
    fn gait2392_knee_tx() -> (Vec<f64>, Vec<f64>) {
        (
            vec![
                -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344,
                0.337395, 0.490178, 1.52146, 2.0944,
            ],
            vec![
                -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435,
                -0.005574, -0.005435, -0.00525,
            ],
        )
    }

    fn cubic(t: f64) -> f64 {
        2.0 * t * t * t - t * t + 0.5 * t - 3.0
    }
    fn cubic_slope(t: f64) -> f64 {
        6.0 * t * t - 2.0 * t + 0.5
    }

    fn samples(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| lo + (hi - lo) * i as f64 / n as f64)
    }

    #[test]
    fn both_splines_interpolate_their_knots() {
        let (x, y) = gait2392_knee_tx();
        for s in [
            Spline::simm(x.clone(), y.clone()).unwrap(),
            Spline::natural(x.clone(), y.clone()).unwrap(),
        ] {
            for (xi, yi) in x.iter().zip(&y) {
                // Round-off of a few ulps of the 1e-2 values.
                assert!((s.value(*xi) - yi).abs() < 1e-15, "{:?} at {xi}", s.kind());
            }
        }
    }

    #[test]
    fn simm_spline_reproduces_a_cubic() {
        // Uneven knots, as in the models.
        let x = vec![-1.3, -0.9, -0.2, 0.1, 0.45, 1.0, 1.7];
        let y: Vec<f64> = x.iter().map(|&t| cubic(t)).collect();
        let s = Spline::simm(x, y).unwrap();
        for t in samples(-1.3, 1.7, 300) {
            // |cubic| ≤ 10 here; the solve loses a few digits at most.
            assert!((s.value(t) - cubic(t)).abs() < 1e-12, "at {t}");
            assert!(
                (s.derivative(t) - cubic_slope(t)).abs() < 1e-11,
                "slope at {t}"
            );
        }
        // Outside the knots: the tangent line at the end knot.
        let (x0, x1) = (-1.3, 1.7);
        assert!((s.value(x0 - 0.5) - (cubic(x0) - 0.5 * cubic_slope(x0))).abs() < 1e-11);
        assert!((s.value(x1 + 0.5) - (cubic(x1) + 0.5 * cubic_slope(x1))).abs() < 1e-11);
        assert!((s.derivative(x1 + 3.0) - cubic_slope(x1)).abs() < 1e-11);
    }

    #[test]
    fn simm_spline_with_three_knots_is_the_parabola_and_with_two_the_line() {
        let q = |t: f64| 0.7 * t * t - 2.0 * t + 0.25;
        let x = vec![-0.5, 0.2, 1.1];
        let s = Spline::simm(x.clone(), x.iter().map(|&t| q(t)).collect()).unwrap();
        for t in samples(-0.5, 1.1, 50) {
            assert!((s.value(t) - q(t)).abs() < 1e-14, "at {t}");
        }
        let s = Spline::simm(vec![-2.0944, 0.1745], vec![0.0014, 0.0028]).unwrap();
        let slope = 0.0014 / (0.1745 + 2.0944);
        assert!((s.value(0.0) - (0.0014 + 2.0944 * slope)).abs() < 1e-16);
        assert!((s.derivative(5.0) - slope).abs() < 1e-16);
        let one = Spline::simm(vec![1.0], vec![4.0]).unwrap();
        assert_eq!((one.value(-3.0), one.derivative(2.0)), (4.0, 0.0));
    }

    #[test]
    fn natural_spline_matches_the_hand_solution_and_has_free_ends() {
        // Knots (0,0), (1,1), (2,0): m1 = −3, on [0,1] y = 1.5 t − 0.5 t³.
        let s = Spline::natural(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 0.0]).unwrap();
        for t in samples(0.0, 1.0, 20) {
            assert!(
                (s.value(t) - (1.5 * t - 0.5 * t * t * t)).abs() < 1e-15,
                "at {t}"
            );
        }
        assert!((s.value(1.5) - 0.6875).abs() < 1e-15); // symmetric
        let (x, y) = gait2392_knee_tx();
        let s = Spline::natural(x.clone(), y).unwrap();
        assert!(s.second_derivative(x[0]).abs() < 1e-12);
        assert!(s.second_derivative(*x.last().unwrap()).abs() < 1e-12);
        // Continuity of the first and second derivatives at an interior knot.
        let k = x[5];
        let h = 1e-7;
        assert!((s.derivative(k - h) - s.derivative(k + h)).abs() < 1e-6);
        assert!((s.second_derivative(k - h) - s.second_derivative(k + h)).abs() < 1e-5);
        // A natural spline reproduces a line.
        let line = Spline::natural(vec![0.0, 0.3, 1.0, 2.5], vec![1.0, 1.6, 3.0, 6.0]).unwrap();
        for t in samples(0.0, 2.5, 40) {
            assert!((line.value(t) - (1.0 + 2.0 * t)).abs() < 1e-14);
        }
    }

    #[test]
    fn derivative_matches_central_differences() {
        let (x, y) = gait2392_knee_tx();
        let f = Function::Multiplier {
            scale: -2.0,
            function: Box::new(Function::Spline(Spline::simm(x, y).unwrap())),
        };
        for t in samples(-2.0, 2.0, 37) {
            let h = 1e-6;
            let fd = (f.value(t + h) - f.value(t - h)) / (2.0 * h);
            assert!(
                (f.derivative(t) - fd).abs() < 1e-6,
                "at {t}: {} vs {fd}",
                f.derivative(t)
            );
        }
        let lin = Function::Linear {
            slope: -1.0,
            intercept: 0.5,
        };
        assert_eq!((lin.value(2.0), lin.derivative(2.0)), (-1.5, -1.0));
        assert_eq!(Function::Constant { value: 3.0 }.value(9.0), 3.0);
    }

    #[test]
    fn bad_knots_are_errors() {
        assert_eq!(Spline::simm(vec![], vec![]), Err(SplineError::Empty));
        assert!(matches!(
            Spline::simm(vec![0.0, 1.0], vec![0.0]),
            Err(SplineError::LengthMismatch { x: 2, y: 1 })
        ));
        assert!(matches!(
            Spline::natural(vec![0.0, 1.0, 1.0], vec![0.0; 3]),
            Err(SplineError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            Spline::simm(vec![0.0, 1.0], vec![0.0, f64::NAN]),
            Err(SplineError::NonFinite { index: 1 })
        ));
    }
}
