//! Indexed triangle meshes ([`TriMesh`]) in metres, with the geometry and topology checks that
//! contact detection needs.
//!
//! # Tour
//! - [`TriMesh`]: shared vertices (`vertices_m`, metres) and triangles (`triangles`, three vertex
//!   indices each, counter-clockwise seen from outside, so the right-hand normal points out).
//! - Geometry: [`TriMesh::bounding_box`], [`TriMesh::area_m2`], [`TriMesh::triangle_normals`],
//!   [`TriMesh::vertex_normals`] (area weighted), [`TriMesh::vertex_areas_m2`] (one third of the
//!   adjacent triangles' area, the weight that removes mesh-density bias).
//! - Topology and checks: [`TriMesh::validate`] gives a [`MeshReport`] (edges, boundary edges,
//!   Euler characteristic, connected pieces, orientation) or a [`MeshError`] for an empty mesh, an
//!   index out of range, a non-finite vertex, degenerate triangles or non-manifold edges.
//! - [`weld`]: turning a triangle soup (STL stores every corner separately) into shared vertices.
//! - [`LengthUnit`]: the unit a file stores lengths in; readers convert to metres with it.
//!
//! # Conventions
//! genu meshes are in **metres**. A reader takes the file's unit and converts once, at the boundary.

pub mod weld;

use std::collections::HashMap;

/// The length unit a mesh file stores its coordinates in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Metres (OpenSim geometry, the Grand Challenge STLs).
    Metre,
    /// Millimetres (most CAD and scanner exports).
    Millimetre,
}

impl LengthUnit {
    /// Metres per file unit: the factor a reader multiplies each coordinate by.
    pub fn metres_per_unit(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Millimetre => 1e-3,
        }
    }
}

/// An axis-aligned bounding box, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest x, y, z over all vertices (m).
    pub min_m: [f64; 3],
    /// Largest x, y, z over all vertices (m).
    pub max_m: [f64; 3],
}

impl Aabb {
    /// Edge lengths of the box, `max_m - min_m` (m).
    pub fn extent_m(&self) -> [f64; 3] {
        [
            self.max_m[0] - self.min_m[0],
            self.max_m[1] - self.min_m[1],
            self.max_m[2] - self.min_m[2],
        ]
    }
}

/// A triangle counts as degenerate when its doubled area is at most this fraction of its longest
/// edge squared, i.e. its height is below 1e-12 of its length: collinear up to rounding.
pub const DEGENERATE_RELATIVE_HEIGHT: f64 = 1e-12;

/// Why a mesh cannot be used as a surface.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// No triangles (or no vertices) at all.
    #[error("empty mesh: {vertices} vertices, {triangles} triangles")]
    Empty {
        /// Number of vertices.
        vertices: usize,
        /// Number of triangles.
        triangles: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        /// Triangle number (0-based).
        triangle: usize,
        /// The offending vertex index.
        index: u32,
        /// Number of vertices.
        vertices: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate {value_m:?}")]
    NonFiniteVertex {
        /// Vertex number (0-based).
        vertex: usize,
        /// Its coordinates (m).
        value_m: [f64; 3],
    },
    /// Triangles with a repeated vertex or (almost) collinear corners.
    #[error(
        "{count} degenerate triangle(s) (repeated vertex or zero area), the first is triangle {first}"
    )]
    Degenerate {
        /// How many triangles are degenerate.
        count: usize,
        /// The first one (0-based).
        first: usize,
    },
    /// Edges shared by more than two triangles.
    #[error(
        "{count} non-manifold edge(s) (shared by more than two triangles), the first is \
         vertices {} and {}, shared by {first_triangles} triangles",
        first_edge[0], first_edge[1]
    )]
    NonManifold {
        /// How many edges are shared by more than two triangles.
        count: usize,
        /// The first such edge, as its two vertex indices (smaller first).
        first_edge: [u32; 2],
        /// How many triangles share that edge.
        first_triangles: usize,
    },
}

/// Topology of a valid mesh, as found by [`TriMesh::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeshReport {
    /// Number of vertices V.
    pub vertices: usize,
    /// Number of distinct edges E.
    pub edges: usize,
    /// Number of triangles F.
    pub triangles: usize,
    /// Edges used by exactly one triangle: 0 for a closed surface.
    pub boundary_edges: usize,
    /// Interior edges walked in the same direction by both of their triangles: 0 when the
    /// triangles are consistently oriented.
    pub misoriented_edges: usize,
    /// Vertices used by no triangle.
    pub unused_vertices: usize,
    /// Edge-connected pieces of the surface.
    pub components: usize,
    /// Euler characteristic V − E + F (over used vertices): 2 per closed sphere-like piece, 1 per
    /// disc-like open piece.
    pub euler_characteristic: i64,
    /// Total area (m²).
    pub area_m2: f64,
}

