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
//! - [`distance`]: closest points and signed distances to a triangle mesh, through a BVH
//!   ([`distance::Bvh`]) tested against brute force.
//! - [`filter`]: zero-lag Butterworth low-pass (SciPy `filtfilt` edges) and finite differences.
//! - [`qp_reference`]: the core QP solved by clarabel, the reference for `genu_core::qp`.
//! - The device estimator's host side (issue "real-time estimator"): [`device_config`] reads
//!   and writes the device configuration (the core's binary record, or its TOML view);
//!   [`stream`] reads and writes sample-stream CSVs (flexion and knee load per sample);
//!   [`bench_qp`] runs the core QP and clarabel side by side on a stream (`genu bench-qp`).
//! - [`msk`]: the musculoskeletal model in natural coordinates (segments, interpolation, inertia).
//! - [`muscle`]: gait2392's musculotendon units on the segments: lengths and generalised lever arms.
//! - [`gait`]: stance window, curves over 0–100 % stance, pk1/pk2 and impulses; [`validate`]:
//!   RMSE (N, BW), R² and peak errors between a predicted and a measured curve.
//! - [`static_opt`]: per-frame static optimisation with Lagrange multipliers (clarabel).
//! - [`forces`]: a gait trial's knee loads: kinematics, consistent derivatives, the stance
//!   plate's ground reaction and Newton–Euler up to the knee (the device's input stream).
//! - The device link (issue "device protocol"): [`link`] runs the firmware loop on a
//!   pseudo-terminal and drives it from the host (configuration upload, sample stream, counters);
//!   [`fault_injector`] corrupts frames on the way (drop, bit flip, truncate, duplicate, delay);
//!   [`demo`] is `genu demo`: the device in the loop on genu's own fixtures.
//! - [`stance`]: the stance phase and force plate of a leg, from the centre of pressure and the
//!   foot markers.
//! - Contact points from registered surfaces (issue "contact points"):
//!   - [`pose`]: pose sequences (GC fluoroscopy `.sto`, OpenSim coordinates through a joint of an
//!     `.osim`, CSV of 4×4 matrices) and the knee's ZXY angles, flexion positive;
//!   - [`anatomy`]: sphere fits and the femur and tibia anatomical frames;
//!   - [`contact`]: the weighted centre of bone-to-bone proximity per compartment (`contact.toml`);
//!   - [`trajectory`]: least-squares cubics of flexion and the versioned `trajectory.toml` the
//!     device reads;
//!   - [`spp`]: the Feikes 2003 sphere-on-plane mechanism as a generic trajectory;
//!   - [`compare`]: two conditions of one knee (e.g. without and with an orthosis);
//!   - [`plot`]: PNG/SVG plots with a vendored font (contact paths, force curves).
//!
//! # Conventions
//! SI units inside genu (metres, newtons, seconds, radians) with the unit in every name. Files keep
//! their own units at the boundary, and each reader states the conversion it applies.

pub mod anatomy;
pub mod bench_qp;
pub mod c3d;
pub mod compare;
pub mod contact;
pub mod data;
pub mod demo;
pub mod device_config;
pub mod distance;
pub mod fault_injector;
pub mod filter;
pub mod forces;
pub mod gait;
pub mod implant;
pub mod inspect;
pub mod link;
pub mod mesh;
pub mod msk;
pub mod muscle;
pub mod osim;
pub mod plot;
pub mod pose;
pub mod qp_reference;
pub mod reduce;
pub mod registration;
pub mod spp;
pub mod stance;
pub mod static_opt;
pub mod stl;
pub mod sto;
pub mod stream;
mod test_rng;
pub mod trajectory;
pub mod trc;
pub mod trial;
pub mod validate;
