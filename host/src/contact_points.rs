//! Contact points, the second wing: from registered bone or implant surfaces to the contact-point
//! trajectories the musculoskeletal model and the device use. [`pose`] reads posture sequences
//! (fluoroscopy `.sto`, OpenSim coordinates through an `.osim` joint, genu's pose CSV) and the
//! knee's angles; [`anatomy`] fits the femur and tibia anatomical frames; [`distance`] gives
//! closest points and signed distances to a mesh (a BVH checked against brute force);
//! [`contact`] turns each posture into the medial and lateral contact points (weighted centre
//! of proximity) and minimum distances; [`trajectory`] fits them as cubics of flexion and writes
//! the versioned `trajectory.toml`; [`spp`] is the Feikes 2003 sphere-on-plane mechanism as a
//! generic trajectory; [`compare`] sets two conditions of one knee side by side; [`registration`]
//! poses the bone models from biplane (EOS) or fluoroscopy views and onto 3D data, writes the
//! posture sequences [`pose`] reads, and studies how registration error becomes contact-point
//! error. Its outputs are
//! `genu_core::contact::Trajectory` values and contact tables.

pub mod anatomy;
pub mod compare;
pub mod contact;
pub mod distance;
pub mod pose;
pub mod registration;
pub mod spp;
pub mod trajectory;