impl MeshReport {
    /// Closed: every edge has two triangles.
    pub fn is_closed(&self) -> bool {
        self.boundary_edges == 0
    }
}

/// An indexed triangle mesh in metres.
///
/// Triangles list vertex indices counter-clockwise seen from outside (right-hand rule gives the
/// outward normal), as STL and OpenSim geometry do.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions (m).
    pub vertices_m: Vec<[f64; 3]>,
    /// Triangles as three indices into `vertices_m`.
    pub triangles: Vec<[u32; 3]>,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn normalised(a: [f64; 3]) -> [f64; 3] {
    let n = norm(a);
    if n > 0.0 && n.is_finite() {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        [0.0; 3]
    }
}

impl TriMesh {
    /// A mesh from vertices (m) and triangles; see [`TriMesh::validate`] for the checks.
    pub fn new(vertices_m: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Self {
        Self {
            vertices_m,
            triangles,
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertices_m.len()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Corner positions of triangle `t` (m), or `None` when `t` or one of its indices is out of
    /// range.
    pub fn triangle_corners_m(&self, t: usize) -> Option<[[f64; 3]; 3]> {
        let [a, b, c] = *self.triangles.get(t)?;
        let v = |i: u32| self.vertices_m.get(i as usize).copied();
        Some([v(a)?, v(b)?, v(c)?])
    }

    /// Unnormalised normal of triangle `t`: (b − a) × (c − a), whose length is twice the area.
    fn doubled_area_vector(&self, t: usize) -> [f64; 3] {
        match self.triangle_corners_m(t) {
            Some([a, b, c]) => cross(sub(b, a), sub(c, a)),
            None => [0.0; 3],
        }
    }

    /// Bounding box of all vertices, `None` for a mesh without vertices.
    pub fn bounding_box(&self) -> Option<Aabb> {
        let first = *self.vertices_m.first()?;
        let mut bb = Aabb {
            min_m: first,
            max_m: first,
        };
        for v in &self.vertices_m {
            for (k, &x) in v.iter().enumerate() {
                bb.min_m[k] = bb.min_m[k].min(x);
                bb.max_m[k] = bb.max_m[k].max(x);
            }
        }
        Some(bb)
    }

    /// Area of triangle `t` (m²); 0 for an index out of range.
    pub fn triangle_area_m2(&self, t: usize) -> f64 {
        0.5 * norm(self.doubled_area_vector(t))
    }

    /// Total surface area (m²).
    pub fn area_m2(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| self.triangle_area_m2(t))
            .sum()
    }

    /// Unit normal of each triangle (right-hand rule); the zero vector for a degenerate one.
    pub fn triangle_normals(&self) -> Vec<[f64; 3]> {
        (0..self.triangles.len())
            .map(|t| normalised(self.doubled_area_vector(t)))
            .collect()
    }

    /// Unit normal at each vertex: the area-weighted mean of the adjacent triangles' normals
    /// (zero for a vertex no triangle uses).
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let mut sum = vec![[0.0; 3]; self.vertices_m.len()];
        for (t, tri) in self.triangles.iter().enumerate() {
            // The doubled area vector already weighs the normal by area.
            let n = self.doubled_area_vector(t);
            for &i in tri {
                if let Some(s) = sum.get_mut(i as usize) {
                    for k in 0..3 {
                        s[k] += n[k];
                    }
                }
            }
        }
        sum.into_iter().map(normalised).collect()
    }

    /// Area attributed to each vertex (m²): one third of each adjacent triangle's area. Sums to
    /// [`TriMesh::area_m2`].
    pub fn vertex_areas_m2(&self) -> Vec<f64> {
        let mut area = vec![0.0; self.vertices_m.len()];
        for (t, tri) in self.triangles.iter().enumerate() {
            let third = self.triangle_area_m2(t) / 3.0;
            for &i in tri {
                if let Some(a) = area.get_mut(i as usize) {
                    *a += third;
                }
            }
        }
        area
    }

    /// Whether triangle `t` has a repeated vertex or height below
    /// [`DEGENERATE_RELATIVE_HEIGHT`] of its longest edge.
    pub fn is_degenerate(&self, t: usize) -> bool {
        let Some(&[a, b, c]) = self.triangles.get(t) else {
            return false;
        };
        if a == b || b == c || a == c {
            return true;
        }
        let Some([pa, pb, pc]) = self.triangle_corners_m(t) else {
            return false;
        };
        let longest = norm(sub(pb, pa))
            .max(norm(sub(pc, pb)))
            .max(norm(sub(pa, pc)));
        let doubled_area = norm(cross(sub(pb, pa), sub(pc, pa)));
        doubled_area <= DEGENERATE_RELATIVE_HEIGHT * longest * longest
    }

    /// Checks the mesh and describes its topology.
    ///
    /// Errors, in this order: [`MeshError::Empty`], [`MeshError::IndexOutOfRange`],
    /// [`MeshError::NonFiniteVertex`], [`MeshError::Degenerate`], [`MeshError::NonManifold`].
    /// Open surfaces (boundary edges) and inconsistent orientation are not errors: they are
    /// counted in the [`MeshReport`].
    pub fn validate(&self) -> Result<MeshReport, MeshError> {
        let (nv, nt) = (self.vertices_m.len(), self.triangles.len());
        if nv == 0 || nt == 0 {
            return Err(MeshError::Empty {
                vertices: nv,
                triangles: nt,
            });
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= nv) {
                return Err(MeshError::IndexOutOfRange {
                    triangle: t,
                    index,
                    vertices: nv,
                });
            }
        }
        if let Some((vertex, &value_m)) = self
            .vertices_m
            .iter()
            .enumerate()
            .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
        {
            return Err(MeshError::NonFiniteVertex { vertex, value_m });
        }
        let degenerate: Vec<usize> = (0..nt).filter(|&t| self.is_degenerate(t)).collect();
        if let Some(&first) = degenerate.first() {
            return Err(MeshError::Degenerate {
                count: degenerate.len(),
                first,
            });
        }

        let edges = self.edge_uses();
        let mut non_manifold: Vec<([u32; 2], &EdgeUse)> = edges
            .iter()
            .filter(|(_, u)| u.triangles > 2)
            .map(|(e, u)| (*e, u))
            .collect();
        if !non_manifold.is_empty() {
            non_manifold.sort_by_key(|(e, _)| *e); // deterministic "first"
            let (first_edge, first) = non_manifold[0];
            return Err(MeshError::NonManifold {
                count: non_manifold.len(),
                first_edge,
                first_triangles: first.triangles,
            });
        }
        let boundary_edges = edges.values().filter(|u| u.triangles == 1).count();
        let misoriented_edges = edges
            .values()
            .filter(|u| u.triangles == 2 && u.forward != 1)
            .count();

        let mut used = vec![false; nv];
        for tri in &self.triangles {
            for &i in tri {
                used[i as usize] = true;
            }
        }
        let used_count = used.iter().filter(|&&u| u).count();
        let components = self.components(&used);
        let euler_characteristic = used_count as i64 - edges.len() as i64 + nt as i64;
        Ok(MeshReport {
            vertices: nv,
            edges: edges.len(),
            triangles: nt,
            boundary_edges,
            misoriented_edges,
            unused_vertices: nv - used_count,
            components,
            euler_characteristic,
            area_m2: self.area_m2(),
        })
    }

