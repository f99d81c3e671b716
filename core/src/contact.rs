//! Tibiofemoral contact-point trajectories: where the medial and lateral contacts are, as cubics of
//! knee flexion, evaluated every sample on the device.
//!
//! # Tour
//! - [`Cubic`]: one coordinate, `c0 + c1 θ + c2 θ² + c3 θ³`, evaluated by Horner.
//! - [`Trajectory`]: the 12 cubics (4 points × x, y, z) and the flexion range they were fitted on.
//!   [`Trajectory::evaluate`] gives [`ContactPoints`] (positions and d/dθ);
//!   [`Trajectory::validate`] is the gate the device configuration loader calls before accepting
//!   one.
//! - [`Trajectory::to_bytes`] / [`Trajectory::from_bytes`]: the versioned little-endian encoding
//!   that goes into the device configuration (layout in the `bytes` module source).
//! - [`LCP`]: the generic trajectory for subjects without imaging (Nisell 1985 + Delp 1990).
//!
//! The host fits subject-specific trajectories (least-squares cubics through the contact points
//! of several postures); the sphere-on-plane (SPP) trajectory is also solved there.
//!
//! # Conventions
//! - **Flexion** `θ` (radians) is the first angle of the ZXY (Grood & Suntay / ISB joint
//!   coordinate system) decomposition of the femur→tibia rotation `R = R_femurᵀ R_tibia`, about
//!   the femoral Z axis, signed so that **flexion is positive** and hyperextension negative. (The
//!   Dumas toolbox and OpenSim's `knee_angle_r` use the opposite sign: `θ = −knee_angle`.)
//! - **Tibia frame**: X anterior, Y proximal, Z lateral for a right knee, origin at the centre of
//!   the plateau region (the generic model: the Delp 1990 tibia origin).
//! - **Femur frame**: same axis names (X anterior, Y proximal, Z lateral), origin at the knee
//!   (mid-point of the condyle centres for fitted trajectories; for [`LCP`], the point that
//!   coincides with the tibia origin at full extension).
//! - Tibial points are in the tibia frame and femoral points in the femur frame, in metres.
//!   Medial points have `z < 0`, lateral points `z > 0`.
//! - **Left knees** use the same frames mirrored through the sagittal (XY) plane, so that Z is
//!   lateral there too: the host reflects a left leg's data (`z → −z`) before it computes frames
//!   and flexion, and the same trajectory applies unchanged. A caller that keeps one right-handed
//!   frame for both sides (Z to the subject's right, hence medial on a left knee) uses
//!   [`Trajectory::mirrored`], which negates every z cubic; flexion is unchanged by the mirror.
//!
//! # Outcomes
//! Nothing here panics or allocates. [`Trajectory::evaluate`] clamps flexion to the fitted range
//! (no cubic extrapolation) and says so with [`ContactPoints::clamped`]; a NaN or infinite
//! flexion is an [`ContactError::NonFiniteFlexion`] error rather than NaN contact points.

mod bytes;
mod cubic;
mod generic;

pub use bytes::{BytesError, ENCODED_LEN, FORMAT_VERSION};
pub use cubic::Cubic;
pub use generic::LCP;

use core::f32::consts::PI;
use core::fmt;

/// Degrees to radians, for the limits below.
const RAD_PER_DEG: f32 = PI / 180.0;

/// The lowest flexion a trajectory's range may start at: −30° (deep hyperextension is not a
/// posture anyone fits contact points in).
pub const FLEXION_SPAN_MIN_RAD: f32 = -30.0 * RAD_PER_DEG;
/// The highest flexion a trajectory's range may end at: 150° (beyond full passive flexion).
pub const FLEXION_SPAN_MAX_RAD: f32 = 150.0 * RAD_PER_DEG;
/// The narrowest fitted range accepted: 1°. Besides rejecting nonsense fits, this bounds the
/// derivatives: a cubic within ±0.2 m over a range of width `w` has `|dp/dθ| ≤ 2·9·0.2/w`
/// (Markov's inequality), about 206 m/rad here, so a valid trajectory evaluates to finite values.
pub const FLEXION_RANGE_MIN_WIDTH_RAD: f32 = RAD_PER_DEG;
/// The largest `|coordinate|` accepted anywhere in the fitted range: 0.2 m (a knee is a few
/// centimetres across; anything this far from the frame origin is a unit or frame mistake).
pub const COORDINATE_LIMIT_M: f32 = 0.2;

