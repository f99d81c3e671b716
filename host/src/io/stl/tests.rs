// Exact float comparisons check that values come through parsing unchanged; literals are
// the files' own values (some happen to be close to π fractions).
#![allow(clippy::float_cmp, clippy::approx_constant)]
//! STL reader tests: synthetic files written in a tempdir, and the real meshes of the shared data
//! (skipped when the data is absent).

use super::*;
use crate::data_or_skip;
use std::collections::HashSet;

/// What a real STL file is: README triangle count, and what was measured with this reader (the
/// welded vertex count is also checked against an independent count of distinct corners).
struct Real {
    path: &'static str,
    triangles: usize,
    vertices: usize,
    euler_characteristic: i64,
    components: usize,
    closed: bool,
    /// The file's facet normals are rotated −90° about x relative to its corners (MeshMixer
    /// exports, see `stored_normals_agree`).
    meshmixer_normals: bool,
}

const REAL: [Real; 6] = [
    Real {
        path: "gc6-dm/Femoral_Component_contact.stl",
        triangles: 24_960,
        vertices: 12_771,
        euler_characteristic: 1, // one open disc: the articular surface
        components: 1,
        closed: false,
        meshmixer_normals: true,
    },
    Real {
        path: "gc6-dm/Tibial_Insert_contact.stl",
        triangles: 15_042,
        vertices: 7_692,
        euler_characteristic: 1,
        components: 1,
        closed: false,
        meshmixer_normals: true,
    },
    Real {
        path: "gc6-dm/Femur.stl",
        triangles: 29_590,
        vertices: 14_797,
        euler_characteristic: 2, // a closed bone, sphere-like
        components: 1,
        closed: true,
        meshmixer_normals: false,
    },
    Real {
        path: "gc6-dm/Tibia.stl",
        triangles: 56_134,
        vertices: 28_069,
        euler_characteristic: 2,
        components: 1,
        closed: true,
        meshmixer_normals: false,
    },
    Real {
        path: "lenhart2015/lenhart2015-R-femur-subchondral-bone.stl",
        triangles: 19_229,
        vertices: 9_837,
        euler_characteristic: 1,
        components: 1,
        closed: false,
        meshmixer_normals: true,
    },
    Real {
        path: "lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl",
        triangles: 4_839,
        vertices: 2_554,
        euler_characteristic: 2, // two discs: the medial and lateral plateaus
        components: 2,
        closed: false,
        meshmixer_normals: true,
    },
];

/// The smallest real file, for the mutation tests.
const SMALL: &str = "lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl";

/// A unit cube as ASCII STL, written out by hand: 12 facets, 36 corners, 8 distinct positions,
/// outward counter-clockwise triangles.
fn cube_ascii(scale: f64) -> String {
    // Each face as its 4 corners counter-clockwise seen from outside.
    let faces: [[[f64; 3]; 4]; 6] = [
        [[0., 0., 0.], [0., 1., 0.], [1., 1., 0.], [1., 0., 0.]], // z = 0
        [[0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]], // z = 1
        [[0., 0., 0.], [1., 0., 0.], [1., 0., 1.], [0., 0., 1.]], // y = 0
        [[0., 1., 0.], [0., 1., 1.], [1., 1., 1.], [1., 1., 0.]], // y = 1
        [[0., 0., 0.], [0., 0., 1.], [0., 1., 1.], [0., 1., 0.]], // x = 0
        [[1., 0., 0.], [1., 1., 0.], [1., 1., 1.], [1., 0., 1.]], // x = 1
    ];
    let mut s = String::from("solid cube\n");
    for f in faces {
        for tri in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            s.push_str("  facet normal 0 0 0\n    outer loop\n");
            for v in tri {
                s.push_str(&format!(
                    "      vertex {} {} {}\n",
                    v[0] * scale,
                    v[1] * scale,
                    v[2] * scale
                ));
            }
            s.push_str("    endloop\n  endfacet\n");
        }
    }
    s.push_str("endsolid cube\n");
    s
}

