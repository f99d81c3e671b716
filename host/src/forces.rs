//! Knee forces of a gait trial: the pipeline from a C3D file to the knee's loads.
//!
//! # Tour
//! - [`inverse_dynamics`]: per frame, kinematics (path (a) and the multibody kinematic
//!   optimisation), consistent `Q̇`, `Q̈`, the stance plate's filtered ground reaction, the
//!   Dumas, Chèze & Verriest 2007 segment inertia and classical Newton–Euler up to the knee:
//!   knee flexion and the intersegmental knee load in the tibia frame, plus KAM/KFM. It is also
//!   the device estimator's input stream ([`inverse_dynamics::KneeInverseDynamics::stream`],
//!   written by `genu forces --stream`).
//!
//! Static optimisation of the muscle and contact forces over stance builds on the same frames
//! (issue 5, not part of this module yet).

pub mod inverse_dynamics;

pub use inverse_dynamics::{
    ForcesError, InverseDynamicsOptions, KneeFrame, KneeInverseDynamics, TrialRun,
    knee_inverse_dynamics, run_trial,
};
