//! Knee forces of a gait trial: the pipeline from a C3D file to the knee's loads.
//!
//! # Tour
//! - [`inverse_dynamics`]: per frame, kinematics (path (a) and the multibody kinematic
//!   optimisation), consistent `Q̇`, `Q̈`, the stance plate's filtered ground reaction, the
//!   Dumas, Chèze & Verriest 2007 segment inertia and classical Newton–Euler up to the knee:
//!   knee flexion and the intersegmental knee load in the tibia frame, plus KAM/KFM: what the
//!   device estimator takes as input, sample by sample (`genu forces --stream` writes it).
//! - [`contact`]: the static optimisation of every stance frame on the same frames, with the
//!   gait2392 muscles: medial and lateral knee contact forces (the knee contact multipliers along
//!   the tibial proximo-distal axis), their vectors, the muscle forces and every multiplier.

pub mod contact;
pub mod inverse_dynamics;

pub use contact::{ContactForces, ContactFrame, ContactSolution, contact_forces};

pub use inverse_dynamics::{
    ForcesError, InverseDynamicsOptions, KneeFrame, KneeInverseDynamics, TrialRun,
    knee_inverse_dynamics, run_trial,
};