/// One of the four contact points a trajectory describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Site {
    /// Medial contact point, in the tibia frame.
    MedialTibia,
    /// Medial contact point, in the femur frame.
    MedialFemur,
    /// Lateral contact point, in the tibia frame.
    LateralTibia,
    /// Lateral contact point, in the femur frame.
    LateralFemur,
}

impl Site {
    /// All four, in storage (and encoding) order.
    pub const ALL: [Site; 4] = [
        Site::MedialTibia,
        Site::MedialFemur,
        Site::LateralTibia,
        Site::LateralFemur,
    ];
}

impl fmt::Display for Site {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Site::MedialTibia => "medial tibial point",
            Site::MedialFemur => "medial femoral point",
            Site::LateralTibia => "lateral tibial point",
            Site::LateralFemur => "lateral femoral point",
        })
    }
}

/// A coordinate axis of the tibia or femur frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Anterior.
    X,
    /// Proximal.
    Y,
    /// Lateral (right knee).
    Z,
}

impl Axis {
    /// All three, in storage order.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        })
    }
}

/// Why a trajectory was rejected or could not be evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ContactError {
    /// The flexion given to [`Trajectory::evaluate`] was NaN or infinite.
    NonFiniteFlexion,
    /// Evaluating produced a NaN or infinite coordinate; only possible for a trajectory that
    /// [`Trajectory::validate`] would reject.
    NonFiniteResult,
    /// A coefficient is NaN or infinite.
    NonFiniteCoefficient {
        /// Which point.
        site: Site,
        /// Which coordinate.
        axis: Axis,
        /// Which power of flexion (0..=3).
        power: u8,
    },
    /// An end of the fitted flexion range is NaN or infinite.
    NonFiniteRange,
    /// The fitted range is empty: `flexion_min_rad >= flexion_max_rad`.
    EmptyRange,
    /// The fitted range is narrower than [`FLEXION_RANGE_MIN_WIDTH_RAD`].
    RangeTooNarrow,
    /// The fitted range leaves [`FLEXION_SPAN_MIN_RAD`]..=[`FLEXION_SPAN_MAX_RAD`].
    RangeOutsideSpan,
    /// A coordinate leaves ±[`COORDINATE_LIMIT_M`] somewhere in the fitted range.
    PointOutsideBox {
        /// Which point.
        site: Site,
        /// Which coordinate.
        axis: Axis,
    },
}

impl fmt::Display for ContactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ContactError::NonFiniteFlexion => f.write_str("flexion is NaN or infinite"),
            ContactError::NonFiniteResult => {
                f.write_str("the trajectory evaluated to a NaN or infinite coordinate")
            }
            ContactError::NonFiniteCoefficient { site, axis, power } => write!(
                f,
                "{site} {axis}: coefficient of flexion^{power} is NaN or infinite"
            ),
            ContactError::NonFiniteRange => f.write_str("flexion range end is NaN or infinite"),
            ContactError::EmptyRange => {
                f.write_str("flexion range is empty (minimum not below maximum)")
            }
            ContactError::RangeTooNarrow => f.write_str("flexion range is narrower than 1°"),
            ContactError::RangeOutsideSpan => {
                f.write_str("flexion range leaves the accepted span −30°..150°")
            }
            ContactError::PointOutsideBox { site, axis } => write!(
                f,
                "{site} {axis}: coordinate exceeds ±0.2 m within the flexion range"
            ),
        }
    }
}

impl core::error::Error for ContactError {}

/// The path of one contact point: a cubic per coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointPath {
    /// Anterior coordinate (m).
    pub x: Cubic,
    /// Proximal coordinate (m).
    pub y: Cubic,
    /// Lateral coordinate (m; right knee).
    pub z: Cubic,
}

impl PointPath {
    /// A point that does not move with flexion.
    pub const fn fixed(position_m: [f32; 3]) -> Self {
        let [x, y, z] = position_m;
        Self {
            x: Cubic::constant(x),
            y: Cubic::constant(y),
            z: Cubic::constant(z),
        }
    }

