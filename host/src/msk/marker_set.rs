//! Marker sets as data: which of a trial's labels play which role in path (a)
//! ([`crate::msk::from_markers`]), read from a `markers.toml` or taken from the built-in sets,
//! and resolved against a trial's labels into [`MarkerLabels`].
//!
//! # `markers.toml`
//! Every key is kebab-case and unknown keys are errors. `{S}` in a label stands for the leg's
//! initial (`R` or `L`); pelvis labels are written as they are.
//!
//! ```toml
//! name = "my-lab"                      # shown in notes and errors
//! description = "optional"
//! [pelvis]
//! right-asis = "RASI"                  # required
//! left-asis = "LASI"                   # required
//! right-psis = "RPSI"                  # optional with `sacrum`
//! left-psis = "LPSI"
//! sacrum = "SACR"                      # optional
//! [leg]
//! thigh = ["{S}THI", "{S}THAP", "{S}THAD"]  # a cluster: three or more markers on the segment
//! shank = ["{S}TIB", "{S}TIAP", "{S}TIAD"]
//! foot = ["{S}HEE", "{S}TOE", "{S}FMH", "{S}VMH"]
//! heel = "{S}HEE"                      # the foot's anterior direction runs heel → toes
//! toes = ["{S}FMH", "{S}VMH"]          # their mid-point is the foot's distal end
//! knee-lateral = "{S}KNE"              # optional anatomical landmarks (not used by path (a))
//! knee-medial = "{S}KNM"
//! knee-axis = "{S}KAX"
//! ankle-lateral = "{S}ANK"
//! ankle-medial = "{S}MED"
//! ```
//!
//! # Built-in sets ([`MarkerSet::builtins`], in this order)
//! `grand-challenge` (JW's clusters, Fregly et al. 2012), `cgm2` (the Conventional Gait Model
//! 2.x thigh and shank clusters, Leboeuf et al. 2019) and `plug-in-gait` (lower body: its thigh,
//! shank and foot have two markers each, so path (a) refuses it and says why). Without a set
//! given, the first built-in set that resolves on the trial is used.
//!
//! # Resolution ([`MarkerSet::resolve`])
//! - **Subject prefix.** Vicon Nexus writes `JW:RAsis` for subject JW. The prefix (everything up
//!   to the last `:`) under which most of the set's labels are found is used, and a note says so.
//! - **Fallbacks**, each with a note: no sacrum marker: the pelvis is tracked by the two ASIS and
//!   two PSIS (the sacrum marker sits at the PSIS mid-point, which is what the Harrington 2007
//!   regression and the pelvis frame use); no PSIS but a sacrum: the sacrum stands for the PSIS
//!   mid-point (the Plug-in Gait convention); a cluster with some markers missing: the markers
//!   present, if three or more (any three non-collinear markers fix a rigid body's pose; the
//!   reference frame's pose check refuses collinear ones); one toe marker of two: that one.
//! - **Missing roles** give [`MissingMarkers`]: each role once, the label expected, the trial's
//!   labels that look like it (same letters in another case, another prefix, or containing
//!   it), and how to map them.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::Side;
use crate::io::trial::Markers;

/// The built-in sets' files, in the order they are tried.
const BUILTIN: [&str; 3] = [
    include_str!("marker_set/grand-challenge.toml"),
    include_str!("marker_set/cgm2.toml"),
    include_str!("marker_set/plug-in-gait.toml"),
];

/// Markers a cluster needs to give a segment's pose.
pub const CLUSTER_MIN: usize = 3;

