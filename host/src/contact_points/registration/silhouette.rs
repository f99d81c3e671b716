//! The outer occluding contour of a posed mesh in one view: the moving features of the 2D/3D
//! registration.
//!
//! # Method, per pose and view
//! 1. Each triangle faces the source or not: `n · (c − s(c)) < 0`, with `n` its normal, `c` its
//!    centroid and `s(c)` the source that images `c` (an EOS source moves with the row).
//! 2. Candidate edges: those between a facing and a non-facing triangle (folds of the surface),
//!    and the rim edges of an open surface.
//! 3. Points are sampled along each candidate edge (one per `spacing` image pixels, at least
//!    one), each with the 2-D normal pointing away from its facing triangle's projection.
//! 4. The silhouette is drawn ([`super::raster`]: the facing triangles of a closed mesh, every
//!    triangle of an open one) and a point is on the **outer** contour when the pixel 1.5 pixels
//!    beyond it along its normal is outside the silhouette. Folds inside the silhouette fail the
//!    test; they are not on the contour a segmentation sees.
//!
//! A closed polyhedron's outline consists of its projected fold edges, so at the true pose the
//! outer points lie on the boundary of the silhouette the same mesh draws: the noise-free
//! registration has its minimum at the truth.

use nalgebra::{Isometry3, Point3, Vector3};

use super::projector::{ImagePoint, Projector};
use super::raster::{ceil_i64, floor_i64};
use crate::io::mesh::TriMesh;

/// No triangle on this side of an edge (a rim edge).
const NONE: u32 = u32::MAX;

/// How far beyond a contour point the outer test looks, in pixels of the level.
pub const OUTER_TEST_PX: f64 = 1.5;

/// An edge with its two triangles (the second is [`NONE`] on a rim) and, for each, the vertex
/// opposite the edge.
#[derive(Debug, Clone, Copy)]
struct Edge {
    v: [u32; 2],
    f: [u32; 2],
    opposite: [u32; 2],
}

/// A mesh prepared for contour extraction: triangle normals and centroids, the edge table.
#[derive(Debug, Clone)]
pub struct SilhouetteMesh {
    vertices: Vec<Vector3<f64>>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<Vector3<f64>>,
    centroids: Vec<Vector3<f64>>,
    edges: Vec<Edge>,
    closed: bool,
    centroid_m: Vector3<f64>,
    radius_m: f64,
}

/// The mesh simplified by vertex clustering: vertices in the same cube of side `cell_m` merge
/// into their mean, triangles that collapse are dropped, and of two triangles on the same three
/// vertices the first is kept (both are dropped when they face opposite ways: a sheet folded
/// flat). Orientation is kept. The result may have rims or non-manifold edges where the mesh was
/// thinner than a cell; it only serves the coarse levels, whose contour test copes with both.
pub fn clustered(mesh: &TriMesh, cell_m: f64) -> TriMesh {
    use std::collections::HashMap;
    let mut index: HashMap<[i64; 3], u32> = HashMap::with_capacity(mesh.vertices_m.len() / 2);
    let mut sums: Vec<(Vector3<f64>, usize)> = Vec::new();
    let map: Vec<u32> = mesh
        .vertices_m
        .iter()
        .map(|v| {
            let key = [0, 1, 2].map(|k| floor_i64(v[k] / cell_m));
            let i = *index.entry(key).or_insert_with(|| {
                sums.push((Vector3::zeros(), 0));
                (sums.len() - 1) as u32
            });
            sums[i as usize].0 += Vector3::from(*v);
            sums[i as usize].1 += 1;
            i
        })
        .collect();
    let vertices_m: Vec<[f64; 3]> = sums
        .iter()
        .map(|(s, n)| (s / (*n).max(1) as f64).into())
        .collect();
    let mut seen: HashMap<[u32; 3], (usize, bool)> = HashMap::with_capacity(mesh.triangles.len());
    let mut triangles: Vec<Option<[u32; 3]>> = Vec::with_capacity(mesh.triangles.len());
    for t in &mesh.triangles {
        let Some(m) = t
            .iter()
            .map(|&i| map.get(i as usize).copied())
            .collect::<Option<Vec<u32>>>()
        else {
            continue;
        };
        let [a, b, c] = [m[0], m[1], m[2]];
        if a == b || b == c || a == c {
            continue;
        }
        let mut key = [a, b, c];
        key.sort_unstable();
        // The winding parity of (a, b, c) against the sorted order.
        let rot = |x: [u32; 3]| [[x[0], x[1], x[2]], [x[1], x[2], x[0]], [x[2], x[0], x[1]]];
        let even = rot([a, b, c]).contains(&key);
        match seen.get(&key) {
            Some(&(first, parity)) => {
                if parity != even {
                    triangles[first] = None;
                }
            }
            None => {
                seen.insert(key, (triangles.len(), even));
                triangles.push(Some([a, b, c]));
            }
        }
    }
    TriMesh::new(vertices_m, triangles.into_iter().flatten().collect())
}

