//! The ground reaction as [`Wrench`]es: force at a point plus a pure moment, lab frame, and the
//! plate's reaction filtered like the markers.
//!
//! # Filtering like the markers ([`filtered_ground_reaction`])
//! [`filtered_ground_reaction`] low-passes the plate's force and its moment about the surface
//! centre (both linear in the channels, and continuous through heel strike and toe off, unlike
//! the centre of pressure) with the markers' zero-lag Butterworth, then recomputes the centre
//! of pressure and the free moment from the filtered wrench
//! ([`PlateSample::from_wrench`]).

use nalgebra::Vector3;

use super::PlateSample;
use crate::filter::{FilterError, low_pass};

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
/// ([`super::ForcePlate::up`], [`super::ForcePlate::centre_m`]).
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

/// A wrench on a body (a segment, a foot), lab frame: force (N) applied at a point (m), plus a pure moment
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
}

#[cfg(test)]
mod tests {

    use super::*;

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
}