/// The labels path (a) needs, as the trial spells them ([`crate::msk::marker_set`] resolves a
/// marker set into them).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerLabels {
    /// Right ASIS, left ASIS, right PSIS, left PSIS.
    pub pelvis_landmarks: [String; 4],
    /// Further pelvis cluster markers (e.g. the sacrum).
    pub pelvis_extra: Vec<String>,
    /// Thigh cluster.
    pub thigh: Vec<String>,
    /// Shank cluster.
    pub shank: Vec<String>,
    /// Foot cluster.
    pub foot: Vec<String>,
    /// Heel marker (for the foot's anterior direction).
    pub heel: String,
    /// Medial and lateral toe markers (their mid-point is the foot's distal endpoint; the same
    /// label twice when the set has one toe marker).
    pub toes: [String; 2],
    /// The marker set's name.
    pub set: String,
    /// What resolving the set did (prefix stripped, fallbacks), one sentence each.
    pub notes: Vec<String>,
}

impl MarkerLabels {
    /// The Grand Challenge (JW) marker set of one leg: `RAsis`, `LAsis`, `RPsis`, `LPsis`,
    /// `Sacral`; `{S}ThighSuperior/Inferior/Lateral`; `{S}ShankSuperior/Inferior/Lateral`;
    /// `{S}Heel`, `{S}Toe`, `{S}MidfootMedial/Lateral/Superior`, `{S}Hindfoot`,
    /// `{S}ToeMedial/Lateral` with `S` = `R` or `L`.
    pub fn grand_challenge(side: Side) -> Self {
        let s = side.initial();
        let names = |list: &[&str]| list.iter().map(|n| format!("{s}{n}")).collect::<Vec<_>>();
        Self {
            pelvis_landmarks: ["RAsis", "LAsis", "RPsis", "LPsis"].map(String::from),
            pelvis_extra: vec!["Sacral".into()],
            thigh: names(&["ThighSuperior", "ThighInferior", "ThighLateral"]),
            shank: names(&["ShankSuperior", "ShankInferior", "ShankLateral"]),
            foot: names(&[
                "Heel",
                "Toe",
                "MidfootMedial",
                "MidfootLateral",
                "MidfootSuperior",
                "Hindfoot",
                "ToeMedial",
                "ToeLateral",
            ]),
            heel: format!("{s}Heel"),
            toes: [format!("{s}ToeMedial"), format!("{s}ToeLateral")],
            set: "grand-challenge".into(),
            notes: Vec::new(),
        }
    }
}

/// A marker set (module docs for the file).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct MarkerSet {
    /// Its name.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: Option<String>,
    /// The pelvis landmarks.
    pub pelvis: PelvisRoles,
    /// One leg's markers (`{S}` = `R` or `L`).
    pub leg: LegRoles,
}

/// The pelvis's labels.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct PelvisRoles {
    /// Right anterior superior iliac spine.
    pub right_asis: String,
    /// Left anterior superior iliac spine.
    pub left_asis: String,
    /// Right posterior superior iliac spine.
    #[serde(default)]
    pub right_psis: Option<String>,
    /// Left posterior superior iliac spine.
    #[serde(default)]
    pub left_psis: Option<String>,
    /// Sacrum (between the PSIS).
    #[serde(default)]
    pub sacrum: Option<String>,
}

/// One leg's labels, `{S}` for the side's initial.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct LegRoles {
    /// Thigh cluster.
    pub thigh: Vec<String>,
    /// Shank cluster.
    pub shank: Vec<String>,
    /// Foot cluster.
    pub foot: Vec<String>,
    /// Heel.
    pub heel: String,
    /// Toe markers: their mid-point is the foot's distal end.
    pub toes: Vec<String>,
    /// Lateral femoral epicondyle.
    #[serde(default)]
    pub knee_lateral: Option<String>,
    /// Medial femoral epicondyle.
    #[serde(default)]
    pub knee_medial: Option<String>,
    /// Knee-axis wand (Plug-in Gait KAX).
    #[serde(default)]
    pub knee_axis: Option<String>,
    /// Lateral malleolus.
    #[serde(default)]
    pub ankle_lateral: Option<String>,
    /// Medial malleolus.
    #[serde(default)]
    pub ankle_medial: Option<String>,
}

