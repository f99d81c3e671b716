//! genu-host: genu on a workstation.
//!
//! # Tour
//! - [`data`]: where the real data recorded by others is found (`GENU_DATA`).
//! - Readers, each with its own typed error that names the file and what was wrong:
//!   - [`c3d`]: C3D motion capture (markers, analog, force platforms, events) into genu's own
//!     [`trial::Trial`];
//!   - [`trc`] and [`sto`]: OpenSim marker (`.trc`) and table (`.sto`/`.mot`) files, read and
//!     written in the form OpenSim accepts;
//!   - [`implant`]: the instrumented-implant load-cell CSV of the Grand Challenge;
//!   - [`stl`] into [`mesh::TriMesh`]: triangle surfaces, binary or ASCII, welded;
//!   - [`osim`]: OpenSim models (bodies, joints, muscles with their path points).
//! - [`inspect`]: the one-screen summary behind `genu inspect`.
//!
//! # Conventions
//! SI units inside genu (metres, newtons, seconds, radians) with the unit in every name. Files keep
//! their own units at the boundary, and each reader states the conversion it applies.

pub mod anatomy;
pub mod c3d;
pub mod compare;
pub mod contact;
pub mod data;
pub mod distance;
pub mod implant;
pub mod inspect;
pub mod mesh;
pub mod osim;
pub mod plot;
pub mod pose;
pub mod spp;
pub mod stl;
pub mod sto;
pub mod trajectory;
pub mod trc;
pub mod trial;
