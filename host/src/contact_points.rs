//! Contact points: from posed bone or implant surfaces to the medial and lateral tibiofemoral
//! contact points and their trajectories of flexion.

pub mod anatomy;
pub mod compare;
pub mod contact;
pub mod distance;
pub mod pose;
pub mod spp;
pub mod trajectory;
