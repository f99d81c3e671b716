//! Closest points and signed distances from query points to a triangle mesh.
//!
//! # Tour
//! - [`MeshDistance`]: the query, `closest(query_m) -> Option<ClosestPoint>` (and
//!   [`MeshDistance::closest_within`], which may stop early beyond a distance).
//! - [`Bvh`] ([`bvh`]): the spatial index to use, built once per mesh (≈ 35 ms for the 25k
//!   triangles of the DM femoral component); ≈ 2 µs per query a few millimetres from it.
//! - [`BruteForce`]: every triangle for every query, the oracle the index is tested against.
//! - [`triangle`]: the exact point–triangle closest point (Ericson §5.1.5) and the [`Feature`] it
//!   lands on.
//! - The sign: the angle-weighted pseudo-normal of that feature (Bærentzen & Aanæs 2005), in
//!   the private `pseudo_normal` module.
//!
//! # Conventions
//! - Metres, in the mesh's own frame: move the query points into it, never the mesh.
//! - [`ClosestPoint::signed_distance_m`] is positive on the side the surface normal points to
//!   (outside, for a closed mesh whose triangles are counter-clockwise seen from outside, as
//!   [`TriMesh`] requires) and negative behind it. The sign is taken from the pseudo-normal of
//!   the closest feature: the face normal inside a face, the sum of the two face normals on an
//!   edge, the angle-weighted vertex normal at a corner. That makes it exact near edges and
//!   corners, where the closest triangle's own normal can point the wrong way. On a boundary
//!   edge of an open surface the single face normal is used; a query exactly in the tangent plane
//!   of the closest feature (beyond the rim of an open surface, in its plane) counts as positive.
//! - Ties (several triangles at exactly the same distance, e.g. at a shared corner) go to the
//!   lowest triangle index, in [`Bvh`] and [`BruteForce`] alike.

pub mod bvh;
mod pseudo_normal;
pub mod triangle;

pub use bvh::Bvh;
pub use triangle::{Feature, Prepared, closest_point_on_triangle};

use crate::io::mesh::TriMesh;
use pseudo_normal::PseudoNormals;
use triangle::distance2;

/// Closest point of a mesh to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The closest point on the surface (m, mesh frame).
    pub point_m: [f64; 3],
    /// Distance from the query to it (m, ≥ 0).
    pub distance_m: f64,
    /// `±distance_m`: > 0 on the side the surface normal points to, < 0 behind (see the
    /// [module conventions](self)).
    pub signed_distance_m: f64,
    /// Index of the triangle the point lies on (the lowest one on a tie).
    pub triangle: u32,
}

/// Closest-point queries against one mesh.
pub trait MeshDistance {
    /// The closest point of the mesh to `query_m` (m, mesh frame).
    ///
    /// `None` only for an empty mesh (or a query with a NaN or infinite coordinate).
    fn closest(&self, query_m: [f64; 3]) -> Option<ClosestPoint>;

    /// As [`MeshDistance::closest`], but `None` when nothing lies within `max_distance_m`
    /// (inclusive). An index uses the bound to stop early, which is what makes contact queries
    /// of distant points cheap.
    fn closest_within(&self, query_m: [f64; 3], max_distance_m: f64) -> Option<ClosestPoint> {
        self.closest(query_m)
            .filter(|c| c.distance_m <= max_distance_m)
    }

    /// As [`MeshDistance::closest_within`], with a triangle (mesh index) likely to be the answer
    /// or near it, e.g. the answer for a nearby query. The answer is the same with any hint or
    /// none (an index only uses it to bound its search from the start; an out-of-range hint is
    /// ignored).
    fn closest_within_hinted(
        &self,
        query_m: [f64; 3],
        max_distance_m: f64,
        hint: Option<u32>,
    ) -> Option<ClosestPoint> {
        let _ = hint;
        self.closest_within(query_m, max_distance_m)
    }
}

/// Why a mesh cannot be indexed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DistanceError {
    /// The mesh has no triangles.
    #[error("empty mesh: no triangles to measure distances to")]
    EmptyMesh,
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFinite {
        /// Vertex number (0-based).
        vertex: usize,
    },
    /// A triangle names a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        /// Triangle number (0-based).
        triangle: usize,
        /// The offending vertex index.
        index: u32,
        /// Number of vertices.
        vertices: usize,
    },
}

