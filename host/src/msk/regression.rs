//! Multiple linear regression of the thesis's group analysis (medial ratio, or a medial or
//! lateral peak, on KAM, KFM and the contact points' locations): ordinary least squares with
//! standard errors, Student-t p-values, R², adjusted R² and variance inflation factors.
//!
//! # Equations
//! With `n` observations, `k` predictors and an intercept (`p = k + 1` columns of the design
//! matrix `X`, the first all ones):
//! - `β = argmin |y − X β|²`, solved by the QR factorisation `X = Q R` (`R β = Qᵀ y`), never
//!   the normal equations, so that the conditioning is that of `X`, not of `XᵀX`;
//! - residual variance `σ² = RSS / (n − p)`; covariance `σ² (XᵀX)⁻¹ = σ² R⁻¹ R⁻ᵀ`; standard
//!   errors its diagonal's square roots;
//! - `t_j = β_j / se_j`; two-sided `p_j = P(|T| > |t_j|)` for Student's `T` with `ν = n − p`
//!   degrees of freedom, `p = I_x(ν/2, ½)` with `x = ν / (ν + t²)` and `I` the regularised
//!   incomplete beta function ([`incomplete_beta`]: the continued fraction of Numerical
//!   Recipes §6.4, modified Lentz, with `ln Γ` by Lanczos, g = 7, 9 terms);
//! - `R² = 1 − RSS / TSS` (TSS about the mean of `y`), adjusted `1 − (1 − R²)(n − 1)/(n − p)`;
//! - `VIF_j = 1 / (1 − R²_j)`, `R²_j` that of predictor `j` on the other predictors (with an
//!   intercept).
//!
//! The test checks every number against statsmodels' `OLS` on a textbook table.

use nalgebra::{DMatrix, DVector};

/// Why a regression cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegressionError {
    /// Fewer observations than coefficients plus one (no residual degree of freedom).
    #[error("{observations} observations for {coefficients} coefficients: need at least one more")]
    TooFewObservations {
        /// `n`.
        observations: usize,
        /// `p`.
        coefficients: usize,
    },
    /// A predictor column has a length other than `y`'s.
    #[error("predictor {name} has {found} values, the response {expected}")]
    Length {
        /// The predictor.
        name: String,
        /// Its length.
        found: usize,
        /// `y`'s.
        expected: usize,
    },
    /// A value is not finite.
    #[error("{name} value {index} is not finite")]
    NotFinite {
        /// The column.
        name: String,
        /// 0-based row.
        index: usize,
    },
    /// The predictors are linearly dependent (or one is constant).
    #[error("the predictors are linearly dependent (rank-deficient design)")]
    RankDeficient,
}

/// One coefficient of a fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Coefficient {
    /// `intercept` or the predictor's name.
    pub name: String,
    /// `β_j`.
    pub estimate: f64,
    /// Its standard error.
    pub std_error: f64,
    /// `t_j`.
    pub t: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// Variance inflation factor (`null` for the intercept).
    pub vif: Option<f64>,
}

/// An ordinary-least-squares fit (module docs).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Fit {
    /// The intercept, then one per predictor in the order given.
    pub coefficients: Vec<Coefficient>,
    /// `n`.
    pub observations: usize,
    /// `ν = n − p`.
    pub df_residual: usize,
    /// R².
    pub r_squared: f64,
    /// Adjusted R².
    pub r_squared_adjusted: f64,
    /// `σ`, the residual standard error.
    pub residual_std_error: f64,
}

/// `β`, the residual sum of squares and `R⁻¹` of the least-squares fit of `y` on `x`.
fn least_squares(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
) -> Result<(DVector<f64>, f64, DMatrix<f64>), RegressionError> {
    let qr = x.clone().qr();
    let r = qr.r();
    let scale = r.diagonal().amax();
    if r.diagonal().iter().any(|d| d.abs() <= 1e-12 * scale) {
        return Err(RegressionError::RankDeficient);
    }
    let qty = qr.q().transpose() * y;
    let beta = r
        .solve_upper_triangular(&qty)
        .ok_or(RegressionError::RankDeficient)?;
    let residual = y - x * &beta;
    let r_inv = r
        .solve_upper_triangular(&DMatrix::identity(r.nrows(), r.ncols()))
        .ok_or(RegressionError::RankDeficient)?;
    Ok((beta, residual.norm_squared(), r_inv))
}

/// R² of `y` on the columns of `x` (the first all ones).
fn r_squared(x: &DMatrix<f64>, y: &DVector<f64>) -> Result<f64, RegressionError> {
    let (_, rss, _) = least_squares(x, y)?;
    let mean = y.mean();
    let tss: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    Ok(1.0 - rss / tss)
}

