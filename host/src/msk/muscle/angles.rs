//! The joint angles gait2392's path points depend on, from the natural coordinates.
//!
//! # Definition
//! For a parent segment `p` and a child `c` with SCS rotations `R_p`, `R_c` (from
//! [`Q::frame`]), the relative rotation `R = R_pᵀ R_c` is decomposed Z-X-Y (`Rz(θ) Rx(·) Ry(·)`)
//! and the first angle is `θ = atan2(−R₀₁, R₁₁) = atan2(−X_p·Y_c, Y_p·Y_c)`: the rotation about
//! the parent's Z axis (to the right). This is OpenSim's sign for both gait2392 coordinates used
//! here, on both legs (their axis is the body's +Z):
//! - `hip_flexion_*` = θ(pelvis → thigh), positive in flexion;
//! - `knee_angle_*` = θ(thigh → shank), negative in flexion.
//!
//! # Gradient
//! `∂θ/∂Q` (on the 24 coordinates of the two segments) is taken by central differences with a
//! step of 1e-6 on each coordinate: θ is smooth in `Q` with O(1) second derivatives for segments
//! of tenths of a metre, so the truncation error is O(1e-12) and the rounding O(1e-10) rad per
//! unit of `Q`, far below the 1e-6 m tolerance on moment arms.

use nalgebra::{SVector, Vector3};

use super::{COORDINATES, MuscleError, SEGMENTS};
use crate::Side;
use crate::msk::{MskError, Q};

/// Step of the central differences of the gradient (module docs).
const GRADIENT_STEP: f64 = 1e-6;

/// A joint coordinate a path point can depend on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointAngle {
    /// Hip flexion (rad, positive in flexion): pelvis → thigh.
    HipFlexion,
    /// Knee angle (rad, OpenSim's sign: negative in flexion): thigh → shank.
    Knee,
}

impl JointAngle {
    /// The angle for an OpenSim coordinate name (`hip_flexion_r`, `knee_angle_l`, …).
    pub fn from_coordinate(name: &str) -> Option<Self> {
        let base = Side::BOTH
            .iter()
            .find_map(|side| name.strip_suffix(side.osim_suffix()))?;
        match base {
            "hip_flexion" => Some(Self::HipFlexion),
            "knee_angle" => Some(Self::Knee),
            _ => None,
        }
    }

    /// (parent, child) segment indices.
    pub fn segments(self) -> (usize, usize) {
        match self {
            Self::HipFlexion => (0, 1),
            Self::Knee => (1, 2),
        }
    }
}

/// The angle (rad) of `child` relative to `parent` about the parent's Z (module docs).
pub fn angle_rad(parent: &Q, child: &Q) -> Result<f64, MskError> {
    let rp = parent.frame()?.rotation.to_rotation_matrix();
    let rc = child.frame()?.rotation.to_rotation_matrix();
    let (xp, yp): (Vector3<f64>, Vector3<f64>) =
        (rp.matrix().column(0).into(), rp.matrix().column(1).into());
    let yc: Vector3<f64> = rc.matrix().column(1).into();
    Ok((-xp.dot(&yc)).atan2(yp.dot(&yc)))
}

/// Both angles at one pose, with their gradients on the 48 model coordinates when asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct JointAngles {
    values_rad: [f64; 2],
    gradients: Option<[SVector<f64, COORDINATES>; 2]>,
}

impl JointAngles {
    /// The angles at `q`; with `gradients`, also `∂θ/∂Q` (module docs).
    pub fn new(q: &[Q; SEGMENTS], gradients: bool) -> Result<Self, MuscleError> {
        let which = [JointAngle::HipFlexion, JointAngle::Knee];
        let mut values_rad = [0.0; 2];
        for (v, a) in values_rad.iter_mut().zip(which) {
            let (p, c) = a.segments();
            *v = angle_rad(&q[p], &q[c])?;
        }
        let gradients = if gradients {
            let mut g = [SVector::<f64, COORDINATES>::zeros(); 2];
            for (gi, a) in g.iter_mut().zip(which) {
                *gi = gradient(q, a)?;
            }
            Some(g)
        } else {
            None
        };
        Ok(Self {
            values_rad,
            gradients,
        })
    }

    /// The value (rad).
    pub fn value_rad(&self, angle: JointAngle) -> f64 {
        self.values_rad[index(angle)]
    }

    /// `∂θ/∂Q` on the 48 coordinates, when computed.
    pub fn gradient(&self, angle: JointAngle) -> Option<&SVector<f64, COORDINATES>> {
        self.gradients.as_ref().map(|g| &g[index(angle)])
    }
}

fn index(angle: JointAngle) -> usize {
    match angle {
        JointAngle::HipFlexion => 0,
        JointAngle::Knee => 1,
    }
}

fn gradient(q: &[Q; SEGMENTS], angle: JointAngle) -> Result<SVector<f64, COORDINATES>, MskError> {
    let (p, c) = angle.segments();
    let mut g = SVector::<f64, COORDINATES>::zeros();
    for (seg, other, child_side) in [(p, c, false), (c, p, true)] {
        for k in 0..12 {
            let mut plus = q[seg];
            let mut minus = q[seg];
            plus.0[k] += GRADIENT_STEP;
            minus.0[k] -= GRADIENT_STEP;
            let (hi, lo) = if child_side {
                (angle_rad(&q[other], &plus)?, angle_rad(&q[other], &minus)?)
            } else {
                (angle_rad(&plus, &q[other])?, angle_rad(&minus, &q[other])?)
            };
            g[12 * seg + k] = (hi - lo) / (2.0 * GRADIENT_STEP);
        }
    }
    Ok(g)
}