    /// Every undirected edge with how many triangles use it and how many walk it from the
    /// smaller to the larger index. Indices must be in range.
    fn edge_uses(&self) -> HashMap<[u32; 2], EdgeUse> {
        let mut edges: HashMap<[u32; 2], EdgeUse> =
            HashMap::with_capacity(self.triangles.len() * 2);
        for tri in &self.triangles {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = [a.min(b), a.max(b)];
                let e = edges.entry(key).or_default();
                e.triangles += 1;
                if a < b {
                    e.forward += 1;
                }
            }
        }
        edges
    }

    /// Number of edge-connected pieces among the used vertices (union–find).
    fn components(&self, used: &[bool]) -> usize {
        let mut parent: Vec<u32> = (0..used.len() as u32).collect();
        fn find(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                let up = parent[parent[i as usize] as usize];
                parent[i as usize] = up; // path halving
                i = up;
            }
            i
        }
        for tri in &self.triangles {
            let r0 = find(&mut parent, tri[0]);
            for &i in &tri[1..] {
                let r = find(&mut parent, i);
                if r != r0 {
                    parent[r as usize] = r0;
                }
            }
        }
        (0..used.len() as u32)
            .filter(|&i| used[i as usize] && find(&mut parent, i) == i)
            .count()
    }
}

#[derive(Debug, Default, Clone, Copy)]
struct EdgeUse {
    triangles: usize,
    forward: usize,
}

#[cfg(test)]
mod tests {
    // Exact float comparisons: the cube's coordinates are small integers.
    #![allow(clippy::float_cmp)]
    use super::*;

