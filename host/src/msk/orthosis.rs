//! An unloader (valgus) knee orthosis as external loads on the thigh and the shank: the
//! three-point bending of its straps and hinge (`brace.toml`, `genu forces --orthosis`).
//!
//! # The mechanism
//! A valgus unloader brace is two cuffs, one on the thigh and one on the shank, joined by a
//! hinge on the knee's flexion axis. Set to a valgus angle, it bends the leg like a beam in
//! three-point bending: the thigh strap, at `a` above the knee, and the shank strap, at `b`
//! below it, push their segments **laterally**; the condyle pad at the hinge pushes the knee
//! **medially** (Self, Greenwald & Pflaster 2000, Arthritis Care Res 13:191; Pollo et al. 2002,
//! Am J Sports Med 30:414). With an abduction (valgus) moment `M` across the knee, equilibrium
//! of the brace gives
//!
//! `F_t = M / a` (thigh strap), `F_s = M / b` (shank strap), `F_pad = F_t + F_s` (condyle pad).
//!
//! # On the model's segments
//! The hinge is at the knee centre: the thigh's distal endpoint `r_D,t` and the shank's
//! proximal endpoint `r_P,s` (the same point up to the knee's contact-point drift). The pad's
//! force is split between the two cuffs as the straps' forces are, so each segment receives a
//! force pair and no net force:
//! - **shank**: `+F_s ℓ_s` at `r_P,s − b v̂_s` and `−F_s ℓ_s` at `r_P,s`;
//! - **thigh**: `+F_t ℓ_t` at `r_D,t + a v̂_t` and `−F_t ℓ_t` at `r_D,t`;
//!
//! with `v̂` the segment's unit proximal axis (`v / |v|`) and `ℓ` its unit lateral axis (the SCS
//! `Z` on a right leg, `−Z` on a left one). The shank's pair is a moment
//! `(−b v̂_s) × (F_s ℓ_s) = −M (v̂_s × ℓ_s)`: on a right leg `−M X`, so the external adduction
//! moment (KAM, [`crate::msk::newton_euler`]) falls by `M`; the thigh's pair is the opposite
//! moment. The brace's own weight and inertia are left out (a few hundred grams).
//!
//! The loads are forces at points, not pure moments: the static optimisation weights the bone
//! axial and joint multipliers, so where the straps press matters, not only `M`. They enter
//! the inverse dynamics ([`crate::msk::forces::inverse_dynamics`]: the shank's pair below the
//! knee, so KAM/KFM are the net moments the knee's own structures carry) and the equations of
//! motion of the static optimisation ([`crate::msk::forces::contact`]: `R` gains the thigh's
//! and shank's generalised forces, [`crate::msk::external`]). A frame where `M = 0` gets no
//! load at all, so a brace of 0 N·m gives exactly the forces without one.
//!
//! # The abduction moment (`[moment]`, `kind`)
//! - `constant`: `M = abduction-nm`;
//! - `flexion-table`: `M(θ)` linear between the points (`flexion-deg` increasing, in degrees
//!   of knee flexion, `abduction-nm` at each), held constant beyond the ends;
//! - `stiffness`: the straps as a torsional spring about the knee's antero-posterior axis,
//!   `M = k · max(0, α − α₀)` with `α` the knee's adduction angle (Z-X-Y,
//!   [`crate::msk::angles`]; varus positive), `α₀` the adduction at which the straps go slack
//!   (`slack-adduction-deg`; negative for a brace set in valgus) and `k` in N·m per degree
//!   (`stiffness-nm-per-deg`). Straps only push, so the moment is never negative.
//!
//! Reported brace moments in gait are of the order of 5–10 N·m (Pollo et al. 2002; Kutzner et
//! al. 2011, J Biomech 44:1354, measured the resulting medial unloading in vivo) [R: recalled
//! values, not checked against the papers]; genu sets no default: the file gives every value.
//!
//! # On the device
//! The device estimator ([`genu_core::reduced`]) takes the knee load the knee's own structures
//! carry (the intersegmental load in the tibia frame). `genu forces --orthosis --stream` writes
//! exactly that: the inverse dynamics' load with the shank's strap pair already below the
//! knee, so a stream of a braced trial needs no correction. A device that measures the limb's
//! total load instead (the ground reaction and the segments' motion, without the brace) must
//! take the brace's share off before the estimator: the strap pairs are a pure couple, so only
//! the moment changes, by `−M` about the tibial X axis on a right leg and `+M` on a left one
//! (the KAM falls by `M`, the knee force and the other moment components are unchanged); with a
//! brace whose moment is measured at its hinge (a strain-gauged upright), `M` is that
//! measurement, otherwise the brace description's law above. The device configuration does not
//! carry the brace yet (no field in the configuration format): the subtraction is the caller's.
//!
//! # The file
//! ```toml
//! thigh-strap-m = 0.18   # thigh strap above the knee centre, along the femur (m)
//! shank-strap-m = 0.16   # shank strap below the knee centre, along the tibia (m)
//!
//! [moment]
//! kind = "constant"
//! abduction-nm = 10.0
//! ```
//! Unknown keys, missing keys, non-finite or negative values are errors naming the file and
//! the key; a strap beyond its segment's length is one when the brace meets the model
//! ([`Orthosis::check_segments`]).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;