/// Whether a candidate at squared distance `d2` on triangle `id` beats the best so far: nearer,
/// or as near with a lower triangle index (so every method breaks ties the same way).
fn better(d2: f64, id: u32, best_d2: f64, best_id: u32) -> bool {
    d2 < best_d2 || (d2 <= best_d2 && id < best_id)
}

/// The brute-force oracle: tests every triangle for every query, O(triangles) each.
///
/// No checks: triangles with an index out of range are skipped and non-finite vertices never
/// win. Use [`Bvh`] for real work; this is what it is tested against (same triangle test, so
/// the same answers to the last bit).
#[derive(Debug, Clone)]
pub struct BruteForce<'a> {
    mesh: &'a TriMesh,
    /// The mesh's valid triangles, prepared, with their index.
    triangles: Vec<(u32, Prepared)>,
    normals: PseudoNormals,
}

impl<'a> BruteForce<'a> {
    /// Prepares the triangles and pseudo-normals of `mesh` (O(triangles)); the queries scan it.
    pub fn new(mesh: &'a TriMesh) -> Self {
        let triangles = (0..mesh.triangles.len())
            .filter_map(|t| Some((t as u32, Prepared::new(mesh.triangle_corners_m(t)?))))
            .collect();
        Self {
            mesh,
            triangles,
            normals: PseudoNormals::new(mesh),
        }
    }

    /// The mesh queried.
    pub fn mesh(&self) -> &TriMesh {
        self.mesh
    }
}