#[test]
fn ascii_cube_round_trip_through_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.stl");
    std::fs::write(&path, cube_ascii(1.0)).unwrap();
    let file = read(&path, LengthUnit::Metre).unwrap();
    assert_eq!(file.format, StlFormat::Ascii);
    assert_eq!(file.header, "cube");
    assert_eq!(file.corners_in_file, 36);
    let m = &file.mesh;
    assert_eq!(m.vertex_count(), 8);
    assert_eq!(m.triangle_count(), 12);
    assert!((m.area_m2() - 6.0).abs() < 1e-12);
    let r = m.validate().unwrap();
    assert_eq!(r.euler_characteristic, 2);
    assert!(r.is_closed());
    assert_eq!(r.misoriented_edges, 0);
    // Normals from the corners point outward although the file's normals are all zero.
    for (t, n) in m.triangle_normals().iter().enumerate() {
        let c = m.triangle_corners_m(t).unwrap();
        let out: f64 = (0..3)
            .map(|k| n[k] * ((c[0][k] + c[1][k] + c[2][k]) / 3.0 - 0.5))
            .sum();
        assert!(out > 0.0);
    }

    // Our own writers give back the same mesh: ASCII exactly, binary to f32 (exact here).
    let mut text = Vec::new();
    write_ascii(m, "again", &mut text).unwrap();
    let again = parse(&text, &path, LengthUnit::Metre, 1e-9).unwrap();
    assert_eq!(again.mesh, *m);
    let mut bin = Vec::new();
    write_binary(m, "solid but binary", &mut bin).unwrap();
    assert_eq!(bin.len(), 84 + 50 * 12);
    let back = parse(&bin, &path, LengthUnit::Metre, 1e-9).unwrap();
    assert_eq!(
        back.format,
        StlFormat::Binary,
        "decided by size despite 'solid'"
    );
    assert_eq!(back.header, "solid but binary");
    assert_eq!(back.mesh, *m);
}

#[test]
fn millimetres_are_converted_to_metres() {
    let text = cube_ascii(25.0); // a 25 mm cube
    let f = parse(
        text.as_bytes(),
        Path::new("mm.stl"),
        LengthUnit::Millimetre,
        1e-9,
    )
    .unwrap();
    let bb = f.mesh.bounding_box().unwrap();
    for e in bb.extent_m() {
        assert!((e - 0.025).abs() < 1e-15, "extent {e} m");
    }
    assert!((f.mesh.area_m2() - 6.0 * 0.025 * 0.025).abs() < 1e-15);
}

#[test]
fn synthetic_bad_files_name_the_file_and_the_problem() {
    let p = Path::new("/somewhere/bad.stl");
    let msg = |bytes: &[u8]| {
        parse(bytes, p, LengthUnit::Metre, 1e-9)
            .unwrap_err()
            .to_string()
    };
    let m = msg(b"hello");
    assert!(
        m.contains("bad.stl") && m.contains("too short") && m.contains("got 5"),
        "{m}"
    );
    let mut bin = vec![0u8; 84 + 50];
    bin[80] = 2; // announces 2 triangles, holds 1
    let m = msg(&bin);
    assert!(m.contains("bad.stl") && m.contains("truncated"), "{m}");
    assert!(m.contains("need 184 bytes, got 134"), "{m}");
    bin[80] = 0; // announces 0, holds 1
    let m = msg(&bin);
    assert!(
        m.contains("count mismatch") && m.contains("room for 1 triangles"),
        "{m}"
    );
    let ascii = cube_ascii(1.0).replacen("vertex 1 0 0", "vertex 1 0", 1);
    // The short vertex is the 3rd corner of the 2nd facet (line 13): its z is missing, and the
    // parser meets the next line's `endloop` instead.
    let m = msg(ascii.as_bytes());
    assert_eq!(
        m,
        "/somewhere/bad.stl: line 14: expected a number for vertex z, found 'endloop'"
    );
}

/// Raw corners of a binary STL, straight from the bytes (the oracle for the reader).
fn raw_corners(bytes: &[u8]) -> Vec<[f32; 3]> {
    bytes[84..]
        .chunks_exact(50)
        .flat_map(|r| {
            (0..3).map(move |c| {
                let f = |k: usize| {
                    let at = 12 + 12 * c + 4 * k;
                    f32::from_le_bytes(r[at..at + 4].try_into().unwrap())
                };
                [f(0), f(1), f(2)]
            })
        })
        .collect()
}