use super::MskError;
use super::segment::Q;
use crate::Side;
use crate::io::trial::Wrench;

/// What is wrong with an orthosis description: the file, the key and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {key}: {reason}", path.display())]
pub struct OrthosisError {
    /// The file.
    pub path: PathBuf,
    /// The key (`thigh-strap-m`, `moment.abduction-nm`, …); `line N` for a syntax error, an
    /// unknown or a missing key (the reason names it); `(file)` when it cannot be read.
    pub key: String,
    /// Why.
    pub reason: String,
}

/// The abduction moment the brace applies across the knee (module docs).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AbductionMoment {
    /// `M = abduction_nm`.
    Constant {
        /// N·m, ≥ 0.
        #[serde(rename = "abduction-nm")]
        abduction_nm: f64,
    },
    /// `M(θ)`, linear between the points, constant beyond the ends.
    FlexionTable {
        /// Knee flexion (degrees), strictly increasing.
        #[serde(rename = "flexion-deg")]
        flexion_deg: Vec<f64>,
        /// The moment at each (N·m, ≥ 0).
        #[serde(rename = "abduction-nm")]
        abduction_nm: Vec<f64>,
    },
    /// `M = k · max(0, α − α₀)`.
    Stiffness {
        /// `k` (N·m per degree of adduction), ≥ 0.
        #[serde(rename = "stiffness-nm-per-deg")]
        stiffness_nm_per_deg: f64,
        /// `α₀` (degrees of knee adduction, varus positive).
        #[serde(rename = "slack-adduction-deg")]
        slack_adduction_deg: f64,
    },
}

impl AbductionMoment {
    /// The moment (N·m) at knee flexion `flexion_rad` and adduction `adduction_rad`.
    pub fn at(&self, flexion_rad: f64, adduction_rad: f64) -> f64 {
        match self {
            Self::Constant { abduction_nm } => *abduction_nm,
            Self::FlexionTable {
                flexion_deg,
                abduction_nm,
            } => interpolate(flexion_deg, abduction_nm, flexion_rad.to_degrees()),
            Self::Stiffness {
                stiffness_nm_per_deg,
                slack_adduction_deg,
            } => stiffness_nm_per_deg * (adduction_rad.to_degrees() - slack_adduction_deg).max(0.0),
        }
    }

    /// Whether [`AbductionMoment::at`] reads the adduction angle.
    pub fn needs_adduction(&self) -> bool {
        matches!(self, Self::Stiffness { .. })
    }
}

/// `y(x)` linear between the points `(xs, ys)` (`xs` increasing), constant beyond the ends.
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let last = xs.len() - 1;
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[last] {
        return ys[last];
    }
    let i = xs.partition_point(|&xi| xi <= x) - 1;
    let t = (x - xs[i]) / (xs[i + 1] - xs[i]);
    ys[i] + t * (ys[i + 1] - ys[i])
}

/// The file form.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct OrthosisFile {
    thigh_strap_m: f64,
    shank_strap_m: f64,
    moment: AbductionMoment,
}

