//! A mesh seen from its hint frame, mirrored to a right knee, normals oriented.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Vector3};

use super::{AnatomyError, Frame};
use crate::Side;
use crate::io::mesh::TriMesh;

/// Vertices, unit normals and areas in right-knee hint coordinates.
pub(crate) struct Local {
    pub points: Vec<Vector3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    pub areas: Vec<f64>,
    hint: Isometry3<f64>,
    side: Side,
}

/// Whether every edge is shared by exactly two triangles.
fn is_closed(mesh: &TriMesh) -> bool {
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for &[a, b, c] in &mesh.triangles {
        for (u, v) in [(a, b), (b, c), (c, a)] {
            *edges.entry((u.min(v), u.max(v))).or_default() += 1;
        }
    }
    !edges.is_empty() && edges.values().all(|&n| n == 2)
}

/// The volume a closed mesh encloses, negative when its triangles face inwards (m³).
fn signed_volume_m3(mesh: &TriMesh) -> f64 {
    (0..mesh.triangle_count())
        .filter_map(|t| mesh.triangle_corners_m(t))
        .map(|[a, b, c]| {
            let (a, b, c) = (Vector3::from(a), Vector3::from(b), Vector3::from(c));
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

/// z → −z.
fn mirror(v: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.y, -v.z)
}

impl Local {
    /// `mesh` in `hint` coordinates (mirrored for a left knee), normals flipped when a closed
    /// mesh encloses a negative volume, or when the area-weighted sum of an open mesh's normals
    /// has a negative component along `outward` (hint coordinates).
    pub fn new(
        mesh: &TriMesh,
        side: Side,
        hint: &Isometry3<f64>,
        outward: Vector3<f64>,
    ) -> Result<Self, AnatomyError> {
        if let Some(index) = mesh
            .vertices_m
            .iter()
            .position(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(AnatomyError::NonFinite {
                what: "vertex",
                index,
            });
        }
        let inverse = hint.inverse();
        let flip = |v: Vector3<f64>| match side {
            Side::Right => v,
            Side::Left => mirror(v),
        };
        let points: Vec<Vector3<f64>> = mesh
            .vertices_m
            .iter()
            .map(|&[x, y, z]| flip((inverse * Point3::new(x, y, z)).coords))
            .collect();
        let mut normals: Vec<Vector3<f64>> = mesh
            .vertex_normals()
            .into_iter()
            .map(|n| flip(inverse.rotation * Vector3::from(n)))
            .collect();
        let areas = mesh.vertex_areas_m2();
        let facing: f64 = if is_closed(mesh) {
            signed_volume_m3(mesh)
        } else {
            normals
                .iter()
                .zip(&areas)
                .map(|(n, a)| a * n.dot(&outward))
                .sum()
        };
        if facing < 0.0 {
            normals.iter_mut().for_each(|n| *n = -*n);
        }
        Ok(Self {
            points,
            normals,
            areas,
            hint: *hint,
            side,
        })
    }

    /// A right-handed local frame (origin, X, Y; Z = X × Y) back in mesh coordinates.
    pub fn to_mesh(&self, origin: Vector3<f64>, x: Vector3<f64>, y: Vector3<f64>) -> Frame {
        let (origin, x, y) = match self.side {
            Side::Right => (origin, x, y),
            Side::Left => (mirror(origin), mirror(x), mirror(y)),
        };
        let z = x.cross(&y);
        let r = self.hint.rotation;
        let o = self.hint * Point3::from(origin);
        Frame {
            origin_m: o.coords.into(),
            x: (r * x).into(),
            y: (r * y).into(),
            z: (r * z).into(),
        }
    }
}
