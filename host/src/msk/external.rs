//! External loads on a segment as generalised forces on its natural coordinates: the ground
//! reaction on the foot (force at the centre of pressure plus the free moment).
//!
//! # Force
//! A force `F` applied at a body point `r = N(n) Q` does virtual power `F·ṙ = (N(n)ᵀ F)·Q̇`, so
//! its generalised force is `N(n)ᵀ F` (12 entries), with `n` the natural coordinates of the
//! point in the segment at the frame ([`super::interpolation::natural_point`]).
//!
//! # Moment
//! For a rigid motion, every vector `a` fixed in the segment moves as `ȧ = ω × a`. With the
//! basis `(a₁, a₂, a₃) = (u, v, w)` and its reciprocal basis `aⁱ` (`aⁱ·a_j = δ_ij`:
//! `a¹ = (v × w)/V`, `a² = (w × u)/V`, `a³ = (u × v)/V`, `V = u·(v × w)`),
//! `Σ aⁱ × ȧ_i = Σ aⁱ × (ω × a_i) = Σ [ω (aⁱ·a_i) − a_i (aⁱ·ω)] = 3ω − ω = 2ω`, so
//!
//! `ω = ½ (a¹ × u̇ + a² × v̇ + a³ × ẇ)`, with `v̇ = ṙ_P − ṙ_D`,
//!
//! which is linear in `Q̇`. A moment `M` then does virtual power
//! `M·ω = ½ Σ M·(aⁱ × ȧ_i) = ½ Σ (M × aⁱ)·ȧ_i`, hence the generalised force
//!
//! `R_M = ½ (M × a¹ ; M × a² ; −M × a² ; M × a³)` on `(u, r_P, r_D, w)`.
//!
//! The toolbox of Dumas writes the same map as `M_N (B*)⁻¹ M`; on rigid velocities (`K Q̇ = 0`)
//! every such map gives the same power, and on the rest (the row space of the rigid-body
//! Jacobian) the difference is taken up by the rigid-body multipliers, so the equations of
//! motion are unchanged.
//!
//! # Filtering the ground reaction like the markers
//! [`filtered_ground_reaction`] low-passes the plate's force and its moment about the surface
//! centre (both linear in the channels, and continuous through heel strike and toe off, unlike
//! the centre of pressure) with the markers' zero-lag Butterworth, then recomputes the centre
//! of pressure and the free moment from the filtered wrench
//! ([`crate::io::trial::PlateSample::from_wrench`]).

use nalgebra::{SVector, Vector3};

use super::MskError;
use super::interpolation::{natural_point, point_matrix};
use super::segment::Q;
use crate::filter::{FilterError, low_pass};
use crate::io::trial::PlateSample;

/// Errors filtering a ground reaction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GroundReactionError {
    /// A component could not be filtered (names the sample).
    #[error("ground reaction {component}: {source}")]
    Filter {
        /// `force x` … `moment z`.
        component: &'static str,
        /// The filter's error.
        source: FilterError,
    },
}

/// The plate's ground reaction per frame, low-passed at `cutoff_hz` (`None`: unfiltered) and
/// turned into wrenches (module docs): `None` at frames whose filtered normal force is at or
/// below `min_normal_force_n`. `up` and `centre_m` are the plate's
/// ([`crate::io::trial::ForcePlate::up`], [`crate::io::trial::ForcePlate::centre_m`]).
pub fn filtered_ground_reaction(
    samples: &[PlateSample],
    up: [f64; 3],
    centre_m: [f64; 3],
    rate_hz: f64,
    cutoff_hz: Option<f64>,
    min_normal_force_n: f64,
) -> Result<Vec<Option<Wrench>>, GroundReactionError> {
    const NAMES: [&str; 6] = [
        "force x", "force y", "force z", "moment x", "moment y", "moment z",
    ];
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(6);
    for (k, component) in NAMES.into_iter().enumerate() {
        let raw: Vec<f64> = samples
            .iter()
            .map(|s| {
                if k < 3 {
                    s.force_n[k]
                } else {
                    s.moment_nm[k - 3]
                }
            })
            .collect();
        columns.push(match cutoff_hz {
            Some(fc) => low_pass(&raw, fc, rate_hz)
                .map_err(|source| GroundReactionError::Filter { component, source })?,
            None => raw,
        });
    }
    Ok((0..samples.len())
        .map(|i| {
            let f = [columns[0][i], columns[1][i], columns[2][i]];
            let m = [columns[3][i], columns[4][i], columns[5][i]];
            let s = PlateSample::from_wrench(f, m, centre_m, up, min_normal_force_n);
            Wrench::from_plate(s.force_n, s.cop_m, s.free_moment_nm, up)
        })
        .collect())
}

