//! STL triangle surfaces, binary and ASCII, read by hand into a welded [`TriMesh`] in metres.
//!
//! # Tour
//! - [`read`] / [`read_mesh`] / [`read_validated`]: a file into a mesh; [`parse`] does the same
//!   for bytes already in memory (the path only names the source in errors).
//! - [`write_ascii`] and [`write_binary`]: a mesh back out, in metres.
//! - [`StlError`]: every failure names the file and what was wrong (expected and actual byte
//!   counts, the triangle and corner of a NaN, the ASCII line).
//!
//! # Format detection
//! A binary STL is an 80-byte header, a little-endian `u32` triangle count `n`, then 50 bytes per
//! triangle (normal, three corners as `f32` × 3, a `u16` attribute). Binary headers may start with
//! `solid` too, so the size decides first: a file of exactly `84 + 50·n` bytes is binary. Else a
//! file that starts with `solid`, is text, and mentions `facet` or `endsolid` is ASCII. Anything
//! else is treated as a damaged binary file and the size mismatch is reported.
//!
//! # Units, welding, normals
//! Coordinates are multiplied by [`LengthUnit::metres_per_unit`], then corners are welded with
//! [`weld::DEFAULT_WELD_TOLERANCE_M`] (1 nm, after conversion) by [`weld::mesh_from_soup`]. The
//! file's facet normals are ignored: genu recomputes them from the corners (right-hand rule), the
//! orientation STL writers follow. Triangles keep their count and order.

mod ascii;

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::io::mesh::weld::{self, WeldError};
use crate::io::mesh::{LengthUnit, MeshError, MeshReport, TriMesh};

/// Binary STL: header bytes.
const HEADER_BYTES: usize = 80;
/// Binary STL: header plus the triangle count.
const PREAMBLE_BYTES: usize = 84;
/// Binary STL: bytes per triangle (12 `f32` and a `u16`).
const TRIANGLE_BYTES: usize = 50;

/// Why an STL file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum StlError {
    /// The file could not be read at all.
    #[error("{}: cannot read STL file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// Shorter than a binary header and not ASCII STL.
    #[error(
        "{}: not an STL file: too short for a binary STL (expected at least {PREAMBLE_BYTES} \
         bytes, got {actual_bytes}) and not ASCII STL ('solid … facet …')",
        path.display()
    )]
    TooShort {
        /// The file.
        path: PathBuf,
        /// Its size.
        actual_bytes: usize,
    },
    /// Binary, but fewer bytes than its triangle count needs.
    #[error(
        "{}: truncated binary STL: the header announces {triangles} triangles, which need \
         {expected_bytes} bytes, got {actual_bytes}",
        path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Triangle count in the header.
        triangles: u32,
        /// `84 + 50·triangles`.
        expected_bytes: u64,
        /// The file's size.
        actual_bytes: usize,
    },
    /// Binary, but more bytes than its triangle count explains.
    #[error(
        "{}: binary STL triangle count mismatch: the header announces {triangles} triangles \
         ({expected_bytes} bytes) but the file has {actual_bytes} bytes (room for \
         {room_for} triangles)",
        path.display()
    )]
    CountMismatch {
        /// The file.
        path: PathBuf,
        /// Triangle count in the header.
        triangles: u32,
        /// `84 + 50·triangles`.
        expected_bytes: u64,
        /// The file's size.
        actual_bytes: usize,
        /// How many whole triangles the file's size would hold.
        room_for: usize,
    },
    /// Binary, with a NaN or infinite corner coordinate.
    #[error(
        "{}: triangle {triangle} (0-based), corner {corner}: non-finite coordinate {value}",
        path.display()
    )]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Triangle number, 0-based.
        triangle: usize,
        /// Corner 0, 1 or 2.
        corner: usize,
        /// The offending value, as stored (file units).
        value: f32,
    },
    /// ASCII STL that does not follow the grammar.
    #[error("{}: line {line}: {message}", path.display())]
    Ascii {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was expected and found.
        message: String,
    },
    /// The corners could not be welded (e.g. too many for `u32` indices).
    #[error("{}: {source}", path.display())]
    Weld {
        /// The file.
        path: PathBuf,
        /// The welding problem.
        source: WeldError,
    },
    /// Read fine, but the mesh is not a usable surface ([`read_validated`]).
    #[error("{}: unusable mesh: {source}", path.display())]
    InvalidMesh {
        /// The file.
        path: PathBuf,
        /// What [`TriMesh::validate`] found.
        source: MeshError,
    },
}

/// Which of the two STL encodings a file used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StlFormat {
    /// 80-byte header, count, 50 bytes per triangle.
    Binary,
    /// `solid … facet … endsolid`.
    Ascii,
}

