//! Angle-weighted pseudo-normals (Bærentzen & Aanæs 2005, "Signed distance computation using the
//! angle weighted pseudonormal", IEEE TVCG 11(3)): the normal to take at the closest feature so
//! that `(query − closest) · normal` has the right sign even near edges and corners, where the
//! closest triangle's own face normal can point the wrong way.
//!
//! - face: the unit face normal;
//! - edge: the sum of the unit normals of the triangles sharing it (one triangle on a boundary
//!   edge of an open surface; all of them on a non-manifold edge);
//! - vertex: Σ αᵢ nᵢ over the triangles at the vertex, αᵢ the triangle's angle there.
//!
//! Only directions matter (the sign test), so edge and vertex normals are left unnormalised.
//! They are meaningful on a consistently oriented mesh (counter-clockwise seen from outside).

use super::triangle::{Feature, cross, dot, sub};
use crate::io::mesh::TriMesh;

/// The pseudo-normals of every face, edge and vertex of a mesh.
#[derive(Debug, Clone)]
pub(crate) struct PseudoNormals {
    /// Vertex indices of each triangle, to find a corner's vertex.
    triangles: Vec<[u32; 3]>,
    /// Unit normal of each triangle (zero when degenerate or with an index out of range).
    face: Vec<[f64; 3]>,
    /// For each triangle, the pseudo-normal of its edge k (corner k to corner k + 1).
    edge: Vec<[[f64; 3]; 3]>,
    /// Angle-weighted normal of each vertex.
    vertex: Vec<[f64; 3]>,
}

fn add_into(sum: &mut [f64; 3], s: f64, n: [f64; 3]) {
    for k in 0..3 {
        sum[k] += s * n[k];
    }
}

impl PseudoNormals {
    /// Computes them; triangles with an index out of range contribute nothing.
    pub(crate) fn new(mesh: &TriMesh) -> Self {
        let face = mesh.triangle_normals();
        let mut vertex = vec![[0.0; 3]; mesh.vertices_m.len()];
        // Half-edges as (undirected edge key, triangle, corner), sorted so that the uses of one
        // edge are adjacent: cheaper than hashing 3 per triangle.
        let mut half_edges: Vec<(u64, u32, u8)> = Vec::with_capacity(mesh.triangles.len() * 3);
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let Some(corners) = mesh.triangle_corners_m(t) else {
                continue;
            };
            for k in 0..3 {
                let (i, j) = (tri[k], tri[(k + 1) % 3]);
                let key = (u64::from(i.min(j)) << 32) | u64::from(i.max(j));
                half_edges.push((key, t as u32, k as u8));
                let u = sub(corners[(k + 1) % 3], corners[k]);
                let v = sub(corners[(k + 2) % 3], corners[k]);
                // atan2 of |u × v| and u · v: accurate for all angles, 0 for a zero-length edge.
                let c = cross(u, v);
                let angle = dot(c, c).sqrt().atan2(dot(u, v));
                add_into(&mut vertex[i as usize], angle, face[t]);
            }
        }
        half_edges.sort_unstable_by_key(|h| h.0);
        let mut edge = vec![[[0.0; 3]; 3]; mesh.triangles.len()];
        for run in half_edges.chunk_by(|a, b| a.0 == b.0) {
            let mut sum = [0.0; 3];
            for &(_, t, _) in run {
                add_into(&mut sum, 1.0, face[t as usize]);
            }
            for &(_, t, k) in run {
                edge[t as usize][k as usize] = sum;
            }
        }
        Self {
            triangles: mesh.triangles.clone(),
            face,
            edge,
            vertex,
        }
    }

    /// The pseudo-normal at `feature` of triangle `t` (zero for an unknown triangle).
    pub(crate) fn at(&self, t: usize, feature: Feature) -> [f64; 3] {
        match feature {
            Feature::Face => self.face.get(t).copied(),
            Feature::Edge(k) => self.edge.get(t).map(|e| e[k as usize % 3]),
            Feature::Vertex(k) => self
                .triangles
                .get(t)
                .and_then(|tri| self.vertex.get(tri[k as usize % 3] as usize))
                .copied(),
        }
        .unwrap_or([0.0; 3])
    }

    /// Signed distance from the query `p` whose closest point `q` lies on `feature` of triangle
    /// `t`: `|p − q|`, negative when `p − q` points against the pseudo-normal. A query on the
    /// feature's tangent plane (dot product exactly 0, e.g. in the plane of an open surface beyond
    /// its boundary) counts as outside.
    pub(crate) fn signed(&self, p: [f64; 3], q: [f64; 3], t: usize, feature: Feature) -> f64 {
        let d = sub(p, q);
        let distance = dot(d, d).sqrt();
        if dot(d, self.at(t, feature)) < 0.0 {
            -distance
        } else {
            distance
        }
    }
}
