//! OpenSim marker sets: model markers, each fixed to a body at a location in the body frame.
//!
//! # What is read
//! A `<MarkerSet>` element found as the document root (`DM_markers.xml`), inside
//! `<OpenSimDocument>` (`gait2392_Scale_MarkerSet.xml`), or inside a `<Model>` (a model file's
//! own marker set). Each `<Marker name="…">` gives
//! - its body: `<body>` (OpenSim 3 files) or `<socket_parent_frame>` (OpenSim 4: a path such as
//!   `/bodyset/pelvis` or `../bodyset/pelvis`, of which the last segment is the body);
//! - `<location>`: three numbers, metres, in the body frame (required);
//! - `<fixed>`: whether marker placement may move it (`false` when absent).
//!
//! Marker sets are read whatever the document version: their layout did not change.
//! Errors name the file and the line of the marker ([`OsimError::Invalid`]).
//!
//! # Labels
//! Model markers and trial labels often differ only in separators: `DM_markers.xml` writes
//! `R.Knee.Lateral` where `DM_ngait_og1_new.trc` has `R_Knee_Lateral`.
//! [`MarkerSet::matched_to`] renames the markers to the trial's labels, treating `.` and `_` as
//! the same character (an exact match wins), and leaves out the markers the trial does not have.

use std::path::{Path, PathBuf};

use super::OsimError;
use super::fields::{Ctx, last_segment};
use super::xml::Element;

/// One model marker.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Marker name (the label it is matched to in a trial).
    pub name: String,
    /// The body it is fixed to (or the ground's name).
    pub body: String,
    /// Location in the body frame (m).
    pub location_m: [f64; 3],
    /// Whether marker placement must leave it where it is.
    pub fixed: bool,
    /// Line of the `<Marker>` element.
    pub line: usize,
}

/// A set of model markers, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerSet {
    /// The set's name attribute (may be empty).
    pub name: String,
    /// The file it was read from.
    pub source: PathBuf,
    /// The markers in file order; names are unique.
    pub markers: Vec<Marker>,
}

impl MarkerSet {
    /// The marker called `name`.
    pub fn marker(&self, name: &str) -> Option<&Marker> {
        self.markers.iter().find(|m| m.name == name)
    }

    /// The markers fixed to `body`, in file order.
    pub fn on_body<'a>(&'a self, body: &'a str) -> impl Iterator<Item = &'a Marker> + 'a {
        self.markers.iter().filter(move |m| m.body == body)
    }

    /// The markers that `labels` (a trial's) contain, renamed to those labels (module docs), and
    /// the names of the markers left out.
    pub fn matched_to(&self, labels: &[String]) -> (MarkerSet, Vec<String>) {
        let normalise = |s: &str| s.replace('.', "_");
        let mut kept = Vec::new();
        let mut left_out = Vec::new();
        for m in &self.markers {
            let label = labels.iter().find(|l| **l == m.name).or_else(|| {
                let n = normalise(&m.name);
                labels.iter().find(|l| normalise(l) == n)
            });
            match label {
                Some(l) => kept.push(Marker {
                    name: l.clone(),
                    ..m.clone()
                }),
                None => left_out.push(m.name.clone()),
            }
        }
        let set = MarkerSet {
            name: self.name.clone(),
            source: self.source.clone(),
            markers: kept,
        };
        (set, left_out)
    }
}

/// Reads a marker set file (or a model file with a `<MarkerSet>`).
pub fn read_marker_set(path: impl AsRef<Path>) -> Result<MarkerSet, OsimError> {
    let path = path.as_ref();
    let text = super::read_text(path)?;
    parse_marker_set(&text, path)
}

/// Parses marker set XML held in memory; `path` names the source in errors.
pub fn parse_marker_set(text: &str, path: &Path) -> Result<MarkerSet, OsimError> {
    let ctx = Ctx { path };
    let root = super::parse_xml(text, path)?;
    let set = find_set(&root).ok_or_else(|| {
        ctx.invalid(
            root.line,
            format!("no <MarkerSet> (root element <{}>)", root.name),
        )
    })?;
    let mut markers: Vec<Marker> = Vec::new();
    let objects = set.child("objects").map_or(&[][..], |o| &o.children[..]);
    for el in objects.iter().filter(|e| e.name == "Marker") {
        let m = parse_marker(ctx, el)?;
        if markers.iter().any(|o| o.name == m.name) {
            return Err(ctx.invalid(el.line, format!("a second marker named '{}'", m.name)));
        }
        markers.push(m);
    }
    Ok(MarkerSet {
        name: set.name_attr().to_string(),
        source: path.to_path_buf(),
        markers,
    })
}

/// The `<MarkerSet>` at the root, under the root, or under the root's `<Model>`.
fn find_set(root: &Element) -> Option<&Element> {
    if root.name == "MarkerSet" {
        return Some(root);
    }
    root.child("MarkerSet")
        .or_else(|| root.child("Model").and_then(|m| m.child("MarkerSet")))
}

