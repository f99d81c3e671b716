use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::*;
use crate::contact_points::contact::{CompartmentContact, FrameContact};
use crate::io::mesh::TriMesh;

fn compartment(x_m: f64, z_m: f64) -> CompartmentContact {
    CompartmentContact {
        tibia_m: [x_m, -0.02, z_m],
        femur_m: [x_m, -0.02, z_m],
        min_distance_m: 0.001,
        penetration: false,
        area_m2: 1e-4,
        vertices: 10,
    }
}

/// Seven frames rolling back 10 mm over 0–60° flexion, medial at z = −22 mm, lateral at +20 mm.
fn frames() -> Vec<FrameContact> {
    (0..7)
        .map(|k| {
            let f = f64::from(k) / 6.0;
            FrameContact {
                label: format!("{:.0}%", 100.0 * f),
                flexion_deg: 60.0 * f,
                medial: compartment(0.004 - 0.008 * f, -0.022 + 0.001 * f),
                lateral: compartment(0.003 - 0.012 * f, 0.020 + 0.002 * f),
            }
        })
        .collect()
}

/// A 60 × 40 mm rectangle (x, z) with interior points, as a plateau outline.
fn outline() -> Vec<[f64; 2]> {
    convex_hull(vec![
        [-0.02, -0.03],
        [0.02, -0.03],
        [0.02, 0.03],
        [-0.02, 0.03],
        [0.0, 0.0],
        [0.01, -0.01],
    ])
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR", "first chunk");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

/// The `<polyline>` elements of an SVG: (stroke, number of points).
fn polylines(svg: &str) -> Vec<(String, usize)> {
    let attr = |tag: &str, name: &str| -> String {
        let key = format!(" {name}=\"");
        tag.find(&key)
            .map(|i| {
                let rest = &tag[i + key.len()..];
                rest[..rest.find('"').unwrap()].to_string()
            })
            .unwrap_or_default()
    };
    svg.split("<polyline")
        .skip(1)
        .map(|tag| {
            let tag = &tag[..tag.find("/>").unwrap()];
            let points = attr(tag, "points").split_whitespace().count();
            (attr(tag, "stroke"), points)
        })
        .collect()
}

/// The contents of the `<text>` elements of an SVG, trimmed.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let body = &t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()];
            body.trim().to_string()
        })
        .collect()
}

/// Copies a figure into `$GENU_KEEP_PLOTS` (a directory outside the repository) to look at.
pub(crate) fn keep(out: &Path) {
    if let (Some(dir), Some(name)) = (std::env::var_os("GENU_KEEP_PLOTS"), out.file_name()) {
        std::fs::copy(out, Path::new(&dir).join(name)).unwrap();
    }
}

fn hex([r, g, b]: [u8; 3]) -> String {
    format!("#{r:02X}{g:02X}{b:02X}")
}

#[test]
fn contact_png_has_the_figure_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paths.png");
    contact_paths(&frames(), &outline(), "synthetic roll-back", &out).unwrap();
    assert_eq!(png_size(&out), CONTACT_SIZE_PX);
    keep(&out);
}

#[test]
fn contact_svg_has_its_labels_and_one_path_per_series() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paths.svg");
    let frames = frames();
    let outline = outline();
    assert_eq!(outline.len(), 4);
    contact_paths(&frames, &outline, "synthetic roll-back", &out).unwrap();
    let svg = std::fs::read_to_string(&out).unwrap();
    let labels = texts(&svg);
    for text in [
        "synthetic roll-back",
        "ML z (mm), medial → lateral",
        "AP x (mm), posterior → anterior",
        "flexion (°)",
        "medial",
        "lateral",
        "plateau outline",
        "medial contact point",
        "lateral contact point",
    ] {
        assert!(
            labels.iter().any(|l| l == text),
            "missing {text:?} in {labels:?}"
        );
    }
    let lines = polylines(&svg);
    // One polyline through the 7 points of each compartment, one closed outline (4 + 1).
    let paths = lines
        .iter()
        .filter(|(s, n)| s == "#303030" && *n == 7)
        .count();
    assert_eq!(paths, 2, "{lines:?}");
    let outlines = lines
        .iter()
        .filter(|(s, n)| s == "#707070" && *n == 5)
        .count();
    assert_eq!(outlines, 1, "{lines:?}");
    // A marker per point: 7 medial circles (+1 in the legend).
    assert_eq!(svg.matches("<circle").count(), 8);
}