/// A wrench on a segment, lab frame: force (N) applied at a point (m), plus a pure moment
/// (N·m) — for the ground reaction, the force of the ground on the foot at the centre of
/// pressure and the free moment about the upward normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force on the segment (N).
    pub force_n: Vector3<f64>,
    /// Point of application (m).
    pub point_m: Vector3<f64>,
    /// Pure moment on the segment (N·m).
    pub moment_nm: Vector3<f64>,
}

impl Wrench {
    /// The ground reaction of a force-plate sample: the plate's force on the subject at the
    /// centre of pressure, and the free moment `free_moment_nm` about the plate's upward normal
    /// `up` (unit). `None` when the sample has no centre of pressure (unloaded plate).
    pub fn from_plate(
        force_n: [f64; 3],
        cop_m: Option<[f64; 3]>,
        free_moment_nm: f64,
        up: [f64; 3],
    ) -> Option<Self> {
        let cop = cop_m?;
        Some(Self {
            force_n: Vector3::from(force_n),
            point_m: Vector3::from(cop),
            moment_nm: Vector3::from(up) * free_moment_nm,
        })
    }

    /// The opposite load at the same point (action and reaction): what a segment exerts back
    /// on the neighbour that applies `self` to it.
    pub fn opposite(&self) -> Self {
        Self {
            force_n: -self.force_n,
            point_m: self.point_m,
            moment_nm: -self.moment_nm,
        }
    }

    /// The generalised force on the segment at `q` (12 entries): `N(n)ᵀ F + R_M(M)` (module
    /// docs). Fails when `q` is degenerate.
    pub fn generalised_force(&self, q: &Q) -> Result<SVector<f64, 12>, MskError> {
        let n = natural_point(q, &self.point_m)?;
        Ok(point_matrix(&n).transpose() * self.force_n
            + moment_generalised_force(q, &self.moment_nm)?)
    }
}

/// The generalised force `R_M` of a pure moment `moment_nm` on a segment at `q` (module docs):
/// its dot product with any rigid `Q̇` is `M·ω`.
pub fn moment_generalised_force(
    q: &Q,
    moment_nm: &Vector3<f64>,
) -> Result<SVector<f64, 12>, MskError> {
    let [a1, a2, a3] = reciprocal_basis(q)?;
    let mut r = SVector::<f64, 12>::zeros();
    let m = moment_nm * 0.5;
    r.fixed_rows_mut::<3>(0).copy_from(&m.cross(&a1));
    r.fixed_rows_mut::<3>(3).copy_from(&m.cross(&a2));
    r.fixed_rows_mut::<3>(6).copy_from(&-m.cross(&a2));
    r.fixed_rows_mut::<3>(9).copy_from(&m.cross(&a3));
    Ok(r)
}

/// The angular velocity of a rigid motion `q_dot` of the segment at `q`:
/// `ω = ½ (a¹ × u̇ + a² × v̇ + a³ × ẇ)` (module docs).
pub fn angular_velocity(q: &Q, q_dot: &Q) -> Result<Vector3<f64>, MskError> {
    let [a1, a2, a3] = reciprocal_basis(q)?;
    Ok((a1.cross(&q_dot.u()) + a2.cross(&q_dot.v_m()) + a3.cross(&q_dot.w())) * 0.5)
}