/// Facet normals as stored in the file.
fn raw_normals(bytes: &[u8]) -> Vec<[f64; 3]> {
    bytes[84..]
        .chunks_exact(50)
        .map(|r| {
            [0, 1, 2]
                .map(|k| f64::from(f32::from_le_bytes(r[4 * k..4 * k + 4].try_into().unwrap())))
        })
        .collect()
}

#[test]
fn real_stl_files_match_the_readme_and_are_welded() {
    for real in &REAL {
        let path = data_or_skip!(real.path);
        let name = real.path;
        let bytes = std::fs::read(&path).unwrap();
        let file = read(&path, LengthUnit::Metre).unwrap();
        let m = &file.mesh;
        assert_eq!(file.format, StlFormat::Binary, "{name}");
        assert_eq!(m.triangle_count(), real.triangles, "{name}");
        assert_eq!(file.corners_in_file, 3 * real.triangles, "{name}");

        // Oracle: distinct corner positions by their f32 bits (−0 as +0). The files' coordinates
        // are f32, whose spacing (≥ 7 nm near 0.1 m) is above the 1 nm tolerance, so welding must
        // find exactly these.
        let raw = raw_corners(&bytes);
        let distinct: HashSet<[u32; 3]> =
            raw.iter().map(|p| p.map(|x| (x + 0.0).to_bits())).collect();
        assert_eq!(m.vertex_count(), distinct.len(), "{name}");
        assert_eq!(m.vertex_count(), real.vertices, "{name}");
        // Each triangle's corners are the file's corners, in order.
        for (t, tri) in m.triangles.iter().enumerate() {
            for c in 0..3 {
                assert_eq!(
                    m.vertices_m[tri[c] as usize],
                    raw[3 * t + c].map(f64::from),
                    "{name} t{t}"
                );
            }
        }

        // Bounding box in metres, equal to the raw extremes.
        let bb = m.bounding_box().unwrap();
        for k in 0..3 {
            let lo = raw
                .iter()
                .map(|p| f64::from(p[k]))
                .fold(f64::INFINITY, f64::min);
            let hi = raw
                .iter()
                .map(|p| f64::from(p[k]))
                .fold(f64::NEG_INFINITY, f64::max);
            assert_eq!((bb.min_m[k], bb.max_m[k]), (lo, hi), "{name} axis {k}");
        }
        // Metres, not millimetres: an implant or bone fits in 0.005–0.5 m.
        for e in bb.extent_m() {
            assert!((0.005..0.5).contains(&e), "{name}: extent {e} m");
        }

        let r = m.validate().unwrap();
        assert_eq!(r.euler_characteristic, real.euler_characteristic, "{name}");
        assert_eq!(r.components, real.components, "{name}");
        assert_eq!(r.is_closed(), real.closed, "{name}");
        assert_eq!(r.misoriented_edges, 0, "{name}");
        assert_eq!(r.unused_vertices, 0, "{name}");
        eprintln!(
            "{name}: V {} E {} F {} chi {} pieces {} boundary edges {} area {:.6} m^2, bbox {:?}..{:?} m",
            r.vertices,
            r.edges,
            r.triangles,
            r.euler_characteristic,
            r.components,
            r.boundary_edges,
            r.area_m2,
            bb.min_m,
            bb.max_m
        );
    }
}

/// The recomputed normals agree with the file's: directly for VTK exports, and after a −90°
/// rotation about x, (x, y, z) → (x, z, −y), for MeshMixer exports, whose corners were evidently
/// rotated (+90° about x) after the normals were written. Either way the winding is consistent, which checks
/// that the reader takes corners from the right offsets in the right order.
#[test]
fn stored_normals_agree() {
    for real in &REAL {
        let path = data_or_skip!(real.path);
        let bytes = std::fs::read(&path).unwrap();
        let m = read_mesh(&path, LengthUnit::Metre).unwrap();
        let agree = raw_normals(&bytes)
            .iter()
            .zip(m.triangle_normals())
            .filter(|(s, n)| {
                let n = if real.meshmixer_normals {
                    [n[0], n[2], -n[1]]
                } else {
                    n.to_owned()
                };
                s[0] * n[0] + s[1] * n[1] + s[2] * n[2] > 0.99
            })
            .count();
        eprintln!(
            "{}: {agree} of {} stored normals agree",
            real.path, real.triangles
        );
        // Every one of them, within 8° (cos 0.99).
        assert_eq!(agree, real.triangles, "{}", real.path);
    }
}