    /// Unit cube, 12 outward triangles.
    fn cube() -> TriMesh {
        let v = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3], // z = 0, normal −z
            [4, 5, 6],
            [5, 7, 6], // z = 1
            [0, 1, 4],
            [1, 5, 4], // y = 0
            [2, 6, 3],
            [3, 6, 7], // y = 1
            [0, 4, 2],
            [2, 4, 6], // x = 0
            [1, 3, 5],
            [3, 7, 5], // x = 1
        ];
        TriMesh::new(v, t)
    }

    #[test]
    fn cube_geometry_and_topology() {
        let m = cube();
        let r = m.validate().unwrap();
        assert_eq!((r.vertices, r.edges, r.triangles), (8, 18, 12));
        assert_eq!(r.euler_characteristic, 2);
        assert!(r.is_closed());
        assert_eq!(r.misoriented_edges, 0);
        assert_eq!(r.components, 1);
        assert!((m.area_m2() - 6.0).abs() < 1e-12);
        let bb = m.bounding_box().unwrap();
        assert_eq!(bb.extent_m(), [1.0, 1.0, 1.0]);
        // Outward normals: each points away from the centre.
        for (t, n) in m.triangle_normals().iter().enumerate() {
            let c = m.triangle_corners_m(t).unwrap();
            let centroid: Vec<f64> = (0..3)
                .map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0)
                .collect();
            let out: f64 = (0..3).map(|k| n[k] * (centroid[k] - 0.5)).sum();
            assert!(out > 0.0, "triangle {t} normal {n:?} points inward");
        }
        // Vertex normals of a cube corner are along the diagonal (±1,±1,±1)/√3 up to the
        // uneven split of faces into triangles; check the octant and unit length.
        for (v, n) in m.vertices_m.iter().zip(m.vertex_normals()) {
            assert!((norm(n) - 1.0).abs() < 1e-12);
            for k in 0..3 {
                assert_eq!(n[k] > 0.0, v[k] > 0.5);
            }
        }
        let areas = m.vertex_areas_m2();
        assert!((areas.iter().sum::<f64>() - 6.0).abs() < 1e-12);
    }

    #[test]
    fn open_and_misoriented_surfaces_are_reported() {
        let mut m = cube();
        m.triangles.truncate(10); // drop the x = 1 face: an open box
        let r = m.validate().unwrap();
        assert_eq!(r.boundary_edges, 4);
        assert_eq!(r.euler_characteristic, 1); // a disc
        m.triangles[0] = [0, 1, 2]; // flip one triangle
        let r = m.validate().unwrap();
        assert_eq!(r.misoriented_edges, 3);
    }

    #[test]
    fn empty_degenerate_nonmanifold_and_bad_indices_are_errors() {
        assert!(matches!(
            TriMesh::default().validate(),
            Err(MeshError::Empty { .. })
        ));
        let mut m = cube();
        m.triangles.push([0, 0, 1]);
        assert_eq!(
            m.validate(),
            Err(MeshError::Degenerate {
                count: 1,
                first: 12
            })
        );
        let mut m = cube();
        m.vertices_m.push([0.5, 0.0, 0.0]); // on the edge 0–1: a zero-area sliver
        m.triangles.push([0, 1, 8]);
        assert!(matches!(m.validate(), Err(MeshError::Degenerate { .. })));
        let mut m = cube();
        m.vertices_m.push([0.5, 0.5, 0.5]);
        m.triangles.push([0, 1, 8]); // a fin on the edge 0–1: three triangles share it
        let err = m.validate().unwrap_err();
        assert_eq!(
            err,
            MeshError::NonManifold {
                count: 1,
                first_edge: [0, 1],
                first_triangles: 3
            }
        );
        assert!(err.to_string().contains("non-manifold"));
        let mut m = cube();
        m.triangles.push([0, 1, 99]);
        assert!(matches!(
            m.validate(),
            Err(MeshError::IndexOutOfRange { index: 99, .. })
        ));
        let mut m = cube();
        m.vertices_m[3][1] = f64::NAN;
        assert!(matches!(
            m.validate(),
            Err(MeshError::NonFiniteVertex { vertex: 3, .. })
        ));
    }

    #[test]
    fn two_separate_pieces_are_two_components() {
        let mut m = cube();
        let shifted: Vec<[f64; 3]> = m
            .vertices_m
            .iter()
            .map(|v| [v[0] + 3.0, v[1], v[2]])
            .collect();
        m.vertices_m.extend(shifted);
        let more: Vec<[u32; 3]> = m.triangles.iter().map(|t| t.map(|i| i + 8)).collect();
        m.triangles.extend(more);
        let r = m.validate().unwrap();
        assert_eq!(r.components, 2);
        assert_eq!(r.euler_characteristic, 4);
    }
}