/// A point of the outer contour.
#[derive(Debug, Clone, Copy)]
pub struct ContourPoint {
    /// The point in the mesh frame (m).
    pub model_m: Vector3<f64>,
    /// In the scanner frame (m).
    pub scanner_m: Vector3<f64>,
    /// Its image point (px, fine level).
    pub uv: ImagePoint,
    /// Unit 2-D normal, pointing out of the silhouette.
    pub normal: [f64; 2],
}

/// Reusable buffers of [`SilhouetteMesh::outer_contour`].
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    world: Vec<Vector3<f64>>,
    projected: Vec<Option<ImagePoint>>,
    facing: Vec<bool>,
    candidates: Vec<Candidate>,
    probe_grid: ProbeGrid,
}

/// A candidate contour point and its outer probe.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    point: ContourPoint,
    /// The level pixel 1.5 level pixels beyond the point along its normal.
    probe: [i64; 2],
    /// Whether a silhouette triangle covers the probe's pixel centre.
    covered: bool,
}

/// Cells of [`PROBE_CELL`] level pixels listing the candidates whose probe falls in them (CSR).
#[derive(Debug, Clone, Default)]
struct ProbeGrid {
    start: Vec<u32>,
    fill: Vec<u32>,
    items: Vec<u32>,
}

/// Side of a probe-grid cell (level pixels).
const PROBE_CELL: i64 = 8;

/// How [`SilhouetteMesh::outer_contour`] samples and where it draws.
#[derive(Debug, Clone, Copy)]
pub struct Sampling {
    /// The level's size in image pixels (1 at full resolution).
    pub scale: f64,
    /// Sampling step along the edges (image pixels).
    pub spacing_px: f64,
    /// How far from the image border a point must be to count (image pixels).
    pub margin_px: f64,
}

