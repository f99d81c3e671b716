//! Generic contact-point trajectories for subjects without imaging.
//!
//! [`LCP`] is the "linear contact point" model: on each condyle the tibial contact point slides
//! along a straight antero-posterior line of the plateau as the knee flexes. It is the recipe of
//! Dumas's generic-contact-point model (MSK toolbox, `Generic_Contact_Points` variant; the data
//! are literature values, re-derived here from the tables, no code taken):
//!
//! - **Medio-lateral**: the points are 20 mm either side of the tibial midline, medial
//!   `z = −0.020 m`, lateral `z = +0.020 m` (right knee, Z lateral), the convention usually
//!   traced to Winby et al. 2009 (J Biomech).
//! - **Antero-posterior**: Nisell 1985's contact law, the contact point as a percentage of the
//!   plateau length from its posterior edge versus flexion (five points, as digitised in the
//!   toolbox's derivation), on Delp's 55 mm sagittal plateau line from its anterior point
//!   `A = (0.0276, −0.0354) m` in the tibia frame (Delp et al. 1990, IEEE Trans Biomed Eng
//!   37:757–767). The five points are interpolated linearly every 5° over 0–120° flexion and
//!   fitted with a least-squares cubic in flexion (radians).
//! - **Height**: constant on the plateau line, `y = −0.0354 m`.
//! - **Femoral points**: the same physical points expressed in the femur frame through Delp's
//!   1990 knee (rotation about Z by the knee angle, plus the flexion-dependent translation
//!   `tx, ty` of the tibia origin in the femur, interpolated by the Forsythe–Malcolm–Moler cubic
//!   spline as SIMM/OpenSim do), sampled at the same angles and fitted with cubics.
//!   The femur frame's origin is put at the tibia origin at full extension (Delp's femur frame
//!   has it at the hip), so **femoral and tibial points coincide at 0° flexion** and the femoral
//!   coordinates stay knee-sized.
//!
//! Sizes are Delp's generic adult (unscaled); no plateau-width (÷ 74 mm) scaling is applied.
//! The derivation is repeated in f64 by this module's tests, which check these constants against
//! it. Measured there: the cubics stay within 0.53 mm (tibia x), 0.70 mm (femur x) and 0.77 mm
//! (femur y) of their sources at the 25 samples, and the tibial AP excursion 0→70° is 15.1 mm
//! posterior (14.7 mm in Nisell's law itself; Zeighami 2017 measured 8–9 ± 5 mm in healthy
//! knees during a squat). Delp's `tx, ty` knots are those of the toolbox derivation; OpenSim's
//! gait2392 model moves the knot at 0° into hyperextension, which shifts the femoral points by at
//! most 0.83 mm over 0–120°.

use super::{Cubic, PointPath, Trajectory};
use core::f32::consts::PI;

/// Half the medial–lateral contact-point spacing (Winby et al. 2009), m.
const HALF_SPACING_M: f32 = 0.020;
/// Height of Delp's tibial plateau line in the tibia frame, m.
const PLATEAU_Y_M: f32 = -0.0354;

/// Tibial AP coordinate (m) vs flexion (rad): least-squares cubic of the Nisell 1985 law on
/// Delp's plateau line, 0–120° every 5°.
const TIBIA_X: Cubic = Cubic::new(0.009313605, -0.027614467, 0.017231522, -0.003862931);
/// Femoral AP coordinate (m) of the same point through Delp's knee, same fit.
const FEMUR_X: Cubic = Cubic::new(0.009495601, -0.053882442, 0.024030492, -0.0028735586);
/// Femoral proximal coordinate (m) of the same point through Delp's knee, same fit.
const FEMUR_Y: Cubic = Cubic::new(-0.036169074, -0.0029444373, 0.020330984, -0.0053214473);