/// `(a¹, a², a³)`, the reciprocal basis of `(u, v, w)`.
fn reciprocal_basis(q: &Q) -> Result<[Vector3<f64>; 3], MskError> {
    if !q.is_finite() {
        return Err(MskError::DegenerateQ {
            reason: "coordinates are not finite",
        });
    }
    let (u, v, w) = (q.u(), q.v_m(), q.w());
    let volume = u.dot(&v.cross(&w));
    if volume.abs() <= 1e-12 * u.norm() * v.norm() * w.norm() {
        return Err(MskError::DegenerateQ {
            reason: "u, v and w are coplanar",
        });
    }
    Ok([
        v.cross(&w) / volume,
        w.cross(&u) / volume,
        u.cross(&v) / volume,
    ])
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use crate::msk::test_support::Rng;

    /// A random segment pose, a random rigid velocity (v_P, ω) and the matching `Q̇`
    /// (`u̇ = ω × u`, `ṙ_P = v_P`, `ṙ_D = v_P + ω × (r_D − r_P)`, `ẇ = ω × w`).
    fn rigid_motion(rng: &mut Rng) -> (Q, Q, Vector3<f64>, Vector3<f64>) {
        let params = rng.params();
        let q = Q::from_frame(&rng.pose(), &params);
        let (v_p, omega) = (rng.vector(2.0), rng.vector(5.0));
        let q_dot = Q::new(
            omega.cross(&q.u()),
            v_p,
            v_p + omega.cross(&(q.r_d_m() - q.r_p_m())),
            omega.cross(&q.w()),
        );
        (q, q_dot, v_p, omega)
    }

    #[test]
    fn virtual_power_of_the_ground_reaction_is_f_dot_v_plus_m_dot_omega() {
        let mut rng = Rng::new(11);
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let (q, q_dot, v_p, omega) = rigid_motion(&mut rng);
            let wrench = Wrench {
                force_n: rng.vector(800.0),
                point_m: q.r_p_m() + rng.vector(0.2),
                moment_nm: rng.vector(20.0),
            };
            let v_point = v_p + omega.cross(&(wrench.point_m - q.r_p_m()));
            let expected = wrench.force_n.dot(&v_point) + wrench.moment_nm.dot(&omega);
            let got = wrench.generalised_force(&q).unwrap().dot(&q_dot.0);
            // Rounding on sums of products of ~1e3 N × ~1 m/s terms.
            worst = worst.max((got - expected).abs() / expected.abs().max(1.0));
        }
        assert!(worst < 1e-11, "relative power error {worst}");
    }

    #[test]
    fn angular_velocity_is_recovered_from_q_dot() {
        let mut rng = Rng::new(12);
        for _ in 0..100 {
            let (q, q_dot, _, omega) = rigid_motion(&mut rng);
            let got = angular_velocity(&q, &q_dot).unwrap();
            assert!((got - omega).norm() < 1e-12 * omega.norm().max(1.0));
        }
    }

    #[test]
    fn plate_sample_without_cop_gives_no_wrench_and_degenerate_q_is_an_error() {
        assert!(Wrench::from_plate([0.0; 3], None, f64::NAN, [0.0, 0.0, 1.0]).is_none());
        let w = Wrench::from_plate(
            [1.0, 2.0, 700.0],
            Some([0.1, 0.2, 0.0]),
            3.0,
            [0.0, 0.0, 1.0],
        )
        .unwrap();
        assert_eq!(w.moment_nm, Vector3::new(0.0, 0.0, 3.0));
        let flat = Q::new(Vector3::x(), Vector3::y(), Vector3::zeros(), Vector3::x());
        assert!(w.generalised_force(&flat).is_err());
    }

    #[test]
    fn filtered_reaction_keeps_the_wrench_of_a_steady_load() {
        // A constant load (no frequency content): filtering changes nothing, and the CoP and free
        // moment come back from the wrench about the centre.
        let (up, centre) = ([0.0, 0.0, 1.0], [0.3, 0.2, 0.0]);
        let cop = Vector3::new(0.35, 0.18, 0.0);
        let f = Vector3::new(20.0, -40.0, 700.0);
        let t = 3.0;
        let m = (cop - Vector3::from(centre)).cross(&f) + Vector3::new(0.0, 0.0, t);
        let s = PlateSample::from_wrench(f.into(), m.into(), centre, up, 20.0);
        let w = filtered_ground_reaction(&[s; 40], up, centre, 120.0, Some(6.0), 20.0).unwrap();
        for x in &w {
            let x = x.unwrap();
            assert!((x.point_m - cop).norm() < 1e-9 && (x.force_n - f).norm() < 1e-9);
            assert!((x.moment_nm - Vector3::new(0.0, 0.0, t)).norm() < 1e-9);
        }
        let mut bad = vec![s; 40];
        bad[7].force_n[1] = f64::NAN;
        let e = filtered_ground_reaction(&bad, up, centre, 120.0, Some(6.0), 20.0).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("ground reaction force y: sample 7"),
            "{e}"
        );
    }

    #[test]
    fn jw_plate_2_filtered_reaction() {
        let c3d = crate::data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
        let trial = crate::io::c3d::read_c3d(&c3d).unwrap();
        let plate = &trial.plates[1];
        let samples = plate.frames(&trial.analog, 20.0);
        let w = filtered_ground_reaction(
            &samples,
            plate.up().unwrap(),
            plate.centre_m(),
            trial.rate_hz(),
            Some(6.0),
            20.0,
        )
        .unwrap();
        let loaded: Vec<&Wrench> = w.iter().flatten().collect();
        let peak = loaded.iter().map(|x| x.force_n.z).fold(0.0, f64::max);
        let raw_peak = samples.iter().map(|s| s.normal_force_n).fold(0.0, f64::max);
        eprintln!(
            "JW plate 2: {} loaded frames, vertical peak {peak:.1} N filtered at 6 Hz ({raw_peak:.1} N raw)",
            loaded.len()
        );
        // Plate 2 spans x 0–0.6 m, y 0–0.4 m: every CoP is on it.
        assert!(
            loaded
                .iter()
                .all(|x| (-0.01..0.61).contains(&x.point_m.x)
                    && (-0.01..0.41).contains(&x.point_m.y))
        );
        assert!(peak > 0.9 * raw_peak && peak <= raw_peak * 1.01);
    }
}