#[test]
fn colour_by_cycle_labels_the_bar_in_percent() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cycle.svg");
    contact_paths_with(&frames(), &[], "cycle", &out, ColourBy::CyclePercent).unwrap();
    let svg = std::fs::read_to_string(&out).unwrap();
    let labels = texts(&svg);
    assert!(labels.iter().any(|l| l == "cycle (%)"), "{labels:?}");
    assert!(!labels.iter().any(|l| l == "flexion (°)"));
    // Without an outline there is no grey outline path.
    assert!(polylines(&svg).iter().all(|(s, _)| s != "#707070"));
}

#[test]
fn tick_labels_drop_trailing_zeros() {
    let labels: Vec<String> = [20.0, 2.5, 0.25, -10.0, -0.001, 1.0 / 3.0]
        .iter()
        .map(tick)
        .collect();
    assert_eq!(labels, ["20", "2.5", "0.25", "-10", "0", "0.33"]);
}

#[test]
fn viridis_runs_from_purple_to_yellow() {
    assert_eq!(viridis(0.0), plotters::style::RGBColor(0x44, 0x01, 0x54));
    assert_eq!(viridis(1.0), plotters::style::RGBColor(0xfd, 0xe7, 0x25));
    assert_eq!(viridis(0.5), plotters::style::RGBColor(0x21, 0x90, 0x8d));
    assert_eq!(viridis(-3.0), viridis(0.0));
    assert_eq!(viridis(f64::NAN), viridis(0.0));
    // Monotone lightness proxy: green rises along the map.
    let greens: Vec<u8> = (0..=20).map(|k| viridis(f64::from(k) / 20.0).1).collect();
    assert!(greens.windows(2).all(|w| w[1] >= w[0]), "{greens:?}");
}

/// Two-hump stance curve: peaks 2.4 at 20 % and 2.1 at 80 %.
fn stance(scale: f64) -> (Vec<f64>, Vec<f64>) {
    let x: Vec<f64> = (0..=100).map(f64::from).collect();
    let hump = |c: f64, h: f64, t: f64| h * (-((t - c) / 12.0).powi(2)).exp();
    let y = x
        .iter()
        .map(|&t| scale * (hump(20.0, 2.4, t) + hump(80.0, 2.1, t)).max(0.3 * (t / 100.0)))
        .collect();
    (x, y)
}

fn force_series() -> Vec<Series> {
    let (x, total) = stance(1.0);
    let (_, medial) = stance(0.62);
    let lateral: Vec<f64> = total.iter().zip(&medial).map(|(t, m)| t - m).collect();
    let (_, measured) = stance(1.05);
    vec![
        Series::new("medial", x.clone(), medial, MEDIAL_COLOUR),
        Series::new("lateral", x.clone(), lateral, LATERAL_COLOUR),
        Series::new("total", x.clone(), total, TOTAL_COLOUR).with_peaks(Peaks::Halves),
        Series::new("total, measured", x, measured, [0x2c, 0xa0, 0x2c]).dashed(),
    ]
}

#[test]
fn peaks_of_each_half_and_overall() {
    let s = &force_series()[2];
    let found = peaks(s);
    assert_eq!(found.len(), 2);
    // The samples at the hump centres are the maxima (the other hump adds < 1e-8 there).
    assert!((found[0].0 - 20.0).abs() < 1e-12 && (found[0].1 - 2.4).abs() < 1e-6);
    assert!((found[1].0 - 80.0).abs() < 1e-12 && (found[1].1 - 2.1).abs() < 1e-6);
    let global = peaks(&s.clone().with_peaks(Peaks::Global));
    assert_eq!(global, vec![found[0]]);
    assert!(peaks(&s.clone().with_peaks(Peaks::None)).is_empty());
    // A one-point series has its point as the first half's peak and no second.
    let one = Series::new("one", vec![5.0], vec![1.0], TOTAL_COLOUR).with_peaks(Peaks::Halves);
    assert_eq!(peaks(&one), vec![(5.0, 1.0)]);
}

