//! The musculoskeletal model, the third wing: a lower limb in natural coordinates (Dumas & Chèze
//! 2007) driven by the trial's markers and force plates, with the knee on a contact-point
//! trajectory, to the medial and lateral knee contact forces and their agreement with the
//! implant. The model itself is in the modules below; [`muscle`] puts gait2392's
//! musculotendon units on its segments and [`leg`] on a subject; [`stance`] finds a leg's
//! stance and plate; [`forces`] runs the trial's inverse dynamics and the static optimisation
//! ([`static_opt`]) of every stance frame; [`gait`] and [`validate`] turn forces into curves
//! over stance and compare them with the implant's.
//!
//! # Tour
//! - [`segment`]: a segment's natural coordinates [`Q`], its [`SegmentParameters`] (length and
//!   the three angles), the matrix `B` between the segment coordinate system (SCS) and the
//!   natural basis, the SCS as a frame, and the 6 rigid-body constraints `Φ_r` with their
//!   Jacobian `K_r`.
//! - [`interpolation`]: the interpolation matrices `N(n)` (points) and `N_dir(n)` (directions),
//!   and the natural coordinates `n` of a point from its global position or from its SCS
//!   coordinates.
//! - [`inertia`]: mass, centre of mass and inertia tensor ([`InertialParameters`]) into the
//!   generalised mass matrix `G` and the generalised weight vector `P`.
//! - [`segment_inertia`]: the scaled segment inertial parameters of Dumas, Chèze & Verriest
//!   (2007) for pelvis, thigh, shank and foot.
//! - [`derivatives`]: consistent `Q̇`, `Q̈` over a trial (zero-lag filter, central differences,
//!   projection on the constraint null space).
//! - [`external`]: external wrenches (the ground reaction at the centre of pressure with its free
//!   moment) as generalised forces on a segment's natural coordinates.
//! - [`orthosis`]: an unloader (valgus) knee brace (`brace.toml`) as three-point-bending strap
//!   and pad forces on the thigh and the shank, for the inverse dynamics and the static
//!   optimisation.
//! - [`joint_centre`]: joint centres and axes from markers alone (cluster poses, SCoRE, SARA,
//!   the Harrington hip regression, malleoli and epicondyle midpoints).
//! - [`newton_euler`]: classical inverse dynamics from the ground up and the knee's external
//!   moments (KAM, KFM, rotation) in the tibia frame.
//! - [`joint`]: kinematic constraints between segments (spherical hip, universal ankle, the
//!   knee's contact-point superimposition and sphere-on-plane mechanism), with Jacobians and
//!   Hessian terms.
//! - [`model`]: the one-leg multibody model (pelvis, thigh, shank, foot) built from a
//!   reference pose: `Φ = [Φ_k; Φ_r]`, `K`, marker residuals.
//! - [`mko`]: multibody kinematic optimisation, frame by frame (Newton on the KKT system, with
//!   the contact points iterated on flexion).
//! - [`angles`]: hip, knee and ankle angles (Z-X-Y) of a solved configuration;
//!   [`opensim_coordinates`]: the same leg as gait2392's coordinates (names, units, signs).
//! - [`knee_choice`]: the knee joints a run chooses by name; [`body_mass`]: the subject's mass
//!   a run believes, and its plausible range.
//! - [`from_markers`]: path (a), a leg's reference pose from a movement trial's markers alone;
//!   [`marker_set`]: which labels play which role (`markers.toml`, the built-in sets, subject
//!   prefixes and fallbacks).
//! - [`reference`](mod@reference): a leg's segments and markers in one reference configuration, the common
//!   output of the two personalisation paths (markers alone, or an OpenSim model).
//! - [`from_osim`]: path (b), a leg's reference pose from an OpenSim model and its marker set;
//!   [`marker_placement`]: its markers moved to a static trial (OpenSim's MarkerPlacer);
//!   [`osim_leg`]: a subject's model (or a generic one and a ScaleTool set-up) matched to a
//!   trial's markers, for the kinematics and dynamics of an OpenSim-format trial.
//! - [`muscle`]: gait2392's musculotendon units on the segments (lengths, generalised lever
//!   arms); [`leg`]: the units of one leg on a subject, posed at a knee flexion.
//! - [`stance`]: the stance phase and force plate of a leg, from the centre of pressure and the
//!   foot markers.
//! - [`forces`]: a trial's knee loads (kinematics, consistent derivatives, the stance plate's
//!   ground reaction, Newton–Euler up to the knee) and contact forces (the static optimisation
//!   of every stance frame with the gait2392 muscles; [`static_opt`]: per frame, with Lagrange
//!   multipliers, clarabel).
//! - [`regression`]: the group analysis's multiple linear regression (OLS, standard errors,
//!   Student-t p-values, adjusted R², VIF); [`study`]: a list of trials (`trials.toml`) into
//!   the outcome table (peaks, impulses, medial ratio, KAM/KFM, contact points at the peaks)
//!   and the thesis's regression per activity.
//! - [`gait`]: curves over 0–100 % stance, pk1/pk2 and impulses; [`validate`]: RMSE (N, BW), R²
//!   and peak errors between a predicted and a measured curve.
//!
//! Methods work on one segment; the free functions of the same name work on a whole model.
//!
//! # Conventions
//! - **Natural coordinates** of segment `i`: `Q_i = (u, r_P, r_D, w) ∈ R¹²`, in the global (lab)
//!   frame. `u` and `w` are unit vectors (dimensionless), `r_P` and `r_D` the proximal and distal
//!   endpoints in metres, and `v = r_P − r_D` points from the distal to the proximal endpoint.
//! - **Model**: a model is a slice of segments; its coordinates are the concatenation
//!   `Q = (Q_1, …, Q_s) ∈ R^{12 s}` (segment `i` at rows `12 i .. 12 i + 12`), its rigid-body
//!   constraints stack 6 rows per segment in the same order, and its matrices are block diagonal.
//! - **SCS**: origin `r_P`, `X = u`, `Z = (u × v)/|u × v|`, `Y = Z × X` (right-handed). With `u`
//!   anterior and `v` proximal this is X anterior, Y proximal, Z to the right (lateral for a
//!   right limb), as in the ISB recommendations.
//! - **Natural coordinates of a point** `n = (n1, n2, n3)`: `r = r_P + n1 u + n2 v + n3 w`, so
//!   `n1` and `n3` are in metres and `n2` is a fraction of `v` (dimensionless).
//! - SI units throughout (m, kg, s, rad); gravity is an input vector in the lab frame.

