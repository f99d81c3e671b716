//! The device configuration file on the host: the core's binary record
//! ([`genu_core::config`], what is uploaded to the device) and a human-readable TOML view of
//! the same content.
//!
//! [`read()`] and [`write()`] pick the form by extension: `.toml` is the view, anything else the
//! binary record. Both go through [`DeviceConfig::validate`], so the host never writes or
//! accepts what the device would refuse.
//!
//! ```toml
//! format = "genu-device-config"
//! version = 2                       # genu_core::config::CONFIG_FORMAT_VERSION
//! config-version = 1
//!
//! [trajectory]
//! flexion-min-rad = 0.0
//! flexion-max-rad = 2.0943951
//! medial-tibia = { x = [0.0093, -0.0276, 0.0172, -0.0039], y = [-0.0354, 0.0, 0.0, 0.0], z = [...] }
//! # medial-femur, lateral-tibia, lateral-femur alike: c0..c3, metres, flexion in radians
//!
//! [model]
//! body-weight-n = 700.0
//! contact-weight = 0.001
//! activation-max = 1.0              # upper bound of f_j / f_max,j
//!
//! [[model.groups]]
//! name = "vasti"                    # optional, for the reader; not in the binary record
//! f-max-n = 4530.0
//! direction = { x = [...], y = [...], z = [...] }
//! tibial-point-m = { x = [...], y = [...], z = [...] }
//! prior-n = [0.0, ...]              # 7 group-force prior coefficients (genu_core::reduced)
//!
//! [limits]
//! flexion-min-rad = -0.5235988
//! # ... every field of genu_core::config::Limits, kebab-case
//! ```
//! Numbers are the `f32` values widened to `f64`, so TOML → binary → TOML is exact.

use std::path::{Path, PathBuf};

use genu_core::config::{CONFIG_FORMAT_VERSION, ConfigError, DeviceConfig, Limits, encoded_len};
use genu_core::contact::{Cubic, PointPath, Trajectory};
use genu_core::reduced::{MuscleGroup, PRIOR_TERMS, ReducedModel};
use serde::{Deserialize, Serialize};

/// The `format` value of the TOML view.
pub const FORMAT: &str = "genu-device-config";

/// Why a device configuration file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum DeviceConfigError {
    /// The file cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The binary record or the content was refused by the core's decoder or validation.
    #[error("{}: {source}", path.display())]
    Rejected {
        /// The file.
        path: PathBuf,
        /// The core's reason.
        #[source]
        source: ConfigError,
    },
    /// The TOML view is not TOML of the expected shape (unknown or missing key, wrong type).
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (line, column, key).
        message: String,
    },
    /// A value of the TOML view is wrong before the core sees it.
    #[error("{}: {field}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The dotted key.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// Three cubics (x, y, z), ascending powers of flexion in radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathToml {
    /// Anterior coordinate `[c0, c1, c2, c3]`.
    pub x: [f64; 4],
    /// Proximal coordinate.
    pub y: [f64; 4],
    /// Lateral coordinate.
    pub z: [f64; 4],
}

/// `[trajectory]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct TrajectoryToml {
    /// Lowest fitted flexion (rad).
    pub flexion_min_rad: f64,
    /// Highest fitted flexion (rad).
    pub flexion_max_rad: f64,
    /// Medial point, tibia frame (m).
    pub medial_tibia: PathToml,
    /// Medial point, femur frame (m).
    pub medial_femur: PathToml,
    /// Lateral point, tibia frame (m).
    pub lateral_tibia: PathToml,
    /// Lateral point, femur frame (m).
    pub lateral_femur: PathToml,
}

/// One `[[model.groups]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct GroupToml {
    /// A name for the reader (not stored in the binary record).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Strength (N).
    pub f_max_n: f64,
    /// Line of action, dimensionless cubics.
    pub direction: PathToml,
    /// Tibial point (m).
    pub tibial_point_m: PathToml,
    /// Group-force prior coefficients (N per feature of `genu_core::reduced::prior_features`).
    pub prior_n: [f64; PRIOR_TERMS],
}

/// `[model]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ModelToml {
    /// Body weight (N).
    pub body_weight_n: f64,
    /// Contact-force weight of the objective.
    pub contact_weight: f64,
    /// Upper bound of the group activations.
    pub activation_max: f64,
    /// The groups, in variable order.
    pub groups: Vec<GroupToml>,
}