#[test]
fn force_svg_has_its_labels_one_path_per_solid_series_and_dashes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("forces.svg");
    let series = force_series();
    force_curves(
        &series,
        "stance (%)",
        "contact force (BW)",
        "DM, gait",
        &out,
    )
    .unwrap();
    let svg = std::fs::read_to_string(&out).unwrap();
    let labels = texts(&svg);
    for text in [
        "DM, gait",
        "stance (%)",
        "contact force (BW)",
        "medial",
        "lateral",
        "total",
        "total, measured",
        "2.40",
        "2.10",
    ] {
        assert!(
            labels.iter().any(|l| l == text),
            "missing {text:?} in {labels:?}"
        );
    }
    let lines = polylines(&svg);
    for s in &series[..3] {
        let full = lines
            .iter()
            .filter(|(c, n)| *c == hex(s.style.colour) && *n == s.x.len())
            .count();
        assert_eq!(full, 1, "{}: {lines:?}", s.label);
    }
    // The dashed curve is drawn as many short pieces, none through all its points.
    let measured = hex(series[3].style.colour);
    let pieces: Vec<usize> = lines
        .iter()
        .filter(|(c, _)| *c == measured)
        .map(|(_, n)| *n)
        .collect();
    assert!(pieces.len() > 20, "{pieces:?}");
    assert!(pieces.iter().all(|&n| n < series[3].x.len()));
    // Two peak dots.
    assert_eq!(svg.matches("<circle").count(), 2);
}

#[test]
fn force_png_has_the_figure_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("forces.PNG");
    force_curves(
        &force_series(),
        "stance (%)",
        "contact force (BW)",
        "synthetic stance",
        &out,
    )
    .unwrap();
    assert_eq!(png_size(&out), FORCE_SIZE_PX);
    keep(&out);
}

#[test]
fn an_unknown_extension_is_an_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["paths.jpg", "paths", "paths.png.txt"] {
        let out = dir.path().join(name);
        let e = contact_paths(&frames(), &outline(), "t", &out).unwrap_err();
        assert!(matches!(e, PlotError::Extension { .. }), "{e}");
        assert!(e.to_string().contains(name) && e.to_string().contains(".png or .svg"));
        let e = force_curves(&force_series(), "x", "y", "t", &out).unwrap_err();
        assert!(matches!(e, PlotError::Extension { .. }), "{e}");
        assert!(!out.exists());
    }
}

#[test]
fn empty_or_invalid_data_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.svg");
    let e = contact_paths(&[], &outline(), "t", &out).unwrap_err();
    assert!(matches!(e, PlotError::Empty { .. }), "{e}");
    let e = force_curves(&[], "x", "y", "t", &out).unwrap_err();
    assert!(matches!(e, PlotError::Empty { .. }), "{e}");
    let none = Series::new("model", vec![], vec![], TOTAL_COLOUR);
    let e = force_curves(&[none], "x", "y", "t", &out).unwrap_err();
    assert!(
        e.to_string().contains("series \"model\" has no points"),
        "{e}"
    );
    let short = Series::new("model", vec![0.0, 1.0], vec![1.0], TOTAL_COLOUR);
    let e = force_curves(&[short], "x", "y", "t", &out).unwrap_err();
    assert!(
        matches!(e, PlotError::LengthMismatch { x: 2, y: 1, .. }),
        "{e}"
    );
    let nan = Series::new("model", vec![0.0, 1.0], vec![1.0, f64::NAN], TOTAL_COLOUR);
    let e = force_curves(&[nan], "x", "y", "t", &out).unwrap_err();
    assert!(
        e.to_string()
            .contains("series \"model\" y[1] is not finite"),
        "{e}"
    );

    let mut bad = frames();
    bad[3].lateral.tibia_m[0] = f64::NAN;
    let e = contact_paths(&bad, &outline(), "t", &out).unwrap_err();
    assert!(
        e.to_string()
            .contains("frame 50%: lateral tibial point is not finite"),
        "{e}"
    );
    let mut bad = frames();
    bad[2].flexion_deg = f64::INFINITY;
    let e = contact_paths(&bad, &outline(), "t", &out).unwrap_err();
    assert!(matches!(e, PlotError::NonFinite { .. }), "{e}");
    let e = contact_paths(&frames(), &[[0.0, f64::NAN]], "t", &out).unwrap_err();
    assert!(e.to_string().contains("outline point 0"), "{e}");
    assert!(!out.exists());
}