pub mod angles;
pub mod body_mass;
pub mod derivatives;
pub mod external;
pub mod forces;
pub mod from_markers;
pub mod from_osim;
pub mod gait;
pub mod inertia;
pub mod interpolation;
pub mod joint;
pub mod joint_centre;
pub mod knee_choice;
pub mod leg;
pub mod marker_placement;
pub mod marker_set;
pub mod mko;
pub mod model;
pub mod muscle;
pub mod newton_euler;
pub mod opensim_coordinates;
pub mod orthosis;
pub mod osim_leg;
pub mod reference;
pub mod regression;
pub mod segment;
pub mod segment_inertia;
pub mod stance;
pub mod static_opt;
pub mod study;
pub mod validate;

#[cfg(test)]
mod test_support;

pub use inertia::InertialParameters;
pub use segment::{Q, SegmentParameters};

use nalgebra::{Matrix4, SMatrix};

/// Errors of the natural-coordinates model: inconsistent parameters or degenerate coordinates.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MskError {
    /// A segment length is not a positive finite number.
    #[error("segment length {length_m} m is not a positive finite number")]
    BadLength {
        /// The offending length.
        length_m: f64,
    },
    /// A segment angle is outside the open interval (0, π).
    #[error("segment angle {name} = {value_rad} rad is not in (0, π)")]
    BadAngle {
        /// `alpha`, `beta` or `gamma`.
        name: &'static str,
        /// The offending value.
        value_rad: f64,
    },
    /// No three non-coplanar vectors `u`, `v`, `w` have these angles between them.
    #[error(
        "segment angles alpha = {alpha_rad}, beta = {beta_rad}, gamma = {gamma_rad} rad make u, v, w coplanar"
    )]
    CoplanarAngles {
        /// ∠(v, w).
        alpha_rad: f64,
        /// ∠(u, w).
        beta_rad: f64,
        /// ∠(u, v).
        gamma_rad: f64,
    },
    /// The natural coordinates cannot define a segment (non-finite, zero or parallel vectors).
    #[error("degenerate natural coordinates: {reason}")]
    DegenerateQ {
        /// What is wrong, e.g. "u and v are parallel".
        reason: &'static str,
    },
    /// An error in one frame of a time series.
    #[error("frame {frame}: {source}")]
    AtFrame {
        /// 0-based frame index.
        frame: usize,
        /// What was wrong in that frame.
        source: Box<MskError>,
    },
    /// A mean over frames found no frame with finite values.
    #[error("no frame with finite values to average over ({frames} frames given)")]
    NoFiniteFrame {
        /// Number of frames given.
        frames: usize,
    },
    /// Two inputs that must describe the same frames or segments differ in length.
    #[error("length mismatch: {what} has {found} entries, expected {expected}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The length implied by the other inputs.
        expected: usize,
    },
    /// A segment index beyond the model.
    #[error("segment {index} does not exist: the model has {segments} segments")]
    NoSuchSegment {
        /// The requested 0-based index.
        index: usize,
        /// Number of segments in the model.
        segments: usize,
    },
    /// Inertial parameters that no rigid body can have.
    #[error("inertial parameters: {reason}")]
    BadInertia {
        /// What is wrong, e.g. "inertia tensor violates the triangle inequality".
        reason: &'static str,
    },
}

/// `m ⊗ E₃`: each entry of the 4×4 matrix `m` times the 3×3 identity.
///
/// Every matrix of a segment acts on `(u, r_P, r_D, w)` the same way on x, y and z, so the
/// 12×12 matrices are Kronecker products of a 4×4 matrix on the four vectors with `E₃`.
pub(crate) fn kron_e3(m: &Matrix4<f64>) -> SMatrix<f64, 12, 12> {
    let mut out = SMatrix::<f64, 12, 12>::zeros();
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..3 {
                out[(3 * i + k, 3 * j + k)] = m[(i, j)];
            }
        }
    }
    out
}

/// `aᵀ ⊗ E₃` for a row `a` of 4 weights on `(u, r_P, r_D, w)`: the 3×12 interpolation form.
pub(crate) fn row_kron_e3(a: [f64; 4]) -> SMatrix<f64, 3, 12> {
    let mut out = SMatrix::<f64, 3, 12>::zeros();
    for (j, aj) in a.iter().enumerate() {
        for k in 0..3 {
            out[(k, 3 * j + k)] = *aj;
        }
    }
    out
}