#[test]
fn damaged_copies_of_a_real_stl_give_errors_naming_the_file() {
    let source = data_or_skip!(SMALL);
    let bytes = std::fs::read(source).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, content: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, content).unwrap();
        p
    };
    let n = 4_839u64;
    let full = 84 + 50 * n;

    // Truncated in the middle of the triangles.
    let p = write("half.stl", &bytes[..bytes.len() / 2]);
    let e = read(&p, LengthUnit::Metre).unwrap_err();
    assert!(
        matches!(e, StlError::Truncated { triangles: 4_839, expected_bytes, actual_bytes, .. }
        if expected_bytes == full && actual_bytes == bytes.len() / 2)
    );
    let m = e.to_string();
    assert!(
        m.contains("half.stl")
            && m.contains(&format!("need {full} bytes, got {}", bytes.len() / 2)),
        "{m}"
    );
    // One byte short.
    let p = write("short1.stl", &bytes[..bytes.len() - 1]);
    let m = read(&p, LengthUnit::Metre).unwrap_err().to_string();
    assert!(m.contains("short1.stl") && m.contains("truncated"), "{m}");
    // Cut inside the header.
    let p = write("header.stl", &bytes[..50]);
    let m = read(&p, LengthUnit::Metre).unwrap_err().to_string();
    assert!(
        m.contains("header.stl") && m.contains("too short") && m.contains("got 50"),
        "{m}"
    );
    // Empty file.
    let p = write("empty.stl", b"");
    let m = read(&p, LengthUnit::Metre).unwrap_err().to_string();
    assert!(m.contains("empty.stl") && m.contains("got 0"), "{m}");

    // A bit flipped in the triangle count: 4839 ^ 1 = 4838 triangles announced, one too many bytes.
    let mut flipped = bytes.clone();
    flipped[80] ^= 1;
    let p = write("count.stl", &flipped);
    let e = read(&p, LengthUnit::Metre).unwrap_err();
    assert!(
        matches!(
            e,
            StlError::CountMismatch {
                triangles: 4_838,
                room_for: 4_839,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("count.stl"));
    // A high bit of the count: announces far more triangles than the file holds.
    let mut flipped = bytes.clone();
    flipped[83] ^= 0x80;
    let p = write("count_high.stl", &flipped);
    let m = read(&p, LengthUnit::Metre).unwrap_err().to_string();
    assert!(
        m.contains("count_high.stl") && m.contains("truncated"),
        "{m}"
    );

    // Exponent bits of triangle 1234, corner 2, y set to all ones: NaN or infinity.
    let mut flipped = bytes.clone();
    let at = 84 + 50 * 1234 + 12 + 12 * 2 + 4;
    flipped[at + 3] |= 0x7f;
    flipped[at + 2] |= 0x80;
    let p = write("nan.stl", &flipped);
    let e = read(&p, LengthUnit::Metre).unwrap_err();
    assert!(
        matches!(
            e,
            StlError::NonFinite {
                triangle: 1234,
                corner: 2,
                ..
            }
        ),
        "{e}"
    );
    let m = e.to_string();
    assert!(m.contains("nan.stl") && m.contains("triangle 1234"), "{m}");

    // A low mantissa bit of a coordinate: still a valid file, the surface moves by < 1 µm.
    let mut flipped = bytes.clone();
    flipped[84 + 12] ^= 1;
    let p = write("mantissa.stl", &flipped);
    let m = read_mesh(&p, LengthUnit::Metre).unwrap();
    assert_eq!(m.triangle_count(), 4_839);
}

#[test]
fn read_validated_names_the_file_of_an_unusable_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nothing.stl");
    std::fs::write(&p, "solid nothing\nendsolid nothing\n").unwrap();
    let e = read_validated(&p, LengthUnit::Metre).unwrap_err();
    assert!(matches!(
        e,
        StlError::InvalidMesh {
            source: MeshError::Empty { .. },
            ..
        }
    ));
    let m = e.to_string();
    assert!(m.contains("nothing.stl") && m.contains("empty mesh"), "{m}");
    // Three facets on one edge: non-manifold.
    let fin = "solid fin\n".to_string()
        + &["0 1 0", "0 -1 0", "0 0 1"]
            .iter()
            .map(|c| format!("facet normal 0 0 0 outer loop vertex 0 0 0 vertex 1 0 0 vertex {c} endloop endfacet\n"))
            .collect::<String>()
        + "endsolid fin\n";
    let p = dir.path().join("fin.stl");
    std::fs::write(&p, fin).unwrap();
    let m = read_validated(&p, LengthUnit::Metre)
        .unwrap_err()
        .to_string();
    assert!(m.contains("fin.stl") && m.contains("non-manifold"), "{m}");
}

