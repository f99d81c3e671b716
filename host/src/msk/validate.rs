//! Agreement between a predicted and a measured curve over stance (e.g. medial contact force
//! against the instrumented implant): RMSE in N and body weights, R², and peak errors.
//!
//! # Definitions (both curves on the same 0–100 % grid, [`crate::msk::gait::StanceCurve`])
//! - `rmse_n = √(mean (p − m)²)`; `rmse_bw = rmse_n / (m_body g)`.
//! - `r2`: the square of Pearson's correlation between `p` and `m`, as reported in the Grand
//!   Challenge (Kinney et al. 2013); it is blind to offsets and gains, hence also
//!   `determination = 1 − Σ(p − m)² / Σ(m − m̄)²`, which is not.
//! - `pk1_error_pct = 100 (pk1_p − pk1_m) / pk1_m`, likewise pk2 (positive: overestimate).

use crate::io::implant::{ImplantForces, body_weight_n};
use crate::msk::gait::{GaitError, StanceCurve};

/// Medial, lateral and total, in that order.
pub const COMPARTMENTS: [&str; 3] = ["medial", "lateral", "total"];

/// The agreement of one predicted curve with the measured one.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Agreement {
    /// Root-mean-square error (N).
    pub rmse_n: f64,
    /// The same in body weights.
    pub rmse_bw: f64,
    /// Squared Pearson correlation.
    pub r2: f64,
    /// Coefficient of determination `1 − SS_res / SS_tot` (can be negative).
    pub determination: f64,
    /// First-peak error (% of the measured pk1).
    pub pk1_error_pct: f64,
    /// Second-peak error (% of the measured pk2).
    pub pk2_error_pct: f64,
    /// First-peak error (N).
    pub pk1_error_n: f64,
    /// Second-peak error (N).
    pub pk2_error_n: f64,
}

impl std::fmt::Display for Agreement {
    /// `RMSE 123.4 N = 0.189 BW, r² 0.912, pk1 +5.1 %, pk2 −3.0 %`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "RMSE {:.1} N = {:.3} BW, r² {:.3}, pk1 {:+.1} %, pk2 {:+.1} %",
            self.rmse_n, self.rmse_bw, self.r2, self.pk1_error_pct, self.pk2_error_pct
        )
    }
}

/// Compares `predicted` with `measured` (both in N) for a subject of `mass_kg`.
pub fn agreement(
    predicted: &StanceCurve,
    measured: &StanceCurve,
    mass_kg: f64,
) -> Result<Agreement, GaitError> {
    let (p, m) = (&predicted.values, &measured.values);
    if p.len() != m.len() || p.is_empty() {
        return Err(GaitError::LengthMismatch {
            what: "predicted curve",
            found: p.len(),
            expected: m.len(),
        });
    }
    let n = p.len() as f64;
    let ss_res: f64 = p.iter().zip(m).map(|(a, b)| (a - b).powi(2)).sum();
    let rmse_n = (ss_res / n).sqrt();
    let (mp, mm) = (p.iter().sum::<f64>() / n, m.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in p.iter().zip(m) {
        sxy += (a - mp) * (b - mm);
        sxx += (a - mp).powi(2);
        syy += (b - mm).powi(2);
    }
    let r2 = if sxx > 0.0 && syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        f64::NAN
    };
    let (pp, pm) = (predicted.peaks(), measured.peaks());
    Ok(Agreement {
        rmse_n,
        rmse_bw: rmse_n / body_weight_n(mass_kg),
        r2,
        determination: 1.0 - ss_res / syy,
        pk1_error_pct: 100.0 * (pp.pk1 - pm.pk1) / pm.pk1,
        pk2_error_pct: 100.0 * (pp.pk2 - pm.pk2) / pm.pk2,
        pk1_error_n: pp.pk1 - pm.pk1,
        pk2_error_n: pp.pk2 - pm.pk2,
    })
}

/// The agreement of the medial, lateral and total curves.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CompartmentAgreement {
    /// Medial compartment.
    pub medial: Agreement,
    /// Lateral compartment.
    pub lateral: Agreement,
    /// Medial + lateral.
    pub total: Agreement,
}