    /// The cubics in x, y, z order.
    pub const fn cubics(&self) -> [&Cubic; 3] {
        [&self.x, &self.y, &self.z]
    }

    /// Position and derivative at `flexion_rad`, without clamping.
    pub fn sample(&self, flexion_rad: f32) -> PointSample {
        PointSample {
            position_m: self.cubics().map(|c| c.value(flexion_rad)),
            derivative_m_per_rad: self.cubics().map(|c| c.derivative(flexion_rad)),
        }
    }

    fn mirrored(&self) -> Self {
        Self {
            x: self.x,
            y: self.y,
            z: self.z.negated(),
        }
    }
}

/// Position of one contact point and its derivative with respect to flexion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointSample {
    /// `[x, y, z]` in the point's bone frame, in metres.
    pub position_m: [f32; 3],
    /// `d/dθ` of the position, in metres per radian of flexion. Zero when the flexion was
    /// clamped: the evaluated (clamped) trajectory is constant outside its range.
    pub derivative_m_per_rad: [f32; 3],
}

impl PointSample {
    fn is_finite(&self) -> bool {
        self.position_m
            .iter()
            .chain(&self.derivative_m_per_rad)
            .all(|v| v.is_finite())
    }
}

/// The four contact points at one flexion angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactPoints {
    /// The flexion actually evaluated (rad): the input, or the nearer range end if clamped.
    pub flexion_rad: f32,
    /// Whether the input flexion was outside the fitted range and was clamped to it.
    pub clamped: bool,
    /// Medial point in the tibia frame.
    pub medial_tibia: PointSample,
    /// Medial point in the femur frame.
    pub medial_femur: PointSample,
    /// Lateral point in the tibia frame.
    pub lateral_tibia: PointSample,
    /// Lateral point in the femur frame.
    pub lateral_femur: PointSample,
}

impl ContactPoints {
    /// The sample of one site.
    pub const fn get(&self, site: Site) -> &PointSample {
        match site {
            Site::MedialTibia => &self.medial_tibia,
            Site::MedialFemur => &self.medial_femur,
            Site::LateralTibia => &self.lateral_tibia,
            Site::LateralFemur => &self.lateral_femur,
        }
    }
}

/// Medial and lateral tibiofemoral contact points as cubics of flexion, in the tibia and femur
/// frames (conventions in the [module docs](self)).
///
/// Fields are public so that the host can build one from a fit and the device can decode one;
/// an instance is only trusted after [`Trajectory::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Trajectory {
    /// Medial point in the tibia frame.
    pub medial_tibia: PointPath,
    /// Medial point in the femur frame.
    pub medial_femur: PointPath,
    /// Lateral point in the tibia frame.
    pub lateral_tibia: PointPath,
    /// Lateral point in the femur frame.
    pub lateral_femur: PointPath,
    /// Lowest flexion of the fit (rad); evaluation clamps below it.
    pub flexion_min_rad: f32,
    /// Highest flexion of the fit (rad); evaluation clamps above it.
    pub flexion_max_rad: f32,
}

impl Trajectory {
    /// The path of one site.
    pub const fn path(&self, site: Site) -> &PointPath {
        match site {
            Site::MedialTibia => &self.medial_tibia,
            Site::MedialFemur => &self.medial_femur,
            Site::LateralTibia => &self.lateral_tibia,
            Site::LateralFemur => &self.lateral_femur,
        }
    }

    /// The path of one site, mutably.
    pub const fn path_mut(&mut self, site: Site) -> &mut PointPath {
        match site {
            Site::MedialTibia => &mut self.medial_tibia,
            Site::MedialFemur => &mut self.medial_femur,
            Site::LateralTibia => &mut self.lateral_tibia,
            Site::LateralFemur => &mut self.lateral_femur,
        }
    }

    /// `flexion_rad` clamped to the fitted range, and whether it was outside it (NaN passes
    /// through unclamped). [`evaluate`](Self::evaluate) evaluates the points there.
    pub fn clamp_flexion(&self, flexion_rad: f32) -> (f32, bool) {
        // Not f32::clamp, which panics on an inverted or NaN range.
        if flexion_rad < self.flexion_min_rad {
            (self.flexion_min_rad, true)
        } else if flexion_rad > self.flexion_max_rad {
            (self.flexion_max_rad, true)
        } else {
            (flexion_rad, false)
        }
    }

