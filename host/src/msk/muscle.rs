//! Musculotendon units of gait2392 (after Delp 1990) on genu's segments: their paths in natural
//! coordinates, lengths `ℓ(Q)` and generalised lever arms `L`.
//!
//! # Tour
//! - [`scaling`]: where each OpenSim body of the leg sits in a segment's SCS ([`BodyMap`]:
//!   rotation, anchor, per-axis scale) and the documented default scaling from segment lengths
//!   ([`BodyMaps::gait2392_default`]).
//! - [`angles`]: the hip flexion and knee angles that gait2392's conditional and moving path
//!   points depend on, from the natural coordinates, with their gradients.
//! - [`path`]: one unit's points (fixed, conditional, moving) and, for a pose, its active path,
//!   length and lever-arm column.
//! - [`MuscleSet`]: the units of one leg (43 for gait2392) read from a model.
//!
//! # Segments and coordinates
//! The model's segments are ordered as in [`crate::msk::reference`]: pelvis (0), thigh (1),
//! shank (2), foot (3); the coordinates are `Q = (Q_pelvis, Q_thigh, Q_shank, Q_foot) ∈ R⁴⁸`.
//!
//! # Lever arms
//! A path through points `r_1 … r_k` has length `ℓ = Σ |r_{j+1} − r_j|`. With `e_j` the unit
//! vector of piece `j` (from `r_j` to `r_{j+1}`), `∂ℓ/∂Q = Σ_j e_jᵀ (J_{j+1} − J_j)`, where
//! `J = ∂r/∂Q` of a point: `N(n)` on its segment's columns, plus, for a moving point, the term
//! `(∂r/∂θ) (∂θ/∂Q)` of its coordinate `θ`. The generalised lever arm of the unit is
//! `L = −(∂ℓ/∂Q)ᵀ = Σ_j (J_jᵀ e_j − J_{j+1}ᵀ e_j)`: each piece pulls its two ends toward each
//! other with equal and opposite unit forces, on the one or two segments it joins. A tension
//! `F ≥ 0` adds `L F` to the generalised forces, and its power is `−F ℓ̇` (a shortening muscle
//! does positive work). The moment arm about a joint coordinate `θ` is `−∂ℓ/∂θ`.

pub mod angles;
pub mod path;
pub mod scaling;

#[cfg(test)]
mod tests;

use nalgebra::DMatrix;

pub use angles::JointAngle;
pub use path::{MusclePoint, MusculotendonUnit, PointLocation};
pub use scaling::{BodyMap, BodyMaps, PelvisAnchor, SegmentLengths};

use crate::Side;
use crate::io::osim::Model;
use crate::msk::{MskError, Q, SegmentParameters};

/// Segments of the muscle model, in [`Q`] order.
pub const SEGMENTS: usize = 4;

/// Rows of a lever-arm column (`12 · SEGMENTS`).
pub const COORDINATES: usize = 12 * SEGMENTS;

/// Errors building or evaluating muscle paths. Each names the muscle (and the point).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MuscleError {
    /// A point is on a body that no segment map covers (it cannot be scaled).
    #[error(
        "muscle {muscle}, point {point}: body `{body}` has no segment map, so it cannot be scaled"
    )]
    UnmappedBody {
        /// The muscle.
        muscle: String,
        /// The path point.
        point: String,
        /// Its body.
        body: String,
    },
    /// A conditional or moving point depends on a coordinate genu does not compute.
    #[error(
        "muscle {muscle}, point {point}: coordinate `{coordinate}` is not supported (only hip flexion and knee angle)"
    )]
    UnsupportedCoordinate {
        /// The muscle.
        muscle: String,
        /// The path point.
        point: String,
        /// The coordinate's name.
        coordinate: String,
    },
    /// Fewer than two active points, or two consecutive active points at the same place.
    #[error("muscle {muscle}: {reason}")]
    DegeneratePath {
        /// The muscle.
        muscle: String,
        /// What is wrong.
        reason: String,
    },
    /// A body or joint the default scaling needs is missing from the model.
    #[error("the model has no {what} `{name}` needed to scale the muscles")]
    MissingModelPart {
        /// `body` or `joint`.
        what: &'static str,
        /// Its name.
        name: String,
    },
    /// A scale factor or anchor that is not finite and positive.
    #[error("bad scaling for body `{body}`: {reason}")]
    BadScaling {
        /// The body.
        body: String,
        /// What is wrong.
        reason: String,
    },
    /// Natural-coordinate error (degenerate `Q`, wrong number of segments).
    #[error(transparent)]
    Msk(#[from] MskError),
}

/// The musculotendon units of one leg on genu's segments.
#[derive(Debug, Clone)]
pub struct MuscleSet {
    /// The leg.
    pub side: Side,
    /// The units, in the model's order.
    pub units: Vec<MusculotendonUnit>,
}

impl MuscleSet {
    /// The units of `side` in `model`: every muscle with a point on one of the leg's bodies
    /// (`femur`, `tibia`, `talus`, `calcn`, `toes` with the side's suffix), its points placed in
    /// the segments by `maps` and turned into natural coordinates with the segments' `params`
    /// (pelvis, thigh, shank, foot). Muscles that touch no leg body (trunk muscles) are left out.
    /// Fails on the first unit that cannot be built ([`MuscleSet::from_osim_skipping`] goes on).
    pub fn from_osim(
        model: &Model,
        side: Side,
        maps: &BodyMaps,
        params: &[SegmentParameters; SEGMENTS],
    ) -> Result<Self, MuscleError> {
        let (set, skipped) = Self::from_osim_skipping(model, side, maps, params);
        match skipped.into_iter().next() {
            Some(e) => Err(e),
            None => Ok(set),
        }
    }

    /// As [`MuscleSet::from_osim`], but a unit that cannot be built (e.g. a point on a body
    /// without a segment map, which cannot be scaled) is left out and its error returned, in
    /// the model's order, so that the rest of the model can still be used.
    pub fn from_osim_skipping(
        model: &Model,
        side: Side,
        maps: &BodyMaps,
        params: &[SegmentParameters; SEGMENTS],
    ) -> (Self, Vec<MuscleError>) {
        let leg = scaling::leg_bodies(side);
        let mut units = Vec::new();
        let mut skipped = Vec::new();
        for m in model
            .muscles
            .iter()
            .filter(|m| m.path.iter().any(|p| leg.iter().any(|b| b == p.body())))
        {
            match MusculotendonUnit::from_osim(m, maps, params) {
                Ok(u) => units.push(u),
                Err(e) => skipped.push(e),
            }
        }
        (Self { side, units }, skipped)
    }

    /// Musculotendon lengths (m) at `q` (pelvis, thigh, shank, foot).
    pub fn lengths_m(&self, q: &[Q; SEGMENTS]) -> Result<Vec<f64>, MuscleError> {
        let angles = angles::JointAngles::new(q, false)?;
        self.units.iter().map(|u| u.length_m(q, &angles)).collect()
    }

    /// The generalised lever arms `L` (48 × units; module docs) at `q`.
    pub fn lever_arms(&self, q: &[Q; SEGMENTS]) -> Result<DMatrix<f64>, MuscleError> {
        let angles = angles::JointAngles::new(q, true)?;
        let mut l = DMatrix::zeros(COORDINATES, self.units.len());
        for (j, unit) in self.units.iter().enumerate() {
            l.set_column(j, &unit.lever_arm(q, &angles)?);
        }
        Ok(l)
    }

    /// The index of the unit called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.units.iter().position(|u| u.name == name)
    }
}
