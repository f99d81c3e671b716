//! Tests of the QP solver: analytic cases, a brute-force oracle, KKT checks on every property
//! solve, warm starts, robustness against arbitrary input, the iteration cap, and a knee-shaped
//! QP sequence. Shared helpers live here.
// Exact float comparisons are deliberate (closed forms that are exact in binary, bit
// identity); dense reference algebra reads best with index loops.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::float_cmp,
    clippy::needless_range_loop
)]

mod analytic;
mod dual_newton;
mod factor;
mod knee;
mod oracle;
mod random;
mod robust;
mod warm;

use super::{Problem, Real, Solution};

/// H read the way the solver reads it: upper triangle, mirrored.
fn h_sym<T: Real, const N: usize, const M: usize>(p: &Problem<T, N, M>, i: usize, j: usize) -> f64 {
    p.H[i.min(j)][i.max(j)].to_f64()
}

/// Worst violations of the KKT conditions of `s` for `p`, evaluated in f64.
#[derive(Debug, Clone, Copy)]
struct Kkt {
    /// ‖Hx + f + Aᵀy + z‖∞ divided by `1 + ` the largest term magnitude.
    stationarity: f64,
    /// Largest violation of a present side, relative to `1 + |side| + ‖a‖₁‖x‖∞` (normwise: a
    /// backward-stable solve leaves residuals of rounding relative to the solution's size, so
    /// a far optimum, |x| ~ 1e4, is judged like a unit one; for unit-scale x this is within a
    /// small factor of the absolute violation).
    primal: f64,
    /// Largest multiplier with the wrong sign (or for an absent side).
    dual: f64,
    /// Largest slack of a side with a non-zero multiplier, relative as `primal`, weighted
    /// `|m| / (1 + |m|)`: the slack itself for large multipliers, the product for small ones
    /// (scale-free).
    complementarity: f64,
}

impl Kkt {
    fn assert_within(&self, stationarity: f64, primal: f64, dual: f64, compl: f64) {
        assert!(self.stationarity <= stationarity, "stationarity {self:?}");
        assert!(self.primal <= primal, "primal feasibility {self:?}");
        assert!(self.dual <= dual, "dual feasibility {self:?}");
        assert!(self.complementarity <= compl, "complementarity {self:?}");
    }
}

fn kkt<T: Real, const N: usize, const M: usize>(
    p: &Problem<T, N, M>,
    s: &Solution<T, N, M>,
) -> Kkt {
    let unb = T::UNBOUNDED.to_f64();
    let x: Vec<f64> = s.x.iter().map(|v| v.to_f64()).collect();
    let y: Vec<f64> = s.y.iter().map(|v| v.to_f64()).collect();
    let z: Vec<f64> = s.z.iter().map(|v| v.to_f64()).collect();
    let mut out = Kkt {
        stationarity: 0.0,
        primal: 0.0,
        dual: 0.0,
        complementarity: 0.0,
    };
    let mut scale = 1.0f64;
    for i in 0..N {
        let mut r = p.f[i].to_f64() + z[i];
        scale = scale.max(p.f[i].to_f64().abs()).max(z[i].abs());
        let mut hx = 0.0f64;
        for (j, xj) in x.iter().enumerate() {
            r += h_sym(p, i, j) * xj;
            hx += (h_sym(p, i, j) * xj).abs();
        }
        let mut ay = 0.0f64;
        for (k, yk) in y.iter().enumerate() {
            r += p.A[k][i].to_f64() * yk;
            ay += (p.A[k][i].to_f64() * yk).abs();
        }
        scale = scale.max(hx).max(ay);
        out.stationarity = out.stationarity.max(r.abs());
    }
    out.stationarity /= scale;
    // (value, ‖a‖₁‖x‖∞, lower, upper, multiplier) of every constraint.
    let x_inf = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let bounds = (0..N).map(|i| {
        let (lo, hi) = (p.x_lower[i].to_f64(), p.x_upper[i].to_f64());
        (x[i], x_inf, lo, hi, z[i])
    });
    let rows = (0..M).map(|k| {
        let v: f64 = (0..N).map(|i| p.A[k][i].to_f64() * x[i]).sum();
        let a_1: f64 = p.A[k].iter().map(|a| a.to_f64().abs()).sum();
        (
            v,
            a_1 * x_inf,
            p.b_lower[k].to_f64(),
            p.b_upper[k].to_f64(),
            y[k],
        )
    });
    for (v, mag, lo, hi, m) in bounds.chain(rows) {
        let has_lo = lo > -unb;
        let has_hi = hi < unb;
        let rel = |slack: f64, side: f64| slack / (1.0 + side.abs() + mag);
        if has_hi {
            out.primal = out.primal.max(rel(v - hi, hi));
        }
        if has_lo {
            out.primal = out.primal.max(rel(lo - v, lo));
        }
        let equality = lo.to_bits() == hi.to_bits() && hi.abs() < unb;
        if equality {
            continue;
        }
        if m > 0.0 {
            if has_hi {
                let c = m / (1.0 + m) * rel((hi - v).abs(), hi);
                out.complementarity = out.complementarity.max(c);
            } else {
                out.dual = out.dual.max(m);
            }
        } else if m < 0.0 {
            if has_lo {
                let c = -m / (1.0 - m) * rel((v - lo).abs(), lo);
                out.complementarity = out.complementarity.max(c);
            } else {
                out.dual = out.dual.max(-m);
            }
        }
    }
    out
}

/// The f32 problem (rounded) and the same f32 values widened back, for f32-vs-f64 checks.
fn round_to_f32<const N: usize, const M: usize>(
    p: &Problem<f64, N, M>,
) -> (Problem<f32, N, M>, Problem<f64, N, M>) {
    let r = |v: f64| {
        // Keep absent sides absent in both precisions.
        if v >= 1e30 {
            f32::UNBOUNDED
        } else if v <= -1e30 {
            -f32::UNBOUNDED
        } else {
            v as f32
        }
    };
    let m1 = |a: &[f64; N]| a.map(r);
    let p32 = Problem::<f32, N, M> {
        H: p.H.map(|row| m1(&row)),
        f: m1(&p.f),
        A: p.A.map(|row| m1(&row)),
        b_lower: p.b_lower.map(r),
        b_upper: p.b_upper.map(r),
        x_lower: m1(&p.x_lower),
        x_upper: m1(&p.x_upper),
    };
    let w = |a: &[f32; N]| a.map(f64::from);
    let back = Problem::<f64, N, M> {
        H: p32.H.map(|row| w(&row)),
        f: w(&p32.f),
        A: p32.A.map(|row| w(&row)),
        b_lower: p32.b_lower.map(f64::from),
        b_upper: p32.b_upper.map(f64::from),
        x_lower: w(&p32.x_lower),
        x_upper: w(&p32.x_upper),
    };
    (p32, back)
}

/// Every output of a solution as bits, for bit-identity checks.
fn bits<T: Real, const N: usize, const M: usize>(s: &Solution<T, N, M>) -> Vec<u64> {
    let mut out: Vec<u64> =
        s.x.iter()
            .chain(&s.z)
            .chain(&s.y)
            .map(|v| v.to_f64().to_bits())
            .collect();
    out.push(u64::from(s.iterations));
    out.push(s.status as u64);
    out.push(s.start as u64);
    out.extend(
        s.active
            .bounds
            .iter()
            .chain(&s.active.rows)
            .map(|v| *v as u64),
    );
    out
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