impl CompartmentAgreement {
    /// The three agreements with their [`COMPARTMENTS`] names, in that order.
    pub fn named(&self) -> [(&'static str, Agreement); 3] {
        let [m, l, t] = COMPARTMENTS;
        [(m, self.medial), (l, self.lateral), (t, self.total)]
    }
}

/// The stance curves (0–100 % of `start_s..=end_s`) of a predicted series: at `time_s`, the
/// medial, lateral and total forces (N). Times must increase; frames without a solution are left
/// out by the caller and bridged linearly.
pub fn stance_curves(
    time_s: &[f64],
    forces_n: [&[f64]; 3],
    start_s: f64,
    end_s: f64,
) -> Result<[StanceCurve; 3], GaitError> {
    let [m, l, t] = forces_n;
    Ok([
        StanceCurve::new(time_s, m, start_s, end_s)?,
        StanceCurve::new(time_s, l, start_s, end_s)?,
        StanceCurve::new(time_s, t, start_s, end_s)?,
    ])
}

/// The implant's stance curves on the point frames' time base: row `k` is taken at
/// `(f − 1) / rate_hz` of its nearest frame `f` ([`ImplantForces::nearest_frames`]; the GC4 rows
/// sit 1/600 s before their frames).
pub fn implant_curves(
    implant: &ImplantForces,
    rate_hz: f64,
    start_s: f64,
    end_s: f64,
) -> Result<[StanceCurve; 3], GaitError> {
    let time_s: Vec<f64> = implant
        .nearest_frames(rate_hz)
        .iter()
        .map(|&f| (f - 1) as f64 / rate_hz)
        .collect();
    stance_curves(
        &time_s,
        [&implant.medial_n, &implant.lateral_n, &implant.total_n],
        start_s,
        end_s,
    )
}

/// Compares predicted and measured medial, lateral and total curves.
pub fn compartments(
    predicted: &[StanceCurve; 3],
    measured: &[StanceCurve; 3],
    mass_kg: f64,
) -> Result<CompartmentAgreement, GaitError> {
    Ok(CompartmentAgreement {
        medial: agreement(&predicted[0], &measured[0], mass_kg)?,
        lateral: agreement(&predicted[1], &measured[1], mass_kg)?,
        total: agreement(&predicted[2], &measured[2], mass_kg)?,
    })
}

#[cfg(test)]
mod tests {

    use super::*;

    fn curve(f: impl Fn(f64) -> f64) -> StanceCurve {
        StanceCurve {
            values: (0..=100).map(|i| f(i as f64 / 100.0)).collect(),
            duration_s: 0.6,
        }
    }

    #[test]
    fn offset_and_gain_against_hand_computed_values() {
        let m = curve(|s| 1000.0 * (std::f64::consts::PI * s).sin());
        // A constant offset of 100 N: RMSE exactly 100 N, r² = 1, determination < 1,
        // peaks 10 % high (the measured peaks are 1000 N at 50 %).
        let p = curve(|s| 1000.0 * (std::f64::consts::PI * s).sin() + 100.0);
        let a = agreement(&p, &m, 80.0).unwrap();
        assert!((a.rmse_n - 100.0).abs() < 1e-9);
        assert!((a.rmse_bw - 100.0 / (80.0 * 9.81)).abs() < 1e-12);
        assert!((a.r2 - 1.0).abs() < 1e-12 && a.determination < 1.0);
        assert!((a.pk1_error_pct - 10.0).abs() < 1e-9 && (a.pk2_error_pct - 10.0).abs() < 1e-9);
        // Identical curves: zero errors, determination 1.
        let a = agreement(&m, &m, 80.0).unwrap();
        assert!(a.rmse_n == 0.0 && (a.determination - 1.0).abs() < 1e-15);
        // Anti-correlated shape: r² = 1 still (squared correlation), determination very negative.
        let q = curve(|s| 1000.0 - 1000.0 * (std::f64::consts::PI * s).sin());
        let a = agreement(&q, &m, 80.0).unwrap();
        assert!((a.r2 - 1.0).abs() < 1e-12 && a.determination < -1.0);
    }

    #[test]
    fn different_grids_are_an_error() {
        let m = curve(|s| s);
        let p = StanceCurve {
            values: vec![0.0; 50],
            duration_s: 0.6,
        };
        assert!(agreement(&p, &m, 70.0).is_err());
    }
}