/// A `markers.toml` that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum MarkerSetError {
    /// The file cannot be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not a marker set (TOML syntax, an unknown or missing key).
    #[error("{}: {message}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// The TOML reader's message (line and key).
        message: String,
    },
    /// No built-in set of that name.
    #[error("no built-in marker set `{0}` (built in: grand-challenge, cgm2, plug-in-gait)")]
    Unknown(String),
}

/// One role the trial has no marker for.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingRole {
    /// The role (`right ASIS`, `right thigh cluster`, …).
    pub role: String,
    /// The labels the set expects for it, with the subject prefix, that the trial lacks.
    pub labels: Vec<String>,
    /// For a cluster: the labels present (fewer than [`CLUSTER_MIN`]).
    pub present: Vec<String>,
    /// The trial's labels that look like the missing ones.
    pub similar: Vec<String>,
}

/// The roles of a set that a trial cannot fill (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MissingMarkers {
    /// The set's name.
    pub set: String,
    /// The subject prefix used, if any.
    pub prefix: String,
    /// Each role once.
    pub missing: Vec<MissingRole>,
}

impl fmt::Display for MissingMarkers {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let with = if self.prefix.is_empty() {
            String::new()
        } else {
            format!(" (labels prefixed `{}`)", self.prefix)
        };
        write!(
            f,
            "the trial lacks {} role(s) of the {} marker set{with}:",
            self.missing.len(),
            self.set
        )?;
        let quote = |v: &[String]| {
            v.iter()
                .map(|l| format!("`{l}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for m in &self.missing {
            write!(f, "\n  - {}: ", m.role)?;
            if m.role.ends_with("cluster") {
                write!(f, "{} of the {CLUSTER_MIN} markers needed", m.present.len())?;
                if !m.present.is_empty() {
                    write!(f, " ({})", quote(&m.present))?;
                }
                if !m.labels.is_empty() {
                    write!(f, ", no {}", quote(&m.labels))?;
                }
            } else {
                write!(f, "no {}", quote(&m.labels))?;
            }
            if !m.similar.is_empty() {
                write!(f, "; the trial has {}", quote(&m.similar))?;
            }
        }
        write!(
            f,
            "\nmap the trial's own labels to these roles in a markers.toml (README, \"Marker \
             sets\") and pass it with --marker-set FILE, or choose a built-in set \
             (grand-challenge, cgm2, plug-in-gait)"
        )
    }
}

impl std::error::Error for MissingMarkers {}

/// Whether `present` looks like the missing label `wanted`: equal but for case or a prefix, or
/// one contains the other (case-insensitive, at least three letters).
fn looks_like(present: &str, wanted: &str) -> bool {
    let bare = |s: &str| s.rsplit(':').next().unwrap_or(s).to_ascii_lowercase();
    let (p, w) = (bare(present), bare(wanted));
    p == w || (w.len() >= 3 && p.contains(&w)) || (p.len() >= 3 && w.contains(&p))
}

impl MarkerSet {
    /// The built-in sets, in the order they are tried (module docs).
    pub fn builtins() -> Vec<Self> {
        BUILTIN
            .iter()
            .filter_map(|text| toml::from_str(text).ok())
            .collect()
    }

    /// The built-in set called `name`.
    pub fn builtin(name: &str) -> Result<Self, MarkerSetError> {
        Self::builtins()
            .into_iter()
            .find(|s| s.name == name)
            .ok_or_else(|| MarkerSetError::Unknown(name.to_owned()))
    }

    /// A built-in set's name, or else a `markers.toml` file.
    pub fn named_or_read(name_or_path: &Path) -> Result<Self, MarkerSetError> {
        match name_or_path.to_str() {
            Some(name) if !name_or_path.exists() && !name.contains(['/', '\\', '.']) => {
                Self::builtin(name)
            }
            _ => Self::read(name_or_path),
        }
    }