/// Fits `y` on the named `predictors` with an intercept (module docs).
pub fn ols(y: &[f64], predictors: &[(&str, &[f64])]) -> Result<Fit, RegressionError> {
    let (n, p) = (y.len(), predictors.len() + 1);
    if n <= p {
        return Err(RegressionError::TooFewObservations {
            observations: n,
            coefficients: p,
        });
    }
    let finite = |name: &str, v: &[f64]| match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(RegressionError::NotFinite {
            name: name.to_string(),
            index,
        }),
        None => Ok(()),
    };
    finite("response", y)?;
    for (name, column) in predictors {
        if column.len() != n {
            return Err(RegressionError::Length {
                name: (*name).to_string(),
                found: column.len(),
                expected: n,
            });
        }
        finite(name, column)?;
    }
    let x = DMatrix::from_fn(
        n,
        p,
        |i, j| if j == 0 { 1.0 } else { predictors[j - 1].1[i] },
    );
    let yv = DVector::from_column_slice(y);
    let (beta, rss, r_inv) = least_squares(&x, &yv)?;
    let df = n - p;
    let sigma2 = rss / df as f64;
    let cov_diag: Vec<f64> = (0..p)
        .map(|j| sigma2 * r_inv.row(j).norm_squared())
        .collect();
    let mean = yv.mean();
    let tss: f64 = yv.iter().map(|v| (v - mean).powi(2)).sum();
    let r2 = 1.0 - rss / tss;
    let mut coefficients = Vec::with_capacity(p);
    for j in 0..p {
        let se = cov_diag[j].sqrt();
        let t = beta[j] / se;
        let vif = if j == 0 {
            None
        } else if p == 2 {
            Some(1.0)
        } else {
            let others: Vec<usize> = (0..p).filter(|&c| c != j).collect();
            let xo = DMatrix::from_fn(n, others.len(), |i, c| x[(i, others[c])]);
            let r2j = r_squared(&xo, &x.column(j).into_owned())?;
            Some(1.0 / (1.0 - r2j))
        };
        coefficients.push(Coefficient {
            name: if j == 0 {
                "intercept".to_string()
            } else {
                predictors[j - 1].0.to_string()
            },
            estimate: beta[j],
            std_error: se,
            t,
            p: student_t_two_sided(t, df as f64),
            vif,
        });
    }
    Ok(Fit {
        coefficients,
        observations: n,
        df_residual: df,
        r_squared: r2,
        r_squared_adjusted: 1.0 - (1.0 - r2) * (n - 1) as f64 / df as f64,
        residual_std_error: sigma2.sqrt(),
    })
}

/// `P(|T| > |t|)` for Student's `T` with `df` degrees of freedom.
pub fn student_t_two_sided(t: f64, df: f64) -> f64 {
    if t.is_nan() {
        return f64::NAN;
    }
    incomplete_beta(df / 2.0, 0.5, df / (df + t * t))
}

/// `ln Γ(x)`, x > 0 (Lanczos, g = 7, 9 coefficients; relative error about 1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised incomplete beta function `I_x(a, b)` (a, b > 0, 0 ≤ x ≤ 1): the continued
/// fraction, on `x` or on `1 − x` by symmetry where it converges fastest.
pub fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if !(0.0..=1.0).contains(&x) || a <= 0.0 || b <= 0.0 {
        return f64::NAN;
    }
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_fraction(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * beta_fraction(b, a, 1.0 - x) / b
    }
}