impl MeshDistance for BruteForce<'_> {
    fn closest(&self, query_m: [f64; 3]) -> Option<ClosestPoint> {
        if !query_m.iter().all(|x| x.is_finite()) {
            return None;
        }
        let mut best: Option<(u32, [f64; 3], Feature)> = None;
        let mut best_d2 = f64::INFINITY;
        for &(id, ref triangle) in &self.triangles {
            let (q, feature) = triangle.closest(query_m);
            let d2 = distance2(query_m, q);
            if better(d2, id, best_d2, best.map_or(u32::MAX, |b| b.0)) {
                best_d2 = d2;
                best = Some((id, q, feature));
            }
        }
        best.map(|(triangle, q, feature)| ClosestPoint {
            point_m: q,
            distance_m: best_d2.sqrt(),
            signed_distance_m: self.normals.signed(query_m, q, triangle as usize, feature),
            triangle,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::collections::HashMap;

    /// SplitMix64: a tiny deterministic generator, so failures reproduce.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.uniform()
        }
        fn in_box(&mut self, lo: [f64; 3], hi: [f64; 3]) -> [f64; 3] {
            [0, 1, 2].map(|k| self.range(lo[k], hi[k]))
        }
        fn unit_vector(&mut self) -> [f64; 3] {
            loop {
                let v = self.in_box([-1.0; 3], [1.0; 3]);
                let n = norm(v);
                if n > 0.1 && n <= 1.0 {
                    return v.map(|x| x / n);
                }
            }
        }
        fn index(&mut self, n: usize) -> usize {
            ((self.uniform() * n as f64) as usize).min(n - 1)
        }
    }

    fn norm(a: [f64; 3]) -> f64 {
        a.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]])
    }

    fn add(a: [f64; 3], s: f64, d: [f64; 3]) -> [f64; 3] {
        [a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]]
    }

    /// A unit-spaced n × n grid of quads on [0, s]² in z = 0, normal +z.
    fn grid(n: u32, s: f64) -> TriMesh {
        let h = s / n as f64;
        let mut v = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                v.push([i as f64 * h, j as f64 * h, 0.0]);
            }
        }
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let mut t = Vec::new();
        for j in 0..n {
            for i in 0..n {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        TriMesh::new(v, t)
    }

    /// The closed surface of a set of unit voxels (outward, counter-clockwise), welded.
    fn voxels(filled: &[[i32; 3]]) -> TriMesh {
        let mut index: HashMap<[i32; 3], u32> = HashMap::new();
        let mut v = Vec::new();
        let mut t = Vec::new();
        let mut id = |p: [i32; 3]| {
            *index.entry(p).or_insert_with(|| {
                v.push(p.map(f64::from));
                (v.len() - 1) as u32
            })
        };
        for &c in filled {
            for axis in 0..3 {
                for dir in [-1, 1] {
                    let mut n = c;
                    n[axis] += dir;
                    if filled.contains(&n) {
                        continue;
                    }
                    // The face square in the plane axis = c + (dir > 0), spanned by u, w with
                    // u × w along +axis.
                    let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
                    let mut o = c;
                    o[axis] += i32::from(dir > 0);
                    let corner = |du: i32, dw: i32| {
                        let mut p = o;
                        p[u] += du;
                        p[w] += dw;
                        p
                    };
                    let q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)].map(&mut id);
                    if dir > 0 {
                        t.push([q[0], q[1], q[2]]);
                        t.push([q[0], q[2], q[3]]);
                    } else {
                        t.push([q[0], q[2], q[1]]);
                        t.push([q[0], q[3], q[2]]);
                    }
                }
            }
        }
        TriMesh::new(v, t)
    }

    /// Distance from `p` to the axis-aligned box [lo, hi] (0 inside).
    fn box_distance(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
        norm([0, 1, 2].map(|k| (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0)))
    }

    /// Exact signed distance to the surface of a voxel set inside the grid [0, n]³: outside, the
    /// distance to the nearest filled voxel; inside, the distance to the nearest empty voxel or
    /// to the outside of the grid.
    fn voxel_signed_distance(p: [f64; 3], filled: &[[i32; 3]], n: i32) -> f64 {
        let cell = |c: &[i32; 3]| (c.map(f64::from), c.map(|x| f64::from(x + 1)));
        let inside = filled.iter().any(|c| {
            let (lo, hi) = cell(c);
            (0..3).all(|k| p[k] > lo[k] && p[k] < hi[k])
        });
        if inside {
            let mut d = (0..3)
                .map(|k| p[k].min(f64::from(n) - p[k]))
                .fold(f64::INFINITY, f64::min);
            for x in 0..n {
                for y in 0..n {
                    for z in 0..n {
                        if !filled.contains(&[x, y, z]) {
                            let (lo, hi) = cell(&[x, y, z]);
                            d = d.min(box_distance(p, lo, hi));
                        }
                    }
                }
            }
            -d
        } else {
            filled
                .iter()
                .map(|c| {
                    let (lo, hi) = cell(c);
                    box_distance(p, lo, hi)
                })
                .fold(f64::INFINITY, f64::min)
        }
    }

    /// A subdivided icosahedron on the sphere of `radius_m` about the origin, outward.
    pub(crate) fn icosphere(subdivisions: u32, radius_m: f64) -> TriMesh {
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        let mut v: Vec<[f64; 3]> = vec![
            [-1.0, g, 0.0],
            [1.0, g, 0.0],
            [-1.0, -g, 0.0],
            [1.0, -g, 0.0],
            [0.0, -1.0, g],
            [0.0, 1.0, g],
            [0.0, -1.0, -g],
            [0.0, 1.0, -g],
            [g, 0.0, -1.0],
            [g, 0.0, 1.0],
            [-g, 0.0, -1.0],
            [-g, 0.0, 1.0],
        ];
        let mut t: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..subdivisions {
            let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
            let mut next = Vec::new();
            for [a, b, c] in t {
                let mut m = |i: u32, j: u32| {
                    *mid.entry((i.min(j), i.max(j))).or_insert_with(|| {
                        let (p, q) = (v[i as usize], v[j as usize]);
                        v.push([0, 1, 2].map(|k| (p[k] + q[k]) / 2.0));
                        (v.len() - 1) as u32
                    })
                };
                let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            t = next;
        }
        let v = v
            .into_iter()
            .map(|p| p.map(|x| x * radius_m / norm(p)))
            .collect();
        TriMesh::new(v, t)
    }

    /// The corner tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1), outward. Its edges on the
    /// slanted face are sharp (54.7° inside), where a face normal alone gives wrong signs.
    fn tetrahedron() -> TriMesh {
        TriMesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
    }

    /// Both methods on the same query: the same distance, the same point up to ties, the same
    /// sign. Returns the index's answer and whether it was a tie won by another triangle.
    fn agree_tie(
        bvh: &Bvh,
        brute: &BruteForce<'_>,
        mesh: &TriMesh,
        p: [f64; 3],
    ) -> (ClosestPoint, bool) {
        let a = bvh.closest(p).unwrap();
        let b = brute.closest(p).unwrap();
        // Same arithmetic on the same corners: equal to rounding, far below 1e-9 m.
        assert!(
            (a.distance_m - b.distance_m).abs() <= 1e-9,
            "{p:?}: bvh {a:?} vs brute force {b:?}"
        );
        if a.triangle != b.triangle {
            // A tie: the index's triangle is exactly as close.
            let corners = mesh.triangle_corners_m(a.triangle as usize).unwrap();
            let (q, _) = closest_point_on_triangle(p, corners);
            assert!(
                (dist(p, q) - b.distance_m).abs() <= 1e-15,
                "{p:?}: not a tie"
            );
        } else {
            assert!(dist(a.point_m, b.point_m) <= 1e-12, "{p:?}: {a:?} vs {b:?}");
        }
        if a.distance_m > 1e-12 {
            assert_eq!(
                a.signed_distance_m < 0.0,
                b.signed_distance_m < 0.0,
                "{p:?}: {a:?} vs {b:?}"
            );
        }
        assert!((a.signed_distance_m.abs() - a.distance_m).abs() <= 1e-15);
        (a, a.triangle != b.triangle)
    }

    fn agree(bvh: &Bvh, brute: &BruteForce<'_>, mesh: &TriMesh, p: [f64; 3]) -> ClosestPoint {
        agree_tie(bvh, brute, mesh, p).0
    }

    #[test]
    fn an_empty_mesh_is_an_error() {
        assert_eq!(
            Bvh::new(&TriMesh::default()).unwrap_err(),
            DistanceError::EmptyMesh
        );
        let no_triangles = TriMesh::new(vec![[0.0; 3]; 3], vec![]);
        assert_eq!(
            Bvh::new(&no_triangles).unwrap_err(),
            DistanceError::EmptyMesh
        );
        assert!(BruteForce::new(&no_triangles).closest([1.0; 3]).is_none());
        assert!(
            DistanceError::EmptyMesh
                .to_string()
                .contains("no triangles")
        );
    }

    #[test]
    fn a_non_finite_vertex_or_a_bad_index_is_an_error() {
        let mut m = tetrahedron();
        m.vertices_m[2][1] = f64::NAN;
        assert_eq!(
            Bvh::new(&m).unwrap_err(),
            DistanceError::NonFinite { vertex: 2 }
        );
        m.vertices_m[2][1] = 1.0;
        m.vertices_m[3][0] = f64::INFINITY;
        let err = Bvh::new(&m).unwrap_err();
        assert_eq!(err, DistanceError::NonFinite { vertex: 3 });
        assert!(err.to_string().contains("vertex 3"));
        let mut m = tetrahedron();
        m.triangles.push([0, 1, 9]);
        let err = Bvh::new(&m).unwrap_err();
        assert_eq!(
            err,
            DistanceError::IndexOutOfRange {
                triangle: 4,
                index: 9,
                vertices: 4
            }
        );
        assert!(err.to_string().contains("triangle 4"));
        // The oracle skips the bad triangle instead.
        let c = BruteForce::new(&m).closest([-1.0, 0.2, 0.2]).unwrap();
        assert!((c.distance_m - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_plane_grid_gives_the_clamped_point_and_the_side() {
        let m = grid(4, 1.0);
        let bvh = Bvh::new(&m).unwrap();
        let brute = BruteForce::new(&m);
        let mut rng = Rng(1);
        for _ in 0..3000 {
            let p = rng.in_box([-1.0, -1.0, -1.0], [2.0, 2.0, 1.0]);
            let c = agree(&bvh, &brute, &m, p);
            let want = [p[0].clamp(0.0, 1.0), p[1].clamp(0.0, 1.0), 0.0];
            assert!(dist(c.point_m, want) < 1e-12, "{p:?}: {c:?}");
            assert!((c.distance_m - dist(p, want)).abs() < 1e-12);
            // Above the plane (normal +z) is positive, below negative, also beyond the rim
            // where the closest feature is a boundary edge or corner.
            assert_eq!(c.signed_distance_m > 0.0, p[2] > 0.0, "{p:?}: {c:?}");
        }
        // A point on the surface: distance 0.
        let c = bvh.closest([0.3, 0.6, 0.0]).unwrap();
        assert!(c.distance_m < 1e-15 && c.signed_distance_m.abs() < 1e-15);
    }

    #[test]
    fn a_single_unit_square_exactly() {
        let m = grid(1, 1.0);
        let bvh = Bvh::new(&m).unwrap();
        let cases = [
            ([0.5, 0.25, 2.0], [0.5, 0.25, 0.0], 2.0),
            ([0.5, 0.25, -0.5], [0.5, 0.25, 0.0], -0.5),
            ([2.0, 0.5, 0.0], [1.0, 0.5, 0.0], 1.0), // in-plane beyond the rim: positive
            ([-3.0, -4.0, 0.0], [0.0, 0.0, 0.0], 5.0),
            ([1.0 + 3.0, 0.5, -4.0], [1.0, 0.5, 0.0], -5.0),
        ];
        for (p, q, signed) in cases {
            let c = bvh.closest(p).unwrap();
            assert!(dist(c.point_m, q) < 1e-15, "{p:?}: {c:?}");
            assert!((c.signed_distance_m - signed).abs() < 1e-12, "{p:?}: {c:?}");
        }
    }

    #[test]
    fn tetrahedron_distances_and_signs_near_sharp_edges() {
        let m = tetrahedron();
        let bvh = Bvh::new(&m).unwrap();
        let brute = BruteForce::new(&m);
        let s3 = 3f64.sqrt();
        // Analytic points outside: beyond a corner, a face, an edge.
        let out = [1.0 / s3, 1.0 / s3, 1.0 / s3];
        let t = 0.3;
        let edge_dir = {
            let d = [out[0], out[1], out[2] - 1.0]; // between the normals of z = 0 and the slant
            d.map(|x| x / norm(d))
        };
        let cases = [
            ([-t, -t, -t], [0.0, 0.0, 0.0], t * s3),
            ([1.0 + t, -t, -t], [1.0, 0.0, 0.0], t * s3),
            (add([1.0 / 3.0; 3], t, out), [1.0 / 3.0; 3], t),
            (add([0.5, 0.5, 0.0], t, edge_dir), [0.5, 0.5, 0.0], t),
        ];
        for (p, q, d) in cases {
            let c = agree(&bvh, &brute, &m, p);
            assert!(dist(c.point_m, q) < 1e-12, "{p:?}: {c:?}");
            assert!((c.signed_distance_m - d).abs() < 1e-12, "{p:?}: {c:?}");
        }
        // Random points near the sharp edges and corners: the sign is the inside test, and
        // inside the distance is the nearest face plane's. A face normal alone gets some of
        // these wrong (counted, so the test is known to probe the hard cases).
        let normals = m.triangle_normals();
        let corners = &m.vertices_m;
        let mut rng = Rng(2);
        let mut face_normal_wrong = 0;
        for _ in 0..5000 {
            let (a, b) = (rng.index(4), rng.index(4));
            let along = [0, 1, 2].map(|k| corners[b][k] - corners[a][k]);
            let base = add(corners[a], rng.uniform(), along);
            let p = add(base, rng.range(0.0, 0.2), rng.unit_vector());
            let c = agree(&bvh, &brute, &m, p);
            if c.distance_m < 1e-9 {
                continue;
            }
            // Depth below each face plane (x = 0, y = 0, z = 0, the slant): all > 0 inside,
            // where the distance is the smallest of them.
            let depths = [p[0], p[1], p[2], (1.0 - p[0] - p[1] - p[2]) / s3];
            let inside = depths.iter().all(|&x| x > 0.0);
            assert_eq!(c.signed_distance_m < 0.0, inside, "{p:?}: {c:?}");
            if inside {
                let depth = depths.into_iter().fold(f64::INFINITY, f64::min);
                assert!(
                    (c.distance_m - depth).abs() < 1e-12,
                    "{p:?}: {c:?} vs {depth}"
                );
            }
            let n = normals[c.triangle as usize];
            let d = [0, 1, 2].map(|k| p[k] - c.point_m[k]);
            if (d[0] * n[0] + d[1] * n[1] + d[2] * n[2] < 0.0) != inside {
                face_normal_wrong += 1;
            }
        }
        assert!(
            face_normal_wrong > 0,
            "no point probed a sharp edge or corner"
        );
    }

    /// Random points near the edges and corners of a mesh: on a random edge, then moved up to
    /// `reach_m` in a random direction.
    fn near_edges(m: &TriMesh, rng: &mut Rng, reach_m: f64) -> [f64; 3] {
        let corners = m.triangle_corners_m(rng.index(m.triangles.len())).unwrap();
        let k = rng.index(3);
        let (a, b) = (corners[k], corners[(k + 1) % 3]);
        let s = if rng.uniform() < 0.3 {
            0.0
        } else {
            rng.uniform()
        };
        let base = add(a, s, [0, 1, 2].map(|i| b[i] - a[i]));
        add(base, rng.range(0.0, reach_m), rng.unit_vector())
    }

    #[test]
    fn cube_and_notched_cube_signed_distances_are_exact() {
        let cube = [[0, 0, 0]];
        let mut notched = Vec::new();
        for x in 0..2 {
            for y in 0..2 {
                for z in 0..2 {
                    if [x, y, z] != [1, 1, 1] {
                        notched.push([x, y, z]);
                    }
                }
            }
        }
        let mut rng = Rng(3);
        for (filled, n) in [(&cube[..], 1), (&notched[..], 2)] {
            let m = voxels(filled);
            let report = m.validate().unwrap();
            assert!(report.is_closed() && report.misoriented_edges == 0);
            let bvh = Bvh::new(&m).unwrap();
            let brute = BruteForce::new(&m);
            for i in 0..4000 {
                let p = if i % 4 == 0 {
                    rng.in_box([-0.5; 3], [f64::from(n) + 0.5; 3])
                } else {
                    near_edges(&m, &mut rng, 0.3)
                };
                let c = agree(&bvh, &brute, &m, p);
                let want = voxel_signed_distance(p, filled, n);
                if want.abs() < 1e-9 {
                    continue; // on the surface: the sign is arbitrary
                }
                assert!(
                    (c.signed_distance_m - want).abs() < 1e-12,
                    "{p:?}: {c:?}, exact {want}"
                );
            }
        }
    }

    #[test]
    fn sphere_mesh_distances_against_the_exact_sphere() {
        let r = 0.02;
        let m = icosphere(3, r);
        assert_eq!(m.triangles.len(), 1280);
        let report = m.validate().unwrap();
        assert!(report.is_closed() && report.misoriented_edges == 0);
        let bvh = Bvh::new(&m).unwrap();
        let brute = BruteForce::new(&m);
        // Inradius: the nearest face plane to the centre.
        let normals = m.triangle_normals();
        let r_in = (0..m.triangles.len())
            .map(|t| {
                let c = m.triangle_corners_m(t).unwrap();
                (0..3).map(|k| normals[t][k] * c[0][k]).sum::<f64>()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(r_in > 0.99 * r && r_in < r);
        // Along a vertex direction the vertex is exactly closest (the mesh lies in the ball);
        // above a face centroid along its normal the foot is exactly the centroid.
        for (i, &v) in m.vertices_m.iter().enumerate().step_by(7) {
            let s = 1.0 + 0.5 * (i % 5) as f64;
            let c = agree(&bvh, &brute, &m, v.map(|x| x * s));
            assert!((c.signed_distance_m - (s - 1.0) * r).abs() < 1e-15, "{c:?}");
        }
        for t in (0..m.triangles.len()).step_by(11) {
            let c3 = m.triangle_corners_m(t).unwrap();
            let centroid = [0, 1, 2].map(|k| (c3[0][k] + c3[1][k] + c3[2][k]) / 3.0);
            for h in [-0.004, 0.003, 0.01] {
                let c = agree(&bvh, &brute, &m, add(centroid, h, normals[t]));
                assert!((c.signed_distance_m - h).abs() < 1e-15, "{t} {h}: {c:?}");
                assert!(dist(c.point_m, centroid) < 1e-15);
            }
        }
        // Anywhere: the chord error bounds the distance; outside the ball positive, inside
        // the inscribed ball negative.
        let mut rng = Rng(4);
        for _ in 0..3000 {
            let t = rng.range(0.0, 3.0 * r);
            let p = rng.unit_vector().map(|x| x * t);
            let c = agree(&bvh, &brute, &m, p);
            if t > r {
                assert!(c.signed_distance_m >= t - r - 1e-15, "{t}: {c:?}");
                assert!(c.signed_distance_m <= t - r_in + 1e-15, "{t}: {c:?}");
            } else if t < r_in {
                assert!(-c.signed_distance_m >= r_in - t - 1e-15, "{t}: {c:?}");
                assert!(-c.signed_distance_m <= r - t + 1e-15, "{t}: {c:?}");
            } else {
                assert!(c.distance_m <= r - r_in);
            }
        }
    }

    #[test]
    fn bvh_equals_brute_force_on_a_random_soup_with_degenerate_triangles() {
        let mut rng = Rng(5);
        let mut m = TriMesh::default();
        for i in 0..600u32 {
            let a = rng.in_box([0.0; 3], [0.05; 3]);
            let b = add(a, 0.005, rng.unit_vector());
            let c = if i % 30 == 0 {
                add(a, rng.range(-0.5, 1.5), [0, 1, 2].map(|k| b[k] - a[k])) // collinear
            } else if i % 31 == 0 {
                a // repeated corner
            } else {
                add(a, 0.005, rng.unit_vector())
            };
            m.vertices_m.extend([a, b, c]);
            m.triangles.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        let bvh = Bvh::new(&m).unwrap();
        let brute = BruteForce::new(&m);
        for i in 0..3000 {
            let p = match i % 3 {
                0 => near_edges(&m, &mut rng, 0.002),
                1 => rng.in_box([-0.5; 3], [0.55; 3]),
                _ => rng.in_box([0.0; 3], [0.05; 3]),
            };
            agree(&bvh, &brute, &m, p);
        }
    }

    #[test]
    fn bvh_equals_brute_force_on_the_real_insert() {
        let path = crate::data_or_skip!("gc6-dm/Tibial_Insert_contact.stl");
        let m = crate::io::stl::read_mesh(&path, crate::io::mesh::LengthUnit::Metre).unwrap();
        assert_eq!(m.triangles.len(), 15_042);
        let bvh = Bvh::new(&m).unwrap();
        let brute = BruteForce::new(&m);
        // The area heuristic unbalances the tree a little, not much: a balanced one would have
        // ⌈log₂(n / leaf)⌉ = 12 levels.
        let levels = (m.triangles.len() as f64 / bvh::LEAF_SIZE as f64)
            .log2()
            .ceil();
        assert!(bvh.depth() as f64 <= 1.5 * levels, "depth {}", bvh.depth());
        let bb = m.bounding_box().unwrap();
        let span = bb.extent_m();
        let far_lo = [0, 1, 2].map(|k| bb.min_m[k] - 5.0 * span[k]);
        let far_hi = [0, 1, 2].map(|k| bb.max_m[k] + 5.0 * span[k]);
        let mut rng = Rng(6);
        let (mut ties, mut within) = (0, 0);
        // 600 queries: the brute force costs 15k triangle tests each (seconds in debug builds).
        for i in 0..600 {
            let p = match i % 3 {
                // Near the surface: a random surface point moved up to 2 mm.
                0 => {
                    let c = m.triangle_corners_m(rng.index(m.triangles.len())).unwrap();
                    let (u, v) = (rng.uniform(), rng.uniform());
                    let (u, v) = if u + v > 1.0 {
                        (1.0 - u, 1.0 - v)
                    } else {
                        (u, v)
                    };
                    let on = [0, 1, 2]
                        .map(|k| c[0][k] + u * (c[1][k] - c[0][k]) + v * (c[2][k] - c[0][k]));
                    add(on, rng.range(0.0, 0.002), rng.unit_vector())
                }
                1 => rng.in_box(far_lo, far_hi),
                _ => rng.in_box(bb.min_m, bb.max_m),
            };
            let (c, tie) = agree_tie(&bvh, &brute, &m, p);
            ties += usize::from(tie);
            // The bounded query is the unbounded one cut at the bound.
            let bound_m = 0.002;
            match bvh.closest_within(p, bound_m) {
                Some(w) => {
                    within += 1;
                    assert_eq!(w, c);
                }
                None => assert!(c.distance_m > bound_m),
            }
        }
        eprintln!("real insert: {ties} ties of 600, {within} within 2 mm");
    }

    #[test]
    fn real_femoral_surface_signs_along_vertex_normals() {
        let path = crate::data_or_skip!("gc6-dm/Femoral_Component_contact.stl");
        let m = crate::io::stl::read_mesh(&path, crate::io::mesh::LengthUnit::Metre).unwrap();
        let bvh = Bvh::new(&m).unwrap();
        // 0.1 mm off each vertex along its (area-weighted) normal: in front is positive, behind
        // negative, and the surface is no farther than the vertex itself.
        let delta_m = 1e-4;
        for (v, n) in m.vertices_m.iter().zip(m.vertex_normals()) {
            for side in [1.0, -1.0] {
                let c = bvh.closest(add(*v, side * delta_m, n)).unwrap();
                assert_eq!(c.signed_distance_m > 0.0, side > 0.0, "{v:?} {side}: {c:?}");
                assert!(c.distance_m <= delta_m * (1.0 + 1e-9), "{v:?}: {c:?}");
            }
        }
    }

    /// The DM surfaces posed by the fluoroscopic gait data (README convention: p_insert =
    /// R(xrot, yrot, zrot)·p_femoral + t, intrinsic X-Y-Z) meet in each compartment.
    #[test]
    fn real_gait_poses_bring_the_implant_surfaces_into_contact() {
        use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
        let femur_path = crate::data_or_skip!("gc6-dm/Femoral_Component_contact.stl");
        let insert_path = crate::data_or_skip!("gc6-dm/Tibial_Insert_contact.stl");
        let sto_path = crate::data_or_skip!("gc6-dm/Fluoroscopic_Gait_Data.sto");
        let metre = crate::io::mesh::LengthUnit::Metre;
        let femur = crate::io::stl::read_mesh(&femur_path, metre).unwrap();
        let insert = crate::io::stl::read_mesh(&insert_path, metre).unwrap();
        let table = crate::io::sto::read_sto(&sto_path).unwrap();
        let bvh = Bvh::new(&femur).unwrap();
        for row in [0, 20, 50, 70, 100] {
            let r = table.row(row).unwrap();
            let rotation = Rotation3::from_axis_angle(&Vector3::x_axis(), r[4])
                * Rotation3::from_axis_angle(&Vector3::y_axis(), r[5])
                * Rotation3::from_axis_angle(&Vector3::z_axis(), r[6]);
            let insert_to_femur = Isometry3::from_parts(
                Translation3::new(r[1], r[2], r[3]),
                UnitQuaternion::from_rotation_matrix(&rotation),
            )
            .inverse();
            // Minimum signed distance per compartment (medial z < 0 in the insert frame).
            let mut min_m = [f64::INFINITY; 2];
            for v in &insert.vertices_m {
                let p = insert_to_femur * Point3::new(v[0], v[1], v[2]);
                if let Some(c) = bvh.closest_within([p.x, p.y, p.z], 0.005) {
                    let side = usize::from(v[2] > 0.0);
                    min_m[side] = min_m[side].min(c.signed_distance_m);
                }
            }
            // Measured poses: within about 1 mm of touching (README), 1.5 mm with margin; over
            // the whole cycle the release build measures −1.30 … +1.00 mm.
            for (name, d) in ["medial", "lateral"].iter().zip(min_m) {
                assert!(d.abs() < 1.5e-3, "row {row} {name}: {:.3} mm", d * 1e3);
            }
        }
    }
}
