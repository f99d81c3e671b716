//! The imaging geometry file of `genu register`: an `eos.toml` (`[frontal]` and `[lateral]`,
//! [`super::eos`]) or a `cameras.toml` (`[[camera]]` tables, [`super::pinhole`]).

use std::path::Path;

use serde::Deserialize;

use super::RegistrationError;
use super::eos::EosViewToml;
use super::pinhole::PinholeToml;
use super::projector::{Camera, Projector};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GeometryToml {
    frontal: Option<EosViewToml>,
    lateral: Option<EosViewToml>,
    #[serde(default)]
    camera: Vec<PinholeToml>,
}

/// The views of a geometry text, in file order (EOS: frontal, lateral). `path` names it in
/// errors.
pub fn parse_geometry(text: &str, path: &str) -> Result<Vec<Camera>, RegistrationError> {
    let file: GeometryToml = toml::from_str(text).map_err(|e| RegistrationError::Config {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let mut views = Vec::new();
    if let Some(v) = file.frontal {
        views.push(Camera::Eos(v.into_view("frontal", path)?));
    }
    if let Some(v) = file.lateral {
        views.push(Camera::Eos(v.into_view("lateral", path)?));
    }
    for (i, c) in file.camera.into_iter().enumerate() {
        views.push(Camera::Pinhole(c.into_camera(i, path)?));
    }
    if views.is_empty() {
        return Err(RegistrationError::InvalidConfig {
            path: path.to_owned(),
            field: "frontal".into(),
            message: "no view: give [frontal] and [lateral] (EOS) or [[camera]] tables".into(),
        });
    }
    let mut names: Vec<&str> = views.iter().map(|v| v.name()).collect();
    names.sort_unstable();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(RegistrationError::InvalidConfig {
            path: path.to_owned(),
            field: "name".into(),
            message: format!("two views are called {:?}", w[0]),
        });
    }
    Ok(views)
}

/// Reads a geometry file ([`parse_geometry`]).
pub fn read_geometry(path: &Path) -> Result<Vec<Camera>, RegistrationError> {
    let text = std::fs::read_to_string(path).map_err(|source| RegistrationError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_geometry(&text, &path.display().to_string())
}