#[test]
fn an_unwritable_file_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["no/such/dir/x.png", "no/such/dir/x.svg"] {
        let out = dir.path().join(name);
        let e = contact_paths(&frames(), &outline(), "t", &out).unwrap_err();
        assert!(matches!(e, PlotError::Draw { .. }), "{e}");
        assert!(e.to_string().contains("x."), "{e}");
    }
}

#[test]
fn convex_hull_keeps_the_corners_counter_clockwise() {
    let hull = outline();
    assert_eq!(
        hull,
        vec![[-0.02, -0.03], [0.02, -0.03], [0.02, 0.03], [-0.02, 0.03]]
    );
    // Collinear and tiny inputs.
    assert_eq!(
        convex_hull(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
        vec![[0.0, 0.0], [2.0, 2.0]]
    );
    assert_eq!(convex_hull(vec![[1.0, 1.0], [1.0, 1.0]]), vec![[1.0, 1.0]]);
    assert!(convex_hull(vec![[f64::NAN, 0.0]]).is_empty());
    // Pseudo-random cloud: every point is inside or on every edge (left turn ≥ 0), and the
    // corners are input points.
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let cloud: Vec<[f64; 2]> = (0..500).map(|_| [next(), next() * 0.6]).collect();
    let hull = convex_hull(cloud.clone());
    assert!(hull.len() >= 8);
    for (i, &a) in hull.iter().enumerate() {
        assert!(cloud.contains(&a));
        let b = hull[(i + 1) % hull.len()];
        for &p in &cloud {
            let turn = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
            assert!(turn >= -1e-15, "point {p:?} outside edge {a:?}→{b:?}");
        }
    }
}

/// A 40 × 60 mm (x, z) plateau grid facing up at y = 0, with vertical side walls reaching 10 mm
/// further out in z and a downward-facing floor even wider: only the plateau counts.
fn plateau_mesh() -> TriMesh {
    let mut v = Vec::new();
    let mut t = Vec::new();
    let mut quad = |v: &mut Vec<[f64; 3]>, a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]| {
        let i = v.len() as u32;
        v.extend([a, b, c, d]);
        // Counter-clockwise seen from the side the normal points to.
        t.push([i, i + 1, i + 2]);
        t.push([i, i + 2, i + 3]);
    };
    // Plateau (normal +Y): corners in x, z; (x, z) → (a × b points +Y with this order).
    quad(
        &mut v,
        [-0.02, 0.0, -0.03],
        [-0.02, 0.0, 0.03],
        [0.02, 0.0, 0.03],
        [0.02, 0.0, -0.03],
    );
    // A wall at z = 0.04 facing +Z.
    quad(
        &mut v,
        [-0.02, -0.01, 0.04],
        [0.02, -0.01, 0.04],
        [0.02, 0.0, 0.04],
        [-0.02, 0.0, 0.04],
    );
    // A floor facing −Y, wider in both directions.
    quad(
        &mut v,
        [-0.05, -0.02, -0.05],
        [0.05, -0.02, -0.05],
        [0.05, -0.02, 0.05],
        [-0.05, -0.02, 0.05],
    );
    TriMesh::new(v, t)
}

#[test]
fn plateau_outline_keeps_only_the_proximal_facing_surface() {
    let mesh = plateau_mesh();
    let normals = mesh.triangle_normals();
    assert!(normals[0][1] > 0.99 && normals[2][2] > 0.99 && normals[4][1] < -0.99);
    let outline = plateau_outline(&mesh, &Isometry3::identity());
    assert_eq!(
        outline,
        vec![[-0.02, -0.03], [0.02, -0.03], [0.02, 0.03], [-0.02, 0.03]]
    );
    assert!(plateau_outline(&TriMesh::default(), &Isometry3::identity()).is_empty());
}

#[test]
fn plateau_outline_is_in_the_tibia_frame() {
    // The same plateau stored in a mesh frame that is the tibia frame rotated 30° about an
    // oblique axis and shifted: passing that frame gives back the tibia-frame outline.
    let frame = Isometry3::from_parts(
        Translation3::new(0.1, -0.2, 0.05),
        UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(1.0, 0.3, -0.5)),
            0.52,
        ),
    );
    let mut mesh = plateau_mesh();
    for p in &mut mesh.vertices_m {
        *p = frame.transform_point(&(*p).into()).coords.into();
    }
    let outline = plateau_outline(&mesh, &frame);
    // The corners, whichever comes first (rounding may break the x ties either way); rotating
    // and back costs a few ulps of 0.2 m.
    let want = [[-0.02, -0.03], [0.02, -0.03], [0.02, 0.03], [-0.02, 0.03]];
    assert_eq!(outline.len(), 4, "{outline:?}");
    for w in want {
        let near = outline
            .iter()
            .any(|g| (g[0] - w[0]).abs() < 1e-12 && (g[1] - w[1]).abs() < 1e-12);
        assert!(near, "corner {w:?} missing from {outline:?}");
    }
    assert!(doubled_area(&outline) > 0.0, "counter-clockwise");
}

