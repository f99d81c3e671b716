//! Personalised contact-point trajectories: least-squares cubics of flexion fitted to per-frame
//! contact points, and the versioned `trajectory.toml` that carries them to the device.
//!
//! # Tour
//! - [`fit`]: for each of the 12 coordinates (medial/lateral × tibia/femur × x, y, z) a
//!   least-squares cubic in flexion (radians, positive in flexion, as in
//!   [`genu_core::contact`]), with per-coordinate RMS and largest residuals, R² and the fitted
//!   flexion range; the result holds the `f64` coefficients and the device's `f32`
//!   [`Trajectory`], checked by [`Trajectory::validate`].
//! - [`file`](mod@file): `trajectory.toml` (format `genu-trajectory`, version 1) written from a fit and read
//!   back, with the host's own `f64` evaluation for checking the device's.
//!
//! # Conventions
//! Coefficients are in ascending powers of θ in radians (`c0 + c1 θ + c2 θ² + c3 θ³`, metres),
//! the storage order of sites is [`Site::ALL`] (medial tibia, medial femur, lateral tibia, lateral
//! femur) and of axes x, y, z. Outside the fitted range the trajectory is evaluated at the nearer
//! end and flagged as clamped, on the host as on the device: a cubic is not extrapolated.

pub mod file;

use genu_core::contact::{Axis, Cubic, PointPath, Site, Trajectory};
use nalgebra::{DMatrix, DVector};

use crate::contact_points::contact::FrameContact;

pub use file::{TrajectoryFile, read_toml, write_toml};

/// The convention text stored in `trajectory.toml`.
pub const FLEXION_CONVENTION: &str = "theta = knee flexion in radians, positive in flexion: the \
    ZXY Euler angle of the femur-to-tibia rotation about the femoral Z axis (= -OpenSim \
    knee_angle); points in metres, tibia and femur frames X anterior, Y proximal, Z lateral \
    (right knee; a left knee is mirrored z -> -z); coordinate = c0 + c1 theta + c2 theta^2 + \
    c3 theta^3";

/// Fewest distinct flexion angles that determine a cubic.
pub const MIN_POSTURES: usize = 4;

/// Two flexion angles closer than this count as one posture (rad).
const SAME_FLEXION_RAD: f64 = 1e-9;

/// Why a trajectory cannot be fitted, written or read.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// Fewer frames than [`MIN_POSTURES`].
    #[error("{frames} frame(s): a cubic needs at least {MIN_POSTURES}")]
    TooFewFrames {
        /// Frames given.
        frames: usize,
    },
    /// Fewer distinct flexion angles than [`MIN_POSTURES`]: the cubic is not determined.
    #[error(
        "only {distinct} distinct flexion angle(s) among {frames} frames: a cubic needs at least \
         {MIN_POSTURES}"
    )]
    TooFewPostures {
        /// Distinct angles found.
        distinct: usize,
        /// Frames given.
        frames: usize,
    },
    /// A frame has a NaN or infinite flexion or coordinate.
    #[error("frame {label}: flexion or a contact coordinate is not finite")]
    NonFinite {
        /// The frame's label.
        label: String,
    },
    /// The fitted (or read) trajectory is one the device would reject.
    #[error("the trajectory fails the device check: {0}")]
    Rejected(genu_core::contact::ContactError),
    /// `trajectory.toml` cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// `trajectory.toml` is not TOML of the expected shape (unknown or missing key, wrong type).
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// The parser's message (line, column, key).
        message: String,
    },
    /// A value of `trajectory.toml` is wrong.
    #[error("{}: {field}: {message}", path.display())]
    Invalid {
        /// The file.
        path: std::path::PathBuf,
        /// The dotted key.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// One coordinate's fit quality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residuals {
    /// Root-mean-square residual (m).
    pub rms_m: f64,
    /// Largest absolute residual (m).
    pub max_m: f64,
    /// Coefficient of determination `1 − SS_res/SS_tot`: the share of the coordinate's variance
    /// over the frames that flexion explains (1 for a coordinate that does not vary).
    pub r_squared: f64,
}

/// The least-squares cubics of one run of contact points.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryFit {
    /// The device's form (`f32`), validated.
    pub trajectory: Trajectory,
    /// `[site][axis][power]`: sites in [`Site::ALL`] order, axes x, y, z, ascending powers of
    /// flexion in radians (m, m/rad, m/rad², m/rad³).
    pub coefficients_f64: [[[f64; 4]; 3]; 4],
    /// RMS residual per site and axis (m), same indexing.
    pub rms_m: [[f64; 3]; 4],
    /// Largest residual, R² and RMS per site and axis.
    pub residuals: [[Residuals; 3]; 4],
    /// Lowest and highest flexion of the frames (degrees, positive in flexion).
    pub flexion_range_deg: (f64, f64),
    /// Number of frames fitted.
    pub frames: usize,
}