/// `[limits]`: the fields of [`Limits`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
#[allow(missing_docs)] // one-to-one with genu_core::config::Limits, documented there
pub struct LimitsToml {
    pub flexion_min_rad: f64,
    pub flexion_max_rad: f64,
    pub force_max_n: f64,
    pub moment_max_nm: f64,
    pub jump_flexion_rad: f64,
    pub jump_force_n: f64,
    pub jump_moment_nm: f64,
    pub max_iterations: u16,
    pub warm_max_iterations: u16,
    pub staleness_us: u32,
}

/// The TOML view of a device configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ConfigToml {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`CONFIG_FORMAT_VERSION`].
    pub version: u16,
    /// The configuration's own version.
    pub config_version: u16,
    /// Contact-point trajectory.
    pub trajectory: TrajectoryToml,
    /// Reduced model.
    pub model: ModelToml,
    /// Limits.
    pub limits: LimitsToml,
}

fn path_toml(p: &PointPath) -> PathToml {
    let c = |c: &Cubic| c.coefficients.map(f64::from);
    PathToml {
        x: c(&p.x),
        y: c(&p.y),
        z: c(&p.z),
    }
}

fn narrow(v: f64) -> f32 {
    v as f32
}

fn point_path(p: &PathToml) -> PointPath {
    let c = |v: &[f64; 4]| Cubic {
        coefficients: v.map(narrow),
    };
    PointPath {
        x: c(&p.x),
        y: c(&p.y),
        z: c(&p.z),
    }
}

impl ConfigToml {
    /// The view of `config`; `names` (if given, one per group) label the groups.
    pub fn from_config<const K: usize>(
        config: &DeviceConfig<K>,
        names: Option<&[&str; K]>,
    ) -> Self {
        let t = &config.trajectory;
        let l = &config.limits;
        let groups = config
            .model
            .groups
            .iter()
            .enumerate()
            .map(|(j, g)| GroupToml {
                name: names.map(|n| n[j].to_owned()),
                f_max_n: f64::from(g.f_max_n),
                direction: path_toml(&g.direction),
                tibial_point_m: path_toml(&g.tibial_point_m),
                prior_n: g.prior_n.map(f64::from),
            })
            .collect();
        Self {
            format: FORMAT.to_owned(),
            version: CONFIG_FORMAT_VERSION,
            config_version: config.config_version,
            trajectory: TrajectoryToml {
                flexion_min_rad: f64::from(t.flexion_min_rad),
                flexion_max_rad: f64::from(t.flexion_max_rad),
                medial_tibia: path_toml(&t.medial_tibia),
                medial_femur: path_toml(&t.medial_femur),
                lateral_tibia: path_toml(&t.lateral_tibia),
                lateral_femur: path_toml(&t.lateral_femur),
            },
            model: ModelToml {
                body_weight_n: f64::from(config.model.body_weight_n),
                contact_weight: f64::from(config.model.contact_weight),
                activation_max: f64::from(config.model.activation_max),
                groups,
            },
            limits: LimitsToml {
                flexion_min_rad: f64::from(l.flexion_min_rad),
                flexion_max_rad: f64::from(l.flexion_max_rad),
                force_max_n: f64::from(l.force_max_n),
                moment_max_nm: f64::from(l.moment_max_nm),
                jump_flexion_rad: f64::from(l.jump_flexion_rad),
                jump_force_n: f64::from(l.jump_force_n),
                jump_moment_nm: f64::from(l.jump_moment_nm),
                max_iterations: l.max_iterations,
                warm_max_iterations: l.warm_max_iterations,
                staleness_us: l.staleness_us,
            },
        }
    }