/// An unloader knee orthosis (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Orthosis {
    /// The file it was read from (named in errors).
    pub source: PathBuf,
    /// Distance of the thigh strap above the knee centre, along the femur (m).
    pub thigh_strap_m: f64,
    /// Distance of the shank strap below the knee centre, along the tibia (m).
    pub shank_strap_m: f64,
    /// The abduction moment across the knee.
    pub moment: AbductionMoment,
}

/// The brace's loads on the two segments at one frame (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BraceLoads {
    /// The abduction moment across the knee (N·m).
    pub abduction_nm: f64,
    /// On the thigh: the strap's push and the pad's (lab frame).
    pub thigh: [Wrench; 2],
    /// On the shank: the strap's push and the pad's (lab frame).
    pub shank: [Wrench; 2],
}

impl Orthosis {
    /// Reads and checks `brace.toml` (module docs).
    pub fn read(path: &Path) -> Result<Self, OrthosisError> {
        let text = crate::io::text::read_text(path).map_err(|e| OrthosisError {
            path: path.to_path_buf(),
            key: "(file)".into(),
            reason: e.to_string(),
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and checks the TOML text; `source` names the file in errors.
    pub fn from_toml(text: &str, source: &Path) -> Result<Self, OrthosisError> {
        let err = |key: &str, reason: String| OrthosisError {
            path: source.to_path_buf(),
            key: key.into(),
            reason,
        };
        let file: OrthosisFile = toml::from_str(text).map_err(|e| {
            // toml's message names the unknown or missing key; its span gives the line.
            let line = crate::io::text::toml_error_line(text, &e);
            err(&format!("line {line}"), e.message().to_string())
        })?;
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(err(key, format!("{v} is not a positive finite number")))
            }
        };
        let non_negative = |key: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(err(
                    key,
                    format!("{v} N·m is not a finite moment ≥ 0 (a valgus brace only abducts)"),
                ))
            }
        };
        positive("thigh-strap-m", file.thigh_strap_m)?;
        positive("shank-strap-m", file.shank_strap_m)?;
        match &file.moment {
            AbductionMoment::Constant { abduction_nm } => {
                non_negative("moment.abduction-nm", *abduction_nm)?;
            }
            AbductionMoment::FlexionTable {
                flexion_deg,
                abduction_nm,
            } => {
                if flexion_deg.is_empty() || flexion_deg.len() != abduction_nm.len() {
                    return Err(err(
                        "moment.flexion-deg",
                        format!(
                            "{} flexions for {} moments: give as many, at least one",
                            flexion_deg.len(),
                            abduction_nm.len()
                        ),
                    ));
                }
                for (k, w) in flexion_deg.windows(2).enumerate() {
                    if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
                        return Err(err(
                            "moment.flexion-deg",
                            format!(
                                "entries {} and {} ({} and {}) are not finite and increasing",
                                k + 1,
                                k + 2,
                                w[0],
                                w[1]
                            ),
                        ));
                    }
                }
                if !flexion_deg[0].is_finite() {
                    return Err(err("moment.flexion-deg", "entry 1 is not finite".into()));
                }
                for &m in abduction_nm {
                    non_negative("moment.abduction-nm", m)?;
                }
            }
            AbductionMoment::Stiffness {
                stiffness_nm_per_deg,
                slack_adduction_deg,
            } => {
                if !(stiffness_nm_per_deg.is_finite() && *stiffness_nm_per_deg >= 0.0) {
                    return Err(err(
                        "moment.stiffness-nm-per-deg",
                        format!("{stiffness_nm_per_deg} is not a finite stiffness ≥ 0"),
                    ));
                }
                if !(slack_adduction_deg.is_finite() && slack_adduction_deg.abs() < 45.0) {
                    return Err(err(
                        "moment.slack-adduction-deg",
                        format!("{slack_adduction_deg}° is not a finite angle within ±45°"),
                    ));
                }
            }
        }
        Ok(Self {
            source: source.to_path_buf(),
            thigh_strap_m: file.thigh_strap_m,
            shank_strap_m: file.shank_strap_m,
            moment: file.moment,
        })
    }

    /// A strap must press on its segment: `thigh-strap-m` below the thigh's length (hip to
    /// knee centre) and `shank-strap-m` below the shank's (knee to ankle centre).
    pub fn check_segments(
        &self,
        thigh_length_m: f64,
        shank_length_m: f64,
    ) -> Result<(), OrthosisError> {
        for (key, strap, segment, length) in [
            ("thigh-strap-m", self.thigh_strap_m, "thigh", thigh_length_m),
            ("shank-strap-m", self.shank_strap_m, "shank", shank_length_m),
        ] {
            if strap >= length {
                return Err(OrthosisError {
                    path: self.source.clone(),
                    key: key.into(),
                    reason: format!(
                        "the strap at {strap} m from the knee is outside the {segment}, which is \
                         {length:.3} m long"
                    ),
                });
            }
        }
        Ok(())
    }

    /// The brace's loads at one frame (module docs) with the moment `abduction_nm`; `None`
    /// when it is 0 (no load at all).
    pub fn loads(
        &self,
        thigh: &Q,
        shank: &Q,
        side: Side,
        abduction_nm: f64,
    ) -> Result<Option<BraceLoads>, MskError> {
        if abduction_nm == 0.0 {
            return Ok(None);
        }
        let lateral = |q: &Q| -> Result<Vector3<f64>, MskError> {
            let frame = q.frame()?;
            Ok(frame.rotation * Vector3::z() * side.lateral_z())
        };
        let axis = |q: &Q| q.v_m().normalize();
        let pair = |knee: Vector3<f64>, strap: Vector3<f64>, force: Vector3<f64>| {
            [
                Wrench {
                    force_n: force,
                    point_m: strap,
                    moment_nm: Vector3::zeros(),
                },
                Wrench {
                    force_n: -force,
                    point_m: knee,
                    moment_nm: Vector3::zeros(),
                },
            ]
        };
        let (a, b) = (self.thigh_strap_m, self.shank_strap_m);
        let thigh_knee = thigh.r_d_m();
        let shank_knee = shank.r_p_m();
        Ok(Some(BraceLoads {
            abduction_nm,
            thigh: pair(
                thigh_knee,
                thigh_knee + axis(thigh) * a,
                lateral(thigh)? * (abduction_nm / a),
            ),
            shank: pair(
                shank_knee,
                shank_knee - axis(shank) * b,
                lateral(shank)? * (abduction_nm / b),
            ),
        }))
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    use super::*;
    use crate::msk::segment::SegmentParameters;

    fn read(text: &str) -> Result<Orthosis, OrthosisError> {
        Orthosis::from_toml(text, Path::new("brace.toml"))
    }

    const CONSTANT: &str = "thigh-strap-m = 0.18\nshank-strap-m = 0.16\n\
                            [moment]\nkind = \"constant\"\nabduction-nm = 10.0\n";

    #[test]
    fn bad_files_name_the_file_and_the_key() {
        let e = read(&CONSTANT.replace("shank-strap-m", "shank-strp-m")).unwrap_err();
        let s = e.to_string();
        assert!(
            s.starts_with("brace.toml:") && s.contains("shank-strp-m"),
            "{s}"
        );
        let e = read(&CONSTANT.replace("10.0", "nan")).unwrap_err();
        assert_eq!(e.key, "moment.abduction-nm");
        assert!(e.to_string().contains("NaN"), "{e}");
        let e = read(&CONSTANT.replace("10.0", "-2.0")).unwrap_err();
        assert_eq!(e.key, "moment.abduction-nm");
        let e = read(&CONSTANT.replace("0.18", "-0.1")).unwrap_err();
        assert_eq!(e.key, "thigh-strap-m");
        let e = read(&CONSTANT.replace("abduction-nm", "abduction-Nm")).unwrap_err();
        assert!(e.to_string().contains("abduction-Nm"), "{e}");
        let e = read(&format!("{CONSTANT}extra = 1\n")).unwrap_err();
        assert!(e.to_string().contains("extra"), "{e}");
        let brace = read(CONSTANT).unwrap();
        let e = brace.check_segments(0.40, 0.15).unwrap_err();
        assert_eq!(e.key, "shank-strap-m");
        assert!(e.to_string().contains("outside the shank"), "{e}");
        brace.check_segments(0.40, 0.40).unwrap();
        let table = "thigh-strap-m = 0.2\nshank-strap-m = 0.2\n[moment]\nkind = \"flexion-table\"\n\
                     flexion-deg = [0.0, 60.0, 30.0]\nabduction-nm = [1.0, 2.0, 3.0]\n";
        assert_eq!(read(table).unwrap_err().key, "moment.flexion-deg");
    }

    #[test]
    fn the_three_moment_laws() {
        let table = "thigh-strap-m = 0.2\nshank-strap-m = 0.2\n[moment]\nkind = \"flexion-table\"\n\
                     flexion-deg = [0.0, 60.0]\nabduction-nm = [10.0, 4.0]\n";
        let m = read(table).unwrap().moment;
        assert!((m.at(-0.1, 0.0) - 10.0).abs() < 1e-12);
        assert!((m.at(30f64.to_radians(), 0.0) - 7.0).abs() < 1e-12);
        assert!((m.at(2.0, 0.0) - 4.0).abs() < 1e-12);
        let spring = "thigh-strap-m = 0.2\nshank-strap-m = 0.2\n[moment]\nkind = \"stiffness\"\n\
                      stiffness-nm-per-deg = 2.0\nslack-adduction-deg = -3.0\n";
        let m = read(spring).unwrap().moment;
        assert!(m.needs_adduction());
        assert!((m.at(0.0, 2f64.to_radians()) - 10.0).abs() < 1e-12);
        assert!(
            m.at(0.0, -5f64.to_radians()).abs() < 1e-300,
            "slack straps push nothing"
        );
    }

    /// A segment of length `length_m` with its SCS at `pose`.
    fn segment(pose: Isometry3<f64>, length_m: f64) -> Q {
        let right = std::f64::consts::FRAC_PI_2;
        let params = SegmentParameters::new(length_m, right, right, right).unwrap();
        Q::from_frame(&pose, &params)
    }

    #[test]
    fn each_segment_gets_a_pure_abduction_couple_of_m() {
        let rotation = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let knee = Vector3::new(0.1, 0.2, 0.5);
        let shank = segment(
            Isometry3::from_parts(Translation3::from(knee), rotation),
            0.4,
        );
        // The thigh's SCS origin is its proximal end, 0.42 m up its own (tilted) axis.
        let thigh_rotation = rotation * UnitQuaternion::from_euler_angles(0.05, 0.0, -0.3);
        let up = thigh_rotation * Vector3::y();
        let thigh = segment(
            Isometry3::from_parts(Translation3::from(knee + up * 0.42), thigh_rotation),
            0.42,
        );
        let brace = read(CONSTANT).unwrap();
        for side in [Side::Right, Side::Left] {
            let loads = brace.loads(&thigh, &shank, side, 10.0).unwrap().unwrap();
            let couple = |pair: &[Wrench; 2]| {
                let f: Vector3<f64> = pair.iter().map(|w| w.force_n).sum();
                let m: Vector3<f64> = pair
                    .iter()
                    .map(|w| (w.point_m - knee).cross(&w.force_n))
                    .sum();
                (f, m)
            };
            let (f, m) = couple(&loads.shank);
            assert!(f.norm() < 1e-12);
            // In the tibia frame: −M X on a right leg (KAM falls by M), +M X on a left one.
            let local = shank.frame().unwrap().rotation.inverse() * m;
            let expected = Vector3::x() * (-10.0 * side.lateral_z());
            assert!((local - expected).norm() < 1e-12, "{side:?}: {local}");
            let (f, m) = couple(&loads.thigh);
            assert!(f.norm() < 1e-12);
            let local = thigh.frame().unwrap().rotation.inverse() * m;
            assert!((local + expected).norm() < 1e-12, "{side:?}: {local}");
            // Strap forces M/a and M/b.
            assert!((loads.thigh[0].force_n.norm() - 10.0 / 0.18).abs() < 1e-12);
            assert!((loads.shank[0].force_n.norm() - 10.0 / 0.16).abs() < 1e-12);
        }
        assert!(
            brace
                .loads(&thigh, &shank, Side::Right, 0.0)
                .unwrap()
                .is_none()
        );
    }
}