/// The 12 coordinates evaluated on the host in `f64`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostPoints {
    /// The flexion evaluated (rad): the input, or the nearer range end if clamped.
    pub flexion_rad: f64,
    /// Whether the input was outside the range.
    pub clamped: bool,
    /// `[site][axis]` (m), sites in [`Site::ALL`] order.
    pub points_m: [[f64; 3]; 4],
}

/// Evaluates ascending-power cubics at `flexion_rad` clamped to `[lo, hi]`.
fn evaluate(coefficients: &[[[f64; 4]; 3]; 4], lo: f64, hi: f64, flexion_rad: f64) -> HostPoints {
    let (theta, clamped) = if flexion_rad < lo {
        (lo, true)
    } else if flexion_rad > hi {
        (hi, true)
    } else {
        (flexion_rad, false)
    };
    let points_m = coefficients
        .map(|site| site.map(|[c0, c1, c2, c3]| ((c3 * theta + c2) * theta + c1) * theta + c0));
    HostPoints {
        flexion_rad: theta,
        clamped,
        points_m,
    }
}

impl TrajectoryFit {
    /// The fitted cubics at `flexion_rad`, clamped to the fitted range, in `f64`.
    pub fn evaluate_m(&self, flexion_rad: f64) -> HostPoints {
        let (lo, hi) = self.flexion_range_deg;
        evaluate(
            &self.coefficients_f64,
            lo.to_radians(),
            hi.to_radians(),
            flexion_rad,
        )
    }
}

/// One coordinate's residuals in the report (mm).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AxisReport {
    /// RMS residual (mm).
    pub rms_mm: f64,
    /// Largest absolute residual (mm).
    pub max_residual_mm: f64,
    /// R² of the cubic.
    pub r_squared: f64,
}

/// One site's three coordinates in the report.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SiteReport {
    /// Anterior coordinate.
    pub x: AxisReport,
    /// Proximal coordinate.
    pub y: AxisReport,
    /// Lateral coordinate.
    pub z: AxisReport,
}

/// What `genu fit` prints: the range and every coordinate's residuals. The JSON keys are stable.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FitReport {
    /// Frames fitted.
    pub frames: usize,
    /// Lowest fitted flexion (deg).
    pub flexion_min_deg: f64,
    /// Highest fitted flexion (deg).
    pub flexion_max_deg: f64,
    /// Medial point, tibia frame.
    pub medial_tibia: SiteReport,
    /// Medial point, femur frame.
    pub medial_femur: SiteReport,
    /// Lateral point, tibia frame.
    pub lateral_tibia: SiteReport,
    /// Lateral point, femur frame.
    pub lateral_femur: SiteReport,
}

impl TrajectoryFit {
    /// The residuals in millimetres and the range, for printing.
    pub fn report(&self) -> FitReport {
        let site = |s: usize| {
            let axis = |a: usize| {
                let r = self.residuals[s][a];
                AxisReport {
                    rms_mm: r.rms_m * 1e3,
                    max_residual_mm: r.max_m * 1e3,
                    r_squared: r.r_squared,
                }
            };
            SiteReport {
                x: axis(0),
                y: axis(1),
                z: axis(2),
            }
        };
        FitReport {
            frames: self.frames,
            flexion_min_deg: self.flexion_range_deg.0,
            flexion_max_deg: self.flexion_range_deg.1,
            medial_tibia: site(0),
            medial_femur: site(1),
            lateral_tibia: site(2),
            lateral_femur: site(3),
        }
    }
}

impl std::fmt::Display for FitReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} frames, flexion {:.1}..{:.1} deg; cubic residuals per coordinate:",
            self.frames, self.flexion_min_deg, self.flexion_max_deg
        )?;
        writeln!(
            f,
            "{:<14} {:>4} {:>8} {:>8} {:>7}",
            "site", "axis", "RMS mm", "max mm", "R²"
        )?;
        for (name, site) in [
            ("medial tibia", &self.medial_tibia),
            ("medial femur", &self.medial_femur),
            ("lateral tibia", &self.lateral_tibia),
            ("lateral femur", &self.lateral_femur),
        ] {
            for (axis, r) in [("x", site.x), ("y", site.y), ("z", site.z)] {
                writeln!(
                    f,
                    "{name:<14} {axis:>4} {:>8.3} {:>8.3} {:>7.3}",
                    r.rms_mm, r.max_residual_mm, r.r_squared
                )?;
            }
        }
        Ok(())
    }
}

