//! [`KneeChoice`]: the knee joints a run can choose by name (`--knee` on the command line,
//! `knee=` in Python), and the [`KneeModel`] each one builds.

use std::path::{Path, PathBuf};

use genu_core::contact::LCP;

use crate::contact_points::spp::SppError;
use crate::contact_points::trajectory::FitError;
use crate::msk::model::KneeModel;

/// A knee joint, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum KneeChoice {
    /// Contact-point superimposition with the generic linear contact-point trajectory.
    Lcp,
    /// Contact-point superimposition with the sphere-on-plane trajectory: the Feikes 2003
    /// mechanism solved over 0–100° and fitted with cubics (Zeighami 2018's SPP).
    Spp,
    /// The Feikes 2003 sphere-on-plane parallel mechanism itself as the knee joint (two
    /// spheres on planes, ACL, PCL and MCL isometric).
    SppMechanism,
    /// Contact-point superimposition with a personalised trajectory (`--trajectory`).
    Pcp,
}

/// Why a [`KneeChoice`] gives no knee.
#[derive(Debug, thiserror::Error)]
pub enum KneeChoiceError {
    /// Not one of [`KneeChoice::ALL`]'s names.
    #[error("unknown knee `{0}`: expected one of lcp, spp, spp-mechanism, pcp")]
    Unknown(String),
    /// `pcp` without a trajectory file.
    #[error("--knee pcp needs --trajectory FILE")]
    NoTrajectory,
    /// A trajectory file with another knee than `pcp`.
    #[error("--trajectory is only used with --knee pcp")]
    UnusedTrajectory,
    /// The SPP trajectory could not be built.
    #[error("cannot build the SPP trajectory: {0}")]
    Spp(#[source] SppError),
    /// The trajectory file cannot be read or used.
    #[error("cannot read {}: {source}", path.display())]
    Trajectory {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: FitError,
    },
}

impl KneeChoice {
    /// Every knee, in the order above.
    pub const ALL: [Self; 4] = [Self::Lcp, Self::Spp, Self::SppMechanism, Self::Pcp];

    /// The name used in outputs and arguments (`lcp`, `spp`, `spp-mechanism`, `pcp`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Lcp => "lcp",
            Self::Spp => "spp",
            Self::SppMechanism => "spp-mechanism",
            Self::Pcp => "pcp",
        }
    }

    /// The knee of this name.
    ///
    /// # Errors
    /// [`KneeChoiceError::Unknown`].
    pub fn from_name(name: &str) -> Result<Self, KneeChoiceError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| KneeChoiceError::Unknown(name.to_owned()))
    }

    /// The model's knee (`trajectory`, a trajectory.toml, only with [`KneeChoice::Pcp`]).
    ///
    /// # Errors
    /// A trajectory missing or unused, or one that cannot be read.
    pub fn knee_model(self, trajectory: Option<&Path>) -> Result<KneeModel, KneeChoiceError> {
        Ok(match (self, trajectory) {
            (Self::Lcp, None) => KneeModel::ContactPoints(LCP),
            (Self::Spp, None) => KneeModel::ContactPoints(
                crate::contact_points::spp::feikes2003_trajectory()
                    .map_err(KneeChoiceError::Spp)?
                    .fit
                    .trajectory,
            ),
            (Self::SppMechanism, None) => KneeModel::Spp,
            (Self::Pcp, Some(path)) => {
                let error = |source| KneeChoiceError::Trajectory {
                    path: path.to_path_buf(),
                    source,
                };
                let file = crate::contact_points::trajectory::read_toml(path).map_err(error)?;
                KneeModel::ContactPoints(file.trajectory().map_err(error)?)
            }
            (Self::Pcp, None) => return Err(KneeChoiceError::NoTrajectory),
            (_, Some(_)) => return Err(KneeChoiceError::UnusedTrajectory),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_trajectories_are_checked() {
        for k in KneeChoice::ALL {
            assert_eq!(KneeChoice::from_name(k.name()).ok(), Some(k));
        }
        assert!(matches!(
            KneeChoice::from_name("acl"),
            Err(KneeChoiceError::Unknown(_))
        ));
        assert!(matches!(
            KneeChoice::Pcp.knee_model(None),
            Err(KneeChoiceError::NoTrajectory)
        ));
        assert!(matches!(
            KneeChoice::Lcp.knee_model(Some(Path::new("t.toml"))),
            Err(KneeChoiceError::UnusedTrajectory)
        ));
        assert!(matches!(
            KneeChoice::Lcp.knee_model(None),
            Ok(KneeModel::ContactPoints(_))
        ));
    }
}