/// A file's content: the welded mesh (metres) and what the file said about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct StlFile {
    /// The welded mesh, metres.
    pub mesh: TriMesh,
    /// Binary or ASCII.
    pub format: StlFormat,
    /// Binary: the header as text (NULs and trailing blanks removed). ASCII: the first solid's
    /// name.
    pub header: String,
    /// Corners before welding (3 per triangle).
    pub corners_in_file: usize,
}

/// Reads an STL file whose coordinates are in `unit`, welded with the default tolerance.
pub fn read(path: impl AsRef<Path>, unit: LengthUnit) -> Result<StlFile, StlError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| StlError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&bytes, path, unit, weld::DEFAULT_WELD_TOLERANCE_M)
}

/// Reads an STL file and keeps only the mesh.
pub fn read_mesh(path: impl AsRef<Path>, unit: LengthUnit) -> Result<TriMesh, StlError> {
    read(path, unit).map(|f| f.mesh)
}

/// A mesh read as metres is taken as millimetres when it is wider than this (m): no knee
/// bone or implant is a metre across, and a millimetre mesh read as metres is 1000 times too
/// large.
pub const AUTO_MM_WIDTH_M: f64 = 1.0;

/// Reads an STL file whose unit is not known: metres, unless the mesh read as metres is wider
/// than [`AUTO_MM_WIDTH_M`] along some axis, then millimetres, with a note saying so.
pub fn read_mesh_auto(path: impl AsRef<Path>) -> Result<(TriMesh, Option<String>), StlError> {
    let path = path.as_ref();
    let mesh = read_mesh(path, LengthUnit::Metre)?;
    let width = mesh
        .bounding_box()
        .map_or(0.0, |b| b.extent_m().into_iter().fold(0.0, f64::max));
    if width <= AUTO_MM_WIDTH_M {
        return Ok((mesh, None));
    }
    let note = format!(
        "{}: {width:.0} units wide: taken as millimetres (a knee mesh is not {AUTO_MM_WIDTH_M} m          across; --length-unit m to keep metres)",
        path.display()
    );
    Ok((read_mesh(path, LengthUnit::Millimetre)?, Some(note)))
}