    /// Reads a `markers.toml`.
    pub fn read(path: &Path) -> Result<Self, MarkerSetError> {
        let text = crate::io::text::read_text(path).map_err(|source| MarkerSetError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        toml::from_str(&text).map_err(|e| MarkerSetError::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Every label the set names for `side`, `{S}` replaced.
    fn labels(&self, side: Side) -> Vec<String> {
        let s = |l: &String| l.replace("{S}", side.initial());
        let p = &self.pelvis;
        let l = &self.leg;
        [&p.right_asis, &p.left_asis]
            .into_iter()
            .chain(p.right_psis.iter())
            .chain(p.left_psis.iter())
            .chain(p.sacrum.iter())
            .chain(&l.thigh)
            .chain(&l.shank)
            .chain(&l.foot)
            .chain(std::iter::once(&l.heel))
            .chain(&l.toes)
            .map(s)
            .collect()
    }

    /// The prefix (`""` or up to a `:`) under which most of the set's labels are in `markers`.
    fn prefix(&self, markers: &Markers, side: Side) -> String {
        let wanted = self.labels(side);
        let mut prefixes: Vec<String> = vec![String::new()];
        for l in &markers.labels {
            if let Some(i) = l.rfind(':') {
                let p = &l[..=i];
                if !prefixes.iter().any(|q| q == p) {
                    prefixes.push(p.to_owned());
                }
            }
        }
        let score = |p: &String| {
            wanted
                .iter()
                .filter(|w| markers.index_of(&format!("{p}{w}")).is_some())
                .count()
        };
        let mut best = (0, String::new());
        for p in prefixes {
            let n = score(&p);
            if n > best.0 {
                best = (n, p);
            }
        }
        best.1
    }

    /// The labels of `side` in `markers` (module docs): prefix, fallbacks and their notes, or
    /// every role that cannot be filled.
    pub fn resolve(&self, markers: &Markers, side: Side) -> Result<MarkerLabels, MissingMarkers> {
        let prefix = self.prefix(markers, side);
        let mut notes = Vec::new();
        if !prefix.is_empty() {
            notes.push(format!(
                "marker labels carry the subject prefix `{prefix}`: the {} set's labels matched \
                 with it",
                self.name
            ));
        }
        let mut missing: Vec<MissingRole> = Vec::new();
        let full = |l: &str| format!("{prefix}{}", l.replace("{S}", side.initial()));
        let has = |l: &String| markers.index_of(l).is_some();
        let similar = |wanted: &[String]| -> Vec<String> {
            let mut v: Vec<String> = markers
                .labels
                .iter()
                .filter(|p| wanted.iter().any(|w| looks_like(p, w)))
                .cloned()
                .collect();
            v.dedup();
            v.truncate(6);
            v
        };
        let single = |role: String, label: &str, missing: &mut Vec<MissingRole>| {
            let l = full(label);
            if has(&l) {
                Some(l)
            } else {
                let labels = vec![l];
                missing.push(MissingRole {
                    role,
                    similar: similar(&labels),
                    labels,
                    present: Vec::new(),
                });
                None
            }
        };
        let p = &self.pelvis;
        let r_asis = single("right ASIS".into(), &p.right_asis, &mut missing);
        let l_asis = single("left ASIS".into(), &p.left_asis, &mut missing);
        let opt = |l: &Option<String>| l.as_deref().map(full).filter(|l| has(l));
        let (r_psis, l_psis, sacrum) = (opt(&p.right_psis), opt(&p.left_psis), opt(&p.sacrum));
        let (psis, extra) = match (r_psis, l_psis, sacrum) {
            (Some(r), Some(l), s) => {
                if s.is_none() {
                    notes.push(format!(
                        "no sacrum marker{}: the pelvis is tracked by the two ASIS and two PSIS \
                         (the sacrum sits at the PSIS mid-point, all the hip regression uses)",
                        p.sacrum
                            .as_deref()
                            .map_or(String::new(), |s| format!(" `{}`", full(s)))
                    ));
                }
                (Some([r, l]), s.into_iter().collect())
            }
            (r, l, Some(s)) => {
                notes.push(format!(
                    "no {} PSIS marker: the sacrum `{s}` stands for the PSIS mid-point \
                     (the Plug-in Gait convention)",
                    match (&r, &l) {
                        (None, None) => "",
                        (None, _) => "right",
                        _ => "left",
                    }
                ));
                (Some([s.clone(), s]), Vec::new())
            }
            _ => {
                let labels: Vec<String> = [&p.right_psis, &p.left_psis, &p.sacrum]
                    .into_iter()
                    .flatten()
                    .map(|l| full(l))
                    .filter(|l| !has(l))
                    .collect();
                missing.push(MissingRole {
                    role: "PSIS (both) or sacrum".into(),
                    similar: similar(&labels),
                    labels,
                    present: Vec::new(),
                });
                (None, Vec::new())
            }
        };
        let leg = &self.leg;
        let side_name = side.name();
        let mut cluster = |name: &str, labels: &[String], missing: &mut Vec<MissingRole>| {
            let all: Vec<String> = labels.iter().map(|l| full(l)).collect();
            let (present, absent): (Vec<String>, Vec<String>) =
                all.iter().cloned().partition(|l| has(l));
            if present.len() >= CLUSTER_MIN {
                if !absent.is_empty() {
                    notes.push(format!(
                        "the {side_name} {name} cluster uses {} of its {} markers ({} missing)",
                        present.len(),
                        all.len(),
                        absent.join(", ")
                    ));
                }
                present
            } else {
                missing.push(MissingRole {
                    role: format!("{side_name} {name} cluster"),
                    similar: similar(&absent),
                    labels: absent,
                    present,
                });
                Vec::new()
            }
        };
        let thigh = cluster("thigh", &leg.thigh, &mut missing);
        let shank = cluster("shank", &leg.shank, &mut missing);
        let foot = cluster("foot", &leg.foot, &mut missing);
        let heel = single(format!("{side_name} heel"), &leg.heel, &mut missing);
        let toes_all: Vec<String> = leg.toes.iter().map(|l| full(l)).collect();
        let toes: Vec<String> = toes_all.iter().filter(|l| has(l)).cloned().collect();
        let toes = match toes.as_slice() {
            [] => {
                missing.push(MissingRole {
                    role: format!("{side_name} toe"),
                    similar: similar(&toes_all),
                    labels: toes_all,
                    present: Vec::new(),
                });
                None
            }
            [one] => {
                if toes_all.len() > 1 {
                    notes.push(format!(
                        "only the toe marker `{one}` of {}: it is the foot's distal end",
                        toes_all.join(", ")
                    ));
                }
                Some([one.clone(), one.clone()])
            }
            [a, b, ..] => Some([a.clone(), b.clone()]),
        };
        match (r_asis, l_asis, psis, heel, toes) {
            (Some(ra), Some(la), Some([rp, lp]), Some(heel), Some(toes)) if missing.is_empty() => {
                Ok(MarkerLabels {
                    pelvis_landmarks: [ra, la, rp, lp],
                    pelvis_extra: extra,
                    thigh,
                    shank,
                    foot,
                    heel,
                    toes,
                    set: self.name.clone(),
                    notes,
                })
            }
            _ => Err(MissingMarkers {
                set: self.name.clone(),
                prefix,
                missing,
            }),
        }
    }
}

/// The labels of `side` from `set`, or without one from the first built-in set that resolves
/// (module docs); when none does, the error of the set with the fewest missing roles.
pub fn resolve(
    markers: &Markers,
    set: Option<&MarkerSet>,
    side: Side,
) -> Result<MarkerLabels, MissingMarkers> {
    if let Some(set) = set {
        return set.resolve(markers, side);
    }
    let mut best: Option<MissingMarkers> = None;
    for set in MarkerSet::builtins() {
        match set.resolve(markers, side) {
            Ok(labels) => return Ok(labels),
            Err(e) => {
                if best
                    .as_ref()
                    .is_none_or(|b| e.missing.len() < b.missing.len())
                {
                    best = Some(e);
                }
            }
        }
    }
    Err(best.unwrap_or(MissingMarkers {
        set: "built-in".into(),
        prefix: String::new(),
        missing: Vec::new(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn markers(labels: &[&str]) -> Markers {
        Markers {
            labels: labels.iter().map(|s| s.to_string()).collect(),
            rate_hz: 100.0,
            frame_count: 1,
            positions_m: vec![[0.0; 3]; labels.len()],
        }
    }

    const GC_RIGHT: [&str; 20] = [
        "RAsis",
        "LAsis",
        "RPsis",
        "LPsis",
        "Sacral",
        "RThighSuperior",
        "RThighInferior",
        "RThighLateral",
        "RShankSuperior",
        "RShankInferior",
        "RShankLateral",
        "RHeel",
        "RToe",
        "RMidfootMedial",
        "RMidfootLateral",
        "RMidfootSuperior",
        "RHindfoot",
        "RToeMedial",
        "RToeLateral",
        "LHeel",
    ];

    #[test]
    fn builtins_parse_and_the_grand_challenge_set_is_todays() {
        let sets = MarkerSet::builtins();
        let names: Vec<&str> = sets.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["grand-challenge", "cgm2", "plug-in-gait"]);
        for side in Side::BOTH {
            let gc = MarkerSet::builtin("grand-challenge").unwrap();
            let names: Vec<String> = GC_RIGHT[..19]
                .iter()
                .map(|l| {
                    if l.starts_with('R') && !l.contains("Asis") && !l.contains("Psis") {
                        format!("{}{}", side.initial(), &l[1..])
                    } else {
                        (*l).to_string()
                    }
                })
                .collect();
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            let labels = gc.resolve(&markers(&refs), side).unwrap();
            let old = MarkerLabels::grand_challenge(side);
            assert_eq!(labels.pelvis_landmarks, old.pelvis_landmarks);
            assert_eq!(labels.pelvis_extra, old.pelvis_extra);
            assert_eq!(
                (&labels.thigh, &labels.shank, &labels.foot),
                (&old.thigh, &old.shank, &old.foot)
            );
            assert_eq!((&labels.heel, &labels.toes), (&old.heel, &old.toes));
            assert!(labels.notes.is_empty(), "{:?}", labels.notes);
        }
        let e = MarkerSet::builtin("vicon").unwrap_err().to_string();
        assert!(e.contains("no built-in marker set `vicon`"), "{e}");
    }

    /// jw_stairupf1's case: a subject prefix, no sacrum and two foot markers fewer.
    #[test]
    fn prefix_and_fallbacks_are_taken_and_noted() {
        let labels: Vec<String> = GC_RIGHT
            .iter()
            .filter(|l| !["Sacral", "RMidfootMedial", "RMidfootLateral"].contains(l))
            .map(|l| format!("JW:{l}"))
            .chain(["synch_bar:synch_bar1".to_string()])
            .collect();
        let refs: Vec<&str> = labels.iter().map(String::as_str).collect();
        let m = markers(&refs);
        let r = resolve(&m, None, Side::Right).unwrap();
        assert_eq!(r.set, "grand-challenge");
        assert_eq!(r.pelvis_landmarks[0], "JW:RAsis");
        assert!(r.pelvis_extra.is_empty());
        assert_eq!(r.foot.len(), 6);
        let notes = r.notes.join("\n");
        assert!(notes.contains("subject prefix `JW:`"), "{notes}");
        assert!(notes.contains("no sacrum marker `JW:Sacral`"), "{notes}");
        assert!(
            notes.contains(
                "the right foot cluster uses 6 of its 8 markers (JW:RMidfootMedial, \
                 JW:RMidfootLateral missing)"
            ),
            "{notes}"
        );
        // Sacrum for the PSIS (Plug-in Gait), one toe marker.
        let cgm = MarkerSet::builtin("cgm2").unwrap();
        let m = markers(&[
            "RASI", "LASI", "SACR", "RTHI", "RTHAP", "RTHAD", "RTIB", "RTIAP", "RTIAD", "RHEE",
            "RTOE", "RFMH",
        ]);
        let r = cgm.resolve(&m, Side::Right).unwrap();
        assert_eq!(r.pelvis_landmarks[2..], ["SACR", "SACR"]);
        assert_eq!(r.toes, ["RFMH", "RFMH"]);
        assert_eq!(r.foot, ["RHEE", "RTOE", "RFMH"]);
        let notes = r.notes.join("\n");
        assert!(notes.contains("the sacrum `SACR` stands for"), "{notes}");
        assert!(notes.contains("only the toe marker `RFMH`"), "{notes}");
    }

    /// Each missing role once, look-alike labels shown, and how to map them.
    #[test]
    fn missing_roles_are_named_once_with_look_alikes() {
        let m = markers(&[
            "A22:rasis",
            "A22:LASI",
            "A22:SACR",
            "A22:RTHI",
            "A22:RKNE",
            "A22:RTIB",
            "A22:RANK",
            "A22:RHEE",
            "A22:RTOE",
        ]);
        let e = resolve(&m, None, Side::Right).unwrap_err();
        let text = e.to_string();
        // Plug-in Gait fits best (fewest roles missing) and names its roles.
        assert_eq!(e.set, "plug-in-gait", "{text}");
        assert_eq!(e.prefix, "A22:");
        let roles: Vec<&str> = e.missing.iter().map(|m| m.role.as_str()).collect();
        assert_eq!(
            roles,
            [
                "right ASIS",
                "right thigh cluster",
                "right shank cluster",
                "right foot cluster"
            ],
            "{text}"
        );
        assert!(
            text.contains("right ASIS: no `A22:RASI`; the trial has `A22:rasis`"),
            "{text}"
        );
        assert!(
            text.contains(
                "right thigh cluster: 2 of the 3 markers needed (`A22:RTHI`, `A22:RKNE`)\n"
            ),
            "{text}"
        );
        assert!(text.contains("--marker-set FILE"), "{text}");
        for role in roles {
            assert_eq!(text.matches(&format!("- {role}:")).count(), 1, "{text}");
        }
    }

    #[test]
    fn markers_toml_denies_unknown_keys_and_reads_a_lab_set() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("markers.toml");
        std::fs::write(
            &path,
            "\u{feff}name = \"lab\"\r\n[pelvis]\r\nright-asis = \"R.ASIS\"\r\nleft-asis = \"L.ASIS\"\r\n\
             sacrum = \"V.SACR\"\r\n[leg]\r\nthigh = [\"{S}.T1\", \"{S}.T2\", \"{S}.T3\"]\r\n\
             shank = [\"{S}.S1\", \"{S}.S2\", \"{S}.S3\"]\r\nfoot = [\"{S}.HEEL\", \"{S}.TOE\", \"{S}.MT5\"]\r\n\
             heel = \"{S}.HEEL\"\r\ntoes = [\"{S}.TOE\"]\r\n",
        )
        .unwrap();
        let set = MarkerSet::named_or_read(&path).unwrap();
        let m = markers(&[
            "R.ASIS", "L.ASIS", "V.SACR", "L.T1", "L.T2", "L.T3", "L.S1", "L.S2", "L.S3", "L.HEEL",
            "L.TOE", "L.MT5",
        ]);
        let r = set.resolve(&m, Side::Left).unwrap();
        assert_eq!(r.thigh, ["L.T1", "L.T2", "L.T3"]);
        assert_eq!(r.toes, ["L.TOE", "L.TOE"]);
        std::fs::write(
            &path,
            "name = \"lab\"\n[pelvis]\nright-asis = \"A\"\nleft-asis = \"B\"\nright-asi = \"C\"\n\
             [leg]\nthigh = []\nshank = []\nfoot = []\nheel = \"H\"\ntoes = []\n",
        )
        .unwrap();
        let e = MarkerSet::read(&path).unwrap_err().to_string();
        assert!(e.contains("markers.toml") && e.contains("right-asi"), "{e}");
        assert_eq!(
            MarkerSet::named_or_read(Path::new("cgm2")).unwrap().name,
            "cgm2"
        );
    }
}