/// The coordinate of `site`/`axis` of one frame (m).
fn coordinate(frame: &FrameContact, site: Site, axis: usize) -> f64 {
    let point = match site {
        Site::MedialTibia => frame.medial.tibia_m,
        Site::MedialFemur => frame.medial.femur_m,
        Site::LateralTibia => frame.lateral.tibia_m,
        Site::LateralFemur => frame.lateral.femur_m,
    };
    point[axis]
}

/// Builds the device trajectory from `f64` coefficients and a range in radians, and validates it.
pub(crate) fn device_trajectory(
    coefficients: &[[[f64; 4]; 3]; 4],
    lo_rad: f64,
    hi_rad: f64,
) -> Result<Trajectory, FitError> {
    let mut trajectory = Trajectory {
        flexion_min_rad: lo_rad as f32,
        flexion_max_rad: hi_rad as f32,
        ..Trajectory::default()
    };
    for (s, site) in Site::ALL.into_iter().enumerate() {
        let c = |a: usize| {
            let [c0, c1, c2, c3] = coefficients[s][a];
            Cubic::new(c0 as f32, c1 as f32, c2 as f32, c3 as f32)
        };
        *trajectory.path_mut(site) = PointPath {
            x: c(0),
            y: c(1),
            z: c(2),
        };
    }
    trajectory.validate().map_err(FitError::Rejected)?;
    Ok(trajectory)
}

/// Fits the 12 least-squares cubics of flexion to per-frame contact points.
///
/// Needs at least [`MIN_POSTURES`] frames with distinct flexion; the fitted range is the frames'
/// flexion range. The design matrix `[1, θ, θ², θ³]` is solved by SVD in `f64` (the Vandermonde
/// matrix of a 0–1 rad range is ill-conditioned for normal equations, not for SVD).
pub fn fit(frames: &[FrameContact]) -> Result<TrajectoryFit, FitError> {
    if frames.len() < MIN_POSTURES {
        return Err(FitError::TooFewFrames {
            frames: frames.len(),
        });
    }
    for f in frames {
        let finite = f.flexion_deg.is_finite()
            && Site::ALL
                .iter()
                .all(|&s| (0..3).all(|a| coordinate(f, s, a).is_finite()));
        if !finite {
            return Err(FitError::NonFinite {
                label: f.label.clone(),
            });
        }
    }
    let theta: Vec<f64> = frames.iter().map(|f| f.flexion_deg.to_radians()).collect();
    let mut sorted = theta.clone();
    sorted.sort_by(f64::total_cmp);
    let distinct = 1 + sorted
        .windows(2)
        .filter(|w| w[1] - w[0] > SAME_FLEXION_RAD)
        .count();
    if distinct < MIN_POSTURES {
        return Err(FitError::TooFewPostures {
            distinct,
            frames: frames.len(),
        });
    }
    let (lo_rad, hi_rad) = (sorted[0], sorted[sorted.len() - 1]);

    let n = frames.len();
    let design = DMatrix::from_fn(n, 4, |i, k| theta[i].powi(k as i32));
    let svd = design.clone().svd(true, true);
    let mut coefficients_f64 = [[[0.0; 4]; 3]; 4];
    let unit = Residuals {
        rms_m: 0.0,
        max_m: 0.0,
        r_squared: 1.0,
    };
    let mut residuals = [[unit; 3]; 4];
    for (s, site) in Site::ALL.into_iter().enumerate() {
        for a in 0..Axis::ALL.len() {
            let y = DVector::from_iterator(n, frames.iter().map(|f| coordinate(f, site, a)));
            // 4 distinct abscissae make the design matrix full rank, so the solve succeeds.
            let c = svd.solve(&y, 1e-14).map_err(|_| FitError::TooFewPostures {
                distinct,
                frames: n,
            })?;
            let coeffs = [c[0], c[1], c[2], c[3]];
            let r = &design * &c - &y;
            let mean = y.mean();
            let ss_res = r.norm_squared();
            let ss_tot: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
            residuals[s][a] = Residuals {
                rms_m: (ss_res / n as f64).sqrt(),
                max_m: r.amax(),
                r_squared: if ss_tot > 0.0 {
                    1.0 - ss_res / ss_tot
                } else {
                    1.0
                },
            };
            coefficients_f64[s][a] = coeffs;
        }
    }
    let trajectory = device_trajectory(&coefficients_f64, lo_rad, hi_rad)?;
    Ok(TrajectoryFit {
        trajectory,
        coefficients_f64,
        rms_m: residuals.map(|site| site.map(|r| r.rms_m)),
        residuals,
        flexion_range_deg: (lo_rad.to_degrees(), hi_rad.to_degrees()),
        frames: n,
    })
}

#[cfg(test)]
mod tests;