impl SilhouetteMesh {
    /// Prepares `mesh` (metres, any frame). Edges used by more than two triangles keep their
    /// first two (a valid [`TriMesh`] has none).
    pub fn new(mesh: &TriMesh) -> Self {
        let vertices: Vec<Vector3<f64>> =
            mesh.vertices_m.iter().map(|v| Vector3::from(*v)).collect();
        let mut triangles = Vec::with_capacity(mesh.triangles.len());
        let mut normals = Vec::with_capacity(mesh.triangles.len());
        let mut centroids = Vec::with_capacity(mesh.triangles.len());
        for t in &mesh.triangles {
            if t.iter().any(|&i| i as usize >= vertices.len()) {
                continue;
            }
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let n = (b - a).cross(&(c - a));
            if n.norm().is_nan() || n.norm() <= 0.0 {
                continue;
            }
            triangles.push(*t);
            normals.push(n.normalize());
            centroids.push((a + b + c) / 3.0);
        }
        let mut map: std::collections::HashMap<(u32, u32), usize> =
            std::collections::HashMap::with_capacity(triangles.len() * 2);
        let mut edges: Vec<Edge> = Vec::with_capacity(triangles.len() * 3 / 2);
        for (f, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let key = (a.min(b), a.max(b));
                match map.get(&key) {
                    Some(&e) => {
                        if edges[e].f[1] == NONE {
                            edges[e].f[1] = f as u32;
                            edges[e].opposite[1] = o;
                        }
                    }
                    None => {
                        map.insert(key, edges.len());
                        edges.push(Edge {
                            v: [a, b],
                            f: [f as u32, NONE],
                            opposite: [o, NONE],
                        });
                    }
                }
            }
        }
        let closed = edges.iter().all(|e| e.f[1] != NONE);
        let used: Vec<&Vector3<f64>> = vertices.iter().collect();
        let centroid_m = if used.is_empty() {
            Vector3::zeros()
        } else {
            used.iter().fold(Vector3::zeros(), |s, v| s + *v) / used.len() as f64
        };
        let radius_m = if used.is_empty() {
            0.0
        } else {
            (used
                .iter()
                .map(|v| (*v - centroid_m).norm_squared())
                .sum::<f64>()
                / used.len() as f64)
                .sqrt()
        };
        Self {
            vertices,
            triangles,
            normals,
            centroids,
            edges,
            closed,
            centroid_m,
            radius_m,
        }
    }

    /// The same mesh's centroid and radius given by another (the full-resolution mesh of which
    /// this is a coarse level), so that every level moves about the same point.
    pub fn with_frame_of(mut self, other: &SilhouetteMesh) -> Self {
        self.centroid_m = other.centroid_m;
        self.radius_m = other.radius_m;
        self
    }

    /// Whether every edge has two triangles.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The vertex centroid (m, mesh frame).
    pub fn centroid_m(&self) -> Vector3<f64> {
        self.centroid_m
    }

    /// RMS distance of the vertices from their centroid (m): the length that turns rotations
    /// into displacements in the conditioning report.
    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }

    /// The vertices (m, mesh frame).
    pub fn vertices(&self) -> &[Vector3<f64>] {
        &self.vertices
    }

    /// Number of triangles kept.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// How many vertices of the posed mesh project inside the image (the "does the view see the
    /// bone" check).
    pub fn vertices_in_image(&self, pose: &Isometry3<f64>, view: &dyn Projector) -> usize {
        self.vertices
            .iter()
            .filter(|v| {
                let p = pose * Point3::from(**v);
                view.project(&p.coords)
                    .is_some_and(|uv| view.in_image(uv, 0.0))
            })
            .count()
    }

    /// The outer contour points of the mesh at `pose` (mesh → scanner) in `view` (module docs),
    /// sampled as `sampling` says.
    pub fn outer_contour(
        &self,
        pose: &Isometry3<f64>,
        view: &dyn Projector,
        sampling: &Sampling,
        scratch: &mut Scratch,
    ) -> Vec<ContourPoint> {
        let Sampling {
            scale,
            spacing_px,
            margin_px,
        } = *sampling;
        let rot = pose.rotation.to_rotation_matrix().into_inner();
        let shift = pose.translation.vector;
        scratch.world.clear();
        scratch
            .world
            .extend(self.vertices.iter().map(|v| rot * v + shift));
        scratch.projected.clear();
        scratch
            .projected
            .extend(scratch.world.iter().map(|p| view.project(p)));
        scratch.facing.clear();
        for (n, c) in self.normals.iter().zip(&self.centroids) {
            let cw = rot * c + shift;
            let nw = rot * n;
            scratch
                .facing
                .push(nw.dot(&(cw - view.source_for(&cw))) < 0.0);
        }
        // Candidate edges and their points, with the level pixel their outer probe falls in.
        let inv = 1.0 / scale;
        scratch.candidates.clear();
        for e in &self.edges {
            let front = if e.f[1] == NONE {
                0
            } else {
                let (f0, f1) = (
                    scratch.facing[e.f[0] as usize],
                    scratch.facing[e.f[1] as usize],
                );
                if f0 == f1 {
                    continue;
                }
                if f0 { 0 } else { 1 }
            };
            let (ia, ib, io) = (e.v[0] as usize, e.v[1] as usize, e.opposite[front] as usize);
            let (Some(a), Some(b), Some(o)) = (
                scratch.projected[ia],
                scratch.projected[ib],
                scratch.projected[io],
            ) else {
                continue;
            };
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = (ex * ex + ey * ey).sqrt();
            if len.is_nan() || len <= 1e-9 {
                continue;
            }
            let mut normal = [ey / len, -ex / len];
            if normal[0] * (o[0] - a[0]) + normal[1] * (o[1] - a[1]) > 0.0 {
                normal = [-normal[0], -normal[1]];
            }
            // len / spacing ≥ 0: adding ½ and truncating rounds.
            let n = ((len / spacing_px + 0.5) as usize).max(1);
            let (xa, xb) = (self.vertices[ia], self.vertices[ib]);
            for k in 0..n {
                let t = (k as f64 + 0.5) / n as f64;
                let model_m = xa + (xb - xa) * t;
                let scanner_m = rot * model_m + shift;
                let Some(uv) = view.project(&scanner_m) else {
                    continue;
                };
                if !view.in_image(uv, margin_px) {
                    continue;
                }
                let probe = [
                    floor_i64((uv[0] + OUTER_TEST_PX * scale * normal[0]) * inv),
                    floor_i64((uv[1] + OUTER_TEST_PX * scale * normal[1]) * inv),
                ];
                scratch.candidates.push(Candidate {
                    point: ContourPoint {
                        model_m,
                        scanner_m,
                        uv,
                        normal,
                    },
                    probe,
                    covered: false,
                });
            }
        }
        // The outer test: is the probe's pixel centre inside a drawn triangle?
        self.cover_probes(scratch, inv);
        scratch
            .candidates
            .iter()
            .filter(|c| !c.covered)
            .map(|c| c.point)
            .collect()
    }

    /// Marks the candidates whose probe pixel centre (level pixels) lies inside or on a
    /// triangle that draws the silhouette (facing ones of a closed mesh, all of an open one):
    /// the pixel-centre rule of [`Mask::fill_triangle`], evaluated only where probes are.
    fn cover_probes(&self, scratch: &mut Scratch, inv: f64) {
        let cands = &mut scratch.candidates;
        if cands.is_empty() {
            return;
        }
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for c in cands.iter() {
            x0 = x0.min(c.probe[0]);
            y0 = y0.min(c.probe[1]);
            x1 = x1.max(c.probe[0]);
            y1 = y1.max(c.probe[1]);
        }
        let nx = ((x1 - x0) / PROBE_CELL + 1) as usize;
        let ny = ((y1 - y0) / PROBE_CELL + 1) as usize;
        let cell = |p: [i64; 2]| {
            ((p[1] - y0) / PROBE_CELL) as usize * nx + ((p[0] - x0) / PROBE_CELL) as usize
        };
        let grid = &mut scratch.probe_grid;
        grid.start.clear();
        grid.start.resize(nx * ny + 1, 0);
        for c in cands.iter() {
            grid.start[cell(c.probe) + 1] += 1;
        }
        for k in 0..nx * ny {
            grid.start[k + 1] += grid.start[k];
        }
        grid.fill.clear();
        grid.fill.extend_from_slice(&grid.start);
        grid.items.clear();
        grid.items.resize(cands.len(), 0);
        for (n, c) in cands.iter().enumerate() {
            let k = cell(c.probe);
            grid.items[grid.fill[k] as usize] = n as u32;
            grid.fill[k] += 1;
        }
        for (f, t) in self.triangles.iter().enumerate() {
            if self.closed && !scratch.facing[f] {
                continue;
            }
            let [Some(a), Some(b), Some(c)] = t.map(|i| scratch.projected[i as usize]) else {
                continue;
            };
            let (a, b, c) = (
                [a[0] * inv, a[1] * inv],
                [b[0] * inv, b[1] * inv],
                [c[0] * inv, c[1] * inv],
            );
            // Pixels whose centre can be inside: i + ½ ∈ [min u, max u].
            let i0 = ceil_i64(a[0].min(b[0]).min(c[0]) - 0.5).max(x0);
            let i1 = floor_i64(a[0].max(b[0]).max(c[0]) - 0.5).min(x1);
            let j0 = ceil_i64(a[1].min(b[1]).min(c[1]) - 0.5).max(y0);
            let j1 = floor_i64(a[1].max(b[1]).max(c[1]) - 0.5).min(y1);
            if i0 > i1 || j0 > j1 {
                continue;
            }
            let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            let sign = if area < 0.0 { -1.0 } else { 1.0 };
            let edge = |p: [f64; 2], q: [f64; 2], x: f64, y: f64| {
                sign * ((q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]))
            };
            for cy in ((j0 - y0) / PROBE_CELL)..=((j1 - y0) / PROBE_CELL) {
                for cx in ((i0 - x0) / PROBE_CELL)..=((i1 - x0) / PROBE_CELL) {
                    let k = cy as usize * nx + cx as usize;
                    for &n in &grid.items[grid.start[k] as usize..grid.start[k + 1] as usize] {
                        let cand = &mut cands[n as usize];
                        if cand.covered {
                            continue;
                        }
                        let [pi, pj] = cand.probe;
                        if pi < i0 || pi > i1 || pj < j0 || pj > j1 {
                            continue;
                        }
                        let (x, y) = (pi as f64 + 0.5, pj as f64 + 0.5);
                        if edge(a, b, x, y) >= 0.0
                            && edge(b, c, x, y) >= 0.0
                            && edge(c, a, x, y) >= 0.0
                        {
                            cand.covered = true;
                        }
                    }
                }
            }
        }
    }
}