/// Generic linear-contact-point (LCP) trajectory of a right knee, fitted over 0–120° flexion:
/// Nisell 1985 AP law on Delp's 1990 plateau line, ±20 mm medio-lateral, femoral points through
/// Delp's knee kinematics (details in the module source docs).
pub const LCP: Trajectory = Trajectory {
    medial_tibia: PointPath {
        x: TIBIA_X,
        y: Cubic::constant(PLATEAU_Y_M),
        z: Cubic::constant(-HALF_SPACING_M),
    },
    medial_femur: PointPath {
        x: FEMUR_X,
        y: FEMUR_Y,
        z: Cubic::constant(-HALF_SPACING_M),
    },
    lateral_tibia: PointPath {
        x: TIBIA_X,
        y: Cubic::constant(PLATEAU_Y_M),
        z: Cubic::constant(HALF_SPACING_M),
    },
    lateral_femur: PointPath {
        x: FEMUR_X,
        y: FEMUR_Y,
        z: Cubic::constant(HALF_SPACING_M),
    },
    flexion_min_rad: 0.0,
    flexion_max_rad: 120.0 * (PI / 180.0),
};

#[cfg(test)]
mod tests {
    //! The LCP derivation in f64 from the published tables (as listed in the project's research
    //! notes, methods.md §2.4), and checks of the constants against it.
    // Exact float comparisons are intended: the values compared are copied, not computed.
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]
    use super::*;
    use crate::contact::Site;

    /// Nisell 1985: knee angle in degrees (flexion **negative**, the Delp/Dumas sign) and
    /// contact point in % of plateau length from the posterior edge.
    const NISELL_ANGLE_DEG: [f64; 5] = [-125.368, -94.7368, -62.8421, -30.3158, 7.89474];
    const NISELL_CP_PERCENT: [f64; 5] = [33.6916, 38.1461, 39.3941, 46.8914, 70.7287];
    /// Delp 1990 tibial plateau line: anterior point (x, y) in the tibia frame and length, m.
    const PLATEAU_ANTERIOR_M: (f64, f64) = (0.0276, -0.0354);
    const PLATEAU_LENGTH_M: f64 = 0.055;
    /// Delp 1990 knee: tibia origin in the femur frame vs knee angle (deg, flexion negative), m.
    const DELP_TX_ANGLE_DEG: [f64; 8] = [-120.0, -100.0, -80.0, -60.0, -40.0, -20.0, -10.0, 0.0];
    const DELP_TX_M: [f64; 8] = [
        -0.00320, 0.00179, 0.00411, 0.00410, 0.00212, -0.00100, -0.00310, -0.00525,
    ];
    const DELP_TY_ANGLE_DEG: [f64; 6] = [-120.0, -70.0, -30.0, -20.0, -10.0, 0.0];
    const DELP_TY_M: [f64; 6] = [-0.4226, -0.4082, -0.3990, -0.3976, -0.3966, -0.3960];

    /// The fit samples: flexion 0, 5, …, 120°, in radians (positive = flexion).
    fn sample_flexion_rad() -> Vec<f64> {
        (0..=24).map(|i| f64::from(5 * i).to_radians()).collect()
    }

    /// Piecewise-linear interpolation (x ascending, u within range).
    fn interp_linear(x: &[f64], y: &[f64], u: f64) -> f64 {
        let i = x.windows(2).position(|w| u <= w[1]).unwrap();
        let s = (u - x[i]) / (x[i + 1] - x[i]);
        y[i] + s * (y[i + 1] - y[i])
    }

    /// Nisell's contact point on Delp's plateau, tibia frame (x, y), at flexion θ (rad, +).
    fn nisell_tibia_m(flexion_rad: f64) -> (f64, f64) {
        // Ascending in flexion: reverse the table and flip the sign of the angle.
        let angle: Vec<f64> = NISELL_ANGLE_DEG.iter().rev().map(|a| -a).collect();
        let cp: Vec<f64> = NISELL_CP_PERCENT.iter().rev().copied().collect();
        let percent = interp_linear(&angle, &cp, flexion_rad.to_degrees());
        let posterior_x = PLATEAU_ANTERIOR_M.0 - PLATEAU_LENGTH_M;
        (
            posterior_x + PLATEAU_LENGTH_M * percent / 100.0,
            PLATEAU_ANTERIOR_M.1,
        )
    }

    /// Forsythe–Malcolm–Moler interpolating cubic spline (the end conditions match the third
    /// derivative of the cubic through the four end knots), as in SIMM's and OpenSim's
    /// `SimmSpline`.
    struct Spline {
        x: Vec<f64>,
        y: Vec<f64>,
        b: Vec<f64>,
        c: Vec<f64>,
        d: Vec<f64>,
    }

    impl Spline {
        fn new(x: &[f64], y: &[f64]) -> Self {
            let n = x.len();
            assert!(n >= 4 && y.len() == n);
            let (mut b, mut c, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let last = n - 1;
            d[0] = x[1] - x[0];
            c[1] = (y[1] - y[0]) / d[0];
            for i in 1..last {
                d[i] = x[i + 1] - x[i];
                b[i] = 2.0 * (d[i - 1] + d[i]);
                c[i + 1] = (y[i + 1] - y[i]) / d[i];
                c[i] = c[i + 1] - c[i];
            }
            b[0] = -d[0];
            b[last] = -d[n - 2];
            c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
            c[last] = c[n - 2] / (x[last] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
            c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
            c[last] = -c[last] * d[n - 2] * d[n - 2] / (x[last] - x[n - 4]);
            for i in 1..n {
                let t = d[i - 1] / b[i - 1];
                b[i] -= t * d[i - 1];
                c[i] -= t * c[i - 1];
            }
            c[last] /= b[last];
            for i in (0..last).rev() {
                c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
            }
            b[last] = (y[last] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[last]);
            for i in 0..last {
                b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
                d[i] = (c[i + 1] - c[i]) / d[i];
                c[i] *= 3.0;
            }
            c[last] *= 3.0;
            d[last] = d[n - 2];
            Self {
                x: x.to_vec(),
                y: y.to_vec(),
                b,
                c,
                d,
            }
        }

        fn eval(&self, u: f64) -> f64 {
            let n = self.x.len();
            let i = (0..n - 1).rev().find(|&i| u >= self.x[i]).unwrap_or(0);
            let dx = u - self.x[i];
            self.y[i] + dx * (self.b[i] + dx * (self.c[i] + dx * self.d[i]))
        }
    }

    /// The same point in Delp's femur frame, shifted so that the origin is the tibia origin at
    /// full extension: p_F = R_z(q) p_T + t(q) − t(0), q = −θ.
    fn femur_from_tibia_m(flexion_rad: f64, tibia: (f64, f64)) -> (f64, f64) {
        let tx = Spline::new(&DELP_TX_ANGLE_DEG, &DELP_TX_M);
        let ty = Spline::new(&DELP_TY_ANGLE_DEG, &DELP_TY_M);
        let q = -flexion_rad;
        let (s, c) = q.sin_cos();
        let q_deg = q.to_degrees();
        (
            c * tibia.0 - s * tibia.1 + tx.eval(q_deg) - tx.eval(0.0),
            s * tibia.0 + c * tibia.1 + ty.eval(q_deg) - ty.eval(0.0),
        )
    }

    /// Least-squares cubic through (t_i, v_i): normal equations solved by Gaussian elimination
    /// with partial pivoting (well enough conditioned in f64 for t in [0, 2.1]).
    fn fit_cubic(t: &[f64], v: &[f64]) -> [f64; 4] {
        // Augmented normal equations [AᵀA | Aᵀv], A's rows the powers (1, t, t², t³).
        let mut m = [[0.0f64; 5]; 4];
        for (&ti, &vi) in t.iter().zip(v) {
            let p = [1.0, ti, ti * ti, ti * ti * ti, vi];
            for (row, &pr) in m.iter_mut().zip(&p) {
                for (entry, &pc) in row.iter_mut().zip(&p) {
                    *entry += pr * pc;
                }
            }
        }
        for k in 0..4 {
            let pivot = (k..4)
                .max_by(|&a, &b| m[a][k].abs().total_cmp(&m[b][k].abs()))
                .unwrap();
            m.swap(k, pivot);
            let pivot_row = m[k];
            for row in m.iter_mut().skip(k + 1) {
                let f = row[k] / pivot_row[k];
                for (entry, &p) in row.iter_mut().zip(&pivot_row) {
                    *entry -= f * p;
                }
            }
        }
        let mut x = [0.0; 4];
        for k in (0..4).rev() {
            let s: f64 = (k + 1..4).map(|col| m[k][col] * x[col]).sum();
            x[k] = (m[k][4] - s) / m[k][k];
        }
        x
    }

    fn eval64(c: &[f64; 4], t: f64) -> f64 {
        ((c[3] * t + c[2]) * t + c[1]) * t + c[0]
    }

    /// The three fitted cubics of the derivation: tibia x, femur x, femur y.
    fn reference_fits() -> [[f64; 4]; 3] {
        let t = sample_flexion_rad();
        let tibia: Vec<(f64, f64)> = t.iter().map(|&ti| nisell_tibia_m(ti)).collect();
        let femur: Vec<(f64, f64)> = t
            .iter()
            .zip(&tibia)
            .map(|(&ti, &p)| femur_from_tibia_m(ti, p))
            .collect();
        let tibia_x: Vec<f64> = tibia.iter().map(|p| p.0).collect();
        let femur_x: Vec<f64> = femur.iter().map(|p| p.0).collect();
        let femur_y: Vec<f64> = femur.iter().map(|p| p.1).collect();
        [
            fit_cubic(&t, &tibia_x),
            fit_cubic(&t, &femur_x),
            fit_cubic(&t, &femur_y),
        ]
    }

    #[test]
    fn spline_reproduces_cubics_and_knots() {
        // The FMM end conditions make the spline exact for any cubic: a check of the oracle.
        let x = [-120.0, -70.0, -30.0, -20.0, -10.0, 0.0];
        let f = |u: f64| 1e-3 * (2.0 - 0.5 * u + 0.03 * u * u + 4e-4 * u * u * u);
        let y: Vec<f64> = x.iter().map(|&u| f(u)).collect();
        let s = Spline::new(&x, &y);
        for k in 0..=240 {
            let u = -120.0 + 0.5 * f64::from(k);
            assert!((s.eval(u) - f(u)).abs() < 1e-12, "at {u}");
        }
        let s = Spline::new(&DELP_TX_ANGLE_DEG, &DELP_TX_M);
        for (&u, &v) in DELP_TX_ANGLE_DEG.iter().zip(&DELP_TX_M) {
            assert!((s.eval(u) - v).abs() < 1e-15);
        }
    }

    /// Unit roundoff of f32 and the degree-3 Horner bound γ_6 (see `cubic`).
    const GAMMA_6: f64 = 6.0 * (f32::EPSILON as f64 / 2.0) / (1.0 - 3.0 * f32::EPSILON as f64);

    #[test]
    fn constants_are_the_fits_of_the_cited_tables() {
        let fits = reference_fits();
        // The regenerated constants (Debug of f32 round-trips exactly): paste these if a source
        // table changes; shown with --nocapture or on failure.
        for (name, c) in ["TIBIA_X", "FEMUR_X", "FEMUR_Y"].iter().zip(fits) {
            let c = c.map(|v| v as f32);
            println!(
                "{name}: Cubic::new({:?}, {:?}, {:?}, {:?})",
                c[0], c[1], c[2], c[3]
            );
        }
        let [tibia_x, femur_x, femur_y] = fits;
        for (site, path) in [
            (Site::MedialTibia, LCP.medial_tibia),
            (Site::LateralTibia, LCP.lateral_tibia),
        ] {
            assert_eq!(path.x, TIBIA_X, "{site}");
            assert_eq!(path.y, Cubic::constant(PLATEAU_Y_M), "{site}");
        }
        for path in [LCP.medial_femur, LCP.lateral_femur] {
            assert_eq!((path.x, path.y), (FEMUR_X, FEMUR_Y));
        }
        for (cubic, reference) in [(TIBIA_X, tibia_x), (FEMUR_X, femur_x), (FEMUR_Y, femur_y)] {
            // The constants are the f64 fits rounded to f32 (relative error ≤ u per
            // coefficient), then evaluated in f32 (γ_6): both bounded by γ_6 Σ|c_i|θ^i, twice
            // for margin. This is far below a micrometre, so a wrong digit cannot hide.
            for deg in 0..=120 {
                let t = f64::from(deg).to_radians();
                let scale: f64 = (0..4).map(|i| reference[i].abs() * t.powi(i as i32)).sum();
                let got = f64::from(cubic.value(t as f32));
                let want = eval64(&reference, t);
                assert!(
                    (got - want).abs() <= 2.0 * GAMMA_6 * scale + 1e-12,
                    "{deg}°: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn fits_follow_their_sources() {
        // A cubic cannot follow the kinks of Nisell's linear interpolation exactly; the worst
        // residuals measured are 0.53 mm (tibia x), 0.70 mm (femur x), 0.77 mm (femur y). The
        // bound of 1 mm is about the registration error of imaging-based contact points.
        let [tibia_x, femur_x, femur_y] = reference_fits();
        let mut worst = [0.0f64; 3];
        for t in sample_flexion_rad() {
            let p_t = nisell_tibia_m(t);
            let p_f = femur_from_tibia_m(t, p_t);
            let residual = [
                eval64(&tibia_x, t) - p_t.0,
                eval64(&femur_x, t) - p_f.0,
                eval64(&femur_y, t) - p_f.1,
            ];
            for (w, r) in worst.iter_mut().zip(residual) {
                *w = w.max(r.abs());
            }
        }
        println!(
            "max residuals (m): tibia x {:.5}, femur x {:.5}, femur y {:.5}",
            worst[0], worst[1], worst[2]
        );
        assert!(worst.iter().all(|&w| w < 1.0e-3), "{worst:?}");
    }

    #[test]
    fn femoral_cubics_superimpose_on_tibial_ones_through_delps_knee() {
        // What the femoral trajectory means: the f32 constants, carried from the tibia to the
        // femur by Delp's kinematics, land on the femoral cubic. The gap is at most the sum of
        // the two fits' residuals (0.53 + 0.77 mm, see above); measured 1° by 1°.
        let mut worst = 0.0f64;
        for deg in 0..=120 {
            let t = f64::from(deg).to_radians();
            let p = LCP.evaluate(t as f32).unwrap();
            let tibia = p.medial_tibia.position_m.map(f64::from);
            let femur = p.medial_femur.position_m.map(f64::from);
            let carried = femur_from_tibia_m(t, (tibia[0], tibia[1]));
            worst = worst.max((carried.0 - femur[0]).hypot(carried.1 - femur[1]));
        }
        println!("superimposition gap: {worst} m");
        assert!(worst < 1.3e-3, "{worst}");
    }

    #[test]
    fn femoral_and_tibial_points_coincide_at_full_extension() {
        // Exactly true of the source (R = I, t(0) − t(0) = 0); the fits each carry their residual.
        let p_t = nisell_tibia_m(0.0);
        let p_f = femur_from_tibia_m(0.0, p_t);
        assert!((p_f.0 - p_t.0).abs() < 1e-15 && (p_f.1 - p_t.1).abs() < 1e-15);
        let points = LCP.evaluate(0.0).unwrap();
        for (tibia, femur) in [
            (points.medial_tibia, points.medial_femur),
            (points.lateral_tibia, points.lateral_femur),
        ] {
            for k in 0..3 {
                let gap = (tibia.position_m[k] - femur.position_m[k]).abs();
                // Each fit is within its residual (≤ 0.77 mm) of the common source point.
                assert!(gap < 1.0e-3, "axis {k}: {gap} m");
            }
        }
    }

    #[test]
    fn lcp_is_valid_and_moves_posteriorly_with_flexion() {
        assert_eq!(LCP.validate(), Ok(()));
        let at = |deg: f32| LCP.evaluate(deg.to_radians()).unwrap();
        // Medial at z = −20 mm, lateral at +20 mm, in both frames.
        for deg in [0.0, 45.0, 120.0] {
            let p = at(deg);
            assert_eq!(p.medial_tibia.position_m[2], -0.020);
            assert_eq!(p.medial_femur.position_m[2], -0.020);
            assert_eq!(p.lateral_tibia.position_m[2], 0.020);
            assert_eq!(p.lateral_femur.position_m[2], 0.020);
        }
        // Nisell's law: 65.8 % of the plateau at 0°, 39.1 % at 70° → 14.7 mm posterior; the
        // cubic gives 15.1 mm (each end within its 0.53 mm residual).
        let excursion_m = at(0.0).medial_tibia.position_m[0] - at(70.0).medial_tibia.position_m[0];
        println!("AP excursion 0→70°: {excursion_m} m");
        assert!((0.013..0.017).contains(&excursion_m), "{excursion_m}");
        // Tibial AP position is monotone in flexion over the range (the law is).
        let mut previous = f32::INFINITY;
        for deg in 0..=120 {
            let x = at(deg as f32).medial_tibia.position_m[0];
            assert!(x < previous, "{deg}°");
            previous = x;
        }
    }
}
