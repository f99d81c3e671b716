//! genu-host: genu on a workstation, a library in wings with the `genu` command line on top.
//!
//! # The wings
//! In the order of the pipeline, from the lab's files to the orthosis controller. A wing uses
//! the wings before it and never one after it, and no two modules import each other
//! (`tests/layout.rs` checks both on every source file):
//! 1. [`io`]: files. C3D trials, OpenSim markers, tables and models, the implant's load cells and
//!    STL surfaces in; genu's [`io::trial::Trial`], [`io::mesh::TriMesh`] and
//!    [`io::osim::Model`] out, and `.sto`/`.mot`/`.trc` back for OpenSim.
//! 2. [`contact_points`]: posed femur and tibia surfaces → the medial and lateral contact points
//!    of each posture → their cubics of flexion, a `genu_core::contact::Trajectory`.
//! 3. [`msk`]: a trial's markers and force plates, and a knee trajectory → the leg's kinematics,
//!    inverse dynamics and static optimisation → knee loads and contact forces over stance,
//!    and their agreement with the implant.
//! 4. [`device`]: the full model → the reduced model and the `genu_core::config::DeviceConfig`
//!    the controller runs; sample streams (from [`msk`]'s knee loads); the link that drives the
//!    firmware loop with `genu_core::reduced::Sample`s and collects
//!    `genu_core::wire::EstimateReport`s.
//! 5. `plot` (feature `plot`): figures of what the others compute (contact paths, force curves).
//!
//! Beneath every wing: [`Side`] (which leg, and the names and signs that follow from it) and
//! [`filter`] (zero-lag Butterworth and finite differences of sampled signals). Above them all,
//! `src/bin/genu` is the CLI: one file per subcommand, library errors given their context there.
//!
//! # Features
//! `cli` (the `genu` binary with clap and indicatif; turns on the other two), `plot` (plotters,
//! `plot`) and `serial` (serialport: the link's pty and serial-port paths, `device::demo`).
//! All are on by default; `--no-default-features` builds the library alone, for programs and
//! bindings that only want the model.
//!
//! # Conventions
//! SI units inside genu (metres, newtons, seconds, radians) with the unit in every name. Files keep
//! their own units at the boundary, and each reader states the conversion it applies. genu's
//! segment and tibia frames are X anterior, Y proximal, Z to the subject's right.

pub mod contact_points;
pub mod device;
pub mod filter;
pub mod io;
pub mod msk;
#[cfg(feature = "plot")]
pub mod plot;
mod side;
mod test_rng;

pub use side::Side;

/// An error and its causes (outermost first) in one line, `outer: inner: …`: a cause left out
/// when its text is already in the line (errors that print their source, then have it printed
/// again), and a cause's leading `F: ` dropped when the line already ends with `F` (`cannot
/// read F` then `F: why`). The one rule of the CLI's `genu: error:` lines and the Python
/// bindings' exceptions.
pub fn error_line(causes: impl IntoIterator<Item = String>) -> String {
    let mut text = String::new();
    for mut s in causes {
        let last = text.rsplit(' ').next().unwrap_or("");
        if !last.is_empty()
            && let Some(rest) = s.strip_prefix(&format!("{last}: "))
        {
            s = rest.to_owned();
        }
        if !text.contains(&s) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&s);
        }
    }
    text
}