/// Reads an STL file and checks the mesh with [`TriMesh::validate`]: an empty, degenerate or
/// non-manifold mesh is an [`StlError::InvalidMesh`] naming the file.
pub fn read_validated(
    path: impl AsRef<Path>,
    unit: LengthUnit,
) -> Result<(TriMesh, MeshReport), StlError> {
    let path = path.as_ref();
    let mesh = read_mesh(path, unit)?;
    match mesh.validate() {
        Ok(report) => Ok((mesh, report)),
        Err(source) => Err(StlError::InvalidMesh {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Parses STL bytes (either encoding, see the module docs) into a welded mesh in metres.
/// `path` only names the source in errors.
pub fn parse(
    bytes: &[u8],
    path: &Path,
    unit: LengthUnit,
    weld_tolerance_m: f64,
) -> Result<StlFile, StlError> {
    let scale = unit.metres_per_unit();
    let (format, header, corners) = if binary_size_matches(bytes) {
        let (header, corners) = parse_binary(bytes, path)?;
        (StlFormat::Binary, header, corners)
    } else if let Some(text) = as_ascii_stl(bytes) {
        let solid = ascii::parse(text).map_err(|e| StlError::Ascii {
            path: path.to_path_buf(),
            line: e.line,
            message: e.message,
        })?;
        (StlFormat::Ascii, solid.name, solid.corners)
    } else {
        return Err(size_error(bytes, path));
    };
    let corners_m: Vec<[f64; 3]> = corners.iter().map(|c| c.map(|x| x * scale)).collect();
    let mesh =
        weld::mesh_from_soup(&corners_m, weld_tolerance_m).map_err(|source| StlError::Weld {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(StlFile {
        mesh,
        format,
        header,
        corners_in_file: corners.len(),
    })
}

fn announced_triangles(bytes: &[u8]) -> Option<u32> {
    let count: [u8; 4] = bytes.get(HEADER_BYTES..PREAMBLE_BYTES)?.try_into().ok()?;
    Some(u32::from_le_bytes(count))
}

fn expected_binary_bytes(triangles: u32) -> u64 {
    PREAMBLE_BYTES as u64 + TRIANGLE_BYTES as u64 * u64::from(triangles)
}

/// The size identity `84 + 50·n == len`.
fn binary_size_matches(bytes: &[u8]) -> bool {
    announced_triangles(bytes).is_some_and(|n| expected_binary_bytes(n) == bytes.len() as u64)
}

/// The text, when the bytes look like ASCII STL.
fn as_ascii_stl(bytes: &[u8]) -> Option<&str> {
    let text = std::str::from_utf8(bytes).ok()?;
    let starts_solid = text
        .trim_start()
        .get(..5)
        .is_some_and(|w| w.eq_ignore_ascii_case("solid"));
    (starts_solid
        && (contains_ignore_case(text, "facet") || contains_ignore_case(text, "endsolid")))
    .then_some(text)
}

fn contains_ignore_case(hay: &str, needle: &str) -> bool {
    hay.as_bytes()
        .windows(needle.len())
        .any(|w| w.eq_ignore_ascii_case(needle.as_bytes()))
}

/// The error for bytes that are neither a well-sized binary STL nor ASCII STL.
fn size_error(bytes: &[u8], path: &Path) -> StlError {
    let path = path.to_path_buf();
    let actual_bytes = bytes.len();
    let Some(triangles) = announced_triangles(bytes) else {
        return StlError::TooShort { path, actual_bytes };
    };
    let expected_bytes = expected_binary_bytes(triangles);
    if (actual_bytes as u64) < expected_bytes {
        StlError::Truncated {
            path,
            triangles,
            expected_bytes,
            actual_bytes,
        }
    } else {
        StlError::CountMismatch {
            path,
            triangles,
            expected_bytes,
            actual_bytes,
            room_for: (actual_bytes - PREAMBLE_BYTES) / TRIANGLE_BYTES,
        }
    }
}

/// Header text and corners (file units) of a binary STL whose size is already checked.
fn parse_binary(bytes: &[u8], path: &Path) -> Result<(String, Vec<[f64; 3]>), StlError> {
    let header = String::from_utf8_lossy(&bytes[..HEADER_BYTES])
        .trim_end_matches(['\0', ' '])
        .to_string();
    let body = &bytes[PREAMBLE_BYTES..];
    let mut corners = Vec::with_capacity(body.len() / TRIANGLE_BYTES * 3);
    for (t, record) in body.chunks_exact(TRIANGLE_BYTES).enumerate() {
        // Bytes 0..12 hold the facet normal, ignored; 12..48 the corners; 48..50 an attribute.
        for corner in 0..3 {
            let mut p = [0.0f64; 3];
            for (k, x) in p.iter_mut().enumerate() {
                let at = 12 + 12 * corner + 4 * k;
                let raw = [record[at], record[at + 1], record[at + 2], record[at + 3]];
                let value = f32::from_le_bytes(raw);
                if !value.is_finite() {
                    return Err(StlError::NonFinite {
                        path: path.to_path_buf(),
                        triangle: t,
                        corner,
                        value,
                    });
                }
                *x = f64::from(value);
            }
            corners.push(p);
        }
    }
    Ok((header, corners))
}

/// Writes `mesh` as ASCII STL in metres, with shortest round-trip number formatting (reading it
/// back gives the same `f64` coordinates). Corners whose index is out of range are written as the
/// origin; validate first if that matters.
pub fn write_ascii(mesh: &TriMesh, solid_name: &str, out: &mut impl Write) -> std::io::Result<()> {
    let name = solid_name.replace(['\n', '\r'], " ");
    writeln!(out, "solid {name}")?;
    for (t, n) in mesh.triangle_normals().iter().enumerate() {
        let corners = mesh.triangle_corners_m(t).unwrap_or([[0.0; 3]; 3]);
        writeln!(out, "  facet normal {:?} {:?} {:?}", n[0], n[1], n[2])?;
        writeln!(out, "    outer loop")?;
        for c in corners {
            writeln!(out, "      vertex {:?} {:?} {:?}", c[0], c[1], c[2])?;
        }
        writeln!(out, "    endloop")?;
        writeln!(out, "  endfacet")?;
    }
    writeln!(out, "endsolid {name}")
}

/// Writes `mesh` as binary STL in metres (`f32`, so coordinates are rounded to single
/// precision). The header is `header` cut or zero-padded to 80 bytes; it may start with `solid`
/// (readers decide by the size).
pub fn write_binary(mesh: &TriMesh, header: &str, out: &mut impl Write) -> std::io::Result<()> {
    let count = u32::try_from(mesh.triangle_count()).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "more triangles than a binary STL can count (u32)",
        )
    })?;
    let mut head = [0u8; HEADER_BYTES];
    let text = header.as_bytes();
    let len = text.len().min(HEADER_BYTES);
    head[..len].copy_from_slice(&text[..len]);
    out.write_all(&head)?;
    out.write_all(&count.to_le_bytes())?;
    for (t, n) in mesh.triangle_normals().iter().enumerate() {
        let corners = mesh.triangle_corners_m(t).unwrap_or([[0.0; 3]; 3]);
        let mut record = Vec::with_capacity(TRIANGLE_BYTES);
        for x in n.iter().chain(corners.iter().flatten()) {
            record.extend_from_slice(&(*x as f32).to_le_bytes());
        }
        record.extend_from_slice(&0u16.to_le_bytes());
        out.write_all(&record)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