fn parse_marker(ctx: Ctx<'_>, el: &Element) -> Result<Marker, OsimError> {
    let name = el.name_attr().trim().to_string();
    if name.is_empty() {
        return Err(ctx.invalid(el.line, "a <Marker> without a name"));
    }
    let owner = format!("marker '{name}'");
    let body_el = el
        .child("socket_parent_frame")
        .or_else(|| el.child("body"))
        .ok_or_else(|| {
            ctx.invalid(
                el.line,
                format!("{owner} has no <body> or <socket_parent_frame>"),
            )
        })?;
    let body = last_segment(body_el.trimmed()).trim().to_string();
    if body.is_empty() {
        return Err(ctx.invalid(body_el.line, format!("{owner}: empty <{}>", body_el.name)));
    }
    let location_m = ctx.fixed(ctx.required(el, "location", &owner)?, &owner)?;
    let fixed = ctx.bool_or(el, "fixed", &owner, false)?;
    Ok(Marker {
        name,
        body,
        location_m,
        fixed,
        line: el.line,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;
    use crate::data_or_skip;

    #[test]
    fn dm_marker_set_has_72_markers_with_the_files_values() {
        let path = data_or_skip!("gc6-dm/DM_markers.xml");
        let set = read_marker_set(&path).unwrap();
        assert_eq!(set.markers.len(), 72);
        let sacral = set.marker("Sacral").unwrap();
        assert_eq!(sacral.body, "pelvis");
        assert_eq!(sacral.location_m, [-0.181544, 0.012642, -0.002238]);
        assert!(!sacral.fixed);
        let x = set.marker("Xglobal").unwrap();
        assert_eq!((x.body.as_str(), x.location_m), ("ground", [1.0, 0.0, 0.0]));
        assert_eq!(set.on_body("calcn_r").count(), 8);
        assert_eq!(set.on_body("torso").count(), 11);
        assert_eq!(set.on_body("patella_r").count(), 1);
        // Line numbers point at the <Marker> element.
        let text = std::fs::read_to_string(&path).unwrap();
        let line = text.lines().nth(sacral.line - 1).unwrap();
        assert!(line.contains("<Marker name=\"Sacral\">"), "{line}");
    }

    #[test]
    fn gait2392_scale_marker_set_has_39_markers() {
        let path = data_or_skip!("gait2392/gait2392_Scale_MarkerSet.xml");
        let set = read_marker_set(&path).unwrap();
        assert_eq!(set.name, "gait2392_Scale");
        assert_eq!(set.markers.len(), 39);
        let sternum = &set.markers[0];
        assert_eq!(sternum.name, "Sternum");
        assert_eq!(sternum.body, "torso");
        assert_eq!(sternum.location_m, [0.07, 0.3, 0.0]);
        assert_eq!(set.markers.last().unwrap().name, "L.Toe.Tip");
        for (body, n) in [
            ("pelvis", 3),
            ("femur_r", 5),
            ("tibia_r", 5),
            ("calcn_r", 6),
        ] {
            assert_eq!(set.on_body(body).count(), n, "{body}");
        }
    }

    #[test]
    fn dm_labels_match_the_trial_up_to_separators() {
        let path = data_or_skip!("gc6-dm/DM_markers.xml");
        let set = read_marker_set(&path).unwrap();
        let labels: Vec<String> = ["R_Knee_Lateral", "RankleMedial", "Sacral", "R_Asis"]
            .map(String::from)
            .to_vec();
        let (matched, left_out) = set.matched_to(&labels);
        let names: Vec<&str> = matched.markers.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(
            names,
            ["Sacral", "R_Asis", "R_Knee_Lateral", "RankleMedial"]
        );
        assert_eq!(left_out.len(), 72 - 4);
        assert!(left_out.iter().any(|n| n == "R_HJC"));
        let knee = matched.marker("R_Knee_Lateral").unwrap();
        assert_eq!(knee.body, "femur_r");
    }

    #[test]
    fn opensim4_sockets_and_the_marker_set_of_a_model() {
        let text = r#"<OpenSimDocument Version="40000"><Model name="m"><MarkerSet name="ms">
            <objects>
              <Marker name="A"><socket_parent_frame>/bodyset/femur_r</socket_parent_frame>
                <location>0.1 -0.2 0.3</location><fixed>true</fixed></Marker>
            </objects></MarkerSet></Model></OpenSimDocument>"#;
        let set = parse_marker_set(text, Path::new("m.osim")).unwrap();
        assert_eq!(set.markers.len(), 1);
        let a = &set.markers[0];
        assert_eq!(
            (a.body.as_str(), a.location_m, a.fixed),
            ("femur_r", [0.1, -0.2, 0.3], true)
        );
    }

    #[test]
    fn bad_markers_name_the_file_line_and_marker() {
        let cases = [
            (
                "<MarkerSet><objects>\n<Marker name=\"A\"><body>b</body>\n<location>1 2</location></Marker></objects></MarkerSet>",
                "line 3",
                "expected 3 numbers",
            ),
            (
                "<MarkerSet><objects>\n<Marker name=\"A\"><location>1 2 3</location></Marker></objects></MarkerSet>",
                "line 2",
                "marker 'A' has no <body>",
            ),
            (
                "<MarkerSet><objects>\n<Marker name=\"A\"><body>b</body><location>1 x 3</location></Marker></objects></MarkerSet>",
                "line 2",
                "found 'x'",
            ),
            (
                "<MarkerSet><objects><Marker name=\"A\"><body>b</body><location>1 2 3</location></Marker>\n<Marker name=\"A\"><body>c</body><location>1 2 3</location></Marker></objects></MarkerSet>",
                "line 2",
                "a second marker named 'A'",
            ),
            (
                "<MarkerSet><objects><Marker name=\"A\"><body>b</body><location>1 2 3</location><fixed>maybe</fixed></Marker></objects></MarkerSet>",
                "line 1",
                "expected true or false",
            ),
            ("<Model/>", "line 1", "no <MarkerSet>"),
            ("<MarkerSet><objects>", "bad.xml", "bad XML"),
        ];
        for (text, line, what) in cases {
            let e = parse_marker_set(text, Path::new("bad.xml"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("bad.xml") && e.contains(line) && e.contains(what),
                "{e}"
            );
        }
        let e = read_marker_set("/nonexistent/markers.xml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/markers.xml"), "{e}");
    }
}
