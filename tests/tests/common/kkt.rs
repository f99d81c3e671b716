//! The KKT check shared by the QP agreement tests (core solver vs clarabel): primal and dual
//! feasibility, complementarity and stationarity of a core solution, with the worst residuals
//! over a run kept for the report.
// Index loops mirror the matrix formulas (H[i][j], A[k][i]) more plainly than zipped iterators.
#![allow(clippy::needless_range_loop, dead_code)]

use std::cell::Cell;

use genu_core::qp::{Problem, Side};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

pub fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Tolerances of the KKT check, each relative to the scale stated in `kkt`.
pub struct KktTol {
    pub primal: f64,
    pub dual: f64,
    pub complementarity: f64,
    pub stationarity: f64,
}

/// Worst KKT residuals over a run, as fractions of their tolerances.
#[derive(Default)]
pub struct Worst {
    pub primal: Cell<f64>,
    pub dual: Cell<f64>,
    pub complementarity: Cell<f64>,
    pub stationarity: Cell<f64>,
    pub agreement: Cell<f64>,
}

impl Worst {
    pub fn note(cell: &Cell<f64>, value: f64) {
        cell.set(cell.get().max(value));
    }
    pub fn report(&self, name: &str) {
        eprintln!(
            "{name}: worst residual / tolerance: primal {:.2e}, dual sign {:.2e}, \
             complementarity {:.2e}, stationarity {:.2e}, agreement with clarabel {:.2e}",
            self.primal.get(),
            self.dual.get(),
            self.complementarity.get(),
            self.stationarity.get(),
            self.agreement.get()
        );
    }
}

/// Checks the KKT conditions of a core solution (already in f64) on the f64 problem `p`:
/// - primal: `|A x − b|` and bound violations ≤ `primal`·(1 + |b|∞, |u|∞);
/// - dual sign: the working set's sides agree with the multipliers (`z_j ≥ −dual` at an upper
///   bound, `≤ dual` at a lower one, exactly zero when inactive);
/// - complementarity: `z_j⁺ (u_j − x_j)` and `z_j⁻ (x_j − l_j)` ≤ `complementarity`;
/// - stationarity: `‖Hx + f + Aᵀy + z‖∞ ≤ stationarity · (1 + ‖H‖·‖x‖ + ‖f‖ + ‖y‖ + ‖z‖)`.
pub fn kkt<const N: usize, const M: usize>(
    p: &Problem<f64, N, M>,
    x: &[f64; N],
    y: &[f64; M],
    z: &[f64; N],
    bounds: &[Side; N],
    tol: &KktTol,
    worst: &Worst,
) -> Result<(), TestCaseError> {
    let b_scale = 1.0 + inf_norm(&p.b_upper);
    for i in 0..M {
        let ax: f64 = p.A[i].iter().zip(x).map(|(a, x)| a * x).sum();
        let err = (ax - p.b_upper[i]).abs() / (tol.primal * b_scale);
        Worst::note(&worst.primal, err);
        prop_assert!(err <= 1.0, "row {i}: A x = {ax}, b = {}", p.b_upper[i]);
    }
    // Absent sides (at Real::UNBOUNDED) do not set the scale.
    let present: Vec<f64> = p.x_upper.iter().copied().filter(|u| *u < 1e30).collect();
    let u_scale = 1.0 + inf_norm(&present);
    for j in 0..N {
        let viol = (p.x_lower[j] - x[j]).max(x[j] - p.x_upper[j]).max(0.0);
        Worst::note(&worst.primal, viol / (tol.primal * u_scale));
        prop_assert!(
            viol <= tol.primal * u_scale,
            "x[{j}] = {} outside bounds",
            x[j]
        );
        let sign_err = match bounds[j] {
            Side::Upper => (-z[j]).max(0.0),
            Side::Lower => z[j].max(0.0),
            Side::Inactive => z[j].abs() * 1e300,
            Side::Fixed => 0.0,
        };
        Worst::note(&worst.dual, sign_err / tol.dual);
        prop_assert!(sign_err <= tol.dual, "z[{j}] = {} at {:?}", z[j], bounds[j]);
        // An absent side (at Real::UNBOUNDED) can hold no multiplier: the sign check above
        // already demands z = 0 off the working set, so it adds nothing here.
        let slack_up = if p.x_upper[j] < 1e30 {
            p.x_upper[j] - x[j]
        } else {
            0.0
        };
        let slack_lo = if p.x_lower[j] > -1e30 {
            x[j] - p.x_lower[j]
        } else {
            0.0
        };
        let comp = z[j].max(0.0) * slack_up + (-z[j]).max(0.0) * slack_lo;
        Worst::note(&worst.complementarity, comp.abs() / tol.complementarity);
        prop_assert!(
            comp.abs() <= tol.complementarity,
            "bound {j}: z = {}, x = {}",
            z[j],
            x[j]
        );
    }
    let h_norm = p.H.iter().map(|r| inf_norm(r)).fold(0.0, f64::max) * N as f64;
    let scale = 1.0 + h_norm * inf_norm(x) + inf_norm(&p.f) + inf_norm(y) + inf_norm(z);
    let mut worst_r: f64 = 0.0;
    for i in 0..N {
        let mut r = p.f[i] + z[i];
        for j in 0..N {
            // The solver reads the upper triangle; the instances are symmetric anyway.
            let hij = if i <= j { p.H[i][j] } else { p.H[j][i] };
            r += hij * x[j];
        }
        for k in 0..M {
            r += p.A[k][i] * y[k];
        }
        worst_r = worst_r.max(r.abs());
    }
    Worst::note(&worst.stationarity, worst_r / (tol.stationarity * scale));
    prop_assert!(
        worst_r <= tol.stationarity * scale,
        "stationarity residual {worst_r:e} (scale {scale})"
    );
    Ok(())
}

/// f64 tolerances. Held constraints are satisfied up to rounding (~N·ε·scale ≈ 3e-15·scale),
/// so primal 1e-12; complementarity is |multiplier| · distance, where inactive sides are off
/// by at most `primal_tol` = 1e-10 and multipliers are O(1–10): 1e-10; the multipliers solve
/// the stationarity equations through one LDLᵀ factor, leaving rounding of ~1e-15·scale: 1e-13.
/// Observed worst cases are 50–1000× below these (printed by each test).
pub const KKT_F64: KktTol = KktTol {
    primal: 1e-12,
    dual: 1e-10,
    complementarity: 1e-10,
    stationarity: 1e-13,
};

/// f32 tolerances (ε = 1.2e-7). Primal: the core's `primal_tol` is 1e-5 for inactive sides and
/// held ones are exact up to rounding, so 1e-5 of the O(1) scale. Dual sign: `dual_tol` = 1e-5.
/// Complementarity: O(1–10) multipliers times ≤ 1e-5 slack: 1e-4. Stationarity: f32 rounding
/// through the factor and the dual solve, ~N·ε·cond ≈ 1e-7 of the scale: 1e-6. Observed worst
/// cases are 4–50× below these (printed by each test).
pub const KKT_F32: KktTol = KktTol {
    primal: 1e-5,
    dual: 1e-5,
    complementarity: 1e-4,
    stationarity: 1e-6,
};