mod mutations {
    use super::*;
    use proptest::prelude::*;

    fn small_bytes() -> Option<Vec<u8>> {
        let path = crate::io::data::require("stl::tests::mutations", SMALL)?;
        Some(std::fs::read(path).unwrap())
    }

    fn check(bytes: &[u8]) -> Result<(), TestCaseError> {
        let path = Path::new("/tmp/mutated-copy.stl");
        match parse(bytes, path, LengthUnit::Metre, 1e-9) {
            // A binary file is only accepted when its size identity holds.
            Ok(f) => prop_assert!(
                f.format == StlFormat::Ascii || f.mesh.triangle_count() * 50 + 84 == bytes.len()
            ),
            Err(e) => prop_assert!(
                e.to_string().starts_with("/tmp/mutated-copy.stl: "),
                "{}",
                e
            ),
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Flipped bytes anywhere and an optional cut: an error naming the file, or a mesh; never
        /// a panic.
        #[test]
        fn mutated_real_stl_never_panics(
            flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 0..8),
            cut in prop::option::of(any::<prop::sample::Index>()),
        ) {
            let Some(mut bytes) = small_bytes() else { return Ok(()) };
            for (i, x) in &flips {
                let i = i.index(bytes.len());
                bytes[i] ^= x;
            }
            if let Some(c) = cut {
                bytes.truncate(c.index(bytes.len()));
            }
            check(&bytes)?;
        }

        /// The same for ASCII text: mutated characters and cuts of the cube.
        #[test]
        fn mutated_ascii_stl_never_panics(
            flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
            cut in prop::option::of(any::<prop::sample::Index>()),
        ) {
            let mut bytes = cube_ascii(0.01).into_bytes();
            for (i, x) in &flips {
                let i = i.index(bytes.len());
                bytes[i] = *x;
            }
            if let Some(c) = cut {
                bytes.truncate(c.index(bytes.len()));
            }
            check(&bytes)?;
        }
    }
}

/// `auto`: a 60 mm cube written in millimetres (60 units wide) is read as millimetres with a
/// note; the same cube in metres (0.06 wide) and a 1 m cube stay metres.
#[test]
fn auto_length_unit_takes_a_wide_mesh_as_millimetres() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.stl");
    std::fs::write(&path, cube_ascii(60.0)).unwrap();
    let (mesh, note) = read_mesh_auto(&path).unwrap();
    let width = mesh.bounding_box().unwrap().extent_m();
    assert!(width.iter().all(|w| (w - 0.06).abs() < 1e-12), "{width:?}");
    let note = note.unwrap();
    assert!(
        note.contains("60 units wide: taken as millimetres"),
        "{note}"
    );
    for scale in [0.06, 1.0] {
        std::fs::write(&path, cube_ascii(scale)).unwrap();
        let (mesh, note) = read_mesh_auto(&path).unwrap();
        assert!(note.is_none());
        let w = mesh.bounding_box().unwrap().extent_m()[0];
        assert!((w - scale).abs() < 1e-12, "{w}");
    }
}