/// The continued fraction of `I_x(a, b)` (modified Lentz).
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        for aa in [
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
        ] {
            d = 1.0 + aa * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + aa / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brownlee's stack-loss data (Brownlee 1965, Statistical Theory and Methodology in Science
    /// and Engineering; statsmodels' `datasets.stackloss`): stack loss, air flow, water
    /// temperature, acid concentration.
    const STACKLOSS: [[f64; 4]; 21] = [
        [42.0, 80.0, 27.0, 89.0],
        [37.0, 80.0, 27.0, 88.0],
        [37.0, 75.0, 25.0, 90.0],
        [28.0, 62.0, 24.0, 87.0],
        [18.0, 62.0, 22.0, 87.0],
        [18.0, 62.0, 23.0, 87.0],
        [19.0, 62.0, 24.0, 93.0],
        [20.0, 62.0, 24.0, 93.0],
        [15.0, 58.0, 23.0, 87.0],
        [14.0, 58.0, 18.0, 80.0],
        [14.0, 58.0, 18.0, 89.0],
        [13.0, 58.0, 17.0, 88.0],
        [11.0, 58.0, 18.0, 82.0],
        [12.0, 58.0, 19.0, 93.0],
        [8.0, 50.0, 18.0, 89.0],
        [7.0, 50.0, 18.0, 86.0],
        [8.0, 50.0, 19.0, 72.0],
        [8.0, 50.0, 19.0, 79.0],
        [9.0, 50.0, 20.0, 80.0],
        [15.0, 56.0, 20.0, 82.0],
        [15.0, 70.0, 20.0, 91.0],
    ];

    /// statsmodels 0.15.0 (`pip install statsmodels`), Python 3:
    /// ```python
    /// import statsmodels.api as sm
    /// from statsmodels.stats.outliers_influence import variance_inflation_factor as vif
    /// d = sm.datasets.stackloss.load_pandas().data
    /// X = sm.add_constant(d[['AIRFLOW', 'WATERTEMP', 'ACIDCONC']])
    /// r = sm.OLS(d['STACKLOSS'], X).fit()
    /// print(r.params, r.bse, r.tvalues, r.pvalues, r.rsquared, r.rsquared_adj)
    /// print([vif(X.values, i) for i in range(1, 4)])
    /// ```
    const PARAMS: [f64; 4] = [
        -39.919674420124025,
        0.7156402004852846,
        1.2952861243885716,
        -0.1521225191486526,
    ];
    const BSE: [f64; 4] = [
        11.895996850644247,
        0.1348581853553723,
        0.3680242652727039,
        0.15629404324862103,
    ];
    const T: [f64; 4] = [
        -3.355723351419861,
        5.306613006837229,
        3.5195671769870174,
        -0.9733097691168391,
    ];
    const P: [f64; 4] = [
        0.0037503068322601845,
        5.7990247242527076e-05,
        0.002630054396488982,
        0.34404609669643565,
    ];
    const R2: f64 = 0.9135769044606818;
    const R2_ADJ: f64 = 0.8983257699537434;
    const VIF: [f64; 3] = [2.9064836274305046, 2.572632380318171, 1.3335874620976482];

    fn close(got: f64, want: f64, what: &str) {
        let err = (got - want).abs() / want.abs().max(1e-300);
        assert!(
            err < 1e-8,
            "{what}: {got} vs statsmodels {want} (relative {err:e})"
        );
    }

    #[test]
    fn stack_loss_matches_statsmodels_to_1e8() {
        let col = |k: usize| STACKLOSS.iter().map(|r| r[k]).collect::<Vec<f64>>();
        let (y, air, water, acid) = (col(0), col(1), col(2), col(3));
        let fit = ols(&y, &[("air", &air), ("water", &water), ("acid", &acid)]).unwrap();
        assert_eq!(fit.df_residual, 17);
        for (j, c) in fit.coefficients.iter().enumerate() {
            close(c.estimate, PARAMS[j], &format!("{} estimate", c.name));
            close(c.std_error, BSE[j], &format!("{} se", c.name));
            close(c.t, T[j], &format!("{} t", c.name));
            close(c.p, P[j], &format!("{} p", c.name));
            if j > 0 {
                close(c.vif.unwrap(), VIF[j - 1], &format!("{} vif", c.name));
            }
        }
        close(fit.r_squared, R2, "R²");
        close(fit.r_squared_adjusted, R2_ADJ, "adjusted R²");
    }

    #[test]
    fn student_t_special_cases() {
        // ν = 1 is Cauchy: P(|T| > t) = 1 − 2 atan(t)/π; ν = 2: 1 − t/√(2 + t²).
        for t in [0.1, 1.0, 3.0, 12.0] {
            let cauchy = 1.0 - 2.0 * f64::atan(t) / std::f64::consts::PI;
            assert!((student_t_two_sided(t, 1.0) - cauchy).abs() < 1e-13);
            let two = 1.0 - t / (2.0 + t * t).sqrt();
            assert!((student_t_two_sided(t, 2.0) - two).abs() < 1e-13);
        }
        assert!((student_t_two_sided(0.0, 5.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bad_tables_are_errors() {
        let y = [1.0, 2.0, 3.0, 4.0];
        let x = [1.0, 2.0, 3.0, 5.0];
        let twice = [2.0, 4.0, 6.0, 10.0];
        assert_eq!(
            ols(&y, &[("x", &x), ("2x", &twice)]).unwrap_err(),
            RegressionError::RankDeficient
        );
        assert!(matches!(
            ols(&y[..2], &[("x", &x[..2])]),
            Err(RegressionError::TooFewObservations { .. })
        ));
        let nan = [1.0, f64::NAN, 3.0, 4.0];
        assert!(matches!(
            ols(&y, &[("x", &nan)]),
            Err(RegressionError::NotFinite { index: 1, .. })
        ));
    }
}