    /// The device configuration this view describes, validated by the core; `path` names the
    /// source in errors.
    pub fn to_config<const K: usize>(
        &self,
        path: &Path,
    ) -> Result<DeviceConfig<K>, DeviceConfigError> {
        let invalid = |field: &str, message: String| DeviceConfigError::Invalid {
            path: path.to_path_buf(),
            field: field.to_owned(),
            message,
        };
        if self.format != FORMAT {
            return Err(invalid(
                "format",
                format!("must be \"{FORMAT}\", found \"{}\"", self.format),
            ));
        }
        if self.version != CONFIG_FORMAT_VERSION {
            return Err(invalid(
                "version",
                format!(
                    "this build reads {CONFIG_FORMAT_VERSION}, found {}",
                    self.version
                ),
            ));
        }
        if self.model.groups.len() != K {
            return Err(invalid(
                "model.groups",
                format!("{} groups, this build expects {K}", self.model.groups.len()),
            ));
        }
        let mut groups = [MuscleGroup::default(); K];
        for (g, t) in groups.iter_mut().zip(&self.model.groups) {
            *g = MuscleGroup {
                f_max_n: narrow(t.f_max_n),
                direction: point_path(&t.direction),
                tibial_point_m: point_path(&t.tibial_point_m),
                prior_n: t.prior_n.map(narrow),
            };
        }
        let t = &self.trajectory;
        let l = &self.limits;
        let config = DeviceConfig {
            config_version: self.config_version,
            trajectory: Trajectory {
                medial_tibia: point_path(&t.medial_tibia),
                medial_femur: point_path(&t.medial_femur),
                lateral_tibia: point_path(&t.lateral_tibia),
                lateral_femur: point_path(&t.lateral_femur),
                flexion_min_rad: narrow(t.flexion_min_rad),
                flexion_max_rad: narrow(t.flexion_max_rad),
            },
            model: ReducedModel {
                groups,
                body_weight_n: narrow(self.model.body_weight_n),
                contact_weight: narrow(self.model.contact_weight),
                activation_max: narrow(self.model.activation_max),
            },
            limits: Limits {
                flexion_min_rad: narrow(l.flexion_min_rad),
                flexion_max_rad: narrow(l.flexion_max_rad),
                force_max_n: narrow(l.force_max_n),
                moment_max_nm: narrow(l.moment_max_nm),
                jump_flexion_rad: narrow(l.jump_flexion_rad),
                jump_force_n: narrow(l.jump_force_n),
                jump_moment_nm: narrow(l.jump_moment_nm),
                max_iterations: l.max_iterations,
                warm_max_iterations: l.warm_max_iterations,
                staleness_us: l.staleness_us,
            },
        };
        config
            .validate()
            .map_err(|source| DeviceConfigError::Rejected {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(config)
    }
}

fn is_toml(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
}

/// The binary record of a validated configuration.
pub fn to_bytes<const K: usize>(
    config: &DeviceConfig<K>,
    path: &Path,
) -> Result<Vec<u8>, DeviceConfigError> {
    let rejected = |source| DeviceConfigError::Rejected {
        path: path.to_path_buf(),
        source,
    };
    config.validate().map_err(rejected)?;
    let mut out = vec![0u8; DeviceConfig::<K>::ENCODED_LEN];
    config.to_bytes(&mut out).map_err(rejected)?;
    Ok(out)
}

/// Reads a configuration: the TOML view for `.toml` files, the binary record otherwise.
pub fn read<const K: usize>(path: &Path) -> Result<DeviceConfig<K>, DeviceConfigError> {
    let io = |source| DeviceConfigError::Io {
        path: path.to_path_buf(),
        source,
    };
    if is_toml(path) {
        let text = crate::io::text::read_text(path).map_err(io)?;
        let view: ConfigToml = toml::from_str(&text).map_err(|e| DeviceConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        view.to_config(path)
    } else {
        decode(&std::fs::read(path).map_err(io)?, path)
    }
}

/// Decodes a binary configuration record (its CRC checked first); `path` names the source in
/// errors.
pub fn decode<const K: usize>(
    bytes: &[u8],
    path: &Path,
) -> Result<DeviceConfig<K>, DeviceConfigError> {
    let rejected = |source| DeviceConfigError::Rejected {
        path: path.to_path_buf(),
        source,
    };
    crc_first(bytes).map_err(rejected)?;
    DeviceConfig::from_bytes(bytes).map_err(rejected)
}

/// The record's own CRC, checked before its header is believed: a record whose length is that
/// of some group count (`encoded_len(g)`) but whose CRC-32 fails is reported as a CRC failure,
/// not by whatever its corrupted header says (e.g. another group count). Other lengths are
/// left to the decoder (truncated, or not a record).
fn crc_first(bytes: &[u8]) -> Result<(), ConfigError> {
    let (base, step) = (encoded_len(0), encoded_len(1) - encoded_len(0));
    let n = bytes.len();
    if n < base + step || !(n - base).is_multiple_of(step) {
        return Ok(());
    }
    let (body, tail) = bytes.split_at(n - 4);
    let stored = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
    let computed = genu_core::wire::CRC.checksum(body);
    if stored == computed {
        Ok(())
    } else {
        Err(ConfigError::Crc { stored, computed })
    }
}

/// Writes a validated configuration: the TOML view for `.toml` paths (groups labelled by
/// `names` if given), the binary record otherwise.
pub fn write<const K: usize>(
    path: &Path,
    config: &DeviceConfig<K>,
    names: Option<&[&str; K]>,
) -> Result<(), DeviceConfigError> {
    let bytes = to_bytes(config, path)?;
    let io = |source| DeviceConfigError::Io {
        path: path.to_path_buf(),
        source,
    };
    if is_toml(path) {
        let text = toml::to_string(&ConfigToml::from_config(config, names)).map_err(|e| {
            DeviceConfigError::Parse {
                path: path.to_path_buf(),
                message: e.to_string(),
            }
        })?;
        std::fs::write(path, text).map_err(io)
    } else {
        std::fs::write(path, bytes).map_err(io)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;
    use genu_core::estimator::DEFAULT_GROUPS;
    use genu_core::reduced::stand_in;

    type Config = DeviceConfig<DEFAULT_GROUPS>;

    #[test]
    fn binary_and_toml_round_trip_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let mut config = stand_in::config(745.3);
        config.model.activation_max = 3.0;
        config.model.groups[8].prior_n[5] = -123.25;
        config.model.groups[0].prior_n[6] = 0.1;
        let bin = dir.path().join("device.cfg");
        let view = dir.path().join("device.toml");
        write(&bin, &config, None).unwrap();
        write(&view, &config, Some(&stand_in::GROUP_NAMES)).unwrap();
        assert_eq!(read::<DEFAULT_GROUPS>(&bin).unwrap(), config);
        assert_eq!(read::<DEFAULT_GROUPS>(&view).unwrap(), config);
        assert_eq!(std::fs::read(&bin).unwrap().len(), Config::ENCODED_LEN);
        let text = std::fs::read_to_string(&view).unwrap();
        assert!(text.contains("format = \"genu-device-config\""), "{text}");
        assert!(text.contains("name = \"vasti\""), "{text}");
        assert!(text.contains("activation-max = 3.0"), "{text}");
    }

    /// Issue 18 item 15: a flipped header byte (here the group count) is a CRC failure, not
    /// "11 muscle groups, this build expects 10": the CRC is checked first.
    #[test]
    fn a_flipped_header_byte_is_a_crc_failure() {
        let dir = tempfile::tempdir().unwrap();
        let bin = dir.path().join("device.cfg");
        write(&bin, &stand_in::config(700.0), None).unwrap();
        let good = std::fs::read(&bin).unwrap();
        for offset in 0..12 {
            let mut bytes = good.clone();
            bytes[offset] ^= 1;
            std::fs::write(&bin, &bytes).unwrap();
            let e = read::<DEFAULT_GROUPS>(&bin).unwrap_err();
            assert!(
                matches!(
                    e,
                    DeviceConfigError::Rejected {
                        source: ConfigError::Crc { .. },
                        ..
                    }
                ),
                "byte {offset}: {e}"
            );
        }
        // A truncated record is still reported by its length.
        std::fs::write(&bin, &good[..good.len() - 7]).unwrap();
        let e = read::<DEFAULT_GROUPS>(&bin).unwrap_err().to_string();
        assert!(!e.contains("CRC"), "{e}");
    }

    #[test]
    fn bad_files_name_the_file_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let config = stand_in::config(700.0);
        let bin = dir.path().join("device.cfg");
        write(&bin, &config, None).unwrap();
        let mut bytes = std::fs::read(&bin).unwrap();
        bytes[500] ^= 1;
        std::fs::write(&bin, &bytes).unwrap();
        let e = read::<DEFAULT_GROUPS>(&bin).unwrap_err().to_string();
        assert!(
            e.contains("device.cfg: device config CRC-32 mismatch"),
            "{e}"
        );

        let view = dir.path().join("device.toml");
        write(&view, &config, None).unwrap();
        let text = std::fs::read_to_string(&view).unwrap();
        std::fs::write(&view, format!("colour = 3\n{text}")).unwrap();
        let e = read::<DEFAULT_GROUPS>(&view).unwrap_err().to_string();
        assert!(e.contains("device.toml") && e.contains("colour"), "{e}");

        let mut bad = ConfigToml::from_config(&config, None);
        bad.model.body_weight_n = 1e6;
        let e = bad
            .to_config::<DEFAULT_GROUPS>(&view)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("device.toml: device config: reduced model: body weight"),
            "{e}"
        );
        bad.model.groups.pop();
        let e = bad
            .to_config::<DEFAULT_GROUPS>(&view)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("model.groups: 9 groups, this build expects 10"),
            "{e}"
        );

        let mut invalid = config;
        invalid.limits.max_iterations = 0;
        let e = write(&bin, &invalid, None).unwrap_err().to_string();
        assert!(e.contains("max_iterations"), "{e}");
        let e = read::<DEFAULT_GROUPS>(&dir.path().join("missing.cfg"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.cfg"), "{e}");
    }
}