    /// The contact points at `flexion_rad`, clamped to the fitted range.
    ///
    /// Outside `[flexion_min_rad, flexion_max_rad]` the points are those at the nearer end,
    /// `clamped` is set and the derivatives are zero. At the range ends exactly, nothing is
    /// clamped. A NaN or infinite flexion is [`ContactError::NonFiniteFlexion`];
    /// [`ContactError::NonFiniteResult`] only arises for a trajectory that fails
    /// [`Trajectory::validate`], so every `Ok` value is finite.
    pub fn evaluate(&self, flexion_rad: f32) -> Result<ContactPoints, ContactError> {
        if !flexion_rad.is_finite() {
            return Err(ContactError::NonFiniteFlexion);
        }
        let (theta, clamped) = self.clamp_flexion(flexion_rad);
        let sample = |path: &PointPath| {
            let mut s = path.sample(theta);
            if clamped {
                s.derivative_m_per_rad = [0.0; 3];
            }
            s
        };
        let points = ContactPoints {
            flexion_rad: theta,
            clamped,
            medial_tibia: sample(&self.medial_tibia),
            medial_femur: sample(&self.medial_femur),
            lateral_tibia: sample(&self.lateral_tibia),
            lateral_femur: sample(&self.lateral_femur),
        };
        if theta.is_finite() && Site::ALL.iter().all(|&s| points.get(s).is_finite()) {
            Ok(points)
        } else {
            Err(ContactError::NonFiniteResult)
        }
    }

    /// Checks that the trajectory is one the device may use: finite coefficients, a finite range
    /// `min < max` at least [`FLEXION_RANGE_MIN_WIDTH_RAD`] wide within
    /// [`FLEXION_SPAN_MIN_RAD`]..=[`FLEXION_SPAN_MAX_RAD`], and every coordinate within
    /// ±[`COORDINATE_LIMIT_M`] over the whole range (checked exactly, at the range ends and the
    /// cubics' stationary points). The first problem found is returned.
    pub fn validate(&self) -> Result<(), ContactError> {
        for site in Site::ALL {
            for (axis, cubic) in Axis::ALL.into_iter().zip(self.path(site).cubics()) {
                if let Some(power) = cubic.coefficients.iter().position(|c| !c.is_finite()) {
                    return Err(ContactError::NonFiniteCoefficient {
                        site,
                        axis,
                        power: power as u8,
                    });
                }
            }
        }
        let (lo, hi) = (self.flexion_min_rad, self.flexion_max_rad);
        if !lo.is_finite() || !hi.is_finite() {
            return Err(ContactError::NonFiniteRange);
        }
        if lo >= hi {
            return Err(ContactError::EmptyRange);
        }
        if lo < FLEXION_SPAN_MIN_RAD || hi > FLEXION_SPAN_MAX_RAD {
            return Err(ContactError::RangeOutsideSpan);
        }
        if hi - lo < FLEXION_RANGE_MIN_WIDTH_RAD {
            return Err(ContactError::RangeTooNarrow);
        }
        for site in Site::ALL {
            for (axis, cubic) in Axis::ALL.into_iter().zip(self.path(site).cubics()) {
                // A NaN maximum (overflow) is rejected too.
                let max_m = cubic.max_abs_on(lo, hi);
                if max_m.is_nan() || max_m > COORDINATE_LIMIT_M {
                    return Err(ContactError::PointOutsideBox { site, axis });
                }
            }
        }
        Ok(())
    }

    /// The trajectory reflected through the sagittal plane (every z cubic negated): a right
    /// knee's trajectory expressed for a left knee whose frames keep Z to the subject's right.
    /// Mirroring twice gives back the original exactly.
    pub fn mirrored(&self) -> Self {
        Self {
            medial_tibia: self.medial_tibia.mirrored(),
            medial_femur: self.medial_femur.mirrored(),
            lateral_tibia: self.lateral_tibia.mirrored(),
            lateral_femur: self.lateral_femur.mirrored(),
            ..*self
        }
    }
}

#[cfg(test)]
mod tests;