// ---- real data -------------------------------------------------------------------------------

/// Twice the area of a polygon (shoelace), positive counter-clockwise.
fn doubled_area(poly: &[[f64; 2]]) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum()
}

#[test]
fn dm_insert_outline_bounds_the_articular_surface_and_plots() {
    let tibia = crate::data_or_skip!("gc6-dm/Tibial_Insert_contact.stl");
    let femur = crate::data_or_skip!("gc6-dm/Femoral_Component_contact.stl");
    let poses = crate::data_or_skip!("gc6-dm/Fluoroscopic_Gait_Data.sto");
    let read = |p: &Path| crate::io::stl::read_mesh(p, crate::io::mesh::LengthUnit::Metre).unwrap();
    let seq = crate::contact_points::pose::read_poses(&poses, None).unwrap();
    // The implant frames are not genu's (X posterior, Z medial): move everything into genu's.
    let (femur, tibia, seq) =
        crate::contact_points::contact::in_genu_frames(&read(&femur), &read(&tibia), &seq);
    let outline = plateau_outline(&tibia, &Isometry3::identity());

    // Oracles: the hull's bounding box is that of the proximal-facing triangles' corners, and
    // its area is at least their projected area Σ A·n_y.
    let normals = tibia.triangle_normals();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    let mut projected_m2 = 0.0;
    for (t, n) in normals.iter().enumerate() {
        if n[1] < PROXIMAL_FACING_MIN_COS {
            continue;
        }
        projected_m2 += tibia.triangle_area_m2(t) * n[1];
        for c in tibia.triangle_corners_m(t).unwrap() {
            for (k, v) in [c[0], c[2]].into_iter().enumerate() {
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
    }
    for k in 0..2 {
        let got_lo = outline.iter().map(|p| p[k]).fold(f64::MAX, f64::min);
        let got_hi = outline.iter().map(|p| p[k]).fold(f64::MIN, f64::max);
        assert_eq!((got_lo, got_hi), (lo[k], hi[k]));
    }
    let hull_m2 = 0.5 * doubled_area(&outline);
    assert!(
        hull_m2 >= projected_m2 * (1.0 - 1e-12),
        "{hull_m2} < {projected_m2}"
    );
    eprintln!(
        "DM insert outline: {} corners, AP {:.1} mm, ML {:.1} mm, hull {:.0} mm² vs projected \
         surface {:.0} mm²",
        outline.len(),
        (hi[0] - lo[0]) * 1e3,
        (hi[1] - lo[1]) * 1e3,
        hull_m2 * 1e6,
        projected_m2 * 1e6
    );

    let model = crate::contact_points::contact::ContactModel::new(
        &femur,
        &tibia,
        &crate::contact_points::contact::ContactConfig::default(),
    )
    .unwrap();
    let frames: Vec<FrameContact> = seq.frames.iter().map(|p| model.frame(p).unwrap()).collect();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dm_contact_paths.png");
    contact_paths_with(
        &frames,
        &outline,
        "DM (GC6) fluoroscopic gait: tibial contact points",
        &out,
        ColourBy::CyclePercent,
    )
    .unwrap();
    assert_eq!(png_size(&out), CONTACT_SIZE_PX);
    keep(&out);
}

#[test]
fn spp_paths_plot_through_the_shared_frame_contacts() {
    let t = crate::contact_points::spp::feikes2003_trajectory().unwrap();
    let frames: Vec<_> = t
        .poses
        .iter()
        .map(crate::contact_points::spp::SppPose::frame_contact)
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spp_feikes2003.png");
    contact_paths(&frames, &[], "SPP (Feikes 2003), 0–100° flexion", &out).unwrap();
    assert!(std::fs::metadata(&out).unwrap().len() > 10_000);
    keep(&out);
}
